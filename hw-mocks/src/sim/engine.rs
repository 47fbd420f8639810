//! The world thread: ticks the world, talks to the host over both links, applies actions and
//! faults, publishes the truth.
//!
//! One fast-mode tick at time T (T advances 20 ms per tick):
//! 1. the world integrates the motion from T − 20 ms to T (commands received earlier, after
//!    their dead time);
//! 2. the clock shows T; a scenario runner waiting for T gets the world paused and acts;
//! 3. actions and faults are applied; the host's bytes are read (stamped T);
//! 4. the StarGazer sends its answers and, every 100 ms, a result; the world waits (bounded)
//!    until the host has read them;
//! 5. the Kobuki sends its feedback frame; the world waits (bounded) for the host's Base
//!    Control, reading both links meanwhile;
//! 6. when no feedback frame went out (stalled, unplugged, a host not answering) the tick is
//!    paced at `idle_pace` of real time, so the host still sees simulated time pass.
//!
//! Realtime mode runs the same tick every 20 ms of wall time and services the host's bytes in
//! between (stamped with the wall-clock time since the start).

use super::{Action, Lockstep, Shared, SimError, SimReport, TICK, lock};
use super::{KobukiReport, StarGazerReport};
use crate::clock::{SimClock, TimeMode};
use crate::fault::{DeviceId, Fault, Injector};
use crate::geometry::{Cell, Grid, Pose};
use crate::kobuki::{Base, KobukiConfig};
use crate::link::{CaptureSink, Link};
use crate::pty::LINK_BAUD;
use crate::rng::{Rng, streams};
use crate::stargazer::{Observation, Optics, Sensor, StarGazerConfig};
use crate::truth::{EventKind, SimEvent, TrackPoint, Truth};
use crate::world::World;
use apprentice_protocol::kobuki::{Command, CommandDecoder};
use apprentice_protocol::stargazer::Reply;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

pub(crate) struct EngineSetup {
    pub grid: Grid,
    pub start: Pose,
    pub seed: u64,
    pub clock: SimClock,
    pub lockstep: Lockstep,
    pub kobuki: KobukiConfig,
    pub stargazer: StarGazerConfig,
    pub kobuki_path: PathBuf,
    pub stargazer_path: PathBuf,
    pub capture_dir: Option<PathBuf>,
    pub obstacles: Vec<Cell>,
    pub actions: Receiver<Action>,
    pub shared: Arc<Shared>,
}

/// Closes the gate and stops the clock when the world thread ends, even by a panic, so no
/// waiter hangs.
struct CloseOnExit {
    shared: Arc<Shared>,
    clock: SimClock,
}

impl Drop for CloseOnExit {
    fn drop(&mut self) {
        self.shared.gate.close();
        self.clock.stop();
    }
}

pub(crate) struct Engine {
    clock: SimClock,
    mode: TimeMode,
    lockstep: Lockstep,
    world: World,
    optics: Optics,
    sensor: Sensor,
    latency: Duration,
    kobuki: Link,
    stargazer: Link,
    commands: CommandDecoder,
    inbox: Vec<u8>,
    replies: Vec<Reply>,
    now: Duration,
    ticks: u64,
    actions: Receiver<Action>,
    shared: Arc<Shared>,
    replug: [Option<(Duration, bool)>; 2],
    errors: Vec<String>,
    last_bumper: u8,
    contact_cell: Option<Cell>,
    last_sound: Option<Duration>,
    last_flush: Duration,
    base_control_seen: bool,
}

fn capture(
    dir: &Option<PathBuf>,
    name: &str,
    origin: u64,
) -> Result<Option<CaptureSink>, SimError> {
    let Some(dir) = dir else { return Ok(None) };
    let path = dir.join(name);
    CaptureSink::create(&path, origin)
        .map(Some)
        .map_err(|error| SimError::Io {
            what: format!("creating the capture {}", path.display()),
            error,
        })
}

impl Engine {
    pub(crate) fn new(s: EngineSetup) -> Result<Self, SimError> {
        // Captures in fast mode carry no wall-clock origin, so the same run gives the same bytes.
        let origin = match s.clock.mode() {
            TimeMode::Fast => 0,
            TimeMode::Realtime => std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(0)),
        };
        let mut identity = Rng::stream(s.seed, streams::KOBUKI_IDENTITY);
        let base = Base::new(
            &s.kobuki,
            Rng::stream(s.seed, streams::KOBUKI_SENSORS),
            &mut identity,
        );
        let mut world = World::new(s.grid, s.start, &s.kobuki, base);
        for &c in &s.obstacles {
            world.set_obstacle(c, true);
        }
        let mut kobuki = Link::new(
            DeviceId::Kobuki,
            s.kobuki_path,
            Injector::new(Rng::stream(s.seed, streams::KOBUKI_FAULTS), 0xAA),
            capture(&s.capture_dir, "kobuki.apcap", origin)?,
        );
        let mut stargazer = Link::new(
            DeviceId::StarGazer,
            s.stargazer_path,
            Injector::new(Rng::stream(s.seed, streams::STARGAZER_FAULTS), b'~'),
            capture(&s.capture_dir, "stargazer.apcap", origin)?,
        );
        for link in [&mut kobuki, &mut stargazer] {
            link.plug(Duration::ZERO).map_err(|error| SimError::Io {
                what: format!(
                    "creating the {} device at {}",
                    link.id(),
                    link.path().display()
                ),
                error,
            })?;
        }
        *lock(&s.shared.obstacles) = world.obstacles();
        let mut engine = Engine {
            mode: s.clock.mode(),
            clock: s.clock,
            lockstep: s.lockstep,
            optics: Optics::new(&s.stargazer, Rng::stream(s.seed, streams::STARGAZER_NOISE)),
            sensor: Sensor::new(
                &s.stargazer,
                Rng::stream(s.seed, streams::STARGAZER_COMMANDS),
            ),
            latency: s.stargazer.latency,
            world,
            kobuki,
            stargazer,
            commands: CommandDecoder::new(),
            inbox: Vec::with_capacity(1024),
            replies: Vec::with_capacity(8),
            now: Duration::ZERO,
            ticks: 0,
            actions: s.actions,
            shared: s.shared,
            replug: [None, None],
            errors: Vec::new(),
            last_bumper: 0,
            contact_cell: None,
            last_sound: None,
            last_flush: Duration::ZERO,
            base_control_seen: false,
        };
        for link in [DeviceId::Kobuki, DeviceId::StarGazer] {
            let tty = engine.link(link).slave_name().unwrap_or_default();
            engine.event(EventKind::Plugged { device: link, tty });
        }
        engine.publish();
        Ok(engine)
    }

    fn link(&mut self, id: DeviceId) -> &mut Link {
        match id {
            DeviceId::Kobuki => &mut self.kobuki,
            DeviceId::StarGazer => &mut self.stargazer,
        }
    }

    fn event(&mut self, kind: EventKind) {
        lock(&self.shared.events).push(SimEvent { t: self.now, kind });
    }

    pub(crate) fn run(mut self) -> SimReport {
        let _close = CloseOnExit {
            shared: self.shared.clone(),
            clock: self.clock.clone(),
        };
        let wall = Instant::now();
        while self.shared.paused.load(Ordering::Acquire) && !self.stopping() {
            // A paused start still answers the host's bytes (stamped t = 0).
            self.read_hosts(self.now);
            std::thread::sleep(Duration::from_millis(1));
        }
        let started = Instant::now();
        let mut k: u32 = 0;
        while !self.stopping() {
            match self.mode {
                TimeMode::Fast => self.tick(),
                TimeMode::Realtime => {
                    k = k.saturating_add(1);
                    self.serve_until(started + TICK * k);
                    self.tick();
                }
            }
        }
        self.finish(wall.elapsed())
    }

    fn stopping(&self) -> bool {
        self.shared.stop.load(Ordering::Acquire)
    }

    /// One tick; see the module documentation.
    fn tick(&mut self) {
        let from = self.now;
        let outcome = self.world.step(from, TICK);
        self.ticks += 1;
        self.now = from + TICK;
        let now = self.now;
        if self.mode == TimeMode::Fast {
            self.clock.set(now);
        }
        self.contact_cell = outcome.contact_cell;
        if outcome.bumper != self.last_bumper {
            if outcome.bumper != 0 && self.last_bumper == 0 {
                self.event(EventKind::Bumped {
                    bits: outcome.bumper,
                    cell: outcome.contact_cell,
                });
            } else if outcome.bumper == 0 {
                self.event(EventKind::Released);
            }
            self.last_bumper = outcome.bumper;
        }
        self.publish();
        if self.ticks.is_multiple_of(5) {
            lock(&self.shared.track).push(TrackPoint {
                t: now,
                pose: self.world.pose,
            });
        }
        self.shared.gate.check(now);
        if self.stopping() {
            // Stopped while held: end exactly at the held tick, before any of its I/O.
            return;
        }
        self.apply_actions();
        self.replugs_due();
        let fast = self.mode == TimeMode::Fast;
        self.read_hosts(now);

        // StarGazer: answers, and a result when one is due.
        let pose = self.world.pose_at(now.saturating_sub(self.latency));
        let optics = &mut self.optics;
        let mut outlier = false;
        self.sensor.tick(
            now,
            || {
                let o = optics.observe(pose);
                outlier = matches!(o, Observation::Seen { outlier: true, .. });
                o
            },
            &mut self.replies,
        );
        if outlier {
            self.sensor.count_outlier();
        }
        let mut sent_sentences = false;
        for reply in self.replies.drain(..) {
            // Invariant: the sensor only builds replies that format (checked IDs and numbers);
            // a failure would be a bug, and the sentence is skipped rather than sent broken.
            if let Ok(s) = reply.to_sentence() {
                let baud = self.sensor.baud();
                self.stargazer.send(now, s.as_bytes(), baud);
                sent_sentences = true;
            }
        }
        if fast && sent_sentences {
            self.stargazer.wait_read(self.lockstep.read_timeout);
        }

        // Kobuki: the feedback frame, then the host's answer.
        let mut waited = false;
        if self.kobuki.is_plugged() {
            let fb = self.world.base.feedback(now);
            match fb.to_frame() {
                Ok(frame) => {
                    let caught_up = self.kobuki.unread() == 0;
                    let intact = self.kobuki.send(now, frame.as_bytes(), LINK_BAUD);
                    if fast {
                        let expect = intact && caught_up && self.kobuki.answering;
                        if !self.await_reply(expect) {
                            // No answer: at least let the host read, so it is not overrun.
                            self.kobuki.wait_read(self.lockstep.read_timeout);
                        }
                        waited = true;
                    }
                }
                Err(e) => self.errors.push(format!("feedback frame at {now:?}: {e}")),
            }
        }
        if fast && !waited {
            self.serve_for(self.lockstep.idle_pace);
        }
        self.publish();
        if now >= self.last_flush + Duration::from_secs(1) {
            self.last_flush = now;
            self.kobuki.flush_capture();
            self.stargazer.flush_capture();
        }
    }

    /// Fast mode: waits for the host's Base Control after a frame: up to `reply_timeout` when
    /// an answer is expected, else for `idle_pace` (the frame was damaged or stalled, or the
    /// host is not answering). Returns whether it came.
    fn await_reply(&mut self, expect: bool) -> bool {
        let timeout = if expect {
            self.lockstep.reply_timeout
        } else {
            self.lockstep.idle_pace
        };
        let deadline = Instant::now() + timeout;
        self.base_control_seen = false;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            self.poll_hosts(left);
            self.read_hosts(self.now);
            if self.base_control_seen {
                self.kobuki.answered();
                return true;
            }
        }
        if expect {
            self.kobuki.reply_missed();
        }
        false
    }

    /// Services the host's bytes for `d` of real time (fast mode: stamped with the tick time).
    fn serve_for(&mut self, d: Duration) {
        let deadline = Instant::now() + d;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return;
            }
            self.poll_hosts(left);
            self.read_hosts(self.now);
        }
    }

    /// Realtime mode: services the host's bytes until `deadline`, stamped with the clock.
    fn serve_until(&mut self, deadline: Instant) {
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() || self.stopping() {
                return;
            }
            self.poll_hosts(left.min(Duration::from_millis(5)));
            let t = self.clock.now().max(self.now);
            self.read_hosts(t);
        }
    }

    /// Blocks until a host wrote to either device or `timeout` passed.
    fn poll_hosts(&self, timeout: Duration) {
        let mut fds = [
            libc::pollfd {
                fd: -1,
                events: libc::POLLIN,
                revents: 0,
            },
            libc::pollfd {
                fd: -1,
                events: libc::POLLIN,
                revents: 0,
            },
        ];
        if let Some(fd) = self.kobuki.master_fd() {
            fds[0].fd = fd;
        }
        if let Some(fd) = self.stargazer.master_fd() {
            fds[1].fd = fd;
        }
        let ts = libc::timespec {
            tv_sec: timeout.as_secs() as libc::time_t,
            tv_nsec: timeout.subsec_nanos() as libc::c_long,
        };
        // SAFETY: two valid pollfd entries (fd −1 is ignored by poll); ts is a valid timeout.
        unsafe { libc::ppoll(fds.as_mut_ptr(), 2, &ts, core::ptr::null()) };
    }

    /// Reads and handles whatever the host sent to either device.
    fn read_hosts(&mut self, at: Duration) {
        let mut inbox = std::mem::take(&mut self.inbox);
        let bytes = self.kobuki.receive(at, &mut inbox, LINK_BAUD);
        let mut rest: &[u8] = bytes;
        while let Some(cmd) = self.commands.poll(&mut rest) {
            if matches!(cmd, Command::BaseControl(_)) {
                self.base_control_seen = true;
            }
            self.world.base.handle(at, cmd);
        }
        if let Some((t, sound)) = self.world.base.last_sound
            && self.last_sound != Some(t)
        {
            self.last_sound = Some(t);
            self.event(EventKind::Sound(sound));
        }
        let baud = self.sensor.baud();
        let bytes = self.stargazer.receive(at, &mut inbox, baud);
        if !bytes.is_empty() {
            self.sensor.receive(at, bytes);
        }
        self.inbox = inbox;
    }

    fn apply_actions(&mut self) {
        while let Ok(action) = self.actions.try_recv() {
            let counted = action.changes_world();
            self.apply(action);
            if counted {
                self.shared.pending_actions.fetch_sub(1, Ordering::AcqRel);
            }
        }
    }

    fn apply(&mut self, action: Action) {
        let now = self.now;
        match action {
            Action::Press(b) => {
                self.world.base.press(b);
                self.event(EventKind::Button(b));
            }
            Action::Input(channel, on) => {
                self.world.base.set_input(channel, on);
                self.event(EventKind::Input { channel, on });
            }
            Action::Cliff(side, on) => {
                self.world.base.set_cliff(side, on);
                self.event(EventKind::Cliff { side, on });
            }
            Action::WheelDrop(side, on) => {
                self.world.base.set_wheel_drop(side, on);
                self.event(EventKind::WheelDrop { side, on });
            }
            Action::Obstacle(cell, on) => {
                if self.world.set_obstacle(cell, on) {
                    *lock(&self.shared.obstacles) = self.world.obstacles();
                    self.event(EventKind::Obstacle { cell, on });
                } else {
                    self.event(EventKind::Refused(format!(
                        "obstacle {cell} outside the grid"
                    )));
                }
            }
            Action::Place(pose) => {
                self.world.place(pose);
                self.event(EventKind::Placed(pose));
            }
            Action::Landmark(id, visible) => {
                if self.optics.landmark(id).is_some() {
                    self.optics.set_visible(id, visible);
                    self.event(EventKind::Landmark { id, visible });
                } else {
                    self.event(EventKind::Refused(format!(
                        "landmark {id} is not in the map"
                    )));
                }
            }
            Action::DeadZone(zone) => self.optics.add_dead_zone(zone),
            Action::Note(line, text) => self.event(EventKind::Step { line, text }),
            Action::Fault(device, fault) => {
                self.event(EventKind::Fault { device, fault });
                match fault {
                    Fault::Unplug { duration } => {
                        self.link(device).unplug(now);
                        self.event(EventKind::Unplugged { device });
                        let slot = &mut self.replug[device as usize];
                        *slot = duration.map(|d| (now + d, false));
                    }
                    Fault::Replug { power_cycle } => self.plug(device, power_cycle),
                    other => self.link(device).add_fault(now, other),
                }
            }
        }
    }

    fn replugs_due(&mut self) {
        for device in [DeviceId::Kobuki, DeviceId::StarGazer] {
            if let Some((at, power_cycle)) = self.replug[device as usize]
                && self.now >= at
            {
                self.replug[device as usize] = None;
                self.plug(device, power_cycle);
            }
        }
    }

    fn plug(&mut self, device: DeviceId, power_cycle: bool) {
        let now = self.now;
        self.replug[device as usize] = None;
        if self.link(device).is_plugged() {
            self.event(EventKind::Refused(format!(
                "{device} is already plugged in"
            )));
            return;
        }
        if power_cycle {
            match device {
                DeviceId::Kobuki => self.world.base.power_cycle(now),
                DeviceId::StarGazer => self.sensor.power_cycle(now),
            }
        }
        match device {
            DeviceId::Kobuki => self.commands.reset(),
            DeviceId::StarGazer => self.sensor.reconnected(),
        }
        match self.link(device).plug(now) {
            Ok(()) => {
                self.link(device).injector.stats_mut().replugs += 1;
                let tty = self.link(device).slave_name().unwrap_or_default();
                self.event(EventKind::Plugged { device, tty });
            }
            Err(e) => {
                let error = format!(
                    "plugging {device} back in at {}: {e}",
                    self.link(device).path().display()
                );
                self.errors.push(error.clone());
                self.event(EventKind::PlugFailed { device, error });
            }
        }
    }

    fn publish(&mut self) {
        let w = &self.world;
        let pose = w.pose;
        let base = &w.base;
        let truth = Truth {
            t: self.now,
            ticks: self.ticks,
            pose,
            cell: w.grid().cell_of(pose.x, pose.y),
            velocity: w.velocity(),
            wheels: base.drive.wheels(),
            bumper: base.bumper,
            contact_cell: self.contact_cell,
            encoders: base.encoders(),
            gyro_heading: base.gyro_heading(),
            battery_v: base.battery_v(self.now),
            travelled_m: base.travelled_m(),
            active_command: base.drive.active(),
            sounds: base.stats().sounds,
            last_sound: base.last_sound,
            gp_output: base.gp_output.0,
            landmark_in_view: self.optics.in_view(pose)[0].map(|l| l.id),
            stargazer_calculating: self.sensor.is_calculating(),
            kobuki_plugged: self.kobuki.is_plugged(),
            stargazer_plugged: self.stargazer.is_plugged(),
        };
        *lock(&self.shared.truth) = truth;
    }

    fn finish(mut self, wall_time: Duration) -> SimReport {
        // What a scenario did at the tick the world was held at takes effect there.
        self.apply_actions();
        let now = self.now;
        let mut captures = Vec::new();
        for device in [DeviceId::Kobuki, DeviceId::StarGazer] {
            let (path, err) = self.link(device).finish(now);
            captures.extend(path);
            self.errors.extend(err);
        }
        self.publish();
        SimReport {
            sim_time: now,
            ticks: self.ticks,
            wall_time,
            kobuki: KobukiReport {
                link: self.kobuki.stats(),
                faults: self.kobuki.fault_stats(),
                base: self.world.base.stats(),
                host: self.commands.stats(),
            },
            stargazer: StarGazerReport {
                link: self.stargazer.stats(),
                faults: self.stargazer.fault_stats(),
                sensor: self.sensor.stats(),
                params: self.sensor.params().clone(),
                host: self.sensor.host_stats(),
            },
            truth: *lock(&self.shared.truth),
            events: lock(&self.shared.events).clone(),
            track: lock(&self.shared.track).clone(),
            captures,
            errors: self.errors,
        }
    }
}
