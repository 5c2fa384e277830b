//! The README's figures of `fuse` and `eval` runs its prose gives (rather than a shell
//! block), held to what those runs print.

use crate::docs::{logged, read, readme_says, table_under};
use crate::real_data::{labyrinth, uwb_only};
use crate::util::{eval_text, fuse_and_eval, ok, repo, scfuse, stdout, Logs, Scratch};

/// `fused` with every time moved by `by` seconds (the README's `awk` line: the first
/// column, `%.6f`), written to `out`.
fn shifted(fused: &str, by: f64, out: &str) {
    let mut text = String::new();
    for (i, line) in std::fs::read_to_string(fused)
        .expect("fused")
        .lines()
        .enumerate()
    {
        match (i, line.split_once(',')) {
            (0, _) | (_, None) => text.push_str(line),
            (_, Some((t, rest))) => {
                let t: f64 = t.parse().expect("a time");
                text.push_str(&format!("{:.6},{rest}", t + by));
            }
        }
        text.push('\n');
    }
    std::fs::write(out, text).expect("write");
}

/// The 12-minute flight of `examples/lab-12min.toml`, simulated into the folder `f` of `d`.
fn twelve_minutes(d: &Scratch) {
    ok(scfuse(&[
        "simulate",
        "--scenario",
        &repo("examples/lab-12min.toml"),
        "--out",
        &d.s("f"),
    ]));
}

/// "The output's lag": `eval`'s `lag_to_truth_s` and `rmse_truth_mm` for every method on
/// the 12-minute flight, and the filtered outputs' error moved earlier by their lag; the
/// filtered UWB's stop error before and after; the warning for an output moved 2 s later;
/// and the lags of the labyrinth log's raw and filtered fixes.
#[test]
fn the_readme_figures_of_the_outputs_lag_are_what_eval_prints() {
    let d = Scratch::new("readme-lag");
    let f = |name: &str| d.s(&format!("f/{name}"));
    twelve_minutes(&d);
    let (plan, uwb, vo, truth) = (f("plan.csv"), f("uwb.csv"), f("vo.csv"), f("truth.csv"));
    let logs = Logs {
        plan: &plan,
        uwb: &uwb,
        vo: &vo,
        truth: &truth,
    };
    let eval = |fused: &str| {
        let o = scfuse(&["eval", "--plan", &plan, "--truth", &truth, fused]);
        let text = stdout(&o);
        (text, ok(o))
    };
    let readme = read("README.md");
    let table = table_under(
        &readme,
        "| method | lag_to_truth_s | rmse_truth_mm | shifted by its lag |",
    );
    let mut stops = Vec::new();
    for line in &table {
        let m = line.split('`').nth(1).expect("a method");
        let out = f(&format!("out-{m}.csv"));
        let text = fuse_and_eval(&logs, m, &out);
        let lag = eval_text(&text, "lag_to_truth_s");
        let moved = match m {
            "ctra-uwb" | "self-corrective" => {
                let to = f(&format!("shifted-{m}.csv"));
                shifted(&out, -lag.parse::<f64>().expect("a lag"), &to);
                let (moved, _) = eval(&to);
                if m == "ctra-uwb" {
                    stops = [&text, &moved]
                        .map(|t| eval_text(t, "stop_err_mean_mm").to_string())
                        .to_vec();
                }
                eval_text(&moved, "rmse_truth_mm").to_string()
            }
            _ => String::new(),
        };
        let want = format!(
            "| `{m}` | {lag} ± {} | {} | {moved} |",
            eval_text(&text, "lag_to_truth_se_s"),
            eval_text(&text, "rmse_truth_mm")
        );
        assert_eq!(line.replace("| |", "|  |"), want.replace("| |", "|  |"));
        logged(line);
        if m == "self-corrective" {
            let late = f("late.csv");
            shifted(&out, 2.0, &late);
            let (_, said) = eval(&late);
            let warning = said
                .lines()
                .find_map(|l| l.strip_prefix("scfuse: warning: "))
                .unwrap_or_else(|| panic!("no warning: {said}"));
            let (head, rest) = warning.split_once(" (").expect("its explanation");
            let (_, rest) = rest.split_once("), ").expect("its end");
            let tail = rest.split_once('?').expect("its question").0;
            readme_says(&[format!("`{head} (…), {tail}?`")]);
        }
    }
    assert_eq!(table.len(), 6, "every method but hybrid");
    readme_says(&[format!(
        "its stop error only moves from {} to {} mm",
        stops[0], stops[1]
    )]);

    // The labyrinth's raw and filtered fixes, as its block fuses them.
    let lab = Scratch::new("readme-lag-labyrinth");
    labyrinth(&lab);
    let lab_plan = uwb_only(&lab);
    let (uwb, vo, truth) = (lab.s("uwb.csv"), lab.s("vo.csv"), lab.s("truth.csv"));
    let logs = Logs {
        plan: &lab_plan,
        uwb: &uwb,
        vo: &vo,
        truth: &truth,
    };
    let lags: Vec<String> = ["uwb", "ctra-uwb"]
        .iter()
        .map(|m| {
            let text = fuse_and_eval(&logs, m, &lab.s(&format!("fused-{m}.csv")));
            format!(
                "{} ± {}",
                eval_text(&text, "lag_to_truth_s"),
                eval_text(&text, "lag_to_truth_se_s")
            )
        })
        .collect();
    readme_says(&[format!(
        "the raw fixes lag by {} s and the filtered ones by {} s",
        lags[0], lags[1]
    )]);
}

/// The figure after `label` in the line of `printed` that begins with `line` (`0.99` of
/// `covered 0.99 of`), as printed.
fn figure_after<'t>(printed: &'t str, line: &str, label: &str) -> &'t str {
    printed
        .lines()
        .filter(|l| l.starts_with(line))
        .find_map(|l| l.split_once(label))
        .and_then(|(_, rest)| rest.split([' ', ',', ')']).next())
        .unwrap_or_else(|| panic!("no {line:?} … {label:?} in:\n{printed}"))
}

/// `scfuse inspect ARGS`: what it prints, standard output and error.
fn inspect(args: &[&str]) -> String {
    let mut all = vec!["inspect"];
    all.extend_from_slice(args);
    let o = scfuse(&all);
    format!("{}{}", stdout(&o), ok(o))
}

/// "Before fusing: `scfuse inspect`": each of the labyrinth's sensors held to the motion
/// capture (the truth given as the other log), and the VO's lengths on the 12-minute
/// flight, against the UWB's and the plan's, as they are and with the VO 0.8 of its size.
#[test]
fn the_readme_figures_of_inspect_against_the_truth_and_the_plan_are_what_it_prints() {
    let lab = Scratch::new("readme-inspect-lab");
    labyrinth(&lab);
    ok(scfuse(&[
        "import",
        "odometry",
        &repo("tests/data/tuc-labyrinth/Indoor_UWB_Input.txt"),
        "--out",
        &lab.s("odo.csv"),
    ]));
    let (uwb, odo, truth) = (lab.s("uwb.csv"), lab.s("odo.csv"), lab.s("truth.csv"));
    let delay = inspect(&["--uwb", &uwb, "--vo", &truth]);
    let covered = |printed: &str, at: &str| {
        (
            figure_after(printed, at, "covered ").to_string(),
            figure_after(printed, at, "10th percentile ").to_string(),
        )
    };
    let odo_scale = covered(&inspect(&["--uwb", &truth, "--vo", &odo]), "vo scale:");
    let uwb_scale = figure_after(
        &inspect(&["--uwb", &truth, "--vo", &uwb]),
        "vo scale:",
        "covered ",
    )
    .to_string();
    let behind = delay
        .lines()
        .find_map(|l| l.strip_prefix("delay: the UWB looks "))
        .and_then(|l| l.split(" s behind").next())
        .unwrap_or_else(|| panic!("no delay in:\n{delay}"));
    readme_says(&[
        format!("the UWB reads {behind} s behind, no firmer"),
        format!(
            "the odometry covers {} of the truth's distance (10th percentile {}) and the UWB \
             fixes (`--uwb lab/truth.csv --vo lab/uwb.csv`) {uwb_scale} of it",
            odo_scale.0, odo_scale.1
        ),
    ]);

    let d = Scratch::new("readme-inspect-12min");
    twelve_minutes(&d);
    let (uwb, vo, plan) = (d.s("f/uwb.csv"), d.s("f/vo.csv"), d.s("f/plan.csv"));
    let printed = inspect(&["--uwb", &uwb, "--vo", &vo, "--plan", &plan]);
    let against_uwb = covered(&printed, "vo scale:");
    let against_plan = covered(&printed, "vo scale against the plan:");
    let hops = figure_after(&printed, "vo scale against the plan:", "over ");
    // The VO 0.8 of its size: the README's "multiplied by 0.8".
    let logs = scfuse_core::io::read_vo("vo.csv", &d.read("f/vo.csv")).expect("vo");
    let small: Vec<_> = logs
        .samples
        .iter()
        .map(|v| scfuse_core::VoSample {
            p_vo_mm: v.p_vo_mm * 0.8,
            ..*v
        })
        .collect();
    let small_vo = d.write(
        "f/vo-small.csv",
        &scfuse_core::io::write_vo(&small, logs.has_reset),
    );
    let printed = inspect(&["--uwb", &uwb, "--vo", &small_vo, "--plan", &plan]);
    let small_uwb = figure_after(&printed, "vo scale:", "covered ");
    let small_plan = figure_after(&printed, "vo scale against the plan:", "covered ");
    assert!(
        printed.contains("so the VO misreads distances"),
        "{printed}"
    );
    readme_says(&[format!(
        "finds the VO covering {} of the UWB's distance, 10th percentile {}, and {} of the \
         plan's over {hops} hops, 10th percentile {}: the hops past surface X, where the \
         simulated VO reads 0.85 of its lengths. With the VO's positions multiplied by 0.8, \
         {small_uwb} and {small_plan}, and the warning says that the VO misreads.",
        against_uwb.0, against_uwb.1, against_plan.0, against_plan.1
    )]);
}
