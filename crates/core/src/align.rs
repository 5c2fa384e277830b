//! Aligning real logs before fusion: the delay between the sensors' clocks (cross-
//! correlation of their speed profiles, SPEC §2 `delay_s = "auto"`) and the VO frame in the
//! world (a 2D rigid transform, optionally with scale, fitted to time-matched UWB and VO:
//! `vo_frame = "estimate"`). Both look at whole logs, so they belong to replay; the stream
//! anchors VO sessions online instead (SPEC §7.3). [`FrameCheck`] runs the same fit online,
//! over the first seconds of any run, to warn about a VO whose frame is rotated.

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
}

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
    Some(if dt <= 0.0 {
        ps[b]
    } else {
        ps[a] + (ps[b] - ps[a]) * ((t - ts[a]) / dt)
    })
}

/// Speed (mm/s) on a grid from `t0` with step `GRID_S`: positions averaged over
/// `SMOOTH_S`, then central differences over the same span.
fn speed_profile(ts: &[f64], ps: &[P2], t0: f64, n: usize) -> Vec<Option<f64>> {
    let half = (SMOOTH_S / GRID_S / 2.0).round() as isize;
    let raw: Vec<Option<P2>> = (0..n)
        .map(|k| interp(ts, ps, t0 + k as f64 * GRID_S))
        .collect();
    let smooth: Vec<Option<P2>> = (0..n as isize)
        .map(|k| {
            let (mut s, mut c) = (P2::zeros(), 0.0);
            for j in (k - half).max(0)..=(k + half).min(n as isize - 1) {
                if let Some(p) = raw[j as usize] {
                    s += p;
                    c += 1.0;
                }
            }
            (c > 0.0).then(|| s / c)
        })
        .collect();
    // Differences over the smoothing span itself: the noise of a fix averages out in both.
    let h = half.max(1) as usize;
    (0..n)
        .map(|k| {
            match (
                k.checked_sub(h).and_then(|a| smooth[a]),
                smooth.get(k + h).copied().flatten(),
            ) {
                (Some(a), Some(b)) => Some((b - a).norm() / (2.0 * h as f64 * GRID_S)),
                _ => None,
            }
        })
        .collect()
}

/// Estimates how late the UWB is relative to the VO, within ±`max_lag_s`, by maximising the
/// normalised cross-correlation of the two speed profiles (speed is frame-free, so it
/// needs no frame alignment). `None` when the logs do not overlap enough or the flight has
/// too little speed variation to tell.
pub fn estimate_delay(uwb: &[UwbSample], vo: &[VoSample], max_lag_s: f64) -> Option<Delay> {
    let (tu, pu): (Vec<f64>, Vec<P2>) = uwb.iter().map(|s| (s.t_s, s.p_world_mm)).unzip();
    let (tv, pv): (Vec<f64>, Vec<P2>) = vo.iter().map(|s| (s.t_s, s.p_vo_mm)).unzip();
    let (t0, t1) = (
        tu.first()?.min(*tv.first()?) - max_lag_s,
        tu.last()?.max(*tv.last()?) + max_lag_s,
    );
    let n = ((t1 - t0) / GRID_S).ceil() as usize + 1;
    if n > 2_000_000 {
        return None;
    }
    let su = speed_profile(&tu, &pu, t0, n);
    let sv = speed_profile(&tv, &pv, t0, n);
    let max_k = (max_lag_s / GRID_S).round() as isize;
    let corr = |k: isize| -> Option<f64> {
        // uwb(t) ≈ vo(t − d): compare su[i] with sv[i − k].
        let pairs: Vec<(f64, f64)> = (0..n as isize)
            .filter_map(|i| {
                let j = i - k;
                (j >= 0 && (j as usize) < n).then_some(())?;
                Some((su[i as usize]?, sv[j as usize]?))
            })
            .collect();
        if pairs.len() < 40 {
            return None;
        }
        let m = pairs.len() as f64;
        let (ma, mb) = (
            pairs.iter().map(|p| p.0).sum::<f64>() / m,
            pairs.iter().map(|p| p.1).sum::<f64>() / m,
        );
        let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
        for (a, b) in pairs {
            sab += (a - ma) * (b - mb);
            saa += (a - ma).powi(2);
            sbb += (b - mb).powi(2);
        }
        (saa > 1e-9 && sbb > 1e-9).then(|| sab / (saa * sbb).sqrt())
    };
    let scores: Vec<(isize, f64)> = (-max_k..=max_k)
        .filter_map(|k| corr(k).map(|c| (k, c)))
        .collect();
    let &(kb, cb) = scores.iter().max_by(|a, b| a.1.total_cmp(&b.1))?;
    if cb < 0.3 {
        return None;
    }
    // Parabolic refinement around the peak.
    let at = |k: isize| scores.iter().find(|s| s.0 == k).map(|s| s.1);
    let frac = match (at(kb - 1), at(kb + 1)) {
        (Some(l), Some(r)) if (l - 2.0 * cb + r).abs() > 1e-12 => {
            (0.5 * (l - r) / (l - 2.0 * cb + r)).clamp(-0.5, 0.5)
        }
        _ => 0.0,
    };
    Some(Delay {
        uwb_delay_s: (kb as f64 + frac) * GRID_S,
        correlation: cb,
    })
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
}

impl Transform {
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
    let (tv, pv): (Vec<f64>, Vec<P2>) = vo.iter().map(|s| (s.t_s, s.p_vo_mm)).unzip();
    let start = uwb.first()?.t_s.max(*tv.first()?);
    let pairs: Vec<(P2, P2)> = uwb
        .iter()
        .filter(|u| u.t_s >= start && u.t_s <= start + span_s)
        .filter_map(|u| interp(&tv, &pv, u.t_s).map(|v| (v, u.p_world_mm)))
        .collect();
    if pairs.len() < 10 {
        return None;
    }
    let n = pairs.len() as f64;
    let (mv, mw) = pairs
        .iter()
        .fold((P2::zeros(), P2::zeros()), |(a, b), (v, w)| (a + v, b + w));
    let (mv, mw) = (mv / n, mw / n);
    let (mut sxx, mut sxy, mut var_v) = (0.0, 0.0, 0.0);
    for (v, w) in &pairs {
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
    };
    let rms = (pairs
        .iter()
        .map(|(v, w)| (tr.apply(*v) - w).norm_squared())
        .sum::<f64>()
        / n)
        .sqrt();
    Some(Transform { rms_mm: rms, ..tr })
}

/// The check of a VO log taken to be in the world frame (SPEC §7.3 `vo_frame = "world"`,
/// the default for a log without a `reset` column).
///
/// The correction vectors of SPEC §7.2 only shift the VO. A VO in a frame of its own,
/// rotated (a T265 starts along the drone's heading), is then never put right: wherever
/// the rotation moves it more than β from the UWB the output is the filtered UWB, and
/// every stop is "corrected" again. SPEC is silent on this; the check leaves the method
/// as it is and warns, once: over the first `span_s` seconds of data (`frame_fit_s`, the
/// window of `vo_frame = "estimate"`) it fits the rigid transform [`estimate_frame`]
/// would apply, and warns when its rotation moves the VO track, at the track's RMS
/// distance from its centroid, by β or more. Holds at most `span_s` seconds of samples
/// (and no more than [`FrameCheck::MAX_SAMPLES`]).
#[derive(Clone, Debug)]
pub struct FrameCheck {
    span_s: f64,
    beta_mm: f64,
    t0: Option<f64>,
    t_last: f64,
    uwb: Vec<UwbSample>,
    vo: Vec<VoSample>,
    done: bool,
}

impl FrameCheck {
    /// Samples held before the check is made early.
    pub const MAX_SAMPLES: usize = 400_000;

    /// A check over the first `span_s` seconds, against the tolerance `beta_mm`.
    pub fn new(span_s: f64, beta_mm: f64) -> Self {
        Self {
            span_s,
            beta_mm,
            t0: None,
            t_last: f64::NEG_INFINITY,
            uwb: Vec::new(),
            vo: Vec::new(),
            done: false,
        }
    }

    /// Takes an accepted sample (delays applied); returns the warning when the window
    /// closes on a rotated VO.
    pub fn push(&mut self, s: &Sample) -> Option<String> {
        if self.done {
            return None;
        }
        let t0 = *self.t0.get_or_insert(s.t_s());
        if s.t_s() - t0 > self.span_s || self.uwb.len() + self.vo.len() >= Self::MAX_SAMPLES {
            return self.finish();
        }
        self.t_last = s.t_s();
        match s {
            Sample::Uwb(u) => self.uwb.push(*u),
            Sample::Vo(v) => self.vo.push(*v),
        }
        None
    }

    /// Whether the check has been made.
    pub fn done(&self) -> bool {
        self.done
    }

    /// Makes the check now if it has not been made (the end of the data); the warning,
    /// if any. Later calls return `None`.
    pub fn finish(&mut self) -> Option<String> {
        if std::mem::replace(&mut self.done, true) {
            return None;
        }
        let (uwb, vo) = (std::mem::take(&mut self.uwb), std::mem::take(&mut self.vo));
        let f = estimate_frame(&uwb, &vo, self.span_s, false)?;
        let span = (self.t_last - self.t0.unwrap_or(self.t_last)).min(self.span_s);
        let moved = f.theta_rad.abs() * f.spread_mm;
        (moved >= self.beta_mm).then(|| {
            format!(
                "the VO frame looks rotated by {:.1}° from the UWB's (a rigid fit to {} UWB \
                 fixes over the first {:.0} s, {:.0} mm RMS residual), which moves the VO \
                 track by about {:.0} mm; the VO is taken to be in the world frame \
                 (vo_frame = \"world\"), where a rotation is never corrected: set \
                 correction.vo_frame = \"estimate\", or give the VO log a reset column \
                 (SPEC §7.3)",
                f.theta_rad.to_degrees(),
                f.n,
                span,
                f.rms_mm,
                moved
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track(t: f64) -> P2 {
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

    /// The angle (°) a frame warning names.
    fn angle(msg: &str) -> f64 {
        let rest = msg.split("rotated by ").nth(1).expect("an angle");
        rest.split('°')
            .next()
            .and_then(|a| a.parse().ok())
            .expect("a number")
    }

    fn warnings(check: &mut FrameCheck, flight: &[Sample]) -> Vec<(f64, String)> {
        let mut w: Vec<_> = flight
            .iter()
            .filter_map(|s| check.push(s).map(|m| (s.t_s(), m)))
            .collect();
        w.extend(check.finish().map(|m| (f64::INFINITY, m)));
        w
    }

    #[test]
    fn a_rotated_vo_is_warned_about_once_when_the_window_closes() {
        let rot = 10f64.to_radians();
        let (s, c) = rot.sin_cos();
        let flight = square_flight(40.0, |p| p2(c * p.x - s * p.y, s * p.x + c * p.y));
        let w = warnings(&mut FrameCheck::new(30.0, 30.0), &flight);
        assert_eq!(w.len(), 1, "{w:?}");
        let (t, msg) = &w[0];
        assert!((30.0..30.1).contains(t), "warned at {t} s");
        // world_from_vo undoes the rotation: −10°.
        assert!((angle(msg) + 10.0).abs() < 1.0, "{msg}");
        assert!(msg.contains("first 30 s"), "{msg}");
        assert!(msg.contains("vo_frame = \"estimate\""), "{msg}");
    }

    #[test]
    fn an_aligned_vo_is_not_warned_about_even_shifted_or_scaled() {
        // A shift is what the correction vectors put right, and a scale is what the
        // paper's VO gets wrong: neither is a rotation.
        let flight = square_flight(40.0, |p| p * 0.85 + p2(120.0, -60.0));
        assert_eq!(warnings(&mut FrameCheck::new(30.0, 30.0), &flight), []);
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
            let w = warnings(&mut FrameCheck::new(30.0, 30.0), &flight);
            if deg.abs() >= 8.0 {
                proptest::prop_assert_eq!(w.len(), 1);
                let off = crate::ekf::wrap_angle((angle(&w[0].1) + deg).to_radians());
                proptest::prop_assert!(off.abs() < 1.5f64.to_radians(), "{:?}", w);
            } else if deg.abs() <= 1.0 {
                proptest::prop_assert!(w.is_empty(), "{:?}", w);
            }
        }
    }

    #[test]
    fn a_log_shorter_than_the_window_is_checked_at_its_end() {
        let flight = square_flight(12.0, |p| p2(-p.y, p.x));
        let w = warnings(&mut FrameCheck::new(30.0, 30.0), &flight);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].0.is_infinite(), "{w:?}");
        assert!((angle(&w[0].1) + 90.0).abs() < 1.0, "{w:?}");
        assert!(w[0].1.contains("first 12 s"), "{w:?}");
        // Too little data for a fit: nothing to say.
        let w = warnings(&mut FrameCheck::new(30.0, 30.0), &flight[..5]);
        assert_eq!(w, []);
    }
}
