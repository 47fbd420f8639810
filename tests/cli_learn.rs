//! `apprentice learn`, `plan`, `plot` and `bench` as a user runs them: the built binary, real
//! files in a temporary directory, the DESIGN.md contracts (JSON keys, exit codes 0/2/3/4,
//! messages that name the problem).

use apprentice::learn::grid::{Cell, Grid};
use apprentice::learn::model::Model;
use apprentice::learn::rng::SplitMix64;
use apprentice::learn::synth::{self, TrackNoise};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_apprentice");

/// A fresh directory under the system's temporary directory, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> TempDir {
        let dir = std::env::temp_dir().join(format!(
            "apprentice-cli-learn-{name}-{}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }

    fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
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
    o.status.code().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn json(o: &Output) -> Value {
    let text = String::from_utf8_lossy(&o.stdout);
    serde_json::from_str(text.trim())
        .unwrap_or_else(|e| panic!("stdout is not one JSON object ({e}): {text}"))
}

fn cells(v: &Value) -> Vec<(u32, u32)> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|c| (c[0].as_u64().unwrap() as u32, c[1].as_u64().unwrap() as u32))
        .collect()
}

/// 8×8 cells of 0.5 m over (0,0)–(4,4).
const GRID: &str = "8x8";
const ARENA: &str = "0,0,4,4";

fn grid() -> Grid {
    Grid::new(
        8,
        8,
        apprentice::learn::grid::Arena {
            xmin: 0.0,
            ymin: 0.0,
            xmax: 4.0,
            ymax: 4.0,
        },
    )
    .unwrap()
}

/// An L: east along row 1 from column 1 to 6, then north up column 6 to row 6.
fn l_route() -> Vec<Cell> {
    let mut v: Vec<Cell> = (1..=6).map(|c| Cell::new(c, 1)).collect();
    v.extend((2..=6).map(|r| Cell::new(6, r)));
    v
}

/// Writes a recorded track along `route` (realistic noise: jitter, outliers, loops, gaps).
fn write_demo(path: &Path, route: &[Cell], seed: u64) {
    let track = synth::track(
        &grid(),
        route,
        &TrackNoise::realistic(),
        &mut SplitMix64::new(seed),
    );
    let mut text = String::from("t,x,y,theta,quality\n");
    for (t, x, y) in track {
        text.push_str(&format!("{t:.3},{x:.4},{y:.4},0.0,1\n"));
    }
    std::fs::write(path, text).unwrap();
}

fn learn(dir: &TempDir, demo: &Path, extra: &[&str]) -> Output {
    let model = dir.path("model.json");
    let mut args = vec![
        "learn",
        "--demo",
        demo.to_str().unwrap(),
        "--grid",
        GRID,
        "--arena",
        ARENA,
        "--out",
        model.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    run(&args)
}

/// A learned model of the L route in `dir`.
fn learned_model(dir: &TempDir) -> PathBuf {
    let demo = dir.path("demo.csv");
    write_demo(&demo, &l_route(), 7);
    let o = learn(dir, &demo, &[]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    dir.path("model.json")
}

#[test]
fn learn_reproduces_a_realisable_route_and_writes_the_model() {
    let dir = TempDir::new("ok");
    let demo = dir.path("demo.csv");
    write_demo(&demo, &l_route(), 7);
    let o = learn(&dir, &demo, &[]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let j = json(&o);
    for key in [
        "reproduced",
        "basis",
        "order",
        "coefficients",
        "iterations",
        "total_ms",
        "lp_ms",
        "demo_cells",
    ] {
        assert!(j.get(key).is_some(), "no `{key}` in {j}");
    }
    assert_eq!(j["reproduced"], true);
    assert_eq!(j["converged"], true);
    assert_eq!(j["basis"], "legendre");
    let order = j["order"].as_u64().unwrap();
    assert!(order >= 2);
    assert_eq!(
        j["coefficients"].as_array().unwrap().len() as u64,
        order * order
    );
    let want: Vec<(u32, u32)> = l_route().iter().map(|c| (c.col, c.row)).collect();
    // The noisy track (outliers, loops, gaps) cleans to exactly the route.
    assert_eq!(cells(&j["demo_cells"]), want);
    let model = Model::load(&dir.path("model.json")).unwrap();
    assert!(model.learned.reproduced);
    assert_eq!(model.demo_cells, l_route());
    assert_eq!(model.destination, Cell::new(6, 6));
}

#[test]
fn the_report_says_what_cleaning_did() {
    let dir = TempDir::new("cleaning");
    let demo = dir.path("demo.csv");
    write_demo(&demo, &l_route(), 7);
    // Line 41 gets line 40's time: kept, and counted.
    let text = std::fs::read_to_string(&demo).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    let t40 = lines[39].split(',').next().unwrap().to_owned();
    let rest: Vec<&str> = lines[40].splitn(2, ',').collect();
    lines[40] = format!("{t40},{}", rest[1]);
    std::fs::write(&demo, lines.join("\n") + "\n").unwrap();
    let o = learn(&dir, &demo, &[]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let c = &json(&o)["cleaning"];
    assert_eq!(c["samples"], (lines.len() - 1) as u64, "{c}");
    assert_eq!(c["repeated_times"], 1, "{c}");
    for key in ["outliers_dropped", "gaps_bridged", "loops_removed"] {
        assert!(c[key].is_u64(), "no `{key}` in {c}");
    }
    assert_eq!(json(&o)["model"].as_str(), dir.path("model.json").to_str());
}

#[test]
fn the_indicator_basis_has_no_order() {
    let dir = TempDir::new("indicator");
    let demo = dir.path("demo.csv");
    write_demo(&demo, &l_route(), 3);
    let o = learn(&dir, &demo, &["--basis", "indicator"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let j = json(&o);
    assert_eq!(j["basis"], "indicator");
    assert!(j["order"].is_null());
    assert_eq!(j["coefficients"].as_array().unwrap().len(), 64);
}

#[test]
fn grid_and_arena_come_from_the_configuration() {
    let dir = TempDir::new("config");
    let demo = dir.path("demo.csv");
    write_demo(&demo, &l_route(), 5);
    let config = dir.path("apprentice.toml");
    std::fs::write(
        &config,
        "[arena]\nxmin = 0.0\nymin = 0.0\nxmax = 4.0\nymax = 4.0\n\n[grid]\nnx = 8\nny = 8\n\n\
         [learning]\ngamma = 0.8\nextra_orders = 0\n",
    )
    .unwrap();
    let model = dir.path("m.json");
    let o = run(&[
        "learn",
        "--demo",
        demo.to_str().unwrap(),
        "--config",
        config.to_str().unwrap(),
        "--out",
        model.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let j = json(&o);
    assert_eq!(j["gamma"], 0.8);
    // `extra_orders = 0`: no order above the lowest that reproduces was tried.
    assert_eq!(
        j["orders_tried"].as_array().unwrap().last(),
        Some(&j["lowest_order"]),
        "{j}"
    );
    let m = Model::load(&model).unwrap();
    assert_eq!((m.grid.nx, m.grid.ny), (8, 8));
    assert_eq!(m.arena.xmax, 4.0);

    // A model planned with a configuration of another grid is refused.
    std::fs::write(&config, "[grid]\nnx = 10\nny = 10\n").unwrap();
    let o = run(&[
        "plan",
        "--model",
        model.to_str().unwrap(),
        "--config",
        config.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("8x8"), "{}", stderr(&o));

    // A refused configuration exits 78 as the daemon does, naming the key and its line.
    std::fs::write(&config, "[grid]\nnx = 8\nny = 8\ncolour = 3\n").unwrap();
    let o = run(&[
        "learn",
        "--demo",
        demo.to_str().unwrap(),
        "--config",
        config.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 78);
    let e = stderr(&o);
    assert!(e.contains("colour") && e.contains('4'), "{e}");
}

#[test]
fn bad_input_is_refused_with_the_problem_named() {
    let dir = TempDir::new("bad");
    let demo = dir.path("demo.csv");
    let d = demo.to_str().unwrap();
    let refuse = |file_text: Option<&str>, extra: &[&str], wants: &[&str]| {
        if let Some(t) = file_text {
            std::fs::write(&demo, t).unwrap();
        }
        let mut args = vec!["learn", "--demo", d];
        if !extra.contains(&"--grid") {
            args.extend(["--grid", GRID]);
        }
        args.extend(["--arena", ARENA]);
        args.extend_from_slice(extra);
        let o = run(&args);
        let e = stderr(&o);
        assert_eq!(code(&o), 2, "{args:?}: {e}");
        assert!(o.stdout.is_empty(), "nothing on stdout when refused");
        for w in wants {
            assert!(e.contains(w), "{args:?}: `{w}` not in: {e}");
        }
    };
    // No `y` column: the header is named.
    refuse(
        Some("t,x,theta\n0,0.7,0\n0.1,0.8,0\n"),
        &[],
        &["demo.csv:1", "`y`"],
    );
    // A field that is not a number: its line and column.
    refuse(
        Some("t,x,y\n0,0.7,0.7\n0.1,0.8,zero\n"),
        &[],
        &["demo.csv:3", "`y`"],
    );
    // Too short.
    refuse(Some("x,y\n0.7,0.7\n"), &[], &["too short"]);
    // Fewer than two distinct cells.
    refuse(
        Some("t,x,y\n0,0.7,0.7\n0.1,0.71,0.7\n0.2,0.72,0.7\n0.3,0.7,0.72\n"),
        &[],
        &["two distinct cells"],
    );
    // Leaves the arena: the line is named.
    let mut t = String::from("t,x,y\n");
    for i in 0..40 {
        let x = 3.0 + 0.04 * f64::from(i);
        t.push_str(&format!("{:.2},{x:.3},0.75\n", f64::from(i) * 0.1));
    }
    refuse(Some(&t), &[], &["leaves the arena", "line "]);
    // A bad grid, an empty grid, a bad arena, a bad gamma, a bad basis.
    write_demo(&demo, &l_route(), 1);
    refuse(None, &["--grid", "8by8"], &["--grid", "8by8"]);
    refuse(None, &["--grid", "0x8"], &["0x8"]);
    refuse(None, &["--arena", "0,0,4"], &["--arena"]);
    refuse(None, &["--gamma", "1.5"], &["--gamma"]);
    refuse(None, &["--basis", "fourier"], &["--basis", "fourier"]);
    refuse(None, &["--order", "many"], &["--order"]);
    // No such file.
    let o = run(&[
        "learn",
        "--demo",
        dir.path("missing.csv").to_str().unwrap(),
        "--grid",
        GRID,
        "--arena",
        ARENA,
    ]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("missing.csv"), "{}", stderr(&o));
}

/// East along row 1, one up, back west along row 2 — right beside the first leg, so the
/// robot could step across and skip the bend — then north.
fn beside_route() -> Vec<Cell> {
    vec![
        Cell::new(1, 1),
        Cell::new(2, 1),
        Cell::new(3, 1),
        Cell::new(4, 1),
        Cell::new(4, 2),
        Cell::new(3, 2),
        Cell::new(2, 2),
        Cell::new(2, 3),
        Cell::new(2, 4),
    ]
}

#[test]
fn a_route_no_position_reward_can_reproduce_exits_3_with_the_model_marked() {
    let dir = TempDir::new("beside");
    let demo = dir.path("demo.csv");
    write_demo(&demo, &beside_route(), 2);
    let o = learn(&dir, &demo, &["--reward", "position"]);
    assert_eq!(code(&o), 3, "{}", stderr(&o));
    assert_eq!(json(&o)["reproduced"], false);
    let e = stderr(&o);
    assert!(
        e.contains("beside") && e.contains("--reward directional"),
        "{e}"
    );
    let m = Model::load(&dir.path("model.json")).unwrap();
    assert!(!m.learned.reproduced);

    // By default the reward also depends on the direction of travel, and then it can (the
    // lowest order that does is enough here: off-route behaviour is pinned elsewhere).
    let o = learn(&dir, &demo, &["--extra-orders", "0"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let j = json(&o);
    assert_eq!(j["reward"], "directional");
    assert_eq!(j["reproduced"], true);
    let o = run(&["plan", "--model", dir.path("model.json").to_str().unwrap()]);
    assert_eq!(code(&o), 0);
    let want: Vec<(u32, u32)> = beside_route().iter().map(|c| (c.col, c.row)).collect();
    assert_eq!(cells(&json(&o)["path"]), want);
}

#[test]
fn a_fixed_order_too_low_is_not_reproduced() {
    let dir = TempDir::new("order1");
    let demo = dir.path("demo.csv");
    write_demo(&demo, &l_route(), 9);
    // Order 1 is a constant reward: it cannot prefer one way over another.
    let o = learn(&dir, &demo, &["--order", "1"]);
    assert_eq!(code(&o), 3, "{}", stderr(&o));
    assert_eq!(json(&o)["reproduced"], false);
    assert!(
        !Model::load(&dir.path("model.json"))
            .unwrap()
            .learned
            .reproduced
    );
}

#[test]
fn plan_follows_the_route_detours_round_blocks_and_reports_unreachable() {
    let dir = TempDir::new("plan");
    let model = learned_model(&dir);
    let m = model.to_str().unwrap();
    let route: Vec<(u32, u32)> = l_route().iter().map(|c| (c.col, c.row)).collect();

    let o = run(&["plan", "--model", m]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let j = json(&o);
    assert_eq!(j["reached_goal"], true);
    assert!(j["plan_ms"].as_f64().unwrap() >= 0.0);
    assert_eq!(cells(&j["path"]), route);

    // Block a taught cell: the path goes round it and rejoins.
    let o = run(&["plan", "--model", m, "--block", "4,1"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let path = cells(&json(&o)["path"]);
    assert!(!path.contains(&(4, 1)));
    assert_eq!(path.first(), Some(&(1, 1)));
    assert_eq!(path.last(), Some(&(6, 6)));
    for w in path.windows(2) {
        assert_eq!(
            w[0].0.abs_diff(w[1].0) + w[0].1.abs_diff(w[1].1),
            1,
            "{path:?}"
        );
    }
    // Most of the taught route is kept: at most 3 cells more than the best way round (which
    // loses only the blocked cell) — the bar of the learner's own behaviour tests.
    let kept = route.iter().filter(|c| path.contains(c)).count();
    assert!(
        kept + 3 >= route.len() - 1,
        "kept {kept} of {}: {path:?}",
        route.len()
    );

    // Another start joins the route.
    let o = run(&["plan", "--model", m, "--start", "0,7"]);
    assert_eq!(code(&o), 0);
    let path = cells(&json(&o)["path"]);
    assert_eq!(path.first(), Some(&(0, 7)));
    assert_eq!(path.last(), Some(&(6, 6)));

    // The destination walled in: exit 4 with a message, and the JSON still printed.
    let o = run(&[
        "plan", "--model", m, "--block", "5,6", "--block", "7,6", "--block", "6,5", "--block",
        "6,7",
    ]);
    assert_eq!(code(&o), 4, "{}", stderr(&o));
    assert_eq!(json(&o)["reached_goal"], false);
    assert!(stderr(&o).contains("cannot be reached"), "{}", stderr(&o));

    // A start that is blocked or outside the grid, a bad cell: exit 2.
    for (args, want) in [
        (vec!["--start", "3,1", "--block", "3,1"], "blocked"),
        (vec!["--start", "9,0"], "outside"),
        (vec!["--block", "8,8"], "outside"),
        (vec!["--start", "a,b"], "--start"),
    ] {
        let mut a = vec!["plan", "--model", m];
        a.extend(args.iter());
        let o = run(&a);
        assert_eq!(code(&o), 2, "{a:?}");
        assert!(stderr(&o).contains(want), "{a:?}: {}", stderr(&o));
    }
}

#[test]
fn a_truncated_or_corrupt_model_is_refused() {
    let dir = TempDir::new("corrupt");
    let model = learned_model(&dir);
    let text = std::fs::read_to_string(&model).unwrap();
    let bad = dir.path("bad.json");
    let b = bad.to_str().unwrap();

    std::fs::write(&bad, &text[..text.len() / 2]).unwrap();
    let o = run(&["plan", "--model", b]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("truncated"), "{}", stderr(&o));
    assert!(o.stdout.is_empty());

    // One coefficient changed: the checksum catches it.
    let i = text.find("\"coefficients\"").unwrap() + 16;
    let mut changed = text.clone().into_bytes();
    let j = i + changed[i..]
        .iter()
        .position(|c| c.is_ascii_digit())
        .unwrap();
    changed[j] = if changed[j] == b'7' { b'8' } else { b'7' };
    std::fs::write(&bad, &changed).unwrap();
    let o = run(&["plan", "--model", b]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("checksum"), "{}", stderr(&o));

    // Not a model at all, and a missing file.
    std::fs::write(&bad, "{\"hello\": 1}").unwrap();
    let o = run(&[
        "plot",
        "--model",
        b,
        "--out",
        dir.path("p").to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 2);
    assert!(
        stderr(&o).contains("not an apprentice model"),
        "{}",
        stderr(&o)
    );
    let o = run(&["plan", "--model", dir.path("none.json").to_str().unwrap()]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("none.json"));
}

/// Every tag opened is closed, in order: the file is well-formed XML as far as an SVG
/// viewer cares (no comments, CDATA or processing instructions are written).
fn assert_well_formed(svg: &str) {
    assert!(svg.trim_start().starts_with("<svg") || svg.starts_with("<?xml"));
    let mut stack: Vec<String> = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find('<') {
        let end = rest[i..].find('>').expect("unclosed tag") + i;
        let tag = &rest[i + 1..end];
        rest = &rest[end + 1..];
        if tag.starts_with('?') || tag.starts_with('!') {
            continue;
        }
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(
                stack.pop().as_deref(),
                Some(name.trim()),
                "mismatched </{name}>"
            );
        } else if !tag.ends_with('/') {
            let name = tag.split_whitespace().next().unwrap().to_string();
            stack.push(name);
        }
    }
    assert!(stack.is_empty(), "unclosed: {stack:?}");
}

#[test]
fn plot_writes_the_three_figures() {
    let dir = TempDir::new("plot");
    let model = learned_model(&dir);
    let out = dir.path("figures");
    let o = run(&[
        "plot",
        "--model",
        model.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--block",
        "4,1",
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(json(&o)["written"].as_array().unwrap().len(), 3);
    for name in ["reward.svg", "policy.svg", "routes.svg"] {
        let svg = std::fs::read_to_string(out.join(name)).unwrap();
        assert_well_formed(&svg);
        assert!(svg.len() > 1000, "{name} is nearly empty");
    }
    let routes = std::fs::read_to_string(out.join("routes.svg")).unwrap();
    assert!(routes.contains("taught") && routes.contains("detour"));
    // A bad cell is refused before anything is drawn.
    let o = run(&[
        "plot",
        "--model",
        model.to_str().unwrap(),
        "--out",
        dir.path("other").to_str().unwrap(),
        "--start",
        "99,1",
    ]);
    assert_eq!(code(&o), 2);
}

#[test]
fn bench_prints_the_table_and_writes_the_figure() {
    let dir = TempDir::new("bench");
    let out = dir.path("fig5");
    let o = run(&[
        "bench",
        "--sizes",
        "5,6",
        "--repeats",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let table = String::from_utf8_lossy(&o.stdout);
    // A header and one row per size, method and basis.
    let rows: Vec<&str> = table.lines().filter(|l| !l.trim().is_empty()).collect();
    assert!(rows.len() > 2 * 2 * 2, "{table}");
    for w in [
        "paper",
        "exact",
        "legendre",
        "indicator",
        "25",
        "36",
        "converged",
    ] {
        assert!(table.contains(w), "`{w}` not in:\n{table}");
    }
    // The progress bar went to stderr.
    assert!(stderr(&o).contains("8/8"), "{}", stderr(&o));
    assert_well_formed(&std::fs::read_to_string(out.join("fig5.svg")).unwrap());
    let rows: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fig5.json")).unwrap()).unwrap();
    assert_eq!(rows.as_array().unwrap().len(), 8);
    // The exact method finds its reward on these small grids: every row says so.
    for r in rows.as_array().unwrap() {
        if r["method"] == "exact" {
            assert_eq!(
                (&r["converged"], &r["runs"]),
                (&Value::from(1), &Value::from(1))
            );
        }
    }

    let o = run(&["bench", "--sizes", "5,x"]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("--sizes"));
    // A zero budget is refused before anything runs, naming its own flag.
    for flag in ["--max-iterations", "--order-iterations"] {
        let o = run(&["bench", "--quick", flag, "0"]);
        assert_eq!(code(&o), 2, "{flag}: {}", stderr(&o));
        assert!(stderr(&o).contains(flag), "{flag}: {}", stderr(&o));
        assert!(o.stdout.is_empty(), "{flag}: a table was printed");
    }
}
