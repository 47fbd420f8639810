//! One device's serial link: its pseudo-terminal (plugged or not), the fault injector on its
//! output, the baud-rate model, and the capture of both directions.

use crate::fault::{Delivery, DeviceId, Fault, FaultStats, Injector};
use crate::pty::{LINK_BAUD, Pty};
use crate::uart;
use apprentice_protocol::capture::{Device, Recorder};
use std::fs::File;
use std::io::{self, BufWriter};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Counters of one link's traffic, since the start.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Units (frames, sentences) the device produced.
    pub units: u64,
    /// Bytes written to the host (after faults).
    pub bytes_out: u64,
    /// Bytes read from the host.
    pub bytes_in: u64,
    /// Bytes lost because the host was not reading (pty buffer full, or discarded as stale) or
    /// the device was unplugged.
    pub bytes_lost: u64,
    /// Lockstep waits that ran out before the host read (or answered).
    pub host_timeouts: u64,
    /// Times the device was plugged in (including the first).
    pub plugs: u64,
}

/// A capture file for one device, written as the link runs. An I/O error stops the capture
/// and is kept for the report; the simulation goes on.
#[derive(Debug)]
pub(crate) struct CaptureSink {
    path: PathBuf,
    recorder: Option<Recorder<BufWriter<File>>>,
    error: Option<String>,
}

impl CaptureSink {
    pub(crate) fn create(path: &Path, origin_unix_ns: u64) -> io::Result<Self> {
        let file = File::create(path)?;
        let recorder = Recorder::new(BufWriter::new(file), origin_unix_ns)?;
        Ok(CaptureSink {
            path: path.to_path_buf(),
            recorder: Some(recorder),
            error: None,
        })
    }

    fn with(&mut self, what: impl FnOnce(&mut Recorder<BufWriter<File>>) -> io::Result<()>) {
        if let Some(r) = self.recorder.as_mut()
            && let Err(e) = what(r)
        {
            self.error = Some(format!("capture {}: {e}", self.path.display()));
            self.recorder = None;
        }
    }

    pub(crate) fn flush(&mut self) {
        self.with(|r| r.flush());
    }

    /// Flushes and syncs; returns the error that stopped the capture, if any.
    pub(crate) fn finish(&mut self) -> Option<String> {
        if let Some(r) = self.recorder.take() {
            let result = r
                .into_inner()
                .into_inner()
                .map_err(|e| e.into_error())
                .and_then(|f| f.sync_all());
            if let Err(e) = result {
                self.error = Some(format!("capture {}: {e}", self.path.display()));
            }
        }
        self.error.clone()
    }

    pub(crate) fn path(&self) -> &Path {
        &self.path
    }
}

/// A simulated device's end of the serial line.
#[derive(Debug)]
pub(crate) struct Link {
    id: DeviceId,
    device: Device,
    path: PathBuf,
    pty: Option<Pty>,
    pub(crate) injector: Injector,
    capture: Option<CaptureSink>,
    stats: LinkStats,
    out: Vec<u8>,
    resampled: Vec<u8>,
    /// Whether the host reads what is written (lockstep waits for it only then).
    reading: bool,
    read_misses: u32,
    /// Whether the host answers each Kobuki frame (lockstep waits for the answer only then).
    pub(crate) answering: bool,
    reply_misses: u32,
    stale_limit: usize,
}

impl Link {
    pub(crate) fn new(
        id: DeviceId,
        path: PathBuf,
        injector: Injector,
        capture: Option<CaptureSink>,
    ) -> Self {
        Link {
            id,
            device: match id {
                DeviceId::Kobuki => Device::Kobuki,
                DeviceId::StarGazer => Device::StarGazer,
            },
            path,
            pty: None,
            injector,
            capture,
            stats: LinkStats::default(),
            out: Vec::with_capacity(512),
            resampled: Vec::with_capacity(1024),
            reading: true,
            read_misses: 0,
            answering: true,
            reply_misses: 0,
            stale_limit: 2048,
        }
    }

    pub(crate) fn id(&self) -> DeviceId {
        self.id
    }

    pub(crate) fn path(&self) -> &Path {
        &self.path
    }

    pub(crate) fn stats(&self) -> LinkStats {
        self.stats
    }

    pub(crate) fn fault_stats(&self) -> FaultStats {
        self.injector.stats()
    }

    pub(crate) fn is_plugged(&self) -> bool {
        self.pty.is_some()
    }

    pub(crate) fn master_fd(&self) -> Option<std::os::fd::RawFd> {
        self.pty.as_ref().map(|p| p.master_fd())
    }

    /// The slave device currently behind the path.
    pub(crate) fn slave_name(&self) -> Option<PathBuf> {
        self.pty.as_ref().map(|p| p.slave_name().to_path_buf())
    }

    /// Plugs the device in: a new pseudo-terminal behind the path.
    pub(crate) fn plug(&mut self, now: Duration) -> io::Result<()> {
        if self.pty.is_some() {
            return Ok(());
        }
        let pty = Pty::open(&self.path)?;
        let path = pty.link().display().to_string();
        self.pty = Some(pty);
        self.stats.plugs += 1;
        self.reading = true;
        self.read_misses = 0;
        self.answering = true;
        self.reply_misses = 0;
        let device = self.device;
        if let Some(c) = self.capture.as_mut() {
            c.with(|r| r.opened(now, device, &path));
        }
        Ok(())
    }

    /// Unplugs: the path disappears and the host's reads fail.
    pub(crate) fn unplug(&mut self, now: Duration) {
        if self.close(now, "unplugged") {
            self.injector.stats_mut().unplugs += 1;
        }
    }

    /// Closes the pseudo-terminal (if open) and marks it in the capture.
    fn close(&mut self, now: Duration, reason: &str) -> bool {
        if self.pty.take().is_none() {
            return false;
        }
        let device = self.device;
        if let Some(c) = self.capture.as_mut() {
            c.with(|r| r.closed(now, device, reason));
            c.flush();
        }
        true
    }

    pub(crate) fn add_fault(&mut self, now: Duration, fault: Fault) {
        self.injector.add(now, fault);
    }

    /// Bytes written and not yet read by the host.
    pub(crate) fn unread(&self) -> usize {
        self.pty.as_ref().map_or(0, |p| p.unread())
    }

    /// Sends one unit the device produced at `now` at `device_baud`, through the faults.
    /// Returns whether the host got it intact (so an answer may be expected).
    pub(crate) fn send(&mut self, now: Duration, unit: &[u8], device_baud: u32) -> bool {
        self.stats.units += 1;
        let Some(pty) = self.pty.as_ref() else {
            self.stats.bytes_lost += unit.len() as u64;
            return false;
        };
        let host_baud = pty.host_baud().unwrap_or(LINK_BAUD);
        self.out.clear();
        let delivery = self.injector.unit(now, unit, host_baud, &mut self.out);
        let mut intact = delivery == Delivery::Intact && device_baud == host_baud;
        let bytes: &[u8] = if device_baud != host_baud {
            // Both ends disagree (the host set another rate, or the device changed its own).
            self.resampled.clear();
            uart::resample(&self.out, device_baud, host_baud, &mut self.resampled);
            &self.resampled
        } else {
            &self.out
        };
        if bytes.is_empty() {
            return false;
        }
        let unread = pty.unread();
        if unread > self.stale_limit {
            // The host is not reading: drop the backlog, as a USB adapter nobody polls would,
            // so a host that opens the port later sees fresh data.
            pty.discard_unread();
            self.stats.bytes_lost += unread as u64;
        }
        // A write error (the host side hung up) loses the bytes like a full buffer does.
        let written: usize = pty.write(bytes).unwrap_or_default();
        self.stats.bytes_out += written as u64;
        self.stats.bytes_lost += (bytes.len() - written) as u64;
        intact &= written == bytes.len();
        if written > 0 {
            let device = self.device;
            let data = &bytes[..written];
            if let Some(c) = self.capture.as_mut() {
                c.with(|r| r.rx(now, device, data));
            }
        }
        intact
    }

    /// Reads what the host sent (non-blocking) into `buf`; converts it to the device's rate.
    /// Returns the bytes as the device receives them.
    pub(crate) fn receive<'b>(
        &mut self,
        now: Duration,
        buf: &'b mut Vec<u8>,
        device_baud: u32,
    ) -> &'b [u8] {
        buf.clear();
        let Some(pty) = self.pty.as_ref() else {
            return buf;
        };
        let mut chunk = [0u8; 512];
        loop {
            match pty.read(&mut chunk) {
                Ok(0) | Err(_) => break,
                Ok(n) => buf.extend_from_slice(&chunk[..n]),
            }
        }
        if buf.is_empty() {
            return buf;
        }
        self.stats.bytes_in += buf.len() as u64;
        let device = self.device;
        if let Some(c) = self.capture.as_mut() {
            let data = &buf[..];
            c.with(|r| r.tx(now, device, data));
        }
        let host_baud = pty.host_baud().unwrap_or(LINK_BAUD);
        if host_baud != device_baud {
            let sent = std::mem::take(buf);
            uart::resample(&sent, host_baud, device_baud, buf);
        }
        buf
    }

    /// Lockstep: waits until the host has read what was written (bounded). Returns false on
    /// timeout. A host that misses three waits in a row is not waited for until it has read
    /// everything again.
    pub(crate) fn wait_read(&mut self, timeout: Duration) -> bool {
        let Some(pty) = self.pty.as_ref() else {
            return true;
        };
        if !self.reading {
            if pty.unread() == 0 {
                self.reading = true;
                self.read_misses = 0;
            }
            return false;
        }
        let start = Instant::now();
        // Written bytes reach the slave's queue asynchronously (a few µs, a kernel work item):
        // wait until they were seen there and are gone, or briefly for them to appear at all
        // (a fast host may have read them before the first look).
        let settle = Duration::from_micros(300);
        let mut seen = false;
        loop {
            let n = pty.unread();
            if n > 0 {
                seen = true;
            } else if seen || start.elapsed() >= settle {
                self.read_misses = 0;
                return true;
            }
            if start.elapsed() >= timeout {
                self.stats.host_timeouts += 1;
                self.read_misses += 1;
                if self.read_misses >= 3 {
                    self.reading = false;
                }
                return false;
            }
            if start.elapsed() < Duration::from_micros(50) {
                std::hint::spin_loop();
            } else {
                std::thread::sleep(Duration::from_micros(50));
            }
        }
    }

    /// The host's answer came in time.
    pub(crate) fn answered(&mut self) {
        self.reply_misses = 0;
        self.answering = true;
    }

    /// A wait for an answer timed out; after three in a row the host is not waited for until
    /// it answers again.
    pub(crate) fn reply_missed(&mut self) {
        self.stats.host_timeouts += 1;
        self.reply_misses += 1;
        if self.reply_misses >= 3 {
            self.answering = false;
        }
    }

    pub(crate) fn flush_capture(&mut self) {
        if let Some(c) = self.capture.as_mut() {
            c.flush();
        }
    }

    /// Ends the link: unplugged, capture flushed and synced. Returns the capture file and any
    /// capture error.
    pub(crate) fn finish(&mut self, now: Duration) -> (Option<PathBuf>, Option<String>) {
        self.close(now, "simulation ended");
        match self.capture.as_mut() {
            Some(c) => {
                let err = c.finish();
                (Some(c.path().to_path_buf()), err)
            }
            None => (None, None),
        }
    }
}
