//! Runs a scenario on the caller's thread, holding the world at each step's tick while the step
//! acts (see `sim::gate`).

use super::{Condition, Line, Operator, Scenario, ScenarioError, ScenarioReport, Step};
use crate::geometry::{Pose, wrap_angle};
use crate::sim::{SimError, SimHandle, TruthReader};
use crate::truth::Truth;
use std::sync::atomic::Ordering;
use std::time::Duration;

struct Runner<'a> {
    handle: &'a SimHandle,
    truth: &'a TruthReader,
    operator: &'a mut dyn Operator,
    /// The time the world is held at.
    t: Duration,
    line: usize,
}

impl Runner<'_> {
    fn fail(&self, message: impl Into<String>) -> ScenarioError {
        ScenarioError {
            line: self.line,
            message: message.into(),
        }
    }

    fn sim(&self, r: Result<(), SimError>) -> Result<(), ScenarioError> {
        r.map_err(|e| self.fail(e.to_string()))
    }

    /// Holds the world at the first tick at or after `t`.
    fn hold(&mut self, t: Duration) -> Result<(), ScenarioError> {
        match self.handle.shared().gate.hold_at(t) {
            Some(at) => {
                self.t = at;
                Ok(())
            }
            None => Err(self.fail("the simulation stopped")),
        }
    }

    /// The world as it stands at the held tick (actions sent meanwhile apply first).
    fn truth(&mut self) -> Result<Truth, ScenarioError> {
        if self.handle.shared().pending_actions.load(Ordering::Acquire) > 0 {
            // Let the world apply them: one tick on.
            self.hold(self.t + crate::sim::TICK)?;
        }
        Ok(self.truth.snapshot())
    }

    fn check(&mut self, c: &Condition, sounds_at_start: u64) -> Result<bool, ScenarioError> {
        let truth = self.truth()?;
        Ok(match c {
            Condition::Cell(cell) => truth.cell == Some(*cell),
            Condition::Near { x, y, radius } => truth.pose.distance_to(*x, *y) <= *radius,
            Condition::Stopped => truth.velocity.0.abs() < 1e-3 && truth.velocity.1.abs() < 1.7e-3,
            Condition::Bumper => truth.bumper != 0,
            Condition::Sound => truth.sounds > sounds_at_start,
            Condition::Host(text) => self
                .operator
                .condition(text)
                .map_err(|e| self.fail(format!("condition '{text}': {e}")))?,
        })
    }

    fn teleop(&mut self, v: f64, omega: f64) -> Result<(), ScenarioError> {
        self.operator
            .teleop(v, omega)
            .map_err(|e| self.fail(format!("teleop: {e}")))
    }

    fn step(&mut self, sc: &Scenario, step: &Step) -> Result<(), ScenarioError> {
        let h = self.handle;
        match step {
            Step::At(t) => {
                if *t > self.t {
                    self.hold(*t)?;
                }
            }
            Step::Wait(d) => self.hold(self.t + *d)?,
            Step::Press(b) => self.sim(h.press(*b))?,
            Step::Switch { channel, on } => self.sim(h.set_input(*channel, *on))?,
            Step::Cliff { side, on } => self.sim(h.set_cliff(*side, *on))?,
            Step::WheelDrop { side, on } => self.sim(h.set_wheel_drop(*side, *on))?,
            Step::Obstacle { cell, on } => self.sim(h.set_obstacle(*cell, *on))?,
            Step::Place(p) => self.sim(h.place(*p))?,
            Step::Fault { device, fault } => self.sim(h.fault(*device, *fault))?,
            Step::Landmark { id, visible } => self.sim(h.set_landmark_visible(*id, *visible))?,
            Step::Teleop { v, omega, duration } => {
                let end = self.t + *duration;
                while self.t < end {
                    self.teleop(*v, *omega)?;
                    self.hold((self.t + sc.teleop_period).min(end))?;
                }
                self.teleop(0.0, 0.0)?;
            }
            Step::DriveTo {
                x,
                y,
                speed,
                tolerance,
                timeout,
            } => {
                let give_up = self.t + *timeout;
                loop {
                    let truth = self.truth()?;
                    if truth.pose.distance_to(*x, *y) <= *tolerance {
                        break;
                    }
                    if self.t >= give_up {
                        self.teleop(0.0, 0.0)?;
                        return Err(self.fail(format!(
                            "drive-to {x} {y}: not there after {:.1} s (at {:.2}, {:.2})",
                            timeout.as_secs_f64(),
                            truth.pose.x,
                            truth.pose.y
                        )));
                    }
                    let (v, w) = steer(truth.pose, *x, *y, *speed);
                    self.teleop(v, w)?;
                    self.hold(self.t + sc.teleop_period)?;
                }
                self.teleop(0.0, 0.0)?;
            }
            Step::WaitUntil { condition, timeout } => {
                let sounds = self.truth.snapshot().sounds;
                let give_up = self.t + *timeout;
                while !self.check(condition, sounds)? {
                    if self.t >= give_up {
                        return Err(self.fail(format!(
                            "wait-until {condition}: still false after {:.1} s",
                            timeout.as_secs_f64()
                        )));
                    }
                    self.hold(self.t + sc.poll_period)?;
                }
            }
            Step::Expect(condition) => {
                let sounds = self.truth.snapshot().sounds;
                if !self.check(condition, sounds)? {
                    let truth = self.truth.snapshot();
                    return Err(self.fail(format!(
                        "expect {condition}: false at {:.2} s (robot at {:.2}, {:.2}, cell {})",
                        self.t.as_secs_f64(),
                        truth.pose.x,
                        truth.pose.y,
                        truth.cell.map_or("none".to_string(), |c| c.to_string())
                    )));
                }
            }
            Step::Control(command) => self
                .operator
                .control(command)
                .map_err(|e| self.fail(format!("ctl {command}: {e}")))?,
        }
        Ok(())
    }
}

/// A person steering by teleop toward `(x, y)`: turn on the spot when far off heading, else
/// drive with a heading correction, slowing down near the point.
pub(crate) fn steer(pose: Pose, x: f64, y: f64, speed: f64) -> (f64, f64) {
    let dist = pose.distance_to(x, y);
    let error = wrap_angle((y - pose.y).atan2(x - pose.x) - pose.theta);
    let turn = (1.5 * error).clamp(-1.0, 1.0);
    if error.abs() > 0.5 {
        return (0.0, turn);
    }
    let v = speed.min(0.8 * dist + 0.02) * error.cos();
    (v, turn)
}

pub(crate) fn run(
    sc: &Scenario,
    handle: &SimHandle,
    truth: &TruthReader,
    operator: &mut dyn Operator,
) -> Result<ScenarioReport, ScenarioError> {
    let mut r = Runner {
        handle,
        truth,
        operator,
        t: Duration::ZERO,
        line: 0,
    };
    let now = truth.snapshot().t;
    r.hold(now)?;
    let started = r.t;
    let mut log = Vec::new();
    let result = (|| {
        for Line { line, text, step } in &sc.steps {
            r.line = *line;
            log.push((r.t, *line, text.clone()));
            r.sim(handle.note(*line, text.clone()))?;
            r.step(sc, step)?;
        }
        Ok(())
    })();
    let finished = r.t;
    // The world stays held at `finished`: see `Simulation::run_scenario`.
    result.map(|()| ScenarioReport {
        started,
        finished,
        log,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steering_turns_first_then_drives() {
        let (v, w) = steer(Pose::new(0.0, 0.0, 0.0), 0.0, 1.0, 0.2);
        assert_eq!(v, 0.0);
        assert!(w > 0.0);
        let (v, w) = steer(Pose::new(0.0, 0.0, 0.1), 2.0, 0.0, 0.2);
        assert!((v - 0.2 * 0.1f64.cos()).abs() < 1e-12);
        assert!(w < 0.0);
        let (v, _) = steer(Pose::new(0.0, 0.0, 0.0), 0.05, 0.0, 0.2);
        assert!(v < 0.07);
    }
}
