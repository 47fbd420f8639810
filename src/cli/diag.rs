//! `apprentice diag`: the daemon's live status in the terminal, or as JSON.
//!
//! Exit codes: 0 done, 2 bad arguments, 69 no daemon reachable within `--timeout`
//! (`--once` and `--json`; the live view waits for the daemon instead).

use apprentice::diag::cli_args::IpcArgs;
use apprentice::diag::terminal;
use apprentice::diag::view::{ViewState, render};
use apprentice::diag::{ClientNode, DiagError, Watcher};
use std::io::Write;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use super::exit::UNAVAILABLE;

#[derive(clap::Args, Debug)]
#[command(
    after_help = "Exit status: 0 done, 2 bad arguments, 69 daemon not reachable, 78 --config \
refused (checked as `apprentice run --check` checks it)."
)]
pub struct Args {
    /// Print one status as JSON and exit.
    #[arg(long, conflicts_with = "json")]
    once: bool,
    /// Stream everything published as JSON lines: {"status":…}, {"plan":…}, {"progress":…},
    /// {"event":…}.
    #[arg(long)]
    json: bool,
    /// Redraws per second of the live view.
    #[arg(long, default_value_t = 4.0, allow_negative_numbers = true, value_parser = parse_rate)]
    rate: f64,
    /// Seconds to wait for the daemon (`--once`, `--json`).
    #[arg(
        long,
        default_value_t = 3.0,
        value_name = "SECONDS",
        allow_negative_numbers = true,
        value_parser = parse_seconds
    )]
    timeout: f64,
    /// No colours in the live view (also when NO_COLOR is set).
    #[arg(long)]
    no_color: bool,
    #[command(flatten)]
    ipc: IpcArgs,
}

fn parse_rate(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(r) if (0.2..=50.0).contains(&r) => Ok(r),
        _ => Err(format!("{s:?} is not a rate in 0.2..50 Hz")),
    }
}

fn parse_seconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(t) if t.is_finite() && t > 0.0 && t <= 3600.0 => Ok(t),
        _ => Err(format!("{s:?} is not a number of seconds in (0, 3600]")),
    }
}

pub fn run(args: Args) -> ExitCode {
    apprentice::diag::cli_args::init_logging_from_env();
    if let Err(code) = super::check_client_config("diag", args.ipc.config.as_deref()) {
        return ExitCode::from(code);
    }
    let settings = match args.ipc.settings() {
        Ok(s) => s,
        Err(e) => {
            errln!("apprentice diag: {e}");
            return ExitCode::from(super::exit::BAD_INPUT);
        }
    };
    let node = match ClientNode::new(&settings, "apprentice-diag") {
        Ok(n) => n,
        Err(e) => return fail(&e),
    };
    let timeout = Duration::from_secs_f64(args.timeout);
    let result = if args.once {
        once(&node, timeout)
    } else if args.json {
        stream_json(&node, timeout)
    } else {
        let color = !args.no_color
            && std::env::var_os("NO_COLOR").is_none()
            && terminal::is_tty(libc::STDOUT_FILENO);
        live(&node, Duration::from_secs_f64(1.0 / args.rate), color)
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => fail(&e),
    }
}

fn fail(e: &DiagError) -> ExitCode {
    errln!("apprentice diag: {e}");
    match e {
        DiagError::Settings(_) => ExitCode::from(super::exit::BAD_INPUT),
        _ => ExitCode::from(UNAVAILABLE),
    }
}

fn once(node: &ClientNode, timeout: Duration) -> Result<(), DiagError> {
    let start = Instant::now();
    let mut watcher = node.watch(timeout)?;
    let status = watcher
        .wait_status(timeout.saturating_sub(start.elapsed()))
        .map_err(|_| DiagError::NotRunning {
            domain: node.domain().to_owned(),
            waited: timeout,
        })?;
    let json = serde_json::to_string(&status).map_err(|e| DiagError::Decode(e.to_string()))?;
    outln!("{json}");
    Ok(())
}

/// Writes one JSON line; `false` when stdout is gone (a closed pipe ends the stream).
fn emit(out: &mut impl Write, key: &str, value: &impl serde::Serialize) -> bool {
    let line = serde_json::json!({ key: value });
    writeln!(out, "{line}").and_then(|()| out.flush()).is_ok()
}

fn stream_json(node: &ClientNode, timeout: Duration) -> Result<(), DiagError> {
    let _ = terminal::install_termination_flag();
    let mut watcher = node.watch(timeout)?;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    while !terminal::termination_requested() {
        if let Some(p) = watcher.latest_plan()?
            && !emit(&mut out, "plan", &p)
        {
            return Ok(());
        }
        if let Some(p) = watcher.latest_progress()?
            && !emit(&mut out, "progress", &p)
        {
            return Ok(());
        }
        for e in watcher.events()? {
            if !emit(&mut out, "event", &e) {
                return Ok(());
            }
        }
        for s in watcher.statuses()? {
            if !emit(&mut out, "status", &s) {
                return Ok(());
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    Ok(())
}

/// Hides the cursor while the view runs and always shows it again. Neither write can fail
/// loudly: with stdout gone (`apprentice diag | head`) there is no cursor to show.
struct CursorGuard;

impl CursorGuard {
    fn hide() -> Self {
        let mut out = std::io::stdout().lock();
        let _ = out
            .write_all(b"\x1b[?25l\x1b[2J")
            .and_then(|()| out.flush());
        Self
    }
}

impl Drop for CursorGuard {
    fn drop(&mut self) {
        let mut out = std::io::stdout().lock();
        let _ = out.write_all(b"\x1b[?25h\n").and_then(|()| out.flush());
    }
}

fn live(node: &ClientNode, period: Duration, color: bool) -> Result<(), DiagError> {
    let _ = terminal::install_termination_flag();
    let _cursor = CursorGuard::hide();
    let mut view = ViewState {
        domain: node.domain().to_owned(),
        ..ViewState::default()
    };
    let mut watcher: Option<Watcher> = None;
    let mut last_status = Instant::now();
    let mut last_attempt: Option<Instant> = None;
    while !terminal::termination_requested() {
        if watcher.is_none()
            && last_attempt.is_none_or(|t| t.elapsed() >= Duration::from_millis(500))
        {
            last_attempt = Some(Instant::now());
            match node.watch(Duration::ZERO) {
                Ok(w) => watcher = Some(w),
                Err(e) if e.is_unreachable() => {}
                Err(e) => return Err(e),
            }
        }
        if let Some(w) = watcher.as_mut() {
            if let Some(s) = w.latest_status()? {
                view.status = Some(s);
                last_status = Instant::now();
            }
            if let Some(p) = w.latest_plan()? {
                view.plan = Some(p);
            }
            if let Some(p) = w.latest_progress()? {
                view.progress = Some(p);
            }
            for e in w.events()? {
                view.push_event(e);
            }
        }
        view.stale = view.status.is_some() && last_status.elapsed() > Duration::from_secs(1);

        let mut frame = String::from("\x1b[H");
        for line in render(&view, color) {
            frame.push_str(&line);
            frame.push_str("\x1b[K\n");
        }
        frame.push_str("\x1b[J");
        let mut out = std::io::stdout().lock();
        if out
            .write_all(frame.as_bytes())
            .and_then(|()| out.flush())
            .is_err()
        {
            return Ok(());
        }
        drop(out);

        // Sleep in slices so a signal ends the view promptly.
        let until = Instant::now() + period;
        while Instant::now() < until && !terminal::termination_requested() {
            std::thread::sleep(
                Duration::from_millis(20).min(until.saturating_duration_since(Instant::now())),
            );
        }
    }
    Ok(())
}
