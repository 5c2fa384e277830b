//! The sensors' delays applied live: records held until no record still to come can
//! precede them (SPEC §2's merge, done as the records arrive).

use std::collections::VecDeque;

use crate::run::next_merged;
use crate::types::{Sample, UwbSample, VoSample};

/// Most records the reorder holds; past it the earliest is released out of turn, with a
/// warning (a delay far longer than a real sensor's, or one sensor's clock far ahead).
pub const MAX_HELD: usize = 65_536;

/// The sensors' delays (SPEC §2: subtracted from each sensor's timestamps, the logs then
/// merged on the corrected times, UWB first on equal times) applied to records as they
/// come: each is held until no record still to come can precede it.
///
/// Records arrive in the order of their own (uncorrected) times, as a companion computer
/// stamping both sensors on one clock forwards them, or at most `time.arrival_jitter_s`
/// (J) behind a later-stamped record; within a sensor they never go back (SPEC §2). A
/// record still to come is then at or after `t_max − J`, `t_max` the latest time seen, and
/// after its delay at or after `t_max − J − d`; so a held UWB record is released once its
/// corrected time is at most `t_max − J − d_vo`, a held VO record once its corrected time
/// is below `t_max − J − d_uwb` (UWB first on equal times), the earlier first. On such
/// records the releases are exactly [`crate::run::merged`]'s order; a record that comes
/// later still is released as soon as it comes, the pipeline taking either sensor's
/// samples in any order between them. What it costs is latency: the later sensor's
/// records wait |d_uwb − d_vo| + J and one record more, or, on live input, until a quiet
/// spell has made them due ([`StreamEngine::idle`](super::StreamEngine::idle)).
#[derive(Debug)]
pub(super) struct Reorder {
    pub(super) uwb_delay_s: f64,
    pub(super) vo_delay_s: f64,
    pub(super) jitter_s: f64,
    /// The records held, on their own times ([`next_merged`] subtracts the delays).
    uwb: VecDeque<UwbSample>,
    vo: VecDeque<VoSample>,
    /// The latest uncorrected time seen.
    t_max: f64,
    /// The corrected time of the latest record held of each sensor.
    last_uwb: f64,
    last_vo: f64,
    /// How long no record has come (s of the caller's clock), from
    /// [`StreamEngine::idle`](super::StreamEngine::idle); 0 again at the next record.
    pub(super) quiet_s: f64,
}

impl Reorder {
    pub(super) fn new(uwb_delay_s: f64, vo_delay_s: f64, jitter_s: f64) -> Self {
        Self {
            uwb_delay_s,
            vo_delay_s,
            jitter_s,
            uwb: VecDeque::new(),
            vo: VecDeque::new(),
            t_max: f64::NEG_INFINITY,
            last_uwb: f64::NEG_INFINITY,
            last_vo: f64::NEG_INFINITY,
            quiet_s: 0.0,
        }
    }

    pub(super) fn len(&self) -> usize {
        self.uwb.len() + self.vo.len()
    }

    /// Holds `s`; `Err` with the corrected times of `s` and of its sensor's previous record
    /// when it goes back on them (the pipeline would drop it, SPEC §2).
    pub(super) fn hold(&mut self, s: Sample) -> Result<(), (f64, f64)> {
        let (last, delay) = match s {
            Sample::Uwb(_) => (&mut self.last_uwb, self.uwb_delay_s),
            Sample::Vo(_) => (&mut self.last_vo, self.vo_delay_s),
        };
        let t = s.t_s() - delay;
        if t < *last {
            return Err((t, *last));
        }
        *last = t;
        self.t_max = self.t_max.max(s.t_s());
        self.quiet_s = 0.0;
        match s {
            Sample::Uwb(u) => self.uwb.push_back(u),
            Sample::Vo(v) => self.vo.push_back(v),
        }
        Ok(())
    }

    /// The next record in replay's order ([`next_merged`], its delay subtracted) if its
    /// turn has come; with `all`, whatever may still come (the end of the stream, or a
    /// full buffer).
    pub(super) fn release(&mut self, all: bool) -> Option<Sample> {
        let next = next_merged(
            self.uwb.front(),
            self.vo.front(),
            (self.uwb_delay_s, self.vo_delay_s),
        )?;
        // Both held: the earlier goes, as nothing still to come of either sensor can be
        // earlier than what that sensor already holds.
        let both = !self.uwb.is_empty() && !self.vo.is_empty();
        let due = self.t_max + self.quiet_s - self.jitter_s;
        let turn = all
            || both
            || match next {
                Sample::Uwb(u) => u.t_s <= due - self.vo_delay_s,
                Sample::Vo(v) => v.t_s < due - self.uwb_delay_s,
            };
        if !turn {
            return None;
        }
        match next {
            Sample::Uwb(_) => drop(self.uwb.pop_front()),
            Sample::Vo(_) => drop(self.vo.pop_front()),
        }
        Some(next)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::p2;

    /// What `r` releases after each record (`"u"`/`"v"` and the corrected time).
    fn releases(r: &mut Reorder, all: bool) -> Vec<(&'static str, f64)> {
        std::iter::from_fn(|| r.release(all))
            .map(|s| match s {
                Sample::Uwb(u) => ("u", u.t_s),
                Sample::Vo(v) => ("v", v.t_s),
            })
            .collect()
    }

    #[test]
    fn the_reorder_buffer_merges_on_the_corrected_times_as_replay_does() {
        let uwb = |t| Sample::Uwb(UwbSample::at(t, p2(0.0, 0.0)));
        let vo = |t| Sample::Vo(VoSample::at(t, p2(0.0, 0.0)));
        // UWB 0.25 s late (times on a binary grid, so that every difference is exact).
        let mut r = Reorder::new(0.25, 0.0, 0.0);
        let mut got = Vec::new();
        for s in [vo(0.0), vo(0.125), uwb(0.25), vo(0.25), vo(0.375), uwb(0.5)] {
            r.hold(s).expect("in order");
            got.push(releases(&mut r, false));
        }
        let none: Vec<(&str, f64)> = Vec::new();
        assert_eq!(
            got,
            [
                // VO waits for any UWB that could still precede it...
                none.clone(),
                none.clone(),
                // ...and the UWB fix of 0.25 s, corrected to 0, goes first on the tie.
                vec![("u", 0.0)],
                // VO at 0 is due once anything later than 0.25 s of raw time came.
                none.clone(),
                vec![("v", 0.0)],
                // A fix corrected to 0.25 s: VO before it, then it (first on the tie).
                vec![("v", 0.125), ("u", 0.25)],
            ]
        );
        assert_eq!(releases(&mut r, false), none);
        assert_eq!(releases(&mut r, true), [("v", 0.25), ("v", 0.375)]);
        // A record going back within its sensor is refused with both corrected times.
        assert_eq!(r.hold(uwb(0.375)), Err((0.125, 0.25)));
        // A late VO delay holds the UWB instead.
        let mut r = Reorder::new(0.0, 0.5, 0.0);
        r.hold(uwb(1.0)).expect("first");
        assert_eq!(releases(&mut r, false), none);
        r.hold(vo(1.0)).expect("in order");
        assert_eq!(releases(&mut r, false), [("v", 0.5)]);
        r.hold(vo(1.5)).expect("in order");
        assert_eq!(releases(&mut r, false), [("u", 1.0), ("v", 1.0)]);
    }
}
