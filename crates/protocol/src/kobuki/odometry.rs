//! Dead reckoning from the wheel encoders, and the heading from the base's gyro.

use super::drive::{M_PER_TICK, WHEELBASE_M};
use core::f64::consts::{PI, TAU};

/// A planar pose: metres and radians (heading in (−π, π]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose2 {
    /// x (m).
    pub x: f64,
    /// y (m).
    pub y: f64,
    /// Heading (rad).
    pub theta: f64,
}

/// Wraps an angle into (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let r = a.rem_euclid(TAU);
    if r > PI { r - TAU } else { r }
}

/// The signed tick difference of a 16-bit wrapping counter: correct across the wrap as long as
/// the wheel moved less than half the counter's range.
pub const fn tick_delta(previous: u16, current: u16) -> i16 {
    current.wrapping_sub(previous) as i16
}

/// What one encoder update did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OdometryUpdate {
    /// The first reading after creation or [`Odometry::rebaseline`]: taken as the new zero; the
    /// pose did not move.
    Baselined,
    /// A normal step.
    Step {
        /// Left wheel ticks.
        left_ticks: i16,
        /// Right wheel ticks.
        right_ticks: i16,
        /// Distance travelled by the centre (m).
        distance: f64,
        /// Heading change (rad), from the gyro when given, else from the encoders.
        dtheta: f64,
    },
    /// A step larger than the jump limit: the counters restarted (a power-cycled base) or frames
    /// were lost for long. Taken as a new baseline; the pose did not move.
    Jump {
        /// Left wheel ticks of the rejected step.
        left_ticks: i16,
        /// Right wheel ticks of the rejected step.
        right_ticks: i16,
    },
}

/// Encoder odometry: integrates the wheel ticks of every basic-sensor frame into a pose.
///
/// Each step moves along the heading from *before* the step; the heading comes from the gyro when
/// the caller passes one (better than the encoders' on a skid-steer base), else from the wheel
/// difference. The pose carries on across [`Odometry::rebaseline`] (reconnects).
#[derive(Clone, Copy, Debug)]
pub struct Odometry {
    last: Option<(u16, u16)>,
    pose: Pose2,
    jump_limit: u16,
}

impl Default for Odometry {
    fn default() -> Self {
        Self::new()
    }
}

impl Odometry {
    /// The default jump limit in ticks per update: ≈ 17 cm, 12 frames at the top speed.
    pub const DEFAULT_JUMP_LIMIT: u16 = 2000;

    /// Odometry at the origin, waiting for its first reading.
    pub const fn new() -> Self {
        Odometry {
            last: None,
            pose: Pose2 {
                x: 0.0,
                y: 0.0,
                theta: 0.0,
            },
            jump_limit: Self::DEFAULT_JUMP_LIMIT,
        }
    }

    /// With a different jump limit (ticks per update; above it a step is taken as a restart).
    pub const fn with_jump_limit(mut self, ticks: u16) -> Self {
        self.jump_limit = ticks;
        self
    }

    /// The current pose.
    pub const fn pose(&self) -> Pose2 {
        self.pose
    }

    /// Moves the pose (e.g. to a localisation fix); the encoder baseline is kept.
    pub fn set_pose(&mut self, pose: Pose2) {
        self.pose = Pose2 {
            theta: wrap_angle(pose.theta),
            ..pose
        };
    }

    /// Forgets the encoder baseline: the next reading becomes the new zero. Call after the port
    /// was reopened (a power-cycled base restarts its counters).
    pub fn rebaseline(&mut self) {
        self.last = None;
    }

    /// Integrates one encoder reading. `heading` is the absolute heading after this step from
    /// [`GyroHeading`] when available.
    pub fn update(&mut self, left: u16, right: u16, heading: Option<f64>) -> OdometryUpdate {
        let Some((last_left, last_right)) = self.last.replace((left, right)) else {
            if let Some(h) = heading {
                self.pose.theta = wrap_angle(h);
            }
            return OdometryUpdate::Baselined;
        };
        let left_ticks = tick_delta(last_left, left);
        let right_ticks = tick_delta(last_right, right);
        if left_ticks.unsigned_abs() > self.jump_limit
            || right_ticks.unsigned_abs() > self.jump_limit
        {
            if let Some(h) = heading {
                self.pose.theta = wrap_angle(h);
            }
            return OdometryUpdate::Jump {
                left_ticks,
                right_ticks,
            };
        }
        let dl = f64::from(left_ticks) * M_PER_TICK;
        let dr = f64::from(right_ticks) * M_PER_TICK;
        let distance = (dl + dr) / 2.0;
        let dtheta = match heading {
            Some(h) => wrap_angle(h - self.pose.theta),
            None => (dr - dl) / WHEELBASE_M,
        };
        self.pose.x += distance * self.pose.theta.cos();
        self.pose.y += distance * self.pose.theta.sin();
        self.pose.theta = wrap_angle(self.pose.theta + dtheta);
        OdometryUpdate::Step {
            left_ticks,
            right_ticks,
            distance,
            dtheta,
        }
    }
}

/// The heading from the base's integrated gyro angle (inertial sub-payload, 0.01°), relative to
/// where it started: the first reading is heading `initial`, and after [`GyroHeading::rebaseline`]
/// the next reading continues from the last heading instead of jumping.
#[derive(Clone, Copy, Debug, Default)]
pub struct GyroHeading {
    offset: Option<i16>,
    base: f64,
    heading: Option<f64>,
}

impl GyroHeading {
    /// Starts at heading 0.
    pub const fn new() -> Self {
        GyroHeading {
            offset: None,
            base: 0.0,
            heading: None,
        }
    }

    /// Starts at heading `initial` (rad).
    pub fn starting_at(initial: f64) -> Self {
        GyroHeading {
            offset: None,
            base: wrap_angle(initial),
            heading: None,
        }
    }

    /// Takes one inertial angle reading (0.01°) and returns the heading in (−π, π].
    pub fn update(&mut self, angle_centideg: i16) -> f64 {
        let offset = *self.offset.get_or_insert(angle_centideg);
        let rel = (f64::from(angle_centideg) - f64::from(offset)) / 100.0;
        let h = wrap_angle(self.base + rel.to_radians());
        self.heading = Some(h);
        h
    }

    /// The last heading, once a reading arrived.
    pub const fn heading(&self) -> Option<f64> {
        self.heading
    }

    /// The next reading becomes the new reference, continuing from the current heading; call after
    /// the port was reopened (the base restarts its integration at power-on).
    pub fn rebaseline(&mut self) {
        if let Some(h) = self.heading {
            self.base = h;
        }
        self.offset = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_delta_wraps() {
        assert_eq!(tick_delta(65530, 4), 10);
        assert_eq!(tick_delta(4, 65530), -10);
        assert_eq!(tick_delta(100, 100), 0);
    }

    #[test]
    fn straight_across_wrap() {
        let mut o = Odometry::new();
        assert_eq!(o.update(65000, 65000, None), OdometryUpdate::Baselined);
        // 1172 ticks ≈ 0.1 m each step, across the 16-bit wrap
        let mut l = 65000u16;
        for _ in 0..10 {
            l = l.wrapping_add(1172);
            assert!(matches!(o.update(l, l, None), OdometryUpdate::Step { .. }));
        }
        let p = o.pose();
        assert!((p.x - 10.0 * 1172.0 * M_PER_TICK).abs() < 1e-9 && p.y.abs() < 1e-12);
    }

    #[test]
    fn turn_in_place_from_encoders() {
        let mut o = Odometry::new();
        o.update(0, 0, None);
        // a quarter turn in four steps: each wheel travels π/2 · b/2 in total
        let ticks = (core::f64::consts::FRAC_PI_2 * WHEELBASE_M / 2.0 / M_PER_TICK).round() as i16;
        for k in 1..=4i16 {
            let t = ticks * k / 4;
            o.update((-t) as u16, t as u16, None);
        }
        let p = o.pose();
        assert!(
            (p.theta - core::f64::consts::FRAC_PI_2).abs() < 1e-3,
            "{p:?}"
        );
        assert!(p.x.abs() < 1e-12);
    }

    #[test]
    fn moves_along_heading_before_step() {
        let mut o = Odometry::new();
        o.update(0, 0, Some(0.0));
        // gyro says we turned to π/2 during a 0.1 m step: the step still goes along x
        o.update(1172, 1172, Some(core::f64::consts::FRAC_PI_2));
        let p = o.pose();
        assert!((p.x - 1172.0 * M_PER_TICK).abs() < 1e-9 && p.y.abs() < 1e-12);
        o.update(2344, 2344, Some(core::f64::consts::FRAC_PI_2));
        assert!((o.pose().y - 1172.0 * M_PER_TICK).abs() < 1e-9);
    }

    #[test]
    fn rebaseline_and_jump() {
        let mut o = Odometry::new();
        o.update(10_000, 10_000, None);
        o.update(11_000, 11_000, None);
        let x = o.pose().x;
        // power-cycled base: counters restart near 0 — a jump, not a 10000-tick step
        assert!(matches!(o.update(5, 5, None), OdometryUpdate::Jump { .. }));
        assert_eq!(o.pose().x, x);
        assert!(matches!(
            o.update(105, 105, None),
            OdometryUpdate::Step { .. }
        ));
        o.rebaseline();
        assert_eq!(o.update(30_000, 30_000, None), OdometryUpdate::Baselined);
        assert!(o.pose().x > x);
    }

    #[test]
    fn gyro_heading_offsets_and_rebaselines() {
        let mut g = GyroHeading::new();
        assert_eq!(g.heading(), None);
        assert_eq!(g.update(-6245), 0.0);
        let h = g.update(-6245 + 9000);
        assert!((h - core::f64::consts::FRAC_PI_2).abs() < 1e-12);
        // wrap: from +179° to −179° relative is a 2° step, heading stays continuous mod 2π
        let mut g = GyroHeading::starting_at(3.0);
        g.update(0);
        assert!((g.update(100) - wrap_angle(3.0 + 0.01f64.to_radians() * 100.0)).abs() < 1e-12);
        // reconnect: the base restarts at angle 0; heading continues
        let before = g.heading().unwrap();
        g.rebaseline();
        assert!((g.update(0) - before).abs() < 1e-12);
    }
}
