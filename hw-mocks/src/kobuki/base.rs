//! The base's sensors and firmware: what goes into each feedback frame, and what each command
//! does. Motion itself (pose, collisions) is the world's; the world tells the base how far each
//! wheel turned and how much the body rotated.

use super::KobukiConfig;
use super::drive::Drive;
use crate::rng::Rng;
use apprentice_protocol::kobuki::{
    BasicSensor, Bumper, Buttons, Charger, Cliff, CliffAdc, Command, ControllerGain, Current,
    DockingIr, Feedback, GpInput, GpOutput, Inertial, M_PER_TICK, Overcurrent, RawGyro,
    RequestExtra, SoundSequence, Udid, WheelDrop,
};
use core::f64::consts::PI;
use std::time::Duration;

/// A touch button.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Button {
    /// B0.
    B0,
    /// B1.
    B1,
    /// B2.
    B2,
}

impl Button {
    fn bit(self) -> u8 {
        match self {
            Button::B0 => Buttons::B0,
            Button::B1 => Buttons::B1,
            Button::B2 => Buttons::B2,
        }
    }
}

/// A sensor side (cliff sensors and wheel drops; wheel drop has no centre).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Side {
    /// Left.
    Left,
    /// Centre.
    Centre,
    /// Right.
    Right,
}

/// A sound the host asked the base to play.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sound {
    /// A built-in sequence.
    Sequence(SoundSequence),
    /// A note: frequency and duration.
    Note {
        /// Hz.
        hz: f64,
        /// Milliseconds.
        ms: u8,
    },
}

/// What the base received from the host, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct KobukiStats {
    /// Feedback frames streamed (including ones lost to faults).
    pub frames: u64,
    /// Base Control commands.
    pub base_controls: u64,
    /// Sounds and sound sequences.
    pub sounds: u64,
    /// Request Extra commands.
    pub extra_requests: u64,
    /// General-purpose output commands.
    pub gp_outputs: u64,
    /// Set and Get Controller Gain commands.
    pub gain_commands: u64,
    /// Commands merged because the host flooded the dead-time queue.
    pub coalesced: u64,
    /// Times the firmware timeout stopped a moving base.
    pub command_timeouts: u64,
}

const PRESS_QUEUE: usize = 8;
/// Frames with no button bit between two presses, so each press is its own edge.
const RELEASE_GAP: Duration = Duration::from_millis(40);

#[derive(Clone, Debug)]
struct ButtonPresses {
    queue: [Option<Button>; PRESS_QUEUE],
    head: usize,
    len: usize,
    held: Option<(Button, Duration)>,
    free_at: Duration,
    dropped: u64,
}

impl ButtonPresses {
    fn new() -> Self {
        ButtonPresses {
            queue: [None; PRESS_QUEUE],
            head: 0,
            len: 0,
            held: None,
            free_at: Duration::ZERO,
            dropped: 0,
        }
    }

    fn press(&mut self, b: Button) {
        if self.len == PRESS_QUEUE {
            self.dropped += 1;
            return;
        }
        self.queue[(self.head + self.len) % PRESS_QUEUE] = Some(b);
        self.len += 1;
    }

    /// The button bits at `now`.
    fn bits(&mut self, now: Duration, hold: Duration) -> u8 {
        if let Some((_, until)) = self.held
            && now >= until
        {
            self.held = None;
            self.free_at = until + RELEASE_GAP;
        }
        if self.held.is_none() && self.len > 0 && now >= self.free_at {
            let b = self.queue[self.head].take();
            self.head = (self.head + 1) % PRESS_QUEUE;
            self.len -= 1;
            self.held = b.map(|b| (b, now + hold));
        }
        self.held.map_or(0, |(b, _)| b.bit())
    }
}

/// The simulated base's firmware state.
#[derive(Clone, Debug)]
pub(crate) struct Base {
    cfg: KobukiConfig,
    pub(crate) drive: Drive,
    power_on: Duration,
    /// Wheel travel since power-on, metres.
    left_m: f64,
    right_m: f64,
    /// Heading change since power-on as the gyro integrates it, radians.
    gyro_rad: f64,
    omega: f64,
    gyro_frame: u8,
    rng: Rng,
    buttons: ButtonPresses,
    pub(crate) digital_in: u16,
    pub(crate) cliff: u8,
    pub(crate) wheel_drop: u8,
    pub(crate) bumper: u8,
    /// Wheels pushing against an obstacle this tick (stall current).
    pub(crate) stalled: bool,
    extras: u16,
    controller_info: bool,
    gain: ControllerGain,
    pub(crate) gp_output: GpOutput,
    udid: Udid,
    travelled_m: f64,
    pub(crate) last_sound: Option<(Duration, Sound)>,
    stats: KobukiStats,
}

impl Base {
    pub(crate) fn new(cfg: &KobukiConfig, mut rng: Rng, identity: &mut Rng) -> Self {
        let udid = cfg.udid.unwrap_or_else(|| {
            [
                identity.next_u64() as u32,
                identity.next_u64() as u32,
                identity.next_u64() as u32,
            ]
        });
        // Start the raw gyro's frame counter somewhere arbitrary, as a real base would.
        let gyro_frame = rng.below(256) as u8;
        Base {
            cfg: cfg.clone(),
            drive: Drive::new(cfg),
            power_on: Duration::ZERO,
            left_m: 0.0,
            right_m: 0.0,
            gyro_rad: 0.0,
            omega: 0.0,
            gyro_frame,
            rng,
            buttons: ButtonPresses::new(),
            digital_in: 0,
            cliff: 0,
            wheel_drop: 0,
            bumper: 0,
            stalled: false,
            extras: 0,
            controller_info: false,
            gain: ControllerGain {
                kind: 0,
                p: 100_000,
                i: 100,
                d: 2_000,
            },
            gp_output: GpOutput::POWER_ON,
            udid: Udid(udid),
            travelled_m: 0.0,
            last_sound: None,
            stats: KobukiStats::default(),
        }
    }

    pub(crate) fn stats(&self) -> KobukiStats {
        KobukiStats {
            coalesced: self.drive.coalesced,
            command_timeouts: self.drive.timeouts,
            ..self.stats
        }
    }

    /// The base restarted at `now`: counters, timestamp and gyro from zero, motors stopped.
    pub(crate) fn power_cycle(&mut self, now: Duration) {
        self.power_on = now;
        self.left_m = 0.0;
        self.right_m = 0.0;
        self.gyro_rad = 0.0;
        self.drive.reset();
        self.extras = 0;
        self.controller_info = false;
        self.gp_output = GpOutput::POWER_ON;
    }

    pub(crate) fn press(&mut self, button: Button) {
        self.buttons.press(button);
    }

    pub(crate) fn set_cliff(&mut self, side: Side, on: bool) {
        let bit = match side {
            Side::Right => Cliff::RIGHT,
            Side::Centre => Cliff::CENTRE,
            Side::Left => Cliff::LEFT,
        };
        self.cliff = if on {
            self.cliff | bit
        } else {
            self.cliff & !bit
        };
    }

    /// Wheel drop has no centre sensor: `Centre` sets both.
    pub(crate) fn set_wheel_drop(&mut self, side: Side, on: bool) {
        let bit = match side {
            Side::Right => WheelDrop::RIGHT,
            Side::Left => WheelDrop::LEFT,
            Side::Centre => WheelDrop::RIGHT | WheelDrop::LEFT,
        };
        self.wheel_drop = if on {
            self.wheel_drop | bit
        } else {
            self.wheel_drop & !bit
        };
    }

    pub(crate) fn set_input(&mut self, channel: u8, on: bool) {
        if channel < 4 {
            let bit = 1u16 << channel;
            self.digital_in = if on {
                self.digital_in | bit
            } else {
                self.digital_in & !bit
            };
        }
    }

    /// The wheels turned by `dl`, `dr` metres and the body by `dtheta` radians over `dt`.
    pub(crate) fn moved(&mut self, dl: f64, dr: f64, dtheta: f64, dt: Duration) {
        self.left_m += dl;
        self.right_m += dr;
        self.travelled_m += (dl + dr).abs() / 2.0;
        let drift = self.cfg.gyro_drift_deg_per_min.to_radians() / 60.0 * dt.as_secs_f64();
        self.gyro_rad += dtheta + drift;
        let secs = dt.as_secs_f64();
        self.omega = if secs > 0.0 {
            (dtheta + drift) / secs
        } else {
            0.0
        };
    }

    /// The body turned without the wheels (carried by a person): the gyro sees it.
    pub(crate) fn carried(&mut self, dtheta: f64) {
        self.gyro_rad += dtheta;
    }

    pub(crate) fn travelled_m(&self) -> f64 {
        self.travelled_m
    }

    pub(crate) fn encoders(&self) -> (u16, u16) {
        let enc = |start: u16, m: f64| -> u16 {
            let ticks = (m / M_PER_TICK).round();
            // Wrap in 16 bits: the i64 is exact for any distance a run can drive.
            (i64::from(start) + ticks as i64).rem_euclid(65_536) as u16
        };
        (
            enc(self.cfg.encoder_start.0, self.left_m),
            enc(self.cfg.encoder_start.1, self.right_m),
        )
    }

    pub(crate) fn battery_v(&self, now: Duration) -> f64 {
        let hours = now.as_secs_f64() / 3600.0;
        let km = self.travelled_m / 1000.0;
        (self.cfg.battery_start_v
            - self.cfg.battery_drain_v_per_hour * hours
            - self.cfg.battery_drain_v_per_km * km)
            .max(0.0)
    }

    /// Heading change the gyro reports since power-on, wrapped to (−π, π].
    pub(crate) fn gyro_heading(&self) -> f64 {
        crate::geometry::wrap_angle(self.gyro_rad)
    }

    /// Takes one command from the host, received at `now`.
    pub(crate) fn handle(&mut self, now: Duration, command: Command) {
        match command {
            Command::BaseControl(bc) => {
                self.stats.base_controls += 1;
                self.drive.receive(now, bc);
            }
            Command::Sound(s) => {
                self.stats.sounds += 1;
                self.last_sound = Some((
                    now,
                    Sound::Note {
                        hz: s.hz(),
                        ms: s.duration_ms,
                    },
                ));
            }
            Command::SoundSequence(s) => {
                self.stats.sounds += 1;
                self.last_sound = Some((now, Sound::Sequence(s)));
            }
            Command::RequestExtra(RequestExtra(flags)) => {
                self.stats.extra_requests += 1;
                self.extras |= flags;
            }
            Command::GpOutput(g) => {
                self.stats.gp_outputs += 1;
                self.gp_output = g;
            }
            Command::SetControllerGain(g) => {
                self.stats.gain_commands += 1;
                self.gain = ControllerGain { kind: 1, ..g };
            }
            Command::GetControllerGain => {
                self.stats.gain_commands += 1;
                self.controller_info = true;
            }
        }
    }

    /// The feedback frame for `now`.
    pub(crate) fn feedback(&mut self, now: Duration) -> Feedback {
        self.stats.frames += 1;
        let since_on = now.saturating_sub(self.power_on);
        let (left_encoder, right_encoder) = self.encoders();
        let (wl, wr) = self.drive.wheels();
        let pwm = |v: f64| {
            (v / self.cfg.max_wheel_speed * 100.0)
                .round()
                .clamp(-127.0, 127.0) as i8
        };
        let amps = |v: f64| -> u8 {
            let a = if self.stalled {
                1.5
            } else {
                0.05 + 0.5 * v.abs()
            };
            (a * 100.0).round().clamp(0.0, 255.0) as u8
        };
        let battery_dv = (self.battery_v(now) * 10.0).round().clamp(0.0, 255.0) as u8;
        let basic = BasicSensor {
            timestamp_ms: (since_on.as_millis() % 65_536) as u16,
            bumper: Bumper(self.bumper),
            wheel_drop: WheelDrop(self.wheel_drop),
            cliff: Cliff(self.cliff),
            left_encoder,
            right_encoder,
            left_pwm: pwm(wl),
            right_pwm: pwm(wr),
            buttons: Buttons(self.buttons.bits(now, self.cfg.button_press)),
            charger: Charger(0),
            battery_dv,
            overcurrent: Overcurrent(0),
        };
        let centideg = |rad: f64| -> i16 {
            (crate::geometry::wrap_angle(rad).to_degrees() * 100.0)
                .round()
                .clamp(-18_000.0, 18_000.0) as i16
        };
        let rate = (self.omega.to_degrees() * 100.0)
            .round()
            .clamp(-32_768.0, 32_767.0) as i16;
        let inertial = Inertial {
            angle: centideg(self.gyro_rad),
            angle_rate: rate,
            unused: [0; 3],
        };
        let cliff_adc = |bit: u8, rng: &mut Rng| -> u16 {
            let base = if self.cliff & bit != 0 { 80.0 } else { 1_750.0 };
            (base + rng.gauss(8.0)).round().clamp(0.0, 4_095.0) as u16
        };
        let cliff = CliffAdc {
            right: cliff_adc(Cliff::RIGHT, &mut self.rng),
            central: cliff_adc(Cliff::CENTRE, &mut self.rng),
            left: cliff_adc(Cliff::LEFT, &mut self.rng),
        };
        // The gyro samples at ~125 Hz: two or three samples per 20 ms frame, alternating.
        let n = if self.gyro_frame.is_multiple_of(2) {
            2
        } else {
            3
        };
        let z = self.omega.to_degrees() / RawGyro::DEG_PER_S_PER_DIGIT;
        let noise = self.cfg.raw_gyro_noise;
        let mut samples = [[0i16; 3]; 3];
        for s in samples.iter_mut().take(n) {
            let digit = |v: f64| v.round().clamp(-32_768.0, 32_767.0) as i16;
            *s = [
                digit(self.rng.gauss(noise)),
                digit(self.rng.gauss(noise)),
                digit(z + self.rng.gauss(noise)),
            ];
        }
        let gyro = RawGyro::new(self.gyro_frame, &samples[..n]);
        self.gyro_frame = self.gyro_frame.wrapping_add(1);
        let mut fb = Feedback {
            basic: Some(basic),
            docking_ir: Some(DockingIr::default()),
            inertial: Some(inertial),
            cliff: Some(cliff),
            current: Some(Current {
                left: amps(wl),
                right: amps(wr),
            }),
            gyro,
            gp_input: Some(GpInput {
                digital: self.digital_in,
                // Unconnected analog inputs read full scale, as on the real base.
                analog: [4_095; 4],
                unused: [0; 6],
            }),
            ..Feedback::default()
        };
        if self.extras & RequestExtra::HARDWARE_VERSION != 0 {
            fb.hardware_version = Some(self.cfg.hardware_version);
        }
        if self.extras & RequestExtra::FIRMWARE_VERSION != 0 {
            fb.firmware_version = Some(self.cfg.firmware_version);
        }
        if self.extras & RequestExtra::UDID != 0 {
            fb.udid = Some(self.udid);
        }
        self.extras = 0;
        if self.controller_info {
            fb.controller_info = Some(self.gain);
            self.controller_info = false;
        }
        fb
    }
}

/// Bumper bit for a contact at `angle` (radians, relative to the heading, positive to the left):
/// the centre switch covers ±25°, left and right the rest of the front half.
pub(crate) fn bumper_bit(angle: f64) -> u8 {
    let a = crate::geometry::wrap_angle(angle);
    let sector = 25f64.to_radians();
    if a.abs() > PI / 2.0 {
        0
    } else if a > sector {
        Bumper::LEFT
    } else if a < -sector {
        Bumper::RIGHT
    } else {
        Bumper::CENTRE
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use apprentice_protocol::kobuki::{BaseControl, FeedbackDecoder};

    fn base() -> Base {
        Base::new(&KobukiConfig::default(), Rng::new(1), &mut Rng::new(2))
    }

    #[test]
    fn frames_decode_with_alternating_gyro_lengths() {
        let mut b = base();
        let mut dec = FeedbackDecoder::new();
        let mut lens = Vec::new();
        for k in 0..6u64 {
            let fb = b.feedback(Duration::from_millis(20 * k));
            let frame = fb.to_frame().unwrap();
            lens.push(frame.as_bytes().len());
            let got: Vec<_> = dec.feed(frame.as_bytes()).collect();
            assert_eq!(got, vec![fb]);
        }
        lens.sort_unstable();
        lens.dedup();
        assert_eq!(lens, [81, 87]);
        assert_eq!(dec.stats().frames, 6);
        assert_eq!(dec.stats().skipped_bytes, 0);
    }

    #[test]
    fn buttons_press_for_a_while_and_queue() {
        let mut b = base();
        b.press(Button::B0);
        b.press(Button::B0);
        let bits: Vec<u8> = (0..20u64)
            .map(|k| {
                b.feedback(Duration::from_millis(20 * k))
                    .basic
                    .unwrap()
                    .buttons
                    .0
            })
            .collect();
        let edges =
            bits.windows(2).filter(|w| w[0] == 0 && w[1] != 0).count() + usize::from(bits[0] != 0);
        assert_eq!(edges, 2, "{bits:?}");
        assert_eq!(bits.iter().filter(|&&x| x == Buttons::B0).count(), 10);
    }

    #[test]
    fn extras_answer_once() {
        let mut b = base();
        b.handle(Duration::ZERO, Command::RequestExtra(RequestExtra::ALL));
        b.handle(Duration::ZERO, Command::GetControllerGain);
        let fb = b.feedback(Duration::ZERO);
        assert_eq!(
            fb.hardware_version,
            Some(KobukiConfig::default().hardware_version)
        );
        assert!(fb.firmware_version.is_some() && fb.udid.is_some());
        assert_eq!(fb.controller_info.map(|g| g.p), Some(100_000));
        let fb = b.feedback(Duration::from_millis(20));
        assert!(fb.hardware_version.is_none() && fb.controller_info.is_none());
        b.handle(Duration::ZERO, Command::BaseControl(BaseControl::STOP));
        assert_eq!(b.stats().base_controls, 1);
    }

    #[test]
    fn encoders_wrap_in_16_bits() {
        let cfg = KobukiConfig {
            encoder_start: (65_530, 10),
            ..KobukiConfig::default()
        };
        let mut b = Base::new(&cfg, Rng::new(1), &mut Rng::new(2));
        b.moved(
            20.0 * M_PER_TICK,
            -20.0 * M_PER_TICK,
            0.0,
            Duration::from_millis(20),
        );
        assert_eq!(b.encoders(), (14, 65_526));
    }

    #[test]
    fn bumper_sides() {
        assert_eq!(bumper_bit(0.0), Bumper::CENTRE);
        assert_eq!(bumper_bit(1.0), Bumper::LEFT);
        assert_eq!(bumper_bit(-1.0), Bumper::RIGHT);
        assert_eq!(bumper_bit(2.0), 0);
    }
}
