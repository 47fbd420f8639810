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
    /// A version this reader does not know.
    UnsupportedVersion(u16),
    /// A header length shorter than version 1's.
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
            CaptureErrorKind::BadHeaderLength(n) => {
                write!(
                    f,
                    "capture header length {n} at byte 10 is shorter than {HEADER_LEN}"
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
        if got < MAGIC.len() || h[..MAGIC.len()] != MAGIC {
            return Err(CaptureError {
                offset: 0,
                kind: CaptureErrorKind::NotACapture,
            });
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
        if usize::from(header_len) < HEADER_LEN {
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
