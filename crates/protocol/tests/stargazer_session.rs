//! The StarGazer command session in simulated time, against a scripted sensor that decodes the
//! host's bytes with the device-side decoder and answers with formatted replies.

use apprentice_protocol::stargazer::{
    Centi, Dialect, Event, FailReason, Landmark, Mode, Name, Pose, Reply, Request, RequestDecoder,
    Session, SessionConfig, SessionState, Value,
};
use std::time::Duration;

const MS: Duration = Duration::from_millis(1);

/// A scripted sensor: receives bytes, decodes requests, and answers what `respond` says, after
/// `delay`.
struct Sensor<F: FnMut(&Request, u32) -> Vec<Reply>> {
    decoder: RequestDecoder,
    respond: F,
    seen: Vec<(Duration, Request)>,
    outbox: Vec<(Duration, Reply)>,
    delay: Duration,
}

impl<F: FnMut(&Request, u32) -> Vec<Reply>> Sensor<F> {
    fn new(respond: F) -> Self {
        Sensor {
            decoder: RequestDecoder::new(),
            respond,
            seen: Vec::new(),
            outbox: Vec::new(),
            delay: 5 * MS,
        }
    }

    fn receive(&mut self, now: Duration, byte: u8) {
        let mut input: &[u8] = &[byte];
        while let Some(req) = self.decoder.poll(&mut input) {
            let count = self.seen.iter().filter(|(_, r)| *r == req).count() as u32 + 1;
            self.seen.push((now, req));
            for reply in (self.respond)(&req, count) {
                self.outbox.push((now + self.delay, reply));
            }
        }
    }

    fn due(&mut self, now: Duration) -> Vec<Reply> {
        let (due, later): (Vec<_>, Vec<_>) = self.outbox.drain(..).partition(|(t, _)| *t <= now);
        self.outbox = later;
        // Replies travel as bytes: format and decode them like the daemon would.
        due.into_iter()
            .map(|(_, r)| {
                let s = r.to_sentence().unwrap();
                let mut d = apprentice_protocol::stargazer::ReplyDecoder::new();
                d.feed(s.as_bytes()).next().unwrap()
            })
            .collect()
    }
}

/// Runs session and sensor in 1 ms steps until `until`, returning the events with their times and
/// the times at which bytes were written.
fn run<F: FnMut(&Request, u32) -> Vec<Reply>>(
    s: &mut Session,
    sensor: &mut Sensor<F>,
    from: Duration,
    until: Duration,
    mut extra: impl FnMut(Duration) -> Vec<Reply>,
) -> (Vec<(Duration, Event)>, Vec<Duration>) {
    let mut events = Vec::new();
    let mut writes = Vec::new();
    let mut now = from;
    while now <= until {
        if let Some(e) = s.handle_timeout(now) {
            events.push((now, e));
        }
        if let Some(b) = s.poll_transmit(now) {
            writes.push(now);
            sensor.receive(now, b);
        }
        for r in sensor.due(now).into_iter().chain(extra(now)) {
            if let Some(e) = s.handle_reply(&r, now) {
                events.push((now, e));
            }
        }
        now += MS;
    }
    (events, writes)
}

/// An obedient sensor: echoes every command, answers reads with 2200, and sends
/// ParameterUpdate 2.5 s after SetEnd.
fn obedient(req: &Request, _count: u32) -> Vec<Reply> {
    let mut out = vec![req.ack()];
    if let Request::Read { name } = req {
        out.push(Reply::Value {
            name: *name,
            value: Value::value("2200").unwrap(),
        });
    }
    out
}

fn pose_reply() -> Reply {
    Reply::Pose(Pose {
        dialect: Dialect::ModeLetter(Mode::Normal),
        first: Landmark {
            id: 5,
            angle_deg: Centi(100),
            x_cm: Centi(0),
            y_cm: Centi(0),
            z_cm: Some(Centi(24000)),
        },
        second: None,
    })
}

fn requests<F: FnMut(&Request, u32) -> Vec<Reply>>(sensor: &Sensor<F>) -> Vec<String> {
    sensor
        .seen
        .iter()
        .map(|(_, r)| r.to_sentence().unwrap().as_str().to_string())
        .collect()
}

#[test]
fn bytes_are_paced_and_commands_wait_for_their_ack() {
    let mut s = Session::new(SessionConfig::default());
    s.start(&[]).unwrap();
    let mut sensor = Sensor::new(obedient);
    let (events, writes) = run(&mut s, &mut sensor, Duration::ZERO, 2000 * MS, |_| vec![]);
    assert_eq!(requests(&sensor), vec!["~#CalcStop`", "~#CalcStart`"]);
    // 40 ms between every two bytes, within one command and across commands.
    for w in writes.windows(2) {
        assert!(w[1] - w[0] >= 40 * MS, "{:?}", w);
    }
    // CalcStart's first byte only after CalcStop's ack (5 ms after its last byte).
    let stop_last = writes[10];
    assert!(writes[11] >= stop_last + 5 * MS);
    assert!(matches!(
        events[0].1,
        Event::Acknowledged {
            request: Request::CALC_STOP,
            ..
        }
    ));
    assert_eq!(events[1].1, Event::Running);
    assert!(s.is_running());
    assert_eq!(s.state(), SessionState::Idle);
    assert_eq!(s.next_deadline(), None);
}

#[test]
fn results_are_ignored_until_calc_start_is_acknowledged() {
    let mut s = Session::new(SessionConfig::default());
    s.start(&[]).unwrap();
    let mut sensor = Sensor::new(obedient);
    // The sensor streams results every 100 ms all along.
    let stream = |now: Duration| {
        if now.as_millis().is_multiple_of(100) {
            vec![pose_reply()]
        } else {
            vec![]
        }
    };
    let (events, _) = run(&mut s, &mut sensor, Duration::ZERO, 3000 * MS, stream);
    let running_at = events.iter().find(|(_, e)| *e == Event::Running).unwrap().0;
    let results: Vec<_> = events
        .iter()
        .filter(|(_, e)| matches!(e, Event::Result(_)))
        .collect();
    assert!(!results.is_empty());
    assert!(results.iter().all(|(t, _)| *t > running_at));
    assert!(s.stats().ignored_results >= (running_at.as_millis() / 100) as u64);
}

#[test]
fn calc_stop_is_repeated_until_acknowledged() {
    let mut s = Session::new(SessionConfig::default());
    s.start(&[]).unwrap();
    // The sensor misses CalcStop four times while it streams.
    let mut sensor = Sensor::new(|req, count| {
        if *req == Request::CALC_STOP && count <= 4 {
            vec![]
        } else {
            vec![req.ack()]
        }
    });
    let (events, _) = run(&mut s, &mut sensor, Duration::ZERO, 10_000 * MS, |_| vec![]);
    let retries: Vec<u32> = events
        .iter()
        .filter_map(|(_, e)| match e {
            Event::Retrying { request, attempt } if *request == Request::CALC_STOP => {
                Some(*attempt)
            }
            _ => None,
        })
        .collect();
    assert_eq!(retries, vec![2, 3, 4, 5]);
    assert!(events.iter().any(|(_, e)| *e == Event::Running));
    assert!(
        !events
            .iter()
            .any(|(_, e)| matches!(e, Event::Failed { .. }))
    );
}

#[test]
fn calc_stop_never_gives_up_by_default() {
    let mut s = Session::new(SessionConfig::default());
    s.start(&[]).unwrap();
    let mut sensor = Sensor::new(|_, _| vec![]);
    let (events, _) = run(&mut s, &mut sensor, Duration::ZERO, 60_000 * MS, |_| vec![]);
    assert!(events.len() > 30, "{}", events.len());
    assert!(events.iter().all(|(_, e)| matches!(
        e,
        Event::Retrying {
            request: Request::CALC_STOP,
            ..
        }
    )));
    assert_eq!(s.outstanding(), Some(Request::CALC_STOP));
}

#[test]
fn a_command_without_ack_fails_after_its_attempts_and_clears_the_queue() {
    let mut s = Session::new(SessionConfig::default());
    s.start(&[Request::write("MarkHeight", "2400").unwrap()])
        .unwrap();
    let mut sensor = Sensor::new(|req, _| {
        if req.name().as_str() == "MarkHeight" {
            vec![]
        } else {
            vec![req.ack()]
        }
    });
    let (events, _) = run(&mut s, &mut sensor, Duration::ZERO, 20_000 * MS, |_| vec![]);
    let failed = events
        .iter()
        .find(|(_, e)| matches!(e, Event::Failed { .. }))
        .unwrap();
    assert_eq!(
        failed.1,
        Event::Failed {
            request: Request::write("MarkHeight", "2400").unwrap(),
            reason: FailReason::NoAck { attempts: 3 }
        }
    );
    let sent = requests(&sensor);
    assert_eq!(sent.iter().filter(|r| r.contains("MarkHeight")).count(), 3);
    assert!(
        !sent
            .iter()
            .any(|r| r.contains("SetEnd") || r.contains("CalcStart"))
    );
    assert_eq!(s.queued(), 0);
    assert!(!s.is_running());
    assert_eq!(s.stats().failures, 1);
}

#[test]
fn set_end_waits_for_parameter_update_without_sending() {
    let mut s = Session::new(SessionConfig::default());
    s.start(&[
        Request::write("MarkHeight", "2400").unwrap(),
        Request::write("MarkType", "HLD1S").unwrap(),
    ])
    .unwrap();
    let mut sensor = Sensor::new(obedient);
    let mut set_end_acked = None;
    // ParameterUpdate 2.5 s after SetEnd was acknowledged.
    let extra = |now: Duration, acked: Option<Duration>| match acked {
        Some(t) if now == t + 2500 * MS => vec![Reply::ack(Name::literal("ParameterUpdate"), None)],
        _ => vec![],
    };
    let mut events = Vec::new();
    let mut writes = Vec::new();
    let mut now = Duration::ZERO;
    while now <= 10_000 * MS {
        events.extend(s.handle_timeout(now).map(|e| (now, e)));
        if let Some(b) = s.poll_transmit(now) {
            writes.push(now);
            sensor.receive(now, b);
        }
        for r in sensor.due(now).into_iter().chain(extra(now, set_end_acked)) {
            if let Some(e) = s.handle_reply(&r, now) {
                if matches!(
                    e,
                    Event::Acknowledged {
                        request: Request::SET_END,
                        ..
                    }
                ) {
                    set_end_acked = Some(now);
                    assert_eq!(s.state(), SessionState::AwaitingParameterUpdate);
                }
                events.push((now, e));
            }
        }
        now += MS;
    }
    assert_eq!(
        requests(&sensor),
        vec![
            "~#CalcStop`",
            "~#MarkHeight|2400`",
            "~#MarkType|HLD1S`",
            "~#SetEnd`",
            "~#CalcStart`"
        ]
    );
    let acked = set_end_acked.unwrap();
    assert!(
        !writes.iter().any(|w| *w > acked && *w < acked + 2500 * MS),
        "sent during the flash write"
    );
    assert!(
        events
            .iter()
            .any(|(t, e)| *e == Event::ParameterUpdated && *t == acked + 2500 * MS)
    );
    assert!(s.is_running());
}

#[test]
fn a_missing_parameter_update_fails_without_resending_set_end() {
    let mut s = Session::new(SessionConfig::default());
    s.start(&[Request::write("IDNum", "8").unwrap()]).unwrap();
    let mut sensor = Sensor::new(obedient);
    let (events, _) = run(&mut s, &mut sensor, Duration::ZERO, 30_000 * MS, |_| vec![]);
    let (t_fail, e) = events
        .iter()
        .find(|(_, e)| matches!(e, Event::Failed { .. }))
        .unwrap();
    let Event::Failed {
        request,
        reason: FailReason::NoParameterUpdate { waited },
    } = e
    else {
        panic!("{e:?}")
    };
    assert_eq!(*request, Request::SET_END);
    assert_eq!(*waited, Duration::from_secs(15));
    let (t_ack, _) = events
        .iter()
        .find(|(_, e)| {
            matches!(
                e,
                Event::Acknowledged {
                    request: Request::SET_END,
                    ..
                }
            )
        })
        .unwrap();
    assert_eq!(*t_fail - *t_ack, Duration::from_secs(15));
    assert_eq!(
        requests(&sensor)
            .iter()
            .filter(|r| r.contains("SetEnd"))
            .count(),
        1
    );
}

#[test]
fn a_read_gets_its_value_after_the_echo() {
    let mut s = Session::new(SessionConfig::default());
    s.queue(Request::read("MarkHeight").unwrap()).unwrap();
    let mut sensor = Sensor::new(obedient);
    let (events, _) = run(&mut s, &mut sensor, Duration::ZERO, 2000 * MS, |_| vec![]);
    assert_eq!(
        events.iter().map(|(_, e)| *e).collect::<Vec<_>>(),
        vec![Event::Value {
            name: Name::literal("MarkHeight"),
            value: Value::value("2200").unwrap()
        }]
    );
}

#[test]
fn a_read_whose_echo_was_lost_is_settled_by_its_value() {
    let mut s = Session::new(SessionConfig::default());
    s.queue(Request::read("MarkHeight").unwrap()).unwrap();
    let mut sensor = Sensor::new(|req, _| match req {
        Request::Read { name } => vec![Reply::Value {
            name: *name,
            value: Value::value("1800").unwrap(),
        }],
        _ => vec![],
    });
    let (events, _) = run(&mut s, &mut sensor, Duration::ZERO, 2000 * MS, |_| vec![]);
    assert!(
        matches!(events[..], [(_, Event::Value { .. })]),
        "{events:?}"
    );
}

#[test]
fn a_read_without_value_retries_then_fails() {
    let mut s = Session::new(SessionConfig::default());
    s.queue(Request::read("MarkHeight").unwrap()).unwrap();
    let mut sensor = Sensor::new(|req, _| vec![req.ack()]);
    let (events, _) = run(&mut s, &mut sensor, Duration::ZERO, 10_000 * MS, |_| vec![]);
    assert!(matches!(
        events.last().unwrap().1,
        Event::Failed {
            reason: FailReason::NoValue { attempts: 3 },
            ..
        }
    ));
}

#[test]
fn a_late_echo_during_the_retry_is_accepted() {
    let cfg = SessionConfig {
        ack_timeout: 200 * MS,
        ..SessionConfig::default()
    };
    let mut s = Session::new(cfg);
    s.queue(Request::write("MarkHeight", "2400").unwrap())
        .unwrap();
    let mut sensor = Sensor::new(|req, _| vec![req.ack()]);
    sensor.delay = 300 * MS; // slower than the ack timeout
    let (events, writes) = run(&mut s, &mut sensor, Duration::ZERO, 3000 * MS, |_| vec![]);
    assert!(matches!(events[0].1, Event::Retrying { attempt: 2, .. }));
    assert!(matches!(events[1].1, Event::Acknowledged { .. }));
    // The retry was cut short once the echo came: fewer than two full sentences went out.
    assert!(
        writes.len() < 2 * "~#MarkHeight|2400`".len(),
        "{}",
        writes.len()
    );
    assert_eq!(s.state(), SessionState::Idle);
}

#[test]
fn unexpected_acks_are_counted_and_ignored() {
    let mut s = Session::new(SessionConfig::default());
    assert_eq!(
        s.handle_reply(&Reply::ack(Name::literal("CalcStop"), None), Duration::ZERO),
        None
    );
    assert_eq!(
        s.handle_reply(
            &Reply::Value {
                name: Name::literal("X"),
                value: Value::default()
            },
            Duration::ZERO
        ),
        None
    );
    assert_eq!(s.stats().unexpected_replies, 2);
    assert_eq!(s.handle_reply(&pose_reply(), Duration::ZERO), None);
    assert_eq!(s.stats().ignored_results, 1);
    // ParameterUpdate is always reported (map building ends with one).
    assert_eq!(
        s.handle_reply(
            &Reply::ack(Name::literal("ParameterUpdate"), None),
            Duration::ZERO
        ),
        Some(Event::ParameterUpdated)
    );
}

#[test]
fn stopping_a_running_sensor_stops_results_at_once() {
    let mut s = Session::new(SessionConfig::default());
    s.start(&[]).unwrap();
    let mut sensor = Sensor::new(obedient);
    let (_, _) = run(&mut s, &mut sensor, Duration::ZERO, 2000 * MS, |_| vec![]);
    assert!(s.is_running());
    assert!(matches!(
        s.handle_reply(&pose_reply(), 2000 * MS),
        Some(Event::Result(_))
    ));
    s.queue(Request::CALC_STOP).unwrap();
    assert_eq!(s.poll_transmit(2001 * MS), Some(b'~'));
    assert!(!s.is_running());
    assert_eq!(s.handle_reply(&pose_reply(), 2002 * MS), None);
}

#[test]
fn deadlines_and_reset() {
    let mut s = Session::new(SessionConfig::default());
    assert_eq!(s.next_deadline(), None);
    s.queue(Request::CALC_START).unwrap();
    assert_eq!(s.next_deadline(), Some(Duration::ZERO));
    assert_eq!(s.poll_transmit(100 * MS), Some(b'~'));
    assert_eq!(s.next_deadline(), Some(140 * MS));
    assert_eq!(s.poll_transmit(139 * MS), None);
    assert_eq!(s.poll_transmit(140 * MS), Some(b'#'));
    s.reset();
    assert_eq!(
        (s.state(), s.queued(), s.outstanding()),
        (SessionState::Idle, 0, None)
    );
    assert_eq!(s.poll_transmit(1000 * MS), None);
}

#[test]
fn queue_limits() {
    let mut s = Session::new(SessionConfig::default());
    for _ in 0..16 {
        s.queue(Request::CALC_STOP).unwrap();
    }
    assert!(s.queue(Request::CALC_STOP).is_err());
    let mut s = Session::new(SessionConfig::default());
    let long = Request::Write {
        name: Name::literal("X"),
        value: Some(Value::value(&"9".repeat(120)).unwrap()),
    };
    assert!(matches!(
        s.queue(long),
        Err(apprentice_protocol::stargazer::QueueError::Unencodable(_))
    ));
    assert!(s.start(&[Request::CALC_STOP; 15]).is_err());
    assert_eq!(s.queued(), 0, "a start that does not fit queues nothing");
}
