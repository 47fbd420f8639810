//! The clients' side: `apprentice ctl`, `diag`, `teleop`, tests and tools.
//!
//! Clients never create a service: a missing service means no daemon, reported as
//! [`DiagError::NotRunning`] once the wait runs out. Like the daemon's, these ports are not
//! `Send`; use them on the thread that made them.

use super::domain::{self, IpcSettings};
use super::error::DiagError;
use super::payload::{
    ControlRequestPayload, ControlResponsePayload, EventPayload, LearnProgressPayload, PlanPayload,
    StatusPayload, TeleopPayload,
};
use super::services::{self, Access, Opened};
use super::types::{Event, LearnProgress, Plan, Request, Response, Status, Teleop};
use iceoryx2::port::client::Client;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::{EventId, Node, PlacementDefault, ipc};
use std::time::{Duration, Instant};

/// How often a client looks again for a service that is not there yet.
const OPEN_RETRY: Duration = Duration::from_millis(20);

/// One client process's iceoryx2 node; the factory for the client ports.
pub struct ClientNode {
    domain: String,
    node: Node<ipc::Service>,
}

impl ClientNode {
    /// `name` shows in `iox2 node list` (e.g. "apprentice-ctl").
    pub fn new(settings: &IpcSettings, name: &str) -> Result<Self, DiagError> {
        let config = settings.to_iceoryx2()?;
        let domain = domain::describe(&config);
        let node = domain::create_node(&config, name)?;
        Ok(Self { domain, node })
    }

    pub fn domain(&self) -> &str {
        &self.domain
    }

    /// Opens a service, waiting up to `wait` for the daemon to create it.
    fn open<T>(
        &self,
        wait: Duration,
        mut open: impl FnMut(&Node<ipc::Service>) -> Result<Opened<T>, DiagError>,
    ) -> Result<T, DiagError> {
        let start = Instant::now();
        loop {
            if let Opened::Ready(f) = open(&self.node)? {
                return Ok(f);
            }
            if start.elapsed() >= wait {
                return Err(DiagError::NotRunning {
                    domain: self.domain.clone(),
                    waited: wait,
                });
            }
            std::thread::sleep(OPEN_RETRY.min(wait.saturating_sub(start.elapsed())));
        }
    }

    /// A client for control requests.
    pub fn control(&self, wait: Duration) -> Result<ControlClient, DiagError> {
        let control = self.open(wait, |n| services::control(n, Access::Open))?;
        let wake = self.open(wait, |n| services::wake(n, Access::Open))?;
        let client = control
            .client_builder()
            .create()
            .map_err(|e| DiagError::port("control client", e))?;
        let notifier = wake
            .notifier_builder()
            .create()
            .map_err(|e| DiagError::port("wake notifier", e))?;
        Ok(ControlClient {
            client,
            notifier,
            domain: self.domain.clone(),
            _control: control,
            _wake: wake,
        })
    }

    /// Subscriptions to status, plan, learning progress and events.
    pub fn watch(&self, wait: Duration) -> Result<Watcher, DiagError> {
        let status = self.open(wait, |n| services::status(n, Access::Open))?;
        // The daemon creates all services together: once status is there, so are the rest.
        let rest = Duration::from_secs(1);
        let plan = self.open(rest, |n| services::plan(n, Access::Open))?;
        let learn = self.open(rest, |n| services::learn(n, Access::Open))?;
        let events = self.open(rest, |n| services::events(n, Access::Open))?;
        let sub = |e| DiagError::port("subscriber", e);
        Ok(Watcher {
            status: status.subscriber_builder().create().map_err(sub)?,
            plan: plan.subscriber_builder().create().map_err(sub)?,
            learn: learn.subscriber_builder().create().map_err(sub)?,
            events: events.subscriber_builder().create().map_err(sub)?,
            _services: (status, plan, learn, events),
        })
    }

    /// A teleop publisher.
    pub fn teleop(&self, wait: Duration) -> Result<TeleopSender, DiagError> {
        let teleop = self.open(wait, |n| services::teleop(n, Access::Open))?;
        let wake = self.open(wait, |n| services::wake(n, Access::Open))?;
        let publisher = teleop
            .publisher_builder()
            .create()
            .map_err(|e| DiagError::port("teleop publisher", e))?;
        let notifier = wake
            .notifier_builder()
            .create()
            .map_err(|e| DiagError::port("wake notifier", e))?;
        Ok(TeleopSender {
            publisher,
            notifier,
            seq: 0,
            _teleop: teleop,
            _wake: wake,
        })
    }
}

/// Sends control requests and waits for their answers.
pub struct ControlClient {
    client: Client<ipc::Service, ControlRequestPayload, (), ControlResponsePayload, ()>,
    notifier: Notifier<ipc::Service>,
    domain: String,
    _control: services::ControlService,
    _wake: services::WakeService,
}

impl ControlClient {
    /// Sends `request` and waits up to `timeout` for the answer. A request that does not fit
    /// the wire (an overlong path) is refused here and nothing is sent.
    pub fn request(&self, request: &Request, timeout: Duration) -> Result<Response, DiagError> {
        self.send_filled(
            |p| p.write(request).map_err(|e| DiagError::Encode(e.0)),
            timeout,
        )
    }

    /// The low-level form: `fill` writes the request payload in place. Lets tests and tools
    /// send what [`Request`] cannot express (unknown kinds, forged lengths).
    pub fn request_with(
        &self,
        fill: impl FnOnce(&mut ControlRequestPayload),
        timeout: Duration,
    ) -> Result<Response, DiagError> {
        self.send_filled(
            |p| {
                fill(p);
                Ok(())
            },
            timeout,
        )
    }

    fn send_filled(
        &self,
        fill: impl FnOnce(&mut ControlRequestPayload) -> Result<(), DiagError>,
        timeout: Duration,
    ) -> Result<Response, DiagError> {
        let mut request = self
            .client
            .loan_uninit()
            .map_err(|e| DiagError::port("control client", e))?;
        // SAFETY: the loaned chunk is aligned and sized for the payload; placement_default
        // initialises every field before `assume_init`.
        let mut request = unsafe {
            ControlRequestPayload::placement_default(request.payload_mut().as_mut_ptr());
            request.assume_init()
        };
        // On failure the loan is dropped unsent.
        fill(request.payload_mut())?;
        let pending = request
            .send()
            .map_err(|e| DiagError::port("control client", e))?;
        if pending.number_of_server_connections() == 0 {
            // The service exists (a client still holds it) but no daemon serves it.
            return Err(DiagError::NotRunning {
                domain: self.domain.clone(),
                waited: Duration::ZERO,
            });
        }
        // Best effort: without the ring the daemon still sees the request at its next tick.
        let _ = self
            .notifier
            .notify_with_custom_event_id(EventId::new(services::WAKE_CONTROL));

        let start = Instant::now();
        let mut pause = Duration::from_micros(20);
        loop {
            // Whether the server still holds the request, looked at *before* reading: it may
            // answer and let go between the two, and a gone server's answer is still there to
            // read. (Looked at after, a reply in that gap read as "went away".)
            let connected = pending.is_connected();
            if let Some(response) = pending
                .receive()
                .map_err(|e| DiagError::port("control response", e))?
            {
                return response
                    .payload()
                    .read()
                    .map_err(|e| DiagError::Decode(e.to_string()));
            }
            if !connected {
                return Err(DiagError::Disconnected);
            }
            if start.elapsed() >= timeout {
                return Err(DiagError::NoAnswer { waited: timeout });
            }
            // Spin briefly for the common sub-millisecond answer, then back off.
            std::thread::sleep(pause);
            pause = (pause * 2).min(Duration::from_millis(2));
        }
    }
}

/// Subscriptions to what the daemon publishes. Each getter drains what arrived since the
/// last call.
pub struct Watcher {
    status: Subscriber<ipc::Service, StatusPayload, ()>,
    plan: Subscriber<ipc::Service, PlanPayload, ()>,
    learn: Subscriber<ipc::Service, LearnProgressPayload, ()>,
    events: Subscriber<ipc::Service, EventPayload, ()>,
    _services: (
        services::StatusService,
        services::PlanService,
        services::LearnService,
        services::EventsService,
    ),
}

impl Watcher {
    /// Every status received since the last call, oldest first.
    pub fn statuses(&mut self) -> Result<Vec<Status>, DiagError> {
        let mut out = Vec::new();
        while let Some(s) = self
            .status
            .receive()
            .map_err(|e| DiagError::port("status", e))?
        {
            out.push(Status::try_from(s.payload()).map_err(|e| DiagError::Decode(e.to_string()))?);
        }
        Ok(out)
    }

    /// The newest status since the last call.
    pub fn latest_status(&mut self) -> Result<Option<Status>, DiagError> {
        Ok(self.statuses()?.pop())
    }

    /// Waits up to `timeout` for a status (a late subscriber gets the retained one).
    pub fn wait_status(&mut self, timeout: Duration) -> Result<Status, DiagError> {
        let start = Instant::now();
        loop {
            if let Some(s) = self.latest_status()? {
                return Ok(s);
            }
            if start.elapsed() >= timeout {
                return Err(DiagError::NoAnswer { waited: timeout });
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// The newest plan since the last call.
    pub fn latest_plan(&mut self) -> Result<Option<Plan>, DiagError> {
        let mut latest = None;
        while let Some(s) = self
            .plan
            .receive()
            .map_err(|e| DiagError::port("plan", e))?
        {
            latest = Some(
                s.payload()
                    .read()
                    .map_err(|e| DiagError::Decode(e.to_string()))?,
            );
        }
        Ok(latest)
    }

    /// The newest learning progress since the last call.
    pub fn latest_progress(&mut self) -> Result<Option<LearnProgress>, DiagError> {
        let mut latest = None;
        while let Some(s) = self
            .learn
            .receive()
            .map_err(|e| DiagError::port("learn", e))?
        {
            latest = Some(
                s.payload()
                    .read()
                    .map_err(|e| DiagError::Decode(e.to_string()))?,
            );
        }
        Ok(latest)
    }

    /// Every event since the last call, oldest first.
    pub fn events(&mut self) -> Result<Vec<Event>, DiagError> {
        let mut out = Vec::new();
        while let Some(s) = self
            .events
            .receive()
            .map_err(|e| DiagError::port("events", e))?
        {
            out.push(
                s.payload()
                    .read()
                    .map_err(|e| DiagError::Decode(e.to_string()))?,
            );
        }
        Ok(out)
    }
}

/// Publishes teleop commands.
pub struct TeleopSender {
    publisher: Publisher<ipc::Service, TeleopPayload, ()>,
    notifier: Notifier<ipc::Service>,
    seq: u32,
    _teleop: services::TeleopService,
    _wake: services::WakeService,
}

impl TeleopSender {
    /// Sends `v` (m/s) and `omega` (rad/s); returns the sequence number used. Non-finite
    /// values are refused here (the daemon would drop them anyway).
    pub fn send(&mut self, v: f32, omega: f32) -> Result<u32, DiagError> {
        if !v.is_finite() || !omega.is_finite() {
            return Err(DiagError::Encode(format!(
                "teleop v={v} omega={omega} is not finite"
            )));
        }
        self.seq = self.seq.wrapping_add(1);
        let cmd = Teleop {
            v,
            omega,
            seq: self.seq,
        };
        self.publisher
            .send_copy(TeleopPayload::from(cmd))
            .map_err(|e| DiagError::port("teleop publisher", e))?;
        let _ = self
            .notifier
            .notify_with_custom_event_id(EventId::new(services::WAKE_TELEOP));
        Ok(self.seq)
    }

    /// Sends a stop (0, 0).
    pub fn stop(&mut self) -> Result<u32, DiagError> {
        self.send(0.0, 0.0)
    }

    /// Publishes a raw payload, for tests of the daemon's input checks.
    #[doc(hidden)]
    pub fn send_raw(&mut self, payload: TeleopPayload) -> Result<(), DiagError> {
        self.publisher
            .send_copy(payload)
            .map_err(|e| DiagError::port("teleop publisher", e))?;
        Ok(())
    }
}
