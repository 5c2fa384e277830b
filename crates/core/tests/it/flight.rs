//! A synthetic flight built inside the tests: the 16-stop plan of SPEC §11 flown with
//! trapezoidal speed and 5 s hovers, Gaussian UWB at 27 Hz and a 200 Hz VO that can
//! under-report chosen segments (its error then persists, as a real VO's does).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use scfuse_core::io::{TruthSample, VoLog};
use scfuse_core::{p2, UwbSample, VoSample, P2};

pub fn lab_plan() -> Vec<P2> {
    [
        (1000.0, 0.0),
        (1500.0, 0.0),
        (2000.0, 0.0),
        (2500.0, 500.0),
        (3000.0, 1000.0),
        (3000.0, 1500.0),
        (3000.0, 2000.0),
        (2500.0, 2500.0),
        (2000.0, 3000.0),
        (1500.0, 3000.0),
        (1000.0, 3000.0),
        (500.0, 2500.0),
        (0.0, 2000.0),
        (0.0, 1500.0),
        (0.0, 1000.0),
        (500.0, 500.0),
    ]
    .iter()
    .map(|&(x, y)| p2(x, y))
    .collect()
}

pub struct Flight {
    pub plan: Vec<P2>,
    pub truth: Vec<TruthSample>,
    pub uwb: Vec<UwbSample>,
    pub vo: VoLog,
}

pub struct FlightSpec {
    pub seed: u64,
    pub uwb_sd_mm: f64,
    /// (segment index k: from stop k to stop k+1, VO scale on it)
    pub vo_scale: Vec<(usize, f64)>,
    pub hover_s: f64,
    pub uwb_hz: f64,
    /// Amplitude (mm) of a 1 Hz wobble at every hover, vanishing at both of its ends
    /// (peak speed about 6 × this per second).
    pub wobble_mm: f64,
}

impl Default for FlightSpec {
    fn default() -> Self {
        Self {
            seed: 1,
            uwb_sd_mm: 70.0,
            vo_scale: vec![],
            hover_s: 5.0,
            uwb_hz: 27.0,
            wobble_mm: 0.0,
        }
    }
}

/// Position along a trapezoidal-speed segment of length `l` at time `t` from its start.
fn trapezoid(l: f64, t: f64, v: f64, a: f64) -> (f64, f64) {
    let ta = v / a;
    let (ta, v) = if a * ta * ta > l {
        ((l / a).sqrt(), (l * a).sqrt())
    } else {
        (ta, v)
    };
    let tc = (l - a * ta * ta) / v;
    let total = 2.0 * ta + tc;
    let t = t.clamp(0.0, total);
    if t < ta {
        (0.5 * a * t * t, total)
    } else if t < ta + tc {
        (0.5 * a * ta * ta + v * (t - ta), total)
    } else {
        let r = total - t;
        (l - 0.5 * a * r * r, total)
    }
}

pub fn fly(spec: &FlightSpec) -> Flight {
    let plan = lab_plan();
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let uwb_noise = Normal::new(0.0, spec.uwb_sd_mm).expect("sd");
    let vo_noise = Normal::new(0.0, 1.0).expect("sd");
    // Phases: hover at stop k, then segment k -> k+1 (the last returns to the start).
    let mut phases: Vec<(f64, Option<usize>, P2, P2, f64)> = vec![]; // (duration, hover stop, a, b, scale)
    for k in 0..plan.len() {
        phases.push((spec.hover_s, Some(k), plan[k], plan[k], 1.0));
        let b = plan[(k + 1) % plan.len()];
        let scale = spec.vo_scale.iter().find(|s| s.0 == k).map_or(1.0, |s| s.1);
        let (_, dur) = trapezoid((b - plan[k]).norm(), 0.0, 400.0, 400.0);
        phases.push((dur, None, plan[k], b, scale));
    }
    phases.push((2.0, None, plan[0], plan[0], 1.0));
    let dt = 1.0 / 200.0;
    let mut truth = vec![];
    let mut vo = vec![];
    let mut vo_pos = plan[0];
    let mut prev_truth = plan[0];
    let mut t0 = 0.0;
    let mut n = 0usize;
    for &(dur, stop, a, b, scale) in &phases {
        let dir = if (b - a).norm() > 0.0 {
            (b - a) / (b - a).norm()
        } else {
            P2::zeros()
        };
        let l = (b - a).norm();
        loop {
            let t = n as f64 * dt;
            if t >= t0 + dur {
                break;
            }
            let p = if l > 0.0 {
                a + dir * trapezoid(l, t - t0, 400.0, 400.0).0
            } else {
                let tau = t - t0;
                let w = spec.wobble_mm * (std::f64::consts::PI * tau / dur).sin();
                let turn = std::f64::consts::TAU * tau;
                a + p2(w * turn.sin(), w * (0.7 * turn).cos())
            };
            vo_pos += (p - prev_truth) * scale;
            prev_truth = p;
            truth.push(TruthSample {
                t_s: t,
                p_world_mm: p,
                stop: stop.map(|s| s as i64),
            });
            vo.push(VoSample::at(
                t,
                vo_pos + p2(vo_noise.sample(&mut rng), vo_noise.sample(&mut rng)),
            ));
            n += 1;
        }
        t0 += dur;
    }
    let end = truth.last().map_or(0.0, |s| s.t_s);
    let mut uwb = vec![];
    let mut t = 0.0;
    while t <= end {
        let j = ((t / dt).round() as usize).min(truth.len() - 1);
        let p = truth[j].p_world_mm;
        uwb.push(UwbSample::at(
            t,
            p + p2(uwb_noise.sample(&mut rng), uwb_noise.sample(&mut rng)),
        ));
        t += 1.0 / spec.uwb_hz;
    }
    Flight {
        plan,
        truth,
        uwb,
        vo: VoLog {
            samples: vo,
            has_reset: false,
        },
    }
}
