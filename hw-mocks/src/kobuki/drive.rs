//! The base's motor controller as the host sees it: Base Control commands take effect after a
//! dead time, wheel speeds follow their targets under speed and acceleration limits, and the
//! firmware stops the wheels when Base Control commands stop coming.

use super::KobukiConfig;
use apprentice_protocol::kobuki::{BaseControl, WHEELBASE_M};
use std::collections::VecDeque;
use std::time::Duration;

/// Commands waiting out the dead time. At 50 Hz and 200 ms that is ten; a host flooding commands
/// has its newest ones coalesced into the last slot.
const PENDING: usize = 64;

/// Wheel speeds (m/s) at the start and end of one integration step: the speed ramps linearly in
/// between.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct WheelStep {
    pub left: (f64, f64),
    pub right: (f64, f64),
}

#[derive(Clone, Debug)]
pub(crate) struct Drive {
    max_wheel: f64,
    max_turn: f64,
    accel: f64,
    dead_time: Duration,
    timeout: Duration,
    pending: VecDeque<(Duration, BaseControl)>,
    active: BaseControl,
    last_received: Option<Duration>,
    wheels: (f64, f64),
    /// Commands merged because the queue was full.
    pub(crate) coalesced: u64,
    /// Times the firmware timeout stopped the wheels.
    pub(crate) timeouts: u64,
    timed_out: bool,
}

impl Drive {
    pub(crate) fn new(cfg: &KobukiConfig) -> Self {
        Drive {
            max_wheel: cfg.max_wheel_speed,
            max_turn: cfg.max_turn_rate,
            accel: cfg.max_wheel_accel,
            dead_time: cfg.dead_time,
            timeout: cfg.command_timeout,
            pending: VecDeque::with_capacity(PENDING),
            active: BaseControl::STOP,
            last_received: None,
            wheels: (0.0, 0.0),
            coalesced: 0,
            timeouts: 0,
            timed_out: true,
        }
    }

    /// A Base Control command received at `now`.
    pub(crate) fn receive(&mut self, now: Duration, command: BaseControl) {
        self.last_received = Some(now);
        let effective = now + self.dead_time;
        if self.pending.len() == PENDING {
            if let Some(last) = self.pending.back_mut() {
                *last = (effective, command);
            }
            self.coalesced += 1;
        } else {
            self.pending.push_back((effective, command));
        }
    }

    /// The current wheel speeds (m/s).
    pub(crate) fn wheels(&self) -> (f64, f64) {
        self.wheels
    }

    /// The command in effect (after the dead time).
    pub(crate) fn active(&self) -> BaseControl {
        self.active
    }

    /// The wheels are blocked: they stop at once.
    pub(crate) fn halt(&mut self) {
        self.wheels = (0.0, 0.0);
    }

    /// Target wheel speeds at `now`: the command in effect, limited, or zero when the firmware
    /// timed out.
    fn targets(&mut self, now: Duration) -> (f64, f64) {
        while let Some(&(at, command)) = self.pending.front() {
            if at > now {
                break;
            }
            self.active = command;
            self.pending.pop_front();
        }
        let timed_out = self.last_received.is_none_or(|t| now >= t + self.timeout);
        if timed_out && !self.timed_out && self.active != BaseControl::STOP {
            self.timeouts += 1;
        }
        self.timed_out = timed_out;
        if timed_out {
            return (0.0, 0.0);
        }
        let (mut l, mut r) = self.active.wheel_speeds();
        let fastest = l.abs().max(r.abs());
        if fastest > self.max_wheel {
            let k = self.max_wheel / fastest;
            l *= k;
            r *= k;
        }
        let turn = ((r - l) / WHEELBASE_M).abs();
        if turn > self.max_turn {
            // Keep the mean speed, shrink the difference.
            let mean = (l + r) / 2.0;
            let half = (r - l) / 2.0 * self.max_turn / turn;
            l = mean - half;
            r = mean + half;
        }
        (l, r)
    }

    /// Advances the wheels over `[now, now + dt]` toward their targets.
    pub(crate) fn step(&mut self, now: Duration, dt: Duration) -> WheelStep {
        let (tl, tr) = self.targets(now);
        let max_dv = self.accel * dt.as_secs_f64();
        let ramp = |v: f64, target: f64| v + (target - v).clamp(-max_dv, max_dv);
        let (l0, r0) = self.wheels;
        let (l1, r1) = (ramp(l0, tl), ramp(r0, tr));
        self.wheels = (l1, r1);
        WheelStep {
            left: (l0, l1),
            right: (r0, r1),
        }
    }

    /// Forgets queued commands and stops (power cycle).
    pub(crate) fn reset(&mut self) {
        self.pending.clear();
        self.active = BaseControl::STOP;
        self.last_received = None;
        self.wheels = (0.0, 0.0);
        self.timed_out = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TICK: Duration = Duration::from_millis(20);

    fn run(drive: &mut Drive, from: u32, to: u32) -> Vec<(f64, f64)> {
        (from..to)
            .map(|k| {
                drive.step(TICK * k, TICK);
                drive.wheels()
            })
            .collect()
    }

    #[test]
    fn dead_time_ramp_and_timeout() {
        let cfg = KobukiConfig::default();
        let mut d = Drive::new(&cfg);
        d.receive(
            Duration::ZERO,
            BaseControl {
                speed: 200,
                radius: 0,
            },
        );
        // Nothing moves during the 200 ms dead time (ten ticks).
        let w = run(&mut d, 0, 10);
        assert!(w.iter().all(|&(l, r)| l == 0.0 && r == 0.0), "{w:?}");
        // Then the wheels ramp at the acceleration limit and hold the speed.
        let w = run(&mut d, 10, 30);
        let step = cfg.max_wheel_accel * TICK.as_secs_f64();
        assert!((w[0].0 - step).abs() < 1e-12);
        assert!((w[19].0 - 0.2).abs() < 1e-12 && (w[19].1 - 0.2).abs() < 1e-12);
        // No command for a second: the firmware stops the wheels.
        let w = run(&mut d, 30, 80);
        assert!((w[10].0 - 0.2).abs() < 1e-12, "still driving 0.8 s after");
        assert_eq!(*w.last().unwrap(), (0.0, 0.0));
        assert_eq!(d.timeouts, 1);
    }

    #[test]
    fn limits_keep_the_arc() {
        let cfg = KobukiConfig::default();
        let mut d = Drive::new(&cfg);
        let hold = |d: &mut Drive, command: BaseControl, from: u32, to: u32| {
            (from..to)
                .map(|k| {
                    d.receive(TICK * k, command);
                    d.step(TICK * k, TICK);
                    d.wheels()
                })
                .collect::<Vec<_>>()
        };
        let w = hold(
            &mut d,
            BaseControl {
                speed: 2000,
                radius: 0,
            },
            0,
            200,
        );
        assert!((w[150].0 - cfg.max_wheel_speed).abs() < 1e-12);
        // A fast spin is limited to the turn rate, about the centre.
        let w = hold(
            &mut d,
            BaseControl {
                speed: 1000,
                radius: 1,
            },
            200,
            400,
        );
        let (l, r) = w[190];
        assert!(
            (((r - l) / WHEELBASE_M) - cfg.max_turn_rate).abs() < 1e-9,
            "{l} {r}"
        );
        assert!((l + r).abs() < 1e-9);
    }
}
