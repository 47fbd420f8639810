//! `apprentice ctl`, `diag` and `teleop` end to end: the real binary against a fake daemon
//! (a real `DaemonEndpoint` in this process) in an isolated domain.

mod diag_common;

use apprentice::diag::{IpcSettings, Mode, Request, Status};
use diag_common::{FakeDaemon, FakeOptions};
use std::io::{BufRead, BufReader, Write};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const T: Duration = Duration::from_secs(5);

fn apprentice(settings: &IpcSettings, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_apprentice"));
    c.args(args);
    if let Some(p) = &settings.prefix {
        c.args(["--prefix", p]);
    }
    if let Some(r) = &settings.root {
        c.arg("--ipc-root").arg(r);
    }
    c
}

fn run(settings: &IpcSettings, args: &[&str]) -> (Output, serde_json::Value) {
    let out = apprentice(settings, args).output().unwrap();
    let json = serde_json::from_slice(&out.stdout).unwrap_or(serde_json::Value::Null);
    (out, json)
}

fn code(out: &Output) -> i32 {
    out.status.code().unwrap_or(-1)
}

#[test]
fn ctl_prints_the_answer_as_json_with_documented_exit_codes() {
    let d = FakeDaemon::start(IpcSettings::isolated("ctl"), FakeOptions::default());
    let s = &d.settings;

    let (out, j) = run(s, &["ctl", "teach"]);
    assert_eq!(code(&out), 0, "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(j["request"], "teach");
    assert_eq!(j["accepted"], true);
    assert_eq!(j["error"], serde_json::Value::Null);
    assert_eq!(j["message"], "mode teaching");

    // Refused by the daemon's mode logic: exit 1, the code and message in the JSON.
    let (out, j) = run(s, &["ctl", "auto"]);
    assert_eq!(code(&out), 1);
    assert_eq!(j["accepted"], false);
    assert_eq!(j["error"], "wrong_mode");

    // Refused by validation (outside the 10×10 grid): exit 1.
    let (out, j) = run(s, &["ctl", "block", "12,3"]);
    assert_eq!(code(&out), 1);
    assert_eq!(j["error"], "cell_out_of_grid");
    assert_eq!(j["cell"], serde_json::json!([12, 3]));
    assert!(j["message"].as_str().unwrap().contains("(12,3)"));

    let (out, j) = run(s, &["ctl", "block", "2,3"]);
    assert_eq!(code(&out), 0);
    assert_eq!(j["message"], "blocked (2,3), re-planned");
    let (out, _) = run(s, &["ctl", "unblock", "2,3"]);
    assert_eq!(code(&out), 0);

    // A relative model path is resolved against ctl's working directory.
    let dir = std::env::temp_dir().join(format!("apprentice-ctl-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("m.json"), "{}").unwrap();
    let out = apprentice(s, &["ctl", "load-model", "m.json"])
        .current_dir(&dir)
        .output()
        .unwrap();
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(code(&out), 0, "{j}");
    assert_eq!(j["path"], dir.join("m.json").to_str().unwrap());
    std::fs::remove_dir_all(&dir).unwrap();

    // `status` carries the daemon's status snapshot.
    let (out, j) = run(s, &["ctl", "status"]);
    assert_eq!(code(&out), 0);
    assert_eq!(j["status"]["mode"], "ready");

    for r in ["halt", "reset", "stop"] {
        let (out, _) = run(s, &["ctl", r]);
        assert!(matches!(code(&out), 0 | 1), "{r}");
    }
    let kinds: Vec<&str> = d.log().requests.iter().map(|r| r.kind().as_str()).collect();
    assert_eq!(
        kinds,
        [
            "teach",
            "auto",
            "block",
            "unblock",
            "load_model",
            "status",
            "halt",
            "reset",
            "stop"
        ]
    );
}

/// `ctl status` shows a snapshot published after its question was answered, not the one the
/// daemon retained from before: with a slow status rate, the mode just changed by
/// `load-model` (teaching → ready) is the one shown, not the retained "teaching".
#[test]
fn ctl_status_reflects_the_requests_answered_before_it() {
    let d = FakeDaemon::start(
        IpcSettings::isolated("ctlfresh"),
        FakeOptions {
            status_period: Some(Duration::from_millis(300)),
            ..FakeOptions::default()
        },
    );
    let s = &d.settings;
    let dir = std::env::temp_dir().join(format!("apprentice-ctlfresh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let model = dir.join("m.json");
    std::fs::write(&model, "{}").unwrap();
    for _ in 0..3 {
        let (out, _) = run(s, &["ctl", "teach"]);
        assert_eq!(code(&out), 0);
        // The daemon publishes the teaching mode, then loading a model makes it ready.
        std::thread::sleep(Duration::from_millis(350));
        let (out, _) = run(s, &["ctl", "load-model", model.to_str().unwrap()]);
        assert_eq!(code(&out), 0);
        let (out, j) = run(s, &["ctl", "status"]);
        assert_eq!(code(&out), 0);
        assert_eq!(j["status"]["mode"], "ready", "{j}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn ctl_bad_arguments_exit_2_without_contacting_anyone() {
    let settings = IpcSettings::isolated("ctlargs");
    for args in [
        &["ctl", "block", "3"][..],
        &["ctl", "block", "a,b"],
        &["ctl", "unblock", "-1,2"],
        &["ctl", "fly"],
        &["ctl", "teach", "--timeout", "0"],
    ] {
        let (out, _) = run(&settings, args);
        assert_eq!(
            code(&out),
            2,
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(!out.stderr.is_empty());
    }
    let (out, _) = run(
        &IpcSettings::default(),
        &["ctl", "status", "--prefix", "bad prefix"],
    );
    assert_eq!(code(&out), 2);
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad prefix"));
    let long = format!("/{}", "x".repeat(1100));
    let (out, _) = run(&settings, &["ctl", "load-model", &long]);
    assert_eq!(code(&out), 2);
    assert!(String::from_utf8_lossy(&out.stderr).contains("1101 bytes"));
    diag_common::remove_domain_leftovers(&settings);
}

#[test]
fn ctl_without_a_daemon_exits_69_after_its_timeout() {
    let settings = IpcSettings::isolated("ctlnone");
    let start = Instant::now();
    let (out, _) = run(&settings, &["ctl", "teach", "--timeout", "0.3"]);
    assert_eq!(code(&out), 69);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no apprentice daemon is reachable"), "{err}");
    assert!(out.stdout.is_empty());
    assert!(start.elapsed() < Duration::from_secs(10));
    diag_common::remove_domain_leftovers(&settings);
}

#[test]
fn diag_once_prints_the_published_status_and_json_streams_it() {
    let options = FakeOptions {
        seq_base: 777,
        ..FakeOptions::default()
    };
    let d = FakeDaemon::start(IpcSettings::isolated("diag"), options);
    let out = apprentice(&d.settings, &["diag", "--once"])
        .output()
        .unwrap();
    assert_eq!(code(&out), 0, "{}", String::from_utf8_lossy(&out.stderr));
    let s: Status = serde_json::from_slice(&out.stdout).unwrap();
    assert!(s.seq >= 777, "{s:?}");
    assert_eq!(s.mode, Mode::Idle);

    let mut child = apprentice(&d.settings, &["diag", "--json"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let (mut statuses, mut plan, mut event) = (0, false, false);
    let start = Instant::now();
    while statuses < 3 || !plan || !event {
        assert!(
            start.elapsed() < T,
            "statuses {statuses} plan {plan} event {event}"
        );
        let line = lines.next().expect("stream ended").unwrap();
        let v: serde_json::Value = serde_json::from_str(&line).unwrap();
        if let Some(s) = v.get("status") {
            let s: Status = serde_json::from_value(s.clone()).unwrap();
            assert!(s.seq >= 777);
            statuses += 1;
        }
        plan |= v
            .get("plan")
            .is_some_and(|p| p["destination"] == serde_json::json!([1, 1]));
        event |= v
            .get("event")
            .is_some_and(|e| e["text"] == "fake daemon up");
    }
    // A closed pipe ends the stream cleanly.
    drop(lines);
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(0));
}

#[test]
fn diag_once_without_a_daemon_exits_69() {
    let settings = IpcSettings::isolated("diagnone");
    let out = apprentice(&settings, &["diag", "--once", "--timeout", "0.3"])
        .output()
        .unwrap();
    assert_eq!(code(&out), 69);
    assert!(String::from_utf8_lossy(&out.stderr).contains("no apprentice daemon"));
    diag_common::remove_domain_leftovers(&settings);
}

#[test]
fn teleop_from_piped_keys_feeds_the_deadman_and_stops_on_exit() {
    let d = FakeDaemon::start(IpcSettings::isolated("teleop"), FakeOptions::default());
    let mut child = apprentice(&d.settings, &["teleop", "--rate", "20"])
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    stdin.write_all(b"ww\x1b[D").unwrap();
    stdin.flush().unwrap();
    assert!(
        d.wait_for(T, |l| l.teleop.last().is_some_and(|t| (t.v - 0.1).abs()
            < 1e-6
            && (t.omega - 0.2).abs() < 1e-6)),
        "{:?}",
        d.log().teleop
    );
    // Held keys are re-sent at the rate (20 Hz asked; the deadman needs ≥ 10 Hz): the
    // rate over a second as the clock measured it, so that a pause that oversleeps on a
    // loaded machine does not count as too many commands.
    let before = d.log().stats.teleop_received;
    let since = Instant::now();
    std::thread::sleep(Duration::from_millis(1000));
    let sent = d.log().stats.teleop_received - before;
    let rate = sent as f64 / since.elapsed().as_secs_f64();
    assert!(
        (14.0..=30.0).contains(&rate),
        "{sent} commands in {:?} ({rate:.1} Hz) at 20 Hz",
        since.elapsed()
    );

    stdin.write_all(b"q").unwrap();
    drop(stdin);
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(0));
    assert!(d.wait_for(T, |l| {
        l.teleop
            .last()
            .is_some_and(|t| t.v == 0.0 && t.omega == 0.0)
    }));
    assert!(
        d.log().requests.iter().all(|r| *r != Request::Teach),
        "teleop sends no requests"
    );
}

#[test]
fn teleop_end_of_input_also_stops() {
    let d = FakeDaemon::start(IpcSettings::isolated("teleof"), FakeOptions::default());
    let mut child = apprentice(&d.settings, &["teleop"])
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    stdin.write_all(b"w").unwrap();
    stdin.flush().unwrap();
    assert!(d.wait_for(T, |l| l.teleop.last().is_some_and(|t| t.v > 0.0)));
    drop(stdin);
    assert_eq!(child.wait().unwrap().code(), Some(0));
    assert!(d.wait_for(T, |l| l.teleop.last().is_some_and(|t| t.v == 0.0)));
}

/// `--config` is checked as `apprentice run --check` checks it: a file the daemon would
/// refuse (an unknown key, a value out of range) is exit 78 with the daemon's message, not a
/// search for a daemon that would never have started with it.
#[test]
fn clients_refuse_a_configuration_the_daemon_would_refuse() {
    let settings = IpcSettings::isolated("ctlconf");
    let dir = std::env::temp_dir().join(format!("apprentice-ctlconf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("apprentice.toml");
    let f = file.to_str().unwrap();
    for (text, key) in [
        ("[grid]\nnx = 8\nny = 8\ncolour = 3\n", "colour"),
        ("[learning]\ngamma = 1.0\n", "learning.gamma"),
    ] {
        std::fs::write(&file, text).unwrap();
        for args in [
            &["ctl", "status", "--config", f, "--timeout", "0.3"][..],
            &["diag", "--once", "--config", f, "--timeout", "0.3"],
            &["teleop", "--config", f, "--timeout", "0.3"],
        ] {
            let (out, _) = run(&settings, args);
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(code(&out), 78, "{args:?}: {err}");
            assert!(
                err.contains(key) && err.contains("apprentice.toml"),
                "{err}"
            );
            assert!(out.stdout.is_empty());
        }
    }
    // An accepted file goes on to look for the daemon.
    std::fs::write(&file, "[learning]\ngamma = 0.5\n").unwrap();
    let (out, _) = run(
        &settings,
        &["ctl", "status", "--config", f, "--timeout", "0.3"],
    );
    assert_eq!(code(&out), 69, "{}", String::from_utf8_lossy(&out.stderr));
    std::fs::remove_dir_all(&dir).unwrap();
    diag_common::remove_domain_leftovers(&settings);
}

/// `apprentice diag | head`: the live view's stdout closes under it; it ends quietly (exit
/// 0), without a panic from showing the cursor again on the closed pipe.
#[test]
fn the_live_view_into_a_closed_pipe_ends_quietly() {
    use std::io::Read;
    let settings = IpcSettings::isolated("diagpipe");
    let mut child = apprentice(&settings, &["diag", "--no-color", "--rate", "20"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut out = child.stdout.take().unwrap();
    let mut first = [0u8; 16];
    out.read_exact(&mut first).unwrap();
    drop(out);
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > T {
            let _ = child.kill();
            panic!("diag still running {T:?} after its stdout closed");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert_eq!(status.code(), Some(0), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    diag_common::remove_domain_leftovers(&settings);
}
