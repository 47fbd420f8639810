//! Writes captures. The daemon runs it on its recording thread, never on the control loop.

use super::format::{Device, MAX_RECORD_DATA, RecordKind, encode_header, encode_record_header};
use core::time::Duration;
use std::io::{self, Write};

/// Appends records to a capture. Time comes from the caller (the daemon's monotonic clock, or
/// simulated time); a timestamp earlier than the previous one is recorded as the previous one,
/// so the file stays ordered even if a caller's clock misbehaves. Writes go straight to `out`:
/// give it a `BufWriter` and call [`Recorder::flush`] as often as losing data on a crash allows.
#[derive(Debug)]
pub struct Recorder<W: Write> {
    out: W,
    last_t: Duration,
    records: u64,
}

impl<W: Write> Recorder<W> {
    /// Writes the header. `origin_unix_ns` is the wall-clock time at t = 0 (0 if unknown).
    pub fn new(mut out: W, origin_unix_ns: u64) -> io::Result<Self> {
        out.write_all(&encode_header(origin_unix_ns))?;
        Ok(Recorder {
            out,
            last_t: Duration::ZERO,
            records: 0,
        })
    }

    /// Appends one record (several when `data` exceeds 65535 bytes).
    pub fn record(
        &mut self,
        t: Duration,
        device: Device,
        kind: RecordKind,
        data: &[u8],
    ) -> io::Result<()> {
        let t = t.max(self.last_t);
        self.last_t = t;
        let mut chunks = data.chunks(MAX_RECORD_DATA).peekable();
        if chunks.peek().is_none() {
            self.out
                .write_all(&encode_record_header(t, device, kind, 0))?;
            self.records += 1;
            return Ok(());
        }
        for chunk in chunks {
            // Invariant: chunks(MAX_RECORD_DATA) yields at most u16::MAX bytes.
            let len = u16::try_from(chunk.len()).unwrap_or(u16::MAX);
            self.out
                .write_all(&encode_record_header(t, device, kind, len))?;
            self.out.write_all(chunk)?;
            self.records += 1;
        }
        Ok(())
    }

    /// Bytes read from `device`.
    pub fn rx(&mut self, t: Duration, device: Device, data: &[u8]) -> io::Result<()> {
        self.record(t, device, RecordKind::Rx, data)
    }

    /// Bytes written to `device`.
    pub fn tx(&mut self, t: Duration, device: Device, data: &[u8]) -> io::Result<()> {
        self.record(t, device, RecordKind::Tx, data)
    }

    /// The port of `device` was opened at `path`.
    pub fn opened(&mut self, t: Duration, device: Device, path: &str) -> io::Result<()> {
        self.record(t, device, RecordKind::Opened, path.as_bytes())
    }

    /// The port of `device` was closed or lost.
    pub fn closed(&mut self, t: Duration, device: Device, reason: &str) -> io::Result<()> {
        self.record(t, device, RecordKind::Closed, reason.as_bytes())
    }

    /// Records written.
    pub fn records(&self) -> u64 {
        self.records
    }

    /// Flushes the underlying writer.
    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }

    /// The underlying writer.
    pub fn into_inner(self) -> W {
        self.out
    }
}
