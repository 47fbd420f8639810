//! Streaming decoders: bytes in any chunking → typed feedback frames (host side) or commands
//! (device side). Both sit on the same [`Framer`].

use super::command::Command;
use super::feedback::Feedback;
use super::frame::{MAX_PAYLOAD, sub_payloads};
use super::framer::{Framer, FramerStats};

/// Decoder counters. `frames`, `bad_checksum`, `malformed` and `skipped_bytes` are the
/// `apprentice decode` summary; the rest say what was inside the good frames.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Valid frames.
    pub frames: u64,
    /// Candidate frames with a bad checksum.
    pub bad_checksum: u64,
    /// Candidates whose sub-payload walk did not end exactly at the checksum.
    pub malformed: u64,
    /// Incomplete candidates given up at the end of a finite input (`finish`).
    pub truncated: u64,
    /// Bytes not part of any valid frame.
    pub skipped_bytes: u64,
    /// Bytes inside valid frames.
    pub frame_bytes: u64,
    /// Sub-payloads with an unknown ID (skipped by their SLEN).
    pub unknown_subpayloads: u64,
    /// Sub-payloads with a known ID but a SLEN that does not fit its layout (skipped).
    pub bad_subpayloads: u64,
}

impl Stats {
    fn from_framer(f: FramerStats, unknown: u64, bad: u64) -> Self {
        Stats {
            frames: f.frames,
            bad_checksum: f.bad_checksum,
            malformed: f.malformed,
            truncated: f.truncated,
            skipped_bytes: f.skipped_bytes,
            frame_bytes: f.frame_bytes,
            unknown_subpayloads: unknown,
            bad_subpayloads: bad,
        }
    }
}

/// Host side: the base's byte stream → [`Feedback`] frames. No allocation; about 600 bytes of
/// state.
#[derive(Clone, Debug, Default)]
pub struct FeedbackDecoder {
    framer: Framer,
    unknown: u64,
    bad: u64,
}

impl FeedbackDecoder {
    /// A decoder with no pending bytes.
    pub const fn new() -> Self {
        FeedbackDecoder {
            framer: Framer::new(),
            unknown: 0,
            bad: 0,
        }
    }

    /// Consumes bytes from the front of `input` up to and including the next valid frame and
    /// returns it; `None` once `input` is used up (an incomplete frame is kept for the next
    /// call). Loop: `while let Some(fb) = dec.poll(&mut rest) { … }`.
    #[inline]
    pub fn poll(&mut self, input: &mut &[u8]) -> Option<Feedback> {
        let payload = self.framer.poll(input)?;
        Some(Self::typed(payload, &mut self.unknown, &mut self.bad))
    }

    /// At the end of a finite input (a file): gives up an incomplete frame and returns the
    /// complete frames found inside its bytes, one per call, until `None`.
    pub fn finish(&mut self) -> Option<Feedback> {
        let payload = self.framer.finish()?;
        Some(Self::typed(payload, &mut self.unknown, &mut self.bad))
    }

    #[inline]
    fn typed(payload: &[u8], unknown: &mut u64, bad: &mut u64) -> Feedback {
        let (fb, report) = Feedback::parse_well_formed(payload);
        *unknown += u64::from(report.unknown);
        *bad += u64::from(report.bad_length);
        fb
    }

    /// All frames completed by `input`, as an iterator. Drain it: bytes it has not reached when
    /// dropped are not decoded (use [`FeedbackDecoder::poll`] to keep the rest yourself).
    pub fn feed<'a>(&'a mut self, input: &'a [u8]) -> Feedbacks<'a> {
        Feedbacks {
            decoder: self,
            input,
        }
    }

    /// Drops a partial frame (counted as skipped); call after the port was reopened.
    pub fn reset(&mut self) {
        self.framer.reset();
    }

    /// Bytes held for an incomplete frame.
    pub fn pending(&self) -> usize {
        self.framer.pending()
    }

    /// Counters since creation.
    pub fn stats(&self) -> Stats {
        Stats::from_framer(self.framer.stats(), self.unknown, self.bad)
    }
}

/// Iterator over the frames completed by one chunk; see [`FeedbackDecoder::feed`].
#[must_use = "frames are decoded only while the iterator is driven"]
pub struct Feedbacks<'a> {
    decoder: &'a mut FeedbackDecoder,
    input: &'a [u8],
}

impl Iterator for Feedbacks<'_> {
    type Item = Feedback;

    fn next(&mut self) -> Option<Feedback> {
        self.decoder.poll(&mut self.input)
    }
}

/// Device side: the host's byte stream → [`Command`]s, one sub-payload at a time, in wire order.
/// Used by the simulated base; a frame with several commands yields each of them.
#[derive(Clone, Debug)]
pub struct CommandDecoder {
    framer: Framer,
    frame: [u8; MAX_PAYLOAD],
    frame_len: usize,
    cursor: usize,
    unknown: u64,
    bad: u64,
}

impl Default for CommandDecoder {
    fn default() -> Self {
        Self::new()
    }
}

impl CommandDecoder {
    /// A decoder with no pending bytes.
    pub const fn new() -> Self {
        CommandDecoder {
            framer: Framer::new(),
            frame: [0; MAX_PAYLOAD],
            frame_len: 0,
            cursor: 0,
            unknown: 0,
            bad: 0,
        }
    }

    /// The next command, consuming bytes from the front of `input` as needed; `None` once
    /// `input` is used up and no decoded command is left.
    pub fn poll(&mut self, input: &mut &[u8]) -> Option<Command> {
        self.run(input, false)
    }

    /// At the end of a finite input: gives up an incomplete frame and returns the commands of the
    /// complete frames found inside its bytes, one per call, until `None`.
    pub fn finish(&mut self) -> Option<Command> {
        self.run(&mut &[][..], true)
    }

    fn run(&mut self, input: &mut &[u8], at_end: bool) -> Option<Command> {
        loop {
            while self.cursor < self.frame_len {
                // The framer only delivers well-formed payloads, so the walk cannot fail here.
                let sub = sub_payloads(&self.frame[self.cursor..self.frame_len]).next()?;
                self.cursor += 2 + sub.data.len();
                match Command::parse(sub) {
                    Some(c) => return Some(c),
                    None if Command::is_known_id(sub.id) => self.bad += 1,
                    None => self.unknown += 1,
                }
            }
            let payload = if at_end {
                self.framer.finish()?
            } else {
                self.framer.poll(input)?
            };
            self.frame[..payload.len()].copy_from_slice(payload);
            self.frame_len = payload.len();
            self.cursor = 0;
        }
    }

    /// All commands completed by `input`, as an iterator (drain it).
    pub fn feed<'a>(&'a mut self, input: &'a [u8]) -> Commands<'a> {
        Commands {
            decoder: self,
            input,
        }
    }

    /// Drops a partial frame and undelivered commands; call after the port was reopened.
    pub fn reset(&mut self) {
        self.framer.reset();
        self.frame_len = 0;
        self.cursor = 0;
    }

    /// Counters since creation.
    pub fn stats(&self) -> Stats {
        Stats::from_framer(self.framer.stats(), self.unknown, self.bad)
    }
}

/// Iterator over the commands completed by one chunk; see [`CommandDecoder::feed`].
#[must_use = "commands are decoded only while the iterator is driven"]
pub struct Commands<'a> {
    decoder: &'a mut CommandDecoder,
    input: &'a [u8],
}

impl Iterator for Commands<'_> {
    type Item = Command;

    fn next(&mut self) -> Option<Command> {
        self.decoder.poll(&mut self.input)
    }
}
