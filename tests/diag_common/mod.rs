//! A fake daemon for the diagnostics tests: a thread that owns a real `DaemonEndpoint` (real
//! iceoryx2 over shared memory, in an isolated domain) and answers like a small mode machine.
#![allow(dead_code)]

use apprentice::diag::{
    Cell, DaemonEndpoint, EndpointSettings, EndpointStats, ErrorCode, Event, EventKind, GridSize,
    IpcSettings, LearnProgress, LearnStage, Mode, Plan, Request, Response, Status, Teleop,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How the fake daemon answers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Answering {
    /// Like the real mode machine.
    Normally,
    /// Takes requests and never answers them (a hung daemon).
    Never,
    /// Takes requests and drops them unanswered.
    Drop,
}

#[derive(Debug, Clone)]
pub struct FakeOptions {
    pub grid: GridSize,
    /// `None`: publish the status once at start only (to test history).
    pub status_period: Option<Duration>,
    pub answering: Answering,
    /// Added to every status seq, to tell two daemons apart.
    pub seq_base: u64,
}

impl Default for FakeOptions {
    fn default() -> Self {
        Self {
            grid: GridSize::new(10, 10),
            status_period: Some(Duration::from_millis(20)),
            answering: Answering::Normally,
            seq_base: 0,
        }
    }
}

#[derive(Debug, Default)]
pub struct Log {
    pub requests: Vec<Request>,
    pub teleop: Vec<Teleop>,
    pub stats: EndpointStats,
    pub last_status: Option<Status>,
}

pub struct FakeDaemon {
    pub settings: IpcSettings,
    stop: Arc<AtomicBool>,
    log: Arc<Mutex<Log>>,
    handle: Option<JoinHandle<()>>,
}

impl FakeDaemon {
    pub fn start(settings: IpcSettings, options: FakeOptions) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let log = Arc::new(Mutex::new(Log::default()));
        let (ready_tx, ready_rx) = mpsc::channel();
        let handle = {
            let (settings, stop, log) = (settings.clone(), stop.clone(), log.clone());
            std::thread::spawn(move || {
                // Ports are not Send: the endpoint is built on its own thread.
                let mut ep_settings = EndpointSettings::new(settings);
                ep_settings.grid = Some(options.grid);
                let ep = match DaemonEndpoint::create(&ep_settings) {
                    Ok(ep) => ep,
                    Err(e) => {
                        let _ = ready_tx.send(Err(e.to_string()));
                        return;
                    }
                };
                let _ = ready_tx.send(Ok(()));
                run(ep, options, &stop, &log);
            })
        };
        match ready_rx.recv_timeout(Duration::from_secs(20)) {
            Ok(Ok(())) => {}
            Ok(Err(e)) => panic!("fake daemon did not start: {e}"),
            Err(e) => panic!("fake daemon did not start: {e}"),
        }
        Self {
            settings,
            stop,
            log,
            handle: Some(handle),
        }
    }

    pub fn log(&self) -> MutexGuard<'_, Log> {
        self.log.lock().unwrap()
    }

    /// Polls `pred` on the log until it holds or `timeout` passes.
    pub fn wait_for(&self, timeout: Duration, pred: impl Fn(&Log) -> bool) -> bool {
        let start = Instant::now();
        while start.elapsed() < timeout {
            if pred(&self.log()) {
                return true;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        pred(&self.log())
    }
}

impl Drop for FakeDaemon {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
        // The test's clients were declared after the daemon, so they are gone already.
        remove_domain_leftovers(&self.settings);
    }
}

/// iceoryx2 keeps one small global management segment per domain in /dev/shm for good; with
/// a fresh domain per test they would pile up. Call once nothing uses the domain any more.
pub fn remove_domain_leftovers(settings: &IpcSettings) {
    let _ = settings.remove_isolated_leftovers();
}

struct World {
    status: Status,
    plan: Plan,
    grid: GridSize,
}

fn run(mut ep: DaemonEndpoint, options: FakeOptions, stop: &AtomicBool, log: &Mutex<Log>) {
    let start = Instant::now();
    let mut w = World {
        status: Status {
            seq: options.seq_base,
            ..Status::default()
        },
        plan: Plan {
            grid: Some(options.grid),
            revision: 1,
            path: vec![Cell::new(0, 0), Cell::new(1, 0), Cell::new(1, 1)],
            destination: Some(Cell::new(1, 1)),
            taught: vec![Cell::new(0, 0), Cell::new(1, 0), Cell::new(1, 1)],
            ..Plan::default()
        },
        grid: options.grid,
    };
    ep.publish_status(&w.status).unwrap();
    ep.publish_plan(&w.plan).unwrap();
    ep.publish_progress(&LearnProgress {
        stage: LearnStage::Succeeded,
        order: 3,
        iteration: 7,
        elapsed_ms: 420,
        message: "learned".into(),
    })
    .unwrap();
    ep.publish_event(&Event {
        uptime_ms: 0,
        kind: EventKind::Info,
        text: "fake daemon up".into(),
    })
    .unwrap();
    log.lock().unwrap().last_status = Some(w.status);
    let mut held = Vec::new();
    let mut last_status = Instant::now();
    while !stop.load(Ordering::SeqCst) {
        ep.wait(Duration::from_millis(5)).unwrap();
        while let Some(incoming) = ep.take_request().unwrap() {
            let request = incoming.request().clone();
            log.lock().unwrap().requests.push(request.clone());
            match options.answering {
                Answering::Normally => {
                    let response = handle(&mut w, &request);
                    incoming.respond(&response).unwrap();
                    let text = format!("{request}: {}", response.message);
                    ep.publish_event(&Event {
                        uptime_ms: start.elapsed().as_millis() as u64,
                        kind: EventKind::Control,
                        text,
                    })
                    .unwrap();
                    if matches!(request, Request::Block(_) | Request::Unblock(_)) {
                        ep.publish_plan(&w.plan).unwrap();
                    }
                }
                Answering::Never => held.push(incoming),
                Answering::Drop => drop(incoming),
            }
        }
        if let Some(t) = ep.latest_teleop().unwrap() {
            let mut l = log.lock().unwrap();
            l.teleop.push(t);
            w.status.teleop_active = true;
        }
        if let Some(period) = options.status_period
            && last_status.elapsed() >= period
        {
            last_status = Instant::now();
            w.status.seq += 1;
            w.status.uptime_ms = start.elapsed().as_millis() as u64;
            ep.publish_status(&w.status).unwrap();
            log.lock().unwrap().last_status = Some(w.status);
        }
        log.lock().unwrap().stats = ep.stats();
    }
}

fn handle(w: &mut World, request: &Request) -> Response {
    let mode = w.status.mode;
    let wrong = || Response::rejected(ErrorCode::WrongMode, format!("not in mode {mode}"));
    let to = |w: &mut World, m: Mode| {
        w.status.mode = m;
        w.status.halt_reason = None;
        Response::accepted(format!("mode {m}"))
    };
    match request {
        Request::Status => Response::accepted(format!("mode {mode}")),
        Request::CaptureOn => Response::accepted("serial capture on"),
        Request::CaptureOff => Response::accepted("serial capture off"),
        Request::Teach if matches!(mode, Mode::Idle | Mode::Ready) => to(w, Mode::Teaching),
        Request::Stop if matches!(mode, Mode::Teaching | Mode::Driving) => to(w, Mode::Ready),
        Request::Auto if mode == Mode::Ready => to(w, Mode::Driving),
        Request::Halt => {
            w.status.mode = Mode::Halted;
            w.status.halt_reason = Some(apprentice::diag::HaltReason::Operator);
            Response::accepted("halted")
        }
        Request::Reset if mode == Mode::Halted => to(w, Mode::Idle),
        Request::Block(c) => {
            debug_assert!(w.grid.contains(*c));
            if !w.plan.blocked.contains(c) {
                w.plan.blocked.push(*c);
            }
            w.plan.revision += 1;
            w.status.replans += 1;
            Response::accepted(format!("blocked {c}, re-planned"))
        }
        Request::Unblock(c) => match w.plan.blocked.iter().position(|b| b == c) {
            Some(i) => {
                w.plan.blocked.remove(i);
                w.plan.revision += 1;
                Response::accepted(format!("unblocked {c}"))
            }
            None => Response::rejected(ErrorCode::Failed, format!("{c} is not blocked")),
        },
        Request::LoadModel(path) => match std::fs::metadata(path) {
            Ok(_) => {
                w.status.model.loaded = true;
                to(w, Mode::Ready);
                Response::accepted(format!("loaded {path}"))
            }
            Err(e) => Response::rejected(ErrorCode::Failed, format!("cannot read {path}: {e}")),
        },
        _ => wrong(),
    }
}
