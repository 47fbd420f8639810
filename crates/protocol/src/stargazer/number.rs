//! The StarGazer's decimal fields: `±aaaa.aa`, kept exactly as hundredths.

use crate::wire::Out;

/// A decimal with two fractional digits as the sensor sends it (`-33.12`), held exactly in
/// hundredths (`-3312`), so decoding and re-encoding never changes a digit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Centi(pub i32);

/// The largest magnitude a field can carry: 7 integer digits.
const MAX_HUNDREDTHS: i32 = 999_999_999;

impl Centi {
    /// The value as a float.
    pub fn to_f64(self) -> f64 {
        f64::from(self.0) / 100.0
    }

    /// The nearest representable value; `None` when not finite or beyond 7 integer digits.
    pub fn from_f64(v: f64) -> Option<Centi> {
        let h = (v * 100.0).round();
        (h.is_finite() && h.abs() <= f64::from(MAX_HUNDREDTHS)).then_some(Centi(h as i32))
    }

    /// Parses `[+|-]digits[.digits]`: 1–7 integer digits; fractional digits beyond the second
    /// are truncated (the sensor itself truncates to two).
    pub fn parse(s: &[u8]) -> Option<Centi> {
        let (negative, s) = match s.first() {
            Some(b'+') => (false, &s[1..]),
            Some(b'-') => (true, &s[1..]),
            _ => (false, s),
        };
        let (int, frac) = match s.iter().position(|&b| b == b'.') {
            Some(dot) => (&s[..dot], Some(&s[dot + 1..])),
            None => (s, None),
        };
        if int.is_empty() || int.len() > 7 || !int.iter().all(u8::is_ascii_digit) {
            return None;
        }
        let mut h: i32 = 0;
        for &d in int {
            h = h * 10 + i32::from(d - b'0');
        }
        h *= 100;
        if let Some(frac) = frac {
            if frac.is_empty() || frac.len() > 16 || !frac.iter().all(u8::is_ascii_digit) {
                return None;
            }
            let tenths = frac.first().map_or(0, |d| i32::from(d - b'0'));
            let hundredths = frac.get(1).map_or(0, |d| i32::from(d - b'0'));
            h += tenths * 10 + hundredths;
        }
        Some(Centi(if negative { -h } else { h }))
    }

    /// Writes `±i.ff` (`signed`) or `i.ff`; fails beyond 7 integer digits.
    pub(crate) fn write(self, out: &mut Out<'_>, signed: bool) -> Result<(), &'static str> {
        if self.0.unsigned_abs() > MAX_HUNDREDTHS as u32 {
            return Err("decimal field beyond 7 integer digits");
        }
        if self.0 < 0 {
            out.push(b'-');
        } else if signed {
            out.push(b'+');
        }
        let a = self.0.unsigned_abs();
        write_uint(out, a / 100);
        out.push(b'.');
        out.push(b'0' + (a / 10 % 10) as u8);
        out.push(b'0' + (a % 10) as u8);
        Ok(())
    }
}

/// Writes an unsigned integer in decimal.
pub(crate) fn write_uint(out: &mut Out<'_>, mut v: u32) {
    let mut digits = [0u8; 10];
    let mut n = 0;
    loop {
        digits[n] = b'0' + (v % 10) as u8;
        n += 1;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    for k in (0..n).rev() {
        out.push(digits[k]);
    }
}

/// Parses a landmark ID: 1–9 decimal digits.
pub(crate) fn parse_id(s: &[u8]) -> Option<u32> {
    if s.is_empty() || s.len() > 9 || !s.iter().all(u8::is_ascii_digit) {
        return None;
    }
    Some(s.iter().fold(0u32, |a, &d| a * 10 + u32::from(d - b'0')))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fmt(c: Centi, signed: bool) -> String {
        let mut buf = [0u8; 32];
        let mut out = Out::new(&mut buf);
        c.write(&mut out, signed).unwrap();
        let n = out.finish().unwrap();
        String::from_utf8(buf[..n].to_vec()).unwrap()
    }

    #[test]
    fn parse_forms() {
        assert_eq!(Centi::parse(b"+175.16"), Some(Centi(17516)));
        assert_eq!(Centi::parse(b"-3.66"), Some(Centi(-366)));
        assert_eq!(Centi::parse(b"-0.05"), Some(Centi(-5)));
        assert_eq!(Centi::parse(b"240"), Some(Centi(24000)));
        assert_eq!(Centi::parse(b"12.0"), Some(Centi(1200)));
        assert_eq!(Centi::parse(b"1.239"), Some(Centi(123)));
        for bad in [
            &b""[..],
            b"+",
            b"1.",
            b".5",
            b"1.2.3",
            b"12a",
            b"--1",
            b"12345678.00",
            b" 1",
        ] {
            assert_eq!(
                Centi::parse(bad),
                None,
                "{:?}",
                String::from_utf8_lossy(bad)
            );
        }
    }

    #[test]
    fn format_forms() {
        assert_eq!(fmt(Centi(17516), true), "+175.16");
        assert_eq!(fmt(Centi(-5), true), "-0.05");
        assert_eq!(fmt(Centi(0), true), "+0.00");
        assert_eq!(fmt(Centi(24000), false), "240.00");
        assert_eq!(Centi::from_f64(-33.124), Some(Centi(-3312)));
        assert_eq!(Centi::from_f64(f64::NAN), None);
    }

    #[test]
    fn ids() {
        assert_eq!(parse_id(b"24610"), Some(24610));
        assert_eq!(parse_id(b""), None);
        assert_eq!(parse_id(b"1234567890"), None);
        assert_eq!(parse_id(b"+4"), None);
    }
}
