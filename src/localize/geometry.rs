//! Planar poses, angle wrapping and the 3×3 matrix arithmetic the filter needs.
//!
//! Hand-written rather than pulled from a linear-algebra crate: the filter only ever needs 3×3
//! products, a 3×3 inverse and a 2×2 eigenvalue, and fixed-size arrays keep every update on the
//! stack.

use std::f64::consts::{PI, TAU};

/// A pose in the plane: position in metres, heading in radians (counter-clockwise from +x).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose2 {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
}

impl Pose2 {
    pub const fn new(x: f64, y: f64, theta: f64) -> Self {
        Self { x, y, theta }
    }

    /// `self ⊕ local`: the pose reached by applying `local` (expressed in `self`'s frame).
    pub fn compose(self, local: Pose2) -> Pose2 {
        let (dx, dy) = rotate(self.theta, local.x, local.y);
        Pose2::new(
            self.x + dx,
            self.y + dy,
            wrap_angle(self.theta + local.theta),
        )
    }

    /// `self⁻¹ ⊕ other`: `other` expressed in `self`'s frame.
    pub fn relative(self, other: Pose2) -> Pose2 {
        let (dx, dy) = rotate(-self.theta, other.x - self.x, other.y - self.y);
        Pose2::new(dx, dy, wrap_angle(other.theta - self.theta))
    }

    /// Euclidean distance between the positions.
    pub fn distance(self, other: Pose2) -> f64 {
        (self.x - other.x).hypot(self.y - other.y)
    }

    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.theta.is_finite()
    }
}

/// Wraps an angle into (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    if a > -PI && a <= PI {
        return a;
    }
    let w = (a + PI).rem_euclid(TAU) - PI;
    // rem_euclid maps onto [−π, π); the contract is (−π, π].
    if w <= -PI { w + TAU } else { w }
}

/// Rotates the vector (x, y) by `theta`.
pub fn rotate(theta: f64, x: f64, y: f64) -> (f64, f64) {
    let (s, c) = theta.sin_cos();
    (c * x - s * y, s * x + c * y)
}

/// Circular mean of two angles (the bisector of the shorter arc).
pub fn mean_angle(a: f64, b: f64) -> f64 {
    wrap_angle(a + wrap_angle(b - a) / 2.0)
}

pub type Mat3 = [[f64; 3]; 3];
pub type Vec3 = [f64; 3];

pub const IDENTITY: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

pub fn diag(a: f64, b: f64, c: f64) -> Mat3 {
    [[a, 0.0, 0.0], [0.0, b, 0.0], [0.0, 0.0, c]]
}

pub fn mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut r = [[0.0; 3]; 3];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, cell) in row.iter_mut().enumerate() {
            *cell = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    r
}

pub fn transpose(a: &Mat3) -> Mat3 {
    let mut r = [[0.0; 3]; 3];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, cell) in row.iter_mut().enumerate() {
            *cell = a[j][i];
        }
    }
    r
}

pub fn add(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut r = *a;
    for (i, row) in r.iter_mut().enumerate() {
        for (j, cell) in row.iter_mut().enumerate() {
            *cell += b[i][j];
        }
    }
    r
}

pub fn sub(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut r = *a;
    for (i, row) in r.iter_mut().enumerate() {
        for (j, cell) in row.iter_mut().enumerate() {
            *cell -= b[i][j];
        }
    }
    r
}

/// `a · b · aᵀ`, the congruence used to move a covariance through a linear map.
pub fn congruence(a: &Mat3, b: &Mat3) -> Mat3 {
    mul(&mul(a, b), &transpose(a))
}

pub fn mul_vec(a: &Mat3, v: &Vec3) -> Vec3 {
    [
        a[0][0] * v[0] + a[0][1] * v[1] + a[0][2] * v[2],
        a[1][0] * v[0] + a[1][1] * v[1] + a[1][2] * v[2],
        a[2][0] * v[0] + a[2][1] * v[1] + a[2][2] * v[2],
    ]
}

pub fn dot(a: &Vec3, b: &Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Averages the off-diagonal pairs so rounding cannot make a covariance drift asymmetric.
#[allow(clippy::needless_range_loop)] // (i, j) and (j, i) are visited together: indices are clearer
pub fn symmetrize(a: &mut Mat3) {
    for i in 0..3 {
        for j in (i + 1)..3 {
            let m = 0.5 * (a[i][j] + a[j][i]);
            a[i][j] = m;
            a[j][i] = m;
        }
    }
}

/// Inverse by the adjugate; `None` when the matrix is singular or not finite.
pub fn inverse(a: &Mat3) -> Option<Mat3> {
    let c00 = a[1][1] * a[2][2] - a[1][2] * a[2][1];
    let c01 = a[1][2] * a[2][0] - a[1][0] * a[2][2];
    let c02 = a[1][0] * a[2][1] - a[1][1] * a[2][0];
    let det = a[0][0] * c00 + a[0][1] * c01 + a[0][2] * c02;
    if !det.is_finite() || det.abs() < f64::MIN_POSITIVE {
        return None;
    }
    let inv = 1.0 / det;
    let r = [
        [
            c00 * inv,
            (a[0][2] * a[2][1] - a[0][1] * a[2][2]) * inv,
            (a[0][1] * a[1][2] - a[0][2] * a[1][1]) * inv,
        ],
        [
            c01 * inv,
            (a[0][0] * a[2][2] - a[0][2] * a[2][0]) * inv,
            (a[0][2] * a[1][0] - a[0][0] * a[1][2]) * inv,
        ],
        [
            c02 * inv,
            (a[0][1] * a[2][0] - a[0][0] * a[2][1]) * inv,
            (a[0][0] * a[1][1] - a[0][1] * a[1][0]) * inv,
        ],
    ];
    r.iter().flatten().all(|v| v.is_finite()).then_some(r)
}

/// Largest eigenvalue of the symmetric 2×2 block `[[a, b], [b, c]]`.
pub fn max_eigen_2x2(a: f64, b: f64, c: f64) -> f64 {
    let mid = 0.5 * (a + c);
    let half = 0.5 * (a - c);
    mid + (half * half + b * b).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_covers_the_half_open_interval() {
        assert_eq!(wrap_angle(PI), PI);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-9);
        assert!((wrap_angle(TAU + 0.5) - 0.5).abs() < 1e-12);
        assert!((wrap_angle(-TAU - 0.5) + 0.5).abs() < 1e-12);
        let w = wrap_angle(1e300);
        assert!(w > -PI && w <= PI);
    }

    #[test]
    fn compose_and_relative_are_inverse() {
        let a = Pose2::new(1.0, -2.0, 2.5);
        let b = Pose2::new(-0.3, 4.0, -2.9);
        let r = a.relative(b);
        let back = a.compose(r);
        assert!(back.distance(b) < 1e-12);
        assert!(wrap_angle(back.theta - b.theta).abs() < 1e-12);
    }

    #[test]
    fn mean_angle_takes_the_short_arc_across_the_wrap() {
        let m = mean_angle(PI - 0.1, -PI + 0.1);
        assert!((m.abs() - PI).abs() < 1e-12, "{m}");
        assert!((mean_angle(0.2, 0.4) - 0.3).abs() < 1e-12);
    }

    #[test]
    fn inverse_times_matrix_is_identity() {
        let a = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];
        let inv = inverse(&a).unwrap();
        let p = mul(&a, &inv);
        for (i, row) in p.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((v - want).abs() < 1e-12);
            }
        }
        assert!(inverse(&[[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 1.0]]).is_none());
    }

    #[test]
    fn eigenvalue_of_a_rotated_ellipse() {
        // diag(4, 1) rotated by 30°: the largest eigenvalue stays 4.
        let (s, c) = (PI / 6.0).sin_cos();
        let a = 4.0 * c * c + s * s;
        let b = (4.0 - 1.0) * s * c;
        let cc = 4.0 * s * s + c * c;
        assert!((max_eigen_2x2(a, b, cc) - 4.0).abs() < 1e-12);
    }
}
