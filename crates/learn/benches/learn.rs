//! Learning and re-planning speed (the targets, release build):
//! * learn, default method (exact, Legendre, order auto): a 10×10 route with one turn ≤ 1 ms
//!   median, 30×30 ≤ 30 ms, 100×100 ≤ 2 s with peak memory ≤ 200 MB;
//! * re-plan with one new blocked cell: ≤ 1 ms at 10×10, ≤ 20 ms at 100×100;
//! * the paper's method on a route with many turns: Legendre ≥ 6× faster than the indicator
//!   basis at 10×10, the gap growing with the number of states (here 5×5 and 10×10, the mean
//!   learn over 8 seeds; larger grids with `apprentice bench`, see [`paper`]).
//!
//! The 100×100 learn takes tens of seconds per run; it runs only with
//! `APPRENTICE_BENCH_LARGE=1`, first, and then also prints the process's peak memory
//! (`VmHWM`), which at that point is that of the 100×100 learn alone.

use apprentice_learn::basis::BasisKind;
use apprentice_learn::fig5;
use apprentice_learn::grid::{Cell, Grid};
use apprentice_learn::learn::{LearnOptions, Method, OrderChoice, learn};
use apprentice_learn::lp::Lp;
use apprentice_learn::model::Model;
use apprentice_learn::rng::SplitMix64;
use apprentice_learn::route::Route;
use apprentice_learn::synth;
use criterion::{BenchmarkId, Criterion, SamplingMode, criterion_group, criterion_main};
use std::hint::black_box;
use std::ops::ControlFlow;
use std::time::{Duration, Instant};

fn learn_model(g: &Grid, route: &Route, opts: &LearnOptions) -> Model {
    learn(g, route, opts, &mut |_| ControlFlow::Continue(()))
        .unwrap()
        .model
}

fn l_route(n: u32) -> (Grid, Route) {
    let g = Grid::unit(n, n).unwrap();
    let r = Route::new(&g, synth::l_route(&g)).unwrap();
    (g, r)
}

fn peak_memory_kb() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn learn_large(c: &mut Criterion) {
    if std::env::var_os("APPRENTICE_BENCH_LARGE").is_none() {
        return;
    }
    let (g, r) = l_route(100);
    let opts = LearnOptions::default();
    black_box(learn_model(&g, &r, &opts));
    if let Some(kb) = peak_memory_kb() {
        eprintln!(
            "learn/exact/100x100: peak memory (VmHWM) {:.1} MB",
            kb as f64 / 1024.0
        );
    }
    let mut group = c.benchmark_group("learn/exact");
    group.sample_size(10);
    group.bench_function("100x100", |b| b.iter(|| learn_model(&g, &r, &opts)));
    group.finish();
}

fn learn_exact(c: &mut Criterion) {
    let mut group = c.benchmark_group("learn/exact");
    group.sample_size(10);
    let opts = LearnOptions::default();
    for n in [10, 30] {
        let (g, r) = l_route(n);
        group.bench_function(format!("{n}x{n}"), |b| {
            b.iter(|| learn_model(&g, &r, &opts))
        });
    }
    group.finish();
}

/// Re-planning around one newly blocked route cell (a different one each time), from the
/// learned reward, as the daemon does after a bump.
fn replan(c: &mut Criterion) {
    let mut group = c.benchmark_group("replan/one-blocked");
    for n in [10, 100] {
        let (g, r) = l_route(n);
        // The reward's order changes how many sweeps value iteration needs, not what a sweep
        // costs; at 100×100 a fixed low order keeps the set-up short.
        let opts = if n > 30 {
            LearnOptions {
                order: OrderChoice::Fixed(3),
                extra_orders: 0,
                ..LearnOptions::default()
            }
        } else {
            LearnOptions::default()
        };
        let model = learn_model(&g, &r, &opts);
        let mut planner = model.planner().unwrap();
        let inner: Vec<Cell> = r.cells()[1..r.len() - 1].to_vec();
        let mut k = 0;
        group.bench_function(format!("{n}x{n}"), |b| {
            b.iter(|| {
                k = (k + 1) % inner.len();
                let plan = planner.replan(r.start(), &[inner[k]]).unwrap();
                black_box(plan.reached_goal)
            })
        });
    }
    group.finish();
}

/// Seeds of the paper's random first policy each measurement runs, one learn each: the time
/// reported is the mean learn over them, as Fig. 5 plots averages (one seed alone made the
/// 10×10 ratio anything from 3.5× to 41×).
const PAPER_SEEDS: u64 = 8;

/// The paper's method on its Fig. 5 route, as `apprentice bench` runs it: the staircase with 3
/// turns, legs scaled with the grid; Legendre order `auto` as the paper finds it (2, 3, …, 15
/// iterations each), the indicator basis with `apprentice bench`'s limit of 2000 iterations,
/// which its runs end well within at 5×5 and 10×10 (at most 219). From 15×15 on an indicator
/// learn takes 8–45 s (703–1738 iterations) or more, too long for criterion's ten samples of
/// eight seeds: `apprentice bench --sizes 15,20 --repeats 4` measures those.
fn paper(c: &mut Criterion) {
    let mut group = c.benchmark_group("learn/paper");
    group.sample_size(10);
    group.sampling_mode(SamplingMode::Flat);
    for n in [5u32, 10, 15, 20] {
        let g = Grid::unit(n, n).unwrap();
        let r = Route::new(&g, synth::staircase_turns(&g, 3)).unwrap();
        for (basis, max_iterations) in [
            (BasisKind::Legendre, 15),
            (BasisKind::Indicator, fig5::MAX_ITERATIONS),
        ] {
            if basis == BasisKind::Indicator && n > 10 {
                continue;
            }
            // Room for ten samples of eight learns (indicators at 10×10: about 2 s each).
            let secs = match (basis, n) {
                (BasisKind::Indicator, 10) => 25,
                (_, 15 | 20) => 12,
                _ => 5,
            };
            group.measurement_time(Duration::from_secs(secs));
            let opts = LearnOptions {
                method: Method::Paper,
                basis,
                order: OrderChoice::Auto { max: None },
                max_iterations,
                ..LearnOptions::default()
            };
            group.bench_with_input(
                BenchmarkId::new(format!("turns3/{}", basis.name()), format!("{n}x{n}")),
                &opts,
                |b, o| {
                    b.iter_custom(|iters| {
                        let t = Instant::now();
                        for _ in 0..iters {
                            for seed in 1..=PAPER_SEEDS {
                                black_box(learn_model(&g, &r, &LearnOptions { seed, ..*o }));
                            }
                        }
                        t.elapsed() / PAPER_SEEDS as u32
                    })
                },
            );
        }
    }
    group.finish();
}

/// A program of the shape of one shaping LP, alone: `d` coefficients dense in every row,
/// `hard` rows `h·α ≤ −1` (feasible by construction at a random `α*`), `soft` rows
/// `g·α − ξ_c ≤ −1` with one slack per three rows (a cell), `|α| ≤ box`, and `λ‖α‖₁` through
/// `d` more variables — as [`learn`] builds it at 10×10 (order 4: 16 coefficients, ~600 rows)
/// and 30×30 (order 5: 25, ~1300). It isolates clarabel's cost per interior-point iteration
/// from the learner around it.
fn shape_like_lp(hard: usize, soft: usize, d: usize, seed: u64) -> Lp {
    let mut rng = SplitMix64::new(seed);
    let star: Vec<f64> = (0..d).map(|_| rng.normal()).collect();
    let top = star.iter().fold(0.0_f64, |m, a| m.max(a.abs()));
    let mut lp = Lp::new();
    lp.vars(d, 0.0);
    let a0 = lp.vars(d, 1e-3);
    for k in 0..d {
        lp.bound(k, -10.0 * top, 10.0 * top);
        lp.le([(k, 1.0), (a0 + k, -1.0)], 0.0);
        lp.le([(k, -1.0), (a0 + k, -1.0)], 0.0);
    }
    for _ in 0..hard {
        let mut h: Vec<f64> = (0..d).map(|_| rng.normal()).collect();
        let v: f64 = h.iter().zip(&star).map(|(a, b)| a * b).sum();
        // Make h·α* ≤ −1.5: flip towards negative, then stretch.
        let scale = if v >= 0.0 { -1.0 } else { 1.0 } * (1.5 / v.abs().max(1e-3)).max(1.0);
        h.iter_mut().for_each(|x| *x *= scale);
        lp.le(h.iter().copied().enumerate(), -1.0);
    }
    let mut xi = 0;
    for i in 0..soft {
        if i % 3 == 0 {
            xi = lp.var(1.0);
            lp.bound(xi, 0.0, f64::INFINITY);
        }
        let g: Vec<f64> = (0..d).map(|_| rng.normal()).collect();
        lp.le(g.iter().copied().enumerate().chain([(xi, -1.0)]), -1.0);
    }
    lp
}

fn lp_alone(c: &mut Criterion) {
    let mut group = c.benchmark_group("lp/shape-like");
    group.sample_size(20);
    for (hard, soft, d) in [(60, 380, 16), (150, 900, 25)] {
        let lp = shape_like_lp(hard, soft, d, 7);
        let sol = lp.solve().unwrap();
        eprintln!(
            "lp/shape-like {} rows x {} vars ({d} dense): {} interior-point iterations",
            lp.num_rows(),
            lp.num_vars(),
            sol.iterations
        );
        group.bench_function(format!("{}rows-{d}dense", lp.num_rows()), |b| {
            b.iter(|| black_box(lp.solve().unwrap().objective))
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_secs(1));
    targets = learn_large, lp_alone, learn_exact, replan, paper
}
criterion_main!(benches);
