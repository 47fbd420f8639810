//! The status snapshot: built at the status rate and left in the slot with `try_lock` (if the
//! ipc thread holds the lock this instant, the next period writes a fresher one).

use std::time::Duration;

use super::{Controller, Learning};
use crate::control::mode::Mode;
use crate::daemon::convert;
use crate::diag::{
    self, Buttons, LearnState, LoopTiming, ModelSummary, Pose, SerialCounters, Sides, Status,
    Wheels,
};
use crate::kobuki::ChargeState;

/// How long after the last teleop command it still counts as arriving.
const TELEOP_ACTIVE: Duration = Duration::from_millis(500);

impl Controller {
    pub(super) fn publish_status(&mut self, now: Duration) {
        if now < self.next_status {
            return;
        }
        self.next_status = now + self.status_period;
        let status = self.status(now);
        if let Ok(mut slot) = self.links.status.try_lock() {
            *slot = status;
        }
    }

    /// The current status.
    pub fn status(&mut self, now: Duration) -> Status {
        self.status_seq += 1;
        let pose = self.pose(now);
        let (state, fix_age) = match &self.localizer {
            Some(l) => {
                let e = l.estimate(now);
                (Some(e.state), e.since_fix)
            }
            None => (None, None),
        };
        let b = self.last_basic.unwrap_or_default();
        let k = self.decoder.stats();
        let sg = self.sg_decoder.stats();
        let mode = self.machine.mode();
        Status {
            seq: self.status_seq,
            uptime_ms: ms(now.saturating_sub(self.started)),
            mode: convert::mode(mode),
            halt_reason: match mode {
                Mode::Halted(crate::control::mode::HaltReason::Operator)
                    if self.halted_by_button =>
                {
                    Some(diag::HaltReason::Button)
                }
                Mode::Halted(r) => Some(convert::halt_reason(r)),
                _ => None,
            },
            pose: Pose {
                x: pose.x,
                y: pose.y,
                theta: pose.theta,
                quality: convert::pose_quality(state),
                fix_age_ms: fix_age.map_or(u32::MAX, |d| u32::try_from(ms(d)).unwrap_or(u32::MAX)),
            },
            cell: self.grid.cell_of(pose.x, pose.y).map(convert::cell_to_diag),
            battery_v: b.battery_volts(),
            charging: b.charger.state() == ChargeState::Charging,
            bumper: Sides {
                left: b.bumper.left(),
                centre: b.bumper.centre(),
                right: b.bumper.right(),
            },
            cliff: Sides {
                left: b.cliff.left(),
                centre: b.cliff.centre(),
                right: b.cliff.right(),
            },
            wheel_drop: Wheels {
                left: b.wheel_drop.left(),
                right: b.wheel_drop.right(),
            },
            buttons: Buttons {
                b0: b.buttons.b0(),
                b1: b.buttons.b1(),
                b2: b.buttons.b2(),
            },
            serial: diag::Serial {
                kobuki: SerialCounters {
                    connected: self.kobuki.connected,
                    frames: k.frames,
                    bad_checksum: k.bad_checksum,
                    skipped_bytes: k.skipped_bytes,
                    malformed: k.malformed,
                    reconnects: self.kobuki.opens.saturating_sub(1),
                },
                stargazer: SerialCounters {
                    connected: self.stargazer.connected,
                    frames: sg.frames,
                    bad_checksum: 0,
                    skipped_bytes: sg.skipped_bytes,
                    malformed: sg.malformed,
                    reconnects: self.stargazer.opens.saturating_sub(1),
                },
                // Filled in by the ipc thread, which holds the capture's counters.
                capture: diag::Capture::default(),
            },
            timing: LoopTiming {
                period_us: self.period_timing.percentiles(),
                loop_us: self.loop_timing.percentiles(),
            },
            learning: match self.learning {
                Learning::Idle => LearnState::Idle,
                Learning::Running => LearnState::Running,
                Learning::Succeeded => LearnState::Succeeded,
                Learning::Failed => LearnState::Failed,
            },
            model: match self.model {
                Some(m) => ModelSummary {
                    loaded: true,
                    basis: m.basis,
                    order: m.order,
                    reproduced: m.reproduced,
                    demo_cells: m.demo_cells,
                },
                None => ModelSummary::default(),
            },
            replans: self.replans,
            teleop_active: self
                .teleop_at
                .is_some_and(|t| now.saturating_sub(t) <= TELEOP_ACTIVE),
        }
    }
}

fn ms(d: Duration) -> u64 {
    u64::try_from(d.as_millis()).unwrap_or(u64::MAX)
}
