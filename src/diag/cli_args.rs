//! The command-line options every client shares to find the daemon's domain.

use super::domain::IpcSettings;
use std::path::PathBuf;

/// `--config`, `--prefix`, `--ipc-root`, `--iceoryx2-config`.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct IpcArgs {
    /// The daemon's configuration file, checked completely as `apprentice run --check` checks
    /// it (exit 78 when refused); its `[ipc]` table names the domain.
    #[arg(long, value_name = "FILE", global = true)]
    pub config: Option<PathBuf>,
    /// The iceoryx2 prefix (domain) the daemon uses; overrides the configuration.
    #[arg(long, value_name = "PREFIX", global = true)]
    pub prefix: Option<String>,
    /// The iceoryx2 root directory the daemon uses; overrides the configuration.
    #[arg(long, value_name = "DIR", global = true)]
    pub ipc_root: Option<PathBuf>,
    /// An iceoryx2 configuration file; overrides the one the configuration names.
    #[arg(long, value_name = "FILE", global = true)]
    pub iceoryx2_config: Option<PathBuf>,
}

impl IpcArgs {
    /// The settings these options select: the `[ipc]` table of `--config` (if given), then
    /// the explicit options on top.
    pub fn settings(&self) -> Result<IpcSettings, String> {
        let mut s = match &self.config {
            Some(file) => ipc_table_of(file)?,
            None => IpcSettings::default(),
        };
        if let Some(p) = &self.iceoryx2_config {
            s.iceoryx2_config = Some(p.clone());
        }
        if let Some(p) = &self.prefix {
            s.prefix = Some(p.clone());
        }
        if let Some(r) = &self.ipc_root {
            s.root = Some(r.clone());
        }
        // Checked now so a bad value is a bad argument, not a connection failure.
        s.to_iceoryx2().map_err(|e| e.to_string())?;
        Ok(s)
    }
}

/// Reads only the `[ipc]` table of the daemon configuration (the rest is the daemon's
/// business). A missing table means the defaults.
// The daemon's configuration module embeds `IpcSettings` as its `ipc` key; once it lands,
// this can load the whole file through it instead.
fn ipc_table_of(file: &std::path::Path) -> Result<IpcSettings, String> {
    let text = std::fs::read_to_string(file)
        .map_err(|e| format!("cannot read {}: {e}", file.display()))?;
    let table: toml::Table =
        toml::from_str(&text).map_err(|e| format!("{}: {e}", file.display()))?;
    match table.get("ipc") {
        None => Ok(IpcSettings::default()),
        Some(v) => {
            let mut s: IpcSettings = v
                .clone()
                .try_into()
                .map_err(|e| format!("{}: [ipc]: {e}", file.display()))?;
            // A relative iceoryx2 config path is relative to the configuration file.
            if let (Some(p), Some(dir)) = (&s.iceoryx2_config, file.parent())
                && p.is_relative()
            {
                s.iceoryx2_config = Some(dir.join(p));
            }
            Ok(s)
        }
    }
}

/// For the clients: when `RUST_LOG` is set, log (iceoryx2's messages included) to stderr.
/// Silent otherwise, so a missing daemon reads as one clear line, not iceoryx2's debug trail.
/// Does nothing if a subscriber is already installed.
pub fn init_logging_from_env() {
    if std::env::var_os("RUST_LOG").is_none() {
        return;
    }
    let installed = tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_ansi(crate::daemon::logging::colour_on_stderr())
        .with_env_filter(tracing_subscriber::EnvFilter::from_default_env())
        .try_init()
        .is_ok();
    if installed {
        super::domain::route_iceoryx2_logs_into_tracing();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_config_ipc_table_is_read_and_options_override_it() {
        let dir = std::env::temp_dir().join(format!("apprentice-ipcargs-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("apprentice.toml");
        std::fs::write(
            &file,
            "[kobuki]\nport = \"/dev/kobuki\"\n[ipc]\nprefix = \"robot_\"\n",
        )
        .unwrap();
        let args = IpcArgs {
            config: Some(file.clone()),
            ..Default::default()
        };
        assert_eq!(args.settings().unwrap().prefix.as_deref(), Some("robot_"));
        let args = IpcArgs {
            config: Some(file.clone()),
            prefix: Some("x_".into()),
            ..Default::default()
        };
        assert_eq!(args.settings().unwrap().prefix.as_deref(), Some("x_"));

        std::fs::write(&file, "[ipc]\nprefx = \"robot_\"\n").unwrap();
        let err = IpcArgs {
            config: Some(file.clone()),
            ..Default::default()
        }
        .settings()
        .unwrap_err();
        assert!(err.contains("prefx"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_bad_prefix_is_a_bad_argument() {
        let err = IpcArgs {
            prefix: Some("a b".into()),
            ..Default::default()
        }
        .settings()
        .unwrap_err();
        assert!(err.contains("\"a b\""), "{err}");
    }
}
