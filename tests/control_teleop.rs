//! The teleop relay under arbitrary operator traffic: the output never exceeds the speed or
//! acceleration limits, and after the last command the base is stopped within the deadman
//! timeout plus the ramp-down time.

use std::time::Duration;

use proptest::prelude::*;

use apprentice::control::Velocity;
use apprentice::control::teleop::{Params, TeleopRelay};

proptest! {
    #![proptest_config(ProptestConfig { cases: 500, ..ProptestConfig::default() })]

    #[test]
    fn limits_hold_and_silence_stops_the_base(
        // Per frame: maybe a command (v, ω, possibly wild or not finite) and a frame gap.
        traffic in prop::collection::vec(
            (
                proptest::option::of((
                    prop_oneof![-5.0f64..5.0, Just(f64::NAN), Just(f64::INFINITY)],
                    prop_oneof![-10.0f64..10.0, Just(f64::NAN)],
                )),
                prop_oneof![8 => Just(20u64), 1 => 1u64..400],
            ),
            1..300,
        ),
    ) {
        let p = Params::default();
        let mut r = TeleopRelay::new(p);
        let mut t = 0u64;
        let mut prev = Velocity::ZERO;
        let mut last_cmd: Option<u64> = None;
        for (cmd, gap) in traffic {
            t += gap;
            let now = Duration::from_millis(t);
            if let Some((v, w)) = cmd
                && r.command(v, w, now).is_ok()
            {
                last_cmd = Some(t);
            }
            let out = r.step(now).cmd;
            prop_assert!(out.v.is_finite() && out.omega.is_finite());
            prop_assert!(out.v.abs() <= p.max_speed + 1e-12);
            prop_assert!(out.omega.abs() <= p.max_turn_rate + 1e-12);
            // Speeding up: as if at most 100 ms had passed, however late the frame. Any change
            // (braking uses the real time): within the elapsed time. The larger of the two rates
            // applies (the deadman deceleration is the faster one).
            let (a, alpha) = (p.deadman_decel.max(p.max_accel), p.deadman_angular_decel.max(p.max_angular_accel));
            let capped = gap.min(100) as f64 / 1000.0;
            let real = gap as f64 / 1000.0;
            prop_assert!(out.v.abs() - prev.v.abs() <= p.max_accel * capped + 1e-12);
            prop_assert!(out.omega.abs() - prev.omega.abs() <= p.max_angular_accel * capped + 1e-12);
            prop_assert!((out.v - prev.v).abs() <= a * real + 1e-12);
            prop_assert!((out.omega - prev.omega).abs() <= alpha * real + 1e-12);
            prev = out;
        }
        // Silence: stopped within the deadman timeout plus the ramp-down time (+ one frame). Until
        // the deadman trips the last command is still followed, so the ramp starts from up to
        // the speed limits.
        let ramp = (p.max_speed / p.deadman_decel).max(p.max_turn_rate / p.deadman_angular_decel);
        let bound = p.deadman_timeout.as_secs_f64() + ramp + 0.02;
        let since = last_cmd.map_or(0, |c| t - c);
        let mut quiet = 0u64;
        loop {
            quiet += 20;
            let out = r.step(Duration::from_millis(t + quiet)).cmd;
            if out == Velocity::ZERO {
                break;
            }
            prop_assert!(((quiet + since) as f64 / 1000.0) <= bound + 0.02, "still moving {out:?} after {quiet} ms of silence");
        }
    }
}
