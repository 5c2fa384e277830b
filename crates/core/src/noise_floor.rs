//! Beyond SPEC: component C's β raised to the filtered UWB's own error at the hovers
//! (`correction.beta_noise_k`).
//!
//! SPEC §7.1 outputs y_o while |y_o − y_u| < β and §7.2 corrects the VO when
//! |s'_i − y_o,i| ≥ β, with β fixed (30 or 60 mm, for the paper's laboratory, whose
//! filtered UWB erred by about 10 mm at the stops: β = 30 mm is 3 of its σ). Where the
//! filtered UWB itself errs by more (a larger hall, anchors farther apart, a sparser or
//! noisier tag), the mutual error passes β while the VO is right: the output is the
//! filtered UWB nearly everywhere, and stops "correct" the VO by their own UWB error. The
//! flight measures that error itself, at the hovers, where the drone stands still and the
//! VO is precise over seconds:
//!
//! - **Within a hover**, d = y_u − y_o at each UWB fix while the VO hovers scatters by the
//!   filtered UWB's fluctuation, the arrival transient included (the VO's own noise is ~1
//!   mm). σ_w² is the median over the hovers of that variance per axis (a hover that a
//!   frozen VO spoils does not carry it); during the first hover, the hover so far.
//! - **From one hover to the next**, the hover means of d differ by the change of the UWB's
//!   bias between the two places and by what the VO lost on the segment between them. The
//!   VO's loss of scale (SPEC §1) lies along the segment, and a turn of its course across
//!   it, while the UWB's bias has no direction: of the differences' robust scales across
//!   and along the planned segments (median absolute value over 0.6745, over √2 for a
//!   difference of two) the smaller is σ_m, the scatter of a hover's mean. Until
//!   differences are known, σ_m² is taken as σ_w², a prior worth [`PRIOR_DIFFERENCES`]
//!   differences that the measured ones outweigh as they come.
//!
//! σ = √(σ_w² + σ_m²) per axis is then the error of a single filtered fix at a hover, and
//! β is raised to `k` σ: for a right VO, the 2-D mutual error exceeds `k` σ with
//! probability exp(−k²/2) (1.1 % at `k` = 3). A VO that loses scale on every segment,
//! or drifts in heading, stays out of σ, so the threshold does not grow with the error it
//! must catch; one wrong both ways at once (a frame turned by a large angle, which the
//! opening check of the VO frame warns about) is taken for UWB noise.

use crate::types::{median, p2, Moments, P2};

/// Fixes a hover needs to count.
const MIN_HOVER_FIXES: u32 = 10;

/// The weight, in differences across a segment, of the prior σ_m = σ_w.
pub const PRIOR_DIFFERENCES: f64 = 2.0;

/// The most recent hovers kept (the scale follows the flight).
pub const MAX_HOVERS: usize = 64;

/// Median of |N(0, 1)|.
const HALF_NORMAL_MEDIAN: f64 = 0.674_489_750_196_081_7;

/// The noise floor of the mutual error, measured at the hovers (module docs).
#[derive(Clone, Debug)]
pub struct NoiseFloor {
    k: f64,
    /// This hover's d.
    hover: Moments,
    /// The within-hover variance of d per axis (mm²) of each closed hover, oldest first.
    hover_vars: Vec<f64>,
    /// |d's hover mean − the previous one's| across the planned segment between them
    /// (mm), oldest first.
    cross: Vec<f64>,
    /// The same along the segment.
    along: Vec<f64>,
    /// The previous hover's mean of d, as the VO stands now (after the corrections since),
    /// and its planned stop.
    prev: Option<(P2, P2)>,
    /// The hover just closed: its mean of d and its planned stop.
    closed: Option<(P2, P2)>,
    /// σ per axis (mm), once known.
    sigma: Option<f64>,
    /// σ_m², the variance per axis of a hover's mean of d (mm²), once known.
    var_m: Option<f64>,
    scratch: Vec<f64>,
}

impl NoiseFloor {
    /// A floor of `k` standard deviations (`correction.beta_noise_k`; 0 measures σ and
    /// leaves β as it is).
    pub fn new(k: f64) -> Self {
        Self {
            k,
            hover: Moments::default(),
            hover_vars: Vec::new(),
            cross: Vec::new(),
            along: Vec::new(),
            prev: None,
            closed: None,
            sigma: None,
            var_m: None,
            scratch: Vec::new(),
        }
    }

    /// The number of standard deviations β is raised to.
    pub fn k(&self) -> f64 {
        self.k
    }

    /// A UWB fix of the active instance while the fresh VO hovers: `d` = y_u − y_o (mm).
    pub fn see(&mut self, d: P2) {
        if !(d.x.is_finite() && d.y.is_finite()) {
            return;
        }
        self.hover.add(d);
        if self.hover_vars.is_empty() {
            if let Some((_, var)) = self.measured() {
                self.update_sigma(var);
            }
        }
    }

    /// The current hover's mean of d and its variance per axis (mm²), once it has
    /// [`MIN_HOVER_FIXES`].
    fn measured(&self) -> Option<(P2, f64)> {
        let (mean, var) = self.hover.mean_var()?;
        (self.hover.n() >= MIN_HOVER_FIXES).then_some((mean, 0.5 * var))
    }

    /// The instance at the planned stop `plan_mm` ended: its hover is measured, before
    /// the correction is decided with [`NoiseFloor::beta`]; then [`NoiseFloor::corrected`].
    pub fn close_hover(&mut self, plan_mm: P2) {
        self.closed = None;
        if let Some((mean, v)) = self.measured() {
            push_capped(&mut self.hover_vars, v);
            if let Some((prev_mean, prev_plan)) = self.prev {
                let seg = plan_mm - prev_plan;
                let len = seg.norm();
                let dm = mean - prev_mean;
                let across = p2(-seg.y, seg.x).dot(&dm) / len;
                let along = seg.dot(&dm) / len;
                if len > 0.0 && across.is_finite() && along.is_finite() {
                    push_capped(&mut self.cross, across.abs());
                    push_capped(&mut self.along, along.abs());
                }
            }
            self.closed = Some((mean, plan_mm));
            let var_w = median(&mut self.scratch, self.hover_vars.iter().copied());
            self.update_sigma(var_w);
        }
        self.hover = Moments::default();
    }

    /// The VO was corrected by `correction` at the stop just closed, if it was.
    pub fn corrected(&mut self, correction: Option<P2>) {
        // A correction moves y_o by `shift`, and d = y_u − y_o with it.
        let shift = correction.unwrap_or_else(P2::zeros);
        match self.closed.take() {
            Some((mean, plan)) => self.prev = Some((mean - shift, plan)),
            None => {
                if let Some((m, _)) = self.prev.as_mut() {
                    *m -= shift;
                }
            }
        }
    }

    /// A new VO frame (a session, a re-anchoring): the hover means before it are not
    /// comparable with those after.
    pub fn frame_changed(&mut self) {
        self.prev = None;
        self.closed = None;
    }

    /// σ per axis (mm) of a filtered fix at a hover, once known.
    pub fn sigma(&self) -> Option<f64> {
        self.sigma
    }

    /// σ_m² per axis (mm²): the scatter of a hover's mean of d, what the stop estimate a
    /// correction moves the VO to errs by, once known.
    pub fn mean_var(&self) -> Option<f64> {
        self.var_m
    }

    /// The hovers σ is measured over (the most recent, up to 64), the current one
    /// included while it is the first.
    pub fn hovers(&self) -> usize {
        self.hover_vars.len().max(usize::from(self.sigma.is_some()))
    }

    /// β in effect: `beta_mm`, or `k` σ where that is larger.
    pub fn beta(&self, beta_mm: f64) -> f64 {
        self.sigma.map_or(beta_mm, |s| beta_mm.max(self.k * s))
    }

    /// σ from the within-hover variance `var_w` and the differences between hovers: the
    /// smaller of their scales across and along the segments, since a VO that loses scale
    /// adds to the one and a VO turned off its course to the other, and the UWB to both.
    fn update_sigma(&mut self, var_w: f64) {
        let n = self.cross.len() as f64;
        let var_m_measured = if self.cross.is_empty() {
            0.0
        } else {
            let across = median(&mut self.scratch, self.cross.iter().copied());
            let along = median(&mut self.scratch, self.along.iter().copied());
            let s = across.min(along) / HALF_NORMAL_MEDIAN / std::f64::consts::SQRT_2;
            s * s
        };
        let var_m = (n * var_m_measured + PRIOR_DIFFERENCES * var_w) / (n + PRIOR_DIFFERENCES);
        let s = (var_w + var_m).sqrt();
        self.sigma = s.is_finite().then_some(s);
        self.var_m = self.sigma.map(|_| var_m);
    }
}

/// The `correction.beta_noise_k` a warning suggests.
pub const SUGGESTED_K: f64 = 3.0;

/// Without `correction.beta_noise_k`: the warning that `beta_mm` is half or less of
/// [`SUGGESTED_K`] σ of the filtered UWB at the hovers, where SPEC's output rule hands a
/// right VO to the UWB at many of its samples; `None` below that, or before σ is known.
pub fn below_noise(floor: &NoiseFloor, beta_mm: f64) -> Option<String> {
    let sigma = floor.sigma()?;
    let floor_mm = SUGGESTED_K * sigma;
    (floor_mm >= 2.0 * beta_mm).then(|| {
        format!(
            "beta = {beta_mm:.1} mm is below the filtered UWB's noise as the hovers read it (its disagreement with the VO within them and from one to the next): σ ≈ {sigma:.1} mm per axis over the last {} hovers, {SUGGESTED_K} σ = {floor_mm:.1} mm; the output left the VO for the filtered UWB wherever they disagreed by beta. If the VO is right at the hovers, correction.beta_noise_k = {SUGGESTED_K} raises beta to that noise (README, \"A UWB noisier than β\")",
            floor.hovers()
        )
    })
}

/// Appends `v`, dropping the oldest past [`MAX_HOVERS`].
fn push_capped(values: &mut Vec<f64>, v: f64) {
    if values.len() == MAX_HOVERS {
        values.remove(0);
    }
    values.push(v);
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// Hovers along a zig-zag plan: each hover's d scatters by `within` per axis around
    /// the stop's bias (`bias` per axis) less the VO's error, which grows on every segment
    /// by `vo.0` of its length along it (a scale loss) and `vo.1` across it (a turn).
    fn fly(
        floor: &mut NoiseFloor,
        stops: usize,
        within: f64,
        bias: f64,
        vo: (f64, f64),
        seed: u64,
    ) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let nw = Normal::new(0.0, within).unwrap();
        let nb = Normal::new(0.0, bias).unwrap();
        let mut vo_err = P2::zeros();
        let mut prev = p2(0.0, 0.0);
        for i in 0..stops {
            let y = if i % 2 == 0 { 0.0 } else { 700.0 };
            let plan = p2(1000.0 * i as f64, y);
            // The VO falls short of the segment (its error points back along it) and
            // turns off it.
            let seg = plan - prev;
            vo_err -= seg * vo.0 + p2(-seg.y, seg.x) * vo.1;
            prev = plan;
            let b = p2(nb.sample(&mut rng), nb.sample(&mut rng));
            for _ in 0..200 {
                let w = p2(nw.sample(&mut rng), nw.sample(&mut rng));
                // d = y_u − y_o = (truth + b + w) − (truth + vo_err)
                floor.see(b + w - vo_err);
            }
            floor.close_hover(plan);
            floor.corrected(None);
        }
    }

    #[test]
    fn the_floor_is_the_error_of_a_fix_at_a_hover() {
        let mut f = NoiseFloor::new(3.0);
        fly(&mut f, 40, 20.0, 30.0, (0.0, 0.0), 1);
        let s = f.sigma().expect("known after 40 hovers");
        let truth = (20.0f64.powi(2) + 30.0f64.powi(2)).sqrt();
        assert!((s - truth).abs() < 0.2 * truth, "σ {s} against {truth}");
        assert!((f.beta(30.0) - 3.0 * s).abs() < 1e-9);
        // A hover's mean of 200 fixes errs by the stop's bias and 1/200 of the scatter
        // (the smaller of two scales, across and along, reads a little low).
        let sigma_m = f.mean_var().expect("known with σ").sqrt();
        let truth = (30.0f64.powi(2) + 20.0f64.powi(2) / 200.0).sqrt();
        assert!(
            (sigma_m - truth).abs() < 0.25 * truth,
            "σ_m {sigma_m} against {truth}"
        );
        // A quiet UWB leaves SPEC's β.
        let mut q = NoiseFloor::new(3.0);
        fly(&mut q, 40, 2.0, 3.0, (0.0, 0.0), 2);
        assert_eq!(q.beta(30.0), 30.0);
    }

    #[test]
    fn a_vo_that_loses_scale_or_turns_on_every_segment_does_not_raise_the_floor() {
        // 10 % of each 1.22 m segment: 122 mm of VO error a segment, along it.
        let mut lossy = NoiseFloor::new(3.0);
        fly(&mut lossy, 40, 5.0, 5.0, (0.1, 0.0), 3);
        let s = lossy.sigma().expect("known");
        assert!(s < 12.0, "σ {s}: the scale loss leaked into the floor");
        assert_eq!(lossy.beta(30.0), 30.0);
        // A course 6° off on every segment: 128 mm across a 1.22 m one.
        let mut turned = NoiseFloor::new(3.0);
        fly(&mut turned, 40, 5.0, 5.0, (0.0, 0.105), 9);
        let s = turned.sigma().expect("known");
        assert!(s < 12.0, "σ {s}: the turn leaked into the floor");
    }

    #[test]
    fn the_first_hover_sets_the_floor_as_it_goes_with_the_prior_on_its_mean() {
        let mut f = NoiseFloor::new(3.0);
        for k in 0..MIN_HOVER_FIXES {
            assert_eq!(f.sigma(), None, "after {k} samples");
            // ±40 mm on x, alternately: a variance of 40² / 2 per axis.
            f.see(p2(if k % 2 == 0 { 40.0 } else { -40.0 }, 0.0));
        }
        let n = f64::from(MIN_HOVER_FIXES);
        let var_w = 1600.0 * n / (2.0 * (n - 1.0));
        // No difference across a segment yet: σ_m² is the prior, σ_w².
        let s = f.sigma().expect("known from the 10th sample");
        assert!((s - (2.0 * var_w).sqrt()).abs() < 1e-9, "σ {s}");
        assert_eq!(f.mean_var(), Some(var_w));
        assert!((f.beta(30.0) - 3.0 * s).abs() < 1e-9);
    }

    /// One hover at `plan` of 20 samples of d around `d`.
    fn hover(f: &mut NoiseFloor, plan: P2, d: P2) {
        for k in 0..20 {
            f.see(d + p2(if k % 2 == 0 { 1.0 } else { -1.0 }, 0.0));
        }
        f.close_hover(plan);
        f.corrected(None);
    }

    #[test]
    fn a_frame_change_breaks_the_chain_of_hover_means() {
        let mut f = NoiseFloor::new(3.0);
        hover(&mut f, p2(0.0, 0.0), p2(0.0, 0.0));
        hover(&mut f, p2(1000.0, 0.0), p2(0.0, 10.0));
        assert_eq!(f.cross, vec![10.0]);
        f.frame_changed();
        hover(&mut f, p2(2000.0, 0.0), p2(0.0, 500.0));
        assert_eq!(
            f.cross,
            vec![10.0],
            "the hover after a new frame is no difference"
        );
        hover(&mut f, p2(3000.0, 0.0), p2(0.0, 480.0));
        assert_eq!(f.cross, vec![10.0, 20.0]);
    }

    #[test]
    fn measuring_only_leaves_beta_and_warns_past_twice_it() {
        let mut f = NoiseFloor::new(0.0);
        fly(&mut f, 10, 30.0, 30.0, (0.0, 0.0), 7);
        let s = f.sigma().expect("measured");
        assert_eq!(f.beta(30.0), 30.0, "k = 0 never moves β");
        let w = below_noise(&f, 30.0).expect("3 σ ≈ 127 mm ≥ 60 mm");
        assert!(w.contains(&format!("σ ≈ {s:.1} mm")), "{w}");
        assert!(w.contains("beta_noise_k = 3"), "{w}");
        assert_eq!(below_noise(&f, 3.0 * s / 1.9), None, "3 σ under twice β");
        let mut quiet = NoiseFloor::new(0.0);
        fly(&mut quiet, 10, 5.0, 5.0, (0.0, 0.0), 8);
        assert_eq!(below_noise(&quiet, 30.0), None);
    }

    #[test]
    fn a_correction_moves_the_previous_mean_with_the_vo() {
        // Two hovers whose d differ only by a correction made at the first: no difference
        // across the segment is left.
        let mut f = NoiseFloor::new(3.0);
        for _ in 0..20 {
            f.see(p2(0.0, 100.0));
        }
        f.close_hover(p2(0.0, 0.0));
        f.corrected(Some(p2(0.0, 100.0)));
        hover(&mut f, p2(1000.0, 0.0), p2(0.0, 0.0));
        assert_eq!(f.cross, vec![0.0]);
    }
}
