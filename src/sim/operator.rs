//! The scripted person's hands on the daemon: the hw-mocks [`Operator`] implemented over the
//! daemon's real iceoryx2 services — teleop on `apprentice/teleop`, control requests on the
//! request/response service, and the host conditions (`mode ready`, `goal-reached` …) answered
//! from the status and event streams.
//!
//! The simulated world is held while the operator is called, and the daemon's control loop
//! only moves when the world does, so nothing here waits for the daemon: teleop is published
//! and returns, control requests go to a worker thread whose answers are collected later (the
//! `ctl-answered` condition), and conditions read the newest status received.

use std::sync::mpsc::{Receiver, Sender, channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use hw_mocks::Operator;

use crate::diag::{
    Cell as DiagCell, ClientNode, Event, EventKind, IpcSettings, Mode, PoseQuality, Request,
    Response, Status, TeleopSender, Watcher,
};

/// How long (real time) to wait for the daemon's services to appear.
const OPEN_WAIT: Duration = Duration::from_secs(20);
/// How long (real time) the worker waits for the answer to one control request. The control
/// loop answers at its next frame, which the held world may delay by a scenario step.
const ANSWER_WAIT: Duration = Duration::from_secs(20);
/// A status this much older (simulated time) than the held world still counts as current: two
/// periods at the 50 Hz status rate the simulation configures.
const STATUS_LAG: Duration = Duration::from_millis(40);
/// The longest (real time) a condition waits for the status to catch up with the world.
const CATCH_UP_WAIT: Duration = Duration::from_secs(1);
/// The daemon's event text for a reached destination (`daemon::events`).
const GOAL_TEXT: &str = "destination reached";

/// What the operator saw of a drive: re-plans, bumps, reached goals.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DriveCounters {
    pub goals: u32,
    pub replan_events: u32,
    pub bumps: u32,
    /// The largest `Status::replans` seen.
    pub replans_status: u32,
}

/// The hw-mocks operator over the daemon's iceoryx2 services. Not `Send` (iceoryx2 ports):
/// build and use it on the thread that runs the scenarios.
pub struct DaemonOperator {
    teleop: TeleopSender,
    watcher: Watcher,
    status: Option<Status>,
    events: Vec<Event>,
    counters: DriveCounters,
    ctl_tx: Option<Sender<Request>>,
    ctl_rx: Receiver<(Request, Result<Response, String>)>,
    ctl_worker: Option<JoinHandle<()>>,
    ctl_sent: u32,
    ctl_answered: u32,
    /// The first refused or failed control request.
    ctl_failure: Option<String>,
    /// The simulation's ground truth: how far the world has got, to know how current a status is.
    truth: hw_mocks::TruthReader,
    _node: ClientNode,
}

impl DaemonOperator {
    /// Connects to the daemon's services in `ipc` (waiting for them to appear).
    pub fn connect(ipc: &IpcSettings, truth: hw_mocks::TruthReader) -> Result<Self, String> {
        let node = ClientNode::new(ipc, "apprentice-sim-operator")
            .map_err(|e| format!("operator: iceoryx2 node: {e}"))?;
        let teleop = node
            .teleop(OPEN_WAIT)
            .map_err(|e| format!("operator: teleop service: {e}"))?;
        let watcher = node
            .watch(OPEN_WAIT)
            .map_err(|e| format!("operator: status service: {e}"))?;
        let (ctl_tx, ctl_rx) = ctl_worker(ipc.clone())?;
        Ok(Self {
            teleop,
            watcher,
            status: None,
            events: Vec::new(),
            counters: DriveCounters::default(),
            ctl_tx: Some(ctl_tx),
            ctl_rx: ctl_rx.0,
            ctl_worker: Some(ctl_rx.1),
            ctl_sent: 0,
            ctl_answered: 0,
            ctl_failure: None,
            truth,
            _node: node,
        })
    }

    /// Reads what arrived: statuses, events, control answers.
    fn refresh(&mut self) -> Result<(), String> {
        let statuses = self
            .watcher
            .statuses()
            .map_err(|e| format!("status: {e}"))?;
        for s in statuses {
            self.counters.replans_status = self.counters.replans_status.max(s.replans);
            self.status = Some(s);
        }
        for e in self.watcher.events().map_err(|e| format!("events: {e}"))? {
            match e.kind {
                EventKind::Info if e.text == GOAL_TEXT => self.counters.goals += 1,
                EventKind::Replan if e.text.starts_with("re-planning") => {
                    self.counters.replan_events += 1;
                }
                EventKind::Bump => self.counters.bumps += 1,
                _ => {}
            }
            self.events.push(e);
        }
        while let Ok((request, answer)) = self.ctl_rx.try_recv() {
            self.ctl_answered += 1;
            let failure = match answer {
                Ok(r) if r.is_accepted() => None,
                Ok(r) => Some(format!("ctl {request}: refused: {}", r.message)),
                Err(e) => Some(format!("ctl {request}: {e}")),
            };
            if self.ctl_failure.is_none() {
                self.ctl_failure = failure;
            }
        }
        Ok(())
    }

    /// Reads what arrived until the status describes the simulated moment the world is held at
    /// (within [`STATUS_LAG`]), or [`CATCH_UP_WAIT`] of real time passed: the daemon's threads
    /// work in real time behind the lockstep world.
    fn catch_up(&mut self) -> Result<(), String> {
        let start = Instant::now();
        let lag = u64::try_from(STATUS_LAG.as_millis()).unwrap_or(u64::MAX);
        loop {
            self.refresh()?;
            let t = u64::try_from(self.truth.snapshot().t.as_millis()).unwrap_or(u64::MAX);
            let seen = self.status.map_or(0, |s| s.uptime_ms);
            if seen.saturating_add(lag) >= t || start.elapsed() > CATCH_UP_WAIT {
                return Ok(());
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    }

    /// The newest status (after reading what arrived).
    pub fn status(&mut self) -> Result<Option<Status>, String> {
        self.refresh()?;
        Ok(self.status)
    }

    /// The counters so far; [`DaemonOperator::reset_counters`] starts a new drive.
    pub fn counters(&mut self) -> Result<DriveCounters, String> {
        self.refresh()?;
        Ok(self.counters)
    }

    pub fn reset_counters(&mut self) -> Result<(), String> {
        self.refresh()?;
        self.counters = DriveCounters::default();
        Ok(())
    }

    /// Every event received, oldest first.
    pub fn events(&mut self) -> Result<&[Event], String> {
        self.refresh()?;
        Ok(&self.events)
    }

    /// The last few events, for a failure message.
    pub fn recent_events(&self, n: usize) -> String {
        let start = self.events.len().saturating_sub(n);
        self.events[start..]
            .iter()
            .map(|e| format!("[{} {}] {}", e.uptime_ms, e.kind, e.text))
            .collect::<Vec<_>>()
            .join("; ")
    }

    fn current(&self) -> Result<&Status, String> {
        self.status
            .as_ref()
            .ok_or_else(|| "no status received from the daemon yet".to_string())
    }

    /// A halted daemon cannot satisfy a waiting condition: fail now, naming the reason.
    fn not_halted(&self) -> Result<(), String> {
        let s = self.current()?;
        if s.mode == Mode::Halted {
            let reason = s
                .halt_reason
                .map_or("unknown".to_string(), |r| r.to_string());
            return Err(format!(
                "the daemon halted ({reason}); recent events: {}",
                self.recent_events(6)
            ));
        }
        Ok(())
    }
}

impl Drop for DaemonOperator {
    fn drop(&mut self) {
        self.ctl_tx = None;
        if let Some(h) = self.ctl_worker.take() {
            let _ = h.join();
        }
    }
}

type CtlAnswers = (
    Receiver<(Request, Result<Response, String>)>,
    JoinHandle<()>,
);

/// A thread owning a control client (its ports are not `Send`): sends each request it gets and
/// reports the answer.
fn ctl_worker(ipc: IpcSettings) -> Result<(Sender<Request>, CtlAnswers), String> {
    let (tx, rx) = channel::<Request>();
    let (ans_tx, ans_rx) = channel();
    let (ready_tx, ready_rx) = channel::<Result<(), String>>();
    let handle = std::thread::Builder::new()
        .name("sim-ctl".into())
        .spawn(move || {
            let client = ClientNode::new(&ipc, "apprentice-sim-ctl")
                .and_then(|n| n.control(OPEN_WAIT).map(|c| (n, c)));
            let (_node, client) = match client {
                Ok(c) => {
                    let _ = ready_tx.send(Ok(()));
                    c
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(format!("operator: control service: {e}")));
                    return;
                }
            };
            while let Ok(request) = rx.recv() {
                let answer = client
                    .request(&request, ANSWER_WAIT)
                    .map_err(|e| e.to_string());
                if ans_tx.send((request, answer)).is_err() {
                    return;
                }
            }
        })
        .map_err(|e| format!("operator: cannot start the control thread: {e}"))?;
    match ready_rx.recv() {
        Ok(Ok(())) => Ok((tx, (ans_rx, handle))),
        Ok(Err(e)) => {
            let _ = handle.join();
            Err(e)
        }
        Err(_) => Err("operator: the control thread died".into()),
    }
}

/// `block 3,4` → the request.
fn parse_request(command: &str) -> Result<Request, String> {
    let mut words = command.split_whitespace();
    let verb = words.next().unwrap_or("");
    let cell = |w: Option<&str>| -> Result<DiagCell, String> {
        let w = w.ok_or_else(|| format!("'{verb}' needs a cell C,R"))?;
        let (c, r) = w
            .split_once(',')
            .ok_or_else(|| format!("'{w}' is not a cell C,R"))?;
        let c: u16 = c.parse().map_err(|_| format!("'{w}': bad column"))?;
        let r: u16 = r.parse().map_err(|_| format!("'{w}': bad row"))?;
        Ok(DiagCell::from((c, r)))
    };
    let req = match verb {
        "status" => Request::Status,
        "teach" => Request::Teach,
        "stop" => Request::Stop,
        "auto" => Request::Auto,
        "halt" => Request::Halt,
        "reset" => Request::Reset,
        "block" => Request::Block(cell(words.next())?),
        "unblock" => Request::Unblock(cell(words.next())?),
        other => return Err(format!("unknown control command '{other}'")),
    };
    if let Some(extra) = words.next() {
        return Err(format!("unexpected '{extra}' after '{verb}'"));
    }
    Ok(req)
}

/// SIGINT or SIGTERM, once `apprentice sim` has installed the handlers: the running scenario
/// fails here, and the sim stops the daemon and the world and writes what it has, as after a
/// failed phase. (Without the handlers, as in the tests, nothing sets it.)
fn interrupted() -> Result<(), String> {
    match crate::daemon::stop::received_signal() {
        None => Ok(()),
        Some(sig) => Err(format!(
            "interrupted by {}",
            crate::daemon::stop::signal_name(sig)
        )),
    }
}

impl Operator for DaemonOperator {
    fn teleop(&mut self, v: f64, omega: f64) -> Result<(), String> {
        interrupted()?;
        #[allow(clippy::cast_possible_truncation)] // the wire carries f32
        self.teleop
            .send(v as f32, omega as f32)
            .map(|_| ())
            .map_err(|e| format!("teleop: {e}"))
    }

    fn control(&mut self, command: &str) -> Result<(), String> {
        interrupted()?;
        let request = parse_request(command)?;
        let tx = self
            .ctl_tx
            .as_ref()
            .ok_or_else(|| "the control thread is gone".to_string())?;
        tx.send(request)
            .map_err(|_| "the control thread is gone".to_string())?;
        self.ctl_sent += 1;
        Ok(())
    }

    fn condition(&mut self, condition: &str) -> Result<bool, String> {
        interrupted()?;
        self.catch_up()?;
        let mut words = condition.split_whitespace();
        match (words.next(), words.next()) {
            // `mode ready`: the daemon reports that mode. A failed learning run cannot become
            // Ready: say so instead of timing out.
            (Some("mode"), Some(name)) => {
                let want = Mode::from_name(&name.to_ascii_lowercase())
                    .ok_or_else(|| format!("unknown mode '{name}'"))?;
                let Some(s) = self.status else {
                    return Ok(false);
                };
                if want != Mode::Halted {
                    self.not_halted()?;
                }
                if want == Mode::Ready
                    && s.mode != Mode::Ready
                    && s.learning == crate::diag::LearnState::Failed
                {
                    return Err(format!(
                        "learning failed; recent events: {}",
                        self.recent_events(6)
                    ));
                }
                Ok(s.mode == want)
            }
            // Both ports up and the pose fused with StarGazer fixes.
            (Some("localised"), None) => {
                let Some(s) = self.status else {
                    return Ok(false);
                };
                Ok(s.serial.kobuki.connected
                    && s.serial.stargazer.connected
                    && s.pose.quality == PoseQuality::Fused)
            }
            // The daemon's estimate puts the robot in cell C,R.
            (Some("daemon-cell"), Some(cell)) => {
                let want = parse_request(&format!("block {cell}"))?;
                let Request::Block(want) = want else {
                    return Err(format!("bad cell '{cell}'"));
                };
                Ok(self
                    .status
                    .is_some_and(|s| s.pose.quality == PoseQuality::Fused && s.cell == Some(want)))
            }
            (Some("goal-reached"), None) => {
                if self.counters.goals > 0 {
                    return Ok(true);
                }
                self.not_halted()?;
                Ok(false)
            }
            (Some("ctl-answered"), None) => {
                if let Some(f) = &self.ctl_failure {
                    return Err(f.clone());
                }
                Ok(self.ctl_answered == self.ctl_sent)
            }
            _ => Err(format!(
                "unknown host condition '{condition}' (expected mode NAME, localised, \
                 daemon-cell C,R, goal-reached, ctl-answered)"
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_words_become_requests() {
        assert_eq!(parse_request("auto"), Ok(Request::Auto));
        assert_eq!(
            parse_request("unblock 5,4"),
            Ok(Request::Unblock(DiagCell::from((5, 4))))
        );
        assert!(parse_request("block").is_err());
        assert!(parse_request("block 5;4").is_err());
        assert!(parse_request("melt").is_err());
        assert!(parse_request("stop now").is_err());
    }
}
