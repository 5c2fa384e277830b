//! ROS bags: the positions or poses of one topic, beyond SPEC §13's `import` formats.
//!
//! - A ROS 1 bag (format 2.0, as `rosbag record` and librealsense's recorder write it) is
//!   a sequence of records, each a header of `name=value` fields and a data block
//!   (<http://wiki.ros.org/Bags/Format/2.0>). Messages sit in chunks, stored as they are
//!   or compressed (LZ4 frames or bzip2); each chunk holds the connection records (topic,
//!   message type) its messages refer to.
//! - A ROS 2 bag's MCAP file (the default storage since ROS 2 Iron) is a sequence of
//!   records, each an opcode, a length and a content (<https://mcap.dev/spec>): schemas
//!   (message types), channels (topics) and messages, in chunks stored as they are or
//!   compressed (LZ4 frames or zstd); the messages are in CDR. A ROS 2 bag in SQLite
//!   (`.db3`) is read from its tables' rows, which the caller queries ([`bag_rows`]).
//!
//! The reader walks the records in file order and decodes only the messages of the pose
//! types below, so a bag of images costs their decompression, not their decoding.

use std::collections::BTreeMap;
use std::io::Read;

use super::t265::{realsense_ros_confidence, ros_planar, sessions, t265_planar, Pose};
use super::{in_order, refused, InvalidOption, LogKind, Report, Samples};
use crate::error::{counted, quote, Error};
use crate::io::VoLog;
use crate::types::{is_length, p2, UwbSample};

/// How [`bag`] reads a bag.
#[derive(Clone, Debug, PartialEq)]
pub struct BagOptions {
    /// The topic to read. `None`: the bag's one topic of a type read ([`BAG_TYPES`]), an
    /// error naming them where it has several.
    pub topic: Option<String>,
    /// What the topic holds. `None`: VO for an odometry or a transform, UWB for a point;
    /// a pose (`Pose`, `PoseStamped`, `PoseWithCovarianceStamped`) must be told.
    pub kind: Option<LogKind>,
    /// VO: a jump between two poses larger than this (mm) is a relocalisation and starts
    /// a new session (as [`t265`](fn@super::t265) reads one).
    pub jump_mm: f64,
    /// VO from a `nav_msgs/Odometry`: realsense-ros's `linear_accel_cov`, by which the
    /// tracker confidence is read from the pose covariance
    /// ([`T265Options::linear_accel_cov`](super::T265Options::linear_accel_cov)).
    pub linear_accel_cov: Option<f64>,
}

impl Default for BagOptions {
    fn default() -> Self {
        Self {
            topic: None,
            kind: None,
            jump_mm: super::T265Options::default().jump_mm,
            linear_accel_cov: None,
        }
    }
}

impl BagOptions {
    /// Refuses options no bag could be read with: a jump or a `linear_accel_cov` that is
    /// not a positive number.
    pub fn check(&self) -> Result<(), InvalidOption> {
        super::T265Options {
            jump_mm: self.jump_mm,
            pose: None,
            linear_accel_cov: self.linear_accel_cov,
        }
        .check()
    }
}

/// The message types [`bag`] reads, by their ROS 1 names (ROS 2's, `nav_msgs/msg/Odometry`
/// and so on, read alike), and what each holds by default (`None`: it must be told).
pub const BAG_TYPES: [(&str, Option<LogKind>); 7] = [
    ("nav_msgs/Odometry", Some(LogKind::Vo)),
    ("geometry_msgs/TransformStamped", Some(LogKind::Vo)),
    ("geometry_msgs/Transform", Some(LogKind::Vo)),
    ("geometry_msgs/PoseStamped", None),
    ("geometry_msgs/PoseWithCovarianceStamped", None),
    ("geometry_msgs/Pose", None),
    ("geometry_msgs/PointStamped", Some(LogKind::Uwb)),
];

/// The bag's first bytes.
const MAGIC: &[u8] = b"#ROSBAG V2.0\n";

/// The record ops of the format read here.
const OP_MESSAGE: u8 = 0x02;
const OP_CHUNK: u8 = 0x05;
const OP_CONNECTION: u8 = 0x07;

/// A bounds-checked reader of a byte block: little-endian and unaligned for ROS 1's
/// serialization (and the records of either format); for CDR (ROS 2), in the byte order
/// its encapsulation header says, each number aligned to its size from the data's start
/// after that header.
struct Cursor<'a> {
    b: &'a [u8],
    pos: usize,
    /// CDR: where the data starts (alignment counts from there).
    cdr_base: Option<usize>,
    big_endian: bool,
}

/// How a message is serialized.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Encoding {
    /// ROS 1.
    Ros1,
    /// ROS 2's CDR.
    Cdr,
    /// Another: its messages are not decoded.
    Other,
}

/// Where a block is in the file: at a byte of it, or inside a chunk's decompressed data.
#[derive(Clone, Copy)]
enum Place {
    File,
    Chunk(usize),
}

impl Place {
    fn at(self, pos: usize) -> String {
        match self {
            Place::File => format!("byte {pos}"),
            Place::Chunk(c) => format!("byte {pos} of the chunk at byte {c}"),
        }
    }
}

/// Where a message is, said only by an error: at a byte of a block ([`Place`]), or a row
/// of a SQLite bag's `messages` table. Kept as it is, so that a bag's every message costs
/// no text.
#[derive(Clone, Copy)]
enum Where {
    Byte(Place, usize),
    Row(i64),
}

impl std::fmt::Display for Where {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Where::Byte(place, pos) => f.write_str(&place.at(pos)),
            Where::Row(id) => write!(f, "message {id} (row id)"),
        }
    }
}

impl<'a> Cursor<'a> {
    /// A little-endian, unaligned reader of `b`.
    fn new(b: &'a [u8]) -> Self {
        Self {
            b,
            pos: 0,
            cdr_base: None,
            big_endian: false,
        }
    }

    /// Skips to the next multiple of `n` from the CDR data's start.
    fn align(&mut self, n: usize) -> Option<()> {
        if let Some(base) = self.cdr_base {
            let off = (self.pos - base) % n;
            if off != 0 {
                self.take(n - off)?;
            }
        }
        Some(())
    }

    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.b.len())?;
        let s = &self.b[self.pos..end];
        self.pos = end;
        Some(s)
    }

    fn u16(&mut self) -> Option<u16> {
        self.align(2)?;
        let s = self.take(2)?;
        Some(if self.big_endian {
            u16::from_be_bytes([s[0], s[1]])
        } else {
            u16::from_le_bytes([s[0], s[1]])
        })
    }

    fn u32(&mut self) -> Option<u32> {
        self.align(4)?;
        let s = self.take(4)?;
        let a = [s[0], s[1], s[2], s[3]];
        Some(if self.big_endian {
            u32::from_be_bytes(a)
        } else {
            u32::from_le_bytes(a)
        })
    }

    fn u64(&mut self) -> Option<u64> {
        self.align(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(self.take(8)?);
        Some(if self.big_endian {
            u64::from_be_bytes(a)
        } else {
            u64::from_le_bytes(a)
        })
    }

    fn f64(&mut self) -> Option<f64> {
        self.u64().map(f64::from_bits)
    }

    fn f64s<const N: usize>(&mut self) -> Option<[f64; N]> {
        let mut out = [0.0; N];
        for v in &mut out {
            *v = self.f64()?;
        }
        Some(out)
    }

    /// A string: its length (u32), then its bytes (in CDR, with a NUL counted in the
    /// length).
    fn string(&mut self) -> Option<&'a [u8]> {
        let n = self.u32()? as usize;
        let s = self.take(n)?;
        Some(match self.cdr_base {
            Some(_) => s.strip_suffix(b"\0").unwrap_or(s),
            None => s,
        })
    }

    /// A ROS `std_msgs/Header`: its stamp (s). ROS 1's has a sequence number before it;
    /// ROS 2's seconds are signed. The frame is left.
    fn header_stamp(&mut self) -> Option<f64> {
        let stamp = if self.cdr_base.is_some() {
            let sec = self.u32()? as i32;
            f64::from(sec) + f64::from(self.u32()?) * 1e-9
        } else {
            let _seq = self.u32()?;
            f64::from(self.u32()?) + f64::from(self.u32()?) * 1e-9
        };
        self.string()?;
        Some(stamp)
    }
}

/// One record: its header's fields and its data.
struct Record<'a> {
    fields: Vec<(&'a [u8], &'a [u8])>,
    data: &'a [u8],
    at: usize,
}

impl<'a> Record<'a> {
    fn field(&self, name: &str) -> Option<&'a [u8]> {
        (self.fields.iter())
            .find(|(n, _)| *n == name.as_bytes())
            .map(|(_, v)| *v)
    }

    fn op(&self) -> Option<u8> {
        self.field("op").and_then(|v| v.first().copied())
    }

    fn u32_field(&self, name: &str) -> Option<u32> {
        let v = self.field(name).filter(|v| v.len() == 4)?;
        Some(u32::from_le_bytes([v[0], v[1], v[2], v[3]]))
    }

    /// The `time` field of a message record (ns; seconds then nanoseconds as written).
    fn time_ns(&self) -> Option<u64> {
        let v = self.field("time").filter(|v| v.len() == 8)?;
        let sec = u32::from_le_bytes([v[0], v[1], v[2], v[3]]);
        let nsec = u32::from_le_bytes([v[4], v[5], v[6], v[7]]);
        Some(u64::from(sec) * 1_000_000_000 + u64::from(nsec))
    }
}

/// The `name=value` fields of a record header (or of a connection's data).
fn fields(block: &[u8]) -> Option<Vec<(&[u8], &[u8])>> {
    let mut c = Cursor::new(block);
    let mut out = Vec::new();
    while c.pos < block.len() {
        let f = c.string()?;
        let eq = f.iter().position(|&b| b == b'=')?;
        out.push((&f[..eq], &f[eq + 1..]));
    }
    Some(out)
}

/// The next record of `c`, `Ok(None)` at the block's end, `Err(at)` where the block ends
/// inside a record or a header is malformed.
fn next_record<'a>(c: &mut Cursor<'a>) -> Result<Option<Record<'a>>, usize> {
    if c.pos == c.b.len() {
        return Ok(None);
    }
    let at = c.pos;
    let header = c.string().ok_or(at)?;
    let data = c.string().ok_or(at)?;
    let fields = fields(header).ok_or(at)?;
    Ok(Some(Record { fields, data, at }))
}

/// A message's position (m), orientation (w, x, y, z) if it has one, the stamp of its
/// header if it has one, and the first term of its pose covariance if it has one.
struct Decoded {
    p: [f64; 3],
    q: Option<[f64; 4]>,
    stamp: Option<f64>,
    cov0: Option<f64>,
}

/// Decodes a message of one of [`BAG_TYPES`] (ROS 1's serialization: little-endian, a
/// string as its length then its bytes; or CDR after its four-byte encapsulation header);
/// `None` where the data is too short, or the serialization is not one of those.
fn decode(ty: &str, data: &[u8], enc: Encoding) -> Option<Decoded> {
    let mut c = Cursor::new(data);
    match enc {
        Encoding::Ros1 => {}
        Encoding::Cdr => {
            // CDR_BE or CDR_LE, then two bytes of options.
            let head = c.take(4)?;
            c.big_endian = match head[..2] {
                [0, 0] => true,
                [0, 1] => false,
                _ => return None,
            };
            c.cdr_base = Some(4);
        }
        Encoding::Other => return None,
    }
    // geometry_msgs/Quaternion is x, y, z, w.
    let quat = |c: &mut Cursor| c.f64s::<4>().map(|[x, y, z, w]| [w, x, y, z]);
    let d = match ty {
        "nav_msgs/Odometry" => {
            let stamp = c.header_stamp()?;
            c.string()?; // child_frame_id
            let p = c.f64s::<3>()?;
            let q = quat(&mut c)?;
            let cov = c.f64s::<36>()?;
            Decoded {
                p,
                q: Some(q),
                stamp: Some(stamp),
                cov0: Some(cov[0]),
            }
        }
        "geometry_msgs/TransformStamped" => {
            let stamp = c.header_stamp()?;
            c.string()?; // child_frame_id
            Decoded {
                p: c.f64s::<3>()?,
                q: Some(quat(&mut c)?),
                stamp: Some(stamp),
                cov0: None,
            }
        }
        "geometry_msgs/Transform" | "geometry_msgs/Pose" => Decoded {
            p: c.f64s::<3>()?,
            q: Some(quat(&mut c)?),
            stamp: None,
            cov0: None,
        },
        "geometry_msgs/PoseStamped" | "geometry_msgs/PoseWithCovarianceStamped" => {
            let stamp = c.header_stamp()?;
            let p = c.f64s::<3>()?;
            let q = quat(&mut c)?;
            let cov0 = if ty.ends_with("CovarianceStamped") {
                Some(c.f64s::<36>()?[0])
            } else {
                None
            };
            Decoded {
                p,
                q: Some(q),
                stamp: Some(stamp),
                cov0,
            }
        }
        "geometry_msgs/PointStamped" => {
            let stamp = c.header_stamp()?;
            Decoded {
                p: c.f64s::<3>()?,
                q: None,
                stamp: Some(stamp),
                cov0: None,
            }
        }
        _ => return None,
    };
    Some(d)
}

/// A connection: its topic, message type (ROS 1's name: `nav_msgs/Odometry`) and
/// serialization.
#[derive(Clone)]
struct Connection {
    topic: String,
    ty: String,
    enc: Encoding,
}

/// A message of a type read, as found in the bag: its connection, record time (ns: two
/// records of one time match exactly), where it is, and what it decoded to (`None`: too
/// short for its type).
struct Message {
    conn: u32,
    time_ns: u64,
    at: Where,
    len: usize,
    decoded: Option<Decoded>,
}

/// A message whose connection was not yet known: its connection, record time (ns), where
/// it is, and its data.
type Pending = (u32, u64, Where, Vec<u8>);

/// What the walk over a bag's records found.
#[derive(Default)]
struct Walk {
    connections: BTreeMap<u32, Connection>,
    messages: Vec<Message>,
    /// Messages by connection, of every type, decoded or not.
    counts: BTreeMap<u32, usize>,
    /// Messages whose connection came after them, kept whole to decode at the end.
    pending: Vec<Pending>,
    /// The tracker confidences of librealsense's recorder (`diagnostic_msgs/KeyValue`
    /// messages of key `Tracker Confidence` on a pose's `metadata` topic): connection,
    /// record time, value.
    confidences: Vec<(u32, u64, f64)>,
    /// Where the bag ends inside a record (a recording cut off), if it does.
    cut: Option<String>,
    /// MCAP: the schemas' message types (ROS 1's names), by id.
    schemas: BTreeMap<u16, String>,
    /// Messages of a connection the bag never describes (no topic: not read).
    orphans: usize,
}

impl Walk {
    /// Keeps a message of connection `conn` if it is of a type read.
    fn message(&mut self, conn: u32, time_ns: u64, at: Where, data: &[u8]) {
        let Some(Connection { ty, enc, .. }) = self.connections.get(&conn) else {
            self.pending.push((conn, time_ns, at, data.to_vec()));
            return;
        };
        if reads_type(ty) {
            let decoded = decode(ty, data, *enc);
            self.messages.push(Message {
                conn,
                time_ns,
                at,
                len: data.len(),
                decoded,
            });
        } else if ty == "diagnostic_msgs/KeyValue" && *enc == Encoding::Ros1 {
            let mut c = Cursor::new(data);
            if let (Some(b"Tracker Confidence"), Some(v)) = (c.string(), c.string()) {
                let v = std::str::from_utf8(v)
                    .ok()
                    .and_then(|v| v.trim().parse().ok());
                if let Some(v) = v.filter(|v: &f64| (0.0..=3.0).contains(v)) {
                    self.confidences.push((conn, time_ns, v));
                }
            }
        }
    }

    fn record(&mut self, file: &str, r: &Record, place: Place) -> Result<(), Error> {
        let bad =
            |what: &str| Error::Invalid(format!("{file}: {}: expected {what}", place.at(r.at)));
        match r.op() {
            Some(OP_CONNECTION) => {
                let conn = r
                    .u32_field("conn")
                    .ok_or_else(|| bad("a connection's id"))?;
                let inner = fields(r.data).ok_or_else(|| bad("a connection's header"))?;
                let text = |name: &str| {
                    (inner.iter())
                        .find(|(n, _)| *n == name.as_bytes())
                        .map(|(_, v)| String::from_utf8_lossy(v).into_owned())
                };
                let topic = r
                    .field("topic")
                    .map(|v| String::from_utf8_lossy(v).into_owned())
                    .or_else(|| text("topic"))
                    .ok_or_else(|| bad("a connection's topic"))?;
                let ty = text("type").ok_or_else(|| bad("a connection's message type"))?;
                let enc = Encoding::Ros1;
                self.connections.insert(conn, Connection { topic, ty, enc });
            }
            Some(OP_MESSAGE) => {
                let conn = r
                    .u32_field("conn")
                    .ok_or_else(|| bad("a message's connection"))?;
                let time = r.time_ns().ok_or_else(|| bad("a message's time"))?;
                *self.counts.entry(conn).or_default() += 1;
                self.message(conn, time, Where::Byte(place, r.at), r.data);
            }
            Some(OP_CHUNK) if matches!(place, Place::Chunk(_)) => {
                return Err(bad("a connection or a message in a chunk, found a chunk"));
            }
            Some(OP_CHUNK) => {
                let compression = r.field("compression").unwrap_or(b"none");
                let size = r.u32_field("size").map(|s| s as usize);
                let chunk = decompress(compression, r.data, size)
                    .map_err(|why| bad(&format!("a chunk that decompresses: {why}")))?;
                let mut c = Cursor::new(&chunk);
                loop {
                    match next_record(&mut c) {
                        Ok(Some(inner)) => self.record(file, &inner, Place::Chunk(r.at))?,
                        Ok(None) => break,
                        Err(at) => {
                            return Err(Error::Invalid(format!(
                                "{file}: {}: expected a record (a header and its data)",
                                Place::Chunk(r.at).at(at)
                            )))
                        }
                    }
                }
            }
            // The bag header, the index data and the chunk infos: nothing to read.
            _ => {}
        }
        Ok(())
    }
}

/// Whether [`bag`] reads messages of type `ty`, by its ROS 1 name or its ROS 2 one
/// (`nav_msgs/msg/Odometry`): a caller of [`bag_rows`] need only read those messages.
pub fn reads_type(ty: &str) -> bool {
    let ty = ros1_name(ty);
    BAG_TYPES.iter().any(|(t, _)| *t == ty)
}

/// A message type by its ROS 1 name, the one [`BAG_TYPES`] gives: ROS 2's
/// `nav_msgs/msg/Odometry` is `nav_msgs/Odometry`.
fn ros1_name(ty: &str) -> String {
    ty.replace("/msg/", "/")
}

/// A chunk's data, decompressed.
fn decompress(how: &[u8], data: &[u8], size: Option<usize>) -> Result<Vec<u8>, String> {
    // The size a header claims is only a hint: a corrupt one must not allocate much.
    let hint = size.unwrap_or(0).min(data.len().saturating_mul(8));
    let mut out = Vec::with_capacity(hint);
    match how {
        b"none" => return Ok(data.to_vec()),
        b"zstd" => ruzstd::decoding::StreamingDecoder::new(data)
            .map_err(|e| format!("zstd: {e}"))?
            .read_to_end(&mut out)
            .map_err(|e| format!("zstd: {e}"))?,
        b"lz4" => lz4_flex::frame::FrameDecoder::new(data)
            .read_to_end(&mut out)
            .map_err(|e| format!("LZ4: {e}"))?,
        b"bz2" => bzip2::read::BzDecoder::new(data)
            .read_to_end(&mut out)
            .map_err(|e| format!("bzip2: {e}"))?,
        other => {
            return Err(format!(
                "a compression of none, lz4, bz2 or zstd, found {}",
                quote(&String::from_utf8_lossy(other))
            ))
        }
    };
    if size.is_some_and(|s| s != out.len()) {
        return Err(format!(
            "{} bytes, as its header says, found {}",
            size.unwrap_or_default(),
            out.len()
        ));
    }
    Ok(out)
}

/// The samples of one topic of a ROS 1 bag (see the module's documentation), with the
/// report of what else the bag holds. Of the types of [`BAG_TYPES`]:
///
/// - the time is the message's header stamp (the sensor's own), else the record's time
///   (when it was recorded: a `Transform` of librealsense's recorder, counted from the
///   recording's start, or a header left unstamped, at 0), said in a note;
/// - a VO is mapped to the plane as [`t265`](fn@super::t265) maps it: the T265's own axes for
///   librealsense's recorder (its pose topics start with `/device_`), ROS axes otherwise
///   (x forward, y left); its sessions split at relocalisation jumps; an odometry's
///   tracker confidence is read from its pose covariance as realsense-ros sets it;
/// - a UWB fix is the message's position (m), its height kept.
///
/// A message too short for its type, a record cut off inside a chunk, or a chunk that
/// does not decompress is an error naming its byte; a bag that ends inside a record (a
/// recording stopped abruptly) is read up to there, said in a note.
pub fn bag(file: &str, bytes: &[u8], opt: &BagOptions) -> Result<(Samples, Report), Error> {
    opt.check().map_err(|e| refused(file, e))?;
    let mut walk = Walk::default();
    if bytes.starts_with(MAGIC) {
        let mut c = Cursor::new(bytes);
        c.pos = MAGIC.len();
        loop {
            match next_record(&mut c) {
                Ok(Some(r)) => walk.record(file, &r, Place::File)?,
                Ok(None) => break,
                Err(at) => {
                    walk.cut = Some(Place::File.at(at));
                    break;
                }
            }
        }
    } else if bytes.starts_with(MCAP_MAGIC) {
        mcap_records(file, bytes, MCAP_MAGIC.len(), Place::File, &mut walk)?;
    } else if bytes.starts_with(b"SQLite format 3\0") {
        return Err(Error::Invalid(format!(
            "{file}: a ROS 2 bag stored in SQLite (.db3): its tables' rows are read by \
             `import::bag_rows` (as `scfuse import bag` reads it), not its bytes"
        )));
    } else {
        let head: String = String::from_utf8_lossy(&bytes[..bytes.len().min(13)]).into_owned();
        return Err(Error::Invalid(format!(
            "{file}: byte 0: expected a ROS 1 bag (#ROSBAG V2.0) or an MCAP file (a ROS 2 \
             bag's .mcap), found {}",
            quote(&head)
        )));
    }
    for (conn, time, at, data) in std::mem::take(&mut walk.pending) {
        if walk.connections.contains_key(&conn) {
            walk.message(conn, time, at, &data);
        } else {
            walk.orphans += 1;
        }
    }
    read_topic(file, walk, opt)
}

/// A topic of a ROS 2 bag stored in SQLite: a row of its `topics` table, and how many
/// messages of it the `messages` table holds.
#[derive(Clone, Debug, PartialEq)]
pub struct BagTopic {
    /// `topics.id`.
    pub id: u32,
    /// `topics.name`.
    pub name: String,
    /// `topics.type` (`nav_msgs/msg/Odometry`).
    pub ty: String,
    /// `topics.serialization_format` (`cdr`).
    pub encoding: String,
    /// Its messages.
    pub messages: usize,
}

/// A message of a ROS 2 bag stored in SQLite: a row of its `messages` table.
#[derive(Clone, Debug, PartialEq)]
pub struct BagRow {
    /// `messages.id`, which errors name.
    pub id: i64,
    /// `messages.topic_id`.
    pub topic: u32,
    /// `messages.timestamp` (ns): when it was recorded.
    pub time_ns: u64,
    /// `messages.data`: the message in its serialization.
    pub data: Vec<u8>,
}

/// [`bag`] of a ROS 2 bag stored in SQLite (`.db3`, rosbag2's default storage up to ROS 2
/// Humble), from the rows of its two tables as the caller read them: its `topics`, and the
/// `messages` of the topics of a type read ([`BAG_TYPES`]; those of other types may be
/// left out, their counts are in `topics`), in the order they were recorded.
pub fn bag_rows(
    file: &str,
    topics: &[BagTopic],
    rows: impl IntoIterator<Item = BagRow>,
    opt: &BagOptions,
) -> Result<(Samples, Report), Error> {
    opt.check().map_err(|e| refused(file, e))?;
    let mut walk = Walk::default();
    for t in topics {
        let enc = if t.encoding == "cdr" {
            Encoding::Cdr
        } else {
            Encoding::Other
        };
        let c = Connection {
            topic: t.name.clone(),
            ty: ros1_name(&t.ty),
            enc,
        };
        walk.connections.insert(t.id, c);
        walk.counts.insert(t.id, t.messages);
    }
    for r in rows {
        let at = Where::Row(r.id);
        if walk.connections.contains_key(&r.topic) {
            walk.message(r.topic, r.time_ns, at, &r.data);
        }
    }
    read_topic(file, walk, opt)
}

/// A time in ns, in s.
fn seconds(ns: u64) -> f64 {
    (ns / 1_000_000_000) as f64 + (ns % 1_000_000_000) as f64 * 1e-9
}

/// MCAP's first (and last) bytes.
const MCAP_MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// The MCAP records of `b` from `start` on into `walk`: the schemas (message types) and
/// channels (topics), and the messages, in chunks (plain, LZ4 or zstd) or not
/// (<https://mcap.dev/spec>). The footer ends the walk; a file that ends inside a record
/// is read up to there.
fn mcap_records(
    file: &str,
    b: &[u8],
    start: usize,
    place: Place,
    walk: &mut Walk,
) -> Result<(), Error> {
    let mut c = Cursor::new(b);
    c.pos = start;
    while c.pos < b.len() {
        let at = c.pos;
        let op = c.take(1).map(|o| o[0]);
        let len = c.u64().and_then(|n| usize::try_from(n).ok());
        let Some((op, body)) = op.zip(len.and_then(|n| c.take(n))) else {
            // A file may end inside a record (a recording stopped abruptly); a chunk, whose
            // size its own header gave, may not.
            if let Place::Chunk(_) = place {
                return Err(Error::Invalid(format!(
                    "{file}: {}: expected a record (an opcode, a length and its content)",
                    place.at(at)
                )));
            }
            walk.cut = Some(place.at(at));
            return Ok(());
        };
        let bad = |what: &str| Error::Invalid(format!("{file}: {}: expected {what}", place.at(at)));
        let mut r = Cursor::new(body);
        let text = |r: &mut Cursor| r.string().map(|s| String::from_utf8_lossy(s).into_owned());
        match op {
            // Schema: id, name, encoding, data.
            0x03 => {
                let id = r.u16().ok_or_else(|| bad("a schema's id"))?;
                let name = text(&mut r).ok_or_else(|| bad("a schema's name"))?;
                walk.schemas.insert(id, ros1_name(&name));
            }
            // Channel: id, schema id, topic, message encoding, metadata.
            0x04 => {
                let id = r.u16().ok_or_else(|| bad("a channel's id"))?;
                let schema = r.u16().ok_or_else(|| bad("a channel's schema"))?;
                let topic = text(&mut r).ok_or_else(|| bad("a channel's topic"))?;
                let enc = text(&mut r).ok_or_else(|| bad("a channel's message encoding"))?;
                let ty = walk.schemas.get(&schema).cloned().unwrap_or_default();
                let enc = match enc.as_str() {
                    "cdr" => Encoding::Cdr,
                    "ros1" => Encoding::Ros1,
                    _ => Encoding::Other,
                };
                walk.connections
                    .insert(u32::from(id), Connection { topic, ty, enc });
            }
            // Message: channel, sequence, log time (ns), publish time, data.
            0x05 => {
                let head = (r.u16(), r.u32(), r.u64(), r.u64());
                let (Some(ch), Some(_), Some(ns), Some(_)) = head else {
                    return Err(bad("a message's channel, sequence and times"));
                };
                let conn = u32::from(ch);
                *walk.counts.entry(conn).or_default() += 1;
                walk.message(conn, ns, Where::Byte(place, at), &body[r.pos..]);
            }
            // Chunk: start and end times, uncompressed size and CRC, compression, records.
            0x06 if matches!(place, Place::Chunk(_)) => {
                return Err(bad(
                    "a schema, a channel or a message in a chunk, found a chunk",
                ));
            }
            0x06 => {
                let head = (r.u64(), r.u64(), r.u64(), r.u32());
                let (Some(_), Some(_), Some(size), Some(_)) = head else {
                    return Err(bad("a chunk's times and size"));
                };
                let how = r.string().ok_or_else(|| bad("a chunk's compression"))?;
                let n = r.u64().and_then(|n| usize::try_from(n).ok());
                let data = n
                    .and_then(|n| r.take(n))
                    .ok_or_else(|| bad("a chunk's records"))?;
                let how: &[u8] = match how {
                    b"" => b"none",
                    other => other,
                };
                let size = usize::try_from(size).ok();
                let chunk = decompress(how, data, size)
                    .map_err(|why| bad(&format!("a chunk that decompresses: {why}")))?;
                mcap_records(file, &chunk, 0, Place::Chunk(at), walk)?;
            }
            // Footer: the end of the data.
            0x02 if matches!(place, Place::File) => return Ok(()),
            // The header, the indexes, attachments, metadata, statistics: nothing to read.
            _ => {}
        }
    }
    Ok(())
}

/// The topics of a bag: each with its type and how many messages it has.
fn topics(walk: &Walk) -> BTreeMap<String, (String, usize)> {
    let mut out: BTreeMap<String, (String, usize)> = BTreeMap::new();
    for (id, c) in &walk.connections {
        let n = walk.counts.get(id).copied().unwrap_or(0);
        let e = out.entry(c.topic.clone()).or_insert((c.ty.clone(), 0));
        e.1 += n;
    }
    out
}

fn read_topic(file: &str, walk: Walk, opt: &BagOptions) -> Result<(Samples, Report), Error> {
    let all = topics(&walk);
    let list = |pick: &dyn Fn(&str) -> bool| -> String {
        let l = listed(all.iter().filter(|(_, (ty, _))| pick(ty)));
        if l.is_empty() {
            "none".to_string()
        } else {
            l
        }
    };
    let refuse = |why: String| Error::Invalid(format!("{file}: {why}"));
    let topic = match &opt.topic {
        Some(t) => {
            let Some((ty, _)) = all.get(t) else {
                return Err(refuse(format!(
                    "topic {} not found; the bag has {}",
                    quote(t),
                    list(&|_| true)
                )));
            };
            if !reads_type(ty) {
                return Err(refuse(format!(
                    "topic {t} is a {ty}, not a type read ({}); the bag's topics of a type \
                     read: {}",
                    type_names(),
                    list(&reads_type)
                )));
            }
            t.clone()
        }
        None => {
            let readable: Vec<&String> = (all.iter())
                .filter(|(_, (ty, _))| reads_type(ty))
                .map(|(t, _)| t)
                .collect();
            match readable[..] {
                [one] => one.clone(),
                [] => {
                    let cut = walk.cut.as_ref().map_or_else(String::new, |at| {
                        format!(" (it ends inside a record at {at}: a recording stopped abruptly?)")
                    });
                    return Err(refuse(format!(
                        "no topic of a type read ({}); the bag has {}{cut}",
                        type_names(),
                        list(&|_| true)
                    )));
                }
                _ => {
                    return Err(refuse(format!(
                        "{} topics of a type read: choose one with --topic: {}",
                        readable.len(),
                        list(&reads_type)
                    )))
                }
            }
        }
    };
    let ty = all[&topic].0.clone();
    let default_kind = BAG_TYPES
        .iter()
        .find(|(t, _)| *t == ty)
        .and_then(|(_, k)| *k);
    let Some(kind) = opt.kind.or(default_kind) else {
        return Err(refuse(format!(
            "topic {topic} is a {ty}, which holds a UWB tag's position or a VO's pose: say \
             which with --kind uwb or --kind vo"
        )));
    };
    let mut report = Report {
        row_name: Some("messages"),
        ..Report::default()
    };
    let others = listed(all.iter().filter(|(t, _)| **t != topic));
    report.notes.push(format!(
        "read topic {topic} ({ty}){}",
        if others.is_empty() {
            String::new()
        } else {
            format!("; not read: {others}")
        }
    ));
    if walk.orphans > 0 {
        report.notes.push(format!(
            "{} of a connection the bag does not describe (no topic, no type): not read",
            counted(walk.orphans, "messages")
        ));
    }
    if let Some(at) = &walk.cut {
        report.notes.push(format!(
            "the bag ends inside a record at {at} (a recording stopped abruptly?): read up \
             to there"
        ));
    }
    let conns: Vec<u32> = (walk.connections.iter())
        .filter(|(_, c)| c.topic == topic)
        .map(|(id, _)| *id)
        .collect();
    if (conns.iter()).any(|c| {
        walk.connections
            .get(c)
            .is_some_and(|c| c.enc == Encoding::Other)
    }) {
        return Err(refuse(format!(
            "topic {topic}'s messages are in an encoding not read (ROS 1's, or CDR)"
        )));
    }
    let realsense = topic.starts_with("/device_") && ty == "geometry_msgs/Transform";
    // librealsense's recorder writes each pose's tracker confidence on the pose's
    // metadata topic, at the pose's record time.
    let mut recorded_confidence: BTreeMap<u64, f64> = BTreeMap::new();
    if let Some(meta) = topic.strip_suffix("/transform/data").filter(|_| realsense) {
        let meta = format!("{meta}/metadata");
        for (conn, key, v) in &walk.confidences {
            if walk.connections.get(conn).is_some_and(|c| c.topic == meta) {
                recorded_confidence.insert(*key, *v);
            }
        }
    }
    let lac = opt.linear_accel_cov.unwrap_or(super::LINEAR_ACCEL_COV);
    let mut by_record_time = 0usize;
    let mut foreign_cov: Option<f64> = None;
    let mut poses: Vec<Pose> = Vec::new();
    for m in walk.messages.iter().filter(|m| conns.contains(&m.conn)) {
        report.rows += 1;
        let Some(d) = &m.decoded else {
            return Err(refuse(format!(
                "{}: expected a {ty} message, found {} bytes, too few for one",
                m.at, m.len
            )));
        };
        let t = match d.stamp.filter(|&s| s > 0.0) {
            Some(s) => s,
            None => {
                by_record_time += 1;
                seconds(m.time_ns)
            }
        };
        if !(t.is_finite() && d.p.iter().all(|v| v.is_finite() && is_length(v * 1000.0))) {
            report.drop("messages with a position not finite or beyond ±1e15 mm");
            continue;
        }
        let q = d.q;
        if !q.iter().flatten().all(|v| v.is_finite()) {
            report.drop("messages with an orientation not finite");
            continue;
        }
        let mut conf = recorded_confidence.get(&m.time_ns).copied();
        if let (Some(cov), true) = (d.cov0, ty == "nav_msgs/Odometry") {
            conf = realsense_ros_confidence(cov, lac);
            if conf.is_none() {
                if opt.linear_accel_cov.is_some() {
                    return Err(refuse(format!(
                        "{}: expected realsense-ros's pose covariance, {lac} × 10^(3 − \
                         confidence), found {cov}",
                        m.at
                    )));
                }
                foreign_cov.get_or_insert(cov);
            }
        }
        poses.push((t, d.p, q, conf));
    }
    if by_record_time > 0 {
        report.notes.push(format!(
            "{} stamped with the time they were recorded{}",
            counted(by_record_time, "messages"),
            if realsense {
                " (librealsense's recorder: seconds since the recording's start)"
            } else {
                " (their header has no stamp)"
            }
        ));
    }
    if let Some(cov) = foreign_cov {
        for p in &mut poses {
            p.3 = None;
        }
        report.notes.push(format!(
            "no tracker confidence read: the pose covariance is not realsense-ros's, {lac} × \
             10^(3 − confidence) (found {cov})"
        ));
    }
    if poses.is_empty() {
        return Err(refuse(format!(
            "topic {topic} has no message with a position{}",
            if report.n_dropped() > 0 {
                format!(" (dropped: {})", report.dropped_text())
            } else {
                String::new()
            }
        )));
    }
    let samples = match kind {
        LogKind::Vo => {
            let planar = if realsense { t265_planar } else { ros_planar };
            let samples = sessions(poses, planar, opt.jump_mm, &mut report);
            Samples::Vo(VoLog {
                samples,
                has_reset: true,
            })
        }
        LogKind::Uwb => {
            let mut out = Vec::with_capacity(poses.len());
            let mut t0 = None;
            for (t, p, _, _) in in_order(poses, |p| p.0, &mut report) {
                let base = *t0.get_or_insert(t);
                report.t0_abs = Some(base);
                out.push(UwbSample {
                    t_s: t - base,
                    p_world_mm: p2(p[0] * 1000.0, p[1] * 1000.0),
                    z_mm: Some(p[2] * 1000.0),
                    quality: None,
                });
            }
            Samples::Uwb(out)
        }
    };
    Ok((samples, report))
}

/// Topics said in a note or an error, at most this many (a bag of librealsense's recorder
/// has a topic for each of its options).
const LISTED: usize = 12;

/// Topics with their types and message counts, those of most messages first, at most
/// [`LISTED`] of them and the number of the others: "/imu (sensor_msgs/Imu, 40000
/// messages), … and 31 more topics".
fn listed<'a>(topics: impl Iterator<Item = (&'a String, &'a (String, usize))>) -> String {
    let mut t: Vec<_> = topics.collect();
    t.sort_by_key(|e| std::cmp::Reverse(e.1 .1));
    let more = t.len().saturating_sub(LISTED);
    let mut l: Vec<String> = (t.iter().take(LISTED))
        .map(|(t, (ty, n))| format!("{t} ({ty}, {})", counted(*n, "messages")))
        .collect();
    if more > 0 {
        let s = if more == 1 { "" } else { "s" };
        l.push(format!("… and {more} more topic{s}"));
    }
    l.join(", ")
}

/// The message types read, for an error.
fn type_names() -> String {
    let names: Vec<&str> = BAG_TYPES.iter().map(|(t, _)| *t).collect();
    names.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One record: its header's fields, then its data.
    fn rec(fields: &[(&str, &[u8])], data: &[u8]) -> Vec<u8> {
        let mut header = Vec::new();
        for (name, value) in fields {
            let f = [name.as_bytes(), b"=", value].concat();
            header.extend((f.len() as u32).to_le_bytes());
            header.extend(f);
        }
        let mut out = (header.len() as u32).to_le_bytes().to_vec();
        out.extend(header);
        out.extend((data.len() as u32).to_le_bytes());
        out.extend(data);
        out
    }

    /// A connection of `topic` and `ty`, as id 0.
    fn connection(topic: &str, ty: &str) -> Vec<u8> {
        connection_id(0, topic, ty)
    }

    /// A connection of `topic` and `ty`, as id `id`.
    fn connection_id(id: u32, topic: &str, ty: &str) -> Vec<u8> {
        let inner = rec(&[("type", ty.as_bytes()), ("md5sum", b"*")], b"");
        // A connection's data is its fields alone (the record's own lengths stripped).
        let fields_only = &inner[4..inner.len() - 4];
        rec(
            &[
                ("op", &[OP_CONNECTION]),
                ("conn", &id.to_le_bytes()),
                ("topic", topic.as_bytes()),
            ],
            fields_only,
        )
    }

    /// A message of connection 0 at `sec` s.
    fn message(sec: u32, data: &[u8]) -> Vec<u8> {
        message_on(0, sec, data)
    }

    /// A message of connection `conn` at `sec` s.
    fn message_on(conn: u32, sec: u32, data: &[u8]) -> Vec<u8> {
        let time = [sec.to_le_bytes(), 0u32.to_le_bytes()].concat();
        rec(
            &[
                ("op", &[OP_MESSAGE]),
                ("conn", &conn.to_le_bytes()),
                ("time", &time),
            ],
            data,
        )
    }

    /// The report of a bag of one plain chunk of `records`, read with the defaults.
    fn report_of(records: &[u8]) -> Report {
        let bytes = [MAGIC, &chunk("none", records)].concat();
        bag("b.bag", &bytes, &BagOptions::default())
            .expect("read")
            .1
    }

    /// A `geometry_msgs/PointStamped` at `sec` s (its header stamped then), at (x, y, z) m.
    fn point(sec: u32, p: [f64; 3]) -> Vec<u8> {
        let mut m = [1u32.to_le_bytes(), sec.to_le_bytes(), 0u32.to_le_bytes()].concat();
        m.extend(3u32.to_le_bytes());
        m.extend(b"map");
        for v in p {
            m.extend(v.to_le_bytes());
        }
        m
    }

    fn chunk(compression: &str, records: &[u8]) -> Vec<u8> {
        let size = (records.len() as u32).to_le_bytes();
        rec(
            &[
                ("op", &[OP_CHUNK]),
                ("compression", compression.as_bytes()),
                ("size", &size),
            ],
            records,
        )
    }

    fn uwb(bytes: &[u8]) -> Result<Vec<UwbSample>, String> {
        match bag("b.bag", bytes, &BagOptions::default()) {
            Ok((Samples::Uwb(u), _)) => Ok(u),
            Ok((Samples::Vo(_), _)) => Err("VO".into()),
            Err(e) => Err(e.to_string()),
        }
    }

    #[test]
    fn a_bag_made_by_hand_reads_and_its_faults_are_named_at_their_byte() {
        let conn = connection("/uwb", "geometry_msgs/PointStamped");
        let inner = [
            conn,
            message(7, &point(7, [1.0, 2.0, 0.5])),
            message(8, &point(8, [1.5, 2.0, 0.5])),
        ]
        .concat();
        let good = [MAGIC, &chunk("none", &inner)].concat();
        let u = uwb(&good).expect("read");
        assert_eq!(u.len(), 2);
        assert_eq!(
            (u[1].t_s, u[1].p_world_mm, u[1].z_mm),
            (1.0, p2(1500.0, 2000.0), Some(500.0))
        );
        // Points read as a VO: positions with no yaw (not the identity's 0).
        let vo = BagOptions {
            kind: Some(LogKind::Vo),
            ..BagOptions::default()
        };
        let Ok((Samples::Vo(v), _)) = bag("b.bag", &good, &vo) else {
            panic!("a VO");
        };
        assert_eq!(v.samples.len(), 2);
        assert!(v.samples.iter().all(|s| s.yaw_rad.is_none()), "{v:?}");
        // A message too short for its type.
        let short = point(9, [1.0, 2.0, 0.5]);
        let cut = [&inner[..], &message(9, &short[..short.len() - 1])].concat();
        let e = uwb(&[MAGIC, &chunk("none", &cut)].concat()).unwrap_err();
        assert!(
            e.starts_with("b.bag: byte ") && e.contains("of the chunk at byte 13: expected a geometry_msgs/PointStamped message, found 42 bytes, too few for one"),
            "{e}"
        );
        // Chunks do not nest; a compression not read is named.
        let nested = [MAGIC, &chunk("none", &chunk("none", &inner))].concat();
        let e = uwb(&nested).unwrap_err();
        assert_eq!(e, "b.bag: byte 0 of the chunk at byte 13: expected a connection or a message in a chunk, found a chunk");
        let e = uwb(&[MAGIC, &chunk("xz", &inner)].concat()).unwrap_err();
        assert_eq!(e, "b.bag: byte 13: expected a chunk that decompresses: a compression of none, lz4, bz2 or zstd, found \"xz\"");
        // LZ4 and bzip2 chunks read as the plain one.
        let mut lz4 = lz4_flex::frame::FrameEncoder::new(Vec::new());
        std::io::Write::write_all(&mut lz4, &inner).expect("lz4");
        let lz4 = lz4.finish().expect("lz4");
        let size = (inner.len() as u32).to_le_bytes();
        let c = rec(
            &[
                ("op", &[OP_CHUNK]),
                ("compression", b"lz4"),
                ("size", &size),
            ],
            &lz4,
        );
        assert_eq!(uwb(&[MAGIC, &c].concat()).expect("lz4"), u);
        // A size that is not the data's is a chunk that does not decompress.
        let c = rec(
            &[
                ("op", &[OP_CHUNK]),
                ("compression", b"lz4"),
                ("size", &9u32.to_le_bytes()),
            ],
            &lz4,
        );
        let e = uwb(&[MAGIC, &c].concat()).unwrap_err();
        assert!(
            e.ends_with(&format!(
                "9 bytes, as its header says, found {}",
                inner.len()
            )),
            "{e}"
        );
    }

    /// An MCAP record: its opcode, its length, its content.
    fn mcap_rec(op: u8, content: &[u8]) -> Vec<u8> {
        [&[op][..], &(content.len() as u64).to_le_bytes(), content].concat()
    }

    fn mcap_string(s: &str) -> Vec<u8> {
        [&(s.len() as u32).to_le_bytes()[..], s.as_bytes()].concat()
    }

    /// A `geometry_msgs/PointStamped` in CDR, big- or little-endian, stamped at `sec`.
    fn cdr_point(big: bool, sec: i32, p: [f64; 3]) -> Vec<u8> {
        let u32b = |v: u32| {
            if big {
                v.to_be_bytes()
            } else {
                v.to_le_bytes()
            }
        };
        let mut m = vec![0, u8::from(!big), 0, 0];
        m.extend(u32b(sec as u32));
        m.extend(u32b(0));
        m.extend(u32b(4)); // "map" and its NUL
        m.extend(b"map\0");
        // The stamp and the frame take 16 bytes of data: the point is aligned at 16.
        for v in p {
            m.extend(if big {
                v.to_be_bytes()
            } else {
                v.to_le_bytes()
            });
        }
        m
    }

    #[test]
    fn an_mcap_file_made_by_hand_reads_cdr_of_either_byte_order() {
        let schema = [
            &1u16.to_le_bytes()[..],
            &mcap_string("geometry_msgs/msg/PointStamped"),
            &mcap_string("ros2msg"),
            &0u32.to_le_bytes(),
        ]
        .concat();
        let channel = [
            &3u16.to_le_bytes()[..],
            &1u16.to_le_bytes(),
            &mcap_string("/uwb"),
            &mcap_string("cdr"),
            &0u32.to_le_bytes(),
        ]
        .concat();
        let message = |big: bool, sec: i32, x: f64| {
            let head = [
                &3u16.to_le_bytes()[..],
                &0u32.to_le_bytes(),
                &(sec as u64 * 1_000_000_000).to_le_bytes(),
                &0u64.to_le_bytes(),
            ]
            .concat();
            mcap_rec(0x05, &[head, cdr_point(big, sec, [x, 2.0, 0.5])].concat())
        };
        let file = [
            MCAP_MAGIC,
            &mcap_rec(0x03, &schema),
            &mcap_rec(0x04, &channel),
            &message(false, 7, 1.0),
            &message(true, 8, 1.5),
            &mcap_rec(0x02, &[0; 20]),
            MCAP_MAGIC,
        ]
        .concat();
        let u = uwb(&file).expect("read");
        assert_eq!(u.len(), 2);
        assert_eq!(
            (u[1].t_s, u[1].p_world_mm, u[1].z_mm),
            (1.0, p2(1500.0, 2000.0), Some(500.0))
        );
        // Cut inside a record: read up to there.
        let cut = &file[..file.len() - 40];
        assert_eq!(uwb(cut).expect("cut").len(), 1);
        // A message encoding not read: its topic's messages are not decoded, and said.
        let other = [
            &3u16.to_le_bytes()[..],
            &1u16.to_le_bytes(),
            &mcap_string("/uwb"),
            &mcap_string("json"),
            &0u32.to_le_bytes(),
        ]
        .concat();
        let file = [
            MCAP_MAGIC,
            &mcap_rec(0x03, &schema),
            &mcap_rec(0x04, &other),
            &message(false, 7, 1.0),
        ]
        .concat();
        let e = uwb(&file).unwrap_err();
        assert!(
            e.contains("topic /uwb's messages are in an encoding not read (ROS 1's, or CDR)"),
            "{e}"
        );
    }

    #[test]
    fn a_bag_of_many_topics_names_those_of_most_messages_and_counts_the_rest() {
        let mut inner = connection("/uwb", "geometry_msgs/PointStamped");
        inner.extend(message(7, &point(7, [1.0, 2.0, 0.5])));
        for k in 1..=14u32 {
            inner.extend(connection_id(
                k,
                &format!("/device_0/sensor_0/option/o{k:02}/value"),
                "std_msgs/Float32",
            ));
        }
        // The option o14 has two messages, the others none.
        for _ in 0..2 {
            inner.extend(message_on(14, 7, &[0; 4]));
        }
        let r = report_of(&inner);
        let note = &r.notes[0];
        assert!(
            note.starts_with("read topic /uwb (geometry_msgs/PointStamped); not read: /device_0/sensor_0/option/o14/value (std_msgs/Float32, 2 messages), /device_0/sensor_0/option/o01/value (std_msgs/Float32, 0 messages), "),
            "{note}"
        );
        assert!(note.ends_with(", … and 2 more topics"), "{note}");
        assert_eq!(r.row_name, Some("messages"));
        // A message of a connection never described: said, not lost without a word.
        inner.extend(message_on(99, 7, &[0; 4]));
        let r = report_of(&inner);
        assert!(r.notes.contains(&"1 message of a connection the bag does not describe (no topic, no type): not read".to_string()), "{:?}", r.notes);
    }
}
