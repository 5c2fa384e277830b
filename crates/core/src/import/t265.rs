//! The RealSense T265's pose logs: librealsense's pose fields, or a ROS odometry or pose
//! topic as `rostopic echo -p`, `ros2 topic echo --csv` or PlotJuggler write it (SPEC §13
//! `import t265`).

use super::csv_log::{below_made_header, named_back, ros2_with_stamps};
use super::{in_order, refused, rename_header, without_bom, yaw_about_z, InvalidOption, Report};
use crate::csv::{read, Kind, Spec};
use crate::error::{quote, Error};
use crate::types::{p2, VoSample};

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

/// Checks [`t265`]'s relocalisation jump: positive (an infinite one splits no session).
pub fn check_jump_mm(jump_mm: f64) -> Result<(), InvalidOption> {
    InvalidOption::unless(jump_mm > 0.0, "jump_mm", "a positive number", jump_mm)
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
    let ros2 = ros2_echo_header(text)
        .map(|(header, message)| Ok((ros2_with_stamps(file, &header, text)?, message)))
        .transpose()?;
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
    let mut report = Report::default();
    if let Some((_, message)) = &ros2 {
        report.notes.push(format!(
            "read as `ros2 topic echo --csv` of a {message} (its number of fields a line)"
        ));
    }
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
        poses.push((t, tr, Some(q), conf));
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
    let out = sessions(poses, planar, jump_mm, &mut report);
    Ok((out, report))
}

/// A pose's translation (m) and quaternion (w, x, y, z) mapped to the plane: (x_mm, y_mm,
/// z_mm, yaw_rad) ([`t265_planar`], [`ros_planar`]).
pub(super) type Planar = fn([f64; 3], [f64; 4]) -> (f64, f64, f64, f64);

/// Time, translation (m), quaternion (w, x, y, z; `None` for a position alone) and tracker
/// confidence of a pose.
pub(super) type Pose = (f64, [f64; 3], Option<[f64; 4]>, Option<f64>);

/// The VO samples of `poses` mapped to the plane by `planar`, without the fewest that put
/// their times out of order, `t_s` from the first: a jump between two poses larger than
/// `jump_mm` is a relocalisation and starts a new session (`reset` + 1), said in `report`.
pub(super) fn sessions(
    poses: Vec<Pose>,
    planar: Planar,
    jump_mm: f64,
    report: &mut Report,
) -> Vec<VoSample> {
    let mut out = Vec::with_capacity(poses.len());
    let mut reset = 0i64;
    let mut last: Option<[f64; 3]> = None;
    let mut t0 = None;
    for (t, tr, q, conf) in in_order(poses, |p| p.0, report) {
        if let Some(pl) = last {
            let d = ((tr[0] - pl[0]).powi(2) + (tr[1] - pl[1]).powi(2) + (tr[2] - pl[2]).powi(2))
                .sqrt()
                * 1000.0;
            if d > jump_mm {
                reset += 1;
            }
        }
        last = Some(tr);
        // A position without an orientation has no yaw, not the identity's.
        let (x, y, z, yaw) = planar(tr, q.unwrap_or([1.0, 0.0, 0.0, 0.0]));
        let base = *t0.get_or_insert(t);
        report.t0_abs = Some(base);
        out.push(VoSample {
            t_s: t - base,
            p_vo_mm: p2(x, y),
            z_mm: Some(z),
            yaw_rad: q.map(|_| yaw),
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
    out
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
