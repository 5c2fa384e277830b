//! The README's figures of `demo` run another way than the default (a stress scenario,
//! another configuration, more trials), held to what those runs print. The default run's
//! tables are held in `docs`.

use crate::docs::{default_demo, readme_says, table_rows};
use crate::readme_text::{architecture_says, extent, round_text};
use crate::util::{demo, noise_axes, ok, repo, scfuse, uwb_noise_line, Scratch};

/// The cells of the row of `table` (its data rows) whose first cells are `first`, each
/// without the paper's value in brackets.
fn row<'t>(table: &[&'t str], first: &[&str]) -> Vec<&'t str> {
    table
        .iter()
        .map(|r| {
            r.trim_matches('|')
                .split('|')
                .map(|c| c.trim().split(" (").next().unwrap_or_default())
                .collect::<Vec<_>>()
        })
        .find(|cells| cells.len() >= first.len() && cells[..first.len()] == *first)
        .unwrap_or_else(|| panic!("no row {first:?} in {table:#?}"))
}

/// "Sparse UWB": the 7 Hz table's figures after the rule, and the 10 Hz sentence's.
/// The figures before it stand here as commit `a7a8ea7` prints them (the README's `git
/// worktree` command; checked in session 40).
#[test]
fn the_readme_figures_of_the_sparse_uwb_demos_are_what_demo_prints() {
    let d = Scratch::new("readme-sparse");
    let at7 = demo(
        &d,
        "7hz",
        &[
            "--scenario",
            &repo("examples/stress/uwb-7hz.toml"),
            "--trials",
            "10",
            "--no-faults",
        ],
    );
    let t = &table_rows(&at7)[0];
    // (method, case, β) and the stop error and path RMSE before the rule.
    let rows = [
        (["CTRA-filtered Pozyx", "average", "–"], "62.40", "50.61"),
        (["Self-corrective", "worst", "30"], "65.38", "54.47"),
        (["Self-corrective", "worst", "60"], "62.27", "53.57"),
        (["Self-corrective", "best", "30"], "66.10", "53.16"),
        (["Self-corrective", "best", "60"], "62.02", "52.48"),
    ];
    let said: Vec<String> = rows
        .iter()
        .map(|(first, stop, path)| {
            let label = match first {
                [m, "average", _] => m.to_string(),
                [_, case, beta] => format!("self-corrective, {case}, β = {beta} mm"),
            };
            let r = row(t, first);
            format!("| {label} | {stop} → {} | {path} → {} |", r[3], r[5])
        })
        .collect();
    readme_says(&said);

    let at10 = demo(
        &d,
        "10hz",
        &[
            "--scenario",
            &repo("examples/stress/uwb-10hz.toml"),
            "--trials",
            "10",
            "--no-faults",
        ],
    );
    let t = &table_rows(&at10)[0];
    let pctra = row(t, &["CTRA-filtered Pozyx", "average", "–"]);
    // Self-corrective's stop errors before the rule, by (case, β).
    let before = [
        ("worst", "30", 46.93),
        ("worst", "60", 41.62),
        ("best", "30", 42.62),
        ("best", "60", 33.88),
    ];
    let moves: Vec<f64> = before
        .iter()
        .map(|(case, beta, was)| {
            let now: f64 = row(t, &["Self-corrective", case, beta])[3]
                .parse()
                .expect("a figure");
            now - was
        })
        .collect();
    let (lo, hi) = moves
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &m| {
            (a.min(m), b.max(m))
        });
    let signed = |v: f64| {
        let t = format!("{:.1}", v.abs());
        if v < 0.0 {
            format!("−{t}")
        } else {
            format!("+{t}")
        }
    };
    readme_says(&[format!(
        "moves the filtered UWB from 44.59 to {} mm at the stops and from 35.97 to {} mm \
             along the path, and self-corrective's stops by {} to {} mm (best case, β = 60 \
             mm: 33.88 → {}).",
        pctra[3],
        pctra[5],
        signed(lo),
        signed(hi),
        row(t, &["Self-corrective", "best", "60"])[3],
    )]);
}

/// "Beyond the paper: hover anchoring": the table of SPEC's rows against the anchored ones
/// (`demo --config examples/hover-anchor.toml` against `demo`), the fault matrix's stops,
/// and the worth of leaving gross fixes out (`hover_anchor_reject_k = 0`).
#[test]
fn the_readme_figures_of_the_hover_anchor_demos_are_what_demo_prints() {
    let d = Scratch::new("readme-anchor");
    let spec = default_demo();
    let anchored = demo(
        &d,
        "anchored",
        &["--config", &repo("examples/hover-anchor.toml")],
    );
    let kept = d.write(
        "kept.toml",
        "[correction]\nhover_anchor = true\nhover_anchor_reject_k = 0\n",
    );
    let all_kept = demo(&d, "kept", &["--config", &kept]);
    let (s, a) = (&table_rows(spec)[0], &table_rows(&anchored)[0]);
    let mut said: Vec<String> = [
        ("Self-corrective", "worst", "30"),
        ("Self-corrective", "worst", "60"),
        ("Self-corrective", "best", "30"),
        ("Self-corrective", "best", "60"),
        ("Self-corrective, closed loop", "worst", "30"),
    ]
    .iter()
    .map(|&(m, case, beta)| {
        let (r, q) = (row(s, &[m, case, beta]), row(a, &[m, case, beta]));
        format!(
            "| {m} | {case} | {beta} | {} → **{}** | {} → {} | {} → {} |",
            r[3], q[3], r[4], q[4], r[5], q[5]
        )
    })
    .collect();
    // The fault matrix: the stop error of the run without a fault, and at the stops the
    // fault reaches for the NLOS burst and the 10 s outage at a stop.
    let (fs, fa, fk) = (
        &table_rows(spec)[2],
        &table_rows(&anchored)[2],
        &table_rows(&all_kept)[2],
    );
    let stops = |t: &[&str], fault: &str, col: usize| round_text(row(t, &[fault])[col], 1);
    said.push(format!(
        "Every row of its fault matrix improves too: {} → {} mm at the stops without a fault, \
         {} → {} mm at the stops of an NLOS burst, {} → {} mm after a 10 s UWB outage at a \
         stop.",
        stops(fs, "none", 4),
        stops(fa, "none", 4),
        stops(fs, "nlos-burst", 5),
        stops(fa, "nlos-burst", 5),
        stops(fs, "uwb-outage-stop-10s", 5),
        stops(fa, "uwb-outage-stop-10s", 5),
    ));
    let figure = |t: &[&str]| -> f64 { row(t, &["none"])[4].parse().expect("a figure") };
    let (without, with, every) = (figure(fs), figure(fa), figure(fk));
    said.push(format!(
        "Leaving gross fixes out is worth {} mm of the {} without a fault ({} mm with every \
         fix kept",
        round_text(&format!("{:.2}", every - with), 1),
        round_text(&format!("{:.2}", without - with), 1),
        round_text(row(fk, &["none"])[4], 1),
    ));
    readme_says(&said);
    // ARCHITECTURE.md, "What the reproduction found", item 8: the default demo's
    // hover-anchored rows at β = 30 mm.
    let anchored_at_30 = |case: &str| {
        round_text(
            row(s, &["Self-corrective, hover-anchored", case, "30"])[3],
            1,
        )
    };
    architecture_says(&[format!(
        "with the early rule below, {} and {} mm",
        anchored_at_30("worst"),
        anchored_at_30("best")
    )]);
}

/// "Results beside the paper's Table 1": the β comparison over 30 trials, and the other
/// reading of Q and R (`examples/rate-scale-1000.toml`).
#[test]
fn the_readme_figures_of_30_trials_and_of_rates_in_m_per_s_are_what_demo_prints() {
    let d = Scratch::new("readme-trials");
    let thirty = demo(&d, "thirty", &["--trials", "30", "--no-faults"]);
    let b = &table_rows(&thirty)[1];
    // (difference, its standard error, trials better at 30 mm, the reading).
    let pair = |case: &str, rule: &str| {
        let r = row(b, &[case, rule]);
        (r[2], r[3], r[4].split('/').next().unwrap_or_default(), r[5])
    };
    let (w, bst) = (pair("worst", "SPEC"), pair("best", "SPEC"));
    let (wa, ba) = (
        pair("worst", "hover-anchored"),
        pair("best", "hover-anchored"),
    );
    let rates = demo(
        &d,
        "rates",
        &[
            "--config",
            &repo("examples/rate-scale-1000.toml"),
            "--no-faults",
        ],
    );
    let pctra = |printed: &str| {
        let t = &table_rows(printed)[0];
        round_text(row(t, &["CTRA-filtered Pozyx", "average", "–"])[3], 1)
    };
    // The most β moves the anchored stops, in the README's one decimal.
    let most = [wa.0, ba.0]
        .iter()
        .map(|d| d.trim_start_matches(['+', '-']))
        .max_by(|x, y| {
            x.parse::<f64>()
                .expect("mm")
                .total_cmp(&y.parse().expect("mm"))
        })
        .map(|d| round_text(d, 1))
        .expect("two rows");
    // The anchored rows' readings in the README's short form.
    let short = |reading: &str| match reading {
        "β = 60 mm is better" => "60 mm better".to_string(),
        other => other.to_string(),
    };
    readme_says(&[
        format!(
            "SPEC's rule gives worst {} ± {} mm (better at 30 mm in {} of 30 trials; {}) and \
             best {} ± {} mm ({} of 30; {}); with the hover anchor (below) β moves the stops by \
             {most} mm or less, {} ± {} ({}) and {} ± {} ({}).",
            w.0,
            w.1,
            w.2,
            w.3,
            bst.0,
            bst.1,
            bst.2,
            bst.3,
            wa.0,
            wa.1,
            short(wa.3),
            ba.0,
            ba.1,
            short(ba.3)
        ),
        format!(
            "(filtered UWB {} mm at the stops instead of {}: not better in this testbed)",
            pctra(&rates),
            pctra(default_demo())
        ),
    ]);
    // ARCHITECTURE.md's item 13 quotes the same trials.
    architecture_says(&[
        format!("and over 30 {} ± {} mm", w.0, w.1),
        format!("60 mm is better ({} ± {} mm over 30)", bst.0, bst.1),
    ]);
}

/// The largest worst error of a fault matrix (its "worst err mm" column).
fn worst_of_matrix(matrix: &[&str]) -> f64 {
    matrix
        .iter()
        .map(|r| row(&[r], &[])[7].parse::<f64>().expect("mm"))
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The largest change between two runs of a Table 1 figure in one of the columns `cols`,
/// over the rows `keep` selects by method.
fn largest_move(a: &[&str], b: &[&str], keep: impl Fn(&str) -> bool, cols: &[usize]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| {
            let (x, y) = (row(&[x], &[]), row(&[y], &[]));
            assert_eq!(x[..3], y[..3], "the two runs' rows in the same order");
            let kept = keep(x[0]);
            cols.iter()
                .filter(move |_| kept)
                .filter_map(move |&c| {
                    let (u, v) = (x[c].parse::<f64>().ok()?, y[c].parse::<f64>().ok()?);
                    Some((u - v).abs())
                })
                .collect::<Vec<_>>()
        })
        .fold(0.0, f64::max)
}

/// Table 1's columns of a stop error, and of every figure in mm (the stop error, its
/// standard deviation, the path RMSE, the detection error).
const STOP_ERR: &[usize] = &[3];
const IN_MM: &[usize] = &[3, 4, 5, 6];

/// "Sensor faults" and "Beyond the paper: hover anchoring": the fault matrix with the
/// options beyond SPEC (`examples/uwb-lost-vo.toml`, `robust.toml`, `beyond-spec.toml`).
#[test]
fn the_readme_figures_of_the_fault_options_are_what_demo_prints() {
    let d = Scratch::new("readme-faults");
    let spec = table_rows(default_demo());
    let run = |name: &str| {
        demo(
            &d,
            name,
            &["--config", &repo(&format!("examples/{name}.toml"))],
        )
    };
    let (lost, robust, beyond) = (run("uwb-lost-vo"), run("robust"), run("beyond-spec"));
    let (lost, robust, beyond) = (table_rows(&lost), table_rows(&robust), table_rows(&beyond));
    let at = |t: &[&str], fault: &str, col: usize| row(t, &[fault])[col].to_string();
    let one = |t: &[&str], fault: &str, col: usize| round_text(row(t, &[fault])[col], 1);
    let paper = |m: &str| !m.contains("closed loop");
    let whole = |t: &[&str], fault: &str, col: usize| {
        format!("{:.0}", at(t, fault, col).parse::<f64>().expect("mm"))
    };
    let seg = "uwb-outage-segment-10s";
    architecture_says(&[format!(
        "a 10 s UWB outage from a departure gives {} mm mean stop error at the two stops it \
         reaches and a worst instantaneous error of {} mm (`scfuse demo`, 10 trials); with \
         `uwb_lost_vo_after_s = 1.0` (`examples/uwb-lost-vo.toml`) the same fault gives {} mm \
         and {} mm",
        one(&spec[2], seg, 5),
        whole(&spec[2], seg, 7),
        one(&lost[2], seg, 5),
        whole(&lost[2], seg, 7)
    )]);
    readme_says(&[
        format!(
            "brings the 10 s outages to {} and {} mm at the stops they reach and the worst \
             error back to {} mm",
            at(&lost[2], "uwb-outage-segment-10s", 5),
            at(&lost[2], "uwb-outage-stop-10s", 5),
            at(&lost[2], "uwb-outage-stop-10s", 7),
        ),
        format!(
            "keeps every fault's worst error at or below {:.1} mm (the NLOS burst), with \
             vo-freeze at {} mm; the figures in mm of the Table 1 rows of the paper's reading \
             move by at most {:.2} mm (their stop errors by {:.2}), and the closed-loop rows' \
             stop errors by up to {:.1} mm.",
            worst_of_matrix(&robust[2]),
            at(&robust[2], "vo-freeze", 7),
            largest_move(&spec[0], &robust[0], paper, IN_MM),
            largest_move(&spec[0], &robust[0], paper, STOP_ERR),
            largest_move(
                &spec[0],
                &robust[0],
                |m| m.contains("closed loop"),
                STOP_ERR
            ),
        ),
        format!(
            "no fault of the matrix exceeds {:.1} mm worst (SPEC's defaults: {:.1} mm), and \
             the stops a 10 s UWB outage reaches are at {} mm (from a departure) and {} mm \
             (at a stop) instead of {} and {} mm.",
            worst_of_matrix(&beyond[2]),
            worst_of_matrix(&spec[2]),
            one(&beyond[2], "uwb-outage-segment-10s", 5),
            one(&beyond[2], "uwb-outage-stop-10s", 5),
            one(&spec[2], "uwb-outage-segment-10s", 5),
            one(&spec[2], "uwb-outage-stop-10s", 5),
        ),
    ]);
    // The largest is the NLOS burst's, as the README says.
    assert_eq!(
        row(&robust[2], &["nlos-burst"])[7],
        format!("{:.1}", worst_of_matrix(&robust[2]))
    );
    // Without the options: the frozen UWB of a long outage, and the VO freeze's restart.
    let outage = [
        "uwb-outage-segment-5s",
        "uwb-outage-segment-10s",
        "uwb-outage-stop-10s",
    ]
    .map(|f| at(&spec[2], f, 7).parse::<f64>().expect("mm"))
    .into_iter()
    .fold(0.0, f64::max);
    readme_says(&[
        format!("while the drone flies on (worst {outage:.0} mm)"),
        format!(
            "at a stop the drone left ~500 mm behind (the {} mm worst)",
            at(&spec[2], "vo-freeze", 7)
        ),
    ]);
}

/// "A UWB noisier than β": `examples/beta-noise.toml` in the laboratory.
#[test]
fn the_readme_figures_of_beta_noise_are_what_demo_prints() {
    let d = Scratch::new("readme-beta-noise");
    let spec = table_rows(default_demo());
    let raised = demo(
        &d,
        "raised",
        &["--config", &repo("examples/beta-noise.toml")],
    );
    let raised = table_rows(&raised);
    let sc = |t: &[&str], case: &str| row(t, &["Self-corrective", case, "30"])[3].to_string();
    let anchored = largest_move(
        &spec[0],
        &raised[0],
        |m| m.ends_with("hover-anchored"),
        STOP_ERR,
    );
    readme_says(&[
        format!(
            "self-corrective at β = 30 mm goes from {} to {} mm in the best case and from {} to \
             {} mm in the worst",
            sc(&spec[0], "best"),
            sc(&raised[0], "best"),
            sc(&spec[0], "worst"),
            sc(&raised[0], "worst"),
        ),
        format!(
            "`vo-scale-loss` (the VO 12 % short on every segment) costs most: {} → {} mm",
            row(&spec[2], &["vo-scale-loss"])[4],
            row(&raised[2], &["vo-scale-loss"])[4],
        ),
        format!(
            "the hover-anchored rows move by {} mm or less",
            round_text(&format!("{anchored:.2}"), 1)
        ),
    ]);
}

/// The hover-anchored stop errors that `demo --trials TRIALS --no-faults ARGS` (into the
/// folder `name` of `d`) prints, worst then best case, β = 30 then 60 mm.
fn anchored_stops(d: &Scratch, name: &str, trials: &str, args: &[&str]) -> Vec<String> {
    let mut all = vec!["--trials", trials, "--no-faults"];
    all.extend_from_slice(args);
    let printed = demo(d, name, &all);
    let t = &table_rows(&printed)[0];
    [
        ("worst", "30"),
        ("worst", "60"),
        ("best", "30"),
        ("best", "60"),
    ]
    .iter()
    .map(|(case, beta)| row(t, &["Self-corrective, hover-anchored", case, beta])[3].to_string())
    .collect()
}

/// "A hover's extent": the hover-anchored rows of `examples/hover-anchor-speed-only.toml`
/// against the radius's, on the laboratory and with a 20 mm wobble, 5 trials.
#[test]
fn the_readme_figures_of_a_hovers_extent_are_what_demo_prints() {
    let d = Scratch::new("readme-extent");
    let speed_only = repo("examples/hover-anchor-speed-only.toml");
    let wobble = repo("examples/stress/wobble-20mm.toml");
    let cells = |name: &str, args: &[&str]| anchored_stops(&d, name, "5", args);
    let line = |label: &str, before: Vec<String>, after: Vec<String>| {
        let pairs: Vec<String> = before
            .iter()
            .zip(&after)
            .map(|(b, a)| format!("{b} → {a}"))
            .collect();
        format!("| {label} | {} |", pairs.join(", "))
    };
    readme_says(&[
        line(
            "`cargo run --release -- demo --trials 5 --no-faults`",
            cells("lab-speed", &["--config", &speed_only]),
            cells("lab-radius", &[]),
        ),
        line(
            "the same with `--scenario examples/stress/wobble-20mm.toml`",
            cells(
                "wobble-speed",
                &["--scenario", &wobble, "--config", &speed_only],
            ),
            cells("wobble-radius", &["--scenario", &wobble]),
        ),
    ]);
}

/// `demo --scenario examples/stress/uwb-7hz.toml --trials 10 --no-faults --config CONFIG`
/// into the folder `name` of `d`: what it prints.
fn at_7_hz(d: &Scratch, name: &str, config: &str) -> String {
    let seven = repo("examples/stress/uwb-7hz.toml");
    let args = [
        "--scenario",
        &seven,
        "--trials",
        "10",
        "--no-faults",
        "--config",
        config,
    ];
    demo(d, name, &args)
}

/// "Corrections from the anchor": `examples/hover-anchor.toml` against
/// `hover-anchor-corrects.toml`, over 30 trials in the laboratory (the stop errors, the
/// restarts, the 10 s outages of the fault matrix) and over 10 at 7 Hz.
#[test]
fn the_readme_figures_of_the_anchors_corrections_are_what_demo_prints() {
    let d = Scratch::new("readme-corrects");
    let (spec_rule, anchor_rule) = (
        repo("examples/hover-anchor.toml"),
        repo("examples/hover-anchor-corrects.toml"),
    );
    let lab = |name: &str, config: &str| demo(&d, name, &["--trials", "30", "--config", config]);
    let (a, c) = (lab("lab-spec", &spec_rule), lab("lab-anchor", &anchor_rule));
    let (a, c) = (table_rows(&a), table_rows(&c));
    fn sc<'t>(t: &[&'t str], case: &str, beta: &str) -> Vec<&'t str> {
        row(t, &["Self-corrective", case, beta])
    }
    let stops = |t: &[&str], fault: &str| round_text(row(t, &[fault])[5], 1);
    let mut said = vec![
        format!(
            "the self-corrective stop error falls from {} to {} mm (worst, β = 30 mm; restarts \
             {} → {} a flight) and from {} to {} mm (best, β = 30; restarts {} → {})",
            sc(&a[0], "worst", "30")[3],
            sc(&c[0], "worst", "30")[3],
            sc(&a[0], "worst", "30")[8],
            sc(&c[0], "worst", "30")[8],
            sc(&a[0], "best", "30")[3],
            sc(&c[0], "best", "30")[3],
            sc(&a[0], "best", "30")[8],
            sc(&c[0], "best", "30")[8],
        ),
        format!(
            "got worse (stops 9–10: {} → {} mm from a departure, {} → {} mm at a stop)",
            stops(&a[2], "uwb-outage-segment-10s"),
            stops(&c[2], "uwb-outage-segment-10s"),
            stops(&a[2], "uwb-outage-stop-10s"),
            stops(&c[2], "uwb-outage-stop-10s"),
        ),
    ];
    for case in ["worst", "best"] {
        let fall: f64 = sc(&a[0], case, "60")[3].parse::<f64>().expect("mm")
            - sc(&c[0], case, "60")[3].parse::<f64>().expect("mm");
        assert!(
            (0.0..=0.1).contains(&fall),
            "at β = 60 mm ({case}) the stop error falls by {fall:.2} mm, \"by 0.1 mm or nothing\""
        );
    }
    let at7 = |name: &str, config: &str| {
        table_rows(&at_7_hz(&d, name, config))[0]
            .iter()
            .map(|r| r.to_string())
            .collect::<Vec<_>>()
    };
    let (a7, c7) = (at7("7hz-spec", &spec_rule), at7("7hz-anchor", &anchor_rule));
    let (a7, c7): (Vec<&str>, Vec<&str>) = (
        a7.iter().map(String::as_str).collect(),
        c7.iter().map(String::as_str).collect(),
    );
    let pair = |case: &str, beta: &str| {
        format!("{} to {}", sc(&a7, case, beta)[3], sc(&c7, case, beta)[3])
    };
    said.push(format!(
        "it halves the restarts (worst, β = 30 mm: {} → {}) and the stop error falls from {} \
         mm (worst, β = 30), {}, {} and {} mm (best, β = 60)",
        sc(&a7, "worst", "30")[8],
        sc(&c7, "worst", "30")[8],
        pair("worst", "30"),
        pair("worst", "60"),
        pair("best", "30"),
        pair("best", "60"),
    ));
    readme_says(&said);
}

/// "Gross fixes": the gate (`examples/gate.toml`) over 30 trials against SPEC's filter: the
/// paper-reading and closed-loop self-corrective rows' stop errors fall within the range
/// the README gives, the hover-anchored rows move by less than 0.3 mm, and every fault
/// row's mean stop error falls with no worst error larger.
#[test]
fn the_readme_figures_of_the_gate_over_30_trials_are_what_demo_prints() {
    let d = Scratch::new("readme-gate");
    let plain = demo(&d, "plain", &["--trials", "30"]);
    let gated = demo(
        &d,
        "gated",
        &["--trials", "30", "--config", &repo("examples/gate.toml")],
    );
    let (plain, gated) = (table_rows(&plain), table_rows(&gated));
    let stop = |t: &[&str], method: &str, case: &str, beta: &str| -> f64 {
        row(t, &[method, case, beta])[3].parse().expect("mm")
    };
    let mut falls = Vec::new();
    for method in ["Self-corrective", "Self-corrective, closed loop"] {
        for case in ["best", "worst"] {
            for beta in ["30", "60"] {
                falls.push(
                    stop(&plain[0], method, case, beta) - stop(&gated[0], method, case, beta),
                );
            }
        }
    }
    assert!(falls.iter().all(|f| *f > 0.0), "{falls:?}");
    let anchored = largest_move(
        &plain[0],
        &gated[0],
        |m| m == "Self-corrective, hover-anchored",
        STOP_ERR,
    );
    assert!(anchored < 0.3, "the anchored rows move by {anchored:.2} mm");
    for (p, g) in plain[2].iter().zip(&gated[2]) {
        let (p, g) = (row(&[p], &[]), row(&[g], &[]));
        assert_eq!(p[0], g[0]);
        let mm = |r: &[&str], c: usize| r[c].parse::<f64>().expect("mm");
        assert!(
            mm(&g, 4) < mm(&p, 4) && mm(&g, 7) <= mm(&p, 7),
            "{}: {} → {} mm, worst {} → {}",
            p[0],
            p[4],
            g[4],
            p[7],
            g[7]
        );
    }
    let one = |v: f64| round_text(&format!("{v:.2}"), 1);
    let (lo, hi) = extent(&falls);
    readme_says(&[format!(
        "closed-loop self-corrective rows fall by {} to {} mm (worst case, β = 30 mm: {} → {} \
         mm), the hover-anchored rows move by less than 0.3 mm either way, and every fault \
         row's mean stop error falls, with no worst error larger",
        one(lo),
        one(hi),
        row(&plain[0], &["Self-corrective", "worst", "30"])[3],
        row(&gated[0], &["Self-corrective", "worst", "30"])[3],
    )]);
}

/// "The static test's threshold flips the β ranking": k_sig = 4 (`examples/k-sig-4.toml`)
/// over 30 trials, β = 30 mm ahead in the worst case and behind in the best, and what it
/// costs on the fault matrix's long UWB outages against the default's.
#[test]
fn the_readme_figures_of_k_sig_4_are_what_demo_prints() {
    let d = Scratch::new("readme-k-sig");
    let k4 = repo("examples/k-sig-4.toml");
    let thirty = demo(
        &d,
        "thirty",
        &["--trials", "30", "--no-faults", "--config", &k4],
    );
    let b = &table_rows(&thirty)[1];
    let (w, bst) = (row(b, &["worst", "SPEC"]), row(b, &["best", "SPEC"]));
    assert_eq!(w[5], "β = 30 mm is better", "{w:?}");
    assert_eq!(bst[5], "β = 60 mm is better", "{bst:?}");
    let faults = demo(&d, "faults", &["--config", &k4]);
    // The error at the two stops each fault reaches (its "stops 9–10 err mm"), k_sig = 4
    // and the default's.
    let reached =
        |printed: &str, fault: &str| row(&table_rows(printed)[2], &[fault])[5].to_string();
    let at = |fault: &str| (reached(&faults, fault), reached(default_demo(), fault));
    let (s5, s10, a10) = (
        at("uwb-outage-segment-5s"),
        at("uwb-outage-segment-10s"),
        at("uwb-outage-stop-10s"),
    );
    readme_says(&[
        format!(
            "β = 30 mm is better by {} ± {} mm, told apart (in {} of 30 trials), while in the \
             best case β = 60 mm stays better, by {} ± {} mm.",
            w[2].trim_start_matches('-'),
            w[3],
            w[4].split('/').next().unwrap_or_default(),
            bst[2].trim_start_matches('+'),
            bst[3]
        ),
        format!(
            "at {} mm, against {} mm at k_sig = 3 (the fault matrix under \"Reliability\"; 10 \
             s from a departure: {} against {}; 10 s at a stop: {} against {}).",
            round_text(&s5.0, 1),
            round_text(&s5.1, 1),
            round_text(&s10.0, 1),
            round_text(&s10.1, 1),
            round_text(&a10.0, 1),
            round_text(&a10.1, 1)
        ),
    ]);
    // ARCHITECTURE.md's item 13 quotes the worst case's difference (30 less 60 mm), and
    // its item 7 the outage.
    architecture_says(&[
        format!(
            "paper's finding in the worst case, {} ± {} mm",
            w[2].replace('-', "−"),
            w[3]
        ),
        format!(
            "(5 s from a departure: {} → {} mm)",
            round_text(&s5.1, 1),
            round_text(&s5.0, 1)
        ),
    ]);
}

/// "Corrections from the anchor": `examples/beyond-spec.toml` against the same file without
/// its `hover_anchor_corrects` line, over 30 trials: every fault row's stop error falls or
/// stays; at the two stops the faults reach, the rows the README names rise and no other;
/// and the closed-loop rows gain at the stops but lose along the path.
#[test]
fn the_readme_figures_of_beyond_spec_without_the_anchors_corrections_are_what_demo_prints() {
    let d = Scratch::new("readme-beyond");
    let beyond = repo("examples/beyond-spec.toml");
    let text = std::fs::read_to_string(&beyond).expect("beyond-spec.toml");
    let without: String = text
        .lines()
        .filter(|l| !l.starts_with("hover_anchor_corrects"))
        .map(|l| format!("{l}\n"))
        .collect();
    assert_ne!(without, text, "beyond-spec.toml sets hover_anchor_corrects");
    let without = d.write("without.toml", &without);
    let run = |name: &str, config: &str| {
        table_rows(&demo(&d, name, &["--trials", "30", "--config", config]))
            .into_iter()
            .map(|t| t.into_iter().map(str::to_string).collect::<Vec<_>>())
            .collect::<Vec<_>>()
    };
    let (w, b) = (run("with", &beyond), run("without", &without));
    fn strs(t: &[String]) -> Vec<&str> {
        t.iter().map(String::as_str).collect()
    }
    let (w_faults, b_faults) = (strs(&w[2]), strs(&b[2]));
    let mm =
        |t: &[&str], fault: &str, col: usize| -> f64 { row(t, &[fault])[col].parse().expect("mm") };
    let mut rose = Vec::new();
    for r in &b_faults {
        let fault = row(&[r], &[])[0];
        assert!(
            mm(&w_faults, fault, 4) <= mm(&b_faults, fault, 4),
            "{fault}: the stop error rose with the anchor's corrections"
        );
        if mm(&w_faults, fault, 5) > mm(&b_faults, fault, 5) {
            rose.push(fault);
        }
    }
    assert_eq!(
        rose,
        ["nlos-burst", "vo-freeze", "vo-jump", "vo-reset-storm"],
        "the rows whose stops 9–10 rise"
    );
    let rise = |fault: &str| mm(&w_faults, fault, 5) - mm(&b_faults, fault, 5);
    let (freeze, jump) = (
        format!("{:.2}", rise("vo-freeze")),
        format!("{:.2}", rise("vo-jump")),
    );
    assert_eq!(freeze, jump, "the VO freeze and jump rise alike");
    let both = |fault: &str, col: usize, places: usize| {
        let cell = |t: &[&str]| round_text(row(t, &[fault])[col], places);
        format!("{} → {}", cell(&b_faults), cell(&w_faults))
    };
    let (w1, b1) = (strs(&w[0]), strs(&b[0]));
    let closed = |t: &[&str], col: usize| {
        row(t, &["Self-corrective, closed loop", "worst", "30"])[col].to_string()
    };
    readme_says(&[format!(
        "the stop error of every fault row falls or stays (10 s outage from a departure: {} \
         mm; at a stop: {} mm); at the two stops a fault reaches the NLOS burst ({} mm) and \
         the reset storm ({} mm) rise, and the VO freeze and jump by {freeze} mm. The \
         closed-loop rows, which reboot the VO at every correction, gain less (worst, β = 30 \
         mm: {} → {} mm at the stops, but {} → {} mm along the path).",
        both("uwb-outage-segment-10s", 4, 2),
        both("uwb-outage-stop-10s", 4, 2),
        both("nlos-burst", 5, 1),
        both("vo-reset-storm", 5, 1),
        closed(&b1, 3),
        closed(&w1, 3),
        closed(&b1, 5),
        closed(&w1, 5),
    )]);
}

/// "Corrections from the anchor", its last table: self-corrective's stop error on five
/// variations of the testbed (`examples/stress/…`, 5 trials), SPEC's rows → the
/// hover-anchored ones, and the path RMSE falling in every cell.
#[test]
fn the_readme_table_of_the_stress_scenarios_is_what_demo_prints() {
    let d = Scratch::new("readme-stress");
    let readme = crate::docs::read("README.md");
    let table = crate::docs::table_under(
        &readme,
        "| `examples/stress/…` | worst, β = 30 | worst, β = 60 | best, β = 30 | best, β = 60 |",
    );
    assert_eq!(table.len(), 5, "five scenarios");
    for line in table {
        let name = line
            .split('`')
            .nth(1)
            .unwrap_or_else(|| panic!("a scenario's name in {line:?}"));
        let scenario = repo(&format!("examples/stress/{name}.toml"));
        let printed = demo(
            &d,
            name,
            &["--scenario", &scenario, "--trials", "5", "--no-faults"],
        );
        let t1 = &table_rows(&printed)[0];
        let cells: Vec<String> = [
            ("worst", "30"),
            ("worst", "60"),
            ("best", "30"),
            ("best", "60"),
        ]
        .iter()
        .map(|(case, beta)| {
            let spec = row(t1, &["Self-corrective", case, beta]);
            let anchored = row(t1, &["Self-corrective, hover-anchored", case, beta]);
            let path = |r: &[&str]| r[5].parse::<f64>().expect("mm");
            assert!(
                path(&anchored) < path(&spec),
                "{name} {case} {beta}: the path RMSE {} → {}",
                spec[5],
                anchored[5]
            );
            format!("{} → {}", spec[3], anchored[3])
        })
        .collect();
        let want = format!(" | {} |", cells.join(" | "));
        assert!(
            line.ends_with(&want),
            "README.md's row {line:?} should end {want:?}"
        );
        crate::docs::logged(line);
    }
}

/// "Beyond the paper: hover anchoring", its early rule: `examples/hover-anchor.toml`
/// against the same with `hover_anchor_early = false`, at 7 Hz (10 trials) and in the
/// laboratory (10 trials with the fault matrix): the anchored rows' stop errors, and the
/// only fault rows the rule does not improve.
#[test]
fn the_readme_figures_of_the_early_anchor_rule_are_what_demo_prints() {
    let d = Scratch::new("readme-early");
    let early = repo("examples/hover-anchor.toml");
    let text = std::fs::read_to_string(&early).expect("hover-anchor.toml");
    assert!(text.contains("hover_anchor_early = true"), "{text}");
    let late = d.write(
        "late.toml",
        &text.replace("hover_anchor_early = true", "hover_anchor_early = false"),
    );
    let run = |name: &str, args: &[&str]| demo(&d, name, args);
    let (on7, off7) = (at_7_hz(&d, "on7", &early), at_7_hz(&d, "off7", &late));
    let (on, off) = (
        run("on", &["--config", &early]),
        run("off", &["--config", &late]),
    );
    let anchored = |printed: &str, case: &str, beta: &str| -> String {
        row(
            &table_rows(printed)[0],
            &["Self-corrective, hover-anchored", case, beta],
        )[3]
        .to_string()
    };
    let cells = [
        ("worst", "30"),
        ("worst", "60"),
        ("best", "30"),
        ("best", "60"),
    ];
    let pairs: Vec<String> = cells
        .iter()
        .map(|(c, b)| format!("{} to {}", anchored(&off7, c, b), anchored(&on7, c, b)))
        .collect();
    let falls: Vec<f64> = cells
        .iter()
        .map(|(c, b)| {
            let mm = |p: &str| anchored(p, c, b).parse::<f64>().expect("mm");
            mm(&off) - mm(&on)
        })
        .collect();
    let one = |v: f64| round_text(&format!("{v:.2}"), 1);
    let (lo, hi) = extent(&falls);
    // The fault rows whose stop error the early rule does not lower.
    let (on_f, off_f) = (table_rows(&on)[2].clone(), table_rows(&off)[2].clone());
    let stop = |t: &[&str], fault: &str| row(t, &[fault])[4].parse::<f64>().expect("mm");
    let not_better: Vec<&str> = off_f
        .iter()
        .map(|r| row(&[r], &[])[0])
        .filter(|f| stop(&on_f, f) >= stop(&off_f, f))
        .collect();
    assert_eq!(not_better, ["vo-scale-loss", "clock-step"]);
    let scale = |t: &[&str]| round_text(row(t, &["vo-scale-loss"])[4], 1);
    readme_says(&[format!(
        "and the stop error falls from {} mm (worst, β = 30 mm), {}, {} and {} (best, β = 60 \
         mm); at 27 Hz by {} to {} mm. Its cost: one fix cannot tell a VO off by less than 2σ \
         (about 200 mm for the simulated UWB), so such a VO can be output for a fix or two \
         (the `vo-scale-loss` fault's stops: {} → {} mm; with `clock-step`, +{:.2} mm, the \
         only rows of the matrix it does not improve).",
        pairs[0],
        pairs[1],
        pairs[2],
        pairs[3],
        one(lo),
        one(hi),
        scale(&off_f),
        scale(&on_f),
        stop(&on_f, "clock-step") - stop(&off_f, "clock-step"),
    )]);
    // ARCHITECTURE.md's item 8: SPEC's rule against the anchor without the early rule
    // (with it, held with the other anchor demos).
    let spec = |case: &str| {
        let t = &table_rows(default_demo())[0];
        let cell = row(t, &["Self-corrective", case, "30"])[3];
        round_text(cell.split(' ').next().expect("a mean"), 1)
    };
    let one_of = |printed: &str, case: &str| round_text(&anchored(printed, case, "30"), 1);
    architecture_says(&[format!(
        "stop error fell from {} to {} mm (worst, β = 30 mm) and from {} to {} mm (best) \
             without the early rule below",
        spec("worst"),
        one_of(&off, "worst"),
        spec("best"),
        one_of(&off, "best")
    )]);
}

/// "A UWB noisier along one axis": the hover-anchored rows of the lab, at 7 Hz and in the
/// long hall, with and without `examples/hover-anchor-per-axis.toml`, 10 trials.
#[test]
fn the_readme_figures_of_the_anchor_per_axis_are_what_demo_prints() {
    let d = Scratch::new("readme-per-axis");
    let per_axis = repo("examples/hover-anchor-per-axis.toml");
    let cells = |name: &str, args: &[&str]| anchored_stops(&d, name, "10", args);
    let mut lines = vec![
        "| hover-anchored stop error, 10 trials | as if as noisy along both → per axis |"
            .to_string(),
        "|---|---|".to_string(),
    ];
    let (mut gains, mut lab_moves) = (Vec::new(), Vec::new());
    for (label, scenario) in [
        ("the lab", None),
        ("the lab at 7 Hz", Some("examples/stress/uwb-7hz.toml")),
        ("the long hall", Some("examples/stress/uwb-long-hall.toml")),
        (
            "the long hall at 7 Hz",
            Some("examples/stress/uwb-long-hall-7hz.toml"),
        ),
    ] {
        let s = scenario.map(repo);
        let mut args = Vec::new();
        if let Some(s) = &s {
            args.extend(["--scenario", s.as_str()]);
        }
        let before = cells(&format!("{label}-both"), &args);
        args.extend(["--config", per_axis.as_str()]);
        let after = cells(&format!("{label}-each"), &args);
        let pairs: Vec<String> = (before.iter().zip(&after))
            .map(|(b, a)| format!("{b} → {a}"))
            .collect();
        let named = scenario.map_or(label.to_string(), |s| format!("{label} (`{s}`)"));
        lines.push(format!("| {named} | {} |", pairs.join(", ")));
        let mm = |v: &String| v.parse::<f64>().expect("mm");
        let moves = before.iter().zip(&after).map(|(b, a)| mm(b) - mm(a));
        if label.starts_with("the long hall") {
            gains.extend(moves);
        } else {
            lab_moves.extend(moves.map(f64::abs));
        }
    }
    let most = gains.iter().copied().fold(f64::MIN, f64::max);
    let lab_most = lab_moves.iter().copied().fold(0.0, f64::max);
    lines.push(format!(
        "the long hall gains up to {} mm",
        round_text(&format!("{most:.2}"), 1)
    ));
    // The hall's noise, as `inspect` reads a flight of it.
    let hall = repo("examples/stress/uwb-long-hall.toml");
    ok(scfuse(&[
        "simulate",
        "--case",
        "worst",
        "--scenario",
        &hall,
        "--seed",
        "1",
        "--out",
        &d.s("hall"),
    ]));
    let line = uwb_noise_line(&d.s("hall/uwb.csv"));
    let (x, y) = noise_axes(&line);
    assert!(line.contains("times as noisy along y as along x"), "{line}");
    lines.push(format!(
        "`inspect` reads its fixes at {x:.0} mm along x and {y:.0} along y"
    ));
    readme_says(&lines);
    architecture_says(&[format!(
        "within {lab_most:.2} mm in the round lab at 27 and 7 Hz, and up to {} mm better \
         under anchors spread 7 m by 3 m ({x:.0} and {y:.0} mm;",
        round_text(&format!("{most:.2}"), 1)
    )]);
}

/// ARCHITECTURE.md's item 11: self-corrective's stops with SPEC §6's departure test and
/// without it, under a hover wobble of 2 and 40 mm, 5 trials; and at 40 mm the stop
/// estimates' detection error and bias (worst case, β = 30 mm) from `table.csv`.
#[test]
fn the_architecture_figures_of_the_departure_test_under_a_wobble_are_what_demo_prints() {
    let d = Scratch::new("arch-wobble");
    let none = d.write("none.toml", "[detector]\ndepart_speed_mm_s = 1000000.0\n");
    let cells = [
        ("worst", "30"),
        ("worst", "60"),
        ("best", "30"),
        ("best", "60"),
    ];
    let mut said = Vec::new();
    for w in ["2", "40"] {
        let scenario = d.write(
            &format!("w{w}.toml"),
            &format!("[flight]\nwobble_mm = {w}.0\n"),
        );
        let run = |name: &str, extra: &[&str]| {
            let mut args = vec![
                "--scenario",
                scenario.as_str(),
                "--trials",
                "5",
                "--no-faults",
            ];
            args.extend_from_slice(extra);
            let printed = demo(&d, name, &args);
            let table = std::fs::read_to_string(d.0.join(name).join("table.csv")).expect("table");
            (printed, table)
        };
        let (spec, spec_csv) = run(&format!("spec{w}"), &[]);
        let (off, off_csv) = run(&format!("none{w}"), &["--config", &none]);
        let stop = |printed: &str, (case, beta): (&str, &str)| {
            let t = &table_rows(printed)[0];
            row(t, &["Self-corrective", case, beta])[3].to_string()
        };
        let pairs: Vec<String> = (cells.iter())
            .map(|&c| format!("{} → {}", stop(&spec, c), stop(&off, c)))
            .collect();
        said.push(format!("at W = {w}: {}", pairs.join(", ")));
        if w == "40" {
            let worst = |csv: &str, col: &str| {
                let rows = crate::util::csv_rows(csv);
                let r = (rows.iter())
                    .find(|r| {
                        r["method"] == "self-corrective"
                            && r["case"] == "worst"
                            && r["beta_mm"] == "30"
                    })
                    .expect("self-corrective, worst, 30");
                round_text(&r[col], 1)
            };
            said.push(format!(
                "At 40 mm, the stop estimates' detection error fell from {} to {} mm (worst, β = 30) \
                 and their bias rose from {} to {} mm.",
                worst(&spec_csv, "detect_err_mean_mm"),
                worst(&off_csv, "detect_err_mean_mm"),
                worst(&spec_csv, "stop_bias_mm"),
                worst(&off_csv, "stop_bias_mm"),
            ));
        }
    }
    architecture_says(&said);
}
