//! The StarGazer sentences of the vectors decode to the reference's values and re-encode byte
//! for byte.

mod common;

use apprentice_protocol::stargazer::{
    Centi, DeadZoneSpelling, Dialect, Landmark, Mode, Pose, Reply, ReplyDecoder,
};

fn lm(id: u32, a: i32, x: i32, y: i32, z: Option<i32>) -> Landmark {
    Landmark {
        id,
        angle_deg: Centi(a),
        x_cm: Centi(x),
        y_cm: Centi(y),
        z_cm: z.map(Centi),
    }
}

fn pose(dialect: Dialect, first: Landmark, second: Option<Landmark>) -> Reply {
    Reply::Pose(Pose {
        dialect,
        first,
        second,
    })
}

fn ack(name: &str, value: Option<&str>) -> Reply {
    Reply::Ack {
        name: apprentice_protocol::stargazer::Name::name(name).unwrap(),
        value: value.map(|v| apprentice_protocol::stargazer::Value::value(v).unwrap()),
    }
}

fn expected() -> Vec<Reply> {
    use Dialect::*;
    vec![
        pose(Count, lm(24610, -370, 2296, 9873, Some(21609)), None),
        pose(
            Count,
            lm(24610, -6520, 2218, 7731, Some(20955)),
            Some(lm(24594, -6666, 2279, -9434, Some(21063))),
        ),
        pose(Count, lm(24706, -9661, -4813, -2135, Some(22164)), None),
        pose(
            Count,
            lm(24706, -9628, -4890, -2113, Some(22050)),
            Some(lm(24594, -9427, 10158, -1780, Some(23071))),
        ),
        pose(Count, lm(48, -17591, 9874, 710, Some(18239)), None),
        pose(
            Count,
            lm(48, -17667, 9838, 839, Some(18191)),
            Some(lm(370, -17841, -3705, 897, Some(17951))),
        ),
        pose(
            ModeLetter(Mode::Normal),
            lm(534, 17516, -366, -3358, Some(20033)),
            None,
        ),
        pose(
            ModeLetter(Mode::HeightCalc),
            lm(2, 15012, -3312, 1200, Some(24000)),
            None,
        ),
        pose(
            ModeLetter(Mode::MapBuilding),
            lm(2, -16574, -3312, 1200, Some(24000)),
            None,
        ),
        Reply::DeadZone(DeadZoneSpelling::Compact),
        Reply::Message {
            name: apprentice_protocol::stargazer::Name::name("MAPID").unwrap(),
            value: Some(apprentice_protocol::stargazer::Value::value("32").unwrap()),
        },
        ack("IDNum", Some("8")),
        ack("SetEnd", None),
        ack("ParameterUpdate", None),
    ]
}

#[test]
fn vectors_decode_to_reference_values() {
    let lines = common::stargazer_vectors();
    assert_eq!(lines.len(), expected().len());
    for (line, want) in lines.iter().zip(expected()) {
        let mut d = ReplyDecoder::new();
        let got: Vec<_> = d.feed(line.as_bytes()).collect();
        assert_eq!(got, vec![want], "{line}");
        assert_eq!(d.stats().skipped_bytes, 0, "{line}");
    }
}

#[test]
fn vectors_reencode_byte_for_byte() {
    for line in common::stargazer_vectors() {
        let mut d = ReplyDecoder::new();
        let reply = d.feed(line.as_bytes()).next().unwrap();
        assert_eq!(reply.to_sentence().unwrap().as_str(), line);
    }
}

#[test]
fn details_the_reference_calls_out() {
    let mut d = ReplyDecoder::new();
    let all: Vec<_> = d
        .feed(common::stargazer_vectors().concat().as_bytes())
        .collect();
    // `~^148|…` is landmark 48 (count 1), not 148.
    let Reply::Pose(p) = all[4] else { panic!() };
    assert_eq!(
        (p.dialect, p.first.id, p.landmarks().count()),
        (Dialect::Count, 48, 1)
    );
    assert_eq!(p.mode(), None);
    // Two landmarks: 48 and 370.
    let Reply::Pose(p) = all[5] else { panic!() };
    assert_eq!(
        p.landmarks().map(|l| l.id).collect::<Vec<_>>(),
        vec![48, 370]
    );
    assert_eq!(all[10].map_id(), Some(32));
    assert!(all[13].is_parameter_update());
}

#[test]
fn oldest_dialect_and_spaced_dead_zone() {
    let mut d = ReplyDecoder::new();
    let got: Vec<_> = d
        .feed(b"~^I+150.23|-33.12|+12.00|64`~*Dead zone`~^Z+150.12|-33.12|+12.00|2`")
        .collect();
    assert_eq!(
        got,
        vec![
            pose(
                Dialect::IdLast(Mode::Normal),
                lm(64, 15023, -3312, 1200, None),
                None
            ),
            Reply::DeadZone(DeadZoneSpelling::Spaced),
            pose(
                Dialect::IdLast(Mode::HeightCalc),
                lm(2, 15012, -3312, 1200, None),
                None
            ),
        ]
    );
    for r in &got {
        let mut again = ReplyDecoder::new();
        assert_eq!(
            again
                .feed(r.to_sentence().unwrap().as_bytes())
                .collect::<Vec<_>>(),
            vec![*r]
        );
    }
    assert_eq!(
        got[0].to_sentence().unwrap().as_str(),
        "~^I+150.23|-33.12|+12.00|64`"
    );
}
