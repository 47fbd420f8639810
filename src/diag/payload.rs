//! The iceoryx2 wire types: `#[repr(C)]`, `ZeroCopySend`, fixed capacity, no pointers.
//!
//! Every byte here may have been written by another process, so nothing is trusted:
//! enums travel as `u8` codes and flags as `u8` (no byte pattern can be an invalid Rust
//! value), and a vector's length is checked against its capacity before its contents are
//! read. The `#[type_name]`s carry a version: bump it when a layout changes, so that an old
//! client and a new daemon refuse each other instead of misreading memory.
//!
//! Text travels as UTF-8 bytes in a `StaticVec<u8, N>`: `StaticString` accepts ASCII only,
//! which would refuse a model path like `/home/jörg/route.json`.

use super::types::{
    Basis, Buttons, Capture, Cell, ErrorCode, Event, EventKind, GridSize, HaltReason,
    LearnProgress, LearnStage, LearnState, LoopTiming, Mode, ModelSummary, Percentiles, Plan, Pose,
    PoseQuality, Response, Serial, SerialCounters, Sides, Status, Teleop, Wheels,
};
use iceoryx2::prelude::{PlacementDefault, ZeroCopySend};
use iceoryx2_bb_container::vector::{StaticVec, Vector};
use std::fmt;

/// Largest grid side the wire carries.
pub const MAX_GRID_SIDE: u16 = 100;
/// Largest number of cells in a path, a blocked set or a taught route (a 100×100 grid).
pub const MAX_CELLS: usize = MAX_GRID_SIDE as usize * MAX_GRID_SIDE as usize;
/// Longest model path in bytes a `load-model` request carries.
pub const PATH_CAPACITY: usize = 1024;
/// Longest response message in bytes.
pub const MESSAGE_CAPACITY: usize = 256;
/// Longest event or progress text in bytes.
pub const TEXT_CAPACITY: usize = 256;

/// A payload that does not decode, naming the field and the value.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DecodeError {
    pub field: &'static str,
    pub problem: String,
}

impl fmt::Display for DecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.field, self.problem)
    }
}

impl std::error::Error for DecodeError {}

fn bad(field: &'static str, problem: impl Into<String>) -> DecodeError {
    DecodeError {
        field,
        problem: problem.into(),
    }
}

fn code<T>(field: &'static str, raw: u8, from: fn(u8) -> Option<T>) -> Result<T, DecodeError> {
    from(raw).ok_or_else(|| bad(field, format!("unknown code {raw}")))
}

const fn flag(b: bool) -> u8 {
    b as u8
}

/// A `u8` flag: 0 is false, anything else true (a peer's stray bit must not become UB).
const fn is_set(raw: u8) -> bool {
    raw != 0
}

/// The length a peer claims, refused if it exceeds the capacity (reading on would run past
/// the vector).
pub fn checked_len<T, const N: usize>(
    field: &'static str,
    v: &StaticVec<T, N>,
) -> Result<usize, DecodeError> {
    let len = v.len();
    if len > N {
        return Err(bad(field, format!("length {len} exceeds the capacity {N}")));
    }
    Ok(len)
}

/// Fixed-capacity UTF-8 text; writing truncates at a character boundary.
pub type Text<const N: usize> = StaticVec<u8, N>;

/// Writes `s` into `dst`, cut at the last character boundary that fits.
pub fn write_text_truncated<const N: usize>(dst: &mut Text<N>, s: &str) {
    let mut end = s.len().min(N);
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    dst.clear();
    // Cannot fail: `end <= N` and `dst` is empty.
    let _ = dst.extend_from_slice(&s.as_bytes()[..end]);
}

/// Reads text written by the daemon; invalid UTF-8 is replaced, not refused (it is only shown).
pub fn read_text_lossy<const N: usize>(
    field: &'static str,
    src: &Text<N>,
) -> Result<String, DecodeError> {
    checked_len(field, src)?;
    Ok(String::from_utf8_lossy(src.as_slice()).into_owned())
}

/// A default-initialised `T` on the heap, built in place (a `PlanPayload` is too big to
/// build on a stack and move). For tests, benches and tools; the services write in place in
/// shared memory instead.
pub fn boxed_default<T: PlacementDefault>() -> Box<T> {
    let mut slot = Box::<T>::new_uninit();
    // SAFETY: `slot` is a fresh, aligned, uninitialised allocation of a `T`; placement_default
    // initialises every field of it, after which it is a valid `T`.
    unsafe {
        T::placement_default(slot.as_mut_ptr());
        slot.assume_init()
    }
}

/// A cell on the wire.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend, PlacementDefault)]
#[repr(C)]
pub struct CellPayload {
    pub col: u16,
    pub row: u16,
}

impl From<Cell> for CellPayload {
    fn from(c: Cell) -> Self {
        Self {
            col: c.col,
            row: c.row,
        }
    }
}

impl From<CellPayload> for Cell {
    fn from(c: CellPayload) -> Self {
        Cell {
            col: c.col,
            row: c.row,
        }
    }
}

/// An optional cell on the wire (`Option` is not `ZeroCopySend`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend, PlacementDefault)]
#[repr(C)]
pub struct OptCellPayload {
    pub valid: u8,
    pub cell: CellPayload,
}

impl From<Option<Cell>> for OptCellPayload {
    fn from(c: Option<Cell>) -> Self {
        match c {
            Some(c) => Self {
                valid: 1,
                cell: c.into(),
            },
            None => Self::default(),
        }
    }
}

impl From<OptCellPayload> for Option<Cell> {
    fn from(c: OptCellPayload) -> Self {
        is_set(c.valid).then(|| c.cell.into())
    }
}

#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, PlacementDefault)]
#[repr(C)]
pub struct PosePayload {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
    pub fix_age_ms: u32,
    pub quality: u8,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend, PlacementDefault)]
#[repr(C)]
pub struct SerialCountersPayload {
    pub frames: u64,
    pub bad_checksum: u64,
    pub skipped_bytes: u64,
    pub malformed: u64,
    pub reconnects: u64,
    pub connected: u8,
}

impl From<SerialCounters> for SerialCountersPayload {
    fn from(c: SerialCounters) -> Self {
        Self {
            frames: c.frames,
            bad_checksum: c.bad_checksum,
            skipped_bytes: c.skipped_bytes,
            malformed: c.malformed,
            reconnects: c.reconnects,
            connected: flag(c.connected),
        }
    }
}

impl From<SerialCountersPayload> for SerialCounters {
    fn from(c: SerialCountersPayload) -> Self {
        Self {
            connected: is_set(c.connected),
            frames: c.frames,
            bad_checksum: c.bad_checksum,
            skipped_bytes: c.skipped_bytes,
            malformed: c.malformed,
            reconnects: c.reconnects,
        }
    }
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend, PlacementDefault)]
#[repr(C)]
pub struct PercentilesPayload {
    pub p50_us: u32,
    pub p99_us: u32,
    pub max_us: u32,
}

impl From<Percentiles> for PercentilesPayload {
    fn from(p: Percentiles) -> Self {
        Self {
            p50_us: p.p50,
            p99_us: p.p99,
            max_us: p.max,
        }
    }
}

impl From<PercentilesPayload> for Percentiles {
    fn from(p: PercentilesPayload) -> Self {
        Self {
            p50: p.p50_us,
            p99: p.p99_us,
            max: p.max_us,
        }
    }
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend, PlacementDefault)]
#[repr(C)]
pub struct ModelSummaryPayload {
    pub demo_cells: u32,
    pub loaded: u8,
    pub basis: u8,
    pub order: u8,
    pub reproduced: u8,
}

// Bit layout of the contact masks (the Kobuki's own: right, centre, left).
const RIGHT: u8 = 0x01;
const CENTRE: u8 = 0x02;
const LEFT: u8 = 0x04;

fn sides_mask(s: Sides) -> u8 {
    (if s.right { RIGHT } else { 0 })
        | (if s.centre { CENTRE } else { 0 })
        | (if s.left { LEFT } else { 0 })
}

fn sides(mask: u8) -> Sides {
    Sides {
        left: mask & LEFT != 0,
        centre: mask & CENTRE != 0,
        right: mask & RIGHT != 0,
    }
}

// Wheel drop: right 0x01, left 0x02 (as the Kobuki reports it).
fn wheels_mask(w: Wheels) -> u8 {
    (if w.right { 0x01 } else { 0 }) | (if w.left { 0x02 } else { 0 })
}

fn wheels(mask: u8) -> Wheels {
    Wheels {
        left: mask & 0x02 != 0,
        right: mask & 0x01 != 0,
    }
}

fn buttons_mask(b: Buttons) -> u8 {
    (if b.b0 { 0x01 } else { 0 }) | (if b.b1 { 0x02 } else { 0 }) | (if b.b2 { 0x04 } else { 0 })
}

fn buttons(mask: u8) -> Buttons {
    Buttons {
        b0: mask & 0x01 != 0,
        b1: mask & 0x02 != 0,
        b2: mask & 0x04 != 0,
    }
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend, PlacementDefault)]
#[repr(C)]
pub struct CapturePayload {
    pub bytes: u64,
    pub dropped: u64,
    pub files: u32,
    pub recording: u8,
}

impl From<Capture> for CapturePayload {
    fn from(c: Capture) -> Self {
        Self {
            bytes: c.bytes,
            dropped: c.dropped,
            files: c.files,
            recording: flag(c.recording),
        }
    }
}

impl From<CapturePayload> for Capture {
    fn from(c: CapturePayload) -> Self {
        Self {
            recording: is_set(c.recording),
            files: c.files,
            bytes: c.bytes,
            dropped: c.dropped,
        }
    }
}

/// `apprentice/status`.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, PlacementDefault)]
#[repr(C)]
#[type_name("apprentice.Status.v2")]
pub struct StatusPayload {
    pub seq: u64,
    pub uptime_ms: u64,
    pub pose: PosePayload,
    pub kobuki: SerialCountersPayload,
    pub stargazer: SerialCountersPayload,
    pub capture: CapturePayload,
    pub period: PercentilesPayload,
    pub loop_time: PercentilesPayload,
    pub model: ModelSummaryPayload,
    pub battery_v: f32,
    pub replans: u32,
    pub cell: OptCellPayload,
    pub mode: u8,
    /// 0: none.
    pub halt_reason: u8,
    pub learning: u8,
    pub bumper: u8,
    pub cliff: u8,
    pub wheel_drop: u8,
    pub buttons: u8,
    pub charging: u8,
    pub teleop_active: u8,
}

impl From<&Status> for StatusPayload {
    fn from(s: &Status) -> Self {
        Self {
            seq: s.seq,
            uptime_ms: s.uptime_ms,
            pose: PosePayload {
                x: s.pose.x,
                y: s.pose.y,
                theta: s.pose.theta,
                fix_age_ms: s.pose.fix_age_ms,
                quality: s.pose.quality.code(),
            },
            kobuki: s.serial.kobuki.into(),
            stargazer: s.serial.stargazer.into(),
            capture: s.serial.capture.into(),
            period: s.timing.period_us.into(),
            loop_time: s.timing.loop_us.into(),
            model: ModelSummaryPayload {
                demo_cells: s.model.demo_cells,
                loaded: flag(s.model.loaded),
                basis: s.model.basis.code(),
                order: s.model.order,
                reproduced: flag(s.model.reproduced),
            },
            battery_v: s.battery_v,
            replans: s.replans,
            cell: s.cell.into(),
            mode: s.mode.code(),
            halt_reason: s.halt_reason.map_or(0, HaltReason::code),
            learning: s.learning.code(),
            bumper: sides_mask(s.bumper),
            cliff: sides_mask(s.cliff),
            wheel_drop: wheels_mask(s.wheel_drop),
            buttons: buttons_mask(s.buttons),
            charging: flag(s.charging),
            teleop_active: flag(s.teleop_active),
        }
    }
}

impl TryFrom<&StatusPayload> for Status {
    type Error = DecodeError;

    fn try_from(p: &StatusPayload) -> Result<Self, DecodeError> {
        Ok(Self {
            seq: p.seq,
            uptime_ms: p.uptime_ms,
            mode: code("status.mode", p.mode, Mode::from_code)?,
            halt_reason: match p.halt_reason {
                0 => None,
                raw => Some(code("status.halt_reason", raw, HaltReason::from_code)?),
            },
            pose: Pose {
                x: p.pose.x,
                y: p.pose.y,
                theta: p.pose.theta,
                quality: code(
                    "status.pose.quality",
                    p.pose.quality,
                    PoseQuality::from_code,
                )?,
                fix_age_ms: p.pose.fix_age_ms,
            },
            cell: p.cell.into(),
            battery_v: p.battery_v,
            charging: is_set(p.charging),
            bumper: sides(p.bumper),
            cliff: sides(p.cliff),
            wheel_drop: wheels(p.wheel_drop),
            buttons: buttons(p.buttons),
            serial: Serial {
                kobuki: p.kobuki.into(),
                stargazer: p.stargazer.into(),
                capture: p.capture.into(),
            },
            timing: LoopTiming {
                period_us: p.period.into(),
                loop_us: p.loop_time.into(),
            },
            learning: code("status.learning", p.learning, LearnState::from_code)?,
            model: ModelSummary {
                loaded: is_set(p.model.loaded),
                basis: code("status.model.basis", p.model.basis, Basis::from_code)?,
                order: p.model.order,
                reproduced: is_set(p.model.reproduced),
                demo_cells: p.model.demo_cells,
            },
            replans: p.replans,
            teleop_active: is_set(p.teleop_active),
        })
    }
}

/// `apprentice/plan`. About 120 kB: written in place in the loaned sample, never on a stack.
#[derive(Debug, PartialEq, ZeroCopySend, PlacementDefault)]
#[repr(C)]
#[type_name("apprentice.Plan.v1")]
pub struct PlanPayload {
    pub path: StaticVec<CellPayload, MAX_CELLS>,
    pub blocked: StaticVec<CellPayload, MAX_CELLS>,
    pub taught: StaticVec<CellPayload, MAX_CELLS>,
    pub revision: u32,
    pub grid_cols: u16,
    pub grid_rows: u16,
    pub destination: OptCellPayload,
}

/// A plan that does not fit the wire.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EncodeError(pub String);

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for EncodeError {}

fn write_cells(
    field: &str,
    dst: &mut StaticVec<CellPayload, MAX_CELLS>,
    cells: &[Cell],
) -> Result<(), EncodeError> {
    if cells.len() > MAX_CELLS {
        return Err(EncodeError(format!(
            "plan.{field}: {} cells exceed the wire capacity of {MAX_CELLS}",
            cells.len()
        )));
    }
    dst.clear();
    for &c in cells {
        // Cannot fail: the length was checked above.
        let _ = dst.push(c.into());
    }
    Ok(())
}

fn read_cells(
    field: &'static str,
    src: &StaticVec<CellPayload, MAX_CELLS>,
) -> Result<Vec<Cell>, DecodeError> {
    checked_len(field, src)?;
    Ok(src.as_slice().iter().map(|&c| c.into()).collect())
}

impl PlanPayload {
    /// Overwrites this payload with `plan`.
    pub fn write(&mut self, plan: &Plan) -> Result<(), EncodeError> {
        write_cells("path", &mut self.path, &plan.path)?;
        write_cells("blocked", &mut self.blocked, &plan.blocked)?;
        write_cells("taught", &mut self.taught, &plan.taught)?;
        self.revision = plan.revision;
        let grid = plan.grid.unwrap_or(GridSize::new(0, 0));
        self.grid_cols = grid.cols;
        self.grid_rows = grid.rows;
        self.destination = plan.destination.into();
        Ok(())
    }

    pub fn read(&self) -> Result<Plan, DecodeError> {
        Ok(Plan {
            grid: (self.grid_cols > 0 && self.grid_rows > 0)
                .then_some(GridSize::new(self.grid_cols, self.grid_rows)),
            revision: self.revision,
            path: read_cells("plan.path", &self.path)?,
            blocked: read_cells("plan.blocked", &self.blocked)?,
            destination: self.destination.into(),
            taught: read_cells("plan.taught", &self.taught)?,
        })
    }
}

/// `apprentice/learn`.
#[derive(Debug, PartialEq, ZeroCopySend, PlacementDefault)]
#[repr(C)]
#[type_name("apprentice.LearnProgress.v1")]
pub struct LearnProgressPayload {
    pub elapsed_ms: u64,
    pub message: Text<TEXT_CAPACITY>,
    pub iteration: u32,
    pub stage: u8,
    pub order: u8,
}

impl LearnProgressPayload {
    pub fn write(&mut self, p: &LearnProgress) {
        self.elapsed_ms = p.elapsed_ms;
        write_text_truncated(&mut self.message, &p.message);
        self.iteration = p.iteration;
        self.stage = p.stage.code();
        self.order = p.order;
    }

    pub fn read(&self) -> Result<LearnProgress, DecodeError> {
        Ok(LearnProgress {
            stage: code("learn.stage", self.stage, LearnStage::from_code)?,
            order: self.order,
            iteration: self.iteration,
            elapsed_ms: self.elapsed_ms,
            message: read_text_lossy("learn.message", &self.message)?,
        })
    }
}

/// `apprentice/events`.
#[derive(Debug, PartialEq, ZeroCopySend, PlacementDefault)]
#[repr(C)]
#[type_name("apprentice.Event.v1")]
pub struct EventPayload {
    pub uptime_ms: u64,
    pub text: Text<TEXT_CAPACITY>,
    pub kind: u8,
}

impl EventPayload {
    pub fn write(&mut self, e: &Event) {
        self.uptime_ms = e.uptime_ms;
        write_text_truncated(&mut self.text, &e.text);
        self.kind = e.kind.code();
    }

    pub fn read(&self) -> Result<Event, DecodeError> {
        Ok(Event {
            uptime_ms: self.uptime_ms,
            kind: code("event.kind", self.kind, EventKind::from_code)?,
            text: read_text_lossy("event.text", &self.text)?,
        })
    }
}

/// `apprentice/control` request. Decoded and validated by [`super::validate`].
#[derive(Debug, PartialEq, ZeroCopySend, PlacementDefault)]
#[repr(C)]
#[type_name("apprentice.ControlRequest.v1")]
pub struct ControlRequestPayload {
    /// `load_model`: UTF-8 path bytes.
    pub path: Text<PATH_CAPACITY>,
    /// `block` / `unblock`.
    pub cell: CellPayload,
    /// A [`super::types::RequestKind`] code.
    pub kind: u8,
}

impl ControlRequestPayload {
    /// Overwrites this payload with `request`. Refuses a path longer than [`PATH_CAPACITY`]
    /// rather than cutting it (a cut path names another file).
    pub fn write(&mut self, request: &super::types::Request) -> Result<(), EncodeError> {
        use super::types::Request;
        self.kind = request.kind().code();
        self.cell = CellPayload::default();
        self.path.clear();
        match request {
            Request::Block(c) | Request::Unblock(c) => self.cell = (*c).into(),
            Request::LoadModel(path) => {
                if path.len() > PATH_CAPACITY {
                    return Err(EncodeError(format!(
                        "the model path is {} bytes long, the limit is {PATH_CAPACITY}",
                        path.len()
                    )));
                }
                // Cannot fail: the length was checked above.
                let _ = self.path.extend_from_slice(path.as_bytes());
            }
            _ => {}
        }
        Ok(())
    }
}

/// `apprentice/control` response.
#[derive(Debug, PartialEq, ZeroCopySend, PlacementDefault)]
#[repr(C)]
#[type_name("apprentice.ControlResponse.v1")]
pub struct ControlResponsePayload {
    pub message: Text<MESSAGE_CAPACITY>,
    /// 0: accepted, otherwise an [`ErrorCode`].
    pub code: u8,
}

impl ControlResponsePayload {
    pub fn write(&mut self, r: &Response) {
        write_text_truncated(&mut self.message, &r.message);
        self.code = r.error.map_or(0, ErrorCode::code);
    }

    pub fn read(&self) -> Result<Response, DecodeError> {
        Ok(Response {
            error: match self.code {
                0 => None,
                raw => Some(code("response.code", raw, ErrorCode::from_code)?),
            },
            message: read_text_lossy("response.message", &self.message)?,
        })
    }
}

/// `apprentice/teleop`.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, PlacementDefault)]
#[repr(C)]
#[type_name("apprentice.Teleop.v1")]
pub struct TeleopPayload {
    pub v: f32,
    pub omega: f32,
    pub seq: u32,
}

impl From<Teleop> for TeleopPayload {
    fn from(t: Teleop) -> Self {
        Self {
            v: t.v,
            omega: t.omega,
            seq: t.seq,
        }
    }
}

impl TryFrom<&TeleopPayload> for Teleop {
    type Error = DecodeError;

    /// A NaN or infinite velocity must never reach the motors.
    fn try_from(p: &TeleopPayload) -> Result<Self, DecodeError> {
        if !p.v.is_finite() {
            return Err(bad("teleop.v", format!("{} is not a finite speed", p.v)));
        }
        if !p.omega.is_finite() {
            return Err(bad(
                "teleop.omega",
                format!("{} is not a finite turn rate", p.omega),
            ));
        }
        Ok(Self {
            v: p.v,
            omega: p.omega,
            seq: p.seq,
        })
    }
}

/// Tools to build payloads no well-behaved sender would, to test that receivers survive them.
#[doc(hidden)]
pub mod forge {
    use super::{ControlRequestPayload, PATH_CAPACITY, Text};

    // `StaticVec<u8, N>` is `#[repr(C)] { data: [u8; N], len: u64 }` (its documented,
    // C++-compatible layout); with N a multiple of 8 there is no padding after `len`.
    const _: () = assert!(PATH_CAPACITY.is_multiple_of(8));
    const _: () = assert!(size_of::<Text<PATH_CAPACITY>>() == PATH_CAPACITY + 8);

    /// Overwrites the length field of the request's path with `len`, as a broken or hostile
    /// sender might.
    pub fn path_len(payload: &mut ControlRequestPayload, len: u64) {
        let vec: *mut Text<PATH_CAPACITY> = &mut payload.path;
        // SAFETY: the length field is the last 8 bytes of the vector (layout asserted above);
        // the pointer is derived from a unique reference and stays inside the object.
        unsafe {
            let len_field = vec.cast::<u8>().add(PATH_CAPACITY).cast::<u64>();
            len_field.write_unaligned(len);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diag::types::*;

    fn busy_status() -> Status {
        Status {
            seq: 7,
            uptime_ms: 123_456,
            mode: Mode::Halted,
            halt_reason: Some(HaltReason::WheelDrop),
            pose: Pose {
                x: 1.5,
                y: -2.25,
                theta: 0.75,
                quality: PoseQuality::Fused,
                fix_age_ms: 40,
            },
            cell: Some(Cell::new(3, 9)),
            battery_v: 15.5,
            charging: true,
            bumper: Sides {
                left: true,
                centre: false,
                right: true,
            },
            cliff: Sides {
                left: false,
                centre: true,
                right: false,
            },
            wheel_drop: Wheels {
                left: false,
                right: true,
            },
            buttons: Buttons {
                b0: true,
                b1: false,
                b2: true,
            },
            serial: Serial {
                kobuki: SerialCounters {
                    connected: true,
                    frames: 1,
                    bad_checksum: 2,
                    skipped_bytes: 3,
                    malformed: 4,
                    reconnects: 5,
                },
                stargazer: SerialCounters {
                    frames: 9,
                    ..SerialCounters::default()
                },
                capture: Capture {
                    recording: true,
                    files: 3,
                    bytes: 1 << 33,
                    dropped: 11,
                },
            },
            timing: LoopTiming {
                period_us: Percentiles {
                    p50: 20_000,
                    p99: 20_500,
                    max: 21_000,
                },
                loop_us: Percentiles {
                    p50: 100,
                    p99: 300,
                    max: 900,
                },
            },
            learning: LearnState::Failed,
            model: ModelSummary {
                loaded: true,
                basis: Basis::Legendre,
                order: 4,
                reproduced: true,
                demo_cells: 38,
            },
            replans: 2,
            teleop_active: true,
        }
    }

    #[test]
    fn status_round_trips_every_field() {
        let s = busy_status();
        assert_eq!(Status::try_from(&StatusPayload::from(&s)), Ok(s));
        let d = Status::default();
        assert_eq!(Status::try_from(&StatusPayload::from(&d)), Ok(d));
    }

    #[test]
    fn unknown_codes_are_decode_errors_naming_the_field() {
        let mut p = StatusPayload::from(&busy_status());
        p.mode = 42;
        let e = Status::try_from(&p).unwrap_err();
        assert_eq!(e.field, "status.mode");
        assert!(e.problem.contains("42"));
        let mut p = StatusPayload::from(&busy_status());
        p.halt_reason = 250;
        assert_eq!(
            Status::try_from(&p).unwrap_err().field,
            "status.halt_reason"
        );
        // Any non-zero flag byte is "true", never undefined behaviour.
        p.halt_reason = 0;
        p.charging = 0xff;
        assert!(Status::try_from(&p).unwrap().charging);
    }

    #[test]
    fn every_enum_code_round_trips() {
        for m in Mode::ALL {
            assert_eq!(Mode::from_code(m.code()), Some(*m));
            assert_eq!(Mode::from_name(m.as_str()), Some(*m));
        }
        for e in ErrorCode::ALL {
            assert_ne!(e.code(), 0, "0 means accepted on the wire");
            assert_eq!(ErrorCode::from_code(e.code()), Some(*e));
        }
        for h in HaltReason::ALL {
            assert_ne!(h.code(), 0, "0 means no halt reason on the wire");
        }
    }

    #[test]
    fn a_full_100x100_plan_round_trips() {
        let all: Vec<Cell> = (0..100u16)
            .flat_map(|r| (0..100u16).map(move |c| Cell::new(c, r)))
            .collect();
        let plan = Plan {
            grid: Some(GridSize::new(100, 100)),
            revision: 3,
            path: all.clone(),
            blocked: vec![Cell::new(5, 6)],
            destination: Some(Cell::new(99, 99)),
            taught: all,
        };
        let mut p = boxed_default::<PlanPayload>();
        p.write(&plan).unwrap();
        assert_eq!(p.read(), Ok(plan));

        let too_many = Plan {
            path: vec![Cell::new(0, 0); MAX_CELLS + 1],
            ..Plan::default()
        };
        let e = p.write(&too_many).unwrap_err();
        assert!(e.0.contains("plan.path"), "{e}");
    }

    #[test]
    fn long_text_is_cut_at_a_character_boundary() {
        let text = "é".repeat(TEXT_CAPACITY); // 2 bytes each
        let mut p = boxed_default::<EventPayload>();
        p.write(&Event {
            uptime_ms: 1,
            kind: EventKind::Warning,
            text,
        });
        let e = p.read().unwrap();
        assert_eq!(e.text.len(), TEXT_CAPACITY);
        assert!(e.text.chars().all(|c| c == 'é'));
        let mut p = boxed_default::<EventPayload>();
        p.write(&Event {
            uptime_ms: 1,
            kind: EventKind::Warning,
            text: format!("a{}", "é".repeat(200)),
        });
        let t = p.read().unwrap().text;
        assert_eq!(
            t.len(),
            TEXT_CAPACITY - 1,
            "a 2-byte char straddling the end is dropped"
        );
    }

    #[test]
    fn progress_and_response_round_trip() {
        let lp = LearnProgress {
            stage: LearnStage::Solving,
            order: 3,
            iteration: 12,
            elapsed_ms: 1500,
            message: "order 3".into(),
        };
        let mut p = boxed_default::<LearnProgressPayload>();
        p.write(&lp);
        assert_eq!(p.read(), Ok(lp));
        for r in [
            Response::accepted("ok"),
            Response::rejected(ErrorCode::WrongMode, "not now"),
        ] {
            let mut p = boxed_default::<ControlResponsePayload>();
            p.write(&r);
            assert_eq!(p.read(), Ok(r));
        }
    }

    #[test]
    fn non_finite_teleop_is_refused() {
        let ok = TeleopPayload {
            v: 0.2,
            omega: -0.5,
            seq: 4,
        };
        assert_eq!(
            Teleop::try_from(&ok),
            Ok(Teleop {
                v: 0.2,
                omega: -0.5,
                seq: 4
            })
        );
        for bad in [
            TeleopPayload { v: f32::NAN, ..ok },
            TeleopPayload {
                omega: f32::INFINITY,
                ..ok
            },
        ] {
            assert!(Teleop::try_from(&bad).is_err());
        }
    }

    #[test]
    fn status_json_has_the_documented_shape() {
        let v = serde_json::to_value(busy_status()).unwrap();
        assert_eq!(v["mode"], "halted");
        assert_eq!(v["halt_reason"], "wheel_drop");
        assert_eq!(v["cell"], serde_json::json!([3, 9]));
        assert_eq!(v["serial"]["kobuki"]["bad_checksum"], 2);
        assert_eq!(v["timing"]["period_us"]["p99"], 20_500);
        assert_eq!(v["model"]["basis"], "legendre");
        let back: Status = serde_json::from_value(v).unwrap();
        assert_eq!(back, busy_status());
    }
}
