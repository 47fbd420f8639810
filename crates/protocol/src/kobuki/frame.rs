//! The Kobuki frame layout, shared by both directions: `AA 55 | LEN | payload[LEN] | CS`.
//!
//! The payload is a sequence of sub-payloads `ID | SLEN | data[SLEN]`; CS is the XOR of LEN and
//! every payload byte. This module holds the layout constants, the checksum, the sub-payload walk
//! and the frame builder; [`super::Framer`] finds frames in a byte stream.

use crate::EncodeError;
use crate::wire::Out;
use core::fmt;

/// First header byte.
pub const HEADER_0: u8 = 0xAA;
/// Second header byte.
pub const HEADER_1: u8 = 0x55;
/// The largest payload LEN can count.
pub const MAX_PAYLOAD: usize = 255;
/// The smallest payload a frame may carry (the official driver's limit: one sub-payload with at
/// least one data byte). Shorter LEN values are treated as a false header.
pub const MIN_PAYLOAD: usize = 3;
/// Header (2), LEN (1) and checksum (1) around the payload.
pub const OVERHEAD: usize = 4;
/// The longest possible frame on the wire.
pub const MAX_FRAME: usize = MAX_PAYLOAD + OVERHEAD;

/// XOR of the given bytes: over `LEN, payload…` it is the checksum; over `LEN, payload…, CS` it is
/// zero for an intact frame.
#[inline]
pub fn checksum(bytes: &[u8]) -> u8 {
    // Folding eight bytes at a time keeps the checksum out of the decoder's profile.
    let mut chunks = bytes.chunks_exact(8);
    let mut wide = 0u64;
    for c in &mut chunks {
        // Invariant: chunks_exact yields slices of exactly 8 bytes.
        wide ^= u64::from_le_bytes(c.try_into().expect("8-byte chunk"));
    }
    let mut x = wide.to_le_bytes().iter().fold(0u8, |a, b| a ^ b);
    for b in chunks.remainder() {
        x ^= b;
    }
    x
}

/// One sub-payload of a frame: its ID and its data (SLEN bytes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SubPayload<'a> {
    /// Sub-payload ID.
    pub id: u8,
    /// Its data, `SLEN` bytes as on the wire.
    pub data: &'a [u8],
}

/// Walks a payload's sub-payloads by their on-wire SLEN. Stops at the end or at the first
/// sub-payload that overruns the payload; [`is_well_formed`] tells the two apart.
#[derive(Clone, Debug)]
pub struct SubPayloads<'a> {
    rest: &'a [u8],
}

/// The sub-payloads of `payload`, in wire order.
#[inline]
pub fn sub_payloads(payload: &[u8]) -> SubPayloads<'_> {
    SubPayloads { rest: payload }
}

impl<'a> Iterator for SubPayloads<'a> {
    type Item = SubPayload<'a>;

    #[inline]
    fn next(&mut self) -> Option<SubPayload<'a>> {
        let [id, slen, rest @ ..] = self.rest else {
            self.rest = &[];
            return None;
        };
        let slen = usize::from(*slen);
        if slen > rest.len() {
            self.rest = &[];
            return None;
        }
        let (data, rest) = rest.split_at(slen);
        self.rest = rest;
        Some(SubPayload { id: *id, data })
    }
}

/// Whether walking `payload` by SLEN ends exactly at its end (the checksum byte on the wire).
#[inline]
pub fn is_well_formed(payload: &[u8]) -> bool {
    let mut i = 0usize;
    while i < payload.len() {
        if i + 2 > payload.len() {
            return false;
        }
        i += 2 + usize::from(payload[i + 1]);
    }
    i == payload.len()
}

/// A complete encoded frame in a fixed-size buffer: no allocation, cheap to copy into a write.
#[derive(Clone, Copy)]
pub struct FrameBuf {
    bytes: [u8; MAX_FRAME],
    len: u16,
}

impl FrameBuf {
    /// Builds a frame from sub-payloads written by `fill` (see [`FrameWriter`]).
    pub fn build(fill: impl FnOnce(&mut FrameWriter<'_>)) -> Result<FrameBuf, EncodeError> {
        let mut bytes = [0u8; MAX_FRAME];
        let mut w = FrameWriter::new(&mut bytes);
        fill(&mut w);
        let len = w.finish()?;
        // Invariant: finish() succeeded, so len <= MAX_FRAME < u16::MAX.
        Ok(FrameBuf {
            bytes,
            len: len as u16,
        })
    }

    /// The frame's bytes, header to checksum.
    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes[..usize::from(self.len)]
    }

    /// Its payload (between LEN and CS).
    pub fn payload(&self) -> &[u8] {
        &self.bytes[3..usize::from(self.len) - 1]
    }
}

impl core::ops::Deref for FrameBuf {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        self.as_bytes()
    }
}

impl AsRef<[u8]> for FrameBuf {
    fn as_ref(&self) -> &[u8] {
        self.as_bytes()
    }
}

impl PartialEq for FrameBuf {
    fn eq(&self, other: &Self) -> bool {
        self.as_bytes() == other.as_bytes()
    }
}

impl Eq for FrameBuf {}

impl fmt::Debug for FrameBuf {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("FrameBuf[")?;
        for (i, b) in self.as_bytes().iter().enumerate() {
            if i > 0 {
                f.write_str(" ")?;
            }
            write!(f, "{b:02X}")?;
        }
        f.write_str("]")
    }
}

/// Builds one frame into a caller's buffer: header, LEN, sub-payloads, checksum.
///
/// Errors are collected and reported once by [`FrameWriter::finish`], so a builder can be chained
/// without checking every call.
pub struct FrameWriter<'b> {
    out: Out<'b>,
    error: Option<EncodeError>,
}

impl<'b> FrameWriter<'b> {
    /// Starts a frame at the beginning of `buf`.
    pub fn new(buf: &'b mut [u8]) -> Self {
        let mut out = Out::new(buf);
        out.extend(&[HEADER_0, HEADER_1, 0]);
        FrameWriter { out, error: None }
    }

    /// Appends one sub-payload; `data` must fit SLEN (≤ 255 bytes).
    pub fn sub_payload(&mut self, id: u8, data: &[u8]) -> &mut Self {
        let Ok(slen) = u8::try_from(data.len()) else {
            self.error.get_or_insert(EncodeError::Unrepresentable(
                "sub-payload longer than 255 bytes",
            ));
            return self;
        };
        self.out.push(id);
        self.out.push(slen);
        self.out.extend(data);
        self
    }

    /// Payload bytes written so far.
    pub fn payload_len(&self) -> usize {
        self.out.len() - 3
    }

    /// Closes the frame (LEN and checksum) and returns its length in bytes.
    pub fn finish(mut self) -> Result<usize, EncodeError> {
        if let Some(e) = self.error {
            return Err(e);
        }
        let payload_len = self.payload_len();
        if payload_len > MAX_PAYLOAD {
            return Err(EncodeError::Unrepresentable(
                "payload longer than 255 bytes",
            ));
        }
        if payload_len < MIN_PAYLOAD {
            return Err(EncodeError::Unrepresentable("payload shorter than 3 bytes"));
        }
        self.out.push(0); // checksum placeholder
        let total = self.out.len();
        let written = self.out.written_mut();
        if written.len() == total {
            // Invariant: payload_len <= 255 was checked above.
            written[2] = payload_len as u8;
            written[total - 1] = checksum(&written[2..total - 1]);
        }
        self.out.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checksum_of_reference_stop_frame() {
        // `AA 55 06 01 04 00 00 00 00 03` from the reference.
        assert_eq!(checksum(&[0x06, 0x01, 0x04, 0, 0, 0, 0]), 0x03);
        assert_eq!(checksum(&[0x06, 0x01, 0x04, 0, 0, 0, 0, 0x03]), 0);
    }

    #[test]
    fn checksum_matches_bytewise_fold_for_all_lengths() {
        let data: Vec<u8> = (0..40u8).map(|i| i.wrapping_mul(37) ^ 0x5A).collect();
        for n in 0..data.len() {
            let slow = data[..n].iter().fold(0u8, |a, b| a ^ b);
            assert_eq!(checksum(&data[..n]), slow, "length {n}");
        }
    }

    #[test]
    fn walk_must_end_exactly() {
        assert!(is_well_formed(&[1, 2, 0, 0, 3, 1, 9]));
        assert!(!is_well_formed(&[1, 2, 0, 0, 3, 2, 9])); // overruns
        assert!(!is_well_formed(&[1, 1, 0, 7])); // one trailing byte
        assert!(is_well_formed(&[]));
        let subs: Vec<_> = sub_payloads(&[1, 2, 0xA, 0xB, 3, 0]).collect();
        assert_eq!(subs.len(), 2);
        assert_eq!(
            subs[0],
            SubPayload {
                id: 1,
                data: &[0xA, 0xB]
            }
        );
        assert_eq!(subs[1], SubPayload { id: 3, data: &[] });
    }

    #[test]
    fn writer_builds_reference_frame() {
        let mut buf = [0u8; 16];
        let mut w = FrameWriter::new(&mut buf);
        w.sub_payload(1, &[0x64, 0x00, 0x9C, 0xFF]);
        let n = w.finish().unwrap();
        assert_eq!(
            &buf[..n],
            &[0xAA, 0x55, 0x06, 0x01, 0x04, 0x64, 0x00, 0x9C, 0xFF, 0x04]
        );
    }

    #[test]
    fn writer_reports_small_buffer_and_short_payload() {
        let mut buf = [0u8; 6];
        let mut w = FrameWriter::new(&mut buf);
        w.sub_payload(1, &[0; 4]);
        assert_eq!(
            w.finish(),
            Err(EncodeError::BufferTooSmall {
                needed: 10,
                available: 6
            })
        );
        let mut buf = [0u8; 16];
        let mut w = FrameWriter::new(&mut buf);
        w.sub_payload(1, &[]);
        assert!(matches!(w.finish(), Err(EncodeError::Unrepresentable(_))));
    }

    #[test]
    fn writer_refuses_long_payload() {
        let mut buf = [0u8; 600];
        let mut w = FrameWriter::new(&mut buf);
        w.sub_payload(1, &[0; 200]).sub_payload(2, &[0; 100]);
        assert!(matches!(w.finish(), Err(EncodeError::Unrepresentable(_))));
    }
}
