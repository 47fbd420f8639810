//! `apprentice teleop`: drive from the keyboard through the daemon's teleop channel.
//!
//! Arrows or W/S change the speed, A/D (or ←/→) the turn rate, space stops, q quits. The
//! command is re-published at `--rate` (≥ 10 Hz) so the daemon's 0.5 s deadman stays fed, and
//! a stop is sent on every way out; the terminal is restored even on error. With stdin not a
//! terminal, keys are read from it as bytes (scripts, tests).
//!
//! Exit codes: 0 done, 2 bad arguments, 69 no daemon reachable (or lost).

use apprentice::diag::cli_args::IpcArgs;
use apprentice::diag::teleop_keys::{KeyDecoder, TeleopLimits, TeleopState};
use apprentice::diag::terminal::{self, RawMode};
use apprentice::diag::{ClientNode, DiagError, TeleopSender};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use super::exit::UNAVAILABLE;

#[derive(clap::Args, Debug)]
#[command(
    after_help = "Keys: ↑/W faster, ↓/S slower, ←/A turn left, →/D turn right, space stop, q quit.\n\
                        Exit status: 0 done, 2 bad arguments, 69 daemon not reachable, 78 --config refused."
)]
pub struct Args {
    /// Speed change per key press, m/s.
    #[arg(long, default_value_t = 0.05, allow_negative_numbers = true, value_parser = positive)]
    v_step: f32,
    /// Turn-rate change per key press, rad/s.
    #[arg(long, default_value_t = 0.2, allow_negative_numbers = true, value_parser = positive)]
    omega_step: f32,
    /// Largest speed, m/s (the daemon applies its own limits too).
    #[arg(long, default_value_t = 0.5, allow_negative_numbers = true, value_parser = positive)]
    v_max: f32,
    /// Largest turn rate, rad/s.
    #[arg(long, default_value_t = 1.6, allow_negative_numbers = true, value_parser = positive)]
    omega_max: f32,
    /// Commands per second (at least 10, to keep the daemon's deadman fed).
    #[arg(long, default_value_t = 20.0, allow_negative_numbers = true, value_parser = parse_rate)]
    rate: f64,
    /// Seconds to wait for the daemon at start.
    #[arg(
        long,
        default_value_t = 3.0,
        value_name = "SECONDS",
        allow_negative_numbers = true
    )]
    timeout: f64,
    #[command(flatten)]
    ipc: IpcArgs,
}

fn positive(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("{s:?} is not a positive number")),
    }
}

fn parse_rate(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(r) if (10.0..=100.0).contains(&r) => Ok(r),
        _ => Err(format!("{s:?} is not a rate in 10..100 Hz")),
    }
}

pub fn run(args: Args) -> ExitCode {
    apprentice::diag::cli_args::init_logging_from_env();
    if let Err(code) = super::check_client_config("teleop", args.ipc.config.as_deref()) {
        return ExitCode::from(code);
    }
    let settings = match args.ipc.settings() {
        Ok(s) => s,
        Err(e) => {
            errln!("apprentice teleop: {e}");
            return ExitCode::from(super::exit::BAD_INPUT);
        }
    };
    if !(args.timeout.is_finite() && args.timeout > 0.0) {
        errln!(
            "apprentice teleop: --timeout {} is not a positive number of seconds",
            args.timeout
        );
        return ExitCode::from(super::exit::BAD_INPUT);
    }
    let limits = TeleopLimits {
        v_step: args.v_step,
        omega_step: args.omega_step,
        v_max: args.v_max,
        omega_max: args.omega_max,
    };
    let sender = ClientNode::new(&settings, "apprentice-teleop").and_then(|node| {
        node.teleop(Duration::from_secs_f64(args.timeout))
            .map(|s| (node, s))
    });
    let (_node, mut sender) = match sender {
        Ok(v) => v,
        Err(e) => {
            errln!("apprentice teleop: {e}");
            return ExitCode::from(UNAVAILABLE);
        }
    };
    let _ = terminal::install_termination_flag();

    let stdin = libc::STDIN_FILENO;
    let interactive = terminal::is_tty(stdin);
    let raw = if interactive {
        match RawMode::enable(stdin) {
            Ok(r) => Some(r),
            Err(e) => {
                errln!("apprentice teleop: cannot put the terminal in raw mode: {e}");
                let _ = sender.stop();
                return ExitCode::from(super::exit::BAD_INPUT);
            }
        }
    } else {
        None
    };
    let result = drive(
        &mut sender,
        limits,
        Duration::from_secs_f64(1.0 / args.rate),
        interactive,
    );
    // Always end with a stop, whatever happened.
    let stopped = sender.stop();
    drop(raw);
    if interactive {
        outln!("");
    }
    match result.and(stopped.map(|_| ())) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            errln!("apprentice teleop: {e}");
            ExitCode::from(UNAVAILABLE)
        }
    }
}

fn drive(
    sender: &mut TeleopSender,
    limits: TeleopLimits,
    period: Duration,
    interactive: bool,
) -> Result<(), DiagError> {
    let mut keys = KeyDecoder::new();
    let mut state = TeleopState::new(limits);
    let mut buf = [0u8; 64];
    let mut next_send = Instant::now();
    if interactive {
        show(&state);
    }
    loop {
        if terminal::termination_requested() {
            return Ok(());
        }
        let wait = next_send.saturating_duration_since(Instant::now());
        let mut changed = false;
        let readable =
            terminal::wait_readable(libc::STDIN_FILENO, wait).map_err(|e| DiagError::Port {
                what: "keyboard",
                reason: e.to_string(),
            })?;
        if readable {
            match terminal::read_available(libc::STDIN_FILENO, &mut buf) {
                Ok(Some(0)) => return Ok(()), // end of input
                Ok(Some(n)) => {
                    for &b in &buf[..n] {
                        if let Some(key) = keys.feed(b) {
                            if !state.apply(key) {
                                return Ok(());
                            }
                            changed = true;
                        }
                    }
                }
                Ok(None) => {}
                Err(e) => {
                    return Err(DiagError::Port {
                        what: "keyboard",
                        reason: e.to_string(),
                    });
                }
            }
        }
        if changed || Instant::now() >= next_send {
            let (v, omega) = state.velocity();
            sender.send(v, omega)?;
            next_send = Instant::now() + period;
            if changed && interactive {
                show(&state);
            }
        }
    }
}

fn show(state: &TeleopState) {
    let (v, omega) = state.velocity();
    super::write_stdout(&format!(
        "\rv {v:+.2} m/s  ω {omega:+.2} rad/s   (↑↓/WS speed, ←→/AD turn, space stop, q quit)\x1b[K"
    ));
}
