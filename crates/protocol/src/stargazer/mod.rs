//! The Hagisonic StarGazer: `~…`` sentences in both directions and the command session.
//!
//! Host side (the daemon, allocation-free): a [`ReplyDecoder`] turns the sensor's bytes into
//! [`Reply`]s; a [`Session`] paces commands out, waits for acknowledgements with retries and tells
//! which results to trust. Device side (the simulated sensor): [`RequestDecoder`] and
//! [`Reply::encode`] in all three result dialects.
//!
//! ```
//! use apprentice_protocol::stargazer::{Reply, ReplyDecoder};
//! let mut decoder = ReplyDecoder::new();
//! let mut rest: &[u8] = b"~^148|-175.91|+98.74|+7.10|182.39`";
//! while let Some(reply) = decoder.poll(&mut rest) {
//!     if let Reply::Pose(pose) = reply {
//!         assert_eq!(pose.first.id, 48);
//!         assert_eq!(pose.first.angle_deg.to_f64(), -175.91);
//!     }
//! }
//! ```

mod decoder;
mod framer;
mod number;
mod reply;
mod request;
mod session;
mod text;

pub use decoder::{Replies, ReplyDecoder, RequestDecoder, Requests, Stats};
pub use framer::{ETX, Framer, FramerStats, STX, Sentence};
pub use number::Centi;
pub use reply::{DeadZoneSpelling, Dialect, Landmark, Mode, ParseError, Pose, Reply};
pub use request::{Request, names};
pub use session::{
    Event, FailReason, QueueError, Session, SessionConfig, SessionState, SessionStats,
};
pub use text::{Name, Text, TextError, Value};

use crate::EncodeError;

/// The longest sentence body (after the type character) the decoders accept. The longest real
/// sentence, a two-landmark result, is about 70 bytes.
pub const MAX_BODY: usize = 120;
/// The longest sentence on the wire: `~`, type, body, `` ` ``.
pub const MAX_SENTENCE: usize = MAX_BODY + 3;

/// One formatted sentence in a stack buffer.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct SentenceBuf {
    bytes: [u8; MAX_SENTENCE],
    len: u8,
}

impl SentenceBuf {
    fn build(
        encode: impl FnOnce(&mut [u8]) -> Result<usize, EncodeError>,
    ) -> Result<Self, EncodeError> {
        let mut bytes = [0u8; MAX_SENTENCE];
        let len = encode(&mut bytes)?;
        // Invariant: encoders refuse bodies over MAX_BODY, so len <= MAX_SENTENCE < 256.
        Ok(SentenceBuf {
            bytes,
            len: len as u8,
        })
    }

    /// The sentence's bytes.
    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes[..usize::from(self.len)]
    }

    /// The sentence as text (it is always printable ASCII).
    pub fn as_str(&self) -> &str {
        core::str::from_utf8(self.as_bytes()).unwrap_or("")
    }
}

impl core::ops::Deref for SentenceBuf {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        self.as_bytes()
    }
}

impl AsRef<[u8]> for SentenceBuf {
    fn as_ref(&self) -> &[u8] {
        self.as_bytes()
    }
}

impl core::fmt::Debug for SentenceBuf {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "SentenceBuf({:?})", self.as_str())
    }
}
