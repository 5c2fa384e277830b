//! What two logs and a plan say as a whole, checked at the end of a run, beyond SPEC:
//! whether the logs share one time base in seconds (SPEC §2–§3) and one length unit in
//! millimetres with each other and the plan (SPEC §3). Each mistake otherwise shows only
//! as missed stops or a track that follows the UWB, with nothing to say why. Kept per
//! sample: times, a count and sums of positions ([`Span`]); no sample is held, but for
//! the last five of each sensor while its first [`NOISE_PROBE`] noise terms are taken
//! ([`NoiseProbe`]: two logs given for each other).

use crate::config::EkfConfig;
use crate::types::{Sample, P2};

/// The times and positions a sensor's samples cover: the first and last time, how many,
/// and sums of their positions from the first one (the spread, without the cancellation
/// of coordinates far from the origin).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Span {
    /// Samples.
    n: usize,
    /// Time of the first and of the last sample (s), when `n` > 0; before any, −∞ for
    /// the last, which no sample is behind.
    first_t: f64,
    last_t: f64,
    /// The first sample's position, and the sums of the positions from it and of their
    /// squared lengths.
    origin: P2,
    sum: P2,
    sum_sq: f64,
}

impl Default for Span {
    fn default() -> Self {
        Self {
            n: 0,
            first_t: f64::NEG_INFINITY,
            last_t: f64::NEG_INFINITY,
            origin: P2::zeros(),
            sum: P2::zeros(),
            sum_sq: 0.0,
        }
    }
}

impl Span {
    /// Takes the next sample's time (in time order) and position: a few additions, on
    /// every sample of a run.
    #[inline]
    pub fn push(&mut self, t: f64, p: P2) {
        if self.n == 0 {
            (self.first_t, self.origin) = (t, p);
        }
        self.n += 1;
        self.last_t = t;
        let d = p - self.origin;
        self.sum += d;
        self.sum_sq += d.norm_squared();
    }

    /// Time of the first and of the last sample (s), once there is one.
    pub fn range(&self) -> Option<(f64, f64)> {
        (self.n > 0).then_some((self.first_t, self.last_t))
    }

    /// The span of the samples `(t, p)` (in time order).
    #[cfg(test)]
    fn of(samples: impl IntoIterator<Item = (f64, P2)>) -> Self {
        let mut s = Self::default();
        samples.into_iter().for_each(|(t, p)| s.push(t, p));
        s
    }

    /// Its length (s), when it has 10 samples or more over a positive time: what the
    /// time-base check compares.
    fn length(&self) -> Option<f64> {
        let (a, b) = self.range()?;
        (self.n >= 10 && b > a).then_some(b - a)
    }

    /// The RMS distance (mm) of the positions from their mean, when there are 10 or more
    /// and it is positive.
    fn spread_mm(&self) -> Option<f64> {
        let n = self.n as f64;
        let mean = self.sum / n;
        let s = (self.sum_sq / n - mean.norm_squared()).max(0.0).sqrt();
        (self.n >= 10 && s > 0.0).then_some(s)
    }
}

/// Noise terms ([`crate::inspect`]'s neighbour offsets) each sensor's probe takes from
/// its first samples: enough for a steady median, and 2.6 s of VO, 19 s of UWB at SPEC's
/// rates, so that a stream says it early.
pub const NOISE_PROBE: usize = 512;

/// The fewest noise terms of each sensor the end of a run judges on, when a log was too
/// short for [`NOISE_PROBE`].
pub const NOISE_PROBE_MIN: usize = 32;

/// Tracks of one flight in one unit spread within this factor of each other, a hovering
/// start included (a VO still within a few mm against the UWB's noise); a unit mistaken
/// is a thousand.
pub const SAME_UNIT_SPREAD: f64 = 100.0;

/// A sensor's noise from its first positions, as [`crate::inspect::uwb_noise_sigma_mm`]
/// reads a whole log: the last five positions, and the offsets of the middle one from
/// the median of the others, until there are [`NOISE_PROBE`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NoiseProbe {
    last: [(f64, P2); 5],
    seen: usize,
    d: Vec<P2>,
}

impl NoiseProbe {
    /// Whether it has all the terms it takes.
    #[inline]
    fn full(&self) -> bool {
        self.d.len() >= NOISE_PROBE
    }

    /// Takes the next position (in time order); nothing once it is full.
    fn push(&mut self, t: f64, p: P2) {
        if self.full() {
            return;
        }
        self.last.copy_within(1.., 0);
        self.last[4] = (t, p);
        self.seen += 1;
        if self.seen >= 5 {
            self.d.extend(crate::inspect::neighbour_offset(&self.last));
        }
    }

    /// The per-axis σ (mm), once it has `min` terms.
    fn sigma_mm(&self, min: usize) -> Option<f64> {
        (self.d.len() >= min)
            .then(|| {
                crate::inspect::Noise::of(&self.d)
                    .as_ref()
                    .map(crate::inspect::Noise::sigma_mm)
            })
            .flatten()
    }
}

/// The warning when the VO's first positions are more than
/// [`crate::inspect::SWAPPED_NOISE_RATIO`] times as noisy as the UWB's
/// ([`crate::inspect::swapped_logs`]), each probe with `min` terms at least. Not judged
/// when the two tracks spread more than [`SAME_UNIT_SPREAD`] times apart: one is then in
/// another length unit ([`length_warnings`] says which), and its noise in it.
pub fn swapped_warning(
    (uwb, uwb_span): (&NoiseProbe, &Span),
    (vo, vo_span): (&NoiseProbe, &Span),
    min: usize,
) -> Option<String> {
    if let (Some(a), Some(b)) = (uwb_span.spread_mm(), vo_span.spread_mm()) {
        if a.max(b) > SAME_UNIT_SPREAD * a.min(b) {
            return None;
        }
    }
    let (u, v) = (uwb.sigma_mm(min), vo.sigma_mm(min));
    crate::inspect::swapped_logs(u, v).then(|| {
        format!(
            "the VO's positions are noisier than the UWB's (σ ≈ {:.1} against {:.1} mm per axis, \
             each against the median of its four neighbours, over their first samples), \
             where the UWB is the noisy sensor and the VO the clean one (SPEC §1): are the \
             UWB and VO logs given for each other?",
            v.unwrap_or_default(),
            u.unwrap_or_default()
        )
    })
}

/// The RMS distance (mm) of the plan's stops from their mean, when there are two or more
/// apart.
pub fn plan_spread_mm(plan: &[P2]) -> Option<f64> {
    let n = plan.len() as f64;
    let mean = plan.iter().fold(P2::zeros(), |a, p| a + p) / n;
    let s = (plan.iter().map(|p| (p - mean).norm_squared()).sum::<f64>() / n).sqrt();
    (plan.len() >= 2 && s > 0.0).then_some(s)
}

/// What a run keeps for the checks of this module: each sensor's [`Span`] and the plan's
/// spread, and the samples that came well before the other sensor's latest.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Whole {
    uwb: Span,
    vo: Span,
    plan_mm: Option<f64>,
    /// A sample this far (s) before the other sensor's latest is counted as behind it:
    /// `ekf.gap_s`, past which the filter itself restarts.
    behind_s: f64,
    behind: usize,
    behind_max_s: f64,
    /// Whether [`length_warnings`] have been said already, early ([`EARLY_EVERY`]).
    lengths_said: bool,
    /// Whether a time unit mistaken ([`early_unit_warning`]) has been said already, early.
    units_said: bool,
    /// VO samples at the last early check: the time units are judged early only while
    /// both sensors are still sending.
    vo_n_checked: usize,
    /// Each sensor's noise from its first samples ([`NoiseProbe`]).
    uwb_noise: NoiseProbe,
    vo_noise: NoiseProbe,
    /// Whether [`swapped_warning`] has been judged (once both probes were full).
    swapped_judged: bool,
    /// What [`Whole::push`] has to say, until [`Whole::said`] takes it.
    pending: Vec<String>,
}

/// Samples behind the other sensor ([`Whole::push`]) before it is said: enough that a few
/// records held up once in a bridge do not trip it.
pub const BEHIND_COUNT: usize = 10;

/// The length units are checked at every this many UWB fixes too (about 38 s at SPEC's
/// 27 Hz), so that a live stream says at once what it would otherwise say at its end: over
/// part of a flight the UWB covers part of the plan, which can only hide a unit mistaken
/// (a ratio nearer 1), never show one that is not; the VO and the UWB cover the same part.
/// The time units are checked then too ([`early_unit_warning`]).
pub const EARLY_EVERY: usize = 1024;

/// The shorter log spans at least this long (s) before a time unit mistaken is said early
/// ([`early_unit_warning`]).
pub const EARLY_MIN_SPAN_S: f64 = 10.0;

/// A time unit mistaken ([`time_base_warnings`]'s first kind), judged over part of the
/// logs while both are still sending (a live stream): logs of one flight on one clock
/// span alike as they grow, and one that started later spans less, but by 10³ (within
/// 15 %) only for a moment of a few milliseconds per second the other ran alone, so the
/// shorter must span [`EARLY_MIN_SPAN_S`] first: the other would then have run alone for
/// hours. What the logs share is left to the end, as a VO that stops halfway shares all
/// of its span, and to [`Whole::push`]'s count of samples behind the other sensor's
/// latest, which a stream on two clocks trips at once.
pub fn early_unit_warning(u: &Span, v: &Span) -> Option<String> {
    let (lu, lv) = u.length().zip(v.length())?;
    (lu.min(lv) >= EARLY_MIN_SPAN_S)
        .then(|| unit_warning(lu, lv))
        .flatten()
}

impl Whole {
    /// Before any sample, for the plan `plan`, a sample counted as behind the other
    /// sensor's latest when it is `behind_s` before it.
    pub fn new(plan: &[P2], behind_s: f64) -> Self {
        Self {
            plan_mm: plan_spread_mm(plan),
            behind_s,
            ..Self::default()
        }
    }

    /// The logs `uwb` and `vo` (each in time order) whole, and the plan.
    pub fn of(uwb: &[crate::UwbSample], vo: &[crate::VoSample], plan: &[P2]) -> Self {
        let mut w = Self::new(plan, f64::INFINITY);
        for u in uwb {
            w.uwb.push(u.t_s, u.p_world_mm);
            w.uwb_noise.push(u.t_s, u.p_world_mm);
        }
        for v in vo {
            w.vo.push(v.t_s, v.p_vo_mm);
            w.vo_noise.push(v.t_s, v.p_vo_mm);
        }
        w
    }

    /// Takes the next accepted sample. In a merge of two logs on one clock (replay, or a
    /// live stream whose records arrive in time) no sample comes before the other
    /// sensor's latest; live records stamped on two clocks, or arriving far apart, do.
    /// Returns whether it has something to say ([`Whole::said`]): a warning at the
    /// [`BEHIND_COUNT`]th sample more than `behind_s` behind, at once (a stream must not
    /// wait for its end to say that its pairs are wrong), and the length warnings at the
    /// first [`EARLY_EVERY`]th UWB fix that has any, and the logs given for each other
    /// once both noise probes are full ([`swapped_warning`]).
    #[inline]
    pub fn push(&mut self, s: &Sample) -> bool {
        let (t, lag, early, probed) = match s {
            Sample::Uwb(u) => {
                self.uwb.push(u.t_s, u.p_world_mm);
                let probed = !self.uwb_noise.full() && self.probe(s);
                let early = self.uwb.n.is_multiple_of(EARLY_EVERY)
                    && !(self.lengths_said && self.units_said)
                    && self.early();
                (u.t_s, self.vo.last_t - u.t_s, early, probed)
            }
            Sample::Vo(v) => {
                self.vo.push(v.t_s, v.p_vo_mm);
                let probed = !self.vo_noise.full() && self.probe(s);
                (v.t_s, self.uwb.last_t - v.t_s, false, probed)
            }
        };
        // Before the other sensor's first sample its `last_t` is −∞, and `lag` too. (`|`,
        // not `||`: a sample behind is counted whatever else it has to say.)
        (lag > self.behind_s && self.behind(s, t, lag)) | early | probed
    }

    /// The sample's position into its sensor's noise probe; whether the logs, judged once
    /// both probes are full, look given for each other ([`Whole::judge_swapped`]).
    #[cold]
    #[inline(never)]
    fn probe(&mut self, s: &Sample) -> bool {
        match s {
            Sample::Uwb(u) => self.uwb_noise.push(u.t_s, u.p_world_mm),
            Sample::Vo(v) => self.vo_noise.push(v.t_s, v.p_vo_mm),
        }
        self.judge_swapped()
    }

    /// [`swapped_warning`] on the full probes, once both are; whether it said something.
    fn judge_swapped(&mut self) -> bool {
        if self.swapped_judged || !(self.uwb_noise.full() && self.vo_noise.full()) {
            return false;
        }
        self.swapped_judged = true;
        let w = swapped_warning(
            (&self.uwb_noise, &self.uwb),
            (&self.vo_noise, &self.vo),
            NOISE_PROBE,
        );
        let said = w.is_some();
        self.pending.extend(w);
        said
    }

    /// What [`Whole::push`] had to say.
    pub fn said(&mut self) -> Vec<String> {
        std::mem::take(&mut self.pending)
    }

    /// [`length_warnings`] and [`early_unit_warning`] so far, each once it says something;
    /// whether either did now.
    #[cold]
    #[inline(never)]
    fn early(&mut self) -> bool {
        let before = self.pending.len();
        if !self.lengths_said {
            let w = length_warnings(&self.uwb, &self.vo, self.plan_mm);
            self.lengths_said = !w.is_empty();
            self.pending.extend(w);
        }
        // Spans compared as they grow: in a replay of logs in two units, the log of the
        // smaller times ends long before the other, which then grows alone.
        let vo_sending = self.vo.n > self.vo_n_checked;
        self.vo_n_checked = self.vo.n;
        if !self.units_said && vo_sending {
            let w = early_unit_warning(&self.uwb, &self.vo);
            self.units_said = w.is_some();
            self.pending.extend(w);
        }
        self.pending.len() > before
    }

    /// Counts a sample `lag` seconds behind the other sensor's latest; the warning at the
    /// [`BEHIND_COUNT`]th.
    #[cold]
    #[inline(never)]
    fn behind(&mut self, s: &Sample, t: f64, lag: f64) -> bool {
        self.behind += 1;
        self.behind_max_s = self.behind_max_s.max(lag);
        let (name, other_name, other_t) = match s {
            Sample::Uwb(_) => ("UWB", "VO", self.vo.last_t),
            Sample::Vo(_) => ("VO", "UWB", self.uwb.last_t),
        };
        if self.behind != BEHIND_COUNT {
            return false;
        }
        self.pending.push(format!(
            "{BEHIND_COUNT} {name} samples came more than {:.1} s before the {other_name}'s \
                 latest (up to {:.3} s, at {t:.3} s against {other_t:.3} s): the two sensors' \
                 stamps are on two clocks, or their records arrive that far apart, and the \
                 fusion pairs samples of different moments; stamp both on one clock (SPEC \
                 §2), or set time.arrival_jitter_s to how late the later one arrives",
            self.behind_s, self.behind_max_s
        ));
        true
    }

    /// The RMS spreads (mm) of the UWB, the VO and the plan about their means, that
    /// [`length_warnings`] holds to each other; `None` where there is too little to tell.
    pub fn spreads_mm(&self) -> [Option<f64>; 3] {
        [self.uwb.spread_mm(), self.vo.spread_mm(), self.plan_mm]
    }

    /// The warnings of [`time_base_warnings`], then of [`length_warnings`], then of
    /// [`swapped_warning`] (on what the probes took, if they were never full), each
    /// unless [`Whole::push`] has said or judged one of its kind.
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        if !self.units_said {
            w.extend(time_base_warnings(&self.uwb, &self.vo));
        }
        if !self.lengths_said {
            w.extend(length_warnings(&self.uwb, &self.vo, self.plan_mm));
        }
        if !self.swapped_judged {
            w.extend(swapped_warning(
                (&self.uwb_noise, &self.uwb),
                (&self.vo_noise, &self.vo),
                NOISE_PROBE_MIN,
            ));
        }
        w
    }
}

/// Share of the UWB fixes repeating the one before them ([`Repeats`]) at or above which a
/// run says so. A real fix does not repeat the one before it: at the whole millimetres a
/// Pozyx reports and a σ of 10 mm per axis, two fixes in a row agree in both coordinates
/// about once in 1,300 (1/(4πσ²)), and at 5 mm once in 300. A log resampled onto another
/// sensor's clock repeats a third of its fixes or more (the nearest-time join in
/// `../shared/data/sdu-pozyx-occupant`, `XOVIS_UWB.csv`: 301 of 939 rows), one read twice
/// as fast as the UWB updates half of them.
pub const REPEAT_SHARE: f64 = 0.05;

/// The fewest repeats a run says ([`REPEAT_SHARE`]).
pub const REPEAT_MIN: u64 = 20;

/// UWB fixes that repeat the position of the fix before them exactly, both coordinates
/// bit for bit (beyond SPEC; README, "Repeated fixes"): rows written twice, at the same
/// time, or a fix read again later, by a logger polling faster than the UWB updates or a
/// log resampled onto another clock. SPEC §4 filters each as a new measurement (at the same
/// time, an update without a prediction), which weighs a repeated fix twice and lets the
/// filter follow the noise; `ekf.skip_repeats` takes each fix once. Kept per fix: the
/// previous position and three counts.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Repeats {
    /// `ekf.skip_repeats`.
    skip: bool,
    last: Option<P2>,
    /// Fixes seen.
    pub fixes: u64,
    /// Repeats at the time of the fix before them.
    pub same_time: u64,
    /// Repeats at a later time.
    pub later: u64,
}

impl Repeats {
    /// Before any fix, under `ekf`'s `skip_repeats`.
    pub fn new(ekf: &EkfConfig) -> Self {
        Self {
            skip: ekf.skip_repeats,
            ..Self::default()
        }
    }

    /// Takes the next fix, in time order (`same_time`: at the time of the fix before);
    /// whether it repeats that fix's position.
    #[inline]
    pub fn see(&mut self, p: P2, same_time: bool) -> bool {
        self.fixes += 1;
        let repeat = self.last == Some(p);
        self.last = Some(p);
        if repeat {
            if same_time {
                self.same_time += 1;
            } else {
                self.later += 1;
            }
        }
        repeat
    }

    /// Whether a run skips them (`ekf.skip_repeats`).
    pub fn skips(&self) -> bool {
        self.skip
    }

    /// Repeats seen.
    pub fn count(&self) -> u64 {
        self.same_time + self.later
    }

    /// Whether they are [`REPEAT_MIN`] and [`REPEAT_SHARE`] of the fixes, or more.
    pub fn many(&self) -> bool {
        let n = self.count();
        n >= REPEAT_MIN && n as f64 >= REPEAT_SHARE * self.fixes as f64
    }

    /// The warning due, said or not: when there are [`Repeats::many`] and they are not
    /// skipped (skips are reported by the input counters).
    pub fn pending(&self) -> Option<String> {
        (!self.skip && self.many()).then(|| self.message())
    }

    fn message(&self) -> String {
        let n = self.count();
        let kinds: Vec<String> = [
            (
                self.later,
                "at a later time: a log resampled onto another clock, or read faster than \
                 the UWB updates",
            ),
            (self.same_time, "at the same time: rows written twice"),
        ]
        .iter()
        .filter(|(k, _)| *k > 0)
        .map(|(k, what)| format!("{k} {what}"))
        .collect();
        format!(
            "{n} of {} UWB fixes ({:.0} %) repeat the position of the fix before them exactly \
             ({}): each is filtered as a new fix (SPEC §4), which weighs it twice and lets the \
             filter follow the noise; ekf.skip_repeats = true takes each fix once (README, \
             \"Repeated fixes\")",
            self.fixes,
            100.0 * n as f64 / self.fixes.max(1) as f64,
            kinds.join("; ")
        )
    }
}

/// The fewest UWB fixes at exactly (0, 0) a run says ([`ZeroFixes`]).
pub const ZERO_FIXES_MIN: u64 = 3;

/// UWB fixes at exactly (0, 0), both coordinates (beyond SPEC; README, "Gross fixes"):
/// what some loggers write for a fix that failed. A real fix lands there bit for bit about
/// once in 600 fixes hovering on the origin at whole millimetres and σ = 10 mm, and never
/// elsewhere; SPEC filters each, and each pulls the filter toward the origin, as far away
/// as the drone is from it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ZeroFixes {
    /// `ekf.skip_zero_fixes`.
    skip: bool,
    /// Whether `ekf.gate_k` is on, for the remedy the warning names.
    gated: bool,
    /// Fixes seen.
    pub fixes: u64,
    /// Of them, at exactly (0, 0).
    pub zeros: u64,
}

impl ZeroFixes {
    /// Before any fix, under `ekf`'s `skip_zero_fixes` and `gate_k`.
    pub fn new(ekf: &EkfConfig) -> Self {
        Self {
            skip: ekf.skip_zero_fixes,
            gated: ekf.gate_k > 0.0,
            ..Self::default()
        }
    }

    /// Takes the next fix; whether it lies at (0, 0).
    #[inline]
    pub fn see(&mut self, p: P2) -> bool {
        self.fixes += 1;
        let zero = p.x == 0.0 && p.y == 0.0;
        self.zeros += u64::from(zero);
        zero
    }

    /// Whether a run skips them (`ekf.skip_zero_fixes`).
    pub fn skips(&self) -> bool {
        self.skip
    }

    /// The warning due, said or not: from [`ZERO_FIXES_MIN`], when they are not skipped
    /// (skips are reported by the input counters).
    pub fn pending(&self) -> Option<String> {
        (!self.skip && self.zeros >= ZERO_FIXES_MIN).then(|| self.message())
    }

    fn message(&self) -> String {
        let remedy = if self.gated {
            "ekf.gate_k leaves such gross fixes out one by one, not a run of them; \
             ekf.skip_zero_fixes = true leaves out all"
        } else {
            "ekf.skip_zero_fixes = true leaves them out"
        };
        format!(
            "{} of {} UWB fixes lie at exactly (0, 0), the position some loggers write for a \
             failed fix: SPEC §4 filters each as a fix, which pulls the filter toward the \
             origin; {remedy} (README, \"Gross fixes\")",
            self.zeros, self.fixes
        )
    }
}

/// Times the typical step between consecutive UWB fixes past which a fix that jumps away
/// from the one before it and back to it with the next is a spike ([`Spikes`]). A ratio of
/// the data's own steps: none of the logs this repository carries, real or simulated, has
/// a step of 20 typical ones but the static trolley log's one 4 m fix.
pub const SPIKE_STEP_K: f64 = 20.0;

/// UWB fixes that jump far from the fix before them and come back with the next (beyond
/// SPEC; README, "Gross fixes"): a logger's glitch (65535 mm, a fix of another tag), a
/// multipath spike of metres. SPEC's filter, whose R trusts a fix to 5 mm and whose §5 fit
/// turns the jump into a speed it takes as exact, follows it for a moment: one fix 65 m
/// off on the 12-minute flight put the output metres away for a second. Counted for every
/// method, one fix late (the spike is told by the fix after it), and said from the first;
/// with `ekf.gate_k` on, the gate's own warnings say them instead. The typical step is an
/// exponential mean over about 20 steps, of the steps not a spike's (nor the way back).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Spikes {
    /// Whether `ekf.gate_k` is on (it warns about the fixes it leaves out itself).
    gated: bool,
    /// The fix before the last, and the last.
    before: Option<P2>,
    last: Option<P2>,
    /// The last fix but one came back from a spike: its step is not a typical one.
    back: bool,
    /// The typical step (mm).
    step_mm: Option<f64>,
    /// Fixes judged (all but the first and the last).
    pub fixes: u64,
    /// Of them, spikes.
    pub spikes: u64,
    /// The longest spike's jump (mm).
    pub largest_mm: f64,
}

impl Spikes {
    /// Before any fix, under `ekf`'s `gate_k`.
    pub fn new(ekf: &EkfConfig) -> Self {
        Self {
            gated: ekf.gate_k > 0.0,
            ..Self::default()
        }
    }

    /// Takes the next fix, and judges the one before it.
    #[inline]
    pub fn see(&mut self, p: P2) {
        if let (Some(a), Some(b)) = (self.before, self.last) {
            self.fixes += 1;
            let away = (b - a).norm();
            let spike = self.step_mm.is_some_and(|s| {
                let limit = SPIKE_STEP_K * s.max(1.0);
                away > limit
                    && (p - b).norm_squared() > limit * limit
                    && 4.0 * (p - a).norm_squared() < away * away
            });
            if spike {
                self.spikes += 1;
                self.largest_mm = self.largest_mm.max(away);
            } else if !self.back {
                self.step_mm = Some(self.step_mm.map_or(away, |s| 0.95 * s + 0.05 * away));
            }
            self.back = spike;
        }
        self.before = self.last;
        self.last = Some(p);
    }

    /// The warning due, said or not: from the first spike, while the gate is off.
    pub fn pending(&self) -> Option<String> {
        (!self.gated && self.spikes > 0).then(|| {
            format!(
                "{} of {} UWB fixes jumped away from the fix before them and back with the \
                 next, by up to {:.0} mm, more than {SPIKE_STEP_K} times the typical step \
                 (gross fixes: a logger's glitch, a multipath spike): SPEC §4 filters each, \
                 and the filter follows it for a moment; ekf.gate_k = 5 leaves such fixes \
                 out (README, \"Gross fixes\")",
                self.spikes, self.fixes, self.largest_mm
            )
        })
    }
}

/// Which option leaves a UWB fix out of every method ([`UwbSuspects::see`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Skip {
    /// A fix at (0, 0), with `ekf.skip_zero_fixes`.
    Zero,
    /// A repeat, with `ekf.skip_repeats`.
    Repeat,
}

/// The UWB fixes a run counts before any method sees them (beyond SPEC): repeats
/// ([`Repeats`]), fixes at (0, 0) ([`ZeroFixes`]) and spikes ([`Spikes`]), taken in one
/// order, where a fix at (0, 0) or a fix skipped by its option is no fix for the spikes;
/// and their warnings, each said once. `Pipeline` counts a run with it and `inspect` a
/// whole log ([`UwbSuspects::of`]), so the two count alike.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UwbSuspects {
    /// The repeats.
    pub repeats: Repeats,
    /// The fixes at (0, 0).
    pub zeros: ZeroFixes,
    /// The spikes.
    pub spikes: Spikes,
    /// Which of the three warnings ([`UwbSuspects::pending`]) have been said.
    said: [bool; 3],
}

impl UwbSuspects {
    /// Before any fix, under `ekf`'s options.
    pub fn new(ekf: &EkfConfig) -> Self {
        Self {
            repeats: Repeats::new(ekf),
            zeros: ZeroFixes::new(ekf),
            spikes: Spikes::new(ekf),
            said: [false; 3],
        }
    }

    /// The counts over a whole log (in time order), as a run under `ekf` makes them.
    pub fn of(uwb: &[crate::UwbSample], ekf: &EkfConfig) -> Self {
        let mut s = Self::new(ekf);
        let mut before = f64::NEG_INFINITY;
        for u in uwb {
            s.see(u.p_world_mm, u.t_s == before);
            before = u.t_s;
        }
        s
    }

    /// Takes the next fix, in time order (`same_time`: at the time of the fix before);
    /// which option, if any, leaves it out of every method.
    #[inline]
    pub fn see(&mut self, p: P2, same_time: bool) -> Option<Skip> {
        let repeat = self.repeats.see(p, same_time);
        let zero = self.zeros.see(p);
        if zero && self.zeros.skips() {
            return Some(Skip::Zero);
        }
        if repeat && self.repeats.skips() {
            return Some(Skip::Repeat);
        }
        if !zero {
            self.spikes.see(p);
        }
        None
    }

    /// Fixes seen.
    pub fn fixes(&self) -> u64 {
        self.repeats.fixes
    }

    /// The warnings due, said or not: of the repeats, the zeros and the spikes.
    pub fn pending(&self) -> [Option<String>; 3] {
        [
            self.repeats.pending(),
            self.zeros.pending(),
            self.spikes.pending(),
        ]
    }

    /// The warnings due and not said yet, each said once.
    pub fn warnings(&mut self) -> Vec<String> {
        let due = self.pending();
        due.into_iter()
            .zip(&mut self.said)
            .filter_map(|(w, said)| w.filter(|_| !*said).inspect(|_| *said = true))
            .collect()
    }
}

/// One log's spread is within this factor of 1000 times the other's before the smaller
/// one is taken to be in metres ([`length_warnings`]): tracks of one flight in one unit
/// spread alike, within a few times of each other (a VO that loses its references; a plan
/// of a few stops of a longer flight, the labyrinth's two hovers against its UWB track: 8),
/// and a unit mistaken is a thousand.
pub const UNIT_TOLERANCE: f64 = 3.0;

/// What the spreads of the UWB (`u`), the VO (`v`) and the plan (RMS mm, as
/// [`plan_spread_mm`] gives it) say: for the UWB against the plan, and the VO against the
/// UWB (or the plan, without a UWB to compare), a warning when one spreads between
/// 1000 / [`UNIT_TOLERANCE`] and 1000 · [`UNIT_TOLERANCE`] times as far as the other,
/// naming the one that looks like metres under an `_mm` header (SPEC §3 lengths are mm).
pub fn length_warnings(u: &Span, v: &Span, plan_mm: Option<f64>) -> Vec<String> {
    let (su, sv) = (u.spread_mm(), v.spread_mm());
    let pairs = [
        (("UWB", su), ("plan", plan_mm)),
        (
            ("VO", sv),
            if su.is_some() {
                ("UWB", su)
            } else {
                ("plan", plan_mm)
            },
        ),
    ];
    let mut out = Vec::new();
    for ((a, sa), (b, sb)) in pairs {
        let (Some(sa), Some(sb)) = (sa, sb) else {
            continue;
        };
        let ratio = sa.max(sb) / sa.min(sb);
        if !(1000.0 / UNIT_TOLERANCE..=1000.0 * UNIT_TOLERANCE).contains(&ratio) {
            continue;
        }
        let (small, large) = if sa < sb { (a, b) } else { (b, a) };
        out.push(format!(
            "the {a}'s positions spread {sa:.1} mm RMS about their mean and the {b}'s \
             {sb:.1} mm, {ratio:.0} times apart: the {small}'s lengths look like metres \
             under an _mm header, against the {large}'s millimetres (SPEC §3 lengths are \
             mm; `scfuse import csv --map x_m=COL --map y_m=COL` converts them)"
        ));
    }
    out
}

/// The two logs share less than this part of the shorter one's span before they are
/// taken to be on different clocks ([`time_base_warnings`]).
pub const MIN_SHARED: f64 = 0.5;

/// What the time bases of the UWB (`u`) and the VO (`v`) say, beyond SPEC, which takes
/// both logs to be in seconds on one clock (§2, §3): a warning when they share no time or
/// less than [`MIN_SHARED`] of the shorter one's span (two clocks, or one log cut from
/// another flight: the fusion then pairs samples of different moments, where no delay
/// within `time.max_delay_s` reaches), or instead, when one log spans about 10³, 10⁶ or
/// 10⁹ times the other's time (to within 15 %: a log in ms, µs or ns under a `t_s` header,
/// where the filter sees a fix every few tens of seconds), one that names the unit. Logs
/// of fewer than 10 samples or over no time are judged only for sharing no time at all.
pub fn time_base_warnings(u: &Span, v: &Span) -> Vec<String> {
    let (Some((u0, u1)), Some((v0, v1))) = (u.range(), v.range()) else {
        return Vec::new();
    };
    let shared = u1.min(v1) - u0.max(v0);
    let lengths = u.length().zip(v.length());
    let mut out = Vec::new();
    if let Some(unit) = lengths.and_then(|(lu, lv)| unit_warning(lu, lv)) {
        // What the two logs share means nothing until they are in one unit.
        out.push(unit);
    } else if shared <= 0.0 || lengths.is_some_and(|(lu, lv)| shared < MIN_SHARED * lu.min(lv)) {
        let what = if shared <= 0.0 {
            "share no time".to_string()
        } else {
            format!("share only {shared:.1} s")
        };
        out.push(format!(
            "the UWB log covers {u0:.3}–{u1:.3} s and the VO log {v0:.3}–{v1:.3} s: they \
             {what}, so the fusion pairs samples of different moments; they need a common \
             time origin (`scfuse import … --t0`), or the offset as time.uwb_delay_s"
        ));
    }
    out
}

/// The warning for logs of lengths `lu` and `lv` (s) about 10³, 10⁶ or 10⁹ times apart.
fn unit_warning(lu: f64, lv: f64) -> Option<String> {
    let ratio = lu.max(lv) / lu.min(lv);
    let (longer, shorter) = if lu > lv {
        ("UWB", "VO")
    } else {
        ("VO", "UWB")
    };
    let unit = [(1e3, "ms", "ms"), (1e6, "µs", "us"), (1e9, "ns", "ns")]
        .into_iter()
        .find(|(k, _, _)| (ratio / k - 1.0).abs() <= 0.15);
    let (_, name, column) = unit?;
    Some(format!(
        "the {longer} log spans {:.0} s, {ratio:.0} times the {shorter} log's {:.1} s: if \
         both cover one flight, the {longer} log's times look like {name} under a t_s \
         header (SPEC §3 times are seconds; `scfuse import csv --map t_{column}=COL` \
         converts them)",
        lu.max(lv),
        lu.min(lv),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{UwbSample, VoSample};

    /// A zig-zag of `amp_mm` about a steady motion along x: noise a neighbour median sees.
    fn zigzag(t: f64, k: usize, amp_mm: f64) -> P2 {
        let s = if k.is_multiple_of(2) { amp_mm } else { -amp_mm };
        P2::new(300.0 * t + s, -s)
    }

    /// A fix that jumps 20 typical steps away and back is a spike, counted once, and the way
    /// back neither counts nor stretches the typical step; a jump that stays (the drone
    /// did move) is none; with the gate on, nothing is said.
    #[test]
    fn a_fix_that_jumps_away_and_back_is_a_spike() {
        let track = |k: usize| zigzag(k as f64 / 27.0, k, 20.0);
        let run = |edit: &dyn Fn(usize, P2) -> P2, ekf: &EkfConfig| {
            let mut s = Spikes::new(ekf);
            for k in 0..300 {
                s.see(edit(k, track(k)));
            }
            s
        };
        let ekf = EkfConfig::default();
        let plain = run(&|_, p| p, &ekf);
        assert_eq!((plain.spikes, plain.fixes), (0, 298));
        assert_eq!(plain.pending(), None);
        // Two spikes, far apart: each once, the second as long as the first.
        let spiked = run(
            &|k, p| match k {
                100 | 200 => p + P2::new(4000.0, 0.0),
                _ => p,
            },
            &ekf,
        );
        assert_eq!(spiked.spikes, 2);
        assert!((spiked.largest_mm - 4000.0).abs() < 100.0, "{spiked:?}");
        assert!(spiked
            .pending()
            .expect("said")
            .starts_with("2 of 298 UWB fixes jumped away from the fix before them and back"));
        // A step that stays: a move, not a spike.
        let moved = run(
            &|k, p| {
                if k >= 100 {
                    p + P2::new(4000.0, 0.0)
                } else {
                    p
                }
            },
            &ekf,
        );
        assert_eq!(moved.spikes, 0);
        let gated = run(
            &|k, p| {
                if k == 100 {
                    p + P2::new(4000.0, 0.0)
                } else {
                    p
                }
            },
            &EkfConfig {
                gate_k: 5.0,
                ..EkfConfig::default()
            },
        );
        assert_eq!((gated.spikes, gated.pending()), (1, None));
    }

    /// The logs given for each other are said once, as soon as both probes are full (a
    /// stream says it early), and at the end of a short run; the right way round, never.
    #[test]
    fn a_vo_noisier_than_the_uwb_is_said_once_as_logs_given_for_each_other() {
        let run = |uwb_amp: f64, vo_amp: f64, seconds: f64| {
            let mut w = Whole::new(&[], f64::INFINITY);
            let mut said = Vec::new();
            let (mut ku, mut kv) = (0usize, 0usize);
            while (kv as f64) * 0.005 < seconds {
                let t = kv as f64 * 0.005;
                if kv.is_multiple_of(7) {
                    let s = Sample::Uwb(UwbSample::at(t, zigzag(t, ku, uwb_amp)));
                    if w.push(&s) {
                        said.push((t, w.said()));
                    }
                    ku += 1;
                }
                let s = Sample::Vo(VoSample::at(t, zigzag(t, kv, vo_amp)));
                if w.push(&s) {
                    said.push((t, w.said()));
                }
                kv += 1;
            }
            (said, w.warnings())
        };
        // Swapped: the "UWB" at 200/7 Hz is the clean one. Said when the UWB's probe is full
        // (its 512th term, about 18 s in), once.
        let (said, end) = run(1.0, 60.0, 60.0);
        assert_eq!(said.len(), 1, "{said:?}");
        let (t, w) = &said[0];
        assert!((17.0..20.0).contains(t), "at {t} s");
        assert!(
            w.len() == 1 && w[0].starts_with("the VO's positions are noisier than the UWB's"),
            "{w:?}"
        );
        assert!(end.is_empty(), "not again at the end: {end:?}");
        // A run too short to fill the UWB's probe: said at its end.
        let (said, end) = run(1.0, 60.0, 5.0);
        assert!(said.is_empty() && end.len() == 1, "{said:?} {end:?}");
        // The right way round, or the two alike: nothing.
        for (u, v) in [(60.0, 1.0), (20.0, 20.0), (0.0, 0.0)] {
            let (said, end) = run(u, v, 30.0);
            assert!(
                said.is_empty() && end.is_empty(),
                "{u} {v}: {said:?} {end:?}"
            );
        }
        // A UWB in metres under `_mm`: its noise reads 0.06 "mm", less than the VO's, but
        // that is the unit's doing (the length check says so), not logs given for each
        // other.
        let mut w = Whole::new(&[], f64::INFINITY);
        let mut said = Vec::new();
        for k in 0..20_000usize {
            let t = k as f64 * 0.005;
            if k.is_multiple_of(7) {
                let p = zigzag(t, k / 7, 60.0) / 1000.0;
                if w.push(&Sample::Uwb(UwbSample::at(t, p))) {
                    said.extend(w.said());
                }
            }
            if w.push(&Sample::Vo(VoSample::at(t, zigzag(t, k, 1.0)))) {
                said.extend(w.said());
            }
        }
        said.extend(w.warnings());
        assert!(said.iter().all(|m| !m.contains("noisier")), "{said:?}");
        assert!(said.iter().any(|m| m.contains("like metres")), "{said:?}");
    }

    /// `n` samples evenly over `a..=b` seconds.
    fn span(a: f64, b: f64, n: usize) -> Span {
        Span::of((0..n).map(|k| (a + (b - a) * k as f64 / (n - 1) as f64, P2::zeros())))
    }

    /// A flight's two logs on one clock in seconds draw nothing, however long either is
    /// against the other (a VO that stopped halfway) or however short the stand-in VO of
    /// a UWB-only run; a log in ms, µs or ns under `t_s` is named with its unit, and logs
    /// on two clocks are said to share no time, or too little of it.
    #[test]
    fn the_time_bases_are_checked_for_a_unit_and_a_common_origin() {
        let (u, v) = (span(0.4, 720.0, 19_000), span(0.0, 720.5, 144_000));
        assert_eq!(time_base_warnings(&u, &v), Vec::<String>::new());
        assert_eq!(
            time_base_warnings(&u, &span(0.0, 360.0, 72_000)),
            Vec::<String>::new()
        );
        assert_eq!(
            time_base_warnings(&u, &span(0.0, 0.0, 1)),
            Vec::<String>::new()
        );
        assert_eq!(
            time_base_warnings(&u, &span(0.0, 5.0, 9)),
            Vec::<String>::new()
        );
        // Too short to be judged for its unit or for how much it shares, but not for
        // sharing nothing.
        let w = time_base_warnings(&u, &span(900.0, 905.0, 9));
        assert!(w.len() == 1 && w[0].contains("they share no time"), "{w:?}");
        for (k, unit, column) in [
            (1e3, "ms", "t_ms"),
            (1e6, "µs", "t_us"),
            (1e9, "ns", "t_ns"),
        ] {
            let w = time_base_warnings(&span(0.4 * k, 720.0 * k, 19_000), &v);
            assert_eq!(w.len(), 1, "{w:?}");
            assert!(w[0].starts_with("the UWB log spans"), "{w:?}");
            assert!(w[0].contains(&format!("look like {unit} under")), "{w:?}");
            assert!(w[0].contains(&format!("--map {column}=COL")), "{w:?}");
            let w = time_base_warnings(&u, &span(0.0, 720.5 * k, 144_000));
            assert!(w[0].starts_with("the VO log spans"), "{w:?}");
        }
        let epoch = span(1.7e9, 1.7e9 + 720.0, 19_000);
        let w = time_base_warnings(&epoch, &v);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].contains("they share no time"), "{w:?}");
        let w = time_base_warnings(&span(500.0, 1220.0, 19_000), &v);
        assert!(w[0].contains("they share only 220.5 s"), "{w:?}");
    }

    /// Live, a log in ms is said at a 1024th UWB fix while both logs are still sending,
    /// and not again at the end; in a replay the log of the smaller times has ended by
    /// then, and the end says it. Logs on one clock, one of them started late, draw
    /// nothing early.
    #[test]
    fn a_time_unit_is_said_early_while_both_logs_grow() {
        let samples = |w: &mut Whole, uwb_k: f64, from: usize, to: usize| {
            let mut said = Vec::new();
            for i in from..to {
                let t = i as f64 / 200.0;
                if i % 8 == 0 {
                    let u = crate::UwbSample::at(t * uwb_k, P2::zeros());
                    if w.push(&Sample::Uwb(u)) {
                        said.extend(w.said().into_iter().map(|m| (t, m)));
                    }
                }
                w.push(&Sample::Vo(crate::VoSample::at(t, P2::zeros())));
            }
            said
        };
        let mut live = Whole::new(&[], 1e9);
        let said = samples(&mut live, 1000.0, 0, 200 * 100);
        assert_eq!(said.len(), 1, "{said:?}");
        assert!(
            said[0].1.contains("look like ms") && said[0].0 < 45.0,
            "{said:?}"
        );
        assert!(live.warnings().is_empty(), "{:?}", live.warnings());
        // One clock, the UWB 30 s late: nothing early, nothing at the end.
        let mut late = Whole::new(&[], 1e9);
        let mut said = Vec::new();
        for i in 0..200 * 100 {
            let t = i as f64 / 200.0;
            if t >= 30.0 && i % 8 == 0 {
                said.extend(
                    late.push(&Sample::Uwb(crate::UwbSample::at(t, P2::zeros())))
                        .then(|| late.said()),
                );
            }
            late.push(&Sample::Vo(crate::VoSample::at(t, P2::zeros())));
        }
        assert!(said.is_empty() && late.warnings().is_empty(), "{said:?}");
        // A replay, merged by time: the VO ends at 100 s, and the UWB in ms (its fixes
        // stamped from 0 to 100,000) goes on alone. Nothing early; the end says it, at
        // 1000 times.
        let mut replay = Whole::new(&[], 1e9);
        let uwb: Vec<f64> = (0..100 * 27).map(|i| i as f64 / 27.0 * 1000.0).collect();
        let vo: Vec<f64> = (0..100 * 200).map(|i| i as f64 / 200.0).collect();
        let (mut a, mut b) = (0, 0);
        while a < uwb.len() || b < vo.len() {
            let said = if b >= vo.len() || (a < uwb.len() && uwb[a] <= vo[b]) {
                a += 1;
                replay.push(&Sample::Uwb(crate::UwbSample::at(uwb[a - 1], P2::zeros())))
            } else {
                b += 1;
                replay.push(&Sample::Vo(crate::VoSample::at(vo[b - 1], P2::zeros())))
            };
            assert!(!said, "{:?}", replay.said());
        }
        let w = replay.warnings();
        assert!(w.len() == 1 && w[0].contains("1000 times"), "{w:?}");
    }

    proptest::proptest! {
        /// The two logs are said to be on two clocks exactly when they share less than half
        /// of the shorter one's span.
        #[test]
        fn logs_on_two_clocks_are_told_by_what_they_share(
            u0 in -1000.0f64..1000.0,
            lu in 10.0f64..900.0,
            v0 in -1000.0f64..1000.0,
            lv in 10.0f64..900.0,
        ) {
            let (u, v) = (span(u0, u0 + lu, 50), span(v0, v0 + lv, 400));
            let shared = (u0 + lu).min(v0 + lv) - u0.max(v0);
            let warned = time_base_warnings(&u, &v).iter().any(|w| w.contains("share"));
            // Off the boundary itself, where the spans' own rounding decides.
            let limit = MIN_SHARED * lu.min(lv);
            if (shared - limit).abs() > 1e-6 {
                proptest::prop_assert_eq!(warned, shared < limit);
            }
        }
    }

    /// `n` positions on a circle of radius `r` (mm) about `c`, a second apart.
    fn ring(c: P2, r: f64, n: usize) -> Span {
        Span::of((0..n).map(|k| {
            let a = k as f64 * 0.7;
            (k as f64, c + P2::new(a.cos(), a.sin()) * r)
        }))
    }

    /// The spread is the RMS distance from the mean, exact far from the origin too.
    #[test]
    fn a_span_spreads_as_its_positions_do() {
        let far = P2::new(3.0e7, -2.0e7);
        let s = ring(far, 1500.0, 400).spread_mm().expect("spread");
        assert!((s - 1500.0).abs() < 1.0, "{s}");
        assert_eq!(ring(far, 0.0, 400).spread_mm(), None);
        assert_eq!(ring(far, 10.0, 9).spread_mm(), None);
        let plan = [P2::new(0.0, 0.0), P2::new(2000.0, 0.0)];
        assert_eq!(plan_spread_mm(&plan), Some(1000.0));
        assert_eq!(plan_spread_mm(&plan[..1]), None);
    }

    /// One flight in millimetres draws nothing, a VO that lost a third of its lengths or
    /// a plan of a few of the flight's stops included; a UWB, VO or plan in metres is
    /// named, against each log it is compared with.
    #[test]
    fn a_log_or_plan_in_metres_is_named() {
        let o = P2::new(1500.0, 1500.0);
        let plan: Vec<P2> = (0..16)
            .map(|k| o + P2::new((k as f64).cos(), (k as f64).sin()) * 1500.0)
            .collect();
        let pm = plan_spread_mm(&plan);
        let (u, v) = (ring(o, 1500.0, 3000), ring(o, 1450.0, 20_000));
        assert_eq!(length_warnings(&u, &v, pm), Vec::<String>::new());
        assert_eq!(
            length_warnings(&u, &ring(o, 900.0, 20_000), pm),
            Vec::<String>::new()
        );
        assert_eq!(
            length_warnings(&u, &v, plan_spread_mm(&plan[..3])),
            Vec::<String>::new()
        );
        let um = ring(o / 1000.0, 1.5, 3000);
        let w = length_warnings(&um, &v, pm);
        assert_eq!(w.len(), 2, "{w:?}");
        assert!(
            w.iter()
                .all(|m| m.contains("the UWB's lengths look like metres")),
            "{w:?}"
        );
        let w = length_warnings(&u, &ring(o / 1000.0, 1.45, 20_000), pm);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].contains("the VO's lengths look like metres"), "{w:?}");
        let w = length_warnings(&u, &v, pm.map(|s| s / 1000.0));
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(
            w[0].contains("the plan's lengths look like metres"),
            "{w:?}"
        );
        // Without a UWB to compare with, the VO is held to the plan.
        let w = length_warnings(&Span::default(), &ring(o / 1000.0, 1.45, 20_000), pm);
        assert!(w[0].contains("the VO's lengths look like metres"), "{w:?}");
    }

    /// Samples in a merge of one clock are never behind the other sensor; those stamped on
    /// two clocks are, and the tenth behind is said once, with how far.
    #[test]
    fn samples_behind_the_other_sensor_are_said_at_the_tenth() {
        use crate::types::{UwbSample, VoSample};
        let merged = |offset: f64| -> Vec<Sample> {
            (0..400)
                .map(|k| {
                    let t = f64::from(k) * 0.01;
                    if k % 4 == 0 {
                        Sample::Uwb(UwbSample::at(t + offset, P2::zeros()))
                    } else {
                        Sample::Vo(VoSample::at(t, P2::zeros()))
                    }
                })
                .collect()
        };
        let said = |offset: f64| -> Vec<(usize, String)> {
            let mut w = Whole::new(&[], 1.0);
            merged(offset)
                .iter()
                .enumerate()
                .flat_map(|(k, s)| {
                    let said = if w.push(s) { w.said() } else { Vec::new() };
                    said.into_iter().map(move |m| (k, m))
                })
                .collect()
        };
        assert_eq!(said(0.0), Vec::new());
        assert_eq!(said(0.9), Vec::new());
        let w = said(100.0);
        assert_eq!(w.len(), 1, "{w:?}");
        // A UWB sample in every four, the VO's 100 s behind it: the tenth VO sample is the
        // 14th sample.
        assert_eq!(w[0].0, 13, "{w:?}");
        assert!(
            w[0].1.starts_with(
                "10 VO samples came more than 1.0 s before the UWB's latest (up to 99.990 s"
            ),
            "{w:?}"
        );
        let w = said(-100.0);
        assert!(w[0].1.starts_with("10 UWB samples"), "{w:?}");
    }

    /// The early length check, at every 1024th UWB fix, does not keep that fix from being
    /// counted as behind.
    #[test]
    fn every_sample_behind_is_counted() {
        use crate::types::{UwbSample, VoSample};
        let mut w = Whole::new(&[P2::zeros(), P2::new(1000.0, 0.0)], 1.0);
        w.push(&Sample::Vo(VoSample::at(500.0, P2::zeros())));
        for k in 0..2 * EARLY_EVERY {
            w.push(&Sample::Uwb(UwbSample::at(k as f64 * 0.01, P2::zeros())));
        }
        assert_eq!(w.behind, 2 * EARLY_EVERY);
        assert_eq!(w.said().len(), 1, "the tenth, said once");
    }

    /// Fixes at exactly (0, 0) are counted, and said once from the third, with the remedy
    /// that fits the gate's setting.
    #[test]
    fn fixes_at_the_origin_are_said_once_from_the_third() {
        let mut z = UwbSuspects::default();
        for p in [P2::new(0.0, 0.0), P2::new(0.0, 1.0), P2::new(-0.0, 0.0)] {
            z.see(p, false);
        }
        assert_eq!(
            (z.zeros.fixes, z.zeros.zeros),
            (3, 2),
            "-0 is 0, (0, 1) is not"
        );
        assert_eq!(z.warnings(), Vec::<String>::new(), "two");
        z.see(P2::zeros(), false);
        let log = [
            UwbSample::at(0.0, P2::zeros()),
            UwbSample::at(0.1, P2::new(5.0, 0.0)),
        ];
        let mut ekf = crate::config::EkfConfig::default();
        assert_eq!(UwbSuspects::of(&log, &ekf).zeros.zeros, 1);
        // Three of four under the other settings: gated, the remedy names what the gate
        // leaves; skipped, nothing is said.
        let three: Vec<UwbSample> = [0.0, 0.0, 5.0, 0.0]
            .iter()
            .enumerate()
            .map(|(k, &x)| UwbSample::at(k as f64 * 0.1, P2::new(x, 0.0)))
            .collect();
        ekf.gate_k = 5.0;
        let gated = UwbSuspects::of(&three, &ekf).zeros.pending().expect("due");
        assert!(gated.contains("not a run of them"), "{gated}");
        ekf.skip_zero_fixes = true;
        let mut skipped = UwbSuspects::new(&ekf);
        let skips: Vec<Option<Skip>> = three
            .iter()
            .map(|u| skipped.see(u.p_world_mm, false))
            .collect();
        assert_eq!(
            skips,
            [Some(Skip::Zero), Some(Skip::Zero), None, Some(Skip::Zero)]
        );
        assert!(skipped.zeros.skips() && skipped.zeros.zeros == 3);
        assert_eq!(skipped.pending(), [None, None, None], "skipped, not warned");
        // Skipped fixes are no fixes for the spikes: one seen, none judged.
        assert_eq!(skipped.spikes.fixes, 0);
        let w = z.warnings();
        assert_eq!(w.len(), 1);
        assert!(
            w[0].starts_with("3 of 4 UWB fixes lie at exactly (0, 0)")
                && w[0].contains("ekf.skip_zero_fixes = true"),
            "{w:?}"
        );
        assert_eq!(z.warnings(), Vec::<String>::new(), "once");
        assert_eq!(
            z.pending()[1].as_ref(),
            Some(&w[0]),
            "still due, for a whole log's report"
        );
    }

    /// Repeats are counted by kind against the fix before, said once past both floors,
    /// and not at all while `ekf.skip_repeats` skips them.
    #[test]
    fn repeated_fixes_are_counted_by_kind_and_said_once_past_both_floors() {
        let p = |k: u64| P2::new(k as f64, 0.5);
        let mut r = Repeats::default();
        // A fix, the same fix at the same time, then read again later: one of each kind.
        assert!(!r.see(p(0), false));
        assert!(r.see(p(0), true));
        assert!(r.see(p(0), false));
        // The same position after another one is no repeat.
        assert!(!r.see(p(1), false));
        assert!(!r.see(p(0), false));
        assert_eq!((r.fixes, r.same_time, r.later, r.count()), (5, 1, 1, 2));
        assert!(!r.many(), "fewer than REPEAT_MIN");
        // 19 more fixes read again later: 21 repeats in 43 fixes.
        for k in 2..21 {
            r.see(p(k), false);
            r.see(p(k), false);
        }
        assert_eq!(r.count(), 21);
        assert!(r.many());
        let skip = crate::config::EkfConfig {
            skip_repeats: true,
            ..Default::default()
        };
        let skipped = Repeats { skip: true, ..r };
        assert!(skipped.skips() && Repeats::new(&skip).skips());
        assert_eq!(
            skipped.pending(),
            None,
            "skipped repeats are counted, not warned"
        );
        let w = r.pending().expect("due");
        assert!(
            w.starts_with("21 of 43 UWB fixes (49 %)")
                && w.contains("20 at a later time")
                && w.contains("1 at the same time")
                && w.contains("ekf.skip_repeats = true"),
            "{w}"
        );
        // Said once by the run's counters.
        let mut run = UwbSuspects {
            repeats: r,
            ..UwbSuspects::default()
        };
        assert_eq!(run.warnings(), [w]);
        assert_eq!(run.warnings(), Vec::<String>::new(), "once");
        // One in 25 fixes, many of them: below the share.
        let mut sparse = Repeats::default();
        for k in 0..1000 {
            sparse.see(p(k), false);
            if k % 25 == 0 {
                sparse.see(p(k), false);
            }
        }
        assert_eq!(sparse.count(), 40);
        assert!(!sparse.many(), "4 % is below REPEAT_SHARE");
        // A whole log gives the counts a run makes.
        let log: Vec<UwbSample> = [(0.0, 0), (0.0, 0), (0.1, 0), (0.2, 1)]
            .iter()
            .map(|&(t, k)| UwbSample::at(t, p(k)))
            .collect();
        let of = UwbSuspects::of(&log, &crate::config::EkfConfig::default()).repeats;
        assert_eq!((of.fixes, of.same_time, of.later), (4, 1, 1));
    }
}
