//! The offline commands' arguments as a user types them (the built binary): negative numbers
//! reach the commands' own checks, every refusal names the option, the value and what is
//! expected, limits match the configuration's, contradictions are refused, output
//! directories are checked before any work, and the exit codes agree between commands.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_apprentice");

/// A fresh directory under the system's temporary directory, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> TempDir {
        static N: AtomicUsize = AtomicUsize::new(0);
        let dir = std::env::temp_dir().join(format!(
            "apprentice-cli-args-{name}-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }

    fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    fn str(&self, name: &str) -> String {
        self.path(name).to_str().unwrap().to_owned()
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

fn code(o: &Output) -> i32 {
    o.status.code().unwrap_or(-1)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Exit 2, nothing on stdout, and every one of `wants` in the message. `bench` writes into a
/// temporary `--out` unless one is given (should it run after all, nothing lands here).
fn refused(args: &[&str], wants: &[&str]) -> String {
    let scratch = TempDir::new("bench-out");
    let out = scratch.str("fig5");
    let mut args = args.to_vec();
    if args.first() == Some(&"bench") && !args.contains(&"--out") {
        args.extend(["--out", &out]);
    }
    let o = run(&args);
    let e = stderr(&o);
    assert_eq!(code(&o), 2, "{args:?}: {e}");
    assert!(o.stdout.is_empty(), "{args:?}: stdout {}", stdout(&o));
    assert!(!e.contains("unexpected argument"), "{args:?}: {e}");
    for w in wants {
        assert!(e.contains(w), "{args:?}: `{w}` not in: {e}");
    }
    e
}

/// An L on an 8×8 grid of 0.5 m cells over (0,0)–(4,4): east along row 1 from column 1 to 6,
/// then north up column 6 to row 6 (the destination).
fn write_demo(path: &Path) {
    let mut cells: Vec<(u32, u32)> = (1..=6).map(|c| (c, 1)).collect();
    cells.extend((2..=6).map(|r| (6, r)));
    let mut text = String::from("x,y\n");
    for (c, r) in cells {
        for k in 0..3 {
            let x = f64::from(c) * 0.5 + 0.2 + 0.05 * f64::from(k);
            let y = f64::from(r) * 0.5 + 0.25;
            text.push_str(&format!("{x:.3},{y:.3}\n"));
        }
    }
    std::fs::write(path, text).unwrap();
}

/// `learn` with the demonstration of `dir`, the 8×8 grid unless `extra` gives one.
fn learn(dir: &TempDir, extra: &[&str]) -> Output {
    let demo = dir.str("demo.csv");
    if !dir.path("demo.csv").exists() {
        write_demo(&dir.path("demo.csv"));
    }
    let mut args = vec!["learn", "--demo", &demo, "--arena", "0,0,4,4"];
    if !extra.contains(&"--grid") {
        args.extend(["--grid", "8x8"]);
    }
    args.extend_from_slice(extra);
    run(&args)
}

fn learn_refused(dir: &TempDir, extra: &[&str], wants: &[&str]) -> String {
    let demo = dir.str("demo.csv");
    if !dir.path("demo.csv").exists() {
        write_demo(&dir.path("demo.csv"));
    }
    let mut args = vec!["learn", "--demo", &demo, "--arena", "0,0,4,4"];
    if !extra.contains(&"--grid") {
        args.extend(["--grid", "8x8"]);
    }
    args.extend_from_slice(extra);
    refused(&args, wants)
}

/// A learned model of the L in `dir`.
fn model(dir: &TempDir) -> String {
    let m = dir.str("model.json");
    let o = learn(dir, &["--out", &m]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    m
}

#[test]
fn negative_numbers_reach_the_commands_own_checks() {
    let dir = TempDir::new("negative");
    let m = model(&dir);
    refused(
        &["plan", "--model", &m, "--start", "-1,0"],
        &["--start `-1,0`", "`-1` is negative", "cell index"],
    );
    refused(
        &["plan", "--model", &m, "--block", "-1,0"],
        &["--block `-1,0`", "`-1` is negative"],
    );
    refused(
        &[
            "plot",
            "--model",
            &m,
            "--out",
            &dir.str("p"),
            "--start",
            "-2,1",
        ],
        &["--start `-2,1`", "`-2` is negative"],
    );
    learn_refused(
        &dir,
        &["--grid", "-5x10"],
        &["--grid `-5x10`", "`-5` is negative", "2 to 256"],
    );
    learn_refused(&dir, &["--order", "-1"], &["--order `-1`", "1 to 64"]);
    learn_refused(&dir, &["--seed", "-1"], &["--seed", "`-1` is negative"]);
    learn_refused(&dir, &["--max-order", "-3"], &["--max-order", "`-3`"]);
    refused(&["bench", "--seed", "-1"], &["--seed", "`-1` is negative"]);
    refused(&["bench", "--repeats", "-2"], &["--repeats", "`-2`"]);
    refused(&["sim", "--seed", "-1"], &["--seed", "`-1` is negative"]);
}

#[test]
fn parse_messages_name_the_option_the_value_and_what_is_expected() {
    let dir = TempDir::new("messages");
    let m = model(&dir);
    let e = refused(
        &["plan", "--model", &m, "--start", "1,2,3"],
        &["--start `1,2,3`", "COL,ROW"],
    );
    assert!(!e.contains("`2,3`"), "{e}");
    let e = learn_refused(
        &dir,
        &["--grid", "10x10x10"],
        &["--grid `10x10x10`", "NXxNY"],
    );
    assert!(!e.contains("`10x10` is not"), "{e}");
    let e = learn_refused(
        &dir,
        &["--grid", "99999999999x2"],
        &["--grid", "`99999999999` is too large", "2 to 256"],
    );
    assert!(!e.contains("not a whole number"), "{e}");
    for size in ["0", "1", "4", "2000"] {
        refused(
            &["bench", "--sizes", size],
            &["--sizes", &format!("`{size}`"), "from 5 to 200"],
        );
    }
    refused(
        &["bench", "--sizes", "300", "--bases", "legendre"],
        &["--sizes `300`", "from 5 to 256"],
    );
}

#[test]
fn learn_refuses_the_grids_the_configuration_refuses() {
    let dir = TempDir::new("grids");
    for (grid, side) in [
        ("1x10", "`1` is too small"),
        ("10x1", "`1` is too small"),
        ("257x10", "`257` is too large"),
        ("300x300", "`300` is too large"),
    ] {
        learn_refused(&dir, &["--grid", grid], &["--grid", side, "2 to 256"]);
    }
}

#[test]
fn learn_refuses_a_max_order_below_the_order_and_warns_of_ignored_options() {
    let dir = TempDir::new("orders");
    learn_refused(
        &dir,
        &["--max-order", "2", "--order", "5"],
        &["--order 5", "--max-order 2"],
    );
    learn_refused(&dir, &["--max-order", "70"], &["--max-order 70", "2 to 64"]);
    learn_refused(&dir, &["--order", "65"], &["--order `65`", "1 to 64"]);
    // As the configuration warns of `order` with `basis = "indicator"`.
    let o = learn(&dir, &["--order", "3", "--basis", "indicator"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("warning: --order 3 is ignored with --basis indicator"),
        "{}",
        stderr(&o)
    );
    let help = stdout(&run(&["learn", "--help"]));
    let line = |flag: &str| {
        let i = help
            .find(flag)
            .unwrap_or_else(|| panic!("{flag} in {help}"));
        help[i..]
            .split("\n      --")
            .next()
            .unwrap_or_default()
            .to_owned()
    };
    assert!(line("--order <").contains("1 to 64"), "{help}");
    let max = line("--max-order <");
    assert!(
        max.contains("2 to 64") && max.contains("learning.max_order") && max.contains('8'),
        "{max}"
    );
}

#[test]
fn gamma_must_be_greater_than_0_and_less_than_1_in_learn_and_bench() {
    let dir = TempDir::new("gamma");
    for g in ["0", "1", "-0.1"] {
        learn_refused(
            &dir,
            &["--gamma", g],
            &["--gamma", "greater than 0 and less than 1"],
        );
        refused(
            &["bench", "--quick", "--gamma", g],
            &["--gamma", "greater than 0 and less than 1"],
        );
    }
    for cmd in ["learn", "bench"] {
        let help = stdout(&run(&[cmd, "--help"]));
        assert!(
            help.contains("greater than 0 and less than 1"),
            "{cmd}: {help}"
        );
    }
}

#[test]
fn bench_refuses_what_it_would_not_run_as_asked() {
    refused(&["bench", "--sizes", "4"], &["--sizes `4`", "from 5"]);
    refused(&["bench", "--repeats", "0"], &["--repeats 0"]);
    refused(&["bench", "--step", "0"], &["--step 0", "2 or more"]);
    refused(&["bench", "--step", "1"], &["--step 1", "2 or more"]);
}

#[test]
fn a_blocked_default_start_is_not_called_a_start_flag() {
    let dir = TempDir::new("defaultstart");
    let m = model(&dir);
    let e = refused(
        &["plan", "--model", &m, "--block", "1,1"],
        &["(1,1)", "blocked", "taught route's first cell"],
    );
    assert!(!e.contains("--start (1,1)"), "{e}");
    let e = refused(
        &[
            "plot",
            "--model",
            &m,
            "--out",
            &dir.str("p"),
            "--block",
            "1,1",
        ],
        &["(1,1)", "blocked", "taught route's first cell"],
    );
    assert!(!e.contains("--start (1,1)"), "{e}");
    // With --start given, the flag is named.
    refused(
        &["plan", "--model", &m, "--start", "3,1", "--block", "3,1"],
        &["--start (3,1) is blocked"],
    );
}

#[test]
fn plot_exits_4_as_plan_does_when_the_destination_cannot_be_reached() {
    let dir = TempDir::new("plot4");
    let m = model(&dir);
    let out = dir.path("p");
    let o = run(&[
        "plot",
        "--model",
        &m,
        "--out",
        out.to_str().unwrap(),
        "--block",
        "6,6",
    ]);
    assert_eq!(code(&o), 4, "{}", stderr(&o));
    assert!(stderr(&o).contains("cannot be reached"), "{}", stderr(&o));
    // The figures are still written.
    for name in ["reward.svg", "policy.svg", "routes.svg"] {
        assert!(out.join(name).is_file(), "{name}");
    }
    let p = run(&["plan", "--model", &m, "--block", "6,6"]);
    assert_eq!(code(&p), 4);
    let help = stdout(&run(&["plot", "--help"]));
    assert!(
        help.contains("Exit status") && help.contains("4 "),
        "{help}"
    );
}

/// A directory nobody (not even root) can create files in: /sys.
fn unwritable() -> &'static str {
    "/sys"
}

#[test]
fn output_directories_are_checked_before_any_work() {
    let dir = TempDir::new("outdirs");
    std::fs::write(dir.path("afile"), "x").unwrap();
    let afile = dir.str("afile");
    let start = Instant::now();
    refused(
        &["sim", "--out", unwritable()],
        &["--out", "`/sys`", "cannot be written"],
    );
    refused(
        &["sim", "--out", &afile],
        &["--out", "afile", "exists and is not a directory"],
    );
    // Refused up front: no table printed, in well under the benchmark's time.
    refused(
        &["bench", "--quick", "--out", unwritable()],
        &["--out", "`/sys`", "cannot be written"],
    );
    refused(
        &["bench", "--quick", "--out", &afile],
        &["exists and is not a directory"],
    );
    assert!(start.elapsed() < Duration::from_secs(20));
    // A directory without write permission (only meaningful when not root).
    let ro = dir.path("ro");
    std::fs::create_dir(&ro).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
    if std::fs::write(ro.join("probe"), "x").is_err() {
        refused(
            &["sim", "--out", ro.to_str().unwrap()],
            &["--out", "cannot be written"],
        );
    }
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
}

#[test]
fn ctl_arguments_are_described_in_their_help() {
    for (args, arg, words) in [
        (&["ctl", "unblock", "--help"][..], "<CELL>", "COL,ROW"),
        (&["ctl", "block", "--help"][..], "<CELL>", "COL,ROW"),
        (&["ctl", "load-model", "--help"][..], "<PATH>", "model file"),
    ] {
        let help = stdout(&run(args));
        let line = help
            .lines()
            .find(|l| l.trim_start().starts_with(arg))
            .unwrap_or_else(|| panic!("{args:?}: no {arg} line in {help}"));
        assert!(line.contains(words), "{args:?}: {line}");
    }
}
