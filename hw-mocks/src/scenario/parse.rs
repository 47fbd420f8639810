//! The scenario text format: one step per line, `#` starts a comment, an optional `at <time>`
//! prefix waits for an absolute time first. The grammar is in `hw-mocks/README.md`.

use super::{
    Condition, DRIVE_SPEED, DRIVE_TOLERANCE, Line, STEP_TIMEOUT, Scenario, ScenarioError, Step,
};
use crate::fault::{DeviceId, Fault};
use crate::geometry::{Cell, Pose};
use crate::kobuki::{Button, Side};
use std::time::Duration;

type Result<T> = std::result::Result<T, String>;

pub(crate) fn parse(text: &str) -> std::result::Result<Scenario, ScenarioError> {
    let mut scenario = Scenario::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let content = raw.split('#').next().unwrap_or("").trim();
        if content.is_empty() {
            continue;
        }
        let words: Vec<&str> = content.split_whitespace().collect();
        let err = |message: String| ScenarioError { line, message };
        let rest = if words[0] == "at" {
            let t = words
                .get(1)
                .ok_or_else(|| err("'at' needs a time, e.g. 'at 2s press B0'".into()))
                .and_then(|w| duration(w).map_err(err))?;
            scenario.steps.push(Line {
                line,
                text: format!("at {}", words[1]),
                step: Step::At(t),
            });
            if words.len() == 2 {
                continue; // `at 5s` alone just waits
            }
            &words[2..]
        } else {
            &words[..]
        };
        let step = step(rest).map_err(err)?;
        scenario.steps.push(Line {
            line,
            text: rest.join(" "),
            step,
        });
    }
    Ok(scenario)
}

/// `3s`, `1.5s`, `250ms`.
pub(crate) fn duration(w: &str) -> Result<Duration> {
    let (num, scale) = if let Some(n) = w.strip_suffix("ms") {
        (n, 0.001)
    } else if let Some(n) = w.strip_suffix('s') {
        (n, 1.0)
    } else {
        return Err(format!(
            "'{w}' is not a duration: write it with a unit, e.g. 3s, 1.5s or 250ms"
        ));
    };
    let v: f64 = num
        .parse()
        .map_err(|_| format!("'{w}' is not a duration: '{num}' is not a number"))?;
    if !(v.is_finite() && v >= 0.0) {
        return Err(format!(
            "'{w}' is not a duration: it must be zero or positive"
        ));
    }
    Duration::try_from_secs_f64(v * scale).map_err(|_| format!("duration '{w}' is too long"))
}

fn number(w: Option<&&str>, what: &str) -> Result<f64> {
    let w = w.ok_or_else(|| format!("missing {what}"))?;
    let v: f64 = w
        .parse()
        .map_err(|_| format!("{what} '{w}' is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{what} '{w}' is not finite"))
    }
}

fn count(w: Option<&&str>, what: &str) -> Result<u32> {
    let w = w.ok_or_else(|| format!("missing {what}"))?;
    w.parse()
        .map_err(|_| format!("{what} '{w}' is not a whole number ≥ 0"))
}

fn on_off(w: Option<&&str>) -> Result<bool> {
    match w.copied() {
        Some("on") => Ok(true),
        Some("off") => Ok(false),
        Some(other) => Err(format!("expected 'on' or 'off', got '{other}'")),
        None => Err("missing 'on' or 'off'".into()),
    }
}

fn side(w: Option<&&str>, both: bool) -> Result<Side> {
    match w.copied() {
        Some("left") => Ok(Side::Left),
        Some("right") => Ok(Side::Right),
        Some("centre" | "center") if !both => Ok(Side::Centre),
        Some("both") if both => Ok(Side::Centre),
        Some(other) => Err(format!(
            "unknown side '{other}' (expected left, right or {})",
            if both { "both" } else { "centre" }
        )),
        None => Err("missing side".into()),
    }
}

fn no_more(words: &[&str], used: usize) -> Result<()> {
    match words.get(used) {
        None => Ok(()),
        Some(w) => Err(format!(
            "unexpected '{w}' after '{}'",
            words[..used].join(" ")
        )),
    }
}

fn angle(w: Option<&&str>) -> Result<f64> {
    let w = w.ok_or("missing heading")?;
    let (num, rad) = if let Some(n) = w.strip_suffix("rad") {
        (n, true)
    } else if let Some(n) = w.strip_suffix("deg") {
        (n, false)
    } else {
        (*w, false)
    };
    let v: f64 = num
        .parse()
        .map_err(|_| format!("heading '{w}' is not a number (degrees, or append 'rad')"))?;
    if !v.is_finite() {
        return Err(format!("heading '{w}' is not finite"));
    }
    Ok(if rad { v } else { v.to_radians() })
}

fn condition(words: &[&str]) -> Result<Condition> {
    match words {
        [] => Err("missing condition".into()),
        ["cell", c, r] => Ok(Condition::Cell(Cell::new(
            count(Some(c), "column")?,
            count(Some(r), "row")?,
        ))),
        ["cell", ..] => Err("'cell' needs a column and a row: 'cell 3 4'".into()),
        ["near", rest @ ..] if rest.len() == 2 || rest.len() == 3 => Ok(Condition::Near {
            x: number(rest.first(), "x")?,
            y: number(rest.get(1), "y")?,
            radius: match rest.get(2) {
                Some(r) => number(Some(r), "radius")?,
                None => DRIVE_TOLERANCE * 2.0,
            },
        }),
        ["near", ..] => Err("'near' needs x, y and an optional radius: 'near 1.5 2 0.1'".into()),
        ["stopped"] => Ok(Condition::Stopped),
        ["bumper"] => Ok(Condition::Bumper),
        ["sound"] => Ok(Condition::Sound),
        host => Ok(Condition::Host(host.join(" "))),
    }
}

/// Splits a trailing `timeout <d>` off `words`.
fn timeout_suffix<'a, 'b>(words: &'a [&'b str]) -> Result<(&'a [&'b str], Option<Duration>)> {
    match words {
        [head @ .., "timeout", d] => Ok((head, Some(duration(d)?))),
        [.., "timeout"] => Err("'timeout' needs a duration".into()),
        _ => Ok((words, None)),
    }
}

fn fault(words: &[&str]) -> Result<(DeviceId, Fault)> {
    let device = match words.first().copied() {
        Some("kobuki") => DeviceId::Kobuki,
        Some("stargazer") => DeviceId::StarGazer,
        Some(other) => {
            return Err(format!(
                "unknown device '{other}' (expected kobuki or stargazer)"
            ));
        }
        None => return Err("'fault' needs a device: 'fault kobuki garbage 20'".into()),
    };
    let kind = words
        .get(1)
        .copied()
        .ok_or("'fault' needs a kind after the device")?;
    let fault = match kind {
        "garbage" => {
            let any = match words.get(3).copied() {
                None => false,
                Some("any") => true,
                Some(w) => return Err(format!("unexpected '{w}' (garbage takes 'any')")),
            };
            no_more(words, if any { 4 } else { 3 })?;
            Fault::Garbage {
                bytes: count(words.get(2), "byte count")?,
                any,
            }
        }
        "bitflip" => {
            let frames = count(words.get(2), "frame count")?;
            let bits = match words.get(3) {
                Some(b) => count(Some(b), "bits per frame")?.max(1),
                None => 1,
            };
            no_more(words, 3 + usize::from(words.len() > 3))?;
            Fault::BitFlip { frames, bits }
        }
        "drop" => {
            let frames = count(words.get(2), "frame count")?;
            let bytes = match words.get(3) {
                Some(b) => count(Some(b), "bytes per frame")?.max(1),
                None => 1,
            };
            no_more(words, 3 + usize::from(words.len() > 3))?;
            Fault::Drop { frames, bytes }
        }
        "stall" => {
            let d = words.get(2).ok_or("'stall' needs a duration")?;
            no_more(words, 3)?;
            Fault::Stall {
                duration: duration(d)?,
            }
        }
        "baud" => {
            let baud = count(words.get(2), "baud rate")?;
            if !(300..=4_000_000).contains(&baud) {
                return Err(format!("baud rate {baud} is not between 300 and 4000000"));
            }
            no_more(words, 4)?;
            Fault::WrongBaud {
                baud,
                frames: count(words.get(3), "frame count")?,
            }
        }
        "unplug" => match &words[2..] {
            [] => Fault::Unplug { duration: None },
            ["for", d] => Fault::Unplug {
                duration: Some(duration(d)?),
            },
            _ => return Err("'unplug' takes nothing or 'for <duration>'".into()),
        },
        "replug" => match &words[2..] {
            [] => Fault::Replug { power_cycle: false },
            ["power-cycle"] => Fault::Replug { power_cycle: true },
            _ => return Err("'replug' takes nothing or 'power-cycle'".into()),
        },
        other => {
            return Err(format!(
                "unknown fault '{other}' (expected garbage, bitflip, drop, stall, baud, unplug or replug)"
            ));
        }
    };
    Ok((device, fault))
}

fn step(words: &[&str]) -> Result<Step> {
    let Some(&verb) = words.first() else {
        return Err("missing step".into());
    };
    Ok(match verb {
        "wait" => {
            no_more(words, 2)?;
            Step::Wait(duration(words.get(1).ok_or("'wait' needs a duration")?)?)
        }
        "press" => {
            no_more(words, 2)?;
            Step::Press(match words.get(1).copied() {
                Some("B0" | "b0") => Button::B0,
                Some("B1" | "b1") => Button::B1,
                Some("B2" | "b2") => Button::B2,
                Some(other) => return Err(format!("unknown button '{other}' (B0, B1 or B2)")),
                None => return Err("'press' needs a button: B0, B1 or B2".into()),
            })
        }
        "switch" => {
            no_more(words, 3)?;
            let channel = count(words.get(1), "input channel")?;
            if channel > 3 {
                return Err(format!("input channel {channel} does not exist (0–3)"));
            }
            Step::Switch {
                channel: channel as u8,
                on: on_off(words.get(2))?,
            }
        }
        "cliff" => {
            no_more(words, 3)?;
            Step::Cliff {
                side: side(words.get(1), false)?,
                on: on_off(words.get(2))?,
            }
        }
        "wheel-drop" => {
            no_more(words, 3)?;
            Step::WheelDrop {
                side: side(words.get(1), true)?,
                on: on_off(words.get(2))?,
            }
        }
        "obstacle" | "clear" => {
            let cell = Cell::new(count(words.get(1), "column")?, count(words.get(2), "row")?);
            no_more(words, 3)?;
            Step::Obstacle {
                cell,
                on: verb == "obstacle",
            }
        }
        "place" => {
            no_more(words, 4)?;
            Step::Place(Pose::new(
                number(words.get(1), "x")?,
                number(words.get(2), "y")?,
                angle(words.get(3))?,
            ))
        }
        "fault" => {
            let (device, fault) = fault(&words[1..])?;
            Step::Fault { device, fault }
        }
        "landmark" => {
            no_more(words, 3)?;
            Step::Landmark {
                id: count(words.get(1), "landmark ID")?,
                visible: on_off(words.get(2))?,
            }
        }
        "teleop" => match words {
            [_, v, w, "for", d] => Step::Teleop {
                v: number(Some(v), "speed")?,
                omega: number(Some(w), "turn rate")?,
                duration: duration(d)?,
            },
            _ => {
                return Err(
                    "'teleop' needs '<v> <ω> for <duration>': 'teleop 0.2 0 for 3s'".into(),
                );
            }
        },
        "drive-to" => {
            let x = number(words.get(1), "x")?;
            let y = number(words.get(2), "y")?;
            let (mut speed, mut tolerance, mut timeout) =
                (DRIVE_SPEED, DRIVE_TOLERANCE, STEP_TIMEOUT);
            let mut rest = &words[3.min(words.len())..];
            while let [key, value, tail @ ..] = rest {
                match *key {
                    "speed" => speed = number(Some(value), "speed")?,
                    "tolerance" => tolerance = number(Some(value), "tolerance")?,
                    "timeout" => timeout = duration(value)?,
                    other => {
                        return Err(format!(
                            "unknown drive-to option '{other}' (speed, tolerance or timeout)"
                        ));
                    }
                }
                rest = tail;
            }
            if let [w] = rest {
                return Err(format!("drive-to option '{w}' needs a value"));
            }
            if speed <= 0.0 || tolerance <= 0.0 {
                return Err("drive-to speed and tolerance must be positive".into());
            }
            Step::DriveTo {
                x,
                y,
                speed,
                tolerance,
                timeout,
            }
        }
        "wait-until" => {
            let (cond, timeout) = timeout_suffix(&words[1..])?;
            Step::WaitUntil {
                condition: condition(cond)?,
                timeout: timeout.unwrap_or(STEP_TIMEOUT),
            }
        }
        "expect" => Step::Expect(condition(&words[1..])?),
        "ctl" => {
            if words.len() < 2 {
                return Err("'ctl' needs a command: 'ctl teach'".into());
            }
            Step::Control(words[1..].join(" "))
        }
        other => {
            return Err(format!(
                "unknown step '{other}' (expected at, wait, press, switch, cliff, wheel-drop, \
                 obstacle, clear, place, fault, landmark, teleop, drive-to, wait-until, expect \
                 or ctl)"
            ));
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_step_parses() {
        let text = "\
# teach the route
at 2s press B0
teleop 0.2 0 for 3s       # straight
at 10s
drive-to 1.5 2.0 speed 0.3 tolerance 0.1 timeout 40s
wait 500ms
wait-until mode Ready timeout 60s
wait-until cell 3 4
expect near 1.5 2 0.2
obstacle 3 4
clear 3 4
place 1.0 1.0 90
place 1 1 1.57rad
fault kobuki garbage 20
fault stargazer garbage 5 any
fault kobuki bitflip 3
fault kobuki drop 2 4
fault stargazer stall 1.5s
fault kobuki baud 57600 3
fault kobuki unplug for 2s
fault stargazer unplug
fault stargazer replug power-cycle
switch 0 on
cliff left on
wheel-drop both off
landmark 12 off
ctl block 3,4
";
        let s = parse(text).unwrap();
        assert_eq!(s.steps.len(), 27);
        assert_eq!(s.steps[0].step, Step::At(Duration::from_secs(2)));
        assert_eq!(s.steps[1].step, Step::Press(Button::B0));
        assert_eq!(s.steps[1].line, 2);
        assert_eq!(
            s.steps[6].step,
            Step::WaitUntil {
                condition: Condition::Host("mode Ready".into()),
                timeout: Duration::from_secs(60)
            }
        );
        let Step::Place(p) = s.steps[11].step else {
            panic!()
        };
        assert!((p.theta - core::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(
            s.steps[16].step,
            Step::Fault {
                device: DeviceId::Kobuki,
                fault: Fault::Drop {
                    frames: 2,
                    bytes: 4
                }
            }
        );
        assert_eq!(s.steps[26].step, Step::Control("block 3,4".into()));
    }

    #[test]
    fn errors_name_the_line_and_the_problem() {
        let cases = [
            ("wait 3", "not a duration"),
            ("press B7", "unknown button 'B7'"),
            ("jump 1", "unknown step 'jump'"),
            ("fault kobuki melt", "unknown fault 'melt'"),
            ("fault toaster stall 1s", "unknown device 'toaster'"),
            ("teleop 0.2 0 3s", "'teleop' needs"),
            ("switch 7 on", "input channel 7"),
            ("obstacle 3", "missing row"),
            ("place 1 1 north", "heading 'north'"),
            ("drive-to 1 2 speed", "needs a value"),
            ("wait-until cell 3", "'cell' needs"),
            ("at press B0", "not a duration"),
            ("press B0 B1", "unexpected 'B1'"),
            ("fault kobuki baud 10 2", "baud rate 10"),
        ];
        for (text, want) in cases {
            let e = parse(&format!("# header\n{text}\n")).unwrap_err();
            assert_eq!(e.line, 2, "{text}");
            assert!(e.message.contains(want), "{text}: {}", e.message);
            assert!(e.to_string().starts_with("scenario line 2: "));
        }
    }
}
