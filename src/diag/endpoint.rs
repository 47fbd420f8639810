//! The daemon's side of the services: one object, owned by one non-real-time IPC thread.
//!
//! iceoryx2 `ipc::Service` ports are not `Send`, so [`DaemonEndpoint`] is not either: create
//! it on the thread that will use it. A typical loop:
//!
//! ```no_run
//! # use apprentice::diag::{DaemonEndpoint, EndpointSettings, IpcSettings, GridSize, Response, Status};
//! # use std::time::Duration;
//! # fn snapshot() -> Status { Status::default() }
//! let mut ep = DaemonEndpoint::create(&EndpointSettings::new(IpcSettings::default()))?;
//! ep.set_grid(Some(GridSize::new(10, 10)));
//! loop {
//!     ep.wait(Duration::from_millis(50))?; // returns early when a client rings
//!     while let Some(incoming) = ep.take_request()? {
//!         // hand incoming.request() to the control loop; answer now or later
//!         incoming.respond(&Response::accepted("ok"))?;
//!     }
//!     if let Some(cmd) = ep.latest_teleop()? { /* feed the deadman */ }
//!     ep.publish_status(&snapshot())?;
//! }
//! # Ok::<(), apprentice::diag::DiagError>(())
//! ```

use super::domain::{self, IpcSettings};
use super::error::DiagError;
use super::payload::{
    ControlRequestPayload, ControlResponsePayload, EventPayload, LearnProgressPayload, PlanPayload,
    StatusPayload, TeleopPayload,
};
use super::services::{self, Access};
use super::types::{Event, GridSize, LearnProgress, Plan, Request, Response, Status, Teleop};
use super::validate::validate;
use iceoryx2::active_request::ActiveRequest;
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::server::Server;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::{Node, PlacementDefault, ZeroCopySend, ipc};
use std::fmt::Debug;
use std::time::Duration;

/// How the daemon's endpoint is set up.
#[derive(Debug, Clone)]
pub struct EndpointSettings {
    pub ipc: IpcSettings,
    /// The grid requests are checked against; `None` until a grid is known.
    pub grid: Option<GridSize>,
    /// The iceoryx2 node name (shown by `iox2 node list`).
    pub node_name: String,
    /// Creation attempts, with dead-node cleanup between them.
    pub attempts: u32,
}

impl EndpointSettings {
    pub fn new(ipc: IpcSettings) -> Self {
        Self {
            ipc,
            grid: None,
            node_name: "apprentice-daemon".into(),
            attempts: 5,
        }
    }
}

/// Counters of what the endpoint refused or lost, for the daemon's own status.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EndpointStats {
    pub requests: u64,
    pub rejected_requests: u64,
    pub teleop_received: u64,
    pub teleop_invalid: u64,
    pub status_published: u64,
}

/// Why [`DaemonEndpoint::wait`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// A client rang: a request or a teleop command is probably waiting.
    Notified,
    /// The timeout passed.
    Timeout,
    /// A signal interrupted the wait (the daemon's handler has run).
    Interrupted,
}

type ControlServer = Server<ipc::Service, ControlRequestPayload, (), ControlResponsePayload, ()>;
type ControlActive =
    ActiveRequest<ipc::Service, ControlRequestPayload, (), ControlResponsePayload, ()>;

/// The daemon's publishers, server and subscribers.
pub struct DaemonEndpoint {
    // Ports first: they are dropped before the services and the node.
    status: Publisher<ipc::Service, StatusPayload, ()>,
    plan: Publisher<ipc::Service, PlanPayload, ()>,
    learn: Publisher<ipc::Service, LearnProgressPayload, ()>,
    events: Publisher<ipc::Service, EventPayload, ()>,
    server: ControlServer,
    teleop: Subscriber<ipc::Service, TeleopPayload, ()>,
    wake: Listener<ipc::Service>,
    _services: Services,
    domain: String,
    grid: Option<GridSize>,
    stats: EndpointStats,
    node: Node<ipc::Service>,
}

struct Services {
    _status: services::StatusService,
    _plan: services::PlanService,
    _learn: services::LearnService,
    _events: services::EventsService,
    _control: services::ControlService,
    _teleop: services::TeleopService,
    _wake: services::WakeService,
}

impl DaemonEndpoint {
    /// Creates (or re-opens after a crash) every service and port. Fails if another daemon
    /// already serves this domain.
    pub fn create(settings: &EndpointSettings) -> Result<Self, DiagError> {
        let config = settings.ipc.to_iceoryx2()?;
        let domain = domain::describe(&config);
        let node = domain::create_node(&config, &settings.node_name)?;
        let n = settings.attempts.max(1);

        // Retried with dead-node cleanup in between: after a crash the dead daemon's node
        // still holds the services and their one-publisher/one-server slots.
        let s = domain::with_dead_node_cleanup(&node, n, || -> Result<Services, DiagError> {
            Ok(Services {
                _status: services::status(&node, Access::Create)?.created(services::STATUS)?,
                _plan: services::plan(&node, Access::Create)?.created(services::PLAN)?,
                _learn: services::learn(&node, Access::Create)?.created(services::LEARN)?,
                _events: services::events(&node, Access::Create)?.created(services::EVENTS)?,
                _control: services::control(&node, Access::Create)?.created(services::CONTROL)?,
                _teleop: services::teleop(&node, Access::Create)?.created(services::TELEOP)?,
                _wake: services::wake(&node, Access::Create)?.created(services::WAKE)?,
            })
        })?;

        let domain_ref = &domain;
        let busy = |what: &'static str| {
            move |e: &dyn Debug| DiagError::Port {
                what,
                reason: format!("{e:?} (is another apprentice daemon serving {domain_ref}?)"),
            }
        };
        let status = make(
            &node,
            n,
            || s._status.publisher_builder().create(),
            busy("status publisher"),
        )?;
        let plan = make(
            &node,
            n,
            || s._plan.publisher_builder().create(),
            busy("plan publisher"),
        )?;
        let learn = make(
            &node,
            n,
            || s._learn.publisher_builder().create(),
            busy("learn publisher"),
        )?;
        let events = make(
            &node,
            n,
            || s._events.publisher_builder().create(),
            busy("events publisher"),
        )?;
        let server = make(
            &node,
            n,
            || s._control.server_builder().create(),
            busy("control server"),
        )?;
        let teleop = make(
            &node,
            n,
            || s._teleop.subscriber_builder().create(),
            |e: &dyn Debug| DiagError::port("teleop subscriber", e),
        )?;
        let wake = make(
            &node,
            n,
            || s._wake.listener_builder().create(),
            |e: &dyn Debug| DiagError::port("wake listener", e),
        )?;
        tracing::info!(%domain, "diagnostics and control services up");
        Ok(Self {
            status,
            plan,
            learn,
            events,
            server,
            teleop,
            wake,
            _services: s,
            domain,
            grid: settings.grid,
            stats: EndpointStats::default(),
            node,
        })
    }

    /// "domain prefix P in ROOT", for log lines.
    pub fn domain(&self) -> &str {
        &self.domain
    }

    /// The grid block/unblock requests are checked against from now on.
    pub fn set_grid(&mut self, grid: Option<GridSize>) {
        self.grid = grid;
    }

    pub fn stats(&self) -> EndpointStats {
        self.stats
    }

    /// Sleeps until a client rings (after sending a request or a teleop command) or `timeout`
    /// passes. Also hands the retained status/plan/progress/events to subscribers that joined
    /// since the last publish, so a late `diag` gets them without waiting for a change.
    pub fn wait(&mut self, timeout: Duration) -> Result<Wake, DiagError> {
        self.update_connections();
        match self.wake.timed_wait(|_| {}, timeout) {
            Ok(0) => Ok(Wake::Timeout),
            Ok(_) => Ok(Wake::Notified),
            Err(ListenerWaitError::InterruptSignal) => Ok(Wake::Interrupted),
            Err(e) => Err(DiagError::port("wake listener", e)),
        }
    }

    fn update_connections(&self) {
        // A failure here only delays history delivery to a new subscriber; iceoryx2 logs it.
        let _ = self.status.update_connections();
        let _ = self.plan.update_connections();
        let _ = self.learn.update_connections();
        let _ = self.events.update_connections();
    }

    /// The next valid control request, or `None` when none is waiting. Invalid requests are
    /// answered with an error response here and never returned.
    pub fn take_request(&mut self) -> Result<Option<IncomingRequest>, DiagError> {
        loop {
            let Some(active) = self
                .server
                .receive()
                .map_err(|e| DiagError::port("control server", e))?
            else {
                return Ok(None);
            };
            self.stats.requests += 1;
            match validate(active.payload(), self.grid) {
                Ok(request) => {
                    tracing::debug!(%request, "control request");
                    return Ok(Some(IncomingRequest {
                        request,
                        active: Some(active),
                    }));
                }
                Err(rejection) => {
                    self.stats.rejected_requests += 1;
                    tracing::warn!(message = %rejection.message, "control request refused");
                    if let Err(e) = respond(&active, &rejection) {
                        tracing::warn!(error = %e, "could not answer a refused control request");
                    }
                }
            }
        }
    }

    /// The newest valid teleop command since the last call, if any. Commands with a
    /// non-finite velocity are dropped (and counted).
    pub fn latest_teleop(&mut self) -> Result<Option<Teleop>, DiagError> {
        let mut latest = None;
        while let Some(sample) = self
            .teleop
            .receive()
            .map_err(|e| DiagError::port("teleop subscriber", e))?
        {
            match Teleop::try_from(sample.payload()) {
                Ok(t) => {
                    self.stats.teleop_received += 1;
                    latest = Some(t);
                }
                Err(e) => {
                    self.stats.teleop_invalid += 1;
                    tracing::warn!(error = %e, "teleop command dropped");
                }
            }
        }
        Ok(latest)
    }

    /// Publishes a status snapshot (retained for late subscribers).
    pub fn publish_status(&mut self, status: &Status) -> Result<(), DiagError> {
        self.status
            .send_copy(StatusPayload::from(status))
            .map_err(|e| DiagError::port("status publisher", e))?;
        self.stats.status_published += 1;
        Ok(())
    }

    /// Publishes the current plan (retained). Fails without sending if it exceeds the wire.
    pub fn publish_plan(&mut self, plan: &Plan) -> Result<(), DiagError> {
        publish_in_place(&self.plan, "plan publisher", |p| {
            p.write(plan).map_err(|e| DiagError::Encode(e.0))
        })
    }

    /// Publishes learning progress (retained).
    pub fn publish_progress(&mut self, progress: &LearnProgress) -> Result<(), DiagError> {
        publish_in_place(&self.learn, "learn publisher", |p| {
            p.write(progress);
            Ok(())
        })
    }

    /// Publishes an event (the last few are retained). Text beyond the wire's 256 bytes is cut.
    pub fn publish_event(&mut self, event: &Event) -> Result<(), DiagError> {
        publish_in_place(&self.events, "events publisher", |p| {
            p.write(event);
            Ok(())
        })
    }

    /// The node, for the daemon's own dead-node housekeeping.
    pub fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }
}

fn make<T, E: Debug>(
    node: &Node<ipc::Service>,
    attempts: u32,
    create: impl FnMut() -> Result<T, E>,
    fail: impl Fn(&dyn Debug) -> DiagError,
) -> Result<T, DiagError> {
    domain::with_dead_node_cleanup(node, attempts, create).map_err(|e| fail(&e))
}

/// Loans a sample, default-initialises it in place (plans are too big for a stack), lets
/// `fill` write it and sends it.
fn publish_in_place<T: Debug + ZeroCopySend + PlacementDefault>(
    publisher: &Publisher<ipc::Service, T, ()>,
    what: &'static str,
    fill: impl FnOnce(&mut T) -> Result<(), DiagError>,
) -> Result<(), DiagError> {
    let mut sample = publisher
        .loan_uninit()
        .map_err(|e| DiagError::port(what, e))?;
    // SAFETY: the loaned chunk is aligned and sized for a `T`; placement_default initialises
    // every field, after which the sample holds a valid `T`.
    let mut sample = unsafe {
        T::placement_default(sample.payload_mut().as_mut_ptr());
        sample.assume_init()
    };
    fill(sample.payload_mut())?;
    sample.send().map_err(|e| DiagError::port(what, e))?;
    Ok(())
}

fn respond(active: &ControlActive, response: &Response) -> Result<(), DiagError> {
    let mut sample = active
        .loan_uninit()
        .map_err(|e| DiagError::port("control response", e))?;
    // SAFETY: as in `publish_in_place`.
    let mut sample = unsafe {
        ControlResponsePayload::placement_default(sample.payload_mut().as_mut_ptr());
        sample.assume_init()
    };
    sample.payload_mut().write(response);
    sample
        .send()
        .map_err(|e| DiagError::port("control response", e))
}

/// A validated control request waiting for its answer. It may be held (on the IPC thread)
/// while the control loop decides; dropping it unanswered answers `internal`.
pub struct IncomingRequest {
    request: Request,
    active: Option<ControlActive>,
}

impl IncomingRequest {
    pub fn request(&self) -> &Request {
        &self.request
    }

    /// Whether the client still waits (it gives up after its timeout).
    pub fn client_waiting(&self) -> bool {
        self.active.as_ref().is_some_and(|a| a.is_connected())
    }

    /// Sends the answer.
    pub fn respond(mut self, response: &Response) -> Result<(), DiagError> {
        match self.active.take() {
            Some(active) => respond(&active, response),
            None => Ok(()),
        }
    }
}

impl Drop for IncomingRequest {
    fn drop(&mut self) {
        if let Some(active) = self.active.take() {
            let r = Response::rejected(
                super::types::ErrorCode::Internal,
                format!(
                    "the daemon dropped the request {} without answering",
                    self.request
                ),
            );
            let _ = respond(&active, &r);
        }
    }
}

impl std::fmt::Debug for IncomingRequest {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("IncomingRequest")
            .field("request", &self.request)
            .finish()
    }
}
