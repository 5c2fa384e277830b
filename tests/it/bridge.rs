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
    assert!(err.contains("Ran 5 tests"), "{err}");
}

#[test]
fn bridge_records_are_accepted_by_the_stream() {
    let gen = "import scfuse_bridge as b, math\n\
               vo = b.VoRecorder()\n\
               for k in range(50):\n\
               \x20   t = k * 0.02\n\
               \x20   print(b.encode(b.uwb_record(t, 1000 + k, 0, 1000)).decode())\n\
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
