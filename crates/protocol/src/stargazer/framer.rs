//! Finds `~…`` sentences in the StarGazer's byte stream, in any chunking.
//!
//! Rules: bytes outside a sentence are skipped; a `~` inside a sentence drops the unterminated
//! one and starts anew; a byte that is not printable ASCII, or a sentence longer than
//! [`MAX_BODY`] bytes, drops the sentence and the search resumes at the next `~`. Every dropped
//! byte is counted in `skipped_bytes`.

use super::MAX_BODY;
use super::text::is_body_byte;

/// Start of a sentence.
pub const STX: u8 = b'~';
/// End of a sentence.
pub const ETX: u8 = b'`';

/// One sentence: its type character and the body between it and `` ` ``.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sentence<'a> {
    /// The character after `~`: `^ ! $ *` from the sensor, `# @` from the host.
    pub kind: u8,
    /// The body, printable ASCII without `~` and `` ` ``.
    pub body: &'a [u8],
}

/// Framer counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FramerStats {
    /// Sentences delivered.
    pub sentences: u64,
    /// Bytes of delivered sentences, `~` to `` ` ``.
    pub sentence_bytes: u64,
    /// Bytes dropped: outside sentences, and of dropped sentences.
    pub skipped_bytes: u64,
    /// Sentences cut short by a new `~`.
    pub interrupted: u64,
    /// Sentences longer than the limit.
    pub overlong: u64,
    /// Sentences with a byte that is not printable ASCII.
    pub non_printable: u64,
    /// `~`` with no type character.
    pub empty: u64,
}

/// The streaming sentence finder.
#[derive(Clone)]
pub struct Framer {
    /// Type character and body of the sentence being read.
    buf: [u8; MAX_BODY + 1],
    len: usize,
    in_sentence: bool,
    stats: FramerStats,
}

impl Default for Framer {
    fn default() -> Self {
        Self::new()
    }
}

impl core::fmt::Debug for Framer {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Framer")
            .field("pending", &self.pending())
            .field("stats", &self.stats)
            .finish()
    }
}

impl Framer {
    /// A framer outside any sentence.
    pub const fn new() -> Self {
        Framer {
            buf: [0; MAX_BODY + 1],
            len: 0,
            in_sentence: false,
            stats: FramerStats {
                sentences: 0,
                sentence_bytes: 0,
                skipped_bytes: 0,
                interrupted: 0,
                overlong: 0,
                non_printable: 0,
                empty: 0,
            },
        }
    }

    /// Counters since creation.
    pub fn stats(&self) -> FramerStats {
        self.stats
    }

    /// Bytes held of an unterminated sentence.
    pub fn pending(&self) -> usize {
        if self.in_sentence { 1 + self.len } else { 0 }
    }

    /// Drops an unterminated sentence (counted as skipped); call after the port was reopened.
    pub fn reset(&mut self) {
        self.stats.skipped_bytes += self.pending() as u64;
        self.in_sentence = false;
        self.len = 0;
    }

    fn drop_sentence(&mut self, extra: usize) {
        self.stats.skipped_bytes += (self.pending() + extra) as u64;
        self.in_sentence = false;
        self.len = 0;
    }

    /// Consumes bytes from the front of `input` up to and including the next complete sentence
    /// and returns it; `None` once `input` is used up.
    pub fn poll(&mut self, input: &mut &[u8]) -> Option<Sentence<'_>> {
        loop {
            if !self.in_sentence {
                match input.iter().position(|&b| b == STX) {
                    Some(i) => {
                        self.stats.skipped_bytes += i as u64;
                        *input = &input[i + 1..];
                        self.in_sentence = true;
                        self.len = 0;
                    }
                    None => {
                        self.stats.skipped_bytes += input.len() as u64;
                        *input = &[];
                        return None;
                    }
                }
            }
            let stop = input.iter().position(|&b| !is_body_byte(b));
            let run = stop.unwrap_or(input.len());
            if self.len + run > self.buf.len() {
                // Too long to be a sentence: drop what was read; the rest is searched for `~`.
                self.stats.overlong += 1;
                self.drop_sentence(0);
                continue;
            }
            self.buf[self.len..self.len + run].copy_from_slice(&input[..run]);
            self.len += run;
            *input = &input[run..];
            let &b = input.first()?;
            match b {
                STX => {
                    self.stats.interrupted += 1;
                    self.drop_sentence(0);
                    // The `~` is left in `input` and starts the next sentence.
                }
                ETX => {
                    *input = &input[1..];
                    if self.len == 0 {
                        self.stats.empty += 1;
                        self.drop_sentence(1);
                        continue;
                    }
                    self.in_sentence = false;
                    self.stats.sentences += 1;
                    self.stats.sentence_bytes += (self.len + 2) as u64;
                    return Some(Sentence {
                        kind: self.buf[0],
                        body: &self.buf[1..self.len],
                    });
                }
                _ => {
                    *input = &input[1..];
                    self.stats.non_printable += 1;
                    self.drop_sentence(1);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sentences(f: &mut Framer, mut input: &[u8]) -> Vec<(char, String)> {
        let mut out = Vec::new();
        while let Some(s) = f.poll(&mut input) {
            out.push((s.kind as char, String::from_utf8(s.body.to_vec()).unwrap()));
        }
        out
    }

    #[test]
    fn garbage_and_restart() {
        let mut f = Framer::new();
        let got = sentences(&mut f, b"xx~*Dead~*DeadZone`\r\n~!A|1`~\x01x`~`~$B|2`zz");
        assert_eq!(
            got,
            vec![
                ('*', "DeadZone".into()),
                ('!', "A|1".into()),
                ('$', "B|2".into())
            ]
        );
        let s = f.stats();
        assert_eq!((s.interrupted, s.non_printable, s.empty), (1, 1, 1));
        // xx(2) + ~*Dead(6) + \r\n(2) + ~\x01(2) + x`(2) + ~`(2) + zz(2)
        assert_eq!(s.skipped_bytes, 18);
        assert_eq!(s.sentence_bytes, 11 + 6 + 6);
    }

    #[test]
    fn overlong_is_dropped() {
        let mut f = Framer::new();
        let mut input = vec![b'~', b'^'];
        input.extend(std::iter::repeat_n(b'1', 200));
        input.extend_from_slice(b"`~*DeadZone`");
        assert_eq!(sentences(&mut f, &input), vec![('*', "DeadZone".into())]);
        assert_eq!(f.stats().overlong, 1);
        assert_eq!(f.stats().skipped_bytes, 203);
    }

    #[test]
    fn split_anywhere() {
        let frame = b"~^I534|+175.16|-3.66|-33.58|200.33`";
        for cut in 0..=frame.len() {
            let mut f = Framer::new();
            let mut got = sentences(&mut f, &frame[..cut]);
            got.extend(sentences(&mut f, &frame[cut..]));
            assert_eq!(got.len(), 1, "cut at {cut}");
            assert_eq!(f.pending(), 0);
        }
    }
}
