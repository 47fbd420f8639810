//! The `apprentice` command: the daemon, its clients, and the researcher's offline tools.

mod cli;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(
    name = "apprentice",
    version,
    about = "Learns a route from one demonstration and drives it"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run the daemon on the robot (serial ports, control loop, iceoryx2 services).
    Run(cli::run::Args),
    /// Run the real daemon against simulated hardware: teach, learn, drive, block, re-plan.
    Sim(cli::sim::Args),
    /// Learn a route model from a recorded demonstration (CSV).
    Learn(cli::learn::Args),
    /// Plan a path on a learned model, optionally around blocked cells.
    Plan(cli::plan::Args),
    /// Draw the reward surface, the policy and paths of a model as SVG.
    Plot(cli::plot::Args),
    /// Reproduce the paper's timing figure: states vs learning time, both bases, both methods.
    Bench(cli::bench::Args),
    /// Decode a Kobuki or StarGazer byte stream or capture file into JSON lines.
    Decode(cli::decode::Args),
    /// Send a control request to the running daemon (teach, stop, auto, halt, reset, block, ...).
    Ctl(cli::ctl::Args),
    /// Live terminal view of the running daemon's status.
    Diag(cli::diag::Args),
    /// Drive the robot from the keyboard through the daemon's teleop channel.
    Teleop(cli::teleop::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Run(args) => cli::run::run(args),
        Command::Sim(args) => cli::sim::run(args),
        Command::Learn(args) => cli::learn::run(args),
        Command::Plan(args) => cli::plan::run(args),
        Command::Plot(args) => cli::plot::run(args),
        Command::Bench(args) => cli::bench::run(args),
        Command::Decode(args) => cli::decode::run(args),
        Command::Ctl(args) => cli::ctl::run(args),
        Command::Diag(args) => cli::diag::run(args),
        Command::Teleop(args) => cli::teleop::run(args),
    }
}
