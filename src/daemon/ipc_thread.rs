//! The ipc thread: owns the iceoryx2 endpoint (its ports are not `Send`). It forwards valid
//! control requests and teleop to the control thread, answers them when the control thread
//! replies, publishes the status snapshot at the status rate, and turns everything the other
//! threads report into published events and log lines.

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::sync::mpsc::{Receiver, SyncSender, TryRecvError, TrySendError};
use std::time::{Duration, Instant};

use super::clock::SharedClock;
use super::controller::StatusSlot;
use super::convert;
use super::events::{Level, accepted, describe};
use super::health::Health;
use super::messages::{ControlEvent, LearnerMsg, ToControl, ToIpc};
use super::stop::StopSignal;
use crate::control::mode::{Command, Notice, Reply};
use crate::diag::{
    DaemonEndpoint, EndpointSettings, ErrorCode, Event, EventKind, GridSize, IncomingRequest,
    IpcSettings, Request, Response,
};

/// The longest the thread sleeps (real time) between looks at its inputs.
const MAX_WAIT: Duration = Duration::from_millis(20);
/// The shortest wait (a zero timeout means none to iceoryx2's listener).
const MIN_WAIT: Duration = Duration::from_micros(200);
/// A request whose client stopped waiting is dropped after this long.
const REQUEST_EXPIRY: Duration = Duration::from_secs(30);

pub struct IpcSetup {
    pub settings: IpcSettings,
    pub grid: GridSize,
    pub node_name: String,
    pub status_period: Duration,
    pub clock: SharedClock,
    pub stop: StopSignal,
    pub health: Arc<Health>,
}

pub struct IpcLinks {
    pub rx: Receiver<ToIpc>,
    pub control: SyncSender<ToControl>,
    pub learner: SyncSender<LearnerMsg>,
    pub status: StatusSlot,
    /// `ctl capture on|off`.
    pub capture: super::capture::CaptureSwitch,
}

struct Pending {
    request: IncomingRequest,
    since: Instant,
}

/// Creates the endpoint (reporting the outcome on `ready`), then serves until the stop.
pub fn run(
    setup: IpcSetup,
    links: IpcLinks,
    ready: std::sync::mpsc::Sender<Result<String, String>>,
) {
    let mut ep_settings = EndpointSettings::new(setup.settings.clone());
    ep_settings.grid = Some(setup.grid);
    ep_settings.node_name = setup.node_name.clone();
    let mut ep = match DaemonEndpoint::create(&ep_settings) {
        Ok(ep) => {
            let _ = ready.send(Ok(ep.domain().to_owned()));
            ep
        }
        Err(e) => {
            let _ = ready.send(Err(e.to_string()));
            return;
        }
    };
    setup.health.ipc_up.store(true, Ordering::Release);
    let mut s = Server {
        pending: HashMap::new(),
        awaiting_load: None,
        next_id: 0,
        started: Instant::now(),
        links,
        clock: setup.clock.clone(),
    };
    let mut next_status = Duration::ZERO;
    let mut published_failure = false;
    loop {
        setup.health.ipc.beat();
        if setup.stop.is_requested() {
            break;
        }
        let wait = setup.clock.sleep_for(next_status).min(MAX_WAIT);
        // A zero timeout would make iceoryx2 wait without one: look at least a moment.
        let result = ep.wait(wait.max(MIN_WAIT)).and_then(|_| s.serve(&mut ep));
        if let Err(e) = result {
            if !published_failure {
                tracing::error!(error = %e, "iceoryx2 endpoint failed; control requests are not served");
                published_failure = true;
            }
            std::thread::sleep(MAX_WAIT);
        }
        s.drain(&mut ep);
        let now = setup.clock.now();
        if now >= next_status {
            next_status = now + setup.status_period;
            let mut status = match s.links.status.lock() {
                Ok(g) => *g,
                Err(p) => *p.into_inner(),
            };
            // The capture's part comes from its own counters, not from the control thread.
            status.serial.capture = s.links.capture.status();
            let _ = ep.publish_status(&status);
        }
        s.expire();
    }
    // Let the last events (halt, shutting down) out before the ports close.
    s.drain(&mut ep);
    tracing::info!(domain = %ep.domain(), "diagnostics and control services down");
}

struct Server {
    pending: HashMap<u32, Pending>,
    /// An accepted `ctl load-model`: answered when the model has loaded (or failed to).
    awaiting_load: Option<IncomingRequest>,
    next_id: u32,
    started: Instant,
    links: IpcLinks,
    clock: SharedClock,
}

impl Server {
    fn serve(&mut self, ep: &mut DaemonEndpoint) -> Result<(), crate::diag::DiagError> {
        while let Some(incoming) = ep.take_request()? {
            self.request(incoming);
        }
        if let Some(t) = ep.latest_teleop()? {
            // A full channel means the control loop is behind; the next command replaces it.
            let _ = self.links.control.try_send(ToControl::Teleop {
                v: f64::from(t.v),
                omega: f64::from(t.omega),
            });
        }
        Ok(())
    }

    fn request(&mut self, incoming: IncomingRequest) {
        let request = incoming.request().clone();
        if let Request::CaptureOn | Request::CaptureOff = request {
            let msg = self.links.capture.set(request == Request::CaptureOn);
            tracing::info!(kind = "serial", "{msg}");
            let _ = incoming.respond(&Response::accepted(msg));
            return;
        }
        let Some(command) = convert::command(&request) else {
            // `status`: the snapshot travels with it (ctl also reads the status service).
            let s = match self.links.status.lock() {
                Ok(g) => *g,
                Err(p) => *p.into_inner(),
            };
            let msg = format!("mode {}", s.mode);
            let _ = incoming.respond(&Response::accepted(msg));
            return;
        };
        if let Request::LoadModel(path) = &request
            && let Err(e) = self
                .links
                .learner
                .try_send(LearnerMsg::StashLoad { path: path.into() })
        {
            let busy = matches!(e, TrySendError::Full(_));
            let _ = incoming.respond(&Response::rejected(
                if busy {
                    ErrorCode::Busy
                } else {
                    ErrorCode::Internal
                },
                "the learner is not taking requests now (learning?); try again",
            ));
            return;
        }
        self.next_id = self.next_id.wrapping_add(1);
        let id = self.next_id;
        match self
            .links
            .control
            .try_send(ToControl::Command { id, command })
        {
            Ok(()) => {
                tracing::debug!(%request, id, "control request forwarded");
                self.pending.insert(
                    id,
                    Pending {
                        request: incoming,
                        since: Instant::now(),
                    },
                );
            }
            Err(_) => {
                let _ = incoming.respond(&Response::rejected(
                    ErrorCode::Busy,
                    "the control loop is not taking requests now; try again",
                ));
            }
        }
    }

    /// Everything the other threads sent.
    fn drain(&mut self, ep: &mut DaemonEndpoint) {
        loop {
            let msg = match self.links.rx.try_recv() {
                Ok(m) => m,
                Err(TryRecvError::Empty | TryRecvError::Disconnected) => return,
            };
            match msg {
                ToIpc::Reply { id, reply } => self.reply(id, reply),
                ToIpc::Event(e) => {
                    self.on_control_event(&e);
                    if let Some(d) = describe(&e) {
                        self.publish(ep, d.kind, d.text, d.level);
                    }
                }
                ToIpc::Text { kind, text } => {
                    let level = match kind {
                        EventKind::Error | EventKind::Warning => Level::Warn,
                        _ => Level::Info,
                    };
                    if kind == EventKind::Model
                        && text.starts_with("model not loaded")
                        && let Some(r) = self.awaiting_load.take()
                    {
                        let _ = r.respond(&Response::rejected(ErrorCode::Failed, text.clone()));
                    }
                    self.publish(ep, kind, text, level);
                }
                ToIpc::Plan(p) => {
                    if let Err(e) = ep.publish_plan(&p) {
                        tracing::warn!(error = %e, "plan not published");
                    }
                }
                ToIpc::Progress(p) => {
                    let _ = ep.publish_progress(&p);
                }
            }
        }
    }

    fn on_control_event(&mut self, e: &ControlEvent) {
        let ControlEvent::Notice(n) = e else {
            return;
        };
        match n {
            Notice::ModelAdopted(crate::control::mode::ModelSource::Loaded) => {
                if let Some(r) = self.awaiting_load.take() {
                    let _ = r.respond(&Response::accepted("model loaded and adopted"));
                }
            }
            Notice::ModelLoadFailed(f) => {
                if let Some(r) = self.awaiting_load.take() {
                    let _ = r.respond(&Response::rejected(
                        ErrorCode::Failed,
                        format!("model not loaded: {f} [{}]", f.code()),
                    ));
                }
            }
            _ => {}
        }
    }

    fn reply(&mut self, id: u32, reply: Reply) {
        let Some(p) = self.pending.remove(&id) else {
            return;
        };
        match reply.outcome {
            Ok(()) if reply.command == Command::LoadModel => {
                // Answered when the model has loaded.
                if let Some(old) = self.awaiting_load.replace(p.request) {
                    let _ = old.respond(&Response::rejected(
                        ErrorCode::Busy,
                        "another load request replaced this one",
                    ));
                }
            }
            Ok(()) => {
                let _ = p
                    .request
                    .respond(&Response::accepted(accepted(reply.command)));
            }
            Err(why) => {
                let _ = p.request.respond(&Response::rejected(
                    convert::reject_code(why),
                    format!("{why} [{}]", why.code()),
                ));
            }
        }
    }

    fn publish(&mut self, ep: &mut DaemonEndpoint, kind: EventKind, text: String, level: Level) {
        match level {
            Level::Debug => tracing::debug!(kind = %kind, "{text}"),
            Level::Info => tracing::info!(kind = %kind, "{text}"),
            Level::Warn => tracing::warn!(kind = %kind, "{text}"),
        }
        if level == Level::Debug {
            return;
        }
        let event = Event {
            uptime_ms: u64::try_from(self.clock.now().as_millis()).unwrap_or(u64::MAX),
            kind,
            text,
        };
        let _ = ep.publish_event(&event);
    }

    fn expire(&mut self) {
        let stale: Vec<u32> = self
            .pending
            .iter()
            .filter(|(_, p)| p.since.elapsed() > REQUEST_EXPIRY && !p.request.client_waiting())
            .map(|(id, _)| *id)
            .collect();
        for id in stale {
            // Dropping answers `internal`.
            self.pending.remove(&id);
        }
        let _ = self.started;
    }
}
