//! A position tracker: the CTRA EKF of component A fed through the measurement deriver,
//! with initialisation, gap re-initialisation and restarts (SPEC §4–§5).
//!
//! One tracker may have several input channels, each with its own deriver, updating the
//! same state: `fusion-direct` feeds UWB and VO into one tracker (SPEC §8).

use std::collections::VecDeque;

use crate::config::Config;
use crate::derive::{Deriver, FitLimits, RateRules};
use crate::ekf::{Ctra, Noise, State, IPSI, IX, IY};
use crate::types::{median, p2, spatial_median, P2};

/// Why the tracker (re-)initialised.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Init {
    /// First sample.
    First,
    /// The input was silent longer than the gap threshold.
    Gap,
    /// The update failed numerically; restarted at the measurement.
    Numerical,
    /// Restarted at a stop estimate (SPEC §4, §7.2).
    Stop,
}

impl Init {
    /// The reason written in events.
    pub fn reason(self) -> &'static str {
        match self {
            Init::First => "first sample",
            Init::Gap => "input gap",
            Init::Numerical => "numerical failure",
            Init::Stop => "stop",
        }
    }
}

/// How much larger the filter's x–y innovations run than its P and R predict (beyond
/// SPEC; `mavlink.uwb_var = "consistent"`). Only the innovations of the tracker's first
/// channel count, the UWB's wherever there are two (`fusion-direct`): the UWB is the
/// absolute sensor, "good on average" (SPEC §1), so its innovations measure the
/// estimate's error, where a VO whose error accumulates pulls the filter with it and its
/// own innovations stay small. Before each update the innovation of x and y,
/// r = (x, y) − (x⁻, y⁻), has the covariance S = P⁻_xy + R_xy if P and R are right, and
/// its normalised square rᵀ S⁻¹ r (NIS) then averages 2. The ratio is an exponentially
/// weighted mean of NIS / 2 over about [`Consistency::TAU_S`] of data time, so it follows
/// the data at any rate. SPEC §4's R (25 mm² on x and y) beside a Pozyx whose fixes
/// scatter by 70 mm reads hundreds: P, which the MAVLink covariance carries, then claims
/// millimetres for an error of centimetres.
///
/// P times the ratio is the error of a filter that only averages its fixes. SPEC's Q and
/// R (a steady gain of about 0.05) also make it lag: through an arrival or a departure
/// the estimate trails the drone by centimetres, an error no scaling of P holds, and one
/// the innovations show, since each measures the fix against the prediction: while the
/// filter lags, they share its sign. [`Consistency::lag_var`] reads it from their mean
/// over the last few fixes. (What neither sees is the UWB's own bias, common to the fix
/// and the estimate.)
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Consistency {
    mean_half_nis: f64,
    first_t: Option<f64>,
    last_t: f64,
    /// Exponentially weighted mean of the innovation, by [`Consistency::LAG_WEIGHT`].
    lag: P2,
    /// Its variance factor for white innovations (Σ of the squared weights).
    lag_f: f64,
    /// Exponentially weighted mean of the innovation's squared norm over `TAU_S`.
    mean_r2: f64,
}

impl Consistency {
    /// Time constant (s, data time) of the mean.
    pub const TAU_S: f64 = 10.0;
    /// Weight of each update in the mean innovation that reads the filter's lag: the
    /// shortest mean whose own scatter, for white innovations, is a quarter of theirs in
    /// standard deviation (a weight w gives w / (2 − w) of their variance: 1/16), about
    /// the last eight fixes at any rate.
    pub const LAG_WEIGHT: f64 = 2.0 / 17.0;

    /// Takes one update's innovation `r` (mm) with the filter's prior x–y covariance plus
    /// R (`s`: xx, xy, yy; mm²), at time `t` (s). A singular `s` is skipped.
    pub fn push(&mut self, t: f64, r: P2, (sxx, sxy, syy): (f64, f64, f64)) {
        let det = sxx * syy - sxy * sxy;
        if !(det > 0.0 && det.is_finite()) {
            return;
        }
        let nis = (r.x * r.x * syy - 2.0 * r.x * r.y * sxy + r.y * r.y * sxx) / det;
        if !nis.is_finite() {
            return;
        }
        let (w, wl) = match self.first_t {
            None => {
                self.first_t = Some(t);
                (1.0, 1.0)
            }
            Some(_) => (
                1.0 - (-(t - self.last_t).max(0.0) / Self::TAU_S).exp(),
                Self::LAG_WEIGHT,
            ),
        };
        self.mean_half_nis += w * (0.5 * nis - self.mean_half_nis);
        self.mean_r2 += w * (r.norm_squared() - self.mean_r2);
        self.lag += (r - self.lag) * wl;
        self.lag_f = (1.0 - wl) * (1.0 - wl) * self.lag_f + wl * wl;
        self.last_t = t;
    }

    /// The ratio: about 1 for a filter whose P and R fit its data, above it when the
    /// innovations run larger; `None` before a first update.
    pub fn ratio(&self) -> Option<f64> {
        self.first_t.map(|_| self.mean_half_nis)
    }

    /// The squared lag of the filter per axis (mm²): the squared mean innovation over
    /// about the last eight fixes ([`Consistency::LAG_WEIGHT`]), less what white
    /// innovations of the mean square of the last [`Consistency::TAU_S`] would give it
    /// (never below 0).
    pub fn lag_var(&self) -> f64 {
        (0.5 * (self.lag.norm_squared() - self.lag_f * self.mean_r2)).max(0.0)
    }

    /// Data time (s) the ratio has been taken over.
    pub fn span_s(&self) -> f64 {
        self.first_t.map_or(0.0, |t0| self.last_t - t0)
    }
}

/// A fix the gate refused (`ekf.gate_k`): its distance from the fixes before it and the
/// limit it exceeded (mm).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gated {
    /// Distance of the fix from the median of the fixes just before it.
    pub distance_mm: f64,
    /// `gate_k` times the window's median of that distance (at least α).
    pub limit_mm: f64,
}

/// Beyond SPEC, `ekf.gate_k`: a gross fix (a multipath spike, a logger glitch) is far from
/// the fixes around it. Its distance from the spatial median of the
/// [`GATE_NEIGHBOURS`] fixes before it is compared with `k` times the median of that same
/// distance over the last `window_s`, so the scale is the data's own: the UWB's scatter
/// at a hover, scatter plus motion along a segment. Not SPEC's R (σ = 5 mm for the
/// paper's UWB, whose fixes scatter by ~70 mm, so a χ² gate on R would refuse nearly every
/// fix), and not the filter's prediction, which lags at every turn and arrival: a gate on
/// the innovation refused the good fixes of a real robot's turns and made its track worse
/// (ARCHITECTURE.md, "What the reproduction found", item 9). Every fix enters both
/// windows, refused or not, so a shift that lasts (the drone did move) becomes the median
/// within three fixes, while a spike of one or two fixes does not. The floor of the limit
/// is α, SPEC §6's intra-cluster distance (quantised fixes at a standstill are not gross).
#[derive(Clone, Debug)]
struct Gate {
    k: f64,
    window_s: f64,
    floor_mm: f64,
    /// The last [`GATE_NEIGHBOURS`] fixes.
    before: VecDeque<P2>,
    /// (time, distance from the fixes before) over the window.
    recent: VecDeque<(f64, f64)>,
    scratch: Vec<f64>,
}

/// The fixes before a fix whose median it is compared with.
pub const GATE_NEIGHBOURS: usize = 5;
/// Distances the gate's window needs before it refuses a fix.
const GATE_MIN_FIXES: usize = 5;

impl Gate {
    /// At `k` times the median distance, the rest as `cfg` has it.
    fn new(k: f64, cfg: &Config) -> Self {
        Self {
            k,
            window_s: cfg.ekf.gate_window_s,
            floor_mm: cfg.detector.alpha_mm,
            before: VecDeque::new(),
            recent: VecDeque::new(),
            scratch: Vec::new(),
        }
    }

    fn clear(&mut self) {
        self.before.clear();
        self.recent.clear();
    }

    /// Whether the fix `p` at `t` is gross; it enters the windows either way.
    fn check(&mut self, t: f64, p: P2) -> Option<Gated> {
        let mut gated = None;
        if self.before.len() == GATE_NEIGHBOURS {
            let centre = spatial_median(self.before.make_contiguous(), None);
            let d = (p - centre).norm();
            while self
                .recent
                .front()
                .is_some_and(|&(tf, _)| tf < t - self.window_s)
            {
                self.recent.pop_front();
            }
            if self.recent.len() >= crate::derive::MAX_WINDOW {
                self.recent.pop_front();
            }
            if self.recent.len() >= GATE_MIN_FIXES {
                let scale = median(&mut self.scratch, self.recent.iter().map(|e| e.1));
                let limit_mm = (self.k * scale).max(self.floor_mm);
                if d > limit_mm {
                    gated = Some(Gated {
                        distance_mm: d,
                        limit_mm,
                    });
                }
            }
            self.recent.push_back((t, d));
            self.before.pop_front();
        }
        self.before.push_back(p);
        gated
    }
}

/// The `ekf.gate_k` that [`gross_fixes`] reads a log with while the gate is off: the value
/// of `examples/gate.toml`.
pub const GATE_PROBE_K: f64 = 5.0;

/// How many fixes of a whole UWB log (in time order) the gate with `ekf.gate_k = k` would
/// leave out (beyond SPEC; `scfuse inspect`, README "Gross fixes"), its windows cleared at
/// each gap longer than `ekf.gap_s`, where the filter restarts.
pub fn gross_fixes(uwb: &[crate::UwbSample], cfg: &Config, k: f64) -> usize {
    let mut gate = Gate::new(k, cfg);
    let mut before = f64::NEG_INFINITY;
    uwb.iter()
        .filter(|u| {
            if u.t_s - before > cfg.ekf.gap_s {
                gate.clear();
            }
            before = u.t_s;
            gate.check(u.t_s, u.p_world_mm).is_some()
        })
        .count()
}

/// What a §5 fit of UWB fixes needs besides SPEC's 4 ([`FitLimits`]): with
/// `time.rate_adaptive`, fixes spanning 1.5 nominal Pozyx steps (`ekf.t0_s`, half of what
/// SPEC's 4 span at its 27 Hz, so that above that rate the fit waits for the time SPEC's
/// rule meant), and 5 of them once the window has been filling for W (a window holds 13 at
/// 27 Hz). Nothing changes at SPEC's rate; SPEC's rule alone without.
pub fn uwb_fit_limits(cfg: &Config) -> FitLimits {
    if cfg.time.rate_adaptive {
        FitLimits {
            min_span_s: 1.5 * cfg.ekf.t0_s,
            steady_min: 5,
        }
    } else {
        FitLimits::SPEC
    }
}

/// The CTRA tracker of SPEC §4 with `N` measurement channels.
#[derive(Clone, Debug)]
pub struct Tracker<const N: usize> {
    ekf: Option<Ctra>,
    derivers: [Deriver; N],
    cfg_model: crate::config::MotionModel,
    init_course: crate::config::InitCourse,
    noise: Noise,
    gap_s: f64,
    /// Per channel, with `ekf.gate_k` > 0.
    gates: Option<[Gate; N]>,
    gated: Option<Gated>,
    /// The innovations' consistency with P and R, once asked for
    /// ([`Tracker::track_consistency`], or `mavlink.uwb_var = "consistent"`).
    consistency: Option<Consistency>,
    /// [`Tracker::position_var`] scales P by the consistency ratio
    /// (`mavlink.uwb_var = "consistent"`).
    consistent_var: bool,
    /// What it scales P by: the ratio where that is above 1 with `consistent_var`, else
    /// 1 (a product that leaves P's bits as they are).
    var_scale: f64,
    /// What it then adds: the filter's squared lag with `consistent_var`
    /// ([`Consistency::lag_var`]), else 0.
    var_lag: f64,
}

impl<const N: usize> Tracker<N> {
    /// A tracker that initialises on its first sample.
    pub fn new(cfg: &Config) -> Self {
        let consistent_var = cfg.mavlink.uwb_var == crate::config::UwbVar::Consistent;
        Self {
            ekf: None,
            derivers: std::array::from_fn(|_| {
                let mut d = Deriver::new(cfg.derive.clone());
                d.set_limits(uwb_fit_limits(cfg));
                d
            }),
            cfg_model: cfg.ekf.model,
            init_course: cfg.ekf.init_course,
            noise: Noise::from_config(&cfg.ekf),
            gap_s: cfg.ekf.gap_s,
            gates: (cfg.ekf.gate_k > 0.0)
                .then(|| std::array::from_fn(|_| Gate::new(cfg.ekf.gate_k, cfg))),
            gated: None,
            consistent_var,
            var_scale: 1.0,
            var_lag: 0.0,
            consistency: consistent_var.then(Consistency::default),
        }
    }

    /// Estimates, from here on, how consistent the filter's innovations are with its P and
    /// R ([`Consistency`]; beyond SPEC, for `stream` to say when the covariance it sends
    /// understates the error). The estimates are unchanged.
    pub fn track_consistency(&mut self) {
        self.consistency.get_or_insert_with(Consistency::default);
    }

    /// The innovations' consistency with P and R ([`Consistency::ratio`]), once tracked
    /// and updated at least once.
    pub fn consistency(&self) -> Option<&Consistency> {
        self.consistency.as_ref().filter(|c| c.ratio().is_some())
    }

    /// Channel `ch` carries precise positions (the VO of `fusion-direct`): its §5 fits
    /// follow SPEC's rule alone, not [`uwb_fit_limits`].
    pub fn precise_channel(mut self, ch: usize) -> Self {
        if let Some(d) = self.derivers.get_mut(ch) {
            d.set_precise();
        }
        self
    }

    /// What the rate rules beyond SPEC did, over every channel.
    pub fn rate_rules(&self) -> RateRules {
        self.derivers
            .iter()
            .fold(RateRules::default(), |a, d| a + d.rate_rules())
    }

    /// Whether the gate (`ekf.gate_k`) refused the last fix pushed, and by how much.
    pub fn gated(&self) -> Option<Gated> {
        self.gated
    }

    /// Feeds the position `p` (mm) at `t` (s) on channel `ch`; returns the initialisation
    /// reason when the filter (re-)started on this sample.
    pub fn push(&mut self, ch: usize, t: f64, p: P2) -> Option<Init> {
        let gap = self.ekf.as_ref().map(|f| t - f.t_s > self.gap_s);
        let mut init = match gap {
            None => Some(Init::First),
            Some(true) => Some(Init::Gap),
            Some(false) => None,
        };
        self.gated = None;
        if init.is_some() {
            self.derivers.iter_mut().for_each(Deriver::clear);
            if let Some(g) = self.gates.as_mut() {
                g.iter_mut().for_each(Gate::clear);
            }
        }
        if let Some(g) = self.gates.as_mut() {
            self.gated = g[ch].check(t, p);
            if self.gated.is_some() {
                return None;
            }
        }
        let m = self.derivers[ch].push(t, p.x, p.y);
        if let Some(f) = self.ekf.as_mut().filter(|_| init.is_none()) {
            f.predict(t);
            if let Some(c) = self.consistency.as_mut().filter(|_| ch == 0) {
                let r = p2(m.u[IX] - f.s[IX], m.u[IY] - f.s[IY]);
                let (rx, ry) = (self.noise.r[IX], self.noise.r[IY]);
                let s = (f.p[(IX, IX)] + rx, f.p[(IX, IY)], f.p[(IY, IY)] + ry);
                c.push(t, r, s);
                if self.consistent_var {
                    self.var_scale = c.ratio().map_or(1.0, |r| r.max(1.0));
                    self.var_lag = c.lag_var();
                }
            }
            if f.update(&m.u, &m.mask).is_err() {
                init = Some(Init::Numerical);
            }
        }
        if init.is_some() {
            let psi = m.psi();
            let s = State::new(p.x, p.y, 0.0, psi.unwrap_or(0.0), 0.0, 0.0);
            let mut f = Ctra::new(s, t, self.cfg_model, self.noise);
            if psi.is_none() && self.init_course == crate::config::InitCourse::Unknown {
                f = f.course_unknown();
            }
            // P0 is diagonal and R positive, so this update cannot fail; if it ever did,
            // the state simply stays at the measurement.
            let _ = f.update(&m.u, &m.mask);
            self.ekf = Some(f);
        }
        init
    }

    /// Restarts at `p` (SPEC §4: `s = (p, 0, ψ, 0, 0)`, `P = P0`), keeping time and course.
    pub fn restart(&mut self, p: P2) {
        if let Some(f) = self.ekf.as_mut() {
            let psi = f.s[IPSI];
            f.reset(State::new(p.x, p.y, 0.0, psi, 0.0, 0.0));
        }
    }

    /// The posterior position, once initialised.
    pub fn position(&self) -> Option<P2> {
        self.ekf.as_ref().map(|f| p2(f.s[IX], f.s[IY]))
    }

    /// The position predicted to `t` (horizon clamped to [0, 0.2] s, SPEC §4).
    pub fn position_at(&self, t: f64) -> Option<P2> {
        self.ekf.as_ref().map(|f| {
            let [x, y] = f.position_at(t);
            p2(x, y)
        })
    }

    /// Mean of the x and y posterior variances (mm²); with `mavlink.uwb_var =
    /// "consistent"`, times the [`Consistency`] ratio where that is above 1, plus the
    /// filter's squared lag ([`Consistency::lag_var`]).
    pub fn position_var(&self) -> Option<f64> {
        self.ekf
            .as_ref()
            .map(|f| 0.5 * (f.p[(IX, IX)] + f.p[(IY, IY)]) * self.var_scale + self.var_lag)
    }

    /// Time of the last sample.
    pub fn t_s(&self) -> Option<f64> {
        self.ekf.as_ref().map(|f| f.t_s)
    }

    /// The filter, once initialised.
    pub fn ekf(&self) -> Option<&Ctra> {
        self.ekf.as_ref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// A hover whose fixes scatter as R says reads about 1; one that scatters by 70 mm,
    /// beside SPEC's 5 mm, hundreds. Tracking changes no estimate; `mavlink.uwb_var =
    /// "consistent"` scales the variance by the ratio.
    #[test]
    fn the_innovations_tell_how_far_p_and_r_understate_the_scatter() {
        let hover = |sd: f64, cfg: &Config, track: bool| {
            let mut tr = Tracker::<1>::new(cfg);
            if track {
                tr.track_consistency();
            }
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
            let n = Normal::new(0.0, sd).expect("sd");
            for k in 0..1600 {
                let p = p2(1000.0 + n.sample(&mut rng), 500.0 + n.sample(&mut rng));
                tr.push(0, k as f64 / 27.0, p);
            }
            tr
        };
        let spec = Config::default();
        let matched = hover(5.0, &spec, true);
        let c = matched.consistency().expect("tracked");
        let ratio = c.ratio().expect("updated");
        assert!((0.6..1.6).contains(&ratio), "{ratio}");
        // From the first update after the initialising fix to the last.
        assert!((c.span_s() - 1598.0 / 27.0).abs() < 1e-9, "{}", c.span_s());
        let wide = hover(70.0, &spec, true);
        let ratio = wide
            .consistency()
            .and_then(Consistency::ratio)
            .expect("ratio");
        assert!(ratio > 50.0, "{ratio}");
        // Tracking alone changes nothing the filter gives.
        let untracked = hover(70.0, &spec, false);
        assert!(untracked.consistency().is_none());
        assert_eq!(untracked.position(), wide.position());
        assert_eq!(untracked.position_var(), wide.position_var());
        // "consistent": the variance times the ratio (never below P).
        let mut cfg = Config::default();
        cfg.mavlink.uwb_var = crate::config::UwbVar::Consistent;
        let scaled = hover(70.0, &cfg, false);
        let (p, v) = (
            wide.position_var().expect("var"),
            scaled.position_var().expect("var"),
        );
        let lag = scaled.consistency().map_or(f64::NAN, Consistency::lag_var);
        assert!(
            (v - (p * ratio + lag)).abs() < 1e-9 * v,
            "{v} {p} {ratio} {lag}"
        );
        assert_eq!(scaled.position(), wide.position());
        let scaled_matched = hover(5.0, &cfg, false);
        let r = scaled_matched.consistency().and_then(Consistency::ratio);
        let (p, v) = (
            matched.position_var().expect("var"),
            scaled_matched.position_var().expect("var"),
        );
        let lag = scaled_matched
            .consistency()
            .map_or(f64::NAN, Consistency::lag_var);
        assert!(v >= p && (v - (p * r.expect("ratio").max(1.0) + lag)).abs() < 1e-9 * v);
    }

    /// The lag term reads the mean of the innovations, not their scatter: innovations of
    /// σ = 70 mm about a mean b on x give about b²/2 per axis (less the 1/16 of it the mean's
    /// own scatter takes), and about none for b = 0.
    #[test]
    fn the_mean_innovation_reads_the_lag_and_not_the_noise() {
        let sd = 70.0;
        let mean_lag = |b: f64| {
            let mut c = Consistency::default();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
            let n = Normal::new(0.0, sd).expect("sd");
            let (mut sum, mut count) = (0.0, 0.0);
            for k in 0..8000 {
                let r = p2(b + n.sample(&mut rng), n.sample(&mut rng));
                c.push(k as f64 / 27.0, r, (5000.0, 0.0, 5000.0));
                if k >= 300 {
                    sum += c.lag_var();
                    count += 1.0;
                }
            }
            sum / count
        };
        let none = mean_lag(0.0);
        assert!(none < 0.05 * sd * sd, "{none}");
        for b in [35.0, 70.0, 140.0] {
            let want = 0.5 * b * b * (1.0 - 1.0 / 16.0);
            let got = mean_lag(b);
            assert!(
                (got / want - 1.0).abs() < 0.15,
                "b {b}: {got} against {want}"
            );
        }
    }

    #[test]
    fn filtered_hover_beats_raw_noise() {
        let cfg = Config::default();
        let mut tr = Tracker::<1>::new(&cfg);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = Normal::new(0.0, 70.0).expect("sd");
        let (mut raw, mut filt, mut cnt) = (0.0, 0.0, 0.0);
        for k in 0..400 {
            let t = k as f64 / 27.0;
            let p = p2(1000.0 + n.sample(&mut rng), 500.0 + n.sample(&mut rng));
            tr.push(0, t, p);
            if k > 100 {
                let e = tr.position().expect("init") - p2(1000.0, 500.0);
                raw += (p - p2(1000.0, 500.0)).norm();
                filt += e.norm();
                cnt += 1.0;
            }
        }
        assert!(
            filt / cnt < 0.4 * raw / cnt,
            "filtered {} raw {}",
            filt / cnt,
            raw / cnt
        );
    }

    /// 27 Hz fixes of a still drone with 30 mm noise, then `extra` (time offset, position).
    fn gated_run(cfg: &Config, extra: &[(f64, P2)]) -> (Tracker<1>, Vec<Option<Gated>>) {
        let mut tr = Tracker::<1>::new(cfg);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let n = Normal::new(0.0, 30.0).expect("sd");
        for k in 0..100 {
            tr.push(
                0,
                k as f64 / 27.0,
                p2(n.sample(&mut rng), n.sample(&mut rng)),
            );
            assert_eq!(tr.gated(), None, "fix {k}");
        }
        let gated = extra
            .iter()
            .map(|&(dt, p)| {
                tr.push(0, 100.0 / 27.0 + dt, p);
                tr.gated()
            })
            .collect();
        (tr, gated)
    }

    fn gate_cfg(k: f64) -> Config {
        let mut cfg = Config::default();
        cfg.ekf.gate_k = k;
        cfg
    }

    #[test]
    fn the_gate_refuses_a_spike_and_follows_a_step() {
        let spike = [
            (0.0, p2(5.0, -3.0)),
            (0.037, p2(2000.0, 0.0)),
            (0.074, p2(-4.0, 8.0)),
        ];
        let (tr, g) = gated_run(&gate_cfg(5.0), &spike);
        assert_eq!(g[0], None);
        let refused = g[1].expect("the spike is refused");
        assert!(
            refused.distance_mm > 1900.0 && refused.limit_mm < 300.0,
            "{refused:?}"
        );
        assert_eq!(g[2], None);
        let p = tr.position().expect("init");
        assert!(p.norm() < 30.0, "the spike left the track at {p}");
        // Without the gate (SPEC) the same spike moves the track.
        let (spec, g) = gated_run(&Config::default(), &spike);
        assert!(g.iter().all(Option::is_none));
        assert!(spec.position().expect("init").norm() > 100.0);
        // A step that lasts is followed: three fixes refused at most, then the median of
        // the five before has moved.
        let step: Vec<(f64, P2)> = (0..27).map(|k| (k as f64 / 27.0, p2(600.0, 0.0))).collect();
        let (tr, g) = gated_run(&gate_cfg(5.0), &step);
        assert!(g.iter().skip(3).all(Option::is_none), "{g:?}");
        let p = tr.position().expect("init");
        assert!(
            (p - p2(600.0, 0.0)).norm() < 100.0,
            "after 1 s at the step: {:?}",
            (p.x, p.y)
        );
    }

    #[test]
    fn the_gate_does_not_refuse_within_alpha_of_still_fixes() {
        // Quantised fixes of a standstill: identical, so the median distance is 0; a fix
        // 5 mm off is within α (10 mm) and kept.
        let mut tr = Tracker::<1>::new(&gate_cfg(5.0));
        for k in 0..60 {
            tr.push(0, k as f64 / 27.0, p2(1000.0, 0.0));
        }
        tr.push(0, 60.0 / 27.0, p2(1005.0, 0.0));
        assert_eq!(tr.gated(), None);
        tr.push(0, 61.0 / 27.0, p2(1050.0, 0.0));
        assert!(tr.gated().is_some());
    }

    #[test]
    fn gap_reinitialises() {
        let cfg = Config::default();
        let mut tr = Tracker::<1>::new(&cfg);
        assert_eq!(tr.push(0, 0.0, p2(0.0, 0.0)), Some(Init::First));
        assert_eq!(tr.push(0, 0.5, p2(0.0, 0.0)), None);
        assert_eq!(tr.push(0, 2.0, p2(900.0, 0.0)), Some(Init::Gap));
        let p = tr.position().expect("init");
        assert!((p.x - 900.0).abs() < 1.0, "{p}");
    }
}
