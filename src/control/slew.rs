//! Small numeric helpers shared by the executor and the teleop relay: rate limiting and angles.

use std::f64::consts::PI;
use std::time::Duration;

/// The longest step the rate limiters accept as one period. A late frame (a scheduling hiccup, a
/// stalled stream) must not license a large jump in the command: after a gap the output changes
/// as if only this much time had passed.
pub const MAX_STEP: Duration = Duration::from_millis(100);

/// Seconds between `last` and `now`, clamped to `[0, MAX_STEP]`; 0 on the first call and if the
/// clock went backwards.
pub fn step_seconds(last: Option<Duration>, now: Duration) -> f64 {
    match last {
        Some(last) => now.saturating_sub(last).min(MAX_STEP).as_secs_f64(),
        None => 0.0,
    }
}

/// Moves `current` toward `target` by at most `max_rate · dt`.
pub fn slew(current: f64, target: f64, max_rate: f64, dt: f64) -> f64 {
    let step = max_rate * dt;
    current + (target - current).clamp(-step, step)
}

/// Wraps an angle into `(−π, π]`.
pub fn wrap_angle(a: f64) -> f64 {
    let mut w = a.rem_euclid(2.0 * PI);
    if w > PI {
        w -= 2.0 * PI;
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slew_limits_both_directions() {
        assert_eq!(slew(0.0, 1.0, 2.0, 0.1), 0.2);
        assert_eq!(slew(0.0, -1.0, 2.0, 0.1), -0.2);
        assert_eq!(slew(0.95, 1.0, 2.0, 0.1), 1.0);
        assert_eq!(slew(0.5, 0.0, 2.0, 0.0), 0.5);
    }

    #[test]
    fn step_is_clamped() {
        let s = Duration::from_secs(1);
        assert_eq!(step_seconds(None, s), 0.0);
        assert_eq!(step_seconds(Some(s), s + Duration::from_millis(20)), 0.02);
        assert_eq!(step_seconds(Some(s), s + Duration::from_secs(5)), 0.1);
        assert_eq!(step_seconds(Some(s), Duration::ZERO), 0.0);
    }

    #[test]
    fn wrap_angle_range() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-12);
        assert!((wrap_angle(2.0 * PI + 0.25) - 0.25).abs() < 1e-12);
    }
}
