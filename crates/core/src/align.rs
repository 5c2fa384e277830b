//! Aligning real logs before fusion: the delay between the sensors' clocks (cross-
//! correlation of their speed profiles, SPEC §2 `delay_s = "auto"`) and the VO frame in the
//! world (a 2D rigid transform, optionally with scale, fitted to time-matched UWB and VO:
//! `vo_frame = "estimate"`). Both look at whole logs, so they belong to replay; the stream
//! anchors VO sessions online instead (SPEC §7.3). [`OpeningCheck`] runs the same two
//! estimates online, over the first seconds of any run, to warn about a VO whose frame is
//! rotated and about a UWB delay left uncorrected.

use crate::config::VoAxes;
use crate::types::{p2, Sample, UwbSample, VoSample, P2};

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

/// A gap (s) between two samples across which the speed profiles do not interpolate: a
/// sensor outage or a VO reboot is no motion to correlate.
const MAX_GAP_S: f64 = 0.5;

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
fn delay_of(u: Track, v: Track, max_lag_s: f64) -> Option<Delay> {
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

/// A 2D similarity `world = s·R(θ)·vo + t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// Rotation (rad).
    pub theta_rad: f64,
    /// Translation (mm).
    pub t_mm: P2,
    /// Scale (1 for a rigid fit).
    pub scale: f64,
    /// RMS residual of the fit (mm).
    pub rms_mm: f64,
    /// RMS distance of the paired VO points from their centroid (mm): how far a rotation
    /// of the frame moves the track.
    pub spread_mm: f64,
    /// Pairs used.
    pub n: usize,
    /// Pairs left out as gross: farther from a first fit to all of them than
    /// [`FRAME_GROSS_K`] times its median residual (beyond SPEC).
    pub left_out: usize,
    /// RMS residual (mm) of the same fit to the VO reflected (its y negated): well below
    /// `rms_mm` when the VO's axes are mirrored against the UWB's, a left-handed frame
    /// against a right-handed one (NED against ENU, say), which no rotation undoes.
    pub mirrored_rms_mm: f64,
    /// The rotation (rad) of that fit to the reflected VO: with it, the axes that take the
    /// VO as the world's ([`crate::config::VoAxes::reflection_near`]).
    pub mirrored_theta_rad: f64,
}

/// A pair farther from a first frame fit than this many times its median residual is a
/// gross UWB fix, left out of the fit made again without it. A ratio of the data's own
/// residuals, far out in any normal scatter's tail (about 15 σ of the distance of a 2D
/// normal), so that an ordinary log loses nothing and a fit is made once: one fix 65 m
/// off in the first seconds (a logger's 65535 mm) read a world-frame VO as turned by 150°.
pub const FRAME_GROSS_K: f64 = 10.0;

/// A frame fit whose RMS residual is this share of the VO track's own spread or more
/// explains too little of the track to be trusted ([`Transform::poor_fit_warning`]): a
/// ratio of the data's own lengths. On the simulated 12-minute flight the fit leaves 86 mm
/// against a spread of 650 mm (0.13; `scfuse inspect` prints both), and on the labyrinth's
/// wheel odometry (README, "The labyrinth log") 997 against 705 mm (1.41).
pub const POOR_FIT_RATIO: f64 = 0.5;

/// A reflected VO fits this many times better than the VO as logged before it is taken
/// to be mirrored ([`Transform::looks_mirrored`]). A ratio of the data's own residuals:
/// the right-handed fit leaves the UWB's noise and the wrong one that noise and more, so a
/// track with any turn in it tells the two apart, and a straight one (both fits alike)
/// never trips it.
pub const MIRROR_RATIO: f64 = 2.0;

impl Transform {
    /// Whether the VO looks mirrored against the UWB: its reflection fits at least
    /// [`MIRROR_RATIO`] times better than any rotation of it.
    pub fn looks_mirrored(&self) -> bool {
        self.mirrored_rms_mm * MIRROR_RATIO <= self.rms_mm
    }

    /// `, N gross fixes left out` when the fit left any out ([`FRAME_GROSS_K`]), else
    /// nothing: what the texts that name the fit's fixes add.
    pub fn left_out_text(&self) -> String {
        match self.left_out {
            0 => String::new(),
            1 => ", 1 gross fix left out".to_string(),
            k => format!(", {k} gross fixes left out"),
        }
    }

    /// How far (mm) the fit's rotation moves the VO track, at the track's RMS distance
    /// from its centroid: what the check of a world-frame VO holds to β.
    pub fn rotation_moves_mm(&self) -> f64 {
        self.theta_rad.abs() * self.spread_mm
    }

    /// A warning when the fit, over the first `span_s` seconds, leaves
    /// [`POOR_FIT_RATIO`] of the VO track's spread or more: the VO does not follow the
    /// UWB's shape there, and the frame `vo_frame = "estimate"` applies is a poor one.
    pub fn poor_fit_warning(&self, span_s: f64) -> Option<String> {
        (self.rms_mm >= POOR_FIT_RATIO * self.spread_mm).then(|| {
            format!(
                "the VO frame fitted over the first {span_s:.0} s leaves {:.0} mm RMS \
                 between the VO and the UWB, against the VO track's spread of {:.0} mm \
                 about its centre: the VO does not follow the UWB's shape there (an \
                 odometry that drifts or misreads lengths, a delay between the sensors, or \
                 a VO log in another unit), and the frame applied explains little of it; \
                 `scfuse inspect` compares the two sensors' lengths and delay",
                self.rms_mm, self.spread_mm
            )
        })
    }

    /// Applies the transform to a VO point.
    pub fn apply(&self, p: P2) -> P2 {
        let (s, c) = self.theta_rad.sin_cos();
        p2(c * p.x - s * p.y, s * p.x + c * p.y) * self.scale + self.t_mm
    }
}

/// Fits `world_from_vo` to UWB fixes and the VO interpolated at their times, over the first
/// `span_s` seconds of overlap (2D Umeyama; `with_scale` also fits a scale).
pub fn estimate_frame(
    uwb: &[UwbSample],
    vo: &[VoSample],
    span_s: f64,
    with_scale: bool,
) -> Option<Transform> {
    let h = Held::of(uwb, vo);
    frame_of(h.uwb(), h.vo(), span_s, with_scale)
}

/// [`estimate_frame`] over the VO's first session only (SPEC §7.3: up to the first change
/// of `reset`; all of a VO without one), the part of a VO in sessions that has one frame:
/// the fit the opening check makes.
pub fn estimate_first_session_frame(
    uwb: &[UwbSample],
    vo: &[VoSample],
    span_s: f64,
) -> Option<Transform> {
    let h = Held::of(uwb, vo);
    frame_of(h.uwb(), h.vo_first_session(), span_s, false)
}

/// [`estimate_frame`] of the UWB track `u` and the VO track `v` (its own positions).
fn frame_of(u: Track, v: Track, span_s: f64, with_scale: bool) -> Option<Transform> {
    let (tv, pv) = (v.t, v.p);
    let start = u.t.first()?.max(*tv.first()?);
    let pairs: Vec<(P2, P2)> =
        u.t.iter()
            .zip(u.p)
            .filter(|(&t, _)| t >= start && t <= start + span_s)
            .filter_map(|(&t, &p)| interp(tv, pv, t).map(|v| (v, p)))
            .collect();
    if pairs.len() < 10 {
        return None;
    }
    let first = fit(&pairs, with_scale)?;
    // Gross fixes out, and the fit made again, when there are any (FRAME_GROSS_K).
    let residuals: Vec<f64> = pairs
        .iter()
        .map(|(v, w)| (first.apply(*v) - w).norm())
        .collect();
    // Never below 1 mm: a fit that leaves next to nothing (a VO copied from the UWB) has
    // no gross fix to find.
    let limit =
        (FRAME_GROSS_K * crate::types::median(&mut Vec::new(), residuals.iter().copied())).max(1.0);
    let kept: Vec<(P2, P2)> = pairs
        .iter()
        .zip(&residuals)
        .filter(|&(_, &r)| r <= limit)
        .map(|(&p, _)| p)
        .collect();
    let (pairs, tr) = if kept.len() < pairs.len() && kept.len() >= 10 {
        let tr = fit(&kept, with_scale)?;
        let left_out = pairs.len() - kept.len();
        (kept, Transform { left_out, ..tr })
    } else {
        (pairs, first)
    };
    let mirrored: Vec<(P2, P2)> = pairs.iter().map(|&(v, w)| (p2(v.x, -v.y), w)).collect();
    let m = fit(&mirrored, with_scale);
    Some(Transform {
        mirrored_rms_mm: m.map_or(f64::INFINITY, |m| m.rms_mm),
        mirrored_theta_rad: m.map_or(0.0, |m| m.theta_rad),
        ..tr
    })
}

/// The 2D Umeyama fit of the pairs `(vo, world)`; `None` when the VO moved too little for
/// a rotation to be observable.
fn fit(pairs: &[(P2, P2)], with_scale: bool) -> Option<Transform> {
    let n = pairs.len() as f64;
    let (mv, mw) = pairs
        .iter()
        .fold((P2::zeros(), P2::zeros()), |(a, b), (v, w)| (a + v, b + w));
    let (mv, mw) = (mv / n, mw / n);
    let (mut sxx, mut sxy, mut var_v) = (0.0, 0.0, 0.0);
    for (v, w) in pairs {
        let (a, b) = (v - mv, w - mw);
        sxx += a.x * b.x + a.y * b.y;
        sxy += a.x * b.y - a.y * b.x;
        var_v += a.norm_squared();
    }
    if var_v < 1e4 * n {
        // Less than ~100 mm of motion: the rotation is not observable.
        return None;
    }
    let theta = sxy.atan2(sxx);
    let scale = if with_scale {
        (sxx * sxx + sxy * sxy).sqrt() / var_v
    } else {
        1.0
    };
    let (s, c) = theta.sin_cos();
    let rot = |p: P2| p2(c * p.x - s * p.y, s * p.x + c * p.y);
    let t = mw - rot(mv) * scale;
    let tr = Transform {
        theta_rad: theta,
        t_mm: t,
        scale,
        rms_mm: 0.0,
        spread_mm: (var_v / n).sqrt(),
        n: pairs.len(),
        left_out: 0,
        mirrored_rms_mm: f64::INFINITY,
        mirrored_theta_rad: 0.0,
    };
    let rms = (pairs
        .iter()
        .map(|(v, w)| (tr.apply(*v) - w).norm_squared())
        .sum::<f64>()
        / n)
        .sqrt();
    Some(Transform { rms_mm: rms, ..tr })
}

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

/// The settings of [`OpeningCheck::delay`].
#[derive(Clone, Copy, Debug)]
struct DelayCheck {
    /// Its window (s).
    span_s: f64,
    /// The search range of the delay (s).
    max_lag_s: f64,
    /// The configured `time.uwb_delay_s` (s).
    configured_s: f64,
    /// β (mm).
    beta_mm: f64,
    /// Keep the estimate for the caller to take on ([`OpeningCheck::estimating`]) instead
    /// of warning.
    estimate: bool,
}

/// The checks of a run's opening seconds, which leave the method as it is and warn, once
/// each, about a setting the data contradict. SPEC is silent on both.
///
/// - **The VO frame** ([`OpeningCheck::frame`]), for a VO log taken to be in the world
///   frame (SPEC §7.3 `vo_frame = "world"`, the default for a log without a `reset`
///   column), over the first `frame_fit_s` seconds (the window of `vo_frame =
///   "estimate"`; twice as many, and so on, while the VO moves too little there for a
///   rotation to show). The correction vectors of SPEC §7.2 only shift the VO. A VO in a frame
///   of its own, rotated (a T265 starts along the drone's heading), is then never put
///   right: wherever the rotation moves it more than β from the UWB the output is the
///   filtered UWB, and every stop is "corrected" again. The check fits the rigid
///   transform [`estimate_frame`] would apply, and warns when its rotation moves the VO
///   track, at the track's RMS distance from its centroid, by β or more.
/// - **The UWB delay** ([`OpeningCheck::delay`]), for a fixed `time.uwb_delay_s` (0 by
///   default), over the first `time.delay_check_s` seconds (twice as many, and so on,
///   while they hold too little motion to correlate). Real UWB lags the VO by
///   0.05–0.5 s (SPEC §2), and a lag taken for simultaneity puts the two sensors apart by
///   the lag times the speed along every segment, which β reads as a divergence. The check
///   estimates the delay left in the samples it is given (delays applied) as `delay_s =
///   "auto"` would ([`estimate_delay`]), and warns when it is [`DELAY_WARN_S`] or more and
///   [`DELAY_WARN_Z`] of its standard errors, at a correlation of
///   [`DELAY_WARN_CORRELATION`] or more, and puts β/2 or more between the sensors at the
///   VO's top speed, naming the setting that would remove it.
///
/// The check holds the samples of its longer window, and no more than
/// [`OpeningCheck::MAX_SAMPLES`].
#[derive(Clone, Debug)]
pub struct OpeningCheck {
    /// The frame check, until it is made.
    frame: Option<FrameCheck>,
    /// The delay check, until it is made.
    delay: Option<DelayCheck>,
    t0: Option<f64>,
    t_last: f64,
    held: Held,
    /// `correction.vo_axes`: the VO's positions are held in the world's axes.
    axes: VoAxes,
    /// What [`OpeningCheck::estimating`] found when its window closed, until taken.
    estimated: Option<Estimated>,
}

/// What the delay check of [`OpeningCheck::estimating`] found when its window closed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Estimated {
    /// The delay.
    Delay(Delay),
    /// Nothing yet over the first `seen_s` seconds (too little motion: a drone still on
    /// the ground, say), or only a `loose` estimate (neither [`Delay::tight`] nor told
    /// from none, [`Delay::warn_floor_s`]); the check goes on
    /// over the first `next_s` seconds, twice its window, with the samples it holds.
    NotYet {
        /// Seconds of data correlated.
        seen_s: f64,
        /// The window of the next try (s).
        next_s: f64,
        /// The estimate found, too loose to take on.
        loose: Option<Delay>,
    },
    /// Nothing, and no more tries: the data ended, or the check holds
    /// [`OpeningCheck::MAX_SAMPLES`].
    Never {
        /// Seconds of data correlated.
        seen_s: f64,
    },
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

impl OpeningCheck {
    /// Samples held before the checks are made early.
    pub const MAX_SAMPLES: usize = 400_000;

    /// A check that checks nothing yet.
    pub fn new() -> Self {
        Self {
            frame: None,
            delay: None,
            t0: None,
            t_last: f64::NEG_INFINITY,
            held: Held::default(),
            axes: VoAxes::default(),
            estimated: None,
        }
    }

    /// Also checks the VO frame over the first `span_s` seconds (of its first session): for
    /// a mirror, and with `rotation` (a VO taken in the world frame) for a rotation that
    /// moves the track by the tolerance `beta_mm`.
    pub fn frame(mut self, span_s: f64, beta_mm: f64, rotation: bool) -> Self {
        self.frame = Some(FrameCheck {
            span_s,
            beta_mm,
            rotation,
        });
        self
    }

    /// Takes the VO's samples in the world's axes by `correction.vo_axes` = `axes`, as the
    /// method does, and tells a mirror as the axes of the log itself ([`mirror_warning`]).
    pub fn axes(mut self, axes: VoAxes) -> Self {
        self.axes = axes;
        self
    }

    /// Also checks the UWB delay left in the samples over the first `span_s` seconds (none
    /// when 0), within ±`max_lag_s`, the configured `time.uwb_delay_s` being
    /// `configured_s`, against β = `beta_mm`.
    pub fn delay(mut self, span_s: f64, max_lag_s: f64, configured_s: f64, beta_mm: f64) -> Self {
        if span_s > 0.0 {
            self.delay = Some(DelayCheck {
                span_s,
                max_lag_s,
                configured_s,
                beta_mm,
                estimate: false,
            });
        }
        self
    }

    /// The delay check keeps its estimate of the delay, for the caller to take on
    /// ([`OpeningCheck::take_estimated`]), instead of warning about it: `stream` with
    /// `time.uwb_delay_s = "auto"` (beyond SPEC, which has `"auto"` look at the whole log).
    pub fn estimating(mut self) -> Self {
        if let Some(d) = self.delay.as_mut() {
            d.estimate = true;
        }
        self
    }

    /// What [`OpeningCheck::estimating`] found when its window closed (a window that
    /// found nothing doubles, [`Estimated::NotYet`]). Taken once.
    pub fn take_estimated(&mut self) -> Option<Estimated> {
        self.estimated.take()
    }

    /// Whether a check is still to be made.
    pub fn pending(&self) -> bool {
        self.frame.is_some() || self.delay.is_some()
    }

    /// Takes an accepted sample (delays applied); returns the warnings of the checks whose
    /// window it closes.
    pub fn push(&mut self, s: &Sample) -> Vec<String> {
        if !self.pending() {
            return Vec::new();
        }
        let t0 = *self.t0.get_or_insert(s.t_s());
        let (elapsed, full) = (s.t_s() - t0, self.held.len() >= Self::MAX_SAMPLES);
        let mut out = Vec::new();
        if self.frame.is_some_and(|f| elapsed > f.span_s) || full {
            out.extend(self.check_frame(full));
        }
        if self.delay.is_some_and(|d| elapsed > d.span_s) || full {
            out.extend(self.check_delay(full));
        }
        if self.pending() {
            self.t_last = s.t_s();
            match s {
                Sample::Vo(v) if !self.axes.is_identity() => {
                    self.held.push(&Sample::Vo(self.axes.sample(v)));
                }
                _ => self.held.push(s),
            }
        } else {
            self.held = Held::default();
        }
        out
    }

    /// Makes the checks not yet made (the end of the data); their warnings, if any. Later
    /// calls return none.
    pub fn finish(&mut self) -> Vec<String> {
        let out: Vec<String> = self
            .check_frame(true)
            .into_iter()
            .chain(self.check_delay(true))
            .collect();
        self.held = Held::default();
        out
    }

    /// Seconds of data seen, up to `span_s`.
    fn seen(&self, span_s: f64) -> f64 {
        (self.t_last - self.t0.unwrap_or(self.t_last)).min(span_s)
    }

    /// The frame check, when its window has closed; `last` as for
    /// [`OpeningCheck::check_delay`]. A window in which the VO moved too little for a
    /// rotation to show (a drone still on the ground) leaves the check to try again over
    /// twice the window, as the delay check does.
    fn check_frame(&mut self, last: bool) -> Option<String> {
        let c = self.frame.take()?;
        let span = self.seen(c.span_s);
        let Some(f) = frame_of(
            self.held.uwb(),
            self.held.vo_first_session(),
            c.span_s,
            false,
        ) else {
            if !last {
                self.frame = Some(FrameCheck {
                    span_s: 2.0 * c.span_s,
                    ..c
                });
            }
            return None;
        };
        frame_warning(&f, c, span, &self.axes)
    }

    /// The delay check, when its window has closed; `last` when no more data can come to
    /// it (the end of the data, or the check full).
    ///
    /// A window with too little motion to correlate (a drone still on the ground, or
    /// hovering: a VO never faster than [`STILL_MM_S`]) leaves the check to try again over
    /// twice the window, with the samples it holds, until the data end or it holds
    /// [`OpeningCheck::MAX_SAMPLES`]. A hover's wobble can correlate, but at a lag that
    /// tells nothing of the flight's. An estimate to take on
    /// ([`OpeningCheck::estimating`]) that is neither [`Delay::tight`] nor told from none
    /// ([`Delay::warn_floor_s`]) does the same: a noisier or sparser UWB is given a longer
    /// window.
    fn check_delay(&mut self, last: bool) -> Option<String> {
        let c = self.delay.take()?;
        let seen_s = self.seen(c.span_s);
        let found = delay_of(self.held.uwb(), self.held.vo_joined(), c.max_lag_s)
            .filter(|d| d.vo_top_speed_mm_s > STILL_MM_S);
        match found {
            Some(d) if !c.estimate => return delay_warning(&d, c, seen_s),
            // An estimate to take on is tight, or told from none (then nearer the truth
            // than 0 however loose); the last window's is taken as it is.
            Some(d) if last || d.tight(c.beta_mm) || d.told_from_none(d.uwb_delay_s) => {
                self.estimated = Some(Estimated::Delay(d));
            }
            None if last => {
                self.estimated = c.estimate.then_some(Estimated::Never { seen_s });
            }
            loose => {
                let next_s = 2.0 * c.span_s;
                self.delay = Some(DelayCheck {
                    span_s: next_s,
                    ..c
                });
                self.estimated = c.estimate.then_some(Estimated::NotYet {
                    seen_s,
                    next_s,
                    loose,
                });
            }
        }
        None
    }
}

impl Default for OpeningCheck {
    fn default() -> Self {
        Self::new()
    }
}

/// What the opening check holds the VO frame to.
#[derive(Clone, Copy, Debug)]
struct FrameCheck {
    span_s: f64,
    beta_mm: f64,
    /// Whether a rotation is an error too (a VO taken in the world frame).
    rotation: bool,
}

/// The warning about the frame `f` fitted over the first `span` seconds, if any.
fn frame_warning(f: &Transform, c: FrameCheck, span: f64, axes: &VoAxes) -> Option<String> {
    if f.looks_mirrored() {
        return Some(mirror_warning(f, span, axes));
    }
    let moved = f.rotation_moves_mm();
    (c.rotation && moved >= c.beta_mm).then(|| {
        format!(
            "the VO frame looks rotated by {:.1}° from the UWB's (a rigid fit to {} UWB \
             fixes over the first {:.0} s{}, {:.0} mm RMS residual), which moves the VO \
             track by about {:.0} mm; the VO is taken to be in the world frame \
             (vo_frame = \"world\"), where a rotation is never corrected: set \
             correction.vo_frame = \"estimate\", or give the VO log a reset column \
             (SPEC §7.3)",
            f.theta_rad.to_degrees(),
            f.n,
            span,
            f.left_out_text(),
            f.rms_mm,
            moved
        )
    })
}

/// The warning for a VO whose fit `f`, over its first `span_s` seconds, looks mirrored
/// ([`Transform::looks_mirrored`]).
///
/// It names the `correction.vo_axes` that fits best, after `configured` (the VO's axes
/// as the fit saw them): the reflection at the quarter turn nearest the reflected fit's
/// rotation, whose remainder a VO frame of its own (`vo_frame`) then takes.
pub fn mirror_warning(f: &Transform, span_s: f64, configured: &VoAxes) -> String {
    let axes = VoAxes::reflection_near(f.mirrored_theta_rad).after(configured);
    let swap = if Vec::<String>::from(axes) == ["y", "x"] {
        ", or swap its x and y columns (scfuse import csv --kind vo --map x_mm=y_mm --map \
         y_mm=x_mm ...)"
    } else {
        ""
    };
    format!(
        "the VO looks mirrored against the UWB: over the first {span_s:.0} s, a rigid fit \
         to {} UWB fixes leaves {:.0} mm RMS, the same fit to the VO with its y negated \
         {:.0} mm; its axes are left-handed against the UWB's (a VO in NED against a UWB \
         in ENU, say), which no frame rotation undoes: set correction.vo_axes = {axes} \
         (beyond SPEC: the VO axis of world x, then of world y){swap}",
        f.n, f.rms_mm, f.mirrored_rms_mm
    )
}

/// `v` (s) to the millisecond, never as "-0.000": a delay in a message.
pub fn millis(v: f64) -> String {
    format!("{:.3}", (v * 1000.0).round() / 1000.0 + 0.0)
}

/// ` ± 0.050` for a standard error of 0.05 s, nothing without one: after a delay in the
/// messages that state one.
pub fn plus_minus(standard_error_s: Option<f64>) -> String {
    standard_error_s.map_or_else(String::new, |e| format!(" ± {e:.3}"))
}

/// The warning about the delay `d` the check found over its first `span` seconds, if it
/// matters. The samples come with the configured delays applied: all that is found is
/// left.
fn delay_warning(d: &Delay, c: DelayCheck, span: f64) -> Option<String> {
    let DelayCheck {
        configured_s,
        beta_mm,
        ..
    } = c;
    if !d.matters(d.uwb_delay_s, beta_mm) {
        return None;
    }
    Some(format!(
        "the UWB looks {:.2}{} s {} the VO (their speed profiles over the first {:.0} s \
         correlate best at that lag, at {:.2}) with time.uwb_delay_s = {} s: at the VO's top \
         speed there, {:.0} mm/s, that puts {:.0} mm between two samples of the same \
         moment, which β can take for a divergence; set time.uwb_delay_s = {:.2}, or \
         \"auto\" (SPEC §2)",
        d.uwb_delay_s.abs(),
        plus_minus(d.standard_error_s),
        if d.uwb_delay_s > 0.0 {
            "behind"
        } else {
            "ahead of"
        },
        span,
        d.correlation,
        millis(configured_s),
        d.vo_top_speed_mm_s,
        d.apart_mm(d.uwb_delay_s),
        configured_s + d.uwb_delay_s
    ))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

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

    /// A gross UWB fix in the fit's window is left out and the fit made again: one fix 65 m
    /// off turned a world-frame VO by tens of degrees before. A log without one is fitted
    /// once, as it was.
    #[test]
    fn a_gross_fix_is_left_out_of_the_frame_fit() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let n = Normal::new(0.0, 60.0).expect("sd");
        let clean: Vec<UwbSample> = (0..400)
            .map(|k| {
                let t = k as f64 / 27.0;
                UwbSample::at(t, track(t) + p2(n.sample(&mut rng), n.sample(&mut rng)))
            })
            .collect();
        let vo: Vec<VoSample> = (0..3000)
            .map(|k| VoSample::at(k as f64 / 200.0, track(k as f64 / 200.0)))
            .collect();
        let plain = estimate_frame(&clean, &vo, 30.0, false).expect("frame");
        assert_eq!(plain.left_out, 0);
        assert_eq!(plain.n, 400);
        assert!(plain.theta_rad.abs() < 0.02, "{plain:?}");
        let mut gross = clean.clone();
        gross[50].p_world_mm = p2(65535.0, gross[50].p_world_mm.y);
        let f = estimate_frame(&gross, &vo, 30.0, false).expect("frame");
        assert_eq!((f.left_out, f.n), (1, 399));
        assert!(f.theta_rad.abs() < 0.02, "{f:?}");
        assert!(f.left_out_text() == ", 1 gross fix left out");
        // The fit to every pair, the one made before: turned by the one fix.
        let pairs: Vec<(P2, P2)> = gross.iter().map(|u| (track(u.t_s), u.p_world_mm)).collect();
        let all = fit(&pairs, false).expect("fit");
        assert!(all.theta_rad.abs() > 0.1, "{all:?}");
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

    #[test]
    fn scale_is_fitted_when_asked() {
        let uwb: Vec<UwbSample> = (0..300)
            .map(|k| {
                let t = k as f64 / 27.0;
                UwbSample::at(t, track(t))
            })
            .collect();
        let vo: Vec<VoSample> = (0..2000)
            .map(|k| {
                let t = k as f64 / 200.0;
                VoSample::at(t, track(t) * 0.8)
            })
            .collect();
        let f = estimate_frame(&uwb, &vo, 20.0, true).expect("frame");
        assert!((f.scale - 1.25).abs() < 0.01, "{f:?}");
        assert!(f.rms_mm < 5.0);
    }

    /// Samples of the square track for `secs` seconds: UWB at 27 Hz with noise, the VO at
    /// 200 Hz through `vo_from_world`.
    fn square_flight(secs: f64, vo_from_world: impl Fn(P2) -> P2) -> Vec<Sample> {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let n = Normal::new(0.0, 40.0).expect("sd");
        let mut out: Vec<Sample> = (0..(secs * 27.0) as usize)
            .map(|k| {
                let t = k as f64 / 27.0;
                let noise = p2(n.sample(&mut rng), n.sample(&mut rng));
                Sample::Uwb(UwbSample::at(t, track(t) + noise))
            })
            .chain((0..(secs * 200.0) as usize).map(|k| {
                let t = k as f64 / 200.0;
                Sample::Vo(VoSample::at(t, vo_from_world(track(t))))
            }))
            .collect();
        out.sort_by(|a, b| a.t_s().total_cmp(&b.t_s()));
        out
    }

    /// The UWB `lag_s` late on a flight that stands still for `idle_s` seconds, then
    /// flies [`track`]'s square, `secs` seconds in all, the VO at `vo_from_world`.
    fn idle_then(
        idle_s: f64,
        secs: f64,
        lag_s: f64,
        vo_from_world: impl Fn(P2) -> P2,
    ) -> Vec<Sample> {
        let f = square_flight(secs, |p| p)
            .into_iter()
            .map(|s| match s {
                Sample::Uwb(u) => {
                    let noise = u.p_world_mm - track(u.t_s);
                    Sample::Uwb(UwbSample::at(u.t_s, track(u.t_s - idle_s) + noise))
                }
                Sample::Vo(v) => {
                    Sample::Vo(VoSample::at(v.t_s, vo_from_world(track(v.t_s - idle_s))))
                }
            })
            .collect();
        lagged(f, lag_s)
    }

    fn idle_then_lagged(idle_s: f64, secs: f64, lag_s: f64) -> Vec<Sample> {
        idle_then(idle_s, secs, lag_s, |p| p)
    }

    /// A window that holds no motion to correlate (a drone still on the ground) leaves
    /// the delay check to try again over twice the window: a delay left is warned about
    /// once the flight has moved, at 120 s, and a flight that never moves draws nothing.
    #[test]
    fn a_delay_check_with_nothing_to_correlate_tries_a_window_twice_as_long() {
        let w = warnings(&mut delay_check(), &idle_then_lagged(80.0, 150.0, 0.3));
        assert_eq!(w.len(), 1, "{w:?}");
        assert!((120.0..120.5).contains(&w[0].0), "{w:?}");
        assert!(w[0].1.contains("over the first 120 s"), "{w:?}");
        let mut check = delay_check().estimating();
        let mut tries = Vec::new();
        for s in &idle_then_lagged(300.0, 290.0, 0.3) {
            check.push(s);
            tries.extend(check.take_estimated());
        }
        check.finish();
        tries.extend(check.take_estimated());
        let seen = |e: &Estimated| match e {
            Estimated::NotYet { seen_s, next_s, .. } => (*seen_s, *next_s),
            Estimated::Never { seen_s } => (*seen_s, 0.0),
            Estimated::Delay(d) => panic!("{d:?}"),
        };
        let got: Vec<(f64, f64)> = tries.iter().map(seen).collect();
        assert_eq!(got.len(), 4, "{got:?}");
        for (k, window) in [60.0, 120.0, 240.0].into_iter().enumerate() {
            assert!(
                (got[k].0 - window).abs() < 0.1 && got[k].1 == 2.0 * window,
                "{got:?}"
            );
        }
        assert!(matches!(tries[3], Estimated::Never { .. }), "{got:?}");
        assert!((got[3].0 - 290.0).abs() < 0.5, "{got:?}");
    }

    /// A hover's wobble, seen by both sensors, correlates at some lag, but tells nothing
    /// of the flight's: a window whose VO never passes [`STILL_MM_S`] is tried again,
    /// and the delay is taken from the window with the flight in it.
    #[test]
    fn a_hover_s_wobble_is_no_flight_to_take_a_delay_from() {
        let wobble = |t: f64| p2(8.0 * (1.3 * t).sin(), 6.0 * (0.7 * t).cos());
        let lag = 0.3;
        let flight: Vec<Sample> = idle_then(80.0, 150.0, 0.0, |p| p)
            .into_iter()
            .map(|s| match s {
                // The UWB's noise a tenth of the square flight's, and late by `lag`.
                Sample::Uwb(u) => {
                    let noise = (u.p_world_mm - track(u.t_s - 80.0)) * 0.1;
                    let t = u.t_s - lag;
                    Sample::Uwb(UwbSample::at(u.t_s, track(t - 80.0) + wobble(t) + noise))
                }
                Sample::Vo(v) => Sample::Vo(VoSample::at(v.t_s, v.p_vo_mm + wobble(v.t_s))),
            })
            .collect();
        let hover = flight.iter().filter(|s| s.t_s() < 60.0);
        let u: Vec<UwbSample> = hover
            .clone()
            .filter_map(|s| match s {
                Sample::Uwb(u) => Some(*u),
                Sample::Vo(_) => None,
            })
            .collect();
        let v: Vec<VoSample> = hover
            .filter_map(|s| match s {
                Sample::Vo(v) => Some(*v),
                Sample::Uwb(_) => None,
            })
            .collect();
        let d = estimate_delay(&u, &v, 2.0).expect("the wobble correlates");
        assert!(d.vo_top_speed_mm_s < STILL_MM_S, "{d:?}");
        let mut check = delay_check().estimating();
        let mut found = Vec::new();
        for s in &flight {
            check.push(s);
            found.extend(check.take_estimated().map(|e| (s.t_s(), e)));
        }
        assert_eq!(found.len(), 2, "{found:?}");
        assert!(matches!(found[0].1, Estimated::NotYet { .. }), "{found:?}");
        let Estimated::Delay(d) = found[1].1 else {
            panic!("{found:?}")
        };
        assert!((120.0..120.5).contains(&found[1].0), "{found:?}");
        assert!((d.uwb_delay_s - lag).abs() < 0.03, "{d:?}");
    }

    /// The angle (°) a frame warning names.
    fn angle(msg: &str) -> f64 {
        let rest = msg.split("rotated by ").nth(1).expect("an angle");
        rest.split('°')
            .next()
            .and_then(|a| a.parse().ok())
            .expect("a number")
    }

    fn warnings(check: &mut OpeningCheck, flight: &[Sample]) -> Vec<(f64, String)> {
        let mut w: Vec<_> = flight
            .iter()
            .flat_map(|s| check.push(s).into_iter().map(|m| (s.t_s(), m)))
            .collect();
        w.extend(check.finish().into_iter().map(|m| (f64::INFINITY, m)));
        w
    }

    fn frame_check() -> OpeningCheck {
        OpeningCheck::new().frame(30.0, 30.0, true)
    }

    #[test]
    fn a_rotated_vo_is_warned_about_once_when_the_window_closes() {
        let rot = 10f64.to_radians();
        let (s, c) = rot.sin_cos();
        let flight = square_flight(40.0, |p| p2(c * p.x - s * p.y, s * p.x + c * p.y));
        let w = warnings(&mut frame_check(), &flight);
        assert_eq!(w.len(), 1, "{w:?}");
        let (t, msg) = &w[0];
        assert!((30.0..30.1).contains(t), "warned at {t} s");
        // world_from_vo undoes the rotation: −10°.
        assert!((angle(msg) + 10.0).abs() < 1.0, "{msg}");
        assert!(msg.contains("first 30 s"), "{msg}");
        assert!(msg.contains("vo_frame = \"estimate\""), "{msg}");
    }

    /// A first window in which the VO hardly moved (a drone still on the ground) shows
    /// no rotation: the frame check tries twice the window, and warns there.
    #[test]
    fn a_frame_check_with_too_little_motion_tries_a_window_twice_as_long() {
        let (s, c) = 10f64.to_radians().sin_cos();
        let flight = idle_then(40.0, 70.0, 0.0, |p| {
            p2(c * p.x - s * p.y, s * p.x + c * p.y)
        });
        let w = warnings(&mut frame_check(), &flight);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!((60.0..60.1).contains(&w[0].0), "{w:?}");
        assert!((angle(&w[0].1) + 10.0).abs() < 1.0, "{w:?}");
        assert!(w[0].1.contains("first 60 s"), "{w:?}");
        // Never moving: nothing to say, at the end either.
        let still = idle_then(100.0, 90.0, 0.0, |p| {
            p2(c * p.x - s * p.y, s * p.x + c * p.y)
        });
        assert_eq!(warnings(&mut frame_check(), &still), []);
    }

    #[test]
    fn an_aligned_vo_is_not_warned_about_even_shifted_or_scaled() {
        // A shift is what the correction vectors put right, and a scale is what the
        // paper's VO gets wrong: neither is a rotation.
        let flight = square_flight(40.0, |p| p * 0.85 + p2(120.0, -60.0));
        assert_eq!(warnings(&mut frame_check(), &flight), []);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(24))]
        /// Whatever the shift and scale, a clearly rotated VO is warned about with its angle,
        /// and a VO within a degree of the world frame is not (the square track moves by
        /// β = 30 mm at about 3.5°).
        #[test]
        fn the_check_tells_rotation_from_shift_and_scale(
            deg in -180.0f64..180.0,
            dx in -2000.0f64..2000.0,
            dy in -2000.0f64..2000.0,
            scale in 0.8f64..1.2,
        ) {
            let (s, c) = deg.to_radians().sin_cos();
            let flight = square_flight(35.0, |p| {
                p2(c * p.x - s * p.y, s * p.x + c * p.y) * scale + p2(dx, dy)
            });
            let w = warnings(&mut frame_check(), &flight);
            if deg.abs() >= 8.0 {
                proptest::prop_assert_eq!(w.len(), 1);
                let off = crate::ekf::wrap_angle((angle(&w[0].1) + deg).to_radians());
                proptest::prop_assert!(off.abs() < 1.5f64.to_radians(), "{:?}", w);
            } else if deg.abs() <= 1.0 {
                proptest::prop_assert!(w.is_empty(), "{:?}", w);
            }
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(24))]
        /// A VO with its axes mirrored (y negated, then turned and shifted anyhow) is warned
        /// about as mirrored, once, whether or not it is taken in the world frame, and a
        /// right-handed one never is.
        #[test]
        fn a_mirrored_vo_is_told_from_a_rotated_one(
            deg in -180.0f64..180.0,
            dx in -2000.0f64..2000.0,
            dy in -2000.0f64..2000.0,
            rotation: bool,
        ) {
            let (s, c) = deg.to_radians().sin_cos();
            let turn = move |p: P2| p2(c * p.x - s * p.y, s * p.x + c * p.y) + p2(dx, dy);
            let check = || OpeningCheck::new().frame(30.0, 30.0, rotation);
            let w = warnings(&mut check(), &square_flight(35.0, |p| turn(p2(p.x, -p.y))));
            proptest::prop_assert_eq!(w.len(), 1, "{:?}", w);
            proptest::prop_assert!(w[0].1.contains("looks mirrored"), "{:?}", w);
            let w = warnings(&mut check(), &square_flight(35.0, turn));
            proptest::prop_assert!(w.iter().all(|m| !m.1.contains("mirrored")), "{:?}", w);
            // A rotation is said when it moves the track by β (about 3.5° here): clearly
            // past it, or clearly short of it.
            if deg.abs() >= 8.0 || deg.abs() <= 1.0 {
                proptest::prop_assert_eq!(w.len(), usize::from(rotation && deg.abs() >= 8.0));
            }
        }
    }

    /// A VO in NED (x north, y east) against a UWB in ENU is the same plane with x and y
    /// swapped: a reflection, named with its fix; and a straight track, where a reflection
    /// and a rotation fit alike, is not taken for one.
    #[test]
    fn ned_against_enu_is_a_mirror_and_a_straight_track_is_neither() {
        let w = warnings(&mut frame_check(), &square_flight(35.0, |p| p2(p.y, p.x)));
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].1.contains("swap its x and y"), "{w:?}");
        let line = |t: f64| p2(400.0 * t.clamp(0.0, 20.0), 0.0);
        let flight: Vec<Sample> = (0..35 * 200)
            .map(|k| {
                let t = k as f64 / 200.0;
                if k % 7 == 0 {
                    Sample::Uwb(UwbSample::at(t, line(t)))
                } else {
                    Sample::Vo(VoSample::at(t, p2(line(t).x, -line(t).y)))
                }
            })
            .collect();
        assert_eq!(warnings(&mut frame_check(), &flight), []);
    }

    /// In sessions (SPEC §7.3) only the first session's frame is held to the UWB: a reboot
    /// at 20 s, after which the VO starts again from (0, 0) in a frame of its own, mirrored
    /// here, says nothing; a first session mirrored does.
    #[test]
    fn in_sessions_the_first_one_is_checked_for_a_mirror() {
        let sessions = |first_mirrored: bool| -> Vec<Sample> {
            let mut f = square_flight(35.0, |p| p);
            for s in &mut f {
                if let Sample::Vo(v) = s {
                    let later = v.t_s >= 20.0;
                    v.reset = Some(i64::from(later));
                    let p = v.p_vo_mm;
                    if later {
                        v.p_vo_mm = p2(p.y, p.x) - p2(300.0, 100.0);
                    } else if first_mirrored {
                        v.p_vo_mm = p2(p.x, -p.y);
                    }
                }
            }
            f
        };
        let check = || OpeningCheck::new().frame(30.0, 30.0, false);
        assert_eq!(warnings(&mut check(), &sessions(false)), []);
        let w = warnings(&mut check(), &sessions(true));
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].1.contains("looks mirrored"), "{w:?}");
    }

    #[test]
    fn a_log_shorter_than_the_window_is_checked_at_its_end() {
        let flight = square_flight(12.0, |p| p2(-p.y, p.x));
        let w = warnings(&mut frame_check(), &flight);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].0.is_infinite(), "{w:?}");
        assert!((angle(&w[0].1) + 90.0).abs() < 1.0, "{w:?}");
        assert!(w[0].1.contains("first 12 s"), "{w:?}");
        // Too little data for a fit: nothing to say.
        let w = warnings(&mut frame_check(), &flight[..5]);
        assert_eq!(w, []);
    }

    /// The flight `f` with its UWB `lag_s` late (positive) or early.
    fn lagged(mut f: Vec<Sample>, lag_s: f64) -> Vec<Sample> {
        for s in &mut f {
            if let Sample::Uwb(u) = s {
                u.t_s += lag_s;
            }
        }
        f.sort_by(|a, b| a.t_s().total_cmp(&b.t_s()));
        f
    }

    /// The square flight in the world frame with its UWB `lag_s` late.
    fn lagged_flight(secs: f64, lag_s: f64) -> Vec<Sample> {
        lagged(square_flight(secs, |p| p), lag_s)
    }

    fn delay_check() -> OpeningCheck {
        OpeningCheck::new().delay(60.0, 2.0, 0.1, 30.0)
    }

    /// A delay left in the logs is warned about once, when the window closes, with the
    /// setting that removes it (the configured 0.1 s plus what is left); within
    /// [`Delay::warn_floor_s`], or with the check off, nothing is said.
    #[test]
    fn a_uwb_delay_left_in_the_logs_is_warned_about_with_its_setting() {
        for (lag, word) in [(0.3, "behind"), (-0.25, "ahead of")] {
            let w = warnings(&mut delay_check(), &lagged_flight(70.0, lag));
            assert_eq!(w.len(), 1, "{w:?}");
            let (t, msg) = &w[0];
            assert!((59.5..60.5).contains(t), "warned at {t} s");
            assert!(msg.contains(&format!("{word} the VO")), "{msg}");
            let said: f64 = msg
                .split("set time.uwb_delay_s = ")
                .nth(1)
                .and_then(|r| r.split(',').next())
                .and_then(|x| x.parse().ok())
                .expect("a setting");
            assert!((said - (0.1 + lag)).abs() < 0.04, "{msg}");
        }
        assert_eq!(warnings(&mut delay_check(), &lagged_flight(70.0, 0.03)), []);
        // Past 0.05 s a delay the estimate is sure of is said: 0.1 s of the sessions
        // before would have let 0.08 s pass.
        let w = warnings(&mut delay_check(), &lagged_flight(70.0, 0.08));
        assert_eq!(w.len(), 1, "{w:?}");
        let said: f64 = w[0]
            .1
            .split("looks ")
            .nth(1)
            .and_then(|r| r.split(' ').next())
            .and_then(|x| x.parse().ok())
            .expect("a delay");
        assert!(
            (said - 0.08).abs() <= 0.015 && w[0].1.contains(" ± 0.0"),
            "{w:?}"
        );
        let off = OpeningCheck::new().delay(0.0, 2.0, 0.0, 30.0);
        assert!(!off.pending());
    }

    /// Both checks share one buffer: the frame's is made when its 30 s close, the delay's
    /// at 60 s, and a rotated and late VO gets both warnings.
    #[test]
    fn the_frame_and_the_delay_are_checked_each_at_its_window() {
        let (s, c) = 20f64.to_radians().sin_cos();
        let f = lagged(
            square_flight(70.0, |p| p2(c * p.x - s * p.y, s * p.x + c * p.y)),
            0.3,
        );
        let mut check = OpeningCheck::new()
            .frame(30.0, 30.0, true)
            .delay(60.0, 2.0, 0.0, 30.0);
        let w = warnings(&mut check, &f);
        assert_eq!(w.len(), 2, "{w:?}");
        assert!(
            (30.0..30.5).contains(&w[0].0) && w[0].1.contains("rotated"),
            "{w:?}"
        );
        assert!(
            (60.0..60.5).contains(&w[1].0) && w[1].1.contains("behind"),
            "{w:?}"
        );
        // Nothing is held once both checks are made.
        let h = &check.held;
        assert!(!check.pending() && h.len() == 0);
        assert_eq!(
            [
                h.tu.capacity(),
                h.pu.capacity(),
                h.tv.capacity(),
                h.pv.capacity(),
                h.pj.capacity()
            ],
            [0; 5]
        );
    }

    /// A VO reboot (a new session at (0, 0), rotated, after a 1 s gap) and a relocalisation
    /// (a new session with no gap) are no motion: the delay of a flight without one is
    /// still found near 0, and nothing is warned about.
    /// (Before the sessions were joined, a closed-loop flight of the simulator read 0.21 s
    /// at a VO "speed" of 1588 mm/s.)
    #[test]
    fn a_vo_reboot_is_no_speed_to_correlate() {
        let (s, c) = 0.6f64.sin_cos();
        let mut f: Vec<Sample> = square_flight(70.0, |p| p)
            .into_iter()
            .filter_map(|x| match x {
                Sample::Vo(v) if v.t_s >= 20.0 && v.t_s < 21.0 => None,
                Sample::Vo(mut v) => {
                    v.reset = Some(0);
                    if v.t_s >= 45.0 {
                        // A relocalisation: a new session with no gap.
                        v.p_vo_mm -= track(45.0);
                        v.reset = Some(2);
                    } else if v.t_s >= 21.0 {
                        let d = v.p_vo_mm - track(21.0);
                        v.p_vo_mm = p2(c * d.x - s * d.y, s * d.x + c * d.y);
                        v.reset = Some(1);
                    }
                    Some(Sample::Vo(v))
                }
                u => Some(u),
            })
            .collect();
        f.sort_by(|a, b| a.t_s().total_cmp(&b.t_s()));
        let (uwb, vo): (Vec<UwbSample>, Vec<VoSample>) = (
            f.iter()
                .filter_map(|x| match x {
                    Sample::Uwb(u) => Some(*u),
                    Sample::Vo(_) => None,
                })
                .collect(),
            f.iter()
                .filter_map(|x| match x {
                    Sample::Vo(v) => Some(*v),
                    Sample::Uwb(_) => None,
                })
                .collect(),
        );
        let d = estimate_delay(&uwb, &vo, 2.0).expect("a delay");
        assert!(d.uwb_delay_s.abs() < 0.05, "{d:?}");
        assert!(d.vo_top_speed_mm_s < 1000.0, "{d:?}");
        assert_eq!(warnings(&mut delay_check(), &f), []);
    }
}
