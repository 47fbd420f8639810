//! The service names and their quality-of-service settings, shared by the daemon (which
//! creates the services) and the clients (which only open them, so that a client without a
//! daemon learns so at once instead of creating an empty service).

use super::error::DiagError;
use super::payload::{
    ControlRequestPayload, ControlResponsePayload, EventPayload, LearnProgressPayload, PlanPayload,
    StatusPayload, TeleopPayload,
};
use iceoryx2::prelude::{Node, ServiceName, ZeroCopySend, ipc};
use iceoryx2::service::builder::event::EventOpenError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;
use iceoryx2::service::builder::request_response::RequestResponseOpenError;
use iceoryx2::service::port_factory::{event, publish_subscribe, request_response};
use std::fmt::Debug;

pub const STATUS: &str = "apprentice/status";
pub const PLAN: &str = "apprentice/plan";
pub const LEARN: &str = "apprentice/learn";
pub const EVENTS: &str = "apprentice/events";
pub const CONTROL: &str = "apprentice/control";
pub const TELEOP: &str = "apprentice/teleop";
/// Event service: clients ring it after a request or a teleop command so the daemon's IPC
/// thread wakes at once instead of at its next tick.
pub const WAKE: &str = "apprentice/wake";

/// Event ids on [`WAKE`].
pub const WAKE_CONTROL: usize = 1;
pub const WAKE_TELEOP: usize = 2;

/// Nodes that may hold one service: the daemon, a few `diag`/`ctl`/`teleop`, tools.
const MAX_NODES: usize = 32;

/// Events a late `diag` still sees.
pub const EVENT_HISTORY: usize = 16;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Access {
    /// The daemon: create, or open what a previous instance left behind.
    Create,
    /// A client: open only; a missing service means no daemon.
    Open,
}

/// Outcome of opening a service that may simply not be there yet.
pub(crate) enum Opened<T> {
    Ready(T),
    Missing,
}

struct PubSubQos {
    history: usize,
    buffer: usize,
    max_subscribers: usize,
    max_publishers: usize,
}

fn name(service: &'static str) -> Result<ServiceName, DiagError> {
    ServiceName::new(service).map_err(|e| DiagError::Service {
        service,
        reason: format!("invalid name: {e:?}"),
    })
}

fn pubsub<T: Debug + ZeroCopySend>(
    node: &Node<ipc::Service>,
    service: &'static str,
    qos: PubSubQos,
    access: Access,
) -> Result<Opened<publish_subscribe::PortFactory<ipc::Service, T, ()>>, DiagError> {
    let builder = node
        .service_builder(&name(service)?)
        .publish_subscribe::<T>()
        .history_size(qos.history)
        .subscriber_max_buffer_size(qos.buffer)
        .subscriber_max_borrowed_samples(2)
        .max_subscribers(qos.max_subscribers)
        .max_publishers(qos.max_publishers)
        .max_nodes(MAX_NODES)
        // A slow reader loses its oldest samples; the daemon never blocks on it.
        .enable_safe_overflow(true);
    let failed = |reason: String| DiagError::Service { service, reason };
    match access {
        Access::Create => builder.open_or_create().map(Opened::Ready).map_err(|e| {
            failed(format!(
                "cannot create or open: {e:?} (an older daemon version still running?)"
            ))
        }),
        Access::Open => match builder.open() {
            Ok(f) => Ok(Opened::Ready(f)),
            Err(PublishSubscribeOpenError::DoesNotExist) => Ok(Opened::Missing),
            Err(PublishSubscribeOpenError::IncompatibleTypes) => Err(failed(
                "the daemon speaks another payload version (update both to the same build)".into(),
            )),
            Err(e) => Err(failed(format!("cannot open: {e:?}"))),
        },
    }
}

pub(crate) type StatusService = publish_subscribe::PortFactory<ipc::Service, StatusPayload, ()>;
pub(crate) type PlanService = publish_subscribe::PortFactory<ipc::Service, PlanPayload, ()>;
pub(crate) type LearnService =
    publish_subscribe::PortFactory<ipc::Service, LearnProgressPayload, ()>;
pub(crate) type EventsService = publish_subscribe::PortFactory<ipc::Service, EventPayload, ()>;
pub(crate) type TeleopService = publish_subscribe::PortFactory<ipc::Service, TeleopPayload, ()>;
pub(crate) type ControlService = request_response::PortFactory<
    ipc::Service,
    ControlRequestPayload,
    (),
    ControlResponsePayload,
    (),
>;
pub(crate) type WakeService = event::PortFactory<ipc::Service>;

pub(crate) fn status(
    node: &Node<ipc::Service>,
    a: Access,
) -> Result<Opened<StatusService>, DiagError> {
    // Buffer 16: `diag --json` streams every sample even when it reads at a few Hz.
    let qos = PubSubQos {
        history: 1,
        buffer: 16,
        max_subscribers: 16,
        max_publishers: 1,
    };
    pubsub(node, STATUS, qos, a)
}

pub(crate) fn plan(node: &Node<ipc::Service>, a: Access) -> Result<Opened<PlanService>, DiagError> {
    // 120 kB a sample: keep the buffers small.
    let qos = PubSubQos {
        history: 1,
        buffer: 2,
        max_subscribers: 8,
        max_publishers: 1,
    };
    pubsub(node, PLAN, qos, a)
}

pub(crate) fn learn(
    node: &Node<ipc::Service>,
    a: Access,
) -> Result<Opened<LearnService>, DiagError> {
    let qos = PubSubQos {
        history: 1,
        buffer: 8,
        max_subscribers: 8,
        max_publishers: 1,
    };
    pubsub(node, LEARN, qos, a)
}

pub(crate) fn events(
    node: &Node<ipc::Service>,
    a: Access,
) -> Result<Opened<EventsService>, DiagError> {
    let qos = PubSubQos {
        history: EVENT_HISTORY,
        buffer: 2 * EVENT_HISTORY,
        max_subscribers: 16,
        max_publishers: 1,
    };
    pubsub(node, EVENTS, qos, a)
}

pub(crate) fn teleop(
    node: &Node<ipc::Service>,
    a: Access,
) -> Result<Opened<TeleopService>, DiagError> {
    // No history: a restarted daemon must never act on an old velocity command.
    let qos = PubSubQos {
        history: 0,
        buffer: 4,
        max_subscribers: 4,
        max_publishers: 8,
    };
    pubsub(node, TELEOP, qos, a)
}

pub(crate) fn control(
    node: &Node<ipc::Service>,
    a: Access,
) -> Result<Opened<ControlService>, DiagError> {
    let service = CONTROL;
    let builder = node
        .service_builder(&name(service)?)
        .request_response::<ControlRequestPayload, ControlResponsePayload>()
        // One daemon serves a domain; a second one fails to create its server.
        .max_servers(1)
        .max_clients(16)
        .max_nodes(MAX_NODES)
        .max_active_requests_per_client(2)
        .max_response_buffer_size(2)
        .max_loaned_requests(1)
        .max_borrowed_responses_per_pending_response(1)
        .enable_safe_overflow_for_requests(true)
        .enable_safe_overflow_for_responses(true)
        // Only requests the server can answer.
        .enable_fire_and_forget_requests(false);
    let failed = |reason: String| DiagError::Service { service, reason };
    match a {
        Access::Create => builder
            .open_or_create()
            .map(Opened::Ready)
            .map_err(|e| failed(format!("cannot create or open: {e:?}"))),
        Access::Open => match builder.open() {
            Ok(f) => Ok(Opened::Ready(f)),
            Err(RequestResponseOpenError::DoesNotExist) => Ok(Opened::Missing),
            Err(RequestResponseOpenError::IncompatibleRequestOrResponseType) => Err(failed(
                "the daemon speaks another payload version (update both to the same build)".into(),
            )),
            Err(e) => Err(failed(format!("cannot open: {e:?}"))),
        },
    }
}

pub(crate) fn wake(node: &Node<ipc::Service>, a: Access) -> Result<Opened<WakeService>, DiagError> {
    let service = WAKE;
    let builder = node
        .service_builder(&name(service)?)
        .event()
        .max_listeners(2)
        .max_notifiers(32)
        .max_nodes(MAX_NODES)
        .event_id_max_value(8);
    let failed = |reason: String| DiagError::Service { service, reason };
    match a {
        Access::Create => builder
            .open_or_create()
            .map(Opened::Ready)
            .map_err(|e| failed(format!("cannot create or open: {e:?}"))),
        Access::Open => match builder.open() {
            Ok(f) => Ok(Opened::Ready(f)),
            Err(EventOpenError::DoesNotExist) => Ok(Opened::Missing),
            Err(e) => Err(failed(format!("cannot open: {e:?}"))),
        },
    }
}

impl<T> Opened<T> {
    /// For the daemon, which creates: a missing service is impossible there.
    pub(crate) fn created(self, service: &'static str) -> Result<T, DiagError> {
        match self {
            Opened::Ready(v) => Ok(v),
            Opened::Missing => Err(DiagError::Service {
                service,
                reason: "vanished while being created".into(),
            }),
        }
    }
}
