//! The executor in closed loop with a tiny differential-drive model, in simulated time.
//!
//! Paths: an L, a U-turn, a start facing away from the path, a start off-centre and misaligned,
//! the L again with 100 ms of actuation delay. Checked every frame: the speed, turn-rate and
//! acceleration limits, and that the robot stays in the corridor of the path's cells; at the
//! end: the goal is reached once, within tolerance, and the robot is still.

use std::collections::VecDeque;
use std::time::Duration;

use apprentice::control::executor::{ExecEvent, Executor, Params, PathError, Phase, PoseEstimate};
use apprentice::control::{Cell, Grid, Velocity};

const DT_MS: u64 = 20;
const DT: f64 = 0.02;

fn grid() -> Grid {
    // 10×10 cells of 0.5 m.
    Grid::new(0.0, 0.0, 5.0, 5.0, 10, 10).unwrap()
}

fn cells(v: &[(u16, u16)]) -> Vec<Cell> {
    v.iter().map(|&(c, r)| Cell::new(c, r)).collect()
}

/// A straight run of cells from `a` to `b` (same row or column), both included.
fn run(a: (u16, u16), b: (u16, u16)) -> Vec<(u16, u16)> {
    let mut v = vec![a];
    let (mut c, mut r) = a;
    while (c, r) != b {
        if c < b.0 {
            c += 1
        } else if c > b.0 {
            c -= 1
        } else if r < b.1 {
            r += 1
        } else {
            r -= 1
        }
        v.push((c, r));
    }
    v
}

fn chain(runs: &[Vec<(u16, u16)>]) -> Vec<Cell> {
    let mut v: Vec<(u16, u16)> = Vec::new();
    for r in runs {
        for &c in r {
            if v.last() != Some(&c) {
                v.push(c);
            }
        }
    }
    cells(&v)
}

/// A differential-drive base: integrates (v, ω) exactly along arcs, with an optional delay.
struct Robot {
    x: f64,
    y: f64,
    theta: f64,
    odometer: f64,
    delay: VecDeque<Velocity>,
}

impl Robot {
    fn new(x: f64, y: f64, theta: f64, delay_frames: usize) -> Self {
        Self {
            x,
            y,
            theta,
            odometer: 0.0,
            delay: std::iter::repeat_n(Velocity::ZERO, delay_frames).collect(),
        }
    }

    fn pose(&self) -> PoseEstimate {
        PoseEstimate {
            x: self.x,
            y: self.y,
            theta: self.theta,
            quality: 1.0,
            odometer: self.odometer,
        }
    }

    fn apply(&mut self, cmd: Velocity) {
        self.delay.push_back(cmd);
        let c = self.delay.pop_front().unwrap();
        // Sub-steps: plenty for 20 ms frames.
        let n = 10;
        let h = DT / f64::from(n);
        for _ in 0..n {
            self.x += c.v * self.theta.cos() * h;
            self.y += c.v * self.theta.sin() * h;
            self.theta += c.omega * h;
            self.odometer += c.v * h;
        }
    }
}

/// Distance from the point to the union of the path's cells (0 inside).
fn outside_corridor(g: &Grid, path: &[Cell], x: f64, y: f64) -> f64 {
    path.iter()
        .map(|c| {
            let (cx, cy) = g.centre(*c);
            let dx = ((x - cx).abs() - g.cell_width() / 2.0).max(0.0);
            let dy = ((y - cy).abs() - g.cell_height() / 2.0).max(0.0);
            dx.hypot(dy)
        })
        .fold(f64::INFINITY, f64::min)
}

/// Distance from the point to the polyline through the path's cell centres.
fn off_centre_line(g: &Grid, path: &[Cell], x: f64, y: f64) -> f64 {
    let pts: Vec<(f64, f64)> = path.iter().map(|c| g.centre(*c)).collect();
    if pts.len() == 1 {
        return (x - pts[0].0).hypot(y - pts[0].1);
    }
    pts.windows(2)
        .map(|w| {
            let ((ax, ay), (bx, by)) = (w[0], w[1]);
            let (dx, dy) = (bx - ax, by - ay);
            let u = (((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
            (x - ax - u * dx).hypot(y - ay - u * dy)
        })
        .fold(f64::INFINITY, f64::min)
}

/// A small deterministic noise source (xorshift), uniform in [−1, 1].
struct Noise(u64);

impl Noise {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

struct Trace {
    /// Worst distance from the centre line once the robot has reached the second cell.
    max_off_line: f64,
    goal_events: usize,
    reached: Vec<usize>,
    max_outside: f64,
    time_s: f64,
    robot: Robot,
}

/// Drives `path` from the given start; checks the limits every frame.
fn drive(path: &[Cell], start: (f64, f64, f64), delay_frames: usize, limit_s: f64) -> Trace {
    drive_noisy(path, start, delay_frames, limit_s, 0.0)
}

/// As [`drive`], with the pose estimate off by up to `noise_m` (and `noise_m`·5 rad) per frame.
fn drive_noisy(
    path: &[Cell],
    start: (f64, f64, f64),
    delay_frames: usize,
    limit_s: f64,
    noise_m: f64,
) -> Trace {
    let mut noise = Noise(0x9E37_79B9_7F4A_7C15);
    let g = grid();
    let p = Params::default();
    let mut ex = Executor::new(p, g);
    ex.set_path(path).unwrap();
    let mut robot = Robot::new(start.0, start.1, start.2, delay_frames);
    let mut prev = Velocity::ZERO;
    let mut trace = Trace {
        max_off_line: 0.0,
        goal_events: 0,
        reached: vec![],
        max_outside: 0.0,
        time_s: 0.0,
        robot: Robot::new(0.0, 0.0, 0.0, 0),
    };
    let frames = (limit_s / DT) as u64;
    let mut settled = 0;
    for k in 0..frames {
        let now = Duration::from_millis(k * DT_MS);
        let mut pose = robot.pose();
        pose.x += noise_m * noise.next();
        pose.y += noise_m * noise.next();
        pose.theta += 5.0 * noise_m * noise.next();
        let out = ex.step(&pose, now);
        let c = out.cmd;
        assert!(c.v.abs() <= p.max_speed + 1e-9, "speed {c:?} at {now:?}");
        assert!(
            c.omega.abs() <= p.max_turn_rate + 1e-9,
            "turn rate {c:?} at {now:?}"
        );
        if k > 0 {
            assert!(
                (c.v - prev.v).abs() <= p.max_accel * DT + 1e-9,
                "acceleration {prev:?} → {c:?} at {now:?}"
            );
            assert!(
                (c.omega - prev.omega).abs() <= p.max_angular_accel * DT + 1e-9,
                "angular acceleration {prev:?} → {c:?} at {now:?}"
            );
        }
        prev = c;
        if let Some((i, cell)) = out.reached {
            assert_eq!(path[i], cell);
            trace.reached.push(i);
        }
        if out.event == Some(ExecEvent::GoalReached) {
            trace.goal_events += 1;
            trace.time_s = k as f64 * DT;
        }
        assert!(!matches!(out.event, Some(ExecEvent::BumpBlocked { .. })));
        robot.apply(c);
        trace.max_outside = trace
            .max_outside
            .max(outside_corridor(&g, path, robot.x, robot.y));
        if trace.reached.iter().any(|&i| i >= 1) {
            trace.max_off_line = trace
                .max_off_line
                .max(off_centre_line(&g, path, robot.x, robot.y));
        }
        if trace.goal_events > 0 && c == Velocity::ZERO {
            settled += 1;
            if settled > 2 * delay_frames + 10 {
                break;
            }
        }
    }
    assert_eq!(
        ex.phase(),
        Phase::Arrived,
        "did not arrive in {limit_s} s; at ({:.3}, {:.3})",
        robot.x,
        robot.y
    );
    trace.robot = robot;
    trace
}

fn assert_arrived(path: &[Cell], t: &Trace, tolerance: f64) {
    let (gx, gy) = grid().centre(*path.last().unwrap());
    let d = (t.robot.x - gx).hypot(t.robot.y - gy);
    assert_eq!(t.goal_events, 1, "goal reported exactly once");
    assert!(d <= tolerance, "stopped {d:.3} m from the goal centre");
    eprintln!(
        "arrived {d:.4} m from the goal centre after {:.2} s; worst {:.4} m outside the corridor, {:.4} m off the centre line",
        t.time_s, t.max_outside, t.max_off_line
    );
    let mut sorted = t.reached.clone();
    sorted.dedup();
    assert!(
        sorted.windows(2).all(|w| w[0] < w[1]),
        "progress only goes forward: {:?}",
        t.reached
    );
    assert_eq!(t.reached.last(), Some(&(path.len() - 1)));
}

#[test]
fn l_shaped_path() {
    let path = chain(&[run((1, 1), (6, 1)), run((6, 1), (6, 6))]);
    let (x, y) = grid().centre(path[0]);
    let t = drive(&path, (x, y, 0.0), 0, 60.0);
    assert_arrived(&path, &t, Params::default().arrival_tolerance);
    assert!(
        t.max_outside < 0.005,
        "left the corridor by {:.3} m",
        t.max_outside
    );
    assert_eq!(
        t.reached,
        (0..path.len()).collect::<Vec<_>>(),
        "every cell reported once, in order"
    );
    assert!(
        t.max_off_line < 0.03,
        "strayed {:.3} m from the centre line",
        t.max_off_line
    );
    // 5 m at ≤ 0.25 m/s is 20 s; plus one turn and the ramps.
    assert!(t.time_s > 20.0 && t.time_s < 30.0, "took {} s", t.time_s);
}

#[test]
fn u_turn() {
    let path = chain(&[
        run((1, 2), (6, 2)),
        run((6, 2), (6, 3)),
        run((6, 3), (1, 3)),
    ]);
    let (x, y) = grid().centre(path[0]);
    let t = drive(&path, (x, y, 0.0), 0, 60.0);
    assert_arrived(&path, &t, Params::default().arrival_tolerance);
    assert!(
        t.max_outside < 0.005,
        "left the corridor by {:.3} m",
        t.max_outside
    );
    assert!(
        t.max_off_line < 0.03,
        "strayed {:.3} m from the centre line",
        t.max_off_line
    );
}

#[test]
fn starts_facing_away_from_the_path() {
    // Facing east, the path goes west: a half turn in place first.
    let path = cells(&run((6, 5), (1, 5)));
    let (x, y) = grid().centre(path[0]);
    let t = drive(&path, (x, y, 0.0), 0, 60.0);
    assert_arrived(&path, &t, Params::default().arrival_tolerance);
    assert!(
        t.max_outside < 0.005,
        "left the corridor by {:.3} m",
        t.max_outside
    );
}

#[test]
fn starts_off_centre_and_misaligned() {
    let path = chain(&[
        run((2, 2), (2, 5)),
        run((2, 5), (7, 5)),
        run((7, 5), (7, 8)),
    ]);
    // Cell (2,2) spans [1.0, 1.5] × [1.0, 1.5]: start near its south-east corner, facing
    // roughly south-west — away from the path.
    let t = drive(&path, (1.43, 1.08, -2.3), 0, 80.0);
    assert_arrived(&path, &t, Params::default().arrival_tolerance);
    assert!(
        t.max_outside < 0.005,
        "left the corridor by {:.3} m",
        t.max_outside
    );
}

#[test]
fn starts_outside_the_first_cell() {
    // The robot is one cell off the path's start: it drives to the first centre, then on.
    let path = cells(&run((3, 3), (3, 7)));
    let t = drive(&path, (2.2, 1.7, 0.5), 0, 60.0);
    assert_arrived(&path, &t, Params::default().arrival_tolerance);
}

#[test]
fn single_cell_path_centres_the_robot() {
    let path = cells(&[(4, 4)]);
    let t = drive(&path, (2.38, 2.1, 1.0), 0, 30.0);
    assert_arrived(&path, &t, Params::default().arrival_tolerance);
}

#[test]
fn l_shaped_path_with_a_noisy_pose() {
    // ±2 cm and ±0.1 rad of fresh noise every frame (StarGazer repeatability is ~2 cm).
    let path = chain(&[run((1, 1), (6, 1)), run((6, 1), (6, 6))]);
    let (x, y) = grid().centre(path[0]);
    let t = drive_noisy(&path, (x, y, 0.0), 0, 60.0, 0.02);
    assert_arrived(&path, &t, Params::default().arrival_tolerance + 0.02);
    assert!(
        t.max_outside < 0.01,
        "left the corridor by {:.3} m",
        t.max_outside
    );
    assert!(
        t.max_off_line < 0.08,
        "strayed {:.3} m from the centre line",
        t.max_off_line
    );
}

#[test]
fn l_shaped_path_with_actuation_delay() {
    // ~200 ms from command to motion has been reported on a real Kobuki; 100 ms here.
    let path = chain(&[run((1, 1), (6, 1)), run((6, 1), (6, 6))]);
    let (x, y) = grid().centre(path[0]);
    let t = drive(&path, (x, y, 0.0), 5, 60.0);
    assert_arrived(&path, &t, 2.0 * Params::default().arrival_tolerance);
    assert!(
        t.max_outside < 0.05,
        "left the corridor by {:.3} m",
        t.max_outside
    );
}

// ---------------------------------------------------------------- bumps and blocks

/// Drives east along row 1 from (1,1) to (8,1); returns the executor and robot once the robot
/// is at `x_stop`.
fn drive_until(x_stop: f64) -> (Executor, Robot, Duration, Vec<Cell>) {
    let path = cells(&run((1, 1), (8, 1)));
    let mut ex = Executor::new(Params::default(), grid());
    ex.set_path(&path).unwrap();
    let (x, y) = grid().centre(path[0]);
    let mut robot = Robot::new(x, y, 0.0, 0);
    let mut k = 0;
    while robot.x < x_stop {
        let out = ex.step(&robot.pose(), Duration::from_millis(k * DT_MS));
        robot.apply(out.cmd);
        k += 1;
        assert!(k < 10_000);
    }
    (ex, robot, Duration::from_millis(k * DT_MS), path)
}

#[test]
fn bump_stops_in_the_same_frame_backs_off_reports_and_holds() {
    let (mut ex, mut robot, now, _) = drive_until(1.9); // cell (3,1), 0.1 m before its east edge
    assert!(ex.last_command().v > 0.2, "cruising");
    let pose = robot.pose();
    ex.bump(&pose, now);
    let out = ex.step(&pose, now);
    assert_eq!(out.cmd, Velocity::ZERO, "stopped in the frame of the bump");
    assert_eq!(ex.phase(), Phase::BackingOff);
    assert_eq!(
        ex.set_path(&cells(&[(3, 1), (3, 2)])),
        Err(PathError::BackingOff)
    );

    let odo0 = robot.odometer;
    let mut blocked = None;
    let mut prev = Velocity::ZERO;
    let p = Params::default();
    let mut k = 1;
    while blocked.is_none() {
        let out = ex.step(&robot.pose(), now + Duration::from_millis(k * DT_MS));
        assert!(
            out.cmd.v <= 0.0 && out.cmd.omega == 0.0,
            "straight back: {:?}",
            out.cmd
        );
        assert!(out.cmd.v >= -p.backoff_speed - 1e-9);
        assert!((out.cmd.v - prev.v).abs() <= p.max_accel * DT + 1e-9);
        prev = out.cmd;
        if let Some(ExecEvent::BumpBlocked { cell }) = out.event {
            assert_eq!(out.cmd, Velocity::ZERO, "reports only once still");
            blocked = Some(cell);
        }
        robot.apply(out.cmd);
        k += 1;
        assert!(k < 500, "back-off never ended");
    }
    let backed = odo0 - robot.odometer;
    assert!(
        (backed - p.backoff_distance).abs() < 0.02,
        "backed off {backed:.3} m"
    );
    // Contact point 0.2 m ahead of x = 1.9 is in cell (4,1).
    assert_eq!(blocked, Some(Some(Cell::new(4, 1))));
    assert_eq!(ex.phase(), Phase::AwaitingPath);

    // The re-plan may take as long as it likes: the robot holds still.
    for j in 0..1500 {
        let out = ex.step(&robot.pose(), now + Duration::from_millis((k + j) * DT_MS));
        assert_eq!(out.cmd, Velocity::ZERO);
        assert_eq!(out.event, None);
    }
    // A new path from the current cell sets it going again.
    let here = grid().cell_of(robot.x, robot.y).unwrap();
    assert_eq!(here, Cell::new(3, 1));
    ex.set_path(&cells(&[(3, 1), (3, 2), (4, 2), (5, 2)]))
        .unwrap();
    let mut moved = false;
    for j in 0..200 {
        let out = ex.step(
            &robot.pose(),
            now + Duration::from_millis((k + 1500 + j) * DT_MS),
        );
        robot.apply(out.cmd);
        moved |= out.cmd.omega.abs() > 0.1 || out.cmd.v > 0.05;
    }
    assert!(moved);
}

#[test]
fn bump_with_the_contact_in_the_robots_own_cell_blocks_the_next_path_cell() {
    let (mut ex, robot, now, _) = drive_until(1.6); // cell (3,1); 1.6 + 0.2 is still in (3,1)
    ex.bump(&robot.pose(), now);
    let cell = back_off(&mut ex, robot, now);
    assert_eq!(cell, Some(Cell::new(4, 1)));
}

fn back_off(ex: &mut Executor, mut robot: Robot, now: Duration) -> Option<Cell> {
    for k in 0..500 {
        let out = ex.step(&robot.pose(), now + Duration::from_millis(k * DT_MS));
        if let Some(ExecEvent::BumpBlocked { cell }) = out.event {
            return cell;
        }
        robot.apply(out.cmd);
    }
    panic!("no report");
}

#[test]
fn bump_in_the_goal_cell_is_arrival() {
    let path = cells(&run((1, 1), (3, 1)));
    let mut ex = Executor::new(Params::default(), grid());
    ex.set_path(&path).unwrap();
    let (x, y) = grid().centre(path[0]);
    let mut robot = Robot::new(x, y, 0.0, 0);
    let mut k = 0;
    while robot.x < 1.55 {
        let out = ex.step(&robot.pose(), Duration::from_millis(k * DT_MS));
        robot.apply(out.cmd);
        k += 1;
    }
    let now = Duration::from_millis(k * DT_MS);
    ex.bump(&robot.pose(), now);
    let mut events = vec![];
    for j in 0..300 {
        let out = ex.step(&robot.pose(), now + Duration::from_millis(j * DT_MS));
        events.extend(out.event);
        robot.apply(out.cmd);
    }
    assert_eq!(events, vec![ExecEvent::GoalReached]);
    assert_eq!(ex.phase(), Phase::Arrived);
}

#[test]
fn stuck_back_off_ends_by_timeout() {
    let (mut ex, robot, now, _) = drive_until(1.9);
    let pose = robot.pose();
    ex.bump(&pose, now);
    // The wheels never move (odometer frozen): the back-off still ends.
    let mut reported = false;
    for k in 0..400 {
        let out = ex.step(&pose, now + Duration::from_millis(k * DT_MS));
        if matches!(out.event, Some(ExecEvent::BumpBlocked { .. })) {
            reported = true;
            let t = k as f64 * DT;
            // 0.15 m / 0.1 m/s · 2 + 1 s = 4 s, plus the ramp down.
            assert!((4.0..4.5).contains(&t), "ended after {t} s");
            break;
        }
    }
    assert!(reported);
}

#[test]
fn block_of_the_cell_ahead_stops_and_holds_without_backing_off() {
    let (mut ex, mut robot, now, _) = drive_until(1.6); // in (3,1), heading for (4,1)
    assert_eq!(
        ex.path()[ex.progress().target],
        Cell::new(4, 1),
        "driving into (4,1)"
    );
    ex.block(Cell::new(4, 1));
    assert_eq!(ex.phase(), Phase::AwaitingPath);
    let p = Params::default();
    let mut prev = ex.last_command();
    for k in 0..500 {
        let out = ex.step(&robot.pose(), now + Duration::from_millis(k * DT_MS));
        assert!(out.cmd.v >= 0.0, "no back-off");
        assert!(
            (out.cmd.v - prev.v).abs() <= p.max_accel * DT + 1e-9,
            "a controlled stop"
        );
        assert_eq!(out.event, None);
        prev = out.cmd;
        robot.apply(out.cmd);
    }
    assert_eq!(ex.last_command(), Velocity::ZERO);
    assert_eq!(
        grid().cell_of(robot.x, robot.y),
        Some(Cell::new(3, 1)),
        "stopped before the blocked cell"
    );
}

#[test]
fn block_further_ahead_stops_before_it_and_does_not_report_the_goal() {
    let (mut ex, mut robot, now, _) = drive_until(1.1);
    ex.block(Cell::new(6, 1));
    let mut events = vec![];
    for k in 1..2000 {
        let out = ex.step(&robot.pose(), now + Duration::from_millis(k * DT_MS));
        events.extend(out.event);
        robot.apply(out.cmd);
    }
    assert!(events.is_empty(), "{events:?}");
    assert_eq!(ex.phase(), Phase::AwaitingPath);
    let (cx, cy) = grid().centre(Cell::new(5, 1));
    let d = (robot.x - cx).hypot(robot.y - cy);
    assert!(
        d < Params::default().arrival_tolerance,
        "held {d:.3} m from the centre of (5,1)"
    );
}

#[test]
fn block_behind_or_off_the_path_changes_nothing() {
    let (mut ex, mut robot, now, path) = drive_until(2.1); // in (4,1)
    ex.block(Cell::new(2, 1));
    ex.block(Cell::new(5, 5));
    assert_eq!(ex.phase(), Phase::Following);
    let mut goal = false;
    for k in 1..3000 {
        let out = ex.step(&robot.pose(), now + Duration::from_millis(k * DT_MS));
        goal |= out.event == Some(ExecEvent::GoalReached);
        robot.apply(out.cmd);
    }
    assert!(goal);
    assert_eq!(grid().cell_of(robot.x, robot.y), path.last().copied());
}

#[test]
fn poor_pose_holds_still_until_it_recovers() {
    let (mut ex, mut robot, now, _) = drive_until(1.6);
    let mut k = 1;
    for _ in 0..100 {
        let mut pose = robot.pose();
        pose.quality = 0.1;
        let out = ex.step(&pose, now + Duration::from_millis(k * DT_MS));
        robot.apply(out.cmd);
        k += 1;
    }
    assert_eq!(ex.last_command(), Velocity::ZERO);
    assert!(ex.progress().poor_pose);
    let x = robot.x;
    for _ in 0..50 {
        let out = ex.step(&robot.pose(), now + Duration::from_millis(k * DT_MS));
        robot.apply(out.cmd);
        k += 1;
    }
    assert!(robot.x > x + 0.05, "moving again");
    assert!(!ex.progress().poor_pose);
}

#[test]
fn nan_pose_is_a_poor_pose() {
    let (mut ex, robot, now, _) = drive_until(1.6);
    let mut pose = robot.pose();
    pose.x = f64::NAN;
    for k in 1..100 {
        let out = ex.step(&pose, now + Duration::from_millis(k * DT_MS));
        assert!(out.cmd.v.is_finite() && out.cmd.omega.is_finite());
    }
    assert_eq!(ex.last_command(), Velocity::ZERO);
}

#[test]
fn stop_ramps_and_halt_is_immediate() {
    let (mut ex, robot, now, _) = drive_until(1.6);
    let v0 = ex.last_command().v;
    ex.stop();
    assert_eq!(ex.phase(), Phase::Idle);
    let out = ex.step(&robot.pose(), now);
    assert!(
        (out.cmd.v - (v0 - Params::default().max_accel * DT)).abs() < 1e-9,
        "ramps down"
    );
    ex.halt();
    let out = ex.step(&robot.pose(), now + Duration::from_millis(DT_MS));
    assert_eq!(out.cmd, Velocity::ZERO);
    assert!(ex.path().is_empty());
}

#[test]
fn bad_paths_are_refused() {
    let mut ex = Executor::new(Params::default(), grid());
    assert_eq!(ex.set_path(&[]), Err(PathError::Empty));
    assert_eq!(
        ex.set_path(&cells(&[(1, 1), (2, 2)])),
        Err(PathError::NotContiguous { index: 1 })
    );
    assert_eq!(
        ex.set_path(&cells(&[(1, 1), (1, 1)])),
        Err(PathError::NotContiguous { index: 1 })
    );
    assert_eq!(
        ex.set_path(&cells(&[(9, 1), (10, 1)])),
        Err(PathError::OutsideGrid {
            index: 1,
            cell: Cell::new(10, 1)
        })
    );
    let long: Vec<Cell> = (0..101)
        .map(|i| {
            Cell::new(
                if (i / 10) % 2 == 0 {
                    i % 10
                } else {
                    9 - i % 10
                },
                i / 10,
            )
        })
        .collect();
    assert_eq!(
        ex.set_path(&long),
        Err(PathError::TooLong {
            len: 101,
            capacity: 100
        })
    );
    assert_eq!(ex.phase(), Phase::Idle);
}

#[test]
fn replan_while_moving_keeps_the_velocity_continuous() {
    let (mut ex, mut robot, now, _) = drive_until(1.6);
    let v = ex.last_command();
    ex.set_path(&cells(&[(3, 1), (4, 1), (4, 2), (4, 3)]))
        .unwrap();
    let out = ex.step(&robot.pose(), now);
    assert!((out.cmd.v - v.v).abs() <= Params::default().max_accel * DT + 1e-9);
    let mut goal = false;
    for k in 2..2000 {
        let out = ex.step(&robot.pose(), now + Duration::from_millis(k * DT_MS));
        goal |= out.event == Some(ExecEvent::GoalReached);
        robot.apply(out.cmd);
    }
    assert!(goal);
    assert_eq!(grid().cell_of(robot.x, robot.y), Some(Cell::new(4, 3)));
}

// ---------------------------------------------------------------- random paths

mod random_paths {
    use super::*;
    use proptest::prelude::*;

    /// A self-avoiding walk of up to `len` cells on the 10×10 grid from `start`.
    fn walk(start: (u16, u16), moves: &[u8]) -> Vec<Cell> {
        let mut v = vec![start];
        for &m in moves {
            let (c, r) = *v.last().unwrap();
            let next = match m % 4 {
                0 if c + 1 < 10 => (c + 1, r),
                1 if r + 1 < 10 => (c, r + 1),
                2 if c > 0 => (c - 1, r),
                3 if r > 0 => (c, r - 1),
                _ => continue,
            };
            if !v.contains(&next) {
                v.push(next);
            }
        }
        cells(&v)
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

        /// Any path, any start pose inside its first cell: the goal is reached, the robot stays
        /// in the corridor and within the limits (checked by `drive`).
        #[test]
        fn any_path_from_any_pose_in_its_first_cell(
            start in (0u16..10, 0u16..10),
            moves in prop::collection::vec(any::<u8>(), 1..30),
            off in (-0.2f64..0.2, -0.2f64..0.2),
            heading in -std::f64::consts::PI..std::f64::consts::PI,
        ) {
            let path = walk(start, &moves);
            let (cx, cy) = grid().centre(path[0]);
            let t = drive(&path, (cx + off.0, cy + off.1, heading), 0, 200.0);
            assert_arrived(&path, &t, Params::default().arrival_tolerance);
            prop_assert!(t.max_outside < 0.01, "left the corridor by {:.3} m on {:?}", t.max_outside, path);
        }

        /// The same with 60 ms of actuation delay and ±1 cm / ±0.05 rad of pose noise.
        #[test]
        fn any_path_with_delay_and_noise(
            start in (0u16..10, 0u16..10),
            moves in prop::collection::vec(any::<u8>(), 1..30),
            off in (-0.2f64..0.2, -0.2f64..0.2),
            heading in -std::f64::consts::PI..std::f64::consts::PI,
        ) {
            let path = walk(start, &moves);
            let (cx, cy) = grid().centre(path[0]);
            let t = drive_noisy(&path, (cx + off.0, cy + off.1, heading), 3, 200.0, 0.01);
            assert_arrived(&path, &t, Params::default().arrival_tolerance + 0.02);
            prop_assert!(t.max_outside < 0.05, "left the corridor by {:.3} m on {:?}", t.max_outside, path);
        }
    }
}
