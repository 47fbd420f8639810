//! Probe: the paper's method and the exact method on staircases, one run each (release).
//! `paper_probe SIZES STEPS [all|exact|paper]`, e.g. `paper_probe 5,10,15 2,5 paper`;
//! `MAXIT=n` caps the paper's iterations (per order), `REVERSE=1` drives the staircase
//! backwards, `TURNS=1` reads STEPS as numbers of turns (`synth::staircase_turns`),
//! `ORDER=auto|n` sets the paper's Legendre order (default 6), `SEED`, `GAMMA`, `ONLY=legendre`
//! or `ONLY=indicator` runs one basis.
use apprentice_learn::basis::BasisKind;
use apprentice_learn::grid::Grid;
use apprentice_learn::learn::{LearnOptions, Method, OrderChoice, RewardChoice, learn};
use apprentice_learn::route::Route;
use apprentice_learn::synth;
use std::ops::ControlFlow;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let sizes: Vec<u32> = args
        .get(1)
        .map(|s| s.split(',').filter_map(|x| x.parse().ok()).collect())
        .unwrap_or(vec![5, 10, 15, 20]);
    let steps: Vec<u32> = args
        .get(2)
        .map(|s| s.split(',').filter_map(|x| x.parse().ok()).collect())
        .unwrap_or(vec![2, 3]);
    let what = args.get(3).cloned().unwrap_or("all".into());
    for &n in &sizes {
        let g = Grid::unit(n, n)?;
        for &step in &steps {
            // TURNS=1: the second argument is a number of turns (the shape scaled to the grid).
            let mut cells = if std::env::var("TURNS").is_ok_and(|v| v == "1") {
                synth::staircase_turns(&g, step)
            } else {
                synth::staircase(&g, step)
            };
            if std::env::var("REVERSE").is_ok_and(|v| v == "1") {
                cells.reverse();
            }
            let r = Route::new(&g, cells)?;
            let max_iterations: u32 = std::env::var("MAXIT")
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(200);
            let mut configs = Vec::new();
            if what == "all" || what == "exact" {
                configs.push((
                    "exact L6",
                    Method::Exact,
                    BasisKind::Legendre,
                    OrderChoice::Fixed(6.min(n)),
                ));
                configs.push((
                    "exact auto",
                    Method::Exact,
                    BasisKind::Legendre,
                    OrderChoice::Auto { max: None },
                ));
            }
            if what == "all" || what == "paper" {
                // ORDER=auto or a number: the paper's Legendre order (default 6).
                let order = match std::env::var("ORDER").ok().as_deref() {
                    Some("auto") => OrderChoice::Auto { max: None },
                    Some(k) => OrderChoice::Fixed(k.parse::<u32>().unwrap_or(6).min(n)),
                    None => OrderChoice::Fixed(6.min(n)),
                };
                configs.push(("paper L", Method::Paper, BasisKind::Legendre, order));
                configs.push((
                    "paper ind",
                    Method::Paper,
                    BasisKind::Indicator,
                    OrderChoice::Fixed(6),
                ));
            }
            // ONLY=legendre|indicator: one basis of the paper's method (for profiling).
            if let Ok(only) = std::env::var("ONLY") {
                configs.retain(|c| c.1 != Method::Paper || c.2.name() == only);
            }
            for (name, method, basis, order) in configs {
                let o = LearnOptions {
                    method,
                    basis,
                    order,
                    reward: RewardChoice::Position,
                    extra_orders: 0,
                    max_iterations,
                    seed: std::env::var("SEED")
                        .ok()
                        .and_then(|v| v.parse().ok())
                        .unwrap_or(1),
                    gamma: std::env::var("GAMMA")
                        .ok()
                        .and_then(|v| v.parse().ok())
                        .unwrap_or(0.9),
                    ..LearnOptions::default()
                };
                let t = std::time::Instant::now();
                let l = learn(&g, &r, &o, &mut |_| ControlFlow::Continue(()))?;
                let s = &l.summary;
                println!(
                    "{n}x{n} step {step} {name:10}: reproduced {} order {:?} lowest {:?} iters {} total {:.1} ms lp {:.1} ms solves {} margin {:?}",
                    s.reproduced,
                    s.order,
                    s.lowest_order,
                    s.iterations,
                    t.elapsed().as_secs_f64() * 1e3,
                    s.lp_ms,
                    s.lp_solves,
                    s.margin
                );
            }
        }
    }
    Ok(())
}
