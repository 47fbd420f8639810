//! The capture file layout (all integers little-endian):
//!
//! ```text
//! header, 24 bytes
//!   0  8  magic  89 41 50 43 41 50 0D 0A   ("\x89APCAP\r\n")
//!   8  2  version = 1
//!  10  2  header length = 24 (a reader skips to this offset; later versions may append fields)
//!  12  8  origin: wall-clock time at t = 0, ns since the Unix epoch (0 = unknown; informational)
//!  20  4  reserved = 0
//! records, until the end of the file, each 12 bytes + data
//!   0  8  t: monotonic ns since the origin, never decreasing through the file
//!   8  1  device: 1 Kobuki, 2 StarGazer
//!   9  1  kind: 0 rx (device → host bytes), 1 tx (host → device bytes),
//!              2 port opened (data: the port path, UTF-8), 3 port closed (data: reason, UTF-8)
//!  10  2  data length (0–65535)
//!  12  …  data
//! ```
//! The magic's high first byte and CR LF catch text-mode mangling, as PNG's does. Readers keep
//! records with device or kind codes they do not know (as `Other`), so old readers can skip what
//! new writers add.

use core::time::Duration;

/// The first 8 bytes of every capture.
pub const MAGIC: [u8; 8] = [0x89, b'A', b'P', b'C', b'A', b'P', b'\r', b'\n'];
/// The format version this module writes.
pub const VERSION: u16 = 1;
/// Header length of version 1.
pub const HEADER_LEN: usize = 24;
/// Length of a record's fixed part.
pub const RECORD_HEADER_LEN: usize = 12;
/// The most data one record carries; longer writes are split.
pub const MAX_RECORD_DATA: usize = u16::MAX as usize;

/// Which serial device a record belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Device {
    /// The Kobuki base (code 1).
    Kobuki,
    /// The StarGazer (code 2).
    StarGazer,
    /// A code this version does not know.
    Other(u8),
}

impl Device {
    /// The code on disk.
    pub const fn code(self) -> u8 {
        match self {
            Device::Kobuki => 1,
            Device::StarGazer => 2,
            Device::Other(c) => c,
        }
    }

    /// From the code on disk.
    pub const fn from_code(c: u8) -> Self {
        match c {
            1 => Device::Kobuki,
            2 => Device::StarGazer,
            c => Device::Other(c),
        }
    }

    /// A lowercase name (`kobuki`, `stargazer`, `device-N`).
    pub fn name(self) -> std::borrow::Cow<'static, str> {
        match self {
            Device::Kobuki => "kobuki".into(),
            Device::StarGazer => "stargazer".into(),
            Device::Other(c) => format!("device-{c}").into(),
        }
    }
}

/// What a record holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RecordKind {
    /// Bytes read from the device (code 0).
    Rx,
    /// Bytes written to the device (code 1).
    Tx,
    /// The port was (re)opened (code 2); data is the port path. Decoders restart here.
    Opened,
    /// The port was closed or lost (code 3); data is the reason.
    Closed,
    /// A code this version does not know.
    Other(u8),
}

impl RecordKind {
    /// The code on disk.
    pub const fn code(self) -> u8 {
        match self {
            RecordKind::Rx => 0,
            RecordKind::Tx => 1,
            RecordKind::Opened => 2,
            RecordKind::Closed => 3,
            RecordKind::Other(c) => c,
        }
    }

    /// From the code on disk.
    pub const fn from_code(c: u8) -> Self {
        match c {
            0 => RecordKind::Rx,
            1 => RecordKind::Tx,
            2 => RecordKind::Opened,
            3 => RecordKind::Closed,
            c => RecordKind::Other(c),
        }
    }
}

/// The header's content.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Header {
    /// Format version.
    pub version: u16,
    /// Wall-clock time at t = 0 in ns since the Unix epoch; 0 = unknown.
    pub origin_unix_ns: u64,
}

/// One record.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Record<'a> {
    /// Time since the capture's origin.
    pub t: Duration,
    /// Device.
    pub device: Device,
    /// What the data is.
    pub kind: RecordKind,
    /// The bytes.
    pub data: &'a [u8],
}

/// Whether `prefix` (the first bytes of a file) starts a capture.
pub fn is_capture(prefix: &[u8]) -> bool {
    prefix.starts_with(&MAGIC)
}

/// The header bytes for a capture whose t = 0 is `origin_unix_ns`.
pub fn encode_header(origin_unix_ns: u64) -> [u8; HEADER_LEN] {
    let mut h = [0u8; HEADER_LEN];
    h[..8].copy_from_slice(&MAGIC);
    h[8..10].copy_from_slice(&VERSION.to_le_bytes());
    h[10..12].copy_from_slice(&(HEADER_LEN as u16).to_le_bytes());
    h[12..20].copy_from_slice(&origin_unix_ns.to_le_bytes());
    h
}

/// Nanoseconds of `t`, saturating at `u64::MAX` (584 years).
pub fn duration_ns(t: Duration) -> u64 {
    u64::try_from(t.as_nanos()).unwrap_or(u64::MAX)
}

/// A record's fixed part. `len` must be at most [`MAX_RECORD_DATA`].
pub fn encode_record_header(
    t: Duration,
    device: Device,
    kind: RecordKind,
    len: u16,
) -> [u8; RECORD_HEADER_LEN] {
    let mut h = [0u8; RECORD_HEADER_LEN];
    h[..8].copy_from_slice(&duration_ns(t).to_le_bytes());
    h[8] = device.code();
    h[9] = kind.code();
    h[10..12].copy_from_slice(&len.to_le_bytes());
    h
}
