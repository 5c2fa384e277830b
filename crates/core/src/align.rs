//! Aligning real logs before fusion: the delay between the sensors' clocks (cross-
//! correlation of their speed profiles, SPEC §2 `delay_s = "auto"`) and the VO frame in the
//! world (a 2D rigid transform, optionally with scale, fitted to time-matched UWB and VO:
//! `vo_frame = "estimate"`). Both look at whole logs, so they belong to replay; the stream
//! anchors VO sessions online instead (SPEC §7.3).

use crate::types::{p2, UwbSample, VoSample, P2};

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
}
