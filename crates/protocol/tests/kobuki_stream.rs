//! The Kobuki decoder on synthetic streams: every split point, garbage, back-to-back frames, bad
//! checksums with a real header inside, lone `AA`, malformed walks, unknown IDs, truncated tails.

mod common;

use apprentice_protocol::kobuki::{
    BasicSensor, Command, CommandDecoder, DockingIr, Feedback, FeedbackDecoder, FrameWriter,
    Inertial, checksum,
};
use common::{Rng, decode_chunked, real_kobuki_frame};

/// A stream frame whose timestamp is `k`, so frames are told apart.
fn frame(k: u16) -> Vec<u8> {
    let mut raw = real_kobuki_frame();
    raw[5..7].copy_from_slice(&k.to_le_bytes());
    let cs = checksum(&raw[2..raw.len() - 1]);
    *raw.last_mut().unwrap() = cs;
    raw
}

fn timestamps(frames: &[Feedback]) -> Vec<u16> {
    frames
        .iter()
        .map(|f| f.basic.unwrap().timestamp_ms)
        .collect()
}

fn assert_conserved(d: &FeedbackDecoder, input_len: usize) {
    let s = d.stats();
    assert_eq!(
        s.frame_bytes + s.skipped_bytes + d.pending() as u64,
        input_len as u64,
        "{s:?}"
    );
}

#[test]
fn every_split_point_of_a_frame() {
    let f = frame(7);
    for cut in 0..=f.len() {
        let mut d = FeedbackDecoder::new();
        let mut got: Vec<_> = d.feed(&f[..cut]).collect();
        assert!(got.is_empty() || cut == f.len());
        got.extend(d.feed(&f[cut..]));
        assert_eq!(timestamps(&got), vec![7], "cut at {cut}");
        assert_eq!(d.stats().skipped_bytes, 0);
    }
}

#[test]
fn every_pair_of_split_points_across_two_frames() {
    let stream: Vec<u8> = [frame(1), frame(2)].concat();
    for a in 0..=stream.len() {
        for b in a..=stream.len() {
            let mut d = FeedbackDecoder::new();
            let mut got: Vec<_> = d.feed(&stream[..a]).collect();
            got.extend(d.feed(&stream[a..b]));
            got.extend(d.feed(&stream[b..]));
            assert_eq!(timestamps(&got), vec![1, 2], "cuts at {a}, {b}");
        }
    }
}

#[test]
fn one_byte_at_a_time() {
    let stream: Vec<u8> = (0..20).flat_map(frame).collect();
    let (got, d) = decode_chunked(&stream, &[1]);
    assert_eq!(timestamps(&got), (0..20).collect::<Vec<_>>());
    assert_conserved(&d, stream.len());
}

#[test]
fn back_to_back_frames() {
    let stream: Vec<u8> = (0..500).flat_map(frame).collect();
    let (got, d) = decode_chunked(&stream, &[4096]);
    assert_eq!(got.len(), 500);
    assert_eq!(d.stats().frames, 500);
    assert_eq!(d.stats().skipped_bytes, 0);
    assert_eq!(d.stats().bad_checksum, 0);
}

#[test]
fn garbage_before_between_and_after() {
    let mut rng = Rng(0x5EED);
    let mut stream = Vec::new();
    let mut garbage_len = 0;
    for k in 0..50 {
        // garbage without 0xAA: it can never start a candidate, so the count is exact
        for _ in 0..rng.below(40) {
            let b = rng.byte();
            stream.push(if b == 0xAA { 0xAB } else { b });
            garbage_len += 1;
        }
        stream.extend(frame(k));
    }
    stream.extend_from_slice(&[0x01, 0x02, 0x55, 0x4D]);
    garbage_len += 4;
    for chunks in [&[1usize][..], &[7, 13, 64], &[4096]] {
        let (got, d) = decode_chunked(&stream, chunks);
        assert_eq!(timestamps(&got), (0..50).collect::<Vec<_>>());
        assert_eq!(d.stats().skipped_bytes, garbage_len as u64);
        assert_conserved(&d, stream.len());
    }
}

#[test]
fn garbage_full_of_false_headers() {
    // Garbage made of header bytes and plausible LENs: many false candidates, each rejected and
    // rescanned. Every real frame must still come out, in order.
    let mut rng = Rng(0xFA15E);
    let pieces: [&[u8]; 6] = [
        &[0xAA],
        &[0xAA, 0x55],
        &[0xAA, 0x55, 0x4D],
        &[0xAA, 0x55, 0x03, 0x01],
        &[0x55],
        &[0x4D, 0x01, 0x0F],
    ];
    let mut stream = Vec::new();
    for k in 0..100 {
        for _ in 0..rng.below(6) {
            stream.extend_from_slice(pieces[rng.below(pieces.len())]);
        }
        stream.extend(frame(k));
    }
    let (got, d) = decode_chunked(&stream, &[1, 3, 50, 200]);
    assert_eq!(timestamps(&got), (0..100).collect::<Vec<_>>());
    assert!(d.stats().bad_checksum + d.stats().malformed > 0);
    assert_conserved(&d, stream.len());
}

#[test]
fn bad_checksum_with_a_real_header_inside() {
    // A false header claiming LEN 0x4D directly before a real frame: the candidate's 81 bytes end
    // inside the real frame (its walk or its checksum fails); the real frame must be found.
    let mut stream = vec![0xAA, 0x55, 0x4D, 0x01, 0x0F];
    stream.extend(frame(42));
    let (got, d) = decode_chunked(&stream, &[stream.len()]);
    assert_eq!(timestamps(&got), vec![42]);
    assert_eq!(d.stats().bad_checksum + d.stats().malformed, 1);
    assert_eq!(d.stats().skipped_bytes, 5);

    // A candidate with a consistent walk (one 81-byte sub-payload holding a whole real frame) and
    // a wrong checksum: the checksum path must rescan it and find the frame.
    let real = frame(43);
    let mut stream = vec![0xAA, 0x55, 83, 0x30, 81];
    stream.extend_from_slice(&real);
    stream.push(0x00); // wrong checksum
    stream.extend(frame(44));
    for chunks in [&[stream.len()][..], &[1], &[17, 5]] {
        let (got, d) = decode_chunked(&stream, chunks);
        assert_eq!(timestamps(&got), vec![43, 44]);
        assert_eq!((d.stats().bad_checksum, d.stats().malformed), (1, 0));
        assert_eq!(d.stats().skipped_bytes, 6);
    }

    // A real frame with one corrupted payload byte, followed by a real frame: exactly one lost.
    let mut bad = frame(1);
    bad[40] ^= 0x10;
    let stream = [bad, frame(2)].concat();
    let (got, d) = decode_chunked(&stream, &[9]);
    assert_eq!(timestamps(&got), vec![2]);
    assert_eq!(d.stats().bad_checksum, 1);
}

#[test]
fn a_bit_flip_anywhere_loses_only_that_frame() {
    let clean = frame(5);
    for pos in 0..clean.len() {
        for bit in 0..8 {
            let mut bad = clean.clone();
            bad[pos] ^= 1 << bit;
            let stream = [frame(4), bad, frame(6), frame(7)].concat();
            let (got, d) = decode_chunked(&stream, &[stream.len()]);
            assert_eq!(
                timestamps(&got),
                vec![4, 6, 7],
                "flip bit {bit} of byte {pos}: {:?}",
                d.stats()
            );
            assert_conserved(&d, stream.len());
        }
    }
}

#[test]
fn lone_aa_before_a_real_header() {
    for prefix in [
        &[0xAA][..],
        &[0xAA, 0xAA],
        &[0xAA, 0x00],
        &[0xAA, 0x55, 0x00],
        &[0xAA, 0x55, 0x02],
    ] {
        let stream = [prefix, &frame(3)[..]].concat();
        for chunk in [1, 2, stream.len()] {
            let (got, d) = decode_chunked(&stream, &[chunk]);
            assert_eq!(
                timestamps(&got),
                vec![3],
                "prefix {prefix:02X?} chunk {chunk}"
            );
            assert_eq!(d.stats().skipped_bytes, prefix.len() as u64);
        }
    }
}

#[test]
fn truncated_tail_is_kept_then_completed() {
    let f = frame(9);
    let mut d = FeedbackDecoder::new();
    let stream = [frame(8), f[..40].to_vec()].concat();
    assert_eq!(timestamps(&d.feed(&stream).collect::<Vec<_>>()), vec![8]);
    assert_eq!(d.pending(), 40);
    assert_eq!(timestamps(&d.feed(&f[40..]).collect::<Vec<_>>()), vec![9]);
    assert_eq!(d.pending(), 0);
    // A tail that never completes is still pending, not counted as a frame or lost silently.
    let _ = d.feed(&f[..3]).count();
    assert_eq!(d.pending(), 3);
    d.reset();
    assert_eq!(d.pending(), 0);
    assert_eq!(d.stats().skipped_bytes, 3);
}

fn build(subs: &[(u8, &[u8])]) -> Vec<u8> {
    let mut buf = [0u8; 300];
    let mut w = FrameWriter::new(&mut buf);
    for (id, data) in subs {
        w.sub_payload(*id, data);
    }
    let n = w.finish().unwrap();
    buf[..n].to_vec()
}

#[test]
fn malformed_walk_is_counted_and_rescanned() {
    // A checksum-valid frame whose last sub-payload claims more bytes than the payload has.
    let mut bad = build(&[(3, &[1, 2, 3]), (4, &[0; 3])]);
    bad[9] = 9; // SLEN of the second sub-payload: 9 > 3 remaining
    let n = bad.len();
    bad[n - 1] = checksum(&bad[2..n - 1]);
    let stream = [bad, frame(11)].concat();
    let (got, d) = decode_chunked(&stream, &[stream.len()]);
    assert_eq!(timestamps(&got), vec![11]);
    assert_eq!(d.stats().malformed, 1);
    assert_eq!(d.stats().bad_checksum, 0);

    // A walk that stops one byte short of the checksum.
    let mut short = build(&[(3, &[1, 2, 3])]);
    short.insert(8, 0x00);
    short[2] += 1;
    let n = short.len();
    short[n - 1] = checksum(&short[2..n - 1]);
    let (got, d) = decode_chunked(&short, &[short.len()]);
    assert!(got.is_empty());
    assert_eq!(d.stats().malformed, 1);
}

#[test]
fn a_real_frame_inside_a_malformed_frame_is_found() {
    // LEN 0x59 = 2 + 1 + 81 + 5: the payload holds a whole real frame, but the walk is broken.
    let real = frame(13);
    let mut payload = vec![0x30, 0x01, 0x00];
    payload.extend_from_slice(&real);
    payload.push(0x00);
    let mut bad = vec![0xAA, 0x55, payload.len() as u8];
    bad.extend_from_slice(&payload);
    bad.push(checksum(&bad[2..]));
    let (got, d) = decode_chunked(&bad, &[bad.len()]);
    assert_eq!(timestamps(&got), vec![13]);
    assert_eq!(d.stats().malformed, 1);
}

#[test]
fn unknown_ids_and_bad_lengths_are_skipped() {
    let basic = BasicSensor {
        timestamp_ms: 77,
        ..Default::default()
    };
    let mut bytes = [0u8; 64];
    let mut w = FrameWriter::new(&mut bytes);
    w.sub_payload(0x30, &[9, 9, 9, 9]);
    basic.write(&mut w);
    w.sub_payload(4, &[1, 2, 3]); // inertial with SLEN 3: bad length
    DockingIr {
        right: 1,
        central: 2,
        left: 3,
    }
    .write(&mut w);
    w.sub_payload(0xFE, &[]);
    let n = w.finish().unwrap();
    let (got, d) = decode_chunked(&bytes[..n], &[n]);
    assert_eq!(got.len(), 1);
    assert_eq!(got[0].basic, Some(basic));
    assert_eq!(got[0].inertial, None::<Inertial>);
    assert_eq!(
        got[0].docking_ir,
        Some(DockingIr {
            right: 1,
            central: 2,
            left: 3
        })
    );
    assert_eq!(d.stats().unknown_subpayloads, 2);
    assert_eq!(d.stats().bad_subpayloads, 1);
}

#[test]
fn feedback_with_three_gyro_samples_is_87_bytes() {
    let mut fb = common::decode_chunked(&frame(1), &[81]).0[0];
    fb.gyro = apprentice_protocol::kobuki::RawGyro::new(3, &[[1, 2, 3], [4, 5, 6], [-7, -8, -9]]);
    let f = fb.to_frame().unwrap();
    assert_eq!(f.len(), 87);
    assert_eq!(f[2], 0x53);
    let (got, _) = decode_chunked(&f, &[5]);
    assert_eq!(got, vec![fb]);
}

#[test]
fn command_decoder_yields_each_command_of_a_frame() {
    use apprentice_protocol::kobuki::{BaseControl, GpOutput, Led, Sound};
    let cmds = [
        Command::BaseControl(BaseControl {
            speed: -50,
            radius: 1,
        }),
        Command::Sound(Sound::from_hz(880.0, 50)),
        Command::GpOutput(GpOutput::default().with_led1(Led::Green)),
    ];
    let mut stream = vec![0x00, 0xAA];
    stream.extend_from_slice(Command::frame_of(&cmds).unwrap().as_bytes());
    stream.extend_from_slice(Command::GetControllerGain.to_frame().as_bytes());
    stream.extend_from_slice(&build(&[(0x40, &[1, 2]), (1, &[1, 2, 3])])); // unknown + bad length
    let mut d = CommandDecoder::new();
    let mut got = Vec::new();
    for b in &stream {
        got.extend(d.feed(std::slice::from_ref(b)));
    }
    assert_eq!(got, [&cmds[..], &[Command::GetControllerGain]].concat());
    let s = d.stats();
    assert_eq!(
        (
            s.frames,
            s.unknown_subpayloads,
            s.bad_subpayloads,
            s.skipped_bytes
        ),
        (3, 1, 1, 2)
    );
}

#[test]
fn finish_recovers_frames_held_by_a_false_header_at_the_end() {
    // A false header whose walk stays consistent for a while (one sub-payload claiming 0xF0
    // bytes), then two real frames, then the end of the file: without `finish` both would stay
    // pending behind the candidate.
    let mut stream = vec![0xAA, 0x55, 0xF2, 0x01, 0xF0];
    stream.extend(frame(1));
    stream.extend(frame(2));
    let mut d = FeedbackDecoder::new();
    assert!(d.feed(&stream).next().is_none());
    let mut got = Vec::new();
    while let Some(fb) = d.finish() {
        got.push(fb);
    }
    assert_eq!(timestamps(&got), vec![1, 2]);
    let s = d.stats();
    assert_eq!((s.truncated, s.skipped_bytes, d.pending()), (1, 5, 0));
}

#[test]
fn a_valid_frame_of_only_unknown_sub_payloads_is_still_a_frame() {
    // Evidence of a live stream even if nothing in it is understood: delivered empty, counted.
    let f = build(&[(0x30, &[1, 2, 3]), (0x31, &[])]);
    let (got, d) = decode_chunked(&f, &[f.len()]);
    assert_eq!(got, vec![Feedback::default()]);
    assert_eq!((d.stats().frames, d.stats().unknown_subpayloads), (1, 2));
}
