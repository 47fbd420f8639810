//! `[capture] enabled`: the daemon records both serial links itself. End to end over
//! pseudo-terminals, its capture is held against the one the simulated devices write of the
//! same bytes from their side of the link, and decoded with `apprentice decode`.

mod daemon_common;

use std::path::Path;
use std::process::Command;

use apprentice::capture::{Device, Reader, RecordKind};
use apprentice::daemon::capture::capture_files;
use daemon_common::*;

/// Per device: the bytes read from it, the bytes written to it, and the ports opened.
#[derive(Default, Debug)]
struct Streams {
    rx: Vec<u8>,
    tx: Vec<u8>,
    opened: Vec<String>,
}

/// Reads a capture into per-device streams, failing on any record that does not read.
fn streams(path: &Path, device: Device) -> Streams {
    let file = std::fs::File::open(path).unwrap();
    let mut r = Reader::new(std::io::BufReader::new(file)).unwrap();
    let mut s = Streams::default();
    while let Some(rec) = r
        .next_record()
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
    {
        if rec.device != device {
            continue;
        }
        match rec.kind {
            RecordKind::Rx => s.rx.extend_from_slice(rec.data),
            RecordKind::Tx => s.tx.extend_from_slice(rec.data),
            RecordKind::Opened => s.opened.push(String::from_utf8_lossy(rec.data).into()),
            _ => {}
        }
    }
    s
}

/// Where `needle` starts in `hay`, if it is there whole.
fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    if needle.is_empty() {
        return Some(0);
    }
    hay.windows(needle.len()).position(|w| w == needle)
}

#[test]
fn the_daemon_records_both_links_byte_for_byte() {
    let devices_side = TempDir::new("capture-devices");
    let dir = devices_side.path().to_path_buf();
    let mut rig = Rig::with(
        "capture",
        RigOptions {
            tweak: Box::new(|c| c.capture.enabled = true),
            sim: Box::new(move |b| b.capture_dir(dir)),
            ..RigOptions::default()
        },
    );
    let (kobuki_port, stargazer_port) = (
        rig.sim().kobuki_path().display().to_string(),
        rig.sim().stargazer_path().display().to_string(),
    );
    // Some driving, so the commands are not all zero.
    let (x, y) = centre(2, 1);
    rig.run(&format!(
        "press B0\n\
         wait-until mode teaching timeout 5s\n\
         drive-to {x} {y} speed 0.25 tolerance 0.05\n\
         wait 1s\n"
    ));
    let state = rig.state.path().to_path_buf();
    rig.stop();

    let files = capture_files(&state.join("captures"));
    assert_eq!(files.len(), 1, "one file below max_file_mb: {files:?}");
    for (device, port, theirs) in [
        (Device::Kobuki, &kobuki_port, "kobuki.apcap"),
        (Device::StarGazer, &stargazer_port, "stargazer.apcap"),
    ] {
        let ours = streams(&files[0], device);
        let sim = streams(&devices_side.path().join(theirs), device);
        assert_eq!(ours.opened, std::slice::from_ref(port), "{device:?}");
        // Everything the daemon read, in order, is a run of what the device sent (the device
        // may have sent some before the port was opened, and some after it was closed).
        assert!(
            ours.rx.len() > 1000,
            "{device:?}: {} bytes read",
            ours.rx.len()
        );
        let at = find(&sim.rx, &ours.rx[..64])
            .unwrap_or_else(|| panic!("{device:?}: the first bytes read were never sent"));
        assert_eq!(
            ours.rx,
            sim.rx[at..at + ours.rx.len().min(sim.rx.len() - at)],
            "{device:?}: the bytes read differ from those sent"
        );
        // Everything the device received, the daemon wrote, in order; the daemon's last
        // words (the final stop frame) may come after the device stopped reading.
        assert!(!ours.tx.is_empty(), "{device:?}: nothing written");
        assert!(
            ours.tx.starts_with(&sim.tx),
            "{device:?}: the bytes written differ from those received ({} against {})",
            ours.tx.len(),
            sim.tx.len()
        );
        assert!(ours.tx.len() - sim.tx.len() <= 64, "{device:?}");
    }

    // And `apprentice decode` reads the daemon's file: the base's feedback frames, and its
    // Base Control commands, not all of them zero.
    let out = Command::new(env!("CARGO_BIN_EXE_apprentice"))
        .args(["decode", "kobuki", "--direction", "both"])
        .arg(&files[0])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let summary = lines.last().unwrap();
    assert_eq!(summary["summary"], true);
    assert_eq!(summary["bad_checksum"], 0, "{summary}");
    let frames = summary["frames"].as_u64().unwrap();
    assert!(frames > 100, "{summary}");
    let moving = lines
        .iter()
        .filter(|l| l["dir"] == "tx" && l["command"] == "base_control")
        .filter(|l| l["speed"].as_i64().is_some_and(|v| v != 0))
        .count();
    assert!(moving > 10, "commands that move: {moving}\n{text:.2000}");
}

#[test]
fn capture_off_writes_no_capture() {
    let mut rig = Rig::start("capture-off");
    rig.run("wait 500ms");
    let state = rig.state.path().to_path_buf();
    rig.stop();
    assert!(capture_files(&state.join("captures")).is_empty());
}

/// `apprentice ctl capture on|off` against the real daemon (capture off in its configuration).
fn ctl_capture(rig: &Rig, state: &str) -> serde_json::Value {
    let mut c = Command::new(env!("CARGO_BIN_EXE_apprentice"));
    c.args(["ctl", "capture", state]);
    if let Some(p) = &rig.ipc.prefix {
        c.args(["--prefix", p]);
    }
    if let Some(r) = &rig.ipc.root {
        c.arg("--ipc-root").arg(r);
    }
    let out = c.output().unwrap();
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn ctl_capture_records_from_on_to_off() {
    let mut rig = Rig::start("capture-ctl");
    let captures = rig.state.path().join("captures");
    rig.run("wait 300ms");
    assert!(capture_files(&captures).is_empty(), "off by configuration");

    let j = ctl_capture(&rig, "on");
    assert_eq!(j["request"], "capture_on");
    assert_eq!(j["accepted"], true);
    assert!(
        j["message"].as_str().unwrap().contains("recording into"),
        "{j}"
    );
    rig.run("wait 1s");
    // The status shows it (what `apprentice diag` draws).
    let c = rig.status().serial.capture;
    assert!(c.recording && c.files == 1 && c.bytes > 2000, "{c:?}");
    assert_eq!(c.dropped, 0);
    let j = ctl_capture(&rig, "off");
    assert_eq!(j["request"], "capture_off");
    assert!(j["message"].as_str().unwrap().contains("closed"), "{j}");
    rig.run("wait 300ms");
    let c = rig.status().serial.capture;
    assert!(!c.recording && c.files == 1, "{c:?}");
    let files = capture_files(&captures);
    assert_eq!(files.len(), 1, "{files:?}");
    // The status counts every byte of the file.
    assert_eq!(std::fs::metadata(&files[0]).unwrap().len(), c.bytes);
    let size = std::fs::metadata(&files[0]).unwrap().len();
    // Off means off: the file is whole (it reads to its end) and no longer grows.
    rig.run("wait 1s");
    assert_eq!(std::fs::metadata(&files[0]).unwrap().len(), size);
    let ours = streams(&files[0], Device::Kobuki);
    // The ports were opened before the recording began: the file still names them.
    assert_eq!(ours.opened.len(), 1, "{ours:?}");
    // About a second of feedback at 50 Hz (each frame ~70 bytes) and its commands.
    assert!(ours.rx.len() > 2000, "{} bytes", ours.rx.len());
    assert!(!ours.tx.is_empty());

    // On again: a second file.
    ctl_capture(&rig, "on");
    rig.run("wait 500ms");
    rig.stop();
    assert_eq!(capture_files(&captures).len(), 2);
}
