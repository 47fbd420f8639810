//! The Kobuki base: serial framing, feedback and commands in both directions, kinematics.
//!
//! Host side (the daemon's control loop, allocation-free):
//! ```
//! use apprentice_protocol::kobuki::{BaseControl, Command, FeedbackDecoder, GyroHeading, Odometry};
//! let mut decoder = FeedbackDecoder::new();
//! let mut odometry = Odometry::new();
//! let mut gyro = GyroHeading::new();
//! # let bytes: &[u8] = &[];
//! let mut rest = bytes; // whatever the port returned, in any chunking
//! while let Some(fb) = decoder.poll(&mut rest) {
//!     let heading = fb.inertial.map(|i| gyro.update(i.angle));
//!     if let Some(basic) = fb.basic {
//!         odometry.update(basic.left_encoder, basic.right_encoder, heading);
//!     }
//!     let reply = Command::BaseControl(BaseControl::from_twist(0.2, 0.1)).to_frame();
//!     // write reply.as_bytes() to the port
//! #   let _ = reply;
//! }
//! ```
//! Device side (the simulated base): [`Feedback::encode`] / [`Feedback::to_frame`] and the
//! [`CommandDecoder`].

mod command;
mod decoder;
mod drive;
mod feedback;
mod flags;
mod frame;
mod framer;
mod odometry;

pub use command::{
    BaseControl, Command, GpOutput, Led, Rail, RequestExtra, Sound, SoundSequence, id as command_id,
};
pub use decoder::{CommandDecoder, Commands, FeedbackDecoder, Feedbacks, Stats};
pub use drive::{
    M_PER_TICK, MAX_SPEED_M_S, MAX_TURN_RAD_S, RAD_PER_TICK, TICKS_PER_REV, WHEEL_RADIUS_M,
    WHEELBASE_M,
};
pub use feedback::{
    BasicSensor, CliffAdc, ControllerGain, Current, DockingIr, Feedback, GpInput, Inertial,
    Malformed, PayloadReport, RawGyro, Udid, Version, id as feedback_id,
};
pub use flags::{Bumper, Buttons, ChargeState, Charger, Cliff, Overcurrent, WheelDrop};
pub use frame::{
    FrameBuf, FrameWriter, HEADER_0, HEADER_1, MAX_FRAME, MAX_PAYLOAD, MIN_PAYLOAD, SubPayload,
    SubPayloads, checksum, is_well_formed, sub_payloads,
};
pub use framer::{Framer, FramerStats};
pub use odometry::{GyroHeading, Odometry, OdometryUpdate, Pose2, tick_delta, wrap_angle};
