//! One typed configuration for every parameter (SPEC §4–§8, §13), with the paper's values
//! as defaults. Loaded from TOML with unknown keys rejected and validated once, so the hot
//! path only ever sees valid values.

use serde::{Deserialize, Serialize};

use crate::error::Error;

/// The paper's process noise Q as printed (Results section), in state order (SPEC §4).
pub const PAPER_Q: [f64; 6] = [0.0625, 0.0625, 1.44e-4, 9e-6, 9e-4, 0.25];
/// The paper's measurement noise R as printed (Results section), in state order (SPEC §4).
pub const PAPER_R: [f64; 6] = [25.0, 25.0, 0.01, 0.01, 0.01, 0.09];

/// The fusion method to run (SPEC §8).
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, Default, PartialOrd, Ord,
)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Visual odometry alone.
    Vo,
    /// Raw UWB positions.
    Uwb,
    /// The CTRA EKF on UWB only (the paper's PCTRA).
    CtraUwb,
    /// CTRA EKF on the average of both sensors (the paper's "CTRA Kalman fusion").
    FusionAvg,
    /// One CTRA EKF updated by both sensors (the paper's "Direct CTRA Kalman fusion").
    FusionDirect,
    /// The paper's method: components A, B and C.
    #[default]
    SelfCorrective,
    /// The paper's future work: fusion while the sensors agree, self-corrective otherwise.
    Hybrid,
}

impl Method {
    /// Every method, in the order tables list them.
    pub const ALL: [Method; 7] = [
        Method::SelfCorrective,
        Method::Hybrid,
        Method::FusionAvg,
        Method::FusionDirect,
        Method::Vo,
        Method::Uwb,
        Method::CtraUwb,
    ];

    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Method::Vo => "vo",
            Method::Uwb => "uwb",
            Method::CtraUwb => "ctra-uwb",
            Method::FusionAvg => "fusion-avg",
            Method::FusionDirect => "fusion-direct",
            Method::SelfCorrective => "self-corrective",
            Method::Hybrid => "hybrid",
        }
    }

    /// Parses a command-line name.
    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == s)
    }

    /// Whether the method runs the stop detector (component B) and so reports stops.
    pub fn has_detector(self) -> bool {
        matches!(self, Method::SelfCorrective | Method::Hybrid)
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The motion model of component A (SPEC §4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum MotionModel {
    /// Exact CTRA: acceleration enters the position.
    #[default]
    Ctra,
    /// Eq. (1) as printed: acceleration does not enter the position.
    Paper,
}

/// The course ψ a filter starts with when §5 has not measured one (SPEC §4 initialisation).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum InitCourse {
    /// SPEC §4: ψ = 0, the world's x axis, with P0's variance.
    #[default]
    Zero,
    /// Beyond SPEC: no course until §5 measures one, so that the filter's first fixes do
    /// not depend on the facility's axes ([`crate::ekf::Ctra::course_unknown`]).
    Unknown,
}

/// How the printed Q and R entries map onto the state (SPEC §4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum NoiseOrder {
    /// In the declared state order (x, y, v, ψ, ω, a).
    #[default]
    Paper,
    /// The notebook's order: the 3rd and 4th printed entries swapped.
    Notebook,
}

/// How ω is measured from positions (SPEC §5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum OmegaMeas {
    /// ω measured as 0: the drone flies straight segments.
    #[default]
    Zero,
    /// The slope of the unwrapped course over the window.
    Slope,
}

/// The position variance sent over MAVLink while the filtered UWB is the active source
/// (`mavlink.uwb_var`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum UwbVar {
    /// The EKF's P (SPEC §13). With SPEC §4's R (25 mm² on x and y) it claims a few
    /// millimetres for a UWB whose fixes scatter by tens.
    #[default]
    P,
    /// Beyond SPEC: P times how much larger the filter's x–y innovations run than P and R
    /// predict ([`crate::filter::Consistency`]), never less than P, plus the filter's lag;
    /// for `fusion-avg` and `hybrid`, whose filter takes the mean of the two sensors, also
    /// the VO's share of that mean, which no innovation shows.
    Consistent,
}

/// The position variance sent over MAVLink while the VO is the active source
/// (`mavlink.vo_var`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum VoVar {
    /// `mavlink.vo_var_m2` as configured (SPEC §13).
    #[default]
    Configured,
    /// Beyond SPEC, for self-corrective and `hybrid`: once a correction, a session's
    /// anchoring or a frame fit has placed the VO from the UWB, the variance of the stop
    /// estimates the corrections move the VO to, measured on the flight at the hovers
    /// ([`crate::noise_floor::NoiseFloor::mean_var`]), never less than `vo_var_m2`; before,
    /// `vo_var_m2`. After a correction the VO carries the error of the UWB that corrected
    /// it.
    Consistent,
}

/// What `stream` does with a sensor whose clock steps back by more than `ekf.gap_s`
/// (beyond SPEC; `time.clock_step`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ClockStep {
    /// SPEC §2: a backwards step is a data error; the sensor's records are dropped until
    /// their times pass the one before the step.
    #[default]
    Drop,
    /// The sensor's later records are moved onto the stream's clock: by the other
    /// sensor's latest time, at a VO record that starts a new session (`reset`) or at the
    /// second record in a row of a clock that went back behind both sensors
    /// (`stream::ClockRebase`).
    Rebase,
}

/// When the mutual error sets the divergence flag (SPEC §7.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Divergence {
    /// e ≥ β at any VO sample.
    #[default]
    Any,
    /// e ≥ β continuously for `persist_s`.
    Persist,
}

/// The frame of the VO log (SPEC §7.3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum VoFrame {
    /// `world` unless the VO log has a `reset` column, then `session`.
    #[default]
    Auto,
    /// The VO is already in the plan frame; a reboot only changes w.
    World,
    /// Each VO session has its own frame, anchored at a stop.
    Session,
    /// Fit world_from_vo (2D rigid, optionally with scale) to time-matched UWB and VO over
    /// the first `frame_fit_s` seconds (replay only).
    Estimate,
}

/// Beyond SPEC: which axis of the VO log each world axis is, with its sign
/// (`correction.vo_axes`): `["x", "y"]` (the default) takes the log as it is, `["y", "x"]`
/// swaps its columns (a VO in NED, x north and y east, against a UWB in ENU), `["x", "-y"]`
/// negates its y, `["-y", "x"]` turns it by a quarter turn. SPEC §3 takes the VO's axes
/// as the world's (or a session's, §7.3, which a rotation reaches but no reflection does);
/// a mirrored VO is told apart by `align::Transform::looks_mirrored`. Each VO sample's
/// position and `yaw_rad` are mapped before anything reads them, its `platform_yaw_rad`
/// (world frame, §7.3) is not.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "Vec<String>", into = "Vec<String>")]
pub struct VoAxes {
    /// For world x and world y: the VO axis it is (0: x, 1: y) and whether negated (four
    /// bytes: the configuration is copied into every method).
    axes: [(u8, bool); 2],
}

impl Default for VoAxes {
    fn default() -> Self {
        Self {
            axes: [(0, false), (1, false)],
        }
    }
}

impl VoAxes {
    /// Whether it takes the log as it is.
    pub fn is_identity(&self) -> bool {
        *self == Self::default()
    }

    /// Whether it is a reflection (one axis negated or the two swapped, not both).
    pub fn mirrors(&self) -> bool {
        let [(a, na), (_, nb)] = self.axes;
        (a == 1) != (na != nb)
    }

    /// The reflection `R(θ)·diag(1, −1)` (y negated, then turned by θ) at the quarter turn
    /// nearest `theta_rad`: the axes of a VO whose reflection fits the UWB at a rotation
    /// of `theta_rad` ([`crate::align::Transform::mirrored_theta_rad`]).
    pub fn reflection_near(theta_rad: f64) -> Self {
        let quarter = (theta_rad / std::f64::consts::FRAC_PI_2).round();
        // R(kπ/2)·diag(1, −1): world x = c·x + s·y, world y = s·x − c·y.
        let axes = match quarter.rem_euclid(4.0) as u8 {
            0 => [(0, false), (1, true)],
            1 => [(1, false), (0, false)],
            2 => [(0, true), (1, false)],
            _ => [(1, true), (0, true)],
        };
        Self { axes }
    }

    /// `self` applied after `first`: the axes of a log that `first` maps, then `self`.
    pub fn after(&self, first: &VoAxes) -> Self {
        let axes = self.axes.map(|(j, neg)| {
            let (i, neg_first) = first.axes[usize::from(j)];
            (i, neg != neg_first)
        });
        Self { axes }
    }

    /// The axes that map the world's back to the log's.
    pub fn inverse(&self) -> Self {
        let mut axes = [(0, false); 2];
        for (i, &(j, neg)) in (0u8..).zip(&self.axes) {
            axes[usize::from(j)] = (i, neg);
        }
        Self { axes }
    }

    /// A VO position in the world's axes.
    pub fn apply(&self, p: crate::types::P2) -> crate::types::P2 {
        let pick = |(i, neg): (u8, bool)| {
            let v = p[usize::from(i)];
            if neg {
                -v
            } else {
                v
            }
        };
        crate::types::p2(pick(self.axes[0]), pick(self.axes[1]))
    }

    /// A VO yaw (rad, counter-clockwise from its x) in the world's axes: the heading's unit
    /// vector mapped as a position (the yaw itself, bit for bit, for the identity).
    pub fn yaw(&self, yaw_rad: f64) -> f64 {
        if self.is_identity() {
            return yaw_rad;
        }
        let (s, c) = yaw_rad.sin_cos();
        let h = self.apply(crate::types::p2(c, s));
        h.y.atan2(h.x)
    }

    /// A VO sample in the world's axes (its `platform_yaw_rad` is the world's already).
    pub fn sample(&self, v: &crate::types::VoSample) -> crate::types::VoSample {
        crate::types::VoSample {
            p_vo_mm: self.apply(v.p_vo_mm),
            yaw_rad: v.yaw_rad.map(|y| self.yaw(y)),
            ..*v
        }
    }
}

impl TryFrom<Vec<String>> for VoAxes {
    type Error = String;

    fn try_from(names: Vec<String>) -> Result<Self, String> {
        let axis = |name: &str| match name.trim() {
            "x" | "+x" => Some((0, false)),
            "-x" => Some((0, true)),
            "y" | "+y" => Some((1, false)),
            "-y" => Some((1, true)),
            _ => None,
        };
        if let [Some(a), Some(b)] = names.iter().map(|n| axis(n)).collect::<Vec<_>>()[..] {
            if a.0 != b.0 {
                return Ok(Self { axes: [a, b] });
            }
        }
        Err(format!(
            r#"correction.vo_axes must name the VO axis of world x and of world y, each "x", "y", "-x" or "-y", one of each (["x", "y"] takes the log as it is, ["y", "x"] swaps its columns), got {names:?}"#
        ))
    }
}

/// As the configuration writes it: `["y", "x"]`.
impl std::fmt::Display for VoAxes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [a, b] = self.axes.map(axis_name);
        write!(f, "[\"{a}\", \"{b}\"]")
    }
}

/// The name of a VO axis, with its sign: `"x"`, `"-y"`.
fn axis_name((i, neg): (u8, bool)) -> String {
    format!(
        "{}{}",
        if neg { "-" } else { "" },
        ["x", "y"][usize::from(i)]
    )
}

impl From<VoAxes> for Vec<String> {
    fn from(a: VoAxes) -> Self {
        a.axes.map(axis_name).into()
    }
}

/// `"auto"` in the configuration.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Auto {
    /// Estimate it from the data.
    Auto,
}

/// A delay (s): a number, or `"auto"` to estimate it (SPEC §2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum DelaySetting {
    /// A fixed delay (s).
    Fixed(f64),
    /// Estimated by cross-correlating the sensors' speed profiles.
    Auto(Auto),
}

impl Default for DelaySetting {
    fn default() -> Self {
        DelaySetting::Fixed(0.0)
    }
}

/// Time handling (SPEC §2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimeConfig {
    /// Delay (s) subtracted from UWB timestamps, or `"auto"`: estimated over the whole log
    /// in replay, and in `stream` over its first `delay_check_s` seconds (doubled while
    /// they hold too little motion, or the estimate is too loose), then taken on (beyond SPEC;
    /// [`crate::stream::StreamEngine`]).
    pub uwb_delay_s: DelaySetting,
    /// Delay (s) subtracted from VO timestamps.
    pub vo_delay_s: f64,
    /// Largest delay (s) `"auto"` looks for, either way (also covers a clock offset).
    pub max_delay_s: f64,
    /// Beyond SPEC: with a fixed `uwb_delay_s`, the seconds at the start of the data over
    /// which the delay left in the logs is estimated, with a `warning` when it matters
    /// (`align::OpeningCheck`; doubled while they hold too little motion to correlate); 0
    /// checks nothing. The output is unchanged either way.
    pub delay_check_s: f64,
    /// Beyond SPEC: the §6 VO speed window and the §7.1 staleness limits widen to a
    /// sensor's own sampling interval when it is sparser than SPEC's rates (below ~7.5 Hz
    /// VO the speed is otherwise never defined, and below 10 Hz VO or 5 Hz UWB the
    /// staleness flickers between samples), and a §5 fit of UWB waits until its fixes
    /// span 1.5 nominal steps (above 54 Hz) and, once its window has been filling for W,
    /// for 5 of them (below 8 Hz a window never holds more than 4): `derive::FitLimits`.
    /// At SPEC's rates nothing changes; `false` keeps SPEC's fixed windows at every rate.
    pub rate_adaptive: bool,
    /// Beyond SPEC, `stream` only: how far (s of the records' own time) a record may come
    /// behind a later-stamped record of the other sensor (two sensors forwarded by two
    /// processes or links). Records are held that much longer so that they are still
    /// merged in the order of their (corrected) times, as replay merges them; the
    /// estimates come that much later. 0 fuses each record as it comes (with no delays
    /// set); replay is unaffected.
    pub arrival_jitter_s: f64,
    /// Beyond SPEC, `stream` only: a record stamped more than this (s) ahead of every
    /// record before it, and the first record, wait for the next record, and are dropped
    /// as glitches, counted and warned about, if that one is more than this (or than
    /// `arrival_jitter_s`) earlier (records come in stamp order, so a true record cannot
    /// be followed by a much earlier one). Otherwise the sensors resumed after a pause and
    /// it goes on first. Without this (0, SPEC §2), one record stamped far ahead makes
    /// every later record of its sensor a backwards step, skipped for the rest of the
    /// stream.
    pub glitch_ahead_s: f64,
    /// Beyond SPEC, `stream` only: `"drop"` (SPEC §2) drops a sensor's records after its
    /// clock stepped back by more than `ekf.gap_s` until their times pass the step, which
    /// for a device clock that restarted is the rest of the flight; `"rebase"` moves them
    /// onto the stream's clock instead ([`ClockStep`]). Replay keeps SPEC's data error.
    pub clock_step: ClockStep,
}

impl Default for TimeConfig {
    fn default() -> Self {
        Self {
            uwb_delay_s: DelaySetting::Fixed(0.0),
            vo_delay_s: 0.0,
            max_delay_s: 2.0,
            delay_check_s: 60.0,
            rate_adaptive: true,
            arrival_jitter_s: 0.0,
            glitch_ahead_s: 0.0,
            clock_step: ClockStep::Drop,
        }
    }
}

impl TimeConfig {
    /// The fixed UWB delay (0 while `"auto"` has not been resolved).
    pub fn uwb_delay(&self) -> f64 {
        match self.uwb_delay_s {
            DelaySetting::Fixed(d) => d,
            DelaySetting::Auto(_) => 0.0,
        }
    }
}

/// Component A: the CTRA EKF (SPEC §4).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EkfConfig {
    /// Motion model.
    pub model: MotionModel,
    /// Reading of the printed Q and R.
    pub noise_order: NoiseOrder,
    /// 1, or 1000 for the reading "rates in m/s, m/s²".
    pub rate_scale: f64,
    /// Process noise per nominal step `t0_s`, as printed (mm, rad, s).
    pub q: [f64; 6],
    /// Measurement noise, as printed (mm, rad, s).
    pub r: [f64; 6],
    /// Initial covariance diagonal entry.
    pub p0: f64,
    /// Nominal Pozyx step (s) that Q refers to.
    pub t0_s: f64,
    /// A UWB gap longer than this (s) re-initialises the filter.
    pub gap_s: f64,
    /// Beyond SPEC: a position farther from the spatial median of the 5 positions before it than
    /// `gate_k` times that distance's median over the last `gate_window_s` (and farther
    /// than `detector.alpha_mm`) is a gross fix (a multipath spike, a logger glitch): it
    /// updates neither the filter nor the §5 window, and is reported as a `warning` event
    /// (`filter::Gate`). 0 (SPEC's) keeps every fix.
    pub gate_k: f64,
    /// `gate_k`: the window (s) of the median distance.
    pub gate_window_s: f64,
    /// Beyond SPEC: a UWB fix that repeats the position of the fix before it exactly
    /// (a row written twice, or a fix read again by a logger polling faster than the UWB
    /// updates) is skipped before every method, and counted (`whole::Repeats`). SPEC's
    /// (false) filters it as a new fix, and warns when there are many.
    pub skip_repeats: bool,
    /// Beyond SPEC: a UWB fix at exactly (0, 0), where some loggers write a fix that
    /// failed, is skipped before every method, and counted (`whole::ZeroFixes`). SPEC's
    /// (false) filters it, and warns from three.
    pub skip_zero_fixes: bool,
    /// The course a filter starts with, at the first fix or after a gap, when §5 has not
    /// measured one: SPEC's ψ = 0 (`"zero"`), or beyond SPEC none (`"unknown"`), which
    /// leaves the start independent of the facility's axes.
    pub init_course: InitCourse,
}

impl Default for EkfConfig {
    fn default() -> Self {
        Self {
            model: MotionModel::Ctra,
            noise_order: NoiseOrder::Paper,
            rate_scale: 1.0,
            q: PAPER_Q,
            r: PAPER_R,
            p0: 1000.0,
            t0_s: 1.0 / 27.0,
            gap_s: 1.0,
            gate_k: 0.0,
            gate_window_s: 1.0,
            skip_repeats: false,
            skip_zero_fixes: false,
            init_course: InitCourse::Zero,
        }
    }
}

/// Deriving (x, y, v, ψ, ω, a) from positions (SPEC §5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DeriveConfig {
    /// Least-squares window W (s).
    pub window_s: f64,
    /// Speed floor of the static test (mm/s).
    pub v_min_mm_s: f64,
    /// Sigma multiplier of the static test.
    pub k_sig: f64,
    /// How ω is measured.
    pub omega_meas: OmegaMeas,
    /// Clip of the measured ω (rad/s).
    pub omega_clip_rad_s: f64,
    /// Clip of the measured a (mm/s²).
    pub a_clip_mm_s2: f64,
}

impl Default for DeriveConfig {
    fn default() -> Self {
        Self {
            window_s: 0.5,
            v_min_mm_s: 30.0,
            k_sig: 3.0,
            omega_meas: OmegaMeas::Zero,
            omega_clip_rad_s: 1.0,
            a_clip_mm_s2: 2000.0,
        }
    }
}

/// Component B: Algorithm 1 (SPEC §6).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DetectorConfig {
    /// Activation distance γ (mm).
    pub gamma_mm: f64,
    /// Maximum intra-cluster distance α (mm).
    pub alpha_mm: f64,
    /// Neighbour count above which a point joins the candidates C.
    pub k1: u32,
    /// Neighbour count that ends the instance.
    pub k2: u32,
    /// Cap on |L|; reaching it ends the instance as K2 would.
    pub max_points: usize,
    /// VO speed (mm/s) below which the drone hovers.
    pub hover_speed_mm_s: f64,
    /// VO speed (mm/s) above which a hovering drone has departed.
    pub depart_speed_mm_s: f64,
    /// Span (s) of the VO speed window.
    pub vo_speed_window_s: f64,
    /// Minimum span (s) of VO samples for the speed to be defined.
    pub vo_speed_min_span_s: f64,
    /// The instance ends after this long (s) with no estimate within γ.
    pub absent_s: f64,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        Self {
            gamma_mm: 100.0,
            alpha_mm: 10.0,
            k1: 100,
            k2: 500,
            max_points: 20_000,
            hover_speed_mm_s: 30.0,
            depart_speed_mm_s: 80.0,
            vo_speed_window_s: 0.2,
            vo_speed_min_span_s: 0.15,
            absent_s: 0.3,
        }
    }
}

/// Component C: correction and output selection (SPEC §7), and the fusion baselines (§8).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CorrectionConfig {
    /// Mutual error threshold β (mm).
    pub beta_mm: f64,
    /// When the divergence flag is set.
    pub divergence: Divergence,
    /// Duration (s) for `divergence = "persist"`.
    pub persist_s: f64,
    /// Frame of the VO log.
    pub vo_frame: VoFrame,
    /// Beyond SPEC: the VO log's axes as the world's ([`VoAxes`]; `["x", "y"]`, SPEC's,
    /// by default).
    pub vo_axes: VoAxes,
    /// VO older than this (s) is stale.
    pub vo_stale_s: f64,
    /// UWB older than this (s) is stale: no divergence decisions.
    pub uwb_stale_s: f64,
    /// Beyond SPEC: after this long (s) without UWB, output the VO even if the last
    /// selection was the UWB. SPEC §7.1 keeps the last selection however long the
    /// silence, which holds a frozen y_u while the drone flies on; 0 (the default) is
    /// SPEC's behaviour.
    pub uwb_lost_vo_after_s: f64,
    /// Beyond SPEC: do not restart the UWB filter at s'_i (SPEC §7.2) when fresh UWB puts
    /// it farther than γ from s'_i. An instance that ends late (the next stop reached
    /// while a frozen VO still "hovers" at this one) would otherwise put the filter back at
    /// a stop the drone left seconds ago. Off (false) is SPEC's behaviour.
    pub restart_near_only: bool,
    /// Travel (mm) of a new VO session before its rotation is estimated.
    pub theta_min_travel_mm: f64,
    /// Maximum age (s) of the VO sample averaged by `fusion-avg`.
    pub fusion_vo_max_age_s: f64,
    /// Cap on the VO samples one instance keeps for y_o,i.
    pub max_instance_vo: usize,
    /// `vo_frame = "estimate"`: seconds of overlap the fit uses; in world mode, also the
    /// window of the check for a rotated VO frame (`align::OpeningCheck`).
    pub frame_fit_s: f64,
    /// `vo_frame = "estimate"`: also fit a scale.
    pub frame_fit_scale: bool,
    /// Beyond SPEC: while the VO hovers, anchor it on the raw UWB fixes of the hover
    /// averaged so far (`methods::HoverAnchor`), instead of choosing between y_o and a
    /// single filtered fix (SPEC §7.1). Off (false) is SPEC's behaviour.
    pub hover_anchor: bool,
    /// `hover_anchor`: raw UWB fixes a hover needs before their mean anchors the VO (2 to
    /// 4096, the fixes a hover keeps).
    pub hover_anchor_min_fixes: u32,
    /// `hover_anchor`: the VO is output unmoved while the hover's mean UWB offset is
    /// within this many of its standard errors of zero.
    pub hover_anchor_k: f64,
    /// `hover_anchor`: a fix farther from the hover's median offset than this many times
    /// the fixes' median distance from it (and farther than `detector.alpha_mm`) is left
    /// out of the mean; 0 keeps every fix.
    pub hover_anchor_reject_k: f64,
    /// `hover_anchor`: a hover lasts while the VO stays within this distance (mm) of where
    /// it began, whatever its speed, so that a drone wobbling faster than
    /// `detector.hover_speed_mm_s` keeps one hover; 0 ends it at the first VO sample that
    /// does not hover (SPEC §6's speed test at every sample).
    pub hover_anchor_radius_mm: f64,
    /// `hover_anchor`: before a hover has `hover_anchor_min_fixes` fixes, output the VO
    /// unmoved while the mean offset of the hover's fixes so far is within
    /// `hover_anchor_k` standard errors of zero, the standard error from the noise of
    /// one fix pooled over the flight's earlier hovers (SPEC §7.1's selection otherwise,
    /// and always before a first hover has ended); false waits for `min_fixes`.
    pub hover_anchor_early: bool,
    /// `hover_anchor`: judge a hover's mean offset against the shape of the UWB's noise
    /// pooled over the flight's earlier hovers (a Mahalanobis distance), so that a UWB
    /// noisier along one axis than along the other (the anchors' geometry: `scfuse
    /// inspect` says so) is held to each axis's own standard error; false (the default)
    /// takes the noise as the same along both, which is exact for a UWB as noisy along
    /// both and, before a first hover has ended, the rule either way.
    pub hover_anchor_per_axis: bool,
    /// Beyond SPEC: at the end of a stop instance whose hover the anchor has measured
    /// (`methods::HoverAnchor`, with the `hover_anchor_*` settings above, whether or not
    /// `hover_anchor` sets the output), correct the VO by the hover's mean UWB offset when
    /// it is at least β and more than `hover_anchor_k` standard errors from zero, instead
    /// of by s_i − y_o,i when the instance diverged (SPEC §7.2); SPEC's rule where the
    /// hover has too few fixes. Off (false) is SPEC's behaviour.
    pub hover_anchor_corrects: bool,
    /// Beyond SPEC: β is at least this many standard deviations of the filtered UWB's
    /// error at a hover, as the flight measures it (`noise_floor::NoiseFloor`: the
    /// scatter of y_u − y_o within the hovers, and that of the hover means across the
    /// planned segments, which the VO's scale loss does not reach), for the output
    /// selection, the divergence flag and the correction alike, from the tenth UWB fix
    /// of the first hover on. 0 (the default) keeps β fixed: SPEC §7.1.
    pub beta_noise_k: f64,
}

impl Default for CorrectionConfig {
    fn default() -> Self {
        Self {
            beta_mm: 30.0,
            divergence: Divergence::Any,
            persist_s: 0.5,
            vo_frame: VoFrame::Auto,
            vo_axes: VoAxes::default(),
            vo_stale_s: 0.1,
            uwb_stale_s: 0.2,
            uwb_lost_vo_after_s: 0.0,
            restart_near_only: false,
            theta_min_travel_mm: 150.0,
            fusion_vo_max_age_s: 0.1,
            max_instance_vo: 200_000,
            frame_fit_s: 30.0,
            frame_fit_scale: false,
            hover_anchor: false,
            hover_anchor_min_fixes: 10,
            hover_anchor_k: 2.0,
            hover_anchor_reject_k: 3.0,
            hover_anchor_radius_mm: 100.0,
            hover_anchor_early: true,
            hover_anchor_per_axis: false,
            hover_anchor_corrects: false,
            beta_noise_k: 0.0,
        }
    }
}

/// The fused position to the autopilot (SPEC §13 `scfuse stream --mavlink`). Pure data:
/// the MAVLink encoding lives in the binary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MavlinkConfig {
    /// Maximum VISION_POSITION_ESTIMATE rate, in data time (Hz).
    pub rate_hz: f64,
    /// Rotation (rad, counter-clockwise) from the world frame to ENU: 0 when world x is
    /// east and world y is north.
    pub world_to_enu_rad: f64,
    /// World position (mm) of the autopilot's local origin.
    pub origin_mm: [f64; 3],
    /// Position variance (m²) sent while the VO is the active source.
    pub vo_var_m2: f64,
    /// Position variance sent while the filtered UWB is the active source: the EKF's P
    /// (SPEC §13), or P made consistent with the filter's innovations, plus its lag
    /// (beyond SPEC; [`crate::filter::Consistency`]).
    pub uwb_var: UwbVar,
    /// Position variance sent while the VO is the active source: `vo_var_m2` (SPEC §13),
    /// or beyond SPEC the error of the stop estimates that correct it, never less.
    pub vo_var: VoVar,
    /// Variance of z (m²).
    pub z_var_m2: f64,
    /// Variance of roll, pitch and yaw (rad²).
    pub angle_var_rad2: f64,
    /// MAVLink system id of this component.
    pub system_id: u8,
    /// MAVLink component id (197: MAV_COMP_ID_VISUAL_INERTIAL_ODOMETRY).
    pub component_id: u8,
}

impl Default for MavlinkConfig {
    fn default() -> Self {
        Self {
            rate_hz: 30.0,
            world_to_enu_rad: 0.0,
            origin_mm: [0.0; 3],
            vo_var_m2: 1e-4,
            uwb_var: UwbVar::P,
            vo_var: VoVar::Configured,
            z_var_m2: 1e-4,
            angle_var_rad2: 0.01,
            system_id: 1,
            component_id: 197,
        }
    }
}

/// Every parameter of scfuse.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// The method `fuse` runs.
    pub method: Method,
    /// Time handling.
    pub time: TimeConfig,
    /// Component A.
    pub ekf: EkfConfig,
    /// Measurement derivation.
    pub derive: DeriveConfig,
    /// Component B.
    pub detector: DetectorConfig,
    /// Component C.
    pub correction: CorrectionConfig,
    /// Output to the autopilot.
    pub mavlink: MavlinkConfig,
}

/// Each line of the TOML [`Config::to_toml`] prints, with the `section.key` it sets (none
/// for a `[section]` header or another line).
fn printed_keys(text: &str) -> Vec<(&str, Option<String>)> {
    let mut section = String::new();
    text.lines()
        .map(|line| {
            if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
                section = format!("{name}.");
                (line, None)
            } else {
                let key = line.split_once(" = ").map(|(k, _)| format!("{section}{k}"));
                (line, key)
            }
        })
        .collect()
}

/// One comment per configuration key, `section.key`, for [`Config::to_toml_commented`]:
/// its meaning, unit, choices and SPEC section (a test holds the list to the keys).
pub const KEY_DOCS: &[(&str, &str)] = &[
    ("method", "method of `fuse` and `stream`: self-corrective (SPEC §4–§7), hybrid,\nfusion-avg, fusion-direct, vo, uwb or ctra-uwb (§8)"),
    ("time.uwb_delay_s", "s subtracted from the UWB's timestamps (SPEC §2; real UWB lags 0.05–0.5 s),\nor \"auto\": estimated from the logs"),
    ("time.vo_delay_s", "s subtracted from the VO's timestamps (SPEC §2)"),
    ("time.max_delay_s", "s: the largest delay (or clock offset) \"auto\" looks for, either way"),
    ("time.delay_check_s", "beyond SPEC: s at the start over which a delay left in the logs is\nestimated and warned about (the output is unchanged); 0 checks nothing"),
    ("time.rate_adaptive", "beyond SPEC: the VO speed window and the staleness limits widen on sparse\nsensors, and the §5 fit adapts to sparse or dense UWB; nothing changes at SPEC's rates"),
    ("time.arrival_jitter_s", "beyond SPEC, stream only: s a record may come behind a later-stamped\nrecord of the other sensor and still be merged in stamp order"),
    ("time.glitch_ahead_s", "beyond SPEC, stream only: s ahead of the stream past which a record waits\nfor the next, and is dropped as a glitch if that one is earlier; 0: SPEC §2"),
    ("time.clock_step", "stream only: \"drop\" (SPEC §2) or \"rebase\" (beyond SPEC: a sensor clock\nthat went back is moved onto the stream's clock)"),
    ("ekf.model", "\"ctra\" (SPEC §4), or \"paper\": eq. (1) as printed, no acceleration in the position"),
    ("ekf.noise_order", "how the printed Q and R map onto (x, y, v, ψ, ω, a): \"paper\" (SPEC §4) or\n\"notebook\" (3rd and 4th entries swapped)"),
    ("ekf.rate_scale", "1 (SPEC §4), or 1000: the reading \"rates in m/s, m/s²\" (v and a entries ×10⁶)"),
    ("ekf.q", "process noise of (x, y, v, ψ, ω, a) per nominal step t0_s, as the paper prints it\n(mm, rad, s; read in noise_order)"),
    ("ekf.r", "measurement noise of the six measurements §5 derives, as the paper prints it"),
    ("ekf.p0", "initial covariance: P0 = p0 · I"),
    ("ekf.t0_s", "s: the nominal Pozyx step Q refers to (1/27 s); Q is scaled by T/t0_s"),
    ("ekf.gap_s", "s: a UWB gap longer than this re-initialises the filter (SPEC §4)"),
    ("ekf.gate_k", "beyond SPEC: leave out of the filter a fix this many median distances from\nthe spatial median of the 5 before it (a gross fix), with a warning; 0 keeps every fix"),
    ("ekf.gate_window_s", "s: the window of gate_k's median distance"),
    ("ekf.skip_repeats", "beyond SPEC: skip, and count, a UWB fix that repeats the position of the fix\nbefore it exactly (a row written twice, a log resampled or polled faster than the\nUWB updates); false filters it again, as SPEC §4 does, with a warning when many do"),
    ("ekf.skip_zero_fixes", "beyond SPEC: skip, and count, a UWB fix at exactly (0, 0), where some loggers\nwrite a fix that failed; false filters it, as SPEC §4 does, with a warning from three"),
    ("ekf.init_course", "the course a filter starts with, at the first fix or after a gap, before §5\nmeasures one: \"zero\" (SPEC §4: ψ = 0, the world's x axis) or \"unknown\" (beyond SPEC: none,\nso that the first fixes are filtered alike whichever way the facility's axes point)"),
    ("derive.window_s", "s: the §5 least-squares window W"),
    ("derive.v_min_mm_s", "mm/s: the static test's speed floor (SPEC §5)"),
    ("derive.k_sig", "the static test: |v| ≤ max(v_min_mm_s, k_sig σ_v) is static (SPEC §5)"),
    ("derive.omega_meas", "how ω is measured: \"zero\" (SPEC §5: straight segments) or \"slope\""),
    ("derive.omega_clip_rad_s", "rad/s: clip of a measured ω"),
    ("derive.a_clip_mm_s2", "mm/s²: clip of a measured a"),
    ("detector.gamma_mm", "mm: γ, the distance from a stop within which Algorithm 1 gathers (SPEC §6)"),
    ("detector.alpha_mm", "mm: α, the neighbour distance of Algorithm 1"),
    ("detector.k1", "neighbour count from which a point is a candidate (C)"),
    ("detector.k2", "neighbour count that ends the instance"),
    ("detector.max_points", "cap on the points an instance keeps; reaching it ends it as K2 would"),
    ("detector.hover_speed_mm_s", "mm/s: VO speed below which the drone hovers (SPEC §6)"),
    ("detector.depart_speed_mm_s", "mm/s: VO speed above which a drone that hovered has departed"),
    ("detector.vo_speed_window_s", "s: the window of the VO speed"),
    ("detector.vo_speed_min_span_s", "s: the span of VO samples the speed needs"),
    ("detector.absent_s", "s without a filtered UWB or VO position within γ of the stop after which\nits instance ends (SPEC §6)"),
    ("correction.beta_mm", "mm: β, the mutual error past which the filtered UWB is output and the\nstop flagged as diverged (SPEC §7.1)"),
    ("correction.divergence", "when the divergence flag is set: \"any\" sample with e ≥ β, or \"persist\""),
    ("correction.persist_s", "s of e ≥ β that divergence = \"persist\" needs"),
    ("correction.vo_frame", "the VO log's frame (SPEC §7.3): \"auto\" (world, or session with a reset\ncolumn), \"world\", \"session\", or \"estimate\" (beyond SPEC: fitted to the UWB)"),
    ("correction.vo_axes", "beyond SPEC: the VO's axes as the world's, e.g. [\"y\", \"x\"] or [\"x\", \"-y\"]"),
    ("correction.vo_stale_s", "s after which the VO is stale (SPEC §7.1)"),
    ("correction.uwb_stale_s", "s after which the UWB is stale: no divergence decisions (SPEC §7.1)"),
    ("correction.uwb_lost_vo_after_s", "beyond SPEC: s without UWB after which the VO is output whatever the\nlast selection; 0: SPEC §7.1"),
    ("correction.restart_near_only", "beyond SPEC: no filter restart at a stop estimate fresh UWB puts\nfarther than γ away; false: SPEC §7.2"),
    ("correction.theta_min_travel_mm", "mm a new VO session travels before its rotation is estimated (§7.3)"),
    ("correction.fusion_vo_max_age_s", "s: the oldest VO sample fusion-avg averages (SPEC §8)"),
    ("correction.max_instance_vo", "cap on the VO samples one instance keeps"),
    ("correction.frame_fit_s", "s of overlap vo_frame = \"estimate\" fits over; also the window of the check\nfor a rotated VO frame"),
    ("correction.frame_fit_scale", "vo_frame = \"estimate\": also fit a scale"),
    ("correction.hover_anchor", "beyond SPEC: while the VO hovers, anchor it on the hover's mean raw UWB\noffset (README, \"Beyond the paper: hover anchoring\"); false: SPEC §7.1"),
    ("correction.hover_anchor_min_fixes", "hover_anchor: fixes a hover needs before its mean anchors the VO"),
    ("correction.hover_anchor_k", "hover_anchor: standard errors of the mean offset within which the VO is\noutput unmoved"),
    ("correction.hover_anchor_reject_k", "hover_anchor: median distances from the offsets' spatial median past which a fix\nis left out of the mean; 0 keeps every fix"),
    ("correction.hover_anchor_radius_mm", "hover_anchor: mm from where a hover began within which the VO stays in\nit, whatever its speed"),
    ("correction.hover_anchor_early", "hover_anchor: before min_fixes, use the noise of earlier hovers"),
    ("correction.hover_anchor_per_axis", "hover_anchor: hold the mean offset to the noise's shape along x and y, pooled\nover earlier hovers; false takes it as the same along both"),
    ("correction.hover_anchor_corrects", "beyond SPEC: correct the VO at a stop by the hover's mean offset\ninstead of SPEC §7.2's rule"),
    ("correction.beta_noise_k", "beyond SPEC: β is at least this many σ of the filtered UWB's error at the\nhovers, as the flight measures it (README, \"A UWB noisier than β\"); 0: SPEC §7.1"),
    ("mavlink.rate_hz", "Hz, in data time: the highest rate of VISION_POSITION_ESTIMATE messages (SPEC §13)"),
    ("mavlink.world_to_enu_rad", "rad, counter-clockwise, from the world frame to ENU (0: world x east)"),
    ("mavlink.origin_mm", "mm: the world position of the autopilot's local origin (x, y, z)"),
    ("mavlink.vo_var_m2", "m²: the position variance sent while the VO is the source"),
    ("mavlink.uwb_var", "the position variance sent while the filtered UWB is the source: \"p\", the\nEKF's P (SPEC §13), or \"consistent\" (beyond SPEC: P scaled to the filter's innovations,\nplus the lag they show, and for fusion-avg and hybrid the VO's share of their mean)"),
    ("mavlink.vo_var", "the position variance sent while the VO is the source: \"configured\",\nvo_var_m2 (SPEC §13), or \"consistent\" (beyond SPEC, self-corrective and hybrid: once the\nVO has been placed from the UWB, the scatter of the stop estimates that correct it,\nmeasured at the hovers, never less than vo_var_m2)"),
    ("mavlink.z_var_m2", "m²: the variance of z"),
    ("mavlink.angle_var_rad2", "rad²: the variance of roll, pitch and yaw"),
    ("mavlink.system_id", "MAVLink system id"),
    ("mavlink.component_id", "MAVLink component id (197: MAV_COMP_ID_VISUAL_INERTIAL_ODOMETRY)"),
];

impl Config {
    /// Parses TOML `text`, rejecting unknown keys, and validates it. `origin` names the
    /// source in errors.
    pub fn from_toml(origin: &str, text: &str) -> Result<Self, Error> {
        Self::from_toml_layers(&[(origin, text)])
    }

    /// Several TOML files, `(origin, text)` in order, each over those before it (beyond
    /// SPEC: a facility's file, then an example's such as `examples/robust.toml`): their
    /// tables merge key by key, and a key a later file sets replaces the earlier value
    /// (an array whole). Each file is read as [`Config::from_toml`] reads one, so an
    /// unknown key or a value of the wrong type is an error at its own file, line and
    /// column; the merged configuration is then validated, and an error points at the
    /// value in the last file that sets the key at fault (a key none sets, such as a
    /// default K2 below a K1 one file sets, is reported at that last file, line 0).
    pub fn from_toml_layers(layers: &[(&str, &str)]) -> Result<Self, Error> {
        let mut merged = toml::Table::new();
        for &(origin, text) in layers {
            let at = |e: toml::de::Error| {
                let (line, col) = e.span().map(|s| line_col(text, s.start)).unwrap_or((0, 0));
                Error::Config {
                    file: origin.to_string(),
                    line,
                    col,
                    msg: e.message().replace('\n', " "),
                }
            };
            // The file alone: its syntax, keys and types.
            toml::from_str::<Config>(text).map_err(at)?;
            merge_tables(&mut merged, toml::from_str(text).map_err(at)?);
        }
        let last = layers.last().map_or("", |l| l.0);
        // Each file is a valid configuration, so their union deserialises as one does.
        let cfg: Config = toml::Value::Table(merged)
            .try_into()
            .map_err(|e: toml::de::Error| Error::Config {
                file: last.to_string(),
                line: 0,
                col: 0,
                msg: e.message().replace('\n', " "),
            })?;
        cfg.validate().map_err(|msg| {
            // Messages start with the key at fault: point at its value in the last file
            // that sets it.
            let key = msg.split_whitespace().next().unwrap_or("");
            let (file, (line, col)) = layers
                .iter()
                .rev()
                .map(|&(origin, text)| (origin, locate_key(text, key)))
                .find(|(_, at)| at.0 > 0)
                .unwrap_or((last, (0, 0)));
            Error::Config {
                file: file.to_string(),
                line,
                col,
                msg,
            }
        })?;
        Ok(cfg)
    }

    /// The defaults as TOML, with every key (what `scfuse config --defaults` prints).
    pub fn defaults_toml() -> String {
        Config::default().to_toml_commented()
    }

    /// [`Config::to_toml`] with each key's meaning, unit and SPEC section as a comment
    /// above it ([`KEY_DOCS`]): what `scfuse config --defaults` and `--check` print, to
    /// edit into a facility's file. The comments change nothing when it is read back.
    pub fn to_toml_commented(&self) -> String {
        let mut out = String::from(
            "# scfuse configuration: every key with its value; the defaults are the paper's\n\
             # and SPEC's. A file needs only the keys it changes; unknown keys are errors.\n",
        );
        let mut after_header = false;
        for (line, key) in printed_keys(&self.to_toml()) {
            let header = line.starts_with('[') && line.ends_with(']');
            if let Some(full) = key {
                if let Some((_, doc)) = KEY_DOCS.iter().find(|(k, _)| *k == full) {
                    if !after_header {
                        out.push('\n');
                    }
                    for d in doc.lines() {
                        out.push_str("# ");
                        out.push_str(d);
                        out.push('\n');
                    }
                }
            }
            out.push_str(line);
            out.push('\n');
            after_header = header;
        }
        out
    }

    /// The configuration as TOML, with every key, arrays on one line (what `scfuse config
    /// --check` prints).
    pub fn to_toml(&self) -> String {
        // Serialising a plain struct of numbers, strings and arrays cannot fail.
        toml::to_string(self).unwrap_or_default()
    }

    /// Checks every constraint the algorithms rely on (SPEC §9).
    pub fn validate(&self) -> Result<(), String> {
        fn pos(name: &str, v: f64) -> Result<(), String> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{name} must be a positive finite number, got {v}"))
            }
        }
        fn nonneg(name: &str, v: f64) -> Result<(), String> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(format!(
                    "{name} must be a non-negative finite number, got {v}"
                ))
            }
        }
        let t = &self.time;
        pos("time.max_delay_s", t.max_delay_s)?;
        nonneg("time.delay_check_s", t.delay_check_s)?;
        nonneg("time.arrival_jitter_s", t.arrival_jitter_s)?;
        nonneg("time.glitch_ahead_s", t.glitch_ahead_s)?;
        for (n, v) in [
            ("time.uwb_delay_s", t.uwb_delay()),
            ("time.vo_delay_s", t.vo_delay_s),
        ] {
            if !v.is_finite() {
                return Err(format!("{n} must be finite, got {v}"));
            }
        }
        let e = &self.ekf;
        pos("ekf.rate_scale", e.rate_scale)?;
        pos("ekf.p0", e.p0)?;
        pos("ekf.t0_s", e.t0_s)?;
        pos("ekf.gap_s", e.gap_s)?;
        nonneg("ekf.gate_k", e.gate_k)?;
        pos("ekf.gate_window_s", e.gate_window_s)?;
        for (i, v) in e.q.iter().enumerate() {
            nonneg(&format!("ekf.q[{i}]"), *v)?;
        }
        for (i, v) in e.r.iter().enumerate() {
            pos(&format!("ekf.r[{i}]"), *v)?;
        }
        let d = &self.derive;
        pos("derive.window_s", d.window_s)?;
        nonneg("derive.v_min_mm_s", d.v_min_mm_s)?;
        nonneg("derive.k_sig", d.k_sig)?;
        pos("derive.omega_clip_rad_s", d.omega_clip_rad_s)?;
        pos("derive.a_clip_mm_s2", d.a_clip_mm_s2)?;
        let b = &self.detector;
        pos("detector.gamma_mm", b.gamma_mm)?;
        pos("detector.alpha_mm", b.alpha_mm)?;
        if b.k1 == 0 {
            return Err("detector.k1 must be at least 1".into());
        }
        if b.k2 < b.k1 {
            return Err(format!(
                "detector.k2 ({}) must not be below detector.k1 ({})",
                b.k2, b.k1
            ));
        }
        if b.max_points == 0 {
            return Err("detector.max_points must be at least 1".into());
        }
        pos("detector.hover_speed_mm_s", b.hover_speed_mm_s)?;
        pos("detector.depart_speed_mm_s", b.depart_speed_mm_s)?;
        if b.depart_speed_mm_s < b.hover_speed_mm_s {
            return Err(
                "detector.depart_speed_mm_s must not be below detector.hover_speed_mm_s".into(),
            );
        }
        pos("detector.vo_speed_window_s", b.vo_speed_window_s)?;
        pos("detector.vo_speed_min_span_s", b.vo_speed_min_span_s)?;
        if b.vo_speed_min_span_s > b.vo_speed_window_s {
            return Err(
                "detector.vo_speed_min_span_s must not exceed detector.vo_speed_window_s".into(),
            );
        }
        pos("detector.absent_s", b.absent_s)?;
        let c = &self.correction;
        pos("correction.beta_mm", c.beta_mm)?;
        pos("correction.persist_s", c.persist_s)?;
        pos("correction.hover_anchor_k", c.hover_anchor_k)?;
        nonneg("correction.hover_anchor_reject_k", c.hover_anchor_reject_k)?;
        nonneg("correction.beta_noise_k", c.beta_noise_k)?;
        nonneg(
            "correction.hover_anchor_radius_mm",
            c.hover_anchor_radius_mm,
        )?;
        if c.hover_anchor_min_fixes < 2 {
            return Err(format!(
                "correction.hover_anchor_min_fixes must be at least 2 (a standard error needs two fixes), got {}",
                c.hover_anchor_min_fixes
            ));
        }
        if c.hover_anchor_min_fixes as usize > crate::methods::HOVER_MAX_FIXES {
            return Err(format!(
                "correction.hover_anchor_min_fixes must be at most {} (the fixes a hover keeps), got {}",
                crate::methods::HOVER_MAX_FIXES,
                c.hover_anchor_min_fixes
            ));
        }
        pos("correction.vo_stale_s", c.vo_stale_s)?;
        pos("correction.uwb_stale_s", c.uwb_stale_s)?;
        if !(c.uwb_lost_vo_after_s.is_finite() && c.uwb_lost_vo_after_s >= 0.0) {
            return Err(format!(
                "correction.uwb_lost_vo_after_s must be 0 (off) or positive, got {}",
                c.uwb_lost_vo_after_s
            ));
        }
        pos("correction.theta_min_travel_mm", c.theta_min_travel_mm)?;
        pos("correction.fusion_vo_max_age_s", c.fusion_vo_max_age_s)?;
        pos("correction.frame_fit_s", c.frame_fit_s)?;
        if c.max_instance_vo == 0 {
            return Err("correction.max_instance_vo must be at least 1".into());
        }
        let m = &self.mavlink;
        pos("mavlink.rate_hz", m.rate_hz)?;
        if !m.world_to_enu_rad.is_finite() || !m.origin_mm.iter().all(|v| v.is_finite()) {
            return Err("mavlink.world_to_enu_rad and mavlink.origin_mm must be finite".into());
        }
        pos("mavlink.vo_var_m2", m.vo_var_m2)?;
        pos("mavlink.z_var_m2", m.z_var_m2)?;
        pos("mavlink.angle_var_rad2", m.angle_var_rad2)?;
        Ok(())
    }
}

/// Where TOML `text` sets `dotted` (`section.key`, or `section.key[i]` for an element),
/// as a 1-based line and the character column of its value; (0, 0) when the file leaves
/// it at its default. A plain line scan: `[section]` headers and `key = value` lines,
/// or `section.key = value` before the first header. The scenario files of `scfuse-sim`
/// locate their validation errors with it too.
pub fn locate_key(text: &str, dotted: &str) -> (usize, usize) {
    let dotted = dotted.split('[').next().unwrap_or(dotted);
    let Some((section, key)) = dotted.split_once('.') else {
        return (0, 0);
    };
    let mut current = String::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim_start();
        if let Some(h) = t.strip_prefix('[') {
            current = h.split(']').next().unwrap_or("").trim().to_string();
            continue;
        }
        let Some((k, rest)) = t.split_once('=') else {
            continue;
        };
        let k = k.trim();
        if (current == section && k == key) || (current.is_empty() && k == dotted) {
            let at = line.len() - rest.trim_start().len();
            return (i + 1, line[..at].chars().count() + 1);
        }
    }
    (0, 0)
}

/// Merges `over` into `base`: a table into a table key by key, any other value replacing
/// what was there ([`Config::from_toml_layers`]).
fn merge_tables(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge_tables(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// 1-based line and column of byte offset `pos` in `text`.
pub(crate) fn line_col(text: &str, pos: usize) -> (usize, usize) {
    let pos = pos.min(text.len());
    let before = &text.as_bytes()[..pos];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let col = pos
        - before
            .iter()
            .rposition(|&b| b == b'\n')
            .map_or(0, |p| p + 1)
        + 1;
    (line, col)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::p2;

    /// Every signed permutation of the two axes, by its names.
    fn all_axes() -> Vec<VoAxes> {
        let names = ["x", "-x", "y", "-y"];
        let mut out = Vec::new();
        for a in names {
            for b in names {
                if let Ok(axes) = VoAxes::try_from(vec![a.to_string(), b.to_string()]) {
                    out.push(axes);
                }
            }
        }
        out
    }

    /// The eight signed permutations read back from their names; their maps are exact,
    /// undone by their inverses, composed by `after`, and mirror when their determinant
    /// is −1; a yaw turns as the heading's vector does.
    #[test]
    fn vo_axes_are_the_signed_permutations_of_the_plane() {
        let all = all_axes();
        assert_eq!(all.len(), 8);
        let p = p2(1234.5678, -0.000321);
        for a in &all {
            let names: Vec<String> = (*a).into();
            assert_eq!(VoAxes::try_from(names.clone()).as_ref(), Ok(a));
            // Written as the configuration writes it.
            let line = format!("[correction]\nvo_axes = {a}\n");
            let cfg = Config::from_toml("c.toml", &line).expect("its own text");
            assert_eq!(&cfg.correction.vo_axes, a, "{line}");
            let (ex, ey) = (a.apply(p2(1.0, 0.0)), a.apply(p2(0.0, 1.0)));
            let det = ex.x * ey.y - ex.y * ey.x;
            assert_eq!(a.mirrors(), det < 0.0, "{names:?}");
            let q = a.apply(p);
            assert!(
                q.x.abs() == p.x.abs() || q.x.abs() == p.y.abs(),
                "{names:?}"
            );
            assert_eq!(a.inverse().apply(q), p, "{names:?}");
            for b in &all {
                assert_eq!(b.after(a).apply(p), b.apply(a.apply(p)));
            }
            for yaw in [0.3, -2.0, 3.0] {
                let h = a.apply(p2(f64::cos(yaw), f64::sin(yaw)));
                let turned = a.yaw(yaw);
                assert!((turned.cos() - h.x).abs() < 1e-12, "{names:?} {yaw}");
                assert!((turned.sin() - h.y).abs() < 1e-12, "{names:?} {yaw}");
            }
        }
        assert!(VoAxes::default().is_identity());
        assert_eq!(VoAxes::default().yaw(7.5), 7.5);
        assert_eq!(all.iter().filter(|a| a.mirrors()).count(), 4);
    }

    /// The reflection nearest a fit's rotation: y negated, then turned by the nearest
    /// quarter turn.
    #[test]
    fn the_reflection_near_a_rotation_is_the_quarter_turn_of_a_negated_y() {
        let p = p2(3.0, 5.0);
        for k in -4..8 {
            let quarter = f64::from(k) * std::f64::consts::FRAC_PI_2;
            for off in [-0.7, 0.0, 0.7] {
                let r = VoAxes::reflection_near(quarter + off);
                assert!(r.mirrors());
                let (s, c) = quarter.sin_cos();
                let want = p2(c * p.x + s * p.y, s * p.x - c * p.y);
                assert!((r.apply(p) - want).norm() < 1e-9, "{k} {off}");
            }
        }
    }

    #[test]
    fn vo_axes_that_are_not_one_of_each_are_refused_with_the_key() {
        for bad in [
            r#"vo_axes = ["x", "x"]"#,
            r#"vo_axes = ["y", "-y"]"#,
            r#"vo_axes = ["x", "z"]"#,
            r#"vo_axes = ["x"]"#,
            r#"vo_axes = ["x", "y", "x"]"#,
        ] {
            let e = Config::from_toml("c.toml", &format!("[correction]\n{bad}\n"))
                .expect_err(bad)
                .to_string();
            assert!(
                e.contains("c.toml:2:") && e.contains("correction.vo_axes"),
                "{e}"
            );
        }
        let cfg =
            Config::from_toml("c.toml", "[correction]\nvo_axes = [\"y\", \"x\"]\n").expect("swap");
        assert!(cfg.correction.vo_axes.mirrors());
        let back = Config::from_toml("again", &cfg.to_toml()).expect("round trip");
        assert_eq!(back, cfg);
    }

    #[test]
    fn defaults_round_trip_through_toml() {
        let text = Config::defaults_toml();
        let cfg = Config::from_toml("defaults", &text).expect("defaults parse");
        assert_eq!(cfg, Config::default());
        assert!(text.contains("alpha_mm = 10.0"), "{text}");
    }

    #[test]
    fn every_key_of_the_printed_configuration_has_its_comment_and_no_other() {
        let keys: Vec<String> = printed_keys(&Config::default().to_toml())
            .into_iter()
            .filter_map(|(_, k)| k)
            .collect();
        let documented: Vec<String> = KEY_DOCS.iter().map(|(k, _)| k.to_string()).collect();
        assert_eq!(
            keys, documented,
            "KEY_DOCS in the order the keys are printed"
        );
        for (k, doc) in KEY_DOCS {
            assert!(!doc.is_empty() && !doc.ends_with('\n'), "{k}: {doc:?}");
        }
        // Commented, the text reads back as what was printed, a changed value included;
        // each key's comment sits right above it.
        let mut cfg = Config::default();
        cfg.correction.beta_mm = 60.0;
        let text = cfg.to_toml_commented();
        assert_eq!(Config::from_toml("c.toml", &text).expect("commented"), cfg);
        assert!(
            text.contains("# mm: β, the mutual error past which the filtered UWB is output and the\n# stop flagged as diverged (SPEC §7.1)\nbeta_mm = 60.0\n"),
            "{text}"
        );
        assert_eq!(
            text.lines().filter(|l| l.starts_with('#')).count(),
            2 + KEY_DOCS
                .iter()
                .map(|(_, d)| d.lines().count())
                .sum::<usize>()
        );
    }

    /// Files in order, each over those before: tables merge key by key whatever way a
    /// file writes them (a section, dotted keys), a later value wins, and the result is the
    /// one file that says it all.
    #[test]
    fn layered_files_merge_key_by_key_the_later_winning() {
        let site =
            "[correction]\nbeta_mm = 45.0\nvo_frame = \"estimate\"\n[detector]\nalpha_mm = 15.0\n";
        let example = "correction.beta_mm = 60.0\ncorrection.hover_anchor = true\n[time]\nuwb_delay_s = \"auto\"\n";
        let layered =
            Config::from_toml_layers(&[("site.toml", site), ("ex.toml", example)]).expect("valid");
        let one = Config::from_toml(
            "all.toml",
            "[correction]\nbeta_mm = 60.0\nvo_frame = \"estimate\"\nhover_anchor = true\n\
             [detector]\nalpha_mm = 15.0\n[time]\nuwb_delay_s = \"auto\"\n",
        )
        .expect("valid");
        assert_eq!(layered, one);
        assert_ne!(layered, Config::from_toml("s", site).expect("valid"));
        // No file: the defaults.
        assert_eq!(
            Config::from_toml_layers(&[]).expect("valid"),
            Config::default()
        );
    }

    /// Each file's own errors are at its own line and column; the merged configuration's
    /// at the last file that sets the key at fault, and a constraint that only the merge
    /// breaks, or only the merge meets, is judged on the merge.
    #[test]
    fn layered_errors_name_the_file_that_holds_them() {
        let good = "[detector]\nalpha_mm = 10.0\n";
        let e = Config::from_toml_layers(&[("a.toml", good), ("b.toml", "[ekf]\n\nbogus = 1\n")])
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("b.toml:3:1:") && e.contains("bogus"), "{e}");
        let e = Config::from_toml_layers(&[
            ("a.toml", "[detector]\nalpha_mm = \"x\"\n"),
            ("b.toml", good),
        ])
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("a.toml:2:"), "{e}");
        // A K1 above the default K2 is an error alone and fine under a larger K2.
        let k1 = "[detector]\nk1 = 600\n";
        assert!(Config::from_toml("a.toml", k1).is_err());
        let both =
            Config::from_toml_layers(&[("a.toml", k1), ("b.toml", "[detector]\nk2 = 1000\n")])
                .expect("valid together");
        assert_eq!((both.detector.k1, both.detector.k2), (600, 1000));
        let e =
            Config::from_toml_layers(&[("a.toml", k1), ("b.toml", "# k2\n[detector]\nk2 = 550\n")])
                .unwrap_err()
                .to_string();
        assert!(
            e.starts_with("b.toml:3:6: detector.k2 (550) must not be below"),
            "{e}"
        );
        // A value the last file sets wrong is at its own line, even where an earlier sets it.
        let e = Config::from_toml_layers(&[
            ("a.toml", "[correction]\nbeta_mm = 30.0\n"),
            ("b.toml", "[correction]\nbeta_mm = 0.0\n"),
        ])
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("b.toml:2:11:"), "{e}");
    }

    #[test]
    fn unknown_keys_are_rejected_with_position() {
        let err =
            Config::from_toml("c.toml", "[detector]\nalpha_mm = 5.0\nbogus = 1\n").unwrap_err();
        let msg = err.to_string();
        assert!(msg.starts_with("c.toml:3:1:"), "{msg}");
        assert!(msg.contains("bogus"), "{msg}");
    }

    #[test]
    fn invalid_values_are_rejected() {
        // Each error points at the value that is wrong when the file sets it.
        for (text, what, at) in [
            ("[detector]\nalpha_mm = 0.0\n", "alpha_mm", "c.toml:2:12:"),
            ("[detector]\ngamma_mm = -1.0\n", "gamma_mm", "c.toml:2:12:"),
            ("[correction]\nbeta_mm = 0.0\n", "beta_mm", "c.toml:2:11:"),
            ("[detector]\nk1 = 600\n", "k2", "c.toml:0:0:"),
            (
                "# ekf\n[ekf]\n  rate_scale=0.0\n",
                "rate_scale",
                "c.toml:3:14:",
            ),
            (
                "[ekf]\nr = [25.0, 25.0, 0.01, 0.01, 0.0, 0.09]\n",
                "ekf.r[4]",
                "c.toml:2:5:",
            ),
            ("correction.persist_s = 0\n", "persist_s", "c.toml:1:24:"),
            (
                "[correction]\nhover_anchor = true\nhover_anchor_min_fixes = 1\n",
                "hover_anchor_min_fixes",
                "c.toml:3:26:",
            ),
            (
                "[correction]\nhover_anchor_min_fixes = 5000\n",
                "at most 4096",
                "c.toml:2:26:",
            ),
            (
                "[correction]\nbeta_noise_k = -3\n",
                "beta_noise_k",
                "c.toml:2:16:",
            ),
            (
                "[correction]\nhover_anchor_radius_mm = -5\n",
                "hover_anchor_radius_mm must be a non-negative",
                "c.toml:2:26:",
            ),
            (
                "[time]\narrival_jitter_s = -0.01\n",
                "arrival_jitter_s must be a non-negative",
                "c.toml:2:20:",
            ),
            (
                "[time]\nglitch_ahead_s = -1\n",
                "glitch_ahead_s must be a non-negative",
                "c.toml:2:18:",
            ),
        ] {
            let msg = Config::from_toml("c.toml", text).unwrap_err().to_string();
            assert!(msg.contains(what), "{text}: {msg}");
            assert!(msg.starts_with(at), "{text}: {msg}");
        }
    }

    proptest::proptest! {
        /// On any text, and on text that sets the key somewhere in it, a located key is a
        /// position inside the file, at a value after `=`; a key the text sets is found.
        #[test]
        fn located_keys_are_inside_the_file(
            before in "([\\[\\]a-z_.= \n#é\"]|[0-9]){0,60}",
            after in "([\\[\\]a-z_.= \n#é\"]|[0-9]){0,60}",
            section in "[a-z]{1,3}",
            name in "[a-z]{1,3}",
            form in 0u8..3,
        ) {
            let key = format!("{section}.{name}");
            let set = match form {
                0 => String::new(),
                1 => format!("\n[{section}]\n  {name} =  1.5\n"),
                _ => format!("\n{key}=1.5\n"),
            };
            let text = format!("{before}{set}{after}");
            let (line, col) = locate_key(&text, &key);
            if line > 0 {
                let l = text.lines().nth(line - 1).expect("the line");
                proptest::prop_assert!(col >= 1 && col <= l.chars().count() + 1);
                let head: String = l.chars().take(col - 1).collect();
                proptest::prop_assert!(head.contains('='), "{l:?} {col}");
            } else {
                proptest::prop_assert_eq!(col, 0);
                // Only a header before the setting (an unclosed table, say) can hide it.
                proptest::prop_assert!(form == 0 || before.contains('[') || (form == 2 && before.contains(']')), "{text:?}");
            }
        }
    }

    #[test]
    fn partial_files_keep_defaults() {
        let cfg =
            Config::from_toml("c", "method = \"vo\"\n[correction]\nbeta_mm = 60.0\n").expect("ok");
        assert_eq!(cfg.method, Method::Vo);
        assert_eq!(cfg.correction.beta_mm, 60.0);
        assert_eq!(cfg.detector, DetectorConfig::default());
    }
}
