//! The simulated StarGazer: what it sees (landmark map, mount, noise, outliers, dead zones) and
//! how it talks (result dialects, the command protocol with its timing rules).

mod device;
mod optics;

pub(crate) use device::Sensor;
pub use device::{Params, StarGazerStats};
pub(crate) use optics::{Observation, Optics};
pub use optics::{Reading, robot_pose, sensor_pose, sighting};

use crate::geometry::Grid;
use apprentice_protocol::stargazer::DeadZoneSpelling;
use std::time::Duration;

/// A ceiling landmark: its ID and its pose in the world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Landmark {
    /// The ID the sensor reports.
    pub id: u32,
    /// x, metres.
    pub x: f64,
    /// y, metres.
    pub y: f64,
    /// Yaw of the landmark's frame in the world, radians.
    pub yaw: f64,
    /// Height of the landmark above the sensor, metres (reported as z).
    pub height: f64,
}

/// How the reported angle relates to the heading (the daemon's localiser has the same switch).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum AngleSign {
    /// θ_sensor = θ_landmark − angle: the sensor's angle grows clockwise (almost every driver
    /// negates the reported angle).
    #[default]
    Negated,
    /// θ_sensor = θ_landmark + angle.
    AsReported,
}

impl AngleSign {
    pub(crate) fn factor(self) -> f64 {
        match self {
            AngleSign::Negated => -1.0,
            AngleSign::AsReported => 1.0,
        }
    }
}

/// Where the sensor sits on the robot: lever arm (`dx` forward, `dy` left, metres, in the robot
/// frame from the base's rotation centre) and mount yaw (radians, the sensor's heading relative
/// to the robot's).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Mount {
    /// Forward offset, metres.
    pub dx: f64,
    /// Leftward offset, metres.
    pub dy: f64,
    /// Mount yaw, radians.
    pub yaw: f64,
}

/// Which of the three result formats the simulated firmware speaks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ResultFormat {
    /// Single-ID firmware 2.x: `` ~^I<id>|±angle|±x|±y|z` ``.
    #[default]
    ModeLetter,
    /// Multi-ID firmware: `` ~^1<id>|…` `` or, with two landmarks in view, `` ~^2<id>|…|<id2>|…` ``.
    Count,
    /// The oldest documentation: `` ~^I±angle|±x|±y|<id>` `` (no z).
    IdLast,
}

/// A rectangle `(x0, y0, x1, y1)` in metres where no landmark is visible (sunlight, an
/// obstruction): the sensor reports DeadZone there.
pub type DeadZone = (f64, f64, f64, f64);

/// How the simulated StarGazer behaves. [`Default`] follows the vendor guides' figures.
#[derive(Clone, Debug, PartialEq)]
pub struct StarGazerConfig {
    /// The landmarks on the ceiling.
    pub landmarks: Vec<Landmark>,
    /// The sensor's mount on the robot.
    pub mount: Mount,
    /// The angle convention.
    pub angle_sign: AngleSign,
    /// Result dialect.
    pub format: ResultFormat,
    /// How DeadZone is spelled.
    pub dead_zone_spelling: DeadZoneSpelling,
    /// A landmark is in view when its horizontal distance from the sensor is at most this
    /// (1.4 m: one landmark covers ~2.5–3 m across at a 2.4 m ceiling).
    pub view_radius: f64,
    /// Areas without a visible landmark.
    pub dead_zones: Vec<DeadZone>,
    /// Position noise, 1σ per axis, metres (0.02: the guide's repeatability).
    pub sigma_xy: f64,
    /// Angle noise, 1σ, degrees (1.0: the guide's resolution).
    pub sigma_angle_deg: f64,
    /// Height noise, 1σ, centimetres.
    pub sigma_z_cm: f64,
    /// Probability that a result is a phantom (a wrong position and angle).
    pub outlier_rate: f64,
    /// The outlier probability for the first `switch_frames` results after the landmark in view
    /// changed or after a dead zone, where phantoms cluster.
    pub switch_outlier_rate: f64,
    /// See `switch_outlier_rate`.
    pub switch_frames: u32,
    /// Age of the pose a result describes when it is sent (0).
    pub latency: Duration,
    /// Result period (100 ms, 10 Hz).
    pub period: Duration,
    /// Bytes from the host closer together than this are missed: the sentence they belong to is
    /// ignored (the guides ask for 30–50 ms between bytes; an unpaced burst is always missed).
    pub min_byte_gap: Duration,
    /// While calculating, a command is missed with this probability (the guides: "sometimes the
    /// command cannot operate because StarGazer is sending data successively"; send CalcStop
    /// until acknowledged).
    pub busy_miss: f64,
    /// Flash write after SetEnd, before `~!ParameterUpdate`` (2.5 s; the sensor is deaf meanwhile).
    pub flash_time: Duration,
    /// Duration of HeightCalc (3 s of `Z` results, then `~!ParameterUpdate``).
    pub height_calc_time: Duration,
    /// Whether the sensor calculates from power-on (true: results stream before any command).
    pub calculating_at_power_on: bool,
    /// The parameters in flash at start.
    pub params: Params,
}

impl Default for StarGazerConfig {
    fn default() -> Self {
        StarGazerConfig {
            landmarks: Vec::new(),
            mount: Mount::default(),
            angle_sign: AngleSign::Negated,
            format: ResultFormat::ModeLetter,
            dead_zone_spelling: DeadZoneSpelling::Compact,
            view_radius: 1.4,
            dead_zones: Vec::new(),
            sigma_xy: 0.02,
            sigma_angle_deg: 1.0,
            sigma_z_cm: 1.0,
            outlier_rate: 0.002,
            switch_outlier_rate: 0.25,
            switch_frames: 4,
            latency: Duration::ZERO,
            period: Duration::from_millis(100),
            min_byte_gap: Duration::from_millis(10),
            busy_miss: 0.2,
            flash_time: Duration::from_millis(2_500),
            height_calc_time: Duration::from_secs(3),
            calculating_at_power_on: true,
            params: Params::default(),
        }
    }
}

impl StarGazerConfig {
    /// Landmarks on a square lattice over the grid's arena, `spacing` metres apart (the guides
    /// place them 2 m apart), centred, IDs from `first_id` row by row, all at yaw 0 and `height`.
    pub fn landmark_lattice(
        grid: &Grid,
        spacing: f64,
        height: f64,
        first_id: u32,
    ) -> Vec<Landmark> {
        let (xmin, ymin, xmax, ymax) = grid.bounds();
        if !(spacing.is_finite() && spacing > 0.0) {
            return Vec::new();
        }
        let count = |len: f64| ((len / spacing).floor() as u32).max(1);
        let (nx, ny) = (count(xmax - xmin), count(ymax - ymin));
        let x0 = xmin + (xmax - xmin - f64::from(nx - 1) * spacing) / 2.0;
        let y0 = ymin + (ymax - ymin - f64::from(ny - 1) * spacing) / 2.0;
        let mut out = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                out.push(Landmark {
                    id: first_id + j * nx + i,
                    x: x0 + f64::from(i) * spacing,
                    y: y0 + f64::from(j) * spacing,
                    yaw: 0.0,
                    height,
                });
            }
        }
        out
    }

    /// Checks every value; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        let mut ids: Vec<u32> = self.landmarks.iter().map(|l| l.id).collect();
        ids.sort_unstable();
        if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
            return Err(format!("stargazer.landmarks: ID {} appears twice", w[0]));
        }
        for l in &self.landmarks {
            if l.id > 999_999_999 {
                return Err(format!(
                    "stargazer.landmarks: ID {} has more than 9 digits",
                    l.id
                ));
            }
            if ![l.x, l.y, l.yaw, l.height].iter().all(|v| v.is_finite()) || l.height <= 0.0 {
                return Err(format!(
                    "stargazer.landmarks: landmark {} needs finite x, y, yaw and a positive height",
                    l.id
                ));
            }
        }
        let m = self.mount;
        if ![m.dx, m.dy, m.yaw].iter().all(|v| v.is_finite()) {
            return Err("stargazer.mount: dx, dy and yaw must be finite".into());
        }
        let non_negative = [
            ("view_radius", self.view_radius),
            ("sigma_xy", self.sigma_xy),
            ("sigma_angle_deg", self.sigma_angle_deg),
            ("sigma_z_cm", self.sigma_z_cm),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!(
                    "stargazer.{name} must be zero or positive, got {v}"
                ));
            }
        }
        for (name, p) in [
            ("outlier_rate", self.outlier_rate),
            ("switch_outlier_rate", self.switch_outlier_rate),
            ("busy_miss", self.busy_miss),
        ] {
            if !(0.0..=1.0).contains(&p) {
                return Err(format!(
                    "stargazer.{name} must be a probability in 0–1, got {p}"
                ));
            }
        }
        if self.period.is_zero() {
            return Err("stargazer.period must be longer than zero".into());
        }
        if self.latency > Duration::from_secs(1) {
            return Err("stargazer.latency must be at most 1 s".into());
        }
        for (k, z) in self.dead_zones.iter().enumerate() {
            if ![z.0, z.1, z.2, z.3].iter().all(|v| v.is_finite()) || z.2 < z.0 || z.3 < z.1 {
                return Err(format!(
                    "stargazer.dead_zones[{k}] must be (x0, y0, x1, y1) with x0 ≤ x1 and y0 ≤ y1"
                ));
            }
        }
        self.params
            .validate()
            .map_err(|e| format!("stargazer.params: {e}"))
    }
}
