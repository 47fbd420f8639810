//! The simulated base moves as the kinematics say: a square driven with Base Control commands
//! over the pseudo-terminal ends where the formula puts it, and the host's odometry from the
//! (wrapping) encoders and the gyro agrees.

mod common;

use apprentice_protocol::capture::{Decoded, Reader, Replayer};
use apprentice_protocol::kobuki::{BaseControl, GyroHeading, Odometry};
use common::*;
use hw_mocks::{KobukiConfig, Pose, Simulation, rotate, wrap_angle};
use std::time::Duration;

const TICK_S: f64 = 0.02;

/// The command for reply `i` of the square, and the number of replies in all.
fn square() -> (Vec<BaseControl>, Pose) {
    let mut cmds = vec![BaseControl::STOP; 20];
    let straight = BaseControl {
        speed: 200,
        radius: 0,
    };
    let turn = BaseControl {
        speed: 90,
        radius: 1,
    };
    // The kinematics: radius 0 drives straight at speed mm/s; radius 1 turns in place with
    // speed the wheel speed, ω = speed / 115 mm. Each move starts and ends at rest (the stops
    // are longer than the 0.2 s the ramps need), so the ramps cancel exactly.
    let mut pose = Pose::new(1.0, 1.0, 0.0);
    for _ in 0..4 {
        cmds.extend(std::iter::repeat_n(straight, 250));
        cmds.extend(std::iter::repeat_n(BaseControl::STOP, 25));
        cmds.extend(std::iter::repeat_n(turn, 100));
        cmds.extend(std::iter::repeat_n(BaseControl::STOP, 25));
        let d = 0.2 * 250.0 * TICK_S;
        let (dx, dy) = rotate(pose.theta, d, 0.0);
        pose = Pose::new(
            pose.x + dx,
            pose.y + dy,
            pose.theta + 90.0 / 115.0 * 100.0 * TICK_S,
        );
    }
    cmds.extend(std::iter::repeat_n(BaseControl::STOP, 50));
    (cmds, pose)
}

#[test]
fn square_ends_where_the_kinematics_say() {
    let (cmds, expected) = square();
    let n = cmds.len();
    let sim = Simulation::builder(arena())
        .lockstep(patient())
        .start_pose(Pose::new(1.0, 1.0, 0.0))
        .kobuki(KobukiConfig {
            // Near the top, so the left encoder wraps on the first side.
            encoder_start: (65_000, 300),
            ..KobukiConfig::default()
        })
        .paused()
        .start()
        .unwrap();
    let host = attach(
        &sim,
        Box::new(move |i, _| Some(cmds.get(i as usize).copied().unwrap_or(BaseControl::STOP))),
        None,
    );
    run_until(&sim, Duration::from_secs_f64((n + 20) as f64 * TICK_S));
    let truth = sim.truth().snapshot();
    let log = host.stop();
    let report = sim.shutdown().unwrap();

    let p = truth.pose;
    assert!(
        (truth.travelled_m - 4.0).abs() < 1e-6,
        "drove {} m",
        truth.travelled_m
    );
    assert!(
        (p.x - expected.x).abs() < 1e-6 && (p.y - expected.y).abs() < 1e-6,
        "end {p:?}, formula {expected:?}"
    );
    assert!(wrap_angle(p.theta - expected.theta).abs() < 1e-9);
    assert!(
        report.kobuki.base.command_timeouts == 0,
        "the host answered every frame"
    );

    // The host's odometry from the encoders (16-bit wrap) and the gyro heading.
    let mut odo = Odometry::new();
    let mut gyro = GyroHeading::new();
    let mut wrapped = false;
    let mut last_left = None;
    for (_, fb) in &log.feedback {
        let heading = fb.inertial.map(|i| gyro.update(i.angle));
        let b = fb.basic.unwrap();
        if let Some(l) = last_left {
            wrapped |= b.left_encoder < l && l - b.left_encoder > 30_000;
        }
        last_left = Some(b.left_encoder);
        odo.update(b.left_encoder, b.right_encoder, heading);
    }
    assert!(wrapped, "the left encoder wrapped through 65535");
    let o = odo.pose();
    let (ox, oy) = rotate(0.0, o.x, o.y);
    assert!(
        (1.0 + ox - p.x).abs() < 0.003 && (1.0 + oy - p.y).abs() < 0.003,
        "odometry {o:?} vs truth {p:?}"
    );
    assert!(wrap_angle(o.theta - p.theta).abs() < 0.2f64.to_radians());
    assert_eq!(
        log.kobuki_stats.bad_checksum + log.kobuki_stats.malformed,
        0
    );
}

#[test]
fn dead_time_delays_the_start_and_the_firmware_stops_a_second_after_the_last_command() {
    let dir = temp_dir("timeout");
    let sim = Simulation::builder(arena())
        .lockstep(patient())
        .start_pose(Pose::new(1.0, 2.0, 0.0))
        .capture_dir(dir.path())
        .paused()
        .start()
        .unwrap();
    // Drive for 50 replies, then go silent (the host keeps reading but stops answering).
    let host = attach(
        &sim,
        Box::new(|i, _| {
            (i < 50).then_some(BaseControl {
                speed: 300,
                radius: 0,
            })
        }),
        None,
    );
    run_until(&sim, Duration::from_secs(4));
    let _ = host.stop();
    let report = sim.shutdown().unwrap();
    assert_eq!(report.kobuki.base.command_timeouts, 1);
    assert_eq!(report.kobuki.base.base_controls, 50);
    // Judge by the capture's simulated-time stamps, whatever the host's scheduling was.
    let mut rep = Replayer::new();
    let mut frames: Vec<(Duration, u16)> = Vec::new();
    let mut commands: Vec<Duration> = Vec::new();
    let mut reader = Reader::new(std::fs::File::open(&report.captures[0]).unwrap()).unwrap();
    while let Some(rec) = reader.next_record().unwrap() {
        let t = rec.t;
        for d in rep.replay(rec) {
            match d {
                Decoded::Feedback(fb) => frames.push((t, fb.basic.unwrap().left_encoder)),
                Decoded::Command(_) => commands.push(t),
                _ => {}
            }
        }
    }
    assert_eq!(commands.len(), 50);
    let first_motion = frames.iter().find(|f| f.1 != frames[0].1).unwrap().0;
    let dead = first_motion - commands[0];
    // The first command takes effect 200 ms after it came; the frame after that shows motion.
    assert_eq!(
        dead,
        Duration::from_millis(220),
        "first motion {dead:?} after the first command"
    );
    let last = *commands.last().unwrap();
    let enc_at = |dt: f64| {
        frames
            .iter()
            .find(|f| f.0 >= last + Duration::from_secs_f64(dt))
            .unwrap()
            .1
    };
    // The wheels keep turning for the firmware's 1 s, then ramp down (0.3 m/s at 1 m/s²
    // takes 0.3 s) and stay still.
    assert_ne!(enc_at(0.96), enc_at(0.98), "still driving just before 1 s");
    assert_ne!(enc_at(1.2), enc_at(1.22), "ramping down");
    assert_eq!(enc_at(1.32), enc_at(2.5), "stopped once the ramp is done");
}
