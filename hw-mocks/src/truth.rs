//! Ground truth for the host harness: where the robot really is, what the devices are doing, and
//! what happened when.

use crate::fault::{DeviceId, Fault};
use crate::geometry::{Cell, Pose};
use crate::kobuki::{Button, Side, Sound};
use apprentice_protocol::kobuki::BaseControl;
use std::path::PathBuf;
use std::time::Duration;

/// The world's state after a tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Truth {
    /// Simulated time.
    pub t: Duration,
    /// Ticks run.
    pub ticks: u64,
    /// The robot's true pose.
    pub pose: Pose,
    /// The cell it stands in (None outside the arena).
    pub cell: Option<Cell>,
    /// Forward speed (m/s) and turn rate (rad/s) over the last tick.
    pub velocity: (f64, f64),
    /// Wheel speeds (m/s).
    pub wheels: (f64, f64),
    /// Bumper bits now.
    pub bumper: u8,
    /// The obstacle cell the bumper touches.
    pub contact_cell: Option<Cell>,
    /// Encoder values the base reports.
    pub encoders: (u16, u16),
    /// The gyro's heading since power-on (rad).
    pub gyro_heading: f64,
    /// Battery voltage.
    pub battery_v: f64,
    /// Distance driven (m).
    pub travelled_m: f64,
    /// The command in effect (after the dead time).
    pub active_command: BaseControl,
    /// Sounds played.
    pub sounds: u64,
    /// The last sound and when.
    pub last_sound: Option<(Duration, Sound)>,
    /// The general-purpose output register.
    pub gp_output: u16,
    /// The landmark the StarGazer sees (nearest in view).
    pub landmark_in_view: Option<u32>,
    /// Whether the StarGazer is calculating (streaming results).
    pub stargazer_calculating: bool,
    /// Whether each device is plugged in.
    pub kobuki_plugged: bool,
    /// See `kobuki_plugged`.
    pub stargazer_plugged: bool,
}

/// A point of the true trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackPoint {
    /// Time.
    pub t: Duration,
    /// Pose.
    pub pose: Pose,
}

/// Something that happened in the simulation.
#[derive(Clone, Debug, PartialEq)]
pub struct SimEvent {
    /// When.
    pub t: Duration,
    /// What.
    pub kind: EventKind,
}

/// The kinds of [`SimEvent`].
#[derive(Clone, Debug, PartialEq)]
pub enum EventKind {
    /// The bumper was pressed (bits), touching an obstacle cell (or a wall: None).
    Bumped {
        /// Bumper bits.
        bits: u8,
        /// The cell touched.
        cell: Option<Cell>,
    },
    /// The bumper was released.
    Released,
    /// A fault was injected.
    Fault {
        /// Device.
        device: DeviceId,
        /// Fault.
        fault: Fault,
    },
    /// A device was plugged in at its path.
    Plugged {
        /// Device.
        device: DeviceId,
        /// The pseudo-terminal behind the path.
        tty: PathBuf,
    },
    /// A device could not be plugged in (the message says why); it stays unplugged.
    PlugFailed {
        /// Device.
        device: DeviceId,
        /// Why.
        error: String,
    },
    /// A device was unplugged.
    Unplugged {
        /// Device.
        device: DeviceId,
    },
    /// The host had the base play a sound.
    Sound(Sound),
    /// A button was pressed.
    Button(Button),
    /// A digital input changed.
    Input {
        /// Channel 0–3.
        channel: u8,
        /// New state.
        on: bool,
    },
    /// A cliff sensor changed.
    Cliff {
        /// Side.
        side: Side,
        /// New state.
        on: bool,
    },
    /// A wheel-drop sensor changed.
    WheelDrop {
        /// Side.
        side: Side,
        /// New state.
        on: bool,
    },
    /// An obstacle appeared or disappeared.
    Obstacle {
        /// Cell.
        cell: Cell,
        /// Whether it is blocked now.
        on: bool,
    },
    /// The robot was carried to a new pose.
    Placed(Pose),
    /// A landmark was hidden or shown.
    Landmark {
        /// ID.
        id: u32,
        /// Visible now.
        visible: bool,
    },
    /// A scenario step began (its line and text).
    Step {
        /// Line in the scenario (0 for steps built in code).
        line: usize,
        /// The step as text.
        text: String,
    },
    /// Something the simulation refused (an action that did not apply); the text says why.
    Refused(String),
}
