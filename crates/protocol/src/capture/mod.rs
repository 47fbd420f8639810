//! Serial captures: one documented binary format for the raw traffic of both devices, with
//! monotonic timestamps, direction and device; a [`Recorder`], a [`Reader`] and a [`Replayer`]
//! that feeds a capture through exactly the decoders the daemon runs. The layout is in
//! [`format`](mod@format) and `docs/protocols.md`.

pub mod format;
mod reader;
mod recorder;
mod replay;

pub use format::{
    Device, HEADER_LEN, Header, MAGIC, RECORD_HEADER_LEN, Record, RecordKind, VERSION, is_capture,
};
pub use reader::{CaptureError, CaptureErrorKind, Reader};
pub use recorder::Recorder;
pub use replay::{Decoded, Finish, Replay, Replayer};
