//! `apprentice learn`: a recorded demonstration (CSV) in, a route model out.
//!
//! Prints one JSON object: the learner's summary (`reproduced`, `basis`, `order`,
//! `coefficients`, `iterations`, `total_ms`, `lp_ms`, `demo_cells`, …) plus what cleaning did and
//! where the model went. Exit 0 when the learned policy drives the demonstrated route, 3 when it
//! does not (the model is still written, marked so), 2 on bad input.

use super::exit;
use apprentice_learn::basis::BasisKind;
use apprentice_learn::clean::{clean_track, clean_untimed, CleanOptions};
use apprentice_learn::demo::{read_csv, Sample};
use apprentice_learn::grid::{Arena, Cell, Grid};
use apprentice_learn::learn::{learn, LearnOptions, Method, OrderChoice, RewardChoice};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Demonstration CSV (header with `x`, `y`, optional `t`, `theta`).
    #[arg(long)]
    demo: PathBuf,
    /// Grid size, NXxNY (e.g. 10x10). May come from --config.
    #[arg(long)]
    grid: Option<String>,
    /// Arena in metres, XMIN,YMIN,XMAX,YMAX. May come from --config.
    #[arg(long, allow_hyphen_values = true)]
    arena: Option<String>,
    /// TOML file with an `[arena]` table: xmin, ymin, xmax, ymax, nx, ny.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Basis of the reward surface: legendre or indicator.
    #[arg(long, default_value = "legendre")]
    basis: String,
    /// Legendre order: auto (the lowest that reproduces, from 2) or a number.
    #[arg(long, default_value = "auto")]
    order: String,
    /// Highest order `auto` tries (default: the larger grid side).
    #[arg(long)]
    max_order: Option<u32>,
    /// Learner: exact (default) or paper.
    #[arg(long, default_value = "exact")]
    method: String,
    /// What the reward depends on: auto, position or directional.
    #[arg(long, default_value = "auto")]
    reward: String,
    /// Discount factor in [0, 1).
    #[arg(long, default_value_t = 0.9)]
    gamma: f64,
    /// Orders above the lowest reproducing one that `auto` may try for better behaviour off
    /// the route (0: always the lowest).
    #[arg(long, default_value_t = 3)]
    extra_orders: u32,
    /// The paper's method: iterations per order before giving up.
    #[arg(long, default_value_t = 200)]
    max_iterations: u32,
    /// The paper's method: seed of the random first policy.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Write the model here (atomically).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Report learning progress on stderr.
    #[arg(long)]
    progress: bool,
}

/// A refusal with its message.
pub(super) struct Bad(pub String);

pub(super) fn bad(msg: impl Into<String>) -> Bad {
    Bad(msg.into())
}

/// `NXxNY`.
pub(super) fn parse_grid(s: &str) -> Result<(u32, u32), Bad> {
    let (a, b) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| bad(format!("--grid `{s}`: expected NXxNY, e.g. 10x10")))?;
    let n = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|_| bad(format!("--grid `{s}`: `{v}` is not a whole number")))
    };
    Ok((n(a)?, n(b)?))
}

/// `XMIN,YMIN,XMAX,YMAX`.
pub(super) fn parse_arena(s: &str) -> Result<Arena, Bad> {
    let v: Vec<&str> = s.split(',').collect();
    if v.len() != 4 {
        return Err(bad(format!(
            "--arena `{s}`: expected XMIN,YMIN,XMAX,YMAX (four numbers)"
        )));
    }
    let mut n = [0.0; 4];
    for (i, p) in v.iter().enumerate() {
        n[i] = p
            .trim()
            .parse::<f64>()
            .map_err(|_| bad(format!("--arena `{s}`: `{p}` is not a number")))?;
    }
    Ok(Arena {
        xmin: n[0],
        ymin: n[1],
        xmax: n[2],
        ymax: n[3],
    })
}

/// `C,R`.
pub(super) fn parse_cell(flag: &str, s: &str) -> Result<Cell, Bad> {
    let (a, b) = s
        .split_once(',')
        .ok_or_else(|| bad(format!("{flag} `{s}`: expected COL,ROW, e.g. 3,4")))?;
    let n = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|_| bad(format!("{flag} `{s}`: `{v}` is not a cell index (0 or more)")))
    };
    Ok(Cell::new(n(a)?, n(b)?))
}

/// Grid and arena from the arguments, completed from a config file.
fn grid_of(args: &Args) -> Result<Grid, Bad> {
    let mut dims = args.grid.as_deref().map(parse_grid).transpose()?;
    let mut arena = args.arena.as_deref().map(parse_arena).transpose()?;
    if let Some(path) = &args.config
        && (dims.is_none() || arena.is_none())
    {
        let (cd, ca) = from_config(path)?;
        dims = dims.or(cd);
        arena = arena.or(ca);
    }
    let (nx, ny) = dims.ok_or_else(|| bad("the grid is not given: use --grid NXxNY (or --config)"))?;
    let arena = arena.ok_or_else(|| {
        bad("the arena is not given: use --arena XMIN,YMIN,XMAX,YMAX (or --config)")
    })?;
    Grid::new(nx, ny, arena).map_err(|e| bad(e.to_string()))
}

fn from_config(path: &Path) -> Result<(Option<(u32, u32)>, Option<Arena>), Bad> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| bad(format!("config {}: {e}", path.display())))?;
    let doc: toml::Table = text
        .parse()
        .map_err(|e| bad(format!("config {}: {e}", path.display())))?;
    let Some(t) = doc.get("arena").and_then(|v| v.as_table()) else {
        return Ok((None, None));
    };
    let num = |k: &str| -> Result<Option<f64>, Bad> {
        match t.get(k) {
            None => Ok(None),
            Some(v) => v
                .as_float()
                .or_else(|| v.as_integer().map(|i| i as f64))
                .map(Some)
                .ok_or_else(|| bad(format!("config {}: [arena] {k} is not a number", path.display()))),
        }
    };
    let int = |k: &str| -> Result<Option<u32>, Bad> {
        match t.get(k) {
            None => Ok(None),
            Some(v) => v
                .as_integer()
                .and_then(|i| u32::try_from(i).ok())
                .map(Some)
                .ok_or_else(|| {
                    bad(format!("config {}: [arena] {k} is not a whole number", path.display()))
                }),
        }
    };
    let dims = match (int("nx")?, int("ny")?) {
        (Some(a), Some(b)) => Some((a, b)),
        _ => None,
    };
    let arena = match (num("xmin")?, num("ymin")?, num("xmax")?, num("ymax")?) {
        (Some(xmin), Some(ymin), Some(xmax), Some(ymax)) => Some(Arena {
            xmin,
            ymin,
            xmax,
            ymax,
        }),
        _ => None,
    };
    Ok((dims, arena))
}

fn options(args: &Args) -> Result<LearnOptions, Bad> {
    let basis = match args.basis.as_str() {
        "legendre" => BasisKind::Legendre,
        "indicator" => BasisKind::Indicator,
        other => return Err(bad(format!("--basis `{other}`: use legendre or indicator"))),
    };
    let order = match args.order.as_str() {
        "auto" => OrderChoice::Auto {
            max: args.max_order,
        },
        n => OrderChoice::Fixed(
            n.parse()
                .map_err(|_| bad(format!("--order `{n}`: use auto or a whole number")))?,
        ),
    };
    let method = Method::parse(&args.method)
        .ok_or_else(|| bad(format!("--method `{}`: use exact or paper", args.method)))?;
    let reward = match args.reward.as_str() {
        "auto" => RewardChoice::Auto,
        "position" => RewardChoice::Position,
        "directional" => RewardChoice::Directional,
        other => {
            return Err(bad(format!(
                "--reward `{other}`: use auto, position or directional"
            )));
        }
    };
    Ok(LearnOptions {
        basis,
        order,
        method,
        reward,
        gamma: args.gamma,
        max_iterations: args.max_iterations,
        seed: args.seed,
        extra_orders: args.extra_orders,
        ..LearnOptions::default()
    })
}

pub fn run(args: Args) -> ExitCode {
    match learn_cmd(&args) {
        Ok(code) => code,
        Err(Bad(m)) => {
            eprintln!("apprentice learn: {m}");
            ExitCode::from(exit::BAD_INPUT)
        }
    }
}

fn learn_cmd(args: &Args) -> Result<ExitCode, Bad> {
    let grid = grid_of(args)?;
    let opts = options(args)?;
    let samples = read_csv(&args.demo).map_err(|e| bad(e.to_string()))?;
    let cleaned = clean_samples(&grid, &samples, &args.demo)?;
    let progress = args.progress;
    let learned = learn(&grid, &cleaned.route, &opts, &mut |p| {
        if progress {
            eprintln!(
                "learn: {:?} order {} iteration {}",
                p.stage,
                p.order.map_or("-".into(), |o| o.to_string()),
                p.iteration
            );
        }
        ControlFlow::Continue(())
    })
    .map_err(|e| bad(e.to_string()))?;
    if let Some(out) = &args.out {
        learned.model.save(out).map_err(|e| bad(e.to_string()))?;
    }
    let mut json = serde_json::to_value(&learned.summary).map_err(|e| bad(e.to_string()))?;
    if let Some(obj) = json.as_object_mut() {
        obj.insert(
            "cleaning".into(),
            serde_json::json!({
                "samples": samples.len(),
                "outliers_dropped": cleaned.outliers.len(),
                "gaps_bridged": cleaned.gaps_bridged,
                "loops_removed": cleaned.loops_removed,
            }),
        );
        obj.insert(
            "model".into(),
            args.out
                .as_ref()
                .map_or(serde_json::Value::Null, |p| p.display().to_string().into()),
        );
    }
    println!("{json}");
    if learned.summary.reproduced {
        Ok(ExitCode::SUCCESS)
    } else {
        if let Some(why) = &learned.summary.position_only.reason
            && learned.summary.reward == "position"
        {
            eprintln!("apprentice learn: not reproduced: {why}");
        } else {
            eprintln!("apprentice learn: the learned policy does not reproduce the demonstration");
        }
        Ok(ExitCode::from(exit::NOT_REPRODUCED))
    }
}

fn clean_samples(
    grid: &Grid,
    samples: &[Sample],
    file: &Path,
) -> Result<apprentice_learn::clean::Cleaned, Bad> {
    let line = |i: usize| {
        samples
            .get(i)
            .map_or_else(|| format!("sample {i}"), |s| format!("line {}", s.line))
    };
    let opts = CleanOptions::default();
    let timed = samples.iter().all(|s| s.t.is_some());
    let result = if timed {
        let track: Vec<(f64, f64, f64)> = samples
            .iter()
            .map(|s| (s.t.unwrap_or(0.0), s.x, s.y))
            .collect();
        clean_track(grid, &track, &opts)
    } else {
        let track: Vec<(f64, f64)> = samples.iter().map(|s| (s.x, s.y)).collect();
        clean_untimed(grid, &track, &opts)
    };
    result.map_err(|e| bad(format!("{}: {}", file.display(), e.describe(&line))))
}
