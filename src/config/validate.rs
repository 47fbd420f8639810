//! Range and consistency checks of a deserialised configuration. Every problem is collected, so
//! one run names them all.

use std::collections::HashMap;

use super::error::{KeyIndex, Problem, ProblemKind};
use super::schema::{Config, Order};

/// Baud rates a Linux serial port (and an FTDI adapter) accepts.
const BAUDS: [u32; 8] = [
    9_600, 19_200, 38_400, 57_600, 115_200, 230_400, 460_800, 921_600,
];

/// The Kobuki's speed limit (reference: 0.7 m/s, 180°/s).
pub const KOBUKI_MAX_SPEED: f64 = 0.7;
pub const KOBUKI_MAX_TURN_RATE: f64 = std::f64::consts::PI;

/// A bound of a range.
#[derive(Clone, Copy)]
enum B {
    /// Inclusive.
    I(f64),
    /// Exclusive.
    X(f64),
}

struct Checker<'a> {
    index: &'a KeyIndex<'a>,
    problems: Vec<Problem>,
}

impl Checker<'_> {
    fn fail(&mut self, key: &str, kind: ProblemKind, message: String) {
        let pos = self.index.position_of(key);
        self.problems.push(Problem {
            kind,
            key: Some(key.to_owned()),
            line: pos.map(|p| p.0),
            column: pos.map(|p| p.1),
            message,
        });
    }

    /// `v` must be finite and within `[lo, hi]` (each bound inclusive or exclusive).
    fn range(&mut self, key: &str, v: f64, lo: B, hi: B, unit: &str) -> bool {
        let ok_lo = match lo {
            B::I(l) => v >= l,
            B::X(l) => v > l,
        };
        let ok_hi = match hi {
            B::I(h) => v <= h,
            B::X(h) => v < h,
        };
        if v.is_finite() && ok_lo && ok_hi {
            return true;
        }
        let lo_s = match lo {
            B::I(l) => format!("≥ {l}"),
            B::X(l) => format!("> {l}"),
        };
        let hi_s = match hi {
            B::I(h) => format!("≤ {h}"),
            B::X(h) => format!("< {h}"),
        };
        let unit = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        let what = if v.is_finite() {
            format!("{v} is out of range")
        } else {
            format!("{v} is not a finite number")
        };
        self.fail(
            key,
            ProblemKind::OutOfRange,
            format!("{what}: must be {lo_s} and {hi_s}{unit}"),
        );
        false
    }

    fn int(&mut self, key: &str, v: u64, lo: u64, hi: u64, unit: &str) -> bool {
        if (lo..=hi).contains(&v) {
            return true;
        }
        let unit = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        self.fail(
            key,
            ProblemKind::OutOfRange,
            format!("{v} is out of range: must be from {lo} to {hi}{unit}"),
        );
        false
    }

    fn inconsistent(&mut self, key: &str, message: String) {
        self.fail(key, ProblemKind::Inconsistent, message);
    }
}

/// Checks every value; returns the problems (empty when the configuration is good).
pub(crate) fn validate(c: &Config, index: &KeyIndex<'_>) -> Vec<Problem> {
    let mut k = Checker {
        index,
        problems: Vec::new(),
    };
    ports(c, &mut k);
    stargazer(c, &mut k);
    arena_and_grid(c, &mut k);
    localization(c, &mut k);
    learning(c, &mut k);
    motion(c, &mut k);
    teaching(c, &mut k);
    rest(c, &mut k);
    // In file order; problems about keys left at their default come last.
    k.problems
        .sort_by_key(|p| (p.line.is_none(), p.line, p.column));
    k.problems
}

fn ports(c: &Config, k: &mut Checker<'_>) {
    for (name, port, baud) in [
        ("kobuki", &c.kobuki.port, c.kobuki.baud),
        ("stargazer", &c.stargazer.port, c.stargazer.baud),
    ] {
        if port.as_os_str().is_empty() {
            k.fail(
                &format!("{name}.port"),
                ProblemKind::InvalidValue,
                "must not be empty".into(),
            );
        }
        if !BAUDS.contains(&baud) {
            k.fail(
                &format!("{name}.baud"),
                ProblemKind::InvalidValue,
                format!(
                    "{baud} is not a standard baud rate (one of {BAUDS:?}; both devices use 115200)"
                ),
            );
        }
    }
    if c.kobuki.port == c.stargazer.port && !c.kobuki.port.as_os_str().is_empty() {
        k.inconsistent(
            "stargazer.port",
            format!("is the same as kobuki.port ({})", c.kobuki.port.display()),
        );
    }
    let s = &c.serial;
    let a = k.range(
        "serial.reconnect_initial_s",
        s.reconnect_initial_s,
        B::I(0.01),
        B::I(60.0),
        "s",
    );
    let b = k.range(
        "serial.reconnect_max_s",
        s.reconnect_max_s,
        B::I(0.01),
        B::I(600.0),
        "s",
    );
    if a && b && s.reconnect_initial_s > s.reconnect_max_s {
        k.inconsistent(
            "serial.reconnect_max_s",
            format!(
                "{} s is below serial.reconnect_initial_s ({} s)",
                s.reconnect_max_s, s.reconnect_initial_s
            ),
        );
    }
}

fn stargazer(c: &Config, k: &mut Checker<'_>) {
    let sg = &c.stargazer;
    if sg.angle_sign != 1 && sg.angle_sign != -1 {
        k.fail(
            "stargazer.angle_sign",
            ProblemKind::OutOfRange,
            format!("{} is not allowed: must be 1 or -1", sg.angle_sign),
        );
    }
    k.range("stargazer.mount.x", sg.mount.x, B::I(-1.0), B::I(1.0), "m");
    k.range("stargazer.mount.y", sg.mount.y, B::I(-1.0), B::I(1.0), "m");
    k.range(
        "stargazer.mount.yaw_deg",
        sg.mount.yaw_deg,
        B::I(-180.0),
        B::I(180.0),
        "°",
    );
    let mut seen: HashMap<u32, usize> = HashMap::new();
    for (i, l) in sg.landmarks.iter().enumerate() {
        let key = |f: &str| format!("stargazer.landmarks[{i}].{f}");
        if l.id == 0 {
            k.fail(
                &key("id"),
                ProblemKind::OutOfRange,
                "0 is not a landmark ID: must be ≥ 1".into(),
            );
        } else if let Some(first) = seen.insert(l.id, i) {
            k.inconsistent(
                &key("id"),
                format!(
                    "landmark ID {} appears twice (also stargazer.landmarks[{first}])",
                    l.id
                ),
            );
            seen.insert(l.id, first);
        }
        k.range(&key("x"), l.x, B::I(-1000.0), B::I(1000.0), "m");
        k.range(&key("y"), l.y, B::I(-1000.0), B::I(1000.0), "m");
        k.range(&key("yaw_deg"), l.yaw_deg, B::I(-360.0), B::I(360.0), "°");
    }
}

fn arena_and_grid(c: &Config, k: &mut Checker<'_>) {
    let a = &c.arena;
    let mut finite = true;
    for (key, v) in [
        ("arena.xmin", a.xmin),
        ("arena.ymin", a.ymin),
        ("arena.xmax", a.xmax),
        ("arena.ymax", a.ymax),
    ] {
        finite &= k.range(key, v, B::I(-1000.0), B::I(1000.0), "m");
    }
    let nx = k.int(
        "grid.nx",
        u64::from(c.grid.nx),
        2,
        MAX_CELLS_PER_AXIS,
        "cells",
    );
    let ny = k.int(
        "grid.ny",
        u64::from(c.grid.ny),
        2,
        MAX_CELLS_PER_AXIS,
        "cells",
    );
    if !finite {
        return;
    }
    let mut nonempty = true;
    if a.xmax <= a.xmin {
        nonempty = false;
        k.inconsistent(
            "arena.xmax",
            format!("{} must be greater than arena.xmin ({})", a.xmax, a.xmin),
        );
    }
    if a.ymax <= a.ymin {
        nonempty = false;
        k.inconsistent(
            "arena.ymax",
            format!("{} must be greater than arena.ymin ({})", a.ymax, a.ymin),
        );
    }
    if nonempty && nx && ny {
        let w = (a.xmax - a.xmin) / f64::from(c.grid.nx);
        let h = (a.ymax - a.ymin) / f64::from(c.grid.ny);
        for (key, size, axis) in [("grid.nx", w, "wide"), ("grid.ny", h, "high")] {
            if size < MIN_CELL {
                k.inconsistent(
                    key,
                    format!("cells would be {size:.3} m {axis}; at least {MIN_CELL} m is needed"),
                );
            }
        }
    }
}

/// Cells per axis at most: 65 536 states is far past what learning is meant for.
pub const MAX_CELLS_PER_AXIS: u64 = 256;

/// The smallest cell that makes sense with ~2 cm StarGazer repeatability.
const MIN_CELL: f64 = 0.05;

fn localization(c: &Config, k: &mut Checker<'_>) {
    let l = &c.localization;
    k.int(
        "localization.distrust_after_id_change",
        u64::from(l.distrust_after_id_change),
        0,
        50,
        "frames",
    );
    k.int(
        "localization.distrust_after_dead_zone",
        u64::from(l.distrust_after_dead_zone),
        0,
        50,
        "frames",
    );
    if k.range(
        "localization.speed_gate_mps",
        l.speed_gate_mps,
        B::X(0.0),
        B::I(10.0),
        "m/s",
    ) {
        let fastest = c.motion.max_speed_mps.max(c.teaching.teleop_max_speed_mps);
        // Only against speed limits that are valid themselves (else that is the problem).
        if fastest <= KOBUKI_MAX_SPEED && l.speed_gate_mps <= fastest {
            k.inconsistent(
                "localization.speed_gate_mps",
                format!(
                    "{} m/s would reject fixes of a robot moving at its own speed limit ({fastest} m/s, \
                     motion.max_speed_mps / teaching.teleop_max_speed_mps)",
                    l.speed_gate_mps
                ),
            );
        }
    }
    k.range(
        "localization.odometry_gate_m",
        l.odometry_gate_m,
        B::X(0.0),
        B::I(10.0),
        "m",
    );
    k.range(
        "localization.odometry_gate_deg",
        l.odometry_gate_deg,
        B::X(0.0),
        B::I(180.0),
        "°",
    );
    k.range(
        "localization.lost_timeout_s",
        l.lost_timeout_s,
        B::I(0.1),
        B::I(60.0),
        "s",
    );
}

fn learning(c: &Config, k: &mut Checker<'_>) {
    let l = &c.learning;
    k.range("learning.gamma", l.gamma, B::X(0.0), B::X(1.0), "");
    k.int("learning.max_order", u64::from(l.max_order), 2, 20, "");
    k.int(
        "learning.extra_orders",
        u64::from(l.extra_orders),
        0,
        10,
        "",
    );
    k.int(
        "learning.max_iterations",
        u64::from(l.max_iterations),
        1,
        100_000,
        "",
    );
    if let Order::Fixed(n) = l.order
        && k.int("learning.order", u64::from(n), 1, 20, "")
    {
        let cells = c.grid.nx.min(c.grid.ny);
        if n > cells {
            k.inconsistent(
                "learning.order",
                format!(
                    "order {n} needs at least {n} cells along each axis, the grid is {}×{}",
                    c.grid.nx, c.grid.ny
                ),
            );
        }
    }
}

fn motion(c: &Config, k: &mut Checker<'_>) {
    let m = &c.motion;
    let speed = k.range(
        "motion.max_speed_mps",
        m.max_speed_mps,
        B::X(0.0),
        B::I(KOBUKI_MAX_SPEED),
        "m/s (the Kobuki's limit)",
    );
    k.range(
        "motion.max_turn_rate_radps",
        m.max_turn_rate_radps,
        B::X(0.0),
        B::I(KOBUKI_MAX_TURN_RATE),
        "rad/s (the Kobuki's 180°/s)",
    );
    k.range(
        "motion.max_accel_mps2",
        m.max_accel_mps2,
        B::X(0.0),
        B::I(5.0),
        "m/s²",
    );
    k.range(
        "motion.max_angular_accel_radps2",
        m.max_angular_accel_radps2,
        B::X(0.0),
        B::I(20.0),
        "rad/s²",
    );
    if k.range(
        "motion.arrival_tolerance_m",
        m.arrival_tolerance_m,
        B::X(0.0),
        B::I(0.5),
        "m",
    ) && c.arena.xmax > c.arena.xmin
        && c.arena.ymax > c.arena.ymin
        && c.grid.nx >= 2
        && c.grid.ny >= 2
    {
        let cell = ((c.arena.xmax - c.arena.xmin) / f64::from(c.grid.nx))
            .min((c.arena.ymax - c.arena.ymin) / f64::from(c.grid.ny));
        if cell >= MIN_CELL && m.arrival_tolerance_m >= cell / 2.0 {
            k.inconsistent(
                "motion.arrival_tolerance_m",
                format!(
                    "{} m is not below half a cell ({:.3} m): the robot could \"arrive\" without entering the cell",
                    m.arrival_tolerance_m,
                    cell / 2.0
                ),
            );
        }
    }
    let ht = k.range(
        "motion.heading_tolerance_deg",
        m.heading_tolerance_deg,
        B::X(0.0),
        B::X(90.0),
        "°",
    );
    let tp = k.range(
        "motion.turn_in_place_deg",
        m.turn_in_place_deg,
        B::X(0.0),
        B::I(180.0),
        "°",
    );
    if ht && tp && m.turn_in_place_deg <= m.heading_tolerance_deg {
        k.inconsistent(
            "motion.turn_in_place_deg",
            format!(
                "{}° must be above motion.heading_tolerance_deg ({}°), or turning would never end",
                m.turn_in_place_deg, m.heading_tolerance_deg
            ),
        );
    }
    k.range(
        "motion.heading_gain",
        m.heading_gain,
        B::X(0.0),
        B::I(20.0),
        "1/s",
    );
    for (key, v) in [
        ("motion.approach_speed_mps", m.approach_speed_mps),
        ("motion.backoff_speed_mps", m.backoff_speed_mps),
    ] {
        if k.range(key, v, B::X(0.0), B::I(KOBUKI_MAX_SPEED), "m/s") && speed && v > m.max_speed_mps
        {
            k.inconsistent(
                key,
                format!(
                    "{v} m/s is above motion.max_speed_mps ({} m/s)",
                    m.max_speed_mps
                ),
            );
        }
    }
    k.range(
        "motion.backoff_distance_m",
        m.backoff_distance_m,
        B::I(0.0),
        B::I(1.0),
        "m",
    );
    k.range(
        "motion.bumper_reach_m",
        m.bumper_reach_m,
        B::X(0.0),
        B::I(1.0),
        "m",
    );
    k.range(
        "motion.min_pose_quality",
        m.min_pose_quality,
        B::I(0.0),
        B::I(1.0),
        "",
    );
}

fn teaching(c: &Config, k: &mut Checker<'_>) {
    let t = &c.teaching;
    k.range(
        "teaching.deadman_timeout_s",
        t.deadman_timeout_s,
        B::I(0.05),
        B::I(5.0),
        "s",
    );
    k.range(
        "teaching.teleop_max_speed_mps",
        t.teleop_max_speed_mps,
        B::X(0.0),
        B::I(KOBUKI_MAX_SPEED),
        "m/s (the Kobuki's limit)",
    );
    k.range(
        "teaching.teleop_max_turn_rate_radps",
        t.teleop_max_turn_rate_radps,
        B::X(0.0),
        B::I(KOBUKI_MAX_TURN_RATE),
        "rad/s (the Kobuki's 180°/s)",
    );
    k.range(
        "teaching.teleop_accel_mps2",
        t.teleop_accel_mps2,
        B::X(0.0),
        B::I(5.0),
        "m/s²",
    );
    k.range(
        "teaching.teleop_angular_accel_radps2",
        t.teleop_angular_accel_radps2,
        B::X(0.0),
        B::I(20.0),
        "rad/s²",
    );
    k.range(
        "teaching.deadman_decel_mps2",
        t.deadman_decel_mps2,
        B::X(0.0),
        B::I(10.0),
        "m/s²",
    );
    k.range(
        "teaching.deadman_angular_decel_radps2",
        t.deadman_angular_decel_radps2,
        B::X(0.0),
        B::I(40.0),
        "rad/s²",
    );
    let rp = k.range(
        "teaching.record_period_s",
        t.record_period_s,
        B::I(0.02),
        B::I(1.0),
        "s",
    );
    let fi = k.range(
        "teaching.flush_interval_s",
        t.flush_interval_s,
        B::X(0.0),
        B::I(1.0),
        "s",
    );
    if rp && fi && t.record_period_s > t.flush_interval_s {
        k.inconsistent(
            "teaching.record_period_s",
            format!(
                "{} s is longer than teaching.flush_interval_s ({} s): a flush would often have nothing new",
                t.record_period_s, t.flush_interval_s
            ),
        );
    }
}

fn rest(c: &Config, k: &mut Checker<'_>) {
    let b = &c.buttons;
    if let Some(bit) = b.mode_switch_input {
        k.int(
            "buttons.mode_switch_input",
            u64::from(bit),
            0,
            3,
            "(the Kobuki's digital inputs)",
        );
    }
    k.int(
        "buttons.mode_switch_debounce_ms",
        b.mode_switch_debounce_ms,
        0,
        1000,
        "ms",
    );
    k.int(
        "safety.kobuki_stream_timeout_ms",
        c.safety.kobuki_stream_timeout_ms,
        40,
        2000,
        "ms (the base streams every 20 ms)",
    );
    if c.state.dir.as_os_str().is_empty() {
        k.fail(
            "state.dir",
            ProblemKind::InvalidValue,
            "must not be empty".into(),
        );
    }
    k.int("capture.max_file_mb", c.capture.max_file_mb, 1, 4096, "MB");
    k.int("capture.keep_files", c.capture.keep_files, 1, 1000, "");
    let d = &c.diagnostics;
    k.range(
        "diagnostics.status_rate_hz",
        d.status_rate_hz,
        B::I(10.0),
        B::I(50.0),
        "Hz",
    );
    ipc(c, k);
    if let Some(problem) = log_filter_problem(&c.logging.level) {
        k.fail(
            "logging.level",
            ProblemKind::InvalidValue,
            format!("{:?} is not a log filter: {problem}", c.logging.level),
        );
    }
}

/// What is wrong with a `tracing` filter, as the daemon reads it (`EnvFilter`, which on its
/// own takes a bare word such as `verbose` as a target name and so logs nothing else): every
/// directive must parse, and one without `=` must be a level.
fn log_filter_problem(filter: &str) -> Option<String> {
    if let Err(e) = tracing_subscriber::EnvFilter::builder().parse(filter) {
        return Some(e.to_string());
    }
    for d in filter.split(',').map(str::trim) {
        if d.is_empty() || d.contains('=') || d.contains('[') {
            continue;
        }
        if d.parse::<tracing::level_filters::LevelFilter>().is_err() {
            return Some(format!(
                "`{d}` is not a level (error, warn, info, debug, trace, off); a target needs one, \
                 e.g. `{d}=debug`"
            ));
        }
    }
    None
}

/// The paths the daemon will use, on the file system (for a file loaded from disk, after
/// relative paths were resolved): the state directory must be a directory or creatable.
pub(crate) fn paths(c: &Config, index: &KeyIndex<'_>) -> Vec<Problem> {
    let mut k = Checker {
        index,
        problems: Vec::new(),
    };
    let dir = &c.state.dir;
    if !dir.as_os_str().is_empty()
        && let Some(problem) = state_dir_problem(dir)
    {
        k.fail("state.dir", ProblemKind::InvalidValue, problem);
    }
    k.problems
}

/// Why `dir` cannot be the state directory: it exists and is not a directory, or the nearest
/// existing ancestor is not one (so it cannot be created). A missing directory is fine: the
/// daemon creates it (whether it may is only known to the user it runs as, often not the one
/// checking).
fn state_dir_problem(dir: &std::path::Path) -> Option<String> {
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => return None,
        Ok(_) => {
            return Some(format!("{} exists and is not a directory", dir.display()));
        }
        Err(e)
            if !matches!(
                e.kind(),
                std::io::ErrorKind::NotFound | std::io::ErrorKind::NotADirectory
            ) =>
        {
            return Some(format!("cannot use {}: {e}", dir.display()));
        }
        Err(_) => {}
    }
    for ancestor in dir.ancestors().skip(1) {
        if ancestor.as_os_str().is_empty() {
            break;
        }
        match std::fs::metadata(ancestor) {
            Ok(m) if m.is_dir() => return None,
            Ok(_) => {
                return Some(format!(
                    "{} cannot be created: {} is not a directory",
                    dir.display(),
                    ancestor.display()
                ));
            }
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::NotFound | std::io::ErrorKind::NotADirectory
                ) => {}
            Err(e) => {
                return Some(format!(
                    "{} cannot be created: {}: {e}",
                    dir.display(),
                    ancestor.display()
                ));
            }
        }
    }
    None
}

/// `[ipc]`: each setting checked on its own, so the problem is named by its key.
fn ipc(c: &Config, k: &mut Checker<'_>) {
    use crate::diag::IpcSettings;
    let i = &c.ipc;
    let checks = [
        (
            "ipc.prefix",
            IpcSettings {
                prefix: i.prefix.clone(),
                ..IpcSettings::default()
            },
        ),
        (
            "ipc.root",
            IpcSettings {
                root: i.root.clone(),
                ..IpcSettings::default()
            },
        ),
        (
            "ipc.iceoryx2_config",
            IpcSettings {
                iceoryx2_config: i.iceoryx2_config.clone(),
                ..IpcSettings::default()
            },
        ),
    ];
    for (key, one) in checks {
        if let Err(e) = one.to_iceoryx2() {
            k.fail(key, ProblemKind::InvalidValue, e.to_string());
        }
    }
    // Prefix and root together must leave room for iceoryx2's socket names.
    if i.prefix.is_some()
        && i.root.is_some()
        && let Err(e) = i.to_iceoryx2()
    {
        k.inconsistent("ipc.root", e.to_string());
    }
}
