//! `apprentice learn`: a recorded demonstration (CSV) in, a route model out.
//!
//! Prints one JSON object: the learner's summary (`reproduced`, `basis`, `order`,
//! `coefficients`, `iterations`, `total_ms`, `lp_ms`, `demo_cells`, …) plus what cleaning did and
//! where the model went. Exit 0 when the learned policy drives the demonstrated route, 3 when it
//! does not (the model is still written, marked so), 2 on bad input.

use super::exit;
use apprentice::config::{Basis as ConfigBasis, Config, Order as ConfigOrder};
use apprentice_learn::basis::BasisKind;
use apprentice_learn::clean::{CleanOptions, clean_track, clean_untimed};
use apprentice_learn::demo::{Sample, read_csv};
use apprentice_learn::grid::{Arena, Cell, Grid};
use apprentice_learn::learn::{LearnOptions, Method, OrderChoice, RewardChoice, learn};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
#[command(
    after_help = "Exit status: 0 reproduced, 3 not reproduced (the model is still \
written, marked so), 2 bad input, 78 a configuration that is refused."
)]
pub struct Args {
    /// Demonstration CSV (header with `x`, `y`, optional `t`, `theta`).
    #[arg(long)]
    demo: PathBuf,
    /// Grid size, NXxNY (e.g. 10x10). Default: `[grid]` of --config.
    #[arg(long)]
    grid: Option<String>,
    /// Arena in metres, XMIN,YMIN,XMAX,YMAX. Default: `[arena]` of --config.
    #[arg(long, allow_hyphen_values = true)]
    arena: Option<String>,
    /// The daemon's configuration (apprentice.toml): `[arena]`, `[grid]` and `[learning]`
    /// (gamma, basis, order, max_order, extra_orders) give what the flags leave out.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Basis of the reward surface: legendre (default) or indicator.
    #[arg(long)]
    basis: Option<String>,
    /// Legendre order: auto (default; the lowest that reproduces, from 2) or a number.
    #[arg(long)]
    order: Option<String>,
    /// Highest order `auto` tries (default: the larger grid side).
    #[arg(long)]
    max_order: Option<u32>,
    /// Learner: exact (default) or paper.
    #[arg(long, default_value = "exact")]
    method: String,
    /// What the reward depends on: auto, position or directional.
    #[arg(long, default_value = "auto")]
    reward: String,
    /// Discount factor in [0, 1) (default 0.9).
    #[arg(long, allow_hyphen_values = true)]
    gamma: Option<f64>,
    /// Orders above the lowest reproducing one that `auto` may try for better behaviour off
    /// the route (0: always the lowest; default 4).
    #[arg(long)]
    extra_orders: Option<u32>,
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

/// A refusal: its message and exit code.
pub(super) struct Bad {
    pub code: u8,
    pub msg: String,
}

/// Bad input (exit 2).
pub(super) fn bad(msg: impl Into<String>) -> Bad {
    Bad {
        code: exit::BAD_INPUT,
        msg: msg.into(),
    }
}

impl Bad {
    pub(super) fn exit(self, command: &str) -> ExitCode {
        eprintln!("apprentice {command}: {}", self.msg);
        ExitCode::from(self.code)
    }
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
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| bad(format!("--arena `{s}`: `{p}` is not a number")))?;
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
        v.trim().parse::<u32>().map_err(|_| {
            bad(format!(
                "{flag} `{s}`: `{v}` is not a cell index (0 or more)"
            ))
        })
    };
    Ok(Cell::new(n(a)?, n(b)?))
}

/// The configuration file, checked as the daemon checks it; a refused one exits 78
/// (EX_CONFIG), as the daemon does, with the file, line and key named.
pub(super) fn load_config(path: &Path) -> Result<Config, Bad> {
    Config::load(path).map_err(|e| Bad {
        code: exit::CONFIG,
        msg: e.to_string(),
    })
}

/// The grid of a configuration.
pub(super) fn config_grid(c: &Config) -> Result<Grid, Bad> {
    let a = &c.arena;
    let arena = Arena {
        xmin: a.xmin,
        ymin: a.ymin,
        xmax: a.xmax,
        ymax: a.ymax,
    };
    Grid::new(c.grid.nx, c.grid.ny, arena).map_err(|e| bad(format!("configuration: {e}")))
}

/// Grid and arena from the flags, the rest from the configuration.
fn grid_of(args: &Args, config: Option<&Config>) -> Result<Grid, Bad> {
    let dims = args.grid.as_deref().map(parse_grid).transpose()?;
    let arena = args.arena.as_deref().map(parse_arena).transpose()?;
    let (nx, ny) = match (dims, config) {
        (Some(d), _) => d,
        (None, Some(c)) => (c.grid.nx, c.grid.ny),
        (None, None) => return Err(bad("the grid is not given: use --grid NXxNY (or --config)")),
    };
    let arena = match (arena, config) {
        (Some(a), _) => a,
        (None, Some(c)) => config_grid(c)?.arena(),
        (None, None) => {
            return Err(bad(
                "the arena is not given: use --arena XMIN,YMIN,XMAX,YMAX (or --config)",
            ));
        }
    };
    let flag = if args.grid.is_some() || args.arena.is_some() {
        "--grid/--arena"
    } else {
        "configuration"
    };
    Grid::new(nx, ny, arena).map_err(|e| bad(format!("{flag}: {e}")))
}

fn options(args: &Args, config: Option<&Config>) -> Result<LearnOptions, Bad> {
    let learning = config.map(|c| c.learning);
    let basis = match args.basis.as_deref() {
        None => match learning.map(|l| l.basis) {
            Some(ConfigBasis::Indicator) => BasisKind::Indicator,
            _ => BasisKind::Legendre,
        },
        Some("legendre") => BasisKind::Legendre,
        Some("indicator") => BasisKind::Indicator,
        Some(other) => return Err(bad(format!("--basis `{other}`: use legendre or indicator"))),
    };
    let max = args.max_order.or(learning.map(|l| l.max_order));
    let order = match args.order.as_deref() {
        None => match learning.map(|l| l.order) {
            Some(ConfigOrder::Fixed(n)) => OrderChoice::Fixed(n),
            _ => OrderChoice::Auto { max },
        },
        Some("auto") => OrderChoice::Auto { max },
        Some(n) => OrderChoice::Fixed(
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
    let gamma = args.gamma.or(learning.map(|l| l.gamma)).unwrap_or(0.9);
    if !(gamma.is_finite() && (0.0..1.0).contains(&gamma)) {
        return Err(bad(format!(
            "--gamma {gamma}: the discount must be at least 0 and less than 1"
        )));
    }
    Ok(LearnOptions {
        basis,
        order,
        method,
        reward,
        gamma,
        max_iterations: args.max_iterations,
        seed: args.seed,
        extra_orders: args
            .extra_orders
            .or(learning.map(|l| l.extra_orders))
            .unwrap_or(LearnOptions::default().extra_orders),
        ..LearnOptions::default()
    })
}

pub fn run(args: Args) -> ExitCode {
    learn_cmd(&args).unwrap_or_else(|b| b.exit("learn"))
}

fn learn_cmd(args: &Args) -> Result<ExitCode, Bad> {
    let config = args.config.as_deref().map(load_config).transpose()?;
    let grid = grid_of(args, config.as_ref())?;
    let opts = options(args, config.as_ref())?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    fn extra_orders(flags: &[&str], config: Option<&Config>) -> u32 {
        let argv = ["learn", "--demo", "demo.csv"]
            .into_iter()
            .chain(flags.iter().copied());
        match options(&Cli::parse_from(argv).args, config) {
            Ok(o) => o.extra_orders,
            Err(_) => panic!("options refused {flags:?}"),
        }
    }

    #[test]
    fn extra_orders_come_from_the_flag_then_the_configuration_then_the_default() {
        let mut c = Config::default();
        c.learning.extra_orders = 0;
        assert_eq!(extra_orders(&[], Some(&c)), 0);
        assert_eq!(extra_orders(&["--extra-orders", "5"], Some(&c)), 5);
        assert_eq!(
            extra_orders(&[], None),
            LearnOptions::default().extra_orders
        );
    }
}
