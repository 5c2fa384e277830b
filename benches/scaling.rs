//! `scfuse fuse` end to end on simulated flights of 1 minute to 1 hour (10 hours with
//! `SCFUSE_BENCH_10H=1`): the lab loop repeated, CSV in, fused/stops/events CSV out. Prints
//! the median wall time of several runs, samples/s at that median and the peak memory per
//! length, to show linear time and flat memory.
//!
//! `cargo bench --bench scaling`
// A benchmark may panic on a broken fixture.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::Path;
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use scfuse_sim::{simulate, Case, Scenario};

fn main() {
    let dir = std::env::temp_dir().join(format!("scfuse-scaling-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let one = Scenario::default();
    // One loop of the lab is about 2 minutes; the 1-minute flight flies the first half.
    let mut lengths: Vec<(&str, usize, usize)> =
        vec![("1 min", 1, 8), ("12 min", 6, 16), ("1 h", 30, 16)];
    if std::env::var("SCFUSE_BENCH_10H").is_ok() {
        lengths.push(("10 h", 300, 16));
    }
    println!("| flight | samples | CSV in | fuse wall time, median | samples/s at the median | peak memory |");
    println!("|---|---|---|---|---|---|");
    for (name, loops, stops_per_loop) in lengths {
        let mut sc = one.clone();
        let stops: Vec<[f64; 2]> = one.flight.stops[..stops_per_loop].to_vec();
        sc.flight.stops = (0..loops).flat_map(|_| stops.clone()).collect();
        let logs = simulate(&sc, Case::Worst, 1);
        let [p, u, v] = common::write_logs(&dir, &logs);
        let bytes = std::fs::metadata(&u).unwrap().len() + std::fs::metadata(&v).unwrap().len();
        let n = logs.uwb.len() + logs.vo.samples.len();
        drop(logs);
        // The machine's speed drifts from run to run: the median of several, and the
        // highest peak of memory seen in any.
        let runs = if n < 1_000_000 { 7 } else { 3 };
        let mut walls = Vec::with_capacity(runs);
        let mut peak = 0;
        for _ in 0..runs {
            let (wall, kib) = fuse_once(&p, &u, &v, &dir);
            walls.push(wall);
            peak = peak.max(kib);
        }
        walls.sort_by(f64::total_cmp);
        let median = walls[runs / 2];
        println!(
            "| {name} | {n} | {:.1} MB | {median:.3} s (best {:.3}, {runs} runs) | {:.0} | {:.1} MiB |",
            bytes as f64 / 1e6,
            walls[0],
            n as f64 / median,
            peak as f64 / 1024.0
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// One `scfuse fuse` of the logs `p`, `u`, `v` into `dir`: its wall time in seconds, taken
/// by the thread that waits for it, and its peak resident memory in KiB, which another
/// thread polls every millisecond (`VmHWM` is the process's own high-water mark, so a poll
/// misses only what the last millisecond added).
fn fuse_once(p: &Path, u: &Path, v: &Path, dir: &Path) -> (f64, u64) {
    let out = |name: &str| dir.join(name).to_str().unwrap().to_owned();
    let t0 = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_scfuse"))
        .arg("fuse")
        .args(["--plan", p.to_str().unwrap()])
        .args(["--uwb", u.to_str().unwrap(), "--vo", v.to_str().unwrap()])
        .args(["--out", &out("fused.csv"), "--stops", &out("stops.csv")])
        .args(["--events", &out("events.ndjson")])
        .spawn()
        .unwrap();
    let pid = child.id().to_string();
    let done = AtomicBool::new(false);
    std::thread::scope(|s| {
        let poll = s.spawn(|| {
            let mut peak = 0;
            while !done.load(Ordering::Relaxed) {
                peak = peak.max(common::status_kib(&pid, "VmHWM").unwrap_or(0));
                std::thread::sleep(Duration::from_millis(1));
            }
            peak
        });
        let status = child.wait().unwrap();
        let wall = t0.elapsed().as_secs_f64();
        done.store(true, Ordering::Relaxed);
        assert!(status.success(), "scfuse fuse failed");
        (wall, poll.join().unwrap())
    })
}
