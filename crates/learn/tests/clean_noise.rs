//! Property: noise within the documented limits never changes the cleaned path.
//!
//! Limits (those of the paper's recordings, see `synth::TrackNoise::realistic`): cells of
//! 0.4–0.6 m; ~1 cm Gaussian jitter (clipped at 3 cm); sideways wander up to 6 cm; single-sample
//! outliers 1–2 m away on ~2 % of the samples; the sensor up to 10 cm ahead of the robot's
//! centre, sweeping round it at every pivot, plus a loop of up to 10 cm radius; gaps of up to 1 s.

use apprentice_learn::clean::{CleanOptions, clean_track};
use apprentice_learn::grid::{Arena, Cell, Grid, Move};
use apprentice_learn::rng::SplitMix64;
use apprentice_learn::synth::{self, TrackNoise};
use proptest::prelude::*;

fn grid(cell: f64, nx: u32, ny: u32) -> Grid {
    Grid::new(
        nx,
        ny,
        Arena {
            xmin: -1.0,
            ymin: 0.5,
            xmax: -1.0 + cell * nx as f64,
            ymax: 0.5 + cell * ny as f64,
        },
    )
    .unwrap()
}

/// A self-avoiding walk that may pass beside itself (U-turns included).
fn walk(g: &Grid, len: usize, rng: &mut SplitMix64) -> Vec<Cell> {
    loop {
        let mut v = vec![Cell::new(
            rng.below(g.nx() as u64) as u32,
            rng.below(g.ny() as u64) as u32,
        )];
        while v.len() < len {
            let here = v[v.len() - 1];
            let options: Vec<Cell> = Move::ALL
                .into_iter()
                .filter_map(|m| g.neighbour(here, m))
                .filter(|c| !v.contains(c))
                .collect();
            if options.is_empty() {
                break;
            }
            v.push(options[rng.below(options.len() as u64) as usize]);
        }
        if v.len() >= 3 {
            return v;
        }
    }
}

fn noise(rng: &mut SplitMix64) -> TrackNoise {
    let base = TrackNoise::realistic();
    TrackNoise {
        speed: 0.2 + 0.25 * rng.unit(),
        jitter: base.jitter * rng.unit() * 1.5,
        wander: base.wander * rng.unit(),
        outlier_rate: base.outlier_rate * 2.0 * rng.unit(),
        sensor_offset: base.sensor_offset * rng.unit(),
        loop_radius: base.loop_radius * rng.unit(),
        ..base
    }
}

/// 1000 random cases per run; `PROPTEST_CASES` asks for more (an explicit `cases` would
/// otherwise override it).
fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1000)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), .. ProptestConfig::default() })]

    #[test]
    fn noise_never_changes_the_cleaned_route(seed in any::<u64>(), induced in any::<bool>()) {
        let mut rng = SplitMix64::new(seed);
        let cell = 0.4 + 0.2 * rng.unit();
        let g = grid(cell, 4 + rng.below(6) as u32, 4 + rng.below(6) as u32);
        let route = if induced {
            synth::random_route(&g, 3 + rng.below(20) as usize, &mut rng)
        } else {
            walk(&g, 3 + rng.below(20) as usize, &mut rng)
        };
        let n = noise(&mut rng);
        let track = synth::track(&g, &route, &n, &mut rng);
        let cleaned = clean_track(&g, &track, &CleanOptions::default());
        prop_assert!(cleaned.is_ok(), "refused: {:?}\nroute {:?}\nnoise {:?}", cleaned.err(), route, n);
        let cleaned = cleaned.unwrap();
        prop_assert_eq!(cleaned.route.cells(), &route[..], "noise {:?}", n);
    }
}

/// The property above is only worth something if the noise is really there: over many
/// tracks, cleaning must have dropped outliers, bridged gaps and cut loops.
#[test]
fn the_generated_noise_exercises_every_cleaning_step() {
    let (mut outliers, mut gaps, mut loops) = (0, 0, 0);
    for seed in 0..200 {
        let mut rng = SplitMix64::new(seed);
        let g = grid(0.4, 8, 8);
        let route = synth::random_route(&g, 20, &mut rng);
        let n = TrackNoise {
            speed: 0.45,
            ..TrackNoise::realistic()
        };
        let track = synth::track(&g, &route, &n, &mut rng);
        let c = clean_track(&g, &track, &CleanOptions::default()).unwrap();
        assert_eq!(c.route.cells(), &route[..]);
        outliers += c.outliers.len();
        gaps += c.gaps_bridged;
        loops += c.loops_removed;
    }
    assert!(
        outliers > 100 && gaps > 5 && loops > 5,
        "outliers {outliers}, gaps {gaps}, loops {loops}"
    );
}

/// A recorded file, read and cleaned as `apprentice learn` does: refusals name its lines.
fn clean_file(g: &Grid, csv: &str) -> Result<apprentice_learn::clean::Cleaned, String> {
    let samples = apprentice_learn::demo::parse_csv(csv, "demo.csv").map_err(|e| e.to_string())?;
    let track: Vec<(f64, f64, f64)> = samples
        .iter()
        .map(|s| (s.t.unwrap_or(0.0), s.x, s.y))
        .collect();
    clean_track(g, &track, &CleanOptions::default())
        .map_err(|e| e.describe(&|i| format!("line {}", samples[i].line)))
}

#[test]
fn a_recording_that_starts_outside_the_arena_or_whose_clock_stalls() {
    // 10x10 cells on 5 m x 5 m, a straight run east along row 1 at 0.4 m/s.
    let g = Grid::new(
        10,
        10,
        Arena {
            xmin: 0.0,
            ymin: 0.0,
            xmax: 5.0,
            ymax: 5.0,
        },
    )
    .unwrap();
    let csv = |shift: usize, t: &dyn Fn(usize) -> f64| {
        let mut s = String::from("t,x,y\n");
        for i in 0..100 {
            let dx = if i + 2 <= shift { 20.0 } else { 0.0 };
            s.push_str(&format!(
                "{:.3},{:.3},0.75\n",
                t(i),
                0.3 + 0.04 * i as f64 + dx
            ));
        }
        s
    };
    let every = |i: usize| i as f64 * 0.1;
    assert!(clean_file(&g, &csv(0, &every)).is_ok());
    // Lines 2–30 shifted 20 m in x: the start is outside, not a jump at line 31.
    let e = clean_file(&g, &csv(30, &every)).unwrap_err();
    assert!(
        e.starts_with("line 2 to line 30: the track leaves the arena"),
        "{e}"
    );
    // Line 60 with line 59's time: kept and counted.
    let c = clean_file(&g, &csv(0, &|i| every(if i == 58 { 57 } else { i }))).unwrap();
    assert_eq!(c.repeated_times, 1);
    // Every t = 0.000: refused, the lines named.
    let e = clean_file(&g, &csv(0, &|_| 0.0)).unwrap_err();
    assert!(
        e.starts_with("line 2 to line 101: ") && e.contains("timestamps do not advance"),
        "{e}"
    );
}
