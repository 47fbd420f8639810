//! The built binary, `apprentice run --config F`, as systemd runs it, against hw-mocks devices
//! in real time: bad configuration, SIGTERM, and `kill -9` mid-teach and around a model save.

mod daemon_common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use apprentice::diag::{ClientNode, IpcSettings, Mode, Request, Status};
use daemon_common::*;
use hw_mocks::{Simulation, TimeMode};

const BIN: &str = env!("CARGO_BIN_EXE_apprentice");

fn write_config(dir: &Path, c: &apprentice::config::Config) -> PathBuf {
    let f = dir.join("apprentice.toml");
    std::fs::write(&f, toml::to_string(c).unwrap()).unwrap();
    f
}

fn spawn(config: &Path) -> Child {
    Command::new(BIN)
        .args(["run", "--no-realtime", "--config"])
        .arg(config)
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn signal(child: &Child, sig: i32) {
    // SAFETY: a plain kill(2) on our own child's pid.
    assert_eq!(unsafe { libc::kill(child.id() as i32, sig) }, 0);
}

fn wait_exit(child: &mut Child, timeout: Duration) -> std::process::ExitStatus {
    let start = Instant::now();
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s;
        }
        if start.elapsed() > timeout {
            let _ = child.kill();
            panic!("the daemon did not exit within {timeout:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// A client of the daemon process.
struct Client {
    _node: ClientNode,
    control: apprentice::diag::ControlClient,
    watch: apprentice::diag::Watcher,
    teleop: apprentice::diag::TeleopSender,
}

impl Client {
    fn new(ipc: &IpcSettings) -> Self {
        let node = ClientNode::new(ipc, "apprentice-test-client").unwrap();
        let wait = Duration::from_secs(15);
        Self {
            control: node.control(wait).unwrap(),
            watch: node.watch(wait).unwrap(),
            teleop: node.teleop(wait).unwrap(),
            _node: node,
        }
    }

    fn wait_for(&mut self, what: &str, timeout: Duration, f: impl Fn(&Status) -> bool) -> Status {
        let start = Instant::now();
        let mut last = None;
        loop {
            if let Some(s) = self.watch.latest_status().unwrap() {
                if f(&s) {
                    return s;
                }
                last = Some(s);
            }
            assert!(
                start.elapsed() < timeout,
                "waited {timeout:?} for {what}: {last:?}"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    fn ctl(&self, r: Request) -> apprentice::diag::Response {
        self.control.request(&r, Duration::from_secs(5)).unwrap()
    }

    /// Holds a teleop velocity for `d` of real time (commands every 50 ms, then 0).
    fn drive(&mut self, v: f32, d: Duration) {
        let start = Instant::now();
        while start.elapsed() < d {
            self.teleop.send(v, 0.0).unwrap();
            std::thread::sleep(Duration::from_millis(50));
        }
        self.teleop.stop().unwrap();
    }
}

/// Realtime devices and a configuration for them, with captures.
struct Setup {
    sim: Option<Simulation>,
    state: TempDir,
    dir: TempDir,
    ipc: IpcSettings,
    config: PathBuf,
    /// Last: the test's daemon processes and clients are gone when it is dropped.
    _leftovers: DomainLeftovers,
}

impl Setup {
    fn new(tag: &str, state: Option<TempDir>) -> Self {
        let dir = TempDir::new(&format!("{tag}-run"));
        let sim = sim_builder(3)
            .mode(TimeMode::Realtime)
            .capture_dir(dir.path())
            .start()
            .unwrap();
        sim.resume();
        let state = state.unwrap_or_else(|| TempDir::new(tag));
        let ipc = IpcSettings::isolated(tag);
        let c = config(
            sim.kobuki_path(),
            sim.stargazer_path(),
            state.path(),
            ipc.clone(),
        );
        let config = write_config(dir.path(), &c);
        Self {
            sim: Some(sim),
            state,
            dir,
            _leftovers: DomainLeftovers(ipc.clone()),
            ipc,
            config,
        }
    }

    fn up(&self, child: &mut Child) -> Client {
        let mut c = Client::new(&self.ipc);
        let st = c.wait_for("ports, stream and a fix", Duration::from_secs(15), |s| {
            s.serial.kobuki.connected
                && s.serial.kobuki.frames > 10
                && s.pose.quality == apprentice::diag::PoseQuality::Fused
        });
        assert!(child.try_wait().unwrap().is_none(), "{st:?}");
        c
    }

    fn files(&self, sub: &str) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(self.state.path().join(sub))
            .map(|d| {
                d.flatten()
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .collect()
            })
            .unwrap_or_default();
        v.sort();
        v
    }
}

#[test]
fn a_bad_configuration_exits_78_naming_the_key() {
    let dir = TempDir::new("badcfg");
    let f = dir.path().join("apprentice.toml");
    for (text, key) in [
        ("[motion]\nmax_speed_mps = -1.0\n", "motion.max_speed_mps"),
        ("[kobuki]\nbaudrate = 115200\n", "baudrate"),
        ("[grid]\nnx = \"ten\"\n", "grid.nx"),
    ] {
        std::fs::write(&f, text).unwrap();
        let out = Command::new(BIN)
            .args(["run", "--no-realtime", "--config"])
            .arg(&f)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(78), "{text}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(key), "{text}: stderr should name {key}: {err}");
        assert!(err.contains("apprentice.toml"), "names the file: {err}");
    }
    let out = Command::new(BIN)
        .args(["run", "--config", "/nonexistent/apprentice.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(78));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/apprentice.toml"));
}

#[test]
fn sigterm_stops_the_base_flushes_the_demonstration_and_exits_0() {
    let mut s = Setup::new("sigterm", None);
    let mut child = spawn(&s.config);
    let mut c = s.up(&mut child);
    assert_eq!(c.ctl(Request::Teach).error, None);
    // Moving when the signal comes.
    let start = Instant::now();
    while start.elapsed() < Duration::from_millis(1500) {
        c.teleop.send(0.2, 0.0).unwrap();
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(s.sim.as_ref().unwrap().truth().snapshot().velocity.0 > 0.05);
    signal(&child, libc::SIGTERM);
    let status = wait_exit(&mut child, Duration::from_secs(10));
    assert_eq!(status.code(), Some(0), "{status:?}");
    let report = s.sim.take().unwrap().shutdown().unwrap();
    assert!(report.errors.is_empty(), "{:?}", report.errors);
    // The last command the base received is Base Control 0/0.
    let ex = kobuki_exchanges(&s.dir.path().join("kobuki.apcap"));
    let last = ex.iter().rev().find_map(|e| e.commands.last()).copied();
    assert_eq!(last, Some((0, 0)), "the base was stopped");
    assert!(
        ex.iter().any(|e| e.commands.iter().any(|c| c.0 > 0)),
        "it was moving"
    );
    // The demonstration was finished (.csv, no .partial) with its samples.
    let demos = s.files("demos");
    assert_eq!(demos.len(), 1, "{demos:?}");
    assert!(
        demos[0].ends_with(".csv") && !demos[0].contains("recovered"),
        "{demos:?}"
    );
    let text = std::fs::read_to_string(s.state.path().join("demos").join(&demos[0])).unwrap();
    assert!(text.lines().count() > 5, "{text}");
}

#[test]
fn kill_9_mid_teach_loses_nothing_flushed_and_the_partial_is_recovered() {
    let s = Setup::new("kill9teach", None);
    let mut child = spawn(&s.config);
    let mut c = s.up(&mut child);
    assert_eq!(c.ctl(Request::Teach).error, None);
    c.drive(0.2, Duration::from_millis(2500));
    std::thread::sleep(Duration::from_millis(1200));
    // At least a second has passed since the last sample: the flush interval has come round.
    // The flush ends in an fsync that a loaded CI disk can hold for a while, so wait for the
    // rows (up to 10 s) before the kill rather than trust the fixed pause alone.
    let partial = s.files("demos");
    assert_eq!(partial.len(), 1);
    assert!(partial[0].ends_with(".csv.partial"), "{partial:?}");
    let path = s.state.path().join("demos").join(&partial[0]);
    let deadline = Instant::now() + Duration::from_secs(10);
    while Instant::now() < deadline
        && std::fs::read_to_string(&path).map_or(0, |t| t.lines().count()) <= 21
    {
        std::thread::sleep(Duration::from_millis(50));
    }
    signal(&child, libc::SIGKILL);
    let _ = wait_exit(&mut child, Duration::from_secs(5));
    let flushed = std::fs::read_to_string(&path).unwrap();
    let rows = flushed.lines().count() - 1;
    assert!(
        rows > 20,
        "samples of 2.5 s of teaching were flushed: {rows}"
    );

    // The next start recovers it: every flushed line is kept.
    let mut child = spawn(&s.config);
    let _c = s.up(&mut child);
    let demos = s.files("demos");
    assert_eq!(demos.len(), 1, "{demos:?}");
    assert!(demos[0].ends_with(".recovered.csv"), "{demos:?}");
    let recovered = std::fs::read_to_string(s.state.path().join("demos").join(&demos[0])).unwrap();
    assert_eq!(recovered, flushed[..flushed.rfind('\n').unwrap() + 1]);
    let samples =
        apprentice::learn::demo::read_csv(&s.state.path().join("demos").join(&demos[0])).unwrap();
    assert_eq!(samples.len(), rows);
    signal(&child, libc::SIGTERM);
    assert_eq!(
        wait_exit(&mut child, Duration::from_secs(10)).code(),
        Some(0)
    );
}

#[test]
fn kill_9_around_a_model_save_never_leaves_a_broken_model() {
    // A learned model to start from, made by the daemon itself (in-process, fast time).
    let good = {
        let mut rig = Rig::start("kill9model");
        rig.teach_l_route();
        let m = std::fs::read(rig.state.path().join("model.json")).unwrap();
        rig.stop();
        m
    };
    let s = Setup::new("kill9save", None);
    std::fs::write(s.state.path().join("model.json"), &good).unwrap();
    let other = s.dir.path().join("other.json");
    std::fs::write(&other, &good).unwrap();
    // Each round: start (the last good model loads → Ready), ask for a load — which saves
    // model.json again — and kill -9 at a different moment of it.
    for delay_ms in [0u64, 2, 8, 30] {
        let mut child = spawn(&s.config);
        let mut c = s.up(&mut child);
        let st = c.wait_for(
            "ready with the last good model",
            Duration::from_secs(10),
            |st| st.mode == Mode::Ready && st.model.loaded,
        );
        assert!(st.model.reproduced);
        c.control
            .request(
                &Request::LoadModel(other.display().to_string()),
                Duration::ZERO,
            )
            .ok();
        std::thread::sleep(Duration::from_millis(delay_ms));
        signal(&child, libc::SIGKILL);
        let _ = wait_exit(&mut child, Duration::from_secs(5));
        let model = s.state.path().join("model.json");
        apprentice::learn::model::Model::load(&model)
            .unwrap_or_else(|e| panic!("after kill -9 at {delay_ms} ms: {e}"));
    }
    // And the last start is clean: temporaries of interrupted writes are gone.
    let mut child = spawn(&s.config);
    let mut c = s.up(&mut child);
    c.wait_for("ready", Duration::from_secs(10), |st| {
        st.mode == Mode::Ready
    });
    let leftovers: Vec<_> = std::fs::read_dir(s.state.path())
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    signal(&child, libc::SIGTERM);
    assert_eq!(
        wait_exit(&mut child, Duration::from_secs(10)).code(),
        Some(0)
    );
}

#[test]
fn systemd_hears_ready_once_the_loop_runs_then_watchdog_pings_then_stopping() {
    use std::os::unix::net::UnixDatagram;
    let s = Setup::new("notify", None);
    let sock_path = s.dir.path().join("notify.sock");
    let sock = UnixDatagram::bind(&sock_path).unwrap();
    sock.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let started = Instant::now();
    let mut child = Command::new(BIN)
        .args(["run", "--no-realtime", "--config"])
        .arg(&s.config)
        .env("RUST_LOG", "warn")
        .env("NOTIFY_SOCKET", &sock_path)
        .env("WATCHDOG_USEC", "400000")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut ready_at = None;
    let mut pings_after_ready = 0;
    let mut buf = [0u8; 4096];
    while started.elapsed() < Duration::from_secs(20) && pings_after_ready < 3 {
        let Ok(n) = sock.recv(&mut buf) else { continue };
        let msg = String::from_utf8_lossy(&buf[..n]).into_owned();
        for line in msg.lines() {
            match line {
                "READY=1" => ready_at = Some(started.elapsed()),
                "WATCHDOG=1" if ready_at.is_some() => pings_after_ready += 1,
                _ => {}
            }
        }
    }
    let ready_at = ready_at.expect("READY=1 was sent");
    // Both devices are there, so readiness comes from the running loop, well before the
    // grace period that covers a missing device.
    assert!(
        ready_at < apprentice::daemon::supervisor::READY_GRACE,
        "READY after {ready_at:?}"
    );
    assert_eq!(
        pings_after_ready, 3,
        "the watchdog is fed while the loop runs"
    );
    // The daemon really is up when it said so: its status shows the stream.
    let mut c = Client::new(&s.ipc);
    c.wait_for("a status with the stream", Duration::from_secs(5), |st| {
        st.serial.kobuki.connected && st.serial.kobuki.frames > 0
    });
    drop(c);
    signal(&child, libc::SIGTERM);
    let mut stopping = false;
    let deadline = Instant::now() + Duration::from_secs(10);
    while Instant::now() < deadline && !stopping {
        if let Ok(n) = sock.recv(&mut buf) {
            stopping = String::from_utf8_lossy(&buf[..n])
                .lines()
                .any(|l| l == "STOPPING=1");
        }
    }
    assert!(stopping, "STOPPING=1 on SIGTERM");
    assert_eq!(
        wait_exit(&mut child, Duration::from_secs(10)).code(),
        Some(0)
    );
}
