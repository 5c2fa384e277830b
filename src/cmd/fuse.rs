//! `scfuse fuse`: replay logs through one method (SPEC §13).

use std::path::PathBuf;

use anyhow::{bail, Result};
use scfuse_core::config::{DelaySetting, VoFrame};
use scfuse_core::{align, io, run, Config, EventKind, Method};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Flight plan: stopping points in flight order.
    #[arg(long)]
    plan: PathBuf,
    /// UWB log (SPEC §3).
    #[arg(long)]
    uwb: PathBuf,
    /// VO log (SPEC §3).
    #[arg(long)]
    vo: PathBuf,
    /// Method: self-corrective, hybrid, fusion-avg, fusion-direct, vo, uwb, ctra-uwb.
    #[arg(long, value_parser = parse_method)]
    method: Option<Method>,
    /// Configuration file (TOML; `scfuse config --defaults` prints one).
    /// Repeat it to layer files, each over those before (a later file's keys win).
    #[arg(long)]
    config: Vec<PathBuf>,
    /// Mutual error threshold β (mm); overrides the configuration.
    #[arg(long, allow_negative_numbers = true)]
    beta_mm: Option<f64>,
    /// Fused output CSV (`-` for standard output).
    #[arg(long, default_value = "-")]
    out: PathBuf,
    /// Stops output CSV.
    #[arg(long)]
    stops: Option<PathBuf>,
    /// Events output (NDJSON).
    #[arg(long)]
    events: Option<PathBuf>,
    /// Let the reader and writer threads run on every CPU (by default, for the methods that
    /// work at every VO sample, they keep off one, left to the fusing thread; README,
    /// "Performance").
    #[arg(long)]
    no_affinity: bool,
}

/// One line on what the preparation of the logs found (`time.uwb_delay_s = "auto"`,
/// `vo_frame = "estimate"`).
fn estimate_note(kind: &EventKind) -> String {
    match kind {
        EventKind::DelayEstimate {
            uwb_delay_s,
            correlation,
            standard_error_s,
        } => format!(
            "note: UWB delay estimated at {uwb_delay_s:.3}{} s (speed profiles correlate at {correlation:.2})",
            align::plus_minus(*standard_error_s)
        ),
        EventKind::FrameEstimate {
            theta_rad,
            tx_mm,
            ty_mm,
            scale,
            rms_mm,
            pairs,
        } => format!(
            "note: VO frame fitted: rotation {:.1}°, translation ({tx_mm:.0}, {ty_mm:.0}) mm, scale {scale:.3}, {rms_mm:.0} mm RMS residual over {pairs} UWB fixes",
            theta_rad.to_degrees()
        ),
        EventKind::Warning { message } => format!("warning: {message}"),
        other => format!("note: {other:?}"),
    }
}

/// What the rate rules beyond SPEC (`time.rate_adaptive`) did, said once each, so that
/// a behaviour that changes the filter on sparse or dense UWB is never silent. The rates
/// named are those the rules take under `cfg` ([`scfuse_core::derive::FitLimits::rates_hz`]:
/// 8 and 54 Hz at SPEC's window and Pozyx step).
fn rate_notes(r: scfuse_core::derive::RateRules, cfg: &Config) -> Vec<String> {
    let limits = scfuse_core::filter::uwb_fit_limits(cfg);
    let (sparse_hz, dense_hz) = limits.rates_hz(cfg.derive.window_s);
    let mut notes = Vec::new();
    if let (n @ 1.., Some(hz)) = (r.sparse, sparse_hz) {
        // Half the fixes or more measuring no course: SPEC's filter then draws one from
        // the positions, from its ψ = 0.
        let course = super::few_courses(cfg, n * 2 >= r.fixes);
        notes.push(format!(
            "{n} UWB fixes filtered on their position alone: their §5 window, filled, \
             held only {} fixes (UWB below {hz:.0} Hz, or after a gap; \
             time.rate_adaptive; README, \"Sparse UWB\"){course}",
            limits.steady_min - 1
        ));
    }
    if let (n @ 1.., Some(hz)) = (r.dense, dense_hz) {
        notes.push(format!(
            "{n} UWB fixes filtered on their position alone: their §5 window spanned \
             less than {:.0} ms (UWB above {hz:.0} Hz; time.rate_adaptive; README, \
             \"Dense UWB\")",
            1000.0 * limits.min_span_s
        ));
    }
    // A tenth of the fixes or more: a sensor that runs so, not the refills after a gap.
    if r.few > 0 && r.few * 10 >= r.fixes {
        let w = cfg.derive.window_s;
        notes.push(format!(
            "{} of {} UWB fixes took their speed from a filled §5 window of fewer than {} \
             fixes (derive.window_s = {w} s: a UWB of about {:.0} to {:.0} Hz), a speed the \
             filter takes as exact; `scfuse tune --window-s {} --recording DIR` scores \
             longer windows on recordings with truth (README, \"The window of a sparse \
             UWB's fits\")",
            r.few,
            r.fixes,
            scfuse_core::derive::FEW_FIT,
            (limits.steady_min - 1) as f64 / w,
            (scfuse_core::derive::FEW_FIT - 1) as f64 / w,
            super::tune::longer_windows(w),
        ));
    }
    notes
}

pub fn parse_method(s: &str) -> Result<Method, String> {
    Method::from_name(s).ok_or_else(|| {
        let names: Vec<_> = Method::ALL.iter().map(|m| m.name()).collect();
        format!("unknown method {s:?}; expected one of {}", names.join(", "))
    })
}

pub fn run(a: Args) -> Result<()> {
    let mut inputs = vec![
        ("--plan", a.plan.as_path()),
        ("--uwb", a.uwb.as_path()),
        ("--vo", a.vo.as_path()),
    ];
    inputs.extend(a.config.iter().map(|c| ("--config", c.as_path())));
    let mut outputs = vec![("--out", a.out.as_path())];
    outputs.extend(a.stops.as_deref().map(|p| ("--stops", p)));
    outputs.extend(a.events.as_deref().map(|p| ("--events", p)));
    crate::files::distinct_outputs(&inputs, &outputs)?;
    let mut cfg = crate::files::config(&a.config)?;
    if let Some(m) = a.method {
        cfg.method = m;
    }
    if let Some(b) = a.beta_mm {
        cfg.correction.beta_mm = b;
    }
    if let Err(msg) = cfg.validate() {
        bail!("{msg}");
    }
    let plan: Vec<_> = crate::files::plan(&a.plan)?
        .iter()
        .map(|s| s.p_mm)
        .collect();
    let needs_whole_logs = matches!(cfg.time.uwb_delay_s, DelaySetting::Auto(_))
        || cfg.correction.vo_frame == VoFrame::Estimate;
    let out = if needs_whole_logs {
        // The delay and frame estimates look at both logs whole (`run::prepare`).
        let uwb = crate::files::uwb(&a.uwb)?;
        let vo = crate::files::vo(&a.vo)?;
        let (fixed, vo, pre) = run::prepare(&cfg, &uwb, &vo);
        for e in &pre {
            say!("scfuse: {}", estimate_note(&e.kind));
        }
        let out = run::replay_prepared(cfg.method, &fixed, &plan, &uwb, &vo, pre);
        crate::files::write(&a.out, &io::write_fused(&out.estimates))?;
        if let Some(p) = &a.events {
            crate::files::write(p, &io::write_events(&out.events))?;
        }
        out
    } else {
        let helpers = if a.no_affinity || !crate::affinity::pipeline_bound(cfg.method) {
            crate::affinity::Helpers::anywhere()
        } else {
            crate::affinity::Helpers::off_one_cpu()
        };
        crate::streaming::fuse(
            &cfg,
            &plan,
            &a.uwb,
            &a.vo,
            &a.out,
            a.events.as_deref(),
            &helpers,
        )?
    };
    if let Some(p) = &a.stops {
        if !cfg.method.has_detector() {
            say!(
                "scfuse: note: {} has no stop detector; {} holds the header only",
                cfg.method,
                p.display()
            );
        }
        crate::files::write(p, &io::write_stops(&out.stops))?;
    }
    for note in rate_notes(out.rate_rules, &cfg) {
        say!("scfuse: note: {note}");
    }
    let w = &out.warnings;
    for (t, message) in &w.first {
        say!("scfuse: warning: at {t:.3} s: {message}");
    }
    let shown = w.first.len() + w.whole.len();
    if w.total > shown {
        say!(
            "scfuse: warning: {} more warnings; --events FILE keeps them all",
            w.total - shown
        );
    }
    for (t, message) in &w.whole {
        say!("scfuse: warning: at {t:.3} s: {message}");
    }
    let st = out.stats;
    if st.out_of_order + st.non_finite > 0 {
        say!(
            "scfuse: warning: {} samples dropped ({} out of order, {} non-finite); see the warning events",
            st.out_of_order + st.non_finite,
            st.out_of_order,
            st.non_finite
        );
    }
    if st.zeros_skipped > 0 {
        say!(
            "scfuse: note: {} UWB fixes at exactly (0, 0) skipped (ekf.skip_zero_fixes)",
            st.zeros_skipped
        );
    }
    if st.repeats_skipped > 0 {
        say!(
            "scfuse: note: {} UWB fixes skipped, each repeating the position of the fix before it exactly (ekf.skip_repeats)",
            st.repeats_skipped
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rate_notes_name_the_rates_of_the_configuration() {
        let r = scfuse_core::derive::RateRules {
            sparse: 3,
            dense: 2,
            ..Default::default()
        };
        let spec = rate_notes(r, &Config::default()).join("\n");
        assert!(
            spec.contains("3 UWB fixes") && spec.contains("below 8 Hz"),
            "{spec}"
        );
        assert!(
            spec.contains("2 UWB fixes") && spec.contains("less than 56 ms (UWB above 54 Hz"),
            "{spec}"
        );
        let mut cfg = Config::default();
        cfg.derive.window_s = 0.25;
        cfg.ekf.t0_s = 0.02;
        let other = rate_notes(r, &cfg).join("\n");
        assert!(
            other.contains("below 16 Hz") && other.contains("less than 30 ms (UWB above 100 Hz"),
            "{other}"
        );
        assert!(rate_notes(scfuse_core::derive::RateRules::default(), &cfg).is_empty());
        // Fits of few fixes, a tenth of all or more: the command that scores the window.
        let few = |few, fixes| {
            let r = scfuse_core::derive::RateRules {
                few,
                fixes,
                ..Default::default()
            };
            rate_notes(r, &Config::default()).join("\n")
        };
        let said = few(10, 100);
        assert!(
            said.starts_with("10 of 100 UWB fixes took their speed from a filled §5 window of fewer than 8 fixes (derive.window_s = 0.5 s: a UWB of about 8 to 14 Hz)")
                && said.contains("`scfuse tune --window-s 0.5,0.7,0.9 --recording DIR`"),
            "{said}"
        );
        assert_eq!(few(9, 100), "");
        assert_eq!(few(0, 0), "");
    }
}
