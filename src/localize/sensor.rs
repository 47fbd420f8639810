//! From a StarGazer sighting to the robot pose: the landmark frame, the angle sign convention and
//! the mount offset.
//!
//! Convention (see `docs/localisation.md`, checked on the two-landmark vector frames):
//! the reported (x, y) is the sensor position in the landmark's frame, so with the landmark at world
//! pose (x_l, y_l, θ_l)
//!
//! ```text
//! p_sensor = p_l + R(θ_l)·(x, y)/100        θ_sensor = θ_l − angle   (AngleSign::Negated)
//!                                           θ_sensor = θ_l + angle   (AngleSign::AsReported)
//! θ_robot  = θ_sensor − δ                   p_robot  = p_sensor − R(θ_robot)·d
//! ```
//!
//! with d = (dx, dy) the sensor position in the robot frame (lever arm) and δ the mount yaw (the
//! sensor's heading relative to the robot's).

use super::geometry::{Pose2, rotate, wrap_angle};
use super::input::Sighting;

/// How the reported angle relates to the heading. Almost every driver negates it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AngleSign {
    /// θ_sensor = θ_landmark − angle (the sensor's angle grows clockwise).
    #[default]
    Negated,
    /// θ_sensor = θ_landmark + angle.
    AsReported,
}

impl AngleSign {
    fn factor(self) -> f64 {
        match self {
            AngleSign::Negated => -1.0,
            AngleSign::AsReported => 1.0,
        }
    }
}

/// Where the StarGazer sits on the robot: lever arm (`dx` forward, `dy` left, metres, in the robot
/// frame, from the rotation centre of the base) and mount yaw (radians).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Mount {
    pub dx: f64,
    pub dy: f64,
    pub yaw: f64,
}

/// The conversion from sightings to poses, and its inverse (used by simulators and tests).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorGeometry {
    pub angle_sign: AngleSign,
    pub mount: Mount,
}

impl SensorGeometry {
    /// Sensor pose in the world from a sighting of a landmark at world pose `landmark`.
    pub fn sensor_pose(&self, landmark: Pose2, s: &Sighting) -> Pose2 {
        let (dx, dy) = rotate(landmark.theta, s.x_cm / 100.0, s.y_cm / 100.0);
        Pose2::new(
            landmark.x + dx,
            landmark.y + dy,
            wrap_angle(landmark.theta + self.angle_sign.factor() * s.angle_deg.to_radians()),
        )
    }

    /// Robot pose from the sensor pose: removes the mount yaw and the lever arm.
    pub fn robot_from_sensor(&self, sensor: Pose2) -> Pose2 {
        let theta = wrap_angle(sensor.theta - self.mount.yaw);
        let (ox, oy) = rotate(theta, self.mount.dx, self.mount.dy);
        Pose2::new(sensor.x - ox, sensor.y - oy, theta)
    }

    /// Robot pose in the world from a sighting of a landmark at world pose `landmark`.
    pub fn robot_pose(&self, landmark: Pose2, s: &Sighting) -> Pose2 {
        self.robot_from_sensor(self.sensor_pose(landmark, s))
    }

    /// Sensor pose for a robot pose (the inverse of [`Self::robot_from_sensor`]).
    pub fn sensor_from_robot(&self, robot: Pose2) -> Pose2 {
        let (ox, oy) = rotate(robot.theta, self.mount.dx, self.mount.dy);
        Pose2::new(
            robot.x + ox,
            robot.y + oy,
            wrap_angle(robot.theta + self.mount.yaw),
        )
    }

    /// What the StarGazer would report for landmark `id` at world pose `landmark` with the robot at
    /// `robot`: the forward model for simulated devices and tests. `z_cm` is passed through.
    pub fn sighting_for(&self, id: u32, landmark: Pose2, robot: Pose2, z_cm: f64) -> Sighting {
        let sensor = self.sensor_from_robot(robot);
        let (x, y) = rotate(
            -landmark.theta,
            sensor.x - landmark.x,
            sensor.y - landmark.y,
        );
        let angle = self.angle_sign.factor() * wrap_angle(sensor.theta - landmark.theta);
        Sighting {
            id,
            angle_deg: wrap_angle(angle).to_degrees(),
            x_cm: x * 100.0,
            y_cm: y * 100.0,
            z_cm,
        }
    }

    /// ∂p_robot/∂θ_sensor at robot heading `theta`: how a heading error of the sensor moves the
    /// derived robot position (through the lever arm). Used to build the fix covariance.
    pub fn lever_arm_jacobian(&self, theta: f64) -> (f64, f64) {
        let (s, c) = theta.sin_cos();
        let (dx, dy) = (self.mount.dx, self.mount.dy);
        (dx * s + dy * c, -dx * c + dy * s)
    }

    /// Surveys a landmark from a two-landmark frame: given the world pose of landmark `known` and
    /// the two sightings of one frame (`of_known`, `of_new`), the world pose of the other landmark.
    /// The two-ID firmware has no map mode; this is how a map is built at application level.
    pub fn survey(&self, known: Pose2, of_known: &Sighting, of_new: &Sighting) -> Pose2 {
        let sensor = self.sensor_pose(known, of_known);
        let theta =
            wrap_angle(sensor.theta - self.angle_sign.factor() * of_new.angle_deg.to_radians());
        let (dx, dy) = rotate(theta, of_new.x_cm / 100.0, of_new.y_cm / 100.0);
        Pose2::new(sensor.x - dx, sensor.y - dy, theta)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lever_arm_jacobian_matches_finite_differences() {
        let g = SensorGeometry {
            mount: Mount {
                dx: 0.12,
                dy: -0.05,
                yaw: 0.3,
            },
            ..SensorGeometry::default()
        };
        for theta in [-3.0, -1.0, 0.0, 0.7, 2.5] {
            let sensor = g.sensor_from_robot(Pose2::new(1.0, 2.0, theta));
            let h = 1e-6;
            let plus = g.robot_from_sensor(Pose2::new(sensor.x, sensor.y, sensor.theta + h));
            let minus = g.robot_from_sensor(Pose2::new(sensor.x, sensor.y, sensor.theta - h));
            let (a, b) = g.lever_arm_jacobian(theta);
            assert!(
                ((plus.x - minus.x) / (2.0 * h) - a).abs() < 1e-8,
                "θ {theta}"
            );
            assert!(
                ((plus.y - minus.y) / (2.0 * h) - b).abs() < 1e-8,
                "θ {theta}"
            );
        }
    }
}
