//! `scfuse fuse` end to end on simulated flights of 1 minute to 1 hour (10 hours with
//! `SCFUSE_BENCH_10H=1`): the lab loop repeated, CSV in, fused/stops/events CSV out. Prints
//! samples/s, wall time and peak memory per length, to show linear time and flat memory.
//!
//! `cargo bench --bench scaling`
// A benchmark may panic on a broken fixture.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::process::Command;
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
    println!("| flight | samples | CSV in | fuse wall time | samples/s | peak memory |");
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
        let t0 = Instant::now();
        let mut child = Command::new(env!("CARGO_BIN_EXE_scfuse"))
            .arg("fuse")
            .args([
                "--plan",
                p.to_str().unwrap(),
                "--uwb",
                u.to_str().unwrap(),
                "--vo",
                v.to_str().unwrap(),
            ])
            .args([
                "--out",
                dir.join("fused.csv").to_str().unwrap(),
                "--stops",
                dir.join("stops.csv").to_str().unwrap(),
            ])
            .args(["--events", dir.join("events.ndjson").to_str().unwrap()])
            .spawn()
            .unwrap();
        let pid = child.id().to_string();
        let mut peak = 0;
        while child.try_wait().unwrap().is_none() {
            peak = peak.max(common::status_kib(&pid, "VmHWM").unwrap_or(0));
            std::thread::sleep(Duration::from_millis(2));
        }
        let el = t0.elapsed().as_secs_f64();
        println!(
            "| {name} | {n} | {:.1} MB | {:.3} s | {:.0} | {:.1} MiB |",
            bytes as f64 / 1e6,
            el,
            n as f64 / el,
            peak as f64 / 1024.0
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
