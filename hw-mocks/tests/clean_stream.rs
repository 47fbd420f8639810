//! With no fault injected, everything both devices emit decodes with the project's decoders
//! with zero errors (live over the pty and replayed from the captures), and the StarGazer's
//! poses invert, through the reference formula, to the true pose within the noise.

mod common;

use apprentice_protocol::capture::{Decoded, Reader, Replayer};
use apprentice_protocol::stargazer::{Landmark as Seen, Reply};
use common::*;
use hw_mocks::stargazer::{Reading, robot_pose};
use hw_mocks::{
    AngleSign, Mount, Pose, ResultFormat, Scenario, SimReport, Simulation, StarGazerConfig,
    wrap_angle,
};
use std::fs::File;
use std::io::BufReader;
use std::path::Path;

fn reading(l: &Seen) -> Reading {
    Reading {
        id: l.id,
        angle_deg: l.angle_deg.to_f64(),
        x_cm: l.x_cm.to_f64(),
        y_cm: l.y_cm.to_f64(),
        z_cm: l.z_cm.map_or(0.0, |z| z.to_f64()),
    }
}

/// Replays a capture through the daemon's decoders; returns (rx items, tx items).
fn replay(path: &Path, rep: &mut Replayer) -> (u64, u64) {
    let mut reader = Reader::new(BufReader::new(File::open(path).unwrap())).unwrap();
    let (mut rx, mut tx) = (0, 0);
    while let Some(record) = reader.next_record().unwrap() {
        for d in rep.replay(record) {
            match d {
                Decoded::Feedback(_) | Decoded::Reply(_) => rx += 1,
                Decoded::Command(_) | Decoded::Request(_) => tx += 1,
                Decoded::Opened | Decoded::Closed => {}
            }
        }
    }
    (rx, tx)
}

struct Run {
    _dir: TempDir,
    log: HostLog,
    report: SimReport,
    cfg: StarGazerConfig,
}

fn drive(format: ResultFormat, sign: AngleSign, outliers: bool, tag: &str) -> Run {
    let grid = arena();
    let cfg = StarGazerConfig {
        format,
        angle_sign: sign,
        mount: Mount {
            dx: 0.10,
            dy: 0.02,
            yaw: 0.05,
        },
        // A strip without a visible landmark across the path (sunlight through a window).
        dead_zones: vec![(2.0, 0.0, 2.4, 4.0)],
        outlier_rate: if outliers { 0.002 } else { 0.0 },
        switch_outlier_rate: if outliers { 0.25 } else { 0.0 },
        ..landmarks(&grid)
    };
    let dir = temp_dir(tag);
    let sim = Simulation::builder(grid)
        .lockstep(patient())
        .start_pose(Pose::new(1.2, 1.0, 0.3))
        .stargazer(cfg.clone())
        .capture_dir(dir.path())
        .seed(11)
        .paused()
        .start()
        .unwrap();
    let mut op = TestOperator::new();
    let host = attach(&sim, teleop_policy(op.teleop.clone()), None);
    // A wide loop through several landmarks' views and the gaps between them.
    let scenario = Scenario::new()
        .teleop(0.3, 0.0, 6.0)
        .teleop(0.25, 0.35, 9.0)
        .teleop(0.3, -0.1, 5.0)
        .wait(0.5);
    sim.run_scenario(&scenario, &mut op).unwrap();
    let log = host.stop();
    let report = sim.shutdown().unwrap();
    Run {
        _dir: dir,
        log,
        report,
        cfg,
    }
}

fn check_clean(run: &Run) {
    let k = run.log.kobuki_stats;
    assert!(k.frames > 900, "{k:?}");
    assert_eq!(
        (
            k.bad_checksum,
            k.malformed,
            k.skipped_bytes,
            k.unknown_subpayloads,
            k.bad_subpayloads
        ),
        (0, 0, 0, 0, 0),
        "{k:?}"
    );
    // The host may not have read the very last frame before the shutdown.
    assert!(run.report.kobuki.base.frames - k.frames <= 1);
    let s = run.log.stargazer_stats;
    assert_eq!((s.malformed, s.skipped_bytes), (0, 0), "{s:?}");
    let sensor = run.report.stargazer.sensor;
    assert!(sensor.results > 100 && sensor.dead_zones > 0, "{sensor:?}");
    let emitted =
        sensor.results + sensor.dead_zones + sensor.acks + sensor.values + sensor.messages;
    assert!(
        emitted - s.frames <= 1,
        "{emitted} sentences, {} decoded",
        s.frames
    );

    // The captures replay through the daemon's decoders without a single error.
    let mut rep = Replayer::new();
    let dir_k = &run.report.captures[0];
    let dir_s = &run.report.captures[1];
    let (k_rx, k_tx) = replay(dir_k, &mut rep);
    let (s_rx, _) = replay(dir_s, &mut rep);
    assert_eq!(k_rx, run.report.kobuki.base.frames);
    assert_eq!(k_tx, run.report.kobuki.base.base_controls);
    assert_eq!(s_rx, emitted);
    let (krx, ktx) = rep.kobuki_stats();
    let (srx, _) = rep.stargazer_stats();
    for st in [krx, ktx] {
        assert_eq!(
            (
                st.bad_checksum,
                st.malformed,
                st.skipped_bytes,
                st.truncated
            ),
            (0, 0, 0, 0),
            "{st:?}"
        );
    }
    assert_eq!((srx.malformed, srx.skipped_bytes), (0, 0), "{srx:?}");
    assert!(run.report.errors.is_empty(), "{:?}", run.report.errors);
}

/// Position and heading errors of every StarGazer pose against the truth.
fn errors(run: &Run) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for (reply, truth) in &run.log.truth_at_pose {
        let Reply::Pose(p) = reply else { continue };
        for seen in p.landmarks() {
            let l = run.cfg.landmarks.iter().find(|l| l.id == seen.id).unwrap();
            let got = robot_pose(&reading(seen), l, run.cfg.mount, run.cfg.angle_sign);
            out.push((
                got.distance_to(truth.x, truth.y),
                wrap_angle(got.theta - truth.theta).abs(),
            ));
        }
    }
    out
}

#[test]
fn mode_letter_dialect_is_clean_and_inverts_to_the_truth() {
    let run = drive(ResultFormat::ModeLetter, AngleSign::Negated, false, "ml");
    check_clean(&run);
    let e = errors(&run);
    assert!(e.len() > 100);
    // 2 cm and 1° noise (1σ); rounding to 0.01 adds nothing visible.
    let worst = e
        .iter()
        .fold((0.0f64, 0.0f64), |a, b| (a.0.max(b.0), a.1.max(b.1)));
    assert!(worst.0 < 0.12, "worst position error {} m", worst.0);
    assert!(
        worst.1 < 5f64.to_radians(),
        "worst heading error {}°",
        worst.1.to_degrees()
    );
    let rms = (e.iter().map(|x| x.0 * x.0).sum::<f64>() / e.len() as f64).sqrt();
    // Two axes of 2 cm, plus the lever arm turning 1° of heading noise into position.
    assert!(rms > 0.015 && rms < 0.045, "rms position error {rms}");
}

#[test]
fn count_dialect_reports_two_landmarks_and_as_reported_sign_inverts() {
    let run = drive(ResultFormat::Count, AngleSign::AsReported, false, "count");
    check_clean(&run);
    let pairs = run
        .log
        .replies
        .iter()
        .filter(|(_, r)| matches!(r, Reply::Pose(p) if p.second.is_some()))
        .count();
    assert!(pairs > 5, "two landmarks in view sometimes ({pairs})");
    let e = errors(&run);
    assert!(e.iter().all(|x| x.0 < 0.12 && x.1 < 5f64.to_radians()));
}

#[test]
fn id_last_dialect_is_clean_and_outliers_show_as_phantoms() {
    let run = drive(ResultFormat::IdLast, AngleSign::Negated, true, "idlast");
    check_clean(&run);
    let e = errors(&run);
    let phantoms = e.iter().filter(|x| x.0 > 0.15).count() as u64;
    let outliers = run.report.stargazer.sensor.outliers;
    assert!(outliers > 0, "landmark switches produce phantoms");
    // Every phantom is at least 20 cm off (30 cm jump, at most 10 cm back through the lever
    // arm); a genuine reading is never 15 cm off. The host may
    // have missed the last result.
    assert!(
        phantoms <= outliers && outliers - phantoms <= 1,
        "{phantoms} vs {outliers}"
    );
    assert!(run.log.replies.iter().all(|(_, r)| match r {
        Reply::Pose(p) => p.first.z_cm.is_none(),
        _ => true,
    }));
}
