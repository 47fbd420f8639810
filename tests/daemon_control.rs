//! The control service of the running daemon (real iceoryx2, real mode machine): every request
//! gets an answer; a bad one is refused with a code and a message naming the problem, and
//! changes nothing.

mod daemon_common;

use std::time::Duration;

use apprentice::diag::{Cell, ErrorCode, Mode, Request, Response};
use daemon_common::*;

fn raw(
    rig: &Rig,
    fill: impl FnOnce(&mut apprentice::diag::payload::ControlRequestPayload),
) -> Response {
    rig.person
        .control
        .request_with(fill, Duration::from_secs(10))
        .unwrap()
}

fn refused(r: &Response, code: ErrorCode, words: &str) {
    assert_eq!(r.error, Some(code), "{r:?}");
    assert!(r.message.contains(words), "{r:?} should say {words:?}");
}

#[test]
fn malformed_and_out_of_place_requests_are_refused_with_their_reason() {
    let mut rig = Rig::start("control");
    // Malformed on the wire.
    refused(
        &raw(&rig, |p| p.kind = 77),
        ErrorCode::BadRequest,
        "unknown request kind code 77",
    );
    refused(
        &rig.ctl(Request::Block(Cell::new(10, 3))),
        ErrorCode::CellOutOfGrid,
        "(10,3)",
    );
    refused(
        &rig.ctl(Request::Unblock(Cell::new(0, 99))),
        ErrorCode::CellOutOfGrid,
        "outside",
    );
    refused(
        &rig.ctl(Request::LoadModel(String::new())),
        ErrorCode::PathEmpty,
        "empty",
    );
    refused(
        &rig.ctl(Request::LoadModel("model.json".into())),
        ErrorCode::BadRequest,
        "not absolute",
    );
    // Valid, but not now.
    refused(&rig.ctl(Request::Auto), ErrorCode::WrongMode, "no model");
    refused(&rig.ctl(Request::Reset), ErrorCode::WrongMode, "not halted");
    refused(
        &rig.ctl(Request::Stop),
        ErrorCode::WrongMode,
        "nothing to stop",
    );
    refused(
        &rig.ctl(Request::Unblock(Cell::new(2, 2))),
        ErrorCode::WrongMode,
        "not blocked",
    );
    assert_eq!(rig.ctl(Request::Block(Cell::new(2, 2))).error, None);
    refused(
        &rig.ctl(Request::Block(Cell::new(2, 2))),
        ErrorCode::WrongMode,
        "already blocked",
    );
    // Model files that cannot be used are refused by name; nothing changes.
    let missing = rig.state.path().join("nope.json");
    let r = rig.ctl(Request::LoadModel(missing.display().to_string()));
    refused(&r, ErrorCode::Failed, "nope.json");
    let garbage = rig.state.path().join("garbage.json");
    std::fs::write(&garbage, "{\"grid\": [1, 2").unwrap();
    let r = rig.ctl(Request::LoadModel(garbage.display().to_string()));
    refused(&r, ErrorCode::Failed, "garbage.json");
    // Nothing of that changed the daemon.
    let st = rig.status();
    assert_eq!(st.mode, Mode::Idle);
    assert!(!st.model.loaded);
    assert!(
        !rig.state.path().join("model.json").exists(),
        "no model was kept"
    );
    // A status request is answered with the mode.
    let r = rig.ctl(Request::Status);
    assert_eq!(r.error, None);
    assert!(r.message.contains("idle"), "{r:?}");
    // Bad teleop (not finite) is dropped by the daemon, which goes on.
    rig.person
        .teleop
        .send_raw(apprentice::diag::payload::TeleopPayload {
            v: f32::NAN,
            omega: 0.0,
            seq: 1,
        })
        .unwrap();
    rig.run("wait 200ms\nexpect stopped\nexpect mode idle");
}

#[test]
fn load_teach_and_halt_requests_follow_the_modes() {
    let mut rig = Rig::start("ctlmodes");
    rig.teach_l_route();
    let good = rig.state.path().join("good.json");
    std::fs::copy(rig.state.path().join("model.json"), &good).unwrap();
    // A model for another room is refused and the current one stays.
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&good).unwrap()).unwrap();
    json["grid"]["nx"] = serde_json::json!(12);
    let other = rig.state.path().join("other-room.json");
    std::fs::write(&other, serde_json::to_string(&json).unwrap()).unwrap();
    let r = rig.ctl(Request::LoadModel(other.display().to_string()));
    refused(&r, ErrorCode::Failed, "other-room.json");
    assert!(rig.status().model.loaded);
    // Teaching and driving refuse a load; halt works anywhere; reset leaves Halted.
    assert_eq!(rig.ctl(Request::Teach).error, None);
    refused(
        &rig.ctl(Request::Teach),
        ErrorCode::WrongMode,
        "already teaching",
    );
    refused(
        &rig.ctl(Request::LoadModel(good.display().to_string())),
        ErrorCode::WrongMode,
        "",
    );
    assert_eq!(rig.ctl(Request::Halt).error, None);
    rig.run("wait-until mode halted timeout 1s");
    refused(&rig.ctl(Request::Auto), ErrorCode::WrongMode, "halted");
    assert_eq!(rig.ctl(Request::Reset).error, None);
    rig.run("wait-until mode ready timeout 1s");
    // A good file loads (answered once it has loaded) and is kept for the next start.
    let r = rig.ctl(Request::LoadModel(good.display().to_string()));
    assert_eq!(r.error, None, "{r:?}");
    assert!(r.message.contains("loaded"), "{r:?}");
    rig.run("wait-until mode ready timeout 1s");
}
