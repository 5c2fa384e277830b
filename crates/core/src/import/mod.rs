//! Converters from what real sensors and tools write to the SPEC §3 samples: Pozyx tag
//! exports, T265 pose logs, generic CSV with renamed columns, and raw UWB ranges (wide rows
//! or one range per line) multilaterated with outlier rejection. Pure functions of text;
//! every malformed line is an error naming file, line and column, except the rows a real
//! log legitimately holds and that cannot be used (NaN, a missing field, a time out of
//! order), which are dropped and counted.

use std::collections::BTreeMap;

use crate::error::{counted, Error};

mod bag;
mod csv_log;
mod pozyx;
mod ranges;
mod records;
mod t265;
mod wheel;

pub use bag::{bag, bag_rows, reads_type, BagOptions, BagRow, BagTopic, BAG_TYPES};
pub use csv_log::{csv_log, rename_header, CsvLayout, LogKind, Samples};
pub use pozyx::pozyx;
pub use ranges::{anchors, ranges_sequential, ranges_wide, robust_fix, RangeOptions, RangeStamp};
pub use t265::{
    check_jump_mm, realsense_ros_confidence, ros_planar, t265, t265_planar, T265Options,
    LINEAR_ACCEL_COV,
};
pub use wheel::wheel_odometry;

/// The heading about a z axis up of the orientation quaternion `q_wxyz`,
/// `atan2(2(wz + xy), w² + x² − y² − z²)`, which does not need it to be of unit length.
fn yaw_about_z([w, x, y, z]: [f64; 4]) -> f64 {
    (2.0 * (w * z + x * y)).atan2(w * w + x * x - y * y - z * z)
}

/// What an import produced beside the samples.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Report {
    /// Rows read.
    pub rows: usize,
    /// Rows dropped, by reason.
    pub dropped: BTreeMap<String, usize>,
    /// Notes for the user (the tag chosen, the sessions found, ...).
    pub notes: Vec<String>,
    /// The absolute time (s; UNIX or the log's own clock) that `t_s = 0` stands for.
    pub t0_abs: Option<f64>,
    /// What a row of [`Report::rows`] is, where it is not a line of a file (a Pozyx MQTT
    /// stream's `updates`, a bag's `messages`); `None`: rows.
    pub row_name: Option<&'static str>,
}

impl Report {
    fn drop(&mut self, why: &str) {
        self.add(why, 1);
    }

    fn add(&mut self, why: &str, n: usize) {
        if n > 0 {
            *self.dropped.entry(why.to_string()).or_default() += n;
        }
    }

    /// An error at the file's start unless a row was read (`expected {what}, found none`):
    /// a file of none of the records an importer reads.
    fn read_some(&self, file: &str, what: &str) -> Result<(), Error> {
        if self.rows > 0 {
            return Ok(());
        }
        Err(Error::parse(
            file,
            1,
            1,
            format!("expected {what}, found none"),
        ))
    }

    /// [`Report::rows`] in words: "3 rows read", "1 message read".
    pub fn rows_read(&self) -> String {
        format!(
            "{} read",
            counted(self.rows, self.row_name.unwrap_or("rows"))
        )
    }

    /// Total rows dropped.
    pub fn n_dropped(&self) -> usize {
        self.dropped.values().sum()
    }

    /// The rows dropped, by reason: "2 fewer than three ranges, 1 time out of order".
    pub fn dropped_text(&self) -> String {
        let why: Vec<String> = (self.dropped.iter())
            .map(|(why, n)| counted(*n, why))
            .collect();
        why.join(", ")
    }
}

/// An importer option no importer can run with (SPEC §9: such a value is an error, not a
/// NaN in the output or a log silently emptied): the option's field, what it must be and
/// the value given. [`ranges_wide`] and [`ranges_sequential`] refuse their
/// [`RangeOptions`] with it, [`t265`](fn@t265) its jump; a caller that names options otherwise (the
/// command line's flags) can map [`InvalidOption::field`] to its own name.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InvalidOption {
    /// The field of [`RangeOptions`], or `jump_mm` for [`t265`](fn@t265).
    pub field: &'static str,
    /// What it must be.
    pub expected: &'static str,
    /// The value given.
    pub value: f64,
}

impl std::fmt::Display for InvalidOption {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let Self {
            field,
            expected,
            value,
        } = self;
        write!(f, "{field} must be {expected}, got {value}")
    }
}

impl InvalidOption {
    /// `Ok` where `ok`, else this option's error.
    fn unless(
        ok: bool,
        field: &'static str,
        expected: &'static str,
        value: f64,
    ) -> Result<(), Self> {
        if ok {
            Ok(())
        } else {
            Err(Self {
                field,
                expected,
                value,
            })
        }
    }
}

/// The error of an option `check` refused, for a file's importer.
fn refused(file: &str, e: InvalidOption) -> Error {
    Error::Invalid(format!("{file}: cannot import with {e}"))
}

/// The reason a row dropped by [`keep_in_order`] is counted under.
const OUT_OF_ORDER: &str = "times out of order";

/// Which of the rows, whose times are `times` in row order, to keep so that the times
/// never go back, dropping as few rows as possible: a longest non-decreasing subsequence,
/// and of those the first in row order. A lone row stamped far ahead (a glitch) is then
/// dropped alone, where a row-by-row check ("before the previous row kept?") keeps it and
/// drops every row after it until the times catch up. Where dropping the rows after a step
/// back is as good as any other choice, as when a clock really went back, the rows kept
/// are those of the row-by-row check. A non-finite time is never kept. O(n log n) time,
/// O(n) memory.
pub fn keep_in_order(times: &[f64]) -> Vec<bool> {
    let n = times.len();
    if times.windows(2).all(|w| w[0] <= w[1]) && times.iter().all(|t| t.is_finite()) {
        return vec![true; n];
    }
    // run[i]: the length of the longest subsequence in order that starts at row i;
    // tails[k]: the latest first time of such a subsequence of k + 1 rows in the suffix
    // seen so far (so tails is non-increasing).
    let mut run = vec![0u32; n];
    let mut tails: Vec<f64> = Vec::new();
    for i in (0..n).rev() {
        let t = times[i];
        if !t.is_finite() {
            continue;
        }
        let p = tails.partition_point(|&x| x >= t);
        run[i] = p as u32 + 1;
        if p == tails.len() {
            tails.push(t);
        } else {
            tails[p] = t;
        }
    }
    // The first row that starts a longest subsequence, then each first row after it that
    // is not earlier and continues one.
    let mut keep = vec![false; n];
    let mut need = tails.len() as u32;
    let mut last = f64::NEG_INFINITY;
    for i in 0..n {
        if need == 0 {
            break;
        }
        if run[i] == need && times[i] >= last {
            keep[i] = true;
            last = times[i];
            need -= 1;
        }
    }
    keep
}

/// `items` without the fewest that put their times (`t`) out of order ([`keep_in_order`]),
/// counted in `report`.
fn in_order<T>(items: Vec<T>, t: impl Fn(&T) -> f64, report: &mut Report) -> Vec<T> {
    let keep = keep_in_order(&items.iter().map(t).collect::<Vec<_>>());
    report.add(OUT_OF_ORDER, keep.iter().filter(|&&k| !k).count());
    items
        .into_iter()
        .zip(keep)
        .filter_map(|(s, k)| k.then_some(s))
        .collect()
}

fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
    // Howard Hinnant's algorithm: days since 1970-01-01 of a proleptic Gregorian date.
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (m + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// Parses a wall-clock time `YYYY-MM-DD[ T]H:MM:SS[.fff]` (the log's local time) or a
/// number (UNIX seconds, or milliseconds when above 1e11) into seconds. A wall-clock time
/// may end in a UTC offset, ISO 8601's `Z`, `±HH:MM`, `±HHMM` or `±HH` (what Python's
/// `datetime.isoformat()` writes for an aware time): it is then taken to UTC, so that two
/// logs written with different offsets share one time base.
pub fn parse_time(s: &str) -> Option<f64> {
    let s = s.trim();
    if let Ok(v) = s.parse::<f64>() {
        return v
            .is_finite()
            .then_some(if v.abs() > 1e11 { v / 1000.0 } else { v });
    }
    let (date, time) = s.split_once([' ', 'T'])?;
    let mut d = date.split('-');
    let (y, mo, da) = (
        d.next()?.parse::<i64>().ok()?,
        d.next()?.parse::<i64>().ok()?,
        d.next()?.parse::<i64>().ok()?,
    );
    if d.next().is_some() || !(1..=12).contains(&mo) || !(1..=31).contains(&da) {
        return None;
    }
    let (time, offset_s) = utc_offset(time)?;
    let mut t = time.split(':');
    let (h, mi, sec) = (
        t.next()?.parse::<i64>().ok()?,
        t.next()?.parse::<i64>().ok()?,
        t.next()?.parse::<f64>().ok()?,
    );
    if t.next().is_some()
        || !(0..24).contains(&h)
        || !(0..60).contains(&mi)
        || !(0.0..61.0).contains(&sec)
    {
        return None;
    }
    Some((days_from_civil(y, mo, da) * 86_400 + h * 3600 + mi * 60 - offset_s) as f64 + sec)
}

/// A wall-clock time of day without its UTC offset, and the offset (s east of UTC; 0 with
/// none or `Z`). `None` for an offset that is not one (more than 18 h, minutes past 59).
fn utc_offset(time: &str) -> Option<(&str, i64)> {
    if let Some(t) = time.strip_suffix('Z') {
        return Some((t, 0));
    }
    let Some(k) = time.rfind(['+', '-']) else {
        return Some((time, 0));
    };
    let (t, off) = time.split_at(k);
    let sign = if off.starts_with('-') { -1 } else { 1 };
    let digits: String = off[1..].chars().filter(|&c| c != ':').collect();
    if !digits.bytes().all(|b| b.is_ascii_digit()) || !matches!(digits.len(), 2 | 4) {
        return None;
    }
    let h: i64 = digits[..2].parse().ok()?;
    let m: i64 = if digits.len() == 4 {
        digits[2..].parse().ok()?
    } else {
        0
    };
    (h <= 18 && m < 60).then_some((t, sign * (h * 3600 + m * 60)))
}

/// `text` without the byte-order mark that some tools (Excel's "CSV UTF-8", Windows
/// editors) put before the first line, which would otherwise be part of its first name or
/// field.
fn without_bom(text: &str) -> &str {
    text.strip_prefix('\u{feff}').unwrap_or(text)
}

/// The 1-based character column at which field `i` of `line` (fields separated by `sep`)
/// begins: for the errors that name a cell.
fn field_column(line: &str, sep: char, i: usize) -> usize {
    1 + line
        .split(sep)
        .take(i)
        .map(|f| f.chars().count() + 1)
        .sum::<usize>()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::multilat::Anchor;
    use crate::types::{p2, UwbSample};

    /// `import csv`'s `--map` pairs (SPEC name, the file's column), owned.
    pub(super) fn mapping(pairs: &[(&str, &str)]) -> Vec<(String, String)> {
        (pairs.iter())
            .map(|(to, from)| (to.to_string(), from.to_string()))
            .collect()
    }

    // Real lines of ../shared/data/tuc-labyrinth/Indoor_UWB_Input.txt (CC BY-SA 4.0).
    pub(super) const SEQ: &str =
        "range2 0.127943992614746 2.95522014829822 0.01 -0.02 -0.01 105 0 \n\
                       range2 0.255912780761719 1.60500394277233 0.01 -0.02 2.365 107 0 \n\
                       range2 0.383954286575317 0.893085013229014 0.01 2.385 2.36 108 0 \n\
                       range2 0.511939525604248 2.31995642755202 0.01 2.385 -0.005 109 0 \n\
                       range2 0.639900207519531 2.98484776993592 0.01 -0.02 -0.01 105 0 \n";

    /// What spreadsheets and other tools add to a CSV: a byte-order mark before the first
    /// line, CRLF line ends, names and fields in double quotes (a separator inside them
    /// too), decimal commas where the separator is another; the importers read through
    /// them, and errors keep the file's columns.
    #[test]
    fn a_byte_order_mark_and_quotes_are_read_through() {
        let m = mapping(&[("t_s", "time"), ("x_mm", "x"), ("y_mm", "y")]);
        let uwb = |text: &str| {
            csv_log("c.csv", text, LogKind::Uwb, &m, CsvLayout::default()).map(|(s, _)| {
                let Samples::Uwb(u) = s else { panic!("uwb") };
                u.iter().map(|s| s.p_world_mm).collect::<Vec<_>>()
            })
        };
        let want = vec![p2(1.0, 2.0), p2(3.0, 4.0)];
        let plain = "time,x,y,label\n0,1,2,a\n0.1,3,4,b\n";
        assert_eq!(uwb(plain).expect("plain"), want);
        let bom = format!("\u{feff}{}", plain.replace('\n', "\r\n"));
        assert_eq!(uwb(&bom).expect("bom"), want);
        let quoted = "\"time\",\"x\",\"y\",\"label\"\n\"0\",1,2,\"a, \"\"b\"\"\"\n0.1,3,4,\"c\"\n";
        assert_eq!(uwb(quoted).expect("quoted"), want);
        let bad = quoted.replace("0.1,3,", "0.1,z,");
        assert_eq!(
            uwb(&bad).unwrap_err().to_string(),
            "c.csv:3:5: column x: expected a finite number, found \"z\""
        );
        // A spreadsheet's semicolons and decimal commas, a quoted text with both in it.
        let semi = CsvLayout {
            delimiter: ';',
            header: true,
        };
        let (s, _) = csv_log(
            "c.csv",
            "\"time\";\"x\";\"y\";\"label\"\n0;1;2;\"a; b, c\"\n0,1;3,0;4;b\n",
            LogKind::Uwb,
            &m,
            semi,
        )
        .expect("decimal commas");
        let Samples::Uwb(u) = s else { panic!("uwb") };
        assert_eq!(u.iter().map(|s| s.p_world_mm).collect::<Vec<_>>(), want);
        assert_eq!(u[1].t_s, 0.1);
        // Names with the separator, a comma or blanks in them, mapped as the file spells
        // them; an error names the column so too.
        let odd = mapping(&[("t_s", "t, s"), ("x_mm", "Pos,X"), ("y_mm", "Pos;Y")]);
        let named = |delimiter: char, text: &str| {
            let layout = CsvLayout {
                delimiter,
                header: true,
            };
            csv_log("c.csv", text, LogKind::Uwb, &odd, layout).map(|(s, _)| match s {
                Samples::Uwb(u) => u.iter().map(|s| s.p_world_mm).collect::<Vec<_>>(),
                Samples::Vo(_) => panic!("uwb"),
            })
        };
        for (delimiter, text) in [
            (';', "\"t, s\";Pos,X;\"Pos;Y\"\n0;1;2\n0,1;3;4\n"),
            (',', "\"t, s\",\"Pos,X\",Pos;Y\n0,1,2\n0.1,3,4\n"),
            (' ', "\"t, s\" \"Pos,X\" \"Pos;Y\"\n0 1 2\n0.1 3 4\n"),
            ('\t', "\"t, s\"\tPos,X\t\"Pos;Y\"\n0\t1\t2\n0,1\t3\t4\n"),
        ] {
            assert_eq!(
                named(delimiter, text).expect("odd names"),
                want,
                "{delimiter:?}"
            );
        }
        // A name the header does not have is said at the header, with what it has.
        assert_eq!(
            named(';', "t;PosX;\"Pos;Y\"\n0;1;2\n")
                .unwrap_err()
                .to_string(),
            "c.csv:1:1: --map t_s=\"t, s\": expected a column of the header, which has \
             \"t\", \"PosX\", \"Pos Y\""
        );
        assert_eq!(
            named(';', "\"t, s\";Pos,X;\"Pos;Y\"\n0;1;2\n0,1;z;4\n")
                .unwrap_err()
                .to_string(),
            "c.csv:3:5: column Pos,X: expected a finite number, found \"z\""
        );
        // The other importers: a librealsense log and sequential ranges.
        let rs = "timestamp_ms,translation_x,translation_y,translation_z,rotation_w,rotation_x,\
                  rotation_y,rotation_z\n0,1,2,3,1,0,0,0\n5,1,2,3,1,0,0,0\n";
        let d = T265Options::default();
        let with_bom = format!("\u{feff}{rs}");
        assert_eq!(
            t265("t.csv", &with_bom, &d).expect("bom").0,
            t265("t.csv", rs, &d).expect("plain").0
        );
        let with_bom = format!("\u{feff}{SEQ}");
        let opt = RangeOptions::default();
        assert_eq!(
            ranges_sequential("s.txt", &with_bom, &opt).expect("bom").0,
            ranges_sequential("s.txt", SEQ, &opt).expect("plain").0
        );
    }

    /// A file with none of the records an importer reads (comments, another record type)
    /// is an error at its start that names what was expected.
    #[test]
    fn a_file_of_no_records_is_said_at_its_start() {
        let anchors = [Anchor {
            x: 0.0,
            y: 0.0,
            z: 0.0,
        }; 3];
        let opt = RangeOptions::default();
        let none = "# nothing logged\n";
        let said = |r: Result<(Vec<UwbSample>, Report), Error>| r.expect_err("none").to_string();
        assert_eq!(
            said(ranges_wide("w.csv", none, &anchors, 1, 0, &opt)),
            "w.csv:1:1: expected rows of ranges, found none"
        );
        let other = "odom2diff 0.1 0.2 0.2 0 0.3\n";
        assert_eq!(
            said(ranges_sequential("s.txt", other, &opt)),
            "s.txt:1:1: expected range2 lines, found none"
        );
        assert_eq!(
            wheel_odometry("o.txt", "range2 0.1 2.9 0.01 -0.02 -0.01 105 0\n")
                .expect_err("none")
                .to_string(),
            "o.txt:1:1: expected odom2diff lines, found none"
        );
    }

    /// An option no multilateration can run with is refused by both range importers and
    /// named by its field, before any row is read; the limits that only switch a rule off
    /// (an infinite residual limit, an infinite jump) are taken.
    #[test]
    fn options_no_importer_can_run_with_are_refused() {
        let d = RangeOptions::default();
        assert_eq!(d.check(), Ok(()));
        let bad = [
            (
                "tag_z_mm",
                RangeOptions {
                    tag_z_mm: Some(f64::NAN),
                    ..d
                },
            ),
            (
                "tag_z_mm",
                RangeOptions {
                    tag_z_mm: Some(f64::INFINITY),
                    ..d
                },
            ),
            (
                "reject_mm",
                RangeOptions {
                    reject_mm: 0.0,
                    ..d
                },
            ),
            (
                "reject_mm",
                RangeOptions {
                    reject_mm: f64::NAN,
                    ..d
                },
            ),
            (
                "window_s",
                RangeOptions {
                    window_s: -0.5,
                    ..d
                },
            ),
            (
                "window_s",
                RangeOptions {
                    window_s: f64::INFINITY,
                    ..d
                },
            ),
            (
                "window_s",
                RangeOptions {
                    window_s: f64::NAN,
                    ..d
                },
            ),
        ];
        for (field, opt) in bad {
            assert_eq!(opt.check().map_err(|e| e.field), Err(field), "{opt:?}");
            let e = ranges_sequential("s.txt", SEQ, &opt).expect_err("refused");
            assert!(
                e.to_string()
                    .starts_with(&format!("s.txt: cannot import with {field} must be")),
                "{e}"
            );
            let anchors = [Anchor {
                x: 0.0,
                y: 0.0,
                z: 0.0,
            }; 3];
            // Refused for the option, not for the empty log.
            let e = ranges_wide("w.csv", "", &anchors, 1, 0, &opt).expect_err("refused");
            assert!(
                e.to_string()
                    .starts_with(&format!("w.csv: cannot import with {field} must be")),
                "{e}"
            );
        }
        let lax = RangeOptions {
            reject_mm: f64::INFINITY,
            ..d
        };
        assert_eq!(lax.check(), Ok(()));
        assert_eq!(
            ranges_sequential("s.txt", SEQ, &lax)
                .expect("imports")
                .0
                .len(),
            3
        );
        for jump_mm in [0.0, -1.0, f64::NAN] {
            let opt = T265Options {
                jump_mm,
                ..Default::default()
            };
            let e = t265("t.csv", "t_s\n", &opt)
                .expect_err("refused")
                .to_string();
            assert!(e.contains("jump_mm must be a positive number"), "{e}");
        }
        for c in [0.0, -0.01, f64::NAN, f64::INFINITY] {
            let opt = T265Options {
                linear_accel_cov: Some(c),
                ..Default::default()
            };
            let e = t265("t.csv", "t_s\n", &opt)
                .expect_err("refused")
                .to_string();
            assert!(
                e.contains("linear_accel_cov must be a positive finite number"),
                "{e}"
            );
        }
        assert_eq!(check_jump_mm(f64::INFINITY), Ok(()));
    }

    #[test]
    fn wall_clock_times() {
        let a = parse_time("2019-05-16 10:24:06.577").expect("time");
        let b = parse_time("2019-05-16 10:24:07.057").expect("time");
        assert!((b - a - 0.48).abs() < 1e-6);
        assert!(
            (parse_time("2022-08-15 9:37:27.039").expect("t")
                - parse_time("2022-08-15 09:37:27").expect("t")
                - 0.039)
                .abs()
                < 1e-6
        );
        assert_eq!(parse_time("1970-01-02 00:00:00"), Some(86_400.0));
        // A UTC offset takes the time to UTC, in any of ISO 8601's spellings.
        let utc = parse_time("2019-05-16 08:24:06.577").expect("utc");
        for aware in [
            "2019-05-16T10:24:06.577+02:00",
            "2019-05-16T10:24:06.577+0200",
            "2019-05-16T10:24:06.577+02",
            "2019-05-16T03:54:06.577-04:30",
            "2019-05-16T08:24:06.577Z",
        ] {
            let t = parse_time(aware).unwrap_or_else(|| panic!("{aware}"));
            assert!((t - utc).abs() < 1e-6, "{aware}: {t} against {utc}");
        }
        assert_eq!(parse_time("1557995046577"), Some(1_557_995_046.577));
        for bad in [
            "2019-13-16 10:24:06",
            "10:24:06",
            "2019-05-16 25:00:00",
            "2019-05-16 10:24:06+2",
            "2019-05-16 10:24:06+02:75",
            "2019-05-16 10:24:06+24:00",
            "2019-05-16 10:24:06+0x:00",
            "yesterday",
        ] {
            assert!(parse_time(bad).is_none(), "{bad}");
        }
    }

    /// The reasons a report counts agree with their counts.
    #[test]
    fn the_rows_dropped_are_counted_in_words() {
        let mut r = Report::default();
        r.drop(OUT_OF_ORDER);
        r.add("rows with nan or an empty cell", 3);
        assert_eq!(
            r.dropped_text(),
            "3 rows with nan or an empty cell, 1 time out of order"
        );
        assert_eq!(r.rows_read(), "0 rows read");
        r.rows = 1;
        r.row_name = Some("messages");
        assert_eq!(r.rows_read(), "1 message read");
        r.row_name = Some("updates");
        assert_eq!(r.rows_read(), "1 update read");
    }

    /// The rows kept, as indices.
    fn kept(times: &[f64]) -> Vec<usize> {
        let k = keep_in_order(times);
        (0..times.len()).filter(|&i| k[i]).collect()
    }

    #[test]
    fn a_lone_row_stamped_ahead_is_dropped_alone() {
        let t = [0.0, 0.1, 0.2, 99_999.0, 0.3, 0.4, 0.5];
        assert_eq!(kept(&t), [0, 1, 2, 4, 5, 6]);
        // A row stamped behind, too.
        assert_eq!(kept(&[0.0, 0.1, -5.0, 0.2]), [0, 1, 3]);
        // Rows in order, ties included, are all kept; a NaN never is.
        assert_eq!(kept(&[0.0, 0.0, 1.0, 1.0]), [0, 1, 2, 3]);
        assert_eq!(kept(&[0.0, f64::NAN, 1.0]), [0, 2]);
        assert_eq!(kept(&[]), Vec::<usize>::new());
    }

    #[test]
    fn a_clock_that_went_back_keeps_what_a_row_by_row_check_keeps() {
        // 0.0 .. 1.0, then the clock back to 0.5 for good, at the same rate: dropping the
        // new rows up to 1.0 or the old ones from 0.5 costs the same, and the old are kept.
        let mut t: Vec<f64> = (0..=10).map(|k| k as f64 / 10.0).collect();
        t.extend((5..=20).map(|k| k as f64 / 10.0));
        let greedy: Vec<usize> = {
            let mut last = f64::NEG_INFINITY;
            (0..t.len())
                .filter(|&i| {
                    let ok = t[i] >= last;
                    if ok {
                        last = t[i];
                    }
                    ok
                })
                .collect()
        };
        assert_eq!(kept(&t), greedy);
    }

    proptest::proptest! {
        /// Against every subset of a short log: the rows kept are in order, as many as any
        /// subset in order holds, and the first such subset in row order.
        #[test]
        fn the_rows_kept_are_the_first_longest_run_in_order(
            t in proptest::collection::vec(0u8..6, 0..11)
        ) {
            let t: Vec<f64> = t.into_iter().map(f64::from).collect();
            let n = t.len();
            let mut best: Vec<usize> = Vec::new();
            for mask in 0u32..(1 << n) {
                let idx: Vec<usize> = (0..n).filter(|&i| mask & (1 << i) != 0).collect();
                let in_order = idx.windows(2).all(|w| t[w[0]] <= t[w[1]]);
                if in_order && (idx.len() > best.len() || (idx.len() == best.len() && idx < best)) {
                    best = idx;
                }
            }
            proptest::prop_assert_eq!(kept(&t), best);
        }
    }

    /// A crash the importers fuzz target found: a record of the right kind with no time
    /// field panicked while the times were gathered, before the record's own check.
    #[test]
    fn a_record_without_its_time_is_an_error_not_a_panic() {
        let seq = "range2 0.1 2.9 0.01 -0.02 -0.01 105 0\nrange2\n";
        let e = ranges_sequential("s.txt", seq, &RangeOptions::default()).unwrap_err();
        assert!(e.to_string().starts_with("s.txt:2:"), "{e}");
        let e = wheel_odometry("o.txt", "odom2diff\n").unwrap_err();
        assert!(e.to_string().starts_with("o.txt:1:"), "{e}");
    }

    #[test]
    fn importers_drop_only_the_row_stamped_ahead() {
        let rows: Vec<String> = (0..20)
            .map(|k| {
                let t = if k == 7 { 9_999.0 } else { f64::from(k) / 10.0 };
                format!("{t},{k},0")
            })
            .collect();
        let text = format!("t_s,x_mm,y_mm\n{}\n", rows.join("\n"));
        let (s, r) =
            csv_log("u.csv", &text, LogKind::Uwb, &[], CsvLayout::default()).expect("import");
        let Samples::Uwb(u) = s else { panic!("uwb") };
        assert_eq!(u.len(), 19);
        assert!(u.iter().all(|s| s.p_world_mm.x != 7.0));
        assert_eq!(r.dropped.get(OUT_OF_ORDER), Some(&1));
        // The T265 log: the pose stamped ahead goes, its neighbours stay one session.
        let poses: Vec<String> = (0..20)
            .map(|k| {
                let t = if k == 7 {
                    9_999_000.0
                } else {
                    f64::from(k) * 5.0
                };
                format!("{t},0,0,{},1,0,0,0", -f64::from(k) * 0.001)
            })
            .collect();
        let text = format!(
            "timestamp_ms,translation_x,translation_y,translation_z,rotation_w,rotation_x,rotation_y,rotation_z\n{}\n",
            poses.join("\n")
        );
        let (v, r) = t265("t.csv", &text, &T265Options::default()).expect("import");
        assert_eq!(v.len(), 19);
        assert!(v.iter().all(|s| s.reset == Some(0)));
        assert_eq!(r.dropped.get(OUT_OF_ORDER), Some(&1));
        assert!((v.last().expect("pose").t_s - 0.095).abs() < 1e-12);
    }
}
