//! `apprentice sim`: the real daemon against simulated hardware, with a scripted operator.
//!
//! The daemon runs in this process — the very [`Daemon`] of `apprentice run`, with its serial
//! code on the pseudo-terminals of hw-mocks, its iceoryx2 services in a domain of its own and
//! the simulator's clock — and a scripted person ([`operator::DaemonOperator`]) works it
//! through the simulated base's buttons and the daemon's teleop and control services:
//!
//! 1. **teach**: B0, drive the default route cell by cell by teleop, B0 → the daemon cleans the
//!    recording and learns in-process → Ready;
//! 2. **taught**: the robot carried to the taught start, B1 → it drives the route to the goal;
//! 3. **blocked corner**: an obstacle on a taught corner → bump → re-plan → goal;
//! 4. **other start**: the obstacle gone (`ctl unblock`), the robot carried to a cell off the
//!    route, B1 → it joins the route → goal.
//!
//! Every drive's cells come from the simulator's ground truth, not from the daemon's own
//! estimate, so the summary says where the robot really went.

pub mod artifacts;
pub mod operator;
pub mod route;
pub mod summary;
pub mod world;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use hw_mocks::{Button, Cell, Condition, Pose, Scenario, ScenarioReport, Simulation, TimeMode};

use crate::daemon::{Daemon, DaemonOptions, SimulatedClock};
use crate::diag::IpcSettings;
use operator::DaemonOperator;
use summary::{CellPair, Files, Run, Summary, dedup, joined_at, pair};
pub use world::World;

/// What to simulate and where to put the results.
#[derive(Debug, Clone)]
pub struct SimOptions {
    pub out: PathBuf,
    pub seed: u64,
    pub realtime: bool,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            out: PathBuf::from("out"),
            seed: 1,
            realtime: false,
        }
    }
}

/// One drive of the built-in script.
struct RunPlan {
    name: &'static str,
    start: Cell,
    /// Heading the robot is put down with, rad.
    heading: f64,
    obstacles: Vec<Cell>,
}

/// Simulated-time limits of the phases.
const LOCALISE_TIMEOUT: f64 = 30.0;
const MODE_TIMEOUT: f64 = 5.0;
/// Learning runs on real time while simulated time flies (fast mode is ~40× real time), so
/// this is generous in simulated seconds.
const LEARN_TIMEOUT: f64 = 3600.0;
const DRIVE_TIMEOUT: f64 = 300.0;
/// Real time the daemon gets to open the simulated ports before the world starts anyway.
const PORTS_WAIT: Duration = Duration::from_secs(10);

/// The other start: off the route, inside the S's first bend, so the drive has to find its
/// way onto the taught route (the learned policy joins it at (5,3)).
const OTHER_START: (u32, u32) = (3, 3);

/// Runs the whole script. Always returns a summary (also written to `out/summary.json`); its
/// `error` names the first phase that failed. `Err` only when nothing could be started or the
/// output directory cannot be written.
pub fn run(opts: &SimOptions, progress: &mut dyn FnMut(&str)) -> Result<Summary, String> {
    let wall = Instant::now();
    std::fs::create_dir_all(&opts.out).map_err(|e| {
        format!(
            "cannot create the output directory {}: {e}",
            opts.out.display()
        )
    })?;
    // A previous run's files must not pass for this run's if it fails early.
    artifacts::remove_previous(&opts.out)?;
    let state = TempDir::new("apprentice-sim-state")?;

    let route = route::default_route();
    let world = World {
        seed: opts.seed,
        mode: if opts.realtime {
            TimeMode::Realtime
        } else {
            TimeMode::Fast
        },
        start: pose_in(
            &World::default(),
            route[0],
            route::heading(route[0], route[1]),
        ),
        ..World::default()
    };
    let grid = world.grid();
    let sim = world
        .builder()
        .capture_dir(&opts.out)
        .start()
        .map_err(|e| format!("cannot start the simulation: {e}"))?;
    let ipc = IpcSettings::isolated("sim");
    let config = world.config(&sim, state.path(), ipc.clone());
    let clock = Arc::new(SimulatedClock::new(sim.clock()));
    let mut dopts = DaemonOptions::new(config, clock);
    dopts.node_name = "apprentice-sim-daemon".into();
    let daemon = Daemon::start(dopts).map_err(|e| format!("cannot start the daemon: {e}"))?;
    for w in &daemon.report().warnings {
        progress(&format!("daemon warning: {w}"));
    }
    // The daemon's diagnostics are in a domain of their own (another sim, or a robot daemon on
    // this machine, is not disturbed): say how to watch it.
    if let (Some(prefix), Some(root)) = (&ipc.prefix, &ipc.root) {
        progress(&format!(
            "sim: watch it with `apprentice diag --prefix {prefix} --ipc-root {}`",
            root.display()
        ));
    }
    // The world starts with the first scenario: let the daemon open both ports first, so the
    // lockstep never waits for a host that is not there yet.
    let health = daemon.health();
    let opening = Instant::now();
    while !(health
        .kobuki_open
        .load(std::sync::atomic::Ordering::Acquire)
        && health
            .stargazer_open
            .load(std::sync::atomic::Ordering::Acquire))
        && opening.elapsed() < PORTS_WAIT
    {
        std::thread::sleep(Duration::from_millis(2));
    }
    let mut op = match DaemonOperator::connect(&ipc, sim.truth()) {
        Ok(op) => op,
        Err(e) => {
            daemon.request_stop();
            sim.resume();
            let _ = daemon.join();
            let _ = ipc.remove_isolated_leftovers();
            return Err(e);
        }
    };

    let mut s = Summary {
        taught_cells: Vec::new(),
        learned: None,
        runs: Vec::new(),
        seed: opts.seed,
        realtime: opts.realtime,
        sim_s: 0.0,
        wall_s: 0.0,
        files: Files {
            summary: "summary.json".into(),
            ..Files::default()
        },
        error: None,
    };
    let corner = route::corners(&route).get(1).copied().unwrap_or(route[1]);
    let result = script(
        &sim, &mut op, &grid, &route, corner, &daemon, &mut s, progress,
    );
    if let Err(e) = &result {
        progress(&format!("sim: FAILED: {e}"));
        s.error = Some(e.clone());
    }
    s.sim_s = sim.clock().now().as_secs_f64();

    // The daemon stops first, as on SIGTERM (its last frame stops the base; the world, held
    // where the script ended, still has the ports open, so this is not a lost device), then
    // the world: the captures end there.
    drop(op);
    daemon.request_stop();
    if let Err(e) = daemon.join()
        && s.error.is_none()
    {
        s.error = Some(format!("the daemon stopped with an error: {e}"));
    }
    // Every node of the sim's domain is gone now.
    if let Err(e) = ipc.remove_isolated_leftovers() {
        progress(&format!("warning: {e}"));
    }
    let report = sim.shutdown();
    match report {
        Ok(r) => {
            for e in &r.errors {
                progress(&format!("simulation: {e}"));
            }
            for name in ["kobuki.apcap", "stargazer.apcap"] {
                if opts.out.join(name).exists() {
                    s.files.captures.push(name.into());
                }
            }
        }
        Err(e) => {
            if s.error.is_none() {
                s.error = Some(format!("the simulation failed: {e}"));
            }
        }
    }

    // The demonstration and the model the daemon wrote, copied out of its state directory.
    let st = crate::daemon::StateDir::new(state.path());
    match artifacts::copy_outputs(&st, &opts.out) {
        Ok((demo, model)) => {
            // The report names the daemon's state directory, which goes away: name the copy.
            if let (Some(m), Some(obj)) =
                (&model, s.learned.as_mut().and_then(|l| l.as_object_mut()))
            {
                obj.insert(
                    "model".into(),
                    opts.out.join(m).display().to_string().into(),
                );
            }
            s.files.demonstration = demo;
            s.files.model = model;
        }
        Err(e) => progress(&format!("warning: {e}")),
    }
    match artifacts::plots(&opts.out, &s, corner) {
        Ok(names) => s.files.plots = names,
        Err(e) => {
            progress(&format!("warning: plots: {e}"));
            if s.error.is_none() {
                s.error = Some(format!("plots: {e}"));
            }
        }
    }
    s.wall_s = wall.elapsed().as_secs_f64();
    artifacts::write_summary(&opts.out.join(&s.files.summary), &s)?;
    Ok(s)
}

/// Where a robot put down in `cell`, facing `heading`, stands.
fn pose_in(world: &World, cell: Cell, heading: f64) -> Pose {
    let (x, y) = world.grid().cell_centre(cell);
    Pose::new(x, y, heading)
}

fn scenario_err(e: hw_mocks::ScenarioError) -> String {
    e.to_string()
}

#[allow(clippy::too_many_arguments)]
fn script(
    sim: &Simulation,
    op: &mut DaemonOperator,
    grid: &hw_mocks::Grid,
    route: &[Cell],
    corner: Cell,
    daemon: &Daemon,
    s: &mut Summary,
    progress: &mut dyn FnMut(&str),
) -> Result<(), String> {
    // 1. Teach.
    progress(&format!(
        "sim: [1/4] teaching the default route by teleop ({} cells, {} turns)",
        route.len(),
        route::corners(route).len()
    ));
    let host = |c: &str| Condition::Host(c.to_owned());
    let bring_up = Scenario::new()
        .wait_until(host("localised"), LOCALISE_TIMEOUT)
        .wait(0.5)
        .press(Button::B0)
        .wait_until(host("mode teaching"), MODE_TIMEOUT);
    let teach = route::pilot(grid, route, bring_up)
        .wait(0.5)
        .press(Button::B0)
        .wait_until(host("mode ready"), LEARN_TIMEOUT);
    let t0 = sim.clock().now();
    let wall = Instant::now();
    sim.run_scenario(&polled(teach), op).map_err(|e| {
        format!(
            "teaching: {}; recent daemon events: {}",
            scenario_err(e),
            op.recent_events(6)
        )
    })?;
    let report = artifacts::learn_report(daemon.state_dir())?;
    s.taught_cells = artifacts::report_cells(&report);
    let reproduced = report["reproduced"].as_bool() == Some(true);
    progress(&format!(
        "sim: learned in {:.0} ms ({} order {}, {} iterations, reproduced: {}); taught and \
         learned in {:.1} s simulated, {:.1} s wall",
        report["total_ms"].as_f64().unwrap_or(f64::NAN),
        report["basis"].as_str().unwrap_or("?"),
        report["order"]
            .as_u64()
            .map_or("-".to_string(), |o| o.to_string()),
        report["iterations"].as_u64().unwrap_or(0),
        reproduced,
        (sim.clock().now() - t0).as_secs_f64(),
        wall.elapsed().as_secs_f64()
    ));
    s.learned = Some(report);
    if !reproduced {
        return Err("learning: the learned policy does not reproduce the demonstration".into());
    }

    // 2–4. Drive.
    let other = Cell::new(OTHER_START.0, OTHER_START.1);
    let plans = [
        RunPlan {
            name: "taught",
            start: route[0],
            heading: route::heading(route[0], route[1]),
            obstacles: vec![],
        },
        RunPlan {
            name: "blocked corner",
            start: route[0],
            heading: route::heading(route[0], route[1]),
            obstacles: vec![corner],
        },
        RunPlan {
            name: "other start",
            start: other,
            heading: 0.0,
            obstacles: vec![],
        },
    ];
    let world = World::default();
    let mut blocked_now: Vec<Cell> = Vec::new();
    for (i, plan) in plans.iter().enumerate() {
        progress(&format!(
            "sim: [{}/4] run '{}' from {},{}{}",
            i + 2,
            plan.name,
            plan.start.col,
            plan.start.row,
            if plan.obstacles.is_empty() {
                String::new()
            } else {
                format!(
                    ", obstacle on {}",
                    plan.obstacles
                        .iter()
                        .map(|c| format!("{},{}", c.col, c.row))
                        .collect::<Vec<_>>()
                        .join(" ")
                )
            }
        ));
        // The room for this run: obstacles placed or taken away, and cells the daemon marked
        // blocked in an earlier run unblocked by `ctl` (they are kept across drives).
        let mut prep = Scenario::new();
        for c in &blocked_now {
            if !plan.obstacles.contains(c) {
                prep = prep
                    .obstacle(c.col, c.row, false)
                    .control(&format!("unblock {},{}", c.col, c.row));
            }
        }
        for c in &plan.obstacles {
            prep = prep.obstacle(c.col, c.row, true);
        }
        let p = pose_in(&world, plan.start, plan.heading);
        let prep = prep
            .place(p.x, p.y, p.theta)
            .wait(1.0)
            .wait_until(host("ctl-answered"), MODE_TIMEOUT)
            .wait_until(host("localised"), LOCALISE_TIMEOUT)
            .wait_until(
                host(&format!(
                    "daemon-cell {},{}",
                    plan.start.col, plan.start.row
                )),
                LOCALISE_TIMEOUT,
            )
            .wait(0.5);
        let mut run = Run {
            name: plan.name.into(),
            start: pair(plan.start),
            blocked: plan.obstacles.iter().map(|c| pair(*c)).collect(),
            replans: 0,
            bumps: 0,
            cells: Vec::new(),
            reached_goal: false,
            time_s: 0.0,
            joined_route_at: None,
            error: None,
        };
        let wall = Instant::now();
        let outcome = sim
            .run_scenario(&polled(prep), op)
            .map_err(|e| format!("run '{}': preparing: {}", plan.name, scenario_err(e)))
            .and_then(|_| op.reset_counters())
            .and_then(|()| drive(sim, op, plan.name));
        blocked_now = plan.obstacles.clone();
        let (t_start, t_end) = match &outcome {
            Ok(r) => (r.started, r.finished),
            Err(_) => (sim.clock().now(), sim.clock().now()),
        };
        let counters = op.counters()?;
        run.replans = counters.replans_status.max(counters.replan_events);
        run.bumps = counters.bumps;
        run.cells = driven_cells(sim, grid, t_start, t_end);
        run.time_s = (t_end - t_start).as_secs_f64();
        run.reached_goal = outcome.is_ok() && counters.goals > 0;
        run.joined_route_at = joined_at(&run.cells, &s.taught_cells);
        if let Err(e) = &outcome {
            run.error = Some(e.clone());
        }
        progress(&format!(
            "sim: run '{}': {} in {:.1} s simulated ({:.1} s wall with the set-up), {} cells, \
             {} re-plan(s), {} bump(s)",
            plan.name,
            if run.reached_goal {
                "reached the goal"
            } else {
                "did NOT reach the goal"
            },
            run.time_s,
            wall.elapsed().as_secs_f64(),
            run.cells.len(),
            run.replans,
            run.bumps
        ));
        s.runs.push(run);
        outcome?;
    }
    Ok(())
}

/// How often a waiting step looks at its condition (simulated time). Each look waits (real
/// time) for the daemon's status to catch up with the held world, so looking every tick would
/// slow the simulation several-fold; a tenth of a second is the resolution of the run times.
const POLL: Duration = Duration::from_millis(100);

fn polled(mut sc: Scenario) -> Scenario {
    sc.poll_period = POLL;
    sc
}

/// B1, then wait for the destination. Returns the scenario report (started = the press).
fn drive(sim: &Simulation, op: &mut DaemonOperator, name: &str) -> Result<ScenarioReport, String> {
    let host = |c: &str| Condition::Host(c.to_owned());
    let sc = Scenario::new()
        .press(Button::B1)
        .wait_until(host("mode driving"), MODE_TIMEOUT)
        .wait_until(host("goal-reached"), DRIVE_TIMEOUT);
    sim.run_scenario(&polled(sc), op).map_err(|e| {
        format!(
            "run '{name}': {}; recent daemon events: {}",
            scenario_err(e),
            op.recent_events(6)
        )
    })
}

/// The cells the robot really passed through between `t0` and `t1` (ground truth).
fn driven_cells(
    sim: &Simulation,
    grid: &hw_mocks::Grid,
    t0: Duration,
    t1: Duration,
) -> Vec<CellPair> {
    dedup(
        sim.truth()
            .track()
            .iter()
            .filter(|p| p.t >= t0 && p.t <= t1)
            .filter_map(|p| grid.cell_of(p.pose.x, p.pose.y))
            .map(pair),
    )
}

/// A directory under the system's temporary directory, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Result<Self, String> {
        use std::sync::atomic::{AtomicU64, Ordering};
        static N: AtomicU64 = AtomicU64::new(0);
        let n = N.fetch_add(1, Ordering::Relaxed);
        let p = std::env::temp_dir().join(format!("{tag}-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).map_err(|e| format!("cannot create {}: {e}", p.display()))?;
        Ok(Self(p))
    }

    fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
