//! The paper's timing figure (Fig. 5): number of states against total learning time,
//! iterations and optimiser time, for both bases and both methods, on a route with many turns.
//!
//! Each configuration learns the same route — by default a staircase from the south-west to
//! the north-east corner with 3 turns, its legs scaled with the grid ("the complex path (path
//! with maximum number of permissible turns)": with the same shape on every size, the same
//! Legendre order can express it, so the states grow and the problem does not; see
//! docs/learning.md for why 3) — on square grids of growing size. The paper's method starts
//! from a seeded random policy and its time depends a lot on that draw (at 10×10, 51–84
//! iterations with Legendre and 77–219 with indicators over seeds 1–8), so each repeat takes
//! the next seed and a configuration reports the **mean** over its repeats, as the paper's
//! Fig. 5 plots average times and iterations. The paper's method finds its order as the paper
//! does (2, 3, … with `order_iterations` each); the indicator basis gets `max_iterations`, and
//! a row says how many of its runs found their reward within it: the time of a run that did not
//! is only a lower bound.

use crate::basis::BasisKind;
use crate::grid::Grid;
use crate::learn::{Clock, LearnError, LearnOptions, Method, OrderChoice, RewardChoice, learn};
use crate::route::Route;
use crate::svg::{self, Series};
use crate::synth;
use serde::Serialize;
use std::fmt::Write;
use std::ops::ControlFlow;

/// The paper's iteration limit for the indicator basis (and a fixed order). Large enough for
/// its runs to end by finding their reward where they can: on the 3-turn staircase they need
/// 20–40 iterations at 5×5 and 77–219 at 10×10 (seeds 1–8), 703–1738 at 15×15 (seeds 1–4);
/// at 20×20 none of seeds 1–4 had found it after 2000 (70–80 s each). A limit of 200 cut
/// the 15×15 runs off at a seventh of their work and made the gap look as if it stopped
/// growing.
pub const MAX_ITERATIONS: u32 = 2000;

/// What to measure.
#[derive(Clone, Debug)]
pub struct Fig5Options {
    /// Grid sides (square grids).
    pub sizes: Vec<u32>,
    pub methods: Vec<Method>,
    pub bases: Vec<BasisKind>,
    pub repeats: u32,
    /// Seed of the paper's random first policy in the first repeat; repeat `i` uses
    /// `seed + i` (the exact method draws nothing).
    pub seed: u64,
    /// The route on every grid.
    pub route: RouteFamily,
    /// Legendre order for the paper's method (`auto`: 2, 3, … as the paper finds it; or a
    /// fixed order); the exact method uses `auto`.
    pub paper_order: OrderChoice,
    pub gamma: f64,
    /// The paper's method gives up after this many iterations: the indicator basis and a
    /// fixed order.
    pub max_iterations: u32,
    /// The paper's method, order `auto`: iterations per order before the next order.
    pub order_iterations: u32,
    pub clock: Clock,
}

impl Default for Fig5Options {
    fn default() -> Fig5Options {
        Fig5Options {
            sizes: vec![5, 10, 15, 20],
            methods: vec![Method::Paper, Method::Exact],
            bases: vec![BasisKind::Legendre, BasisKind::Indicator],
            repeats: 3,
            seed: 1,
            route: RouteFamily::Turns(3),
            paper_order: OrderChoice::Auto { max: None },
            gamma: 0.9,
            max_iterations: MAX_ITERATIONS,
            order_iterations: 15,
            clock: crate::learn::monotonic,
        }
    }
}

/// Which staircase the figure learns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RouteFamily {
    /// A fixed number of turns, the legs scaled with the grid ([`synth::staircase_turns`]):
    /// the same shape, so the same order expresses it, on every size.
    Turns(u32),
    /// A turn every `step` cells ([`synth::staircase`]): more turns on larger grids.
    Step(u32),
}

impl RouteFamily {
    pub fn cells(self, grid: &Grid) -> Vec<crate::grid::Cell> {
        match self {
            RouteFamily::Turns(t) => synth::staircase_turns(grid, t),
            RouteFamily::Step(s) => synth::staircase(grid, s),
        }
    }
}

/// One configuration's result.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Fig5Row {
    pub method: &'static str,
    pub basis: &'static str,
    pub size: u32,
    pub states: usize,
    /// The highest Legendre order a repeat ended at (the seeds can end at different ones).
    pub order: Option<u32>,
    /// Means over the repeats.
    pub total_ms: f64,
    pub lp_ms: f64,
    pub iterations: f64,
    pub lp_solves: f64,
    /// Every repeat reproduced the route.
    pub reproduced: bool,
    /// Repeats that found their reward within the iteration limit
    /// ([`crate::learn::Summary::converged`]), of `runs`.
    pub converged: u32,
    pub runs: u32,
}

/// Runs every configuration; `progress(done, total, what)` after each learn.
pub fn run(
    opts: &Fig5Options,
    progress: &mut dyn FnMut(usize, usize, &str),
) -> Result<Vec<Fig5Row>, LearnError> {
    let total =
        opts.sizes.len() * opts.methods.len() * opts.bases.len() * opts.repeats.max(1) as usize;
    let mut done = 0;
    let mut rows = Vec::new();
    for &n in &opts.sizes {
        let grid = Grid::unit(n, n).map_err(|e| LearnError::Options(e.to_string()))?;
        let route = Route::new(&grid, opts.route.cells(&grid))
            .map_err(|e| LearnError::Options(e.to_string()))?;
        for &method in &opts.methods {
            for &basis in &opts.bases {
                let lo = LearnOptions {
                    basis,
                    method,
                    order: match method {
                        Method::Paper => opts.paper_order,
                        Method::Exact => OrderChoice::Auto { max: None },
                    },
                    reward: RewardChoice::Position,
                    gamma: opts.gamma,
                    max_iterations: match (basis, opts.paper_order) {
                        (BasisKind::Legendre, OrderChoice::Auto { .. }) => opts.order_iterations,
                        _ => opts.max_iterations,
                    },
                    clock: opts.clock,
                    ..LearnOptions::default()
                };
                let mut runs = Vec::new();
                for i in 0..opts.repeats.max(1) {
                    let lo = LearnOptions {
                        seed: opts.seed.wrapping_add(u64::from(i)),
                        ..lo
                    };
                    let l = learn(&grid, &route, &lo, &mut |_| ControlFlow::Continue(()))?;
                    runs.push(l.summary);
                    done += 1;
                    progress(
                        done,
                        total,
                        &format!("{} {} {n}x{n}", method.name(), basis.name()),
                    );
                }
                let mean = |f: &dyn Fn(&crate::learn::Summary) -> f64| {
                    runs.iter().map(f).sum::<f64>() / runs.len() as f64
                };
                rows.push(Fig5Row {
                    method: method.name(),
                    basis: basis.name(),
                    size: n,
                    states: grid.len(),
                    order: runs.iter().filter_map(|s| s.order).max(),
                    total_ms: mean(&|s| s.total_ms),
                    lp_ms: mean(&|s| s.lp_ms),
                    iterations: mean(&|s| f64::from(s.iterations)),
                    lp_solves: mean(&|s| f64::from(s.lp_solves)),
                    reproduced: runs.iter().all(|s| s.reproduced),
                    converged: runs.iter().filter(|s| s.converged).count() as u32,
                    runs: runs.len() as u32,
                });
            }
        }
    }
    Ok(rows)
}

/// The results as a Markdown table.
pub fn table(rows: &[Fig5Row]) -> String {
    let mut out = String::from(
        "| method | basis | grid | states | order | total ms | LP ms | iterations | LP solves | reproduced | converged |\n\
         |---|---|---|---:|---:|---:|---:|---:|---:|---|---:|\n",
    );
    for r in rows {
        let _ = writeln!(
            out,
            "| {} | {} | {}x{} | {} | {} | {:.2} | {:.2} | {:.1} | {:.1} | {} | {}/{} |",
            r.method,
            r.basis,
            r.size,
            r.size,
            r.states,
            r.order.map_or("-".into(), |o| o.to_string()),
            r.total_ms,
            r.lp_ms,
            r.iterations,
            r.lp_solves,
            if r.reproduced { "yes" } else { "no" },
            r.converged,
            r.runs
        );
    }
    out
}

/// The figure: (a) total time, (b) iterations, (c) optimiser time, against states.
pub fn figure(rows: &[Fig5Row]) -> String {
    let mut keys: Vec<(&str, &str)> = rows.iter().map(|r| (r.method, r.basis)).collect();
    keys.dedup();
    keys.sort();
    keys.dedup();
    let colours = [
        "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b",
    ];
    let series = |f: &dyn Fn(&Fig5Row) -> f64| -> Vec<Series> {
        keys.iter()
            .enumerate()
            .map(|(i, (m, b))| Series {
                label: format!("{m}, {b}"),
                colour: colours[i % colours.len()].to_string(),
                dashed: *m == "paper",
                points: rows
                    .iter()
                    .filter(|r| r.method == *m && r.basis == *b)
                    .map(|r| (r.states as f64, f(r)))
                    .collect(),
            })
            .collect()
    };
    let panels = [
        svg::line_chart(
            "(a) total learning time",
            "states",
            "ms",
            &series(&|r| r.total_ms),
            true,
        ),
        svg::line_chart(
            "(b) iterations",
            "states",
            "iterations",
            &series(&|r| r.iterations),
            true,
        ),
        svg::line_chart(
            "(c) optimiser time",
            "states",
            "ms",
            &series(&|r| r.lp_ms),
            true,
        ),
    ];
    let mut out = String::from(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"1560\" height=\"360\" viewBox=\"0 0 1560 360\">\n",
    );
    for (i, p) in panels.iter().enumerate() {
        let _ = writeln!(out, "<g transform=\"translate({} 0)\">", i * 520);
        // Nested documents: drop each panel's XML prologue-free <svg> wrapper into a group.
        out.push_str(p);
        out.push_str("</g>\n");
    }
    out.push_str("</svg>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_small_figure_runs_and_renders() {
        let opts = Fig5Options {
            sizes: vec![5, 6],
            repeats: 1,
            max_iterations: 30,
            ..Fig5Options::default()
        };
        let mut calls = 0;
        let rows = run(&opts, &mut |done, total, _| {
            calls += 1;
            assert!(done <= total);
        })
        .unwrap();
        assert_eq!(rows.len(), 8);
        assert_eq!(calls, 8);
        // The exact method reproduces the route in both bases.
        assert!(
            rows.iter()
                .filter(|r| r.method == "exact")
                .all(|r| r.reproduced)
        );
        let t = table(&rows);
        assert_eq!(t.lines().count(), 2 + 8);
        let svg = figure(&rows);
        assert!(svg.contains("(a) total learning time") && svg.contains("exact, indicator"));
    }

    /// Each repeat draws the paper's first policy from the next seed, and a row is the mean:
    /// two repeats from seed 1 give the mean of the runs from seeds 1 and 2 alone.
    #[test]
    fn repeats_take_successive_seeds_and_report_the_mean() {
        let one = |seed, repeats| {
            let opts = Fig5Options {
                sizes: vec![5],
                methods: vec![Method::Paper],
                bases: vec![BasisKind::Legendre],
                repeats,
                seed,
                ..Fig5Options::default()
            };
            run(&opts, &mut |_, _, _| {}).unwrap().remove(0)
        };
        let (a, b, both) = (one(1, 1), one(2, 1), one(1, 2));
        assert_ne!(
            a.iterations, b.iterations,
            "seeds 1 and 2 should differ here"
        );
        assert_eq!(both.iterations, (a.iterations + b.iterations) / 2.0);
        assert_eq!(both.lp_solves, (a.lp_solves + b.lp_solves) / 2.0);
        assert_eq!(both.runs, 2);
        assert_eq!(both.converged, a.converged + b.converged);
        assert_eq!(both.order, a.order.max(b.order));
    }
}
