//! End to end over pseudo-terminals: the real daemon (in-process, simulated lockstep clock)
//! against hw-mocks' Kobuki and StarGazer, operated over the real iceoryx2 services.

mod daemon_common;

use daemon_common::*;

#[test]
fn teach_by_teleop_learn_and_drive_to_the_goal() {
    let mut rig = Rig::start("cycle");
    rig.teach_l_route();
    assert!(rig.state.path().join("model.json").exists());
    let st = rig.person.status;
    assert!(st.model.loaded && st.model.reproduced, "{st:?}");
}
