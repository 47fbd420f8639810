//! The StarGazer's command protocol and output schedule, as a pure state machine with time.
//!
//! - Results every period while calculating (or while measuring the height); `~*DeadZone`` when
//!   no landmark is in view.
//! - `~#CalcStop`` / `~#CalcStart`` stop and start calculating; each acknowledged by its echo.
//! - `~#Param|Value`` is echoed and takes effect after `~#SetEnd``; `~#SetEnd`` is echoed, then
//!   the sensor writes its flash (deaf, no results) and sends `~!ParameterUpdate``.
//! - `~@Param`` is answered by `~!Param`` and `~$Param|Value``.
//! - `~#HeightCalc`` measures the landmark height for a while (`Z` results), then
//!   `~!ParameterUpdate``; `~#Reset`` restores the defaults; `~#MapMode|Start`` builds the map
//!   (`F` results, `~*MAPID|id`` per new landmark, `~!ParameterUpdate`` when all are mapped).
//! - Bytes closer together than the minimum gap spoil their sentence (ignored); while
//!   calculating, a command is missed now and then; unknown names and bad values get no answer.

use super::optics::{Observation, Reading};
use super::{ResultFormat, StarGazerConfig};
use crate::rng::Rng;
use apprentice_protocol::stargazer::{
    Centi, DeadZoneSpelling, Dialect, Landmark as Seen, Mode, Name, Pose, Reply, Request,
    RequestDecoder, Stats as DecoderStats, Value, names,
};
use std::collections::VecDeque;
use std::time::Duration;

/// The sensor's parameters (names as in the vendor guides).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Params {
    /// `Version` (read-only).
    pub version: String,
    /// `IDNum`: landmarks used in Map mode (1–4095).
    pub id_num: u32,
    /// `RefID`: the Map mode's reference landmark (2–28662).
    pub ref_id: u32,
    /// `HeightFix`: report `MarkHeight` as z instead of the measured height.
    pub height_fix: bool,
    /// `MarkHeight`, millimetres.
    pub mark_height_mm: u32,
    /// `MarkType`: HLD1S, HLD1L, HLD2S, HLD2L, HLD3S or HLD3L.
    pub mark_type: String,
    /// `MarkMode`: `Alone` (false) or `Map` (true).
    pub map_mode: bool,
    /// `BaudRate`.
    pub baud: u32,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            version: "2.09.04.16".into(),
            id_num: 4,
            ref_id: 2,
            height_fix: false,
            mark_height_mm: 2400,
            mark_type: "HLD1S".into(),
            map_mode: false,
            baud: 115_200,
        }
    }
}

const MARK_TYPES: [&str; 6] = ["HLD1S", "HLD1L", "HLD2S", "HLD2L", "HLD3S", "HLD3L"];
const BAUDS: [u32; 5] = [14_400, 19_200, 38_400, 57_600, 115_200];

impl Params {
    /// Checks the values; the error names the parameter.
    pub fn validate(&self) -> Result<(), String> {
        let mut p = self.clone();
        for (name, value) in [
            ("IDNum", self.id_num.to_string()),
            ("RefID", self.ref_id.to_string()),
            ("MarkHeight", self.mark_height_mm.to_string()),
            ("MarkType", self.mark_type.clone()),
            ("BaudRate", self.baud.to_string()),
        ] {
            if !p.set(name, &value) {
                return Err(format!(
                    "{name} = {value} is not a value the sensor accepts"
                ));
            }
        }
        if self.version.is_empty() || Value::value(&self.version).is_err() {
            return Err("Version must be printable ASCII".into());
        }
        Ok(())
    }

    /// The value of parameter `name` as the sensor formats it.
    pub fn get(&self, name: &str) -> Option<String> {
        Some(match name {
            "Version" => self.version.clone(),
            "IDNum" => self.id_num.to_string(),
            "RefID" => self.ref_id.to_string(),
            "HeightFix" => (if self.height_fix { "Yes" } else { "No" }).into(),
            "MarkHeight" => self.mark_height_mm.to_string(),
            "MarkType" => self.mark_type.clone(),
            "MarkMode" => (if self.map_mode { "Map" } else { "Alone" }).into(),
            "BaudRate" => self.baud.to_string(),
            _ => return None,
        })
    }

    /// Sets a writable parameter; false for an unknown or read-only name or a bad value.
    fn set(&mut self, name: &str, value: &str) -> bool {
        let num = |lo: u32, hi: u32| value.parse::<u32>().ok().filter(|v| (lo..=hi).contains(v));
        match name {
            "IDNum" => num(1, 4095).map(|v| self.id_num = v).is_some(),
            "RefID" => num(2, 28_662).map(|v| self.ref_id = v).is_some(),
            "MarkHeight" => num(1_100, 6_000).map(|v| self.mark_height_mm = v).is_some(),
            "HeightFix" => match value {
                "Yes" => {
                    self.height_fix = true;
                    true
                }
                "No" => {
                    self.height_fix = false;
                    true
                }
                _ => false,
            },
            "MarkType" => {
                let ok = MARK_TYPES.contains(&value);
                if ok {
                    self.mark_type = value.into();
                }
                ok
            }
            "MarkMode" => match value {
                "Alone" => {
                    self.map_mode = false;
                    true
                }
                "Map" => {
                    self.map_mode = true;
                    true
                }
                _ => false,
            },
            "BaudRate" => value
                .parse::<u32>()
                .ok()
                .filter(|v| BAUDS.contains(v))
                .map(|v| self.baud = v)
                .is_some(),
            _ => false,
        }
    }
}

/// What the sensor did, since the start.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StarGazerStats {
    /// Position results sent.
    pub results: u64,
    /// DeadZone messages sent.
    pub dead_zones: u64,
    /// Results that were phantoms.
    pub outliers: u64,
    /// Acknowledgements sent (including `ParameterUpdate`).
    pub acks: u64,
    /// `~$` values sent.
    pub values: u64,
    /// `~*MAPID` messages sent.
    pub messages: u64,
    /// Flash writes completed (`~!ParameterUpdate`` sent).
    pub parameter_updates: u64,
    /// Host sentences ignored because their bytes came too fast.
    pub too_fast: u64,
    /// Host sentences missed while calculating.
    pub missed_busy: u64,
    /// Host sentences ignored during a flash write or height measurement.
    pub ignored_flashing: u64,
    /// Host sentences with an unknown name, a read-only target or a bad value (no answer).
    pub rejected: u64,
    /// Host sentences acted on.
    pub commands: u64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum State {
    Calculating,
    Stopped,
    Flashing { until: Duration },
    HeightCalc { until: Duration },
}

const OUT_QUEUE: usize = 32;

/// The sensor's protocol side.
#[derive(Clone, Debug)]
pub(crate) struct Sensor {
    format: ResultFormat,
    spelling: DeadZoneSpelling,
    period: Duration,
    min_gap: Duration,
    busy_miss: f64,
    flash_time: Duration,
    height_calc_time: Duration,
    defaults: Params,
    flash: Params,
    params: Params,
    pending: Params,
    state: State,
    map_building: bool,
    mapped: Vec<u32>,
    map_size: usize,
    calculating_at_power_on: bool,
    rx: RequestDecoder,
    spoiled: bool,
    last_byte_at: Option<Duration>,
    rng: Rng,
    out: VecDeque<Reply>,
    next_result: Duration,
    last_height_cm: Option<f64>,
    stats: StarGazerStats,
}

fn name(s: &str) -> Option<Name> {
    Name::name(s).ok()
}

impl Sensor {
    pub(crate) fn new(cfg: &StarGazerConfig, rng: Rng) -> Self {
        let mut params = cfg.params.clone();
        if cfg.format == ResultFormat::Count && params.version == Params::default().version {
            params.version = "3.10.08.11".into(); // the two-ID firmware of guide 03.1008.11
        }
        Sensor {
            format: cfg.format,
            spelling: cfg.dead_zone_spelling,
            period: cfg.period,
            min_gap: cfg.min_byte_gap,
            busy_miss: cfg.busy_miss,
            flash_time: cfg.flash_time,
            height_calc_time: cfg.height_calc_time,
            defaults: Params {
                version: params.version.clone(),
                ..Params::default()
            },
            flash: params.clone(),
            params: params.clone(),
            pending: params,
            state: if cfg.calculating_at_power_on {
                State::Calculating
            } else {
                State::Stopped
            },
            map_building: false,
            mapped: Vec::new(),
            map_size: cfg.landmarks.len(),
            calculating_at_power_on: cfg.calculating_at_power_on,
            rx: RequestDecoder::new(),
            spoiled: false,
            last_byte_at: None,
            rng,
            out: VecDeque::with_capacity(OUT_QUEUE),
            next_result: Duration::ZERO,
            last_height_cm: None,
            stats: StarGazerStats::default(),
        }
    }

    pub(crate) fn stats(&self) -> StarGazerStats {
        self.stats
    }

    /// Counters of the decoder of the host's bytes (garbage from the host shows here).
    pub(crate) fn host_stats(&self) -> DecoderStats {
        self.rx.stats()
    }

    /// The rate the sensor's UART runs at.
    pub(crate) fn baud(&self) -> u32 {
        self.params.baud
    }

    pub(crate) fn is_calculating(&self) -> bool {
        matches!(self.state, State::Calculating | State::HeightCalc { .. })
    }

    pub(crate) fn params(&self) -> &Params {
        &self.params
    }

    pub(crate) fn count_outlier(&mut self) {
        self.stats.outliers += 1;
    }

    /// Power cycle: unsaved parameters are lost, the flash contents come back.
    pub(crate) fn power_cycle(&mut self, now: Duration) {
        self.params = self.flash.clone();
        self.pending = self.flash.clone();
        self.state = if self.calculating_at_power_on {
            State::Calculating
        } else {
            State::Stopped
        };
        self.map_building = false;
        self.out.clear();
        self.rx.reset();
        self.spoiled = false;
        self.last_byte_at = None;
        self.next_result = now;
    }

    /// A new pseudo-terminal: bytes in flight are gone.
    pub(crate) fn reconnected(&mut self) {
        self.rx.reset();
        self.spoiled = false;
        self.last_byte_at = None;
    }

    /// Bytes from the host, all arriving at `now` (one read).
    pub(crate) fn receive(&mut self, now: Duration, bytes: &[u8]) {
        for &b in bytes {
            let too_fast = self
                .last_byte_at
                .is_some_and(|t| now.saturating_sub(t) < self.min_gap);
            self.last_byte_at = Some(now);
            if b == b'~' {
                self.spoiled = too_fast;
            } else if too_fast {
                self.spoiled = true;
            }
            let mut one: &[u8] = &[b];
            while let Some(req) = self.rx.poll(&mut one) {
                if self.spoiled {
                    self.stats.too_fast += 1;
                } else {
                    self.request(now, req);
                }
                self.spoiled = false;
            }
        }
    }

    fn push(&mut self, reply: Reply) {
        if self.out.len() == OUT_QUEUE {
            self.out.pop_front(); // a host that never reads loses the oldest answers
        }
        match reply {
            Reply::Ack { .. } => self.stats.acks += 1,
            Reply::Value { .. } => self.stats.values += 1,
            Reply::Message { .. } => self.stats.messages += 1,
            _ => {}
        }
        self.out.push_back(reply);
    }

    fn parameter_update(&mut self) {
        self.stats.parameter_updates += 1;
        self.push(Reply::Ack {
            name: names::PARAMETER_UPDATE,
            value: None,
        });
    }

    fn request(&mut self, now: Duration, req: Request) {
        if matches!(
            self.state,
            State::Flashing { .. } | State::HeightCalc { .. }
        ) {
            self.stats.ignored_flashing += 1;
            return;
        }
        if self.state == State::Calculating && self.rng.chance(self.busy_miss) {
            self.stats.missed_busy += 1;
            return;
        }
        match req {
            Request::Read { name } => match self.pending.get(name.as_str()) {
                Some(v) => {
                    let Ok(value) = Value::value(&v) else {
                        self.stats.rejected += 1;
                        return;
                    };
                    self.stats.commands += 1;
                    self.push(req.ack());
                    self.push(Reply::Value { name, value });
                }
                None => self.stats.rejected += 1,
            },
            Request::Write { name: n, value } => {
                let accepted = match (n.as_str(), value.as_ref().map(|v| v.as_str())) {
                    ("CalcStop", None) => {
                        self.state = State::Stopped;
                        true
                    }
                    ("CalcStart", None) => {
                        if self.state != State::Calculating {
                            self.state = State::Calculating;
                            self.next_result = now + self.period;
                        }
                        true
                    }
                    ("SetEnd", None) => {
                        self.state = State::Flashing {
                            until: now + self.flash_time,
                        };
                        true
                    }
                    ("HeightCalc", None) => {
                        self.state = State::HeightCalc {
                            until: now + self.height_calc_time,
                        };
                        self.last_height_cm = None;
                        self.next_result = now + self.period;
                        true
                    }
                    ("Reset", None) => {
                        self.params = self.defaults.clone();
                        self.pending = self.defaults.clone();
                        true
                    }
                    ("MapMode", Some("Start")) => {
                        self.map_building = true;
                        self.mapped.clear();
                        true
                    }
                    ("MapMode", Some("Stop")) => {
                        self.map_building = false;
                        true
                    }
                    (p, Some(v)) => self.pending.set(p, v),
                    _ => false,
                };
                if accepted {
                    self.stats.commands += 1;
                    self.push(req.ack());
                } else {
                    self.stats.rejected += 1;
                }
            }
        }
    }

    /// Advances the timers to `now` and appends what the sensor sends now. `observe` is called
    /// when a measurement is due (it draws noise, so only then).
    pub(crate) fn tick(
        &mut self,
        now: Duration,
        observe: impl FnOnce() -> Observation,
        out: &mut Vec<Reply>,
    ) {
        match self.state {
            State::Flashing { until } if now >= until => {
                self.params = self.pending.clone();
                self.flash = self.pending.clone();
                self.state = State::Stopped;
                self.parameter_update();
            }
            State::HeightCalc { until } if now >= until => {
                if let Some(z) = self.last_height_cm {
                    let mm = (z * 10.0).round().clamp(1_100.0, 6_000.0) as u32;
                    self.pending.mark_height_mm = mm;
                    self.params.mark_height_mm = mm;
                    self.flash.mark_height_mm = mm;
                }
                self.state = State::Stopped;
                self.parameter_update();
            }
            _ => {}
        }
        out.extend(self.out.drain(..));
        let measuring = self.is_calculating();
        if !measuring {
            return;
        }
        if now < self.next_result {
            return;
        }
        // Keep the 10 Hz grid even if a tick was late.
        while self.next_result <= now {
            self.next_result += self.period;
        }
        let mode = match self.state {
            State::HeightCalc { .. } => Mode::HeightCalc,
            _ if self.map_building => Mode::MapBuilding,
            _ => Mode::Normal,
        };
        match observe() {
            Observation::DeadZone => {
                self.stats.dead_zones += 1;
                out.push(Reply::DeadZone(self.spelling));
            }
            Observation::Seen { first, second, .. } => {
                if mode == Mode::HeightCalc {
                    self.last_height_cm = Some(first.z_cm);
                }
                if let Some(reply) = self.result(mode, &first, second.as_ref()) {
                    self.stats.results += 1;
                    out.push(reply);
                }
                if self.map_building && !self.mapped.contains(&first.id) {
                    self.mapped.push(first.id);
                    if let (Some(n), Ok(v)) = (name("MAPID"), Value::value(&first.id.to_string())) {
                        self.stats.messages += 1;
                        out.push(Reply::Message {
                            name: n,
                            value: Some(v),
                        });
                    }
                    if self.mapped.len() >= self.map_size {
                        self.map_building = false;
                        self.stats.parameter_updates += 1;
                        self.stats.acks += 1;
                        out.push(Reply::Ack {
                            name: names::PARAMETER_UPDATE,
                            value: None,
                        });
                    }
                }
            }
        }
    }

    fn landmark(&self, r: &Reading, with_z: bool) -> Option<Seen> {
        let z = if self.params.height_fix {
            f64::from(self.params.mark_height_mm) / 10.0
        } else {
            r.z_cm
        };
        Some(Seen {
            id: r.id,
            angle_deg: Centi::from_f64(r.angle_deg)?,
            x_cm: Centi::from_f64(r.x_cm)?,
            y_cm: Centi::from_f64(r.y_cm)?,
            z_cm: if with_z {
                Some(Centi::from_f64(z)?)
            } else {
                None
            },
        })
    }

    fn result(&self, mode: Mode, first: &Reading, second: Option<&Reading>) -> Option<Reply> {
        let pose = match self.format {
            ResultFormat::ModeLetter => Pose {
                dialect: Dialect::ModeLetter(mode),
                first: self.landmark(first, true)?,
                second: None,
            },
            ResultFormat::IdLast => Pose {
                dialect: Dialect::IdLast(mode),
                first: self.landmark(first, false)?,
                second: None,
            },
            ResultFormat::Count => Pose {
                dialect: Dialect::Count,
                first: self.landmark(first, true)?,
                second: match second {
                    Some(s) => Some(self.landmark(s, true)?),
                    None => None,
                },
            },
        };
        Some(Reply::Pose(pose))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use apprentice_protocol::stargazer::ReplyDecoder;

    const MS: Duration = Duration::from_millis(1);

    fn sensor(cfg: StarGazerConfig) -> Sensor {
        Sensor::new(&cfg, Rng::new(9))
    }

    fn quiet() -> StarGazerConfig {
        StarGazerConfig {
            busy_miss: 0.0,
            ..StarGazerConfig::default()
        }
    }

    fn seen() -> Observation {
        Observation::Seen {
            first: Reading {
                id: 48,
                angle_deg: -175.91,
                x_cm: 98.74,
                y_cm: 7.1,
                z_cm: 182.39,
            },
            second: None,
            outlier: false,
        }
    }

    /// Sends a sentence one byte every `gap`, starting at `t`; returns the time after.
    fn send(s: &mut Sensor, mut t: Duration, text: &str, gap: Duration) -> Duration {
        for b in text.bytes() {
            s.receive(t, &[b]);
            t += gap;
        }
        t
    }

    fn texts(replies: &[Reply]) -> Vec<String> {
        replies
            .iter()
            .map(|r| r.to_sentence().unwrap().as_str().to_string())
            .collect()
    }

    #[test]
    fn results_at_ten_hertz_then_calc_stop() {
        let mut s = sensor(quiet());
        let mut out = Vec::new();
        for k in 0..10u32 {
            s.tick(MS * (20 * k), seen, &mut out);
        }
        assert_eq!(texts(&out).len(), 2);
        assert_eq!(texts(&out)[0], "~^I48|-175.91|+98.74|+7.10|182.39`");
        let t = send(&mut s, MS * 200, "~#CalcStop`", MS * 40);
        out.clear();
        s.tick(t, seen, &mut out);
        assert_eq!(texts(&out), ["~!CalcStop`"]);
        out.clear();
        for k in 0..20u32 {
            s.tick(t + MS * (20 * k), seen, &mut out);
        }
        assert!(out.is_empty(), "no results after CalcStop");
    }

    #[test]
    fn burst_is_ignored_paced_is_answered() {
        let mut s = sensor(quiet());
        s.receive(Duration::ZERO, b"~#CalcStop`");
        let mut out = Vec::new();
        s.tick(MS * 10, || Observation::DeadZone, &mut out);
        assert_eq!(texts(&out), ["~*DeadZone`"], "burst: no ack");
        assert_eq!(s.stats().too_fast, 1);
        let t = send(&mut s, MS * 100, "~#CalcStop`", MS * 20);
        out.clear();
        s.tick(t, || Observation::DeadZone, &mut out);
        assert!(texts(&out).contains(&"~!CalcStop`".to_string()), "{out:?}");
    }

    #[test]
    fn write_set_end_flash_then_parameter_update() {
        let mut s = sensor(quiet());
        let mut t = send(&mut s, Duration::ZERO, "~#CalcStop`", MS * 40);
        t = send(&mut s, t, "~#MarkHeight|2200`", MS * 40);
        t = send(&mut s, t, "~@MarkHeight`", MS * 40);
        t = send(&mut s, t, "~#SetEnd`", MS * 40);
        let mut out = Vec::new();
        s.tick(t, seen, &mut out);
        assert_eq!(
            texts(&out),
            [
                "~!CalcStop`",
                "~!MarkHeight|2200`",
                "~!MarkHeight`",
                "~$MarkHeight|2200`",
                "~!SetEnd`"
            ]
        );
        assert_eq!(
            s.params().mark_height_mm,
            2400,
            "only after the flash write"
        );
        // Deaf while flashing.
        let t2 = send(&mut s, t + MS * 100, "~#CalcStart`", MS * 40);
        out.clear();
        s.tick(t2, seen, &mut out);
        assert!(out.is_empty());
        assert_eq!(s.stats().ignored_flashing, 1);
        out.clear();
        s.tick(t + Duration::from_millis(2_500), seen, &mut out);
        assert_eq!(texts(&out), ["~!ParameterUpdate`"]);
        assert_eq!(s.params().mark_height_mm, 2200);
    }

    #[test]
    fn unknown_and_bad_values_get_no_answer() {
        let mut s = sensor(quiet());
        let mut t = send(&mut s, Duration::ZERO, "~#CalcStop`", MS * 40);
        t = send(&mut s, t, "~#MarkType|HLD9X`", MS * 40);
        t = send(&mut s, t, "~#Bogus|1`", MS * 40);
        t = send(&mut s, t, "~@Nothing`", MS * 40);
        t = send(&mut s, t, "~#Version|9`", MS * 40);
        let mut out = Vec::new();
        s.tick(t, seen, &mut out);
        assert_eq!(texts(&out), ["~!CalcStop`"]);
        assert_eq!(s.stats().rejected, 4);
    }

    #[test]
    fn busy_sensor_misses_some_commands() {
        let mut s = sensor(StarGazerConfig {
            busy_miss: 0.5,
            ..StarGazerConfig::default()
        });
        let mut t = Duration::ZERO;
        let mut acks = 0;
        for _ in 0..40 {
            t = send(&mut s, t, "~@MarkHeight`", MS * 40);
            let mut out = Vec::new();
            s.tick(t, || Observation::DeadZone, &mut out);
            acks += out
                .iter()
                .filter(|r| matches!(r, Reply::Ack { .. }))
                .count();
        }
        assert!(acks > 5 && acks < 35, "{acks} of 40 answered");
        assert_eq!(s.stats().missed_busy as usize + acks, 40);
    }

    #[test]
    fn every_dialect_decodes() {
        for format in [
            ResultFormat::ModeLetter,
            ResultFormat::Count,
            ResultFormat::IdLast,
        ] {
            let mut s = sensor(StarGazerConfig { format, ..quiet() });
            let mut out = Vec::new();
            s.tick(Duration::ZERO, seen, &mut out);
            let mut bytes = Vec::new();
            for r in &out {
                bytes.extend_from_slice(r.to_sentence().unwrap().as_bytes());
            }
            let mut d = ReplyDecoder::new();
            let got: Vec<_> = d.feed(&bytes).collect();
            assert_eq!(got.len(), 1, "{format:?}");
            assert_eq!(d.stats().malformed, 0);
            let Reply::Pose(p) = got[0] else {
                panic!("{got:?}")
            };
            assert_eq!(p.first.id, 48);
        }
    }

    proptest::proptest! {
        /// Whatever the host sends, whenever: no panic, and every sentence the decoder finds is
        /// accounted for exactly once.
        #[test]
        fn any_host_bytes_are_counted_never_fatal(
            chunks in proptest::collection::vec(
                (proptest::collection::vec(proptest::prelude::any::<u8>(), 0..40), 0u64..80),
                0..40,
            ),
            busy in 0.0f64..1.0,
        ) {
            let mut s = sensor(StarGazerConfig { busy_miss: busy, ..StarGazerConfig::default() });
            let mut t = Duration::ZERO;
            let mut out = Vec::new();
            for (bytes, gap) in &chunks {
                t += MS * (*gap as u32);
                s.receive(t, bytes);
                s.tick(t, seen, &mut out);
                // Sentences with `~`…`` around arbitrary printable text too.
                let mut framed = vec![b'~'];
                framed.extend(bytes.iter().map(|b| b % 95 + 32));
                framed.push(b'`');
                s.receive(t + MS * 50, &framed);
            }
            let st = s.stats();
            let decoded = s.host_stats().frames;
            proptest::prop_assert_eq!(
                st.commands + st.rejected + st.too_fast + st.missed_busy + st.ignored_flashing,
                decoded
            );
        }
    }
}
