//! Each fault does exactly the damage asked for, as the project's decoders count it: the
//! capture (what the host received) is replayed through the daemon's decoders and compared with
//! the device's own counters, and with the same run without the fault (same seed).

mod common;

use apprentice_protocol::capture::{Decoded, Device, Reader, RecordKind, Replayer};
use apprentice_protocol::{kobuki, stargazer};
use common::*;
use hw_mocks::{DeviceId, Fault, Pose, Scenario, SimReport, Simulation, Step};
use std::fs::File;
use std::io::BufReader;
use std::path::Path;
use std::time::Duration;

struct Replayed {
    kobuki: kobuki::Stats,
    stargazer: stargazer::Stats,
    /// Times of the feedback frames and of the StarGazer sentences decoded.
    feedback_t: Vec<Duration>,
    sentence_t: Vec<Duration>,
    /// All rx bytes of each device, in order.
    kobuki_rx: Vec<u8>,
    stargazer_rx: Vec<u8>,
}

fn replay(report: &SimReport) -> Replayed {
    let mut rep = Replayer::new();
    let mut out = Replayed {
        kobuki: Default::default(),
        stargazer: Default::default(),
        feedback_t: Vec::new(),
        sentence_t: Vec::new(),
        kobuki_rx: Vec::new(),
        stargazer_rx: Vec::new(),
    };
    for path in &report.captures {
        let mut reader = Reader::new(BufReader::new(File::open(Path::new(path)).unwrap())).unwrap();
        while let Some(record) = reader.next_record().unwrap() {
            let t = record.t;
            match (record.device, record.kind) {
                (Device::Kobuki, RecordKind::Rx) => out.kobuki_rx.extend_from_slice(record.data),
                (Device::StarGazer, RecordKind::Rx) => {
                    out.stargazer_rx.extend_from_slice(record.data)
                }
                _ => {}
            }
            for d in rep.replay(record) {
                match d {
                    Decoded::Feedback(_) => out.feedback_t.push(t),
                    Decoded::Reply(_) => out.sentence_t.push(t),
                    _ => {}
                }
            }
        }
    }
    out.kobuki = rep.kobuki_stats().0;
    out.stargazer = rep.stargazer_stats().0;
    out
}

/// Runs 3 s with the robot still under a landmark, injecting `faults` at 1 s.
fn run(faults: &[(DeviceId, Fault)], tag: &str) -> (SimReport, Replayed) {
    let grid = arena();
    let dir = temp_dir(tag);
    let sim = Simulation::builder(grid)
        .lockstep(patient())
        .start_pose(Pose::new(1.1, 1.0, 0.2))
        .stargazer(landmarks(&grid))
        .capture_dir(dir.path())
        .seed(5)
        .paused()
        .start()
        .unwrap();
    let host = attach(&sim, stop_policy(), None);
    let mut sc = Scenario::new().at(1.0);
    for &(device, fault) in faults {
        sc = sc.step(Step::Fault { device, fault });
    }
    sim.run_scenario(&sc.at(3.0), &mut TestOperator::new())
        .unwrap();
    let _ = host.stop();
    let report = sim.shutdown().unwrap();
    let replayed = replay(&report);
    (report, replayed)
}

fn lost_frames(r: &SimReport, p: &Replayed) -> u64 {
    r.kobuki.base.frames - p.kobuki.frames
}

#[test]
fn baseline_has_no_damage() {
    let (r, p) = run(&[], "base");
    assert_eq!(lost_frames(&r, &p), 0);
    assert_eq!(
        p.kobuki.skipped_bytes + p.kobuki.bad_checksum + p.kobuki.malformed,
        0
    );
    assert_eq!(p.stargazer.skipped_bytes + p.stargazer.malformed, 0);
    assert!(r.stargazer.sensor.results >= 29, "{:?}", r.stargazer.sensor);
}

#[test]
fn garbage_inserts_exactly_the_bytes_asked_and_loses_nothing() {
    let (r, p) = run(
        &[
            (
                DeviceId::Kobuki,
                Fault::Garbage {
                    bytes: 37,
                    any: false,
                },
            ),
            (
                DeviceId::StarGazer,
                Fault::Garbage {
                    bytes: 23,
                    any: false,
                },
            ),
        ],
        "garbage",
    );
    assert_eq!(p.kobuki.skipped_bytes, 37);
    assert_eq!(lost_frames(&r, &p), 0);
    assert_eq!(p.stargazer.skipped_bytes, 23);
    assert_eq!(
        p.stargazer.frames,
        r.stargazer.sensor.results + r.stargazer.sensor.dead_zones
    );
    assert_eq!(r.kobuki.faults.garbage_bytes, 37);
    // Arbitrary bytes (false headers included) still cost no real frame.
    let (r, p) = run(
        &[(
            DeviceId::Kobuki,
            Fault::Garbage {
                bytes: 600,
                any: true,
            },
        )],
        "garbage-any",
    );
    assert_eq!(lost_frames(&r, &p), 0);
    assert_eq!(p.kobuki.skipped_bytes, 600);
}

#[test]
fn bit_flips_spoil_exactly_the_frames_asked() {
    let (r, p) = run(
        &[
            (DeviceId::Kobuki, Fault::BitFlip { frames: 5, bits: 1 }),
            (DeviceId::StarGazer, Fault::BitFlip { frames: 3, bits: 2 }),
        ],
        "flip",
    );
    assert_eq!(
        lost_frames(&r, &p),
        5,
        "a single flipped bit always fails the XOR checksum"
    );
    assert_eq!(r.kobuki.faults.flipped_units, 5);
    assert_eq!(r.kobuki.faults.flipped_bits, 5);
    // StarGazer sentences have no checksum: compare with the same run without the fault.
    let (r0, p0) = run(&[], "flip-base");
    assert_eq!(
        r0.stargazer.sensor, r.stargazer.sensor,
        "the fault changes only the bytes"
    );
    assert_eq!(p.stargazer_rx.len(), p0.stargazer_rx.len());
    let diff: Vec<usize> = (0..p.stargazer_rx.len())
        .filter(|&i| p.stargazer_rx[i] != p0.stargazer_rx[i])
        .collect();
    let bits: u32 = diff
        .iter()
        .map(|&i| (p.stargazer_rx[i] ^ p0.stargazer_rx[i]).count_ones())
        .sum();
    assert_eq!(bits, 6, "3 sentences × 2 bits");
    // ...in exactly three sentences (count the sentence starts before each differing byte).
    let sentence_of = |i: usize| p0.stargazer_rx[..=i].iter().filter(|&&b| b == b'~').count();
    let mut sentences: Vec<usize> = diff.iter().map(|&i| sentence_of(i)).collect();
    sentences.dedup();
    assert_eq!(sentences.len(), 3, "{diff:?}");
    // The Kobuki bytes differ in exactly 5 bits too.
    let kbits: u32 = (0..p.kobuki_rx.len())
        .map(|i| (p.kobuki_rx[i] ^ p0.kobuki_rx[i]).count_ones())
        .sum();
    assert_eq!(kbits, 5);
}

#[test]
fn dropped_bytes_are_exactly_the_bytes_asked() {
    let (r, p) = run(
        &[
            (
                DeviceId::Kobuki,
                Fault::Drop {
                    frames: 4,
                    bytes: 1,
                },
            ),
            (
                DeviceId::StarGazer,
                Fault::Drop {
                    frames: 2,
                    bytes: 3,
                },
            ),
        ],
        "drop",
    );
    let (_, p0) = run(&[], "drop-base");
    assert_eq!(lost_frames(&r, &p), 4);
    assert_eq!(p0.kobuki_rx.len() - p.kobuki_rx.len(), 4);
    assert_eq!(p0.stargazer_rx.len() - p.stargazer_rx.len(), 6);
    assert_eq!(r.stargazer.faults.dropped_units, 2);
    // Dropping more bytes than a frame has drops whole frames, and nothing else.
    let (r, p) = run(
        &[(
            DeviceId::Kobuki,
            Fault::Drop {
                frames: 3,
                bytes: 500,
            },
        )],
        "drop-whole",
    );
    assert_eq!(lost_frames(&r, &p), 3);
    assert_eq!(p.kobuki.skipped_bytes, 0);
}

#[test]
fn a_stall_silences_the_stream_for_its_duration_while_time_goes_on() {
    let (r, p) = run(
        &[
            (
                DeviceId::Kobuki,
                Fault::Stall {
                    duration: Duration::from_millis(500),
                },
            ),
            (
                DeviceId::StarGazer,
                Fault::Stall {
                    duration: Duration::from_secs(1),
                },
            ),
        ],
        "stall",
    );
    assert_eq!(lost_frames(&r, &p), 25, "0.5 s of 50 Hz frames");
    assert_eq!(r.kobuki.faults.stalled_units, 25);
    assert_eq!(r.stargazer.faults.stalled_units, 10, "1 s of 10 Hz results");
    let gap = p.feedback_t.windows(2).map(|w| w[1] - w[0]).max().unwrap();
    assert_eq!(
        gap,
        Duration::from_millis(520),
        "the host sees a 0.5 s hole in sim time"
    );
    let sg_gap = p.sentence_t.windows(2).map(|w| w[1] - w[0]).max().unwrap();
    assert_eq!(sg_gap, Duration::from_millis(1100));
    assert!(r.sim_time >= Duration::from_secs(3));
}

#[test]
fn a_wrong_baud_burst_turns_exactly_the_asked_frames_into_garbage() {
    let (r, p) = run(
        &[
            (
                DeviceId::Kobuki,
                Fault::WrongBaud {
                    baud: 57_600,
                    frames: 3,
                },
            ),
            (
                DeviceId::StarGazer,
                Fault::WrongBaud {
                    baud: 230_400,
                    frames: 2,
                },
            ),
        ],
        "baud",
    );
    assert_eq!(lost_frames(&r, &p), 3);
    assert_eq!(r.kobuki.faults.wrong_baud_units, 3);
    // A sender at half the rate produces about twice the bytes.
    let f = r.kobuki.faults;
    assert!(f.wrong_baud_bytes_out > f.wrong_baud_bytes_in, "{f:?}");
    assert!(p.kobuki.skipped_bytes > 0);
    let s = r.stargazer.sensor;
    assert_eq!(
        p.stargazer.frames + 2,
        s.results + s.dead_zones,
        "two sentences lost to garbage"
    );
}
