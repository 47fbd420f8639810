//! The diagnostics and control services over real iceoryx2 shared memory, each test in its
//! own domain (unique prefix and root) so they run in parallel.

mod diag_common;

use apprentice::diag::payload::{TeleopPayload, forge};
use apprentice::diag::{
    Cell, ClientNode, DaemonEndpoint, DiagError, EndpointSettings, ErrorCode, EventKind, GridSize,
    IpcSettings, Mode, Request, RequestKind,
};
use diag_common::{Answering, FakeDaemon, FakeOptions};
use iceoryx2_bb_container::vector::Vector;
use std::time::{Duration, Instant};

const T: Duration = Duration::from_secs(5);

fn daemon(tag: &str) -> FakeDaemon {
    FakeDaemon::start(IpcSettings::isolated(tag), FakeOptions::default())
}

fn client(d: &FakeDaemon) -> ClientNode {
    ClientNode::new(&d.settings, "test-client").unwrap()
}

#[test]
fn every_request_kind_round_trips_and_reaches_the_daemon_in_order() {
    let d = daemon("kinds");
    let node = client(&d);
    let ctl = node.control(T).unwrap();
    let model = std::env::temp_dir().join(format!("apprentice-model-{}.json", std::process::id()));
    std::fs::write(&model, "{}").unwrap();
    let model = model.to_str().unwrap().to_owned();
    let script = [
        (Request::Status, "mode idle"),
        (Request::Teach, "mode teaching"),
        (Request::Stop, "mode ready"),
        (Request::Auto, "mode driving"),
        (Request::Block(Cell::new(9, 9)), "blocked (9,9), re-planned"),
        (Request::Unblock(Cell::new(9, 9)), "unblocked (9,9)"),
        (Request::Halt, "halted"),
        (Request::Reset, "mode idle"),
        (Request::LoadModel(model.clone()), "loaded"),
        (Request::CaptureOn, "serial capture on"),
        (Request::CaptureOff, "serial capture off"),
    ];
    let mut kinds: Vec<RequestKind> = script.iter().map(|(r, _)| r.kind()).collect();
    kinds.sort_by_key(|k| k.code());
    assert_eq!(
        kinds,
        RequestKind::ALL,
        "the script covers every request kind"
    );
    for (request, expected) in &script {
        let response = ctl.request(request, T).unwrap();
        assert!(response.is_accepted(), "{request}: {response:?}");
        assert!(
            response.message.starts_with(expected),
            "{request}: {response:?}"
        );
    }
    let sent: Vec<Request> = script.iter().map(|(r, _)| r.clone()).collect();
    assert_eq!(d.log().requests, sent);
    std::fs::remove_file(&model).unwrap();

    // The daemon's decisions show in the status stream: the model load left it Ready.
    let mut watch = node.watch(T).unwrap();
    let start = Instant::now();
    loop {
        let s = watch.wait_status(T).unwrap();
        if s.mode == Mode::Ready && s.model.loaded {
            break;
        }
        assert!(
            start.elapsed() < T,
            "status never showed the loaded model: {s:?}"
        );
    }
}

#[test]
fn the_daemons_refusal_carries_its_code_and_message() {
    let d = daemon("refuse");
    let ctl = client(&d).control(T).unwrap();
    let r = ctl.request(&Request::Auto, T).unwrap();
    assert_eq!(r.error, Some(ErrorCode::WrongMode));
    assert_eq!(r.message, "not in mode idle");
    let r = ctl.request(&Request::Unblock(Cell::new(2, 2)), T).unwrap();
    assert_eq!(r.error, Some(ErrorCode::Failed));
    assert!(r.message.contains("(2,2) is not blocked"));
}

#[test]
fn bad_requests_are_refused_with_a_message_and_never_reach_the_daemon() {
    let d = daemon("bad");
    let ctl = client(&d).control(T).unwrap();

    // A cell outside the daemon's 10×10 grid (but inside the wire's range).
    let r = ctl.request(&Request::Block(Cell::new(12, 3)), T).unwrap();
    assert_eq!(r.error, Some(ErrorCode::CellOutOfGrid));
    assert!(
        r.message.contains("(12,3)") && r.message.contains("10x10"),
        "{}",
        r.message
    );

    let r = ctl.request_with(|p| p.kind = 77, T).unwrap();
    assert_eq!(r.error, Some(ErrorCode::BadRequest));
    assert!(r.message.contains("77"), "{}", r.message);

    let r = ctl
        .request_with(
            |p| {
                p.kind = RequestKind::LoadModel.code();
                p.path.extend_from_slice(b"/tmp/model\xc3(.json").unwrap();
            },
            T,
        )
        .unwrap();
    assert_eq!(r.error, Some(ErrorCode::PathNotUtf8));
    assert!(r.message.contains("offset 10"), "{}", r.message);

    // A path length field beyond the capacity, as a broken C client might write it.
    let r = ctl
        .request_with(
            |p| {
                p.kind = RequestKind::LoadModel.code();
                p.path.extend_from_slice(b"/tmp/m.json").unwrap();
                forge::path_len(p, 5000);
            },
            T,
        )
        .unwrap();
    assert_eq!(r.error, Some(ErrorCode::PathTooLong));
    assert!(r.message.contains("5000"), "{}", r.message);

    let r = ctl.request(&Request::LoadModel(String::new()), T).unwrap();
    assert_eq!(r.error, Some(ErrorCode::PathEmpty));
    let r = ctl
        .request(&Request::LoadModel("model.json".into()), T)
        .unwrap();
    assert_eq!(r.error, Some(ErrorCode::BadRequest));
    assert!(r.message.contains("not absolute"));

    // An overlong path is refused before anything is sent.
    let long = format!("/{}", "x".repeat(2000));
    match ctl.request(&Request::LoadModel(long), T) {
        Err(DiagError::Encode(m)) => assert!(m.contains("2001 bytes"), "{m}"),
        other => panic!("{other:?}"),
    }

    // The daemon saw none of them, counted them, and still answers.
    assert!(ctl.request(&Request::Status, T).unwrap().is_accepted());
    assert!(
        d.wait_for(T, |l| l.stats.rejected_requests == 6),
        "{:?}",
        d.log().stats
    );
    assert_eq!(d.log().requests, [Request::Status]);
}

#[test]
fn a_late_subscriber_gets_the_retained_status_plan_progress_and_events() {
    // The status is published exactly once, before any client exists.
    let options = FakeOptions {
        status_period: None,
        seq_base: 4242,
        ..FakeOptions::default()
    };
    let d = FakeDaemon::start(IpcSettings::isolated("late"), options);
    std::thread::sleep(Duration::from_millis(100));
    let mut w = client(&d).watch(T).unwrap();
    let s = w.wait_status(T).unwrap();
    assert_eq!(s.seq, 4242);
    assert_eq!(s.mode, Mode::Idle);

    // Each subscriber gets its history when the daemon's IPC loop next sees it connect.
    let plan = eventually(|| w.latest_plan().unwrap());
    assert_eq!(plan.revision, 1);
    assert_eq!(plan.destination, Some(Cell::new(1, 1)));
    assert_eq!(plan.grid, Some(GridSize::new(10, 10)));
    let progress = eventually(|| w.latest_progress().unwrap());
    assert_eq!(progress.iteration, 7);
    let events = eventually(|| Some(w.events().unwrap()).filter(|e| !e.is_empty()));
    assert!(
        events
            .iter()
            .any(|e| e.kind == EventKind::Info && e.text == "fake daemon up"),
        "{events:?}"
    );
}

/// Polls `f` until it yields something, failing the test after `T`.
fn eventually<V>(mut f: impl FnMut() -> Option<V>) -> V {
    let start = Instant::now();
    loop {
        if let Some(v) = f() {
            return v;
        }
        assert!(start.elapsed() < T, "nothing arrived within {T:?}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn plan_updates_follow_block_requests() {
    let d = daemon("plan");
    let node = client(&d);
    let ctl = node.control(T).unwrap();
    let mut w = node.watch(T).unwrap();
    ctl.request(&Request::Block(Cell::new(4, 5)), T).unwrap();
    let start = Instant::now();
    loop {
        if let Some(p) = w.latest_plan().unwrap()
            && p.blocked == [Cell::new(4, 5)]
        {
            assert_eq!(p.revision, 2);
            break;
        }
        assert!(start.elapsed() < T, "no plan with the blocked cell");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn teleop_commands_reach_the_daemon_and_non_finite_ones_are_dropped() {
    let d = daemon("teleop");
    let node = client(&d);
    let mut tx = node.teleop(T).unwrap();
    tx.send(0.1, 0.0).unwrap();
    tx.send(0.2, -0.4).unwrap();
    tx.send_raw(TeleopPayload {
        v: f32::NAN,
        omega: 0.0,
        seq: 99,
    })
    .unwrap();
    assert!(
        tx.send(f32::INFINITY, 0.0).is_err(),
        "the sender refuses non-finite values too"
    );
    assert!(d.wait_for(T, |l| l.stats.teleop_invalid == 1
        && l.stats.teleop_received == 2));
    // The daemon takes the newest; with both in one batch it may only keep the second.
    let last = *d.log().teleop.last().unwrap();
    assert_eq!((last.v, last.omega, last.seq), (0.2, -0.4, 2));
    tx.stop().unwrap();
    assert!(d.wait_for(T, |l| {
        l.teleop.last().is_some_and(|t| t.v == 0.0 && t.seq == 3)
    }));
}

#[test]
fn two_isolated_instances_run_side_by_side() {
    let a = FakeDaemon::start(
        IpcSettings::isolated("pa"),
        FakeOptions {
            seq_base: 1_000_000,
            ..FakeOptions::default()
        },
    );
    let b = FakeDaemon::start(
        IpcSettings::isolated("pb"),
        FakeOptions {
            seq_base: 2_000_000,
            ..FakeOptions::default()
        },
    );
    let (na, nb) = (client(&a), client(&b));
    assert!(
        na.control(T)
            .unwrap()
            .request(&Request::Teach, T)
            .unwrap()
            .is_accepted()
    );
    let mut wa = na.watch(T).unwrap();
    let mut wb = nb.watch(T).unwrap();
    let start = Instant::now();
    loop {
        let (sa, sb) = (wa.wait_status(T).unwrap(), wb.wait_status(T).unwrap());
        assert!((1_000_000..2_000_000).contains(&sa.seq), "{}", sa.seq);
        assert!(sb.seq >= 2_000_000, "{}", sb.seq);
        assert_eq!(sb.mode, Mode::Idle, "b never got a's request");
        if sa.mode == Mode::Teaching {
            break;
        }
        assert!(start.elapsed() < T);
    }
    assert_eq!(a.log().requests, [Request::Teach]);
    assert!(b.log().requests.is_empty());
}

#[test]
fn without_a_daemon_clients_fail_cleanly_after_their_wait() {
    let settings = IpcSettings::isolated("none");
    let node = ClientNode::new(&settings, "test-client").unwrap();
    let wait = Duration::from_millis(300);
    let start = Instant::now();
    match node.control(wait) {
        Err(e @ DiagError::NotRunning { .. }) => {
            assert!(e.is_unreachable());
            assert!(e.to_string().contains("prefix ap_none_"), "{e}");
        }
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("a control client without a daemon"),
    }
    let took = start.elapsed();
    assert!(took >= wait && took < Duration::from_secs(3), "{took:?}");
    assert!(matches!(
        node.watch(wait),
        Err(DiagError::NotRunning { .. })
    ));
    assert!(matches!(
        node.teleop(wait),
        Err(DiagError::NotRunning { .. })
    ));
    drop(node);
    diag_common::remove_domain_leftovers(&settings);
}

#[test]
fn a_hung_daemon_times_out_and_a_dropped_request_is_answered_internal() {
    let hung = FakeDaemon::start(
        IpcSettings::isolated("hung"),
        FakeOptions {
            answering: Answering::Never,
            ..FakeOptions::default()
        },
    );
    let ctl = client(&hung).control(T).unwrap();
    let start = Instant::now();
    let r = ctl.request(&Request::Teach, Duration::from_millis(200));
    assert!(matches!(r, Err(DiagError::NoAnswer { .. })), "{r:?}");
    assert!(start.elapsed() < Duration::from_secs(3));

    let dropper = FakeDaemon::start(
        IpcSettings::isolated("drop"),
        FakeOptions {
            answering: Answering::Drop,
            ..FakeOptions::default()
        },
    );
    let r = client(&dropper)
        .control(T)
        .unwrap()
        .request(&Request::Teach, T)
        .unwrap();
    assert_eq!(r.error, Some(ErrorCode::Internal));
    assert!(r.message.contains("teach"), "{}", r.message);
}

#[test]
fn a_second_daemon_in_the_same_domain_is_refused_by_name() {
    let d = daemon("twice");
    let mut s = EndpointSettings::new(d.settings.clone());
    s.attempts = 2;
    match DaemonEndpoint::create(&s) {
        Err(e) => assert!(e.to_string().contains("another apprentice daemon"), "{e}"),
        Ok(_) => panic!("two daemons in one domain"),
    }
    // The first one is unharmed.
    assert!(
        client(&d)
            .control(T)
            .unwrap()
            .request(&Request::Status, T)
            .unwrap()
            .is_accepted()
    );
}
