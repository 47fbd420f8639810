//! Sighting → sensor pose → robot pose: hand-computed cases, both sign conventions, the mount
//! offset, and the real two-landmark frames of `shared/vectors/stargazer-frames.txt`.

use std::f64::consts::PI;
use std::time::Duration;

use apprentice::localize::{
    AngleSign, FixOutcome, LandmarkEntry, LandmarkMap, Localizer, LocalizerConfig, Mount, Pose2,
    SensorGeometry, Sighting, StarGazerObservation, geometry::wrap_angle,
};

const MM: f64 = 1e-3;

fn sighting(id: u32, angle_deg: f64, x_cm: f64, y_cm: f64) -> Sighting {
    Sighting {
        id,
        angle_deg,
        x_cm,
        y_cm,
        z_cm: 200.0,
    }
}

fn deg(d: f64) -> f64 {
    d.to_radians()
}

#[track_caller]
fn assert_pose(got: Pose2, want: Pose2, tol_m: f64, tol_rad: f64) {
    assert!(
        got.distance(want) <= tol_m && wrap_angle(got.theta - want.theta).abs() <= tol_rad,
        "got ({:.5}, {:.5}, {:.4}°), want ({:.5}, {:.5}, {:.4}°)",
        got.x,
        got.y,
        got.theta.to_degrees(),
        want.x,
        want.y,
        want.theta.to_degrees()
    );
}

fn negated() -> SensorGeometry {
    SensorGeometry::default()
}

fn as_reported() -> SensorGeometry {
    SensorGeometry {
        angle_sign: AngleSign::AsReported,
        ..SensorGeometry::default()
    }
}

#[test]
fn landmark_at_origin_gives_the_reported_position_in_metres() {
    let s = sighting(1, 30.0, 100.0, 50.0);
    let p = negated().sensor_pose(Pose2::default(), &s);
    assert_pose(p, Pose2::new(1.0, 0.5, deg(-30.0)), 1e-12, 1e-12);
    let p = as_reported().sensor_pose(Pose2::default(), &s);
    assert_pose(p, Pose2::new(1.0, 0.5, deg(30.0)), 1e-12, 1e-12);
}

#[test]
fn rotated_and_shifted_landmark() {
    // Landmark at (2, 1) turned 90°: its x axis points along world +y, so x = 100 cm is 1 m north.
    let l = Pose2::new(2.0, 1.0, deg(90.0));
    let s = sighting(1, -45.0, 100.0, 0.0);
    assert_pose(
        negated().sensor_pose(l, &s),
        Pose2::new(2.0, 2.0, deg(135.0)),
        1e-12,
        1e-12,
    );
    assert_pose(
        as_reported().sensor_pose(l, &s),
        Pose2::new(2.0, 2.0, deg(45.0)),
        1e-12,
        1e-12,
    );
    // Landmark upside down (180°): (10, 20) cm lands at (−0.1, −0.2) from it.
    let l = Pose2::new(0.5, 0.5, PI);
    let s = sighting(1, 170.0, 10.0, 20.0);
    assert_pose(
        negated().sensor_pose(l, &s),
        Pose2::new(0.4, 0.3, deg(10.0)),
        1e-12,
        1e-12,
    );
    assert_pose(
        as_reported().sensor_pose(l, &s),
        Pose2::new(0.4, 0.3, deg(-10.0)),
        1e-12,
        1e-12,
    );
}

#[test]
fn heading_wraps_across_180_degrees() {
    let l = Pose2::new(0.0, 0.0, deg(170.0));
    let p = negated().sensor_pose(l, &sighting(1, -20.0, 0.0, 0.0));
    assert!(
        (p.theta - deg(-170.0)).abs() < 1e-12,
        "{}",
        p.theta.to_degrees()
    );
}

#[test]
fn mount_offset_removes_lever_arm_and_yaw() {
    // Sensor 10 cm ahead of the centre, robot facing north: the centre is 10 cm south.
    let g = SensorGeometry {
        mount: Mount {
            dx: 0.1,
            dy: 0.0,
            yaw: 0.0,
        },
        ..SensorGeometry::default()
    };
    assert_pose(
        g.robot_from_sensor(Pose2::new(1.0, 1.0, deg(90.0))),
        Pose2::new(1.0, 0.9, deg(90.0)),
        1e-12,
        1e-12,
    );
    // Lever (0.1, 0.05), sensor turned 10° on its mount: sensor heading 100° → robot 90°,
    // R(90°)·(0.1, 0.05) = (−0.05, 0.1), so the centre is at (0.05, −0.1).
    let g = SensorGeometry {
        mount: Mount {
            dx: 0.1,
            dy: 0.05,
            yaw: deg(10.0),
        },
        ..SensorGeometry::default()
    };
    assert_pose(
        g.robot_from_sensor(Pose2::new(0.0, 0.0, deg(100.0))),
        Pose2::new(0.05, -0.1, deg(90.0)),
        1e-12,
        1e-12,
    );
}

/// The StarGazer reading for a robot pose, written out independently of the library's inverse:
/// sensor at p + R(θ)·d with heading θ + δ; the sensor reports its position in the landmark frame
/// and, with the negated convention, angle = θ_landmark − θ_sensor.
fn reading(landmark: Pose2, robot: Pose2, m: Mount) -> Sighting {
    let (s, c) = robot.theta.sin_cos();
    let sx = robot.x + c * m.dx - s * m.dy;
    let sy = robot.y + s * m.dx + c * m.dy;
    let st = robot.theta + m.yaw;
    let (ls, lc) = landmark.theta.sin_cos();
    let (rx, ry) = (sx - landmark.x, sy - landmark.y);
    sighting(
        7,
        wrap_angle(landmark.theta - st).to_degrees(),
        100.0 * (lc * rx + ls * ry),
        100.0 * (-ls * rx + lc * ry),
    )
}

#[test]
fn turning_in_place_traces_a_circle_unless_the_offset_is_corrected() {
    let mount = Mount {
        dx: 0.12,
        dy: -0.04,
        yaw: deg(4.0),
    };
    let radius = mount.dx.hypot(mount.dy);
    let landmark = Pose2::new(0.5, 1.5, deg(17.0));
    let centre = Pose2::new(1.0, 2.0, 0.0);
    let corrected = SensorGeometry {
        mount,
        ..SensorGeometry::default()
    };
    let uncorrected = SensorGeometry::default();
    let mut directions = Vec::new();
    for k in 0..36 {
        let robot = Pose2::new(centre.x, centre.y, wrap_angle(deg(10.0 * f64::from(k))));
        let s = reading(landmark, robot, mount);
        assert_pose(corrected.robot_pose(landmark, &s), robot, 1e-9, 1e-9);
        // Uncorrected: the "robot" is the sensor, on a circle of radius |d| around the centre.
        let p = uncorrected.robot_pose(landmark, &s);
        assert!((p.distance(centre) - radius).abs() < 1e-9);
        directions.push((p.y - centre.y).atan2(p.x - centre.x));
    }
    // …and it goes all the way round: consecutive points are 10° apart on the circle.
    for w in directions.windows(2) {
        assert!((wrap_angle(w[1] - w[0]) - deg(10.0)).abs() < 1e-9);
    }
}

#[test]
fn forward_model_inverts_the_conversion() {
    let g = SensorGeometry {
        angle_sign: AngleSign::AsReported,
        mount: Mount {
            dx: -0.07,
            dy: 0.02,
            yaw: deg(-3.0),
        },
    };
    let landmark = Pose2::new(-2.0, 3.0, deg(-120.0));
    let robot = Pose2::new(-1.4, 2.2, deg(175.0));
    let s = g.sighting_for(99, landmark, robot, 230.0);
    assert_eq!((s.id, s.z_cm), (99, 230.0));
    assert_pose(g.robot_pose(landmark, &s), robot, 1e-12, 1e-12);
}

// ---- The real two-landmark frames -------------------------------------------------------------

/// Frames from `shared/vectors/stargazer-frames.txt` (real devices, collected from public drivers).
const PAIR_FRAMES: [&str; 3] = [
    "~^224610|-65.20|+22.18|+77.31|209.55|24594|-66.66|+22.79|-94.34|210.63`",
    "~^224706|-96.28|-48.90|-21.13|220.50|24594|-94.27|+101.58|-17.80|230.71`",
    "~^248|-176.67|+98.38|+8.39|181.91|370|-178.41|-37.05|+8.97|179.51`",
];

/// Splits a two-landmark result frame (`~^2<id>|a|x|y|z|<id>|a|x|y|z``) into its sightings. A
/// minimal parser for this test only; the real decoder lives in `apprentice-protocol`.
fn parse_pair(frame: &str) -> [Sighting; 2] {
    let body = frame
        .strip_prefix("~^2")
        .and_then(|b| b.strip_suffix('`'))
        .unwrap();
    let f: Vec<&str> = body.split('|').collect();
    assert_eq!(f.len(), 10, "{frame}");
    let one = |k: usize| Sighting {
        id: f[k].parse().unwrap(),
        angle_deg: f[k + 1].parse().unwrap(),
        x_cm: f[k + 2].parse().unwrap(),
        y_cm: f[k + 3].parse().unwrap(),
        z_cm: f[k + 4].parse().unwrap(),
    };
    [one(0), one(5)]
}

/// The map derived by hand from the frames above (docs/localisation.md, "The vector frames"),
/// rounded to millimetres and hundredths of a degree. Two separate installations: 24594/24610/24706
/// and 48/370. Landmark 24594 and 48 define their origins.
fn vector_map() -> LandmarkMap {
    let e = |id, x, y, yaw_deg: f64| LandmarkEntry {
        id,
        x,
        y,
        yaw: yaw_deg.to_radians(),
    };
    LandmarkMap::new(&[
        e(24594, 0.0, 0.0, 0.0),
        e(24610, 0.026, -1.722, 1.46),
        e(24706, 1.512, 0.016, -2.01),
        e(48, 0.0, 0.0, 0.0),
        e(370, 1.351, -0.017, -1.74),
    ])
    .unwrap()
}

#[test]
fn both_landmarks_of_each_vector_frame_give_one_sensor_pose() {
    let map = vector_map();
    let g = negated();
    for frame in PAIR_FRAMES {
        let [a, b] = parse_pair(frame);
        let pa = g.sensor_pose(map.get(a.id).unwrap(), &a);
        let pb = g.sensor_pose(map.get(b.id).unwrap(), &b);
        // Within the rounding of the map (1 mm, 0.005°) and of the frames (0.01 cm, 0.01°).
        assert_pose(pa, pb, 2.0 * MM, deg(0.02));
    }
}

#[test]
fn the_other_sign_convention_breaks_the_agreement() {
    // The same map read with the reported angle not negated: the headings from the two landmarks
    // differ by twice their relative yaw (≈3° for 24610/24594, 4° for 24706/24594).
    let map = vector_map();
    let g = as_reported();
    for frame in &PAIR_FRAMES[..2] {
        let [a, b] = parse_pair(frame);
        let pa = g.sensor_pose(map.get(a.id).unwrap(), &a);
        let pb = g.sensor_pose(map.get(b.id).unwrap(), &b);
        assert!(
            wrap_angle(pa.theta - pb.theta).abs() > deg(2.5),
            "{frame}: {} vs {}",
            pa.theta.to_degrees(),
            pb.theta.to_degrees()
        );
    }
}

#[test]
fn surveying_from_the_frames_reproduces_the_hand_derived_map() {
    let map = vector_map();
    let g = negated();
    for frame in PAIR_FRAMES {
        let [new, known] = {
            let [a, b] = parse_pair(frame);
            // The reference landmark (24594 or 48) is the one at the origin of the map.
            if map.get(b.id) == Some(Pose2::default()) {
                [a, b]
            } else {
                [b, a]
            }
        };
        let surveyed = g.survey(map.get(known.id).unwrap(), &known, &new);
        assert_pose(surveyed, map.get(new.id).unwrap(), 1.0 * MM, deg(0.006));
    }
}

#[test]
fn localiser_fuses_a_settled_vector_pair_and_flags_a_wrong_map() {
    let [a, b] = parse_pair(PAIR_FRAMES[0]);
    let run = |map: LandmarkMap| {
        let mut loc = Localizer::new(LocalizerConfig::default(), map).unwrap();
        let mut last = FixOutcome::DeadZone;
        for k in 0..10u64 {
            last = loc.observe(
                Duration::from_millis(100 * k),
                &StarGazerObservation::two(a, b),
            );
        }
        (last, *loc.counters())
    };
    let (last, c) = run(vector_map());
    assert_eq!(last, FixOutcome::Accepted { landmarks: 2 });
    assert_eq!(c.pair_disagreements, 0);
    assert_eq!(c.rejected_settling, 3);

    // Landmark 24610 surveyed 30 cm off: every frame now disagrees with itself.
    let mut entries: Vec<LandmarkEntry> = vector_map()
        .iter()
        .map(|(id, p)| LandmarkEntry {
            id,
            x: p.x,
            y: p.y,
            yaw: p.theta,
        })
        .collect();
    entries.iter_mut().find(|e| e.id == 24610).unwrap().x += 0.3;
    let (last, c) = run(LandmarkMap::new(&entries).unwrap());
    assert_ne!(last, FixOutcome::Accepted { landmarks: 2 });
    assert_eq!(c.pair_disagreements, 7);
}
