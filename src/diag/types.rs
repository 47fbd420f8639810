//! The plain Rust side of the diagnostics and control services: what the daemon fills in and
//! what the clients print. No iceoryx2 here; [`super::payload`] holds the wire layout and the
//! conversions between the two.
//!
//! `Status` is `Copy` and owns no heap memory, so the control loop can hand a snapshot to the
//! IPC thread through a fixed slot without allocating.

use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;

/// Defines a `#[repr(u8)]` enum that travels as a `u8` code on the wire and as a snake_case
/// name in JSON, with total conversions both ways (an unknown code is `None`, never UB).
macro_rules! wire_enum {
    (
        $(#[$meta:meta])*
        pub enum $name:ident {
            $( $(#[$vmeta:meta])* $variant:ident = $code:literal => $text:literal ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[repr(u8)]
        pub enum $name {
            $( $(#[$vmeta])* $variant = $code ),+
        }

        impl $name {
            /// Every variant, in code order.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];

            /// The code this variant travels as.
            pub const fn code(self) -> u8 {
                self as u8
            }

            /// The variant for a wire code, `None` for a code this build does not know.
            pub const fn from_code(code: u8) -> Option<Self> {
                match code {
                    $( $code => Some(Self::$variant), )+
                    _ => None,
                }
            }

            /// The stable snake_case name used in JSON and on the command line.
            pub const fn as_str(self) -> &'static str {
                match self {
                    $( Self::$variant => $text, )+
                }
            }

            /// The variant with this snake_case name.
            pub fn from_name(name: &str) -> Option<Self> {
                match name {
                    $( $text => Some(Self::$variant), )+
                    _ => None,
                }
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.as_str())
            }
        }

        impl Serialize for $name {
            fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(self.as_str())
            }
        }

        impl<'de> Deserialize<'de> for $name {
            fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let name = String::deserialize(d)?;
                Self::from_name(&name).ok_or_else(|| {
                    serde::de::Error::custom(format!(
                        "unknown {} {name:?}", stringify!($name)
                    ))
                })
            }
        }
    };
}

wire_enum! {
    /// The daemon's operating mode (DESIGN.md "Modes").
    pub enum Mode {
        Idle = 0 => "idle",
        Teaching = 1 => "teaching",
        Learning = 2 => "learning",
        Ready = 3 => "ready",
        Driving = 4 => "driving",
        Halted = 5 => "halted",
    }
}

wire_enum! {
    /// Why the daemon is in `Halted`.
    pub enum HaltReason {
        Bumper = 1 => "bumper",
        Cliff = 2 => "cliff",
        WheelDrop = 3 => "wheel_drop",
        KobukiStreamLost = 4 => "kobuki_stream_lost",
        LocalisationLost = 5 => "localisation_lost",
        SerialLoss = 6 => "serial_loss",
        /// Kobuki button B2.
        Button = 7 => "button",
        /// `apprentice ctl halt`.
        Operator = 8 => "operator",
        DestinationUnreachable = 9 => "destination_unreachable",
        /// Anything else; the event stream says what.
        Fault = 10 => "fault",
    }
}

wire_enum! {
    /// Where the pose estimate comes from.
    pub enum PoseQuality {
        /// No estimate yet.
        Unknown = 0 => "unknown",
        /// Dead reckoning only (no recent StarGazer fix).
        Odometry = 1 => "odometry",
        /// Odometry fused with a recent StarGazer fix.
        Fused = 2 => "fused",
        /// The estimate is no longer trustworthy.
        Lost = 3 => "lost",
    }
}

wire_enum! {
    /// The state of in-process learning.
    pub enum LearnState {
        Idle = 0 => "idle",
        Running = 1 => "running",
        Succeeded = 2 => "succeeded",
        Failed = 3 => "failed",
    }
}

wire_enum! {
    /// The reward basis of the loaded model.
    pub enum Basis {
        None = 0 => "none",
        Legendre = 1 => "legendre",
        Indicator = 2 => "indicator",
    }
}

wire_enum! {
    /// The stage a learning run is in.
    pub enum LearnStage {
        /// Cleaning the recorded track into a cell path.
        Preparing = 0 => "preparing",
        /// Iterating the inverse-RL linear programs.
        Solving = 1 => "solving",
        /// Checking that the learned policy reproduces the demonstration.
        Verifying = 2 => "verifying",
        /// Writing the model atomically.
        Saving = 3 => "saving",
        Succeeded = 4 => "succeeded",
        Failed = 5 => "failed",
    }
}

wire_enum! {
    /// What an [`Event`] is about.
    pub enum EventKind {
        Info = 0 => "info",
        Warning = 1 => "warning",
        Error = 2 => "error",
        /// The mode changed.
        Mode = 3 => "mode",
        /// The robot halted.
        Halt = 4 => "halt",
        /// A bump while driving.
        Bump = 5 => "bump",
        /// A cell was blocked or unblocked.
        Block = 6 => "block",
        /// A new plan was made.
        Replan = 7 => "replan",
        /// Learning started, finished or failed.
        Learn = 8 => "learn",
        /// A model was loaded or saved.
        Model = 9 => "model",
        /// A serial device connected, disconnected or misbehaved.
        Serial = 10 => "serial",
        /// A control request was handled.
        Control = 11 => "control",
    }
}

wire_enum! {
    /// The kind of a control request (the `apprentice ctl` verbs).
    pub enum RequestKind {
        Status = 0 => "status",
        Teach = 1 => "teach",
        Stop = 2 => "stop",
        Auto = 3 => "auto",
        Halt = 4 => "halt",
        Reset = 5 => "reset",
        Block = 6 => "block",
        Unblock = 7 => "unblock",
        LoadModel = 8 => "load_model",
        CaptureOn = 9 => "capture_on",
        CaptureOff = 10 => "capture_off",
    }
}

wire_enum! {
    /// Why a control request was refused.
    pub enum ErrorCode {
        /// The request kind is unknown or a field is malformed.
        BadRequest = 1 => "bad_request",
        /// A cell lies outside the grid.
        CellOutOfGrid = 2 => "cell_out_of_grid",
        /// The path is longer than the wire allows.
        PathTooLong = 3 => "path_too_long",
        /// The path is not UTF-8.
        PathNotUtf8 = 4 => "path_not_utf8",
        /// The path is empty.
        PathEmpty = 5 => "path_empty",
        /// The request does not apply in the current mode.
        WrongMode = 6 => "wrong_mode",
        /// The request was valid but carrying it out failed (e.g. the model does not load).
        Failed = 7 => "failed",
        /// The daemon cannot take the request right now.
        Busy = 8 => "busy",
        /// The daemon dropped the request without answering it.
        Internal = 9 => "internal",
    }
}

/// A grid cell, `(col, row)`, `(0,0)` at the arena's `(xmin, ymin)` corner. JSON: `[col, row]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct Cell {
    pub col: u16,
    pub row: u16,
}

impl Cell {
    pub const fn new(col: u16, row: u16) -> Self {
        Self { col, row }
    }
}

impl fmt::Display for Cell {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "({},{})", self.col, self.row)
    }
}

impl From<(u16, u16)> for Cell {
    fn from((col, row): (u16, u16)) -> Self {
        Self { col, row }
    }
}

impl Serialize for Cell {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        [self.col, self.row].serialize(s)
    }
}

impl<'de> Deserialize<'de> for Cell {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let [col, row] = <[u16; 2]>::deserialize(d)?;
        Ok(Self { col, row })
    }
}

/// The size of the grid in cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct GridSize {
    pub cols: u16,
    pub rows: u16,
}

impl GridSize {
    pub const fn new(cols: u16, rows: u16) -> Self {
        Self { cols, rows }
    }

    pub const fn contains(self, cell: Cell) -> bool {
        cell.col < self.cols && cell.row < self.rows
    }

    pub const fn cells(self) -> usize {
        self.cols as usize * self.rows as usize
    }
}

impl fmt::Display for GridSize {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}x{}", self.cols, self.rows)
    }
}

/// The pose estimate in the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Metres.
    pub x: f64,
    /// Metres.
    pub y: f64,
    /// Radians.
    pub theta: f64,
    pub quality: PoseQuality,
    /// Milliseconds since the last StarGazer fix (`u32::MAX`: never).
    pub fix_age_ms: u32,
}

impl Default for Pose {
    fn default() -> Self {
        Self {
            x: 0.0,
            y: 0.0,
            theta: 0.0,
            quality: PoseQuality::Unknown,
            fix_age_ms: u32::MAX,
        }
    }
}

/// Left/centre/right contact flags (bumper, cliff sensors).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Sides {
    pub left: bool,
    pub centre: bool,
    pub right: bool,
}

impl Sides {
    pub const fn any(self) -> bool {
        self.left || self.centre || self.right
    }
}

/// Wheel-drop flags.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Wheels {
    pub left: bool,
    pub right: bool,
}

impl Wheels {
    pub const fn any(self) -> bool {
        self.left || self.right
    }
}

/// Kobuki buttons, as currently held.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Buttons {
    pub b0: bool,
    pub b1: bool,
    pub b2: bool,
}

/// Counters of one serial device since the daemon started.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct SerialCounters {
    pub connected: bool,
    pub frames: u64,
    pub bad_checksum: u64,
    pub skipped_bytes: u64,
    pub malformed: u64,
    pub reconnects: u64,
}

/// The daemon's own recording of both links (`[capture] enabled`, `ctl capture on|off`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Capture {
    pub recording: bool,
    /// Capture files started and bytes written since the daemon started.
    pub files: u32,
    pub bytes: u64,
    /// Pieces of traffic dropped because the capture thread fell behind.
    pub dropped: u64,
}

/// Both serial devices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Serial {
    pub kobuki: SerialCounters,
    pub stargazer: SerialCounters,
    pub capture: Capture,
}

/// Percentiles of a duration, in microseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Percentiles {
    pub p50: u32,
    pub p99: u32,
    pub max: u32,
}

/// Control-loop timing over the daemon's recent window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct LoopTiming {
    /// Time between successive loop starts (nominal 20 ms).
    pub period_us: Percentiles,
    /// Time from a feedback frame to the command being written.
    pub loop_us: Percentiles,
}

/// What the loaded model is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ModelSummary {
    pub loaded: bool,
    pub basis: Basis,
    /// Polynomial order (0 for the indicator basis or no model).
    pub order: u8,
    /// Whether the learned policy reproduces the demonstration.
    pub reproduced: bool,
    /// Cells in the cleaned demonstration.
    pub demo_cells: u32,
}

impl Default for ModelSummary {
    fn default() -> Self {
        Self {
            loaded: false,
            basis: Basis::None,
            order: 0,
            reproduced: false,
            demo_cells: 0,
        }
    }
}

/// One status snapshot, published at ≥ 10 Hz on `apprentice/status`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Status {
    /// Increments with every snapshot.
    pub seq: u64,
    /// Milliseconds since the daemon started.
    pub uptime_ms: u64,
    pub mode: Mode,
    /// Set while `mode` is `Halted`.
    pub halt_reason: Option<HaltReason>,
    pub pose: Pose,
    /// The cell under the robot, `None` off the grid or without a pose.
    pub cell: Option<Cell>,
    /// Volts.
    pub battery_v: f32,
    pub charging: bool,
    pub bumper: Sides,
    pub cliff: Sides,
    pub wheel_drop: Wheels,
    pub buttons: Buttons,
    pub serial: Serial,
    pub timing: LoopTiming,
    pub learning: LearnState,
    pub model: ModelSummary,
    /// Re-plans since the current drive started.
    pub replans: u32,
    /// Whether teleop commands are arriving (the deadman is fed).
    pub teleop_active: bool,
}

impl Default for Status {
    fn default() -> Self {
        Self {
            seq: 0,
            uptime_ms: 0,
            mode: Mode::Idle,
            halt_reason: None,
            pose: Pose::default(),
            cell: None,
            battery_v: 0.0,
            charging: false,
            bumper: Sides::default(),
            cliff: Sides::default(),
            wheel_drop: Wheels::default(),
            buttons: Buttons::default(),
            serial: Serial::default(),
            timing: LoopTiming::default(),
            learning: LearnState::Idle,
            model: ModelSummary::default(),
            replans: 0,
            teleop_active: false,
        }
    }
}

/// The current plan, published on `apprentice/plan` whenever it changes.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Plan {
    pub grid: Option<GridSize>,
    /// Increments with every new plan.
    pub revision: u32,
    /// The cells still to drive, from the robot's cell to the destination.
    pub path: Vec<Cell>,
    pub blocked: Vec<Cell>,
    pub destination: Option<Cell>,
    /// The cleaned demonstration.
    pub taught: Vec<Cell>,
}

/// Progress of a learning run, published on `apprentice/learn`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct LearnProgress {
    pub stage: LearnStage,
    /// The basis order being tried.
    pub order: u8,
    /// Inverse-RL iteration within that order.
    pub iteration: u32,
    pub elapsed_ms: u64,
    /// Why it failed, or a short note.
    pub message: String,
}

/// Something that happened, published on `apprentice/events`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Event {
    /// Milliseconds since the daemon started.
    pub uptime_ms: u64,
    pub kind: EventKind,
    pub text: String,
}

/// A control request, validated.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Request {
    /// Ping: is the daemon there and what mode is it in.
    Status,
    Teach,
    Stop,
    Auto,
    Halt,
    Reset,
    Block(Cell),
    Unblock(Cell),
    /// A model file on the robot, absolute path, UTF-8.
    LoadModel(String),
    /// Start recording both serial links into `captures/` (whatever `[capture] enabled` says).
    CaptureOn,
    /// Stop recording them: the capture file is closed whole.
    CaptureOff,
}

impl Request {
    pub fn kind(&self) -> RequestKind {
        match self {
            Self::Status => RequestKind::Status,
            Self::Teach => RequestKind::Teach,
            Self::Stop => RequestKind::Stop,
            Self::Auto => RequestKind::Auto,
            Self::Halt => RequestKind::Halt,
            Self::Reset => RequestKind::Reset,
            Self::Block(_) => RequestKind::Block,
            Self::Unblock(_) => RequestKind::Unblock,
            Self::LoadModel(_) => RequestKind::LoadModel,
            Self::CaptureOn => RequestKind::CaptureOn,
            Self::CaptureOff => RequestKind::CaptureOff,
        }
    }
}

impl fmt::Display for Request {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Block(c) | Self::Unblock(c) => write!(f, "{} {c}", self.kind()),
            Self::LoadModel(p) => write!(f, "{} {p:?}", self.kind()),
            _ => f.write_str(self.kind().as_str()),
        }
    }
}

/// The answer to a control request.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Response {
    /// `None` when the request was accepted.
    pub error: Option<ErrorCode>,
    /// What happened, for a person.
    pub message: String,
}

impl Response {
    pub fn accepted(message: impl Into<String>) -> Self {
        Self {
            error: None,
            message: message.into(),
        }
    }

    pub fn rejected(code: ErrorCode, message: impl Into<String>) -> Self {
        Self {
            error: Some(code),
            message: message.into(),
        }
    }

    pub fn is_accepted(&self) -> bool {
        self.error.is_none()
    }
}

/// A velocity command on `apprentice/teleop`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Teleop {
    /// Forward speed, m/s.
    pub v: f32,
    /// Turn rate, rad/s, counter-clockwise positive.
    pub omega: f32,
    /// Increments with every command of one sender.
    pub seq: u32,
}
