//! Diagnostics and control over iceoryx2 shared memory: payload types and services.
//!
//! Services (all under `apprentice/`, see [`services`]):
//!
//! | service | pattern | payload | retained |
//! |---|---|---|---|
//! | `apprentice/status` | pub/sub | [`Status`] at ≥ 10 Hz | latest |
//! | `apprentice/plan` | pub/sub | [`Plan`] on change | latest |
//! | `apprentice/learn` | pub/sub | [`LearnProgress`] | latest |
//! | `apprentice/events` | pub/sub | [`Event`] | last 16 |
//! | `apprentice/control` | request/response | [`Request`] → [`Response`] | — |
//! | `apprentice/teleop` | pub/sub | [`Teleop`] | none |
//! | `apprentice/wake` | event | rung by clients after a request or teleop command | — |
//!
//! The daemon owns a [`DaemonEndpoint`] on one IPC thread; clients use [`ClientNode`].
//! Both take [`IpcSettings`], which select the iceoryx2 domain (prefix and root path).

pub mod cli_args;
pub mod client;
pub mod domain;
pub mod endpoint;
pub mod error;
pub mod payload;
pub mod services;
pub mod teleop_keys;
pub mod terminal;
pub mod types;
pub mod validate;
pub mod view;

pub use client::{ClientNode, ControlClient, TeleopSender, Watcher};
pub use domain::{IpcSettings, route_iceoryx2_logs_into_tracing};
pub use endpoint::{DaemonEndpoint, EndpointSettings, EndpointStats, IncomingRequest, Wake};
pub use error::DiagError;
pub use types::*;
