//! The hover anchor: an output rule and a correction rule beyond SPEC §7, behind
//! `correction.hover_anchor` and `correction.hover_anchor_corrects` ([`HoverAnchor`]).

use std::collections::VecDeque;

use crate::config::Config;
use crate::types::{median, spatial_median, Moments, P2};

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
pub(super) struct HoverAnchor {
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
    /// `hover_anchor_per_axis`: over the same hovers, Σ (n − 1) C of their inlier offsets
    /// (C their unbiased covariance `[xx, xy, yy]`) and Σ (n − 1): the noise's shape.
    shape: Option<([f64; 3], f64)>,
}

/// The fixes one hover anchor keeps (2.5 minutes at 27 Hz); older ones are forgotten.
pub(crate) const HOVER_MAX_FIXES: usize = 4096;

/// Up to this many fixes the inlier test is refitted at every fix; beyond, once the hover
/// has gained 1/[`HOVER_REFIT_FRACTION`] of its fixes since the last fit.
const HOVER_EXACT_FIXES: usize = 256;
const HOVER_REFIT_FRACTION: usize = 64;

/// The degrees of freedom the pooled shape of the noise needs before
/// `hover_anchor_per_axis` holds a hover to it ([`HoverAnchor::whitened`]): two hovers of
/// ten fixes or so.
const SHAPE_MIN_DOF: f64 = 18.0;
/// The share by which that shape is drawn towards the same noise along both axes, so
/// that a shape measured near-singular (a UWB still along one axis, quantised fixes)
/// gives no direction a variance more than (2 − s)/s = 39 times another's.
const SHAPE_SHRINK: f64 = 0.05;

impl HoverAnchor {
    pub(super) fn new(cfg: &Config) -> Self {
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
            shape: cfg
                .correction
                .hover_anchor_per_axis
                .then_some(([0.0; 3], 0.0)),
        }
    }

    /// A VO sample outside the hover ([`HoverAnchor::holds`]): the hover ends, and a new one
    /// may be anchored.
    pub(super) fn moved(&mut self) {
        self.reset();
        self.let_go = false;
    }

    /// The drone left while the VO still hovers (a frozen VO): no anchoring until the VO
    /// moves again. The hover's offsets, which include the drone's travel, are not pooled.
    pub(super) fn let_go(&mut self) {
        self.clear();
        self.let_go = true;
    }

    /// Ends the hover: its fixes' noise joins the pool ([`HoverAnchor::early`]) and its
    /// offsets start over.
    pub(super) fn reset(&mut self) {
        if let (Some((_, var_mean)), Some((sum_var, dof))) = (self.estimate(), self.pooled) {
            let n = f64::from(self.inliers.n());
            self.pooled = Some((sum_var + (n - 1.0) * var_mean * n, dof + n - 1.0));
        }
        if let (Some(c), Some((sum, dof))) = (self.inliers.cov(), self.shape) {
            let n = f64::from(self.inliers.n());
            let sum = [0, 1, 2].map(|i| sum[i] + (n - 1.0) * c[i]);
            self.shape = Some((sum, dof + n - 1.0));
        }
        self.clear();
    }

    /// Starts the hover's offsets over.
    pub(super) fn clear(&mut self) {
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
    pub(super) fn left(&mut self, t: f64, q: P2, y_u: Option<P2>) -> bool {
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
    pub(super) fn instance_ended(&mut self, delta: Option<P2>, aligned: bool) {
        if aligned || self.radius_mm <= 0.0 {
            self.reset();
        } else if let Some(d) = delta {
            self.shift(d);
        }
    }

    /// The VO moved by `delta` (a correction): the offsets to it move by −`delta`.
    pub(super) fn shift(&mut self, delta: P2) {
        self.vo = self.vo.map(|v| v + delta);
        self.began = self.began.map(|b| b + delta);
        for d in &mut self.offsets {
            *d -= delta;
        }
        self.centre -= delta;
        if self.since_fit.is_some() {
            self.fit();
        }
    }

    /// Whether the VO sample `y_o` belongs to the hover: with `radius_mm` > 0, once a hover
    /// has begun, while it stays within `radius_mm` of where the hover began, whatever its
    /// speed (a drone wobbling faster than `detector.hover_speed_mm_s` keeps one hover,
    /// and one creeping away ends it); otherwise, and before, while it `hovers` (SPEC §6's
    /// VO speed test).
    pub(super) fn holds(&self, y_o: P2, hovers: bool) -> bool {
        // `began` is only set with a radius (`see_vo`).
        self.began
            .map_or(hovers, |b| (y_o - b).norm() <= self.radius_mm)
    }

    /// A VO sample of the hover.
    pub(super) fn see_vo(&mut self, y_o: P2) {
        if !self.let_go {
            self.vo = Some(y_o);
            if self.radius_mm > 0.0 {
                self.began.get_or_insert(y_o);
            }
        }
    }

    /// A raw UWB fix while the last VO sample, fresh, hovers.
    pub(super) fn see_uwb(&mut self, u: P2) {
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
    pub(super) fn is_inlier(&self, d: P2) -> bool {
        (d - self.centre).norm() <= self.limit
    }

    /// Adds offset `d` to the inlier sums, if an inlier.
    pub(super) fn count(&mut self, d: P2) {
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
    pub(super) fn add(&mut self, d: P2) -> bool {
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
    /// spatial median ([`spatial_median`], which turns with the frame), or within α
    /// (SPEC §6's intra-cluster distance) of it, whichever is wider; `reject_k` = 0 keeps
    /// every fix. The median ignores up to half the fixes whatever their errors, and for
    /// Gaussian fixes the distance from the centre exceeds 3 times its median with
    /// probability e^(−6.2), 0.2 %. The scale is the fixes' own, as the standard error is:
    /// nothing is fitted to a noise level.
    pub(super) fn fit(&mut self) {
        (self.centre, self.limit) = if self.reject_k > 0.0 {
            // From the centre in force, if any: the hover's centre moves little per fix.
            let start = self.since_fit.map(|_| self.centre);
            let centre = spatial_median(self.offsets.make_contiguous(), start);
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
    pub(super) fn estimate(&self) -> Option<(P2, f64)> {
        self.since_fit?;
        // The unbiased variance of the offsets (both axes), then of their mean.
        let (mean, var) = self.inliers.mean_var()?;
        Some((mean, var / f64::from(self.inliers.n())))
    }

    /// The hover's mean offset (the VO's error there) and whether it is more than `k`
    /// standard errors from zero, once there are `min_fixes` fixes
    /// (`correction.hover_anchor_corrects`).
    pub(super) fn correction(&self) -> Option<(P2, bool)> {
        let (mean, var_mean) = self.estimate()?;
        Some((mean, self.beyond_k(mean, var_mean)))
    }

    /// Whether the mean offset `mean` is more than `k` of its standard errors (variance
    /// `var_mean`, both axes summed) from zero: the sensors disagree. With
    /// `hover_anchor_per_axis` and a shape pooled, `mean` is measured in that shape
    /// ([`HoverAnchor::whitened`]), so that each axis is held to its own standard error at
    /// the same false-alarm rate.
    pub(super) fn beyond_k(&self, mean: P2, var_mean: f64) -> bool {
        match self.whitened(mean) {
            Some(d2) => d2 > self.k * self.k * var_mean,
            None => mean.norm() > self.k * var_mean.sqrt(),
        }
    }

    /// `mᵀ S⁻¹ m / 2` for the pooled shape S of the noise (its covariance over its trace,
    /// drawn by [`SHAPE_SHRINK`] towards the same along both axes): |m|² for a noise as
    /// large along both, so that the test of [`HoverAnchor::beyond_k`] is then the
    /// isotropic one; `None` without the option or before [`SHAPE_MIN_DOF`].
    pub(super) fn whitened(&self, m: P2) -> Option<f64> {
        let ([xx, xy, yy], dof) = self.shape?;
        let tr = xx + yy;
        if dof < SHAPE_MIN_DOF || !(tr > 0.0 && tr.is_finite()) {
            return None;
        }
        let keep = 1.0 - SHAPE_SHRINK;
        let half = 0.5 * SHAPE_SHRINK;
        let (a, b, c) = (keep * xx / tr + half, keep * xy / tr, keep * yy / tr + half);
        // Positive: (1 − s)² (ac − b²) / tr² ≥ 0 for the pooled covariance, plus
        // s (1 − s) / 2 + s² / 4.
        let det = a * c - b * b;
        let d2 = (c * m.x * m.x - 2.0 * b * m.x * m.y + a * m.y * m.y) / (2.0 * det);
        d2.is_finite().then_some(d2)
    }

    /// Before the hover has `min_fixes` fixes (`hover_anchor_early`): the variance of the
    /// mean of its n fixes so far, σ²/n with σ² pooled over the flight's earlier hovers,
    /// and whether that mean is within `k` of its standard errors of zero. The fixes'
    /// own scatter says nothing yet, the earlier hovers' does: the same sensor in the same
    /// facility, measured the same way. A hover that disagrees is left to SPEC §7.1 until
    /// its own fixes can size the offset; one fix is never enough to move the VO by.
    /// `None` without fixes or before a first hover has ended with an estimate.
    pub(super) fn early(&self) -> Option<(f64, bool)> {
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
    pub(super) fn anchor(&self, y_o: P2) -> Option<(P2, f64, bool)> {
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

    fn anchor() -> HoverAnchor {
        HoverAnchor::new(&Config::default())
    }

    /// `hover_anchor_per_axis`: once a hover of a UWB three times as noisy along x as
    /// along y (σ 90 and 30 mm, as a real Pozyx tag reads) has ended, a VO off by 25 mm
    /// along y (3.7 of its standard errors along y) is told at the next hover's 20 fixes
    /// more than twice as often as by the test as if as noisy along both, whose standard
    /// error takes both axes' 95 mm; and with the VO right it moves the VO less often (the
    /// test along both is too lax along y and too eager along x, where most of the noise
    /// is). A noise as large along both gives nearly the same decisions either way.
    #[test]
    fn per_axis_holds_each_axis_to_its_own_standard_error() {
        let fed = |a: &mut HoverAnchor, n: usize, offset: P2, (sx, sy): (f64, f64), seed| {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let (ex, ey) = (
                Normal::new(0.0, sx).expect("sd"),
                Normal::new(0.0, sy).expect("sd"),
            );
            for _ in 0..n {
                a.see_vo(P2::zeros());
                a.see_uwb(offset + P2::new(ex.sample(&mut rng), ey.sample(&mut rng)));
            }
        };
        let pooled = |per_axis: bool, noise| {
            let mut cfg = Config::default();
            cfg.correction.hover_anchor_per_axis = per_axis;
            let mut a = HoverAnchor::new(&cfg);
            fed(&mut a, 200, P2::zeros(), noise, 1);
            a.reset();
            a
        };
        // The share of 400 hovers of 20 fixes at `offset` whose anchor moves the VO.
        let moved = |a: &HoverAnchor, offset: P2, noise| {
            let trials = 400;
            let n = (0..trials)
                .filter(|&seed| {
                    let mut a = a.clone();
                    fed(&mut a, 20, offset, noise, 100 + seed);
                    a.anchor(P2::zeros()).expect("20 fixes").2
                })
                .count();
            n as f64 / f64::from(trials as u32)
        };
        let pozyx = (90.0, 30.0);
        let (each, both) = (pooled(true, pozyx), pooled(false, pozyx));
        let off_y = P2::new(0.0, 25.0);
        let (told_each, told_both) = (moved(&each, off_y, pozyx), moved(&both, off_y, pozyx));
        assert!(
            told_each > 0.6 && told_both < 0.35 && told_each > 2.0 * told_both,
            "{told_each} {told_both}"
        );
        let (false_each, false_both) = (
            moved(&each, P2::zeros(), pozyx),
            moved(&both, P2::zeros(), pozyx),
        );
        assert!(
            false_each < 0.07 && false_each < false_both,
            "{false_each} {false_both}"
        );
        // As noisy along both: nearly the isotropic test's decisions (the shape measured
        // is not exactly round), the same before any hover has ended.
        let round = (60.0, 60.0);
        let (each, both) = (pooled(true, round), pooled(false, round));
        let (a, b) = (moved(&each, off_y, round), moved(&both, off_y, round));
        assert!((a - b).abs() < 0.05, "{a} {b}");
        let fresh = |per_axis| {
            let mut cfg = Config::default();
            cfg.correction.hover_anchor_per_axis = per_axis;
            let mut a = HoverAnchor::new(&cfg);
            fed(&mut a, 20, off_y, pozyx, 7);
            a.anchor(P2::zeros())
        };
        assert_eq!(fresh(true), fresh(false));
        assert!(each.whitened(P2::new(3.0, 4.0)).is_some() && both.whitened(P2::zeros()).is_none());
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
}
