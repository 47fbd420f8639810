//! The operator's inputs end to end: the mode switch on a Kobuki digital input, B2 then B0 to
//! leave Halted, the teleop deadman, and a failed learning run that keeps the previous model.

mod daemon_common;

use apprentice::diag::{EventKind, LearnStage, Mode, Request};
use daemon_common::*;

#[test]
fn the_mode_switch_starts_and_ends_teaching() {
    let mut rig = Rig::with(
        "switch",
        RigOptions {
            tweak: Box::new(|c| c.buttons.mode_switch_input = Some(2)),
            ..RigOptions::default()
        },
    );
    rig.run("switch 2 on\nwait-until mode teaching timeout 1s\nteleop 0.25 0 for 6s\nwait 500ms");
    rig.run("switch 2 off\nwait-until mode learning timeout 1s");
    // Learned or refused, it ends; either way the switch did its job.
    rig.run("wait-until mode-not learning timeout 60s");
    let st = rig.status();
    assert!(matches!(st.mode, Mode::Ready | Mode::Idle), "{st:?}");
    // Another input does nothing.
    rig.run("switch 1 on\nwait 500ms");
    assert!(matches!(rig.status().mode, Mode::Ready | Mode::Idle));
}

#[test]
fn b2_halts_and_b2_then_b0_resets() {
    let mut rig = Rig::start("buttons");
    rig.run("press B2\nwait-until halted button timeout 1s");
    // B2 acknowledged its own halt: B0 resets. After `ctl halt`, B0 alone does not.
    rig.run("press B0\nwait-until mode idle timeout 1s");
    assert_eq!(rig.ctl(Request::Halt).error, None);
    rig.run("wait-until halted operator timeout 1s\npress B0\nwait 500ms\nexpect mode halted");
    rig.run("press B2\nwait 200ms\npress B0\nwait-until mode idle timeout 1s");
}

#[test]
fn teleop_stops_by_itself_without_commands() {
    let mut rig = Rig::start("deadman");
    rig.person.teleop.send(0.2, 0.0).unwrap();
    // No more commands: the deadman (0.5 s) stops the robot, with its deceleration.
    rig.run("wait 300ms");
    rig.run("wait 2s\nexpect stopped");
    let moved = rig.truth().travelled_m;
    assert!(moved > 0.02, "the command was obeyed first: {moved}");
    assert!(moved < 0.3, "then it stopped: {moved}");
}

#[test]
fn a_failed_learning_run_keeps_the_previous_model_and_says_why() {
    let mut rig = Rig::start("relearn");
    rig.teach_l_route();
    assert!(
        rig.person.progress.contains(&LearnStage::Succeeded),
        "{:?}",
        rig.person.progress
    );
    let model = rig.state.path().join("model.json");
    let before = std::fs::read(&model).unwrap();
    let sounds = rig.truth().sounds;
    // A demonstration of a few centimetres.
    rig.run("ctl teach\nwait-until mode teaching timeout 1s\nwait 500ms\nctl stop\nwait-until mode ready timeout 10s");
    assert!(
        rig.person.learn_failed.is_some() || rig.person.saw_event(EventKind::Learn, "failed"),
        "{}",
        rig.events_text()
    );
    assert!(
        rig.person
            .saw_event(EventKind::Learn, "previous model stays"),
        "{}",
        rig.events_text()
    );
    assert_eq!(
        std::fs::read(&model).unwrap(),
        before,
        "model.json untouched"
    );
    let st = rig.status();
    assert!(st.model.loaded && st.model.reproduced, "{st:?}");
    assert!(rig.truth().sounds > sounds, "the error sound");
    assert!(rig.person.progress.contains(&LearnStage::Failed));
}

#[test]
fn a_model_that_cannot_be_saved_fails_the_learn_and_its_report_names_no_model() {
    let mut rig = Rig::start("nosave");
    // model.json cannot be replaced: a directory stands in its place.
    let model = rig.state.path().join("model.json");
    std::fs::create_dir(&model).unwrap();
    let (x1, y1) = centre(4, 1);
    let (x2, y2) = centre(4, 4);
    rig.run(&format!(
        "press B0\nwait-until mode teaching timeout 5s\nwait 500ms\n\
         drive-to {x1} {y1} speed 0.25 tolerance 0.05\n\
         drive-to {x2} {y2} speed 0.25 tolerance 0.05\n\
         wait 500ms\npress B0\nwait-until mode learning timeout 5s\n\
         wait-until mode idle timeout 120s"
    ));
    assert!(
        rig.person.progress.contains(&LearnStage::Failed),
        "{:?}\n{}",
        rig.person.progress,
        rig.events_text()
    );
    assert!(
        rig.person
            .saw_event(EventKind::Learn, "previous model stays"),
        "{}",
        rig.events_text()
    );
    assert!(!rig.status().model.loaded);
    // The learn report is there, says the route was learned, and names no model file.
    let models = rig.state.path().join("models");
    let reports: Vec<_> = std::fs::read_dir(&models)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.to_string_lossy().ends_with(".learn.json"))
        .collect();
    assert_eq!(reports.len(), 1, "{reports:?}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&reports[0]).unwrap()).unwrap();
    assert_eq!(report["reproduced"], true, "{report}");
    assert!(report["model"].is_null(), "{report}");
}
