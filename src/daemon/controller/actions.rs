//! Carrying out the mode machine's actions, and feeding it the workers' results.

use std::sync::mpsc::TrySendError;
use std::time::Duration;

use super::{Controller, Learning};
use crate::control::Velocity;
use crate::control::mode::{
    Action, Event, LearnFailure, Mode, ModelLoadFailure, ModelSource, Notice, PlanFailure, Source,
    Stop,
};
use crate::daemon::messages::{
    ControlEvent, LearnerMsg, PlannerMsg, RecorderMsg, ToIpc, WorkerReply,
};
use crate::kobuki::SoundSequence;

impl Controller {
    /// Feeds one event to the machine and carries out its actions in order.
    pub(super) fn step(&mut self, event: Event, now: Duration) {
        let before = self.machine.mode();
        let actions = self.machine.step(event, now);
        if let Mode::Halted(reason) = self.machine.mode()
            && !matches!(before, Mode::Halted(_))
        {
            // The machine's `operator` covers B2 and `ctl halt`; the status tells them apart.
            self.halted_by_button = reason == crate::control::mode::HaltReason::Operator
                && matches!(event, Event::Button(_));
        }
        for a in actions.iter() {
            self.act(a, &actions, now);
        }
    }

    fn act(&mut self, a: Action, all: &crate::control::Actions, now: Duration) {
        match a {
            Action::Reply(r) => match (r.source, self.current_request) {
                (Source::Ctl, Some(id)) => {
                    if self
                        .links
                        .ipc
                        .try_send(ToIpc::Reply { id, reply: r })
                        .is_err()
                    {
                        // The ipc thread answers `internal` for a request it never hears of.
                        self.dropped.ipc += 1;
                    }
                }
                _ => self.emit(ControlEvent::Input(r)),
            },
            Action::StartRecording => {
                self.recording = true;
                self.record_started = now;
                self.next_record = now;
                self.dropped.samples = 0;
                if self.links.recorder.try_send(RecorderMsg::Start).is_err() {
                    self.dropped.samples += 1;
                }
            }
            Action::StopRecording => {
                self.recording = false;
                if self.dropped.samples > 0 {
                    self.emit(ControlEvent::SamplesDropped(self.dropped.samples));
                }
                // Teaching → Learning: the recorder closes the file, then hands it to the
                // learner, so learning never starts on a file still being written.
                let learn = all.contains(&Action::StartLearning);
                if self
                    .links
                    .recorder
                    .try_send(RecorderMsg::Stop { learn })
                    .is_err()
                    && learn
                {
                    self.step(Event::LearningFinished(Err(LearnFailure::Io)), now);
                }
            }
            Action::StartLearning => self.learning = Learning::Running,
            Action::AdoptModel(source) => {
                let info = match source {
                    ModelSource::Learned => self.pending_learned.take(),
                    ModelSource::Loaded => self.pending_loaded.take(),
                };
                if info.is_some() {
                    self.model = info;
                }
                self.send_planner(PlannerMsg::Adopt(source));
            }
            Action::LoadModel => {
                if self
                    .links
                    .learner
                    .try_send(LearnerMsg::LoadStashed)
                    .is_err()
                {
                    self.step(Event::ModelLoaded(Err(ModelLoadFailure::Io)), now);
                }
            }
            Action::PlaySound(s) => {
                self.pending_sound = Some(SoundSequence::from_code(s.kobuki_sequence()));
                self.emit(ControlEvent::Sound(s));
            }
            Action::StartDriving => {
                self.replans = 0;
                self.request_plan(now, false);
            }
            Action::Bump => {
                let pose = self.pose(now);
                self.executor.bump(&pose, now);
                let at = self.grid.cell_of(pose.x, pose.y);
                self.emit(ControlEvent::Bumped { at });
            }
            Action::MarkBlocked(c) => {
                self.executor.block(c);
                self.send_planner(PlannerMsg::Block(c));
            }
            Action::Unblock(c) => self.send_planner(PlannerMsg::Unblock(c)),
            Action::Replan => {
                self.replans += 1;
                self.request_plan(now, true);
            }
            Action::StopBase(Stop::Controlled) => {
                self.executor.stop();
                // The relay ramps down with the deadman deceleration from here.
                self.relay.reset();
                self.awaited_plan = None;
                self.plan_wanted = false;
            }
            Action::StopBase(Stop::Immediate) => {
                self.executor.halt();
                self.relay.halt();
                self.awaited_plan = None;
                self.plan_wanted = false;
            }
            Action::Publish(n) => {
                if let Notice::ModeChanged { from, to } = n
                    && !from.allows_teleop()
                    && to.allows_teleop()
                {
                    // A command sent before teleop was allowed again is not obeyed.
                    self.relay.reset();
                }
                self.emit(ControlEvent::Notice(n));
            }
        }
    }

    fn send_planner(&mut self, m: PlannerMsg) {
        if self.links.planner.try_send(m).is_err() {
            self.dropped.planner += 1;
        }
    }

    /// Asks the planner for a path from the robot's cell around the blocked cells.
    fn request_plan(&mut self, now: Duration, replan: bool) {
        let pose = self.pose(now);
        let Some(start) = self.grid.cell_of(pose.x, pose.y) else {
            self.step(Event::PlanFailed(PlanFailure::StartOutsideGrid), now);
            return;
        };
        let Some(mut path) = self.plan_buffers.iter_mut().find_map(Option::take) else {
            self.plan_wanted = true;
            return;
        };
        path.clear();
        self.next_plan_id = self.next_plan_id.wrapping_add(1);
        let id = self.next_plan_id;
        match self
            .links
            .planner
            .try_send(PlannerMsg::Plan { id, start, path })
        {
            Ok(()) => {
                self.awaited_plan = Some(id);
                self.plan_wanted = false;
                self.emit(ControlEvent::PlanRequested { start, replan });
            }
            Err(TrySendError::Full(m) | TrySendError::Disconnected(m)) => {
                self.dropped.planner += 1;
                if let PlannerMsg::Plan { path, .. } = m {
                    self.return_buffer(path);
                }
                self.step(Event::PlanFailed(PlanFailure::NoModel), now);
            }
        }
    }

    fn return_buffer(&mut self, path: Vec<crate::control::Cell>) {
        if let Some(slot) = self.plan_buffers.iter_mut().find(|s| s.is_none()) {
            *slot = Some(path);
        }
    }

    /// A result from the learner, the loader or the planner.
    pub(super) fn on_worker(&mut self, r: WorkerReply, now: Duration) {
        match r {
            WorkerReply::LearningFinished(result) => {
                self.learning = if result.is_ok() {
                    Learning::Succeeded
                } else {
                    Learning::Failed
                };
                if let Ok(info) = result {
                    self.pending_learned = Some(info);
                }
                self.step(Event::LearningFinished(result.map(|_| ())), now);
            }
            WorkerReply::ModelLoaded(result) => {
                if let Ok(info) = result {
                    self.pending_loaded = Some(info);
                }
                self.step(Event::ModelLoaded(result.map(|_| ())), now);
            }
            WorkerReply::Planned { id, path, result } => {
                let current = self.awaited_plan == Some(id) && self.mode() == Mode::Driving;
                if current {
                    self.awaited_plan = None;
                    match result {
                        Ok(()) => {
                            if let Err(e) = self.executor.set_path(&path) {
                                use crate::control::executor::PathError;
                                // While backing off, the bump's own re-plan follows.
                                if e != PathError::BackingOff {
                                    self.emit(ControlEvent::PathRefused);
                                    self.step(Event::PlanFailed(PlanFailure::Unreachable), now);
                                }
                            }
                        }
                        Err(f) => self.step(Event::PlanFailed(f), now),
                    }
                }
                self.return_buffer(path);
                if self.plan_wanted && self.mode() == Mode::Driving {
                    self.request_plan(now, true);
                }
            }
        }
    }

    /// Whether the base is being commanded to move.
    pub fn moving(&self) -> bool {
        self.executor.last_command() != Velocity::ZERO
    }
}
