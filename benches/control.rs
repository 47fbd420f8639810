//! Cost of one control-period step of each pure core, and of parsing the example configuration.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};

use apprentice::config::Config;
use apprentice::control::executor::{Executor, Params, PoseEstimate};
use apprentice::control::mode::{Command, Device, Event, Hazard, ModeMachine};
use apprentice::control::teleop::{self, TeleopRelay};
use apprentice::control::{Cell, Grid};

fn mode_step(c: &mut Criterion) {
    let mut m = ModeMachine::new(30, 30, Duration::ZERO);
    for h in [
        Hazard::KobukiStreamLost,
        Hazard::SerialLost(Device::Kobuki),
        Hazard::SerialLost(Device::StarGazer),
        Hazard::LocalisationLost,
    ] {
        m.step(
            Event::Hazard {
                hazard: h,
                active: false,
            },
            Duration::ZERO,
        );
    }
    m.step(Event::ModelLoaded(Ok(())), Duration::ZERO);
    let mut t = Duration::ZERO;
    // A round trip through four modes: auto, stop, halt, reset.
    let cycle = [
        Event::Command(Command::Auto),
        Event::Command(Command::Block(Cell::new(3, 4))),
        Event::Command(Command::Unblock(Cell::new(3, 4))),
        Event::Command(Command::Stop),
        Event::Command(Command::Halt),
        Event::Command(Command::Reset),
        Event::Hazard {
            hazard: Hazard::LocalisationLost,
            active: false,
        },
        Event::GoalReached,
    ];
    c.bench_function("mode_step (mean of 8 kinds of event)", |b| {
        b.iter(|| {
            for e in cycle {
                t += Duration::from_millis(20);
                black_box(m.step(black_box(e), t));
            }
        })
    });
}

fn executor_step(c: &mut Criterion) {
    let grid = Grid::new(0.0, 0.0, 15.0, 15.0, 30, 30).unwrap();
    let path: Vec<Cell> = (0..30)
        .map(|i| Cell::new(i, 2))
        .chain((3..30).map(|r| Cell::new(29, r)))
        .collect();
    let mut ex = Executor::new(Params::default(), grid);
    ex.set_path(&path).unwrap();
    let (mut x, mut y, mut th, mut odo) = (0.25, 1.25, 0.0f64, 0.0);
    let mut k = 0u64;
    c.bench_function("executor_step (following a 59-cell path)", |b| {
        b.iter(|| {
            k += 1;
            let pose = PoseEstimate {
                x,
                y,
                theta: th,
                quality: 1.0,
                odometer: odo,
            };
            let out = ex.step(black_box(&pose), Duration::from_millis(20 * k));
            x += out.cmd.v * th.cos() * 0.02;
            y += out.cmd.v * th.sin() * 0.02;
            th += out.cmd.omega * 0.02;
            odo += out.cmd.v * 0.02;
            if out.event.is_some() {
                // Arrived: start over.
                ex.set_path(&path).unwrap();
                (x, y, th) = (0.25, 1.25, 0.0);
            }
            black_box(out)
        })
    });
}

fn teleop_step(c: &mut Criterion) {
    let mut r = TeleopRelay::new(teleop::Params::default());
    let mut k = 0u64;
    c.bench_function("teleop_step (command + step)", |b| {
        b.iter(|| {
            k += 1;
            let now = Duration::from_millis(20 * k);
            let _ = r.command(black_box(0.2), black_box(0.5), now);
            black_box(r.step(now))
        })
    });
}

fn config_parse(c: &mut Criterion) {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/config/apprentice.toml"
    ))
    .unwrap();
    c.bench_function("config parse + validate (example file)", |b| {
        b.iter(|| black_box(Config::from_toml_str(black_box(&text)).unwrap()))
    });
}

criterion_group!(benches, mode_step, executor_step, teleop_step, config_parse);
criterion_main!(benches);
