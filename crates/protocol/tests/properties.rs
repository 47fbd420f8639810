//! Property tests: encode → decode round trips in both directions, arbitrary bytes never panic,
//! any chunking of a stream gives the same frames, and every byte is accounted for.

use apprentice_protocol::capture::Reader;
use apprentice_protocol::kobuki::{
    BaseControl, BasicSensor, CliffAdc, Command, CommandDecoder, ControllerGain, Current,
    DockingIr, Feedback, FeedbackDecoder, GpInput, GpOutput, Inertial, M_PER_TICK, Odometry,
    RawGyro, RequestExtra, Sound, SoundSequence, Udid, Version,
};
use apprentice_protocol::stargazer::{
    Centi, DeadZoneSpelling, Dialect, Landmark, Mode, Name, Pose, Reply, ReplyDecoder, Request,
    RequestDecoder, Value,
};
use proptest::prelude::*;

fn parsed<T: std::fmt::Debug, const N: usize>(
    parse: fn(&[u8]) -> Option<T>,
) -> impl Strategy<Value = T> {
    any::<[u8; N]>().prop_map(move |b| parse(&b).unwrap())
}

fn version() -> impl Strategy<Value = Version> {
    prop_oneof![
        parsed::<Version, 4>(Version::parse),
        parsed::<Version, 2>(Version::parse)
    ]
}

fn gyro() -> impl Strategy<Value = RawGyro> {
    (
        any::<u8>(),
        prop::collection::vec(any::<[i16; 3]>(), 0..=RawGyro::MAX_SAMPLES),
    )
        .prop_map(|(id, s)| RawGyro::new(id, &s).unwrap())
}

fn feedback() -> impl Strategy<Value = Feedback> {
    (
        (
            prop::option::of(parsed::<BasicSensor, 15>(BasicSensor::parse)),
            prop::option::of(parsed::<DockingIr, 3>(DockingIr::parse)),
            prop::option::of(parsed::<Inertial, 7>(Inertial::parse)),
            prop::option::of(parsed::<CliffAdc, 6>(CliffAdc::parse)),
            prop::option::of(parsed::<Current, 2>(Current::parse)),
            prop::option::of(version()),
        ),
        (
            prop::option::of(version()),
            prop::option::of(gyro()),
            prop::option::of(parsed::<GpInput, 16>(GpInput::parse)),
            prop::option::of(parsed::<Udid, 12>(Udid::parse)),
            prop::option::of(parsed::<ControllerGain, 13>(ControllerGain::parse)),
        ),
    )
        .prop_map(
            |(
                (basic, docking_ir, inertial, cliff, current, hardware_version),
                (fw, gyro, gp, udid, ci),
            )| {
                Feedback {
                    basic,
                    docking_ir,
                    inertial,
                    cliff,
                    current,
                    hardware_version,
                    firmware_version: fw,
                    gyro,
                    gp_input: gp,
                    udid,
                    controller_info: ci,
                }
            },
        )
        .prop_filter("a frame needs a sub-payload", |f| *f != Feedback::default())
}

fn command() -> impl Strategy<Value = Command> {
    prop_oneof![
        any::<(i16, i16)>()
            .prop_map(|(speed, radius)| Command::BaseControl(BaseControl { speed, radius })),
        any::<(u16, u8)>()
            .prop_map(|(note, duration_ms)| Command::Sound(Sound { note, duration_ms })),
        any::<u8>().prop_map(|c| Command::SoundSequence(SoundSequence::from_code(c))),
        any::<u16>().prop_map(|f| Command::RequestExtra(RequestExtra(f))),
        any::<u16>().prop_map(|b| Command::GpOutput(GpOutput(b))),
        parsed::<ControllerGain, 13>(ControllerGain::parse).prop_map(Command::SetControllerGain),
        Just(Command::GetControllerGain),
    ]
}

fn chunked<T>(input: &[u8], cuts: &[usize], mut feed: impl FnMut(&[u8]) -> Vec<T>) -> Vec<T> {
    let mut points: Vec<usize> = cuts.iter().map(|c| c % (input.len() + 1)).collect();
    points.push(0);
    points.push(input.len());
    points.sort_unstable();
    points
        .windows(2)
        .flat_map(|w| feed(&input[w[0]..w[1]]))
        .collect()
}

fn centi(max: i32) -> impl Strategy<Value = Centi> {
    (-max..=max).prop_map(Centi)
}

fn landmark(with_z: bool) -> impl Strategy<Value = Landmark> {
    (
        0u32..100_000,
        centi(18_000),
        centi(1_000_000),
        centi(1_000_000),
        0i32..100_000,
    )
        .prop_map(move |(id, angle_deg, x_cm, y_cm, z)| Landmark {
            id,
            angle_deg,
            x_cm,
            y_cm,
            z_cm: with_z.then_some(Centi(z)),
        })
}

fn mode() -> impl Strategy<Value = Mode> {
    prop_oneof![
        Just(Mode::Normal),
        Just(Mode::MapBuilding),
        Just(Mode::HeightCalc)
    ]
}

fn pose() -> impl Strategy<Value = Pose> {
    prop_oneof![
        (mode(), landmark(true)).prop_map(|(m, first)| Pose {
            dialect: Dialect::ModeLetter(m),
            first,
            second: None
        }),
        (landmark(true), prop::option::of(landmark(true))).prop_map(|(first, second)| Pose {
            dialect: Dialect::Count,
            first,
            second
        }),
        (mode(), landmark(false)).prop_map(|(m, first)| Pose {
            dialect: Dialect::IdLast(m),
            first,
            second: None
        }),
    ]
}

fn name() -> impl Strategy<Value = Name> {
    "[A-Za-z][A-Za-z0-9 _]{0,30}".prop_map(|s| Name::name(&s).unwrap())
}

fn value() -> impl Strategy<Value = Value> {
    "[ -_a-}]{0,60}".prop_map(|s| Value::value(&s).unwrap())
}

fn looks_like_dead_zone(n: &Name) -> bool {
    let s: String = n
        .as_str()
        .chars()
        .filter(|c| !matches!(c, ' ' | '_' | '-'))
        .collect();
    s.eq_ignore_ascii_case("deadzone")
}

fn reply() -> impl Strategy<Value = Reply> {
    prop_oneof![
        pose().prop_map(Reply::Pose),
        prop_oneof![
            Just(DeadZoneSpelling::Compact),
            Just(DeadZoneSpelling::Spaced)
        ]
        .prop_map(Reply::DeadZone),
        (name(), prop::option::of(value())).prop_map(|(name, value)| Reply::Ack { name, value }),
        (name(), value()).prop_map(|(name, value)| Reply::Value { name, value }),
        (name(), prop::option::of(value()))
            .prop_filter("not a DeadZone spelling", |(n, v)| v.is_some()
                || !looks_like_dead_zone(n))
            .prop_map(|(name, value)| Reply::Message { name, value }),
    ]
}

fn request() -> impl Strategy<Value = Request> {
    prop_oneof![
        (name(), prop::option::of(value()))
            .prop_map(|(name, value)| Request::Write { name, value }),
        name().prop_map(|name| Request::Read { name }),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn feedback_round_trips(fbs in prop::collection::vec(feedback(), 1..6), cuts in prop::collection::vec(any::<usize>(), 0..8)) {
        let stream: Vec<u8> = fbs.iter().flat_map(|f| f.to_frame().unwrap().as_bytes().to_vec()).collect();
        let mut d = FeedbackDecoder::new();
        let got = chunked(&stream, &cuts, |c| d.feed(c).collect());
        prop_assert_eq!(got, fbs);
        prop_assert_eq!(d.stats().skipped_bytes, 0);
        prop_assert_eq!(d.stats().unknown_subpayloads + d.stats().bad_subpayloads, 0);
    }

    #[test]
    fn commands_round_trip(frames in prop::collection::vec(prop::collection::vec(command(), 1..5), 1..5),
                           cuts in prop::collection::vec(any::<usize>(), 0..8)) {
        let stream: Vec<u8> = frames.iter().flat_map(|cs| Command::frame_of(cs).unwrap().as_bytes().to_vec()).collect();
        let mut d = CommandDecoder::new();
        let got = chunked(&stream, &cuts, |c| d.feed(c).collect());
        prop_assert_eq!(got, frames.concat());
    }

    #[test]
    fn replies_round_trip(replies in prop::collection::vec(reply(), 1..6), cuts in prop::collection::vec(any::<usize>(), 0..8)) {
        let stream: Vec<u8> = replies.iter().flat_map(|r| r.to_sentence().unwrap().as_bytes().to_vec()).collect();
        let mut d = ReplyDecoder::new();
        let got = chunked(&stream, &cuts, |c| d.feed(c).collect());
        prop_assert_eq!(got, replies);
        prop_assert_eq!(d.stats().malformed, 0);
    }

    #[test]
    fn requests_round_trip(reqs in prop::collection::vec(request(), 1..6), cuts in prop::collection::vec(any::<usize>(), 0..8)) {
        let stream: Vec<u8> = reqs.iter().flat_map(|r| r.to_sentence().unwrap().as_bytes().to_vec()).collect();
        let mut d = RequestDecoder::new();
        let got = chunked(&stream, &cuts, |c| d.feed(c).collect());
        prop_assert_eq!(got, reqs);
    }

    #[test]
    fn kobuki_arbitrary_bytes_any_chunking(bytes in prop::collection::vec(any::<u8>(), 0..2000),
                                           cuts in prop::collection::vec(any::<usize>(), 0..20)) {
        let mut whole = FeedbackDecoder::new();
        let expected: Vec<_> = whole.feed(&bytes).collect();
        let mut d = FeedbackDecoder::new();
        let got = chunked(&bytes, &cuts, |c| d.feed(c).collect());
        prop_assert_eq!(&got, &expected);
        prop_assert_eq!(d.stats(), whole.stats());
        let s = d.stats();
        prop_assert_eq!(s.frame_bytes + s.skipped_bytes + d.pending() as u64, bytes.len() as u64);
        while d.finish().is_some() {}
        let s = d.stats();
        prop_assert_eq!(d.pending(), 0);
        prop_assert_eq!(s.frame_bytes + s.skipped_bytes, bytes.len() as u64);
        let mut c = CommandDecoder::new();
        let _ = chunked(&bytes, &cuts, |ch| c.feed(ch).collect::<Vec<_>>());
    }

    #[test]
    fn kobuki_frames_survive_garbage(fbs in prop::collection::vec(feedback(), 1..5),
                                     gaps in prop::collection::vec(prop::collection::vec(any::<u8>(), 0..40), 6),
                                     cuts in prop::collection::vec(any::<usize>(), 0..10)) {
        // Garbage without 0xAA can never start a candidate: every frame must come out, exactly.
        let mut stream = Vec::new();
        for (k, f) in fbs.iter().enumerate() {
            stream.extend(gaps[k].iter().map(|&b| if b == 0xAA { 0xAB } else { b }));
            stream.extend_from_slice(f.to_frame().unwrap().as_bytes());
        }
        stream.extend(gaps[5].iter().map(|&b| if b == 0xAA { 0xAB } else { b }));
        let mut d = FeedbackDecoder::new();
        let got = chunked(&stream, &cuts, |c| d.feed(c).collect());
        prop_assert_eq!(got, fbs);
    }

    #[test]
    fn stargazer_arbitrary_bytes_any_chunking(bytes in prop::collection::vec(any::<u8>(), 0..2000),
                                              cuts in prop::collection::vec(any::<usize>(), 0..20)) {
        let mut whole = ReplyDecoder::new();
        let expected: Vec<_> = whole.feed(&bytes).collect();
        let mut d = ReplyDecoder::new();
        let got = chunked(&bytes, &cuts, |c| d.feed(c).collect());
        prop_assert_eq!(&got, &expected);
        prop_assert_eq!(d.stats(), whole.stats());
        let s = d.stats();
        prop_assert_eq!(s.frame_bytes + s.skipped_bytes + d.pending() as u64, bytes.len() as u64);
        // whatever decoded re-encodes and decodes the same
        for r in &got {
            let again: Vec<_> = ReplyDecoder::new().feed(r.to_sentence().unwrap().as_bytes()).collect();
            prop_assert_eq!(again, vec![*r]);
        }
        let mut q = RequestDecoder::new();
        let _ = chunked(&bytes, &cuts, |ch| q.feed(ch).collect::<Vec<_>>());
    }

    #[test]
    fn stargazer_printable_noise(s in "[~`|^!$*#@0-9A-Za-z+.-]{0,300}") {
        // Noise made of the protocol's own characters: the densest way to hit parser edges.
        let mut d = ReplyDecoder::new();
        let n = d.feed(s.as_bytes()).count() as u64;
        prop_assert_eq!(n, d.stats().frames);
    }

    #[test]
    fn capture_reader_never_panics(mut bytes in prop::collection::vec(any::<u8>(), 0..600), valid_header in any::<bool>()) {
        if valid_header {
            let h = apprentice_protocol::capture::format::encode_header(0);
            bytes.splice(0..0, h);
        }
        if let Ok(mut r) = Reader::new(&bytes[..]) {
            let mut total = apprentice_protocol::capture::HEADER_LEN;
            loop {
                match r.next_record() {
                    Ok(Some(rec)) => total += 12 + rec.data.len(),
                    Ok(None) => { prop_assert_eq!(total, bytes.len()); break }
                    Err(_) => break,
                }
            }
        }
    }

    #[test]
    fn twist_conversion_inverts(v in -0.7f64..0.7, omega in -3.1f64..3.1) {
        // The firmware takes integer mm/s and mm: the round trip is exact up to that rounding,
        // and the tolerance is derived from it case by case.
        let cmd = BaseControl::from_twist(v, omega);
        let (v2, w2) = cmd.to_twist();
        let (tv, tw) = match cmd.radius {
            0 => (0.5e-3 + 1e-9, 1e-4),
            // turn in place: sent for |R| < 1.5 mm, so |v| was below 1.5 mm · |ω|
            1 => (1.5e-3 * omega.abs() + 1e-4, 0.5 / 115.0 + 1e-9),
            r => {
                let r = f64::from(r).abs();
                let saturated = r >= 32_767.0;
                // outer lever |R| + 115 mm, known to ±0.5 mm (or far less when saturated)
                let lever = r + 115.0 - 0.5;
                let tw = if saturated { 0.7 * 1000.0 / r } else { (0.5 + 0.5 * omega.abs()) / lever + 1e-9 };
                (((tw * r) + 0.5 * omega.abs()) / 1000.0 + 1e-9, tw)
            }
        };
        prop_assert!((v2 - v).abs() <= tv, "v {} -> {:?} -> {} (tol {})", v, cmd, v2, tv);
        prop_assert!((w2 - omega).abs() <= tw, "omega {} -> {:?} -> {} (tol {})", omega, cmd, w2, tw);
    }

    #[test]
    fn odometry_across_the_wrap(start in any::<u16>(), steps in prop::collection::vec(-1500i32..1500, 1..200)) {
        // Straight motion: both wheels move alike; the pose is the unwrapped sum of the steps.
        let mut odo = Odometry::new();
        let mut ticks = i64::from(start);
        odo.update(start, start, Some(0.0));
        for s in &steps {
            ticks += i64::from(*s);
            let raw = ticks.rem_euclid(65_536) as u16;
            odo.update(raw, raw, Some(0.0));
        }
        let expected = (ticks - i64::from(start)) as f64 * M_PER_TICK;
        prop_assert!((odo.pose().x - expected).abs() < 1e-9);
    }
}
