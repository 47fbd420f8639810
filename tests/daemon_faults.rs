//! Safety and faults, end to end over pseudo-terminals: every hazard of DESIGN.md halts the
//! robot with its reason and only an operator action leaves Halted; line noise is counted and
//! skipped without halting; an unplugged port halts, reconnects and re-baselines odometry.

mod daemon_common;

use apprentice::diag::{HaltReason, Mode, Request};
use daemon_common::*;

fn reset(rig: &mut Rig) -> apprentice::diag::Response {
    rig.ctl(Request::Reset)
}

#[test]
fn cliff_and_wheel_drop_halt_and_need_a_reset_once_the_cause_is_gone() {
    let mut rig = Rig::start("cliff");
    rig.run("cliff left on\nwait-until halted cliff timeout 1s\nexpect stopped");
    let r = reset(&mut rig);
    assert!(
        r.error.is_some() && r.message.contains("cliff"),
        "refused while it persists: {r:?}"
    );
    rig.run("cliff left off\nwait 1s");
    rig.person.catch_up();
    assert_eq!(
        rig.person.status.mode,
        Mode::Halted,
        "a cleared cause does not leave Halted"
    );
    assert_eq!(reset(&mut rig).error, None);
    rig.run("wait-until mode idle timeout 1s");

    rig.run("wheel-drop right on\nwait-until halted wheel_drop timeout 1s");
    let r = reset(&mut rig);
    assert!(r.error.is_some(), "{r:?}");
    rig.run("wheel-drop right off\nwait 200ms");
    assert_eq!(reset(&mut rig).error, None);
    rig.run("wait-until mode idle timeout 1s");
}

#[test]
fn a_stalled_kobuki_stream_halts_within_its_timeout() {
    let mut rig = Rig::start("stall");
    let caps = rig.truth().t;
    rig.run("fault kobuki stall 300ms\nwait 400ms");
    rig.person.catch_up();
    assert_eq!(rig.person.status.mode, Mode::Halted);
    assert_eq!(
        rig.person.status.halt_reason,
        Some(HaltReason::KobukiStreamLost)
    );
    // Stream back: still Halted until the operator resets.
    rig.run("wait 1s");
    rig.person.catch_up();
    assert_eq!(rig.person.status.mode, Mode::Halted);
    assert_eq!(reset(&mut rig).error, None);
    rig.run("wait-until mode idle timeout 1s");
    // A 60 ms gap (three lost frames) is not a loss.
    rig.run("fault kobuki stall 60ms\nwait 500ms\nexpect mode idle");
    let _ = caps;
}

#[test]
fn garbage_and_bit_flips_are_counted_and_skipped_without_halting() {
    let mut rig = Rig::start("noise");
    rig.person.catch_up();
    let before = rig.person.status.serial.kobuki;
    rig.run(
        "fault kobuki garbage 200\nwait 100ms\nfault kobuki bitflip 2\nwait 200ms\n\
         fault stargazer garbage 50\nwait 300ms\nfault kobuki garbage 64 any\nwait 500ms",
    );
    rig.run("wait 500ms\nexpect mode idle");
    rig.person.catch_up();
    let after = rig.person.status.serial.kobuki;
    assert!(
        after.skipped_bytes >= before.skipped_bytes + 200,
        "{before:?} → {after:?}"
    );
    assert!(
        after.bad_checksum > before.bad_checksum,
        "{before:?} → {after:?}"
    );
    assert!(
        after.frames > before.frames + 50,
        "the stream went on: {after:?}"
    );
    assert!(rig.person.status.serial.stargazer.skipped_bytes >= 50);
    assert!(
        !rig.person.modes.contains(&Mode::Halted),
        "{:?}",
        rig.person.modes
    );
}

#[test]
fn an_unplugged_kobuki_halts_reconnects_and_rebaselines_odometry() {
    let mut rig = Rig::start("unplug");
    // Drive a little so odometry has a history.
    rig.run("teleop 0.2 0 for 1s\nwait 500ms");
    rig.run("fault kobuki unplug\nwait 300ms\nwait-until halted serial_loss timeout 1s");
    assert!(
        rig.person
            .saw_event(apprentice::diag::EventKind::Halt, "Kobuki serial port lost")
    );
    let r = reset(&mut rig);
    assert!(r.error.is_some(), "refused while the port is gone: {r:?}");
    // Back with a power-cycled base: encoders and gyro restart from zero.
    rig.run("wait 500ms\nfault kobuki replug power-cycle\nwait 1500ms");
    rig.person.catch_up();
    let k = rig.person.status.serial.kobuki;
    assert!(k.connected && k.reconnects >= 1, "{k:?}");
    assert_eq!(
        rig.person.status.mode,
        Mode::Halted,
        "reconnecting does not leave Halted"
    );
    assert_eq!(reset(&mut rig).error, None);
    // Odometry was re-baselined: the pose did not jump with the restarted encoders, and it
    // still follows the robot.
    rig.run("wait-until mode idle timeout 1s\nteleop 0.2 0 for 1s\nwait 500ms");
    rig.person.catch_up();
    let (st, truth) = (rig.person.status, rig.truth());
    let err = ((st.pose.x - truth.pose.x).powi(2) + (st.pose.y - truth.pose.y).powi(2)).sqrt();
    assert!(err < 0.15, "pose {:?} vs truth {:?}", st.pose, truth.pose);
    assert!(
        !rig.person.events_text_contains("jump"),
        "{}",
        rig.events_text()
    );
}

#[test]
fn an_unplugged_stargazer_halts_and_comes_back() {
    let mut rig = Rig::start("sgunplug");
    rig.run("fault stargazer unplug for 1s\nwait-until halted serial_loss timeout 1s");
    assert!(rig.person.saw_event(
        apprentice::diag::EventKind::Halt,
        "StarGazer serial port lost"
    ));
    rig.run("wait 2s\nwait-until localised timeout 10s");
    assert_eq!(reset(&mut rig).error, None);
    rig.run("wait-until mode idle timeout 1s");
}

#[test]
fn losing_the_landmarks_while_teaching_halts_after_the_configured_time() {
    let mut rig = Rig::with(
        "deadzone",
        RigOptions {
            tweak: Box::new(|c| c.localization.lost_timeout_s = 1.5),
            ..RigOptions::default()
        },
    );
    rig.run("ctl teach\nwait-until mode teaching timeout 1s");
    let hide: String = (100..116)
        .map(|id| format!("landmark {id} off\n"))
        .collect();
    rig.run(&hide);
    let t0 = rig.truth().t;
    rig.run("wait-until halted localisation_lost timeout 5s");
    let waited = rig.truth().t - t0;
    assert!(
        waited >= std::time::Duration::from_millis(1400)
            && waited <= std::time::Duration::from_millis(2200),
        "halted {waited:?} after the last fix (configured 1.5 s)"
    );
    // The recording was closed, not learned. The recorder closes it on its own thread (an
    // fsync and a rename) after the halt: wait for it to say so.
    rig.run("wait-until event demonstration saved timeout 3s");
    let demos: Vec<_> = std::fs::read_dir(rig.state.path().join("demos"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert!(demos.iter().all(|d| d.ends_with(".csv")), "{demos:?}");
    let show: String = (100..116).map(|id| format!("landmark {id} on\n")).collect();
    rig.run(&format!("{show}wait-until localised timeout 10s"));
    assert_eq!(reset(&mut rig).error, None);
    rig.run("wait-until mode idle timeout 1s");
}
