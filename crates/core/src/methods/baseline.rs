//! The Table 1 baselines and the paper's future-work hybrid (SPEC §8).

use super::{gate_event, track, worse, Cadence, Fuser, SelfCorrective};
use crate::config::{Config, Method};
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
