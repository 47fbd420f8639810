//! `apprentice plan`: a path on a learned model, optionally around blocked cells.
//!
//! Prints `{"path": [[c,r],…], "reached_goal": bool, "plan_ms": …}`. Exit 2 for a bad model or
//! a start outside the grid or blocked, 4 when the destination cannot be reached.

use super::exit;
use super::learn::{Bad, bad, config_grid, load_config, parse_cell};
use apprentice_learn::grid::Cell;
use apprentice_learn::model::Model;
use apprentice_learn::planner::PlanError;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(clap::Args, Debug)]
#[command(
    after_help = "Exit status: 0 the destination is reached, 4 it cannot be reached, \
2 bad input (a start outside the grid or blocked, a refused model), 78 a refused configuration."
)]
pub struct Args {
    /// The model file written by `apprentice learn`.
    #[arg(long)]
    model: PathBuf,
    /// Start cell COL,ROW (default: the demonstration's start).
    #[arg(long, allow_hyphen_values = true)]
    start: Option<String>,
    /// A blocked cell COL,ROW (repeatable).
    #[arg(long = "block", allow_hyphen_values = true)]
    block: Vec<String>,
    /// The daemon's configuration: the model is refused unless it was learned for the same
    /// grid and arena (as the daemon refuses it).
    #[arg(long)]
    config: Option<PathBuf>,
}

pub fn run(args: Args) -> ExitCode {
    match plan(&args) {
        Ok(code) => code,
        Err(b) => b.exit("plan"),
    }
}

fn plan(args: &Args) -> Result<ExitCode, Bad> {
    let model = Model::load(&args.model).map_err(|e| bad(e.to_string()))?;
    if let Some(path) = &args.config {
        let grid = config_grid(&load_config(path)?)?;
        let a = grid.arena();
        if model.grid.nx != grid.nx() || model.grid.ny != grid.ny() || model.arena != a {
            return Err(bad(format!(
                "{} was learned for a {}x{} grid over ({}, {})–({}, {}); {} has {}x{} over ({}, {})–({}, {})",
                args.model.display(),
                model.grid.nx,
                model.grid.ny,
                model.arena.xmin,
                model.arena.ymin,
                model.arena.xmax,
                model.arena.ymax,
                path.display(),
                grid.nx(),
                grid.ny(),
                a.xmin,
                a.ymin,
                a.xmax,
                a.ymax
            )));
        }
    }
    let start = args
        .start
        .as_deref()
        .map(|s| parse_cell("--start", s))
        .transpose()?
        .unwrap_or(model.demo_cells[0]);
    let blocked = args
        .block
        .iter()
        .map(|s| parse_cell("--block", s))
        .collect::<Result<Vec<Cell>, Bad>>()?;
    let t0 = Instant::now();
    let mut planner = model.planner().map_err(|e| bad(e.to_string()))?;
    let build_ms = t0.elapsed().as_secs_f64() * 1e3;
    let t1 = Instant::now();
    let plan = planner
        .replan(start, &blocked)
        .map_err(|e| plan_error(e, args.start.is_some(), &model))?;
    let plan_ms = t1.elapsed().as_secs_f64() * 1e3;
    let out = serde_json::json!({
        "path": plan.path,
        "reached_goal": plan.reached_goal,
        "plan_ms": plan_ms,
        "build_ms": build_ms,
        "start": start,
        "blocked": blocked,
        "destination": model.destination,
    });
    outln!("{out}");
    Ok(reached_or_not(
        "plan",
        &model,
        start,
        &blocked,
        plan.reached_goal,
    ))
}

/// Exit 0 when the destination is reached, else 4 with the message on stderr (`plan` and
/// `plot` alike).
pub(super) fn reached_or_not(
    command: &str,
    model: &Model,
    start: Cell,
    blocked: &[Cell],
    reached: bool,
) -> ExitCode {
    if reached {
        return ExitCode::SUCCESS;
    }
    errln!(
        "apprentice {command}: the destination {} cannot be reached from {start}{}",
        model.destination,
        if blocked.is_empty() {
            String::new()
        } else {
            format!(" with {} blocked cell(s)", blocked.len())
        }
    );
    ExitCode::from(exit::UNREACHABLE)
}

/// A plan refused before planning (exit 2), in the flags' words; `start_given`: whether
/// `--start` was given (else the start is the taught route's first cell).
pub(super) fn plan_error(e: PlanError, start_given: bool, model: &Model) -> Bad {
    let (nx, ny) = (model.grid.nx, model.grid.ny);
    let start = |c: Cell| {
        if start_given {
            format!("--start {c}")
        } else {
            format!("the start {c} (the taught route's first cell, used when --start is not given)")
        }
    };
    match e {
        PlanError::StartOutside(c) => bad(format!("{} is outside the {nx}x{ny} grid", start(c))),
        PlanError::StartBlocked(c) => bad(format!(
            "{} is blocked (--block {},{})",
            start(c),
            c.col,
            c.row
        )),
        PlanError::BlockedOutside(c) => bad(format!("--block {c} is outside the {nx}x{ny} grid")),
    }
}
