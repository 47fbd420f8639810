//! The text of `apprentice diag`'s live view, pure: what it knows → lines. The command
//! redraws them with ANSI cursor control.

use super::types::{
    Event, LearnProgress, LearnState, Mode, Percentiles, Plan, PoseQuality, SerialCounters, Sides,
    Status,
};
use std::collections::VecDeque;
use std::fmt::Write;

/// Events kept on screen.
pub const EVENT_LINES: usize = 8;

/// Everything the view shows.
#[derive(Debug, Default)]
pub struct ViewState {
    pub domain: String,
    pub status: Option<Status>,
    /// No status for a while: the daemon is gone or stuck.
    pub stale: bool,
    pub plan: Option<Plan>,
    pub progress: Option<LearnProgress>,
    pub events: VecDeque<Event>,
}

impl ViewState {
    pub fn push_event(&mut self, e: Event) {
        if self.events.len() == EVENT_LINES {
            self.events.pop_front();
        }
        self.events.push_back(e);
    }
}

struct Paint {
    color: bool,
}

impl Paint {
    fn wrap(&self, code: &str, text: &str) -> String {
        if self.color {
            format!("\x1b[{code}m{text}\x1b[0m")
        } else {
            text.to_owned()
        }
    }
    fn bold(&self, t: &str) -> String {
        self.wrap("1", t)
    }
    fn red(&self, t: &str) -> String {
        self.wrap("1;31", t)
    }
    fn green(&self, t: &str) -> String {
        self.wrap("32", t)
    }
    fn yellow(&self, t: &str) -> String {
        self.wrap("33", t)
    }
    fn dim(&self, t: &str) -> String {
        self.wrap("2", t)
    }
}

/// `hh:mm:ss` of a millisecond count.
pub fn clock(ms: u64) -> String {
    let s = ms / 1000;
    format!("{:02}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

fn ms(us: u32) -> String {
    format!("{:.2} ms", f64::from(us) / 1000.0)
}

fn percentiles(p: Percentiles) -> String {
    format!("p50 {}  p99 {}  max {}", ms(p.p50), ms(p.p99), ms(p.max))
}

fn sides(p: &Paint, name: &str, s: Sides) -> String {
    let mark = |on: bool, c: &'static str| if on { c } else { "-" };
    let text = format!(
        "{}{}{}",
        mark(s.left, "L"),
        mark(s.centre, "C"),
        mark(s.right, "R")
    );
    format!(
        "{name} {}",
        if s.any() { p.red(&text) } else { p.dim(&text) }
    )
}

fn capture(p: &Paint, c: &crate::diag::Capture) -> String {
    let state = if c.recording {
        p.yellow("recording")
    } else {
        p.dim("off")
    };
    let dropped = format!("dropped {}", c.dropped);
    format!(
        "{:<10}{state}  {} files  {:.1} MB  {}",
        "capture",
        c.files,
        c.bytes as f64 / 1e6,
        if c.dropped > 0 {
            p.red(&dropped)
        } else {
            dropped
        },
    )
}

fn serial(p: &Paint, name: &str, c: &SerialCounters) -> String {
    let state = if c.connected {
        p.green("connected")
    } else {
        p.red("disconnected")
    };
    let bad = |n: u64, label: &str| {
        let t = format!("{label} {n}");
        if n > 0 { p.yellow(&t) } else { t }
    };
    format!(
        "{:<10}{state}  frames {}  {}  {}  {}  {}",
        name,
        c.frames,
        bad(c.bad_checksum, "bad checksum"),
        bad(c.skipped_bytes, "skipped"),
        bad(c.malformed, "malformed"),
        bad(c.reconnects, "reconnects"),
    )
}

/// The view's lines, without cursor control.
pub fn render(v: &ViewState, color: bool) -> Vec<String> {
    let p = Paint { color };
    let mut out = Vec::new();
    let Some(s) = &v.status else {
        out.push(format!("{} — {}", p.bold("apprentice diag"), v.domain));
        out.push(p.yellow(
            "waiting for the daemon's status… (is it running, as this user, with this prefix?)",
        ));
        return out;
    };
    let mut head = format!(
        "{} — {}   up {}  #{}",
        p.bold("apprentice diag"),
        v.domain,
        clock(s.uptime_ms),
        s.seq
    );
    if v.stale {
        head.push_str(&format!(
            "  {}",
            p.red("STALE: no status for over a second")
        ));
    }
    out.push(head);

    let mode = s.mode.as_str().to_uppercase();
    let mode = match s.mode {
        Mode::Halted => p.red(&mode),
        Mode::Ready | Mode::Driving => p.green(&mode),
        Mode::Teaching | Mode::Learning => p.yellow(&mode),
        Mode::Idle => p.bold(&mode),
    };
    let mut line = format!("{:<10}{mode}", "mode");
    if let Some(r) = s.halt_reason {
        line.push_str(&format!("  reason {}", p.red(r.as_str())));
    }
    if s.teleop_active {
        line.push_str(&format!("  {}", p.yellow("teleop active")));
    }
    out.push(line);

    let quality = match s.pose.quality {
        PoseQuality::Fused => p.green("fused"),
        PoseQuality::Odometry => p.yellow("odometry only"),
        PoseQuality::Lost => p.red("LOST"),
        PoseQuality::Unknown => p.dim("unknown"),
    };
    let fix = if s.pose.fix_age_ms == u32::MAX {
        "no fix yet".to_owned()
    } else {
        format!("fix {} ms ago", s.pose.fix_age_ms)
    };
    let cell = s
        .cell
        .map_or_else(|| p.dim("off grid"), |c| format!("cell {c}"));
    out.push(format!(
        "{:<10}x {:>7.3} m  y {:>7.3} m  θ {:>6.1}°  {quality} ({fix})  {cell}",
        "pose",
        s.pose.x,
        s.pose.y,
        s.pose.theta.to_degrees()
    ));

    let drop_text = format!(
        "{}{}",
        if s.wheel_drop.left { "L" } else { "-" },
        if s.wheel_drop.right { "R" } else { "-" }
    );
    let wheel_drop = if s.wheel_drop.any() {
        p.red(&drop_text)
    } else {
        p.dim(&drop_text)
    };
    let buttons = format!(
        "{}{}{}",
        if s.buttons.b0 { "0" } else { "-" },
        if s.buttons.b1 { "1" } else { "-" },
        if s.buttons.b2 { "2" } else { "-" }
    );
    out.push(format!(
        "{:<10}{:.1} V{}   {}  {}  wheel drop {wheel_drop}  buttons {buttons}",
        "base",
        s.battery_v,
        if s.charging { " charging" } else { "" },
        sides(&p, "bumper", s.bumper),
        sides(&p, "cliff", s.cliff),
    ));
    out.push(serial(&p, "kobuki", &s.serial.kobuki));
    out.push(serial(&p, "stargazer", &s.serial.stargazer));
    out.push(capture(&p, &s.serial.capture));
    out.push(format!(
        "{:<10}period {}",
        "loop",
        percentiles(s.timing.period_us)
    ));
    out.push(format!(
        "{:<10}work   {}",
        "",
        percentiles(s.timing.loop_us)
    ));

    let learning = match s.learning {
        LearnState::Running => p.yellow("running"),
        LearnState::Failed => p.red("failed"),
        LearnState::Succeeded => p.green("succeeded"),
        LearnState::Idle => "idle".to_owned(),
    };
    let model = if s.model.loaded {
        format!(
            "{} order {}, {}, {} demo cells",
            s.model.basis,
            s.model.order,
            if s.model.reproduced {
                p.green("reproduces the demo")
            } else {
                p.yellow("does not reproduce the demo")
            },
            s.model.demo_cells
        )
    } else {
        p.dim("no model")
    };
    out.push(format!("{:<10}{learning}   model {model}", "learning"));
    if let Some(pr) = &v.progress {
        let mut line = format!(
            "{:<10}{} order {} iteration {} ({:.1} s)",
            "",
            pr.stage,
            pr.order,
            pr.iteration,
            pr.elapsed_ms as f64 / 1000.0
        );
        if !pr.message.is_empty() {
            let _ = write!(line, "  {}", pr.message);
        }
        out.push(line);
    }

    match &v.plan {
        Some(plan) => {
            let dest = plan
                .destination
                .map_or_else(|| "no destination".to_owned(), |d| format!("to {d}"));
            out.push(format!(
                "{:<10}rev {}: {} cells {dest}, {} blocked{}, taught {} cells, {} replans",
                "plan",
                plan.revision,
                plan.path.len(),
                plan.blocked.len(),
                if plan.blocked.is_empty() {
                    String::new()
                } else {
                    let cells: Vec<String> =
                        plan.blocked.iter().take(6).map(|c| c.to_string()).collect();
                    let more = if plan.blocked.len() > 6 { " …" } else { "" };
                    format!(" {}{more}", cells.join(" "))
                },
                plan.taught.len(),
                s.replans
            ));
        }
        None => out.push(format!("{:<10}{}", "plan", p.dim("none"))),
    }

    out.push(p.bold("events"));
    if v.events.is_empty() {
        out.push(format!("  {}", p.dim("none yet")));
    }
    for e in &v.events {
        out.push(format!(
            "  {} {:<8} {}",
            clock(e.uptime_ms),
            e.kind.as_str(),
            e.text
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diag::types::{Cell, EventKind, HaltReason, Sides};

    #[test]
    fn waiting_view_says_what_to_check() {
        let v = ViewState {
            domain: "domain prefix x_".into(),
            ..Default::default()
        };
        let text = render(&v, false).join("\n");
        assert!(text.contains("waiting for the daemon"), "{text}");
        assert!(text.contains("prefix x_"));
    }

    #[test]
    fn the_view_shows_mode_reason_pose_flags_counters_plan_and_events() {
        let mut s = Status {
            mode: Mode::Halted,
            halt_reason: Some(HaltReason::Cliff),
            cell: Some(Cell::new(3, 4)),
            cliff: Sides {
                left: true,
                centre: false,
                right: false,
            },
            battery_v: 15.25,
            uptime_ms: 3_723_000,
            ..Status::default()
        };
        s.serial.kobuki.frames = 4242;
        s.serial.kobuki.bad_checksum = 3;
        s.serial.capture.recording = true;
        s.serial.capture.files = 2;
        s.serial.capture.bytes = 3_150_000;
        s.timing.period_us.p99 = 20_400;
        let mut v = ViewState {
            domain: "d".into(),
            status: Some(s),
            ..Default::default()
        };
        v.plan = Some(Plan {
            revision: 2,
            path: vec![Cell::new(3, 4), Cell::new(4, 4)],
            blocked: vec![Cell::new(5, 5)],
            destination: Some(Cell::new(4, 4)),
            ..Plan::default()
        });
        for i in 0..(EVENT_LINES + 2) {
            v.push_event(Event {
                uptime_ms: i as u64,
                kind: EventKind::Info,
                text: format!("e{i}"),
            });
        }
        let text = render(&v, false).join("\n");
        for needle in [
            "HALTED",
            "reason cliff",
            "cell (3,4)",
            "15.2 V",
            "cliff L--",
            "frames 4242",
            "bad checksum 3",
            "capture   recording  2 files  3.1 MB  dropped 0",
            "p99 20.40 ms",
            "rev 2: 2 cells to (4,4), 1 blocked (5,5)",
            "01:02:03",
            "e9",
        ] {
            assert!(text.contains(needle), "missing {needle:?} in\n{text}");
        }
        assert!(!text.contains("e1\n"), "old events scroll away:\n{text}");
        assert!(!text.contains('\x1b'), "no colour when disabled");
        assert!(render(&v, true).join("\n").contains("\x1b[1;31m"));
    }
}
