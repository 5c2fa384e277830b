//! The fused position to the autopilot as ArduPilot and PX4 expect external navigation:
//! MAVLink 2 VISION_POSITION_ESTIMATE with covariance and reset counter, and a HEARTBEAT
//! (SPEC §13). Every unit and frame conversion (mm → m, world → NED) happens here and
//! nowhere else.

use scfuse_core::config::MavlinkConfig;
use scfuse_core::{Estimate, P2};

/// World (mm) → autopilot local NED (m).
#[derive(Clone, Copy, Debug)]
pub struct NedFrame {
    cos: f64,
    sin: f64,
    theta: f64,
    origin_mm: [f64; 3],
}

impl NedFrame {
    /// The frame of the configuration.
    pub fn new(m: &MavlinkConfig) -> Self {
        let (sin, cos) = m.world_to_enu_rad.sin_cos();
        Self {
            cos,
            sin,
            theta: m.world_to_enu_rad,
            origin_mm: m.origin_mm,
        }
    }

    /// NED position (m) of a world point (mm) at height `z_mm`.
    pub fn position_m(&self, p: P2, z_mm: f64) -> [f64; 3] {
        let (dx, dy) = (p.x - self.origin_mm[0], p.y - self.origin_mm[1]);
        let east = self.cos * dx - self.sin * dy;
        let north = self.sin * dx + self.cos * dy;
        [
            north / 1000.0,
            east / 1000.0,
            -(z_mm - self.origin_mm[2]) / 1000.0,
        ]
    }

    /// NED yaw (rad, clockwise from north) of a world yaw (rad, counter-clockwise from x).
    pub fn yaw(&self, yaw_world: f64) -> f64 {
        scfuse_core::ekf::wrap_angle(std::f64::consts::FRAC_PI_2 - (yaw_world + self.theta))
    }
}

/// The upper triangle (row-major, 21 entries) of the diagonal 6×6 pose covariance.
pub fn covariance(pos_var_m2: f64, z_var_m2: f64, angle_var_rad2: f64) -> [f32; 21] {
    let mut c = [0.0f32; 21];
    // Diagonal positions of rows 0..5 in the packed upper triangle.
    for (i, &k) in [0usize, 6, 11, 15, 18, 20].iter().enumerate() {
        c[k] = match i {
            0 | 1 => pos_var_m2,
            2 => z_var_m2,
            _ => angle_var_rad2,
        } as f32;
    }
    c
}

/// What one VISION_POSITION_ESTIMATE carries, before encoding.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vpe {
    /// Timestamp (µs).
    pub usec: u64,
    /// NED position (m).
    pub ned_m: [f64; 3],
    /// NED yaw (rad).
    pub yaw: f64,
    /// Packed covariance.
    pub covariance: [f32; 21],
    /// Jumps so far.
    pub reset_counter: u8,
}

/// Which clock stamps the messages.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum UsecClock {
    /// The estimate's timestamp (the sensors' clock).
    Sensor,
    /// The companion computer's clock when sending.
    System,
}

/// Rate cap in data time, reset counter and the conversions: everything but the socket.
#[derive(Clone, Debug)]
pub struct VpeBuilder {
    frame: NedFrame,
    cfg: MavlinkConfig,
    clock: UsecClock,
    last_sent_t: Option<f64>,
    /// Jumps of the estimate so far (wrapping).
    pub reset_counter: u8,
}

impl VpeBuilder {
    /// A builder for the configuration.
    pub fn new(cfg: &MavlinkConfig, clock: UsecClock) -> Self {
        Self {
            frame: NedFrame::new(cfg),
            cfg: cfg.clone(),
            clock,
            last_sent_t: None,
            reset_counter: 0,
        }
    }

    /// Counts a jump of the estimate (a correction, a re-anchoring).
    pub fn jump(&mut self) {
        self.reset_counter = self.reset_counter.wrapping_add(1);
    }

    /// The message for `e` if the rate cap lets it through.
    pub fn offer(&mut self, e: &Estimate, vo_yaw: Option<f64>, z_mm: Option<f64>) -> Option<Vpe> {
        let period = 1.0 / self.cfg.rate_hz;
        // A tiny tolerance keeps a 200 Hz stream from aliasing below 30 Hz.
        if self.last_sent_t.is_some_and(|t| e.t_s - t < period - 1e-6) {
            return None;
        }
        self.last_sent_t = Some(e.t_s);
        let usec = match self.clock {
            UsecClock::Sensor => (e.t_s.max(0.0) * 1e6).round() as u64,
            UsecClock::System => std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_micros() as u64),
        };
        let pos_var_m2 = e
            .var_mm2
            .map_or(self.cfg.vo_var_m2, |v| (v / 1e6).max(1e-12));
        Some(Vpe {
            usec,
            ned_m: self.frame.position_m(e.p_world_mm, z_mm.unwrap_or(0.0)),
            yaw: vo_yaw.map_or(0.0, |y| self.frame.yaw(y)),
            covariance: covariance(pos_var_m2, self.cfg.z_var_m2, self.cfg.angle_var_rad2),
            reset_counter: self.reset_counter,
        })
    }
}

/// Where a [`Link`]'s messages go: a MAVLink connection (or, in tests, a stand-in).
#[cfg(feature = "mavlink")]
pub trait Transport: Send {
    /// Sends one message: whether it went anywhere (a `udpin` link that no peer has sent
    /// to yet has no one to send to), or the error's text when it failed.
    fn send(
        &mut self,
        header: &mavlink::MavHeader,
        msg: &mavlink::dialects::common::MavMessage,
    ) -> Result<bool, String>;
}

/// An error's text on one line (the mavlink crate's print over several).
#[cfg(feature = "mavlink")]
fn one_line(e: impl std::fmt::Display) -> String {
    e.to_string()
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(feature = "mavlink")]
impl Transport for mavlink::Connection<mavlink::dialects::common::MavMessage> {
    fn send(
        &mut self,
        header: &mavlink::MavHeader,
        msg: &mavlink::dialects::common::MavMessage,
    ) -> Result<bool, String> {
        // The crate sends nothing, and says it wrote 0 bytes, where it has no peer.
        mavlink::MavConnection::send(self, header, msg)
            .map(|n| n > 0)
            .map_err(one_line)
    }
}

/// MAVLink 2 frames written to a byte sink: the transports of `tcpout:` and `file:`,
/// which [`Link::open`] opens itself. With `tlog`, each frame follows the wall-clock time
/// it was written at (µs since the UNIX epoch, 8 bytes big-endian): the telemetry log of
/// MAVProxy and QGroundControl, which their tools replay and plot.
///
/// A write that stops part of the way through a frame (a `tcpout:` peer that stopped
/// reading for [`TCP_WRITE_TIMEOUT`]) leaves the rest of that frame pending: the next send
/// writes it first, so the byte stream never holds a cut frame followed by another one,
/// which would cost the peer's parser the next message too. A send that cannot finish
/// the pending rest fails without starting its own frame.
#[cfg(feature = "mavlink")]
struct Frames<W> {
    sink: W,
    tlog: bool,
    buf: Vec<u8>,
    /// Bytes of `buf` already written: `buf[written..]` is a frame's pending rest.
    written: usize,
}

#[cfg(feature = "mavlink")]
impl<W> Frames<W> {
    fn new(sink: W, tlog: bool) -> Self {
        Self {
            sink,
            tlog,
            buf: Vec::with_capacity(300),
            written: 0,
        }
    }
}

#[cfg(feature = "mavlink")]
impl<W: std::io::Write> Frames<W> {
    /// Writes what is left of `buf`, keeping count of what went, until all of it has or
    /// a write fails.
    fn write_rest(&mut self) -> std::io::Result<()> {
        while self.written < self.buf.len() {
            match self.sink.write(&self.buf[self.written..]) {
                Ok(0) => return Err(std::io::ErrorKind::WriteZero.into()),
                Ok(n) => self.written += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }
}

#[cfg(feature = "mavlink")]
impl<W: std::io::Write + Send> Transport for Frames<W> {
    fn send(
        &mut self,
        header: &mavlink::MavHeader,
        msg: &mavlink::dialects::common::MavMessage,
    ) -> Result<bool, String> {
        // A frame cut short before goes on first (see [`Frames`]).
        self.write_rest().map_err(one_line)?;
        // One write a message, its time and frame together.
        self.buf.clear();
        self.written = 0;
        if self.tlog {
            let us = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_micros() as u64);
            self.buf.extend_from_slice(&us.to_be_bytes());
        }
        mavlink::write_v2_msg(&mut self.buf, *header, msg).map_err(one_line)?;
        self.write_rest().map_err(one_line)?;
        Ok(true)
    }
}

/// The kinds of `--mavlink` address [`Link::open`] takes: the mavlink crate opens the
/// first four, scfuse the last two ([`tcp_opener`], [`file_opener`]).
#[cfg(feature = "mavlink")]
pub const KINDS: [&str; 6] = ["udpout", "udpin", "udpbcast", "serial", "tcpout", "file"];

/// How long opening a `tcpout:` link may take. The stream waits for it, at the start and
/// at each try to open a broken link again (at most every [`REOPEN_EVERY`]): an autopilot
/// or a SITL on the companion computer or its network answers in well under this, and an
/// address that does not answer costs the stream no more than this a second.
#[cfg(feature = "mavlink")]
pub const TCP_CONNECT_TIMEOUT: std::time::Duration = std::time::Duration::from_millis(200);

/// How long one send on a `tcpout:` link may block (a peer that stopped reading): past
/// it the send fails, is counted, and [`BROKEN_AFTER`] such failures reopen the link.
#[cfg(feature = "mavlink")]
pub const TCP_WRITE_TIMEOUT: std::time::Duration = std::time::Duration::from_millis(50);

/// Opens `tcpout:HOST:PORT` (`target` = `HOST:PORT`): a TCP client to an autopilot's
/// MAVLink port (ArduPilot's SITL listens on 5760). The mavlink crate's own `tcpout`
/// connects with no time limit and sends with none, which would stall the stream behind
/// an address that does not answer; this one is bounded by [`TCP_CONNECT_TIMEOUT`] and
/// [`TCP_WRITE_TIMEOUT`]. The name is resolved once, here.
#[cfg(feature = "mavlink")]
fn tcp_opener(target: &str) -> std::io::Result<Opener> {
    use std::net::{TcpStream, ToSocketAddrs};
    let addrs: Vec<_> = target.to_socket_addrs()?.collect();
    if addrs.is_empty() {
        return Err(std::io::Error::other(format!(
            "{target} resolves to no address"
        )));
    }
    Ok(Box::new(move || {
        let mut last = None;
        for a in &addrs {
            match TcpStream::connect_timeout(a, TCP_CONNECT_TIMEOUT) {
                Ok(s) => {
                    s.set_nodelay(true)?;
                    s.set_write_timeout(Some(TCP_WRITE_TIMEOUT))?;
                    return Ok(Box::new(Frames::new(s, false)) as Box<dyn Transport>);
                }
                Err(e) => last = Some(e),
            }
        }
        Err(last.unwrap_or_else(|| std::io::Error::other("no address to connect to")))
    }))
}

/// Opens `file:PATH`: the frames written to `path`, as they would go on the wire (a
/// recording for pymavlink's `mavlink_connection(PATH, notimestamps=True)`), or, for a
/// path ending in `.tlog`, as a telemetry log ([`Frames`]: each frame after its time,
/// which MAVProxy's and QGroundControl's tools open as they are). The file is created,
/// or emptied, at the first open and appended to when a broken link is opened again. The
/// mavlink crate's `file:` reads a file and sends nothing, so scfuse opens this kind
/// itself.
#[cfg(feature = "mavlink")]
fn file_opener(path: &str) -> Opener {
    let tlog = path.ends_with(".tlog");
    let path = std::path::PathBuf::from(path);
    let mut opened = false;
    Box::new(move || {
        let f = std::fs::OpenOptions::new()
            .create(true)
            .write(true)
            .append(opened)
            .truncate(!opened)
            .open(&path)?;
        opened = true;
        Ok(Box::new(Frames::new(f, tlog)) as Box<dyn Transport>)
    })
}

/// Opens a [`Transport`] (again).
#[cfg(feature = "mavlink")]
pub type Opener = Box<dyn FnMut() -> std::io::Result<Box<dyn Transport>> + Send>;

/// Sends that fail one after another before a [`Link`] takes its transport for broken
/// and opens it again: one failure can be a datagram refused for a moment, three in a row
/// at 30 Hz are a link gone (a USB serial adapter unplugged, a flight controller
/// rebooting).
#[cfg(feature = "mavlink")]
pub const BROKEN_AFTER: u32 = 3;

/// How often (wall clock) a broken [`Link`] tries to open its transport again.
#[cfg(feature = "mavlink")]
pub const REOPEN_EVERY: std::time::Duration = std::time::Duration::from_secs(1);

/// A MAVLink link: encodes and sends. It never stops the stream: a send that fails is
/// counted, and after [`BROKEN_AFTER`] in a row the transport is dropped and opened
/// again, at once and then at most every [`REOPEN_EVERY`], the messages meanwhile counted
/// as dropped (beyond SPEC §13, which names the messages, not the link's failures).
#[cfg(feature = "mavlink")]
pub struct Link {
    transport: Option<Box<dyn Transport>>,
    open: Opener,
    addr: String,
    reopen_every: std::time::Duration,
    next_open: std::time::Instant,
    failures_in_a_row: u32,
    system_id: u8,
    component_id: u8,
    seq: u8,
    /// Messages sent.
    pub sent_vpe: u64,
    /// Heartbeats sent.
    pub sent_heartbeats: u64,
    /// Send failures (counted, never fatal: the stream goes on).
    pub send_errors: u64,
    /// Times the transport was opened again after it broke.
    pub reopened: u64,
    /// Messages not sent because the transport was broken and could not be opened again.
    pub dropped: u64,
    /// Messages the transport had no one to send to (a `udpin` link before a peer has
    /// sent to it): not counted as sent.
    pub undelivered: u64,
}

#[cfg(feature = "mavlink")]
impl Link {
    /// Opens `addr`, MAVLink 2: `KIND:ADDRESS` with a kind of [`KINDS`], written as the
    /// mavlink crate writes addresses (`udpout:HOST:PORT`, `serial:DEV:BAUD`,
    /// `tcpout:HOST:PORT`, `file:PATH`). An address that does not open now is an error;
    /// one that breaks later is opened again.
    pub fn open(addr: &str, cfg: &MavlinkConfig) -> anyhow::Result<Self> {
        use anyhow::Context;
        let cannot = || format!("cannot open MAVLink link {addr}");
        let opener: Opener = match addr.split_once(':') {
            Some(("tcpout", target)) => tcp_opener(target).with_context(cannot)?,
            Some(("file", path)) => file_opener(path),
            // A server waits for its client, before the first record and again after
            // every break: the stream would stop behind it.
            Some(("tcpin", _)) => anyhow::bail!(
                "--mavlink {addr:?}: tcpin is not taken, as it waits for the autopilot to \
                 connect, before the first record and after every break, and the stream \
                 would stop meanwhile; connect to it with tcpout:HOST:PORT (ArduPilot's \
                 SITL listens on TCP 5760), or use udpin:HOST:PORT"
            ),
            Some((kind, _)) if KINDS.contains(&kind) => {
                let target = addr.to_string();
                Box::new(move || {
                    let mut conn =
                        mavlink::connect::<mavlink::dialects::common::MavMessage>(&target)?;
                    mavlink::MavConnection::set_protocol_version(
                        &mut conn,
                        mavlink::MavlinkVersion::V2,
                    );
                    Ok(Box::new(conn) as Box<dyn Transport>)
                })
            }
            // Said as such, not as the crate's bare "Protocol unsupported".
            _ => anyhow::bail!(
                "--mavlink {addr:?}: expected KIND:ADDRESS with KIND one of {} \
                 (udpout:127.0.0.1:14550, serial:/dev/ttyUSB0:57600, tcpout:127.0.0.1:5760, \
                 file:sent.mavlink)",
                KINDS.join(", ")
            ),
        };
        Self::with(opener, addr, cfg, REOPEN_EVERY).with_context(cannot)
    }

    /// A link over what `open` opens (now, and again when it breaks), named `addr` in
    /// messages, trying again at most every `reopen_every`.
    pub fn with(
        mut open: Opener,
        addr: &str,
        cfg: &MavlinkConfig,
        reopen_every: std::time::Duration,
    ) -> std::io::Result<Self> {
        let transport = open()?;
        Ok(Self {
            transport: Some(transport),
            open,
            addr: addr.to_string(),
            reopen_every,
            next_open: std::time::Instant::now(),
            failures_in_a_row: 0,
            system_id: cfg.system_id,
            component_id: cfg.component_id,
            seq: 0,
            sent_vpe: 0,
            sent_heartbeats: 0,
            send_errors: 0,
            reopened: 0,
            dropped: 0,
            undelivered: 0,
        })
    }

    /// Whether the transport is open (not broken, or opened again).
    #[cfg(test)]
    fn is_open(&self) -> bool {
        self.transport.is_some()
    }

    fn send(&mut self, msg: &mavlink::dialects::common::MavMessage) -> bool {
        let now = std::time::Instant::now();
        if self.transport.is_none() && now >= self.next_open {
            match (self.open)() {
                Ok(t) => {
                    self.transport = Some(t);
                    self.reopened += 1;
                    say!("scfuse: MAVLink link {} open again", self.addr);
                }
                Err(_) => self.next_open = now + self.reopen_every,
            }
        }
        let Some(transport) = self.transport.as_mut() else {
            self.dropped += 1;
            return false;
        };
        let header = mavlink::MavHeader {
            system_id: self.system_id.into(),
            component_id: self.component_id,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        match transport.send(&header, msg) {
            Ok(delivered) => {
                self.failures_in_a_row = 0;
                if !delivered {
                    if self.undelivered == 0 {
                        say!(
                            "scfuse: MAVLink link {}: no peer to send to yet (a udpin link \
                             sends to whoever sent to it last); its messages are counted as \
                             undelivered (mavlink_undelivered) until one does",
                            self.addr
                        );
                    }
                    self.undelivered += 1;
                }
                delivered
            }
            Err(e) => {
                self.send_errors += 1;
                self.failures_in_a_row += 1;
                if self.failures_in_a_row >= BROKEN_AFTER {
                    self.failures_in_a_row = 0;
                    self.transport = None;
                    self.next_open = now;
                    say!(
                        "scfuse: MAVLink link {}: {BROKEN_AFTER} sends in a row failed \
                         ({e}); opening it again, at most every {:.1} s",
                        self.addr,
                        self.reopen_every.as_secs_f64()
                    );
                }
                false
            }
        }
    }

    /// Sends a HEARTBEAT (an onboard controller, not an autopilot).
    pub fn heartbeat(&mut self) {
        use mavlink::dialects::common::{
            MavAutopilot, MavMessage, MavModeFlag, MavState, MavType, HEARTBEAT_DATA,
        };
        let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
            autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        });
        if self.send(&hb) {
            self.sent_heartbeats += 1;
        }
    }

    /// Sends a VISION_POSITION_ESTIMATE.
    pub fn vpe(&mut self, v: &Vpe) {
        use mavlink::dialects::common::{MavMessage, VISION_POSITION_ESTIMATE_DATA};
        let m = MavMessage::VISION_POSITION_ESTIMATE(VISION_POSITION_ESTIMATE_DATA {
            usec: v.usec,
            x: v.ned_m[0] as f32,
            y: v.ned_m[1] as f32,
            z: v.ned_m[2] as f32,
            roll: 0.0,
            pitch: 0.0,
            yaw: v.yaw as f32,
            covariance: v.covariance,
            reset_counter: v.reset_counter,
        });
        if self.send(&m) {
            self.sent_vpe += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use scfuse_core::{p2, Source};

    #[test]
    fn enu_world_maps_to_ned() {
        let f = NedFrame::new(&MavlinkConfig::default());
        let p = f.position_m(p2(1000.0, 2000.0), 500.0);
        assert_eq!(p, [2.0, 1.0, -0.5]);
        assert!(
            (f.yaw(0.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-12,
            "world x (east) is yaw 90°"
        );
        assert!(
            f.yaw(std::f64::consts::FRAC_PI_2).abs() < 1e-12,
            "world y (north) is yaw 0"
        );
        let rotated = NedFrame::new(&MavlinkConfig {
            world_to_enu_rad: std::f64::consts::FRAC_PI_2,
            origin_mm: [1000.0, 0.0, 0.0],
            ..MavlinkConfig::default()
        });
        let p = rotated.position_m(p2(2000.0, 0.0), 0.0);
        assert!((p[0] - 1.0).abs() < 1e-12 && p[1].abs() < 1e-12, "{p:?}");
    }

    /// A transport that fails while `down` is set, and an opener that fails then too,
    /// counting the opens.
    #[cfg(feature = "mavlink")]
    #[derive(Clone, Default)]
    struct Wire(std::sync::Arc<std::sync::Mutex<(bool, usize, usize)>>);

    #[cfg(feature = "mavlink")]
    impl Wire {
        fn set_down(&self, down: bool) {
            self.0.lock().expect("wire").0 = down;
        }
        /// (opens, messages through).
        fn counts(&self) -> (usize, usize) {
            let w = self.0.lock().expect("wire");
            (w.1, w.2)
        }
        fn opener(&self) -> Opener {
            let w = self.clone();
            Box::new(move || {
                let mut s = w.0.lock().expect("wire");
                if s.0 {
                    return Err(std::io::Error::other("no such device"));
                }
                s.1 += 1;
                Ok(Box::new(w.clone()) as Box<dyn Transport>)
            })
        }
    }

    #[cfg(feature = "mavlink")]
    impl Transport for Wire {
        fn send(
            &mut self,
            _: &mavlink::MavHeader,
            _: &mavlink::dialects::common::MavMessage,
        ) -> Result<bool, String> {
            let mut s = self.0.lock().expect("wire");
            if s.0 {
                return Err("input/output error".into());
            }
            s.2 += 1;
            Ok(true)
        }
    }

    /// A transport with no one to send to, as the crate's `udpin` before a peer.
    #[cfg(feature = "mavlink")]
    struct Deaf;

    #[cfg(feature = "mavlink")]
    impl Transport for Deaf {
        fn send(
            &mut self,
            _: &mavlink::MavHeader,
            _: &mavlink::dialects::common::MavMessage,
        ) -> Result<bool, String> {
            Ok(false)
        }
    }

    #[cfg(feature = "mavlink")]
    fn a_vpe() -> Vpe {
        VpeBuilder::new(&MavlinkConfig::default(), UsecClock::Sensor)
            .offer(
                &Estimate {
                    t_s: 1.0,
                    p_world_mm: p2(1000.0, 2000.0),
                    source: Source::Vo,
                    mutual_err_mm: None,
                    var_mm2: None,
                },
                None,
                None,
            )
            .expect("a message")
    }

    /// Messages a transport had no one to send to are counted as undelivered, not as
    /// sent, and are no failure of the link.
    #[cfg(feature = "mavlink")]
    #[test]
    fn messages_with_no_peer_are_counted_undelivered() {
        let opener: Opener = Box::new(|| Ok(Box::new(Deaf) as Box<dyn Transport>));
        let mut link = Link::with(
            opener,
            "deaf",
            &MavlinkConfig::default(),
            std::time::Duration::ZERO,
        )
        .expect("opens");
        for _ in 0..4 {
            link.vpe(&a_vpe());
        }
        link.heartbeat();
        assert!(link.is_open());
        assert_eq!(
            (link.sent_vpe, link.sent_heartbeats, link.undelivered),
            (0, 0, 5)
        );
        assert_eq!((link.send_errors, link.dropped, link.reopened), (0, 0, 0));
    }

    /// Every message of a frame stream, decoded by the mavlink crate's own reader.
    #[cfg(feature = "mavlink")]
    fn decoded(bytes: &[u8]) -> Vec<(mavlink::MavHeader, mavlink::dialects::common::MavMessage)> {
        let mut r = mavlink::MavlinkReader::new(bytes);
        std::iter::from_fn(|| {
            r.read_any_message::<mavlink::dialects::common::MavMessage>()
                .ok()
        })
        .collect()
    }

    /// `file:PATH` writes the frames as they go on the wire, in order and numbered; a
    /// broken link opened again appends to the file instead of emptying it.
    #[cfg(feature = "mavlink")]
    #[test]
    fn a_file_link_records_the_frames_and_appends_when_opened_again() {
        use mavlink::dialects::common::MavMessage;
        let dir = std::env::temp_dir().join(format!("scfuse-mavfile-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("sent.mavlink");
        std::fs::write(&path, b"old contents").expect("write");
        let addr = format!("file:{}", path.display());
        let mut link = Link::open(&addr, &MavlinkConfig::default()).expect("opens");
        link.heartbeat();
        link.vpe(&a_vpe());
        assert_eq!((link.sent_heartbeats, link.sent_vpe), (1, 1));
        let msgs = decoded(&std::fs::read(&path).expect("read"));
        assert_eq!(msgs.len(), 2, "the old contents are gone");
        assert!(matches!(msgs[0].1, MavMessage::HEARTBEAT(_)));
        let MavMessage::VISION_POSITION_ESTIMATE(v) = &msgs[1].1 else {
            panic!("{:?}", msgs[1]);
        };
        // World (1000, 2000) mm: NED north 2 m, east 1 m.
        assert_eq!((v.x, v.y), (2.0, 1.0));
        assert_eq!((msgs[0].0.sequence, msgs[1].0.sequence), (0, 1));
        assert_eq!(
            msgs[1].0.component_id,
            MavlinkConfig::default().component_id
        );
        // Opened again (after a break): appended.
        let mut open = file_opener(&path.display().to_string());
        for _ in 0..2 {
            let mut t = open().expect("opens");
            t.send(&msgs[1].0, &msgs[1].1).expect("sends");
        }
        let msgs = decoded(&std::fs::read(&path).expect("read"));
        assert_eq!(
            msgs.len(),
            2,
            "the first open of an opener empties the file"
        );
        drop(link);
        // A `.tlog` puts each frame after the time it was written (µs, big-endian).
        let tlog = dir.join("sent.tlog");
        let mut link = Link::open(
            &format!("file:{}", tlog.display()),
            &MavlinkConfig::default(),
        )
        .expect("opens");
        link.heartbeat();
        link.vpe(&a_vpe());
        let bytes = std::fs::read(&tlog).expect("read");
        let now_us = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .expect("clock")
            .as_micros() as u64;
        let mut rest = &bytes[..];
        for _ in 0..2 {
            let us = u64::from_be_bytes(rest[..8].try_into().expect("8 bytes"));
            assert!(
                us <= now_us && now_us - us < 60_000_000,
                "{us} against {now_us}"
            );
            assert_eq!(rest[8], 0xFD, "a MAVLink 2 frame after the time");
            assert!(!decoded(&rest[8..]).is_empty());
            // The frame: a 10-byte header, the payload, a 2-byte checksum.
            rest = &rest[8 + 12 + usize::from(rest[9])..];
        }
        assert!(rest.is_empty(), "{} bytes left", rest.len());
        drop(link);
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A sink that takes `budget` more bytes, then times out, as a TCP socket whose peer
    /// stopped reading does.
    #[cfg(feature = "mavlink")]
    struct Stalling {
        got: Vec<u8>,
        budget: usize,
    }

    #[cfg(feature = "mavlink")]
    impl std::io::Write for Stalling {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            if self.budget == 0 {
                return Err(std::io::ErrorKind::TimedOut.into());
            }
            let n = b.len().min(self.budget).min(7);
            self.budget -= n;
            self.got.extend_from_slice(&b[..n]);
            Ok(n)
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    /// A send that times out part of the way through its frame leaves the rest pending:
    /// the next send finishes that frame before its own (or fails, starting nothing),
    /// so the peer reads whole frames, every one of them, in order.
    #[cfg(feature = "mavlink")]
    #[test]
    fn a_frame_cut_short_is_finished_before_the_next() {
        use mavlink::dialects::common::{MavMessage, VISION_POSITION_ESTIMATE_DATA};
        let msg = MavMessage::VISION_POSITION_ESTIMATE(VISION_POSITION_ESTIMATE_DATA {
            usec: 1,
            x: 2.0,
            y: 1.0,
            ..Default::default()
        });
        let header = mavlink::MavHeader {
            system_id: 1,
            component_id: 197,
            sequence: 0,
        };
        let mut frames = Frames::new(
            Stalling {
                got: Vec::new(),
                budget: 20,
            },
            false,
        );
        let seq = |n: u8| mavlink::MavHeader {
            sequence: n,
            ..header
        };
        assert!(frames.send(&seq(0), &msg).is_err(), "cut after 20 bytes");
        assert_eq!(frames.sink.got.len(), 20);
        // Still stalled: the rest cannot go, and the next frame is not begun.
        assert!(frames.send(&seq(1), &msg).is_err());
        assert_eq!(frames.sink.got.len(), 20);
        // The peer reads again: the first frame's rest, then the third whole.
        frames.sink.budget = usize::MAX;
        assert_eq!(frames.send(&seq(2), &msg), Ok(true));
        let msgs = decoded(&frames.sink.got);
        assert_eq!(
            msgs.iter().map(|(h, _)| h.sequence).collect::<Vec<_>>(),
            [0, 2],
            "{} bytes",
            frames.sink.got.len()
        );
        assert!(msgs.iter().all(|(_, m)| *m == msg));
    }

    /// `tcpout:HOST:PORT` connects to a listening autopilot and its frames arrive whole;
    /// a port that nothing listens on is an error at once, in one line.
    #[cfg(feature = "mavlink")]
    #[test]
    fn a_tcp_link_reaches_a_listener_and_a_closed_port_is_an_error() {
        use std::io::Read;
        let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
        let port = listener.local_addr().expect("addr").port();
        let mut link = Link::open(
            &format!("tcpout:127.0.0.1:{port}"),
            &MavlinkConfig::default(),
        )
        .expect("connects");
        let (mut peer, _) = listener.accept().expect("accept");
        link.heartbeat();
        link.vpe(&a_vpe());
        drop(link);
        let mut bytes = Vec::new();
        peer.read_to_end(&mut bytes).expect("read");
        let msgs = decoded(&bytes);
        assert_eq!(msgs.len(), 2, "{} bytes", bytes.len());
        assert!(matches!(
            msgs[1].1,
            mavlink::dialects::common::MavMessage::VISION_POSITION_ESTIMATE(_)
        ));
        drop(peer);
        drop(listener);
        let err = Link::open(
            &format!("tcpout:127.0.0.1:{port}"),
            &MavlinkConfig::default(),
        )
        .err()
        .expect("nothing listens");
        let text = format!("{err:#}");
        assert!(
            text.starts_with(&format!(
                "cannot open MAVLink link tcpout:127.0.0.1:{port}: "
            )),
            "{text}"
        );
        assert!(!text.contains('\n'), "{text}");
    }

    /// The kinds that the mavlink crate opens are still kinds its address parser takes
    /// (built with the features of Cargo.toml): a crate that dropped one would otherwise
    /// answer "Protocol unsupported" only when a user tried it.
    #[cfg(feature = "mavlink")]
    #[test]
    fn the_kinds_left_to_the_crate_are_the_crates() {
        for kind in KINDS.iter().filter(|k| !matches!(**k, "tcpout" | "file")) {
            let addr = match *kind {
                "serial" => "serial:/dev/ttyUSB0:57600".to_string(),
                k => format!("{k}:127.0.0.1:14550"),
            };
            assert!(
                mavlink::ConnectionAddress::parse_address(&addr).is_ok(),
                "{addr}"
            );
        }
        // And the ones scfuse opens itself are not left to it by mistake: the crate's
        // `file:` reads and its `tcpout` is not built in.
        assert!(mavlink::ConnectionAddress::parse_address("tcpout:127.0.0.1:5760").is_err());
    }

    /// A link that breaks is opened again when it can be, and the stream never stops: one
    /// failure keeps the transport, three in a row drop it, the messages while it cannot
    /// be opened are counted as dropped, and the first message after it can be goes
    /// through a new one.
    #[cfg(feature = "mavlink")]
    #[test]
    fn a_broken_link_is_opened_again() {
        let wire = Wire::default();
        let cfg = MavlinkConfig::default();
        let mut link =
            Link::with(wire.opener(), "test", &cfg, std::time::Duration::ZERO).expect("opens");
        let v = VpeBuilder::new(&cfg, UsecClock::Sensor)
            .offer(
                &Estimate {
                    t_s: 1.0,
                    p_world_mm: p2(1.0, 2.0),
                    source: Source::Vo,
                    mutual_err_mm: None,
                    var_mm2: None,
                },
                None,
                None,
            )
            .expect("a message");
        for _ in 0..5 {
            link.vpe(&v);
        }
        assert_eq!(wire.counts(), (1, 5));
        // One failure is not a broken link.
        wire.set_down(true);
        link.vpe(&v);
        wire.set_down(false);
        link.heartbeat();
        assert!(link.is_open());
        assert_eq!((link.send_errors, link.reopened), (1, 0));
        assert_eq!(wire.counts(), (1, 6));
        // Three in a row are: the next sends try to open it again, and drop their message.
        wire.set_down(true);
        for _ in 0..10 {
            link.vpe(&v);
        }
        assert!(!link.is_open());
        assert_eq!((link.send_errors, link.dropped), (4, 7));
        wire.set_down(false);
        link.vpe(&v);
        link.heartbeat();
        assert!(link.is_open());
        assert_eq!(
            (link.reopened, link.sent_vpe, link.sent_heartbeats),
            (1, 6, 2)
        );
        assert_eq!(wire.counts(), (2, 8));
    }

    #[test]
    fn covariance_diagonal_and_rate_cap() {
        let c = covariance(1.0, 2.0, 3.0);
        assert_eq!(
            (c[0], c[6], c[11], c[15], c[18], c[20]),
            (1.0, 1.0, 2.0, 3.0, 3.0, 3.0)
        );
        assert_eq!(c.iter().filter(|&&v| v != 0.0).count(), 6);
        let mut b = VpeBuilder::new(&MavlinkConfig::default(), UsecClock::Sensor);
        let e = |t: f64, var: Option<f64>| Estimate {
            t_s: t,
            p_world_mm: p2(0.0, 0.0),
            source: Source::Vo,
            mutual_err_mm: None,
            var_mm2: var,
        };
        let sent = (0..200)
            .filter(|k| b.offer(&e(*k as f64 / 200.0, None), None, None).is_some())
            .count();
        assert_eq!(
            sent, 29,
            "30 Hz cap over 1 s of 200 Hz (the first at t = 0)"
        );
        b.jump();
        let v = b
            .offer(&e(2.0, Some(400.0)), Some(0.0), Some(1000.0))
            .expect("sent");
        assert_eq!((v.usec, v.reset_counter), (2_000_000, 1));
        assert!((v.covariance[0] - 4e-4).abs() < 1e-9);
    }
}
