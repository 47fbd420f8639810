//! One module per subcommand: its arguments (`Args`) and its `run`.

pub mod bench;
pub mod ctl;
pub mod decode;
pub mod diag;
pub mod learn;
pub mod plan;
pub mod plot;
pub mod run;
pub mod sim;
pub mod teleop;

/// Exit codes shared by the commands (DESIGN.md contracts).
pub mod exit {
    /// `ctl`: the daemon refused the request (its answer says why).
    pub const REJECTED: u8 = 1;
    /// Bad input: a file, argument or value that cannot be used; the message names it.
    pub const BAD_INPUT: u8 = 2;
    /// `learn`: the learned policy does not reproduce the demonstration (model still written).
    pub const NOT_REPRODUCED: u8 = 3;
    /// `plan`: the destination cannot be reached.
    pub const UNREACHABLE: u8 = 4;
    /// `ctl`, `diag`, `teleop`: no daemon reachable, or no answer in time (EX_UNAVAILABLE).
    pub const UNAVAILABLE: u8 = 69;
    /// A configuration that is refused at start (sysexits EX_CONFIG).
    pub const CONFIG: u8 = 78;
}
