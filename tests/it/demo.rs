//! `scfuse simulate` and `scfuse demo` as a user runs them.

use crate::util::{
    eval_value, fuse_in, number_between, repo, scfuse, simulated_worst, stderr, stdout, tune_in,
    Scratch,
};

const FIGURES: [&str; 8] = [
    "fig4a_raw",
    "fig4b_filtered",
    "fig5_outliers",
    "fig6_self_corrective",
    "fig7_fusions",
    "fig8_bars",
    "fig9_beta_trials",
    "mutual_error",
];

#[test]
fn simulate_is_deterministic_and_writes_spec_files() {
    let d = Scratch::new("simulate");
    for (dir, seed) in [("a", "4"), ("b", "4"), ("c", "5")] {
        simulated_worst(&d, seed, dir);
    }
    for f in [
        "uwb.csv",
        "vo.csv",
        "truth.csv",
        "plan.csv",
        "scenario.toml",
    ] {
        assert_eq!(
            d.read(&format!("a/{f}")),
            d.read(&format!("b/{f}")),
            "{f} differs for one seed"
        );
    }
    assert_ne!(d.read("a/uwb.csv"), d.read("c/uwb.csv"));
    // The written logs replay through `fuse`, and the scenario file reads back.
    let o = fuse_in(&d, "a", &["--out", &d.s("a/fused.csv")]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = scfuse(&[
        "simulate",
        "--scenario",
        &d.s("a/scenario.toml"),
        "--seed",
        "4",
        "--out",
        &d.s("e"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(d.read("a/uwb.csv"), d.read("e/uwb.csv"));
    // Closed loop: the VO log gets its reset column.
    let o = scfuse(&[
        "simulate",
        "--closed-loop",
        "--seed",
        "4",
        "--out",
        &d.s("f"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(d.read("f/vo.csv").starts_with("t_s,x_mm,y_mm,reset,"));
}

#[test]
fn simulate_injects_a_named_fault() {
    let d = Scratch::new("fault");
    let o = scfuse(&["simulate", "--fault", "vo-reset-storm", "--out", &d.s("s")]);
    assert!(o.status.success(), "{}", stderr(&o));
    let vo = d.read("s/vo.csv");
    assert!(vo.starts_with("t_s,x_mm,y_mm,reset,"), "session-framed VO");
    let sessions: std::collections::BTreeSet<&str> = vo
        .lines()
        .skip(1)
        .filter_map(|l| l.split(',').nth(3))
        .collect();
    assert_eq!(sessions.len(), 9);
    // The storm replays through `fuse` without NaN.
    let o = fuse_in(&d, "s", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stdout(&o).to_lowercase().contains("nan"));
    // NaN rows are written as NaN, and `fuse` refuses them with a position (SPEC §9).
    let o = scfuse(&["simulate", "--fault", "nan-rows", "--out", &d.s("n")]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = fuse_in(&d, "n", &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("expected a finite number"),
        "{}",
        stderr(&o)
    );
    // An unknown fault is a usage error that lists the names.
    let o = scfuse(&["simulate", "--fault", "gremlins", "--out", &d.s("x")]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("uwb-outage-stop-10s"), "{}", stderr(&o));
}

#[test]
fn a_bad_scenario_is_reported_with_its_position() {
    let d = Scratch::new("scenario");
    let p = d.write("s.toml", "[uwb]\nrate_hz = 27.0\nbogus = 1\n");
    let o = scfuse(&["simulate", "--scenario", &p, "--out", &d.s("x")]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains(&format!("{p}:3:1:")), "{}", stderr(&o));
}

#[test]
fn demo_parallel_equals_serial_and_the_report_is_complete() {
    let d = Scratch::new("demo");
    let o = scfuse(&["demo", "--trials", "2", "--out", &d.s("par")]);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = stdout(&o);
    let o2 = scfuse(&[
        "demo",
        "--trials",
        "2",
        "--serial",
        "--no-figures",
        "--out",
        &d.s("ser"),
    ]);
    assert!(o2.status.success(), "{}", stderr(&o2));
    assert_eq!(
        d.read("par/table.csv"),
        d.read("ser/table.csv"),
        "parallel differs from serial"
    );
    assert_eq!(table, stdout(&o2));
    // The markdown table has the paper's rows with the paper's values beside ours.
    for needle in [
        "Self-corrective | worst | 30 |",
        "(5.13)",
        "(212.04)",
        "Raw Pozyx (UWB) | average",
        "closed loop",
        "Self-corrective, hover-anchored | worst | 30 |",
    ] {
        assert!(table.contains(needle), "{needle} in {table}");
    }
    let csv = d.read("par/table.csv");
    assert!(csv.starts_with(
        "method,case,beta_mm,stop_err_mean_mm,stop_err_sd_mm,stop_bias_mm,detect_err_mean_mm,rmse_path_mm,rmse_truth_mm,restarts,stops_missed"
    ));
    assert!(!csv.contains("NaN") && !csv.contains("inf"));
    // Beside SPEC's self-corrective rows, the hover-anchored ones: one per case and β.
    let anchored = csv
        .lines()
        .filter(|l| l.contains(",hover-anchored,"))
        .count();
    assert_eq!(anchored, 2 * 2, "{csv}");
    // The share within 5 cm at the stops follows the stop errors: the raw UWB (about 8 cm
    // off at the stops) keeps least of its outputs within the bound, the hover anchor more
    // than SPEC's rule.
    let (rows, col) = self::table(&csv);
    let within = |method: &str, case: &str, beta: &str, reading: &str| -> f64 {
        rows.iter()
            .find(|r| {
                r[col("method")] == method
                    && r[col("case")] == case
                    && r[col("beta_mm")] == beta
                    && r[col("reading")] == reading
            })
            .unwrap_or_else(|| panic!("{method} {case} {beta} {reading} in {csv}"))
            [col("stop_within_pct")]
        .parse()
        .expect("a percentage")
    };
    let raw = within("uwb", "average", "", "paper");
    for case in ["worst", "best"] {
        let spec = within("self-corrective", case, "30", "paper");
        let anchored = within("self-corrective", case, "30", "hover-anchored");
        assert!(
            raw < spec && spec < anchored,
            "{case}: {raw} {spec} {anchored}"
        );
    }
    let html = d.read("par/report.html");
    // The report names the command that makes its results again.
    assert!(
        html.contains("Command: scfuse demo --trials 2 --seed 1 --beta-mm 30,60."),
        "the report's command"
    );
    assert_eq!(html.matches("<svg").count(), FIGURES.len());
    for f in FIGURES {
        assert!(html.contains(&format!("<figure id=\"{f}\">")), "{f}");
        for ext in ["svg", "png"] {
            let meta = std::fs::metadata(d.path(&format!("par/{f}.{ext}"))).expect("figure file");
            assert!(meta.len() > 1000, "{f}.{ext} is empty");
        }
    }
    assert!(html.contains("<table>") && html.contains("Direct CTRA Kalman fusion"));
    // β = 30 against 60 mm trial by trial: every trial has the same hover windows, so
    // the mean of the differences is the difference of the table's two pooled means.
    let (rows, col) = self::table(&csv);
    let pooled = |case: &str, reading: &str, beta: &str| -> f64 {
        let r = rows
            .iter()
            .find(|r| {
                r[col("method")] == "self-corrective"
                    && r[col("case")] == case
                    && r[col("beta_mm")] == beta
                    && r[col("reading")] == reading
            })
            .unwrap_or_else(|| panic!("self-corrective {case} {reading} {beta} in {csv}"));
        r[col("stop_err_mean_mm")].parse().expect("number")
    };
    for (rule, reading) in [("SPEC", "paper"), ("hover-anchored", "hover-anchored")] {
        for case in ["worst", "best"] {
            let line = table
                .lines()
                .find(|l| l.starts_with(&format!("| {case} | {rule} | ")))
                .unwrap_or_else(|| panic!("the β comparison's {case} {rule} row in {table}"));
            let cells: Vec<&str> = line.split('|').map(str::trim).collect();
            let diff: f64 = cells[3].parse().expect("difference");
            let se: f64 = cells[4].parse().expect("standard error");
            let expected = pooled(case, reading, "30") - pooled(case, reading, "60");
            assert!((diff - expected).abs() < 0.02, "{line}: {expected}");
            assert!(se > 0.0 && cells[5].ends_with("/2"), "{line}");
            assert!(cells[6].contains("paired t-test"), "{line}");
        }
    }
    assert!(
        html.contains("β = 30 against 60 mm, trial by trial"),
        "the report's note"
    );
    the_trial_files_hold_what_the_tables_are_made_of(&d, "par", &csv, &table);
    assert!(
        html.contains("trials.csv and per_stop.csv"),
        "the report names them"
    );
    // The β comparison's figure: a point per trial of each case and output rule (2 × 2
    // × 2 trials), and the four legend glyphs.
    let fig9 = d.read("par/fig9_beta_trials.svg");
    assert_eq!(
        fig9.matches("<circle").count(),
        8 + 4,
        "fig9_beta_trials.svg"
    );
    assert_eq!(d.read("par/trials.csv"), d.read("ser/trials.csv"));
    assert_eq!(d.read("par/per_stop.csv"), d.read("ser/per_stop.csv"));
    // The fault matrix: in stdout, faults.csv and the report, one row per fault.
    assert!(table.contains("## Fault matrix"), "{table}");
    for f in scfuse_sim::fault::ALL {
        assert!(
            table.contains(&format!("| {} |", f.name)),
            "{} in stdout",
            f.name
        );
        assert!(
            html.contains(&format!("<tr><td>{}</td>", f.name)),
            "{} in the report",
            f.name
        );
    }
    let faults = d.read("par/faults.csv");
    assert_eq!(faults.lines().count(), 1 + scfuse_sim::fault::ALL.len());
    assert_eq!(
        faults,
        d.read("ser/faults.csv"),
        "fault matrix parallel differs from serial"
    );
    assert!(!faults.contains("NaN") && !faults.contains("inf"));
    // Self-contained: nothing is fetched from elsewhere.
    for external in ["<link", "<script", "src=\"http", "href=\"http", "@import"] {
        assert!(!html.contains(external), "{external} in the report");
    }
}

/// A trial of `demo` is taken again from its seed in `trials.csv`: `simulate` writes its
/// flight, and `fuse` and `eval` score it as the demo did (to the rounding of the CSV
/// files between them), in SPEC's reading, hover-anchored, in the closed loop, and for a
/// baseline.
#[test]
fn a_demo_trial_is_simulated_again_from_its_seed() {
    let d = Scratch::new("demo-trial");
    let o = scfuse(&[
        "demo",
        "--trials",
        "1",
        "--seed",
        "7",
        "--no-figures",
        "--no-faults",
        "--out",
        &d.s("demo"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let trials = d.read("demo/trials.csv");
    let (rows, col) = table(&trials);
    let row = |method: &str, beta: &str, reading: &str| {
        rows.iter()
            .find(|r| {
                r[col("method")] == method
                    && r[col("case")] == "worst"
                    && r[col("beta_mm")] == beta
                    && r[col("reading")] == reading
            })
            .unwrap_or_else(|| panic!("{method} {beta} {reading} in {trials}"))
    };
    let seed = row("self-corrective", "30", "paper")[col("seed")];
    for (dir, closed) in [("t", None), ("tc", Some("--closed-loop"))] {
        let out = d.s(dir);
        let mut args = vec!["simulate", "--case", "worst", "--seed", seed, "--out", &out];
        args.extend(closed);
        let o = scfuse(&args);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let anchored = d.write("anchored.toml", "[correction]\nhover_anchor = true\n");
    for (method, beta, reading, dir, extra) in [
        ("self-corrective", "30", "paper", "t", vec![]),
        (
            "self-corrective",
            "60",
            "paper",
            "t",
            vec!["--beta-mm", "60"],
        ),
        (
            "self-corrective",
            "30",
            "hover-anchored",
            "t",
            vec!["--config", anchored.as_str()],
        ),
        ("vo", "", "paper", "t", vec!["--method", "vo"]),
        // The simulator reboots the VO as β = 30 mm asks (SPEC §7.3's sessions).
        ("self-corrective", "30", "closed-loop", "tc", vec![]),
    ] {
        let r = row(method, beta, reading);
        assert_eq!(r[col("seed")], seed, "one flight for every method");
        let (fused, stops) = (
            d.s(&format!("{dir}/fused.csv")),
            d.s(&format!("{dir}/stops.csv")),
        );
        let mut args = vec!["--out", fused.as_str(), "--stops", stops.as_str()];
        args.extend_from_slice(&extra);
        let o = fuse_in(&d, dir, &args);
        assert!(o.status.success(), "{}", stderr(&o));
        let (plan, truth) = (
            d.s(&format!("{dir}/plan.csv")),
            d.s(&format!("{dir}/truth.csv")),
        );
        let mut eval = vec!["eval", "--plan", &plan, "--truth", &truth, &fused];
        if method != "vo" {
            eval.extend_from_slice(&["--stops", &stops]);
        }
        let o = scfuse(&eval);
        assert!(o.status.success(), "{}", stderr(&o));
        let text = stdout(&o);
        for (metric, column, tolerance) in [
            ("stop_err_mean_mm", "stop_err_mean_mm", 0.05),
            ("rmse_path_mm", "rmse_path_mm", 0.05),
            ("restarts", "restarts", 0.0),
        ] {
            let demo: f64 = r[col(column)].parse().expect("number");
            let again = eval_value(&text, metric);
            assert!(
                (demo - again).abs() <= tolerance + 1e-9,
                "{method} {beta} {reading} {metric}: {demo} in the demo, {again} again"
            );
        }
    }
}

#[test]
fn plan_from_truth_finds_the_hovers() {
    let d = Scratch::new("plan-from-truth");
    let o = scfuse(&[
        "simulate",
        "--case",
        "best",
        "--seed",
        "2",
        "--out",
        &d.s("f"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = scfuse(&[
        "plan",
        "--from-truth",
        &d.s("f/truth.csv"),
        "--out",
        &d.s("plan.csv"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let derived = scfuse_core::io::read_plan("plan.csv", &d.read("plan.csv")).expect("plan");
    let planned = scfuse_core::io::read_plan("p", &d.read("f/plan.csv")).expect("plan");
    // 16 stops, plus the final hover back at the start.
    assert_eq!(derived.len(), planned.len() + 1);
    for (a, b) in derived.iter().zip(&planned) {
        assert!(
            (a.p_mm - b.p_mm).norm() < 5.0,
            "{:?} vs {:?}",
            a.p_mm,
            b.p_mm
        );
        assert!((a.hover_s.expect("h") - b.hover_s.expect("h")).abs() < 1.0);
    }
    let bad = d.write("still.csv", "t_s,x_mm,y_mm\n0,0,0\n1,1000,0\n");
    let o = scfuse(&["plan", "--from-truth", &bad, "--out", &d.s("p2.csv")]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("a plan needs two stops"),
        "{}",
        stderr(&o)
    );
}

/// A `tune` grid of one α, K1 and Q/R reading.
const ONE_READING: [&str; 8] = [
    "--alpha-mm",
    "10",
    "--k1",
    "100",
    "--noise-order",
    "paper",
    "--rate-scale",
    "1",
];

/// `tune` on [`ONE_READING`] with `extra`, into the folder `out` of `d`; it must succeed.
fn tune_one_reading(d: &Scratch, out: &str, extra: &[&str]) -> std::process::Output {
    let out = d.s(out);
    let mut a = vec!["tune", "--out", &out];
    a.extend(ONE_READING);
    a.extend(extra);
    let o = scfuse(&a);
    assert!(o.status.success(), "{}", stderr(&o));
    o
}

/// `tune` with `base` and `flag` set to both of `values`: one row for each, in `column`,
/// whose `differ` figures differ (the setting reaches the runs); then with `base`,
/// `--config config` and no `flag`: one row, with the file's `kept` in `column`. Returns
/// the first run's stdout.
#[allow(clippy::too_many_arguments)]
fn tune_both_or_the_configurations(
    d: &Scratch,
    base: &[&str],
    flag: &str,
    values: [&str; 2],
    column: &str,
    differ: &str,
    config: &str,
    kept: &str,
) -> String {
    let both = values.join(",");
    let o = tune_one_reading(d, "both", &[base, &[flag, &both]].concat());
    let csv = d.read("both/tune.csv");
    let (rows, col) = table(&csv);
    let mut got: Vec<&str> = rows.iter().map(|r| r[col(column)]).collect();
    got.sort_unstable();
    let mut want = values;
    want.sort_unstable();
    assert_eq!(got, want, "{csv}");
    assert_ne!(
        rows[0][col(differ)],
        rows[1][col(differ)],
        "{flag} reaches the runs: {csv}"
    );
    tune_one_reading(d, "file", &[base, &["--config", config]].concat());
    let csv = d.read("file/tune.csv");
    let (rows, col) = table(&csv);
    assert_eq!(rows.len(), 1, "{csv}");
    assert_eq!(rows[0][col(column)], kept, "{csv}");
    stdout(&o)
}

/// `tune --init-course zero,unknown` scores a start without a course (beyond SPEC) beside
/// SPEC's ψ = 0, named in the reading column; without the flag, the `--config` file's
/// setting is kept.
#[test]
fn tune_scores_the_initial_course_or_keeps_the_configurations() {
    let d = Scratch::new("tune-course");
    let none = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/no-initial-course.toml"
    );
    let out = tune_both_or_the_configurations(
        &d,
        &["--trials", "2", "--beta-mm", "30"],
        "--init-course",
        ["zero", "unknown"],
        "init_course",
        "stop_err_mean_mm",
        none,
        "unknown",
    );
    assert!(
        out.contains("| ctra/paper-order/×1/no-course |")
            && out.contains("| ctra/paper-order/×1 |"),
        "{out}"
    );
}

/// `tune --hover-anchor-corrects false,true` scores the anchor's corrections (beyond
/// SPEC) beside SPEC's, with them in the ranked table's anchor column; without the flag,
/// the `--config` file's setting is kept, not overridden.
#[test]
fn tune_scores_the_anchors_corrections_or_keeps_the_configurations() {
    let d = Scratch::new("tune-corrects");
    let file = d.write(
        "c.toml",
        "[correction]\nhover_anchor = true\nhover_anchor_corrects = true\n",
    );
    let out = tune_both_or_the_configurations(
        &d,
        &["--trials", "2", "--hover-anchor", "true", "--beta-mm", "30"],
        "--hover-anchor-corrects",
        ["false", "true"],
        "hover_anchor_corrects",
        "restarts",
        &file,
        "true",
    );
    assert!(out.contains("| on+corrections |"), "{out}");
}

/// `tune --hover-anchor-per-axis false,true` scores the anchor's test along each axis
/// (beyond SPEC) beside the test as if as noisy along both, in the long hall whose UWB is
/// twice as noisy along y; without the flag, the `--config` file's setting is kept.
#[test]
fn tune_scores_the_anchors_test_per_axis_or_keeps_the_configurations() {
    let d = Scratch::new("tune-per-axis");
    let hall = repo("examples/stress/uwb-long-hall-7hz.toml");
    let out = tune_both_or_the_configurations(
        &d,
        &[
            "--trials",
            "2",
            "--hover-anchor",
            "true",
            "--beta-mm",
            "30",
            "--scenario",
            &hall,
        ],
        "--hover-anchor-per-axis",
        ["false", "true"],
        "hover_anchor_per_axis",
        "stop_err_mean_mm",
        &repo("examples/hover-anchor-per-axis.toml"),
        "true",
    );
    assert!(
        out.contains("| on/per-axis |") && out.contains("| on |"),
        "{out}"
    );
}

/// `tune --window-s` scores the §5 window beside the configuration's: on the simulated
/// testbed with a 10 Hz UWB, whose 0.5 s window holds 5 or 6 fixes, the 0.7 s window's 7
/// or 8 give the better stops (README, "The window of a sparse UWB's fits"); without the
/// flag, the `--config` file's window is kept.
#[test]
fn tune_scores_the_derivation_window_or_keeps_the_configurations() {
    let d = Scratch::new("tune-window");
    let sc = d.write("u10.toml", "[uwb]\nrate_hz = 10.0\n");
    let base = ["--trials", "3", "--beta-mm", "30", "--scenario", &sc];
    let o = tune_one_reading(
        &d,
        "both",
        &[&base[..], &["--window-s", "0.5,0.7"]].concat(),
    );
    let csv = d.read("both/tune.csv");
    let (rows, col) = table(&csv);
    let ranked: Vec<&str> = rows.iter().map(|r| r[col("window_s")]).collect();
    assert_eq!(ranked, ["0.7", "0.5"], "{csv}");
    let err = |i: usize| -> f64 {
        rows[i][col("stop_err_mean_mm")]
            .parse()
            .expect("stop error")
    };
    assert!(err(0) + 3.0 < err(1), "{csv}");
    assert!(
        stdout(&o).contains("| ctra/paper-order/×1 | 3 | 0.7 | off |"),
        "{}",
        stdout(&o)
    );
    let file = d.write("w.toml", "[derive]\nwindow_s = 0.7\n");
    tune_one_reading(&d, "file", &[&base[..], &["--config", &file]].concat());
    let kept = d.read("file/tune.csv");
    let (rows, col) = table(&kept);
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0][col("window_s")], "0.7");
    // The same setting on the same trials: the same figures.
    let both_row = csv.lines().nth(1).expect("rank 1");
    let kept_row = kept.lines().nth(1).expect("rank 1");
    let cut = |r: &str| r.split(',').take(24).collect::<Vec<_>>().join(",");
    assert_eq!(cut(both_row), cut(kept_row));
}

/// `tune --rank-by within` ranks by the share of the outputs at the stops within 5 cm
/// (highest first), compares rank 1 with the others by that share flight by flight, and
/// scores the same settings with the same figures as the default ranking by stop error.
#[test]
fn tune_ranks_by_the_share_within_5_cm_when_asked() {
    let d = Scratch::new("tune-within");
    let run = |out: &str, extra: &[&str]| {
        let mut a = vec!["--trials", "3", "--hover-anchor", "false,true"];
        a.extend(extra);
        tune_one_reading(&d, out, &a)
    };
    let o = run("within", &["--rank-by", "within"]);
    assert!(
        stdout(&o).contains("best first by the share of the outputs at the stops within 5 cm"),
        "{}",
        stdout(&o)
    );
    let within = d.read("within/tune.csv");
    let (rows, col) = table(&within);
    assert_eq!(rows.len(), 4, "{within}");
    let num = |r: &Vec<&str>, c: &str| -> f64 { r[col(c)].parse().expect("number") };
    for pair in rows.windows(2) {
        assert!(num(&pair[0], "stop_within_pct") >= num(&pair[1], "stop_within_pct"));
    }
    // Hover anchoring keeps more outputs within the bound: both anchored settings first.
    assert!(
        rows[..2].iter().all(|r| r[col("hover_anchor")] == "true"),
        "{within}"
    );
    assert_eq!(rows[0][col("stop_within_vs_best_pct")], "");
    for r in &rows[1..] {
        // Every flight scores both: the mean difference is that of the means.
        let d_pct = num(r, "stop_within_vs_best_pct");
        let expected = num(r, "stop_within_pct") - num(&rows[0], "stop_within_pct");
        assert!(d_pct <= 0.0 && (d_pct - expected).abs() < 0.002, "{r:?}");
        assert!(["yes", "no"].contains(&r[col("stop_within_vs_best_told_apart")]));
    }
    assert!(!within.contains("stop_err_vs_best"));
    // The heatmaps show the ranking's figure, lower better either way.
    let heat = d.read("within/heatmap_readings.svg");
    assert!(
        heat.contains("Fewest outputs at the stops beyond 5 cm"),
        "the title"
    );
    run("err", &[]);
    let by_err = d.read("err/tune.csv");
    let (err_rows, ecol) = table(&by_err);
    assert!(by_err.contains("stop_err_vs_best_mm"));
    assert!(d
        .read("err/heatmap_readings.svg")
        .contains("Best mean stop error (mm)"));
    let key = |r: &Vec<&str>, c: &dyn Fn(&str) -> usize| {
        [
            c("beta_mm"),
            c("hover_anchor"),
            c("stop_err_mean_mm"),
            c("stop_within_pct"),
        ]
        .map(|i| r[i].to_string())
    };
    let mut a: Vec<_> = rows.iter().map(|r| key(r, &col)).collect();
    let mut b: Vec<_> = err_rows.iter().map(|r| key(r, &ecol)).collect();
    a.sort();
    b.sort();
    assert_eq!(a, b, "the same settings, the same figures");
}

#[test]
fn tune_compares_the_two_betas_flight_by_flight_at_the_best_setting() {
    let d = Scratch::new("tune-beta");
    let tune = |trials: &str, betas: &str, out: &str| {
        let out = d.s(out);
        let mut args = vec![
            "tune",
            "--trials",
            trials,
            "--beta-mm",
            betas,
            "--out",
            &out,
        ];
        args.extend(ONE_READING);
        let o = scfuse(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        stdout(&o)
    };
    let text = tune("3", "30,60", "t");
    let best = |b: &str| number_between(&text, &format!("best at β = {b} mm: "), ' ');
    let line = text
        .lines()
        .find(|l| l.starts_with("β = 30 against 60 mm at the best setting's other values"))
        .unwrap_or_else(|| panic!("the comparison in {text}"));
    // Only β varies: the two settings compared are the two best, and every flight has the
    // same hover windows, so the mean of the differences is the difference of the means.
    let diff = number_between(line, "less that at 60 mm): ", ' ');
    assert!((diff - (best("30") - best("60"))).abs() < 0.02, "{line}");
    assert!(
        line.contains(" ± ") && line.contains(" of 3 flights: "),
        "{line}"
    );
    assert!(line.ends_with("(paired t-test, 95 %)"), "{line}");
    // Every setting against rank 1 on the same flights, in tune.csv and said in a line.
    let csv = d.read("t/tune.csv");
    let (rows, col) = self::table(&csv);
    assert!(rows[0][col("stop_err_vs_best_mm")].is_empty(), "{csv}");
    let num = |r: &[&str], c: &str| -> f64 { r[col(c)].parse().unwrap_or_else(|_| panic!("{c}")) };
    for r in &rows[1..] {
        let expected = num(r, "stop_err_mean_mm") - num(&rows[0], "stop_err_mean_mm");
        assert!(
            (num(r, "stop_err_vs_best_mm") - expected).abs() < 0.003,
            "{r:?}"
        );
        assert!(
            ["yes", "no"].contains(&r[col("stop_err_vs_best_told_apart")]),
            "{r:?}"
        );
    }
    assert!(
        text.contains(&format!(
            "of the other {} settings are not told apart from rank 1 over these 3 flights",
            rows.len() - 1
        )),
        "{text}"
    );
    // Its figure: a point per flight, and the legend's.
    let svg = d.read("t/beta_flights.svg");
    assert_eq!(svg.matches("<circle").count(), 3 + 1, "beta_flights.svg");
    assert!(d.path("t/beta_flights.png").exists());
    // One β: nothing to compare.
    let text = tune("1", "30", "one");
    assert!(!text.contains(" against "), "{text}");
    assert!(!d.path("one/beta_flights.svg").exists());
}

#[test]
fn tune_ranks_a_grid_deterministically_on_simulation_and_on_logs() {
    let d = Scratch::new("tune");
    let grid = [
        "--alpha-mm",
        "5,10",
        "--beta-mm",
        "30,60",
        "--k1",
        "50,100",
        "--noise-order",
        "paper",
        "--rate-scale",
        "1,1000",
        "--trials",
        "1",
    ];
    let mut a = vec!["tune", "--out"];
    let par = d.s("par");
    a.push(&par);
    a.extend(grid);
    let o = scfuse(&a);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("best at β = 30 mm") && stdout(&o).contains("best at β = 60 mm"));
    let mut b = vec!["tune", "--serial", "--out"];
    let ser = d.s("ser");
    b.push(&ser);
    b.extend(grid);
    let o = scfuse(&b);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = d.read("par/tune.csv");
    assert_eq!(csv, d.read("ser/tune.csv"), "parallel equals serial");
    let (rows, col) = table(&csv);
    assert_eq!(rows.len(), 2 * 2 * 2 * 2);
    let errs: Vec<f64> = rows
        .iter()
        .map(|r| r[col("stop_err_mean_mm")].parse().expect("stop error"))
        .collect();
    assert!(
        errs.windows(2).all(|w| w[0] <= w[1]),
        "ranked best first: {errs:?}"
    );
    for f in [
        "heatmap_alpha_k1_beta30",
        "heatmap_alpha_k1_beta60",
        "heatmap_readings",
    ] {
        for ext in ["svg", "png"] {
            assert!(d.path(&format!("par/{f}.{ext}")).exists(), "{f}.{ext}");
        }
    }
    // On a recording with truth.
    let o = scfuse(&["simulate", "--seed", "8", "--out", &d.s("rec")]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = tune_in(
        &d,
        "rec",
        &[
            &ONE_READING[..],
            &[
                "--k-sig",
                "3,5",
                "--hover-anchor",
                "false,true",
                "--gate-k",
                "0,5",
                "--out",
                &d.s("logs"),
            ],
        ]
        .concat(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("on the recording"));
    let csv = d.read("logs/tune.csv");
    let (rows, col) = table(&csv);
    assert_eq!(
        rows.len(),
        2 * 2 * 2 * 2,
        "β 30, 60 × k_sig 3, 5 × hover anchor off, on × gate off, 5"
    );
    // k_sig reaches the filter, hover_anchor the output and gate_k the filter's input: at
    // each β the settings of one score differently for each value of the other.
    let err_gated = |beta: &str, k_sig: &str, anchor: &str, gate: &str| -> f64 {
        let r = rows
            .iter()
            .find(|r| {
                r[col("beta_mm")] == beta
                    && r[col("k_sig")] == k_sig
                    && r[col("hover_anchor")] == anchor
                    && r[col("gate_k")] == gate
            })
            .expect("the row");
        r[col("stop_err_mean_mm")].parse().expect("stop error")
    };
    let err = |beta: &str, k_sig: &str, anchor: &str| err_gated(beta, k_sig, anchor, "0");
    for beta in ["30", "60"] {
        assert_ne!(err(beta, "3", "false"), err_gated(beta, "3", "false", "5"));
    }
    for beta in ["30", "60"] {
        for anchor in ["false", "true"] {
            assert_ne!(err(beta, "3", anchor), err(beta, "5", anchor), "β {beta}");
        }
        for k_sig in ["3", "5"] {
            let (off, on) = (err(beta, k_sig, "false"), err(beta, k_sig, "true"));
            assert!(
                on < off,
                "β {beta}, k_sig {k_sig}: anchored {on}, SPEC {off}"
            );
        }
    }
    // The share of the hovers' outputs within 5 cm: a percentage, higher anchored.
    let within = |beta: &str, anchor: &str| -> f64 {
        let r = rows
            .iter()
            .find(|r| {
                r[col("beta_mm")] == beta
                    && r[col("k_sig")] == "3"
                    && r[col("hover_anchor")] == anchor
                    && r[col("gate_k")] == "0"
            })
            .expect("the row");
        r[col("stop_within_pct")].parse().expect("share")
    };
    for beta in ["30", "60"] {
        let (off, on) = (within(beta, "false"), within(beta, "true"));
        assert!(0.0 < off && off < on && on <= 100.0, "β {beta}: {off} {on}");
    }
}

/// Two simulated flights with their truth, as recordings in the folders `a` and `b` of `d`.
fn two_recordings(d: &Scratch) {
    for (dir, seed) in [("a", "8"), ("b", "9")] {
        let o = scfuse(&["simulate", "--seed", seed, "--out", &d.s(dir)]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
}

#[test]
fn tune_scores_several_recordings_together() {
    let d = Scratch::new("tune-recordings");
    two_recordings(&d);
    let tune = |recordings: &[&str], out: &str| -> (String, Vec<f64>) {
        let mut args = vec!["tune", "--out"];
        let out_dir = d.s(out);
        args.push(&out_dir);
        let dirs: Vec<String> = recordings.iter().map(|r| d.s(r)).collect();
        for r in &dirs {
            args.extend(["--recording", r]);
        }
        args.extend(ONE_READING);
        args.extend(["--beta-mm", "30"]);
        let o = scfuse(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let csv = d.read(&format!("{out}/tune.csv"));
        let (rows, col) = table(&csv);
        assert_eq!(rows.len(), 1);
        let v = ["stop_err_mean_mm", "rmse_path_mm", "trials"]
            .map(|c| rows[0][col(c)].parse::<f64>().expect(c))
            .to_vec();
        (stdout(&o), v)
    };
    let (_, a) = tune(&["a"], "oa");
    let (_, b) = tune(&["b"], "ob");
    let (said, both) = tune(&["a", "b"], "oab");
    assert!(said.contains("on 2 recordings"), "{said}");
    assert_eq!((a[2], b[2], both[2]), (1.0, 1.0, 2.0), "flights scored");
    assert_ne!(a[0], b[0], "two different flights");
    // The path RMSE is the mean of the flights', the stop error pooled over their stops.
    assert!(
        (both[1] - (a[1] + b[1]) / 2.0).abs() <= 0.0011,
        "{a:?} {b:?} {both:?}"
    );
    assert!(a[0].min(b[0]) < both[0] && both[0] < a[0].max(b[0]));
    // A recording's log without its plan is refused, not ignored for a simulation, and so
    // is an option of the simulated trials given with recordings.
    let refused = |args: &[&str], named: &str| {
        let o = scfuse(args);
        let e = stderr(&o);
        assert!(!o.status.success() && e.contains(named), "{e}");
    };
    let (u, a, no) = (d.s("a/uwb.csv"), d.s("a"), d.s("no"));
    refused(&["tune", "--uwb", &u, "--out", &no], "--plan");
    refused(
        &["tune", "--recording", &a, "--trials", "5", "--out", &no],
        "--trials",
    );
}

/// On a flight that visits three places three times, `compare` tests each row against the
/// first over the places: its standard error is the larger of the plain one and the
/// cluster-robust one over the places, from the stop errors `eval` gives for each method.
#[test]
fn compare_counts_the_visits_of_one_place_as_one() {
    let d = Scratch::new("compare-laps");
    let scenario = d.write(
        "laps.toml",
        "[flight]\nstops = [[1000.0, 0.0], [2000.0, 0.0], [2000.0, 1000.0], [1000.0, 0.0], \
         [2000.0, 0.0], [2000.0, 1000.0], [1000.0, 0.0], [2000.0, 0.0], [2000.0, 1000.0]]\n",
    );
    let o = scfuse(&[
        "simulate",
        "--scenario",
        &scenario,
        "--seed",
        "3",
        "--out",
        &d.s("f"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (plan, uwb, vo, truth) = (
        d.s("f/plan.csv"),
        d.s("f/uwb.csv"),
        d.s("f/vo.csv"),
        d.s("f/truth.csv"),
    );
    let out = d.s("compare.csv");
    let o = scfuse(&[
        "compare", "--plan", &plan, "--uwb", &uwb, "--vo", &vo, "--truth", &truth, "--out", &out,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The table says over how many places it tests: the three, not the nine stops.
    assert!(
        stdout(&o).contains("a paired t-test at 95 % over 3 places tells it"),
        "{}",
        stdout(&o)
    );
    let csv = d.read("compare.csv");
    let (rows, col) = table(&csv);
    // Each stop's error as eval gives it, for the first row (self-corrective at 30 mm) and
    // for the raw UWB.
    let per_stop = |method: &str| -> Vec<f64> {
        let (fused, stops) = (
            d.s(&format!("{method}.csv")),
            d.s(&format!("{method}-stops.csv")),
        );
        let o = fuse_in(
            &d,
            "f",
            &["--method", method, "--out", &fused, "--stops", &stops],
        );
        assert!(o.status.success(), "{}", stderr(&o));
        let o = scfuse(&["eval", "--plan", &plan, "--truth", &truth, &fused, "--json"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let j: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("json");
        j["stops"]
            .as_array()
            .expect("stops")
            .iter()
            .map(|s| s["stop_err_mm"].as_f64().expect("a stop error"))
            .collect()
    };
    let (first, raw) = (per_stop("self-corrective"), per_stop("uwb"));
    assert_eq!((first.len(), raw.len()), (9, 9));
    let d_mm: Vec<f64> = raw.iter().zip(&first).map(|(a, b)| a - b).collect();
    let n = d_mm.len() as f64;
    let mean = d_mm.iter().sum::<f64>() / n;
    let plain = (d_mm.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt();
    let sums: Vec<f64> = (0..3)
        .map(|place| d_mm.iter().skip(place).step_by(3).map(|x| x - mean).sum())
        .collect();
    let clustered = (sums.iter().map(|s| s * s).sum::<f64>() / (n * n) * 3.0 / 2.0).sqrt();
    assert!(
        (plain - clustered).abs() > 0.01,
        "the places matter here: {plain} {clustered}"
    );
    let r = rows
        .iter()
        .find(|r| r[col("method")] == "uwb")
        .unwrap_or_else(|| panic!("uwb in {csv}"));
    let num = |c: &str| -> f64 { r[col(c)].parse().unwrap_or_else(|_| panic!("{c}: {r:?}")) };
    assert!(
        (num("stop_err_vs_first_mm") - mean).abs() < 0.002,
        "{r:?}: {mean}"
    );
    let se = plain.max(clustered);
    assert!(
        (num("stop_err_vs_first_se_mm") - se).abs() < 0.002,
        "{r:?}: {se}"
    );
    // Two degrees of freedom: Student's 4.303, not the 2.306 of nine independent stops.
    let told = if mean.abs() > 4.303 * se { "yes" } else { "no" };
    assert_eq!(r[col("stop_err_vs_first_told_apart")], told, "{r:?}");
}

#[test]
fn compare_puts_every_method_side_by_side_as_fuse_and_eval_score_it() {
    let d = Scratch::new("compare");
    two_recordings(&d);
    let (a, b) = (d.s("a"), d.s("b"));
    let compare = |recordings: &[&str], out: &str| -> (String, String) {
        let mut args = vec!["compare", "--out"];
        let csv = d.s(out);
        args.push(&csv);
        for r in recordings {
            args.extend(["--recording", r]);
        }
        let o = scfuse(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        (stdout(&o), d.read(out))
    };
    let (said, csv) = compare(&[&a, &b], "both.csv");
    assert!(said.contains("every method on 2 recordings"), "{said}");
    // A truth on a clock of its own, 3 s behind the logs: said before any score, of the
    // recording it is in only.
    let late = d.s("late");
    std::fs::create_dir_all(&late).expect("dir");
    for f in ["plan.csv", "uwb.csv", "vo.csv"] {
        std::fs::copy(d.path(&format!("a/{f}")), d.path(&format!("late/{f}"))).expect("copy");
    }
    let truth = crate::util::times_moved(&d.read("a/truth.csv"), 3.0, f64::INFINITY);
    d.write("late/truth.csv", &truth);
    let o = scfuse(&["compare", "--recording", &a, "--recording", &late]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    let lagged: Vec<&str> = e
        .lines()
        .filter(|l| l.contains("ahead of the truth"))
        .collect();
    assert_eq!(lagged.len(), 1, "{e}");
    assert!(
        lagged[0].contains(&format!("the recording {late}: the UWB log runs 3.0")),
        "{e}"
    );
    assert!(!stderr(&scfuse(&["compare", "--recording", &a])).contains("of the truth"));
    // With `--out -`, standard output holds the CSV alone and the table goes to stderr.
    let o = scfuse(&[
        "compare",
        "--out",
        "-",
        "--recording",
        &a,
        "--recording",
        &b,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stdout(&o), csv, "the CSV alone on standard output");
    assert!(stderr(&o).contains(&said), "{}", stderr(&o));
    let (rows, col) = table(&csv);
    // Self-corrective and hybrid at β = 30, 60; the five baselines; self-corrective
    // hover-anchored at both β.
    assert_eq!(rows.len(), 2 + 2 + 5 + 2);
    let mut methods: Vec<&str> = rows.iter().map(|r| r[col("method")]).collect();
    methods.dedup();
    assert_eq!(
        methods,
        [
            "self-corrective",
            "hybrid",
            "fusion-avg",
            "fusion-direct",
            "vo",
            "uwb",
            "ctra-uwb",
            "self-corrective"
        ]
    );
    assert!(rows.iter().all(|r| r[col("recordings")] == "2"));
    let value = |rows: &[Vec<&str>], method: &str, reading: &str, beta: &str, c: &str| -> f64 {
        rows.iter()
            .find(|r| {
                r[col("method")] == method
                    && r[col("reading")] == reading
                    && r[col("beta_mm")] == beta
            })
            .unwrap_or_else(|| panic!("no row {method} {reading} {beta}"))[col(c)]
        .parse()
        .expect(c)
    };
    // β and the hover anchor reach the runs.
    let stop = |reading: &str, beta: &str| {
        value(&rows, "self-corrective", reading, beta, "stop_err_mean_mm")
    };
    assert_ne!(stop("configured", "30"), stop("configured", "60"));
    assert!(stop("hover-anchored", "30") < stop("configured", "30"));
    // Nearer at the stops, within 5 cm of them more often.
    let within = |reading: &str| value(&rows, "self-corrective", reading, "30", "stop_within_pct");
    assert!(
        within("configured") < within("hover-anchored") && within("hover-anchored") <= 100.0,
        "{csv}"
    );
    // Each row against the first, stop by stop over both recordings: every method is
    // scored at the same hover windows, so where every window has outputs the mean of the
    // differences is the difference of the means (the CSV keeps 3 decimals).
    assert!(rows[0][col("stop_err_vs_first_mm")].is_empty(), "{csv}");
    let first = stop("configured", "30");
    for r in &rows[1..] {
        let num = |c: &str| -> f64 { r[col(c)].parse().unwrap_or_else(|_| panic!("{c}: {r:?}")) };
        assert!(
            (num("stop_err_vs_first_mm") - (num("stop_err_mean_mm") - first)).abs() < 0.003,
            "{r:?}"
        );
        assert!(num("stop_err_vs_first_se_mm") > 0.0, "{r:?}");
        assert!(
            ["yes", "no"].contains(&r[col("stop_err_vs_first_told_apart")]),
            "{r:?}"
        );
    }
    // The VO alone, far off in the worst case, is told apart.
    let apart = |method: &str, reading: &str, beta: &str| {
        rows.iter()
            .find(|r| {
                r[col("method")] == method
                    && r[col("reading")] == reading
                    && r[col("beta_mm")] == beta
            })
            .map(|r| r[col("stop_err_vs_first_told_apart")])
    };
    assert_eq!(apart("vo", "configured", ""), Some("yes"), "{csv}");
    // Self-corrective at SPEC's settings scores as `tune` scores the same point.
    let out = d.s("tune");
    let mut args = vec!["tune", "--out", &out, "--recording", &a, "--recording", &b];
    args.extend(ONE_READING);
    args.extend(["--beta-mm", "30"]);
    let o = scfuse(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let tuned = d.read("tune/tune.csv");
    let (t, tcol) = table(&tuned);
    let sc = value(
        &rows,
        "self-corrective",
        "configured",
        "30",
        "stop_err_mean_mm",
    );
    assert_eq!(
        sc,
        t[0][tcol("stop_err_mean_mm")].parse::<f64>().expect("tune")
    );
    // One recording's baseline row is what `fuse` then `eval` give.
    let (_, one) = compare(&[&a], "a.csv");
    let (rows_a, _) = table(&one);
    let fused = d.s("ctra.csv");
    let plan = d.s("a/plan.csv");
    let o = scfuse(&[
        "fuse",
        "--method",
        "ctra-uwb",
        "--plan",
        &plan,
        "--uwb",
        &d.s("a/uwb.csv"),
        "--vo",
        &d.s("a/vo.csv"),
        "--out",
        &fused,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = scfuse(&[
        "eval",
        "--plan",
        &plan,
        "--truth",
        &d.s("a/truth.csv"),
        &fused,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for key in [
        "stop_err_mean_mm",
        "rmse_path_mm",
        "rmse_truth_mm",
        "stop_within_pct",
        "lag_to_truth_s",
    ] {
        let (ours, evaluated) = (
            value(&rows_a, "ctra-uwb", "configured", "", key),
            eval_value(&stdout(&o), key),
        );
        assert!(
            (ours - evaluated).abs() <= 0.006,
            "{key}: {ours} against eval's {evaluated}"
        );
    }
    // A configuration that anchors already gets no second set of anchored rows.
    let anchoring = d.write("anchor.toml", "[correction]\nhover_anchor = true\n");
    let out = d.s("anchored.csv");
    let o = scfuse(&[
        "compare",
        "--recording",
        &a,
        "--config",
        &anchoring,
        "--out",
        &out,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let anchored_csv = d.read("anchored.csv");
    let (rows_anchored, _) = table(&anchored_csv);
    assert_eq!(rows_anchored.len(), 2 + 2 + 5);
    assert_eq!(
        value(
            &rows_anchored,
            "self-corrective",
            "configured",
            "30",
            "stop_err_mean_mm"
        ),
        value(
            &rows_a,
            "self-corrective",
            "hover-anchored",
            "30",
            "stop_err_mean_mm"
        )
    );
    // Figures of the first recording.
    let figs = d.s("figs");
    let o = scfuse(&[
        "compare",
        "--recording",
        &a,
        "--recording",
        &b,
        "--figures",
        &figs,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains(&format!("figures of the recording {a}")),
        "{}",
        stderr(&o)
    );
    for f in ["compare_paths", "compare_error"] {
        let png = std::fs::read(d.path(&format!("figs/{f}.png"))).expect("png");
        assert!(png.starts_with(b"\x89PNG") && png.len() > 10_000, "{f}.png");
        let svg = d.read(&format!("figs/{f}.svg"));
        assert!(svg.contains("<svg") && svg.contains("<polyline"), "{f}.svg");
    }
    // With them a self-contained report: the table, one row per method as the CSV has
    // it, and both figures inline.
    let html = d.read("figs/report.html");
    assert_eq!(html.matches("<svg").count(), 2, "two figures inline");
    for f in ["compare_paths", "compare_error"] {
        assert!(html.contains(&format!("<figure id=\"{f}\">")), "{f}");
    }
    assert_eq!(
        html.matches("<tr><td>").count(),
        rows.len(),
        "one row per method"
    );
    assert!(
        html.contains("<th>Δ stop err vs row 1</th>"),
        "the paired columns"
    );
    // It names the command that makes its table again (the HTML escapes nothing here).
    assert!(
        html.contains(&format!(
            "Command: scfuse compare --recording {a} --recording {b} --beta-mm 30,60."
        )),
        "the report's command"
    );
    for external in ["<link", "<script", "src=\"http", "href=\"http", "@import"] {
        assert!(!html.contains(external), "{external} in the report");
    }
    // Its table never overwrites a recording.
    let uwb = d.read("a/uwb.csv");
    let o = scfuse(&["compare", "--recording", &a, "--out", &d.s("a/uwb.csv")]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("is also a recording's file"),
        "{}",
        stderr(&o)
    );
    assert_eq!(d.read("a/uwb.csv"), uwb);
    // Without a recording there is nothing to compare on.
    let o = scfuse(&["compare"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--recording"), "{}", stderr(&o));
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    scfuse_core::metrics::mean_sd(v).expect("values")
}

/// `demo`'s `per_stop.csv` pools into `table.csv`'s stop mean and standard deviation, its
/// `trials.csv` averages into the table's path RMSE and restarts, and the trials' paired
/// differences give the printed β comparison (`stdout`) its mean and standard error.
fn the_trial_files_hold_what_the_tables_are_made_of(
    d: &Scratch,
    dir: &str,
    table_csv: &str,
    stdout: &str,
) {
    let (rows, col) = table(table_csv);
    let per_stop = d.read(&format!("{dir}/per_stop.csv"));
    let (stops, scol) = table(&per_stop);
    let trials_text = d.read(&format!("{dir}/trials.csv"));
    let (trials, tcol) = table(&trials_text);
    let num = |v: &str| -> f64 { v.parse().unwrap_or_else(|_| panic!("number {v:?}")) };
    for r in &rows {
        let (m, case, beta, reading) = (
            r[col("method")],
            r[col("case")],
            r[col("beta_mm")],
            r[col("reading")],
        );
        let of = |x: &[&str], c: &dyn Fn(&str) -> usize| {
            x[c("method")] == m
                && (case == "average" || x[c("case")] == case)
                && x[c("beta_mm")] == beta
                && x[c("reading")] == reading
        };
        let errs: Vec<f64> = stops
            .iter()
            .filter(|s| of(s, &scol))
            .map(|s| num(s[scol("stop_err_mm")]))
            .collect();
        let row_trials: Vec<&Vec<&str>> = trials.iter().filter(|t| of(t, &tcol)).collect();
        let cases = if case == "average" { 2 } else { 1 };
        assert_eq!(row_trials.len(), 2 * cases, "{m} {case} {beta} {reading}");
        let hovered: usize = row_trials
            .iter()
            .map(|t| num(t[tcol("hovered_stops")]) as usize)
            .sum();
        assert!(hovered >= 16 * row_trials.len(), "{m} {case}: {hovered}");
        assert_eq!(errs.len(), hovered, "{m} {case} {beta} {reading}");
        let (mean, sd) = mean_sd(&errs);
        let near = |a: f64, b: &str, what: &str| {
            assert!(
                (a - num(b)).abs() < 0.002,
                "{m} {case} {beta} {reading} {what}: {a} from the trials, {b} in the table"
            );
        };
        near(mean, r[col("stop_err_mean_mm")], "stop error mean");
        near(sd, r[col("stop_err_sd_mm")], "stop error sd");
        let over_trials = |c: &str| {
            row_trials.iter().map(|t| num(t[tcol(c)])).sum::<f64>() / row_trials.len() as f64
        };
        near(
            over_trials("rmse_path_mm"),
            r[col("rmse_path_mm")],
            "path RMSE",
        );
        near(over_trials("restarts"), r[col("restarts")], "restarts");
        // The share within 5 cm at the stops is a percentage, the mean of the trials'.
        let within = num(r[col("stop_within_pct")]);
        assert!((0.0..=100.0).contains(&within), "{m} {case}: {within}");
        near(
            over_trials("stop_within_pct"),
            r[col("stop_within_pct")],
            "share within 5 cm",
        );
    }
    // The β comparison, from the trials' own means.
    for (rule, reading) in [("SPEC", "paper"), ("hover-anchored", "hover-anchored")] {
        for case in ["worst", "best"] {
            let at = |beta: &str| -> Vec<f64> {
                let mut v: Vec<(usize, f64)> = trials
                    .iter()
                    .filter(|t| {
                        t[tcol("method")] == "self-corrective"
                            && t[tcol("case")] == case
                            && t[tcol("beta_mm")] == beta
                            && t[tcol("reading")] == reading
                    })
                    .map(|t| {
                        (
                            num(t[tcol("trial")]) as usize,
                            num(t[tcol("stop_err_mean_mm")]),
                        )
                    })
                    .collect();
                v.sort_by_key(|x| x.0);
                v.into_iter().map(|x| x.1).collect()
            };
            let diffs: Vec<f64> = at("30").iter().zip(at("60")).map(|(a, b)| a - b).collect();
            assert_eq!(diffs.len(), 2);
            let (mean, sd) = mean_sd(&diffs);
            let line = stdout
                .lines()
                .find(|l| l.starts_with(&format!("| {case} | {rule} | ")))
                .unwrap_or_else(|| panic!("the β comparison's {case} {rule} row"));
            let cells: Vec<&str> = line.split('|').map(str::trim).collect();
            assert!((mean - num(cells[3])).abs() < 0.006, "{line}: {mean}");
            let se = sd / (diffs.len() as f64).sqrt();
            assert!((se - num(cells[4])).abs() < 0.006, "{line}: {se}");
        }
    }
}

/// The rows of a CSV and the index of a header column.
fn table(csv: &str) -> (Vec<Vec<&str>>, impl Fn(&str) -> usize + '_) {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let rows = lines.map(|l| l.split(',').collect()).collect();
    let col = move |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("no column {name}"))
    };
    (rows, col)
}
