//! Opening a serial port with retry and back-off: the first retry after the initial delay, then
//! doubling up to the maximum; a success resets it. The daemon keeps running without a device
//! and picks it up when it appears (udev creates `/dev/kobuki` when the cable goes in).

use std::path::PathBuf;
use std::time::Duration;

use tokio_serial::{SerialPortBuilderExt, SerialStream};

use crate::control::mode::Device;

/// Which device, where, how fast.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PortSpec {
    pub device: Device,
    pub path: PathBuf,
    pub baud: u32,
}

/// What an open attempt did.
#[derive(Debug)]
pub enum Attempt {
    /// Not due yet, or already open.
    Nothing,
    Opened,
    /// Failed; the next attempt is in `retry_in`. `first` is set for the first failure after
    /// a success (or at start), so a long absence is reported once.
    Failed {
        error: std::io::Error,
        retry_in: Duration,
        first: bool,
    },
}

/// A serial port that may be closed, with its reconnect schedule (in the daemon's clock).
#[derive(Debug)]
pub struct Link {
    pub spec: PortSpec,
    pub stream: Option<SerialStream>,
    initial: Duration,
    max: Duration,
    delay: Duration,
    next_attempt: Duration,
    failures: u32,
}

impl Link {
    pub fn new(spec: PortSpec, (initial, max): (Duration, Duration)) -> Self {
        Self {
            spec,
            stream: None,
            initial,
            max: max.max(initial),
            delay: initial,
            next_attempt: Duration::ZERO,
            failures: 0,
        }
    }

    pub fn is_open(&self) -> bool {
        self.stream.is_some()
    }

    /// When the next open attempt is due (`None` while open).
    pub fn next_attempt(&self) -> Option<Duration> {
        (!self.is_open()).then_some(self.next_attempt)
    }

    /// Opens the port if it is closed and an attempt is due. Needs a tokio runtime context
    /// (the port is registered with its reactor).
    pub fn try_open(&mut self, now: Duration) -> Attempt {
        if self.is_open() || now < self.next_attempt {
            return Attempt::Nothing;
        }
        match open(&self.spec) {
            Ok(s) => {
                self.stream = Some(s);
                self.delay = self.initial;
                self.failures = 0;
                Attempt::Opened
            }
            Err(error) => {
                let retry_in = self.delay;
                self.next_attempt = now + retry_in;
                self.delay = (self.delay * 2).min(self.max);
                self.failures += 1;
                Attempt::Failed {
                    error,
                    retry_in,
                    first: self.failures == 1,
                }
            }
        }
    }

    /// Closes the port after a failure; the first reopen attempt comes after the initial
    /// delay (a replugged cable takes udev a moment to announce).
    pub fn close(&mut self, now: Duration) {
        self.stream = None;
        self.delay = self.initial;
        self.next_attempt = now + self.initial;
        self.failures = 0;
    }
}

/// Opens a port in raw mode, exclusively (serialport's default: TIOCEXCL + flock), 8N1.
pub fn open(spec: &PortSpec) -> std::io::Result<SerialStream> {
    let path = spec.path.to_str().ok_or_else(|| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{} is not a UTF-8 path", spec.path.display()),
        )
    })?;
    tokio_serial::new(path, spec.baud)
        .data_bits(tokio_serial::DataBits::Eight)
        .parity(tokio_serial::Parity::None)
        .stop_bits(tokio_serial::StopBits::One)
        .flow_control(tokio_serial::FlowControl::None)
        .open_native_async()
        .map_err(|e| {
            let kind = match e.kind() {
                tokio_serial::ErrorKind::NoDevice => std::io::ErrorKind::NotFound,
                tokio_serial::ErrorKind::Io(k) => k,
                _ => std::io::ErrorKind::Other,
            };
            std::io::Error::new(kind, e.description)
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_port_backs_off_doubling_to_the_maximum() {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_io()
            .build()
            .unwrap();
        let _guard = rt.enter();
        let spec = PortSpec {
            device: Device::Kobuki,
            path: "/nonexistent/apprentice-test-port".into(),
            baud: 115_200,
        };
        let mut l = Link::new(spec, (Duration::from_millis(250), Duration::from_secs(1)));
        let mut t = Duration::ZERO;
        let mut delays = Vec::new();
        for _ in 0..5 {
            match l.try_open(t) {
                Attempt::Failed {
                    retry_in, first, ..
                } => {
                    assert_eq!(first, delays.is_empty());
                    delays.push(retry_in.as_millis());
                    assert!(matches!(l.try_open(t), Attempt::Nothing), "not due yet");
                    t += retry_in;
                }
                other => panic!("{other:?}"),
            }
        }
        assert_eq!(delays, [250, 500, 1000, 1000, 1000]);
    }
}
