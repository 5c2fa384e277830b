//! The Python bridge example: its record building is tested without the device libraries,
//! and what it builds is what `scfuse stream` accepts.

use std::io::Write;
use std::process::{Command, Stdio};

use crate::util::Scratch;

const BRIDGE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/bridge");

#[test]
fn bridge_unit_tests_pass_without_device_libraries() {
    let o = Command::new("python3")
        .args([
            "-m",
            "unittest",
            "discover",
            "-s",
            BRIDGE,
            "-p",
            "test_*.py",
            "-v",
        ])
        .output()
        .expect("python3");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("Ran 13 tests"), "{err}");
}

#[test]
fn bridge_records_are_accepted_by_the_stream() {
    // The UWB half as the bridge reads it from the Pozyx MQTT stream, the USB tag's
    // records being the same `uwb_record`.
    let gen = "import scfuse_bridge as b, json, math\n\
               vo = b.VoRecorder()\n\
               tag = b.MqttTag(tag='30331')\n\
               for k in range(50):\n\
               \x20   t = k * 0.02\n\
               \x20   u = {'tagId': '30331', 'timestamp': 1.6e9 + t, 'success': True,\n\
               \x20        'data': {'coordinates': {'x': 1000 + k, 'y': 0, 'z': 1000}}}\n\
               \x20   (r,) = tag.records(json.dumps([u]), t)\n\
               \x20   print(b.encode(r).decode())\n\
               \x20   print(b.encode(vo.record(t + 0.001, (0.0, 0.0, -0.001 * k), (1.0, 0.0, 0.0, 0.0), 3)).decode())\n";
    let o = Command::new("python3")
        .args(["-c", gen])
        .current_dir(BRIDGE)
        .output()
        .expect("python3");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d = Scratch::new("bridge");
    let plan = d.write("plan.csv", "1000,0\n2000,0\n");
    let mut child = Command::new(env!("CARGO_BIN_EXE_scfuse"))
        .args(["stream", "--plan", &plan])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("scfuse");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(&o.stdout)
        .expect("write");
    let out = child.wait_with_output().expect("wait");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("records=100 accepted=100 malformed=0"),
        "{err}"
    );
}

/// A bridge started again (by `--on-restart`, or by its service manager) opens the T265
/// again at (0, 0) in a new frame, and its records must start a new VO session. A
/// closed-loop flight of the simulator, whose VO reboots into new frames, is sent as the
/// bridge started again at each reboot would send it live (`tests/py/bridge_replay.py`):
/// the stream anchors every session and gives exactly the estimates `fuse` gives on the
/// logs with their `reset` column. A bridge that began `reset` at 0 at every start (before
/// session 28) gives one session.
#[test]
fn a_bridge_started_again_starts_a_new_vo_session() {
    let d = Scratch::new("bridge-restart");
    let o = crate::util::scfuse(&[
        "simulate",
        "--closed-loop",
        "--seed",
        "1",
        "--out",
        &d.s(""),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let vo = d.read("vo.csv");
    let mut sessions: Vec<&str> = vo
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(3).expect("reset"))
        .collect();
    sessions.dedup();
    assert!(
        sessions.len() >= 3,
        "the flight reboots its VO: {sessions:?}"
    );
    let o = crate::util::fuse(&d, &["--out", &d.s("fused.csv")]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let fused = d.read("fused.csv");
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/py/bridge_replay.py");
    let stream = |mode: &str| {
        let records = Command::new("python3")
            .args([script, &d.s(""), mode])
            .output()
            .expect("python3");
        assert!(
            records.status.success(),
            "{}",
            String::from_utf8_lossy(&records.stderr)
        );
        let o = crate::util::scfuse_piped(
            &[
                "stream",
                "--plan",
                &d.s("plan.csv"),
                "--vo-frame",
                "session",
            ],
            records.stdout,
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&o.stdout)
            .lines()
            .map(|l| serde_json::from_str(l).expect("json"))
            .collect();
        let aligned = lines.iter().filter(|v| v["event"] == "vo_aligned").count();
        let rows: Vec<String> = lines
            .iter()
            .filter(|v| v.get("event").is_none())
            .map(|v| {
                format!(
                    "{:.6},{:.3},{:.3},{}",
                    v["t_s"].as_f64().expect("t"),
                    v["x_mm"].as_f64().expect("x"),
                    v["y_mm"].as_f64().expect("y"),
                    v["source"].as_str().expect("source")
                )
            })
            .collect();
        (aligned, rows)
    };
    let (aligned, rows) = stream("restarted");
    assert_eq!(aligned, sessions.len(), "every session anchored");
    let want: Vec<String> = fused
        .lines()
        .skip(1)
        .map(|l| l.rsplit_once(',').expect("row").0.to_string())
        .collect();
    assert_eq!(rows.len(), want.len());
    let differ = rows.iter().zip(&want).filter(|(a, b)| a != b).count();
    assert_eq!(
        differ,
        0,
        "first: {:?}",
        rows.iter().zip(&want).find(|(a, b)| a != b)
    );
    let (aligned, _) = stream("from-zero");
    assert_eq!(
        aligned, 1,
        "a bridge that began at 0 each time shows one session"
    );
}

/// The ROS bridge (`examples/bridge/scfuse_ros_bridge.py`) sends what `scfuse import t265`
/// reads from a log of the same messages: the same positions, yaw, confidence and sessions
/// for `rostopic echo -p` of a realsense-ros odometry; and `scfuse stream` accepts its
/// records, the UWB's too.
#[test]
fn the_ros_bridge_sends_what_import_t265_reads_from_the_same_messages() {
    // Odometry messages (a yaw turning, the confidence 3, 2, then another driver's
    // covariance, a relocalisation jump), as records and as `rostopic echo -p` writes
    // them; and a UWB PoseStamped between each two.
    let gen = "import scfuse_ros_bridge as rb, scfuse_bridge as b, math, sys\n\
               from test_ros_bridge import odometry, ros1_stamp, M\n\
               vo = rb.OdometryRecorder(reset=0)\n\
               log = open(sys.argv[1], 'w')\n\
               log.write('%time,field.header.stamp,field.pose.pose.position.x,field.pose.pose.position.y,field.pose.pose.position.z,field.pose.pose.orientation.x,field.pose.pose.orientation.y,field.pose.pose.orientation.z,field.pose.pose.orientation.w,field.pose.covariance0\\n')\n\
               for k in range(40):\n\
               \x20   t = 1700000000 + 0.005 * k\n\
               \x20   x = 1.0 + 0.002 * k + (0.6 if k >= 30 else 0.0)\n\
               \x20   cov = 0.01 if k < 10 else 0.1\n\
               \x20   m = odometry(t, x, 2.0 - 0.001 * k, 0.4, 0.05 * k, cov0=cov)\n\
               \x20   print(b.encode(vo.record(m, 0.0)).decode())\n\
               \x20   q = m.pose.pose.orientation\n\
               \x20   p = m.pose.pose.position\n\
               \x20   ns = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec\n\
               \x20   log.write(f'{ns + 3000000},{ns},{p.x!r},{p.y!r},{p.z!r},{q.x!r},{q.y!r},{q.z!r},{q.w!r},{cov!r}\\n')\n\
               \x20   u = M(header=M(stamp=ros1_stamp(t + 0.002)), pose=M(position=M(x=x, y=2.0, z=0.4)))\n\
               \x20   print(b.encode(rb.uwb_message_record(u, 0.0)).decode())\n";
    let d = Scratch::new("ros-bridge");
    let log = d.s("odom.csv");
    let o = Command::new("python3")
        .args(["-c", gen, &log])
        .current_dir(BRIDGE)
        .output()
        .expect("python3");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let records: Vec<serde_json::Value> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("json"))
        .collect();
    let vo: Vec<&serde_json::Value> = records.iter().filter(|r| r["sensor"] == "vo").collect();
    let imported = crate::util::scfuse(&["import", "t265", &log, "--out", &d.s("vo.csv")]);
    assert!(
        imported.status.success(),
        "{}",
        String::from_utf8_lossy(&imported.stderr)
    );
    let rows = crate::util::csv_rows(&d.read("vo.csv"));
    assert_eq!(rows.len(), vo.len());
    let num = |r: &std::collections::HashMap<String, String>, k: &str| -> f64 {
        r[k].parse().expect("a number")
    };
    let t0 = vo[0]["t_s"].as_f64().expect("t");
    for (row, rec) in rows.iter().zip(&vo) {
        let f = |k: &str| rec[k].as_f64().expect(k);
        // `import` writes times from the first, mm to 3 decimals and yaw to 6.
        assert!(
            (num(row, "t_s") - (f("t_s") - t0)).abs() < 1e-6,
            "{row:?} {rec}"
        );
        assert!((num(row, "x_mm") - f("x_mm")).abs() < 6e-4, "{row:?} {rec}");
        assert!((num(row, "y_mm") - f("y_mm")).abs() < 6e-4, "{row:?} {rec}");
        assert!(
            (num(row, "yaw_rad") - f("yaw_rad")).abs() < 6e-7,
            "{row:?} {rec}"
        );
        assert_eq!(num(row, "confidence"), f("confidence"), "{row:?} {rec}");
        assert_eq!(num(row, "reset"), f("reset"), "{row:?} {rec}");
    }
    assert_eq!(vo[35]["reset"], 1, "the relocalisation jump");
    assert_eq!(vo[15]["confidence"], 2);
    let plan = d.write("plan.csv", "1000,2000\n2000,2000\n");
    let o = crate::util::scfuse_piped(&["stream", "--plan", &plan], o.stdout);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("records=80 accepted=80 malformed=0"), "{err}");
}
