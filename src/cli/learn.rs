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
use apprentice_learn::learn::{LearnOptions, MAX_ORDER, Method, OrderChoice, RewardChoice, learn};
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
    /// Grid size, NXxNY (e.g. 10x10), 2 to 256 cells per side. Default: `[grid]` of --config.
    #[arg(long, allow_hyphen_values = true)]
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
    /// Legendre order: auto (default; the lowest that reproduces, from 2 up to --max-order)
    /// or a whole number from 1 to 64.
    #[arg(long, allow_hyphen_values = true)]
    order: Option<String>,
    /// Highest order `auto` tries, 2 to 64 (default: `learning.max_order` of --config, 8 when
    /// the file leaves it out; without --config the larger grid side, at most 64).
    #[arg(long, allow_negative_numbers = true, value_parser = super::whole_u32)]
    max_order: Option<u32>,
    /// Learner: exact (default) or paper.
    #[arg(long, default_value = "exact")]
    method: String,
    /// What the reward depends on: auto, position or directional.
    #[arg(long, default_value = "auto")]
    reward: String,
    /// Discount factor, greater than 0 and less than 1 (default 0.9, or `learning.gamma` of
    /// --config).
    #[arg(long, allow_hyphen_values = true)]
    gamma: Option<f64>,
    /// Orders above the lowest reproducing one that `auto` may try for better behaviour off
    /// the route (0: always the lowest; default 4).
    #[arg(long, allow_negative_numbers = true, value_parser = super::whole_u32)]
    extra_orders: Option<u32>,
    /// The paper's method: iterations per order before giving up (at least 1).
    #[arg(long, default_value_t = 200, allow_negative_numbers = true, value_parser = super::whole_u32)]
    max_iterations: u32,
    /// The paper's method: seed of the random first policy.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true, value_parser = super::whole_u64)]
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
        errln!("apprentice {command}: {}", self.msg);
        ExitCode::from(self.code)
    }
}

/// Cells per grid side, as the configuration allows them (`grid.nx`, `grid.ny`: 2 to
/// [`apprentice::config::MAX_CELLS_PER_AXIS`]; the test below checks the two agree).
pub(super) const GRID_SIDE: std::ops::RangeInclusive<u32> =
    2..=apprentice::config::MAX_CELLS_PER_AXIS as u32;

/// A whole number `v` of the option value `s`: its problem named as "`v` is …".
fn whole_part(v: &str, what: &str) -> Result<u64, String> {
    let t = v.trim();
    let digits = |d: &str| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit());
    if let Some(rest) = t.strip_prefix('-')
        && digits(rest)
    {
        return Err(format!("`{v}` is negative: {what}"));
    }
    if !digits(t) {
        return Err(format!("`{v}` is not a whole number: {what}"));
    }
    t.parse::<u64>()
        .map_err(|_| format!("`{v}` is too large: {what}"))
}

/// `NXxNY`, each side in [`GRID_SIDE`].
pub(super) fn parse_grid(s: &str) -> Result<(u32, u32), Bad> {
    let parts: Vec<&str> = s.split(['x', 'X']).collect();
    let [a, b] = parts[..] else {
        return Err(bad(format!(
            "--grid `{s}`: expected NXxNY, two whole numbers, e.g. 10x10"
        )));
    };
    let (lo, hi) = (GRID_SIDE.start(), GRID_SIDE.end());
    let what = format!("expected {lo} to {hi} cells per side");
    let n = |v: &str| {
        let n = whole_part(v, &what).map_err(|e| bad(format!("--grid `{s}`: {e}")))?;
        let too = if n < u64::from(*lo) { "small" } else { "large" };
        u32::try_from(n)
            .ok()
            .filter(|n| GRID_SIDE.contains(n))
            .ok_or_else(|| {
                bad(format!(
                    "--grid `{s}`: `{}` is too {too}: {what} (as the configuration's \
                     grid.nx and grid.ny)",
                    v.trim()
                ))
            })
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
    let parts: Vec<&str> = s.split(',').collect();
    let [a, b] = parts[..] else {
        return Err(bad(format!(
            "{flag} `{s}`: expected COL,ROW, two cell indices, e.g. 3,4"
        )));
    };
    let n = |v: &str| {
        let what = "expected a cell index, 0 or more";
        whole_part(v, what)
            .and_then(|n| u32::try_from(n).map_err(|_| format!("`{v}` is too large: {what}")))
            .map_err(|e| bad(format!("{flag} `{s}`: {e}")))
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

/// The learner's options from the flags and the configuration, and warnings about flags that
/// have no effect (as the configuration warns about the same combinations).
fn options(args: &Args, config: Option<&Config>) -> Result<(LearnOptions, Vec<String>), Bad> {
    let learning = config.map(|c| c.learning);
    let mut warnings = Vec::new();
    let basis = match args.basis.as_deref() {
        None => match learning.map(|l| l.basis) {
            Some(ConfigBasis::Indicator) => BasisKind::Indicator,
            _ => BasisKind::Legendre,
        },
        Some("legendre") => BasisKind::Legendre,
        Some("indicator") => BasisKind::Indicator,
        Some(other) => return Err(bad(format!("--basis `{other}`: use legendre or indicator"))),
    };
    let basis_source = if args.basis.is_some() {
        "--basis indicator"
    } else {
        "basis = \"indicator\" of --config"
    };
    if let Some(m) = args.max_order
        && !(2..=MAX_ORDER).contains(&m)
    {
        return Err(bad(format!(
            "--max-order {m}: the highest order `auto` tries must be from 2 to {MAX_ORDER}"
        )));
    }
    let max = args.max_order.or(learning.map(|l| l.max_order));
    // A fixed order, and where it comes from (to name it in a message).
    let fixed = match args.order.as_deref() {
        None => match learning.map(|l| l.order) {
            Some(ConfigOrder::Fixed(n)) => Some((n, format!("learning.order = {n} of --config"))),
            _ => None,
        },
        Some("auto") => None,
        Some(n) => {
            let order = n
                .trim()
                .parse::<u32>()
                .ok()
                .filter(|o| (1..=MAX_ORDER).contains(o))
                .ok_or_else(|| {
                    bad(format!(
                        "--order `{n}`: use auto or a whole number from 1 to {MAX_ORDER}"
                    ))
                })?;
            Some((order, format!("--order {order}")))
        }
    };
    let order = match &fixed {
        Some((n, _)) => OrderChoice::Fixed(*n),
        None => OrderChoice::Auto { max },
    };
    if basis == BasisKind::Indicator {
        if let Some((_, source)) = &fixed {
            warnings.push(format!("{source} is ignored with {basis_source}"));
        }
        if let Some(m) = args.max_order {
            warnings.push(format!("--max-order {m} is ignored with {basis_source}"));
        }
    } else if let (Some((n, source)), Some(m)) = (&fixed, args.max_order) {
        // `--max-order` bounds `auto` only: with a fixed order it would be silently ignored.
        if *n > m {
            return Err(bad(format!(
                "{source} is above --max-order {m}: --max-order bounds only --order auto; \
                 give one or the other"
            )));
        }
        warnings.push(format!(
            "--max-order {m} is ignored: {source} fixes the order (--max-order bounds only \
             --order auto)"
        ));
    }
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
    if !gamma_usable(gamma) {
        return Err(bad(format!(
            "--gamma {gamma}: the discount must be greater than 0 and less than 1"
        )));
    }
    if method == Method::Paper && args.max_iterations == 0 {
        return Err(bad(
            "--max-iterations 0: the paper's method needs at least 1 iteration",
        ));
    }
    let opts = LearnOptions {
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
    };
    Ok((opts, warnings))
}

/// A discount the configuration accepts: 0 < gamma < 1 (`learning.gamma`), for every
/// command's `--gamma`.
pub(super) fn gamma_usable(gamma: f64) -> bool {
    gamma.is_finite() && gamma > 0.0 && gamma < 1.0
}

pub fn run(args: Args) -> ExitCode {
    learn_cmd(&args).unwrap_or_else(|b| b.exit("learn"))
}

fn learn_cmd(args: &Args) -> Result<ExitCode, Bad> {
    let config = args.config.as_deref().map(load_config).transpose()?;
    let grid = grid_of(args, config.as_ref())?;
    let (opts, warnings) = options(args, config.as_ref())?;
    for w in warnings {
        errln!("apprentice learn: warning: {w}");
    }
    let samples = read_csv(&args.demo).map_err(|e| bad(e.to_string()))?;
    let cleaned = clean_samples(&grid, &samples, &args.demo)?;
    let progress = args.progress;
    let learned = learn(&grid, &cleaned.route, &opts, &mut |p| {
        if progress {
            errln!(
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
    // The same report the daemon keeps of each learn (`models/<stamp>.learn.json`).
    let json = apprentice::daemon::learner::learn_report(
        &learned.summary,
        samples.len(),
        &cleaned,
        args.out.as_deref(),
    );
    outln!("{json}");
    if learned.summary.reproduced {
        Ok(ExitCode::SUCCESS)
    } else {
        if let Some(why) = &learned.summary.position_only.reason
            && learned.summary.reward == "position"
        {
            errln!("apprentice learn: not reproduced: {why}");
        } else {
            errln!("apprentice learn: the learned policy does not reproduce the demonstration");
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
            Ok((o, _)) => o.extra_orders,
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

    fn msg<T>(r: Result<T, Bad>) -> String {
        match r {
            Ok(_) => panic!("accepted"),
            Err(b) => {
                assert_eq!(b.code, exit::BAD_INPUT);
                b.msg
            }
        }
    }

    #[test]
    fn grids_are_two_sides_of_2_to_256_cells_and_the_problem_is_named() {
        assert_eq!(parse_grid("10x12").ok(), Some((10, 12)));
        assert_eq!(parse_grid("2X256").ok(), Some((2, 256)));
        let m = msg(parse_grid("10x10x10"));
        assert!(m.contains("`10x10x10`") && m.contains("NXxNY"), "{m}");
        assert!(!m.contains("`10x10`"), "{m}");
        let m = msg(parse_grid("99999999999x2"));
        assert!(
            m.contains("`99999999999` is too large") && m.contains("2 to 256"),
            "{m}"
        );
        let m = msg(parse_grid("-5x10"));
        assert!(
            m.contains("`-5` is negative") && m.contains("2 to 256"),
            "{m}"
        );
        for (g, side, too) in [("1x10", "1", "small"), ("257x10", "257", "large")] {
            let m = msg(parse_grid(g));
            assert!(
                m.starts_with("--grid") && m.contains(&format!("`{side}` is too {too}")),
                "{m}"
            );
        }
        assert!(msg(parse_grid("300x300")).contains("`300` is too large"));
    }

    /// [`GRID_SIDE`] is the configuration's own limit (`grid.nx`, `grid.ny`).
    #[test]
    fn the_grid_limits_are_the_configurations() {
        let with = |n: u32| {
            let mut c = Config::default();
            c.arena.xmin = 0.0;
            c.arena.ymin = 0.0;
            c.arena.xmax = 500.0;
            c.arena.ymax = 500.0;
            c.grid.nx = n;
            c.grid.ny = n;
            c.validate().is_ok()
        };
        assert!(with(*GRID_SIDE.start()) && with(*GRID_SIDE.end()));
        assert!(!with(GRID_SIDE.start() - 1) && !with(GRID_SIDE.end() + 1));
    }

    #[test]
    fn cells_are_two_indices_and_the_problem_is_named() {
        assert_eq!(parse_cell("--start", " 3 , 4 ").ok(), Some(Cell::new(3, 4)));
        let m = msg(parse_cell("--start", "1,2,3"));
        assert!(
            m.contains("--start `1,2,3`") && m.contains("COL,ROW"),
            "{m}"
        );
        assert!(!m.contains("`2,3`"), "{m}");
        let m = msg(parse_cell("--block", "-1,0"));
        assert!(m.contains("--block `-1,0`: `-1` is negative"), "{m}");
        let m = msg(parse_cell("--start", "1,99999999999"));
        assert!(m.contains("`99999999999` is too large"), "{m}");
    }

    fn refused(flags: &[&str], config: Option<&Config>) -> String {
        let argv = ["learn", "--demo", "demo.csv"]
            .into_iter()
            .chain(flags.iter().copied());
        msg(options(&Cli::parse_from(argv).args, config))
    }

    fn warned(flags: &[&str], config: Option<&Config>) -> Vec<String> {
        let argv = ["learn", "--demo", "demo.csv"]
            .into_iter()
            .chain(flags.iter().copied());
        match options(&Cli::parse_from(argv).args, config) {
            Ok((_, w)) => w,
            Err(b) => panic!("{flags:?} refused: {}", b.msg),
        }
    }

    #[test]
    fn negative_values_reach_the_parser_and_are_named() {
        let m = refused(&["--order", "-1"], None);
        assert!(m.contains("--order `-1`") && m.contains("1 to 64"), "{m}");
        assert!(refused(&["--order", "65"], None).contains("1 to 64"));
        assert!(refused(&["--order", "0"], None).contains("1 to 64"));
        let r = Cli::try_parse_from(["learn", "--demo", "d.csv", "--seed", "-1"]);
        let e = r.err().map(|e| e.to_string()).unwrap_or_default();
        assert!(
            e.contains("--seed") && e.contains("`-1` is negative"),
            "{e}"
        );
    }

    #[test]
    fn a_max_order_that_contradicts_the_order_is_refused_or_explained() {
        let m = refused(&["--max-order", "2", "--order", "5"], None);
        assert!(
            m.contains("--order 5") && m.contains("--max-order 2"),
            "{m}"
        );
        let w = warned(&["--max-order", "6", "--order", "5"], None);
        assert!(
            w.iter().any(|w| w.contains("--max-order 6 is ignored")),
            "{w:?}"
        );
        assert!(refused(&["--max-order", "1"], None).contains("2 to 64"));
        assert!(refused(&["--max-order", "65"], None).contains("2 to 64"));
        assert!(warned(&["--max-order", "6"], None).is_empty());
    }

    #[test]
    fn an_order_with_the_indicator_basis_is_warned_about_as_the_configuration_does() {
        let w = warned(&["--order", "3", "--basis", "indicator"], None);
        assert_eq!(w, ["--order 3 is ignored with --basis indicator"]);
        let mut c = Config::default();
        c.learning.basis = ConfigBasis::Indicator;
        c.learning.order = ConfigOrder::Fixed(3);
        // The configuration says the same of itself.
        assert!(
            c.warnings()
                .iter()
                .any(|w| w.contains("learning.order is ignored"))
        );
        let w = warned(&[], Some(&c));
        assert_eq!(
            w,
            ["learning.order = 3 of --config is ignored with basis = \"indicator\" of --config"]
        );
        assert!(warned(&["--basis", "indicator"], None).is_empty());
    }

    #[test]
    fn gamma_must_be_strictly_between_0_and_1_as_the_configuration_demands() {
        for g in ["0", "1", "-0.5", "1.5", "NaN"] {
            let m = refused(&["--gamma", g], None);
            assert!(m.contains("greater than 0 and less than 1"), "{g}: {m}");
        }
        let mut c = Config::default();
        c.learning.gamma = 0.0;
        assert!(
            c.validate().is_err(),
            "the configuration refuses gamma = 0 too"
        );
        assert!(warned(&["--gamma", "0.5"], None).is_empty());
    }
}
