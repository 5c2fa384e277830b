//! Converters from what real sensors and tools write to the SPEC §3 samples: Pozyx tag
//! exports, T265 pose logs, generic CSV with renamed columns, and raw UWB ranges (wide rows
//! or one range per line) multilaterated with outlier rejection. Pure functions of text;
//! every malformed line is an error naming file, line and column, except the rows a real
//! log legitimately holds and that cannot be used (NaN, a missing field, a time out of
//! order), which are dropped and counted.

use std::collections::BTreeMap;

use crate::csv::{read, Kind, Spec};
use crate::error::{counted, quote, Error};
use crate::multilat::{self, Anchor};
use crate::types::{is_length, p2, UwbSample, VoSample, P2};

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

/// Pozyx tag log as the Pozyx tools export it: `id;x;y;z;time`, semicolon-separated, mm,
/// wall-clock time, several tags in one file. Without `tag`, the tag with most rows is taken
/// (and named in the report). `t_s` counts from the first record of the chosen tag. The
/// fewest rows that put the times out of order are dropped and counted ([`keep_in_order`]).
pub fn pozyx(file: &str, text: &str, tag: Option<&str>) -> Result<(Vec<UwbSample>, Report), Error> {
    let mut rows: Vec<(String, f64, f64, f64, f64, usize)> = Vec::new();
    let mut header = None;
    for (k, raw) in text.lines().enumerate() {
        let line_no = k + 1;
        let line = raw.trim().trim_start_matches('\u{feff}');
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let f: Vec<&str> = line.split(';').map(str::trim).collect();
        let Some(h) = &header else {
            let names: Vec<String> = f.iter().map(|s| s.to_ascii_lowercase()).collect();
            let find = |n: &str| names.iter().position(|x| x == n);
            match (find("id"), find("x"), find("y"), find("z"), find("time")) {
                (Some(i), Some(x), Some(y), Some(z), Some(t)) => header = Some([i, x, y, z, t]),
                _ => {
                    return Err(Error::parse(
                        file,
                        line_no,
                        1,
                        format!(
                            "expected the Pozyx header id;x;y;z;time, found {}",
                            quote(line)
                        ),
                    ))
                }
            }
            continue;
        };
        let col = |i: usize| field_column(line, ';', i);
        let width = h.iter().max().copied().unwrap_or(0) + 1;
        if f.len() < width {
            return Err(Error::parse(
                file,
                line_no,
                line.chars().count() + 1,
                format!(
                    "expected {width} fields separated by ';', found {}",
                    f.len()
                ),
            ));
        }
        // Pozyx lengths are in mm; past the readers' bound is refused as they refuse it.
        let num = |i: usize, name: &str| -> Result<f64, Error> {
            let v = f[i].parse::<f64>().ok().filter(|v| v.is_finite());
            let fail = |message| Error::parse(file, line_no, col(i), message);
            match v {
                Some(v) if !is_length(v) => Err(fail(crate::csv::beyond_bound(name, f[i]))),
                Some(v) => Ok(v),
                None => Err(fail(format!(
                    "column {name}: expected a finite number, found {}",
                    quote(f[i])
                ))),
            }
        };
        let t = parse_time(f[h[4]]).ok_or_else(|| {
            Error::parse(
                file,
                line_no,
                col(h[4]),
                format!(
                    "column time: expected YYYY-MM-DD HH:MM:SS.fff, found {}",
                    quote(f[h[4]])
                ),
            )
        })?;
        rows.push((
            f[h[0]].to_string(),
            num(h[1], "x")?,
            num(h[2], "y")?,
            num(h[3], "z")?,
            t,
            line_no,
        ));
    }
    if header.is_none() {
        return Err(Error::parse(
            file,
            1,
            1,
            "expected the Pozyx header id;x;y;z;time, found an empty file",
        ));
    }
    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    for r in &rows {
        *counts.entry(r.0.as_str()).or_default() += 1;
    }
    let mut report = Report {
        rows: rows.len(),
        ..Report::default()
    };
    let chosen = match tag {
        Some(t) => {
            if !counts.contains_key(t) {
                let known: Vec<&str> = counts.keys().copied().collect();
                return Err(Error::Invalid(format!(
                    "{file}: tag {} not found; the file has {}",
                    quote(t),
                    known.join(", ")
                )));
            }
            t.to_string()
        }
        None => {
            let best = counts
                .iter()
                .max_by_key(|(_, &n)| n)
                .map(|(t, _)| t.to_string());
            let best = best.ok_or_else(|| Error::parse(file, 2, 1, crate::csv::NO_DATA_ROWS))?;
            if counts.len() > 1 {
                report.notes.push(format!(
                    "{} tags in the file; took {best} ({} rows); choose with --tag",
                    counts.len(),
                    counts[best.as_str()]
                ));
            }
            best
        }
    };
    let mine = rows.iter().filter(|r| r.0 == chosen).collect();
    let mut out = Vec::new();
    let mut t0 = None;
    for (_, x, y, z, t, _) in in_order(mine, |r| r.4, &mut report) {
        let base = *t0.get_or_insert(*t);
        report.t0_abs = Some(base);
        out.push(UwbSample {
            t_s: t - base,
            p_world_mm: p2(*x, *y),
            z_mm: Some(*z),
            quality: None,
        });
    }
    for (id, n) in &counts {
        if *id != chosen {
            report.add(&format!("rows of other tag {id}"), *n);
        }
    }
    Ok((out, report))
}

/// The T265 pose, mapped to the plane: (x_mm, y_mm, z_mm, yaw_rad). The T265 frame has x
/// right, y up, z backwards; the plane has x forward, y left, z up.
pub fn t265_planar(t_m: [f64; 3], q_wxyz: [f64; 4]) -> (f64, f64, f64, f64) {
    let [w, qx, qy, qz] = q_wxyz;
    let bz = [
        2.0 * (qx * qz + w * qy),
        2.0 * (qy * qz - w * qx),
        1.0 - 2.0 * (qx * qx + qy * qy),
    ];
    let (fwd_x, fwd_z) = (-bz[0], -bz[2]);
    (
        -t_m[2] * 1000.0,
        -t_m[0] * 1000.0,
        t_m[1] * 1000.0,
        (-fwd_x).atan2(-fwd_z),
    )
}

/// A ROS pose (REP 103: x forward, y left, z up, as `realsense-ros` publishes the T265's
/// odometry), mapped to the plane: (x_mm, y_mm, z_mm, yaw_rad), the yaw about z.
pub fn ros_planar(t_m: [f64; 3], q_wxyz: [f64; 4]) -> (f64, f64, f64, f64) {
    (
        t_m[0] * 1000.0,
        t_m[1] * 1000.0,
        t_m[2] * 1000.0,
        yaw_about_z(q_wxyz),
    )
}

/// The heading about a z axis up of the orientation quaternion `q_wxyz`,
/// `atan2(2(wz + xy), w² + x² − y² − z²)`, which does not need it to be of unit length.
fn yaw_about_z([w, x, y, z]: [f64; 4]) -> f64 {
    (2.0 * (w * z + x * y)).atan2(w * w + x * x - y * y - z * z)
}

/// The ROS message fields [`t265`] reads from a ROS log, by the end of their column's name
/// (`rostopic echo -p` writes `field.pose.pose.position.x` for an `Odometry`,
/// `field.pose.position.x` for a `PoseStamped`), and the names it reads them as.
const ROS_FIELDS: [(&str, &str); 7] = [
    ("pose.position.x", "translation_x_m"),
    ("pose.position.y", "translation_y_m"),
    ("pose.position.z", "translation_z_m"),
    ("pose.orientation.w", "rotation_w"),
    ("pose.orientation.x", "rotation_x"),
    ("pose.orientation.y", "rotation_y"),
    ("pose.orientation.z", "rotation_z"),
];

/// The time columns of a ROS log, the first found taken: the message's own stamp (ns) as
/// `rostopic echo -p` writes it, then when it was recorded (ns), then PlotJuggler's time
/// (s).
const ROS_TIMES: [(&str, &str); 4] = [
    ("field.header.stamp", "t_ns"),
    ("header.stamp", "t_ns"),
    ("%time", "t_ns"),
    ("__time", "t_s"),
];

/// realsense-ros's default `linear_accel_cov`: the odometry it publishes for a T265 has
/// the pose covariance `linear_accel_cov × 10^(3 − tracker_confidence)` on its diagonal
/// (`base_realsense_node.cpp`, `pose_callback`), 0.01 at confidence 3 to 10 at 0.
pub const LINEAR_ACCEL_COV: f64 = 0.01;

/// How [`t265`] reads a log.
#[derive(Clone, Debug, PartialEq)]
pub struct T265Options {
    /// A jump between two poses larger than this (mm) is a relocalisation and starts a
    /// new session (`reset` + 1).
    pub jump_mm: f64,
    /// A ROS log: the pose to read, by the start of its columns' names
    /// (`/camera/odom/sample`); a PlotJuggler CSV of several topics has several. `None`:
    /// the first in the header.
    pub pose: Option<String>,
    /// A ROS odometry: realsense-ros's `linear_accel_cov`, by which the tracker
    /// confidence is read from the pose covariance ([`LINEAR_ACCEL_COV`]). `None`: the
    /// default, and a covariance not of that form (another driver's) gives no confidence,
    /// with a note; given, such a covariance is an error.
    pub linear_accel_cov: Option<f64>,
}

impl Default for T265Options {
    fn default() -> Self {
        Self {
            jump_mm: 250.0,
            pose: None,
            linear_accel_cov: None,
        }
    }
}

impl T265Options {
    /// Checks that [`t265`] can run with these options: a positive jump (an infinite one
    /// splits no session) and a positive, finite `linear_accel_cov`.
    pub fn check(&self) -> Result<(), InvalidOption> {
        check_jump_mm(self.jump_mm)?;
        match self.linear_accel_cov {
            Some(c) => InvalidOption::unless(
                c > 0.0 && c.is_finite(),
                "linear_accel_cov",
                "a positive finite number",
                c,
            ),
            None => Ok(()),
        }
    }
}

/// The tracker confidence (0–3) that realsense-ros's pose covariance `cov` stands for,
/// `cov = linear_accel_cov × 10^(3 − confidence)` ([`LINEAR_ACCEL_COV`]), to within the
/// rounding of a printed number; `None` for a covariance not of that form.
pub fn realsense_ros_confidence(cov: f64, linear_accel_cov: f64) -> Option<f64> {
    let c = 3.0 - (cov / linear_accel_cov).log10();
    let level = c.round();
    ((c - level).abs() < 1e-3 && (0.0..=3.0).contains(&level)).then_some(level)
}

/// The columns of a ROS pose log that [`t265`] reads, found by [`ros_columns`].
struct RosLog {
    /// The renaming that reads them as a T265 log's.
    renames: Vec<(String, &'static str)>,
    /// The pose read, by its columns' start (`field.pose.pose`), and the others the
    /// header has.
    pose: String,
    others: Vec<String>,
    /// The column of the pose covariance's first element, if there is one.
    covariance: Option<String>,
    /// Whether the log is PlotJuggler's (its time `__time`), whose CSV of several topics
    /// has rows of other topics, with this pose's cells empty.
    plotjuggler: bool,
}

/// The name [`t265`] reads a ROS log's pose covariance under.
const ROS_COVARIANCE: &str = "ros_pose_covariance";

/// The stamp of a ROS 2 message as [`ros2_echo_header`] names it: whole seconds and
/// nanoseconds.
const ROS2_SEC: &str = "header.stamp.sec";
const ROS2_NANOSEC: &str = "header.stamp.nanosec";

/// The header that `ros2 topic echo --csv` leaves out, when `text` is its output for one
/// of the messages [`t265`] reads: each message a line of its fields in their order, arrays
/// flattened, no names. The message is told by its number of fields, with a first line
/// whose first two are the stamp's integers: `nav_msgs/Odometry` 89 (the stamp, the two
/// frame ids, the pose, its covariance, the twist and its covariance),
/// `geometry_msgs/PoseWithCovarianceStamped` 46, `geometry_msgs/PoseStamped` 10. The names
/// are `rostopic echo -p`'s without its `field.` (`pose.pose.position.x`,
/// `pose.covariance0`), so that [`ros_columns`] finds them as in a ROS 1 log.
fn ros2_echo_header(text: &str) -> Option<(String, &'static str)> {
    let first = (text.lines().map(str::trim)).find(|l| !l.is_empty() && !l.starts_with('#'))?;
    let fields: Vec<&str> = first.split(',').map(str::trim).collect();
    let integer = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    if fields.len() < 10 || !integer(fields[0]) || !integer(fields[1]) {
        return None;
    }
    let pose = |pre: &'static str| {
        ["position.x", "position.y", "position.z"]
            .into_iter()
            .chain([
                "orientation.x",
                "orientation.y",
                "orientation.z",
                "orientation.w",
            ])
            .map(move |n| format!("{pre}{n}"))
    };
    let covariance = |pre: &'static str| (0..36).map(move |i| format!("{pre}covariance{i}"));
    let mut names: Vec<String> = vec![
        ROS2_SEC.into(),
        ROS2_NANOSEC.into(),
        "header.frame_id".into(),
    ];
    let message = match fields.len() {
        89 => {
            names.push("child_frame_id".into());
            names.extend(pose("pose.pose."));
            names.extend(covariance("pose."));
            for part in ["linear", "angular"] {
                names.extend(["x", "y", "z"].map(|a| format!("twist.twist.{part}.{a}")));
            }
            names.extend(covariance("twist."));
            "nav_msgs/Odometry"
        }
        46 => {
            names.extend(pose("pose.pose."));
            names.extend(covariance("pose."));
            "geometry_msgs/PoseWithCovarianceStamped"
        }
        10 => {
            names.extend(pose("pose."));
            "geometry_msgs/PoseStamped"
        }
        _ => return None,
    };
    Some((names.join(","), message))
}

/// The columns that read a ROS pose log (`rostopic echo -p` of `nav_msgs/Odometry` or
/// `geometry_msgs/PoseStamped`, or PlotJuggler's CSV of one or several topics, whose paths
/// have slashes) as a T265 log: a pose's columns (a column whose name ends in
/// `pose.position.x` starts one: the first, or the first whose name starts with
/// `want`), each of [`ROS_FIELDS`] of that pose, the time from the first of [`ROS_TIMES`]
/// there is, and the pose's covariance (`covariance0` as `rostopic` names it,
/// `covariance[0;0]` as PlotJuggler does, `covariance/0` as its older releases did) where
/// it has one. `Ok(None)` when the header
/// names no `pose.position.x`; an error when none of its poses starts with `want`.
fn ros_columns(file: &str, text: &str, want: Option<&str>) -> Result<Option<RosLog>, Error> {
    let Some((line, header)) = (text.lines().enumerate())
        .map(|(i, l)| (i + 1, l.trim()))
        .find(|(_, l)| !l.is_empty() && !l.starts_with('#'))
    else {
        return Ok(None);
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    // PlotJuggler writes the fields' paths with slashes.
    let dotted: Vec<String> = names.iter().map(|n| n.replace('/', ".")).collect();
    // Each pose: its `position.x` column and the start its fields' names share.
    let poses: Vec<(usize, &str)> = (dotted.iter().enumerate())
        .filter_map(|(i, n)| {
            let stem = n.strip_suffix("pose.position.x")?;
            (stem.is_empty() || stem.ends_with('.')).then_some((i, stem))
        })
        .collect();
    if poses.is_empty() {
        return Ok(None);
    }
    // A pose by its columns' start, as the log names them: `.position.x` off the first.
    let label = |i: usize| names[i][..names[i].len() - ".position.x".len()].to_string();
    let chosen = match want {
        None => 0,
        Some(w) => (poses.iter().position(|&(i, _)| names[i].starts_with(w))).ok_or_else(|| {
            let all: Vec<String> = poses.iter().map(|&(i, _)| label(i)).collect();
            Error::parse(
                file,
                line,
                1,
                format!(
                    "no pose whose columns start with {}: expected one of {}",
                    quote(w),
                    all.join(", ")
                ),
            )
        })?,
    };
    let (x, stem) = poses[chosen];
    let column = |suffix: &str| {
        (dotted.iter())
            .position(|n| n.strip_prefix(stem) == Some(suffix))
            .map(|i| names[i].to_string())
    };
    let mut renames: Vec<(String, &'static str)> = ROS_FIELDS
        .iter()
        .filter_map(|(suffix, to)| column(suffix).map(|n| (n, *to)))
        .collect();
    let stamp = ROS_TIMES.into_iter().find(|(t, _)| names.contains(t));
    renames.extend(stamp.map(|(t, to)| (t.to_string(), to)));
    let covariance = ["covariance0", "covariance[0;0]", "covariance.0"]
        .into_iter()
        .find_map(column);
    renames.extend(covariance.clone().map(|n| (n, ROS_COVARIANCE)));
    Ok(Some(RosLog {
        renames,
        pose: label(x),
        others: (poses.iter().enumerate())
            .filter(|&(k, _)| k != chosen)
            .map(|(_, &(i, _))| label(i))
            .collect(),
        covariance,
        plotjuggler: stamp.is_some_and(|(t, _)| t == "__time"),
    }))
}

/// `e`, an error of a ROS pose log read under the names of [`ros_columns`] (its columns
/// already named back, [`named_back`]): a column it lacks by the end of the name looked
/// for.
fn in_ros_names(e: Error) -> Error {
    e.map_parse(|line, mut msg| {
        for (suffix, to) in ROS_FIELDS {
            msg = msg.replace(
                &format!("expected {to} in the header"),
                &format!("expected a column whose name ends in {suffix} in the header"),
            );
        }
        msg = msg.replace(
            "expected t_s, t_ms, t_us or t_ns in the header",
            "expected field.header.stamp, header.stamp, %time (ns) or __time (s) in the header",
        );
        (line, msg)
    })
}

/// T265 pose log, one pose a row, as librealsense's pose stream gives it: a time column
/// (`timestamp_ms`, or `t_s`/`t_ms`/`t_us`/`t_ns`), `translation_x`, `translation_y`,
/// `translation_z` (m, or with a `_m`/`_mm` suffix), `rotation_w`, `rotation_x`,
/// `rotation_y`, `rotation_z`, optional `tracker_confidence` (0–3), in the T265's own axes
/// ([`t265_planar`]); or as `realsense-ros` publishes it and `rostopic echo -p`,
/// PlotJuggler or `ros2 topic echo --csv` (headerless) writes it (an `Odometry` or
/// `PoseStamped` topic, its columns found by the ends of their names, in ROS axes,
/// [`ros_planar`]; the pose of `opt.pose`). A ROS odometry's
/// tracker confidence is read from its pose covariance
/// ([`realsense_ros_confidence`]). In a PlotJuggler CSV, rows with none of the pose's
/// values (another topic's) are counted and skipped. A jump between two poses
/// larger than `opt.jump_mm` is a relocalisation and starts a new session (`reset` + 1).
pub fn t265(file: &str, text: &str, opt: &T265Options) -> Result<(Vec<VoSample>, Report), Error> {
    opt.check().map_err(|e| refused(file, e))?;
    let text = without_bom(text);
    // `ros2 topic echo --csv`: its header made, one line above the file's first.
    let ros2 = match ros2_echo_header(text) {
        Some((header, message)) => Some((ros2_with_stamps(file, &header, text)?, message)),
        None => None,
    };
    let text = ros2.as_ref().map_or(text, |(t, _)| t.as_str());
    let jump_mm = opt.jump_mm;
    let ros = ros_columns(file, text, opt.pose.as_deref())?;
    let refuse = |why: &str| Error::Invalid(format!("{file}: {why}"));
    if ros.is_none() && opt.pose.is_some() {
        return Err(refuse(
            "`pose` chooses among a ROS log's poses, but no column's name ends in \
             pose.position.x",
        ));
    }
    if opt.linear_accel_cov.is_some() && ros.as_ref().is_none_or(|r| r.covariance.is_none()) {
        return Err(refuse(
            "`linear_accel_cov` reads a ROS odometry's pose covariance, but no column is \
             one (expected a name ending in pose.covariance0 or pose.covariance[0;0])",
        ));
    }
    let planar = if ros.is_some() {
        ros_planar
    } else {
        t265_planar
    };
    // librealsense's frame timestamp is in ms, its translation in m; ROS's stamps are in
    // ns, its positions in m.
    let renames: Vec<(&str, &str)> = match &ros {
        Some(r) => (r.renames.iter())
            .map(|(from, to)| (from.as_str(), *to))
            .collect(),
        None => vec![
            ("timestamp_ms", "t_ms"),
            ("translation_x", "translation_x_m"),
            ("translation_y", "translation_y_m"),
            ("translation_z", "translation_z_m"),
        ],
    };
    let text = rename_header(text, &renames);
    const S: [Spec; 10] = [
        Spec::req("t", Kind::Time),
        Spec::req("translation_x", Kind::Length),
        Spec::req("translation_y", Kind::Length),
        Spec::req("translation_z", Kind::Length),
        Spec::req("rotation_w", Kind::Number),
        Spec::req("rotation_x", Kind::Number),
        Spec::req("rotation_y", Kind::Number),
        Spec::req("rotation_z", Kind::Number),
        Spec::opt("tracker_confidence", Kind::Number),
        Spec::opt(ROS_COVARIANCE, Kind::Number),
    ];
    let lac = opt.linear_accel_cov.unwrap_or(LINEAR_ACCEL_COV);
    let mut out: Vec<VoSample> = Vec::new();
    let mut report = Report::default();
    if let Some((_, message)) = &ros2 {
        report.notes.push(format!(
            "read as `ros2 topic echo --csv` of a {message} (its number of fields a line)"
        ));
    }
    /// Time, translation (m), quaternion (w, x, y, z) and confidence of a row, checked.
    type Pose = (f64, [f64; 3], [f64; 4], Option<f64>);
    let mut poses: Vec<Pose> = Vec::new();
    // Rows of other topics, and the first covariance not of realsense-ros's form (line,
    // text) where none was asked for.
    let mut others = 0usize;
    let mut foreign: Option<(usize, String)> = None;
    let plotjuggler = ros.as_ref().is_some_and(|r| r.plotjuggler);
    read(file, &text, &S, None, |r| {
        report.rows += 1;
        if plotjuggler && (1..=7).all(|i| r.text(i).is_some_and(str::is_empty)) {
            others += 1;
            return Ok(());
        }
        let t = r.req(0)?;
        let tr = [r.req(1)? / 1000.0, r.req(2)? / 1000.0, r.req(3)? / 1000.0];
        let q = [r.req(4)?, r.req(5)?, r.req(6)?, r.req(7)?];
        let mut conf = r.num(8)?;
        if conf.is_some_and(|c| !(0.0..=3.0).contains(&c)) {
            return Err(r.error(
                8,
                format!(
                    "column tracker_confidence: expected a value in 0..3, found {}",
                    r.text(8).unwrap_or_default()
                ),
            ));
        }
        if let Some(cov) = r.num(9)? {
            conf = realsense_ros_confidence(cov, lac);
            if conf.is_none() {
                let found = r.text(9).unwrap_or_default().to_string();
                if opt.linear_accel_cov.is_some() {
                    return Err(r.error(
                        9,
                        format!(
                            "column {ROS_COVARIANCE}: expected realsense-ros's pose \
                             covariance, {lac} × 10^(3 − confidence): {}, {}, {} or {}, found \
                             {found}",
                            lac,
                            lac * 10.0,
                            lac * 100.0,
                            lac * 1000.0
                        ),
                    ));
                }
                foreign.get_or_insert((r.line, found));
            }
        }
        poses.push((t, tr, q, conf));
        Ok(())
    })
    .map_err(|e| {
        let e = named_back(e, &renames);
        let e = if ros.is_some() { in_ros_names(e) } else { e };
        // The header made for `ros2 topic echo --csv` is not one of its lines.
        if ros2.is_some() {
            below_made_header(e)
        } else {
            e
        }
    })?;
    if let Some(r) = &ros {
        if !r.others.is_empty() {
            report.notes.push(format!(
                "read the pose {}; not read: {}",
                r.pose,
                r.others.join(", ")
            ));
        }
        report.add("rows of other topics (no value of this pose)", others);
        if let (Some((line, found)), Some(col)) = (&foreign, &r.covariance) {
            // Another driver's covariance: no confidence is better than a wrong one.
            for p in &mut poses {
                p.3 = None;
            }
            report.notes.push(format!(
                "no tracker confidence read: column {col} is not realsense-ros's pose \
                 covariance, {lac} × 10^(3 − confidence), at line {line} (found {found})"
            ));
        }
    }
    let mut reset = 0i64;
    let mut last: Option<[f64; 3]> = None;
    let mut t0 = None;
    for (t, tr, q, conf) in in_order(poses, |p| p.0, &mut report) {
        if let Some(pl) = last {
            let d = ((tr[0] - pl[0]).powi(2) + (tr[1] - pl[1]).powi(2) + (tr[2] - pl[2]).powi(2))
                .sqrt()
                * 1000.0;
            if d > jump_mm {
                reset += 1;
            }
        }
        last = Some(tr);
        let (x, y, z, yaw) = planar(tr, q);
        let base = *t0.get_or_insert(t);
        report.t0_abs = Some(base);
        out.push(VoSample {
            t_s: t - base,
            p_vo_mm: p2(x, y),
            z_mm: Some(z),
            yaw_rad: Some(yaw),
            platform_yaw_rad: None,
            reset: Some(reset),
            confidence: conf,
        });
    }
    if reset > 0 {
        report.notes.push(format!(
            "{reset} relocalisation jumps over {jump_mm} mm: {} VO sessions",
            reset + 1
        ));
    }
    Ok((out, report))
}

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

/// `text`, the output of `ros2 topic echo --csv`, under the `header` it leaves out
/// ([`ros2_echo_header`]), with each message's stamp (its first two fields, whole seconds
/// and nanoseconds) joined exactly into a `t_s` field added at the line's end, as `import
/// csv` joins a stamp split in two ([`joined_stamp`]); an error at the file's own line.
fn ros2_with_stamps(file: &str, header: &str, text: &str) -> Result<String, Error> {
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
fn below_made_header(e: Error) -> Error {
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
/// ([`keep_in_order`]); everything else malformed is an error.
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
fn named_back(e: Error, map: &[(&str, &str)]) -> Error {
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

/// Anchors file: `id,x_mm,y_mm,z_mm` (any length unit by suffix), one anchor a row.
pub fn anchors(file: &str, text: &str) -> Result<Vec<(String, Anchor)>, Error> {
    const S: [Spec; 4] = [
        Spec::req("id", Kind::Text),
        Spec::req("x", Kind::Length),
        Spec::req("y", Kind::Length),
        Spec::opt("z", Kind::Length),
    ];
    let mut out = Vec::new();
    read(file, text, &S, None, |r| {
        out.push((
            r.text(0).unwrap_or("").to_string(),
            Anchor {
                x: r.req(1)?,
                y: r.req(2)?,
                z: r.num(3)?.unwrap_or(0.0),
            },
        ));
        Ok(())
    })?;
    Ok(out)
}

/// Multilateration with outlier rejection: solve with every range; while the largest range
/// residual exceeds `reject_mm` and more than three ranges remain, drop that range (it is
/// inconsistent with the others) and solve again.
pub fn robust_fix(
    ranges: &mut Vec<(Anchor, f64)>,
    tag_z_mm: f64,
    start: P2,
    reject_mm: f64,
) -> Option<(multilat::Fix, usize)> {
    let mut dropped = 0;
    loop {
        let fix = multilat::solve(ranges, tag_z_mm, start)?;
        if ranges.len() <= 3 {
            return Some((fix, dropped));
        }
        let (worst, resid) = ranges
            .iter()
            .enumerate()
            .map(|(i, &(a, r))| {
                let pred = ((fix.p_mm.x - a.x).powi(2)
                    + (fix.p_mm.y - a.y).powi(2)
                    + (tag_z_mm - a.z).powi(2))
                .sqrt();
                (i, (r - pred).abs())
            })
            .max_by(|a, b| a.1.total_cmp(&b.1))?;
        if resid <= reject_mm {
            return Some((fix, dropped));
        }
        ranges.swap_remove(worst);
        dropped += 1;
    }
}

/// [`robust_fix`] from `start` (the previous fix), or from the centroid of the ranged
/// anchors when there is none or it fails: a start far from the tag (a bad previous fix)
/// can send Gauss–Newton off the geometry. The rejected ranges and failed fixes are
/// counted in `report`.
fn counted_fix(
    ranges: &mut Vec<(Anchor, f64)>,
    tag_z_mm: f64,
    start: Option<P2>,
    reject_mm: f64,
    report: &mut Report,
) -> Option<multilat::Fix> {
    let from_centroid = |ranges: &mut Vec<(Anchor, f64)>| {
        let c = centroid(ranges.iter().map(|r| &r.0));
        robust_fix(ranges, tag_z_mm, c, reject_mm)
    };
    let fixed = match start {
        Some(p) => robust_fix(ranges, tag_z_mm, p, reject_mm).or_else(|| from_centroid(ranges)),
        None => from_centroid(ranges),
    };
    match fixed {
        Some((fix, dropped)) => {
            report.add("ranges rejected as outliers", dropped);
            Some(fix)
        }
        None => {
            report.drop("no fix (degenerate geometry)");
            None
        }
    }
}

/// Options of the range importers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RangeOptions {
    /// Tag height (mm); `None`: the mean anchor height (a planar problem).
    pub tag_z_mm: Option<f64>,
    /// Range residual (mm) above which the worst range of a fix is dropped.
    pub reject_mm: f64,
    /// Sequential layout: ranges older than this (s) are not combined.
    pub window_s: f64,
    /// Sequential layout: the time a fix is stamped with.
    pub stamp: RangeStamp,
}

/// The time of a fix combined from ranges taken at different times (the sequential
/// layout).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RangeStamp {
    /// The mean time of the ranges combined: for a tag moving steadily, the time of the
    /// position the fix finds, to first order where the anchors weigh alike. It never
    /// decreases from one fix to the next (each new range, and each range leaving the
    /// window, raises the mean).
    #[default]
    Mean,
    /// The time of the newest range (before session 17): the fix then lags its stamp by
    /// the ranges' mean age, about half a polling cycle.
    Newest,
}

impl Default for RangeOptions {
    fn default() -> Self {
        Self {
            tag_z_mm: None,
            reject_mm: 500.0,
            window_s: 0.6,
            stamp: RangeStamp::Mean,
        }
    }
}

/// An importer option no importer can run with (SPEC §9: such a value is an error, not a
/// NaN in the output or a log silently emptied): the option's field, what it must be and
/// the value given. [`ranges_wide`] and [`ranges_sequential`] refuse their
/// [`RangeOptions`] with it, [`t265`] its jump; a caller that names options otherwise (the
/// command line's flags) can map [`InvalidOption::field`] to its own name.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InvalidOption {
    /// The field of [`RangeOptions`], or `jump_mm` for [`t265`].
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

impl RangeOptions {
    /// Checks that a multilateration can run with these options: a finite tag height, a
    /// positive residual limit (an infinite one drops no range) and a positive, finite
    /// window (an infinite one would combine a range with every later one).
    pub fn check(&self) -> Result<(), InvalidOption> {
        if let Some(z) = self.tag_z_mm {
            InvalidOption::unless(z.is_finite(), "tag_z_mm", "a finite number", z)?;
        }
        InvalidOption::unless(
            self.reject_mm > 0.0,
            "reject_mm",
            "a positive number",
            self.reject_mm,
        )?;
        InvalidOption::unless(
            self.window_s > 0.0 && self.window_s.is_finite(),
            "window_s",
            "a positive finite number",
            self.window_s,
        )
    }
}

/// Checks [`t265`]'s relocalisation jump: positive (an infinite one splits no session).
pub fn check_jump_mm(jump_mm: f64) -> Result<(), InvalidOption> {
    InvalidOption::unless(jump_mm > 0.0, "jump_mm", "a positive number", jump_mm)
}

/// The error of an option `check` refused, for a file's importer.
fn refused(file: &str, e: InvalidOption) -> Error {
    Error::Invalid(format!("{file}: cannot import with {e}"))
}

fn mean_z(a: &[Anchor]) -> f64 {
    a.iter().map(|a| a.z).sum::<f64>() / a.len().max(1) as f64
}

fn centroid<'a>(anchors: impl IntoIterator<Item = &'a Anchor>) -> P2 {
    let (sum, n) = anchors
        .into_iter()
        .fold((P2::zeros(), 0usize), |(s, n), a| (s + p2(a.x, a.y), n + 1));
    sum / n.max(1) as f64
}

/// Wide rows of ranges: a headerless time column, then one range (m) per anchor–tag pair in
/// the order a0-t0, a0-t1, …, a0-t(n−1), a1-t0, … (the cuhksz-trolley layout). Empty cells
/// are missing ranges. Returns the fixes of tag `tag`; each fix's `quality` is its RMS range
/// residual (mm) after outlier rejection.
pub fn ranges_wide(
    file: &str,
    text: &str,
    anchors: &[Anchor],
    n_tags: usize,
    tag: usize,
    opt: &RangeOptions,
) -> Result<(Vec<UwbSample>, Report), Error> {
    opt.check().map_err(|e| refused(file, e))?;
    if tag >= n_tags || n_tags == 0 {
        return Err(Error::Invalid(format!(
            "{file}: tag {tag} out of range (the layout has {n_tags} tags)"
        )));
    }
    let text = without_bom(text);
    let tag_z = opt.tag_z_mm.unwrap_or_else(|| mean_z(anchors));
    let width = 1 + anchors.len() * n_tags;
    let mut report = Report::default();
    let mut out = Vec::new();
    let mut t0 = None;
    let mut last = centroid(anchors);
    // The data rows (line number, text), and their times first, for the rows to keep (a
    // time that does not parse is an error below).
    let rows: Vec<(usize, &str)> = (text.lines().map(str::trim).enumerate())
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
        .map(|(k, l)| (k + 1, l))
        .collect();
    let times: Vec<f64> = (rows.iter())
        .map(|(_, l)| parse_time(l.split(',').next().unwrap_or_default().trim()))
        .map(|t| t.unwrap_or(f64::NAN))
        .collect();
    let mut ranges = Vec::with_capacity(anchors.len());
    for ((line_no, line), kept) in rows.into_iter().zip(keep_in_order(&times)) {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        if f.len() != width {
            return Err(Error::parse(
                file,
                line_no,
                1,
                format!(
                    "expected {width} fields (time and {} ranges), found {}",
                    width - 1,
                    f.len()
                ),
            ));
        }
        report.rows += 1;
        let t = parse_time(f[0]).ok_or_else(|| {
            // A first row that is not one is most likely a header, which this layout has not.
            let hint = if report.rows == 1 {
                " (the wide layout has no header line)"
            } else {
                ""
            };
            Error::parse(
                file,
                line_no,
                1,
                format!("expected a time, found {}{hint}", quote(f[0])),
            )
        })?;
        ranges.clear();
        let mut col = f[0].chars().count() + 2;
        for (i, cell) in f.iter().enumerate().skip(1) {
            let (a, tg) = ((i - 1) / n_tags, (i - 1) % n_tags);
            if tg == tag && !cell.is_empty() {
                let r: f64 = cell
                    .parse()
                    .ok()
                    .filter(|v: &f64| v.is_finite() && *v >= 0.0)
                    .ok_or_else(|| {
                        Error::parse(
                            file,
                            line_no,
                            col,
                            format!(
                                "expected a range in m or an empty cell, found {}",
                                quote(cell)
                            ),
                        )
                    })?;
                if !is_length(r * 1000.0) {
                    let name = format!("a{a}-t{tg}");
                    let e = crate::csv::beyond_bound(&name, cell);
                    return Err(Error::parse(file, line_no, col, e));
                }
                ranges.push((anchors[a], r * 1000.0));
            }
            col += cell.chars().count() + 1;
        }
        if !kept {
            report.drop(OUT_OF_ORDER);
            continue;
        }
        if ranges.len() < 3 {
            report.drop("fewer than three ranges");
            continue;
        }
        if let Some(fix) = counted_fix(&mut ranges, tag_z, Some(last), opt.reject_mm, &mut report) {
            last = fix.p_mm;
            let base = *t0.get_or_insert(t);
            report.t0_abs = Some(base);
            out.push(UwbSample {
                t_s: t - base,
                p_world_mm: fix.p_mm,
                z_mm: None,
                quality: Some(fix.rms_residual_mm),
            });
        }
    }
    if report.rows == 0 {
        return Err(Error::parse(
            file,
            1,
            1,
            "expected rows of ranges, found none",
        ));
    }
    Ok((out, report))
}

/// One line of a blank-separated record file (the tuc-labyrinth layout: a record type,
/// then numbers), with each field's byte offset so that errors name its column.
struct Record<'a> {
    file: &'a str,
    line: usize,
    raw: &'a str,
    fields: Vec<(usize, &'a str)>,
}

/// The lines of `text` that hold records of type `kind`, in order.
fn records<'a>(file: &'a str, text: &'a str, kind: &'a str) -> impl Iterator<Item = Record<'a>> {
    without_bom(text)
        .lines()
        .enumerate()
        .map(move |(k, raw)| Record::new(file, k + 1, raw))
        .filter(move |r| r.kind() == Some(kind))
}

impl<'a> Record<'a> {
    fn new(file: &'a str, line: usize, raw: &'a str) -> Self {
        let base = raw.as_ptr() as usize;
        let fields = raw
            .split_whitespace()
            .map(|f| (f.as_ptr() as usize - base, f))
            .collect();
        Self {
            file,
            line,
            raw,
            fields,
        }
    }

    /// The record type (the first field).
    fn kind(&self) -> Option<&'a str> {
        self.fields.first().map(|f| f.1)
    }

    fn error(&self, i: usize, msg: String) -> Error {
        let col = self
            .fields
            .get(i)
            .map_or(1, |&(at, _)| self.raw[..at].chars().count() + 1);
        Error::parse(self.file, self.line, col, msg)
    }

    /// At least `n` fields, or the error naming what the line should hold.
    fn expect(&self, n: usize, layout: &str) -> Result<(), Error> {
        if self.fields.len() >= n {
            return Ok(());
        }
        Err(Error::parse(
            self.file,
            self.line,
            1,
            format!("expected {layout}, found {} fields", self.fields.len()),
        ))
    }

    /// Field `i` as a finite number.
    fn num(&self, i: usize) -> Result<f64, Error> {
        let text = self.fields[i].1;
        text.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| {
                self.error(
                    i,
                    format!("expected a finite number, found {}", quote(text)),
                )
            })
    }

    /// Field `i`, in m, as a length in mm within [`crate::types::MAX_LENGTH_MM`].
    fn metres(&self, i: usize, name: &str) -> Result<f64, Error> {
        let v = self.num(i)? * 1000.0;
        if !is_length(v) {
            return Err(self.error(i, crate::csv::beyond_bound(name, self.fields[i].1)));
        }
        Ok(v)
    }
}

/// The records of `kind` with whether to keep each ([`keep_in_order`] on their times,
/// field 1; a record whose time does not parse is an error when read).
fn records_in_order<'a>(file: &'a str, text: &'a str, kind: &'a str) -> Vec<(Record<'a>, bool)> {
    let recs: Vec<Record> = records(file, text, kind).collect();
    let times: Vec<f64> = (recs.iter())
        .map(|r| {
            (r.fields.len() > 1)
                .then(|| r.num(1).ok())
                .flatten()
                .unwrap_or(f64::NAN)
        })
        .collect();
    recs.into_iter().zip(keep_in_order(&times)).collect()
}

/// One range per line, anchors polled in turn (the tuc-labyrinth layout): whitespace
/// separated `range2 t range_m cov anchor_x_m anchor_y_m anchor_id snr`; other record types
/// (`odom2diff`, …) are skipped. At each range, the latest range of every anchor heard in the
/// last `window_s` is combined as if measured at once, and the fix is stamped with the
/// ranges' mean time ([`RangeStamp::Mean`]; stamped with the newest range's time it lags by
/// about half a polling cycle, 0.2–0.3 s on the labyrinth log, which `scfuse inspect` and
/// `fuse`'s delay check read as a UWB delay). (Moving each range's anchor by the
/// velocity of the last two fixes, as an earlier version did, is a feedback loop: on the
/// labyrinth log one bad fix gave a wrong velocity, the next fix was worse, and 140 of the
/// 233 epochs failed while the rest drifted kilometres away. A velocity fitted over the
/// fixes of the last second is stable but did not help there either: 233 mm RMS against
/// 211 mm without it.)
pub fn ranges_sequential(
    file: &str,
    text: &str,
    opt: &RangeOptions,
) -> Result<(Vec<UwbSample>, Report), Error> {
    opt.check().map_err(|e| refused(file, e))?;
    let mut report = Report::default();
    let mut latest: BTreeMap<String, (f64, Anchor, f64)> = BTreeMap::new();
    let mut out: Vec<UwbSample> = Vec::new();
    let tag_z = opt.tag_z_mm.unwrap_or(0.0);
    for (rec, kept) in records_in_order(file, text, "range2") {
        report.rows += 1;
        rec.expect(7, "range2 t range cov x y id")?;
        let (t, r, ax, ay) = (
            rec.num(1)?,
            rec.metres(2, "range")?,
            rec.metres(4, "anchor_x")?,
            rec.metres(5, "anchor_y")?,
        );
        if !kept {
            report.drop(OUT_OF_ORDER);
            continue;
        }
        latest.insert(
            rec.fields[6].1.to_string(),
            (
                t,
                Anchor {
                    x: ax,
                    y: ay,
                    z: tag_z,
                },
                r,
            ),
        );
        latest.retain(|_, v| t - v.0 <= opt.window_s);
        if latest.len() < 3 {
            report.drop("fewer than three recent anchors");
            continue;
        }
        let mut ranges: Vec<(Anchor, f64)> = latest.values().map(|&(_, a, r)| (a, r)).collect();
        let stamp = match opt.stamp {
            // Never before the previous fix: the mean cannot go back, but its rounding
            // could by an ulp.
            RangeStamp::Mean => (latest.values().map(|v| v.0).sum::<f64>() / latest.len() as f64)
                .max(out.last().map_or(f64::NEG_INFINITY, |s| s.t_s)),
            RangeStamp::Newest => t,
        };
        let start = out.last().map(|s| s.p_world_mm);
        if let Some(fix) = counted_fix(&mut ranges, tag_z, start, opt.reject_mm, &mut report) {
            out.push(UwbSample {
                t_s: stamp,
                p_world_mm: fix.p_mm,
                z_mm: None,
                quality: Some(fix.rms_residual_mm),
            });
        }
    }
    if report.rows == 0 {
        return Err(Error::parse(
            file,
            1,
            1,
            "expected range2 lines, found none",
        ));
    }
    Ok((out, report))
}

/// Differential-drive wheel odometry, one record a line (the tuc-labyrinth layout):
/// whitespace separated `odom2diff t v_right v_left v_y wheelbase …` (m/s, m); other
/// record types (`range2`, …) are skipped. Dead-reckoned into a VO log in its own frame:
/// the first record at (0, 0) heading along x, then between two records the mean of their
/// forward speeds (v_right + v_left) / 2 and lateral speeds v_y, turned by the mean
/// heading over the step, with the turn rate (v_right − v_left) / wheelbase. Times stay on
/// the log's clock. The VO is then as good as the wheels: place it in the world with
/// `vo_frame = "estimate"` (a fit to the UWB) or a plan whose first stop is the start.
pub fn wheel_odometry(file: &str, text: &str) -> Result<(Vec<VoSample>, Report), Error> {
    let mut report = Report::default();
    let mut out: Vec<VoSample> = Vec::new();
    // The previous record: time, forward and lateral speed (mm/s), turn rate (rad/s).
    let mut prev: Option<(f64, f64, f64, f64)> = None;
    let (mut x, mut y, mut yaw) = (0.0f64, 0.0f64, 0.0f64);
    for (rec, kept) in records_in_order(file, text, "odom2diff") {
        report.rows += 1;
        rec.expect(6, "odom2diff t v_right v_left v_y wheelbase")?;
        let num = |i| rec.num(i);
        let (t, vr, vl, vy, base) = (num(1)?, num(2)?, num(3)?, num(4)?, num(5)?);
        if base <= 0.0 {
            let found = quote(rec.fields[5].1);
            return Err(rec.error(
                5,
                format!("expected a positive wheelbase (m), found {found}"),
            ));
        }
        if !kept {
            report.drop(OUT_OF_ORDER);
            continue;
        }
        let now = (t, 500.0 * (vr + vl), 1000.0 * vy, (vr - vl) / base);
        if let Some((t0, v0, l0, w0)) = prev {
            let dt = t - t0;
            let (v, lat, w) = ((v0 + now.1) / 2.0, (l0 + now.2) / 2.0, (w0 + now.3) / 2.0);
            let (s, c) = (yaw + w * dt / 2.0).sin_cos();
            x += (v * c - lat * s) * dt;
            y += (v * s + lat * c) * dt;
            yaw = crate::ekf::wrap_angle(yaw + w * dt);
        }
        if !(is_length(x) && is_length(y) && yaw.is_finite()) {
            return Err(rec.error(
                0,
                "expected speeds whose integral stays within ±1e15 mm, found an overflow".into(),
            ));
        }
        prev = Some(now);
        out.push(VoSample {
            t_s: t,
            p_vo_mm: p2(x, y),
            z_mm: None,
            yaw_rad: Some(yaw),
            platform_yaw_rad: None,
            reset: None,
            confidence: None,
        });
    }
    if report.rows == 0 {
        return Err(Error::parse(
            file,
            1,
            1,
            "expected odom2diff lines, found none",
        ));
    }
    Ok((out, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    // Real lines from ../shared/data/sdu-pozyx-occupant/raw_uwbtags.csv (CC BY 4.0).
    const POZYX: &str = "id;x;y;z;time\n0x6733;1995;946;552;2019-05-16 10:24:06.577\n0x6733;1981;961;0;2019-05-16 10:24:06.685\n0x6733;2247;926;0;2019-05-16 10:24:07.057\n0x6733;1997;955;0;2019-05-16 10:24:07.237\n";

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

    #[test]
    fn pozyx_real_lines_and_corrupt_variants() {
        let (u, r) = pozyx("p.csv", POZYX, None).expect("import");
        assert_eq!(u.len(), 4);
        assert_eq!(u[0].t_s, 0.0);
        assert!((u[2].t_s - 0.48).abs() < 1e-6);
        assert_eq!(u[1].p_world_mm, p2(1981.0, 961.0));
        assert_eq!(r.n_dropped(), 0);
        let two = format!("{POZYX}0x1111;1;2;3;2019-05-16 10:24:08.000\n");
        let (u, r) = pozyx("p.csv", &two, None).expect("import");
        assert_eq!(u.len(), 4);
        assert!(r.notes[0].contains("2 tags"), "{:?}", r.notes);
        assert_eq!(
            pozyx("p.csv", &two, Some("0x1111")).expect("tag").0.len(),
            1
        );
        assert!(pozyx("p.csv", &two, Some("0x9"))
            .unwrap_err()
            .to_string()
            .contains("0x1111"));
        let e = pozyx(
            "p.csv",
            "id;x;y;z;time\n0x6733;19x5;946;552;2019-05-16 10:24:06.577\n",
            None,
        )
        .unwrap_err()
        .to_string();
        assert_eq!(
            e,
            "p.csv:2:8: column x: expected a finite number, found \"19x5\""
        );
        let e = pozyx(
            "p.csv",
            "id;x;y;z;time\n0x6733;1995;946;552;16/05/2019\n",
            None,
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("p.csv:2:21: column time"), "{e}");
        // A logger's number for a failed fix is refused where it stands, not written on.
        let e = pozyx(
            "p.csv",
            "id;x;y;z;time\n0x6733;1995;3.4028235e38;552;2019-05-16 10:24:06.577\n",
            None,
        )
        .unwrap_err()
        .to_string();
        assert_eq!(
            e,
            "p.csv:2:13: column y: expected a length within ±1e15 mm, found \"3.4028235e38\" \
             (a logger's value for a failed fix?)"
        );
        let e = pozyx("p.csv", "id,x,y,z,time\n", None)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("p.csv:1:1: expected the Pozyx header"), "{e}");
        let e = pozyx("p.csv", "id;x;y;z;time\n0x6733;1995;946\n", None)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("p.csv:2:"), "{e}");
        let back = "id;x;y;z;time\n0x6733;1;1;0;2019-05-16 10:24:07.000\n0x6733;2;2;0;2019-05-16 10:24:06.000\n";
        let (u, r) = pozyx("p.csv", back, None).expect("import");
        assert_eq!((u.len(), r.n_dropped()), (1, 1));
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
    }

    #[test]
    fn t265_axes_yaw_and_relocalisation() {
        let text = "timestamp_ms,translation_x,translation_y,translation_z,rotation_w,rotation_x,rotation_y,rotation_z,tracker_confidence\n\
                    1000.0,0.5,0.2,-1.0,1,0,0,0,3\n\
                    1005.0,0.5,0.2,-1.002,0.9659258,0,0.2588190,0,3\n\
                    1010.0,1.5,0.2,-2.0,1,0,0,0,1\n";
        let (v, r) = t265("t.csv", text, &T265Options::default()).expect("import");
        assert_eq!(v.len(), 3);
        assert!((v[0].p_vo_mm - p2(1000.0, -500.0)).norm() < 1e-9);
        assert!((v[1].t_s - 0.005).abs() < 1e-12);
        assert!((v[1].yaw_rad.expect("yaw") - 30f64.to_radians()).abs() < 1e-6);
        assert_eq!(
            v.iter().map(|s| s.reset.unwrap_or(-1)).collect::<Vec<_>>(),
            vec![0, 0, 1]
        );
        let bad = text.replace(",0,3\n1005.0", ",0,5\n1005.0");
        assert_eq!(
            t265("t.csv", &bad, &T265Options::default())
                .expect_err("confidence 5")
                .to_string(),
            "t.csv:2:29: column tracker_confidence: expected a value in 0..3, found 5"
        );
        assert!(r.notes[0].contains("2 VO sessions"));
        let e = t265(
            "t.csv",
            "timestamp_ms,translation_x,translation_y\n1,2,3\n",
            &T265Options::default(),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("translation_z"), "{e}");
        // Named as librealsense names it, not as it is read.
        let bad = text.replace("1005.0,", "1005.0x,");
        assert_eq!(
            t265("t.csv", &bad, &T265Options::default())
                .unwrap_err()
                .to_string(),
            "t.csv:3:1: column timestamp_ms: expected a finite number, found \"1005.0x\""
        );
        let bad = text.replace("1010.0,1.5", "1010.0,nan");
        assert!(t265("t.csv", &bad, &T265Options::default())
            .unwrap_err()
            .to_string()
            .starts_with("t.csv:4:"));
    }

    /// `motion` (t_s, then x, y, z forward-left-up in m and the yaw about z) as `rostopic
    /// echo -p` writes a `nav_msgs/Odometry` topic, recorded 40 ms after each stamp.
    fn ros_odometry(motion: &[(f64, f64, f64, f64, f64)]) -> String {
        let mut odom = String::from(
            "%time,field.header.seq,field.header.stamp,field.header.frame_id,\
             field.child_frame_id,field.pose.pose.position.x,field.pose.pose.position.y,\
             field.pose.pose.position.z,field.pose.pose.orientation.x,\
             field.pose.pose.orientation.y,field.pose.pose.orientation.z,\
             field.pose.pose.orientation.w,field.twist.twist.linear.x\n",
        );
        for (k, (t, x, y, z, yaw)) in motion.iter().enumerate() {
            let (s, c) = (0.5 * yaw).sin_cos();
            let stamp = 1_600_000_000_000_000_000u64 + (t * 1e9).round() as u64;
            odom.push_str(&format!(
                "{},{k},{stamp},camera_odom_frame,camera_pose_frame,{x},{y},{z},0,0,{s},{c},0.1\n",
                stamp + 40_000_000
            ));
        }
        odom
    }

    /// A ROS pose log (`rostopic echo -p` of `realsense-ros`'s odometry, or of a
    /// `PoseStamped`, or PlotJuggler's CSV of the odometry) reads as the same poses in the
    /// plane as librealsense's log of the same motion, whose axes are x right, y up and z
    /// backwards: position and yaw, its message stamp before the time it was recorded, and
    /// a relocalisation jump a new session.
    #[test]
    fn a_ros_pose_log_reads_as_the_librealsense_log_of_the_same_motion() {
        // (t_s, x, y, z forward-left-up in m, yaw about z in rad).
        let motion: [(f64, f64, f64, f64, f64); 4] = [
            (0.0, 0.5, 0.2, 1.0, 0.0),
            (0.005, 0.502, 0.2, 1.0, 0.3),
            (0.010, 0.504, 0.21, 1.0, -2.5),
            (0.015, 1.504, 0.21, 1.0, -2.5),
        ];
        let mut rs = String::from(
            "timestamp_ms,translation_x,translation_y,translation_z,rotation_w,rotation_x,\
             rotation_y,rotation_z\n",
        );
        let mut pose = String::from(
            "%time,field.header.stamp,field.pose.position.x,field.pose.position.y,\
             field.pose.position.z,field.pose.orientation.x,field.pose.orientation.y,\
             field.pose.orientation.z,field.pose.orientation.w\n",
        );
        let o = "/camera/odom/sample/pose/pose";
        let mut plotjuggler = format!(
            "__time,{o}/position/x,{o}/position/y,{o}/position/z,{o}/orientation/w,\
             {o}/orientation/x,{o}/orientation/y,{o}/orientation/z\n"
        );
        for (t, x, y, z, yaw) in motion {
            let (s, c) = (0.5 * yaw).sin_cos();
            // librealsense: (x_rs, y_rs, z_rs) = (−y, z, −x), and the yaw about its y axis.
            rs.push_str(&format!(
                "{},{},{},{},{c},0,{s},0\n",
                t * 1000.0 + 77.0,
                -y,
                z,
                -x
            ));
            let stamp = 1_600_000_000_000_000_000u64 + (t * 1e9).round() as u64;
            pose.push_str(&format!("{},{stamp},{x},{y},{z},0,0,{s},{c}\n", stamp + 9));
            plotjuggler.push_str(&format!("{:.6},{x},{y},{z},{c},0,0,{s}\n", 1.6e9 + t));
        }
        let (want, _) = t265("rs.csv", &rs, &T265Options::default()).expect("librealsense");
        for (name, text) in [
            ("odom.csv", ros_odometry(&motion)),
            ("pose.csv", pose),
            ("plotjuggler.csv", plotjuggler),
        ] {
            let (got, report) = t265(name, &text, &T265Options::default()).expect(name);
            assert_eq!(got.len(), want.len(), "{name}");
            for (g, w) in got.iter().zip(&want) {
                // An f64 holds nanoseconds since 1970 to 256 ns, as it holds seconds.
                assert!((g.t_s - w.t_s).abs() < 1e-6, "{name}: {g:?} {w:?}");
                assert!((g.p_vo_mm - w.p_vo_mm).norm() < 1e-9, "{name}: {g:?} {w:?}");
                assert!((g.z_mm.unwrap() - w.z_mm.unwrap()).abs() < 1e-9, "{name}");
                let dyaw = crate::ekf::wrap_angle(g.yaw_rad.unwrap() - w.yaw_rad.unwrap());
                assert!(dyaw.abs() < 1e-9, "{name}: {g:?} {w:?}");
                assert_eq!((g.reset, g.confidence), (w.reset, None), "{name}");
            }
            assert_eq!(got[0].p_vo_mm, p2(500.0, 200.0), "{name}");
            assert!((got[1].yaw_rad.unwrap() - 0.3).abs() < 1e-12, "{name}");
            assert_eq!(got[3].reset, Some(1), "{name}");
            // The message's own stamp, not when it was recorded.
            assert_eq!(report.t0_abs, Some(1.6e9), "{name}");
        }
        // Errors name the log's own columns, and what a missing one's name ends in.
        let odom = ros_odometry(&motion);
        let bad = odom.replacen(",0.502,", ",abc,", 1);
        assert_eq!(
            t265("o.csv", &bad, &T265Options::default()).unwrap_err().to_string(),
            "o.csv:3:79: column field.pose.pose.position.x: expected a finite number, found \"abc\""
        );
        let no_w = odom.replace("field.pose.pose.orientation.w", "w");
        assert_eq!(
            t265("o.csv", &no_w, &T265Options::default())
                .unwrap_err()
                .to_string(),
            "o.csv:1:1: missing column: expected a column whose name ends in \
             pose.orientation.w in the header"
        );
        let no_t = odom
            .replace("%time", "when")
            .replace("field.header.stamp", "s");
        assert!(t265("o.csv", &no_t, &T265Options::default())
            .unwrap_err()
            .to_string()
            .contains("expected field.header.stamp, header.stamp, %time (ns) or __time (s)"));
    }

    /// `ros2 topic echo --csv` writes each message as its fields in order with no header:
    /// an odometry (89 fields) and a pose (10) read as the `rostopic echo -p` log of the
    /// same messages, stamp, confidence and all; an error names the file's own line.
    #[test]
    fn a_ros_2_echo_csv_reads_as_the_ros_1_log_of_the_same_messages() {
        let motion: Vec<(f64, f64, f64, f64, f64)> = (0..6)
            .map(|k| {
                let k = f64::from(k);
                (0.005 * k, 0.5 + 0.002 * k, 0.2, 1.0, 0.1 * k)
            })
            .collect();
        let covs = ["0.01", "0.01", "0.1", "0.1", "1", "0.01"];
        let mut ros1 = ros_odometry(&motion);
        ros1 = ros1
            .lines()
            .enumerate()
            .map(|(k, l)| match k {
                0 => format!("{l},field.pose.covariance0\n"),
                k => format!("{l},{}\n", covs[k - 1]),
            })
            .collect();
        let (mut odom, mut pose) = (String::new(), String::new());
        for ((t, x, y, z, yaw), cov) in motion.iter().zip(covs) {
            let (s, c) = (0.5 * yaw).sin_cos();
            let ns = 1_600_000_000_000_000_000u64 + (t * 1e9).round() as u64;
            let (sec, nanosec) = (ns / 1_000_000_000, ns % 1_000_000_000);
            let mut covariance = vec!["0.0".to_string(); 36];
            covariance[0] = cov.to_string();
            odom.push_str(&format!(
                "{sec},{nanosec},odom_frame,camera_pose_frame,{x},{y},{z},0.0,0.0,{s},{c},{},\
                 0.1,0.0,0.0,0.0,0.0,0.0,{}\n",
                covariance.join(","),
                vec!["0.0"; 36].join(",")
            ));
            pose.push_str(&format!(
                "{sec},{nanosec},map,{x},{y},{z},0.0,0.0,{s},{c}\n"
            ));
        }
        let d = T265Options::default();
        let (want, wr) = t265("o1.csv", &ros1, &d).expect("ros 1");
        let (got, gr) = t265("o2.csv", &odom, &d).expect("ros 2 odometry");
        let (poses, _) = t265("p2.csv", &pose, &d).expect("ros 2 pose");
        assert_eq!(gr.t0_abs, wr.t0_abs);
        assert_eq!(gr.t0_abs, Some(1.6e9));
        assert_eq!(
            gr.notes[0],
            "read as `ros2 topic echo --csv` of a nav_msgs/Odometry (its number of fields a line)"
        );
        assert_eq!((got.len(), poses.len()), (want.len(), want.len()));
        for ((g, p), w) in got.iter().zip(&poses).zip(&want) {
            // An f64 holds seconds since 1970 to 0.24 µs, whichever way they are written.
            assert!((g.t_s - w.t_s).abs() < 1e-6 && (p.t_s - w.t_s).abs() < 1e-6);
            let same = VoSample { t_s: w.t_s, ..*g };
            assert_eq!(same, *w);
            assert_eq!(
                (p.p_vo_mm, p.yaw_rad, p.confidence),
                (w.p_vo_mm, w.yaw_rad, None)
            );
        }
        assert_eq!(got[2].confidence, Some(2.0));
        let bad = pose.replacen(",0.504,", ",0.5x4,", 1);
        assert_ne!(bad, pose);
        assert_eq!(
            t265("p2.csv", &bad, &d).unwrap_err().to_string(),
            "p2.csv:3:25: column pose.position.x: expected a finite number, found \"0.5x4\""
        );
        let late = pose.replacen(",10000000,", ",1000000000,", 1);
        assert_ne!(late, pose);
        assert_eq!(
            t265("p2.csv", &late, &d).unwrap_err().to_string(),
            "p2.csv:3:12: expected a whole number of nanoseconds below 1000000000, found \
             \"1000000000\""
        );
    }

    /// A PlotJuggler CSV of two topics, realsense-ros's odometry and a motion-capture
    /// `PoseStamped`, each row with one topic's values and the other's cells empty: the
    /// first pose is read unless another is chosen, the other topic's rows are counted
    /// and skipped, and a row that holds part of a pose is an error.
    #[test]
    fn a_plotjuggler_csv_of_two_topics_reads_the_pose_chosen() {
        let (o, v) = ("/camera/odom/sample/pose", "/vicon/pose");
        let mut text = format!(
            "__time,{o}/covariance[0;0],{o}/pose/orientation/w,{o}/pose/orientation/x,\
             {o}/pose/orientation/y,{o}/pose/orientation/z,{o}/pose/position/x,\
             {o}/pose/position/y,{o}/pose/position/z,{v}/pose/orientation/w,\
             {v}/pose/orientation/x,{v}/pose/orientation/y,{v}/pose/orientation/z,\
             {v}/pose/position/x,{v}/pose/position/y,{v}/pose/position/z\n"
        );
        // The odometry at 200 Hz, x = 1 m + t, confidence 3 then 1; the motion capture at
        // 100 Hz, x = 2 m + t, in the rows between.
        for k in 0..20 {
            let t = 1.6e9 + 0.005 * f64::from(k);
            let x = 0.005 * f64::from(k);
            let cov = if k < 10 { "0.01" } else { "1" };
            text.push_str(&format!("{t:.6},{cov},1,0,0,0,{},0.5,1,,,,,,,\n", 1.0 + x));
            if k % 2 == 0 {
                let t = t + 0.001;
                text.push_str(&format!("{t:.6},,,,,,,,,1,0,0,0,{},0.5,1\n", 2.0 + x));
            }
        }
        let (odom, r) = t265("pj.csv", &text, &T265Options::default()).expect("odometry");
        assert_eq!(odom.len(), 20);
        assert!(
            (odom[3].p_vo_mm - p2(1015.0, 500.0)).norm() < 1e-6,
            "{:?}",
            odom[3]
        );
        let conf: Vec<f64> = odom.iter().filter_map(|s| s.confidence).collect();
        assert_eq!(conf, [[3.0; 10], [1.0; 10]].concat());
        assert_eq!(r.rows, 30);
        assert_eq!(
            r.dropped_text(),
            "10 rows of other topics (no value of this pose)"
        );
        assert_eq!(
            r.notes,
            ["read the pose /camera/odom/sample/pose/pose; not read: /vicon/pose/pose"]
        );
        let vicon = T265Options {
            pose: Some("/vicon".into()),
            ..Default::default()
        };
        let (mocap, r) = t265("pj.csv", &text, &vicon).expect("motion capture");
        assert_eq!(mocap.len(), 10);
        assert!(
            (mocap[1].p_vo_mm - p2(2010.0, 500.0)).norm() < 1e-6,
            "{:?}",
            mocap[1]
        );
        assert!(mocap.iter().all(|s| s.confidence.is_none()));
        // `rostopic echo -p` writes one topic: a row without its pose is an error there.
        let odom = ros_odometry(&[(0.0, 1.0, 2.0, 0.0, 0.0), (0.005, 1.0, 2.0, 0.0, 0.0)]);
        let empty = odom.replacen(",1,2,0,0,0,0,1,", ",,,,,,,,", 1);
        assert_ne!(empty, odom);
        assert!(t265("o.csv", &empty, &T265Options::default())
            .unwrap_err()
            .to_string()
            .contains("found an empty field"));
        assert_eq!(
            r.dropped_text(),
            "20 rows of other topics (no value of this pose)"
        );
        let none = T265Options {
            pose: Some("/imu".into()),
            ..Default::default()
        };
        assert_eq!(
            t265("pj.csv", &text, &none).unwrap_err().to_string(),
            "pj.csv:1:1: no pose whose columns start with \"/imu\": expected one of \
             /camera/odom/sample/pose/pose, /vicon/pose/pose"
        );
        // Part of a pose: the odometry's second row without its orientation's w.
        let partial = text.replacen(",0.01,1,0,0,0,1.005,", ",0.01,,0,0,0,1.005,", 1);
        assert_eq!(
            t265("pj.csv", &partial, &T265Options::default())
                .unwrap_err()
                .to_string(),
            "pj.csv:4:24: column /camera/odom/sample/pose/pose/orientation/w: expected a \
             number, found an empty field"
        );
    }

    /// realsense-ros publishes a T265's tracker confidence c as the pose covariance
    /// `linear_accel_cov × 10^(3 − c)`: it is read back with realsense-ros's default
    /// `linear_accel_cov` or the one given. A covariance of another form gives no
    /// confidence at all and a note, or an error where `linear_accel_cov` was given.
    #[test]
    fn a_ros_odometry_gives_the_tracker_confidence_by_its_covariance() {
        let motion: Vec<(f64, f64, f64, f64, f64)> = (0..4)
            .map(|k| (0.005 * f64::from(k), 0.5, 0.2, 1.0, 0.0))
            .collect();
        // `rostopic echo -p` names the covariance's elements covariance0 to covariance35.
        let with_cov = |covs: [&str; 4]| {
            let odom = ros_odometry(&motion);
            let mut lines = odom.lines();
            let mut text = format!(
                "{},field.pose.covariance0,field.pose.covariance1\n",
                lines.next().unwrap()
            );
            for (line, c) in lines.zip(covs) {
                text.push_str(&format!("{line},{c},0\n"));
            }
            text
        };
        let conf = |text: &str, opt: &T265Options| {
            let (v, r) = t265("o.csv", text, opt).expect("imports");
            (v.iter().map(|s| s.confidence).collect::<Vec<_>>(), r.notes)
        };
        let d = T265Options::default();
        let text = with_cov(["0.01", "0.1", "1", "10"]);
        assert_eq!(
            conf(&text, &d),
            (vec![Some(3.0), Some(2.0), Some(1.0), Some(0.0)], vec![])
        );
        // Older PlotJuggler releases wrote an array's elements as `covariance/0`.
        let older = text.replace("field.pose.covariance0", "field/pose/covariance/0");
        assert_eq!(conf(&older, &d), conf(&text, &d));
        let tenfold = T265Options {
            linear_accel_cov: Some(0.1),
            ..Default::default()
        };
        let text = with_cov(["0.1", "1", "10.000000000000002", "100"]);
        assert_eq!(
            conf(&text, &tenfold),
            (vec![Some(3.0), Some(2.0), Some(1.0), Some(0.0)], vec![])
        );
        // Another driver's covariance.
        let text = with_cov(["0.01", "0.25", "0.25", "0.01"]);
        assert_eq!(
            conf(&text, &d),
            (
                vec![None; 4],
                vec![
                    "no tracker confidence read: column field.pose.covariance0 is not \
                     realsense-ros's pose covariance, 0.01 × 10^(3 − confidence), at line 3 \
                     (found 0.25)"
                        .to_string()
                ]
            )
        );
        let asked = T265Options {
            linear_accel_cov: Some(0.01),
            ..Default::default()
        };
        let e = t265("o.csv", &text, &asked).unwrap_err().to_string();
        assert_eq!(
            e,
            "o.csv:3:101: column field.pose.covariance0: expected realsense-ros's pose \
                 covariance, 0.01 × 10^(3 − confidence): 0.01, 0.1, 1 or 10, found 0.25"
        );
        // Options for a log that has nothing to read them with.
        let pose_stamped = "t_s,pose.position.x,pose.position.y,pose.position.z,\
                            pose.orientation.w,pose.orientation.x,pose.orientation.y,\
                            pose.orientation.z\n0,1,2,3,1,0,0,0\n";
        assert_eq!(conf(pose_stamped, &d).0, [None]);
        assert_eq!(
            t265("p.csv", pose_stamped, &asked).unwrap_err().to_string(),
            "p.csv: `linear_accel_cov` reads a ROS odometry's pose covariance, but no column \
             is one (expected a name ending in pose.covariance0 or pose.covariance[0;0])"
        );
        let rs = "t_s,translation_x,translation_y,translation_z,rotation_w,rotation_x,\
                  rotation_y,rotation_z\n0,1,2,3,1,0,0,0\n";
        let chosen = T265Options {
            pose: Some("/camera".into()),
            ..Default::default()
        };
        assert_eq!(
            t265("r.csv", rs, &chosen).unwrap_err().to_string(),
            "r.csv: `pose` chooses among a ROS log's poses, but no column's name ends in \
             pose.position.x"
        );
    }

    fn trolley_anchors() -> Vec<Anchor> {
        [
            (-3.4203, 3.0053, 1.0442),
            (0.0016, 3.0110, 1.0446),
            (3.6056, 2.9795, 1.0463),
            (3.6011, -0.0008, 1.0422),
            (3.5674, -3.0087, 1.0443),
            (-0.0072, -2.9652, 1.0444),
            (-3.4673, -2.9587, 1.0445),
            (-3.4858, -0.0098, 1.0457),
        ]
        .iter()
        .map(|&(x, y, z)| Anchor {
            x: x * 1000.0,
            y: y * 1000.0,
            z: z * 1000.0,
        })
        .collect()
    }

    // Real rows of ../shared/data/cuhksz-trolley/Dynamic/UWB_dynamic_exp_mid.csv (MIT).
    const WIDE: &str = "2022-08-15 9:37:27.039,4.09,3.81,4.19,1.46,1.02,1.17,3.72,3.74,3.38,3.99,4.04,4.04,6.04,6.2,6.18,4.9,5.21,5.15,6.18,6.4,6.52,4.36,4.45,4.64\n\
                        2022-08-15 9:37:27.044,4.11,3.81,4.17,1.45,1.03,1.13,3.79,3.75,3.39,4.01,4.05,3.78,6.1,6.16,6.18,4.88,5.18,5.17,6.18,6.4,6.51,4.43,4.41,4.67\n";

    #[test]
    fn wide_ranges_real_rows_and_outliers() {
        let a = trolley_anchors();
        let (u, r) =
            ranges_wide("w.csv", WIDE, &a, 3, 0, &RangeOptions::default()).expect("import");
        assert_eq!(u.len(), 2);
        // The trolley starts near (0.29, 1.86) m (its motion capture).
        assert!(
            (u[0].p_world_mm - p2(290.0, 1860.0)).norm() < 400.0,
            "{}",
            u[0].p_world_mm
        );
        assert!((u[1].t_s - 0.005).abs() < 1e-6);
        assert!(u[0].quality.expect("quality") < 300.0);
        // One range off by 3 m is rejected and the fix stays put.
        let corrupt = WIDE.replacen(",1.46,", ",4.46,", 1);
        let (v, r2) =
            ranges_wide("w.csv", &corrupt, &a, 3, 0, &RangeOptions::default()).expect("import");
        assert!(
            (v[0].p_world_mm - u[0].p_world_mm).norm() < 150.0,
            "{} vs {}",
            v[0].p_world_mm,
            u[0].p_world_mm
        );
        assert!(
            r2.dropped
                .get("ranges rejected as outliers")
                .copied()
                .unwrap_or(0)
                >= 1
        );
        assert_eq!(r.rows, 2);
        let refused = |text: &str| {
            ranges_wide("w.csv", text, &a, 3, 0, &RangeOptions::default())
                .unwrap_err()
                .to_string()
        };
        let e = refused(&WIDE.replacen(",4.09,", ",4.x9,", 1));
        assert!(e.starts_with("w.csv:1:24: expected a range"), "{e}");
        let e = refused("2022-08-15 9:37:27.039,4.09\n");
        assert!(e.contains("expected 25 fields"), "{e}");
        // A logger's number for a failed range is refused at its cell, not multilaterated.
        let e = refused(&WIDE.replacen(",4.09,", ",3.4e38,", 1));
        assert_eq!(
            e,
            "w.csv:1:24: column a0-t0: expected a length within ±1e15 mm, found \"3.4e38\" (a \
             logger's value for a failed fix?)"
        );
        // Missing cells are missing ranges.
        let holes = WIDE.replacen(",4.09,3.81,4.19,", ",,3.81,4.19,", 1);
        assert_eq!(
            ranges_wide("w.csv", &holes, &a, 3, 0, &RangeOptions::default())
                .expect("ok")
                .0
                .len(),
            2
        );
    }

    // Real lines of ../shared/data/tuc-labyrinth/Indoor_UWB_Input.txt (CC BY-SA 4.0).
    const SEQ: &str = "range2 0.127943992614746 2.95522014829822 0.01 -0.02 -0.01 105 0 \n\
                       range2 0.255912780761719 1.60500394277233 0.01 -0.02 2.365 107 0 \n\
                       range2 0.383954286575317 0.893085013229014 0.01 2.385 2.36 108 0 \n\
                       range2 0.511939525604248 2.31995642755202 0.01 2.385 -0.005 109 0 \n\
                       range2 0.639900207519531 2.98484776993592 0.01 -0.02 -0.01 105 0 \n";

    #[test]
    fn sequential_ranges_real_lines() {
        let (u, r) = ranges_sequential("s.txt", SEQ, &RangeOptions::default()).expect("import");
        // Fixes from the third range on; the robot starts at (1.652, 2.219) m (its truth).
        assert_eq!(u.len(), 3);
        assert_eq!(r.dropped.get("fewer than three recent anchors"), Some(&2));
        let last = u.last().expect("fix").p_world_mm;
        assert!((last - p2(1652.0, 2219.0)).norm() < 200.0, "{last}");
        let with_range = |range: &str| {
            let text = SEQ.replacen("2.95522014829822", range, 1);
            ranges_sequential("s.txt", &text, &RangeOptions::default())
                .unwrap_err()
                .to_string()
        };
        let e = with_range("x");
        assert!(e.starts_with("s.txt:1:"), "{e}");
        let e = with_range("3.4e38");
        assert!(
            e.starts_with("s.txt:1:26: column range: expected a length within ±1e15 mm"),
            "{e}"
        );
        assert!(ranges_sequential(
            "s.txt",
            "odom2diff 0.1 0 0 0 0.5 0 0 0\n",
            &RangeOptions::default()
        )
        .is_err());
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

    /// A tag moving at 400 mm/s in a 2.4 m square of four anchors polled in turn every
    /// 0.128 s (the labyrinth's cycle): stamped with the newest range's time, a fix lags
    /// by the ranges' mean age, 0.19 s or 77 mm here; stamped with their mean time it is
    /// much closer to where the tag was at its stamp.
    #[test]
    fn a_sequential_fix_is_stamped_with_the_mean_time_of_its_ranges() {
        let anchors = [(0.0, 0.0), (2.4, 0.0), (2.4, 2.4), (0.0, 2.4)];
        let at = |t: f64| p2(400.0 + 400.0 * t, 1200.0);
        let mut text = String::new();
        for k in 0..40 {
            let t = 0.128 * k as f64;
            let (ax, ay) = anchors[k % 4];
            let r = (at(t) - p2(1000.0 * ax, 1000.0 * ay)).norm() / 1000.0;
            text.push_str(&format!(
                "range2 {t} {r} 0.01 {ax} {ay} {} 0\n",
                105 + k % 4
            ));
        }
        let lag = |stamp| {
            let opt = RangeOptions {
                stamp,
                ..RangeOptions::default()
            };
            let (u, _) = ranges_sequential("s.txt", &text, &opt).expect("import");
            assert!(u.len() > 30 && u.windows(2).all(|w| w[0].t_s <= w[1].t_s));
            // Once four anchors are heard: how far each fix is from the tag at its stamp.
            let e: Vec<f64> = u[2..]
                .iter()
                .map(|f| (f.p_world_mm - at(f.t_s)).norm())
                .collect();
            e.iter().sum::<f64>() / e.len() as f64
        };
        let (mean, newest) = (lag(RangeStamp::Mean), lag(RangeStamp::Newest));
        // 27 against 81 mm: the anchors do not weigh alike in every fix, so the mean time
        // is the fix's time to first order only.
        assert!(
            mean < newest / 2.5,
            "mean-stamped {mean:.1} mm, newest {newest:.1} mm"
        );
        assert!(
            (newest - 76.8).abs() < 15.0,
            "newest-stamped fixes {newest:.1} mm off"
        );
    }

    #[test]
    fn wheel_odometry_dead_reckons_a_square_turn() {
        // 1 s straight at 0.4 m/s, then a quarter turn on the spot (wheels ±0.1 m/s,
        // wheelbase 0.2 m: 1 rad/s) for π/2 s, then 1 s straight: (400, 400) mm, heading +y.
        let q = std::f64::consts::FRAC_PI_2;
        let text = format!(
            "range2 0 1 0.01 0 0 1 0\n\
             odom2diff 0 0.4 0.4 0 0.2 0 0 0\n\
             odom2diff 1 0.4 0.4 0 0.2 0 0 0\n\
             odom2diff 1 0.1 -0.1 0 0.2 0 0 0\n\
             odom2diff {} 0.1 -0.1 0 0.2 0 0 0\n\
             odom2diff {} 0.4 0.4 0 0.2 0 0 0\n\
             odom2diff {} 0.4 0.4 0 0.2 0 0 0\n",
            1.0 + q,
            1.0 + q,
            2.0 + q
        );
        let (v, r) = wheel_odometry("o.txt", &text).expect("import");
        assert_eq!((v.len(), r.rows), (6, 6));
        let last = v.last().expect("pose");
        assert!(
            (last.p_vo_mm - p2(400.0, 400.0)).norm() < 1e-6,
            "{}",
            last.p_vo_mm
        );
        assert!((last.yaw_rad.expect("yaw") - q).abs() < 1e-12);
        let e = wheel_odometry("o.txt", &text.replacen("0.2 0 0 0", "0 0 0 0", 1))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("o.txt:2:23:") && e.contains("wheelbase"),
            "{e}"
        );
        let e = wheel_odometry("o.txt", "odom2diff 0 x 0 0 0.2\n")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("o.txt:1:13:"), "{e}");
        // Finite speeds that carry the robot past any length a sensor gives.
        let e = wheel_odometry(
            "o.txt",
            "odom2diff 0 1e300 1e300 0 0.2\nodom2diff 1 1e300 1e300 0 0.2\n",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("o.txt:2:1: expected speeds whose integral stays within ±1e15 mm"),
            "{e}"
        );
        assert!(wheel_odometry("o.txt", "range2 0 1 0.01 0 0 1 0\n").is_err());
    }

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

    /// `import csv`'s `--map` pairs (SPEC name, the file's column), owned.
    fn mapping(pairs: &[(&str, &str)]) -> Vec<(String, String)> {
        (pairs.iter())
            .map(|(to, from)| (to.to_string(), from.to_string()))
            .collect()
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
