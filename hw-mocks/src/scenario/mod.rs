//! Scenarios: what a scripted person does, step by step, in simulated time.
//!
//! A scenario is a list of steps, written in a small text format (one step per line, see
//! `hw-mocks/README.md` and [`Scenario::parse`]) or built in Rust ([`Scenario::new`] and its
//! methods). Steps act through the simulated base (buttons, inputs, sensors, obstacles, faults,
//! carrying the robot) and through an [`Operator`] the host implements (teleop velocities,
//! control commands, and conditions such as "the daemon is in mode Ready"). hw-mocks knows
//! nothing of the daemon: the host answers its own conditions.

mod parse;
mod run;

pub(crate) use run::run;

use crate::fault::{DeviceId, Fault};
use crate::geometry::{Cell, Pose};
use crate::kobuki::{Button, Side};
use core::fmt;
use std::time::Duration;

/// The person and the daemon's control channels, as the host provides them.
///
/// The world is paused while these are called, so they must not wait for the daemon: send and
/// return, and answer conditions from the latest status received.
pub trait Operator {
    /// The person's teleop velocity now (m/s, rad/s). Called every teleop period while a
    /// `teleop` or `drive-to` step runs, and with (0, 0) when it ends. `Err` fails the scenario.
    fn teleop(&mut self, v: f64, omega: f64) -> Result<(), String>;

    /// A control command (the words after `ctl`: `teach`, `stop`, `auto`, `halt`, `reset`,
    /// `block 3,4` …). `Err` fails the scenario with the reason.
    fn control(&mut self, command: &str) -> Result<(), String>;

    /// Whether a host condition holds (`mode Ready`, `goal-reached` …). `Err` for a condition
    /// the host does not know: the scenario fails naming it.
    fn condition(&mut self, condition: &str) -> Result<bool, String>;
}

/// An operator for scenarios that only act on the simulated base: every teleop, control
/// command and host condition fails with a message saying so.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoOperator;

impl Operator for NoOperator {
    fn teleop(&mut self, _v: f64, _omega: f64) -> Result<(), String> {
        Err("no operator: teleop needs a host".into())
    }

    fn control(&mut self, command: &str) -> Result<(), String> {
        Err(format!(
            "no operator: cannot send control command '{command}'"
        ))
    }

    fn condition(&mut self, condition: &str) -> Result<bool, String> {
        Err(format!(
            "no operator: cannot answer condition '{condition}'"
        ))
    }
}

/// Something to wait for or check.
#[derive(Clone, Debug, PartialEq)]
pub enum Condition {
    /// The robot stands in this cell (ground truth).
    Cell(Cell),
    /// The robot is within `radius` of `(x, y)`.
    Near {
        /// x, metres.
        x: f64,
        /// y, metres.
        y: f64,
        /// Radius, metres.
        radius: f64,
    },
    /// The robot does not move (speed and turn rate below 1 mm/s and 0.1°/s over the last tick).
    Stopped,
    /// A bumper is pressed.
    Bumper,
    /// The base played a sound since the step started.
    Sound,
    /// Answered by the host ([`Operator::condition`]).
    Host(String),
}

impl fmt::Display for Condition {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Condition::Cell(c) => write!(f, "cell {} {}", c.col, c.row),
            Condition::Near { x, y, radius } => write!(f, "near {x} {y} {radius}"),
            Condition::Stopped => f.write_str("stopped"),
            Condition::Bumper => f.write_str("bumper"),
            Condition::Sound => f.write_str("sound"),
            Condition::Host(s) => f.write_str(s),
        }
    }
}

/// One step of a scenario.
#[derive(Clone, Debug, PartialEq)]
pub enum Step {
    /// Wait until this simulated time (from the start of the simulation).
    At(Duration),
    /// Wait this long.
    Wait(Duration),
    /// Press a button.
    Press(Button),
    /// Set a digital input (a mode switch).
    Switch {
        /// Channel 0–3.
        channel: u8,
        /// On or off.
        on: bool,
    },
    /// Set a cliff sensor.
    Cliff {
        /// Side.
        side: Side,
        /// On or off.
        on: bool,
    },
    /// Set a wheel-drop sensor (`Centre` = both).
    WheelDrop {
        /// Side.
        side: Side,
        /// On or off.
        on: bool,
    },
    /// Block or free a cell.
    Obstacle {
        /// Cell.
        cell: Cell,
        /// Blocked.
        on: bool,
    },
    /// Carry the robot to a pose.
    Place(Pose),
    /// Inject a fault.
    Fault {
        /// Device.
        device: DeviceId,
        /// Fault.
        fault: Fault,
    },
    /// Hide or show a landmark.
    Landmark {
        /// ID.
        id: u32,
        /// Visible.
        visible: bool,
    },
    /// Teleop at `(v, omega)` for `duration`, then (0, 0).
    Teleop {
        /// m/s.
        v: f64,
        /// rad/s.
        omega: f64,
        /// How long.
        duration: Duration,
    },
    /// Steer by teleop toward `(x, y)` using the true pose until within `tolerance`.
    DriveTo {
        /// x, metres.
        x: f64,
        /// y, metres.
        y: f64,
        /// Cruise speed, m/s.
        speed: f64,
        /// Arrival radius, metres.
        tolerance: f64,
        /// Give up (fail) after this long.
        timeout: Duration,
    },
    /// Wait until a condition holds; fail after `timeout`.
    WaitUntil {
        /// The condition.
        condition: Condition,
        /// Give up after this long.
        timeout: Duration,
    },
    /// Fail unless a condition holds now.
    Expect(Condition),
    /// Send a control command through the operator.
    Control(String),
}

/// A step with where it came from.
#[derive(Clone, Debug, PartialEq)]
pub struct Line {
    /// Line number in the source text (0 for a step built in code).
    pub line: usize,
    /// The step as written (or, built in code, as debug-formatted).
    pub text: String,
    /// The step.
    pub step: Step,
}

/// Default cruise speed of `drive-to`, m/s.
pub const DRIVE_SPEED: f64 = 0.2;
/// Default arrival radius of `drive-to`, metres.
pub const DRIVE_TOLERANCE: f64 = 0.05;
/// Default timeout of `drive-to` and `wait-until`.
pub const STEP_TIMEOUT: Duration = Duration::from_secs(120);

/// A scenario: steps and the pace of the scripted person.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// The steps in order.
    pub steps: Vec<Line>,
    /// How often a person re-sends teleop (100 ms, a joystick's 10 Hz).
    pub teleop_period: Duration,
    /// How often `wait-until` looks (every 20 ms tick).
    pub poll_period: Duration,
}

impl Default for Scenario {
    fn default() -> Self {
        Scenario {
            steps: Vec::new(),
            teleop_period: Duration::from_millis(100),
            poll_period: crate::sim::TICK,
        }
    }
}

impl Scenario {
    /// An empty scenario.
    pub fn new() -> Self {
        Self::default()
    }

    /// Parses the text format; the error names the line and the problem.
    pub fn parse(text: &str) -> Result<Scenario, ScenarioError> {
        parse::parse(text)
    }

    /// Reads and parses a scenario file; the error names the file, line and problem.
    pub fn from_file(path: &std::path::Path) -> Result<Scenario, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
            line: 0,
            message: format!("reading scenario {}: {e}", path.display()),
        })?;
        parse::parse(&text).map_err(|e| ScenarioError {
            message: format!("{}: {}", path.display(), e.message),
            ..e
        })
    }

    /// Appends a step.
    pub fn step(mut self, step: Step) -> Self {
        self.steps.push(Line {
            line: 0,
            text: format!("{step:?}"),
            step,
        });
        self
    }

    /// `at <t>s`: waits until `seconds` of simulated time.
    pub fn at(self, seconds: f64) -> Self {
        self.step(Step::At(secs(seconds)))
    }

    /// `wait <d>s`.
    pub fn wait(self, seconds: f64) -> Self {
        self.step(Step::Wait(secs(seconds)))
    }

    /// `press B0`.
    pub fn press(self, button: Button) -> Self {
        self.step(Step::Press(button))
    }

    /// `switch <channel> on|off`.
    pub fn switch(self, channel: u8, on: bool) -> Self {
        self.step(Step::Switch { channel, on })
    }

    /// `teleop <v> <ω> for <d>s`.
    pub fn teleop(self, v: f64, omega: f64, seconds: f64) -> Self {
        self.step(Step::Teleop {
            v,
            omega,
            duration: secs(seconds),
        })
    }

    /// `drive-to <x> <y>` with the default speed, tolerance and timeout.
    pub fn drive_to(self, x: f64, y: f64) -> Self {
        self.step(Step::DriveTo {
            x,
            y,
            speed: DRIVE_SPEED,
            tolerance: DRIVE_TOLERANCE,
            timeout: STEP_TIMEOUT,
        })
    }

    /// `obstacle <col> <row>` (or `clear` when `on` is false).
    pub fn obstacle(self, col: u32, row: u32, on: bool) -> Self {
        self.step(Step::Obstacle {
            cell: Cell::new(col, row),
            on,
        })
    }

    /// `place <x> <y> <θ>` (θ in radians here).
    pub fn place(self, x: f64, y: f64, theta: f64) -> Self {
        self.step(Step::Place(Pose::new(x, y, theta)))
    }

    /// `fault <device> …`.
    pub fn fault(self, device: DeviceId, fault: Fault) -> Self {
        self.step(Step::Fault { device, fault })
    }

    /// `wait-until <condition> timeout <d>s`.
    pub fn wait_until(self, condition: Condition, timeout_seconds: f64) -> Self {
        self.step(Step::WaitUntil {
            condition,
            timeout: secs(timeout_seconds),
        })
    }

    /// `expect <condition>`.
    pub fn expect(self, condition: Condition) -> Self {
        self.step(Step::Expect(condition))
    }

    /// `ctl <command>`.
    pub fn control(self, command: &str) -> Self {
        self.step(Step::Control(command.to_string()))
    }
}

fn secs(s: f64) -> Duration {
    Duration::try_from_secs_f64(s.max(0.0)).unwrap_or(Duration::MAX)
}

/// Why a scenario could not be read or did not finish.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ScenarioError {
    /// The line (0: built in code, or the file as a whole).
    pub line: usize,
    /// What went wrong.
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line > 0 {
            write!(f, "scenario line {}: {}", self.line, self.message)
        } else {
            write!(f, "scenario: {}", self.message)
        }
    }
}

impl std::error::Error for ScenarioError {}

/// What a finished scenario did.
#[derive(Clone, Debug, PartialEq)]
pub struct ScenarioReport {
    /// Simulated time when it started and finished.
    pub started: Duration,
    /// See `started`.
    pub finished: Duration,
    /// Each step with the time it began.
    pub log: Vec<(Duration, usize, String)>,
}
