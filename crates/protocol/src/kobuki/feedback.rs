//! Feedback sub-payloads (robot → host), decoded into typed values and encoded back.
//!
//! Layouts follow the protocol reference; multi-byte fields are little-endian. Each type decodes
//! from the data of its sub-payload (`parse`, `None` when SLEN does not fit the layout) and writes
//! itself as a sub-payload (`write`), so the host decodes and the simulated device encodes with the
//! same code.

use super::flags::{Bumper, Buttons, Charger, Cliff, Overcurrent, WheelDrop};
use super::frame::{FrameBuf, FrameWriter, SubPayload, is_well_formed, sub_payloads};
use crate::EncodeError;

/// Feedback sub-payload IDs.
pub mod id {
    /// Basic sensor data (streamed).
    pub const BASIC_SENSOR: u8 = 1;
    /// Docking IR (streamed).
    pub const DOCKING_IR: u8 = 3;
    /// Inertial sensor (streamed).
    pub const INERTIAL: u8 = 4;
    /// Cliff sensor ADC (streamed).
    pub const CLIFF: u8 = 5;
    /// Motor current (streamed).
    pub const CURRENT: u8 = 6;
    /// Hardware version (on request).
    pub const HARDWARE_VERSION: u8 = 10;
    /// Firmware version (on request).
    pub const FIRMWARE_VERSION: u8 = 11;
    /// Raw 3-axis gyro (streamed).
    pub const RAW_GYRO: u8 = 13;
    /// General-purpose input (streamed).
    pub const GP_INPUT: u8 = 16;
    /// Unique device ID (on request).
    pub const UDID: u8 = 19;
    /// Controller info (on request, answer to Get Controller Gain).
    pub const CONTROLLER_INFO: u8 = 21;
}

fn u16_at(d: &[u8], i: usize) -> u16 {
    u16::from_le_bytes([d[i], d[i + 1]])
}

fn i16_at(d: &[u8], i: usize) -> i16 {
    i16::from_le_bytes([d[i], d[i + 1]])
}

fn u32_at(d: &[u8], i: usize) -> u32 {
    u32::from_le_bytes([d[i], d[i + 1], d[i + 2], d[i + 3]])
}

/// Basic sensor data (ID 1, 15 bytes), every 20 ms.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BasicSensor {
    /// Firmware timestamp in ms; wraps at 65536.
    pub timestamp_ms: u16,
    /// Bumper contacts.
    pub bumper: Bumper,
    /// Dropped wheels.
    pub wheel_drop: WheelDrop,
    /// Cliff sensors.
    pub cliff: Cliff,
    /// Left wheel encoder (ticks, wraps; increasing = forward).
    pub left_encoder: u16,
    /// Right wheel encoder (ticks, wraps; increasing = forward).
    pub right_encoder: u16,
    /// Left motor PWM.
    pub left_pwm: i8,
    /// Right motor PWM.
    pub right_pwm: i8,
    /// Touch buttons.
    pub buttons: Buttons,
    /// Charger state.
    pub charger: Charger,
    /// Battery voltage in 0.1 V.
    pub battery_dv: u8,
    /// Motor overcurrent.
    pub overcurrent: Overcurrent,
}

impl BasicSensor {
    /// SLEN of this sub-payload.
    pub const LEN: usize = 15;
    /// Battery below this (in 0.1 V) is low.
    pub const BATTERY_LOW_DV: u8 = 140;
    /// Battery below this (in 0.1 V) is dangerous.
    pub const BATTERY_DANGEROUS_DV: u8 = 132;

    /// Decodes the sub-payload data.
    #[inline]
    pub fn parse(d: &[u8]) -> Option<Self> {
        (d.len() == Self::LEN).then(|| BasicSensor {
            timestamp_ms: u16_at(d, 0),
            bumper: Bumper(d[2]),
            wheel_drop: WheelDrop(d[3]),
            cliff: Cliff(d[4]),
            left_encoder: u16_at(d, 5),
            right_encoder: u16_at(d, 7),
            left_pwm: d[9] as i8,
            right_pwm: d[10] as i8,
            buttons: Buttons(d[11]),
            charger: Charger(d[12]),
            battery_dv: d[13],
            overcurrent: Overcurrent(d[14]),
        })
    }

    /// Appends this as a sub-payload.
    pub fn write(&self, w: &mut FrameWriter<'_>) {
        let [t0, t1] = self.timestamp_ms.to_le_bytes();
        let [l0, l1] = self.left_encoder.to_le_bytes();
        let [r0, r1] = self.right_encoder.to_le_bytes();
        w.sub_payload(
            id::BASIC_SENSOR,
            &[
                t0,
                t1,
                self.bumper.0,
                self.wheel_drop.0,
                self.cliff.0,
                l0,
                l1,
                r0,
                r1,
                self.left_pwm as u8,
                self.right_pwm as u8,
                self.buttons.0,
                self.charger.0,
                self.battery_dv,
                self.overcurrent.0,
            ],
        );
    }

    /// Battery voltage in volts.
    pub fn battery_volts(&self) -> f32 {
        f32::from(self.battery_dv) / 10.0
    }

    /// Whether a bumper, cliff or wheel-drop sensor is active: the conditions the host must stop
    /// for (firmware ≥ 1.1.2 has no onboard safety controller).
    pub fn hazard(&self) -> bool {
        self.bumper.any() || self.cliff.any() || self.wheel_drop.any()
    }
}

/// Docking IR receivers (ID 3, 3 bytes).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DockingIr {
    /// Right receiver.
    pub right: u8,
    /// Central receiver.
    pub central: u8,
    /// Left receiver.
    pub left: u8,
}

impl DockingIr {
    /// SLEN of this sub-payload.
    pub const LEN: usize = 3;

    /// Decodes the sub-payload data.
    #[inline]
    pub fn parse(d: &[u8]) -> Option<Self> {
        (d.len() == Self::LEN).then(|| DockingIr {
            right: d[0],
            central: d[1],
            left: d[2],
        })
    }

    /// Appends this as a sub-payload.
    pub fn write(&self, w: &mut FrameWriter<'_>) {
        w.sub_payload(id::DOCKING_IR, &[self.right, self.central, self.left]);
    }
}

/// Inertial sensor (ID 4, 7 bytes): the firmware's integrated heading.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Inertial {
    /// Heading in 0.01°.
    pub angle: i16,
    /// Yaw rate in 0.01°/s.
    pub angle_rate: i16,
    /// Bytes 4–6, unused by the firmware; kept so a frame re-encodes byte for byte.
    pub unused: [u8; 3],
}

impl Inertial {
    /// SLEN of this sub-payload.
    pub const LEN: usize = 7;

    /// Decodes the sub-payload data.
    #[inline]
    pub fn parse(d: &[u8]) -> Option<Self> {
        (d.len() == Self::LEN).then(|| Inertial {
            angle: i16_at(d, 0),
            angle_rate: i16_at(d, 2),
            unused: [d[4], d[5], d[6]],
        })
    }

    /// Appends this as a sub-payload.
    pub fn write(&self, w: &mut FrameWriter<'_>) {
        let [a0, a1] = self.angle.to_le_bytes();
        let [r0, r1] = self.angle_rate.to_le_bytes();
        let [u0, u1, u2] = self.unused;
        w.sub_payload(id::INERTIAL, &[a0, a1, r0, r1, u0, u1, u2]);
    }

    /// Heading in degrees.
    pub fn angle_deg(&self) -> f64 {
        f64::from(self.angle) / 100.0
    }

    /// Yaw rate in degrees per second.
    pub fn angle_rate_deg_s(&self) -> f64 {
        f64::from(self.angle_rate) / 100.0
    }
}

/// Cliff sensor ADC readings (ID 5, 6 bytes): 0–4095 for 0–3.3 V.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CliffAdc {
    /// Right sensor.
    pub right: u16,
    /// Central sensor.
    pub central: u16,
    /// Left sensor.
    pub left: u16,
}

impl CliffAdc {
    /// SLEN of this sub-payload.
    pub const LEN: usize = 6;

    /// Decodes the sub-payload data.
    #[inline]
    pub fn parse(d: &[u8]) -> Option<Self> {
        (d.len() == Self::LEN).then(|| CliffAdc {
            right: u16_at(d, 0),
            central: u16_at(d, 2),
            left: u16_at(d, 4),
        })
    }

    /// Appends this as a sub-payload.
    pub fn write(&self, w: &mut FrameWriter<'_>) {
        let [r0, r1] = self.right.to_le_bytes();
        let [c0, c1] = self.central.to_le_bytes();
        let [l0, l1] = self.left.to_le_bytes();
        w.sub_payload(id::CLIFF, &[r0, r1, c0, c1, l0, l1]);
    }
}

/// Motor current (ID 6, 2 bytes) in 10 mA units.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Current {
    /// Left motor.
    pub left: u8,
    /// Right motor.
    pub right: u8,
}

impl Current {
    /// SLEN of this sub-payload.
    pub const LEN: usize = 2;

    /// Decodes the sub-payload data.
    #[inline]
    pub fn parse(d: &[u8]) -> Option<Self> {
        (d.len() == Self::LEN).then(|| Current {
            left: d[0],
            right: d[1],
        })
    }

    /// Appends this as a sub-payload.
    pub fn write(&self, w: &mut FrameWriter<'_>) {
        w.sub_payload(id::CURRENT, &[self.left, self.right]);
    }

    /// Left motor current in amperes.
    pub fn left_amps(&self) -> f32 {
        f32::from(self.left) / 100.0
    }

    /// Right motor current in amperes.
    pub fn right_amps(&self) -> f32 {
        f32::from(self.right) / 100.0
    }
}

/// A hardware or firmware version (IDs 10 and 11).
///
/// Current firmware sends 4 bytes `patch, minor, major, 0`; the first firmware versions sent a
/// 2-byte number whose decimal digits are the version (104 = 1.0.4). That form is kept in
/// `legacy` so the sub-payload re-encodes as it came.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Version {
    /// Major version.
    pub major: u8,
    /// Minor version.
    pub minor: u8,
    /// Patch version.
    pub patch: u8,
    /// Byte 3 of the 4-byte form (0 on every known firmware), kept for byte-exact re-encoding.
    pub reserved: u8,
    /// The raw 2-byte form, when the device sent that.
    pub legacy: Option<u16>,
}

impl Version {
    /// A version in the current 4-byte form.
    pub const fn new(major: u8, minor: u8, patch: u8) -> Self {
        Version {
            major,
            minor,
            patch,
            reserved: 0,
            legacy: None,
        }
    }

    /// Decodes the sub-payload data (SLEN 4, or 2 on old firmware).
    #[inline]
    pub fn parse(d: &[u8]) -> Option<Self> {
        match d.len() {
            4 => Some(Version {
                patch: d[0],
                minor: d[1],
                major: d[2],
                reserved: d[3],
                legacy: None,
            }),
            2 => {
                let raw = u16_at(d, 0);
                // Decimal digits MNP; a major above 255 cannot be real and saturates.
                Some(Version {
                    major: u8::try_from(raw / 100).unwrap_or(u8::MAX),
                    minor: ((raw / 10) % 10) as u8,
                    patch: (raw % 10) as u8,
                    reserved: 0,
                    legacy: Some(raw),
                })
            }
            _ => None,
        }
    }

    /// Appends this as a sub-payload with the given ID ([`id::HARDWARE_VERSION`] or
    /// [`id::FIRMWARE_VERSION`]).
    pub fn write(&self, sub_id: u8, w: &mut FrameWriter<'_>) {
        match self.legacy {
            Some(raw) => w.sub_payload(sub_id, &raw.to_le_bytes()),
            None => w.sub_payload(sub_id, &[self.patch, self.minor, self.major, self.reserved]),
        };
    }
}

impl core::fmt::Display for Version {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{}.{}.{}", self.major, self.minor, self.patch)
    }
}

/// Raw 3-axis gyro samples (ID 13): `frame_id`, word count (3 per sample), then N samples of
/// `(x, y, z)` at 0.00875 °/s per digit. The base sends N = 2 or 3; up to 8 are accepted (the
/// firmware's buffer size).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RawGyro {
    /// Rolling frame counter of the gyro.
    pub frame_id: u8,
    samples: [[i16; 3]; RawGyro::MAX_SAMPLES],
    count: u8,
}

impl RawGyro {
    /// The most samples one sub-payload carries.
    pub const MAX_SAMPLES: usize = 8;
    /// Degrees per second per digit.
    pub const DEG_PER_S_PER_DIGIT: f64 = 0.00875;

    /// Gyro data from samples; `None` for more than [`Self::MAX_SAMPLES`].
    pub fn new(frame_id: u8, samples: &[[i16; 3]]) -> Option<Self> {
        if samples.len() > Self::MAX_SAMPLES {
            return None;
        }
        let mut g = RawGyro {
            frame_id,
            samples: [[0; 3]; Self::MAX_SAMPLES],
            count: 0,
        };
        g.samples[..samples.len()].copy_from_slice(samples);
        g.count = samples.len() as u8;
        Some(g)
    }

    /// The samples, oldest first.
    pub fn samples(&self) -> &[[i16; 3]] {
        &self.samples[..usize::from(self.count)]
    }

    /// Decodes the sub-payload data; the word count must be a multiple of 3 and match SLEN.
    #[inline]
    pub fn parse(d: &[u8]) -> Option<Self> {
        let [frame_id, words, rest @ ..] = d else {
            return None;
        };
        let words = usize::from(*words);
        if words % 3 != 0 || words / 3 > Self::MAX_SAMPLES || rest.len() != 2 * words {
            return None;
        }
        let mut g = RawGyro {
            frame_id: *frame_id,
            samples: [[0; 3]; Self::MAX_SAMPLES],
            count: 0,
        };
        for (k, s) in rest.chunks_exact(6).enumerate() {
            g.samples[k] = [i16_at(s, 0), i16_at(s, 2), i16_at(s, 4)];
        }
        g.count = (words / 3) as u8;
        Some(g)
    }

    /// Appends this as a sub-payload.
    pub fn write(&self, w: &mut FrameWriter<'_>) {
        let mut data = [0u8; 2 + 6 * Self::MAX_SAMPLES];
        data[0] = self.frame_id;
        data[1] = self.count * 3;
        for (k, s) in self.samples().iter().enumerate() {
            for (j, v) in s.iter().enumerate() {
                data[2 + 6 * k + 2 * j..4 + 6 * k + 2 * j].copy_from_slice(&v.to_le_bytes());
            }
        }
        w.sub_payload(id::RAW_GYRO, &data[..2 + 6 * usize::from(self.count)]);
    }
}

/// General-purpose input (ID 16, 16 bytes).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GpInput {
    /// Digital inputs, bits 0–3.
    pub digital: u16,
    /// Analog inputs ch0–3 (0–4095).
    pub analog: [u16; 4],
    /// Bytes 10–15, unused; kept so a frame re-encodes byte for byte.
    pub unused: [u8; 6],
}

impl GpInput {
    /// SLEN of this sub-payload.
    pub const LEN: usize = 16;

    /// Decodes the sub-payload data.
    #[inline]
    pub fn parse(d: &[u8]) -> Option<Self> {
        if d.len() != Self::LEN {
            return None;
        }
        let mut unused = [0u8; 6];
        unused.copy_from_slice(&d[10..16]);
        Some(GpInput {
            digital: u16_at(d, 0),
            analog: [u16_at(d, 2), u16_at(d, 4), u16_at(d, 6), u16_at(d, 8)],
            unused,
        })
    }

    /// Appends this as a sub-payload.
    pub fn write(&self, w: &mut FrameWriter<'_>) {
        let mut data = [0u8; Self::LEN];
        data[0..2].copy_from_slice(&self.digital.to_le_bytes());
        for (k, a) in self.analog.iter().enumerate() {
            data[2 + 2 * k..4 + 2 * k].copy_from_slice(&a.to_le_bytes());
        }
        data[10..16].copy_from_slice(&self.unused);
        w.sub_payload(id::GP_INPUT, &data);
    }

    /// Digital input `channel` (0–3).
    pub fn digital_input(&self, channel: u8) -> bool {
        channel < 4 && self.digital & (1 << channel) != 0
    }
}

/// Unique device ID (ID 19, 12 bytes).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Udid(pub [u32; 3]);

impl Udid {
    /// SLEN of this sub-payload.
    pub const LEN: usize = 12;

    /// Decodes the sub-payload data.
    #[inline]
    pub fn parse(d: &[u8]) -> Option<Self> {
        (d.len() == Self::LEN).then(|| Udid([u32_at(d, 0), u32_at(d, 4), u32_at(d, 8)]))
    }

    /// Appends this as a sub-payload.
    pub fn write(&self, w: &mut FrameWriter<'_>) {
        let mut data = [0u8; Self::LEN];
        for (k, v) in self.0.iter().enumerate() {
            data[4 * k..4 * k + 4].copy_from_slice(&v.to_le_bytes());
        }
        w.sub_payload(id::UDID, &data);
    }
}

/// Controller gains (feedback ID 21 "controller info", command ID 13 "set controller gain"):
/// type, then P, I, D as gain × 1000.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ControllerGain {
    /// 0 = factory default gains, 1 = user-configured.
    pub kind: u8,
    /// P gain × 1000.
    pub p: u32,
    /// I gain × 1000.
    pub i: u32,
    /// D gain × 1000.
    pub d: u32,
}

impl ControllerGain {
    /// SLEN of this sub-payload.
    pub const LEN: usize = 13;

    /// Decodes the sub-payload data.
    #[inline]
    pub fn parse(d: &[u8]) -> Option<Self> {
        (d.len() == Self::LEN).then(|| ControllerGain {
            kind: d[0],
            p: u32_at(d, 1),
            i: u32_at(d, 5),
            d: u32_at(d, 9),
        })
    }

    /// Appends this as a sub-payload with the given ID.
    pub fn write(&self, sub_id: u8, w: &mut FrameWriter<'_>) {
        let mut data = [0u8; Self::LEN];
        data[0] = self.kind;
        data[1..5].copy_from_slice(&self.p.to_le_bytes());
        data[5..9].copy_from_slice(&self.i.to_le_bytes());
        data[9..13].copy_from_slice(&self.d.to_le_bytes());
        w.sub_payload(sub_id, &data);
    }

    /// The gains as real numbers `(P, I, D)`.
    pub fn gains(&self) -> (f64, f64, f64) {
        (
            f64::from(self.p) / 1000.0,
            f64::from(self.i) / 1000.0,
            f64::from(self.d) / 1000.0,
        )
    }
}

/// Everything one feedback frame carried. Streamed frames carry the basic sensor, docking IR,
/// inertial, cliff, current, raw gyro and GP input; the others come on request.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Feedback {
    /// ID 1.
    pub basic: Option<BasicSensor>,
    /// ID 3.
    pub docking_ir: Option<DockingIr>,
    /// ID 4.
    pub inertial: Option<Inertial>,
    /// ID 5.
    pub cliff: Option<CliffAdc>,
    /// ID 6.
    pub current: Option<Current>,
    /// ID 10.
    pub hardware_version: Option<Version>,
    /// ID 11.
    pub firmware_version: Option<Version>,
    /// ID 13.
    pub gyro: Option<RawGyro>,
    /// ID 16.
    pub gp_input: Option<GpInput>,
    /// ID 19.
    pub udid: Option<Udid>,
    /// ID 21.
    pub controller_info: Option<ControllerGain>,
}

/// What decoding a payload's sub-payloads found besides the typed values.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PayloadReport {
    /// Sub-payloads with an ID this decoder does not know (skipped by SLEN).
    pub unknown: u32,
    /// Sub-payloads with a known ID whose SLEN does not fit its layout (skipped).
    pub bad_length: u32,
}

/// A payload whose sub-payload walk does not end exactly at its end.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Malformed;

impl core::fmt::Display for Malformed {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("sub-payload walk does not end at the checksum")
    }
}

impl std::error::Error for Malformed {}

impl Feedback {
    /// Decodes a frame payload. Unknown IDs and known IDs with an impossible SLEN are skipped and
    /// counted in the report; when an ID repeats, the last one wins.
    pub fn parse(payload: &[u8]) -> Result<(Feedback, PayloadReport), Malformed> {
        if !is_well_formed(payload) {
            return Err(Malformed);
        }
        Ok(Self::parse_well_formed(payload))
    }

    /// [`Feedback::parse`] for a payload the framer has already checked.
    #[inline]
    pub(crate) fn parse_well_formed(payload: &[u8]) -> (Feedback, PayloadReport) {
        let mut fb = Feedback::default();
        let mut report = PayloadReport::default();
        for SubPayload { id: sub, data } in sub_payloads(payload) {
            let known = match sub {
                id::BASIC_SENSOR => BasicSensor::parse(data).map(|v| fb.basic = Some(v)),
                id::DOCKING_IR => DockingIr::parse(data).map(|v| fb.docking_ir = Some(v)),
                id::INERTIAL => Inertial::parse(data).map(|v| fb.inertial = Some(v)),
                id::CLIFF => CliffAdc::parse(data).map(|v| fb.cliff = Some(v)),
                id::CURRENT => Current::parse(data).map(|v| fb.current = Some(v)),
                id::HARDWARE_VERSION => Version::parse(data).map(|v| fb.hardware_version = Some(v)),
                id::FIRMWARE_VERSION => Version::parse(data).map(|v| fb.firmware_version = Some(v)),
                id::RAW_GYRO => RawGyro::parse(data).map(|v| fb.gyro = Some(v)),
                id::GP_INPUT => GpInput::parse(data).map(|v| fb.gp_input = Some(v)),
                id::UDID => Udid::parse(data).map(|v| fb.udid = Some(v)),
                id::CONTROLLER_INFO => {
                    ControllerGain::parse(data).map(|v| fb.controller_info = Some(v))
                }
                _ => {
                    report.unknown += 1;
                    continue;
                }
            };
            if known.is_none() {
                report.bad_length += 1;
            }
        }
        (fb, report)
    }

    /// Appends every present sub-payload in the order the base streams them (1, 3, 4, 5, 6, 13,
    /// 16), then the on-request ones (10, 11, 19, 21).
    pub fn write(&self, w: &mut FrameWriter<'_>) {
        if let Some(v) = &self.basic {
            v.write(w);
        }
        if let Some(v) = &self.docking_ir {
            v.write(w);
        }
        if let Some(v) = &self.inertial {
            v.write(w);
        }
        if let Some(v) = &self.cliff {
            v.write(w);
        }
        if let Some(v) = &self.current {
            v.write(w);
        }
        if let Some(v) = &self.gyro {
            v.write(w);
        }
        if let Some(v) = &self.gp_input {
            v.write(w);
        }
        if let Some(v) = &self.hardware_version {
            v.write(id::HARDWARE_VERSION, w);
        }
        if let Some(v) = &self.firmware_version {
            v.write(id::FIRMWARE_VERSION, w);
        }
        if let Some(v) = &self.udid {
            v.write(w);
        }
        if let Some(v) = &self.controller_info {
            v.write(id::CONTROLLER_INFO, w);
        }
    }

    /// Encodes this as one frame into `buf`; returns the frame length. Fails on a small buffer or
    /// an empty feedback (a frame needs at least one sub-payload).
    pub fn encode(&self, buf: &mut [u8]) -> Result<usize, EncodeError> {
        let mut w = FrameWriter::new(buf);
        self.write(&mut w);
        w.finish()
    }

    /// Encodes this as one frame in a stack buffer. Every sub-payload together is 154 bytes, so
    /// only an empty feedback fails.
    pub fn to_frame(&self) -> Result<FrameBuf, EncodeError> {
        FrameBuf::build(|w| self.write(w))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_are_checked() {
        assert!(BasicSensor::parse(&[0; 14]).is_none());
        assert!(Inertial::parse(&[0; 6]).is_none());
        assert!(Version::parse(&[0; 3]).is_none());
        assert!(RawGyro::parse(&[1, 6, 0, 0]).is_none()); // count says 6 words, 1 present
        assert!(RawGyro::parse(&[1, 4, 0, 0, 0, 0, 0, 0, 0, 0]).is_none()); // not a multiple of 3
        assert!(RawGyro::parse(&[1, 0]).is_some_and(|g| g.samples().is_empty()));
    }

    #[test]
    fn legacy_version() {
        let v = Version::parse(&104u16.to_le_bytes()).unwrap();
        assert_eq!((v.major, v.minor, v.patch), (1, 0, 4));
        assert_eq!(v.to_string(), "1.0.4");
        let v = Version::parse(&[2, 1, 1, 0]).unwrap();
        assert_eq!(v, Version::new(1, 1, 2));
    }

    #[test]
    fn unknown_and_bad_length_are_reported() {
        // unknown ID 0x7F (2 bytes), current with SLEN 3 (bad), docking IR (good)
        let payload = [
            0x7F,
            2,
            0,
            0,
            id::CURRENT,
            3,
            1,
            2,
            3,
            id::DOCKING_IR,
            3,
            4,
            5,
            6,
        ];
        let (fb, rep) = Feedback::parse(&payload).unwrap();
        assert_eq!(
            rep,
            PayloadReport {
                unknown: 1,
                bad_length: 1
            }
        );
        assert_eq!(
            fb.docking_ir,
            Some(DockingIr {
                right: 4,
                central: 5,
                left: 6
            })
        );
        assert_eq!(fb.current, None);
        assert_eq!(Feedback::parse(&[1, 9, 0]), Err(Malformed));
    }

    #[test]
    fn full_feedback_fits_one_frame() {
        let fb = Feedback {
            basic: Some(BasicSensor::default()),
            docking_ir: Some(DockingIr::default()),
            inertial: Some(Inertial::default()),
            cliff: Some(CliffAdc::default()),
            current: Some(Current::default()),
            hardware_version: Some(Version::new(1, 0, 4)),
            firmware_version: Some(Version::new(1, 2, 0)),
            gyro: RawGyro::new(7, &[[1, 2, 3]; RawGyro::MAX_SAMPLES]),
            gp_input: Some(GpInput::default()),
            udid: Some(Udid([1, 2, 3])),
            controller_info: Some(ControllerGain {
                kind: 1,
                p: 100_000,
                i: 100,
                d: 2000,
            }),
        };
        let frame = fb.to_frame().unwrap();
        assert_eq!(frame.payload().len(), 154);
        assert_eq!(Feedback::parse(frame.payload()).unwrap().0, fb);
        assert!(Feedback::default().to_frame().is_err());
    }
}
