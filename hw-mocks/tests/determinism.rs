//! In fast mode the same seed and script give byte-identical captures (both devices, both
//! directions, simulated-time stamps), with a responsive host; another seed does not.
//!
//! The script injects only faults after which a host can still answer every intact Kobuki frame
//! in its own tick (garbage without start bytes, stalls, any StarGazer damage). A flipped or
//! dropped Kobuki byte can make a host's framer hold the next frames back until it rejects the
//! damaged candidate; its late answers then land on a tick that depends on real-time scheduling.

mod common;

use apprentice_protocol::stargazer::{Request, SessionConfig};
use common::*;
use hw_mocks::{Lockstep, Pose, Scenario, Simulation};
use std::time::Duration;

const SCRIPT: &str = "
# a little of everything that is deterministic
at 0.5s press B0
teleop 0.25 0.1 for 3s
fault kobuki garbage 40
drive-to 3.0 2.5 speed 0.3
obstacle 7 5
fault stargazer stall 0.5s
teleop 0.2 -0.3 for 2s
place 1.0 3.0 45
fault stargazer bitflip 2
fault stargazer drop 2 3
fault kobuki stall 300ms
wait 2s
press B1
wait 1s
";

fn device_dir() -> std::path::PathBuf {
    std::env::temp_dir().join(format!("hw-mocks-det-{}", std::process::id()))
}

fn run(seed: u64, tag: &str) -> (Vec<u8>, Vec<u8>, Duration) {
    let grid = arena();
    let dir = temp_dir(tag);
    let sim = Simulation::builder(grid)
        .start_pose(Pose::new(1.0, 1.0, 0.0))
        .stargazer(landmarks(&grid))
        .capture_dir(dir.path())
        // The same device paths in every run: the capture records the path at each plug-in.
        .device_dir(device_dir())
        .seed(seed)
        // Generous bounds: on a loaded machine a slow answer must still be waited for.
        .lockstep(Lockstep {
            read_timeout: Duration::from_secs(2),
            reply_timeout: Duration::from_secs(2),
            ..Lockstep::default()
        })
        .paused()
        .start()
        .unwrap();
    let mut op = TestOperator::new();
    let host = Host::start(HostConfig {
        kobuki: sim.kobuki_path().to_path_buf(),
        stargazer: sim.stargazer_path().to_path_buf(),
        clock: sim.clock(),
        policy: teleop_policy(op.teleop.clone()),
        session: Some(vec![Request::write("MarkHeight", "2300").unwrap()]),
        session_config: SessionConfig::default(),
        reconnect: false,
        truth: None,
    });
    let report = sim
        .run_scenario(&Scenario::parse(SCRIPT).unwrap(), &mut op)
        .unwrap();
    let log = host.stop();
    let sim_report = sim.shutdown().unwrap();
    assert!(
        log.session_events
            .iter()
            .any(|(_, e)| matches!(e, apprentice_protocol::stargazer::Event::Running)),
        "the StarGazer session came up: {:?}",
        log.session_events
    );
    assert_eq!(sim_report.stargazer.params.mark_height_mm, 2300);
    let k = std::fs::read(&sim_report.captures[0]).unwrap();
    let s = std::fs::read(&sim_report.captures[1]).unwrap();
    (k, s, report.finished)
}

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let (k1, s1, t1) = run(3, "det-a");
    let (k2, s2, t2) = run(3, "det-b");
    assert!(
        k1.len() > 50_000 && s1.len() > 5_000,
        "{} {}",
        k1.len(),
        s1.len()
    );
    assert_eq!(t1, t2);
    assert!(k1 == k2, "Kobuki captures differ");
    assert!(s1 == s2, "StarGazer captures differ");
    let (k3, s3, _) = run(4, "det-c");
    assert!(k3 != k1 && s3 != s1, "another seed gives other noise");
    let _ = std::fs::remove_dir_all(device_dir());
}
