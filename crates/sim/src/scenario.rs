//! The scenario: everything about a facility and a flight, as one TOML file (SPEC §11).
//! The defaults are the paper's laboratory testbed.

use serde::{Deserialize, Serialize};

/// The two cases of the paper's experiments (SPEC §11).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "lowercase")]
pub enum Case {
    /// The VO keeps its references.
    Best,
    /// The VO loses them near surface X (severe loss around the 6th stop).
    Worst,
}

impl Case {
    /// Both cases.
    pub const ALL: [Case; 2] = [Case::Best, Case::Worst];

    /// The name used on the command line and in tables.
    pub fn name(self) -> &'static str {
        match self {
            Case::Best => "best",
            Case::Worst => "worst",
        }
    }

    /// Parses a name.
    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == s)
    }
}

/// A rectangle `[x0, x1] × [y0, y1]` in mm.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rect {
    /// Minimum x (mm).
    pub x0: f64,
    /// Minimum y (mm).
    pub y0: f64,
    /// Maximum x (mm).
    pub x1: f64,
    /// Maximum y (mm).
    pub y1: f64,
}

impl Rect {
    /// Whether `(x, y)` lies inside.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        (self.x0..=self.x1).contains(&x) && (self.y0..=self.y1).contains(&y)
    }
}

/// A reinforced-concrete column: ranges whose line of sight passes within `radius_mm` of
/// its centre get a positive NLOS bias up to `bias_mm`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Column {
    /// Centre x (mm).
    pub x: f64,
    /// Centre y (mm).
    pub y: f64,
    /// Radius of influence (mm).
    pub radius_mm: f64,
    /// Bias when the line of sight passes through the centre (mm).
    pub bias_mm: f64,
}

/// The flight (SPEC §11).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FlightModel {
    /// Stopping points in flight order (mm).
    pub stops: Vec<[f64; 2]>,
    /// Return to the first stop at the end.
    pub closed: bool,
    /// Cruise speed (mm/s).
    pub cruise_mm_s: f64,
    /// Acceleration and deceleration (mm/s²).
    pub accel_mm_s2: f64,
    /// Hover time at each stop (s).
    pub hover_s: f64,
    /// Random variation of each hover (± s).
    pub hover_jitter_s: f64,
    /// Amplitude of the hover wobble (mm).
    pub wobble_mm: f64,
    /// Hover after the return to the start (s).
    pub final_hover_s: f64,
    /// Tag height (mm); the LIDAR holds it.
    pub tag_z_mm: f64,
}

impl Default for FlightModel {
    fn default() -> Self {
        Self {
            stops: vec![
                [1000.0, 0.0],
                [1500.0, 0.0],
                [2000.0, 0.0],
                [2500.0, 500.0],
                [3000.0, 1000.0],
                [3000.0, 1500.0],
                [3000.0, 2000.0],
                [2500.0, 2500.0],
                [2000.0, 3000.0],
                [1500.0, 3000.0],
                [1000.0, 3000.0],
                [500.0, 2500.0],
                [0.0, 2000.0],
                [0.0, 1500.0],
                [0.0, 1000.0],
                [500.0, 500.0],
            ],
            closed: true,
            cruise_mm_s: 400.0,
            accel_mm_s2: 400.0,
            hover_s: 5.0,
            hover_jitter_s: 0.5,
            wobble_mm: 2.0,
            final_hover_s: 2.0,
            tag_z_mm: 1000.0,
        }
    }
}

/// The UWB system at range level (SPEC §11).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UwbModel {
    /// Anchors `[x, y, z]` (mm), B1..B4.
    pub anchors: Vec<[f64; 3]>,
    /// Fix rate (Hz).
    pub rate_hz: f64,
    /// Timing jitter (± s, uniform).
    pub jitter_s: f64,
    /// Probability that a fix is lost.
    pub dropout: f64,
    /// Gaussian range noise (mm).
    pub range_sd_mm: f64,
    /// Concrete columns (NLOS bias).
    pub columns: Vec<Column>,
    /// The metal workstations: a multipath zig-zag on the ranges while the tag is inside.
    pub multipath_zone: Option<Rect>,
    /// Zig-zag amplitude (mm).
    pub multipath_mm: f64,
    /// Zig-zag wavelength along the path (mm).
    pub multipath_wavelength_mm: f64,
    /// How many stops per flight see one anchor become intermittent.
    pub anchor_loss_stops: usize,
    /// Probability that the unreliable anchor's range is corrupted at a fix.
    pub anchor_loss_prob: f64,
    /// Mean positive error of a corrupted range (mm, exponential).
    pub anchor_loss_mean_mm: f64,
}

impl Default for UwbModel {
    fn default() -> Self {
        Self {
            anchors: vec![
                [3000.0, 0.0, 1000.0],
                [3000.0, 3000.0, 1000.0],
                [0.0, 3000.0, 1000.0],
                [0.0, 0.0, 1000.0],
            ],
            rate_hz: 27.0,
            jitter_s: 0.003,
            dropout: 0.03,
            range_sd_mm: 82.0,
            columns: vec![
                Column {
                    x: 1800.0,
                    y: -400.0,
                    radius_mm: 300.0,
                    bias_mm: 200.0,
                },
                Column {
                    x: 3400.0,
                    y: 2300.0,
                    radius_mm: 300.0,
                    bias_mm: 200.0,
                },
            ],
            multipath_zone: Some(Rect {
                x0: -400.0,
                y0: 950.0,
                x1: 400.0,
                y1: 2050.0,
            }),
            multipath_mm: 150.0,
            multipath_wavelength_mm: 250.0,
            anchor_loss_stops: 2,
            anchor_loss_prob: 0.25,
            anchor_loss_mean_mm: 250.0,
        }
    }
}

/// The visual odometer (SPEC §11).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VoModel {
    /// Output rate (Hz).
    pub rate_hz: f64,
    /// White position noise (mm).
    pub noise_mm: f64,
    /// Random-walk drift (mm/√s per axis).
    pub drift_mm_sqrt_s: f64,
    /// Where the cameras face the featureless surface X (worst case).
    pub loss_zone: Rect,
    /// Displacement scale inside the zone in the worst case: drawn per trial in this range.
    pub loss_scale: [f64; 2],
    /// Displacement scale elsewhere, and everywhere in the best case.
    pub scale: f64,
    /// Output gap of a reboot (s).
    pub reboot_gap_s: f64,
}

impl Default for VoModel {
    fn default() -> Self {
        Self {
            rate_hz: 200.0,
            noise_mm: 1.0,
            drift_mm_sqrt_s: 1.2,
            loss_zone: Rect {
                x0: 2700.0,
                y0: 900.0,
                x1: 3300.0,
                y1: 2100.0,
            },
            loss_scale: [0.82, 0.92],
            scale: 1.0,
            reboot_gap_s: 1.0,
        }
    }
}

/// A whole scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// The flight.
    pub flight: FlightModel,
    /// The UWB system.
    pub uwb: UwbModel,
    /// The visual odometer.
    pub vo: VoModel,
}

impl Scenario {
    /// Parses and validates a scenario file.
    pub fn from_toml(origin: &str, text: &str) -> Result<Self, String> {
        let s: Scenario = toml::from_str(text).map_err(|e| {
            let (line, col) = e.span().map_or((0, 0), |sp| {
                let before = &text[..sp.start.min(text.len())];
                (
                    before.matches('\n').count() + 1,
                    before.len() - before.rfind('\n').map_or(0, |p| p + 1) + 1,
                )
            });
            format!("{origin}:{line}:{col}: {}", e.message().replace('\n', " "))
        })?;
        s.validate().map_err(|m| {
            // Messages start with the key at fault: point at its value when the file sets it.
            let (line, col) = m
                .split_whitespace()
                .next()
                .map_or((0, 0), |key| scfuse_core::config::locate_key(text, key));
            format!("{origin}:{line}:{col}: {m}")
        })?;
        Ok(s)
    }

    /// The scenario as TOML: arrays inline, as `scfuse config --defaults` writes them,
    /// but an array of points (the stops, the anchors) one point to a line.
    pub fn to_toml(&self) -> String {
        // Plain numbers, arrays and tables: cannot fail.
        let text = toml::to_string(self).unwrap_or_default();
        let mut out = String::with_capacity(text.len() + 256);
        for line in text.lines() {
            match line
                .split_once(" = [[")
                .and_then(|(key, rest)| Some((key, rest.strip_suffix("]]")?)))
            {
                // Numbers only, so "], [" only ever parts two points.
                Some((key, points)) => {
                    out += &format!("{key} = [\n");
                    for p in points.split("], [") {
                        out += &format!("    [{p}],\n");
                    }
                    out += "]\n";
                }
                None => {
                    out += line;
                    out.push('\n');
                }
            }
        }
        out
    }

    /// Checks the constraints the simulator relies on.
    pub fn validate(&self) -> Result<(), String> {
        let f = &self.flight;
        if f.stops.len() < 2 {
            return Err("flight.stops needs at least two stopping points".into());
        }
        let pos = |n: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{n} must be positive, got {v}"))
            }
        };
        let nonneg = |n: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(format!("{n} must be non-negative, got {v}"))
            }
        };
        pos("flight.cruise_mm_s", f.cruise_mm_s)?;
        pos("flight.accel_mm_s2", f.accel_mm_s2)?;
        nonneg("flight.hover_s", f.hover_s)?;
        nonneg("flight.hover_jitter_s", f.hover_jitter_s)?;
        if f.hover_jitter_s > f.hover_s {
            return Err("flight.hover_jitter_s must not exceed flight.hover_s".into());
        }
        nonneg("flight.wobble_mm", f.wobble_mm)?;
        nonneg("flight.final_hover_s", f.final_hover_s)?;
        let u = &self.uwb;
        if u.anchors.len() < 3 {
            return Err("uwb.anchors needs at least three anchors".into());
        }
        pos("uwb.rate_hz", u.rate_hz)?;
        nonneg("uwb.jitter_s", u.jitter_s)?;
        if u.jitter_s * u.rate_hz >= 0.5 {
            return Err("uwb.jitter_s must be below half a fix period".into());
        }
        if !(0.0..1.0).contains(&u.dropout) {
            return Err("uwb.dropout must be in [0, 1)".into());
        }
        nonneg("uwb.range_sd_mm", u.range_sd_mm)?;
        pos("uwb.multipath_wavelength_mm", u.multipath_wavelength_mm)?;
        if !(0.0..=1.0).contains(&u.anchor_loss_prob) {
            return Err("uwb.anchor_loss_prob must be in [0, 1]".into());
        }
        pos("uwb.anchor_loss_mean_mm", u.anchor_loss_mean_mm)?;
        let v = &self.vo;
        pos("vo.rate_hz", v.rate_hz)?;
        nonneg("vo.noise_mm", v.noise_mm)?;
        nonneg("vo.drift_mm_sqrt_s", v.drift_mm_sqrt_s)?;
        pos("vo.scale", v.scale)?;
        if !(v.loss_scale[0] > 0.0 && v.loss_scale[0] <= v.loss_scale[1]) {
            return Err("vo.loss_scale must be [low, high] with 0 < low <= high".into());
        }
        nonneg("vo.reboot_gap_s", v.reboot_gap_s)?;
        Ok(())
    }
}
