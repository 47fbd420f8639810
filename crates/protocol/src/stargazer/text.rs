//! Fixed-capacity ASCII strings for names and values, so decoded frames own their text without
//! allocating.

use core::fmt;

/// Why a string cannot be carried in a StarGazer sentence.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TextError {
    /// Longer than the field's capacity.
    TooLong {
        /// The capacity in bytes.
        capacity: usize,
    },
    /// A byte that is not printable ASCII, or one of the framing characters `~` and `` ` `` (or
    /// `|` in a name); `index` is its position.
    BadByte {
        /// Position of the byte.
        index: usize,
        /// The byte.
        byte: u8,
    },
    /// An empty name.
    Empty,
}

impl fmt::Display for TextError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TextError::TooLong { capacity } => write!(f, "longer than {capacity} bytes"),
            TextError::BadByte { index, byte } => {
                write!(
                    f,
                    "byte 0x{byte:02X} at {index} is not allowed in a StarGazer field"
                )
            }
            TextError::Empty => f.write_str("empty name"),
        }
    }
}

impl std::error::Error for TextError {}

/// Whether `b` may appear inside a sentence body: printable ASCII except the framing characters.
pub(crate) const fn is_body_byte(b: u8) -> bool {
    b >= 0x20 && b <= 0x7E && b != b'~' && b != b'`'
}

/// Printable ASCII of at most `N` bytes (N ≤ 255) without `~` and `` ` ``; a name also excludes
/// `|` (see [`Name`]).
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct Text<const N: usize> {
    bytes: [u8; N],
    len: u8,
}

/// A parameter, command or message name (`MarkHeight`, `CalcStart`, `DeadZone`).
pub type Name = Text<32>;
/// A field value (`2200`, `HLD1S`); may contain `|`.
pub type Value = Text<{ super::MAX_BODY }>;

impl<const N: usize> Default for Text<N> {
    fn default() -> Self {
        Text {
            bytes: [0; N],
            len: 0,
        }
    }
}

impl<const N: usize> Text<N> {
    /// Checks and copies `s`. `allow_bar` permits `|` (values, not names).
    const fn check(s: &[u8], allow_bar: bool) -> Result<Self, TextError> {
        if s.len() > N || N > 255 {
            return Err(TextError::TooLong { capacity: N });
        }
        let mut bytes = [0u8; N];
        let mut i = 0;
        while i < s.len() {
            let b = s[i];
            if !is_body_byte(b) || (!allow_bar && b == b'|') {
                return Err(TextError::BadByte { index: i, byte: b });
            }
            bytes[i] = b;
            i += 1;
        }
        Ok(Text {
            bytes,
            len: s.len() as u8,
        })
    }

    /// A value: printable ASCII, `|` allowed.
    pub const fn value(s: &str) -> Result<Self, TextError> {
        Self::check(s.as_bytes(), true)
    }

    /// A name: printable ASCII without `|`, not empty.
    pub const fn name(s: &str) -> Result<Self, TextError> {
        if s.is_empty() {
            return Err(TextError::Empty);
        }
        Self::check(s.as_bytes(), false)
    }

    /// For literals: panics (at compile time in a `const`) on an invalid name.
    pub const fn literal(s: &str) -> Self {
        match Self::name(s) {
            Ok(t) => t,
            Err(_) => panic!("invalid StarGazer name literal"),
        }
    }

    pub(crate) fn from_body(s: &[u8], allow_bar: bool) -> Option<Self> {
        Self::check(s, allow_bar).ok()
    }

    /// The text.
    pub fn as_str(&self) -> &str {
        // Invariant: only printable ASCII is ever stored, which is valid UTF-8.
        core::str::from_utf8(self.as_bytes()).unwrap_or("")
    }

    /// The bytes.
    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes[..usize::from(self.len)]
    }

    /// Length in bytes.
    pub fn len(&self) -> usize {
        usize::from(self.len)
    }

    /// Whether empty.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

impl<const N: usize> fmt::Debug for Text<N> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self.as_str(), f)
    }
}

impl<const N: usize> fmt::Display for Text<N> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl<const N: usize> PartialEq<str> for Text<N> {
    fn eq(&self, other: &str) -> bool {
        self.as_bytes() == other.as_bytes()
    }
}

impl<const N: usize> PartialEq<&str> for Text<N> {
    fn eq(&self, other: &&str) -> bool {
        self.as_bytes() == other.as_bytes()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation() {
        assert_eq!(Name::name("MarkHeight").unwrap(), "MarkHeight");
        assert_eq!(
            Name::name("a|b"),
            Err(TextError::BadByte {
                index: 1,
                byte: b'|'
            })
        );
        assert!(Value::value("a|b").is_ok());
        assert_eq!(Name::name(""), Err(TextError::Empty));
        assert_eq!(
            Value::value("x`"),
            Err(TextError::BadByte {
                index: 1,
                byte: b'`'
            })
        );
        assert_eq!(
            Value::value("\u{e9}"),
            Err(TextError::BadByte {
                index: 0,
                byte: 0xC3
            })
        );
        assert_eq!(
            Name::name(&"x".repeat(33)),
            Err(TextError::TooLong { capacity: 32 })
        );
        const N: Name = Name::literal("CalcStop");
        assert_eq!(N.as_str(), "CalcStop");
    }
}
