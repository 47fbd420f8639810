//! The one error type of the diagnostics layer.

use std::fmt;
use std::time::Duration;

#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DiagError {
    /// The IPC settings cannot be used (bad prefix, root path, iceoryx2 config file).
    Settings(String),
    /// The iceoryx2 node could not be created.
    Node(String),
    /// A service could not be created or opened.
    Service {
        service: &'static str,
        reason: String,
    },
    /// A port could not be created or used.
    Port { what: &'static str, reason: String },
    /// No daemon serves this domain: its services did not appear within `waited`.
    NotRunning { domain: String, waited: Duration },
    /// The request was delivered but not answered within `waited`.
    NoAnswer { waited: Duration },
    /// The daemon went away (or dropped the request) before answering.
    Disconnected,
    /// A value does not fit the wire (e.g. an overlong path); nothing was sent.
    Encode(String),
    /// A payload from a peer does not decode.
    Decode(String),
}

impl fmt::Display for DiagError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Settings(m) => write!(f, "IPC settings: {m}"),
            Self::Node(m) => write!(f, "cannot create the iceoryx2 node: {m}"),
            Self::Service { service, reason } => write!(f, "service {service}: {reason}"),
            Self::Port { what, reason } => write!(f, "{what}: {reason}"),
            Self::NotRunning { domain, waited } => write!(
                f,
                "no apprentice daemon is reachable in {domain} (waited {:.1} s); is it running, as this user, with the same prefix?",
                waited.as_secs_f64()
            ),
            Self::NoAnswer { waited } => {
                write!(
                    f,
                    "the daemon did not answer within {:.1} s",
                    waited.as_secs_f64()
                )
            }
            Self::Disconnected => f.write_str("the daemon went away before answering"),
            Self::Encode(m) => write!(f, "cannot send: {m}"),
            Self::Decode(m) => write!(f, "received a malformed payload: {m}"),
        }
    }
}

impl std::error::Error for DiagError {}

impl DiagError {
    /// Whether this means "the daemon is not there" (the clients' exit code 69).
    pub fn is_unreachable(&self) -> bool {
        matches!(
            self,
            Self::NotRunning { .. } | Self::NoAnswer { .. } | Self::Disconnected
        )
    }

    pub(crate) fn port(what: &'static str, e: impl fmt::Debug) -> Self {
        Self::Port {
            what,
            reason: format!("{e:?}"),
        }
    }
}
