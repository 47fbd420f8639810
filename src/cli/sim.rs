//! `apprentice sim [--out DIR] [--seed N] [--realtime]`: the real daemon against simulated
//! hardware — teach the default route by teleop, learn, drive it, block a taught corner and
//! re-plan, start elsewhere and join the route. Prints the summary JSON on stdout, a progress
//! line per phase on stderr, and writes the demonstration, the model, the SVG figures, the
//! serial captures and `summary.json` into `--out`.
//!
//! Exit status: 0 when every phase completed and every run reached the goal; 1 when a phase
//! failed (the message says which; what was produced is still written); 2 when `--out` cannot
//! be used; 128 + the signal (130, 143) when SIGINT or SIGTERM ended it — the daemon and the
//! world are stopped and what was produced is written, as after a failed phase.

use apprentice::config::{LogTarget, LoggingConfig};
use apprentice::sim::{self, SimOptions};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
#[command(
    after_help = "Exit status: 0 all phases completed and every run reached the goal, 1 a phase failed, 2 --out unusable, 130/143 stopped by SIGINT/SIGTERM (what was produced is written)."
)]
pub struct Args {
    /// Where to write the demonstration, model, plots, captures and summary.
    #[arg(long, value_name = "DIR", default_value = "out")]
    out: PathBuf,
    /// Seed of the simulated sensors' noise.
    #[arg(
        long,
        value_name = "N",
        default_value_t = 1,
        allow_negative_numbers = true,
        value_parser = super::whole_u64
    )]
    seed: u64,
    /// Run at true speed (default: lockstep simulated time, as fast as the machine allows).
    #[arg(long)]
    realtime: bool,
}

pub fn run(args: Args) -> ExitCode {
    // The daemon's own log: warnings and errors on stderr, with the progress lines (RUST_LOG
    // overrides the level).
    let logging = LoggingConfig {
        level: "warn".into(),
        target: LogTarget::Stderr,
    };
    let _ = apprentice::daemon::logging::init(&logging);
    // An unusable output directory (not a directory, cannot be created or written) is bad
    // input, found before anything starts.
    if let Err(e) = super::usable_out_dir("--out", &args.out) {
        errln!("apprentice sim: {e}");
        return ExitCode::from(super::exit::BAD_INPUT);
    }
    // Ctrl-C (or SIGTERM) ends the phase running and then everything in order: the daemon,
    // the simulated devices, the temporary state, the shared memory of the sim's domain.
    if let Err(e) = apprentice::daemon::stop::install_signal_handlers() {
        errln!("apprentice sim: warning: cannot install the SIGINT/SIGTERM handlers: {e}");
    }
    let opts = SimOptions {
        out: args.out,
        seed: args.seed,
        realtime: args.realtime,
    };
    let mut progress = |line: &str| errln!("{line}");
    match sim::run(&opts, &mut progress) {
        Ok(summary) => {
            let json = match serde_json::to_string(&summary) {
                Ok(j) => j,
                Err(e) => {
                    errln!("apprentice sim: cannot encode the summary: {e}");
                    return ExitCode::FAILURE;
                }
            };
            outln!("{json}");
            if let Some(sig) = apprentice::daemon::stop::received_signal() {
                errln!(
                    "apprentice sim: stopped by {} after {:.1} s simulated; what it produced is in {}",
                    apprentice::daemon::stop::signal_name(sig),
                    summary.sim_s,
                    opts.out.display()
                );
                return ExitCode::from(interrupted_status(sig));
            }
            let all_reached =
                !summary.runs.is_empty() && summary.runs.iter().all(|r| r.reached_goal);
            errln!(
                "sim: {:.1} s simulated in {:.1} s wall; output in {}",
                summary.sim_s,
                summary.wall_s,
                opts.out.display()
            );
            match summary.error {
                Some(e) => {
                    errln!("apprentice sim: failed: {e}");
                    ExitCode::FAILURE
                }
                None if !all_reached => {
                    errln!("apprentice sim: failed: not every run reached the goal");
                    ExitCode::FAILURE
                }
                None => ExitCode::SUCCESS,
            }
        }
        Err(e) => {
            errln!("apprentice sim: {e}");
            match apprentice::daemon::stop::received_signal() {
                Some(sig) => ExitCode::from(interrupted_status(sig)),
                None => ExitCode::FAILURE,
            }
        }
    }
}

/// The shell's status for a process ended by a signal: 128 + its number.
fn interrupted_status(sig: i32) -> u8 {
    u8::try_from(128 + sig).unwrap_or(u8::MAX)
}
