//! The README's figures of the `fuse`, `eval`, `inspect` and `compare` runs its prose gives
//! (rather than a shell block), held to what those runs print.

use crate::docs::{logged, read, readme_says, table_under};
use crate::readme_text::{architecture_says, extent, range, round_text};
use crate::real_data::{labyrinth, labyrinth_with_odometry, uwb_only};
use crate::util::{eval_text, fuse_and_eval, ok, repo, scfuse, stdout, Logs, Scratch};

/// `fused` with every time moved by `by` seconds (the README's `awk` line: the first
/// column, `%.6f`), written to `out`.
fn shifted(fused: &str, by: f64, out: &str) {
    rewrite(fused, out, |l| l[0] = format!("{:.6}", num(l, 0) + by));
}

/// `--plan`, `--uwb` and `--vo` with the logs `simulate` wrote into the folder `dir` of `d`.
fn the_logs(d: &Scratch, dir: &str) -> Vec<String> {
    ["plan", "uwb", "vo"]
        .iter()
        .flat_map(|k| [format!("--{k}"), d.s(&format!("{dir}/{k}.csv"))])
        .collect()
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
    // Per method: its lag as eval prints it (with its standard error), its RMSE against the
    // truth and, for the filtered ones, that RMSE with the output moved earlier by its lag.
    let mut read = std::collections::BTreeMap::new();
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
        read.insert(
            m.to_string(),
            (
                format!("{lag} ± {}", eval_text(&text, "lag_to_truth_se_s")),
                eval_text(&text, "rmse_truth_mm").to_string(),
                moved.clone(),
            ),
        );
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
    // ARCHITECTURE.md's item 12 reads the same runs, to a tenth of a millimetre.
    let tenth = |v: &str| format!("{:.1}", v.parse::<f64>().expect("mm"));
    let (uwb, ctra, sc) = (&read["uwb"], &read["ctra-uwb"], &read["self-corrective"]);
    let sc_lag = sc.0.split(" ± ").next().expect("a lag");
    architecture_says(&[
        format!(
            "the raw UWB lags by {} s and the CTRA-filtered UWB by {} s",
            uwb.0, ctra.0
        ),
        format!("Self-corrective lags by {sc_lag} s"),
        format!(
            "takes its truth RMSE from {} to {} mm, a third of its squared error, but its stop \
             error only from {} to {} mm",
            tenth(&ctra.1),
            tenth(&ctra.2),
            tenth(&stops[0]),
            tenth(&stops[1])
        ),
        format!(
            "the filtered fixes lag by {} s and the raw ones by {} s",
            lags[1], lags[0]
        ),
    ]);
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
    let (_, odo) = labyrinth_with_odometry(&lab);
    let (uwb, truth) = (lab.s("uwb.csv"), lab.s("truth.csv"));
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
    // The log without the spike of "Gross fixes": its delay and frame fit.
    let delay = printed
        .lines()
        .find_map(|l| l.strip_prefix("delay: the UWB looks "))
        .and_then(|l| l.split(" s behind").next())
        .unwrap_or_else(|| panic!("no delay in:\n{printed}"));
    let residual = figure_after(&printed, "vo frame:", "mm, ");
    readme_says(&[format!(
        "as on the log without the fix ({delay} s, {residual} mm)"
    )]);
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

/// `from` with `edit` applied to the fields of each data line (the header kept), written
/// to `to`: the README's `awk` lines.
fn rewrite(from: &str, to: &str, edit: impl Fn(&mut Vec<String>)) {
    let mut text = String::new();
    for (i, line) in std::fs::read_to_string(from)
        .expect("a log")
        .lines()
        .enumerate()
    {
        if i == 0 {
            text.push_str(line);
        } else {
            let mut fields: Vec<String> = line.split(',').map(str::to_string).collect();
            edit(&mut fields);
            text.push_str(&fields.join(","));
        }
        text.push('\n');
    }
    std::fs::write(to, text).expect("write");
}

/// A field of a CSV line, as a number.
fn num(fields: &[String], i: usize) -> f64 {
    fields[i].parse().expect("a number")
}

/// The `scfuse: warning: ` lines of `said` that contain `needle`, without their prefix.
fn warnings<'t>(said: &'t str, needle: &str) -> Vec<&'t str> {
    said.lines()
        .filter_map(|l| l.strip_prefix("scfuse: warning: "))
        .filter(|l| l.contains(needle))
        .collect()
}

/// The three spreads `inspect` prints (`spread about the mean (RMS): UWB …, VO …, plan …`).
fn spreads(printed: &str) -> Vec<String> {
    let line = printed
        .lines()
        .find_map(|l| l.strip_prefix("spread about the mean (RMS): "))
        .unwrap_or_else(|| panic!("no spreads in:\n{printed}"));
    line.split(" (")
        .next()
        .expect("the spreads")
        .split(", ")
        .map(|s| {
            s.split(' ')
                .nth(1)
                .unwrap_or_else(|| panic!("{s}"))
                .to_string()
        })
        .collect()
}

/// "Two time bases, or metres" and "Logs given for each other": the spreads `inspect`
/// prints for the labyrinth and for five simulated flights, the warnings of `fuse` on the
/// 12-minute flight with its UWB in metres and with its two logs swapped, and the UWB's
/// noise `inspect` reads in metres.
#[test]
fn the_readme_figures_of_lengths_in_another_unit_and_of_swapped_logs_are_what_scfuse_says() {
    let lab = Scratch::new("readme-units-lab");
    let (plan, odo) = labyrinth_with_odometry(&lab);
    let fit = lab.write("fit.toml", "[correction]\nvo_frame = \"estimate\"\n");
    let s = spreads(&inspect(&[
        "--uwb",
        &lab.s("uwb.csv"),
        "--vo",
        &odo,
        "--plan",
        &plan,
        "--config",
        &fit,
    ]));
    let ratio = |s: &[String]| {
        let v: Vec<f64> = s.iter().map(|x| x.parse().expect("mm")).collect();
        let (lo, hi) = extent(&v);
        hi / lo
    };
    let d = Scratch::new("readme-units");
    let simulated = (1..=5)
        .map(|seed| {
            let dir = format!("s{seed}");
            ok(scfuse(&[
                "simulate",
                "--seed",
                &seed.to_string(),
                "--out",
                &d.s(&dir),
            ]));
            let f = |name: &str| d.s(&format!("{dir}/{name}"));
            ratio(&spreads(&inspect(&[
                "--uwb",
                &f("uwb.csv"),
                "--vo",
                &f("vo.csv"),
                "--plan",
                &f("plan.csv"),
            ])))
        })
        .fold(0.0, f64::max);
    readme_says(&[format!(
        "the largest ratio is {:.1}, the labyrinth's plan of two hovers against its UWB track \
         (its `inspect` command in \"Before fusing\" below: UWB {} mm, odometry {} mm, plan {} \
         mm); on the simulated flights of `simulate --seed 1` to `--seed 5` they are within \
         {simulated:.2} of each other.",
        ratio(&s),
        s[0],
        s[1],
        s[2]
    )]);

    twelve_minutes(&d);
    let f = |name: &str| d.s(&format!("f/{name}"));
    let metres = f("uwb-m.csv");
    rewrite(&f("uwb.csv"), &metres, |l| {
        for i in [1, 2] {
            l[i] = format!("{:.6}", num(l, i) / 1000.0);
        }
    });
    let fused = |uwb: &str, vo: &str, out: &str| {
        ok(scfuse(&[
            "fuse",
            "--plan",
            &f("plan.csv"),
            "--uwb",
            uwb,
            "--vo",
            vo,
            "--out",
            &f(out),
        ]))
    };
    let said = fused(&metres, &f("vo.csv"), "m.csv");
    let against_plan = warnings(&said, "the UWB's positions spread");
    let against_vo = warnings(&said, "the VO's positions spread");
    assert_eq!((against_plan.len(), against_vo.len()), (1, 1), "{said}");
    let head = against_plan[0].split(" (").next().expect("a warning");
    // "the VO's positions spread 850.4 mm RMS about their mean and the UWB's 0.9 mm, 974
    // times apart"
    let words: Vec<&str> = against_vo[0].split(' ').collect();
    let at = words
        .iter()
        .position(|w| *w == "times")
        .expect("times apart");
    readme_says(&[
        format!("`warning: {head} (…)`"),
        format!(
            "and the same against the VO's {} mm, {} times.",
            words[words.iter().position(|w| *w == "spread").expect("spread") + 1],
            words[at - 1]
        ),
    ]);
    let noise = inspect(&["--uwb", &metres, "--vo", &f("vo.csv")]);
    let sigma = figure_after(&noise, "uwb noise:", "σ ≈ ");
    readme_says(&[format!("reads `uwb noise: σ ≈ {sigma} mm`")]);
    let said = fused(&f("vo.csv"), &f("uwb.csv"), "swapped.csv");
    let swapped = warnings(&said, "noisier than the UWB's");
    assert_eq!(swapped.len(), 1, "{said}");
    let (head, rest) = swapped[0].split_once(", each against").expect("its σ");
    let question = rest.rsplit_once(": ").expect("its question").1;
    readme_says(&[format!("`warning: {head}, …): {question}`")]);
}

/// "Aligning time and frames": `"auto"` on the labyrinth (`lab/fit.toml` with
/// `uwb_delay_s = "auto"`) warns that its estimate is loose; on the 12-minute flight with
/// its UWB 0.2 s late it is tight and says nothing.
#[test]
fn the_readme_figures_of_a_loose_auto_delay_are_what_fuse_says() {
    let lab = Scratch::new("readme-auto-lab");
    let said = fuse_labyrinth(
        &lab,
        "[correction]\nvo_frame = \"estimate\"\n[time]\nuwb_delay_s = \"auto\"\n",
        &[],
    );
    let loose = warnings(&said, "is loose");
    assert_eq!(loose.len(), 1, "{said}");
    let (head, _) = loose[0].split_once(" (a noisy").expect("its causes");
    readme_says(&[format!("`{head} (…)`")]);

    let d = Scratch::new("readme-auto-late");
    twelve_minutes(&d);
    let f = |name: &str| d.s(&format!("f/{name}"));
    rewrite(&f("uwb.csv"), &f("uwb-late.csv"), |l| {
        l[0] = format!("{:.6}", num(l, 0) + 0.2);
    });
    let auto = d.write("auto.toml", "[time]\nuwb_delay_s = \"auto\"\n");
    let said = ok(scfuse(&[
        "fuse",
        "--plan",
        &f("plan.csv"),
        "--uwb",
        &f("uwb-late.csv"),
        "--vo",
        &f("vo.csv"),
        "--config",
        &auto,
        "--out",
        &f("late.csv"),
    ]));
    assert!(warnings(&said, "delay").is_empty(), "{said}");
    let read = said
        .lines()
        .find_map(|l| l.strip_prefix("scfuse: note: UWB delay estimated at "))
        .and_then(|l| l.split(" s (").next())
        .unwrap_or_else(|| panic!("no delay note: {said}"));
    readme_says(&[format!(
        "the 12-minute flight 0.2 s late reads {read} s and says nothing"
    )]);
}

/// A figure of a warning, as printed: the word after `label` (`80.6` of `to 80.6 mm`).
fn word_after<'t>(text: &'t str, label: &str) -> &'t str {
    text.split_once(label)
        .and_then(|(_, rest)| rest.split([' ', ':', ',']).next())
        .unwrap_or_else(|| panic!("no {label:?} in {text}"))
}

/// "A UWB noisier than β": what `fuse --config examples/beta-noise.toml` says of β on the
/// worst case of seed 1 (where it rose and where it ended), how far β ends on five
/// flights of each case, and that without the option no flight of the laboratory (seeds 1
/// to 10, both cases) is told that β is below the UWB's noise.
#[test]
fn the_readme_figures_of_the_beta_noise_floor_are_what_fuse_says() {
    let d = Scratch::new("readme-beta-noise");
    let config = repo("examples/beta-noise.toml");
    let (mut ends, mut sigmas, mut told) = (Vec::new(), Vec::new(), 0);
    for case in ["best", "worst"] {
        for seed in 1..=10 {
            let dir = format!("{case}{seed}");
            ok(scfuse(&[
                "simulate",
                "--case",
                case,
                "--seed",
                &seed.to_string(),
                "--out",
                &d.s(&dir),
            ]));
            let f = |name: &str| d.s(&format!("{dir}/{name}"));
            let (plan, uwb, vo) = (f("plan.csv"), f("uwb.csv"), f("vo.csv"));
            let fuse = |extra: &[&str]| {
                let mut args = vec!["fuse", "--plan", &plan, "--uwb", &uwb, "--vo", &vo];
                args.extend_from_slice(extra);
                ok(scfuse(&args))
            };
            told += warnings(
                &fuse(&["--out", &f("spec.csv")]),
                "below the filtered UWB's noise",
            )
            .len();
            if seed > 5 {
                continue;
            }
            let said = fuse(&["--config", &config, "--out", &f("floor.csv")]);
            let ended = warnings(&said, "beta ended at");
            assert_eq!(ended.len(), 1, "{case} {seed}: {said}");
            ends.push(
                word_after(ended[0], "beta ended at ")
                    .parse::<f64>()
                    .expect("mm"),
            );
            sigmas.push(word_after(ended[0], "σ ≈ ").parse::<f64>().expect("mm"));
            if case == "worst" && seed == 1 {
                let raised = warnings(&said, "beta raised from");
                assert_eq!(raised.len(), 1, "{said}");
                let at = word_after(raised[0], "at ");
                let from = word_after(raised[0], "raised from ");
                let to = word_after(raised[0], " to ");
                readme_says(&[
                    format!(
                        "says `beta raised from {from} to {to} mm …` at {at} s, in the first hover"
                    ),
                    format!(
                        "`beta ended at {} mm … σ ≈ {} mm per axis over the last {} hovers`",
                        word_after(ended[0], "beta ended at "),
                        word_after(ended[0], "σ ≈ "),
                        word_after(ended[0], "over the last ")
                    ),
                ]);
            }
        }
    }
    assert_eq!(told, 0, "no flight of the laboratory is told");
    readme_says(&[
        "in none of 20 flights of the paper's laboratory (`simulate --case best|worst --seed 1` \
         to `10`)"
            .to_string(),
        format!(
            "where β, ending at {} mm (`simulate --case best|worst --seed 1` to `5`, then `fuse \
             --config examples/beta-noise.toml`: σ ≈ {} mm)",
            range(&ends, 0),
            range(&sigmas, 0)
        ),
    ]);
}

/// "Every method at once": `compare` on the 12-minute flight of six laps, its paired
/// comparison with row 1 counting places, not visits: the standard errors of the raw
/// UWB's row and of the hover anchor's at β = 30 mm, over the plan's places.
#[test]
fn the_readme_figures_of_compare_by_places_are_what_it_prints() {
    let d = Scratch::new("readme-compare-places");
    twelve_minutes(&d);
    let f = |name: &str| d.s(&format!("f/{name}"));
    let mut args = vec!["compare".to_string()];
    args.extend(the_logs(&d, "f"));
    args.extend(["--truth".to_string(), f("truth.csv")]);
    let o = scfuse(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let printed = stdout(&o);
    ok(o);
    let se = |method: &str, reading: &str, beta: &str| -> String {
        let row: Vec<&str> = printed
            .lines()
            .map(|l| {
                l.trim_matches('|')
                    .split('|')
                    .map(str::trim)
                    .collect::<Vec<_>>()
            })
            .find(|c| c.len() > 15 && c[0] == method && c[1] == reading && c[2] == beta)
            .unwrap_or_else(|| panic!("no row {method} {reading} {beta} in:\n{printed}"));
        round_text(row[15], 2)
    };
    let plan = scfuse_core::io::read_plan("plan.csv", &d.read("f/plan.csv")).expect("plan");
    let places = word_after(&printed, "at 95 % over ");
    readme_says(&[format!(
        "the raw UWB's standard error against row 1 is {} mm over its {} places, and the \
         hover anchor's {} at β = 30 mm, where the {} stops taken one by one",
        se("uwb", "configured", ""),
        places,
        se("self-corrective", "hover-anchored", "30"),
        plan.len()
    )]);
}

/// "Corrections from the anchor": why the anchor's corrections need
/// `correction.uwb_lost_vo_after_s`. On the worst case of seed 24 with a 10 s UWB outage
/// from an arrival, stop 9's error with the anchor's corrections alone, with SPEC's
/// corrections under the anchor, and with both options of `examples/beyond-spec.toml`.
#[test]
fn the_readme_figures_of_the_anchors_corrections_in_an_outage_are_what_eval_prints() {
    let d = Scratch::new("readme-outage-24");
    ok(scfuse(&[
        "simulate",
        "--fault",
        "uwb-outage-stop-10s",
        "--seed",
        "24",
        "--out",
        &d.s("o"),
    ]));
    let f = |name: &str| d.s(&format!("o/{name}"));
    let stop9 = |config: &str| -> f64 {
        let (out, stops) = (f(&format!("f-{config}.csv")), f(&format!("s-{config}.csv")));
        let mut args = vec![
            "fuse".to_string(),
            "--config".to_string(),
            repo(&format!("examples/{config}.toml")),
        ];
        args.extend(the_logs(&d, "o"));
        args.extend([
            "--out".to_string(),
            out.clone(),
            "--stops".to_string(),
            stops.clone(),
        ]);
        ok(scfuse(&args.iter().map(String::as_str).collect::<Vec<_>>()));
        let o = scfuse(&[
            "eval",
            "--plan",
            &f("plan.csv"),
            "--truth",
            &f("truth.csv"),
            &out,
            "--stops",
            &stops,
        ]);
        let printed = stdout(&o);
        ok(o);
        printed
            .lines()
            .find_map(|l| l.strip_prefix("| 9 | "))
            .and_then(|rest| rest.split(' ').next())
            .and_then(|e| e.parse().ok())
            .unwrap_or_else(|| panic!("no stop 9 in:\n{printed}"))
    };
    let (corrects, spec, beyond) = (
        stop9("hover-anchor-corrects"),
        stop9("hover-anchor"),
        stop9("beyond-spec"),
    );
    readme_says(&[format!(
        "stop 9 errs by {corrects:.0} mm, against {spec:.0} mm with SPEC's corrections \
         (`examples/hover-anchor.toml`) and {beyond:.0} mm with `examples/beyond-spec.toml`"
    )]);
}

/// `fuse` on the labyrinth as the README's block prepares it ([`labyrinth_with_odometry`]),
/// with the configuration `config` (`fit.toml`) and the `extra` arguments, into
/// `fused.csv` of `d`; what it said.
fn fuse_labyrinth(d: &Scratch, config: &str, extra: &[&str]) -> String {
    let (plan, odo) = labyrinth_with_odometry(d);
    let (cfg, uwb, out) = (
        d.write("fit.toml", config),
        d.s("uwb.csv"),
        d.s("fused.csv"),
    );
    let mut args = vec![
        "fuse", "--plan", &plan, "--uwb", &uwb, "--vo", &odo, "--config", &cfg, "--out", &out,
    ];
    args.extend(extra);
    ok(scfuse(&args))
}

/// A `stop` event: index, estimate (none for a missed stop), source, points.
type StopEvent = (u64, Option<scfuse_core::P2>, String, u64);

/// The stops of a self-corrective run on the labyrinth with `config` in `d`: each `stop`
/// event of its `--events` file, in order.
fn labyrinth_stops(d: &Scratch, config: &str) -> Vec<StopEvent> {
    fuse_labyrinth(d, config, &["--events", &d.s("events.ndjson")]);
    (d.read("events.ndjson").lines())
        .map(|l| serde_json::from_str::<serde_json::Value>(l).expect("an event"))
        .filter(|e| e["event"] == "stop")
        .map(|e| {
            let n = |k: &str| e[k].as_u64().unwrap_or_else(|| panic!("{k} in {e}"));
            let (x, y) = (e["x_mm"].as_f64(), e["y_mm"].as_f64());
            let at = x.zip(y).map(|(x, y)| scfuse_core::p2(x, y));
            let source = e["source"].as_str().expect("source").to_string();
            (n("index"), at, source, n("n_points"))
        })
        .collect()
}

/// "Your own logs", both sensors: the labyrinth's two stops as self-corrective's events
/// give them, with the odometry placed by a frame fit (`lab/fit.toml`), and with SPEC's
/// fixed §5 windows as well.
#[test]
fn the_readme_figures_of_the_labyrinths_stops_are_what_fuse_reports() {
    let fit = "[correction]\nvo_frame = \"estimate\"\n";
    let d = Scratch::new("readme-labyrinth-stops");
    let stops = labyrinth_stops(&d, fit);
    let plan: Vec<scfuse_core::P2> = (d.read("hovers.csv").lines().skip(1))
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().expect("mm")).collect();
            scfuse_core::p2(v[0], v[1])
        })
        .collect();
    assert_eq!(plan.len(), 2, "the truth's two hovers");
    let off = |s: &StopEvent| (s.1.expect("an estimate") - plan[s.0 as usize]).norm();
    let kinds =
        |s: &[StopEvent]| -> Vec<(u64, String)> { s.iter().map(|e| (e.0, e.2.clone())).collect() };
    let want = |a: &str, b: &str| vec![(0, a.to_string()), (1, b.to_string())];
    assert_eq!(kinds(&stops), want("density", "vo"), "{stops:?}");
    let fixed = Scratch::new("readme-labyrinth-stops-fixed");
    let spec = labyrinth_stops(&fixed, &format!("{fit}[time]\nrate_adaptive = false\n"));
    assert_eq!(kinds(&spec), want("density", "missed"), "{spec:?}");
    readme_says(&[
        format!(
            "stop 0 gets an estimate {:.0} mm from its planned point, from {} filtered \
             fixes, and stop 1 one from the hovering odometry, {:.2} m off",
            off(&stops[0]),
            stops[0].3,
            off(&stops[1]) / 1000.0
        ),
        format!(
            "stop 0 came from {} fixes {:.0} mm off and stop 1 was missed",
            spec[0].3,
            off(&spec[0])
        ),
    ]);
}
