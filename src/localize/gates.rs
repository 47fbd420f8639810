//! The outlier defences that need memory between frames: the settling window of newly visible
//! landmarks, the speed gate's last trusted fix, and the run of consistent fixes that initialises
//! or re-initialises the filter.

use std::time::Duration;

use super::geometry::{Pose2, wrap_angle};

/// Counts, per landmark ID, the consecutive frames in which it has been visible. A landmark that
/// just came into view (new ID, or after a dead zone or a gap in the stream) has a short streak:
/// its first frames are the "phantom positions" of the sensor and are distrusted.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct SettleTracker {
    /// IDs of the previous frame with their streaks.
    previous: [Option<(u32, u32)>; 2],
    current: [Option<(u32, u32)>; 2],
}

impl SettleTracker {
    /// Records that `id` is visible in the current frame; returns its streak including this frame.
    pub fn see(&mut self, id: u32) -> u32 {
        if let Some(&(_, streak)) = self.current.iter().flatten().find(|(i, _)| *i == id) {
            // The same ID twice in one frame: do not count it twice.
            return streak;
        }
        let before = self
            .previous
            .iter()
            .flatten()
            .find(|(i, _)| *i == id)
            .map_or(0, |&(_, s)| s);
        let streak = before.saturating_add(1);
        if let Some(slot) = self.current.iter_mut().find(|s| s.is_none()) {
            *slot = Some((id, streak));
        }
        streak
    }

    /// Ends the current frame: it becomes the previous one.
    pub fn end_frame(&mut self) {
        self.previous = self.current;
        self.current = [None, None];
    }

    /// Nothing visible (dead zone, gap): every landmark starts settling again.
    pub fn reset(&mut self) {
        *self = Self::default();
    }
}

/// The speed gate: a fix is physically possible only if the robot could have travelled (and
/// turned) that far since the last trusted fix.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SpeedGate {
    pub max_speed: f64,
    pub margin: f64,
    pub max_turn_rate: f64,
    pub turn_margin: f64,
}

impl SpeedGate {
    pub fn allows(&self, last: Option<(Pose2, Duration)>, z: Pose2, now: Duration) -> bool {
        let Some((p, t)) = last else {
            return true;
        };
        let dt = now.saturating_sub(t).as_secs_f64();
        let reach = self.max_speed * dt + self.margin;
        let turn = self.max_turn_rate * dt + self.turn_margin;
        z.distance(p) <= reach && wrap_angle(z.theta - p.theta).abs() <= turn
    }
}

/// A run of fixes that agree with each other once the odometry between them is accounted for.
/// Without a prior it initialises the filter; while tracking, a run of *rejected* fixes means the
/// filter, not the sensor, is wrong (kidnap, wrong prior), and re-initialises it.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Candidate {
    /// The last fix of the run, moved forward by the odometry since.
    pose: Option<Pose2>,
    pub count: u32,
}

impl Candidate {
    /// Moves the candidate by an odometry increment (in its own frame, mid-step heading like the
    /// filter).
    pub fn propagate(&mut self, ds: f64, dtheta: f64) {
        if let Some(p) = &mut self.pose {
            let mid = p.theta + 0.5 * dtheta;
            p.x += ds * mid.cos();
            p.y += ds * mid.sin();
            p.theta = wrap_angle(p.theta + dtheta);
        }
    }

    /// Offers a fix; extends the run when it agrees with the candidate, else starts a new run.
    /// Returns the run length.
    pub fn offer(&mut self, z: Pose2, tol_xy: f64, tol_theta: f64) -> u32 {
        let agrees = self.pose.is_some_and(|p| {
            p.distance(z) <= tol_xy && wrap_angle(p.theta - z.theta).abs() <= tol_theta
        });
        self.count = if agrees {
            self.count.saturating_add(1)
        } else {
            1
        };
        self.pose = Some(z);
        self.count
    }

    pub fn clear(&mut self) {
        *self = Self::default();
    }
}

/// Poses of the last predictions with their times: lets a fix that describes the past be moved to
/// the present by the odometry since.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PoseHistory {
    entries: [(Duration, Pose2); HISTORY_LEN],
    next: usize,
    len: usize,
}

/// 64 entries: 1.28 s at 50 Hz, more than any plausible sensor latency.
const HISTORY_LEN: usize = 64;

impl Default for PoseHistory {
    fn default() -> Self {
        Self {
            entries: [(Duration::ZERO, Pose2::default()); HISTORY_LEN],
            next: 0,
            len: 0,
        }
    }
}

impl PoseHistory {
    pub fn push(&mut self, t: Duration, pose: Pose2) {
        self.entries[self.next] = (t, pose);
        self.next = (self.next + 1) % HISTORY_LEN;
        self.len = (self.len + 1).min(HISTORY_LEN);
    }

    /// The pose at `t`, interpolated between the two samples around it (at 50 Hz a sample is up to
    /// 14 mm from its neighbour); clamped to the oldest or newest sample outside the window.
    pub fn at(&self, t: Duration) -> Option<Pose2> {
        let mut newer: Option<(Duration, Pose2)> = None;
        for k in 1..=self.len {
            let (te, p) = self.entries[(self.next + HISTORY_LEN - k) % HISTORY_LEN];
            if te <= t {
                let Some((tn, pn)) = newer else {
                    return Some(p);
                };
                let span = (tn - te).as_secs_f64();
                if span <= 0.0 {
                    return Some(p);
                }
                let f = (t - te).as_secs_f64() / span;
                return Some(Pose2::new(
                    p.x + f * (pn.x - p.x),
                    p.y + f * (pn.y - p.y),
                    wrap_angle(p.theta + f * wrap_angle(pn.theta - p.theta)),
                ));
            }
            newer = Some((te, p));
        }
        newer.map(|(_, p)| p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streak_grows_while_visible_and_restarts_on_change() {
        let mut s = SettleTracker::default();
        assert_eq!(s.see(10), 1);
        s.end_frame();
        assert_eq!(s.see(10), 2);
        assert_eq!(s.see(20), 1);
        s.end_frame();
        assert_eq!(s.see(20), 2);
        s.end_frame();
        // 10 left view for a frame: starts over.
        assert_eq!(s.see(10), 1);
        assert_eq!(s.see(20), 3);
        s.reset();
        assert_eq!(s.see(20), 1);
    }

    #[test]
    fn speed_gate_allows_reachable_and_refuses_teleports() {
        let g = SpeedGate {
            max_speed: 1.0,
            margin: 0.1,
            max_turn_rate: 4.0,
            turn_margin: 0.2,
        };
        let t0 = Duration::from_secs(1);
        let last = Some((Pose2::new(0.0, 0.0, 0.0), t0));
        let t1 = t0 + Duration::from_millis(100);
        assert!(g.allows(last, Pose2::new(0.19, 0.0, 0.0), t1));
        assert!(!g.allows(last, Pose2::new(0.21, 0.0, 0.0), t1));
        assert!(!g.allows(last, Pose2::new(0.0, 0.0, 0.7), t1));
        assert!(g.allows(None, Pose2::new(100.0, 0.0, 0.0), t1));
    }

    #[test]
    fn candidate_follows_odometry_between_fixes() {
        let mut c = Candidate::default();
        assert_eq!(c.offer(Pose2::new(1.0, 1.0, 0.0), 0.05, 0.1), 1);
        c.propagate(0.5, 0.0);
        assert_eq!(c.offer(Pose2::new(1.5, 1.0, 0.0), 0.05, 0.1), 2);
        // Without the odometry the next fix would be 0.5 m away: a new run.
        assert_eq!(c.offer(Pose2::new(2.0, 1.0, 0.0), 0.05, 0.1), 1);
    }

    #[test]
    fn history_interpolates_between_samples_and_clamps_outside() {
        let mut h = PoseHistory::default();
        assert_eq!(h.at(Duration::ZERO), None);
        for k in 0..100u32 {
            let theta = wrap_angle(3.0 + 0.1 * f64::from(k));
            h.push(
                Duration::from_millis(20 * u64::from(k)),
                Pose2::new(f64::from(k), 0.0, theta),
            );
        }
        // Newer than the newest: the newest.
        assert_eq!(h.at(Duration::from_millis(1990)).unwrap().x, 99.0);
        let p = h.at(Duration::from_millis(1975)).unwrap();
        assert!((p.x - 98.75).abs() < 1e-12);
        // Samples 64 and 65 straddle the ±π wrap (3.117 and −3.066 rad): interpolated the short
        // way, not through zero.
        let q = h.at(Duration::from_millis(1290)).unwrap();
        assert!(
            (q.theta - wrap_angle(3.0 + 6.45)).abs() < 1e-9,
            "{}",
            q.theta
        );
        // Older than the window: the oldest kept (100 − 64 = 36).
        assert_eq!(h.at(Duration::from_millis(10)).unwrap().x, 36.0);
    }
}
