//! `scfuse stream`: the same pipeline as `fuse`, NDJSON out, MAVLink to a real MAVLink
//! implementation (pymavlink), and robustness against bad input.

use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::docs::readme_says;
use crate::util::{fuse, require_python_module, scfuse, stderr, Scratch};
use scfuse_core::io;
use scfuse_sim::{simulate, Case, Scenario};

/// Records of a simulated worst-case flight in merged time order, as NDJSON lines. The
/// samples go through the CSV writers first, so that the records carry exactly the values
/// `scfuse fuse` reads from the files.
fn records(seed: u64) -> (Vec<String>, scfuse_sim::SimLogs) {
    let mut logs = simulate(&Scenario::default(), Case::Worst, seed);
    logs.uwb = io::read_uwb("u", &io::write_uwb(&logs.uwb)).expect("uwb");
    let yaws: Vec<_> = logs.vo.samples.iter().map(|v| v.yaw_rad).collect();
    logs.vo = io::read_vo("v", &io::write_vo(&logs.vo.samples, false)).expect("vo");
    for (v, y) in logs.vo.samples.iter_mut().zip(yaws) {
        v.yaw_rad = y;
    }
    for v in &mut logs.vo.samples {
        v.z_mm = Some(1000.0);
    }
    (lines_of(&logs), logs)
}

/// The logs' samples in merged time order, on their own times, as NDJSON lines.
fn lines_of(logs: &scfuse_sim::SimLogs) -> Vec<String> {
    let cfg = scfuse_core::Config::default();
    scfuse_core::run::merged(&logs.uwb, &logs.vo.samples, &cfg)
        .map(|s| {
            let mut line = String::new();
            scfuse_core::stream::sample_json(&mut line, &s);
            line
        })
        .collect()
}

/// The logs of [`records`] with the UWB stamped `lag_s` late (as a real UWB lags).
fn uwb_late(seed: u64, lag_s: f64) -> scfuse_sim::SimLogs {
    let (_, mut logs) = records(seed);
    for u in &mut logs.uwb {
        u.t_s += lag_s;
    }
    logs
}

/// Writes the logs as `scfuse fuse` reads them: plan.csv, uwb.csv and vo.csv in `d`.
fn write_logs(d: &Scratch, logs: &scfuse_sim::SimLogs) {
    std::fs::write(d.path("plan.csv"), io::write_plan(&logs.plan)).expect("plan");
    std::fs::write(d.path("uwb.csv"), io::write_uwb(&logs.uwb)).expect("uwb");
    std::fs::write(d.path("vo.csv"), io::write_vo(&logs.vo.samples, false)).expect("vo");
}

/// A simulated flight's plan (`plan.csv`) and its records in merged order
/// (`records.ndjson`) in `d`, for a stream fed by hand; the records and the logs.
fn write_records(d: &Scratch, seed: u64) -> (Vec<String>, scfuse_sim::SimLogs) {
    let (lines, logs) = records(seed);
    std::fs::write(d.path("plan.csv"), io::write_plan(&logs.plan)).expect("plan");
    std::fs::write(d.path("records.ndjson"), lines.join("\n") + "\n").expect("records");
    (lines, logs)
}

fn spawn_stream(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_scfuse"))
        .arg("stream")
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn scfuse stream")
}

/// Feeds `input` on stdin, closes it, and collects stdout and stderr.
fn run_stream(args: &[&str], input: &str) -> (i32, Vec<serde_json::Value>, String) {
    let mut child = spawn_stream(args);
    let mut stdin = child.stdin.take().expect("stdin");
    let text = input.to_string();
    let feeder = std::thread::spawn(move || {
        let _ = stdin.write_all(text.as_bytes());
    });
    let out = child.wait_with_output().expect("wait");
    feeder.join().expect("feeder");
    parse_output(&out)
}

/// [`run_stream`] with a file as stdin, which `stream` takes for a replay with no clock:
/// no quiet spell releases a held record early, whatever the machine's load.
fn run_stream_file(args: &[&str], input: &Path) -> (i32, Vec<serde_json::Value>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_scfuse"))
        .arg("stream")
        .args(args)
        .stdin(std::fs::File::open(input).expect("input"))
        .output()
        .expect("run scfuse stream");
    parse_output(&out)
}

/// The exit code, the NDJSON lines and the standard error of a `stream` run.
fn parse_output(out: &std::process::Output) -> (i32, Vec<serde_json::Value>, String) {
    let lines = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| {
            serde_json::from_str(l).unwrap_or_else(|e| panic!("stdout line is not JSON ({e}): {l}"))
        })
        .collect();
    (
        out.status.code().unwrap_or(-1),
        lines,
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn summary_value(stderr: &str, key: &str) -> u64 {
    let line = stderr
        .lines()
        .find(|l| l.contains("stream summary"))
        .unwrap_or_else(|| panic!("no summary in {stderr}"));
    line.split_whitespace()
        .find_map(|kv| kv.strip_prefix(&format!("{key}=")))
        .unwrap_or_else(|| panic!("{key} not in {line}"))
        .parse()
        .expect("number")
}

fn estimates(lines: &[serde_json::Value]) -> Vec<&serde_json::Value> {
    lines.iter().filter(|v| v.get("event").is_none()).collect()
}

fn events<'a>(lines: &'a [serde_json::Value], kind: &str) -> Vec<&'a serde_json::Value> {
    lines.iter().filter(|v| v["event"] == kind).collect()
}

fn free_udp_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0")
        .expect("bind")
        .local_addr()
        .expect("addr")
        .port()
}

#[test]
fn stream_equals_fuse_and_flushes_at_end_of_input() {
    let d = Scratch::new("stream-fuse");
    let (lines, logs) = records(11);
    write_logs(&d, &logs);
    let o = fuse(&d, &["--out", &d.s("fused.csv")]);
    assert!(o.status.success(), "{}", stderr(&o));
    let fused = io::read_fused("f", &d.read("fused.csv")).expect("fused");
    let (code, out, err) = run_stream(&["--plan", &d.s("plan.csv")], &(lines.join("\n") + "\n"));
    assert_eq!(code, 0, "{err}");
    let est = estimates(&out);
    assert_eq!(
        est.len(),
        fused.len(),
        "one code path: the same rows as fuse"
    );
    for (a, b) in est.iter().zip(&fused) {
        assert!((a["t_s"].as_f64().expect("t") - b.t_s).abs() < 1e-6);
        assert!((a["x_mm"].as_f64().expect("x") - b.p_world_mm.x).abs() < 2e-3);
        assert!((a["y_mm"].as_f64().expect("y") - b.p_world_mm.y).abs() < 2e-3);
        assert_eq!(a["source"], b.source.name());
    }
    // End of input closes the last stop and reports all 16.
    assert_eq!(events(&out, "stop").len(), 16);
    assert_eq!(summary_value(&err, "records"), lines.len() as u64);
    assert_eq!(summary_value(&err, "accepted"), lines.len() as u64);
    assert_eq!(summary_value(&err, "estimates"), est.len() as u64);
    // At SPEC's rates the rate rules beyond SPEC hold nothing back, and no filled window
    // holds few fixes.
    assert_eq!(summary_value(&err, "uwb_position_only_sparse"), 0);
    assert_eq!(summary_value(&err, "uwb_position_only_dense"), 0);
    assert_eq!(summary_value(&err, "uwb_fits_few"), 0);
}

/// `--vo-frame session` takes the VO in a frame of its own, anchored at the stops, as
/// `fuse` does with `correction.vo_frame = "session"`; `--vo-frame world`, and the
/// configuration's `auto` for records without a `reset`, take it as the plan's, as `fuse`
/// does with `"world"`. On a VO shifted 3 m from the plan the two readings differ.
#[test]
fn the_vo_frame_option_chooses_between_session_and_world() {
    let d = Scratch::new("stream-vo-frame");
    let (_, mut logs) = records(5);
    for v in &mut logs.vo.samples {
        v.p_vo_mm.x += 3000.0;
    }
    write_logs(&d, &logs);
    let input = lines_of(&logs).join("\n") + "\n";
    let replay = |frame: &str| {
        let c = d.write(
            &format!("{frame}.toml"),
            &format!("[correction]\nvo_frame = \"{frame}\"\n"),
        );
        let out = d.s(&format!("{frame}.csv"));
        let o = fuse(&d, &["--out", &out, "--config", &c]);
        assert!(o.status.success(), "{}", stderr(&o));
        io::read_fused("f", &d.read(&format!("{frame}.csv"))).expect("fused")
    };
    let (session, world) = (replay("session"), replay("world"));
    let apart = session
        .iter()
        .zip(&world)
        .map(|(a, b)| (a.p_world_mm - b.p_world_mm).norm())
        .fold(0.0, f64::max);
    assert!(apart > 100.0, "the two readings differ: {apart} mm at most");
    let plan = d.s("plan.csv");
    for (frame, fused) in [
        (Some("session"), &session),
        (Some("world"), &world),
        (None, &world),
    ] {
        let mut args = vec!["--plan", plan.as_str()];
        args.extend(frame.map(|f| ["--vo-frame", f]).into_iter().flatten());
        let (code, out, err) = run_stream(&args, &input);
        assert_eq!(code, 0, "{frame:?}: {err}");
        let est = estimates(&out);
        assert_eq!(est.len(), fused.len(), "{frame:?}");
        for (a, b) in est.iter().zip(fused.iter()) {
            let x = a["x_mm"].as_f64().expect("x") - b.p_world_mm.x;
            let y = a["y_mm"].as_f64().expect("y") - b.p_world_mm.y;
            assert!(x.abs() < 2e-3 && y.abs() < 2e-3, "{frame:?} at {} s", b.t_s);
        }
    }
}

/// UWB at 7 Hz puts at most 4 fixes in a §5 window: once the window has filled, the
/// filter measures their position alone (`time.rate_adaptive`), and the summary counts
/// them; with SPEC's fixed windows it counts none.
#[test]
fn the_summary_counts_the_sparse_fixes_filtered_on_position_alone() {
    let d = Scratch::new("stream-sparse");
    std::fs::write(d.path("plan.csv"), "1000,0\n2000,0\n").expect("plan");
    let spec = d.write("spec.toml", "[time]\nrate_adaptive = false\n");
    let mut lines = Vec::new();
    for k in 0..500 {
        let t = f64::from(k) * 0.02;
        if k % 7 == 0 {
            lines.push(format!("uwb,{:.3},1000,0", f64::from(k / 7) / 7.0));
        }
        lines.push(format!("vo,{t:.3},1000,0"));
    }
    let input = lines.join("\n") + "\n";
    let (code, _, err) = run_stream(&["--plan", &d.s("plan.csv")], &input);
    assert_eq!(code, 0, "{err}");
    // 72 fixes: the 4th fits while the window first fills; the 5th to the 72nd do not.
    assert_eq!(summary_value(&err, "uwb_position_only_sparse"), 68, "{err}");
    assert_eq!(summary_value(&err, "uwb_position_only_dense"), 0);
    assert_eq!(summary_value(&err, "uwb_fits_few"), 0, "{err}");
    // SPEC's rule fits those 68 from their windows of 4, and they are counted as few.
    let (code, _, err) = run_stream(&["--plan", &d.s("plan.csv"), "--config", &spec], &input);
    assert_eq!(code, 0, "{err}");
    assert_eq!(summary_value(&err, "uwb_position_only_sparse"), 0, "{err}");
    assert_eq!(summary_value(&err, "uwb_fits_few"), 68, "{err}");
}

/// A live stream whose UWB records carry a 0.25 s lag in their stamps, sent in the order
/// of those stamps: the pipeline's opening check reports the lag in a `warning` event.
/// With the delay in the configuration, `stream` holds the records to merge them on the
/// corrected times, says so, reports no lag, and gives `fuse`'s rows on the same logs and
/// configuration.
#[test]
fn a_lag_in_the_records_is_reported_and_a_configured_delay_is_applied_as_fuse_does() {
    let d = Scratch::new("stream-lag");
    let logs = uwb_late(5, 0.25);
    let input = lines_of(&logs).join("\n") + "\n";
    write_logs(&d, &logs);
    let plan = d.s("plan.csv");
    let lag_warnings = |lines: &[serde_json::Value]| {
        events(lines, "warning")
            .into_iter()
            .filter(|e| {
                e["message"]
                    .as_str()
                    .is_some_and(|m| m.contains("s behind the VO"))
            })
            .count()
    };
    let (code, lines, err) = run_stream(&["--plan", &plan], &input);
    assert_eq!(code, 0, "{err}");
    assert_eq!(lag_warnings(&lines), 1, "{err}");
    assert!(!err.contains("records are held"), "{err}");

    let set = d.write("set.toml", "[time]\nuwb_delay_s = 0.25\n");
    d.write("records.ndjson", &input);
    let (code, lines, err) = run_stream_file(
        &["--plan", &plan, "--config", &set],
        &d.path("records.ndjson"),
    );
    assert_eq!(code, 0, "{err}");
    assert!(
        err.lines().any(
            |l| l.starts_with("scfuse: time.uwb_delay_s = 0.25, time.vo_delay_s = 0")
                && l.contains("held up to 0.25 s")
        ),
        "{err}"
    );
    assert_eq!(lag_warnings(&lines), 0, "{err}");
    let o = fuse(&d, &["--config", &set, "--out", &d.s("fused.csv")]);
    assert!(o.status.success(), "{}", stderr(&o));
    let fused = io::read_fused("f", &d.read("fused.csv")).expect("fused");
    let est = estimates(&lines);
    assert_eq!(est.len(), fused.len());
    for (a, b) in est.iter().zip(&fused) {
        assert!(
            (a["t_s"].as_f64().expect("t") - b.t_s).abs() < 1e-6,
            "{a} {b:?}"
        );
        assert!((a["x_mm"].as_f64().expect("x") - b.p_world_mm.x).abs() < 2e-3);
        assert!((a["y_mm"].as_f64().expect("y") - b.p_world_mm.y).abs() < 2e-3);
        assert_eq!(a["source"], b.source.name());
    }
    assert_eq!(events(&lines, "stop").len(), 16);
    let n = (logs.uwb.len() + logs.vo.samples.len()) as u64;
    assert_eq!(summary_value(&err, "accepted"), n);

    // "auto" cannot look ahead live: it is estimated over the first 60 s and taken on
    // there, with replay's event, and the UWB records it puts before the last one fused
    // are dropped, counted in one warning. From then on the stream is the fixed delay's,
    // within the estimate's error.
    let auto = d.write("auto.toml", "[time]\nuwb_delay_s = \"auto\"\n");
    let (code, auto_lines, err) = run_stream(&["--plan", &plan, "--config", &auto], &input);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("estimates the UWB delay over the first 60 s"),
        "{err}"
    );
    assert_eq!(lag_warnings(&auto_lines), 0, "{err}");
    let estimate = events(&auto_lines, "delay_estimate");
    assert_eq!(estimate.len(), 1, "{err}");
    let (at, delay) = (
        estimate[0]["t_s"].as_f64().expect("t"),
        estimate[0]["uwb_delay_s"].as_f64().expect("delay"),
    );
    assert!((60.0..61.0).contains(&at), "{at}");
    assert!((delay - 0.25).abs() < 0.03, "{delay}");
    let dropped = summary_value(&err, "rejected");
    // About the delay's worth of UWB fixes (27 Hz), said once.
    assert!((3..=10).contains(&dropped), "{err}");
    let said = warned_at(
        &auto_lines,
        "UWB records dropped as the estimated delay took effect",
    );
    assert_eq!(said.len(), 1, "{err}");
    assert_eq!(summary_value(&err, "accepted") + dropped, n);
    // The stops after it: those of the stream with the delay set, within 2 mm.
    let stops_after = |lines: &[serde_json::Value]| -> Vec<(f64, f64)> {
        events(lines, "stop")
            .into_iter()
            .filter(|e| e["t_s"].as_f64().is_some_and(|t| t > at + 5.0))
            .filter_map(|e| Some((e["x_mm"].as_f64()?, e["y_mm"].as_f64()?)))
            .collect()
    };
    let (want, got) = (stops_after(&lines), stops_after(&auto_lines));
    assert!(want.len() >= 4, "{want:?}");
    assert_eq!(want.len(), got.len());
    for (a, b) in want.iter().zip(&got) {
        assert!((a.0 - b.0).hypot(a.1 - b.1) < 2.0, "{a:?} {b:?}");
    }
    // With no window to estimate it over, "auto" is 0, and said.
    let none = d.write(
        "none.toml",
        "[time]\nuwb_delay_s = \"auto\"\ndelay_check_s = 0\n",
    );
    let (code, lines, err) = run_stream(&["--plan", &plan, "--config", &none], &input);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("is taken as 0 by stream"), "{err}");
    assert!(events(&lines, "delay_estimate").is_empty());
}

/// Live `"auto"` on a UWB twice as noisy (`examples/stress/uwb-noise-2x.toml`, seed 14),
/// stamped 0.3 s late: the first 60 s give an estimate too loose to take on (its standard
/// error puts more than β/2 between the sensors at the VO's top speed, and it is within
/// 3.5 of them of none), which is said with the estimate, and the delay is taken from
/// the first 120 s instead, the window doubled. 0.4 s late, the estimate is as loose but
/// told from none, and taken at 60 s, as at the default noise (the test above).
#[test]
fn a_loose_live_delay_estimate_waits_for_a_longer_window() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/stress/uwb-noise-2x.toml"
    ))
    .expect("scenario");
    let scenario = Scenario::from_toml("uwb-noise-2x.toml", &text).expect("scenario");
    let flight = simulate(&scenario, Case::Worst, 14);
    let d = Scratch::new("stream-loose-delay");
    std::fs::write(d.path("plan.csv"), io::write_plan(&flight.plan)).expect("plan");
    let auto = d.write("auto.toml", "[time]\nuwb_delay_s = \"auto\"\n");
    let late = |lag_s: f64| {
        let mut logs = flight.clone();
        for u in &mut logs.uwb {
            u.t_s += lag_s;
        }
        run_stream(
            &["--plan", &d.s("plan.csv"), "--config", &auto],
            &(lines_of(&logs).join("\n") + "\n"),
        )
    };
    // 0.4 s late, the first 60 s read the delay as loosely, but 3.5 standard errors tell
    // it from none: taken at once.
    let (code, lines, err) = late(0.4);
    assert_eq!(code, 0, "{err}");
    assert!(warned_at(&lines, "too loosely").is_empty(), "{err}");
    let estimate = events(&lines, "delay_estimate");
    assert_eq!(estimate.len(), 1, "{err}");
    assert!((60.0..60.5).contains(&estimate[0]["t_s"].as_f64().expect("t")));
    let (code, lines, err) = late(0.3);
    assert_eq!(code, 0, "{err}");
    let loose = warned_at(&lines, "too loosely to take on");
    assert_eq!(loose.len(), 1, "{err}");
    assert!((60.0..60.5).contains(&loose[0]), "{loose:?}");
    let estimate = events(&lines, "delay_estimate");
    assert_eq!(estimate.len(), 1, "{err}");
    let at = estimate[0]["t_s"].as_f64().expect("t");
    let (delay, se) = (
        estimate[0]["uwb_delay_s"].as_f64().expect("delay"),
        estimate[0]["standard_error_s"]
            .as_f64()
            .expect("standard error"),
    );
    assert!((120.0..120.5).contains(&at), "{at}");
    assert!(
        (delay - 0.3).abs() < 3.5 * se && se < 0.04,
        "{delay} ± {se}"
    );
}

/// `vo_frame = "estimate"` fits the whole log, which a live stream does not have: `stream`
/// says so and takes the VO as in the world frame, and the opening check then reports a VO
/// with x and y swapped (NED against ENU) as mirrored, as `fuse` does.
#[test]
fn a_fitted_frame_is_taken_as_world_live_and_a_mirrored_vo_is_reported() {
    let d = Scratch::new("stream-mirror");
    let (as_flown, mut logs) = records(6);
    write_logs(&d, &logs);
    for v in &mut logs.vo.samples {
        v.p_vo_mm = scfuse_core::p2(v.p_vo_mm.y, v.p_vo_mm.x);
    }
    let input = lines_of(&logs).join("\n") + "\n";
    let fit = d.write("fit.toml", "[correction]\nvo_frame = \"estimate\"\n");
    let mirrored = |lines: &[serde_json::Value]| warned_at(lines, "the VO looks mirrored").len();
    let plan = d.s("plan.csv");
    let (code, lines, err) = run_stream(&["--plan", &plan, "--config", &fit], &input);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("\"estimate\" fits the whole log"), "{err}");
    assert_eq!(mirrored(&lines), 1, "{err}");
    let (code, lines, err) = run_stream(&["--plan", &plan], &input);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("fits the whole log"), "{err}");
    assert_eq!(mirrored(&lines), 1, "{err}");
    // With the axes the warning names, the swapped records stream as the VO as simulated.
    let names = warned_at(&lines, r#"set correction.vo_axes = ["y", "x"]"#);
    assert_eq!(names.len(), 1, "{lines:?}");
    let axes = d.write("axes.toml", "[correction]\nvo_axes = [\"y\", \"x\"]\n");
    let (code, fixed, err) = run_stream(&["--plan", &plan, "--config", &axes], &input);
    assert_eq!(code, 0, "{err}");
    let (code, as_simulated, err) = run_stream(&["--plan", &plan], &(as_flown.join("\n") + "\n"));
    assert_eq!(code, 0, "{err}");
    assert_eq!(fixed, as_simulated);
}

/// Live records whose two sensors are stamped on two clocks (the UWB's 100 s ahead of the
/// VO's), arriving in the order of the moments they measure: every VO record comes 100 s
/// before the UWB's latest, which a merge of two logs on one clock never gives, and the
/// stream says so at once, at the tenth, not at its end. The records on one clock draw
/// nothing of the kind. A UWB in metres, its times in ms, and the two sensors given for
/// each other are said early too.
#[test]
fn records_on_two_clocks_are_said_while_the_stream_runs() {
    let d = Scratch::new("stream-two-clocks");
    let (lines, logs) = records(7);
    write_logs(&d, &logs);
    let plan = d.s("plan.csv");
    let out_of = |lines: &[String]| run_stream(&["--plan", &plan], &(lines.join("\n") + "\n")).1;
    let behind = "VO samples came more than 1.0 s before";
    let (code, out, err) = run_stream(&["--plan", &plan], &(lines.join("\n") + "\n"));
    assert_eq!(code, 0, "{err}");
    assert_eq!(warned_at(&out, behind), Vec::<f64>::new());
    let two = uwb_edited(&logs, |v| {
        v["t_s"] = (v["t_s"].as_f64().expect("t") + 100.0).into();
    });
    let (code, out, err) = run_stream(&["--plan", &plan], &two);
    assert_eq!(code, 0, "{err}");
    let at = warned_at(&out, behind);
    assert_eq!(at.len(), 1, "{err}");
    assert!(at[0] < 1.0, "said at {} s of the VO's clock", at[0]);
    // The UWB in metres under `_mm`: said at its 1024th fix, not at the end of the flight.
    let metres = uwb_edited(&logs, |v| {
        for k in ["x_mm", "y_mm"] {
            v[k] = (v[k].as_f64().expect("mm") / 1000.0).into();
        }
    });
    let (code, out, err) = run_stream(&["--plan", &plan], &metres);
    assert_eq!(code, 0, "{err}");
    let said = warned_at(&out, "the UWB's lengths look like metres");
    let end = logs.uwb.last().expect("fixes").t_s;
    assert_eq!(said.len(), 2, "against the plan and the VO: {err}");
    assert!(
        said.iter().all(|&t| t < end / 2.0),
        "said at {said:?} of {end} s"
    );
    // The two sensors given for each other: said once, as soon as the sparser has 512
    // noise terms (about 19 s at 27 Hz), not at the end. The records as they are: never.
    let swapped = "the VO's positions are noisier than the UWB's";
    assert_eq!(warned_at(&out_of(&lines), swapped), Vec::<f64>::new());
    let given_for_each_other: Vec<String> = lines
        .iter()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).expect("json");
            let sensor = if v["sensor"] == "uwb" { "vo" } else { "uwb" };
            serde_json::json!({
                "sensor": sensor, "t_s": v["t_s"], "x_mm": v["x_mm"], "y_mm": v["y_mm"],
            })
            .to_string()
        })
        .collect();
    let (code, out, err) = run_stream(
        &["--plan", &plan],
        &(given_for_each_other.join("\n") + "\n"),
    );
    assert_eq!(code, 0, "{err}");
    let said = warned_at(&out, swapped);
    assert_eq!(said.len(), 1, "{err}");
    assert!((15.0..25.0).contains(&said[0]), "said at {said:?}");
    // The UWB's times in ms under `t_s`: said at its 1024th fix too, once, besides the
    // count of samples behind. The records as they are draw neither.
    let ms = "the UWB log's times look like ms under a t_s header";
    let (_, out, _) = run_stream(&["--plan", &plan], &(lines.join("\n") + "\n"));
    assert_eq!(warned_at(&out, "look like ms"), Vec::<f64>::new());
    let in_ms = uwb_edited(&logs, |v| {
        v["t_s"] = (v["t_s"].as_f64().expect("t") * 1000.0).into();
    });
    let (code, out, err) = run_stream(&["--plan", &plan], &in_ms);
    assert_eq!(code, 0, "{err}");
    let said = warned_at(&out, ms);
    assert_eq!(said.len(), 1, "{err}");
    assert!(
        said[0] < 1000.0 * end / 2.0,
        "said at {said:?} of {end} s, in ms"
    );
}

/// The logs' records in merged time order, each UWB record changed by `edit`: the input
/// of a stream.
fn uwb_edited(logs: &scfuse_sim::SimLogs, edit: impl Fn(&mut serde_json::Value)) -> String {
    let lines: Vec<String> = lines_of(logs)
        .iter()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).expect("json");
            if v["sensor"] == "uwb" {
                edit(&mut v);
            }
            v.to_string()
        })
        .collect();
    lines.join("\n") + "\n"
}

/// The times of the `warning` events among `lines` whose message holds `needle`.
fn warned_at(lines: &[serde_json::Value], needle: &str) -> Vec<f64> {
    events(lines, "warning")
        .into_iter()
        .filter(|e| e["message"].as_str().is_some_and(|m| m.contains(needle)))
        .map(|e| e["t_s"].as_f64().expect("t"))
        .collect()
}

/// On live input, the records held for the sensors' delays come out once a quiet spell has
/// made them due, not with the next record (here: the end of the input, which never comes
/// while the test waits).
#[test]
fn held_records_come_out_when_the_live_input_goes_quiet() {
    let d = Scratch::new("stream-quiet");
    let plan = d.write("plan.csv", "x_mm,y_mm\n0,0\n1000,0\n");
    let cfg = d.write("c.toml", "method = \"vo\"\n[time]\nuwb_delay_s = 0.25\n");
    let mut child = spawn_stream(&["--plan", &plan, "--config", &cfg]);
    let mut stdin = child.stdin.take().expect("stdin");
    let stdout = child.stdout.take().expect("stdout");
    let (tx, rx) = std::sync::mpsc::channel();
    let reader = std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    // 1 s of VO at 8 Hz; the last 0.25 s wait for any UWB fix that could precede them.
    let n = 9;
    let input: String = (0..n)
        .map(|k| format!("vo,{},{k},0\n", f64::from(k) * 0.125))
        .collect();
    stdin.write_all(input.as_bytes()).expect("write");
    stdin.flush().expect("flush");
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut got = 0;
    while got < n {
        let left = deadline.saturating_duration_since(Instant::now());
        let line = rx
            .recv_timeout(left)
            .unwrap_or_else(|_| panic!("{got} of {n} estimates before the input ended"));
        let v: serde_json::Value = serde_json::from_str(&line).expect("JSON");
        if v.get("event").is_none() {
            assert_eq!(v["t_s"].as_f64(), Some(f64::from(got) * 0.125), "{line}");
            got += 1;
        }
    }
    drop(stdin);
    let status = child.wait().expect("wait");
    reader.join().expect("reader");
    assert!(status.success());
}

#[test]
fn a_record_stamped_far_ahead_loses_its_sensor_unless_held_as_a_glitch() {
    let d = Scratch::new("stream-glitch");
    let (mut lines, logs) = records(7);
    let plan = d.write("plan.csv", &io::write_plan(&logs.plan));
    let clean = lines.join("\n") + "\n";
    // A UWB record stamped 1000 s ahead, half-way through the flight.
    let k = lines.len() / 2;
    lines.insert(
        k,
        r#"{"sensor":"uwb","t_s":99999.0,"x_mm":0,"y_mm":0}"#.to_string(),
    );
    let glitched = lines.join("\n") + "\n";
    let later_uwb = lines[k + 1..]
        .iter()
        .filter(|l| l.contains("\"uwb\""))
        .count() as u64;
    // SPEC's reading: every later UWB record is a backwards step.
    let (code, _, err) = run_stream(&["--plan", &plan], &glitched);
    assert_eq!(code, 0, "{err}");
    assert_eq!(summary_value(&err, "rejected"), later_uwb, "{err}");
    // Held as a glitch: dropped alone, the estimates those of the flight without it.
    let cfg = d.write("glitch.toml", "[time]\nglitch_ahead_s = 1.0\n");
    let (code, out, err) = run_stream(&["--plan", &plan, "--config", &cfg], &glitched);
    assert_eq!(code, 0, "{err}");
    assert_eq!(summary_value(&err, "rejected"), 1, "{err}");
    let glitch = events(&out, "warning")
        .into_iter()
        .filter(|e| {
            e["message"]
                .as_str()
                .is_some_and(|m| m.contains("dropped as a glitch"))
        })
        .count();
    assert_eq!(glitch, 1, "{err}");
    let (_, want, _) = run_stream(&["--plan", &plan], &clean);
    assert_eq!(estimates(&out), estimates(&want));
    assert_eq!(events(&out, "stop"), events(&want, "stop"));
}

/// A flight's records with the VO's clock restarted half-way (the device rebooted, its
/// stamps from 0 again), with its `reset` counter stepped there when `reset`; the VO
/// records after the restart stamped before the last one before it, and the restart's
/// time on the flight's clock.
fn vo_clock_restarted(lines: &[String], reset: bool) -> (Vec<String>, usize, f64) {
    let mut values: Vec<serde_json::Value> = lines
        .iter()
        .map(|l| serde_json::from_str(l).expect("record"))
        .collect();
    let k = values.len() / 2;
    let at = values[k..]
        .iter()
        .find(|v| v["sensor"] == "vo")
        .and_then(|v| v["t_s"].as_f64())
        .expect("a VO record after half-way");
    let before = values[..k]
        .iter()
        .rev()
        .find(|v| v["sensor"] == "vo")
        .and_then(|v| v["t_s"].as_f64())
        .expect("a VO record before half-way");
    let mut behind = 0;
    for (i, v) in values.iter_mut().enumerate() {
        if v["sensor"] == "vo" {
            if reset {
                v["reset"] = serde_json::json!(i64::from(i >= k));
            }
            if i >= k {
                let t = v["t_s"].as_f64().expect("t_s") - at;
                v["t_s"] = serde_json::json!(t);
                behind += usize::from(t < before);
            }
        }
    }
    let out = values.iter().map(|v| v.to_string()).collect();
    (out, behind, at)
}

/// Messages of the `warning` events that contain `needle`.
fn warnings_with<'a>(lines: &'a [serde_json::Value], needle: &str) -> Vec<&'a str> {
    events(lines, "warning")
        .into_iter()
        .filter_map(|e| e["message"].as_str())
        .filter(|m| m.contains(needle))
        .collect()
}

/// Beyond SPEC, `time.clock_step = "rebase"`: a VO whose clock restarts half-way through
/// the flight loses the rest of the flight under SPEC §2 (its records are behind the step
/// until the end), said in a handful of warnings, not one a record; rebased onto the
/// stream's clock, at the second record in a row behind both sensors or at once at a new
/// session, the flight gives the stops of the clean one.
#[test]
fn a_vo_clock_that_restarts_is_lost_under_spec_and_followed_when_rebased() {
    let d = Scratch::new("stream-clock-restart");
    let (lines, logs) = records(5);
    let plan = d.write("plan.csv", &io::write_plan(&logs.plan));
    let clean = lines.join("\n") + "\n";
    let (_, want, _) = run_stream(&["--plan", &plan], &clean);
    let want_stops = events(&want, "stop");
    let rebase = d.write("rebase.toml", "[time]\nclock_step = \"rebase\"\n");
    for reset in [false, true] {
        let (restarted, after, at) = vo_clock_restarted(&lines, reset);
        let input = restarted.join("\n") + "\n";
        // SPEC §2: every VO record after the restart is dropped, two warned about.
        let (code, out, err) = run_stream(&["--plan", &plan], &input);
        assert_eq!(code, 0, "{err}");
        assert_eq!(summary_value(&err, "rejected"), after as u64, "{err}");
        assert_eq!(warnings_with(&out, "VO sample at").len(), 2, "{err}");
        let counted = warnings_with(&out, "more VO samples were dropped");
        assert_eq!(counted.len(), 1);
        assert!(
            counted[0].starts_with(&format!("{} more", after - 2)),
            "{}",
            counted[0]
        );
        // Rebased: one record dropped (none at a new session), the stops of the clean
        // flight within a millimetre.
        let (code, out, err) = run_stream(&["--plan", &plan, "--config", &rebase], &input);
        assert_eq!(code, 0, "{err}");
        assert_eq!(summary_value(&err, "rejected"), u64::from(!reset), "{err}");
        let moved = warnings_with(&out, "are moved on by");
        assert_eq!(moved.len(), 1, "{moved:?}");
        let why = if reset {
            "at a new VO session"
        } else {
            "two records in a row"
        };
        assert!(moved[0].contains(why), "{}", moved[0]);
        let stops = events(&out, "stop");
        assert_eq!(stops.len(), want_stops.len());
        let mut worst: f64 = 0.0;
        for (a, b) in stops.iter().zip(&want_stops) {
            assert_eq!(a["source"], b["source"], "{a} {b}");
            let d = |k: &str| a[k].as_f64().unwrap_or(f64::NAN) - b[k].as_f64().unwrap_or(f64::NAN);
            let e = d("x_mm").hypot(d("y_mm"));
            worst = worst.max(if a["source"] == "missed" { 0.0 } else { e });
        }
        assert!(
            worst < 1.0,
            "reset {reset}: a stop {worst} mm from the clean flight's"
        );
        // The estimates after the restart are on the flight's clock.
        let last = estimates(&out).last().and_then(|e| e["t_s"].as_f64());
        let want_last = estimates(&want).last().and_then(|e| e["t_s"].as_f64());
        assert!(
            (last.unwrap_or(0.0) - want_last.unwrap_or(f64::NAN)).abs() < 0.05,
            "{last:?} {want_last:?} (restart at {at})"
        );
    }
}

/// `examples/live.toml` (the live options beyond SPEC together) on a bridge that forwards
/// the devices' own clocks, with all three of its faults in one flight: the UWB 0.25 s
/// late, one UWB record stamped far ahead, and the VO's clock restarting half-way (after
/// the delay's window). Every stop is found, and the stops after the delay is taken on and
/// the clock moved are those of the flight without the glitch and the restart, with the
/// delay set, within 3 mm.
#[test]
fn the_live_example_configuration_rides_out_a_late_uwb_a_glitch_and_a_restarted_clock() {
    let d = Scratch::new("stream-live-example");
    let logs = uwb_late(9, 0.25);
    let plan = d.write("plan.csv", &io::write_plan(&logs.plan));
    let lagged = lines_of(&logs);
    let (mut faulty, _, restart_at) = vo_clock_restarted(&lagged, false);
    let k = faulty.len() / 4;
    faulty.insert(
        k,
        r#"{"sensor":"uwb","t_s":5000.0,"x_mm":0,"y_mm":0}"#.into(),
    );
    let live = format!("{}/examples/live.toml", env!("CARGO_MANIFEST_DIR"));
    let (code, out, err) = run_stream(
        &["--plan", &plan, "--config", &live],
        &(faulty.join("\n") + "\n"),
    );
    assert_eq!(code, 0, "{err}");
    let set = d.write("set.toml", "[time]\nuwb_delay_s = 0.25\n");
    let (_, want, _) = run_stream(
        &["--plan", &plan, "--config", &set],
        &(lagged.join("\n") + "\n"),
    );
    let said = |needle: &str| warnings_with(&out, needle).len();
    assert_eq!(said("dropped as a glitch"), 1, "{err}");
    assert_eq!(
        said("are moved on by"),
        1,
        "{:?}",
        warnings_with(&out, "moved on")
    );
    let estimate = events(&out, "delay_estimate");
    assert_eq!(estimate.len(), 1, "{err}");
    let at = estimate[0]["t_s"].as_f64().expect("t");
    assert!(at < restart_at, "{at} {restart_at}");
    let (got, want) = (events(&out, "stop"), events(&want, "stop"));
    assert_eq!(got.len(), want.len());
    assert!(got.iter().all(|s| s["source"] != "missed"), "{err}");
    let mut compared = 0;
    for (a, b) in got.iter().zip(&want) {
        // The instances that begin after both (one lasts under 10 s).
        if b["t_s"].as_f64().is_some_and(|t| t > restart_at + 10.0) {
            let e = |k: &str| a[k].as_f64().expect(k) - b[k].as_f64().expect(k);
            assert!(e("x_mm").hypot(e("y_mm")) < 3.0, "{a} {b}");
            compared += 1;
        }
    }
    assert!(compared >= 4, "{compared}");
}

#[test]
fn malformed_out_of_order_and_oversize_records_are_counted_and_skipped() {
    let d = Scratch::new("stream-bad");
    let (lines, logs) = records(12);
    std::fs::write(d.path("plan.csv"), io::write_plan(&logs.plan)).expect("plan");
    let mut input = String::new();
    let mut bad = 0;
    for (k, l) in lines.iter().take(4000).enumerate() {
        input.push_str(l);
        input.push('\n');
        if k % 100 == 50 {
            for g in [
                "garbage",
                "{\"sensor\":\"uwb\"",
                "uwb,1,2",
                "vo,abc,1,2",
                "{\"sensor\":\"lidar\",\"t_s\":1,\"x_mm\":0,\"y_mm\":0}",
                "uwb,1,nan,0",
            ] {
                input.push_str(g);
                input.push('\n');
                bad += 1;
            }
        }
    }
    // Time going backwards for one sensor, and a line over the cap.
    input.push_str("uwb,0.0,0,0\n");
    input.push_str(&"x".repeat(10_000));
    input.push('\n');
    input.push_str("sensor,t_s,x_mm,y_mm\n# a comment\n\n");
    let (code, out, err) = run_stream(&["--plan", &d.s("plan.csv")], &input);
    assert_eq!(code, 0, "{err}");
    assert_eq!(summary_value(&err, "malformed"), bad);
    assert_eq!(summary_value(&err, "rejected"), 1);
    assert_eq!(summary_value(&err, "oversize"), 1);
    assert_eq!(summary_value(&err, "accepted"), 4000);
    let warnings = events(&out, "warning");
    let malformed = warnings
        .iter()
        .filter(|w| w["message"].as_str().unwrap_or("").contains("malformed"))
        .count();
    assert_eq!(malformed as u64, bad);
    assert!(warnings.iter().any(|w| w["message"]
        .as_str()
        .unwrap_or("")
        .contains("before the previous")));
    assert!(warnings
        .iter()
        .any(|w| w["message"].as_str().unwrap_or("").contains("size cap")));
    // The flight up to the cut still produced its estimates; stops never reached are reported.
    assert!(estimates(&out).len() > 3000);
    assert_eq!(events(&out, "stop").len(), 16);
}

#[test]
fn a_udp_flood_of_garbage_does_not_stop_the_stream() {
    let d = Scratch::new("stream-udp");
    let (lines, logs) = records(13);
    std::fs::write(d.path("plan.csv"), io::write_plan(&logs.plan)).expect("plan");
    let port = free_udp_port();
    let addr = format!("127.0.0.1:{port}");
    let mut child = spawn_stream(&["--plan", &d.s("plan.csv"), "--listen", &addr]);
    let mut err = BufReader::new(child.stderr.take().expect("stderr"));
    // Read stdout as it comes, as a consumer would: a full pipe must not be what we test.
    let mut child_out = child.stdout.take().expect("stdout");
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut child_out, &mut s);
        s
    });
    let mut first = String::new();
    err.read_line(&mut first).expect("listening line");
    assert!(first.contains("listening"), "{first}");
    let sock = std::net::UdpSocket::bind("127.0.0.1:0").expect("bind");
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    for k in 0..20_000 {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        let len = (rng % 300) as usize + 1;
        let junk: Vec<u8> = (0..len).map(|i| (rng >> (i % 56)) as u8).collect();
        let _ = sock.send_to(&junk, &addr);
        if k % 1000 == 0 {
            let _ = sock.send_to(&vec![b'a'; 9000], &addr);
        }
    }
    // Then real records, paced so the socket buffer keeps up.
    for chunk in lines[..3000].chunks(20) {
        let _ = sock.send_to((chunk.join("\n") + "\n").as_bytes(), &addr);
        std::thread::sleep(Duration::from_micros(300));
    }
    std::thread::sleep(Duration::from_millis(500));
    let _ = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status();
    let stdout = reader.join().expect("stdout reader");
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut err, &mut rest).expect("read");
    let status = child.wait().expect("wait");
    assert!(
        status.success(),
        "SIGTERM ends the stream cleanly: {status:?} {rest}"
    );
    assert!(rest.contains("stream summary"), "{rest}");
    let accepted = summary_value(&rest, "accepted");
    assert!(
        accepted >= 2500,
        "valid records after the flood were processed: {accepted}\n{rest}"
    );
    assert!(
        summary_value(&rest, "malformed") + summary_value(&rest, "queue_dropped") > 1000,
        "{rest}"
    );
    assert!(summary_value(&rest, "oversize") >= 1, "{rest}");
    let est = stdout.lines().filter(|l| !l.contains("\"event\"")).count();
    assert!(est >= 2000, "{est}");
}

#[test]
fn udp_refuses_a_non_loopback_address_by_default() {
    let d = Scratch::new("stream-remote");
    let p = d.write("plan.csv", "0,0\n1000,0\n");
    let o = scfuse(&["stream", "--plan", &p, "--listen", "0.0.0.0:0"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("--allow-remote"), "{}", stderr(&o));
}

/// A serial link to the flight controller unplugged in flight and plugged back in (a
/// pseudo-terminal closed, and another at the same path half a second later): the stream
/// goes on, opens the link again, and pymavlink reads messages from both; what could not
/// be sent in between is counted.
#[test]
fn a_serial_link_unplugged_and_plugged_back_in_is_opened_again() {
    require_python_module("pymavlink");
    let d = Scratch::new("stream-serial");
    write_records(&d, 15);
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/py/serial_reopen.py");
    let o = Command::new("python3")
        .args([
            script,
            env!("CARGO_BIN_EXE_scfuse"),
            &d.s("plan.csv"),
            &d.s("records.ndjson"),
            &d.s(""),
        ])
        .output()
        .expect("python3");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value =
        serde_json::from_slice(&o.stdout).expect("one JSON line from the script");
    let err = r["stderr"].as_str().expect("stderr");
    assert_eq!(r["code"], 0, "{err}");
    let (before, after) = (
        r["before"].as_u64().expect("before"),
        r["after"].as_u64().expect("after"),
    );
    assert!(
        before >= 100 && after >= 100,
        "{before} then {after}: {err}"
    );
    assert!(err.contains("sends in a row failed"), "{err}");
    assert!(err.contains("open again"), "{err}");
    assert!(summary_value(err, "mavlink_reopened") >= 1, "{err}");
    // Every message counted as sent was read, but for any a busy machine's pty cut short.
    let sent = summary_value(err, "mavlink_vpe");
    assert!(
        before + after <= sent && 10 * (before + after) >= 9 * sent,
        "{before} + {after} read of {sent} sent: {err}"
    );
}

/// Standard output that fails (its reader gone) does not cut the autopilot off: with
/// MAVLink the stream says so once, counts the lines it could not write, and sends every
/// message it sends with standard output intact; without MAVLink the failure ends it.
#[test]
fn a_failing_standard_output_does_not_stop_the_mavlink_feed() {
    let d = Scratch::new("stream-stdout-gone");
    write_records(&d, 16);
    // A receiver that never reads: the datagrams queue or are dropped, never refused.
    let rx = std::net::UdpSocket::bind("127.0.0.1:0").expect("bind");
    let link = format!("udpout:{}", rx.local_addr().expect("addr"));
    let run = |mavlink: bool, reader: bool| {
        let plan = d.s("plan.csv");
        let mut args = vec!["stream", "--plan", &plan];
        if mavlink {
            args.extend(["--mavlink", &link]);
        }
        let mut child = Command::new(env!("CARGO_BIN_EXE_scfuse"))
            .args(&args)
            .stdin(std::fs::File::open(d.path("records.ndjson")).expect("records"))
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("scfuse stream");
        let out = child.stdout.take().expect("stdout");
        let kept = if reader {
            Some(std::thread::spawn(move || {
                std::io::read_to_string(out)
                    .expect("stdout")
                    .lines()
                    .count()
            }))
        } else {
            drop(out);
            None
        };
        let o = child.wait_with_output().expect("wait");
        let n = kept.map(|k| k.join().expect("reader"));
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
            n,
        )
    };
    let (code, intact, n) = run(true, true);
    assert_eq!(code, Some(0), "{intact}");
    let (code, cut, _) = run(true, false);
    assert_eq!(code, Some(0), "{cut}");
    assert!(cut.contains("writing standard output failed"), "{cut}");
    assert_eq!(
        summary_value(&cut, "mavlink_vpe"),
        summary_value(&intact, "mavlink_vpe")
    );
    let lost = summary_value(&cut, "stdout_lines_lost");
    assert!(lost > 0 && lost <= n.expect("lines") as u64, "{cut}");
    let (code, alone, _) = run(false, false);
    assert_eq!(code, Some(1), "{alone}");
    assert!(alone.contains("writing standard output"), "{alone}");
}

#[test]
fn mavlink_reaches_pymavlink_with_matching_positions_and_reset_counter() {
    require_python_module("pymavlink");
    let d = Scratch::new("stream-mavlink");
    let (lines, logs) = write_records(&d, 14);
    let port = free_udp_port();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/py/mavlink_rx.py");
    let mut rx = Command::new("python3")
        .args([script, &port.to_string(), "3", "120"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("python3");
    let mut rx_out = BufReader::new(rx.stdout.take().expect("stdout"));
    let mut ready = String::new();
    rx_out.read_line(&mut ready).expect("ready");
    assert_eq!(ready.trim(), "ready");
    let restarts_file = d.path("restarts.txt");
    let on_restart = format!("echo $SCFUSE_STOP >> {}", restarts_file.display());
    let started = Instant::now();
    let (code, out, err) = run_stream(
        &[
            "--plan",
            &d.s("plan.csv"),
            "--mavlink",
            &format!("udpout:127.0.0.1:{port}"),
            "--on-restart",
            &on_restart,
        ],
        &(lines.join("\n") + "\n"),
    );
    assert_eq!(code, 0, "{err}");
    let mut received = String::new();
    std::io::Read::read_to_string(&mut rx_out, &mut received).expect("receiver output");
    let status = rx.wait().expect("receiver");
    assert!(status.success(), "receiver failed");
    assert!(started.elapsed() < Duration::from_secs(100));
    check_received(&received, &out, &err, &logs);
    // The restart command ran once per VO restart request.
    std::thread::sleep(Duration::from_millis(300));
    let ran = std::fs::read_to_string(&restarts_file).unwrap_or_default();
    assert_eq!(
        ran.lines().count(),
        events(&out, "vo_restart").len(),
        "{ran}"
    );
}

/// What `tests/py/mavlink_rx.py` printed of the messages of a stream run (its standard
/// output `out` and error `err`, on the flight of `logs`), held to the run: every
/// message the stream counts as sent, at 30 Hz, a HEARTBEAT, each position that of the
/// estimate of its timestamp in NED metres, `reset_counter` the corrections so far.
fn check_received(
    received: &str,
    out: &[serde_json::Value],
    err: &str,
    logs: &scfuse_sim::SimLogs,
) {
    let msgs: Vec<serde_json::Value> = received
        .lines()
        .map(|l| serde_json::from_str(l).expect("json"))
        .collect();
    let vpe: Vec<_> = msgs
        .iter()
        .filter(|m| m["type"] == "VISION_POSITION_ESTIMATE")
        .collect();
    let hb = msgs.iter().filter(|m| m["type"] == "HEARTBEAT").count();
    assert!(hb >= 1, "no HEARTBEAT");
    assert_eq!(
        vpe.len() as u64,
        summary_value(err, "mavlink_vpe"),
        "every message arrived"
    );
    // ~30 Hz in data time over the flight.
    let span = logs.truth.last().expect("truth").t_s;
    assert!(
        (vpe.len() as f64 - 30.0 * span).abs() < 0.05 * 30.0 * span,
        "{} messages over {span} s",
        vpe.len()
    );
    let est = estimates(out);
    let corrections: Vec<f64> = events(out, "correction")
        .iter()
        .map(|e| e["t_s"].as_f64().expect("t"))
        .collect();
    assert!(!corrections.is_empty(), "the worst case needs corrections");
    let mut k = 0;
    for m in &vpe {
        let usec = m["usec"].as_u64().expect("usec");
        // The estimate this message was made from: same timestamp (µs).
        while k < est.len() && ((est[k]["t_s"].as_f64().expect("t") * 1e6).round() as u64) < usec {
            k += 1;
        }
        let e = est
            .get(k)
            .unwrap_or_else(|| panic!("no estimate at {usec} µs"));
        let (x_mm, y_mm) = (
            e["x_mm"].as_f64().expect("x"),
            e["y_mm"].as_f64().expect("y"),
        );
        // NED: x = north = world y, y = east = world x, metres; z = −1 m.
        assert!(
            (m["x"].as_f64().expect("x") * 1000.0 - y_mm).abs() <= 1.0,
            "{m} vs {e}"
        );
        assert!(
            (m["y"].as_f64().expect("y") * 1000.0 - x_mm).abs() <= 1.0,
            "{m} vs {e}"
        );
        assert!((m["z"].as_f64().expect("z") + 1.0).abs() < 1e-6);
        let t = usec as f64 / 1e6;
        let expected = corrections.iter().filter(|&&c| c <= t + 1e-7).count() as u64 % 256;
        assert_eq!(
            m["reset_counter"].as_u64(),
            Some(expected),
            "reset_counter at {t} s"
        );
        let cov = m["covariance"].as_array().expect("covariance");
        assert_eq!(cov.len(), 21);
        assert!(cov[0].as_f64().expect("var") > 0.0 && cov[1].as_f64() == Some(0.0));
        assert_eq!(m["compid"], 197);
    }
    let last = vpe.last().expect("messages")["reset_counter"]
        .as_u64()
        .expect("counter");
    assert_eq!(last, corrections.len() as u64);
}

/// `scfuse eval` scores `stream`'s standard output (NDJSON, its events skipped) as it
/// scores `fuse`'s CSV of the same flight: the same tables, line for line. A line that is
/// no estimate's is named by line.
#[test]
fn eval_reads_the_streams_output_as_fuses() {
    let d = Scratch::new("eval-ndjson");
    let (_, logs) = write_records(&d, 14);
    write_logs(&d, &logs);
    std::fs::write(d.path("truth.csv"), io::write_truth(&logs.truth)).expect("truth");
    let o = Command::new(env!("CARGO_BIN_EXE_scfuse"))
        .args(["stream", "--plan", &d.s("plan.csv")])
        .stdin(std::fs::File::open(d.path("records.ndjson")).expect("records"))
        .output()
        .expect("stream");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::write(d.path("live.ndjson"), &o.stdout).expect("write");
    let o = crate::util::fuse(&d, &["--out", &d.s("fused.csv")]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let eval = |fused: &str| {
        crate::util::scfuse(&[
            "eval",
            "--plan",
            &d.s("plan.csv"),
            "--truth",
            &d.s("truth.csv"),
            &d.s(fused),
        ])
    };
    let (live, replay) = (eval("live.ndjson"), eval("fused.csv"));
    assert!(
        live.status.success(),
        "{}",
        String::from_utf8_lossy(&live.stderr)
    );
    assert_eq!(
        String::from_utf8_lossy(&live.stdout),
        String::from_utf8_lossy(&replay.stdout)
    );
    assert!(String::from_utf8_lossy(&live.stdout).contains("| outputs | "));
    // A line that is no estimate's.
    let text = d.read("live.ndjson");
    let mut lines: Vec<&str> = text.lines().collect();
    let k = lines
        .iter()
        .position(|l| !l.contains("\"event\""))
        .expect("an estimate");
    lines[k] = "{\"t_s\":1.0,\"x_mm\":\"far\",\"y_mm\":0,\"source\":\"vo\"}";
    d.write("bad.ndjson", &lines.join("\n"));
    let o = eval("bad.ndjson");
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains(&format!(
            "bad.ndjson:{}:12: key x_mm: expected a finite number, found \"far\"",
            k + 1
        )) && e.lines().count() == 1,
        "{e}"
    );
}

/// An `--on-restart` command that fails (a T265 that was not rebooted) is said on stderr
/// with its stop and counted, each time; one that succeeds is not.
#[test]
fn a_failing_restart_command_is_said_and_counted() {
    let d = Scratch::new("stream-restart-fails");
    let (lines, _) = write_records(&d, 14);
    let input = lines.join("\n") + "\n";
    let plan = d.s("plan.csv");
    let (code, out, err) = run_stream(&["--plan", &plan, "--on-restart", "exit 3"], &input);
    assert_eq!(code, 0, "{err}");
    let restarts = events(&out, "vo_restart");
    assert!(!restarts.is_empty(), "the worst case asks for VO restarts");
    assert_eq!(
        summary_value(&err, "restart_cmd_errors"),
        restarts.len() as u64,
        "{err}"
    );
    let said: Vec<_> = err
        .lines()
        .filter(|l| l.contains("--on-restart for stop"))
        .collect();
    assert_eq!(said.len(), restarts.len(), "{err}");
    assert!(
        said.iter().all(|l| l.ends_with("failed: exit status: 3")),
        "{said:?}"
    );
    let (code, _, err) = run_stream(&["--plan", &plan, "--on-restart", "true"], &input);
    assert_eq!(code, 0, "{err}");
    assert!(
        !err.contains("restart_cmd_errors") && !err.contains("--on-restart"),
        "{err}"
    );
}

/// Beyond the UDP of the test above: `--mavlink file:PATH` records the frames as they go
/// on the wire (as a telemetry log for a `.tlog`), and `--mavlink tcpout:HOST:PORT`
/// reaches a TCP server (ArduPilot's SITL listens on 5760); pymavlink reads all three,
/// with the same checks.
#[test]
fn mavlink_recorded_to_a_file_and_sent_over_tcp_reaches_pymavlink() {
    require_python_module("pymavlink");
    let d = Scratch::new("stream-mavlink-file-tcp");
    let (lines, logs) = write_records(&d, 14);
    let input = lines.join("\n") + "\n";
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/py/mavlink_rx.py");
    let receive = |where_: &str| {
        Command::new("python3")
            .args([script, where_, "3", "120"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("python3")
    };
    let stream_to = |addr: &str| {
        let (code, out, err) = run_stream(&["--plan", &d.s("plan.csv"), "--mavlink", addr], &input);
        assert_eq!(code, 0, "{addr}: {err}");
        (out, err)
    };
    // A recording, and a telemetry log, read once the stream has ended.
    for name in ["sent.mavlink", "sent.tlog"] {
        let file = d.s(name);
        let (out, err) = stream_to(&format!("file:{file}"));
        let rx = receive(&format!("file:{file}"));
        let o = rx.wait_with_output().expect("receiver");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let received = String::from_utf8_lossy(&o.stdout);
        check_received(received.trim_start_matches("ready\n"), &out, &err, &logs);
    }
    // A TCP server, listening before the stream starts.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a free port")
        .port();
    let mut rx = receive(&format!("tcpin:127.0.0.1:{port}"));
    let mut rx_out = BufReader::new(rx.stdout.take().expect("stdout"));
    let mut ready = String::new();
    rx_out.read_line(&mut ready).expect("ready");
    assert_eq!(ready.trim(), "ready");
    let (out, err) = stream_to(&format!("tcpout:127.0.0.1:{port}"));
    let mut received = String::new();
    std::io::Read::read_to_string(&mut rx_out, &mut received).expect("receiver output");
    assert!(rx.wait().expect("receiver").success(), "receiver failed");
    check_received(&received, &out, &err, &logs);
    assert_eq!(summary_value(&err, "mavlink_undelivered"), 0, "{err}");
}

/// The variance sent for filtered UWB: with SPEC's P (`mavlink.uwb_var = "p"`), the
/// stream says once that it understates the error, and it does, by two orders of
/// magnitude in variance against the truth; with `"consistent"` nothing is said and what
/// is sent is within a factor of 2 of the error the truth shows, for self-corrective and
/// for `ctra-uwb` (pymavlink decodes the recordings). The VO's configured variance is left
/// as it is, and `mavlink.vo_var = "consistent"` raises it, never below, to what the hovers
/// measured.
#[test]
fn the_variance_sent_for_filtered_uwb_is_said_to_understate_and_can_follow_the_innovations() {
    require_python_module("pymavlink");
    let d = Scratch::new("stream-uwb-var");
    let (lines, logs) = write_records(&d, 14);
    let input = lines.join("\n") + "\n";
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/py/mavlink_rx.py");
    let consistent = d.write("consistent.toml", "[mavlink]\nuwb_var = \"consistent\"\n");
    let truth = |t: f64| {
        scfuse_core::metrics::truth_at(&logs.truth, t).expect("a message within the truth")
    };
    // (the said warnings, the mean squared error per axis over the mean variance sent, for
    // the messages made from filtered UWB)
    let run = |extra: &[&str], name: &str| -> (Vec<String>, f64, Vec<f64>) {
        let file = d.s(name);
        let addr = format!("file:{file}");
        let plan = d.s("plan.csv");
        let mut args = vec!["--plan", plan.as_str(), "--mavlink", addr.as_str()];
        args.extend_from_slice(extra);
        let (code, out, err) = run_stream(&args, &input);
        assert_eq!(code, 0, "{err}");
        let said: Vec<String> = events(&out, "warning")
            .iter()
            .filter_map(|w| w["message"].as_str())
            .filter(|m| m.contains("understates its error"))
            .map(str::to_string)
            .collect();
        let o = Command::new("python3")
            .args([script, &addr, "3", "120"])
            .output()
            .expect("python3");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let est = estimates(&out);
        let (mut err2, mut var, mut n) = (0.0, 0.0, 0usize);
        let mut vo_cov = Vec::new();
        let mut k = 0;
        for line in String::from_utf8_lossy(&o.stdout).lines().skip(1) {
            let m: serde_json::Value = serde_json::from_str(line).expect("json");
            if m["type"] != "VISION_POSITION_ESTIMATE" {
                continue;
            }
            let usec = m["usec"].as_u64().expect("usec");
            while k < est.len()
                && ((est[k]["t_s"].as_f64().expect("t") * 1e6).round() as u64) < usec
            {
                k += 1;
            }
            let e = est[k];
            let cov = m["covariance"][0].as_f64().expect("covariance") * 1e6;
            if e["source"] != "uwb" {
                vo_cov.push(cov);
                continue;
            }
            let p = scfuse_core::p2(
                m["y"].as_f64().expect("y") * 1000.0,
                m["x"].as_f64().expect("x") * 1000.0,
            );
            err2 += (p - truth(usec as f64 / 1e6)).norm_squared() / 2.0;
            var += cov;
            n += 1;
        }
        assert!(n > 100, "{n} messages from filtered UWB");
        (said, err2 / var, vo_cov)
    };
    let configured =
        |covs: &[f64]| covs.len() > 100 && covs.iter().all(|c| (c - 100.0).abs() < 1e-3);
    let (said_p, p_ratio, vo_cov) = run(&[], "p.mavlink");
    assert!(
        configured(&vo_cov),
        "the VO's configured variance: {vo_cov:?}"
    );
    assert_eq!(said_p.len(), 1, "said once: {said_p:?}");
    assert!(p_ratio > 100.0, "P understates: {p_ratio}");
    let (said, ratio, vo_cov) = run(&["--config", consistent.as_str()], "consistent.mavlink");
    assert!(said.is_empty(), "{said:?}");
    assert!(
        configured(&vo_cov),
        "the VO's configured variance: {vo_cov:?}"
    );
    assert!((0.5..2.0).contains(&ratio), "{ratio}");
    assert!(ratio < p_ratio / 20.0, "{ratio} against {p_ratio}");
    // The filtered UWB alone (ctra-uwb, every output from the filter), which does not
    // switch to the filter when it disagrees with the VO.
    let alone = d.write(
        "ctra-uwb.toml",
        "method = \"ctra-uwb\"\n[mavlink]\nuwb_var = \"consistent\"\n",
    );
    let (said, ctra_ratio, _) = run(&["--config", alone.as_str()], "ctra-uwb.mavlink");
    assert!(said.is_empty(), "{said:?}");
    assert!((0.5..2.0).contains(&ctra_ratio), "{ctra_ratio}");
    let measured = d.write("vo-var.toml", "[mavlink]\nvo_var = \"consistent\"\n");
    let (_, _, vo_cov) = run(&["--config", measured.as_str()], "vo-var.mavlink");
    let (low, high) = vo_cov
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(l, h), &c| (l.min(c), h.max(c)));
    assert!(vo_cov.len() > 100, "{} messages from the VO", vo_cov.len());
    assert!(low > 100.0 - 1e-3, "below the configured variance: {low}");
    assert!(high > 110.0, "never raised: {high}");
    eprintln!(
        "filtered UWB, mean squared error per axis over the mean variance sent: {p_ratio:.1} \
         with P, {ratio:.2} with \"consistent\", {ctra_ratio:.2} for ctra-uwb with \
         \"consistent\"; with P, stream said: {}; the VO's measured variance {:.1} to {:.1} \
         mm per axis",
        said_p[0],
        low.sqrt(),
        high.sqrt()
    );
    // The README's "The covariance sent" gives these figures.
    readme_says(&[
        format!(
            "{p_ratio:.1} with P ({:.0}-fold in standard deviation), {ratio:.2} with \
             `\"consistent\"` (1 for a covariance that matches the error), {ctra_ratio:.2} \
             for `ctra-uwb`",
            p_ratio.sqrt()
        ),
        format!(
            "the VO's messages carry {:.1} to {:.1} mm.",
            low.sqrt(),
            high.sqrt()
        ),
    ]);
    crate::readme_text::architecture_says(&[format!(
        "The same flight then reads {ratio:.2} (`ctra-uwb` {ctra_ratio:.2})"
    )]);
}

/// The VO's configured variance (`mavlink.vo_var_m2`): `stream --mavlink` says once that it
/// understates where the stop estimates that correct the VO scatter by more than twice
/// that variance (a UWB at 10 Hz, whose VO rows err by 16 to 17 mm per axis against
/// the 10 mm configured: `the_vo_variance_against_the_vo_rows_error`), not in the
/// laboratory (either case), never without `--mavlink`, and not once `mavlink.vo_var = "consistent"`
/// sends the measured variance.
#[test]
fn the_stream_says_when_the_configured_vo_variance_understates() {
    let d = Scratch::new("stream-vo-var");
    let mut sparse = Scenario::default();
    sparse.uwb.rate_hz = 10.0;
    let consistent = d.write("vo.toml", "[mavlink]\nvo_var = \"consistent\"\n");
    let needle = "of mavlink.vo_var_m2 sent while the VO is the source";
    for (name, sc, case) in [
        ("sparse", sparse, Case::Worst),
        ("lab", Scenario::default(), Case::Worst),
        ("lab", Scenario::default(), Case::Best),
    ] {
        let logs = simulate(&sc, case, 1);
        std::fs::write(d.path("plan.csv"), io::write_plan(&logs.plan)).expect("plan");
        let records = d.path(&format!("{name}.ndjson"));
        std::fs::write(&records, lines_of(&logs).join("\n") + "\n").expect("records");
        let link = format!("file:{}", d.s(&format!("{name}.mavlink")));
        let plan = d.s("plan.csv");
        for (extra, expect) in [
            (vec!["--mavlink", link.as_str()], name == "sparse"),
            (vec![], false),
            (
                vec!["--mavlink", link.as_str(), "--config", consistent.as_str()],
                false,
            ),
        ] {
            let mut args = vec!["--plan", plan.as_str()];
            args.extend(extra.iter().copied());
            let (code, lines, err) = run_stream_file(&args, &records);
            assert_eq!(code, 0, "{err}");
            let said = warnings_with(&lines, needle);
            assert_eq!(
                said.len(),
                usize::from(expect),
                "{name} {extra:?}: {said:?}"
            );
            if let Some(w) = said.first() {
                assert!(w.contains("set mavlink.vo_var = \"consistent\""), "{w}");
                eprintln!("{name}: {w}");
                // The README quotes it with its two explanations left out.
                let (head, rest) = w.split_once(" (").expect("an explanation in brackets");
                let (_, rest) = rest.split_once("), ").expect("its end");
                let (mid, rest) = rest.split_once(": ").expect("the source");
                let (_, tail) = rest.split_once("; ").expect("the advice");
                readme_says(&[format!("`{head} (…), {mid}: … {tail}`")]);
            }
        }
    }
}

/// The end of a stream says, as `fuse` does, that β is below the filtered UWB's noise on
/// a flight whose UWB ranges scatter by 250 mm (the laboratory's scenario otherwise), and
/// where β ended with `examples/beta-noise.toml`; the laboratory's own flight is not told.
#[test]
fn the_end_of_a_stream_says_a_beta_below_the_uwb_noise() {
    let d = Scratch::new("stream-beta-noise");
    let mut noisy = Scenario::default();
    noisy.uwb.range_sd_mm = 250.0;
    for (name, sc) in [("noisy", noisy), ("lab", Scenario::default())] {
        let logs = simulate(&sc, Case::Best, 2);
        std::fs::write(d.path("plan.csv"), io::write_plan(&logs.plan)).expect("plan");
        let records = d.path(&format!("{name}.ndjson"));
        std::fs::write(&records, lines_of(&logs).join("\n") + "\n").expect("records");
        let (code, lines, err) = run_stream_file(&["--plan", &d.s("plan.csv")], &records);
        assert_eq!(code, 0, "{err}");
        let said = warnings_with(&lines, "is below the filtered UWB's noise");
        assert_eq!(said.len(), usize::from(name == "noisy"), "{name}: {said:?}");
        if name == "noisy" {
            let config = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/beta-noise.toml");
            let (code, lines, err) =
                run_stream_file(&["--plan", &d.s("plan.csv"), "--config", config], &records);
            assert_eq!(code, 0, "{err}");
            assert!(warnings_with(&lines, "is below the filtered UWB's noise").is_empty());
            assert_eq!(warnings_with(&lines, "beta raised from 30.0").len(), 1);
            assert_eq!(warnings_with(&lines, "beta ended at").len(), 1);
        }
    }
}
