//! The README's figures of the `scfuse tune` runs its prose gives ("Tuning: `scfuse
//! tune`": the static test's threshold, hover anchoring), held to what those runs print and
//! write. The table of §5 windows, whose commands are a shell block, is held in `docs`.

use std::collections::HashMap;

use crate::docs::{logged, read, readme_says, table_under};
use crate::readme_demo::round_text;
use crate::util::{csv_rows, ok, scfuse, stdout, Scratch};

type Row = HashMap<String, String>;

/// `scfuse tune --trials 10 GRID --noise-order paper --rate-scale 1 --k1 25 --out NAME`
/// in `d` (10 worst-case flights, the paper's Q and R order read with rates in mm/s, K1 =
/// 25), which the README gives as `cargo run --release -- tune …`: what it prints and the
/// rows of its `tune.csv`.
fn tune(d: &Scratch, name: &str, grid: &[&str]) -> (String, Vec<Row>) {
    let mut args = vec!["--trials", "10"];
    args.extend_from_slice(grid);
    args.extend_from_slice(&["--noise-order", "paper", "--rate-scale", "1", "--k1", "25"]);
    readme_says(&[format!(
        "`cargo run --release -- tune {} --out {name}`",
        args.join(" ")
    )]);
    let out = d.s(name);
    let mut all = vec!["tune"];
    all.extend_from_slice(&args);
    all.extend_from_slice(&["--out", &out]);
    let o = scfuse(&all);
    let printed = stdout(&o);
    ok(o);
    (printed, csv_rows(&d.read(&format!("{name}/tune.csv"))))
}

fn value(r: &Row, key: &str) -> f64 {
    r[key]
        .parse()
        .unwrap_or_else(|_| panic!("{key} = {:?}", r[key]))
}

/// The row of `rows` with the least mean stop error among those `keep` takes.
fn best(rows: &[Row], keep: impl Fn(&Row) -> bool) -> &Row {
    rows.iter()
        .filter(|r| keep(r))
        .min_by(|a, b| value(a, "stop_err_mean_mm").total_cmp(&value(b, "stop_err_mean_mm")))
        .expect("a setting")
}

/// `tune`'s last line, the paired comparison of β = 30 and 60 mm at the best setting, as
/// the README words it: `−3.11 ± 1.95 mm, better at 30 mm on 5 of 10 flights, not told
/// apart`.
fn paired(printed: &str) -> String {
    let line = printed
        .lines()
        .find(|l| l.starts_with("β = 30 against 60 mm"))
        .unwrap_or_else(|| panic!("no paired comparison in:\n{printed}"));
    let (_, said) = line.split_once("): ").expect("its figures");
    let said = said.split(" (paired").next().expect("its verdict");
    said.replacen('-', "−", 1).replacen(": ", ", ", 1)
}

/// "The static test's threshold flips the β ranking": the best mean stop error at each
/// k_sig and β and the path RMSE of the best β = 30 mm setting, the best in bold; what the
/// paragraph after it reads there (β = 30 mm ahead at k_sig = 4 and 5 only, the path better
/// as k_sig grows), and the paired comparison `tune` prints.
#[test]
fn the_readme_gives_what_tune_prints_of_k_sig() {
    let d = Scratch::new("readme-tune-k");
    let (printed, rows) = tune(&d, "tune-k", &["--k-sig", "3,4,5"]);
    let ks = ["3", "4", "5"];
    let at = |k: &str, beta: &str| best(&rows, |r| r["k_sig"] == k && r["beta_mm"] == beta);
    let least = ks
        .iter()
        .flat_map(|k| [at(k, "30"), at(k, "60")])
        .map(|r| value(r, "stop_err_mean_mm"))
        .fold(f64::INFINITY, f64::min);
    let cell = |r: &Row| {
        let s = r["stop_err_mean_mm"].clone();
        if value(r, "stop_err_mean_mm") == least {
            format!("**{s}**")
        } else {
            s
        }
    };
    let want: Vec<String> = ks
        .iter()
        .map(|k| {
            let label = if *k == "3" { "3 (SPEC)" } else { k };
            let (b30, b60) = (at(k, "30"), at(k, "60"));
            format!(
                "| {label} | {} | {} | {} |",
                cell(b30),
                cell(b60),
                b30["rmse_path_mm"]
            )
        })
        .collect();
    let readme = read("README.md");
    let table = table_under(
        &readme,
        "| k_sig | β = 30 mm | β = 60 mm | path RMSE at the best β = 30 setting |",
    );
    assert_eq!(table, want, "README.md's table of k_sig against tune-k");
    want.iter().for_each(|r| logged(r));
    // "At k_sig = 4 and 5 the best setting at β = 30 mm beats the best at β = 60 mm, as in
    // the paper, and the path improves as k_sig grows."
    for k in ks {
        let ahead = value(at(k, "30"), "stop_err_mean_mm") < value(at(k, "60"), "stop_err_mean_mm");
        assert_eq!(ahead, k != "3", "k_sig = {k}: β = 30 mm ahead?");
    }
    let path: Vec<f64> = ks
        .iter()
        .map(|k| value(at(k, "30"), "rmse_path_mm"))
        .collect();
    assert!(path.windows(2).all(|w| w[1] < w[0]), "{path:?}");
    readme_says(&[format!(
        "compares the best setting (k_sig = {}) at both β on the same 10 flights, {}",
        best(&rows, |_| true)["k_sig"],
        paired(&printed)
    )]);
}

/// "Hover anchoring in `tune`": the eight anchored settings ranked first, the best of each
/// β with its α against SPEC's output, and the path RMSE at the best β = 60 mm settings.
#[test]
fn the_readme_gives_what_tune_prints_of_the_hover_anchor() {
    let d = Scratch::new("readme-tune-h");
    let (_, rows) = tune(&d, "tune-h", &["--hover-anchor", "false,true"]);
    assert_eq!(rows.len(), 16, "four α, two β, anchored or not");
    assert!(
        rows[..8].iter().all(|r| r["hover_anchor"] == "true"),
        "the anchored settings first: {rows:?}"
    );
    let at = |anchored: &str, beta: &str| {
        best(&rows, |r| {
            r["hover_anchor"] == anchored && r["beta_mm"] == beta
        })
    };
    let mm = |r: &Row, key: &str| round_text(&r[key], 2);
    let (a30, a60, s30, s60) = (
        at("true", "30"),
        at("true", "60"),
        at("false", "30"),
        at("false", "60"),
    );
    readme_says(&[format!(
        "ranks the eight anchored settings first. The best anchored setting reaches {} mm at β \
         = 30 mm (α = {} mm) and {} mm at β = 60 mm (α = {} mm), against {} and {} mm for \
         SPEC's output; the path RMSE falls from {} to {} mm at the best β = 60 mm setting.",
        mm(a30, "stop_err_mean_mm"),
        a30["alpha_mm"],
        mm(a60, "stop_err_mean_mm"),
        a60["alpha_mm"],
        mm(s30, "stop_err_mean_mm"),
        mm(s60, "stop_err_mean_mm"),
        mm(s60, "rmse_path_mm"),
        mm(a60, "rmse_path_mm"),
    )]);
}
