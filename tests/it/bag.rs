//! `scfuse import bag`: ROS 1 bags written by an implementation of the format independent of
//! scfuse's reader (`rosbags`, through `tests/py/write_bag.py`), read back as the logs the
//! same motion gives through the other importers.

use scfuse_core::io;

use crate::util::{ok, require_python_module, scfuse, stderr, Scratch};

const WRITER: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/py/write_bag.py");
const EPOCH_S: f64 = 1_797_415_200.0;

/// Writes `input` as a bag of `layout` with `compression` (`tests/py/write_bag.py`).
fn write_bag(d: &Scratch, layout: &str, compression: &str, input: &str, out: &str) -> String {
    require_python_module("rosbags");
    let o = std::process::Command::new("python3")
        .args([WRITER, layout, compression, &d.s(input), &d.s(out)])
        .output()
        .expect("python3");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    d.s(out)
}

/// A simulated flight's first 40 s: its VO (a relocalisation jump of 0.5 m at 20 s, every
/// seventh pose at confidence 1) as the plane's track, and as librealsense's pose CSV of
/// the same motion (the T265's axes, epoch milliseconds); its UWB fixes.
fn flight(d: &Scratch) {
    ok(scfuse(&["simulate", "--seed", "3", "--out", &d.s("sim")]));
    let vo = io::read_vo("vo.csv", &d.read("sim/vo.csv")).expect("vo");
    let uwb = io::read_uwb("uwb.csv", &d.read("sim/uwb.csv")).expect("uwb");
    let mut track = String::from("t_s,x_mm,y_mm,yaw_rad,confidence\n");
    let mut t265 = String::from(
        "timestamp_ms,translation_x,translation_y,translation_z,\
         rotation_w,rotation_x,rotation_y,rotation_z,tracker_confidence\n",
    );
    for (k, v) in vo.samples.iter().filter(|v| v.t_s < 40.0).enumerate() {
        let mut p = v.p_vo_mm;
        if v.t_s >= 20.0 {
            p.x += 300.0;
            p.y -= 400.0;
        }
        let yaw = v.yaw_rad.unwrap_or(0.0);
        let c = if k % 7 == 0 { 1 } else { 3 };
        track += &format!("{},{},{},{yaw},{c}\n", v.t_s, p.x, p.y);
        t265 += &format!(
            "{:.3},{},0.9,{},{},0,{},0,{c}\n",
            (EPOCH_S + v.t_s) * 1000.0,
            -p.y / 1000.0,
            -p.x / 1000.0,
            (yaw / 2.0).cos(),
            (yaw / 2.0).sin()
        );
    }
    d.write("track.csv", &track);
    d.write("t265.csv", &t265);
    let mut fixes = String::from("t_s,x_mm,y_mm\n");
    for u in uwb.iter().filter(|u| u.t_s < 40.0) {
        fixes += &format!("{},{},{}\n", u.t_s, u.p_world_mm.x, u.p_world_mm.y);
    }
    d.write("fixes.csv", &fixes);
}

/// `import bag` of `bag` with `extra` arguments into `out`: its standard error.
fn import(bag: &str, out: &str, extra: &[&str]) -> String {
    let mut args = vec!["import", "bag", bag, "--out", out];
    args.extend_from_slice(extra);
    ok(scfuse(&args))
}

/// The VO samples of two imports agree: times, positions, yaw, session and confidence.
fn same_vo(a: &str, b: &str) {
    let (a, b) = (
        io::read_vo("a", a).expect("a").samples,
        io::read_vo("b", b).expect("b").samples,
    );
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert!((x.t_s - y.t_s).abs() < 2e-6, "{} {}", x.t_s, y.t_s);
        assert!((x.p_vo_mm - y.p_vo_mm).norm() < 2e-3, "{x:?} {y:?}");
        let dyaw = (x.yaw_rad.unwrap() - y.yaw_rad.unwrap()).sin().abs();
        assert!(dyaw < 1e-6, "{x:?} {y:?}");
        assert_eq!(
            (x.reset, x.confidence),
            (y.reset, y.confidence),
            "{x:?} {y:?}"
        );
    }
}

#[test]
fn a_bag_of_either_layout_and_any_compression_reads_as_the_t265_log_of_the_same_motion() {
    let d = Scratch::new("bag-vo");
    flight(&d);
    let e = ok(scfuse(&[
        "import",
        "t265",
        &d.s("t265.csv"),
        "--out",
        &d.s("t265-vo.csv"),
    ]));
    assert!(e.contains("2 VO sessions"), "{e}");
    let reference = d.read("t265-vo.csv");
    // realsense-ros's odometry (ROS axes, the header's stamp, the confidence in the pose
    // covariance), with a camera's images beside it: a ROS 1 bag stored plain, in LZ4 and
    // in bzip2 chunks, and a ROS 2 bag (CDR in MCAP, plain or in zstd chunks, read by its
    // folder and by its file; CDR in SQLite, by its folder): the same file each time.
    let mut odometry = None;
    for c in ["none", "lz4", "bz2", "mcap", "mcap-zstd", "sqlite"] {
        let name = format!("odometry-{c}");
        let mut bag = write_bag(&d, "odometry", c, "track.csv", &name);
        if c == "mcap-zstd" {
            bag = d.s(&format!("{name}/{name}.mcap"));
        }
        let out = d.s(&format!("odometry-{c}.csv"));
        let e = import(&bag, &out, &[]);
        assert!(
            e.contains(
                "read topic /camera/odom/sample (nav_msgs/Odometry); not read: \
                 /camera/fisheye1/image_raw (sensor_msgs/Image, "
            ) && e.contains("2 VO sessions"),
            "{e}"
        );
        let text = d.read(&format!("odometry-{c}.csv"));
        match &odometry {
            None => odometry = Some(text),
            Some(first) => assert_eq!(&text, first, "{c}"),
        }
    }
    same_vo(odometry.as_deref().unwrap(), &reference);
    // librealsense's recorder (realsense-viewer): the T265's own axes, no header (the
    // record's time, from the recording's start), the confidence on the metadata topic.
    let bag = write_bag(&d, "realsense", "lz4", "track.csv", "realsense.bag");
    let e = import(&bag, &d.s("realsense.csv"), &[]);
    assert!(
        e.contains("stamped with the time they were recorded (librealsense's recorder"),
        "{e}"
    );
    same_vo(&d.read("realsense.csv"), &reference);
}

#[test]
fn a_bags_uwb_topic_is_chosen_and_its_faults_are_said() {
    let d = Scratch::new("bag-uwb");
    flight(&d);
    let fixes = io::read_uwb("fixes.csv", &d.read("fixes.csv")).expect("fixes");
    let bag = write_bag(&d, "point", "lz4", "fixes.csv", "point.bag");
    let out = d.s("uwb.csv");
    // Two topics of a type read: named, and one must be chosen.
    let o = scfuse(&["import", "bag", &bag, "--out", &out]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains(
            "2 topics of a type read: choose one with --topic: /uwb/position \
             (geometry_msgs/PointStamped, "
        ),
        "{}",
        stderr(&o)
    );
    let e = import(&bag, &out, &["--topic", "/uwb/position"]);
    let n = fixes.len();
    assert!(
        e.contains(&format!("{n} messages read, {n} samples written")),
        "{e}"
    );
    let got = io::read_uwb("uwb.csv", &d.read("uwb.csv")).expect("uwb");
    assert_eq!(got.len(), fixes.len());
    for (g, f) in got.iter().zip(&fixes) {
        assert!((g.t_s - (f.t_s - fixes[0].t_s)).abs() < 2e-6, "{g:?} {f:?}");
        assert!((g.p_world_mm - f.p_world_mm).norm() < 2e-3, "{g:?} {f:?}");
        assert_eq!(g.z_mm, Some(1000.0));
    }
    // An unstamped header: the record's time, said.
    let e = import(&bag, &out, &["--topic", "/uwb/raw"]);
    assert!(
        e.contains("stamped with the time they were recorded (their header has no stamp)"),
        "{e}"
    );
    // The same from a ROS 2 bag.
    let same = d.read("uwb.csv");
    let ros2 = write_bag(&d, "point", "mcap", "fixes.csv", "point-ros2");
    import(&ros2, &out, &["--topic", "/uwb/raw"]);
    assert_eq!(d.read("uwb.csv"), same);
    // A pose holds either sensor's: it must be told which.
    let poses = write_bag(&d, "poses", "none", "fixes.csv", "poses.bag");
    let o = scfuse(&["import", "bag", &poses, "--out", &out]);
    assert!(
        stderr(&o).contains("say which with --kind uwb or --kind vo"),
        "{}",
        stderr(&o)
    );
    import(&poses, &out, &["--kind", "uwb"]);
    assert_eq!(
        io::read_uwb("uwb.csv", &d.read("uwb.csv"))
            .expect("uwb")
            .len(),
        fixes.len()
    );
    // A bag cut short (a recording stopped abruptly) is read up to its cut, and says so.
    let bytes = std::fs::read(&bag).expect("bag");
    std::fs::write(d.path("cut.bag"), &bytes[..bytes.len() * 2 / 3]).expect("cut");
    let e = import(&d.s("cut.bag"), &out, &["--topic", "/uwb/position"]);
    assert!(e.contains("the bag ends inside a record at byte "), "{e}");
    let n = io::read_uwb("uwb.csv", &d.read("uwb.csv"))
        .expect("uwb")
        .len();
    assert!(n > 0 && n < fixes.len(), "{n}");
    // A chunk that does not decompress is an error at its byte.
    let mut broken = bytes.clone();
    let mid = broken.len() / 2;
    broken[mid..mid + 64].fill(0xAA);
    std::fs::write(d.path("broken.bag"), &broken).expect("broken");
    let o = scfuse(&[
        "import",
        "bag",
        &d.s("broken.bag"),
        "--topic",
        "/uwb/position",
        "--out",
        &out,
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.starts_with(&format!("scfuse: error: {}: byte ", d.s("broken.bag")))
            && e.lines().count() == 1,
        "{e}"
    );
    // Not a bag; a topic it lacks; an option of another format.
    let o = scfuse(&["import", "bag", &d.s("fixes.csv"), "--out", &out]);
    assert!(
        stderr(&o).contains(
            "byte 0: expected a ROS 1 bag (#ROSBAG V2.0) or an MCAP file (a ROS 2 bag's \
             .mcap), found \"t_s,x_mm,y_mm"
        ),
        "{}",
        stderr(&o)
    );
    // A ROS 2 bag in SQLite, by its folder, by its file and by its file renamed (told by
    // its first bytes); not from standard input; an SQLite file of another kind; a folder
    // with no bag, and one with two.
    let db3 = write_bag(&d, "point", "sqlite", "fixes.csv", "point-db3");
    let renamed = d.s("renamed.bag");
    std::fs::copy(format!("{db3}/point-db3.db3"), &renamed).expect("copy");
    for input in [db3.clone(), format!("{db3}/point-db3.db3"), renamed.clone()] {
        import(&input, &out, &["--topic", "/uwb/raw"]);
        assert_eq!(d.read("uwb.csv"), same);
    }
    let piped = crate::util::scfuse_piped(
        &["import", "bag", "-", "--out", &out],
        std::fs::read(&renamed).expect("read"),
    );
    assert_eq!(piped.status.code(), Some(1));
    assert!(
        stderr(&piped).contains(
            "a ROS 2 bag stored in SQLite is read from its file, not from standard input"
        ),
        "{}",
        stderr(&piped)
    );
    std::fs::copy(
        format!("{ros2}/point-ros2.mcap"),
        format!("{ros2}/second.mcap"),
    )
    .expect("copy");
    let o = scfuse(&["import", "bag", &ros2, "--out", &out]);
    assert!(
        stderr(&o).contains("2 .mcap files (a bag split in several): import each"),
        "{}",
        stderr(&o)
    );
    let other = d.s("other.db3");
    let make = format!("import sqlite3; sqlite3.connect({other:?}).execute('create table a (b)')");
    let o = std::process::Command::new("python3")
        .args(["-c", &make])
        .output()
        .expect("python3");
    assert!(o.status.success());
    let o = scfuse(&["import", "bag", &other, "--out", &out]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("other.db3: not a ROS 2 bag's SQLite storage: no such table: "),
        "{}",
        stderr(&o)
    );
    let o = scfuse(&["import", "bag", &d.s("sim"), "--out", &out]);
    assert!(
        stderr(&o).contains("a folder with no .mcap or .db3 file"),
        "{}",
        stderr(&o)
    );
    let o = scfuse(&["import", "bag", &bag, "--topic", "/odom", "--out", &out]);
    assert!(
        stderr(&o).contains("topic \"/odom\" not found; the bag has /uwb/position"),
        "{}",
        stderr(&o)
    );
    let o = scfuse(&["import", "bag", &bag, "--pose", "/x", "--out", &out]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("--pose is not read by `import bag`"),
        "{}",
        stderr(&o)
    );
    let o = scfuse(&[
        "import",
        "t265",
        &d.s("t265.csv"),
        "--topic",
        "/x",
        "--out",
        &out,
    ]);
    assert!(
        stderr(&o).contains("--topic is not read by `import t265`"),
        "{}",
        stderr(&o)
    );
}
