//! Runs the default learner on an L route and prints its LP work (for profiling):
//! `learn_probe N REPS`; `TRACE=1` prints each stage with its time, `QUIET=1` only the min and
//! median over the runs; `NO_HELPER=1` plans every scenario on the learn's own thread (for
//! instruction counts: the helper thread polls while it waits).
use apprentice_learn::grid::Grid;
use apprentice_learn::learn::{LearnOptions, learn};
use apprentice_learn::route::Route;
use apprentice_learn::synth;
use std::ops::ControlFlow;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: u32 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(10);
    let reps: u32 = std::env::args()
        .nth(2)
        .and_then(|a| a.parse().ok())
        .unwrap_or(5);
    let g = Grid::unit(n, n)?;
    let r = Route::new(&g, synth::l_route(&g))?;
    let quiet = std::env::var_os("QUIET").is_some();
    let mut times = Vec::new();
    for _ in 0..reps {
        let t = std::time::Instant::now();
        let trace = std::env::var_os("TRACE").is_some();
        let mut last = t.elapsed();
        let opts = LearnOptions {
            helper_thread: std::env::var_os("NO_HELPER").is_none(),
            ..LearnOptions::default()
        };
        let l = learn(&g, &r, &opts, &mut |p| {
            if trace {
                let now = t.elapsed();
                eprintln!(
                    "  {:>8.3} ms (+{:.3}) {:?} order {:?} round {}",
                    now.as_secs_f64() * 1e3,
                    (now - last).as_secs_f64() * 1e3,
                    p.stage,
                    p.order,
                    p.iteration
                );
                last = now;
            }
            ControlFlow::Continue(())
        })?;
        let s = &l.summary;
        times.push(t.elapsed().as_secs_f64() * 1e3);
        if quiet {
            continue;
        }
        println!(
            "{n}x{n}: {:.2} ms total, lp {:.2} ms, {} solves, {} rounds, order {:?}, tried {:?}, behaves {}, joins {:?}",
            t.elapsed().as_secs_f64() * 1e3,
            s.lp_ms,
            s.lp_solves,
            s.iterations,
            s.order,
            s.orders_tried,
            s.quality.behaves(),
            serde_json::to_string(&s.quality)?
        );
    }
    times.sort_by(f64::total_cmp);
    if let (Some(min), Some(med)) = (times.first(), times.get(times.len() / 2)) {
        println!("{n}x{n}: {reps} runs, min {min:.3} ms, median {med:.3} ms");
    }
    Ok(())
}
