//! `world_from_vo`: where the VO's own frame sits in the world, session by session, and
//! the cumulative correction of component C (SPEC §7.1, §7.3).
//!
//! Every session maps VO positions as `y_o = p_a + R(θ)(x_o − q_a)`: the VO point `q_a`
//! was seen at the world point `p_a`. A correction moves `p_a`. In `world` mode there is a
//! single session with `θ = 0`, `q_a = 0`, so `p_a` is exactly the paper's cumulative
//! vector `w` (`y_o = x_o + w`). In `session` mode each reboot (a change of the `reset`
//! counter) starts a session that must be anchored at a stop and rotated by the planned
//! direction of its first motion before it is used.

use crate::ekf::SinCos;
use crate::types::{p2, spatial_median, P2};

/// `R(θ) v` for `(sin θ, cos θ)`.
fn rot((s, c): (f64, f64), v: P2) -> P2 {
    p2(c * v.x - s * v.y, s * v.x + c * v.y)
}

/// How a session is waiting to be anchored (SPEC §7.3).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pending {
    /// Anchored.
    None,
    /// Anchor when the active instance ends, on its s'_i (if the session hovered in it).
    InstanceEnd,
    /// Anchor at the end of the next instance.
    NextStop,
}

/// One VO session.
#[derive(Clone, Debug)]
pub struct Session {
    /// The `reset` value that identifies it.
    pub id: i64,
    /// Rotation world_from_vo (rad), once known.
    pub theta: Option<f64>,
    /// `(p_a world, q_a vo)`, once anchored.
    pub anchor: Option<(P2, P2)>,
    /// How it waits for its anchor.
    pub pending: Pending,
    /// VO point from which the motion for θ is measured.
    motion_ref: Option<P2>,
    /// `sin θ`, `cos θ`: every VO sample is mapped, and θ changes once a session.
    trig: SinCos,
}

impl Session {
    /// Whether VO positions of this session can be mapped to the world.
    pub fn aligned(&self) -> bool {
        self.theta.is_some() && self.anchor.is_some()
    }

    /// `world_from_vo(x_o)`, when aligned.
    pub fn map(&self, x_o: P2) -> Option<P2> {
        let (pa, qa) = self.anchor?;
        Some(pa + rot(self.trig.of(self.theta?), x_o - qa))
    }

    /// The translation `t_b` of `y = R(θ) x + t_b`, when aligned.
    pub fn translation(&self) -> Option<P2> {
        let (pa, qa) = self.anchor?;
        Some(pa - rot(self.trig.of(self.theta?), qa))
    }
}

/// What changed when a VO sample was seen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameChange {
    /// Nothing.
    None,
    /// A new session started with this sample.
    NewSession,
    /// The session became aligned with this sample.
    Aligned,
}

/// The frame state of component C.
#[derive(Clone, Debug)]
pub struct Frames {
    session_mode: bool,
    theta_min_travel_mm: f64,
    current: Session,
    started: bool,
    w_sum: P2,
}

impl Frames {
    /// World mode (`session_mode = false`) or session mode.
    pub fn new(session_mode: bool, theta_min_travel_mm: f64) -> Self {
        Self {
            session_mode,
            theta_min_travel_mm,
            current: Session {
                id: 0,
                theta: (!session_mode).then_some(0.0),
                anchor: (!session_mode).then_some((P2::zeros(), P2::zeros())),
                pending: if session_mode {
                    Pending::NextStop
                } else {
                    Pending::None
                },
                motion_ref: None,
                trig: SinCos::new(),
            },
            started: false,
            w_sum: P2::zeros(),
        }
    }

    /// Whether sessions are tracked.
    pub fn session_mode(&self) -> bool {
        self.session_mode
    }

    /// Whether a VO sample with this `reset` value would start a new session.
    pub fn is_new_session(&self, reset: Option<i64>) -> bool {
        self.session_mode && (!self.started || reset.unwrap_or(0) != self.current.id)
    }

    /// The current session.
    pub fn session(&self) -> &Session {
        &self.current
    }

    /// The cumulative correction: w in world mode, the sum of corrections in session mode.
    pub fn w(&self) -> P2 {
        self.w_sum
    }

    /// `world_from_vo(x_o)` of the current session (with the corrections), when aligned.
    pub fn map(&self, x_o: P2) -> Option<P2> {
        self.current.map(x_o)
    }

    /// Sees a raw VO sample. `reset` is its counter; `platform_yaw` a world-frame yaw;
    /// `near_last_stop` the last stop estimate if the drone is still within γ of it
    /// (judged with y_u) and no instance is active; `in_instance` whether an instance is
    /// active; `segment_bearing` the bearing of the planned segment into the current stop.
    pub fn see(
        &mut self,
        x_o: P2,
        reset: Option<i64>,
        platform_yaw: Option<f64>,
        near_last_stop: Option<P2>,
        in_instance: bool,
        segment_bearing: Option<f64>,
    ) -> FrameChange {
        if !self.session_mode {
            return FrameChange::None;
        }
        let id = reset.unwrap_or(0);
        let was_aligned = self.current.aligned();
        let mut change = FrameChange::None;
        if !self.started || id != self.current.id {
            self.started = true;
            change = FrameChange::NewSession;
            let (anchor, pending) = match (near_last_stop, in_instance) {
                (Some(s), false) => (Some((s, x_o)), Pending::None),
                (_, true) => (None, Pending::InstanceEnd),
                (None, false) => (None, Pending::NextStop),
            };
            self.current = Session {
                id,
                theta: platform_yaw,
                anchor,
                pending,
                motion_ref: Some(x_o),
                trig: SinCos::new(),
            };
        }
        let s = &mut self.current;
        if s.theta.is_none() {
            match (s.motion_ref, segment_bearing) {
                (None, _) => s.motion_ref = Some(x_o),
                (Some(r), Some(bearing)) => {
                    let d = x_o - r;
                    if d.norm() >= self.theta_min_travel_mm {
                        s.theta = Some(crate::ekf::wrap_angle(bearing - d.y.atan2(d.x)));
                    }
                }
                (Some(_), None) => {}
            }
        }
        if change == FrameChange::None && !was_aligned && self.current.aligned() {
            change = FrameChange::Aligned;
        }
        change
    }

    /// A correction Δ (mm) of component C: moves the current session's anchor.
    pub fn correct(&mut self, delta: P2) {
        self.w_sum += delta;
        if let Some((pa, _)) = self.current.anchor.as_mut() {
            *pa += delta;
        }
    }

    /// An instance ended with estimate `s_est`; `hover_vo` holds the raw VO positions of
    /// the current session that hovered during it. Anchors a waiting session on
    /// (s'_i, median hovering x_o), SPEC §7.3's median read as the spatial median
    /// (`types::spatial_median`), which turns with the session's axes; returns whether it did.
    /// Also restarts the θ motion reference (SPEC §7.3: motion since the later of the
    /// session start and the end of the last instance).
    pub fn instance_ended(&mut self, s_est: Option<P2>, hover_vo: &[P2]) -> bool {
        if !self.session_mode {
            return false;
        }
        let s = &mut self.current;
        if s.theta.is_none() {
            s.motion_ref = None;
        }
        if s.pending == Pending::None {
            return false;
        }
        let median = (!hover_vo.is_empty()).then(|| spatial_median(hover_vo, None));
        match (s_est, median) {
            (Some(est), Some(m)) => {
                s.anchor = Some((est, m));
                s.pending = Pending::None;
                true
            }
            _ => {
                s.pending = Pending::NextStop;
                false
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn world_mode_is_x_plus_w() {
        let mut f = Frames::new(false, 150.0);
        assert_eq!(f.map(p2(10.0, 20.0)), Some(p2(10.0, 20.0)));
        f.correct(p2(5.0, -5.0));
        assert_eq!(f.map(p2(10.0, 20.0)), Some(p2(15.0, 15.0)));
        assert_eq!(
            f.see(p2(0.0, 0.0), Some(3), None, None, false, None),
            FrameChange::None
        );
        assert_eq!(f.w(), p2(5.0, -5.0));
    }

    #[test]
    fn session_anchored_at_the_last_stop_and_rotated_by_the_plan() {
        let mut f = Frames::new(true, 150.0);
        // New session at (0,0) while still hovering at the stop estimate (1000, 500).
        assert_eq!(
            f.see(
                p2(0.0, 0.0),
                Some(1),
                None,
                Some(p2(1000.0, 500.0)),
                false,
                Some(0.0)
            ),
            FrameChange::NewSession
        );
        assert!(!f.session().aligned(), "θ unknown until it moves");
        // The planned segment heads +y (bearing π/2); the VO sees its motion along +x.
        assert_eq!(
            f.see(
                p2(100.0, 0.0),
                Some(1),
                None,
                None,
                false,
                Some(std::f64::consts::FRAC_PI_2)
            ),
            FrameChange::None
        );
        assert_eq!(
            f.see(
                p2(160.0, 0.0),
                Some(1),
                None,
                None,
                false,
                Some(std::f64::consts::FRAC_PI_2)
            ),
            FrameChange::Aligned
        );
        let y = f.map(p2(200.0, 0.0)).expect("aligned");
        assert_relative_eq!(y.x, 1000.0, epsilon = 1e-9);
        assert_relative_eq!(y.y, 700.0, epsilon = 1e-9);
    }

    #[test]
    fn session_started_mid_segment_anchors_at_the_next_stop() {
        let mut f = Frames::new(true, 150.0);
        f.see(p2(0.0, 0.0), Some(2), Some(0.0), None, false, None);
        assert_eq!(f.session().pending, Pending::NextStop);
        assert!(f.map(p2(0.0, 0.0)).is_none());
        // Their spatial median is the middle one: the others pull it equally every way.
        let hover = [
            p2(500.0, 1.0),
            p2(501.0, 0.0),
            p2(500.0, 0.0),
            p2(499.0, 0.0),
            p2(500.0, -1.0),
        ];
        assert!(f.instance_ended(Some(p2(2000.0, 0.0)), &hover));
        assert_eq!(f.map(p2(500.0, 0.0)), Some(p2(2000.0, 0.0)));
        f.correct(p2(0.0, 10.0));
        assert_eq!(f.map(p2(500.0, 0.0)), Some(p2(2000.0, 10.0)));
    }
}
