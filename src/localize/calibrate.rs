//! Calibrating the StarGazer mount from recorded sensor poses (offline, not on the control path).
//!
//! - **Lever arm**: spin the robot in place about one turn. The sensor position traces
//!   `p_s = c + R(θ_s)·e`, with c the rotation centre and e the lever arm in the *sensor* frame —
//!   linear in (c, e), so a least-squares fit gives both. The lever arm in the robot frame is
//!   `d = R(δ)·e` for mount yaw δ.
//! - **Mount yaw**: drive straight forward. The robot's heading is the direction of travel, so
//!   δ is the mean of `θ_s − direction`.
//!
//! Feed sensor poses, i.e. [`SensorGeometry::sensor_pose`] of each sighting (the mount is not
//! applied there).
//!
//! [`SensorGeometry::sensor_pose`]: super::sensor::SensorGeometry::sensor_pose

use std::fmt;

use super::geometry::{Pose2, rotate, wrap_angle};
use super::sensor::Mount;

/// Why a calibration could not be computed.
#[derive(Debug, Clone, PartialEq)]
pub enum CalibrationError {
    TooFewSamples {
        needed: usize,
        got: usize,
    },
    /// Sample `index` has a NaN or infinite value.
    NonFinite {
        index: usize,
    },
    /// The headings do not spread enough to separate the centre from the lever arm (turn at least
    /// a quarter, better a full turn). `resultant` is the mean resultant length of the headings
    /// (1 = all the same, 0 = evenly spread).
    TooLittleRotation {
        resultant: f64,
    },
    /// The straight drive was shorter than `needed_m`.
    TooShortDrive {
        travelled_m: f64,
        needed_m: f64,
    },
}

impl fmt::Display for CalibrationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::TooFewSamples { needed, got } => {
                write!(f, "calibration needs at least {needed} samples, got {got}")
            }
            Self::NonFinite { index } => write!(f, "calibration sample {index} is not finite"),
            Self::TooLittleRotation { resultant } => write!(
                f,
                "the robot did not turn enough to fit the lever arm (heading resultant {resultant:.2}, need < 0.9): spin in place a full turn"
            ),
            Self::TooShortDrive {
                travelled_m,
                needed_m,
            } => write!(
                f,
                "the straight drive covered {travelled_m:.2} m, need at least {needed_m:.2} m"
            ),
        }
    }
}

impl std::error::Error for CalibrationError {}

/// Result of [`fit_lever_arm`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeverArmFit {
    /// Rotation centre (world frame, m).
    pub centre: (f64, f64),
    /// Lever arm in the sensor frame (m).
    pub lever_in_sensor_frame: (f64, f64),
    /// |lever arm|: the radius of the "small loops".
    pub radius: f64,
    /// RMS of the fit residuals (m): a large value means the robot did not turn about one point
    /// (wheel slip) or the sensor is tilted.
    pub rms_residual: f64,
}

impl LeverArmFit {
    /// The mount for a known mount yaw (from [`fit_mount_yaw`], or 0 if the sensor is aligned).
    pub fn mount(&self, mount_yaw: f64) -> Mount {
        let (dx, dy) = rotate(
            mount_yaw,
            self.lever_in_sensor_frame.0,
            self.lever_in_sensor_frame.1,
        );
        Mount {
            dx,
            dy,
            yaw: wrap_angle(mount_yaw),
        }
    }
}

fn check_finite(samples: &[Pose2], needed: usize) -> Result<(), CalibrationError> {
    if samples.len() < needed {
        return Err(CalibrationError::TooFewSamples {
            needed,
            got: samples.len(),
        });
    }
    match samples.iter().position(|p| !p.is_finite()) {
        Some(index) => Err(CalibrationError::NonFinite { index }),
        None => Ok(()),
    }
}

/// Fits rotation centre and lever arm to sensor poses recorded while spinning in place.
pub fn fit_lever_arm(samples: &[Pose2]) -> Result<LeverArmFit, CalibrationError> {
    check_finite(samples, 8)?;
    let n = samples.len() as f64;
    let (sc, ss) = samples.iter().fold((0.0, 0.0), |(c, s), p| {
        (c + p.theta.cos(), s + p.theta.sin())
    });
    let resultant = sc.hypot(ss) / n;
    if resultant >= 0.9 {
        return Err(CalibrationError::TooLittleRotation { resultant });
    }
    // Normal equations of the rows  x = cx + cosθ·ex − sinθ·ey,  y = cy + sinθ·ex + cosθ·ey.
    let mut ata = [[0.0f64; 4]; 4];
    let mut atb = [0.0f64; 4];
    for p in samples {
        let (s, c) = p.theta.sin_cos();
        for (row, b) in [([1.0, 0.0, c, -s], p.x), ([0.0, 1.0, s, c], p.y)] {
            for i in 0..4 {
                atb[i] += row[i] * b;
                for j in 0..4 {
                    ata[i][j] += row[i] * row[j];
                }
            }
        }
    }
    let Some(u) = solve4(ata, atb) else {
        return Err(CalibrationError::TooLittleRotation { resultant });
    };
    let sq: f64 = samples
        .iter()
        .map(|p| {
            let (rx, ry) = rotate(p.theta, u[2], u[3]);
            (p.x - u[0] - rx).powi(2) + (p.y - u[1] - ry).powi(2)
        })
        .sum();
    Ok(LeverArmFit {
        centre: (u[0], u[1]),
        lever_in_sensor_frame: (u[2], u[3]),
        radius: u[2].hypot(u[3]),
        rms_residual: (sq / n).sqrt(),
    })
}

/// Result of [`fit_mount_yaw`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MountYawFit {
    /// Mount yaw δ (rad): sensor heading minus robot heading.
    pub yaw: f64,
    /// Direction of travel (rad, world frame).
    pub direction: f64,
    /// Standard deviation of θ_s − direction over the samples (rad).
    pub spread: f64,
}

/// Fits the mount yaw to sensor poses recorded while driving straight forward at least `min_travel`
/// metres (0.5 m or more is sensible).
pub fn fit_mount_yaw(samples: &[Pose2], min_travel: f64) -> Result<MountYawFit, CalibrationError> {
    check_finite(samples, 2)?;
    let (first, last) = (samples[0], samples[samples.len() - 1]);
    let travelled_m = first.distance(last);
    if travelled_m < min_travel || min_travel.is_nan() {
        return Err(CalibrationError::TooShortDrive {
            travelled_m,
            needed_m: min_travel,
        });
    }
    // Principal axis of the positions, oriented from first to last sample.
    let n = samples.len() as f64;
    let (mx, my) = samples
        .iter()
        .fold((0.0, 0.0), |(x, y), p| (x + p.x / n, y + p.y / n));
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in samples {
        let (dx, dy) = (p.x - mx, p.y - my);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let mut direction = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let (ux, uy) = (direction.cos(), direction.sin());
    if ux * (last.x - first.x) + uy * (last.y - first.y) < 0.0 {
        direction = wrap_angle(direction + std::f64::consts::PI);
    }
    let (sc, ss) = samples.iter().fold((0.0, 0.0), |(c, s), p| {
        let d = wrap_angle(p.theta - direction);
        (c + d.cos(), s + d.sin())
    });
    let yaw = ss.atan2(sc);
    let var = samples
        .iter()
        .map(|p| wrap_angle(p.theta - direction - yaw).powi(2))
        .sum::<f64>()
        / n;
    Ok(MountYawFit {
        yaw,
        direction,
        spread: var.sqrt(),
    })
}

/// Gaussian elimination with partial pivoting; `None` when singular.
fn solve4(mut a: [[f64; 4]; 4], mut b: [f64; 4]) -> Option<[f64; 4]> {
    let scale = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    for col in 0..4 {
        let pivot = (col..4).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[pivot][col].abs() <= scale * 1e-12 {
            return None;
        }
        a.swap(col, pivot);
        b.swap(col, pivot);
        for row in (col + 1)..4 {
            let pivot_row = a[col];
            let f = a[row][col] / pivot_row[col];
            for (v, p) in a[row].iter_mut().zip(pivot_row).skip(col) {
                *v -= f * p;
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; 4];
    for row in (0..4).rev() {
        let rest: f64 = ((row + 1)..4).map(|k| a[row][k] * x[k]).sum();
        x[row] = (b[row] - rest) / a[row][row];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::localize::sensor::SensorGeometry;

    fn geometry(dx: f64, dy: f64, yaw: f64) -> SensorGeometry {
        SensorGeometry {
            mount: Mount { dx, dy, yaw },
            ..SensorGeometry::default()
        }
    }

    #[test]
    fn spin_in_place_recovers_centre_and_lever_arm() {
        let g = geometry(0.08, -0.03, 0.2);
        let samples: Vec<Pose2> = (0..72)
            .map(|k| {
                let theta = wrap_angle(f64::from(k) * 5f64.to_radians());
                g.sensor_from_robot(Pose2::new(1.5, -0.7, theta))
            })
            .collect();
        let fit = fit_lever_arm(&samples).unwrap();
        assert!((fit.centre.0 - 1.5).abs() < 1e-9 && (fit.centre.1 + 0.7).abs() < 1e-9);
        assert!((fit.radius - 0.08f64.hypot(0.03)).abs() < 1e-9);
        assert!(fit.rms_residual < 1e-9);
        let m = fit.mount(0.2);
        assert!((m.dx - 0.08).abs() < 1e-9 && (m.dy + 0.03).abs() < 1e-9);
    }

    #[test]
    fn spin_fit_refuses_a_robot_that_did_not_turn() {
        let samples = vec![Pose2::new(0.0, 0.0, 0.3); 20];
        assert!(matches!(
            fit_lever_arm(&samples),
            Err(CalibrationError::TooLittleRotation { .. })
        ));
        assert!(matches!(
            fit_lever_arm(&samples[..3]),
            Err(CalibrationError::TooFewSamples { needed: 8, got: 3 })
        ));
        let mut bad = vec![Pose2::new(0.0, 0.0, 0.0); 10];
        bad[4].x = f64::NAN;
        assert_eq!(
            fit_lever_arm(&bad),
            Err(CalibrationError::NonFinite { index: 4 })
        );
    }

    #[test]
    fn straight_drive_recovers_mount_yaw() {
        let g = geometry(0.05, 0.0, -0.15);
        let heading: f64 = 2.8; // close to ±π, to exercise the wrap
        let samples: Vec<Pose2> = (0..30)
            .map(|k| {
                let s = 0.05 * f64::from(k);
                g.sensor_from_robot(Pose2::new(s * heading.cos(), s * heading.sin(), heading))
            })
            .collect();
        let fit = fit_mount_yaw(&samples, 0.5).unwrap();
        assert!((fit.yaw + 0.15).abs() < 1e-9, "{fit:?}");
        assert!(wrap_angle(fit.direction - heading).abs() < 1e-9);
        assert!(fit.spread < 1e-9);
        assert!(matches!(
            fit_mount_yaw(&samples[..5], 0.5),
            Err(CalibrationError::TooShortDrive { .. })
        ));
    }
}
