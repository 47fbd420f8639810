//! Property tests of the mode machine: arbitrary event sequences never panic (debug builds
//! assert the action buffer never overflows), Halted is only left by an operator action and
//! never while a reset-blocking hazard lasts, every command is answered exactly once, and
//! teaching and driving only ever run with no hazard active.

use std::time::Duration;

use proptest::prelude::*;

use apprentice::control::Cell;
use apprentice::control::inputs::Button;
use apprentice::control::mode::{
    Action, Command, Device, Event, Hazard, LearnFailure, MAX_ACTIONS, Mode, ModeMachine,
    ModelLoadFailure, PlanFailure,
};

const NX: u16 = 6;
const NY: u16 = 5;

fn cell() -> impl Strategy<Value = Cell> {
    (0u16..8, 0u16..7).prop_map(|(c, r)| Cell::new(c, r))
}

fn hazard() -> impl Strategy<Value = Hazard> {
    prop_oneof![
        Just(Hazard::Bumper),
        Just(Hazard::Cliff),
        Just(Hazard::WheelDrop),
        Just(Hazard::KobukiStreamLost),
        Just(Hazard::SerialLost(Device::Kobuki)),
        Just(Hazard::SerialLost(Device::StarGazer)),
        Just(Hazard::LocalisationLost),
    ]
}

fn command() -> impl Strategy<Value = Command> {
    prop_oneof![
        Just(Command::Teach),
        Just(Command::Stop),
        Just(Command::Auto),
        Just(Command::Halt),
        Just(Command::Reset),
        cell().prop_map(Command::Block),
        cell().prop_map(Command::Unblock),
        Just(Command::LoadModel),
    ]
}

fn event() -> impl Strategy<Value = Event> {
    prop_oneof![
        3 => prop_oneof![Just(Button::B0), Just(Button::B1), Just(Button::B2)].prop_map(Event::Button),
        1 => any::<bool>().prop_map(|on| Event::ModeSwitch { on }),
        4 => command().prop_map(Event::Command),
        // Clearing is more likely than raising, so sequences also spend time healthy.
        5 => (hazard(), prop::bool::weighted(0.3)).prop_map(|(hazard, active)| Event::Hazard { hazard, active }),
        1 => prop_oneof![
            Just(Ok(())),
            Just(Err(LearnFailure::TooShort)),
            Just(Err(LearnFailure::NotReproduced)),
            Just(Err(LearnFailure::Solver)),
        ]
        .prop_map(Event::LearningFinished),
        1 => prop_oneof![Just(Ok(())), Just(Err(ModelLoadFailure::Invalid))].prop_map(Event::ModelLoaded),
        1 => Just(Event::GoalReached),
        1 => Just(Event::PlanFailed(PlanFailure::Unreachable)),
        1 => proptest::option::of(cell()).prop_map(|cell| Event::BumpBlocked { cell }),
    ]
}

fn is_operator_reset(e: &Event) -> bool {
    matches!(
        e,
        Event::Command(Command::Reset) | Event::Button(Button::B0)
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn invariants_hold_for_any_sequence(events in prop::collection::vec(event(), 1..150)) {
        let mut m = ModeMachine::new(NX, NY, Duration::ZERO);
        for (i, e) in events.iter().enumerate() {
            let before = m.mode();
            let hazards_before = m.hazards();
            let acts = m.step(*e, Duration::from_millis(20 * i as u64));
            let after = m.mode();
            prop_assert!(acts.len() <= MAX_ACTIONS);

            // Halted is left only by an operator action, and never while a hazard that blocks
            // a reset lasts.
            if before.is_halted() && !after.is_halted() {
                prop_assert!(is_operator_reset(e), "left {before:?} on {e:?}");
                prop_assert_eq!(hazards_before.first_blocking_reset(), None);
            }
            // Teaching and driving run only while nothing is wrong (a bump while driving is
            // handled by the executor and re-planning).
            match after {
                Mode::Teaching => prop_assert!(m.hazards().is_empty(), "{:?} in teaching", m.hazards()),
                Mode::Driving => prop_assert!(
                    m.hazards().iter().all(|h| h == Hazard::Bumper),
                    "{:?} in driving", m.hazards()
                ),
                _ => {}
            }
            // Idle means no model.
            if after == Mode::Idle {
                prop_assert!(!m.has_model());
            }
            // Exactly one reply per command.
            let replies = acts.iter().filter(|a| matches!(a, Action::Reply(_))).count();
            let commanded = match e {
                Event::Command(_) | Event::Button(_) | Event::ModeSwitch { on: true } => true,
                Event::ModeSwitch { on: false } => before == Mode::Teaching,
                _ => false,
            };
            prop_assert_eq!(replies, usize::from(commanded));
            // A mode change is always published, and only then.
            let published = acts.iter().any(|a| matches!(a, Action::Publish(apprentice::control::mode::Notice::ModeChanged { .. })));
            prop_assert_eq!(published, before != after);
            // Entering Halted always stops the base at once.
            if !before.is_halted() && after.is_halted() {
                prop_assert!(acts.contains(&Action::StopBase(apprentice::control::mode::Stop::Immediate)));
            }
            // Blocked cells stay inside the grid.
            prop_assert!(m.blocked().iter().all(|c| c.col < NX && c.row < NY));
        }
    }
}

/// The generated sequences do reach every mode and leave Halted (otherwise the properties
/// above would hold vacuously).
#[test]
fn generated_sequences_cover_every_mode() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
    let mut runner = TestRunner::new_with_rng(
        Config::default(),
        TestRng::from_seed(RngAlgorithm::ChaCha, &[7; 32]),
    );
    let strategy = prop::collection::vec(event(), 150);
    let mut seen = std::collections::BTreeSet::new();
    let mut resets = 0;
    for _ in 0..300 {
        let events = strategy.new_tree(&mut runner).unwrap().current();
        let mut m = ModeMachine::new(NX, NY, Duration::ZERO);
        for e in events {
            let before = m.mode();
            m.step(e, Duration::ZERO);
            seen.insert(m.mode().name());
            resets += usize::from(before.is_halted() && !m.mode().is_halted());
        }
    }
    for mode in ["idle", "teaching", "learning", "ready", "driving", "halted"] {
        assert!(seen.contains(mode), "never reached {mode}: {seen:?}");
    }
    assert!(resets > 100, "only {resets} resets");
}
