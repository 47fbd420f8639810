//! Every event in every mode: the mode machine's specification as a table.
//!
//! Each row: a starting situation, an event, the mode after it and the exact actions, in order.
//! `every_event_in_every_mode_has_a_row` makes sure no (mode, event) pair is left out.

use std::collections::BTreeSet;
use std::time::Duration;

use apprentice::control::Cell;
use apprentice::control::inputs::Button::{self, B0, B1, B2};
use apprentice::control::mode::{
    Action, Command, Device, Event, HaltReason, Hazard, LearnFailure, Mode, ModeMachine,
    ModelLoadFailure, ModelSource, Notice, PlanFailure, Reject, Reply, Sound, Source, Stop,
};

const NX: u16 = 10;
const NY: u16 = 8;
/// A cell that every situation starts with blocked.
const P: Cell = Cell::new(7, 7);
/// A free cell.
const N: Cell = Cell::new(2, 3);
/// A cell outside the 10×8 grid.
const O: Cell = Cell::new(10, 0);

fn t(ms: u64) -> Duration {
    Duration::from_millis(ms)
}

// ---------------------------------------------------------------- situations

const LINKS: [Hazard; 4] = [
    Hazard::KobukiStreamLost,
    Hazard::SerialLost(Device::Kobuki),
    Hazard::SerialLost(Device::StarGazer),
    Hazard::LocalisationLost,
];

fn ev(m: &mut ModeMachine, e: Event) {
    m.step(e, t(1));
}

fn idle() -> ModeMachine {
    let mut m = ModeMachine::new(NX, NY, t(0));
    for h in LINKS {
        ev(
            &mut m,
            Event::Hazard {
                hazard: h,
                active: false,
            },
        );
    }
    ev(&mut m, Event::Command(Command::Block(P)));
    assert_eq!(m.mode(), Mode::Idle);
    m
}

fn ready() -> ModeMachine {
    let mut m = idle();
    ev(&mut m, Event::ModelLoaded(Ok(())));
    assert_eq!(m.mode(), Mode::Ready);
    m
}

fn teaching() -> ModeMachine {
    let mut m = idle();
    ev(&mut m, Event::Command(Command::Teach));
    assert_eq!(m.mode(), Mode::Teaching);
    m
}

fn learning() -> ModeMachine {
    let mut m = teaching();
    ev(&mut m, Event::Command(Command::Stop));
    assert_eq!(m.mode(), Mode::Learning);
    m
}

fn driving() -> ModeMachine {
    let mut m = ready();
    ev(&mut m, Event::Command(Command::Auto));
    assert_eq!(m.mode(), Mode::Driving);
    m
}

/// Halted by `ctl halt` from Ready: has a model, not acknowledged by B2.
fn halted() -> ModeMachine {
    let mut m = ready();
    ev(&mut m, Event::Command(Command::Halt));
    assert_eq!(m.mode(), H_OP);
    m
}

// Situations beyond the six base modes.

/// A fresh machine: nothing reported healthy yet.
fn idle_unknown_links() -> ModeMachine {
    ModeMachine::new(NX, NY, t(0))
}

fn idle_lost_localisation() -> ModeMachine {
    let mut m = idle();
    ev(
        &mut m,
        Event::Hazard {
            hazard: Hazard::LocalisationLost,
            active: true,
        },
    );
    m
}

fn ready_loading() -> ModeMachine {
    let mut m = ready();
    ev(&mut m, Event::Command(Command::LoadModel));
    m
}

fn teaching_with_model() -> ModeMachine {
    let mut m = ready();
    ev(&mut m, Event::Command(Command::Teach));
    m
}

fn learning_with_model() -> ModeMachine {
    let mut m = teaching_with_model();
    ev(&mut m, Event::Command(Command::Stop));
    m
}

fn driving_bumped() -> ModeMachine {
    let mut m = driving();
    ev(
        &mut m,
        Event::Hazard {
            hazard: Hazard::Bumper,
            active: true,
        },
    );
    m
}

/// Halted by B2 from Ready: acknowledged.
fn halted_by_b2() -> ModeMachine {
    let mut m = ready();
    ev(&mut m, Event::Button(B2));
    m
}

/// Halted by `ctl halt`, then B2 pressed: acknowledged.
fn halted_then_b2() -> ModeMachine {
    let mut m = halted();
    ev(&mut m, Event::Button(B2));
    m
}

/// Halted by a cliff that is still there; B2 acknowledged.
fn halted_cliff() -> ModeMachine {
    let mut m = ready();
    ev(
        &mut m,
        Event::Hazard {
            hazard: Hazard::Cliff,
            active: true,
        },
    );
    ev(&mut m, Event::Button(B2));
    m
}

/// Halted by lost localisation while driving, still lost.
fn halted_localisation() -> ModeMachine {
    let mut m = driving();
    ev(
        &mut m,
        Event::Hazard {
            hazard: Hazard::LocalisationLost,
            active: true,
        },
    );
    m
}

/// Halted (by the operator) while a learning run is under way; no earlier model.
fn halted_learning() -> ModeMachine {
    let mut m = learning();
    ev(&mut m, Event::Command(Command::Halt));
    m
}

/// Halted, no model, nothing pending.
fn halted_no_model() -> ModeMachine {
    let mut m = idle();
    ev(&mut m, Event::Command(Command::Halt));
    m
}

fn halted_loading() -> ModeMachine {
    let mut m = halted();
    ev(&mut m, Event::Command(Command::LoadModel));
    m
}

fn situation(name: &str) -> ModeMachine {
    match name {
        "idle" => idle(),
        "ready" => ready(),
        "teaching" => teaching(),
        "learning" => learning(),
        "driving" => driving(),
        "halted" => halted(),
        "idle_unknown_links" => idle_unknown_links(),
        "idle_lost_localisation" => idle_lost_localisation(),
        "ready_loading" => ready_loading(),
        "teaching_with_model" => teaching_with_model(),
        "learning_with_model" => learning_with_model(),
        "driving_bumped" => driving_bumped(),
        "halted_by_b2" => halted_by_b2(),
        "halted_then_b2" => halted_then_b2(),
        "halted_cliff" => halted_cliff(),
        "halted_localisation" => halted_localisation(),
        "halted_learning" => halted_learning(),
        "halted_no_model" => halted_no_model(),
        "halted_loading" => halted_loading(),
        other => panic!("no situation {other}"),
    }
}

const BASE: [&str; 6] = ["idle", "ready", "teaching", "learning", "driving", "halted"];

// ---------------------------------------------------------------- events

fn hz(h: Hazard, active: bool) -> Event {
    Event::Hazard { hazard: h, active }
}

const BUMP: Hazard = Hazard::Bumper;
const CLIFF: Hazard = Hazard::Cliff;
const DROP: Hazard = Hazard::WheelDrop;
const STREAM: Hazard = Hazard::KobukiStreamLost;
const SER_K: Hazard = Hazard::SerialLost(Device::Kobuki);
const SER_S: Hazard = Hazard::SerialLost(Device::StarGazer);
const LOC: Hazard = Hazard::LocalisationLost;

fn event(name: &str) -> Event {
    use Command as C;
    match name {
        "b0" => Event::Button(B0),
        "b1" => Event::Button(B1),
        "b2" => Event::Button(B2),
        "switch_on" => Event::ModeSwitch { on: true },
        "switch_off" => Event::ModeSwitch { on: false },
        "teach" => Event::Command(C::Teach),
        "stop" => Event::Command(C::Stop),
        "auto" => Event::Command(C::Auto),
        "halt" => Event::Command(C::Halt),
        "reset" => Event::Command(C::Reset),
        "block" => Event::Command(C::Block(N)),
        "block_blocked" => Event::Command(C::Block(P)),
        "block_outside" => Event::Command(C::Block(O)),
        "unblock" => Event::Command(C::Unblock(P)),
        "unblock_free" => Event::Command(C::Unblock(N)),
        "unblock_outside" => Event::Command(C::Unblock(O)),
        "load" => Event::Command(C::LoadModel),
        "bumper_on" => hz(BUMP, true),
        "bumper_off" => hz(BUMP, false),
        "cliff_on" => hz(CLIFF, true),
        "cliff_off" => hz(CLIFF, false),
        "drop_on" => hz(DROP, true),
        "drop_off" => hz(DROP, false),
        "stream_lost" => hz(STREAM, true),
        "stream_back" => hz(STREAM, false),
        "kobuki_serial_lost" => hz(SER_K, true),
        "kobuki_serial_back" => hz(SER_K, false),
        "stargazer_serial_lost" => hz(SER_S, true),
        "stargazer_serial_back" => hz(SER_S, false),
        "localisation_lost" => hz(LOC, true),
        "localisation_back" => hz(LOC, false),
        "learn_ok" => Event::LearningFinished(Ok(())),
        "learn_failed" => Event::LearningFinished(Err(LearnFailure::NotReproduced)),
        "model_ok" => Event::ModelLoaded(Ok(())),
        "model_failed" => Event::ModelLoaded(Err(ModelLoadFailure::Invalid)),
        "goal" => Event::GoalReached,
        "plan_failed" => Event::PlanFailed(PlanFailure::Unreachable),
        "bump_blocked" => Event::BumpBlocked { cell: Some(N) },
        "bump_blocked_known" => Event::BumpBlocked { cell: Some(P) },
        "bump_blocked_none" => Event::BumpBlocked { cell: None },
        "bump_blocked_outside" => Event::BumpBlocked { cell: Some(O) },
        other => panic!("no event {other}"),
    }
}

const EVENTS: [&str; 41] = [
    "b0",
    "b1",
    "b2",
    "switch_on",
    "switch_off",
    "teach",
    "stop",
    "auto",
    "halt",
    "reset",
    "block",
    "block_blocked",
    "block_outside",
    "unblock",
    "unblock_free",
    "unblock_outside",
    "load",
    "bumper_on",
    "bumper_off",
    "cliff_on",
    "cliff_off",
    "drop_on",
    "drop_off",
    "stream_lost",
    "stream_back",
    "kobuki_serial_lost",
    "kobuki_serial_back",
    "stargazer_serial_lost",
    "stargazer_serial_back",
    "localisation_lost",
    "localisation_back",
    "learn_ok",
    "learn_failed",
    "model_ok",
    "model_failed",
    "goal",
    "plan_failed",
    "bump_blocked",
    "bump_blocked_known",
    "bump_blocked_none",
    "bump_blocked_outside",
];

// ---------------------------------------------------------------- expected actions

const I: Mode = Mode::Idle;
const T: Mode = Mode::Teaching;
const L: Mode = Mode::Learning;
const R: Mode = Mode::Ready;
const D: Mode = Mode::Driving;
const H_OP: Mode = Mode::Halted(HaltReason::Operator);

fn h_of(h: Hazard) -> Mode {
    Mode::Halted(HaltReason::Hazard(h))
}

fn btn(b: Button) -> Source {
    Source::Button(b)
}
const CTL: Source = Source::Ctl;
const SW: Source = Source::Switch;

fn ok(source: Source, command: Command) -> Action {
    Action::Reply(Reply {
        source,
        command,
        outcome: Ok(()),
    })
}

fn no(source: Source, command: Command, why: Reject) -> Action {
    Action::Reply(Reply {
        source,
        command,
        outcome: Err(why),
    })
}

fn mc(from: Mode, to: Mode) -> Action {
    Action::Publish(Notice::ModeChanged { from, to })
}

fn pubn(n: Notice) -> Action {
    Action::Publish(n)
}

fn snd(s: Sound) -> Action {
    Action::PlaySound(s)
}

const STOP_NOW: Action = Action::StopBase(Stop::Immediate);
const STOP_SOFT: Action = Action::StopBase(Stop::Controlled);
const ERR: Action = Action::PlaySound(Sound::Error);

/// A button or switch press that is refused: the reply and the error sound.
fn refused(src: Source, cmd: Command, why: Reject) -> Vec<Action> {
    vec![no(src, cmd, why), ERR]
}

fn start_teach(src: Source, from: Mode) -> Vec<Action> {
    vec![
        ok(src, Command::Teach),
        Action::StartRecording,
        snd(Sound::TeachStart),
        mc(from, T),
    ]
}

fn end_teach(src: Source) -> Vec<Action> {
    vec![
        ok(src, Command::Stop),
        STOP_SOFT,
        Action::StopRecording,
        Action::StartLearning,
        snd(Sound::TeachStop),
        mc(T, L),
    ]
}

fn start_drive(src: Source) -> Vec<Action> {
    vec![
        ok(src, Command::Auto),
        Action::StartDriving,
        snd(Sound::DriveStart),
        mc(R, D),
    ]
}

/// The halt sequence after the (optional) leading actions.
fn halting(lead: Vec<Action>, from: Mode, to: Mode) -> Vec<Action> {
    let mut v = lead;
    v.push(STOP_NOW);
    if from == T {
        v.push(Action::StopRecording);
    }
    v.push(snd(Sound::Halt));
    v.push(mc(from, to));
    v
}

fn halt_cmd(src: Source, from: Mode) -> Vec<Action> {
    halting(vec![ok(src, Command::Halt)], from, H_OP)
}

fn hazard_halt(h: Hazard, from: Mode) -> Vec<Action> {
    halting(vec![pubn(Notice::HazardRaised(h))], from, h_of(h))
}

fn block_ok(replan: bool) -> Vec<Action> {
    let mut v = vec![
        ok(CTL, Command::Block(N)),
        Action::MarkBlocked(N),
        pubn(Notice::CellBlocked(N)),
    ];
    if replan {
        v.push(Action::Replan);
    }
    v
}

fn unblock_ok(replan: bool) -> Vec<Action> {
    let mut v = vec![
        ok(CTL, Command::Unblock(P)),
        Action::Unblock(P),
        pubn(Notice::CellUnblocked(P)),
    ];
    if replan {
        v.push(Action::Replan);
    }
    v
}

fn adopt_loaded() -> Vec<Action> {
    vec![
        Action::AdoptModel(ModelSource::Loaded),
        pubn(Notice::ModelAdopted(ModelSource::Loaded)),
    ]
}

fn load_failed() -> Vec<Action> {
    vec![pubn(Notice::ModelLoadFailed(ModelLoadFailure::Invalid))]
}

type Row = (&'static str, &'static str, Mode, Vec<Action>);

/// The rows shared by every mode that is not Driving for the cell commands.
fn cell_rows(s: &'static str, m: Mode, driving: bool) -> Vec<Row> {
    vec![
        (s, "block", m, block_ok(driving)),
        (
            s,
            "block_blocked",
            m,
            vec![no(CTL, Command::Block(P), Reject::AlreadyBlocked(P))],
        ),
        (
            s,
            "block_outside",
            m,
            vec![no(CTL, Command::Block(O), Reject::OutsideGrid(O))],
        ),
        (s, "unblock", m, unblock_ok(driving)),
        (
            s,
            "unblock_free",
            m,
            vec![no(CTL, Command::Unblock(N), Reject::NotBlocked(N))],
        ),
        (
            s,
            "unblock_outside",
            m,
            vec![no(CTL, Command::Unblock(O), Reject::OutsideGrid(O))],
        ),
    ]
}

/// Hazard-cleared events when the hazard is not active: repeats, no actions.
fn quiet_clears(s: &'static str, m: Mode) -> Vec<Row> {
    [
        "bumper_off",
        "cliff_off",
        "drop_off",
        "stream_back",
        "kobuki_serial_back",
        "stargazer_serial_back",
        "localisation_back",
    ]
    .into_iter()
    .map(|e| (s, e, m, vec![]))
    .collect()
}

/// Events that only mean something in Driving (or with a learning run pending).
fn stale(s: &'static str, m: Mode, events: &[&'static str]) -> Vec<Row> {
    events.iter().map(|e| (s, *e, m, vec![])).collect()
}

const DRIVE_ONLY: [&str; 6] = [
    "goal",
    "plan_failed",
    "bump_blocked",
    "bump_blocked_known",
    "bump_blocked_none",
    "bump_blocked_outside",
];

fn rows() -> Vec<Row> {
    use Command as C;
    let mut v: Vec<Row> = Vec::new();

    // ---------------------------------------------------------------- Idle
    let s = "idle";
    v.extend([
        (s, "b0", T, start_teach(btn(B0), I)),
        (s, "b1", I, refused(btn(B1), C::Auto, Reject::NoModel)),
        (s, "b2", H_OP, halt_cmd(btn(B2), I)),
        (s, "switch_on", T, start_teach(SW, I)),
        (s, "switch_off", I, vec![]),
        (s, "teach", T, start_teach(CTL, I)),
        (s, "stop", I, vec![no(CTL, C::Stop, Reject::NothingToStop)]),
        (s, "auto", I, vec![no(CTL, C::Auto, Reject::NoModel)]),
        (s, "halt", H_OP, halt_cmd(CTL, I)),
        (s, "reset", I, vec![no(CTL, C::Reset, Reject::NotHalted)]),
        (s, "load", I, vec![ok(CTL, C::LoadModel), Action::LoadModel]),
        (s, "bumper_on", h_of(BUMP), hazard_halt(BUMP, I)),
        (s, "cliff_on", h_of(CLIFF), hazard_halt(CLIFF, I)),
        (s, "drop_on", h_of(DROP), hazard_halt(DROP, I)),
        (s, "stream_lost", h_of(STREAM), hazard_halt(STREAM, I)),
        (s, "kobuki_serial_lost", h_of(SER_K), hazard_halt(SER_K, I)),
        (
            s,
            "stargazer_serial_lost",
            h_of(SER_S),
            hazard_halt(SER_S, I),
        ),
        (
            s,
            "localisation_lost",
            I,
            vec![pubn(Notice::HazardRaised(LOC))],
        ),
        (s, "learn_ok", I, vec![]),
        (s, "learn_failed", I, vec![]),
        (s, "model_ok", R, [adopt_loaded(), vec![mc(I, R)]].concat()),
        (s, "model_failed", I, load_failed()),
    ]);
    v.extend(cell_rows(s, I, false));
    v.extend(quiet_clears(s, I));
    v.extend(stale(s, I, &DRIVE_ONLY));

    // ---------------------------------------------------------------- Ready
    let s = "ready";
    v.extend([
        (s, "b0", T, start_teach(btn(B0), R)),
        (s, "b1", D, start_drive(btn(B1))),
        (s, "b2", H_OP, halt_cmd(btn(B2), R)),
        (s, "switch_on", T, start_teach(SW, R)),
        (s, "switch_off", R, vec![]),
        (s, "teach", T, start_teach(CTL, R)),
        (s, "stop", R, vec![no(CTL, C::Stop, Reject::NothingToStop)]),
        (s, "auto", D, start_drive(CTL)),
        (s, "halt", H_OP, halt_cmd(CTL, R)),
        (s, "reset", R, vec![no(CTL, C::Reset, Reject::NotHalted)]),
        (s, "load", R, vec![ok(CTL, C::LoadModel), Action::LoadModel]),
        (s, "bumper_on", h_of(BUMP), hazard_halt(BUMP, R)),
        (s, "cliff_on", h_of(CLIFF), hazard_halt(CLIFF, R)),
        (s, "drop_on", h_of(DROP), hazard_halt(DROP, R)),
        (s, "stream_lost", h_of(STREAM), hazard_halt(STREAM, R)),
        (s, "kobuki_serial_lost", h_of(SER_K), hazard_halt(SER_K, R)),
        (
            s,
            "stargazer_serial_lost",
            h_of(SER_S),
            hazard_halt(SER_S, R),
        ),
        (
            s,
            "localisation_lost",
            R,
            vec![pubn(Notice::HazardRaised(LOC))],
        ),
        (s, "learn_ok", R, vec![]),
        (s, "learn_failed", R, vec![]),
        (s, "model_ok", R, adopt_loaded()),
        (s, "model_failed", R, load_failed()),
    ]);
    v.extend(cell_rows(s, R, false));
    v.extend(quiet_clears(s, R));
    v.extend(stale(s, R, &DRIVE_ONLY));

    // ---------------------------------------------------------------- Teaching
    let s = "teaching";
    v.extend([
        (s, "b0", L, end_teach(btn(B0))),
        (s, "b1", T, refused(btn(B1), C::Auto, Reject::Busy(T))),
        (s, "b2", H_OP, halt_cmd(btn(B2), T)),
        (
            s,
            "switch_on",
            T,
            refused(SW, C::Teach, Reject::AlreadyTeaching),
        ),
        (s, "switch_off", L, end_teach(SW)),
        (
            s,
            "teach",
            T,
            vec![no(CTL, C::Teach, Reject::AlreadyTeaching)],
        ),
        (s, "stop", L, end_teach(CTL)),
        (s, "auto", T, vec![no(CTL, C::Auto, Reject::Busy(T))]),
        (s, "halt", H_OP, halt_cmd(CTL, T)),
        (s, "reset", T, vec![no(CTL, C::Reset, Reject::NotHalted)]),
        (s, "load", T, vec![no(CTL, C::LoadModel, Reject::Busy(T))]),
        (s, "bumper_on", h_of(BUMP), hazard_halt(BUMP, T)),
        (s, "cliff_on", h_of(CLIFF), hazard_halt(CLIFF, T)),
        (s, "drop_on", h_of(DROP), hazard_halt(DROP, T)),
        (s, "stream_lost", h_of(STREAM), hazard_halt(STREAM, T)),
        (s, "kobuki_serial_lost", h_of(SER_K), hazard_halt(SER_K, T)),
        (
            s,
            "stargazer_serial_lost",
            h_of(SER_S),
            hazard_halt(SER_S, T),
        ),
        (s, "localisation_lost", h_of(LOC), hazard_halt(LOC, T)),
        (s, "learn_ok", T, vec![]),
        (s, "learn_failed", T, vec![]),
        (s, "model_ok", T, adopt_loaded()),
        (s, "model_failed", T, load_failed()),
    ]);
    v.extend(cell_rows(s, T, false));
    v.extend(quiet_clears(s, T));
    v.extend(stale(s, T, &DRIVE_ONLY));

    // ---------------------------------------------------------------- Learning
    let s = "learning";
    v.extend([
        (s, "b0", L, refused(btn(B0), C::Teach, Reject::Busy(L))),
        (s, "b1", L, refused(btn(B1), C::Auto, Reject::Busy(L))),
        (s, "b2", H_OP, halt_cmd(btn(B2), L)),
        (s, "switch_on", L, refused(SW, C::Teach, Reject::Busy(L))),
        (s, "switch_off", L, vec![]),
        (s, "teach", L, vec![no(CTL, C::Teach, Reject::Busy(L))]),
        (
            s,
            "stop",
            L,
            vec![no(CTL, C::Stop, Reject::LearningNotCancellable)],
        ),
        (s, "auto", L, vec![no(CTL, C::Auto, Reject::Busy(L))]),
        (s, "halt", H_OP, halt_cmd(CTL, L)),
        (s, "reset", L, vec![no(CTL, C::Reset, Reject::NotHalted)]),
        (s, "load", L, vec![no(CTL, C::LoadModel, Reject::Busy(L))]),
        (s, "bumper_on", h_of(BUMP), hazard_halt(BUMP, L)),
        (s, "cliff_on", h_of(CLIFF), hazard_halt(CLIFF, L)),
        (s, "drop_on", h_of(DROP), hazard_halt(DROP, L)),
        (s, "stream_lost", h_of(STREAM), hazard_halt(STREAM, L)),
        (s, "kobuki_serial_lost", h_of(SER_K), hazard_halt(SER_K, L)),
        (
            s,
            "stargazer_serial_lost",
            h_of(SER_S),
            hazard_halt(SER_S, L),
        ),
        (
            s,
            "localisation_lost",
            L,
            vec![pubn(Notice::HazardRaised(LOC))],
        ),
        (
            s,
            "learn_ok",
            R,
            vec![
                Action::AdoptModel(ModelSource::Learned),
                pubn(Notice::ModelAdopted(ModelSource::Learned)),
                snd(Sound::LearnOk),
                mc(L, R),
            ],
        ),
        (
            s,
            "learn_failed",
            I,
            vec![
                pubn(Notice::LearningFailed(LearnFailure::NotReproduced)),
                ERR,
                mc(L, I),
            ],
        ),
        (s, "model_ok", L, adopt_loaded()),
        (s, "model_failed", L, load_failed()),
    ]);
    v.extend(cell_rows(s, L, false));
    v.extend(quiet_clears(s, L));
    v.extend(stale(s, L, &DRIVE_ONLY));

    // ---------------------------------------------------------------- Driving
    let s = "driving";
    v.extend([
        (s, "b0", D, refused(btn(B0), C::Teach, Reject::Busy(D))),
        (s, "b1", R, vec![ok(btn(B1), C::Stop), STOP_SOFT, mc(D, R)]),
        (s, "b2", H_OP, halt_cmd(btn(B2), D)),
        (s, "switch_on", D, refused(SW, C::Teach, Reject::Busy(D))),
        (s, "switch_off", D, vec![]),
        (s, "teach", D, vec![no(CTL, C::Teach, Reject::Busy(D))]),
        (s, "stop", R, vec![ok(CTL, C::Stop), STOP_SOFT, mc(D, R)]),
        (s, "auto", D, vec![no(CTL, C::Auto, Reject::AlreadyDriving)]),
        (s, "halt", H_OP, halt_cmd(CTL, D)),
        (s, "reset", D, vec![no(CTL, C::Reset, Reject::NotHalted)]),
        (s, "load", D, vec![no(CTL, C::LoadModel, Reject::Busy(D))]),
        (
            s,
            "bumper_on",
            D,
            vec![pubn(Notice::HazardRaised(BUMP)), Action::Bump],
        ),
        (s, "cliff_on", h_of(CLIFF), hazard_halt(CLIFF, D)),
        (s, "drop_on", h_of(DROP), hazard_halt(DROP, D)),
        (s, "stream_lost", h_of(STREAM), hazard_halt(STREAM, D)),
        (s, "kobuki_serial_lost", h_of(SER_K), hazard_halt(SER_K, D)),
        (
            s,
            "stargazer_serial_lost",
            h_of(SER_S),
            hazard_halt(SER_S, D),
        ),
        (s, "localisation_lost", h_of(LOC), hazard_halt(LOC, D)),
        (s, "learn_ok", D, vec![]),
        (s, "learn_failed", D, vec![]),
        (s, "model_ok", D, adopt_loaded()),
        (s, "model_failed", D, load_failed()),
        (
            s,
            "goal",
            R,
            vec![
                STOP_SOFT,
                snd(Sound::GoalReached),
                pubn(Notice::GoalReached),
                mc(D, R),
            ],
        ),
        (
            s,
            "plan_failed",
            Mode::Halted(HaltReason::NoPath(PlanFailure::Unreachable)),
            halting(
                vec![],
                D,
                Mode::Halted(HaltReason::NoPath(PlanFailure::Unreachable)),
            ),
        ),
        (
            s,
            "bump_blocked",
            D,
            vec![
                Action::MarkBlocked(N),
                pubn(Notice::CellBlocked(N)),
                Action::Replan,
            ],
        ),
        (s, "bump_blocked_known", D, vec![Action::Replan]),
        (
            s,
            "bump_blocked_none",
            Mode::Halted(HaltReason::Obstructed),
            halting(vec![], D, Mode::Halted(HaltReason::Obstructed)),
        ),
        (
            s,
            "bump_blocked_outside",
            Mode::Halted(HaltReason::Obstructed),
            halting(vec![], D, Mode::Halted(HaltReason::Obstructed)),
        ),
    ]);
    v.extend(cell_rows(s, D, true));
    v.extend(quiet_clears(s, D));

    // ---------------------------------------------------------------- Halted
    let s = "halted";
    let busy = Reject::Busy(H_OP);
    v.extend([
        (
            s,
            "b0",
            H_OP,
            refused(btn(B0), C::Reset, Reject::NeedAcknowledge),
        ),
        (s, "b1", H_OP, refused(btn(B1), C::Auto, busy)),
        (s, "b2", H_OP, vec![ok(btn(B2), C::Halt)]),
        (s, "switch_on", H_OP, refused(SW, C::Teach, busy)),
        (s, "switch_off", H_OP, vec![]),
        (s, "teach", H_OP, vec![no(CTL, C::Teach, busy)]),
        (s, "stop", H_OP, vec![no(CTL, C::Stop, busy)]),
        (s, "auto", H_OP, vec![no(CTL, C::Auto, busy)]),
        (s, "halt", H_OP, vec![ok(CTL, C::Halt)]),
        (
            s,
            "reset",
            R,
            vec![ok(CTL, C::Reset), snd(Sound::Reset), mc(H_OP, R)],
        ),
        (
            s,
            "load",
            H_OP,
            vec![ok(CTL, C::LoadModel), Action::LoadModel],
        ),
        (s, "learn_ok", H_OP, vec![]),
        (s, "learn_failed", H_OP, vec![]),
        (s, "model_ok", H_OP, adopt_loaded()),
        (s, "model_failed", H_OP, load_failed()),
    ]);
    for (e, h) in [
        ("bumper_on", BUMP),
        ("cliff_on", CLIFF),
        ("drop_on", DROP),
        ("stream_lost", STREAM),
        ("kobuki_serial_lost", SER_K),
        ("stargazer_serial_lost", SER_S),
        ("localisation_lost", LOC),
    ] {
        v.push((s, e, H_OP, vec![pubn(Notice::HazardRaised(h))]));
    }
    v.extend(cell_rows(s, H_OP, false));
    v.extend(quiet_clears(s, H_OP));
    v.extend(stale(s, H_OP, &DRIVE_ONLY));

    // ---------------------------------------------------------------- other situations
    let h_cliff = h_of(CLIFF);
    let h_loc = h_of(LOC);
    v.extend([
        // Nothing starts before the hardware has been reported healthy.
        (
            "idle_unknown_links",
            "teach",
            I,
            vec![no(CTL, C::Teach, Reject::Hazard(STREAM))],
        ),
        (
            "idle_unknown_links",
            "b0",
            I,
            refused(btn(B0), C::Teach, Reject::Hazard(STREAM)),
        ),
        // ... and the first report of a link that was never up is not a new hazard.
        ("idle_unknown_links", "stream_lost", I, vec![]),
        (
            "idle_unknown_links",
            "stream_back",
            I,
            vec![pubn(Notice::HazardCleared(STREAM))],
        ),
        (
            "idle_lost_localisation",
            "teach",
            I,
            vec![no(CTL, C::Teach, Reject::Hazard(LOC))],
        ),
        (
            "idle_lost_localisation",
            "localisation_back",
            I,
            vec![pubn(Notice::HazardCleared(LOC))],
        ),
        ("idle_lost_localisation", "localisation_lost", I, vec![]),
        // While a load is under way, nothing starts that it could swap the model under.
        (
            "ready_loading",
            "auto",
            R,
            vec![no(CTL, C::Auto, Reject::LoadInProgress)],
        ),
        (
            "ready_loading",
            "b0",
            R,
            refused(btn(B0), C::Teach, Reject::LoadInProgress),
        ),
        (
            "ready_loading",
            "load",
            R,
            vec![no(CTL, C::LoadModel, Reject::LoadInProgress)],
        ),
        ("ready_loading", "model_failed", R, load_failed()),
        (
            "halted_loading",
            "load",
            H_OP,
            vec![no(CTL, C::LoadModel, Reject::LoadInProgress)],
        ),
        // Teaching with an earlier model: a failed run falls back to it.
        ("teaching_with_model", "b0", L, end_teach(btn(B0))),
        (
            "learning_with_model",
            "learn_failed",
            R,
            vec![
                pubn(Notice::LearningFailed(LearnFailure::NotReproduced)),
                ERR,
                mc(L, R),
            ],
        ),
        // A held bumper is one bump.
        ("driving_bumped", "bumper_on", D, vec![]),
        (
            "driving_bumped",
            "bumper_off",
            D,
            vec![pubn(Notice::HazardCleared(BUMP))],
        ),
        (
            "driving_bumped",
            "bump_blocked",
            D,
            vec![
                Action::MarkBlocked(N),
                pubn(Notice::CellBlocked(N)),
                Action::Replan,
            ],
        ),
        // B2 acknowledges (the halting press counts), then B0 resets.
        (
            "halted_by_b2",
            "b0",
            R,
            vec![ok(btn(B0), C::Reset), snd(Sound::Reset), mc(H_OP, R)],
        ),
        (
            "halted_then_b2",
            "b0",
            R,
            vec![ok(btn(B0), C::Reset), snd(Sound::Reset), mc(H_OP, R)],
        ),
        // A reset is refused while the cause lasts.
        (
            "halted_cliff",
            "b0",
            h_cliff,
            refused(btn(B0), C::Reset, Reject::CausePersists(CLIFF)),
        ),
        (
            "halted_cliff",
            "reset",
            h_cliff,
            vec![no(CTL, C::Reset, Reject::CausePersists(CLIFF))],
        ),
        ("halted_cliff", "cliff_on", h_cliff, vec![]),
        (
            "halted_cliff",
            "cliff_off",
            h_cliff,
            vec![pubn(Notice::HazardCleared(CLIFF))],
        ),
        // Lost localisation does not hold the robot in Halted (Ready never moves by itself) …
        (
            "halted_localisation",
            "reset",
            R,
            vec![ok(CTL, C::Reset), snd(Sound::Reset), mc(h_loc, R)],
        ),
        // A learning run goes on while halted; a reset returns to it, its result is kept.
        (
            "halted_learning",
            "reset",
            L,
            vec![ok(CTL, C::Reset), snd(Sound::Reset), mc(H_OP, L)],
        ),
        (
            "halted_learning",
            "learn_ok",
            H_OP,
            vec![
                Action::AdoptModel(ModelSource::Learned),
                pubn(Notice::ModelAdopted(ModelSource::Learned)),
                snd(Sound::LearnOk),
            ],
        ),
        (
            "halted_learning",
            "learn_failed",
            H_OP,
            vec![
                pubn(Notice::LearningFailed(LearnFailure::NotReproduced)),
                ERR,
            ],
        ),
        (
            "halted_no_model",
            "reset",
            I,
            vec![ok(CTL, C::Reset), snd(Sound::Reset), mc(H_OP, I)],
        ),
    ]);
    v
}

fn run(situation_name: &str, event_name: &str) -> (ModeMachine, Vec<Action>) {
    let mut m = situation(situation_name);
    let acts = m.step(event(event_name), t(5)).iter().collect();
    (m, acts)
}

#[test]
fn every_row_holds() {
    let mut failures = Vec::new();
    for (s, e, mode, expected) in rows() {
        let (m, got) = run(s, e);
        if m.mode() != mode || got != expected {
            failures.push(format!(
                "{s} + {e}:\n  expected {mode:?} {expected:?}\n  got      {:?} {got:?}",
                m.mode()
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} rows fail:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn every_event_in_every_mode_has_a_row() {
    let table: BTreeSet<(&str, &str)> = rows().iter().map(|(s, e, _, _)| (*s, *e)).collect();
    let mut missing = Vec::new();
    for s in BASE {
        for e in EVENTS {
            if !table.contains(&(s, e)) {
                missing.push(format!("{s} + {e}"));
            }
        }
    }
    assert!(missing.is_empty(), "no row for: {}", missing.join(", "));
    let rows = rows();
    let mut seen = BTreeSet::new();
    for (s, e, _, _) in &rows {
        assert!(seen.insert((*s, *e)), "duplicate row {s} + {e}");
    }
}

#[test]
fn every_command_gets_exactly_one_reply() {
    for (s, e, _, _) in rows() {
        // The switch turned off is a command only when it ends a teaching session.
        let is_command = match event(e) {
            Event::Command(_) | Event::Button(_) | Event::ModeSwitch { on: true } => true,
            Event::ModeSwitch { on: false } => situation(s).mode() == T,
            _ => false,
        };
        let (_, acts) = run(s, e);
        let replies = acts
            .iter()
            .filter(|a| matches!(a, Action::Reply(_)))
            .count();
        assert_eq!(replies, usize::from(is_command), "{s} + {e}: {acts:?}");
    }
}

#[test]
fn blocked_set_follows_the_commands_and_bumps() {
    let mut m = driving();
    assert!(m.is_blocked(P));
    m.step(event("block"), t(2));
    assert!(m.is_blocked(N));
    m.step(event("unblock"), t(3));
    assert!(!m.is_blocked(P));
    m.step(
        Event::BumpBlocked {
            cell: Some(Cell::new(0, 0)),
        },
        t(4),
    );
    assert!(m.is_blocked(Cell::new(0, 0)));
    assert_eq!(
        m.blocked().iter().collect::<Vec<_>>(),
        vec![Cell::new(0, 0), N]
    );
}

#[test]
fn mode_entry_time_is_recorded() {
    let mut m = ready();
    m.step(Event::Command(Command::Auto), t(1234));
    assert_eq!(m.since(), t(1234));
    m.step(Event::Command(Command::Block(N)), t(2000));
    assert_eq!(m.since(), t(1234), "a non-transition keeps the entry time");
}

#[test]
fn rejections_read_well() {
    assert_eq!(
        Reject::NoModel.to_string(),
        "no model: teach a route first or load a model"
    );
    assert_eq!(Reject::Busy(D).to_string(), "not possible while driving");
    assert_eq!(
        Reject::Busy(h_of(DROP)).to_string(),
        "halted (wheel dropped): reset first"
    );
    assert_eq!(
        Reject::CausePersists(CLIFF).to_string(),
        "cannot reset: cliff detected"
    );
    assert_eq!(
        Reject::OutsideGrid(O).to_string(),
        "cell 10,0 is outside the grid"
    );
    assert_eq!(Reject::NeedAcknowledge.code(), "need_acknowledge");
}
