//! The localiser end to end in simulated time: outlier defences, fusion accuracy and consistency
//! on a simulated drive, loss and re-acquisition.

mod localize_sim;

use std::f64::consts::PI;
use std::time::Duration;

use apprentice::localize::{
    Counters, FixOutcome, LocalisationState, Localizer, LocalizerConfig, Odometry, OdometryOutcome,
    Pose2, RejectReason, Sighting, StarGazerObservation,
    geometry::{Mat3, inverse, wrap_angle},
};
use localize_sim::*;

fn config() -> LocalizerConfig {
    LocalizerConfig {
        geometry: geometry(),
        ..LocalizerConfig::default()
    }
}

fn localizer(config: LocalizerConfig) -> Localizer {
    Localizer::new(config, grid_map()).unwrap()
}

/// Drives the localiser with a standing robot for `ticks` Kobuki frames from `t0`, a StarGazer
/// frame every fifth tick produced by `frame`. Returns the end time and the last fix outcome.
fn stand(
    loc: &mut Localizer,
    t0: Duration,
    ticks: u32,
    mut frame: impl FnMut(u32) -> StarGazerObservation,
) -> (Duration, Option<FixOutcome>) {
    let mut t = t0;
    let mut last = None;
    for k in 0..ticks {
        t += TICK;
        loc.predict(t, Odometry::default());
        if k % FIX_EVERY == FIX_EVERY - 1 {
            last = Some(loc.observe(t, &frame(k)));
        }
    }
    (t, last)
}

/// Near landmark 2 at (0, 0): the sensor sees it alone at this pose (view radius 0.9 m).
const HOME: Pose2 = Pose2::new(0.3, 0.2, 0.4);

fn one(s: Sighting) -> StarGazerObservation {
    StarGazerObservation::one(s)
}

/// A sighting of landmark `id` as seen from `robot`, with uniform jitter of ±2 cm and ±1°.
fn jittered(sensor: &Sensor, id: u32, robot: Pose2, rng: &mut Rng) -> Sighting {
    let mut s = sensor.exact(id, robot);
    s.x_cm += rng.symmetric(2.0);
    s.y_cm += rng.symmetric(2.0);
    s.angle_deg += rng.symmetric(1.0);
    s
}

fn localised_at_home(config: LocalizerConfig) -> (Localizer, Duration, Rng) {
    let sensor = Sensor::new();
    let mut rng = Rng::new(7);
    let mut loc = localizer(config);
    let (t, _) = stand(&mut loc, Duration::ZERO, 100, |_| {
        one(jittered(&sensor, 2, HOME, &mut rng))
    });
    assert_eq!(loc.state_at(t), LocalisationState::Localised);
    (loc, t, rng)
}

#[test]
fn localises_after_settling_and_init_fixes() {
    let sensor = Sensor::new();
    let mut loc = localizer(config());
    let mut outcomes = Vec::new();
    for k in 1..=8u64 {
        let t = ms(100 * k);
        outcomes.push((loc.observe(t, &one(sensor.exact(2, HOME))), loc.state_at(t)));
    }
    use FixOutcome::*;
    use LocalisationState::*;
    let settling = Rejected(RejectReason::Settling);
    assert_eq!(
        outcomes,
        vec![
            (settling, NotLocalised),
            (settling, NotLocalised),
            (settling, NotLocalised),
            (Initialising { consistent: 1 }, NotLocalised),
            (Initialising { consistent: 2 }, NotLocalised),
            (Initialised, Localised),
            (Accepted { landmarks: 1 }, Localised),
            (Accepted { landmarks: 1 }, Localised),
        ]
    );
    let e = loc.estimate(ms(800));
    assert!(error(e.pose, HOME).0 < 1e-9 && error(e.pose, HOME).1 < 1e-9);
    assert!(e.quality > 0.99, "{e:?}");
}

#[test]
fn jitter_passes_and_a_metre_outlier_is_rejected() {
    let sensor = Sensor::new();
    let (mut loc, t, mut rng) = localised_at_home(config());
    let before = *loc.counters();
    // 30 s of ±2 cm / ±1° jitter: every frame is used.
    let (t, _) = stand(&mut loc, t, 1500, |_| {
        one(jittered(&sensor, 2, HOME, &mut rng))
    });
    let c = *loc.counters();
    assert_eq!(c.accepted - before.accepted, 300);
    assert_eq!(c.rejected(), before.rejected());
    let e = loc.estimate(t);
    assert!(error(e.pose, HOME).0 < 0.01, "{e:?}");

    // A fix 1 m off, 100 ms later: refused by the speed gate; the estimate does not move.
    let outlier = sensor.exact(2, Pose2::new(HOME.x + 0.8, HOME.y - 0.6, HOME.theta));
    let t = t + ms(100);
    loc.predict(t, Odometry::default());
    assert_eq!(
        loc.observe(t, &one(outlier)),
        FixOutcome::Rejected(RejectReason::Speed)
    );
    assert!(loc.estimate(t).pose.distance(e.pose) < 1e-9);
    assert_eq!(loc.counters().rejected_speed, 1);

    // With the speed gate out of the way, the innovation gate catches it.
    let (mut loc, t, _) = localised_at_home(LocalizerConfig {
        max_speed: 1e3,
        ..config()
    });
    let pose = loc.estimate(t).pose;
    assert_eq!(
        loc.observe(t + ms(100), &one(outlier)),
        FixOutcome::Rejected(RejectReason::Innovation)
    );
    assert!(loc.estimate(t).pose.distance(pose) < 1e-9);
    assert_eq!(loc.counters().rejected_innovation, 1);
}

#[test]
fn unknown_ids_are_rejected_and_counted() {
    let sensor = Sensor::new();
    let (mut loc, t, _) = localised_at_home(config());
    let mut stranger = sensor.exact(2, HOME);
    stranger.id = 4095;
    let t = t + ms(100);
    // Next to a known, settled landmark the stranger is skipped, the frame used.
    assert_eq!(
        loc.observe(
            t,
            &StarGazerObservation::two(stranger, sensor.exact(2, HOME))
        ),
        FixOutcome::Accepted { landmarks: 1 }
    );
    assert_eq!(
        loc.observe(t + ms(100), &one(stranger)),
        FixOutcome::Rejected(RejectReason::UnknownId)
    );
    let c = loc.counters();
    assert_eq!((c.rejected_unknown_id, c.unknown_sightings), (1, 2));
}

#[test]
fn malformed_sightings_are_rejected() {
    let sensor = Sensor::new();
    let (mut loc, t, _) = localised_at_home(config());
    for (k, bad) in [
        Sighting {
            x_cm: f64::NAN,
            ..sensor.exact(2, HOME)
        },
        Sighting {
            angle_deg: f64::INFINITY,
            ..sensor.exact(2, HOME)
        },
        Sighting {
            y_cm: 1e9,
            ..sensor.exact(2, HOME)
        },
    ]
    .into_iter()
    .enumerate()
    {
        let t = t + ms(100 * (k as u64 + 1));
        assert_eq!(
            loc.observe(t, &one(bad)),
            FixOutcome::Rejected(RejectReason::Malformed)
        );
    }
    assert_eq!(
        loc.observe(t + ms(400), &StarGazerObservation::Landmarks([None, None])),
        FixOutcome::Rejected(RejectReason::Malformed)
    );
    assert!(loc.estimate(t).pose.is_finite());
}

#[test]
fn distrust_window_after_a_landmark_change_and_after_a_dead_zone() {
    let sensor = Sensor::new();
    let (mut loc, t0, _) = localised_at_home(config());
    let t = std::cell::Cell::new(t0);
    let next = |loc: &mut Localizer, obs: StarGazerObservation| {
        t.set(t.get() + ms(100));
        loc.observe(t.get(), &obs)
    };
    let settling = FixOutcome::Rejected(RejectReason::Settling);
    // The view switches to landmark 18 (at 1.5, 0); same pose, so only the ID changed.
    for _ in 0..3 {
        assert_eq!(next(&mut loc, one(sensor.exact(18, HOME))), settling);
    }
    assert_eq!(
        next(&mut loc, one(sensor.exact(18, HOME))),
        FixOutcome::Accepted { landmarks: 1 }
    );
    // A dead zone: the same landmark must settle again.
    assert_eq!(
        next(&mut loc, StarGazerObservation::DeadZone),
        FixOutcome::DeadZone
    );
    for _ in 0..3 {
        assert_eq!(next(&mut loc, one(sensor.exact(18, HOME))), settling);
    }
    assert_eq!(
        next(&mut loc, one(sensor.exact(18, HOME))),
        FixOutcome::Accepted { landmarks: 1 }
    );
    // A second landmark coming into view while the first is trusted: the frame is used with the
    // trusted one alone until the newcomer has settled, then with both.
    let pair = StarGazerObservation::two(sensor.exact(18, HOME), sensor.exact(2, HOME));
    for _ in 0..3 {
        assert_eq!(next(&mut loc, pair), FixOutcome::Accepted { landmarks: 1 });
    }
    assert_eq!(next(&mut loc, pair), FixOutcome::Accepted { landmarks: 2 });
    // A pause in the stream longer than `stream_gap` counts like a dead zone.
    t.set(t.get() + ms(1000));
    assert_eq!(next(&mut loc, one(sensor.exact(18, HOME))), settling);
    assert_eq!(loc.counters().stream_gaps, 1);
}

#[test]
fn speed_gate_scales_with_the_time_since_the_last_trusted_fix() {
    let sensor = Sensor::new();
    // The innovation gate is opened wide so only the speed gate decides.
    let (mut loc, t, _) = localised_at_home(LocalizerConfig {
        innovation_gate: 1e12,
        ..config()
    });
    // A 90° turn in 100 ms: refused.
    let turned = Pose2::new(HOME.x, HOME.y, HOME.theta + PI / 2.0);
    assert_eq!(
        loc.observe(t + ms(100), &one(sensor.exact(2, turned))),
        FixOutcome::Rejected(RejectReason::Speed)
    );
    // A 0.4 m jump: refused while it implies more than 1 m/s (+ 0.1 m margin) since the last
    // trusted fix, accepted once that much time has passed.
    let moved = Pose2::new(HOME.x + 0.4, HOME.y, HOME.theta);
    let outcomes: Vec<FixOutcome> = (2..=4)
        .map(|k| loc.observe(t + ms(100 * k), &one(sensor.exact(2, moved))))
        .collect();
    let speed = FixOutcome::Rejected(RejectReason::Speed);
    assert_eq!(
        outcomes,
        vec![speed, speed, FixOutcome::Accepted { landmarks: 1 }]
    );
}

#[test]
fn pair_disagreement_uses_the_landmark_the_odometry_supports() {
    let sensor = Sensor::new();
    let (mut loc, mut t, _) = localised_at_home(config());
    let good = sensor.exact(2, HOME);
    // Landmark 18 reports a pose 40 cm off (as if surveyed wrong).
    let bad = sensor.exact(18, Pose2::new(HOME.x, HOME.y + 0.4, HOME.theta));
    for k in 0..6 {
        t += ms(100);
        let out = loc.observe(t, &StarGazerObservation::two(bad, good));
        assert_eq!(out, FixOutcome::Accepted { landmarks: 1 }, "frame {k}");
    }
    // 18 was settling for 3 frames; the 3 after disagreed.
    assert_eq!(loc.counters().pair_disagreements, 3);
    assert!(error(loc.estimate(t).pose, HOME).0 < 0.01);
}

#[test]
fn refuses_corrupt_odometry() {
    let (mut loc, t, _) = localised_at_home(config());
    let pose = loc.estimate(t).pose;
    for (k, odom) in [
        Odometry::new(f64::NAN, 0.0),
        Odometry::new(0.0, f64::INFINITY),
        Odometry::new(5.0, 0.0),
        Odometry::new(0.0, 4.0),
    ]
    .into_iter()
    .enumerate()
    {
        let t = t + TICK * (k as u32 + 1);
        assert_eq!(loc.predict(t, odom), OdometryOutcome::Refused);
        assert_eq!(loc.estimate(t).pose, pose);
    }
    assert_eq!(loc.counters().odometry_refused, 4);
}

#[test]
fn lost_after_the_timeout_and_localised_again_when_fixes_return() {
    let sensor = Sensor::new();
    let (mut loc, t0, _) = localised_at_home(config());
    let sigma0 = loc.estimate(t0).position_sigma;
    // The robot drives 0.2 m/s straight on through a dead zone.
    let mut t = t0;
    let mut truth = HOME;
    let mut states = Vec::new();
    for k in 0..150u32 {
        t += TICK;
        let ds = 0.2 * TICK.as_secs_f64();
        truth = Pose2::new(
            truth.x + ds * truth.theta.cos(),
            truth.y + ds * truth.theta.sin(),
            truth.theta,
        );
        loc.predict(t, Odometry::new(ds, 0.0));
        if k.is_multiple_of(FIX_EVERY) {
            loc.observe(t, &StarGazerObservation::DeadZone);
        }
        states.push((t - t0, loc.state_at(t)));
    }
    for (since, state) in &states {
        let want = if *since > Duration::from_secs(2) {
            LocalisationState::Lost
        } else {
            LocalisationState::Localised
        };
        assert_eq!(*state, want, "{since:?}");
    }
    let e = loc.estimate(t);
    assert_eq!(e.quality, 0.0);
    assert!(
        e.position_sigma > sigma0,
        "{} vs {sigma0}",
        e.position_sigma
    );
    assert!(e.since_fix.unwrap() > Duration::from_secs(2));

    // Landmark 18 comes into view: after settling, the first fix is accepted again.
    let mut outcomes = Vec::new();
    for _ in 0..4 {
        t += ms(100);
        outcomes.push(loc.observe(t, &one(sensor.exact(18, truth))));
    }
    assert_eq!(outcomes[3], FixOutcome::Accepted { landmarks: 1 });
    assert_eq!(loc.state_at(t), LocalisationState::Localised);
}

#[test]
fn lost_when_the_sensor_goes_silent() {
    let (loc, t, _) = localised_at_home(config());
    assert_eq!(loc.state_at(t + ms(1900)), LocalisationState::Localised);
    assert_eq!(loc.state_at(t + ms(2200)), LocalisationState::Lost);
    assert_eq!(loc.estimate(t + ms(2200)).state, LocalisationState::Lost);
}

#[test]
fn reacquires_after_a_kidnap() {
    let sensor = Sensor::new();
    let (mut loc, t, mut rng) = localised_at_home(config());
    // Carried to the far corner, near landmark at (4.5, 3.0), with no odometry.
    let elsewhere = Pose2::new(4.2, 2.8, -2.0);
    let far_id = sensor
        .entries
        .iter()
        .find(|e| e.x == 4.5 && e.y == 3.0)
        .unwrap()
        .id;
    let (t, _) = stand(&mut loc, t, 5 * 16, |_| {
        one(jittered(&sensor, far_id, elsewhere, &mut rng))
    });
    let c = *loc.counters();
    assert_eq!(c.reinitialised, 1, "{c:?}");
    // 3 settling, 9 rejected, the 10th re-initialises, the rest are accepted.
    assert_eq!(c.rejected_speed + c.rejected_innovation, 9);
    let e = loc.estimate(t);
    assert!(error(e.pose, elsewhere).0 < 0.03, "{e:?}");
    assert!(error(e.pose, elsewhere).1 < 2f64.to_radians());
    assert_eq!(e.state, LocalisationState::Localised);
}

#[test]
fn a_wrong_prior_is_replaced_and_a_right_one_used_at_once() {
    let sensor = Sensor::new();
    let mut loc = localizer(config());
    loc.set_prior(Pose2::new(HOME.x + 1.0, HOME.y, HOME.theta), 0.05, 0.05);
    assert_eq!(
        loc.state_at(Duration::ZERO),
        LocalisationState::NotLocalised
    );
    let (t, last) = stand(&mut loc, Duration::ZERO, 5 * 20, |_| {
        one(sensor.exact(2, HOME))
    });
    assert_eq!(last, Some(FixOutcome::Accepted { landmarks: 1 }));
    assert_eq!(loc.counters().reinitialised, 1);
    assert!(error(loc.estimate(t).pose, HOME).0 < 1e-6);

    let mut loc = localizer(config());
    loc.set_prior(Pose2::new(HOME.x + 0.03, HOME.y, HOME.theta), 0.05, 0.05);
    let (_, last) = stand(&mut loc, Duration::ZERO, 5 * 4, |_| {
        one(sensor.exact(2, HOME))
    });
    assert_eq!(last, Some(FixOutcome::Accepted { landmarks: 1 }));
    assert_eq!(
        loc.counters().initialising + loc.counters().reinitialised,
        0
    );
}

#[test]
fn scattered_outliers_never_reinitialise() {
    let sensor = Sensor::new();
    let (mut loc, t, mut rng) = localised_at_home(config());
    let before = *loc.counters();
    let mut outliers = 0;
    let (t, _) = stand(&mut loc, t, 5 * 600, |k| {
        if (k / FIX_EVERY).is_multiple_of(3) {
            outliers += 1;
            let a = rng.uniform() * 2.0 * PI;
            let off = Pose2::new(HOME.x + a.cos(), HOME.y + a.sin(), HOME.theta);
            one(sensor.exact(2, off))
        } else {
            one(jittered(&sensor, 2, HOME, &mut rng))
        }
    });
    let c = *loc.counters();
    assert_eq!(c.reinitialised, 0);
    assert_eq!(c.rejected() - before.rejected(), outliers);
    assert_eq!(c.accepted - before.accepted, 600 - outliers);
    assert!(error(loc.estimate(t).pose, HOME).0 < 0.01);
}

/// Runs the L-shaped drive; returns (final position error, final heading error, mean NEES, share
/// of fix instants outside the 99.9 % gate, counters, odometry-only final error).
fn l_drive(seed: u64, config: LocalizerConfig) -> (f64, f64, f64, f64, Counters, f64) {
    let sensor = Sensor::new();
    let odometry = OdometryModel {
        scale: 1.02,
        gyro_bias: 3f64.to_radians() / 60.0,
        sigma_ds: 0.0002,
        sigma_dtheta: 0.0005,
    };
    let mut rng = Rng::new(seed);
    let start = Pose2::new(0.6, 0.6, 0.0);
    let legs = [
        leg(0.0, 0.0, 1.0),
        leg(0.3, 0.0, 10.0),
        leg(0.0, 0.6, PI / 2.0 / 0.6),
        leg(0.3, 0.0, 20.0 / 3.0),
        leg(0.0, 0.0, 1.0),
    ];
    let truth = script(start, &legs);
    let mut loc = Localizer::new(config, grid_map()).unwrap();
    let mut dead_reckoning = start;
    let (mut nees_sum, mut nees_n, mut outside) = (0.0, 0u32, 0u32);
    let mut t = Duration::ZERO;
    for (k, &(pose, ds, dth)) in truth.iter().enumerate() {
        t += TICK;
        let odom = odometry.measure(ds, dth, TICK.as_secs_f64(), &mut rng);
        loc.predict(t, odom);
        let mid = dead_reckoning.theta + 0.5 * odom.dtheta;
        dead_reckoning = Pose2::new(
            dead_reckoning.x + odom.ds * mid.cos(),
            dead_reckoning.y + odom.ds * mid.sin(),
            wrap_angle(dead_reckoning.theta + odom.dtheta),
        );
        if k as u32 % FIX_EVERY == FIX_EVERY - 1 {
            loc.observe(t, &sensor.observe(pose, &mut rng));
            let e = loc.estimate(t);
            if e.state == LocalisationState::Localised {
                let d2 = nees(e.pose, pose, &e.covariance);
                nees_sum += d2;
                nees_n += 1;
                if d2 > 16.27 {
                    outside += 1;
                }
            }
        }
    }
    let end = truth.last().unwrap().0;
    let e = loc.estimate(t);
    let (pos, head) = error(e.pose, end);
    (
        pos,
        head,
        nees_sum / f64::from(nees_n),
        f64::from(outside) / f64::from(nees_n),
        *loc.counters(),
        dead_reckoning.distance(end),
    )
}

fn nees(est: Pose2, truth: Pose2, cov: &Mat3) -> f64 {
    let e = [
        est.x - truth.x,
        est.y - truth.y,
        wrap_angle(est.theta - truth.theta),
    ];
    let p = inverse(cov).unwrap();
    (0..3)
        .map(|i| (0..3).map(|j| e[i] * p[i][j] * e[j]).sum::<f64>())
        .sum()
}

#[test]
fn simulated_l_drive_ends_near_the_truth_with_a_consistent_covariance() {
    for seed in [1, 2, 3] {
        let (pos, head, mean_nees, outside, c, odometry_only) = l_drive(seed, config());
        println!(
            "seed {seed}: error {:.1} mm, {:.2}°, mean NEES {mean_nees:.2}, outside {:.1} %, odometry-only {:.1} mm, {c:?}",
            pos * 1e3,
            head.to_degrees(),
            outside * 100.0,
            odometry_only * 1e3
        );
        assert!(pos < 0.03, "seed {seed}: {pos}");
        assert!(head < 1.5f64.to_radians(), "seed {seed}: {head}");
        // Without the fixes the same odometry ends far off: the fusion is doing the work.
        assert!(odometry_only > 0.05, "seed {seed}: {odometry_only}");
        // Consistency: the mean NEES of a 3-state filter is 3 when the covariance is right; the
        // filter may be somewhat conservative (pairs are fused with single-fix noise), never
        // overconfident by much.
        assert!((0.5..=4.5).contains(&mean_nees), "seed {seed}: {mean_nees}");
        assert!(outside < 0.02, "seed {seed}: {outside}");
        assert_eq!(c.reinitialised, 0);
        assert!(c.dead_zones > 0 && c.accepted_pairs > 0 && c.rejected_settling > 0);
        assert_eq!(
            c.accepted
                + c.initialising
                + c.initialised
                + c.reinitialised
                + c.dead_zones
                + c.rejected(),
            c.frames
        );
    }
}

#[test]
fn heading_tracks_through_the_wrap_while_spinning() {
    let sensor = Sensor::new();
    let mut rng = Rng::new(11);
    let truth = script(HOME, &[leg(0.0, 1.0, 4.0 * PI)]); // two full turns
    let (mut loc, t0, _) = localised_at_home(config());
    let before = *loc.counters();
    let mut t = t0;
    let mut worst: f64 = 0.0;
    for (k, &(pose, ds, dth)) in truth.iter().enumerate() {
        t += TICK;
        loc.predict(t, Odometry::new(ds, dth));
        if k as u32 % FIX_EVERY == FIX_EVERY - 1 {
            loc.observe(t, &one(jittered(&sensor, 2, pose, &mut rng)));
        }
        worst = worst.max(error(loc.estimate(t).pose, pose).1);
    }
    assert!(worst < 1.5f64.to_radians(), "{}", worst.to_degrees());
    let c = loc.counters();
    assert_eq!(c.rejected(), before.rejected(), "{c:?}");
    assert_eq!(c.accepted - before.accepted, truth.len() as u64 / 5);
}

#[test]
fn standing_at_heading_pi_with_jitter_across_the_wrap() {
    // Heading exactly ±π: the ±1° jitter puts every other fix on the other side of the wrap.
    let sensor = Sensor::new();
    let facing_west = Pose2::new(HOME.x, HOME.y, PI);
    let mut rng = Rng::new(3);
    let mut loc = localizer(config());
    let (t, _) = stand(&mut loc, Duration::ZERO, 5 * 200, |_| {
        one(jittered(&sensor, 2, facing_west, &mut rng))
    });
    let c = loc.counters();
    assert_eq!(c.rejected(), 3, "only the settling frames: {c:?}");
    let (pos, head) = error(loc.estimate(t).pose, facing_west);
    assert!(pos < 0.01 && head < 0.5f64.to_radians(), "{pos} {head}");
}

#[test]
fn latency_compensation_removes_the_lag_of_delayed_fixes() {
    // Fixes describe the pose 100 ms before they arrive; the robot drives 0.5 m/s.
    let run = |latency: Duration| {
        let sensor = Sensor::new();
        let truth = script(Pose2::new(0.2, 0.1, 0.0), &[leg(0.5, 0.0, 8.0)]);
        let mut loc = localizer(LocalizerConfig {
            fix_latency: latency,
            ..config()
        });
        let mut t = Duration::ZERO;
        let (mut sum, mut n) = (0.0, 0);
        for (k, &(pose, ds, dth)) in truth.iter().enumerate() {
            t += TICK;
            loc.predict(t, Odometry::new(ds, dth));
            if k % 5 == 4 && k >= 5 {
                let seen = truth[k - 5].0;
                // The nearest landmark in view of the delayed pose.
                let obs = sensor.observe(seen, &mut Rng::new(k as u64));
                loc.observe(t, &obs);
            }
            let e = loc.estimate(t);
            if e.state == LocalisationState::Localised {
                sum += error(e.pose, pose).0;
                n += 1;
            }
        }
        sum / f64::from(n)
    };
    let lagging = run(Duration::ZERO);
    let compensated = run(Duration::from_millis(100));
    println!(
        "mean error without compensation {:.1} mm, with {:.1} mm",
        lagging * 1e3,
        compensated * 1e3
    );
    assert!(compensated < 0.5 * lagging, "{compensated} vs {lagging}");
    assert!(compensated < 0.015);
}
