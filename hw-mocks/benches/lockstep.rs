//! How much faster than real time the fast lockstep runs with a responsive host.
//!
//! Each iteration simulates 10 s (500 ticks) of a robot driving a curve by teleop, with both
//! devices streaming to a host that decodes everything and answers every Kobuki frame over the
//! pseudo-terminals (the same serialport host the tests use). Criterion reports ticks per second
//! as throughput; divide by 50 for the speed-up over real time.

#[path = "../tests/common/mod.rs"]
mod common;

use common::*;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use hw_mocks::{Pose, Scenario, Simulation};
use std::time::Duration;

fn ten_seconds() -> Duration {
    let grid = arena();
    let sim = Simulation::builder(grid)
        .lockstep(patient())
        .start_pose(Pose::new(1.0, 1.0, 0.0))
        .stargazer(landmarks(&grid))
        .paused()
        .start()
        .unwrap();
    let mut op = TestOperator::new();
    let host = attach(&sim, teleop_policy(op.teleop.clone()), None);
    let sc = Scenario::new().teleop(0.3, 0.2, 10.0);
    sim.run_scenario(&sc, &mut op).unwrap();
    let log = host.stop();
    let report = sim.shutdown().unwrap();
    assert!(log.feedback.len() >= 495, "{} frames", log.feedback.len());
    report.wall_time
}

fn lockstep(c: &mut Criterion) {
    let mut g = c.benchmark_group("lockstep");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(10));
    g.throughput(Throughput::Elements(500));
    g.bench_function("10 s simulated, responsive host", |b| b.iter(ten_seconds));
    g.finish();
}

criterion_group!(benches, lockstep);
criterion_main!(benches);
