//! Deriving the six-vector `(x, y, v, ψ, ω, a)` from positions alone (SPEC §5).
//!
//! The paper says "all measurements u_k are calculated from positioning data" without
//! saying how. Naive finite differences of 27 Hz UWB give metres per second of speed
//! noise, so each sample gets a causal least-squares velocity over the last W seconds,
//! a static test against the fit's own uncertainty, and slopes of the speed and course
//! histories for a and ω.

use std::collections::VecDeque;

use crate::config::{DeriveConfig, OmegaMeas};
use crate::ekf::{Mask, State, IA, IOMEGA, IPSI, IV, IX, IY, MASK_XY};

/// Hard cap on the samples a window keeps, whatever the rate (bounded memory).
pub const MAX_WINDOW: usize = 4096;

/// Fewest samples of a full fit (SPEC §5: with fewer than 4, x and y only).
const MIN_FIT: usize = 4;

/// A filled window's fit of fewer fixes than this is counted ([`RateRules::few`]): on the
/// simulated testbed with a 10 Hz UWB, whose 0.5 s windows hold 5 or 6, a 0.7 s window's 7
/// or 8 gave stops 10 mm closer to the truth (README, "The window of a sparse UWB's
/// fits"), so that `fuse` and `inspect` can name the `tune` command that scores it.
pub const FEW_FIT: usize = 8;

/// What a §5 window needs for a full fit besides SPEC's 4 samples: the rate rules beyond
/// SPEC (`time.rate_adaptive`; ARCHITECTURE.md, "Sensor rates"). SPEC's windows were written
/// for its 27 Hz, where 4 samples span 0.11 s and a window of W = 0.5 s holds 13.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitLimits {
    /// A window whose samples span less than this (s) measures x, y only. SPEC's 4
    /// samples span only 12 ms at 250 Hz, where the first fit after a gap or a restart
    /// measured a speed of 4 m/s from the fixes' noise on a real static log, with σ_v from
    /// 2 residual degrees of freedom too small for the static test, and the filter, whose R
    /// trusts a measured speed to 0.1 mm/s, jumped 1 m.
    pub min_span_s: f64,
    /// Once the window has been filling for W since it was last empty, a full fit needs
    /// this many samples (at least SPEC's 4). At 27 Hz a fit of 4 only happens while the
    /// window refills after a restart; a sensor below 8 Hz never puts more than 4 in it, so
    /// every fit would be a minimal one, whose σ_v is too uncertain for the static test and
    /// whose speed R takes as exact. On the real labyrinth log (7.8 Hz) and in the simulator
    /// at 7 Hz such fits made the filter worse than none.
    pub steady_min: usize,
}

impl FitLimits {
    /// SPEC §5's rule alone: 4 samples at any rate.
    pub const SPEC: Self = Self {
        min_span_s: 0.0,
        steady_min: MIN_FIT,
    };

    /// The sampling rates (Hz) past which these limits take a fit SPEC's rule would make,
    /// for a window of `window_s`: below the first, a filled window holds fewer than
    /// `steady_min` samples; above the second, SPEC's 4 samples span less than
    /// `min_span_s`. `None` for a limit that is SPEC's.
    pub fn rates_hz(&self, window_s: f64) -> (Option<f64>, Option<f64>) {
        (
            (self.steady_min > MIN_FIT).then(|| (self.steady_min - 1) as f64 / window_s),
            (self.min_span_s > 0.0).then(|| (MIN_FIT - 1) as f64 / self.min_span_s),
        )
    }
}

/// How often the rate rules beyond SPEC (`time.rate_adaptive`) measured a sample's x, y
/// only where SPEC's rule would have fitted its window, so that a caller can say so.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RateRules {
    /// Samples of a filled window holding fewer than [`FitLimits::steady_min`]: a sensor
    /// too sparse for a fit.
    pub sparse: u64,
    /// Samples whose window spanned less than [`FitLimits::min_span_s`]: a sensor too
    /// dense for SPEC's 4 samples.
    pub dense: u64,
    /// Samples fitted from a filled window of fewer than [`FEW_FIT`] fixes (counted only:
    /// the fit is SPEC's).
    pub few: u64,
    /// Samples derived, fitted or not.
    pub fixes: u64,
}

impl std::ops::Add for RateRules {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self {
            sparse: self.sparse + o.sparse,
            dense: self.dense + o.dense,
            few: self.few + o.few,
            fixes: self.fixes + o.fixes,
        }
    }
}

/// The measurement derived for one position sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Derived {
    /// The measurement vector.
    pub u: State,
    /// Which components are measured.
    pub mask: Mask,
    /// Whether the static test flagged the sample.
    pub is_static: bool,
}

impl Derived {
    /// The measured course, when the sample measures one.
    pub fn psi(&self) -> Option<f64> {
        self.mask[IPSI].then_some(self.u[IPSI])
    }
}

/// The causal measurement deriver of SPEC §5 for one position stream.
#[derive(Clone, Debug)]
pub struct Deriver {
    cfg: DeriveConfig,
    limits: FitLimits,
    /// Time of the first sample since the window was last empty (cleared, or emptied by a
    /// gap longer than W).
    filling_since: Option<f64>,
    rules: RateRules,
    /// Precise positions ([`Deriver::set_precise`]): no fit is counted in `rules.few`.
    precise: bool,
    window: VecDeque<(f64, f64, f64)>,
    v_hist: VecDeque<(f64, f64)>,
    psi_hist: VecDeque<(f64, f64)>,
}

impl Deriver {
    /// A deriver with empty window and histories.
    pub fn new(cfg: DeriveConfig) -> Self {
        Self {
            cfg,
            limits: FitLimits::SPEC,
            filling_since: None,
            rules: RateRules::default(),
            precise: false,
            window: VecDeque::new(),
            v_hist: VecDeque::new(),
            psi_hist: VecDeque::new(),
        }
    }

    /// Sets what a full fit needs besides SPEC's 4 samples (SPEC's rule alone by default).
    pub fn set_limits(&mut self, limits: FitLimits) {
        self.limits = FitLimits {
            steady_min: limits.steady_min.max(MIN_FIT),
            ..limits
        };
    }

    /// Marks the positions as precise (the VO channel of `fusion-direct`): SPEC's rule
    /// alone ([`FitLimits::SPEC`]), and its samples are not counted in [`RateRules::few`]
    /// and `fixes`, which are about a UWB's.
    pub fn set_precise(&mut self) {
        self.set_limits(FitLimits::SPEC);
        self.precise = true;
    }

    /// What the rate rules did so far (kept across [`Deriver::clear`]).
    pub fn rate_rules(&self) -> RateRules {
        self.rules
    }

    /// Clears the window and the histories (a filter re-initialisation, SPEC §5).
    pub fn clear(&mut self) {
        self.filling_since = None;
        self.window.clear();
        self.v_hist.clear();
        self.psi_hist.clear();
    }

    /// Derives the measurement for the position `(x, y)` (mm) at `t` (s).
    pub fn push(&mut self, t: f64, x: f64, y: f64) -> Derived {
        if !self.precise {
            self.rules.fixes += 1;
        }
        let w = self.cfg.window_s;
        let horizon = t - w - 1e-9;
        trim(&mut self.window, horizon, |e| e.0);
        trim(&mut self.v_hist, horizon, |e| e.0);
        trim(&mut self.psi_hist, horizon, |e| e.0);
        if self.window.len() == MAX_WINDOW {
            self.window.pop_front();
        }
        if self.window.is_empty() {
            // A gap longer than W empties the window as a restart does: it refills anew.
            self.filling_since = None;
        }
        self.window.push_back((t, x, y));
        let filling_since = *self.filling_since.get_or_insert(t);

        let mut u = State::zeros();
        u[IX] = x;
        u[IY] = y;
        let xy_only = Derived {
            u,
            mask: MASK_XY,
            is_static: false,
        };
        let n = self.window.len();
        if n < MIN_FIT {
            return xy_only;
        }
        if n < self.limits.steady_min && t - filling_since >= w {
            self.rules.sparse += 1;
            return xy_only;
        }
        if self
            .window
            .front()
            .is_some_and(|w| t - w.0 < self.limits.min_span_s)
        {
            self.rules.dense += 1;
            return xy_only;
        }
        // Least squares of (x_j − x_n, y_j − y_n) against τ_j = t_j − t_n, over the window
        // as one slice (the ring buffer is rotated into place when it wraps).
        let window: &[(f64, f64, f64)] = self.window.make_contiguous();
        let nf = n as f64;
        let (mut st, mut sx, mut sy) = (0.0, 0.0, 0.0);
        for &(tj, xj, yj) in window {
            st += tj - t;
            sx += xj - x;
            sy += yj - y;
        }
        let (mt, mx, my) = (st / nf, sx / nf, sy / nf);
        let (mut stt, mut stx, mut sty) = (0.0, 0.0, 0.0);
        for &(tj, xj, yj) in window {
            let dt = tj - t - mt;
            stt += dt * dt;
            stx += dt * (xj - x - mx);
            sty += dt * (yj - y - my);
        }
        if stt <= 1e-12 {
            return xy_only;
        }
        if !self.precise && n < FEW_FIT && t - filling_since >= w {
            self.rules.few += 1;
        }
        let (vx, vy) = (stx / stt, sty / stt);
        let mut rss = 0.0;
        for &(tj, xj, yj) in window {
            let dt = tj - t - mt;
            let rx = xj - x - mx - vx * dt;
            let ry = yj - y - my - vy * dt;
            rss += rx * rx + ry * ry;
        }
        let s2 = rss / (2.0 * (nf - 2.0));
        let sigma_v = (s2 / stt).sqrt();
        let speed = vx.hypot(vy);
        let is_static = speed <= self.cfg.v_min_mm_s.max(self.cfg.k_sig * sigma_v);

        let mut mask = [true; 6];
        if is_static {
            self.v_hist.push_back((t, 0.0));
            self.psi_hist.clear();
            mask[IPSI] = false;
            u[IV] = 0.0;
            u[IOMEGA] = 0.0;
            u[IA] = 0.0;
        } else {
            let psi = vy.atan2(vx);
            let psi_unwrapped = match self.psi_hist.back() {
                Some(&(_, prev)) => prev + crate::ekf::wrap_angle(psi - prev),
                None => psi,
            };
            self.v_hist.push_back((t, speed));
            self.psi_hist.push_back((t, psi_unwrapped));
            u[IV] = speed;
            u[IPSI] = psi;
            u[IOMEGA] = match self.cfg.omega_meas {
                OmegaMeas::Zero => 0.0,
                OmegaMeas::Slope => slope(self.psi_hist.make_contiguous())
                    .clamp(-self.cfg.omega_clip_rad_s, self.cfg.omega_clip_rad_s),
            };
            u[IA] = slope(self.v_hist.make_contiguous())
                .clamp(-self.cfg.a_clip_mm_s2, self.cfg.a_clip_mm_s2);
        }
        Derived { u, mask, is_static }
    }
}

fn trim<T>(q: &mut VecDeque<T>, horizon: f64, t: impl Fn(&T) -> f64) {
    while q.front().is_some_and(|e| t(e) < horizon) {
        q.pop_front();
    }
}

/// Least-squares slope of `(t, value)` pairs; 0 with fewer than 3 or no time spread.
fn slope(h: &[(f64, f64)]) -> f64 {
    let n = h.len();
    if n < 3 {
        return 0.0;
    }
    let t0 = h[n - 1].0;
    let nf = n as f64;
    let (mut st, mut sv) = (0.0, 0.0);
    for &(t, v) in h {
        st += t - t0;
        sv += v;
    }
    let (mt, mv) = (st / nf, sv / nf);
    let (mut stt, mut stv) = (0.0, 0.0);
    for &(t, v) in h {
        let dt = t - t0 - mt;
        stt += dt * dt;
        stv += dt * (v - mv);
    }
    if stt <= 1e-12 {
        0.0
    } else {
        stv / stt
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn fewer_than_four_samples_measure_position_only() {
        let mut d = Deriver::new(DeriveConfig::default());
        for k in 0..3 {
            let m = d.push(k as f64 / 27.0, 10.0 * k as f64, 0.0);
            assert_eq!(m.mask, MASK_XY);
        }
        assert_eq!(d.push(3.0 / 27.0, 30.0, 0.0).mask, [true; 6]);
    }

    #[test]
    fn straight_constant_speed_is_measured_exactly() {
        let mut d = Deriver::new(DeriveConfig::default());
        let mut last = None;
        for k in 0..30 {
            let t = k as f64 / 27.0;
            last = Some(d.push(t, 300.0 * t, 400.0 * t));
        }
        let m = last.expect("pushed");
        assert!(!m.is_static);
        assert_relative_eq!(m.u[IV], 500.0, epsilon = 1e-6);
        assert_relative_eq!(m.u[IPSI], (400.0f64).atan2(300.0), epsilon = 1e-9);
        assert_relative_eq!(m.u[IA], 0.0, epsilon = 1e-6);
        assert_eq!(m.u[IOMEGA], 0.0);
    }

    #[test]
    fn hover_is_static() {
        let mut d = Deriver::new(DeriveConfig::default());
        let mut m = None;
        for k in 0..30 {
            let wobble = if k % 2 == 0 { 3.0 } else { -3.0 };
            m = Some(d.push(k as f64 / 27.0, 1000.0 + wobble, 500.0 - wobble));
        }
        let m = m.expect("pushed");
        assert!(m.is_static);
        assert!(!m.mask[IPSI]);
        assert_eq!(m.u[IV], 0.0);
    }

    #[test]
    fn acceleration_is_the_slope_of_speed() {
        let mut d = Deriver::new(DeriveConfig::default());
        let mut m = None;
        for k in 0..150 {
            let t = k as f64 / 100.0;
            m = Some(d.push(t, 100.0 * t + 200.0 * t * t, 0.0));
        }
        // v(t) = 100 + 400 t: once the window is full the LS speed lags by W/2 but its slope
        // is still 400 mm/s².
        assert_relative_eq!(m.expect("pushed").u[IA], 400.0, epsilon = 1.0);
    }

    #[test]
    fn equal_timestamps_measure_position_only() {
        let mut d = Deriver::new(DeriveConfig::default());
        for _ in 0..10 {
            assert_eq!(d.push(1.0, 0.0, 0.0).mask, MASK_XY);
        }
    }

    #[test]
    fn omega_slope_option() {
        let cfg = DeriveConfig {
            omega_meas: OmegaMeas::Slope,
            ..DeriveConfig::default()
        };
        let mut d = Deriver::new(cfg);
        let mut m = None;
        let (r, om) = (1000.0, 0.4);
        for k in 0..60 {
            let t = k as f64 / 50.0;
            m = Some(d.push(t, r * (om * t).cos(), r * (om * t).sin()));
        }
        assert_relative_eq!(m.expect("pushed").u[IOMEGA], om, epsilon = 0.02);
    }

    #[test]
    fn a_minimum_span_waits_for_time_not_for_four_samples() {
        // 250 Hz after a restart: SPEC's 4 samples span 12 ms; a 56 ms minimum span (1.5
        // nominal 27 Hz steps) holds the full fit back until the 15th sample, while at
        // 27 Hz it changes nothing.
        let span = 1.5 / 27.0;
        let first_fit = |hz: f64, min_span: f64| {
            let mut d = Deriver::new(DeriveConfig::default());
            d.set_limits(FitLimits {
                min_span_s: min_span,
                ..FitLimits::SPEC
            });
            let k = (0..40)
                .position(|k| {
                    let t = k as f64 / hz;
                    d.push(t, 100.0 * t, 0.0).mask != MASK_XY
                })
                .expect("a full fit");
            (k, d.rate_rules().dense)
        };
        assert_eq!(first_fit(250.0, 0.0), (3, 0));
        // The 4th to the 14th sample are held back, and counted.
        assert_eq!(first_fit(250.0, span), (14, 11));
        assert_eq!(first_fit(27.0, 0.0), (3, 0));
        assert_eq!(first_fit(27.0, span), (3, 0));
    }

    /// The rates [`FitLimits::rates_hz`] names are where the rules start to hold fits
    /// back: a tenth past them they do, a tenth short of them they do not.
    #[test]
    fn the_rates_named_are_where_the_rules_start_to_hold_fits_back() {
        let limits = FitLimits {
            min_span_s: 1.5 / 27.0,
            steady_min: 5,
        };
        let (sparse, dense) = limits.rates_hz(0.5);
        let (sparse, dense) = (sparse.expect("sparse"), dense.expect("dense"));
        assert_relative_eq!(sparse, 8.0);
        assert_relative_eq!(dense, 54.0, epsilon = 1e-9);
        assert_eq!(FitLimits::SPEC.rates_hz(0.5), (None, None));
        let rules = |hz: f64| {
            let mut d = Deriver::new(DeriveConfig::default());
            d.set_limits(limits);
            for k in 0..60 {
                let t = k as f64 / hz;
                d.push(t, 200.0 * t, 0.0);
            }
            d.rate_rules()
        };
        assert!(rules(0.9 * sparse).sparse > 0);
        assert_eq!(rules(1.1 * sparse).sparse, 0);
        assert!(rules(1.1 * dense).dense > 0);
        assert_eq!(rules(0.9 * dense).dense, 0);
    }

    /// Fits of a filled window of fewer than [`FEW_FIT`] fixes are counted, and nothing
    /// else changes: at 10 Hz every fit once the window has filled (6 fixes a window), at
    /// 27 Hz none (14), and none of precise positions.
    #[test]
    fn the_fits_of_few_fixes_are_counted_once_the_window_has_filled() {
        let rules = |hz: f64, precise: bool| {
            let mut d = Deriver::new(DeriveConfig::default());
            d.set_limits(FitLimits {
                steady_min: 5,
                ..FitLimits::SPEC
            });
            if precise {
                d.set_precise();
            }
            let fits = (0..60)
                .filter(|&k| {
                    let t = k as f64 / hz;
                    d.push(t, 200.0 * t + if k % 2 == 0 { 5.0 } else { -5.0 }, 0.0)
                        .mask
                        != MASK_XY
                })
                .count();
            (fits as u64, d.rate_rules())
        };
        let (fits, r) = rules(10.0, false);
        assert_eq!((r.fixes, fits), (60, 57));
        // Fixes 5 (t = 0.5 s) onwards hold 6: the window has filled.
        assert_eq!(r.few, 55);
        let (fits, r) = rules(27.0, false);
        assert_eq!((r.fixes, fits, r.few), (60, 57, 0));
        let (_, r) = rules(10.0, true);
        assert_eq!((r.fixes, r.few), (0, 0));
    }

    #[test]
    fn a_sparse_sensor_s_minimal_fits_measure_position_only_once_the_window_is_full() {
        // Which of 30 fixes get a full fit, at `hz`, with SPEC's rule (4) or 5 once the
        // window has been filling for W = 0.5 s.
        let fits = |hz: f64, steady_min: usize| -> Vec<usize> {
            let mut d = Deriver::new(DeriveConfig::default());
            d.set_limits(FitLimits {
                steady_min,
                ..FitLimits::SPEC
            });
            (0..30)
                .filter(|&k| {
                    let t = k as f64 / hz;
                    d.push(t, 200.0 * t, 0.0).mask != MASK_XY
                })
                .collect()
        };
        // 7 Hz: the window holds 4 fixes at most (3.5 intervals). SPEC fits every one from
        // the 4th; the rule keeps the one fit while the window first fills (0.43 s after the
        // first fix), then measures x, y only.
        assert_eq!(fits(7.0, 4), (3..30).collect::<Vec<_>>());
        assert_eq!(fits(7.0, 5), vec![3]);
        // A restart clears the window, and its refill fits again. The fixes held back are
        // counted, across the restart.
        let sparse = FitLimits {
            steady_min: 5,
            ..FitLimits::SPEC
        };
        let mut d = Deriver::new(DeriveConfig::default());
        d.set_limits(sparse);
        for k in 0..10 {
            d.push(k as f64 / 7.0, 0.0, 0.0);
        }
        assert_eq!(
            d.rate_rules(),
            RateRules {
                sparse: 6,
                dense: 0,
                few: 0,
                fixes: 10
            }
        );
        d.clear();
        let refill: Vec<bool> = (10..14)
            .map(|k| d.push(k as f64 / 7.0, 0.0, 0.0).mask != MASK_XY)
            .collect();
        assert_eq!(refill, [false, false, false, true]);
        assert_eq!(d.rate_rules().sparse, 6);
        // So does a gap longer than W, without a restart: 27 Hz after 0.8 s without fixes.
        let mut d = Deriver::new(DeriveConfig::default());
        d.set_limits(sparse);
        let after_gap: Vec<bool> = (0..30)
            .map(|k| {
                let t = k as f64 / 27.0 + if k >= 20 { 0.8 } else { 0.0 };
                d.push(t, 0.0, 0.0).mask != MASK_XY
            })
            .collect();
        assert_eq!(after_gap[20..24], [false, false, false, true]);
        assert_eq!(d.rate_rules().sparse, 0);
        // 27 Hz: 13 fixes a window; nothing changes.
        assert_eq!(fits(27.0, 5), fits(27.0, 4));
        // SPEC's 4 is the floor.
        d.set_limits(FitLimits {
            steady_min: 2,
            ..FitLimits::SPEC
        });
        assert_eq!(d.limits, FitLimits::SPEC);
    }
}
