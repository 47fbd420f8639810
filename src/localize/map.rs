//! The landmark map: StarGazer landmark ID → world pose of that landmark in the arena frame.
//!
//! Built once from configuration (allocation happens here, never per frame); lookups are a binary
//! search over a sorted table.

use std::fmt;

use super::geometry::{Pose2, wrap_angle};

/// Coordinates beyond this (metres) are refused: no indoor arena is 10 km wide, and the bound keeps
/// every later product finite.
const MAX_COORDINATE_M: f64 = 10_000.0;

/// One landmark as configured: its ID and the world pose of its own coordinate frame (the frame in
/// which the StarGazer reports x, y and the angle). `x`, `y` in metres, `yaw` in radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LandmarkEntry {
    pub id: u32,
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
}

/// Why a map was refused. Every variant names the entry (its position in the input, 0-based, and
/// its ID) so the configuration loader can point at the offending line.
#[derive(Debug, Clone, PartialEq)]
pub enum MapError {
    /// No landmarks: nothing could ever be localised.
    Empty,
    /// The same ID appears twice.
    DuplicateId {
        id: u32,
        first_index: usize,
        second_index: usize,
    },
    /// A coordinate is NaN, infinite or absurdly large.
    BadValue {
        id: u32,
        index: usize,
        field: &'static str,
        value: f64,
    },
}

impl fmt::Display for MapError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MapError::Empty => write!(
                f,
                "the landmark map is empty: configure at least one landmark"
            ),
            MapError::DuplicateId {
                id,
                first_index,
                second_index,
            } => write!(
                f,
                "landmark ID {id} is configured twice (entries {first_index} and {second_index})"
            ),
            MapError::BadValue {
                id,
                index,
                field,
                value,
            } => write!(
                f,
                "landmark ID {id} (entry {index}): `{field}` = {value} is not a finite value within ±{MAX_COORDINATE_M} m"
            ),
        }
    }
}

impl std::error::Error for MapError {}

/// ID → landmark world pose.
#[derive(Debug, Clone, PartialEq)]
pub struct LandmarkMap {
    /// Sorted by ID, IDs unique.
    entries: Vec<(u32, Pose2)>,
}

impl LandmarkMap {
    /// Validates and builds the map. Yaw is wrapped into (−π, π].
    pub fn new(entries: &[LandmarkEntry]) -> Result<Self, MapError> {
        if entries.is_empty() {
            return Err(MapError::Empty);
        }
        let mut table: Vec<(u32, usize, Pose2)> = Vec::with_capacity(entries.len());
        for (index, e) in entries.iter().enumerate() {
            for (field, value, bound) in [
                ("x", e.x, MAX_COORDINATE_M),
                ("y", e.y, MAX_COORDINATE_M),
                // Yaw is wrapped, so any finite value is meaningful; the bound only refuses
                // values whose wrap would have lost all precision.
                ("yaw", e.yaw, 1e6),
            ] {
                if !value.is_finite() || value.abs() > bound {
                    return Err(MapError::BadValue {
                        id: e.id,
                        index,
                        field,
                        value,
                    });
                }
            }
            table.push((e.id, index, Pose2::new(e.x, e.y, wrap_angle(e.yaw))));
        }
        // A stable sort keeps input order among equal IDs, so the error names the first two.
        table.sort_by_key(|&(id, index, _)| (id, index));
        for w in table.windows(2) {
            if w[0].0 == w[1].0 {
                return Err(MapError::DuplicateId {
                    id: w[0].0,
                    first_index: w[0].1,
                    second_index: w[1].1,
                });
            }
        }
        Ok(Self {
            entries: table.into_iter().map(|(id, _, p)| (id, p)).collect(),
        })
    }

    /// World pose of landmark `id`, if it is mapped.
    pub fn get(&self, id: u32) -> Option<Pose2> {
        self.entries
            .binary_search_by_key(&id, |&(i, _)| i)
            .ok()
            .map(|k| self.entries[k].1)
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// All landmarks, sorted by ID.
    pub fn iter(&self) -> impl Iterator<Item = (u32, Pose2)> + '_ {
        self.entries.iter().copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn e(id: u32, x: f64, y: f64, yaw: f64) -> LandmarkEntry {
        LandmarkEntry { id, x, y, yaw }
    }

    #[test]
    fn lookup_finds_every_entry_and_nothing_else() {
        let m = LandmarkMap::new(&[
            e(370, 1.0, 2.0, 0.1),
            e(48, 0.0, 0.0, 0.0),
            e(4610, -1.0, 3.0, 7.0),
        ])
        .unwrap();
        assert_eq!(m.len(), 3);
        assert_eq!(m.get(48), Some(Pose2::new(0.0, 0.0, 0.0)));
        assert_eq!(m.get(370), Some(Pose2::new(1.0, 2.0, 0.1)));
        let yaw = m.get(4610).unwrap().theta;
        assert!((yaw - wrap_angle(7.0)).abs() < 1e-12);
        assert_eq!(m.get(49), None);
        assert_eq!(
            m.iter().map(|(id, _)| id).collect::<Vec<_>>(),
            vec![48, 370, 4610]
        );
    }

    #[test]
    fn duplicate_ids_are_refused_naming_both_entries() {
        let err = LandmarkMap::new(&[
            e(5, 0.0, 0.0, 0.0),
            e(7, 1.0, 0.0, 0.0),
            e(5, 2.0, 0.0, 0.0),
        ])
        .unwrap_err();
        assert_eq!(
            err,
            MapError::DuplicateId {
                id: 5,
                first_index: 0,
                second_index: 2
            }
        );
        assert!(err.to_string().contains("ID 5"));
        assert!(err.to_string().contains("entries 0 and 2"));
    }

    #[test]
    fn non_finite_and_empty_maps_are_refused() {
        assert_eq!(LandmarkMap::new(&[]).unwrap_err(), MapError::Empty);
        let err = LandmarkMap::new(&[e(1, 0.0, f64::NAN, 0.0)]).unwrap_err();
        assert!(matches!(
            err,
            MapError::BadValue {
                id: 1,
                index: 0,
                field: "y",
                ..
            }
        ));
        let err = LandmarkMap::new(&[e(1, 0.0, 0.0, 0.0), e(2, 2e4, 0.0, 0.0)]).unwrap_err();
        assert!(matches!(
            err,
            MapError::BadValue {
                id: 2,
                index: 1,
                field: "x",
                ..
            }
        ));
        assert!(err.to_string().contains("`x`"));
    }
}
