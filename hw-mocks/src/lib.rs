//! Simulated robot hardware for running and testing apprentice without a robot.
//!
//! A [`Simulation`] runs a world thread with a simulated Kobuki base and a simulated StarGazer,
//! each on its own pseudo-terminal published under a stable path (`DIR/kobuki`,
//! `DIR/stargazer`) that a host opens exactly like `/dev/kobuki`. Every byte on the wire is made
//! and read by `apprentice-protocol`, the codecs the daemon itself runs.
//!
//! - **Time** ([`SimClock`]): fast lockstep by default — each 20 ms tick the world integrates,
//!   writes its frames and waits (bounded) for the host to read and answer, so a run is many
//!   times faster than real time and repeats exactly from the same seed — or realtime at 50 Hz.
//! - **Kobuki**: the 50 Hz feedback stream with every sub-payload, Request Extra answers,
//!   differential drive with the firmware's speed/radius semantics, dead time, speed and
//!   acceleration limits, the firmware stop after 1 s without Base Control, 16-bit encoders,
//!   gyro, battery, bumpers against obstacle cells, buttons, inputs, cliff and wheel drop.
//! - **StarGazer**: 10 Hz results from a landmark map through the mount offset and angle
//!   convention (see [`stargazer`] for the exact formula), every dialect, noise, outliers, dead
//!   zones, and the command protocol with its timing rules.
//! - **Faults** ([`Fault`]): garbage, bit flips, dropped bytes, stalls, wrong baud rate, unplug
//!   and replug on the same path — each exactly as asked, counted in the report.
//! - **Scenarios** ([`Scenario`]): a documented text format and a builder, acting through the
//!   simulated base and an [`Operator`] the host implements.
//! - **Captures**: both directions of both devices in the project's capture format.
//! - **Ground truth** ([`TruthReader`]) for assertions and summaries.
//!
//! The format of scenarios and the lockstep protocol are documented in `hw-mocks/README.md` and
//! `docs/simulation.md`.

#![warn(missing_docs)]

mod clock;
mod fault;
mod geometry;
mod kobuki;
mod link;
mod pty;
mod rng;
pub mod scenario;
mod sim;
pub mod stargazer;
mod truth;
mod uart;
mod world;

pub use clock::{SimClock, TimeMode};
pub use fault::{DeviceId, Fault, FaultStats};
pub use geometry::{Cell, GeometryError, Grid, Pose, rotate, wrap_angle};
pub use kobuki::{Button, KobukiConfig, KobukiStats, Side, Sound};
pub use link::LinkStats;
pub use pty::LINK_BAUD;
pub use rng::Rng;
pub use scenario::{
    Condition, NoOperator, Operator, Scenario, ScenarioError, ScenarioReport, Step,
};
pub use sim::{
    KobukiReport, Lockstep, SimBuilder, SimError, SimHandle, SimReport, Simulation,
    StarGazerReport, TICK, TruthReader,
};
pub use stargazer::{AngleSign, Landmark, Mount, ResultFormat, StarGazerConfig};
pub use truth::{EventKind, SimEvent, TrackPoint, Truth};
pub use uart::resample as wrong_baud;
