//! The terminal paths of `teleop` (raw keyboard mode) and `diag` (the live ANSI view), on a
//! real pseudo-terminal.

mod diag_common;

use apprentice::diag::IpcSettings;
use diag_common::{FakeDaemon, FakeOptions};
use std::fs::File;
use std::io::{Read, Write};
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const T: Duration = Duration::from_secs(5);

struct Pty {
    master: File,
    slave: OwnedFd,
}

fn pty() -> Pty {
    let (mut m, mut s) = (0, 0);
    // SAFETY: openpty writes two descriptors; null name/termios/winsize are allowed.
    let rc = unsafe {
        libc::openpty(
            &mut m,
            &mut s,
            std::ptr::null_mut(),
            std::ptr::null(),
            std::ptr::null(),
        )
    };
    assert_eq!(rc, 0, "openpty: {}", std::io::Error::last_os_error());
    // SAFETY: both descriptors are fresh and owned here.
    unsafe {
        Pty {
            master: File::from_raw_fd(m),
            slave: OwnedFd::from_raw_fd(s),
        }
    }
}

fn lflag(fd: &OwnedFd) -> libc::tcflag_t {
    // SAFETY: termios is plain data filled by tcgetattr.
    let mut t: libc::termios = unsafe { std::mem::zeroed() };
    assert_eq!(unsafe { libc::tcgetattr(fd.as_raw_fd(), &mut t) }, 0);
    t.c_lflag
}

fn apprentice(settings: &IpcSettings, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_apprentice"));
    c.args(args);
    c.args(["--prefix", settings.prefix.as_deref().unwrap()]);
    c.arg("--ipc-root").arg(settings.root.as_ref().unwrap());
    c
}

/// Reads what the child wrote to the terminal so far (non-blocking, with a deadline).
fn drain(master: &mut File, until: impl Fn(&str) -> bool) -> String {
    let mut seen = Vec::new();
    let start = Instant::now();
    let mut buf = [0u8; 4096];
    while start.elapsed() < T {
        let mut pfd = libc::pollfd {
            fd: master.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        };
        // SAFETY: one valid pollfd.
        if unsafe { libc::poll(&mut pfd, 1, 50) } > 0 {
            match master.read(&mut buf) {
                Ok(0) | Err(_) => break,
                Ok(n) => seen.extend_from_slice(&buf[..n]),
            }
        }
        if until(&String::from_utf8_lossy(&seen)) {
            break;
        }
    }
    String::from_utf8_lossy(&seen).into_owned()
}

#[test]
fn teleop_puts_the_terminal_in_raw_mode_and_restores_it() {
    let d = FakeDaemon::start(IpcSettings::isolated("ttytel"), FakeOptions::default());
    let mut p = pty();
    let before = lflag(&p.slave);
    assert_ne!(before & libc::ICANON, 0, "a fresh pty is canonical");
    let stdin = File::from(p.slave.try_clone().unwrap());
    let stdout = File::from(p.slave.try_clone().unwrap());
    let mut child = apprentice(&d.settings, &["teleop"])
        .stdin(Stdio::from(stdin))
        .stdout(Stdio::from(stdout))
        .spawn()
        .unwrap();
    // Wait for the prompt: by then raw mode is on.
    let shown = drain(&mut p.master, |s| s.contains("q quit"));
    assert!(shown.contains("v +0.00 m/s"), "{shown:?}");
    assert_eq!(
        lflag(&p.slave) & (libc::ICANON | libc::ECHO),
        0,
        "raw mode while driving"
    );

    // No Enter needed: single keys act at once, arrows included.
    p.master.write_all(b"w\x1b[A").unwrap();
    assert!(d.wait_for(T, |l| {
        l.teleop.last().is_some_and(|t| (t.v - 0.1).abs() < 1e-6)
    }));
    let shown = drain(&mut p.master, |s| s.contains("v +0.10"));
    assert!(shown.contains("v +0.10 m/s"), "{shown:?}");

    p.master.write_all(b"q").unwrap();
    assert_eq!(child.wait().unwrap().code(), Some(0));
    assert_eq!(lflag(&p.slave), before, "terminal settings restored");
    assert!(d.wait_for(T, |l| l.teleop.last().is_some_and(|t| t.v == 0.0)));
}

#[test]
fn teleop_restores_the_terminal_and_stops_on_sigterm() {
    let d = FakeDaemon::start(IpcSettings::isolated("ttysig"), FakeOptions::default());
    let mut p = pty();
    let before = lflag(&p.slave);
    let mut child = apprentice(&d.settings, &["teleop"])
        .stdin(Stdio::from(File::from(p.slave.try_clone().unwrap())))
        .stdout(Stdio::from(File::from(p.slave.try_clone().unwrap())))
        .spawn()
        .unwrap();
    drain(&mut p.master, |s| s.contains("q quit"));
    p.master.write_all(b"ww").unwrap();
    assert!(d.wait_for(T, |l| l.teleop.last().is_some_and(|t| t.v > 0.05)));
    // SAFETY: signalling our own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    assert_eq!(child.wait().unwrap().code(), Some(0));
    assert_eq!(lflag(&p.slave), before);
    assert!(d.wait_for(T, |l| l.teleop.last().is_some_and(|t| t.v == 0.0)));
}

#[test]
fn diag_live_view_redraws_and_ends_cleanly_on_sigint() {
    let d = FakeDaemon::start(IpcSettings::isolated("ttydiag"), FakeOptions::default());
    let mut p = pty();
    let mut child = apprentice(&d.settings, &["diag", "--rate", "10"])
        .stdout(Stdio::from(File::from(p.slave.try_clone().unwrap())))
        .stdin(Stdio::null())
        .spawn()
        .unwrap();
    // Several frames: each starts with cursor-home.
    let shown = drain(&mut p.master, |s| {
        s.matches("\x1b[H").count() >= 3 && s.contains("IDLE")
    });
    assert!(shown.contains("\x1b[?25l"), "cursor hidden");
    assert!(shown.contains("IDLE"), "{shown:?}");
    assert!(shown.contains("fake daemon up"), "events shown: {shown:?}");
    assert!(
        shown.contains("rev 1: 3 cells to (1,1)"),
        "plan shown: {shown:?}"
    );
    // SAFETY: signalling our own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let rest = drain(&mut p.master, |s| s.contains("\x1b[?25h"));
    assert!(rest.contains("\x1b[?25h"), "cursor shown again");
    assert_eq!(child.wait().unwrap().code(), Some(0));
}
