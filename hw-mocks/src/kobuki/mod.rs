//! The simulated Kobuki base: motor controller, sensors and the feedback it streams.

mod base;
mod drive;

pub(crate) use base::{Base, bumper_bit};
pub use base::{Button, KobukiStats, Side, Sound};
pub(crate) use drive::WheelStep;

use apprentice_protocol::kobuki::{MAX_SPEED_M_S, MAX_TURN_RAD_S, Version};
use std::time::Duration;

/// How the simulated base behaves. [`Default`] follows the protocol reference and the Kobuki
/// datasheet figures.
#[derive(Clone, Debug, PartialEq)]
pub struct KobukiConfig {
    /// Wheel speed limit, m/s (0.7).
    pub max_wheel_speed: f64,
    /// Turn rate limit, rad/s (π, 180°/s).
    pub max_turn_rate: f64,
    /// Wheel acceleration limit, m/s² (1.0).
    pub max_wheel_accel: f64,
    /// From receiving a Base Control to the wheels starting to follow it (200 ms, as reported).
    pub dead_time: Duration,
    /// The firmware stops the wheels this long after the last Base Control (1 s).
    pub command_timeout: Duration,
    /// Radius of the round body, metres (0.177: the Kobuki is 354 mm across). Collisions with
    /// obstacle cells use this disc; reduce it for grids whose cells are much smaller than the
    /// robot.
    pub body_radius: f64,
    /// A bumper is pressed while the body is within this distance of an obstacle (5 mm).
    pub contact_margin: f64,
    /// Whether the arena's edges are walls (false: the robot may leave the arena).
    pub walls: bool,
    /// Encoder values at power-on (left, right). Set near 65535 to exercise the wrap.
    pub encoder_start: (u16, u16),
    /// Battery voltage at start (16.5 V; full is ~16.7 V).
    pub battery_start_v: f64,
    /// Drain with the robot standing, volts per hour.
    pub battery_drain_v_per_hour: f64,
    /// Extra drain per kilometre driven, volts.
    pub battery_drain_v_per_km: f64,
    /// Gyro heading drift, degrees per minute (0: the firmware's integrated angle is exact).
    pub gyro_drift_deg_per_min: f64,
    /// Noise of the raw gyro samples, 1σ in digits (0.00875 °/s each).
    pub raw_gyro_noise: f64,
    /// How long a button press holds its bit (100 ms, five frames).
    pub button_press: Duration,
    /// Reported on Request Extra.
    pub hardware_version: Version,
    /// Reported on Request Extra.
    pub firmware_version: Version,
    /// Reported on Request Extra; `None` draws one from the seed.
    pub udid: Option<[u32; 3]>,
}

impl Default for KobukiConfig {
    fn default() -> Self {
        KobukiConfig {
            max_wheel_speed: MAX_SPEED_M_S,
            max_turn_rate: MAX_TURN_RAD_S,
            max_wheel_accel: 1.0,
            dead_time: Duration::from_millis(200),
            command_timeout: Duration::from_secs(1),
            body_radius: 0.177,
            contact_margin: 0.005,
            walls: false,
            encoder_start: (0, 0),
            battery_start_v: 16.5,
            battery_drain_v_per_hour: 0.3,
            battery_drain_v_per_km: 0.5,
            gyro_drift_deg_per_min: 0.0,
            raw_gyro_noise: 2.0,
            button_press: Duration::from_millis(100),
            hardware_version: Version::new(1, 0, 4),
            firmware_version: Version::new(1, 2, 0),
            udid: None,
        }
    }
}

impl KobukiConfig {
    /// Checks every value; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("max_wheel_speed", self.max_wheel_speed),
            ("max_turn_rate", self.max_turn_rate),
            ("max_wheel_accel", self.max_wheel_accel),
            ("body_radius", self.body_radius),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("kobuki.{name} must be a positive number, got {v}"));
            }
        }
        let non_negative = [
            ("contact_margin", self.contact_margin),
            ("battery_drain_v_per_hour", self.battery_drain_v_per_hour),
            ("battery_drain_v_per_km", self.battery_drain_v_per_km),
            ("raw_gyro_noise", self.raw_gyro_noise),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("kobuki.{name} must be zero or positive, got {v}"));
            }
        }
        if !(self.battery_start_v.is_finite() && (0.0..=25.5).contains(&self.battery_start_v)) {
            return Err(format!(
                "kobuki.battery_start_v must be within 0–25.5 V, got {}",
                self.battery_start_v
            ));
        }
        if !self.gyro_drift_deg_per_min.is_finite() {
            return Err("kobuki.gyro_drift_deg_per_min must be finite".into());
        }
        if self.command_timeout.is_zero() {
            return Err("kobuki.command_timeout must be longer than zero".into());
        }
        Ok(())
    }
}
