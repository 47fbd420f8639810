//! Conversions at the boundaries between the cores' types: control ↔ diagnostics wire types,
//! control ↔ learner cells, decoded StarGazer results → localiser observations.

use crate::control::mode::{Command, HaltReason, Hazard, Mode, PlanFailure, Reject};
use crate::control::{self, Cell};
use crate::diag;
use crate::learn::grid::Cell as LearnCell;
use crate::localize::{LocalisationState, Sighting, StarGazerObservation};
use crate::stargazer::{Landmark, Reply};

pub fn mode(m: Mode) -> diag::Mode {
    match m {
        Mode::Idle => diag::Mode::Idle,
        Mode::Teaching => diag::Mode::Teaching,
        Mode::Learning => diag::Mode::Learning,
        Mode::Ready => diag::Mode::Ready,
        Mode::Driving => diag::Mode::Driving,
        Mode::Halted(_) => diag::Mode::Halted,
    }
}

/// The wire's halt reasons are coarser than the machine's; the event stream carries the
/// machine's own text and code.
pub fn halt_reason(r: HaltReason) -> diag::HaltReason {
    match r {
        HaltReason::Operator => diag::HaltReason::Operator,
        HaltReason::Hazard(Hazard::Bumper) => diag::HaltReason::Bumper,
        HaltReason::Hazard(Hazard::Cliff) => diag::HaltReason::Cliff,
        HaltReason::Hazard(Hazard::WheelDrop) => diag::HaltReason::WheelDrop,
        HaltReason::Hazard(Hazard::KobukiStreamLost) => diag::HaltReason::KobukiStreamLost,
        HaltReason::Hazard(Hazard::SerialLost(_)) => diag::HaltReason::SerialLoss,
        HaltReason::Hazard(Hazard::LocalisationLost) => diag::HaltReason::LocalisationLost,
        HaltReason::NoPath(PlanFailure::Unreachable) => diag::HaltReason::DestinationUnreachable,
        HaltReason::NoPath(_) | HaltReason::Obstructed => diag::HaltReason::Fault,
    }
}

pub fn pose_quality(state: Option<LocalisationState>) -> diag::PoseQuality {
    match state {
        None => diag::PoseQuality::Unknown,
        Some(LocalisationState::NotLocalised) => diag::PoseQuality::Odometry,
        Some(LocalisationState::Localised) => diag::PoseQuality::Fused,
        Some(LocalisationState::Lost) => diag::PoseQuality::Lost,
    }
}

pub fn cell_to_diag(c: Cell) -> diag::Cell {
    diag::Cell::new(c.col, c.row)
}

pub fn cell_from_diag(c: diag::Cell) -> Cell {
    Cell::new(c.col, c.row)
}

pub fn cell_to_learn(c: Cell) -> LearnCell {
    LearnCell::new(u32::from(c.col), u32::from(c.row))
}

/// `None` for a learner cell beyond the control grid's `u16` range (a model for another grid).
pub fn cell_from_learn(c: LearnCell) -> Option<Cell> {
    Some(Cell::new(
        u16::try_from(c.col).ok()?,
        u16::try_from(c.row).ok()?,
    ))
}

/// A validated control request as a mode-machine command (`Status` is answered by the ipc
/// thread itself, so it has none).
pub fn command(r: &diag::Request) -> Option<Command> {
    Some(match r {
        // Answered by the ipc thread itself.
        diag::Request::Status | diag::Request::CaptureOn | diag::Request::CaptureOff => {
            return None;
        }
        diag::Request::Teach => Command::Teach,
        diag::Request::Stop => Command::Stop,
        diag::Request::Auto => Command::Auto,
        diag::Request::Halt => Command::Halt,
        diag::Request::Reset => Command::Reset,
        diag::Request::Block(c) => Command::Block(cell_from_diag(*c)),
        diag::Request::Unblock(c) => Command::Unblock(cell_from_diag(*c)),
        diag::Request::LoadModel(_) => Command::LoadModel,
    })
}

/// The wire error code of a refusal (the machine's own stable code is in the message).
pub fn reject_code(r: Reject) -> diag::ErrorCode {
    match r {
        Reject::OutsideGrid(_) => diag::ErrorCode::CellOutOfGrid,
        Reject::LoadInProgress => diag::ErrorCode::Busy,
        _ => diag::ErrorCode::WrongMode,
    }
}

fn sighting(l: &Landmark) -> Sighting {
    Sighting {
        id: l.id,
        angle_deg: l.angle_deg.to_f64(),
        x_cm: l.x_cm.to_f64(),
        y_cm: l.y_cm.to_f64(),
        // The oldest dialect has no height; the localiser does not use it for the pose.
        z_cm: l.z_cm.map_or(0.0, |z| z.to_f64()),
    }
}

/// A StarGazer result as a localiser observation; `None` for replies that are not results.
pub fn observation(r: &Reply) -> Option<StarGazerObservation> {
    match r {
        Reply::Pose(p) => Some(StarGazerObservation::Landmarks([
            Some(sighting(&p.first)),
            p.second.as_ref().map(sighting),
        ])),
        Reply::DeadZone(_) => Some(StarGazerObservation::DeadZone),
        _ => None,
    }
}

/// The control grid's size on the wire.
pub fn grid_size(g: &control::Grid) -> diag::GridSize {
    diag::GridSize::new(g.nx(), g.ny())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stargazer::ReplyDecoder;

    #[test]
    fn a_two_landmark_result_becomes_two_sightings() {
        let mut d = ReplyDecoder::new();
        let mut bytes: &[u8] = b"~^248|-175.91|+98.74|+7.10|182.39|370|+10.00|-1.00|+2.00|182.00`";
        let r = d.poll(&mut bytes).unwrap();
        let Some(StarGazerObservation::Landmarks([Some(a), Some(b)])) = observation(&r) else {
            panic!("{r:?}");
        };
        assert_eq!((a.id, a.angle_deg, a.x_cm), (48, -175.91, 98.74));
        assert_eq!((b.id, b.x_cm, b.y_cm, b.z_cm), (370, -1.0, 2.0, 182.0));
        let mut dz: &[u8] = b"~*DeadZone`";
        let r = d.poll(&mut dz).unwrap();
        assert_eq!(observation(&r), Some(StarGazerObservation::DeadZone));
    }

    #[test]
    fn cells_convert_both_ways_and_refuse_what_does_not_fit() {
        let c = Cell::new(3, 9);
        assert_eq!(cell_from_learn(cell_to_learn(c)), Some(c));
        assert_eq!(cell_from_learn(LearnCell::new(70_000, 1)), None);
        assert_eq!(cell_from_diag(cell_to_diag(c)), c);
    }
}
