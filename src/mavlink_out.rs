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
    /// Sends one message; the error's text when it fails.
    fn send(
        &mut self,
        header: &mavlink::MavHeader,
        msg: &mavlink::dialects::common::MavMessage,
    ) -> Result<(), String>;
}

#[cfg(feature = "mavlink")]
impl Transport for mavlink::Connection<mavlink::dialects::common::MavMessage> {
    fn send(
        &mut self,
        header: &mavlink::MavHeader,
        msg: &mavlink::dialects::common::MavMessage,
    ) -> Result<(), String> {
        // The crate's errors print over several lines: one line for a message.
        mavlink::MavConnection::send(self, header, msg)
            .map(|_| ())
            .map_err(|e| {
                e.to_string()
                    .split_whitespace()
                    .collect::<Vec<_>>()
                    .join(" ")
            })
    }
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
}

#[cfg(feature = "mavlink")]
impl Link {
    /// Opens `addr` as the mavlink crate writes addresses (`udpout:HOST:PORT`,
    /// `serial:DEV:BAUD`), MAVLink 2. An address that does not open now is an error; one
    /// that breaks later is opened again.
    pub fn open(addr: &str, cfg: &MavlinkConfig) -> anyhow::Result<Self> {
        use anyhow::Context;
        // The link kinds of the mavlink crate's `connect`; any other is said as such, not
        // as the crate's bare "Protocol unsupported".
        const KINDS: [&str; 7] = [
            "udpout", "udpin", "udpbcast", "tcpout", "tcpin", "serial", "file",
        ];
        if !addr
            .split_once(':')
            .is_some_and(|(kind, _)| KINDS.contains(&kind))
        {
            anyhow::bail!(
                "--mavlink {addr:?}: expected KIND:ADDRESS with KIND one of {} \
                 (udpout:127.0.0.1:14550, serial:/dev/ttyUSB0:57600)",
                KINDS.join(", ")
            );
        }
        let target = addr.to_string();
        let opener: Opener = Box::new(move || {
            let mut conn = mavlink::connect::<mavlink::dialects::common::MavMessage>(&target)?;
            mavlink::MavConnection::set_protocol_version(&mut conn, mavlink::MavlinkVersion::V2);
            Ok(Box::new(conn) as Box<dyn Transport>)
        });
        Self::with(opener, addr, cfg, REOPEN_EVERY)
            .with_context(|| format!("cannot open MAVLink link {addr}"))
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
                    eprintln!("scfuse: MAVLink link {} open again", self.addr);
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
            Ok(()) => {
                self.failures_in_a_row = 0;
                true
            }
            Err(e) => {
                self.send_errors += 1;
                self.failures_in_a_row += 1;
                if self.failures_in_a_row >= BROKEN_AFTER {
                    self.failures_in_a_row = 0;
                    self.transport = None;
                    self.next_open = now;
                    eprintln!(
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
        ) -> Result<(), String> {
            let mut s = self.0.lock().expect("wire");
            if s.0 {
                return Err("input/output error".into());
            }
            s.2 += 1;
            Ok(())
        }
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
