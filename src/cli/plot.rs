//! `apprentice plot`: SVG figures of a model, like the paper's — the reward surface, the
//! policy as arrows, and the taught route beside the planned one (a detour when cells are
//! blocked, or the route from another start).

use super::exit;
use super::learn::{bad, parse_cell, Bad};
use apprentice_learn::grid::Cell;
use apprentice_learn::model::{write_atomic, Model};
use apprentice_learn::svg::{self, Trace};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The model file written by `apprentice learn`.
    #[arg(long)]
    model: PathBuf,
    /// Directory for the SVG files (created if missing).
    #[arg(long, default_value = ".")]
    out: PathBuf,
    /// Start of the planned route COL,ROW (default: the demonstration's start).
    #[arg(long)]
    start: Option<String>,
    /// A blocked cell COL,ROW (repeatable): the planned route becomes a detour.
    #[arg(long = "block")]
    block: Vec<String>,
}

pub fn run(args: Args) -> ExitCode {
    match plot(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Bad(m)) => {
            eprintln!("apprentice plot: {m}");
            ExitCode::from(exit::BAD_INPUT)
        }
    }
}

fn plot(args: &Args) -> Result<(), Bad> {
    let model = Model::load(&args.model).map_err(|e| bad(e.to_string()))?;
    let grid = model.grid().map_err(|e| bad(e.to_string()))?;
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
    let plan = model
        .plan(Some(start), &blocked)
        .map_err(|e| bad(e.to_string()))?;
    std::fs::create_dir_all(&args.out)
        .map_err(|e| bad(format!("{}: {e}", args.out.display())))?;
    let label = if !blocked.is_empty() {
        "detour"
    } else if start != model.demo_cells[0] {
        "planned (other start)"
    } else {
        "planned"
    };
    let traces = [
        Trace {
            label: "taught",
            cells: &model.demo_cells,
            colour: svg::TAUGHT,
            dashed: false,
        },
        Trace {
            label,
            cells: &plan.path,
            colour: if blocked.is_empty() { svg::PLANNED } else { svg::DETOUR },
            dashed: true,
        },
    ];
    let title = format!(
        "Taught and {label} route{}",
        if plan.reached_goal { "" } else { " (destination not reached)" }
    );
    let files = [
        (
            "reward.svg",
            svg::reward_surface(&model).map_err(|e| bad(e.to_string()))?,
        ),
        (
            "policy.svg",
            svg::policy_arrows(&model, &blocked).map_err(|e| bad(e.to_string()))?,
        ),
        (
            "routes.svg",
            svg::routes(&grid, &title, &traces, &blocked, model.destination),
        ),
    ];
    let mut written = Vec::new();
    for (name, text) in files {
        let path = args.out.join(name);
        write_atomic(&path, text.as_bytes()).map_err(|e| bad(format!("{}: {e}", path.display())))?;
        written.push(path.display().to_string());
    }
    println!(
        "{}",
        serde_json::json!({ "written": written, "reached_goal": plan.reached_goal, "path": plan.path })
    );
    Ok(())
}
