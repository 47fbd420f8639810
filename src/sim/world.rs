//! The simulated room and the daemon configuration that matches it: one description, so the
//! simulated devices and the daemon agree on the arena, the grid, the landmark map, the mount
//! and the angle convention.

use std::path::Path;

use crate::config::{Config, LandmarkConfig};
use crate::diag::IpcSettings;
use hw_mocks::{Cell, Grid, Lockstep, Pose, SimBuilder, Simulation, StarGazerConfig, TimeMode};
use std::time::Duration;

/// The room: arena, grid, ceiling landmarks, where the robot stands.
#[derive(Debug, Clone)]
pub struct World {
    /// `(xmin, ymin, xmax, ymax)`, metres.
    pub arena: (f64, f64, f64, f64),
    pub nx: u32,
    pub ny: u32,
    pub landmark_spacing: f64,
    /// Ceiling height above the sensor, metres.
    pub landmark_height: f64,
    pub first_landmark_id: u32,
    pub start: Pose,
    pub seed: u64,
    pub mode: TimeMode,
    /// Blocked from the start.
    pub obstacles: Vec<Cell>,
}

impl Default for World {
    /// A 5 m × 5 m room in 10 × 10 cells of 0.5 m, landmarks every 1.25 m (4 × 4), the robot
    /// at the centre of cell (1,1) facing +x.
    fn default() -> Self {
        Self {
            arena: (0.0, 0.0, 5.0, 5.0),
            nx: 10,
            ny: 10,
            landmark_spacing: 1.25,
            landmark_height: 2.4,
            first_landmark_id: 100,
            start: Pose::new(0.75, 0.75, 0.0),
            seed: 1,
            mode: TimeMode::Fast,
            obstacles: Vec::new(),
        }
    }
}

impl World {
    pub fn grid(&self) -> Grid {
        let (x0, y0, x1, y1) = self.arena;
        // The default and every test world are valid; a bad one is a programming error, and
        // the hw-mocks message names it.
        Grid::new(x0, y0, x1, y1, self.nx, self.ny).unwrap_or_else(|e| panic!("world grid: {e}"))
    }

    pub fn stargazer(&self) -> StarGazerConfig {
        StarGazerConfig {
            landmarks: StarGazerConfig::landmark_lattice(
                &self.grid(),
                self.landmark_spacing,
                self.landmark_height,
                self.first_landmark_id,
            ),
            ..StarGazerConfig::default()
        }
    }

    /// The simulation, paused at t = 0 until the daemon is up.
    pub fn builder(&self) -> SimBuilder {
        let mut b = Simulation::builder(self.grid())
            .seed(self.seed)
            .mode(self.mode)
            .start_pose(self.start)
            .stargazer(self.stargazer())
            .lockstep(Lockstep {
                // The daemon answers each frame in well under a millisecond when it is
                // scheduled, but this runs on busy machines (a learning run on the other core,
                // a compiler): a host the world stops waiting for falls behind in simulated
                // time and rightly halts on a lost stream. Half a second rides out a long
                // scheduling gap and costs nothing while the daemon keeps up.
                read_timeout: Duration::from_millis(500),
                reply_timeout: Duration::from_millis(500),
                ..Lockstep::default()
            })
            .paused();
        for c in &self.obstacles {
            b = b.obstacle(*c);
        }
        b
    }

    /// The daemon's configuration for this room, with its ports at the simulated devices, its
    /// state in `state_dir` and its services in `ipc`.
    pub fn config(&self, sim: &Simulation, state_dir: &Path, ipc: IpcSettings) -> Config {
        let mut c = Config::default();
        let (x0, y0, x1, y1) = self.arena;
        c.arena.xmin = x0;
        c.arena.ymin = y0;
        c.arena.xmax = x1;
        c.arena.ymax = y1;
        c.grid.nx = self.nx;
        c.grid.ny = self.ny;
        c.kobuki.port = sim.kobuki_path().to_path_buf();
        c.stargazer.port = sim.stargazer_path().to_path_buf();
        // hw-mocks: AngleSign::Negated, no lever arm — the configuration's defaults.
        c.stargazer.angle_sign = -1;
        c.stargazer.landmarks = self
            .stargazer()
            .landmarks
            .iter()
            .map(|l| LandmarkConfig {
                id: l.id,
                x: l.x,
                y: l.y,
                yaw_deg: l.yaw.to_degrees(),
            })
            .collect();
        c.state.dir = state_dir.to_path_buf();
        c.ipc = ipc;
        c.logging.level = "warn".into();
        // Conditions of the scripted person are judged on a status at most two periods old.
        c.diagnostics.status_rate_hz = 50.0;
        c
    }
}
