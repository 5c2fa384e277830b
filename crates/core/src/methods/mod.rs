//! Every method of the paper behind one streaming interface (SPEC §7, §8): samples in
//! timestamp order in, estimates and events out.
//!
//! [`SelfCorrective`] is the paper's method (components A, B and C); the baselines of
//! Table 1 and the `hybrid` variant reuse its pieces ([`Baseline`], [`Hybrid`]). Beyond
//! the paper, `correction.hover_anchor` anchors the VO on the UWB at the hovers
//! (`hover_anchor`). [`Pipeline`] wraps any of them with the input checks every caller
//! needs (finite values, per-sensor time order).

use crate::config::{Config, Method, VoAxes, VoFrame};
use crate::derive::RateRules;
use crate::filter::{Consistency, Init, Tracker};
use crate::types::{EventKind, Outputs, Sample, StopRecord, P2};

mod baseline;
mod hover_anchor;
mod pipeline;
mod self_corrective;

pub use baseline::{Baseline, Hybrid};
use hover_anchor::HoverAnchor;
pub(crate) use hover_anchor::HOVER_MAX_FIXES;
#[cfg(test)]
pub(crate) use pipeline::REBASE_HINTS;
pub(crate) use pipeline::SENSORS;
pub use pipeline::{opening_check, InputStats, Pipeline, Warnings};
pub use self_corrective::SelfCorrective;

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
    // No method has a default below: a wrapper (`InWorldAxes`) that left one out would
    // silently drop what its method says, as it once dropped the run's notes.
    /// What the rate rules beyond SPEC did to the UWB filter's measurements (none for a
    /// method without one).
    fn rate_rules(&self) -> RateRules;
    /// Starts estimating how consistent the innovations of the filters whose variance the
    /// estimates carry are with their P and R ([`Consistency`]; beyond SPEC). The estimates
    /// are unchanged. Nothing for a method without a filter.
    fn track_consistency(&mut self);
    /// That estimate, once tracked and updated: the filter's whose innovations run the
    /// furthest past its P and R.
    fn consistency(&self) -> Option<Consistency>;
    /// The variance per axis (mm²) of the stop estimates the corrections move the VO to,
    /// as the hovers have measured it ([`crate::noise_floor::NoiseFloor::mean_var`]), and
    /// over how many hovers; `None` for a method that corrects no VO, or before it is known.
    fn vo_anchor_var(&self) -> Option<(f64, usize)>;
    /// What the method has to say about the run as a whole once the data have ended
    /// (kept in [`Warnings::whole`], said however many warnings came before).
    fn run_notes(&self) -> Vec<String>;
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
    fn vo_anchor_var(&self) -> Option<(f64, usize)> {
        self.inner.vo_anchor_var()
    }
    fn run_notes(&self) -> Vec<String> {
        self.inner.run_notes()
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::{UwbSample, VoSample};
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// A hover at `at`: `fixes` UWB fixes at 27 Hz scattered by `sd_mm` per axis (seeded),
    /// and a still VO at 189 Hz, seven samples after each fix.
    fn hover(at: P2, sd_mm: f64, fixes: u32, seed: u64) -> Vec<Sample> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let noise = Normal::new(0.0, sd_mm).expect("sd");
        let mut samples = Vec::new();
        for k in 0..fixes {
            let t = f64::from(k) / 27.0;
            let u = at + P2::new(noise.sample(&mut rng), noise.sample(&mut rng));
            samples.push(Sample::Uwb(UwbSample::at(t, u)));
            for j in 0..7 {
                samples.push(Sample::Vo(VoSample::at(t + f64::from(j) / 189.0, at)));
            }
        }
        samples
    }

    /// Beyond SPEC: `ekf.skip_repeats` skips a UWB fix that repeats the one before it, so
    /// a log whose every fix was read again half a period later, or written twice, runs
    /// exactly as the log without the repeats; SPEC's default filters them, and warns.
    #[test]
    fn skipped_repeats_give_the_run_of_the_log_without_them() {
        let plan = [P2::new(1000.0, 0.0), P2::new(2000.0, 0.0)];
        let base = hover(P2::new(1000.0, 0.0), 20.0, 540, 5);
        let with_repeats = |same_time: bool| -> Vec<Sample> {
            let mut out = Vec::new();
            for s in &base {
                out.push(*s);
                if let Sample::Uwb(u) = s {
                    let dt = if same_time { 0.0 } else { 0.5 / 27.0 };
                    out.push(Sample::Uwb(UwbSample::at(u.t_s + dt, u.p_world_mm)));
                }
            }
            // The merge's order: by time, UWB first on equal times (SPEC §2).
            out.sort_by(|a, b| {
                a.t_s()
                    .total_cmp(&b.t_s())
                    .then(matches!(a, Sample::Vo(_)).cmp(&matches!(b, Sample::Vo(_))))
            });
            out
        };
        let run = |cfg: &Config, m: Method, samples: &[Sample]| {
            let mut p = Pipeline::new(m, cfg, &plan, false);
            let mut out = Outputs::default();
            for s in samples {
                assert!(p.push(s, &mut out));
            }
            p.finish(&mut out);
            (out, p.stats(), p.warnings().whole.clone())
        };
        let spec = Config::default();
        let mut skip = Config::default();
        skip.ekf.skip_repeats = true;
        for m in [Method::SelfCorrective, Method::CtraUwb, Method::FusionAvg] {
            let (plain, _, _) = run(&spec, m, &base);
            for same_time in [false, true] {
                let logs = with_repeats(same_time);
                let (skipped, st, whole) = run(&skip, m, &logs);
                assert_eq!(st.repeats_skipped, 540, "{m:?}");
                assert!(
                    whole.iter().all(|(_, w)| !w.contains("repeat")),
                    "{whole:?}"
                );
                assert_eq!(skipped.estimates, plain.estimates, "{m:?} {same_time}");
                let (filtered, st, whole) = run(&spec, m, &logs);
                assert_eq!(st.repeats_skipped, 0);
                assert_ne!(
                    filtered.estimates, plain.estimates,
                    "{m:?}: SPEC filters them"
                );
                let said: Vec<_> = whole.iter().filter(|(_, w)| w.contains("repeat")).collect();
                assert_eq!(said.len(), 1, "{m:?}: {whole:?}");
                // Said early, at the 1024th fix, as a stream would need it.
                assert!(
                    said[0].1.starts_with("512 of 1024 UWB fixes (50 %)"),
                    "{}",
                    said[0].1
                );
            }
        }
    }

    /// Beyond SPEC: fixes at exactly (0, 0), a failed fix as some loggers write it, are
    /// warned about once, at the end of a short run, by every method; two are not. With
    /// `ekf.skip_zero_fixes` the run is that of the log without them, and says nothing.
    #[test]
    fn fixes_at_the_origin_are_warned_about_by_every_method() {
        let plan = [P2::new(1000.0, 0.0), P2::new(2000.0, 0.0)];
        for zeros in [2usize, 3] {
            let mut samples = hover(P2::new(1000.0, 0.0), 20.0, 270, 9);
            let fixes = samples.iter_mut().filter_map(|s| match s {
                Sample::Uwb(u) => Some(u),
                Sample::Vo(_) => None,
            });
            for u in fixes.skip(50).step_by(50).take(zeros) {
                u.p_world_mm = P2::zeros();
            }
            for m in [Method::SelfCorrective, Method::CtraUwb, Method::Uwb] {
                let mut p = Pipeline::new(m, &Config::default(), &plan, false);
                let mut out = Outputs::default();
                samples.iter().for_each(|s| {
                    p.push(s, &mut out);
                });
                p.finish(&mut out);
                let said = p
                    .warnings()
                    .whole
                    .iter()
                    .filter(|(_, w)| w.contains("at exactly (0, 0)"))
                    .count();
                assert_eq!(said, usize::from(zeros == 3), "{m:?}, {zeros} zeros");
                let run = |cfg: &Config, samples: &[Sample]| {
                    let mut p = Pipeline::new(m, cfg, &plan, false);
                    let mut out = Outputs::default();
                    samples.iter().for_each(|s| {
                        p.push(s, &mut out);
                    });
                    p.finish(&mut out);
                    (out.estimates, p.stats(), p.warnings().whole.clone())
                };
                let mut skip = Config::default();
                skip.ekf.skip_zero_fixes = true;
                let (skipped, st, whole) = run(&skip, &samples);
                let kept: Vec<Sample> = samples
                    .iter()
                    .filter(|s| !matches!(s, Sample::Uwb(u) if u.p_world_mm == P2::zeros()))
                    .copied()
                    .collect();
                let (without, _, _) = run(&Config::default(), &kept);
                assert_eq!(st.zeros_skipped, zeros as u64);
                assert_eq!(skipped, without, "{m:?}");
                assert!(whole.iter().all(|(_, w)| !w.contains("(0, 0)")));
            }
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

    /// A VO taken in other axes (`correction.vo_axes`) goes through a wrapper that must
    /// pass on everything the method says: the end of a run over a UWB noisier than β
    /// notes it (`noise_floor::below_noise`) with the axes swapped as without them (the
    /// flight hovers on the diagonal, which the swap leaves where it is).
    #[test]
    fn a_vo_in_other_axes_keeps_the_methods_notes_about_the_run() {
        let plan = [P2::new(1000.0, 1000.0), P2::new(2000.0, 2000.0)];
        let samples = hover(P2::new(1000.0, 1000.0), 300.0, 540, 11);
        let notes = |axes: &str| {
            let mut cfg = Config::from_toml("c", &format!("[correction]\nvo_axes = {axes}\n"))
                .expect("config");
            cfg.correction.beta_mm = 30.0;
            let mut p = Pipeline::new(Method::SelfCorrective, &cfg, &plan, false);
            let mut out = Outputs::default();
            for s in &samples {
                p.push(s, &mut out);
            }
            out.clear();
            p.finish(&mut out);
            out.events
                .iter()
                .filter_map(|e| match &e.kind {
                    EventKind::Warning { message } if message.starts_with("beta = ") => {
                        Some(message.clone())
                    }
                    _ => None,
                })
                .collect::<Vec<_>>()
        };
        let plain = notes(r#"["x", "y"]"#);
        assert_eq!(plain.len(), 1, "the note of a β below the noise: {plain:?}");
        assert_eq!(notes(r#"["y", "x"]"#), plain);
    }

    /// The innovations' consistency (`stream --mavlink`'s warning, `mavlink.uwb_var =
    /// "consistent"`) is reported, once asked for, by every method that filters the UWB,
    /// its two filters' worse for `fusion-direct`'s and `hybrid`'s; never by `vo` or
    /// `uwb`, which filter nothing, nor when not asked for.
    #[test]
    fn every_filtering_method_reports_its_consistency() {
        let cfg = Config::default();
        let plan = [P2::new(1000.0, 0.0), P2::new(2000.0, 0.0)];
        let samples = hover(P2::new(1000.0, 0.0), 70.0, 270, 7);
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
