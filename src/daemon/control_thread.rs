//! The control thread's I/O: a tokio current-thread runtime owning both serial ports
//! (`tokio-serial`), waking on Kobuki bytes, StarGazer bytes or the next deadline. The loop is
//! paced by the Kobuki's 50 Hz feedback: each frame's command is written before the next read.
//!
//! Per Kobuki read: every complete feedback frame → [`Controller::poll_kobuki`] → its Base
//! Control frame written at once, then the StarGazer's next paced command byte, if due. Lost
//! ports (EIO, EOF, a write error) are closed and reopened with back-off. With `[capture]`
//! enabled every byte read and written, and every port opened or lost, also goes to the capture
//! thread through a [`Tap`] (copied, never waited for).

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio_serial::SerialStream;

use super::capture::Tap;
use super::clock::SharedClock;
use super::controller::Controller;
use super::health::Health;
use super::messages::{ControlEvent, ToIpc};
use super::serial::{Attempt, Link, PortSpec};
use super::stop::StopSignal;
use crate::control::mode::Device;

/// The longest the loop sleeps (real time) before looking at the stop flag and the clock.
const MAX_SLEEP: Duration = Duration::from_millis(20);

pub struct ControlThreadSetup {
    pub kobuki: PortSpec,
    pub stargazer: PortSpec,
    /// Reconnect delays: first and longest.
    pub backoff: (Duration, Duration),
    pub clock: SharedClock,
    pub stop: StopSignal,
    pub health: Arc<Health>,
    /// Try SCHED_FIFO for this thread.
    pub realtime: bool,
    /// Where the serial traffic is recorded (`[capture] enabled`).
    pub capture: Option<Tap>,
}

/// Reads into `buf` from the port, or never completes while it is closed.
async fn read_some(stream: &mut Option<SerialStream>, buf: &mut [u8]) -> std::io::Result<usize> {
    match stream {
        Some(s) => s.read(buf).await,
        None => std::future::pending().await,
    }
}

/// Runs the control loop until a stop is requested; the last frame to the base is 0/0.
pub fn run(mut ctl: Controller, setup: ControlThreadSetup) -> Result<(), String> {
    if setup.realtime
        && let Err(e) = super::realtime::set_fifo(super::realtime::CONTROL_PRIORITY)
    {
        tracing::warn!(
            error = %e,
            "no SCHED_FIFO for the control thread (LimitRTPRIO= in the unit allows it); running at normal priority"
        );
    }
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_io()
        .enable_time()
        .build()
        .map_err(|e| format!("cannot start the control thread's runtime: {e}"))?;
    rt.block_on(control_loop(&mut ctl, setup));
    Ok(())
}

struct Shell {
    kobuki: Link,
    stargazer: Link,
    clock: SharedClock,
    health: Arc<Health>,
    last_frame: Option<Instant>,
    capture: Option<Tap>,
}

async fn control_loop(ctl: &mut Controller, setup: ControlThreadSetup) {
    let mut sh = Shell {
        kobuki: Link::new(setup.kobuki, setup.backoff),
        stargazer: Link::new(setup.stargazer, setup.backoff),
        clock: setup.clock,
        health: setup.health,
        last_frame: None,
        capture: setup.capture,
    };
    let mut kbuf = [0u8; 1024];
    let mut sbuf = [0u8; 512];
    loop {
        sh.health.control.beat();
        let now = sh.clock.now();
        if setup.stop.is_requested() {
            break;
        }
        sh.reconnect(ctl, now);
        let mut deadline = ctl.next_deadline(now);
        for t in [sh.kobuki.next_attempt(), sh.stargazer.next_attempt()]
            .into_iter()
            .flatten()
        {
            deadline = deadline.min(t);
        }
        let sleep = sh.clock.sleep_for(deadline).min(MAX_SLEEP);
        tokio::select! {
            biased;
            r = read_some(&mut sh.kobuki.stream, &mut kbuf) => match r {
                Ok(0) => sh.lost(ctl, Device::Kobuki, std::io::ErrorKind::UnexpectedEof),
                Ok(n) => {
                    sh.tap(Device::Kobuki, Dir::Rx, &kbuf[..n]);
                    sh.kobuki_bytes(ctl, &kbuf[..n]).await;
                }
                Err(e) => sh.lost(ctl, Device::Kobuki, e.kind()),
            },
            r = read_some(&mut sh.stargazer.stream, &mut sbuf) => match r {
                Ok(0) => sh.lost(ctl, Device::StarGazer, std::io::ErrorKind::UnexpectedEof),
                Ok(n) => {
                    sh.tap(Device::StarGazer, Dir::Rx, &sbuf[..n]);
                    let now = sh.clock.now();
                    ctl.stargazer_bytes(&sbuf[..n], now);
                }
                Err(e) => sh.lost(ctl, Device::StarGazer, e.kind()),
            },
            _ = tokio::time::sleep(sleep) => {
                let now = sh.clock.now();
                ctl.on_timer(now);
                // With the base streaming, StarGazer bytes go out after its frames (the
                // lockstep simulation relies on that); without it, on the timer.
                if !ctl.kobuki_streaming() {
                    sh.stargazer_transmit(ctl, now).await;
                }
            }
        }
    }
    // The base stops now, whatever it was doing.
    let stop = ctl.stop_frame();
    if let Some(s) = sh.kobuki.stream.as_mut()
        && s.write_all(stop.as_bytes()).await.is_ok()
    {
        let _ = s.flush().await;
        sh.tap(Device::Kobuki, Dir::Tx, stop.as_bytes());
    }
}

/// Which way captured bytes went.
#[derive(Clone, Copy)]
enum Dir {
    Rx,
    Tx,
}

impl Shell {
    /// Hands traffic to the capture, if it is on.
    fn tap(&self, device: Device, dir: Dir, bytes: &[u8]) {
        if let Some(tap) = &self.capture {
            let now = self.clock.now();
            match dir {
                Dir::Rx => tap.rx(now, device, bytes),
                Dir::Tx => tap.tx(now, device, bytes),
            }
        }
    }

    fn reconnect(&mut self, ctl: &mut Controller, now: Duration) {
        for device in [Device::Kobuki, Device::StarGazer] {
            let link = match device {
                Device::Kobuki => &mut self.kobuki,
                Device::StarGazer => &mut self.stargazer,
            };
            match link.try_open(now) {
                Attempt::Nothing => {}
                Attempt::Opened => {
                    if let Some(tap) = &self.capture {
                        tap.opened(now, device);
                    }
                    match device {
                        Device::Kobuki => {
                            self.health.kobuki_open.store(true, Ordering::Release);
                            self.last_frame = None;
                            ctl.kobuki_opened(now);
                        }
                        Device::StarGazer => {
                            self.health.stargazer_open.store(true, Ordering::Release);
                            ctl.stargazer_opened(now);
                        }
                    }
                }
                Attempt::Failed {
                    error,
                    retry_in,
                    first,
                } => {
                    if first {
                        ctl.report(ToIpc::Event(ControlEvent::SerialOpenFailed {
                            device,
                            kind: error.kind(),
                            retry_in,
                        }));
                        // Opening is rare and off the frame path: the text (with the OS's
                        // reason) is worth its allocation here.
                        ctl.report(ToIpc::Text {
                            kind: crate::diag::EventKind::Serial,
                            text: format!(
                                "cannot open the {} port {}: {error}; retrying with back-off",
                                device.name(),
                                link.spec.path.display()
                            ),
                        });
                    }
                }
            }
        }
    }

    fn lost(&mut self, ctl: &mut Controller, device: Device, kind: std::io::ErrorKind) {
        let now = self.clock.now();
        if let Some(tap) = &self.capture {
            tap.closed(now, device, kind);
        }
        match device {
            Device::Kobuki => {
                self.kobuki.close(now);
                self.health.kobuki_open.store(false, Ordering::Release);
                ctl.kobuki_lost(kind, now);
            }
            Device::StarGazer => {
                self.stargazer.close(now);
                self.health.stargazer_open.store(false, Ordering::Release);
                ctl.stargazer_lost(kind, now);
            }
        }
    }

    /// Every complete frame in `bytes` gets its command written before the next is handled.
    async fn kobuki_bytes(&mut self, ctl: &mut Controller, bytes: &[u8]) {
        let arrived = Instant::now();
        let now = self.clock.now();
        let mut rest = bytes;
        while let Some(frame) = ctl.poll_kobuki(&mut rest, now) {
            let Some(port) = self.kobuki.stream.as_mut() else {
                return;
            };
            if let Err(e) = port.write_all(frame.as_bytes()).await {
                self.lost(ctl, Device::Kobuki, e.kind());
                return;
            }
            self.tap(Device::Kobuki, Dir::Tx, frame.as_bytes());
            let written = Instant::now();
            let period = self
                .last_frame
                .map(|t| arrived.saturating_duration_since(t));
            self.last_frame = Some(arrived);
            ctl.record_timing(period, written.saturating_duration_since(arrived), now);
            self.health.ticked.store(true, Ordering::Release);
            self.stargazer_transmit(ctl, now).await;
        }
    }

    async fn stargazer_transmit(&mut self, ctl: &mut Controller, now: Duration) {
        let Some(byte) = ctl.stargazer_transmit(now) else {
            return;
        };
        let Some(port) = self.stargazer.stream.as_mut() else {
            return;
        };
        match port.write_all(&[byte]).await {
            Ok(()) => self.tap(Device::StarGazer, Dir::Tx, &[byte]),
            Err(e) => self.lost(ctl, Device::StarGazer, e.kind()),
        }
    }
}
