//! `scfuse inspect`: what a pair of logs holds, before they are fused (beyond SPEC §13;
//! [`scfuse_core::inspect`]). One line a finding on standard output, and a `warning:` line
//! for each thing the configuration does not expect, with what to do about it.

use std::fmt::Write;
use std::path::{Path, PathBuf};

use anyhow::Result;
use scfuse_core::config::{DelaySetting, VoFrame};
use scfuse_core::error::counted;
use scfuse_core::inspect::{inspect, Cadence, Inspection, Noise, SCALE_MIN_MM, SCALE_WINDOW_S};
use scfuse_core::types::quantile;
use scfuse_core::{align, Config, P2};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// UWB log (SPEC §3).
    #[arg(long)]
    uwb: PathBuf,
    /// VO log (SPEC §3); without it, the UWB alone.
    #[arg(long)]
    vo: Option<PathBuf>,
    /// Flight plan: how close the UWB comes to each stop.
    #[arg(long)]
    plan: Option<PathBuf>,
    /// Configuration file (the limits the logs are held to: staleness, gap, γ, β, delay).
    /// Repeat it to layer files, each over those before (a later file's keys win).
    #[arg(long)]
    config: Vec<PathBuf>,
    /// Print one JSON object (the findings as numbers, and the warnings) instead of lines.
    #[arg(long)]
    json: bool,
}

pub fn run(a: Args) -> Result<()> {
    let mut inputs = vec![("--uwb", a.uwb.as_path())];
    inputs.extend(a.vo.as_deref().map(|p| ("--vo", p)));
    inputs.extend(a.plan.as_deref().map(|p| ("--plan", p)));
    inputs.extend(a.config.iter().map(|p| ("--config", p.as_path())));
    crate::files::one_stdin(&inputs)?;
    // Validated as it is read (`Config::from_toml_layers`).
    let cfg = crate::files::config(&a.config)?;
    let uwb = crate::files::uwb_any_order(&a.uwb)?;
    let vo = match &a.vo {
        Some(p) => crate::files::vo_any_order(p)?,
        None => scfuse_core::io::VoLog {
            samples: Vec::new(),
            has_reset: false,
        },
    };
    let plan: Vec<_> = match &a.plan {
        Some(p) => crate::files::plan(p)?.iter().map(|s| s.p_mm).collect(),
        None => Vec::new(),
    };
    let found = inspect(&cfg, &uwb, &vo, &plan);
    let (lines, warnings) = report(&cfg, &found, &plan, &a);
    if a.json {
        outln!("{}", json(&cfg, &found, &warnings))?;
    } else {
        out!("{lines}")?;
        for w in warnings {
            outln!("warning: {w}")?;
        }
    }
    Ok(())
}

/// The longest step back of `c` that is a clock that went back (a device that restarted),
/// not a row out of turn: one the next row stays behind ([`Cadence::longest_back`]),
/// longer than the filter's gap limit `ekf.gap_s`. The times before and after it.
fn clock_went_back(cfg: &Config, c: &Cadence) -> Option<(f64, f64)> {
    c.longest_back.filter(|(a, b)| a - b > cfg.ekf.gap_s)
}

/// The findings as one JSON object: every number as found (null where there is none), and
/// the warnings' texts.
fn json(cfg: &Config, f: &Inspection, warnings: &[String]) -> serde_json::Value {
    use serde_json::json;
    let cadence = |c: &Cadence| {
        json!({
            "rows": c.n,
            "first_s": c.span_s.map(|s| s.0),
            "last_s": c.span_s.map(|s| s.1),
            "rate_hz": c.rate_hz(),
            "median_interval_s": c.median_dt_s,
            "p95_interval_s": c.p95_dt_s,
            "longest_interval_s": c.longest.map(|l| l.1),
            "longest_interval_at_s": c.longest.map(|l| l.0),
            "gaps": c.gaps,
            "repeated_times": c.repeated,
            "times_going_back": c.backwards,
            "clock_went_back_s": clock_went_back(cfg, c).map(|(a, b)| a - b),
        })
    };
    // A VoScale: how many ratios (`count` names them), their median and 10th and 90th
    // percentiles.
    let scale = |s: &scfuse_core::inspect::VoScale, count: &str| {
        json!({
            count: s.windows,
            "median": s.median,
            "p10": s.p10,
            "p90": s.p90,
        })
    };
    let v = &f.vo_summary;
    let [su, sv, sp] = f.whole.spreads_mm();
    json!({
        "uwb": cadence(&f.uwb),
        "uwb_filter_gaps": f.uwb_filter_gaps,
        "uwb_gross_fixes": f.uwb_gross.0,
        "uwb_zero_fixes": f.uwb_suspects.zeros.zeros,
        "uwb_spikes": f.uwb_suspects.spikes.spikes,
        "uwb_repeats": {
            "later": f.uwb_suspects.repeats.later,
            "same_time": f.uwb_suspects.repeats.same_time,
        },
        "uwb_sigma_mm": f.uwb_noise.as_ref().map(Noise::sigma_mm),
        "uwb_sigma_axes_mm": f.uwb_noise.map(|n| n.axes_mm),
        "vo_sigma_mm": f.vo_noise.as_ref().map(Noise::sigma_mm),
        "vo_sigma_axes_mm": f.vo_noise.map(|n| n.axes_mm),
        "vo": cadence(&f.vo),
        "vo_sessions": v.sessions,
        "vo_confidence": v.confidence,
        "vo_no_confidence": v.no_confidence,
        "vo_top_speed_mm_s": v.top_speed_mm_s,
        "vo_session_mode": f.session_mode,
        "vo_frame_fitted": frame_fitted(cfg),
        "overlap_s": f.overlap_s.map(|(a, b)| [a, b]),
        "delay": f.delay.map(|d| json!({
            "uwb_delay_s": d.uwb_delay_s,
            "correlation": d.correlation,
            "vo_top_speed_mm_s": d.vo_top_speed_mm_s,
            "standard_error_s": d.standard_error_s,
        })),
        "delay_along": f.delay_along.iter().map(|w| json!({
            "t0_s": w.t0_s,
            "t1_s": w.t1_s,
            "uwb_delay_s": w.delay.map(|d| d.uwb_delay_s),
            "standard_error_s": w.delay.and_then(|d| d.standard_error_s),
            "correlation": w.delay.map(|d| d.correlation),
        })).collect::<Vec<_>>(),
        "delay_moves": align::delay_moves(&f.delay_along, cfg.correction.beta_mm)
            .map(|[(a, _), (b, _)]| [a, b]),
        "vo_frame": f.frame.map(|t| json!({
            "theta_rad": t.theta_rad,
            "tx_mm": t.t_mm.x,
            "ty_mm": t.t_mm.y,
            "rms_mm": t.rms_mm,
            "mirrored_rms_mm": t.mirrored_rms_mm,
            "spread_mm": t.spread_mm,
            "fixes": t.n,
            "gross_fixes_left_out": t.left_out,
        })),
        "vo_scale": f.vo_scale.map(|s| scale(&s, "windows")),
        "stop_closest_uwb_mm": f.stops,
        "hovers": f.hovers.len(),
        "stop_nearest_hover_mm": f.stop_hovers,
        "spread_mm": { "uwb": su, "vo": sv, "plan": sp },
        "stops_reached": f.plan_order.reached,
        "stops_reached_in_order": f.plan_order.in_order,
        "vo_plan_scale": f.vo_plan_scale.map(|s| scale(&s, "hops")),
        "warnings": warnings,
    })
}

/// Whether `fuse` fits the VO frame to the UWB (`vo_frame = "estimate"`), so that a
/// rotation of it is put right.
fn frame_fitted(cfg: &Config) -> bool {
    cfg.correction.vo_frame == VoFrame::Estimate
}

fn ms(s: f64) -> String {
    format!("{:.1} ms", 1000.0 * s)
}

/// One sensor's timing: rows, span, rate, gaps, repeated and backward times.
fn timing(c: &Cadence, what: &str, gap_key: &str, gap_s: f64) -> String {
    let mut t = format!("{} {what}", c.n);
    if let Some((a, b)) = c.span_s {
        let _ = write!(t, ", {a:.3}–{b:.3} s");
    }
    if let (Some(hz), Some(m), Some(p)) = (c.rate_hz(), c.median_dt_s, c.p95_dt_s) {
        let _ = write!(
            t,
            "; {hz:.1} Hz (median interval {}, 95 % within {})",
            ms(m),
            ms(p)
        );
    }
    if let Some((at, len)) = c.longest {
        let _ = write!(t, "; longest interval {} at {at:.3} s", ms(len));
    }
    let _ = write!(
        t,
        "; {} over {gap_s} s ({gap_key}); {} repeated times; {} going back",
        c.gaps, c.repeated, c.backwards
    );
    t
}

/// What the counts of a kind of UWB fix end with when `option` makes `fuse` skip them.
fn skipped_by(skips: bool, option: &str) -> String {
    if skips {
        format!("; fuse skips them ({option})")
    } else {
        String::new()
    }
}

/// The findings as lines, and the warnings.
fn report(cfg: &Config, f: &Inspection, plan: &[P2], a: &Args) -> (String, Vec<String>) {
    let mut out = String::new();
    let mut warn = Vec::<String>::new();
    let c = &cfg.correction;
    // The limits a sparse sensor's interval is held to widen with `time.rate_adaptive`.
    let widened = if cfg.time.rate_adaptive {
        ", which time.rate_adaptive widens on a sparse sensor"
    } else {
        ""
    };
    let _ = writeln!(
        out,
        "uwb {}: {}; {} over {} s (ekf.gap_s: the filter restarts there)",
        a.uwb.display(),
        timing(
            &f.uwb,
            "fixes",
            &format!("correction.uwb_stale_s{widened}"),
            c.uwb_stale_s
        ),
        f.uwb_filter_gaps,
        cfg.ekf.gap_s
    );
    if let Some(n) = f.uwb_noise {
        let s = n.sigma_mm();
        // The filter's R on x (SPEC §4, as configured): a UWB that scatters well past it
        // leaves the filter's P claiming less than it errs by (README, "The covariance
        // sent").
        let r_mm = scfuse_core::ekf::Noise::from_config(&cfg.ekf).r[scfuse_core::ekf::IX].sqrt();
        // Past it as `stream --mavlink`'s innovations are when it says so: the variance
        // ratio COVARIANCE_RATIO_SAID, in standard deviations.
        let past = scfuse_core::stream::COVARIANCE_RATIO_SAID.sqrt();
        let against_r = if s > past * r_mm {
            format!(
                "; the filter's R takes {r_mm:.1} mm (ekf.r), so its P claims less than the filtered UWB errs by, and `stream --mavlink` sends that P unless mavlink.uwb_var = \"consistent\""
            )
        } else {
            String::new()
        };
        let _ = writeln!(
            out,
            "uwb noise: σ ≈ {s:.1} mm per axis (x {:.1}, y {:.1} mm; each fix against the median of its four neighbours){}{against_r}",
            n.axes_mm[0],
            n.axes_mm[1],
            apart(&n, true)
        );
    }
    let r = &f.uwb_suspects.repeats;
    if r.count() > 0 {
        let _ = writeln!(
            out,
            "uwb repeats: {} fixes repeat the position of the fix before them exactly ({} at a later time, {} at the same time){}",
            r.count(),
            r.later,
            r.same_time,
            skipped_by(r.skips(), "ekf.skip_repeats")
        );
    }
    let z = &f.uwb_suspects.zeros;
    if z.zeros > 0 {
        let _ = writeln!(
            out,
            "uwb fixes at exactly (0, 0): {}{}",
            z.zeros,
            skipped_by(z.skips(), "ekf.skip_zero_fixes")
        );
    }
    let s = &f.uwb_suspects.spikes;
    if s.spikes > 0 {
        let _ = writeln!(
            out,
            "uwb spikes: {} of {} fixes jumped away from the fix before them and back with the next, by up to {:.0} mm (more than {} times the typical step)",
            s.spikes,
            s.fixes,
            s.largest_mm,
            scfuse_core::whole::SPIKE_STEP_K
        );
    }
    warn.extend(f.uwb_suspects.pending().into_iter().flatten());
    let (gross, k) = f.uwb_gross;
    let _ = writeln!(
        out,
        "uwb gross fixes: {gross} farther from the spatial median of the {} fixes before them than {k} times that distance's median over ekf.gate_window_s{}",
        scfuse_core::filter::GATE_NEIGHBOURS,
        if cfg.ekf.gate_k > 0.0 {
            "; fuse leaves them out (ekf.gate_k)"
        } else {
            ""
        }
    );
    rate_warnings(cfg, f, &mut warn);
    if let Some(vo) = &a.vo {
        vo_lines(cfg, f, vo, widened, &mut out);
    }
    for (c, file) in [(&f.uwb, Some(&a.uwb)), (&f.vo, a.vo.as_ref())] {
        if let (true, Some(file)) = (c.backwards > 0, file) {
            let clock = clock_went_back(cfg, c)
                .map(|(a, b)| {
                    format!(
                        " (the longest step back, {:.3} s from {a:.6} to {b:.6} s, is longer than ekf.gap_s: a clock that went back, as a device's that restarted does; `scfuse stream` with time.clock_step = \"rebase\" follows such a clock live)",
                        a - b
                    )
                })
                .unwrap_or_default();
            warn.push(format!(
                "{}: {} {} a time before the row above{clock}; `fuse` refuses such a log (SPEC §9), and `scfuse import csv` keeps the longest run in order",
                file.display(),
                counted(c.backwards, "rows"),
                if c.backwards == 1 { "has" } else { "have" }
            ));
        }
    }
    if a.vo.is_some() {
        if let Some(n) = f.vo_noise {
            let _ = writeln!(
                out,
                "vo noise: σ ≈ {:.1} mm per axis (x {:.1}, y {:.1} mm; each pose against the median of its four neighbours){}",
                n.sigma_mm(),
                n.axes_mm[0],
                n.axes_mm[1],
                apart(&n, false)
            );
        }
        both_lines(cfg, f, &mut out, &mut warn);
    }
    if let Some(p) = &a.plan {
        stop_lines(cfg, f, p, &mut out, &mut warn);
        warn.extend(scfuse_core::detector::close_stops(
            plan,
            cfg.detector.gamma_mm,
        ));
    }
    (out, warn)
}

/// The §5 rate rules the UWB's rate falls under.
fn rate_warnings(cfg: &Config, f: &Inspection, warn: &mut Vec<String>) {
    let limits = scfuse_core::filter::uwb_fit_limits(cfg);
    let (sparse_hz, dense_hz) = limits.rates_hz(cfg.derive.window_s);
    let Some(hz) = f.uwb.rate_hz() else {
        return;
    };
    if let Some(s) = sparse_hz.filter(|&s| hz < s) {
        // Too sparse for a fit: SPEC's filter draws its course from the positions.
        let course = super::few_courses(cfg, true);
        warn.push(format!(
            "the UWB runs at {hz:.1} Hz, below {s:.0} Hz: a §5 window of {} s holds too few fixes for a fit, and the filter measures x, y only (time.rate_adaptive; README, \"Sparse UWB\"){course}",
            cfg.derive.window_s
        ));
    }
    if let Some(d) = dense_hz.filter(|&d| hz > d) {
        warn.push(format!(
            "the UWB runs at {hz:.1} Hz, above {d:.0} Hz: a §5 fit waits for its time span (time.rate_adaptive; README, \"Dense UWB\")"
        ));
    }
    // The fixes a filled window holds at a rate: those at t_n − kΔ ≥ t_n − W.
    let w = cfg.derive.window_s;
    let held = |hz: f64| (w * hz + 1e-9).floor() as usize + 1;
    let (n, nominal) = (held(hz), held(1.0 / cfg.ekf.t0_s));
    if (limits.steady_min..scfuse_core::derive::FEW_FIT).contains(&n) {
        warn.push(format!(
            "the UWB runs at {hz:.1} Hz: a §5 window of {w} s holds {n} fixes ({nominal} at the nominal {:.0} Hz of ekf.t0_s), and the filter takes the speed of a fit of so few as exact; score longer windows on recordings with truth (`scfuse tune --window-s {} --recording DIR`; README, \"The window of a sparse UWB's fits\")",
            1.0 / cfg.ekf.t0_s,
            super::tune::longer_windows(w)
        ));
    }
}

/// How far apart a noise's σ along x and along y are, when that is past
/// [`ANISOTROPY_SAID`] over enough offsets to tell; else nothing. For the UWB (`uwb`),
/// what that means for the filter too.
fn apart(n: &Noise, uwb: bool) -> String {
    let [x, y] = n.axes_mm;
    let (hi, lo, along, other) = if x >= y {
        (x, y, "x", "y")
    } else {
        (y, x, "y", "x")
    };
    if n.terms < ANISOTROPY_TERMS || hi <= ANISOTROPY_SAID * lo {
        return String::new();
    }
    let how = if lo > 0.0 {
        format!(
            "{:.1} times as noisy along {along} as along {other}",
            hi / lo
        )
    } else {
        format!("noisy along {along} only")
    };
    let filter = if uwb {
        ", as the anchors' geometry can make a UWB, where SPEC's R and the hover anchor's test take one variance for both (correction.hover_anchor_per_axis holds the anchor's to each axis: README, \"A UWB noisier along one axis\")"
    } else {
        ""
    };
    format!(": {how}{filter}")
}

/// How much noisier along one axis than along the other a sensor must be for `inspect`
/// to say so: past what a few hundred offsets of an isotropic noise scatter by.
const ANISOTROPY_SAID: f64 = 1.5;
/// The fewest offsets [`apart`] says the ratio on.
const ANISOTROPY_TERMS: usize = 100;

/// The VO's timing, sessions, confidence and speed.
fn vo_lines(cfg: &Config, f: &Inspection, vo: &Path, widened: &str, out: &mut String) {
    let v = &f.vo_summary;
    let mode = if f.session_mode {
        "taken in sessions, each anchored at a stop, SPEC §7.3"
    } else if frame_fitted(cfg) {
        "fitted to the UWB, vo_frame = \"estimate\""
    } else {
        "taken in the world frame, SPEC §7.3"
    };
    // Every finding below is of the VO in the world's axes, as the methods take it.
    let axes = cfg.correction.vo_axes;
    let mode = if axes.is_identity() {
        mode.to_string()
    } else {
        format!("{mode}; its axes taken as the world's by correction.vo_axes = {axes}")
    };
    let _ = writeln!(
        out,
        "vo {}: {}",
        vo.display(),
        timing(
            &f.vo,
            "poses",
            &format!("correction.vo_stale_s{widened}"),
            cfg.correction.vo_stale_s
        )
    );
    let conf = if v.no_confidence == f.vo.n {
        "none logged".to_string()
    } else {
        format!(
            "0: {}, 1: {}, 2: {}, 3: {}, none: {}",
            v.confidence[0], v.confidence[1], v.confidence[2], v.confidence[3], v.no_confidence
        )
    };
    let _ = writeln!(
        out,
        "vo sessions: {} ({mode}); confidence {conf}; top speed {}",
        v.sessions,
        v.top_speed_mm_s
            .map_or_else(|| "undefined".into(), |s| format!("{s:.0} mm/s"))
    );
}

/// What the two logs say together: their overlap, delay and frame.
fn both_lines(cfg: &Config, f: &Inspection, out: &mut String, warn: &mut Vec<String>) {
    let c = &cfg.correction;
    match f.overlap_s {
        Some((s, e)) => {
            let _ = writeln!(out, "overlap: {s:.3}–{e:.3} s ({:.1} s)", e - s);
        }
        None => {
            let _ = writeln!(out, "overlap: none");
        }
    }
    // `fuse`'s own checks of the time bases and length units.
    let spreads: Vec<String> = ["UWB", "VO", "plan"]
        .iter()
        .zip(f.whole.spreads_mm())
        .filter_map(|(name, s)| s.map(|s| format!("{name} {s:.1} mm")))
        .collect();
    if !spreads.is_empty() {
        let _ = writeln!(
            out,
            "spread about the mean (RMS): {} (one in metres would be a thousandth of the others)",
            spreads.join(", ")
        );
    }
    warn.extend(f.whole.warnings());
    delay_lines(cfg, f, out, warn);
    delay_along_lines(cfg, f, out, warn);
    scale_lines(f, out, warn);
    if let Some(fr) = &f.frame {
        let moved = fr.rotation_moves_mm();
        let _ = writeln!(
            out,
            "vo frame: a rigid fit to {} UWB fixes over the first {} s{}{}: rotation {:.1}°, translation ({:.0}, {:.0}) mm, {:.0} mm RMS residual ({:.0} mm with the VO's y negated) against the VO track's spread of {:.0} mm",
            fr.n,
            c.frame_fit_s,
            if f.session_mode && !frame_fitted(cfg) {
                " of its first session"
            } else {
                ""
            },
            fr.left_out_text(),
            fr.theta_rad.to_degrees(),
            fr.t_mm.x,
            fr.t_mm.y,
            fr.rms_mm,
            fr.mirrored_rms_mm,
            fr.spread_mm
        );
        if frame_fitted(cfg) {
            warn.extend(fr.poor_fit_warning(c.frame_fit_s));
        }
        if fr.looks_mirrored() {
            warn.push(scfuse_core::align::mirror_warning(
                fr,
                c.frame_fit_s,
                &c.vo_axes,
            ));
        } else if moved >= c.beta_mm && !frame_fitted(cfg) && !f.session_mode {
            warn.push(format!(
                "that rotation moves the VO track by about {moved:.0} mm, past β = {} mm, and a VO taken in the world frame is never rotated back: set correction.vo_frame = \"estimate\", or log a reset column (SPEC §7.3)",
                c.beta_mm
            ));
        }
    }
}

/// The VO's lengths against the UWB's.
fn scale_lines(f: &Inspection, out: &mut String, warn: &mut Vec<String>) {
    let Some(sc) = f.vo_scale else {
        let _ = writeln!(
            out,
            "vo scale: not compared (no {SCALE_WINDOW_S} s window in which the UWB moved {SCALE_MIN_MM} mm)"
        );
        return;
    };
    let _ = writeln!(
        out,
        "vo scale: over {} windows of {SCALE_WINDOW_S} s in which the UWB moved {SCALE_MIN_MM} mm or more, the VO covered {:.2} of the UWB's distance (median; 10th percentile {:.2}, 90th {:.2})",
        sc.windows, sc.median, sc.p10, sc.p90
    );
    let plan = f.vo_plan_scale;
    if let Some(p) = plan {
        let _ = writeln!(
            out,
            "vo scale against the plan: over {} hops of {SCALE_MIN_MM} mm or more between stops the UWB visited in order, the VO covered {:.2} of the planned distance between the middles of the visits (median; 10th percentile {:.2}, 90th {:.2})",
            p.windows, p.median, p.p10, p.p90
        );
    }
    if !(0.5..=2.0).contains(&sc.median) {
        warn.push(format!(
            "the VO's lengths are {:.2} of the UWB's: check the VO log's length unit (mm, or a _m suffix)",
            sc.median
        ));
    } else if (sc.median - 1.0).abs() > 0.1 {
        // The plan, when its hops were flown, says which of the two misreads.
        let which = match plan {
            Some(p) if (p.median - sc.median).abs() <= 0.1 => format!(
                "against the plan's hops the VO covers {:.2} too, so the VO misreads distances (a VO that loses its visual references does)",
                p.median
            ),
            Some(p) if (p.median - 1.0).abs() <= 0.1 => format!(
                "against the plan's hops the VO covers {:.2}, so the UWB misreads distances (its ranges, or its anchors' positions)",
                p.median
            ),
            _ => "one of the two misreads distances".into(),
        };
        warn.push(format!(
            "the VO's lengths are {:.2} of the UWB's over the windows compared: {which}, and `fuse` corrects the VO at the stops only",
            sc.median
        ));
    }
}

/// The delay left between the logs, and the setting that removes it when it matters (the
/// rule of `fuse`'s opening check).
fn delay_lines(cfg: &Config, f: &Inspection, out: &mut String, warn: &mut Vec<String>) {
    let Some(d) = f.delay else {
        let _ = writeln!(
            out,
            "delay: not estimated (too little overlap or speed variation to correlate)"
        );
        return;
    };
    let word = if d.uwb_delay_s >= 0.0 {
        "behind"
    } else {
        "ahead of"
    };
    let _ = writeln!(
        out,
        "delay: the UWB looks {:.3}{} s {word} the VO (their speed profiles correlate at {:.2} at that lag; VO top speed {:.0} mm/s)",
        d.uwb_delay_s.abs(),
        align::plus_minus(d.standard_error_s),
        d.correlation,
        d.vo_top_speed_mm_s
    );
    let DelaySetting::Fixed(configured) = cfg.time.uwb_delay_s else {
        return;
    };
    // What the configured delays leave of it (each is subtracted from its sensor's times).
    let vo_delay = cfg.time.vo_delay_s;
    let left = d.uwb_delay_s - (configured - vo_delay);
    let apart = d.apart_mm(left);
    if d.matters(left, cfg.correction.beta_mm) {
        warn.push(format!(
            "with time.uwb_delay_s = {configured} and vo_delay_s = {vo_delay}, {left:.2} s of that delay is left, which puts up to {apart:.0} mm between two samples of the same moment, against β = {} mm: set time.uwb_delay_s = {:.2} (or \"auto\")",
            cfg.correction.beta_mm,
            d.uwb_delay_s + vo_delay
        ));
    } else if d.standard_error_s.is_some()
        && left.abs() >= align::DELAY_WARN_S
        && !d.told_from_none(left)
    {
        // Why a delay that would otherwise be warned about is not.
        let _ = writeln!(
            out,
            "delay: the {:.3} s left is within {} standard errors of none ({:.3} s): not told from none, and not warned about",
            left.abs(),
            align::DELAY_WARN_Z,
            d.warn_floor_s()
        );
    }
}

/// The delay along the logs, window by window, and a warning when it moved.
fn delay_along_lines(cfg: &Config, f: &Inspection, out: &mut String, warn: &mut Vec<String>) {
    let along = &f.delay_along;
    let found: Vec<f64> = along
        .iter()
        .filter_map(|w| w.delay.map(|d| d.uwb_delay_s))
        .collect();
    let (Some(lo), Some(hi)) = (
        found.iter().copied().reduce(f64::min),
        found.iter().copied().reduce(f64::max),
    ) else {
        return;
    };
    let window_s = along[0].t1_s - along[0].t0_s;
    let _ = writeln!(
        out,
        "delay along the logs: over {} windows of {window_s:.0} s (at least twice time.delay_check_s), {} estimated, from {lo:.3} to {hi:.3} s",
        along.len(),
        found.len()
    );
    if let Some(pair) = align::delay_moves(along, cfg.correction.beta_mm) {
        warn.push(align::delay_moves_warning(along, pair));
    }
}

/// Hovers the drone found before it gathers a stop's fixes within γ ([`hover_lines`]).
const HOVERS_JUDGED: usize = 3;

/// Where the drone hovered against the plan's stops (beyond SPEC): the median UWB fix of
/// each stop's nearest VO hover, and a warning when the stops lie more than γ from theirs
/// at the median, which the closest approach, made on the way, does not show.
fn hover_lines(cfg: &Config, f: &Inspection, out: &mut String, warn: &mut Vec<String>) {
    let gamma = cfg.detector.gamma_mm;
    let mut d: Vec<(usize, f64)> = f
        .stop_hovers
        .iter()
        .enumerate()
        .filter_map(|(k, d)| d.map(|d| (k, d)))
        .collect();
    d.sort_by(|a, b| a.1.total_cmp(&b.1));
    let sorted: Vec<f64> = d.iter().map(|x| x.1).collect();
    let (Some(&(kw, w)), Some(median), Some(p90)) =
        (d.last(), quantile(&sorted, 0.5), quantile(&sorted, 0.9))
    else {
        return;
    };
    let within = sorted.iter().filter(|&&x| x <= gamma).count();
    let _ = writeln!(
        out,
        "hovers: {} (the VO below detector.hover_speed_mm_s for {} s or more); the median UWB fix of the nearest one lies within γ of {within} stops (median {median:.0} mm, farthest {w:.0} mm at stop {kw})",
        f.hovers.len(),
        scfuse_core::inspect::HOVER_MIN_S
    );
    if f.hovers.len() >= HOVERS_JUDGED && median > gamma {
        warn.push(format!(
            "the drone hovered a median of {median:.0} mm from the plan's stops (the median UWB fix of each stop's nearest VO hover), more than γ = {gamma} mm: Algorithm 1 gathers the filtered UWB within γ of a stop (SPEC §6), so `fuse` estimates the stops the drone stood farther from without the UWB (from the hovering VO) or misses them, though the UWB track passes within γ on its way; check the plan against the flight, or set detector.gamma_mm above {p90:.0} (90 % of the stops have their hover within that)"
        ));
    }
}

/// How close the UWB track comes to each stop of the plan.
fn stop_lines(cfg: &Config, f: &Inspection, plan: &Path, out: &mut String, warn: &mut Vec<String>) {
    let gamma = cfg.detector.gamma_mm;
    let near: Vec<(usize, f64)> = f
        .stops
        .iter()
        .enumerate()
        .filter_map(|(k, d)| d.filter(|&d| d <= gamma).map(|d| (k, d)))
        .collect();
    let mut line = format!(
        "plan {}: {} stops; the UWB track comes within γ = {gamma} mm of {}",
        plan.display(),
        f.stops.len(),
        near.len()
    );
    if let Some(&(kw, w)) = near.iter().max_by(|a, b| a.1.total_cmp(&b.1)) {
        let mut d: Vec<f64> = near.iter().map(|n| n.1).collect();
        d.sort_by(f64::total_cmp);
        if let Some(median) = quantile(&d, 0.5) {
            let _ = write!(
                line,
                " (closest approach: median {median:.0} mm, farthest {w:.0} mm at stop {kw})"
            );
        }
    }
    let o = &f.plan_order;
    let _ = writeln!(out, "{line}; {} in the plan's order", o.in_order);
    hover_lines(cfg, f, out, warn);
    if let Some(k) = o.first_out_of_order {
        warn.push(format!(
            "the UWB track reaches {} stops, but only {} of them one after another in the plan's order (the first out of order: stop {k}); Algorithm 1 looks for the stops in that order (SPEC §6) and `fuse` will miss the others as skipped: if the plan is not in the order flown, list its stops in that order",
            o.reached, o.in_order
        ));
    }
    let far: Vec<String> = f
        .stops
        .iter()
        .enumerate()
        .filter(|(_, d)| d.is_none_or(|d| d > gamma))
        .map(|(k, d)| match d {
            Some(d) => format!("{k} ({d:.0} mm)"),
            None => format!("{k} (none within {:.0} mm)", 10.0 * gamma),
        })
        .collect();
    if !far.is_empty() {
        let shown = far.iter().take(10).cloned().collect::<Vec<_>>().join(", ");
        let more = far.len().saturating_sub(10);
        warn.push(format!(
            "the UWB track never comes within γ = {gamma} mm of {}: {shown}{}; Algorithm 1 cannot find {} there (a plan in another frame or unit, or stops the flight skipped)",
            counted(far.len(), "stops"),
            if more > 0 {
                format!(" and {more} more")
            } else {
                String::new()
            },
            if far.len() == 1 { "it" } else { "them" },
        ));
    }
}
