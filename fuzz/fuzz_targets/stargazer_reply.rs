//! The StarGazer reply decoder on arbitrary bytes: never panics, chunking does not matter, every
//! byte is accounted for, and every decoded sentence re-encodes to itself.
#![no_main]

use apprentice_protocol::stargazer::{Reply, ReplyDecoder};
use libfuzzer_sys::fuzz_target;

fn decode(data: &[u8], chunk: usize) -> (Vec<Reply>, ReplyDecoder) {
    let mut d = ReplyDecoder::new();
    let mut out = Vec::new();
    for c in data.chunks(chunk.max(1)) {
        out.extend(d.feed(c));
    }
    (out, d)
}

fuzz_target!(|input: &[u8]| {
    let Some((&first, data)) = input.split_first() else {
        return;
    };
    let (whole, d) = decode(data, data.len());
    let (chunked, dc) = decode(data, usize::from(first % 41) + 1);
    assert_eq!(whole, chunked);
    assert_eq!(d.stats(), dc.stats());
    let s = d.stats();
    assert_eq!(
        s.frame_bytes + s.skipped_bytes + d.pending() as u64,
        data.len() as u64
    );
    for r in &whole {
        let s = r.to_sentence().expect("a decoded sentence formats");
        assert_eq!(decode(s.as_bytes(), 1).0, vec![*r]);
    }
});
