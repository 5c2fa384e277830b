//! Real-time records (SPEC §13 `scfuse stream`): one record a line, NDJSON or CSV, parsed
//! without panics, run through the same [`Pipeline`] as file replay, and formatted back as
//! NDJSON. The caller owns the transport (stdin, UDP), the clock and the sinks.

use crate::align::{millis, Estimated, OpeningCheck};
use crate::config::{ClockStep, DelaySetting};
use crate::methods::{Pipeline, SENSORS};
use crate::types::{EventKind, Outputs, Sample};
use crate::{Config, P2};

mod clock;
mod record;
mod reorder;

use clock::ClockRebase;
pub use record::{estimate_json, parse_line, sample_json, Line, MAX_LINE_BYTES};
use reorder::Reorder;
pub use reorder::MAX_HELD;

/// Counters of a stream (what the summary reports).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StreamStats {
    /// Lines seen (records, skips, malformed, oversize).
    pub lines: u64,
    /// Records parsed.
    pub records: u64,
    /// Records accepted by the pipeline.
    pub accepted: u64,
    /// Lines that did not parse.
    pub malformed: u64,
    /// Lines over the size cap.
    pub oversize: u64,
    /// Records the pipeline dropped (time going backwards, non-finite values).
    pub rejected: u64,
    /// Estimates produced.
    pub estimates: u64,
    /// Events produced.
    pub events: u64,
}

/// Where `time.uwb_delay_s = "auto"` is in a stream (beyond SPEC, whose `"auto"` looks at
/// the whole log; [`StreamEngine`]).
#[derive(Clone, Copy, Debug, PartialEq)]
enum LiveDelay {
    /// A fixed delay, or the estimate taken on and caught up with.
    Off,
    /// Waiting for the opening check's estimate.
    Pending,
    /// The estimate `d` (s) taken on: a UWB record whose corrected time is before `until`,
    /// the latest UWB sample fused before it, is dropped and counted.
    CatchUp { d: f64, until: f64, dropped: u64 },
}

/// The UWB delay a live `"auto"` has taken on.
#[derive(Clone, Copy, Debug)]
struct Taken {
    /// The delay (s).
    delay_s: f64,
    /// The standard error (s) of the estimate it was taken from: the first window's, or
    /// that of the recheck that moved it there.
    standard_error_s: f64,
    /// When it was taken on (s).
    at_s: f64,
}

impl Taken {
    /// The delay to take on (s) when the recheck `r` finds enough of this one left: what
    /// it finds has moved from this delay, this being itself an estimate off by its own
    /// error ([`crate::align::Delay::moved_from`]); it is tight
    /// ([`crate::align::Delay::tight`]); and the sum is within ±`max_delay_s`. `None`
    /// leaves the delay as it is.
    fn moved_by(&self, r: &crate::align::Delay, beta_mm: f64, max_delay_s: f64) -> Option<f64> {
        let total = self.delay_s + r.uwb_delay_s;
        // `r` is what is left of this delay: it moved from none.
        (r.moved_from(0.0, self.standard_error_s, beta_mm)
            && r.tight(beta_mm)
            && total.abs() <= max_delay_s)
            .then_some(total)
    }

    /// The delay `d` estimated, taken on at `t` (s).
    fn from(d: crate::align::Delay, t: f64) -> Self {
        Self {
            delay_s: d.uwb_delay_s,
            // A delay taken on is tight, so it has a standard error.
            standard_error_s: d.standard_error_s.unwrap_or(0.0),
            at_s: t,
        }
    }
}

/// A live `"auto"` delay's recheck under way ([`StreamEngine::take_on_recheck`]).
#[derive(Clone, Copy, Debug)]
struct Recheck {
    /// The delay it checks.
    taken: Taken,
    /// When this recheck's window began (s).
    from: f64,
}

/// The stream engine: a [`Pipeline`] fed line by line. With the sensors' delays of
/// `cfg.time` and `time.arrival_jitter_s` at 0 (the defaults), each record goes to the
/// pipeline as it comes; otherwise through a reorder (`Reorder`) that subtracts the delays
/// and merges the sensors on the corrected times as replay does ([`crate::run::merged`]).
///
/// An estimated UWB delay (`"auto"`), which replay takes from the whole log, is estimated
/// live over the first `time.delay_check_s` seconds (the opening check's window, for a
/// method that reads the VO; a window with too little motion to correlate, or whose
/// estimate is too loose to take on, is said once, and doubled until one is enough) and taken on from there, with a `delay_estimate`
/// event as replay's; until then it is 0. From then on records go through the reorder
/// with it. The UWB records that it puts before the latest UWB sample already fused
/// (those of the delay's length, for a UWB found late) are dropped, counted and said in
/// one warning. A method that does not read the VO has no such check, and its delay
/// stays 0. The delay taken on is checked again over each next twice the window, to the
/// end of the stream, and moved when what it leaves matters.
pub struct StreamEngine {
    pipeline: Pipeline,
    reorder: Option<Reorder>,
    /// `time.clock_step = "rebase"`.
    rebase: Option<ClockRebase>,
    /// `time.uwb_delay_s = "auto"`.
    live_delay: LiveDelay,
    /// Whether a window of the live delay estimate has found nothing to take on (said
    /// once).
    delay_tried: bool,
    /// The recheck of the live delay taken on, from the first estimate to the end of
    /// the stream ([`StreamEngine::take_on_recheck`]).
    rechecking: Option<Recheck>,
    /// `time.delay_check_s` and `time.max_delay_s`, for the recheck.
    delay_check_s: f64,
    max_delay_s: f64,
    /// β (mm), for what the live delay estimate says.
    beta_mm: f64,
    /// The sensors' other delay settings, for the reorder an estimate starts.
    vo_delay_s: f64,
    jitter_s: f64,
    /// `time.glitch_ahead_s` (0: off).
    glitch_ahead_s: f64,
    /// The latest stamp of the records passed on, and a record stamped too far ahead of
    /// it, waiting for the next record ([`StreamEngine::screen`]).
    latest_t: f64,
    suspect: Option<Sample>,
    out: Outputs,
    stats: StreamStats,
    last_t: f64,
    last_vo_yaw: Option<f64>,
    last_z: Option<f64>,
    warned_full: bool,
    /// `correction.vo_axes`, for the latest VO yaw in the world's axes.
    vo_axes: crate::config::VoAxes,
    /// With the covariance sent (MAVLink, [`StreamEngine::watch_covariance`]): whether
    /// the variance sent for filtered UWB is the EKF's P (`mavlink.uwb_var = "p"`) and
    /// the VO's the configured one, and whether each has been said to understate the
    /// error.
    covariance: Option<CovarianceWatch>,
}

/// [`StreamEngine::watch_covariance`]'s state.
#[derive(Clone, Copy, Debug)]
struct CovarianceWatch {
    sends_p: bool,
    said: bool,
    /// `mavlink.vo_var = "configured"`: the variance sent for the VO (mm² per axis).
    vo_configured_mm2: Option<f64>,
    vo_said: bool,
}

/// The consistency ratio ([`crate::filter::Consistency`]) past which `stream` says that the
/// EKF's P it sends understates the filtered UWB's error: innovations ten times their
/// predicted variance, P's standard deviation about a third of what the data show.
pub const COVARIANCE_RATIO_SAID: f64 = 10.0;

/// How many times the configured VO variance (`mavlink.vo_var_m2`) the variance of the stop
/// estimates that correct the VO must exceed before `stream` says that the configured one
/// understates the VO's error: 1.4 times its standard deviation, which neither case of the
/// simulated laboratory reaches with the default (`tests/it/stream.rs`).
pub const VO_VAR_RATIO_SAID: f64 = 2.0;

/// The hovers that must have measured that variance first (the first ones lean on the
/// within-hover scatter: [`crate::noise_floor::PRIOR_DIFFERENCES`]).
pub const VO_VAR_HOVERS_SAID: usize = 5;

impl StreamEngine {
    /// An engine running `cfg.method` over `plan`.
    pub fn new(cfg: &Config, plan: &[P2], session: bool) -> Self {
        let (du, dv, j) = (
            cfg.time.uwb_delay(),
            cfg.time.vo_delay_s,
            cfg.time.arrival_jitter_s,
        );
        // An "auto" delay reaches the pipeline unresolved: its opening check estimates it.
        let auto = matches!(cfg.time.uwb_delay_s, DelaySetting::Auto(_));
        let mut pipeline = Pipeline::new(cfg.method, cfg, plan, session);
        pipeline.set_clock_rebase(cfg.time.clock_step == ClockStep::Rebase);
        Self {
            pipeline,
            reorder: (du != 0.0 || dv != 0.0 || j > 0.0).then(|| Reorder::new(du, dv, j)),
            rebase: (cfg.time.clock_step == ClockStep::Rebase)
                .then(|| ClockRebase::new(cfg.ekf.gap_s)),
            live_delay: if auto {
                LiveDelay::Pending
            } else {
                LiveDelay::Off
            },
            delay_tried: false,
            rechecking: None,
            delay_check_s: cfg.time.delay_check_s,
            max_delay_s: cfg.time.max_delay_s,
            beta_mm: cfg.correction.beta_mm,
            vo_delay_s: dv,
            jitter_s: j,
            glitch_ahead_s: cfg.time.glitch_ahead_s,
            latest_t: f64::NEG_INFINITY,
            suspect: None,
            out: Outputs::default(),
            stats: StreamStats::default(),
            last_t: 0.0,
            last_vo_yaw: None,
            last_z: None,
            warned_full: false,
            vo_axes: cfg.correction.vo_axes,
            covariance: None,
        }
    }

    /// The estimates' variances go to the autopilot (`--mavlink`): estimate from here on
    /// how consistent the filter's innovations are with its P and R
    /// ([`crate::filter::Consistency`]; the estimates are unchanged), and, while the
    /// variance sent for filtered UWB is P (`mavlink.uwb_var = "p"`, SPEC §13), say once
    /// when they run more than [`COVARIANCE_RATIO_SAID`] times what P and R predict, after
    /// [`crate::filter::Consistency::TAU_S`] of updates. While the VO's is the configured
    /// one (`mavlink.vo_var = "configured"`), say once when the stop estimates that
    /// correct the VO scatter by [`VO_VAR_RATIO_SAID`] times it, over
    /// [`VO_VAR_HOVERS_SAID`] hovers or more.
    pub fn watch_covariance(&mut self, m: &crate::config::MavlinkConfig) {
        self.pipeline.track_consistency();
        self.covariance = Some(CovarianceWatch {
            sends_p: m.uwb_var == crate::config::UwbVar::P,
            said: false,
            vo_configured_mm2: (m.vo_var == crate::config::VoVar::Configured)
                .then_some(m.vo_var_m2 * 1e6),
            vo_said: false,
        });
    }

    /// [`StreamEngine::watch_covariance`]'s checks, after a UWB sample.
    fn check_covariance(&mut self) {
        self.check_vo_variance();
        let Some(w) = self.covariance.filter(|w| w.sends_p && !w.said) else {
            return;
        };
        let Some(c) = self.pipeline.consistency() else {
            return;
        };
        let ratio = c.ratio().unwrap_or(0.0);
        if c.span_s() < crate::filter::Consistency::TAU_S || ratio <= COVARIANCE_RATIO_SAID {
            return;
        }
        self.covariance = Some(CovarianceWatch { said: true, ..w });
        self.warn(format!(
            "the UWB filter's x-y innovations run {ratio:.0} times the variance its P and R \
             predict (a mean over about the last {:.0} s): the position variance sent over \
             MAVLink for filtered UWB, the EKF's P (SPEC §13), understates its error about \
             {:.0}-fold in standard deviation, or more; set mavlink.uwb_var = \"consistent\" \
             to send P scaled to the innovations plus the lag they show, or floor it on \
             the autopilot (ArduPilot VISO_POS_M_NSE, PX4 EKF2_EVP_NOISE)",
            crate::filter::Consistency::TAU_S,
            ratio.sqrt()
        ));
    }

    /// [`StreamEngine::watch_covariance`]'s check of the VO's configured variance.
    fn check_vo_variance(&mut self) {
        let Some(w) = self.covariance.filter(|w| !w.vo_said) else {
            return;
        };
        let Some(configured) = w.vo_configured_mm2 else {
            return;
        };
        let Some((var, hovers)) = self.pipeline.vo_anchor_var() else {
            return;
        };
        if hovers < VO_VAR_HOVERS_SAID || var <= VO_VAR_RATIO_SAID * configured {
            return;
        }
        self.covariance = Some(CovarianceWatch { vo_said: true, ..w });
        self.warn(format!(
            "the stop estimates that correct the VO scatter by σ_m ≈ {:.1} mm per axis over \
             the last {hovers} hovers (the hover means of the mutual error, one hover to the \
             next), {:.1} times the {:.1} mm of mavlink.vo_var_m2 sent while the VO is the \
             source: after a correction the VO errs by up to about that; set \
             mavlink.vo_var = \"consistent\" to send it, or raise vo_var_m2",
            var.sqrt(),
            (var / configured).sqrt(),
            configured.sqrt()
        ));
    }

    /// With sensor delays or an arrival jitter, the longest a record waits for the other
    /// sensor's (s of data time): |d_uwb − d_vo| + J, and one record more. `None` when
    /// each record goes to the pipeline as it comes.
    pub fn hold_s(&self) -> Option<f64> {
        self.reorder
            .as_ref()
            .map(|r| (r.uwb_delay_s - r.vo_delay_s).abs() + r.jitter_s)
    }

    /// Records held, their turn not yet come.
    pub fn held(&self) -> usize {
        self.reorder.as_ref().map_or(0, Reorder::len) + usize::from(self.suspect.is_some())
    }

    /// Gives the pipeline one sample, in turn.
    fn feed(&mut self, s: Sample) {
        if self.pipeline.push(&s, &mut self.out) {
            self.stats.accepted += 1;
            self.last_t = self.last_t.max(s.t_s());
            if self.live_delay == LiveDelay::Pending {
                self.take_on_delay();
            }
            if self.rechecking.is_some() {
                self.take_on_recheck();
            }
            match s {
                Sample::Vo(v) => {
                    let yaw = v.yaw_rad.map(|y| self.vo_axes.yaw(y));
                    self.last_vo_yaw = yaw.or(self.last_vo_yaw);
                    self.last_z = v.z_mm.or(self.last_z);
                }
                Sample::Uwb(u) => {
                    self.last_z = u.z_mm.or(self.last_z);
                    self.check_covariance();
                }
            }
        } else {
            self.stats.rejected += 1;
        }
    }

    /// `"auto"`: takes on the delay the opening check estimated, once it has.
    #[cold]
    fn take_on_delay(&mut self) {
        let Some(estimate) = self.pipeline.take_estimated_delay() else {
            return;
        };
        let t = self.last_t;
        let d = match estimate {
            Estimated::Delay(d) => d,
            // Said at the first window only: the tries after it are silent until one finds
            // the delay or the last fails.
            Estimated::NotYet {
                seen_s,
                next_s,
                loose,
            } => {
                if !self.delay_tried {
                    self.delay_tried = true;
                    let found = match loose {
                        None => format!(
                            "not estimated over the stream's first {seen_s:.0} s (too little \
                             overlap or speed variation)"
                        ),
                        Some(d) => format!(
                            "estimated at {:.3}{} s over the stream's first {seen_s:.0} s, too \
                             loosely to take on ({}, and it is within {} of them of none)",
                            d.uwb_delay_s,
                            crate::align::plus_minus(d.standard_error_s),
                            d.looseness(self.beta_mm),
                            crate::align::DELAY_WARN_Z
                        ),
                    };
                    self.warn_at(
                        t,
                        format!(
                            "uwb delay {found}; using 0 s until it is, trying again over the \
                             first {next_s:.0} s, and so on, the window doubled each time"
                        ),
                    );
                }
                return;
            }
            Estimated::Never { seen_s } => {
                self.live_delay = LiveDelay::Off;
                let message = if self.delay_tried {
                    format!(
                        "uwb delay still not estimated over the stream's first {seen_s:.0} s, \
                         {} samples, the most its check holds; using 0 s from here on",
                        OpeningCheck::MAX_SAMPLES
                    )
                } else {
                    format!(
                        "uwb delay not estimated over the stream's first {seen_s:.0} s (too \
                         little overlap or speed variation); using 0 s"
                    )
                };
                return self.warn_at(t, message);
            }
        };
        self.out.event(
            t,
            EventKind::DelayEstimate {
                uwb_delay_s: d.uwb_delay_s,
                correlation: d.correlation,
                standard_error_s: d.standard_error_s,
            },
        );
        self.apply_delay(d.uwb_delay_s);
        self.recheck(Taken::from(d, t), t);
    }

    /// Checks the UWB delay `taken` from `t` (s) over the next twice the opening window,
    /// on the samples it now delays ([`Pipeline::recheck_delay`]).
    fn recheck(&mut self, taken: Taken, t: f64) {
        self.pipeline
            .recheck_delay(2.0 * self.delay_check_s, self.max_delay_s, self.beta_mm);
        self.rechecking = Some(Recheck { taken, from: t });
    }

    /// Moves the stream onto the UWB delay `d_s`: what the reorder holds on the old
    /// delays goes now, then the new delay holds, and the UWB records it puts before the
    /// latest UWB sample fused are dropped ([`LiveDelay::CatchUp`]).
    fn apply_delay(&mut self, d_s: f64) {
        self.live_delay = LiveDelay::Off;
        while let Some(s) = self.reorder.as_mut().and_then(|r| r.release(true)) {
            self.feed(s);
        }
        self.reorder = Some(Reorder::new(d_s, self.vo_delay_s, self.jitter_s));
        self.live_delay = LiveDelay::CatchUp {
            d: d_s,
            until: self.pipeline.last_uwb_t(),
            dropped: 0,
        };
    }

    /// `"auto"`, beyond the first estimate: the delay each recheck finds left in the
    /// samples. One that matters as the delay warning holds it
    /// ([`crate::align::Delay::matters`]: told from none by 3.5 standard errors, β/2 or
    /// more between the sensors) and is tight ([`crate::align::Delay::tight`]) is added
    /// to the delay taken on, said, and another `delay_estimate` event gives the sum;
    /// anything less leaves the delay as it is, silently. Either way the next recheck
    /// begins, over the next window ([`StreamEngine::recheck`]), for as long as the stream
    /// goes on: a UWB whose latency changes during the flight, once or again, or a first
    /// window whose motion told the delay poorly, is followed so.
    #[cold]
    fn take_on_recheck(&mut self) {
        let Some(found) = self.pipeline.take_rechecked_delay() else {
            return;
        };
        let Some(Recheck { taken, from }) = self.rechecking else {
            return;
        };
        let t = self.last_t;
        let r = match found {
            Estimated::Delay(r) => r,
            // The window doubles; the check goes on.
            Estimated::NotYet { .. } => return,
            // Too little motion over the longest window: a fresh one from here.
            Estimated::Never { .. } => return self.recheck(taken, t),
        };
        let Some(total) = taken.moved_by(&r, self.beta_mm, self.max_delay_s) else {
            return self.recheck(taken, t);
        };
        let combined = r.combined_error_s(taken.standard_error_s);
        self.warn_at(
            t,
            format!(
                "uwb delay moved: the {} s taken on at {:.0} s leaves {:.3}{} s over the \
                 {:.0} s from {from:.0} s ({} with the error of the delay taken on; their \
                 speed profiles correlate best at that lag, at {:.2}; {:.0} mm between two \
                 samples of the same moment at the VO's top speed); taking on {} s from here",
                millis(taken.delay_s),
                taken.at_s,
                r.uwb_delay_s,
                crate::align::plus_minus(r.standard_error_s),
                t - from,
                crate::align::plus_minus(combined).trim_start(),
                r.correlation,
                r.apart_mm(r.uwb_delay_s),
                millis(total)
            ),
        );
        self.out.event(
            t,
            EventKind::DelayEstimate {
                uwb_delay_s: total,
                correlation: r.correlation,
                standard_error_s: r.standard_error_s,
            },
        );
        self.apply_delay(total);
        self.recheck(
            Taken {
                delay_s: total,
                ..Taken::from(r, t)
            },
            t,
        );
    }

    /// Beyond SPEC, `time.glitch_ahead_s` (X): a record stamped more than X ahead of every
    /// record before it, or the first record of the stream, waits for the next record.
    /// Records come in stamp order (within the arrival jitter J), so a next record more
    /// than max(X, J) earlier shows the one held to be a glitch: it is dropped and warned
    /// about, where it would otherwise turn every later record of its sensor into a
    /// backwards step (SPEC §2). Otherwise the sensors resumed after a pause (or the
    /// stream began), and it goes on first. Records in stamp order are passed on in the
    /// same order either way.
    fn screen(&mut self, s: Sample) {
        if let Some(held) = self.suspect.take() {
            // The arrival jitter is the reorder's (a jitter always has one).
            let jitter = self.reorder.as_ref().map_or(0.0, |r| r.jitter_s);
            let margin = self.glitch_ahead_s.max(jitter);
            if s.t_s() >= held.t_s() - margin {
                self.pass(held);
            } else {
                self.stats.rejected += 1;
                let name = SENSORS[usize::from(matches!(held, Sample::Vo(_)))];
                let (t, next) = (held.t_s(), s.t_s());
                self.warn(format!(
                    "{name} record at {t:.6} s dropped as a glitch: the next record came \
                     {:.3} s earlier, at {next:.6} s (time.glitch_ahead_s)",
                    t - next
                ));
            }
        }
        let ahead = !self.latest_t.is_finite() || s.t_s() > self.latest_t + self.glitch_ahead_s;
        if self.glitch_ahead_s > 0.0 && ahead {
            self.suspect = Some(s);
            return;
        }
        self.pass(s);
    }

    fn pass(&mut self, s: Sample) {
        if let Some(r) = self.rebase.as_mut() {
            r.passed(&s);
        }
        self.latest_t = self.latest_t.max(s.t_s());
        self.record(s);
    }

    /// A record: to the pipeline, or held and what is due released.
    fn record(&mut self, s: Sample) {
        if let (LiveDelay::CatchUp { d, until, dropped }, Sample::Uwb(u)) =
            (&mut self.live_delay, &s)
        {
            if u.t_s - *d < *until {
                *dropped += 1;
                self.stats.rejected += 1;
                return;
            }
            let n = *dropped;
            self.live_delay = LiveDelay::Off;
            if n > 0 {
                self.warn(format!(
                    "{n} UWB records dropped as the estimated delay took effect: the delay put \
                     them before the latest UWB sample fused"
                ));
            }
        }
        let Some(r) = self.reorder.as_mut() else {
            return self.feed(s);
        };
        let vo = matches!(s, Sample::Vo(_));
        if let Err((t, previous)) = r.hold(s) {
            self.stats.rejected += 1;
            return self
                .pipeline
                .drop_out_of_order(vo, t, previous, &mut self.out);
        }
        let full = r.len() > MAX_HELD;
        while let Some(s) = self.reorder.as_mut().and_then(|r| r.release(false)) {
            self.feed(s);
        }
        if full {
            if let Some(s) = self.reorder.as_mut().and_then(|r| r.release(true)) {
                self.feed(s);
            }
            if !std::mem::replace(&mut self.warned_full, true) {
                self.warn(format!(
                    "more than {MAX_HELD} records held for the sensors' delays; the \
                     earliest are released before their turn"
                ));
            }
        }
    }

    fn warn(&mut self, msg: String) {
        self.warn_at(self.last_t, msg);
    }

    fn warn_at(&mut self, t_s: f64, msg: String) {
        self.out.event(t_s, EventKind::Warning { message: msg });
    }

    fn tally(&mut self) -> &Outputs {
        self.stats.estimates += self.out.estimates.len() as u64;
        self.stats.events += self.out.events.len() as u64;
        &self.out
    }

    /// Processes one line; returns what it produced (valid until the next call).
    pub fn push_line(&mut self, bytes: &[u8]) -> &Outputs {
        self.out.clear();
        self.stats.lines += 1;
        match parse_line(bytes) {
            Ok(Line::Skip) => {}
            Ok(Line::Record(s)) => {
                self.stats.records += 1;
                let s = match self.rebase.as_mut().map(|r| r.apply(s)) {
                    None => s,
                    Some((s, warning)) => {
                        if let Some(w) = warning {
                            self.warn_at(s.t_s(), w);
                        }
                        s
                    }
                };
                self.screen(s);
            }
            Err(e) => {
                self.stats.malformed += 1;
                let n = self.stats.lines;
                self.warn(format!("malformed record on input line {n} skipped: {e}"));
            }
        }
        self.tally()
    }

    /// No record has come for `quiet_s` seconds of the caller's clock: releases the held
    /// records this makes due. Live records are stamped on a clock that runs as the
    /// caller's (SPEC §2's companion computer stamping both sensors), and their latencies
    /// from stamp to arrival differ by at most J (`time.arrival_jitter_s`). The record
    /// stamped `t_max` came at least `quiet_s` ago, so every record still to come is
    /// stamped after `t_max + quiet_s − J`. Without it, when both sensors go silent the
    /// records of their last |d_uwb − d_vo| + J wait for the next record, however late,
    /// and reach the autopilot stale. A replay that stalls breaks the premise: a record
    /// released early is then followed by an earlier one of the other sensor, fused as it
    /// comes, as any record later than J is. Nothing to do without a reorder.
    pub fn idle(&mut self, quiet_s: f64) -> &Outputs {
        self.out.clear();
        if let Some(r) = self.reorder.as_mut() {
            r.quiet_s = quiet_s.max(0.0);
            while let Some(s) = self.reorder.as_mut().and_then(|r| r.release(false)) {
                self.feed(s);
            }
        }
        self.tally()
    }

    /// Counts a line that exceeded the size cap (the transport dropped its bytes).
    pub fn oversize(&mut self, len: usize) -> &Outputs {
        self.out.clear();
        self.stats.lines += 1;
        self.stats.oversize += 1;
        let n = self.stats.lines;
        self.warn(format!(
            "input line {n} of {len} bytes exceeds the size cap; skipped"
        ));
        self.tally()
    }

    /// Reports input the transport had to drop (e.g. a full queue under a UDP flood).
    pub fn dropped(&mut self, n: u64, why: &str) -> &Outputs {
        self.out.clear();
        self.warn(format!("{n} input records dropped: {why}"));
        self.tally()
    }

    /// Ends the stream: releases the records held, closes the open stop, reports the stops
    /// never reached.
    pub fn finish(&mut self) -> &Outputs {
        self.out.clear();
        // Nothing came to contradict a record stamped ahead.
        if let Some(held) = self.suspect.take() {
            self.pass(held);
        }
        while let Some(s) = self.reorder.as_mut().and_then(|r| r.release(true)) {
            self.feed(s);
        }
        self.pipeline.finish(&mut self.out);
        self.tally()
    }

    /// The counters.
    pub fn stats(&self) -> StreamStats {
        self.stats
    }

    /// The pipeline (stops, restarts).
    pub fn pipeline(&self) -> &Pipeline {
        &self.pipeline
    }

    /// Yaw (rad) of the latest VO record that had one.
    pub fn last_vo_yaw(&self) -> Option<f64> {
        self.last_vo_yaw
    }

    /// Height (mm) of the latest record that had one.
    pub fn last_z_mm(&self) -> Option<f64> {
        self.last_z
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::{p2, Estimate};
    use proptest::prelude::*;

    /// The yaw handed to the autopilot is the VO's in the world's axes
    /// (`correction.vo_axes`): a quarter turn less the yaw for a VO with x and y swapped.
    #[test]
    fn the_latest_vo_yaw_is_in_the_worlds_axes() {
        let record = br#"{"sensor":"vo","t_s":1.0,"x_mm":10,"y_mm":-2,"yaw_rad":0.3}"#;
        let mut cfg = Config::default();
        let mut plain = StreamEngine::new(&cfg, &[p2(0.0, 0.0)], false);
        plain.push_line(record);
        assert_eq!(plain.last_vo_yaw(), Some(0.3));
        cfg.correction.vo_axes =
            crate::config::VoAxes::try_from(vec!["y".into(), "x".into()]).expect("swap");
        let mut swapped = StreamEngine::new(&cfg, &[p2(0.0, 0.0)], false);
        swapped.push_line(record);
        let yaw = swapped.last_vo_yaw().expect("yaw");
        assert!(
            (yaw - (std::f64::consts::FRAC_PI_2 - 0.3)).abs() < 1e-12,
            "{yaw}"
        );
    }

    proptest! {
        #[test]
        fn any_text_line_through_the_engine_gives_finite_output(lines in proptest::collection::vec(".{0,60}", 0..50)) {
            let mut rebase = Config::default();
            rebase.time.clock_step = ClockStep::Rebase;
            for cfg in [Config::default(), rebase] {
                let mut e = StreamEngine::new(&cfg, &[p2(0.0, 0.0), p2(1000.0, 0.0)], false);
                for l in &lines {
                    let out = e.push_line(l.as_bytes());
                    for est in &out.estimates {
                        prop_assert!(est.t_s.is_finite());
                        prop_assert!(est.p_world_mm.iter().all(|v| v.is_finite()));
                    }
                    prop_assert!(out.events.iter().all(|ev| ev.t_s.is_finite()));
                }
                e.finish();
                let s = e.stats();
                prop_assert_eq!(s.lines, lines.len() as u64);
            }
        }

        /// Records in order, or out of turn by less than `ekf.gap_s`, or one far behind
        /// alone: `time.clock_step = "rebase"` moves nothing, and the stream is SPEC's
        /// bit for bit.
        #[test]
        fn rebase_changes_nothing_without_a_clock_step(
            jitter in proptest::collection::vec((0u8..3, -0.9f64..0.2), 40..200),
            stray in proptest::option::of((0usize..200, -500.0f64..-2.0)),
        ) {
            let mut lines = Vec::new();
            for (k, &(sensor, dt)) in jitter.iter().enumerate() {
                let mut t = k as f64 * 0.02 + if k % 7 == 3 { dt } else { 0.0 };
                if stray.is_some_and(|(at, _)| at == k) {
                    t += stray.map_or(0.0, |s| s.1);
                }
                let name = if sensor == 0 { "uwb" } else { "vo" };
                lines.push(format!("{name},{t},{},{}", k as f64 * 3.0, sensor));
            }
            let mut rebase = Config::default();
            rebase.time.clock_step = ClockStep::Rebase;
            let (a, wa, sa) = run_lines(&Config::default(), &lines);
            let (b, wb, sb) = run_lines(&rebase, &lines);
            prop_assert_eq!(a, b);
            // The same warnings, but for what a step the rebase did not take says of it.
            let said = |w: &[String]| -> Vec<String> {
                let [drop, rebase] = crate::methods::REBASE_HINTS;
                w.iter().map(|m| m.replace(drop, "").replace(rebase, "")).collect()
            };
            prop_assert_eq!(said(&wa), said(&wb));
            prop_assert_eq!(sa, sb);
        }
    }

    /// An engine running `vo` (an estimate per VO record) with the UWB `delay_s` late.
    fn vo_with_uwb_delay(delay_s: f64) -> StreamEngine {
        let mut cfg = Config {
            method: crate::Method::Vo,
            ..Config::default()
        };
        cfg.time.uwb_delay_s = crate::config::DelaySetting::Fixed(delay_s);
        StreamEngine::new(&cfg, &[p2(0.0, 0.0), p2(1000.0, 0.0)], false)
    }

    #[test]
    fn the_engine_applies_the_delays_and_bounds_what_it_holds() {
        // A UWB delay holds the VO (any UWB fix still to come could be due first).
        let mut e = vo_with_uwb_delay(1e9);
        assert_eq!(e.hold_s(), Some(1e9));
        let mut warnings = 0;
        let mut estimates = 0;
        for k in 0..MAX_HELD + 10 {
            let out = e.push_line(format!("vo,{}.5,1,2", k).as_bytes());
            estimates += out.estimates.len();
            warnings += out.events.len();
        }
        assert_eq!((e.held(), estimates, warnings), (MAX_HELD, 10, 1));
        let out = e.push_line(b"vo,3.0,1,2");
        assert!(
            matches!(&out.events[0].kind, EventKind::Warning { message } if message.contains("dropped")),
            "{:?}",
            out.events
        );
        assert_eq!(e.stats().rejected, 1);
        assert_eq!(e.finish().estimates.len(), MAX_HELD);
        assert_eq!(e.held(), 0);
        let s = e.stats();
        assert_eq!(
            (s.accepted, s.estimates),
            (MAX_HELD as u64 + 10, MAX_HELD as u64 + 10)
        );
        // Without delays nothing is held.
        let e = StreamEngine::new(&Config::default(), &[p2(0.0, 0.0), p2(1000.0, 0.0)], false);
        assert_eq!((e.hold_s(), e.held()), (None, 0));
    }

    #[test]
    fn a_quiet_spell_releases_what_it_makes_due() {
        let mut e = vo_with_uwb_delay(0.25);
        let times = |out: &Outputs| -> Vec<f64> { out.estimates.iter().map(|x| x.t_s).collect() };
        // Times on a binary grid, so that every comparison is exact.
        for l in ["vo,0.0,0,0", "vo,0.125,0,0", "uwb,0.25,0,0", "vo,0.25,0,0"] {
            e.push_line(l.as_bytes());
        }
        assert_eq!(times(e.push_line(b"vo,0.375,0,0")), [0.0]);
        assert_eq!(e.held(), 3);
        // Any UWB fix still to come is stamped after 0.375 + quiet; its corrected time is
        // 0.25 s earlier, so VO before 0.125 + quiet is due (a record resets the spell).
        assert!(times(e.idle(0.0)).is_empty());
        assert_eq!(times(e.idle(0.125)), [0.125]);
        assert!(times(e.idle(0.125)).is_empty());
        // A record ends the spell: due again from its own stamp.
        assert!(times(e.push_line(b"vo,0.4375,0,0")).is_empty());
        assert_eq!(e.held(), 3);
        assert_eq!(times(e.idle(0.5)), [0.25, 0.375, 0.4375]);
        assert_eq!(e.held(), 0);
        // Without a reorder every record went on as it came: nothing is held.
        let mut e = StreamEngine::new(&Config::default(), &[p2(0.0, 0.0), p2(1000.0, 0.0)], false);
        e.push_line(b"vo,0.0,0,0");
        assert!(e.idle(10.0).estimates.is_empty());
    }

    #[test]
    fn engine_counts_and_warns() {
        let mut e = StreamEngine::new(&Config::default(), &[p2(0.0, 0.0), p2(1000.0, 0.0)], false);
        assert_eq!(e.push_line(b"uwb,0.0,0,0").estimates.len(), 1);
        let out = e.push_line(b"garbage");
        assert!(matches!(out.events[0].kind, EventKind::Warning { .. }));
        e.push_line(b"uwb,-1.0,0,0");
        e.oversize(10_000);
        let s = e.stats();
        assert_eq!(
            (
                s.lines,
                s.records,
                s.accepted,
                s.malformed,
                s.rejected,
                s.oversize
            ),
            (4, 2, 1, 1, 1, 1)
        );
        let mut buf = String::new();
        estimate_json(&mut buf, &e.push_line(b"vo,0.1,1,2").estimates[0]);
        let v: serde_json::Value = serde_json::from_str(&buf).expect("json");
        assert_eq!(v["source"], "vo");
        assert_eq!(v["y_mm"], 2.0);
    }

    /// `lines` through an engine with `cfg`: the estimates, the warnings and the counters.
    /// What an engine running `cfg` over a plan of two stops puts out for `lines`, then
    /// at their end, and its counts; nothing is left held.
    fn run_outputs(cfg: &Config, lines: &[String]) -> (Outputs, StreamStats) {
        let plan = [p2(0.0, 0.0), p2(1000.0, 0.0)];
        let mut e = StreamEngine::new(cfg, &plan, false);
        let mut all = Outputs::default();
        let mut take = |o: &Outputs| {
            all.estimates.extend_from_slice(&o.estimates);
            all.events.extend_from_slice(&o.events);
        };
        for l in lines {
            take(e.push_line(l.as_bytes()));
        }
        take(e.finish());
        assert_eq!(e.held(), 0);
        (all, e.stats())
    }

    /// [`run_outputs`]: the estimates, the warnings' texts and the counts.
    fn run_lines(cfg: &Config, lines: &[String]) -> (Vec<Estimate>, Vec<String>, StreamStats) {
        let (all, stats) = run_outputs(cfg, lines);
        let warn = all
            .events
            .iter()
            .filter_map(|e| match &e.kind {
                EventKind::Warning { message } => Some(message.clone()),
                _ => None,
            })
            .collect();
        (all.estimates, warn, stats)
    }

    #[test]
    fn a_record_stamped_far_ahead_is_dropped_as_a_glitch_and_a_pause_is_not() {
        // UWB at 20 Hz and VO at 100 Hz for 4 s, the UWB fix at 2 s stamped 1000 s ahead.
        let flight = |glitch: bool, pause_s: f64| -> Vec<String> {
            let mut lines = Vec::new();
            for k in 0..400 {
                let t = f64::from(k) * 0.01 + if k >= 200 { pause_s } else { 0.0 };
                if k % 5 == 0 {
                    let tu = if glitch && k == 200 { t + 1000.0 } else { t };
                    lines.push(format!("uwb,{tu},{},0", f64::from(k)));
                }
                lines.push(format!("vo,{t},{},1", f64::from(k)));
            }
            lines
        };
        let mut on = Config::default();
        on.time.glitch_ahead_s = 1.0;
        let off = Config::default();
        // SPEC's reading: the glitch is taken, every later UWB fix is a backwards step.
        let (_, warn, s) = run_lines(&off, &flight(true, 0.0));
        assert_eq!(s.rejected, 39);
        assert!(warn.iter().all(|w| !w.contains("glitch")));
        // Held, it is dropped alone when the next record comes earlier; the rest is what
        // the stream without it gives, bit for bit.
        let (est, warn, s) = run_lines(&on, &flight(true, 0.0));
        let clean: Vec<String> = flight(false, 0.0)
            .into_iter()
            .filter(|l| l != "uwb,2,200,0")
            .collect();
        let (est_clean, warn_clean, s_clean) = run_lines(&off, &clean);
        assert_eq!(est, est_clean);
        assert_eq!((s.rejected, s.accepted), (1, s_clean.accepted));
        let glitch: Vec<&String> = warn.iter().filter(|w| w.contains("glitch")).collect();
        assert_eq!(glitch.len(), 1, "{warn:?}");
        assert!(
            glitch[0].starts_with("UWB record at 1002.000000 s"),
            "{}",
            glitch[0]
        );
        assert_eq!(warn.len(), warn_clean.len() + 1);
        // Both sensors silent for 5 s: the first record after the pause waits for the
        // next one and goes on; nothing changes.
        let paused = flight(false, 5.0);
        let (a, wa, sa) = run_lines(&on, &paused);
        let (b, wb, sb) = run_lines(&off, &paused);
        assert_eq!((a, wa), (b, wb));
        assert_eq!((sa.accepted, sa.rejected), (sb.accepted, sb.rejected));
        // The very first record stamped ahead goes too.
        let mut first = flight(false, 0.0);
        first.insert(0, "uwb,5000,0,0".into());
        let (a, warn, sa) = run_lines(&on, &first);
        let (b, _, sb) = run_lines(&off, &flight(false, 0.0));
        assert_eq!((a, sa.accepted, sa.rejected), (b, sb.accepted, 1));
        assert!(warn
            .iter()
            .any(|w| w.starts_with("UWB record at 5000.000000 s dropped as a glitch")));
        // A last record stamped ahead, with nothing after it, is kept.
        let mut last = flight(false, 0.0);
        last.push("uwb,500,0,0".into());
        let (a, _, sa) = run_lines(&on, &last);
        let (b, _, sb) = run_lines(&off, &last);
        assert_eq!((a, sa.accepted), (b, sb.accepted));
    }

    /// A VO whose clock goes back (a device restarted: 1.9 s here, past `ekf.gap_s`) loses
    /// its records until their times pass the one before the step (SPEC §2): each is
    /// counted, the first two of a step warned about one by one, naming the sensor, and
    /// the step is said once, with what to do; the rest are counted in one warning at the
    /// end. A second step, after the sensor came back, is said again. A record a fraction
    /// of a second out of turn, or one stray record however far back, is no clock going
    /// back, and each of its records is warned about.
    #[test]
    fn a_sensor_clock_that_goes_back_is_said_once_per_step() {
        let flight = |back_s: f64, again: bool, stray: bool| -> (Vec<String>, usize) {
            let (mut lines, mut last, mut dropped) = (Vec::new(), f64::NEG_INFINITY, 0);
            for k in 0..600 {
                let t = f64::from(k) * 0.01;
                if k % 5 == 0 {
                    lines.push(format!("uwb,{t},{},0", f64::from(k)));
                }
                let tv = match k {
                    _ if stray => t - if k == 300 { back_s } else { 0.0 },
                    200.. if again && k >= 450 => t - 2.0 * back_s,
                    200.. => t - back_s,
                    _ => t,
                };
                if tv < last {
                    dropped += 1;
                } else {
                    last = tv;
                }
                lines.push(format!("vo,{tv},{},1", f64::from(k)));
            }
            (lines, dropped)
        };
        let cfg = Config::default();
        for (back_s, again, stray, said) in [
            (1.9, false, false, 1),
            (1.2, true, false, 2),
            (0.5, false, false, 0),
            (3.0, false, true, 0),
        ] {
            let (lines, dropped) = flight(back_s, again, stray);
            let (_, warn, s) = run_lines(&cfg, &lines);
            assert!(dropped > 0);
            assert_eq!(s.rejected as usize, dropped);
            let per_record = warn
                .iter()
                .filter(|w| w.starts_with("VO sample at"))
                .count();
            assert_eq!(per_record, if said == 0 { dropped } else { 2 * said });
            let back: Vec<&String> = warn
                .iter()
                .filter(|w| w.contains("clock went back"))
                .collect();
            assert_eq!(back.len(), said, "{back:?}");
            let counted: Vec<&String> = warn
                .iter()
                .filter(|w| w.contains("more VO samples were dropped"))
                .collect();
            if said == 0 {
                assert!(counted.is_empty(), "{counted:?}");
            } else {
                let n = format!("{} more VO samples were dropped", dropped - 2 * said);
                assert_eq!(counted.len(), 1, "{counted:?}");
                assert!(counted[0].starts_with(&n), "{}", counted[0]);
            }
            if said > 0 {
                // From the record before the step (at 1.99 s) to the first after it.
                let step = format!(
                    "the VO's clock went back by {:.3} s, from 1.990000 to {:.6} s",
                    back_s - 0.01,
                    2.0 - back_s
                );
                assert!(back[0].starts_with(&step), "{}", back[0]);
            }
        }
    }

    /// `time.clock_step = "rebase"` on the guards of `ClockRebase`: one clock stepped back
    /// under both sensors (an NTP step on the bridge) moves each of them, a record dropped
    /// of each, and the estimates are the clean flight's, on its clock, within a VO
    /// interval; a record stamped far ahead, a stray record far behind, and a sensor with
    /// no other to compare with, move nothing.
    #[test]
    fn a_clock_stepped_back_is_rebased_only_when_both_sensors_say_so() {
        // UWB at 20 Hz and VO at 100 Hz for 6 s; from 3 s the records are stamped
        // `step_s` earlier (`vo_only`: the VO's alone), or one record is off.
        let flight = |step_s: f64, vo_only: bool, one_off: Option<(u32, f64)>| {
            let mut lines = Vec::new();
            for k in 0..600_u32 {
                let t = f64::from(k) * 0.01;
                let back = if k >= 300 { step_s } else { 0.0 };
                let off = |sensor: usize| match one_off {
                    Some((at, by)) if at == k && sensor == 1 => by,
                    _ => 0.0,
                };
                if k % 5 == 0 && !vo_only {
                    lines.push(format!("uwb,{},{},0", t - back, f64::from(k)));
                }
                if k % 5 == 0 && vo_only {
                    lines.push(format!("uwb,{t},{},0", f64::from(k)));
                }
                lines.push(format!("vo,{},{},1", t - back + off(1), f64::from(k)));
            }
            lines
        };
        let mut cfg = Config::default();
        cfg.time.clock_step = ClockStep::Rebase;
        let moved = |w: &[String]| w.iter().filter(|m| m.contains("are moved on by")).count();
        let (clean, _, _) = run_lines(&cfg, &flight(0.0, false, None));
        // Both sensors 50 s back at 3 s: each moved once, one record of each dropped.
        let (est, warn, s) = run_lines(&cfg, &flight(50.0, false, None));
        assert_eq!((moved(&warn), s.rejected), (2, 2), "{warn:?}");
        let after = |e: &[Estimate]| e.iter().filter(|e| e.t_s > 3.2).count();
        assert!(
            after(&est) + 5 >= after(&clean),
            "{} {}",
            after(&est),
            after(&clean)
        );
        let last = |e: &[Estimate]| e.last().map_or(f64::NAN, |e| e.t_s);
        assert!(
            (last(&est) - last(&clean)).abs() <= 0.0101,
            "{} {}",
            last(&est),
            last(&clean)
        );
        // SPEC's drop loses both sensors until their stamps pass 3 s again: all of it.
        let (_, _, s) = run_lines(&Config::default(), &flight(50.0, false, None));
        assert_eq!(s.rejected, 360);
        // The VO's alone: moved onto the UWB's clock.
        let (est, warn, s) = run_lines(&cfg, &flight(50.0, true, None));
        assert_eq!((moved(&warn), s.rejected), (1, 1), "{warn:?}");
        assert!((last(&est) - last(&clean)).abs() <= 0.0101);
        // A VO record stamped 1000 s ahead at 3 s: the records after it are level with
        // the UWB's, no clock step; SPEC's drop follows (time.glitch_ahead_s is for this).
        let (_, warn, s) = run_lines(&cfg, &flight(0.0, false, Some((300, 1000.0))));
        assert_eq!((moved(&warn), s.rejected), (0, 299), "{warn:?}");
        // Said as a step the rebase did not take, with why.
        let not_moved = "time.clock_step = \"rebase\" did not move it";
        assert_eq!(
            warn.iter().filter(|w| w.contains(not_moved)).count(),
            2,
            "{warn:?}"
        );
        // One stray VO record 30 s behind: dropped alone.
        let (_, warn, s) = run_lines(&cfg, &flight(0.0, false, Some((300, -30.0))));
        assert_eq!((moved(&warn), s.rejected), (0, 1), "{warn:?}");
        // The VO alone, its clock 50 s back: nothing to tell a step from a glitch by.
        let vo_alone: Vec<String> = flight(50.0, true, None)
            .into_iter()
            .filter(|l| l.starts_with("vo"))
            .collect();
        let (_, warn, s) = run_lines(&cfg, &vo_alone);
        assert_eq!((moved(&warn), s.rejected), (0, 300), "{warn:?}");
    }

    /// The warnings of `warnings` that start with `start`.
    fn saying<'a>(warnings: &'a [String], start: &str) -> Vec<&'a String> {
        warnings.iter().filter(|w| w.starts_with(start)).collect()
    }

    /// A live `"auto"` stream of `secs` of the square stop-and-go track, VO at 200 Hz and UWB
    /// at 25 Hz, in the order of their stamps; `at(t)` gives the track's time at stream
    /// time `t` and how late the UWB is stamped then. Its warnings, and its
    /// `delay_estimate` events as (time, delay).
    fn live_auto(secs: f64, at: impl Fn(f64) -> (f64, f64)) -> (Vec<String>, Vec<(f64, f64)>) {
        let mut records: Vec<(f64, String)> = Vec::new();
        for k in 0..(secs / 0.005).round() as u32 {
            let t = f64::from(k) * 0.005;
            let (track_t, lag) = at(t);
            let p = crate::align::tests::track(track_t);
            records.push((t, format!("vo,{t:.3},{:.1},{:.1}", p.x, p.y)));
            if k % 8 == 0 {
                let u = t + lag;
                records.push((u, format!("uwb,{u:.3},{:.1},{:.1}", p.x, p.y)));
            }
        }
        records.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut cfg = Config::default();
        cfg.time.uwb_delay_s = DelaySetting::Auto(crate::config::Auto::Auto);
        let lines: Vec<String> = records.into_iter().map(|(_, l)| l).collect();
        let events = run_outputs(&cfg, &lines).0.events;
        let found = events
            .iter()
            .filter_map(|ev| match ev.kind {
                EventKind::DelayEstimate { uwb_delay_s, .. } => Some((ev.t_s, uwb_delay_s)),
                _ => None,
            })
            .collect();
        let warnings = events
            .into_iter()
            .filter_map(|ev| match ev.kind {
                EventKind::Warning { message } => Some(message),
                _ => None,
            })
            .collect();
        (warnings, found)
    }

    /// A live `"auto"` whose first window holds no motion (a drone still on the ground)
    /// tries again over twice the window, and so on: the delay is found once the flight
    /// has moved, and taken on; the first window's failure is said once.
    #[test]
    fn an_auto_delay_not_found_in_its_first_window_is_tried_again_over_a_longer_one() {
        let (lag, idle) = (0.3, 80.0);
        let (warnings, found) = live_auto(200.0, |t| (t - idle, lag));
        assert_eq!(found.len(), 1, "{found:?}");
        let (at, d) = found[0];
        assert!((120.0..121.0).contains(&at), "found at {at} s");
        assert!((d - lag).abs() < 0.03, "{d}");
        let said = saying(&warnings, "uwb delay not estimated");
        assert_eq!(said.len(), 1, "{warnings:?}");
        assert!(
            said[0].contains("first 60 s") && said[0].contains("trying again over the first 120 s"),
            "{said:?}"
        );
    }

    /// A live `"auto"` checks the delay it took on again and again, each time over the
    /// next twice its window: a UWB whose latency grows by 0.3 s after 70 s (its first
    /// window read none) and by 0.3 s more after 190 s is followed both times, each move
    /// said and given by a `delay_estimate`; a delay that holds (the flight of the test
    /// above, and here before each change and after the last) is not moved.
    #[test]
    fn a_live_auto_delay_that_moves_later_is_followed() {
        let lag = |t: f64| match t {
            t if t < 70.0 => 0.0,
            t if t < 190.0 => 0.3,
            _ => 0.6,
        };
        let (warnings, found) = live_auto(430.0, |t| (t, lag(t)));
        assert_eq!(found.len(), 3, "{found:?}");
        assert!(
            (60.0..61.0).contains(&found[0].0) && found[0].1.abs() < 0.03,
            "{found:?}"
        );
        // The rechecks' windows: the 120 s after the first, and the 120 s after that
        // (whose 10 s before the second change hardly move its estimate). The window
        // after them, 300 to 420 s, finds the delay held.
        assert!((180.0..181.0).contains(&found[1].0), "{found:?}");
        assert!((found[1].1 - 0.3).abs() < 0.06, "{found:?}");
        assert!((300.0..301.0).contains(&found[2].0), "{found:?}");
        assert!((found[2].1 - 0.6).abs() < 0.06, "{found:?}");
        let said = saying(&warnings, "uwb delay moved");
        assert_eq!(said.len(), 2, "{warnings:?}");
        assert!(
            said[0].contains("the 0.000 s taken on at 60 s leaves 0.2")
                && said[0].contains("s over the 120 s from 60 s (")
                && said[0].ends_with(&format!("taking on {} s from here", millis(found[1].1))),
            "{said:?}"
        );
        assert!(
            said[1].contains(&format!(
                "the {} s taken on at 180 s leaves 0.",
                millis(found[1].1)
            )) && said[1].contains("s over the 120 s from 180 s (")
                && said[1].ends_with(&format!("taking on {} s from here", millis(found[2].1))),
            "{said:?}"
        );
    }

    /// A UWB whose latency falls (0.3 s, then on time from 190 s) is followed back: the
    /// recheck over 180 to 300 s finds the delay taken on too long and moves it down.
    #[test]
    fn a_live_auto_delay_that_shrinks_is_followed() {
        let (warnings, found) = live_auto(430.0, |t| (t, if t < 190.0 { 0.3 } else { 0.0 }));
        assert_eq!(found.len(), 2, "{found:?}");
        assert!(
            (60.0..61.0).contains(&found[0].0) && (found[0].1 - 0.3).abs() < 0.03,
            "{found:?}"
        );
        assert!((300.0..301.0).contains(&found[1].0), "{found:?}");
        assert!(found[1].1.abs() < 0.06, "{found:?}");
        let said = saying(&warnings, "uwb delay moved");
        assert_eq!(said.len(), 1, "{warnings:?}");
        assert!(said[0].contains(" leaves -0."), "{said:?}");
    }

    /// A recheck holds what it finds left to the errors of both estimates: at 10 Hz, an
    /// hour-long simulated stream (seed 6 of `bench/live_recheck.py --repeat 5`) took on
    /// 0.041 ± 0.035 s, and a window 40 minutes later found −0.098 ± 0.025 s left, 3.9 of
    /// its own standard errors but 2.3 of the two combined: no move (the next windows
    /// found the delay held). The same residual against an exact delay moves it.
    #[test]
    fn a_recheck_counts_the_error_of_the_delay_taken_on() {
        let r = crate::align::Delay {
            uwb_delay_s: -0.098,
            correlation: 0.88,
            vo_top_speed_mm_s: 402.0,
            standard_error_s: Some(0.025),
        };
        let taken = Taken {
            delay_s: 0.041,
            standard_error_s: 0.035,
            at_s: 60.0,
        };
        assert_eq!(taken.moved_by(&r, 30.0, 2.0), None);
        let exact = Taken {
            standard_error_s: 0.0,
            ..taken
        };
        let total = exact.moved_by(&r, 30.0, 2.0).expect("moves");
        assert!((total - (0.041 - 0.098)).abs() < 1e-12, "{total}");
        let combined = r
            .combined_error_s(taken.standard_error_s)
            .expect("an error");
        assert!((combined - 0.043).abs() < 0.001, "{combined}");
        // Past time.max_delay_s, never.
        assert_eq!(exact.moved_by(&r, 30.0, 0.05), None);
    }

    /// A recheck whose window never holds motion enough (a drone parked for half an hour
    /// after its first minutes) gives up at the longest window, as the opening check
    /// does, and a fresh one begins: the latency that grew while the drone was parked is
    /// followed once it flies again.
    #[test]
    fn a_recheck_that_finds_nothing_begins_again() {
        let (lag, parked, flies) = (0.3, 100.0, 2200.0);
        let track_t = |t: f64| match t {
            t if t < parked => t,
            t if t < flies => parked,
            t => t - (flies - parked),
        };
        let (warnings, found) =
            live_auto(2600.0, |t| (track_t(t), if t < parked { 0.0 } else { lag }));
        assert_eq!(found.len(), 2, "{found:?}");
        assert!(found[0].0 < 61.0 && found[0].1.abs() < 0.03, "{found:?}");
        assert!(found[1].0 > flies, "{found:?}");
        assert!((found[1].1 - lag).abs() < 0.06, "{found:?}");
        let said = saying(&warnings, "uwb delay moved").len();
        assert_eq!(said, 1, "{warnings:?}");
    }

    /// `time.uwb_delay_s = "auto"` live, where its window holds no motion to estimate a
    /// delay by: said at the window's end, and the delay stays 0 (the records fused as they
    /// come, none dropped).
    #[test]
    fn an_auto_delay_with_nothing_to_estimate_it_by_stays_0_and_is_said() {
        let mut lines = Vec::new();
        for k in 0..7000_u32 {
            let t = f64::from(k) * 0.01;
            if k % 5 == 0 {
                lines.push(format!("uwb,{t},0,0"));
            }
            lines.push(format!("vo,{t},0,0"));
        }
        let mut auto = Config::default();
        auto.time.uwb_delay_s = DelaySetting::Auto(crate::config::Auto::Auto);
        let (est, warn, s) = run_lines(&auto, &lines);
        let (est_0, _, s_0) = run_lines(&Config::default(), &lines);
        assert_eq!((est, s.rejected), (est_0, s_0.rejected));
        let said = saying(&warn, "uwb delay not estimated over the stream's first");
        assert_eq!(said.len(), 1, "{warn:?}");
    }
}
