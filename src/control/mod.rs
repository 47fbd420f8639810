//! The pure control cores: the mode machine, the motion executor and the teleop relay.
//!
//! Time is an input everywhere (`Duration` since an arbitrary monotonic origin): nothing here
//! reads a clock, does I/O, logs or allocates per step, so the daemon's control thread can call
//! it every 20 ms frame and the tests run in simulated time.
//!
//! One frame of the control loop, as the daemon shell wires it:
//! 1. button byte → [`ButtonEdges`], GP digital inputs → [`ModeSwitch`], sensor flags and link
//!    timeouts → hazard events; each becomes an [`Event`] for [`ModeMachine::step`], whose
//!    [`Actions`] the shell carries out in order (executor bump/block/stop, recording, sounds,
//!    planning requests, replies, published notices);
//! 2. in Driving, [`Executor::step`] turns the pose estimate into `(v, ω)`; its
//!    [`executor::ExecEvent`]s go back to the machine as events;
//! 3. in a mode that [`Mode::allows_teleop`], [`TeleopRelay::step`] gives `(v, ω)` instead;
//! 4. `(v, ω)` → Kobuki speed/radius (in `apprentice-protocol`) → one Base Control command.

pub mod executor;
pub mod geometry;
pub mod inputs;
pub mod mode;
pub mod slew;
pub mod teleop;

pub use executor::{Executor, PoseEstimate};
pub use geometry::{Cell, Grid};
pub use inputs::{Button, ButtonEdges, ModeSwitch};
pub use mode::{Action, Actions, Event, Mode, ModeMachine};
pub use teleop::TeleopRelay;

/// A velocity command for a differential-drive base: forward speed `v` (m/s) and turn rate
/// `omega` (rad/s, counter-clockwise positive).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Velocity {
    pub v: f64,
    pub omega: f64,
}

impl Velocity {
    pub const ZERO: Velocity = Velocity { v: 0.0, omega: 0.0 };
}
