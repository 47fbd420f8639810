//! Finds Kobuki frames in a byte stream delivered in any chunking.
//!
//! Resynchronisation rules (each one fixes a fault of the official driver, see the protocol
//! reference):
//! - the frame length is exact (`LEN + 4`); bytes after a frame stay in the stream;
//! - an `AA` not followed by `55` is skipped alone, so `AA AA 55 …` still finds the frame;
//! - on a bad checksum, or a checksum-valid frame whose sub-payload walk does not end exactly at
//!   the checksum, the search resumes at the byte after the failed `AA`: a real `AA 55` inside the
//!   rejected bytes is found;
//! - bytes are only ever consumed as part of a valid frame or counted in `skipped_bytes`.
//!
//! The framer copies each frame into its own fixed buffer (at most [`MAX_FRAME`] bytes), so a
//! frame split across reads costs nothing extra and nothing is allocated.

use super::frame::{HEADER_0, HEADER_1, MAX_FRAME, MIN_PAYLOAD, OVERHEAD, checksum, is_well_formed};

/// Counters of a framer's work since it was created.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FramerStats {
    /// Valid frames delivered.
    pub frames: u64,
    /// Candidate frames rejected for a bad checksum.
    pub bad_checksum: u64,
    /// Checksum-valid frames rejected because the sub-payload walk did not end at the checksum.
    pub malformed: u64,
    /// Bytes discarded: garbage, false headers, rejected frames (after their rescan), and bytes
    /// dropped by [`Framer::reset`].
    pub skipped_bytes: u64,
    /// Bytes delivered inside valid frames (header to checksum).
    pub frame_bytes: u64,
}

/// The streaming frame finder. See the module documentation for its rules.
#[derive(Clone)]
pub struct Framer {
    buf: [u8; MAX_FRAME],
    len: usize,
    /// The buffer holds the frame returned by the last `poll`; it is released on the next call.
    delivered: bool,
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
    /// A framer with no pending bytes.
    pub const fn new() -> Self {
        Framer { buf: [0; MAX_FRAME], len: 0, delivered: false, stats: FramerStats {
            frames: 0,
            bad_checksum: 0,
            malformed: 0,
            skipped_bytes: 0,
            frame_bytes: 0,
        } }
    }

    /// Counters since creation.
    pub fn stats(&self) -> FramerStats {
        self.stats
    }

    /// Bytes held while waiting for the rest of a frame.
    pub fn pending(&self) -> usize {
        if self.delivered { 0 } else { self.len }
    }

    /// Drops pending bytes (counted as skipped): use after the port was reopened, so the tail of
    /// a frame from before the reconnect is not glued to bytes from after it.
    pub fn reset(&mut self) {
        self.stats.skipped_bytes += self.pending() as u64;
        self.len = 0;
        self.delivered = false;
    }

    /// Consumes bytes from the front of `input` until one complete valid frame is found, and
    /// returns its payload (between LEN and CS). Returns `None` once `input` is exhausted; bytes
    /// of an incomplete frame are kept for the next call. Call it in a loop:
    /// `while let Some(payload) = framer.poll(&mut rest) { … }`.
    pub fn poll(&mut self, input: &mut &[u8]) -> Option<&[u8]> {
        if self.delivered {
            self.len = 0;
            self.delivered = false;
        }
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
            }
            if self.len >= 2 && self.buf[1] != HEADER_1 {
                self.resync();
                continue;
            }
            if self.len >= 3 && usize::from(self.buf[2]) < MIN_PAYLOAD {
                self.resync();
                continue;
            }
            let need = if self.len < 3 { 3 } else { usize::from(self.buf[2]) + OVERHEAD };
            if self.len < need {
                if input.is_empty() {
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
            if !is_well_formed(&self.buf[3..need - 1]) {
                self.stats.malformed += 1;
                self.resync();
                continue;
            }
            self.stats.frames += 1;
            self.stats.frame_bytes += need as u64;
            self.delivered = true;
            return Some(&self.buf[3..need - 1]);
        }
    }

    /// Gives up the candidate at `buf[0]`: skips that byte and moves the buffer to the next `AA`
    /// inside it (or empties it), so the rejected bytes are searched again.
    fn resync(&mut self) {
        let next = self.buf[1..self.len].iter().position(|&b| b == HEADER_0).map(|i| i + 1);
        let drop = next.unwrap_or(self.len);
        self.stats.skipped_bytes += drop as u64;
        self.buf.copy_within(drop..self.len, 0);
        self.len -= drop;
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
