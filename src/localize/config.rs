//! Tuning of the localiser: noise models, gates, timing. Plain values in SI units (metres,
//! radians, seconds as `Duration`); the configuration loader maps its TOML keys onto these fields
//! and calls [`LocalizerConfig::validate`].

use std::fmt;
use std::time::Duration;

use super::sensor::SensorGeometry;

/// Every knob of the localiser. [`Default`] is tuned for a Kobuki with a StarGazer at 10 Hz.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalizerConfig {
    /// Angle sign convention and mount offset.
    pub geometry: SensorGeometry,

    /// 1σ position noise of one fix, metres (StarGazer repeatability ~2 cm).
    pub fix_sigma_xy: f64,
    /// 1σ heading noise of one fix, radians (resolution 1°).
    pub fix_sigma_theta: f64,

    /// Odometry distance noise, m/√m: σ(ds) over a distance L is `odom_sigma_ds · √L`.
    pub odom_sigma_ds: f64,
    /// Heading noise while turning, rad/√rad: σ over a turn of α is `odom_sigma_turn · √α`.
    pub odom_sigma_turn: f64,
    /// Heading noise from wheel slip while driving, rad/√m.
    pub odom_sigma_slip: f64,
    /// Gyro heading random walk, rad/√s (drift whether or not the robot moves).
    pub gyro_random_walk: f64,
    /// Odometry increments larger than this (metres, per call) are refused as corrupt: at 50 Hz a
    /// Kobuki moves 14 mm per frame at most.
    pub max_odometry_step: f64,

    /// Frames of a newly visible landmark (new ID, or after a dead zone) that are distrusted.
    pub settle_frames: u32,
    /// A pause in the StarGazer stream longer than this counts like a dead zone.
    pub stream_gap: Duration,

    /// Speed gate: a fix implying more than `max_speed · dt + speed_gate_margin` metres of travel
    /// since the last trusted fix is refused. Kobuki max is 0.7 m/s.
    pub max_speed: f64,
    /// Allowance for fix noise in the speed gate, metres.
    pub speed_gate_margin: f64,
    /// Turn-rate gate, rad/s (Kobuki max 180°/s), with its own noise margin in radians.
    pub max_turn_rate: f64,
    pub turn_gate_margin: f64,
    /// Innovation gate against odometry: squared Mahalanobis distance (3 degrees of freedom).
    /// 16.27 rejects 0.1 % of good fixes.
    pub innovation_gate: f64,
    /// Two landmarks in one frame agree when their robot poses differ by less than this.
    pub pair_tolerance_xy: f64,
    pub pair_tolerance_theta: f64,

    /// Consecutive mutually consistent fixes needed to localise without a prior.
    pub init_fixes: u32,
    /// Consecutive mutually consistent *rejected* fixes after which the filter re-initialises on
    /// them (kidnap, wrong prior, drifted heading).
    pub reacquire_fixes: u32,
    /// Two successive candidate fixes are consistent when, after moving the first by odometry,
    /// they differ by less than this.
    pub candidate_tolerance_xy: f64,
    pub candidate_tolerance_theta: f64,

    /// Localisation is lost after this long without a trusted fix.
    pub lost_after: Duration,
    /// Age of a StarGazer result when it arrives (the pose it describes is this old); the fix is
    /// moved forward by the odometry of that interval. Zero disables the compensation.
    pub fix_latency: Duration,
    /// [`crate::localize::Localizer::estimate`] extrapolates from the last odometry at most this far.
    pub max_extrapolation: Duration,
}

impl Default for LocalizerConfig {
    fn default() -> Self {
        Self {
            geometry: SensorGeometry::default(),
            fix_sigma_xy: 0.02,
            fix_sigma_theta: 1f64.to_radians(),
            odom_sigma_ds: 0.02,
            odom_sigma_turn: 0.03,
            odom_sigma_slip: 0.02,
            gyro_random_walk: 0.002,
            max_odometry_step: 0.25,
            settle_frames: 3,
            stream_gap: Duration::from_millis(500),
            max_speed: 1.0,
            speed_gate_margin: 0.10,
            max_turn_rate: 250f64.to_radians(),
            turn_gate_margin: 10f64.to_radians(),
            innovation_gate: 16.27,
            pair_tolerance_xy: 0.10,
            pair_tolerance_theta: 5f64.to_radians(),
            init_fixes: 3,
            reacquire_fixes: 10,
            candidate_tolerance_xy: 0.15,
            candidate_tolerance_theta: 10f64.to_radians(),
            lost_after: Duration::from_secs(2),
            fix_latency: Duration::ZERO,
            max_extrapolation: Duration::from_millis(100),
        }
    }
}

/// A configuration value out of range; names the field.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    pub field: &'static str,
    pub value: f64,
    pub requirement: &'static str,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "localisation: `{}` = {} {}",
            self.field, self.value, self.requirement
        )
    }
}

impl std::error::Error for ConfigError {}

impl LocalizerConfig {
    /// Checks every value; the error names the first bad field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        const POSITIVE: &str = "must be a positive finite number";
        const NON_NEGATIVE: &str = "must be a finite number ≥ 0";
        const AT_LEAST_ONE: &str = "must be at least 1";
        let m = self.geometry.mount;
        for (field, value) in [("mount.dx", m.dx), ("mount.dy", m.dy), ("mount.yaw", m.yaw)] {
            if !value.is_finite() || value.abs() > 10.0 {
                return Err(ConfigError {
                    field,
                    value,
                    requirement: "must be finite and within ±10 (metres or radians)",
                });
            }
        }
        for (field, value) in [
            ("fix_sigma_xy", self.fix_sigma_xy),
            ("fix_sigma_theta", self.fix_sigma_theta),
            ("max_odometry_step", self.max_odometry_step),
            ("max_speed", self.max_speed),
            ("max_turn_rate", self.max_turn_rate),
            ("innovation_gate", self.innovation_gate),
            ("pair_tolerance_xy", self.pair_tolerance_xy),
            ("pair_tolerance_theta", self.pair_tolerance_theta),
            ("candidate_tolerance_xy", self.candidate_tolerance_xy),
            ("candidate_tolerance_theta", self.candidate_tolerance_theta),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(ConfigError {
                    field,
                    value,
                    requirement: POSITIVE,
                });
            }
        }
        for (field, value) in [
            ("odom_sigma_ds", self.odom_sigma_ds),
            ("odom_sigma_turn", self.odom_sigma_turn),
            ("odom_sigma_slip", self.odom_sigma_slip),
            ("gyro_random_walk", self.gyro_random_walk),
            ("speed_gate_margin", self.speed_gate_margin),
            ("turn_gate_margin", self.turn_gate_margin),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ConfigError {
                    field,
                    value,
                    requirement: NON_NEGATIVE,
                });
            }
        }
        for (field, value) in [
            ("init_fixes", self.init_fixes),
            ("reacquire_fixes", self.reacquire_fixes),
        ] {
            if value == 0 {
                return Err(ConfigError {
                    field,
                    value: f64::from(value),
                    requirement: AT_LEAST_ONE,
                });
            }
        }
        for (field, value) in [
            ("stream_gap", self.stream_gap),
            ("lost_after", self.lost_after),
        ] {
            if value.is_zero() {
                return Err(ConfigError {
                    field,
                    value: 0.0,
                    requirement: "must be longer than zero",
                });
            }
        }
        if self.fix_latency > Duration::from_secs(1) {
            return Err(ConfigError {
                field: "fix_latency",
                value: self.fix_latency.as_secs_f64(),
                requirement: "must be at most 1 s (the pose history holds ~1.3 s at 50 Hz)",
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid() {
        LocalizerConfig::default().validate().unwrap();
    }

    /// The error for the default configuration with one change.
    fn error_with(change: impl FnOnce(&mut LocalizerConfig)) -> ConfigError {
        let mut c = LocalizerConfig::default();
        change(&mut c);
        c.validate().unwrap_err()
    }

    #[test]
    fn each_bad_value_is_named() {
        let e = error_with(|c| c.fix_sigma_xy = -0.01);
        assert_eq!(e.field, "fix_sigma_xy");
        assert!(e.to_string().contains("`fix_sigma_xy` = -0.01"));
        assert_eq!(
            error_with(|c| c.geometry.mount.dx = f64::NAN).field,
            "mount.dx"
        );
        assert_eq!(
            error_with(|c| c.reacquire_fixes = 0).field,
            "reacquire_fixes"
        );
        assert_eq!(
            error_with(|c| c.lost_after = Duration::ZERO).field,
            "lost_after"
        );
        assert_eq!(
            error_with(|c| c.gyro_random_walk = f64::INFINITY).field,
            "gyro_random_walk"
        );
        assert_eq!(
            error_with(|c| c.fix_latency = Duration::from_secs(2)).field,
            "fix_latency"
        );
    }
}
