//! The inputs of localisation, in the units the devices report them.
//!
//! Deliberately small and independent of the codecs: the daemon converts decoded frames into these.

use super::geometry::wrap_angle;

/// One landmark as the StarGazer reports it: the landmark ID, the angle in degrees and the sensor
/// position x, y in centimetres in that landmark's frame, z (the landmark height above the sensor)
/// in centimetres. Field names follow the `apprentice decode` JSON.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sighting {
    pub id: u32,
    pub angle_deg: f64,
    pub x_cm: f64,
    pub y_cm: f64,
    pub z_cm: f64,
}

/// One StarGazer result frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StarGazerObservation {
    /// A position result with one or two landmarks (the two-ID firmware reports up to two, each
    /// giving the sensor pose independently).
    Landmarks([Option<Sighting>; 2]),
    /// `~*DeadZone`: no landmark in view.
    DeadZone,
}

impl StarGazerObservation {
    pub fn one(s: Sighting) -> Self {
        Self::Landmarks([Some(s), None])
    }

    pub fn two(a: Sighting, b: Sighting) -> Self {
        Self::Landmarks([Some(a), Some(b)])
    }
}

/// One odometry increment: distance travelled by the base centre `ds` (metres, positive forward)
/// and heading change `dtheta` (radians, counter-clockwise) since the previous increment.
///
/// On a Kobuki `ds` is the mean of the wheel distances; `dtheta` should come from the gyro heading
/// (see [`Odometry::from_headings`]), which is far better than the encoder difference.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Odometry {
    pub ds: f64,
    pub dtheta: f64,
}

impl Odometry {
    pub const fn new(ds: f64, dtheta: f64) -> Self {
        Self { ds, dtheta }
    }

    /// An increment from two consecutive absolute headings (e.g. the Kobuki inertial angle),
    /// taking the short way across ±π.
    pub fn from_headings(ds: f64, previous_heading: f64, heading: f64) -> Self {
        Self {
            ds,
            dtheta: wrap_angle(heading - previous_heading),
        }
    }
}
