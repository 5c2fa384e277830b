//! Real data, end to end: a vendored 20 s slice of the cuhksz-trolley dataset (MIT; see
//! tests/data/cuhksz-trolley/SOURCE.md). Raw UWB ranges of tag 0 are multilaterated by
//! `scfuse import ranges`, filtered by `scfuse fuse --method ctra-uwb`, and both are scored
//! against the tag position computed from the motion-capture pose and the tag's lever arm.

use crate::readme_text::{architecture_says, extent, range, readme_says, thousands};
use crate::util::{
    eval_value, fuse, noise_axes, number_between, ok, scfuse, stderr, stdout, uwb_noise_line,
    Scratch,
};
use scfuse_core::io::{self, TruthSample};
use scfuse_core::metrics::truth_at;

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/cuhksz-trolley");
/// Tag 0's lever arm in the body frame (m), from the dataset's README.
const LEVER_M: (f64, f64) = (-0.0689, -0.1423);
/// The first UWB row: both logs are imported with this origin (`--t0`).
const T0: &str = "2022-08-15 9:37:27.039";

/// Truth: the rigid body's centroid from the motion capture, imported with
/// `scfuse import csv` (wall-clock times, metres). The tag is 16 cm from it; the lever arm
/// is not applied, because with the dataset's documented quaternion convention turning it by
/// the body's yaw makes the agreement with UWB worse, not better (the body frame is flipped,
/// |q_w| ≈ 0, and its convention is uncertain). The tolerances below include the arm.
fn centroid_truth(d: &Scratch) -> Vec<TruthSample> {
    let mocap = format!("{DIR}/motion_capture_dynamic_exp_mid_20s.csv");
    let out = d.s("truth.csv");
    let e = ok(scfuse(&[
        "import", "csv", &mocap, "--map", "t_s=time", "--map", "x_m=x", "--map", "y_m=y", "--t0",
        T0, "--out", &out,
    ]));
    assert!(e.contains("wall-clock"));
    io::read_truth("truth.csv", &d.read("truth.csv")).expect("truth")
}

fn errors(samples: &[(f64, scfuse_core::P2)], truth: &[TruthSample]) -> Vec<f64> {
    let mut e: Vec<f64> = samples
        .iter()
        .filter_map(|&(t, p)| truth_at(truth, t).map(|tr| (p - tr).norm()))
        .collect();
    e.sort_by(f64::total_cmp);
    e
}

fn pct(v: &[f64], p: f64) -> f64 {
    v[((v.len() - 1) as f64 * p) as usize]
}

/// Tag 0's fixes of `input`, a ranges file of this dataset (one row per epoch), imported
/// into `out` of `d` with the `extra` arguments.
fn import_tag0(d: &Scratch, input: &str, out: &str, extra: &[&str]) -> Vec<scfuse_core::UwbSample> {
    let (a, o) = (format!("{DIR}/anchors.csv"), d.s(out));
    let mut args = vec![
        "import",
        "ranges",
        input,
        "--anchors",
        &a,
        "--layout",
        "wide",
        "--tags",
        "3",
        "--tag",
        "0",
        "--out",
        &o,
    ];
    args.extend(extra);
    ok(scfuse(&args));
    io::read_uwb(out, &d.read(out)).expect("imported log")
}

/// [`import_tag0`] of the dynamic slice, copied to `uwb_in.csv` (where a test may corrupt
/// it first), on the motion capture's time origin.
fn import(d: &Scratch, out: &str, extra: &[&str]) -> Vec<scfuse_core::UwbSample> {
    let input = d.path("uwb_in.csv");
    if !input.exists() {
        std::fs::copy(format!("{DIR}/UWB_dynamic_exp_mid_20s.csv"), &input).expect("copy");
    }
    let mut args = vec!["--t0", T0];
    args.extend(extra);
    import_tag0(d, &input.display().to_string(), out, &args)
}

#[test]
fn multilaterated_and_filtered_tag_track_matches_motion_capture() {
    let d = Scratch::new("real-trolley");
    let truth = centroid_truth(&d);
    let raw = import(&d, "uwb.csv", &[]);
    assert_eq!(raw.len(), 2000, "one fix per epoch");
    let e_raw = errors(
        &raw.iter()
            .map(|u| (u.t_s, u.p_world_mm))
            .collect::<Vec<_>>(),
        &truth,
    );
    // The tolerance comes from the data: multilateration inside the anchors' hull errs by
    // about the ranges' own inconsistency, the RMS residual of each fix (its quality), and
    // the truth is the centroid, one lever arm away from the tag.
    let mut q: Vec<f64> = raw.iter().filter_map(|u| u.quality).collect();
    q.sort_by(f64::total_cmp);
    let lever = 1000.0 * LEVER_M.0.hypot(LEVER_M.1);
    let (med_err, med_q) = (pct(&e_raw, 0.5), pct(&q, 0.5));
    assert!(
        med_err <= med_q + lever,
        "median error {med_err:.0} mm vs range residual {med_q:.0} + lever arm {lever:.0} mm"
    );
    let p95 = pct(&e_raw, 0.95);
    assert!(p95 <= 2.0 * (med_q + lever), "p95 {p95:.0} mm");

    // End to end through the CTRA filter: better than the raw fixes against the truth.
    let plan = uwb_only(&d);
    let mut rmse = Vec::new();
    for m in ["uwb", "ctra-uwb"] {
        let out = format!("fused-{m}.csv");
        ok(fuse(&d, &["--method", m, "--out", &d.s(&out)]));
        rmse.push(rmse_truth(&d, &plan, &d.s("truth.csv"), &out));
    }
    assert!(
        rmse[1] < rmse[0],
        "filtered {:.1} mm vs raw {:.1} mm",
        rmse[1],
        rmse[0]
    );
}

#[test]
fn outlier_rejection_removes_injected_gross_range_errors() {
    // Corrupt 5 % of tag 0's ranges by +2 m (a reflection): with rejection the fixes stay
    // near the clean ones; without it they are dragged.
    let d = Scratch::new("real-outliers");
    let clean = std::fs::read_to_string(format!("{DIR}/UWB_dynamic_exp_mid_20s.csv")).expect("uwb");
    let mut k = 0u64;
    let corrupt: String = clean
        .lines()
        .map(|l| {
            let mut f: Vec<String> = l.split(',').map(str::to_string).collect();
            for (i, cell) in f.iter_mut().enumerate().skip(1) {
                k = k
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                if (i - 1) % 3 == 0 && !cell.is_empty() && (k >> 33).is_multiple_of(20) {
                    *cell = format!("{:.2}", cell.parse::<f64>().expect("range") + 2.0);
                }
            }
            f.join(",") + "\n"
        })
        .collect();
    std::fs::write(d.path("uwb_in.csv"), corrupt).expect("write");
    let truth = centroid_truth(&d);
    let with = import(&d, "with.csv", &[]);
    let without = import(&d, "without.csv", &["--reject-mm", "1e9"]);
    let e = |s: &[scfuse_core::UwbSample]| {
        errors(
            &s.iter().map(|u| (u.t_s, u.p_world_mm)).collect::<Vec<_>>(),
            &truth,
        )
    };
    let (ew, eo) = (e(&with), e(&without));
    assert!(
        pct(&ew, 0.95) < 0.7 * pct(&eo, 0.95),
        "p95 with rejection {:.0} mm, without {:.0} mm",
        pct(&ew, 0.95),
        pct(&eo, 0.95)
    );
}

#[test]
fn the_real_pozyx_export_imports() {
    let d = Scratch::new("real-pozyx");
    let input = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/data/sdu-pozyx-occupant/raw_uwbtags.csv"
    );
    let input = if std::path::Path::new(input).exists() {
        input.to_string()
    } else {
        // A fresh clone has ../shared beside it; inside the repository the slice of
        // tests/data is the same file's first lines.
        format!(
            "{}/tests/data/sdu-pozyx-occupant/raw_uwbtags_head.csv",
            env!("CARGO_MANIFEST_DIR")
        )
    };
    let e = ok(scfuse(&[
        "import",
        "pozyx",
        &input,
        "--out",
        &d.s("uwb.csv"),
    ]));
    let u = io::read_uwb("uwb.csv", &d.read("uwb.csv")).expect("SPEC log");
    assert!(u.len() > 50, "{}", u.len());
    assert_eq!(u[0].t_s, 0.0);
    assert!(u.windows(2).all(|w| w[1].t_s >= w[0].t_s));
    assert!(e.contains("samples written"), "{e}");
}

/// Beyond SPEC: `inspect` reads a genuine Pozyx export's noise, at its 5.4 Hz (five fixes
/// span 0.74 s, past the §5 window it reads a denser UWB over), along each axis: this
/// occupant's tag is about three times as noisy along x as along y, which it says.
#[test]
fn inspect_reads_the_real_pozyxs_noise_along_each_axis() {
    let d = Scratch::new("real-pozyx-noise");
    // `inspect`'s noise line for the Pozyx export `input`, and its σ along x and y.
    let noise = |input: &str, name: &str| {
        ok(scfuse(&["import", "pozyx", input, "--out", &d.s(name)]));
        let line = uwb_noise_line(&d.s(name));
        let xy = noise_axes(&line);
        (line, xy)
    };
    let head = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/sdu-pozyx-occupant/raw_uwbtags_head.csv"
    );
    let (line, (x, y)) = noise(head, "head.csv");
    assert!(x > 2.5 * y && y > 15.0, "{line}");
    let ratio = number_between(
        &line,
        "mm; each fix against the median of its four neighbours): ",
        ' ',
    );
    assert!((ratio - x / y).abs() < 0.06, "{line}");
    assert!(
        line.contains(" times as noisy along x as along y"),
        "{line}"
    );
    let j: serde_json::Value = serde_json::from_str(&stdout(&scfuse(&[
        "inspect",
        "--uwb",
        &d.s("head.csv"),
        "--json",
    ])))
    .expect("JSON");
    let axes = &j["uwb_sigma_axes_mm"];
    assert!((axes[0].as_f64().expect("x") - x).abs() < 0.05, "{j}");
    assert!((axes[1].as_f64().expect("y") - y).abs() < 0.05, "{j}");
    // The whole export, as "Sparse UWB" in the README has it.
    let whole = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/data/sdu-pozyx-occupant/raw_uwbtags.csv"
    );
    let (line, (x, y)) = noise(whole, "whole.csv");
    assert!(x > 2.5 * y, "{line}");
    readme_says(&[format!(
        "reads its noise at {x:.1} mm along x and {y:.1} mm along y, three times as much along x"
    )]);
    architecture_says(&[format!("is {x:.1} mm noisy along x and {y:.1} mm along y")]);
}

/// Beyond SPEC: the genuine Pozyx export repeats no fix, and the dataset authors' join of
/// the same tag's fixes onto a people counter's clock (the first 200 rows of
/// `XOVIS_UWB.csv`, each counter row given the nearest fix) repeats 40 of 200. `inspect`
/// counts and warns about those, and not about the export; `fuse` warns the same way, and
/// with `ekf.skip_repeats` skips them, saying how many.
#[test]
fn a_real_uwb_log_joined_onto_another_clock_is_told_by_its_repeated_fixes() {
    let d = Scratch::new("real-repeats");
    let sdu = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/sdu-pozyx-occupant");
    ok(scfuse(&[
        "import",
        "csv",
        &format!("{sdu}/XOVIS_UWB_head.csv"),
        "--delimiter",
        ";",
        "--kind",
        "uwb",
        "--map",
        "t_ms=XOVIS_TIME",
        "--map",
        "x_mm=UWB_X",
        "--map",
        "y_mm=UWB_Y",
        "--out",
        &d.s("joined.csv"),
    ]));
    ok(scfuse(&[
        "import",
        "pozyx",
        &format!("{sdu}/raw_uwbtags_head.csv"),
        "--out",
        &d.s("export.csv"),
    ]));
    let inspect = |log: &str| stdout(&scfuse(&["inspect", "--uwb", &d.s(log)]));
    let joined = inspect("joined.csv");
    assert!(
        joined.contains(
            "uwb repeats: 40 fixes repeat the position of the fix before them exactly (32 at a \
             later time, 8 at the same time)"
        ) && joined.contains("warning: 40 of 200 UWB fixes (20 %) repeat"),
        "{joined}"
    );
    let j: serde_json::Value = serde_json::from_str(&stdout(&scfuse(&[
        "inspect",
        "--uwb",
        &d.s("joined.csv"),
        "--json",
    ])))
    .expect("json");
    assert_eq!(j["uwb_repeats"]["later"], 32, "{j}");
    assert_eq!(j["uwb_repeats"]["same_time"], 8, "{j}");
    let export = inspect("export.csv");
    assert!(
        export.contains("0 repeated times")
            && !export.contains("uwb repeats")
            && !export.contains("repeat the position"),
        "{export}"
    );
    std::fs::write(d.path("plan.csv"), "0,0\n1000,0\n").expect("plan");
    std::fs::write(d.path("vo.csv"), "t_s,x_mm,y_mm\n0,0,0\n").expect("vo");
    std::fs::write(d.path("skip.toml"), "[ekf]\nskip_repeats = true\n").expect("config");
    let run = |extra: &[&str]| {
        let (p, u, v, o) = (
            d.s("plan.csv"),
            d.s("joined.csv"),
            d.s("vo.csv"),
            d.s("fused.csv"),
        );
        let mut args = vec![
            "fuse", "--plan", &p, "--uwb", &u, "--vo", &v, "--method", "ctra-uwb", "--out", &o,
        ];
        args.extend_from_slice(extra);
        let e = ok(scfuse(&args));
        (e, d.read("fused.csv").lines().count() - 1)
    };
    let (spec, rows) = run(&[]);
    assert!(spec.contains("40 of 200 UWB fixes (20 %) repeat"), "{spec}");
    assert_eq!(rows, 200, "SPEC: a row a fix");
    let skip = d.s("skip.toml");
    let (skipped, rows) = run(&["--config", &skip]);
    assert!(
        skipped.contains("40 UWB fixes skipped") && !skipped.contains("of 200 UWB fixes"),
        "{skipped}"
    );
    assert_eq!(rows, 160, "a row a fix taken");
}

const LABYRINTH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/tuc-labyrinth");

/// The numbers of the labyrinth file `name` whose lines start with `kind`, a line each.
fn labyrinth_lines(name: &str, kind: &str) -> Vec<Vec<f64>> {
    std::fs::read_to_string(format!("{LABYRINTH}/{name}"))
        .expect("labyrinth file")
        .lines()
        .filter(|l| l.starts_with(kind))
        .map(|l| {
            l.split_whitespace()
                .skip(1)
                .map(|v| v.parse().expect("number"))
                .collect()
        })
        .collect()
}

/// The labyrinth truth (`point2 t x_m y_m …`, on the ranges' clock).
fn labyrinth_truth() -> Vec<TruthSample> {
    labyrinth_lines("Indoor_UWB_GT.txt", "point2")
        .into_iter()
        .filter_map(|f| {
            (f.len() >= 3).then(|| TruthSample {
                t_s: f[0],
                p_world_mm: scfuse_core::p2(f[1] * 1000.0, f[2] * 1000.0),
                stop: None,
            })
        })
        .collect()
}

/// Imports the labyrinth's ranges (`uwb.csv`) and truth (`truth.csv`) into `d` as a user
/// would, checking what the importers report.
pub(crate) fn labyrinth(d: &Scratch) -> (Vec<scfuse_core::UwbSample>, Vec<TruthSample>) {
    let input = format!("{LABYRINTH}/Indoor_UWB_Input.txt");
    let e = ok(scfuse(&[
        "import",
        "ranges",
        "--layout",
        "sequential",
        &input,
        "--out",
        &d.s("uwb.csv"),
    ]));
    assert!(e.contains("233 rows read, 231 samples written"), "{e}");
    let fixes = io::read_uwb("uwb.csv", &d.read("uwb.csv")).expect("imported log");
    // The truth as a user imports it: headerless, blank-separated, columns by position.
    ok(scfuse(&[
        "import",
        "csv",
        &format!("{LABYRINTH}/Indoor_UWB_GT.txt"),
        "--no-header",
        "--delimiter",
        " ",
        "--map",
        "t_s=2",
        "--map",
        "x_m=3",
        "--map",
        "y_m=4",
        "--out",
        &d.s("truth.csv"),
    ]));
    let truth = io::read_truth("truth.csv", &d.read("truth.csv")).expect("truth");
    let reference = labyrinth_truth();
    assert_eq!(truth.len(), reference.len());
    for (a, b) in truth.iter().zip(&reference) {
        // SPEC §3 files hold µs and µm.
        assert!((a.t_s - b.t_s).abs() <= 1e-6 && (a.p_world_mm - b.p_world_mm).norm() <= 1e-3);
    }
    (fixes, truth)
}

/// The plan of the hovers of `truth.csv` in `d` (`plan --from-truth --min-hover-s 1`),
/// written to `out`.
fn hovers_of_the_truth(d: &Scratch, out: &str) {
    let truth = d.s("truth.csv");
    ok(scfuse(&[
        "plan",
        "--from-truth",
        &truth,
        "--min-hover-s",
        "1",
        "--out",
        out,
    ]));
}

/// The labyrinth as the README's block prepares both sensors: [`labyrinth`], its wheel
/// odometry dead-reckoned into `odo.csv` and the plan of the truth's hovers in
/// `hovers.csv` (`plan --from-truth --min-hover-s 1`); their paths (plan, odometry).
pub(crate) fn labyrinth_with_odometry(d: &Scratch) -> (String, String) {
    labyrinth(d);
    let (plan, odo) = (d.s("hovers.csv"), d.s("odo.csv"));
    hovers_of_the_truth(d, &plan);
    let input = format!("{LABYRINTH}/Indoor_UWB_Input.txt");
    ok(scfuse(&["import", "odometry", &input, "--out", &odo]));
    (plan, odo)
}

/// `scfuse eval`'s `rmse_truth_mm` of the fused file `fused` in `d`.
fn rmse_truth(d: &Scratch, plan: &str, truth: &str, fused: &str) -> f64 {
    let o = scfuse(&["eval", "--plan", plan, "--truth", truth, &d.s(fused)]);
    assert!(o.status.success(), "{}", stderr(&o));
    eval_value(&stdout(&o), "rmse_truth_mm")
}

/// The whole labyrinth log (vendored, CC BY-SA 4.0; see tests/data/tuc-labyrinth/SOURCE.md):
/// four anchors polled in turn while the robot drives at ~0.35 m/s. Every epoch with three
/// recent anchors gives a fix inside the anchors' 2.4 m square, within the ranges' own
/// error of the truth. An earlier importer moved each range's anchor by the velocity of
/// the last two fixes; that loop diverged on this log (140 epochs without a fix, the rest
/// kilometres away), which the first five lines of the unit test could not show.
#[test]
fn the_whole_labyrinth_log_multilaterates_within_the_ranges_error() {
    let d = Scratch::new("real-labyrinth");
    let (fixes, truth) = labyrinth(&d);
    let e = errors(
        &fixes
            .iter()
            .map(|u| (u.t_s, u.p_world_mm))
            .collect::<Vec<_>>(),
        &truth,
    );
    assert_eq!(e.len(), 231, "every fix lies in the truth's span");
    // The ranges themselves err by about +0.1 m (their mean against the truth's
    // distances) with a spread of the same size, and the oldest range of a fix is half a
    // second old at 0.35 m/s: a fix within 0.3 m at the median and 0.7 m at worst.
    let (med, max) = (pct(&e, 0.5), pct(&e, 1.0));
    assert!(
        med < 300.0 && max < 700.0,
        "median {med:.0} mm, max {max:.0} mm"
    );
    for u in &fixes {
        let p = u.p_world_mm;
        assert!(
            (-500.0..2900.0).contains(&p.x) && (-500.0..2900.0).contains(&p.y),
            "fix at {p} mm, outside the anchors' square"
        );
    }
    // The ranges read long against the truth's distances: the fixes' error is mostly a
    // bias (README, "Your own logs"), which is why filtering does not help on this log.
    let excess: Vec<f64> = labyrinth_lines("Indoor_UWB_Input.txt", "range2")
        .iter()
        .filter_map(|f| {
            let at = truth_at(&truth, f[0])?;
            let anchor = scfuse_core::p2(f[3] * 1000.0, f[4] * 1000.0);
            Some(f[1] * 1000.0 - (at - anchor).norm())
        })
        .collect();
    let bias = excess.iter().sum::<f64>() / excess.len() as f64;
    assert!(
        excess.len() > 200 && bias > 50.0,
        "mean range excess {bias:.0} mm"
    );
}

/// The labyrinth's fixes come at 7.8 Hz, so a §5 window of 0.5 s never holds more than 4
/// of them: with SPEC's fixed rule every fit is a minimal one, whose speed the filter takes
/// as exact. The default (`time.rate_adaptive`) measures x, y only once the window has
/// been filling for W and still holds 4 (`derive::FitLimits`), says
/// so on stderr, and the filtered track comes closer to the truth.
#[test]
fn at_a_sparse_rate_the_filter_skips_the_minimal_fits() {
    let d = Scratch::new("real-labyrinth-sparse");
    labyrinth(&d);
    uwb_only(&d);
    let spec = d.write("spec.toml", "[time]\nrate_adaptive = false\n");
    let truth = d.s("truth.csv");
    let plan = d.s("plan.csv");
    let mut rmse = Vec::new();
    let mut notes = Vec::new();
    for (name, extra) in [
        ("default", vec![]),
        ("spec", vec!["--config", spec.as_str()]),
    ] {
        let out = format!("fused-{name}.csv");
        let mut args = vec!["--method", "ctra-uwb", "--out"];
        let path = d.s(&out);
        args.push(&path);
        args.extend(extra);
        let e = ok(fuse(&d, &args));
        notes.push(
            e.contains("filtered on their position alone: their §5 window, filled, held only 4"),
        );
        rmse.push(rmse_truth(&d, &plan, &truth, &out));
    }
    // `fuse` says what the rule did, and says nothing with SPEC's windows.
    assert_eq!(notes, [true, false]);
    let [adaptive, spec] = rmse[..] else {
        unreachable!()
    };
    // 227.6 against 229.1 mm since the import stamps each fix with its ranges' mean time
    // (240.2 against 250.1 mm with the newest range's time, whose lag the minimal fits
    // made worse).
    assert!(
        adaptive < spec - 1.0,
        "default {adaptive:.1} mm, SPEC's fixed rule {spec:.1} mm"
    );
    readme_says(&[format!(
        "`ctra-uwb` errs by {adaptive:.1} mm RMS against the truth instead of {spec:.1} mm \
         with `time.rate_adaptive = false`"
    )]);
    architecture_says(&[format!(
        "({spec:.1} to {adaptive:.1} mm since the range import"
    )]);
}

/// The gross-fix gate beyond SPEC (`ekf.gate_k`, `examples/gate.toml`) on the two moving
/// real logs, `ctra-uwb` against their truth: the README's "Gross fixes" gives what it does
/// there (the trolley's track a little better, the labyrinth's a little worse: its
/// sequentially polled fixes err in runs, and the gate refuses good fixes after bad ones).
#[test]
fn the_gate_on_the_moving_real_logs() {
    let gate = format!("{}/examples/gate.toml", env!("CARGO_MANIFEST_DIR"));
    let with_and_without = |d: &Scratch| -> [f64; 2] {
        let plan = uwb_only(d);
        let truth = d.s("truth.csv");
        [vec![], vec!["--config", gate.as_str()]].map(|extra| {
            let out = d.s("fused.csv");
            let mut args = vec!["--method", "ctra-uwb", "--out", &out];
            args.extend(extra);
            ok(fuse(d, &args));
            rmse_truth(d, &plan, &truth, "fused.csv")
        })
    };
    let trolley = Scratch::new("real-gate-trolley");
    centroid_truth(&trolley);
    import(&trolley, "uwb.csv", &[]);
    let [t_plain, t_gated] = with_and_without(&trolley);
    let lab = Scratch::new("real-gate-labyrinth");
    labyrinth(&lab);
    let [l_plain, l_gated] = with_and_without(&lab);
    assert!(t_gated < t_plain && l_gated > l_plain);
    readme_says(&[format!(
        "goes from {t_plain:.1} to {t_gated:.1} mm RMS against the motion capture, but the \
         labyrinth log's `ctra-uwb` goes from {l_plain:.1} to {l_gated:.1} mm"
    )]);
    architecture_says(&[format!(
        "the trolley's moving slice improves from {t_plain:.1} to {t_gated:.1} mm RMS"
    )]);
}

/// "A facility's own axes" on a real log: the labyrinth's fixes, truth and plan turned by
/// five angles about the origin, `ctra-uwb` against the truth. With SPEC's ψ = 0 the error
/// depends on which way the axes point, and even on the rounding of the turned fixes;
/// with no initial course (`examples/no-initial-course.toml`) it is the same in every
/// frame and at either rounding. The trolley's dense fixes measure a course from their
/// first fits, and neither configuration moves its error.
#[test]
fn on_the_labyrinth_specs_initial_course_reads_the_axes() {
    let none = format!(
        "{}/examples/no-initial-course.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let d = Scratch::new("real-course-labyrinth");
    let (fixes, truth) = labyrinth(&d);
    d.write("vo.csv", "t_s,x_mm,y_mm\n0,0,0\n");
    // `ctra-uwb`'s error with SPEC's initial course and with none, on the log turned by
    // `theta` about the origin, its fixes rounded to `step_mm`.
    let turned = |theta: f64, step_mm: f64| -> [f64; 2] {
        let (s, c) = theta.sin_cos();
        let turn = |p: scfuse_core::P2| scfuse_core::p2(c * p.x - s * p.y, s * p.x + c * p.y);
        let round = |v: f64| (v / step_mm).round() * step_mm;
        let uwb: Vec<_> = fixes
            .iter()
            .map(|u| {
                let p = turn(u.p_world_mm);
                scfuse_core::UwbSample {
                    p_world_mm: scfuse_core::p2(round(p.x), round(p.y)),
                    ..*u
                }
            })
            .collect();
        let truth: Vec<_> = truth
            .iter()
            .map(|t| TruthSample {
                p_world_mm: turn(t.p_world_mm),
                ..*t
            })
            .collect();
        let plan: Vec<_> = [(0.0, 0.0), (1000.0, 0.0)]
            .map(|(x, y)| io::PlanStop {
                p_mm: turn(scfuse_core::p2(x, y)),
                hover_s: None,
            })
            .to_vec();
        d.write("uwb.csv", &io::write_uwb(&uwb));
        let truth_csv = d.write("turned-truth.csv", &io::write_truth(&truth));
        let plan_csv = d.write("plan.csv", &io::write_plan(&plan));
        [vec![], vec!["--config", none.as_str()]].map(|extra| {
            let out = d.s("fused.csv");
            let mut args = vec!["--method", "ctra-uwb", "--out", &out];
            let spec = extra.is_empty();
            args.extend(extra);
            let e = ok(fuse(&d, &args));
            // `fuse` says so where SPEC's course is drawn from the positions alone.
            let said = e.contains("SPEC's filter draws its course from the positions");
            assert_eq!(said, spec, "{e}");
            rmse_truth(&d, &plan_csv, &truth_csv, "fused.csv")
        })
    };
    // The filter itself, on the log as it is: SPEC's runs with negative speeds, a course
    // drawn from the positions; without a course none is held until a fit measures one.
    let speeds = |course| {
        let mut cfg = scfuse_core::Config::default();
        cfg.ekf.init_course = course;
        let mut t = scfuse_core::filter::Tracker::<1>::new(&cfg);
        let mut v = Vec::new();
        for u in &fixes {
            t.push(0, u.t_s, u.p_world_mm);
            let f = t.ekf().expect("initialised");
            v.push((f.s[scfuse_core::ekf::IV], f.course_known()));
        }
        v
    };
    use scfuse_core::config::InitCourse;
    let spec_v = speeds(InitCourse::Zero);
    assert!(
        spec_v.iter().filter(|(v, _)| *v < 0.0).count() > 10,
        "{spec_v:?}"
    );
    let none_v = speeds(InitCourse::Unknown);
    assert!(
        none_v.iter().all(|&(v, known)| known || v == 0.0),
        "{none_v:?}"
    );
    assert!(none_v.iter().any(|&(_, known)| !known), "{none_v:?}");
    let angles = [
        0.0_f64,
        0.65,
        std::f64::consts::FRAC_PI_2,
        std::f64::consts::PI,
        -1.2,
    ];
    // The files hold µm; the fixes rounded to them.
    let runs: Vec<[f64; 2]> = angles.iter().map(|&a| turned(a, 0.001)).collect();
    let (spec, without): (Vec<f64>, Vec<f64>) = runs.iter().map(|r| (r[0], r[1])).unzip();
    let ((spec_lo, spec_hi), (none_lo, none_hi)) = (extent(&spec), extent(&without));
    println!(
        "labyrinth, ctra-uwb, five frames: {} mm with SPEC's initial course, {} mm with none",
        range(&spec, 1),
        range(&without, 1)
    );
    // The runs without a course differ by the rounding of the turn alone.
    assert!(none_hi - none_lo < 0.05, "{without:?}");
    assert!(spec_hi - spec_lo > 5.0, "{spec:?}");
    // The second frame again, its fixes rounded to 0.1 mm instead of 1 µm.
    let coarse = turned(angles[1], 0.1);
    println!(
        "the frame at {} rad, fixes to 0.1 mm: {:.1} mm with SPEC's initial course, {:.1} mm \
         with none",
        angles[1], coarse[0], coarse[1]
    );
    assert!(
        (coarse[0] - runs[1][0]).abs() > 0.5,
        "{coarse:?} {:?}",
        runs[1]
    );
    assert!(
        (coarse[1] - runs[1][1]).abs() < 0.05,
        "{coarse:?} {:?}",
        runs[1]
    );
    // The angles as the README gives them, in whole degrees.
    let degrees: Vec<String> = angles[1..]
        .iter()
        .map(|a| format!("{:.0}°", a.to_degrees()).replace('-', "−"))
        .collect();
    readme_says(&[
        format!(
            "by five angles (0, {}, {}, {} and {})",
            degrees[0], degrees[1], degrees[2], degrees[3]
        ),
        format!(
            "from {spec_lo:.1} to {spec_hi:.1} mm RMS against the truth with SPEC's ψ = 0, \
             and {none_hi:.1} mm in every frame without an initial course"
        ),
        format!(
            "the fixes of the frame at {} rounded to 0.1 mm instead of 1 µm read {:.1} mm \
             instead of {:.1} with SPEC's, and {:.1} mm without a course",
            degrees[0], coarse[0], runs[1][0], coarse[1]
        ),
    ]);
    architecture_says(&[format!(
        "its error there depends on the frame ({spec_lo:.1} to {spec_hi:.1} mm over five; \
         {none_hi:.1} mm in each without a course;"
    )]);
    // The trolley, as it was logged.
    let trolley = Scratch::new("real-course-trolley");
    centroid_truth(&trolley);
    import(&trolley, "uwb.csv", &[]);
    let plan = uwb_only(&trolley);
    let truth = trolley.s("truth.csv");
    let [spec, none] = [vec![], vec!["--config", none.as_str()]].map(|extra| {
        let out = trolley.s("fused.csv");
        let mut args = vec!["--method", "ctra-uwb", "--out", &out];
        args.extend(extra);
        ok(fuse(&trolley, &args));
        rmse_truth(&trolley, &plan, &truth, "fused.csv")
    });
    println!("trolley, ctra-uwb: {spec:.1} mm with SPEC's initial course, {none:.1} mm with none");
    assert!((spec - none).abs() < 0.05, "{spec:.2} against {none:.2} mm");
}

/// Both sensors of the labyrinth: its wheel odometry, dead-reckoned by `import odometry`
/// and placed in the world by the frame fit, stands for the VO. It drifts by about a metre,
/// so at nearly every sample it disagrees with the filtered UWB by more than β, and
/// self-corrective outputs the filtered UWB: its error is the filter's, not the odometer's.
#[test]
fn with_a_drifting_odometer_self_corrective_keeps_to_the_filtered_uwb() {
    let d = Scratch::new("real-labyrinth-odometry");
    labyrinth(&d);
    let e = ok(scfuse(&[
        "import",
        "odometry",
        &format!("{LABYRINTH}/Indoor_UWB_Input.txt"),
        "--out",
        &d.s("vo.csv"),
    ]));
    assert!(e.contains("233 rows read, 233 samples written"), "{e}");
    // On its own clock, like the ranges; --t0 moves the origin of such a log too.
    let odo = io::read_vo("vo.csv", &d.read("vo.csv")).expect("vo");
    assert_eq!(odo.samples[0].t_s, 0.127944);
    let e = ok(scfuse(&[
        "import",
        "odometry",
        &format!("{LABYRINTH}/Indoor_UWB_Input.txt"),
        "--t0",
        "10",
        "--out",
        &d.s("vo10.csv"),
    ]));
    assert!(
        e.contains("times are seconds since --t0 10 (-9.872 to 19.902 s)"),
        "{e}"
    );
    // The plan from the truth's two hovers, the start and 13 s in (7.8 Hz truth: its
    // speed is taken over neighbouring samples).
    let plan = d.s("plan.csv");
    hovers_of_the_truth(&d, &plan);
    let stops = io::read_plan("plan.csv", &d.read("plan.csv")).expect("plan");
    let at = [(1652.0, 2219.0), (1934.0, 2208.0)];
    assert_eq!(stops.len(), 2);
    for (s, (x, y)) in stops.iter().zip(at) {
        assert!(
            (s.p_mm - scfuse_core::p2(x, y)).norm() < 10.0,
            "{:?}",
            s.p_mm
        );
    }
    let cfg = d.write("fit.toml", "[correction]\nvo_frame = \"estimate\"\n");
    let truth = d.s("truth.csv");
    let mut rmse = Vec::new();
    for m in ["vo", "ctra-uwb", "self-corrective"] {
        let out = format!("fused-{m}.csv");
        let e = ok(fuse(
            &d,
            &["--method", m, "--config", &cfg, "--out", &d.s(&out)],
        ));
        assert!(e.contains("VO frame fitted"), "{e}");
        // The odometry drifts: its fit leaves more than the track's own spread, said.
        let rms = number_between(&e, "the VO frame fitted over the first 30 s leaves ", ' ');
        let spread = number_between(&e, "against the VO track's spread of ", ' ');
        assert!(rms > 1.2 * spread, "{e}");
        rmse.push(rmse_truth(&d, &plan, &truth, &out));
    }
    let [vo, filtered, sc] = rmse[..] else {
        unreachable!()
    };
    assert!(vo > 600.0, "the odometry alone: {vo:.0} mm");
    assert!(
        sc <= 1.1 * filtered && sc < 0.4 * vo,
        "self-corrective {sc:.0} mm, filtered UWB {filtered:.0} mm, odometry {vo:.0} mm"
    );
}

/// A plan of two stops 1 m apart and a VO of one sample at the origin, in `plan.csv` and
/// `vo.csv` of `d`, for a UWB-only log run by `fuse`; the plan's path.
pub(crate) fn uwb_only(d: &Scratch) -> String {
    d.write("vo.csv", "t_s,x_mm,y_mm\n0,0,0\n");
    d.write("plan.csv", "0,0\n1000,0\n")
}

/// Tag 0's fixes of the vendored static slice (`UWB_static_pos1_deg0_400rows.csv`),
/// imported into `uwb.csv` of `d`, and the mean of the good ones ([`good_mean`]).
fn static_fixes(d: &Scratch) -> (Vec<scfuse_core::UwbSample>, scfuse_core::P2) {
    let input = format!("{DIR}/UWB_static_pos1_deg0_400rows.csv");
    let uwb = import_tag0(d, &input, "uwb.csv", &[]);
    assert_eq!(uwb.len(), 400);
    let good_mean = good_mean(&uwb);
    (uwb, good_mean)
}

/// The mean of the fixes within 1 m of their coordinate-wise median: all but the log's one
/// gross fix.
fn good_mean(uwb: &[scfuse_core::UwbSample]) -> scfuse_core::P2 {
    let median = |f: fn(&scfuse_core::UwbSample) -> f64| {
        let mut v: Vec<f64> = uwb.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let centre = scfuse_core::P2::new(median(|u| u.p_world_mm.x), median(|u| u.p_world_mm.y));
    let (good, gross): (Vec<&scfuse_core::UwbSample>, Vec<_>) = uwb
        .iter()
        .partition(|u| (u.p_world_mm - centre).norm() < 1000.0);
    assert_eq!(gross.len(), 1, "the log's one gross fix");
    good.iter()
        .map(|u| u.p_world_mm)
        .fold(scfuse_core::P2::zeros(), |s, p| s + p)
        / good.len() as f64
}

/// Beyond SPEC, `correction.hover_anchor` on genuine static UWB: 400 epochs (5 s) of the
/// trolley standing still (tests/data/cuhksz-trolley, `UWB_static_pos1_deg0_400rows.csv`),
/// one fix of which is 4 m off, under a VO that hovers 40 mm from the UWB. The anchored
/// position must be the mean of the good fixes: the 4 m fix alone would move a plain mean
/// by about 13 mm, which `hover_anchor_reject_k = 0` (every fix kept) shows. Prints the figures
/// of the README's "Beyond the paper: hover anchoring", and holds the README to them.
#[test]
fn hover_anchor_ignores_a_gross_fix_of_a_real_static_log() {
    let d = Scratch::new("real-static-anchor");
    let (uwb, good_mean) = static_fixes(&d);
    let gross_t = uwb
        .iter()
        .find(|u| (u.p_world_mm - good_mean).norm() > 1000.0)
        .expect("the gross fix")
        .t_s;
    let t_end = uwb[uwb.len() - 1].t_s;
    // The VO: 200 Hz, still, 40 mm from the good mean; the plan: this stop and one 3 m on.
    let vo_at = good_mean + scfuse_core::P2::new(40.0, 0.0);
    let mut vo = String::from("t_s,x_mm,y_mm\n");
    for k in 0..=(t_end * 200.0) as usize {
        vo.push_str(&format!(
            "{:.3},{:.3},{:.3}\n",
            k as f64 / 200.0,
            vo_at.x,
            vo_at.y
        ));
    }
    d.write("vo.csv", &vo);
    d.write(
        "plan.csv",
        &format!(
            "x_mm,y_mm\n{:.1},{:.1}\n{:.1},{:.1}\n",
            good_mean.x,
            good_mean.y,
            good_mean.x + 3000.0,
            good_mean.y
        ),
    );
    // The anchored rows after the gross fix: their distance from the good mean.
    let after = |reject_k: &str| {
        let cfg = d.write(
            &format!("anchor-{reject_k}.toml"),
            &format!("[correction]\nhover_anchor = true\nhover_anchor_reject_k = {reject_k}\n"),
        );
        let out = format!("fused-{reject_k}.csv");
        ok(fuse(&d, &["--config", &cfg, "--out", &d.s(&out)]));
        let rows = io::read_fused(&out, &d.read(&out)).expect("fused");
        let late: Vec<f64> = rows
            .iter()
            .filter(|e| e.t_s > gross_t + 0.1 && e.source == scfuse_core::Source::Fused)
            .map(|e| (e.p_world_mm - good_mean).norm())
            .collect();
        assert!(late.len() > 100, "{} anchored rows", late.len());
        late.iter().copied().fold(0.0, f64::max)
    };
    let (robust, plain) = (after("3.0"), after("0.0"));
    eprintln!(
        "anchored rows after the 4 m fix, farthest from the good fixes' mean: {robust:.1} mm \
         with reject_k = 3, {plain:.1} mm with every fix kept"
    );
    assert!(
        robust < 2.0,
        "robust anchor {robust:.1} mm from the good fixes' mean"
    );
    assert!(plain > 6.0, "plain mean {plain:.1} mm (the gross fix kept)");
    readme_says(&[format!(
        "the anchored position stays within 2 mm of the mean of the good fixes ({robust:.1} \
         mm), where keeping every fix moves it by up to {plain:.1} mm"
    )]);
}

/// The static log's one gross fix, 4 m off between fixes a few millimetres apart, is said
/// as a spike by `fuse` for every method (beyond SPEC; README, "Gross fixes"); with the
/// gate on, the gate's own warning says it instead.
#[test]
fn fuse_says_the_real_static_logs_spike() {
    let d = Scratch::new("real-static-spike");
    static_fixes(&d);
    uwb_only(&d);
    let out = d.s("fused.csv");
    let said = "1 of 398 UWB fixes jumped away from the fix before them and back with the next, by up to 3966 mm";
    for m in ["ctra-uwb", "self-corrective", "uwb"] {
        let e = ok(fuse(&d, &["--method", m, "--out", &out]));
        assert!(e.contains(said), "{m}: {e}");
    }
    let gate = format!("{}/examples/gate.toml", env!("CARGO_MANIFEST_DIR"));
    let e = ok(fuse(
        &d,
        &["--method", "ctra-uwb", "--config", &gate, "--out", &out],
    ));
    assert!(
        !e.contains("jumped away") && e.contains("gross fix left out"),
        "{e}"
    );
}

/// The largest and the RMS distance of `points` from `centre` (mm).
fn spread(points: impl Iterator<Item = scfuse_core::P2>, centre: scfuse_core::P2) -> (f64, f64) {
    let (mut worst, mut sum_sq, mut n) = (0.0f64, 0.0, 0.0);
    for p in points {
        let e = (p - centre).norm();
        worst = worst.max(e);
        sum_sq += e * e;
        n += 1.0;
    }
    (worst, (sum_sq / n).sqrt())
}

/// Component A on the genuine static log, fixes at ~90 Hz with gaps of up to 0.95 s, one
/// fix 4 m off. SPEC's §5 rule (a full fit from 4 fixes) measures a speed of 4 m/s from 4
/// fixes 9 ms apart after a gap, and the filter, whose R trusts that speed, jumps 1 m:
/// `time.rate_adaptive = false` shows it. With the default, a fit waits until its fixes
/// span 1.5 nominal steps, and the track stays within the gross fix's pull; with
/// `ekf.gate_k = 5` the gross fix is left out too, with a warning, and the track stays
/// within a few cm of the good fixes' mean. Prints the figures of the README's "Dense
/// UWB" and "Gross fixes", and holds the README to them.
#[test]
fn the_filter_holds_a_real_static_log_at_its_rate() {
    let d = Scratch::new("real-static-filter");
    let (uwb, good_mean) = static_fixes(&d);
    uwb_only(&d);
    let worst = |name: &str, config: &str| {
        let cfg = d.write(&format!("{name}.toml"), config);
        let out = format!("{name}.csv");
        let o = fuse(
            &d,
            &[
                "--method",
                "ctra-uwb",
                "--config",
                &cfg,
                "--out",
                &d.s(&out),
            ],
        );
        // The times of the refused fixes, from the warnings.
        let warned: Vec<f64> = stderr(&o)
            .lines()
            .filter(|l| l.contains("gross fix left out"))
            .filter_map(|l| l.split("at ").nth(1)?.split(" s:").next()?.parse().ok())
            .collect();
        assert!(o.status.success(), "{}", stderr(&o));
        let said = stderr(&o).contains("their §5 window spanned less than 56 ms (UWB above 54 Hz");
        let rows = io::read_fused(&out, &d.read(&out)).expect("fused");
        assert_eq!(rows.len(), uwb.len());
        let (worst, rms) = spread(rows.iter().map(|e| e.p_world_mm), good_mean);
        eprintln!(
            "ctra-uwb, {name}: farthest {worst:.0} mm, RMS {rms:.1} mm from the good fixes' mean"
        );
        (worst, rms, warned, said)
    };
    let good = uwb
        .iter()
        .map(|u| u.p_world_mm)
        .filter(|p| (p - good_mean).norm() < 1000.0);
    let scatter = spread(good, good_mean).1;
    eprintln!("the good fixes: RMS {scatter:.1} mm from their mean");
    let (spec, spec_rms, _, spec_said) = worst("spec", "[time]\nrate_adaptive = false\n");
    let (adaptive, adaptive_rms, none, said) = worst("default", "");
    let (gated, gated_rms, warned, _) = worst("gated", "[ekf]\ngate_k = 5\n");
    // `fuse` says when the dense rule held fits back, and only then.
    assert!(said && !spec_said);
    assert!(spec > 500.0, "SPEC's rule: {spec:.0} mm");
    assert!(
        adaptive < 150.0 && none.is_empty(),
        "default: {adaptive:.0} mm"
    );
    assert!(gated < 40.0, "gated: {gated:.0} mm");
    // Every fix refused is far off (the good fixes scatter by 17 mm RMS), the 4 m one too.
    let off: Vec<f64> = warned
        .iter()
        .map(|&t| {
            let u = uwb
                .iter()
                .find(|u| (u.t_s - t).abs() < 5e-4)
                .expect("a fix");
            (u.p_world_mm - good_mean).norm()
        })
        .collect();
    eprintln!("refused by the gate: fixes {off:.0?} mm from the good fixes' mean");
    assert!(!off.is_empty() && off.len() <= 4, "{off:?}");
    assert!(off.iter().all(|&e| e > 150.0), "{off:?}");
    assert!(off.iter().any(|&e| e > 3000.0), "{off:?}");
    // The README's "Dense UWB" and "Gross fixes" give these figures.
    let near = off.iter().copied().fold(f64::INFINITY, f64::min);
    readme_says(&[
        format!(
            "Against the mean of the good fixes (all but the 4 m one, scattered by \
             {scatter:.0} mm RMS), SPEC's rule strays up to {spec:.0} mm (RMS {spec_rms:.0} \
             mm), the default up to {adaptive:.0} mm, the pull of the 4 m fix (RMS \
             {adaptive_rms:.0} mm)"
        ),
        format!(
            "it refuses the 4 m fix and one about {near:.0} mm off, and the track stays within \
             {gated:.0} mm of the good fixes' mean (RMS {gated_rms:.0} mm;"
        ),
    ]);
    assert_eq!(off.len(), 2, "the README names two fixes refused: {off:?}");
}

/// Beyond SPEC, on real fixes: the variance `stream --mavlink` sends for filtered UWB
/// (`ctra-uwb` here) against the error the truth shows, the mean squared error per axis
/// over the mean variance. SPEC's P understates it a thousandfold; `mavlink.uwb_var =
/// "consistent"` (P scaled to the innovations, plus the filter's lag) must bring the
/// labyrinth's within a factor of 2 in standard deviation (its truth is the tag's). The
/// trolley's truth is the body's centroid, 16 cm from the tag, an error no innovation
/// shows; there it must still be ten times nearer than P's.
#[test]
fn the_consistent_variance_follows_real_fixes() {
    use scfuse_core::config::UwbVar;
    use scfuse_core::metrics::{variance_fit, VarianceFit};
    let calibration = |fixes: &[scfuse_core::UwbSample], truth: &[TruthSample], v: UwbVar| {
        let mut cfg = scfuse_core::Config::default();
        cfg.mavlink.uwb_var = v;
        let vo = scfuse_core::io::VoLog {
            samples: vec![],
            has_reset: false,
        };
        let plan = [scfuse_core::p2(0.0, 0.0), scfuse_core::p2(1000.0, 0.0)];
        let out = scfuse_core::run::replay(scfuse_core::Method::CtraUwb, &cfg, &plan, fixes, &vo);
        // Both phases: these recordings have no plan of stops.
        let [a, b] = variance_fit(&out.estimates, truth, &[]);
        VarianceFit::plus(a, b).ratio().expect("a variance sent")
    };
    let d = Scratch::new("real-consistent-var");
    let (fixes, truth) = labyrinth(&d);
    let trolley = Scratch::new("real-consistent-var-trolley");
    let trolley_truth = centroid_truth(&trolley);
    let trolley_fixes = import(&trolley, "uwb.csv", &[]);
    let mut read = Vec::new();
    for (name, fixes, truth, most) in [
        ("labyrinth", &fixes, &truth, 4.0),
        ("trolley", &trolley_fixes, &trolley_truth, f64::INFINITY),
    ] {
        let p = calibration(fixes, truth, UwbVar::P);
        let c = calibration(fixes, truth, UwbVar::Consistent);
        eprintln!("{name}: error over variance {p:.0} with P, {c:.2} with \"consistent\"");
        assert!(p > 1000.0, "{name}: {p:.0} with P");
        assert!(c < most && c < p / 10.0, "{name}: {c:.2}, {p:.0} with P");
        read.push((p, c));
    }
    // The README's "The covariance sent".
    let [(lab_p, lab_c), (trolley_p, trolley_c)] = read[..] else {
        panic!("two recordings")
    };
    readme_says(&[
        format!(
            "the labyrinth's {} with P, {lab_c:.2} with `\"consistent\"`",
            thousands(lab_p)
        ),
        format!(
            "the trolley's {} and {trolley_c:.1} (601 at `c9eed31`)",
            thousands(trolley_p)
        ),
    ]);
    architecture_says(&[format!("the real labyrinth fixes {lab_c:.2} against")]);
}

/// ARCHITECTURE.md, item 15: SPEC §4's R for x and y raised together towards the noise the
/// fixes carry (`[ekf] r = [R, R, …]`, R = 25, the paper's, 100, 400 and 1000 mm²), held
/// to the truth of the simulated 12-minute flight, the labyrinth log and the cuhksz
/// trolley's 20 s slice and two whole runs (`../shared/data/cuhksz-trolley/Dynamic`).
/// Everywhere but the slice the filtered UWB, and on the flight self-corrective's stops,
/// get worse as R grows: R is a gain, not a noise model, and none is drawn per axis.
#[test]
fn r_raised_towards_the_noise_is_worse_on_the_whole_logs() {
    const RS: [u32; 4] = [25, 100, 400, 1000];
    let whole = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/data/cuhksz-trolley/Dynamic"
    );
    // `inspect`'s σ per axis of the UWB log `uwb`, rounded to a whole mm.
    let sigma = |uwb: &str| number_between(&uwb_noise_line(uwb), "σ ≈ ", ' ');
    // The config of R, in `d`.
    let config = |d: &Scratch, r: u32| {
        d.write(
            &format!("r{r}.toml"),
            &format!("[ekf]\nr = [{r}.0, {r}.0, 0.01, 0.01, 0.01, 0.09]\n"),
        )
    };
    // `ctra-uwb`'s RMS error against `truth.csv` of `d` at each R, on the logs of `d`
    // with the plan `plan`.
    let filtered = |d: &Scratch, plan: &str| -> Vec<f64> {
        let truth = d.s("truth.csv");
        (RS.iter())
            .map(|&r| {
                let (c, out) = (config(d, r), d.s("fused.csv"));
                ok(fuse(
                    d,
                    &["--method", "ctra-uwb", "--config", &c, "--out", &out],
                ));
                rmse_truth(d, plan, &truth, "fused.csv")
            })
            .collect()
    };
    let list = |v: &[f64]| format!("{:.1}, {:.1}, {:.1} and {:.1}", v[0], v[1], v[2], v[3]);
    let rising = |v: &[f64]| v.windows(2).all(|w| w[1] > w[0]);

    // The simulated flight: filtered UWB and self-corrective's stops.
    let sim = Scratch::new("real-r-sim");
    ok(scfuse(&[
        "simulate",
        "--scenario",
        concat!(env!("CARGO_MANIFEST_DIR"), "/examples/lab-12min.toml"),
        "--out",
        &sim.s("."),
    ]));
    let sim_sigma = sigma(&sim.s("uwb.csv"));
    let sim_filtered = filtered(&sim, &sim.s("plan.csv"));
    let sim_stops: Vec<f64> = (RS.iter())
        .map(|&r| {
            let (c, out, stops) = (config(&sim, r), sim.s("sc.csv"), sim.s("stops.csv"));
            ok(fuse(
                &sim,
                &["--config", &c, "--out", &out, "--stops", &stops],
            ));
            let (plan, truth) = (sim.s("plan.csv"), sim.s("truth.csv"));
            let o = scfuse(&[
                "eval", "--plan", &plan, "--truth", &truth, &out, "--stops", &stops,
            ]);
            let text = stdout(&o);
            ok(o);
            eval_value(&text, "stop_err_mean_mm")
        })
        .collect();

    let lab = Scratch::new("real-r-labyrinth");
    labyrinth(&lab);
    let lab_sigma = sigma(&lab.s("uwb.csv"));
    let lab_filtered = filtered(&lab, &uwb_only(&lab));

    let slice = Scratch::new("real-r-trolley");
    centroid_truth(&slice);
    import(&slice, "uwb.csv", &[]);
    let slice_filtered = filtered(&slice, &uwb_only(&slice));

    // A whole run: its ranges and motion capture on the capture's first time.
    let run = |name: &str| -> (f64, Vec<f64>) {
        let d = Scratch::new(&format!("real-r-trolley-{name}"));
        let mocap = format!("{whole}/motion_capture_dynamic_exp_{name}.csv");
        let text = std::fs::read_to_string(&mocap).expect("motion capture");
        let t0 = (text.lines().nth(1))
            .and_then(|l| l.split(',').next())
            .expect("a first capture")
            .to_string();
        let ranges = format!("{whole}/UWB_dynamic_exp_{name}.csv");
        import_tag0(&d, &ranges, "uwb.csv", &["--t0", &t0]);
        ok(scfuse(&[
            "import",
            "csv",
            &mocap,
            "--map",
            "t_s=time",
            "--map",
            "x_m=x",
            "--map",
            "y_m=y",
            "--t0",
            &t0,
            "--out",
            &d.s("truth.csv"),
        ]));
        (sigma(&d.s("uwb.csv")), filtered(&d, &uwb_only(&d)))
    };
    let (fast_sigma, fast) = run("fast");
    let (mid_sigma, mid) = run("mid");

    assert!(
        rising(&sim_filtered) && rising(&sim_stops),
        "{sim_filtered:?} {sim_stops:?}"
    );
    assert!(rising(&fast) && rising(&mid), "{fast:?} {mid:?}");
    assert!(
        (1..4).all(|k| lab_filtered[k] > lab_filtered[0]),
        "{lab_filtered:?}"
    );
    assert!(slice_filtered[3] < slice_filtered[0], "{slice_filtered:?}");
    let (lo, hi) = (fast_sigma.min(mid_sigma), fast_sigma.max(mid_sigma));
    architecture_says(&[
        format!(
            "the simulated 12-minute flight (σ {sim_sigma:.0} mm by `inspect`) {} mm, and \
             self-corrective's stops {} mm; the labyrinth log (σ {lab_sigma:.0} mm) {} mm",
            list(&sim_filtered),
            list(&sim_stops),
            list(&lab_filtered)
        ),
        format!(
            "imported as the README's 20 s slice is) {} mm (fast) and {} mm (mid)",
            list(&fast),
            list(&mid)
        ),
        format!("σ {lo:.0} to {hi:.0} mm"),
        format!(
            "Only the 20 s slice gains ({:.1} → {:.1} mm at 1000 mm²)",
            slice_filtered[0], slice_filtered[3]
        ),
    ]);
}
