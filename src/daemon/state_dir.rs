//! The state directory (`state.dir`, systemd's `StateDirectory=`):
//!
//! ```text
//! model.json                       the last good model: loaded at start (→ Ready)
//! models/<stamp>.json              every model learned, with its learn report
//! models/<stamp>.learn.json        the learner's summary (what `apprentice learn` prints)
//! models/<stamp>.not-reproduced.json  a learned model that failed its check (kept for study)
//! demos/<stamp>.csv                finished demonstrations
//! demos/<stamp>.csv.partial        the one being recorded (flushed ≥ 1/s)
//! demos/<stamp>.recovered.csv      a .partial found at start (a crash mid-teach), torn line cut
//! captures/<stamp>.apcap           serial captures, both devices (`[capture] enabled`)
//! ```

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StateDir {
    root: PathBuf,
}

impl StateDir {
    pub fn new(root: impl Into<PathBuf>) -> Self {
        Self { root: root.into() }
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    pub fn model(&self) -> PathBuf {
        self.root.join("model.json")
    }

    pub fn models(&self) -> PathBuf {
        self.root.join("models")
    }

    pub fn demos(&self) -> PathBuf {
        self.root.join("demos")
    }

    pub fn captures(&self) -> PathBuf {
        self.root.join("captures")
    }

    /// Creates the directories; the error names the one that failed.
    pub fn create(&self) -> Result<(), String> {
        for d in [self.root.clone(), self.models(), self.demos()] {
            std::fs::create_dir_all(&d)
                .map_err(|e| format!("cannot create the state directory {}: {e}", d.display()))?;
        }
        // Writable? A read-only state directory would only show when the first demonstration
        // is lost; say so at start instead.
        let probe = self
            .root
            .join(format!(".write-test.{}", std::process::id()));
        std::fs::write(&probe, b"")
            .and_then(|()| std::fs::remove_file(&probe))
            .map_err(|e| {
                format!(
                    "the state directory {} is not writable: {e}",
                    self.root.display()
                )
            })
    }

    /// Removes temporary files an interrupted atomic write left (`.model.json.tmp<pid>`): the
    /// target itself is always whole. Returns what was removed.
    pub fn remove_stale_temporaries(&self) -> Vec<PathBuf> {
        let mut removed = Vec::new();
        for dir in [self.root.clone(), self.models()] {
            let Ok(entries) = std::fs::read_dir(&dir) else {
                continue;
            };
            for e in entries.flatten() {
                let name = e.file_name();
                let name = name.to_string_lossy();
                if name.starts_with('.')
                    && name.contains(".json.tmp")
                    && std::fs::remove_file(e.path()).is_ok()
                {
                    removed.push(e.path());
                }
            }
        }
        removed
    }
}

/// A file-name stamp: UTC date and time of the wall clock plus a sequence number, so two in one
/// second still differ: `20250314T092653Z-1`.
pub fn stamp() -> String {
    static SEQ: AtomicU32 = AtomicU32::new(0);
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let n = SEQ.fetch_add(1, Ordering::Relaxed);
    format!("{}-{n}", utc(secs))
}

/// `YYYYMMDDTHHMMSSZ` for seconds since the Unix epoch (proleptic Gregorian calendar).
pub fn utc(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    // Days since 1970-01-01 → civil date (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}{month:02}{day:02}T{:02}{:02}{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_stamps() {
        assert_eq!(utc(0), "19700101T000000Z");
        assert_eq!(utc(951_782_400), "20000229T000000Z");
        assert_eq!(utc(1_710_408_413), "20240314T092653Z");
        let (a, b) = (stamp(), stamp());
        assert_ne!(a, b);
    }

    #[test]
    fn stale_temporaries_are_removed_and_models_kept() {
        let dir = std::env::temp_dir().join(format!("apprentice-state-{}", std::process::id()));
        let s = StateDir::new(&dir);
        s.create().unwrap();
        std::fs::write(s.model(), "{}").unwrap();
        std::fs::write(dir.join(".model.json.tmp4242"), "{\"half").unwrap();
        let removed = s.remove_stale_temporaries();
        assert_eq!(removed.len(), 1);
        assert!(s.model().exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
