//! `apprentice bench`: the paper's Fig. 5 — number of states against total learning time,
//! iterations and optimiser time, for both bases and both methods — as a table on stdout, and
//! `fig5.svg` and `fig5.json` in the output directory. A progress bar goes to stderr.

use super::learn::{Bad, bad};
use apprentice_learn::basis::BasisKind;
use apprentice_learn::fig5::{self, Fig5Options, RouteFamily};
use apprentice_learn::learn::{Method, OrderChoice};
use apprentice_learn::model::write_atomic;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Grid sides, comma-separated (square grids from 5×5 up).
    #[arg(long, default_value = "5,10,15,20")]
    sizes: String,
    /// Methods: paper, exact.
    #[arg(long, default_value = "paper,exact")]
    methods: String,
    /// Bases: legendre, indicator.
    #[arg(long, default_value = "legendre,indicator")]
    bases: String,
    /// Learns per configuration, each from the next seed (the mean is reported, as the
    /// paper's Fig. 5 averages: its method starts from a random policy).
    #[arg(long, default_value_t = 3)]
    repeats: u32,
    /// Seed of the paper's random first policy in the first repeat (repeat i uses SEED + i).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Turns of the staircase route, its legs scaled with the grid (the same shape on every
    /// size).
    #[arg(long, default_value_t = 3, conflicts_with = "step")]
    turns: u32,
    /// Instead of --turns: a staircase with a turn every this many cells (more turns on
    /// larger grids).
    #[arg(long)]
    step: Option<u32>,
    /// Legendre order of the paper's method: auto (2, 3, … as the paper) or a number.
    #[arg(long, default_value = "auto")]
    paper_order: String,
    /// The paper's method gives up after this many iterations (indicator basis, fixed order);
    /// the table counts the runs that found their reward before it.
    #[arg(long, default_value_t = fig5::MAX_ITERATIONS)]
    max_iterations: u32,
    /// The paper's method with --paper-order auto: iterations per order before the next.
    #[arg(long, default_value_t = 15)]
    order_iterations: u32,
    /// Discount factor.
    #[arg(long, default_value_t = 0.9)]
    gamma: f64,
    /// A quick look: grids 5×5 and 8×8, one learn each (overrides --sizes and --repeats).
    #[arg(long)]
    quick: bool,
    /// Directory for fig5.svg and fig5.json (created if missing).
    #[arg(long, default_value = ".")]
    out: PathBuf,
}

pub fn run(args: Args) -> ExitCode {
    match bench(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(b) => b.exit("bench"),
    }
}

fn list<T>(flag: &str, s: &str, f: impl Fn(&str) -> Option<T>) -> Result<Vec<T>, Bad> {
    s.split(',')
        .map(|p| f(p.trim()).ok_or_else(|| bad(format!("{flag}: `{p}` is not recognised"))))
        .collect()
}

fn bench(args: &Args) -> Result<(), Bad> {
    let sizes = if args.quick {
        "5,8"
    } else {
        args.sizes.as_str()
    };
    let sizes = list("--sizes", sizes, |p| {
        p.parse::<u32>().ok().filter(|n| (2..=200).contains(n))
    })?;
    let methods = list("--methods", &args.methods, Method::parse)?;
    let bases = list("--bases", &args.bases, |p| match p {
        "legendre" => Some(BasisKind::Legendre),
        "indicator" => Some(BasisKind::Indicator),
        _ => None,
    })?;
    let paper_order = match args.paper_order.as_str() {
        "auto" => OrderChoice::Auto { max: None },
        n => OrderChoice::Fixed(
            n.parse()
                .map_err(|_| bad(format!("--paper-order `{n}`: use auto or a whole number")))?,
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
    let opts = Fig5Options {
        sizes,
        methods,
        bases,
        repeats: if args.quick { 1 } else { args.repeats.max(1) },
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
        eprintln!();
    }
    print!("{}", fig5::table(&rows));
    std::fs::create_dir_all(&args.out).map_err(|e| bad(format!("{}: {e}", args.out.display())))?;
    let svg = args.out.join("fig5.svg");
    write_atomic(&svg, fig5::figure(&rows).as_bytes())
        .map_err(|e| bad(format!("{}: {e}", svg.display())))?;
    let json = args.out.join("fig5.json");
    let text = serde_json::to_string_pretty(&rows).map_err(|e| bad(e.to_string()))?;
    write_atomic(&json, text.as_bytes()).map_err(|e| bad(format!("{}: {e}", json.display())))?;
    Ok(())
}
