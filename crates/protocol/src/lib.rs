//! Pure protocol code for the robot's two serial devices and the capture format that records them.
//!
//! Bytes in, frames out; commands in, bytes out. No I/O, no clock, no threads and no allocation per
//! frame, so the same code decodes a live port, a replayed capture and fuzz input, and runs on the
//! daemon's hard control loop.
//!
//! - [`kobuki`]: the Kobuki base — streaming `AA 55` framer, every feedback sub-payload and every
//!   command in both directions (host and device side), `(v, ω)` → Base Control, odometry and gyro
//!   heading.
//! - [`stargazer`]: the Hagisonic StarGazer — streaming `~…`` framer, the three result dialects,
//!   DeadZone, acks, values and messages in both directions, and the command session as a state
//!   machine with injected time.
//! - [`capture`]: the serial capture file format, its recorder, reader and a replayer that feeds a
//!   capture through exactly the decoders the daemon runs.
//!
//! Encoders write into a caller's buffer (`encode(&self, &mut [u8]) -> Result<usize, EncodeError>`)
//! or into a fixed-size stack buffer (`to_frame()`); neither allocates.

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod capture;
pub mod kobuki;
pub mod stargazer;
mod wire;

pub use wire::EncodeError;
