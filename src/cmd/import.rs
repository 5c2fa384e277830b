//! `scfuse import`: real logs to the SPEC §3 files (SPEC §13).

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use scfuse_core::error::counted;
use scfuse_core::import::{self, LogKind, RangeOptions, RangeStamp, Report, Samples};
use scfuse_core::io;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Format {
    /// Pozyx tag export `id;x;y;z;time` (mm, wall-clock time), or a recording of the Pozyx
    /// MQTT positioning stream (its JSON packets one a line, as `mosquitto_sub` writes them).
    Pozyx,
    /// T265 pose log: librealsense pose stream fields, or a ROS odometry or pose topic (`rostopic echo -p`, `ros2 topic echo --csv`, PlotJuggler); see the README.
    T265,
    /// Raw UWB ranges plus an anchors file: positions by multilateration.
    Ranges,
    /// Differential-drive wheel odometry (`odom2diff t v_right v_left v_y wheelbase …`),
    /// dead-reckoned into a VO log.
    Odometry,
    /// Any CSV with a column mapping.
    Csv,
    /// A ROS 1 bag (`rosbag record`, or librealsense's recorder), or a ROS 2 bag's MCAP
    /// file (or its folder): the positions or poses of one topic (`--topic`); see the
    /// README.
    Bag,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Layout {
    /// One row per epoch: time, then a range per anchor–tag pair (a0-t0, a0-t1, …).
    Wide,
    /// One range per line, anchors polled in turn (`range2 t r cov x y id snr`).
    Sequential,
}

/// The defaults of the options below that take a value (their help says them too; an
/// option is `None` when not given, so that one a format does not read can be refused).
const TAGS: usize = 1;
const DELIMITER: char = ',';

/// The command-line name of a value.
fn value_name(v: &impl clap::ValueEnum) -> String {
    v.to_possible_value()
        .map_or_else(String::new, |v| v.get_name().to_string())
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum StampArg {
    Mean,
    Newest,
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
    /// Layout of a ranges file (default: wide).
    #[arg(long, value_enum)]
    layout: Option<Layout>,
    /// Tags per epoch in a wide ranges file (default: 1).
    #[arg(long)]
    tags: Option<usize>,
    /// Tag height (mm) for multilateration (default: the anchors' mean height).
    #[arg(long, allow_negative_numbers = true)]
    tag_z_mm: Option<f64>,
    /// Range residual (mm) above which the worst range of a fix is dropped (default: 500).
    #[arg(long, allow_negative_numbers = true)]
    reject_mm: Option<f64>,
    /// Sequential ranges: newest range per anchor within this window (s) are combined
    /// (default: 0.6).
    #[arg(long, allow_negative_numbers = true)]
    window_s: Option<f64>,
    /// Sequential ranges: stamp each fix with the mean time of its ranges (default), or
    /// with the newest range's time (the fix then lags by about half a polling cycle).
    #[arg(long, value_enum)]
    stamp: Option<StampArg>,
    /// T265: a pose jump above this (mm) is a relocalisation (a new VO session; default:
    /// 250).
    #[arg(long, allow_negative_numbers = true)]
    jump_mm: Option<f64>,
    /// T265, a ROS log of several poses (a PlotJuggler CSV of several topics): read the
    /// one whose columns' names start with PREFIX (e.g. `/camera/odom/sample`; default:
    /// the first).
    #[arg(long, value_name = "PREFIX")]
    pose: Option<String>,
    /// T265, a ROS odometry: realsense-ros's `linear_accel_cov` parameter, by which the
    /// tracker confidence is read from the pose covariance. Default: 0.01, realsense-ros's
    /// own, and a covariance of another form then gives no confidence, with a note; given,
    /// such a covariance is an error.
    #[arg(long, value_name = "C", allow_negative_numbers = true)]
    linear_accel_cov: Option<f64>,
    /// CSV, bag: what the file (the topic) holds (CSV default: uwb; bag default: vo for an
    /// odometry or a transform, uwb for a point, to be given for a pose).
    #[arg(long, value_enum)]
    kind: Option<KindArg>,
    /// Bag: the topic to read (default: the bag's one topic of a type read).
    #[arg(long)]
    topic: Option<String>,
    /// CSV: take SPEC column NAME (with its unit suffix) from the file's column COL; a stamp
    /// split in whole seconds and nanoseconds (ROS 2) maps as `t_sec` and `t_nanosec`.
    #[arg(long = "map", value_name = "NAME=COL")]
    map: Vec<String>,
    /// CSV: field separator (`' '`: any run of spaces or tabs; default: `,`).
    #[arg(long)]
    delimiter: Option<char>,
    /// CSV: the file has no header line; `--map` then names columns by position (1, 2, …).
    #[arg(long)]
    no_header: bool,
    /// The time that `t_s = 0` stands for (a wall-clock time or seconds on the log's clock),
    /// so logs of different sensors share one origin. Default: each file's first row.
    #[arg(long, value_name = "TIME")]
    t0: Option<String>,
    /// Output file (SPEC §3 UWB or VO log).
    #[arg(long)]
    out: PathBuf,
}

impl Args {
    /// The ranges layout, wide unless `--layout` says otherwise.
    fn layout(&self) -> Layout {
        self.layout.unwrap_or(Layout::Wide)
    }
}

fn tell(name: &str, n: usize, r: &Report) {
    for note in &r.notes {
        say!("scfuse: {name}: {note}");
    }
    say!(
        "scfuse: {name}: {}, {} written{}",
        r.rows_read(),
        counted(n, "samples"),
        if r.dropped.is_empty() {
            String::new()
        } else {
            format!(", dropped: {}", r.dropped_text())
        }
    );
}

/// Refuses an option the format (or the ranges layout) does not read, which would
/// otherwise be ignored without a word.
fn refuse_unread(a: &Args) -> Result<()> {
    let (f, layout) = (a.format, a.layout());
    let ranges = f == Format::Ranges;
    let wide = ranges && layout == Layout::Wide;
    let csv = f == Format::Csv;
    let bag = f == Format::Bag;
    let t265 = f == Format::T265;
    let by_t265_bag = "`import t265` and `import bag`";
    let (by_ranges, by_wide, by_csv) = (
        "`import ranges`",
        "`import ranges --layout wide`",
        "`import csv`",
    );
    let options = [
        (
            "--tag",
            a.tag.is_some(),
            f == Format::Pozyx || wide,
            "`import pozyx` and `import ranges --layout wide`",
        ),
        ("--anchors", a.anchors.is_some(), wide, by_wide),
        ("--layout", a.layout.is_some(), ranges, by_ranges),
        ("--tags", a.tags.is_some(), wide, by_wide),
        ("--tag-z-mm", a.tag_z_mm.is_some(), ranges, by_ranges),
        ("--reject-mm", a.reject_mm.is_some(), ranges, by_ranges),
        (
            "--window-s",
            a.window_s.is_some(),
            ranges && !wide,
            "`import ranges --layout sequential`",
        ),
        (
            "--stamp",
            a.stamp.is_some(),
            ranges && !wide,
            "`import ranges --layout sequential`",
        ),
        ("--jump-mm", a.jump_mm.is_some(), t265 || bag, by_t265_bag),
        ("--pose", a.pose.is_some(), t265, "`import t265`"),
        (
            "--linear-accel-cov",
            a.linear_accel_cov.is_some(),
            t265 || bag,
            by_t265_bag,
        ),
        (
            "--kind",
            a.kind.is_some(),
            csv || bag,
            "`import csv` and `import bag`",
        ),
        ("--topic", a.topic.is_some(), bag, "`import bag`"),
        ("--map", !a.map.is_empty(), csv, by_csv),
        ("--delimiter", a.delimiter.is_some(), csv, by_csv),
        ("--no-header", a.no_header, csv, by_csv),
    ];
    for (name, given, read, by) in options {
        if given && !read {
            let what = match f {
                Format::Ranges => format!("ranges --layout {}", value_name(&layout)),
                _ => value_name(&f),
            };
            bail!("{name} is not read by `import {what}`; it is for {by}");
        }
    }
    Ok(())
}

/// Refuses a numeric option no importer could run with, by the core's own checks
/// (`RangeOptions::check`, `T265Options::check`: a NaN or infinite tag height, a residual
/// limit, window, jump or `linear_accel_cov` that is not positive), named by its flag. A
/// default is always valid, so only a value given on the command line is refused.
fn refuse_bad_values(a: &Args) -> Result<()> {
    let d = RangeOptions::default();
    let ranges = RangeOptions {
        tag_z_mm: a.tag_z_mm,
        reject_mm: a.reject_mm.unwrap_or(d.reject_mm),
        window_s: a.window_s.unwrap_or(d.window_s),
        stamp: d.stamp,
    };
    let checked = ranges.check().and_then(|()| t265_options(a).check());
    match checked {
        Ok(()) => Ok(()),
        Err(e) => bail!(
            "--{} must be {}, got {}",
            e.field.replace('_', "-"),
            e.expected,
            e.value
        ),
    }
}

/// The storage file of a ROS 2 bag's folder (`ros2 bag record` writes `metadata.yaml` and
/// the storage's file there): its one `.mcap`, else its one `.db3`.
fn ros2_bag_file(dir: &std::path::Path) -> Result<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot read the folder", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    files.sort();
    let with = |ext: &str| -> Vec<&PathBuf> {
        (files.iter())
            .filter(|p| p.extension().is_some_and(|e| e == ext))
            .collect()
    };
    let (mcap, db3) = (with("mcap"), with("db3"));
    match (&mcap[..], &db3[..]) {
        ([one], _) | ([], [one]) => Ok((*one).clone()),
        ([], []) => bail!(
            "{}: a folder with no .mcap or .db3 file (a ROS 2 bag's folder holds one)",
            dir.display()
        ),
        ([], many) | (many, _) => bail!(
            "{}: {} {} files (a bag split in several): import each",
            dir.display(),
            many.len(),
            if mcap.is_empty() { ".db3" } else { ".mcap" }
        ),
    }
}

/// The first bytes of an SQLite database.
const SQLITE_MAGIC: &[u8] = b"SQLite format 3\0";

/// Whether `path` is a file that starts as an SQLite database (standard input, `-`, is
/// not looked into: it is read once, as bytes).
fn is_sqlite(path: &std::path::Path) -> bool {
    use std::io::Read;
    let mut head = [0u8; 16];
    path.as_os_str() != "-"
        && std::fs::File::open(path)
            .and_then(|mut f| f.read_exact(&mut head))
            .is_ok()
        && head == SQLITE_MAGIC
}

/// The topics and the messages of the topics of a type `import bag` reads, of a ROS 2
/// bag stored in SQLite (rosbag2's `topics` and `messages` tables), in the order they were
/// recorded.
fn ros2_sqlite_rows(
    path: &std::path::Path,
) -> Result<(Vec<import::BagTopic>, Vec<import::BagRow>)> {
    use rusqlite::{Connection, OpenFlags};
    let name = path.display().to_string();
    let db = Connection::open_with_flags(path, OpenFlags::SQLITE_OPEN_READ_ONLY)
        .with_context(|| format!("{name}: cannot open as SQLite"))?;
    let sql = |e: rusqlite::Error| anyhow::anyhow!("{name}: not a ROS 2 bag's SQLite storage: {e}");
    let mut topics = Vec::new();
    let mut q = db
        .prepare(
            "SELECT t.id, t.name, t.type, t.serialization_format, \
             (SELECT COUNT(*) FROM messages m WHERE m.topic_id = t.id) FROM topics t ORDER BY t.id",
        )
        .map_err(sql)?;
    let rows = q
        .query_map([], |r| {
            Ok(import::BagTopic {
                id: r.get(0)?,
                name: r.get(1)?,
                ty: r.get(2)?,
                encoding: r.get(3)?,
                messages: r.get::<_, i64>(4)?.max(0) as usize,
            })
        })
        .map_err(sql)?;
    for t in rows {
        topics.push(t.map_err(sql)?);
    }
    let read: Vec<String> = (topics.iter())
        .filter(|t| import::reads_type(&t.ty))
        .map(|t| t.id.to_string())
        .collect();
    let mut messages = Vec::new();
    if !read.is_empty() {
        let mut q = db
            .prepare(&format!(
                "SELECT id, topic_id, timestamp, data FROM messages WHERE topic_id IN ({}) \
                 ORDER BY timestamp, id",
                read.join(",")
            ))
            .map_err(sql)?;
        let rows = q
            .query_map([], |r| {
                Ok(import::BagRow {
                    id: r.get(0)?,
                    topic: r.get(1)?,
                    time_ns: r.get::<_, i64>(2)?.max(0) as u64,
                    data: r.get(3)?,
                })
            })
            .map_err(sql)?;
        for m in rows {
            messages.push(m.map_err(sql)?);
        }
    }
    Ok((topics, messages))
}

/// The samples of an importer that reads either sensor's log, kept as the one it is.
fn keep(
    s: Samples,
    uwb: &mut Option<Vec<scfuse_core::UwbSample>>,
    vo: &mut Option<(Vec<scfuse_core::VoSample>, bool)>,
) {
    match s {
        Samples::Uwb(u) => *uwb = Some(u),
        Samples::Vo(v) => *vo = Some((v.samples, v.has_reset)),
    }
}

/// The core's kind of a log.
fn log_kind(k: KindArg) -> LogKind {
    match k {
        KindArg::Uwb => LogKind::Uwb,
        KindArg::Vo => LogKind::Vo,
    }
}

/// The options of `import t265`.
fn t265_options(a: &Args) -> import::T265Options {
    let d = import::T265Options::default();
    import::T265Options {
        jump_mm: a.jump_mm.unwrap_or(d.jump_mm),
        pose: a.pose.clone(),
        linear_accel_cov: a.linear_accel_cov,
    }
}

pub fn run(a: Args) -> Result<()> {
    refuse_unread(&a)?;
    refuse_bad_values(&a)?;
    let mut inputs = vec![("the input", a.input.as_path())];
    inputs.extend(a.anchors.as_deref().map(|p| ("--anchors", p)));
    crate::files::distinct_outputs(&inputs, &[("--out", a.out.as_path())])?;
    // A ROS 2 bag is a folder: its storage file is read.
    let input = if a.format == Format::Bag && a.input.is_dir() {
        ros2_bag_file(&a.input)?
    } else {
        a.input.clone()
    };
    let name = input.display().to_string();
    // A bag is binary; every other format is text. A ROS 2 bag in SQLite is read by
    // SQLite.
    // SQLite is told by the file's first bytes, whatever its name.
    let sqlite = a.format == Format::Bag && is_sqlite(&input);
    let (bytes, text) = if a.format == Format::Bag && !sqlite {
        let bytes = crate::files::read_bytes(&input)?;
        if bytes.starts_with(SQLITE_MAGIC) {
            bail!("{name}: a ROS 2 bag stored in SQLite is read from its file, not from standard input");
        }
        (bytes, String::new())
    } else if sqlite {
        (Vec::new(), String::new())
    } else {
        (Vec::new(), crate::files::read_text(&a.input)?)
    };
    let t0 = match &a.t0 {
        None => None,
        Some(s) => Some(import::parse_time(s).ok_or_else(|| {
            anyhow::anyhow!("--t0: expected YYYY-MM-DD HH:MM:SS.fff or seconds, got {s:?}")
        })?),
    };
    let mut uwb: Option<Vec<scfuse_core::UwbSample>> = None;
    // VO samples and whether the log has a reset column.
    let mut vo: Option<(Vec<scfuse_core::VoSample>, bool)> = None;
    let mut report = match a.format {
        Format::Pozyx => {
            let (u, r) = import::pozyx(&name, &text, a.tag.as_deref())?;
            uwb = Some(u);
            r
        }
        Format::T265 => {
            let (v, r) = import::t265(&name, &text, &t265_options(&a))?;
            vo = Some((v, true));
            r
        }
        Format::Odometry => {
            let (v, r) = import::wheel_odometry(&name, &text)?;
            vo = Some((v, false));
            r
        }
        Format::Ranges => {
            let opt = RangeOptions {
                tag_z_mm: a.tag_z_mm,
                reject_mm: a.reject_mm.unwrap_or(RangeOptions::default().reject_mm),
                window_s: a.window_s.unwrap_or(RangeOptions::default().window_s),
                stamp: match a.stamp {
                    Some(StampArg::Newest) => RangeStamp::Newest,
                    Some(StampArg::Mean) | None => RangeStamp::Mean,
                },
            };
            let (u, r) = match a.layout() {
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
                    import::ranges_wide(&name, &text, &anchors, a.tags.unwrap_or(TAGS), tag, &opt)?
                }
                Layout::Sequential => import::ranges_sequential(&name, &text, &opt)?,
            };
            uwb = Some(u);
            r
        }
        Format::Csv => {
            let mut map = Vec::new();
            for m in &a.map {
                let Some((to, from)) = m.split_once('=') else {
                    bail!("--map expects NAME=COL (e.g. t_ms=time), got {m:?}");
                };
                map.push((to.trim().to_string(), from.trim().to_string()));
            }
            let kind = log_kind(a.kind.unwrap_or(KindArg::Uwb));
            let (s, r) = import::csv_log(
                &name,
                &text,
                kind,
                &map,
                import::CsvLayout {
                    delimiter: a.delimiter.unwrap_or(DELIMITER),
                    header: !a.no_header,
                },
            )?;
            keep(s, &mut uwb, &mut vo);
            r
        }
        Format::Bag => {
            let d = import::BagOptions::default();
            let opt = import::BagOptions {
                topic: a.topic.clone(),
                kind: a.kind.map(log_kind),
                jump_mm: a.jump_mm.unwrap_or(d.jump_mm),
                linear_accel_cov: a.linear_accel_cov,
            };
            let (s, r) = if sqlite {
                let (topics, rows) = ros2_sqlite_rows(&input)?;
                import::bag_rows(&name, &topics, rows, &opt)?
            } else {
                import::bag(&name, &bytes, &opt)?
            };
            keep(s, &mut uwb, &mut vo);
            r
        }
    };
    // Move the origin to --t0: t_s = absolute time − t0.
    // Logs with absolute times start at 0 (their first time stamp, or --t0); logs on
    // their own clock (numeric times, labyrinth records) keep it unless --t0 is given.
    let shift = match (t0, report.t0_abs) {
        (Some(t0), Some(abs)) => abs - t0,
        (Some(t0), None) => -t0,
        _ => 0.0,
    };
    // The written log, with its sample count and its first and last times.
    let (out, written) = match (uwb, vo) {
        (Some(mut u), _) => {
            u.iter_mut().for_each(|s| s.t_s += shift);
            let span = u
                .first()
                .zip(u.last())
                .map(|(a, b)| (u.len(), a.t_s, b.t_s));
            (io::write_uwb(&u), span)
        }
        (None, Some((mut v, reset))) => {
            v.iter_mut().for_each(|s| s.t_s += shift);
            let span = v
                .first()
                .zip(v.last())
                .map(|(a, b)| (v.len(), a.t_s, b.t_s));
            (io::write_vo(&v, reset), span)
        }
        (None, None) => (String::new(), None),
    };
    let Some((n, first, last)) = written else {
        // Why: every row was dropped, for the reasons counted (or there were none).
        if report.n_dropped() > 0 {
            bail!(
                "{name}: no usable samples: {}, dropped: {}",
                report.rows_read(),
                report.dropped_text()
            );
        }
        bail!("{name}: no usable samples");
    };
    if report.t0_abs.is_some() || t0.is_some() {
        let from = a.t0.as_deref().map_or_else(
            || "the first time stamp of the log".to_string(),
            |t| format!("--t0 {t}"),
        );
        report.notes.push(format!(
            "times are seconds since {from} ({first:.3} to {last:.3} s)"
        ));
    }
    crate::files::write(&a.out, &out)?;
    tell(&name, n, &report);
    Ok(())
}
