//! The base's sensors as the host sees them: bumpers on obstacle cells (the side by the contact
//! angle, wheels stopped), button presses as edges, the mode-switch input, cliff and wheel drop,
//! and the answers to Request Extra, Get Controller Gain and sounds.

mod common;

use apprentice_protocol::kobuki::{
    BaseControl, Bumper, Buttons, Command, Feedback, FeedbackDecoder, RequestExtra, SoundSequence,
};
use common::*;
use hw_mocks::{Cell, EventKind, KobukiConfig, Pose, Scenario, Simulation, Sound};
use std::io::{Read, Write};
use std::time::Duration;

fn bits(log: &HostLog, f: impl Fn(&Feedback) -> u8) -> Vec<(Duration, u8)> {
    log.feedback.iter().map(|(t, fb)| (*t, f(fb))).collect()
}

#[test]
fn driving_into_an_obstacle_cell_presses_the_bumper_and_stops_the_wheels() {
    let sim = Simulation::builder(arena())
        .lockstep(patient())
        .start_pose(Pose::new(1.0, 1.25, 0.0))
        .obstacle(Cell::new(4, 2)) // x 2.0–2.5, y 1.0–1.5
        .paused()
        .start()
        .unwrap();
    let mut op = TestOperator::new();
    let host = attach(&sim, teleop_policy(op.teleop.clone()), None);
    let sc = Scenario::parse(
        "teleop 0.2 0 for 7s      # into the cell's west face
         expect bumper
         expect stopped
         teleop -0.1 0 for 1s     # back off
         wait 0.5s
         obstacle 2 4             # a cell appearing to the front-left (x 1–1.5, y 2–2.5)
         place 0.7 1.85 0
         teleop 0.2 0 for 3s",
    )
    .unwrap();
    sim.run_scenario(&sc, &mut op).unwrap();
    let truth = sim.truth().snapshot();
    let log = host.stop();
    let report = sim.shutdown().unwrap();

    let bumper = bits(&log, |fb| fb.basic.unwrap().bumper.0);
    let first = bumper.iter().position(|(_, b)| *b != 0).unwrap();
    assert_eq!(
        bumper[first].1,
        Bumper::CENTRE,
        "head-on: the centre bumper"
    );
    // The body stops at the contact: radius 0.177 before the cell's face at x = 2.0.
    let bumps: Vec<_> = report
        .events
        .iter()
        .filter_map(|e| match e.kind {
            EventKind::Bumped { bits, cell } => Some((e.t, bits, cell)),
            _ => None,
        })
        .collect();
    assert_eq!(bumps.len(), 2, "{bumps:?}");
    assert_eq!(bumps[0].2, Some(Cell::new(4, 2)));
    // While pushing, the encoders stand still: the wheels are stopped.
    let enc: Vec<u16> = log
        .feedback
        .iter()
        .filter(|(t, _)| *t > bumps[0].0 && *t < bumps[0].0 + Duration::from_secs(1))
        .map(|(_, fb)| fb.basic.unwrap().left_encoder)
        .collect();
    assert!(
        enc.len() > 40 && enc.windows(2).all(|w| w[0] == w[1]),
        "{enc:?}"
    );
    // Backing off released it.
    assert!(
        report.events.iter().any(|e| e.kind == EventKind::Released),
        "released"
    );
    // The second approach touches the new cell's south face off to the left: left bumper.
    assert_eq!(bumps[1].1, Bumper::LEFT, "{bumps:?}");
    assert_eq!(bumps[1].2, Some(Cell::new(2, 4)));
    assert_eq!(truth.bumper, Bumper::LEFT);
}

#[test]
fn buttons_inputs_cliff_and_wheel_drop_reach_the_host() {
    let sim = Simulation::builder(arena())
        .lockstep(patient())
        .kobuki(KobukiConfig::default())
        .paused()
        .start()
        .unwrap();
    let mut op = TestOperator::new();
    let host = attach(&sim, stop_policy(), None);
    let sc = Scenario::parse(
        "at 1s press B0
         at 1.02s press B1       # queued: after B0 is released
         at 2s press B2
         at 2.5s switch 0 on
         at 3s switch 0 off
         at 3.2s cliff left on
         wheel-drop both on
         at 3.5s cliff left off
         wheel-drop right off
         at 4s",
    )
    .unwrap();
    sim.run_scenario(&sc, &mut op).unwrap();
    let log = host.stop();
    sim.shutdown().unwrap();

    let buttons = bits(&log, |fb| fb.basic.unwrap().buttons.0);
    let mut edges = Vec::new();
    let mut prev = Buttons(0);
    for (t, b) in &buttons {
        let now = Buttons(*b);
        let pressed = now.pressed_since(prev);
        if pressed.any() {
            edges.push((*t, pressed.0));
        }
        prev = now;
    }
    let at = |ms: u64| Duration::from_millis(ms);
    assert_eq!(
        edges,
        [
            (at(1000), Buttons::B0),
            (at(1140), Buttons::B1), // 100 ms held, 40 ms released
            (at(2000), Buttons::B2)
        ]
    );
    let held = buttons.iter().filter(|(_, b)| *b == Buttons::B0).count();
    assert_eq!(held, 5, "a press holds its bit for 100 ms");

    let switch = bits(&log, |fb| fb.gp_input.unwrap().digital as u8);
    let on: Vec<_> = switch
        .iter()
        .filter(|(_, b)| *b == 1)
        .map(|(t, _)| *t)
        .collect();
    assert_eq!(on.first(), Some(&at(2500)));
    assert_eq!(on.last(), Some(&at(2980)));
    let cliff = bits(&log, |fb| fb.basic.unwrap().cliff.0);
    assert!(cliff.iter().any(|(t, b)| *t == at(3200) && *b == 0x04));
    assert!(
        cliff
            .iter()
            .all(|(t, b)| *b == 0 || (*t >= at(3200) && *t < at(3500)))
    );
    let drop = bits(&log, |fb| fb.basic.unwrap().wheel_drop.0);
    assert!(drop.iter().any(|(t, b)| *t == at(3300) && *b == 0x03));
    assert!(drop.iter().any(|(t, b)| *t == at(3600) && *b == 0x02));
    // The cliff ADC drops where the sensor sees the void.
    let adc = log
        .feedback
        .iter()
        .find(|(t, _)| *t == at(3300))
        .unwrap()
        .1
        .cliff
        .unwrap();
    assert!(adc.left < 500 && adc.right > 1000, "{adc:?}");
}

#[test]
fn request_extra_controller_gain_and_sounds_are_answered() {
    let sim = Simulation::builder(arena())
        .lockstep(patient())
        .paused()
        .start()
        .unwrap();
    let path = sim.kobuki_path().to_string_lossy().to_string();
    // Nobody reads the StarGazer here: the lockstep waits for that reader three times before it
    // stops waiting, so allow for it.
    let mut port = serialport::new(&path, 115_200)
        .timeout(Duration::from_secs(5))
        .open_native()
        .unwrap();
    sim.resume();
    let mut dec = FeedbackDecoder::new();
    let mut buf = [0u8; 512];
    let mut frames: Vec<Feedback> = Vec::new();
    while frames.len() < 30 {
        let n = port.read(&mut buf).unwrap();
        for fb in dec.feed(&buf[..n]).collect::<Vec<_>>() {
            let mut cmds = vec![Command::BaseControl(BaseControl::STOP)];
            if frames.len() == 10 {
                cmds.push(Command::RequestExtra(RequestExtra::ALL));
                cmds.push(Command::GetControllerGain);
                cmds.push(Command::SoundSequence(SoundSequence::CleaningEnd));
            }
            let frame = Command::frame_of(&cmds).unwrap();
            port.write_all(frame.as_bytes()).unwrap();
            frames.push(fb);
        }
        // Garbage from the host is counted, never fatal.
        if frames.len() == 20 {
            port.write_all(&[0xAA, 0x55, 0x09, 0x01, 0xFF, 0x13, 0x37])
                .unwrap();
        }
    }
    let truth = sim.truth().snapshot();
    drop(port);
    let report = sim.shutdown().unwrap();
    let with_versions: Vec<&Feedback> = frames
        .iter()
        .filter(|f| f.firmware_version.is_some())
        .collect();
    assert_eq!(with_versions.len(), 1, "answered once");
    let fb = with_versions[0];
    assert_eq!(
        fb.hardware_version,
        Some(KobukiConfig::default().hardware_version)
    );
    assert!(fb.udid.is_some() && fb.controller_info.is_some());
    assert!(fb.basic.is_some(), "in the next stream frame");
    assert_eq!(frames.iter().position(|f| f.udid.is_some()), Some(11));
    assert_eq!(truth.sounds, 1);
    assert!(matches!(
        truth.last_sound,
        Some((_, Sound::Sequence(SoundSequence::CleaningEnd)))
    ));
    assert_eq!(report.kobuki.base.extra_requests, 1);
    let h = report.kobuki.host;
    assert!(h.skipped_bytes + h.bad_checksum + h.malformed > 0, "{h:?}");
}
