//! The end-to-end rig for the daemon tests: hw-mocks devices on pseudo-terminals, the real
//! daemon in-process on the simulated lockstep clock, and the real iceoryx2 clients (control,
//! watch, teleop) in a domain of its own, so tests run in parallel.
//!
//! Scenarios (hw-mocks' text format) run on the test's thread with [`Rig::run`]; the
//! [`Person`] operator publishes teleop, sends control requests and answers the host conditions
//! from the newest status: `mode <name>`, `halted <reason>`, `replans >= N`, `localised`,
//! `learned`.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use apprentice::config::{Config, LandmarkConfig};
use apprentice::daemon::{Daemon, DaemonOptions, SimulatedClock};
use apprentice::diag::{
    self, ClientNode, ControlClient, Event, IpcSettings, Plan, Request, Response, Status,
    TeleopSender, Watcher,
};
use hw_mocks::{
    Cell, Grid, Lockstep, Pose, Scenario, ScenarioReport, SimBuilder, Simulation, StarGazerConfig,
    TimeMode,
};

/// The room of the tests: 5 m × 5 m, 10 × 10 cells of 0.5 m, landmarks every 1.25 m.
pub fn grid() -> Grid {
    Grid::new(0.0, 0.0, 5.0, 5.0, 10, 10).unwrap()
}

pub fn stargazer() -> StarGazerConfig {
    StarGazerConfig {
        landmarks: StarGazerConfig::landmark_lattice(&grid(), 1.25, 2.4, 100),
        ..StarGazerConfig::default()
    }
}

/// The centre of a cell, metres.
pub fn centre(col: u32, row: u32) -> (f64, f64) {
    (0.25 + 0.5 * f64::from(col), 0.25 + 0.5 * f64::from(row))
}

/// A simulation of the room, paused until the daemon is up; the robot at the centre of (1,1)
/// facing +x.
pub fn sim_builder(seed: u64) -> SimBuilder {
    let (x, y) = centre(1, 1);
    Simulation::builder(grid())
        .seed(seed)
        .mode(TimeMode::Fast)
        // A loaded two-core machine (tests run two at a time) can keep the daemon's control
        // thread off the CPU for over 100 ms, the default wait; the simulated base then stops
        // waiting for its answers, simulated time runs ahead and the daemon (rightly) halts on
        // a lost stream. Waiting longer for a host that is merely slow keeps the tests about
        // what they test; a host that does not answer at all costs three of these waits.
        .lockstep(Lockstep {
            read_timeout: Duration::from_millis(500),
            reply_timeout: Duration::from_millis(500),
            ..Lockstep::default()
        })
        .start_pose(Pose::new(x, y, 0.0))
        .stargazer(stargazer())
        .paused()
}

/// A fresh temporary directory, removed when dropped.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> Self {
        use std::sync::atomic::{AtomicU32, Ordering};
        static N: AtomicU32 = AtomicU32::new(0);
        let p = std::env::temp_dir().join(format!(
            "apprentice-{tag}-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        Self(p)
    }

    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The daemon's configuration for the room, its ports at `kobuki`/`stargazer`.
pub fn config(kobuki: &Path, stargazer_port: &Path, state: &Path, ipc: IpcSettings) -> Config {
    let mut c = Config::default();
    c.arena.xmin = 0.0;
    c.arena.ymin = 0.0;
    c.arena.xmax = 5.0;
    c.arena.ymax = 5.0;
    c.grid.nx = 10;
    c.grid.ny = 10;
    c.kobuki.port = kobuki.to_path_buf();
    c.stargazer.port = stargazer_port.to_path_buf();
    // hw-mocks: AngleSign::Negated, no lever arm.
    c.stargazer.angle_sign = -1;
    c.stargazer.mount.x = 0.0;
    c.stargazer.mount.y = 0.0;
    c.stargazer.mount.yaw_deg = 0.0;
    c.stargazer.landmarks = stargazer()
        .landmarks
        .iter()
        .map(|l| LandmarkConfig {
            id: l.id,
            x: l.x,
            y: l.y,
            yaw_deg: l.yaw.to_degrees(),
        })
        .collect();
    c.state.dir = state.to_path_buf();
    c.ipc = ipc;
    c.logging.level = "warn".into();
    c.diagnostics.status_rate_hz = 50.0;
    c
}

/// The tests' status rate is 50 Hz; a status two periods old is current.
pub const STATUS_LAG_MS: u64 = 40;

/// Everything a test needs.
pub struct Rig {
    pub sim: Option<Simulation>,
    pub daemon: Option<Daemon>,
    pub person: Person,
    pub state: TempDir,
    pub ipc: IpcSettings,
    /// Last: dropped after the person's node and the daemon.
    pub _leftovers: DomainLeftovers,
}

/// Removes what iceoryx2 keeps of an isolated domain in /dev/shm once its nodes are gone
/// (declare it after every owner of a node of the domain).
pub struct DomainLeftovers(pub IpcSettings);

impl Drop for DomainLeftovers {
    fn drop(&mut self) {
        let _ = self.0.remove_isolated_leftovers();
    }
}

/// Options of a rig.
pub struct RigOptions {
    pub seed: u64,
    pub tweak: Box<dyn FnOnce(&mut Config)>,
    pub sim: Box<dyn FnOnce(SimBuilder) -> SimBuilder>,
    /// An existing state directory (a restart).
    pub state: Option<TempDir>,
}

impl Default for RigOptions {
    fn default() -> Self {
        Self {
            seed: 1,
            tweak: Box::new(|_| {}),
            sim: Box::new(|b| b),
            state: None,
        }
    }
}

impl Rig {
    pub fn start(tag: &str) -> Rig {
        Self::with(tag, RigOptions::default())
    }

    pub fn with(tag: &str, o: RigOptions) -> Rig {
        if std::env::var_os("RUST_LOG").is_some() {
            let _ = tracing_subscriber::fmt()
                .with_env_filter(tracing_subscriber::EnvFilter::from_default_env())
                .with_test_writer()
                .try_init();
        }
        let sim = (o.sim)(sim_builder(o.seed)).start().unwrap();
        let state = o.state.unwrap_or_else(|| TempDir::new(tag));
        let ipc = IpcSettings::isolated(tag);
        let mut cfg = config(
            sim.kobuki_path(),
            sim.stargazer_path(),
            state.path(),
            ipc.clone(),
        );
        (o.tweak)(&mut cfg);
        let clock = Arc::new(SimulatedClock::new(sim.clock()));
        let mut opts = DaemonOptions::new(cfg, clock);
        opts.node_name = format!("apprentice-test-{tag}");
        let daemon = Daemon::start(opts).unwrap();
        let mut person = Person::new(&ipc);
        person.truth = Some(sim.truth());
        sim.resume();
        let mut rig = Rig {
            sim: Some(sim),
            daemon: Some(daemon),
            person,
            state,
            _leftovers: DomainLeftovers(ipc.clone()),
            ipc,
        };
        // The links are seen healthy and the robot localised before anything starts.
        rig.run("wait-until localised timeout 20s");
        rig
    }

    pub fn sim(&self) -> &Simulation {
        self.sim.as_ref().unwrap()
    }

    /// The daemon's status at the moment the world stands at.
    pub fn status(&mut self) -> Status {
        self.person.catch_up();
        self.person.status
    }

    pub fn truth(&self) -> hw_mocks::Truth {
        self.sim().truth().snapshot()
    }

    /// Runs a scenario (hw-mocks text) with the person; panics with the failing line and the
    /// daemon's recent events.
    pub fn run(&mut self, script: &str) -> ScenarioReport {
        self.try_run(script).unwrap_or_else(|e| {
            let events = self.person.event_log.join("\n  ");
            let st = self.person.status;
            panic!("scenario failed: {e}\nstatus: {st:?}\nevents:\n  {events}")
        })
    }

    pub fn try_run(&mut self, script: &str) -> Result<ScenarioReport, String> {
        let sc = Scenario::parse(script).map_err(|e| e.to_string())?;
        let sim = self.sim.as_ref().unwrap();
        let r = sim
            .run_scenario(&sc, &mut self.person)
            .map_err(|e| e.to_string());
        // The world runs on between scenarios.
        sim.resume();
        r
    }

    /// Sends a control request and waits for its answer (the world keeps running).
    pub fn ctl(&mut self, request: Request) -> Response {
        self.person
            .control
            .request(&request, Duration::from_secs(10))
            .unwrap()
    }

    /// Waits (real time) until the newest status satisfies `f`.
    pub fn wait_status(
        &mut self,
        what: &str,
        timeout: Duration,
        f: impl Fn(&Status) -> bool,
    ) -> Status {
        let start = Instant::now();
        loop {
            self.person.refresh();
            if f(&self.person.status) {
                return self.person.status;
            }
            assert!(
                start.elapsed() < timeout,
                "waited {timeout:?} for {what}; status {:?}\nevents:\n  {}",
                self.person.status,
                self.person.event_log.join("\n  ")
            );
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Teaches the L-shaped route (1,1) → (4,1) → (4,4) by teleop over iceoryx2, started and
    /// stopped by B0, and waits until it is learned (mode ready).
    pub fn teach_l_route(&mut self) {
        let (x1, y1) = centre(4, 1);
        let (x2, y2) = centre(4, 4);
        self.run(&format!(
            "press B0\n\
             wait-until mode teaching timeout 5s\n\
             wait 500ms\n\
             drive-to {x1} {y1} speed 0.25 tolerance 0.05\n\
             drive-to {x2} {y2} speed 0.25 tolerance 0.05\n\
             wait 500ms\n\
             press B0\n\
             wait-until learned timeout 120s\n\
             wait-until mode ready timeout 5s\n"
        ));
    }

    /// Stops the daemon (as SIGTERM does) and then the simulation; returns the simulation's
    /// report.
    pub fn stop(&mut self) -> hw_mocks::SimReport {
        if let Some(d) = self.daemon.take() {
            d.request_stop();
            d.join().unwrap();
        }
        self.sim.take().unwrap().shutdown().unwrap()
    }

    pub fn events_text(&self) -> String {
        self.person.event_log.join("\n")
    }
}

impl Drop for Rig {
    fn drop(&mut self) {
        if let Some(d) = self.daemon.take() {
            d.request_stop();
            let _ = d.join();
        }
        if let Some(s) = self.sim.take() {
            let _ = s.shutdown();
        }
    }
}

/// The person at the robot and at a terminal: teleop and control over iceoryx2, and the newest
/// status, plan and events.
pub struct Person {
    _node: ClientNode,
    /// The simulation's ground truth, to know how current a status is.
    pub truth: Option<hw_mocks::TruthReader>,
    pub control: ControlClient,
    pub watch: Watcher,
    pub teleop: TeleopSender,
    pub status: Status,
    pub plan: Option<Plan>,
    pub events: Vec<Event>,
    pub event_log: Vec<String>,
    pub responses: Vec<(String, Response)>,
    /// Every mode seen, in order (deduplicated).
    pub modes: Vec<diag::Mode>,
    pub learned: bool,
    pub learn_failed: Option<String>,
    /// Every learning progress stage seen, in order (deduplicated).
    pub progress: Vec<diag::LearnStage>,
}

impl Person {
    pub fn new(ipc: &IpcSettings) -> Self {
        let node = ClientNode::new(ipc, "apprentice-test-person").unwrap();
        let wait = Duration::from_secs(10);
        let control = node.control(wait).unwrap();
        let watch = node.watch(wait).unwrap();
        let teleop = node.teleop(wait).unwrap();
        Self {
            _node: node,
            truth: None,
            control,
            watch,
            teleop,
            status: Status::default(),
            plan: None,
            events: Vec::new(),
            event_log: Vec::new(),
            responses: Vec::new(),
            modes: Vec::new(),
            learned: false,
            learn_failed: None,
            progress: Vec::new(),
        }
    }

    /// Takes what was published until the status describes the simulated moment the world
    /// stands at (within two status periods), or 1 s of real time passed: the daemon's
    /// threads work in real time behind the lockstep world.
    pub fn catch_up(&mut self) {
        let Some(truth) = self.truth.clone() else {
            self.refresh();
            return;
        };
        let start = Instant::now();
        loop {
            self.refresh();
            let t = u64::try_from(truth.snapshot().t.as_millis()).unwrap();
            if self.status.uptime_ms + STATUS_LAG_MS >= t
                || start.elapsed() > Duration::from_secs(1)
            {
                return;
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    }

    /// Takes everything published since the last look.
    pub fn refresh(&mut self) {
        for s in self.watch.statuses().unwrap() {
            if self.modes.last() != Some(&s.mode) {
                self.modes.push(s.mode);
            }
            self.status = s;
        }
        if let Some(p) = self.watch.latest_progress().unwrap()
            && self.progress.last() != Some(&p.stage)
        {
            self.progress.push(p.stage);
        }
        if let Some(p) = self.watch.latest_plan().unwrap() {
            self.plan = Some(p);
        }
        for e in self.watch.events().unwrap() {
            if e.kind == diag::EventKind::Learn {
                if e.text.starts_with("learned") {
                    self.learned = true;
                } else if e.text.starts_with("learning failed") {
                    self.learn_failed = Some(e.text.clone());
                }
            }
            self.event_log.push(format!(
                "{:>7} {:<8} {}",
                e.uptime_ms,
                e.kind.as_str(),
                e.text
            ));
            self.events.push(e);
        }
    }

    pub fn events_text_contains(&self, text: &str) -> bool {
        self.events.iter().any(|e| e.text.contains(text))
    }

    pub fn saw_event(&self, kind: diag::EventKind, contains: &str) -> bool {
        self.events
            .iter()
            .any(|e| e.kind == kind && e.text.contains(contains))
    }
}

/// `block 3,4` → (3, 4).
fn cell_arg(s: Option<&str>) -> Result<diag::Cell, String> {
    let s = s.ok_or("a cell C,R is needed")?;
    let (c, r) = s
        .split_once(',')
        .ok_or_else(|| format!("'{s}' is not C,R"))?;
    Ok(diag::Cell::new(
        c.trim().parse().map_err(|e| format!("{s}: {e}"))?,
        r.trim().parse().map_err(|e| format!("{s}: {e}"))?,
    ))
}

pub fn request_of(words: &str) -> Result<Request, String> {
    let mut w = words.split_whitespace();
    Ok(match w.next() {
        Some("teach") => Request::Teach,
        Some("stop") => Request::Stop,
        Some("auto") => Request::Auto,
        Some("halt") => Request::Halt,
        Some("reset") => Request::Reset,
        Some("status") => Request::Status,
        Some("block") => Request::Block(cell_arg(w.next())?),
        Some("unblock") => Request::Unblock(cell_arg(w.next())?),
        Some("load") => Request::LoadModel(w.next().ok_or("a path is needed")?.to_owned()),
        other => return Err(format!("unknown control command {other:?}")),
    })
}

impl hw_mocks::Operator for Person {
    fn teleop(&mut self, v: f64, omega: f64) -> Result<(), String> {
        self.teleop
            .send(v as f32, omega as f32)
            .map(|_| ())
            .map_err(|e| e.to_string())
    }

    /// The daemon services requests on its timer while the world is held, so waiting for the
    /// answer here does not deadlock; a refusal fails the scenario.
    fn control(&mut self, command: &str) -> Result<(), String> {
        let request = request_of(command)?;
        let r = self
            .control
            .request(&request, Duration::from_secs(10))
            .map_err(|e| e.to_string())?;
        self.responses.push((command.to_owned(), r.clone()));
        match r.error {
            None => Ok(()),
            Some(code) => Err(format!("refused ({}): {}", code.as_str(), r.message)),
        }
    }

    fn condition(&mut self, condition: &str) -> Result<bool, String> {
        self.catch_up();
        // `event TEXT`: an event whose text contains TEXT was published.
        if let Some(text) = condition.strip_prefix("event ") {
            return Ok(self.events_text_contains(text));
        }
        let s = &self.status;
        let mut w = condition.split_whitespace();
        Ok(match (w.next(), w.next(), w.next()) {
            (Some("mode"), Some(m), None) => s.mode.as_str() == m,
            (Some("mode-not"), Some(m), None) => s.mode.as_str() != m,
            (Some("halted"), Some(reason), None) => {
                s.mode == diag::Mode::Halted && s.halt_reason.is_some_and(|r| r.as_str() == reason)
            }
            (Some("replans"), Some(">="), Some(n)) => {
                s.replans >= n.parse::<u32>().map_err(|e| e.to_string())?
            }
            (Some("localised"), None, None) => s.pose.quality == diag::PoseQuality::Fused,
            // The daemon's own idea of the robot's cell.
            (Some("daemon-cell"), Some(c), None) => {
                s.pose.quality == diag::PoseQuality::Fused && s.cell == Some(cell_arg(Some(c))?)
            }
            (Some("learned"), None, None) => {
                if let Some(f) = &self.learn_failed {
                    return Err(f.clone());
                }
                self.learned
            }
            _ => return Err(format!("unknown condition '{condition}'")),
        })
    }
}

/// The cell of a truth pose.
pub fn cell_of(t: &hw_mocks::Truth) -> Option<Cell> {
    t.cell
}

/// One Kobuki exchange read back from a capture: a feedback frame the daemon received and the
/// Base Control commands it sent before the next one.
#[derive(Debug, Clone)]
pub struct Exchange {
    pub t: Duration,
    pub bumper: u8,
    pub cliff: u8,
    pub wheel_drop: u8,
    /// (speed mm/s, radius mm) of the Base Control commands answering this frame.
    pub commands: Vec<(i16, i16)>,
}

/// Reads a Kobuki capture (`kobuki.apcap`) into exchanges.
pub fn kobuki_exchanges(path: &Path) -> Vec<Exchange> {
    use apprentice::capture::{Reader, RecordKind};
    use apprentice::kobuki::{Command, CommandDecoder, FeedbackDecoder};
    let file = std::fs::File::open(path).unwrap();
    let mut r = Reader::new(std::io::BufReader::new(file)).unwrap();
    let (mut fb, mut cmd) = (FeedbackDecoder::new(), CommandDecoder::new());
    let mut out: Vec<Exchange> = Vec::new();
    while let Some(rec) = r.next_record().unwrap() {
        let mut data = rec.data;
        match rec.kind {
            RecordKind::Rx => {
                while let Some(f) = fb.poll(&mut data) {
                    let b = f.basic.unwrap_or_default();
                    out.push(Exchange {
                        t: rec.t,
                        bumper: b.bumper.0,
                        cliff: b.cliff.0,
                        wheel_drop: b.wheel_drop.0,
                        commands: Vec::new(),
                    });
                }
            }
            RecordKind::Tx => {
                while let Some(c) = cmd.poll(&mut data) {
                    if let (Command::BaseControl(bc), Some(last)) = (c, out.last_mut()) {
                        last.commands.push((bc.speed, bc.radius));
                    }
                }
            }
            _ => {}
        }
    }
    out
}
