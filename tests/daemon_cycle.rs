//! End to end over pseudo-terminals: the real daemon (in-process, simulated lockstep clock)
//! against hw-mocks' Kobuki and StarGazer, operated over the real iceoryx2 services — teleop,
//! control requests, status, plan and events — exactly as `apprentice teleop`/`ctl`/`diag` do.

mod daemon_common;

use apprentice::diag::{self, HaltReason, Mode, Request};
use daemon_common::*;

/// Carries the robot to the centre of `cell` facing +x and waits until the daemon knows.
fn carry_to(rig: &mut Rig, col: u32, row: u32) {
    let (x, y) = centre(col, row);
    rig.run(&format!(
        "place {x} {y} 0\nwait 1s\nwait-until daemon-cell {col},{row} timeout 20s\nwait 500ms"
    ));
}

fn cells(path: &[diag::Cell]) -> Vec<(u16, u16)> {
    path.iter().map(|c| (c.col, c.row)).collect()
}

/// The cells the robot's centre passed through since `since` (simulated time), in order.
fn visited_cells(rig: &Rig, since: std::time::Duration) -> Vec<(u16, u16)> {
    let mut out: Vec<(u16, u16)> = Vec::new();
    for p in rig.sim().truth().track().iter().filter(|p| p.t >= since) {
        if let Some(c) = grid().cell_of(p.pose.x, p.pose.y) {
            let c = (c.col as u16, c.row as u16);
            if out.last() != Some(&c) {
                out.push(c);
            }
        }
    }
    out
}

const TAUGHT: [(u16, u16); 7] = [(1, 1), (2, 1), (3, 1), (4, 1), (4, 2), (4, 3), (4, 4)];

#[test]
fn teach_by_teleop_learn_drive_from_anywhere_and_halt_when_unreachable() {
    let mut rig = Rig::start("cycle");
    rig.teach_l_route();
    // Learned in-process, written atomically, adopted.
    let model = rig.state.path().join("model.json");
    let m = apprentice::learn::model::Model::load(&model).unwrap();
    assert_eq!(m.demo_cells.len(), TAUGHT.len());
    let st = rig.person.status;
    assert!(st.model.loaded && st.model.reproduced, "{st:?}");
    assert!(
        rig.person
            .saw_event(diag::EventKind::Mode, "learning → ready")
    );
    assert_eq!(rig.truth().cell, Some(hw_mocks::Cell::new(4, 4)));

    // The taught route, from its start, by B1.
    carry_to(&mut rig, 1, 1);
    let sounds = rig.truth().sounds;
    rig.run(
        "press B1\nwait-until mode driving timeout 5s\n\
         wait-until mode ready timeout 60s\nexpect cell 4 4\nwait 1500ms\nexpect stopped",
    );
    assert!(rig.truth().sounds > sounds, "the goal chime");
    let plan = rig.person.plan.clone().unwrap();
    assert_eq!(cells(&plan.taught), TAUGHT);
    assert_eq!(plan.destination, Some(diag::Cell::new(4, 4)));

    // From another cell, by `ctl auto`: the plan joins the taught route and follows it.
    carry_to(&mut rig, 0, 2);
    rig.run("ctl auto\nwait-until mode driving timeout 5s");
    rig.person.catch_up();
    let path = cells(&rig.person.plan.clone().unwrap().path);
    assert_eq!(path.first(), Some(&(0, 2)), "{path:?}");
    assert!(
        path.windows(2)
            .all(|w| w[0].0.abs_diff(w[1].0) + w[0].1.abs_diff(w[1].1) == 1)
    );
    let joins = path.iter().position(|c| TAUGHT.contains(c)).unwrap();
    let j = TAUGHT.iter().position(|c| *c == path[joins]).unwrap();
    assert!(
        j < TAUGHT.len() - 1,
        "joins before the destination: {path:?}"
    );
    assert_eq!(
        path[joins..],
        TAUGHT[j..],
        "then follows the taught route: {path:?}"
    );
    rig.run("wait-until mode ready timeout 60s\nexpect cell 4 4");

    // The destination walled in: driving halts and says why.
    carry_to(&mut rig, 1, 1);
    rig.run("ctl block 4,3\nctl block 3,4\nctl block 5,4\nctl block 4,5\nctl auto\nwait-until halted destination_unreachable timeout 5s");
    assert_eq!(
        rig.person.status.halt_reason,
        Some(HaltReason::DestinationUnreachable)
    );
    assert!(rig.truth().velocity.0.abs() < 1e-3);
    // Leaving Halted needs the operator.
    rig.run("wait 2s\nexpect stopped");
    rig.person.catch_up();
    assert_eq!(rig.person.status.mode, Mode::Halted);
    let r = rig.ctl(Request::Reset);
    assert_eq!(r.error, None, "{r:?}");
    rig.run("wait-until mode ready timeout 2s");
    rig.stop();
}

#[test]
fn an_obstacle_on_the_route_is_bumped_backed_off_blocked_and_driven_around() {
    let caps = TempDir::new("bumpcap");
    let dir = caps.path().to_path_buf();
    let mut rig = Rig::with(
        "bump",
        RigOptions {
            sim: Box::new(move |b| b.capture_dir(dir)),
            ..RigOptions::default()
        },
    );
    rig.teach_l_route();
    carry_to(&mut rig, 1, 1);
    let t0 = rig.truth().t;
    // Something now stands on a taught cell.
    rig.run(
        "obstacle 3 1\nctl auto\nwait-until bumper timeout 30s\n\
         wait-until replans >= 1 timeout 10s\nwait-until mode ready timeout 60s\n\
         expect cell 4 4",
    );
    rig.person.catch_up();
    let plan = rig.person.plan.clone().unwrap();
    assert_eq!(cells(&plan.blocked), [(3, 1)], "the bumped cell is blocked");
    assert!(
        rig.person.saw_event(diag::EventKind::Bump, ""),
        "{}",
        rig.events_text()
    );
    let visited = visited_cells(&rig, t0);
    assert!(
        !visited.contains(&(3, 1)),
        "never drove into the blocked cell: {visited:?}"
    );
    rig.stop();
    // Within one frame: the frame that reports the bumper is answered by a stop (or a
    // reverse), never by a forward command.
    let ex = kobuki_exchanges(&caps.path().join("kobuki.apcap"));
    let first = ex
        .iter()
        .position(|e| e.bumper != 0)
        .expect("the bumper was reported");
    let answer = &ex[first].commands;
    assert!(!answer.is_empty(), "the bump frame was answered");
    assert!(answer.iter().all(|&(speed, _)| speed <= 0), "{answer:?}");
    // The forward command before it shows the robot was driving into it.
    assert!(
        ex[..first]
            .iter()
            .rev()
            .take(5)
            .any(|e| e.commands.iter().any(|c| c.0 > 0))
    );
}

#[test]
fn ctl_block_and_unblock_while_driving_replan_around_the_cell() {
    let mut rig = Rig::start("block");
    rig.teach_l_route();
    carry_to(&mut rig, 1, 1);
    let t0 = rig.truth().t;
    rig.run("ctl auto\nwait-until mode driving timeout 5s\nwait 1s\nctl block 4,2\nwait-until replans >= 1 timeout 10s");
    rig.person.catch_up();
    let plan = rig.person.plan.clone().unwrap();
    assert!(cells(&plan.blocked).contains(&(4, 2)));
    assert!(!cells(&plan.path).contains(&(4, 2)), "{:?}", plan.path);
    rig.run("wait-until mode ready timeout 60s\nexpect cell 4 4");
    let visited = visited_cells(&rig, t0);
    assert!(
        !visited.contains(&(4, 2)),
        "went around (4,2): {visited:?}\n{}",
        rig.events_text()
    );
    // Refusals are answered with their reason; unblock clears it.
    let r = rig.ctl(Request::Block(diag::Cell::new(4, 2)));
    assert!(
        r.error.is_some() && r.message.contains("already blocked"),
        "{r:?}"
    );
    let r = rig.ctl(Request::Unblock(diag::Cell::new(4, 2)));
    assert_eq!(r.error, None, "{r:?}");
    let r = rig.ctl(Request::Unblock(diag::Cell::new(4, 2)));
    assert!(
        r.error.is_some() && r.message.contains("not blocked"),
        "{r:?}"
    );
    rig.run("wait 200ms");
    rig.person.catch_up();
    assert!(rig.person.plan.clone().unwrap().blocked.is_empty());
    rig.stop();
}
