//! `apprentice ctl`: one control request to the running daemon, its answer as JSON.
//!
//! Exit codes: 0 accepted, 1 refused by the daemon, 2 bad arguments, 69 (EX_UNAVAILABLE) no
//! daemon reachable or no answer within `--timeout`, 78 (EX_CONFIG) a `--config` the daemon
//! would refuse.

use apprentice::diag::cli_args::IpcArgs;
use apprentice::diag::payload::PATH_CAPACITY;
use apprentice::diag::{Cell, ClientNode, DiagError, Request, Response};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

#[derive(clap::Args, Debug)]
#[command(
    after_help = "Exit status: 0 accepted, 1 refused, 2 bad arguments, 69 daemon not reachable, \
78 --config refused (checked as `apprentice run --check` checks it)."
)]
pub struct Args {
    #[command(subcommand)]
    action: Action,
    #[command(flatten)]
    ipc: IpcArgs,
    /// Seconds to wait for the daemon and its answer.
    #[arg(
        long,
        default_value_t = 3.0,
        value_name = "SECONDS",
        global = true,
        allow_negative_numbers = true,
        value_parser = parse_timeout
    )]
    timeout: f64,
}

#[derive(clap::Subcommand, Debug)]
enum Action {
    /// Start teaching (Idle → Teaching).
    Teach,
    /// Stop teaching and learn (Teaching → Learning), or stop driving.
    Stop,
    /// Drive the learned route from where the robot stands (Ready → Driving).
    Auto,
    /// Stop everything now (any mode → Halted).
    Halt,
    /// Leave Halted (an operator action).
    Reset,
    /// Mark a cell blocked and re-plan around it.
    Block {
        /// The cell as COL,ROW (e.g. 3,4).
        #[arg(value_parser = parse_cell, allow_hyphen_values = true)]
        cell: Cell,
    },
    /// Clear a blocked cell and re-plan.
    Unblock {
        /// The blocked cell as COL,ROW (e.g. 3,4).
        #[arg(value_parser = parse_cell, allow_hyphen_values = true)]
        cell: Cell,
    },
    /// Load a model file (a relative path is resolved here, not in the daemon).
    LoadModel {
        /// The model file (written by `apprentice learn` or the daemon); a relative path is
        /// taken from the current directory.
        path: PathBuf,
    },
    /// Ping the daemon and print its current status.
    Status,
    /// Start or stop recording both serial links into the state directory's `captures/`.
    Capture {
        #[arg(value_enum)]
        state: OnOff,
    },
}

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum OnOff {
    On,
    Off,
}

fn parse_cell(s: &str) -> Result<Cell, String> {
    let (c, r) = s
        .split_once(',')
        .ok_or_else(|| format!("{s:?} is not COL,ROW (e.g. 3,4)"))?;
    let num = |t: &str, what: &str| {
        t.trim()
            .parse::<u16>()
            .map_err(|_| format!("{what} {t:?} in {s:?} is not a whole number 0..65535"))
    };
    Ok(Cell::new(num(c, "column")?, num(r, "row")?))
}

fn parse_timeout(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(t) if t.is_finite() && t > 0.0 && t <= 3600.0 => Ok(t),
        _ => Err(format!("{s:?} is not a number of seconds in (0, 3600]")),
    }
}

fn request_of(action: &Action) -> Result<Request, String> {
    Ok(match action {
        Action::Teach => Request::Teach,
        Action::Stop => Request::Stop,
        Action::Auto => Request::Auto,
        Action::Halt => Request::Halt,
        Action::Reset => Request::Reset,
        Action::Block { cell } => Request::Block(*cell),
        Action::Unblock { cell } => Request::Unblock(*cell),
        Action::Status => Request::Status,
        Action::Capture { state: OnOff::On } => Request::CaptureOn,
        Action::Capture { state: OnOff::Off } => Request::CaptureOff,
        Action::LoadModel { path } => {
            let absolute = std::path::absolute(path)
                .map_err(|e| format!("model path {}: {e}", path.display()))?;
            let text = absolute
                .to_str()
                .ok_or_else(|| format!("model path {absolute:?} is not valid UTF-8"))?;
            // Checked here too so a bad argument is exit 2 even without a daemon.
            if text.len() > PATH_CAPACITY {
                return Err(format!(
                    "the model path is {} bytes long, the limit is {PATH_CAPACITY}",
                    text.len()
                ));
            }
            Request::LoadModel(text.to_owned())
        }
    })
}

fn response_json(request: &Request, response: &Response) -> serde_json::Value {
    let mut obj = serde_json::json!({
        "request": request.kind().as_str(),
        "accepted": response.is_accepted(),
        "error": response.error.map(|e| e.as_str()),
        "message": response.message,
    });
    match request {
        Request::Block(c) | Request::Unblock(c) => obj["cell"] = serde_json::json!([c.col, c.row]),
        Request::LoadModel(p) => obj["path"] = serde_json::json!(p),
        _ => {}
    }
    obj
}

pub fn run(args: Args) -> ExitCode {
    apprentice::diag::cli_args::init_logging_from_env();
    if let Err(code) = super::check_client_config("ctl", args.ipc.config.as_deref()) {
        return ExitCode::from(code);
    }
    let request = match request_of(&args.action) {
        Ok(r) => r,
        Err(e) => return bad_input(&e),
    };
    let settings = match args.ipc.settings() {
        Ok(s) => s,
        Err(e) => return bad_input(&e),
    };
    let timeout = Duration::from_secs_f64(args.timeout);
    match exchange(&settings, &request, timeout) {
        Ok((response, status)) => {
            let mut out = response_json(&request, &response);
            if let Some(s) = status {
                out["status"] = serde_json::to_value(s).unwrap_or(serde_json::Value::Null);
            }
            outln!("{out}");
            if response.is_accepted() {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(super::exit::REJECTED)
            }
        }
        Err(DiagError::Encode(e)) => bad_input(&e),
        Err(e @ DiagError::Settings(_)) => bad_input(&e.to_string()),
        // Not reachable, no answer, or the domain cannot be used from here (permissions,
        // another payload version): all mean "no daemon to talk to".
        Err(e) => {
            errln!("apprentice ctl: {e}");
            ExitCode::from(super::exit::UNAVAILABLE)
        }
    }
}

/// Sends the request; for `status` also fetches the retained status snapshot.
fn exchange(
    settings: &apprentice::diag::IpcSettings,
    request: &Request,
    timeout: Duration,
) -> Result<(Response, Option<apprentice::diag::Status>), DiagError> {
    let node = ClientNode::new(settings, "apprentice-ctl")?;
    let control = node.control(timeout)?;
    // `status` shows a snapshot published after the daemon answered, so that it reflects
    // every request answered before (a `load-model` just now). Subscribed before asking; once
    // the answer is in, what arrived is dropped, and of what comes next the newest of the
    // first two snapshots is shown: the retained one (published before the question) may
    // still come first, as the daemon hands it over only at its next turn. At most two status
    // periods.
    let mut watcher = match request {
        Request::Status => Some(node.watch(timeout)?),
        _ => None,
    };
    let response = control.request(request, timeout)?;
    // (As before: a snapshot that cannot be had leaves the answer without one.)
    let status = watcher
        .as_mut()
        .and_then(|w| fresh_status(w, timeout).ok().flatten());
    Ok((response, status))
}

/// See [`exchange`]: the newer of the first two snapshots after what has arrived so far (or the
/// only one, if `timeout` passes first; `None` if none comes).
fn fresh_status(
    w: &mut apprentice::diag::Watcher,
    timeout: Duration,
) -> Result<Option<apprentice::diag::Status>, DiagError> {
    w.statuses()?;
    let start = std::time::Instant::now();
    let mut seen: Vec<apprentice::diag::Status> = Vec::new();
    while start.elapsed() < timeout {
        seen.extend(w.statuses()?);
        let first = seen.first().map(|s| s.seq);
        if let Some(newest) = seen.iter().max_by_key(|s| s.seq)
            && first.is_some_and(|f| newest.seq != f)
        {
            return Ok(Some(*newest));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    Ok(seen.into_iter().max_by_key(|s| s.seq))
}

fn bad_input(message: &str) -> ExitCode {
    errln!("apprentice ctl: {message}");
    ExitCode::from(super::exit::BAD_INPUT)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_parse_and_bad_cells_are_named() {
        assert_eq!(parse_cell("3,4"), Ok(Cell::new(3, 4)));
        assert_eq!(parse_cell(" 3 , 4 "), Ok(Cell::new(3, 4)));
        assert!(parse_cell("3").unwrap_err().contains("COL,ROW"));
        assert!(parse_cell("-1,2").unwrap_err().contains("column \"-1\""));
        assert!(parse_cell("1,x").unwrap_err().contains("row \"x\""));
    }

    #[test]
    fn a_relative_model_path_is_made_absolute_here() {
        let r = request_of(&Action::LoadModel {
            path: "m.json".into(),
        })
        .unwrap();
        let Request::LoadModel(p) = r else {
            panic!("{r:?}")
        };
        assert!(p.starts_with('/') && p.ends_with("/m.json"), "{p}");
    }

    #[test]
    fn timeouts_must_be_positive_and_finite() {
        assert!(parse_timeout("0").is_err());
        assert!(parse_timeout("nan").is_err());
        assert_eq!(parse_timeout("0.5"), Ok(0.5));
    }
}
