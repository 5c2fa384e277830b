//! The true trajectory: straight segments with trapezoidal speed between the stops, a
//! hover at each with a few mm of smooth wobble, and the yaw turned toward the next
//! segment during the hover (SPEC §11).

use rand::Rng;
use scfuse_core::{p2, P2};

use crate::scenario::FlightModel;

#[derive(Clone, Debug)]
enum Kind {
    Hover {
        stop: Option<usize>,
        at: P2,
        yaw0: f64,
        yaw1: f64,
        phase: [f64; 4],
    },
    Move {
        a: P2,
        b: P2,
    },
}

#[derive(Clone, Debug)]
struct Phase {
    t0: f64,
    dur: f64,
    kind: Kind,
}

/// The state of the drone at an instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Position (mm), world frame.
    pub p: P2,
    /// Heading of the platform (rad), world frame.
    pub yaw: f64,
    /// The stop being hovered at (plan index), if hovering at a planned stop.
    pub stop: Option<usize>,
}

/// The whole flight.
#[derive(Clone, Debug)]
pub struct Flight {
    phases: Vec<Phase>,
    wobble_mm: f64,
    cruise: f64,
    accel: f64,
    /// Stopping points (mm).
    pub plan: Vec<P2>,
    /// Hover time of each stop (s).
    pub hover_s: Vec<f64>,
}

fn bearing(a: P2, b: P2) -> f64 {
    (b.y - a.y).atan2(b.x - a.x)
}

/// Distance along a trapezoidal-speed segment of length `l` after `t` seconds, and the
/// segment's duration.
pub fn trapezoid(l: f64, t: f64, v: f64, a: f64) -> (f64, f64) {
    let (ta, v) = if v * v / a > l {
        ((l / a).sqrt(), (l * a).sqrt())
    } else {
        (v / a, v)
    };
    let tc = if v > 0.0 { (l - a * ta * ta) / v } else { 0.0 };
    let total = 2.0 * ta + tc;
    let t = t.clamp(0.0, total);
    let s = if t < ta {
        0.5 * a * t * t
    } else if t < ta + tc {
        0.5 * a * ta * ta + v * (t - ta)
    } else {
        let r = total - t;
        l - 0.5 * a * r * r
    };
    (s, total)
}

impl Flight {
    /// Lays out the flight; `rng` draws the hover times and wobble phases.
    pub fn new(m: &FlightModel, rng: &mut impl Rng) -> Self {
        let plan: Vec<P2> = m.stops.iter().map(|s| p2(s[0], s[1])).collect();
        let n = plan.len();
        let mut phases = Vec::new();
        let mut hover_s = Vec::new();
        let mut t = 0.0;
        let mut yaw = bearing(plan[0], plan[1]);
        for k in 0..n {
            let next = if k + 1 < n {
                Some(plan[k + 1])
            } else if m.closed {
                Some(plan[0])
            } else {
                None
            };
            let yaw1 = next.map_or(yaw, |b| bearing(plan[k], b));
            let h = m.hover_s + rng.gen_range(-1.0..=1.0) * m.hover_jitter_s;
            hover_s.push(h);
            let phase = [
                rng.gen_range(0.0..6.3),
                rng.gen_range(0.0..6.3),
                rng.gen_range(0.0..6.3),
                rng.gen_range(0.0..6.3),
            ];
            phases.push(Phase {
                t0: t,
                dur: h,
                kind: Kind::Hover {
                    stop: Some(k),
                    at: plan[k],
                    yaw0: yaw,
                    yaw1,
                    phase,
                },
            });
            t += h;
            yaw = yaw1;
            if let Some(b) = next {
                let (_, dur) = trapezoid((b - plan[k]).norm(), 0.0, m.cruise_mm_s, m.accel_mm_s2);
                phases.push(Phase {
                    t0: t,
                    dur,
                    kind: Kind::Move { a: plan[k], b },
                });
                t += dur;
            }
        }
        if m.closed && m.final_hover_s > 0.0 {
            phases.push(Phase {
                t0: t,
                dur: m.final_hover_s,
                kind: Kind::Hover {
                    stop: None,
                    at: plan[0],
                    yaw0: yaw,
                    yaw1: yaw,
                    phase: [0.0; 4],
                },
            });
        }
        Self {
            phases,
            wobble_mm: m.wobble_mm,
            cruise: m.cruise_mm_s,
            accel: m.accel_mm_s2,
            plan,
            hover_s,
        }
    }

    /// The first hover at plan stop `stop`: `(start, end)` in s.
    pub fn hover_interval(&self, stop: usize) -> Option<(f64, f64)> {
        self.phases.iter().find_map(|ph| match ph.kind {
            Kind::Hover { stop: Some(s), .. } if s == stop => Some((ph.t0, ph.t0 + ph.dur)),
            _ => None,
        })
    }

    /// Duration of the flight (s).
    pub fn duration(&self) -> f64 {
        self.phases.last().map_or(0.0, |p| p.t0 + p.dur)
    }

    /// The pose at time `t` (clamped to the flight).
    pub fn pose(&self, t: f64) -> Pose {
        let t = t.clamp(0.0, self.duration());
        let i = self.phases.partition_point(|p| p.t0 <= t).saturating_sub(1);
        let ph = &self.phases[i];
        let tau = (t - ph.t0).clamp(0.0, ph.dur);
        match ph.kind {
            Kind::Hover {
                stop,
                at,
                yaw0,
                yaw1,
                phase,
            } => {
                // Smooth wobble that vanishes at both ends of the hover.
                let env = if ph.dur > 0.0 {
                    (std::f64::consts::PI * tau / ph.dur).sin()
                } else {
                    0.0
                };
                let w = self.wobble_mm * env;
                let off = p2(
                    w * (0.7 * (2.1 * tau + phase[0]).sin() + 0.3 * (5.3 * tau + phase[1]).sin()),
                    w * (0.7 * (1.7 * tau + phase[2]).sin() + 0.3 * (4.1 * tau + phase[3]).sin()),
                );
                // Turn toward the next segment over the middle half of the hover.
                let f = if ph.dur > 0.0 {
                    ((tau / ph.dur - 0.25) * 2.0).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                let dyaw = scfuse_core::ekf::wrap_angle(yaw1 - yaw0);
                Pose {
                    p: at + off,
                    yaw: scfuse_core::ekf::wrap_angle(yaw0 + dyaw * f),
                    stop,
                }
            }
            Kind::Move { a, b } => {
                let l = (b - a).norm();
                let (s, _) = trapezoid(l, tau, self.cruise, self.accel);
                Pose {
                    p: a + (b - a) * (s / l.max(1e-9)),
                    yaw: bearing(a, b),
                    stop: None,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn trapezoid_reaches_the_end_with_bounded_speed() {
        for l in [100.0, 500.0, 707.1, 2000.0] {
            let (_, total) = trapezoid(l, 0.0, 400.0, 400.0);
            assert!((trapezoid(l, total, 400.0, 400.0).0 - l).abs() < 1e-9);
            let mut prev = 0.0;
            for k in 1..=1000 {
                let t = total * k as f64 / 1000.0;
                let s = trapezoid(l, t, 400.0, 400.0).0;
                assert!((s - prev) / (total / 1000.0) <= 400.0 + 1e-6);
                prev = s;
            }
        }
    }

    #[test]
    fn the_lab_flight_hovers_at_every_stop_and_returns() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let f = Flight::new(&FlightModel::default(), &mut rng);
        let mut seen = [false; 16];
        let mut t = 0.0;
        let mut prev = f.pose(0.0).p;
        while t < f.duration() {
            let p = f.pose(t);
            assert!(
                (p.p - prev).norm() <= 400.0 * 0.01 + 0.5,
                "continuous at {t}"
            );
            prev = p.p;
            if let Some(s) = p.stop {
                seen[s] = true;
                assert!((p.p - f.plan[s]).norm() <= 2.0 * 2f64.sqrt() + 1e-9);
            }
            t += 0.01;
        }
        assert!(seen.iter().all(|&s| s));
        assert!((f.pose(f.duration()).p - f.plan[0]).norm() < 1e-6);
        assert!(
            f.duration() > 16.0 * 4.5 && f.duration() < 200.0,
            "{}",
            f.duration()
        );
    }
}
