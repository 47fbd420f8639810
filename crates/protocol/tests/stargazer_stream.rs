//! The StarGazer decoder on synthetic streams: garbage, non-printable bytes, over-long and
//! interrupted sentences, every split point.

mod common;

use apprentice_protocol::stargazer::{Reply, ReplyDecoder, Request, RequestDecoder};
use common::Rng;

fn vectors_stream() -> Vec<u8> {
    common::stargazer_vectors().concat().into_bytes()
}

fn decode(input: &[u8], chunk: usize) -> (Vec<Reply>, ReplyDecoder) {
    let mut d = ReplyDecoder::new();
    let got = input
        .chunks(chunk.max(1))
        .flat_map(|c| d.feed(c).collect::<Vec<_>>())
        .collect();
    (got, d)
}

fn assert_conserved(d: &ReplyDecoder, len: usize) {
    let s = d.stats();
    assert_eq!(
        s.frame_bytes + s.skipped_bytes + d.pending() as u64,
        len as u64,
        "{s:?}"
    );
}

#[test]
fn every_split_point_of_the_vector_stream() {
    let stream = vectors_stream();
    let (whole, _) = decode(&stream, stream.len());
    assert_eq!(whole.len(), 14);
    for cut in 0..=stream.len() {
        let mut d = ReplyDecoder::new();
        let mut got: Vec<_> = d.feed(&stream[..cut]).collect();
        got.extend(d.feed(&stream[cut..]));
        assert_eq!(got, whole, "cut at {cut}");
    }
    let (bytewise, d) = decode(&stream, 1);
    assert_eq!(bytewise, whole);
    assert_conserved(&d, stream.len());
}

#[test]
fn garbage_between_sentences() {
    let mut rng = Rng(77);
    let lines = common::stargazer_vectors();
    let mut stream = Vec::new();
    let mut garbage = 0u64;
    for l in &lines {
        for _ in 0..rng.below(20) {
            let b = rng.byte();
            // anything but the start character: printable, control and high bytes alike
            stream.push(if b == b'~' { b'x' } else { b });
            garbage += 1;
        }
        stream.extend_from_slice(l.as_bytes());
    }
    stream.extend_from_slice(b"\r\n\xff");
    garbage += 3;
    for chunk in [1, 5, 64, stream.len()] {
        let (got, d) = decode(&stream, chunk);
        assert_eq!(got.len(), lines.len(), "chunk {chunk}");
        assert_eq!(d.stats().skipped_bytes, garbage);
        assert_conserved(&d, stream.len());
    }
}

#[test]
fn broken_sentences_are_dropped_and_counted() {
    let good = "~*DeadZone`";
    let cases: [(&[u8], &str); 6] = [
        (b"~^148|-175.91|+9", "interrupted"), // then a new `~`
        (b"~^148|-175.91\x00|+98.74`", "non_printable"), // NUL inside
        (b"~^148|-175.91\xc3\xa9|+98.74`", "non_printable"), // UTF-8 inside
        (b"~^148|-175.91|+98.74|+7.10`", "unparseable"), // 4 fields for count 1
        (b"~`", "unparseable"),
        (b"~#CalcStart`", "unparseable"), // a host sentence in the sensor's stream
    ];
    for (bad, what) in cases {
        let stream = [bad, good.as_bytes(), bad, good.as_bytes()].concat();
        for chunk in [1, 3, stream.len()] {
            let (got, d) = decode(&stream, chunk);
            assert_eq!(got.len(), 2, "{what} chunk {chunk}");
            let s = d.stats();
            let n = match what {
                "interrupted" => s.interrupted,
                "non_printable" => s.non_printable,
                _ => s.unparseable,
            };
            assert_eq!(n, 2, "{what}: {s:?}");
            assert_eq!(s.malformed, 2, "{what}");
            assert_conserved(&d, stream.len());
        }
    }
}

#[test]
fn over_long_sentence_then_recovery() {
    let mut stream = b"~^1".to_vec();
    stream.extend(std::iter::repeat_n(b'9', 300));
    stream.extend_from_slice(b"|1|2|3|4`~*DeadZone`");
    let (got, d) = decode(&stream, 7);
    assert_eq!(got.len(), 1);
    assert_eq!(d.stats().overlong, 1);
    assert_conserved(&d, stream.len());
}

#[test]
fn truncated_tail_is_pending_then_dropped_by_finish() {
    let mut d = ReplyDecoder::new();
    assert_eq!(d.feed(b"~*DeadZone`~^148|-17").count(), 1);
    assert_eq!(d.pending(), 9);
    assert_eq!(d.finish(), None);
    assert_eq!(d.pending(), 0);
    assert_eq!(d.stats().skipped_bytes, 9);
}

#[test]
fn host_side_requests_decode_on_the_device_side() {
    let reqs = [
        Request::CALC_STOP,
        Request::write("MarkHeight", "2200").unwrap(),
        Request::read("MarkType").unwrap(),
        Request::SET_END,
        Request::CALC_START,
    ];
    let stream: Vec<u8> = reqs
        .iter()
        .flat_map(|r| r.to_sentence().unwrap().as_bytes().to_vec())
        .collect();
    assert_eq!(
        String::from_utf8(stream.clone()).unwrap(),
        "~#CalcStop`~#MarkHeight|2200`~@MarkType`~#SetEnd`~#CalcStart`"
    );
    let mut d = RequestDecoder::new();
    let got: Vec<_> = stream
        .chunks(1)
        .flat_map(|c| d.feed(c).collect::<Vec<_>>())
        .collect();
    assert_eq!(got, reqs);
    // The device answers with the echo.
    assert_eq!(
        reqs[1].ack().to_sentence().unwrap().as_str(),
        "~!MarkHeight|2200`"
    );
    assert_eq!(reqs[2].ack().to_sentence().unwrap().as_str(), "~!MarkType`");
    let mut d = RequestDecoder::new();
    assert_eq!(d.feed(b"~@A|1`~!X`~#`").count(), 0);
    assert_eq!(d.stats().malformed, 3);
}
