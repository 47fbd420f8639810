//! `apprentice bench`: the paper's Fig. 5 — number of states against total learning time,
//! iterations and optimiser time, for both bases and both methods — as a table on stdout, and
//! `fig5.svg` and `fig5.json` in the output directory. A progress bar goes to stderr.

use super::learn::{Bad, bad};
use apprentice_learn::basis::BasisKind;
use apprentice_learn::fig5::{self, Fig5Options, RouteFamily};
use apprentice_learn::learn::{MAX_INDICATOR_CELLS, MAX_ORDER, Method, OrderChoice};
use apprentice_learn::model::write_atomic;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
#[command(
    after_help = "Exit status: 0 the table is printed and the figure written, 2 bad input \
(an option out of range, an unusable --out: refused before anything runs)."
)]
pub struct Args {
    /// Grid sides, comma-separated: square grids from 5×5 up to 256×256 (200×200 when the
    /// indicator basis is among --bases: it takes at most 40 000 cells).
    #[arg(long, default_value = "5,10,15,20", allow_hyphen_values = true)]
    sizes: String,
    /// Methods: paper, exact.
    #[arg(long, default_value = "paper,exact")]
    methods: String,
    /// Bases: legendre, indicator.
    #[arg(long, default_value = "legendre,indicator")]
    bases: String,
    /// Learns per configuration (at least 1), each from the next seed (the mean is reported,
    /// as the paper's Fig. 5 averages: its method starts from a random policy).
    #[arg(long, default_value_t = 3, allow_negative_numbers = true, value_parser = super::whole_u32)]
    repeats: u32,
    /// Seed of the paper's random first policy in the first repeat (repeat i uses SEED + i).
    #[arg(long, default_value_t = 1, allow_negative_numbers = true, value_parser = super::whole_u64)]
    seed: u64,
    /// Turns of the staircase route, its legs scaled with the grid (the same shape on every
    /// size; 0 is a straight route).
    #[arg(
        long,
        default_value_t = 3,
        conflicts_with = "step",
        allow_negative_numbers = true,
        value_parser = super::whole_u32
    )]
    turns: u32,
    /// Instead of --turns: a staircase with a turn every this many cells, at least 2 (more
    /// turns on larger grids).
    #[arg(long, allow_negative_numbers = true, value_parser = super::whole_u32)]
    step: Option<u32>,
    /// Legendre order of the paper's method: auto (2, 3, … as the paper) or a number from 1
    /// to 64.
    #[arg(long, default_value = "auto", allow_hyphen_values = true)]
    paper_order: String,
    /// The paper's method gives up after this many iterations (indicator basis, fixed order);
    /// the table counts the runs that found their reward before it.
    #[arg(
        long,
        default_value_t = fig5::MAX_ITERATIONS,
        allow_negative_numbers = true,
        value_parser = super::whole_u32
    )]
    max_iterations: u32,
    /// The paper's method with --paper-order auto: iterations per order before the next.
    #[arg(long, default_value_t = 15, allow_negative_numbers = true, value_parser = super::whole_u32)]
    order_iterations: u32,
    /// Discount factor, greater than 0 and less than 1.
    #[arg(long, default_value_t = 0.9, allow_negative_numbers = true)]
    gamma: f64,
    /// A quick look: grids 5×5 and 8×8, one learn each (overrides --sizes and --repeats).
    #[arg(long)]
    quick: bool,
    /// Directory for fig5.svg and fig5.json (created if missing; checked before the run).
    #[arg(long, default_value = ".")]
    out: PathBuf,
}

/// The smallest grid side: the staircase's three turns need room.
const MIN_SIZE: u32 = 5;

pub fn run(args: Args) -> ExitCode {
    match bench(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(b) => b.exit("bench"),
    }
}

fn list<T>(
    flag: &str,
    s: &str,
    expected: &str,
    f: impl Fn(&str) -> Option<T>,
) -> Result<Vec<T>, Bad> {
    s.split(',')
        .map(|p| f(p.trim()).ok_or_else(|| bad(format!("{flag} `{}`: {expected}", p.trim()))))
        .collect()
}

fn bench(args: &Args) -> Result<(), Bad> {
    let bases = list(
        "--bases",
        &args.bases,
        "use legendre or indicator",
        |p| match p {
            "legendre" => Some(BasisKind::Legendre),
            "indicator" => Some(BasisKind::Indicator),
            _ => None,
        },
    )?;
    let sizes = if args.quick {
        "5,8"
    } else {
        args.sizes.as_str()
    };
    // The grid limit, lower when the indicator basis (one LP variable per cell) is run.
    let grid_max = *super::learn::GRID_SIDE.end();
    let largest = if bases.contains(&BasisKind::Indicator) {
        u32::try_from(MAX_INDICATOR_CELLS.isqrt()).map_or(grid_max, |n| n.min(grid_max))
    } else {
        grid_max
    };
    let expected = format!(
        "expected a grid side from {MIN_SIZE} to {largest}{}",
        if bases.contains(&BasisKind::Indicator) {
            format!(" (the indicator basis takes at most {MAX_INDICATOR_CELLS} cells)")
        } else {
            String::new()
        }
    );
    let sizes = list("--sizes", sizes, &expected, |p| {
        p.parse::<u32>()
            .ok()
            .filter(|n| (MIN_SIZE..=largest).contains(n))
    })?;
    let methods = list(
        "--methods",
        &args.methods,
        "use paper or exact",
        Method::parse,
    )?;
    let paper_order = match args.paper_order.trim() {
        "auto" => OrderChoice::Auto { max: None },
        n => OrderChoice::Fixed(
            n.parse()
                .ok()
                .filter(|o| (1..=MAX_ORDER).contains(o))
                .ok_or_else(|| {
                    bad(format!(
                        "--paper-order `{n}`: use auto or a whole number from 1 to {MAX_ORDER}"
                    ))
                })?,
        ),
    };
    // Refused here, naming the flag, rather than by the first learn of the run.
    for (flag, n) in [
        ("--max-iterations", args.max_iterations),
        ("--order-iterations", args.order_iterations),
    ] {
        if n == 0 {
            return Err(bad(format!(
                "{flag} 0: the paper's method needs at least 1 iteration"
            )));
        }
    }
    if args.repeats == 0 {
        return Err(bad(
            "--repeats 0: at least 1 learn per configuration is needed",
        ));
    }
    if let Some(step) = args.step
        && step < 2
    {
        return Err(bad(format!(
            "--step {step}: a turn every 2 or more cells is expected"
        )));
    }
    if !super::learn::gamma_usable(args.gamma) {
        return Err(bad(format!(
            "--gamma {}: the discount must be greater than 0 and less than 1",
            args.gamma
        )));
    }
    // Checked now, not after a run of minutes.
    super::usable_out_dir("--out", &args.out).map_err(bad)?;
    let opts = Fig5Options {
        sizes,
        methods,
        bases,
        repeats: if args.quick { 1 } else { args.repeats },
        seed: args.seed,
        route: match args.step {
            Some(step) => RouteFamily::Step(step),
            None => RouteFamily::Turns(args.turns),
        },
        paper_order,
        gamma: args.gamma,
        max_iterations: args.max_iterations,
        order_iterations: args.order_iterations,
        ..Fig5Options::default()
    };
    let tty = std::io::stderr().is_terminal();
    let rows = fig5::run(&opts, &mut |done, total, what| {
        let width = 30;
        let filled = done * width / total.max(1);
        let bar = format!(
            "[{}{}] {done}/{total} {what}",
            "=".repeat(filled),
            " ".repeat(width - filled)
        );
        let mut err = std::io::stderr();
        // Redraw in place on a terminal, one line per step otherwise (logs stay readable).
        let _ = if tty {
            write!(err, "\r{bar:<70}")
        } else {
            writeln!(err, "{bar}")
        };
        let _ = err.flush();
    })
    .map_err(|e| bad(e.to_string()))?;
    if tty {
        errln!("");
    }
    super::write_stdout(&fig5::table(&rows));
    let svg = args.out.join("fig5.svg");
    write_atomic(&svg, fig5::figure(&rows).as_bytes())
        .map_err(|e| bad(format!("{}: {e}", svg.display())))?;
    let json = args.out.join("fig5.json");
    let text = serde_json::to_string_pretty(&rows).map_err(|e| bad(e.to_string()))?;
    write_atomic(&json, text.as_bytes()).map_err(|e| bad(format!("{}: {e}", json.display())))?;
    Ok(())
}
