//! Scenarios: a scripted person steering by teleop through the host, conditions answered by
//! the truth and by the host, control commands, and errors that name the line; realtime mode.

mod common;

use common::*;
use hw_mocks::{Cell, Condition, EventKind, NoOperator, Pose, Scenario, Simulation, TimeMode};
use std::time::{Duration, Instant};

#[test]
fn a_person_drives_a_route_by_teleop_through_the_host() {
    let sim = Simulation::builder(arena())
        .lockstep(patient())
        .start_pose(Pose::new(0.75, 0.75, 0.0))
        .paused()
        .start()
        .unwrap();
    let mut op = TestOperator::new();
    let host = attach(&sim, teleop_policy(op.teleop.clone()), None);
    let text = "
        ctl teach
        drive-to 2.25 0.75
        expect near 2.25 0.75 0.08
        drive-to 2.25 2.75 speed 0.3
        wait-until cell 4 5 timeout 5s
        drive-to 4.75 2.75
        wait-until stopped timeout 3s
        wait-until always
        ctl stop
    ";
    let scenario = Scenario::parse(text).unwrap();
    let report = sim.run_scenario(&scenario, &mut op).unwrap();
    let truth = sim.truth().snapshot();
    let _ = host.stop();
    let sim_report = sim.shutdown().unwrap();
    assert!(
        truth.pose.distance_to(4.75, 2.75) < 0.08,
        "{:?}",
        truth.pose
    );
    assert_eq!(truth.cell, Some(Cell::new(9, 5)));
    assert_eq!(op.controls, ["teach", "stop"]);
    assert_eq!(report.log.len(), 9);
    assert_eq!(report.log[1].1, 3, "source lines are kept");
    let t = report.finished.as_secs_f64();
    assert!(
        t > 15.0 && t < 60.0,
        "the route took {t} s of simulated time"
    );
    // The steps are in the event log at the times they ran.
    let steps = sim_report
        .events
        .iter()
        .filter(|e| matches!(e.kind, EventKind::Step { .. }))
        .count();
    assert_eq!(steps, 9);
    // The track follows the route: it passes near the corners.
    for (x, y) in [(2.25, 0.75), (2.25, 2.75)] {
        assert!(
            sim_report
                .track
                .iter()
                .any(|p| p.pose.distance_to(x, y) < 0.1),
            "passes ({x}, {y})"
        );
    }
}

#[test]
fn failures_name_the_line_and_the_reason() {
    let sim = Simulation::builder(arena())
        .lockstep(patient())
        .paused()
        .start()
        .unwrap();
    let mut op = TestOperator::new();
    let host = attach(&sim, teleop_policy(op.teleop.clone()), None);
    let run = |text: &str, op: &mut TestOperator| {
        sim.run_scenario(&Scenario::parse(text).unwrap(), op)
            .unwrap_err()
    };
    let e = run("wait 1s\nwait-until never timeout 1s", &mut op);
    assert_eq!(e.line, 2);
    assert!(e.message.contains("still false after 1.0 s"), "{e}");
    let e = run("# x\n\nctl explode", &mut op);
    assert_eq!(e.line, 3);
    assert!(e.message.contains("refused: no such request"), "{e}");
    let e = run("expect mode Ready", &mut op);
    assert!(e.message.contains("unknown condition 'mode Ready'"), "{e}");
    let e = run("expect cell 11 7", &mut op);
    assert!(e.message.contains("expect cell 11 7: false"), "{e}");
    let e = run("obstacle 40 2", &mut op);
    assert!(e.message.contains("outside the 12x8 grid"), "{e}");
    let e = run("drive-to 5 3.5 timeout 1s", &mut op);
    assert!(e.message.contains("not there after 1.0 s"), "{e}");
    // A scenario that needs an operator says so.
    let e = sim
        .run_scenario(&Scenario::new().teleop(0.1, 0.0, 1.0), &mut NoOperator)
        .unwrap_err();
    assert!(e.message.contains("no operator"), "{e}");
    // Time kept going through all of it, and the world is held where the last one failed.
    let held = sim.truth().snapshot().t;
    std::thread::sleep(Duration::from_millis(50));
    assert_eq!(sim.truth().snapshot().t, held);
    sim.resume();
    let _ = host.stop();
    sim.shutdown().unwrap();
}

#[test]
fn a_scenario_file_error_names_the_file_and_line() {
    let dir = temp_dir("scenario-file");
    let path = dir.join("route.txt");
    std::fs::write(
        &path,
        "at 1s press B0\nteleop 0.2 0 for 3s\nfault kobuki melt\n",
    )
    .unwrap();
    let e = Scenario::from_file(&path).unwrap_err();
    assert_eq!(e.line, 3);
    assert!(e.to_string().contains("route.txt"), "{e}");
    assert!(e.to_string().contains("unknown fault 'melt'"), "{e}");
    let e = Scenario::from_file(&dir.join("missing.txt")).unwrap_err();
    assert!(e.to_string().contains("missing.txt"), "{e}");
}

#[test]
fn builder_and_text_build_the_same_scenario() {
    let built = Scenario::new()
        .at(2.0)
        .press(hw_mocks::Button::B0)
        .teleop(0.2, 0.1, 3.0)
        .wait_until(Condition::Host("mode Ready".into()), 60.0);
    let parsed = Scenario::parse(
        "at 2s\npress B0\nteleop 0.2 0.1 for 3s\nwait-until mode Ready timeout 60s",
    )
    .unwrap();
    let steps = |s: &Scenario| s.steps.iter().map(|l| l.step.clone()).collect::<Vec<_>>();
    assert_eq!(steps(&built), steps(&parsed));
}

#[test]
fn realtime_mode_runs_at_wall_speed() {
    let sim = Simulation::builder(arena())
        .mode(TimeMode::Realtime)
        .paused()
        .start()
        .unwrap();
    let host = attach(&sim, stop_policy(), None);
    let wall = Instant::now();
    std::thread::sleep(Duration::from_millis(1500));
    let t = sim.clock().now();
    let elapsed = wall.elapsed();
    let log = host.stop();
    let report = sim.shutdown().unwrap();
    let drift = (t.as_secs_f64() - elapsed.as_secs_f64()).abs();
    assert!(drift < 0.2, "sim {t:?} vs wall {elapsed:?}");
    // 50 Hz frames over the time that passed (a loaded machine may oversleep the 1.5 s),
    // give or take the start.
    let frames = log.feedback.len() as f64;
    let expected = 50.0 * elapsed.as_secs_f64();
    assert!(
        (frames - expected).abs() < 10.0,
        "{frames} frames in {elapsed:?} (expected {expected:.0})"
    );
    assert!(report.speedup() < 1.2);
}
