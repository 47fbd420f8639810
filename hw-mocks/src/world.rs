//! The simulated world: the robot's true pose, its motion under the base's wheel speeds, and
//! contact with obstacle cells. Pure: the caller steps it with the time.

use crate::geometry::{Cell, Grid, Pose, wrap_angle};
use crate::kobuki::{Base, KobukiConfig, WheelStep};
use apprentice_protocol::kobuki::WHEELBASE_M;
use std::time::Duration;

/// Sub-steps per tick: wheel speeds ramp within a tick, and contact is found to within a few mm.
const SUBSTEPS: u32 = 4;
/// Pose history kept for the StarGazer's latency, one entry per tick (1.28 s at 50 Hz).
const HISTORY: usize = 64;

/// A motion step of the body: the centre moves along an arc.
fn integrate(p: Pose, v: f64, omega: f64, h: f64) -> Pose {
    let dtheta = omega * h;
    if dtheta.abs() < 1e-9 {
        let (s, c) = p.theta.sin_cos();
        return Pose {
            x: p.x + v * h * c,
            y: p.y + v * h * s,
            theta: p.theta,
        };
    }
    let r = v / omega;
    let t1 = p.theta + dtheta;
    Pose {
        x: p.x + r * (t1.sin() - p.theta.sin()),
        y: p.y - r * (t1.cos() - p.theta.cos()),
        theta: wrap_angle(t1),
    }
}

/// Closest point of the rectangle to `(x, y)`.
fn closest(rect: (f64, f64, f64, f64), x: f64, y: f64) -> (f64, f64) {
    (x.clamp(rect.0, rect.2), y.clamp(rect.1, rect.3))
}

/// Where the world stands after a tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct StepOutcome {
    /// The body hit something and stopped this tick.
    pub blocked: bool,
    /// The bumper bits now.
    pub bumper: u8,
    /// The obstacle cell touched (None for a wall or no contact).
    pub contact_cell: Option<Cell>,
}

#[derive(Clone, Debug)]
pub(crate) struct World {
    grid: Grid,
    obstacles: Vec<bool>,
    radius: f64,
    margin: f64,
    walls: bool,
    pub(crate) pose: Pose,
    pub(crate) base: Base,
    history: [(Duration, Pose); HISTORY],
    history_next: usize,
    velocity: (f64, f64),
}

impl World {
    pub(crate) fn new(grid: Grid, start: Pose, cfg: &KobukiConfig, base: Base) -> Self {
        World {
            grid,
            obstacles: vec![false; grid.nx() as usize * grid.ny() as usize],
            radius: cfg.body_radius,
            margin: cfg.contact_margin,
            walls: cfg.walls,
            pose: start,
            base,
            history: [(Duration::ZERO, start); HISTORY],
            history_next: 0,
            velocity: (0.0, 0.0),
        }
    }

    pub(crate) fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Marks `cell` blocked or free; false when it is outside the grid.
    pub(crate) fn set_obstacle(&mut self, cell: Cell, on: bool) -> bool {
        if !self.grid.contains(cell) {
            return false;
        }
        let i = self.grid.index(cell);
        self.obstacles[i] = on;
        true
    }

    pub(crate) fn obstacles(&self) -> Vec<Cell> {
        let nx = self.grid.nx();
        self.obstacles
            .iter()
            .enumerate()
            .filter(|(_, b)| **b)
            .map(|(i, _)| Cell::new(i as u32 % nx, i as u32 / nx))
            .collect()
    }

    /// A person carries the robot to `pose`: the wheels do not turn, the gyro sees the rotation.
    pub(crate) fn place(&mut self, pose: Pose) {
        self.base.carried(wrap_angle(pose.theta - self.pose.theta));
        self.pose = pose;
        self.base.drive.halt();
    }

    /// Forward speed and turn rate over the last tick.
    pub(crate) fn velocity(&self) -> (f64, f64) {
        self.velocity
    }

    /// The true pose at time `t` (the newest recorded at or before it).
    pub(crate) fn pose_at(&self, t: Duration) -> Pose {
        let mut best: Option<(Duration, Pose)> = None;
        for &(at, p) in &self.history {
            if at <= t && best.is_none_or(|(b, _)| at > b) {
                best = Some((at, p));
            }
        }
        best.map_or(self.pose, |(_, p)| p)
    }

    /// Calls `each(distance, contact point, cell)` for every obstacle surface (blocked cell, or
    /// arena wall when walls are on) within `reach` of `(x, y)`; `also` is a second point whose
    /// distance to the same surface is passed too (`f64::INFINITY` when not needed).
    fn contacts(
        &self,
        x: f64,
        y: f64,
        reach: f64,
        also: Option<(f64, f64)>,
        mut each: impl FnMut(f64, f64, f64, Option<Cell>, f64),
    ) {
        for cell in self.grid.cells_near(x, y, reach) {
            if !self.obstacles[self.grid.index(cell)] {
                continue;
            }
            let rect = self.grid.cell_rect(cell);
            let (qx, qy) = closest(rect, x, y);
            let d = (qx - x).hypot(qy - y);
            if d < reach {
                let other = also.map_or(f64::INFINITY, |(ax, ay)| {
                    let (px, py) = closest(rect, ax, ay);
                    (px - ax).hypot(py - ay)
                });
                each(d, qx, qy, Some(cell), other);
            }
        }
        if self.walls {
            let (x0, y0, x1, y1) = self.grid.bounds();
            let (ax, ay) = also.unwrap_or((f64::NAN, f64::NAN));
            for (d, qx, qy, other) in [
                (x - x0, x0, y, ax - x0),
                (x1 - x, x1, y, x1 - ax),
                (y - y0, x, y0, ay - y0),
                (y1 - y, x, y1, y1 - ay),
            ] {
                if d < reach {
                    let other = if other.is_nan() {
                        f64::INFINITY
                    } else {
                        other.max(0.0)
                    };
                    each(d.max(0.0), qx, qy, None, other);
                }
            }
        }
    }

    /// Whether moving the centre from `from` to `to` pushes the body further into something.
    fn blocked(&self, from: Pose, to: Pose) -> bool {
        let mut hit = false;
        self.contacts(
            to.x,
            to.y,
            self.radius,
            Some((from.x, from.y)),
            |d_new, _, _, _, d_old| {
                // Only approaching counts, so a body that starts overlapping (an obstacle appeared
                // on it) can still back out.
                if d_new < d_old - 1e-12 {
                    hit = true;
                }
            },
        );
        hit
    }

    fn bumper(&self) -> (u8, Option<Cell>) {
        let p = self.pose;
        let mut bits = 0;
        let mut cell = None;
        let mut nearest = f64::INFINITY;
        self.contacts(
            p.x,
            p.y,
            self.radius + self.margin,
            None,
            |d, qx, qy, c, _| {
                let angle = if d < 1e-9 {
                    0.0
                } else {
                    (qy - p.y).atan2(qx - p.x) - p.theta
                };
                let bit = crate::kobuki::bumper_bit(angle);
                if bit != 0 {
                    bits |= bit;
                    if d < nearest {
                        nearest = d;
                        cell = c;
                    }
                }
            },
        );
        (bits, cell)
    }

    /// Advances the world from `now` by `dt`.
    pub(crate) fn step(&mut self, now: Duration, dt: Duration) -> StepOutcome {
        let WheelStep { left, right } = self.base.drive.step(now, dt);
        let h = dt.as_secs_f64() / f64::from(SUBSTEPS);
        let (mut dl, mut dr, mut dtheta) = (0.0, 0.0, 0.0);
        let mut blocked = false;
        let start = self.pose;
        for i in 0..SUBSTEPS {
            let mid = (f64::from(i) + 0.5) / f64::from(SUBSTEPS);
            let vl = left.0 + (left.1 - left.0) * mid;
            let vr = right.0 + (right.1 - right.0) * mid;
            let v = (vl + vr) / 2.0;
            let omega = (vr - vl) / WHEELBASE_M;
            let to = integrate(self.pose, v, omega, h);
            if !self.blocked(self.pose, to) {
                self.pose = to;
                dl += vl * h;
                dr += vr * h;
                dtheta += omega * h;
                continue;
            }
            // Bisect for the contact: the largest part of the sub-step that is still free.
            let (mut lo, mut hi) = (0.0f64, 1.0f64);
            for _ in 0..20 {
                let s = (lo + hi) / 2.0;
                if self.blocked(self.pose, integrate(self.pose, v, omega, h * s)) {
                    hi = s;
                } else {
                    lo = s;
                }
            }
            self.pose = integrate(self.pose, v, omega, h * lo);
            dl += vl * h * lo;
            dr += vr * h * lo;
            dtheta += omega * h * lo;
            blocked = true;
            break;
        }
        if blocked {
            self.base.drive.halt();
        }
        self.base.stalled = blocked;
        self.base.moved(dl, dr, dtheta, dt);
        let secs = dt.as_secs_f64();
        let moved = start.distance_to(self.pose.x, self.pose.y);
        let sign = if (dl + dr) < 0.0 { -1.0 } else { 1.0 };
        self.velocity = (sign * moved / secs, dtheta / secs);
        let (bumper, contact_cell) = self.bumper();
        self.base.bumper = bumper;
        let t = now + dt;
        self.history[self.history_next] = (t, self.pose);
        self.history_next = (self.history_next + 1) % HISTORY;
        StepOutcome {
            blocked,
            bumper,
            contact_cell,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use apprentice_protocol::kobuki::{BaseControl, Bumper, Command};

    const TICK: Duration = Duration::from_millis(20);

    fn world(start: Pose) -> World {
        let cfg = KobukiConfig::default();
        let grid = Grid::new(0.0, 0.0, 5.0, 5.0, 10, 10).unwrap();
        let base = Base::new(&cfg, Rng::new(1), &mut Rng::new(2));
        World::new(grid, start, &cfg, base)
    }

    fn drive(w: &mut World, command: BaseControl, from: u32, to: u32) -> StepOutcome {
        let mut last = StepOutcome::default();
        for k in from..to {
            w.base.handle(TICK * k, Command::BaseControl(command));
            last = w.step(TICK * k, TICK);
        }
        last
    }

    #[test]
    fn straight_drive_matches_speed_times_time() {
        let mut w = world(Pose::new(1.0, 1.0, 0.5));
        drive(
            &mut w,
            BaseControl {
                speed: 200,
                radius: 0,
            },
            0,
            100,
        );
        drive(&mut w, BaseControl::STOP, 100, 150);
        // 100 ticks of 0.2 m/s commanded = 0.4 m, whatever the dead time and ramps.
        let d = w.pose.distance_to(1.0, 1.0);
        assert!((d - 0.4).abs() < 1e-9, "{d}");
        assert!((w.pose.theta - 0.5).abs() < 1e-12);
        assert_eq!(w.velocity(), (0.0, 0.0));
    }

    #[test]
    fn obstacle_stops_the_wheels_and_presses_the_bumper_side() {
        // Heading +x towards cell (4, 2) = x 2.0–2.5, y 1.0–1.5; approach at y 1.25: centre bumper.
        let mut w = world(Pose::new(1.0, 1.25, 0.0));
        assert!(w.set_obstacle(Cell::new(4, 2), true));
        let out = drive(
            &mut w,
            BaseControl {
                speed: 300,
                radius: 0,
            },
            0,
            400,
        );
        assert!(out.blocked);
        assert_eq!(out.bumper, Bumper::CENTRE);
        assert_eq!(out.contact_cell, Some(Cell::new(4, 2)));
        assert!(
            (w.pose.x - (2.0 - 0.177)).abs() < 1e-4,
            "stopped at contact: {:?}",
            w.pose
        );
        assert_eq!(w.base.drive.wheels(), (0.0, 0.0));
        let enc = w.base.encoders();
        drive(
            &mut w,
            BaseControl {
                speed: 300,
                radius: 0,
            },
            400,
            420,
        );
        assert_eq!(w.base.encoders(), enc, "pushing does not turn the wheels");
        // Backing off releases the bumper.
        drive(
            &mut w,
            BaseControl {
                speed: -100,
                radius: 0,
            },
            420,
            500,
        );
        let out = drive(&mut w, BaseControl::STOP, 500, 520);
        assert_eq!(out.bumper, 0);
        // Approaching with the obstacle to the front-left presses the left bumper.
        let mut w = world(Pose::new(1.7, 0.9, 0.0));
        w.set_obstacle(Cell::new(4, 2), true);
        let out = drive(
            &mut w,
            BaseControl {
                speed: 200,
                radius: 0,
            },
            0,
            200,
        );
        assert_eq!(out.bumper, Bumper::LEFT, "{:?}", w.pose);
    }

    #[test]
    fn obstacle_appearing_on_the_robot_lets_it_back_out() {
        let mut w = world(Pose::new(2.25, 1.25, 0.0));
        w.set_obstacle(Cell::new(4, 2), true);
        let out = drive(
            &mut w,
            BaseControl {
                speed: -200,
                radius: 0,
            },
            0,
            150,
        );
        assert!(!out.blocked);
        assert!(w.pose.x < 2.0 - 0.177, "{:?}", w.pose);
    }

    #[test]
    fn placing_turns_the_gyro_not_the_encoders() {
        let mut w = world(Pose::new(1.0, 1.0, 0.0));
        let enc = w.base.encoders();
        w.place(Pose::new(3.0, 3.0, 1.0));
        assert_eq!(w.base.encoders(), enc);
        assert!((w.base.gyro_heading() - 1.0).abs() < 1e-12);
    }
}
