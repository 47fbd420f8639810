//! Log output: `tracing` to the journal under systemd (`JOURNAL_STREAM`/`INVOCATION_ID` set and
//! `logging.target = "auto"`), to stderr otherwise. `RUST_LOG` overrides `logging.level`.
//! Only the non-real-time threads log; the control thread counts and reports instead.

use tracing_subscriber::EnvFilter;
use tracing_subscriber::layer::SubscriberExt;
use tracing_subscriber::util::SubscriberInitExt;

use crate::config::{LogTarget, LoggingConfig};

/// Where the log went.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sink {
    Journal,
    Stderr,
}

/// Whether systemd started this process (its journal takes our stderr or a socket).
pub fn under_systemd() -> bool {
    std::env::var_os("JOURNAL_STREAM").is_some() || std::env::var_os("INVOCATION_ID").is_some()
}

/// Whether log lines on stderr get ANSI colours: only on a terminal, and not with `NO_COLOR`
/// set (<https://no-color.org>). Redirected to a file, a pipe or a service's log, escape codes
/// are noise in every line.
pub fn colour_on_stderr() -> bool {
    use std::io::IsTerminal;
    colour_for(
        std::io::stderr().is_terminal(),
        std::env::var_os("NO_COLOR"),
    )
}

fn colour_for(terminal: bool, no_color: Option<std::ffi::OsString>) -> bool {
    terminal && no_color.is_none_or(|v| v.is_empty())
}

/// Installs the global subscriber. Returns where logs go and a warning when the journal was
/// wanted but could not be reached (then stderr is used).
pub fn init(cfg: &LoggingConfig) -> (Sink, Option<String>) {
    let filter = match std::env::var("RUST_LOG") {
        Ok(v) if !v.trim().is_empty() => EnvFilter::builder().parse_lossy(v),
        _ => EnvFilter::builder().parse_lossy(&cfg.level),
    };
    let want_journal = match cfg.target {
        LogTarget::Journald => true,
        LogTarget::Stderr => false,
        LogTarget::Auto => under_systemd(),
    };
    let mut warning = None;
    if want_journal {
        match tracing_journald::layer() {
            Ok(layer) => {
                let ok = tracing_subscriber::registry()
                    .with(filter)
                    .with(layer.with_syslog_identifier("apprentice".to_owned()))
                    .try_init()
                    .is_ok();
                if ok {
                    crate::diag::route_iceoryx2_logs_into_tracing();
                }
                return (Sink::Journal, None);
            }
            Err(e) => warning = Some(format!("cannot reach the journal ({e}); logging to stderr")),
        }
    }
    let filter = match std::env::var("RUST_LOG") {
        Ok(v) if !v.trim().is_empty() => EnvFilter::builder().parse_lossy(v),
        _ => EnvFilter::builder().parse_lossy(&cfg.level),
    };
    if tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_ansi(colour_on_stderr())
        .with_env_filter(filter)
        .try_init()
        .is_ok()
    {
        crate::diag::route_iceoryx2_logs_into_tracing();
    }
    (Sink::Stderr, warning)
}

#[cfg(test)]
mod tests {
    use super::colour_for;

    #[test]
    fn colours_only_on_a_terminal_without_no_color() {
        assert!(colour_for(true, None));
        assert!(!colour_for(false, None));
        assert!(!colour_for(true, Some("1".into())));
        // NO_COLOR set but empty does not count (no-color.org).
        assert!(colour_for(true, Some("".into())));
    }
}
