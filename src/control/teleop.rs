//! The teleop relay: operator velocity commands passed to the base with a deadman and
//! acceleration limits. Pure, time is an input.
//!
//! The operator's program sends `(v, ω)` repeatedly (the `apprentice teleop` client at 10–20 Hz).
//! If no command arrives for the deadman timeout, the relay ramps the base to a stop with the
//! deadman deceleration — a crashed client, a lost link or a released key all end the same way.

use std::fmt;
use std::time::Duration;

use super::Velocity;
use super::slew::{Step, slew};

/// Limits (from the `[teaching]` section of the configuration).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// Without a command for this long, ramp to a stop.
    pub deadman_timeout: Duration,
    /// m/s; commands are clamped to ±this.
    pub max_speed: f64,
    /// rad/s; commands are clamped to ±this.
    pub max_turn_rate: f64,
    /// m/s² for following commands.
    pub max_accel: f64,
    /// rad/s² for following commands.
    pub max_angular_accel: f64,
    /// m/s² when the deadman stops the base.
    pub deadman_decel: f64,
    /// rad/s² when the deadman stops the base.
    pub deadman_angular_decel: f64,
}

impl Default for Params {
    /// The defaults of the configuration file.
    fn default() -> Self {
        Self {
            deadman_timeout: Duration::from_millis(500),
            max_speed: 0.3,
            max_turn_rate: 1.5,
            max_accel: 0.5,
            max_angular_accel: 3.0,
            deadman_decel: 1.0,
            deadman_angular_decel: 6.0,
        }
    }
}

/// A refused operator command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TeleopError {
    /// v or ω is NaN or infinite. The command is ignored (and does not feed the deadman).
    NonFinite,
}

impl fmt::Display for TeleopError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TeleopError::NonFinite => f.write_str("velocity command is not a finite number"),
        }
    }
}

impl std::error::Error for TeleopError {}

/// The result of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output {
    pub cmd: Velocity,
    /// No fresh command: ramping down (or stopped) by the deadman.
    pub deadman: bool,
}

/// The relay. See the module documentation.
#[derive(Debug, Clone, Copy)]
pub struct TeleopRelay {
    p: Params,
    request: Velocity,
    received: Option<Duration>,
    out: Velocity,
    last: Option<Duration>,
}

impl TeleopRelay {
    pub fn new(params: Params) -> Self {
        Self {
            p: params,
            request: Velocity::ZERO,
            received: None,
            out: Velocity::ZERO,
            last: None,
        }
    }

    pub fn params(&self) -> &Params {
        &self.p
    }

    /// An operator command received at `now`. Clamped to the speed limits; returns the command
    /// as it will be followed.
    pub fn command(&mut self, v: f64, omega: f64, now: Duration) -> Result<Velocity, TeleopError> {
        if !v.is_finite() || !omega.is_finite() {
            return Err(TeleopError::NonFinite);
        }
        self.request = Velocity {
            v: v.clamp(-self.p.max_speed, self.p.max_speed),
            omega: omega.clamp(-self.p.max_turn_rate, self.p.max_turn_rate),
        };
        self.received = Some(now);
        Ok(self.request)
    }

    /// Forget the last command: nothing moves until a new one arrives (call when teleop starts
    /// being relayed, so a command sent before then is not obeyed).
    pub fn reset(&mut self) {
        self.request = Velocity::ZERO;
        self.received = None;
    }

    /// Zero at once and forget the last command (a halt).
    pub fn halt(&mut self) {
        self.reset();
        self.out = Velocity::ZERO;
    }

    /// One control period: the command to send for this frame.
    pub fn step(&mut self, now: Duration) -> Output {
        let dt = Step::between(self.last, now);
        self.last = Some(now);
        let fresh = self
            .received
            .is_some_and(|t| now.saturating_sub(t) <= self.p.deadman_timeout);
        let (want, a, alpha) = if fresh {
            (self.request, self.p.max_accel, self.p.max_angular_accel)
        } else {
            (
                Velocity::ZERO,
                self.p.deadman_decel,
                self.p.deadman_angular_decel,
            )
        };
        self.out = Velocity {
            v: slew(self.out.v, want.v, a, dt),
            omega: slew(self.out.omega, want.omega, alpha, dt),
        };
        Output {
            cmd: self.out,
            deadman: !fresh,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(v: u64) -> Duration {
        Duration::from_millis(v)
    }

    #[test]
    fn follows_with_acceleration_limit_then_deadman_ramps_down() {
        let mut r = TeleopRelay::new(Params::default());
        r.step(ms(0));
        r.command(0.2, 0.0, ms(0)).unwrap();
        let mut t = 0;
        let mut prev = 0.0;
        // 0.2 m/s at 0.5 m/s² takes 0.4 s: 20 frames.
        for _ in 0..20 {
            t += 20;
            r.command(0.2, 0.0, ms(t)).unwrap();
            let o = r.step(ms(t));
            assert!(o.cmd.v - prev <= 0.5 * 0.02 + 1e-12);
            assert!(!o.deadman);
            prev = o.cmd.v;
        }
        assert!((prev - 0.2).abs() < 1e-9);
        // Silence: followed for 0.5 s, then ramped down at 1 m/s² (0.2 s).
        let last_cmd = t;
        let mut stopped_at = None;
        for _ in 0..60 {
            t += 20;
            let o = r.step(ms(t));
            if t - last_cmd <= 500 {
                assert_eq!(o.cmd.v, 0.2, "held until the deadman at {t}");
            } else {
                assert!(o.deadman);
                if o.cmd.v == 0.0 && stopped_at.is_none() {
                    stopped_at = Some(t);
                }
            }
        }
        let stopped = stopped_at.unwrap() - last_cmd;
        assert!(
            (700..=720).contains(&stopped),
            "stopped {stopped} ms after the last command"
        );
    }

    #[test]
    fn clamps_and_refuses_nan() {
        let mut r = TeleopRelay::new(Params::default());
        assert_eq!(
            r.command(5.0, -9.0, ms(0)).unwrap(),
            Velocity {
                v: 0.3,
                omega: -1.5
            }
        );
        assert_eq!(r.command(f64::NAN, 0.0, ms(0)), Err(TeleopError::NonFinite));
        assert_eq!(
            r.command(0.0, f64::INFINITY, ms(0)),
            Err(TeleopError::NonFinite)
        );
    }

    #[test]
    fn nothing_moves_before_a_command_or_after_reset() {
        let mut r = TeleopRelay::new(Params::default());
        assert_eq!(r.step(ms(0)).cmd, Velocity::ZERO);
        assert!(r.step(ms(20)).deadman);
        r.command(0.3, 1.0, ms(20)).unwrap();
        r.reset();
        assert_eq!(r.step(ms(40)).cmd, Velocity::ZERO);
        r.command(0.3, 1.0, ms(40)).unwrap();
        assert!(r.step(ms(60)).cmd.v > 0.0);
        r.halt();
        assert_eq!(r.step(ms(60)).cmd, Velocity::ZERO);
    }

    #[test]
    fn a_late_frame_does_not_license_a_jump() {
        let mut r = TeleopRelay::new(Params::default());
        r.step(ms(0));
        r.command(0.3, 0.0, ms(1000)).unwrap();
        // 1 s gap, but the limiter treats it as at most 100 ms: 0.05 m/s.
        assert!((r.step(ms(1000)).cmd.v - 0.05).abs() < 1e-12);
    }
}
