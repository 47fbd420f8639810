//! What the daemon's threads send each other. Everything the control thread sends or receives
//! on its hot path is `Copy` or a moved buffer, over bounded `sync_channel`s with `try_send`:
//! no allocation, no blocking. The other threads may send owned data (text, plans).

use std::path::PathBuf;
use std::sync::mpsc::SyncSender;
use std::time::Duration;

use crate::control::mode::{
    Command, Device, LearnFailure, ModelLoadFailure, ModelSource, Notice, PlanFailure, Reply,
};
use crate::control::{Cell, mode::Sound};
use crate::diag;

/// Sends a line of text for the log and the events, from a thread other than the control
/// thread (it waits while the ipc thread's queue is full). The ipc thread is gone only at
/// shutdown; the line is then lost with it.
pub fn text(ipc: &SyncSender<ToIpc>, kind: diag::EventKind, text: String) {
    let _ = ipc.send(ToIpc::Text { kind, text });
}

/// ipc → control.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ToControl {
    /// A validated control request; `id` comes back with its [`Reply`].
    Command { id: u32, command: Command },
    /// An operator velocity (m/s, rad/s), already checked finite.
    Teleop { v: f64, omega: f64 },
}

/// What a loaded or learned model is, for the status.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModelInfo {
    pub basis: diag::Basis,
    pub order: u8,
    pub reproduced: bool,
    pub demo_cells: u32,
    pub destination: Cell,
}

/// learner, planner, recorder → control.
#[derive(Debug)]
pub enum WorkerReply {
    LearningFinished(Result<ModelInfo, LearnFailure>),
    ModelLoaded(Result<ModelInfo, ModelLoadFailure>),
    /// The answer to [`PlannerMsg::Plan`]: the path buffer comes back filled (or empty).
    Planned {
        id: u32,
        path: Vec<Cell>,
        result: Result<(), PlanFailure>,
    },
}

/// One recorded pose of a demonstration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Seconds since the recording started.
    pub t: f64,
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    /// The localiser's quality, 0..1.
    pub quality: f64,
}

/// Bytes of one [`Chunk`] at most: a read or write longer than this goes as several.
pub const CHUNK_BYTES: usize = 256;

/// What happened on a serial link, for the capture.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChunkKind {
    /// Bytes read from the device.
    Rx,
    /// Bytes written to the device.
    Tx,
    /// The port was opened (the capture thread knows its path).
    Opened,
    /// The port was closed or lost, and why.
    Closed(std::io::ErrorKind),
}

/// A piece of serial traffic, copied out of the control thread's buffers.
#[derive(Debug, Clone, Copy)]
pub struct Chunk {
    /// The daemon's clock.
    pub t: Duration,
    pub device: Device,
    pub kind: ChunkKind,
    /// Whether recording was on when it was sent (port events are sent either way).
    pub recording: bool,
    pub len: u16,
    pub data: [u8; CHUNK_BYTES],
}

impl Chunk {
    pub fn bytes(&self) -> &[u8] {
        &self.data[..usize::from(self.len).min(CHUNK_BYTES)]
    }
}

/// control → capture (chunks), ipc → capture (on and off).
// A boxed chunk would allocate on the control thread; the bounded channel's slots are
// allocated once, at their full size.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy)]
pub enum CaptureMsg {
    Chunk(Chunk),
    /// Recording was switched off: close the file.
    Pause,
    /// Recording was switched on: after a write error, try again.
    Resume,
    Shutdown,
}

/// control → recorder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RecorderMsg {
    Start,
    Sample(Sample),
    /// Close the recording; with `learn`, hand it to the learner.
    Stop {
        learn: bool,
    },
    Shutdown,
}

/// recorder, ipc, control → learner.
#[derive(Debug)]
pub enum LearnerMsg {
    /// Learn this finished demonstration file.
    Learn {
        demo: PathBuf,
    },
    /// The file of a `ctl load-model` request, kept until the mode machine accepts it.
    StashLoad {
        path: PathBuf,
    },
    /// Load the stashed file (the machine accepted the request).
    LoadStashed,
    /// Load this file at start (the last good model).
    LoadAtStart {
        path: PathBuf,
    },
    Shutdown,
}

/// A model ready to plan with, as the learner hands it to the planner.
pub struct LoadedModel {
    pub model: crate::learn::model::Model,
    pub planner: crate::learn::planner::Planner,
    pub info: ModelInfo,
}

impl std::fmt::Debug for LoadedModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LoadedModel")
            .field("info", &self.info)
            .finish()
    }
}

/// control, learner → planner.
#[derive(Debug)]
pub enum PlannerMsg {
    /// A model waiting to be adopted (the machine decides when).
    Model {
        source: ModelSource,
        model: Box<LoadedModel>,
    },
    Adopt(ModelSource),
    Block(Cell),
    Unblock(Cell),
    /// Plan from `start` around the blocked cells into `path` (cleared first; its capacity is
    /// the grid's cell count, so filling it never allocates) and send it back.
    Plan {
        id: u32,
        start: Cell,
        path: Vec<Cell>,
    },
    Shutdown,
}

/// Something the control thread reports; the ipc thread turns it into text, logs it and
/// publishes it (the control thread never formats or logs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ControlEvent {
    Notice(Notice),
    /// A button or the mode switch gave a command; refused ones are worth telling.
    Input(Reply),
    SerialOpened(Device),
    SerialLost(Device, std::io::ErrorKind),
    /// Opening failed; the next attempt is in `retry_in`. Only the first of a run is sent.
    SerialOpenFailed {
        device: Device,
        kind: std::io::ErrorKind,
        retry_in: Duration,
    },
    StarGazerRunning,
    /// A StarGazer command got no acknowledgement; the session starts over.
    StarGazerNoAck,
    /// A plan was asked for (`replan`: after a bump or a block).
    PlanRequested {
        start: Cell,
        replan: bool,
    },
    /// A bump while driving: stopped this frame, backing off (the robot's cell).
    Bumped {
        at: Option<Cell>,
    },
    /// The plan could not be handed to the executor.
    PathRefused,
    /// Demonstration samples were lost because the recorder fell behind.
    SamplesDropped(u64),
    Sound(Sound),
    ShuttingDown,
}

/// everyone → ipc.
#[derive(Debug)]
pub enum ToIpc {
    Reply { id: u32, reply: Reply },
    Event(ControlEvent),
    Text { kind: diag::EventKind, text: String },
    Plan(diag::Plan),
    Progress(diag::LearnProgress),
}
