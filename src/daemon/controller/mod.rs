//! The control thread's logic, without its I/O: decoded bytes and the time in, command frames,
//! StarGazer bytes and messages out. It owns every pure core (localiser, mode machine,
//! executor, teleop relay, input edges, codecs) and is the glue between them:
//!
//! - Kobuki feedback → odometry → localiser predict; bumper/cliff/wheel-drop levels → hazards;
//!   buttons and the mode switch → edges → machine events;
//! - StarGazer bytes → decoder → command session → localiser observe;
//! - control requests and teleop (from the ipc thread), learning/loading/planning results
//!   (from the workers) → machine events;
//! - machine actions → recorder, learner, planner, executor, relay, sounds, published events;
//! - per feedback frame, one Base Control command (with a pending sound) back to the base.
//!
//! Nothing here allocates, blocks, logs or touches a file after construction: messages go out
//! with `try_send` on bounded channels (a full channel is counted, never waited on), the status
//! snapshot is written with `try_lock`. [`crate::daemon::control_thread`] does the I/O.

mod actions;
mod status;

use std::sync::mpsc::{Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use crate::control::executor::{self, ExecEvent, Executor, PoseEstimate};
use crate::control::mode::{Device, Event, Hazard, Mode, ModeMachine};
use crate::control::teleop::{self, TeleopRelay};
use crate::control::{ButtonEdges, Cell, Grid, ModeSwitch, Velocity};
use crate::diag;
use crate::kobuki::{
    BaseControl, BasicSensor, Command as KobukiCommand, Feedback, FeedbackDecoder, FrameBuf,
    GyroHeading, Odometry as WheelOdometry, OdometryUpdate, SoundSequence,
};
use crate::localize::{LocalisationState, Localizer, Odometry};
use crate::stargazer::{self, ReplyDecoder, Session, SessionConfig};

use super::messages::{
    ControlEvent, LearnerMsg, ModelInfo, PlannerMsg, RecorderMsg, Sample, ToControl, ToIpc,
    WorkerReply,
};
use super::timing::Window;

/// Where the control thread leaves its status snapshot for the ipc thread.
pub type StatusSlot = Arc<Mutex<diag::Status>>;

/// Everything the controller is built from.
pub struct ControllerSetup {
    pub grid: Grid,
    pub executor: executor::Params,
    pub teleop: teleop::Params,
    pub mode_switch: Option<ModeSwitch>,
    /// B0/B1/B2 act on the modes.
    pub buttons_enabled: bool,
    /// `None` without a landmark map: nothing is ever localised.
    pub localizer: Option<Localizer>,
    /// The Kobuki stream counts as lost after this long without a valid frame.
    pub stream_timeout: Duration,
    /// One demonstration sample per this period while teaching.
    pub record_period: Duration,
    pub status_period: Duration,
    pub stargazer: SessionConfig,
}

/// The channels to the other threads.
pub struct Links {
    pub commands: Receiver<ToControl>,
    pub replies: Receiver<WorkerReply>,
    pub ipc: SyncSender<ToIpc>,
    pub recorder: SyncSender<RecorderMsg>,
    pub learner: SyncSender<LearnerMsg>,
    pub planner: SyncSender<PlannerMsg>,
    pub status: StatusSlot,
}

/// Messages that could not be sent because a channel was full (the other side fell behind).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Dropped {
    pub ipc: u64,
    pub samples: u64,
    pub planner: u64,
}

#[derive(Debug, Clone, Copy, Default)]
struct Port {
    connected: bool,
    opens: u64,
}

/// The learning run's state, for the status.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Learning {
    Idle,
    Running,
    Succeeded,
    Failed,
}

/// Path buffers for plan requests: one in flight, one spare.
const PLAN_BUFFERS: usize = 2;

/// The control thread's state. See the module documentation.
pub struct Controller {
    grid: Grid,
    machine: ModeMachine,
    executor: Executor,
    relay: TeleopRelay,
    buttons: ButtonEdges,
    buttons_enabled: bool,
    switch: Option<ModeSwitch>,
    localizer: Option<Localizer>,

    kobuki: Port,
    decoder: FeedbackDecoder,
    wheels: WheelOdometry,
    gyro: GyroHeading,
    /// Running sum of the wheel distance (m): the executor's odometer.
    odometer: f64,
    /// The odometry-only pose, shown when there is no localiser.
    last_basic: Option<BasicSensor>,
    last_frame: Option<Duration>,
    connected_at: Duration,
    stream_timeout: Duration,

    stargazer: Port,
    sg_decoder: ReplyDecoder,
    session: Session,

    pending_sound: Option<SoundSequence>,

    plan_buffers: [Option<Vec<Cell>>; PLAN_BUFFERS],
    next_plan_id: u32,
    /// The plan whose answer is awaited (older answers are stale).
    awaited_plan: Option<u32>,
    /// A plan is wanted but both buffers are out: ask when one comes back.
    plan_wanted: bool,
    replans: u32,

    recording: bool,
    record_started: Duration,
    next_record: Duration,
    record_period: Duration,

    model: Option<ModelInfo>,
    pending_learned: Option<ModelInfo>,
    pending_loaded: Option<ModelInfo>,
    learning: Learning,

    teleop_at: Option<Duration>,
    /// The current halt came from B2 (not `ctl halt`).
    halted_by_button: bool,
    /// The ipc request id of the command being stepped.
    current_request: Option<u32>,

    links: Links,
    status_period: Duration,
    next_status: Duration,
    status_seq: u64,
    started: Duration,
    period_timing: Window,
    loop_timing: Window,
    dropped: Dropped,
}

impl Controller {
    /// Allocates every buffer the control thread will use (plan paths sized for the grid).
    pub fn new(setup: ControllerSetup, links: Links, now: Duration) -> Self {
        let grid = setup.grid;
        let plan_buffers = std::array::from_fn(|_| Some(Vec::with_capacity(grid.len())));
        Self {
            grid,
            machine: ModeMachine::new(grid.nx(), grid.ny(), now),
            executor: Executor::new(setup.executor, grid),
            relay: TeleopRelay::new(setup.teleop),
            buttons: ButtonEdges::new(),
            buttons_enabled: setup.buttons_enabled,
            switch: setup.mode_switch,
            localizer: setup.localizer,
            kobuki: Port::default(),
            decoder: FeedbackDecoder::new(),
            wheels: WheelOdometry::new(),
            gyro: GyroHeading::new(),
            odometer: 0.0,
            last_basic: None,
            last_frame: None,
            connected_at: now,
            stream_timeout: setup.stream_timeout,
            stargazer: Port::default(),
            sg_decoder: ReplyDecoder::new(),
            session: Session::new(setup.stargazer),
            pending_sound: None,
            plan_buffers,
            next_plan_id: 0,
            awaited_plan: None,
            plan_wanted: false,
            replans: 0,
            recording: false,
            record_started: now,
            next_record: now,
            record_period: setup.record_period,
            model: None,
            pending_learned: None,
            pending_loaded: None,
            learning: Learning::Idle,
            teleop_at: None,
            halted_by_button: false,
            current_request: None,
            links,
            status_period: setup.status_period,
            next_status: now,
            status_seq: 0,
            started: now,
            period_timing: Window::new(Duration::from_secs(10)),
            loop_timing: Window::new(Duration::from_secs(10)),
            dropped: Dropped::default(),
        }
    }

    pub fn mode(&self) -> Mode {
        self.machine.mode()
    }

    pub fn machine(&self) -> &ModeMachine {
        &self.machine
    }

    pub fn dropped(&self) -> Dropped {
        self.dropped
    }

    /// Whether the Kobuki stream is alive (a frame within the timeout).
    pub fn kobuki_streaming(&self) -> bool {
        self.kobuki.connected && !self.machine.hazards().contains(Hazard::KobukiStreamLost)
    }

    // ---- Kobuki ------------------------------------------------------------------------

    /// The Kobuki port was (re)opened: decoders and baselines start over (a power-cycled base
    /// restarts its encoders and gyro), the serial-loss hazard ends.
    pub fn kobuki_opened(&mut self, now: Duration) {
        self.kobuki.connected = true;
        self.kobuki.opens += 1;
        self.connected_at = now;
        self.last_frame = None;
        self.decoder.reset();
        self.wheels.rebaseline();
        self.gyro.rebaseline();
        self.buttons.rebaseline();
        if let Some(s) = &mut self.switch {
            s.rebaseline();
        }
        self.emit(ControlEvent::SerialOpened(Device::Kobuki));
        self.set_hazard(Hazard::SerialLost(Device::Kobuki), false, now);
    }

    /// The Kobuki port failed (unplugged: EIO/EOF, or a write error).
    pub fn kobuki_lost(&mut self, kind: std::io::ErrorKind, now: Duration) {
        if !self.kobuki.connected {
            return;
        }
        self.kobuki.connected = false;
        self.emit(ControlEvent::SerialLost(Device::Kobuki, kind));
        self.set_hazard(Hazard::SerialLost(Device::Kobuki), true, now);
        // No frame can come now; say so at once rather than after the timeout.
        self.set_hazard(Hazard::KobukiStreamLost, true, now);
    }

    /// Decodes bytes from the Kobuki up to the next valid feedback frame, runs one control
    /// period for it and returns the command frame to write. Call until `None`.
    pub fn poll_kobuki(&mut self, input: &mut &[u8], now: Duration) -> Option<FrameBuf> {
        let fb = self.decoder.poll(input)?;
        Some(self.period(&fb, now))
    }

    /// One control period: this feedback frame → one command frame.
    fn period(&mut self, fb: &Feedback, now: Duration) -> FrameBuf {
        self.last_frame = Some(now);
        self.set_hazard(Hazard::KobukiStreamLost, false, now);
        let heading = fb.inertial.map(|i| self.gyro.update(i.angle));
        if let Some(b) = fb.basic {
            if let OdometryUpdate::Step {
                distance, dtheta, ..
            } = self.wheels.update(b.left_encoder, b.right_encoder, heading)
            {
                self.odometer += distance;
                if let Some(l) = &mut self.localizer {
                    // A refused (corrupt) increment is counted by the localiser.
                    let _ = l.predict(now, Odometry::new(distance, dtheta));
                }
            }
            self.set_hazard(Hazard::Bumper, b.bumper.any(), now);
            self.set_hazard(Hazard::Cliff, b.cliff.any(), now);
            self.set_hazard(Hazard::WheelDrop, b.wheel_drop.any(), now);
            let presses = self.buttons.update(b.buttons.0);
            if self.buttons_enabled {
                for button in presses {
                    self.step(Event::Button(button), now);
                }
            }
            self.last_basic = Some(b);
        }
        if let (Some(switch), Some(gp)) = (&mut self.switch, fb.gp_input)
            && let Some(on) = switch.update(gp.digital, now)
        {
            self.step(Event::ModeSwitch { on }, now);
        }
        self.service(now);
        let cmd = self.command(now);
        self.record(now);
        self.publish_status(now);
        self.command_frame(cmd)
    }

    /// The velocity for this period: the executor while driving (and while it ramps down
    /// after a controlled stop), else the teleop relay in the modes that allow it (and while
    /// it ramps down), else still.
    fn command(&mut self, now: Duration) -> Velocity {
        if self.machine.mode() == Mode::Driving {
            let pose = self.pose(now);
            let out = self.executor.step(&pose, now);
            match out.event {
                Some(ExecEvent::GoalReached) => self.step(Event::GoalReached, now),
                Some(ExecEvent::BumpBlocked { cell }) => {
                    self.step(Event::BumpBlocked { cell }, now)
                }
                None => {}
            }
            return out.cmd;
        }
        if self.executor.last_command() != Velocity::ZERO {
            let pose = self.pose(now);
            return self.executor.step(&pose, now).cmd;
        }
        let out = self.relay.step(now).cmd;
        if self.machine.mode().allows_teleop() || out != Velocity::ZERO {
            out
        } else {
            Velocity::ZERO
        }
    }

    fn command_frame(&mut self, cmd: Velocity) -> FrameBuf {
        let base = KobukiCommand::BaseControl(BaseControl::from_twist(cmd.v, cmd.omega));
        match self.pending_sound.take() {
            Some(seq) => KobukiCommand::frame_of(&[base, KobukiCommand::SoundSequence(seq)])
                .unwrap_or_else(|_| base.to_frame()),
            None => base.to_frame(),
        }
    }

    /// Base Control 0/0: the last frame before the daemon exits.
    pub fn stop_frame(&self) -> FrameBuf {
        KobukiCommand::BaseControl(BaseControl::STOP).to_frame()
    }

    // ---- StarGazer ---------------------------------------------------------------------

    /// The StarGazer port was (re)opened: the command session starts over (CalcStop, then
    /// CalcStart; results count once it runs).
    pub fn stargazer_opened(&mut self, now: Duration) {
        self.stargazer.connected = true;
        self.stargazer.opens += 1;
        self.sg_decoder.reset();
        self.session.reset();
        // Two commands always fit the empty queue.
        let _ = self.session.start(&[]);
        self.emit(ControlEvent::SerialOpened(Device::StarGazer));
        self.set_hazard(Hazard::SerialLost(Device::StarGazer), false, now);
    }

    pub fn stargazer_lost(&mut self, kind: std::io::ErrorKind, now: Duration) {
        if !self.stargazer.connected {
            return;
        }
        self.stargazer.connected = false;
        self.session.reset();
        self.emit(ControlEvent::SerialLost(Device::StarGazer, kind));
        self.set_hazard(Hazard::SerialLost(Device::StarGazer), true, now);
    }

    /// Bytes from the StarGazer: replies to the session, results to the localiser.
    pub fn stargazer_bytes(&mut self, mut bytes: &[u8], now: Duration) {
        while let Some(reply) = self.sg_decoder.poll(&mut bytes) {
            if let Some(ev) = self.session.handle_reply(&reply, now) {
                self.session_event(ev, now);
            }
        }
    }

    /// The next byte for the StarGazer when one is due (the session paces them 40 ms apart).
    /// Called after every Kobuki period, and on timer wake-ups while the base is silent.
    pub fn stargazer_transmit(&mut self, now: Duration) -> Option<u8> {
        if !self.stargazer.connected {
            return None;
        }
        if let Some(ev) = self.session.handle_timeout(now) {
            self.session_event(ev, now);
        }
        self.session.poll_transmit(now)
    }

    fn session_event(&mut self, ev: stargazer::Event, now: Duration) {
        match ev {
            stargazer::Event::Running => self.emit(ControlEvent::StarGazerRunning),
            stargazer::Event::Result(reply) => {
                if let (Some(l), Some(obs)) =
                    (&mut self.localizer, super::convert::observation(&reply))
                {
                    // Every outcome is counted by the localiser.
                    let _ = l.observe(now, &obs);
                }
            }
            stargazer::Event::Failed { .. } => {
                self.emit(ControlEvent::StarGazerNoAck);
                self.session.reset();
                let _ = self.session.start(&[]);
            }
            _ => {}
        }
    }

    // ---- time ----------------------------------------------------------------------------

    /// A wake-up without a Kobuki frame: commands and results are still taken, timeouts
    /// judged, the status kept fresh.
    pub fn on_timer(&mut self, now: Duration) {
        self.service(now);
        self.publish_status(now);
    }

    /// The next moment something is due (session bytes and timeouts, the stream timeout, the
    /// status); the shell wakes up then at the latest.
    pub fn next_deadline(&self, now: Duration) -> Duration {
        let mut t = self.next_status.max(now);
        // While the base streams, StarGazer bytes and timeouts are handled after its frames
        // (every 20 ms, well within the session's 40 ms pacing): a session deadline here would
        // only make the loop spin until the next frame.
        if let Some(d) = self.session.next_deadline()
            && self.stargazer.connected
            && !self.kobuki_streaming()
        {
            t = t.min(d.max(now));
        }
        if self.kobuki.connected && !self.machine.hazards().contains(Hazard::KobukiStreamLost) {
            let since = self.last_frame.unwrap_or(self.connected_at);
            t = t.min(since + self.stream_timeout);
        }
        t
    }

    /// Takes what the other threads sent and judges the timeouts.
    fn service(&mut self, now: Duration) {
        while let Ok(m) = self.links.commands.try_recv() {
            match m {
                ToControl::Command { id, command } => {
                    self.current_request = Some(id);
                    self.step(Event::Command(command), now);
                    self.current_request = None;
                }
                ToControl::Teleop { v, omega } => {
                    self.teleop_at = Some(now);
                    if self.machine.mode().allows_teleop() {
                        // Non-finite values were refused by the ipc thread already.
                        let _ = self.relay.command(v, omega, now);
                    }
                }
            }
        }
        while let Ok(r) = self.links.replies.try_recv() {
            self.on_worker(r, now);
        }
        if self.kobuki.connected {
            let since = self.last_frame.unwrap_or(self.connected_at);
            if now.saturating_sub(since) > self.stream_timeout {
                self.set_hazard(Hazard::KobukiStreamLost, true, now);
            }
        }
        let lost = self
            .localizer
            .as_ref()
            .is_none_or(|l| l.state_at(now) != LocalisationState::Localised);
        self.set_hazard(Hazard::LocalisationLost, lost, now);
    }

    /// Reports a hazard level to the machine when it changed.
    fn set_hazard(&mut self, h: Hazard, active: bool, now: Duration) {
        if self.machine.hazards().contains(h) != active {
            self.step(Event::Hazard { hazard: h, active }, now);
        }
    }

    /// The pose estimate the executor and the recorder use.
    fn pose(&self, now: Duration) -> PoseEstimate {
        match &self.localizer {
            Some(l) => {
                let e = l.estimate(now);
                PoseEstimate {
                    x: e.pose.x,
                    y: e.pose.y,
                    theta: e.pose.theta,
                    quality: e.quality,
                    odometer: self.odometer,
                }
            }
            None => {
                let p = self.wheels.pose();
                PoseEstimate {
                    x: p.x,
                    y: p.y,
                    theta: p.theta,
                    quality: 0.0,
                    odometer: self.odometer,
                }
            }
        }
    }

    fn record(&mut self, now: Duration) {
        if !self.recording || now < self.next_record {
            return;
        }
        self.next_record += self.record_period;
        if self.next_record <= now {
            // Frames were late (a stall): carry on from now rather than catching up.
            self.next_record = now + self.record_period;
        }
        let p = self.pose(now);
        let sample = Sample {
            t: now.saturating_sub(self.record_started).as_secs_f64(),
            x: p.x,
            y: p.y,
            theta: p.theta,
            quality: p.quality,
        };
        if self
            .links
            .recorder
            .try_send(RecorderMsg::Sample(sample))
            .is_err()
        {
            self.dropped.samples += 1;
        }
    }

    /// Sends anything to the ipc thread; a full channel drops it (counted).
    pub fn report(&mut self, m: ToIpc) {
        if self.links.ipc.try_send(m).is_err() {
            self.dropped.ipc += 1;
        }
    }

    /// Sends an event to the ipc thread; a full channel drops it (counted).
    fn emit(&mut self, e: ControlEvent) {
        if let Err(TrySendError::Full(_)) = self.links.ipc.try_send(ToIpc::Event(e)) {
            self.dropped.ipc += 1;
        }
    }

    /// Records the shell's timing of one period: the time since the previous frame and the
    /// time from the frame's arrival to its command being written (real time, microseconds).
    pub fn record_timing(&mut self, period: Option<Duration>, loop_time: Duration, now: Duration) {
        if let Some(p) = period {
            self.period_timing.record(p, now);
        }
        self.loop_timing.record(loop_time, now);
    }
}
