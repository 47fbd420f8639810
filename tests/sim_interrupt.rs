//! Ctrl-C on `apprentice sim`: the phase running ends, the daemon and the simulated devices
//! stop, what was produced is written (the summary names the interruption), nothing of the
//! run is left in the temporary directory or in shared memory, and the exit status is the
//! shell's for SIGINT (130).

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_apprentice");

struct OutDir(PathBuf);

impl Drop for OutDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Names in `dir` that start with `prefix`.
fn entries_starting_with(dir: &str, prefix: &str) -> Vec<String> {
    std::fs::read_dir(dir)
        .map(|d| {
            d.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with(prefix))
                .collect()
        })
        .unwrap_or_default()
}

#[test]
fn sigint_stops_the_sim_in_order_and_exits_130() {
    let out =
        OutDir(std::env::temp_dir().join(format!("apprentice-sim-int-{}", std::process::id())));
    // Real time, so that teaching is still going on when the signal comes.
    let mut child = Command::new(BIN)
        .args(["sim", "--realtime", "--out"])
        .arg(&out.0)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = mpsc::channel::<String>();
    let reader = std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    // Wait for teaching to start, then a little into it.
    let mut lines = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(60);
    while !lines.iter().any(|l: &String| l.contains("[1/4]")) {
        let left = deadline.saturating_duration_since(Instant::now());
        match rx.recv_timeout(left) {
            Ok(l) => lines.push(l),
            Err(_) => {
                let _ = child.kill();
                panic!("teaching never started:\n{}", lines.join("\n"));
            }
        }
    }
    std::thread::sleep(Duration::from_secs(2));
    // SAFETY: signalling our own child, whose pid we hold and have not reaped.
    assert_eq!(unsafe { libc::kill(pid as libc::pid_t, libc::SIGINT) }, 0);

    let stopped = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if stopped.elapsed() > Duration::from_secs(30) {
            let _ = child.kill();
            panic!("the sim did not stop within 30 s of SIGINT");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    reader.join().unwrap();
    lines.extend(rx.try_iter());
    let stderr = lines.join("\n");
    assert_eq!(status.code(), Some(130), "stderr:\n{stderr}");
    assert!(stderr.contains("stopped by SIGINT"), "{stderr}");

    // What was produced is written, and the summary says why it ended.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.0.join("summary.json")).unwrap())
            .unwrap();
    let error = summary["error"].as_str().unwrap_or("");
    assert!(error.contains("interrupted by SIGINT"), "{summary}");
    assert!(out.0.join("kobuki.apcap").is_file());

    // Nothing of the run is left behind: its state directory, its simulated devices' files,
    // its iceoryx2 domain in shared memory.
    let tmp = std::env::temp_dir();
    let tmp = tmp.to_string_lossy();
    for prefix in [
        format!("apprentice-sim-state-{pid}-"),
        format!("hw-mocks-{pid}-"),
    ] {
        let left = entries_starting_with(&tmp, &prefix);
        assert!(left.is_empty(), "left in {tmp}: {left:?}");
    }
    let left = entries_starting_with("/dev/shm", &format!("ap_sim_{pid}_"));
    assert!(left.is_empty(), "left in /dev/shm: {left:?}");
}
