//! Side by side with Python (issue 6): the 12-minute flight of `examples/lab-12min.toml`
//! (the lab loop flown six times, about 160,000 samples and 6 MB of CSV), replayed through
//! `self-corrective`, CSV in and CSV out, by `scfuse fuse` and by the plain numpy
//! implementation in `bench/numpy_fuse.py` on the same files, timed in turns (three rounds
//! of seven `fuse` runs and one numpy run, as this machine's speed drifts within minutes).
//! Checks that both write the same fused CSV byte for byte, then prints both wall times
//! and their ratio, overall and round by round.
//!
//! Then the same work in process, one phase at a time on one thread (median of 21 each):
//! parsing both logs, the pipeline on the parsed samples, formatting the fused rows. The
//! pipeline's own time bounds what any arrangement of the I/O can reach: its stages feed
//! each other (an instance's end, found from both sensors, restarts the UWB filter and
//! moves the VO frame), so it runs on one thread.
//!
//! Then `fuse --method vo` on the same logs: the reading and writing side of the process
//! around a pipeline that only maps the VO. And `fuse` timed in turns with `fuse
//! --no-affinity`: what keeping the helper threads off one CPU (src/affinity.rs) buys.
//!
//! Last, the floor under any CSV-in, CSV-out run on this machine (median of 21 each):
//! starting and ending the `scfuse` process (`scfuse --version`), and the file system work
//! alone, step by step as `fuse` does it: reading both logs, writing the fused file's bytes
//! to a temporary file, putting it into place (`src/replace.rs`); and, for comparison, the
//! plain rename over the previous output that `fuse` avoids.
//!
//! `cargo bench --bench versus_numpy` (needs `python3` with numpy).
// A benchmark may panic on a broken fixture.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
// The binary's own way of putting a file into place, of which the floor uses `replace`.
#[allow(dead_code)]
#[path = "../src/replace.rs"]
mod replace;

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use scfuse_core::config::Config;
use scfuse_core::{io, run, Method};
use scfuse_sim::{simulate, Case, Scenario};

fn time(cmd: &mut Command) -> f64 {
    let t0 = Instant::now();
    let o = cmd.output().expect("run");
    assert!(
        o.status.success(),
        "{:?} failed: {}",
        cmd,
        String::from_utf8_lossy(&o.stderr)
    );
    t0.elapsed().as_secs_f64()
}

/// The median of `v` (the upper one of an even count); `v` must not be empty.
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Median of 21 timed calls of `f` (after one untimed call), in seconds.
fn median_of<T>(mut f: impl FnMut() -> T) -> f64 {
    std::hint::black_box(f());
    median(
        (0..21)
            .map(|_| {
                let t0 = Instant::now();
                std::hint::black_box(f());
                t0.elapsed().as_secs_f64()
            })
            .collect(),
    )
}

/// The phases of `scfuse fuse` in process: (parse, pipeline, format) median seconds. Checks
/// that they produce the very file `fuse` wrote.
fn phases(p: &Path, u: &Path, v: &Path, fused: &[u8]) -> (f64, f64, f64) {
    let read = |f: &Path| std::fs::read_to_string(f).unwrap();
    let (pt, ut, vt) = (read(p), read(u), read(v));
    let plan: Vec<_> = io::read_plan("plan.csv", &pt)
        .unwrap()
        .iter()
        .map(|s| s.p_mm)
        .collect();
    let parse = || {
        (
            io::read_uwb("uwb.csv", &ut).unwrap(),
            io::read_vo("vo.csv", &vt).unwrap(),
        )
    };
    let (uwb, vo) = parse();
    let cfg = Config::default();
    let replay = || run::replay(Method::SelfCorrective, &cfg, &plan, &uwb, &vo);
    let est = replay().estimates;
    let format = || {
        let mut b = io::FUSED_HEADER.as_bytes().to_vec();
        io::push_fused(&mut b, &est);
        b
    };
    assert!(
        format() == fused,
        "the in-process phases disagree with scfuse fuse"
    );
    (median_of(parse), median_of(replay), median_of(format))
}

/// The floor of a `fuse` run, median seconds of 21 (after one untimed run): process start
/// and exit; reading both logs; writing the fused bytes to a temporary file; putting it
/// into place over the previous output as `fuse` does ([`replace::replace`]), and with a
/// plain rename (a run of its own, so that neither waits on the other's write-back).
fn floor(u: &Path, v: &Path, out: &Path, fused: &[u8]) -> [f64; 5] {
    let spawn = median_of(|| time(Command::new(env!("CARGO_BIN_EXE_scfuse")).arg("--version")));
    let tmp = out.with_extension("floor.tmp");
    // (read, write, put into place) medians, moving the file with `put`.
    let steps = |dest: &str, put: fn(&Path, &Path) -> std::io::Result<()>| {
        let dest = out.with_file_name(dest);
        let mut t: [Vec<f64>; 3] = Default::default();
        for run in 0..22 {
            let t0 = Instant::now();
            std::hint::black_box((std::fs::read(u).unwrap(), std::fs::read(v).unwrap()));
            let t1 = Instant::now();
            std::fs::write(&tmp, fused).unwrap();
            let t2 = Instant::now();
            put(&tmp, &dest).unwrap();
            let t3 = Instant::now();
            if run > 0 {
                for (k, d) in [t1 - t0, t2 - t1, t3 - t2].into_iter().enumerate() {
                    t[k].push(d.as_secs_f64());
                }
            }
        }
        t.map(median)
    };
    let [read, write, replace] = steps("floor-fuse.csv", replace::replace);
    let [_, _, rename] = steps("floor-rename.csv", |a, b| std::fs::rename(a, b));
    [spawn, read, write, replace, rename]
}

fn main() {
    // The numpy side needs numpy: say so in one line before any work, rather than after
    // the fixture is built, in a panic quoting Python's traceback.
    let has_numpy = Command::new("python3")
        .args(["-c", "import numpy"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !has_numpy {
        eprintln!(
            "versus_numpy: needs python3 with numpy, not found here (python3 -m pip install numpy)"
        );
        std::process::exit(1);
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("examples/lab-12min.toml")).unwrap();
    let sc = Scenario::from_toml("lab-12min.toml", &text).unwrap();
    let logs = simulate(&sc, Case::Worst, 1);
    let dir = std::env::temp_dir().join(format!("scfuse-vs-numpy-{}", std::process::id()));
    let [p, u, v] = common::write_logs(&dir, &logs);
    let n = logs.uwb.len() + logs.vo.samples.len();
    let mb =
        (std::fs::metadata(&u).unwrap().len() + std::fs::metadata(&v).unwrap().len()) as f64 / 1e6;
    let (rs_out, py_out) = (dir.join("fused_rust.csv"), dir.join("fused_numpy.csv"));
    let fuse_with = |method: &str, out: &Path| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_scfuse"));
        c.args(["fuse", "--method", method]);
        for (k, f) in [
            ("--plan", p.as_path()),
            ("--uwb", &u),
            ("--vo", &v),
            ("--out", out),
        ] {
            c.arg(k).arg(f);
        }
        c
    };
    let fuse = || fuse_with("self-corrective", &rs_out);
    time(&mut fuse()); // warm the page cache
    let numpy_run = || {
        let mut c = Command::new("python3");
        c.arg(root.join("bench/numpy_fuse.py"))
            .args([&p, &u, &v, &py_out]);
        c
    };
    // This machine's speed drifts by tens of percent within minutes, so the two are timed
    // in turns: ROUNDS rounds of 7 `fuse` runs and one numpy run, each round's ratio taken
    // within the same seconds.
    const ROUNDS: usize = 3;
    let (mut rust, mut numpy, mut round_ratios) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..ROUNDS {
        let r: Vec<f64> = (0..7).map(|_| time(&mut fuse())).collect();
        let n = time(&mut numpy_run());
        round_ratios.push(n / median(r.clone()));
        rust.extend(r);
        numpy.push(n);
    }
    let same = std::fs::read(&rs_out).unwrap() == std::fs::read(&py_out).unwrap();
    let best = rust.iter().copied().fold(f64::INFINITY, f64::min);
    let (r_med, n_med) = (median(rust.clone()), median(numpy.clone()));
    println!(
        "12-minute flight: {n} samples, {mb:.1} MB of CSV in; fused CSVs identical: {}",
        if same { "yes" } else { "NO" }
    );
    println!(
        "scfuse fuse (self-corrective): median {:.1} ms, best {:.1} ms over {} runs ({:.2} M samples/s)",
        r_med * 1e3,
        best * 1e3,
        rust.len(),
        n as f64 / r_med / 1e6
    );
    println!(
        "numpy (bench/numpy_fuse.py): median {:.2} s over {} runs",
        n_med,
        numpy.len()
    );
    println!(
        "ratio (median numpy / median scfuse): {:.0}×; by round (numpy / the round's median fuse): {}",
        n_med / r_med,
        round_ratios
            .iter()
            .map(|r| format!("{r:.0}×"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    // Issue 6's target, said in so many words: both halves, from the medians above.
    let met = |ok: bool| if ok { "met" } else { "not met" };
    println!(
        "issue 6's target: end to end in 20 ms or less: {} ({:.1} ms); at least 300× numpy: {} ({:.0}×)",
        met(r_med <= 0.020),
        1e3 * r_med,
        met(n_med / r_med >= 300.0),
        n_med / r_med
    );
    let fused = std::fs::read(&rs_out).unwrap();
    // The same files through `--method vo` (each VO sample mapped and written, no filter,
    // no detector): what the reading and writing side costs in the real process.
    let vo_out = dir.join("fused_vo.csv");
    let vo_only = median_of(|| time(&mut fuse_with("vo", &vo_out)));
    // The reader and writer threads off one CPU (the default, src/affinity.rs) against
    // anywhere (`--no-affinity`), in turns.
    let (mut kept_off, mut anywhere) = (Vec::new(), Vec::new());
    for _ in 0..21 {
        kept_off.push(time(&mut fuse()));
        anywhere.push(time(fuse().arg("--no-affinity")));
    }
    let (kept_off, anywhere) = (median(kept_off), median(anywhere));
    let (parse, pipeline, format) = phases(&p, &u, &v, &fused);
    println!(
        "in process, one thread, median of 21: parse both logs {:.1} ms, pipeline {:.1} ms, \
         format the fused rows {:.1} ms (sum {:.1} ms)",
        parse * 1e3,
        pipeline * 1e3,
        format * 1e3,
        (parse + pipeline + format) * 1e3
    );
    println!(
        "scfuse fuse --method vo on the same logs (parse and write, no fusion): median {:.1} ms over 21 runs",
        vo_only * 1e3
    );
    println!(
        "scfuse fuse in turns, 21 runs each: readers and writer off one CPU (the default) \
         median {:.1} ms, anywhere (--no-affinity) {:.1} ms",
        kept_off * 1e3,
        anywhere * 1e3
    );
    let [spawn, read, write, replace, rename] = floor(&u, &v, &rs_out, &fused);
    println!(
        "floor, median of 21: start and exit scfuse {:.1} ms, read both logs {:.1} ms, write \
         the fused bytes to a new file {:.1} ms, put it into place {:.1} ms as fuse does \
         (renamed over the previous output: {:.1} ms); sum {:.1} ms",
        spawn * 1e3,
        read * 1e3,
        write * 1e3,
        replace * 1e3,
        rename * 1e3,
        (spawn + read + write + replace) * 1e3
    );
    let _ = std::fs::remove_dir_all(&dir);
    assert!(same, "the numpy implementation and scfuse disagree");
}
