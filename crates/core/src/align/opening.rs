//! [`OpeningCheck`]: the delay and frame estimates run online over the first seconds of
//! any run, to warn about a VO whose frame is rotated or mirrored and about a UWB delay
//! left uncorrected.

use super::delay::{delay_of, millis, plus_minus, Delay, STILL_MM_S};
use super::frame::{frame_of, Transform};
use super::Held;
use crate::config::VoAxes;
use crate::types::Sample;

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
///   transform [`estimate_frame`](super::estimate_frame) would apply, and warns when its
///   rotation moves the VO track, at the track's RMS distance from its centroid, by β or
///   more.
/// - **The UWB delay** ([`OpeningCheck::delay`]), for a fixed `time.uwb_delay_s` (0 by
///   default), over the first `time.delay_check_s` seconds (twice as many, and so on,
///   while they hold too little motion to correlate). Real UWB lags the VO by
///   0.05–0.5 s (SPEC §2), and a lag taken for simultaneity puts the two sensors apart by
///   the lag times the speed along every segment, which β reads as a divergence. The check
///   estimates the delay left in the samples it is given (delays applied) as `delay_s =
///   "auto"` would ([`estimate_delay`](super::estimate_delay)), and warns when it is
///   [`DELAY_WARN_S`](super::DELAY_WARN_S) or more and
///   [`DELAY_WARN_Z`](super::DELAY_WARN_Z) of its standard errors, at a correlation of
///   [`DELAY_WARN_CORRELATION`](super::DELAY_WARN_CORRELATION) or more, and puts β/2 or
///   more between the sensors at the VO's top speed, naming the setting that would remove
///   it.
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
mod tests {
    use super::*;
    use crate::align::estimate_delay;
    use crate::align::tests::*;
    use crate::types::{p2, UwbSample, VoSample, P2};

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
