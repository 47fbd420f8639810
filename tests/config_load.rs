//! Configuration: the example loads, a minimal file works, and every class of refusal names the
//! key (and the line, and the file when loaded from one).

use std::path::{Path, PathBuf};

use apprentice::config::{Basis, Config, ConfigError, Method, Order, ProblemKind};

fn example_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("config/apprentice.toml")
}

fn refuse(text: &str) -> ConfigError {
    match Config::from_toml_str(text) {
        Ok(c) => panic!("accepted {text:?} as {c:?}"),
        Err(e) => e,
    }
}

/// Refused with exactly one problem of `kind` at `key` (and `line`, if given).
fn assert_refused(text: &str, kind: ProblemKind, key: &str, line: Option<usize>) -> ConfigError {
    let e = refuse(text);
    assert_eq!(e.problems().len(), 1, "{e}");
    let p = e.first();
    assert_eq!(p.kind, kind, "{e}");
    assert_eq!(p.key.as_deref(), Some(key), "{e}");
    if let Some(line) = line {
        assert_eq!(p.line, Some(line), "{e}");
    }
    let shown = e.to_string();
    assert!(shown.contains(key), "the message names the key: {shown}");
    e
}

#[test]
fn the_example_loads_without_warnings() {
    let c = Config::load(&example_path()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(c.stargazer.landmarks.len(), 4);
    assert_eq!(c.stargazer.landmarks[2].id, 48);
    assert_eq!(c.learning.order, Order::Auto);
    assert_eq!(c.learning.method, Method::Exact);
    assert!(c.warnings().is_empty(), "{:?}", c.warnings());
    // Apart from the example landmarks, the example shows the defaults.
    let mut d = Config::default();
    d.stargazer.landmarks = c.stargazer.landmarks.clone();
    assert_eq!(c, d, "config/apprentice.toml and the defaults differ");
}

#[test]
fn an_empty_file_is_the_defaults() {
    let c = Config::from_toml_str("").unwrap();
    assert_eq!(c, Config::default());
    assert_eq!(c.grid().unwrap().len(), 100);
    assert_eq!(c.kobuki_stream_timeout().as_millis(), 100);
    assert_eq!(c.teleop_params().deadman_timeout.as_millis(), 500);
    assert!(c.mode_switch().is_none());
    assert_eq!(c.warnings().len(), 1, "warns about the empty landmark map");
}

#[test]
fn a_minimal_file_works() {
    let c = Config::from_toml_str(
        r#"
        arena = { xmin = -2.0, ymin = -1.5, xmax = 4.0, ymax = 3.0 }
        grid = { nx = 12, ny = 9 }
        [[stargazer.landmarks]]
        id = 24610
        x = 0.0
        y = 0.0
        "#,
    )
    .unwrap();
    let g = c.grid().unwrap();
    assert_eq!((g.nx(), g.ny()), (12, 9));
    assert_eq!(g.cell_width(), 0.5);
    assert_eq!(c.stargazer.landmarks[0].yaw_deg, 0.0);
    assert!(c.warnings().is_empty());
}

#[test]
fn derived_parameters_convert_units() {
    let c = Config::from_toml_str(
        "[motion]\nheading_tolerance_deg = 9.0\nturn_in_place_deg = 45.0\n\
         [buttons]\nmode_switch_input = 2\nmode_switch_active_high = false\n\
         [teaching]\ndeadman_timeout_s = 0.25\n[diagnostics]\nstatus_rate_hz = 25\n",
    )
    .unwrap();
    let p = c.executor_params();
    assert!((p.heading_tolerance - 9f64.to_radians()).abs() < 1e-12);
    assert!((p.turn_in_place_above - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
    assert_eq!(c.teleop_params().deadman_timeout.as_millis(), 250);
    assert_eq!(c.status_period().as_millis(), 40);
    let mut sw = c.mode_switch().expect("a switch on input 2");
    assert_eq!(sw.update(0b100, std::time::Duration::ZERO), None);
    assert_eq!(sw.is_on(), Some(false), "active low: input 2 high is off");
}

#[test]
fn unknown_key() {
    let e = assert_refused(
        "[motion]\nmax_speed_mps = 0.3\nmax_sped_mps = 0.3\n",
        ProblemKind::UnknownKey,
        "motion.max_sped_mps",
        Some(3),
    );
    assert!(
        e.to_string().contains("unknown field `max_sped_mps`"),
        "{e}"
    );
}

#[test]
fn unknown_section() {
    assert_refused(
        "[moton]\nmax_speed_mps = 0.3\n",
        ProblemKind::UnknownKey,
        "moton",
        Some(1),
    );
}

#[test]
fn unknown_key_in_a_landmark() {
    assert_refused(
        "[[stargazer.landmarks]]\nid = 1\nx = 0\ny = 0\n\n[[stargazer.landmarks]]\nid = 2\nx = 0\ny = 0\nz = 2.4\n",
        ProblemKind::UnknownKey,
        "stargazer.landmarks[1].z",
        Some(10),
    );
}

#[test]
fn wrong_type() {
    let e = assert_refused(
        "\n[motion]\nmax_speed_mps = \"fast\"\n",
        ProblemKind::WrongType,
        "motion.max_speed_mps",
        Some(3),
    );
    assert!(
        e.to_string()
            .ends_with("motion.max_speed_mps: expected a number, found the string \"fast\""),
        "{e}"
    );
    assert_refused(
        "[grid]\nnx = 2.5\n",
        ProblemKind::WrongType,
        "grid.nx",
        Some(2),
    );
    assert_refused(
        "[buttons]\nenabled = 1\n",
        ProblemKind::WrongType,
        "buttons.enabled",
        Some(2),
    );
    assert_refused("motion = 3\n", ProblemKind::WrongType, "motion", Some(1));
}

#[test]
fn a_section_or_a_landmark_given_as_an_array_is_refused() {
    // serde would read these field by field in order: refused, naming the key.
    let e = assert_refused(
        "[stargazer]\nmount = [0.1, 0.0, 0.0]\n",
        ProblemKind::WrongType,
        "stargazer.mount",
        Some(2),
    );
    assert!(
        e.to_string().contains("a `[stargazer.mount]` section"),
        "{e}"
    );
    assert_refused(
        "motion = [0.3]\n",
        ProblemKind::WrongType,
        "motion",
        Some(1),
    );
    let e = assert_refused(
        "[stargazer]\nlandmarks = [\n  { id = 1, x = 0.0, y = 0.0 },\n  [2, 1.0, 0.0],\n]\n",
        ProblemKind::WrongType,
        "stargazer.landmarks[1]",
        Some(4),
    );
    assert!(
        e.to_string().contains("a `[[stargazer.landmarks]]` entry"),
        "{e}"
    );
    // It does not hide the other problems.
    let e = refuse("[stargazer]\nmount = [1]\n[grid]\nnx = \"ten\"\n");
    assert_eq!(
        problem_keys(&e),
        [
            ("stargazer.mount", ProblemKind::WrongType, Some(2)),
            ("grid.nx", ProblemKind::WrongType, Some(4)),
        ],
        "{e}"
    );
    // Tables in either spelling still load.
    let c = Config::from_toml_str(
        "stargazer.mount = { x = 0.1 }\nstargazer.landmarks = [{ id = 4, x = 1.0, y = 2.0 }]\n",
    )
    .unwrap();
    assert_eq!(c.stargazer.mount.x, 0.1);
    assert_eq!(c.stargazer.landmarks[0].id, 4);
}

#[test]
fn invalid_value() {
    assert_refused(
        "[learning]\nbasis = \"fourier\"\n",
        ProblemKind::InvalidValue,
        "learning.basis",
        Some(2),
    );
    assert_refused(
        "[learning]\norder = \"sometimes\"\n",
        ProblemKind::InvalidValue,
        "learning.order",
        Some(2),
    );
    assert_refused(
        "[grid]\nny = -3\n",
        ProblemKind::InvalidValue,
        "grid.ny",
        Some(2),
    );
    assert_refused(
        "[kobuki]\nbaud = 100000\n",
        ProblemKind::InvalidValue,
        "kobuki.baud",
        Some(2),
    );
    assert_refused(
        "[logging]\nlevel = \"loud=&\"\n",
        ProblemKind::InvalidValue,
        "logging.level",
        Some(2),
    );
}

#[test]
fn missing_key() {
    assert_refused(
        "[[stargazer.landmarks]]\nx = 1.0\ny = 2.0\n",
        ProblemKind::MissingKey,
        "stargazer.landmarks[0].id",
        Some(1),
    );
}

#[test]
fn out_of_range() {
    let e = assert_refused(
        "[motion]\nmax_speed_mps = 1.5\n",
        ProblemKind::OutOfRange,
        "motion.max_speed_mps",
        Some(2),
    );
    assert!(e.to_string().contains("≤ 0.7"), "{e}");
    assert_refused(
        "[motion]\nmax_speed_mps = nan\n",
        ProblemKind::OutOfRange,
        "motion.max_speed_mps",
        Some(2),
    );
    assert_refused(
        "[grid]\nnx = 1\n",
        ProblemKind::OutOfRange,
        "grid.nx",
        Some(2),
    );
    let e = assert_refused(
        "[grid]\nnx = 70000\n",
        ProblemKind::OutOfRange,
        "grid.nx",
        Some(2),
    );
    assert!(e.to_string().contains("from 2 to 256"), "{e}");
    assert_refused(
        "[buttons]\nmode_switch_input = 300\n",
        ProblemKind::OutOfRange,
        "buttons.mode_switch_input",
        Some(2),
    );
    assert_refused(
        "[learning]\ngamma = 1.0\n",
        ProblemKind::OutOfRange,
        "learning.gamma",
        Some(2),
    );
    assert_refused(
        "[learning]\norder = 0\n",
        ProblemKind::OutOfRange,
        "learning.order",
        Some(2),
    );
    assert_refused(
        "[learning]\nextra_orders = 11\n",
        ProblemKind::OutOfRange,
        "learning.extra_orders",
        Some(2),
    );
    assert_refused(
        "[teaching]\nflush_interval_s = 2.0\n",
        ProblemKind::OutOfRange,
        "teaching.flush_interval_s",
        Some(2),
    );
    assert_refused(
        "[safety]\nkobuki_stream_timeout_ms = 20\n",
        ProblemKind::OutOfRange,
        "safety.kobuki_stream_timeout_ms",
        Some(2),
    );
    let e = assert_refused(
        "[capture]\nenabled = true\nmax_file_mb = 0\n",
        ProblemKind::OutOfRange,
        "capture.max_file_mb",
        Some(3),
    );
    assert!(e.to_string().contains("from 1 to 4096 MB"), "{e}");
    assert_refused(
        "[capture]\nkeep_files = 0\n",
        ProblemKind::OutOfRange,
        "capture.keep_files",
        Some(2),
    );
    assert_refused(
        "[diagnostics]\nstatus_rate_hz = 5\n",
        ProblemKind::OutOfRange,
        "diagnostics.status_rate_hz",
        Some(2),
    );
    assert_refused(
        "[buttons]\nmode_switch_input = 4\n",
        ProblemKind::OutOfRange,
        "buttons.mode_switch_input",
        Some(2),
    );
    assert_refused(
        "[stargazer]\nangle_sign = 0\n",
        ProblemKind::OutOfRange,
        "stargazer.angle_sign",
        Some(2),
    );
    assert_refused(
        "[stargazer.mount]\nx = 2.0\n",
        ProblemKind::OutOfRange,
        "stargazer.mount.x",
        Some(2),
    );
    assert_refused(
        "[[stargazer.landmarks]]\nid = 0\nx = 0\ny = 0\n",
        ProblemKind::OutOfRange,
        "stargazer.landmarks[0].id",
        Some(2),
    );
}

#[test]
fn inconsistent_values() {
    let e = assert_refused(
        "[arena]\nxmin = 3.0\nxmax = 1.0\n",
        ProblemKind::Inconsistent,
        "arena.xmax",
        Some(3),
    );
    assert!(
        e.to_string().contains("arena.xmin"),
        "names the other key too: {e}"
    );
    assert_refused(
        "[motion]\nheading_tolerance_deg = 30\nturn_in_place_deg = 20\n",
        ProblemKind::Inconsistent,
        "motion.turn_in_place_deg",
        Some(3),
    );
    assert_refused(
        "[grid]\nnx = 5\nny = 4\n[learning]\norder = 6\n",
        ProblemKind::Inconsistent,
        "learning.order",
        Some(5),
    );
    assert_refused(
        "[grid]\nnx = 100\n[motion]\narrival_tolerance_m = 0.03\n",
        ProblemKind::Inconsistent,
        "motion.arrival_tolerance_m",
        Some(4),
    );
    assert_refused(
        "[localization]\nspeed_gate_mps = 0.2\n",
        ProblemKind::Inconsistent,
        "localization.speed_gate_mps",
        Some(2),
    );
    assert_refused(
        "[serial]\nreconnect_initial_s = 10\nreconnect_max_s = 2\n",
        ProblemKind::Inconsistent,
        "serial.reconnect_max_s",
        Some(3),
    );
    assert_refused(
        "[teaching]\nrecord_period_s = 1.0\nflush_interval_s = 0.5\n",
        ProblemKind::Inconsistent,
        "teaching.record_period_s",
        Some(2),
    );
    assert_refused(
        "[stargazer]\nport = \"/dev/kobuki\"\n",
        ProblemKind::Inconsistent,
        "stargazer.port",
        Some(2),
    );
    assert_refused(
        "[motion]\nmax_speed_mps = 0.05\nbackoff_speed_mps = 0.1\n",
        ProblemKind::Inconsistent,
        "motion.backoff_speed_mps",
        Some(3),
    );
    assert_refused(
        "[arena]\nxmax = 0.5\n[grid]\nnx = 20\n",
        ProblemKind::Inconsistent,
        "grid.nx",
        Some(4),
    );
}

#[test]
fn duplicate_landmark_ids_name_both_entries() {
    let e = assert_refused(
        "[[stargazer.landmarks]]\nid = 48\nx = 0\ny = 0\n[[stargazer.landmarks]]\nid = 370\nx = 1\ny = 0\n\
         [[stargazer.landmarks]]\nid = 48\nx = 2\ny = 0\n",
        ProblemKind::Inconsistent,
        "stargazer.landmarks[2].id",
        Some(10),
    );
    assert!(e.to_string().contains("stargazer.landmarks[0]"), "{e}");
}

#[test]
fn ipc_settings_are_checked_by_key() {
    assert_refused(
        "[ipc]\nprefix = \"a/b\"\n",
        ProblemKind::InvalidValue,
        "ipc.prefix",
        Some(2),
    );
    assert_refused(
        "[ipc]\nroot = \"relative/dir\"\n",
        ProblemKind::InvalidValue,
        "ipc.root",
        Some(2),
    );
    assert_refused(
        "[ipc]\niceoryx2_config = \"/nonexistent/iceoryx2.toml\"\n",
        ProblemKind::InvalidValue,
        "ipc.iceoryx2_config",
        Some(2),
    );
    assert_refused(
        "[ipc]\nprefx = \"robot_\"\n",
        ProblemKind::UnknownKey,
        "ipc.prefx",
        Some(2),
    );
    let c = Config::from_toml_str("[ipc]\nprefix = \"robot_a_\"\n").unwrap();
    assert_eq!(c.ipc.prefix.as_deref(), Some("robot_a_"));
}

#[test]
fn only_the_learning_methods_that_are_built_are_accepted() {
    let c = Config::from_toml_str("[learning]\nmethod = \"paper\"\n").unwrap();
    assert_eq!(c.learning.method, Method::Paper);
    let e = assert_refused(
        "[learning]\nmethod = \"maxent\"\n",
        ProblemKind::InvalidValue,
        "learning.method",
        Some(2),
    );
    assert!(e.to_string().contains("exact"), "{e}");
}

#[test]
fn syntax_error_names_the_line() {
    let e = refuse("[motion]\nmax_speed_mps = 0.3\n[teaching\n");
    assert_eq!(e.first().kind, ProblemKind::Syntax);
    assert_eq!(e.first().line, Some(3), "{e}");
    let e = refuse("[grid]\nnx = 4\nnx = 5\n");
    assert_eq!(e.first().line, Some(3), "duplicate key: {e}");
    assert!(
        e.to_string().ends_with("duplicate key: `nx = 5`"),
        "quotes the line: {e}"
    );
}

#[test]
fn every_problem_is_reported_at_once() {
    let e = refuse("[motion]\nmax_speed_mps = 2\nheading_gain = -1\n[learning]\ngamma = 3\n");
    let keys: Vec<_> = e
        .problems()
        .iter()
        .filter_map(|p| p.key.as_deref())
        .collect();
    assert_eq!(
        keys,
        [
            "motion.max_speed_mps",
            "motion.heading_gain",
            "learning.gamma"
        ],
        "in file order"
    );
    assert_eq!(e.to_string().lines().count(), 3);
}

/// The keys of the problems, in order.
fn problem_keys(e: &ConfigError) -> Vec<(&str, ProblemKind, Option<usize>)> {
    e.problems()
        .iter()
        .map(|p| (p.key.as_deref().unwrap_or(""), p.kind, p.line))
        .collect()
}

#[test]
fn a_type_error_or_an_unknown_key_does_not_hide_the_others() {
    let e = refuse("[grid]\nnx = \"ten\"\n[learning]\ngamma = 1.5\n");
    assert_eq!(
        problem_keys(&e),
        [
            ("grid.nx", ProblemKind::WrongType, Some(2)),
            ("learning.gamma", ProblemKind::OutOfRange, Some(4)),
        ],
        "{e}"
    );
    assert_eq!(e.to_string().lines().count(), 2, "{e}");

    let e = refuse("bogus = 1\n[nosuch]\nx = 1\n");
    assert_eq!(
        problem_keys(&e),
        [
            ("bogus", ProblemKind::UnknownKey, Some(1)),
            ("nosuch", ProblemKind::UnknownKey, Some(2)),
        ],
        "{e}"
    );

    // Every kind at once, in file order (the parser's maps are sorted by name, the report is
    // not); a range error of a key that parsed is reported too, but not a contradiction with a
    // key that did not (it is at its default, not at what the file meant).
    let e = refuse(
        "[[stargazer.landmarks]]\nid = 1\nx = \"a\"\ny = 0\nq = 3\n\
         [[stargazer.landmarks]]\nx = 0\ny = 0\n\
         [[stargazer.landmarks]]\nid = 3\nx = 9999\ny = 0\n\
         [motion]\nmax_speed_mps = \"fast\"\napproach_speed_mps = 0.5\nheading_gain = -1\n\
         [arena]\nxmin = 0\nbogus = 1\n",
    );
    assert_eq!(
        problem_keys(&e),
        [
            ("stargazer.landmarks[0].x", ProblemKind::WrongType, Some(3)),
            ("stargazer.landmarks[0].q", ProblemKind::UnknownKey, Some(5)),
            (
                "stargazer.landmarks[1].id",
                ProblemKind::MissingKey,
                Some(6)
            ),
            (
                "stargazer.landmarks[2].x",
                ProblemKind::OutOfRange,
                Some(11)
            ),
            ("motion.max_speed_mps", ProblemKind::WrongType, Some(14)),
            ("motion.heading_gain", ProblemKind::OutOfRange, Some(16)),
            ("arena.bogus", ProblemKind::UnknownKey, Some(19)),
        ],
        "{e}"
    );
    // Each in the documented form, FILE:LINE:COL: KEY: PROBLEM.
    for (line, p) in e.to_string().lines().zip(e.problems()) {
        let key = p.key.as_deref().unwrap();
        assert!(
            line.starts_with(&format!("configuration:{}:", p.line.unwrap()))
                && line.contains(&format!(": {key}: ")),
            "{line}"
        );
    }
}

#[test]
fn type_errors_are_in_plain_words() {
    let cases = [
        (
            "[grid]\nnx = 1979-05-27\n",
            "grid.nx: expected a whole number, found a date",
        ),
        (
            "[grid]\nnx = 2.5\n",
            "grid.nx: expected a whole number, found 2.5",
        ),
        (
            "[grid]\nnx = 99999999999999999999\n",
            "grid.nx: 99999999999999999999 is too large (at most 4294967295)",
        ),
        (
            "[grid]\nnx = 99999999999\n",
            "grid.nx: 99999999999 is too large (at most 4294967295)",
        ),
        (
            "[grid]\nny = -3\n",
            "grid.ny: -3 is negative: expected a whole number, 0 or more",
        ),
        (
            "[stargazer]\nangle_sign = -1.0\n",
            "stargazer.angle_sign: expected -1 or 1, found -1.0",
        ),
        (
            "[stargazer]\nangle_sign = 300\n",
            "stargazer.angle_sign: expected -1 or 1, found 300",
        ),
        (
            "[buttons]\nenabled = 1\n",
            "buttons.enabled: expected true or false, found 1",
        ),
        (
            "[kobuki]\nport = 3\n",
            "kobuki.port: expected a string in quotes, found 3",
        ),
        ("motion = 3\n", "motion: expected a table, found 3"),
        (
            "[learning]\nbasis = 1\n",
            "learning.basis: expected a name in quotes, found 1",
        ),
        (
            "[learning]\norder = \"sometimes\"\n",
            "learning.order: expected \"auto\" or a whole number, found the string \"sometimes\"",
        ),
    ];
    for (text, want) in cases {
        let shown = refuse(text).to_string();
        assert!(shown.ends_with(want), "{text:?}: {shown}");
        for jargon in ["invalid type", "i128", "i8", "u32", "map", "floating point"] {
            assert!(!shown.contains(jargon), "{text:?}: {shown}");
        }
    }
}

#[test]
fn logging_level_must_be_a_level_or_directives() {
    for bad in ["verbose", "warn,verbose", "apprentice=loud", "info,,=debug"] {
        let text = format!("[logging]\nlevel = {bad:?}\n");
        let e = assert_refused(&text, ProblemKind::InvalidValue, "logging.level", Some(2));
        assert!(e.to_string().contains(bad), "{e}");
    }
    for good in [
        "error",
        "WARN",
        "off",
        "debug",
        "info,apprentice::daemon=debug",
        "apprentice=trace",
        "warn,[learn]=debug",
    ] {
        let text = format!("[logging]\nlevel = {good:?}\n");
        if let Err(e) = Config::from_toml_str(&text) {
            panic!("{good:?} refused: {e}");
        }
    }
}

fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "apprentice-config-test-{tag}-{}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn state_dir_must_be_a_directory_or_creatable() {
    let dir = temp_dir("state");
    let file = dir.join("a-file");
    std::fs::write(&file, "not a directory").unwrap();
    let config = dir.join("c.toml");
    for (state, problem) in [
        (
            "a-file".to_owned(),
            "exists and is not a directory".to_owned(),
        ),
        (
            file.display().to_string(),
            "exists and is not a directory".to_owned(),
        ),
        (
            "a-file/sub/dir".to_owned(),
            format!("cannot be created: {} is not a directory", file.display()),
        ),
    ] {
        std::fs::write(&config, format!("\n[state]\ndir = {state:?}\n")).unwrap();
        let e = Config::load(&config).unwrap_err();
        assert_eq!(
            problem_keys(&e),
            [("state.dir", ProblemKind::InvalidValue, Some(3))],
            "{e}"
        );
        assert!(e.to_string().contains(&problem), "{e}");

        // `run --check` refuses it with the configuration's exit code.
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_apprentice"))
            .args(["run", "--check", "--config"])
            .arg(&config)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(78));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("state.dir") && err.contains(&problem), "{err}");
    }
    // A directory, or one the daemon can create, is fine.
    for state in ["", "new/state/dir"] {
        let text = if state.is_empty() {
            format!("[state]\ndir = {:?}\n", dir.display().to_string())
        } else {
            format!("[state]\ndir = {state:?}\n")
        };
        std::fs::write(&config, text).unwrap();
        if let Err(e) = Config::load(&config) {
            panic!("{state:?}: {e}");
        }
    }
    assert!(!dir.join("new").exists(), "checking creates nothing");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_file_that_is_not_utf8_names_the_byte_and_line() {
    let dir = temp_dir("utf8");
    let path = dir.join("binary.toml");
    std::fs::write(&path, b"[arena]\nxmin = 0\nx\xffmax = 1\n").unwrap();
    let e = Config::load(&path).unwrap_err();
    assert_eq!(e.problems().len(), 1, "{e}");
    assert_eq!((e.first().line, e.first().column), (Some(3), Some(2)));
    assert_eq!(
        e.to_string(),
        format!(
            "{}:3:2: byte 18 is not valid UTF-8 (a configuration file is UTF-8 text)",
            path.display()
        )
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn load_names_the_file_and_line() {
    let dir = std::env::temp_dir().join(format!("apprentice-config-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.toml");
    std::fs::write(&path, "[grid]\nnx = 4\n\n[motion]\nmax_speed_mps = 9\n").unwrap();
    let e = Config::load(&path).unwrap_err();
    assert_eq!(e.file(), Some(path.as_path()));
    let shown = e.to_string();
    assert!(
        shown.starts_with(&format!(
            "{}:5:1: motion.max_speed_mps: 9 is out of range",
            path.display()
        )),
        "{shown}"
    );

    let missing = dir.join("nope.toml");
    let e = Config::load(&missing).unwrap_err();
    assert_eq!(e.first().kind, ProblemKind::Io);
    assert!(
        e.to_string().starts_with(&missing.display().to_string()),
        "{e}"
    );

    // A relative state directory is taken from the file's directory.
    let good = dir.join("good.toml");
    std::fs::write(&good, "[state]\ndir = \"state\"\n").unwrap();
    assert_eq!(Config::load(&good).unwrap().state.dir, dir.join("state"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn hand_built_configurations_are_validated_too() {
    let mut c = Config::default();
    assert!(c.validate().is_ok());
    c.motion.max_speed_mps = 3.0;
    c.learning.basis = Basis::Indicator;
    let e = c.validate().unwrap_err();
    assert_eq!(e.first().key.as_deref(), Some("motion.max_speed_mps"));
    assert_eq!(e.first().line, None);
}

#[test]
fn warnings_for_the_suspicious_but_allowed() {
    let c = Config::from_toml_str(
        "[learning]\nbasis = \"indicator\"\norder = 4\n[[stargazer.landmarks]]\nid = 5\nx = 40\ny = 0\n",
    )
    .unwrap();
    let w = c.warnings();
    assert_eq!(w.len(), 2, "{w:?}");
    assert!(w.iter().any(|s| s.contains("stargazer.landmarks[0]")));
    assert!(w.iter().any(|s| s.contains("learning.order")));
}

/// Every key path of the configuration, from the defaults plus the keys that have none.
fn all_keys() -> Vec<String> {
    fn walk(t: &toml::Table, prefix: &str, out: &mut Vec<String>) {
        for (k, v) in t {
            let path = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                toml::Value::Table(t) => walk(t, &path, out),
                _ => out.push(path),
            }
        }
    }
    let text = toml::to_string(&Config::default()).unwrap();
    let table: toml::Table = text.parse().unwrap();
    let mut keys = Vec::new();
    walk(&table, "", &mut keys);
    keys.retain(|k| k != "stargazer.landmarks");
    for k in [
        "buttons.mode_switch_input",
        "ipc.iceoryx2_config",
        "ipc.prefix",
        "ipc.root",
        "stargazer.landmarks.id",
        "stargazer.landmarks.x",
        "stargazer.landmarks.y",
        "stargazer.landmarks.yaw_deg",
    ] {
        keys.push(k.to_owned());
    }
    keys
}

#[test]
fn every_key_is_documented_and_in_the_example() {
    let keys = all_keys();
    assert!(keys.len() > 60, "{keys:?}");
    let doc = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/configuration.md"),
    )
    .unwrap();
    let example = std::fs::read_to_string(example_path()).unwrap();
    let mut missing = Vec::new();
    for k in &keys {
        if !doc.contains(&format!("`{k}`")) {
            missing.push(format!("docs/configuration.md: {k}"));
        }
        let leaf = k.rsplit('.').next().unwrap();
        if !example.lines().any(|l| {
            let l = l.trim_start_matches(['#', ' ']);
            l.starts_with(&format!("{leaf} =")) || l.contains(&format!(" {leaf} = "))
        }) {
            missing.push(format!("config/apprentice.toml: {k}"));
        }
    }
    assert!(missing.is_empty(), "undocumented: {missing:#?}");
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 512, .. Default::default() })]

    /// The example file with up to three values replaced by anything TOML can hold is loaded
    /// or refused — every problem with its key or its line — and never panics the loader.
    #[test]
    fn any_replaced_values_are_loaded_or_refused_by_key(
        picks in proptest::collection::vec((0usize..10_000, 0usize..16), 1..4),
    ) {
        let text = std::fs::read_to_string(example_path()).unwrap();
        let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
        let assignments: Vec<usize> = (0..lines.len())
            .filter(|&i| {
                let l = lines[i].trim_start();
                !l.starts_with('#') && !l.starts_with('[') && l.contains(" = ")
            })
            .collect();
        let values = [
            "\"x\"", "-1", "0", "1", "0.5", "-0.0", "1e300", "nan", "inf", "true", "[]", "{}",
            "1979-05-27", "99999999999999999999", "[1, \"a\"]", "{ x = 1 }",
        ];
        for (line, value) in &picks {
            let i = assignments[line % assignments.len()];
            let key = lines[i].split(" = ").next().unwrap_or("").to_owned();
            lines[i] = format!("{key} = {}", values[*value]);
        }
        let mutated = lines.join("\n");
        if let Err(e) = Config::from_toml_str(&mutated) {
            for p in e.problems() {
                proptest::prop_assert!(
                    p.key.is_some() || p.line.is_some(),
                    "a problem with neither key nor line: {p:?}\n{mutated}"
                );
            }
            proptest::prop_assert!(!e.to_string().is_empty());
        }
    }
}
