//! The model file: round trip, atomic writes, and refusal of corrupt, truncated and
//! incompatible files.

use apprentice_learn::grid::{Arena, Grid};
use apprentice_learn::learn::{LearnOptions, learn};
use apprentice_learn::model::{Model, ModelError};
use apprentice_learn::rng::SplitMix64;
use apprentice_learn::route::Route;
use apprentice_learn::synth;
use proptest::prelude::*;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

/// A fresh temporary directory, removed with everything in it when dropped (also when the
/// test fails).
struct TmpDir(PathBuf);

impl std::ops::Deref for TmpDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for TmpDir {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for TmpDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn tmp_dir(name: &str) -> TmpDir {
    let d = std::env::temp_dir().join(format!("apprentice-model-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    TmpDir(d)
}

fn model(seed: u64) -> Model {
    let mut rng = SplitMix64::new(seed);
    let g = Grid::new(
        4 + rng.below(4) as u32,
        4 + rng.below(4) as u32,
        Arena {
            xmin: -1.5,
            ymin: 0.25,
            xmax: 2.5,
            ymax: 3.0,
        },
    )
    .unwrap();
    let route = Route::new(
        &g,
        synth::random_route(&g, 3 + rng.below(10) as usize, &mut rng),
    )
    .unwrap();
    learn(&g, &route, &LearnOptions::default(), &mut |_| {
        ControlFlow::Continue(())
    })
    .unwrap()
    .model
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, .. ProptestConfig::default() })]

    #[test]
    fn a_model_round_trips_through_its_file(seed in any::<u64>()) {
        let m = model(seed);
        let dir = tmp_dir(&format!("rt{seed}"));
        let path = dir.join("route.json");
        m.save(&path).unwrap();
        let back = Model::load(&path).unwrap();
        prop_assert_eq!(&back, &m);
        // Same plan from the same file.
        let a = m.plan(None, &[]).unwrap();
        let b = back.plan(None, &[]).unwrap();
        prop_assert_eq!(a, b);
        // Nothing but the file is left behind.
        let names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
        prop_assert_eq!(names.len(), 1);
    }

    #[test]
    fn every_truncation_is_refused(cut in 0.0f64..1.0) {
        let m = model(7);
        let text = m.to_json();
        let at = ((text.len() - 2) as f64 * cut) as usize;
        let r = Model::from_json(&text[..at]);
        prop_assert!(r.is_err(), "a file cut at {at} of {} bytes was accepted", text.len());
    }
}

/// Every value position of a JSON tree, as a path of keys and indices.
fn value_paths(
    v: &serde_json::Value,
    at: &mut Vec<serde_json::Value>,
    out: &mut Vec<Vec<serde_json::Value>>,
) {
    out.push(at.clone());
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                at.push(k.as_str().into());
                value_paths(x, at, out);
                at.pop();
            }
        }
        serde_json::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                at.push(i.into());
                value_paths(x, at, out);
                at.pop();
            }
        }
        _ => {}
    }
}

fn value_at<'a>(
    v: &'a mut serde_json::Value,
    path: &[serde_json::Value],
) -> &'a mut serde_json::Value {
    path.iter().fold(v, |v, step| match step {
        serde_json::Value::String(k) => &mut v[k.as_str()],
        serde_json::Value::Number(i) => &mut v[i.as_u64().unwrap() as usize],
        _ => unreachable!(),
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, .. ProptestConfig::default() })]

    /// Any one value of a good file replaced by another JSON value — with the checksum made
    /// to match, so that the reader's type checks and the model's consistency checks are what
    /// decide — is refused with a message or loads into a model that plans; never a panic.
    #[test]
    fn a_file_with_any_value_replaced_is_refused_or_plans(pick in any::<u64>(), with in 0usize..14) {
        let m = model(11);
        let mut v: serde_json::Value = serde_json::from_str(&m.to_json()).unwrap();
        let mut paths = Vec::new();
        value_paths(&v, &mut Vec::new(), &mut paths);
        // Not the whole file (index 0), not the checksum itself.
        paths.retain(|p| !p.is_empty() && p[0] != "crc32");
        let path = &paths[(pick % paths.len() as u64) as usize];
        let replacement = [
            serde_json::json!(null),
            serde_json::json!(true),
            serde_json::json!(0),
            serde_json::json!(-1),
            serde_json::json!(1),
            serde_json::json!(4_294_967_296u64),
            serde_json::json!(1e308),
            serde_json::json!(-0.5),
            serde_json::json!("x"),
            serde_json::json!("legendre"),
            serde_json::json!([]),
            serde_json::json!([0, 0]),
            serde_json::json!({}),
            serde_json::json!(2),
        ][with]
            .clone();
        *value_at(&mut v, path) = replacement;
        let mut text = serde_json::to_string_pretty(&v).unwrap();
        if let Err(ModelError::Checksum { computed, .. }) = Model::from_json(&text) {
            v["crc32"] = computed.into();
            text = serde_json::to_string_pretty(&v).unwrap();
        }
        match Model::from_json(&text) {
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(!msg.is_empty() && !msg.contains("Some(") && !msg.contains("None"), "{msg}");
            }
            Ok(back) => {
                // It loaded: it must be usable (a plan or a plan error, not a panic).
                let _ = back.plan(None, &[]);
            }
        }
    }
}

#[test]
fn a_changed_digit_fails_the_checksum() {
    let m = model(3);
    let text = m.to_json();
    // Change one digit of the first coefficient.
    let i = text.find("\"coefficients\"").unwrap();
    let j = i + text[i..].find(|c: char| c.is_ascii_digit()).unwrap();
    let mut bytes = text.into_bytes();
    bytes[j] = if bytes[j] == b'7' { b'3' } else { b'7' };
    let e = Model::from_json(std::str::from_utf8(&bytes).unwrap()).unwrap_err();
    assert!(matches!(e, ModelError::Checksum { .. }), "{e}");
    assert!(e.to_string().contains("checksum mismatch"));
}

#[test]
fn incompatible_and_foreign_files_are_refused_with_a_message() {
    let m = model(4);
    let text = m.to_json();
    let newer = text.replacen("\"version\": 1", "\"version\": 2", 1);
    let e = Model::from_json(&newer).unwrap_err();
    assert!(matches!(e, ModelError::Version { found: 2, .. }), "{e}");
    assert!(e.to_string().contains("newer"));
    let foreign = text.replacen("apprentice-model", "something-else", 1);
    assert!(matches!(
        Model::from_json(&foreign),
        Err(ModelError::Format { .. })
    ));
    let e = Model::from_json("{\"format\":\"apprentice-model\",\"version\":1}").unwrap_err();
    assert!(e.to_string().contains("missing field"), "{e}");
    let e = Model::from_json("not json").unwrap_err();
    assert!(matches!(e, ModelError::Json { .. }));
    assert!(e.to_string().contains("line 1"));
}

#[test]
fn an_inconsistent_model_is_refused_even_with_a_good_checksum() {
    let mut m = model(5);
    m.coefficients.push(0.5);
    // `to_json` writes any model with its checksum; reading checks the fields.
    let e = Model::from_json(&m.to_json()).unwrap_err();
    assert!(matches!(e, ModelError::Invalid { .. }));
    assert!(e.to_string().contains("coefficients"), "{e}");
    let dir = tmp_dir("inconsistent");
    assert!(
        m.save(&dir.join("m.json")).is_err(),
        "an invalid model must not be written"
    );
    assert!(std::fs::read_dir(&dir).unwrap().next().is_none());
    let mut m = model(5);
    m.gamma = 1.5;
    assert!(
        Model::from_json(&m.to_json())
            .unwrap_err()
            .to_string()
            .contains("gamma")
    );
    let mut m = model(5);
    m.demo_cells.push(apprentice_learn::grid::Cell::new(99, 99));
    assert!(
        Model::from_json(&m.to_json())
            .unwrap_err()
            .to_string()
            .contains("demo_cells")
    );
}

#[test]
fn saving_replaces_the_old_file_atomically() {
    let dir = tmp_dir("replace");
    let path = dir.join("m.json");
    model(1).save(&path).unwrap();
    let second = model(2);
    second.save(&path).unwrap();
    assert_eq!(Model::load(&path).unwrap(), second);
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
    let e = Model::load(&dir.join("missing.json")).unwrap_err();
    assert!(e.to_string().contains("missing.json"));
}

/// The model's file with `edit` applied to its JSON (keys sorted, one value a line), and the
/// 1-based line of the first line containing `marker` in it.
fn edited(m: &Model, edit: impl FnOnce(&mut serde_json::Value)) -> String {
    let mut v: serde_json::Value = serde_json::from_str(&m.to_json()).unwrap();
    edit(&mut v);
    serde_json::to_string_pretty(&v).unwrap()
}

fn line_of(text: &str, marker: &str) -> usize {
    text.lines().position(|l| l.contains(marker)).unwrap() + 1
}

fn refused(text: &str) -> String {
    match Model::from_json(text) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn type_errors_name_the_field_and_its_line_and_column() {
    let m = model(11);
    // coefficients[3] = null: the fourth line after `"coefficients": [`.
    let text = edited(&m, |v| v["coefficients"][3] = serde_json::Value::Null);
    let line = line_of(&text, "\"coefficients\"") + 4;
    let e = refused(&text);
    assert!(
        e.contains(&format!("coefficients[3] at line {line} column ")),
        "{e}"
    );
    assert!(e.contains("expected a number, found null"), "{e}");
    // A negative cell coordinate: the cell and the coordinate are named.
    let text = edited(&m, |v| v["demo_cells"][0][0] = (-1).into());
    let e = refused(&text);
    assert!(e.contains("demo_cells[0][0] at line "), "{e}");
    assert!(e.contains("found -1"), "{e}");
    assert!(!e.contains("u32"), "Rust type names leak: {e}");
    let text = edited(&m, |v| v["grid"]["nx"] = (-10).into());
    let e = refused(&text);
    assert!(
        e.contains(&format!(
            "grid.nx at line {} column ",
            line_of(&text, "\"nx\"")
        )),
        "{e}"
    );
    let text = edited(&m, |v| v["learned"]["margin"] = "x".into());
    let e = refused(&text);
    assert!(e.contains("learned.margin at line "), "{e}");
    assert!(
        e.contains("expected a number or null, found the string \"x\""),
        "{e}"
    );
    // A cell of three numbers, a basis of another name, a grid that is not an object.
    let e = refused(&edited(&m, |v| {
        v["destination"] = serde_json::json!([1, 2, 3])
    }));
    assert!(e.contains("destination at line "), "{e}");
    let e = refused(&edited(&m, |v| v["basis"] = "fourier".into()));
    assert!(
        e.contains("basis at line ") && e.contains("\"fourier\""),
        "{e}"
    );
    let e = refused(&edited(&m, |v| v["grid"] = 10.into()));
    assert!(
        e.contains("grid at line ") && e.contains("an object"),
        "{e}"
    );
}

#[test]
fn unknown_fields_are_refused_by_name() {
    let m = model(12);
    for (name, edit) in [
        (
            "extra",
            Box::new(|v: &mut serde_json::Value| v["extra"] = 123.into()) as Box<dyn Fn(&mut _)>,
        ),
        (
            "grid.nz",
            Box::new(|v: &mut serde_json::Value| v["grid"]["nz"] = 3.into()),
        ),
        (
            "arena.zmin",
            Box::new(|v: &mut serde_json::Value| v["arena"]["zmin"] = 0.into()),
        ),
        (
            "learned.foo",
            Box::new(|v: &mut serde_json::Value| v["learned"]["foo"] = true.into()),
        ),
    ] {
        let text = edited(&m, edit);
        let e = Model::from_json(&text).unwrap_err();
        assert!(matches!(e, ModelError::Format { .. }), "{e}");
        let e = e.to_string();
        let key = name.rsplit('.').next().unwrap();
        assert!(
            e.contains(&format!(
                "{name} at line {} column ",
                line_of(&text, &format!("\"{key}\""))
            )),
            "{e}"
        );
        assert!(e.contains("unknown field"), "{e}");
    }
    // A file of this version as written loads (keys in any order).
    let text = edited(&m, |_| {});
    assert_eq!(Model::from_json(&text).unwrap(), m);
    // A newer writer's file with new fields is refused for its version, not its fields.
    let text = edited(&m, |v| {
        v["version"] = 2.into();
        v["extra"] = 1.into();
    });
    assert!(matches!(
        Model::from_json(&text),
        Err(ModelError::Version { found: 2, .. })
    ));
}

#[test]
fn a_key_given_twice_is_refused() {
    let m = model(13);
    let text = m.to_json();
    let twice = text.replacen("\"version\": 1,", "\"version\": 2, \"version\": 1,", 1);
    let e = refused(&twice);
    assert!(e.contains("version at line 3 column "), "{e}");
    assert!(e.contains("appears twice"), "{e}");
    let gamma = text.lines().find(|l| l.contains("\"gamma\"")).unwrap();
    let twice = text.replacen(gamma, &format!("{gamma}\n  \"gamma\": 0.5,"), 1);
    let e = refused(&twice);
    assert!(
        e.contains(&format!(
            "gamma at line {} column ",
            line_of(&text, "\"gamma\"") + 1
        )),
        "{e}"
    );
    let twice = text.replacen("\"nx\":", "\"nx\": 3, \"nx\":", 1);
    assert!(refused(&twice).contains("grid.nx at line "));
}

#[test]
fn version_zero_is_not_called_newer() {
    let text = model(14).to_json();
    let e = Model::from_json(&text.replacen("\"version\": 1", "\"version\": 0", 1)).unwrap_err();
    assert!(matches!(e, ModelError::Version { found: 0, .. }), "{e}");
    let e = e.to_string();
    assert!(!e.contains("newer"), "{e}");
    assert!(e.contains("no apprentice writes version 0"), "{e}");
}

#[test]
fn order_messages_are_plain_and_give_the_usable_range() {
    let mut m = model(15);
    m.order = None;
    let e = refused(&m.to_json());
    assert!(e.contains("order null is not usable"), "{e}");
    let side = m.grid.nx.max(m.grid.ny);
    assert!(e.contains(&format!("from 1 to {side}")), "{e}");
    m.order = Some(0);
    let e = refused(&m.to_json());
    assert!(e.contains("order 0 is not usable"), "{e}");
    for e in [
        &e,
        &refused(&edited(&m, |v| v["order"] = serde_json::Value::Null)),
    ] {
        assert!(!e.contains("None") && !e.contains("Some("), "{e}");
    }
}

#[test]
fn an_indicator_model_with_an_order_is_refused() {
    let g = Grid::unit(4, 4).unwrap();
    let route = Route::new(&g, synth::staircase(&g, 2)).unwrap();
    let opts = LearnOptions {
        basis: apprentice_learn::basis::BasisKind::Indicator,
        ..LearnOptions::default()
    };
    let mut m = learn(&g, &route, &opts, &mut |_| ControlFlow::Continue(()))
        .unwrap()
        .model;
    assert_eq!(Model::from_json(&m.to_json()).unwrap(), m);
    m.order = Some(5);
    let e = refused(&m.to_json());
    assert!(e.contains("an indicator basis has no order"), "{e}");
    m.order = None;
    m.coefficients.pop();
    let e = refused(&m.to_json());
    assert!(e.contains("but an indicator basis"), "{e}");
}

#[test]
fn a_coefficient_too_large_to_plan_on_is_refused() {
    let mut m = model(16);
    m.coefficients[1] = 1e308;
    let e = Model::from_json(&m.to_json()).unwrap_err();
    assert!(matches!(e, ModelError::Invalid { .. }), "{e}");
    let e = e.to_string();
    assert!(e.contains("coefficients[1] is 1e308"), "{e}");
    assert!(e.contains("at most 1e12"), "{e}");
    assert!(m.planner().is_err());
    // At the bound it plans.
    let mut m = model(16);
    m.coefficients[1] = apprentice_learn::model::MAX_COEFFICIENT;
    assert!(Model::from_json(&m.to_json()).unwrap().planner().is_ok());
}

#[test]
fn a_byte_order_mark_is_skipped_and_the_checksum_still_checks() {
    let m = model(17);
    let text = format!("\u{feff}{}", m.to_json());
    assert_eq!(Model::from_json(&text).unwrap(), m);
    let dir = tmp_dir("bom");
    std::fs::write(dir.join("m.json"), &text).unwrap();
    assert_eq!(Model::load(&dir.join("m.json")).unwrap(), m);
    // A changed value behind a mark still fails the checksum.
    let changed = text.replacen("\"gamma\": 0.9", "\"gamma\": 0.8", 1);
    assert_ne!(changed, text);
    assert!(matches!(
        Model::from_json(&changed),
        Err(ModelError::Checksum { .. })
    ));
}

#[test]
fn an_order_above_the_grid_is_recorded_as_the_order_used() {
    // `--order 9` on a 5x5 grid: degrees are capped at 5 per axis, so order 5 is what is used.
    let g = Grid::unit(5, 5).unwrap();
    let route = Route::new(&g, synth::staircase(&g, 2)).unwrap();
    let opts = LearnOptions {
        order: apprentice_learn::learn::OrderChoice::Fixed(9),
        ..LearnOptions::default()
    };
    let l = learn(&g, &route, &opts, &mut |_| ControlFlow::Continue(())).unwrap();
    assert_eq!(l.summary.order, Some(5));
    assert_eq!(l.model.order, Some(5));
    let per_surface = if l.summary.reward == "position" { 1 } else { 5 };
    assert_eq!(l.model.coefficients.len(), 25 * per_surface);
    assert_eq!(Model::from_json(&l.model.to_json()).unwrap(), l.model);
    // A file that says more than the grid's larger side is refused.
    let mut m = l.model;
    m.order = Some(9);
    let e = refused(&m.to_json());
    assert!(
        e.contains("order 9 is not usable") && e.contains("from 1 to 5"),
        "{e}"
    );
}

#[test]
fn quoted_input_in_a_model_message_is_cut_short_and_escaped() {
    let m = model(18);
    let long = format!("\u{1b}[31m{}", "x".repeat(100_000));
    let e = refused(&edited(&m, |v| v["gamma"] = long.clone().into()));
    assert!(e.len() < 300, "{} bytes: {e:.300}", e.len());
    assert!(!e.chars().any(char::is_control), "{e:?}");
    assert!(e.contains("\\u{1b}[31m"), "{e}");
    let e = refused(&edited(&m, |v| v[long.as_str()] = 1.into()));
    assert!(
        e.len() < 600 && !e.chars().any(char::is_control),
        "{e:.600}"
    );
    let e = refused(&edited(&m, |v| v["crc32"] = long.clone().into()));
    assert!(e.contains("checksum mismatch"), "{e:.300}");
    assert!(
        e.len() < 300 && !e.chars().any(char::is_control),
        "{e:.300}"
    );
}
