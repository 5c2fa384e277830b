//! Stream benchmark (prints figures; not a timed test): one hour of a simulated flight (the
//! lab loop flown 30 times, 480 stops) as NDJSON records with 1 % malformed lines.
//!
//! 1. In process, `StreamEngine::push_line` + NDJSON formatting: records/s, per-record
//!    latency (record in → estimate out) p50/p99/max, and resident memory every 10 minutes
//!    of data time.
//! 2. The binary, `scfuse stream < records > /dev/null`: records/s end to end and its
//!    resident memory sampled while it runs.
//!
//! `cargo bench --bench stream`
// A benchmark may panic on a broken fixture.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::io::Write;
use std::time::{Duration, Instant};

use scfuse_core::stream::{estimate_json, StreamEngine};
use scfuse_core::{io, run, Config, Sample};
use scfuse_sim::{simulate, Case, Scenario};

fn main() {
    let mut sc = Scenario::default();
    let one = sc.flight.stops.clone();
    sc.flight.stops = (0..30).flat_map(|_| one.clone()).collect();
    let logs = simulate(&sc, Case::Worst, 1);
    let cfg = Config::default();
    let mut lines = Vec::new();
    for (k, s) in run::merged(&logs.uwb, &logs.vo.samples, &cfg).enumerate() {
        if k % 100 == 99 {
            lines.push("{\"sensor\":\"uwb\",\"t_s\":".to_string());
        }
        lines.push(match s {
            Sample::Uwb(u) => format!(
                r#"{{"sensor":"uwb","t_s":{:.6},"x_mm":{:.3},"y_mm":{:.3}}}"#,
                u.t_s, u.p_world_mm.x, u.p_world_mm.y
            ),
            Sample::Vo(v) => format!(
                r#"{{"sensor":"vo","t_s":{:.6},"x_mm":{:.3},"y_mm":{:.3}}}"#,
                v.t_s, v.p_vo_mm.x, v.p_vo_mm.y
            ),
        });
    }
    let span = logs.truth.last().map_or(0.0, |t| t.t_s);
    println!(
        "stream of {:.1} min: {} records ({} stops), 1 % malformed",
        span / 60.0,
        lines.len(),
        logs.plan.len()
    );

    let plan = logs.plan_points();
    let mut engine = StreamEngine::new(&cfg, &plan, false);
    let mut buf = String::with_capacity(512);
    // Latency histogram in 10 ns buckets up to 200 µs (fixed size: it must not be what grows).
    let mut hist = vec![0u64; 20_001];
    let (mut max_ns, mut max_at_s) = (0u64, 0.0);
    let mut next_mark = 0.0;
    let mut marks = Vec::new();
    let t0 = Instant::now();
    for l in &lines {
        let a = Instant::now();
        let out = engine.push_line(l.as_bytes());
        buf.clear();
        for e in &out.estimates {
            estimate_json(&mut buf, e);
            buf.push('\n');
        }
        for e in &out.events {
            buf.push_str(&io::event_json(e));
            buf.push('\n');
        }
        std::hint::black_box(&buf);
        let ns = a.elapsed().as_nanos() as u64;
        hist[((ns / 10) as usize).min(20_000)] += 1;
        let t = engine.pipeline().stats().accepted as f64 / lines.len() as f64 * span;
        if ns > max_ns {
            (max_ns, max_at_s) = (ns, t);
        }
        if t >= next_mark {
            marks.push((t / 60.0, common::status_kib("self", "VmRSS").unwrap_or(0)));
            next_mark += 600.0;
        }
    }
    engine.finish();
    let el = t0.elapsed().as_secs_f64();
    let total: u64 = hist.iter().sum();
    let q = |p: f64| {
        let want = (total as f64 * p).ceil() as u64;
        let mut acc = 0;
        hist.iter()
            .position(|&c| {
                acc += c;
                acc >= want
            })
            .map_or(max_ns as f64 / 1000.0, |b| b as f64 * 0.01)
    };
    let s = engine.stats();
    println!(
        "in process: {:.0} records/s ({:.0}× real time); latency p50 {:.2} µs, p99 {:.2} µs, max {:.1} µs (about {:.1} s into the flight); malformed {} skipped",
        lines.len() as f64 / el,
        span / el,
        q(0.5),
        q(0.99),
        max_ns as f64 / 1000.0,
        max_at_s,
        s.malformed
    );
    let marks: Vec<String> = marks
        .iter()
        .map(|(m, k)| format!("{m:.0} min {:.1} MiB", *k as f64 / 1024.0))
        .collect();
    println!("in-process resident memory: {}", marks.join(", "));

    let dir = std::env::temp_dir().join(format!("scfuse-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("plan.csv"), io::write_plan(&logs.plan)).unwrap();
    let input = dir.join("records.ndjson");
    std::fs::write(&input, lines.join("\n") + "\n").unwrap();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_scfuse"))
        .args(["stream", "--plan", dir.join("plan.csv").to_str().unwrap()])
        .stdin(std::fs::File::open(&input).unwrap())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id().to_string();
    let t0 = Instant::now();
    let mut samples = Vec::new();
    while child.try_wait().unwrap().is_none() {
        if let Some(k) = common::status_kib(&pid, "VmRSS") {
            samples.push((t0.elapsed().as_secs_f64(), k));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let el = t0.elapsed().as_secs_f64();
    let mut err = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
    let n = samples.len();
    let pick = |f: f64| {
        samples
            .get(((n.max(1) - 1) as f64 * f) as usize)
            .map_or(0.0, |s| s.1 as f64 / 1024.0)
    };
    println!(
        "binary end to end: {:.0} records/s ({:.0}× real time, NDJSON out, flushed per line); resident memory at 10/50/90 % of the run: {:.1} / {:.1} / {:.1} MiB",
        lines.len() as f64 / el,
        span / el,
        pick(0.1),
        pick(0.5),
        pick(0.9)
    );
    let _ = std::io::stderr().write_all(err.lines().last().unwrap_or("").as_bytes());
    println!();
    let _ = std::fs::remove_dir_all(&dir);
}
