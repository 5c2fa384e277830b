//! The README held to what it describes: its shell blocks run; its contents list and
//! in-page links match its headings; its tables of `demo`'s results, its round trip's
//! shares, its table of commands and its table of the options beyond SPEC are what
//! `demo`, `eval`, `--help` and `scfuse config` print. ARCHITECTURE.md's module table
//! names the crates' modules.

use std::collections::HashMap;

use crate::readme_text::{extent, round_text};
use crate::util::{csv_rows, demo, eval_text, ok, repo, scfuse, simulated, stdout, Scratch};

/// GitHub's anchor for a heading: lowercased, every character but letters, digits, `_`,
/// `-` and spaces removed, spaces made hyphens; a repeated anchor gets `-1`, `-2`, ….
fn anchor(heading: &str, seen: &mut HashMap<String, usize>) -> String {
    let slug: String = heading
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || matches!(c, '_' | '-' | ' '))
        .map(|c| if c == ' ' { '-' } else { c })
        .collect();
    let n = seen.entry(slug.clone()).or_insert(0);
    let out = if *n == 0 { slug } else { format!("{slug}-{n}") };
    *n += 1;
    out
}

/// The headings of a markdown text outside code blocks: (level, text, anchor).
fn headings(text: &str) -> Vec<(usize, String, String)> {
    let (mut fenced, mut seen, mut out) = (false, HashMap::new(), Vec::new());
    for line in text.lines() {
        if line.starts_with("```") {
            fenced = !fenced;
            continue;
        }
        let level = line.bytes().take_while(|&b| b == b'#').count();
        if fenced || level == 0 || !line[level..].starts_with(' ') {
            continue;
        }
        let title = line[level + 1..].trim().to_string();
        let a = anchor(&title, &mut seen);
        out.push((level, title, a));
    }
    out
}

/// The in-page link targets (`](#…)`) of a markdown text.
fn in_page_links(text: &str) -> Vec<String> {
    text.split("](#")
        .skip(1)
        .filter_map(|rest| rest.split_once(')').map(|(a, _)| a.to_string()))
        .collect()
}

pub(crate) fn read(name: &str) -> String {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(name);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn every_in_page_link_of_the_docs_names_one_of_their_headings() {
    for name in ["README.md", "ARCHITECTURE.md"] {
        let text = read(name);
        let anchors: Vec<String> = headings(&text).into_iter().map(|h| h.2).collect();
        for link in in_page_links(&text) {
            assert!(
                anchors.contains(&link),
                "{name}: #{link} names no heading (headings: {anchors:?})"
            );
        }
    }
}

#[test]
fn the_readme_contents_list_every_section_in_order() {
    let text = read("README.md");
    let all = headings(&text);
    let contents = text
        .split("## Contents")
        .nth(1)
        .and_then(|rest| rest.split("\n## ").next())
        .expect("README.md has a Contents section");
    let listed = in_page_links(contents);
    let expected: Vec<String> = all
        .iter()
        .filter(|h| h.0 >= 2 && h.1 != "Contents")
        .map(|h| h.2.clone())
        .collect();
    assert_eq!(
        listed, expected,
        "README.md's contents against its headings"
    );
}

#[test]
fn anchors_follow_github() {
    let mut seen = HashMap::new();
    assert_eq!(
        anchor("On the drone: `scfuse stream` and MAVLink", &mut seen),
        "on-the-drone-scfuse-stream-and-mavlink"
    );
    assert_eq!(
        anchor("Stops closer than 2γ", &mut seen),
        "stops-closer-than-2γ"
    );
    assert_eq!(anchor("`\"auto\"` live", &mut seen), "auto-live");
    assert_eq!(
        anchor("Results beside the paper's Table 1", &mut seen),
        "results-beside-the-papers-table-1"
    );
    assert_eq!(anchor("Fuzzing", &mut seen), "fuzzing");
    assert_eq!(anchor("Fuzzing", &mut seen), "fuzzing-1");
}

/// `demo`'s default run (figures off), its standard output: run once for every test that
/// reads it.
pub(crate) fn default_demo() -> &'static str {
    &default_demo_run().0
}

/// The `trials.csv` of [`default_demo`]'s run.
pub(crate) fn default_demo_trials() -> &'static str {
    &default_demo_run().1
}

/// [`default_demo`]'s standard output and `trials.csv`.
fn default_demo_run() -> &'static (String, String) {
    static RUN: std::sync::OnceLock<(String, String)> = std::sync::OnceLock::new();
    RUN.get_or_init(|| {
        let d = Scratch::new("docs-demo");
        let printed = demo(&d, "default", &[]);
        (printed, d.read("default/trials.csv"))
    })
}

/// The data rows of each markdown table in `text` (the lines after a table's `|---`
/// separator, up to its end), one block a table.
pub(crate) fn table_rows(text: &str) -> Vec<Vec<&str>> {
    let (mut out, mut rows, mut in_table) = (Vec::new(), Vec::new(), false);
    for line in text.lines() {
        if in_table && line.starts_with('|') {
            rows.push(line);
            continue;
        }
        if in_table {
            out.push(std::mem::take(&mut rows));
        }
        in_table = line.starts_with("|---");
    }
    if in_table {
        out.push(rows);
    }
    out
}

/// The README gives `demo`'s tables (the Table 1 analogue, the paired β comparison and the
/// fault matrix) as the command prints them with its defaults: every row of every table
/// `demo` prints stands in the README, the rows of a table together and in order, so a
/// change that moves a figure cannot leave the README's copy behind. So do the ratios and
/// figures its reading of the table takes from them.
#[test]
fn the_readme_gives_the_tables_demo_prints() {
    let printed = default_demo();
    let tables = table_rows(printed);
    assert_eq!(tables.len(), 3, "demo prints three tables:\n{printed}");
    let readme = read("README.md");
    let lines: Vec<&str> = readme.lines().collect();
    for rows in tables {
        assert!(
            rows.len() >= 4,
            "a table of demo's with {} rows",
            rows.len()
        );
        let found = lines.windows(rows.len()).any(|w| w == rows.as_slice());
        assert!(
            found,
            "README.md does not give this table of `demo` as printed (its first row: {})",
            rows[0]
        );
        rows.iter().for_each(|r| logged(r));
    }
    // The README's reading of Table 1 ("What holds and what does not"), from the same run.
    let cell = |method: &str, case: &str, beta: &str, col: usize| -> String {
        table_rows(printed)[0]
            .iter()
            .map(|r| r.split(" | ").collect::<Vec<_>>())
            .find(|c| c[0] == format!("| {method}") && c[1] == case && c[2] == beta)
            .map(|c| c[col].to_string())
            .unwrap_or_else(|| panic!("no row {method}, {case}, {beta}"))
    };
    let stop_err = |method: &str, case: &str, beta: &str| -> f64 {
        let mean = cell(method, case, beta, 3);
        let mean = mean.split(' ').next().expect("a mean");
        mean.parse().expect("a number")
    };
    let sc = stop_err("Self-corrective", "worst", "30");
    let said = [
        format!(
            "{:.1}× better at the stops than the average fusion, {:.1}× better than the \
             direct fusion and {:.1}× better than the VO alone",
            stop_err("CTRA Kalman fusion (avg)", "worst", "–") / sc,
            stop_err("Direct CTRA Kalman fusion", "worst", "–") / sc,
            stop_err("RealSense (VO)", "worst", "–") / sc,
        ),
        format!(
            "worse than the VO alone ({:.0} vs {:.1} mm)",
            stop_err("Self-corrective", "best", "30"),
            stop_err("RealSense (VO)", "best", "–"),
        ),
        format!(
            "{:.1} mm at the stops in the worst case instead of {:.1}, the same stops found \
             and corrected, and {:.1} mm in the best case, below the VO alone",
            stop_err("Self-corrective, hover-anchored", "worst", "30"),
            sc,
            stop_err("Self-corrective, hover-anchored", "best", "30"),
        ),
        format!(
            "in the best case the anchored rows ({:.1} at β = 30 mm, {:.1} at β = 60 mm) are \
             below the VO alone ({:.1} mm)",
            stop_err("Self-corrective, hover-anchored", "best", "30"),
            stop_err("Self-corrective, hover-anchored", "best", "60"),
            stop_err("RealSense (VO)", "best", "–"),
        ),
        format!(
            "at the stops the VO of the worst case is right at some and far off at others, {} \
             % within 5 cm, and self-corrective keeps {} % of its outputs within it there, the \
             hover anchor {} %.",
            cell("RealSense (VO)", "worst", "–", 7),
            cell("Self-corrective", "worst", "30", 7),
            cell("Self-corrective, hover-anchored", "worst", "30", 7),
        ),
        trials_said(default_demo_trials()),
    ];
    readme_says(&said);
    // ARCHITECTURE.md's item 13 quotes the worst case's paired difference over 10 trials.
    let worst = (table_rows(printed)[1].iter())
        .map(|r| r.split(" | ").collect::<Vec<_>>())
        .find(|c| c[0] == "| worst" && c[1] == "SPEC")
        .map(|c| format!("{} ± {} mm", c[2], c[3]))
        .expect("the worst case's SPEC row");
    crate::readme_text::architecture_says(&[format!(
        "over 10 trials the worst case's difference is {worst}"
    )]);
}

/// The README's reading of `fig9_beta_trials` from `trials.csv`: in the worst case, the
/// trials better at 60 mm and by how much, and the trials far better at 30 mm with their
/// stop errors at both β.
fn trials_said(trials: &str) -> String {
    let rows = csv_rows(trials);
    let at = |beta: &str| -> Vec<(String, f64)> {
        rows.iter()
            .filter(|r| {
                r["method"] == "self-corrective"
                    && r["case"] == "worst"
                    && r["reading"] == "paper"
                    && r["beta_mm"] == beta
            })
            .map(|r| {
                (
                    r["trial"].clone(),
                    r["stop_err_mean_mm"].parse().expect("mm"),
                )
            })
            .collect()
    };
    let (b30, b60) = (at("30"), at("60"));
    assert_eq!(b30.len(), b60.len());
    let mut above = Vec::new();
    let mut below = Vec::new();
    for ((trial, e30), (t60, e60)) in b30.iter().zip(&b60) {
        assert_eq!(trial, t60, "the trials in one order");
        if e30 > e60 {
            above.push(e30 - e60);
        } else {
            below.push((trial.clone(), *e60, *e30));
        }
    }
    assert_eq!(below.len(), 2, "two trials far below the line: {below:?}");
    let one = |v: f64| round_text(&format!("{v:.3}"), 1);
    let (lo, hi) = extent(&above);
    format!(
        "In the worst case {} of the {} trials sit above the line, better at 60 mm by {} to {} \
         mm, and two sit far below it: trials {} and {} of `trials.csv`, {} and {} mm at 60 mm \
         against {} and {} at 30 mm.",
        above.len(),
        b30.len(),
        one(lo),
        one(hi),
        below[0].0,
        below[1].0,
        one(below[0].1),
        one(below[1].1),
        one(below[0].2),
        one(below[1].2)
    )
}

/// The data rows of the markdown table of `text` whose header line begins with `header`
/// (the lines after its `|---` separator, up to the table's end).
pub(crate) fn table_under<'t>(text: &'t str, header: &str) -> Vec<&'t str> {
    let (_, rest) = text
        .split_once(header)
        .unwrap_or_else(|| panic!("no table headed {header:?}"));
    rest.lines()
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .collect()
}

/// The long options a `--help` text lists (`--name`, where clap starts an option's line
/// with it or with its short form, `-o, --name`), but `--help` and `--version`.
fn long_options(help: &str) -> Vec<String> {
    help.lines()
        .filter_map(|line| {
            let l = line.trim_start();
            let l = match l.as_bytes() {
                [b'-', c, b',', b' ', ..] if c.is_ascii_alphanumeric() => &l[4..],
                _ => l,
            };
            let name: String = l
                .strip_prefix("--")?
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '-')
                .collect();
            Some(format!("--{name}"))
        })
        .filter(|o| o != "--help" && o != "--version")
        .collect()
}

/// The README's table of commands names every option of every subcommand, in that
/// command's row, as `--help` lists them: an option added to the binary and not to the
/// table fails here.
#[test]
fn the_command_table_names_every_option_of_each_command() {
    let readme = read("README.md");
    let table = table_under(&readme, "| command | what |");
    let commands = [
        "demo", "simulate", "fuse", "eval", "compare", "import", "inspect", "plan", "stream",
        "tune", "config",
    ];
    let top = stdout(&scfuse(&["--help"]));
    for c in commands {
        assert!(
            top.contains(&format!("  {c} ")),
            "scfuse --help lists {c}:\n{top}"
        );
        let row = table
            .iter()
            .find(|l| l.starts_with(&format!("| `scfuse {c} ")))
            .unwrap_or_else(|| panic!("README.md's command table has no row for {c}"));
        let help = stdout(&scfuse(&[c, "--help"]));
        let options = long_options(&help);
        assert!(!options.is_empty(), "{c} --help lists no options:\n{help}");
        for o in options {
            let named = row.match_indices(&o).any(|(i, _)| {
                !row[i + o.len()..].starts_with(|ch: char| ch.is_ascii_alphanumeric() || ch == '-')
            });
            assert!(named, "README.md's row for `scfuse {c}` does not name {o}");
        }
    }
    let listed = top
        .split("Commands:")
        .nth(1)
        .and_then(|r| r.split("Options:").next())
        .expect("scfuse --help lists its commands");
    for line in listed.lines().filter(|l| !l.trim().is_empty()) {
        let name = line.split_whitespace().next().unwrap_or_default();
        assert!(
            name == "help" || commands.contains(&name),
            "scfuse {name} is missing from this test's list of commands"
        );
    }
}

/// `scfuse config --defaults` as `section.key` (or `key` at the top) → its value's text.
fn defaults() -> HashMap<String, String> {
    let text = stdout(&scfuse(&["config", "--defaults"]));
    let (mut section, mut out) = (String::new(), HashMap::new());
    for line in text.lines().map(str::trim) {
        if let Some(s) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            section = format!("{s}.");
        } else if let Some((k, v)) = line.split_once(" = ").filter(|_| !line.starts_with('#')) {
            out.insert(format!("{section}{k}"), v.trim().to_string());
        }
    }
    out
}

/// Whether a default as the README writes it (`60`, `true`, `` `"drop"` ``) is the value
/// `config --defaults` prints (`60.0`, `true`, `"drop"`).
fn same_value(readme: &str, printed: &str) -> bool {
    let r = readme.trim_matches('`');
    match (r.parse::<f64>(), printed.parse::<f64>()) {
        (Ok(a), Ok(b)) => a == b,
        _ => r == printed,
    }
}

/// The README's table of the options beyond SPEC names keys that exist, with the defaults
/// `scfuse config --defaults` prints, and a value it names (`vo_frame = "estimate"`) is
/// one `config --check` takes. A bare key (`hover_anchor_k`) is in the section of the key
/// before it in its row.
#[test]
fn the_table_of_options_beyond_spec_gives_real_keys_and_their_defaults() {
    let readme = read("README.md");
    let table = table_under(
        &readme,
        "| key (default) | what it does | where it is measured |",
    );
    let defaults = defaults();
    let d = Scratch::new("docs-keys");
    let (mut keys, mut checked) = (0, 0);
    for row in table {
        let cell = row.split('|').nth(1).expect("a row with cells");
        let mut section = String::new();
        // Each backticked token of the cell, and the text after it up to the next one.
        for (i, part) in cell.split('`').enumerate().skip(1).step_by(2) {
            let after = cell.split('`').nth(i + 1).unwrap_or_default();
            let (name, value) = match part.split_once(" = ") {
                Some((k, v)) => (k, Some(v)),
                None => (part, None),
            };
            let is_key = name
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_' || c == '.')
                && (name.contains('.') || name.contains('_'));
            if !is_key {
                continue;
            }
            let key = match name.split_once('.') {
                Some((s, _)) => {
                    section = format!("{s}.");
                    name.to_string()
                }
                None => format!("{section}{name}"),
            };
            let printed = defaults
                .get(&key)
                .unwrap_or_else(|| panic!("README.md's `{key}` is no key of config --defaults"));
            keys += 1;
            // The default in brackets right after the key, in the README's words: `(60)`,
            // or a backticked value, `(`"p"`)`.
            let bracketed = match after.trim_start().strip_prefix('(') {
                Some("") => cell.split('`').nth(i + 2),
                Some(v) => v.split_once(')').map(|(v, _)| v),
                None => None,
            };
            if let Some(v) = bracketed {
                assert!(
                    same_value(v, printed),
                    "README.md gives `{key}` the default {v}, config --defaults {printed}"
                );
                checked += 1;
            }
            if let Some(v) = value {
                let (s, k) = key.split_once('.').expect("a key in a section");
                let f = d.write(&format!("{k}.toml"), &format!("[{s}]\n{k} = {v}\n"));
                let o = scfuse(&["config", "--check", &f]);
                assert!(
                    o.status.success(),
                    "README.md's `{key} = {v}` is refused: {}",
                    String::from_utf8_lossy(&o.stderr)
                );
            }
        }
    }
    // The table's 26 keys and 16 defaults when this test was written: fewer means the
    // parsing above stopped reading some of them.
    assert!(
        keys >= 26 && checked >= 16,
        "{keys} keys, {checked} defaults read"
    );
}

/// The modules a crate's root declares (`pub mod x;` or `mod x;`), from its source.
fn modules(root: &str) -> Vec<String> {
    read(root)
        .lines()
        .filter_map(|l| {
            let l = l.trim_start();
            let l = l.strip_prefix("pub ").unwrap_or(l);
            l.strip_prefix("mod ")?
                .strip_suffix(';')
                .map(str::to_string)
        })
        .collect()
}

/// ARCHITECTURE.md's table maps every module of the three crates: a module added without
/// its row fails here. A row names a module as `scfuse-core::x` or `scfuse-sim::x`, or,
/// for the binary, in backticks after "`scfuse` binary:"; a row may list more after a
/// comma (`` `scfuse-core::csv`, `io` ``).
#[test]
fn the_architecture_table_maps_every_module() {
    let arch = read("ARCHITECTURE.md");
    let rows: Vec<&str> = table_under(&arch, "| crate / module | what | paper / SPEC |")
        .into_iter()
        .map(|l| l.split('|').nth(1).unwrap_or_default())
        .collect();
    let named = |prefix: &str, m: &str| {
        rows.iter().any(|cell| {
            cell.trim_start().starts_with(prefix)
                && (cell.contains(&format!("{prefix}{m}`"))
                    || cell.contains(&format!("::{m}`"))
                    || cell.contains(&format!(" `{m}`"))
                    || cell.contains(&format!("`{m}/")))
        })
    };
    for (root, prefix) in [
        ("crates/core/src/lib.rs", "`scfuse-core::"),
        ("crates/sim/src/lib.rs", "`scfuse-sim"),
        ("src/main.rs", "`scfuse` binary:"),
    ] {
        let ms = modules(root);
        assert!(ms.len() >= 3, "{root} declares {ms:?}");
        for m in ms {
            assert!(
                named(prefix, &m),
                "ARCHITECTURE.md's module table has no row for {m} of {root}"
            );
        }
    }
}

/// The README's round trip under "Command line" (`simulate --case worst --seed 3`, `fuse`,
/// `eval`) gives the shares within 5 cm that `eval` prints, with SPEC's rule and with the
/// hover anchor.
#[test]
fn the_readme_round_trip_gives_the_shares_eval_prints() {
    let d = Scratch::new("docs-round-trip");
    let [plan, uwb, vo, truth] = simulated(&d);
    let (fused, stops) = (d.s("f/fused.csv"), d.s("f/stops.csv"));
    let shares = |extra: &[&str]| {
        let mut args = vec![
            "fuse", "--plan", &plan, "--uwb", &uwb, "--vo", &vo, "--out", &fused, "--stops", &stops,
        ];
        args.extend_from_slice(extra);
        ok(scfuse(&args));
        let o = scfuse(&[
            "eval", "--plan", &plan, "--truth", &truth, &fused, "--stops", &stops,
        ]);
        let text = stdout(&o);
        ok(o);
        (
            eval_text(&text, "within_pct").to_string(),
            eval_text(&text, "stop_within_pct").to_string(),
        )
    };
    let (all, hovers) = shares(&[]);
    let (all_a, hovers_a) = shares(&["--config", &repo("examples/hover-anchor.toml")]);
    readme_says(&[
        format!("on this flight {all} % of all the outputs and {hovers} % of those at the hovers"),
        format!("hover anchoring\") {all_a} % and {hovers_a} %."),
    ]);
}

/// What the README quotes a shell block as printing: (a line of the block that tells it
/// apart, the file it prints into, or `None` for its standard output and error, the quote).
/// Each quote stands in the README and in what the block prints, blanks and line breaks
/// aside.
const QUOTED: &[(&str, Option<&str>, &str)] = &[
    (
        "T=tests/data/trajectories",
        Some("traj/tum-vo.csv"),
        "t_s,x_mm,y_mm,z_mm,yaw_rad 1403636579.763555,1000.000,2000.000,1000.000,0.500000",
    ),
    (
        "T=tests/data/trajectories",
        Some("traj/euroc-vo.csv"),
        "t_s,x_mm,y_mm,z_mm,yaw_rad 1403636579.763555,1000.000,2000.000,1000.000,0.500000",
    ),
    (
        "> f/uwb-glitch.csv",
        None,
        "1999 rows read, 1998 samples written, dropped: 1 time out of order",
    ),
    (
        "L=tests/data/tuc-labyrinth",
        None,
        "233 rows read, 231 samples written, dropped: 2 fewer than three recent anchors",
    ),
    (
        "inspect --uwb lab/uwb.csv --vo lab/odo.csv",
        None,
        "vo scale: over 79 windows of 2 s in which the UWB moved 500 mm or more, the VO \
         covered 0.74 of the UWB's distance (median; 10th percentile 0.25, 90th 0.97)",
    ),
    (
        "inspect --uwb lab/uwb.csv --vo lab/odo.csv",
        None,
        "delay: the UWB looks 0.114 ± 0.070 s behind the VO (their speed profiles correlate \
         at 0.60 at that lag; VO top speed 393 mm/s)",
    ),
    (
        "inspect --uwb lab/uwb.csv --vo lab/odo.csv",
        None,
        "uwb noise: σ ≈ 32.1 mm per axis (x 32.0, y 32.2 mm; ",
    ),
    (
        "inspect --uwb lab/uwb.csv --vo lab/odo.csv",
        None,
        "); the filter's R takes 5.0 mm (ekf.r), so its P claims less than the filtered UWB \
         errs by, and `stream --mavlink` sends that P unless mavlink.uwb_var = \"consistent\"",
    ),
    (
        "f/plan-off.csv",
        None,
        "the drone hovered a median of 140 mm from the plan's stops",
    ),
    (
        "> f/uwb-ms.csv",
        None,
        "warning: at 720812.133 s: the UWB log spans 720811 s, 1000 times the VO log's \
         720.8 s: if both cover one flight, the UWB log's times look like ms under a t_s \
         header",
    ),
    (
        "--out f/vo-ned.csv",
        None,
        "warning: at 30.002 s: the VO looks mirrored against the UWB: over the first 30 s, a \
         rigid fit to 785 UWB fixes leaves 305 mm RMS, the same fit to the VO with its y \
         negated 86 mm",
    ),
    (
        "> f/uwb-late.csv",
        None,
        "warning: at 60.005 s: the UWB looks 0.19 ± 0.018 s behind the VO (their speed \
         profiles over the first 60 s correlate best at that lag, at 0.94) with \
         time.uwb_delay_s = 0.000 s: at the VO's top speed there, 401 mm/s, that puts 75 mm \
         between two samples of the same moment, which β can take for a divergence; set \
         time.uwb_delay_s = 0.19, or \"auto\" (SPEC §2)",
    ),
    (
        "> f/uwb-spike.csv",
        None,
        "1 of 1022 UWB fixes jumped away from the fix before them and back with the next, by \
         up to 63483 mm",
    ),
    (
        "> f/uwb-zeros.csv",
        None,
        "20 of 1024 UWB fixes lie at exactly (0, 0), the position some loggers write for a \
         failed fix",
    ),
    (
        "S=tests/data/sdu-pozyx-occupant",
        None,
        "uwb repeats: 40 fixes repeat the position of the fix before them exactly (32 at a \
         later time, 8 at the same time)",
    ),
    (
        "> auto.ndjson",
        Some("auto.ndjson"),
        "7 UWB records dropped as the estimated delay took effect",
    ),
    (
        "> auto.ndjson",
        Some("auto.ndjson"),
        "{\"t_s\":60.005,\"event\":\"delay_estimate\",\"uwb_delay_s\":0.27348488263933574,",
    ),
];

/// The README's figures of what a shell block's runs give: (a line of the block that tells
/// it apart, what the block prints, the README's words for it). The README may round the
/// printed figures further.
const FIGURES: &[(&str, &[&str], &[&str])] = &[
    (
        "inspect --uwb lab/uwb.csv --vo lab/odo.csv",
        &[
            "the 0.114 s left is within 3.5 standard errors of none (0.246 s)",
            "delay: the UWB looks 0.114 ± 0.070 s behind the VO",
            "warning: the UWB runs at 7.8 Hz, below 8 Hz",
            "warning: the VO's lengths are 0.74 of the UWB's",
            "leaves 997 mm RMS between the VO and the UWB, against the VO track's spread of \
             705 mm",
            "warning: the UWB track never comes within γ = 100 mm of 1 stop: 1 (131 mm);",
        ],
        &[
            "(`the 0.114 s left is within 3.5 standard errors of none (0.246 s)`): it is 1.6 \
             of its standard errors",
            "four warnings: the UWB's 7.8 Hz is below the 8 Hz of a §5 fit; the odometry's \
             lengths are 0.74 of the UWB's; the frame fitted to it leaves 997 mm RMS against \
             the odometry track's spread of 705 mm",
            "`the UWB track never comes within γ = 100 mm of 1 stop: 1 (131 mm)`",
        ],
    ),
    (
        "f/plan-off.csv",
        &[
            "the UWB track comes within γ = 100 mm of 96 (closest approach: median 49 mm,",
            "lies within γ of 0 stops (median 140 mm,",
            "check the plan against the flight, or set detector.gamma_mm above 144 ",
            "lies within γ of 96 stops (median 4 mm,",
            "71 of the plan's 96 stops were missed",
        ],
        &[
            "the UWB track comes within γ of all 96 stops (closest approach 49 mm at the \
             median, made flying past)",
            "lies within γ of none (median 140 mm)",
            "check the plan against the flight, or set detector.gamma_mm above 144`; `fuse` \
             misses 71 of the 96 stops",
            "On the plan as flown the hovers lie 4 mm from the stops at the median",
        ],
    ),
    (
        "--recording rec/a --recording rec/b",
        &[
            "| 30 | 100 | 100 | 500 | ctra/paper-order/×1 | 3 | 0.5 | off | off | off | 20.682 |",
            "| 60 | 100 | 100 | 500 | ctra/paper-order/×1 | 3 | 0.5 | off | off | off | 22.904 |",
            "| 30 | 100 | 100 | 500 | ctra/paper-order/×1 | 3 | 0.5 | off | off | off | 19.814 |",
            "| 60 | 100 | 100 | 500 | ctra/paper-order/×1 | 3 | 0.5 | off | off | off | 17.062 |",
            "| 30 | 100 | 100 | 500 | ctra/paper-order/×1 | 3 | 0.5 | off | off | off | 21.550 |",
            "| 60 | 100 | 100 | 500 | ctra/paper-order/×1 | 3 | 0.5 | off | off | off | 28.745 |",
        ],
        &[
            "| `rec/a` alone | 19.814 | **17.062** |",
            "| `rec/b` alone | **21.550** | 28.745 |",
            "| both | **20.682** | 22.904 |",
        ],
    ),
    (
        "L=tests/data/tuc-labyrinth",
        &[
            "| rmse_truth_mm | 196.97 |",
            "| rmse_truth_mm | 227.63 |",
            "| rmse_truth_mm | 908.15 | | vo_selected_pct | 100.00 |",
            "| rmse_truth_mm | 247.44 | | vo_selected_pct | 1.29 |",
        ],
        &[
            "`rmse_truth_mm` is 197 for the raw fixes and 228 filtered",
            "The odometry alone errs by 908 mm RMS, the filtered UWB by 228 mm, and \
             self-corrective by 247 mm, with the odometry selected at 1.3 % of the outputs",
        ],
    ),
    (
        "--out f/vo-ned.csv",
        &[
            "| stop_err_mean_mm | 21.52 | | restarts | 21 | | vo_selected_pct | 44.26 |",
            "| stop_err_mean_mm | 17.10 | | restarts | 73 | | vo_selected_pct | 14.57 |",
        ],
        &["73 restarts instead of 21, and the VO selected at 14.6 % of the outputs instead \
           of 44.3 %. The mean stop error even falls, from 21.5 to 17.1 mm"],
    ),
    (
        "> f/uwb-spike.csv",
        &[
            "| stop_err_mean_mm | 26.45 | | rmse_truth_mm | 89.27 |",
            "| stop_err_mean_mm | 21.50 | | rmse_truth_mm | 46.18 |",
            "warning: at 39.039 s: 1 of 1022 UWB fixes jumped away",
            "delay: the UWB looks 0.004 ± 0.006 s behind the VO (",
            "vo frame: a rigid fit to 784 UWB fixes over the first 30 s, 1 gross fix left out:",
            ", 85 mm RMS residual (",
        ],
        &[
            "from 21.52 to 26.45 mm at the stops and from 46.19 to 89.27 mm RMS against the \
             truth: SPEC's filter follows it metres away for a moment. With the gate, 21.50 \
             and 46.18 mm",
            "(at 39.039 s, the first multiple of 1,024 fixes)",
            "it reads `delay: the UWB looks 0.004 ± 0.006 s behind the VO` and `a rigid fit to \
             784 UWB fixes over the first 30 s, 1 gross fix left out: … 85 mm RMS residual`",
        ],
    ),
    (
        "> f/uwb-zeros.csv",
        &[
            "| stop_err_mean_mm | 56.07 | | stop_within_pct | 61.40 |",
            "| stop_err_mean_mm | 20.84 | | stop_within_pct | 95.27 |",
            "| stop_err_mean_mm | 20.86 | | stop_within_pct | 95.23 |",
            "| stop_err_mean_mm | 136.87 |",
            "| stop_err_mean_mm | 177.09 |",
            "| stop_err_mean_mm | 24.06 | | stop_within_pct | 94.33 |",
        ],
        &[
            "a stop error of 56.07 mm",
            "with 61.4 % of the outputs at the stops within 5 cm",
            "the gate gives 20.84 mm and 95.3 %, `skip_zero_fixes` 20.86 mm and 95.2 %",
            "The runs (633 fixes) give 136.87 mm, and 177.09 mm with the gate",
            "`skip_zero_fixes` gives 24.06 mm and 94.3 %",
        ],
    ),
    (
        "> f/uwb-polled.csv",
        &[
            "| stop_err_mean_mm | 21.52 | | detect_err_mean_mm | 10.30 | | stop_within_pct | 95.53 |",
            "| stop_err_mean_mm | 28.85 | | detect_err_mean_mm | 17.97 | | stop_within_pct | 85.56 |",
            "| stop_err_mean_mm | 29.87 | | detect_err_mean_mm | 19.33 | | stop_within_pct | 84.50 |",
        ],
        &["SPEC's filter takes the stop error from 21.52 mm to 28.85 mm with the fixes read \
           again (29.87 mm with the rows written twice), the detection error from 10.30 to \
           17.97 mm (19.33), and the share of the outputs at the stops within 5 cm from 95.5 \
           to 85.6 % (84.5 %)",
          // "Gross fixes" gives the clean log's figures of this run beside the zeros'.
          "(21.52 mm on `f/uwb.csv`, \"Repeated fixes\" below)",
          "at the stops within 5 cm (95.5 %)"],
    ),
    (
        "| grep vo_err",
        &["| vo_err_axis_mm | 14.18 |"],
        &["14.18 mm (`vo_var_m2 = 2.0e-4`)"],
    ),
];

/// The README's summary of `compare` on the labyrinth log (under "Every method at once"),
/// its rows at β = 30 mm, held to the table `compare` printed (`printed`): each README
/// row's stop error, truth RMSE and difference from row 1, to the README's one decimal.
fn check_compare_summary(printed: &str, readme: &str) {
    let summary = table_under(readme, "| method (β = 30 mm where it applies) |");
    // compare's rows, each by its cells (column 3: β).
    let cells: Vec<Vec<&str>> = printed
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| method"))
        .map(|l| l.split('|').map(str::trim).collect())
        .collect();
    let rows: Vec<&Vec<&str>> = (cells.iter())
        .filter(|c| c[3] == "30" || c[3].is_empty())
        .collect();
    assert_eq!(
        rows.len(),
        summary.len(),
        "compare's rows at β = 30 mm:\n{printed}"
    );
    // One decimal, a half rounded up as a reader rounds compare's three (641.250 reads
    // 641.3), a negative with the README's minus sign.
    let mm = |v: &str| -> String {
        let v: f64 = v.parse().expect("a number");
        let t = format!("{:.1}", (v.abs() * 10.0).round() / 10.0);
        if v < 0.0 {
            format!("−{t}")
        } else {
            t
        }
    };
    for (row, line) in rows.iter().zip(&summary) {
        let name = match row[2] {
            "hover-anchored" => format!("{}, hover-anchored", row[1]),
            _ => row[1].to_string(),
        };
        assert!(
            line.starts_with(&format!("| {name}")),
            "README.md's row {line:?} is not {name}'s"
        );
        let delta = match row[15] {
            "" => " |".to_string(),
            d => {
                let d = mm(d);
                let d = if d.starts_with('−') {
                    d
                } else {
                    format!("+{d}")
                };
                format!(" {d} ± {}; {} |", mm(row[16]), row[17])
            }
        };
        let want = format!(" | {} | {} |{delta}", mm(row[4]), mm(row[9]));
        assert!(
            line.ends_with(&want),
            "README.md's row {line:?} should end {want:?} (compare: {row:?})"
        );
        logged(line);
    }
    // The rows at β = 60 mm against their β = 30 mm rows: the largest change of a stop
    // error or a truth RMSE, which the paragraph after the table bounds.
    let value = |c: &str| c.parse::<f64>().expect("a number");
    let mut pairs = 0;
    let mut largest = 0.0f64;
    for r60 in cells.iter().filter(|c| c[3] == "60") {
        let r30 = (cells.iter())
            .find(|c| c[3] == "30" && c[1..3] == r60[1..3])
            .unwrap_or_else(|| panic!("no β = 30 mm row for {r60:?}"));
        for k in [4, 9] {
            largest = largest.max((value(r60[k]) - value(r30[k])).abs());
        }
        pairs += 1;
    }
    assert!(pairs >= 2, "rows at β = 60 mm:\n{printed}");
    readme_says(&[format!(
        "β = 60 mm moves no stop error and no truth RMSE by more than {} mm here",
        round_text(&format!("{largest:.3}"), 1)
    )]);
}

/// The README's table of self-corrective's stop error by §5 window ("The window of a
/// sparse UWB's fits"), held to the two `tune.csv` files its block writes (`tune-w10`,
/// `tune-w27` in `dir`): every figure as the file has it, the best of each row in bold,
/// and the paired differences and shares the paragraph after it gives.
fn check_window_table(dir: &std::path::Path, readme: &str) {
    // The row of `tune-{rate}/tune.csv` at β and W, by column name.
    let tune = |rate: &str| std::fs::read_to_string(dir.join(format!("tune-{rate}/tune.csv")));
    let (w10, w27) = (
        tune("w10").expect("tune-w10"),
        tune("w27").expect("tune-w27"),
    );
    let (w10, w27) = (csv_rows(&w10), csv_rows(&w27));
    let row = |rate: &str, beta: &str, window: &str| -> HashMap<String, String> {
        let rows = if rate == "w10" { &w10 } else { &w27 };
        rows.iter()
            .find(|r| r["beta_mm"] == beta && r["window_s"] == window)
            .cloned()
            .unwrap_or_else(|| panic!("no β = {beta}, W = {window} in tune-{rate}"))
    };
    let table = table_under(
        readme,
        "| W (s) | 0.5 (SPEC) | 0.6 | 0.7 | 0.8 | 0.9 | 1.0 |",
    );
    assert_eq!(table.len(), 4, "four rows: {table:?}");
    let windows = ["0.5", "0.6", "0.7", "0.8", "0.9", "1"];
    for line in table {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let (rate, beta) = match cells[1] {
            "UWB 10 Hz, β = 30 mm" => ("w10", "30"),
            "UWB 10 Hz, β = 60 mm" => ("w10", "60"),
            "UWB 27 Hz, β = 30 mm" => ("w27", "30"),
            "UWB 27 Hz, β = 60 mm" => ("w27", "60"),
            other => panic!("a row of the table of windows: {other:?}"),
        };
        let figures: Vec<String> = windows
            .iter()
            .map(|w| row(rate, beta, w)["stop_err_mean_mm"].clone())
            .collect();
        let value = |f: &String| f.parse::<f64>().expect("a number");
        let best = figures
            .iter()
            .min_by(|x, y| value(x).total_cmp(&value(y)))
            .expect("six figures");
        for (cell, figure) in cells[2..8].iter().zip(&figures) {
            let want = if figure == best {
                format!("**{figure}**")
            } else {
                figure.clone()
            };
            assert_eq!(*cell, want, "README.md's {line:?} against tune-{rate}");
        }
        logged(line);
    }
    let f = |r: &HashMap<String, String>, k: &str| -> f64 { r[k].parse().expect(k) };
    let told = |r: &HashMap<String, String>| match r["stop_err_vs_best_told_apart"].as_str() {
        "yes" => "told apart",
        _ => "not told apart",
    };
    let (spec10, best10) = (row("w10", "60", "0.5"), row("w10", "60", "0.7"));
    let w27 = row("w27", "60", "0.6");
    let said = [
        format!(
            "SPEC's 0.5 s is {:.1} ± {:.1} mm worse at β = 60 mm flight by flight, {}",
            f(&spec10, "stop_err_vs_best_mm"),
            f(&spec10, "stop_err_vs_best_se_mm"),
            told(&spec10)
        ),
        format!(
            "its share of the outputs at the stops within 5 cm is {:.1} % against {:.1} %",
            f(&spec10, "stop_within_pct"),
            f(&best10, "stop_within_pct")
        ),
        format!(
            "(0.6 s: +{:.1} ± {:.1} mm, {})",
            f(&w27, "stop_err_vs_best_mm"),
            f(&w27, "stop_err_vs_best_se_mm"),
            told(&w27)
        ),
    ];
    readme_says(&said);
}

pub(crate) use crate::readme_text::{logged, one_line, readme_says};

/// The README's shell blocks (```sh), as a user copies them: every one runs, in order, in
/// one folder (later blocks use the files of earlier ones, as the README says), with
/// `cargo run --release --` and `target/release/scfuse` standing for the binary under
/// test, and no scfuse command in them fails; what the README quotes them as printing
/// ([`QUOTED`]) and the figures it gives of their runs ([`FIGURES`], and the tables of
/// `compare` and of the §5 windows) are what they print. Left out: the two commands of the README's top (the demo
/// runs here in another block; the tests would run themselves), and the blocks that need
/// what is not here: a user's own Pozyx and T265 exports, the drone's serial devices,
/// valgrind.
#[test]
fn every_shell_block_of_the_readme_runs() {
    let readme = read("README.md");
    let root = env!("CARGO_MANIFEST_DIR");
    let d = Scratch::new("docs-shell");
    for dir in ["tests", "examples"] {
        std::os::unix::fs::symlink(format!("{root}/{dir}"), d.path(dir)).expect("symlink");
    }
    let bin = env!("CARGO_BIN_EXE_scfuse");
    let blocks: Vec<&str> = readme
        .split("```sh\n")
        .skip(1)
        .filter_map(|rest| rest.split_once("```").map(|(b, _)| b))
        .collect();
    let needs_what_is_not_here = ["cargo test", "pozyx.csv --t0", "/dev/tty", "valgrind"];
    let (mut ran, mut quoted, mut figured) = (0, 0, 0);
    let (mut compared, mut windowed) = (false, false);
    for block in &blocks {
        if needs_what_is_not_here.iter().any(|n| block.contains(n)) {
            continue;
        }
        // Through a mark, so that a binary under target/release is not replaced again.
        let script = block
            .replace("cargo run --release --", "\u{0}")
            .replace("target/release/scfuse", "\u{0}")
            .replace('\u{0}', bin);
        let o = std::process::Command::new("bash")
            .args(["-c", &script])
            .current_dir(&d.0)
            .output()
            .expect("run bash");
        let err = String::from_utf8_lossy(&o.stderr);
        let failed: Vec<&str> = err
            .lines()
            .filter(|l| l.starts_with("scfuse: error"))
            .collect();
        assert!(
            o.status.success() && failed.is_empty(),
            "this block of README.md fails ({}):\n{block}\n{}",
            o.status,
            failed.join("\n")
        );
        let printed = one_line(&format!("{}\n{err}", String::from_utf8_lossy(&o.stdout)));
        for (_, file, quote) in QUOTED.iter().filter(|q| block.contains(q.0)) {
            let printed = match file {
                Some(f) => one_line(&std::fs::read_to_string(d.path(f)).expect("its file")),
                None => printed.clone(),
            };
            assert!(
                printed.contains(quote),
                "this block of README.md does not print {quote:?}:\n{block}"
            );
            quoted += 1;
        }
        if block.contains("--out tune-w27") {
            check_window_table(&d.0, &readme);
            windowed = true;
        }
        if block.contains("compare --plan lab/hovers.csv") {
            check_compare_summary(&String::from_utf8_lossy(&o.stdout), &readme);
            compared = true;
        }
        for (_, rows, _) in FIGURES.iter().filter(|f| block.contains(f.0)) {
            for row in *rows {
                assert!(
                    printed.contains(row),
                    "this block of README.md does not print {row:?}:\n{block}"
                );
            }
            figured += 1;
        }
        ran += 1;
    }
    readme_says(&QUOTED.iter().map(|q| q.2).collect::<Vec<_>>());
    readme_says(&FIGURES.iter().flat_map(|f| f.2.iter()).collect::<Vec<_>>());
    assert_eq!(
        figured,
        FIGURES.len(),
        "every figure checked against its block"
    );
    assert!(
        compared && windowed,
        "the summaries of compare and of the windows checked against their blocks"
    );
    assert_eq!(
        quoted,
        QUOTED.len(),
        "every quote checked against its block"
    );
    assert!(
        ran >= 20 && ran + 4 == blocks.len(),
        "{ran} of {} blocks ran",
        blocks.len()
    );
}
