//! The configuration file's schema: one struct per section, every field with its default.
//! Units are in the key names (`_s`, `_ms`, `_m`, `_mps`, `_radps`, `_deg`, …) or, for world
//! coordinates, metres. `docs/configuration.md` documents every key; `validate.rs` checks ranges.

use std::path::PathBuf;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The whole configuration file.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    pub kobuki: SerialPortConfig,
    pub stargazer: StarGazerConfig,
    pub serial: SerialConfig,
    pub arena: ArenaConfig,
    pub grid: GridConfig,
    pub localization: LocalizationConfig,
    pub learning: LearningConfig,
    pub motion: MotionConfig,
    pub teaching: TeachingConfig,
    pub buttons: ButtonsConfig,
    pub safety: SafetyConfig,
    pub state: StateConfig,
    pub capture: CaptureConfig,
    pub diagnostics: DiagnosticsConfig,
    /// `[ipc]`: which iceoryx2 domain the services live in (the clients read the same table).
    pub ipc: crate::diag::IpcSettings,
    pub logging: LoggingConfig,
}

/// `[kobuki]`: the base's serial port.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct SerialPortConfig {
    pub port: PathBuf,
    pub baud: u32,
}

impl Default for SerialPortConfig {
    fn default() -> Self {
        Self {
            port: PathBuf::from("/dev/kobuki"),
            baud: 115_200,
        }
    }
}

/// `[stargazer]`: the sensor's port, how its readings map into the world, and its landmark map.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct StarGazerConfig {
    pub port: PathBuf,
    pub baud: u32,
    /// +1 or −1: `θ_sensor = θ_landmark + angle_sign · angle_reported`. Most drivers negate.
    pub angle_sign: i8,
    /// Where the sensor sits on the robot.
    pub mount: MountConfig,
    /// The landmark map, `[[stargazer.landmarks]]`.
    pub landmarks: Vec<LandmarkConfig>,
}

impl Default for StarGazerConfig {
    fn default() -> Self {
        Self {
            port: PathBuf::from("/dev/stargazer"),
            baud: 115_200,
            angle_sign: -1,
            mount: MountConfig::default(),
            landmarks: Vec::new(),
        }
    }
}

/// `[stargazer.mount]`: the sensor's lever arm in the robot frame (x forward, y left) and yaw.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct MountConfig {
    /// m.
    pub x: f64,
    /// m.
    pub y: f64,
    pub yaw_deg: f64,
}

/// One `[[stargazer.landmarks]]` entry: a landmark's ID and world pose.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LandmarkConfig {
    pub id: u32,
    /// m.
    pub x: f64,
    /// m.
    pub y: f64,
    #[serde(default)]
    pub yaw_deg: f64,
}

/// `[serial]`: reopening a lost port.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct SerialConfig {
    /// First retry delay after a port is lost or fails to open.
    pub reconnect_initial_s: f64,
    /// The delay doubles per failed attempt up to this.
    pub reconnect_max_s: f64,
}

impl Default for SerialConfig {
    fn default() -> Self {
        Self {
            reconnect_initial_s: 0.25,
            reconnect_max_s: 5.0,
        }
    }
}

/// `[arena]`: the rectangle the grid covers, world frame, metres.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct ArenaConfig {
    pub xmin: f64,
    pub ymin: f64,
    pub xmax: f64,
    pub ymax: f64,
}

impl Default for ArenaConfig {
    fn default() -> Self {
        Self {
            xmin: 0.0,
            ymin: 0.0,
            xmax: 5.0,
            ymax: 5.0,
        }
    }
}

/// `[grid]`: cells per axis.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct GridConfig {
    /// `u32` so that a too-large value gets the range message, not a type error; ≤ 256.
    pub nx: u32,
    pub ny: u32,
}

impl Default for GridConfig {
    fn default() -> Self {
        Self { nx: 10, ny: 10 }
    }
}

/// `[localization]`: outlier gates and the lost timeout.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct LocalizationConfig {
    /// StarGazer frames distrusted after the visible landmark ID changes.
    pub distrust_after_id_change: u32,
    /// StarGazer frames distrusted after a dead zone.
    pub distrust_after_dead_zone: u32,
    /// A fix implying a faster jump than this is an outlier.
    pub speed_gate_mps: f64,
    /// A fix further than this from the odometry prediction is an outlier.
    pub odometry_gate_m: f64,
    /// A fix whose heading differs more than this from the odometry prediction is an outlier.
    pub odometry_gate_deg: f64,
    /// Localisation is lost after this long without a trusted fix.
    pub lost_timeout_s: f64,
}

impl Default for LocalizationConfig {
    fn default() -> Self {
        Self {
            distrust_after_id_change: 4,
            distrust_after_dead_zone: 4,
            speed_gate_mps: 1.5,
            odometry_gate_m: 0.3,
            odometry_gate_deg: 25.0,
            lost_timeout_s: 2.0,
        }
    }
}

/// The reward basis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Basis {
    /// Tensor products of Legendre polynomials (the paper's).
    Legendre,
    /// One indicator function per cell (the paper's comparison).
    Indicator,
}

/// The learning method: the ones the learner (`apprentice-learn`) implements.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Exact LP inverse RL: the lowest Legendre order whose reward makes the demonstrated route
    /// the unique optimum, then shaped so the robot joins the route from anywhere (the default).
    Exact,
    /// The paper's iterative LP inverse RL (Ng & Russell 2000, §5, as the paper uses it).
    Paper,
}

/// The Legendre order: `"auto"` (increase from 2 until the demonstration is reproduced) or a
/// fixed number of polynomials per axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Order {
    Auto,
    Fixed(u32),
}

impl Serialize for Order {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Order::Auto => s.serialize_str("auto"),
            Order::Fixed(n) => s.serialize_u32(*n),
        }
    }
}

impl<'de> Deserialize<'de> for Order {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = Order;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("\"auto\" or a whole number")
            }
            fn visit_str<E: serde::de::Error>(self, s: &str) -> Result<Order, E> {
                if s == "auto" {
                    Ok(Order::Auto)
                } else {
                    Err(E::invalid_value(serde::de::Unexpected::Str(s), &self))
                }
            }
            fn visit_i64<E: serde::de::Error>(self, n: i64) -> Result<Order, E> {
                u32::try_from(n)
                    .map(Order::Fixed)
                    .map_err(|_| E::invalid_value(serde::de::Unexpected::Signed(n), &self))
            }
            fn visit_u64<E: serde::de::Error>(self, n: u64) -> Result<Order, E> {
                u32::try_from(n)
                    .map(Order::Fixed)
                    .map_err(|_| E::invalid_value(serde::de::Unexpected::Unsigned(n), &self))
            }
        }
        d.deserialize_any(V)
    }
}

/// `[learning]`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct LearningConfig {
    /// Discount factor γ.
    pub gamma: f64,
    pub basis: Basis,
    pub order: Order,
    /// Highest order `order = "auto"` tries.
    pub max_order: u32,
    /// Orders above the lowest reproducing one that `order = "auto"` may try when that
    /// one's reward does not behave off the route (0: always the lowest).
    pub extra_orders: u32,
    pub method: Method,
    /// Policy iterations before a run gives up (not reproduced).
    pub max_iterations: u32,
}

impl Default for LearningConfig {
    fn default() -> Self {
        Self {
            gamma: 0.9,
            basis: Basis::Legendre,
            order: Order::Auto,
            max_order: 8,
            extra_orders: 4,
            method: Method::Exact,
            max_iterations: 200,
        }
    }
}

/// `[motion]`: the executor's limits and gains while driving.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct MotionConfig {
    pub max_speed_mps: f64,
    pub max_turn_rate_radps: f64,
    pub max_accel_mps2: f64,
    pub max_angular_accel_radps2: f64,
    pub arrival_tolerance_m: f64,
    pub heading_tolerance_deg: f64,
    pub turn_in_place_deg: f64,
    pub heading_gain: f64,
    pub approach_speed_mps: f64,
    pub backoff_distance_m: f64,
    pub backoff_speed_mps: f64,
    pub bumper_reach_m: f64,
    pub min_pose_quality: f64,
}

impl Default for MotionConfig {
    fn default() -> Self {
        let p = crate::control::executor::Params::default();
        Self {
            max_speed_mps: p.max_speed,
            max_turn_rate_radps: p.max_turn_rate,
            max_accel_mps2: p.max_accel,
            max_angular_accel_radps2: p.max_angular_accel,
            arrival_tolerance_m: p.arrival_tolerance,
            heading_tolerance_deg: 8.0,
            turn_in_place_deg: 35.0,
            heading_gain: p.heading_gain,
            approach_speed_mps: p.approach_speed,
            backoff_distance_m: p.backoff_distance,
            backoff_speed_mps: p.backoff_speed,
            bumper_reach_m: p.bumper_reach,
            min_pose_quality: p.min_pose_quality,
        }
    }
}

/// `[teaching]`: teleop relay limits and the demonstration recording.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct TeachingConfig {
    pub deadman_timeout_s: f64,
    pub teleop_max_speed_mps: f64,
    pub teleop_max_turn_rate_radps: f64,
    pub teleop_accel_mps2: f64,
    pub teleop_angular_accel_radps2: f64,
    pub deadman_decel_mps2: f64,
    pub deadman_angular_decel_radps2: f64,
    pub record_period_s: f64,
    pub flush_interval_s: f64,
}

impl Default for TeachingConfig {
    fn default() -> Self {
        let p = crate::control::teleop::Params::default();
        Self {
            deadman_timeout_s: p.deadman_timeout.as_secs_f64(),
            teleop_max_speed_mps: p.max_speed,
            teleop_max_turn_rate_radps: p.max_turn_rate,
            teleop_accel_mps2: p.max_accel,
            teleop_angular_accel_radps2: p.max_angular_accel,
            deadman_decel_mps2: p.deadman_decel,
            deadman_angular_decel_radps2: p.deadman_angular_decel,
            record_period_s: 0.1,
            flush_interval_s: 1.0,
        }
    }
}

/// `[buttons]`: the base's buttons and an optional mode switch on a digital input.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct ButtonsConfig {
    /// B0/B1/B2 act on the modes.
    pub enabled: bool,
    /// Kobuki digital input (0–3) wired to a teach switch; absent = no switch.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mode_switch_input: Option<u32>,
    /// The switch is "on" when the input reads 1.
    pub mode_switch_active_high: bool,
    pub mode_switch_debounce_ms: u64,
}

impl Default for ButtonsConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            mode_switch_input: None,
            mode_switch_active_high: true,
            mode_switch_debounce_ms: 60,
        }
    }
}

/// `[safety]`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct SafetyConfig {
    /// The Kobuki stream is lost after this long without a valid feedback frame (it sends one
    /// every 20 ms).
    pub kobuki_stream_timeout_ms: u64,
}

impl Default for SafetyConfig {
    fn default() -> Self {
        Self {
            kobuki_stream_timeout_ms: 100,
        }
    }
}

/// `[state]`: where demonstrations, models and captures are kept.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct StateConfig {
    /// Relative paths are taken relative to the configuration file's directory.
    pub dir: PathBuf,
}

impl Default for StateConfig {
    fn default() -> Self {
        Self {
            dir: PathBuf::from("/var/lib/apprentice"),
        }
    }
}

/// `[capture]`: the daemon's own recording of both serial links (every byte each way, and
/// every port opened or lost) into `<state.dir>/captures/`, in the capture format that
/// `apprentice decode` and the replay tests read.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct CaptureConfig {
    /// Whether recording is on from the start (`apprentice ctl capture on|off` switches it
    /// later). Off by default: a robot that records all day writes ~25 MB an hour.
    pub enabled: bool,
    /// A new file is started when the current one reaches this size.
    pub max_file_mb: u64,
    /// The oldest files beyond this many are removed.
    pub keep_files: u64,
}

impl Default for CaptureConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            max_file_mb: 64,
            keep_files: 8,
        }
    }
}

/// `[diagnostics]`: the status publication. (Where the services live is `[ipc]`.)
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct DiagnosticsConfig {
    pub status_rate_hz: f64,
}

impl Default for DiagnosticsConfig {
    fn default() -> Self {
        Self {
            status_rate_hz: 20.0,
        }
    }
}

/// Where log lines go.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LogTarget {
    /// The journal when started by systemd (`JOURNAL_STREAM` set), stderr otherwise.
    Auto,
    Journald,
    Stderr,
}

/// `[logging]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct LoggingConfig {
    /// A `tracing` filter: a level (`error`, `warn`, `info`, `debug`, `trace`) or directives such
    /// as `info,apprentice::daemon=debug`. `RUST_LOG`, when set, wins.
    pub level: String,
    pub target: LogTarget,
}

impl Default for LoggingConfig {
    fn default() -> Self {
        Self {
            level: "info".to_owned(),
            target: LogTarget::Auto,
        }
    }
}
