//! What the localiser reports: the estimate, its state, the outcome of each input and the counters.

use std::time::Duration;

use super::geometry::{Mat3, Pose2};

/// Whether the pose can be trusted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LocalisationState {
    /// No fix accepted yet (the pose is the prior, or the origin).
    NotLocalised,
    /// A trusted fix within `lost_after`.
    Localised,
    /// Was localised, but no trusted fix for longer than `lost_after`; the pose is dead reckoning.
    Lost,
}

/// The fused pose at a given time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Robot pose in the arena frame (metres, radians in (−π, π]).
    pub pose: Pose2,
    /// Covariance of (x, y, θ).
    pub covariance: Mat3,
    pub state: LocalisationState,
    /// 1σ of the position along the worst direction (major semi-axis of the error ellipse), m.
    pub position_sigma: f64,
    /// 1σ of the heading, rad.
    pub heading_sigma: f64,
    /// A display figure in [0, 1]: 0 unless localised, 1 when the position is known at least as
    /// well as one fix measures it, falling as `fix_sigma_xy / position_sigma` beyond.
    pub quality: f64,
    /// Time since the last trusted fix (None before the first).
    pub since_fix: Option<Duration>,
}

/// Why a StarGazer frame was not used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RejectReason {
    /// A value NaN, infinite or out of any sensor's range, or a frame without landmarks.
    Malformed,
    /// No usable landmark: every ID is unmapped.
    UnknownId,
    /// The landmark only just came into view (new ID or after a dead zone).
    Settling,
    /// Two landmarks in one frame give different poses and neither can be told right.
    PairDisagreement,
    /// Implies a speed or turn rate the robot cannot reach since the last trusted fix.
    Speed,
    /// Too far from the odometry prediction given the covariance.
    Innovation,
}

/// What one StarGazer frame did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FixOutcome {
    /// Fused into the estimate; `landmarks` is how many sightings it was built from (1 or 2).
    Accepted {
        landmarks: u8,
    },
    /// Without a prior: a consistent fix collected toward initialisation (`consistent` so far).
    Initialising {
        consistent: u32,
    },
    /// Without a prior: enough consistent fixes; the filter starts from this one.
    Initialised,
    /// Rejected by a gate, but it completed a run of consistent rejected fixes: the filter was
    /// re-initialised on it (kidnap or wrong prior).
    Reinitialised,
    Rejected(RejectReason),
    DeadZone,
}

/// What one odometry increment did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OdometryOutcome {
    Applied,
    /// Non-finite or larger than `max_odometry_step` / π: not applied.
    Refused,
}

/// Counters since construction. Every StarGazer frame lands in exactly one of `accepted`,
/// `initialising`, `initialised`, `reinitialised`, `dead_zones` or a `rejected_*` field, so their
/// sum equals `frames`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Counters {
    pub frames: u64,
    pub accepted: u64,
    /// Of `accepted`: frames whose two landmarks were fused.
    pub accepted_pairs: u64,
    pub initialising: u64,
    pub initialised: u64,
    pub reinitialised: u64,
    pub dead_zones: u64,
    pub rejected_malformed: u64,
    pub rejected_unknown_id: u64,
    pub rejected_settling: u64,
    pub rejected_pair: u64,
    pub rejected_speed: u64,
    pub rejected_innovation: u64,
    /// Sightings (not frames) of unmapped IDs, including those in otherwise usable frames.
    pub unknown_sightings: u64,
    /// Frames whose two landmarks disagreed (whether or not one of them was then used).
    pub pair_disagreements: u64,
    /// Pauses in the StarGazer stream longer than `stream_gap`.
    pub stream_gaps: u64,
    pub odometry_steps: u64,
    pub odometry_refused: u64,
}

impl Counters {
    /// Total frames rejected for any reason.
    pub fn rejected(&self) -> u64 {
        self.rejected_malformed
            + self.rejected_unknown_id
            + self.rejected_settling
            + self.rejected_pair
            + self.rejected_speed
            + self.rejected_innovation
    }

    pub(crate) fn count_rejection(&mut self, reason: RejectReason) {
        let c = match reason {
            RejectReason::Malformed => &mut self.rejected_malformed,
            RejectReason::UnknownId => &mut self.rejected_unknown_id,
            RejectReason::Settling => &mut self.rejected_settling,
            RejectReason::PairDisagreement => &mut self.rejected_pair,
            RejectReason::Speed => &mut self.rejected_speed,
            RejectReason::Innovation => &mut self.rejected_innovation,
        };
        *c += 1;
    }
}
