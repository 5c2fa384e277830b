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

/// "The output's lag": `eval`'s `lag_to_truth_s` and `rmse_truth_mm` for every method on
/// the 12-minute flight, and the filtered outputs' error moved earlier by their lag; the
/// filtered UWB's stop error before and after; the warning for an output moved 2 s later;
/// and the lags of the labyrinth log's raw and filtered fixes.
#[test]
fn the_readme_figures_of_the_outputs_lag_are_what_eval_prints() {
    let d = Scratch::new("readme-lag");
    let f = |name: &str| d.s(&format!("f/{name}"));
    ok(scfuse(&[
        "simulate",
        "--scenario",
        &repo("examples/lab-12min.toml"),
        "--out",
        &d.s("f"),
    ]));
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
