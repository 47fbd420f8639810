//! The StarGazer request decoder (device side) on arbitrary bytes: never panics, chunking does
//! not matter, and every request re-encodes to itself.
#![no_main]

use apprentice_protocol::stargazer::{Request, RequestDecoder};
use libfuzzer_sys::fuzz_target;

fn decode(data: &[u8], chunk: usize) -> Vec<Request> {
    let mut d = RequestDecoder::new();
    let mut out = Vec::new();
    for c in data.chunks(chunk.max(1)) {
        out.extend(d.feed(c));
    }
    out
}

fuzz_target!(|input: &[u8]| {
    let Some((&first, data)) = input.split_first() else {
        return;
    };
    let whole = decode(data, data.len());
    assert_eq!(whole, decode(data, usize::from(first % 13) + 1));
    for r in &whole {
        assert_eq!(
            decode(r.to_sentence().expect("formats").as_bytes(), 1),
            vec![*r]
        );
    }
});
