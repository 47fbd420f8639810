//! Reads captures from any `Read`, record by record, reusing one buffer.

use super::format::{
    Device, HEADER_LEN, Header, MAGIC, RECORD_HEADER_LEN, Record, RecordKind, VERSION,
};
use core::fmt;
use core::time::Duration;
use std::io::{self, Read};

/// What is wrong with a capture, and where.
#[derive(Debug)]
pub struct CaptureError {
    /// Byte offset in the file where the problem starts.
    pub offset: u64,
    /// The problem.
    pub kind: CaptureErrorKind,
}

/// The problems a capture can have.
#[derive(Debug)]
pub enum CaptureErrorKind {
    /// The file does not start with the capture magic.
    NotACapture,
    /// The file starts with the capture magic altered (CR LF turned into LF by a text-mode
    /// copy, the high first byte stripped or re-encoded): a damaged capture, not other data.
    DamagedMagic {
        /// The first bytes of the file (up to the magic's length).
        found: Vec<u8>,
    },
    /// A version this reader does not know.
    UnsupportedVersion(u16),
    /// A header length shorter than version 1's, or longer than any plausible header (256
    /// bytes).
    BadHeaderLength(u16),
    /// The file ends inside the header or a record (typically a crash while writing; every
    /// record before it was read).
    Truncated {
        /// Index of the torn record (0-based); `None` for the header.
        record: Option<u64>,
        /// Bytes the header or record needs.
        needed: usize,
        /// Bytes present.
        got: usize,
    },
    /// A record's timestamp is earlier than the one before.
    TimeWentBack {
        /// Index of the record.
        record: u64,
        /// The previous record's time.
        previous: Duration,
        /// This record's time.
        t: Duration,
    },
    /// Reading failed.
    Io(io::Error),
}

impl fmt::Display for CaptureError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let at = self.offset;
        match &self.kind {
            CaptureErrorKind::NotACapture => {
                write!(f, "not a capture file (no capture magic at byte 0)")
            }
            CaptureErrorKind::UnsupportedVersion(v) => {
                write!(
                    f,
                    "capture version {v} at byte 8 is not supported (this build reads {VERSION})"
                )
            }
            CaptureErrorKind::DamagedMagic { found } => {
                let hex = |b: &[u8]| {
                    b.iter()
                        .map(|x| format!("{x:02X}"))
                        .collect::<Vec<_>>()
                        .join(" ")
                };
                let how = if found.first() != Some(&MAGIC[0]) {
                    "its first byte 0x89 was changed (a 7-bit or text-encoding conversion)"
                } else if found.get(6) == Some(&b'\n') {
                    "its CR LF was turned into LF (a text-mode copy or a line-ending conversion)"
                } else {
                    "it was altered"
                };
                write!(
                    f,
                    "damaged capture: the magic at byte 0 is {} instead of {}: {how}; \
                     a capture must be copied as binary",
                    hex(found),
                    hex(&MAGIC)
                )
            }
            CaptureErrorKind::BadHeaderLength(n) if usize::from(*n) < HEADER_LEN => {
                write!(
                    f,
                    "capture header length {n} at byte 10 is shorter than {HEADER_LEN}"
                )
            }
            CaptureErrorKind::BadHeaderLength(n) => {
                write!(
                    f,
                    "capture header length {n} at byte 10 is not plausible: version {VERSION}'s \
                     header is {HEADER_LEN} bytes, and at most {MAX_HEADER_LEN} are accepted; \
                     the header is damaged"
                )
            }
            CaptureErrorKind::Truncated {
                record: None,
                needed,
                got,
            } => {
                write!(
                    f,
                    "capture ends inside its header at byte {at} ({got} of {needed} bytes)"
                )
            }
            CaptureErrorKind::Truncated {
                record: Some(r),
                needed,
                got,
            } => write!(
                f,
                "capture ends inside record {r} starting at byte {at} ({got} of {needed} bytes); \
                 the records before it are intact"
            ),
            CaptureErrorKind::TimeWentBack {
                record,
                previous,
                t,
            } => write!(
                f,
                "record {record} at byte {at} has time {:.9} s, earlier than the previous {:.9} s",
                t.as_secs_f64(),
                previous.as_secs_f64()
            ),
            CaptureErrorKind::Io(e) => write!(f, "reading the capture at byte {at}: {e}"),
        }
    }
}

/// The longest header a reader accepts: version 1's is [`HEADER_LEN`] bytes, and fields a
/// later writer appends are skipped, but a length field beyond this is a damaged header (it
/// would swallow records as header bytes).
const MAX_HEADER_LEN: usize = 256;

/// Where the recognisable part of the magic, `APCAP`, may start in a damaged one: the high
/// first byte may be gone, or re-encoded as up to three bytes.
const DAMAGED_MAGIC_SEARCH: usize = 3;

impl CaptureError {
    /// Checks the first bytes of a file: `None` when they start with the capture magic;
    /// otherwise the error a [`Reader`] reports — [`CaptureErrorKind::DamagedMagic`] when they
    /// are recognisably a capture's magic, altered, [`CaptureErrorKind::Truncated`] when the
    /// file ends inside the magic, [`CaptureErrorKind::NotACapture`] when they are something
    /// else. Give it at least the magic's length when the file has it.
    pub fn for_magic(prefix: &[u8]) -> Option<CaptureError> {
        if prefix.starts_with(&MAGIC) {
            return None;
        }
        if !prefix.is_empty() && MAGIC.starts_with(prefix) {
            return Some(CaptureError {
                offset: prefix.len() as u64,
                kind: CaptureErrorKind::Truncated {
                    record: None,
                    needed: HEADER_LEN,
                    got: prefix.len(),
                },
            });
        }
        let name = &MAGIC[1..6]; // "APCAP"
        let damaged = (0..=DAMAGED_MAGIC_SEARCH).any(|at| {
            prefix
                .get(at..at + name.len())
                .is_some_and(|window| window == name)
        });
        let kind = if damaged {
            CaptureErrorKind::DamagedMagic {
                found: prefix[..prefix.len().min(MAGIC.len())].to_vec(),
            }
        } else {
            CaptureErrorKind::NotACapture
        };
        Some(CaptureError { offset: 0, kind })
    }
}

impl std::error::Error for CaptureError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &self.kind {
            CaptureErrorKind::Io(e) => Some(e),
            _ => None,
        }
    }
}

/// Reads until `buf` is full or the input ends; returns the bytes read.
fn read_fully(input: &mut impl Read, buf: &mut [u8]) -> io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match input.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

/// A capture being read.
#[derive(Debug)]
pub struct Reader<R: Read> {
    input: R,
    header: Header,
    offset: u64,
    records: u64,
    last_t: Duration,
    data: Vec<u8>,
    failed: bool,
}

impl<R: Read> Reader<R> {
    /// Reads and checks the header.
    pub fn new(mut input: R) -> Result<Self, CaptureError> {
        let mut h = [0u8; HEADER_LEN];
        let got = read_fully(&mut input, &mut h).map_err(|e| CaptureError {
            offset: 0,
            kind: CaptureErrorKind::Io(e),
        })?;
        if let Some(e) = CaptureError::for_magic(&h[..got]) {
            return Err(e);
        }
        if got < HEADER_LEN {
            return Err(CaptureError {
                offset: got as u64,
                kind: CaptureErrorKind::Truncated {
                    record: None,
                    needed: HEADER_LEN,
                    got,
                },
            });
        }
        let version = u16::from_le_bytes([h[8], h[9]]);
        if version != VERSION {
            return Err(CaptureError {
                offset: 8,
                kind: CaptureErrorKind::UnsupportedVersion(version),
            });
        }
        let header_len = u16::from_le_bytes([h[10], h[11]]);
        if !(HEADER_LEN..=MAX_HEADER_LEN).contains(&usize::from(header_len)) {
            return Err(CaptureError {
                offset: 10,
                kind: CaptureErrorKind::BadHeaderLength(header_len),
            });
        }
        let mut origin = [0u8; 8];
        origin.copy_from_slice(&h[12..20]);
        let mut offset = HEADER_LEN as u64;
        // Skip header fields a later version appended.
        let extra = usize::from(header_len) - HEADER_LEN;
        if extra > 0 {
            let mut skip = vec![0u8; extra];
            let got = read_fully(&mut input, &mut skip).map_err(|e| CaptureError {
                offset,
                kind: CaptureErrorKind::Io(e),
            })?;
            if got < extra {
                return Err(CaptureError {
                    offset: offset + got as u64,
                    kind: CaptureErrorKind::Truncated {
                        record: None,
                        needed: usize::from(header_len),
                        got: HEADER_LEN + got,
                    },
                });
            }
            offset += extra as u64;
        }
        Ok(Reader {
            input,
            header: Header {
                version,
                origin_unix_ns: u64::from_le_bytes(origin),
            },
            offset,
            records: 0,
            last_t: Duration::ZERO,
            data: Vec::new(),
            failed: false,
        })
    }

    /// The header.
    pub fn header(&self) -> Header {
        self.header
    }

    /// Records read so far.
    pub fn records(&self) -> u64 {
        self.records
    }

    /// The next record; `Ok(None)` at a clean end of the file. After an error, every later call
    /// returns `Ok(None)`.
    pub fn next_record(&mut self) -> Result<Option<Record<'_>>, CaptureError> {
        if self.failed {
            return Ok(None);
        }
        match self.read_record() {
            Ok(true) => {}
            Ok(false) => return Ok(None),
            Err(e) => {
                self.failed = true;
                return Err(e);
            }
        }
        let h = &self.data[..RECORD_HEADER_LEN];
        let t = Duration::from_nanos(u64::from_le_bytes([
            h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7],
        ]));
        Ok(Some(Record {
            t,
            device: Device::from_code(h[8]),
            kind: RecordKind::from_code(h[9]),
            data: &self.data[RECORD_HEADER_LEN..],
        }))
    }

    /// Reads one record into `self.data` (fixed part, then data); false at a clean end.
    fn read_record(&mut self) -> Result<bool, CaptureError> {
        let start = self.offset;
        let io_err = |e| CaptureError {
            offset: start,
            kind: CaptureErrorKind::Io(e),
        };
        self.data.resize(RECORD_HEADER_LEN, 0);
        let got = read_fully(&mut self.input, &mut self.data[..]).map_err(io_err)?;
        if got == 0 {
            return Ok(false);
        }
        let truncated = |needed, got| CaptureError {
            offset: start,
            kind: CaptureErrorKind::Truncated {
                record: Some(self.records),
                needed,
                got,
            },
        };
        if got < RECORD_HEADER_LEN {
            return Err(truncated(RECORD_HEADER_LEN, got));
        }
        let len = usize::from(u16::from_le_bytes([self.data[10], self.data[11]]));
        let mut tb = [0u8; 8];
        tb.copy_from_slice(&self.data[..8]);
        let t = Duration::from_nanos(u64::from_le_bytes(tb));
        if t < self.last_t {
            return Err(CaptureError {
                offset: start,
                kind: CaptureErrorKind::TimeWentBack {
                    record: self.records,
                    previous: self.last_t,
                    t,
                },
            });
        }
        self.data.resize(RECORD_HEADER_LEN + len, 0);
        let got =
            read_fully(&mut self.input, &mut self.data[RECORD_HEADER_LEN..]).map_err(io_err)?;
        if got < len {
            return Err(truncated(RECORD_HEADER_LEN + len, RECORD_HEADER_LEN + got));
        }
        self.last_t = t;
        self.offset += (RECORD_HEADER_LEN + len) as u64;
        self.records += 1;
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::capture::format::encode_header;

    fn kind_of(bytes: &[u8]) -> CaptureErrorKind {
        match Reader::new(bytes) {
            Ok(_) => panic!("accepted {bytes:02X?}"),
            Err(e) => e.kind,
        }
    }

    #[test]
    fn a_damaged_magic_is_named_as_such() {
        let good = encode_header(0);
        let mut lf = good.to_vec();
        lf.remove(6); // CR LF → LF
        let mut seven_bit = good.to_vec();
        seven_bit[0] &= 0x7F;
        let mut replaced = good.to_vec();
        replaced.splice(0..1, [0xEF, 0xBF, 0xBD]); // U+FFFD
        for (bytes, how) in [
            (lf, "CR LF was turned into LF"),
            (seven_bit, "first byte 0x89"),
            (replaced, "first byte 0x89"),
        ] {
            let e = Reader::new(&bytes[..]).unwrap_err();
            assert!(
                matches!(e.kind, CaptureErrorKind::DamagedMagic { .. }),
                "{e}"
            );
            let msg = e.to_string();
            assert!(
                msg.contains("damaged capture") && msg.contains(how),
                "{msg}"
            );
        }
        assert!(matches!(
            kind_of(b"\xAA\x55 raw kobuki bytes"),
            CaptureErrorKind::NotACapture
        ));
        assert!(matches!(kind_of(b""), CaptureErrorKind::NotACapture));
        assert!(matches!(
            kind_of(&good[..5]),
            CaptureErrorKind::Truncated { record: None, .. }
        ));
        assert!(CaptureError::for_magic(&good).is_none());
    }

    #[test]
    fn the_header_length_must_be_plausible() {
        let mut file = encode_header(0).to_vec();
        file.extend(vec![0u8; 70_000]);
        for (len, ok) in [
            (23u16, false),
            (24, true),
            (28, true),
            (256, true),
            (257, false),
            (65_535, false),
        ] {
            let mut f = file.clone();
            f[10..12].copy_from_slice(&len.to_le_bytes());
            match Reader::new(&f[..]) {
                Ok(_) => assert!(ok, "header length {len} accepted"),
                Err(e) => {
                    assert!(!ok, "header length {len}: {e}");
                    assert!(matches!(e.kind, CaptureErrorKind::BadHeaderLength(n) if n == len));
                    assert!(
                        e.to_string()
                            .contains(&format!("header length {len} at byte 10"))
                    );
                }
            }
        }
    }
}
