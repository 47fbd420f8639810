//! A responsive host for the tests and the benchmark: opens both simulated devices through
//! `serialport` (as the daemon does through tokio-serial), polls both ports on one thread, decodes
//! everything with the project's decoders, answers every Kobuki frame with a Base Control, and
//! optionally runs a StarGazer command session on the simulation clock.
#![allow(dead_code)]

use apprentice_protocol::kobuki::{self, BaseControl, Command, Feedback, FeedbackDecoder};
use apprentice_protocol::stargazer::{
    self, Event, Reply, ReplyDecoder, Request, Session, SessionConfig,
};
use hw_mocks::{
    Grid, Lockstep, Operator, Pose, SimClock, Simulation, StarGazerConfig, TruthReader,
};
use serialport::TTYPort;
use std::io::{Read, Write};
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// What the host answers to feedback frame `index` (counted from 0 over valid frames); `None`
/// sends nothing.
pub type Policy = Box<dyn FnMut(u64, &Feedback) -> Option<BaseControl> + Send>;

/// The host's options.
pub struct HostConfig {
    pub kobuki: PathBuf,
    pub stargazer: PathBuf,
    pub clock: SimClock,
    pub policy: Policy,
    /// StarGazer session start-up commands (`None`: no session, only listen).
    pub session: Option<Vec<Request>>,
    pub session_config: SessionConfig,
    /// Reopen a port that went away.
    pub reconnect: bool,
    /// Ground truth to sample with each StarGazer pose.
    pub truth: Option<TruthReader>,
}

/// A disconnection or reconnection the host saw.
#[derive(Clone, Debug, PartialEq)]
pub struct PortEvent {
    pub device: &'static str,
    pub t: Duration,
    pub what: String,
}

/// Everything the host saw.
#[derive(Default)]
pub struct HostLog {
    pub feedback: Vec<(Duration, Feedback)>,
    pub replies: Vec<(Duration, Reply)>,
    /// For each StarGazer pose: the true pose at that time.
    pub truth_at_pose: Vec<(Reply, Pose)>,
    pub session_events: Vec<(Duration, Event)>,
    pub kobuki_stats: kobuki::Stats,
    pub stargazer_stats: stargazer::Stats,
    pub port_events: Vec<PortEvent>,
    pub commands_sent: u64,
}

struct Port {
    device: &'static str,
    path: PathBuf,
    port: Option<TTYPort>,
}

impl Port {
    fn open(path: &Path) -> std::io::Result<TTYPort> {
        serialport::new(path.to_string_lossy(), 115_200)
            .timeout(Duration::from_millis(50))
            .open_native()
            .map_err(std::io::Error::other)
    }
}

pub struct Host {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<HostLog>>,
}

impl Host {
    pub fn start(mut cfg: HostConfig) -> Host {
        let mut kobuki = Port {
            device: "kobuki",
            path: cfg.kobuki.clone(),
            port: Some(Port::open(&cfg.kobuki).expect("open kobuki")),
        };
        let mut sg = Port {
            device: "stargazer",
            path: cfg.stargazer.clone(),
            port: Some(Port::open(&cfg.stargazer).expect("open stargazer")),
        };
        let stop = Arc::new(AtomicBool::new(false));
        let stop2 = stop.clone();
        let thread = std::thread::spawn(move || {
            let mut log = HostLog::default();
            let mut kdec = FeedbackDecoder::new();
            let mut sdec = ReplyDecoder::new();
            let mut session = cfg.session.as_ref().map(|setup| {
                let mut s = Session::new(cfg.session_config);
                s.start(setup).expect("session start");
                s
            });
            let mut index = 0u64;
            let mut buf = [0u8; 1024];
            let mut kstats_base = kobuki::Stats::default();
            let mut sstats_base = stargazer::Stats::default();
            while !stop2.load(Ordering::Acquire) {
                let now = cfg.clock.now();
                // Reconnect what went away.
                for p in [&mut kobuki, &mut sg] {
                    if p.port.is_none()
                        && cfg.reconnect
                        && let Ok(port) = Port::open(&p.path)
                    {
                        log.port_events.push(PortEvent {
                            device: p.device,
                            t: now,
                            what: "reopened".into(),
                        });
                        p.port = Some(port);
                    }
                }
                let mut fds = [
                    libc::pollfd {
                        fd: sg.port.as_ref().map_or(-1, |p| p.as_raw_fd()),
                        events: libc::POLLIN,
                        revents: 0,
                    },
                    libc::pollfd {
                        fd: kobuki.port.as_ref().map_or(-1, |p| p.as_raw_fd()),
                        events: libc::POLLIN,
                        revents: 0,
                    },
                ];
                // SAFETY: two valid pollfd entries (−1 is ignored).
                unsafe { libc::poll(fds.as_mut_ptr(), 2, 2) };
                let now = cfg.clock.now();
                // StarGazer first: the world writes it before the Kobuki frame.
                if fds[0].revents != 0 {
                    let port = sg.port.as_mut().unwrap();
                    match port.read(&mut buf) {
                        Ok(n) if n > 0 && fds[0].revents & libc::POLLIN != 0 => {
                            for reply in sdec.feed(&buf[..n]) {
                                if let (Some(t), Reply::Pose(_)) = (&cfg.truth, &reply) {
                                    log.truth_at_pose.push((reply, t.snapshot().pose));
                                }
                                log.replies.push((now, reply));
                                if let Some(s) = session.as_mut()
                                    && let Some(e) = s.handle_reply(&reply, now)
                                {
                                    log.session_events.push((now, e));
                                }
                            }
                        }
                        Ok(_) | Err(_) => {
                            log.port_events.push(PortEvent {
                                device: "stargazer",
                                t: now,
                                what: format!("lost (revents {:#x})", fds[0].revents),
                            });
                            sg.port = None;
                            sstats_base = add_sg(sstats_base, sdec.stats());
                            sdec = ReplyDecoder::new();
                            if let Some(s) = session.as_mut() {
                                s.reset();
                            }
                        }
                    }
                }
                if fds[1].revents != 0 {
                    let port = kobuki.port.as_mut().unwrap();
                    match port.read(&mut buf) {
                        Ok(n) if n > 0 && fds[1].revents & libc::POLLIN != 0 => {
                            let frames: Vec<Feedback> = kdec.feed(&buf[..n]).collect();
                            for fb in frames {
                                log.feedback.push((now, fb));
                                if let (Some(s), Some(p)) = (session.as_mut(), sg.port.as_mut()) {
                                    if let Some(e) = s.handle_timeout(now) {
                                        log.session_events.push((now, e));
                                    }
                                    if let Some(b) = s.poll_transmit(now) {
                                        let _ = p.write_all(&[b]);
                                    }
                                }
                                let cmd = (cfg.policy)(index, &fb);
                                index += 1;
                                if let Some(cmd) = cmd {
                                    let frame = Command::BaseControl(cmd).to_frame();
                                    let port = kobuki.port.as_mut().unwrap();
                                    if port.write_all(frame.as_bytes()).is_ok() {
                                        log.commands_sent += 1;
                                    }
                                }
                            }
                        }
                        Ok(_) | Err(_) => {
                            log.port_events.push(PortEvent {
                                device: "kobuki",
                                t: now,
                                what: format!("lost (revents {:#x})", fds[1].revents),
                            });
                            kobuki.port = None;
                            kstats_base = add_k(kstats_base, kdec.stats());
                            kdec = FeedbackDecoder::new();
                        }
                    }
                }
            }
            log.kobuki_stats = add_k(kstats_base, kdec.stats());
            log.stargazer_stats = add_sg(sstats_base, sdec.stats());
            log
        });
        Host {
            stop,
            thread: Some(thread),
        }
    }

    pub fn stop(mut self) -> HostLog {
        self.stop.store(true, Ordering::Release);
        self.thread.take().unwrap().join().expect("host thread")
    }
}

fn add_k(a: kobuki::Stats, b: kobuki::Stats) -> kobuki::Stats {
    kobuki::Stats {
        frames: a.frames + b.frames,
        bad_checksum: a.bad_checksum + b.bad_checksum,
        malformed: a.malformed + b.malformed,
        truncated: a.truncated + b.truncated,
        skipped_bytes: a.skipped_bytes + b.skipped_bytes,
        frame_bytes: a.frame_bytes + b.frame_bytes,
        unknown_subpayloads: a.unknown_subpayloads + b.unknown_subpayloads,
        bad_subpayloads: a.bad_subpayloads + b.bad_subpayloads,
    }
}

fn add_sg(a: stargazer::Stats, b: stargazer::Stats) -> stargazer::Stats {
    stargazer::Stats {
        frames: a.frames + b.frames,
        malformed: a.malformed + b.malformed,
        skipped_bytes: a.skipped_bytes + b.skipped_bytes,
        frame_bytes: a.frame_bytes + b.frame_bytes,
        interrupted: a.interrupted + b.interrupted,
        overlong: a.overlong + b.overlong,
        non_printable: a.non_printable + b.non_printable,
        unparseable: a.unparseable + b.unparseable,
    }
}

/// Always stop.
pub fn stop_policy() -> Policy {
    Box::new(|_, _| Some(BaseControl::STOP))
}

/// Relays a shared teleop velocity, as the daemon relays teleop in teach mode.
pub fn teleop_policy(teleop: Arc<Mutex<(f64, f64)>>) -> Policy {
    Box::new(move |_, _| {
        let (v, w) = *teleop.lock().unwrap();
        Some(BaseControl::from_twist(v, w))
    })
}

/// An operator whose teleop goes to the host's relay, with a few host conditions.
pub struct TestOperator {
    pub teleop: Arc<Mutex<(f64, f64)>>,
    pub controls: Vec<String>,
}

impl TestOperator {
    pub fn new() -> Self {
        TestOperator {
            teleop: Arc::new(Mutex::new((0.0, 0.0))),
            controls: Vec::new(),
        }
    }
}

impl Operator for TestOperator {
    fn teleop(&mut self, v: f64, omega: f64) -> Result<(), String> {
        *self.teleop.lock().unwrap() = (v, omega);
        Ok(())
    }

    fn control(&mut self, command: &str) -> Result<(), String> {
        if command == "explode" {
            return Err("refused: no such request".into());
        }
        self.controls.push(command.to_string());
        Ok(())
    }

    fn condition(&mut self, condition: &str) -> Result<bool, String> {
        match condition {
            "always" => Ok(true),
            "never" => Ok(false),
            other => Err(format!("unknown condition '{other}'")),
        }
    }
}

/// Lockstep bounds for tests on a loaded machine: a host that is merely slow is waited for, so
/// commands land on the tick they answer.
pub fn patient() -> Lockstep {
    Lockstep {
        read_timeout: Duration::from_millis(500),
        reply_timeout: Duration::from_millis(500),
        ..Lockstep::default()
    }
}

/// A 6 m × 4 m arena in 12 × 8 cells of 0.5 m.
pub fn arena() -> Grid {
    Grid::new(0.0, 0.0, 6.0, 4.0, 12, 8).unwrap()
}

/// Landmarks every 2 m over the arena, at 2.4 m.
pub fn landmarks(grid: &Grid) -> StarGazerConfig {
    StarGazerConfig {
        landmarks: StarGazerConfig::landmark_lattice(grid, 2.0, 2.4, 10),
        ..StarGazerConfig::default()
    }
}

/// A unique temporary directory for one test, removed when dropped.
pub struct TempDir(PathBuf);

impl TempDir {
    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl std::ops::Deref for TempDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

pub fn temp_dir(tag: &str) -> TempDir {
    static N: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let n = N.fetch_add(1, Ordering::Relaxed);
    let d = std::env::temp_dir().join(format!("hw-mocks-test-{tag}-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    TempDir(d)
}

/// Starts the host on a paused simulation, then lets time run.
pub fn attach(sim: &Simulation, policy: Policy, session: Option<Vec<Request>>) -> Host {
    let host = Host::start(HostConfig {
        kobuki: sim.kobuki_path().to_path_buf(),
        stargazer: sim.stargazer_path().to_path_buf(),
        clock: sim.clock(),
        policy,
        session,
        session_config: SessionConfig::default(),
        reconnect: true,
        truth: Some(sim.truth()),
    });
    sim.resume();
    host
}

/// Waits (real time, bounded) until the simulation reaches `t`.
pub fn run_until(sim: &Simulation, t: Duration) {
    let clock = sim.clock();
    let start = Instant::now();
    while clock.now() < t {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "simulation stuck at {:?}",
            clock.now()
        );
        clock.wait_until(t, Duration::from_millis(50));
    }
}
