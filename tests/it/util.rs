//! Shared helpers: run the binary, make a scratch folder, write a synthetic flight.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use scfuse_core::io;

pub fn scfuse(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_scfuse"))
        .args(args)
        .output()
        .expect("run scfuse")
}

/// [`scfuse`] with `input` written to its standard input through a pipe (by a thread of
/// its own, so that a large input cannot fill the pipe while the command waits).
pub fn scfuse_piped(args: &[&str], input: Vec<u8>) -> Output {
    use std::io::Write;
    let mut child = Command::new(env!("CARGO_BIN_EXE_scfuse"))
        .args(args)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawn scfuse");
    let mut stdin = child.stdin.take().expect("stdin");
    let feeder = std::thread::spawn(move || {
        // A command that refuses its arguments closes its input unread.
        let _ = stdin.write_all(&input);
    });
    let out = child.wait_with_output().expect("wait");
    feeder.join().expect("feeder");
    out
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `scfuse fuse` on the plan.csv, uwb.csv and vo.csv of `d`, with more arguments.
/// Asserts that the command of `o` succeeded; its standard error.
pub fn ok(o: Output) -> String {
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    e
}

pub fn fuse(d: &Scratch, extra: &[&str]) -> Output {
    fuse_in(d, "", extra)
}

/// [`fuse`] on the logs in the folder `dir` of `d` (as `simulate --out` writes them;
/// `""` for `d` itself).
pub fn fuse_in(d: &Scratch, dir: &str, extra: &[&str]) -> Output {
    let log = |f: &str| d.s(&Path::new(dir).join(f).to_string_lossy());
    let (p, u, v) = (log("plan.csv"), log("uwb.csv"), log("vo.csv"));
    let mut args = vec!["fuse", "--plan", &p, "--uwb", &u, "--vo", &v];
    args.extend_from_slice(extra);
    scfuse(&args)
}

/// `scfuse tune` on the recording in the folder `dir` of `d` (its plan, logs and truth),
/// with `extra` arguments.
pub fn tune_in(d: &Scratch, dir: &str, extra: &[&str]) -> Output {
    let log = |f: &str| d.s(&Path::new(dir).join(f).to_string_lossy());
    let (p, u, v, t) = (
        log("plan.csv"),
        log("uwb.csv"),
        log("vo.csv"),
        log("truth.csv"),
    );
    let mut args = vec!["tune", "--plan", &p, "--uwb", &u, "--vo", &v, "--truth", &t];
    args.extend_from_slice(extra);
    scfuse(&args)
}

pub struct Scratch(pub PathBuf);

impl Scratch {
    pub fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("scfuse-it-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("mkdir");
        Scratch(dir)
    }
    pub fn path(&self, f: &str) -> PathBuf {
        self.0.join(f)
    }
    pub fn s(&self, f: &str) -> String {
        self.path(f).display().to_string()
    }
    pub fn write(&self, f: &str, text: &str) -> String {
        std::fs::write(self.path(f), text).expect("write");
        self.s(f)
    }
    /// The logs of the flight in `self` (`plan.csv`, `uwb.csv`, `vo.csv`) in the folder
    /// `dir`, with the one named `name` written as `text` instead.
    pub fn variant(&self, dir: &str, name: &str, text: &str) {
        std::fs::create_dir_all(self.path(dir)).expect("mkdir");
        for f in ["plan.csv", "uwb.csv", "vo.csv"] {
            let to = self.path(&format!("{dir}/{f}"));
            if f == name {
                std::fs::write(to, text).expect("write");
            } else {
                std::fs::copy(self.path(f), to).expect("copy");
            }
        }
    }
    pub fn read(&self, f: &str) -> String {
        std::fs::read_to_string(self.path(f)).unwrap_or_else(|e| panic!("{f}: {e}"))
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Writes plan.csv, uwb.csv, vo.csv and truth.csv of a synthetic flight into `dir`.
pub fn write_flight(dir: &Path, spec: &crate::flight::FlightSpec) -> crate::flight::Flight {
    let f = crate::flight::fly(spec);
    let plan: Vec<_> = f
        .plan
        .iter()
        .map(|&p| io::PlanStop {
            p_mm: p,
            hover_s: Some(spec.hover_s),
        })
        .collect();
    std::fs::write(dir.join("plan.csv"), io::write_plan(&plan)).expect("plan");
    std::fs::write(dir.join("uwb.csv"), io::write_uwb(&f.uwb)).expect("uwb");
    std::fs::write(dir.join("vo.csv"), io::write_vo(&f.vo.samples, false)).expect("vo");
    std::fs::write(dir.join("truth.csv"), io::write_truth(&f.truth)).expect("truth");
    f
}

/// A CSV whose first column is `t_s` (a log, a truth, a fused output) with every time
/// moved by `shift_s`, the rows kept while their moved time is under `until_s`.
pub fn times_moved(csv: &str, shift_s: f64, until_s: f64) -> String {
    let mut lines = csv.lines();
    let mut out = format!("{}\n", lines.next().expect("header"));
    for l in lines {
        let (t, rest) = l.split_once(',').expect("row");
        let t = t.parse::<f64>().expect("time") + shift_s;
        if t < until_s {
            out += &format!("{t:.6},{rest}\n");
        }
    }
    out
}

/// `scfuse inspect` with `args`, which must succeed: its standard output.
pub fn inspect_args(args: &[&str]) -> String {
    let mut all = vec!["inspect"];
    all.extend_from_slice(args);
    let o = scfuse(&all);
    let text = stdout(&o);
    ok(o);
    text
}

/// The first line of `text` that begins with `head`.
pub fn line_starting<'t>(text: &'t str, head: &str) -> &'t str {
    (text.lines())
        .find(|l| l.starts_with(head))
        .unwrap_or_else(|| panic!("no line beginning {head:?} in {text}"))
}

/// `scfuse inspect --uwb uwb`'s line of the UWB's noise (`uwb noise: σ ≈ …`).
pub fn uwb_noise_line(uwb: &str) -> String {
    line_starting(&inspect_args(&["--uwb", uwb]), "uwb noise: σ ≈ ").to_string()
}

/// The σ along x and along y (mm) of a noise line of `scfuse inspect`.
pub fn noise_axes(line: &str) -> (f64, f64) {
    (
        number_between(line, "(x ", ','),
        number_between(line, ", y ", ' '),
    )
}

/// The number in `text` between `prefix` and the next `end`.
pub fn number_between(text: &str, prefix: &str, end: char) -> f64 {
    text.split(prefix)
        .nth(1)
        .and_then(|r| r.split(end).next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no number after {prefix:?} in {text}"))
}

/// The text of row `key`'s value in the markdown table `scfuse eval` prints, as printed.
pub fn eval_text<'t>(text: &'t str, key: &str) -> &'t str {
    text.lines()
        .find_map(|l| l.strip_prefix(&format!("| {key} |")))
        .and_then(|rest| rest.split('|').next())
        .map(str::trim)
        .unwrap_or_else(|| panic!("no {key} in {text}"))
}

/// The value of row `key` in the markdown table `scfuse eval` prints.
pub fn eval_value(text: &str, key: &str) -> f64 {
    eval_text(text, key).parse().expect("number")
}

/// `path` in the repository.
pub fn repo(path: &str) -> String {
    format!("{}/{path}", env!("CARGO_MANIFEST_DIR"))
}

/// A simulated worst-case flight in the folder `f` of `d` (seed 3, the README's round
/// trip): its plan, UWB, VO and truth files.
pub fn simulated(d: &Scratch) -> [String; 4] {
    simulated_worst(d, "3", "f")
}

/// `scfuse simulate --case worst --seed SEED` into the folder `dir` of `d`: its plan, UWB,
/// VO and truth files.
pub fn simulated_worst(d: &Scratch, seed: &str, dir: &str) -> [String; 4] {
    ok(scfuse(&[
        "simulate",
        "--case",
        "worst",
        "--seed",
        seed,
        "--out",
        &d.s(dir),
    ]));
    ["plan", "uwb", "vo", "truth"].map(|f| d.s(&format!("{dir}/{f}.csv")))
}

/// `scfuse demo` with `args` into the folder `name` of `d`, figures off: its standard
/// output.
pub fn demo(d: &Scratch, name: &str, args: &[&str]) -> String {
    let out = d.s(name);
    let mut all = vec!["demo", "--no-figures", "--out", &out];
    all.extend_from_slice(args);
    let o = scfuse(&all);
    let text = stdout(&o);
    ok(o);
    text
}

/// Fails unless python3 can import `module`: the Python tools the tests drive (pymavlink,
/// numpy) are test dependencies, which `.ci/run` installs; a missing one fails the test,
/// never skips it.
pub fn require_python_module(module: &str) {
    let ok = Command::new("python3")
        .args(["-c", &format!("import {module}")])
        .status()
        .is_ok_and(|s| s.success());
    assert!(
        ok,
        "{module} is required for this test: `pip install {module}` (.ci/run installs it)"
    );
}

/// The rows of a CSV file with a header (as `tune` writes `tune.csv`), each by column name.
pub fn csv_rows(text: &str) -> Vec<std::collections::HashMap<String, String>> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    lines
        .map(|l| {
            header
                .iter()
                .zip(l.split(','))
                .map(|(h, v)| (h.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}

/// The logs of a flight with its truth, as files: plan, UWB, VO, truth.
pub struct Logs<'a> {
    pub plan: &'a str,
    pub uwb: &'a str,
    pub vo: &'a str,
    pub truth: &'a str,
}

/// `scfuse fuse --method METHOD --out OUT` on `logs`, then `scfuse eval` of OUT against
/// their truth: what `eval` prints.
pub fn fuse_and_eval(logs: &Logs, method: &str, out: &str) -> String {
    ok(scfuse(&[
        "fuse", "--plan", logs.plan, "--uwb", logs.uwb, "--vo", logs.vo, "--method", method,
        "--out", out,
    ]));
    eval_file(logs, out)
}

/// `scfuse eval` of the fused file `fused` against the plan and truth of `logs`: what it
/// prints.
pub fn eval_file(logs: &Logs, fused: &str) -> String {
    let o = scfuse(&["eval", "--plan", logs.plan, "--truth", logs.truth, fused]);
    let text = stdout(&o);
    ok(o);
    text
}
