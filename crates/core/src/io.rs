//! Readers and writers of the SPEC §3 files. Readers take the file's name (for errors)
//! and its text; they never touch the file system, so the binary, tests and fuzzers feed
//! them the same way.

use std::fmt::Write;

use crate::csv::{
    push_fixed, read, AnyRow, Fallback, Kind, LineOut, PlainRow, Row, RowSink, Spec, Values,
};
use crate::error::{quote, Error};
use crate::types::{p2, Estimate, Event, Source, StopRecord, StopSource, UwbSample, VoSample, P2};

/// A truth sample (motion capture or simulation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TruthSample {
    /// Timestamp (s).
    pub t_s: f64,
    /// Position (mm), world frame.
    pub p_world_mm: P2,
    /// Index of the stop being hovered at, when known (the simulator writes it; −1 or
    /// empty while moving).
    pub stop: Option<i64>,
}

/// One stopping point of the plan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanStop {
    /// Position (mm), world frame.
    pub p_mm: P2,
    /// Planned hover time (s), if given.
    pub hover_s: Option<f64>,
}

/// A VO log and whether it carries the `reset` column (SPEC §7.3).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct VoLog {
    /// Samples in file order.
    pub samples: Vec<VoSample>,
    /// Whether the file has a `reset` column.
    pub has_reset: bool,
}

fn check_time(row: &Row, i: usize, t: f64, prev: &mut f64) -> Result<(), Error> {
    if t < *prev {
        return Err(row.error(
            i,
            format!(
                "expected non-decreasing timestamps, found {t} after {} (`scfuse import csv` \
                 drops the fewest rows out of order)",
                *prev
            ),
        ));
    }
    *prev = t;
    Ok(())
}

/// How a reader treats a timestamp before the previous one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backwards {
    /// A data error (SPEC §9): the default for SPEC §3 files.
    Error,
    /// Keep every row as it comes: the caller decides which to drop (the importers of
    /// real logs, by [`crate::import::keep_in_order`]).
    Keep,
}

/// Reads a UWB log: `t_s,x_mm,y_mm` and optional `z_mm`, `quality`.
pub fn read_uwb(file: &str, text: &str) -> Result<Vec<UwbSample>, Error> {
    read_uwb_with(file, text, Backwards::Error)
}

/// [`read_uwb`] with a choice for timestamps that go back.
pub fn read_uwb_with(file: &str, text: &str, back: Backwards) -> Result<Vec<UwbSample>, Error> {
    let mut r = UwbReader::new(back);
    let mut out = Vec::with_capacity(text.len() / 24);
    r.feed(file, text, &mut out)?;
    r.finish(file)?;
    // As `read_vo_with`.
    out.shrink_to_fit();
    Ok(out)
}

/// Whether [`read_uwb`] reads a column named `name` (`t_ms`, `x_m`, `quality`, …).
pub fn uwb_reads(name: &str) -> bool {
    UWB_SPECS.iter().any(|s| s.names(name))
}

/// Whether [`read_vo`] reads a column named `name` (`t_ms`, `x_m`, `yaw_rad`, …).
pub fn vo_reads(name: &str) -> bool {
    VO_SPECS.iter().any(|s| s.names(name))
}

const UWB_SPECS: [Spec; 5] = [
    Spec::req("t", Kind::Time),
    Spec::req("x", Kind::Length),
    Spec::req("y", Kind::Length),
    Spec::opt("z", Kind::Length),
    Spec::opt("quality", Kind::Number),
];

/// A sensor log's rows with their timestamps checked (SPEC §2: non-decreasing), fed a
/// chunk at a time (see [`crate::csv::Reader`]): what the UWB and VO readers share.
#[derive(Debug)]
struct TimedRows {
    csv: crate::csv::Reader<'static>,
    prev: f64,
    back: Backwards,
}

impl TimedRows {
    fn new(specs: &'static [Spec], back: Backwards) -> Self {
        Self {
            csv: crate::csv::Reader::new(specs, None),
            prev: f64::NEG_INFINITY,
            back,
        }
    }

    /// Reads the rows of `chunk` as `K` into `out`, each with its time (spec 0), their
    /// order checked as `back` says. A plain row ([`crate::csv::Reader::feed_any`]) that
    /// `K` cannot take as it is, or whose time goes back, is read again as a general row,
    /// which decides the error.
    fn feed<K: SensorRow>(
        &mut self,
        file: &str,
        chunk: &str,
        out: &mut Vec<K::Sample>,
    ) -> Result<(), Error> {
        let (prev, check) = (&mut self.prev, self.back == Backwards::Error);
        self.csv.feed_any(file, chunk, |row| match row {
            AnyRow::Plain(p) => Ok(plain_row::<K>(p, prev, check, out)),
            AnyRow::Full(r) => full_row::<K>(r, prev, check, out).map(|()| true),
        })
    }

    /// [`TimedRows::feed`] with every row read the general way: the reference the tests
    /// hold the plain path to.
    #[cfg(test)]
    fn feed_general<K: SensorRow>(
        &mut self,
        file: &str,
        chunk: &str,
        out: &mut Vec<K::Sample>,
    ) -> Result<(), Error> {
        let (prev, check) = (&mut self.prev, self.back == Backwards::Error);
        self.csv
            .feed(file, chunk, |r| full_row::<K>(r, prev, check, out))
    }
}

/// A plain row as `K`, if it can be taken as it is (its time not going back when
/// `check`).
#[inline]
fn plain_row<K: SensorRow>(
    p: &PlainRow,
    prev: &mut f64,
    check: bool,
    out: &mut Vec<K::Sample>,
) -> bool {
    let Ok(t) = p.req(0) else {
        return false;
    };
    if check && t < *prev {
        return false;
    }
    match K::read(p, t) {
        Ok(s) => {
            out.push(s);
            *prev = t;
            true
        }
        Err(Fallback) => false,
    }
}

/// A general row as `K`, its time checked when `check`.
fn full_row<K: SensorRow>(
    r: &Row,
    prev: &mut f64,
    check: bool,
    out: &mut Vec<K::Sample>,
) -> Result<(), Error> {
    let t = r.req(0)?;
    if check {
        check_time(r, 0, t, prev)?;
    }
    out.push(K::read(r, t)?);
    Ok(())
}

/// How a sensor log's row becomes a sample, written once for both kinds of row
/// ([`Values`]).
trait SensorRow {
    type Sample;
    fn read<R: Values>(r: &R, t: f64) -> Result<Self::Sample, R::Fail>;
}

struct UwbRow;

impl SensorRow for UwbRow {
    type Sample = UwbSample;
    #[inline]
    fn read<R: Values>(r: &R, t: f64) -> Result<UwbSample, R::Fail> {
        Ok(UwbSample {
            t_s: t,
            p_world_mm: p2(r.req(1)?, r.req(2)?),
            z_mm: r.num(3)?,
            quality: r.num(4)?,
        })
    }
}

struct VoRow;

impl SensorRow for VoRow {
    type Sample = VoSample;
    #[inline]
    fn read<R: Values>(r: &R, t: f64) -> Result<VoSample, R::Fail> {
        let confidence = r.num(6)?;
        if let Some(c) = confidence {
            if !(0.0..=3.0).contains(&c) {
                return Err(r.fail(6, || {
                    format!("column confidence: expected a value in 0..3, found {c}")
                }));
            }
        }
        Ok(VoSample {
            t_s: t,
            p_vo_mm: p2(r.req(1)?, r.req(2)?),
            z_mm: r.num(3)?,
            yaw_rad: r.num(4)?,
            reset: r.int(5)?,
            confidence,
            platform_yaw_rad: r.num(7)?,
        })
    }
}

/// The UWB reader fed a chunk at a time (see [`crate::csv::Reader`]).
#[derive(Debug)]
pub struct UwbReader(TimedRows);

impl UwbReader {
    /// A reader with the given rule for timestamps that go back.
    pub fn new(back: Backwards) -> Self {
        Self(TimedRows::new(&UWB_SPECS, back))
    }

    /// Reads the rows of `chunk` (ending at a line boundary) into `out`.
    pub fn feed(&mut self, file: &str, chunk: &str, out: &mut Vec<UwbSample>) -> Result<(), Error> {
        self.0.feed::<UwbRow>(file, chunk, out)
    }

    /// Ends the input (an empty file or one without rows is an error).
    pub fn finish(&self, file: &str) -> Result<(), Error> {
        self.0.csv.finish(file).map(|_| ())
    }
}

/// Reads a VO log: `t_s,x_mm,y_mm` and optional `z_mm`, `yaw_rad`, `reset`,
/// `confidence` (0..3), `platform_yaw_rad`.
pub fn read_vo(file: &str, text: &str) -> Result<VoLog, Error> {
    read_vo_with(file, text, Backwards::Error)
}

/// [`read_vo`] with a choice for timestamps that go back.
pub fn read_vo_with(file: &str, text: &str, back: Backwards) -> Result<VoLog, Error> {
    let mut r = VoReader::new(back);
    let mut samples = Vec::with_capacity(text.len() / 24);
    r.feed(file, text, &mut samples)?;
    let has_reset = r.finish(file)?;
    // The capacity guessed from the text's length is up to twice the rows of a log of
    // long rows; a whole log is kept for the length of a command (`inspect`, `eval`).
    samples.shrink_to_fit();
    Ok(VoLog { samples, has_reset })
}

const VO_SPECS: [Spec; 8] = [
    Spec::req("t", Kind::Time),
    Spec::req("x", Kind::Length),
    Spec::req("y", Kind::Length),
    Spec::opt("z", Kind::Length),
    Spec::opt("yaw_rad", Kind::Number),
    Spec::opt("reset", Kind::Integer),
    Spec::opt("confidence", Kind::Number),
    Spec::opt("platform_yaw_rad", Kind::Number),
];

/// The VO reader fed a chunk at a time (see [`crate::csv::Reader`]).
#[derive(Debug)]
pub struct VoReader(TimedRows);

impl VoReader {
    /// A reader with the given rule for timestamps that go back.
    pub fn new(back: Backwards) -> Self {
        Self(TimedRows::new(&VO_SPECS, back))
    }

    /// Whether the header has a `reset` column (known once the header has been read).
    pub fn has_reset(&self) -> Option<bool> {
        self.0.csv.layout().map(|l| l.has(5))
    }

    /// Reads the rows of `chunk` (ending at a line boundary) into `out`.
    pub fn feed(&mut self, file: &str, chunk: &str, out: &mut Vec<VoSample>) -> Result<(), Error> {
        self.0.feed::<VoRow>(file, chunk, out)
    }

    /// Ends the input; returns whether the log has a `reset` column.
    pub fn finish(&self, file: &str) -> Result<bool, Error> {
        self.0.csv.finish(file).map(|(layout, _)| layout.has(5))
    }
}

/// Reads a truth file: `t_s,x_mm,y_mm` and an optional `stop` (hovered stop index).
pub fn read_truth(file: &str, text: &str) -> Result<Vec<TruthSample>, Error> {
    const S: [Spec; 4] = [
        Spec::req("t", Kind::Time),
        Spec::req("x", Kind::Length),
        Spec::req("y", Kind::Length),
        Spec::opt("stop", Kind::Integer),
    ];
    let mut out = Vec::new();
    let mut prev = f64::NEG_INFINITY;
    read(file, text, &S, None, |r| {
        let t = r.req(0)?;
        check_time(r, 0, t, &mut prev)?;
        out.push(TruthSample {
            t_s: t,
            p_world_mm: p2(r.req(1)?, r.req(2)?),
            stop: r.int(3)?.filter(|&s| s >= 0),
        });
        Ok(())
    })?;
    Ok(out)
}

/// Reads a plan: `x_mm,y_mm` (optional `hover_s`), or headerless `x,y` rows in mm.
/// At least two stops are required.
pub fn read_plan(file: &str, text: &str) -> Result<Vec<PlanStop>, Error> {
    const S: [Spec; 3] = [
        Spec::req("x", Kind::Length),
        Spec::req("y", Kind::Length),
        Spec::opt("hover_s", Kind::Number),
    ];
    let mut out = Vec::new();
    let mut last_line = 0;
    read(file, text, &S, Some(2), |r| {
        last_line = r.line;
        let hover_s = r.num(2)?;
        if hover_s.is_some_and(|h| h < 0.0) {
            return Err(r.error(
                2,
                format!(
                    "column hover_s: expected a non-negative number, found {}",
                    quote(r.text(2).unwrap_or_default())
                ),
            ));
        }
        out.push(PlanStop {
            p_mm: p2(r.req(0)?, r.req(1)?),
            hover_s,
        });
        Ok(())
    })?;
    if out.len() < 2 {
        return Err(Error::parse(
            file,
            last_line,
            1,
            "expected a plan of at least two stopping points, found one",
        ));
    }
    Ok(out)
}

/// Reads a fused output file (`t_s,x_mm,y_mm,source`, optional `mutual_err_mm`).
pub fn read_fused(file: &str, text: &str) -> Result<Vec<Estimate>, Error> {
    const S: [Spec; 5] = [
        Spec::req("t", Kind::Time),
        Spec::req("x", Kind::Length),
        Spec::req("y", Kind::Length),
        Spec::req("source", Kind::Text),
        Spec::opt("mutual_err", Kind::Length),
    ];
    let mut out = Vec::new();
    let mut prev = f64::NEG_INFINITY;
    read(file, text, &S, None, |r| {
        let t = r.req(0)?;
        check_time(r, 0, t, &mut prev)?;
        let source = match r.text(3).unwrap_or("") {
            "vo" => Source::Vo,
            "uwb" => Source::Uwb,
            "fused" => Source::Fused,
            other => {
                return Err(r.error(
                    3,
                    format!(
                        "column source: expected vo, uwb or fused, found {}",
                        quote(other)
                    ),
                ))
            }
        };
        out.push(Estimate {
            t_s: t,
            p_world_mm: p2(r.req(1)?, r.req(2)?),
            source,
            mutual_err_mm: r.num(4)?,
            var_mm2: None,
        });
        Ok(())
    })?;
    Ok(out)
}

/// Reads the estimates of `scfuse stream`'s standard output (NDJSON, one object a line;
/// the events, which carry an `event` key, are skipped): `t_s`, `x_mm`, `y_mm`, `source`
/// and an optional `mutual_err_mm`, held to what [`read_fused`] holds the CSV to.
pub fn read_fused_ndjson(file: &str, text: &str) -> Result<Vec<Estimate>, Error> {
    let mut out = Vec::new();
    let mut prev = f64::NEG_INFINITY;
    let (mut lines, mut events) = (0, 0usize);
    for (k, line) in text.lines().enumerate() {
        let line_no = k + 1;
        lines = line_no;
        let t = line.trim_start();
        let lead = line.len() - t.len();
        let t = t.trim_end();
        if t.is_empty() {
            continue;
        }
        let v: serde_json::Value = serde_json::from_str(t).map_err(|e| {
            Error::parse(
                file,
                line_no,
                lead + e.column().max(1),
                format!(
                    "expected a JSON object of `scfuse stream`'s output: {}",
                    crate::error::json_error_text(&e)
                ),
            )
        })?;
        let Some(o) = v.as_object() else {
            return Err(Error::parse(
                file,
                line_no,
                lead + 1,
                format!("expected a JSON object, found {}", quote(t)),
            ));
        };
        if o.contains_key("event") {
            events += 1;
            continue;
        }
        // Where a key's value is in the line (its key's first quote; the object's start
        // when the key is missing), and the value as written.
        let at = |key: &str| crate::error::json_key_column(lead, t, key);
        let found = |key: &str| crate::error::json_found(o.get(key));
        let num = |key: &str| -> Result<f64, Error> {
            o.get(key)
                .and_then(serde_json::Value::as_f64)
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    Error::parse(
                        file,
                        line_no,
                        at(key),
                        format!("key {key}: expected a finite number, found {}", found(key)),
                    )
                })
        };
        let t_s = num("t_s")?;
        if t_s < prev {
            return Err(Error::parse(
                file,
                line_no,
                at("t_s"),
                format!("key t_s: expected non-decreasing timestamps, found {t_s} after {prev}"),
            ));
        }
        prev = t_s;
        let source = match o.get("source").and_then(serde_json::Value::as_str) {
            Some("vo") => Source::Vo,
            Some("uwb") => Source::Uwb,
            Some("fused") => Source::Fused,
            _ => {
                return Err(Error::parse(
                    file,
                    line_no,
                    at("source"),
                    format!(
                        "key source: expected vo, uwb or fused, found {}",
                        found("source")
                    ),
                ))
            }
        };
        let mutual_err_mm = match o.get("mutual_err_mm") {
            None | Some(serde_json::Value::Null) => None,
            Some(_) => Some(num("mutual_err_mm")?),
        };
        out.push(Estimate {
            t_s,
            p_world_mm: p2(num("x_mm")?, num("y_mm")?),
            source,
            mutual_err_mm,
            var_mm2: None,
        });
    }
    if out.is_empty() {
        return Err(Error::parse(
            file,
            lines + 1,
            1,
            format!(
                "expected at least one estimate (a line with t_s, x_mm, y_mm and source), found none in {} ({})",
                crate::error::counted(lines, "lines"),
                crate::error::counted(events, "events"),
            ),
        ));
    }
    Ok(out)
}

/// Reads a stops output file (SPEC §3) back: index, estimate and source of each stop.
pub fn read_stops(file: &str, text: &str) -> Result<Vec<(usize, Option<P2>, StopSource)>, Error> {
    const S: [Spec; 4] = [
        Spec::req("index", Kind::Integer),
        Spec::req("est_x", Kind::Length),
        Spec::req("est_y", Kind::Length),
        Spec::req("source", Kind::Text),
    ];
    let mut out = Vec::new();
    read(file, text, &S, None, |r| {
        let idx = r
            .int(0)?
            .ok_or_else(|| r.error(0, "column index: expected an integer, found an empty field"))?;
        let idx = usize::try_from(idx)
            .map_err(|_| r.error(0, "column index: expected a non-negative integer"))?;
        let source = match r.text(3).unwrap_or("") {
            "vo" => StopSource::Vo,
            "cluster" => StopSource::Cluster,
            "density" => StopSource::Density,
            "missed" => StopSource::Missed,
            other => {
                return Err(r.error(
                    3,
                    format!(
                        "column source: expected vo, cluster, density or missed, found {}",
                        quote(other)
                    ),
                ))
            }
        };
        let est = match (r.text(1).unwrap_or(""), r.text(2).unwrap_or("")) {
            ("", "") => None,
            _ => Some(p2(r.req(1)?, r.req(2)?)),
        };
        out.push((idx, est, source));
        Ok(())
    })
    .map_err(|e| match e {
        // `fuse` writes the header alone for a method without a detector.
        Error::Parse { msg, file, line, col } if msg == crate::csv::NO_DATA_ROWS => {
            let without: Vec<&str> = crate::Method::ALL
                .into_iter()
                .filter(|m| !m.has_detector())
                .map(crate::Method::name)
                .collect();
            Error::Parse {
                msg: format!(
                    "{msg}: a method without a stop detector ({}) writes the header only; evaluate its output without --stops",
                    without.join(", ")
                ),
                file,
                line,
                col,
            }
        }
        e => e,
    })?;
    Ok(out)
}

fn opt_fixed(buf: &mut String, v: Option<f64>, d: u32) {
    if let Some(v) = v {
        push_fixed(buf, v, d);
    }
}

/// Writes the fused output (SPEC §3): `t_s,x_mm,y_mm,source,mutual_err_mm`.
pub fn write_fused(rows: &[Estimate]) -> String {
    let mut s = Vec::with_capacity(40 * rows.len() + 64);
    s.extend_from_slice(FUSED_HEADER.as_bytes());
    push_fused(&mut s, rows);
    // Only ASCII was written.
    String::from_utf8(s).unwrap_or_default()
}

/// The header line of the fused output.
pub const FUSED_HEADER: &str = "t_s,x_mm,y_mm,source,mutual_err_mm\n";

/// Appends fused output rows (no header) to `s`: [`write_fused`] a chunk at a time. Each
/// row is built on the stack ([`LineOut`]) and appended whole; a row with a number too
/// large for that is written field by field instead.
pub fn push_fused(s: &mut Vec<u8>, rows: &[Estimate]) {
    s.reserve(48 * rows.len());
    let mut line = LineOut::new();
    for e in rows {
        fused_row(&mut line, e);
        if !line.append_to(s) {
            fused_row_slow(s, e);
        }
    }
}

/// [`fused_row`] straight into `s`, out of line: it only runs for huge numbers.
#[cold]
fn fused_row_slow(s: &mut Vec<u8>, e: &Estimate) {
    fused_row(s, e);
}

/// One fused row, `t_s,x_mm,y_mm,source,mutual_err_mm` and its newline, into `w`.
#[inline(always)]
fn fused_row(w: &mut impl RowSink, e: &Estimate) {
    w.fixed(e.t_s, 6);
    w.text(b",");
    w.fixed(e.p_world_mm.x, 3);
    w.text(b",");
    w.fixed(e.p_world_mm.y, 3);
    w.text(b",");
    w.text(e.source.name().as_bytes());
    w.text(b",");
    if let Some(m) = e.mutual_err_mm {
        w.fixed(m, 3);
    }
    w.text(b"\n");
}

/// Writes the stops output (SPEC §3), with `n_points,k2_reached,diverged` at the end.
pub fn write_stops(stops: &[StopRecord]) -> String {
    let mut s = String::from(
        "index,plan_x_mm,plan_y_mm,est_x_mm,est_y_mm,source,t_start_s,t_end_s,corrected,wx_mm,wy_mm,n_points,k2_reached,diverged\n",
    );
    for r in stops {
        let _ = write!(s, "{},", r.index);
        push_fixed(&mut s, r.plan_mm.x, 3);
        s.push(',');
        push_fixed(&mut s, r.plan_mm.y, 3);
        s.push(',');
        opt_fixed(&mut s, r.est_mm.map(|p| p.x), 3);
        s.push(',');
        opt_fixed(&mut s, r.est_mm.map(|p| p.y), 3);
        s.push(',');
        s.push_str(r.source.name());
        s.push(',');
        opt_fixed(&mut s, r.t_start_s, 6);
        s.push(',');
        opt_fixed(&mut s, r.t_end_s, 6);
        let _ = write!(s, ",{},", u8::from(r.corrected));
        push_fixed(&mut s, r.w_mm.x, 3);
        s.push(',');
        push_fixed(&mut s, r.w_mm.y, 3);
        let _ = writeln!(
            s,
            ",{},{},{}",
            r.n_points,
            u8::from(r.k2_reached),
            u8::from(r.diverged)
        );
    }
    s
}

/// Writes events as NDJSON, one object a line with `t_s` and `event` first.
pub fn write_events(events: &[Event]) -> String {
    let mut s = String::with_capacity(96 * events.len());
    for e in events {
        s.push_str(&event_json(e));
        s.push('\n');
    }
    s
}

/// One event as a JSON object (no newline).
pub fn event_json(e: &Event) -> String {
    // Events hold only finite numbers, strings and enums: serialisation cannot fail.
    serde_json::to_string(e).unwrap_or_default()
}

/// Writes a UWB log in SPEC §3 format.
pub fn write_uwb(samples: &[UwbSample]) -> String {
    let with_z = samples.iter().any(|u| u.z_mm.is_some());
    let with_q = samples.iter().any(|u| u.quality.is_some());
    let mut s = String::with_capacity(32 * samples.len() + 32);
    s.push_str("t_s,x_mm,y_mm");
    s.push_str(if with_z { ",z_mm" } else { "" });
    s.push_str(if with_q { ",quality\n" } else { "\n" });
    for u in samples {
        push_fixed(&mut s, u.t_s, 6);
        s.push(',');
        push_fixed(&mut s, u.p_world_mm.x, 3);
        s.push(',');
        push_fixed(&mut s, u.p_world_mm.y, 3);
        if with_z {
            s.push(',');
            opt_fixed(&mut s, u.z_mm, 3);
        }
        if with_q {
            s.push(',');
            opt_fixed(&mut s, u.quality, 3);
        }
        s.push('\n');
    }
    s
}

/// Writes a VO log in SPEC §3 format; `with_reset` adds the `reset` column.
pub fn write_vo(samples: &[VoSample], with_reset: bool) -> String {
    let with_z = samples.iter().any(|v| v.z_mm.is_some());
    let with_yaw = samples.iter().any(|v| v.yaw_rad.is_some());
    let with_conf = samples.iter().any(|v| v.confidence.is_some());
    let mut s = String::with_capacity(48 * samples.len() + 64);
    s.push_str("t_s,x_mm,y_mm");
    for (on, name) in [
        (with_reset, ",reset"),
        (with_z, ",z_mm"),
        (with_yaw, ",yaw_rad"),
        (with_conf, ",confidence"),
    ] {
        if on {
            s.push_str(name);
        }
    }
    s.push('\n');
    for v in samples {
        push_fixed(&mut s, v.t_s, 6);
        s.push(',');
        push_fixed(&mut s, v.p_vo_mm.x, 3);
        s.push(',');
        push_fixed(&mut s, v.p_vo_mm.y, 3);
        if with_reset {
            let _ = write!(s, ",{}", v.reset.unwrap_or(0));
        }
        if with_z {
            s.push(',');
            opt_fixed(&mut s, v.z_mm, 3);
        }
        if with_yaw {
            s.push(',');
            opt_fixed(&mut s, v.yaw_rad, 6);
        }
        if with_conf {
            s.push(',');
            opt_fixed(&mut s, v.confidence, 0);
        }
        s.push('\n');
    }
    s
}

/// Writes a truth file with the `stop` column.
pub fn write_truth(samples: &[TruthSample]) -> String {
    let mut s = String::with_capacity(40 * samples.len() + 32);
    s.push_str("t_s,x_mm,y_mm,stop\n");
    for v in samples {
        push_fixed(&mut s, v.t_s, 6);
        s.push(',');
        push_fixed(&mut s, v.p_world_mm.x, 3);
        s.push(',');
        push_fixed(&mut s, v.p_world_mm.y, 3);
        let _ = writeln!(s, ",{}", v.stop.unwrap_or(-1));
    }
    s
}

/// Writes a plan with its hover times where known.
pub fn write_plan(stops: &[PlanStop]) -> String {
    let mut s = String::from("x_mm,y_mm,hover_s\n");
    for p in stops {
        push_fixed(&mut s, p.p_mm.x, 3);
        s.push(',');
        push_fixed(&mut s, p.p_mm.y, 3);
        s.push(',');
        opt_fixed(&mut s, p.hover_s, 3);
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    use proptest::strategy::Strategy;

    /// `stream`'s output read back (`eval`): the events skipped, each estimate's keys
    /// checked, and a bad one named by the file's line, the column of its key and the
    /// value found, never the whole line (nor serde's own position, which counts within
    /// the one line it parsed).
    #[test]
    fn stream_output_is_read_back_and_its_faults_located() {
        let good = "{\"t_s\":0.5,\"event\":\"mode\",\"source\":\"uwb\"}\n\
                    {\"t_s\":0.5,\"x_mm\":1.5,\"y_mm\":-2,\"source\":\"uwb\",\"mutual_err_mm\":null}\n\
                    \n  {\"t_s\":0.6,\"x_mm\":3,\"y_mm\":4,\"source\":\"vo\",\"mutual_err_mm\":7.25}\n";
        let e = read_fused_ndjson("s.ndjson", good).expect("reads");
        assert_eq!(e.len(), 2);
        assert_eq!(
            (e[0].t_s, e[0].p_world_mm, e[0].source),
            (0.5, p2(1.5, -2.0), Source::Uwb)
        );
        assert_eq!((e[1].source, e[1].mutual_err_mm), (Source::Vo, Some(7.25)));
        let ok = "{\"t_s\":1,\"x_mm\":1,\"y_mm\":2,\"source\":\"vo\"}\n";
        for (text, want) in [
            (
                format!("{ok}{{\"t_s\":2,\"x_mm\":1,\"y_mm\":2,\"source\":\"magic\"}}\n"),
                "s.ndjson:2:28: key source: expected vo, uwb or fused, found \"magic\"",
            ),
            (
                format!("{ok}{{\"t_s\":2,\"x_mm\":null,\"y_mm\":2,\"source\":\"vo\"}}\n"),
                "s.ndjson:2:10: key x_mm: expected a finite number, found null",
            ),
            (
                format!("{ok}{{\"t_s\":2,\"y_mm\":2,\"source\":\"vo\"}}\n"),
                "s.ndjson:2:1: key x_mm: expected a finite number, found nothing",
            ),
            (
                format!("{ok}{{\"t_s\":0.5,\"x_mm\":1,\"y_mm\":2,\"source\":\"vo\"}}\n"),
                "s.ndjson:2:2: key t_s: expected non-decreasing timestamps, found 0.5 after 1",
            ),
            (
                format!("{ok}   {{\"t_s\":2,,}}\n"),
                "s.ndjson:2:13: expected a JSON object of `scfuse stream`'s output: key must be a string",
            ),
            (
                format!("{ok}[1, 2]\n"),
                "s.ndjson:2:1: expected a JSON object, found \"[1, 2]\"",
            ),
            (
                "{\"event\":\"stop\",\"t_s\":0}\n{\"event\":\"stop\",\"t_s\":1}\n".to_string(),
                "s.ndjson:3:1: expected at least one estimate (a line with t_s, x_mm, y_mm and source), found none in 2 lines (2 events)",
            ),
        ] {
            let e = read_fused_ndjson("s.ndjson", &text).unwrap_err().to_string();
            assert_eq!(e, want, "{text}");
        }
    }

    #[test]
    fn vo_confidence_out_of_range_is_located() {
        let text = "t_s,x_mm,y_mm,confidence\n0.0,1,2,3\n0.1,1,2,4\n";
        let e = read_vo("v.csv", text).unwrap_err().to_string();
        assert_eq!(
            e,
            "v.csv:3:9: column confidence: expected a value in 0..3, found 4"
        );
        let ok = read_vo(
            "v.csv",
            "t_s,x_mm,y_mm,confidence\n0.0,1,2,0\n0.1,1,2,2.5\n",
        )
        .unwrap();
        assert_eq!(ok.samples[1].confidence, Some(2.5));
    }

    /// Reads `text` as a `K` log with every row read the general way.
    fn read_general_as<K: SensorRow>(specs: &'static [Spec], text: &str, back: Backwards) -> String
    where
        K::Sample: std::fmt::Debug,
    {
        let mut r = TimedRows::new(specs, back);
        let mut out = Vec::new();
        let res = r
            .feed_general::<K>("f.csv", text, &mut out)
            .and_then(|()| r.csv.finish("f.csv").map(|_| ()))
            .map(|()| out);
        format!("{res:?}")
    }

    /// Reads `text` as a VO log and as a UWB log with every row read the general way.
    fn read_general(text: &str, back: Backwards) -> String {
        let vo = read_general_as::<VoRow>(&VO_SPECS, text, back);
        let uwb = read_general_as::<UwbRow>(&UWB_SPECS, text, back);
        format!("{vo}\n{uwb}")
    }

    /// The same through the readers, whose rows of plain decimals take the fast path, fed
    /// in chunks cut after the lines `cuts` name (as `fuse` reads a log).
    fn read_fast(text: &str, back: Backwards, cuts: &[usize]) -> String {
        let lines: Vec<&str> = text.split_inclusive('\n').collect();
        let mut bounds: Vec<usize> = cuts.iter().map(|c| c % (lines.len() + 1)).collect();
        bounds.push(lines.len());
        bounds.sort_unstable();
        let chunks: Vec<String> = bounds
            .iter()
            .scan(0, |start, &b| {
                let c = lines[*start..b].concat();
                *start = b;
                Some(c)
            })
            .collect();
        // Every chunk through `feed`: the samples or the first error.
        fn fed<T>(
            chunks: &[String],
            mut feed: impl FnMut(&str, &mut Vec<T>) -> Result<(), Error>,
        ) -> Result<Vec<T>, Error> {
            let mut out = Vec::new();
            chunks
                .iter()
                .try_for_each(|c| feed(c, &mut out))
                .map(|()| out)
        }
        let mut vr = VoReader::new(back);
        let vo =
            fed(&chunks, |c, o| vr.feed("f.csv", c, o)).and_then(|v| vr.finish("f.csv").map(|_| v));
        let mut ur = UwbReader::new(back);
        let uwb = fed(&chunks, |c, o| ur.feed("f.csv", c, o))
            .and_then(|v| ur.finish("f.csv").map(|()| v));
        format!("{vo:?}\n{uwb:?}")
    }

    proptest::proptest! {
        #[test]
        fn plain_rows_read_as_general_rows(
            header in proptest::sample::select(vec![
                "t_s,x_mm,y_mm,yaw_rad,confidence",
                "t_s,x_mm,y_mm,z_mm,reset,confidence,quality",
                "x_mm,t_s,y_mm,reset,platform_yaw_rad",
                "t_ms,x_m,y_mm,reset",
                "t_s,x_mm,y_mm",
            ]),
            rows in proptest::collection::vec(
                (
                    proptest::collection::vec(
                        proptest::prop_oneof![
                            12 => (-3000i32..3000, 0u32..4).prop_map(|(v, d)| format!("{:.*}", d as usize, f64::from(v) / 7.0)),
                            4 => (0i32..6).prop_map(|v| v.to_string()),
                            1 => proptest::sample::select(vec!["", "-1", "4", "1.0", "1e3", " 2", "x", "+3", "-0", "0012", "1234567890123456"]).prop_map(str::to_string),
                        ],
                        8,
                    ),
                    proptest::prop_oneof![20 => proptest::strategy::Just(0i32), 1 => -1i32..=1],
                ),
                1..12,
            ),
            keep in proptest::bool::ANY,
            ends in proptest::collection::vec(
                proptest::sample::select(vec!["\n", "\n", "\n", "\n", "\n", "\r\n", "\n\n", "\n# note\n", "\n  \n", "\r"]),
                12,
            ),
            last_newline in proptest::bool::ANY,
            cuts in proptest::collection::vec(0usize..30, 0..4),
        ) {
            // Whatever the rows (out of order, wrong width, confidence out of range, an
            // integer column with a point, units to scale, text) and the lines between
            // them (CRLF, blank, comments, a lone carriage return), fed whole or in chunks
            // cut at line boundaries, the readers give the samples, or the error at its
            // line and column, of reading every row the general way. Most rows have the
            // header's width, so that most files are read to the end.
            let width = header.split(',').count() as i32;
            let mut text = format!("{header}\n");
            for (i, (fields, off)) in rows.iter().enumerate() {
                let n = (width + off).clamp(1, 8) as usize;
                text.push_str(&fields[..n].join(","));
                if i + 1 < rows.len() || last_newline {
                    text.push_str(ends[i]);
                }
            }
            let back = if keep { Backwards::Keep } else { Backwards::Error };
            proptest::prop_assert_eq!(read_fast(&text, back, &cuts), read_general(&text, back), "{:?}", text);
        }
    }

    proptest::proptest! {
        #[test]
        fn fused_rows_built_on_the_stack_read_as_field_by_field(
            rows in proptest::collection::vec(
                (0.0f64..1e7, proptest::prop_oneof![-3e4f64..3e4, -1e16f64..1e16], -3e4f64..3e4, 0u8..3, proptest::option::of(proptest::prop_oneof![0.0f64..1e4, 0.0f64..1e17])),
                1..20,
            ),
        ) {
            // The line path gives the bytes of the field-by-field one, including rows
            // with numbers too large for it.
            let est: Vec<Estimate> = rows
                .iter()
                .map(|&(t, x, y, s, m)| Estimate {
                    t_s: t,
                    p_world_mm: p2(x, y),
                    source: [Source::Vo, Source::Uwb, Source::Fused][usize::from(s)],
                    mutual_err_mm: m,
                    var_mm2: None,
                })
                .collect();
            let mut fast = Vec::new();
            push_fused(&mut fast, &est);
            let mut slow = Vec::new();
            est.iter().for_each(|e| fused_row(&mut slow, e));
            proptest::prop_assert_eq!(String::from_utf8(fast).unwrap(), String::from_utf8(slow).unwrap());
        }
    }

    #[test]
    fn uwb_round_trip_and_backwards_time() {
        let u = read_uwb("u.csv", "t_s,x_mm,y_mm\n0.0,1.0,2.0\n0.5,3,4\n").expect("ok");
        assert_eq!(u.len(), 2);
        let back = read_uwb("u.csv", &write_uwb(&u)).expect("ok");
        assert_eq!(u, back);
        let e = read_uwb("u.csv", "t_s,x_mm,y_mm\n1.0,1,2\n0.5,3,4\n")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "u.csv:3:1: expected non-decreasing timestamps, found 0.5 after 1 (`scfuse import \
             csv` drops the fewest rows out of order)"
        );
    }

    #[test]
    fn vo_reset_and_confidence() {
        let v = read_vo(
            "v.csv",
            "reset,t_s,x_m,y_m,confidence\n0,0,0.001,0,3\n1,0.005,0,0,\n",
        )
        .expect("ok");
        assert!(v.has_reset);
        assert_eq!(v.samples[0].p_vo_mm, p2(1.0, 0.0));
        assert_eq!(v.samples[1].reset, Some(1));
        assert_eq!(v.samples[1].confidence, None);
        let e = read_vo("v.csv", "t_s,x_mm,y_mm,confidence\n0,0,0,7\n")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("v.csv:2:7:"), "{e}");
        let e = read_vo("v.csv", "t_s,x_mm,y_mm,reset\n0,0,0,1.5\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("v.csv:2:7: column reset: expected an integer"),
            "{e}"
        );
    }

    #[test]
    fn plans_with_and_without_header() {
        let p = read_plan("p.csv", "# plan\n1000,0\n1500,0\n").expect("headerless");
        assert_eq!(p.len(), 2);
        let p = read_plan("p.csv", "y_m,x_m,hover_s\n0,1,5\n1,1,\n").expect("header");
        assert_eq!(p[0].p_mm, p2(1000.0, 0.0));
        assert_eq!(p[0].hover_s, Some(5.0));
        let e = read_plan("p.csv", "1000,0\n").unwrap_err().to_string();
        assert!(e.contains("at least two"), "{e}");
        let e = read_plan("p.csv", "").unwrap_err().to_string();
        assert!(e.contains("empty file"), "{e}");
        let e = read_plan("p.csv", "1000,0\n1500,x\n")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("p.csv:2:6:"), "{e}");
    }

    #[test]
    fn fused_and_stops_round_trip() {
        let rows = vec![Estimate {
            t_s: 1.25,
            p_world_mm: p2(1.0, -2.0),
            source: Source::Vo,
            mutual_err_mm: Some(3.5),
            var_mm2: None,
        }];
        let text = write_fused(&rows);
        assert_eq!(
            text,
            "t_s,x_mm,y_mm,source,mutual_err_mm\n1.250000,1.000,-2.000,vo,3.500\n"
        );
        assert_eq!(
            read_fused("f", &text).expect("ok")[0].mutual_err_mm,
            Some(3.5)
        );
        let e = read_fused("f", "t_s,x_mm,y_mm,source\n0,0,0,gps\n")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("f:2:7: column source"), "{e}");
        let st = vec![StopRecord::bare(
            0,
            p2(1000.0, 0.0),
            None,
            StopSource::Missed,
        )];
        let text = write_stops(&st);
        assert!(
            text.lines()
                .nth(1)
                .expect("row")
                .starts_with("0,1000.000,0.000,,,missed,,,0,0.000,0.000"),
            "{text}"
        );
        assert_eq!(
            read_stops("s", &text).expect("ok"),
            vec![(0, None, StopSource::Missed)]
        );
        let odd = text.replace(",missed,", ",skipped,");
        assert_eq!(
            read_stops("s.csv", &odd)
                .expect_err("bad source")
                .to_string(),
            "s.csv:2:20: column source: expected vo, cluster, density or missed, found \"skipped\""
        );
    }

    #[test]
    fn a_stops_file_of_a_method_without_a_detector_is_told_as_such() {
        let header = write_stops(&[]);
        let e = read_stops("s.csv", &header)
            .expect_err("no rows")
            .to_string();
        assert!(
            e.starts_with("s.csv:2:1: expected data rows after the header, found none: a method without a stop detector (fusion-avg, fusion-direct, vo, uwb, ctra-uwb) writes the header only"),
            "{e}"
        );
    }
}
