//! Sentences from the sensor (`^` results, `!` acks, `$` values, `*` messages): decoded into
//! typed values, and formatted back for the simulated sensor.

use super::framer::{ETX, STX};
use super::number::{Centi, parse_id, write_uint};
use super::text::{Name, Value};
use super::{MAX_BODY, SentenceBuf};
use crate::EncodeError;
use crate::wire::Out;

/// The operating mode a result's letter names.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Mode {
    /// `I`: normal measurement (Alone or Map mode).
    Normal,
    /// `F`: map building.
    MapBuilding,
    /// `Z`: landmark height calculation.
    HeightCalc,
}

impl Mode {
    /// The letter on the wire.
    pub const fn letter(self) -> u8 {
        match self {
            Mode::Normal => b'I',
            Mode::MapBuilding => b'F',
            Mode::HeightCalc => b'Z',
        }
    }

    /// From the letter on the wire.
    pub const fn from_letter(b: u8) -> Option<Mode> {
        match b {
            b'I' => Some(Mode::Normal),
            b'F' => Some(Mode::MapBuilding),
            b'Z' => Some(Mode::HeightCalc),
            _ => None,
        }
    }
}

/// Which of the three result formats a frame used.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Dialect {
    /// Single-ID firmware 2.x: `~^I534|±angle|±x|±y|z`` — mode letter, ID, four numbers.
    ModeLetter(Mode),
    /// Multi-ID firmware: `~^148|angle|x|y|z[|id|angle|x|y|z]`` — landmark count digit (1 or 2)
    /// glued to the first ID. `~^148` is landmark 48.
    Count,
    /// The oldest documentation: `~^I+150.23|-33.12|+12.00|64`` — mode letter, angle, x, y and
    /// the ID last; no z.
    IdLast(Mode),
}

/// One landmark as the sensor sees it: its ID and the sensor's pose relative to it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Landmark {
    /// Landmark ID.
    pub id: u32,
    /// Angle in degrees (−180..180), hundredths exact.
    pub angle_deg: Centi,
    /// x in cm.
    pub x_cm: Centi,
    /// y in cm.
    pub y_cm: Centi,
    /// Height of the landmark in cm; absent in the [`Dialect::IdLast`] format.
    pub z_cm: Option<Centi>,
}

/// A position result (`~^…``): one landmark, or two in the [`Dialect::Count`] format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Pose {
    /// The format it came in (and will be formatted in).
    pub dialect: Dialect,
    /// The first (or only) landmark.
    pub first: Landmark,
    /// The second landmark (count 2; only in [`Dialect::Count`]).
    pub second: Option<Landmark>,
}

impl Pose {
    /// The landmarks, first then second.
    pub fn landmarks(&self) -> impl Iterator<Item = &Landmark> {
        core::iter::once(&self.first).chain(self.second.as_ref())
    }

    /// The mode letter, when the format has one.
    pub fn mode(&self) -> Option<Mode> {
        match self.dialect {
            Dialect::ModeLetter(m) | Dialect::IdLast(m) => Some(m),
            Dialect::Count => None,
        }
    }
}

/// How a DeadZone message was spelled (both occur; see the vendor guides).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DeadZoneSpelling {
    /// `~*DeadZone``.
    Compact,
    /// `~*Dead zone``.
    Spaced,
}

/// A sentence from the sensor.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reply {
    /// `~^…``: a position result.
    Pose(Pose),
    /// `~*DeadZone``: no landmark in view. Matched loosely (case, spaces, `_`, `-`).
    DeadZone(DeadZoneSpelling),
    /// `~!Name[|Value]``: acknowledgement of a command (echo), or `~!ParameterUpdate``.
    Ack {
        /// Echoed name.
        name: Name,
        /// Echoed value.
        value: Option<Value>,
    },
    /// `~$Name|Value``: the value of a read.
    Value {
        /// Parameter name.
        name: Name,
        /// Its value.
        value: Value,
    },
    /// `~*Name[|Value]``: any other message (`~*MAPID|32``, `~*CMOS|Success``).
    Message {
        /// Message name.
        name: Name,
        /// Its value.
        value: Option<Value>,
    },
}

/// Why a sentence did not decode; the text names the problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ParseError(pub &'static str);

impl core::fmt::Display for ParseError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.0)
    }
}

impl std::error::Error for ParseError {}

/// Splits at `|` into at most `N` fields without allocating.
pub(crate) fn split_fields<const N: usize>(body: &[u8]) -> Option<([&[u8]; N], usize)> {
    let mut fields: [&[u8]; N] = [&[]; N];
    let mut n = 0;
    for f in body.split(|&b| b == b'|') {
        *fields.get_mut(n)? = f;
        n += 1;
    }
    Some((fields, n))
}

/// Splits `Name|Value` at the first `|`.
pub(crate) fn name_value(body: &[u8]) -> Result<(Name, Option<Value>), ParseError> {
    let (name, value) = match body.iter().position(|&b| b == b'|') {
        Some(bar) => (&body[..bar], Some(&body[bar + 1..])),
        None => (body, None),
    };
    if name.is_empty() {
        return Err(ParseError("empty name"));
    }
    let name = Name::from_body(name, false).ok_or(ParseError("name longer than 32 bytes"))?;
    let value = match value {
        Some(v) => Some(Value::from_body(v, true).ok_or(ParseError("bad value"))?),
        None => None,
    };
    Ok((name, value))
}

fn is_dead_zone(name: &[u8]) -> bool {
    let mut letters = name.iter().filter(|b| !matches!(b, b' ' | b'_' | b'-'));
    let mut expected = b"deadzone".iter();
    loop {
        match (letters.next(), expected.next()) {
            (None, None) => return true,
            (Some(a), Some(e)) if a.eq_ignore_ascii_case(e) => {}
            _ => return false,
        }
    }
}

fn landmark(
    id: &[u8],
    a: &[u8],
    x: &[u8],
    y: &[u8],
    z: Option<&[u8]>,
) -> Result<Landmark, ParseError> {
    let num = |f: &[u8], what| Centi::parse(f).ok_or(ParseError(what));
    Ok(Landmark {
        id: parse_id(id).ok_or(ParseError("landmark ID is not 1-9 digits"))?,
        angle_deg: num(a, "angle is not a decimal")?,
        x_cm: num(x, "x is not a decimal")?,
        y_cm: num(y, "y is not a decimal")?,
        z_cm: match z {
            Some(z) => Some(num(z, "z is not a decimal")?),
            None => None,
        },
    })
}

fn parse_pose(body: &[u8]) -> Result<Pose, ParseError> {
    let Some((&lead, rest)) = body.split_first() else {
        return Err(ParseError("empty result"));
    };
    let (f, n) = split_fields::<10>(rest).ok_or(ParseError("too many fields in a result"))?;
    if lead.is_ascii_digit() {
        let count = lead - b'0';
        let expected = match count {
            1 => 5,
            2 => 10,
            _ => return Err(ParseError("landmark count is not 1 or 2")),
        };
        if n != expected {
            return Err(ParseError("field count does not match the landmark count"));
        }
        let first = landmark(f[0], f[1], f[2], f[3], Some(f[4]))?;
        let second = if count == 2 {
            Some(landmark(f[5], f[6], f[7], f[8], Some(f[9]))?)
        } else {
            None
        };
        return Ok(Pose {
            dialect: Dialect::Count,
            first,
            second,
        });
    }
    let mode = Mode::from_letter(lead)
        .ok_or(ParseError("result starts with neither I, F, Z nor a digit"))?;
    match n {
        5 => Ok(Pose {
            dialect: Dialect::ModeLetter(mode),
            first: landmark(f[0], f[1], f[2], f[3], Some(f[4]))?,
            second: None,
        }),
        4 => Ok(Pose {
            dialect: Dialect::IdLast(mode),
            first: landmark(f[3], f[0], f[1], f[2], None)?,
            second: None,
        }),
        _ => Err(ParseError("a mode-letter result needs 4 or 5 fields")),
    }
}

impl Reply {
    /// Decodes a sentence's type character and body.
    pub fn parse(kind: u8, body: &[u8]) -> Result<Reply, ParseError> {
        match kind {
            b'^' => parse_pose(body).map(Reply::Pose),
            b'!' => name_value(body).map(|(name, value)| Reply::Ack { name, value }),
            b'$' => match name_value(body)? {
                (name, Some(value)) => Ok(Reply::Value { name, value }),
                (_, None) => Err(ParseError("value sentence without a value")),
            },
            b'*' => {
                let (name, value) = name_value(body)?;
                if value.is_none() && is_dead_zone(name.as_bytes()) {
                    let spelling = if name.as_bytes().contains(&b' ') {
                        DeadZoneSpelling::Spaced
                    } else {
                        DeadZoneSpelling::Compact
                    };
                    Ok(Reply::DeadZone(spelling))
                } else {
                    Ok(Reply::Message { name, value })
                }
            }
            b'#' | b'@' => Err(ParseError("a host command in the sensor's stream")),
            _ => Err(ParseError("unknown sentence type")),
        }
    }

    /// An acknowledgement `~!name`` (`~!name|value`` with a value).
    pub fn ack(name: Name, value: Option<Value>) -> Reply {
        Reply::Ack { name, value }
    }

    /// The ID of a `~*MAPID|id`` message (a landmark newly mapped while map building).
    pub fn map_id(&self) -> Option<u32> {
        match self {
            Reply::Message {
                name,
                value: Some(v),
            } if name.as_str() == "MAPID" => parse_id(v.as_bytes()),
            _ => None,
        }
    }

    /// Whether this is `~!ParameterUpdate`` (the flash write after SetEnd, HeightCalc or map
    /// building finished).
    pub fn is_parameter_update(&self) -> bool {
        matches!(self, Reply::Ack { name, value: None } if name.as_str() == "ParameterUpdate")
    }

    /// Formats this sentence into `buf`, `~` to `` ` ``; returns its length.
    pub fn encode(&self, buf: &mut [u8]) -> Result<usize, EncodeError> {
        let mut out = Out::new(buf);
        out.push(STX);
        match self {
            Reply::Pose(p) => {
                out.push(b'^');
                write_pose(&mut out, p).map_err(EncodeError::Unrepresentable)?;
            }
            Reply::DeadZone(DeadZoneSpelling::Compact) => out.extend(b"*DeadZone"),
            Reply::DeadZone(DeadZoneSpelling::Spaced) => out.extend(b"*Dead zone"),
            Reply::Ack { name, value } => write_name_value(&mut out, b'!', name, value.as_ref()),
            Reply::Value { name, value } => write_name_value(&mut out, b'$', name, Some(value)),
            Reply::Message { name, value } => {
                write_name_value(&mut out, b'*', name, value.as_ref())
            }
        }
        if out.len() - 2 > MAX_BODY {
            return Err(EncodeError::Unrepresentable(
                "sentence body longer than the decoders accept",
            ));
        }
        out.push(ETX);
        out.finish()
    }

    /// Formats this sentence into a stack buffer.
    pub fn to_sentence(&self) -> Result<SentenceBuf, EncodeError> {
        SentenceBuf::build(|buf| self.encode(buf))
    }
}

pub(crate) fn write_name_value(out: &mut Out<'_>, kind: u8, name: &Name, value: Option<&Value>) {
    out.push(kind);
    out.extend(name.as_bytes());
    if let Some(v) = value {
        out.push(b'|');
        out.extend(v.as_bytes());
    }
}

fn write_landmark_numbers(out: &mut Out<'_>, l: &Landmark) -> Result<(), &'static str> {
    l.angle_deg.write(out, true)?;
    out.push(b'|');
    l.x_cm.write(out, true)?;
    out.push(b'|');
    l.y_cm.write(out, true)
}

fn write_z(out: &mut Out<'_>, l: &Landmark) -> Result<(), &'static str> {
    let z = l
        .z_cm
        .ok_or("this result format needs the landmark height z")?;
    out.push(b'|');
    z.write(out, false)
}

fn check_id(id: u32) -> Result<u32, &'static str> {
    if id > 999_999_999 {
        Err("landmark ID beyond 9 digits")
    } else {
        Ok(id)
    }
}

fn write_pose(out: &mut Out<'_>, p: &Pose) -> Result<(), &'static str> {
    match p.dialect {
        Dialect::ModeLetter(mode) => {
            if p.second.is_some() {
                return Err("a mode-letter result carries one landmark");
            }
            out.push(mode.letter());
            write_uint(out, check_id(p.first.id)?);
            out.push(b'|');
            write_landmark_numbers(out, &p.first)?;
            write_z(out, &p.first)
        }
        Dialect::Count => {
            out.push(if p.second.is_some() { b'2' } else { b'1' });
            for (k, l) in p.landmarks().enumerate() {
                if k > 0 {
                    out.push(b'|');
                }
                write_uint(out, check_id(l.id)?);
                out.push(b'|');
                write_landmark_numbers(out, l)?;
                write_z(out, l)?;
            }
            Ok(())
        }
        Dialect::IdLast(mode) => {
            if p.second.is_some() {
                return Err("an ID-last result carries one landmark");
            }
            if p.first.z_cm.is_some() {
                return Err("an ID-last result has no z");
            }
            out.push(mode.letter());
            write_landmark_numbers(out, &p.first)?;
            out.push(b'|');
            write_uint(out, check_id(p.first.id)?);
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Reply, ParseError> {
        let b = s.as_bytes();
        assert!(b[0] == b'~' && b[b.len() - 1] == b'`');
        Reply::parse(b[1], &b[2..b.len() - 1])
    }

    #[test]
    fn dead_zone_spellings() {
        assert_eq!(
            parse("~*DeadZone`"),
            Ok(Reply::DeadZone(DeadZoneSpelling::Compact))
        );
        assert_eq!(
            parse("~*Dead zone`"),
            Ok(Reply::DeadZone(DeadZoneSpelling::Spaced))
        );
        assert_eq!(
            parse("~*DEAD_ZONE`"),
            Ok(Reply::DeadZone(DeadZoneSpelling::Compact))
        );
        assert!(matches!(parse("~*DeadZones`"), Ok(Reply::Message { .. })));
        assert!(matches!(parse("~*Dead`"), Ok(Reply::Message { .. })));
    }

    #[test]
    fn malformed_results() {
        for bad in [
            "~^`",
            "~^3148|1|2|3|4`",
            "~^148|1|2|3`",
            "~^248|1.0|2|3|4`",
            "~^X5|1|2|3|4`",
            "~^I5|1|2|3|4|5|6`",
            "~^I534|+175.16|abc|-33.58|200.33`",
            "~^2I+58.48|-33.12|+12.00|240.00`",
            "~^1|1|2|3|4`",
            "~#CalcStart`",
            "~%x`",
            "~$Name`",
            "~!|2`",
        ] {
            assert!(parse(bad).is_err(), "{bad} should not decode");
        }
    }

    #[test]
    fn messages() {
        let r = parse("~*MAPID|32`").unwrap();
        assert_eq!(r.map_id(), Some(32));
        assert!(parse("~!ParameterUpdate`").unwrap().is_parameter_update());
        assert!(!parse("~!ParameterUpdate|1`").unwrap().is_parameter_update());
    }

    #[test]
    fn encode_rejects_inconsistent_poses() {
        let l = Landmark {
            id: 5,
            z_cm: None,
            ..Default::default()
        };
        let p = |dialect, first, second| {
            Reply::Pose(Pose {
                dialect,
                first,
                second,
            })
        };
        assert!(
            p(Dialect::ModeLetter(Mode::Normal), l, None)
                .to_sentence()
                .is_err()
        );
        assert!(
            p(Dialect::IdLast(Mode::Normal), l, Some(l))
                .to_sentence()
                .is_err()
        );
        let with_z = Landmark {
            z_cm: Some(Centi(100)),
            ..l
        };
        assert!(
            p(Dialect::IdLast(Mode::Normal), with_z, None)
                .to_sentence()
                .is_err()
        );
        assert!(
            p(Dialect::ModeLetter(Mode::Normal), with_z, Some(with_z))
                .to_sentence()
                .is_err()
        );
        assert_eq!(
            p(Dialect::Count, with_z, None)
                .to_sentence()
                .unwrap()
                .as_str(),
            "~^15|+0.00|+0.00|+0.00|1.00`"
        );
    }
}
