//! The demonstration recorder thread: teach-mode samples (sent by the control thread as `Copy`
//! values) streamed to `demos/<stamp>.csv.partial`, flushed and fsync'd at least every
//! `teaching.flush_interval_s` (of simulated or of real time, whichever comes first), so a
//! crash loses at most that much; on stop: fsync, rename to `.csv`, fsync the directory, and —
//! when the teaching ends in learning — the finished file handed to the learner.
//!
//! At start, [`recover`] finds a `.partial` a crash left behind, cuts a torn last line and
//! renames it `.recovered.csv`: every flushed sample survives.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender};
use std::time::{Duration, Instant};

use super::messages::{LearnerMsg, RecorderMsg, Sample, ToIpc, WorkerReply, text};
use super::state_dir::stamp;
use crate::control::mode::LearnFailure;
use crate::diag::EventKind;

/// The demonstration file's header (DESIGN.md: columns by name; `quality` is extra and ignored
/// by the learner).
pub const HEADER: &str = "t,x,y,theta,quality";

pub struct RecorderSetup {
    pub demos: PathBuf,
    pub flush_interval: Duration,
}

pub struct RecorderLinks {
    pub rx: Receiver<RecorderMsg>,
    pub learner: SyncSender<LearnerMsg>,
    pub control: SyncSender<WorkerReply>,
    pub ipc: SyncSender<ToIpc>,
}

struct Recording {
    partial: PathBuf,
    done: PathBuf,
    out: BufWriter<File>,
    rows: u64,
    /// Sample time and wall time of the last flush.
    flushed_t: f64,
    flushed_at: Instant,
    dirty: bool,
}

impl Recording {
    fn start(dir: &Path) -> std::io::Result<Self> {
        let name = stamp();
        let partial = dir.join(format!("{name}.csv.partial"));
        let done = dir.join(format!("{name}.csv"));
        let file = File::options()
            .write(true)
            .create_new(true)
            .open(&partial)?;
        let mut out = BufWriter::new(file);
        writeln!(out, "{HEADER}")?;
        let mut r = Self {
            partial,
            done,
            out,
            rows: 0,
            flushed_t: 0.0,
            flushed_at: Instant::now(),
            dirty: true,
        };
        r.sync()?;
        Ok(r)
    }

    fn write(&mut self, s: &Sample) -> std::io::Result<()> {
        writeln!(
            self.out,
            "{:.3},{:.4},{:.4},{:.4},{:.3}",
            s.t, s.x, s.y, s.theta, s.quality
        )?;
        self.rows += 1;
        self.dirty = true;
        Ok(())
    }

    /// Flushes the buffer and the file's data to disk.
    fn sync(&mut self) -> std::io::Result<()> {
        self.out.flush()?;
        self.out.get_ref().sync_data()?;
        self.flushed_at = Instant::now();
        self.dirty = false;
        Ok(())
    }

    fn due(&self, t: f64, interval: Duration) -> bool {
        self.dirty
            && (t - self.flushed_t >= interval.as_secs_f64()
                || self.flushed_at.elapsed() >= interval)
    }

    /// fsync, rename to `.csv`, fsync the directory.
    fn finish(mut self) -> std::io::Result<(PathBuf, u64)> {
        self.sync()?;
        self.out.get_ref().sync_all()?;
        drop(self.out);
        std::fs::rename(&self.partial, &self.done)?;
        if let Some(dir) = self.done.parent() {
            File::open(dir)?.sync_all()?;
        }
        Ok((self.done, self.rows))
    }
}

/// Runs the recorder until [`RecorderMsg::Shutdown`] (or the control thread hangs up); an open
/// recording is finished (kept as a `.csv`, not learned).
pub fn run(setup: RecorderSetup, links: RecorderLinks) {
    let mut rec: Option<Recording> = None;
    let mut failed = false;
    loop {
        let msg = match links.rx.recv_timeout(setup.flush_interval) {
            Ok(m) => Some(m),
            Err(RecvTimeoutError::Timeout) => None,
            Err(RecvTimeoutError::Disconnected) => Some(RecorderMsg::Shutdown),
        };
        match msg {
            None => {
                if let Some(r) = rec.as_mut()
                    && r.dirty
                    && let Err(e) = r.sync()
                {
                    text(
                        &links.ipc,
                        EventKind::Error,
                        format!("demonstration {}: {e}", r.partial.display()),
                    );
                }
            }
            Some(RecorderMsg::Start) => {
                if let Some(r) = rec.take() {
                    finish(r, false, &links);
                }
                failed = false;
                match Recording::start(&setup.demos) {
                    Ok(r) => {
                        text(
                            &links.ipc,
                            EventKind::Info,
                            format!("recording the demonstration to {}", r.partial.display()),
                        );
                        rec = Some(r);
                    }
                    Err(e) => {
                        failed = true;
                        text(
                            &links.ipc,
                            EventKind::Error,
                            format!(
                                "cannot record the demonstration in {}: {e}",
                                setup.demos.display()
                            ),
                        );
                    }
                }
            }
            Some(RecorderMsg::Sample(s)) => {
                if let Some(r) = rec.as_mut() {
                    let result = r.write(&s).and_then(|()| {
                        if r.due(s.t, setup.flush_interval) {
                            r.flushed_t = s.t;
                            r.sync()
                        } else {
                            Ok(())
                        }
                    });
                    if let Err(e) = result
                        && !failed
                    {
                        failed = true;
                        text(
                            &links.ipc,
                            EventKind::Error,
                            format!("demonstration {}: {e}", r.partial.display()),
                        );
                    }
                }
            }
            Some(RecorderMsg::Stop { learn }) => match rec.take() {
                Some(r) => finish(r, learn, &links),
                None => {
                    if learn {
                        let _ = links
                            .control
                            .send(WorkerReply::LearningFinished(Err(LearnFailure::Io)));
                    }
                }
            },
            Some(RecorderMsg::Shutdown) => {
                if let Some(r) = rec.take() {
                    finish(r, false, &links);
                }
                return;
            }
        }
    }
}

fn finish(r: Recording, learn: bool, links: &RecorderLinks) {
    let partial = r.partial.clone();
    match r.finish() {
        Ok((path, rows)) => {
            text(
                &links.ipc,
                EventKind::Info,
                format!("demonstration saved: {} ({rows} samples)", path.display()),
            );
            if learn
                && links
                    .learner
                    .send(LearnerMsg::Learn { demo: path })
                    .is_err()
            {
                let _ = links
                    .control
                    .send(WorkerReply::LearningFinished(Err(LearnFailure::Io)));
            }
        }
        Err(e) => {
            text(
                &links.ipc,
                EventKind::Error,
                format!(
                    "cannot finish the demonstration {}: {e} (the .partial keeps what was flushed)",
                    partial.display()
                ),
            );
            if learn {
                let _ = links
                    .control
                    .send(WorkerReply::LearningFinished(Err(LearnFailure::Io)));
            }
        }
    }
}

/// A `.partial` demonstration found at start.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Recovered {
    pub from: PathBuf,
    pub to: PathBuf,
    /// Data rows kept.
    pub rows: usize,
    /// Bytes of a torn last line that were cut.
    pub cut: usize,
}

/// Recovers every `*.csv.partial` in `dir`: a torn last line (no newline: the crash came mid
/// write) is cut, the file renamed `<stamp>.recovered.csv`. A file without a single complete
/// line is removed. Errors name the file.
pub fn recover(dir: &Path) -> Vec<Result<Recovered, String>> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut partials: Vec<PathBuf> = entries
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.to_string_lossy().ends_with(".csv.partial"))
        .collect();
    partials.sort();
    partials.into_iter().map(|p| recover_one(&p)).collect()
}

fn recover_one(path: &Path) -> Result<Recovered, String> {
    let fail = |e: std::io::Error| format!("recovering {}: {e}", path.display());
    let bytes = std::fs::read(path).map_err(fail)?;
    let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let cut = bytes.len() - keep;
    let name = path.to_string_lossy();
    let to = PathBuf::from(format!(
        "{}.recovered.csv",
        name.trim_end_matches(".csv.partial")
    ));
    if keep == 0 {
        std::fs::remove_file(path).map_err(fail)?;
        return Ok(Recovered {
            from: path.to_path_buf(),
            to,
            rows: 0,
            cut,
        });
    }
    let rows = bytes[..keep]
        .split(|&b| b == b'\n')
        .filter(|l| !l.is_empty())
        .count()
        .saturating_sub(1);
    let f = File::options().write(true).open(path).map_err(fail)?;
    f.set_len(keep as u64).map_err(fail)?;
    f.sync_all().map_err(fail)?;
    drop(f);
    std::fs::rename(path, &to).map_err(fail)?;
    if let Some(dir) = to.parent() {
        File::open(dir).and_then(|d| d.sync_all()).map_err(fail)?;
    }
    Ok(Recovered {
        from: path.to_path_buf(),
        to,
        rows,
        cut,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::mpsc::sync_channel;

    fn temp(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("apprentice-rec-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_torn_partial_is_cut_to_its_last_whole_line() {
        let d = temp("torn");
        std::fs::write(
            d.join("A.csv.partial"),
            "t,x,y,theta,quality\n0.000,1,2,0,1\n0.100,1.1,2,0,1\n0.2",
        )
        .unwrap();
        std::fs::write(d.join("B.csv.partial"), "t,x,y").unwrap();
        let r = recover(&d);
        assert_eq!(r.len(), 2);
        let a = r[0].as_ref().unwrap();
        assert_eq!((a.rows, a.cut), (2, 3));
        let text = std::fs::read_to_string(d.join("A.recovered.csv")).unwrap();
        assert!(text.ends_with("0.100,1.1,2,0,1\n"), "{text}");
        assert_eq!(r[1].as_ref().unwrap().rows, 0);
        assert!(!d.join("B.csv.partial").exists() && !d.join("B.recovered.csv").exists());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn records_flushes_and_hands_the_finished_file_to_the_learner() {
        let d = temp("run");
        let (tx, rx) = sync_channel(16);
        let (ltx, lrx) = sync_channel(4);
        let (ctx, _crx) = sync_channel(4);
        let (itx, _irx) = sync_channel(64);
        let setup = RecorderSetup {
            demos: d.clone(),
            flush_interval: Duration::from_millis(100),
        };
        let links = RecorderLinks {
            rx,
            learner: ltx,
            control: ctx,
            ipc: itx,
        };
        let h = std::thread::spawn(move || run(setup, links));
        tx.send(RecorderMsg::Start).unwrap();
        for i in 0..5 {
            tx.send(RecorderMsg::Sample(Sample {
                t: f64::from(i) * 0.1,
                x: 1.0,
                y: 2.0 + f64::from(i) * 0.01,
                theta: 0.0,
                quality: 1.0,
            }))
            .unwrap();
        }
        // The flush interval passes with no message: what was sent reaches the disk before
        // the stop. The flush is an fsync, which a loaded CI disk can hold for hundreds of
        // milliseconds, so the test waits for it (up to 10 s) rather than for a fixed time.
        let deadline = Instant::now() + Duration::from_secs(10);
        let mut lines = 0;
        while Instant::now() < deadline {
            let partial = std::fs::read_dir(&d)
                .unwrap()
                .flatten()
                .map(|e| e.path())
                .find(|p| p.to_string_lossy().ends_with(".partial"));
            lines = partial.map_or(0, |p| std::fs::read_to_string(p).unwrap().lines().count());
            if lines == 6 {
                break;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        assert_eq!(lines, 6, "the samples were not flushed before the stop");
        tx.send(RecorderMsg::Stop { learn: true }).unwrap();
        let LearnerMsg::Learn { demo } = lrx.recv_timeout(Duration::from_secs(5)).unwrap() else {
            panic!("not a learn request")
        };
        assert!(demo.to_string_lossy().ends_with(".csv"));
        let samples = crate::learn::demo::read_csv(&demo).unwrap();
        assert_eq!(samples.len(), 5);
        tx.send(RecorderMsg::Shutdown).unwrap();
        h.join().unwrap();
        std::fs::remove_dir_all(&d).unwrap();
    }
}
