//! The Kobuki feedback decoder on arbitrary bytes: never panics, the first byte picks a chunking
//! that must give the same frames as one piece, every byte is accounted for, and every decoded
//! non-empty frame re-encodes to bytes that decode to the same frame.
#![no_main]

use apprentice_protocol::kobuki::{Feedback, FeedbackDecoder};
use libfuzzer_sys::fuzz_target;

fn decode(data: &[u8], chunk: usize) -> (Vec<Feedback>, FeedbackDecoder) {
    let mut d = FeedbackDecoder::new();
    let mut frames = Vec::new();
    for c in data.chunks(chunk.max(1)) {
        frames.extend(d.feed(c));
    }
    while let Some(f) = d.finish() {
        frames.push(f);
    }
    (frames, d)
}

fuzz_target!(|input: &[u8]| {
    let Some((&first, data)) = input.split_first() else {
        return;
    };
    let (whole, d) = decode(data, data.len());
    let (chunked, dc) = decode(data, usize::from(first % 97) + 1);
    assert_eq!(whole, chunked);
    assert_eq!(d.stats(), dc.stats());
    let s = d.stats();
    assert_eq!(s.frame_bytes + s.skipped_bytes, data.len() as u64);
    for f in &whole {
        // A valid frame of only unknown or mis-sized sub-payloads decodes to an empty feedback,
        // which has nothing to re-encode.
        if *f == Feedback::default() {
            continue;
        }
        let bytes = f.to_frame().expect("a non-empty feedback fits one frame");
        let (again, _) = decode(bytes.as_bytes(), bytes.len());
        assert_eq!(again, vec![*f]);
    }
});
