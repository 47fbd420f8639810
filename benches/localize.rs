//! Cost of the localisation updates the control thread makes: `predict` on every Kobuki frame
//! (50 Hz), `observe` on every StarGazer frame (10 Hz), `estimate` whenever the pose is read.

use std::hint::black_box;
use std::time::Duration;

use apprentice::localize::{
    LandmarkEntry, LandmarkMap, Localizer, LocalizerConfig, Mount, Odometry, Pose2, SensorGeometry,
    StarGazerObservation,
};
use criterion::{Criterion, criterion_group, criterion_main};

fn geometry() -> SensorGeometry {
    SensorGeometry {
        mount: Mount {
            dx: 0.1,
            dy: 0.0,
            yaw: 0.02,
        },
        ..SensorGeometry::default()
    }
}

/// 64 landmarks, as a large installation would have: lookups are a binary search.
fn map() -> LandmarkMap {
    let entries: Vec<LandmarkEntry> = (0..64u32)
        .map(|k| LandmarkEntry {
            id: 2 + 16 * k,
            x: 1.5 * f64::from(k % 8),
            y: 1.5 * f64::from(k / 8),
            yaw: 0.0,
        })
        .collect();
    LandmarkMap::new(&entries).unwrap()
}

/// A localiser tracking a robot at `pose` seeing landmark 2 (and 18), and the two sightings.
fn tracking(
    config: LocalizerConfig,
) -> (
    Localizer,
    StarGazerObservation,
    StarGazerObservation,
    Duration,
) {
    let g = config.geometry;
    let map = map();
    let pose = Pose2::new(0.7, 0.3, 0.5);
    let a = g.sighting_for(2, map.get(2).unwrap(), pose, 220.0);
    let b = g.sighting_for(18, map.get(18).unwrap(), pose, 220.0);
    let mut loc = Localizer::new(config, map).unwrap();
    let mut t = Duration::ZERO;
    for _ in 0..20 {
        t += Duration::from_millis(100);
        loc.predict(t, Odometry::default());
        loc.observe(t, &StarGazerObservation::two(a, b));
    }
    (
        loc,
        StarGazerObservation::one(a),
        StarGazerObservation::two(a, b),
        t,
    )
}

fn config() -> LocalizerConfig {
    LocalizerConfig {
        geometry: geometry(),
        ..LocalizerConfig::default()
    }
}

fn benches(c: &mut Criterion) {
    let mut g = c.benchmark_group("localize");

    let (mut loc, _, _, mut t) = tracking(config());
    g.bench_function("predict", |b| {
        b.iter(|| {
            t += Duration::from_millis(20);
            black_box(loc.predict(t, black_box(Odometry::new(0.004, 0.001))))
        })
    });

    let (mut loc, one, _, mut t) = tracking(config());
    g.bench_function("observe_one_landmark", |b| {
        b.iter(|| {
            t += Duration::from_millis(100);
            black_box(loc.observe(t, black_box(&one)))
        })
    });

    let (mut loc, _, two, mut t) = tracking(config());
    g.bench_function("observe_two_landmarks", |b| {
        b.iter(|| {
            t += Duration::from_millis(100);
            black_box(loc.observe(t, black_box(&two)))
        })
    });

    let (mut loc, _, two, mut t) = tracking(LocalizerConfig {
        fix_latency: Duration::from_millis(80),
        ..config()
    });
    for _ in 0..64 {
        t += Duration::from_millis(20);
        loc.predict(t, Odometry::default());
    }
    g.bench_function("observe_two_landmarks_latency_compensated", |b| {
        b.iter(|| {
            t += Duration::from_millis(100);
            black_box(loc.observe(t, black_box(&two)))
        })
    });

    let (mut loc, _, _, t) = tracking(config());
    loc.predict(t, Odometry::new(0.004, 0.001));
    g.bench_function("estimate", |b| {
        b.iter(|| black_box(loc.estimate(black_box(t + Duration::from_millis(5)))))
    });

    g.finish();
}

criterion_group!(localize, benches);
criterion_main!(localize);
