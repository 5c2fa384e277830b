//! Generic CSV logs (SPEC §13 `import csv`): columns renamed by a map, headerless or
//! blank-separated files, quoted fields, decimal commas under another separator, a stamp
//! split into seconds and nanoseconds, a quaternion's yaw, wall-clock times.

use super::{field_column, in_order, parse_time, without_bom, yaw_about_z, Report};
use crate::csv::Kind;
use crate::error::{counted, quote, Error};
use crate::types::{is_length, UwbSample};

/// What a generic CSV holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LogKind {
    /// UWB positions.
    Uwb,
    /// VO positions.
    Vo,
}

/// Samples of a generic CSV.
#[derive(Clone, Debug, PartialEq)]
pub enum Samples {
    /// UWB fixes.
    Uwb(Vec<UwbSample>),
    /// VO poses.
    Vo(crate::io::VoLog),
}

/// How a generic CSV is laid out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CsvLayout {
    /// Field separator; `' '` stands for any run of spaces or tabs (a whitespace-separated
    /// text file, trailing blanks allowed).
    pub delimiter: char,
    /// Whether the first line names the columns. Without a header the columns are named
    /// by their 1-based position (`--map t_s=2`).
    pub header: bool,
}

impl Default for CsvLayout {
    fn default() -> Self {
        Self {
            delimiter: ',',
            header: true,
        }
    }
}

/// `line` with its separators turned into commas. A run of blanks between two fields
/// becomes a comma and blanks, the same width, so the columns in errors stay the file's.
/// A field in double quotes (as R's `write.csv` writes names, or a spreadsheet text with
/// the separator in it) loses its quotes to blanks, and the separators and commas inside
/// them to blanks too (to `_` where blanks separate), so that it stays one field of the
/// same width. Where the separator is not a comma, a comma in a field is a decimal comma,
/// as spreadsheets write numbers in many locales (`1,5;2,25`): it becomes a point (in a
/// header's names too, which keeps the columns apart; `--map` still names them as the
/// file does, through [`header_name`]).
fn to_commas(line: &str, delimiter: char) -> String {
    let decimal;
    let line = if delimiter != ',' && line.contains(',') {
        decimal = line.replace(',', ".");
        decimal.as_str()
    } else {
        line
    };
    let unquoted;
    let line = if line.contains('"') {
        let mut quoted = false;
        unquoted = (line.chars())
            .map(|c| match c {
                '"' => {
                    quoted = !quoted;
                    ' '
                }
                ' ' | '\t' if quoted && delimiter == ' ' => '_',
                c if quoted && (c == delimiter || c == ',') => ' ',
                c => c,
            })
            .collect::<String>();
        unquoted.as_str()
    } else {
        line
    };
    match delimiter {
        ',' => line.to_string(),
        ' ' => {
            let body = line.trim_end().len();
            let mut out = String::with_capacity(line.len());
            let (mut in_field, mut prev_blank) = (false, false);
            for (i, c) in line.char_indices() {
                let blank = c == ' ' || c == '\t';
                out.push(if blank && in_field && !prev_blank && i < body {
                    ','
                } else {
                    c
                });
                in_field |= !blank;
                prev_blank = blank;
            }
            out
        }
        d => line.replace(d, ","),
    }
}

/// A column name as [`to_commas`] leaves it in a header whose separator is `delimiter`: the
/// name `--map` gives (`Pos,X`, as the file's header spells it) matched against the name
/// the reader then sees (`Pos.X` in a `;` file, whose commas are decimal; `Pos X` for a
/// quoted `"Pos,X"` in a `,` file; `Pos_X` for a quoted `"Pos X"` in a blank-separated one).
/// A name can hold the separator, a comma where that is the separator, or a blank in a
/// blank-separated file only in quotes, so the quoted form's changes apply to any name.
fn header_name(name: &str, delimiter: char) -> String {
    (name.chars())
        .map(|c| match c {
            ',' if delimiter != ',' => '.',
            ' ' | '\t' if delimiter == ' ' => '_',
            c if c == delimiter || c == ',' => ' ',
            c => c,
        })
        .collect::<String>()
        .trim()
        .to_string()
}

/// An error at the header (line `line_no`, the line `header` once its separators are
/// commas) for the first `--map` pair whose column it does not have: a misspelt name
/// would otherwise surface as a SPEC column missing, far from its cause. `map` holds the
/// names as the header reads ([`header_name`]), `given` as the user wrote them.
fn mapped_columns_exist(
    file: &str,
    line_no: usize,
    header: &str,
    map: &[(String, String)],
    given: &[(String, String)],
    headerless: bool,
) -> Result<(), Error> {
    let names: Vec<&str> = (header.trim_end_matches(['\n', '\r']).split(','))
        .map(str::trim)
        .collect();
    let Some(((to, _), (_, from))) =
        (map.iter().zip(given)).find(|((_, from), _)| !names.contains(&from.as_str()))
    else {
        return Ok(());
    };
    let expected = if headerless {
        format!("a column number from 1 to {}", names.len())
    } else {
        const SHOWN: usize = 8;
        let mut has = (names.iter().take(SHOWN))
            .map(|n| quote(n))
            .collect::<Vec<_>>()
            .join(", ");
        if names.len() > SHOWN {
            has.push_str(&format!(", … ({} in all)", names.len()));
        }
        format!("a column of the header, which has {has}")
    };
    Err(Error::parse(
        file,
        line_no,
        1,
        format!("--map {to}={}: expected {expected}", quote(from)),
    ))
}

/// `--map`'s `(to, from)` pairs as `(from, to)`, as [`rename_header`] and [`named_back`]
/// take them.
fn pairs(map: &[(String, String)]) -> Vec<(&str, &str)> {
    (map.iter())
        .map(|(to, from)| (from.as_str(), to.as_str()))
        .collect()
}

/// A column of a generic CSV, as [`csv_log`] reads it once its name is mapped.
#[derive(Clone, Copy, Debug)]
struct CsvColumn {
    /// Whether the SPEC reader (or the quaternion's conversion) reads it.
    read: bool,
    /// Whether it is the time.
    time: bool,
    /// Its factor to mm if it is a length (`x_m`: 1000).
    length: Option<f64>,
    /// Whether it is the whole seconds (`t_sec`) or the nanoseconds (`t_nanosec`) of a
    /// stamp split in two, as ROS 2 writes one.
    split: Option<SplitStamp>,
}

/// A part of a stamp split over two columns ([`csv_log`]'s `t_sec` and `t_nanosec`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum SplitStamp {
    Sec,
    Nanosec,
}

/// The columns of a generic CSV whose header is `header`, their names mapped by `map`.
fn csv_columns(header: &str, map: &[(String, String)], kind: LogKind) -> Vec<CsvColumn> {
    header
        .trim_end_matches(['\n', '\r'])
        .split(',')
        .map(|name| {
            let name = name.trim();
            let to = map
                .iter()
                .find(|(_, from)| from == name)
                .map_or(name, |(to, _)| to.as_str());
            let split = match to {
                "t_sec" => Some(SplitStamp::Sec),
                "t_nanosec" => Some(SplitStamp::Nanosec),
                _ => None,
            };
            CsvColumn {
                read: split.is_some()
                    || match kind {
                        LogKind::Uwb => crate::io::uwb_reads(to),
                        LogKind::Vo => crate::io::vo_reads(to) || QUATERNION.contains(&to),
                    },
                time: split.is_some() || crate::csv::Spec::req("t", Kind::Time).names(to),
                length: ["x", "y", "z"]
                    .into_iter()
                    .find_map(|axis| crate::csv::length_scale(to, axis)),
                split,
            }
        })
        .collect()
}

/// `text`, the output of `ros2 topic echo --csv`, under the `header` it leaves out (made
/// by `t265`'s `ros2_echo_header`), with each message's stamp (its first two fields, whole
/// seconds and nanoseconds) joined exactly into a `t_s` field added at the line's end, as
/// `import csv` joins a stamp split in two ([`joined_stamp`]); an error at the file's own
/// line.
pub(super) fn ros2_with_stamps(file: &str, header: &str, text: &str) -> Result<String, Error> {
    let unread = CsvColumn {
        read: false,
        time: false,
        length: None,
        split: None,
    };
    let mut columns = vec![unread; header.split(',').count()];
    columns[0].split = Some(SplitStamp::Sec);
    columns[1].split = Some(SplitStamp::Nanosec);
    let mut out = String::with_capacity(text.len() + text.len() / 4 + header.len());
    out.push_str(&with_field(header, "t_s"));
    out.push('\n');
    for (k, line) in text.split_inclusive('\n').enumerate() {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            out.push_str(line);
        } else {
            out.push_str(&with_field(
                line,
                &joined_stamp(file, k + 1, line, &columns)?,
            ));
        }
    }
    Ok(out)
}

/// `e`, an error of a text read with a header line made above its first (a headerless
/// file's), at the file's own line: one line up, the made header's own line 1 kept.
pub(super) fn below_made_header(e: Error) -> Error {
    e.map_parse(|line, msg| (if line > 1 { line - 1 } else { line }, msg))
}

/// `line` (comma-separated, with its line end) with `field` added at its end.
fn with_field(line: &str, field: &str) -> String {
    let body = line.trim_end_matches(['\n', '\r']);
    format!("{body},{field}{}", &line[body.len()..])
}

/// The seconds of the stamp split over the `t_sec` and `t_nanosec` columns of `line`
/// (comma-separated, line `line_no` of `file`), written exactly (`1700000000.005000000`);
/// an error at the cell that is not a whole number of seconds, or of nanoseconds below a
/// second.
fn joined_stamp(
    file: &str,
    line_no: usize,
    line: &str,
    columns: &[CsvColumn],
) -> Result<String, Error> {
    let body = line.trim_end_matches(['\n', '\r']);
    let (mut sec, mut nanosec) = (None, None);
    for (i, (f, c)) in body.split(',').zip(columns).enumerate() {
        let (what, ok) = match c.split {
            Some(SplitStamp::Sec) => ("a whole number of seconds", f.trim().parse::<u64>().ok()),
            Some(SplitStamp::Nanosec) => (
                "a whole number of nanoseconds below 1000000000",
                f.trim().parse::<u64>().ok().filter(|n| *n < 1_000_000_000),
            ),
            None => continue,
        };
        let Some(v) = ok else {
            return Err(Error::parse(
                file,
                line_no,
                field_column(body, ',', i),
                format!("expected {what}, found {}", quote(f.trim())),
            ));
        };
        match c.split {
            Some(SplitStamp::Sec) => sec = Some(v),
            _ => nanosec = Some(v),
        }
    }
    match (sec, nanosec) {
        (Some(s), Some(n)) => Ok(format!("{s}.{n:09}")),
        _ => Err(Error::parse(
            file,
            line_no,
            1,
            "expected the t_sec and t_nanosec columns in this row",
        )),
    }
}

/// A generic CSV log: `map` renames its columns to SPEC §3 names with unit suffixes
/// (`("t_ms", "time")` takes `t_ms` from the column `time`; `("t_s", "2")` the second
/// column of a file without a header), `layout` gives its separator and whether it has a
/// header; a stamp split over two columns, whole seconds and nanoseconds as ROS 2 writes
/// it, is mapped as `t_sec` and `t_nanosec`. Rows holding `nan`, `null` or an empty cell in
/// a column read (one the map or its SPEC name gives the reader) are dropped and counted,
/// and so are
/// rows with a length past [`crate::types::MAX_LENGTH_MM`] (a logger's number for a failed
/// fix, beyond SPEC) and the fewest rows that put the times out of order
/// ([`keep_in_order`](super::keep_in_order)); everything else malformed is an error.
pub fn csv_log(
    file: &str,
    text: &str,
    kind: LogKind,
    map: &[(String, String)],
    layout: CsvLayout,
) -> Result<(Samples, Report), Error> {
    let text = without_bom(text);
    let mut report = Report::default();
    // The names the map gives, as the header reads once its separators are commas; the
    // errors name the columns as given.
    let given = map;
    let map: &[(String, String)] = &(map.iter())
        .map(|(to, from)| (to.clone(), header_name(from, layout.delimiter)))
        .collect::<Vec<_>>();
    // A stamp split over two columns (ROS 2's whole seconds and nanoseconds): joined into
    // a `t_s` column added at the end of each line, so the file's own columns keep their
    // places for the errors.
    let split = ["t_sec", "t_nanosec"].map(|n| map.iter().any(|(to, _)| to == n));
    if split[0] != split[1] {
        return Err(Error::Invalid(format!(
            "{file}: a stamp split in two needs both t_sec and t_nanosec mapped"
        )));
    }
    let split = split[0];
    let mut cleaned = String::with_capacity(text.len() + 64);
    let mut header_seen = !layout.header;
    if !layout.header {
        // Name the columns 1, 2, … after the first data line's fields.
        let first = (text.lines().enumerate())
            .find(|(_, t)| !t.trim().is_empty() && !t.trim().starts_with('#'));
        let n = first.map_or(0, |(_, l)| {
            to_commas(l.trim(), layout.delimiter).split(',').count()
        });
        let names: Vec<String> = (1..=n).map(|i| i.to_string()).collect();
        cleaned.push_str(&names.join(","));
        if split {
            cleaned.push_str(",t_s");
        }
        cleaned.push('\n');
        let at = first.map_or(1, |(k, _)| k + 1);
        mapped_columns_exist(file, at, &names.join(","), map, given, true)?;
    }
    // What each column is once mapped: read or not, the time, a length and its unit.
    let mut columns: Vec<CsvColumn> = if layout.header {
        Vec::new()
    } else {
        let first = cleaned.lines().next().unwrap_or_default();
        csv_columns(first, map, kind)
    };
    for (k, line) in text.split_inclusive('\n').enumerate() {
        let t = line.trim();
        let data = header_seen && !t.is_empty() && !t.starts_with('#');
        let mut line = to_commas(line, layout.delimiter);
        if !header_seen && !t.is_empty() && !t.starts_with('#') {
            header_seen = true;
            mapped_columns_exist(file, k + 1, &line, map, given, false)?;
            columns = csv_columns(&line, map, kind);
            if split {
                line = with_field(&line, "t_s");
            }
        }
        if data {
            report.rows += 1;
            // The cells of the columns read; those of the columns the map leaves unread
            // decide nothing, and a row wider than the header is the reader's to refuse.
            let read = || {
                (line.trim_end_matches(['\n', '\r']).split(','))
                    .map(str::trim)
                    .zip(&columns)
                    .filter(|(_, c)| c.read)
            };
            let no_value = |f: &str| {
                f.is_empty() || f.eq_ignore_ascii_case("nan") || f.eq_ignore_ascii_case("null")
            };
            let bad = read().any(|(f, _)| no_value(f));
            // None but the time: another topic's row, in a PlotJuggler CSV of several.
            let other = bad && read().all(|(f, c)| c.time || f.is_empty());
            // A length no sensor gives: a logger's number for a failed fix (3.4e38).
            let far = read().any(|(f, c)| {
                c.length.is_some_and(|k| {
                    f.parse::<f64>()
                        .is_ok_and(|v| !v.is_nan() && !is_length(v * k))
                })
            });
            if bad || far {
                report.drop(if other {
                    "rows with no value in the columns read (another topic's, say)"
                } else if bad {
                    "rows with nan or an empty cell"
                } else {
                    "rows with a length beyond ±1e15 mm (a logger's value for a failed fix)"
                });
                cleaned.push('\n');
                continue;
            }
            if split {
                line = with_field(&line, &joined_stamp(file, k + 1, &line, &columns)?);
            }
        }
        cleaned.push_str(&line);
    }
    let renamed = wallclock_to_seconds(&rename_header(&cleaned, &pairs(map)), &mut report);
    let renamed = match kind {
        LogKind::Vo => quaternion_yaw(file, &renamed, !layout.header, &mut report)?,
        LogKind::Uwb => renamed,
    };
    let keep = crate::io::Backwards::Keep;
    let read = match kind {
        LogKind::Uwb => crate::io::read_uwb_with(file, &renamed, keep).map(Samples::Uwb),
        LogKind::Vo => crate::io::read_vo_with(file, &renamed, keep).map(Samples::Vo),
    };
    // The header made up for a headerless file is not one of its lines; and when every
    // data row was dropped, the error says so, not that the file has none.
    let all_dropped = report.rows > 0 && report.n_dropped() == report.rows;
    let out = read.map_err(|e| {
        named_back(e, &pairs(given)).map_parse(|line, msg| {
            // Past the header (a header's own error is said as it is).
            let msg = if all_dropped && line > 1 {
                format!(
                    "no usable rows: {} read, all dropped ({})",
                    counted(report.rows, "rows"),
                    report.dropped_text()
                )
            } else {
                msg
            };
            (line, msg)
        })
    });
    let out = if layout.header {
        out
    } else {
        out.map_err(below_made_header)
    }?;
    let out = match out {
        Samples::Uwb(v) => Samples::Uwb(in_order(v, |s| s.t_s, &mut report)),
        Samples::Vo(mut log) => {
            log.samples = in_order(log.samples, |s| s.t_s, &mut report);
            Samples::Vo(log)
        }
    };
    Ok((out, report))
}

/// The columns of an orientation quaternion that [`csv_log`] turns into `yaw_rad`.
const QUATERNION: [&str; 4] = ["quat_w", "quat_x", "quat_y", "quat_z"];

/// A VO log's `quat_w`, `quat_x`, `quat_y`, `quat_z` (an orientation quaternion about a z
/// axis up, as ROS odometry and the flight stacks give it) become an appended `yaw_rad`
/// column: the heading ([`yaw_about_z`]). `text` is returned as it is without them. All four or
/// none; not beside a `yaw_rad`. `headerless`: the first line is a made-up header, not one
/// of the file's (for the line numbers of errors).
fn quaternion_yaw(
    file: &str,
    text: &str,
    headerless: bool,
    report: &mut Report,
) -> Result<String, Error> {
    let mut lines = text.split_inclusive('\n').enumerate();
    let mut out = String::with_capacity(text.len() + text.len() / 8);
    let mut cols = None;
    for (k, line) in lines.by_ref() {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            out.push_str(line);
            continue;
        }
        let names: Vec<&str> = t.split(',').map(str::trim).collect();
        let at: Vec<Option<usize>> = QUATERNION
            .iter()
            .map(|q| names.iter().position(|n| n == q))
            .collect();
        let line_no = k + 1 - usize::from(headerless);
        match at.iter().filter(|c| c.is_some()).count() {
            0 => {
                out.push_str(line);
                out.extend(lines.map(|(_, l)| l));
                return Ok(out);
            }
            4 if names.contains(&"yaw_rad") => {
                return Err(Error::parse(
                    file,
                    line_no,
                    1,
                    "expected yaw_rad or a quaternion (quat_w, quat_x, quat_y, quat_z), \
                     found both: map one",
                ))
            }
            4 => {}
            _ => {
                let missing: Vec<&str> = QUATERNION
                    .iter()
                    .zip(&at)
                    .filter(|(_, c)| c.is_none())
                    .map(|(q, _)| *q)
                    .collect();
                return Err(Error::parse(
                    file,
                    line_no,
                    1,
                    format!(
                        "expected the four columns quat_w, quat_x, quat_y, quat_z of an \
                         orientation quaternion, found no {}",
                        missing.join(", ")
                    ),
                ));
            }
        }
        let body = line.trim_end_matches(['\n', '\r']);
        out.push_str(body);
        out.push_str(",yaw_rad");
        out.push_str(&line[body.len()..]);
        cols = Some(at.iter().map(|c| c.unwrap_or(0)).collect::<Vec<_>>());
        break;
    }
    let Some(cols) = cols else {
        return Ok(out);
    };
    for (k, line) in lines {
        let body = line.trim_end_matches(['\n', '\r']);
        let t = body.trim();
        if t.is_empty() || t.starts_with('#') {
            out.push_str(line);
            continue;
        }
        let fields: Vec<&str> = body.split(',').collect();
        let mut q = [0.0; 4];
        for (i, &c) in cols.iter().enumerate() {
            let cell = fields.get(c).map_or("", |f| f.trim());
            q[i] = match cell.parse::<f64>() {
                Ok(v) if v.is_finite() => v,
                _ => {
                    return Err(Error::parse(
                        file,
                        k + 1 - usize::from(headerless),
                        field_column(body, ',', c),
                        format!(
                            "column {}: expected a number, found {}",
                            QUATERNION[i],
                            quote(cell)
                        ),
                    ));
                }
            };
        }
        let yaw = yaw_about_z(q);
        out.push_str(body);
        out.push_str(&format!(",{yaw:.9}"));
        out.push_str(&line[body.len()..]);
    }
    report
        .notes
        .push("yaw_rad from the quaternion quat_w, quat_x, quat_y, quat_z".into());
    Ok(out)
}

/// A `t_s` column of wall-clock times (`YYYY-MM-DD HH:MM:SS.fff`) becomes seconds since
/// its first row; numeric times are left alone.
fn wallclock_to_seconds(text: &str, report: &mut Report) -> String {
    let mut lines = text.split_inclusive('\n');
    let mut out = String::with_capacity(text.len());
    let mut col = None;
    for line in lines.by_ref() {
        out.push_str(line);
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        col = t.split(',').position(|h| h.trim() == "t_s");
        break;
    }
    let Some(col) = col else {
        out.extend(lines);
        return out;
    };
    let mut t0 = None;
    let mut converted = false;
    for line in lines {
        let body = line.trim_end_matches(['\n', '\r']);
        let mut f: Vec<String> = body.split(',').map(str::to_string).collect();
        if let Some(cell) = f.get_mut(col) {
            if cell.trim().parse::<f64>().is_err() {
                if let Some(t) = parse_time(cell) {
                    *cell = format!("{:.6}", t - *t0.get_or_insert(t));
                    converted = true;
                }
            }
        }
        out.push_str(&f.join(","));
        out.push_str(&line[body.len()..]);
    }
    if converted {
        report.t0_abs = t0;
        report
            .notes
            .push("wall-clock times converted to seconds".into());
    }
    out
}

/// Rewrites the header line's column names (`from` → `to`), leaving the rest untouched.
pub fn rename_header(text: &str, map: &[(&str, &str)]) -> String {
    let mut out = String::with_capacity(text.len());
    let mut done = false;
    for line in text.split_inclusive('\n') {
        let t = line.trim();
        if done || t.is_empty() || t.starts_with('#') {
            out.push_str(line);
            continue;
        }
        done = true;
        let ending = &line[line.trim_end_matches(['\n', '\r']).len()..];
        let names: Vec<String> = line
            .trim_end_matches(['\n', '\r'])
            .split(',')
            .map(|n| {
                let n = n.trim();
                map.iter()
                    .find(|(f, _)| *f == n)
                    .map_or_else(|| n.to_string(), |(_, to)| to.to_string())
            })
            .collect();
        out.push_str(&names.join(","));
        out.push_str(ending);
    }
    out
}

/// `e`, an error of a log read with its header renamed by `map` ([`rename_header`]'s
/// `(from, to)` pairs), with the column it names by the log's own name: `column t_ms:`
/// of a header `timestamp_ms` read as `t_ms` is said as `column timestamp_ms:`.
pub(super) fn named_back(e: Error, map: &[(&str, &str)]) -> Error {
    e.map_parse(|line, msg| {
        let named = (msg.strip_prefix("column "))
            .and_then(|rest| rest.split_once(": "))
            .and_then(|(name, tail)| {
                let (from, _) = map.iter().find(|(_, to)| *to == name)?;
                Some(format!("column {from}: {tail}"))
            });
        (line, named.unwrap_or(msg))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::import::tests::mapping;
    use crate::types::p2;

    /// Only the cells of the columns read decide whether a row is dropped: an empty cell
    /// of a column the map leaves unread drops none (before session 46 it dropped the
    /// row, and so every row of a PlotJuggler CSV of several topics), and a row with no
    /// value but its time in the columns read is another topic's, said as such.
    #[test]
    fn a_csv_row_is_dropped_only_for_the_cells_read() {
        let uwb = |text: &str, m: &[(String, String)]| {
            let (s, r) =
                csv_log("c.csv", text, LogKind::Uwb, m, CsvLayout::default()).expect("imports");
            let Samples::Uwb(u) = s else { panic!("uwb") };
            (u.len(), r.dropped_text())
        };
        let m = mapping(&[("t_s", "time"), ("x_mm", "x"), ("y_mm", "y")]);
        let noted = "time,x,y,note\n0,1,2,\n0.1,1,2,ok\n0.2,nan,2,\n0.3,1,,ok\n";
        assert_eq!(
            uwb(noted, &m),
            (2, "2 rows with nan or an empty cell".to_string())
        );
        // A PlotJuggler CSV of a Pozyx topic and the T265's odometry.
        let (p, o) = (
            "/pozyx/pose/position",
            "/camera/odom/sample/pose/pose/position",
        );
        let pj = format!(
            "__time,{p}/x,{p}/y,{o}/x,{o}/y\n1.00,1,2,,\n1.01,,,5,6\n1.02,,,5,6\n\
             1.04,1.1,2,,\n1.05,,,5,6\n"
        );
        let m = mapping(&[
            ("t_s", "__time"),
            ("x_m", &format!("{p}/x")),
            ("y_m", &format!("{p}/y")),
        ]);
        assert_eq!(
            uwb(&pj, &m),
            (
                2,
                "3 rows with no value in the columns read (another topic's, say)".to_string()
            )
        );
        // Headerless: the columns read are those mapped by their number.
        let cols = mapping(&[("t_s", "1"), ("x_mm", "3"), ("y_mm", "4")]);
        let (s, r) = csv_log(
            "c.txt",
            "0,,1,2\n1,,3,4\n2,x,,4\n",
            LogKind::Uwb,
            &cols,
            CsvLayout {
                delimiter: ',',
                header: false,
            },
        )
        .expect("imports");
        let Samples::Uwb(u) = s else { panic!("uwb") };
        assert_eq!((u.len(), r.n_dropped()), (2, 1));
        // A VO's quaternion is read: a row without it is dropped.
        let vo = "t_s,x_mm,y_mm,qw,qx,qy,qz,other\n0,0,0,1,0,0,0,\n0.1,0,0,,,,,x\n";
        let m = mapping(&[
            ("quat_w", "qw"),
            ("quat_x", "qx"),
            ("quat_y", "qy"),
            ("quat_z", "qz"),
        ]);
        let (s, r) = csv_log("v.csv", vo, LogKind::Vo, &m, CsvLayout::default()).expect("imports");
        let Samples::Vo(v) = s else { panic!("vo") };
        assert_eq!(
            (v.samples.len(), r.dropped_text().as_str()),
            (1, "1 row with nan or an empty cell")
        );
        // A row wider than its header is the reader's error, not a row dropped.
        let m = mapping(&[("t_s", "time"), ("x_mm", "x"), ("y_mm", "y")]);
        let e = csv_log(
            "c.csv",
            "time,x,y\n0,1,2,\n",
            LogKind::Uwb,
            &m,
            CsvLayout::default(),
        )
        .unwrap_err()
        .to_string();
        assert_eq!(e, "c.csv:2:7: expected 3 fields as in the header, found 4");
    }

    /// A stamp split over two columns, as `ros2 topic echo --csv` writes a message's
    /// (whole seconds, nanoseconds): mapped as `t_sec` and `t_nanosec`, joined exactly;
    /// the file's columns keep their places in errors; one without the other is refused.
    #[test]
    fn a_stamp_split_in_seconds_and_nanoseconds_is_joined() {
        let pose = "1700000000,5000000,map,1.5,2.0,0.3,0.0,0.0,0.0,1.0\n\
                    1700000000,42000000,map,1.6,2.0,0.3,0.0,0.0,0.0,1.0\n\
                    1700000001,0,map,1.7,2.0,0.3,0.0,0.0,0.0,1.0\n";
        let m = mapping(&[
            ("t_sec", "1"),
            ("t_nanosec", "2"),
            ("x_m", "4"),
            ("y_m", "5"),
        ]);
        let headerless = CsvLayout {
            delimiter: ',',
            header: false,
        };
        let uwb = |text: &str, m: &[(String, String)], layout| {
            csv_log("p.csv", text, LogKind::Uwb, m, layout).map(|(s, _)| {
                let Samples::Uwb(u) = s else { panic!("uwb") };
                u
            })
        };
        let u = uwb(pose, &m, headerless).expect("imports");
        let t: Vec<f64> = u.iter().map(|s| s.t_s).collect();
        assert_eq!(t, [1_700_000_000.005, 1_700_000_000.042, 1_700_000_001.0]);
        assert_eq!(u[1].p_world_mm, p2(1600.0, 2000.0));
        // With a header too.
        let named = format!("sec,nanosec,frame,x,y,z,qx,qy,qz,qw\n{pose}");
        let m2 = mapping(&[
            ("t_sec", "sec"),
            ("t_nanosec", "nanosec"),
            ("x_m", "x"),
            ("y_m", "y"),
        ]);
        assert_eq!(uwb(&named, &m2, CsvLayout::default()).expect("named"), u);
        let e =
            |text: &str, m: &[(String, String)]| uwb(text, m, headerless).unwrap_err().to_string();
        assert_eq!(
            e(&pose.replace("42000000", "4200000000"), &m),
            "p.csv:2:12: expected a whole number of nanoseconds below 1000000000, found \
             \"4200000000\""
        );
        assert_eq!(
            e(&pose.replace(",1.6,", ",1.x,"), &m),
            "p.csv:2:25: column 4: expected a finite number, found \"1.x\""
        );
        assert_eq!(
            e(pose, &m[1..]),
            "p.csv: a stamp split in two needs both t_sec and t_nanosec mapped"
        );
    }

    #[test]
    fn generic_csv_with_mapping_nan_rows_and_delimiter() {
        let text = "time;posX;posY\n0.0;1.0;2.0\n0.1;nan;2.0\n0.2;1.1;2.1\n0.15;1;1\n";
        let map = mapping(&[("t_s", "time"), ("x_m", "posX"), ("y_m", "posY")]);
        let semi = CsvLayout {
            delimiter: ';',
            header: true,
        };
        let (s, r) = csv_log("g.csv", text, LogKind::Uwb, &map, semi).expect("import");
        let Samples::Uwb(u) = s else { panic!("uwb") };
        assert_eq!(u.len(), 2);
        assert_eq!(u[1].p_world_mm, p2(1100.0, 2100.0));
        assert_eq!(r.n_dropped(), 2);
        // A logger's 3.4e38 for a failed fix, in metres: the row dropped and counted.
        let far = "time;posX;posY\n0.0;1.0;2.0\n0.1;3.4028235e38;2.0\n0.2;1.1;2.1\n";
        let (s, r) = csv_log("g.csv", far, LogKind::Uwb, &map, semi).expect("import");
        let Samples::Uwb(u) = s else { panic!("uwb") };
        assert_eq!(u.len(), 2);
        assert_eq!(
            r.dropped_text(),
            "1 row with a length beyond ±1e15 mm (a logger's value for a failed fix)"
        );
        let headerless = CsvLayout {
            delimiter: ',',
            header: false,
        };
        let cols = mapping(&[("t_s", "1"), ("x_mm", "2"), ("y_mm", "3")]);
        let (s, r) = csv_log(
            "g.csv",
            "0,1,2\n1,2,-1e300\n2,3,4\n",
            LogKind::Uwb,
            &cols,
            headerless,
        )
        .expect("import");
        let Samples::Uwb(u) = s else { panic!("uwb") };
        assert_eq!((u.len(), r.n_dropped()), (2, 1));
        let e = csv_log("g.csv", "time;posX\n0;1\n", LogKind::Uwb, &map, semi)
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "g.csv:1:1: --map y_m=\"posY\": expected a column of the header, which has \
             \"time\", \"posX\""
        );
        // The column is named as the file names it, not as it was mapped.
        let e = csv_log("g.csv", "time;posX;posY\n0;1;x\n", LogKind::Uwb, &map, semi)
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "g.csv:2:5: column posY: expected a finite number, found \"x\""
        );
        let e = csv_log("g.csv", "# a note\n0,1\n", LogKind::Uwb, &cols, headerless)
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "g.csv:2:1: --map y_mm=\"3\": expected a column number from 1 to 2"
        );
        let e = csv_log("g.csv", "0,1,2\n1,x,3\n", LogKind::Uwb, &cols, headerless)
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "g.csv:2:3: column 2: expected a finite number, found \"x\""
        );
    }

    /// ROS odometry (`rostopic echo -p`), its quaternion mapped: the yaw about z, of a
    /// quaternion of any length; all four or none, not beside a yaw_rad; a bad cell named.
    #[test]
    fn a_quaternion_gives_the_vo_yaw() {
        let header = "%time,field.pose.pose.position.x,field.pose.pose.position.y,\
                      field.pose.pose.orientation.x,field.pose.pose.orientation.y,\
                      field.pose.pose.orientation.z,field.pose.pose.orientation.w";
        let (yaw, k) = (0.3f64, 2.0);
        let (sz, cz) = ((yaw / 2.0).sin(), (yaw / 2.0).cos());
        let text = format!(
            "{header}\n1700000000000000000,1.0,0.5,0,0,{sz},{cz}\n\
             1700000000005000000,1.001,0.5,0,0,{},{}\n",
            k * sz,
            k * cz
        );
        let mut map = mapping(&[
            ("t_ns", "%time"),
            ("x_m", "field.pose.pose.position.x"),
            ("y_m", "field.pose.pose.position.y"),
            ("quat_x", "field.pose.pose.orientation.x"),
            ("quat_y", "field.pose.pose.orientation.y"),
            ("quat_z", "field.pose.pose.orientation.z"),
            ("quat_w", "field.pose.pose.orientation.w"),
        ]);
        let (s, r) =
            csv_log("odom.csv", &text, LogKind::Vo, &map, CsvLayout::default()).expect("import");
        let Samples::Vo(v) = s else { panic!("vo") };
        assert_eq!(v.samples.len(), 2);
        for s in &v.samples {
            assert!((s.yaw_rad.expect("yaw") - yaw).abs() < 1e-9, "{s:?}");
        }
        assert_eq!(v.samples[0].p_vo_mm, p2(1000.0, 500.0));
        assert!(r.notes.iter().any(|n| n.contains("quaternion")), "{r:?}");
        // A cell that is no number is named by line and column.
        let bad = text.replacen(&format!(",{sz},"), ",x,", 1);
        let e = csv_log("odom.csv", &bad, LogKind::Vo, &map, CsvLayout::default())
            .unwrap_err()
            .to_string();
        // Its column: after `1700000000000000000,1.0,0.5,0,0,`.
        assert!(
            e.starts_with("odom.csv:2:33:")
                && e.contains("column quat_z: expected a number, found \"x\""),
            "{e}"
        );
        // Three of the four.
        map.retain(|(to, _)| to != "quat_w");
        let e = csv_log("odom.csv", &text, LogKind::Vo, &map, CsvLayout::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("odom.csv:1:1:") && e.contains("found no quat_w"),
            "{e}"
        );
        // And beside a yaw_rad.
        map.push(("quat_w".into(), "field.pose.pose.orientation.w".into()));
        let with_yaw = text
            .replacen("%time,", "%time,yaw,", 1)
            .replace("000000,", "000000,0.1,");
        map.push(("yaw_rad".into(), "yaw".into()));
        let e = csv_log(
            "odom.csv",
            &with_yaw,
            LogKind::Vo,
            &map,
            CsvLayout::default(),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("found both: map one"), "{e}");
    }

    // Real lines of ../shared/data/tuc-labyrinth/Indoor_UWB_GT.txt (CC BY-SA 4.0):
    // blank-separated, trailing blank, no header.
    const GT: &str = "point2 0.127943992614746 1.65205474853516 2.2191780090332 0 0 0 0 \n\
                      point2 0.255912780761719 1.65205474853516 2.2191780090332 0 0 0 0 \n\
                      point2 29.9021980762482 0.1763950791323 0.354996161516054 0 0 0 0 \n";

    #[test]
    fn headerless_blank_separated_columns_by_position() {
        let map = mapping(&[("t_s", "2"), ("x_m", "3"), ("y_m", "4")]);
        let blanks = CsvLayout {
            delimiter: ' ',
            header: false,
        };
        let (s, r) = csv_log("gt.txt", GT, LogKind::Uwb, &map, blanks).expect("import");
        let Samples::Uwb(u) = s else { panic!("uwb") };
        assert_eq!((u.len(), r.rows, r.n_dropped()), (3, 3, 0));
        assert_eq!(u[2].t_s, 29.9021980762482);
        assert!((u[2].p_world_mm - p2(176.395_079_132_3, 354.996_161_516_054)).norm() < 1e-9);
        // Runs of blanks and tabs are one separator; errors name the file's own line and
        // column.
        let bad = "point2  0.1\t1.0 2.0 \npoint2 0.2 1.0  x\n";
        let e = csv_log("gt.txt", bad, LogKind::Uwb, &map, blanks)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("gt.txt:2:17:"), "{e}");
        assert_eq!(to_commas("a  b\t c \n", ' '), "a, b, c \n");
    }

    #[test]
    fn header_renaming() {
        assert_eq!(
            rename_header("# c\ntime,X\n1,2\n", &[("time", "t_s"), ("X", "x_m")]),
            "# c\nt_s,x_m\n1,2\n"
        );
    }
}
