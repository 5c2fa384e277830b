//! `scfuse import`: real logs to the SPEC §3 files (SPEC §13).

use std::path::PathBuf;

use anyhow::{bail, Result};
use scfuse_core::import::{self, LogKind, RangeOptions, Report, Samples};
use scfuse_core::io;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Format {
    /// Pozyx tag export: `id;x;y;z;time` (mm, wall-clock time).
    Pozyx,
    /// T265 pose log (librealsense pose stream fields; see the README).
    T265,
    /// Raw UWB ranges plus an anchors file: positions by multilateration.
    Ranges,
    /// Any CSV with a column mapping.
    Csv,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Layout {
    /// One row per epoch: time, then a range per anchor–tag pair (a0-t0, a0-t1, …).
    Wide,
    /// One range per line, anchors polled in turn (`range2 t r cov x y id snr`).
    Sequential,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum KindArg {
    Uwb,
    Vo,
}

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Input format.
    #[arg(value_enum)]
    format: Format,
    /// Input file.
    input: PathBuf,
    /// Tag to take: a Pozyx id (e.g. 0x6733), or the tag index of a wide ranges file.
    #[arg(long)]
    tag: Option<String>,
    /// Anchors file (`id,x_m,y_m,z_m`, any length unit) for `ranges --layout wide`.
    #[arg(long)]
    anchors: Option<PathBuf>,
    /// Layout of a ranges file.
    #[arg(long, value_enum, default_value = "wide")]
    layout: Layout,
    /// Tags per epoch in a wide ranges file.
    #[arg(long, default_value_t = 1)]
    tags: usize,
    /// Tag height (mm) for multilateration (default: the anchors' mean height).
    #[arg(long)]
    tag_z_mm: Option<f64>,
    /// Range residual (mm) above which the worst range of a fix is dropped.
    #[arg(long, default_value_t = 500.0)]
    reject_mm: f64,
    /// Sequential ranges: newest range per anchor within this window (s) are combined.
    #[arg(long, default_value_t = 0.6)]
    window_s: f64,
    /// T265: a pose jump above this (mm) is a relocalisation (a new VO session).
    #[arg(long, default_value_t = 250.0)]
    jump_mm: f64,
    /// CSV: what the file holds.
    #[arg(long, value_enum, default_value = "uwb")]
    kind: KindArg,
    /// CSV: take SPEC column NAME (with its unit suffix) from the file's column COL.
    #[arg(long = "map", value_name = "NAME=COL")]
    map: Vec<String>,
    /// CSV: field separator.
    #[arg(long, default_value_t = ',')]
    delimiter: char,
    /// Output file (SPEC §3 UWB or VO log).
    #[arg(long)]
    out: PathBuf,
}

fn tell(name: &str, n: usize, r: &Report) {
    for note in &r.notes {
        eprintln!("scfuse: {name}: {note}");
    }
    let dropped: Vec<String> = r
        .dropped
        .iter()
        .map(|(why, k)| format!("{k} {why}"))
        .collect();
    eprintln!(
        "scfuse: {name}: {} rows read, {n} samples written{}",
        r.rows,
        if dropped.is_empty() {
            String::new()
        } else {
            format!(", dropped: {}", dropped.join(", "))
        }
    );
}

pub fn run(a: Args) -> Result<()> {
    let name = a.input.display().to_string();
    let text = crate::files::read_text(&a.input)?;
    let (out, n, report) = match a.format {
        Format::Pozyx => {
            let (u, r) = import::pozyx(&name, &text, a.tag.as_deref())?;
            (io::write_uwb(&u), u.len(), r)
        }
        Format::T265 => {
            let (v, r) = import::t265(&name, &text, a.jump_mm)?;
            (io::write_vo(&v, true), v.len(), r)
        }
        Format::Ranges => {
            let opt = RangeOptions {
                tag_z_mm: a.tag_z_mm,
                reject_mm: a.reject_mm,
                window_s: a.window_s,
            };
            let (u, r) = match a.layout {
                Layout::Wide => {
                    let Some(ap) = &a.anchors else {
                        bail!("ranges --layout wide needs --anchors ANCHORS.csv");
                    };
                    let anchors: Vec<_> =
                        import::anchors(&ap.display().to_string(), &crate::files::read_text(ap)?)?
                            .into_iter()
                            .map(|x| x.1)
                            .collect();
                    if anchors.len() < 3 {
                        bail!("{}: at least three anchors are needed", ap.display());
                    }
                    let tag: usize = match &a.tag {
                        None => 0,
                        Some(t) => t.parse().map_err(|_| {
                            anyhow::anyhow!(
                                "--tag must be a tag index (0, 1, …) for wide ranges, got {t:?}"
                            )
                        })?,
                    };
                    import::ranges_wide(&name, &text, &anchors, a.tags, tag, &opt)?
                }
                Layout::Sequential => import::ranges_sequential(&name, &text, &opt)?,
            };
            (io::write_uwb(&u), u.len(), r)
        }
        Format::Csv => {
            let mut map = Vec::new();
            for m in &a.map {
                let Some((to, from)) = m.split_once('=') else {
                    bail!("--map expects NAME=COL (e.g. t_ms=time), got {m:?}");
                };
                map.push((to.trim().to_string(), from.trim().to_string()));
            }
            let kind = match a.kind {
                KindArg::Uwb => LogKind::Uwb,
                KindArg::Vo => LogKind::Vo,
            };
            let (s, r) = import::csv_log(&name, &text, kind, &map, a.delimiter)?;
            match s {
                Samples::Uwb(u) => (io::write_uwb(&u), u.len(), r),
                Samples::Vo(v) => (io::write_vo(&v.samples, v.has_reset), v.samples.len(), r),
            }
        }
    };
    if n == 0 {
        bail!("{name}: no usable samples");
    }
    crate::files::write(&a.out, &out)?;
    tell(&name, n, &report);
    Ok(())
}
