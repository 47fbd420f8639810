//! Serial captures: the daemon records both links itself, from the start with `[capture]
//! enabled`, or from `apprentice ctl capture on` until `ctl capture off`.
//!
//! The control thread's [`Tap`] copies every byte it reads from or writes to a device, and every
//! port opened or lost, into fixed-size [`Chunk`]s on a bounded channel: `try_send`, so nothing
//! is allocated and nothing waits; when the channel is full the chunk is dropped and counted
//! (a port event among the dropped is written back from what follows it: see `Writer::write`).
//! The capture thread appends the chunks to `captures/<stamp>.apcap` in the capture format of
//! `apprentice_protocol::capture` (what `apprentice decode` and the replay tests read), flushed
//! every second and fsync'd when a file is closed. A file that reaches `max_file_bytes` is
//! closed and the next one begins with an `opened` record for each port then open, so every
//! file decodes on its own; the oldest files beyond `keep_files` are removed. While recording
//! is off the tap sends only the (rare) port events, so that a file started later knows which
//! ports are open; switching off closes the file.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::time::{Duration, Instant};

use apprentice_protocol::capture::{self as format, Recorder};

use super::messages::{CHUNK_BYTES, CaptureMsg, Chunk, ChunkKind, ToIpc, text};
use super::state_dir::stamp;
use crate::control::mode::Device;
use crate::diag::EventKind;

/// How often the capture is flushed to the operating system (a crash of the daemon loses at
/// most this much; the file is fsync'd when it is closed).
const FLUSH_EVERY: Duration = Duration::from_secs(1);

/// What the status shows of the capture, shared by the tap (drops), the capture thread (files
/// and bytes) and the switch (which reads them for the status).
#[derive(Debug, Default)]
pub struct Counters {
    pub files: AtomicU64,
    pub bytes: AtomicU64,
    /// Chunks a full channel refused.
    pub dropped: AtomicU64,
}

/// The control thread's end: copies traffic into chunks and hands them over without waiting.
#[derive(Debug, Clone)]
pub struct Tap {
    tx: SyncSender<CaptureMsg>,
    on: Arc<AtomicBool>,
    counters: Arc<Counters>,
}

impl Tap {
    /// `on` says whether traffic is recorded now.
    pub fn new(tx: SyncSender<CaptureMsg>, on: Arc<AtomicBool>, counters: Arc<Counters>) -> Self {
        Self { tx, on, counters }
    }

    /// Bytes read from `device`.
    pub fn rx(&self, t: Duration, device: Device, bytes: &[u8]) {
        if self.on.load(Ordering::Relaxed) {
            self.bytes(t, device, ChunkKind::Rx, bytes);
        }
    }

    /// Bytes written to `device`.
    pub fn tx(&self, t: Duration, device: Device, bytes: &[u8]) {
        if self.on.load(Ordering::Relaxed) {
            self.bytes(t, device, ChunkKind::Tx, bytes);
        }
    }

    pub fn opened(&self, t: Duration, device: Device) {
        let on = self.on.load(Ordering::Relaxed);
        self.send(chunk(t, device, ChunkKind::Opened, on, &[]));
    }

    pub fn closed(&self, t: Duration, device: Device, why: std::io::ErrorKind) {
        let on = self.on.load(Ordering::Relaxed);
        self.send(chunk(t, device, ChunkKind::Closed(why), on, &[]));
    }

    fn bytes(&self, t: Duration, device: Device, kind: ChunkKind, bytes: &[u8]) {
        for piece in bytes.chunks(CHUNK_BYTES) {
            self.send(chunk(t, device, kind, true, piece));
        }
    }

    fn send(&self, c: Chunk) {
        match self.tx.try_send(CaptureMsg::Chunk(c)) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => {
                self.counters.dropped.fetch_add(1, Ordering::Relaxed);
            }
            // The capture thread has stopped (it said why); the traffic goes unrecorded.
            Err(TrySendError::Disconnected(_)) => {}
        }
    }
}

fn chunk(t: Duration, device: Device, kind: ChunkKind, recording: bool, piece: &[u8]) -> Chunk {
    let mut data = [0u8; CHUNK_BYTES];
    let n = piece.len().min(CHUNK_BYTES);
    data[..n].copy_from_slice(&piece[..n]);
    Chunk {
        t,
        device,
        kind,
        recording,
        // `n ≤ CHUNK_BYTES` < 65536.
        len: n as u16,
        data,
    }
}

pub struct CaptureSetup {
    pub dir: PathBuf,
    pub max_file_bytes: u64,
    pub keep_files: usize,
    /// Each device's port, named in its `opened` records.
    pub kobuki_port: PathBuf,
    pub stargazer_port: PathBuf,
    /// Wall-clock time (ns since the Unix epoch) at the daemon clock's zero; 0 if unknown.
    pub origin_unix_ns: u64,
}

pub struct CaptureLinks {
    pub rx: Receiver<CaptureMsg>,
    pub ipc: SyncSender<ToIpc>,
    pub counters: Arc<Counters>,
}

/// The ipc thread's end: `ctl capture on|off`, and the capture's part of the status.
#[derive(Debug, Clone)]
pub struct CaptureSwitch {
    pub on: Arc<AtomicBool>,
    pub tx: SyncSender<CaptureMsg>,
    pub dir: PathBuf,
    pub counters: Arc<Counters>,
}

impl CaptureSwitch {
    /// For the status.
    pub fn status(&self) -> crate::diag::Capture {
        let c = &self.counters;
        crate::diag::Capture {
            recording: self.on.load(Ordering::Relaxed),
            files: u32::try_from(c.files.load(Ordering::Relaxed)).unwrap_or(u32::MAX),
            bytes: c.bytes.load(Ordering::Relaxed),
            dropped: c.dropped.load(Ordering::Relaxed),
        }
    }

    /// Switches recording on or off; the answer for the person who asked.
    pub fn set(&self, on: bool) -> String {
        let was = self.on.swap(on, Ordering::Relaxed);
        // The thread closes its file on a pause. The queue holds thousands of chunks: if it
        // is full, the thread is far behind, and the chunks dropped meanwhile are reported.
        let _ = self.tx.try_send(if on {
            CaptureMsg::Resume
        } else {
            CaptureMsg::Pause
        });
        match (was, on) {
            (false, true) => format!("serial capture on: recording into {}", self.dir.display()),
            (true, true) => format!("serial capture already on ({})", self.dir.display()),
            (true, false) => "serial capture off: the file is closed".into(),
            (false, false) => "serial capture already off".into(),
        }
    }
}

/// The file being written.
struct Current {
    path: PathBuf,
    rec: Recorder<BufWriter<File>>,
    bytes: u64,
}

/// One record to write.
enum Entry<'a> {
    Rx(&'a [u8]),
    Tx(&'a [u8]),
    Opened,
    Closed(String),
}

/// The reason written for a closing inferred from a later opening (see [`Writer::write`]).
const LOST_CLOSE: &str = "closed (the event was dropped from a full capture queue)";

struct Writer {
    setup: CaptureSetup,
    counters: Arc<Counters>,
    current: Option<Current>,
    /// Which ports are open (Kobuki, StarGazer), for the start of the next file.
    open: [bool; 2],
    /// After a write error nothing more is written (it was reported once).
    failed: bool,
    chunks: u64,
    /// Port events inferred from what came after them (see [`Writer::write`]).
    inferred: u64,
}

fn index(d: Device) -> usize {
    match d {
        Device::Kobuki => 0,
        Device::StarGazer => 1,
    }
}

fn on_disk(d: Device) -> format::Device {
    match d {
        Device::Kobuki => format::Device::Kobuki,
        Device::StarGazer => format::Device::StarGazer,
    }
}

impl Writer {
    /// Files started so far.
    fn files(&self) -> u64 {
        self.counters.files.load(Ordering::Relaxed)
    }

    fn port(&self, d: Device) -> String {
        let p = match d {
            Device::Kobuki => &self.setup.kobuki_port,
            Device::StarGazer => &self.setup.stargazer_port,
        };
        p.display().to_string()
    }

    /// Appends `c`, starting a file if none is open and closing it when it is full. A port
    /// event sent while recording was off only updates which ports are open.
    ///
    /// A port event lost to a full channel (dropped like any chunk) shows in what comes after
    /// it, and is written back just before that, with that time (its own is lost): bytes of a
    /// port thought closed mean it was opened; an opening of a port thought open means it was
    /// lost in between. So the records of every file stay consistent (each port's bytes after
    /// its `opened`, the decoders reset at a reconnection), whatever was dropped.
    fn write(&mut self, c: &Chunk) -> Result<(), String> {
        let lost = match (c.kind, self.open[index(c.device)]) {
            (ChunkKind::Rx | ChunkKind::Tx, false) => Some(Entry::Opened),
            (ChunkKind::Opened, true) => Some(Entry::Closed(LOST_CLOSE.into())),
            _ => None,
        };
        if let Some(entry) = lost {
            self.inferred += 1;
            self.append(c.t, c.device, c.recording, entry)?;
        }
        let entry = match c.kind {
            ChunkKind::Rx => Entry::Rx(c.bytes()),
            ChunkKind::Tx => Entry::Tx(c.bytes()),
            ChunkKind::Opened => Entry::Opened,
            ChunkKind::Closed(why) => Entry::Closed(why.to_string()),
        };
        self.append(c.t, c.device, c.recording, entry)
    }

    /// Appends one record (see [`Writer::write`]).
    fn append(
        &mut self,
        t: Duration,
        device: Device,
        recording: bool,
        entry: Entry,
    ) -> Result<(), String> {
        if self.failed || !recording {
            self.note_port(device, &entry);
            return Ok(());
        }
        if self.current.is_none() {
            self.start(t)?;
        }
        let port = matches!(entry, Entry::Opened).then(|| self.port(device));
        let Some(cur) = self.current.as_mut() else {
            return Ok(());
        };
        let dev = on_disk(device);
        let (result, len) = match (&entry, &port) {
            (Entry::Rx(bytes), _) => (cur.rec.rx(t, dev, bytes), bytes.len()),
            (Entry::Tx(bytes), _) => (cur.rec.tx(t, dev, bytes), bytes.len()),
            (Entry::Opened, port) => {
                let port = port.as_deref().unwrap_or_default();
                (cur.rec.opened(t, dev, port), port.len())
            }
            (Entry::Closed(why), _) => (cur.rec.closed(t, dev, why), why.len()),
        };
        result.map_err(|e| format!("cannot write the capture {}: {e}", cur.path.display()))?;
        let added = (format::RECORD_HEADER_LEN + len) as u64;
        cur.bytes += added;
        self.counters.bytes.fetch_add(added, Ordering::Relaxed);
        let full = cur.bytes >= self.setup.max_file_bytes;
        self.chunks += 1;
        self.note_port(device, &entry);
        if full {
            self.close()?;
        }
        Ok(())
    }

    fn note_port(&mut self, device: Device, entry: &Entry) {
        match entry {
            Entry::Opened => self.open[index(device)] = true,
            Entry::Closed(_) => self.open[index(device)] = false,
            Entry::Rx(_) | Entry::Tx(_) => {}
        }
    }

    /// A new file, beginning with the ports open now; the oldest beyond `keep_files` removed.
    fn start(&mut self, t: Duration) -> Result<(), String> {
        let dir = &self.setup.dir;
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create the capture directory {}: {e}", dir.display()))?;
        let path = dir.join(format!("{}.apcap", stamp()));
        let file = File::options()
            .write(true)
            .create_new(true)
            .open(&path)
            .map_err(|e| format!("cannot create the capture {}: {e}", path.display()))?;
        let mut rec = Recorder::new(BufWriter::new(file), self.setup.origin_unix_ns)
            .map_err(|e| format!("cannot write the capture {}: {e}", path.display()))?;
        let mut bytes = format::HEADER_LEN as u64;
        for d in [Device::Kobuki, Device::StarGazer] {
            if self.open[index(d)] {
                let port = self.port(d);
                rec.opened(t, on_disk(d), &port)
                    .map_err(|e| format!("cannot write the capture {}: {e}", path.display()))?;
                bytes += (format::RECORD_HEADER_LEN + port.len()) as u64;
            }
        }
        self.current = Some(Current { path, rec, bytes });
        self.counters.files.fetch_add(1, Ordering::Relaxed);
        self.counters.bytes.fetch_add(bytes, Ordering::Relaxed);
        prune(dir, self.setup.keep_files);
        Ok(())
    }

    fn flush(&mut self) -> Result<(), String> {
        match self.current.as_mut() {
            Some(cur) => cur
                .rec
                .flush()
                .map_err(|e| format!("cannot write the capture {}: {e}", cur.path.display())),
            None => Ok(()),
        }
    }

    /// Flushes, fsyncs and closes the current file.
    fn close(&mut self) -> Result<(), String> {
        let Some(cur) = self.current.take() else {
            return Ok(());
        };
        let path = cur.path;
        let mut rec = cur.rec;
        rec.flush()
            .and_then(|()| rec.into_inner().into_inner().map_err(|e| e.into_error()))
            .and_then(|f| f.sync_all())
            .map_err(|e| format!("cannot write the capture {}: {e}", path.display()))?;
        if let Some(dir) = path.parent()
            && let Ok(d) = File::open(dir)
        {
            let _ = d.sync_all();
        }
        Ok(())
    }
}

/// The capture files in `dir`, oldest first (by their stamps: time, then sequence number).
pub fn capture_files(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut files: Vec<((String, u64), PathBuf)> = entries
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let stem = name.strip_suffix(".apcap")?;
            let (time, seq) = stem.rsplit_once('-')?;
            Some(((time.to_owned(), seq.parse().ok()?), e.path()))
        })
        .collect();
    files.sort();
    files.into_iter().map(|(_, p)| p).collect()
}

/// Removes the oldest capture files beyond `keep`.
fn prune(dir: &Path, keep: usize) {
    let files = capture_files(dir);
    let extra = files.len().saturating_sub(keep);
    for p in &files[..extra] {
        let _ = std::fs::remove_file(p);
    }
}

/// Runs the capture thread until [`CaptureMsg::Shutdown`] (or the control thread hangs up);
/// the open file is flushed and fsync'd. A write error (a full disk) is reported once and ends
/// the recording until the next [`CaptureMsg::Resume`] (`ctl capture on`), never the daemon:
/// the chunks are still taken off the channel.
pub fn run(setup: CaptureSetup, links: CaptureLinks) {
    let mut w = Writer {
        setup,
        counters: links.counters.clone(),
        current: None,
        open: [false; 2],
        failed: false,
        chunks: 0,
        inferred: 0,
    };
    let mut reported_drops = 0;
    let mut flushed_at = Instant::now();
    let fail = |w: &mut Writer, e: String| {
        w.failed = true;
        w.current = None;
        text(
            &links.ipc,
            EventKind::Warning,
            format!("{e}; serial capture stopped"),
        );
    };
    loop {
        match links.rx.recv_timeout(FLUSH_EVERY) {
            Ok(CaptureMsg::Chunk(c)) => {
                let files = w.files();
                if let Err(e) = w.write(&c) {
                    fail(&mut w, e);
                } else if w.files() > files {
                    // A new file (it may already be closed, if it filled at once).
                    text(
                        &links.ipc,
                        EventKind::Info,
                        format!(
                            "serial capture: writing file {} in {}",
                            w.files(),
                            w.setup.dir.display()
                        ),
                    );
                }
            }
            Ok(CaptureMsg::Pause) => {
                if let Err(e) = w.close() {
                    fail(&mut w, e);
                }
            }
            Ok(CaptureMsg::Resume) => w.failed = false,
            Ok(CaptureMsg::Shutdown) | Err(RecvTimeoutError::Disconnected) => break,
            Err(RecvTimeoutError::Timeout) => {}
        }
        if flushed_at.elapsed() >= FLUSH_EVERY {
            flushed_at = Instant::now();
            if let Err(e) = w.flush() {
                fail(&mut w, e);
            }
            let dropped = links.counters.dropped.load(Ordering::Relaxed);
            if dropped > reported_drops {
                text(
                    &links.ipc,
                    EventKind::Warning,
                    format!(
                        "serial capture: {} chunks dropped (the capture thread fell behind)",
                        dropped - reported_drops
                    ),
                );
                reported_drops = dropped;
            }
        }
    }
    // Whatever was still queued, then the file closed whole.
    while let Ok(CaptureMsg::Chunk(c)) = links.rx.try_recv() {
        if let Err(e) = w.write(&c) {
            fail(&mut w, e);
        }
    }
    if let Err(e) = w.close() {
        fail(&mut w, e);
    }
    let dropped = links.counters.dropped.load(Ordering::Relaxed);
    text(
        &links.ipc,
        EventKind::Info,
        format!(
            "serial capture closed: {} records in {} files under {}, {dropped} chunks dropped \
             ({} port events inferred from what followed them)",
            w.chunks,
            w.files(),
            w.setup.dir.display(),
            w.inferred
        ),
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use apprentice_protocol::capture::{Reader, RecordKind};
    use std::sync::mpsc::sync_channel;

    struct Dir(PathBuf);

    impl Dir {
        fn new(tag: &str) -> Self {
            let p = std::env::temp_dir()
                .join(format!("apprentice-capture-{tag}-{}", std::process::id()));
            let _ = std::fs::remove_dir_all(&p);
            Self(p)
        }
    }

    impl Drop for Dir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    fn setup(dir: &Path, max_file_bytes: u64, keep_files: usize) -> CaptureSetup {
        CaptureSetup {
            dir: dir.to_path_buf(),
            max_file_bytes,
            keep_files,
            kobuki_port: "/dev/kobuki".into(),
            stargazer_port: "/dev/stargazer".into(),
            origin_unix_ns: 7,
        }
    }

    /// Runs the capture thread on `msgs`; returns what it told the ipc thread.
    fn capture(
        setup: CaptureSetup,
        msgs: impl FnOnce(&Tap, &CaptureSwitch),
    ) -> Vec<(EventKind, String)> {
        let (tx, rx) = sync_channel(1 << 16);
        let (ipc_tx, ipc_rx) = sync_channel(64);
        let counters = Arc::new(Counters::default());
        let on = Arc::new(AtomicBool::new(true));
        let tap = Tap::new(tx.clone(), on.clone(), counters.clone());
        let switch = CaptureSwitch {
            on,
            tx: tx.clone(),
            dir: setup.dir.clone(),
            counters: counters.clone(),
        };
        let h = std::thread::spawn(move || {
            run(
                setup,
                CaptureLinks {
                    rx,
                    ipc: ipc_tx,
                    counters,
                },
            )
        });
        msgs(&tap, &switch);
        tx.send(CaptureMsg::Shutdown).unwrap();
        h.join().unwrap();
        ipc_rx
            .try_iter()
            .filter_map(|m| match m {
                ToIpc::Text { kind, text } => Some((kind, text)),
                _ => None,
            })
            .collect()
    }

    /// Every record of a file: (t, device, kind, data). Fails on any read error.
    fn records(path: &Path) -> Vec<(Duration, format::Device, RecordKind, Vec<u8>)> {
        let mut r = Reader::new(std::io::BufReader::new(File::open(path).unwrap())).unwrap();
        assert_eq!(r.header().origin_unix_ns, 7);
        let mut out = Vec::new();
        while let Some(rec) = r.next_record().unwrap() {
            out.push((rec.t, rec.device, rec.kind, rec.data.to_vec()));
        }
        out
    }

    /// The byte pattern: byte `i` of a device's stream is `(i·7 + device) mod 251`.
    fn pattern(start: usize, len: usize, device: u8) -> Vec<u8> {
        (start..start + len)
            .map(|i| ((i * 7 + usize::from(device)) % 251) as u8)
            .collect()
    }

    #[test]
    fn files_rotate_keep_the_newest_and_each_decodes_on_its_own() {
        let dir = Dir::new("rotate");
        let texts = capture(setup(&dir.0, 4000, 3), |tap, _| {
            tap.opened(Duration::ZERO, Device::Kobuki);
            tap.opened(Duration::ZERO, Device::StarGazer);
            let (mut k, mut s) = (0, 0);
            for i in 0..200u64 {
                let t = Duration::from_millis(10 * i);
                // Reads of 100 bytes, writes of 300 (more than one chunk).
                tap.rx(t, Device::Kobuki, &pattern(k, 100, 1));
                k += 100;
                tap.tx(t, Device::StarGazer, &pattern(s, 300, 2));
                s += 300;
            }
            tap.closed(
                Duration::from_secs(2),
                Device::Kobuki,
                std::io::ErrorKind::BrokenPipe,
            );
        });
        assert!(
            texts
                .iter()
                .any(|(_, t)| t.contains("serial capture closed")),
            "{texts:?}"
        );
        assert!(
            !texts.iter().any(|(k, _)| *k == EventKind::Warning),
            "{texts:?}"
        );
        // Each file started is announced (more were written than are kept).
        let started = texts
            .iter()
            .filter(|(_, t)| t.contains("writing file"))
            .count();
        assert!(started > 3, "{texts:?}");
        let files = capture_files(&dir.0);
        assert_eq!(files.len(), 3, "only the newest are kept: {files:?}");
        let mut last_t = Duration::ZERO;
        let mut streams: [Vec<u8>; 2] = [Vec::new(), Vec::new()];
        for (i, f) in files.iter().enumerate() {
            let recs = records(f);
            // Each file opens with the two ports (the first file kept is not the first written).
            let opened: Vec<_> = recs
                .iter()
                .take(2)
                .map(|r| (r.1, r.2, String::from_utf8_lossy(&r.3).into_owned()))
                .collect();
            assert_eq!(
                opened,
                [
                    (
                        format::Device::Kobuki,
                        RecordKind::Opened,
                        "/dev/kobuki".into()
                    ),
                    (
                        format::Device::StarGazer,
                        RecordKind::Opened,
                        "/dev/stargazer".into()
                    )
                ],
                "file {i}"
            );
            let size = std::fs::metadata(f).unwrap().len();
            assert!(size <= 4000 + 12 + 256, "file {i}: {size} bytes");
            for (t, d, kind, data) in &recs[2..] {
                assert!(*t >= last_t);
                last_t = *t;
                match (d, kind) {
                    (format::Device::Kobuki, RecordKind::Rx) => streams[0].extend(data),
                    (format::Device::StarGazer, RecordKind::Tx) => streams[1].extend(data),
                    (format::Device::Kobuki, RecordKind::Closed) => {
                        assert_eq!(i, files.len() - 1, "the close is the last thing");
                        assert_eq!(String::from_utf8_lossy(data), "broken pipe");
                    }
                    other => panic!("unexpected record {other:?}"),
                }
            }
        }
        // What is kept is the tail of what was sent, every byte in order.
        let (k_total, s_total) = (200 * 100, 200 * 300);
        for (i, (total, device)) in [(k_total, 1u8), (s_total, 2u8)].into_iter().enumerate() {
            let got = &streams[i];
            assert!(!got.is_empty() && got.len() < total, "device {device}");
            assert_eq!(*got, pattern(total - got.len(), got.len(), device));
        }
    }

    #[test]
    fn a_full_channel_drops_and_counts_without_waiting() {
        let (tx, _rx) = sync_channel(2);
        let counters = Arc::new(Counters::default());
        let tap = Tap::new(tx, Arc::new(AtomicBool::new(true)), counters.clone());
        // 10 chunks: 5 reads of 2 chunks each.
        for _ in 0..5 {
            tap.rx(Duration::ZERO, Device::Kobuki, &[0u8; CHUNK_BYTES + 1]);
        }
        assert_eq!(counters.dropped.load(Ordering::Relaxed), 8);
    }

    #[test]
    fn an_unwritable_directory_is_reported_once_and_the_thread_goes_on() {
        let dir = Dir::new("unwritable");
        std::fs::write(&dir.0, b"a file, not a directory").unwrap();
        let texts = capture(setup(&dir.0.join("captures"), 1 << 20, 2), |tap, _| {
            for i in 0..50 {
                tap.rx(Duration::from_millis(i), Device::Kobuki, b"abc");
            }
        });
        let warnings: Vec<_> = texts
            .iter()
            .filter(|(k, _)| *k == EventKind::Warning)
            .collect();
        assert_eq!(warnings.len(), 1, "{texts:?}");
        assert!(
            warnings[0]
                .1
                .contains("cannot create the capture directory")
                && warnings[0].1.contains("serial capture stopped"),
            "{warnings:?}"
        );
        let _ = std::fs::remove_file(&dir.0);
    }

    /// Off and on again (`ctl capture`): what is sent while off is not recorded, switching
    /// off closes the file, and the next file knows the ports that opened or closed meanwhile.
    #[test]
    fn switched_off_and_on_a_new_file_starts_with_the_ports_open_now() {
        let dir = Dir::new("switch");
        let t = Duration::from_millis;
        let texts = capture(setup(&dir.0, 1 << 20, 8), |tap, switch| {
            tap.opened(t(0), Device::Kobuki);
            tap.opened(t(0), Device::StarGazer);
            tap.rx(t(1), Device::Kobuki, b"first");
            assert!(switch.set(false).contains("off"));
            tap.rx(t(2), Device::Kobuki, b"unrecorded");
            tap.closed(t(3), Device::StarGazer, std::io::ErrorKind::UnexpectedEof);
            tap.closed(t(4), Device::Kobuki, std::io::ErrorKind::UnexpectedEof);
            tap.opened(t(5), Device::Kobuki);
            assert!(switch.set(true).contains("recording into"));
            assert!(switch.set(true).contains("already on"));
            tap.tx(t(6), Device::Kobuki, b"second");
        });
        assert!(
            !texts.iter().any(|(k, _)| *k == EventKind::Warning),
            "{texts:?}"
        );
        let files = capture_files(&dir.0);
        assert_eq!(files.len(), 2, "{files:?}");
        let summary = |f: &Path| -> Vec<(format::Device, RecordKind, String)> {
            records(f)
                .into_iter()
                .map(|r| (r.1, r.2, String::from_utf8_lossy(&r.3).into_owned()))
                .collect()
        };
        let (k, s) = (format::Device::Kobuki, format::Device::StarGazer);
        assert_eq!(
            summary(&files[0]),
            [
                (k, RecordKind::Opened, "/dev/kobuki".into()),
                (s, RecordKind::Opened, "/dev/stargazer".into()),
                (k, RecordKind::Rx, "first".into()),
            ]
        );
        // The StarGazer closed while off: only the Kobuki is open in the second file.
        assert_eq!(
            summary(&files[1]),
            [
                (k, RecordKind::Opened, "/dev/kobuki".into()),
                (k, RecordKind::Tx, "second".into()),
            ]
        );
    }

    /// Port events lost to a full channel are written back from what follows them: bytes of
    /// a port whose opening was lost come after an `opened` at their time; a reconnection
    /// whose closing was lost gets its `closed` first. The file decodes with every port's
    /// bytes after its opening.
    #[test]
    fn lost_port_events_are_written_back_from_what_follows_them() {
        let dir = Dir::new("lost");
        let t = Duration::from_millis;
        let texts = capture(setup(&dir.0, 1 << 20, 8), |tap, _| {
            // The Kobuki's opening was dropped: its bytes come first.
            tap.rx(t(1), Device::Kobuki, b"abc");
            tap.opened(t(2), Device::StarGazer);
            tap.rx(t(3), Device::StarGazer, b"~^I~");
            // The StarGazer was lost and reopened; its closing was dropped.
            tap.opened(t(4), Device::StarGazer);
            tap.tx(t(5), Device::Kobuki, b"def");
        });
        let files = capture_files(&dir.0);
        assert_eq!(files.len(), 1, "{files:?}");
        let (k, s) = (format::Device::Kobuki, format::Device::StarGazer);
        let got: Vec<(u128, format::Device, RecordKind, String)> = records(&files[0])
            .into_iter()
            .map(|r| {
                let text = String::from_utf8_lossy(&r.3).into_owned();
                (r.0.as_millis(), r.1, r.2, text)
            })
            .collect();
        assert_eq!(
            got,
            [
                (1, k, RecordKind::Opened, "/dev/kobuki".into()),
                (1, k, RecordKind::Rx, "abc".into()),
                (2, s, RecordKind::Opened, "/dev/stargazer".into()),
                (3, s, RecordKind::Rx, "~^I~".into()),
                (4, s, RecordKind::Closed, LOST_CLOSE.into()),
                (4, s, RecordKind::Opened, "/dev/stargazer".into()),
                (5, k, RecordKind::Tx, "def".into()),
            ]
        );
        assert!(
            texts
                .iter()
                .any(|(_, m)| m.contains("(2 port events inferred")),
            "{texts:?}"
        );
    }

    #[test]
    fn capture_files_sort_by_time_then_sequence() {
        let dir = Dir::new("sort");
        std::fs::create_dir_all(&dir.0).unwrap();
        for n in [
            "20250101T000000Z-10.apcap",
            "20250101T000000Z-9.apcap",
            "20240101T000000Z-11.apcap",
            "notes.txt",
            "odd-x.apcap",
        ] {
            std::fs::write(dir.0.join(n), b"").unwrap();
        }
        let names: Vec<_> = capture_files(&dir.0)
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(
            names,
            [
                "20240101T000000Z-11.apcap",
                "20250101T000000Z-9.apcap",
                "20250101T000000Z-10.apcap"
            ]
        );
    }
}
