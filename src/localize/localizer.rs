//! The localiser: odometry predicts, StarGazer frames pass the outlier defences and correct, and
//! the state (not yet localised / localised / lost) follows from the time since the last trusted
//! fix. Pure: time is an input, nothing is allocated after construction, nothing is logged.

use std::time::Duration;

use super::config::{ConfigError, LocalizerConfig};
use super::ekf::Ekf;
use super::gates::{Candidate, PoseHistory, SettleTracker, SpeedGate};
use super::geometry::{Mat3, Pose2, congruence, diag, max_eigen_2x2, mean_angle, wrap_angle};
use super::input::{Odometry, Sighting, StarGazerObservation};
use super::map::LandmarkMap;
use super::status::{
    Counters, Estimate, FixOutcome, LocalisationState, OdometryOutcome, RejectReason,
};

/// A sighting beyond this many centimetres from its landmark is not a measurement: one landmark
/// covers ~3 m at a 2.4 m ceiling, and even the highest landmark type a few metres more.
const MAX_SIGHTING_CM: f64 = 2000.0;

/// Initial covariance without a prior: "anywhere in a kilometre, any heading" (the EKF caps it).
const UNKNOWN_VARIANCE: f64 = 1.0e6;
/// The smallest prior variance accepted: a prior claimed perfect would make the filter deaf.
const MIN_PRIOR_VARIANCE: f64 = 1.0e-9;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// No prior, not yet initialised: fixes only build a consistent run.
    Acquiring,
    /// The filter holds a pose (from a prior or from fixes); fixes are gated against it.
    Tracking,
}

/// Odometry + StarGazer fusion. See `docs/localisation.md`.
#[derive(Debug, Clone)]
pub struct Localizer {
    config: LocalizerConfig,
    map: LandmarkMap,
    speed_gate: SpeedGate,
    mode: Mode,
    filter: Ekf,
    ever_localised: bool,
    last_trusted: Option<(Pose2, Duration)>,
    last_predict: Option<Duration>,
    /// Last odometry velocity (m/s, rad/s), clamped to the physical limits: for extrapolation.
    velocity: (f64, f64),
    last_frame: Option<Duration>,
    settle: SettleTracker,
    candidate: Candidate,
    /// Pure dead reckoning, never corrected: the odometry between two instants is the relative
    /// pose of two of its samples, whatever corrections the filter received in between.
    odometry_pose: Pose2,
    history: PoseHistory,
    counters: Counters,
}

impl Localizer {
    /// A localiser with no prior: it localises on the first `init_fixes` consistent fixes.
    pub fn new(config: LocalizerConfig, map: LandmarkMap) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self {
            speed_gate: SpeedGate {
                max_speed: config.max_speed,
                margin: config.speed_gate_margin,
                max_turn_rate: config.max_turn_rate,
                turn_margin: config.turn_gate_margin,
            },
            config,
            map,
            mode: Mode::Acquiring,
            filter: Ekf::new(Pose2::default(), unknown_covariance()),
            ever_localised: false,
            last_trusted: None,
            last_predict: None,
            velocity: (0.0, 0.0),
            last_frame: None,
            settle: SettleTracker::default(),
            candidate: Candidate::default(),
            odometry_pose: Pose2::default(),
            history: PoseHistory::default(),
            counters: Counters::default(),
        })
    }

    pub fn config(&self) -> &LocalizerConfig {
        &self.config
    }

    pub fn map(&self) -> &LandmarkMap {
        &self.map
    }

    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// Starts from a believed pose (e.g. the last pose saved before shutdown) with the given 1σ
    /// uncertainties. The state is "not yet localised" until a fix agrees with it; if fixes keep
    /// disagreeing, `reacquire_fixes` consistent ones replace it. A non-finite pose is no prior at
    /// all ([`Self::reset`]); a negative or non-finite σ means "unknown" in that component, and a
    /// zero σ is raised to 0.03 mm / 0.002° so that fixes can still move the estimate.
    pub fn set_prior(&mut self, pose: Pose2, sigma_xy: f64, sigma_theta: f64) {
        if !pose.is_finite() {
            self.reset();
            return;
        }
        let var = |sigma: f64| {
            if sigma.is_finite() && sigma >= 0.0 {
                (sigma * sigma).clamp(MIN_PRIOR_VARIANCE, UNKNOWN_VARIANCE)
            } else {
                UNKNOWN_VARIANCE
            }
        };
        let (vxy, vth) = (var(sigma_xy), var(sigma_theta));
        let pose = Pose2::new(pose.x, pose.y, wrap_angle(pose.theta));
        self.filter = Ekf::new(pose, diag(vxy, vxy, vth));
        self.mode = Mode::Tracking;
        self.ever_localised = false;
        self.last_trusted = None;
        self.candidate.clear();
    }

    /// Forgets the pose: back to "not yet localised" with no prior. Counters are kept.
    pub fn reset(&mut self) {
        self.filter = Ekf::new(Pose2::default(), unknown_covariance());
        self.mode = Mode::Acquiring;
        self.ever_localised = false;
        self.last_trusted = None;
        self.candidate.clear();
        self.settle.reset();
    }

    /// One odometry increment ending at `now` (every Kobuki frame, 50 Hz).
    pub fn predict(&mut self, now: Duration, odom: Odometry) -> OdometryOutcome {
        let dt = self
            .last_predict
            .map_or(Duration::ZERO, |t| now.saturating_sub(t));
        // Time never runs backwards for the filter, even if the caller's clock stutters.
        self.last_predict = Some(self.last_predict.map_or(now, |t| t.max(now)));
        let Odometry { ds, dtheta } = odom;
        let sane = ds.is_finite()
            && dtheta.is_finite()
            && ds.abs() <= self.config.max_odometry_step
            && dtheta.abs() <= std::f64::consts::PI;
        if !sane {
            self.counters.odometry_refused += 1;
            return OdometryOutcome::Refused;
        }
        self.counters.odometry_steps += 1;
        let c = &self.config;
        let dt_s = dt.as_secs_f64();
        let var_ds = c.odom_sigma_ds * c.odom_sigma_ds * ds.abs();
        let var_dtheta = c.odom_sigma_turn * c.odom_sigma_turn * dtheta.abs()
            + c.odom_sigma_slip * c.odom_sigma_slip * ds.abs()
            + c.gyro_random_walk * c.gyro_random_walk * dt_s;
        self.filter.predict(ds, dtheta, var_ds, var_dtheta);
        self.candidate.propagate(ds, dtheta);
        let mid = self.odometry_pose.theta + 0.5 * dtheta;
        self.odometry_pose = Pose2::new(
            self.odometry_pose.x + ds * mid.cos(),
            self.odometry_pose.y + ds * mid.sin(),
            wrap_angle(self.odometry_pose.theta + dtheta),
        );
        self.history.push(now, self.odometry_pose);
        self.velocity = if dt_s > 0.0 {
            (
                (ds / dt_s).clamp(-c.max_speed, c.max_speed),
                (dtheta / dt_s).clamp(-c.max_turn_rate, c.max_turn_rate),
            )
        } else {
            (0.0, 0.0)
        };
        OdometryOutcome::Applied
    }

    /// One StarGazer frame received at `now` (10 Hz).
    pub fn observe(&mut self, now: Duration, obs: &StarGazerObservation) -> FixOutcome {
        self.counters.frames += 1;
        let outcome = self.observe_frame(now, obs);
        let c = &mut self.counters;
        match outcome {
            FixOutcome::Accepted { landmarks } => {
                c.accepted += 1;
                if landmarks == 2 {
                    c.accepted_pairs += 1;
                }
            }
            FixOutcome::Initialising { .. } => c.initialising += 1,
            FixOutcome::Initialised => c.initialised += 1,
            FixOutcome::Reinitialised => c.reinitialised += 1,
            FixOutcome::Rejected(reason) => c.count_rejection(reason),
            FixOutcome::DeadZone => c.dead_zones += 1,
        }
        outcome
    }

    fn observe_frame(&mut self, now: Duration, obs: &StarGazerObservation) -> FixOutcome {
        if let Some(t) = self.last_frame
            && now.saturating_sub(t) > self.config.stream_gap
        {
            self.counters.stream_gaps += 1;
            self.settle.reset();
        }
        self.last_frame = Some(self.last_frame.map_or(now, |t| t.max(now)));
        let sightings = match obs {
            StarGazerObservation::DeadZone => {
                self.settle.reset();
                return FixOutcome::DeadZone;
            }
            StarGazerObservation::Landmarks(s) => s,
        };

        let mut poses: [Option<Pose2>; 2] = [None, None];
        let (mut unknown, mut settling) = (false, false);
        for s in sightings.iter().flatten() {
            if !plausible(s) {
                continue;
            }
            let streak = self.settle.see(s.id);
            let Some(landmark) = self.map.get(s.id) else {
                unknown = true;
                self.counters.unknown_sightings += 1;
                continue;
            };
            if streak <= self.config.settle_frames {
                settling = true;
                continue;
            }
            let p = self.config.geometry.robot_pose(landmark, s);
            if let Some(slot) = poses.iter_mut().find(|p| p.is_none()) {
                *slot = Some(p);
            }
        }
        self.settle.end_frame();

        let (z, landmarks) = match poses {
            [None, None] => {
                let reason = if settling {
                    RejectReason::Settling
                } else if unknown {
                    RejectReason::UnknownId
                } else {
                    RejectReason::Malformed
                };
                return FixOutcome::Rejected(reason);
            }
            [Some(a), None] | [None, Some(a)] => (self.to_present(a, now), 1),
            [Some(a), Some(b)] => {
                let (a, b) = (self.to_present(a, now), self.to_present(b, now));
                if a.distance(b) <= self.config.pair_tolerance_xy
                    && wrap_angle(a.theta - b.theta).abs() <= self.config.pair_tolerance_theta
                {
                    // Both come from one image through one calibration, so their errors are
                    // strongly correlated: the mean is used with the noise of a single fix.
                    let mean = Pose2::new(
                        0.5 * (a.x + b.x),
                        0.5 * (a.y + b.y),
                        mean_angle(a.theta, b.theta),
                    );
                    (mean, 2)
                } else {
                    self.counters.pair_disagreements += 1;
                    if self.mode == Mode::Acquiring {
                        return FixOutcome::Rejected(RejectReason::PairDisagreement);
                    }
                    // Tracking: the one the odometry supports better goes on through the gates.
                    let d2 = |z: Pose2| {
                        self.filter
                            .innovation(z, &self.fix_covariance(z.theta))
                            .map_or(f64::INFINITY, |i| i.mahalanobis2)
                    };
                    (if d2(a) <= d2(b) { a } else { b }, 1)
                }
            }
        };
        let r = self.fix_covariance(z.theta);

        if self.mode == Mode::Acquiring {
            let n = self.candidate.offer(
                z,
                self.config.candidate_tolerance_xy,
                self.config.candidate_tolerance_theta,
            );
            if n >= self.config.init_fixes {
                self.restart(z, r, now);
                return FixOutcome::Initialised;
            }
            return FixOutcome::Initialising { consistent: n };
        }

        let rejection = if !self.speed_gate.allows(self.last_trusted, z, now) {
            Some(RejectReason::Speed)
        } else {
            match self.filter.innovation(z, &r) {
                Some(inn) if inn.mahalanobis2 <= self.config.innovation_gate => {
                    self.filter.update(&inn, &r);
                    None
                }
                _ => Some(RejectReason::Innovation),
            }
        };
        match rejection {
            None => {
                self.last_trusted = Some((z, now));
                self.ever_localised = true;
                self.candidate.clear();
                FixOutcome::Accepted { landmarks }
            }
            Some(reason) => {
                let n = self.candidate.offer(
                    z,
                    self.config.candidate_tolerance_xy,
                    self.config.candidate_tolerance_theta,
                );
                if n >= self.config.reacquire_fixes {
                    self.restart(z, r, now);
                    FixOutcome::Reinitialised
                } else {
                    FixOutcome::Rejected(reason)
                }
            }
        }
    }

    /// The fused pose at `now`, extrapolated from the last odometry by at most
    /// `max_extrapolation`.
    pub fn estimate(&self, now: Duration) -> Estimate {
        let mut pose = self.filter.mean;
        if let Some(t) = self.last_predict {
            let ahead = now.saturating_sub(t).min(self.config.max_extrapolation);
            let dt = ahead.as_secs_f64();
            let (v, w) = self.velocity;
            let mid = pose.theta + 0.5 * w * dt;
            pose = Pose2::new(
                pose.x + v * dt * mid.cos(),
                pose.y + v * dt * mid.sin(),
                wrap_angle(pose.theta + w * dt),
            );
        }
        let since_fix = self.last_trusted.map(|(_, t)| now.saturating_sub(t));
        let state = self.state_at(now);
        let p = &self.filter.cov;
        let position_sigma = max_eigen_2x2(p[0][0], p[0][1], p[1][1]).max(0.0).sqrt();
        let heading_sigma = p[2][2].max(0.0).sqrt();
        let quality = if state == LocalisationState::Localised && position_sigma > 0.0 {
            (self.config.fix_sigma_xy / position_sigma).min(1.0)
        } else if state == LocalisationState::Localised {
            1.0
        } else {
            0.0
        };
        Estimate {
            pose,
            covariance: *p,
            state,
            position_sigma,
            heading_sigma,
            quality,
            since_fix,
        }
    }

    /// Not yet localised / localised / lost at `now`.
    pub fn state_at(&self, now: Duration) -> LocalisationState {
        match self.last_trusted {
            Some((_, t)) if self.ever_localised => {
                if now.saturating_sub(t) > self.config.lost_after {
                    LocalisationState::Lost
                } else {
                    LocalisationState::Localised
                }
            }
            _ => LocalisationState::NotLocalised,
        }
    }

    /// (Re-)starts the filter on fix `z`.
    fn restart(&mut self, z: Pose2, r: Mat3, now: Duration) {
        self.filter = Ekf::new(z, r);
        self.mode = Mode::Tracking;
        self.ever_localised = true;
        self.last_trusted = Some((z, now));
        self.candidate.clear();
    }

    /// Moves a fix that describes the pose `fix_latency` ago forward by the odometry since.
    fn to_present(&self, z: Pose2, now: Duration) -> Pose2 {
        if self.config.fix_latency.is_zero() {
            return z;
        }
        match self.history.at(now.saturating_sub(self.config.fix_latency)) {
            Some(past) => z.compose(past.relative(self.odometry_pose)),
            None => z,
        }
    }

    /// Covariance of a robot-pose fix: the sensor's noise moved through the lever arm (a heading
    /// error of the sensor displaces the derived robot position by |d|·δθ).
    fn fix_covariance(&self, theta: f64) -> Mat3 {
        let (sxy, sth) = (self.config.fix_sigma_xy, self.config.fix_sigma_theta);
        let (a, b) = self.config.geometry.lever_arm_jacobian(theta);
        let j = [[1.0, 0.0, a], [0.0, 1.0, b], [0.0, 0.0, 1.0]];
        congruence(&j, &diag(sxy * sxy, sxy * sxy, sth * sth))
    }
}

fn unknown_covariance() -> Mat3 {
    diag(UNKNOWN_VARIANCE, UNKNOWN_VARIANCE, UNKNOWN_VARIANCE)
}

fn plausible(s: &Sighting) -> bool {
    s.angle_deg.is_finite()
        && s.angle_deg.abs() <= 360.0
        && s.x_cm.is_finite()
        && s.y_cm.is_finite()
        && s.x_cm.abs() <= MAX_SIGHTING_CM
        && s.y_cm.abs() <= MAX_SIGHTING_CM
        && s.z_cm.is_finite()
}
