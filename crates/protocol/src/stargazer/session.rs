//! The StarGazer command session as a pure state machine with injected time.
//!
//! The vendor guides' rules, each enforced here:
//! - `CalcStop` first, repeated until acknowledged (the sensor misses commands while it streams);
//! - 30–50 ms between command *bytes* ([`SessionConfig::byte_interval`]);
//! - one command outstanding; each waits for its `~!…`` echo, with retransmits after
//!   [`SessionConfig::ack_timeout`];
//! - a read (`~@P``) is answered by `~!P`` and then `~$P|V``;
//! - after `SetEnd` (and `HeightCalc`) the sensor writes its flash for 2–3 s and then sends
//!   `~!ParameterUpdate``; nothing is sent meanwhile, and it is never retransmitted (that would
//!   write the flash again);
//! - results are ignored until `CalcStart` is acknowledged.
//!
//! The session does no I/O and reads no clock: the caller feeds it decoded replies and the time,
//! asks it for the next byte to write, and wakes it at [`Session::next_deadline`]:
//! ```
//! use apprentice_protocol::stargazer::{Event, Reply, Request, Session, SessionConfig};
//! use std::time::Duration;
//! let mut s = Session::new(SessionConfig::default());
//! s.start(&[Request::write("MarkHeight", "2400").unwrap()]).unwrap();
//! let now = Duration::from_millis(0);
//! s.handle_timeout(now); // retries and failures
//! if let Some(byte) = s.poll_transmit(now) {
//!     // write `byte` to the port, then come back at s.next_deadline()
//! #   assert_eq!(byte, b'~');
//! }
//! ```

use super::SentenceBuf;
use super::reply::Reply;
use super::request::Request;
use super::text::{Name, Value};
use crate::EncodeError;
use core::time::Duration;

/// Timing and retry policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SessionConfig {
    /// Gap between two bytes sent to the sensor (guides: at least 30–50 ms).
    pub byte_interval: Duration,
    /// How long to wait for an acknowledgement (or a read's value) after the last byte.
    pub ack_timeout: Duration,
    /// Transmissions of a command before it fails (`CalcStop` excepted).
    pub max_attempts: u32,
    /// Transmissions of `CalcStop` before it fails; 0 = repeat until acknowledged.
    pub calc_stop_attempts: u32,
    /// How long to wait for `~!ParameterUpdate`` after `SetEnd` is acknowledged.
    pub parameter_update_timeout: Duration,
    /// How long to wait for `~!ParameterUpdate`` after `HeightCalc` is acknowledged.
    pub height_calc_timeout: Duration,
}

impl Default for SessionConfig {
    fn default() -> Self {
        SessionConfig {
            byte_interval: Duration::from_millis(40),
            ack_timeout: Duration::from_millis(1000),
            max_attempts: 3,
            calc_stop_attempts: 0,
            parameter_update_timeout: Duration::from_secs(15),
            height_calc_timeout: Duration::from_secs(60),
        }
    }
}

/// Why a command failed. A failure clears the rest of the queue: the caller decides what next.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FailReason {
    /// No acknowledgement after this many transmissions.
    NoAck {
        /// Transmissions made.
        attempts: u32,
    },
    /// A read was acknowledged but its value never came, after this many transmissions.
    NoValue {
        /// Transmissions made.
        attempts: u32,
    },
    /// No `~!ParameterUpdate`` within the timeout.
    NoParameterUpdate {
        /// How long the session waited.
        waited: Duration,
    },
}

/// What the session reports to its caller.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Event {
    /// A command was acknowledged; `echoed` is the value the sensor echoed.
    Acknowledged {
        /// The command.
        request: Request,
        /// The echoed value.
        echoed: Option<Value>,
    },
    /// A read's value.
    Value {
        /// Parameter name.
        name: Name,
        /// Its value.
        value: Value,
    },
    /// `CalcStart` was acknowledged: results are delivered from now on.
    Running,
    /// `~!ParameterUpdate``: a flash write finished.
    ParameterUpdated,
    /// A result, DeadZone or message while running: pass it on to localisation.
    Result(Reply),
    /// An acknowledgement timed out; the command is being sent again (transmission `attempt`).
    Retrying {
        /// The command.
        request: Request,
        /// The transmission about to start (2 for the first retry).
        attempt: u32,
    },
    /// A command failed; the queue was cleared.
    Failed {
        /// The command.
        request: Request,
        /// Why.
        reason: FailReason,
    },
}

/// Where the session is, for diagnostics.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SessionState {
    /// Nothing outstanding.
    Idle,
    /// Pacing out the bytes of a command.
    Sending,
    /// Waiting for an acknowledgement.
    AwaitingAck,
    /// Waiting for a read's value.
    AwaitingValue,
    /// Waiting for `~!ParameterUpdate``.
    AwaitingParameterUpdate,
}

/// Session counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SessionStats {
    /// Results, DeadZones and messages dropped because measurement was not (yet) started.
    pub ignored_results: u64,
    /// Acks and values that matched no outstanding command.
    pub unexpected_replies: u64,
    /// Retransmissions.
    pub retries: u64,
    /// Commands that failed.
    pub failures: u64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    Idle,
    Sending,
    AwaitAck { deadline: Duration },
    AwaitValue { deadline: Duration },
    AwaitParameterUpdate { since: Duration, deadline: Duration },
}

#[derive(Clone, Copy, Debug)]
struct Outstanding {
    request: Request,
    sentence: SentenceBuf,
    sent: usize,
    attempt: u32,
}

const QUEUE: usize = 16;

/// The command session; see the module documentation.
#[derive(Clone, Debug)]
pub struct Session {
    config: SessionConfig,
    queue: [Option<Request>; QUEUE],
    head: usize,
    queued: usize,
    current: Option<Outstanding>,
    phase: Phase,
    running: bool,
    last_byte_at: Option<Duration>,
    stats: SessionStats,
}

/// Why a command could not be queued.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QueueError {
    /// The queue holds 16 commands.
    Full,
    /// The command does not format as a sentence the sensor accepts (too long).
    Unencodable(EncodeError),
}

impl core::fmt::Display for QueueError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            QueueError::Full => write!(f, "StarGazer command queue full ({QUEUE} commands)"),
            QueueError::Unencodable(e) => write!(f, "StarGazer command cannot be sent: {e}"),
        }
    }
}

impl std::error::Error for QueueError {}

impl Session {
    /// An idle session: nothing queued, results ignored.
    pub fn new(config: SessionConfig) -> Self {
        Session {
            config,
            queue: [None; QUEUE],
            head: 0,
            queued: 0,
            current: None,
            phase: Phase::Idle,
            running: false,
            last_byte_at: None,
            stats: SessionStats::default(),
        }
    }

    /// Queues the start-up sequence: `CalcStop`, the `setup` commands in order, `SetEnd` when
    /// `setup` writes a parameter, then `CalcStart`.
    pub fn start(&mut self, setup: &[Request]) -> Result<(), QueueError> {
        let set_end = setup.iter().any(Request::needs_set_end);
        let needed = 2 + setup.len() + usize::from(set_end);
        if self.queued + needed > QUEUE {
            return Err(QueueError::Full);
        }
        for r in setup {
            r.to_sentence().map_err(QueueError::Unencodable)?;
        }
        self.queue(Request::CALC_STOP)?;
        for r in setup {
            self.queue(*r)?;
        }
        if set_end {
            self.queue(Request::SET_END)?;
        }
        self.queue(Request::CALC_START)
    }

    /// Queues one command as it is (no implicit `CalcStop` or `SetEnd`).
    pub fn queue(&mut self, request: Request) -> Result<(), QueueError> {
        if self.queued == QUEUE {
            return Err(QueueError::Full);
        }
        request.to_sentence().map_err(QueueError::Unencodable)?;
        self.queue[(self.head + self.queued) % QUEUE] = Some(request);
        self.queued += 1;
        Ok(())
    }

    /// Forgets everything outstanding and stops trusting results; call after the port was
    /// reopened. Counters are kept.
    pub fn reset(&mut self) {
        self.queue = [None; QUEUE];
        self.head = 0;
        self.queued = 0;
        self.current = None;
        self.phase = Phase::Idle;
        self.running = false;
        self.last_byte_at = None;
    }

    /// Whether `CalcStart` was acknowledged (results are delivered).
    pub fn is_running(&self) -> bool {
        self.running
    }

    /// Commands waiting behind the outstanding one.
    pub fn queued(&self) -> usize {
        self.queued
    }

    /// The command being sent or awaited.
    pub fn outstanding(&self) -> Option<Request> {
        self.current.map(|c| c.request)
    }

    /// Where the session is.
    pub fn state(&self) -> SessionState {
        match self.phase {
            Phase::Idle => SessionState::Idle,
            Phase::Sending => SessionState::Sending,
            Phase::AwaitAck { .. } => SessionState::AwaitingAck,
            Phase::AwaitValue { .. } => SessionState::AwaitingValue,
            Phase::AwaitParameterUpdate { .. } => SessionState::AwaitingParameterUpdate,
        }
    }

    /// Counters since creation.
    pub fn stats(&self) -> SessionStats {
        self.stats
    }

    fn next_byte_time(&self) -> Duration {
        self.last_byte_at
            .map_or(Duration::ZERO, |t| t + self.config.byte_interval)
    }

    /// When the session next needs [`Session::poll_transmit`] or [`Session::handle_timeout`];
    /// `None` when it waits for nothing.
    pub fn next_deadline(&self) -> Option<Duration> {
        match self.phase {
            Phase::Idle if self.queued > 0 => Some(self.next_byte_time()),
            Phase::Idle => None,
            Phase::Sending => Some(self.next_byte_time()),
            Phase::AwaitAck { deadline }
            | Phase::AwaitValue { deadline }
            | Phase::AwaitParameterUpdate { deadline, .. } => Some(deadline),
        }
    }

    fn pop(&mut self) -> Option<Request> {
        if self.queued == 0 {
            return None;
        }
        let r = self.queue[self.head].take();
        self.head = (self.head + 1) % QUEUE;
        self.queued -= 1;
        r
    }

    /// The next byte to write when one is due at `now` (at most one per call, paced by
    /// [`SessionConfig::byte_interval`]).
    pub fn poll_transmit(&mut self, now: Duration) -> Option<u8> {
        if self.phase == Phase::Idle {
            let request = self.pop()?;
            // Invariant: queue() only accepts requests that format.
            let sentence = request.to_sentence().ok()?;
            if request == Request::CALC_STOP || request == Request::HEIGHT_CALC {
                // From here on the sensor is being stopped: its results no longer count.
                self.running = false;
            }
            self.current = Some(Outstanding {
                request,
                sentence,
                sent: 0,
                attempt: 1,
            });
            self.phase = Phase::Sending;
        }
        if self.phase != Phase::Sending || now < self.next_byte_time() {
            return None;
        }
        let cur = self.current.as_mut()?;
        let byte = *cur.sentence.as_bytes().get(cur.sent)?;
        cur.sent += 1;
        self.last_byte_at = Some(now);
        if cur.sent == cur.sentence.as_bytes().len() {
            self.phase = Phase::AwaitAck {
                deadline: now + self.config.ack_timeout,
            };
        }
        Some(byte)
    }

    fn fail(&mut self, request: Request, reason: FailReason) -> Event {
        self.stats.failures += 1;
        let keep_stats = self.stats;
        let running = self.running;
        self.reset();
        self.stats = keep_stats;
        // A failed read or write does not stop a running sensor.
        self.running = running;
        Event::Failed { request, reason }
    }

    /// Retries or fails the outstanding command when its deadline passed at `now`.
    pub fn handle_timeout(&mut self, now: Duration) -> Option<Event> {
        let cur = self.current?;
        match self.phase {
            Phase::AwaitAck { deadline } | Phase::AwaitValue { deadline } if now >= deadline => {
                let limit = if cur.request == Request::CALC_STOP {
                    self.config.calc_stop_attempts
                } else {
                    self.config.max_attempts.max(1)
                };
                if limit != 0 && cur.attempt >= limit {
                    let reason = if matches!(self.phase, Phase::AwaitValue { .. }) {
                        FailReason::NoValue {
                            attempts: cur.attempt,
                        }
                    } else {
                        FailReason::NoAck {
                            attempts: cur.attempt,
                        }
                    };
                    return Some(self.fail(cur.request, reason));
                }
                self.stats.retries += 1;
                let attempt = cur.attempt + 1;
                self.current = Some(Outstanding {
                    sent: 0,
                    attempt,
                    ..cur
                });
                self.phase = Phase::Sending;
                Some(Event::Retrying {
                    request: cur.request,
                    attempt,
                })
            }
            Phase::AwaitParameterUpdate { since, deadline } if now >= deadline => Some(self.fail(
                cur.request,
                FailReason::NoParameterUpdate {
                    waited: now - since,
                },
            )),
            _ => None,
        }
    }

    fn finish_current(&mut self) {
        self.current = None;
        self.phase = Phase::Idle;
    }

    /// Takes one decoded reply at `now`.
    pub fn handle_reply(&mut self, reply: &Reply, now: Duration) -> Option<Event> {
        match reply {
            Reply::Pose(_) | Reply::DeadZone(_) | Reply::Message { .. } => {
                if self.running {
                    return Some(Event::Result(*reply));
                }
                self.stats.ignored_results += 1;
                None
            }
            Reply::Ack { .. } if reply.is_parameter_update() => {
                if matches!(self.phase, Phase::AwaitParameterUpdate { .. }) {
                    self.finish_current();
                }
                // Also reported unprompted: map building ends with one.
                Some(Event::ParameterUpdated)
            }
            Reply::Ack { value, .. } => {
                let cur = self.current.filter(|c| c.request.is_acked_by(reply));
                let awaiting = match self.phase {
                    Phase::AwaitAck { .. } => true,
                    // A late echo of an earlier transmission while the retry is going out.
                    Phase::Sending => cur.is_some_and(|c| c.attempt > 1),
                    _ => false,
                };
                let Some(cur) = cur.filter(|_| awaiting) else {
                    self.stats.unexpected_replies += 1;
                    return None;
                };
                let request = cur.request;
                if let Request::Read { .. } = request {
                    self.phase = Phase::AwaitValue {
                        deadline: now + self.config.ack_timeout,
                    };
                    return None;
                }
                if request.awaits_parameter_update() {
                    let wait = if request == Request::HEIGHT_CALC {
                        self.config.height_calc_timeout
                    } else {
                        self.config.parameter_update_timeout
                    };
                    self.phase = Phase::AwaitParameterUpdate {
                        since: now,
                        deadline: now + wait,
                    };
                    return Some(Event::Acknowledged {
                        request,
                        echoed: *value,
                    });
                }
                self.finish_current();
                if request == Request::CALC_START {
                    self.running = true;
                    return Some(Event::Running);
                }
                Some(Event::Acknowledged {
                    request,
                    echoed: *value,
                })
            }
            Reply::Value { name, value } => {
                let matches_read = self
                    .current
                    .is_some_and(|c| matches!(c.request, Request::Read { name: n } if n == *name));
                // The value also settles a read whose `~!` echo was lost.
                if matches_read
                    && matches!(
                        self.phase,
                        Phase::AwaitValue { .. } | Phase::AwaitAck { .. }
                    )
                {
                    self.finish_current();
                    return Some(Event::Value {
                        name: *name,
                        value: *value,
                    });
                }
                self.stats.unexpected_replies += 1;
                None
            }
        }
    }
}
