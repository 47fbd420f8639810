//! The Kobuki command decoder (device side) on arbitrary bytes: never panics, chunking does not
//! matter, and every command re-encodes to a frame that decodes to the same command.
#![no_main]

use apprentice_protocol::kobuki::{Command, CommandDecoder};
use libfuzzer_sys::fuzz_target;

fn decode(data: &[u8], chunk: usize) -> Vec<Command> {
    let mut d = CommandDecoder::new();
    let mut out = Vec::new();
    for c in data.chunks(chunk.max(1)) {
        out.extend(d.feed(c));
    }
    while let Some(c) = d.finish() {
        out.push(c);
    }
    out
}

fuzz_target!(|input: &[u8]| {
    let Some((&first, data)) = input.split_first() else {
        return;
    };
    let whole = decode(data, data.len());
    assert_eq!(whole, decode(data, usize::from(first % 31) + 1));
    for c in &whole {
        assert_eq!(decode(c.to_frame().as_bytes(), 1), vec![*c]);
    }
});
