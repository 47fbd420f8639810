//! Route-preference learning, as a library that knows nothing of robots or ports.
//!
//! A grid over the arena, a demonstration cleaned into a cell path, a reward surface in a
//! Legendre (or indicator) basis learned by inverse reinforcement learning, and a planner
//! that follows the learned reward — also around newly blocked cells.

pub mod basis;
pub mod clean;
pub mod demo;
pub mod fig5;
pub mod grid;
pub mod learn;
pub mod lp;
pub mod model;
pub mod planner;
pub mod reward;
pub mod rng;
pub mod svg;
pub mod route;
pub mod synth;
