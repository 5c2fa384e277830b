//! Every method of the paper behind one streaming interface (SPEC §7, §8): samples in
//! timestamp order in, estimates and events out.
//!
//! [`SelfCorrective`] is the paper's method (components A, B and C); the baselines of
//! Table 1 and the `hybrid` variant reuse its pieces. [`Pipeline`] wraps any of them with
//! the input checks every caller needs (finite values, per-sensor time order).

use std::collections::VecDeque;

use crate::align::{Estimated, OpeningCheck};
use crate::config::{Config, DelaySetting, Divergence, Method, VoAxes, VoFrame};
use crate::derive::RateRules;
use crate::detector::{Detector, InstanceEnd, Obs, Step, VoSpeed};
use crate::filter::{Consistency, Init, Tracker};
use crate::frame::{FrameChange, Frames};
use crate::noise_floor::NoiseFloor;
use crate::types::{
    median, median_p2, Estimate, Event, EventKind, Moments, Outputs, Sample, Source, StopRecord,
    StopSource, UwbSample, VoSample, P2,
};
use crate::whole::Whole;

/// A fusion method as a streaming state machine.
pub trait Fuser: Send {
    /// Processes one sample; appends what it produces to `out`.
    fn push(&mut self, sample: &Sample, out: &mut Outputs);
    /// Ends the data: closes an open stop instance and reports stops never reached.
    fn finish(&mut self, out: &mut Outputs);
    /// The stops resolved so far (empty for methods without a detector).
    fn stops(&self) -> &[StopRecord];
    /// Number of VO restarts (corrections) requested.
    fn restarts(&self) -> usize;
    /// Which method this is.
    fn method(&self) -> Method;
    /// What the rate rules beyond SPEC did to the UWB filter's measurements (none for a
    /// method without one).
    fn rate_rules(&self) -> RateRules {
        RateRules::default()
    }
    /// Starts estimating how consistent the innovations of the filters whose variance the
    /// estimates carry are with their P and R ([`Consistency`]; beyond SPEC). The estimates
    /// are unchanged. Nothing for a method without a filter.
    fn track_consistency(&mut self) {}
    /// That estimate, once tracked and updated: the filter's whose innovations run the
    /// furthest past its P and R.
    fn consistency(&self) -> Option<Consistency> {
        None
    }
    /// What the method has to say about the run as a whole once the data have ended
    /// (kept in [`Warnings::whole`], said however many warnings came before).
    fn run_notes(&self) -> Vec<String> {
        Vec::new()
    }
}

/// The one of two filters' consistency estimates whose innovations run the furthest past
/// its P and R.
fn worse(a: Option<&Consistency>, b: Option<&Consistency>) -> Option<Consistency> {
    let ratio = |c: &Option<&Consistency>| c.and_then(Consistency::ratio);
    if ratio(&b) > ratio(&a) {
        b.copied()
    } else {
        a.or(b).copied()
    }
}

/// Whether VO positions are per-session frames (SPEC §7.3 default rule).
pub fn session_mode(cfg: &Config, vo_has_reset: bool) -> bool {
    match cfg.correction.vo_frame {
        VoFrame::World | VoFrame::Estimate => false,
        VoFrame::Session => true,
        VoFrame::Auto => vo_has_reset,
    }
}

/// Builds the method `m`, fed its VO in the world's axes (`correction.vo_axes`).
pub fn build(m: Method, cfg: &Config, plan: &[P2], session: bool) -> Box<dyn Fuser> {
    let fuser: Box<dyn Fuser> = match m {
        Method::SelfCorrective => Box::new(SelfCorrective::new(cfg, plan, session, true)),
        Method::Hybrid => Box::new(Hybrid::new(cfg, plan, session)),
        Method::Vo | Method::Uwb | Method::CtraUwb | Method::FusionAvg | Method::FusionDirect => {
            Box::new(Baseline::new(m, cfg, plan, session))
        }
    };
    let axes = cfg.correction.vo_axes;
    if axes.is_identity() {
        fuser
    } else {
        Box::new(InWorldAxes { inner: fuser, axes })
    }
}

/// Beyond SPEC: a method whose VO samples come in axes of their own
/// (`correction.vo_axes`), each mapped to the world's before the method reads it. The
/// default takes the VO as it is and builds no wrapper, so its samples pay nothing.
struct InWorldAxes {
    inner: Box<dyn Fuser>,
    axes: VoAxes,
}

impl Fuser for InWorldAxes {
    fn push(&mut self, sample: &Sample, out: &mut Outputs) {
        match sample {
            Sample::Vo(v) => self.inner.push(&Sample::Vo(self.axes.sample(v)), out),
            Sample::Uwb(_) => self.inner.push(sample, out),
        }
    }
    fn finish(&mut self, out: &mut Outputs) {
        self.inner.finish(out);
    }
    fn stops(&self) -> &[StopRecord] {
        self.inner.stops()
    }
    fn restarts(&self) -> usize {
        self.inner.restarts()
    }
    fn method(&self) -> Method {
        self.inner.method()
    }
    fn rate_rules(&self) -> RateRules {
        self.inner.rate_rules()
    }
    fn track_consistency(&mut self) {
        self.inner.track_consistency();
    }
    fn consistency(&self) -> Option<Consistency> {
        self.inner.consistency()
    }
}

#[derive(Clone, Copy, Debug)]
struct InstVo {
    x_o: P2,
    y_o: Option<P2>,
    hovering: bool,
    session: i64,
}

/// A sensor's last sample and its staleness limit (SPEC §7.1: VO 0.1 s, UWB 0.2 s, several
/// samples at 200 and 27 Hz). With `time.rate_adaptive` the limit is at least 1.5 times
/// the shorter of the last two sampling intervals, so that it does not flicker between
/// the samples of a sparser sensor, while a single gap does not stretch it.
#[derive(Clone, Copy, Debug)]
struct Cadence {
    base_s: f64,
    adaptive: bool,
    last: Option<f64>,
    /// The interval before the last one.
    last_dt: f64,
    limit_s: f64,
}

impl Cadence {
    /// No sample yet, a limit of `base_s`.
    fn new(base_s: f64, cfg: &Config) -> Self {
        Self {
            base_s,
            adaptive: cfg.time.rate_adaptive,
            last: None,
            last_dt: f64::INFINITY,
            limit_s: base_s,
        }
    }

    /// A sample at `t`.
    fn push(&mut self, t: f64) {
        let dt = self.last.map(|l| t - l);
        self.last = Some(t);
        if let Some(dt) = dt.filter(|&dt| self.adaptive && dt > 0.0) {
            self.limit_s = self.base_s.max(1.5 * self.last_dt.min(dt));
            self.last_dt = dt;
        }
    }

    /// The time of the last sample.
    fn last(&self) -> Option<f64> {
        self.last
    }

    /// Whether a sample came within the limit before `t`.
    fn fresh(&self, t: f64) -> bool {
        self.last.is_some_and(|l| t - l <= self.limit_s)
    }

    /// The limit (s).
    fn limit(&self) -> f64 {
        self.limit_s
    }
}

/// Beyond the paper: the VO anchored on the raw UWB of the current hover
/// (`correction.hover_anchor`, off by default; SPEC §7.1 outputs y_o or one filtered fix).
///
/// While the drone hovers, the corrected VO y_o follows it closely and is wrong by an
/// offset, the error accumulated since the last correction. The fixes of the UWB measure
/// that offset as d = u − y_o, each with the UWB's full noise, and their mean over the
/// hover so far measures it with a standard error that falls as 1/√n: at a hover it is
/// a better position than either single source, the filtered UWB lagging at each arrival
/// (ARCHITECTURE.md, "What the reproduction found", item 1) and the VO off by its drift.
/// The raw fixes are averaged, not the filtered ones, whose errors are correlated and
/// lag. Nothing is fitted to a noise level: the standard error is the fixes' own.
///
/// Once a hover has `hover_anchor_min_fixes` fixes, each hovering VO sample is output as
/// y_o where the mean offset is within `hover_anchor_k` standard errors of zero (the two
/// sensors agree) and as y_o plus the mean offset elsewhere (source `fused`). A hover
/// begins at a VO sample slower than SPEC §6's hover speed and lasts while the VO stays
/// within `hover_anchor_radius_mm` of where it began, whatever its speed
/// ([`HoverAnchor::holds`]): a drone holding position wobbles, and the VO's own noise
/// crosses the hover speed now and then, neither of which changes the offset. A VO sample
/// beyond the radius, a change of VO frame or a VO with no world position starts over; the
/// end of a stop instance does not, and its correction, if any, moves the hover's offsets
/// with the VO ([`HoverAnchor::shift`]). A
/// frozen VO "hovers" while the drone flies on: a VO sample with confidence 0 (the
/// tracker's own "failed") is never anchored, and for a VO log without a confidence, fresh
/// filtered UWB farther than γ from the anchored position for `absent_s` (SPEC §6's
/// absence rule) lets go until the VO moves again. The divergence decisions and the
/// corrections of §7.2 are SPEC's, unchanged, unless `correction.hover_anchor_corrects`
/// lets the anchor decide and size the corrections ([`HoverAnchor::correction`]); that
/// option measures the hovers whether or not the anchor sets the output.
///
/// The mean is taken over the hover's inliers ([`HoverAnchor::estimate`]): a multipath
/// spike or a logger glitch would otherwise move it by its error over n (one 4 m fix of a
/// real static log in a 5 s hover at 27 Hz moves it by 30 mm). An NLOS burst that makes
/// up most of the fixes seen so far moves the median with it, and is not left out.
#[derive(Clone, Debug)]
struct HoverAnchor {
    min_fixes: u32,
    k: f64,
    reject_k: f64,
    floor_mm: f64,
    gamma_mm: f64,
    absent_s: f64,
    radius_mm: f64,
    /// The last hovering VO sample's y_o, while the hover lasts.
    vo: Option<P2>,
    /// Where the hover began (its first VO sample's y_o), with `radius_mm` > 0.
    began: Option<P2>,
    /// Since when fresh UWB has put the drone farther than γ from the anchored position.
    far_since: Option<f64>,
    /// Set when the drone left a frozen VO ([`HoverAnchor::left`]): no anchoring until the
    /// VO moves again.
    let_go: bool,
    /// The offsets u − y_o of the hover's fixes, oldest first (the newest
    /// [`HOVER_MAX_FIXES`]).
    offsets: VecDeque<P2>,
    /// The inlier test in force ([`HoverAnchor::fit`]): the offsets' centre and the
    /// largest distance from it of an inlier.
    centre: P2,
    limit: f64,
    /// Fixes added since the last [`HoverAnchor::fit`]; `None` before the first.
    since_fit: Option<usize>,
    /// The inliers of `offsets` under the test in force: their count, sum and sum of
    /// squared norms.
    inliers: Moments,
    scratch: Vec<f64>,
    /// `hover_anchor_early`: over the flight's hovers that ended with an estimate, Σ (n − 1)
    /// σ² of their inlier offsets and Σ (n − 1), which pool the variance of one fix's offset.
    pooled: Option<(f64, f64)>,
}

/// The fixes one hover anchor keeps (2.5 minutes at 27 Hz); older ones are forgotten.
pub(crate) const HOVER_MAX_FIXES: usize = 4096;

/// Up to this many fixes the inlier test is refitted at every fix; beyond, once the hover
/// has gained 1/[`HOVER_REFIT_FRACTION`] of its fixes since the last fit.
const HOVER_EXACT_FIXES: usize = 256;
const HOVER_REFIT_FRACTION: usize = 64;

impl HoverAnchor {
    fn new(cfg: &Config) -> Self {
        Self {
            min_fixes: cfg.correction.hover_anchor_min_fixes.max(2),
            k: cfg.correction.hover_anchor_k,
            reject_k: cfg.correction.hover_anchor_reject_k,
            floor_mm: cfg.detector.alpha_mm,
            gamma_mm: cfg.detector.gamma_mm,
            absent_s: cfg.detector.absent_s,
            radius_mm: cfg.correction.hover_anchor_radius_mm,
            vo: None,
            began: None,
            far_since: None,
            let_go: false,
            offsets: VecDeque::new(),
            centre: P2::zeros(),
            limit: f64::INFINITY,
            since_fit: None,
            inliers: Moments::default(),
            scratch: Vec::new(),
            pooled: cfg.correction.hover_anchor_early.then_some((0.0, 0.0)),
        }
    }

    /// A VO sample outside the hover ([`HoverAnchor::holds`]): the hover ends, and a new one
    /// may be anchored.
    fn moved(&mut self) {
        self.reset();
        self.let_go = false;
    }

    /// The drone left while the VO still hovers (a frozen VO): no anchoring until the VO
    /// moves again. The hover's offsets, which include the drone's travel, are not pooled.
    fn let_go(&mut self) {
        self.clear();
        self.let_go = true;
    }

    /// Ends the hover: its fixes' noise joins the pool ([`HoverAnchor::early`]) and its
    /// offsets start over.
    fn reset(&mut self) {
        if let (Some((_, var_mean)), Some((sum_var, dof))) = (self.estimate(), self.pooled) {
            let n = f64::from(self.inliers.n());
            self.pooled = Some((sum_var + (n - 1.0) * var_mean * n, dof + n - 1.0));
        }
        self.clear();
    }

    /// Starts the hover's offsets over.
    fn clear(&mut self) {
        self.vo = None;
        self.began = None;
        self.far_since = None;
        self.offsets.clear();
        self.since_fit = None;
        self.inliers = Moments::default();
    }

    /// Whether fresh filtered UWB (`y_u`, `None` when stale) has put the drone farther than
    /// γ from the anchored position `q` for `absent_s` at `t`, with no inlier fix of the
    /// hover in that time (with `reject_k` > 0): one gross fix moves the filtered UWB for
    /// several fixes, a departure moves every fix.
    fn left(&mut self, t: f64, q: P2, y_u: Option<P2>) -> bool {
        if y_u.is_some_and(|y| (q - y).norm() > self.gamma_mm) {
            t - *self.far_since.get_or_insert(t) >= self.absent_s
        } else {
            self.far_since = None;
            false
        }
    }

    /// The end of a stop instance, which moved the VO by the correction `delta`, if any,
    /// or `aligned` a waiting VO session: the hover goes on, its offsets moved with the VO
    /// ([`HoverAnchor::shift`]); a new alignment, and with `radius_mm` = 0 (the rule before
    /// the radius) any end, starts it over.
    fn instance_ended(&mut self, delta: Option<P2>, aligned: bool) {
        if aligned || self.radius_mm <= 0.0 {
            self.reset();
        } else if let Some(d) = delta {
            self.shift(d);
        }
    }

    /// The VO moved by `delta` (a correction): the offsets to it move by −`delta`.
    fn shift(&mut self, delta: P2) {
        self.vo = self.vo.map(|v| v + delta);
        self.began = self.began.map(|b| b + delta);
        for d in &mut self.offsets {
            *d -= delta;
        }
        if self.since_fit.is_some() {
            self.fit();
        }
    }

    /// Whether the VO sample `y_o` belongs to the hover: with `radius_mm` > 0, once a hover
    /// has begun, while it stays within `radius_mm` of where the hover began, whatever its
    /// speed (a drone wobbling faster than `detector.hover_speed_mm_s` keeps one hover,
    /// and one creeping away ends it); otherwise, and before, while it `hovers` (SPEC §6's
    /// VO speed test).
    fn holds(&self, y_o: P2, hovers: bool) -> bool {
        // `began` is only set with a radius (`see_vo`).
        self.began
            .map_or(hovers, |b| (y_o - b).norm() <= self.radius_mm)
    }

    /// A VO sample of the hover.
    fn see_vo(&mut self, y_o: P2) {
        if !self.let_go {
            self.vo = Some(y_o);
            if self.radius_mm > 0.0 {
                self.began.get_or_insert(y_o);
            }
        }
    }

    /// A raw UWB fix while the last VO sample, fresh, hovers.
    fn see_uwb(&mut self, u: P2) {
        if let Some(y_o) = self.vo {
            if self.offsets.len() == HOVER_MAX_FIXES {
                if let Some(d) = self.offsets.pop_front().filter(|&d| self.is_inlier(d)) {
                    self.inliers.remove(d);
                }
            }
            let d = u - y_o;
            self.offsets.push_back(d);
            let inlier = self.add(d);
            // A fix that agrees with the hover is evidence that the drone is still there,
            // whatever a gross fix did to the filtered UWB ([`HoverAnchor::left`]).
            if inlier && self.reject_k > 0.0 {
                self.far_since = None;
            }
        }
    }

    /// Whether offset `d` passes the inlier test in force.
    fn is_inlier(&self, d: P2) -> bool {
        (d - self.centre).norm() <= self.limit
    }

    /// Adds offset `d` to the inlier sums, if an inlier.
    fn count(&mut self, d: P2) {
        if self.is_inlier(d) {
            self.inliers.add(d);
        }
    }

    /// Takes the newest offset `d` into the inlier test: refits it once there are
    /// `min_fixes` fixes, at every fix up to [`HOVER_EXACT_FIXES`] and then whenever the
    /// hover has grown by 1/[`HOVER_REFIT_FRACTION`] since the last fit (its centre and
    /// spread then move by a small part of their standard error, and a long hover on
    /// dense UWB costs O(1) per fix, not O(n)); counts `d` under the test in force
    /// otherwise. Returns whether `d` is an inlier.
    fn add(&mut self, d: P2) -> bool {
        let n = self.offsets.len();
        if n < self.min_fixes as usize {
            return false;
        }
        let due = match self.since_fit {
            None => true,
            Some(k) => n <= HOVER_EXACT_FIXES || k + 1 >= n / HOVER_REFIT_FRACTION,
        };
        if due {
            self.fit();
        } else {
            self.since_fit = self.since_fit.map(|k| k + 1);
            self.count(d);
        }
        self.is_inlier(d)
    }

    /// Fits the inlier test to the hover's offsets and counts its inliers afresh. An
    /// inlier lies within `reject_k` times the median distance from the offsets'
    /// coordinate-wise median, or within α (SPEC §6's intra-cluster distance) of it,
    /// whichever is wider; `reject_k` = 0 keeps every fix. The median ignores up to half
    /// the fixes whatever their errors, and for Gaussian fixes the distance from the centre
    /// exceeds 3 times its median with probability e^(−6.2), 0.2 %. The scale is the
    /// fixes' own, as the standard error is: nothing is fitted to a noise level.
    fn fit(&mut self) {
        (self.centre, self.limit) = if self.reject_k > 0.0 {
            let centre = median_p2(&mut self.scratch, self.offsets.iter().copied());
            let spread = median(
                &mut self.scratch,
                self.offsets.iter().map(|d| (d - centre).norm()),
            );
            (centre, (self.reject_k * spread).max(self.floor_mm))
        } else {
            (P2::zeros(), f64::INFINITY)
        };
        self.since_fit = Some(0);
        self.inliers = Moments::default();
        for i in 0..self.offsets.len() {
            self.count(self.offsets[i]);
        }
    }

    /// The mean offset of the hover's inliers ([`HoverAnchor::fit`]) and its variance
    /// (mm², σ²/n), once there are `min_fixes` fixes and 2 inliers.
    fn estimate(&self) -> Option<(P2, f64)> {
        self.since_fit?;
        // The unbiased variance of the offsets (both axes), then of their mean.
        let (mean, var) = self.inliers.mean_var()?;
        Some((mean, var / f64::from(self.inliers.n())))
    }

    /// The hover's mean offset (the VO's error there) and whether it is more than `k`
    /// standard errors from zero, once there are `min_fixes` fixes
    /// (`correction.hover_anchor_corrects`).
    fn correction(&self) -> Option<(P2, bool)> {
        let (mean, var_mean) = self.estimate()?;
        Some((mean, self.beyond_k(mean, var_mean)))
    }

    /// Whether the mean offset `mean` is more than `k` of its standard errors (variance
    /// `var_mean`) from zero: the sensors disagree.
    fn beyond_k(&self, mean: P2, var_mean: f64) -> bool {
        mean.norm() > self.k * var_mean.sqrt()
    }

    /// Before the hover has `min_fixes` fixes (`hover_anchor_early`): the variance of the
    /// mean of its n fixes so far, σ²/n with σ² pooled over the flight's earlier hovers,
    /// and whether that mean is within `k` of its standard errors of zero. The fixes'
    /// own scatter says nothing yet, the earlier hovers' does: the same sensor in the same
    /// facility, measured the same way. A hover that disagrees is left to SPEC §7.1 until
    /// its own fixes can size the offset; one fix is never enough to move the VO by.
    /// `None` without fixes or before a first hover has ended with an estimate.
    fn early(&self) -> Option<(f64, bool)> {
        let (sum_var, dof) = self.pooled?;
        let n = self.offsets.len();
        if n == 0 || dof < 1.0 {
            return None;
        }
        let n = n as f64;
        let mean = self.offsets.iter().fold(P2::zeros(), |a, d| a + d) / n;
        let var_mean = sum_var / dof / n;
        Some((var_mean, !self.beyond_k(mean, var_mean)))
    }

    /// The anchored position of the hovering `y_o` and its variance (mm²: the mean
    /// offset's), and whether it moved y_o; `None` before enough fixes, except for a
    /// hover that agrees early ([`HoverAnchor::early`]), output unmoved.
    fn anchor(&self, y_o: P2) -> Option<(P2, f64, bool)> {
        let Some((mean, var_mean)) = self.estimate() else {
            return match self.early()? {
                (var_mean, true) => Some((y_o, var_mean, false)),
                (_, false) => None,
            };
        };
        Some(if !self.beyond_k(mean, var_mean) {
            (y_o, var_mean, false)
        } else {
            (y_o + mean, var_mean, true)
        })
    }
}

/// Feeds `p` at `t` to `tracker`'s channel `ch` and reports what the tracker did: a
/// (re-)initialisation ([`filter_event`]) and a refused fix ([`gate_event`]).
fn track<const N: usize>(out: &mut Outputs, tracker: &mut Tracker<N>, ch: usize, t: f64, p: P2) {
    if let Some(init) = tracker.push(ch, t, p) {
        filter_event(out, t, init, p);
    }
    gate_event(out, t, tracker);
}

/// The `warning` of a fix the tracker's gate refused (`ekf.gate_k`), if it did.
fn gate_event<const N: usize>(out: &mut Outputs, t: f64, tracker: &Tracker<N>) {
    if let Some(g) = tracker.gated() {
        out.event(
            t,
            EventKind::Warning {
                message: format!(
                    "gross fix left out of the filter (ekf.gate_k): {:.0} mm from the fixes before it, limit {:.0} mm",
                    g.distance_mm, g.limit_mm
                ),
            },
        );
    }
}

fn filter_event(out: &mut Outputs, t: f64, init: Init, p: P2) {
    out.event(
        t,
        EventKind::FilterRestart {
            reason: init.reason(),
            x_mm: p.x,
            y_mm: p.y,
        },
    );
}

/// The paper's method: independent CTRA filtering of UWB (A), stream clustering at the
/// stops (B), and cumulative correction of the VO with output selection at β (C).
///
/// With `correct = false` it corrects nothing: the §7.3 aligner that gives the baselines
/// their `world_from_vo` in session mode (SPEC §8).
#[derive(Clone, Debug)]
pub struct SelfCorrective {
    beta_mm: f64,
    gamma_mm: f64,
    hover_speed_mm_s: f64,
    uwb_lost_vo_after_s: f64,
    restart_near_only: bool,
    divergence: Divergence,
    persist_s: f64,
    max_instance_vo: usize,
    correct: bool,
    uwb: Tracker<1>,
    det: Detector,
    /// Course of the planned segment arriving at each stop (none for the first): the
    /// rotation hint of a new VO session (SPEC §7.3), computed once per plan.
    bearings: Vec<Option<f64>>,
    frames: Frames,
    vo_speed: VoSpeed,
    last_t: f64,
    /// The UWB's and the VO's last samples and staleness limits.
    uwb_cadence: Cadence,
    vo_cadence: Cadence,
    last_cmp_ok: bool,
    mode: Option<Source>,
    diverged: bool,
    persist_since: Option<f64>,
    last_end_t: f64,
    inst_vo: Vec<InstVo>,
    inst_vo_capped: bool,
    last_stop_est: Option<P2>,
    stops: Vec<StopRecord>,
    restarts: usize,
    last_y_o: Option<(f64, P2)>,
    /// `correction.hover_anchor` or `hover_anchor_corrects` (never for the aligner, which
    /// corrects nothing).
    hover: Option<HoverAnchor>,
    /// `correction.hover_anchor`: the anchor sets the output at a hover.
    anchor_output: bool,
    /// `correction.hover_anchor_corrects`: the anchor decides and sizes the corrections.
    anchor_corrects: bool,
    /// The warning about the plan ([`crate::detector::close_stops`]), emitted at the first
    /// sample.
    plan_warning: Option<String>,
    /// The filtered UWB's error at the hovers: with `correction.beta_noise_k`, β raised
    /// to it; without, measured for a warning at the end (never for the aligner, which
    /// corrects nothing).
    noise_floor: Option<NoiseFloor>,
    /// Whether the raised β has been said.
    beta_raised_said: bool,
    /// β in effect (mm): `beta_mm`, or the noise floor's where larger, brought up to date
    /// whenever the floor moves.
    beta_now_mm: f64,
    /// Whether the latest VO sample hovered (SPEC §6's speed test).
    vo_hovering: bool,
}

impl SelfCorrective {
    /// The method for `plan` (stops in flight order, mm).
    pub fn new(cfg: &Config, plan: &[P2], session: bool, correct: bool) -> Self {
        Self {
            beta_mm: cfg.correction.beta_mm,
            gamma_mm: cfg.detector.gamma_mm,
            hover_speed_mm_s: cfg.detector.hover_speed_mm_s,
            uwb_lost_vo_after_s: cfg.correction.uwb_lost_vo_after_s,
            restart_near_only: cfg.correction.restart_near_only,
            divergence: cfg.correction.divergence,
            persist_s: cfg.correction.persist_s,
            max_instance_vo: cfg.correction.max_instance_vo,
            correct,
            uwb: Tracker::new(cfg),
            det: Detector::new(cfg.detector.clone(), plan.to_vec()),
            bearings: std::iter::once(None)
                .chain(plan.windows(2).map(|w| {
                    let d = w[1] - w[0];
                    Some(d.y.atan2(d.x))
                }))
                .collect(),
            frames: Frames::new(session, cfg.correction.theta_min_travel_mm),
            vo_speed: VoSpeed::new(&cfg.detector, cfg.time.rate_adaptive),
            last_t: 0.0,
            uwb_cadence: Cadence::new(cfg.correction.uwb_stale_s, cfg),
            vo_cadence: Cadence::new(cfg.correction.vo_stale_s, cfg),
            last_cmp_ok: true,
            mode: None,
            diverged: false,
            persist_since: None,
            last_end_t: f64::NEG_INFINITY,
            inst_vo: Vec::new(),
            inst_vo_capped: false,
            last_stop_est: None,
            stops: Vec::new(),
            restarts: 0,
            last_y_o: None,
            hover: (correct
                && (cfg.correction.hover_anchor || cfg.correction.hover_anchor_corrects))
                .then(|| HoverAnchor::new(cfg)),
            anchor_output: cfg.correction.hover_anchor,
            anchor_corrects: cfg.correction.hover_anchor_corrects,
            plan_warning: crate::detector::close_stops(plan, cfg.detector.gamma_mm),
            noise_floor: correct.then(|| NoiseFloor::new(cfg.correction.beta_noise_k)),
            beta_raised_said: false,
            beta_now_mm: cfg.correction.beta_mm,
            vo_hovering: false,
        }
    }

    /// The latest corrected VO position `(t, y_o)`, if any (for `hybrid`).
    pub fn last_y_o(&self) -> Option<(f64, P2)> {
        self.last_y_o
    }

    /// The VO frame state.
    pub fn frames(&self) -> &Frames {
        &self.frames
    }

    /// The filtered UWB tracker (component A).
    pub fn uwb_tracker(&self) -> &Tracker<1> {
        &self.uwb
    }

    /// The plan's warning, at the first sample (then it is gone).
    #[cold]
    #[inline(never)]
    fn warn_about_plan(&mut self, out: &mut Outputs) {
        if let Some(message) = self.plan_warning.take() {
            out.event(self.last_t, EventKind::Warning { message });
        }
    }

    /// At a UWB fix: the filtered UWB against the latest VO, for the noise floor, while
    /// an instance is active and the fresh VO hovers (d is measured at the fixes, where
    /// the filter moves: the VO samples between two fixes add nothing).
    fn see_noise_floor(&mut self, t: f64) {
        let Some(f) = self.noise_floor.as_mut() else {
            return;
        };
        if !(self.vo_hovering && self.det.active_stop().is_some() && self.vo_cadence.fresh(t)) {
            return;
        }
        if let (Some(y_u), Some((_, y_o))) = (self.uwb.position(), self.last_y_o) {
            f.see(y_u - y_o);
            self.beta_now_mm = f.beta(self.beta_mm);
        }
    }

    fn emit(&mut self, out: &mut Outputs, e: Estimate) {
        if self.mode != Some(e.source) {
            self.mode = Some(e.source);
            out.event(e.t_s, EventKind::Mode { source: e.source });
        }
        out.estimate(e);
    }

    fn push_uwb(&mut self, u: &UwbSample, out: &mut Outputs) {
        let t = u.t_s;
        track(out, &mut self.uwb, 0, t, u.p_world_mm);
        self.uwb_cadence.push(t);
        let Some(y_u) = self.uwb.position() else {
            return;
        };
        if let Some(h) = self.hover.as_mut() {
            if self.vo_cadence.fresh(t) {
                h.see_uwb(u.p_world_mm);
            }
        }
        let step = self.det.step(&Obs::Uwb { t, y_u });
        self.handle_step(t, step, out);
        self.see_noise_floor(t);
        if !self.vo_cadence.fresh(t) || !self.frames.session().aligned() {
            if let Some(y_u) = self.uwb.position() {
                let e = Estimate {
                    t_s: t,
                    p_world_mm: y_u,
                    source: Source::Uwb,
                    mutual_err_mm: None,
                    var_mm2: self.uwb.position_var(),
                };
                self.emit(out, e);
            }
        }
    }

    fn push_vo(&mut self, v: &VoSample, out: &mut Outputs) {
        let t = v.t_s;
        let x_o = v.p_vo_mm;
        if self.frames.is_new_session(v.reset) {
            self.vo_speed.clear();
        }
        let speed = self.vo_speed.push(t, x_o);
        let hovering = speed.is_some_and(|s| s < self.hover_speed_mm_s);
        let y_u = self.uwb.position_at(t);
        let near_last = match (self.det.active_stop(), self.last_stop_est, y_u) {
            (None, Some(s), Some(y)) if (y - s).norm() <= self.gamma_mm => Some(s),
            _ => None,
        };
        let bearing = self
            .det
            .current_stop()
            .and_then(|k| self.bearings.get(k).copied().flatten());
        let change = self.frames.see(
            x_o,
            v.reset,
            v.platform_yaw_rad,
            near_last,
            self.det.active_stop().is_some(),
            bearing,
        );
        if !matches!(change, FrameChange::None) {
            if let Some(h) = self.hover.as_mut() {
                h.reset();
            }
            if let Some(f) = self.noise_floor.as_mut() {
                f.frame_changed();
            }
        }
        self.frame_change_events(t, change, out);
        let y_o_pre = self.frames.map(x_o);
        let step = self.det.step(&Obs::Vo {
            t,
            y_o: y_o_pre,
            y_u,
            speed,
        });
        // Only the end of an instance restarts the UWB filter and corrects or anchors the
        // VO (SPEC §7.2, §7.3): otherwise y_u(t) and y_o are unchanged and need not be
        // recomputed.
        let restarted = step.ended.is_some();
        self.handle_step(t, step, out);
        let y_o = if restarted {
            self.frames.map(x_o)
        } else {
            y_o_pre
        };
        if self.det.active_stop().is_some() {
            self.keep_instance_vo(t, x_o, y_o, hovering, out);
        }
        self.vo_cadence.push(t);
        let Some(y_o) = y_o else {
            if let Some(h) = self.hover.as_mut() {
                h.reset();
            }
            // A VO not yet placed in the world is no hover to measure the UWB against.
            self.vo_hovering = false;
            return;
        };
        self.last_y_o = Some((t, y_o));
        let y_u = if restarted {
            self.uwb.position_at(t)
        } else {
            y_u
        };
        self.vo_hovering = hovering;
        let (p, source, mutual) = self.select(t, y_o, y_u);
        let (p, source, var) = self.hover_output(t, v, y_o, y_u, speed).unwrap_or_else(|| {
            let var = match source {
                Source::Uwb => self.uwb.position_var(),
                _ => None,
            };
            (p, source, var)
        });
        self.emit(
            out,
            Estimate {
                t_s: t,
                p_world_mm: p,
                source,
                mutual_err_mm: mutual,
                var_mm2: var,
            },
        );
    }

    /// `correction.hover_anchor` at a VO sample (see [`HoverAnchor`]): the anchored output
    /// (position, source, variance), or `None` for SPEC's selection.
    fn hover_output(
        &mut self,
        t: f64,
        v: &VoSample,
        y_o: P2,
        y_u: Option<P2>,
        speed: Option<f64>,
    ) -> Option<(P2, Source, Option<f64>)> {
        let anchor_output = self.anchor_output;
        let h = self.hover.as_mut()?;
        let hovering = h.holds(y_o, speed.is_some_and(|s| s < self.hover_speed_mm_s));
        // A VO the tracker itself reports as failed (confidence 0, a T265's "failed") is
        // no hover to anchor, whatever its speed.
        if !(hovering && v.confidence.is_none_or(|c| c > 0.0)) {
            h.moved();
            return None;
        }
        h.see_vo(y_o);
        let (q, var, moved) = h.anchor(y_o)?;
        // A VO that froze while the drone flew on also "hovers". One that reports its
        // confidence says so itself (above). One that does not is checked against the
        // UWB: once fresh UWB has put the drone farther than γ from the anchored position
        // for `absent_s` (SPEC §6's absence rule), this is no hover, and nothing is
        // anchored until the VO moves. (With a confidence the check would only cost: at a
        // true hover during an NLOS burst it lets go of a right anchor; ARCHITECTURE.md,
        // "What the reproduction found", item 8.)
        if v.confidence.is_none() {
            let fresh_y_u = y_u.filter(|_| self.uwb_cadence.fresh(t));
            if h.left(t, q, fresh_y_u) {
                h.let_go();
                return None;
            }
        }
        // With `hover_anchor_corrects` alone, the anchor measures but SPEC §7.1 outputs.
        if !anchor_output {
            return None;
        }
        Some(if moved {
            (q, Source::Fused, Some(var))
        } else {
            (q, Source::Vo, None)
        })
    }

    /// Keeps a VO sample of the active instance for y_o,i (SPEC §7.2), up to the cap.
    fn keep_instance_vo(
        &mut self,
        t: f64,
        x_o: P2,
        y_o: Option<P2>,
        hovering: bool,
        out: &mut Outputs,
    ) {
        if self.inst_vo.len() < self.max_instance_vo {
            self.inst_vo.push(InstVo {
                x_o,
                y_o,
                hovering,
                session: self.frames.session().id,
            });
        } else if !self.inst_vo_capped {
            self.inst_vo_capped = true;
            out.event(
                t,
                EventKind::Warning {
                    message: format!(
                        "stop instance holds {} VO samples; later ones are not kept",
                        self.max_instance_vo
                    ),
                },
            );
        }
    }

    /// SPEC §7.1 at a VO sample: the output (y_o or y_u) and the mutual error, with the
    /// divergence flag and the `persist` run brought up to date.
    fn select(&mut self, t: f64, y_o: P2, y_u: Option<P2>) -> (P2, Source, Option<f64>) {
        // A frozen y_u is no evidence.
        let uwb_fresh = self.uwb_cadence.fresh(t);
        match y_u {
            None => (y_o, Source::Vo, None),
            Some(y_u) if !uwb_fresh => {
                // Keep the last selection, break a run; with `uwb_lost_vo_after_s`, the VO
                // once the UWB has been silent that long.
                self.persist_since = None;
                let lost = self.uwb_lost_vo_after_s > 0.0
                    && self
                        .uwb_cadence
                        .last()
                        .is_some_and(|tu| t - tu > self.uwb_lost_vo_after_s);
                if self.last_cmp_ok || lost {
                    (y_o, Source::Vo, None)
                } else {
                    (y_u, Source::Uwb, None)
                }
            }
            Some(y_u) => {
                let e = (y_o - y_u).norm();
                let ok = e < self.beta_now_mm;
                self.last_cmp_ok = ok;
                if ok {
                    self.persist_since = None;
                } else {
                    match self.divergence {
                        Divergence::Any => self.diverged = true,
                        Divergence::Persist => {
                            let since = *self.persist_since.get_or_insert(t.max(self.last_end_t));
                            if t - since >= self.persist_s {
                                self.diverged = true;
                            }
                        }
                    }
                }
                if ok {
                    (y_o, Source::Vo, Some(e))
                } else {
                    (y_u, Source::Uwb, Some(e))
                }
            }
        }
    }

    fn frame_change_events(&mut self, t: f64, change: FrameChange, out: &mut Outputs) {
        let s = self.frames.session();
        match change {
            FrameChange::Aligned => {
                if let (Some(th), Some(tb)) = (s.theta, s.translation()) {
                    out.event(
                        t,
                        EventKind::VoAligned {
                            session: s.id,
                            theta_rad: th,
                            tx_mm: tb.x,
                            ty_mm: tb.y,
                        },
                    );
                }
            }
            FrameChange::NewSession | FrameChange::None => {}
        }
    }

    fn handle_step(&mut self, t: f64, step: Step, out: &mut Outputs) {
        if let Some(end) = step.ended {
            self.end_instance(*end, out);
        }
        for k in step.skipped {
            self.record_missed(k, t, "skipped: the drone hovered at a later stop", out);
        }
        if step.started.is_some() {
            self.inst_vo.clear();
            self.inst_vo_capped = false;
        }
    }

    fn record_missed(&mut self, k: usize, t: f64, why: &str, out: &mut Outputs) {
        out.event(
            t,
            EventKind::Stop {
                index: k,
                x_mm: None,
                y_mm: None,
                source: StopSource::Missed,
                n_points: 0,
            },
        );
        out.event(
            t,
            EventKind::Warning {
                message: format!("stop {k} missed ({why})"),
            },
        );
        self.stops.push(StopRecord {
            w_mm: self.frames.w(),
            diverged: self.diverged,
            ..StopRecord::bare(k, self.det.plan()[k], None, StopSource::Missed)
        });
    }

    /// `correction.beta_noise_k` at the end of an instance, after its correction (`delta`)
    /// and its anchoring were decided: the first β raised past `correction.beta_mm` is said.
    fn noise_floor_at_end(&mut self, t: f64, delta: Option<P2>, anchored: bool, out: &mut Outputs) {
        let Some(f) = self.noise_floor.as_mut() else {
            return;
        };
        f.corrected(delta);
        if anchored {
            f.frame_changed();
        }
        // The β of this instance's decision (`close_hover` set it; what follows it here
        // moves the chain of hover means, not σ).
        let beta = self.beta_now_mm;
        if let (Some(sigma), false) = (f.sigma(), self.beta_raised_said) {
            if beta > self.beta_mm {
                self.beta_raised_said = true;
                out.event(
                    t,
                    EventKind::Warning {
                        message: format!(
                            "beta raised from {:.1} to {beta:.1} mm: the filtered UWB errs by σ ≈ {sigma:.1} mm per axis at the hovers (correction.beta_noise_k = {}); it follows the hovers from here",
                            self.beta_mm,
                            f.k()
                        ),
                    },
                );
            }
        }
    }

    /// At the end of data: with `correction.beta_noise_k`, the β in effect, when raised;
    /// without, a β below the filtered UWB's noise ([`crate::noise_floor::below_noise`]).
    fn beta_note(&self) -> Option<String> {
        let f = self.noise_floor.as_ref()?;
        if f.k() == 0.0 {
            return crate::noise_floor::below_noise(f, self.beta_mm);
        }
        let beta = f.beta(self.beta_mm);
        let sigma = f.sigma().filter(|_| beta > self.beta_mm)?;
        Some(format!(
            "beta ended at {beta:.1} mm, raised from {:.1}: the filtered UWB erred by σ ≈ {sigma:.1} mm per axis over the last {} hovers (correction.beta_noise_k = {})",
            self.beta_mm,
            f.hovers(),
            f.k()
        ))
    }

    /// Component C at the end of instance i (SPEC §7.2).
    fn end_instance(&mut self, end: InstanceEnd, out: &mut Outputs) {
        let t = end.t_end;
        let s_i = self.det.plan()[end.stop];
        let closest = |vo: &[InstVo], target: P2, hover_only: bool| -> Option<P2> {
            vo.iter()
                .filter(|v| v.hovering || !hover_only)
                .filter_map(|v| v.y_o)
                // Squared distances order the samples as the distances do.
                .min_by(|a, b| {
                    (a - target)
                        .norm_squared()
                        .total_cmp(&(b - target).norm_squared())
                })
        };
        // SPEC §7.2's correction of a diverged instance, s_i − y_o,i.
        let mut spec_delta = None;
        let (est, source) = if !self.diverged {
            match closest(&self.inst_vo, s_i, true) {
                Some(v) => (Some(v), StopSource::Vo),
                None => (end.estimate, end.source),
            }
        } else {
            match end.estimate {
                Some(s) => {
                    let y_oi = closest(&self.inst_vo, s, true)
                        .or_else(|| closest(&self.inst_vo, s, false));
                    spec_delta = y_oi.map(|y_oi| s - y_oi);
                    (Some(s), end.source)
                }
                None => match closest(&self.inst_vo, s_i, true) {
                    Some(v) => (Some(v), StopSource::Vo),
                    None => (None, StopSource::Missed),
                },
            }
        };
        // Beyond SPEC (`correction.hover_anchor_corrects`): the hover's mean UWB offset,
        // once the anchor has one, decides and sizes the correction instead. Either is
        // made when it is β or more.
        let anchored = self
            .hover
            .as_ref()
            .filter(|_| self.anchor_corrects)
            .and_then(HoverAnchor::correction);
        if let Some(f) = self.noise_floor.as_mut() {
            f.close_hover(s_i);
            self.beta_now_mm = f.beta(self.beta_mm);
        }
        let delta = match anchored {
            Some((mean, significant)) => significant.then_some(mean),
            None => spec_delta,
        }
        .filter(|d| self.correct && d.norm() >= self.beta_now_mm);
        let source = if est.is_none() {
            StopSource::Missed
        } else {
            source
        };
        if let Some(d) = delta {
            self.frames.correct(d);
            self.restarts += 1;
            let w = self.frames.w();
            out.event(
                t,
                EventKind::Correction {
                    index: end.stop,
                    dx_mm: d.x,
                    dy_mm: d.y,
                    wx_mm: w.x,
                    wy_mm: w.y,
                },
            );
            out.event(t, EventKind::VoRestart { index: end.stop });
        }
        out.event(
            t,
            EventKind::Stop {
                index: end.stop,
                x_mm: est.map(|p| p.x),
                y_mm: est.map(|p| p.y),
                source,
                n_points: end.n_points,
            },
        );
        if end.reason == crate::detector::EndReason::Cap {
            out.event(
                t,
                EventKind::Warning {
                    message: format!(
                        "stop {} ended by the cap of {} points",
                        end.stop, end.n_points
                    ),
                },
            );
        }
        // With `restart_near_only`, not while fresh UWB puts the filter farther than γ
        // from s'_i (a silent UWB is no evidence: then s'_i is the better position).
        let fresh = self.uwb_cadence.fresh(t);
        let near = |p: P2| {
            !self.restart_near_only
                || !fresh
                || self
                    .uwb
                    .position()
                    .is_some_and(|y| (y - p).norm() <= self.gamma_mm)
        };
        match est {
            Some(p) if near(p) => {
                self.uwb.restart(p);
                filter_event(out, t, Init::Stop, p);
            }
            Some(_) => {}
            None => {
                out.event(
                    t,
                    EventKind::Warning {
                        message: format!(
                            "stop {} missed (no filtered UWB gathered within gamma and no hovering VO; its instance ended when {})",
                            end.stop,
                            end.reason.describe()
                        ),
                    },
                );
                if let Some(p) = self.uwb.position() {
                    self.uwb.restart(p);
                    filter_event(out, t, Init::Stop, p);
                }
            }
        }
        self.stops.push(StopRecord {
            index: end.stop,
            plan_mm: s_i,
            est_mm: est,
            source,
            t_start_s: Some(end.t_start),
            t_end_s: Some(t),
            corrected: delta.is_some(),
            w_mm: self.frames.w(),
            n_points: end.n_points,
            k2_reached: end.k2_reached,
            diverged: self.diverged,
        });
        // §7.3: a session waiting for a stop anchors on s'_i and its hovering samples.
        let sid = self.frames.session().id;
        let was_aligned = self.frames.session().aligned();
        let hover: Vec<P2> = self
            .inst_vo
            .iter()
            .filter(|v| v.hovering && v.session == sid)
            .map(|v| v.x_o)
            .collect();
        let anchored = self.frames.instance_ended(est, &hover);
        self.noise_floor_at_end(t, delta, anchored, out);
        // Ending the instance does not end the hover: a correction moves y_o, and the
        // hover's offsets with it (`Frames::correct` translates the session's mapping).
        if let Some(h) = self.hover.as_mut() {
            h.instance_ended(delta, anchored);
        }
        if !was_aligned && self.frames.session().aligned() {
            self.frame_change_events(t, FrameChange::Aligned, out);
        }
        self.last_stop_est = est;
        self.diverged = false;
        if let Some(since) = self.persist_since.as_mut() {
            *since = since.max(t);
        }
        self.last_end_t = t;
        self.inst_vo.clear();
    }
}

impl Fuser for SelfCorrective {
    fn push(&mut self, sample: &Sample, out: &mut Outputs) {
        self.last_t = sample.t_s();
        if self.plan_warning.is_some() {
            self.warn_about_plan(out);
        }
        match sample {
            Sample::Uwb(u) => self.push_uwb(u, out),
            Sample::Vo(v) => self.push_vo(v, out),
        }
    }

    fn finish(&mut self, out: &mut Outputs) {
        if let Some(end) = self.det.finish(self.last_t) {
            self.end_instance(end, out);
        }
        let done = self.stops.iter().map(|s| s.index + 1).max().unwrap_or(0);
        for k in done..self.det.plan().len() {
            self.record_missed(k, self.last_t, "never reached", out);
        }
    }

    fn stops(&self) -> &[StopRecord] {
        &self.stops
    }

    fn restarts(&self) -> usize {
        self.restarts
    }

    fn rate_rules(&self) -> RateRules {
        self.uwb.rate_rules()
    }

    fn track_consistency(&mut self) {
        self.uwb.track_consistency();
    }

    fn consistency(&self) -> Option<Consistency> {
        self.uwb.consistency().copied()
    }

    fn run_notes(&self) -> Vec<String> {
        self.beta_note().into_iter().collect()
    }

    fn method(&self) -> Method {
        Method::SelfCorrective
    }
}

/// World positions of VO samples for the baselines: the identity in world mode, the §7.3
/// aligner (a self-corrective run that corrects nothing) in session mode (SPEC §8).
#[derive(Clone, Debug)]
struct VoWorld {
    aligner: Option<Box<SelfCorrective>>,
    scratch: Outputs,
}

impl VoWorld {
    fn new(cfg: &Config, plan: &[P2], session: bool) -> Self {
        Self {
            aligner: session.then(|| Box::new(SelfCorrective::new(cfg, plan, true, false))),
            scratch: Outputs::default(),
        }
    }

    /// Feeds the aligner; returns the world position of a VO sample, if aligned.
    fn see(&mut self, s: &Sample) -> Option<P2> {
        match self.aligner.as_mut() {
            None => match s {
                Sample::Vo(v) => Some(v.p_vo_mm),
                Sample::Uwb(_) => None,
            },
            Some(a) => {
                a.push(s, &mut self.scratch);
                self.scratch.clear();
                match s {
                    Sample::Vo(v) => a.frames().map(v.p_vo_mm),
                    Sample::Uwb(_) => None,
                }
            }
        }
    }
}

/// The Table 1 baselines (SPEC §8): `vo`, `uwb`, `ctra-uwb`, `fusion-avg`,
/// `fusion-direct`.
#[derive(Clone, Debug)]
pub struct Baseline {
    method: Method,
    vo_world: VoWorld,
    single: Tracker<1>,
    direct: Tracker<2>,
    last_vo: Option<(f64, P2)>,
    vo_cadence: Cadence,
}

impl Baseline {
    /// The baseline `method` (which must not be `self-corrective` or `hybrid`).
    pub fn new(method: Method, cfg: &Config, plan: &[P2], session: bool) -> Self {
        Self {
            method,
            vo_world: VoWorld::new(cfg, plan, session),
            single: Tracker::new(cfg),
            direct: Tracker::new(cfg).precise_channel(1),
            last_vo: None,
            vo_cadence: Cadence::new(cfg.correction.fusion_vo_max_age_s, cfg),
        }
    }

    fn row(out: &mut Outputs, t: f64, p: P2, source: Source, var: Option<f64>) {
        out.estimate(Estimate {
            t_s: t,
            p_world_mm: p,
            source,
            mutual_err_mm: None,
            var_mm2: var,
        });
    }
}

impl Fuser for Baseline {
    fn push(&mut self, sample: &Sample, out: &mut Outputs) {
        let world = self.vo_world.see(sample);
        let t = sample.t_s();
        match (self.method, sample) {
            (Method::Vo, Sample::Vo(_)) => {
                if let Some(p) = world {
                    Self::row(out, t, p, Source::Vo, None);
                }
            }
            (Method::Uwb, Sample::Uwb(u)) => Self::row(out, t, u.p_world_mm, Source::Uwb, None),
            (Method::CtraUwb, Sample::Uwb(u)) => {
                track(out, &mut self.single, 0, t, u.p_world_mm);
                if let Some(p) = self.single.position() {
                    Self::row(out, t, p, Source::Uwb, self.single.position_var());
                }
            }
            (Method::FusionAvg, Sample::Vo(_)) => {
                self.vo_cadence.push(t);
                if let Some(p) = world {
                    self.last_vo = Some((t, p));
                }
            }
            (Method::FusionAvg, Sample::Uwb(u)) => {
                let max_age = self.vo_cadence.limit();
                let x = match self.last_vo {
                    Some((tv, p)) if t - tv <= max_age => (p + u.p_world_mm) * 0.5,
                    _ => u.p_world_mm,
                };
                track(out, &mut self.single, 0, t, x);
                if let Some(p) = self.single.position() {
                    Self::row(out, t, p, Source::Fused, self.single.position_var());
                }
            }
            (Method::FusionDirect, s) => {
                let (ch, p) = match s {
                    Sample::Uwb(u) => (0, Some(u.p_world_mm)),
                    Sample::Vo(_) => (1, world),
                };
                if let Some(p) = p {
                    track(out, &mut self.direct, ch, t, p);
                    if let Some(q) = self.direct.position() {
                        Self::row(out, t, q, Source::Fused, self.direct.position_var());
                    }
                }
            }
            _ => {}
        }
    }

    fn finish(&mut self, _out: &mut Outputs) {}

    fn stops(&self) -> &[StopRecord] {
        &[]
    }

    fn restarts(&self) -> usize {
        0
    }

    fn rate_rules(&self) -> RateRules {
        // One of the two runs, by method; the VO channel of `direct` is exempt.
        self.single.rate_rules() + self.direct.rate_rules()
    }

    fn track_consistency(&mut self) {
        self.single.track_consistency();
        self.direct.track_consistency();
    }

    fn consistency(&self) -> Option<Consistency> {
        // One of the two runs, by method.
        worse(self.single.consistency(), self.direct.consistency())
    }

    fn method(&self) -> Method {
        self.method
    }
}

/// The paper's future work (SPEC §8): a `fusion-avg` filter fed the corrected VO, used
/// while the self-corrective mutual error is below β; the self-corrective output otherwise.
#[derive(Clone, Debug)]
pub struct Hybrid {
    sc: SelfCorrective,
    fusion: Tracker<1>,
    beta_mm: f64,
    vo_cadence: Cadence,
    scratch: Outputs,
}

impl Hybrid {
    /// The hybrid method for `plan`.
    pub fn new(cfg: &Config, plan: &[P2], session: bool) -> Self {
        Self {
            sc: SelfCorrective::new(cfg, plan, session, true),
            fusion: Tracker::new(cfg),
            beta_mm: cfg.correction.beta_mm,
            vo_cadence: Cadence::new(cfg.correction.fusion_vo_max_age_s, cfg),
            scratch: Outputs::default(),
        }
    }
}

impl Fuser for Hybrid {
    fn push(&mut self, sample: &Sample, out: &mut Outputs) {
        if let Sample::Vo(v) = sample {
            self.vo_cadence.push(v.t_s);
        }
        if let Sample::Uwb(u) = sample {
            let max_age = self.vo_cadence.limit();
            let x = match self.sc.last_y_o() {
                Some((tv, p)) if u.t_s - tv <= max_age => (p + u.p_world_mm) * 0.5,
                _ => u.p_world_mm,
            };
            // Not `track`: this filter restarts at the same UWB gaps as the self-corrective
            // one, whose `filter_restart` events `sc` already reports below.
            self.fusion.push(0, u.t_s, x);
            gate_event(out, u.t_s, &self.fusion);
        }
        self.scratch.clear();
        self.sc.push(sample, &mut self.scratch);
        out.events.append(&mut self.scratch.events);
        for e in self.scratch.estimates.drain(..) {
            let agree = matches!(sample, Sample::Vo(_))
                && e.mutual_err_mm.is_some_and(|m| m < self.beta_mm);
            match self.fusion.position_at(e.t_s).filter(|_| agree) {
                Some(p) => out.estimate(Estimate {
                    p_world_mm: p,
                    source: Source::Fused,
                    var_mm2: self.fusion.position_var(),
                    ..e
                }),
                None => out.estimate(e),
            }
        }
    }

    fn finish(&mut self, out: &mut Outputs) {
        self.sc.finish(out);
    }

    fn stops(&self) -> &[StopRecord] {
        self.sc.stops()
    }

    fn restarts(&self) -> usize {
        self.sc.restarts()
    }

    fn rate_rules(&self) -> RateRules {
        // The UWB filter's; the fusion filter sees the same fixes, averaged.
        self.sc.rate_rules()
    }

    fn track_consistency(&mut self) {
        self.sc.track_consistency();
        self.fusion.track_consistency();
    }

    fn consistency(&self) -> Option<Consistency> {
        let sc = self.sc.consistency();
        worse(sc.as_ref(), self.fusion.consistency())
    }

    fn run_notes(&self) -> Vec<String> {
        self.sc.run_notes()
    }

    fn method(&self) -> Method {
        Method::Hybrid
    }
}

/// What the warnings about a clock stepped back say of `time.clock_step`, without the
/// rebase and with it ([`Pipeline::set_clock_rebase`]).
pub(crate) const REBASE_HINTS: [&str; 2] = [
    ", as does time.clock_step = \"rebase\" in `stream`",
    "; time.clock_step = \"rebase\" did not move it: it moves a clock behind both sensors, \
     not a sensor behind a record of its own stamped far ahead (time.glitch_ahead_s) or a \
     sensor alone",
];

/// The sensors' names in messages, indexed by whether the sample is the VO's.
pub(crate) const SENSORS: [&str; 2] = ["UWB", "VO"];

/// A sensor's samples dropped a step back longer than `ekf.gap_s` after its sample
/// accepted at `previous` (s) ([`Pipeline::drop_out_of_order`]). A later drop after
/// another `previous` is another step: a sample was accepted in between. Keyed so, the
/// accepted samples, the hot path, need not touch it.
#[derive(Clone, Copy, Debug, PartialEq)]
enum StepBack {
    /// None.
    None,
    /// One, at `first`: a record out of turn, or the first of a clock gone back.
    Once { previous: f64, first: f64 },
    /// More, and said.
    Said { previous: f64 },
}

/// Counters of the input checks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct InputStats {
    /// Samples accepted.
    pub accepted: u64,
    /// Samples dropped for a non-finite value.
    pub non_finite: u64,
    /// Samples dropped for a timestamp before the previous one of the same sensor.
    pub out_of_order: u64,
}

/// The warning events of a run besides the dropped input samples (which [`InputStats`]
/// counts): a missed stop, a capped instance, a rotated VO frame, a non-finite estimate
/// dropped. The first [`Warnings::KEPT`] are kept with their time, and those about the
/// run as a whole ([`crate::whole`]: the logs' time bases and length units, records on two
/// clocks; most of the plan's stops missed), and all are counted, so that a caller without
/// an events sink can still say what went wrong.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Warnings {
    /// The first warnings: time (s) and message.
    pub first: Vec<(f64, String)>,
    /// The warnings about the logs as a whole, kept however many came before them: what is
    /// wrong with the whole run is said even when it caused the warnings before it.
    pub whole: Vec<(f64, String)>,
    /// How many there were, both kinds.
    pub total: usize,
}

impl Warnings {
    /// Warnings kept with their message.
    pub const KEPT: usize = 20;

    fn see(&mut self, events: &[Event]) {
        for e in events {
            if let EventKind::Warning { message } = &e.kind {
                if self.first.len() < Self::KEPT {
                    self.first.push((e.t_s, message.clone()));
                }
                self.total += 1;
            }
        }
    }
}

/// Whether method `m` reads the VO (all but the two UWB-only baselines, §8).
fn reads_vo(m: Method) -> bool {
    !matches!(m, Method::Uwb | Method::CtraUwb)
}

/// The [`OpeningCheck`] a [`Pipeline`] running `m` under `cfg` makes, if any, for a
/// method that reads the VO: of the VO frame unless `vo_frame = "estimate"` has fitted it
/// already (for a mirror, and for a rotation when the VO is taken to be in the world
/// frame, `session` false), and of the UWB delay: when that is fixed, of the delay left;
/// when it is an `"auto"` nothing resolved beforehand (a live stream, which has no whole
/// log to look ahead in), an estimate kept for the caller to take on
/// ([`Pipeline::take_estimated_delay`]).
pub fn opening_check(m: Method, cfg: &Config, session: bool) -> Option<OpeningCheck> {
    let reads_vo = reads_vo(m);
    let (c, time) = (&cfg.correction, &cfg.time);
    let mut check = OpeningCheck::new();
    if reads_vo && c.vo_frame != VoFrame::Estimate {
        check = check
            .frame(c.frame_fit_s, c.beta_mm, !session)
            .axes(c.vo_axes);
    }
    if reads_vo {
        let (configured, estimating) = match time.uwb_delay_s {
            DelaySetting::Fixed(d) => (d, false),
            DelaySetting::Auto(_) => (0.0, true),
        };
        check = check.delay(time.delay_check_s, time.max_delay_s, configured, c.beta_mm);
        if estimating {
            check = check.estimating();
        }
    }
    check.pending().then_some(check)
}

/// A method with the input checks every caller needs: a sample with a non-finite value,
/// or with a timestamp before the previous sample of the same sensor, is dropped with a
/// `warning` event and counted, never processed (SPEC §2, §9).
pub struct Pipeline {
    fuser: Box<dyn Fuser>,
    last_uwb_t: f64,
    last_vo_t: f64,
    /// Per sensor (UWB, VO): how far its latest step back longer than `gap_s` has got
    /// ([`Pipeline::drop_out_of_order`]).
    stepped_back: [StepBack; 2],
    /// Per sensor: samples dropped behind a step back already said, not warned one by one.
    unsaid: [u64; 2],
    /// Whether the caller moves stepped clocks (`time.clock_step = "rebase"`), for the
    /// warnings ([`Pipeline::set_clock_rebase`]).
    clock_rebase: bool,
    gap_s: f64,
    stats: InputStats,
    opening: Option<OpeningCheck>,
    /// What the opening check estimated of an unresolved `"auto"` UWB delay, kept when
    /// the check is done, until taken ([`Pipeline::take_estimated_delay`]).
    estimated_delay: Option<Estimated>,
    /// A second estimate of the UWB delay left, over a later window
    /// ([`Pipeline::recheck_delay`]): kept until what it found is taken.
    recheck: Option<OpeningCheck>,
    warnings: Warnings,
    /// What the accepted samples say as a whole ([`Whole`]: their time bases and length
    /// units, samples behind the other sensor's), when the method reads the VO: checked as
    /// they come, and at the end.
    whole: Option<Whole>,
}

impl Pipeline {
    /// A pipeline running method `m`, with its [`opening_check`].
    pub fn new(m: Method, cfg: &Config, plan: &[P2], session: bool) -> Self {
        Self {
            fuser: build(m, cfg, plan, session),
            last_uwb_t: f64::NEG_INFINITY,
            last_vo_t: f64::NEG_INFINITY,
            stepped_back: [StepBack::None; 2],
            unsaid: [0; 2],
            clock_rebase: false,
            gap_s: cfg.ekf.gap_s,
            stats: InputStats::default(),
            opening: opening_check(m, cfg, session),
            estimated_delay: None,
            recheck: None,
            warnings: Warnings::default(),
            whole: reads_vo(m).then(|| Whole::new(plan, cfg.ekf.gap_s)),
        }
    }

    /// The warnings so far, besides the dropped samples.
    pub fn warnings(&self) -> &Warnings {
        &self.warnings
    }

    /// What the opening check found of an unresolved `"auto"` UWB delay over its window
    /// ([`opening_check`]), once that has closed: the delay, nothing yet (the window then
    /// doubles), or nothing. Taken once. Never for a method that does not read the VO,
    /// or with no window (`time.delay_check_s = 0`).
    pub fn take_estimated_delay(&mut self) -> Option<Estimated> {
        self.estimated_delay
            .take()
            .or_else(|| self.opening.as_mut().and_then(OpeningCheck::take_estimated))
    }

    /// Estimates the UWB delay left in the samples from the next one on, over `span_s`
    /// seconds (a window with too little motion, or a loose estimate, doubled as the
    /// opening check's), within ±`max_lag_s`, held to β = `beta_mm`: for a live `"auto"`
    /// that has taken on its first estimate ([`crate::stream::StreamEngine`]). What it
    /// finds is taken with [`Pipeline::take_rechecked_delay`].
    pub fn recheck_delay(&mut self, span_s: f64, max_lag_s: f64, beta_mm: f64) {
        let check = OpeningCheck::new()
            .delay(span_s, max_lag_s, 0.0, beta_mm)
            .estimating();
        self.recheck = check.pending().then_some(check);
    }

    /// What [`Pipeline::recheck_delay`] found, once its window has closed (a window that
    /// doubles says so, and the check goes on). Taken once; the check is dropped when it
    /// is done.
    pub fn take_rechecked_delay(&mut self) -> Option<Estimated> {
        let c = self.recheck.as_mut()?;
        let found = c.take_estimated();
        if !c.pending() {
            self.recheck = None;
        }
        found
    }

    /// Tells the pipeline that its caller follows a clock stepped back
    /// (`time.clock_step = "rebase"`, [`crate::stream::StreamEngine`]), so that a step it
    /// still has to drop samples for is said as one the rebase did not take.
    pub fn set_clock_rebase(&mut self, on: bool) {
        self.clock_rebase = on;
    }

    /// What the warnings about a clock stepped back say of `time.clock_step`.
    fn rebase_hint(&self) -> &'static str {
        REBASE_HINTS[usize::from(self.clock_rebase)]
    }

    /// The time of the latest UWB sample accepted (−∞ before the first).
    pub fn last_uwb_t(&self) -> f64 {
        self.last_uwb_t
    }

    /// Counts and reports a sample at `t_s`, of the VO when `vo` and else of the UWB,
    /// dropped because that sensor's previous sample was at `previous_t_s`, later (SPEC §2:
    /// non-decreasing times per sensor). [`push`] does it; so does a caller that holds
    /// samples before pushing them ([`crate::stream::StreamEngine`] applying the sensors'
    /// delays).
    ///
    /// Two samples in a row a step back longer than `ekf.gap_s` are more than a record
    /// out of turn: the sensor's clock went back (a device clock that restarted, as a
    /// rebooted T265's may), and every sample of it is dropped until its times pass the
    /// one before the step, which may be the rest of the flight. That is said once per
    /// step, at the second sample, in a warning about the run as a whole, with what to do.
    ///
    /// [`push`]: Self::push
    pub fn drop_out_of_order(&mut self, vo: bool, t_s: f64, previous_t_s: f64, out: &mut Outputs) {
        self.stats.out_of_order += 1;
        let sensor = SENSORS[usize::from(vo)];
        let step = &mut self.stepped_back[usize::from(vo)];
        if matches!(*step, StepBack::Said { previous } if previous == previous_t_s) {
            // Said already, with what follows: counted, and their number said at the end,
            // not a warning a sample (200 a second of a VO lost for the rest of a flight).
            self.unsaid[usize::from(vo)] += 1;
            return;
        }
        out.event(
            t_s,
            EventKind::Warning {
                message: format!(
                    "{sensor} sample at {t_s:.6} s before the previous one at {previous_t_s:.6} s dropped"
                ),
            },
        );
        match *step {
            StepBack::Once { previous, first } if previous == previous_t_s => {
                let first_t_s = first;
                *step = StepBack::Said { previous };
                self.say_whole(
                    t_s,
                    format!(
                        "the {sensor}'s clock went back by {:.3} s, from {previous_t_s:.6} to {first_t_s:.6} s: its samples are dropped until their times pass {previous_t_s:.6} s (SPEC §2); a device clock that restarted (a T265 rebooted) does this, and stamping both sensors on the companion computer's clock avoids it (examples/bridge){}; the samples dropped after this one are counted, not warned one by one",
                        previous_t_s - first_t_s,
                        self.rebase_hint(),
                    ),
                    out,
                );
            }
            _ if previous_t_s - t_s > self.gap_s => {
                *step = StepBack::Once {
                    previous: previous_t_s,
                    first: t_s,
                };
            }
            _ => {}
        }
    }

    /// Checks and processes one sample; returns whether it was accepted.
    pub fn push(&mut self, s: &Sample, out: &mut Outputs) -> bool {
        let finite = match s {
            Sample::Uwb(u) => u.t_s.is_finite() && u.p_world_mm.iter().all(|v| v.is_finite()),
            Sample::Vo(v) => {
                v.t_s.is_finite()
                    && v.p_vo_mm.iter().all(|x| x.is_finite())
                    && v.yaw_rad.is_none_or(f64::is_finite)
                    && v.platform_yaw_rad.is_none_or(f64::is_finite)
            }
        };
        if !finite {
            self.stats.non_finite += 1;
            let t = if s.t_s().is_finite() {
                s.t_s()
            } else {
                self.last_uwb_t.max(self.last_vo_t).max(0.0)
            };
            out.event(
                t,
                EventKind::Warning {
                    message: "sample with a non-finite value dropped".into(),
                },
            );
            return false;
        }
        let last = match s {
            Sample::Uwb(_) => &mut self.last_uwb_t,
            Sample::Vo(_) => &mut self.last_vo_t,
        };
        if s.t_s() < *last {
            let previous = *last;
            self.drop_out_of_order(matches!(s, Sample::Vo(_)), s.t_s(), previous, out);
            return false;
        }
        *last = s.t_s();
        self.stats.accepted += 1;
        let before = out.events.len();
        let whole = self.whole.as_mut().is_some_and(|w| w.push(s));
        if let Some(c) = self.opening.as_mut() {
            let w = c.push(s);
            if !c.pending() {
                // Checked: nothing more to do per sample.
                self.estimated_delay = c.take_estimated();
                self.opening = None;
            }
            for message in w {
                out.event(s.t_s(), EventKind::Warning { message });
            }
        }
        if let Some(c) = self.recheck.as_mut() {
            // An estimating check: it says nothing, it keeps what it finds (and a done
            // one ignores the sample) until it is taken.
            c.push(s);
        }
        self.fuser.push(s, out);
        self.warnings.see(&out.events[before..]);
        if whole {
            self.say_whole_now(s.t_s(), out);
        }
        true
    }

    /// Emits what [`Whole::push`] had to say.
    #[cold]
    #[inline(never)]
    fn say_whole_now(&mut self, t: f64, out: &mut Outputs) {
        for message in self.whole.as_mut().map(Whole::said).unwrap_or_default() {
            self.say_whole(t, message, out);
        }
    }

    /// Emits a warning about the run as a whole, kept in [`Warnings::whole`].
    fn say_whole(&mut self, t: f64, message: String, out: &mut Outputs) {
        self.warnings.whole.push((t, message.clone()));
        self.warnings.total += 1;
        out.event(t, EventKind::Warning { message });
    }

    /// Ends the data.
    pub fn finish(&mut self, out: &mut Outputs) {
        let before = out.events.len();
        let t = self.last_uwb_t.max(self.last_vo_t).max(0.0);
        for message in self
            .opening
            .take()
            .map(|mut c| c.finish())
            .unwrap_or_default()
        {
            out.event(t, EventKind::Warning { message });
        }
        // A delay found at the end of the data would apply to nothing.
        self.recheck = None;
        self.fuser.finish(out);
        self.warnings.see(&out.events[before..]);
        // At the end every stop of the plan has its record, missed or not.
        let records = self.fuser.stops();
        let stops = records.len();
        let missed = records
            .iter()
            .filter(|s| s.source == StopSource::Missed)
            .count();
        let unsaid = (0..2).filter(|&k| self.unsaid[k] > 0).map(|k| {
            format!(
                "{} more {} samples were dropped behind its clock's step back, counted and \
                 not warned one by one{}",
                self.unsaid[k],
                SENSORS[k],
                self.rebase_hint()
            )
        });
        let unsaid: Vec<String> = unsaid.collect();
        let most_missed = (missed >= 2 && 2 * missed >= stops).then(|| {
            format!(
                "{missed} of the plan's {stops} stops were missed: a plan in another frame, \
                 unit or order than the flight's, or logs that do not cover the flight, miss \
                 most of them; `scfuse inspect --plan` says how close the UWB comes to each \
                 stop and how many it reaches in the plan's order"
            )
        });
        for message in self
            .whole
            .take()
            .map(|w| w.warnings())
            .unwrap_or_default()
            .into_iter()
            .chain(unsaid)
            .chain(most_missed)
            .chain(self.fuser.run_notes())
        {
            self.say_whole(t, message, out);
        }
    }

    /// The stops resolved so far.
    pub fn stops(&self) -> &[StopRecord] {
        self.fuser.stops()
    }

    /// VO restarts requested.
    pub fn restarts(&self) -> usize {
        self.fuser.restarts()
    }

    /// What the rate rules beyond SPEC did to the UWB filter's measurements.
    pub fn rate_rules(&self) -> RateRules {
        self.fuser.rate_rules()
    }

    /// [`Fuser::track_consistency`] (beyond SPEC; `stream` asks for it when it sends the
    /// covariance over MAVLink).
    pub fn track_consistency(&mut self) {
        self.fuser.track_consistency();
    }

    /// [`Fuser::consistency`].
    pub fn consistency(&self) -> Option<Consistency> {
        self.fuser.consistency()
    }

    /// The input counters.
    pub fn stats(&self) -> InputStats {
        self.stats
    }

    /// The method.
    pub fn method(&self) -> Method {
        self.fuser.method()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_distr::{Distribution, Normal};

    /// A hover anchor fed `n` fixes around `offset` (sd 70 mm, 2 % of them 4 m off) with
    /// the VO still at the origin; `check` sees it after each fix.
    fn feed(
        anchor: &mut HoverAnchor,
        n: usize,
        offset: P2,
        seed: u64,
        mut check: impl FnMut(&HoverAnchor),
    ) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let noise = Normal::new(0.0, 70.0).expect("sd");
        for _ in 0..n {
            let gross = if rng.gen_bool(0.02) { 4000.0 } else { 0.0 };
            let u = offset + P2::new(gross + noise.sample(&mut rng), noise.sample(&mut rng));
            anchor.see_vo(P2::zeros());
            anchor.see_uwb(u);
            check(anchor);
        }
    }

    /// A plan whose consecutive stops are closer than 2γ is warned about once, at the first
    /// sample, by the methods with a detector; the others and a plan spread out say nothing.
    #[test]
    fn a_plan_of_close_stops_is_warned_about_once() {
        let cfg = Config::default();
        let close = [P2::new(0.0, 0.0), P2::new(120.0, 0.0), P2::new(1000.0, 0.0)];
        let apart = [P2::new(0.0, 0.0), P2::new(500.0, 0.0)];
        let uwb = |t: f64| Sample::Uwb(UwbSample::at(t, P2::new(2000.0, 0.0)));
        for (m, plan, want) in [
            (Method::SelfCorrective, &close[..], 1),
            (Method::Hybrid, &close[..], 1),
            (Method::CtraUwb, &close[..], 0),
            (Method::SelfCorrective, &apart[..], 0),
        ] {
            let mut p = Pipeline::new(m, &cfg, plan, false);
            let mut out = Outputs::default();
            for k in 0..3 {
                p.push(&uwb(0.5 + 0.04 * f64::from(k)), &mut out);
            }
            let warned: Vec<_> = out
                .events
                .iter()
                .filter(|e| {
                    matches!(&e.kind, EventKind::Warning { message } if message.starts_with("the plan's stops 0 and 1 are 120 mm apart"))
                })
                .collect();
            assert_eq!(warned.len(), want, "{m:?}: {:?}", out.events);
            assert!(warned.iter().all(|e| e.t_s == 0.5));
        }
    }

    fn anchor() -> HoverAnchor {
        HoverAnchor::new(&Config::default())
    }

    /// `hover_anchor_early`: a hover's first fixes anchor nothing until an earlier hover
    /// has ended and pooled its noise (and never with the rule off); then a hover whose
    /// first fix agrees with the VO within k pooled standard errors outputs the VO
    /// unmoved, one that disagrees is left to SPEC §7.1 (`None`), never moved by a few
    /// fixes, and a hover let go of (a frozen VO) pools nothing.
    #[test]
    fn a_hover_agrees_early_on_the_noise_of_the_hovers_before() {
        let first = |a: &mut HoverAnchor, offset: P2| {
            a.see_vo(P2::zeros());
            a.see_uwb(offset);
            a.anchor(P2::new(5.0, 5.0))
        };
        let mut off = HoverAnchor::new(&{
            let mut c = Config::default();
            c.correction.hover_anchor_early = false;
            c
        });
        let mut a = anchor();
        for h in [&mut a, &mut off] {
            assert_eq!(first(h, P2::new(10.0, 0.0)), None, "no earlier hover");
            feed(h, 200, P2::new(10.0, 0.0), 3, |_| {});
            assert!(h.estimate().is_some());
            h.moved();
        }
        assert_eq!(first(&mut off, P2::new(10.0, 0.0)), None);
        // 70 mm on each axis: one fix's offset has σ² ≈ 2 × 70², so the limit at n = 1
        // is 2 × 99 mm.
        let (sum_var, dof) = a.pooled.expect("pooled");
        let sigma = (sum_var / dof).sqrt();
        assert!((sigma - 70.0 * 2f64.sqrt()).abs() < 15.0, "σ {sigma:.1} mm");
        let (q, var, moved) = first(&mut a, P2::new(100.0, 0.0)).expect("agrees");
        assert_eq!((q, moved), (P2::new(5.0, 5.0), false));
        assert!((var - sigma * sigma).abs() < 1e-6 * var);
        a.moved();
        assert_eq!(first(&mut a, P2::new(0.0, 3.0 * sigma)), None, "disagrees");
        // The second fix halves the variance of the mean: the same offset now disagrees.
        a.moved();
        assert!(first(&mut a, P2::new(1.5 * sigma, 0.0)).is_some());
        a.see_uwb(P2::new(1.5 * sigma, 0.0));
        assert_eq!(a.anchor(P2::zeros()), None);
        // A frozen VO's hover includes the drone's travel: let go of, it is not pooled.
        let before = a.pooled;
        feed(&mut a, 50, P2::new(500.0, 0.0), 4, |_| {});
        a.let_go();
        assert_eq!(a.pooled, before);
    }

    /// The inlier test refitted now, from all the hover's offsets.
    fn refitted(a: &HoverAnchor) -> Option<(P2, f64)> {
        let mut exact = a.clone();
        exact.fit();
        exact.estimate()
    }

    /// A long hover on dense UWB refits its inlier test only now and then (O(1) per fix):
    /// bit for bit a full refit up to `HOVER_EXACT_FIXES`, and beyond it, over 6,000 fixes
    /// (the window of 4,096 sliding), within a quarter of a standard error of one (a fix
    /// near the limit counted on one side of it until the next refit) and with the gross
    /// fixes left out.
    #[test]
    fn a_long_hover_stays_on_its_full_refit() {
        let mut a = anchor();
        let offset = P2::new(30.0, -20.0);
        let mut worst_rel: f64 = 0.0;
        feed(&mut a, 6000, offset, 11, |a| {
            let (Some((mean, var)), Some((m0, v0))) = (a.estimate(), refitted(a)) else {
                assert!(a.offsets.len() < a.min_fixes as usize);
                return;
            };
            if a.offsets.len() <= HOVER_EXACT_FIXES {
                assert_eq!((mean, var), (m0, v0));
            }
            worst_rel = worst_rel.max((mean - m0).norm() / v0.sqrt());
            assert!((var / v0 - 1.0).abs() < 0.02, "variance {var} against {v0}");
        });
        assert_eq!(a.offsets.len(), HOVER_MAX_FIXES);
        assert!(
            worst_rel < 0.25,
            "{worst_rel} standard errors from a full refit"
        );
        let (mean, var) = a.estimate().expect("anchored");
        assert!(
            (mean - offset).norm() < 4.0 * var.sqrt(),
            "mean {mean:?}, standard error {:.1} mm",
            var.sqrt()
        );
    }

    /// The fixes that leave the window leave the sums: after a full window at one offset
    /// and a full window at another, the mean is the second's.
    #[test]
    fn a_hover_forgets_the_fixes_beyond_its_window() {
        let mut a = anchor();
        feed(&mut a, HOVER_MAX_FIXES, P2::new(300.0, 0.0), 1, |_| {});
        feed(&mut a, HOVER_MAX_FIXES, P2::new(0.0, 50.0), 2, |_| {});
        let (mean, var) = a.estimate().expect("anchored");
        let (m0, _) = refitted(&a).expect("anchored");
        assert!(
            (mean - P2::new(0.0, 50.0)).norm() < 4.0 * var.sqrt(),
            "{mean:?}"
        );
        assert!(
            (mean - m0).norm() < 0.05 * var.sqrt(),
            "{mean:?} against {m0:?}"
        );
    }

    /// A correction moves the VO, and the hover's offsets with it: the mean moves by the
    /// correction's opposite, its standard error and inlier count stay, and so does where
    /// the hover began (moved with the VO). What the end of an instance does with it.
    #[test]
    fn a_correction_shifts_the_hover_instead_of_starting_it_over() {
        let mut a = anchor();
        feed(&mut a, 200, P2::new(120.0, -40.0), 5, |_| {});
        let (mean, var) = a.estimate().expect("anchored");
        let n = a.inliers.n();
        let delta = P2::new(100.0, -50.0);
        a.shift(delta);
        let (mean2, var2) = a.estimate().expect("still anchored");
        assert!((mean2 - (mean - delta)).norm() < 1e-9, "{mean2:?}");
        assert!((var2 - var).abs() < 1e-9 * var && a.inliers.n() == n);
        assert_eq!(a.began, Some(delta));
        // The end of a stop instance: a correction shifts, none keeps, a new alignment
        // (or the rule before the radius) starts over.
        a.instance_ended(Some(delta), false);
        let (mean3, _) = a.estimate().expect("still anchored");
        assert!((mean3 - (mean - delta * 2.0)).norm() < 1e-9, "{mean3:?}");
        a.instance_ended(None, false);
        assert_eq!(a.estimate().map(|e| e.0), Some(mean3));
        a.instance_ended(None, true);
        assert!(a.estimate().is_none() && a.began.is_none());
        let mut b = anchor();
        b.radius_mm = 0.0;
        feed(&mut b, 50, P2::new(120.0, -40.0), 6, |_| {});
        b.instance_ended(None, false);
        assert!(b.estimate().is_none());
    }

    /// With a radius, a hover that has begun holds the VO samples within it whatever their
    /// speed, and ends at the first one beyond it, however slow; before it begins, and with
    /// radius 0 always, SPEC's speed test decides.
    #[test]
    fn a_hover_holds_its_ball_whatever_the_speed() {
        let mut a = anchor();
        assert_eq!(a.radius_mm, 100.0);
        assert!(!a.holds(P2::zeros(), false) && a.holds(P2::zeros(), true));
        a.see_vo(P2::new(10.0, 0.0));
        assert!(a.holds(P2::new(60.0, 50.0), false), "wobbling, 71 mm away");
        assert!(!a.holds(P2::new(111.0, 0.0), true), "creeping, 101 mm away");
        a.radius_mm = 0.0;
        a.reset();
        a.see_vo(P2::new(10.0, 0.0));
        assert_eq!(a.began, None);
        assert!(!a.holds(P2::new(10.0, 0.0), false) && a.holds(P2::new(500.0, 0.0), true));
    }

    /// The innovations' consistency (`stream --mavlink`'s warning, `mavlink.uwb_var =
    /// "consistent"`) is reported, once asked for, by every method that filters the UWB,
    /// its two filters' worse for `fusion-direct`'s and `hybrid`'s; never by `vo` or
    /// `uwb`, which filter nothing, nor when not asked for.
    #[test]
    fn every_filtering_method_reports_its_consistency() {
        let cfg = Config::default();
        let plan = [P2::new(1000.0, 0.0), P2::new(2000.0, 0.0)];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let noise = Normal::new(0.0, 70.0).expect("sd");
        let mut samples = Vec::new();
        for k in 0..270 {
            let t = f64::from(k) / 27.0;
            let u = P2::new(1000.0 + noise.sample(&mut rng), noise.sample(&mut rng));
            samples.push(Sample::Uwb(UwbSample::at(t, u)));
            for j in 0..7 {
                samples.push(Sample::Vo(VoSample::at(
                    t + f64::from(j) / 189.0,
                    P2::new(1000.0, 0.0),
                )));
            }
        }
        for m in [
            Method::SelfCorrective,
            Method::Hybrid,
            Method::FusionAvg,
            Method::FusionDirect,
            Method::CtraUwb,
            Method::Uwb,
            Method::Vo,
        ] {
            for tracked in [true, false] {
                let mut p = Pipeline::new(m, &cfg, &plan, false);
                if tracked {
                    p.track_consistency();
                }
                let mut out = Outputs::default();
                for s in &samples {
                    p.push(s, &mut out);
                    out.clear();
                }
                let ratio = p.consistency().and_then(|c| c.ratio());
                let filters = !matches!(m, Method::Uwb | Method::Vo);
                match ratio {
                    Some(r) => {
                        assert!(tracked && filters && r.is_finite() && r > 0.0, "{m:?}: {r}")
                    }
                    None => assert!(!(tracked && filters), "{m:?} tracked, no ratio"),
                }
            }
        }
        // Of two filters, the one whose innovations say P understates the error more.
        let seen = |r_mm: f64| {
            let mut c = Consistency::default();
            for k in 0..20 {
                c.push(
                    f64::from(k) * 0.1,
                    P2::new(r_mm, -r_mm),
                    (100.0, 0.0, 100.0),
                );
            }
            c
        };
        let (calm, wild) = (seen(10.0), seen(40.0));
        assert!(wild.ratio() > calm.ratio());
        for (a, b) in [(Some(&calm), Some(&wild)), (Some(&wild), Some(&calm))] {
            assert_eq!(worse(a, b).and_then(|c| c.ratio()), wild.ratio());
        }
        assert_eq!(
            worse(None, Some(&calm)).and_then(|c| c.ratio()),
            calm.ratio()
        );
        assert_eq!(
            worse(Some(&calm), None).and_then(|c| c.ratio()),
            calm.ratio()
        );
        assert!(worse(None, None).is_none());
    }
}
