//! Helpers shared by the integration tests.
#![allow(dead_code)]

use apprentice_protocol::kobuki::{Feedback, FeedbackDecoder};

/// The real 81-byte Kobuki frame of `vectors/kobuki-real-frame.hex`.
pub fn real_kobuki_frame() -> Vec<u8> {
    let text = include_str!("../vectors/kobuki-real-frame.hex");
    text.split_whitespace()
        .map(|h| u8::from_str_radix(h, 16).unwrap())
        .collect()
}

/// The StarGazer sentences of `vectors/stargazer-frames.txt`.
pub fn stargazer_vectors() -> Vec<&'static str> {
    include_str!("../vectors/stargazer-frames.txt")
        .lines()
        .filter(|l| !l.trim().is_empty())
        .collect()
}

/// Decodes `input` delivered in the given chunk sizes (cycled), returning every frame.
pub fn decode_chunked(input: &[u8], chunks: &[usize]) -> (Vec<Feedback>, FeedbackDecoder) {
    let mut d = FeedbackDecoder::new();
    let mut out = Vec::new();
    let mut rest = input;
    let mut k = 0;
    while !rest.is_empty() {
        let n = chunks[k % chunks.len()].clamp(1, rest.len());
        k += 1;
        let (chunk, tail) = rest.split_at(n);
        out.extend(d.feed(chunk));
        rest = tail;
    }
    (out, d)
}

/// A small deterministic generator (xorshift64*), so tests need no RNG crate.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    pub fn byte(&mut self) -> u8 {
        (self.next_u64() >> 56) as u8
    }

    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}
