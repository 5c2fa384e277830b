//! `scfuse fuse` as a stream: the two logs are read and parsed a chunk at a time on their
//! own threads, merged in timestamp order (SPEC §2, by [`scfuse_core::run::next_merged`],
//! the rule of `run::merged`),
//! pushed through the same [`Pipeline`] as every other mode, and the fused rows are
//! formatted and written on a third thread, the events as they come. Memory stays bounded
//! by the chunk size and the channel depths whatever the length of the flight (only the
//! stop records, one per plan stop, are kept), and parsing, fusing and writing overlap on
//! a multi-core machine.
//!
//! The output goes to a temporary file beside the target, put into place
//! ([`crate::replace::replace`]) when the whole replay succeeded, so that a reader error
//! half-way never leaves a truncated output behind (standard output is written as it
//! goes).

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::sync::{Arc, OnceLock};

use anyhow::{anyhow, Context, Result};
use scfuse_core::io::{self, Backwards, UwbReader, VoReader};
use scfuse_core::methods::{session_mode, Pipeline};
use scfuse_core::run::{self, RunOutput};
use scfuse_core::{Config, Estimate, Outputs, Sample, UwbSample, VoSample, P2};

use crate::affinity::Helpers;
use crate::replace::Staged;

/// Bytes read from a log at a time.
const CHUNK_BYTES: usize = 1 << 17;
/// Bytes of a log's first read. The reads double from it up to [`CHUNK_BYTES`], so that
/// the fusing thread, which waits for the first chunk of both logs, starts early, and
/// each next chunk is parsed while it works through the one before.
const FIRST_CHUNK_BYTES: usize = 1 << 14;
/// Chunks in flight between the VO reader and the fuser, and between the fuser and the
/// writer.
const DEPTH: usize = 4;
/// Chunks in flight between the UWB reader and the fuser. A UWB chunk holds minutes of
/// flight at 27 Hz where a VO chunk holds seconds: read further ahead, the UWB reader
/// would parse its whole log in one turn on the helpers' CPU while the fuser waited for
/// the VO reader there.
const UWB_DEPTH: usize = 1;
/// Estimates handed to the writer at a time.
const OUT_BATCH: usize = 4096;
/// The longest line a log may have (its reader's buffer never grows past it).
const MAX_LINE_BYTES: usize = 16 << 20;

/// A parsed chunk, or the error that ended the log.
type Msg<T> = Result<Vec<T>>;

fn open(path: &Path) -> Result<Box<dyn Read + Send>> {
    if path.as_os_str() == "-" {
        crate::files::take_stdin()?;
        return Ok(Box::new(std::io::stdin()));
    }
    let f =
        std::fs::File::open(path).with_context(|| format!("{}: cannot read", path.display()))?;
    Ok(Box::new(f))
}

/// Reads `path` in chunks that end at line boundaries and parses each with `parse(name,
/// Some(text), out)`; `parse(name, None, out)` ends the input. Runs on its own thread.
/// Parsed chunks come back emptied through the returned sender, so their memory is reused
/// instead of being mapped and faulted in afresh for every chunk.
fn spawn_reader<T: Send + 'static>(
    path: PathBuf,
    depth: usize,
    helpers: Helpers,
    mut parse: impl FnMut(&str, Option<&str>, &mut Vec<T>) -> Result<(), scfuse_core::Error>
        + Send
        + 'static,
) -> (Receiver<Msg<T>>, SyncSender<Vec<T>>) {
    let (tx, rx) = sync_channel::<Msg<T>>(depth);
    let (back_tx, back_rx) = sync_channel::<Vec<T>>(depth + 2);
    std::thread::spawn(move || {
        let name = path.display().to_string();
        let mut run = |tx: &SyncSender<Msg<T>>| -> Result<()> {
            // The first chunk is read wherever the scheduler puts this thread, and only
            // then is the thread kept to the helpers' CPUs: the fusing thread waits for
            // the first chunk of both logs, and on two CPUs the readers would otherwise
            // take turns on one of them while the other stood idle.
            let mut entered = false;
            let mut chunk = FIRST_CHUNK_BYTES;
            let mut src = open(&path)?;
            let mut buf: Vec<u8> = Vec::with_capacity(2 * CHUNK_BYTES);
            let mut line = 1usize;
            let mut eof = false;
            while !eof {
                // Appends up to a chunk into the spare capacity, without zeroing it first.
                let n = (&mut src)
                    .take(chunk as u64)
                    .read_to_end(&mut buf)
                    .with_context(|| format!("{name}: cannot read"))?;
                eof = n == 0;
                // Doubled here, before a line too long for the buffer reads on.
                chunk = (2 * chunk).min(CHUNK_BYTES);
                // Parse up to the last complete line (everything at the end of input).
                let cut = if eof {
                    buf.len()
                } else {
                    match memchr::memrchr(b'\n', &buf) {
                        Some(p) => p + 1,
                        None if buf.len() > MAX_LINE_BYTES => {
                            return Err(anyhow!(
                                "{name}:{line}:1: expected a line of at most 16 MiB, found a longer one"
                            ));
                        }
                        None => continue,
                    }
                };
                let text = scfuse_core::csv::utf8_from(&name, &buf[..cut], line)?;
                let mut out = back_rx
                    .try_recv()
                    .unwrap_or_else(|_| Vec::with_capacity(cut / 32));
                parse(&name, Some(text), &mut out)?;
                line += memchr::memchr_iter(b'\n', &buf[..cut]).count();
                buf.drain(..cut);
                if !out.is_empty() && tx.send(Ok(out)).is_err() {
                    return Ok(()); // the fuser stopped
                }
                if !entered {
                    helpers.enter();
                    entered = true;
                }
            }
            parse(&name, None, &mut Vec::new())?;
            Ok(())
        };
        if let Err(e) = run(&tx) {
            let _ = tx.send(Err(e));
        }
    });
    (rx, back_tx)
}

/// One log as a sequence of samples pulled from its reader thread.
struct Feed<T> {
    rx: Receiver<Msg<T>>,
    back: SyncSender<Vec<T>>,
    chunk: Vec<T>,
    at: usize,
    ended: bool,
}

impl<T> Feed<T> {
    fn new((rx, back): (Receiver<Msg<T>>, SyncSender<Vec<T>>)) -> Self {
        Self {
            rx,
            back,
            chunk: Vec::new(),
            at: 0,
            ended: false,
        }
    }

    /// The next sample, without taking it.
    fn peek(&mut self) -> Result<Option<&T>> {
        Ok(self.rest()?.first())
    }

    /// The samples of the current chunk not yet taken, the next chunk once it is done
    /// (empty at the end of the log), without taking them.
    fn rest(&mut self) -> Result<&[T]> {
        while self.at == self.chunk.len() && !self.ended {
            match self.rx.recv() {
                Ok(Ok(c)) => {
                    let mut done = std::mem::replace(&mut self.chunk, c);
                    done.clear();
                    let _ = self.back.try_send(done);
                    self.at = 0;
                }
                Ok(Err(e)) => return Err(e),
                Err(_) => self.ended = true,
            }
        }
        Ok(self.chunk.get(self.at..).unwrap_or_default())
    }

    fn take(&mut self) {
        self.advance(1);
    }

    /// Takes the next `n` samples (at most those [`Feed::rest`] gave).
    fn advance(&mut self, n: usize) {
        self.at += n;
    }
}

/// What the fuser hands the writer.
enum Batch {
    /// Rows to write.
    Rows(Vec<Estimate>),
    /// The replay succeeded: put the output in place. Without it the output is dropped.
    Commit,
}

/// Formats and writes fused rows on its own thread.
/// Emptied batches come back through the returned receiver for reuse.
#[allow(clippy::type_complexity)]
fn spawn_writer(
    path: PathBuf,
    helpers: Helpers,
) -> Result<(
    SyncSender<Batch>,
    Receiver<Vec<Estimate>>,
    std::thread::JoinHandle<Result<()>>,
)> {
    let (tx, rx) = sync_channel::<Batch>(DEPTH);
    let (back_tx, back_rx) = sync_channel::<Vec<Estimate>>(DEPTH + 2);
    let stdout = path.as_os_str() == "-";
    // The temporary file to move into place at the end, for an output that is a file.
    let staged = (!stdout).then(|| crate::replace::staged(&path)).flatten();
    let mut sink: Box<dyn Write + Send> = if stdout {
        Box::new(std::io::stdout())
    } else {
        Box::new(create(&path, staged.as_ref())?)
    };
    let h = std::thread::spawn(move || -> Result<()> {
        helpers.enter();
        let name = path.display().to_string();
        let mut text = Vec::with_capacity(48 * OUT_BATCH);
        text.extend_from_slice(io::FUSED_HEADER.as_bytes());
        let mut commit = false;
        let written = (|| -> Result<()> {
            for b in rx {
                match b {
                    Batch::Rows(mut rows) => {
                        io::push_fused(&mut text, &rows);
                        sink.write_all(&text)
                            .with_context(|| format!("{name}: cannot write"))?;
                        text.clear();
                        rows.clear();
                        let _ = back_tx.try_send(rows);
                    }
                    Batch::Commit => commit = true,
                }
            }
            // What is left is the header when no rows came: written for a run that ends
            // well (a file of no rows), not for one that failed before its first row, so
            // that standard output then carries nothing but the error on stderr.
            if commit {
                sink.write_all(&text)
                    .with_context(|| format!("{name}: cannot write"))?;
            }
            sink.flush()
                .with_context(|| format!("{name}: cannot write"))
        })();
        drop(sink);
        if let Some(Staged { tmp, dest }) = staged {
            let complete = commit && written.is_ok();
            let r = if complete {
                crate::replace::replace(&tmp, &dest)
            } else {
                Ok(())
            };
            if !complete || r.is_err() {
                let _ = std::fs::remove_file(&tmp);
            }
            r.with_context(|| format!("{name}: cannot write"))?;
        }
        written
    });
    Ok((tx, back_rx, h))
}

/// Opens what an output at `path` is written to as it goes: its temporary file, in a
/// folder created if need be, or, not staged, the device or pipe itself
/// ([`crate::replace::staged`]).
fn create(path: &Path, staged: Option<&Staged>) -> Result<std::fs::File> {
    let to = match staged {
        None => path,
        Some(Staged { tmp, .. }) => {
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("{}: cannot create folder", dir.display()))?;
            }
            tmp
        }
    };
    std::fs::File::create(to).with_context(|| format!("{}: cannot write", path.display()))
}

/// The events file, written as events come (NDJSON), into place on success.
struct EventSink {
    path: PathBuf,
    /// The temporary file and where it goes, for events written to a file.
    staged: Option<Staged>,
    file: std::io::BufWriter<std::fs::File>,
}

impl EventSink {
    fn create(path: &Path) -> Result<Self> {
        let staged = crate::replace::staged(path);
        let file = create(path, staged.as_ref())?;
        Ok(Self {
            path: path.to_path_buf(),
            staged,
            file: std::io::BufWriter::new(file),
        })
    }

    fn write(&mut self, events: &[scfuse_core::Event]) -> Result<()> {
        for e in events {
            writeln!(self.file, "{}", io::event_json(e))
                .with_context(|| format!("{}: cannot write", self.path.display()))?;
        }
        Ok(())
    }

    fn commit(mut self) -> Result<()> {
        self.file
            .flush()
            .with_context(|| format!("{}: cannot write", self.path.display()))?;
        match &self.staged {
            Some(Staged { tmp, dest }) => crate::replace::replace(tmp, dest)
                .with_context(|| format!("{}: cannot write", self.path.display())),
            None => Ok(()),
        }
    }
}

impl Drop for EventSink {
    fn drop(&mut self) {
        // After a commit the temporary file has been moved into place and this does nothing.
        if let Some(Staged { tmp, .. }) = &self.staged {
            let _ = std::fs::remove_file(tmp);
        }
    }
}

/// Replays the logs at `uwb` and `vo` through `cfg.method` (which must not need the
/// whole logs: no `uwb_delay_s = "auto"`, no `vo_frame = "estimate"`), writing the fused
/// rows to `out` and the events to `events` as they come. Returns the stops, restarts,
/// counters and warnings (the estimates and events are not kept). The reader and writer
/// threads run where `helpers` says ([`crate::affinity`]).
pub fn fuse(
    cfg: &Config,
    plan: &[P2],
    uwb: &Path,
    vo: &Path,
    out: &Path,
    events: Option<&Path>,
    helpers: &Helpers,
) -> Result<RunOutput> {
    // The VO header says whether the log is in sessions (SPEC §7.3); the pipeline needs it
    // before its first sample.
    let has_reset = Arc::new(OnceLock::new());
    let v_rx = spawn_reader(vo.to_path_buf(), DEPTH, helpers.clone(), {
        let mut r = VoReader::new(Backwards::Error);
        let has_reset = Arc::clone(&has_reset);
        move |name, text, out: &mut Vec<VoSample>| {
            let res = match text {
                Some(text) => r.feed(name, text, out),
                None => r.finish(name).map(|_| ()),
            };
            if let Some(h) = r.has_reset() {
                let _ = has_reset.set(h);
            }
            res
        }
    });
    // Spawned second: the fusing thread waits for the VO log's first chunk first.
    let u_rx = spawn_reader(uwb.to_path_buf(), UWB_DEPTH, helpers.clone(), {
        let mut r = UwbReader::new(Backwards::Error);
        move |name, text, out: &mut Vec<UwbSample>| match text {
            Some(text) => r.feed(name, text, out),
            None => r.finish(name),
        }
    });
    let mut uf = Feed::new(u_rx);
    let mut vf = Feed::new(v_rx);
    // Pull the first VO chunk so the header has been read.
    vf.peek()?;
    let has_reset = has_reset.get().copied().unwrap_or(false);
    let mut p = Pipeline::new(cfg.method, cfg, plan, session_mode(cfg, has_reset));
    let (w_tx, w_back, writer) = spawn_writer(out.to_path_buf(), helpers.clone())?;
    let mut o = Outputs {
        estimates: Vec::with_capacity(OUT_BATCH),
        events: Vec::new(),
    };
    // Events to standard output are kept and written at the end, after the rows.
    let keep_events = events.is_some_and(|p| p.as_os_str() == "-");
    let mut ev_sink = events
        .filter(|_| !keep_events)
        .map(EventSink::create)
        .transpose()?;
    let delays = (cfg.time.uwb_delay(), cfg.time.vo_delay_s);
    let result = (|| -> Result<()> {
        // After each sample: its events to their sink, a full batch of rows to the writer.
        let mut after = |o: &mut Outputs| -> Result<()> {
            if !o.events.is_empty() && !keep_events {
                if let Some(e) = ev_sink.as_mut() {
                    e.write(&o.events)?;
                }
                o.events.clear();
            }
            if o.estimates.len() >= OUT_BATCH {
                let fresh = w_back
                    .try_recv()
                    .unwrap_or_else(|_| Vec::with_capacity(OUT_BATCH));
                let rows = std::mem::replace(&mut o.estimates, fresh);
                w_tx.send(Batch::Rows(rows))
                    .map_err(|_| anyhow!("the output writer stopped"))?;
            }
            Ok(())
        };
        // Replay's merge (`run::next_merged`), with the VO samples before each UWB one read
        // straight from their chunk against the one UWB sample ahead: at 200 Hz against
        // 27 Hz, most samples need no look at the UWB feed.
        loop {
            let next_uwb = uf.peek()?.copied();
            loop {
                let vo = vf.rest()?;
                let mut used = 0;
                for v in vo {
                    let Some(s @ Sample::Vo(_)) =
                        run::next_merged(next_uwb.as_ref(), Some(v), delays)
                    else {
                        break;
                    };
                    used += 1;
                    p.push(&s, &mut o);
                    after(&mut o)?;
                }
                let chunk_done = used == vo.len() && used > 0;
                vf.advance(used);
                if !chunk_done {
                    break;
                }
            }
            let Some(s) = run::next_merged(next_uwb.as_ref(), None, delays) else {
                break;
            };
            uf.take();
            p.push(&s, &mut o);
            after(&mut o)?;
        }
        Ok(())
    })();
    if let Err(e) = result {
        drop(w_tx);
        // The writer sees no commit and removes its temporary file. If it stopped first
        // (a full disk), its error is the one to report.
        return match writer.join() {
            Ok(Err(we)) => Err(we),
            _ => Err(e),
        };
    }
    p.finish(&mut o);
    if let Some(e) = ev_sink.as_mut() {
        e.write(&o.events)?;
        o.events.clear();
    }
    let rows = std::mem::take(&mut o.estimates);
    let _ = w_tx.send(Batch::Rows(rows));
    let _ = w_tx.send(Batch::Commit);
    drop(w_tx);
    writer
        .join()
        .map_err(|_| anyhow!("the output writer panicked"))??;
    if let Some(e) = ev_sink {
        e.commit()?;
    }
    if keep_events {
        crate::files::write(Path::new("-"), &io::write_events(&o.events))?;
    }
    Ok(RunOutput::of(&p, Outputs::default()))
}
