//! From the configuration to the parameters of the cores: the glue the configuration module
//! leaves to the daemon (localiser, landmark map, learner options and grid).

use std::time::Duration;

use crate::config::{Basis, Config, Method, Order};
use crate::learn::basis::BasisKind;
use crate::learn::learn::{LearnOptions, Method as LearnMethod, OrderChoice};
use crate::localize::{
    AngleSign, LandmarkEntry, LandmarkMap, Localizer, LocalizerConfig, MapError, Mount,
    SensorGeometry,
};

/// The localiser's tuning from `[stargazer]` and `[localization]`.
///
/// `distrust_after_id_change` and `distrust_after_dead_zone` both set how many frames of a
/// landmark that just came into view are distrusted (the localiser has one such count: the
/// larger is used). `speed_gate_mps` is the speed gate. The innovation gate is statistical
/// (χ², scaled by the covariance), so `odometry_gate_m`/`_deg` are not used by this localiser;
/// [`unused_key_warnings`] says so when they are changed.
pub fn localizer_config(c: &Config) -> LocalizerConfig {
    let sg = &c.stargazer;
    let l = &c.localization;
    LocalizerConfig {
        geometry: SensorGeometry {
            angle_sign: if sg.angle_sign >= 0 {
                AngleSign::AsReported
            } else {
                AngleSign::Negated
            },
            mount: Mount {
                dx: sg.mount.x,
                dy: sg.mount.y,
                yaw: sg.mount.yaw_deg.to_radians(),
            },
        },
        settle_frames: l.distrust_after_id_change.max(l.distrust_after_dead_zone),
        max_speed: l.speed_gate_mps,
        lost_after: Duration::try_from_secs_f64(l.lost_timeout_s).unwrap_or(Duration::from_secs(2)),
        ..LocalizerConfig::default()
    }
}

/// The landmark map; `Ok(None)` when the configuration has no landmarks (allowed, warned).
pub fn landmark_map(c: &Config) -> Result<Option<LandmarkMap>, MapError> {
    if c.stargazer.landmarks.is_empty() {
        return Ok(None);
    }
    let entries: Vec<LandmarkEntry> = c
        .stargazer
        .landmarks
        .iter()
        .map(|l| LandmarkEntry {
            id: l.id,
            x: l.x,
            y: l.y,
            yaw: l.yaw_deg.to_radians(),
        })
        .collect();
    LandmarkMap::new(&entries).map(Some)
}

/// The localiser, or `None` without a landmark map (then nothing is ever localised).
pub fn localizer(c: &Config) -> Result<Option<Localizer>, String> {
    let Some(map) = landmark_map(c).map_err(|e| format!("stargazer.landmarks: {e}"))? else {
        return Ok(None);
    };
    Localizer::new(localizer_config(c), map)
        .map(Some)
        .map_err(|e| e.to_string())
}

/// The learner's options from `[learning]`.
pub fn learn_options(c: &Config) -> LearnOptions {
    let l = &c.learning;
    LearnOptions {
        basis: match l.basis {
            Basis::Legendre => BasisKind::Legendre,
            Basis::Indicator => BasisKind::Indicator,
        },
        order: match l.order {
            Order::Auto => OrderChoice::Auto {
                max: Some(l.max_order),
            },
            Order::Fixed(n) => OrderChoice::Fixed(n),
        },
        method: match l.method {
            Method::Exact => LearnMethod::Exact,
            Method::Paper => LearnMethod::Paper,
        },
        gamma: l.gamma,
        max_iterations: l.max_iterations,
        extra_orders: l.extra_orders,
        // The learner's helper thread polls a core while a learn shapes. On a 2-core robot
        // computer, the learn thread and a polling helper would leave the control thread
        // (without SCHED_FIFO) waiting for a time slice: the daemon learns on one thread,
        // a few percent slower, and the control loop keeps its core.
        helper_thread: false,
        ..LearnOptions::default()
    }
}

/// Keys that are accepted but have no effect with these cores, when they differ from their
/// defaults: the daemon logs these at start.
pub fn unused_key_warnings(c: &Config) -> Vec<String> {
    let d = crate::config::LocalizationConfig::default();
    let l = &c.localization;
    let mut w = Vec::new();
    if l.odometry_gate_m != d.odometry_gate_m || l.odometry_gate_deg != d.odometry_gate_deg {
        w.push(
            "localization.odometry_gate_m/odometry_gate_deg are not used: the localiser gates \
             fixes statistically against the odometry prediction (χ² on its covariance)"
                .to_owned(),
        );
    }
    if l.distrust_after_id_change != l.distrust_after_dead_zone {
        w.push(format!(
            "localization.distrust_after_id_change ({}) and distrust_after_dead_zone ({}) differ; \
             the localiser distrusts {} frames in both cases",
            l.distrust_after_id_change,
            l.distrust_after_dead_zone,
            l.distrust_after_id_change.max(l.distrust_after_dead_zone)
        ));
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_example_configuration_builds_every_core() {
        let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/apprentice.toml");
        let c = Config::load(&file).unwrap();
        let loc = localizer(&c).unwrap().expect("the example has landmarks");
        assert_eq!(loc.map().len(), 4);
        assert_eq!(loc.config().geometry.angle_sign, AngleSign::Negated);
        let g = c.grid().unwrap().learn_grid();
        assert_eq!((g.nx(), g.ny()), (10, 10));
        let o = learn_options(&c);
        assert_eq!(o.order, OrderChoice::Auto { max: Some(8) });
        assert_eq!(o.extra_orders, 4);
        let mut more = c.clone();
        more.learning.extra_orders = 5;
        assert_eq!(learn_options(&more).extra_orders, 5);
        assert_eq!(o.method, LearnMethod::Exact);
        assert!(!o.helper_thread, "the daemon learns on one thread");
        assert!(unused_key_warnings(&c).is_empty());
    }

    #[test]
    fn no_landmarks_means_no_localiser_and_changed_unused_keys_are_warned() {
        let mut c = Config::default();
        assert!(localizer(&c).unwrap().is_none());
        c.localization.odometry_gate_m = 0.5;
        c.localization.distrust_after_dead_zone = 7;
        assert_eq!(unused_key_warnings(&c).len(), 2);
        assert_eq!(localizer_config(&c).settle_frames, 7);
    }
}
