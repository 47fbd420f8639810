//! Localisation: StarGazer frames and odometry fused into a robot pose in the arena frame.
//!
//! Pure and allocation-free per update: the daemon calls [`Localizer::predict`] on every Kobuki
//! frame and [`Localizer::observe`] on every StarGazer frame from its control thread, with the
//! time as an input. The conventions, gates and tuning are described in `docs/localisation.md`.
//!
//! - [`map`]: landmark ID → world pose, validated.
//! - [`sensor`]: sighting → sensor pose → robot pose (angle sign, mount offset), its inverse, and
//!   surveying a landmark from a two-landmark frame.
//! - [`calibrate`]: mount offset from a spin in place and mount yaw from a straight drive.
//! - [`Localizer`]: the outlier defences and the EKF fusion.

pub mod calibrate;
mod config;
mod ekf;
mod gates;
pub mod geometry;
mod input;
mod localizer;
pub mod map;
pub mod sensor;
mod status;

pub use config::{ConfigError, LocalizerConfig};
pub use geometry::Pose2;
pub use input::{Odometry, Sighting, StarGazerObservation};
pub use localizer::Localizer;
pub use map::{LandmarkEntry, LandmarkMap, MapError};
pub use sensor::{AngleSign, Mount, SensorGeometry};
pub use status::{
    Counters, Estimate, FixOutcome, LocalisationState, OdometryOutcome, RejectReason,
};
