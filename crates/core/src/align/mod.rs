//! Aligning real logs before fusion: the delay between the sensors' clocks (cross-
//! correlation of their speed profiles, SPEC §2 `delay_s = "auto"`) and the VO frame in the
//! world (a 2D rigid transform, optionally with scale, fitted to time-matched UWB and VO:
//! `vo_frame = "estimate"`). Both look at whole logs, so they belong to replay; the stream
//! anchors VO sessions online instead (SPEC §7.3). [`OpeningCheck`] runs the same two
//! estimates online, over the first seconds of any run, to warn about a VO whose frame is
//! rotated and about a UWB delay left uncorrected.

use crate::types::{Sample, UwbSample, VoSample, P2};

mod delay;
mod frame;
mod opening;

pub use delay::{
    delay_along, delay_moves, delay_moves_warning, estimate_delay, millis, plus_minus, track_lag,
    Delay, DelayWindow, DELAY_WARN_CORRELATION, DELAY_WARN_S, DELAY_WARN_Z, MAX_DELAY_WINDOWS,
    SPIKE_K, STILL_MM_S,
};
pub use frame::{
    estimate_first_session_frame, estimate_frame, Transform, FRAME_GROSS_K, MIRROR_RATIO,
    POOR_FIT_RATIO,
};
pub use opening::{mirror_warning, Estimated, OpeningCheck};

/// A gap (s) between two samples across which the speed profiles do not interpolate: a
/// sensor outage or a VO reboot is no motion to correlate.
const MAX_GAP_S: f64 = 0.5;

/// The position of the track `(ts, ps)` at `t`, interpolated between the samples on
/// either side; `None` outside the track or across a gap longer than [`MAX_GAP_S`].
fn interp(ts: &[f64], ps: &[P2], t: f64) -> Option<P2> {
    if ts.is_empty() || t < ts[0] || t > ts[ts.len() - 1] {
        return None;
    }
    let j = ts.partition_point(|&x| x < t);
    if j == 0 {
        return Some(ps[0]);
    }
    let (a, b) = (j - 1, j.min(ts.len() - 1));
    let dt = ts[b] - ts[a];
    if dt > MAX_GAP_S {
        return None;
    }
    Some(if dt <= 0.0 {
        ps[b]
    } else {
        ps[a] + (ps[b] - ps[a]) * ((t - ts[a]) / dt)
    })
}

/// The VO's positions with its sessions (SPEC §7.3, a change of `reset`) joined, a sample
/// at a time: each new session is moved to start where the last one ended, so that a
/// reboot's jump back to (0, 0) is no speed (a new session's rotation leaves its speed as
/// it is).
#[derive(Clone, Copy, Debug, Default)]
struct SessionJoin {
    shift: P2,
    last: Option<(Option<i64>, P2)>,
}

impl SessionJoin {
    /// The joined position of the next sample.
    fn push(&mut self, s: &VoSample) -> P2 {
        if let Some((reset, p)) = self.last {
            if s.reset != reset {
                self.shift = p - s.p_vo_mm;
            }
        }
        let p = s.p_vo_mm + self.shift;
        self.last = Some((s.reset, p));
        p
    }
}

/// A sensor's times and positions, as the estimates read them.
#[derive(Clone, Copy, Debug)]
struct Track<'a> {
    t: &'a [f64],
    p: &'a [P2],
}

/// The times and positions the estimates of a delay and a frame read: what the opening
/// check keeps of its samples (40 bytes a VO sample instead of its 104 and 24 a UWB fix
/// instead of 56; on the fusing thread of `fuse` the samples held over the first 60 s were
/// about a third of its page faults), and what [`estimate_delay`] and [`estimate_frame`]
/// take of whole logs.
#[derive(Clone, Debug, Default)]
struct Held {
    tu: Vec<f64>,
    pu: Vec<P2>,
    tv: Vec<f64>,
    /// The VO's positions as logged (the frame check).
    pv: Vec<P2>,
    /// The same with its sessions joined ([`SessionJoin`]; the delay check).
    pj: Vec<P2>,
    join: SessionJoin,
    /// How many of the VO samples belong to its first session (the frame check: a reboot
    /// starts another frame), and that session's `reset`.
    first_session: usize,
    first_reset: Option<Option<i64>>,
}

impl Held {
    /// The tracks of two whole logs.
    fn of(uwb: &[UwbSample], vo: &[VoSample]) -> Self {
        let mut h = Self::default();
        uwb.iter().for_each(|u| h.push_uwb(u));
        vo.iter().for_each(|v| h.push_vo(v));
        h
    }

    fn push(&mut self, s: &Sample) {
        match s {
            Sample::Uwb(u) => self.push_uwb(u),
            Sample::Vo(v) => self.push_vo(v),
        }
    }

    fn push_uwb(&mut self, u: &UwbSample) {
        self.tu.push(u.t_s);
        self.pu.push(u.p_world_mm);
    }

    fn push_vo(&mut self, v: &VoSample) {
        let first = *self.first_reset.get_or_insert(v.reset);
        if self.first_session == self.tv.len() && v.reset == first {
            self.first_session += 1;
        }
        self.tv.push(v.t_s);
        self.pv.push(v.p_vo_mm);
        self.pj.push(self.join.push(v));
    }

    fn len(&self) -> usize {
        self.tu.len() + self.tv.len()
    }

    fn uwb(&self) -> Track<'_> {
        Track {
            t: &self.tu,
            p: &self.pu,
        }
    }

    fn vo(&self) -> Track<'_> {
        Track {
            t: &self.tv,
            p: &self.pv,
        }
    }

    /// [`Self::vo`] up to the end of its first session.
    fn vo_first_session(&self) -> Track<'_> {
        Track {
            t: &self.tv[..self.first_session],
            p: &self.pv[..self.first_session],
        }
    }

    fn vo_joined(&self) -> Track<'_> {
        Track {
            t: &self.tv,
            p: &self.pj,
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::types::p2;

    pub(crate) fn track(t: f64) -> P2 {
        // Stop-and-go along a square: speed varies, which the correlation needs. Hovering at
        // the start before t = 0.
        let t = t.max(0.0);
        let phase = (t / 4.0).floor() as i64;
        let f = ((t % 4.0) - 1.0).clamp(0.0, 2.0) / 2.0;
        let corners = [
            p2(0.0, 0.0),
            p2(1000.0, 0.0),
            p2(1000.0, 1000.0),
            p2(0.0, 1000.0),
        ];
        let (a, b) = (
            corners[phase.rem_euclid(4) as usize],
            corners[(phase + 1).rem_euclid(4) as usize],
        );
        a + (b - a) * f
    }

    /// UWB (27 Hz, 30 mm of noise) and VO (200 Hz) along [`track`]
    /// for `secs`, the UWB's fixes stamped `lag(t)` late.
    pub(crate) fn stamped_late(
        secs: f64,
        lag: impl Fn(f64) -> f64,
    ) -> (Vec<UwbSample>, Vec<VoSample>) {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = Normal::new(0.0, 30.0).expect("sd");
        let uwb = (0..(secs * 27.0) as usize)
            .map(|k| {
                let t = k as f64 / 27.0;
                let noise = p2(n.sample(&mut rng), n.sample(&mut rng));
                UwbSample::at(t + lag(t), track(t) + noise)
            })
            .collect();
        let vo = (0..(secs * 200.0) as usize)
            .map(|k| {
                let t = k as f64 / 200.0;
                VoSample::at(t, track(t))
            })
            .collect();
        (uwb, vo)
    }
}
