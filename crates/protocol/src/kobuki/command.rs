//! Commands (host → robot), encoded into frames and decoded back (for the simulated base).

use super::feedback::ControllerGain;
use super::frame::{FrameBuf, FrameWriter, SubPayload};
use crate::EncodeError;

/// Command sub-payload IDs.
pub mod id {
    /// Base control: speed and radius.
    pub const BASE_CONTROL: u8 = 1;
    /// Sound: a note for a duration.
    pub const SOUND: u8 = 3;
    /// Sound sequence: one of the built-in tunes.
    pub const SOUND_SEQUENCE: u8 = 4;
    /// Request extra: ask for version and UDID sub-payloads.
    pub const REQUEST_EXTRA: u8 = 9;
    /// General-purpose output: digital outputs, power rails and LEDs.
    pub const GP_OUTPUT: u8 = 12;
    /// Set controller gain.
    pub const SET_CONTROLLER_GAIN: u8 = 13;
    /// Get controller gain (answered by controller info).
    pub const GET_CONTROLLER_GAIN: u8 = 14;
}

/// Base control (ID 1): `speed` mm/s and `radius` mm, as the firmware interprets them: radius 0
/// drives straight, radius 1 turns in place (speed = wheel speed, positive counter-clockwise),
/// any other radius drives an arc with `speed` the outer wheel's speed. Build it from a velocity
/// with [`super::BaseControl::from_twist`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct BaseControl {
    /// mm/s (see the type's documentation for which wheel).
    pub speed: i16,
    /// mm; 0 straight, 1 turn in place.
    pub radius: i16,
}

impl BaseControl {
    /// Stop: speed 0, radius 0.
    pub const STOP: BaseControl = BaseControl {
        speed: 0,
        radius: 0,
    };
}

/// The built-in sound sequences (ID 4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SoundSequence {
    /// 0: power on.
    On,
    /// 1: power off.
    Off,
    /// 2: recharge.
    Recharge,
    /// 3: button.
    Button,
    /// 4: error.
    Error,
    /// 5: cleaning start.
    CleaningStart,
    /// 6: cleaning end.
    CleaningEnd,
    /// A value the reference does not name, kept as sent.
    Other(u8),
}

impl SoundSequence {
    /// The wire value.
    pub const fn code(self) -> u8 {
        match self {
            SoundSequence::On => 0,
            SoundSequence::Off => 1,
            SoundSequence::Recharge => 2,
            SoundSequence::Button => 3,
            SoundSequence::Error => 4,
            SoundSequence::CleaningStart => 5,
            SoundSequence::CleaningEnd => 6,
            SoundSequence::Other(v) => v,
        }
    }

    /// From the wire value.
    pub const fn from_code(v: u8) -> Self {
        match v {
            0 => SoundSequence::On,
            1 => SoundSequence::Off,
            2 => SoundSequence::Recharge,
            3 => SoundSequence::Button,
            4 => SoundSequence::Error,
            5 => SoundSequence::CleaningStart,
            6 => SoundSequence::CleaningEnd,
            v => SoundSequence::Other(v),
        }
    }
}

/// A note (ID 3): `note` = 1 / (f · 2.75 µs), for `duration_ms`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Sound {
    /// Timer period: 1 / (f · 2.75e-6).
    pub note: u16,
    /// Duration in ms.
    pub duration_ms: u8,
}

impl Sound {
    /// The tone generator's tick in seconds.
    pub const TICK_S: f64 = 2.75e-6;

    /// A tone of `hz` (clamped to what the 16-bit period can express, ≈ 5.6 Hz–364 kHz).
    pub fn from_hz(hz: f64, duration_ms: u8) -> Self {
        let period = if hz.is_finite() && hz > 0.0 {
            1.0 / (hz * Self::TICK_S)
        } else {
            0.0
        };
        Sound {
            note: period.round().clamp(1.0, f64::from(u16::MAX)) as u16,
            duration_ms,
        }
    }

    /// The frequency in Hz (0 for a zero period).
    pub fn hz(&self) -> f64 {
        if self.note == 0 {
            0.0
        } else {
            1.0 / (f64::from(self.note) * Self::TICK_S)
        }
    }
}

/// Which extra sub-payloads to request (ID 9).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct RequestExtra(pub u16);

impl RequestExtra {
    /// Hardware version (feedback ID 10).
    pub const HARDWARE_VERSION: u16 = 0x01;
    /// Firmware version (feedback ID 11).
    pub const FIRMWARE_VERSION: u16 = 0x02;
    /// Unique device ID (feedback ID 19).
    pub const UDID: u16 = 0x08;
    /// All three.
    pub const ALL: RequestExtra = RequestExtra(0x0B);
}

/// LED colour of the general-purpose output register.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Led {
    /// Off.
    Off,
    /// Red.
    Red,
    /// Green.
    Green,
    /// Red and green together.
    Orange,
}

/// A switchable power rail of the general-purpose output register.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Rail {
    /// 3.3 V.
    V3_3,
    /// 5 V.
    V5,
    /// 12 V, 5 A.
    V12_5A,
    /// 12 V, 1.5 A.
    V12_1_5A,
}

/// The general-purpose output register (ID 12): digital outputs, power rails and LEDs in one
/// word. Each command replaces the whole register, so change it through these methods on the one
/// value the host keeps: switching an LED then keeps the rails powered. The default has every
/// rail on and the rest off (0x00F0), the base's power-on state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct GpOutput(pub u16);

impl Default for GpOutput {
    fn default() -> Self {
        GpOutput::POWER_ON
    }
}

impl GpOutput {
    /// All rails on, LEDs and digital outputs off.
    pub const POWER_ON: GpOutput = GpOutput(0x00F0);
    const LED1_SHIFT: u16 = 8;
    const LED2_SHIFT: u16 = 10;

    const fn rail_bit(rail: Rail) -> u16 {
        match rail {
            Rail::V3_3 => 0x10,
            Rail::V5 => 0x20,
            Rail::V12_5A => 0x40,
            Rail::V12_1_5A => 0x80,
        }
    }

    const fn led_bits(led: Led) -> u16 {
        match led {
            Led::Off => 0,
            Led::Red => 1,
            Led::Green => 2,
            Led::Orange => 3,
        }
    }

    const fn led_from(bits: u16) -> Led {
        match bits & 3 {
            0 => Led::Off,
            1 => Led::Red,
            2 => Led::Green,
            _ => Led::Orange,
        }
    }

    /// LED 1 set to `led`, everything else kept.
    pub const fn with_led1(self, led: Led) -> Self {
        GpOutput(self.0 & !(3 << Self::LED1_SHIFT) | Self::led_bits(led) << Self::LED1_SHIFT)
    }

    /// LED 2 set to `led`, everything else kept.
    pub const fn with_led2(self, led: Led) -> Self {
        GpOutput(self.0 & !(3 << Self::LED2_SHIFT) | Self::led_bits(led) << Self::LED2_SHIFT)
    }

    /// `rail` switched on or off, everything else kept.
    pub const fn with_rail(self, rail: Rail, on: bool) -> Self {
        let bit = Self::rail_bit(rail);
        GpOutput(if on { self.0 | bit } else { self.0 & !bit })
    }

    /// Digital output `channel` (0–3) set, everything else kept; other channels are ignored.
    pub const fn with_digital(self, channel: u8, on: bool) -> Self {
        if channel > 3 {
            return self;
        }
        let bit = 1 << channel;
        GpOutput(if on { self.0 | bit } else { self.0 & !bit })
    }

    /// LED 1's colour.
    pub const fn led1(self) -> Led {
        Self::led_from(self.0 >> Self::LED1_SHIFT)
    }

    /// LED 2's colour.
    pub const fn led2(self) -> Led {
        Self::led_from(self.0 >> Self::LED2_SHIFT)
    }

    /// Whether `rail` is on.
    pub const fn rail(self, rail: Rail) -> bool {
        self.0 & Self::rail_bit(rail) != 0
    }

    /// Digital output `channel` (0–3).
    pub const fn digital(self, channel: u8) -> bool {
        channel < 4 && self.0 & (1 << channel) != 0
    }
}

/// One command sub-payload.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Command {
    /// ID 1.
    BaseControl(BaseControl),
    /// ID 3.
    Sound(Sound),
    /// ID 4.
    SoundSequence(SoundSequence),
    /// ID 9.
    RequestExtra(RequestExtra),
    /// ID 12.
    GpOutput(GpOutput),
    /// ID 13.
    SetControllerGain(ControllerGain),
    /// ID 14.
    GetControllerGain,
}

impl Command {
    /// Decodes one sub-payload; `None` for an unknown ID or a SLEN that does not fit.
    pub fn parse(sub: SubPayload<'_>) -> Option<Command> {
        let d = sub.data;
        let u16_at = |i: usize| u16::from_le_bytes([d[i], d[i + 1]]);
        Some(match (sub.id, d.len()) {
            (id::BASE_CONTROL, 4) => Command::BaseControl(BaseControl {
                speed: u16_at(0) as i16,
                radius: u16_at(2) as i16,
            }),
            (id::SOUND, 3) => Command::Sound(Sound {
                note: u16_at(0),
                duration_ms: d[2],
            }),
            (id::SOUND_SEQUENCE, 1) => Command::SoundSequence(SoundSequence::from_code(d[0])),
            (id::REQUEST_EXTRA, 2) => Command::RequestExtra(RequestExtra(u16_at(0))),
            (id::GP_OUTPUT, 2) => Command::GpOutput(GpOutput(u16_at(0))),
            (id::SET_CONTROLLER_GAIN, _) => Command::SetControllerGain(ControllerGain::parse(d)?),
            (id::GET_CONTROLLER_GAIN, 1) => Command::GetControllerGain,
            _ => return None,
        })
    }

    /// Whether `id` is a command this module knows.
    pub const fn is_known_id(sub_id: u8) -> bool {
        matches!(
            sub_id,
            id::BASE_CONTROL
                | id::SOUND
                | id::SOUND_SEQUENCE
                | id::REQUEST_EXTRA
                | id::GP_OUTPUT
                | id::SET_CONTROLLER_GAIN
                | id::GET_CONTROLLER_GAIN
        )
    }

    /// Appends this as a sub-payload.
    pub fn write(&self, w: &mut FrameWriter<'_>) {
        match *self {
            Command::BaseControl(BaseControl { speed, radius }) => {
                let [s0, s1] = speed.to_le_bytes();
                let [r0, r1] = radius.to_le_bytes();
                w.sub_payload(id::BASE_CONTROL, &[s0, s1, r0, r1]);
            }
            Command::Sound(Sound { note, duration_ms }) => {
                let [n0, n1] = note.to_le_bytes();
                w.sub_payload(id::SOUND, &[n0, n1, duration_ms]);
            }
            Command::SoundSequence(s) => {
                w.sub_payload(id::SOUND_SEQUENCE, &[s.code()]);
            }
            Command::RequestExtra(RequestExtra(flags)) => {
                w.sub_payload(id::REQUEST_EXTRA, &flags.to_le_bytes());
            }
            Command::GpOutput(GpOutput(bits)) => {
                w.sub_payload(id::GP_OUTPUT, &bits.to_le_bytes());
            }
            Command::SetControllerGain(g) => g.write(id::SET_CONTROLLER_GAIN, w),
            Command::GetControllerGain => {
                w.sub_payload(id::GET_CONTROLLER_GAIN, &[0]);
            }
        }
    }

    /// Encodes this command alone as one frame into `buf`; returns the frame length (at most 19).
    pub fn encode(&self, buf: &mut [u8]) -> Result<usize, EncodeError> {
        let mut w = FrameWriter::new(buf);
        self.write(&mut w);
        w.finish()
    }

    /// Encodes this command alone as one frame in a stack buffer.
    pub fn to_frame(&self) -> FrameBuf {
        // Invariant: every command is 3 to 15 payload bytes, within a frame's limits.
        FrameBuf::build(|w| self.write(w)).expect("a single command always fits a frame")
    }

    /// Encodes several commands in one frame (at most 255 payload bytes).
    pub fn frame_of(commands: &[Command]) -> Result<FrameBuf, EncodeError> {
        FrameBuf::build(|w| {
            for c in commands {
                c.write(w);
            }
        })
    }
}

impl From<BaseControl> for Command {
    fn from(v: BaseControl) -> Self {
        Command::BaseControl(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_example_frames() {
        assert_eq!(
            Command::BaseControl(BaseControl::STOP)
                .to_frame()
                .as_bytes(),
            &[0xAA, 0x55, 0x06, 0x01, 0x04, 0x00, 0x00, 0x00, 0x00, 0x03]
        );
        assert_eq!(
            Command::BaseControl(BaseControl {
                speed: 100,
                radius: -100
            })
            .to_frame()
            .as_bytes(),
            &[0xAA, 0x55, 0x06, 0x01, 0x04, 0x64, 0x00, 0x9C, 0xFF, 0x04]
        );
        assert_eq!(
            Command::SoundSequence(SoundSequence::On)
                .to_frame()
                .as_bytes(),
            &[0xAA, 0x55, 0x03, 0x04, 0x01, 0x00, 0x06]
        );
        assert_eq!(
            Command::RequestExtra(RequestExtra::ALL)
                .to_frame()
                .as_bytes(),
            &[0xAA, 0x55, 0x04, 0x09, 0x02, 0x0B, 0x00, 0x04]
        );
    }

    #[test]
    fn gp_output_keeps_rails() {
        let g = GpOutput::default()
            .with_led1(Led::Green)
            .with_led2(Led::Red);
        assert_eq!(g.0, 0x00F0 | 0x0200 | 0x0400);
        assert!(g.rail(Rail::V5) && g.rail(Rail::V12_1_5A));
        let g = g.with_led1(Led::Off);
        assert_eq!(g.0, 0x00F0 | 0x0400);
        assert_eq!(g.led2(), Led::Red);
        let g = g
            .with_rail(Rail::V12_5A, false)
            .with_digital(2, true)
            .with_digital(9, true);
        assert_eq!(g.0, 0x00B0 | 0x0400 | 0x0004);
        assert!(g.digital(2) && !g.digital(1) && !g.digital(9));
        assert_eq!(GpOutput(0x0300).led1(), Led::Orange);
    }

    #[test]
    fn sound_from_hz() {
        let s = Sound::from_hz(440.0, 100);
        assert_eq!(s.note, 826); // 1 / (440 · 2.75e-6) = 826.4
        assert!((s.hz() - 440.0).abs() < 1.0);
        assert_eq!(Sound::from_hz(f64::NAN, 1).note, 1);
    }

    #[test]
    fn parse_checks_lengths() {
        assert_eq!(
            Command::parse(SubPayload {
                id: 1,
                data: &[0; 3]
            }),
            None
        );
        assert_eq!(
            Command::parse(SubPayload { id: 14, data: &[0] }),
            Some(Command::GetControllerGain)
        );
        assert_eq!(Command::parse(SubPayload { id: 99, data: &[0] }), None);
        assert!(Command::is_known_id(12) && !Command::is_known_id(2));
    }
}
