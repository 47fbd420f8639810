//! Which iceoryx2 domain to use, node creation, dead-node cleanup and logging.
//!
//! A domain is an iceoryx2 `Config`: its `global.prefix` names every shared-memory object and
//! file, its root path holds the service and node files. The daemon and its clients must agree
//! on both; tests give every instance its own so they run in parallel.

use super::error::DiagError;
use iceoryx2::config::Config;
use iceoryx2::node::NodeCreationFailure;
use iceoryx2::prelude::{
    FileName, FilePath, LogLevel, Node, NodeBuilder, NodeName, Path as IoxPath, SemanticString,
    SignalHandlingMode, ipc, set_log_level,
};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

/// Longest Unix socket path (`sun_path` is 108 bytes with the terminating NUL).
const SOCKET_PATH_MAX: usize = 107;
/// What iceoryx2 appends to root + prefix for an event socket: a u128 in decimal and a suffix.
const SOCKET_NAME: usize = 39 + ".event".len();

/// Where the services live. Embeddable as the `[ipc]` table of the daemon configuration.
///
/// With nothing set, iceoryx2's built-in defaults are used (prefix `iox2_`, root
/// `/tmp/iceoryx2/`) — deliberately not iceoryx2's config-file lookup, which depends on the
/// working directory and would let a client started elsewhere miss the daemon.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IpcSettings {
    /// An iceoryx2 configuration file (`config/iceoryx2.toml` is the documented example).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iceoryx2_config: Option<PathBuf>,
    /// Overrides `global.prefix`: the domain name. Letters, digits, `-`, `_`, `.`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prefix: Option<String>,
    /// Overrides `global.root-path`: where iceoryx2 keeps its node and service files.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub root: Option<PathBuf>,
}

impl IpcSettings {
    /// Just a prefix on top of the defaults.
    pub fn with_prefix(prefix: impl Into<String>) -> Self {
        Self {
            prefix: Some(prefix.into()),
            ..Self::default()
        }
    }

    /// A domain no other instance uses: a unique prefix and a root in the temporary
    /// directory. For tests and `apprentice sim`.
    pub fn isolated(tag: &str) -> Self {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos());
        let tag: String = tag
            .chars()
            .filter(|c| c.is_ascii_alphanumeric())
            .take(6)
            .collect();
        // Short: iceoryx2 puts Unix sockets at root + prefix + a 39-digit id (108-byte limit).
        // The prefix alone separates domains; the root is shared by all isolated instances.
        let prefix = format!("ap_{tag}_{}_{n}_{:x}_", std::process::id(), nanos & 0xffff);
        let root = std::env::temp_dir().join("apx-iox2");
        Self {
            iceoryx2_config: None,
            prefix: Some(prefix),
            root: Some(root),
        }
    }

    /// Removes what iceoryx2 0.10 leaves of a domain after its last node has gone: the 16-byte
    /// node counter it keeps in `/dev/shm` per domain and never removes itself. A robot's one
    /// domain keeps one; every isolated domain (each `apprentice sim`, each test) would leave
    /// its own. Call it only for an [`IpcSettings::isolated`] domain of this process, once every
    /// node of it is dropped. `Ok(false)`: there was nothing to remove.
    pub fn remove_isolated_leftovers(&self) -> Result<bool, DiagError> {
        let config = self.to_iceoryx2()?;
        // SAFETY: iceoryx2 asks that no other process uses the domain. An isolated domain's
        // prefix holds this process's id, a counter and the clock, so only a client pointed at
        // it on purpose (`apprentice diag --prefix …` watching a sim) can share it. The segment
        // holds only the counter iceoryx2 draws node ids from (with the process id and the
        // time), opened while a node is created and not held: such a client keeps its node,
        // and a node created after the removal starts a new counter.
        unsafe { iceoryx2::testing::remove_global_mgmt_segment::<ipc::Service>(&config) }.map_err(
            |e| DiagError::Settings(format!("cannot remove the domain's leftovers: {e:?}")),
        )
    }

    /// A short human description, for messages ("prefix iox2_ in /tmp/iceoryx2/").
    pub fn describe(&self) -> String {
        match self.to_iceoryx2() {
            Ok(c) => describe(&c),
            Err(_) => format!("{self:?}"),
        }
    }

    /// The iceoryx2 configuration these settings describe.
    pub fn to_iceoryx2(&self) -> Result<Config, DiagError> {
        let mut config = match &self.iceoryx2_config {
            None => Config::default(),
            Some(file) => {
                let text = file.to_str().ok_or_else(|| {
                    DiagError::Settings(format!("iceoryx2_config {file:?} is not UTF-8"))
                })?;
                // Read it ourselves first: iceoryx2 only reports *that* it failed.
                let contents = std::fs::read_to_string(file).map_err(|e| {
                    DiagError::Settings(format!(
                        "cannot read iceoryx2 config {}: {e}",
                        file.display()
                    ))
                })?;
                if let Err(e) = toml::from_str::<toml::Table>(&contents) {
                    return Err(DiagError::Settings(format!(
                        "iceoryx2 config {} is not valid TOML: {e}",
                        file.display()
                    )));
                }
                let path = FilePath::new(text.as_bytes()).map_err(|e| {
                    DiagError::Settings(format!(
                        "iceoryx2_config {text:?} is not a usable path: {e:?}"
                    ))
                })?;
                Config::from_file(&path).map_err(|e| {
                    DiagError::Settings(format!(
                        "iceoryx2 config {}: {e:?} (unknown key or bad value; see config/iceoryx2.toml)",
                        file.display()
                    ))
                })?
            }
        };
        if let Some(prefix) = &self.prefix {
            if prefix.is_empty()
                || !prefix
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
            {
                return Err(DiagError::Settings(format!(
                    "prefix {prefix:?}: use only letters, digits, '-', '_' and '.'"
                )));
            }
            config.global.prefix = FileName::new(prefix.as_bytes()).map_err(|e| {
                DiagError::Settings(format!("prefix {prefix:?} is not a valid file name: {e:?}"))
            })?;
        }
        if let Some(root) = &self.root {
            let mut text = root
                .to_str()
                .ok_or_else(|| DiagError::Settings(format!("root {root:?} is not UTF-8")))?
                .to_owned();
            if !text.starts_with('/') {
                return Err(DiagError::Settings(format!(
                    "root {text:?} must be an absolute path"
                )));
            }
            if !text.ends_with('/') {
                text.push('/');
            }
            let path = IoxPath::new(text.as_bytes()).map_err(|e| {
                DiagError::Settings(format!("root {text:?} is not a usable path: {e:?}"))
            })?;
            config.global.set_root_path(&path);
        }
        let socket_path =
            config.global.root_path().len() + config.global.prefix.len() + SOCKET_NAME;
        if socket_path > SOCKET_PATH_MAX {
            return Err(DiagError::Settings(format!(
                "root {} with prefix {} is too long: iceoryx2's socket paths would be {socket_path} bytes, Unix allows {SOCKET_PATH_MAX}",
                config.global.root_path(),
                config.global.prefix
            )));
        }
        Ok(config)
    }
}

/// "prefix P in ROOT".
pub fn describe(config: &Config) -> String {
    format!(
        "domain prefix {} in {}",
        config.global.prefix,
        config.global.root_path()
    )
}

/// Creates a node that installs no signal handlers (the daemon and the clients handle
/// SIGINT/SIGTERM themselves; iceoryx2's handler has kept processes from exiting).
pub(crate) fn create_node(config: &Config, name: &str) -> Result<Node<ipc::Service>, DiagError> {
    let node_name =
        NodeName::new(name).map_err(|e| DiagError::Node(format!("node name {name:?}: {e:?}")))?;
    ensure_root_exists(config)?;
    NodeBuilder::new()
        .name(&node_name)
        .config(config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| DiagError::Node(node_failure(e, config)))
}

fn node_failure(e: NodeCreationFailure, config: &Config) -> String {
    match e {
        NodeCreationFailure::InsufficientPermissions => format!(
            "insufficient permissions in {} (run as the daemon's user)",
            config.global.root_path()
        ),
        other => format!("{other:?} ({})", describe(config)),
    }
}

/// iceoryx2 creates its directories below the root, but a custom root itself must exist.
fn ensure_root_exists(config: &Config) -> Result<(), DiagError> {
    let root = std::path::Path::new(config.global.root_path().to_string().as_str()).to_owned();
    std::fs::create_dir_all(&root).map_err(|e| {
        DiagError::Settings(format!(
            "cannot create the iceoryx2 root {}: {e}",
            root.display()
        ))
    })
}

/// Runs `create` until it succeeds, cleaning up dead nodes between attempts: after a crash
/// or `kill -9`, the dead process still holds its ports (a publisher slot of a one-publisher
/// service, say) until some node notices it is dead and removes its resources.
pub(crate) fn with_dead_node_cleanup<T, E: std::fmt::Debug>(
    node: &Node<ipc::Service>,
    attempts: u32,
    mut create: impl FnMut() -> Result<T, E>,
) -> Result<T, E> {
    let mut attempt = 1;
    loop {
        match create() {
            Ok(v) => return Ok(v),
            Err(e) if attempt >= attempts => return Err(e),
            Err(e) => {
                tracing::debug!(attempt, error = ?e, "creation failed, cleaning up dead nodes and retrying");
                let cleaned = node.blocking_cleanup_dead_nodes(Duration::from_millis(100));
                tracing::debug!(?cleaned, "dead-node cleanup");
                std::thread::sleep(Duration::from_millis(20 * u64::from(attempt)));
                attempt += 1;
            }
        }
    }
}

/// Lets iceoryx2's own messages through to `tracing` at the level `tracing` currently lets
/// through (iceoryx2 filters before the `tracing` subscriber sees anything). The messages
/// arrive with target `iceoryx2_bb_loggers::tracing`. Call after installing the subscriber.
pub fn route_iceoryx2_logs_into_tracing() {
    use tracing::level_filters::LevelFilter;
    let level = match LevelFilter::current() {
        LevelFilter::OFF => LogLevel::Fatal,
        LevelFilter::ERROR => LogLevel::Error,
        LevelFilter::WARN => LogLevel::Warn,
        LevelFilter::INFO => LogLevel::Info,
        LevelFilter::DEBUG => LogLevel::Debug,
        _ => LogLevel::Trace,
    };
    set_log_level(level);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefix_and_root_override_the_defaults() {
        let s = IpcSettings {
            prefix: Some("robot_a_".into()),
            root: Some("/tmp/x/y".into()),
            ..IpcSettings::default()
        };
        let c = s.to_iceoryx2().unwrap();
        assert_eq!(c.global.prefix.to_string(), "robot_a_");
        assert_eq!(c.global.root_path().to_string(), "/tmp/x/y/");
        let d = IpcSettings::default().to_iceoryx2().unwrap();
        assert_eq!(d, Config::default());
    }

    #[test]
    fn bad_prefix_root_and_config_file_are_refused_by_name() {
        let e = IpcSettings::with_prefix("a/b").to_iceoryx2().unwrap_err();
        assert!(e.to_string().contains("\"a/b\""), "{e}");
        let e = IpcSettings {
            root: Some(format!("/tmp/{}", "d".repeat(80)).into()),
            ..Default::default()
        }
        .to_iceoryx2()
        .unwrap_err();
        assert!(e.to_string().contains("too long"), "{e}");
        let e = IpcSettings {
            root: Some("rel/dir".into()),
            ..Default::default()
        }
        .to_iceoryx2()
        .unwrap_err();
        assert!(e.to_string().contains("absolute"), "{e}");
        let e = IpcSettings {
            iceoryx2_config: Some("/nonexistent/iceoryx2.toml".into()),
            ..Default::default()
        }
        .to_iceoryx2()
        .unwrap_err();
        assert!(e.to_string().contains("/nonexistent/iceoryx2.toml"), "{e}");
    }

    #[test]
    fn isolated_settings_differ_every_time() {
        let a = IpcSettings::isolated("t");
        let b = IpcSettings::isolated("t");
        assert_ne!(a.prefix, b.prefix);
        assert!(a.to_iceoryx2().is_ok());
    }

    #[test]
    fn the_shipped_iceoryx2_config_loads_and_keeps_the_default_domain() {
        let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("config/iceoryx2.toml");
        let s = IpcSettings {
            iceoryx2_config: Some(file),
            ..Default::default()
        };
        let c = s.to_iceoryx2().unwrap();
        // Clients without settings use the built-in defaults: the file must name the same
        // domain, or they would not find a daemon started with it.
        assert_eq!(c.global.prefix, Config::default().global.prefix);
        assert_eq!(c.global.root_path(), Config::default().global.root_path());
    }
}
