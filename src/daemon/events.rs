//! Words for what the control thread reports: each [`ControlEvent`] becomes an event kind, a
//! line of text and a log level. Formatting happens here, on the ipc thread, never on the
//! control thread.

use crate::control::mode::{Command, Mode, Notice, Reply, Source};
use crate::diag::EventKind;

use super::messages::ControlEvent;

/// How loud a line is in the log.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    Debug,
    Info,
    Warn,
}

pub struct Described {
    pub kind: EventKind,
    pub text: String,
    pub level: Level,
}

fn d(kind: EventKind, level: Level, text: String) -> Option<Described> {
    Some(Described { kind, text, level })
}

fn source(s: Source) -> String {
    match s {
        Source::Button(b) => format!("button {}", b.name()),
        Source::Switch => "the mode switch".to_owned(),
        Source::Ctl => "ctl".to_owned(),
    }
}

/// What an accepted command did, for a person.
pub fn accepted(c: Command) -> String {
    match c {
        Command::Teach => {
            "teaching: drive the route, then stop (B0 or `apprentice ctl stop`)".into()
        }
        Command::Stop => "stopped".into(),
        Command::Auto => "driving the learned route".into(),
        Command::Halt => "halted".into(),
        Command::Reset => "reset".into(),
        Command::Block(cell) => format!("cell {cell} blocked"),
        Command::Unblock(cell) => format!("cell {cell} unblocked"),
        Command::LoadModel => "loading the model".into(),
    }
}

fn input(r: &Reply) -> Option<Described> {
    match r.outcome {
        Ok(()) => d(
            EventKind::Control,
            Level::Info,
            format!("{}: {}", source(r.source), r.command.name()),
        ),
        Err(why) => d(
            EventKind::Warning,
            Level::Warn,
            format!(
                "{} ({}) refused: {why} [{}]",
                source(r.source),
                r.command.name(),
                why.code()
            ),
        ),
    }
}

fn notice(n: &Notice) -> Option<Described> {
    match *n {
        Notice::ModeChanged { from, to } => match to {
            Mode::Halted(reason) => d(
                EventKind::Halt,
                Level::Warn,
                format!("halted: {reason} [{}] (was {from})", reason.code()),
            ),
            _ => d(EventKind::Mode, Level::Info, format!("mode {from} → {to}")),
        },
        Notice::HazardRaised(h) => d(
            EventKind::Warning,
            Level::Warn,
            format!("{h} [{}]", h.code()),
        ),
        Notice::HazardCleared(h) => d(EventKind::Info, Level::Info, format!("cleared: {h}")),
        Notice::CellBlocked(c) => d(EventKind::Block, Level::Info, format!("cell {c} blocked")),
        Notice::CellUnblocked(c) => d(EventKind::Block, Level::Info, format!("cell {c} unblocked")),
        Notice::LearningFailed(f) => d(
            EventKind::Learn,
            Level::Warn,
            format!(
                "learning failed: {f} [{}]; the previous model stays",
                f.code()
            ),
        ),
        Notice::ModelAdopted(src) => d(
            EventKind::Model,
            Level::Info,
            format!(
                "model adopted ({})",
                match src {
                    crate::control::mode::ModelSource::Learned => "learned",
                    crate::control::mode::ModelSource::Loaded => "loaded",
                }
            ),
        ),
        Notice::ModelLoadFailed(f) => d(
            EventKind::Error,
            Level::Warn,
            format!("model not loaded: {f} [{}]", f.code()),
        ),
        Notice::GoalReached => d(EventKind::Info, Level::Info, "destination reached".into()),
    }
}

/// The event, or `None` for ones not worth publishing.
pub fn describe(e: &ControlEvent) -> Option<Described> {
    match e {
        ControlEvent::Notice(n) => notice(n),
        ControlEvent::Input(r) => input(r),
        ControlEvent::SerialOpened(dev) => d(
            EventKind::Serial,
            Level::Info,
            format!("{} port open", dev.name()),
        ),
        ControlEvent::SerialLost(dev, kind) => d(
            EventKind::Serial,
            Level::Warn,
            format!("{} port lost ({kind}); reconnecting", dev.name()),
        ),
        // The control thread sends a text with the OS's reason alongside.
        ControlEvent::SerialOpenFailed { .. } => None,
        ControlEvent::StarGazerRunning => d(
            EventKind::Serial,
            Level::Info,
            "StarGazer calculating (CalcStart acknowledged)".into(),
        ),
        ControlEvent::StarGazerNoAck => d(
            EventKind::Serial,
            Level::Warn,
            "StarGazer did not acknowledge a command; starting its session over".into(),
        ),
        ControlEvent::PlanRequested { start, replan } => d(
            EventKind::Replan,
            Level::Info,
            format!(
                "{} from cell {start}",
                if *replan { "re-planning" } else { "planning" }
            ),
        ),
        ControlEvent::Bumped { at } => d(
            EventKind::Bump,
            Level::Warn,
            match at {
                Some(c) => {
                    format!("bump in cell {c}: stopped, backing off to block the cell ahead")
                }
                None => "bump: stopped, backing off to block the cell ahead".into(),
            },
        ),
        ControlEvent::PathRefused => d(
            EventKind::Error,
            Level::Warn,
            "the executor refused the planned path".into(),
        ),
        ControlEvent::SamplesDropped(n) => d(
            EventKind::Warning,
            Level::Warn,
            format!("{n} demonstration samples lost: the recorder fell behind"),
        ),
        ControlEvent::Sound(s) => d(EventKind::Info, Level::Debug, format!("sound {s:?}")),
        ControlEvent::ShuttingDown => d(EventKind::Info, Level::Info, "shutting down".into()),
    }
}
