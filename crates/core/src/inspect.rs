//! What a pair of logs holds, before they are fused: each sensor's rate, gaps and
//! repeated or backward times, the UWB's noise, the VO's sessions, confidence and speed,
//! the delay and frame between the two, and how close the UWB comes to each stop of a
//! plan. Beyond SPEC (§13 has no such command): `scfuse inspect` prints it, so that an
//! integrator can see, before any fusion, whether the logs are what the configuration
//! assumes (SPEC §2's delay, §3's units and frames, §4's noise, §5's rates, §7.3's
//! sessions). Pure: the logs in, numbers out.

use crate::align::{
    delay_along, estimate_delay, estimate_first_session_frame, estimate_frame, Delay, DelayWindow,
    Transform,
};
use crate::config::Config;
use crate::detector::{StopIndex, VoSpeed};
use crate::import::keep_in_order;
use crate::io::VoLog;
use crate::types::{median, quantile, spatial_median, UwbSample, VoSample, P2};
use crate::whole::{UwbSuspects, Whole};

/// The timing of one sensor's log, in file order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Cadence {
    /// Rows.
    pub n: usize,
    /// Time of the first and of the last row (s).
    pub span_s: Option<(f64, f64)>,
    /// Median of the positive intervals between consecutive rows (s).
    pub median_dt_s: Option<f64>,
    /// 95th percentile of the positive intervals (s).
    pub p95_dt_s: Option<f64>,
    /// Rows with the same time as the row before.
    pub repeated: usize,
    /// Rows with a time before the row before (`fuse` refuses such a log, SPEC §9).
    pub backwards: usize,
    /// The longest step back after which the next row is still behind the row before the
    /// step (one row out of turn is not one): the times of the row before the step and of
    /// the row after it (s). Longer than `ekf.gap_s`, it is a clock that went back.
    pub longest_back: Option<(f64, f64)>,
    /// Intervals longer than the gap limit the cadence was taken with.
    pub gaps: usize,
    /// The longest interval: its start (s) and length (s).
    pub longest: Option<(f64, f64)>,
}

impl Cadence {
    /// The sampling rate (Hz): the inverse of the median interval.
    pub fn rate_hz(&self) -> Option<f64> {
        self.median_dt_s.map(|d| 1.0 / d)
    }
}

/// The cadence of the times `ts` (file order), counting intervals over `gap_s` as gaps.
pub fn cadence(ts: &[f64], gap_s: f64) -> Cadence {
    let mut c = Cadence {
        n: ts.len(),
        span_s: ts.first().zip(ts.last()).map(|(&a, &b)| (a, b)),
        ..Cadence::default()
    };
    c.gaps = count_gaps(ts, gap_s);
    let mut dts = Vec::with_capacity(ts.len().saturating_sub(1));
    for (i, w) in ts.windows(2).enumerate() {
        let dt = w[1] - w[0];
        if !dt.is_finite() {
            continue;
        }
        if dt < 0.0 {
            c.backwards += 1;
            let stays = ts.get(i + 2).is_some_and(|&next| next < w[0]);
            if stays && c.longest_back.is_none_or(|(a, b)| w[0] - w[1] > a - b) {
                c.longest_back = Some((w[0], w[1]));
            }
        } else if dt == 0.0 {
            c.repeated += 1;
        } else {
            if c.longest.is_none_or(|(_, l)| dt > l) {
                c.longest = Some((w[0], dt));
            }
            dts.push(dt);
        }
    }
    dts.sort_by(f64::total_cmp);
    c.median_dt_s = quantile(&dts, 0.5);
    c.p95_dt_s = quantile(&dts, 0.95);
    c
}

/// The intervals of `ts` longer than `gap_s`; an interval too long for an f64 (two finite
/// times far enough apart) is a gap too.
pub fn count_gaps(ts: &[f64], gap_s: f64) -> usize {
    ts.windows(2)
        .filter(|w| {
            let dt = w[1] - w[0];
            dt > gap_s || !dt.is_finite()
        })
        .count()
}

/// The median offset, along one axis, of a Gaussian point from the median of four others,
/// in units of that axis's σ (0.768, by simulation; a test checks it).
const NEIGHBOUR_AXIS_FACTOR: f64 = 0.768;
/// The span (s) of five fixes a noise estimate always takes: the §5 window.
const NOISE_SPAN_S: f64 = 0.5;
/// A sparser sensor's five fixes are taken over up to this many of their own median
/// interval, so that a gap does not pass for noise while a 5 Hz Pozyx is still read.
const NOISE_SPAN_INTERVALS: f64 = 6.0;
/// Nor over more than this (s): twice the §5 window, over which a drone's acceleration
/// moves the neighbours' median by ½ a h² (8 mm at 5 Hz and 400 mm/s²), little against
/// any UWB's noise.
const NOISE_SPAN_MAX_S: f64 = 1.0;

/// A track's noise (mm), from each position against the coordinate-wise median of its
/// four neighbours ([`uwb_noise`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Noise {
    /// σ along x and along y: each axis's median offset over that of Gaussian noise.
    /// A UWB's noise need not be the same along both (the anchors' geometry: the real
    /// Pozyx export in `../shared/data/sdu-pozyx-occupant` reads 86 mm along x and 29 along
    /// y), where SPEC §4's R takes one variance for both.
    pub axes_mm: [f64; 2],
    /// The offsets it is the median of.
    pub terms: usize,
}

impl Noise {
    /// The estimate from the neighbour offsets `d`, when there are any.
    pub(crate) fn of(d: &[P2]) -> Option<Self> {
        if d.is_empty() {
            return None;
        }
        let mut buf = Vec::new();
        let mut axis = |f: fn(&P2) -> f64| {
            median(&mut buf, d.iter().map(|p| f(p).abs())) / NEIGHBOUR_AXIS_FACTOR
        };
        let axes_mm = [axis(|p| p.x), axis(|p| p.y)];
        Some(Self {
            axes_mm,
            terms: d.len(),
        })
    }

    /// The per-axis σ (mm): the quadratic mean of the two axes' (so the σ of each for an
    /// isotropic noise); by `hypot`, so that no square overflows.
    pub fn sigma_mm(&self) -> f64 {
        self.axes_mm[0].hypot(self.axes_mm[1]) * std::f64::consts::FRAC_1_SQRT_2
    }
}

/// The UWB fixes' noise ([`Noise`]): each fix against the coordinate-wise median of its
/// four neighbours (two before, two after), over at most the §5 window of 0.5 s, or six
/// of the five's median interval for a sparser sensor (never more than 1 s), so that a
/// gap or a turn does not pass for noise; each axis's median offset divided by what it is
/// for Gaussian noise. Motion along a line cancels in the neighbours' median, so a flight gives the
/// noise as well as a hover does; `None` with fewer than five fixes so close together.
pub fn uwb_noise(uwb: &[UwbSample]) -> Option<Noise> {
    let track: Vec<(f64, P2)> = uwb.iter().map(|u| (u.t_s, u.p_world_mm)).collect();
    noise(&track)
}

/// [`uwb_noise`]'s per-axis σ (mm).
pub fn uwb_noise_sigma_mm(uwb: &[UwbSample]) -> Option<f64> {
    uwb_noise(uwb).as_ref().map(Noise::sigma_mm)
}

/// [`uwb_noise`] of the VO's positions (in its own frame: the estimate is frame-free).
/// Beyond SPEC: the VO is the clean sensor (SPEC §1, ~1 mm), so a VO log much noisier
/// than its UWB log is one of the two given for the other.
pub fn vo_noise(vo: &[VoSample]) -> Option<Noise> {
    let track: Vec<(f64, P2)> = vo.iter().map(|v| (v.t_s, v.p_vo_mm)).collect();
    noise(&track)
}

/// [`vo_noise`]'s per-axis σ (mm).
pub fn vo_noise_sigma_mm(vo: &[VoSample]) -> Option<f64> {
    vo_noise(vo).as_ref().map(Noise::sigma_mm)
}

/// The noise of a track of `(t_s, position)` in time order, as [`uwb_noise`] describes
/// it.
fn noise(track: &[(f64, P2)]) -> Option<Noise> {
    Noise::of(
        &track
            .windows(5)
            .filter_map(neighbour_offset)
            .collect::<Vec<_>>(),
    )
}

/// The offset of the middle one of five consecutive positions `(t_s, p)` from the
/// coordinate-wise median of the other four, when the five span at most
/// [`NOISE_SPAN_S`], or [`NOISE_SPAN_INTERVALS`] of their median interval up to
/// [`NOISE_SPAN_MAX_S`], and it is finite: one term of [`uwb_noise`].
pub(crate) fn neighbour_offset(w: &[(f64, P2)]) -> Option<P2> {
    // The median of four: the mean of the middle two, so that a steady motion cancels.
    let mid4 = |mut v: [f64; 4]| {
        v.sort_by(f64::total_cmp);
        0.5 * (v[1] + v[2])
    };
    let [a, b, c, d, e] = <[(f64, P2); 5]>::try_from(w).ok()?;
    let span = e.0 - a.0;
    if span > NOISE_SPAN_S
        && (span > NOISE_SPAN_MAX_S
            || span > NOISE_SPAN_INTERVALS * mid4([b.0 - a.0, c.0 - b.0, d.0 - c.0, e.0 - d.0]))
    {
        return None;
    }
    let n = [a, b, d, e].map(|u| u.1);
    let m = P2::new(mid4(n.map(|p| p.x)), mid4(n.map(|p| p.y)));
    Some(c.1 - m).filter(|d| d.norm().is_finite())
}

/// How much noisier (per-axis σ) a VO log must be than its UWB log for [`swapped_logs`]:
/// a real pair is the other way round by one to two orders of magnitude (~1 mm against
/// 30 to 80 mm, SPEC §1).
pub const SWAPPED_NOISE_RATIO: f64 = 5.0;

/// Beyond SPEC: whether the logs look given for each other, the VO log's noise
/// ([`vo_noise_sigma_mm`]) more than [`SWAPPED_NOISE_RATIO`] times the UWB log's.
pub fn swapped_logs(uwb_sigma_mm: Option<f64>, vo_sigma_mm: Option<f64>) -> bool {
    matches!((uwb_sigma_mm, vo_sigma_mm), (Some(u), Some(v)) if v > SWAPPED_NOISE_RATIO * u)
}

/// What the VO log says of itself.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VoSummary {
    /// Sessions: 1, plus one for each change of the `reset` column (SPEC §7.3).
    pub sessions: usize,
    /// Samples at each tracker confidence 0, 1, 2, 3 (rounded).
    pub confidence: [usize; 4],
    /// Samples without a confidence.
    pub no_confidence: usize,
    /// The top speed (mm/s) of SPEC §6's VO speed over the log, within each session.
    pub top_speed_mm_s: Option<f64>,
}

/// The [`VoSummary`] of `vo` (in order), its speed taken as the detector takes it.
pub fn vo_summary(vo: &[VoSample], cfg: &Config) -> VoSummary {
    let mut s = VoSummary {
        sessions: usize::from(!vo.is_empty()),
        ..VoSummary::default()
    };
    let mut speed = VoSpeed::new(&cfg.detector, cfg.time.rate_adaptive);
    let mut reset = vo.first().and_then(|v| v.reset);
    for v in vo {
        if v.reset != reset {
            s.sessions += 1;
            reset = v.reset;
            speed.clear();
        }
        match v.confidence {
            Some(c) => s.confidence[c.round().clamp(0.0, 3.0) as usize] += 1,
            None => s.no_confidence += 1,
        }
        if let Some(v) = speed.push(v.t_s, v.p_vo_mm).filter(|v| v.is_finite()) {
            s.top_speed_mm_s = Some(s.top_speed_mm_s.map_or(v, |t: f64| t.max(v)));
        }
    }
    s
}

/// For each stop of `plan`, the distance (mm) of the closest UWB position to it, if one is
/// within `radius_mm`. A UWB position is the spatial median of a fix and its two
/// neighbours on each side, so that a spike alone does not reach a stop.
pub fn stop_approaches(plan: &[P2], uwb: &[UwbSample], radius_mm: f64) -> Vec<Option<f64>> {
    let mut best: Vec<Option<f64>> = vec![None; plan.len()];
    near_stops(plan, uwb, radius_mm, |k, _, d| {
        if best[k].is_none_or(|b| d < b) {
            best[k] = Some(d);
        }
    });
    best
}

/// Calls `f(k, t, d)` for every stop `k` of `plan` within `radius_mm` of a UWB position:
/// the spatial median ([`spatial_median`], which turns with the facility's axes) of a fix
/// and its two neighbours on each side (two spikes among the five reach no stop), `t` the
/// middle fix's time, `d` its finite distance to the stop.
fn near_stops(plan: &[P2], uwb: &[UwbSample], radius_mm: f64, mut f: impl FnMut(usize, f64, f64)) {
    let index = StopIndex::new(plan, radius_mm);
    for w in uwb.windows(5) {
        let five: [P2; 5] = std::array::from_fn(|i| w[i].p_world_mm);
        let p = spatial_median(&five, None);
        index.near(p, |k| {
            let d = (p - plan[k]).norm();
            if d.is_finite() && d <= radius_mm {
                f(k, w[2].t_s, d);
            }
        });
    }
}

/// The shortest VO hover [`hovers`] takes (s): a hover of the paper's laboratory lasts about
/// 5 s, and a second of the VO below the hover speed is no pause in a segment.
pub const HOVER_MIN_S: f64 = 1.0;

/// A hover of the drone as the VO shows it ([`hovers`]): when it began and ended (s) and
/// the spatial median of the UWB fixes over it (mm), where the drone hovered.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hover {
    /// Its first and last VO samples' times.
    pub t0_s: f64,
    /// See `t0_s`.
    pub t1_s: f64,
    /// The median UWB fix over it.
    pub uwb_mm: P2,
}

/// The hovers of a flight (beyond SPEC; `scfuse inspect`): runs of VO samples (in time
/// order) whose SPEC §6 speed stays below `detector.hover_speed_mm_s` for
/// [`HOVER_MIN_S`] or more, a VO session's start ending a run, each with the median of
/// the UWB fixes over it (3 or more), both logs on one clock. The VO tells when the drone
/// stood; the UWB, centred where the drone was, tells where. Not
/// [`crate::metrics::hover_runs`], which reads the truth with a speed of its own: this is
/// the detector's own hover, by the speed and across the sessions it reads the VO with.
pub fn hovers(uwb: &[UwbSample], vo: &[VoSample], cfg: &Config) -> Vec<Hover> {
    let mut speed = VoSpeed::new(&cfg.detector, cfg.time.rate_adaptive);
    let mut runs: Vec<(f64, f64)> = Vec::new();
    let mut run: Option<(f64, f64)> = None;
    let mut session = None;
    for v in vo {
        if v.reset != session {
            session = v.reset;
            speed.clear();
            runs.extend(run.take());
        }
        let still = speed
            .push(v.t_s, v.p_vo_mm)
            .is_some_and(|s| s < cfg.detector.hover_speed_mm_s);
        match (still, run.as_mut()) {
            (true, Some(r)) => r.1 = v.t_s,
            (true, None) => run = Some((v.t_s, v.t_s)),
            (false, _) => runs.extend(run.take()),
        }
    }
    runs.extend(run);
    let mut fixes = Vec::new();
    runs.into_iter()
        .filter(|(a, b)| b - a >= HOVER_MIN_S)
        .filter_map(|(t0_s, t1_s)| {
            let from = uwb.partition_point(|u| u.t_s < t0_s);
            let to = uwb.partition_point(|u| u.t_s <= t1_s);
            let over = uwb.get(from..to).filter(|w| w.len() >= 3)?;
            fixes.clear();
            fixes.extend(over.iter().map(|u| u.p_world_mm));
            Some(Hover {
                t0_s,
                t1_s,
                uwb_mm: spatial_median(&fixes, None),
            })
        })
        .collect()
}

/// For each stop of `plan`, the distance (mm) to the nearest of `hovers`: how far from it
/// the drone stood, where [`stop_approaches`] says how close it came on its way.
pub fn stop_hover_distances(plan: &[P2], hovers: &[Hover]) -> Vec<Option<f64>> {
    plan.iter()
        .map(|s| {
            hovers
                .iter()
                .map(|h| (h.uwb_mm - s).norm())
                .filter(|d| d.is_finite())
                .reduce(f64::min)
        })
        .collect()
}

/// Which stops of a plan the UWB track reaches in the plan's order ([`stops_in_order`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlanOrder {
    /// Stops the track comes within γ of at all.
    pub reached: usize,
    /// Of them, the most that it reaches one after another in the plan's order (a longest
    /// chain of stops whose visits' times increase).
    pub in_order: usize,
    /// The first stop reached, but not after the stop before it in the plan.
    pub first_out_of_order: Option<usize>,
    /// For each stop reached in order, the middle (s) of that visit: of the run of UWB
    /// positions within γ from the first, with no gap over [`VISIT_GAP_S`] (the hover).
    pub visits: Vec<Option<f64>>,
}

/// A visit of a stop ([`PlanOrder::visits`]) goes on across a gap this long (s) in the UWB
/// positions within γ: the noise takes a hovering track in and out of γ.
pub const VISIT_GAP_S: f64 = 0.5;

/// How the UWB track's visits follow the plan's order, which Algorithm 1 takes the stops
/// in (SPEC §6): the most stops that the UWB positions (the median of a fix and its
/// neighbours, as in [`stop_approaches`]) come within `gamma_mm` of one after another in
/// the plan's order, a stop it never reaches or reaches only out of turn left out. A plan
/// listed in another order than flown reaches its stops out of order, and `fuse` then
/// misses them as skipped; a plan that loops over the same points, in the order flown,
/// does not, nor does a flight that misses a stop now and then.
pub fn stops_in_order(plan: &[P2], uwb: &[UwbSample], gamma_mm: f64) -> PlanOrder {
    let mut times: Vec<Vec<f64>> = vec![Vec::new(); plan.len()];
    near_stops(plan, uwb, gamma_mm, |k, t, _| times[k].push(t));
    // The longest chain of (stop, time) with both increasing, one time a stop: a longest
    // strictly increasing subsequence of the times, the stops in order and each stop's
    // times latest first (so that no two of one stop chain).
    let pairs: Vec<(usize, f64)> = times
        .iter()
        .enumerate()
        .flat_map(|(k, ts)| ts.iter().rev().map(move |&t| (k, t)))
        .collect();
    // tails[j]: the pair ending the best chain of length j + 1 found so far (least time);
    // back[i]: the pair before pair i in its chain.
    let mut tails: Vec<usize> = Vec::new();
    let mut back: Vec<Option<usize>> = vec![None; pairs.len()];
    for (i, &(_, t)) in pairs.iter().enumerate() {
        let j = tails.partition_point(|&m| pairs[m].1 < t);
        back[i] = j.checked_sub(1).map(|j| tails[j]);
        if j == tails.len() {
            tails.push(i);
        } else {
            tails[j] = i;
        }
    }
    let mut order = PlanOrder {
        reached: times.iter().filter(|ts| !ts.is_empty()).count(),
        in_order: tails.len(),
        first_out_of_order: None,
        visits: vec![None; plan.len()],
    };
    let mut at = tails.last().copied();
    while let Some(i) = at {
        let (k, t) = pairs[i];
        // The visit: the run of times within γ around the chosen one, no gap over
        // VISIT_GAP_S.
        let ts = &times[k];
        let j = ts.partition_point(|&x| x < t);
        let (mut a, mut b) = (j, j);
        while a > 0 && ts[a] - ts[a - 1] <= VISIT_GAP_S {
            a -= 1;
        }
        while b + 1 < ts.len() && ts[b + 1] - ts[b] <= VISIT_GAP_S {
            b += 1;
        }
        order.visits[k] = Some(0.5 * (ts[a] + ts[b]));
        at = back[i];
    }
    order.first_out_of_order = times
        .iter()
        .zip(&order.visits)
        .position(|(ts, v)| !ts.is_empty() && v.is_none());
    order
}

/// The VO's distances against the plan's: over the hops between consecutive stops that the
/// UWB visited in order ([`PlanOrder::visits`]) and that are [`SCALE_MIN_MM`] long or more,
/// the VO's displacement between the middles of the two visits (within one session) over
/// the planned distance. The plan is the flight's own measure, so this tells which of the
/// two sensors misreads when [`vo_scale`] says they disagree; at least 3 hops.
pub fn vo_plan_scale(plan: &[P2], visits: &[Option<f64>], vo: &[VoSample]) -> Option<VoScale> {
    let tv: Vec<f64> = vo.iter().map(|v| v.t_s).collect();
    let ratios: Vec<f64> = plan
        .windows(2)
        .zip(visits.windows(2))
        .filter_map(|(p, t)| {
            let ((a, b), l) = ((t[0]?, t[1]?), (p[1] - p[0]).norm());
            let ((va, sa), (vb, sb)) = (vo_at(&tv, vo, a)?, vo_at(&tv, vo, b)?);
            let r = (vb - va).norm() / l;
            (l >= SCALE_MIN_MM && sa == sb && r.is_finite()).then_some(r)
        })
        .collect();
    if ratios.len() < 3 {
        return None;
    }
    VoScale::of(ratios)
}

/// The VO position at `t` (`tv` the times of `vo`): a sample's own, or between two samples
/// of one session; with that session.
fn vo_at(tv: &[f64], vo: &[VoSample], t: f64) -> Option<(P2, Option<i64>)> {
    let j = tv.partition_point(|&x| x < t);
    let b = vo.get(j)?;
    if b.t_s == t {
        return Some((b.p_vo_mm, b.reset));
    }
    let a = vo.get(j.checked_sub(1)?)?;
    if a.reset != b.reset {
        return None;
    }
    let w = if b.t_s > a.t_s {
        (t - a.t_s) / (b.t_s - a.t_s)
    } else {
        0.0
    };
    Some((a.p_vo_mm + (b.p_vo_mm - a.p_vo_mm) * w, a.reset))
}

/// The VO's distances against the UWB's: over windows of [`SCALE_WINDOW_S`] in which the
/// UWB moved at least [`SCALE_MIN_MM`], the VO's displacement over the UWB's. Both are
/// chords of the same motion, so a rotation or shift of the VO frame leaves them alike,
/// while a VO that loses its visual references and underestimates lengths (the paper's
/// failure of the RealSense) shows as ratios below 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VoScale {
    /// Windows compared.
    pub windows: usize,
    /// The ratios' median.
    pub median: f64,
    /// 10th percentile.
    pub p10: f64,
    /// 90th percentile.
    pub p90: f64,
}

impl VoScale {
    /// The summary of `ratios` (any order); `None` for none.
    fn of(mut ratios: Vec<f64>) -> Option<Self> {
        ratios.sort_by(f64::total_cmp);
        Some(Self {
            windows: ratios.len(),
            median: quantile(&ratios, 0.5)?,
            p10: quantile(&ratios, 0.1)?,
            p90: quantile(&ratios, 0.9)?,
        })
    }
}

/// The span (s) of a [`VoScale`] window.
pub const SCALE_WINDOW_S: f64 = 2.0;
/// How often (s) a [`VoScale`] window starts: the windows overlap, so that a flight of
/// short hops still gives a few dozen.
const SCALE_STEP_S: f64 = 0.25;
/// How far (mm) the UWB must move in a window for it to count: several times the UWB's
/// noise, so that the noise does not pass for a scale.
pub const SCALE_MIN_MM: f64 = 500.0;
/// The most windows a [`VoScale`] compares (40 hours at [`SCALE_STEP_S`]); over a longer
/// span they start farther apart.
const MAX_SCALE_WINDOWS: usize = 576_000;
/// Half the span (s) of the UWB fixes whose median stands for the UWB position at a time.
const SCALE_UWB_HALF_S: f64 = 0.25;

/// [`VoScale`] of `uwb` and `vo` (each in time order), `None` with no window to compare.
pub fn vo_scale(uwb: &[UwbSample], vo: &[VoSample]) -> Option<VoScale> {
    let (tu, tv): (Vec<f64>, Vec<f64>) = (
        uwb.iter().map(|u| u.t_s).collect(),
        vo.iter().map(|v| v.t_s).collect(),
    );
    let mut fixes = Vec::new();
    // The spatial median of the fixes within ±SCALE_UWB_HALF_S of `t`, the whole span
    // inside the log (at its ends a one-sided median would lag or lead a moving UWB).
    let (u_first, u_last) = (*tu.first()?, *tu.last()?);
    let mut uwb_at = |t: f64| {
        if t - SCALE_UWB_HALF_S < u_first || t + SCALE_UWB_HALF_S > u_last {
            return None;
        }
        let (a, b) = (
            tu.partition_point(|&x| x < t - SCALE_UWB_HALF_S),
            tu.partition_point(|&x| x <= t + SCALE_UWB_HALF_S),
        );
        (b >= a + 3).then(|| {
            fixes.clear();
            fixes.extend(uwb[a..b].iter().map(|u| u.p_world_mm));
            spatial_median(&fixes, None)
        })
    };
    let vo_at = |t: f64| vo_at(&tv, vo, t);
    let start = tu.first()?.max(*tv.first()?);
    let end = tu.last()?.min(*tv.last()?);
    // Windows counted, not stepped in time, so that no span of times (however long, or
    // however far from 0) loops for ever; at most MAX_SCALE_WINDOWS, spread over the span.
    let span = end - start - SCALE_WINDOW_S;
    if span.is_nan() || span < 0.0 {
        return None;
    }
    let step = SCALE_STEP_S.max(span / MAX_SCALE_WINDOWS as f64);
    let n = (span / step).floor().min(MAX_SCALE_WINDOWS as f64) as usize + 1;
    let mut ratios = Vec::new();
    for k in 0..n {
        let t = start + k as f64 * step;
        let t1 = t + SCALE_WINDOW_S;
        if let (Some(u0), Some(u1), Some((v0, s0)), Some((v1, s1))) =
            (uwb_at(t), uwb_at(t1), vo_at(t), vo_at(t1))
        {
            let du = (u1 - u0).norm();
            let r = (v1 - v0).norm() / du;
            if du.is_finite() && du >= SCALE_MIN_MM && s0 == s1 && r.is_finite() {
                ratios.push(r);
            }
        }
    }
    VoScale::of(ratios)
}

/// Everything [`inspect`] finds.
#[derive(Clone, Debug, PartialEq)]
pub struct Inspection {
    /// The UWB log's timing (gaps: longer than `correction.uwb_stale_s`).
    pub uwb: Cadence,
    /// The VO log's timing (gaps: longer than `correction.vo_stale_s`).
    pub vo: Cadence,
    /// UWB intervals longer than `ekf.gap_s`, where the filter re-initialises (SPEC §4).
    pub uwb_filter_gaps: usize,
    /// [`uwb_noise`].
    pub uwb_noise: Option<Noise>,
    /// [`vo_noise`].
    pub vo_noise: Option<Noise>,
    /// [`vo_summary`].
    pub vo_summary: VoSummary,
    /// Whether the VO is taken in sessions (SPEC §7.3: a `reset` column, or `vo_frame`).
    pub session_mode: bool,
    /// The time both logs cover (s).
    pub overlap_s: Option<(f64, f64)>,
    /// The delay between the logs as they are, before any configured delay
    /// ([`estimate_delay`], within `time.max_delay_s`).
    pub delay: Option<Delay>,
    /// The same delay along the logs, window by window ([`delay_along`]: windows of at
    /// least twice `time.delay_check_s`, the live recheck's).
    pub delay_along: Vec<DelayWindow>,
    /// A rigid fit of the VO to the UWB over `correction.frame_fit_s` ([`estimate_frame`]):
    /// of the whole VO when `fuse` fits its frame (`vo_frame = "estimate"`), else of its
    /// first session (all of it, without a `reset` column). Like everything below that
    /// pairs the two logs by time, it is made on the times `fuse` fuses them on
    /// ([`crate::run::aligned`]: the configured delays subtracted, an `"auto"` one as
    /// `fuse` estimates it), so a delay that is configured does not show in its residual.
    pub frame: Option<Transform>,
    /// [`vo_scale`].
    pub vo_scale: Option<VoScale>,
    /// [`stop_approaches`] within 10 γ, when a plan is given.
    pub stops: Vec<Option<f64>>,
    /// [`stops_in_order`] within γ.
    pub plan_order: PlanOrder,
    /// [`vo_plan_scale`] over those visits.
    pub vo_plan_scale: Option<VoScale>,
    /// What `fuse` checks of the logs as a whole at its end ([`Whole`]: time bases and
    /// length units), of the rows in time order.
    pub whole: Whole,
    /// The UWB fixes that repeat the position of the fix before them exactly, lie at (0,
    /// 0) or jump away and back, of the rows in time order, as `fuse` counts them
    /// ([`UwbSuspects`]).
    pub uwb_suspects: UwbSuspects,
    /// The fixes the gross-fix gate would leave out ([`crate::filter::gross_fixes`]), at
    /// `ekf.gate_k`, or [`crate::filter::GATE_PROBE_K`] while it is off: with that `k`.
    pub uwb_gross: (usize, f64),
    /// The flight's [`hovers`], on the times `fuse` fuses the logs on.
    pub hovers: Vec<Hover>,
    /// [`stop_hover_distances`] of the plan to them, when a plan is given.
    pub stop_hovers: Vec<Option<f64>>,
}

/// Inspects the logs `uwb` and `vo` (each in file order) under `cfg`, and their fit to
/// `plan` (empty for none). The estimates look at the rows in time order only: the rows
/// [`keep_in_order`] keeps, as the importers would (the others are counted in the
/// cadence).
pub fn inspect(cfg: &Config, uwb: &[UwbSample], vo: &VoLog, plan: &[P2]) -> Inspection {
    let vo = &*crate::run::in_world_axes(cfg, vo);
    let tu: Vec<f64> = uwb.iter().map(|u| u.t_s).collect();
    let tv: Vec<f64> = vo.samples.iter().map(|v| v.t_s).collect();
    // The rows the importers would keep: the fewest dropped for the times to be in order.
    // Borrowed when every row is kept, as in any log whose times never go back.
    fn in_order<'a, T: Copy>(rows: &'a [T], ts: &[f64]) -> std::borrow::Cow<'a, [T]> {
        let keep = keep_in_order(ts);
        if keep.iter().all(|&k| k) {
            return std::borrow::Cow::Borrowed(rows);
        }
        rows.iter()
            .zip(keep)
            .filter_map(|(r, k)| k.then_some(*r))
            .collect()
    }
    let (uwb_ok, vo_ok) = (in_order(uwb, &tu), in_order(&vo.samples, &tv));
    let uc = cadence(&tu, cfg.correction.uwb_stale_s);
    let vc = cadence(&tv, cfg.correction.vo_stale_s);
    let overlap_s = uc.span_s.zip(vc.span_s).and_then(|((a0, a1), (b0, b1))| {
        let (s, e) = (a0.max(b0), a1.min(b1));
        (s < e).then_some((s, e))
    });
    let session_mode = crate::methods::session_mode(cfg, vo.has_reset);
    // What the two logs say together is judged on the times `fuse` fuses them on; the
    // delay alone is estimated on the logs as they are.
    let (uwb_al, vo_al) = crate::run::aligned(cfg, &uwb_ok, &vo_ok);
    let plan_order = stops_in_order(plan, &uwb_al, cfg.detector.gamma_mm);
    let hovers_found = hovers(&uwb_al, &vo_al, cfg);
    Inspection {
        uwb_filter_gaps: count_gaps(&tu, cfg.ekf.gap_s),
        uwb: uc,
        vo: vc,
        uwb_noise: uwb_noise(&uwb_ok),
        vo_noise: vo_noise(&vo_ok),
        vo_summary: vo_summary(&vo_ok, cfg),
        session_mode,
        overlap_s,
        delay: estimate_delay(&uwb_ok, &vo_ok, cfg.time.max_delay_s),
        delay_along: delay_along(
            &uwb_ok,
            &vo_ok,
            2.0 * cfg.time.delay_check_s,
            cfg.time.max_delay_s,
        ),
        frame: if cfg.correction.vo_frame == crate::config::VoFrame::Estimate {
            estimate_frame(&uwb_al, &vo_al, cfg.correction.frame_fit_s, false)
        } else {
            estimate_first_session_frame(&uwb_al, &vo_al, cfg.correction.frame_fit_s)
        },
        vo_scale: vo_scale(&uwb_al, &vo_al),
        stops: stop_approaches(plan, &uwb_ok, 10.0 * cfg.detector.gamma_mm),
        vo_plan_scale: vo_plan_scale(plan, &plan_order.visits, &vo_al),
        plan_order,
        whole: Whole::of(&uwb_al, &vo_al, plan),
        uwb_suspects: UwbSuspects::of(&uwb_ok, &cfg.ekf),
        stop_hovers: stop_hover_distances(plan, &hovers_found),
        hovers: hovers_found,
        uwb_gross: {
            let k = if cfg.ekf.gate_k > 0.0 {
                cfg.ekf.gate_k
            } else {
                crate::filter::GATE_PROBE_K
            };
            (crate::filter::gross_fixes(&uwb_ok, cfg, k), k)
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::p2;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn the_cadence_counts_rates_gaps_repeats_and_steps_back() {
        let mut ts: Vec<f64> = (0..100).map(|k| k as f64 * 0.04).collect();
        ts.extend((0..50).map(|k| 5.0 + k as f64 * 0.04)); // a gap of 1.04 s after 3.96 s
        ts.push(ts[ts.len() - 1]); // a repeated time
        ts.push(6.0); // back in time
        ts.push(7.0);
        let c = cadence(&ts, 0.2);
        assert_eq!(c.n, 153);
        assert_eq!((c.repeated, c.backwards, c.gaps), (1, 1, 2), "{c:?}");
        // Its next row (7.0) is past the one before it: one row out of turn, no clock.
        assert_eq!(c.longest_back, None, "{c:?}");
        // The rows after it behind too: a clock that went back.
        let mut clock = ts.clone();
        clock.truncate(152);
        clock.extend([1.0, 1.04, 1.08]);
        let stepped = cadence(&clock, 0.2);
        assert_eq!(stepped.longest_back, Some((ts[151], 1.0)), "{stepped:?}");
        assert!((c.rate_hz().expect("rate") - 25.0).abs() < 1e-6, "{c:?}");
        let (at, len) = c.longest.expect("longest");
        assert!(
            (at - 3.96).abs() < 1e-9 && (len - 1.04).abs() < 1e-9,
            "{c:?}"
        );
        assert_eq!(c.span_s, Some((0.0, 7.0)));
        assert_eq!(cadence(&[], 0.2), Cadence::default());
        assert_eq!(cadence(&[1.0], 0.2).median_dt_s, None);
    }

    fn noisy(sigma: f64, v_mm_s: f64, n: usize, seed: u64) -> Vec<UwbSample> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let e = Normal::new(0.0, sigma).expect("sd");
        (0..n)
            .map(|k| {
                let t = k as f64 / 27.0;
                UwbSample::at(
                    t,
                    p2(
                        1000.0 + v_mm_s * t + e.sample(&mut rng),
                        500.0 + e.sample(&mut rng),
                    ),
                )
            })
            .collect()
    }

    #[test]
    fn logs_are_taken_as_swapped_only_when_the_vo_is_much_the_noisier() {
        assert!(swapped_logs(Some(1.0), Some(60.0)));
        assert!(!swapped_logs(Some(60.0), Some(1.0)));
        assert!(!swapped_logs(Some(10.0), Some(SWAPPED_NOISE_RATIO * 10.0)));
        assert!(!swapped_logs(None, Some(60.0)) && !swapped_logs(Some(1.0), None));
        // The VO's estimate is the UWB's on the same positions.
        let u = noisy(20.0, 300.0, 2_000, 9);
        let v: Vec<VoSample> = u
            .iter()
            .map(|f| VoSample::at(f.t_s, f.p_world_mm))
            .collect();
        assert_eq!(vo_noise_sigma_mm(&v), uwb_noise_sigma_mm(&u));
    }

    /// A fix `(t_s, p)` every `dt` s, or at jittered intervals of `dt` times 0.5 to 2, with
    /// Gaussian noise of σ `sx` along x and `sy` along y, moving along x at `v_mm_s`.
    fn track(sx: f64, sy: f64, v_mm_s: f64, dt: f64, jitter: bool, n: usize) -> Vec<(f64, P2)> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let (ex, ey) = (
            Normal::new(0.0, sx).expect("sd"),
            Normal::new(0.0, sy).expect("sd"),
        );
        let u = rand_distr::Uniform::new(0.5, 2.0);
        let mut t = 0.0;
        (0..n)
            .map(|_| {
                t += if jitter { dt * u.sample(&mut rng) } else { dt };
                let p = p2(v_mm_s * t + ex.sample(&mut rng), ey.sample(&mut rng));
                (t, p)
            })
            .collect()
    }

    #[test]
    fn the_neighbour_factor_is_that_of_gaussian_noise() {
        // Times 0, 1, 2, …: every window too long for the span rule, so drawn without it.
        let t = track(1.0, 1.0, 0.0, 1.0, false, 300_000);
        let d: Vec<P2> = (t.windows(5))
            .map(|w| {
                let w: Vec<_> = w.iter().map(|&(k, p)| (k * 1e-6, p)).collect();
                neighbour_offset(&w).expect("within the span")
            })
            .collect();
        let n = Noise::of(&d).expect("terms");
        assert!((n.sigma_mm() - 1.0).abs() < 0.01, "{n:?}");
        assert!(n.axes_mm.iter().all(|a| (a - 1.0).abs() < 0.01), "{n:?}");
        assert_eq!(n.terms, 300_000 - 4);
        // Offsets whose squares overflow give a finite σ.
        let far = Noise::of(&[p2(1e300, -1e300)]).expect("one term");
        assert!(
            far.sigma_mm().is_finite() && far.sigma_mm() > 1e300,
            "{far:?}"
        );
    }

    #[test]
    fn the_noise_is_read_along_each_axis_and_at_a_sparse_rate() {
        for (dt, jitter, v) in [
            (1.0 / 27.0, false, 400.0),
            (0.185, true, 300.0),
            (0.125, true, 0.0),
        ] {
            let n = noise(&track(80.0, 30.0, v, dt, jitter, 5_000)).expect("estimate");
            let [x, y] = n.axes_mm;
            assert!(
                (x / 80.0 - 1.0).abs() < 0.06 && (y / 30.0 - 1.0).abs() < 0.06,
                "{dt}: {n:?}"
            );
            // Most windows are taken, a 5 Hz Pozyx's (0.74 s of five fixes) too.
            assert!(n.terms > 3_000, "{dt}: {n:?}");
        }
        // Five fixes a second apart or more, or one interval far past the others': none.
        assert_eq!(noise(&track(80.0, 30.0, 0.0, 0.26, false, 500)), None);
        let gap = [0.0, 0.1, 0.2, 0.3, 0.9].map(|t| (t, p2(0.0, 0.0)));
        assert_eq!(neighbour_offset(&gap), None);
        let even = [0.0, 0.2, 0.4, 0.6, 0.8].map(|t| (t, p2(0.0, 0.0)));
        assert_eq!(neighbour_offset(&even), Some(p2(0.0, 0.0)));
    }

    #[test]
    fn the_noise_estimate_reads_sigma_at_a_hover_and_in_flight() {
        for (sigma, v) in [(50.0, 0.0), (50.0, 400.0), (10.0, 0.0), (70.0, 1000.0)] {
            let s = uwb_noise_sigma_mm(&noisy(sigma, v, 20_000, 5)).expect("estimate");
            assert!((s / sigma - 1.0).abs() < 0.05, "σ {sigma} at {v} mm/s: {s}");
        }
        // Five fixes spanning more than the §5 window give no estimate.
        let sparse: Vec<_> = (0..20)
            .map(|k| UwbSample::at(k as f64, p2(0.0, 0.0)))
            .collect();
        assert_eq!(uwb_noise_sigma_mm(&sparse), None);
    }

    #[test]
    fn stops_are_approached_by_the_median_track_not_by_a_spike() {
        let plan = [p2(1000.0, 500.0), p2(3000.0, 500.0), p2(1000.0, 900.0)];
        let mut uwb = noisy(5.0, 0.0, 200, 2);
        // A spike of one fix onto the second stop does not reach it.
        uwb[100].p_world_mm = p2(3000.0, 500.0);
        let a = stop_approaches(&plan, &uwb, 1000.0);
        assert!(a[0].expect("hovered") < 10.0, "{a:?}");
        assert_eq!(a[1], None, "{a:?}");
        assert!((a[2].expect("near") - 400.0).abs() < 10.0, "{a:?}");
    }

    /// A flight that hovers 2 s at each point of `points` in turn, at 27 Hz, hopping
    /// between them in 1 s.
    fn tour(points: &[P2]) -> Vec<UwbSample> {
        let mut out = Vec::new();
        let mut t = 0.0;
        for w in points
            .windows(2)
            .chain(std::iter::once(&points[points.len() - 1..]))
        {
            let (a, b) = (w[0], *w.get(1).unwrap_or(&w[0]));
            for k in 0..81 {
                let f = (k as f64 / 27.0 - 2.0).clamp(0.0, 1.0);
                out.push(UwbSample::at(t, a + (b - a) * f));
                t += 1.0 / 27.0;
            }
        }
        out
    }

    /// A plan in the order flown is reached in order, a loop over the same points too;
    /// the same plan reversed is not, and says where its order first breaks.
    #[test]
    fn the_plan_order_is_held_to_the_visits() {
        let pts = [
            p2(0.0, 0.0),
            p2(1000.0, 0.0),
            p2(1000.0, 1000.0),
            p2(0.0, 1000.0),
        ];
        let counts = |o: &PlanOrder| (o.reached, o.in_order, o.first_out_of_order);
        let o = stops_in_order(&pts, &tour(&pts), 100.0);
        assert_eq!(counts(&o), (4, 4, None));
        // Each visit's middle: `tour` hovers 2 s at each point, 3 s apart, and comes within
        // γ of it 0.1 s before (the last point it never leaves).
        for (k, v) in o.visits.iter().enumerate().take(3) {
            let mid = v.expect("visited");
            assert!((mid - (3.0 * k as f64 + 1.0)).abs() < 0.1, "{k}: {mid}");
        }
        let looped: Vec<P2> = pts.iter().chain(&pts).copied().collect();
        let o = stops_in_order(&looped, &tour(&looped), 100.0);
        assert_eq!(counts(&o), (8, 8, None));
        let reversed: Vec<P2> = pts.iter().rev().copied().collect();
        let o = stops_in_order(&reversed, &tour(&pts), 100.0);
        assert_eq!((o.reached, o.in_order), (4, 1), "{o:?}");
        assert!(o.first_out_of_order.is_some(), "{o:?}");
        // A stop never reached is not out of order.
        let far = [pts[0], p2(9000.0, 0.0), pts[1]];
        let o = stops_in_order(&far, &tour(&pts), 100.0);
        assert_eq!(counts(&o), (2, 2, None));
        // A stop reached only on a later lap is left out, and the rest stay in order: the
        // flight missed stop 1 on its first lap (a plan of two laps, the first without it).
        let flown = [pts[0], pts[2], pts[3], pts[0], pts[1], pts[2], pts[3]];
        let o = stops_in_order(&looped, &tour(&flown), 100.0);
        assert_eq!((o.reached, o.in_order), (8, 7), "{o:?}");
        assert_eq!(o.first_out_of_order, Some(1), "{o:?}");
    }

    /// The frame fit pairs the logs on the times `fuse` fuses them on: a UWB 0.3 s late
    /// leaves a residual as the logs are, none with that delay configured or estimated.
    #[test]
    fn the_frame_is_fitted_on_the_times_fuse_fuses_on() {
        use crate::config::{Auto, DelaySetting};
        let square = [
            p2(0.0, 0.0),
            p2(1000.0, 0.0),
            p2(1000.0, 1000.0),
            p2(0.0, 1000.0),
        ];
        let pts: Vec<P2> = (0..12).map(|k| square[k % 4]).collect();
        let track = tour(&pts);
        let vo = VoLog {
            samples: track
                .iter()
                .map(|u| VoSample::at(u.t_s, u.p_world_mm))
                .collect(),
            has_reset: false,
        };
        let late = crate::run::shift_uwb(&track, -0.3);
        let fit = |d: DelaySetting| {
            let mut cfg = Config::default();
            cfg.time.uwb_delay_s = d;
            let f = inspect(&cfg, &late, &vo, &pts);
            let delay = f.delay.expect("delay").uwb_delay_s;
            assert!((delay - 0.3).abs() < 0.02, "{d:?}: {delay}");
            let fr = f.frame.expect("frame");
            (fr.rms_mm, f.plan_order.in_order)
        };
        let (unset, order) = fit(DelaySetting::Fixed(0.0));
        assert!(unset > 50.0, "{unset}");
        assert_eq!(order, 12);
        let (set, order) = fit(DelaySetting::Fixed(0.3));
        assert!(set < 1e-6, "{set}");
        assert_eq!(order, 12);
        let (auto, _) = fit(DelaySetting::Auto(Auto::Auto));
        assert!(auto < unset / 5.0, "{auto} against {unset}");
    }

    /// The VO against the plan's hops: 0.8 of them for a VO that reads 0.8 of every
    /// length, whatever its frame; nothing over fewer than 3 hops.
    #[test]
    fn the_vo_is_held_to_the_plans_hops() {
        let pts = [
            p2(0.0, 0.0),
            p2(1000.0, 0.0),
            p2(1000.0, 1000.0),
            p2(0.0, 1000.0),
            p2(0.0, 0.0),
        ];
        let uwb = tour(&pts);
        let vo: Vec<VoSample> = uwb
            .iter()
            .map(|u| VoSample::at(u.t_s, p2(-u.p_world_mm.y, u.p_world_mm.x) * 0.8))
            .collect();
        let visits = stops_in_order(&pts, &uwb, 100.0).visits;
        let s = vo_plan_scale(&pts, &visits, &vo).expect("four hops");
        assert_eq!(s.windows, 4);
        assert!((s.median - 0.8).abs() < 0.01, "{s:?}");
        assert_eq!(vo_plan_scale(&pts[..3], &visits[..3], &vo), None);
    }

    #[test]
    fn the_vo_scale_reads_a_vo_that_loses_lengths_in_any_frame() {
        // Out and back along x at 400 mm/s, 30 s: the UWB with 50 mm noise, the VO turned
        // by 1 rad and shifted, and, in `lossy`, covering 60 % of the distance from 10 s
        // to 20 s.
        let uwb: Vec<_> = noisy(50.0, 0.0, 30 * 27, 9)
            .into_iter()
            .map(|mut u| {
                let x = 400.0 * (u.t_s % 10.0);
                u.p_world_mm += p2(x, 0.0);
                u
            })
            .collect();
        let vo = |lossy: bool| -> Vec<VoSample> {
            let (s, c) = 1.0f64.sin_cos();
            let mut x = 0.0;
            (0..6000)
                .map(|k| {
                    let t = k as f64 * 0.005;
                    let scale = if lossy && (10.0..20.0).contains(&t) {
                        0.6
                    } else {
                        1.0
                    };
                    // Speed along x: 400 mm/s, then back to 0 at each 10 s.
                    let p = p2(c * x, s * x) + p2(-300.0, 800.0);
                    if (t + 0.005) % 10.0 < 0.005 {
                        x -= 4000.0 * scale - 2.0 * scale;
                    } else {
                        x += 2.0 * scale;
                    }
                    VoSample::at(t, p)
                })
                .collect()
        };
        let good = vo_scale(&uwb, &vo(false)).expect("windows");
        assert!(good.windows > 60, "{good:?}");
        assert!(
            (good.median - 1.0).abs() < 0.03 && good.p10 > 0.9,
            "{good:?}"
        );
        let lossy = vo_scale(&uwb, &vo(true)).expect("windows");
        assert!((lossy.p10 - 0.6).abs() < 0.05, "{lossy:?}");
        assert!(lossy.p90 > 0.95, "{lossy:?}");
    }

    /// The fuzz target's timeout: fixes 8.9e14 s apart, and times where adding a window
    /// changes nothing. The windows are counted, so both end at once, and the first
    /// window of the long span still compares the motion at its start.
    #[test]
    fn the_vo_scale_ends_on_any_span_of_times() {
        // 4 s at 400 mm/s, the UWB at 27 Hz from t = 0, the VO at 200 Hz from 0.5 s, then
        // one last sample of each 8.9e14 s later.
        let far = 888_888_888_888_888.0;
        let at = |t: f64| p2(400.0 * t, 0.0);
        let mut uwb: Vec<_> = (0..108)
            .map(|k| UwbSample::at(k as f64 / 27.0, at(k as f64 / 27.0)))
            .collect();
        let mut vo: Vec<_> = (100..800)
            .map(|k| VoSample::at(k as f64 / 200.0, at(k as f64 / 200.0)))
            .collect();
        uwb.push(UwbSample::at(far, p2(50.0, 0.0)));
        vo.push(VoSample::at(far, p2(13.0, 0.0)));
        let s = vo_scale(&uwb, &vo).expect("the first window");
        assert_eq!(s.windows, 1, "{s:?}");
        assert!((s.median - 1.0).abs() < 1e-9, "{s:?}");
        for (a, b) in [(1e300, 1e300), (1e300, 1.0000001e300)] {
            let uwb = [
                UwbSample::at(a, p2(0.0, 0.0)),
                UwbSample::at(b, p2(50.0, 0.0)),
            ];
            let vo = [
                VoSample::at(a, p2(0.0, 0.0)),
                VoSample::at(b, p2(13.0, 0.0)),
            ];
            assert_eq!(vo_scale(&uwb, &vo), None, "{a} {b}");
        }
    }

    /// Finite times and positions further apart than an f64 holds give no infinite finding.
    #[test]
    fn extreme_finite_values_give_finite_findings() {
        let big = f64::MAX / 2.0;
        let uwb: Vec<_> = (0..12)
            .map(|k| {
                let s = if k % 2 == 0 { big } else { -big };
                UwbSample::at(if k == 11 { big } else { k as f64 * 0.04 }, p2(s, -s))
            })
            .collect();
        let vo = VoLog {
            samples: (0..12)
                .map(|k| {
                    VoSample::at(
                        k as f64 * 0.04,
                        p2(if k % 2 == 0 { big } else { -big }, 0.0),
                    )
                })
                .collect(),
            has_reset: false,
        };
        let f = inspect(
            &Config::default(),
            &uwb,
            &vo,
            &[p2(0.0, 0.0), p2(big, -big)],
        );
        let finite = |x: Option<f64>| x.is_none_or(f64::is_finite);
        assert!(finite(f.uwb.median_dt_s) && finite(f.uwb.p95_dt_s), "{f:?}");
        assert!(
            f.uwb
                .longest
                .is_none_or(|(a, l)| a.is_finite() && l.is_finite()),
            "{f:?}"
        );
        assert!(
            [f.uwb_noise, f.vo_noise].iter().flatten().all(|n| {
                finite(Some(n.sigma_mm())) && n.axes_mm.iter().all(|a| finite(Some(*a)))
            }) && finite(f.vo_summary.top_speed_mm_s),
            "{f:?}"
        );
        assert!(f.stops.iter().all(|d| finite(*d)), "{f:?}");
        assert_eq!(cadence(&[-big, big], 1.0).gaps, 1);
    }

    #[test]
    fn the_vo_summary_counts_sessions_confidence_and_top_speed() {
        let vo: Vec<VoSample> = (0..400)
            .map(|k| {
                let t = k as f64 * 0.005;
                let mut v = VoSample::at(t, p2(300.0 * t, 0.0));
                v.reset = Some(i64::from(k >= 200));
                v.confidence = (k % 2 == 0).then_some(3.0);
                v
            })
            .collect();
        let s = vo_summary(&vo, &Config::default());
        assert_eq!(s.sessions, 2);
        assert_eq!((s.confidence, s.no_confidence), ([0, 0, 0, 200], 200));
        let top = s.top_speed_mm_s.expect("speed");
        assert!((top - 300.0).abs() < 1.0, "{top}");
    }
}
