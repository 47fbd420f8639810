//! `apprentice decode`: the JSON-lines contract of DESIGN.md, raw bytes and capture files, from a
//! path or stdin, and the errors on bad input.

use apprentice::capture::{Device, Recorder};
use apprentice::kobuki::{BaseControl, Command, checksum};
use apprentice::stargazer::Request;
use serde_json::Value;
use std::io::Write;
use std::path::PathBuf;
use std::process::{Command as Process, Output, Stdio};
use std::time::Duration;

const REAL_FRAME: &str = include_str!("../crates/protocol/tests/vectors/kobuki-real-frame.hex");
const STARGAZER: &str = include_str!("../crates/protocol/tests/vectors/stargazer-frames.txt");

fn real_frame() -> Vec<u8> {
    REAL_FRAME
        .split_whitespace()
        .map(|h| u8::from_str_radix(h, 16).unwrap())
        .collect()
}

fn frame_with_timestamp(t: u16) -> Vec<u8> {
    let mut f = real_frame();
    f[5..7].copy_from_slice(&t.to_le_bytes());
    let n = f.len();
    f[n - 1] = checksum(&f[2..n - 1]);
    f
}

fn temp_file(name: &str, bytes: &[u8]) -> PathBuf {
    let path = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("cli-decode-{}-{name}", std::process::id()));
    std::fs::write(&path, bytes).unwrap();
    path
}

fn apprentice(args: &[&str], stdin: Option<&[u8]>) -> Output {
    let mut child = Process::new(env!("CARGO_BIN_EXE_apprentice"))
        .args(args)
        .stdin(if stdin.is_some() {
            Stdio::piped()
        } else {
            Stdio::null()
        })
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    if let Some(bytes) = stdin {
        child.stdin.take().unwrap().write_all(bytes).unwrap();
    }
    child.wait_with_output().unwrap()
}

fn lines(out: &Output) -> Vec<Value> {
    String::from_utf8(out.stdout.clone())
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("not JSON: {l}: {e}")))
        .collect()
}

#[test]
fn raw_kobuki_file() {
    let mut bytes = vec![0x12, 0x34]; // garbage first
    bytes.extend(frame_with_timestamp(1));
    let mut bad = frame_with_timestamp(2);
    bad[30] ^= 0xFF; // bad checksum
    bytes.extend(bad);
    bytes.extend(frame_with_timestamp(3));
    let path = temp_file("raw.bin", &bytes);
    let out = apprentice(&["decode", "kobuki", path.to_str().unwrap()], None);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let l = lines(&out);
    assert_eq!(l.len(), 3);
    assert_eq!(l[0]["basic"]["timestamp_ms"], 1);
    assert_eq!(l[1]["basic"]["timestamp_ms"], 3);
    let b = &l[0]["basic"];
    for (k, v) in [
        ("bumper", 0),
        ("wheel_drop", 0),
        ("cliff", 0),
        ("left_encoder", 65532),
        ("right_encoder", 62447),
        ("buttons", 0),
        ("charger", 0),
        ("battery", 157),
    ] {
        assert_eq!(b[k], v, "basic.{k}");
    }
    assert_eq!(l[0]["inertial"]["angle"], -6245);
    assert_eq!(l[0]["inertial"]["angle_rate"], 0);
    assert_eq!(l[0]["cliff_adc"]["central"], 1965);
    assert_eq!(l[0]["gyro"]["frame_id"], 0xEE);
    assert_eq!(l[0]["dir"], "rx");
    let s = &l[2];
    assert_eq!(s["summary"], true);
    assert_eq!(s["frames"], 2);
    assert_eq!(s["bad_checksum"], 1);
    assert_eq!(s["malformed"], 0);
    assert_eq!(s["skipped_bytes"], 2 + 81);
}

#[test]
fn raw_kobuki_from_stdin() {
    let bytes: Vec<u8> = (0..5).flat_map(frame_with_timestamp).collect();
    let out = apprentice(&["decode", "kobuki", "-"], Some(&bytes));
    assert!(out.status.success());
    let l = lines(&out);
    assert_eq!(l.len(), 6);
    assert_eq!(l[5]["frames"], 5);
    // the default input is stdin
    let out = apprentice(&["decode", "kobuki"], Some(&bytes));
    assert_eq!(lines(&out).len(), 6);
}

#[test]
fn raw_stargazer() {
    let mut bytes = b"\x00garbage".to_vec();
    bytes.extend_from_slice(STARGAZER.replace('\n', "").as_bytes());
    bytes.extend_from_slice(b"~^148|broken`~^I534|+1");
    let out = apprentice(&["decode", "stargazer", "-"], Some(&bytes));
    assert!(out.status.success());
    let l = lines(&out);
    assert_eq!(l.len(), 15);
    let kinds: Vec<&str> = l[..14]
        .iter()
        .map(|v| v["kind"].as_str().unwrap())
        .collect();
    assert_eq!(&kinds[..9], &["pose"; 9]);
    assert_eq!(&kinds[9..], &["dead_zone", "message", "ack", "ack", "ack"]);
    let two = &l[5]["landmarks"];
    assert_eq!(two.as_array().unwrap().len(), 2);
    assert_eq!(two[0]["id"], 48);
    assert_eq!(two[0]["angle_deg"], -176.67);
    assert_eq!(two[1]["id"], 370);
    assert_eq!(two[1]["x_cm"], -37.05);
    assert_eq!(two[1]["z_cm"], 179.51);
    assert_eq!(l[6]["mode"], "I");
    assert_eq!(l[10]["name"], "MAPID");
    assert_eq!(l[10]["value"], "32");
    let s = &l[14];
    assert_eq!(
        (s["summary"].clone(), s["frames"].clone()),
        (Value::Bool(true), Value::from(14))
    );
    assert_eq!(s["malformed"], 1);
    assert_eq!(s["bad_checksum"], 0);
    assert_eq!(s["skipped_bytes"], 8 + 13 + 9);
}

fn capture_bytes() -> Vec<u8> {
    let f = frame_with_timestamp(9);
    let mut r = Recorder::new(Vec::new(), 0).unwrap();
    let ms = Duration::from_millis(1);
    r.opened(Duration::ZERO, Device::Kobuki, "/dev/kobuki")
        .unwrap();
    r.rx(20 * ms, Device::Kobuki, &f[..10]).unwrap();
    r.rx(21 * ms, Device::Kobuki, &f[10..]).unwrap();
    r.tx(
        22 * ms,
        Device::Kobuki,
        Command::BaseControl(BaseControl {
            speed: 100,
            radius: 0,
        })
        .to_frame()
        .as_bytes(),
    )
    .unwrap();
    r.rx(
        30 * ms,
        Device::StarGazer,
        b"~^148|-175.91|+98.74|+7.10|182.39`",
    )
    .unwrap();
    r.tx(
        31 * ms,
        Device::StarGazer,
        Request::CALC_START.to_sentence().unwrap().as_bytes(),
    )
    .unwrap();
    r.rx(40 * ms, Device::Kobuki, &frame_with_timestamp(10))
        .unwrap();
    r.into_inner()
}

#[test]
fn capture_kobuki_both_directions() {
    let path = temp_file("both.apcap", &capture_bytes());
    let out = apprentice(&["decode", "kobuki", path.to_str().unwrap()], None);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let l = lines(&out);
    assert_eq!(l.len(), 4);
    assert_eq!(
        (l[0]["t"].as_f64(), l[0]["dir"].as_str()),
        (Some(0.021), Some("rx"))
    );
    assert_eq!(l[0]["basic"]["timestamp_ms"], 9);
    assert_eq!(l[1]["dir"], "tx");
    assert_eq!(l[1]["command"], "base_control");
    assert_eq!(l[1]["speed"], 100);
    assert_eq!(l[2]["basic"]["timestamp_ms"], 10);
    let s = &l[3];
    assert_eq!(s["frames"], 3);
    assert_eq!(s["rx"]["frames"], 2);
    assert_eq!(s["tx"]["frames"], 1);

    let out = apprentice(
        &[
            "decode",
            "kobuki",
            "--direction",
            "rx",
            path.to_str().unwrap(),
        ],
        None,
    );
    let l = lines(&out);
    assert_eq!(l.len(), 3);
    assert!(l[2].get("tx").is_none());

    let out = apprentice(
        &["decode", "kobuki", "--events", path.to_str().unwrap()],
        None,
    );
    let l = lines(&out);
    assert_eq!(l[0]["event"], "opened");
}

#[test]
fn capture_stargazer_from_stdin() {
    let out = apprentice(&["decode", "stargazer", "-"], Some(&capture_bytes()));
    assert!(out.status.success());
    let l = lines(&out);
    assert_eq!(l.len(), 3);
    assert_eq!(l[0]["kind"], "pose");
    assert_eq!(l[0]["landmarks"][0]["id"], 48);
    assert_eq!(l[0]["t"], 0.03);
    assert_eq!(l[1]["dir"], "tx");
    assert_eq!(l[1]["kind"], "command");
    assert_eq!(l[1]["name"], "CalcStart");
    assert_eq!(l[2]["frames"], 2);
}

#[test]
fn torn_capture_prints_what_it_has_then_fails() {
    let bytes = capture_bytes();
    let torn = &bytes[..bytes.len() - 20];
    let path = temp_file("torn.apcap", torn);
    let out = apprentice(&["decode", "kobuki", path.to_str().unwrap()], None);
    assert_eq!(out.status.code(), Some(2));
    let l = lines(&out);
    assert_eq!(l.len(), 3, "the intact records are decoded");
    let s = &l[2];
    assert_eq!(s["summary"], true);
    assert!(s["error"].as_str().unwrap().contains("record 6"));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(path.to_str().unwrap()) && err.contains("byte"),
        "{err}"
    );
}

#[test]
fn bad_input_is_named() {
    let out = apprentice(&["decode", "kobuki", "/nonexistent/capture.apcap"], None);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/nonexistent/capture.apcap"), "{err}");
    assert!(out.stdout.is_empty());

    let out = apprentice(
        &["decode", "kobuki", "--format", "capture", "-"],
        Some(b"\xAA\x55 raw bytes"),
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a capture"));

    let out = apprentice(&["decode", "roomba", "-"], Some(b""));
    assert_eq!(out.status.code(), Some(2), "clap rejects an unknown device");
}

#[test]
fn empty_input_gives_a_zero_summary() {
    let out = apprentice(&["decode", "kobuki", "-"], Some(b""));
    assert!(out.status.success());
    let l = lines(&out);
    assert_eq!(l.len(), 1);
    assert_eq!(l[0]["frames"], 0);
    assert_eq!(l[0]["skipped_bytes"], 0);
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn a_capture_mangled_in_transfer_is_refused_not_decoded_as_raw() {
    let good = capture_bytes();
    // What a text-mode copy does: every CR LF becomes LF, the magic's included.
    let mut lf = Vec::new();
    let mut i = 0;
    while i < good.len() {
        if good[i] == b'\r' && good.get(i + 1) == Some(&b'\n') {
            i += 1;
        }
        lf.push(good[i]);
        i += 1;
    }
    let mut seven_bit = good.clone();
    seven_bit[0] &= 0x7F;
    for (name, bytes, how) in [
        ("lf.apcap", lf, "CR LF was turned into LF"),
        ("7bit.apcap", seven_bit, "first byte 0x89"),
    ] {
        let path = temp_file(name, &bytes);
        for format in ["auto", "capture"] {
            let out = apprentice(
                &[
                    "decode",
                    "kobuki",
                    "--format",
                    format,
                    path.to_str().unwrap(),
                ],
                None,
            );
            assert_eq!(out.status.code(), Some(2), "{name} --format {format}");
            let err = stderr(&out);
            assert!(
                err.contains(path.to_str().unwrap())
                    && err.contains("damaged capture")
                    && err.contains(how),
                "{name} --format {format}: {err}"
            );
            assert!(out.stdout.is_empty(), "no bogus frames");
        }
        // Asked for explicitly, it is still decoded as raw bytes.
        let out = apprentice(
            &[
                "decode",
                "kobuki",
                "--format",
                "raw",
                path.to_str().unwrap(),
            ],
            None,
        );
        assert!(out.status.success(), "{}", stderr(&out));
    }
}

#[test]
fn a_capture_header_length_is_checked() {
    let mut bytes = capture_bytes();
    bytes[10..12].copy_from_slice(&65_535u16.to_le_bytes());
    bytes.extend(vec![0u8; 70_000]); // long enough to hold such a header
    let path = temp_file("hlen.apcap", &bytes);
    let out = apprentice(&["decode", "kobuki", path.to_str().unwrap()], None);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(
        err.contains("header length 65535 at byte 10") && err.contains("24"),
        "{err}"
    );
    assert!(
        !err.contains("record") && !err.contains("holds no"),
        "names the header, not what follows from it: {err}"
    );
}

#[test]
fn input_without_a_single_frame_gets_a_warning() {
    // 20 kB of noise (a fixed LCG, no frame in it).
    let mut x: u32 = 12_345;
    let noise: Vec<u8> = (0..20_000)
        .map(|_| {
            x = x.wrapping_mul(1_103_515_245).wrapping_add(12_345);
            (x >> 16) as u8
        })
        .collect();
    let path = temp_file("noise.bin", &noise);
    for device in ["kobuki", "stargazer"] {
        for format in ["auto", "raw"] {
            let out = apprentice(
                &["decode", device, "--format", format, path.to_str().unwrap()],
                None,
            );
            assert!(out.status.success(), "the counters are the answer");
            let l = lines(&out);
            assert_eq!((l.len(), &l[0]["frames"]), (1, &Value::from(0)));
            let err = stderr(&out);
            assert_eq!(err.lines().count(), 1, "{err}");
            assert!(
                err.contains(&format!("no {device} frames found in 20000 bytes"))
                    && err.contains("right device"),
                "{err}"
            );
        }
    }
    let empty = temp_file("empty.bin", b"");
    let out = apprentice(&["decode", "kobuki", empty.to_str().unwrap()], None);
    assert!(out.status.success());
    let err = stderr(&out);
    assert!(
        err.contains(empty.to_str().unwrap()) && err.contains("is empty"),
        "{err}"
    );
    let out = apprentice(&["decode", "kobuki", "-"], Some(b""));
    assert!(stderr(&out).contains("stdin is empty"), "{}", stderr(&out));

    // A file with frames: no warning.
    let path = temp_file("frames.bin", &frame_with_timestamp(1));
    let out = apprentice(&["decode", "kobuki", path.to_str().unwrap()], None);
    assert!(out.stderr.is_empty(), "{}", stderr(&out));
}
