//! The simulated StarGazer's command protocol against the project's own session machine (the
//! one the daemon runs): CalcStop repeated until acknowledged, parameter writes, SetEnd with the
//! delayed ParameterUpdate, reads, CalcStart; commands sent too fast are ignored; a baud rate
//! change garbles the line; a host port at the wrong rate sees garbage.

mod common;

use apprentice_protocol::kobuki::FeedbackDecoder;
use apprentice_protocol::stargazer::{Event, Reply, ReplyDecoder, Request, Session, SessionConfig};
use common::*;
use hw_mocks::{Simulation, StarGazerConfig};
use serialport::TTYPort;
use std::io::{Read, Write};
use std::time::{Duration, Instant};

/// Drives the StarGazer port from this thread with a session on the simulation clock.
struct SgHost {
    port: TTYPort,
    decoder: ReplyDecoder,
    session: Session,
    events: Vec<(Duration, Event)>,
    replies: Vec<(Duration, Reply)>,
}

impl SgHost {
    fn open(sim: &Simulation) -> SgHost {
        let port = serialport::new(sim.stargazer_path().to_string_lossy(), 115_200)
            .timeout(Duration::from_millis(5))
            .open_native()
            .unwrap();
        SgHost {
            port,
            decoder: ReplyDecoder::new(),
            session: Session::new(SessionConfig::default()),
            events: Vec::new(),
            replies: Vec::new(),
        }
    }

    /// Runs the session until `done` or `limit` of simulated time.
    fn run(
        &mut self,
        sim: &Simulation,
        limit: Duration,
        done: impl Fn(&[(Duration, Event)]) -> bool,
    ) {
        let clock = sim.clock();
        let wall = Instant::now();
        let mut buf = [0u8; 512];
        while clock.now() < limit && !done(&self.events) {
            assert!(
                wall.elapsed() < Duration::from_secs(60),
                "stuck at {:?}",
                clock.now()
            );
            let now = clock.now();
            if let Ok(n) = self.port.read(&mut buf) {
                for r in self.decoder.feed(&buf[..n]).collect::<Vec<_>>() {
                    self.replies.push((now, r));
                    if let Some(e) = self.session.handle_reply(&r, now) {
                        self.events.push((now, e));
                    }
                }
            }
            // The time right before writing: the read above may have blocked a while.
            let now = clock.now();
            if let Some(e) = self.session.handle_timeout(now) {
                self.events.push((now, e));
            }
            if let Some(b) = self.session.poll_transmit(now) {
                self.port.write_all(&[b]).unwrap();
            }
        }
    }
}

#[test]
fn session_configures_the_sensor_and_starts_it() {
    let grid = arena();
    let sim = Simulation::builder(grid)
        .stargazer(StarGazerConfig {
            busy_miss: 0.5,
            ..landmarks(&grid)
        })
        .seed(2)
        .start()
        .unwrap();
    let mut h = SgHost::open(&sim);
    h.session
        .start(&[
            Request::write("MarkHeight", "2300").unwrap(),
            Request::write("MarkType", "HLD1L").unwrap(),
            Request::read("MarkHeight").unwrap(),
        ])
        .unwrap();
    h.run(&sim, Duration::from_secs(40), |ev| {
        ev.iter().any(|(_, e)| *e == Event::Running)
    });
    // Some results once running.
    let running_at = h
        .events
        .iter()
        .find(|(_, e)| *e == Event::Running)
        .unwrap()
        .0;
    h.run(&sim, running_at + Duration::from_secs(1), |_| false);
    let report = sim.shutdown().unwrap();

    let names: Vec<String> = h
        .events
        .iter()
        .filter_map(|(_, e)| match e {
            Event::Acknowledged { request, .. } => Some(request.name().as_str().to_string()),
            Event::Value { name, value } => Some(format!("{}={}", name.as_str(), value.as_str())),
            Event::ParameterUpdated => Some("ParameterUpdate".into()),
            Event::Running => Some("Running".into()),
            _ => None,
        })
        .collect();
    assert_eq!(
        names,
        [
            "CalcStop",
            "MarkHeight",
            "MarkType",
            "MarkHeight=2300",
            "SetEnd",
            "ParameterUpdate",
            "Running"
        ]
    );
    // The flash write takes 2.5 s between SetEnd's ack and ParameterUpdate (as this host, polling
    // every few ms of real time, saw them).
    let at = |n: &str| {
        h.events
            .iter()
            .find(|(_, e)| match e {
                Event::Acknowledged { request, .. } => request.name().as_str() == n,
                Event::ParameterUpdated => n == "ParameterUpdate",
                _ => false,
            })
            .unwrap()
            .0
    };
    let flash = at("ParameterUpdate") - at("SetEnd");
    assert!(
        flash >= Duration::from_millis(2_300) && flash <= Duration::from_millis(2_700),
        "{flash:?}"
    );
    // The busy sensor missed commands: the session retried them.
    let s = report.stargazer.sensor;
    assert!(s.missed_busy > 0, "{s:?}");
    assert!(
        h.session.stats().ignored_results > 0,
        "results before CalcStart are ignored"
    );
    assert!(
        h.events
            .iter()
            .any(|(_, e)| matches!(e, Event::Result(Reply::Pose(_)))),
        "results flow once running"
    );
    assert_eq!(report.stargazer.params.mark_height_mm, 2300);
    assert_eq!(report.stargazer.params.mark_type, "HLD1L");
    // The session paces its bytes; this host is not in lockstep (it reads the clock, then
    // writes), so on a loaded machine a byte can still land in the tick of the one before. Each
    // such sentence is ignored by the sensor and sent again by the session.
    assert!(
        s.missed_busy + s.too_fast <= h.session.stats().retries,
        "{s:?}"
    );
}

#[test]
fn an_unpaced_burst_is_ignored() {
    let grid = arena();
    let sim = Simulation::builder(grid)
        .stargazer(StarGazerConfig {
            busy_miss: 0.0,
            ..landmarks(&grid)
        })
        .start()
        .unwrap();
    let mut h = SgHost::open(&sim);
    h.port.write_all(b"~#CalcStop`").unwrap();
    h.run(&sim, sim.clock().now() + Duration::from_secs(1), |_| false);
    let report = sim.shutdown().unwrap();
    assert_eq!(report.stargazer.sensor.too_fast, 1);
    assert!(
        !h.replies
            .iter()
            .any(|(_, r)| matches!(r, Reply::Ack { .. })),
        "no acknowledgement for a burst"
    );
    assert!(report.stargazer.sensor.results > 5, "still calculating");
}

#[test]
fn a_baud_rate_change_garbles_the_line_until_the_host_follows() {
    let grid = arena();
    let sim = Simulation::builder(grid)
        .stargazer(StarGazerConfig {
            busy_miss: 0.0,
            ..landmarks(&grid)
        })
        .start()
        .unwrap();
    let mut h = SgHost::open(&sim);
    h.session
        .start(&[Request::write("BaudRate", "57600").unwrap()])
        .unwrap();
    h.run(&sim, Duration::from_secs(8), |_| false);
    let report = sim.shutdown().unwrap();
    assert_eq!(report.stargazer.params.baud, 57_600);
    assert_eq!(report.stargazer.sensor.parameter_updates, 1);
    // "Once a baudrate is changed, the message ParameterUpdate cannot be seen."
    assert!(!h.events.iter().any(|(_, e)| *e == Event::ParameterUpdated));
    let d = h.decoder.stats();
    assert!(d.skipped_bytes + d.malformed > 0, "{d:?}");
}

#[test]
fn a_host_port_at_the_wrong_rate_sees_only_garbage() {
    let sim = Simulation::builder(arena()).start().unwrap();
    let mut port = serialport::new(sim.kobuki_path().to_string_lossy(), 57_600)
        .timeout(Duration::from_millis(200))
        .open_native()
        .unwrap();
    let mut dec = FeedbackDecoder::new();
    let mut buf = [0u8; 512];
    let mut got = 0;
    while got < 4_000 {
        let n = port.read(&mut buf).unwrap_or(0);
        let _ = dec.feed(&buf[..n]).count();
        got += n;
    }
    drop(port);
    sim.shutdown().unwrap();
    let s = dec.stats();
    assert_eq!(s.frames, 0, "{s:?}");
    assert!(s.skipped_bytes > 3_000, "{s:?}");
}
