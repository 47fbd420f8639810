//! Configuration: one TOML file, validated at start.
//!
//! [`Config::load`] reads and checks the file; a refused file gives a [`ConfigError`] naming the
//! file, the key path (`motion.max_speed_mps`), the line and the problem, and the daemon exits
//! with code 78. Unknown keys are refused, every value is range-checked, and values that
//! contradict each other are refused too. Every key has a default, so a minimal file works;
//! `config/apprentice.toml` is the documented full example and `docs/configuration.md` the
//! reference.

mod collect;
mod error;
mod plain;
mod schema;
mod shape;
mod validate;

use std::path::Path;
use std::time::Duration;

pub use error::{ConfigError, Problem, ProblemKind};
pub use schema::{
    ArenaConfig, Basis, ButtonsConfig, CaptureConfig, Config, DiagnosticsConfig, GridConfig,
    LandmarkConfig, LearningConfig, LocalizationConfig, LogTarget, LoggingConfig, Method,
    MotionConfig, MountConfig, Order, SafetyConfig, SerialConfig, SerialPortConfig,
    StarGazerConfig, StateConfig, TeachingConfig,
};
pub use validate::{KOBUKI_MAX_SPEED, KOBUKI_MAX_TURN_RATE, MAX_CELLS_PER_AXIS};

use crate::control::geometry::GridError;
use crate::control::{Grid, ModeSwitch, executor, teleop};
use error::KeyIndex;

impl Config {
    /// Reads and validates the file. A relative `state.dir` or `ipc.iceoryx2_config` is
    /// resolved against the file's directory (as the clients resolve the same `[ipc]` table),
    /// and `state.dir` must be a directory or one the daemon can create.
    pub fn load(path: &Path) -> Result<Config, ConfigError> {
        let bytes = std::fs::read(path).map_err(|e| ConfigError::io(path, &e))?;
        let text = String::from_utf8(bytes).map_err(|e| {
            ConfigError::new(vec![not_utf8(e.as_bytes(), e.utf8_error())]).with_file(path)
        })?;
        let base = path.parent().unwrap_or(Path::new(""));
        Self::parse(&text, Some(base)).map_err(|e| e.with_file(path))
    }

    /// Parses and validates configuration text (relative paths stay as they are, and the
    /// file system is not looked at).
    pub fn from_toml_str(text: &str) -> Result<Config, ConfigError> {
        Self::parse(text, None)
    }

    /// Parses and validates. With `base` (the file's directory), relative paths are resolved
    /// against it and the paths the daemon will use are checked on the file system too.
    ///
    /// Every unknown key and every type error is reported, then the range and consistency
    /// problems of the keys that did parse (consistency only when nothing else is wrong: a key
    /// set aside is at its default, which says nothing about the value the file meant).
    fn parse(text: &str, base: Option<&Path>) -> Result<Config, ConfigError> {
        let doc = match toml::de::DeTable::parse(text) {
            Ok(doc) => doc,
            Err(e) => {
                return Err(ConfigError::new(vec![problem_from_toml(
                    &e,
                    &KeyIndex::empty(text),
                )]));
            }
        };
        let index = KeyIndex::new(text, doc.get_ref());
        let mut collected = collect::deserialize(doc, &index);
        let mut problems = std::mem::take(&mut collected.problems);
        let Some(mut config) = collected.config.take() else {
            sort_in_file_order(&mut problems);
            return Err(ConfigError::new(problems));
        };
        if let Some(base) = base {
            // Before validation, which reads the iceoryx2 file.
            if let Some(f) = &config.ipc.iceoryx2_config
                && f.is_relative()
                && !f.as_os_str().is_empty()
            {
                config.ipc.iceoryx2_config = Some(base.join(f));
            }
            if config.state.dir.is_relative() {
                config.state.dir = base.join(&config.state.dir);
            }
        }
        let mut checked = validate::validate(&config, &index);
        if base.is_some() {
            checked.extend(validate::paths(&config, &index));
        }
        if problems.is_empty() {
            problems = checked;
        } else {
            problems.extend(checked.into_iter().filter(|p| {
                p.kind != ProblemKind::Inconsistent
                    && p.line.is_some()
                    && p.key.as_deref().is_some_and(|k| !collected.is_set_aside(k))
            }));
        }
        if problems.is_empty() {
            Ok(config)
        } else {
            sort_in_file_order(&mut problems);
            Err(ConfigError::new(problems))
        }
    }

    /// Things that are allowed but probably not meant, for the daemon to log at start.
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        if self.stargazer.landmarks.is_empty() {
            w.push(
                "stargazer.landmarks is empty: no StarGazer reading can be placed in the world, \
                 so localisation will never have a fix"
                    .to_owned(),
            );
        }
        let a = &self.arena;
        for (i, l) in self.stargazer.landmarks.iter().enumerate() {
            // A landmark covers ~1.5 m around itself; much further out it cannot see the arena.
            let margin = 3.0;
            if l.x < a.xmin - margin
                || l.x > a.xmax + margin
                || l.y < a.ymin - margin
                || l.y > a.ymax + margin
            {
                w.push(format!(
                    "stargazer.landmarks[{i}] (ID {}) at ({}, {}) is more than {margin} m outside the arena",
                    l.id, l.x, l.y
                ));
            }
        }
        if self.learning.basis == Basis::Indicator && self.learning.order != Order::Auto {
            w.push("learning.order is ignored with basis = \"indicator\"".to_owned());
        }
        w
    }

    /// Validates a configuration built or changed in code (a loaded one already is).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let problems = validate::validate(self, &KeyIndex::empty(""));
        if problems.is_empty() {
            Ok(())
        } else {
            Err(ConfigError::new(problems))
        }
    }

    /// The arena grid. Never fails for a validated configuration.
    pub fn grid(&self) -> Result<Grid, GridError> {
        let a = &self.arena;
        let nx = u16::try_from(self.grid.nx).map_err(|_| GridError::TooManyCells)?;
        let ny = u16::try_from(self.grid.ny).map_err(|_| GridError::TooManyCells)?;
        Grid::new(a.xmin, a.ymin, a.xmax, a.ymax, nx, ny)
    }

    /// The executor's limits and gains.
    pub fn executor_params(&self) -> executor::Params {
        let m = &self.motion;
        executor::Params {
            max_speed: m.max_speed_mps,
            max_turn_rate: m.max_turn_rate_radps,
            max_accel: m.max_accel_mps2,
            max_angular_accel: m.max_angular_accel_radps2,
            arrival_tolerance: m.arrival_tolerance_m,
            heading_tolerance: m.heading_tolerance_deg.to_radians(),
            turn_in_place_above: m.turn_in_place_deg.to_radians(),
            heading_gain: m.heading_gain,
            approach_speed: m.approach_speed_mps,
            backoff_distance: m.backoff_distance_m,
            backoff_speed: m.backoff_speed_mps,
            bumper_reach: m.bumper_reach_m,
            min_pose_quality: m.min_pose_quality,
        }
    }

    /// The teleop relay's limits.
    pub fn teleop_params(&self) -> teleop::Params {
        let t = &self.teaching;
        teleop::Params {
            deadman_timeout: secs(t.deadman_timeout_s),
            max_speed: t.teleop_max_speed_mps,
            max_turn_rate: t.teleop_max_turn_rate_radps,
            max_accel: t.teleop_accel_mps2,
            max_angular_accel: t.teleop_angular_accel_radps2,
            deadman_decel: t.deadman_decel_mps2,
            deadman_angular_decel: t.deadman_angular_decel_radps2,
        }
    }

    /// The mode switch, if one is configured (and the buttons are enabled).
    pub fn mode_switch(&self) -> Option<ModeSwitch> {
        let b = &self.buttons;
        let bit = u8::try_from(b.mode_switch_input.filter(|_| b.enabled)?).ok()?;
        Some(ModeSwitch::new(
            bit,
            b.mode_switch_active_high,
            Duration::from_millis(b.mode_switch_debounce_ms),
        ))
    }

    pub fn kobuki_stream_timeout(&self) -> Duration {
        Duration::from_millis(self.safety.kobuki_stream_timeout_ms)
    }

    pub fn localization_lost_timeout(&self) -> Duration {
        secs(self.localization.lost_timeout_s)
    }

    pub fn record_period(&self) -> Duration {
        secs(self.teaching.record_period_s)
    }

    pub fn flush_interval(&self) -> Duration {
        secs(self.teaching.flush_interval_s)
    }

    /// Serial reconnect delays: first and longest.
    pub fn reconnect_backoff(&self) -> (Duration, Duration) {
        (
            secs(self.serial.reconnect_initial_s),
            secs(self.serial.reconnect_max_s),
        )
    }

    /// Interval between status publications.
    pub fn status_period(&self) -> Duration {
        secs(1.0 / self.diagnostics.status_rate_hz)
    }
}

/// Seconds to a `Duration`; values are validated finite and non-negative at load, anything else
/// (a hand-built Config) becomes zero instead of a panic.
fn secs(s: f64) -> Duration {
    Duration::try_from_secs_f64(s).unwrap_or(Duration::ZERO)
}

/// In file order; problems about keys left at their default come last.
fn sort_in_file_order(problems: &mut [Problem]) {
    problems.sort_by_key(|p| (p.line.is_none(), p.line, p.column));
}

/// The first byte that is not UTF-8, by line, column and byte offset.
fn not_utf8(bytes: &[u8], e: std::str::Utf8Error) -> Problem {
    let at = e.valid_up_to();
    let valid = std::str::from_utf8(&bytes[..at]).unwrap_or("");
    let index = KeyIndex::empty(valid);
    let (line, column) = index.line_col(at);
    Problem {
        kind: ProblemKind::Syntax,
        key: None,
        line: Some(line),
        column: Some(column),
        message: format!("byte {at} is not valid UTF-8 (a configuration file is UTF-8 text)"),
    }
}

/// A TOML or serde error as a problem with the key path found from its span.
fn problem_from_toml(e: &toml::de::Error, index: &KeyIndex<'_>) -> Problem {
    let message = e.message().trim().to_owned();
    let kind = if message.starts_with("unknown field") {
        ProblemKind::UnknownKey
    } else if message.starts_with("invalid type") {
        ProblemKind::WrongType
    } else if message.starts_with("missing field") {
        ProblemKind::MissingKey
    } else if message.starts_with("invalid value") || message.starts_with("unknown variant") {
        ProblemKind::InvalidValue
    } else {
        ProblemKind::Syntax
    };
    let span = e.span();
    let mut key = span
        .as_ref()
        .and_then(|s| index.path_at(s))
        .map(str::to_owned);
    if kind == ProblemKind::MissingKey {
        // The span is the table that lacks the field: name the field itself.
        if let Some(field) = message.split('`').nth(1) {
            key = Some(match key {
                Some(k) => format!("{k}.{field}"),
                None => field.to_owned(),
            });
        }
    }
    let (line, column) = match &span {
        Some(s) => {
            let (l, c) = index.line_col(s.start);
            (Some(l), Some(c))
        }
        None => (None, None),
    };
    let mut message = message;
    if kind == ProblemKind::Syntax {
        // No key to name: quote the line instead.
        if let Some(text) = line.and_then(|l| index.line_text(l)) {
            message = format!("{message}: `{}`", text.trim());
        }
    }
    Problem {
        kind,
        key,
        line,
        column,
        message,
    }
}
