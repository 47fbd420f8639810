//! Small numeric helpers shared by the executor and the teleop relay: rate limiting and angles.

use std::f64::consts::PI;
use std::time::Duration;

/// The longest step the rate limiters accept as one period *for speeding up*. A late frame (a
/// scheduling hiccup, a stalled stream) must not license a large jump in the command: after a gap
/// the output grows as if only this much time had passed. Slowing down uses the real elapsed
/// time: a late frame may brake as much as the time that passed allows.
pub const MAX_STEP: Duration = Duration::from_millis(100);

/// The time since the last step, as the rate limiters use it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// Seconds available for speeding up: the elapsed time, at most [`MAX_STEP`].
    pub accel: f64,
    /// Seconds available for slowing down: the elapsed time.
    pub brake: f64,
}

impl Step {
    pub const ZERO: Step = Step {
        accel: 0.0,
        brake: 0.0,
    };

    /// Between the last step (`None` on the first) and `now`; zero if the clock went backwards.
    pub fn between(last: Option<Duration>, now: Duration) -> Step {
        match last {
            Some(last) => {
                let real = now.saturating_sub(last);
                Step {
                    accel: real.min(MAX_STEP).as_secs_f64(),
                    brake: real.as_secs_f64(),
                }
            }
            None => Step::ZERO,
        }
    }
}

/// Moves `current` toward `target` at no more than `rate` per second: reducing the magnitude
/// (toward zero) within `step.brake`, increasing it within `step.accel`; a sign change does
/// both, braking first.
pub fn slew(current: f64, target: f64, rate: f64, step: Step) -> f64 {
    let same_side = current * target > 0.0 || current == 0.0;
    if same_side && target.abs() >= current.abs() {
        return toward(current, target, rate * step.accel);
    }
    // Brake toward the target if it is on this side, else toward zero.
    let stop = if same_side { target } else { 0.0 };
    let braked = toward(current, stop, rate * step.brake);
    if braked != stop || stop == target || rate <= 0.0 {
        return braked;
    }
    // Through zero: the rest of the (capped) period speeds up on the other side.
    let used = (current - braked).abs() / rate;
    toward(0.0, target, rate * (step.accel - used).max(0.0))
}

fn toward(current: f64, target: f64, max_change: f64) -> f64 {
    let max_change = max_change.max(0.0);
    current + (target - current).clamp(-max_change, max_change)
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

    fn s(accel: f64, brake: f64) -> Step {
        Step { accel, brake }
    }

    #[test]
    fn slew_limits_both_directions() {
        assert_eq!(slew(0.0, 1.0, 2.0, s(0.1, 0.1)), 0.2);
        assert_eq!(slew(0.0, -1.0, 2.0, s(0.1, 0.1)), -0.2);
        assert_eq!(slew(0.95, 1.0, 2.0, s(0.1, 0.1)), 1.0);
        assert_eq!(slew(0.5, 0.0, 2.0, s(0.0, 0.0)), 0.5);
        assert_eq!(slew(0.5, 0.2, 2.0, s(0.1, 0.1)), 0.3);
        assert_eq!(slew(-0.5, -0.2, 2.0, s(0.1, 0.1)), -0.3);
    }

    #[test]
    fn braking_uses_the_real_time_speeding_up_the_capped_time() {
        // 1 s late: brakes fully, but speeds up only 0.1 s worth.
        assert_eq!(slew(0.5, 0.0, 1.0, s(0.1, 1.0)), 0.0);
        assert!((slew(0.0, 0.5, 1.0, s(0.1, 1.0)) - 0.1).abs() < 1e-12);
        // Through zero: brake 0.05 s worth (0.05), then 0.05 s of speeding up on the other side.
        assert!((slew(0.05, -1.0, 1.0, s(0.1, 0.1)) + 0.05).abs() < 1e-12);
        // A sign change that cannot finish braking stays on this side.
        assert!((slew(0.5, -1.0, 1.0, s(0.1, 0.1)) - 0.4).abs() < 1e-12);
    }

    #[test]
    fn step_between() {
        let t = Duration::from_secs(1);
        assert_eq!(Step::between(None, t), Step::ZERO);
        assert_eq!(
            Step::between(Some(t), t + Duration::from_millis(20)),
            s(0.02, 0.02)
        );
        assert_eq!(
            Step::between(Some(t), t + Duration::from_secs(5)),
            s(0.1, 5.0)
        );
        assert_eq!(Step::between(Some(t), Duration::ZERO), Step::ZERO);
    }

    #[test]
    fn wrap_angle_range() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-12);
        assert!((wrap_angle(2.0 * PI + 0.25) - 0.25).abs() < 1e-12);
    }
}
