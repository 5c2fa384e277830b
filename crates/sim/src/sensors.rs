//! The two sensors of the testbed: UWB at range level with NLOS, multipath and anchor
//! loss, trilaterated like the tag firmware; and a VO that drifts, underestimates
//! displacement near surface X, and reboots into a new session (SPEC §11).

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Exp1, StandardNormal};
use scfuse_core::multilat::{self, Anchor};
use scfuse_core::{p2, UwbSample, VoSample, P2};

use crate::flight::Flight;
use crate::scenario::{Case, UwbModel, VoModel};

/// Distance from `c` to the segment `a`–`b`.
fn seg_dist(c: P2, a: P2, b: P2) -> f64 {
    let ab = b - a;
    let l2 = ab.norm_squared();
    let f = if l2 > 0.0 {
        ((c - a).dot(&ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (c - (a + ab * f)).norm()
}

/// Per-flight draws of the UWB faults: which stops lose which anchor; plus the injected
/// faults of the fault matrix ([`crate::fault`]).
#[derive(Clone, Debug, PartialEq)]
pub struct UwbFaults {
    /// `(stop, anchor index)` pairs with an intermittent anchor during the hover.
    pub anchor_loss: Vec<(usize, usize)>,
    /// Injected faults over time windows.
    pub windows: Vec<UwbWindow>,
}

/// An injected UWB fault over `[t0, t1)` (s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UwbWindow {
    /// Start (s).
    pub t0: f64,
    /// End (s).
    pub t1: f64,
    /// What happens.
    pub kind: UwbFault,
}

/// What an injected UWB fault does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum UwbFault {
    /// No fix at all.
    Outage,
    /// The anchor is not heard: fixes from the others.
    AnchorOut(usize),
    /// The anchor's ranges gain a bias (mm): an NLOS burst.
    RangeBias(usize, f64),
}

impl UwbFaults {
    fn at(&self, t: f64) -> impl Iterator<Item = UwbFault> + '_ {
        self.windows
            .iter()
            .filter(move |w| w.t0 <= t && t < w.t1)
            .map(|w| w.kind)
    }
}

impl UwbFaults {
    /// Draws the faults for a flight.
    pub fn draw(m: &UwbModel, n_stops: usize, rng: &mut ChaCha8Rng) -> Self {
        let mut stops: Vec<usize> = (0..n_stops).collect();
        let mut anchor_loss = Vec::new();
        for _ in 0..m.anchor_loss_stops.min(n_stops) {
            let k = rng.gen_range(0..stops.len());
            let s = stops.swap_remove(k);
            anchor_loss.push((s, rng.gen_range(0..m.anchors.len())));
        }
        anchor_loss.sort_unstable();
        Self {
            anchor_loss,
            windows: Vec::new(),
        }
    }
}

/// Simulates every UWB fix of the flight.
pub fn uwb(
    m: &UwbModel,
    flight: &Flight,
    tag_z: f64,
    faults: &UwbFaults,
    rng: &mut ChaCha8Rng,
) -> Vec<UwbSample> {
    let anchors: Vec<Anchor> = m
        .anchors
        .iter()
        .map(|a| Anchor {
            x: a[0],
            y: a[1],
            z: a[2],
        })
        .collect();
    let mut out = Vec::new();
    let period = 1.0 / m.rate_hz;
    let end = flight.duration();
    let mut last = flight.pose(0.0).p;
    let mut k = 0u64;
    let mut ranges = Vec::with_capacity(anchors.len());
    loop {
        let t_nom = k as f64 * period;
        if t_nom > end {
            break;
        }
        k += 1;
        let t = (t_nom + rng.gen_range(-1.0..=1.0) * m.jitter_s).max(0.0);
        // Draw every random number of the fix whether or not it is dropped, so a change of
        // the dropout rate does not reshuffle the rest of the flight.
        let dropped = rng.gen_bool(m.dropout);
        let pose = flight.pose(t);
        ranges.clear();
        for (ai, a) in anchors.iter().enumerate() {
            let ap = p2(a.x, a.y);
            let dz = tag_z - a.z;
            let n: f64 = rng.sample(StandardNormal);
            let mut r = ((pose.p - ap).norm_squared() + dz * dz).sqrt() + m.range_sd_mm * n;
            for c in &m.columns {
                let d = seg_dist(p2(c.x, c.y), pose.p, ap);
                if d < c.radius_mm {
                    r += c.bias_mm * (1.0 - d / c.radius_mm);
                }
            }
            if let Some(z) = &m.multipath_zone {
                // The workstations reflect the paths to the far anchors: their ranges grow
                // and shrink together along y (a triangle wave), a zig-zag across the path.
                if z.contains(pose.p.x, pose.p.y) && a.x > 0.5 * (z.x0 + z.x1) + 1000.0 {
                    let phase = 2.0 * std::f64::consts::PI * pose.p.y / m.multipath_wavelength_mm;
                    r += m.multipath_mm * std::f64::consts::FRAC_2_PI * phase.sin().asin();
                }
            }
            let lossy = pose
                .stop
                .is_some_and(|s| faults.anchor_loss.contains(&(s, ai)));
            let corrupt = rng.gen_bool(m.anchor_loss_prob);
            let extra: f64 = m.anchor_loss_mean_mm * rng.sample::<f64, _>(Exp1);
            if lossy && corrupt {
                r += extra;
            }
            let mut heard = true;
            for f in faults.at(t) {
                match f {
                    UwbFault::AnchorOut(k) if k == ai => heard = false,
                    UwbFault::RangeBias(k, b) if k == ai => r += b,
                    _ => {}
                }
            }
            if heard {
                ranges.push((*a, r.max(0.0)));
            }
        }
        if dropped || faults.at(t).any(|f| f == UwbFault::Outage) {
            continue;
        }
        if let Some(fix) = multilat::solve(&ranges, tag_z, last) {
            last = fix.p_mm;
            out.push(UwbSample {
                t_s: t,
                p_world_mm: fix.p_mm,
                z_mm: None,
                quality: Some(fix.rms_residual_mm),
            });
        }
    }
    out.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    out
}

fn rot(theta: f64, v: P2) -> P2 {
    let (s, c) = theta.sin_cos();
    p2(c * v.x - s * v.y, s * v.x + c * v.y)
}

/// A streaming VO: call [`Vo::next`] for samples in time order, [`Vo::reboot`] when the
/// fuser asks for a restart.
#[derive(Clone, Debug)]
pub struct Vo {
    m: VoModel,
    loss_scale: f64,
    world_frame: bool,
    k: u64,
    acc: P2,
    prev_truth: P2,
    session: i64,
    origin: P2,
    theta: f64,
    outage_until: f64,
    pending_reboot: Option<f64>,
    rng: ChaCha8Rng,
}

impl Vo {
    /// A VO for `case`. With `world_frame` the output is in the plan frame and never
    /// reboots (the paper's offline reading); otherwise each session has its own frame.
    pub fn new(
        m: &VoModel,
        case: Case,
        world_frame: bool,
        flight: &Flight,
        mut rng: ChaCha8Rng,
    ) -> Self {
        let loss_scale = match case {
            Case::Best => m.scale,
            Case::Worst => rng.gen_range(m.loss_scale[0]..=m.loss_scale[1]),
        };
        let p0 = flight.pose(0.0);
        Self {
            m: m.clone(),
            loss_scale,
            world_frame,
            k: 0,
            acc: p0.p,
            prev_truth: p0.p,
            session: 0,
            origin: p0.p,
            theta: p0.yaw,
            outage_until: f64::NEG_INFINITY,
            pending_reboot: None,
            rng,
        }
    }

    /// The displacement scale inside the loss zone for this flight.
    pub fn loss_scale(&self) -> f64 {
        self.loss_scale
    }

    /// Time of the next sample.
    pub fn next_t(&self) -> f64 {
        self.k as f64 / self.m.rate_hz
    }

    /// Asks for a reboot at `t`: no output for the reboot gap, then a new session whose
    /// frame starts at the current pose with its accumulated error reset.
    pub fn reboot(&mut self, t: f64) {
        self.reboot_with_gap(t, self.m.reboot_gap_s);
    }

    /// [`Vo::reboot`] with its own output gap (s): a storm of resets has short ones.
    pub fn reboot_with_gap(&mut self, t: f64, gap_s: f64) {
        if !self.world_frame && self.pending_reboot.is_none() && t >= self.outage_until {
            self.outage_until = t + gap_s;
            self.pending_reboot = Some(t);
        }
    }

    /// Advances to the next tick; returns its sample unless the VO is rebooting.
    pub fn next(&mut self, flight: &Flight) -> Option<VoSample> {
        let t = self.next_t();
        self.k += 1;
        let dt = 1.0 / self.m.rate_hz;
        let pose = flight.pose(t);
        let d = pose.p - self.prev_truth;
        self.prev_truth = pose.p;
        let mid = pose.p - d * 0.5;
        let scale = if self.m.loss_zone.contains(mid.x, mid.y) {
            self.loss_scale
        } else {
            self.m.scale
        };
        let sd = self.m.drift_mm_sqrt_s * dt.sqrt();
        let drift = p2(sd * self.draw(), sd * self.draw());
        let white = p2(self.m.noise_mm * self.draw(), self.m.noise_mm * self.draw());
        self.acc += d * scale + drift;
        if t < self.outage_until {
            return None;
        }
        if self.pending_reboot.take().is_some() {
            self.session += 1;
            self.acc = pose.p;
            self.origin = pose.p;
            self.theta = pose.yaw;
        }
        let p_vo = if self.world_frame {
            self.acc
        } else {
            rot(-self.theta, self.acc - self.origin)
        };
        Some(VoSample {
            t_s: t,
            p_vo_mm: p_vo + white,
            z_mm: None,
            yaw_rad: Some(scfuse_core::ekf::wrap_angle(
                pose.yaw - if self.world_frame { 0.0 } else { self.theta },
            )),
            platform_yaw_rad: None,
            reset: (!self.world_frame).then_some(self.session),
            confidence: Some(if scale < 0.9 { 1.0 } else { 3.0 }),
        })
    }

    fn draw(&mut self) -> f64 {
        self.rng.sample(StandardNormal)
    }
}
