//! The mode machine of DESIGN.md as a pure state machine: `(state, event, now) → (state, actions)`.
//!
//! No I/O, no clock, no allocation per step: the shell feeds [`Event`]s with the time of the
//! frame and carries out the returned [`Actions`] in order. The rules (which event does what in
//! which mode, and why) are written out in `docs/modes.md`; the table-driven test in
//! `tests/control_mode_table.rs` pins every event in every mode.

mod actions;
mod blocked;
mod types;

use std::time::Duration;

pub use actions::{Actions, MAX_ACTIONS};
pub use blocked::BlockedSet;
pub use types::{
    Action, Command, Device, Event, HaltReason, Hazard, Hazards, LearnFailure, Mode,
    ModelLoadFailure, ModelSource, Notice, PlanFailure, Reject, Reply, Sound, Source, Stop,
};

use crate::control::geometry::Cell;
use crate::control::inputs::Button;

/// The mode machine.
#[derive(Debug, Clone)]
pub struct ModeMachine {
    mode: Mode,
    since: Duration,
    has_model: bool,
    learning_pending: bool,
    loading: bool,
    hazards: Hazards,
    /// B2 was pressed since the last halt: B0 may now reset.
    halt_acknowledged: bool,
    blocked: BlockedSet,
}

impl ModeMachine {
    /// A machine in Idle for an `nx × ny` grid, with every link (Kobuki stream, serial ports,
    /// localisation) counted as down until the shell reports it healthy — so nothing starts
    /// before the hardware has been seen. Allocates the blocked-cell set once, here.
    pub fn new(nx: u16, ny: u16, now: Duration) -> Self {
        Self {
            mode: Mode::Idle,
            since: now,
            has_model: false,
            learning_pending: false,
            loading: false,
            hazards: Hazards::UNKNOWN_LINKS,
            halt_acknowledged: false,
            blocked: BlockedSet::new(nx, ny),
        }
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// When the current mode was entered.
    pub fn since(&self) -> Duration {
        self.since
    }

    pub fn has_model(&self) -> bool {
        self.has_model
    }

    /// A learning run was started and has not reported back yet (possibly while halted).
    pub fn learning_pending(&self) -> bool {
        self.learning_pending
    }

    /// A `ctl load-model` was accepted and has not reported back yet.
    pub fn loading(&self) -> bool {
        self.loading
    }

    pub fn hazards(&self) -> Hazards {
        self.hazards
    }

    pub fn halt_acknowledged(&self) -> bool {
        self.halt_acknowledged
    }

    /// The blocked cells (by `ctl block` and by bumps): what the planner must avoid.
    pub fn blocked(&self) -> &BlockedSet {
        &self.blocked
    }

    pub fn is_blocked(&self, cell: Cell) -> bool {
        self.blocked.contains(cell)
    }

    /// Feeds one event at time `now`; returns what the shell must do, in order.
    pub fn step(&mut self, event: Event, now: Duration) -> Actions {
        let mut out = Actions::new();
        match event {
            Event::Button(b) => self.on_button(b, now, &mut out),
            Event::ModeSwitch { on: true } => {
                self.command(Command::Teach, Source::Switch, now, &mut out)
            }
            Event::ModeSwitch { on: false } => {
                // Turning the switch off only ends a teaching session; anywhere else it is the
                // switch catching up with a session ended by button or command.
                if self.mode == Mode::Teaching {
                    self.command(Command::Stop, Source::Switch, now, &mut out);
                }
            }
            Event::Command(c) => self.command(c, Source::Ctl, now, &mut out),
            Event::Hazard { hazard, active } => self.on_hazard(hazard, active, now, &mut out),
            Event::LearningFinished(r) => self.on_learning_finished(r, now, &mut out),
            Event::ModelLoaded(r) => self.on_model_loaded(r, now, &mut out),
            Event::GoalReached => {
                if self.mode == Mode::Driving {
                    out.push(Action::StopBase(Stop::Controlled));
                    out.push(Action::PlaySound(Sound::GoalReached));
                    out.push(Action::Publish(Notice::GoalReached));
                    self.set_mode(Mode::Ready, now, &mut out);
                }
            }
            Event::PlanFailed(p) => {
                if self.mode == Mode::Driving {
                    self.halt(HaltReason::NoPath(p), now, &mut out);
                }
            }
            Event::BumpBlocked { cell } => {
                if self.mode == Mode::Driving {
                    self.on_bump_blocked(cell, now, &mut out);
                }
            }
        }
        out
    }

    fn on_button(&mut self, b: Button, now: Duration, out: &mut Actions) {
        let src = Source::Button(b);
        let cmd = match (b, self.mode) {
            (Button::B0, Mode::Halted(_)) => Command::Reset,
            (Button::B0, Mode::Teaching) => Command::Stop,
            (Button::B0, _) => Command::Teach,
            (Button::B1, Mode::Driving) => Command::Stop,
            (Button::B1, _) => Command::Auto,
            (Button::B2, _) => Command::Halt,
        };
        self.command(cmd, src, now, out);
    }

    fn command(&mut self, cmd: Command, src: Source, now: Duration, out: &mut Actions) {
        let outcome = self.check(cmd, src);
        out.push(Action::Reply(Reply {
            source: src,
            command: cmd,
            outcome,
        }));
        if outcome.is_err() {
            if matches!(src, Source::Button(_) | Source::Switch) {
                out.push(Action::PlaySound(Sound::Error));
            }
            return;
        }
        match cmd {
            Command::Teach => {
                out.push(Action::StartRecording);
                out.push(Action::PlaySound(Sound::TeachStart));
                self.set_mode(Mode::Teaching, now, out);
            }
            Command::Stop if self.mode == Mode::Teaching => {
                out.push(Action::StopBase(Stop::Controlled));
                out.push(Action::StopRecording);
                out.push(Action::StartLearning);
                out.push(Action::PlaySound(Sound::TeachStop));
                self.learning_pending = true;
                self.set_mode(Mode::Learning, now, out);
            }
            Command::Stop => {
                // Driving (`check` allows nothing else).
                out.push(Action::StopBase(Stop::Controlled));
                self.set_mode(Mode::Ready, now, out);
            }
            Command::Auto => {
                out.push(Action::StartDriving);
                out.push(Action::PlaySound(Sound::DriveStart));
                self.set_mode(Mode::Driving, now, out);
            }
            Command::Halt => {
                self.halt(HaltReason::Operator, now, out);
                if src == Source::Button(Button::B2) {
                    self.halt_acknowledged = true;
                }
            }
            Command::Reset => {
                out.push(Action::PlaySound(Sound::Reset));
                let to = if self.learning_pending {
                    Mode::Learning
                } else if self.has_model {
                    Mode::Ready
                } else {
                    Mode::Idle
                };
                self.set_mode(to, now, out);
            }
            Command::Block(c) => {
                self.blocked.insert(c);
                out.push(Action::MarkBlocked(c));
                out.push(Action::Publish(Notice::CellBlocked(c)));
                if self.mode == Mode::Driving {
                    out.push(Action::Replan);
                }
            }
            Command::Unblock(c) => {
                self.blocked.remove(c);
                out.push(Action::Unblock(c));
                out.push(Action::Publish(Notice::CellUnblocked(c)));
                if self.mode == Mode::Driving {
                    out.push(Action::Replan);
                }
            }
            Command::LoadModel => {
                self.loading = true;
                out.push(Action::LoadModel);
            }
        }
    }

    /// Whether `cmd` from `src` is allowed now, and if not, why.
    fn check(&self, cmd: Command, src: Source) -> Result<(), Reject> {
        use Mode::*;
        let mode = self.mode;
        let start_gate = || {
            if self.loading {
                Err(Reject::LoadInProgress)
            } else if let Some(h) = self.hazards.iter().next() {
                Err(Reject::Hazard(h))
            } else {
                Ok(())
            }
        };
        match cmd {
            Command::Teach => match mode {
                Idle | Ready => start_gate(),
                Teaching => Err(Reject::AlreadyTeaching),
                Learning | Driving | Halted(_) => Err(Reject::Busy(mode)),
            },
            Command::Stop => match mode {
                Teaching | Driving => Ok(()),
                Idle | Ready => Err(Reject::NothingToStop),
                Learning => Err(Reject::LearningNotCancellable),
                Halted(_) => Err(Reject::Busy(mode)),
            },
            Command::Auto => match mode {
                Ready => start_gate(),
                Idle => Err(Reject::NoModel),
                Driving => Err(Reject::AlreadyDriving),
                Teaching | Learning | Halted(_) => Err(Reject::Busy(mode)),
            },
            Command::Halt => Ok(()),
            Command::Reset => match mode {
                Halted(_) => {
                    if src == Source::Button(Button::B0) && !self.halt_acknowledged {
                        Err(Reject::NeedAcknowledge)
                    } else if let Some(h) = self.hazards.first_blocking_reset() {
                        Err(Reject::CausePersists(h))
                    } else {
                        Ok(())
                    }
                }
                _ => Err(Reject::NotHalted),
            },
            Command::Block(c) => {
                if !self.blocked.in_grid(c) {
                    Err(Reject::OutsideGrid(c))
                } else if self.blocked.contains(c) {
                    Err(Reject::AlreadyBlocked(c))
                } else {
                    Ok(())
                }
            }
            Command::Unblock(c) => {
                if !self.blocked.in_grid(c) {
                    Err(Reject::OutsideGrid(c))
                } else if !self.blocked.contains(c) {
                    Err(Reject::NotBlocked(c))
                } else {
                    Ok(())
                }
            }
            Command::LoadModel => match mode {
                Teaching | Learning | Driving => Err(Reject::Busy(mode)),
                Idle | Ready | Halted(_) if self.loading => Err(Reject::LoadInProgress),
                Idle | Ready | Halted(_) => Ok(()),
            },
        }
    }

    fn on_hazard(&mut self, h: Hazard, active: bool, now: Duration, out: &mut Actions) {
        if self.hazards.contains(h) == active {
            return; // a repeat of the current level
        }
        if !active {
            self.hazards.remove(h);
            out.push(Action::Publish(Notice::HazardCleared(h)));
            return;
        }
        self.hazards.insert(h);
        out.push(Action::Publish(Notice::HazardRaised(h)));
        match (h, self.mode) {
            (_, Mode::Halted(_)) => {}
            // In Driving a bump is an obstacle to plan around, not a halt.
            (Hazard::Bumper, Mode::Driving) => out.push(Action::Bump),
            // Localisation only matters while the pose is used (recorded or followed); elsewhere
            // the hazard gates starting teaching and driving.
            (Hazard::LocalisationLost, Mode::Idle | Mode::Ready | Mode::Learning) => {}
            _ => self.halt(HaltReason::Hazard(h), now, out),
        }
    }

    fn on_learning_finished(
        &mut self,
        r: Result<(), LearnFailure>,
        now: Duration,
        out: &mut Actions,
    ) {
        if !self.learning_pending {
            return; // stale: nothing was learning
        }
        self.learning_pending = false;
        match r {
            Ok(()) => {
                self.has_model = true;
                out.push(Action::AdoptModel(ModelSource::Learned));
                out.push(Action::Publish(Notice::ModelAdopted(ModelSource::Learned)));
                out.push(Action::PlaySound(Sound::LearnOk));
                if self.mode == Mode::Learning {
                    self.set_mode(Mode::Ready, now, out);
                }
            }
            Err(f) => {
                out.push(Action::Publish(Notice::LearningFailed(f)));
                out.push(Action::PlaySound(Sound::Error));
                if self.mode == Mode::Learning {
                    let to = if self.has_model {
                        Mode::Ready
                    } else {
                        Mode::Idle
                    };
                    self.set_mode(to, now, out);
                }
            }
        }
    }

    fn on_model_loaded(
        &mut self,
        r: Result<(), ModelLoadFailure>,
        now: Duration,
        out: &mut Actions,
    ) {
        self.loading = false;
        match r {
            Ok(()) => {
                self.has_model = true;
                out.push(Action::AdoptModel(ModelSource::Loaded));
                out.push(Action::Publish(Notice::ModelAdopted(ModelSource::Loaded)));
                if self.mode == Mode::Idle {
                    self.set_mode(Mode::Ready, now, out);
                }
            }
            Err(f) => out.push(Action::Publish(Notice::ModelLoadFailed(f))),
        }
    }

    fn on_bump_blocked(&mut self, cell: Option<Cell>, now: Duration, out: &mut Actions) {
        match cell {
            Some(c) if self.blocked.in_grid(c) => {
                if !self.blocked.contains(c) {
                    self.blocked.insert(c);
                    out.push(Action::MarkBlocked(c));
                    out.push(Action::Publish(Notice::CellBlocked(c)));
                }
                out.push(Action::Replan);
            }
            // Nothing to block: a re-plan would lead into the same obstacle again.
            _ => self.halt(HaltReason::Obstructed, now, out),
        }
    }

    fn halt(&mut self, reason: HaltReason, now: Duration, out: &mut Actions) {
        if self.mode.is_halted() {
            return; // the first reason stays
        }
        out.push(Action::StopBase(Stop::Immediate));
        if self.mode == Mode::Teaching {
            out.push(Action::StopRecording);
        }
        out.push(Action::PlaySound(Sound::Halt));
        self.halt_acknowledged = false;
        self.set_mode(Mode::Halted(reason), now, out);
    }

    fn set_mode(&mut self, to: Mode, now: Duration, out: &mut Actions) {
        let from = self.mode;
        self.mode = to;
        self.since = now;
        out.push(Action::Publish(Notice::ModeChanged { from, to }));
    }
}
