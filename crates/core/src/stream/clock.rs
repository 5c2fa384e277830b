//! A sensor clock that stepped back, followed onto the stream's clock (beyond SPEC:
//! `time.clock_step = "rebase"`).

use crate::methods::SENSORS;
use crate::types::Sample;

/// Beyond SPEC, `time.clock_step = "rebase"`: a sensor whose clock stepped back by more
/// than `ekf.gap_s` (a T265 whose clock restarted with it, an NTP step on a bridge) has its
/// later records moved onto the stream's clock, where SPEC §2 drops them until their times
/// pass the step, which for a restarted clock is the rest of the flight.
///
/// A step is taken for a clock that went back, not a record out of turn, at a VO record
/// behind that starts a new session (its `reset` changed), or at the second record in a
/// row behind, not before the first, and behind the other sensor's latest record too: a
/// record stamped far *ahead* (a glitch, `time.glitch_ahead_s`) leaves the records after it
/// level with the other sensor's, so it is not taken for one, and without the other sensor
/// nothing is. The first record on the new clock is then placed at the latest time of
/// either sensor: records come in stamp order, so that is the stream's "now" to within a
/// sample interval of the sparser sensor, which is what the move can leave between the
/// two sensors' times. The first record of a step found by two in a row is dropped as the
/// pipeline drops it. On one clock stepped back (both sensors), each sensor is moved in
/// turn by its own step, which agree within as much.
#[derive(Debug)]
pub(super) struct ClockRebase {
    gap_s: f64,
    /// Per sensor (UWB, VO): added to its stamps (s).
    offset: [f64; 2],
    /// The latest moved stamp passed on ([`ClockRebase::passed`]).
    last: [f64; 2],
    /// The record just before, when it was behind by a step: its moved stamp, and the
    /// latest time of either sensor when it came.
    behind: [Option<(f64, f64)>; 2],
    /// The latest VO record's `reset`.
    reset: Option<i64>,
}

impl ClockRebase {
    pub(super) fn new(gap_s: f64) -> Self {
        Self {
            gap_s,
            offset: [0.0; 2],
            last: [f64::NEG_INFINITY; 2],
            behind: [None; 2],
            reset: None,
        }
    }

    /// `s` on the stream's clock, and the warning a step taken gives.
    pub(super) fn apply(&mut self, mut s: Sample) -> (Sample, Option<String>) {
        let (k, new_session) = match &s {
            Sample::Uwb(_) => (0, false),
            Sample::Vo(v) => {
                let changed = matches!((v.reset, self.reset), (Some(a), Some(b)) if a != b);
                self.reset = v.reset.or(self.reset);
                (1, changed)
            }
        };
        let raw = s.t_s();
        let t = raw + self.offset[k];
        let mut warning = None;
        if t < self.last[k] - self.gap_s {
            let other = self.last[1 - k];
            let behind_other = other.is_finite() && t < other - self.gap_s;
            let now = self.last[k].max(other);
            let start = match self.behind[k] {
                _ if new_session => Some((t, now)),
                Some((b, then)) if behind_other && t >= b => Some((b, then)),
                _ => None,
            };
            self.behind[k] = None;
            // A move that leaves the stamps finite (any finite stamps can come in).
            let start = start.filter(|&(start, now)| {
                let offset = self.offset[k] + (now - start);
                offset.is_finite() && (raw + offset).is_finite()
            });
            if let Some((start, now)) = start {
                let (shift, own) = (now - start, start - self.offset[k]);
                self.offset[k] += shift;
                let why = if new_session {
                    "at a new VO session"
                } else {
                    "two records in a row, behind the other sensor's too"
                };
                warning = Some(format!(
                    "the {}'s clock went back by {:.3} s ({why}): its records from {own:.6} \
                     s on its clock are moved on by {shift:.6} s, onto the stream's clock, \
                     where the sensors' times may differ by up to a sample interval \
                     (time.clock_step = \"rebase\")",
                    SENSORS[k],
                    self.last[k] - start,
                ));
            } else {
                self.behind[k] = Some((t, now));
            }
        } else {
            self.behind[k] = None;
        }
        let t = raw + self.offset[k];
        match &mut s {
            Sample::Uwb(u) => u.t_s = t,
            Sample::Vo(v) => v.t_s = t,
        }
        (s, warning)
    }

    /// `s`, moved, was passed on: not held as a possible glitch, or held and let go
    /// ([`StreamEngine::screen`](super::StreamEngine::screen)). Only such records count as
    /// a sensor's latest, so that a glitch stamped far ahead, which the screen drops, moves
    /// no clock.
    pub(super) fn passed(&mut self, s: &Sample) {
        let k = usize::from(matches!(s, Sample::Vo(_)));
        self.last[k] = self.last[k].max(s.t_s());
    }
}
