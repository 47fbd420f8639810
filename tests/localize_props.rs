//! Properties of localisation: arbitrary inputs never panic and never let a NaN out; the
//! conversion and its inverse agree; surveying is exact; the updates allocate nothing.

mod localize_sim;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::f64::consts::PI;
use std::time::Duration;

use apprentice::localize::{
    AngleSign, Counters, LandmarkMap, Localizer, LocalizerConfig, Mount, Odometry, Pose2,
    SensorGeometry, Sighting, StarGazerObservation, geometry::wrap_angle,
};
use localize_sim::*;
use proptest::prelude::*;

// ---- A per-thread counting allocator ------------------------------------------------------------

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator unchanged; only counts calls on the current thread.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCATIONS.with(|c| c.get())
}

#[test]
fn predict_observe_and_estimate_allocate_nothing() {
    let sensor = Sensor {
        view_radius: 1.2,
        ..Sensor::new()
    };
    let mut rng = localize_sim::Rng::new(5);
    let mut loc = Localizer::new(
        LocalizerConfig {
            geometry: geometry(),
            fix_latency: Duration::from_millis(60),
            ..LocalizerConfig::default()
        },
        grid_map(),
    )
    .unwrap();
    // A drive that exercises every path: pairs, dead zones, settling, outliers, a jump.
    let truth = script(
        Pose2::new(0.6, 0.6, 0.0),
        &[
            leg(0.0, 0.0, 1.0),
            leg(0.3, 0.4, 12.0),
            leg(0.3, -0.2, 12.0),
        ],
    );
    let frames: Vec<StarGazerObservation> = truth
        .iter()
        .enumerate()
        .map(|(k, &(pose, _, _))| {
            if k % 97 == 0 {
                sensor.observe(Pose2::new(pose.x + 1.0, pose.y, pose.theta), &mut rng)
            } else if (400..700).contains(&k) {
                // Seen 1 m off for 6 s (as if the map were shifted): re-initialises there.
                sensor.observe(Pose2::new(pose.x + 0.8, pose.y + 0.6, pose.theta), &mut rng)
            } else {
                sensor.observe(pose, &mut rng)
            }
        })
        .collect();
    // The counter works: one box is one allocation.
    let probe = allocations();
    drop(std::hint::black_box(Box::new(1u8)));
    assert_eq!(allocations() - probe, 1);

    let before = allocations();
    let mut t = Duration::ZERO;
    let mut checksum = 0.0;
    for (k, &(_, ds, dth)) in truth.iter().enumerate() {
        t += TICK;
        loc.predict(t, Odometry::new(ds, dth));
        if k % 5 == 4 {
            loc.observe(t, &frames[k]);
        }
        checksum += loc.estimate(t).pose.x;
    }
    let allocated = allocations() - before;
    let c = loc.counters();
    assert_eq!(allocated, 0, "{c:?}");
    // The run really went through the interesting paths.
    assert!(
        c.accepted > 50 && c.accepted_pairs > 0 && c.dead_zones > 0,
        "{c:?}"
    );
    assert!(
        c.rejected_settling > 0 && c.rejected_speed + c.rejected_innovation > 0,
        "{c:?}"
    );
    assert!(c.reinitialised > 0, "{c:?}");
    assert!(checksum.is_finite());
}

// ---- Arbitrary inputs ---------------------------------------------------------------------------

/// Finite values across every magnitude, and the non-finite ones.
fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -5.0f64..5.0,
        2 => -1e4f64..1e4,
        1 => prop::num::f64::ANY,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(-f64::MAX),
    ]
}

fn sighting() -> impl Strategy<Value = Sighting> {
    // Mostly IDs of the grid (2, 18, …, 178), sometimes strangers.
    let id = prop_oneof![4 => (0u32..12).prop_map(|k| 2 + 16 * k), 1 => any::<u32>()];
    let realistic = (
        id.clone(),
        -180.0f64..180.0,
        -120.0f64..120.0,
        -120.0f64..120.0,
    )
        .prop_map(|(id, a, x, y)| Sighting {
            id,
            angle_deg: a,
            x_cm: x,
            y_cm: y,
            z_cm: 220.0,
        });
    let wild =
        (id, any_f64(), any_f64(), any_f64(), any_f64()).prop_map(|(id, a, x, y, z)| Sighting {
            id,
            angle_deg: a,
            x_cm: x * 100.0,
            y_cm: y * 100.0,
            z_cm: z,
        });
    prop_oneof![3 => realistic, 1 => wild]
}

#[derive(Debug, Clone)]
enum Op {
    Predict(u16, f64, f64),
    Observe(u16, Option<Sighting>, Option<Sighting>),
    DeadZone(u16),
    Prior(f64, f64, f64, f64, f64),
    Reset,
    /// Repeats one sighting many times so the filter settles and tracks.
    Dwell(Sighting, u8),
}

fn op() -> impl Strategy<Value = Op> {
    let dt = prop_oneof![8 => 0u16..120, 1 => any::<u16>()];
    prop_oneof![
        6 => (dt.clone(), prop_oneof![4 => -0.02f64..0.02, 1 => any_f64()],
              prop_oneof![4 => -0.1f64..0.1, 1 => any_f64()])
            .prop_map(|(d, ds, th)| Op::Predict(d, ds, th)),
        4 => (dt.clone(), prop::option::of(sighting()), prop::option::of(sighting()))
            .prop_map(|(d, a, b)| Op::Observe(d, a, b)),
        1 => dt.prop_map(Op::DeadZone),
        1 => (any_f64(), any_f64(), any_f64(), any_f64(), any_f64())
            .prop_map(|(x, y, t, s, st)| Op::Prior(x, y, t, s, st)),
        1 => Just(Op::Reset),
        1 => (sighting(), 1u8..40).prop_map(|(s, n)| Op::Dwell(s, n)),
    ]
}

fn config() -> impl Strategy<Value = LocalizerConfig> {
    (
        prop_oneof![Just(AngleSign::Negated), Just(AngleSign::AsReported)],
        -0.3f64..0.3,
        -0.3f64..0.3,
        -PI..PI,
        0u64..300,
        1u32..12,
    )
        .prop_map(
            |(sign, dx, dy, yaw, latency_ms, reacquire)| LocalizerConfig {
                geometry: SensorGeometry {
                    angle_sign: sign,
                    mount: Mount { dx, dy, yaw },
                },
                fix_latency: Duration::from_millis(latency_ms),
                reacquire_fixes: reacquire,
                ..LocalizerConfig::default()
            },
        )
}

#[track_caller]
fn check_estimate(loc: &Localizer, now: Duration) {
    let e = loc.estimate(now);
    assert!(e.pose.is_finite(), "{e:?}");
    assert!(e.pose.theta > -PI && e.pose.theta <= PI, "{e:?}");
    for i in 0..3 {
        assert!(e.covariance[i][i] >= 0.0, "{e:?}");
        for j in 0..3 {
            assert!(e.covariance[i][j].is_finite(), "{e:?}");
            assert!(
                (e.covariance[i][j] - e.covariance[j][i]).abs()
                    <= 1e-9 * (1.0 + e.covariance[i][j].abs()),
                "{e:?}"
            );
        }
    }
    assert!(
        e.position_sigma.is_finite() && e.heading_sigma.is_finite(),
        "{e:?}"
    );
    assert!((0.0..=1.0).contains(&e.quality), "{e:?}");
    let c: &Counters = loc.counters();
    assert_eq!(
        c.accepted + c.initialising + c.initialised + c.reinitialised + c.dead_zones + c.rejected(),
        c.frames
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_inputs_never_panic_nor_produce_nan(
        config in config(),
        ops in prop::collection::vec(op(), 1..200),
    ) {
        let mut loc = Localizer::new(config, grid_map()).unwrap();
        let mut t = Duration::from_secs(1);
        for op in ops {
            match op {
                Op::Predict(dt, ds, th) => {
                    t += Duration::from_millis(dt.into());
                    loc.predict(t, Odometry::new(ds, th));
                }
                Op::Observe(dt, a, b) => {
                    t += Duration::from_millis(dt.into());
                    loc.observe(t, &StarGazerObservation::Landmarks([a, b]));
                }
                Op::DeadZone(dt) => {
                    t += Duration::from_millis(dt.into());
                    loc.observe(t, &StarGazerObservation::DeadZone);
                }
                Op::Prior(x, y, th, s, st) => loc.set_prior(Pose2::new(x, y, th), s, st),
                Op::Reset => loc.reset(),
                Op::Dwell(s, n) => {
                    for _ in 0..n {
                        t += Duration::from_millis(100);
                        loc.predict(t, Odometry::default());
                        loc.observe(t, &StarGazerObservation::one(s));
                    }
                }
            }
            check_estimate(&loc, t);
            // Also queried at other times: in the past and far in the future.
            check_estimate(&loc, t.saturating_sub(Duration::from_secs(5)));
            check_estimate(&loc, t + Duration::from_secs(100_000));
        }
    }

    #[test]
    fn conversion_inverts_the_forward_model(
        sign in prop_oneof![Just(AngleSign::Negated), Just(AngleSign::AsReported)],
        (dx, dy, yaw) in (-0.5f64..0.5, -0.5f64..0.5, -PI..PI),
        (lx, ly, lt) in (-20.0f64..20.0, -20.0f64..20.0, -PI..PI),
        (ox, oy, rt) in (-2.0f64..2.0, -2.0f64..2.0, -PI..PI),
    ) {
        let g = SensorGeometry { angle_sign: sign, mount: Mount { dx, dy, yaw } };
        let landmark = Pose2::new(lx, ly, lt);
        let robot = Pose2::new(lx + ox, ly + oy, rt);
        let s = g.sighting_for(1, landmark, robot, 200.0);
        prop_assert!(s.angle_deg > -180.0 && s.angle_deg <= 180.0);
        let back = g.robot_pose(landmark, &s);
        prop_assert!(back.distance(robot) < 1e-9);
        prop_assert!(wrap_angle(back.theta - robot.theta).abs() < 1e-9);
    }

    #[test]
    fn surveying_recovers_the_second_landmark(
        sign in prop_oneof![Just(AngleSign::Negated), Just(AngleSign::AsReported)],
        (k, n) in ((-5.0f64..5.0, -5.0f64..5.0, -PI..PI), (-1.5f64..1.5, -1.5f64..1.5, -PI..PI)),
        robot in (-1.0f64..1.0, -1.0f64..1.0, -PI..PI),
    ) {
        let g = SensorGeometry { angle_sign: sign, mount: Mount { dx: 0.1, dy: -0.05, yaw: 0.2 } };
        let known = Pose2::new(k.0, k.1, k.2);
        let new = Pose2::new(k.0 + n.0, k.1 + n.1, n.2);
        let robot = Pose2::new(k.0 + robot.0, k.1 + robot.1, robot.2);
        let a = g.sighting_for(1, known, robot, 200.0);
        let b = g.sighting_for(2, new, robot, 200.0);
        let surveyed = g.survey(known, &a, &b);
        prop_assert!(surveyed.distance(new) < 1e-9);
        prop_assert!(wrap_angle(surveyed.theta - new.theta).abs() < 1e-9);
    }

    #[test]
    fn map_accepts_unique_ids_and_refuses_any_duplicate(
        ids in prop::collection::vec(any::<u32>(), 1..40),
    ) {
        let entries: Vec<_> = ids.iter().enumerate().map(|(k, &id)| apprentice::localize::LandmarkEntry {
            id, x: k as f64, y: 0.0, yaw: 0.0,
        }).collect();
        let mut sorted = ids.clone();
        sorted.sort_unstable();
        sorted.dedup();
        match LandmarkMap::new(&entries) {
            Ok(map) => {
                prop_assert_eq!(sorted.len(), ids.len());
                for (k, &id) in ids.iter().enumerate() {
                    prop_assert_eq!(map.get(id).map(|p| p.x), Some(k as f64));
                }
            }
            Err(apprentice::localize::MapError::DuplicateId { id, first_index, second_index }) => {
                prop_assert!(sorted.len() < ids.len());
                prop_assert_eq!(ids[first_index], id);
                prop_assert_eq!(ids[second_index], id);
                prop_assert!(first_index < second_index);
            }
            Err(e) => prop_assert!(false, "unexpected {e}"),
        }
    }
}
