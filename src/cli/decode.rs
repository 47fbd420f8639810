//! `apprentice decode kobuki|stargazer [FILE|-]`: decodes raw serial bytes or a capture file into
//! JSON lines — one object per decoded frame, then a summary object (DESIGN.md contract).
//!
//! Raw input is decoded as it arrives (so `cat /dev/kobuki | apprentice decode kobuki` is live);
//! a capture is recognised by its magic and replayed through the daemon's own decoders.

use super::exit;
use apprentice_protocol::capture::{
    self, CaptureError, CaptureErrorKind, Decoded, Device, Reader, RecordKind, Replayer,
};
use apprentice_protocol::kobuki::{self, Command, CommandDecoder, Feedback, FeedbackDecoder};
use apprentice_protocol::stargazer::{self, Dialect, Reply, ReplyDecoder, Request, RequestDecoder};
use serde_json::{Map, Value, json};
use std::fs::File;
use std::io::{self, BufWriter, Read, Write};
use std::process::ExitCode;
use std::time::Duration;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The device whose protocol to decode.
    #[arg(value_enum)]
    pub device: DeviceArg,
    /// Raw serial bytes or a capture file; `-` reads stdin.
    #[arg(default_value = "-")]
    pub input: String,
    /// Input format: `auto` detects a capture by its magic bytes.
    #[arg(long, value_enum, default_value_t = Format::Auto)]
    pub format: Format,
    /// Which direction to decode: `rx` (device → host), `tx` (host → device), `both` (captures;
    /// raw input is taken as rx unless `tx` is given).
    #[arg(long, value_enum, default_value_t = Direction::Both)]
    pub direction: Direction,
    /// Also print port opened/closed events of a capture (objects with an `event` key).
    #[arg(long)]
    pub events: bool,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum DeviceArg {
    Kobuki,
    Stargazer,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Auto,
    Raw,
    Capture,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    Rx,
    Tx,
    Both,
}

impl DeviceArg {
    fn device(self) -> Device {
        match self {
            DeviceArg::Kobuki => Device::Kobuki,
            DeviceArg::Stargazer => Device::StarGazer,
        }
    }
}

/// Why decoding stopped early.
enum Failure {
    /// The input could not be read or is not what it claims to be; the message names it.
    Input(String),
    /// Standard output went away (a closed pipe): stop quietly.
    OutputClosed,
    /// Writing standard output failed otherwise.
    Output(io::Error),
}

impl From<io::Error> for Failure {
    fn from(e: io::Error) -> Self {
        if e.kind() == io::ErrorKind::BrokenPipe {
            Failure::OutputClosed
        } else {
            Failure::Output(e)
        }
    }
}

pub fn run(args: Args) -> ExitCode {
    let name = if args.input == "-" {
        "stdin".to_string()
    } else {
        args.input.clone()
    };
    let input: Box<dyn Read> = if args.input == "-" {
        Box::new(io::stdin().lock())
    } else {
        match File::open(&args.input) {
            Ok(f) => Box::new(f),
            Err(e) => {
                eprintln!("apprentice decode: cannot open {name}: {e}");
                return ExitCode::from(exit::BAD_INPUT);
            }
        }
    };
    let stdout = io::stdout().lock();
    let mut out = BufWriter::with_capacity(64 * 1024, stdout);
    let result = decode(&args, &name, input, &mut out);
    let flushed = out.flush();
    match (result, flushed) {
        (Err(Failure::OutputClosed), _) => ExitCode::SUCCESS,
        (Err(Failure::Input(msg)), _) => {
            eprintln!("apprentice decode: {msg}");
            ExitCode::from(exit::BAD_INPUT)
        }
        (Err(Failure::Output(e)), _) => {
            eprintln!("apprentice decode: writing output: {e}");
            ExitCode::FAILURE
        }
        (Ok(()), Err(e)) if e.kind() == io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
        (Ok(()), Err(e)) => {
            eprintln!("apprentice decode: writing output: {e}");
            ExitCode::FAILURE
        }
        (Ok(()), Ok(())) => ExitCode::SUCCESS,
    }
}

/// Reads until `buf` is full or the input ends.
fn read_prefix(input: &mut dyn Read, buf: &mut [u8]) -> io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match input.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

fn decode(
    args: &Args,
    name: &str,
    mut input: Box<dyn Read>,
    out: &mut impl Write,
) -> Result<(), Failure> {
    let mut magic = [0u8; capture::MAGIC.len()];
    let n = read_prefix(&mut input, &mut magic)
        .map_err(|e| Failure::Input(format!("reading {name}: {e}")))?;
    let is_capture = match args.format {
        // A capture whose magic was damaged (CR LF turned into LF by a text-mode copy, …) is
        // read as a capture, so that the reader refuses it by name: decoded as raw bytes it
        // would give thousands of bogus frames.
        Format::Auto => match CaptureError::for_magic(&magic[..n]) {
            None => true,
            Some(e) => !matches!(e.kind, CaptureErrorKind::NotACapture),
        },
        Format::Capture if n == 0 => {
            return Err(Failure::Input(format!("{name} is empty, not a capture")));
        }
        Format::Capture => true,
        Format::Raw => false,
    };
    let input = io::Cursor::new(magic[..n].to_vec()).chain(input);
    if is_capture {
        decode_capture(args, name, input, out)
    } else {
        decode_raw(args, name, input, out)
    }
}

fn write_line(out: &mut impl Write, v: &Value) -> Result<(), Failure> {
    serde_json::to_writer(&mut *out, v).map_err(io::Error::from)?;
    out.write_all(b"\n")?;
    Ok(())
}

/// Adds `t` (seconds) and `dir` to a frame object.
fn stamped(mut v: Value, t: Option<Duration>, dir: &str) -> Value {
    if let Value::Object(m) = &mut v {
        let mut front = Map::new();
        if let Some(t) = t {
            front.insert("t".into(), json!(t.as_secs_f64()));
        }
        front.insert("dir".into(), json!(dir));
        front.append(m);
        *m = front;
    }
    v
}

fn decode_raw(
    args: &Args,
    name: &str,
    mut input: impl Read,
    out: &mut impl Write,
) -> Result<(), Failure> {
    let tx = args.direction == Direction::Tx;
    let dir = if tx { "tx" } else { "rx" };
    let mut decoders = Decoders::default();
    let mut buf = vec![0u8; 64 * 1024];
    let mut bytes = 0u64;
    let mut frames = 0u64;
    loop {
        let n = match input.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(e) => {
                // Report what was decoded so far, then the error.
                write_line(out, &decoders.summary(args.device, !tx, tx))?;
                return Err(Failure::Input(format!("reading {name}: {e}")));
            }
        };
        bytes += n as u64;
        let kind = if tx { RecordKind::Tx } else { RecordKind::Rx };
        for v in decoders.feed(args.device, kind, &buf[..n]) {
            frames += 1;
            write_line(out, &stamped(v, None, dir))?;
        }
        out.flush()?;
    }
    for (_, v) in decoders.finish(args.device) {
        frames += 1;
        write_line(out, &stamped(v, None, dir))?;
    }
    write_line(out, &decoders.summary(args.device, !tx, tx))?;
    // Still exit 0 (the counters are the answer), but say why the output is empty.
    if bytes == 0 {
        eprintln!("apprentice decode: warning: {name} is empty");
    } else if frames == 0 {
        let what = if tx { "commands" } else { "frames" };
        let device = args.device.device().name();
        eprintln!(
            "apprentice decode: warning: no {device} {what} found in {bytes} bytes of {name}; \
             is this the right device?"
        );
    }
    Ok(())
}

fn decode_capture(
    args: &Args,
    name: &str,
    input: impl Read,
    out: &mut impl Write,
) -> Result<(), Failure> {
    let device = args.device.device();
    let want_rx = args.direction != Direction::Tx;
    let want_tx = args.direction != Direction::Rx;
    let mut reader = Reader::new(input).map_err(|e| Failure::Input(format!("{name}: {e}")))?;
    let mut replayer = Replayer::new();
    let mut other_devices = 0u64;
    let mut own_records = 0u64;
    let mut failure = None;
    loop {
        let rec = match reader.next_record() {
            Ok(Some(rec)) => rec,
            Ok(None) => break,
            Err(e) => {
                failure = Some(format!("{name}: {e}"));
                break;
            }
        };
        if rec.device != device {
            other_devices += 1;
            continue;
        }
        own_records += 1;
        let (t, kind) = (rec.t, rec.kind);
        let wanted = match kind {
            RecordKind::Rx => want_rx,
            RecordKind::Tx => want_tx,
            _ => true,
        };
        if !wanted {
            continue;
        }
        for d in replayer.replay(rec) {
            let v = match d {
                Decoded::Opened | Decoded::Closed if !args.events => continue,
                Decoded::Opened | Decoded::Closed => {
                    let event = if d == Decoded::Opened {
                        "opened"
                    } else {
                        "closed"
                    };
                    json!({"t": t.as_secs_f64(), "event": event})
                }
                other => stamped(decoded_json(&other), Some(t), dir_name(kind)),
            };
            write_line(out, &v)?;
        }
    }
    for (_, kind, d) in replayer.finish() {
        if (kind == RecordKind::Rx && want_rx) || (kind == RecordKind::Tx && want_tx) {
            write_line(out, &stamped(decoded_json(&d), None, dir_name(kind)))?;
        }
    }
    let decoders = Decoders::from_replayer(&replayer);
    let mut summary = decoders.summary(args.device, want_rx, want_tx);
    if let (Some(msg), Value::Object(m)) = (&failure, &mut summary) {
        m.insert("error".into(), json!(msg));
    }
    write_line(out, &summary)?;
    if own_records == 0 && other_devices > 0 {
        let device_name = device.name();
        eprintln!(
            "apprentice decode: {name} holds no {device_name} records ({other_devices} records of other devices)"
        );
    }
    match failure {
        Some(msg) => Err(Failure::Input(msg)),
        None => Ok(()),
    }
}

fn dir_name(kind: RecordKind) -> &'static str {
    match kind {
        RecordKind::Tx => "tx",
        _ => "rx",
    }
}

/// The four decoders of raw input (the same types the replayer holds).
#[derive(Default)]
struct Decoders {
    kobuki_rx: FeedbackDecoder,
    kobuki_tx: CommandDecoder,
    stargazer_rx: ReplyDecoder,
    stargazer_tx: RequestDecoder,
}

impl Decoders {
    fn from_replayer(r: &Replayer) -> Self {
        Decoders {
            kobuki_rx: r.kobuki_rx.clone(),
            kobuki_tx: r.kobuki_tx.clone(),
            stargazer_rx: r.stargazer_rx.clone(),
            stargazer_tx: r.stargazer_tx.clone(),
        }
    }

    fn feed(&mut self, device: DeviceArg, kind: RecordKind, bytes: &[u8]) -> Vec<Value> {
        match (device, kind) {
            (DeviceArg::Kobuki, RecordKind::Tx) => self
                .kobuki_tx
                .feed(bytes)
                .map(|c| command_json(&c))
                .collect(),
            (DeviceArg::Kobuki, _) => self
                .kobuki_rx
                .feed(bytes)
                .map(|f| feedback_json(&f))
                .collect(),
            (DeviceArg::Stargazer, RecordKind::Tx) => self
                .stargazer_tx
                .feed(bytes)
                .map(|r| request_json(&r))
                .collect(),
            (DeviceArg::Stargazer, _) => self
                .stargazer_rx
                .feed(bytes)
                .map(|r| reply_json(&r))
                .collect(),
        }
    }

    fn finish(&mut self, device: DeviceArg) -> Vec<(RecordKind, Value)> {
        let mut out = Vec::new();
        match device {
            DeviceArg::Kobuki => {
                while let Some(f) = self.kobuki_rx.finish() {
                    out.push((RecordKind::Rx, feedback_json(&f)));
                }
                while let Some(c) = self.kobuki_tx.finish() {
                    out.push((RecordKind::Tx, command_json(&c)));
                }
            }
            DeviceArg::Stargazer => {
                let _ = self.stargazer_rx.finish();
                let _ = self.stargazer_tx.finish();
            }
        }
        out
    }

    fn summary(&self, device: DeviceArg, rx: bool, tx: bool) -> Value {
        let (rx_counts, tx_counts) = match device {
            DeviceArg::Kobuki => (
                kobuki_counts(&self.kobuki_rx.stats()),
                kobuki_counts(&self.kobuki_tx.stats()),
            ),
            DeviceArg::Stargazer => (
                stargazer_counts(&self.stargazer_rx.stats()),
                stargazer_counts(&self.stargazer_tx.stats()),
            ),
        };
        let mut total = Map::new();
        total.insert("summary".into(), json!(true));
        total.insert(
            "device".into(),
            json!(match device {
                DeviceArg::Kobuki => "kobuki",
                DeviceArg::Stargazer => "stargazer",
            }),
        );
        // Top-level counts are the sums over the decoded directions.
        let parts: Vec<&Map<String, Value>> = [(rx, &rx_counts), (tx, &tx_counts)]
            .into_iter()
            .filter(|(on, _)| *on)
            .map(|(_, c)| c)
            .collect();
        for (key, _) in rx_counts.iter() {
            let sum: u64 = parts
                .iter()
                .filter_map(|c| c.get(key).and_then(Value::as_u64))
                .sum();
            total.insert(key.clone(), json!(sum));
        }
        if rx {
            total.insert("rx".into(), Value::Object(rx_counts));
        }
        if tx {
            total.insert("tx".into(), Value::Object(tx_counts));
        }
        Value::Object(total)
    }
}

fn kobuki_counts(s: &kobuki::Stats) -> Map<String, Value> {
    let v = json!({
        "frames": s.frames,
        "bad_checksum": s.bad_checksum,
        "skipped_bytes": s.skipped_bytes,
        "malformed": s.malformed,
        "truncated": s.truncated,
        "unknown_subpayloads": s.unknown_subpayloads,
        "bad_subpayloads": s.bad_subpayloads,
    });
    match v {
        Value::Object(m) => m,
        _ => Map::new(),
    }
}

fn stargazer_counts(s: &stargazer::Stats) -> Map<String, Value> {
    let v = json!({
        "frames": s.frames,
        "bad_checksum": 0,
        "skipped_bytes": s.skipped_bytes,
        "malformed": s.malformed,
        "interrupted": s.interrupted,
        "overlong": s.overlong,
        "non_printable": s.non_printable,
        "unparseable": s.unparseable,
    });
    match v {
        Value::Object(m) => m,
        _ => Map::new(),
    }
}

fn decoded_json(d: &Decoded) -> Value {
    match d {
        Decoded::Feedback(f) => feedback_json(f),
        Decoded::Command(c) => command_json(c),
        Decoded::Reply(r) => reply_json(r),
        Decoded::Request(r) => request_json(r),
        Decoded::Opened => json!({"event": "opened"}),
        Decoded::Closed => json!({"event": "closed"}),
    }
}

fn feedback_json(f: &Feedback) -> Value {
    let mut m = Map::new();
    if let Some(b) = &f.basic {
        m.insert(
            "basic".into(),
            json!({
                "timestamp_ms": b.timestamp_ms,
                "bumper": b.bumper.bits(),
                "wheel_drop": b.wheel_drop.bits(),
                "cliff": b.cliff.bits(),
                "left_encoder": b.left_encoder,
                "right_encoder": b.right_encoder,
                "left_pwm": b.left_pwm,
                "right_pwm": b.right_pwm,
                "buttons": b.buttons.bits(),
                "charger": b.charger.bits(),
                "battery": b.battery_dv,
                "overcurrent": b.overcurrent.bits(),
            }),
        );
    }
    if let Some(i) = &f.inertial {
        m.insert(
            "inertial".into(),
            json!({"angle": i.angle, "angle_rate": i.angle_rate}),
        );
    }
    if let Some(d) = &f.docking_ir {
        m.insert(
            "docking_ir".into(),
            json!({"right": d.right, "central": d.central, "left": d.left}),
        );
    }
    if let Some(c) = &f.cliff {
        m.insert(
            "cliff_adc".into(),
            json!({"right": c.right, "central": c.central, "left": c.left}),
        );
    }
    if let Some(c) = &f.current {
        m.insert("current".into(), json!({"left": c.left, "right": c.right}));
    }
    if let Some(g) = &f.gyro {
        m.insert(
            "gyro".into(),
            json!({"frame_id": g.frame_id, "samples": g.samples()}),
        );
    }
    if let Some(g) = &f.gp_input {
        m.insert(
            "gp_input".into(),
            json!({"digital": g.digital, "analog": g.analog}),
        );
    }
    if let Some(v) = &f.hardware_version {
        m.insert("hardware_version".into(), json!(v.to_string()));
    }
    if let Some(v) = &f.firmware_version {
        m.insert("firmware_version".into(), json!(v.to_string()));
    }
    if let Some(u) = &f.udid {
        m.insert("udid".into(), json!(u.0));
    }
    if let Some(c) = &f.controller_info {
        m.insert(
            "controller_info".into(),
            json!({"type": c.kind, "p": c.p, "i": c.i, "d": c.d}),
        );
    }
    Value::Object(m)
}

fn command_json(c: &Command) -> Value {
    match c {
        Command::BaseControl(b) => {
            json!({"command": "base_control", "speed": b.speed, "radius": b.radius})
        }
        Command::Sound(s) => {
            json!({"command": "sound", "note": s.note, "duration_ms": s.duration_ms})
        }
        Command::SoundSequence(s) => json!({"command": "sound_sequence", "sequence": s.code()}),
        Command::RequestExtra(r) => json!({"command": "request_extra", "flags": r.0}),
        Command::GpOutput(g) => json!({"command": "gp_output", "bits": g.0}),
        Command::SetControllerGain(g) => {
            json!({"command": "set_controller_gain", "type": g.kind, "p": g.p, "i": g.i, "d": g.d})
        }
        Command::GetControllerGain => json!({"command": "get_controller_gain"}),
    }
}

fn reply_json(r: &Reply) -> Value {
    match r {
        Reply::Pose(p) => {
            let (dialect, mode) = match p.dialect {
                Dialect::ModeLetter(m) => ("mode_letter", Some(m)),
                Dialect::Count => ("count", None),
                Dialect::IdLast(m) => ("id_last", Some(m)),
            };
            let landmarks: Vec<Value> = p
                .landmarks()
                .map(|l| {
                    json!({
                        "id": l.id,
                        "angle_deg": l.angle_deg.to_f64(),
                        "x_cm": l.x_cm.to_f64(),
                        "y_cm": l.y_cm.to_f64(),
                        "z_cm": l.z_cm.map(|z| z.to_f64()),
                    })
                })
                .collect();
            json!({
                "kind": "pose",
                "dialect": dialect,
                "mode": mode.map(|m| (m.letter() as char).to_string()),
                "landmarks": landmarks,
            })
        }
        Reply::DeadZone(_) => json!({"kind": "dead_zone"}),
        Reply::Ack { name, value } => {
            json!({"kind": "ack", "name": name.as_str(), "value": value.as_ref().map(|v| v.as_str())})
        }
        Reply::Value { name, value } => {
            json!({"kind": "value", "name": name.as_str(), "value": value.as_str()})
        }
        Reply::Message { name, value } => {
            json!({"kind": "message", "name": name.as_str(), "value": value.as_ref().map(|v| v.as_str())})
        }
    }
}

fn request_json(r: &Request) -> Value {
    match r {
        Request::Write { name, value } => {
            json!({"kind": "command", "name": name.as_str(), "value": value.as_ref().map(|v| v.as_str())})
        }
        Request::Read { name } => json!({"kind": "read", "name": name.as_str()}),
    }
}
