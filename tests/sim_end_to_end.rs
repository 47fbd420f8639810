//! `apprentice sim` end to end: the built binary, in fast simulated time — the real daemon over
//! pseudo-terminals against hw-mocks, taught by the scripted person, three drives.
//!
//! Two runs with the same seed are made at the same time (in separate output directories and
//! iceoryx2 domains) and shared by the tests: one for the contract and the files, both for
//! determinism.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use serde_json::Value;

struct Outcome {
    dir: PathBuf,
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

impl Outcome {
    fn json(&self) -> Value {
        serde_json::from_str(self.stdout.trim()).unwrap_or_else(|e| {
            panic!(
                "stdout is not one JSON object ({e}):\n{}\nstderr:\n{}",
                self.stdout, self.stderr
            )
        })
    }
}

/// Where this test process's runs write: `apprentice-sim-test-<pid>-<tag>` in the temporary
/// directory.
const OUT_PREFIX: &str = "apprentice-sim-test-";

/// Removes the output directories of test processes that have ended. The runs are shared
/// through a static, which is never dropped, so each process's directories outlive it; the
/// next process clears them (those of live processes — tests running beside this one — stay).
fn remove_stale_out_dirs() {
    let Ok(entries) = std::fs::read_dir(std::env::temp_dir()) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name
            .to_str()
            .and_then(|n| n.strip_prefix(OUT_PREFIX))
            .and_then(|rest| rest.split('-').next())
            .and_then(|pid| pid.parse::<u32>().ok())
        else {
            continue;
        };
        if pid != std::process::id() && !Path::new("/proc").join(pid.to_string()).exists() {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
}

fn out_dir(tag: &str) -> PathBuf {
    remove_stale_out_dirs();
    let d = std::env::temp_dir().join(format!("{OUT_PREFIX}{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn spawn(tag: &str, seed: u64) -> (PathBuf, std::process::Child) {
    let dir = out_dir(tag);
    let child = Command::new(env!("CARGO_BIN_EXE_apprentice"))
        .args(["sim", "--seed", &seed.to_string(), "--out"])
        .arg(&dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start apprentice sim");
    (dir, child)
}

fn finish((dir, child): (PathBuf, std::process::Child)) -> Outcome {
    let out = child.wait_with_output().expect("apprentice sim runs");
    Outcome {
        dir,
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// Two runs of seed 7, side by side.
fn runs() -> &'static (Outcome, Outcome) {
    static RUNS: OnceLock<(Outcome, Outcome)> = OnceLock::new();
    RUNS.get_or_init(|| {
        let a = spawn("a", 7);
        let b = spawn("b", 7);
        (finish(a), finish(b))
    })
}

fn cells(v: &Value) -> Vec<(u64, u64)> {
    v.as_array()
        .unwrap_or_else(|| panic!("not a cell list: {v}"))
        .iter()
        .map(|c| (c[0].as_u64().unwrap(), c[1].as_u64().unwrap()))
        .collect()
}

fn run<'a>(summary: &'a Value, name: &str) -> &'a Value {
    summary["runs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["name"] == name)
        .unwrap_or_else(|| panic!("no run '{name}' in {summary}"))
}

fn adjacent(path: &[(u64, u64)]) -> bool {
    path.windows(2)
        .all(|w| w[0].0.abs_diff(w[1].0) + w[0].1.abs_diff(w[1].1) == 1)
}

#[test]
fn the_full_sim_teaches_learns_and_drives_all_three_runs_to_the_goal() {
    let (a, _) = runs();
    assert_eq!(a.code, Some(0), "exit status\nstderr:\n{}", a.stderr);
    let s = a.json();

    // Taught: the default S route, as the daemon recorded and cleaned it.
    let taught = cells(&s["taught_cells"]);
    assert_eq!(taught.first(), Some(&(1, 1)));
    assert_eq!(taught.last(), Some(&(8, 8)));
    assert_eq!(taught.len(), 15, "{taught:?}");
    assert!(adjacent(&taught), "{taught:?}");

    // The learn summary.
    let l = &s["learned"];
    assert_eq!(l["reproduced"], true);
    assert_eq!(l["basis"], "legendre");
    assert!(l["order"].as_u64().is_some_and(|o| o >= 1));
    assert!(!l["coefficients"].as_array().unwrap().is_empty());
    assert!(l["iterations"].as_u64().unwrap() >= 1);
    assert!(l["total_ms"].as_f64().unwrap() > 0.0);
    assert!(l["lp_ms"].as_f64().unwrap() > 0.0);
    assert_eq!(cells(&l["demo_cells"]), taught);
    // All of it: what `apprentice learn` prints for the same demonstration.
    for key in [
        "method",
        "reward",
        "gamma",
        "lp_solves",
        "shaping_fits",
        "orders_tried",
        "lowest_order",
        "margin",
        "shaped",
        "converged",
        "position_only",
        "quality",
        "cleaning",
        "model",
    ] {
        assert!(
            l.get(key).is_some(),
            "the learn summary has no `{key}`: {l}"
        );
    }
    assert!(l["cleaning"]["samples"].as_u64().unwrap() > 100, "{l}");
    assert!(
        l["model"].as_str().unwrap().ends_with("model.json"),
        "{}",
        l["model"]
    );

    let runs = s["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 3);
    for r in runs {
        assert_eq!(r["reached_goal"], true, "{r}");
        let c = cells(&r["cells"]);
        assert_eq!(c.last(), Some(&(8, 8)), "{r}");
        assert!(adjacent(&c), "a driven path jumps: {r}");
        assert_eq!(
            c.first(),
            Some(&(
                r["start"][0].as_u64().unwrap(),
                r["start"][1].as_u64().unwrap()
            ))
        );
        let t = r["time_s"].as_f64().unwrap();
        assert!(t > 5.0 && t < 300.0, "time_s {t}");
        for key in [
            "name",
            "start",
            "blocked",
            "replans",
            "cells",
            "reached_goal",
            "time_s",
        ] {
            assert!(r.get(key).is_some(), "run lacks {key}: {r}");
        }
    }

    // Taught route: driven as taught, no re-plan.
    let r = run(&s, "taught");
    assert_eq!(cells(&r["cells"]), taught);
    assert_eq!(r["replans"], 0);

    // Blocked corner: a taught corner, bumped, re-planned, never entered.
    let r = run(&s, "blocked corner");
    let blocked = cells(&r["blocked"]);
    assert_eq!(blocked.len(), 1);
    let corner = blocked[0];
    let i = taught
        .iter()
        .position(|c| *c == corner)
        .expect("the blocked cell is taught");
    assert!(i > 0 && i + 1 < taught.len());
    let (p, q) = (taught[i - 1], taught[i + 1]);
    assert!(
        p.0 != q.0 && p.1 != q.1,
        "{corner:?} is not a corner of {taught:?}"
    );
    assert!(r["replans"].as_u64().unwrap() >= 1, "{r}");
    assert!(r["bumps"].as_u64().unwrap() >= 1, "{r}");
    let driven = cells(&r["cells"]);
    assert!(
        !driven.contains(&corner),
        "drove into the blocked cell: {driven:?}"
    );
    assert_ne!(driven, taught);

    // Other start: off the route, joins it and follows it to the goal.
    let r = run(&s, "other start");
    let start = cells(&Value::Array(vec![r["start"].clone()]))[0];
    assert!(!taught.contains(&start), "the other start is on the route");
    let joined = cells(&Value::Array(vec![r["joined_route_at"].clone()]))[0];
    let driven = cells(&r["cells"]);
    let k = driven.iter().position(|c| *c == joined).unwrap();
    let j = taught.iter().position(|c| *c == joined).unwrap();
    assert!(j + 1 < taught.len(), "joined only at the goal");
    assert_eq!(
        driven[k..],
        taught[j..],
        "after joining it follows the taught route"
    );
    assert!(driven[..k].iter().all(|c| !taught.contains(c)));

    // Files.
    let f = &s["files"];
    for key in ["demonstration", "model", "summary"] {
        let name = f[key]
            .as_str()
            .unwrap_or_else(|| panic!("files.{key}: {f}"));
        assert!(a.dir.join(name).is_file(), "{name}");
    }
    let on_disk: Value =
        serde_json::from_str(&std::fs::read_to_string(a.dir.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(on_disk["runs"], s["runs"]);
    assert_eq!(on_disk["taught_cells"], s["taught_cells"]);

    // Redirected stderr carries no terminal colour codes (the WARN of the bumped corner is
    // logged there).
    assert!(
        !a.stderr.contains('\u{1b}'),
        "escape codes in redirected stderr:\n{}",
        a.stderr
    );
    // How to watch the sim's daemon, on stderr.
    assert!(
        a.stderr.contains("apprentice diag --prefix ap_sim_") && a.stderr.contains("--ipc-root "),
        "no diag address on stderr:\n{}",
        a.stderr
    );
    // The sim's own iceoryx2 domain leaves nothing in shared memory once it has ended.
    let prefix = a
        .stderr
        .split("--prefix ")
        .nth(1)
        .and_then(|rest| rest.split_whitespace().next())
        .expect("the prefix of the sim's domain");
    if let Ok(entries) = std::fs::read_dir("/dev/shm") {
        let left: Vec<String> = entries
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|name| name.starts_with(prefix))
            .collect();
        assert!(left.is_empty(), "left in /dev/shm: {left:?}");
    }
    // Progress on stderr, a line per phase.
    for phase in ["[1/4]", "[2/4]", "[3/4]", "[4/4]"] {
        assert!(
            a.stderr.contains(phase),
            "no progress line {phase}:\n{}",
            a.stderr
        );
    }
}

#[test]
fn the_written_files_parse() {
    let (a, _) = runs();
    assert_eq!(a.code, Some(0), "stderr:\n{}", a.stderr);
    let s = a.json();
    let dir = &a.dir;

    // The model loads and plans the taught route.
    let model = apprentice::learn::model::Model::load(&dir.join("model.json")).unwrap();
    let taught = cells(&s["taught_cells"]);
    let demo: Vec<(u64, u64)> = model
        .demo_cells
        .iter()
        .map(|c| (u64::from(c.col), u64::from(c.row)))
        .collect();
    assert_eq!(demo, taught);
    let plan = model.plan(None, &[]).unwrap();
    assert!(plan.reached_goal);

    // The demonstration: a header with t, x, y and rows inside the 5 m room.
    let text = std::fs::read_to_string(dir.join("demonstration.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for col in ["t", "x", "y"] {
        assert!(header.contains(&col), "header {header:?}");
    }
    let xi = header.iter().position(|h| *h == "x").unwrap();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
        .collect();
    assert!(rows.len() > 100, "{} rows", rows.len());
    assert!(rows.iter().all(|r| (0.0..=5.0).contains(&r[xi])));

    // SVGs: at least the reward surface, the policy and the three route figures, well-formed.
    let plots: Vec<&str> = s["files"]["plots"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_str().unwrap())
        .collect();
    for want in [
        "reward.svg",
        "policy.svg",
        "route-taught.svg",
        "route-detour.svg",
        "route-other-start.svg",
    ] {
        assert!(plots.contains(&want), "{plots:?}");
    }
    for p in &plots {
        let svg = std::fs::read_to_string(dir.join(p)).unwrap();
        assert!(svg.contains("<svg"), "{p}");
        if let Err(e) = well_formed(&svg) {
            panic!("{p} is not well-formed XML: {e}");
        }
    }

    // Captures of both ports decode with zero errors.
    let captures: Vec<&str> = s["files"]["captures"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_str().unwrap())
        .collect();
    assert_eq!(captures, ["kobuki.apcap", "stargazer.apcap"]);
    for (device, file) in [("kobuki", "kobuki.apcap"), ("stargazer", "stargazer.apcap")] {
        let summary = decode(device, &dir.join(file));
        assert_eq!(summary["summary"], true);
        assert!(summary["rx"]["frames"].as_u64().unwrap() > 100, "{summary}");
        assert!(summary["tx"]["frames"].as_u64().unwrap() >= 1, "{summary}");
        for (k, v) in summary.as_object().unwrap() {
            let counters = [
                "bad_checksum",
                "bad_subpayloads",
                "malformed",
                "skipped_bytes",
                "truncated",
                "interrupted",
                "non_printable",
                "overlong",
                "unparseable",
            ];
            if counters.contains(&k.as_str()) {
                assert_eq!(v, 0, "{device}: {k} = {v}: {summary}");
            }
        }
    }
}

#[test]
fn the_same_seed_gives_the_same_cells() {
    let (a, b) = runs();
    assert_eq!(a.code, Some(0), "stderr:\n{}", a.stderr);
    assert_eq!(b.code, Some(0), "stderr:\n{}", b.stderr);
    let (sa, sb) = (a.json(), b.json());
    assert_eq!(sa["taught_cells"], sb["taught_cells"]);
    for name in ["taught", "blocked corner", "other start"] {
        let (ra, rb) = (run(&sa, name), run(&sb, name));
        assert_eq!(ra["cells"], rb["cells"], "run '{name}'");
        assert_eq!(ra["start"], rb["start"]);
        assert_eq!(ra["blocked"], rb["blocked"]);
        assert_eq!(ra["reached_goal"], rb["reached_goal"]);
    }
}

/// The last line of `apprentice decode DEVICE FILE`: the summary object.
fn decode(device: &str, file: &Path) -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_apprentice"))
        .args(["decode", device])
        .arg(file)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "decode {device}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let last = text.lines().last().expect("decode printed nothing");
    serde_json::from_str(last).unwrap()
}

/// Tags balanced and properly nested, attribute values quoted, no stray `<` or `&` in text: the
/// well-formedness a browser's XML parser (SVG files are parsed as XML) insists on.
fn well_formed(doc: &str) -> Result<(), String> {
    let mut stack: Vec<&str> = Vec::new();
    let mut rest = doc;
    let mut roots = 0;
    while let Some(lt) = rest.find('<') {
        check_text(&rest[..lt])?;
        rest = &rest[lt..];
        if let Some(r) = rest.strip_prefix("<!--") {
            let end = r.find("-->").ok_or("unterminated comment")?;
            rest = &r[end + 3..];
            continue;
        }
        if let Some(r) = rest.strip_prefix("<?") {
            let end = r.find("?>").ok_or("unterminated processing instruction")?;
            rest = &r[end + 2..];
            continue;
        }
        if let Some(r) = rest.strip_prefix("<!") {
            let end = r.find('>').ok_or("unterminated declaration")?;
            rest = &r[end + 1..];
            continue;
        }
        // Find the end of the tag, skipping quoted attribute values.
        let mut quote = None;
        let mut end = None;
        for (i, ch) in rest.char_indices().skip(1) {
            match (quote, ch) {
                (None, '"' | '\'') => quote = Some(ch),
                (Some(q), c) if c == q => quote = None,
                (None, '>') => {
                    end = Some(i);
                    break;
                }
                (None, '<') => return Err(format!("'<' inside a tag near {:?}", &rest[..i])),
                _ => {}
            }
        }
        let end = end.ok_or("unterminated tag")?;
        let tag = &rest[1..end];
        rest = &rest[end + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            let name = name.trim();
            match stack.pop() {
                Some(open) if open == name => {}
                other => return Err(format!("</{name}> closes {other:?}")),
            }
            continue;
        }
        let self_closing = tag.ends_with('/');
        let body = tag.trim_end_matches('/');
        let name = body.split_whitespace().next().ok_or("empty tag")?;
        check_attributes(&body[name.len()..]).map_err(|e| format!("<{name}>: {e}"))?;
        if stack.is_empty() {
            roots += 1;
        }
        if !self_closing {
            stack.push(name);
        }
    }
    check_text(rest)?;
    if !stack.is_empty() {
        return Err(format!("unclosed {stack:?}"));
    }
    if roots != 1 {
        return Err(format!("{roots} root elements"));
    }
    Ok(())
}

fn check_text(text: &str) -> Result<(), String> {
    for (i, _) in text.match_indices('&') {
        let entity = &text[i..];
        let end = entity
            .find(';')
            .ok_or_else(|| format!("bare '&' in {text:?}"))?;
        let name = &entity[1..end];
        let ok = ["amp", "lt", "gt", "quot", "apos"].contains(&name)
            || name.starts_with('#') && name.len() > 1;
        if !ok {
            return Err(format!("unknown entity &{name};"));
        }
    }
    Ok(())
}

fn check_attributes(mut s: &str) -> Result<(), String> {
    loop {
        s = s.trim_start();
        if s.is_empty() {
            return Ok(());
        }
        let eq = s
            .find('=')
            .ok_or_else(|| format!("attribute without value: {s:?}"))?;
        let name = s[..eq].trim();
        if name.is_empty() || name.contains(char::is_whitespace) {
            return Err(format!("bad attribute name {name:?}"));
        }
        let v = s[eq + 1..].trim_start();
        let q = v.chars().next().ok_or("missing value")?;
        if q != '"' && q != '\'' {
            return Err(format!("unquoted value of {name}"));
        }
        let close = v[1..].find(q).ok_or("unterminated value")?;
        check_text(&v[1..1 + close])?;
        s = &v[close + 2..];
    }
}

#[test]
fn the_well_formedness_check_can_fail() {
    assert!(well_formed("<svg a=\"1\"><g><line/></g></svg>").is_ok());
    assert!(well_formed("<svg><g></svg>").is_err());
    assert!(well_formed("<svg a=1></svg>").is_err());
    assert!(well_formed("<svg>a & b</svg>").is_err());
    assert!(well_formed("<svg></svg><svg></svg>").is_err());
    assert!(well_formed("<svg><text>x</text>").is_err());
}

#[test]
fn an_unusable_output_directory_is_refused_naming_it() {
    let file = std::env::temp_dir().join(format!("{OUT_PREFIX}{}-file", std::process::id()));
    std::fs::write(&file, "not a directory").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_apprentice"))
        .args(["sim", "--out"])
        .arg(&file)
        .output()
        .unwrap();
    let _ = std::fs::remove_file(&file);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&*file.to_string_lossy()) && err.contains("--out"),
        "{err}"
    );
    assert!(out.stdout.is_empty());
}
