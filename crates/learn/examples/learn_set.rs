//! Times the default learner on a fixed set of routes (`common/route_set.rs`: L routes,
//! staircases, seeded random routes) and prints the quality of each: `learn_set`, or
//! `ONLY=L30 learn_set` for one, `ORDER=4 learn_set` at a fixed order, `EXTRA=5` with more orders
//! above the lowest; `COEFFS=1` also prints the coefficients (to compare two versions); `BIG=1`
//! adds the L routes of 50×50 and 100×100, `MORE=1` routes outside the set (other L sizes,
//! random routes from another seed on grids up to 20×20); `NOISE=seed` perturbs every solution
//! by a relative 1e-7 (see `LearnOptions::perturb`, and `learn_spread` for the spread over
//! seeds). Each line also says how the saved model goes round every blocked inner route cell:
//! taught cells lost beyond the best way round, summed, and blocks after which the destination
//! is not reached.
use apprentice_learn::learn::{LearnOptions, OrderChoice, learn};
use apprentice_learn::route::Route;
use std::ops::ControlFlow;

#[path = "common/route_set.rs"]
mod route_set;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let routes = route_set::routes(
        std::env::var_os("BIG").is_some(),
        std::env::var_os("MORE").is_some(),
    )?;
    let mut total = 0.0;
    let mut behaving = 0;
    let only = std::env::var("ONLY").ok();
    for (name, g, cells) in routes {
        if only.as_ref().is_some_and(|o| *o != name) {
            continue;
        }
        let r = Route::new(&g, cells)?;
        let t = std::time::Instant::now();
        // `ORDER=n` fixes the order (to compare against `auto`).
        let mut opts = match std::env::var("ORDER").ok().and_then(|o| o.parse().ok()) {
            Some(n) => LearnOptions {
                order: OrderChoice::Fixed(n),
                ..LearnOptions::default()
            },
            None => LearnOptions::default(),
        };
        // `NOISE=seed`: every LP and fit solution perturbed by a relative 1e-7
        // (`LearnOptions::perturb`), to see how much a route's outcome hangs on rounding.
        opts.perturb = std::env::var("NOISE").ok().and_then(|o| o.parse().ok());
        // `EXTRA=n`: orders above the lowest that may be tried (`--extra-orders`).
        if let Some(n) = std::env::var("EXTRA").ok().and_then(|o| o.parse().ok()) {
            opts.extra_orders = n;
        }
        let l = learn(&g, &r, &opts, &mut |_| ControlFlow::Continue(()))?;
        let ms = t.elapsed().as_secs_f64() * 1e3;
        total += ms;
        let q = &l.summary.quality;
        behaving += usize::from(q.behaves());
        let (lost, unreached) = route_set::detour_loss(&l.model, &g, &r)?;
        println!(
            "{name:7} {ms:8.2} ms solves {:2} fits {:3} rounds {:3} order {:?} behaves {} shortest {}/{} excess {} lost {lost} unreached {unreached}",
            l.summary.lp_solves,
            l.summary.shaping_fits,
            l.summary.iterations,
            l.summary.order,
            q.behaves(),
            q.join_shortest,
            q.off_route,
            q.join_excess_max
        );
        if std::env::var_os("COEFFS").is_some() {
            let c: Vec<String> = l
                .summary
                .coefficients
                .iter()
                .map(|v| format!("{v:e}"))
                .collect();
            println!("  {}", c.join(" "));
        }
    }
    println!("TOTAL {total:.1} ms, behaving {behaving}");
    Ok(())
}
