//! The VO frame in the world: a 2D similarity fitted to time-matched UWB and VO (SPEC
//! §7.3, `vo_frame = "estimate"`), and the same fit to the VO reflected, for a mirror.

use super::{interp, Held, Track};
use crate::types::{p2, UwbSample, VoSample, P2};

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
pub(super) fn frame_of(u: Track, v: Track, span_s: f64, with_scale: bool) -> Option<Transform> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::align::tests::*;
    use crate::types::{p2, UwbSample, VoSample, P2};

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
