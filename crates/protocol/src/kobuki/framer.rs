//! Finds Kobuki frames in a byte stream delivered in any chunking.
//!
//! Resynchronisation rules (each one fixes a fault of the official driver, see the protocol
//! reference):
//! - the frame length is exact (`LEN + 4`); bytes after a frame stay in the stream;
//! - an `AA` not followed by `55`, or followed by a LEN below 3, is skipped alone, so
//!   `AA AA 55 …` still finds the frame;
//! - the sub-payload walk (`ID SLEN data…`) is followed as bytes arrive and must end exactly at
//!   the checksum; a candidate whose walk overruns is rejected at once, so a false `AA 55` in
//!   garbage rarely holds up the real frames behind it for its whole claimed length;
//! - on a broken walk or a bad checksum the search resumes at the byte after the failed `AA`: a
//!   real `AA 55` inside the rejected bytes is found;
//! - bytes are only ever consumed as part of a valid frame or counted in `skipped_bytes`;
//! - at the end of a finite input (a file), [`Framer::finish`] gives up an incomplete candidate and
//!   still finds the complete frames inside it.
//!
//! The framer copies each frame into its own fixed buffer (at most [`MAX_FRAME`] bytes), so a
//! frame split across reads costs nothing extra and nothing is allocated.

use super::frame::{
    HEADER_0, HEADER_1, MAX_FRAME, MIN_PAYLOAD, OVERHEAD, checksum, is_well_formed,
};

/// Counters of a framer's work since it was created.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FramerStats {
    /// Valid frames delivered.
    pub frames: u64,
    /// Candidates with a well-formed sub-payload walk but a bad checksum.
    pub bad_checksum: u64,
    /// Candidates whose sub-payload walk does not end exactly at the checksum.
    pub malformed: u64,
    /// Incomplete candidates given up by [`Framer::finish`] at the end of the input.
    pub truncated: u64,
    /// Bytes discarded: garbage, false headers, rejected candidates (after their rescan), and
    /// bytes dropped by [`Framer::reset`] or [`Framer::finish`].
    pub skipped_bytes: u64,
    /// Bytes delivered inside valid frames (header to checksum).
    pub frame_bytes: u64,
}

/// The streaming frame finder. See the module documentation for its rules.
#[derive(Clone)]
pub struct Framer {
    buf: [u8; MAX_FRAME],
    len: usize,
    /// Length of the frame at the front of the buffer that the last `poll` returned; it is
    /// released on the next call. Bytes after it (read past a rejected candidate) stay.
    delivered: usize,
    /// Payload offset of the next sub-payload of the candidate at the front of the buffer.
    walk: usize,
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

/// The frame length a candidate at the start of `input` claims, when its first three bytes are a
/// plausible header.
#[inline]
fn plausible_header(input: &[u8]) -> Option<usize> {
    match input {
        [HEADER_0, HEADER_1, len, ..] if usize::from(*len) >= MIN_PAYLOAD => {
            Some(usize::from(*len) + OVERHEAD)
        }
        _ => None,
    }
}

/// What the walk of the candidate's sub-payloads found so far.
enum Walk {
    /// Consistent with the bytes present.
    Open,
    /// Cannot end exactly at the checksum.
    Broken,
}

impl Framer {
    /// A framer with no pending bytes.
    pub const fn new() -> Self {
        Framer {
            buf: [0; MAX_FRAME],
            len: 0,
            delivered: 0,
            walk: 0,
            stats: FramerStats {
                frames: 0,
                bad_checksum: 0,
                malformed: 0,
                truncated: 0,
                skipped_bytes: 0,
                frame_bytes: 0,
            },
        }
    }

    /// Counters since creation.
    pub fn stats(&self) -> FramerStats {
        self.stats
    }

    /// Bytes held while waiting for the rest of a frame.
    pub fn pending(&self) -> usize {
        self.len - self.delivered
    }

    /// Drops pending bytes (counted as skipped): use after the port was reopened, so the tail of
    /// a frame from before the reconnect is not glued to bytes from after it.
    pub fn reset(&mut self) {
        self.release();
        self.stats.skipped_bytes += self.len as u64;
        self.len = 0;
        self.walk = 0;
    }

    /// Consumes bytes from the front of `input` until one complete valid frame is found, and
    /// returns its payload (between LEN and CS). Returns `None` once `input` is exhausted; bytes
    /// of an incomplete frame are kept for the next call. Call it in a loop:
    /// `while let Some(payload) = framer.poll(&mut rest) { … }`.
    #[inline]
    pub fn poll(&mut self, input: &mut &[u8]) -> Option<&[u8]> {
        self.run(input, false)
    }

    /// At the end of a finite input: gives up the incomplete candidate (counted as truncated) and
    /// returns the complete frames found inside the pending bytes, one per call, until `None`;
    /// then nothing is pending.
    pub fn finish(&mut self) -> Option<&[u8]> {
        self.run(&mut &[][..], true)
    }

    /// Releases the frame returned last time, keeping the bytes buffered after it.
    fn release(&mut self) {
        if self.delivered > 0 {
            self.buf.copy_within(self.delivered..self.len, 0);
            self.len -= self.delivered;
            self.delivered = 0;
            self.walk = 0;
            // What followed the frame in the buffer need not start with a header.
            self.discard_until_header(0);
        }
    }

    fn run(&mut self, input: &mut &[u8], at_end: bool) -> Option<&[u8]> {
        self.release();
        loop {
            if self.len == 0 {
                // Fast path: skip to the next candidate header in the caller's bytes.
                match input.iter().position(|&b| b == HEADER_0) {
                    Some(i) => {
                        self.stats.skipped_bytes += i as u64;
                        *input = &input[i..];
                    }
                    None => {
                        self.stats.skipped_bytes += input.len() as u64;
                        *input = &[];
                        return None;
                    }
                }
                if let Some(need) = plausible_header(input) {
                    // Fastest path: a whole valid frame in the caller's bytes is checked there
                    // and copied once. Anything else is copied and judged by the general path
                    // below, which applies the same checks in the same order.
                    if input.len() >= need
                        && is_well_formed(&input[3..need - 1])
                        && checksum(&input[2..need]) == 0
                    {
                        self.buf[..need].copy_from_slice(&input[..need]);
                        *input = &input[need..];
                        self.len = need;
                        self.stats.frames += 1;
                        self.stats.frame_bytes += need as u64;
                        self.delivered = need;
                        return Some(&self.buf[3..need - 1]);
                    }
                    let take = need.min(input.len());
                    self.buf[..take].copy_from_slice(&input[..take]);
                    self.len = take;
                    *input = &input[take..];
                }
            }
            if self.len >= 2 && self.buf[1] != HEADER_1 {
                self.resync();
                continue;
            }
            if self.len >= 3 {
                if usize::from(self.buf[2]) < MIN_PAYLOAD {
                    self.resync();
                    continue;
                }
                if let Walk::Broken = self.advance_walk() {
                    self.stats.malformed += 1;
                    self.resync();
                    continue;
                }
            }
            let need = if self.len < 3 {
                3
            } else {
                usize::from(self.buf[2]) + OVERHEAD
            };
            if self.len < need {
                if input.is_empty() {
                    if at_end && self.len > 0 {
                        self.stats.truncated += 1;
                        self.resync();
                        continue;
                    }
                    return None;
                }
                let take = (need - self.len).min(input.len());
                self.buf[self.len..self.len + take].copy_from_slice(&input[..take]);
                self.len += take;
                *input = &input[take..];
                continue;
            }
            if checksum(&self.buf[2..need]) != 0 {
                self.stats.bad_checksum += 1;
                self.resync();
                continue;
            }
            self.stats.frames += 1;
            self.stats.frame_bytes += need as u64;
            self.delivered = need;
            return Some(&self.buf[3..need - 1]);
        }
    }

    /// Follows the candidate's sub-payloads over the bytes present.
    fn advance_walk(&mut self) -> Walk {
        let payload_len = usize::from(self.buf[2]);
        let present = (self.len - 3).min(payload_len);
        while self.walk < payload_len {
            if self.walk + 2 > payload_len {
                return Walk::Broken; // an ID with no room for its SLEN
            }
            if self.walk + 2 > present {
                break; // SLEN not received yet
            }
            let next = self.walk + 2 + usize::from(self.buf[3 + self.walk + 1]);
            if next > payload_len {
                return Walk::Broken;
            }
            self.walk = next;
        }
        Walk::Open
    }

    /// Gives up the candidate at `buf[0]`: skips that byte and moves the buffer to the next `AA`
    /// inside it (or empties it), so the rejected bytes are searched again.
    fn resync(&mut self) {
        self.discard_until_header(1);
    }

    /// Drops the buffered bytes before the first `AA` at or after `start` (all if none), and
    /// restarts the walk for the new candidate.
    fn discard_until_header(&mut self, start: usize) {
        let next = self.buf[start.min(self.len)..self.len]
            .iter()
            .position(|&b| b == HEADER_0)
            .map(|i| i + start);
        let drop = next.unwrap_or(self.len);
        self.stats.skipped_bytes += drop as u64;
        self.buf.copy_within(drop..self.len, 0);
        self.len -= drop;
        self.walk = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const STOP: [u8; 10] = [0xAA, 0x55, 0x06, 0x01, 0x04, 0, 0, 0, 0, 0x03];

    fn frames(framer: &mut Framer, mut input: &[u8]) -> Vec<Vec<u8>> {
        let mut out = Vec::new();
        while let Some(p) = framer.poll(&mut input) {
            out.push(p.to_vec());
        }
        out
    }

    #[test]
    fn one_frame() {
        let mut f = Framer::new();
        assert_eq!(frames(&mut f, &STOP), vec![STOP[3..9].to_vec()]);
        assert_eq!(f.stats().frames, 1);
        assert_eq!(f.stats().skipped_bytes, 0);
        assert_eq!(f.pending(), 0);
    }

    #[test]
    fn short_len_is_a_false_header() {
        let mut f = Framer::new();
        let mut input = vec![0xAA, 0x55, 0x02, 0x01, 0x00, 0x03];
        input.extend_from_slice(&STOP);
        assert_eq!(frames(&mut f, &input).len(), 1);
        assert_eq!(f.stats().skipped_bytes, 6);
    }

    #[test]
    fn finish_finds_frames_inside_an_incomplete_candidate() {
        let mut f = Framer::new();
        // A false header claiming 0x30 payload bytes, whose walk stays consistent (one
        // sub-payload of 0x2E bytes), followed by a real frame and then the end of the input.
        let mut input = vec![0xAA, 0x55, 0x30, 0x01, 0x2E];
        input.extend_from_slice(&STOP);
        assert!(frames(&mut f, &input).is_empty());
        assert_eq!(f.pending(), input.len());
        let mut got = Vec::new();
        while let Some(p) = f.finish() {
            got.push(p.to_vec());
        }
        assert_eq!(got, vec![STOP[3..9].to_vec()]);
        assert_eq!(f.pending(), 0);
        assert_eq!(f.stats().truncated, 1);
        assert_eq!(f.stats().skipped_bytes, 5);
    }

    #[test]
    fn broken_walk_rejects_before_the_claimed_length_arrives() {
        let mut f = Framer::new();
        // LEN 0xF0, but the first sub-payload claims 0xFF bytes: impossible, rejected at once.
        let mut input = vec![0xAA, 0x55, 0xF0, 0x01, 0xFF];
        input.extend_from_slice(&STOP);
        assert_eq!(frames(&mut f, &input), vec![STOP[3..9].to_vec()]);
        assert_eq!(f.stats().malformed, 1);
        assert_eq!(f.pending(), 0);
    }

    #[test]
    fn reset_drops_pending_as_skipped() {
        let mut f = Framer::new();
        assert!(frames(&mut f, &STOP[..5]).is_empty());
        assert_eq!(f.pending(), 5);
        f.reset();
        assert_eq!(f.pending(), 0);
        assert_eq!(f.stats().skipped_bytes, 5);
        assert_eq!(frames(&mut f, &STOP[5..]).len(), 0);
        assert_eq!(frames(&mut f, &STOP).len(), 1);
    }
}
