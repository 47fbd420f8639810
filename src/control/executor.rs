//! The motion executor: follows a cell path as a chain of cell centres and turns a pose estimate
//! into a velocity command, `(state, pose, now) → (v, ω)`.
//!
//! Turn in place toward the next waypoint when the heading error is large, drive with heading
//! correction otherwise, slow down before every stop point (a corner of the path or the
//! destination), stop at the destination. Aiming at the *next cell's centre* keeps the robot in
//! the chain of path cells: the union of two neighbouring cells is a rectangle, so the straight
//! line from anywhere in one to the centre of the other never crosses a third cell.
//!
//! A bump stops the robot in the frame it is seen, backs off open-loop on the odometer, reports
//! the blocked cell ahead and holds still until a new path arrives — however long the re-plan
//! takes. A cell blocked by command is treated the same way without the bump: the executor holds
//! before it. Pure: no clock, no I/O, no allocation after construction.

use std::fmt;
use std::time::Duration;

use super::Velocity;
use super::geometry::{Cell, Grid};
use super::slew::{Step, slew, wrap_angle};

/// Limits and gains (from the `[motion]` section of the configuration).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// m/s, > 0.
    pub max_speed: f64,
    /// rad/s, > 0.
    pub max_turn_rate: f64,
    /// m/s², > 0; used for speeding up and slowing down.
    pub max_accel: f64,
    /// rad/s², > 0.
    pub max_angular_accel: f64,
    /// m: the destination is reached within this distance of its cell centre.
    pub arrival_tolerance: f64,
    /// rad: a turn in place ends when the heading error is below this.
    pub heading_tolerance: f64,
    /// rad: while driving, a heading error above this stops the robot for a turn in place.
    pub turn_in_place_above: f64,
    /// 1/s: angular speed per radian of heading error.
    pub heading_gain: f64,
    /// m/s: the slowest forward speed while approaching a stop point (overcomes the base's
    /// dead band, guarantees the approach ends).
    pub approach_speed: f64,
    /// m: how far to back off after a bump (0 = do not back off).
    pub backoff_distance: f64,
    /// m/s, > 0.
    pub backoff_speed: f64,
    /// m: distance from the robot's centre to where the bumper touches an obstacle; the cell
    /// there is the one reported blocked.
    pub bumper_reach: f64,
    /// Pose quality (0..1) below which the executor holds still until it recovers.
    pub min_pose_quality: f64,
}

impl Default for Params {
    /// The defaults of the configuration file.
    fn default() -> Self {
        Self {
            max_speed: 0.25,
            max_turn_rate: 1.2,
            max_accel: 0.4,
            max_angular_accel: 2.5,
            arrival_tolerance: 0.05,
            heading_tolerance: 8f64.to_radians(),
            turn_in_place_above: 35f64.to_radians(),
            heading_gain: 2.5,
            approach_speed: 0.04,
            backoff_distance: 0.15,
            backoff_speed: 0.1,
            bumper_reach: 0.2,
            min_pose_quality: 0.2,
        }
    }
}

/// The robot's pose as the localisation estimates it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseEstimate {
    /// World frame, metres.
    pub x: f64,
    pub y: f64,
    /// Heading, radians, counter-clockwise from the world x axis.
    pub theta: f64,
    /// 0..1: 1 is a fresh trusted fix, falling toward 0 as the estimate ages on dead reckoning.
    pub quality: f64,
    /// Signed distance the wheels have travelled (m, forward positive, arbitrary origin): the
    /// Kobuki odometry's running sum of `ds`. Backing off is measured on it, not on the fused
    /// pose, so a StarGazer correction cannot cut a back-off short or stretch it.
    pub odometer: f64,
}

/// What the executor is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// No path: holds still.
    Idle,
    /// Following the path.
    Following,
    /// Backing off after a bump.
    BackingOff,
    /// Holding still until a new path arrives (after a bump, or before a blocked cell).
    AwaitingPath,
    /// At the destination, holding still.
    Arrived,
}

/// Something the shell must pass on to the mode machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExecEvent {
    /// The destination was reached (→ `Event::GoalReached`).
    GoalReached,
    /// Backing off after a bump has finished; `cell` is the cell ahead to block
    /// (→ `Event::BumpBlocked`). The executor now holds still until [`Executor::set_path`].
    BumpBlocked { cell: Option<Cell> },
}

/// The result of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output {
    pub cmd: Velocity,
    pub event: Option<ExecEvent>,
    /// Set in the step in which the robot first entered path cell `index`.
    pub reached: Option<(usize, Cell)>,
}

/// Progress along the current path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    pub phase: Phase,
    /// Turning in place (within `Following`).
    pub turning: bool,
    /// Index of the waypoint being driven to.
    pub target: usize,
    /// Furthest path index whose cell the robot has entered.
    pub reached: Option<usize>,
    /// Cells in the path.
    pub len: usize,
    /// The pose quality is too low: holding still.
    pub poor_pose: bool,
}

/// Why a path was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PathError {
    Empty,
    /// Longer than the grid has cells (a simple path never is).
    TooLong {
        len: usize,
        capacity: usize,
    },
    OutsideGrid {
        index: usize,
        cell: Cell,
    },
    /// `path[index]` is not a 4-neighbour of `path[index − 1]`.
    NotContiguous {
        index: usize,
    },
    /// A bump back-off is under way; the re-plan it asks for follows.
    BackingOff,
}

impl fmt::Display for PathError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PathError::Empty => f.write_str("the path is empty"),
            PathError::TooLong { len, capacity } => {
                write!(
                    f,
                    "the path has {len} cells, more than the grid's {capacity}"
                )
            }
            PathError::OutsideGrid { index, cell } => {
                write!(f, "path cell {index} ({cell}) is outside the grid")
            }
            PathError::NotContiguous { index } => {
                write!(
                    f,
                    "path cell {index} is not a neighbour of cell {}",
                    index.saturating_sub(1)
                )
            }
            PathError::BackingOff => {
                f.write_str("backing off after a bump; waiting for its re-plan")
            }
        }
    }
}

impl std::error::Error for PathError {}

#[derive(Debug, Clone, Copy, PartialEq)]
enum State {
    Idle,
    Following,
    BackingOff {
        start_odometer: f64,
        started: Duration,
        cell: Option<Cell>,
        /// The bump happened in the destination cell: arrival, not an obstacle to plan around.
        arrived: bool,
    },
    AwaitingPath,
    Arrived,
}

/// The approach profile aims this share of the arrival tolerance short of a stop point, so that
/// the ramp down after "arrived" ends near the point rather than past it (with some allowance
/// for actuation delay).
const PROFILE_MARGIN: f64 = 0.2;

/// The motion executor. See the module documentation.
#[derive(Debug, Clone)]
pub struct Executor {
    p: Params,
    grid: Grid,
    path: Vec<Cell>,
    /// Last index to drive to; below `path.len() − 1` when a blocked cell cut the path short.
    end: usize,
    target: usize,
    reached: Option<usize>,
    /// A path was just set: choose the first target at the next step, when the pose is known.
    fresh: bool,
    turning: bool,
    poor_pose: bool,
    state: State,
    out: Velocity,
    last: Option<Duration>,
}

impl Executor {
    /// Allocates room for the longest simple path of the grid once, here.
    pub fn new(params: Params, grid: Grid) -> Self {
        Self {
            p: params,
            grid,
            path: Vec::with_capacity(grid.len()),
            end: 0,
            target: 0,
            reached: None,
            fresh: false,
            turning: false,
            poor_pose: false,
            state: State::Idle,
            out: Velocity::ZERO,
            last: None,
        }
    }

    pub fn params(&self) -> &Params {
        &self.p
    }

    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The current path (empty when idle).
    pub fn path(&self) -> &[Cell] {
        &self.path
    }

    /// The last command output.
    pub fn last_command(&self) -> Velocity {
        self.out
    }

    pub fn phase(&self) -> Phase {
        match self.state {
            State::Idle => Phase::Idle,
            State::Following => Phase::Following,
            State::BackingOff { .. } => Phase::BackingOff,
            State::AwaitingPath => Phase::AwaitingPath,
            State::Arrived => Phase::Arrived,
        }
    }

    pub fn progress(&self) -> Progress {
        Progress {
            phase: self.phase(),
            turning: self.turning,
            target: self.target,
            reached: self.reached,
            len: self.path.len(),
            poor_pose: self.poor_pose,
        }
    }

    /// Follows `path` (its first cell should be the robot's current cell; if the robot is
    /// elsewhere it drives to the first cell's centre first). Replaces any current path and
    /// keeps the current velocity, so a re-plan while moving is smooth. Never allocates: the
    /// capacity is the grid's cell count.
    pub fn set_path(&mut self, path: &[Cell]) -> Result<(), PathError> {
        if matches!(self.state, State::BackingOff { .. }) {
            return Err(PathError::BackingOff);
        }
        if path.is_empty() {
            return Err(PathError::Empty);
        }
        let capacity = self.path.capacity();
        if path.len() > capacity {
            return Err(PathError::TooLong {
                len: path.len(),
                capacity,
            });
        }
        for (index, &cell) in path.iter().enumerate() {
            if !self.grid.contains(cell) {
                return Err(PathError::OutsideGrid { index, cell });
            }
            if index > 0 && !path[index - 1].is_neighbour(cell) {
                return Err(PathError::NotContiguous { index });
            }
        }
        self.path.clear();
        self.path.extend_from_slice(path);
        self.end = path.len() - 1;
        self.target = 0;
        self.reached = None;
        self.fresh = true;
        self.turning = false;
        self.state = State::Following;
        Ok(())
    }

    /// A bump, seen in this frame: the output is zero in this frame (call before [`step`] with
    /// the same `now`), then the executor backs off and reports [`ExecEvent::BumpBlocked`].
    ///
    /// The blocked cell is the cell under the bumper's contact point; if that is the robot's own
    /// cell or outside the grid, it is the next path cell after the robot's cell.
    ///
    /// [`step`]: Executor::step
    pub fn bump(&mut self, pose: &PoseEstimate, now: Duration) {
        self.out = Velocity::ZERO;
        self.last = Some(now);
        self.turning = false;
        let here = self.grid.cell_of(pose.x, pose.y);
        let arrived = match (here, self.path.last()) {
            (Some(h), Some(&goal)) => h == goal && self.reached == Some(self.path.len() - 1),
            _ => false,
        };
        let cell = if arrived || self.path.is_empty() {
            None
        } else {
            let reach = self.p.bumper_reach;
            let contact = self.grid.cell_of(
                pose.x + reach * pose.theta.cos(),
                pose.y + reach * pose.theta.sin(),
            );
            match contact {
                Some(c) if Some(c) != here => Some(c),
                _ => self.next_cell_after(here),
            }
        };
        self.state = State::BackingOff {
            start_odometer: pose.odometer,
            started: now,
            cell,
            arrived,
        };
    }

    /// A cell was blocked by command. If it lies on the rest of the path the executor stops
    /// before it: at once (controlled) when it is the cell being driven into, else on reaching
    /// the cell before it. It then holds until a new path arrives. Cells already passed, or not
    /// on the path, change nothing.
    pub fn block(&mut self, cell: Cell) {
        if !matches!(self.state, State::Following | State::AwaitingPath) {
            return;
        }
        let from = self.reached.map_or(0, |r| r + 1);
        let Some(k) = (from..=self.end).find(|&i| self.path.get(i) == Some(&cell)) else {
            return;
        };
        if k == 0 || k <= self.target {
            self.end = k.saturating_sub(1);
            self.state = State::AwaitingPath;
            self.turning = false;
        } else {
            self.end = k - 1;
        }
    }

    /// Stop within the acceleration limits and forget the path.
    pub fn stop(&mut self) {
        self.path.clear();
        self.state = State::Idle;
        self.turning = false;
    }

    /// Zero at once and forget the path.
    pub fn halt(&mut self) {
        self.stop();
        self.out = Velocity::ZERO;
    }

    /// One control period: the command to send for this frame.
    pub fn step(&mut self, pose: &PoseEstimate, now: Duration) -> Output {
        let dt = Step::between(self.last, now);
        self.last = Some(now);
        let mut event = None;
        let mut reached = None;
        let want = match self.state {
            State::Idle | State::AwaitingPath | State::Arrived => Velocity::ZERO,
            State::BackingOff {
                start_odometer,
                started,
                cell,
                arrived,
            } => {
                let travelled = (pose.odometer - start_odometer).abs();
                let remaining = self.p.backoff_distance - travelled;
                // A stuck back-off (wheels slipping, something behind) must end too.
                let limit = self.p.backoff_distance / self.p.backoff_speed.max(1e-3) * 2.0 + 1.0;
                let timed_out = now.saturating_sub(started).as_secs_f64() > limit;
                if remaining > 0.0 && travelled.is_finite() && !timed_out {
                    let v = (2.0 * self.p.max_accel * remaining)
                        .sqrt()
                        .max(self.p.approach_speed)
                        .min(self.p.backoff_speed);
                    Velocity { v: -v, omega: 0.0 }
                } else if self.out.v != 0.0 || self.out.omega != 0.0 {
                    Velocity::ZERO // ramp down first
                } else {
                    if arrived {
                        self.state = State::Arrived;
                        event = Some(ExecEvent::GoalReached);
                    } else {
                        self.state = State::AwaitingPath;
                        event = Some(ExecEvent::BumpBlocked { cell });
                    }
                    Velocity::ZERO
                }
            }
            State::Following => self.follow(pose, &mut event, &mut reached),
        };
        self.out = self.limit(want, dt);
        Output {
            cmd: self.out,
            event,
            reached,
        }
    }

    fn follow(
        &mut self,
        pose: &PoseEstimate,
        event: &mut Option<ExecEvent>,
        reached: &mut Option<(usize, Cell)>,
    ) -> Velocity {
        let finite = pose.x.is_finite() && pose.y.is_finite() && pose.theta.is_finite();
        // NaN quality counts as poor.
        let good_quality = pose.quality >= self.p.min_pose_quality;
        self.poor_pose = !finite || !good_quality;
        if self.poor_pose {
            return Velocity::ZERO;
        }
        let here = self.grid.cell_of(pose.x, pose.y);
        if self.fresh {
            self.fresh = false;
            // Already in the first cell: head for the second at once.
            self.target = if here == self.path.first().copied() && self.end > 0 {
                1
            } else {
                0
            };
        }
        // Progress: the furthest path cell (up to the end) the robot is in now.
        if let Some(h) = here {
            let from = self.reached.map_or(0, |r| r + 1);
            if let Some(j) = (from..=self.end)
                .rev()
                .find(|&i| self.path.get(i) == Some(&h))
            {
                self.reached = Some(j);
                *reached = Some((j, h));
                if j > self.target {
                    self.target = j;
                }
            }
        }
        // Advance past waypoints that are done with.
        let (wx, wy) = loop {
            let (wx, wy) = self.waypoint(self.target);
            let (dx, dy) = (wx - pose.x, wy - pose.y);
            let d = dx.hypot(dy);
            if self.target >= self.end {
                // No "went past it" shortcut here, unlike corners: the destination is where the
                // robot must end up. Close to it there is no turn in place (below), so a robot
                // that slid past turns toward it and creeps back.
                if d < self.p.arrival_tolerance {
                    self.turning = false;
                    if self.end + 1 == self.path.len() {
                        self.state = State::Arrived;
                        *event = Some(ExecEvent::GoalReached);
                    } else {
                        self.state = State::AwaitingPath;
                    }
                    return Velocity::ZERO;
                }
                break (wx, wy);
            }
            let done = if self.is_corner(self.target) {
                // Stop on the corner like on the goal, so the turn starts on the centre line;
                // a robot that slid past it (slip, delay) turns from where it is.
                d < self.p.arrival_tolerance
                    || (d < self.corner_tolerance() && self.drove_past(dx, dy, pose))
            } else {
                let (nx, ny) = self.waypoint(self.target + 1);
                let passed = (pose.x - wx) * (nx - wx) + (pose.y - wy) * (ny - wy) >= 0.0;
                d < self.pass_radius() || passed
            };
            if !done {
                break (wx, wy);
            }
            self.target += 1;
        };
        let (dx, dy) = (wx - pose.x, wy - pose.y);
        let d = dx.hypot(dy);
        let err = wrap_angle(dy.atan2(dx) - pose.theta);
        let near_goal = self.target >= self.end && d < 3.0 * self.p.arrival_tolerance;
        if self.turning {
            if err.abs() < self.p.heading_tolerance {
                self.turning = false;
            }
        } else if err.abs() > self.p.turn_in_place_above && !near_goal {
            self.turning = true;
        }
        let omega = self.turn_rate(err);
        if self.turning {
            return Velocity { v: 0.0, omega };
        }
        let (d_stop, tol) = self.distance_to_stop(pose);
        let profile = (2.0 * self.p.max_accel * (d_stop - PROFILE_MARGIN * tol).max(0.0)).sqrt();
        let v = profile.max(self.p.approach_speed).min(self.p.max_speed) * err.cos().max(0.0);
        Velocity { v, omega }
    }

    /// The point `(dx, dy)` away is behind a robot that is driving forward: it went past it. (A
    /// robot standing still facing away has not; it turns toward the point instead.)
    fn drove_past(&self, dx: f64, dy: f64, pose: &PoseEstimate) -> bool {
        self.out.v > 0.0 && dx * pose.theta.cos() + dy * pose.theta.sin() < 0.0
    }

    /// Angular speed for a heading error: proportional, and never faster than lets it stop on
    /// the heading within the angular acceleration limit.
    fn turn_rate(&self, err: f64) -> f64 {
        let mag = (self.p.heading_gain * err.abs())
            .min((2.0 * self.p.max_angular_accel * err.abs()).sqrt())
            .min(self.p.max_turn_rate);
        mag.copysign(err)
    }

    /// Distance along the path to the next point where the robot must stop (a corner or the
    /// end), and that point's tolerance.
    fn distance_to_stop(&self, pose: &PoseEstimate) -> (f64, f64) {
        let (mut px, mut py) = (pose.x, pose.y);
        let mut dist = 0.0;
        let mut i = self.target;
        loop {
            let (wx, wy) = self.waypoint(i);
            dist += (wx - px).hypot(wy - py);
            if i >= self.end {
                return (dist, self.p.arrival_tolerance);
            }
            if self.is_corner(i) {
                return (dist, self.p.arrival_tolerance);
            }
            (px, py) = (wx, wy);
            i += 1;
        }
    }

    /// The path turns at waypoint `i` (or `i` is the first cell, reached from off the path).
    fn is_corner(&self, i: usize) -> bool {
        if i == 0 {
            return true;
        }
        match (self.path.get(i - 1), self.path.get(i), self.path.get(i + 1)) {
            (Some(a), Some(b), Some(c)) => {
                let d1 = (
                    i32::from(b.col) - i32::from(a.col),
                    i32::from(b.row) - i32::from(a.row),
                );
                let d2 = (
                    i32::from(c.col) - i32::from(b.col),
                    i32::from(c.row) - i32::from(b.row),
                );
                d1 != d2
            }
            _ => false,
        }
    }

    fn cell_size(&self) -> f64 {
        self.grid.cell_width().min(self.grid.cell_height())
    }

    /// A corner the robot has passed within this distance counts as reached.
    fn corner_tolerance(&self) -> f64 {
        self.p.arrival_tolerance.max(0.15 * self.cell_size())
    }

    /// A straight-through waypoint is done with inside this radius (the circle inscribed in
    /// its cell, so the next aim line still starts inside the cell).
    fn pass_radius(&self) -> f64 {
        0.5 * self.cell_size()
    }

    fn waypoint(&self, i: usize) -> (f64, f64) {
        match self.path.get(i) {
            Some(&c) => self.grid.centre(c),
            None => (f64::NAN, f64::NAN),
        }
    }

    fn next_cell_after(&self, here: Option<Cell>) -> Option<Cell> {
        let i = match (here, self.reached) {
            (Some(h), Some(r)) if self.path.get(r) == Some(&h) => r + 1,
            _ => self.target,
        };
        self.path.get(i).copied()
    }

    /// Speed, turn-rate and acceleration limits; a non-finite request becomes a stop.
    fn limit(&self, want: Velocity, dt: Step) -> Velocity {
        let v = if want.v.is_finite() { want.v } else { 0.0 };
        let w = if want.omega.is_finite() {
            want.omega
        } else {
            0.0
        };
        let v = v.clamp(-self.p.max_speed, self.p.max_speed);
        let w = w.clamp(-self.p.max_turn_rate, self.p.max_turn_rate);
        Velocity {
            v: slew(self.out.v, v, self.p.max_accel, dt),
            omega: slew(self.out.omega, w, self.p.max_angular_accel, dt),
        }
    }
}
