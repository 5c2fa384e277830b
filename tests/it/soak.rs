//! The stream soak (issue 7): an hour of a simulated flight (the lab loop flown 31 times)
//! through the `scfuse stream` binary as fast as it takes it, with malformed records mixed
//! in. Checks that every valid record was accepted and produced exactly the outputs of the
//! in-process engine (none lost), that the summary counts match what was sent, that no
//! output holds NaN, and that the resident memory did not grow. It prints the real-time
//! factor it reached; speed targets live in `cargo bench --bench stream`, not here.

use std::io::{BufRead, BufReader, Write};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::util::Scratch;

#[path = "../../benches/common/mod.rs"]
mod procfs;
use scfuse_core::stream::StreamEngine;
use scfuse_core::{io, run, Config, Sample};
use scfuse_sim::{simulate, Case, Scenario};

/// The malformed records mixed in, in turn: each must be counted and skipped.
const BAD: [&str; 8] = [
    "{\"sensor\":\"uwb\",\"t_s\":",
    "{\"sensor\":\"lidar\",\"t_s\":1,\"x_mm\":0,\"y_mm\":0}",
    "{\"sensor\":\"vo\",\"t_s\":\"soon\",\"x_mm\":0,\"y_mm\":0}",
    "vo,12.0,NaN,3.0",
    "\u{fffd}\u{fffd}garbage\u{1}\u{2}",
    "{\"sensor\":\"vo\",\"t_s\":1e999,\"x_mm\":0,\"y_mm\":0}",
    "[1,2,3]",
    "uwb,1.0,2.0",
];

fn summary_value(line: &str, key: &str) -> u64 {
    line.split_whitespace()
        .find_map(|kv| kv.strip_prefix(&format!("{key}=")))
        .unwrap_or_else(|| panic!("{key} not in {line}"))
        .parse()
        .expect("number")
}

#[test]
fn one_hour_of_stream_loses_nothing_and_memory_stays_flat() {
    let mut sc = Scenario::default();
    let one = sc.flight.stops.clone();
    sc.flight.stops = (0..31).flat_map(|_| one.clone()).collect();
    let logs = simulate(&sc, Case::Worst, 2);
    let span_s = logs.truth.last().map_or(0.0, |t| t.t_s);
    assert!(span_s > 3600.0, "an hour of data, got {span_s} s");
    let cfg = Config::default();
    let mut lines = Vec::new();
    let mut bad = 0u64;
    for (k, s) in run::merged(&logs.uwb, &logs.vo.samples, &cfg).enumerate() {
        if k % 97 == 96 {
            lines.push(BAD[(k / 97) % BAD.len()].to_string());
            bad += 1;
        }
        lines.push(match s {
            Sample::Uwb(u) => format!(
                r#"{{"sensor":"uwb","t_s":{:.6},"x_mm":{:.3},"y_mm":{:.3}}}"#,
                u.t_s, u.p_world_mm.x, u.p_world_mm.y
            ),
            Sample::Vo(v) => format!("vo,{:.6},{:.3},{:.3}", v.t_s, v.p_vo_mm.x, v.p_vo_mm.y),
        });
    }
    let valid = lines.len() as u64 - bad;

    // What the same lines give in process: the reference for "none lost".
    let plan = logs.plan_points();
    let mut engine = StreamEngine::new(&cfg, &plan, false);
    let (mut want_est, mut want_ev) = (0u64, 0u64);
    for l in &lines {
        let o = engine.push_line(l.as_bytes());
        want_est += o.estimates.len() as u64;
        want_ev += o.events.len() as u64;
    }
    let o = engine.finish();
    want_est += o.estimates.len() as u64;
    want_ev += o.events.len() as u64;

    let d = Scratch::new("soak");
    std::fs::write(d.path("plan.csv"), io::write_plan(&logs.plan)).expect("plan");
    let mut child = Command::new(env!("CARGO_BIN_EXE_scfuse"))
        .args(["stream", "--plan", &d.s("plan.csv")])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn scfuse stream");
    let pid = child.id();
    let mut stdin = child.stdin.take().expect("stdin");
    let stdout = child.stdout.take().expect("stdout");
    let reader = std::thread::spawn(move || {
        let (mut est, mut ev, mut non_finite) = (0u64, 0u64, 0u64);
        for l in BufReader::new(stdout).lines() {
            let l = l.expect("stdout line");
            let v: serde_json::Value = serde_json::from_str(&l).expect("stdout is NDJSON");
            if v.get("event").is_some() {
                ev += 1;
            } else {
                est += 1;
                for k in ["t_s", "x_mm", "y_mm"] {
                    if !v[k].as_f64().is_some_and(f64::is_finite) {
                        non_finite += 1;
                    }
                }
            }
        }
        (est, ev, non_finite)
    });
    let started = Instant::now();
    // Feed in chunks, sampling the resident memory as the stream goes.
    let mut rss = Vec::new();
    let chunk = lines.len() / 50 + 1;
    for (i, part) in lines.chunks(chunk).enumerate() {
        let mut text = part.join("\n");
        text.push('\n');
        stdin.write_all(text.as_bytes()).expect("feed");
        stdin.flush().expect("flush");
        std::thread::sleep(Duration::from_millis(5));
        if let Some(k) = procfs::status_kib(&pid.to_string(), "VmRSS") {
            rss.push((i, k));
        }
    }
    drop(stdin);
    let (est, ev, non_finite) = reader.join().expect("reader");
    let out = child.wait_with_output().expect("wait");
    let wall = started.elapsed().as_secs_f64();
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    let summary = err
        .lines()
        .find(|l| l.contains("stream summary"))
        .unwrap_or_else(|| panic!("no summary in {err}"));

    // None lost: every valid record accepted, every output the engine gives delivered.
    assert_eq!(summary_value(summary, "lines"), lines.len() as u64);
    assert_eq!(summary_value(summary, "records"), valid);
    assert_eq!(summary_value(summary, "accepted"), valid);
    assert_eq!(summary_value(summary, "malformed"), bad);
    assert_eq!(summary_value(summary, "rejected"), 0);
    assert_eq!(summary_value(summary, "estimates"), est);
    assert_eq!(est, want_est, "estimates lost on the way out");
    assert_eq!(ev, want_ev, "events lost on the way out");
    assert_eq!(non_finite, 0);
    assert_eq!(summary_value(summary, "stops"), plan.len() as u64);

    // Flat memory: after the first fifth of the hour, the resident set grows by less than
    // 4 MiB (what it holds is bounded; see ARCHITECTURE.md, "Bounds").
    let early = rss
        .iter()
        .filter(|(i, _)| *i >= 10)
        .map(|r| r.1)
        .next()
        .expect("memory samples");
    let peak = rss.iter().map(|r| r.1).max().expect("memory samples");
    assert!(
        peak <= early + 4096,
        "resident memory grew from {early} KiB to {peak} KiB: {rss:?}"
    );
    println!(
        "soak: {:.0} min of data, {} records ({} malformed) in {:.1} s = {:.0}× real time; RSS {} → {} KiB",
        span_s / 60.0,
        lines.len(),
        bad,
        wall,
        span_s / wall,
        early,
        peak
    );
}
