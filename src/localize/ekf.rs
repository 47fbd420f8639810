//! A three-state extended Kalman filter (x, y, θ) for a differential-drive base: odometry
//! increments predict, full-pose fixes correct.

use super::geometry::{
    IDENTITY, Mat3, Pose2, Vec3, add, congruence, diag, dot, inverse, mul, mul_vec, sub,
    symmetrize, wrap_angle,
};

/// Variances are capped here: beyond a kilometre (or a full turn) the number carries no
/// information, and the cap keeps every later product finite whatever the inputs.
const MAX_POSITION_VARIANCE: f64 = 1.0e6;
const MAX_HEADING_VARIANCE: f64 = std::f64::consts::PI * std::f64::consts::PI;
/// Added to the diagonal on every prediction so the covariance stays positive definite even when
/// the robot stands still with a perfect gyro.
const VARIANCE_FLOOR: f64 = 1.0e-12;

#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Ekf {
    pub mean: Pose2,
    pub cov: Mat3,
}

/// The innovation of a fix against the filter: residual, its covariance inverse and the squared
/// Mahalanobis distance.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Innovation {
    residual: Vec3,
    s_inv: Mat3,
    pub mahalanobis2: f64,
}

impl Ekf {
    pub fn new(mean: Pose2, cov: Mat3) -> Self {
        let mut f = Self { mean, cov };
        f.sanitize();
        f
    }

    /// Moves the state by `ds` along the mid-step heading and turns it by `dtheta`; `var_ds`,
    /// `var_dtheta` are the variances of the increment. The mid-step heading makes the update
    /// exact for arcs of constant curvature to second order, where the heading from before the
    /// step (as the official Kobuki driver does) is first order.
    pub fn predict(&mut self, ds: f64, dtheta: f64, var_ds: f64, var_dtheta: f64) {
        let mid = self.mean.theta + 0.5 * dtheta;
        let (s, c) = mid.sin_cos();
        self.mean = Pose2::new(
            self.mean.x + ds * c,
            self.mean.y + ds * s,
            wrap_angle(self.mean.theta + dtheta),
        );
        let f = [[1.0, 0.0, -ds * s], [0.0, 1.0, ds * c], [0.0, 0.0, 1.0]];
        // Noise of (ds, dθ) mapped into the state: G · diag(var_ds, var_dθ) · Gᵀ with
        // G = [[c, −ds·s/2], [s, ds·c/2], [0, 1]].
        let (g0, g1) = ([c, s, 0.0], [-0.5 * ds * s, 0.5 * ds * c, 1.0]);
        let mut q = [[0.0; 3]; 3];
        for (i, row) in q.iter_mut().enumerate() {
            for (j, cell) in row.iter_mut().enumerate() {
                *cell = g0[i] * g0[j] * var_ds + g1[i] * g1[j] * var_dtheta;
            }
        }
        self.cov = add(&congruence(&f, &self.cov), &q);
        for k in 0..3 {
            self.cov[k][k] += VARIANCE_FLOOR;
        }
        self.sanitize();
    }

    /// Residual of a full-pose fix `z` with covariance `r` (heading wrapped).
    pub fn innovation(&self, z: Pose2, r: &Mat3) -> Option<Innovation> {
        let residual = [
            z.x - self.mean.x,
            z.y - self.mean.y,
            wrap_angle(z.theta - self.mean.theta),
        ];
        let s_inv = inverse(&add(&self.cov, r))?;
        let mahalanobis2 = dot(&residual, &mul_vec(&s_inv, &residual));
        mahalanobis2.is_finite().then_some(Innovation {
            residual,
            s_inv,
            mahalanobis2,
        })
    }

    /// Applies a fix (H = I). Joseph form, so the covariance stays symmetric positive definite.
    pub fn update(&mut self, inn: &Innovation, r: &Mat3) {
        let k = mul(&self.cov, &inn.s_inv);
        let dx = mul_vec(&k, &inn.residual);
        self.mean = Pose2::new(
            self.mean.x + dx[0],
            self.mean.y + dx[1],
            wrap_angle(self.mean.theta + dx[2]),
        );
        let i_k = sub(&IDENTITY, &k);
        self.cov = add(&congruence(&i_k, &self.cov), &congruence(&k, r));
        self.sanitize();
    }

    /// Symmetrises and caps the covariance; a non-finite state (which the input checks should make
    /// impossible) is replaced by a maximally uncertain one rather than propagated.
    fn sanitize(&mut self) {
        symmetrize(&mut self.cov);
        let caps = [
            MAX_POSITION_VARIANCE,
            MAX_POSITION_VARIANCE,
            MAX_HEADING_VARIANCE,
        ];
        let finite = self.mean.is_finite() && self.cov.iter().flatten().all(|v| v.is_finite());
        if !finite {
            if !self.mean.is_finite() {
                self.mean = Pose2::default();
            }
            self.cov = diag(caps[0], caps[1], caps[2]);
            return;
        }
        for (k, cap) in caps.iter().enumerate() {
            // Finite here (checked above), so a plain comparison is exact.
            if self.cov[k][k] > *cap {
                // Scale the row and column so correlations are kept while the variance is capped.
                let scale = (cap / self.cov[k][k]).sqrt();
                for j in 0..3 {
                    self.cov[k][j] *= scale;
                    self.cov[j][k] *= scale;
                }
                // Exactly the cap: the scale's rounding must not leave it a hair above.
                self.cov[k][k] = *cap;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_drive_grows_the_lateral_variance_with_heading_uncertainty() {
        let mut f = Ekf::new(Pose2::default(), diag(0.0, 0.0, 0.01));
        f.predict(1.0, 0.0, 0.0, 0.0);
        assert!((f.mean.x - 1.0).abs() < 1e-12);
        // A heading σ of 0.1 rad over 1 m: lateral σ 0.1 m, correlated with the heading.
        assert!((f.cov[1][1] - 0.01).abs() < 1e-9);
        assert!((f.cov[1][2] - 0.01).abs() < 1e-9);
        assert!(f.cov[0][0] < 1e-9);
    }

    #[test]
    fn arc_is_integrated_at_the_mid_heading() {
        // A quarter circle of radius 1 in one step: the chord ends at (1, 1).
        let mut f = Ekf::new(Pose2::default(), diag(0.0, 0.0, 0.0));
        let chord = std::f64::consts::SQRT_2;
        f.predict(chord, std::f64::consts::FRAC_PI_2, 0.0, 0.0);
        assert!((f.mean.x - 1.0).abs() < 1e-12 && (f.mean.y - 1.0).abs() < 1e-12);
    }

    #[test]
    fn update_with_equal_variances_meets_halfway_across_the_wrap() {
        let mut f = Ekf::new(Pose2::new(0.0, 0.0, 3.1), diag(1.0, 1.0, 1.0));
        let r = diag(1.0, 1.0, 1.0);
        let z = Pose2::new(2.0, 0.0, -3.1);
        let inn = f.innovation(z, &r).unwrap();
        f.update(&inn, &r);
        assert!((f.mean.x - 1.0).abs() < 1e-12);
        // Halfway between 3.1 and −3.1 the short way is ±π, not 0.
        assert!((f.mean.theta.abs() - std::f64::consts::PI).abs() < 1e-9);
        assert!((f.cov[0][0] - 0.5).abs() < 1e-12);
    }

    #[test]
    fn huge_variances_are_capped_not_propagated_as_infinity() {
        let mut f = Ekf::new(Pose2::default(), diag(1e300, 1e300, 1e300));
        f.predict(1.0, 1.0, 1e300, 1e300);
        assert!(f.cov.iter().flatten().all(|v| v.is_finite()));
        assert!(f.cov[0][0] <= MAX_POSITION_VARIANCE);
        assert!(f.cov[2][2] <= MAX_HEADING_VARIANCE);
    }
}
