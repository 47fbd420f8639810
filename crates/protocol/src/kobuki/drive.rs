//! Velocity ↔ Base Control conversion and the base's geometry.

use super::command::BaseControl;

/// Distance between the wheels (m).
pub const WHEELBASE_M: f64 = 0.230;
/// Wheel radius (m).
pub const WHEEL_RADIUS_M: f64 = 0.035;
/// Encoder ticks per wheel revolution.
pub const TICKS_PER_REV: f64 = 2578.33;
/// Wheel rotation per encoder tick (rad).
pub const RAD_PER_TICK: f64 = 0.002_436_916_871_363_93;
/// Wheel travel per encoder tick (m).
pub const M_PER_TICK: f64 = 0.000085292090497737;
/// The base's top speed (m/s).
pub const MAX_SPEED_M_S: f64 = 0.7;
/// The base's top turn rate (rad/s): 180°/s.
pub const MAX_TURN_RAD_S: f64 = core::f64::consts::PI;

/// Half the wheelbase in mm, the lever of the outer wheel around the centre.
const HALF_BASE_MM: f64 = 1000.0 * WHEELBASE_M / 2.0;
/// Below this a velocity component counts as zero (the official driver's threshold).
const EPSILON: f64 = 1e-4;

fn saturate(v: f64) -> i16 {
    // `as` saturates on overflow; round to nearest instead of truncating toward zero.
    v.round() as i16
}

impl BaseControl {
    /// The Base Control command for a body velocity: `v` forward (m/s), `omega`
    /// counter-clockwise (rad/s), computed as the official driver does, with two fixes: values are
    /// rounded and saturated to 16 bits (the driver truncates and wraps), and an arc whose radius
    /// rounds to the reserved value 1 mm is sent as the turn in place it would be read as.
    /// A non-finite input gives [`BaseControl::STOP`].
    pub fn from_twist(v: f64, omega: f64) -> BaseControl {
        if !v.is_finite() || !omega.is_finite() {
            return BaseControl::STOP;
        }
        if omega.abs() < EPSILON {
            return BaseControl {
                speed: saturate(1000.0 * v),
                radius: 0,
            };
        }
        let radius = 1000.0 * v / omega;
        // An arc whose radius rounds to 1 mm would be read by the firmware as "turn in place"
        // with a different speed meaning, so it is sent as one.
        if v.abs() < EPSILON || radius.abs() <= 1.0 || radius.round() == 1.0 {
            return BaseControl {
                speed: saturate(HALF_BASE_MM * omega),
                radius: 1,
            };
        }
        let outer = if radius > 0.0 {
            radius + HALF_BASE_MM
        } else {
            radius - HALF_BASE_MM
        };
        BaseControl {
            speed: saturate(outer * omega),
            radius: saturate(radius),
        }
    }

    /// The body velocity `(v m/s, ω rad/s)` this command asks for, as the firmware interprets it
    /// (what the simulated base drives).
    pub fn to_twist(&self) -> (f64, f64) {
        let speed = f64::from(self.speed);
        match self.radius {
            0 => (speed / 1000.0, 0.0),
            1 => (0.0, speed / HALF_BASE_MM),
            r => {
                let r = f64::from(r);
                let outer = if r > 0.0 {
                    r + HALF_BASE_MM
                } else {
                    r - HALF_BASE_MM
                };
                let omega = speed / outer;
                (omega * r / 1000.0, omega)
            }
        }
    }

    /// The wheel speeds `(left, right)` in m/s this command asks for.
    pub fn wheel_speeds(&self) -> (f64, f64) {
        let (v, omega) = self.to_twist();
        let half = WHEELBASE_M / 2.0;
        (v - omega * half, v + omega * half)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn driver_cases() {
        assert_eq!(
            BaseControl::from_twist(0.2, 0.0),
            BaseControl {
                speed: 200,
                radius: 0
            }
        );
        assert_eq!(
            BaseControl::from_twist(0.0, 1.0),
            BaseControl {
                speed: 115,
                radius: 1
            }
        );
        assert_eq!(
            BaseControl::from_twist(0.0, -1.0),
            BaseControl {
                speed: -115,
                radius: 1
            }
        );
        // R = 1000·0.1/0.5 = 200 mm; outer = 315 mm; speed = 157.5 → 158
        assert_eq!(
            BaseControl::from_twist(0.1, 0.5),
            BaseControl {
                speed: 158,
                radius: 200
            }
        );
        // R = -200 mm; outer = -315 mm; speed = -315·-0.5 = 157.5
        assert_eq!(
            BaseControl::from_twist(0.1, -0.5),
            BaseControl {
                speed: 158,
                radius: -200
            }
        );
        // |R| <= 1 mm: rotation
        assert_eq!(
            BaseControl::from_twist(0.0005, 1.0),
            BaseControl {
                speed: 115,
                radius: 1
            }
        );
        assert_eq!(BaseControl::from_twist(f64::NAN, 1.0), BaseControl::STOP);
        assert_eq!(
            BaseControl::from_twist(100.0, 0.0),
            BaseControl {
                speed: i16::MAX,
                radius: 0
            }
        );
    }

    #[test]
    fn inverse() {
        let (v, w) = BaseControl {
            speed: 158,
            radius: 200,
        }
        .to_twist();
        assert!(
            (v - 0.1003).abs() < 1e-3 && (w - 0.5016).abs() < 1e-3,
            "{v} {w}"
        );
        assert_eq!(
            BaseControl {
                speed: 115,
                radius: 1
            }
            .to_twist(),
            (0.0, 1.0)
        );
        let (l, r) = BaseControl {
            speed: 115,
            radius: 1,
        }
        .wheel_speeds();
        assert!((l + 0.115).abs() < 1e-12 && (r - 0.115).abs() < 1e-12);
        let (l, r) = BaseControl {
            speed: 158,
            radius: 200,
        }
        .wheel_speeds();
        assert!(
            (r - 0.158).abs() < 1e-9 && l < r,
            "outer wheel is the right one: {l} {r}"
        );
        let (l, r) = BaseControl {
            speed: 158,
            radius: -200,
        }
        .wheel_speeds();
        assert!(
            (l - 0.158).abs() < 1e-9 && r < l,
            "outer wheel is the left one: {l} {r}"
        );
    }
}
