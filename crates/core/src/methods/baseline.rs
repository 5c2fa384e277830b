//! The Table 1 baselines and the paper's future-work hybrid (SPEC §8).

use super::{gate_event, track, worse, Cadence, Fuser, SelfCorrective};
use crate::config::{Config, Method, UwbVar};
use crate::derive::RateRules;
use crate::filter::{Consistency, Tracker};
use crate::types::{Estimate, Outputs, Sample, Source, StopRecord, P2};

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

/// The share of the VO's error in a position averaged from the two sensors, for the
/// variance `fusion-avg` and `hybrid` send with `mavlink.uwb_var = "consistent"` (beyond
/// SPEC §13, which sends P).
///
/// Their filter takes x = ½(x_o + x_u) (SPEC §8), so half of the VO's error is in every fix
/// it is given. The VO's error drifts slowly, the filter follows it, and the innovations,
/// which [`Consistency`] scales P by, never show it: in the simulated worst case the
/// error ran 4 to 46 times the consistent variance. The two sensors' disagreement
/// d = x_o − x_u = e_o − e_u does show it: its running mean over [`VoShare::TAU_S`] of data
/// time, d̄, averages the UWB's noise away, and ¼|d̄|², shared by the two axes, estimates
/// the squared error ¼|ē_o + ē_u|² of the average's slow part when the slow errors of
/// the two sensors are independent (both have the same expectation then). That is added to
/// the variance; the estimates are unchanged.
#[derive(Clone, Debug, Default)]
struct VoShare {
    last_t: Option<f64>,
    mean: P2,
}

impl VoShare {
    /// s: the time constant of the disagreement's mean (about 54 fixes at 27 Hz). Between
    /// 1 and 5 s the error over the variance moved by 0.1 at most in the test that holds
    /// it (`the_consistent_variance_matches_the_filtered_uwb_error`).
    const TAU_S: f64 = 2.0;

    /// A share to keep, with `mavlink.uwb_var = "consistent"` only.
    fn new(cfg: &Config) -> Option<Self> {
        (cfg.mavlink.uwb_var == UwbVar::Consistent).then(Self::default)
    }

    /// The two sensors' positions at `t`: the VO's and the UWB fix's.
    fn see(&mut self, t: f64, vo: P2, uwb: P2) {
        let w = self
            .last_t
            .map_or(1.0, |t0| 1.0 - (-(t - t0).max(0.0) / Self::TAU_S).exp());
        self.mean += (vo - uwb - self.mean) * w;
        self.last_t = Some(t);
    }

    /// Per axis (mm²): ¼|d̄|² over the two axes.
    fn var(&self) -> f64 {
        self.mean.norm_squared() / 8.0
    }
}

/// A fix averaged with the VO position `vo` when that is no older than `max_age` (SPEC §8),
/// its disagreement kept by `share`; the fix alone otherwise.
fn averaged(
    share: &mut Option<VoShare>,
    vo: Option<(f64, P2)>,
    t: f64,
    uwb: P2,
    max_age: f64,
) -> P2 {
    match vo {
        Some((tv, p)) if t - tv <= max_age => {
            if let Some(s) = share.as_mut() {
                s.see(t, p, uwb);
            }
            (p + uwb) * 0.5
        }
        _ => uwb,
    }
}

/// The variance of a fused output: the filter's, plus the VO's share when kept.
fn fused_var(filter: &Tracker<1>, share: &Option<VoShare>) -> Option<f64> {
    filter
        .position_var()
        .map(|v| v + share.as_ref().map_or(0.0, VoShare::var))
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
    /// `fusion-avg`'s VO share, with `mavlink.uwb_var = "consistent"`.
    vo_share: Option<VoShare>,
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
            vo_share: VoShare::new(cfg).filter(|_| method == Method::FusionAvg),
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
                let x = averaged(&mut self.vo_share, self.last_vo, t, u.p_world_mm, max_age);
                track(out, &mut self.single, 0, t, x);
                if let Some(p) = self.single.position() {
                    let var = fused_var(&self.single, &self.vo_share);
                    Self::row(out, t, p, Source::Fused, var);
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

    fn vo_anchor_var(&self) -> Option<(f64, usize)> {
        None
    }

    fn run_notes(&self) -> Vec<String> {
        Vec::new()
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
    /// The fusion's VO share, with `mavlink.uwb_var = "consistent"`.
    vo_share: Option<VoShare>,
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
            vo_share: VoShare::new(cfg),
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
            let last_y_o = self.sc.last_y_o();
            let x = averaged(&mut self.vo_share, last_y_o, u.t_s, u.p_world_mm, max_age);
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
                    var_mm2: fused_var(&self.fusion, &self.vo_share),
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

    fn vo_anchor_var(&self) -> Option<(f64, usize)> {
        self.sc.vo_anchor_var()
    }

    fn run_notes(&self) -> Vec<String> {
        self.sc.run_notes()
    }

    fn method(&self) -> Method {
        Method::Hybrid
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::p2;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// A VO off by a constant 40 mm in x beside exact fixes: the average is off by 20 mm, a
    /// mean square of 200 mm² per axis, which is what the share says once the disagreement's
    /// mean has settled. With fixes scattering by 60 mm around the same place it says about
    /// that too: the noise is averaged away, bar the ~8 mm² its mean keeps.
    #[test]
    fn the_vo_share_is_the_squared_error_half_the_vo_offset_puts_in_the_average() {
        let vo = p2(1040.0, 500.0);
        let mut share = VoShare::default();
        for k in 0..400 {
            share.see(f64::from(k) / 27.0, vo, p2(1000.0, 500.0));
        }
        assert!((share.var() - 200.0).abs() < 1e-9, "{}", share.var());
        let mut noisy = VoShare::default();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let noise = Normal::new(0.0, 60.0).expect("σ > 0");
        let mut vars = Vec::new();
        for k in 0..2700 {
            let fix = p2(
                1000.0 + noise.sample(&mut rng),
                500.0 + noise.sample(&mut rng),
            );
            noisy.see(f64::from(k) / 27.0, vo, fix);
            if k >= 270 {
                vars.push(noisy.var());
            }
        }
        let mean = vars.iter().sum::<f64>() / vars.len() as f64;
        assert!((190.0..230.0).contains(&mean), "{mean}");
        // SPEC's P is sent by default: no share kept.
        assert!(VoShare::new(&Config::default()).is_none());
    }
}
