//! Samples in, estimates and events out: the vocabulary shared by every method (SPEC §3).

use serde::Serialize;

/// A planar point or vector in mm.
pub type P2 = nalgebra::Vector2<f64>;

/// Builds a [`P2`].
pub fn p2(x: f64, y: f64) -> P2 {
    P2::new(x, y)
}

/// The largest length (mm) a log may give, a million kilometres, beyond SPEC §3: no
/// sensor of a facility measures that far, and some loggers write a huge number such as
/// 3.4e38, a 32-bit float's largest, for a fix that failed. Past it the squares and sums
/// of the filter and of the checks overflow to infinity. Every plain decimal of up to 15
/// digits (the readers' fast path) lies within it.
pub const MAX_LENGTH_MM: f64 = 1e15;

/// Whether `mm` is a length a log may give: within ±[`MAX_LENGTH_MM`], so finite too (the
/// one test of the readers, the stream parser, the importers and `Pipeline`'s input check).
pub fn is_length(mm: f64) -> bool {
    mm.abs() <= MAX_LENGTH_MM
}

/// The median of `values` (the upper one of an even count), using `scratch`; `values`
/// must not be empty.
pub(crate) fn median(scratch: &mut Vec<f64>, values: impl Iterator<Item = f64>) -> f64 {
    scratch.clear();
    scratch.extend(values);
    let mid = scratch.len() / 2;
    *scratch.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// Count, sum and sum of squared lengths of 2-D offsets (mm): their mean and variance
/// without keeping them (the hover anchor's inliers, the noise floor's hovers); and the
/// sums of x² and x·y, for their covariance.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Moments {
    n: u32,
    sum: P2,
    sum_sq: f64,
    sum_xx: f64,
    sum_xy: f64,
}

impl Moments {
    /// Adds `d`.
    pub(crate) fn add(&mut self, d: P2) {
        self.n += 1;
        self.sum += d;
        self.sum_sq += d.norm_squared();
        self.sum_xx += d.x * d.x;
        self.sum_xy += d.x * d.y;
    }

    /// Takes out `d`, added before.
    pub(crate) fn remove(&mut self, d: P2) {
        self.n = self.n.saturating_sub(1);
        self.sum -= d;
        self.sum_sq -= d.norm_squared();
        self.sum_xx -= d.x * d.x;
        self.sum_xy -= d.x * d.y;
    }

    /// How many offsets.
    pub(crate) fn n(&self) -> u32 {
        self.n
    }

    /// Their mean and unbiased variance (mm², both axes summed), with 2 or more.
    pub(crate) fn mean_var(&self) -> Option<(P2, f64)> {
        if self.n < 2 {
            return None;
        }
        let n = f64::from(self.n);
        let mean = self.sum / n;
        let var = ((self.sum_sq / n - mean.norm_squared()) * n / (n - 1.0)).max(0.0);
        Some((mean, var))
    }

    /// Their unbiased covariance `[xx, xy, yy]` (mm²), with 2 or more.
    pub(crate) fn cov(&self) -> Option<[f64; 3]> {
        if self.n < 2 {
            return None;
        }
        let n = f64::from(self.n);
        let m = self.sum / n;
        let k = n / (n - 1.0);
        let xx = ((self.sum_xx / n - m.x * m.x) * k).max(0.0);
        let yy = (((self.sum_sq - self.sum_xx) / n - m.y * m.y) * k).max(0.0);
        let xy = (self.sum_xy / n - m.x * m.y) * k;
        Some([xx, xy, yy])
    }
}

/// The `q` quantile (0 to 1) of the ascending `sorted`, by nearest rank; `None` when it is
/// empty.
pub fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    let last = sorted.len().checked_sub(1)?;
    sorted.get((last as f64 * q).round() as usize).copied()
}

/// Up to this many points [`spatial_median`] first tests each for being the median
/// itself (O(n²)), where Weiszfeld's iteration would creep towards it.
const SPATIAL_MEDIAN_VERTEX_TEST: usize = 16;
/// The most steps [`spatial_median`] takes.
const SPATIAL_MEDIAN_MAX_STEPS: usize = 100;
/// [`spatial_median`] stops when a step moves less than this share of the points' mean
/// distance from the estimate.
const SPATIAL_MEDIAN_TOL: f64 = 1e-12;
/// [`spatial_median`] takes Newton's step without comparing the sums when it moves less
/// than this share of the points' mean distance from the estimate.
const SPATIAL_MEDIAN_NEAR: f64 = 1e-6;

/// The spatial (geometric) median of `points`, which must not be empty: the point that
/// minimises the sum of the distances to them. SPEC §7.3's "median hovering x_o", and
/// beyond SPEC the centres of the hover anchor's inlier test and of the gross-fix gate.
/// Unlike the coordinate-wise median it turns with the frame, so a turned flight gets the
/// turned centre; like it, it ignores up to half the points whatever their errors, and for
/// Gaussian points in the plane it is the more efficient (π/4 of the mean's against 2/π).
///
/// From `start`, or else from the mean, both of which turn and move with the points:
/// Newton's step on the sum of distances where it lowers the sum, and Weiszfeld's
/// otherwise, which always does (with Vardi and Zhang's where the estimate lands on a
/// point: Vardi & Zhang, PNAS 97(4), 2000). Weiszfeld's alone converges linearly, about a
/// binary digit a step on a Gaussian cloud, where Newton's takes a few steps. Up to
/// [`SPATIAL_MEDIAN_VERTEX_TEST`] points, a point that is the median (the unit vectors to
/// the others sum to no more than its multiplicity) is returned as it is, before any step,
/// and after the steps so is the point nearest the estimate if it is the median. Two
/// points, or any set whose minimisers form a segment, give the point of it the steps reach
/// from the mean: the midpoint for two.
pub(crate) fn spatial_median(points: &[P2], start: Option<P2>) -> P2 {
    spatial_median_steps(points, start).0
}

/// [`spatial_median`], and how many steps it took.
fn spatial_median_steps(points: &[P2], start: Option<P2>) -> (P2, usize) {
    let n = points.len();
    let mean = points.iter().fold(P2::zeros(), |a, p| a + p) / n as f64;
    if n <= 2 {
        return (mean, 0);
    }
    if n <= SPATIAL_MEDIAN_VERTEX_TEST {
        for &x in points {
            let at = Distances::at(points, x);
            if at.pull.norm() <= at.same {
                return (x, 0);
            }
        }
    }
    let mut y = start
        .filter(|s| s.iter().all(|c| c.is_finite()))
        .unwrap_or(mean);
    let mut at = Distances::at(points, y);
    let mut steps = 0;
    while steps < SPATIAL_MEDIAN_MAX_STEPS {
        steps += 1;
        if at.inv_sum == 0.0 {
            return (y, steps);
        }
        let tol = SPATIAL_MEDIAN_TOL * at.cost / n as f64;
        let newton = at.newton();
        if let Some(d) = newton.filter(|d| d.norm() <= tol) {
            let y = y + d;
            return (at_point(points, y).unwrap_or(y), steps);
        }
        // Near the median the sum changes by less than its rounding: a step that small is
        // taken as Newton's, which is then at its best.
        let near = SPATIAL_MEDIAN_NEAR * at.cost / n as f64;
        let newton = newton.map(|d| (d, Distances::at(points, y + d)));
        let (next, at_next) = match newton {
            Some((d, a)) if a.same == 0.0 && (a.cost <= at.cost || d.norm() <= near) => (y + d, a),
            _ => {
                let Some(q) = at.weiszfeld(y) else {
                    return (y, steps);
                };
                (q, Distances::at(points, q))
            }
        };
        let step = (next - y).norm();
        (y, at) = (next, at_next);
        if step <= tol {
            break;
        }
    }
    (at_point(points, y).unwrap_or(y), steps)
}

/// The point of `points` nearest `y` if it is the median (the unit vectors to the others
/// sum to no more than its multiplicity): where the sum of distances has its corner at a
/// point, Newton's step, which models it as smooth, stops short of it.
fn at_point(points: &[P2], y: P2) -> Option<P2> {
    let nearest = points
        .iter()
        .copied()
        .min_by(|a, b| (a - y).norm_squared().total_cmp(&(b - y).norm_squared()))?;
    let at = Distances::at(points, nearest);
    (at.pull.norm() <= at.same).then_some(nearest)
}

/// What [`spatial_median`] reads of the points at an estimate y: with v = x − y for each
/// point x and d = |v|, the sum of distances Σ d, Σ v/d (the pull, the sum's negative
/// gradient), Σ x/d and Σ 1/d over the points apart from y, how many lie at y, and the
/// sum's Hessian Σ (|v|² I − v vᵀ)/d³ (its xx, yy and xy entries).
struct Distances {
    cost: f64,
    pull: P2,
    weighted: P2,
    inv_sum: f64,
    same: f64,
    hessian: [f64; 3],
}

impl Distances {
    fn at(points: &[P2], y: P2) -> Self {
        let mut a = Self {
            cost: 0.0,
            pull: P2::zeros(),
            weighted: P2::zeros(),
            inv_sum: 0.0,
            same: 0.0,
            hessian: [0.0; 3],
        };
        for &x in points {
            let v = x - y;
            let d = v.norm();
            if d == 0.0 {
                a.same += 1.0;
                continue;
            }
            let w = 1.0 / d;
            let w3 = w * w * w;
            a.cost += d;
            a.pull += v * w;
            a.weighted += x * w;
            a.inv_sum += w;
            a.hessian[0] += v.y * v.y * w3;
            a.hessian[1] += v.x * v.x * w3;
            a.hessian[2] -= v.x * v.y * w3;
        }
        a
    }

    /// Newton's step, off a point and where the Hessian is well conditioned (not all the
    /// points on one line).
    fn newton(&self) -> Option<P2> {
        let [hxx, hyy, hxy] = self.hessian;
        let det = hxx * hyy - hxy * hxy;
        let trace = hxx + hyy;
        (self.same == 0.0 && det > 1e-12 * trace * trace).then(|| {
            p2(
                (hyy * self.pull.x - hxy * self.pull.y) / det,
                (hxx * self.pull.y - hxy * self.pull.x) / det,
            )
        })
    }

    /// Weiszfeld's next estimate from `y`, Vardi and Zhang's where points lie at `y`;
    /// `None` where `y` is the median.
    fn weiszfeld(&self, y: P2) -> Option<P2> {
        let t = self.weighted / self.inv_sum;
        if self.same == 0.0 {
            return Some(t);
        }
        let r = self.pull.norm();
        if r <= self.same {
            return None;
        }
        let g = self.same / r;
        Some(t * (1.0 - g) + y * g)
    }
}

/// One UWB position fix in the world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UwbSample {
    /// Timestamp (s).
    pub t_s: f64,
    /// Position (mm), world frame.
    pub p_world_mm: P2,
    /// Height (mm), passed through, never fused.
    pub z_mm: Option<f64>,
    /// Quality figure from the tag or the multilateration.
    pub quality: Option<f64>,
}

/// One visual-odometry pose in the VO's own frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VoSample {
    /// Timestamp (s).
    pub t_s: f64,
    /// Position (mm), VO frame.
    pub p_vo_mm: P2,
    /// Height (mm).
    pub z_mm: Option<f64>,
    /// Yaw (rad) as the VO reports it, in its own frame.
    pub yaw_rad: Option<f64>,
    /// Platform yaw (rad) in the world frame (e.g. from the autopilot), when logged; gives
    /// a new session's rotation at once (SPEC §7.3).
    pub platform_yaw_rad: Option<f64>,
    /// Boot/reset counter; a change is a new VO session (SPEC §7.3).
    pub reset: Option<i64>,
    /// Tracker confidence 0..3.
    pub confidence: Option<f64>,
}

impl UwbSample {
    /// A fix at `t_s` and `p_world_mm` with no height or quality.
    pub fn at(t_s: f64, p_world_mm: P2) -> Self {
        Self {
            t_s,
            p_world_mm,
            z_mm: None,
            quality: None,
        }
    }
}

impl VoSample {
    /// A pose at `t_s` and `p_vo_mm` with none of the optional fields.
    pub fn at(t_s: f64, p_vo_mm: P2) -> Self {
        Self {
            t_s,
            p_vo_mm,
            z_mm: None,
            yaw_rad: None,
            platform_yaw_rad: None,
            reset: None,
            confidence: None,
        }
    }
}

/// A sample of either sensor, as merged in timestamp order (SPEC §2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sample {
    /// A UWB fix.
    Uwb(UwbSample),
    /// A VO pose.
    Vo(VoSample),
}

impl Sample {
    /// The timestamp (s).
    pub fn t_s(&self) -> f64 {
        match self {
            Sample::Uwb(u) => u.t_s,
            Sample::Vo(v) => v.t_s,
        }
    }
}

/// Where an output row comes from (SPEC §3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Source {
    /// Corrected visual odometry.
    Vo,
    /// UWB (raw or filtered).
    Uwb,
    /// A fusion of both: a Kalman fusion (SPEC §8), or the hover-anchored VO
    /// (`correction.hover_anchor`).
    Fused,
}

impl Source {
    /// The name written in files.
    pub fn name(self) -> &'static str {
        match self {
            Source::Vo => "vo",
            Source::Uwb => "uwb",
            Source::Fused => "fused",
        }
    }
}

/// One output row (SPEC §3 fused output).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// Timestamp (s).
    pub t_s: f64,
    /// Position (mm), world frame.
    pub p_world_mm: P2,
    /// Which sensor the row comes from.
    pub source: Source,
    /// Mutual error |y_o − y_u| (mm) where it was evaluated.
    pub mutual_err_mm: Option<f64>,
    /// Position variance (mm²) of the active source, for consumers such as MAVLink.
    pub var_mm2: Option<f64>,
}

/// How a stop estimate was obtained (SPEC §3, §6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum StopSource {
    /// The hovering VO sample closest to the stop (VO and UWB agreed).
    Vo,
    /// Algorithm 1 ended by K2 or the |L| cap.
    Cluster,
    /// Algorithm 1 ended otherwise; the densest point.
    Density,
    /// No estimate.
    Missed,
}

impl StopSource {
    /// The name written in files.
    pub fn name(self) -> &'static str {
        match self {
            StopSource::Vo => "vo",
            StopSource::Cluster => "cluster",
            StopSource::Density => "density",
            StopSource::Missed => "missed",
        }
    }
}

/// One row of the stops output (SPEC §3).
#[derive(Clone, Debug, PartialEq)]
pub struct StopRecord {
    /// 0-based position in the plan.
    pub index: usize,
    /// Planned position (mm).
    pub plan_mm: P2,
    /// The estimate s'_i, if any.
    pub est_mm: Option<P2>,
    /// How the estimate was obtained.
    pub source: StopSource,
    /// Start of the detector instance (s), if one started.
    pub t_start_s: Option<f64>,
    /// End of the detector instance (s), if one started.
    pub t_end_s: Option<f64>,
    /// Whether a correction was applied at this stop.
    pub corrected: bool,
    /// Cumulative correction after this stop (mm).
    pub w_mm: P2,
    /// |L| when the instance ended.
    pub n_points: usize,
    /// Whether K2 (or the |L| cap) ended the instance.
    pub k2_reached: bool,
    /// Whether the divergence flag was set for this stop.
    pub diverged: bool,
}

impl StopRecord {
    /// A record with only its plan position, estimate and source, as a stops file read
    /// back carries them: no instance, no correction, no divergence.
    pub fn bare(index: usize, plan_mm: P2, est_mm: Option<P2>, source: StopSource) -> Self {
        Self {
            index,
            plan_mm,
            est_mm,
            source,
            t_start_s: None,
            t_end_s: None,
            corrected: false,
            w_mm: P2::zeros(),
            n_points: 0,
            k2_reached: false,
            diverged: false,
        }
    }
}

/// What happened, beside the estimates (SPEC §3 events).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum EventKind {
    /// A stop was resolved (found, taken from VO, or missed).
    Stop {
        /// 0-based plan index.
        index: usize,
        /// Estimate x (mm), absent when missed.
        #[serde(skip_serializing_if = "Option::is_none")]
        x_mm: Option<f64>,
        /// Estimate y (mm), absent when missed.
        #[serde(skip_serializing_if = "Option::is_none")]
        y_mm: Option<f64>,
        /// How it was obtained.
        source: StopSource,
        /// Number of filtered UWB points the instance held.
        n_points: usize,
    },
    /// A correction vector was added to w (SPEC §7.2).
    Correction {
        /// 0-based plan index.
        index: usize,
        /// The increment (mm).
        dx_mm: f64,
        /// The increment (mm).
        dy_mm: f64,
        /// Cumulative w after it (mm).
        wx_mm: f64,
        /// Cumulative w after it (mm).
        wy_mm: f64,
    },
    /// The VO should be rebooted (SPEC §7.2).
    VoRestart {
        /// 0-based plan index of the stop that asked for it.
        index: usize,
    },
    /// The output source changed (VO selected / Kalman selected).
    Mode {
        /// The new source.
        source: Source,
    },
    /// The UWB filter was (re-)initialised or restarted.
    FilterRestart {
        /// Why.
        reason: &'static str,
        /// Position it restarted at (mm).
        x_mm: f64,
        /// Position it restarted at (mm).
        y_mm: f64,
    },
    /// A VO session was aligned to the world (SPEC §7.3).
    VoAligned {
        /// The session's reset counter value.
        session: i64,
        /// Rotation θ_b (rad).
        theta_rad: f64,
        /// Translation t_b (mm).
        tx_mm: f64,
        /// Translation t_b (mm).
        ty_mm: f64,
    },
    /// The UWB delay found by `time.uwb_delay_s = "auto"`.
    DelayEstimate {
        /// Seconds subtracted from the UWB timestamps.
        uwb_delay_s: f64,
        /// Correlation of the speed profiles at that delay.
        correlation: f64,
        /// The estimate's standard error (s) from the data (beyond SPEC;
        /// `align::Delay::standard_error_s`); left out when the profiles leave nothing to
        /// measure it by.
        #[serde(skip_serializing_if = "Option::is_none")]
        standard_error_s: Option<f64>,
    },
    /// The world_from_vo found by `vo_frame = "estimate"`.
    FrameEstimate {
        /// Rotation (rad).
        theta_rad: f64,
        /// Translation (mm).
        tx_mm: f64,
        /// Translation (mm).
        ty_mm: f64,
        /// Scale.
        scale: f64,
        /// RMS residual of the fit (mm).
        rms_mm: f64,
        /// UWB–VO pairs used.
        pairs: usize,
    },
    /// Something a user should know: a missed stop, dropped data, a capped buffer.
    Warning {
        /// What happened.
        message: String,
    },
}

/// An event at a time.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Event {
    /// Timestamp (s).
    pub t_s: f64,
    /// What happened.
    #[serde(flatten)]
    pub kind: EventKind,
}

/// Where a method writes its outputs. The caller owns it and drains it as it likes, so a
/// step allocates nothing once the buffers have grown.
#[derive(Clone, Debug, Default)]
pub struct Outputs {
    /// Estimates in order.
    pub estimates: Vec<Estimate>,
    /// Events in order.
    pub events: Vec<Event>,
}

impl Outputs {
    /// Empties both buffers, keeping their capacity.
    pub fn clear(&mut self) {
        self.estimates.clear();
        self.events.clear();
    }

    /// Appends an estimate; a non-finite one becomes a warning instead (no NaN ever
    /// leaves the core, SPEC §9).
    pub fn estimate(&mut self, e: Estimate) {
        let finite = e.t_s.is_finite()
            && e.p_world_mm.iter().all(|v| v.is_finite())
            && e.mutual_err_mm.is_none_or(f64::is_finite);
        if finite {
            self.estimates.push(e);
        } else {
            self.events.push(Event {
                t_s: if e.t_s.is_finite() { e.t_s } else { 0.0 },
                kind: EventKind::Warning {
                    message: "non-finite estimate dropped".into(),
                },
            });
        }
    }

    /// Appends an event.
    pub fn event(&mut self, t_s: f64, kind: EventKind) {
        self.events.push(Event { t_s, kind });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_by_nearest_rank() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        let q = |q| quantile(&v, q);
        assert_eq!(
            (q(0.0), q(0.1), q(0.5), q(0.9), q(1.0)),
            (Some(1.0), Some(1.0), Some(3.0), Some(5.0), Some(5.0))
        );
        assert_eq!(quantile(&[2.0, 4.0], 0.5), Some(4.0));
        assert_eq!(quantile(&[], 0.5), None);
    }

    /// The sum of the distances from `y` to `points`.
    fn cost(points: &[P2], y: P2) -> f64 {
        points.iter().map(|p| (p - y).norm()).sum()
    }

    /// Points around (30, −20) mm (σ 70 mm), `bad` of them 4 m off along a diagonal.
    fn cloud(n: usize, bad: usize, seed: u64) -> Vec<P2> {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let noise = Normal::new(0.0, 70.0).expect("sd");
        (0..n)
            .map(|i| {
                let off = if i < bad { 4000.0 } else { 0.0 };
                p2(
                    30.0 + off + noise.sample(&mut rng),
                    -20.0 + off + noise.sample(&mut rng),
                )
            })
            .collect()
    }

    /// The spatial median minimises the sum of distances (no small step from it lowers
    /// it), ignores fewer than half the points however far off, and turns and moves with
    /// the points, where the coordinate-wise median does not turn.
    #[test]
    fn the_spatial_median_minimises_ignores_outliers_and_turns_with_the_frame() {
        for (n, bad, seed) in [
            (3, 1, 1),
            (5, 2, 2),
            (5, 0, 3),
            (8, 3, 4),
            (40, 19, 5),
            (600, 250, 6),
        ] {
            let pts = cloud(n, bad, seed);
            let m = spatial_median(&pts, None);
            let c = cost(&pts, m);
            for k in 0..16 {
                let a = f64::from(k) * std::f64::consts::PI / 8.0;
                let moved = m + p2(a.cos(), a.sin()) * 1e-3;
                assert!(cost(&pts, moved) >= c - 1e-9 * c, "n {n}: not a minimum");
            }
            assert!((m - p2(30.0, -20.0)).norm() < 200.0, "n {n}: {m:?}");
            let (sin, cos) = 0.65f64.sin_cos();
            let turn = |p: P2| p2(cos * p.x - sin * p.y + 5e4, sin * p.x + cos * p.y - 3e3);
            let turned: Vec<P2> = pts.iter().map(|&p| turn(p)).collect();
            let tm = spatial_median(&turned, None);
            assert!(
                (tm - turn(m)).norm() < 1e-6,
                "n {n}: {tm:?} against {:?}",
                turn(m)
            );
            // From another start, the same point.
            let warm = spatial_median(&pts, Some(m + p2(50.0, 80.0)));
            assert!((warm - m).norm() < 1e-6, "n {n}: {warm:?} against {m:?}");
        }
        // The coordinate-wise median of a turned cloud is not the turned one's (of an
        // even count, nor of an odd one whose medians along x and y are not one point).
        let mut s = vec![];
        let mut coordinate_wise = |pts: &[P2]| {
            p2(
                median(&mut s, pts.iter().map(|p| p.x)),
                median(&mut s, pts.iter().map(|p| p.y)),
            )
        };
        let (sin, cos) = 0.65f64.sin_cos();
        let turn = |p: P2| p2(cos * p.x - sin * p.y, sin * p.x + cos * p.y);
        let moved = (10..20).filter(|&seed| {
            let pts = cloud(6, 0, seed);
            let turned: Vec<P2> = pts.iter().map(|&p| turn(p)).collect();
            (coordinate_wise(&turned) - turn(coordinate_wise(&pts))).norm() > 1.0
        });
        assert!(moved.count() >= 5);
    }

    /// Newton's steps: a few on Gaussian clouds from their mean, fewer from near the
    /// median, where Weiszfeld's alone gains about a binary digit a step.
    #[test]
    fn the_spatial_median_takes_a_few_steps() {
        for (n, seed) in [(50, 7), (300, 8), (4096, 9)] {
            let pts = cloud(n, 0, seed);
            let (m, cold) = spatial_median_steps(&pts, None);
            let (_, warm) = spatial_median_steps(&pts, Some(m + p2(1.0, -1.0)));
            assert!(
                cold <= 8 && warm <= 6,
                "n {n}: {cold} steps cold, {warm} warm"
            );
        }
    }

    proptest::proptest! {
        /// Any set, repeated points and lines included: a finite point whose sum of
        /// distances is no larger than at the mean or at any of the points.
        #[test]
        fn the_spatial_median_is_no_worse_than_any_point(
            raw in proptest::collection::vec((-2000i32..2000, -2000i32..2000, 0u8..4), 1..40),
            scale in 0.001f64..1e6,
        ) {
            // Coordinates on a grid, so that repeats and lines come up.
            let pts: Vec<P2> = raw
                .iter()
                .flat_map(|&(x, y, k)| {
                    std::iter::repeat_n(p2(f64::from(x), f64::from(y / 100 * 100)) * scale, 1 + usize::from(k / 3))
                })
                .collect();
            let m = spatial_median(&pts, None);
            proptest::prop_assert!(m.iter().all(|c| c.is_finite()), "{m:?}");
            let c = cost(&pts, m);
            let mean = pts.iter().fold(P2::zeros(), |s, p| s + p) / pts.len() as f64;
            for q in pts.iter().copied().chain([mean]) {
                proptest::prop_assert!(c <= cost(&pts, q) * (1.0 + 1e-9), "{c} against {}", cost(&pts, q));
            }
        }
    }

    /// The special sets: one point, two (the midpoint), a point that is the median (the
    /// middle of three on a line; a point repeated by half the set), all the same, and an
    /// estimate landing on a point (Vardi and Zhang's step).
    #[test]
    fn the_spatial_median_of_special_sets() {
        let a = p2(1.0, 2.0);
        assert_eq!(spatial_median(&[a], None), a);
        assert_eq!(spatial_median(&[a, p2(3.0, 6.0)], None), p2(2.0, 4.0));
        let line = [p2(0.0, 0.0), p2(10.0, 0.0), p2(1.0, 0.0)];
        assert_eq!(spatial_median(&line, None), p2(1.0, 0.0));
        let heavy = [a, a, a, p2(100.0, 0.0), p2(0.0, 100.0), p2(-50.0, -70.0)];
        assert_eq!(spatial_median(&heavy, None), a);
        assert_eq!(spatial_median(&[a; 20], None), a);
        // 20 points (past the vertex test) whose mean is one of them, not the median.
        let mut pts: Vec<P2> = (0..19).map(|i| p2(f64::from(i) * 10.0, 0.0)).collect();
        pts.push(p2(90.0, 2000.0));
        let mean = pts.iter().fold(P2::zeros(), |s, p| s + p) / 20.0;
        pts.push(mean);
        let m = spatial_median(&pts, Some(mean));
        let c = cost(&pts, m);
        for d in [p2(1e-3, 0.0), p2(-1e-3, 0.0), p2(0.0, 1e-3), p2(0.0, -1e-3)] {
            assert!(cost(&pts, m + d) >= c - 1e-9 * c, "{m:?}");
        }
        assert!(m.iter().all(|c| c.is_finite()));
    }
}
