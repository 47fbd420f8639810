//! What the StarGazer sees: the landmark in view and the sensor's pose relative to it.
//!
//! The forward model is the exact inverse of the reference conversion
//! (`/work/shared/reference/stargazer-protocol.md`, and the daemon's localiser):
//!
//! ```text
//! sensor:   p_s = p_r + R(θ_r)·(dx, dy)          θ_s = θ_r + δ
//! reported: (x, y) = 100 · R(−θ_l)·(p_s − p_l)   angle = s · wrap(θ_s − θ_l)   (degrees)
//!           z = 100 · height
//! inverse:  p_s = p_l + R(θ_l)·(x, y)/100        θ_s = θ_l + s · angle
//!           θ_r = θ_s − δ                        p_r = p_s − R(θ_r)·(dx, dy)
//! ```
//!
//! with s = −1 for [`AngleSign::Negated`] (the default: θ_s = θ_l − angle) and +1 for
//! [`AngleSign::AsReported`]; (dx, dy) the lever arm and δ the mount yaw ([`Mount`]). Uncorrected,
//! turning in place draws a circle of radius |(dx, dy)| — the paper's "small loops at turns".

use super::{AngleSign, Landmark, Mount, StarGazerConfig};
use crate::geometry::{Pose, rotate, wrap_angle};
use crate::rng::Rng;

/// One landmark as the sensor reports it, before formatting: degrees and centimetres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reading {
    /// Landmark ID.
    pub id: u32,
    /// Angle, degrees, (−180, 180].
    pub angle_deg: f64,
    /// x, centimetres.
    pub x_cm: f64,
    /// y, centimetres.
    pub y_cm: f64,
    /// z (landmark height above the sensor), centimetres.
    pub z_cm: f64,
}

/// The noiseless reading of `landmark` with the robot at `robot` (the forward model above).
pub fn sighting(robot: Pose, landmark: &Landmark, mount: Mount, sign: AngleSign) -> Reading {
    let sensor = sensor_pose(robot, mount);
    let (x, y) = rotate(-landmark.yaw, sensor.x - landmark.x, sensor.y - landmark.y);
    let angle = sign.factor() * wrap_angle(sensor.theta - landmark.yaw);
    Reading {
        id: landmark.id,
        angle_deg: wrap_angle(angle).to_degrees(),
        x_cm: x * 100.0,
        y_cm: y * 100.0,
        z_cm: landmark.height * 100.0,
    }
}

/// The robot pose a reading of `landmark` implies (the reference inverse).
pub fn robot_pose(reading: &Reading, landmark: &Landmark, mount: Mount, sign: AngleSign) -> Pose {
    let (dx, dy) = rotate(landmark.yaw, reading.x_cm / 100.0, reading.y_cm / 100.0);
    let sensor_theta = landmark.yaw + sign.factor() * reading.angle_deg.to_radians();
    let theta = wrap_angle(sensor_theta - mount.yaw);
    let (ox, oy) = rotate(theta, mount.dx, mount.dy);
    Pose::new(landmark.x + dx - ox, landmark.y + dy - oy, theta)
}

/// The sensor's pose for a robot pose.
pub fn sensor_pose(robot: Pose, mount: Mount) -> Pose {
    let (ox, oy) = rotate(robot.theta, mount.dx, mount.dy);
    Pose::new(robot.x + ox, robot.y + oy, robot.theta + mount.yaw)
}

/// One measurement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Observation {
    /// Landmarks in view, nearest first (the second only when the format carries two).
    Seen {
        first: Reading,
        second: Option<Reading>,
        /// The first reading is a phantom.
        outlier: bool,
    },
    /// No landmark in view.
    DeadZone,
}

/// The measurement model with its noise and its memory of the last landmark seen.
#[derive(Clone, Debug)]
pub(crate) struct Optics {
    landmarks: Vec<Landmark>,
    mount: Mount,
    sign: AngleSign,
    view_radius: f64,
    dead_zones: Vec<super::DeadZone>,
    sigma_xy_cm: f64,
    sigma_angle: f64,
    sigma_z: f64,
    outlier_rate: f64,
    switch_rate: f64,
    switch_frames: u32,
    two: bool,
    rng: Rng,
    last_id: Option<u32>,
    settling: u32,
    pub(crate) outliers: u64,
    /// Landmarks hidden by the script (`landmark <id> off`).
    hidden: Vec<u32>,
}

impl Optics {
    pub(crate) fn new(cfg: &StarGazerConfig, rng: Rng) -> Self {
        Optics {
            landmarks: cfg.landmarks.clone(),
            mount: cfg.mount,
            sign: cfg.angle_sign,
            view_radius: cfg.view_radius,
            dead_zones: cfg.dead_zones.clone(),
            sigma_xy_cm: cfg.sigma_xy * 100.0,
            sigma_angle: cfg.sigma_angle_deg,
            sigma_z: cfg.sigma_z_cm,
            outlier_rate: cfg.outlier_rate,
            switch_rate: cfg.switch_outlier_rate,
            switch_frames: cfg.switch_frames,
            two: cfg.format == super::ResultFormat::Count,
            rng,
            last_id: None,
            settling: 0,
            outliers: 0,
            hidden: Vec::new(),
        }
    }

    pub(crate) fn set_visible(&mut self, id: u32, visible: bool) {
        self.hidden.retain(|&h| h != id);
        if !visible {
            self.hidden.push(id);
        }
    }

    pub(crate) fn add_dead_zone(&mut self, zone: super::DeadZone) {
        self.dead_zones.push(zone);
    }

    pub(crate) fn landmark(&self, id: u32) -> Option<&Landmark> {
        self.landmarks.iter().find(|l| l.id == id)
    }

    /// The landmarks in view from `robot`, nearest first (at most two).
    pub(crate) fn in_view(&self, robot: Pose) -> [Option<&Landmark>; 2] {
        let s = sensor_pose(robot, self.mount);
        if self
            .dead_zones
            .iter()
            .any(|z| (z.0..=z.2).contains(&s.x) && (z.1..=z.3).contains(&s.y))
        {
            return [None, None];
        }
        let mut best: [Option<(f64, &Landmark)>; 2] = [None, None];
        for l in &self.landmarks {
            if self.hidden.contains(&l.id) {
                continue;
            }
            let d = (l.x - s.x).hypot(l.y - s.y);
            if d > self.view_radius {
                continue;
            }
            match best {
                [None, _] => best[0] = Some((d, l)),
                [Some((d0, _)), _] if d < d0 => {
                    best[1] = best[0];
                    best[0] = Some((d, l));
                }
                [_, None] => best[1] = Some((d, l)),
                [_, Some((d1, _))] if d < d1 => best[1] = Some((d, l)),
                _ => {}
            }
        }
        [best[0].map(|b| b.1), best[1].map(|b| b.1)]
    }

    fn noisy(&mut self, robot: Pose, l: &Landmark) -> Reading {
        let r = sighting(robot, l, self.mount, self.sign);
        Reading {
            angle_deg: wrap_deg(r.angle_deg + self.rng.gauss(self.sigma_angle)),
            x_cm: r.x_cm + self.rng.gauss(self.sigma_xy_cm),
            y_cm: r.y_cm + self.rng.gauss(self.sigma_xy_cm),
            z_cm: (r.z_cm + self.rng.gauss(self.sigma_z)).max(0.0),
            ..r
        }
    }

    /// One measurement with the robot at `robot`.
    pub(crate) fn observe(&mut self, robot: Pose) -> Observation {
        let [first, second] = self.in_view(robot).map(|l| l.copied());
        let Some(first) = first else {
            self.last_id = None;
            return Observation::DeadZone;
        };
        if self.last_id != Some(first.id) {
            self.settling = self.switch_frames;
        }
        self.last_id = Some(first.id);
        let rate = if self.settling > 0 {
            self.settling -= 1;
            self.switch_rate
        } else {
            self.outlier_rate
        };
        let mut reading = self.noisy(robot, &first);
        let outlier = self.rng.chance(rate);
        if outlier {
            // A phantom: the position jumps 0.3–1.5 m in a random direction, the angle up to 60°.
            self.outliers += 1;
            let dist = self.rng.range(30.0, 150.0);
            let dir = self
                .rng
                .range(-core::f64::consts::PI, core::f64::consts::PI);
            reading.x_cm += dist * dir.cos();
            reading.y_cm += dist * dir.sin();
            reading.angle_deg = wrap_deg(reading.angle_deg + self.rng.range(-60.0, 60.0));
        }
        let second = match second {
            Some(l) if self.two => Some(self.noisy(robot, &l)),
            _ => None,
        };
        Observation::Seen {
            first: reading,
            second,
            outlier,
        }
    }
}

fn wrap_deg(a: f64) -> f64 {
    wrap_angle(a.to_radians()).to_degrees()
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;

    fn landmark() -> Landmark {
        Landmark {
            id: 7,
            x: 2.0,
            y: 1.0,
            yaw: 0.6,
            height: 2.3,
        }
    }

    #[test]
    fn forward_then_reference_inverse_is_identity() {
        let mount = Mount {
            dx: 0.12,
            dy: -0.03,
            yaw: 0.2,
        };
        for sign in [AngleSign::Negated, AngleSign::AsReported] {
            for k in 0..16 {
                let robot = Pose::new(1.5 + 0.05 * f64::from(k), 0.7, -PI + 0.4 * f64::from(k));
                let r = sighting(robot, &landmark(), mount, sign);
                let back = robot_pose(&r, &landmark(), mount, sign);
                assert!((back.x - robot.x).abs() < 1e-9 && (back.y - robot.y).abs() < 1e-9);
                assert!(wrap_angle(back.theta - robot.theta).abs() < 1e-9);
                assert!((r.z_cm - 230.0).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn negated_convention_matches_the_reference_formula() {
        // Sensor straight under the landmark, turned +30° from the landmark frame:
        // θ_s = θ_l − angle, so the sensor reports −30°.
        let l = Landmark {
            yaw: 0.0,
            ..landmark()
        };
        let robot = Pose::new(l.x, l.y, 30f64.to_radians());
        let r = sighting(robot, &l, Mount::default(), AngleSign::Negated);
        assert!((r.angle_deg + 30.0).abs() < 1e-9);
        assert!(r.x_cm.abs() < 1e-9 && r.y_cm.abs() < 1e-9);
        // 1 m east of a landmark whose frame is turned 90°: x along the landmark's y axis.
        let l = Landmark { yaw: PI / 2.0, ..l };
        let robot = Pose::new(l.x + 1.0, l.y, PI / 2.0);
        let r = sighting(robot, &l, Mount::default(), AngleSign::Negated);
        assert!(
            r.x_cm.abs() < 1e-9 && (r.y_cm + 100.0).abs() < 1e-9,
            "{r:?}"
        );
        assert!(r.angle_deg.abs() < 1e-9);
    }

    #[test]
    fn lever_arm_draws_a_circle_when_turning_in_place() {
        let mount = Mount {
            dx: 0.1,
            dy: 0.0,
            yaw: 0.0,
        };
        let l = landmark();
        for k in 0..8 {
            let robot = Pose::new(2.0, 1.0, f64::from(k) * PI / 4.0);
            let r = sighting(robot, &l, mount, AngleSign::Negated);
            assert!((r.x_cm.hypot(r.y_cm) - 10.0).abs() < 1e-9);
        }
    }

    #[test]
    fn nearest_landmark_dead_zones_and_hiding() {
        let cfg = StarGazerConfig {
            landmarks: vec![
                Landmark {
                    id: 1,
                    x: 0.0,
                    y: 0.0,
                    yaw: 0.0,
                    height: 2.4,
                },
                Landmark {
                    id: 2,
                    x: 2.0,
                    y: 0.0,
                    yaw: 0.0,
                    height: 2.4,
                },
            ],
            dead_zones: vec![(5.0, -1.0, 6.0, 1.0)],
            ..StarGazerConfig::default()
        };
        let mut o = Optics::new(&cfg, Rng::new(3));
        let ids = |o: &Optics, x: f64| o.in_view(Pose::new(x, 0.0, 0.0)).map(|l| l.map(|l| l.id));
        assert_eq!(ids(&o, 0.8), [Some(1), Some(2)]);
        assert_eq!(ids(&o, 1.2), [Some(2), Some(1)]);
        assert_eq!(ids(&o, 3.5), [None, None]);
        assert_eq!(ids(&o, 5.5), [None, None]);
        o.set_visible(1, false);
        assert_eq!(ids(&o, 0.8), [Some(2), None]);
        assert_eq!(o.observe(Pose::new(3.5, 0.0, 0.0)), Observation::DeadZone);
    }

    #[test]
    fn outliers_cluster_after_a_switch() {
        let cfg = StarGazerConfig {
            landmarks: vec![Landmark {
                id: 1,
                x: 0.0,
                y: 0.0,
                yaw: 0.0,
                height: 2.4,
            }],
            outlier_rate: 0.0,
            switch_outlier_rate: 1.0,
            switch_frames: 3,
            ..StarGazerConfig::default()
        };
        let mut o = Optics::new(&cfg, Rng::new(3));
        let flags: Vec<bool> = (0..6)
            .map(|_| match o.observe(Pose::default()) {
                Observation::Seen { outlier, .. } => outlier,
                Observation::DeadZone => panic!("in view"),
            })
            .collect();
        assert_eq!(flags, [true, true, true, false, false, false]);
        assert_eq!(o.outliers, 3);
    }
}
