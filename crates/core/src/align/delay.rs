//! The delay between the sensors' clocks: cross-correlation of their speed profiles
//! (SPEC §2 `delay_s = "auto"`), its standard error, and the delay window by window along
//! the logs.

use super::{interp, Held, Track};
use crate::types::{UwbSample, VoSample, P2};

/// Below this residual delay (s) the opening check says nothing, however sure of it the
/// estimate is: the lower end of the lags SPEC §2 gives real UWB. At the paper's 400 mm/s
/// cruise 0.05 s is 20 mm, and on three simulated worst-case flights 0.05 and 0.08 s left
/// in the logs raised `eval`'s `rmse_truth_mm` by 5 and 8–9 mm (session 26). Until session
/// 27, when the estimate had no standard error, the floor was 0.1 s, past the estimate's
/// scatter over the first 60 s (up to 0.058 s at the default noise).
pub const DELAY_WARN_S: f64 = 0.05;
/// Standard errors ([`Delay::standard_error_s`]) a delay must reach before it is warned
/// about, when they put it past [`DELAY_WARN_S`]: a floor that rises with the UWB's noise
/// and falls with its rate and the span correlated, as the estimate's own scatter does.
///
/// Measured in session 27 by `bench/delay_scatter.py` on the first 60 s of 24 simulated
/// worst-case flights each (seeds 1–24) at no delay, against the scatter of the
/// estimates about it: at the default noise the standard error averaged 0.022 s against
/// an RMS error of 0.024 s, with UWB ranges twice as noisy
/// (`examples/stress/uwb-noise-2x.toml`) 0.046 against 0.055 s, at 10 Hz 0.036 against
/// 0.028 s and at 7 Hz 0.043 against 0.032 s. The largest error was 3.2 standard errors
/// (seed 14, twice as noisy: −0.146 s, which the fixed 0.1 s of the sessions before
/// warned about, as it did seed 7's −0.117 s); the tails are a little heavier than a
/// normal law's, so the threshold sits past 3. At 3.5 none of the 96 flights draws a false
/// warning; at a real lag of 0.1 s 20 of the 24 are warned about at the default noise,
/// and at 0.2 s 24 of 24 at the default noise and at 10 Hz, 22 at 7 Hz and 19 twice as
/// noisy.
///
/// A floor from the data tried in session 26 and not kept: three standard errors from the
/// spread of the delays of six stretches of the same profiles. Seed 7 read −0.055 s at 5.8
/// of those: the stretches' errors are not independent.
pub const DELAY_WARN_Z: f64 = 3.5;
/// The correlation of the speed profiles the delay warning needs.
pub const DELAY_WARN_CORRELATION: f64 = 0.5;

/// A VO whose speed profile never passes this (mm/s) has not flown: the floor of SPEC
/// §5's static test (a speed at or below it is measured as 0), the opening check's test
/// of a window with a flight in it to correlate.
pub const STILL_MM_S: f64 = 30.0;

/// `v` (s) to the millisecond, never as "-0.000": a delay in a message.
pub fn millis(v: f64) -> String {
    format!("{:.3}", (v * 1000.0).round() / 1000.0 + 0.0)
}

/// ` ± 0.050` for a standard error of 0.05 s, nothing without one: after a delay in the
/// messages that state one.
pub fn plus_minus(standard_error_s: Option<f64>) -> String {
    standard_error_s.map_or_else(String::new, |e| format!(" ± {e:.3}"))
}

/// Grid step (s) of the speed profiles.
const GRID_S: f64 = 0.05;
/// Smoothing window (s) of the positions before differencing.
const SMOOTH_S: f64 = 0.5;

/// An estimated delay.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Delay {
    /// Seconds to subtract from the UWB timestamps (positive: the UWB is late).
    pub uwb_delay_s: f64,
    /// Normalised cross-correlation at the peak (−1..1).
    pub correlation: f64,
    /// The VO's top speed on the profile correlated (mm/s): what a delay taken for
    /// simultaneity puts between the sensors, per second of it.
    pub vo_top_speed_mm_s: f64,
    /// The standard error of `uwb_delay_s` (s), from the data: the Newey–West error of
    /// the shift that lays the VO's speed profile over the UWB's, from their misfit, so
    /// how far the UWB's noise alone moves the estimate on this flight. `None` when the
    /// profiles leave nothing to measure it by.
    pub standard_error_s: Option<f64>,
}

impl Delay {
    /// What `left_s` seconds of this delay (the part the configured delays leave) put
    /// between two samples of the same moment at the VO's top speed (mm).
    pub fn apart_mm(&self, left_s: f64) -> f64 {
        self.vo_top_speed_mm_s * left_s.abs()
    }

    /// Whether the estimate is tight enough to take on (live `"auto"`): what its standard
    /// error puts between the sensors at the VO's top speed is under β/2 = `beta_mm`/2, the
    /// tolerance the warning holds a delay left to ([`Delay::matters`]).
    pub fn tight(&self, beta_mm: f64) -> bool {
        self.standard_error_s
            .is_some_and(|e| self.apart_mm(e) < 0.5 * beta_mm)
    }

    /// Why the estimate is not [`Delay::tight`], for a message: what its standard error
    /// puts between the sensors against β/2, or that nothing measures it.
    pub fn looseness(&self, beta_mm: f64) -> String {
        match self.standard_error_s {
            Some(e) => format!(
                "its standard error alone puts {:.0} mm between two samples of the same \
                 moment at the VO's top speed ({:.0} mm/s), against β/2 = {:.0} mm",
                self.apart_mm(e),
                self.vo_top_speed_mm_s,
                0.5 * beta_mm
            ),
            None => "the speed profiles leave nothing to measure its error by".into(),
        }
    }

    /// The least delay (s) this estimate tells from none: [`DELAY_WARN_S`], or
    /// [`DELAY_WARN_Z`] standard errors of it when the UWB is too noisy, too sparse or the
    /// span too short for that (infinite when it has no standard error).
    pub fn warn_floor_s(&self) -> f64 {
        self.standard_error_s
            .map_or(f64::INFINITY, |e| DELAY_WARN_S.max(DELAY_WARN_Z * e))
    }

    /// Whether `left_s` of this delay is told from none: at least [`Delay::warn_floor_s`].
    pub fn told_from_none(&self, left_s: f64) -> bool {
        left_s.abs() >= self.warn_floor_s()
    }

    /// Whether `left_s` of this delay matters against β = `beta_mm`: told from none
    /// ([`Delay::told_from_none`]), found at a correlation of [`DELAY_WARN_CORRELATION`]
    /// or more, putting β/2 or more between the sensors ([`Delay::apart_mm`]). The rule of
    /// the opening check and of `scfuse inspect`.
    pub fn matters(&self, left_s: f64, beta_mm: f64) -> bool {
        self.told_from_none(left_s)
            && self.correlation >= DELAY_WARN_CORRELATION
            && self.apart_mm(left_s) >= 0.5 * beta_mm
    }

    /// The standard error (s) of this estimate's difference from another estimate of the
    /// same delay whose own standard error is `other_se_s`: the two combined.
    pub fn combined_error_s(&self, other_se_s: f64) -> Option<f64> {
        self.standard_error_s.map(|e| e.hypot(other_se_s))
    }

    /// Whether this estimate tells the delay from `other_s`, an estimate of it off by its
    /// own standard error `other_se_s`: the difference [`Delay::matters`] against β =
    /// `beta_mm`, with the two errors combined ([`Delay::combined_error_s`]). How a live
    /// recheck tells a delay that moved from the one taken on, and `scfuse inspect` two
    /// windows of the logs apart ([`delay_moves`]).
    pub fn moved_from(&self, other_s: f64, other_se_s: f64, beta_mm: f64) -> bool {
        let against = Delay {
            standard_error_s: self.combined_error_s(other_se_s),
            ..*self
        };
        against.matters(self.uwb_delay_s - other_s, beta_mm)
    }
}

/// Speed (mm/s) on a grid from `t0` with step `GRID_S`: positions averaged over
/// `SMOOTH_S`, then central differences over the same span. Only whole windows count: at
/// the ends of a log a one-sided mean of a moving position lags or leads it (the opening
/// check correlates windows as short as its seconds, where the ends weigh more). NaN marks
/// an undefined speed, so that [`lag_correlation`] reads the profiles as plain numbers.
fn speed_profile(ts: &[f64], ps: &[P2], t0: f64, n: usize) -> Vec<f64> {
    let half = (SMOOTH_S / GRID_S / 2.0).round() as isize;
    let raw: Vec<Option<P2>> = (0..n)
        .map(|k| interp(ts, ps, t0 + k as f64 * GRID_S))
        .collect();
    let smooth: Vec<Option<P2>> = (0..n as isize)
        .map(|k| {
            if k < half || k + half >= n as isize {
                return None;
            }
            let mut s = P2::zeros();
            for j in k - half..=k + half {
                s += raw[j as usize]?;
            }
            Some(s / (2 * half + 1) as f64)
        })
        .collect();
    // Differences over the smoothing span itself: the noise of a fix averages out in both.
    let h = half.max(1) as usize;
    let mut speeds: Vec<f64> = (0..n)
        .map(|k| {
            match (
                k.checked_sub(h).and_then(|a| smooth[a]),
                smooth.get(k + h).copied().flatten(),
            ) {
                (Some(a), Some(b)) => (b - a).norm() / (2.0 * h as f64 * GRID_S),
                _ => f64::NAN,
            }
        })
        .collect();
    drop_spikes(&mut speeds);
    speeds
}

/// A speed of the profile more than this many times its 95th percentile (or than
/// [`STILL_MM_S`], if that is more) is a gross fix's, not the drone's: left undefined.
/// On an ordinary flight the top speed is within 1.5 of the 95th percentile and nothing
/// is left out; one UWB fix 65 m off in the first minute (a logger's 65535 mm) made a
/// spike of thousands of m/s that no lag correlated with, and the delay went unestimated.
pub const SPIKE_K: f64 = 10.0;

/// Marks as undefined (NaN) the speeds of `v` past [`SPIKE_K`] times its 95th percentile.
fn drop_spikes(v: &mut [f64]) {
    let mut finite: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if finite.is_empty() {
        return;
    }
    let k = (finite.len() - 1) * 95 / 100;
    let p95 = *finite.select_nth_unstable_by(k, f64::total_cmp).1;
    let bound = SPIKE_K * p95.max(STILL_MM_S);
    for x in v.iter_mut().filter(|x| **x > bound) {
        *x = f64::NAN;
    }
}

/// The correlation of `su[i]` with `sv[i − k]` over the `i` where both are defined (not
/// NaN; the profiles have one length).
fn lag_correlation(su: &[f64], sv: &[f64], k: isize) -> Option<f64> {
    let n = su.len().min(sv.len()) as isize;
    let (lo, hi) = (k.max(0), n + k.min(0));
    if hi <= lo {
        return None;
    }
    let a = &su[lo as usize..hi as usize];
    let b = &sv[(lo - k) as usize..(hi - k) as usize];
    correlation(|| {
        a.iter()
            .zip(b)
            .filter(|(a, b)| !a.is_nan() && !b.is_nan())
            .map(|(&a, &b)| (a, b))
    })
}

/// The normalised correlation of the pairs `pairs` yields, in two passes (means, then
/// centred sums) without collecting them; `None` for fewer than 40 pairs or a constant
/// side.
fn correlation<I: Iterator<Item = (f64, f64)>>(pairs: impl Fn() -> I) -> Option<f64> {
    let (mut m, mut sa, mut sb) = (0usize, 0.0, 0.0);
    for (a, b) in pairs() {
        m += 1;
        sa += a;
        sb += b;
    }
    if m < 40 {
        return None;
    }
    let (ma, mb) = (sa / m as f64, sb / m as f64);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (a, b) in pairs() {
        sab += (a - ma) * (b - mb);
        saa += (a - ma).powi(2);
        sbb += (b - mb).powi(2);
    }
    (saa > 1e-9 && sbb > 1e-9).then(|| sab / (saa * sbb).sqrt())
}

/// Estimates how late the UWB is relative to the VO, within ±`max_lag_s`, by maximising the
/// normalised cross-correlation of the two speed profiles (speed is frame-free, so it
/// needs no frame alignment). `None` when the logs do not overlap enough or the flight has
/// too little speed variation to tell.
pub fn estimate_delay(uwb: &[UwbSample], vo: &[VoSample], max_lag_s: f64) -> Option<Delay> {
    let h = Held::of(uwb, vo);
    delay_of(h.uwb(), h.vo_joined(), max_lag_s)
}

/// How late the track `late` (times `late_t`, positions `late_p`) runs behind the track
/// `early`, within ±`max_lag_s`, by the cross-correlation of speed profiles of
/// [`estimate_delay`] (`uwb_delay_s` of the result: positive when `late` is late). For a
/// fused output against its truth (`scfuse eval`), whose clocks can differ.
pub fn track_lag(
    late_t: &[f64],
    late_p: &[P2],
    early_t: &[f64],
    early_p: &[P2],
    max_lag_s: f64,
) -> Option<Delay> {
    let n = late_t.len().min(late_p.len());
    let m = early_t.len().min(early_p.len());
    delay_with(
        Track {
            t: &late_t[..n],
            p: &late_p[..n],
        },
        Track {
            t: &early_t[..m],
            p: &early_p[..m],
        },
        max_lag_s,
        Some(ALIAS_CORRELATION),
    )
}

/// How much lower than the highest a peak of the correlation may be and still be taken
/// for the lag by [`track_lag`], when it is nearer zero: a flight that repeats a lap
/// correlates about as well at a lap's lag as at its own, and the lag nearest zero that
/// explains the data as well is the one to take (a clock off by exactly a lap cannot be
/// told from none).
const ALIAS_CORRELATION: f64 = 0.05;

/// [`estimate_delay`] of the UWB track `u` and the VO track `v` (its sessions joined).
pub(super) fn delay_of(u: Track, v: Track, max_lag_s: f64) -> Option<Delay> {
    delay_with(u, v, max_lag_s, None)
}

/// [`delay_of`], the lag taken at the highest correlation, or with `alias` at the local
/// peak nearest zero whose correlation is within `alias` of the highest.
fn delay_with(u: Track, v: Track, max_lag_s: f64, alias: Option<f64>) -> Option<Delay> {
    let (tu, pu, tv, pv) = (u.t, u.p, v.t, v.p);
    let (t0, t1) = (
        tu.first()?.min(*tv.first()?) - max_lag_s,
        tu.last()?.max(*tv.last()?) + max_lag_s,
    );
    // Checked before the conversion: two finite times can be further apart than an f64
    // holds, and an infinite span would saturate the count.
    let steps = ((t1 - t0) / GRID_S).ceil();
    if !(0.0..2_000_000.0).contains(&steps) {
        return None;
    }
    let n = steps as usize + 1;
    let su = speed_profile(tu, pu, t0, n);
    let sv = speed_profile(tv, pv, t0, n);
    let max_k = (max_lag_s / GRID_S).round() as isize;
    let scores: Vec<(isize, f64)> = (-max_k..=max_k)
        .filter_map(|k| lag_correlation(&su, &sv, k).map(|c| (k, c)))
        .collect();
    let &(kb, cb) = scores.iter().max_by(|a, b| a.1.total_cmp(&b.1))?;
    if cb < 0.3 {
        return None;
    }
    // `scores` is in the order of k.
    let at = |k: isize| {
        scores
            .binary_search_by_key(&k, |s| s.0)
            .ok()
            .map(|i| scores[i].1)
    };
    let (kb, cb) = match alias {
        None => (kb, cb),
        Some(tol) => scores
            .iter()
            .filter(|&&(k, c)| {
                c >= cb - tol
                    && at(k - 1).is_none_or(|l| l <= c)
                    && at(k + 1).is_none_or(|r| r <= c)
            })
            .min_by_key(|s| s.0.abs())
            .copied()
            .unwrap_or((kb, cb)),
    };
    // Parabolic refinement around the peak.
    let frac = match (at(kb - 1), at(kb + 1)) {
        (Some(l), Some(r)) if (l - 2.0 * cb + r).abs() > 1e-12 => {
            (0.5 * (l - r) / (l - 2.0 * cb + r)).clamp(-0.5, 0.5)
        }
        _ => 0.0,
    };
    Some(Delay {
        uwb_delay_s: (kb as f64 + frac) * GRID_S,
        correlation: cb,
        standard_error_s: delay_standard_error(&su, &sv, kb),
        // `f64::max` passes over the NaN of undefined speeds.
        vo_top_speed_mm_s: sv.iter().copied().fold(0.0, f64::max),
    })
}

/// The standard error (s) of a delay found at lag `k` grid steps of the speed profiles
/// `su` (UWB) and `sv` (VO), from their own misfit: a heteroscedasticity and
/// autocorrelation consistent (Newey–West) error of the shift that best lays `sv` over
/// `su`. Near the peak `su(t) ≈ a·sv(t − τ) + b`, so a residual `r` moves the shift by
/// `−Σ r·ṡ / Σ ṡ²` (ṡ = a·sv′, the slope the shift reads); the residuals of a smoothed and
/// differenced profile are correlated over the smoothing span and more, so the variance
/// sums their products with ṡ over lags up to [`SE_LAGS_S`] with Bartlett weights. The
/// UWB's noise, its rate and the span correlated all enter through the residuals and the
/// count of pairs; nothing is assumed about the sensor.
fn delay_standard_error(su: &[f64], sv: &[f64], k: isize) -> Option<f64> {
    let n = su.len().min(sv.len()) as isize;
    // The VO's slope (mm/s per s) at the sample under each UWB one, NaN where undefined.
    let slope = |j: isize| -> f64 {
        if j < 1 || j + 1 >= n {
            return f64::NAN;
        }
        (sv[(j + 1) as usize] - sv[(j - 1) as usize]) / (2.0 * GRID_S)
    };
    let pair = |i: isize| -> Option<(f64, f64, f64)> {
        let j = i - k;
        if i < 0 || i >= n || j < 0 || j >= n {
            return None;
        }
        let (a, b, d) = (su[i as usize], sv[j as usize], slope(j));
        (!a.is_nan() && !b.is_nan() && !d.is_nan()).then_some((a, b, d))
    };
    // Least squares su = a·sv + b over the defined pairs.
    let (mut m, mut sa, mut sb, mut sbb, mut sab) = (0.0f64, 0.0, 0.0, 0.0, 0.0);
    for i in 0..n {
        if let Some((a, b, _)) = pair(i) {
            m += 1.0;
            sa += a;
            sb += b;
            sbb += b * b;
            sab += a * b;
        }
    }
    let var_b = sbb - sb * sb / m.max(1.0);
    if m < 40.0 || var_b <= 1e-9 {
        return None;
    }
    let gain = (sab - sa * sb / m) / var_b;
    let offset = (sa - gain * sb) / m;
    // The score of each pair, r·ṡ, and the information Σ ṡ².
    let mut w = vec![0.0; n as usize];
    let mut info = 0.0;
    for i in 0..n {
        if let Some((a, b, d)) = pair(i) {
            let ds = gain * d;
            w[i as usize] = (a - gain * b - offset) * ds;
            info += ds * ds;
        }
    }
    if info <= 1e-9 {
        return None;
    }
    let lags = (SE_LAGS_S / GRID_S).round() as usize;
    let mut var = w.iter().map(|x| x * x).sum::<f64>();
    for l in 1..=lags.min(w.len().saturating_sub(1)) {
        let c: f64 = w.iter().zip(&w[l..]).map(|(a, b)| a * b).sum();
        var += 2.0 * (1.0 - l as f64 / (lags + 1) as f64) * c;
    }
    Some(var.max(0.0).sqrt() / info).filter(|e| e.is_finite())
}

/// The longest lag (s) over which [`delay_standard_error`] sums the residuals'
/// products: past the smoothing span and the differences over it (2 × [`SMOOTH_S`]), with
/// room for the slower misfit of a noisy speed.
const SE_LAGS_S: f64 = 2.0;

/// The most windows [`delay_along`] cuts the logs into: 33 hours of them at the default
/// 120 s, and a bound on the work whatever the times (a log whose times reach far ahead).
pub const MAX_DELAY_WINDOWS: usize = 1000;

/// The UWB delay over one window of the logs ([`delay_along`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DelayWindow {
    /// The window (s): its samples are those with `t0_s ≤ t < t1_s` (`t ≤ t1_s` in the
    /// last window).
    pub t0_s: f64,
    /// Its end (s).
    pub t1_s: f64,
    /// [`estimate_delay`] on its samples.
    pub delay: Option<Delay>,
}

/// [`estimate_delay`] over consecutive windows of the time the logs share (from the later
/// first sample to the earlier last), within ±`max_lag_s`, when it holds two windows of
/// `window_s` seconds or more (else
/// none): as many windows as it holds, of one length (`window_s` or a little more), so
/// that together they cover it to its end; at most [`MAX_DELAY_WINDOWS`], longer when the
/// overlap would hold more. One estimate over a whole log blends a latency that changed
/// during the flight (replay's `"auto"`, and [`crate::inspect::Inspection::delay`]); the
/// live `"auto"` follows it window by window, over windows of this length
/// ([`crate::stream::StreamEngine`]). Beyond SPEC §2. The logs are in time order.
pub fn delay_along(
    uwb: &[UwbSample],
    vo: &[VoSample],
    window_s: f64,
    max_lag_s: f64,
) -> Vec<DelayWindow> {
    let (Some(u0), Some(u1), Some(v0), Some(v1)) = (uwb.first(), uwb.last(), vo.first(), vo.last())
    else {
        return Vec::new();
    };
    let (s, e) = (u0.t_s.max(v0.t_s), u1.t_s.min(v1.t_s));
    // Written to hold for a NaN too: no windows then.
    let windows = (e - s) / window_s;
    if window_s.is_nan() || window_s <= 0.0 || windows.is_nan() || windows < 2.0 {
        return Vec::new();
    }
    let n = windows.min(MAX_DELAY_WINDOWS as f64).floor() as usize;
    let w = (e - s) / n as f64;
    (0..n)
        .map(|k| {
            let last = k + 1 == n;
            let (t0_s, t1_s) = (
                s + k as f64 * w,
                if last { e } else { s + (k + 1) as f64 * w },
            );
            // Samples at t0_s ≤ t < t1_s; the last window takes in the overlap's end too.
            let before_end = |t: f64| t < t1_s || (last && t <= t1_s);
            let u = &uwb
                [uwb.partition_point(|x| x.t_s < t0_s)..uwb.partition_point(|x| before_end(x.t_s))];
            let v = &vo
                [vo.partition_point(|x| x.t_s < t0_s)..vo.partition_point(|x| before_end(x.t_s))];
            DelayWindow {
                t0_s,
                t1_s,
                delay: estimate_delay(u, v, max_lag_s),
            }
        })
        .collect()
}

/// The two windows of `along` ([`delay_along`]) whose delays are told apart the most
/// (their indices, in order, and their delays), held to β = `beta_mm`: both found at a
/// correlation of [`DELAY_WARN_CORRELATION`] or more, and the later one's delay moved from
/// the earlier's ([`Delay::moved_from`], at the later window's VO top speed). `None` when
/// no two are: the delay held along the logs, as far as they tell.
pub fn delay_moves(along: &[DelayWindow], beta_mm: f64) -> Option<[(usize, Delay); 2]> {
    let told: Vec<(usize, Delay, f64)> = along
        .iter()
        .enumerate()
        .filter_map(|(k, w)| {
            let d = w.delay?;
            let se = d.standard_error_s?;
            (d.correlation >= DELAY_WARN_CORRELATION).then_some((k, d, se))
        })
        .collect();
    let mut best: Option<([(usize, Delay); 2], f64)> = None;
    for (i, (a, da, sa)) in told.iter().enumerate() {
        for (b, db, _) in &told[i + 1..] {
            let diff = (db.uwb_delay_s - da.uwb_delay_s).abs();
            if db.moved_from(da.uwb_delay_s, *sa, beta_mm) && best.is_none_or(|(_, d)| diff > d) {
                best = Some(([(*a, *da), (*b, *db)], diff));
            }
        }
    }
    best.map(|(pair, _)| pair)
}

/// The warning about a UWB delay that moves along the logs: the two windows
/// [`delay_moves`] told apart (`pair`, of `along`), and what one delay for a whole log
/// does with them.
pub fn delay_moves_warning(along: &[DelayWindow], pair: [(usize, Delay); 2]) -> String {
    let [a, b] = pair.map(|(k, d)| {
        let window = along.get(k).map_or_else(String::new, |w| {
            format!(" over {:.0}–{:.0} s", w.t0_s, w.t1_s)
        });
        format!(
            "{:.3}{} s{window}",
            d.uwb_delay_s,
            plus_minus(d.standard_error_s)
        )
    });
    format!(
        "the UWB delay moves along the logs: {a} against {b}, told apart by more than \
         {DELAY_WARN_Z} standard errors: one delay for the whole log (a fixed \
         time.uwb_delay_s, or replay's \"auto\") leaves the difference in part of it, where \
         `scfuse stream`'s \"auto\" follows it window by window"
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::align::estimate_frame;
    use crate::align::tests::*;
    use crate::types::{p2, UwbSample, VoSample, P2};

    /// A UWB whose latency grows by 0.3 s half-way through the logs: the windows along
    /// them read 0 s, then 0.3 s, and are told apart; one latency throughout is told
    /// apart nowhere; an overlap shorter than two windows has no windows.
    #[test]
    fn the_delay_along_the_logs_shows_a_latency_that_changed() {
        // 490 s of logs: four windows of at least 120 s, of one length, end to end.
        let (uwb, vo) = stamped_late(490.0, |t| if t < 240.0 { 0.0 } else { 0.3 });
        let along = delay_along(&uwb, &vo, 120.0, 2.0);
        assert_eq!(along.len(), 4);
        assert_eq!(along[0].t0_s, 0.0);
        assert_eq!(along[3].t1_s, vo.last().expect("vo").t_s);
        for w in along.windows(2) {
            assert_eq!(w[0].t1_s, w[1].t0_s);
            assert!((w[0].t1_s - w[0].t0_s - (w[1].t1_s - w[1].t0_s)).abs() < 1e-9);
        }
        assert!(along[0].t1_s - along[0].t0_s >= 120.0);
        let d: Vec<f64> = along
            .iter()
            .map(|w| w.delay.expect("estimated").uwb_delay_s)
            .collect();
        for (k, want) in [0.0, 0.0, 0.3, 0.3].into_iter().enumerate() {
            assert!((d[k] - want).abs() < 0.03, "{d:?}");
        }
        let [(a, _), (b, _)] = delay_moves(&along, 30.0).expect("moves");
        assert!(a < 2 && b >= 2, "{a} {b}");
        let (uwb, vo) = stamped_late(490.0, |_| 0.3);
        let along = delay_along(&uwb, &vo, 120.0, 2.0);
        assert_eq!(along.len(), 4);
        assert_eq!(delay_moves(&along, 30.0), None);
        // Less than two windows shared, or no window length: no windows.
        assert!(delay_along(&uwb, &vo, 250.0, 2.0).is_empty());
        assert!(delay_along(&uwb, &vo, 0.0, 2.0).is_empty());
        assert!(delay_along(&uwb[..0], &vo, 120.0, 2.0).is_empty());
        // Logs whose times reach far ahead are cut into no more than the most windows.
        let (mut uwb, mut vo) = (uwb, vo);
        uwb.push(UwbSample::at(1e15, p2(0.0, 0.0)));
        vo.push(VoSample::at(1e15, p2(0.0, 0.0)));
        let far = delay_along(&uwb, &vo, 120.0, 2.0);
        assert_eq!(far.len(), MAX_DELAY_WINDOWS);
        assert_eq!(far.last().map(|w| w.t1_s), Some(1e15));
    }

    #[test]
    fn a_known_uwb_delay_is_recovered() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let n = Normal::new(0.0, 30.0).expect("sd");
        let delay = 0.3;
        let uwb: Vec<UwbSample> = (0..800)
            .map(|k| {
                let t = k as f64 / 27.0;
                let noise = p2(n.sample(&mut rng), n.sample(&mut rng));
                UwbSample::at(t, track(t - delay) + noise)
            })
            .collect();
        // The VO in its own frame: rotated and shifted; speed does not care.
        let vo: Vec<VoSample> = (0..6000)
            .map(|k| {
                let t = k as f64 / 200.0;
                let p = track(t);
                VoSample::at(t, p2(-p.y, p.x) + p2(50.0, 7.0))
            })
            .collect();
        let d = estimate_delay(&uwb, &vo, 1.0).expect("delay");
        assert!((d.uwb_delay_s - delay).abs() < 0.03, "{d:?}");
        assert!(d.correlation > 0.8);
        let f = estimate_frame(
            &uwb.iter()
                .map(|u| UwbSample {
                    t_s: u.t_s - d.uwb_delay_s,
                    ..*u
                })
                .collect::<Vec<_>>(),
            &vo,
            30.0,
            false,
        )
        .expect("frame");
        // world = R(−90°)(vo − (50, 7)).
        assert!(
            (f.theta_rad + std::f64::consts::FRAC_PI_2).abs() < 0.02,
            "{f:?}"
        );
        assert!(
            (f.apply(p2(50.0, 7.0)) - p2(0.0, 0.0)).norm() < 20.0,
            "{f:?}"
        );
        assert!(estimate_delay(&uwb[..5], &vo, 1.0).is_none());
    }

    /// A gross UWB fix makes a spike in its speed profile that is left undefined, and the
    /// delay is estimated as without it; the profile of an ordinary track keeps every speed.
    #[test]
    fn a_gross_fix_does_not_hide_the_delay() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let n = Normal::new(0.0, 30.0).expect("sd");
        let delay = 0.3;
        let mut uwb: Vec<UwbSample> = (0..800)
            .map(|k| {
                let t = k as f64 / 27.0;
                UwbSample::at(
                    t,
                    track(t - delay) + p2(n.sample(&mut rng), n.sample(&mut rng)),
                )
            })
            .collect();
        let vo: Vec<VoSample> = (0..6000)
            .map(|k| VoSample::at(k as f64 / 200.0, track(k as f64 / 200.0)))
            .collect();
        let clean = estimate_delay(&uwb, &vo, 1.0).expect("delay");
        uwb[300].p_world_mm = p2(65535.0, 0.0);
        let d = estimate_delay(&uwb, &vo, 1.0).expect("delay with a gross fix");
        assert!((d.uwb_delay_s - delay).abs() < 0.03, "{d:?}");
        assert!(
            (d.uwb_delay_s - clean.uwb_delay_s).abs() < 0.01,
            "{d:?} {clean:?}"
        );
        let (ts, ps): (Vec<f64>, Vec<P2>) = uwb.iter().map(|u| (u.t_s, u.p_world_mm)).unzip();
        let grid = (29.0 / GRID_S) as usize;
        let profile = speed_profile(&ts, &ps, 0.0, grid);
        let spiked = profile.iter().filter(|v| v.is_nan()).count();
        let (ts, ps): (Vec<f64>, Vec<P2>) = vo.iter().map(|v| (v.t_s, v.p_vo_mm)).unzip();
        let undefined = speed_profile(&ts, &ps, 0.0, grid)
            .iter()
            .filter(|v| v.is_nan())
            .count();
        // The ends of a profile are undefined either way; the spike's span beside them.
        assert!(spiked > undefined + 5, "{spiked} against {undefined}");
    }

    /// The estimates of `seeds` flights of `secs` seconds along [`track`] at no delay, the
    /// UWB at `rate_hz` with white noise of `sd_mm` per axis.
    fn delays_at(sd_mm: f64, rate_hz: f64, secs: f64, seeds: u64) -> Vec<Delay> {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let n = Normal::new(0.0, sd_mm).expect("sd");
        let vo: Vec<VoSample> = (0..(secs * 200.0) as usize)
            .map(|k| VoSample::at(k as f64 / 200.0, track(k as f64 / 200.0)))
            .collect();
        (0..seeds)
            .map(|seed| {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
                let uwb: Vec<UwbSample> = (0..(secs * rate_hz) as usize)
                    .map(|k| {
                        let t = k as f64 / rate_hz;
                        let noise = p2(n.sample(&mut rng), n.sample(&mut rng));
                        UwbSample::at(t, track(t) + noise)
                    })
                    .collect();
                estimate_delay(&uwb, &vo, 1.0).expect("delay")
            })
            .collect()
    }

    /// The standard error the estimate gives itself follows the scatter of the estimates
    /// over many flights, and with it the UWB's noise, its rate and the span correlated.
    #[test]
    fn a_delay_s_standard_error_follows_its_scatter() {
        let summary = |d: &[Delay]| {
            let rms =
                (d.iter().map(|d| d.uwb_delay_s.powi(2)).sum::<f64>() / d.len() as f64).sqrt();
            let se = d
                .iter()
                .map(|d| d.standard_error_s.expect("a standard error"))
                .sum::<f64>()
                / d.len() as f64;
            (rms, se)
        };
        let base = summary(&delays_at(60.0, 27.0, 60.0, 24));
        for (case, (rms, se)) in [
            ("60 mm at 27 Hz over 60 s", base),
            ("120 mm", summary(&delays_at(120.0, 27.0, 60.0, 24))),
            ("7 Hz", summary(&delays_at(60.0, 7.0, 60.0, 24))),
        ] {
            assert!(se.is_finite() && se > 0.0, "{case}: {se}");
            let ratio = rms / se;
            assert!(
                (0.6..1.6).contains(&ratio),
                "{case}: RMS {rms} s, SE {se} s"
            );
        }
        let noisy = summary(&delays_at(120.0, 27.0, 60.0, 8)).1;
        let sparse = summary(&delays_at(60.0, 7.0, 60.0, 8)).1;
        let long = summary(&delays_at(60.0, 27.0, 240.0, 8)).1;
        assert!(
            (1.5..2.6).contains(&(noisy / base.1)),
            "{noisy} against {}",
            base.1
        );
        assert!(sparse > 1.3 * base.1, "{sparse} against {}", base.1);
        assert!(long < 0.7 * base.1, "{long} against {}", base.1);
    }

    /// A delay is warned about past 0.05 s, or past 3.5 of its standard errors when those
    /// put it further: a noisy estimate of 0.15 s is not told from none.
    #[test]
    fn the_warning_floor_rises_with_the_standard_error() {
        let d = |se: f64| Delay {
            uwb_delay_s: 0.15,
            correlation: 0.9,
            vo_top_speed_mm_s: 400.0,
            standard_error_s: se.is_finite().then_some(se),
        };
        assert!(d(0.01).matters(0.15, 30.0));
        assert!(d(0.02).matters(0.071, 30.0));
        assert!(!d(0.02).matters(0.069, 30.0));
        assert!(d(0.01).matters(0.05, 30.0));
        assert!(!d(0.01).matters(0.045, 30.0));
        assert!(!d(0.05).matters(0.15, 30.0));
        assert!(d(0.05).matters(0.18, 30.0));
        assert!(!d(f64::INFINITY).matters(1.0, 30.0));
        assert!(!d(f64::INFINITY).tight(1e9) && !d(f64::INFINITY).told_from_none(1e9));
        // Tight enough to take on live: 4 mm at 400 mm/s against β/2 = 15 mm; 20 mm not.
        assert!(d(0.01).tight(30.0) && !d(0.05).tight(30.0) && d(0.05).tight(60.0));
        assert_eq!(plus_minus(Some(0.0504)), " ± 0.050");
        assert_eq!(plus_minus(None), "");
    }
}
