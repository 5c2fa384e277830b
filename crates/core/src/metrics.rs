//! The evaluation of SPEC §10: stop accuracy over the hover windows, detection error,
//! path and truth RMSE, restarts, missed stops and how often the VO was selected.

use crate::io::TruthSample;
use crate::types::{Estimate, Source, StopRecord, StopSource, P2};

/// Truth speed (mm/s) below which a motion-capture sample counts as hovering.
pub const HOVER_SPEED_MM_S: f64 = 100.0;
/// Minimum duration (s) of a hover window derived from truth.
pub const MIN_HOVER_S: f64 = 1.0;
/// A derived hover window belongs to a stop within this distance (mm).
pub const NEAR_STOP_MM: f64 = 300.0;

/// A hover window: when the drone was truly at stop `stop`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HoverWindow {
    /// 0-based plan index.
    pub stop: usize,
    /// Start (s).
    pub t0: f64,
    /// End (s).
    pub t1: f64,
    /// Mean truth position over the window (mm).
    pub truth_mean: P2,
}

/// Hover windows from truth: the `stop` column where the truth has it (simulation), else
/// runs with truth speed below 100 mm/s for at least 1 s, each assigned in plan order to
/// the next stop within 300 mm (SPEC §10).
pub fn hover_windows(truth: &[TruthSample], plan: &[P2]) -> Vec<HoverWindow> {
    let mut out = Vec::new();
    if truth.iter().any(|s| s.stop.is_some()) {
        let mut i = 0;
        while i < truth.len() {
            let Some(k) = truth[i].stop else {
                i += 1;
                continue;
            };
            let j = (i..truth.len())
                .find(|&j| truth[j].stop != Some(k))
                .unwrap_or(truth.len());
            if let Some(stop) = usize::try_from(k).ok().filter(|&k| k < plan.len()) {
                let seg = &truth[i..j];
                let mean = seg.iter().fold(P2::zeros(), |m, s| m + s.p_world_mm) / seg.len() as f64;
                out.push(HoverWindow {
                    stop,
                    t0: truth[i].t_s,
                    t1: truth[j - 1].t_s,
                    truth_mean: mean,
                });
            }
            i = j;
        }
        return out;
    }
    let mut next = 0;
    for (t0, t1, mean) in hover_runs(truth, HOVER_SPEED_MM_S, MIN_HOVER_S) {
        if let Some(stop) = (next..plan.len()).find(|&j| (plan[j] - mean).norm() <= NEAR_STOP_MM) {
            next = stop + 1;
            out.push(HoverWindow {
                stop,
                t0,
                t1,
                truth_mean: mean,
            });
        }
    }
    out
}

/// Runs of truth speed below `max_speed_mm_s` lasting at least `min_s`: `(t0, t1, mean)`.
pub fn hover_runs(truth: &[TruthSample], max_speed_mm_s: f64, min_s: f64) -> Vec<(f64, f64, P2)> {
    let slow: Vec<bool> = speeds(truth).map(|v| v < max_speed_mm_s).collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < truth.len() {
        if !slow[i] {
            i += 1;
            continue;
        }
        let j = (i..truth.len()).find(|&j| !slow[j]).unwrap_or(truth.len());
        if truth[j - 1].t_s - truth[i].t_s >= min_s {
            let seg = &truth[i..j];
            let mean = seg.iter().fold(P2::zeros(), |m, s| m + s.p_world_mm) / seg.len() as f64;
            out.push((truth[i].t_s, truth[j - 1].t_s, mean));
        }
        i = j;
    }
    out
}

/// Truth speed at each sample: displacement over the samples ±0.1 s around it, widened to
/// its neighbours when the truth is sparser than that (below 10 Hz a ±0.1 s window holds
/// the sample alone, and every speed would read 0).
fn speeds(truth: &[TruthSample]) -> impl Iterator<Item = f64> + '_ {
    let n = truth.len();
    let mut lo = 0;
    let mut hi = 0;
    (0..n).map(move |i| {
        let t = truth[i].t_s;
        while truth[lo].t_s < t - 0.1 {
            lo += 1;
        }
        while hi + 1 < n && truth[hi + 1].t_s <= t + 0.1 {
            hi += 1;
        }
        hi = hi.max(i);
        let (a, b) = (lo.min(i.saturating_sub(1)), hi.max((i + 1).min(n - 1)));
        let dt = truth[b].t_s - truth[a].t_s;
        if dt <= 0.0 {
            0.0
        } else {
            (truth[b].p_world_mm - truth[a].p_world_mm).norm() / dt
        }
    })
}

/// Truth interpolated linearly at `t`, if `t` lies within the truth's time range.
pub fn truth_at(truth: &[TruthSample], t: f64) -> Option<P2> {
    let first = truth.first()?;
    let last = truth.last()?;
    if t < first.t_s || t > last.t_s {
        return None;
    }
    Some(between(truth, truth.partition_point(|s| s.t_s < t), t))
}

/// The truth at `t` from `j`, the first sample at or after `t` (`t` within the truth).
fn between(truth: &[TruthSample], j: usize, t: f64) -> P2 {
    if j == 0 {
        return truth[0].p_world_mm;
    }
    let (a, b) = (&truth[j - 1], &truth[j.min(truth.len() - 1)]);
    let dt = b.t_s - a.t_s;
    if dt <= 0.0 {
        return b.p_world_mm;
    }
    let f = (t - a.t_s) / dt;
    a.p_world_mm + (b.p_world_mm - a.p_world_mm) * f
}

/// [`truth_at`] for times that mostly come in order (a run's outputs): the search goes on
/// from the previous time instead of bisecting the whole truth, and gives the same values.
pub struct TruthCursor<'a> {
    truth: &'a [TruthSample],
    j: usize,
    last_t: f64,
}

impl<'a> TruthCursor<'a> {
    /// A cursor at the start of `truth`.
    pub fn new(truth: &'a [TruthSample]) -> Self {
        Self {
            truth,
            j: 0,
            last_t: f64::NEG_INFINITY,
        }
    }

    /// [`truth_at`]`(truth, t)`.
    pub fn at(&mut self, t: f64) -> Option<P2> {
        let (first, last) = (self.truth.first()?, self.truth.last()?);
        if t < first.t_s || t > last.t_s {
            return None;
        }
        if t < self.last_t || t.is_nan() {
            // Back in time (or NaN): search afresh.
            self.j = self.truth.partition_point(|s| s.t_s < t);
        }
        self.last_t = t;
        while self.truth.get(self.j).is_some_and(|s| s.t_s < t) {
            self.j += 1;
        }
        Some(between(self.truth, self.j, t))
    }
}

/// Distance (mm) from `p` to the polyline through `path`. The nearest segment is found on
/// squared distances and one square root taken: the same value as the least of the
/// distances, since the square root is monotonic and correctly rounded.
pub fn dist_to_path(p: P2, path: &[P2]) -> f64 {
    match path {
        [] => 0.0,
        [a] => (p - a).norm(),
        _ => path
            .windows(2)
            .map(|w| {
                let (a, b) = (w[0], w[1]);
                let ab = b - a;
                let l2 = ab.norm_squared();
                let f = if l2 > 0.0 {
                    ((p - a).dot(&ab) / l2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                (p - (a + ab * f)).norm_squared()
            })
            .fold(f64::INFINITY, f64::min)
            .sqrt(),
    }
}

/// The ideal path: the plan polyline, closed back to the first stop when the truth ends
/// nearer the first stop than the last (the testbed's loop, SPEC §11).
pub fn ideal_path(plan: &[P2], truth: &[TruthSample]) -> Vec<P2> {
    let mut path = plan.to_vec();
    if let (Some(end), Some(&first), Some(&last)) = (truth.last(), plan.first(), plan.last()) {
        if (end.p_world_mm - first).norm() < (end.p_world_mm - last).norm() {
            path.push(first);
        }
    }
    path
}

/// Metrics of one stop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StopMetric {
    /// 0-based plan index.
    pub index: usize,
    /// Mean instantaneous error over the hover window (mm).
    pub stop_err_mm: Option<f64>,
    /// Error of the window mean (mm).
    pub stop_bias_mm: Option<f64>,
    /// |s'_i − truth hover position| (mm), for methods with a detector.
    pub detect_err_mm: Option<f64>,
    /// Outputs in the window.
    pub n: usize,
}

/// Metrics of one run (SPEC §10).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Metrics {
    /// Per hovered stop.
    pub per_stop: Vec<StopMetric>,
    /// RMS distance of all outputs to the ideal path (mm).
    pub rmse_path_mm: Option<f64>,
    /// RMS distance of outputs to the interpolated truth (mm).
    pub rmse_truth_mm: Option<f64>,
    /// VO restarts requested.
    pub restarts: usize,
    /// Stops without an estimate.
    pub stops_missed: usize,
    /// Share of outputs whose source is the VO (%).
    pub vo_selected_pct: Option<f64>,
    /// Share (%) of the outputs within [`WITHIN_MM`] of the truth, of all of them and of
    /// those in the hover windows ([`within_share`], beyond SPEC).
    pub within_pct: [Option<f64>; 2],
    /// Number of outputs.
    pub n_outputs: usize,
}

/// Evaluates one run against truth.
pub fn evaluate(
    plan: &[P2],
    truth: &[TruthSample],
    out: &[Estimate],
    stops: Option<&[StopRecord]>,
    restarts: usize,
) -> Metrics {
    let windows = hover_windows(truth, plan);
    let path = ideal_path(plan, truth);
    let mut per_stop = Vec::with_capacity(windows.len());
    let mut truth_in_window = TruthCursor::new(truth);
    for w in &windows {
        let a = out.partition_point(|e| e.t_s < w.t0);
        let b = out.partition_point(|e| e.t_s <= w.t1);
        let (mut err, mut mo, mut mt, mut n) = (0.0, P2::zeros(), P2::zeros(), 0usize);
        for e in &out[a..b.max(a)] {
            if let Some(tr) = truth_in_window.at(e.t_s) {
                err += (e.p_world_mm - tr).norm();
                mo += e.p_world_mm;
                mt += tr;
                n += 1;
            }
        }
        let detect = stops
            .and_then(|s| s.iter().find(|r| r.index == w.stop))
            .and_then(|r| r.est_mm)
            .map(|e| (e - w.truth_mean).norm());
        per_stop.push(StopMetric {
            index: w.stop,
            stop_err_mm: (n > 0).then(|| err / n as f64),
            stop_bias_mm: (n > 0).then(|| ((mo - mt) / n as f64).norm()),
            detect_err_mm: detect,
            n,
        });
    }
    let rms = |it: &mut dyn Iterator<Item = f64>| {
        let (mut s, mut n) = (0.0, 0usize);
        for d in it {
            s += d * d;
            n += 1;
        }
        (n > 0).then(|| (s / n as f64).sqrt())
    };
    let rmse_path_mm = rms(&mut out.iter().map(|e| dist_to_path(e.p_world_mm, &path)));
    let mut truth_now = TruthCursor::new(truth);
    let rmse_truth_mm = rms(&mut out
        .iter()
        .filter_map(|e| truth_now.at(e.t_s).map(|tr| (e.p_world_mm - tr).norm())));
    let vo = out.iter().filter(|e| e.source == Source::Vo).count();
    Metrics {
        per_stop,
        rmse_path_mm,
        rmse_truth_mm,
        restarts,
        stops_missed: stops.map_or(0, |s| {
            s.iter().filter(|r| r.source == StopSource::Missed).count()
        }),
        vo_selected_pct: (!out.is_empty()).then(|| 100.0 * vo as f64 / out.len() as f64),
        within_pct: within_share(out, truth, &windows, WITHIN_MM),
        n_outputs: out.len(),
    }
}

/// The longest lag (s) [`lag_to_truth`] looks for, either way: the flights of one hop
/// pattern repeated make aliases at a hop's period, which a window of many hops tells
/// from the true lag by their lower correlation. A quarter of the time the two share,
/// when that is shorter.
pub const LAG_TO_TRUTH_MAX_S: f64 = 60.0;

/// A lag of the output behind the truth (s) past which [`lag_to_truth`]'s caller warns:
/// more than a causal filter here lags, so a clock. The CTRA-filtered UWB of SPEC §4–§5
/// lags the simulated 12-minute flight's truth by 0.21 s, and the real labyrinth log's
/// (7.8 Hz) by 0.39 ± 0.12 s (README, "The output's lag").
pub const LAG_TO_TRUTH_WARN_S: f64 = 1.0;

/// How late a track, `(t_s, p_world_mm)` in time order (an output's estimates, a log's
/// fixes), runs behind the truth (`uwb_delay_s` of the result, s; negative: ahead), by
/// the cross-correlation of their speed profiles ([`crate::align::track_lag`]), with its
/// standard error and correlation. A causal filter lags by its smoothing; a lag well past
/// [`LAG_TO_TRUTH_WARN_S`] is two clocks on different origins, which the metrics against
/// the truth would count as error. `None` when the two share too little motion to tell.
pub fn lag_to_truth(
    track: impl IntoIterator<Item = (f64, P2)>,
    truth: &[TruthSample],
) -> Option<crate::align::Delay> {
    let (ot, op): (Vec<f64>, Vec<P2>) = track.into_iter().unzip();
    let (f0, f1) = (*ot.first()?, *ot.last()?);
    let (t0, t1) = (truth.first()?.t_s, truth.last()?.t_s);
    let shared = f1.min(t1) - f0.max(t0);
    let max_lag_s = LAG_TO_TRUTH_MAX_S.min(0.25 * shared.max(0.0));
    if max_lag_s <= 0.0 {
        return None;
    }
    let (tt, tp): (Vec<f64>, Vec<P2>) = truth.iter().map(|e| (e.t_s, e.p_world_mm)).unzip();
    crate::align::track_lag(&ot, &op, &tt, &tp, max_lag_s)
}

/// [`lag_to_truth`] of an output's estimates.
pub fn output_lag_to_truth(out: &[Estimate], truth: &[TruthSample]) -> Option<crate::align::Delay> {
    lag_to_truth(out.iter().map(|e| (e.t_s, e.p_world_mm)), truth)
}

/// What to say of a lag `d` of `what` (`"the output"`, `"the UWB log"`) behind the truth
/// ([`lag_to_truth`]) that no filter explains: past [`LAG_TO_TRUTH_WARN_S`], told from
/// none by its standard error, at a correlation that says the motions match
/// ([`crate::align::DELAY_WARN_CORRELATION`]).
pub fn lag_warning(d: &crate::align::Delay, what: &str) -> Option<String> {
    let lag = d.uwb_delay_s;
    (lag.abs() >= LAG_TO_TRUTH_WARN_S
        && d.told_from_none(lag)
        && d.correlation >= crate::align::DELAY_WARN_CORRELATION)
        .then(|| {
            format!(
                "{what} runs {:.3}{} s {} the truth (their speed profiles correlate best at \
                 that lag, at {:.2}), more than a filter lags: are their clocks on one time \
                 origin (scfuse import --t0)? The metrics against the truth count the lag as \
                 error, up to {:.0} mm at the truth's top speed of {:.0} mm/s",
                lag.abs(),
                crate::align::plus_minus(d.standard_error_s),
                if lag > 0.0 { "behind" } else { "ahead of" },
                d.correlation,
                d.apart_mm(lag),
                d.vo_top_speed_mm_s
            )
        })
}

/// Mean and sample standard deviation; `None` when empty (sd 0 for one value).
pub fn mean_sd(v: &[f64]) -> Option<(f64, f64)> {
    if v.is_empty() {
        return None;
    }
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let sd = if v.len() > 1 {
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    Some((m, sd))
}

/// Beyond SPEC §10: how the variance estimates carry (`var_mm2`, what `stream --mavlink`
/// sends for filtered UWB and fused rows) compares with their error against the truth,
/// as sums over a set of estimates.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VarianceFit {
    /// Σ squared error per axis (mm²): half the squared distance to the truth.
    pub err2_mm2: f64,
    /// Σ variance carried (mm²).
    pub var_mm2: f64,
    /// How many estimates.
    pub n: usize,
}

impl VarianceFit {
    /// The mean squared error per axis over the mean variance: 1 for a variance that
    /// matches the error, above it where the variance understates it.
    pub fn ratio(&self) -> Option<f64> {
        (self.var_mm2 > 0.0).then(|| self.err2_mm2 / self.var_mm2)
    }

    /// The RMS error per axis and the RMS standard deviation carried (mm).
    pub fn rms_mm(&self) -> Option<(f64, f64)> {
        let n = self.n as f64;
        (self.n > 0).then(|| ((self.err2_mm2 / n).sqrt(), (self.var_mm2 / n).sqrt()))
    }

    /// Both sets together.
    pub fn plus(self, o: Self) -> Self {
        Self {
            err2_mm2: self.err2_mm2 + o.err2_mm2,
            var_mm2: self.var_mm2 + o.var_mm2,
            n: self.n + o.n,
        }
    }
}

/// [`VarianceFit`] of the estimates in `out` that carry a variance and are not the VO's
/// (whose variance is configured), within the truth: `[between the hover windows, within
/// them]` (`windows` from [`hover_windows`]).
pub fn variance_fit(
    out: &[Estimate],
    truth: &[TruthSample],
    windows: &[HoverWindow],
) -> [VarianceFit; 2] {
    let mut fit = [VarianceFit::default(); 2];
    let mut cursor = TruthCursor::new(truth);
    let mut in_window = WindowCursor::new(windows);
    for e in out.iter().filter(|e| e.source != Source::Vo) {
        let (Some(var), Some(t)) = (e.var_mm2, cursor.at(e.t_s)) else {
            continue;
        };
        let hover = in_window.contains(e.t_s);
        let f = &mut fit[usize::from(hover)];
        f.err2_mm2 += 0.5 * (e.p_world_mm - t).norm_squared();
        f.var_mm2 += var;
        f.n += 1;
    }
    fit
}

/// The RMS error per axis (mm) against the truth of the outputs whose source is `source`,
/// beyond SPEC §10; `None` where none lies within the truth. For the VO's rows, the
/// standard deviation whose square (in m²) `mavlink.vo_var_m2` is to be on the facility's
/// own flights.
pub fn source_err_axis(out: &[Estimate], truth: &[TruthSample], source: Source) -> Option<f64> {
    let mut cursor = TruthCursor::new(truth);
    let (mut err2, mut n) = (0.0, 0usize);
    for e in out.iter().filter(|e| e.source == source) {
        if let Some(t) = cursor.at(e.t_s) {
            err2 += 0.5 * (e.p_world_mm - t).norm_squared();
            n += 1;
        }
    }
    (n > 0).then(|| (err2 / n as f64).sqrt())
}

/// The mission's bound (mm): the drone is to stay within 5 cm of its flight plan, so the
/// position it acts on within 5 cm of where it is ([`within_share`]; beyond SPEC §10).
pub const WITHIN_MM: f64 = 50.0;

/// The share (%) of the outputs within `within_mm` of the truth at their time, beyond
/// SPEC §10: `[of all the outputs within the truth, of those within a hover window]`
/// (`windows` from [`hover_windows`]), `None` where there are none. What the mean errors
/// do not say: how often the flight controller's position is good enough, a hover's
/// jitter counted sample by sample.
pub fn within_share(
    out: &[Estimate],
    truth: &[TruthSample],
    windows: &[HoverWindow],
    within_mm: f64,
) -> [Option<f64>; 2] {
    let (mut all, mut hover) = ([0usize; 2], [0usize; 2]);
    let mut cursor = TruthCursor::new(truth);
    let mut in_window = WindowCursor::new(windows);
    for e in out {
        let Some(t) = cursor.at(e.t_s) else {
            continue;
        };
        let ok = usize::from((e.p_world_mm - t).norm() <= within_mm);
        all[0] += 1;
        all[1] += ok;
        if in_window.contains(e.t_s) {
            hover[0] += 1;
            hover[1] += ok;
        }
    }
    [all, hover].map(|[n, ok]| (n > 0).then(|| 100.0 * ok as f64 / n as f64))
}

/// Whether times asked in non-decreasing order (a run's outputs) fall in a hover window:
/// the windows in time order, as [`hover_windows`] gives them, walked once.
struct WindowCursor<'a> {
    windows: &'a [HoverWindow],
    k: usize,
}

impl<'a> WindowCursor<'a> {
    fn new(windows: &'a [HoverWindow]) -> Self {
        Self { windows, k: 0 }
    }

    fn contains(&mut self, t: f64) -> bool {
        while self.windows.get(self.k).is_some_and(|w| w.t1 < t) {
            self.k += 1;
        }
        self.windows.get(self.k).is_some_and(|w| w.t0 <= t)
    }
}

/// The table row over several runs: stop statistics over all stops of all runs, the
/// other figures averaged over runs (SPEC §10, the paper's Table 1).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Summary {
    /// Mean stop error (mm).
    pub stop_err_mean_mm: Option<f64>,
    /// Standard deviation of the stop error (mm).
    pub stop_err_sd_mm: Option<f64>,
    /// Mean stop bias (mm).
    pub stop_bias_mm: Option<f64>,
    /// Mean detection error (mm).
    pub detect_err_mean_mm: Option<f64>,
    /// Mean path RMSE (mm).
    pub rmse_path_mm: Option<f64>,
    /// Mean truth RMSE (mm).
    pub rmse_truth_mm: Option<f64>,
    /// Mean restarts per run.
    pub restarts: f64,
    /// Mean missed stops per run.
    pub stops_missed: f64,
    /// Mean VO-selected share (%).
    pub vo_selected_pct: Option<f64>,
    /// Mean share (%) of the hover windows' outputs within [`WITHIN_MM`] of the truth.
    pub stop_within_pct: Option<f64>,
}

/// Summarises runs.
pub fn summarize(runs: &[Metrics]) -> Summary {
    let all = |f: fn(&StopMetric) -> Option<f64>| -> Vec<f64> {
        runs.iter()
            .flat_map(|m| m.per_stop.iter().filter_map(f))
            .collect()
    };
    let per_run = |f: fn(&Metrics) -> Option<f64>| {
        mean_sd(&runs.iter().filter_map(f).collect::<Vec<_>>()).map(|x| x.0)
    };
    let err = mean_sd(&all(|s| s.stop_err_mm));
    let n = runs.len().max(1) as f64;
    Summary {
        stop_err_mean_mm: err.map(|x| x.0),
        stop_err_sd_mm: err.map(|x| x.1),
        stop_bias_mm: mean_sd(&all(|s| s.stop_bias_mm)).map(|x| x.0),
        detect_err_mean_mm: mean_sd(&all(|s| s.detect_err_mm)).map(|x| x.0),
        rmse_path_mm: per_run(|m| m.rmse_path_mm),
        rmse_truth_mm: per_run(|m| m.rmse_truth_mm),
        restarts: runs.iter().map(|m| m.restarts as f64).sum::<f64>() / n,
        stops_missed: runs.iter().map(|m| m.stops_missed as f64).sum::<f64>() / n,
        vo_selected_pct: per_run(|m| m.vo_selected_pct),
        stop_within_pct: per_run(|m| m.within_pct[1]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::p2;

    fn ts(t: f64, x: f64, y: f64, stop: Option<i64>) -> TruthSample {
        TruthSample {
            t_s: t,
            p_world_mm: p2(x, y),
            stop,
        }
    }

    /// The share within the bound, of all outputs and of those in a hover window; the
    /// outputs outside the truth counted in neither, the bound itself within.
    #[test]
    fn the_share_within_the_bound_counts_each_output_once() {
        let truth: Vec<_> = (0..=10).map(|k| ts(f64::from(k), 0.0, 0.0, None)).collect();
        let est = |t: f64, err: f64| Estimate {
            t_s: t,
            p_world_mm: p2(err, 0.0),
            source: Source::Uwb,
            mutual_err_mm: None,
            var_mm2: None,
        };
        let out = [
            est(0.5, 10.0),
            est(1.5, 50.0),
            est(2.5, 80.0),
            est(6.0, 20.0),
            est(7.0, 200.0),
            est(11.0, 0.0),
        ];
        let windows = [HoverWindow {
            stop: 0,
            t0: 5.0,
            t1: 8.0,
            truth_mean: p2(0.0, 0.0),
        }];
        let [all, hover] = within_share(&out, &truth, &windows, 50.0);
        assert_eq!(all, Some(60.0), "3 of the 5 within the truth");
        assert_eq!(hover, Some(50.0), "1 of the 2 in the window");
        assert_eq!(within_share(&out, &truth, &[], 1000.0), [Some(100.0), None]);
        assert_eq!(within_share(&[], &truth, &windows, 50.0), [None, None]);
    }

    /// The RMS error per axis of one source's rows: the others and the rows outside the
    /// truth left out; none for a source with no row within it.
    #[test]
    fn the_error_per_axis_of_one_source_leaves_the_others_out() {
        let truth: Vec<_> = (0..=10).map(|k| ts(f64::from(k), 0.0, 0.0, None)).collect();
        let est = |t: f64, x: f64, y: f64, source: Source| Estimate {
            t_s: t,
            p_world_mm: p2(x, y),
            source,
            mutual_err_mm: None,
            var_mm2: None,
        };
        let out = [
            est(1.0, 30.0, 40.0, Source::Vo),
            est(2.0, 500.0, 0.0, Source::Uwb),
            est(3.0, 0.0, 0.0, Source::Vo),
            est(11.0, 900.0, 0.0, Source::Vo),
        ];
        // (50² + 0²) / 2 rows / 2 axes = 625: 25 mm.
        assert_eq!(source_err_axis(&out, &truth, Source::Vo), Some(25.0));
        let uwb = source_err_axis(&out, &truth, Source::Uwb).expect("one row");
        assert!((uwb - 500.0 / 2f64.sqrt()).abs() < 1e-9, "{uwb}");
        assert_eq!(source_err_axis(&out, &truth, Source::Fused), None);
    }

    /// The variance carried against the error, split at the hover windows; the VO's rows and
    /// rows without a variance or outside the truth are left out.
    #[test]
    fn the_variance_fit_sums_error_and_variance_by_phase() {
        let truth = [ts(0.0, 0.0, 0.0, None), ts(10.0, 1000.0, 0.0, None)];
        let windows = [HoverWindow {
            stop: 0,
            t0: 4.0,
            t1: 6.0,
            truth_mean: p2(500.0, 0.0),
        }];
        let e = |t: f64, x: f64, source: Source, var: Option<f64>| Estimate {
            t_s: t,
            p_world_mm: p2(x, 30.0),
            source,
            mutual_err_mm: None,
            var_mm2: var,
        };
        let out = [
            e(1.0, 100.0, Source::Uwb, Some(100.0)),
            e(2.0, 240.0, Source::Fused, Some(300.0)),
            e(5.0, 500.0, Source::Uwb, Some(900.0)),
            e(5.5, 550.0, Source::Vo, Some(1.0)),
            e(7.0, 700.0, Source::Uwb, None),
            e(11.0, 0.0, Source::Uwb, Some(1.0)),
        ];
        let [moving, hover] = variance_fit(&out, &truth, &windows);
        // Between the hovers: errors (0, 30) and (40, 30): 900/2 + 2500/2 per axis.
        assert_eq!(
            moving,
            VarianceFit {
                err2_mm2: 1700.0,
                var_mm2: 400.0,
                n: 2
            }
        );
        assert_eq!(moving.ratio(), Some(4.25));
        assert_eq!(hover.ratio(), Some(450.0 / 900.0));
        assert_eq!(hover.rms_mm(), Some((450.0f64.sqrt(), 30.0)));
        assert_eq!(moving.plus(hover).n, 3);
        assert_eq!(VarianceFit::default().ratio(), None);
    }

    /// The lag of an output behind its truth is found either way, past the aliases of a
    /// repeated hop pattern, and a pair that shares no time has none.
    #[test]
    fn the_lag_to_truth_is_recovered() {
        // Hops of different lengths and durations at irregular times: a flight whose speed
        // profile does not repeat (one that repeats exactly has a lag only up to its period).
        let track = |t: f64| {
            let x: f64 = (0..40)
                .map(|k| {
                    let kf = f64::from(k);
                    let (start, dur) = (
                        3.0 * kf + f64::from(k * k % 7) * 0.4,
                        1.0 + f64::from(k % 3) * 0.5,
                    );
                    let u = ((t - start) / dur).clamp(0.0, 1.0);
                    let len =
                        if k % 2 == 0 { 1.0 } else { -1.0 } * (300.0 + 150.0 * f64::from(k % 4));
                    len * u * u * (3.0 - 2.0 * u)
                })
                .sum();
            p2(x, 0.0)
        };
        // `secs` of `path`'s truth at 100 Hz, and the lag found of the same path `lag` s
        // late at 200 Hz.
        let lag_of = |path: &dyn Fn(f64) -> P2, secs: f64, lag: f64| {
            let truth: Vec<TruthSample> = (0..(secs * 100.0) as u32)
                .map(|k| {
                    let t = f64::from(k) * 0.01;
                    ts(t, path(t).x, path(t).y, None)
                })
                .collect();
            let out = (0..(secs * 200.0) as u32).map(|k| {
                let t = f64::from(k) * 0.005;
                (t, path(t - lag))
            });
            lag_to_truth(out, &truth).expect("a lag")
        };
        for lag in [0.0, 0.3, -2.0, 5.0, -17.0] {
            let d = lag_of(&track, 120.0, lag);
            assert!((d.uwb_delay_s - lag).abs() < 0.03, "{lag}: {d:?}");
            assert!(d.correlation > 0.9, "{lag}: {d:?}");
        }
        // A flight that repeats a lap (here every 4 s) correlates as well a lap away: the
        // lag nearest zero is taken.
        for lag in [0.3, -0.6] {
            let d = lag_of(&crate::align::tests::track, 60.0, lag);
            assert!((d.uwb_delay_s - lag).abs() < 0.03, "laps, {lag}: {d:?}");
        }
        let truth: Vec<TruthSample> = (0..100)
            .map(|k| ts(f64::from(k), track(f64::from(k)).x, 0.0, None))
            .collect();
        let apart = (0..100).map(|k| (500.0 + f64::from(k), track(f64::from(k))));
        assert!(lag_to_truth(apart, &truth).is_none());
    }

    #[test]
    fn hovers_are_found_in_sparse_truth_too() {
        // 7.8 Hz, as the labyrinth's truth: 2 s still, 3 s at 300 mm/s, 2 s still, 3 s on.
        let dt = 0.128;
        let truth: Vec<TruthSample> = (0..79)
            .map(|k| {
                let t = k as f64 * dt;
                let x = 300.0 * ((t - 2.0).clamp(0.0, 3.0) + (t - 7.0).clamp(0.0, 3.0));
                ts(t, x, 0.0, None)
            })
            .collect();
        let runs = hover_runs(&truth, 50.0, 1.0);
        assert_eq!(runs.len(), 2, "{runs:?}");
        assert!(
            runs[0].2.x.abs() < 1.0 && (runs[1].2.x - 900.0).abs() < 1.0,
            "{runs:?}"
        );
        assert!(
            runs.iter().all(|r| (1.5..2.2).contains(&(r.1 - r.0))),
            "{runs:?}"
        );
    }

    #[test]
    fn windows_from_speed_and_from_column() {
        let plan = vec![p2(0.0, 0.0), p2(1000.0, 0.0)];
        let mut truth = vec![];
        let mut t = 0.0;
        for _ in 0..200 {
            truth.push(ts(t, 0.0, 0.0, None));
            t += 0.01;
        }
        for k in 0..100 {
            truth.push(ts(t, 10.0 * k as f64, 0.0, None));
            t += 0.01;
        }
        for _ in 0..200 {
            truth.push(ts(t, 1000.0, 0.0, None));
            t += 0.01;
        }
        let w = hover_windows(&truth, &plan);
        assert_eq!(w.len(), 2, "{w:?}");
        assert_eq!(w[1].stop, 1);
        assert!((w[1].truth_mean - p2(1000.0, 0.0)).norm() < 30.0);
        let tagged: Vec<_> = truth
            .iter()
            .enumerate()
            .map(|(i, s)| TruthSample {
                stop: (i >= 300).then_some(1),
                ..*s
            })
            .collect();
        let w = hover_windows(&tagged, &plan);
        assert_eq!(w.len(), 1);
        assert_eq!(w[0].stop, 1);
    }

    #[test]
    fn the_truth_cursor_gives_what_truth_at_gives_in_any_order() {
        // Uneven steps, a repeated timestamp, and times before, inside and after the truth.
        let mut t = 0.0;
        let truth: Vec<TruthSample> = (0..200)
            .map(|k| {
                t += if k % 17 == 0 {
                    0.0
                } else {
                    0.003 + 0.002 * f64::from(k % 5)
                };
                ts(t, (k as f64 * 0.7).sin() * 900.0, k as f64 * 3.0, None)
            })
            .collect();
        let end = truth[199].t_s;
        let mut times: Vec<f64> = (0..600)
            .map(|k| -0.1 + k as f64 * (end + 0.2) / 599.0)
            .collect();
        times.extend(truth.iter().map(|s| s.t_s));
        let in_order = {
            let mut v = times.clone();
            v.sort_by(f64::total_cmp);
            v
        };
        // A fixed shuffle: backwards jumps of every size.
        let shuffled: Vec<f64> = (0..times.len())
            .map(|k| times[(k * 389) % times.len()])
            .collect();
        for order in [&in_order, &shuffled] {
            let mut c = TruthCursor::new(&truth);
            for &t in order {
                assert_eq!(c.at(t), truth_at(&truth, t), "t = {t}");
            }
        }
        assert_eq!(TruthCursor::new(&[]).at(0.0), None);
    }

    #[test]
    fn path_distance_and_interpolation() {
        let path = [p2(0.0, 0.0), p2(1000.0, 0.0), p2(1000.0, 1000.0)];
        assert!((dist_to_path(p2(500.0, 30.0), &path) - 30.0).abs() < 1e-9);
        assert!((dist_to_path(p2(1100.0, 500.0), &path) - 100.0).abs() < 1e-9);
        let truth = [ts(0.0, 0.0, 0.0, None), ts(1.0, 100.0, 0.0, None)];
        assert_eq!(truth_at(&truth, 0.25), Some(p2(25.0, 0.0)));
        assert_eq!(truth_at(&truth, 2.0), None);
    }

    #[test]
    fn evaluate_a_constant_offset() {
        let plan = vec![p2(0.0, 0.0), p2(1000.0, 0.0)];
        let truth: Vec<_> = (0..300)
            .map(|k| ts(k as f64 * 0.01, 0.0, 0.0, Some(0)))
            .collect();
        let out: Vec<_> = (0..300)
            .map(|k| Estimate {
                t_s: k as f64 * 0.01,
                p_world_mm: p2(3.0, 4.0),
                source: if k % 2 == 0 { Source::Vo } else { Source::Uwb },
                mutual_err_mm: None,
                var_mm2: None,
            })
            .collect();
        let m = evaluate(&plan, &truth, &out, None, 2);
        assert_eq!(m.per_stop.len(), 1);
        assert!((m.per_stop[0].stop_err_mm.expect("err") - 5.0).abs() < 1e-9);
        assert!((m.rmse_truth_mm.expect("rmse") - 5.0).abs() < 1e-9);
        assert!((m.rmse_path_mm.expect("path") - 4.0).abs() < 1e-9);
        assert_eq!(m.vo_selected_pct, Some(50.0));
        let s = summarize(&[m.clone(), m]);
        assert_eq!(s.restarts, 2.0);
        assert!((s.stop_err_sd_mm.expect("sd")).abs() < 1e-9);
    }
}
