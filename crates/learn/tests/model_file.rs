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
