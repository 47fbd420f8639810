//! The real Kobuki frame of the reference decodes to the reference's values and re-encodes byte
//! for byte; the field fragments of the troubleshooting page resynchronise.

mod common;

use apprentice_protocol::kobuki::{
    BaseControl, ChargeState, CliffAdc, Command, Current, DockingIr, Feedback, FeedbackDecoder,
    SoundSequence,
};
use common::real_kobuki_frame;

fn decode_one(bytes: &[u8]) -> Feedback {
    let mut d = FeedbackDecoder::new();
    let frames: Vec<_> = d.feed(bytes).collect();
    assert_eq!(frames.len(), 1, "stats: {:?}", d.stats());
    frames[0]
}

#[test]
fn real_frame_has_81_bytes_and_a_valid_checksum() {
    let f = real_kobuki_frame();
    assert_eq!(f.len(), 81);
    assert_eq!(&f[..3], &[0xAA, 0x55, 0x4D]);
    assert_eq!(apprentice_protocol::kobuki::checksum(&f[2..]), 0);
}

#[test]
fn real_frame_decodes_to_reference_values() {
    let fb = decode_one(&real_kobuki_frame());
    let b = fb.basic.expect("basic sensor");
    assert_eq!(b.timestamp_ms, 2984);
    assert!(!b.bumper.any() && !b.cliff.any() && !b.wheel_drop.any() && !b.buttons.any());
    assert_eq!((b.left_encoder, b.right_encoder), (65532, 62447));
    assert_eq!(b.battery_dv, 157);
    assert!((b.battery_volts() - 15.7).abs() < 1e-6);
    assert_eq!(b.charger.state(), ChargeState::Discharging);
    assert_eq!((b.left_pwm, b.right_pwm, b.overcurrent.bits()), (0, 0, 0));
    let i = fb.inertial.expect("inertial");
    assert_eq!(i.angle, -6245);
    assert!((i.angle_deg() + 62.45).abs() < 1e-9);
    assert_eq!(
        fb.cliff,
        Some(CliffAdc {
            right: 1673,
            central: 1965,
            left: 1609
        })
    );
    assert_eq!(fb.current, Some(Current { left: 0, right: 0 }));
    assert_eq!(
        fb.docking_ir,
        Some(DockingIr {
            right: 0,
            central: 0,
            left: 0
        })
    );
    let g = fb.gyro.expect("raw gyro");
    assert_eq!(g.frame_id, 0xEE);
    assert_eq!(g.samples().len(), 2);
    assert_eq!(g.samples()[0], [0x002A, 0xFF92u16 as i16, 0xFFBCu16 as i16]);
    let gp = fb.gp_input.expect("gp input");
    assert_eq!(gp.analog, [4095; 4]);
    assert_eq!(gp.digital, 0);
    assert!(fb.hardware_version.is_none() && fb.udid.is_none() && fb.controller_info.is_none());
}

#[test]
fn real_frame_reencodes_byte_for_byte() {
    let raw = real_kobuki_frame();
    let fb = decode_one(&raw);
    assert_eq!(fb.to_frame().unwrap().as_bytes(), &raw[..]);
    let mut buf = [0u8; 81];
    assert_eq!(fb.encode(&mut buf), Ok(81));
    assert_eq!(&buf[..], &raw[..]);
    let mut small = [0u8; 80];
    assert!(fb.encode(&mut small).is_err());
}

/// `E1 AA 55 4D 01 0F` and `3F AA 55 4D 01 0F C0 E8 00 00 00` are the fragments a field log shows
/// when a frame is cut short and the next one follows: the cut frame's LEN swallows the start of
/// the next one. Here a frame is cut at every length and complete frames follow; all of them must
/// be found, without waiting for the end of the input (a live stream has no end).
#[test]
fn a_cut_frame_does_not_swallow_the_next() {
    let raw = real_kobuki_frame();
    let expected = decode_one(&raw);
    for cut in 1..raw.len() {
        let mut stream = vec![0xE1];
        stream.extend_from_slice(&raw[..cut]);
        for _ in 0..3 {
            stream.extend_from_slice(&raw);
        }
        let mut d = FeedbackDecoder::new();
        let frames: Vec<_> = d.feed(&stream).collect();
        assert_eq!(frames, vec![expected; 3], "cut at {cut}: {:?}", d.stats());
        assert_eq!(d.pending(), 0, "cut at {cut}");
        let s = d.stats();
        assert_eq!(
            s.skipped_bytes + s.frame_bytes,
            stream.len() as u64,
            "cut at {cut}"
        );
    }
}

/// The same at the end of a file: one complete frame after the cut, then `finish`.
#[test]
fn a_cut_frame_before_the_last_frame_of_a_file() {
    let raw = real_kobuki_frame();
    for cut in 1..raw.len() {
        let mut stream = vec![0x3F];
        stream.extend_from_slice(&raw[..cut]);
        stream.extend_from_slice(&raw);
        let mut d = FeedbackDecoder::new();
        let mut frames: Vec<_> = d.feed(&stream).collect();
        while let Some(fb) = d.finish() {
            frames.push(fb);
        }
        assert_eq!(frames.len(), 1, "cut at {cut}: {:?}", d.stats());
        assert_eq!(d.pending(), 0);
    }
}

#[test]
fn reference_command_frames() {
    let cases: [(Command, &[u8]); 4] = [
        (
            Command::BaseControl(BaseControl::STOP),
            &[0xAA, 0x55, 0x06, 0x01, 0x04, 0, 0, 0, 0, 0x03],
        ),
        (
            Command::BaseControl(BaseControl {
                speed: 100,
                radius: -100,
            }),
            &[0xAA, 0x55, 0x06, 0x01, 0x04, 0x64, 0x00, 0x9C, 0xFF, 0x04],
        ),
        (
            Command::SoundSequence(SoundSequence::On),
            &[0xAA, 0x55, 0x03, 0x04, 0x01, 0x00, 0x06],
        ),
        (
            Command::RequestExtra(apprentice_protocol::kobuki::RequestExtra::ALL),
            &[0xAA, 0x55, 0x04, 0x09, 0x02, 0x0B, 0x00, 0x04],
        ),
    ];
    for (cmd, bytes) in cases {
        assert_eq!(cmd.to_frame().as_bytes(), bytes, "{cmd:?}");
        let mut d = apprentice_protocol::kobuki::CommandDecoder::new();
        assert_eq!(d.feed(bytes).collect::<Vec<_>>(), vec![cmd]);
    }
}
