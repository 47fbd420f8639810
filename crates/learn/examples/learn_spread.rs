//! How a learner version does on the route set across perturbations (`LearnOptions::perturb`):
//! each route learned unperturbed and with seeds 1..=`SEEDS` (default 6), then per route the
//! median and worst time, and the mean over the runs of the cells joining by a shortest way,
//! the taught cells lost round each blocked inner route cell (beyond the best way round) and
//! the blocked cells whose plan never arrives; the last line sums the means over the routes.
//! One run of one route says little: changes below any solver's tolerance move the shaping's
//! discrete choices (docs/learning.md, "How much a learn hangs on rounding"). `BIG=1`, `MORE=1`,
//! `ONLY=name` and `EXTRA=n` as in `learn_set`.
use apprentice_learn::learn::{LearnOptions, learn};
use apprentice_learn::route::Route;
use std::collections::BTreeSet;
use std::ops::ControlFlow;

#[path = "common/route_set.rs"]
mod route_set;

/// One learn's outcome.
struct Run {
    ms: f64,
    joins: usize,
    lost: usize,
    unreached: usize,
    behaves: bool,
    order: Option<u32>,
}

fn mean(xs: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = xs.collect();
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seeds: u64 = std::env::var("SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(6);
    let only = std::env::var("ONLY").ok();
    // `EXTRA=n`: orders above the lowest that may be tried (`--extra-orders`).
    let extra: Option<u32> = std::env::var("EXTRA").ok().and_then(|o| o.parse().ok());
    let routes = route_set::routes(
        std::env::var_os("BIG").is_some(),
        std::env::var_os("MORE").is_some(),
    )?;
    let (mut joins, mut lost, mut unreached, mut medians) = (0.0, 0.0, 0.0, 0.0);
    for (name, g, cells) in routes {
        if only.as_ref().is_some_and(|o| *o != name) {
            continue;
        }
        let route = Route::new(&g, cells)?;
        let mut runs = Vec::new();
        let mut off_route = 0;
        for perturb in std::iter::once(None).chain((1..=seeds).map(Some)) {
            let mut opts = LearnOptions {
                perturb,
                ..LearnOptions::default()
            };
            if let Some(n) = extra {
                opts.extra_orders = n;
            }
            let t = std::time::Instant::now();
            let l = learn(&g, &route, &opts, &mut |_| ControlFlow::Continue(()))?;
            let ms = t.elapsed().as_secs_f64() * 1e3;
            let (lo, un) = route_set::detour_loss(&l.model, &g, &route)?;
            let q = &l.summary.quality;
            off_route = q.off_route;
            runs.push(Run {
                ms,
                joins: q.join_shortest,
                lost: lo,
                unreached: un,
                behaves: q.behaves(),
                order: l.summary.order,
            });
        }
        let mut times: Vec<f64> = runs.iter().map(|r| r.ms).collect();
        times.sort_by(f64::total_cmp);
        let median = times[times.len() / 2];
        let worst = times[times.len() - 1];
        let j = mean(runs.iter().map(|r| r.joins as f64));
        let lo = mean(runs.iter().map(|r| r.lost as f64));
        let un = mean(runs.iter().map(|r| r.unreached as f64));
        let behaving = runs.iter().filter(|r| r.behaves).count();
        let orders: BTreeSet<u32> = runs.iter().filter_map(|r| r.order).collect();
        println!(
            "{name:9} ms median {median:8.1} worst {worst:8.1} | joins {j:7.1}/{off_route} | lost {lo:7.1} | unreached {un:5.1} | behaves {behaving}/{} | orders {orders:?}",
            runs.len()
        );
        joins += j;
        lost += lo;
        unreached += un;
        medians += median;
    }
    println!(
        "SUM joins {joins:.1} lost {lost:.1} unreached {unreached:.1} medians {medians:.1} ms"
    );
    Ok(())
}
