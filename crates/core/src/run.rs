//! Offline replay: merge two logs in timestamp order (SPEC §2) and run a method over them.
//! Simulation, `scfuse fuse` and the tests all go through [`replay`]; `scfuse stream`
//! drives the same [`Pipeline`] sample by sample.

use crate::config::{Config, Method};
use crate::io::VoLog;
use crate::methods::{session_mode, InputStats, Pipeline};
use crate::types::{Estimate, Event, Outputs, Sample, StopRecord, UwbSample, VoSample, P2};

/// Both logs merged in timestamp order after subtracting each sensor's delay; on equal
/// timestamps the UWB sample comes first (SPEC §2).
pub fn merged<'a>(
    uwb: &'a [UwbSample],
    vo: &'a [VoSample],
    cfg: &Config,
) -> impl Iterator<Item = Sample> + 'a {
    let (du, dv) = (cfg.time.uwb_delay_s, cfg.time.vo_delay_s);
    let (mut i, mut j) = (0, 0);
    std::iter::from_fn(move || {
        let u = uwb.get(i).map(|s| UwbSample {
            t_s: s.t_s - du,
            ..*s
        });
        let v = vo.get(j).map(|s| VoSample {
            t_s: s.t_s - dv,
            ..*s
        });
        match (u, v) {
            (Some(u), Some(v)) if u.t_s <= v.t_s => {
                i += 1;
                Some(Sample::Uwb(u))
            }
            (_, Some(v)) => {
                j += 1;
                Some(Sample::Vo(v))
            }
            (Some(u), None) => {
                i += 1;
                Some(Sample::Uwb(u))
            }
            (None, None) => None,
        }
    })
}

/// Everything one replay produced.
#[derive(Clone, Debug, Default)]
pub struct RunOutput {
    /// The estimates, in order.
    pub estimates: Vec<Estimate>,
    /// The events, in order.
    pub events: Vec<Event>,
    /// The stops (empty for methods without a detector).
    pub stops: Vec<StopRecord>,
    /// VO restarts requested.
    pub restarts: usize,
    /// Input counters.
    pub stats: InputStats,
}

/// Replays both logs through `method`.
pub fn replay(
    method: Method,
    cfg: &Config,
    plan: &[P2],
    uwb: &[UwbSample],
    vo: &VoLog,
) -> RunOutput {
    let mut p = Pipeline::new(method, cfg, plan, session_mode(cfg, vo.has_reset));
    let mut out = Outputs {
        estimates: Vec::with_capacity(uwb.len() + vo.samples.len()),
        events: Vec::new(),
    };
    for s in merged(uwb, &vo.samples, cfg) {
        p.push(&s, &mut out);
    }
    p.finish(&mut out);
    RunOutput {
        stops: p.stops().to_vec(),
        restarts: p.restarts(),
        stats: p.stats(),
        estimates: out.estimates,
        events: out.events,
    }
}
