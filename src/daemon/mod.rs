//! The daemon shell: serial ports, threads, clock, persistence, systemd and iceoryx2.
//!
//! ```text
//!             ┌────────────── control (SCHED_FIFO when allowed; tokio current-thread) ───────┐
//! /dev/kobuki ┤ feedback → odometry → localiser → inputs → mode machine → executor/relay →    │
//!             │ Base Control, every 20 ms frame; StarGazer bytes → session → localiser       │
//! /dev/star…  ┤ (no allocation, no logging, no locks that wait, no disk, no IPC)             │
//!             └──┬──────────────┬──────────────┬───────────────┬──────────────────────────────┘
//!       requests, teleop   samples        plan requests     events, replies, status (try_lock)
//!                │              ▼              ▼               ▼
//!               ipc ◄──────  recorder ──►  learner ──►  planner        supervisor (systemd)
//!       (iceoryx2 endpoint)  (demos/*.csv) (model.json)  (re-plans)    (READY, WATCHDOG)
//! ```
//!
//! While the serial capture is on (`[capture] enabled`, `ctl capture on|off`) the control thread
//! also copies its serial traffic to the capture thread (`captures/*.apcap`), as it sends
//! samples to the recorder: `try_send`, never waiting.
//!
//! [`Daemon::start`] builds everything from a validated [`Config`] and an injected [`Clock`]
//! — the monotonic clock for `apprentice run`, the simulator's for `apprentice sim` and the
//! end-to-end tests — so the very same code runs on the robot and in simulation.

pub mod capture;
pub mod clock;
pub mod control_thread;
pub mod controller;
pub mod convert;
pub mod events;
pub mod health;
pub mod ipc_thread;
pub mod learner;
pub mod logging;
pub mod messages;
pub mod planner;
pub mod realtime;
pub mod recorder;
pub mod serial;
pub mod setup;
pub mod state_dir;
pub mod stop;
pub mod supervisor;
pub mod timing;

use std::fmt;
use std::sync::atomic::AtomicBool;
use std::sync::mpsc::{SyncSender, sync_channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

pub use clock::{Clock, MonotonicClock, SharedClock, SimulatedClock};
pub use health::Health;
pub use state_dir::StateDir;
pub use stop::StopSignal;

use crate::config::Config;
use crate::control::mode::Device;
use crate::diag::{EventKind, IpcSettings};
use controller::{Controller, ControllerSetup, Links};
use messages::{CaptureMsg, LearnerMsg, PlannerMsg, RecorderMsg, ToIpc};
use serial::PortSpec;

/// How the daemon is started.
pub struct DaemonOptions {
    pub config: Config,
    pub clock: SharedClock,
    /// Stops the daemon when requested (and, for `apprentice run`, on SIGTERM/SIGINT).
    pub stop: StopSignal,
    /// Try SCHED_FIFO for the control thread and lock memory.
    pub realtime: bool,
    /// The iceoryx2 node name (`iox2 node list`).
    pub node_name: String,
}

impl DaemonOptions {
    pub fn new(config: Config, clock: SharedClock) -> Self {
        Self {
            config,
            clock,
            stop: StopSignal::new(),
            realtime: false,
            node_name: "apprentice-daemon".to_owned(),
        }
    }
}

/// Why the daemon could not start or finish.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DaemonError {
    /// The configuration cannot be used (exit 78).
    Config(String),
    /// The state directory cannot be used.
    State(String),
    /// The iceoryx2 services cannot be created.
    Ipc(String),
    /// A thread could not start or died.
    Thread(String),
}

impl fmt::Display for DaemonError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DaemonError::Config(m) => write!(f, "configuration: {m}"),
            DaemonError::State(m) | DaemonError::Ipc(m) | DaemonError::Thread(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for DaemonError {}

/// What start-up found and did, for the log and for callers.
#[derive(Debug, Clone, Default)]
pub struct StartReport {
    pub domain: String,
    pub recovered: Vec<recorder::Recovered>,
    pub warnings: Vec<String>,
    /// A model file was found and is being loaded.
    pub loading_model: bool,
}

/// A running daemon.
pub struct Daemon {
    stop: StopSignal,
    ipc_stop: StopSignal,
    health: Arc<Health>,
    state: StateDir,
    report: StartReport,
    control: Option<JoinHandle<Result<(), String>>>,
    recorder: Option<(SyncSender<RecorderMsg>, JoinHandle<()>)>,
    capture: Option<(SyncSender<CaptureMsg>, JoinHandle<()>)>,
    learner: Option<(SyncSender<LearnerMsg>, JoinHandle<()>)>,
    planner: Option<(SyncSender<PlannerMsg>, JoinHandle<()>)>,
    ipc: Option<(SyncSender<ToIpc>, JoinHandle<()>)>,
    supervisor: Option<JoinHandle<()>>,
}

fn spawn<T: Send + 'static>(
    name: &str,
    f: impl FnOnce() -> T + Send + 'static,
) -> Result<JoinHandle<T>, DaemonError> {
    std::thread::Builder::new()
        .name(name.to_owned())
        .spawn(f)
        .map_err(|e| DaemonError::Thread(format!("cannot start the {name} thread: {e}")))
}

impl Daemon {
    /// Checks the state directory (recovering a demonstration a crash left), creates the
    /// iceoryx2 services, starts every thread and, if there is one, loads the last good model.
    pub fn start(opts: DaemonOptions) -> Result<Daemon, DaemonError> {
        let c = &opts.config;
        let mut report = StartReport {
            warnings: c.warnings(),
            ..StartReport::default()
        };
        report.warnings.extend(setup::unused_key_warnings(c));
        let grid = c
            .grid()
            .map_err(|e| DaemonError::Config(format!("arena/grid: {e}")))?;
        // The learner works on the same grid: one mapping of poses to cells.
        let learn_grid = grid.learn_grid();
        let localizer = setup::localizer(c).map_err(DaemonError::Config)?;
        let state = StateDir::new(&c.state.dir);
        state.create().map_err(DaemonError::State)?;
        for p in state.remove_stale_temporaries() {
            report.warnings.push(format!(
                "removed {} left by an interrupted write (the model itself is whole)",
                p.display()
            ));
        }
        for r in recorder::recover(&state.demos()) {
            match r {
                Ok(r) => report.recovered.push(r),
                Err(e) => report.warnings.push(e),
            }
        }
        if opts.realtime
            && let Err(e) = realtime::lock_memory()
        {
            report
                .warnings
                .push(format!("memory not locked: {e}; running without mlockall"));
        }

        let (ipc_tx, ipc_rx) = sync_channel::<ToIpc>(1024);
        let (control_tx, control_rx) = sync_channel(64);
        let (reply_tx, reply_rx) = sync_channel(16);
        let (rec_tx, rec_rx) = sync_channel(4096);
        let (learn_tx, learn_rx) = sync_channel(8);
        let (plan_tx, plan_rx) = sync_channel(64);
        let (cap_tx, cap_rx) = sync_channel(CAPTURE_QUEUE);
        let capture_on = Arc::new(AtomicBool::new(c.capture.enabled));
        let capture_counters = Arc::new(capture::Counters::default());
        let status: controller::StatusSlot = Arc::new(Mutex::new(crate::diag::Status::default()));
        let health = Arc::new(Health::default());
        let ipc_stop = StopSignal::new();

        // The services first: without them nobody could see or control the daemon.
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let ipc_setup = ipc_thread::IpcSetup {
            settings: c.ipc.clone(),
            grid: convert::grid_size(&grid),
            node_name: opts.node_name.clone(),
            status_period: c.status_period(),
            clock: opts.clock.clone(),
            stop: ipc_stop.clone(),
            health: health.clone(),
        };
        let ipc_links = ipc_thread::IpcLinks {
            rx: ipc_rx,
            control: control_tx,
            learner: learn_tx.clone(),
            status: status.clone(),
            capture: capture::CaptureSwitch {
                on: capture_on.clone(),
                tx: cap_tx.clone(),
                dir: state.captures(),
                counters: capture_counters.clone(),
            },
        };
        let ipc_handle = spawn("apprentice-ipc", move || {
            ipc_thread::run(ipc_setup, ipc_links, ready_tx)
        })?;
        match ready_rx.recv_timeout(Duration::from_secs(30)) {
            Ok(Ok(domain)) => report.domain = domain,
            Ok(Err(e)) => {
                let _ = ipc_handle.join();
                return Err(DaemonError::Ipc(format!(
                    "cannot create the iceoryx2 services ({}): {e}",
                    describe_ipc(&c.ipc)
                )));
            }
            Err(_) => {
                ipc_stop.request();
                return Err(DaemonError::Ipc(
                    "the iceoryx2 services did not come up within 30 s".into(),
                ));
            }
        }

        let mut daemon = Daemon {
            stop: opts.stop.clone(),
            ipc_stop: ipc_stop.clone(),
            health: health.clone(),
            state: state.clone(),
            report,
            control: None,
            recorder: None,
            capture: None,
            learner: None,
            planner: None,
            ipc: Some((ipc_tx.clone(), ipc_handle)),
            supervisor: None,
        };

        let rec_setup = recorder::RecorderSetup {
            demos: state.demos(),
            flush_interval: c.flush_interval().min(Duration::from_secs(1)),
        };
        let rec_links = recorder::RecorderLinks {
            rx: rec_rx,
            learner: learn_tx.clone(),
            control: reply_tx.clone(),
            ipc: ipc_tx.clone(),
        };
        daemon.recorder = Some((
            rec_tx.clone(),
            spawn("apprentice-rec", move || {
                recorder::run(rec_setup, rec_links)
            })?,
        ));

        // The capture thread always runs: `ctl capture on` may start a recording at any time.
        let cap_setup = capture::CaptureSetup {
            dir: state.captures(),
            max_file_bytes: c.capture.max_file_mb.saturating_mul(1 << 20),
            keep_files: usize::try_from(c.capture.keep_files).unwrap_or(usize::MAX),
            kobuki_port: c.kobuki.port.clone(),
            stargazer_port: c.stargazer.port.clone(),
            origin_unix_ns: origin_unix_ns(opts.clock.now()),
        };
        let cap_links = capture::CaptureLinks {
            rx: cap_rx,
            ipc: ipc_tx.clone(),
            counters: capture_counters.clone(),
        };
        daemon.capture = Some((
            cap_tx.clone(),
            spawn("apprentice-cap", move || capture::run(cap_setup, cap_links))?,
        ));
        let capture_tap = capture::Tap::new(cap_tx, capture_on, capture_counters);

        let learn_setup = learner::LearnerSetup {
            grid: learn_grid,
            options: setup::learn_options(c),
            clean: crate::learn::clean::CleanOptions::default(),
            state: state.clone(),
            stop: opts.stop.clone(),
        };
        let learn_links = learner::LearnerLinks {
            rx: learn_rx,
            control: reply_tx.clone(),
            planner: plan_tx.clone(),
            ipc: ipc_tx.clone(),
        };
        daemon.learner = Some((
            learn_tx.clone(),
            spawn("apprentice-learn", move || {
                learner::run(learn_setup, learn_links)
            })?,
        ));

        let plan_links = planner::PlannerLinks {
            rx: plan_rx,
            control: reply_tx,
            ipc: ipc_tx.clone(),
        };
        daemon.planner = Some((
            plan_tx.clone(),
            spawn("apprentice-plan", move || planner::run(grid, plan_links))?,
        ));

        {
            let (h, s) = (health.clone(), ipc_stop.clone());
            daemon.supervisor = Some(spawn("apprentice-super", move || supervisor::run(h, s))?);
        }

        if state.model().exists() {
            daemon.report.loading_model = true;
            let _ = learn_tx.send(LearnerMsg::LoadAtStart {
                path: state.model(),
            });
        }

        let now = opts.clock.now();
        let ctl = Controller::new(
            ControllerSetup {
                grid,
                executor: c.executor_params(),
                teleop: c.teleop_params(),
                mode_switch: c.mode_switch(),
                buttons_enabled: c.buttons.enabled,
                localizer,
                stream_timeout: c.kobuki_stream_timeout(),
                record_period: c.record_period(),
                status_period: c.status_period(),
                stargazer: crate::stargazer::SessionConfig::default(),
            },
            Links {
                commands: control_rx,
                replies: reply_rx,
                ipc: ipc_tx,
                recorder: rec_tx,
                learner: learn_tx,
                planner: plan_tx,
                status,
            },
            now,
        );
        let thread_setup = control_thread::ControlThreadSetup {
            kobuki: PortSpec {
                device: Device::Kobuki,
                path: c.kobuki.port.clone(),
                baud: c.kobuki.baud,
            },
            stargazer: PortSpec {
                device: Device::StarGazer,
                path: c.stargazer.port.clone(),
                baud: c.stargazer.baud,
            },
            backoff: c.reconnect_backoff(),
            clock: opts.clock.clone(),
            stop: opts.stop.clone(),
            health,
            realtime: opts.realtime,
            capture: Some(capture_tap),
        };
        daemon.control = Some(spawn("apprentice-ctl", move || {
            control_thread::run(ctl, thread_setup)
        })?);
        Ok(daemon)
    }

    pub fn report(&self) -> &StartReport {
        &self.report
    }

    pub fn stop_signal(&self) -> StopSignal {
        self.stop.clone()
    }

    pub fn health(&self) -> Arc<Health> {
        self.health.clone()
    }

    pub fn state_dir(&self) -> &StateDir {
        &self.state
    }

    /// Asks the daemon to stop (as SIGTERM does).
    pub fn request_stop(&self) {
        self.stop.request();
    }

    /// Waits until the daemon stops, then shuts it down in order: the control loop (its last
    /// frame stops the base), the recorder (the open demonstration is finished and synced),
    /// the learner and the planner, and last the services, so the final events get out.
    pub fn join(mut self) -> Result<(), DaemonError> {
        let mut result = Ok(());
        if let Some(h) = self.control.take() {
            match h.join() {
                Ok(Ok(())) => {}
                Ok(Err(e)) => result = Err(DaemonError::Thread(e)),
                Err(_) => {
                    result = Err(DaemonError::Thread("the control thread panicked".into()));
                }
            }
        }
        // Whatever ended the loop, the rest stops too.
        self.stop.request();
        if let Some((_, tx)) = self.ipc.as_ref().map(|(tx, _)| ((), tx.clone())) {
            let _ = tx.send(ToIpc::Text {
                kind: EventKind::Info,
                text: "stopping: base stopped (0/0), closing files".into(),
            });
        }
        if let Some((tx, h)) = self.recorder.take() {
            let _ = tx.send(RecorderMsg::Shutdown);
            let _ = h.join();
        }
        // After the control thread: its last bytes (the stop frame) are in the capture.
        if let Some((tx, h)) = self.capture.take() {
            let _ = tx.send(CaptureMsg::Shutdown);
            let _ = h.join();
        }
        if let Some((tx, h)) = self.learner.take() {
            let _ = tx.send(LearnerMsg::Shutdown);
            let _ = h.join();
        }
        if let Some((tx, h)) = self.planner.take() {
            let _ = tx.send(PlannerMsg::Shutdown);
            let _ = h.join();
        }
        self.ipc_stop.request();
        if let Some((tx, h)) = self.ipc.take() {
            drop(tx);
            let _ = h.join();
        }
        if let Some(h) = self.supervisor.take() {
            let _ = h.join();
        }
        result
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        if self.control.is_some() || self.ipc.is_some() {
            self.stop.request();
            self.ipc_stop.request();
        }
    }
}

/// Chunks the capture channel holds (256 bytes each; the two links make about 200 a second).
const CAPTURE_QUEUE: usize = 4096;

/// The wall-clock time at the daemon clock's zero, for the capture's header (0 if the clock is
/// before the epoch).
fn origin_unix_ns(now: Duration) -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .ok()
        .and_then(|wall| wall.checked_sub(now))
        .map_or(0, |o| u64::try_from(o.as_nanos()).unwrap_or(0))
}

fn describe_ipc(s: &IpcSettings) -> String {
    s.describe()
}

/// Starts the daemon and runs it until it is stopped.
pub fn run(opts: DaemonOptions) -> Result<(), DaemonError> {
    Daemon::start(opts)?.join()
}
