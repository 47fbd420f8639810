//! Unplug and replug on the same path: the host's reads fail (EIO/EOF), the path disappears, a
//! new pseudo-terminal appears behind the same path, and frames flow again. Also: the ports
//! open like real serial devices (serialport's exclusive open, raw mode).

mod common;

use apprentice_protocol::capture::{Decoded, Reader, Replayer};
use apprentice_protocol::kobuki::FeedbackDecoder;
use common::*;
use hw_mocks::{
    DeviceId, EventKind, Fault, KobukiConfig, Operator, Pose, Scenario, Simulation, Step,
};
use std::io::Read;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Relays teleop like [`TestOperator`] and answers `path-missing <device>`.
struct PathOperator {
    inner: TestOperator,
    kobuki: PathBuf,
    stargazer: PathBuf,
}

impl Operator for PathOperator {
    fn teleop(&mut self, v: f64, omega: f64) -> Result<(), String> {
        self.inner.teleop(v, omega)
    }
    fn control(&mut self, command: &str) -> Result<(), String> {
        self.inner.control(command)
    }
    fn condition(&mut self, condition: &str) -> Result<bool, String> {
        match condition {
            "path-missing kobuki" => Ok(std::fs::symlink_metadata(&self.kobuki).is_err()),
            "path-missing stargazer" => Ok(std::fs::symlink_metadata(&self.stargazer).is_err()),
            other => self.inner.condition(other),
        }
    }
}

#[test]
fn unplug_and_replug_on_the_same_path() {
    let grid = arena();
    let dir = temp_dir("unplug");
    let sim = Simulation::builder(grid)
        .lockstep(patient())
        .start_pose(Pose::new(1.0, 1.0, 0.0))
        .stargazer(landmarks(&grid))
        .capture_dir(dir.path())
        .paused()
        .start()
        .unwrap();
    let mut op = PathOperator {
        inner: TestOperator::new(),
        kobuki: sim.kobuki_path().to_path_buf(),
        stargazer: sim.stargazer_path().to_path_buf(),
    };
    let host = attach(&sim, teleop_policy(op.inner.teleop.clone()), None);
    let scenario = Scenario::parse(
        "at 1s fault kobuki unplug for 1s
         at 1s fault stargazer unplug
         at 1.5s expect path-missing kobuki
         expect path-missing stargazer
         at 2.5s fault stargazer replug power-cycle
         at 2.6s expect not-missing
         at 4s",
    );
    // `not-missing` is not a condition this host knows: the runner must name it and its line.
    let err = sim.run_scenario(&scenario.unwrap(), &mut op).unwrap_err();
    assert_eq!(err.line, 6, "{err}");
    assert!(err.message.contains("not-missing"), "{err}");
    let rest = Scenario::parse("at 4s").unwrap();
    sim.run_scenario(&rest, &mut op).unwrap();
    let log = host.stop();
    let report = sim.shutdown().unwrap();

    // The host saw both ports go and come back.
    let lost: Vec<_> = log
        .port_events
        .iter()
        .filter(|e| e.what.starts_with("lost"))
        .collect();
    let back: Vec<_> = log
        .port_events
        .iter()
        .filter(|e| e.what == "reopened")
        .collect();
    assert_eq!(lost.len(), 2, "{:?}", log.port_events);
    assert_eq!(back.len(), 2, "{:?}", log.port_events);
    let k_back = back.iter().find(|e| e.device == "kobuki").unwrap();
    assert!(k_back.t >= Duration::from_secs(2), "{:?}", k_back);
    // Frames before and after the gap.
    let times: Vec<Duration> = log.feedback.iter().map(|(t, _)| *t).collect();
    assert!(times.iter().any(|&t| t < Duration::from_secs(1)));
    assert!(
        times
            .iter()
            .filter(|&&t| t > Duration::from_millis(2100))
            .count()
            > 50
    );
    assert!(
        !times
            .iter()
            .any(|&t| t > Duration::from_millis(1000) && t < Duration::from_secs(2)),
        "nothing while unplugged"
    );
    // A new pseudo-terminal behind the same path (the kernel may reuse the number).
    let ttys: Vec<_> = report
        .events
        .iter()
        .filter_map(|e| match &e.kind {
            EventKind::Plugged {
                device: DeviceId::Kobuki,
                tty,
            } => Some(tty.clone()),
            _ => None,
        })
        .collect();
    assert_eq!(ttys.len(), 2);
    assert_eq!(report.kobuki.faults.unplugs, 1);
    assert_eq!(report.kobuki.faults.replugs, 1);
    // The power-cycled StarGazer calculates again after the replug.
    assert!(
        log.replies
            .iter()
            .any(|(t, _)| *t > Duration::from_millis(2600)),
        "results after the StarGazer came back"
    );
    // The capture marks each plug and unplug, so a replay restarts its decoders there.
    let mut rep = Replayer::new();
    let mut opened_closed = 0;
    for path in &report.captures {
        let mut r = Reader::new(std::fs::File::open(path).unwrap()).unwrap();
        while let Some(rec) = r.next_record().unwrap() {
            opened_closed += rep
                .replay(rec)
                .filter(|d| matches!(d, Decoded::Opened | Decoded::Closed))
                .count();
        }
    }
    // Kobuki: opened, closed, opened, closed (shutdown); StarGazer the same.
    assert_eq!(opened_closed, 8);
    let (k, _) = rep.kobuki_stats();
    assert_eq!((k.bad_checksum, k.malformed), (0, 0));
}

#[test]
fn a_plain_reader_sees_eio_or_eof_and_the_path_reopens() {
    let sim = Simulation::builder(arena()).start().unwrap();
    let path = sim.kobuki_path().to_path_buf();
    let mut port = std::fs::File::open(&path).unwrap();
    let reader = std::thread::spawn(move || {
        let mut buf = [0u8; 256];
        let mut dec = FeedbackDecoder::new();
        let mut frames = 0;
        loop {
            match port.read(&mut buf) {
                Ok(0) => return (frames, "eof".to_string()),
                Ok(n) => frames += dec.feed(&buf[..n]).count(),
                Err(e) => return (frames, e.to_string()),
            }
        }
    });
    std::thread::sleep(Duration::from_millis(100));
    sim.handle()
        .fault(DeviceId::Kobuki, Fault::Unplug { duration: None })
        .unwrap();
    let (frames, end) = reader.join().unwrap();
    assert!(frames > 0);
    assert!(end == "eof" || end.contains("Input/output error"), "{end}");
    let t0 = Instant::now();
    while std::fs::symlink_metadata(&path).is_ok() {
        assert!(t0.elapsed() < Duration::from_secs(5), "path still there");
        std::thread::sleep(Duration::from_millis(1));
    }
    sim.handle()
        .fault(DeviceId::Kobuki, Fault::Replug { power_cycle: false })
        .unwrap();
    while std::fs::symlink_metadata(&path).is_err() {
        assert!(t0.elapsed() < Duration::from_secs(5), "path not back");
        std::thread::sleep(Duration::from_millis(1));
    }
    let mut port = std::fs::File::open(&path).unwrap();
    let mut buf = [0u8; 256];
    let mut dec = FeedbackDecoder::new();
    let mut frames = 0;
    while frames < 3 {
        let n = port.read(&mut buf).unwrap();
        frames += dec.feed(&buf[..n]).count();
    }
    sim.shutdown().unwrap();
}

#[test]
fn ports_open_exclusively_with_serialport_and_power_cycle_restarts_the_encoders() {
    let sim = Simulation::builder(arena())
        .lockstep(patient())
        .kobuki(KobukiConfig {
            encoder_start: (0, 0),
            ..KobukiConfig::default()
        })
        .paused()
        .start()
        .unwrap();
    let path = sim.kobuki_path().to_string_lossy().to_string();
    let first = serialport::new(&path, 115_200).open_native().unwrap();
    let second = serialport::new(&path, 115_200).open_native();
    assert!(
        second.is_err(),
        "serialport's exclusive open refuses a second opener"
    );
    drop(first);
    drop(serialport::new(&path, 115_200).open_native().unwrap());

    let mut op = TestOperator::new();
    let host = attach(&sim, teleop_policy(op.teleop.clone()), None);
    let sc = Scenario::new()
        .teleop(0.3, 0.0, 2.0)
        .step(Step::Fault {
            device: DeviceId::Kobuki,
            fault: Fault::Unplug { duration: None },
        })
        .wait(0.5)
        .step(Step::Fault {
            device: DeviceId::Kobuki,
            fault: Fault::Replug { power_cycle: true },
        })
        .wait(1.0);
    sim.run_scenario(&sc, &mut op).unwrap();
    let log = host.stop();
    sim.shutdown().unwrap();
    let reopened = log
        .port_events
        .iter()
        .find(|e| e.what == "reopened")
        .unwrap()
        .t;
    let before = log
        .feedback
        .iter()
        .rfind(|(t, _)| *t < reopened)
        .unwrap()
        .1
        .basic
        .unwrap();
    assert!(before.left_encoder > 3_000, "{before:?}");
    let after = log.feedback.iter().find(|(t, _)| *t >= reopened).unwrap().1;
    let b = after.basic.unwrap();
    assert!(b.left_encoder < 100 && b.timestamp_ms < 200, "{b:?}");
}
