//! `apprentice plan`: a path on a learned model, optionally around blocked cells.
//!
//! Prints `{"path": [[c,r],…], "reached_goal": bool, "plan_ms": …}`. Exit 2 for a bad model or
//! a start outside the grid or blocked, 4 when the destination cannot be reached.

use super::exit;
use super::learn::{bad, parse_cell, Bad};
use apprentice_learn::grid::Cell;
use apprentice_learn::model::Model;
use apprentice_learn::planner::PlanError;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The model file written by `apprentice learn`.
    #[arg(long)]
    model: PathBuf,
    /// Start cell COL,ROW (default: the demonstration's start).
    #[arg(long)]
    start: Option<String>,
    /// A blocked cell COL,ROW (repeatable).
    #[arg(long = "block")]
    block: Vec<String>,
}

pub fn run(args: Args) -> ExitCode {
    match plan(&args) {
        Ok(code) => code,
        Err(Bad(m)) => {
            eprintln!("apprentice plan: {m}");
            ExitCode::from(exit::BAD_INPUT)
        }
    }
}

fn plan(args: &Args) -> Result<ExitCode, Bad> {
    let model = Model::load(&args.model).map_err(|e| bad(e.to_string()))?;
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
    let plan = planner.replan(start, &blocked).map_err(|e| match e {
        PlanError::StartOutside(c) => bad(format!(
            "--start {c} is outside the {}x{} grid",
            model.grid.nx, model.grid.ny
        )),
        PlanError::StartBlocked(c) => bad(format!("--start {c} is one of the blocked cells")),
        PlanError::BlockedOutside(c) => bad(format!(
            "--block {c} is outside the {}x{} grid",
            model.grid.nx, model.grid.ny
        )),
    })?;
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
    println!("{out}");
    if plan.reached_goal {
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!(
            "apprentice plan: the destination {} cannot be reached from {start}{}",
            model.destination,
            if blocked.is_empty() {
                String::new()
            } else {
                format!(" with {} blocked cell(s)", blocked.len())
            }
        );
        Ok(ExitCode::from(exit::UNREACHABLE))
    }
}
