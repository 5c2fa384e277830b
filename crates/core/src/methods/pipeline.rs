//! [`Pipeline`]: any method behind the input checks every caller needs (SPEC §2, §9),
//! the opening checks of the logs and the checks of them as a whole.

use super::{build, Fuser};
use crate::align::{Estimated, OpeningCheck};
use crate::config::{Config, DelaySetting, Method, VoFrame};
use crate::derive::RateRules;
use crate::filter::Consistency;
use crate::types::{is_length, Event, EventKind, Outputs, Sample, StopRecord, StopSource, P2};
use crate::whole::{Skip, UwbSuspects, Whole, EARLY_EVERY};

/// What the warnings about a clock stepped back say of `time.clock_step`, without the
/// rebase and with it ([`Pipeline::set_clock_rebase`]).
pub(crate) const REBASE_HINTS: [&str; 2] = [
    ", as does time.clock_step = \"rebase\" in `stream`",
    "; time.clock_step = \"rebase\" did not move it: it moves a clock behind both sensors, \
     not a sensor behind a record of its own stamped far ahead (time.glitch_ahead_s) or a \
     sensor alone",
];

/// The sensors' names in messages, indexed by whether the sample is the VO's.
pub(crate) const SENSORS: [&str; 2] = ["UWB", "VO"];

/// A sensor's samples dropped a step back longer than `ekf.gap_s` after its sample
/// accepted at `previous` (s) ([`Pipeline::drop_out_of_order`]). A later drop after
/// another `previous` is another step: a sample was accepted in between. Keyed so, the
/// accepted samples, the hot path, need not touch it.
#[derive(Clone, Copy, Debug, PartialEq)]
enum StepBack {
    /// None.
    None,
    /// One, at `first`: a record out of turn, or the first of a clock gone back.
    Once { previous: f64, first: f64 },
    /// More, and said.
    Said { previous: f64 },
}

/// Counters of the input checks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct InputStats {
    /// Samples accepted.
    pub accepted: u64,
    /// Samples dropped for a non-finite value, or a position beyond
    /// [`crate::types::MAX_LENGTH_MM`] (a logger's number for a failed fix).
    pub non_finite: u64,
    /// Samples dropped for a timestamp before the previous one of the same sensor.
    pub out_of_order: u64,
    /// UWB fixes accepted and skipped for repeating the position of the fix before them
    /// exactly (`ekf.skip_repeats`, beyond SPEC; counted in `accepted` too).
    pub repeats_skipped: u64,
    /// UWB fixes accepted and skipped for lying at exactly (0, 0) (`ekf.skip_zero_fixes`,
    /// beyond SPEC; counted in `accepted` too, not in `repeats_skipped`).
    pub zeros_skipped: u64,
}

/// The warning events of a run besides the dropped input samples (which [`InputStats`]
/// counts): a missed stop, a capped instance, a rotated VO frame, a non-finite estimate
/// dropped. The first [`Warnings::KEPT`] are kept with their time, and those about the
/// run as a whole ([`crate::whole`]: the logs' time bases and length units, records on two
/// clocks; most of the plan's stops missed), and all are counted, so that a caller without
/// an events sink can still say what went wrong.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Warnings {
    /// The first warnings: time (s) and message.
    pub first: Vec<(f64, String)>,
    /// The warnings about the logs as a whole, kept however many came before them: what is
    /// wrong with the whole run is said even when it caused the warnings before it.
    pub whole: Vec<(f64, String)>,
    /// How many there were, both kinds.
    pub total: usize,
}

impl Warnings {
    /// Warnings kept with their message.
    pub const KEPT: usize = 20;

    fn see(&mut self, events: &[Event]) {
        for e in events {
            if let EventKind::Warning { message } = &e.kind {
                if self.first.len() < Self::KEPT {
                    self.first.push((e.t_s, message.clone()));
                }
                self.total += 1;
            }
        }
    }
}

/// Whether method `m` reads the VO (all but the two UWB-only baselines, §8).
fn reads_vo(m: Method) -> bool {
    !matches!(m, Method::Uwb | Method::CtraUwb)
}

/// The [`OpeningCheck`] a [`Pipeline`] running `m` under `cfg` makes, if any, for a
/// method that reads the VO: of the VO frame unless `vo_frame = "estimate"` has fitted it
/// already (for a mirror, and for a rotation when the VO is taken to be in the world
/// frame, `session` false), and of the UWB delay: when that is fixed, of the delay left;
/// when it is an `"auto"` nothing resolved beforehand (a live stream, which has no whole
/// log to look ahead in), an estimate kept for the caller to take on
/// ([`Pipeline::take_estimated_delay`]).
pub fn opening_check(m: Method, cfg: &Config, session: bool) -> Option<OpeningCheck> {
    let reads_vo = reads_vo(m);
    let (c, time) = (&cfg.correction, &cfg.time);
    let mut check = OpeningCheck::new();
    if reads_vo && c.vo_frame != VoFrame::Estimate {
        check = check
            .frame(c.frame_fit_s, c.beta_mm, !session)
            .axes(c.vo_axes);
    }
    if reads_vo {
        let (configured, estimating) = match time.uwb_delay_s {
            DelaySetting::Fixed(d) => (d, false),
            DelaySetting::Auto(_) => (0.0, true),
        };
        check = check.delay(time.delay_check_s, time.max_delay_s, configured, c.beta_mm);
        if estimating {
            check = check.estimating();
        }
    }
    check.pending().then_some(check)
}

/// A method with the input checks every caller needs: a sample with a non-finite value or
/// a position beyond [`crate::types::MAX_LENGTH_MM`] (the CSV readers' and the stream parser's bound too),
/// or with a timestamp before the previous sample of the same sensor, is dropped with a
/// `warning` event and counted, never processed (SPEC §2, §9). Beyond SPEC, the UWB fixes
/// that repeat the fix before them, lie at exactly (0, 0) or jump far away and back are
/// counted and said ([`UwbSuspects`]), and with `ekf.skip_repeats` or
/// `ekf.skip_zero_fixes` the first two are skipped before the method.
pub struct Pipeline {
    fuser: Box<dyn Fuser>,
    last_uwb_t: f64,
    last_vo_t: f64,
    /// Per sensor (UWB, VO): how far its latest step back longer than `gap_s` has got
    /// ([`Pipeline::drop_out_of_order`]).
    stepped_back: [StepBack; 2],
    /// Per sensor: samples dropped behind a step back already said, not warned one by one.
    unsaid: [u64; 2],
    /// Whether the caller moves stepped clocks (`time.clock_step = "rebase"`), for the
    /// warnings ([`Pipeline::set_clock_rebase`]).
    clock_rebase: bool,
    gap_s: f64,
    stats: InputStats,
    opening: Option<OpeningCheck>,
    /// What the opening check estimated of an unresolved `"auto"` UWB delay, kept when
    /// the check is done, until taken ([`Pipeline::take_estimated_delay`]).
    estimated_delay: Option<Estimated>,
    /// A second estimate of the UWB delay left, over a later window
    /// ([`Pipeline::recheck_delay`]): kept until what it found is taken.
    recheck: Option<OpeningCheck>,
    warnings: Warnings,
    /// What the accepted samples say as a whole ([`Whole`]: their time bases and length
    /// units, samples behind the other sensor's), when the method reads the VO: checked as
    /// they come, and at the end.
    whole: Option<Whole>,
    /// The UWB fixes that repeat the one before them, lie at (0, 0) or jump away and back
    /// (beyond SPEC), for every method.
    suspects: UwbSuspects,
}

impl Pipeline {
    /// A pipeline running method `m`, with its [`opening_check`].
    pub fn new(m: Method, cfg: &Config, plan: &[P2], session: bool) -> Self {
        Self {
            fuser: build(m, cfg, plan, session),
            last_uwb_t: f64::NEG_INFINITY,
            last_vo_t: f64::NEG_INFINITY,
            stepped_back: [StepBack::None; 2],
            unsaid: [0; 2],
            clock_rebase: false,
            gap_s: cfg.ekf.gap_s,
            stats: InputStats::default(),
            opening: opening_check(m, cfg, session),
            estimated_delay: None,
            recheck: None,
            warnings: Warnings::default(),
            whole: reads_vo(m).then(|| Whole::new(plan, cfg.ekf.gap_s)),
            suspects: UwbSuspects::new(&cfg.ekf),
        }
    }

    /// The warnings so far, besides the dropped samples.
    pub fn warnings(&self) -> &Warnings {
        &self.warnings
    }

    /// What the opening check found of an unresolved `"auto"` UWB delay over its window
    /// ([`opening_check`]), once that has closed: the delay, nothing yet (the window then
    /// doubles), or nothing. Taken once. Never for a method that does not read the VO,
    /// or with no window (`time.delay_check_s = 0`).
    pub fn take_estimated_delay(&mut self) -> Option<Estimated> {
        self.estimated_delay
            .take()
            .or_else(|| self.opening.as_mut().and_then(OpeningCheck::take_estimated))
    }

    /// Estimates the UWB delay left in the samples from the next one on, over `span_s`
    /// seconds (a window with too little motion, or a loose estimate, doubled as the
    /// opening check's), within ±`max_lag_s`, held to β = `beta_mm`: for a live `"auto"`
    /// that has taken on its first estimate ([`crate::stream::StreamEngine`]). What it
    /// finds is taken with [`Pipeline::take_rechecked_delay`].
    pub fn recheck_delay(&mut self, span_s: f64, max_lag_s: f64, beta_mm: f64) {
        let check = OpeningCheck::new()
            .delay(span_s, max_lag_s, 0.0, beta_mm)
            .estimating();
        self.recheck = check.pending().then_some(check);
    }

    /// What [`Pipeline::recheck_delay`] found, once its window has closed (a window that
    /// doubles says so, and the check goes on). Taken once; the check is dropped when it
    /// is done.
    pub fn take_rechecked_delay(&mut self) -> Option<Estimated> {
        let c = self.recheck.as_mut()?;
        let found = c.take_estimated();
        if !c.pending() {
            self.recheck = None;
        }
        found
    }

    /// Tells the pipeline that its caller follows a clock stepped back
    /// (`time.clock_step = "rebase"`, [`crate::stream::StreamEngine`]), so that a step it
    /// still has to drop samples for is said as one the rebase did not take.
    pub fn set_clock_rebase(&mut self, on: bool) {
        self.clock_rebase = on;
    }

    /// What the warnings about a clock stepped back say of `time.clock_step`.
    fn rebase_hint(&self) -> &'static str {
        REBASE_HINTS[usize::from(self.clock_rebase)]
    }

    /// The time of the latest UWB sample accepted (−∞ before the first).
    pub fn last_uwb_t(&self) -> f64 {
        self.last_uwb_t
    }

    /// Counts and reports a sample at `t_s`, of the VO when `vo` and else of the UWB,
    /// dropped because that sensor's previous sample was at `previous_t_s`, later (SPEC §2:
    /// non-decreasing times per sensor). [`push`] does it; so does a caller that holds
    /// samples before pushing them ([`crate::stream::StreamEngine`] applying the sensors'
    /// delays).
    ///
    /// Two samples in a row a step back longer than `ekf.gap_s` are more than a record
    /// out of turn: the sensor's clock went back (a device clock that restarted, as a
    /// rebooted T265's may), and every sample of it is dropped until its times pass the
    /// one before the step, which may be the rest of the flight. That is said once per
    /// step, at the second sample, in a warning about the run as a whole, with what to do.
    ///
    /// [`push`]: Self::push
    pub fn drop_out_of_order(&mut self, vo: bool, t_s: f64, previous_t_s: f64, out: &mut Outputs) {
        self.stats.out_of_order += 1;
        let sensor = SENSORS[usize::from(vo)];
        let step = &mut self.stepped_back[usize::from(vo)];
        if matches!(*step, StepBack::Said { previous } if previous == previous_t_s) {
            // Said already, with what follows: counted, and their number said at the end,
            // not a warning a sample (200 a second of a VO lost for the rest of a flight).
            self.unsaid[usize::from(vo)] += 1;
            return;
        }
        out.event(
            t_s,
            EventKind::Warning {
                message: format!(
                    "{sensor} sample at {t_s:.6} s before the previous one at {previous_t_s:.6} s dropped"
                ),
            },
        );
        match *step {
            StepBack::Once { previous, first } if previous == previous_t_s => {
                let first_t_s = first;
                *step = StepBack::Said { previous };
                self.say_whole(
                    t_s,
                    format!(
                        "the {sensor}'s clock went back by {:.3} s, from {previous_t_s:.6} to {first_t_s:.6} s: its samples are dropped until their times pass {previous_t_s:.6} s (SPEC §2); a device clock that restarted (a T265 rebooted) does this, and stamping both sensors on the companion computer's clock avoids it (examples/bridge){}; the samples dropped after this one are counted, not warned one by one",
                        previous_t_s - first_t_s,
                        self.rebase_hint(),
                    ),
                    out,
                );
            }
            _ if previous_t_s - t_s > self.gap_s => {
                *step = StepBack::Once {
                    previous: previous_t_s,
                    first: t_s,
                };
            }
            _ => {}
        }
    }

    /// Checks and processes one sample; returns whether it was accepted.
    pub fn push(&mut self, s: &Sample, out: &mut Outputs) -> bool {
        // A position within the bound is finite too: one comparison a coordinate, as
        // `is_finite` costs.
        let within = |p: &P2| p.iter().all(|&v| is_length(v));
        let usable = match s {
            Sample::Uwb(u) => u.t_s.is_finite() && within(&u.p_world_mm),
            Sample::Vo(v) => {
                v.t_s.is_finite()
                    && within(&v.p_vo_mm)
                    && v.yaw_rad.is_none_or(f64::is_finite)
                    && v.platform_yaw_rad.is_none_or(f64::is_finite)
            }
        };
        if !usable {
            self.stats.non_finite += 1;
            let t = if s.t_s().is_finite() {
                s.t_s()
            } else {
                self.last_uwb_t.max(self.last_vo_t).max(0.0)
            };
            let p = match s {
                Sample::Uwb(u) => u.p_world_mm,
                Sample::Vo(v) => v.p_vo_mm,
            };
            let message = if p.iter().all(|v| v.is_finite()) && !within(&p) {
                "sample with a position beyond ±1e15 mm dropped (a logger's value for a failed fix?)"
            } else {
                "sample with a non-finite value dropped"
            };
            out.event(
                t,
                EventKind::Warning {
                    message: message.into(),
                },
            );
            return false;
        }
        let last = match s {
            Sample::Uwb(_) => &mut self.last_uwb_t,
            Sample::Vo(_) => &mut self.last_vo_t,
        };
        let previous = *last;
        if s.t_s() < previous {
            self.drop_out_of_order(matches!(s, Sample::Vo(_)), s.t_s(), previous, out);
            return false;
        }
        *last = s.t_s();
        self.stats.accepted += 1;
        if let Sample::Uwb(u) = s {
            let skip = self.suspects.see(u.p_world_mm, u.t_s == previous);
            if self.suspects.fixes().is_multiple_of(EARLY_EVERY as u64) {
                self.say_suspects(u.t_s, out);
            }
            // No fix, or no new fix: no method sees it, nor do the checks of the logs.
            match skip {
                Some(Skip::Zero) => self.stats.zeros_skipped += 1,
                Some(Skip::Repeat) => self.stats.repeats_skipped += 1,
                None => {}
            }
            if skip.is_some() {
                return true;
            }
        }
        let before = out.events.len();
        let whole = self.whole.as_mut().is_some_and(|w| w.push(s));
        if let Some(c) = self.opening.as_mut() {
            let w = c.push(s);
            if !c.pending() {
                // Checked: nothing more to do per sample.
                self.estimated_delay = c.take_estimated();
                self.opening = None;
            }
            for message in w {
                out.event(s.t_s(), EventKind::Warning { message });
            }
        }
        if let Some(c) = self.recheck.as_mut() {
            // An estimating check: it says nothing, it keeps what it finds (and a done
            // one ignores the sample) until it is taken.
            c.push(s);
        }
        self.fuser.push(s, out);
        self.warnings.see(&out.events[before..]);
        if whole {
            self.say_whole_now(s.t_s(), out);
        }
        true
    }

    /// Emits what [`Whole::push`] had to say.
    #[cold]
    #[inline(never)]
    fn say_whole_now(&mut self, t: f64, out: &mut Outputs) {
        for message in self.whole.as_mut().map(Whole::said).unwrap_or_default() {
            self.say_whole(t, message, out);
        }
    }

    /// Emits [`UwbSuspects::warnings`], if they have something to say (each once).
    #[cold]
    #[inline(never)]
    fn say_suspects(&mut self, t: f64, out: &mut Outputs) {
        for message in self.suspects.warnings() {
            self.say_whole(t, message, out);
        }
    }

    /// Emits a warning about the run as a whole, kept in [`Warnings::whole`].
    fn say_whole(&mut self, t: f64, message: String, out: &mut Outputs) {
        self.warnings.whole.push((t, message.clone()));
        self.warnings.total += 1;
        out.event(t, EventKind::Warning { message });
    }

    /// Ends the data.
    pub fn finish(&mut self, out: &mut Outputs) {
        let before = out.events.len();
        let t = self.last_uwb_t.max(self.last_vo_t).max(0.0);
        for message in self
            .opening
            .take()
            .map(|mut c| c.finish())
            .unwrap_or_default()
        {
            out.event(t, EventKind::Warning { message });
        }
        // A delay found at the end of the data would apply to nothing.
        self.recheck = None;
        self.fuser.finish(out);
        self.warnings.see(&out.events[before..]);
        // At the end every stop of the plan has its record, missed or not.
        let records = self.fuser.stops();
        let stops = records.len();
        let missed = records
            .iter()
            .filter(|s| s.source == StopSource::Missed)
            .count();
        let unsaid = (0..2).filter(|&k| self.unsaid[k] > 0).map(|k| {
            format!(
                "{} more {} samples were dropped behind its clock's step back, counted and \
                 not warned one by one{}",
                self.unsaid[k],
                SENSORS[k],
                self.rebase_hint()
            )
        });
        let unsaid: Vec<String> = unsaid.collect();
        let suspects = self.suspects.warnings();
        let most_missed = (missed >= 2 && 2 * missed >= stops).then(|| {
            format!(
                "{missed} of the plan's {stops} stops were missed: a plan in another frame, \
                 unit or order than the flight's, one whose stops lie more than γ from where \
                 the drone hovered, or logs that do not cover the flight, miss most of them; \
                 `scfuse inspect --plan` says how close the UWB comes to each stop, how far \
                 from it the drone hovered, and how many it reaches in the plan's order"
            )
        });
        for message in self
            .whole
            .take()
            .map(|w| w.warnings())
            .unwrap_or_default()
            .into_iter()
            .chain(unsaid)
            .chain(suspects)
            .chain(most_missed)
            .chain(self.fuser.run_notes())
        {
            self.say_whole(t, message, out);
        }
    }

    /// The stops resolved so far.
    pub fn stops(&self) -> &[StopRecord] {
        self.fuser.stops()
    }

    /// VO restarts requested.
    pub fn restarts(&self) -> usize {
        self.fuser.restarts()
    }

    /// What the rate rules beyond SPEC did to the UWB filter's measurements.
    pub fn rate_rules(&self) -> RateRules {
        self.fuser.rate_rules()
    }

    /// [`Fuser::track_consistency`] (beyond SPEC; `stream` asks for it when it sends the
    /// covariance over MAVLink).
    pub fn track_consistency(&mut self) {
        self.fuser.track_consistency();
    }

    /// [`Fuser::consistency`].
    pub fn consistency(&self) -> Option<Consistency> {
        self.fuser.consistency()
    }

    /// [`Fuser::vo_anchor_var`].
    pub fn vo_anchor_var(&self) -> Option<(f64, usize)> {
        self.fuser.vo_anchor_var()
    }

    /// The input counters.
    pub fn stats(&self) -> InputStats {
        self.stats
    }

    /// The method.
    pub fn method(&self) -> Method {
        self.fuser.method()
    }
}
