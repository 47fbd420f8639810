//! The top-level simulation: a world thread driving both devices on pseudo-terminals, and the
//! handles a host harness uses — device paths, the clock, ground truth, fault and base control,
//! the scenario runner and a clean shutdown.
//!
//! ```no_run
//! use hw_mocks::{Grid, Simulation};
//! let grid = Grid::new(0.0, 0.0, 6.0, 4.0, 12, 8).unwrap();
//! let sim = Simulation::builder(grid).seed(7).start().unwrap();
//! // open sim.kobuki_path() and sim.stargazer_path() like /dev/kobuki and /dev/stargazer,
//! // wrap sim.clock() in the daemon's clock, drive it ...
//! let report = sim.shutdown().unwrap();
//! println!("{:.1} s simulated", report.sim_time.as_secs_f64());
//! ```

mod engine;
mod gate;

use crate::clock::{SimClock, TimeMode};
use crate::fault::{DeviceId, Fault, FaultStats};
use crate::geometry::{Cell, Grid, Pose};
use crate::kobuki::{Button, KobukiConfig, KobukiStats, Side};
use crate::link::LinkStats;
use crate::scenario::{Operator, Scenario, ScenarioError, ScenarioReport};
use crate::stargazer::{DeadZone, Params, StarGazerConfig, StarGazerStats};
use crate::truth::{SimEvent, TrackPoint, Truth};
use apprentice_protocol::{kobuki, stargazer};
use core::fmt;
use gate::Gate;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Sender, channel};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::Duration;

/// The simulation's fixed tick: the Kobuki's 50 Hz feedback period.
pub const TICK: Duration = Duration::from_millis(20);

/// Real-time bounds of the lockstep (fast mode).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Lockstep {
    /// Longest wait for the host to read a StarGazer sentence before the Kobuki frame goes out.
    pub read_timeout: Duration,
    /// Longest wait for the host's Base Control after a feedback frame. A host that misses
    /// three in a row is not waited for until it answers again.
    pub reply_timeout: Duration,
    /// Real time per tick when there is nothing to wait for (a stalled or unplugged base, a host
    /// that is not answering), so simulated time still passes at a pace the host can follow:
    /// 1 ms per 20 ms tick lets it notice a 100 ms stall within 5 ms of real time.
    pub idle_pace: Duration,
}

impl Default for Lockstep {
    fn default() -> Self {
        // Generous enough for a loaded two-core machine (a host answers in well under 1 ms when
        // it is scheduled); a host that stops answering costs three timeouts, then idle pace.
        Lockstep {
            read_timeout: Duration::from_millis(100),
            reply_timeout: Duration::from_millis(100),
            idle_pace: Duration::from_millis(1),
        }
    }
}

/// Why the simulation could not start or finish.
#[derive(Debug)]
pub enum SimError {
    /// A configuration value was refused; the text names it.
    Config(String),
    /// Setting up the devices or files failed.
    Io {
        /// What was being done.
        what: String,
        /// The error.
        error: std::io::Error,
    },
    /// The world thread is gone.
    Stopped,
    /// The world thread panicked (a bug in the simulation; the message says where).
    Panicked(String),
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::Config(m) => write!(f, "simulation configuration: {m}"),
            SimError::Io { what, error } => write!(f, "{what}: {error}"),
            SimError::Stopped => f.write_str("the simulation has stopped"),
            SimError::Panicked(m) => write!(f, "the simulation's world thread panicked: {m}"),
        }
    }
}

impl std::error::Error for SimError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            SimError::Io { error, .. } => Some(error),
            _ => None,
        }
    }
}

/// Something for the world thread to do at its next tick.
#[derive(Clone, Debug)]
pub(crate) enum Action {
    Press(Button),
    Input(u8, bool),
    Cliff(Side, bool),
    WheelDrop(Side, bool),
    Obstacle(Cell, bool),
    Place(Pose),
    Fault(DeviceId, Fault),
    Landmark(u32, bool),
    DeadZone(DeadZone),
    Note(usize, String),
}

impl Action {
    /// Whether the truth can differ once it applied (a scenario waits for those before it
    /// checks a condition).
    pub(crate) fn changes_world(&self) -> bool {
        !matches!(self, Action::Note(..))
    }
}

/// State shared by the world thread and the handles.
#[derive(Debug)]
pub(crate) struct Shared {
    pub(crate) truth: Mutex<Truth>,
    pub(crate) events: Mutex<Vec<SimEvent>>,
    pub(crate) track: Mutex<Vec<TrackPoint>>,
    pub(crate) obstacles: Mutex<Vec<Cell>>,
    pub(crate) gate: Gate,
    pub(crate) stop: AtomicBool,
    pub(crate) paused: AtomicBool,
    /// Actions sent and not yet applied (so a runner can tell when its actions took effect).
    pub(crate) pending_actions: AtomicU64,
    pub(crate) grid: Grid,
    /// One scenario runner at a time (they share the gate).
    pub(crate) runner: Mutex<()>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // Invariant: the shared values are plain data, valid even if a holder panicked.
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// Reads the ground truth (cheap to clone, usable from any thread).
#[derive(Clone, Debug)]
pub struct TruthReader {
    shared: Arc<Shared>,
}

impl TruthReader {
    /// The world after the latest tick.
    pub fn snapshot(&self) -> Truth {
        *lock(&self.shared.truth)
    }

    /// Everything that happened so far.
    pub fn events(&self) -> Vec<SimEvent> {
        lock(&self.shared.events).clone()
    }

    /// The true trajectory, one point per 100 ms.
    pub fn track(&self) -> Vec<TrackPoint> {
        lock(&self.shared.track).clone()
    }

    /// The blocked cells now.
    pub fn obstacles(&self) -> Vec<Cell> {
        lock(&self.shared.obstacles).clone()
    }

    /// The arena and grid.
    pub fn grid(&self) -> Grid {
        self.shared.grid
    }
}

/// Acts on the simulated world: the base's buttons, inputs and sensors, obstacles, the robot's
/// pose, faults. Actions apply at the next tick (or, from a scenario runner, at the tick the
/// world is paused at). Cheap to clone, usable from any thread.
#[derive(Clone, Debug)]
pub struct SimHandle {
    tx: Sender<Action>,
    shared: Arc<Shared>,
}

impl SimHandle {
    fn send(&self, action: Action) -> Result<(), SimError> {
        if self.shared.gate.closed.load(Ordering::Acquire) {
            return Err(SimError::Stopped);
        }
        let counted = action.changes_world();
        if counted {
            self.shared.pending_actions.fetch_add(1, Ordering::AcqRel);
        }
        self.tx.send(action).map_err(|_| {
            if counted {
                self.shared.pending_actions.fetch_sub(1, Ordering::AcqRel);
            }
            SimError::Stopped
        })
    }

    /// Presses a touch button (its bit is set for `button_press`, then cleared; presses queue).
    pub fn press(&self, button: Button) -> Result<(), SimError> {
        self.send(Action::Press(button))
    }

    /// Sets digital input `channel` (0–3), e.g. a mode switch.
    pub fn set_input(&self, channel: u8, on: bool) -> Result<(), SimError> {
        if channel > 3 {
            return Err(SimError::Config(format!(
                "digital input {channel} does not exist (the Kobuki has inputs 0–3)"
            )));
        }
        self.send(Action::Input(channel, on))
    }

    /// Sets a cliff sensor.
    pub fn set_cliff(&self, side: Side, on: bool) -> Result<(), SimError> {
        self.send(Action::Cliff(side, on))
    }

    /// Sets a wheel-drop sensor (`Centre` = both wheels).
    pub fn set_wheel_drop(&self, side: Side, on: bool) -> Result<(), SimError> {
        self.send(Action::WheelDrop(side, on))
    }

    /// Blocks or frees a cell.
    pub fn set_obstacle(&self, cell: Cell, on: bool) -> Result<(), SimError> {
        if !self.shared.grid.contains(cell) {
            return Err(SimError::Config(format!(
                "cell {cell} is outside the {}x{} grid",
                self.shared.grid.nx(),
                self.shared.grid.ny()
            )));
        }
        self.send(Action::Obstacle(cell, on))
    }

    /// Carries the robot to `pose`: the wheels do not turn (odometry does not know), the gyro
    /// sees the rotation, the StarGazer reports the new place.
    pub fn place(&self, pose: Pose) -> Result<(), SimError> {
        if ![pose.x, pose.y, pose.theta].iter().all(|v| v.is_finite()) {
            return Err(SimError::Config(format!("pose {pose:?} is not finite")));
        }
        self.send(Action::Place(pose))
    }

    /// [`SimHandle::place`] at `(x, y)` metres, heading `theta` radians: a person carries the
    /// robot to another start.
    pub fn place_robot(&self, x: f64, y: f64, theta: f64) -> Result<(), SimError> {
        self.place(Pose::new(x, y, theta))
    }

    /// Injects a fault into a device.
    pub fn fault(&self, device: DeviceId, fault: Fault) -> Result<(), SimError> {
        self.send(Action::Fault(device, fault))
    }

    /// Hides or shows a landmark (an occlusion).
    pub fn set_landmark_visible(&self, id: u32, visible: bool) -> Result<(), SimError> {
        self.send(Action::Landmark(id, visible))
    }

    /// Adds an area without a visible landmark.
    pub fn add_dead_zone(&self, zone: DeadZone) -> Result<(), SimError> {
        self.send(Action::DeadZone(zone))
    }

    pub(crate) fn note(&self, line: usize, text: String) -> Result<(), SimError> {
        self.send(Action::Note(line, text))
    }

    pub(crate) fn shared(&self) -> &Arc<Shared> {
        &self.shared
    }
}

/// One device's counters at the end.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct KobukiReport {
    /// The serial link.
    pub link: LinkStats,
    /// Faults applied.
    pub faults: FaultStats,
    /// What the base received.
    pub base: KobukiStats,
    /// The decoder of the host's bytes: garbage from the host shows in its counters.
    pub host: kobuki::Stats,
}

/// The StarGazer's counters at the end.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StarGazerReport {
    /// The serial link.
    pub link: LinkStats,
    /// Faults applied.
    pub faults: FaultStats,
    /// What the sensor did.
    pub sensor: StarGazerStats,
    /// Its parameters at the end (as in effect, after any SetEnd).
    pub params: Params,
    /// The decoder of the host's bytes.
    pub host: stargazer::Stats,
}

/// What a finished simulation reports.
#[derive(Clone, Debug)]
pub struct SimReport {
    /// Simulated time at the end.
    pub sim_time: Duration,
    /// Ticks run.
    pub ticks: u64,
    /// Real time the world thread ran.
    pub wall_time: Duration,
    /// The Kobuki's counters.
    pub kobuki: KobukiReport,
    /// The StarGazer's counters.
    pub stargazer: StarGazerReport,
    /// The world at the end.
    pub truth: Truth,
    /// Everything that happened.
    pub events: Vec<SimEvent>,
    /// The true trajectory.
    pub track: Vec<TrackPoint>,
    /// Capture files written (flushed and synced).
    pub captures: Vec<PathBuf>,
    /// Problems that did not stop the run (a capture that could not be written, a replug that
    /// failed).
    pub errors: Vec<String>,
}

impl SimReport {
    /// Simulated seconds per real second.
    pub fn speedup(&self) -> f64 {
        let wall = self.wall_time.as_secs_f64();
        if wall > 0.0 {
            self.sim_time.as_secs_f64() / wall
        } else {
            f64::INFINITY
        }
    }
}

/// Configures and starts a [`Simulation`].
#[derive(Clone, Debug)]
pub struct SimBuilder {
    grid: Grid,
    start: Option<Pose>,
    seed: u64,
    mode: TimeMode,
    device_dir: Option<PathBuf>,
    capture_dir: Option<PathBuf>,
    kobuki: KobukiConfig,
    stargazer: StarGazerConfig,
    lockstep: Lockstep,
    obstacles: Vec<Cell>,
    paused: bool,
}

impl SimBuilder {
    /// Where the robot starts (default: the arena's centre, heading +x).
    pub fn start_pose(mut self, pose: Pose) -> Self {
        self.start = Some(pose);
        self
    }

    /// The seed of every random choice (noise, outliers, faults, missed commands).
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Fast lockstep (default) or realtime.
    pub fn mode(mut self, mode: TimeMode) -> Self {
        self.mode = mode;
        self
    }

    /// The directory for the device paths `DIR/kobuki` and `DIR/stargazer` (created if
    /// missing). Default: a fresh directory under the system's temporary directory, removed at
    /// shutdown.
    pub fn device_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        self.device_dir = Some(dir.into());
        self
    }

    /// Records both directions of both devices into `DIR/kobuki.apcap` and
    /// `DIR/stargazer.apcap` (simulated-time stamps).
    pub fn capture_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        self.capture_dir = Some(dir.into());
        self
    }

    /// The base's behaviour.
    pub fn kobuki(mut self, cfg: KobukiConfig) -> Self {
        self.kobuki = cfg;
        self
    }

    /// The StarGazer's landmarks, mount and behaviour.
    pub fn stargazer(mut self, cfg: StarGazerConfig) -> Self {
        self.stargazer = cfg;
        self
    }

    /// Lockstep bounds (fast mode).
    pub fn lockstep(mut self, lockstep: Lockstep) -> Self {
        self.lockstep = lockstep;
        self
    }

    /// A cell blocked from the start.
    pub fn obstacle(mut self, cell: Cell) -> Self {
        self.obstacles.push(cell);
        self
    }

    /// Starts with the world paused at t = 0 until [`Simulation::resume`] or a scenario runs,
    /// so a host can open its ports before time moves.
    pub fn paused(mut self) -> Self {
        self.paused = true;
        self
    }

    /// Validates, creates the devices and starts the world thread.
    pub fn start(self) -> Result<Simulation, SimError> {
        self.kobuki.validate().map_err(SimError::Config)?;
        self.stargazer.validate().map_err(SimError::Config)?;
        for &c in &self.obstacles {
            if !self.grid.contains(c) {
                return Err(SimError::Config(format!(
                    "obstacle {c} is outside the {}x{} grid",
                    self.grid.nx(),
                    self.grid.ny()
                )));
            }
        }
        let (xmin, ymin, xmax, ymax) = self.grid.bounds();
        let start = self
            .start
            .unwrap_or(Pose::new((xmin + xmax) / 2.0, (ymin + ymax) / 2.0, 0.0));
        if ![start.x, start.y, start.theta]
            .iter()
            .all(|v| v.is_finite())
        {
            return Err(SimError::Config(format!(
                "start pose {start:?} is not finite"
            )));
        }
        let (device_dir, owns_dir) = match &self.device_dir {
            Some(d) => (d.clone(), false),
            None => (fresh_temp_dir(), true),
        };
        std::fs::create_dir_all(&device_dir).map_err(|error| SimError::Io {
            what: format!("creating the device directory {}", device_dir.display()),
            error,
        })?;
        if let Some(dir) = &self.capture_dir {
            std::fs::create_dir_all(dir).map_err(|error| SimError::Io {
                what: format!("creating the capture directory {}", dir.display()),
                error,
            })?;
        }
        let clock = SimClock::new(self.mode);
        let shared = Arc::new(Shared {
            truth: Mutex::new(Truth::default()),
            events: Mutex::new(Vec::new()),
            track: Mutex::new(Vec::new()),
            obstacles: Mutex::new(Vec::new()),
            gate: Gate::new(),
            stop: AtomicBool::new(false),
            paused: AtomicBool::new(self.paused),
            pending_actions: AtomicU64::new(0),
            grid: self.grid,
            runner: Mutex::new(()),
        });
        let (tx, rx) = channel();
        let kobuki_path = device_dir.join("kobuki");
        let stargazer_path = device_dir.join("stargazer");
        let engine = engine::Engine::new(engine::EngineSetup {
            grid: self.grid,
            start,
            seed: self.seed,
            clock: clock.clone(),
            lockstep: self.lockstep,
            kobuki: self.kobuki,
            stargazer: self.stargazer,
            kobuki_path: kobuki_path.clone(),
            stargazer_path: stargazer_path.clone(),
            capture_dir: self.capture_dir,
            obstacles: self.obstacles,
            actions: rx,
            shared: shared.clone(),
        })?;
        let thread = std::thread::Builder::new()
            .name("hw-mocks-world".into())
            .spawn(move || engine.run())
            .map_err(|error| SimError::Io {
                what: "starting the world thread".into(),
                error,
            })?;
        Ok(Simulation {
            handle: SimHandle {
                tx,
                shared: shared.clone(),
            },
            shared,
            clock,
            thread: Some(thread),
            kobuki_path,
            stargazer_path,
            device_dir,
            owns_dir,
        })
    }
}

fn fresh_temp_dir() -> PathBuf {
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    std::env::temp_dir().join(format!("hw-mocks-{}-{n}", std::process::id()))
}

/// A running simulation. Dropping it stops the world thread (use [`Simulation::shutdown`] to
/// get the report and the capture errors).
#[derive(Debug)]
pub struct Simulation {
    shared: Arc<Shared>,
    handle: SimHandle,
    clock: SimClock,
    thread: Option<JoinHandle<SimReport>>,
    kobuki_path: PathBuf,
    stargazer_path: PathBuf,
    device_dir: PathBuf,
    owns_dir: bool,
}

impl Simulation {
    /// A builder for the arena and grid `grid`.
    pub fn builder(grid: Grid) -> SimBuilder {
        SimBuilder {
            grid,
            start: None,
            seed: 0,
            mode: TimeMode::Fast,
            device_dir: None,
            capture_dir: None,
            kobuki: KobukiConfig::default(),
            stargazer: StarGazerConfig::default(),
            lockstep: Lockstep::default(),
            obstacles: Vec::new(),
            paused: false,
        }
    }

    /// The Kobuki's path (a symlink to its pseudo-terminal).
    pub fn kobuki_path(&self) -> &Path {
        &self.kobuki_path
    }

    /// The StarGazer's path.
    pub fn stargazer_path(&self) -> &Path {
        &self.stargazer_path
    }

    /// A device's path.
    pub fn device_path(&self, device: DeviceId) -> &Path {
        match device {
            DeviceId::Kobuki => &self.kobuki_path,
            DeviceId::StarGazer => &self.stargazer_path,
        }
    }

    /// The directory holding the device paths.
    pub fn device_dir(&self) -> &Path {
        &self.device_dir
    }

    /// The simulation's clock.
    pub fn clock(&self) -> SimClock {
        self.clock.clone()
    }

    /// Ground truth.
    pub fn truth(&self) -> TruthReader {
        TruthReader {
            shared: self.shared.clone(),
        }
    }

    /// The control handle.
    pub fn handle(&self) -> SimHandle {
        self.handle.clone()
    }

    /// Lets the world run: a world started [`SimBuilder::paused`], or held at the end of a
    /// scenario.
    pub fn resume(&self) {
        self.shared.paused.store(false, Ordering::Release);
        self.shared.gate.release();
    }

    /// Runs `scenario` on this thread, acting through the simulated base and `operator`.
    ///
    /// It starts at the current time (a paused world starts here), holds the world at each
    /// step's tick while the step acts — so `operator` must not block on the host: answer
    /// conditions from the latest status received — and returns with the world *held* at the
    /// tick where the last step ended (or failed). Then [`Simulation::resume`] lets it run on,
    /// another scenario continues from exactly there, and [`Simulation::shutdown`] stops it
    /// there, so the same seed and script give the same captures to the last byte.
    pub fn run_scenario(
        &self,
        scenario: &Scenario,
        operator: &mut dyn Operator,
    ) -> Result<ScenarioReport, ScenarioError> {
        // A second runner waits for the first: both would hold the same world.
        let _one_at_a_time = lock(&self.shared.runner);
        let start = self.truth().snapshot().t;
        self.shared.gate.arm(start);
        self.shared.paused.store(false, Ordering::Release);
        crate::scenario::run(scenario, &self.handle, &self.truth(), operator)
    }

    /// Stops the world, flushes and syncs the captures, removes the device paths, and reports.
    pub fn shutdown(mut self) -> Result<SimReport, SimError> {
        self.stop_thread()
    }

    fn stop_thread(&mut self) -> Result<SimReport, SimError> {
        self.shared.stop.store(true, Ordering::Release);
        self.shared.gate.release();
        let Some(thread) = self.thread.take() else {
            return Err(SimError::Stopped);
        };
        let result = thread.join().map_err(|p| {
            let msg = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            SimError::Panicked(msg)
        });
        self.clock.stop();
        self.shared.gate.close();
        if self.owns_dir {
            let _ = std::fs::remove_dir_all(&self.device_dir);
        }
        result
    }
}

impl Drop for Simulation {
    fn drop(&mut self) {
        if self.thread.is_some() {
            let _ = self.stop_thread();
        }
    }
}
