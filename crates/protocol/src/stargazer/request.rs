//! Sentences from the host (`#` write or command, `@` read): formatted for the sensor, and decoded
//! back for the simulated sensor.

use super::SentenceBuf;
use super::framer::{ETX, STX};
use super::reply::{ParseError, Reply, name_value, write_name_value};
use super::text::{Name, TextError, Value};
use crate::EncodeError;
use crate::wire::Out;

/// Parameter and command names of the vendor guides.
pub mod names {
    use super::Name;
    /// Firmware version (read-only).
    pub const VERSION: Name = Name::literal("Version");
    /// Number of landmark IDs in use.
    pub const ID_NUM: Name = Name::literal("IDNum");
    /// Reference landmark ID (map origin).
    pub const REF_ID: Name = Name::literal("RefID");
    /// Fixed height (`Yes`/`No`).
    pub const HEIGHT_FIX: Name = Name::literal("HeightFix");
    /// Landmark height in mm.
    pub const MARK_HEIGHT: Name = Name::literal("MarkHeight");
    /// Landmark type (`HLD1S` … `HLD3L`).
    pub const MARK_TYPE: Name = Name::literal("MarkType");
    /// `Alone` or `Map`.
    pub const MARK_MODE: Name = Name::literal("MarkMode");
    /// Serial speed.
    pub const BAUD_RATE: Name = Name::literal("BaudRate");
    /// Map building `Start`/`Stop`.
    pub const MAP_MODE: Name = Name::literal("MapMode");
    /// Start measuring.
    pub const CALC_START: Name = Name::literal("CalcStart");
    /// Stop measuring.
    pub const CALC_STOP: Name = Name::literal("CalcStop");
    /// Commit parameters to flash.
    pub const SET_END: Name = Name::literal("SetEnd");
    /// Measure the landmark height.
    pub const HEIGHT_CALC: Name = Name::literal("HeightCalc");
    /// Reset all parameters to the defaults.
    pub const RESET: Name = Name::literal("Reset");
    /// Sent by the sensor when a flash write finished.
    pub const PARAMETER_UPDATE: Name = Name::literal("ParameterUpdate");
}

/// A sentence from the host.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Request {
    /// `~#Name`` (a command such as `CalcStart`) or `~#Name|Value`` (a parameter write).
    Write {
        /// Parameter or command name.
        name: Name,
        /// The value to write.
        value: Option<Value>,
    },
    /// `~@Name``: read a parameter; answered by `~!Name`` then `~$Name|Value``.
    Read {
        /// Parameter name.
        name: Name,
    },
}

impl Request {
    /// `~#CalcStart``.
    pub const CALC_START: Request = Request::Write {
        name: names::CALC_START,
        value: None,
    };
    /// `~#CalcStop``.
    pub const CALC_STOP: Request = Request::Write {
        name: names::CALC_STOP,
        value: None,
    };
    /// `~#SetEnd``.
    pub const SET_END: Request = Request::Write {
        name: names::SET_END,
        value: None,
    };
    /// `~#HeightCalc``.
    pub const HEIGHT_CALC: Request = Request::Write {
        name: names::HEIGHT_CALC,
        value: None,
    };
    /// `~#Reset``.
    pub const RESET: Request = Request::Write {
        name: names::RESET,
        value: None,
    };

    /// `~#name``: an execution command.
    pub fn command(name: &str) -> Result<Request, TextError> {
        Ok(Request::Write {
            name: Name::name(name)?,
            value: None,
        })
    }

    /// `~#name|value``: a parameter write.
    pub fn write(name: &str, value: &str) -> Result<Request, TextError> {
        Ok(Request::Write {
            name: Name::name(name)?,
            value: Some(Value::value(value)?),
        })
    }

    /// `~@name``: a parameter read.
    pub fn read(name: &str) -> Result<Request, TextError> {
        Ok(Request::Read {
            name: Name::name(name)?,
        })
    }

    /// The name this request carries.
    pub fn name(&self) -> &Name {
        match self {
            Request::Write { name, .. } | Request::Read { name } => name,
        }
    }

    /// Whether this is a parameter write that takes effect only after `SetEnd`.
    pub fn needs_set_end(&self) -> bool {
        matches!(self, Request::Write { name, value: Some(_) } if *name != names::MAP_MODE)
    }

    /// Whether the sensor writes its flash after acknowledging this, then sends
    /// `~!ParameterUpdate`` (SetEnd, HeightCalc).
    pub fn awaits_parameter_update(&self) -> bool {
        matches!(self, Request::Write { name, value: None } if *name == names::SET_END || *name == names::HEIGHT_CALC)
    }

    /// Whether `reply` is this request's acknowledgement: `~!Name`` with the same name (and for
    /// a write with a value, any echoed value — the caller sees what the sensor echoed).
    pub fn is_acked_by(&self, reply: &Reply) -> bool {
        matches!(reply, Reply::Ack { name, .. } if name == self.name())
    }

    /// The acknowledgement the sensor sends for this request (device side).
    pub fn ack(&self) -> Reply {
        match *self {
            Request::Write { name, value } => Reply::Ack { name, value },
            Request::Read { name } => Reply::Ack { name, value: None },
        }
    }

    /// Decodes a sentence's type character and body.
    pub fn parse(kind: u8, body: &[u8]) -> Result<Request, ParseError> {
        match kind {
            b'#' => name_value(body).map(|(name, value)| Request::Write { name, value }),
            b'@' => match name_value(body)? {
                (name, None) => Ok(Request::Read { name }),
                (_, Some(_)) => Err(ParseError("read request with a value")),
            },
            b'^' | b'!' | b'$' | b'*' => Err(ParseError("a sensor sentence in the host's stream")),
            _ => Err(ParseError("unknown sentence type")),
        }
    }

    /// Formats this sentence into `buf`; returns its length.
    pub fn encode(&self, buf: &mut [u8]) -> Result<usize, EncodeError> {
        let mut out = Out::new(buf);
        out.push(STX);
        match self {
            Request::Write { name, value } => {
                write_name_value(&mut out, b'#', name, value.as_ref())
            }
            Request::Read { name } => write_name_value(&mut out, b'@', name, None),
        }
        if out.len() - 2 > super::MAX_BODY {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_and_flags() {
        assert_eq!(
            Request::CALC_STOP.to_sentence().unwrap().as_str(),
            "~#CalcStop`"
        );
        let w = Request::write("MarkHeight", "2200").unwrap();
        assert_eq!(w.to_sentence().unwrap().as_str(), "~#MarkHeight|2200`");
        assert!(w.needs_set_end() && !w.awaits_parameter_update());
        assert!(!Request::write("MapMode", "Start").unwrap().needs_set_end());
        assert!(Request::SET_END.awaits_parameter_update());
        let r = Request::read("MarkHeight").unwrap();
        assert_eq!(r.to_sentence().unwrap().as_str(), "~@MarkHeight`");
        assert!(r.is_acked_by(&Reply::Ack {
            name: names::MARK_HEIGHT,
            value: None
        }));
        assert!(!r.is_acked_by(&Reply::Ack {
            name: names::MARK_TYPE,
            value: None
        }));
        assert_eq!(
            Request::parse(b'@', b"A|1"),
            Err(ParseError("read request with a value"))
        );
        assert!(Request::write("Mark|Height", "1").is_err());
    }
}
