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
         wait-until mode ready timeout 60s\nexpect cell 4 4\nexpect stopped",
    );
    assert!(rig.truth().sounds > sounds, "the goal chime");
    let plan = rig.person.plan.clone().unwrap();
    assert_eq!(cells(&plan.taught), TAUGHT);
    assert_eq!(plan.destination, Some(diag::Cell::new(4, 4)));

    // From another cell, by `ctl auto`: the plan joins the taught route and follows it.
    carry_to(&mut rig, 0, 2);
    rig.run("ctl auto\nwait-until mode driving timeout 5s");
    rig.person.refresh();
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
    rig.person.refresh();
    assert_eq!(rig.person.status.mode, Mode::Halted);
    let r = rig.ctl(Request::Reset);
    assert_eq!(r.error, None, "{r:?}");
    rig.run("wait-until mode ready timeout 2s");
    rig.stop();
}
