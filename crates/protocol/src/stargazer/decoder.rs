//! Streaming decoders: the sensor's bytes → [`Reply`]s (host side), the host's bytes →
//! [`Request`]s (simulated sensor). Both sit on the same [`Framer`].

use super::framer::{Framer, FramerStats};
use super::reply::{ParseError, Reply};
use super::request::Request;

/// Decoder counters. `frames`, `malformed` and `skipped_bytes` are the `apprentice decode`
/// summary (the StarGazer has no checksum, so there is no bad-checksum count).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Sentences decoded.
    pub frames: u64,
    /// Sentences dropped, for any of the reasons below.
    pub malformed: u64,
    /// Bytes not part of a decoded sentence.
    pub skipped_bytes: u64,
    /// Bytes of decoded sentences.
    pub frame_bytes: u64,
    /// Dropped: cut short by a new `~`.
    pub interrupted: u64,
    /// Dropped: longer than the limit.
    pub overlong: u64,
    /// Dropped: a byte that is not printable ASCII.
    pub non_printable: u64,
    /// Dropped: framed, but the content did not decode (or `~``).
    pub unparseable: u64,
}

/// Sentence-level counters shared by both decoders.
#[derive(Clone, Copy, Debug, Default)]
struct Tally {
    unparseable: u64,
    unparseable_bytes: u64,
}

impl Tally {
    fn stats(&self, f: FramerStats) -> Stats {
        let unparseable = self.unparseable + f.empty;
        Stats {
            frames: f.sentences - self.unparseable,
            malformed: f.interrupted + f.overlong + f.non_printable + unparseable,
            skipped_bytes: f.skipped_bytes + self.unparseable_bytes,
            frame_bytes: f.sentence_bytes - self.unparseable_bytes,
            interrupted: f.interrupted,
            overlong: f.overlong,
            non_printable: f.non_printable,
            unparseable,
        }
    }
}

macro_rules! sentence_decoder {
    ($(#[$meta:meta])* $name:ident, $item:ty, $iter:ident) => {
        $(#[$meta])*
        #[derive(Clone, Debug, Default)]
        pub struct $name {
            framer: Framer,
            tally: Tally,
            last_error: Option<ParseError>,
        }

        impl $name {
            /// A decoder outside any sentence.
            pub const fn new() -> Self {
                $name {
                    framer: Framer::new(),
                    tally: Tally { unparseable: 0, unparseable_bytes: 0 },
                    last_error: None,
                }
            }

            /// Consumes bytes from the front of `input` up to and including the next sentence
            /// that decodes, and returns it; `None` once `input` is used up.
            pub fn poll(&mut self, input: &mut &[u8]) -> Option<$item> {
                loop {
                    let s = self.framer.poll(input)?;
                    match <$item>::parse(s.kind, s.body) {
                        Ok(item) => return Some(item),
                        Err(e) => {
                            self.tally.unparseable += 1;
                            self.tally.unparseable_bytes += (s.body.len() + 3) as u64;
                            self.last_error = Some(e);
                        }
                    }
                }
            }

            /// At the end of a finite input: drops an unterminated sentence (counted as
            /// skipped). A sentence cannot hide inside another (a `~` restarts), so nothing is
            /// left to find; returns `None`, for symmetry with the Kobuki decoders.
            pub fn finish(&mut self) -> Option<$item> {
                self.framer.reset();
                None
            }

            /// All sentences completed by `input`, as an iterator (drain it).
            pub fn feed<'a>(&'a mut self, input: &'a [u8]) -> $iter<'a> {
                $iter { decoder: self, input }
            }

            /// Drops an unterminated sentence (counted as skipped); call after a reconnect.
            pub fn reset(&mut self) {
                self.framer.reset();
            }

            /// Bytes held of an unterminated sentence.
            pub fn pending(&self) -> usize {
                self.framer.pending()
            }

            /// Why the last framed sentence that failed to decode failed.
            pub fn last_error(&self) -> Option<ParseError> {
                self.last_error
            }

            /// Counters since creation.
            pub fn stats(&self) -> Stats {
                self.tally.stats(self.framer.stats())
            }
        }

        /// Iterator over the sentences completed by one chunk.
        #[must_use = "sentences are decoded only while the iterator is driven"]
        pub struct $iter<'a> {
            decoder: &'a mut $name,
            input: &'a [u8],
        }

        impl Iterator for $iter<'_> {
            type Item = $item;

            fn next(&mut self) -> Option<$item> {
                self.decoder.poll(&mut self.input)
            }
        }
    };
}

sentence_decoder! {
    /// Host side: the sensor's byte stream → [`Reply`]s. No allocation.
    ReplyDecoder, Reply, Replies
}

sentence_decoder! {
    /// Device side: the host's byte stream → [`Request`]s, for the simulated sensor.
    RequestDecoder, Request, Requests
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_unparseable_as_malformed_and_skipped() {
        let mut d = ReplyDecoder::new();
        let input = b"~^bad`~*DeadZone`~`";
        let got: Vec<_> = d.feed(input).collect();
        assert_eq!(got.len(), 1);
        let s = d.stats();
        assert_eq!((s.frames, s.malformed, s.unparseable), (1, 2, 2));
        assert_eq!(s.skipped_bytes, 6 + 2);
        assert_eq!(s.frame_bytes + s.skipped_bytes, input.len() as u64);
        assert!(d.last_error().is_some());
    }
}
