//! Offline replay: merge two logs in timestamp order (SPEC §2) and run a method over them.
//! Simulation, `scfuse fuse` and the tests all go through [`replay`]; `scfuse stream`
//! drives the same [`Pipeline`] sample by sample.

use std::borrow::Cow;

use crate::align;
use crate::config::{Config, DelaySetting, Method, VoFrame};
use crate::derive::RateRules;
use crate::io::VoLog;
use crate::methods::{session_mode, InputStats, Pipeline, Warnings};
use crate::types::{
    Estimate, Event, EventKind, Outputs, Sample, StopRecord, UwbSample, VoSample, P2,
};

/// Both logs merged in timestamp order after subtracting each sensor's delay; on equal
/// timestamps the UWB sample comes first (SPEC §2).
pub fn merged<'a>(
    uwb: &'a [UwbSample],
    vo: &'a [VoSample],
    cfg: &Config,
) -> impl Iterator<Item = Sample> + 'a {
    let delays = (cfg.time.uwb_delay(), cfg.time.vo_delay_s);
    let (mut i, mut j) = (0, 0);
    std::iter::from_fn(move || {
        let s = next_merged(uwb.get(i), vo.get(j), delays)?;
        match s {
            Sample::Uwb(_) => i += 1,
            Sample::Vo(_) => j += 1,
        }
        Some(s)
    })
}

/// One step of the merge of [`merged`], for any source of the two logs (the streaming
/// `fuse` reads them in chunks): given each log's next sample, the one that comes first
/// after subtracting the sensors' delays `(uwb, vo)` (the UWB one on equal timestamps),
/// with its delay subtracted. The caller takes it from its log.
pub fn next_merged(
    uwb: Option<&UwbSample>,
    vo: Option<&VoSample>,
    (du, dv): (f64, f64),
) -> Option<Sample> {
    let u = |u: &UwbSample| {
        Sample::Uwb(UwbSample {
            t_s: u.t_s - du,
            ..*u
        })
    };
    let v = |v: &VoSample| {
        Sample::Vo(VoSample {
            t_s: v.t_s - dv,
            ..*v
        })
    };
    match (uwb, vo) {
        (Some(a), Some(b)) if a.t_s - du <= b.t_s - dv => Some(u(a)),
        (_, Some(b)) => Some(v(b)),
        (Some(a), None) => Some(u(a)),
        (None, None) => None,
    }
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
    /// The warnings besides the dropped samples (also among the events).
    pub warnings: Warnings,
    /// What the rate rules beyond SPEC did to the UWB filter's measurements.
    pub rate_rules: RateRules,
}

impl RunOutput {
    /// What the finished pipeline `p` produced, with the estimates and events of `out`.
    pub fn of(p: &Pipeline, out: Outputs) -> Self {
        Self {
            stops: p.stops().to_vec(),
            restarts: p.restarts(),
            stats: p.stats(),
            warnings: p.warnings().clone(),
            rate_rules: p.rate_rules(),
            estimates: out.estimates,
            events: out.events,
        }
    }
}

/// `uwb` with `d` subtracted from its times (SPEC §2: a delay is subtracted from its
/// sensor's timestamps); borrowed when `d` is 0, the default, so that a whole log is not
/// copied to move it by nothing.
pub fn shift_uwb(uwb: &[UwbSample], d: f64) -> Cow<'_, [UwbSample]> {
    if d == 0.0 {
        return Cow::Borrowed(uwb);
    }
    uwb.iter()
        .map(|u| UwbSample {
            t_s: u.t_s - d,
            ..*u
        })
        .collect()
}

/// `vo` with `d` subtracted from its times, as [`shift_uwb`].
pub fn shift_vo(vo: &[VoSample], d: f64) -> Cow<'_, [VoSample]> {
    if d == 0.0 {
        return Cow::Borrowed(vo);
    }
    vo.iter()
        .map(|v| VoSample {
            t_s: v.t_s - d,
            ..*v
        })
        .collect()
}

/// The UWB delay `time.uwb_delay_s = "auto"` estimates: against the VO with its own
/// fixed delay subtracted, within `time.max_delay_s`.
fn auto_delay(cfg: &Config, uwb: &[UwbSample], vo: &[VoSample]) -> Option<align::Delay> {
    let vo_shifted = shift_vo(vo, cfg.time.vo_delay_s);
    align::estimate_delay(uwb, &vo_shifted, cfg.time.max_delay_s)
}

/// The warning of replay's `"auto"` about a UWB delay that moves along the logs
/// ([`align::delay_along`] over windows of twice `time.delay_check_s`, as `scfuse inspect`
/// reads it; [`align::delay_moves`]), which the one delay it takes for the whole logs
/// leaves in part of them. Beyond SPEC §2.
fn moving_delay_warning(cfg: &Config, uwb: &[UwbSample], vo: &[VoSample]) -> Option<String> {
    let vo_shifted = shift_vo(vo, cfg.time.vo_delay_s);
    let along = align::delay_along(
        uwb,
        &vo_shifted,
        2.0 * cfg.time.delay_check_s,
        cfg.time.max_delay_s,
    );
    align::delay_moves(&along, cfg.correction.beta_mm)
        .map(|pair| align::delay_moves_warning(&along, pair))
}

/// The warning about an `"auto"` delay `d` the whole logs estimate only loosely
/// ([`align::Delay::tight`]): taken on all the same, as SPEC §2 has it, but said.
fn loose_delay_warning(d: &align::Delay, cfg: &Config) -> String {
    format!(
        "the UWB delay estimated over the whole logs, {:.3}{} s, is loose: {} (a noisy or \
         sparse UWB, or a short flight); a fixed time.uwb_delay_s measured on a longer flight \
         of the same rig serves better",
        d.uwb_delay_s,
        align::plus_minus(d.standard_error_s),
        d.looseness(cfg.correction.beta_mm)
    )
}

/// Both logs on the times `fuse` fuses them on: each sensor's delay subtracted, the
/// UWB's estimated as [`prepare`] estimates it when it is `"auto"` (0 when it cannot be).
pub fn aligned<'a>(
    cfg: &Config,
    uwb: &'a [UwbSample],
    vo: &'a [VoSample],
) -> (Cow<'a, [UwbSample]>, Cow<'a, [VoSample]>) {
    let uwb_delay = match cfg.time.uwb_delay_s {
        DelaySetting::Fixed(d) => d,
        DelaySetting::Auto(_) => auto_delay(cfg, uwb, vo).map_or(0.0, |d| d.uwb_delay_s),
    };
    (shift_uwb(uwb, uwb_delay), shift_vo(vo, cfg.time.vo_delay_s))
}

/// `vo` in the world's axes (`correction.vo_axes`: as it is by default).
pub fn in_world_axes<'a>(cfg: &Config, vo: &'a VoLog) -> Cow<'a, VoLog> {
    let axes = cfg.correction.vo_axes;
    if axes.is_identity() {
        return Cow::Borrowed(vo);
    }
    Cow::Owned(VoLog {
        samples: vo.samples.iter().map(|v| axes.sample(v)).collect(),
        ..*vo
    })
}

/// Resolves what replay can look ahead for: `time.uwb_delay_s = "auto"` (cross-correlated
/// speed profiles) and `vo_frame = "estimate"` (a fitted world_from_vo applied to the VO).
/// Returns the configuration with a fixed delay, the VO to use (in its own axes, which
/// the pipeline maps by `correction.vo_axes`), and the events that report what was
/// estimated.
pub fn prepare<'a>(
    cfg: &Config,
    uwb: &[UwbSample],
    vo: &'a VoLog,
) -> (Config, Cow<'a, VoLog>, Vec<Event>) {
    let mut cfg = cfg.clone();
    let mut events = Vec::new();
    let t0 = uwb
        .first()
        .map_or(0.0, |u| u.t_s)
        .min(vo.samples.first().map_or(0.0, |v| v.t_s));
    if matches!(cfg.time.uwb_delay_s, DelaySetting::Auto(_)) {
        let mut said = None;
        let kind = match auto_delay(&cfg, uwb, &vo.samples) {
            Some(d) => {
                // A loose estimate is said; a tight one, if it moves along the logs.
                said = if d.tight(cfg.correction.beta_mm) {
                    moving_delay_warning(&cfg, uwb, &vo.samples)
                } else {
                    Some(loose_delay_warning(&d, &cfg))
                };
                cfg.time.uwb_delay_s = DelaySetting::Fixed(d.uwb_delay_s);
                EventKind::DelayEstimate {
                    uwb_delay_s: d.uwb_delay_s,
                    correlation: d.correlation,
                    standard_error_s: d.standard_error_s,
                }
            }
            None => {
                cfg.time.uwb_delay_s = DelaySetting::Fixed(0.0);
                EventKind::Warning {
                    message:
                        "uwb delay not estimated (too little overlap or speed variation); using 0 s"
                            .into(),
                }
            }
        };
        events.push(Event { t_s: t0, kind });
        if let Some(message) = said {
            events.push(Event {
                t_s: t0,
                kind: EventKind::Warning { message },
            });
        }
    }
    let logged = vo;
    let mut vo = Cow::Borrowed(vo);
    if cfg.correction.vo_frame == VoFrame::Estimate {
        // Fitted in the world's axes (`correction.vo_axes`), and put back in the log's own,
        // which the pipeline maps again.
        let axes = cfg.correction.vo_axes;
        let uwb_shifted = shift_uwb(uwb, cfg.time.uwb_delay());
        let world = in_world_axes(&cfg, logged);
        let vo_shifted = shift_vo(&world.samples, cfg.time.vo_delay_s);
        let fit = align::estimate_frame(
            &uwb_shifted,
            &vo_shifted,
            cfg.correction.frame_fit_s,
            cfg.correction.frame_fit_scale,
        );
        let mut poor = None;
        let kind = match fit {
            Some(tr) => {
                poor = tr.poor_fit_warning(cfg.correction.frame_fit_s);
                // A signed permutation and its inverse are exact: the pipeline sees the
                // fitted positions bit for bit.
                let back = axes.inverse();
                for v in &mut vo.to_mut().samples {
                    v.p_vo_mm = back.apply(tr.apply(axes.apply(v.p_vo_mm)));
                }
                EventKind::FrameEstimate {
                    theta_rad: tr.theta_rad,
                    tx_mm: tr.t_mm.x,
                    ty_mm: tr.t_mm.y,
                    scale: tr.scale,
                    rms_mm: tr.rms_mm,
                    pairs: tr.n,
                }
            }
            None => EventKind::Warning {
                message:
                    "vo frame not estimated (too little motion in the fit span); VO taken as world"
                        .into(),
            },
        };
        events.push(Event { t_s: t0, kind });
        if let Some(message) = poor {
            events.push(Event {
                t_s: t0,
                kind: EventKind::Warning { message },
            });
        }
        vo.to_mut().has_reset = false;
        cfg.correction.vo_frame = VoFrame::World;
    }
    (cfg, vo, events)
}

/// Replays both logs through `method`, after [`prepare`].
pub fn replay(
    method: Method,
    cfg: &Config,
    plan: &[P2],
    uwb: &[UwbSample],
    vo: &VoLog,
) -> RunOutput {
    let (cfg, vo, pre) = prepare(cfg, uwb, vo);
    replay_prepared(method, &cfg, plan, uwb, &vo, pre)
}

/// [`replay`] of logs [`prepare`] has already resolved (its configuration and VO), its
/// events `pre` first: for a caller that reports the estimates before the replay.
pub fn replay_prepared(
    method: Method,
    cfg: &Config,
    plan: &[P2],
    uwb: &[UwbSample],
    vo: &VoLog,
    pre: Vec<Event>,
) -> RunOutput {
    let mut p = Pipeline::new(method, cfg, plan, session_mode(cfg, vo.has_reset));
    let mut out = Outputs {
        estimates: Vec::with_capacity(uwb.len() + vo.samples.len()),
        events: pre,
    };
    for s in merged(uwb, &vo.samples, cfg) {
        p.push(&s, &mut out);
    }
    p.finish(&mut out);
    RunOutput::of(&p, out)
}

/// What [`prepare`] (an `"auto"` delay or a fitted frame that failed, or a poor fit) and
/// the [`Pipeline`] of `method` under `cfg` would warn about the opening seconds of these
/// logs ([`crate::methods::opening_check`]: a rotated VO frame, a UWB delay left in them),
/// without running the method: for a caller that runs many settings on one recording
/// (`scfuse tune`, `scfuse compare`) and says it once.
pub fn opening_warnings(
    method: Method,
    cfg: &Config,
    uwb: &[UwbSample],
    vo: &VoLog,
) -> Vec<String> {
    // The check maps the VO's axes itself (`correction.vo_axes`), as the pipeline's does.
    let (cfg, vo, events) = prepare(cfg, uwb, vo);
    let mut out: Vec<String> = events
        .into_iter()
        .filter_map(|e| match e.kind {
            EventKind::Warning { message } => Some(message),
            _ => None,
        })
        .collect();
    let Some(mut check) =
        crate::methods::opening_check(method, &cfg, session_mode(&cfg, vo.has_reset))
    else {
        return out;
    };
    for s in merged(uwb, &vo.samples, &cfg) {
        out.extend(check.push(&s));
        if !check.pending() {
            return out;
        }
    }
    out.extend(check.finish());
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::VoAxes;
    use crate::types::p2;

    /// Replay's `"auto"` takes one delay for the whole logs, and says so when the delay
    /// moves along them: a UWB 0.3 s later from half-way reads 0.15 s over the whole, and
    /// a warning names the windows before and after; a constant lag gives no warning.
    #[test]
    fn an_auto_delay_that_moves_along_the_logs_is_warned_about() {
        use crate::config::{Auto, DelaySetting};
        let mut cfg = Config::default();
        cfg.time.uwb_delay_s = DelaySetting::Auto(Auto::Auto);
        let warnings = |lag: &dyn Fn(f64) -> f64| {
            let (uwb, samples) = crate::align::tests::stamped_late(480.0, lag);
            let vo = VoLog {
                samples,
                has_reset: false,
            };
            let (fixed, _, events) = prepare(&cfg, &uwb, &vo);
            let said: Vec<String> = events
                .into_iter()
                .filter_map(|e| match e.kind {
                    EventKind::Warning { message } => Some(message),
                    _ => None,
                })
                .collect();
            (fixed.time.uwb_delay(), said)
        };
        let (d, said) = warnings(&|t| if t < 240.0 { 0.0 } else { 0.3 });
        assert!((d - 0.15).abs() < 0.05, "{d}");
        assert_eq!(said.len(), 1, "{said:?}");
        let first: f64 = said[0]
            .strip_prefix("the UWB delay moves along the logs: ")
            .and_then(|r| r.split(' ').next())
            .and_then(|x| x.parse().ok())
            .unwrap_or_else(|| panic!("{said:?}"));
        assert!(
            first.abs() < 0.03 && said[0].contains(" s over 0–160 s against 0.30"),
            "{said:?}"
        );
        let (d, said) = warnings(&|_| 0.3);
        assert!((d - 0.3).abs() < 0.02, "{d}");
        assert!(said.is_empty(), "{said:?}");
    }

    /// The stop-and-go square of the opening check's tests for `seconds`: UWB at 27 Hz and
    /// VO at 200 Hz, the VO's positions as `logged` writes them.
    fn tour(seconds: f64, logged: fn(P2) -> P2) -> (Vec<UwbSample>, VoLog) {
        use crate::align::tests::track;
        let uwb = (0..(seconds * 27.0) as usize)
            .map(|k| UwbSample::at(k as f64 / 27.0, track(k as f64 / 27.0)))
            .collect();
        let samples = (0..(seconds * 200.0) as usize)
            .map(|k| VoSample::at(k as f64 / 200.0, logged(track(k as f64 / 200.0))))
            .collect();
        (
            uwb,
            VoLog {
                samples,
                has_reset: false,
            },
        )
    }

    /// `correction.vo_axes` on every path of replay: the opening warnings that `tune` and
    /// `compare` print name the setting a swapped VO needs and say nothing once it is set,
    /// and the replay with it gives the estimates of the VO as flown, in the world frame and
    /// fitted.
    #[test]
    fn the_vo_axes_are_taken_on_every_path_of_replay() {
        let (uwb, flown) = tour(40.0, |p| p);
        let (_, swapped) = tour(40.0, |p| p2(p.y, p.x));
        let m = Method::SelfCorrective;
        let mut cfg = Config::default();
        let w = opening_warnings(m, &cfg, &uwb, &swapped);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(
            w[0].contains(r#"set correction.vo_axes = ["y", "x"]"#),
            "{w:?}"
        );
        let plan = [p2(0.0, 0.0), p2(1000.0, 0.0), p2(1000.0, 1000.0)];
        for frame in [VoFrame::World, VoFrame::Estimate] {
            cfg.correction.vo_frame = frame;
            cfg.correction.vo_axes = VoAxes::default();
            let want = replay(m, &cfg, &plan, &uwb, &flown);
            cfg.correction.vo_axes = VoAxes::try_from(vec!["y".into(), "x".into()]).expect("swap");
            assert_eq!(
                opening_warnings(m, &cfg, &uwb, &swapped),
                Vec::<String>::new()
            );
            let got = replay(m, &cfg, &plan, &uwb, &swapped);
            assert_eq!(got.estimates, want.estimates, "{frame:?}");
            assert_eq!(got.stops, want.stops, "{frame:?}");
        }
    }

    /// An `"auto"` delay the whole logs estimate loosely is taken on, and said: a UWB this
    /// noisy over 20 s leaves a standard error past β/2 at the VO's top speed; the same
    /// flight's clean fixes say nothing.
    #[test]
    fn a_loose_auto_delay_is_taken_and_said() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let (clean, vo) = tour(20.0, |p| p);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let n = Normal::new(0.0, 250.0).expect("sd");
        let noisy: Vec<UwbSample> = clean
            .iter()
            .map(|u| {
                UwbSample::at(
                    u.t_s,
                    u.p_world_mm + p2(n.sample(&mut rng), n.sample(&mut rng)),
                )
            })
            .collect();
        let mut cfg = Config::default();
        cfg.time.uwb_delay_s = DelaySetting::Auto(crate::config::Auto::Auto);
        let said = |uwb: &[UwbSample]| -> (bool, bool) {
            let (cfg, _, events) = prepare(&cfg, uwb, &vo);
            let loose = events.iter().any(|e| {
                matches!(&e.kind, EventKind::Warning { message } if message.contains("is loose"))
            });
            (
                loose,
                matches!(cfg.time.uwb_delay_s, DelaySetting::Fixed(_)),
            )
        };
        assert_eq!(said(&noisy), (true, true));
        assert_eq!(said(&clean), (false, true));
    }

    /// What the preparation of a recording warns of is among its opening warnings, which
    /// `tune` and `compare` print: a fitted frame that leaves more than the VO track's
    /// spread (a VO that does not follow the UWB's shape), and nothing for one that does.
    #[test]
    fn a_poor_frame_fit_is_among_the_opening_warnings() {
        let (uwb, flown) = tour(40.0, |p| p);
        // The VO at a third of the flight's size (a length unit or scale misread), which
        // no rigid fit lays over the UWB.
        let (_, wrong) = tour(40.0, |p| p2(p.y, 500.0 - p.x) * 0.3);
        let m = Method::SelfCorrective;
        let mut cfg = Config::default();
        cfg.correction.vo_frame = VoFrame::Estimate;
        let poor = "does not follow the UWB's shape";
        let w = opening_warnings(m, &cfg, &uwb, &wrong);
        assert!(w.iter().any(|w| w.contains(poor)), "{w:?}");
        let w = opening_warnings(m, &cfg, &uwb, &flown);
        assert!(!w.iter().any(|w| w.contains(poor)), "{w:?}");
        // The same in replay's events.
        let plan = [p2(0.0, 0.0), p2(1000.0, 0.0)];
        let said = |vo: &VoLog| {
            replay(m, &cfg, &plan, &uwb, vo).events.iter().any(
                |e| matches!(&e.kind, EventKind::Warning { message } if message.contains(poor)),
            )
        };
        assert!(said(&wrong) && !said(&flown));
    }

    #[test]
    fn merge_orders_by_corrected_time_uwb_first_on_ties() {
        let uwb = [0.0, 0.1, 0.3].map(|t| UwbSample::at(t, p2(t, 0.0)));
        let vo = [0.0, 0.05, 0.3].map(|t| VoSample::at(t, p2(t, 1.0)));
        let seq = |cfg: &Config| -> Vec<(char, f64)> {
            merged(&uwb, &vo, cfg)
                .map(|s| match s {
                    Sample::Uwb(u) => ('u', u.t_s),
                    Sample::Vo(v) => ('v', v.t_s),
                })
                .collect()
        };
        let cfg = Config::default();
        assert_eq!(
            seq(&cfg),
            [
                ('u', 0.0),
                ('v', 0.0),
                ('v', 0.05),
                ('u', 0.1),
                ('u', 0.3),
                ('v', 0.3)
            ]
        );
        // A UWB delay of 0.1 s moves its samples 0.1 s earlier, times corrected.
        let mut late = cfg.clone();
        late.time.uwb_delay_s = crate::config::DelaySetting::Fixed(0.1);
        let s = seq(&late);
        assert_eq!(s[0], ('u', -0.1));
        assert_eq!(s[1].0, 'u');
        assert!((s[1].1).abs() < 1e-12, "{s:?}");
        assert_eq!(s[2], ('v', 0.0));
        assert_eq!(s.len(), 6);
    }
}
