//! `scfuse fuse`, `eval` and `config` on logs written by the test.

use crate::flight::FlightSpec;
use crate::util::{
    eval_value, fuse, fuse_in, inspect_args, number_between, ok, scfuse, stderr, stdout,
    times_moved, tune_in, write_flight, Scratch,
};
use scfuse_core::{io, run, Config, Method};

#[test]
fn fuse_every_method_writes_spec_files() {
    let d = Scratch::new("fuse");
    let f = write_flight(
        &d.0,
        &FlightSpec {
            vo_scale: vec![(4, 0.6)],
            ..FlightSpec::default()
        },
    );
    for m in Method::ALL {
        let name = m.name();
        let (out, stops, events) = (
            d.s(&format!("fused-{name}.csv")),
            d.s(&format!("{name}-stops.csv")),
            d.s(&format!("{name}.ndjson")),
        );
        let o = fuse(
            &d,
            &[
                "--method", name, "--out", &out, "--stops", &stops, "--events", &events,
            ],
        );
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        // At SPEC's rates the rate rules beyond SPEC do nothing, and say nothing.
        assert!(
            !stderr(&o).contains("filtered on their position alone"),
            "{name}: {}",
            stderr(&o)
        );
        let fused = d.read(&format!("fused-{name}.csv"));
        assert!(fused.starts_with("t_s,x_mm,y_mm,source,mutual_err_mm\n"));
        assert!(!fused.contains("NaN") && !fused.contains("inf"), "{name}");
        let rows = io::read_fused("f", &fused).expect("parses back");
        let (nu, nv) = (f.uwb.len(), f.vo.samples.len());
        let expected = match m {
            Method::Vo => nv,
            Method::Uwb | Method::CtraUwb | Method::FusionAvg => nu,
            Method::FusionDirect => nu + nv,
            Method::SelfCorrective | Method::Hybrid => nv + 1,
        };
        assert_eq!(rows.len(), expected, "{name}");
        // Six decimals for time, three for lengths.
        let first = fused.lines().nth(1).expect("row");
        let fields: Vec<_> = first.split(',').collect();
        assert_eq!(
            fields[0].split('.').nth(1).map(str::len),
            Some(6),
            "{first}"
        );
        assert_eq!(
            fields[1].split('.').nth(1).map(str::len),
            Some(3),
            "{first}"
        );
        let sources: std::collections::BTreeSet<_> = rows.iter().map(|r| r.source.name()).collect();
        let allowed: &[&str] = match m {
            Method::Vo => &["vo"],
            Method::Uwb | Method::CtraUwb => &["uwb"],
            Method::FusionAvg | Method::FusionDirect => &["fused"],
            Method::SelfCorrective => &["vo", "uwb"],
            Method::Hybrid => &["vo", "uwb", "fused"],
        };
        assert!(
            sources.iter().all(|s| allowed.contains(s)),
            "{name}: {sources:?}"
        );
        let stops = d.read(&format!("{name}-stops.csv"));
        assert!(stops.starts_with("index,plan_x_mm,plan_y_mm,est_x_mm,est_y_mm,source,t_start_s,t_end_s,corrected,wx_mm,wy_mm"));
        let st = io::read_stops("s", &stops);
        if m.has_detector() {
            assert_eq!(st.expect("rows").len(), 16, "{name}");
        } else {
            assert!(st.is_err(), "header only for {name}");
            assert!(stderr(&o).contains("no stop detector"));
        }
        let events = d.read(&format!("{name}.ndjson"));
        for line in events.lines() {
            let v: serde_json::Value = serde_json::from_str(line).expect("json line");
            assert!(v["t_s"].is_f64(), "{line}");
            let e = v["event"].as_str().expect("event");
            assert!(
                [
                    "stop",
                    "correction",
                    "vo_restart",
                    "mode",
                    "filter_restart",
                    "warning",
                    "vo_aligned"
                ]
                .contains(&e),
                "{line}"
            );
        }
        if m == Method::SelfCorrective {
            assert!(events.contains("\"event\":\"correction\""));
            assert!(events.contains("\"event\":\"vo_restart\""));
            assert_eq!(events.matches("\"event\":\"stop\"").count(), 16);
        }
    }
}

#[test]
fn eval_prints_the_metrics() {
    let d = Scratch::new("eval");
    write_flight(
        &d.0,
        &FlightSpec {
            vo_scale: vec![(4, 0.6)],
            ..FlightSpec::default()
        },
    );
    let o = fuse(
        &d,
        &["--out", &d.s("fused.csv"), "--stops", &d.s("stops.csv")],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let o = scfuse(&[
        "eval",
        "--plan",
        &d.s("plan.csv"),
        "--truth",
        &d.s("truth.csv"),
        &d.s("fused.csv"),
        "--stops",
        &d.s("stops.csv"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    for key in [
        "stop_err_mean_mm",
        "stop_err_sd_mm",
        "stop_bias_mm",
        "detect_err_mean_mm",
        "rmse_path_mm",
        "rmse_truth_mm",
        "restarts",
        "stops_missed",
        "vo_selected_pct",
        "vo_err_axis_mm",
    ] {
        assert!(text.contains(&format!("| {key} |")), "{key} in {text}");
    }
    let value = |key: &str| eval_value(&text, key);
    assert_eq!(value("stops_missed"), 0.0);
    assert!(value("restarts") >= 1.0);
    assert!(value("stop_err_mean_mm") < 40.0, "{text}");
    assert!(text.matches("\n| ").count() >= 16);
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
    // Beyond SPEC §10: the output's lag behind the truth, the filtered UWB's (which the
    // output is at times) and no clock's: under the warning's second.
    let lag = value("lag_to_truth_s");
    assert!((0.0..0.5).contains(&lag), "{text}");
    assert!(
        value("lag_to_truth_se_s") < 0.05 && value("lag_to_truth_correlation") > 0.8,
        "{text}"
    );

    // The stops on standard input count the same restarts (the file was read twice, and
    // standard input cannot be).
    let (plan, truth, fused) = (d.s("plan.csv"), d.s("truth.csv"), d.s("fused.csv"));
    let piped = crate::util::scfuse_piped(
        &[
            "eval", "--plan", &plan, "--truth", &truth, &fused, "--stops", "-",
        ],
        d.read("stops.csv").into_bytes(),
    );
    assert_eq!(stdout(&piped), text, "{}", stderr(&piped));

    // A fused output on another clock than the truth's: the metrics against the truth
    // are empty, and stderr says why.
    let moved = |by_s: f64| times_moved(&d.read("fused.csv"), by_s, f64::INFINITY);
    let late = d.write("late.csv", &moved(5000.0));
    // Two seconds late, as a truth on a clock of its own can put it: said, with the lag.
    let shifted = d.write("shifted.csv", &moved(2.0));
    let o = scfuse(&["eval", "--plan", &plan, "--truth", &truth, &shifted]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    let said = number_between(&e, "scfuse: warning: the output runs ", ' ');
    assert!((said - (2.0 + lag)).abs() < 0.1, "{e}");
    assert!(
        e.contains(" s behind the truth") && e.contains("scfuse import --t0"),
        "{e}"
    );
    assert!((eval_value(&stdout(&o), "lag_to_truth_s") - said).abs() < 0.001);
    let o = scfuse(&["eval", "--plan", &plan, "--truth", &truth, &late]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("scfuse: warning: the fused output (5000.")
            && e.contains("share 0.000 s")
            && e.contains("scfuse import --t0"),
        "{e}"
    );
    assert!(
        stdout(&o).contains("| rmse_truth_mm | - |"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn eval_json_gives_the_tables_numbers_unrounded_and_null_where_there_is_none() {
    let d = Scratch::new("eval-json");
    write_flight(&d.0, &FlightSpec::default());
    let o = fuse(
        &d,
        &["--out", &d.s("fused.csv"), "--stops", &d.s("stops.csv")],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (plan, truth, fused, stops) = (
        d.s("plan.csv"),
        d.s("truth.csv"),
        d.s("fused.csv"),
        d.s("stops.csv"),
    );
    let eval = |extra: &[&str]| {
        let mut args = vec!["eval", "--plan", &plan, "--truth", &truth];
        args.extend_from_slice(extra);
        let o = scfuse(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        (stdout(&o), stderr(&o))
    };
    let (table, _) = eval(&[&fused, "--stops", &stops]);
    let (text, _) = eval(&[&fused, "--stops", &stops, "--json"]);
    let j: serde_json::Value = serde_json::from_str(&text).expect(&text);
    // Every number of the table, to its rounding; the counts exactly.
    for (key, decimals) in [
        ("stop_err_mean_mm", 2),
        ("stop_err_sd_mm", 2),
        ("stop_bias_mm", 2),
        ("detect_err_mean_mm", 2),
        ("rmse_path_mm", 2),
        ("rmse_truth_mm", 2),
        ("within_mm", 0),
        ("within_pct", 2),
        ("stop_within_pct", 2),
        ("vo_selected_pct", 2),
        ("vo_err_axis_mm", 2),
        ("lag_to_truth_s", 3),
        ("lag_to_truth_se_s", 3),
        ("lag_to_truth_correlation", 2),
        ("stops_missed", 0),
        ("restarts", 0),
        ("outputs", 0),
        ("hover_windows", 0),
    ] {
        let v = j[key].as_f64().unwrap_or_else(|| panic!("{key} in {text}"));
        let shown = eval_value(&table, key);
        assert!(
            (v - shown).abs() <= 0.5 * 10f64.powi(-decimals) + 1e-9,
            "{key}: {v} against the table's {shown}"
        );
    }
    // The share within the bound grows with the bound, and is higher at the hovers than
    // along the flight here (the filtered UWB lags between the stops).
    let share = |mm: &str| {
        let (text, _) = eval(&[&fused, "--json", "--within-mm", mm]);
        let j: serde_json::Value = serde_json::from_str(&text).expect(&text);
        let pct = |k: &str| j[k].as_f64().unwrap_or_else(|| panic!("{k} in {text}"));
        (pct("within_pct"), pct("stop_within_pct"))
    };
    let (tight, mission, loose) = (share("5"), share("50"), share("1000"));
    assert_eq!(
        mission,
        (
            j["within_pct"].as_f64().expect("within"),
            j["stop_within_pct"].as_f64().expect("stop within")
        )
    );
    assert!(
        tight.0 < mission.0 && mission.0 < loose.0 && loose.0 <= 100.0,
        "{tight:?} {mission:?} {loose:?}"
    );
    assert!(
        tight.1 < mission.1 && mission.1 <= loose.1,
        "{tight:?} {mission:?} {loose:?}"
    );
    assert!(mission.1 > mission.0, "{mission:?}");
    for bad in ["0", "-5", "nan"] {
        let o = scfuse(&[
            "eval",
            "--plan",
            &plan,
            "--truth",
            &truth,
            &fused,
            "--within-mm",
            bad,
        ]);
        assert_eq!(o.status.code(), Some(1), "{bad}");
        assert!(
            stderr(&o).contains("--within-mm must be a positive finite number"),
            "{}",
            stderr(&o)
        );
    }
    let per_stop = j["stops"].as_array().expect("stops");
    assert_eq!(per_stop.len() as f64, eval_value(&table, "hover_windows"));
    for (k, s) in per_stop.iter().enumerate() {
        assert_eq!(s["stop"].as_u64(), Some(k as u64), "{s}");
        assert!(s["stop_err_mm"].as_f64().is_some_and(|e| e > 0.0), "{s}");
        assert!(s["detect_err_mm"].as_f64().is_some(), "{s}");
    }
    assert_eq!(j["warnings"], serde_json::json!([]));

    // Without the stops: no detection error and no count of missed stops, null; on
    // another clock than the truth's, nothing against the truth, and the warning's text.
    let moved = d.write(
        "late.csv",
        &times_moved(&d.read("fused.csv"), 5000.0, f64::INFINITY),
    );
    let (text, err) = eval(&[&moved, "--json"]);
    let j: serde_json::Value = serde_json::from_str(&text).expect(&text);
    for key in [
        "detect_err_mean_mm",
        "stops_missed",
        "rmse_truth_mm",
        "stop_err_mean_mm",
    ] {
        assert!(j[key].is_null(), "{key} in {text}");
    }
    assert!(j["rmse_path_mm"].as_f64().is_some(), "{text}");
    let w = j["warnings"][0].as_str().expect("a warning");
    assert!(w.starts_with("the fused output (5000."), "{w}");
    assert!(err.contains(w), "said on stderr too: {err}");
    assert!(!text.contains("NaN") && !text.contains("inf"), "{text}");
}

#[test]
fn config_defaults_print_and_check() {
    let o = scfuse(&["config", "--defaults"]);
    assert!(o.status.success());
    let text = stdout(&o);
    for key in [
        "beta_mm = 30.0",
        "gamma_mm = 100.0",
        "alpha_mm = 10.0",
        "k1 = 100",
        "k2 = 500",
        "model = \"ctra\"",
        "noise_order = \"paper\"",
        "rate_scale = 1.0",
    ] {
        assert!(text.contains(key), "{key} in {text}");
    }
    let d = Scratch::new("config");
    let p = d.write("c.toml", &text);
    let o = scfuse(&["config", "--check", &p]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stdout(&o), text);
}

#[test]
fn usage_errors_exit_2() {
    let o = scfuse(&["fuse", "--plan"]);
    assert_eq!(o.status.code(), Some(2));
    let o = scfuse(&[
        "fuse", "--plan", "p", "--uwb", "u", "--vo", "v", "--method", "kalman",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("self-corrective"));
    // An option that only qualifies another is refused without it, not ignored.
    for (args, missing) in [
        (&["--usec-clock", "system"][..], "--mavlink"),
        (&["--allow-remote"], "--listen"),
    ] {
        let mut all = vec!["stream", "--plan", "p"];
        all.extend_from_slice(args);
        let o = scfuse(&all);
        assert_eq!(o.status.code(), Some(2), "{all:?}");
        assert!(stderr(&o).contains(missing), "{}", stderr(&o));
    }
    // On one line, as every other error, with clap's tip and usage kept.
    for args in [
        &["fuse", "--plan"][..],
        &["tune", "--alpha-mm", "-5", "--out", "t"],
        &["stream", "--plan", "p", "--allow-remote"],
        &["nonsense"],
    ] {
        let o = scfuse(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let e = stderr(&o);
        assert_eq!(e.lines().count(), 1, "{args:?}: {e}");
        assert!(
            e.starts_with("scfuse: error: ") && e.contains("--help"),
            "{e}"
        );
    }
    // Help and the version are still clap's own, on stdout.
    let o = scfuse(&["fuse", "--help"]);
    assert!(o.status.success() && stdout(&o).contains("Usage: scfuse fuse"));
    assert!(scfuse(&["--version"]).status.success());
}

/// The streaming `fuse` (chunked readers, the merge over two feeds, the writer thread) writes
/// exactly what the in-memory replay of the same files gives, sensor delays included.
#[test]
fn streaming_fuse_equals_the_in_memory_replay() {
    let d = Scratch::new("fuse-equals-replay");
    write_flight(&d.0, &FlightSpec::default());
    let toml = "[time]\nuwb_delay_s = 0.013\nvo_delay_s = 0.004\n";
    let c = d.write("delays.toml", toml);
    let cfg = Config::from_toml("delays.toml", toml).expect("config");
    let plan: Vec<_> = io::read_plan("plan", &d.read("plan.csv"))
        .expect("plan")
        .iter()
        .map(|s| s.p_mm)
        .collect();
    let uwb = io::read_uwb("uwb", &d.read("uwb.csv")).expect("uwb");
    let vo = io::read_vo("vo", &d.read("vo.csv")).expect("vo");
    for m in Method::ALL {
        // Not `uwb.csv`: the `uwb` method's output must not replace the UWB log.
        let out = d.s(&format!("out-{}.csv", m.name()));
        let o = fuse(&d, &["--method", m.name(), "--config", &c, "--out", &out]);
        assert!(o.status.success(), "{}: {}", m.name(), stderr(&o));
        let want = io::write_fused(&run::replay(m, &cfg, &plan, &uwb, &vo).estimates);
        let got = d.read(&format!("out-{}.csv", m.name()));
        let diff = got
            .lines()
            .zip(want.lines())
            .enumerate()
            .find(|(_, (a, b))| a != b);
        assert!(
            got == want,
            "{}: first difference (line, fuse, replay) {diff:?}, {} vs {} lines",
            m.name(),
            got.lines().count(),
            want.lines().count()
        );
        // Where the helper threads run changes nothing (src/affinity.rs).
        let anywhere = d.s(&format!("anywhere-{}.csv", m.name()));
        let o = fuse(
            &d,
            &[
                "--method",
                m.name(),
                "--config",
                &c,
                "--out",
                &anywhere,
                "--no-affinity",
            ],
        );
        assert!(o.status.success(), "{}: {}", m.name(), stderr(&o));
        assert!(
            d.read(&format!("anywhere-{}.csv", m.name())) == want,
            "{}: --no-affinity",
            m.name()
        );
    }
}

/// `fuse` run again into the same outputs replaces each one whole (src/replace.rs puts
/// a file into place by exchanging it with the previous one), and leaves nothing else in
/// the folder; an output path that is a folder is refused and left as it was.
#[test]
fn fuse_replaces_its_previous_outputs_and_leaves_nothing_else() {
    let d = Scratch::new("replace");
    write_flight(&d.0, &FlightSpec::default());
    let outputs = |dir: &str| {
        let names = ["fused.csv", "stops.csv", "events.ndjson"].map(|f| format!("{dir}/{f}"));
        names.map(|f| d.s(&f))
    };
    let run = |dir: &str, beta: &str| {
        let [f, s, e] = outputs(dir);
        let o = fuse(
            &d,
            &[
                "--beta-mm",
                beta,
                "--out",
                &f,
                "--stops",
                &s,
                "--events",
                &e,
            ],
        );
        assert!(o.status.success(), "{}", stderr(&o));
    };
    let read = |dir: &str| outputs(dir).map(|f| std::fs::read_to_string(&f).expect("output"));
    run("fresh", "60");
    run("again", "30");
    let before = read("again");
    run("again", "60");
    let after = read("again");
    assert_eq!(after, read("fresh"), "not what a run into new files writes");
    assert_ne!(
        after, before,
        "β did not change the output: the test shows nothing"
    );
    let mut left: Vec<_> = std::fs::read_dir(d.path("again"))
        .expect("folder")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(left, ["events.ndjson", "fused.csv", "stops.csv"]);

    std::fs::create_dir_all(d.path("taken/fused.csv/inside")).expect("mkdir");
    let o = fuse(&d, &["--out", &d.s("taken/fused.csv")]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("fused.csv"), "{}", stderr(&o));
    assert!(
        d.path("taken/fused.csv/inside").is_dir(),
        "the folder was moved"
    );
    let left: Vec<_> = std::fs::read_dir(d.path("taken"))
        .expect("folder")
        .map(|e| e.expect("entry").file_name())
        .collect();
    assert_eq!(left.len(), 1, "left behind: {left:?}");
}

/// An output that is not a file is written to, never replaced: `--out /dev/null` (every
/// output at once, which the check of outputs naming one another lets through), a named
/// pipe read as `fuse` writes it, and `import --out /dev/null`; a symbolic link to a file
/// stays a link, and the file it points to gets the output. (A rename over `/dev/null`
/// once left a regular file there, as root, which every program then wrote into and
/// read from.)
#[test]
fn outputs_that_are_not_files_are_written_to_not_replaced() {
    use std::os::unix::fs::FileTypeExt;
    let d = Scratch::new("not-files");
    write_flight(&d.0, &FlightSpec::default());
    let expected = d.s("expected.csv");
    ok(fuse(&d, &["--out", &expected]));
    let expected = d.read("expected.csv");
    let is_null =
        || std::fs::symlink_metadata("/dev/null").is_ok_and(|m| m.file_type().is_char_device());
    assert!(is_null(), "/dev/null is not a device before the test");
    let all = [
        "--out",
        "/dev/null",
        "--stops",
        "/dev/null",
        "--events",
        "/dev/null",
    ];
    ok(fuse(&d, &all));
    assert!(is_null(), "fuse replaced /dev/null");
    ok(scfuse(&[
        "import",
        "csv",
        &d.s("uwb.csv"),
        "--out",
        "/dev/null",
    ]));
    assert!(is_null(), "import replaced /dev/null");

    let fifo = d.path("pipe");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    assert!(made.is_ok_and(|s| s.success()), "mkfifo");
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(fifo).expect("read the pipe"))
    };
    ok(fuse(&d, &["--out", &d.s("pipe")]));
    assert_eq!(reader.join().expect("reader"), expected);
    let kind = std::fs::symlink_metadata(&fifo).expect("pipe").file_type();
    assert!(kind.is_fifo(), "the pipe was replaced: {kind:?}");

    d.write("real.csv", "an older output\n");
    std::os::unix::fs::symlink("real.csv", d.path("link.csv")).expect("symlink");
    ok(fuse(&d, &["--out", &d.s("link.csv")]));
    let link = std::fs::symlink_metadata(d.path("link.csv")).expect("link");
    assert!(link.file_type().is_symlink(), "the link was replaced");
    assert_eq!(d.read("real.csv"), expected);
}

/// The `warning` events of an events file whose line holds `needle`.
fn warnings_in(events: &str, needle: &str) -> usize {
    events
        .lines()
        .filter(|l| l.contains("\"event\":\"warning\"") && l.contains(needle))
        .count()
}

/// A VO log in a rotated frame of its own, taken to be in the world frame (no `reset`
/// column, `vo_frame` left at its default): `fuse` says so on standard error and in the
/// events, and names the setting that handles it; the same log in the world frame, or
/// with `vo_frame = "estimate"`, draws no such warning.
#[test]
fn fuse_warns_about_a_rotated_vo_frame() {
    let d = Scratch::new("rotated-vo");
    write_flight(&d.0, &FlightSpec::default());
    std::fs::create_dir_all(d.path("rot")).expect("mkdir");
    d.write("rot/vo.csv", &rotated_vo(&d, 25.0));
    for f in ["plan.csv", "uwb.csv"] {
        std::fs::copy(d.path(f), d.path(&format!("rot/{f}"))).expect("copy");
    }
    let ev = d.s("rot/events.ndjson");
    let o = fuse_in(
        &d,
        "rot",
        &["--out", &d.s("rot/fused.csv"), "--events", &ev],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    let line = err
        .lines()
        .find(|l| {
            l.starts_with("scfuse: warning: at ") && l.contains("the VO frame looks rotated by -2")
        })
        .unwrap_or_else(|| panic!("no frame warning: {err}"));
    assert!(line.contains("vo_frame = \"estimate\""), "{line}");
    assert_eq!(warnings_in(&d.read("rot/events.ndjson"), "rotated by"), 1);

    let o = fuse(&d, &["--out", &d.s("fused.csv")]);
    assert!(
        o.status.success() && !stderr(&o).contains("rotated"),
        "{}",
        stderr(&o)
    );
    let c = d.write("estimate.toml", "[correction]\nvo_frame = \"estimate\"\n");
    let o = fuse_in(&d, "rot", &["--config", &c, "--out", &d.s("rot/fused.csv")]);
    assert!(
        o.status.success() && !stderr(&o).contains("rotated"),
        "{}",
        stderr(&o)
    );
}

/// A VO log with x and y swapped (NED against the UWB's ENU), which no rotation of its
/// frame undoes: `fuse` says so once, on standard error and in the events, whether the VO
/// is taken in the world frame, fitted to the UWB (`vo_frame = "estimate"`) or taken in
/// sessions (a `reset` column); the same logs unswapped draw no such warning.
#[test]
fn fuse_warns_about_a_mirrored_vo_in_every_vo_frame() {
    let d = Scratch::new("mirrored-vo");
    let f = write_flight(&d.0, &FlightSpec::default());
    let c = d.write("estimate.toml", "[correction]\nvo_frame = \"estimate\"\n");
    let mut sessions = f.vo.samples.clone();
    sessions.iter_mut().for_each(|v| v.reset = Some(0));
    for (name, samples, reset) in [("vo", &f.vo.samples, false), ("sessions", &sessions, true)] {
        let swapped: Vec<_> = samples
            .iter()
            .map(|v| scfuse_core::VoSample {
                p_vo_mm: scfuse_core::p2(v.p_vo_mm.y, v.p_vo_mm.x),
                ..*v
            })
            .collect();
        for (dir, vo, mirrored) in [("plain", samples, false), ("swapped", &swapped, true)] {
            let dir = format!("{name}-{dir}");
            d.variant(&dir, "vo.csv", &io::write_vo(vo, reset));
            let configs: &[&[&str]] = if reset {
                &[&[]]
            } else {
                &[&[], &["--config", &c]]
            };
            for extra in configs {
                let ev = d.s(&format!("{dir}/events.ndjson"));
                let mut args = vec!["--out", "-", "--events", &ev];
                args.extend_from_slice(extra);
                let err = ok(fuse_in(&d, &dir, &args));
                let said = err
                    .lines()
                    .filter(|l| l.contains("warning: ") && l.contains("the VO looks mirrored"))
                    .count();
                let events = warnings_in(&d.read(&format!("{dir}/events.ndjson")), "mirrored");
                assert_eq!(
                    (said, events),
                    (usize::from(mirrored), usize::from(mirrored)),
                    "{dir} {extra:?}: {err}"
                );
                if mirrored {
                    assert!(!err.contains("looks rotated"), "{dir} {extra:?}: {err}");
                }
            }
        }
    }
}

/// `correction.vo_axes` takes a VO whose axes are not the world's (mirrored, or turned by
/// quarter turns) as the world's. Each of the seven other signed permutations of a
/// simulated flight's VO draws a warning that names the setting (a mirror's whatever the
/// VO frame, a turn's in the world frame), and with it `fuse` writes the flight's own
/// rows, byte for byte, and warns of nothing. A setting the VO does not need is warned
/// about, with the one it needs.
#[test]
fn the_vo_axes_setting_takes_a_mirrored_or_turned_vo_as_the_world() {
    use scfuse_core::{p2, P2};
    let d = Scratch::new("vo-axes");
    let f = write_flight(&d.0, &FlightSpec::default());
    let own = fuse(&d, &["--out", "-"]);
    ok(own.clone());
    // The VO axis of world x and of world y, whether that is a mirror (or a turn), and the
    // logged position of a world one.
    type Logged = fn(P2) -> P2;
    let cases: [(&str, &str, bool, Logged); 7] = [
        ("y", "x", true, |p| p2(p.y, p.x)),
        ("x", "-y", true, |p| p2(p.x, -p.y)),
        ("-x", "y", true, |p| p2(-p.x, p.y)),
        ("-y", "-x", true, |p| p2(-p.y, -p.x)),
        ("-y", "x", false, |p| p2(p.y, -p.x)),
        ("y", "-x", false, |p| p2(-p.y, p.x)),
        ("-x", "-y", false, |p| p2(-p.x, -p.y)),
    ];
    let estimate = "[correction]\nvo_frame = \"estimate\"\n";
    for (a, b, mirror, logged) in cases {
        let dir = format!("axes_{a}_{b}").replace('-', "m");
        let vo: Vec<_> =
            f.vo.samples
                .iter()
                .map(|v| scfuse_core::VoSample {
                    p_vo_mm: logged(v.p_vo_mm),
                    ..*v
                })
                .collect();
        d.variant(&dir, "vo.csv", &io::write_vo(&vo, false));
        let setting = format!("vo_axes = [\"{a}\", \"{b}\"]");
        let err = ok(fuse_in(&d, &dir, &["--out", "-"]));
        if mirror {
            assert!(err.contains("the VO looks mirrored"), "{dir}: {err}");
            assert!(
                err.contains(&format!("set correction.{setting}")),
                "{dir}: {err}"
            );
        } else {
            assert!(err.contains("the VO frame looks rotated"), "{dir}: {err}");
        }
        let axes = d.write(
            &format!("{dir}/axes.toml"),
            &format!("[correction]\n{setting}\n"),
        );
        let o = fuse_in(&d, &dir, &["--out", "-", "--config", &axes]);
        let err = ok(o.clone());
        assert!(!err.contains("warning"), "{dir}: {err}");
        assert!(
            o.stdout == own.stdout,
            "{dir}: the rows differ from the flight's own"
        );
        // Fitted, a mirror is still said without the setting, and nothing with it.
        let fit = d.write(&format!("{dir}/fit.toml"), estimate);
        let err = ok(fuse_in(&d, &dir, &["--out", "-", "--config", &fit]));
        assert_eq!(err.contains("looks mirrored"), mirror, "{dir}: {err}");
        let both = d.write(
            &format!("{dir}/both.toml"),
            &format!("{estimate}{setting}\n"),
        );
        let err = ok(fuse_in(&d, &dir, &["--out", "-", "--config", &both]));
        assert!(!err.contains("looks mirrored"), "{dir}: {err}");
    }
    // `inspect` reads the swapped VO as `fuse` does: with the setting, in the world's
    // axes, and says so; without it, the same warning.
    let (u, v) = (d.s("axes_y_x/uwb.csv"), d.s("axes_y_x/vo.csv"));
    let inspect = |extra: &[&str]| {
        let mut args = vec!["--uwb", &u, "--vo", &v];
        args.extend_from_slice(extra);
        inspect_args(&args)
    };
    let bare = inspect(&[]);
    assert!(
        bare.contains(r#"set correction.vo_axes = ["y", "x"]"#),
        "{bare}"
    );
    let axes = d.s("axes_y_x/axes.toml");
    let set = inspect(&["--config", &axes]);
    assert!(!set.contains("warning:"), "{set}");
    assert!(
        set.contains(r#"its axes taken as the world's by correction.vo_axes = ["y", "x"]"#),
        "{set}"
    );
    // The VO as simulated, taken as swapped: the warning names the axes as logged.
    let swap = d.write("swap.toml", "[correction]\nvo_axes = [\"y\", \"x\"]\n");
    let err = ok(fuse(&d, &["--out", "-", "--config", &swap]));
    assert!(
        err.contains(r#"set correction.vo_axes = ["x", "y"]"#),
        "{err}"
    );
}

/// Two logs that are not on one clock in seconds or in one length unit: the UWB's times in
/// ms under `t_s`, or on the Unix epoch against a VO from 0, or its positions in metres
/// under `_mm`. `fuse` used to fuse them without a word but for the stops it missed; it
/// now says at the end, on standard error and in the events, what is wrong and how to put
/// it right, and `inspect` says the same; and on standard error it comes after the first 20
/// warnings however many came before it (here, with a plan of 30 more stops far away, the
/// missed stops). The logs as simulated draw neither warning.
#[test]
fn fuse_and_inspect_warn_about_logs_on_two_time_bases_or_in_metres() {
    let d = Scratch::new("time-bases");
    let f = write_flight(&d.0, &FlightSpec::default());
    let far: String = (0..30).map(|k| format!("{},20000,5\n", 1000 * k)).collect();
    let many = d.read("plan.csv") + &far;
    let ms = "the UWB log's times look like ms under a t_s header";
    for (name, scale, shift, metres, says) in [
        ("ms", 1000.0, 0.0, false, ms),
        ("epoch", 1.0, 1_797_415_200.0, false, "they share no time"),
        ("many", 1000.0, 0.0, false, ms),
        (
            "metres",
            1.0,
            0.0,
            true,
            "the UWB's lengths look like metres under an _mm",
        ),
        ("same", 1.0, 0.0, false, ""),
    ] {
        let mut uwb = f.uwb.clone();
        uwb.iter_mut().for_each(|u| u.t_s = u.t_s * scale + shift);
        if metres {
            uwb.iter_mut().for_each(|u| u.p_world_mm /= 1000.0);
        }
        d.variant(name, "uwb.csv", &io::write_uwb(&uwb));
        if name == "many" {
            d.write("many/plan.csv", &many);
        }
        let ev = d.s(&format!("{name}/events.ndjson"));
        let err = ok(fuse_in(&d, name, &["--out", "-", "--events", &ev]));
        let events = d.read(&format!("{name}/events.ndjson"));
        let inspected = inspect_args(&[
            "--uwb",
            &d.s(&format!("{name}/uwb.csv")),
            "--vo",
            &d.s("vo.csv"),
            "--plan",
            &d.s(&format!("{name}/plan.csv")),
        ]);
        if says.is_empty() {
            for text in [&err, &events, &inspected] {
                for phrase in [
                    "time origin",
                    "t_s header",
                    "_mm header",
                    "stops were missed",
                ] {
                    assert!(!text.contains(phrase), "{text}");
                }
            }
            continue;
        }
        // In metres the UWB is held to the plan and the VO to it: two warnings.
        let n = if metres { 2 } else { 1 };
        assert_eq!(
            err.lines()
                .filter(|l| l.starts_with("scfuse: warning: at ") && l.contains(says))
                .count(),
            n,
            "{name}: {err}"
        );
        assert_eq!(warnings_in(&events, says), n, "{name}");
        if name == "many" {
            assert!(warnings_in(&events, "missed") >= 30, "{events}");
            assert!(err.contains("more warnings; --events FILE"), "{err}");
            // And the count of the stops missed, after the first 20 too.
            let summary = err
                .lines()
                .find(|l| l.contains(" of the plan's 46 stops were missed: "))
                .unwrap_or_else(|| panic!("no summary: {err}"));
            assert!(summary.contains("scfuse inspect --plan"), "{summary}");
        }
        assert!(inspected.contains("\nwarning: the UWB"), "{inspected}");
        assert_eq!(inspected.matches(says).count(), n, "{inspected}");
    }
}

/// A UWB log that lags the VO by 0.25 s, fused with `time.uwb_delay_s` at its default 0:
/// `fuse` says so on standard error and in the events, with the delay that would remove it;
/// the warning changes no output row. With the delay set, with the check off
/// (`time.delay_check_s = 0`) or on the logs without a lag, it says nothing.
#[test]
fn fuse_warns_about_a_uwb_delay_left_uncorrected() {
    let d = Scratch::new("uwb-lag");
    write_flight(&d.0, &FlightSpec::default());
    let mut uwb = io::read_uwb("uwb.csv", &d.read("uwb.csv")).expect("uwb");
    for u in &mut uwb {
        u.t_s += 0.25;
    }
    d.variant("lag", "uwb.csv", &io::write_uwb(&uwb));
    let lagged = |cfg: Option<&str>, out: &str| {
        let (ev, out) = (
            d.s(&format!("lag/{out}.ndjson")),
            d.s(&format!("lag/{out}.csv")),
        );
        let mut args = vec!["--out", &out, "--events", &ev];
        if let Some(c) = cfg {
            args.extend(["--config", c]);
        }
        let o = fuse_in(&d, "lag", &args);
        assert!(o.status.success(), "{}", stderr(&o));
        stderr(&o)
    };
    let err = lagged(None, "default");
    let line = err
        .lines()
        .find(|l| l.starts_with("scfuse: warning: at ") && l.contains("s behind the VO"))
        .unwrap_or_else(|| panic!("no delay warning: {err}"));
    let said: f64 = line
        .split("the UWB looks ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("no delay in {line}"));
    assert!((said - 0.25).abs() <= 0.05, "{line}");
    assert!(
        line.contains(&format!("set time.uwb_delay_s = {said:.2}")),
        "{line}"
    );
    assert_eq!(
        warnings_in(&d.read("lag/default.ndjson"), "behind the VO"),
        1
    );
    let off = d.write("off.toml", "[time]\ndelay_check_s = 0\n");
    assert!(!lagged(Some(&off), "off").contains("behind the VO"));
    assert_eq!(
        d.read("lag/off.csv"),
        d.read("lag/default.csv"),
        "the warning moved a row"
    );
    let set = d.write("set.toml", "[time]\nuwb_delay_s = 0.25\n");
    let err = lagged(Some(&set), "set");
    assert!(!err.contains("the UWB looks"), "{err}");
    let o = fuse(&d, &["--out", &d.s("fused.csv")]);
    assert!(
        o.status.success() && !stderr(&o).contains("the UWB looks"),
        "{}",
        stderr(&o)
    );
    // `tune` on the lagged recording says it once, not once per setting.
    std::fs::copy(d.path("truth.csv"), d.path("lag/truth.csv")).expect("copy");
    let out = d.s("lag/tune");
    let o = tune_in(
        &d,
        "lag",
        &[
            "--alpha-mm",
            "5,10",
            "--beta-mm",
            "30",
            "--k1",
            "100",
            "--out",
            &out,
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let said = stderr(&o)
        .lines()
        .filter(|l| l.starts_with("scfuse: warning: the recording: the UWB looks 0.2"))
        .count();
    assert_eq!(said, 1, "{}", stderr(&o));
}

/// The delay warning holds a noisy UWB to its own scatter: on a simulated flight whose
/// UWB ranges are twice as noisy (`examples/stress/uwb-noise-2x.toml`), seed 14's first
/// 60 s read the UWB 0.15 s ahead at no delay, which the fixed 0.1 s floor took for a
/// delay; its standard error, 0.045 s, puts it within 3.5 of them, and nothing is said.
/// The same UWB 0.4 s late is warned about, the delay with its standard error (0.3 s late
/// is not: the same 0.15 s short, it reads 0.15 s).
#[test]
fn a_noisy_uwb_is_held_to_its_own_scatter_in_the_delay_warning() {
    let d = Scratch::new("uwb-noisy-lag");
    let scenario = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/stress/uwb-noise-2x.toml"
    );
    let o = scfuse(&[
        "simulate",
        "--scenario",
        scenario,
        "--seed",
        "14",
        "--out",
        &d.s(""),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = fuse(&d, &["--out", &d.s("fused.csv")]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("the UWB looks"), "{}", stderr(&o));
    // The log `name` with its times moved by `shift`, up to `until`.
    let moved = |name: &str, shift: f64, until: f64| times_moved(&d.read(name), shift, until);
    // What the check found and let pass, from `inspect` on the same 60 s.
    d.write("uwb-60.csv", &moved("uwb.csv", 0.0, 60.0));
    d.write("vo-60.csv", &moved("vo.csv", 0.0, 60.0));
    let j: serde_json::Value = serde_json::from_str(&inspect_args(&[
        "--uwb",
        &d.s("uwb-60.csv"),
        "--vo",
        &d.s("vo-60.csv"),
        "--json",
    ]))
    .expect("json");
    let delay = j["delay"]["uwb_delay_s"].as_f64().expect("delay");
    let se = j["delay"]["standard_error_s"]
        .as_f64()
        .expect("standard error");
    assert!(
        delay.abs() >= 0.1 && delay.abs() < 3.5 * se,
        "{delay} ± {se}"
    );
    // Its lines say why it is not warned about.
    let text = inspect_args(&["--uwb", &d.s("uwb-60.csv"), "--vo", &d.s("vo-60.csv")]);
    assert!(
        text.contains(&format!(
            "left is within 3.5 standard errors of none ({:.3} s): not told from none",
            3.5 * se
        )) && !text.contains("warning: with time.uwb_delay_s"),
        "{text}"
    );
    let late = moved("uwb.csv", 0.4, f64::INFINITY);
    d.variant("late", "uwb.csv", &late);
    let o = fuse_in(&d, "late", &["--out", &d.s("late/fused.csv")]);
    let err = stderr(&o);
    let line = err
        .lines()
        .find(|l| l.contains("the UWB looks"))
        .unwrap_or_else(|| panic!("no delay warning: {err}"));
    let said = number_between(line, "the UWB looks ", ' ');
    let se = number_between(line, &format!("the UWB looks {said:.2} ± "), ' ');
    assert!(
        (said - 0.4).abs() < 4.0 * se && se > 0.0 && se < 0.075,
        "{line}"
    );
    assert!(line.contains("s behind the VO"), "{line}");
}

/// A stop the flight never reaches is skipped over and reported missed; `fuse` says so on
/// standard error (the pipeline's warnings), so that it is not lost without `--stops` or
/// `--events`.
#[test]
fn fuse_names_the_missed_stops_on_stderr() {
    let d = Scratch::new("missed");
    write_flight(&d.0, &FlightSpec::default());
    let plan = d.read("plan.csv");
    let mut lines: Vec<String> = plan.lines().map(str::to_string).collect();
    let width = lines[1].split(',').count();
    let far = ["90000", "90000"]
        .into_iter()
        .chain(std::iter::repeat("5"))
        .take(width)
        .collect::<Vec<_>>()
        .join(",");
    lines.insert(3, far);
    d.write("plan.csv", &(lines.join("\n") + "\n"));
    let n = lines.len() - 1;
    let o = fuse(
        &d,
        &["--out", &d.s("fused.csv"), "--stops", &d.s("stops.csv")],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o)
            .lines()
            .filter(|l| l.starts_with("scfuse: warning: at ") && l.contains(": stop 2 missed ("))
            .count()
            == 1,
        "{}",
        stderr(&o)
    );
    let stops = d.read("stops.csv");
    assert_eq!(stops.lines().count(), 1 + n);
    let missed: Vec<_> = stops.lines().filter(|l| l.contains(",missed,")).collect();
    assert!(missed.len() == 1 && missed[0].starts_with("2,"), "{stops}");
}

/// Every configuration and scenario shipped in `examples/` loads, so that a command of the
/// README that names one works.
#[test]
fn the_example_files_load() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).expect("examples") {
        let path = e.expect("entry").path();
        if path.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let name = path.display().to_string();
        let text = std::fs::read_to_string(&path).expect("read");
        if text.contains("[flight]") {
            scfuse_sim::Scenario::from_toml(&name, &text).unwrap_or_else(|e| panic!("{e}"));
        } else {
            Config::from_toml(&name, &text).unwrap_or_else(|e| panic!("{e}"));
            let o = scfuse(&["config", "--check", &name]);
            assert!(o.status.success(), "{name}: {}", stderr(&o));
        }
        n += 1;
    }
    assert!(n >= 6, "{n} example files");
    // The stress scenarios (README, "Beyond the paper: hover anchoring", "Sparse UWB" and
    // "A UWB noisier along one axis"):
    // partial scenario files, each a variation of the default testbed.
    let mut n = 0;
    for e in std::fs::read_dir(dir.join("stress")).expect("examples/stress") {
        let path = e.expect("entry").path();
        let name = path.display().to_string();
        let text = std::fs::read_to_string(&path).expect("read");
        let sc = scfuse_sim::Scenario::from_toml(&name, &text).unwrap_or_else(|e| panic!("{e}"));
        assert_ne!(sc, scfuse_sim::Scenario::default(), "{name}");
        n += 1;
    }
    assert_eq!(n, 8, "stress scenarios");
}

/// With `examples/real-logs.toml` (`uwb_delay_s = "auto"`, `vo_frame = "estimate"`), `fuse`
/// says on standard error what it estimated, and the events file has the same estimates.
#[test]
fn fuse_reports_the_estimated_delay_and_frame() {
    let d = Scratch::new("estimates");
    write_flight(&d.0, &FlightSpec::default());
    let mut uwb = io::read_uwb("uwb.csv", &d.read("uwb.csv")).expect("uwb");
    uwb.iter_mut().for_each(|u| u.t_s += 0.3);
    d.write("uwb.csv", &io::write_uwb(&uwb));
    d.write("vo.csv", &rotated_vo(&d, 30.0));
    let cfg = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/real-logs.toml");
    let ev = d.s("events.ndjson");
    let o = fuse(
        &d,
        &["--config", cfg, "--out", &d.s("fused.csv"), "--events", &ev],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    let delay = number_between(&err, "note: UWB delay estimated at ", ' ');
    assert!((delay - 0.3).abs() < 0.05, "{err}");
    let theta = number_between(&err, "note: VO frame fitted: rotation ", '°');
    assert!((theta + 30.0).abs() < 2.0, "{err}");
    assert!(
        !err.contains("looks rotated"),
        "the fitted VO is not rotated: {err}"
    );
    let events = d.read("events.ndjson");
    let first: Vec<&str> = events.lines().take(2).collect();
    assert!(
        first[0].contains("\"delay_estimate\"") && first[1].contains("\"frame_estimate\""),
        "{first:?}"
    );
}

/// `d`'s VO log as a VO in a frame of its own would log it: rotated by `deg` about its
/// first sample, without a `reset` column.
fn rotated_vo(d: &Scratch, deg: f64) -> String {
    let mut vo = io::read_vo("vo.csv", &d.read("vo.csv"))
        .expect("vo")
        .samples;
    let (s, c) = deg.to_radians().sin_cos();
    let first = vo[0].p_vo_mm;
    for v in &mut vo {
        let p = v.p_vo_mm - first;
        v.p_vo_mm = scfuse_core::p2(c * p.x - s * p.y, s * p.x + c * p.y);
    }
    io::write_vo(&vo, false)
}

/// Real logs often carry Unix times (1.7e9 s), where an f64 keeps 0.2 µs: the same flight
/// with every time stamp moved by 1,734,220,000 s gives the same fused rows (times moved by
/// the same amount, sources equal, positions within 0.5 mm) and the same stops.
#[test]
fn fuse_reads_unix_times() {
    const SHIFT_S: f64 = 1_734_220_000.0;
    let d = Scratch::new("unix-times");
    let f = write_flight(&d.0, &FlightSpec::default());
    std::fs::create_dir_all(d.path("unix")).expect("mkdir");
    std::fs::copy(d.path("plan.csv"), d.path("unix/plan.csv")).expect("plan");
    let mut uwb = f.uwb.clone();
    uwb.iter_mut().for_each(|u| u.t_s += SHIFT_S);
    let mut vo = f.vo.samples.clone();
    vo.iter_mut().for_each(|v| v.t_s += SHIFT_S);
    d.write("unix/uwb.csv", &io::write_uwb(&uwb));
    d.write("unix/vo.csv", &io::write_vo(&vo, false));
    let run = |dir: &str| {
        let (out, stops) = (format!("{dir}fused.csv"), format!("{dir}stops.csv"));
        ok(fuse_in(
            &d,
            dir,
            &["--out", &d.s(&out), "--stops", &d.s(&stops)],
        ));
        (
            io::read_fused(&out, &d.read(&out)).expect("fused"),
            io::read_stops(&stops, &d.read(&stops)).expect("stops"),
        )
    };
    let ((rows, stops), (unix_rows, unix_stops)) = (run(""), run("unix/"));
    assert_eq!(rows.len(), unix_rows.len());
    assert!(rows.len() > 1000, "{} rows", rows.len());
    for (a, b) in rows.iter().zip(&unix_rows) {
        assert!(
            (b.t_s - SHIFT_S - a.t_s).abs() < 2e-6,
            "{} against {}",
            b.t_s,
            a.t_s
        );
        assert_eq!(a.source, b.source, "at {} s", a.t_s);
        let e = (a.p_world_mm - b.p_world_mm).norm();
        assert!(e < 0.5, "{e} mm apart at {} s", a.t_s);
    }
    assert_eq!(stops.len(), unix_stops.len());
    for ((i, p, s), (j, q, r)) in stops.iter().zip(&unix_stops) {
        assert_eq!((i, s), (j, r));
        match (p, q) {
            (Some(p), Some(q)) => assert!((p - q).norm() < 0.5, "stop {i}: {p:?} {q:?}"),
            _ => assert_eq!(p.is_some(), q.is_some(), "stop {i}"),
        }
    }
}

/// The caps that bound a stop instance's memory (`detector.max_points` on Algorithm 1's
/// list L, `correction.max_instance_vo` on the VO samples it keeps) end or trim the
/// instance and say so, once each: every stop is still found, from the points gathered
/// up to the cap, and nothing in the output is lost or NaN.
#[test]
fn the_caps_of_a_stop_instance_end_or_trim_it_and_say_so() {
    let d = Scratch::new("instance-caps");
    write_flight(&d.0, &FlightSpec::default());
    let caps = d.write(
        "caps.toml",
        "[detector]\nmax_points = 5\n[correction]\nmax_instance_vo = 10\n",
    );
    let (events, stops) = (d.s("events.ndjson"), d.s("stops.csv"));
    let args = ["--out", "-", "--stops", &stops, "--events", &events];
    let uncapped = ok_stdout(fuse(&d, &args));
    let n_rows = uncapped.lines().count();
    let mut capped_args = args.to_vec();
    capped_args.extend(["--config", &caps]);
    let capped = ok_stdout(fuse(&d, &capped_args));
    assert_eq!(
        capped.lines().count(),
        n_rows,
        "one row per sample either way"
    );
    assert!(!capped.to_lowercase().contains("nan"));
    let ev = d.read("events.ndjson");
    let rows = io::read_stops("s", &d.read("stops.csv")).expect("stops");
    assert!(!rows.is_empty());
    for (index, est, source) in &rows {
        assert!(
            est.is_some() && source.name() == "cluster",
            "stop {index}: {source:?}"
        );
        // Each stop instance ended at the cap, with its five points.
        let said = format!("stop {index} ended by the cap of 5 points");
        assert_eq!(warnings_in(&ev, &said), 1, "{said}");
    }
    let n_points: Vec<String> = (d.read("stops.csv").lines().skip(1))
        .map(|l| l.split(',').nth(11).unwrap_or_default().to_string())
        .collect();
    assert!(n_points.iter().all(|n| n == "5"), "{n_points:?}");
    // The VO cap is said once an instance, at most.
    let trimmed = warnings_in(
        &ev,
        "stop instance holds 10 VO samples; later ones are not kept",
    );
    assert!(
        (1..=rows.len()).contains(&trimmed),
        "{trimmed} for {} stops",
        rows.len()
    );
}

/// The standard output of a command that succeeded.
fn ok_stdout(o: std::process::Output) -> String {
    assert!(o.status.success(), "{}", stderr(&o));
    stdout(&o)
}

/// A UWB far noisier than β (the laboratory with ranges of σ 250 mm instead of 82): `fuse`
/// says so at the end, with the filtered UWB's σ at the hovers and the setting that
/// follows it; with `examples/beta-noise.toml` it says where β rose to and ended, and the
/// stops come out well under SPEC's, which are the filtered UWB's. A flight of the paper's
/// laboratory is not told.
#[test]
fn a_beta_below_the_uwb_noise_is_said_and_the_noise_floor_follows_it() {
    let d = Scratch::new("beta-noise");
    let noisy = d.write("noisy.toml", "[uwb]\nrange_sd_mm = 250.0\n");
    let sim = |dir: &str, extra: &[&str]| {
        let out = d.s(dir);
        let mut args = vec!["simulate", "--case", "best", "--seed", "2", "--out", &out];
        args.extend_from_slice(extra);
        ok(scfuse(&args));
    };
    sim("noisy", &["--scenario", &noisy]);
    sim("lab", &[]);
    let stop_error = |dir: &str, fused: &str| {
        let (p, t, f) = (
            d.s(&format!("{dir}/plan.csv")),
            d.s(&format!("{dir}/truth.csv")),
            d.s(&format!("{dir}/{fused}")),
        );
        eval_value(
            &stdout(&scfuse(&["eval", "--plan", &p, "--truth", &t, &f])),
            "stop_err_mean_mm",
        )
    };
    let spec = ok(fuse_in(&d, "noisy", &["--out", &d.s("noisy/spec.csv")]));
    let said = "beta = 30.0 mm is below the filtered UWB's noise as the hovers read it";
    assert!(spec.contains(said), "{spec}");
    let sigma = number_between(&spec, "one to the next): σ ≈ ", ' ');
    assert!(sigma > 20.0, "{spec}");
    assert!(
        spec.contains("correction.beta_noise_k = 3 raises beta"),
        "{spec}"
    );
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/beta-noise.toml");
    let raised = ok(fuse_in(
        &d,
        "noisy",
        &["--config", config, "--out", &d.s("noisy/raised.csv")],
    ));
    assert!(!raised.contains(said), "{raised}");
    assert!(raised.contains("beta raised from 30.0 to "), "{raised}");
    let ended = number_between(&raised, "beta ended at ", ' ');
    // Not to the digit: a raised β changes the restarts, and the filter's track with them.
    assert!(
        (ended - 3.0 * sigma).abs() < 0.05 * ended,
        "β {ended} mm against 3 σ = {:.1} mm measured by the run without it: {raised}",
        3.0 * sigma
    );
    let (a, b) = (
        stop_error("noisy", "spec.csv"),
        stop_error("noisy", "raised.csv"),
    );
    assert!(b < 0.6 * a, "stop error {b:.2} mm raised, {a:.2} mm SPEC");
    let lab = ok(fuse_in(&d, "lab", &["--out", &d.s("lab/spec.csv")]));
    assert!(!lab.contains("below the filtered UWB's noise"), "{lab}");
}

/// A flight with no hover (a trolley that never stops): `eval` gives its path figures and
/// says in a sentence why there are no stop figures, instead of a stops table with no rows.
#[test]
fn eval_says_why_a_flight_without_hovers_has_no_stop_figures() {
    let d = Scratch::new("eval-no-hover");
    let plan = d.write("plan.csv", "x_mm,y_mm\n0,0\n3000,0\n");
    let mut rows = String::from("t_s,x_mm,y_mm\n");
    let mut fused = String::from("t_s,x_mm,y_mm,source\n");
    for k in 0..=60 {
        let t = k as f64 * 0.1;
        rows.push_str(&format!("{t:.1},{:.1},0\n", 500.0 * t));
        fused.push_str(&format!("{t:.1},{:.1},20,uwb\n", 500.0 * t));
    }
    let truth = d.write("truth.csv", &rows);
    let out = d.write("fused.csv", &fused);
    let o = scfuse(&["eval", "--plan", &plan, "--truth", &truth, &out]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert_eq!(eval_value(&text, "hover_windows"), 0.0);
    assert!(
        (eval_value(&text, "rmse_truth_mm") - 20.0).abs() < 0.01,
        "{text}"
    );
    assert!(
        text.contains("no hover windows: the truth has no hover"),
        "{text}"
    );
    assert!(!text.contains("| stop |"), "{text}");
}

/// `--config` repeated layers the files, each over those before: `fuse` with a facility's
/// file and an example's writes what it writes with the one file `config --check` prints
/// of the two, which holds both files' keys and the later value where both set one; an
/// error in the second file names that file.
#[test]
fn repeated_configs_layer_each_over_those_before() {
    let d = Scratch::new("config-layers");
    write_flight(
        &d.path(""),
        &FlightSpec {
            hover_s: 4.0,
            ..FlightSpec::default()
        },
    );
    let root = env!("CARGO_MANIFEST_DIR");
    let site = d.write(
        "site.toml",
        "[correction]\nbeta_mm = 45.0\nhover_anchor = false\n[detector]\nalpha_mm = 15.0\n",
    );
    let example = format!("{root}/examples/hover-anchor.toml");
    let o = scfuse(&["config", "--check", &site, "--check", &example]);
    assert!(o.status.success(), "{}", stderr(&o));
    let merged_text = stdout(&o);
    for key in ["beta_mm = 45.0", "alpha_mm = 15.0", "hover_anchor = true"] {
        assert!(merged_text.contains(key), "{key} in {merged_text}");
    }
    let merged = d.write("merged.toml", &merged_text);
    let run = |out: &str, configs: &[&str]| {
        let mut extra = Vec::new();
        for c in configs {
            extra.extend(["--config", c]);
        }
        let out = d.s(out);
        extra.extend(["--out", &out]);
        ok(fuse_in(&d, "", &extra));
        d.read(&out)
    };
    let layered = run("layered.csv", &[&site, &example]);
    assert_eq!(layered, run("merged.csv", &[&merged]));
    // The order matters: the site's hover_anchor = false over the example's turns it off.
    assert_ne!(layered, run("reversed.csv", &[&example, &site]));
    let bad = d.write("bad.toml", "[correction]\n\nbeta_mm = -1.0\n");
    let o = scfuse(&["config", "--check", &site, "--check", &bad]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains(&format!("{bad}:3:11: correction.beta_mm")),
        "{e}"
    );
}

/// `import t265` of a PlotJuggler CSV of two topics: `--pose` chooses the topic, the other
/// topic's rows are counted, and realsense-ros's tracker confidence, read from the
/// odometry's pose covariance (`--linear-accel-cov` scales it), is written to the VO log.
#[test]
fn import_t265_reads_the_pose_chosen_of_a_plotjuggler_csv() {
    let d = Scratch::new("import-plotjuggler");
    let (o, v) = ("/camera/odom/sample/pose", "/vicon/pose");
    let mut text = format!(
        "__time,{o}/pose/position/x,{o}/pose/position/y,{o}/pose/position/z,\
         {o}/pose/orientation/w,{o}/pose/orientation/x,{o}/pose/orientation/y,\
         {o}/pose/orientation/z,{o}/covariance[0;0],{v}/pose/position/x,\
         {v}/pose/position/y,{v}/pose/position/z,{v}/pose/orientation/w,\
         {v}/pose/orientation/x,{v}/pose/orientation/y,{v}/pose/orientation/z\n"
    );
    for k in 0..4 {
        let t = 1.7e9 + 0.01 * f64::from(k);
        let cov = ["0.1", "0.1", "1", "10"][k as usize];
        text.push_str(&format!("{t:.6},1,2,0,1,0,0,0,{cov},,,,,,,\n"));
        text.push_str(&format!("{:.6},,,,,,,,,3,4,0,1,0,0,0\n", t + 0.002));
    }
    let input = d.write("pj.csv", &text);
    let out = d.s("vo.csv");
    let import = |extra: &[&str]| {
        let mut args = vec!["import", "t265", input.as_str(), "--out", out.as_str()];
        args.extend_from_slice(extra);
        let o = scfuse(&args);
        assert!(o.status.success(), "{extra:?}: {}", stderr(&o));
        (stderr(&o), crate::util::csv_rows(&d.read("vo.csv")))
    };
    let (said, rows) = import(&[]);
    assert!(
        said.contains("8 rows read, 4 samples written, dropped: 4 rows of other topics"),
        "{said}"
    );
    assert!(said.contains("not read: /vicon/pose/pose"), "{said}");
    let column = |rows: &[std::collections::HashMap<String, String>], k: &str| {
        rows.iter().map(|r| r[k].clone()).collect::<Vec<_>>()
    };
    assert_eq!(column(&rows, "x_mm"), ["1000.000"; 4]);
    assert_eq!(column(&rows, "confidence"), ["2", "2", "1", "0"]);
    let (_, rows) = import(&["--linear-accel-cov", "0.1"]);
    assert_eq!(column(&rows, "confidence"), ["3", "3", "2", "1"]);
    let (said, rows) = import(&["--pose", "/vicon"]);
    assert!(
        said.contains("not read: /camera/odom/sample/pose/pose"),
        "{said}"
    );
    assert_eq!(column(&rows, "y_mm"), ["4000.000"; 4]);
    assert!(!rows[0].contains_key("confidence"), "{rows:?}");
}

/// "A TUM or EuRoC trajectory": the README's two `import csv` commands read the two
/// layouts of one synthetic motion to the same VO log, with the motion's positions (mm)
/// and its yaw from the quaternion (w last in TUM, first in EuRoC).
#[test]
fn a_tum_and_a_euroc_trajectory_import_as_the_same_vo_log() {
    let d = Scratch::new("import-trajectories");
    let t = crate::util::repo("tests/data/trajectories");
    let quat = |names: [&str; 4], first: usize| -> Vec<String> {
        (names.iter().enumerate())
            .flat_map(|(k, n)| ["--map".to_string(), format!("quat_{n}={}", first + k)])
            .collect()
    };
    let positions = ["--map", "x_m=2", "--map", "y_m=3", "--map", "z_m=4"];
    let mut tum: Vec<String> = ["import", "csv", &format!("{t}/tum.txt"), "--kind", "vo"]
        .iter()
        .chain(&["--no-header", "--delimiter", " ", "--map", "t_s=1"])
        .chain(&positions)
        .map(|s| s.to_string())
        .collect();
    tum.extend(quat(["x", "y", "z", "w"], 5));
    tum.extend(["--out".to_string(), d.s("tum-vo.csv")]);
    let mut euroc: Vec<String> = ["import", "csv", &format!("{t}/euroc.csv"), "--kind", "vo"]
        .iter()
        .chain(&["--no-header", "--map", "t_ns=1"])
        .chain(&positions)
        .map(|s| s.to_string())
        .collect();
    euroc.extend(quat(["w", "x", "y", "z"], 5));
    euroc.extend(["--out".to_string(), d.s("euroc-vo.csv")]);
    for args in [&tum, &euroc] {
        ok(scfuse(&args.iter().map(String::as_str).collect::<Vec<_>>()));
    }
    let (a, b) = (d.read("tum-vo.csv"), d.read("euroc-vo.csv"));
    assert_eq!(a, b);
    let v = io::read_vo("tum-vo.csv", &a).expect("a VO log").samples;
    assert_eq!(v.len(), 11);
    for (k, s) in v.iter().enumerate() {
        let t = 0.05 * k as f64;
        assert!((s.t_s - 1_403_636_579.763_555 - t).abs() < 1e-6, "{s:?}");
        assert!(
            (s.p_vo_mm - scfuse_core::p2(1000.0 + 400.0 * t, 2000.0 - 100.0 * t)).norm() < 1e-3,
            "{s:?}"
        );
        assert!(
            (s.yaw_rad.expect("yaw") - (0.5 + 1.2 * t)).abs() < 1e-6,
            "{s:?}"
        );
    }
}
