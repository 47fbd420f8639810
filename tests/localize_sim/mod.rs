//! A tiny simulated world for the localisation tests: landmarks on a ceiling grid, a StarGazer
//! that sees up to two of them with noise, and a Kobuki whose odometry has a scale error and
//! whose gyro drifts. Deterministic (seeded), no clock.

#![allow(dead_code)] // each test binary uses a different part

use std::time::Duration;

use apprentice::localize::{
    LandmarkEntry, LandmarkMap, Mount, Odometry, Pose2, SensorGeometry, Sighting,
    StarGazerObservation, geometry::wrap_angle,
};

/// SplitMix64: small, deterministic, good enough for test noise.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [−a, a].
    pub fn symmetric(&mut self, a: f64) -> f64 {
        a * (2.0 * self.uniform() - 1.0)
    }

    /// Standard normal (Box–Muller).
    pub fn gauss(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// Simulation period of the Kobuki stream and the StarGazer.
pub const TICK: Duration = Duration::from_millis(20);
pub const FIX_EVERY: u32 = 5;

/// The mount of the simulated sensor (the localiser is configured with the same).
pub const MOUNT: Mount = Mount {
    dx: 0.10,
    dy: 0.02,
    yaw: 0.035, // ~2°
};

pub fn geometry() -> SensorGeometry {
    SensorGeometry {
        mount: MOUNT,
        ..SensorGeometry::default()
    }
}

/// A 4 × 3 grid of landmarks 1.5 m apart with assorted IDs and yaws (as installed by hand: roughly
/// aligned, some turned by quarter turns).
pub fn grid_entries() -> Vec<LandmarkEntry> {
    let mut v = Vec::new();
    let mut id = 2u32;
    for row in 0..3 {
        for col in 0..4 {
            let quarter = f64::from((col + row) % 4) * std::f64::consts::FRAC_PI_2;
            v.push(LandmarkEntry {
                id,
                x: 1.5 * f64::from(col),
                y: 1.5 * f64::from(row),
                yaw: wrap_angle(quarter + 0.01 * f64::from(col) - 0.02 * f64::from(row)),
            });
            id += 16;
        }
    }
    v
}

pub fn grid_map() -> LandmarkMap {
    LandmarkMap::new(&grid_entries()).unwrap()
}

/// The StarGazer of the simulation.
pub struct Sensor {
    pub entries: Vec<LandmarkEntry>,
    pub geometry: SensorGeometry,
    /// Horizontal distance (m) within which a landmark is seen.
    pub view_radius: f64,
    pub sigma_cm: f64,
    pub sigma_deg: f64,
}

impl Sensor {
    pub fn new() -> Self {
        Self {
            entries: grid_entries(),
            geometry: geometry(),
            view_radius: 0.9,
            sigma_cm: 2.0,
            sigma_deg: 1.0,
        }
    }

    /// The frame the sensor reports with the robot at `robot`: the (up to) two nearest landmarks in
    /// view, each with independent noise, or a dead zone.
    pub fn observe(&self, robot: Pose2, rng: &mut Rng) -> StarGazerObservation {
        let sensor = self.geometry.sensor_from_robot(robot);
        let mut seen: Vec<(f64, &LandmarkEntry)> = self
            .entries
            .iter()
            .map(|e| ((e.x - sensor.x).hypot(e.y - sensor.y), e))
            .filter(|(d, _)| *d <= self.view_radius)
            .collect();
        seen.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut out = [None, None];
        for (slot, (_, e)) in out.iter_mut().zip(seen) {
            let mut s = self
                .geometry
                .sighting_for(e.id, Pose2::new(e.x, e.y, e.yaw), robot, 220.0);
            s.x_cm += self.sigma_cm * rng.gauss();
            s.y_cm += self.sigma_cm * rng.gauss();
            s.angle_deg += self.sigma_deg * rng.gauss();
            *slot = Some(s);
        }
        if out[0].is_none() {
            StarGazerObservation::DeadZone
        } else {
            StarGazerObservation::Landmarks(out)
        }
    }

    /// A noise-free sighting of landmark `id` (must be in the grid).
    pub fn exact(&self, id: u32, robot: Pose2) -> Sighting {
        let e = self.entries.iter().find(|e| e.id == id).unwrap();
        self.geometry
            .sighting_for(id, Pose2::new(e.x, e.y, e.yaw), robot, 220.0)
    }
}

/// The Kobuki's odometry: a scale error on distance, a constant gyro bias, small white noise.
pub struct OdometryModel {
    pub scale: f64,
    pub gyro_bias: f64,
    pub sigma_ds: f64,
    pub sigma_dtheta: f64,
}

impl OdometryModel {
    pub fn measure(&self, ds: f64, dtheta: f64, dt: f64, rng: &mut Rng) -> Odometry {
        Odometry::new(
            ds * self.scale + self.sigma_ds * rng.gauss(),
            dtheta + self.gyro_bias * dt + self.sigma_dtheta * rng.gauss(),
        )
    }
}

/// One leg of a scripted drive: forward speed (m/s) and turn rate (rad/s) for a duration.
#[derive(Clone, Copy)]
pub struct Leg {
    pub v: f64,
    pub w: f64,
    pub duration: Duration,
}

pub fn leg(v: f64, w: f64, secs: f64) -> Leg {
    Leg {
        v,
        w,
        duration: Duration::from_secs_f64(secs),
    }
}

/// The true poses of a scripted drive at every tick, with the true increments that led there.
pub fn script(start: Pose2, legs: &[Leg]) -> Vec<(Pose2, f64, f64)> {
    let dt = TICK.as_secs_f64();
    let mut pose = start;
    let mut out = Vec::new();
    for l in legs {
        let ticks = (l.duration.as_secs_f64() / dt).round() as usize;
        for _ in 0..ticks {
            let (ds, dth) = (l.v * dt, l.w * dt);
            let mid = pose.theta + 0.5 * dth;
            pose = Pose2::new(
                pose.x + ds * mid.cos(),
                pose.y + ds * mid.sin(),
                wrap_angle(pose.theta + dth),
            );
            out.push((pose, ds, dth));
        }
    }
    out
}

/// Error of an estimate against the truth: (position m, heading rad).
pub fn error(est: Pose2, truth: Pose2) -> (f64, f64) {
    (
        est.distance(truth),
        wrap_angle(est.theta - truth.theta).abs(),
    )
}

pub fn ms(t: u64) -> Duration {
    Duration::from_millis(t)
}
