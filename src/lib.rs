//! apprentice: a real-time daemon that learns a person's route preference from one
//! demonstration and drives it on a Kobuki base localised by a StarGazer.
//!
//! Sans-IO cores (codecs in `apprentice-protocol`, the learner in `apprentice-learn`, the
//! mode machine and executor in [`control`]) and a thin I/O shell ([`daemon`]).

pub use apprentice_learn as learn;
pub use apprentice_protocol::{capture, kobuki, stargazer};

pub mod config;
pub mod control;
pub mod daemon;
pub mod diag;
pub mod localize;
pub mod sim;
