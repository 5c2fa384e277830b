//! `scfuse stream`: the real-time mode (SPEC §13). Records come in from stdin or UDP, go
//! through the same pipeline as `scfuse fuse`, and come out as NDJSON on stdout (flushed
//! per line) and, optionally, as MAVLink to the autopilot.
//!
//! Bounds (no buffer grows with the length of the run): one line or datagram is at most
//! `--max-line-bytes`; the queue between the reader and the fuser holds at most
//! `QUEUE` lines (stdin waits when it is full; UDP drops, counts and reports); the pipeline's
//! own bounds are in the configuration (`detector.max_points`,
//! `correction.max_instance_vo`).

use std::io::{BufRead, Write};
use std::net::{SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use scfuse_core::config::{DelaySetting, VoFrame};
use scfuse_core::stream::{estimate_json, StreamEngine};
use scfuse_core::{Config, EventKind, Outputs};

use crate::mavlink_out::{UsecClock, VpeBuilder};

/// Lines queued between the reader and the fuser.
const QUEUE: usize = 8192;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum FrameArg {
    /// VO already in the plan frame.
    World,
    /// Each VO session (reset counter) in its own frame, anchored at stops.
    Session,
}

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Flight plan.
    #[arg(long)]
    plan: PathBuf,
    /// Configuration file (TOML).
    /// Repeat it to layer files, each over those before (a later file's keys win).
    #[arg(long)]
    config: Vec<PathBuf>,
    /// Read UDP datagrams on this address (one or more records a datagram) instead of
    /// stdin. Loopback unless --allow-remote.
    #[arg(long, value_name = "ADDR")]
    listen: Option<SocketAddr>,
    /// Allow --listen on a non-loopback address.
    #[arg(long, requires = "listen")]
    allow_remote: bool,
    /// Send VISION_POSITION_ESTIMATE and HEARTBEAT here (`udpout:127.0.0.1:14550`,
    /// `serial:/dev/ttyUSB0:57600`).
    #[arg(long, value_name = "ADDR")]
    mavlink: Option<String>,
    /// Clock of the MAVLink `usec` field.
    #[arg(long, value_enum, default_value = "sensor", requires = "mavlink")]
    usec_clock: UsecClock,
    /// Frame of the VO records (default: the configuration's, `auto` meaning world).
    #[arg(long, value_enum)]
    vo_frame: Option<FrameArg>,
    /// Shell command run (not waited for) on every VO restart request, with
    /// SCFUSE_T_S and SCFUSE_STOP in its environment.
    #[arg(long, value_name = "CMD")]
    on_restart: Option<String>,
    /// Longest accepted line or datagram (bytes).
    #[arg(long, default_value_t = scfuse_core::stream::MAX_LINE_BYTES)]
    max_line_bytes: usize,
}

enum Input {
    Line(Vec<u8>),
    Oversize(usize),
    Eof,
}

/// Reads one line of at most `cap` bytes; a longer one is consumed and reported by size.
fn read_capped(
    r: &mut impl BufRead,
    buf: &mut Vec<u8>,
    cap: usize,
) -> std::io::Result<Option<Result<(), usize>>> {
    buf.clear();
    let mut total = 0usize;
    loop {
        let chunk = match r.fill_buf() {
            Ok(c) => c,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        if chunk.is_empty() {
            return Ok(if total == 0 {
                None
            } else if total > cap {
                Some(Err(total))
            } else {
                Some(Ok(()))
            });
        }
        let (take, done) = match chunk.iter().position(|&b| b == b'\n') {
            Some(i) => (i + 1, true),
            None => (chunk.len(), false),
        };
        let piece = &chunk[..take];
        let body = if done {
            &piece[..piece.len() - 1]
        } else {
            piece
        };
        total += body.len();
        if total <= cap {
            buf.extend_from_slice(body);
        }
        r.consume(take);
        if done {
            return Ok(Some(if total > cap { Err(total) } else { Ok(()) }));
        }
    }
}

fn stdin_reader(tx: SyncSender<Input>, cap: usize) {
    let stdin = std::io::stdin();
    let mut r = stdin.lock();
    let mut buf = Vec::with_capacity(256);
    loop {
        let msg = match read_capped(&mut r, &mut buf, cap) {
            Ok(None) | Err(_) => Input::Eof,
            Ok(Some(Ok(()))) => Input::Line(buf.clone()),
            Ok(Some(Err(n))) => Input::Oversize(n),
        };
        let eof = matches!(msg, Input::Eof);
        if tx.send(msg).is_err() || eof {
            return;
        }
    }
}

/// Reads datagrams; what does not fit in the queue is counted in `dropped`, which the
/// fuser reports (nothing is lost silently).
fn udp_reader(sock: UdpSocket, tx: SyncSender<Input>, cap: usize, dropped: Arc<AtomicU64>) {
    let mut buf = vec![0u8; 65_536];
    loop {
        let n = match sock.recv(&mut buf) {
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(_) => return,
        };
        let offer = |m: Input| match tx.try_send(m) {
            Ok(()) => true,
            Err(TrySendError::Full(_)) => {
                dropped.fetch_add(1, Ordering::Relaxed);
                true
            }
            Err(TrySendError::Disconnected(_)) => false,
        };
        let alive = if n > cap {
            offer(Input::Oversize(n))
        } else {
            buf[..n]
                .split(|&b| b == b'\n')
                .filter(|l| !l.is_empty())
                .all(|l| offer(Input::Line(l.to_vec())))
        };
        if !alive {
            return;
        }
    }
}

struct Sinks<W: Write> {
    out: W,
    line: String,
    vpe: Option<VpeBuilder>,
    #[cfg(feature = "mavlink")]
    link: Option<crate::mavlink_out::Link>,
    on_restart: Option<String>,
    /// The `--on-restart` commands still running, with the stop and time they were run
    /// for.
    children: Vec<(std::process::Child, usize, f64)>,
    /// `--on-restart` commands that could not be started or that failed.
    restart_cmd_errors: u64,
    /// NDJSON lines not written because standard output failed while MAVLink went on.
    lines_lost: u64,
}

impl<W: Write> Sinks<W> {
    /// Writes `self.line` to standard output, flushed. Beyond SPEC: when standard output
    /// fails (a full disk, a logger that died) while MAVLink feeds the autopilot, that is
    /// said once on stderr and the lines are counted from then on instead, so that the
    /// autopilot keeps its position; without MAVLink the failure ends the stream.
    fn write_line(&mut self) -> Result<()> {
        if self.lines_lost > 0 {
            self.lines_lost += 1;
            return Ok(());
        }
        let written = self
            .out
            .write_all(self.line.as_bytes())
            .and_then(|()| self.out.flush());
        match written {
            Ok(()) => Ok(()),
            // A builder of MAVLink messages: the fused position goes to an autopilot.
            Err(e) if self.vpe.is_some() => {
                say!(
                    "scfuse: warning: writing standard output failed ({e}); its lines are \
                     dropped from now on (counted as stdout_lines_lost), and MAVLink goes on"
                );
                self.lines_lost = 1;
                Ok(())
            }
            Err(e) => Err(e).context("writing standard output"),
        }
    }

    fn emit(&mut self, out: &Outputs, yaw: Option<f64>, z: Option<f64>) -> Result<()> {
        for ev in &out.events {
            self.line.clear();
            self.line.push_str(&scfuse_core::io::event_json(ev));
            self.line.push('\n');
            self.write_line()?;
            match &ev.kind {
                EventKind::Correction { .. } | EventKind::VoAligned { .. } => {
                    if let Some(b) = self.vpe.as_mut() {
                        b.jump();
                    }
                }
                EventKind::VoRestart { index } => self.restart(ev.t_s, *index),
                _ => {}
            }
        }
        for e in &out.estimates {
            self.line.clear();
            estimate_json(&mut self.line, e);
            self.line.push('\n');
            self.write_line()?;
            if let Some(v) = self.vpe.as_mut().and_then(|b| b.offer(e, yaw, z)) {
                #[cfg(feature = "mavlink")]
                if let Some(l) = self.link.as_mut() {
                    l.vpe(&v);
                }
                #[cfg(not(feature = "mavlink"))]
                let _ = v;
            }
        }
        Ok(())
    }

    fn restart(&mut self, t: f64, index: usize) {
        let Some(cmd) = &self.on_restart else {
            return;
        };
        match std::process::Command::new("sh")
            .arg("-c")
            .arg(cmd)
            .env("SCFUSE_T_S", format!("{t:.6}"))
            .env("SCFUSE_STOP", index.to_string())
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::null())
            .spawn()
        {
            Ok(c) => self.children.push((c, index, t)),
            Err(e) => {
                self.restart_cmd_errors += 1;
                say!("scfuse: --on-restart for stop {index} at {t:.3} s could not be run: {e}");
            }
        }
    }

    /// Forgets the `--on-restart` commands that have ended, saying on stderr (and
    /// counting) each that failed: a T265 that was not rebooted is no silent matter.
    fn reap(&mut self) {
        let mut failed = 0;
        self.children
            .retain_mut(|(c, index, t)| match c.try_wait() {
                Ok(None) => true,
                Ok(Some(status)) => {
                    if !status.success() {
                        failed += 1;
                        say!("scfuse: --on-restart for stop {index} at {t:.3} s failed: {status}");
                    }
                    false
                }
                Err(e) => {
                    failed += 1;
                    say!("scfuse: --on-restart for stop {index} at {t:.3} s: {e}");
                    false
                }
            });
        self.restart_cmd_errors += failed;
    }

    /// At the end of the stream: waits up to [`RESTART_CMD_GRACE`] for the `--on-restart`
    /// commands still running, so that their failures are counted, and says how many are
    /// left running.
    fn reap_at_end(&mut self) {
        let until = Instant::now() + RESTART_CMD_GRACE;
        self.reap();
        while !self.children.is_empty() && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(10));
            self.reap();
        }
        if !self.children.is_empty() {
            say!(
                "scfuse: {} --on-restart command(s) still running at the end of the stream \
                 (not waited for)",
                self.children.len()
            );
        }
    }
}

/// The configuration a live stream runs: an estimated delay (`"auto"`), which replay takes
/// from the whole log, is estimated over the first `time.delay_check_s` seconds (a window
/// with too little motion doubled) and taken on from there ([`StreamEngine`]), which is
/// said on stderr (with no such window it is taken as 0, and the same check then has
/// nothing to report); a fitted VO frame
/// (`vo_frame = "estimate"`) is taken as the world frame, whose rotation or mirror the
/// opening check reports. Fixed delays are applied as replay applies them
/// ([`StreamEngine`] holds records for them); how long that holds the records is said on
/// stderr.
fn live(mut cfg: Config) -> Config {
    if matches!(cfg.time.uwb_delay_s, DelaySetting::Auto(_)) {
        if cfg.time.delay_check_s > 0.0 {
            say!(
                "scfuse: time.uwb_delay_s = \"auto\": stream estimates the UWB delay over \
                 the first {} s of the records (time.delay_check_s) and takes it on from \
                 there (a delay_estimate event); replay estimates it over the whole log",
                cfg.time.delay_check_s
            );
        } else {
            say!(
                "scfuse: warning: time.uwb_delay_s = \"auto\" with time.delay_check_s = 0 \
                 has no window to estimate the delay over live, and is taken as 0 by stream"
            );
            cfg.time.uwb_delay_s = DelaySetting::Fixed(0.0);
        }
    }
    if cfg.correction.vo_frame == VoFrame::Estimate {
        say!(
            "scfuse: warning: correction.vo_frame = \"estimate\" fits the whole log and is \
             taken as \"world\" by stream; a rotation or mirror of the VO frame is measured \
             over the first correction.frame_fit_s seconds and reported (--vo-frame session \
             places each VO session at the stops instead, SPEC §7.3)"
        );
        cfg.correction.vo_frame = VoFrame::World;
    }
    cfg
}

pub fn run(a: Args) -> Result<()> {
    // Without --listen the records come on standard input, which the plan or the
    // configuration must then not take.
    let mut inputs = vec![("--plan", a.plan.as_path())];
    inputs.extend(a.config.iter().map(|c| ("--config", c.as_path())));
    if a.listen.is_none() {
        inputs.push(("the records (no --listen)", std::path::Path::new("-")));
    }
    crate::files::one_stdin(&inputs)?;
    let cfg = live(crate::files::config(&a.config)?);
    let plan: Vec<_> = crate::files::plan(&a.plan)?
        .iter()
        .map(|s| s.p_mm)
        .collect();
    if a.max_line_bytes == 0 || a.max_line_bytes > 65_000 {
        bail!("--max-line-bytes must be between 1 and 65000");
    }
    let session = match a.vo_frame {
        Some(FrameArg::Session) => true,
        Some(FrameArg::World) => false,
        None => cfg.correction.vo_frame == VoFrame::Session,
    };
    let mut engine = StreamEngine::new(&cfg, &plan, session);
    if a.mavlink.is_some() {
        engine.watch_covariance(&cfg.mavlink);
    }
    if let Some(hold_s) = engine.hold_s() {
        let t = &cfg.time;
        say!(
            "scfuse: time.uwb_delay_s = {}, time.vo_delay_s = {} and time.arrival_jitter_s = \
             {} applied: records are held up to {} s (of their own time) to be merged on the \
             corrected times, and the estimates come that much later (README, \"On the \
             drone\")",
            t.uwb_delay(),
            t.vo_delay_s,
            t.arrival_jitter_s,
            hold_s
        );
    }

    #[cfg(not(feature = "mavlink"))]
    if a.mavlink.is_some() {
        bail!("this scfuse was built without the mavlink feature");
    }
    #[cfg(feature = "mavlink")]
    let link = a
        .mavlink
        .as_deref()
        .map(|addr| crate::mavlink_out::Link::open(addr, &cfg.mavlink))
        .transpose()?;
    let mut sinks = Sinks {
        out: std::io::BufWriter::new(std::io::stdout().lock()),
        line: String::with_capacity(256),
        vpe: a
            .mavlink
            .as_ref()
            .map(|_| VpeBuilder::new(&cfg.mavlink, a.usec_clock)),
        #[cfg(feature = "mavlink")]
        link,
        on_restart: a.on_restart.clone(),
        children: Vec::new(),
        restart_cmd_errors: 0,
        lines_lost: 0,
    };

    let term = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&term))
            .context("installing signal handlers")?;
    }
    let (tx, rx) = sync_channel::<Input>(QUEUE);
    let queue_dropped = Arc::new(AtomicU64::new(0));
    let cap = a.max_line_bytes;
    // A quiet spell releases the records held for the sensors' delays only on live input
    // (`StreamEngine::idle`): a file given as stdin has no clock.
    let live = a.listen.is_some() || !stdin_is_file();
    match a.listen {
        Some(addr) => {
            if !addr.ip().is_loopback() && !a.allow_remote {
                bail!("--listen {addr} is not a loopback address; add --allow-remote to accept records from the network");
            }
            let sock = UdpSocket::bind(addr).with_context(|| format!("cannot listen on {addr}"))?;
            say!(
                "scfuse: listening on udp {}",
                sock.local_addr().map_or(addr, |a| a)
            );
            let d = Arc::clone(&queue_dropped);
            std::thread::spawn(move || udp_reader(sock, tx, cap, d));
        }
        None => {
            std::thread::spawn(move || stdin_reader(tx, cap));
        }
    }

    let started = Instant::now();
    // Polls in a row that found no input: a lower bound on the quiet time, with no clock
    // read per record.
    let mut quiet_polls: u32 = 0;
    let mut next_heartbeat = Instant::now();
    let mut reported_dropped = 0u64;
    #[cfg(feature = "mavlink")]
    let heartbeat = |s: &mut Sinks<_>| {
        if let Some(l) = s.link.as_mut() {
            l.heartbeat();
        }
    };
    #[cfg(not(feature = "mavlink"))]
    let heartbeat = |_: &mut Sinks<_>| {};
    loop {
        if Instant::now() >= next_heartbeat {
            heartbeat(&mut sinks);
            next_heartbeat += Duration::from_secs(1);
        }
        report_dropped(
            &queue_dropped,
            &mut reported_dropped,
            &mut engine,
            &mut sinks,
        )?;
        if term.load(Ordering::Relaxed) {
            // Flush what was already queued, then stop.
            drain(&rx, &mut engine, &mut sinks)?;
            break;
        }
        match rx.recv_timeout(POLL) {
            Ok(Input::Eof) | Err(RecvTimeoutError::Disconnected) => break,
            Ok(m) => {
                quiet_polls = 0;
                handle(m, &mut engine, &mut sinks)?;
            }
            Err(RecvTimeoutError::Timeout) => {
                quiet_polls = quiet_polls.saturating_add(1);
                if live && engine.held() > 0 {
                    let quiet_s = f64::from(quiet_polls) * POLL.as_secs_f64();
                    let out = engine.idle(quiet_s).clone();
                    sinks.emit(&out, engine.last_vo_yaw(), engine.last_z_mm())?;
                }
            }
        }
        sinks.reap();
    }
    report_dropped(
        &queue_dropped,
        &mut reported_dropped,
        &mut engine,
        &mut sinks,
    )?;
    let yaw = engine.last_vo_yaw();
    let z = engine.last_z_mm();
    let out = engine.finish().clone();
    sinks.emit(&out, yaw, z)?;
    let elapsed = started.elapsed();
    sinks.reap_at_end();
    summary(&engine, &sinks, reported_dropped, elapsed);
    Ok(())
}

/// How long the end of a stream waits for `--on-restart` commands still running.
const RESTART_CMD_GRACE: Duration = Duration::from_secs(2);

/// How long the loop waits for input before it does its timed work (heartbeat, signals,
/// reaping, the quiet release); a timeout also measures the quiet.
const POLL: Duration = Duration::from_millis(100);

/// Whether standard input is a regular file (`stream < records.ndjson`), not a live pipe or
/// terminal.
#[cfg(unix)]
fn stdin_is_file() -> bool {
    use std::os::fd::AsFd;
    std::io::stdin()
        .as_fd()
        .try_clone_to_owned()
        .map(std::fs::File::from)
        .and_then(|f| f.metadata())
        .is_ok_and(|m| m.is_file())
}

#[cfg(not(unix))]
fn stdin_is_file() -> bool {
    false
}

/// Reports (as a warning event) datagrams the UDP reader could not queue since last time.
fn report_dropped<W: Write>(
    counter: &AtomicU64,
    reported: &mut u64,
    engine: &mut StreamEngine,
    sinks: &mut Sinks<W>,
) -> Result<()> {
    let now = counter.load(Ordering::Relaxed);
    if now == *reported {
        return Ok(());
    }
    let out = engine
        .dropped(now - *reported, "the input queue was full")
        .clone();
    *reported = now;
    sinks.emit(&out, engine.last_vo_yaw(), engine.last_z_mm())
}

fn handle<W: Write>(m: Input, engine: &mut StreamEngine, sinks: &mut Sinks<W>) -> Result<()> {
    let out = match m {
        Input::Line(l) => engine.push_line(&l),
        Input::Oversize(n) => engine.oversize(n),
        Input::Eof => return Ok(()),
    };
    // The outputs borrow the engine; copy the two scalars the sinks need first.
    let out = out.clone();
    sinks.emit(&out, engine.last_vo_yaw(), engine.last_z_mm())
}

fn drain<W: Write>(
    rx: &Receiver<Input>,
    engine: &mut StreamEngine,
    sinks: &mut Sinks<W>,
) -> Result<()> {
    while let Ok(m) = rx.try_recv() {
        if matches!(m, Input::Eof) {
            break;
        }
        handle(m, engine, sinks)?;
    }
    Ok(())
}

fn summary<W: Write>(engine: &StreamEngine, sinks: &Sinks<W>, udp_dropped: u64, elapsed: Duration) {
    let s = engine.stats();
    let stops = engine.pipeline().stops();
    let missed = stops
        .iter()
        .filter(|r| r.source == scfuse_core::StopSource::Missed)
        .count();
    // The UWB fixes the rate rules beyond SPEC filtered on position alone, and those fitted
    // from a filled window of few fixes (`fuse` notes both).
    let rules = engine.pipeline().rate_rules();
    let mut line = format!(
        "scfuse: stream summary: lines={} records={} accepted={} malformed={} oversize={} rejected={} queue_dropped={} estimates={} events={} stops={} missed={} restarts={} uwb_position_only_sparse={} uwb_position_only_dense={} uwb_fits_few={} seconds={:.3}",
        s.lines,
        s.records,
        s.accepted,
        s.malformed,
        s.oversize,
        s.rejected,
        udp_dropped,
        s.estimates,
        s.events,
        stops.len(),
        missed,
        engine.pipeline().restarts(),
        rules.sparse,
        rules.dense,
        rules.few,
        elapsed.as_secs_f64()
    );
    #[cfg(feature = "mavlink")]
    if let Some(l) = &sinks.link {
        line.push_str(&format!(
            " mavlink_vpe={} mavlink_heartbeats={} mavlink_errors={} mavlink_reopened={} \
             mavlink_dropped={} mavlink_undelivered={}",
            l.sent_vpe, l.sent_heartbeats, l.send_errors, l.reopened, l.dropped, l.undelivered
        ));
    }
    if sinks.lines_lost > 0 {
        line.push_str(&format!(" stdout_lines_lost={}", sinks.lines_lost));
    }
    if sinks.restart_cmd_errors > 0 {
        line.push_str(&format!(" restart_cmd_errors={}", sinks.restart_cmd_errors));
    }
    // Accepted, and skipped by `ekf.skip_repeats` or `ekf.skip_zero_fixes` (beyond SPEC).
    let st = engine.pipeline().stats();
    if st.repeats_skipped > 0 {
        line.push_str(&format!(" uwb_repeats_skipped={}", st.repeats_skipped));
    }
    if st.zeros_skipped > 0 {
        line.push_str(&format!(" uwb_zeros_skipped={}", st.zeros_skipped));
    }
    say!("{line}");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn capped_lines() {
        let data = b"short\nthis line is far too long\n\nlast";
        let mut r = std::io::BufReader::with_capacity(4, &data[..]);
        let mut buf = Vec::new();
        assert_eq!(read_capped(&mut r, &mut buf, 10).expect("io"), Some(Ok(())));
        assert_eq!(buf, b"short");
        assert_eq!(
            read_capped(&mut r, &mut buf, 10).expect("io"),
            Some(Err(25))
        );
        assert_eq!(read_capped(&mut r, &mut buf, 10).expect("io"), Some(Ok(())));
        assert!(buf.is_empty());
        assert_eq!(read_capped(&mut r, &mut buf, 10).expect("io"), Some(Ok(())));
        assert_eq!(buf, b"last");
        assert_eq!(read_capped(&mut r, &mut buf, 10).expect("io"), None);
    }
}
