//! The vocabulary of the mode machine: its modes, the events it takes, the actions it asks for.
//! All `Copy`, no heap, so a step allocates nothing.

use std::fmt;

use crate::control::geometry::Cell;
use crate::control::inputs::Button;

/// The operating mode (DESIGN.md, Modes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Mode {
    /// No model, or not yet taught; the robot is still (teleop allowed).
    Idle,
    /// Recording a demonstration; teleop relayed with a deadman, or the robot pushed by hand.
    Teaching,
    /// The demonstration is being learned on another thread; the robot is held still.
    Learning,
    /// A model is loaded; waiting for B1 / `ctl auto` (teleop allowed).
    Ready,
    /// Following the planned path to the learned destination.
    Driving,
    /// Stopped for a reason; only an operator action leaves.
    Halted(HaltReason),
}

impl Mode {
    /// Stable lower-case name for status and logs.
    pub const fn name(self) -> &'static str {
        match self {
            Mode::Idle => "idle",
            Mode::Teaching => "teaching",
            Mode::Learning => "learning",
            Mode::Ready => "ready",
            Mode::Driving => "driving",
            Mode::Halted(_) => "halted",
        }
    }

    /// Whether operator velocity commands may move the base in this mode. Teaching is what teleop
    /// is for; Idle and Ready allow it so the operator can place the robot at a start. Learning
    /// holds the robot still, Driving belongs to the executor, Halted to nobody.
    pub const fn allows_teleop(self) -> bool {
        matches!(self, Mode::Idle | Mode::Teaching | Mode::Ready)
    }

    pub const fn is_halted(self) -> bool {
        matches!(self, Mode::Halted(_))
    }
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Mode::Halted(r) => write!(f, "halted ({r})"),
            m => f.write_str(m.name()),
        }
    }
}

/// A serial device.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Device {
    Kobuki,
    StarGazer,
}

impl Device {
    pub const fn name(self) -> &'static str {
        match self {
            Device::Kobuki => "kobuki",
            Device::StarGazer => "stargazer",
        }
    }
}

/// A condition that makes motion unsafe or meaningless. The shell reports each one as it begins
/// and ends ([`Event::Hazard`]); the machine keeps the set of active ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Hazard {
    /// The bumper is pressed.
    Bumper,
    /// A cliff sensor sees no floor.
    Cliff,
    /// A wheel has dropped (the robot was lifted).
    WheelDrop,
    /// No Kobuki feedback frame within the stream timeout.
    KobukiStreamLost,
    /// A serial port failed or disappeared.
    SerialLost(Device),
    /// No trusted position fix within the localisation timeout.
    LocalisationLost,
}

impl Hazard {
    pub const ALL: [Hazard; 7] = [
        Hazard::Bumper,
        Hazard::Cliff,
        Hazard::WheelDrop,
        Hazard::KobukiStreamLost,
        Hazard::SerialLost(Device::Kobuki),
        Hazard::SerialLost(Device::StarGazer),
        Hazard::LocalisationLost,
    ];

    pub(crate) const fn bit(self) -> u8 {
        match self {
            Hazard::Bumper => 1 << 0,
            Hazard::Cliff => 1 << 1,
            Hazard::WheelDrop => 1 << 2,
            Hazard::KobukiStreamLost => 1 << 3,
            Hazard::SerialLost(Device::Kobuki) => 1 << 4,
            Hazard::SerialLost(Device::StarGazer) => 1 << 5,
            Hazard::LocalisationLost => 1 << 6,
        }
    }

    /// Stable snake-case code.
    pub const fn code(self) -> &'static str {
        match self {
            Hazard::Bumper => "bumper",
            Hazard::Cliff => "cliff",
            Hazard::WheelDrop => "wheel_drop",
            Hazard::KobukiStreamLost => "kobuki_stream_lost",
            Hazard::SerialLost(Device::Kobuki) => "kobuki_serial_lost",
            Hazard::SerialLost(Device::StarGazer) => "stargazer_serial_lost",
            Hazard::LocalisationLost => "localisation_lost",
        }
    }

    /// Whether this hazard, while it lasts, keeps the robot in Halted (refuses a reset).
    /// Lost localisation does not: Idle and Ready never move the robot by themselves, and teaching
    /// and driving refuse to start without localisation, so a reset is harmless — and the
    /// operator may need teleop to bring the robot back under a landmark.
    pub const fn blocks_reset(self) -> bool {
        !matches!(self, Hazard::LocalisationLost)
    }
}

impl fmt::Display for Hazard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Hazard::Bumper => "bumper pressed",
            Hazard::Cliff => "cliff detected",
            Hazard::WheelDrop => "wheel dropped",
            Hazard::KobukiStreamLost => "Kobuki feedback stream lost",
            Hazard::SerialLost(Device::Kobuki) => "Kobuki serial port lost",
            Hazard::SerialLost(Device::StarGazer) => "StarGazer serial port lost",
            Hazard::LocalisationLost => "localisation lost",
        })
    }
}

/// The set of active hazards (a small bit set).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Hazards(u8);

impl Hazards {
    pub const NONE: Hazards = Hazards(0);

    /// The state before the shell has reported anything: every link (Kobuki stream, both serial
    /// ports, localisation) counts as down until it is reported healthy.
    pub const UNKNOWN_LINKS: Hazards = Hazards(
        Hazard::KobukiStreamLost.bit()
            | Hazard::SerialLost(Device::Kobuki).bit()
            | Hazard::SerialLost(Device::StarGazer).bit()
            | Hazard::LocalisationLost.bit(),
    );

    pub fn contains(self, h: Hazard) -> bool {
        self.0 & h.bit() != 0
    }

    pub fn insert(&mut self, h: Hazard) {
        self.0 |= h.bit();
    }

    pub fn remove(&mut self, h: Hazard) {
        self.0 &= !h.bit();
    }

    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    pub fn iter(self) -> impl Iterator<Item = Hazard> {
        Hazard::ALL.into_iter().filter(move |h| self.contains(*h))
    }

    /// The first active hazard that refuses a reset.
    pub fn first_blocking_reset(self) -> Option<Hazard> {
        self.iter().find(|h| h.blocks_reset())
    }
}

/// Why the robot is halted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum HaltReason {
    /// B2 or `ctl halt`.
    Operator,
    /// A hazard began.
    Hazard(Hazard),
    /// Driving could not plan a path (after a start or a re-plan).
    NoPath(PlanFailure),
    /// A bump for which no cell could be blocked, so a re-plan would drive into it again.
    Obstructed,
}

impl HaltReason {
    /// Stable snake-case code.
    pub const fn code(self) -> &'static str {
        match self {
            HaltReason::Operator => "operator",
            HaltReason::Hazard(h) => h.code(),
            HaltReason::NoPath(p) => p.code(),
            HaltReason::Obstructed => "obstructed",
        }
    }
}

impl fmt::Display for HaltReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            HaltReason::Operator => f.write_str("halted by the operator"),
            HaltReason::Hazard(h) => h.fmt(f),
            HaltReason::NoPath(p) => p.fmt(f),
            HaltReason::Obstructed => {
                f.write_str("bumped into something that cannot be planned around")
            }
        }
    }
}

/// Why planning failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PlanFailure {
    /// The destination cannot be reached around the blocked cells.
    Unreachable,
    /// The robot is outside the arena grid.
    StartOutsideGrid,
    /// No model to plan with (should not happen: driving needs a model).
    NoModel,
}

impl PlanFailure {
    pub const fn code(self) -> &'static str {
        match self {
            PlanFailure::Unreachable => "unreachable",
            PlanFailure::StartOutsideGrid => "start_outside_grid",
            PlanFailure::NoModel => "no_model",
        }
    }
}

impl fmt::Display for PlanFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            PlanFailure::Unreachable => "the destination is unreachable",
            PlanFailure::StartOutsideGrid => "the robot is outside the arena grid",
            PlanFailure::NoModel => "there is no model to plan with",
        })
    }
}

/// Why a learning run failed (the previous model stays).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LearnFailure {
    /// The demonstration is too short to learn from.
    TooShort,
    /// The recorded track cannot be turned into a route (it jumps, leaves the arena, has a gap
    /// too long to bridge); the published event says where.
    Unusable,
    /// The learned policy does not reproduce the demonstration.
    NotReproduced,
    /// The optimiser failed.
    Solver,
    /// Reading the demonstration or writing the model failed.
    Io,
}

impl LearnFailure {
    pub const fn code(self) -> &'static str {
        match self {
            LearnFailure::TooShort => "too_short",
            LearnFailure::Unusable => "unusable",
            LearnFailure::NotReproduced => "not_reproduced",
            LearnFailure::Solver => "solver",
            LearnFailure::Io => "io",
        }
    }
}

impl fmt::Display for LearnFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            LearnFailure::TooShort => "the demonstration is too short",
            LearnFailure::Unusable => "the recorded track cannot be turned into a route",
            LearnFailure::NotReproduced => {
                "the learned policy does not reproduce the demonstration"
            }
            LearnFailure::Solver => "the optimiser failed",
            LearnFailure::Io => "reading the demonstration or writing the model failed",
        })
    }
}

/// Why loading a model failed (the previous model stays).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ModelLoadFailure {
    NotFound,
    /// Not a valid model file.
    Invalid,
    /// Made for another arena or grid.
    GridMismatch,
    Io,
}

impl ModelLoadFailure {
    pub const fn code(self) -> &'static str {
        match self {
            ModelLoadFailure::NotFound => "not_found",
            ModelLoadFailure::Invalid => "invalid",
            ModelLoadFailure::GridMismatch => "grid_mismatch",
            ModelLoadFailure::Io => "io",
        }
    }
}

impl fmt::Display for ModelLoadFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ModelLoadFailure::NotFound => "the model file does not exist",
            ModelLoadFailure::Invalid => "the model file is not a valid model",
            ModelLoadFailure::GridMismatch => "the model was made for another arena or grid",
            ModelLoadFailure::Io => "the model file could not be read",
        })
    }
}

/// A control request (`apprentice ctl …` over iceoryx2). The shell validates the wire form into
/// this; the machine accepts or rejects it against the mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Command {
    Teach,
    Stop,
    Auto,
    Halt,
    Reset,
    Block(Cell),
    Unblock(Cell),
    /// Load the model file the request names (the shell keeps the path; the machine decides
    /// whether loading is allowed now).
    LoadModel,
}

impl Command {
    pub const fn name(self) -> &'static str {
        match self {
            Command::Teach => "teach",
            Command::Stop => "stop",
            Command::Auto => "auto",
            Command::Halt => "halt",
            Command::Reset => "reset",
            Command::Block(_) => "block",
            Command::Unblock(_) => "unblock",
            Command::LoadModel => "load",
        }
    }
}

/// An input to the mode machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Event {
    /// A button press edge (from [`crate::control::inputs::ButtonEdges`]).
    Button(Button),
    /// The debounced mode switch changed (from [`crate::control::inputs::ModeSwitch`]).
    ModeSwitch { on: bool },
    /// A control request.
    Command(Command),
    /// A hazard began (`active`) or ended. Repeats of the current level are harmless.
    Hazard { hazard: Hazard, active: bool },
    /// The learning thread finished.
    LearningFinished(Result<(), LearnFailure>),
    /// A model finished loading: the last good model at start, or after `ctl load-model`.
    ModelLoaded(Result<(), ModelLoadFailure>),
    /// The executor reached the destination.
    GoalReached,
    /// Planning (at the start of driving or on a re-plan) failed.
    PlanFailed(PlanFailure),
    /// The executor finished backing off after a bump; `cell` is the cell it found ahead.
    BumpBlocked { cell: Option<Cell> },
}

/// Where a command came from; its [`Reply`] goes back there.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Source {
    Button(Button),
    Switch,
    Ctl,
}

/// Why a command was refused. `Display` gives the operator-facing message, [`Reject::code`] a
/// stable code for the control response.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Reject {
    /// Driving needs a model; teach first or load one.
    NoModel,
    AlreadyTeaching,
    AlreadyDriving,
    /// Not possible while this mode lasts.
    Busy(Mode),
    /// Teaching or driving cannot start while this hazard lasts.
    Hazard(Hazard),
    /// A reset is refused while this hazard lasts.
    CausePersists(Hazard),
    /// Reset by button needs B2 first, then B0.
    NeedAcknowledge,
    NotHalted,
    NothingToStop,
    /// A learning run cannot be cancelled (halt still stops the robot).
    LearningNotCancellable,
    OutsideGrid(Cell),
    AlreadyBlocked(Cell),
    NotBlocked(Cell),
    LoadInProgress,
}

impl Reject {
    pub const fn code(self) -> &'static str {
        match self {
            Reject::NoModel => "no_model",
            Reject::AlreadyTeaching => "already_teaching",
            Reject::AlreadyDriving => "already_driving",
            Reject::Busy(_) => "busy",
            Reject::Hazard(_) => "hazard",
            Reject::CausePersists(_) => "cause_persists",
            Reject::NeedAcknowledge => "need_acknowledge",
            Reject::NotHalted => "not_halted",
            Reject::NothingToStop => "nothing_to_stop",
            Reject::LearningNotCancellable => "learning_not_cancellable",
            Reject::OutsideGrid(_) => "outside_grid",
            Reject::AlreadyBlocked(_) => "already_blocked",
            Reject::NotBlocked(_) => "not_blocked",
            Reject::LoadInProgress => "load_in_progress",
        }
    }
}

impl fmt::Display for Reject {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Reject::NoModel => f.write_str("no model: teach a route first or load a model"),
            Reject::AlreadyTeaching => f.write_str("already teaching"),
            Reject::AlreadyDriving => f.write_str("already driving"),
            Reject::Busy(Mode::Halted(r)) => write!(f, "halted ({r}): reset first"),
            Reject::Busy(m) => write!(f, "not possible while {}", m.name()),
            Reject::Hazard(h) => write!(f, "cannot start: {h}"),
            Reject::CausePersists(h) => write!(f, "cannot reset: {h}"),
            Reject::NeedAcknowledge => f.write_str("press B2, then B0, to reset"),
            Reject::NotHalted => f.write_str("not halted"),
            Reject::NothingToStop => f.write_str("nothing to stop"),
            Reject::LearningNotCancellable => {
                f.write_str("learning cannot be cancelled; the robot is already still")
            }
            Reject::OutsideGrid(c) => write!(f, "cell {c} is outside the grid"),
            Reject::AlreadyBlocked(c) => write!(f, "cell {c} is already blocked"),
            Reject::NotBlocked(c) => write!(f, "cell {c} is not blocked"),
            Reject::LoadInProgress => f.write_str("a model is already being loaded"),
        }
    }
}

/// The answer to one command: every command gets exactly one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Reply {
    pub source: Source,
    pub command: Command,
    pub outcome: Result<(), Reject>,
}

/// A sound on the base. [`Sound::kobuki_sequence`] maps it to the Kobuki's built-in sequences.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Sound {
    TeachStart,
    TeachStop,
    LearnOk,
    DriveStart,
    GoalReached,
    Halt,
    Reset,
    /// A refused button press, a failed learning run.
    Error,
}

impl Sound {
    /// The Kobuki sound-sequence number (command 4): 0 on, 1 off, 2 recharge, 3 button,
    /// 4 error, 5 cleaning start, 6 cleaning end.
    pub const fn kobuki_sequence(self) -> u8 {
        match self {
            Sound::TeachStart => 5,
            Sound::TeachStop => 6,
            Sound::LearnOk => 0,
            Sound::DriveStart => 3,
            Sound::GoalReached => 2,
            Sound::Halt | Sound::Error => 4,
            Sound::Reset => 1,
        }
    }
}

/// How to stop the base.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Stop {
    /// Ramp down within the acceleration limits (a normal end of driving or teaching).
    Controlled,
    /// Zero at once (a halt).
    Immediate,
}

/// Which model to adopt.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ModelSource {
    /// The model the learning thread just wrote.
    Learned,
    /// The model that was just loaded.
    Loaded,
}

/// Something worth publishing on the events service.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Notice {
    ModeChanged { from: Mode, to: Mode },
    HazardRaised(Hazard),
    HazardCleared(Hazard),
    CellBlocked(Cell),
    CellUnblocked(Cell),
    LearningFailed(LearnFailure),
    ModelAdopted(ModelSource),
    ModelLoadFailed(ModelLoadFailure),
    GoalReached,
}

/// What the machine asks the shell to do, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Action {
    /// Answer the command (ctl response; for buttons, a refused press also plays [`Sound::Error`]).
    Reply(Reply),
    /// Start streaming the demonstration (poses) to a new file in the state directory.
    StartRecording,
    /// Flush and close the demonstration file.
    StopRecording,
    /// Learn the demonstration just recorded, on the learning thread.
    StartLearning,
    /// Make the named pending model the one used for planning.
    AdoptModel(ModelSource),
    /// Load the model file of the accepted `ctl load-model` request, off the control thread, and report
    /// [`Event::ModelLoaded`].
    LoadModel,
    PlaySound(Sound),
    /// Plan from the robot's current cell around the blocked cells and hand the path to the
    /// executor; report [`Event::PlanFailed`] if that fails.
    StartDriving,
    /// Tell the executor about a bump now (it stops this frame, backs off, reports
    /// [`Event::BumpBlocked`]).
    Bump,
    /// Add the cell to the blocked set (the machine keeps the set, see
    /// [`super::ModeMachine::is_blocked`]) and tell the executor.
    MarkBlocked(Cell),
    /// Remove the cell from the blocked set.
    Unblock(Cell),
    /// Plan again from the current cell around the blocked cells and hand the new path to the
    /// executor (which holds still or continues meanwhile); report [`Event::PlanFailed`] if
    /// that fails.
    Replan,
    /// Stop the base: executor and teleop relay.
    StopBase(Stop),
    Publish(Notice),
}
