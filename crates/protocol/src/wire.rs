//! Helpers shared by the encoders: an error type and a bounded output cursor.

use core::fmt;

/// Why an encoder could not produce bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EncodeError {
    /// The caller's buffer is too small; `needed` bytes would have been written.
    BufferTooSmall {
        /// Bytes the encoding needs.
        needed: usize,
        /// Bytes the buffer has.
        available: usize,
    },
    /// A value the wire format cannot carry; the text names it.
    Unrepresentable(&'static str),
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EncodeError::BufferTooSmall { needed, available } => {
                write!(
                    f,
                    "buffer too small: {needed} bytes needed, {available} available"
                )
            }
            EncodeError::Unrepresentable(what) => write!(f, "cannot encode: {what}"),
        }
    }
}

impl std::error::Error for EncodeError {}

/// A write cursor over a caller's buffer that keeps counting past the end, so an overflow reports
/// the full size that was needed instead of failing at the first byte that does not fit.
pub(crate) struct Out<'b> {
    buf: &'b mut [u8],
    len: usize,
}

impl<'b> Out<'b> {
    pub(crate) fn new(buf: &'b mut [u8]) -> Self {
        Out { buf, len: 0 }
    }

    pub(crate) fn push(&mut self, byte: u8) {
        if let Some(slot) = self.buf.get_mut(self.len) {
            *slot = byte;
        }
        self.len += 1;
    }

    pub(crate) fn extend(&mut self, bytes: &[u8]) {
        let end = self.len + bytes.len();
        if end <= self.buf.len() {
            self.buf[self.len..end].copy_from_slice(bytes);
        } else {
            for &b in bytes {
                self.push(b);
            }
            return;
        }
        self.len = end;
    }

    /// Bytes written (or that would have been written) so far.
    pub(crate) fn len(&self) -> usize {
        self.len
    }

    /// The bytes written so far that fit in the buffer.
    pub(crate) fn written_mut(&mut self) -> &mut [u8] {
        let end = self.len.min(self.buf.len());
        &mut self.buf[..end]
    }

    pub(crate) fn finish(self) -> Result<usize, EncodeError> {
        if self.len <= self.buf.len() {
            Ok(self.len)
        } else {
            Err(EncodeError::BufferTooSmall {
                needed: self.len,
                available: self.buf.len(),
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overflow_reports_full_size() {
        let mut buf = [0u8; 3];
        let mut out = Out::new(&mut buf);
        out.extend(b"ab");
        out.extend(b"cde");
        out.push(b'f');
        assert_eq!(
            out.finish(),
            Err(EncodeError::BufferTooSmall {
                needed: 6,
                available: 3
            })
        );
        assert_eq!(&buf, b"abc");
    }

    #[test]
    fn exact_fit() {
        let mut buf = [0u8; 3];
        let mut out = Out::new(&mut buf);
        out.extend(b"abc");
        assert_eq!(out.finish(), Ok(3));
    }
}
