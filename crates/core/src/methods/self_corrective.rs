//! The paper's method, components A, B and C behind [`Fuser`] (SPEC §7).

use super::{filter_event, track, Cadence, Fuser, HoverAnchor};
use crate::config::{Config, Divergence, Method};
use crate::derive::RateRules;
use crate::detector::{Detector, InstanceEnd, Obs, Step, VoSpeed};
use crate::filter::{Consistency, Init, Tracker};
use crate::frame::{FrameChange, Frames};
use crate::noise_floor::NoiseFloor;
use crate::types::{
    Estimate, EventKind, Outputs, Sample, Source, StopRecord, StopSource, UwbSample, VoSample, P2,
};

/// A VO sample of the active stop instance, kept for its y_o,i (SPEC §7.2): raw and
/// mapped, whether it hovered, and its session.
#[derive(Clone, Copy, Debug)]
struct InstVo {
    x_o: P2,
    y_o: Option<P2>,
    hovering: bool,
    session: i64,
}

/// The paper's method: independent CTRA filtering of UWB (A), stream clustering at the
/// stops (B), and cumulative correction of the VO with output selection at β (C).
///
/// With `correct = false` it corrects nothing: the §7.3 aligner that gives the baselines
/// their `world_from_vo` in session mode (SPEC §8).
#[derive(Clone, Debug)]
pub struct SelfCorrective {
    beta_mm: f64,
    gamma_mm: f64,
    hover_speed_mm_s: f64,
    uwb_lost_vo_after_s: f64,
    restart_near_only: bool,
    divergence: Divergence,
    persist_s: f64,
    max_instance_vo: usize,
    correct: bool,
    uwb: Tracker<1>,
    det: Detector,
    /// Course of the planned segment arriving at each stop (none for the first): the
    /// rotation hint of a new VO session (SPEC §7.3), computed once per plan.
    bearings: Vec<Option<f64>>,
    frames: Frames,
    vo_speed: VoSpeed,
    last_t: f64,
    /// The UWB's and the VO's last samples and staleness limits.
    uwb_cadence: Cadence,
    vo_cadence: Cadence,
    last_cmp_ok: bool,
    mode: Option<Source>,
    diverged: bool,
    persist_since: Option<f64>,
    last_end_t: f64,
    inst_vo: Vec<InstVo>,
    inst_vo_capped: bool,
    last_stop_est: Option<P2>,
    stops: Vec<StopRecord>,
    restarts: usize,
    last_y_o: Option<(f64, P2)>,
    /// `correction.hover_anchor` or `hover_anchor_corrects` (never for the aligner, which
    /// corrects nothing).
    hover: Option<HoverAnchor>,
    /// `correction.hover_anchor`: the anchor sets the output at a hover.
    anchor_output: bool,
    /// `correction.hover_anchor_corrects`: the anchor decides and sizes the corrections.
    anchor_corrects: bool,
    /// The warning about the plan ([`crate::detector::close_stops`]), emitted at the first
    /// sample.
    plan_warning: Option<String>,
    /// The filtered UWB's error at the hovers: with `correction.beta_noise_k`, β raised
    /// to it; without, measured for a warning at the end (never for the aligner, which
    /// corrects nothing).
    noise_floor: Option<NoiseFloor>,
    /// Whether the raised β has been said.
    beta_raised_said: bool,
    /// β in effect (mm): `beta_mm`, or the noise floor's where larger, brought up to date
    /// whenever the floor moves.
    beta_now_mm: f64,
    /// Whether the latest VO sample hovered (SPEC §6's speed test).
    vo_hovering: bool,
    /// `mavlink.vo_var = "consistent"`: the configured VO variance (mm²), the least the
    /// VO rows carry, which the noise floor's [`NoiseFloor::mean_var`] raises once the VO
    /// has been placed from the UWB.
    vo_var_mm2: Option<f64>,
    /// Whether the VO is placed from the UWB from the start: every session anchored at a
    /// stop (§7.3), or a frame fitted to the UWB (`correction.vo_frame = "estimate"`).
    /// Otherwise it is from the first correction (`restarts`, SPEC §7.2); until then a
    /// world-frame VO is where its log puts it, as exact as `vo_var_m2` says.
    vo_placed_from_uwb: bool,
}

impl SelfCorrective {
    /// The method for `plan` (stops in flight order, mm).
    pub fn new(cfg: &Config, plan: &[P2], session: bool, correct: bool) -> Self {
        Self {
            beta_mm: cfg.correction.beta_mm,
            gamma_mm: cfg.detector.gamma_mm,
            hover_speed_mm_s: cfg.detector.hover_speed_mm_s,
            uwb_lost_vo_after_s: cfg.correction.uwb_lost_vo_after_s,
            restart_near_only: cfg.correction.restart_near_only,
            divergence: cfg.correction.divergence,
            persist_s: cfg.correction.persist_s,
            max_instance_vo: cfg.correction.max_instance_vo,
            correct,
            uwb: Tracker::new(cfg),
            det: Detector::new(cfg.detector.clone(), plan.to_vec()),
            bearings: std::iter::once(None)
                .chain(plan.windows(2).map(|w| {
                    let d = w[1] - w[0];
                    Some(d.y.atan2(d.x))
                }))
                .collect(),
            frames: Frames::new(session, cfg.correction.theta_min_travel_mm),
            vo_speed: VoSpeed::new(&cfg.detector, cfg.time.rate_adaptive),
            last_t: 0.0,
            uwb_cadence: Cadence::new(cfg.correction.uwb_stale_s, cfg),
            vo_cadence: Cadence::new(cfg.correction.vo_stale_s, cfg),
            last_cmp_ok: true,
            mode: None,
            diverged: false,
            persist_since: None,
            last_end_t: f64::NEG_INFINITY,
            inst_vo: Vec::new(),
            inst_vo_capped: false,
            last_stop_est: None,
            stops: Vec::new(),
            restarts: 0,
            last_y_o: None,
            hover: (correct
                && (cfg.correction.hover_anchor || cfg.correction.hover_anchor_corrects))
                .then(|| HoverAnchor::new(cfg)),
            anchor_output: cfg.correction.hover_anchor,
            anchor_corrects: cfg.correction.hover_anchor_corrects,
            plan_warning: crate::detector::close_stops(plan, cfg.detector.gamma_mm),
            noise_floor: correct.then(|| NoiseFloor::new(cfg.correction.beta_noise_k)),
            beta_raised_said: false,
            beta_now_mm: cfg.correction.beta_mm,
            vo_hovering: false,
            vo_var_mm2: (cfg.mavlink.vo_var == crate::config::VoVar::Consistent)
                .then_some(cfg.mavlink.vo_var_m2 * 1e6),
            vo_placed_from_uwb: session
                || cfg.correction.vo_frame == crate::config::VoFrame::Estimate,
        }
    }

    /// The latest corrected VO position `(t, y_o)`, if any (for `hybrid`).
    pub fn last_y_o(&self) -> Option<(f64, P2)> {
        self.last_y_o
    }

    /// The VO frame state.
    pub fn frames(&self) -> &Frames {
        &self.frames
    }

    /// The filtered UWB tracker (component A).
    pub fn uwb_tracker(&self) -> &Tracker<1> {
        &self.uwb
    }

    /// The plan's warning, at the first sample (then it is gone).
    #[cold]
    #[inline(never)]
    fn warn_about_plan(&mut self, out: &mut Outputs) {
        if let Some(message) = self.plan_warning.take() {
            out.event(self.last_t, EventKind::Warning { message });
        }
    }

    /// At a UWB fix: the filtered UWB against the latest VO, for the noise floor, while
    /// an instance is active and the fresh VO hovers (d is measured at the fixes, where
    /// the filter moves: the VO samples between two fixes add nothing).
    fn see_noise_floor(&mut self, t: f64) {
        let Some(f) = self.noise_floor.as_mut() else {
            return;
        };
        if !(self.vo_hovering && self.det.active_stop().is_some() && self.vo_cadence.fresh(t)) {
            return;
        }
        if let (Some(y_u), Some((_, y_o))) = (self.uwb.position(), self.last_y_o) {
            f.see(y_u - y_o);
            self.beta_now_mm = f.beta(self.beta_mm);
        }
    }

    fn emit(&mut self, out: &mut Outputs, e: Estimate) {
        if self.mode != Some(e.source) {
            self.mode = Some(e.source);
            out.event(e.t_s, EventKind::Mode { source: e.source });
        }
        out.estimate(e);
    }

    fn push_uwb(&mut self, u: &UwbSample, out: &mut Outputs) {
        let t = u.t_s;
        track(out, &mut self.uwb, 0, t, u.p_world_mm);
        self.uwb_cadence.push(t);
        let Some(y_u) = self.uwb.position() else {
            return;
        };
        if let Some(h) = self.hover.as_mut() {
            if self.vo_cadence.fresh(t) {
                h.see_uwb(u.p_world_mm);
            }
        }
        let step = self.det.step(&Obs::Uwb { t, y_u });
        self.handle_step(t, step, out);
        self.see_noise_floor(t);
        if !self.vo_cadence.fresh(t) || !self.frames.session().aligned() {
            if let Some(y_u) = self.uwb.position() {
                let e = Estimate {
                    t_s: t,
                    p_world_mm: y_u,
                    source: Source::Uwb,
                    mutual_err_mm: None,
                    var_mm2: self.uwb.position_var(),
                };
                self.emit(out, e);
            }
        }
    }

    fn push_vo(&mut self, v: &VoSample, out: &mut Outputs) {
        let t = v.t_s;
        let x_o = v.p_vo_mm;
        if self.frames.is_new_session(v.reset) {
            self.vo_speed.clear();
        }
        let speed = self.vo_speed.push(t, x_o);
        let hovering = speed.is_some_and(|s| s < self.hover_speed_mm_s);
        let y_u = self.uwb.position_at(t);
        let near_last = match (self.det.active_stop(), self.last_stop_est, y_u) {
            (None, Some(s), Some(y)) if (y - s).norm() <= self.gamma_mm => Some(s),
            _ => None,
        };
        let bearing = self
            .det
            .current_stop()
            .and_then(|k| self.bearings.get(k).copied().flatten());
        let change = self.frames.see(
            x_o,
            v.reset,
            v.platform_yaw_rad,
            near_last,
            self.det.active_stop().is_some(),
            bearing,
        );
        if !matches!(change, FrameChange::None) {
            if let Some(h) = self.hover.as_mut() {
                h.reset();
            }
            if let Some(f) = self.noise_floor.as_mut() {
                f.frame_changed();
            }
        }
        self.frame_change_events(t, change, out);
        let y_o_pre = self.frames.map(x_o);
        let step = self.det.step(&Obs::Vo {
            t,
            y_o: y_o_pre,
            y_u,
            speed,
        });
        // Only the end of an instance restarts the UWB filter and corrects or anchors the
        // VO (SPEC §7.2, §7.3): otherwise y_u(t) and y_o are unchanged and need not be
        // recomputed.
        let restarted = step.ended.is_some();
        self.handle_step(t, step, out);
        let y_o = if restarted {
            self.frames.map(x_o)
        } else {
            y_o_pre
        };
        if self.det.active_stop().is_some() {
            self.keep_instance_vo(t, x_o, y_o, hovering, out);
        }
        self.vo_cadence.push(t);
        let Some(y_o) = y_o else {
            if let Some(h) = self.hover.as_mut() {
                h.reset();
            }
            // A VO not yet placed in the world is no hover to measure the UWB against.
            self.vo_hovering = false;
            return;
        };
        self.last_y_o = Some((t, y_o));
        let y_u = if restarted {
            self.uwb.position_at(t)
        } else {
            y_u
        };
        self.vo_hovering = hovering;
        let (p, source, mutual) = self.select(t, y_o, y_u);
        let (p, source, var) = self.hover_output(t, v, y_o, y_u, speed).unwrap_or_else(|| {
            let var = match source {
                Source::Uwb => self.uwb.position_var(),
                _ => self.vo_var(),
            };
            (p, source, var)
        });
        self.emit(
            out,
            Estimate {
                t_s: t,
                p_world_mm: p,
                source,
                mutual_err_mm: mutual,
                var_mm2: var,
            },
        );
    }

    /// `mavlink.vo_var = "consistent"`: the variance of a VO row (mm² per axis). Once the
    /// VO has been placed from the UWB, the scatter of the stop estimates that correct it,
    /// as the hovers have measured it, never less than the configured one; before, the
    /// configured one. `None` for the configured one alone.
    fn vo_var(&self) -> Option<f64> {
        let configured = self.vo_var_mm2?;
        let floor = self
            .noise_floor
            .as_ref()
            .and_then(NoiseFloor::mean_var)
            .filter(|_| self.vo_placed_from_uwb || self.restarts > 0);
        Some(floor.map_or(configured, |v| v.max(configured)))
    }

    /// `correction.hover_anchor` at a VO sample (see [`HoverAnchor`]): the anchored output
    /// (position, source, variance), or `None` for SPEC's selection.
    fn hover_output(
        &mut self,
        t: f64,
        v: &VoSample,
        y_o: P2,
        y_u: Option<P2>,
        speed: Option<f64>,
    ) -> Option<(P2, Source, Option<f64>)> {
        let anchor_output = self.anchor_output;
        let h = self.hover.as_mut()?;
        let hovering = h.holds(y_o, speed.is_some_and(|s| s < self.hover_speed_mm_s));
        // A VO the tracker itself reports as failed (confidence 0, a T265's "failed") is
        // no hover to anchor, whatever its speed.
        if !(hovering && v.confidence.is_none_or(|c| c > 0.0)) {
            h.moved();
            return None;
        }
        h.see_vo(y_o);
        let (q, var, moved) = h.anchor(y_o)?;
        // A VO that froze while the drone flew on also "hovers". One that reports its
        // confidence says so itself (above). One that does not is checked against the
        // UWB: once fresh UWB has put the drone farther than γ from the anchored position
        // for `absent_s` (SPEC §6's absence rule), this is no hover, and nothing is
        // anchored until the VO moves. (With a confidence the check would only cost: at a
        // true hover during an NLOS burst it lets go of a right anchor; ARCHITECTURE.md,
        // "What the reproduction found", item 8.)
        if v.confidence.is_none() {
            let fresh_y_u = y_u.filter(|_| self.uwb_cadence.fresh(t));
            if h.left(t, q, fresh_y_u) {
                h.let_go();
                return None;
            }
        }
        // With `hover_anchor_corrects` alone, the anchor measures but SPEC §7.1 outputs.
        if !anchor_output {
            return None;
        }
        Some(if moved {
            (q, Source::Fused, Some(var))
        } else {
            (q, Source::Vo, self.vo_var())
        })
    }

    /// Keeps a VO sample of the active instance for y_o,i (SPEC §7.2), up to the cap.
    fn keep_instance_vo(
        &mut self,
        t: f64,
        x_o: P2,
        y_o: Option<P2>,
        hovering: bool,
        out: &mut Outputs,
    ) {
        if self.inst_vo.len() < self.max_instance_vo {
            self.inst_vo.push(InstVo {
                x_o,
                y_o,
                hovering,
                session: self.frames.session().id,
            });
        } else if !self.inst_vo_capped {
            self.inst_vo_capped = true;
            out.event(
                t,
                EventKind::Warning {
                    message: format!(
                        "stop instance holds {} VO samples; later ones are not kept",
                        self.max_instance_vo
                    ),
                },
            );
        }
    }

    /// SPEC §7.1 at a VO sample: the output (y_o or y_u) and the mutual error, with the
    /// divergence flag and the `persist` run brought up to date.
    fn select(&mut self, t: f64, y_o: P2, y_u: Option<P2>) -> (P2, Source, Option<f64>) {
        // A frozen y_u is no evidence.
        let uwb_fresh = self.uwb_cadence.fresh(t);
        match y_u {
            None => (y_o, Source::Vo, None),
            Some(y_u) if !uwb_fresh => {
                // Keep the last selection, break a run; with `uwb_lost_vo_after_s`, the VO
                // once the UWB has been silent that long.
                self.persist_since = None;
                let lost = self.uwb_lost_vo_after_s > 0.0
                    && self
                        .uwb_cadence
                        .last()
                        .is_some_and(|tu| t - tu > self.uwb_lost_vo_after_s);
                if self.last_cmp_ok || lost {
                    (y_o, Source::Vo, None)
                } else {
                    (y_u, Source::Uwb, None)
                }
            }
            Some(y_u) => {
                let e = (y_o - y_u).norm();
                let ok = e < self.beta_now_mm;
                self.last_cmp_ok = ok;
                if ok {
                    self.persist_since = None;
                } else {
                    match self.divergence {
                        Divergence::Any => self.diverged = true,
                        Divergence::Persist => {
                            let since = *self.persist_since.get_or_insert(t.max(self.last_end_t));
                            if t - since >= self.persist_s {
                                self.diverged = true;
                            }
                        }
                    }
                }
                if ok {
                    (y_o, Source::Vo, Some(e))
                } else {
                    (y_u, Source::Uwb, Some(e))
                }
            }
        }
    }

    fn frame_change_events(&mut self, t: f64, change: FrameChange, out: &mut Outputs) {
        let s = self.frames.session();
        match change {
            FrameChange::Aligned => {
                if let (Some(th), Some(tb)) = (s.theta, s.translation()) {
                    out.event(
                        t,
                        EventKind::VoAligned {
                            session: s.id,
                            theta_rad: th,
                            tx_mm: tb.x,
                            ty_mm: tb.y,
                        },
                    );
                }
            }
            FrameChange::NewSession | FrameChange::None => {}
        }
    }

    fn handle_step(&mut self, t: f64, step: Step, out: &mut Outputs) {
        if let Some(end) = step.ended {
            self.end_instance(*end, out);
        }
        for k in step.skipped {
            self.record_missed(k, t, "skipped: the drone hovered at a later stop", out);
        }
        if step.started.is_some() {
            self.inst_vo.clear();
            self.inst_vo_capped = false;
        }
    }

    fn record_missed(&mut self, k: usize, t: f64, why: &str, out: &mut Outputs) {
        out.event(
            t,
            EventKind::Stop {
                index: k,
                x_mm: None,
                y_mm: None,
                source: StopSource::Missed,
                n_points: 0,
            },
        );
        out.event(
            t,
            EventKind::Warning {
                message: format!("stop {k} missed ({why})"),
            },
        );
        self.stops.push(StopRecord {
            w_mm: self.frames.w(),
            diverged: self.diverged,
            ..StopRecord::bare(k, self.det.plan()[k], None, StopSource::Missed)
        });
    }

    /// `correction.beta_noise_k` at the end of an instance, after its correction (`delta`)
    /// and its anchoring were decided: the first β raised past `correction.beta_mm` is said.
    fn noise_floor_at_end(&mut self, t: f64, delta: Option<P2>, anchored: bool, out: &mut Outputs) {
        let Some(f) = self.noise_floor.as_mut() else {
            return;
        };
        f.corrected(delta);
        if anchored {
            f.frame_changed();
        }
        // The β of this instance's decision (`close_hover` set it; what follows it here
        // moves the chain of hover means, not σ).
        let beta = self.beta_now_mm;
        if let (Some(sigma), false) = (f.sigma(), self.beta_raised_said) {
            if beta > self.beta_mm {
                self.beta_raised_said = true;
                out.event(
                    t,
                    EventKind::Warning {
                        message: format!(
                            "beta raised from {:.1} to {beta:.1} mm: the filtered UWB errs by σ ≈ {sigma:.1} mm per axis at the hovers (correction.beta_noise_k = {}); it follows the hovers from here",
                            self.beta_mm,
                            f.k()
                        ),
                    },
                );
            }
        }
    }

    /// At the end of data: with `correction.beta_noise_k`, the β in effect, when raised;
    /// without, a β below the filtered UWB's noise ([`crate::noise_floor::below_noise`]).
    fn beta_note(&self) -> Option<String> {
        let f = self.noise_floor.as_ref()?;
        if f.k() == 0.0 {
            return crate::noise_floor::below_noise(f, self.beta_mm);
        }
        let beta = f.beta(self.beta_mm);
        let sigma = f.sigma().filter(|_| beta > self.beta_mm)?;
        Some(format!(
            "beta ended at {beta:.1} mm, raised from {:.1}: the filtered UWB erred by σ ≈ {sigma:.1} mm per axis over the last {} hovers (correction.beta_noise_k = {})",
            self.beta_mm,
            f.hovers(),
            f.k()
        ))
    }

    /// Component C at the end of instance i (SPEC §7.2).
    fn end_instance(&mut self, end: InstanceEnd, out: &mut Outputs) {
        let t = end.t_end;
        let s_i = self.det.plan()[end.stop];
        let closest = |vo: &[InstVo], target: P2, hover_only: bool| -> Option<P2> {
            vo.iter()
                .filter(|v| v.hovering || !hover_only)
                .filter_map(|v| v.y_o)
                // Squared distances order the samples as the distances do.
                .min_by(|a, b| {
                    (a - target)
                        .norm_squared()
                        .total_cmp(&(b - target).norm_squared())
                })
        };
        // SPEC §7.2's correction of a diverged instance, s_i − y_o,i.
        let mut spec_delta = None;
        let (est, source) = if !self.diverged {
            match closest(&self.inst_vo, s_i, true) {
                Some(v) => (Some(v), StopSource::Vo),
                None => (end.estimate, end.source),
            }
        } else {
            match end.estimate {
                Some(s) => {
                    let y_oi = closest(&self.inst_vo, s, true)
                        .or_else(|| closest(&self.inst_vo, s, false));
                    spec_delta = y_oi.map(|y_oi| s - y_oi);
                    (Some(s), end.source)
                }
                None => match closest(&self.inst_vo, s_i, true) {
                    Some(v) => (Some(v), StopSource::Vo),
                    None => (None, StopSource::Missed),
                },
            }
        };
        // Beyond SPEC (`correction.hover_anchor_corrects`): the hover's mean UWB offset,
        // once the anchor has one, decides and sizes the correction instead. Either is
        // made when it is β or more.
        let anchored = self
            .hover
            .as_ref()
            .filter(|_| self.anchor_corrects)
            .and_then(HoverAnchor::correction);
        if let Some(f) = self.noise_floor.as_mut() {
            f.close_hover(s_i);
            self.beta_now_mm = f.beta(self.beta_mm);
        }
        let delta = match anchored {
            Some((mean, significant)) => significant.then_some(mean),
            None => spec_delta,
        }
        .filter(|d| self.correct && d.norm() >= self.beta_now_mm);
        let source = if est.is_none() {
            StopSource::Missed
        } else {
            source
        };
        if let Some(d) = delta {
            self.frames.correct(d);
            self.restarts += 1;
            let w = self.frames.w();
            out.event(
                t,
                EventKind::Correction {
                    index: end.stop,
                    dx_mm: d.x,
                    dy_mm: d.y,
                    wx_mm: w.x,
                    wy_mm: w.y,
                },
            );
            out.event(t, EventKind::VoRestart { index: end.stop });
        }
        out.event(
            t,
            EventKind::Stop {
                index: end.stop,
                x_mm: est.map(|p| p.x),
                y_mm: est.map(|p| p.y),
                source,
                n_points: end.n_points,
            },
        );
        if end.reason == crate::detector::EndReason::Cap {
            out.event(
                t,
                EventKind::Warning {
                    message: format!(
                        "stop {} ended by the cap of {} points",
                        end.stop, end.n_points
                    ),
                },
            );
        }
        // With `restart_near_only`, not while fresh UWB puts the filter farther than γ
        // from s'_i (a silent UWB is no evidence: then s'_i is the better position).
        let fresh = self.uwb_cadence.fresh(t);
        let near = |p: P2| {
            !self.restart_near_only
                || !fresh
                || self
                    .uwb
                    .position()
                    .is_some_and(|y| (y - p).norm() <= self.gamma_mm)
        };
        match est {
            Some(p) if near(p) => {
                self.uwb.restart(p);
                filter_event(out, t, Init::Stop, p);
            }
            Some(_) => {}
            None => {
                out.event(
                    t,
                    EventKind::Warning {
                        message: format!(
                            "stop {} missed (no filtered UWB gathered within gamma and no hovering VO; its instance ended when {})",
                            end.stop,
                            end.reason.describe()
                        ),
                    },
                );
                if let Some(p) = self.uwb.position() {
                    self.uwb.restart(p);
                    filter_event(out, t, Init::Stop, p);
                }
            }
        }
        self.stops.push(StopRecord {
            index: end.stop,
            plan_mm: s_i,
            est_mm: est,
            source,
            t_start_s: Some(end.t_start),
            t_end_s: Some(t),
            corrected: delta.is_some(),
            w_mm: self.frames.w(),
            n_points: end.n_points,
            k2_reached: end.k2_reached,
            diverged: self.diverged,
        });
        // §7.3: a session waiting for a stop anchors on s'_i and its hovering samples.
        let sid = self.frames.session().id;
        let was_aligned = self.frames.session().aligned();
        let hover: Vec<P2> = self
            .inst_vo
            .iter()
            .filter(|v| v.hovering && v.session == sid)
            .map(|v| v.x_o)
            .collect();
        let anchored = self.frames.instance_ended(est, &hover);
        self.noise_floor_at_end(t, delta, anchored, out);
        // Ending the instance does not end the hover: a correction moves y_o, and the
        // hover's offsets with it (`Frames::correct` translates the session's mapping).
        if let Some(h) = self.hover.as_mut() {
            h.instance_ended(delta, anchored);
        }
        if !was_aligned && self.frames.session().aligned() {
            self.frame_change_events(t, FrameChange::Aligned, out);
        }
        self.last_stop_est = est;
        self.diverged = false;
        if let Some(since) = self.persist_since.as_mut() {
            *since = since.max(t);
        }
        self.last_end_t = t;
        self.inst_vo.clear();
    }
}

impl Fuser for SelfCorrective {
    fn push(&mut self, sample: &Sample, out: &mut Outputs) {
        self.last_t = sample.t_s();
        if self.plan_warning.is_some() {
            self.warn_about_plan(out);
        }
        match sample {
            Sample::Uwb(u) => self.push_uwb(u, out),
            Sample::Vo(v) => self.push_vo(v, out),
        }
    }

    fn finish(&mut self, out: &mut Outputs) {
        if let Some(end) = self.det.finish(self.last_t) {
            self.end_instance(end, out);
        }
        let done = self.stops.iter().map(|s| s.index + 1).max().unwrap_or(0);
        for k in done..self.det.plan().len() {
            self.record_missed(k, self.last_t, "never reached", out);
        }
    }

    fn stops(&self) -> &[StopRecord] {
        &self.stops
    }

    fn restarts(&self) -> usize {
        self.restarts
    }

    fn rate_rules(&self) -> RateRules {
        self.uwb.rate_rules()
    }

    fn track_consistency(&mut self) {
        self.uwb.track_consistency();
    }

    fn consistency(&self) -> Option<Consistency> {
        self.uwb.consistency().copied()
    }

    fn vo_anchor_var(&self) -> Option<(f64, usize)> {
        let f = self.noise_floor.as_ref()?;
        Some((f.mean_var()?, f.hovers()))
    }

    fn run_notes(&self) -> Vec<String> {
        self.beta_note().into_iter().collect()
    }

    fn method(&self) -> Method {
        Method::SelfCorrective
    }
}
