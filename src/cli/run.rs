//! `apprentice run`: the daemon on the robot.
//!
//! Exit status: 0 after SIGTERM/SIGINT (base stopped, files flushed), 78 (EX_CONFIG) for a
//! refused configuration, 1 when the daemon cannot start (state directory, iceoryx2 services).

use apprentice::config::Config;
use apprentice::daemon::{self, DaemonError, DaemonOptions, MonotonicClock, StopSignal};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

#[derive(clap::Args, Debug)]
#[command(
    after_help = "Exit status: 0 stopped by SIGTERM/SIGINT, 78 configuration refused, 1 could not start."
)]
pub struct Args {
    /// The configuration file (documented example: config/apprentice.toml).
    #[arg(
        long,
        value_name = "FILE",
        default_value = "/etc/apprentice/apprentice.toml"
    )]
    config: PathBuf,
    /// Check the configuration and exit (0 when it is accepted, 78 when refused).
    #[arg(long)]
    check: bool,
    /// Do not try SCHED_FIFO and mlockall (e.g. on a development machine).
    #[arg(long)]
    no_realtime: bool,
}

pub fn run(args: Args) -> ExitCode {
    let config = match Config::load(&args.config) {
        Ok(c) => c,
        Err(e) => {
            // Before logging is set up (its settings are in the refused file): stderr, which
            // systemd puts in the journal.
            errln!("apprentice run: configuration refused:\n{e}");
            return ExitCode::from(super::exit::CONFIG);
        }
    };
    if args.check {
        outln!("{}: configuration accepted", args.config.display());
        for w in config.warnings() {
            outln!("warning: {w}");
        }
        return ExitCode::SUCCESS;
    }
    let (sink, log_warning) = daemon::logging::init(&config.logging);
    if let Some(w) = log_warning {
        tracing::warn!("{w}");
    }
    if let Err(e) = daemon::stop::install_signal_handlers() {
        tracing::error!(error = %e, "cannot install the SIGTERM/SIGINT handlers");
        return ExitCode::FAILURE;
    }
    tracing::info!(
        config = %args.config.display(),
        state = %config.state.dir.display(),
        kobuki = %config.kobuki.port.display(),
        stargazer = %config.stargazer.port.display(),
        log = ?sink,
        "apprentice {} starting",
        env!("CARGO_PKG_VERSION")
    );
    let mut opts = DaemonOptions::new(config, Arc::new(MonotonicClock::new()));
    opts.stop = StopSignal::with_process_signals();
    opts.realtime = !args.no_realtime;
    let d = match daemon::Daemon::start(opts) {
        Ok(d) => d,
        Err(e) => return fail(e),
    };
    let report = d.report();
    for w in &report.warnings {
        tracing::warn!("{w}");
    }
    for r in &report.recovered {
        tracing::warn!(
            from = %r.from.display(),
            to = %r.to.display(),
            rows = r.rows,
            cut_bytes = r.cut,
            "recovered a demonstration interrupted by a crash"
        );
    }
    tracing::info!(domain = %report.domain, model = report.loading_model, "running");
    match d.join() {
        Ok(()) => {
            let sig = daemon::stop::received_signal();
            tracing::info!(signal = ?sig, "stopped");
            ExitCode::SUCCESS
        }
        Err(e) => fail(e),
    }
}

fn fail(e: DaemonError) -> ExitCode {
    match e {
        DaemonError::Config(m) => {
            tracing::error!("configuration refused: {m}");
            errln!("apprentice run: configuration refused: {m}");
            ExitCode::from(super::exit::CONFIG)
        }
        other => {
            tracing::error!("{other}");
            errln!("apprentice run: {other}");
            ExitCode::FAILURE
        }
    }
}
