//! `apprentice plot`: SVG figures of a model, like the paper's — the reward surface, the
//! policy as arrows, and the taught route beside the planned one (a detour when cells are
//! blocked, or the route from another start).

use super::learn::{Bad, bad, parse_cell};
use super::plan::{plan_error, reached_or_not};
use apprentice_learn::grid::Cell;
use apprentice_learn::model::{Model, write_atomic};
use apprentice_learn::planner::Plan;
use apprentice_learn::svg::{self, Trace};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
#[command(
    after_help = "Exit status: 0 the figures are written and the planned route reaches the \
destination, 4 the figures are written but the destination cannot be reached (as `plan`), \
2 bad input (a refused model, a start outside the grid or blocked, an unusable --out)."
)]
pub struct Args {
    /// The model file written by `apprentice learn`.
    #[arg(long)]
    model: PathBuf,
    /// Directory for the SVG files (created if missing).
    #[arg(long, default_value = ".")]
    out: PathBuf,
    /// Start of the planned route COL,ROW (default: the demonstration's start).
    #[arg(long, allow_hyphen_values = true)]
    start: Option<String>,
    /// A blocked cell COL,ROW (repeatable): the planned route becomes a detour.
    #[arg(long = "block", allow_hyphen_values = true)]
    block: Vec<String>,
}

pub fn run(args: Args) -> ExitCode {
    match plot(&args) {
        Ok(code) => code,
        Err(b) => b.exit("plot"),
    }
}

fn plot(args: &Args) -> Result<ExitCode, Bad> {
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
    let mut planner = model.planner().map_err(|e| bad(e.to_string()))?;
    let plan = planner
        .replan(start, &blocked)
        .map_err(|e| plan_error(e, args.start.is_some(), &model))?;
    let plan = Plan {
        path: plan.path.to_vec(),
        reached_goal: plan.reached_goal,
    };
    super::usable_out_dir("--out", &args.out).map_err(bad)?;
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
            colour: if blocked.is_empty() {
                svg::PLANNED
            } else {
                svg::DETOUR
            },
            dashed: true,
        },
    ];
    let title = format!(
        "Taught and {label} route{}",
        if plan.reached_goal {
            ""
        } else {
            " (destination not reached)"
        }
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
        write_atomic(&path, text.as_bytes())
            .map_err(|e| bad(format!("{}: {e}", path.display())))?;
        written.push(path.display().to_string());
    }
    outln!(
        "{}",
        serde_json::json!({ "written": written, "reached_goal": plan.reached_goal, "path": plan.path })
    );
    // The figures show an unreachable destination too; the exit status says so, as `plan`'s.
    Ok(reached_or_not(
        "plot",
        &model,
        start,
        &blocked,
        plan.reached_goal,
    ))
}
