//! ARCHITECTURE.md's "What the reproduction found": the figures of its findings that a run
//! of the code measures, held to the text.

use crate::readme_text::architecture_says;
use scfuse_core::metrics::{hover_windows, TruthCursor};
use scfuse_core::{run, Config, Method};
use scfuse_sim::Case;

/// The width (s) of the bins of time since a hover began.
const BIN_S: f64 = 0.25;
/// Bins over the first 4 s of each hover.
const BINS: usize = 16;

/// Item 1: SPEC's filtered UWB (`ctra-uwb`) errs most when a hover begins, while the §5
/// velocity still describes the arrival, and settles over about two seconds to the noise
/// that the filter's steady gain leaves. The mean error against the truth, over the stops
/// of five laboratory flights, in bins of 0.25 s since the truth's hover began: the first
/// bin more than twice the settled level, the settled level (the lowest bin from 1 s on)
/// between 10 and 25 mm and reached after 1.5 s. The UWB and its filter are the same in
/// both cases (the cases differ in the VO), so one case is run.
#[test]
fn the_filtered_uwb_error_decays_over_a_hover() {
    let cfg = Config::default();
    let (mut sum, mut n) = ([0.0; BINS], [0usize; BINS]);
    for seed in 1..=5 {
        let l = scfuse_sim::simulate(&scfuse_sim::Scenario::default(), Case::Worst, seed);
        let plan = l.plan_points();
        let out = run::replay(Method::CtraUwb, &cfg, &plan, &l.uwb, &l.vo);
        let windows = hover_windows(&l.truth, &plan);
        let mut truth = TruthCursor::new(&l.truth);
        let mut k = 0;
        for e in &out.estimates {
            while windows.get(k).is_some_and(|w| w.t1 < e.t_s) {
                k += 1;
            }
            let Some(w) = windows.get(k).filter(|w| e.t_s >= w.t0) else {
                continue;
            };
            let b = ((e.t_s - w.t0) / BIN_S) as usize;
            if let (true, Some(t)) = (b < BINS, truth.at(e.t_s)) {
                sum[b] += (e.p_world_mm - t).norm();
                n[b] += 1;
            }
        }
    }
    assert!(n.iter().all(|&c| c > 100), "{n:?}");
    let mean: Vec<f64> = (0..BINS).map(|b| sum[b] / n[b] as f64).collect();
    eprintln!(
        "ctra-uwb's mean error by time since the hover began (bins of {BIN_S} s): {}",
        mean.iter()
            .map(|m| format!("{m:.1}"))
            .collect::<Vec<_>>()
            .join(" ")
    );
    let from_1s = (1.0 / BIN_S) as usize;
    let (settled_bin, settled) = mean[from_1s..]
        .iter()
        .enumerate()
        .map(|(i, &m)| (i + from_1s, m))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .expect("bins");
    let settled_at = settled_bin as f64 * BIN_S;
    assert!(mean[0] > 2.0 * settled, "{mean:?}");
    assert!((10.0..25.0).contains(&settled), "{mean:?}");
    assert!(settled_at >= 1.5, "{mean:?}");
    let after = &mean[settled_bin..];
    let top = after.iter().copied().fold(f64::MIN, f64::max);
    architecture_says(&[format!(
        "the filtered error is {:.1} mm over the hover's first {BIN_S} s and falls to \
         {settled:.1} mm {settled_at:.2} to {:.2} s into it, and stays within {settled:.1} to \
         {top:.1} mm up to {:.0} s (`found::the_filtered_uwb_error_decays_over_a_hover`)",
        mean[0],
        settled_at + BIN_S,
        BINS as f64 * BIN_S
    )]);
}
