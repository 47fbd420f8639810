//! Poses, the arena rectangle and its grid of cells (the project's cell contract:
//! `col = floor((x − xmin)/cell_w)`, `row = floor((y − ymin)/cell_h)`, `(0,0)` at `(xmin, ymin)`).

use core::f64::consts::{PI, TAU};
use core::fmt;

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let r = a.rem_euclid(TAU);
    if r > PI { r - TAU } else { r }
}

/// Rotates `(x, y)` by `theta`.
pub fn rotate(theta: f64, x: f64, y: f64) -> (f64, f64) {
    let (s, c) = theta.sin_cos();
    (c * x - s * y, s * x + c * y)
}

/// A planar pose in the world frame: metres and radians (counter-clockwise from +x).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose {
    /// x in metres.
    pub x: f64,
    /// y in metres.
    pub y: f64,
    /// Heading in radians, (−π, π].
    pub theta: f64,
}

impl Pose {
    /// A pose; the heading is wrapped.
    pub fn new(x: f64, y: f64, theta: f64) -> Self {
        Pose {
            x,
            y,
            theta: wrap_angle(theta),
        }
    }

    /// Distance between the positions of two poses.
    pub fn distance_to(&self, x: f64, y: f64) -> f64 {
        (self.x - x).hypot(self.y - y)
    }
}

/// A grid cell `(col, row)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Cell {
    /// Column, from `xmin`.
    pub col: u32,
    /// Row, from `ymin`.
    pub row: u32,
}

impl Cell {
    /// The cell `(col, row)`.
    pub const fn new(col: u32, row: u32) -> Self {
        Cell { col, row }
    }
}

impl fmt::Display for Cell {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "({},{})", self.col, self.row)
    }
}

/// Why an arena or grid was refused.
#[derive(Clone, Debug, PartialEq)]
pub struct GeometryError(pub String);

impl fmt::Display for GeometryError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for GeometryError {}

/// The arena rectangle divided into `nx × ny` cells.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    xmin: f64,
    ymin: f64,
    xmax: f64,
    ymax: f64,
    nx: u32,
    ny: u32,
}

impl Grid {
    /// The arena `[xmin, xmax] × [ymin, ymax]` (metres) in `nx × ny` cells.
    pub fn new(
        xmin: f64,
        ymin: f64,
        xmax: f64,
        ymax: f64,
        nx: u32,
        ny: u32,
    ) -> Result<Self, GeometryError> {
        if ![xmin, ymin, xmax, ymax].iter().all(|v| v.is_finite()) {
            return Err(GeometryError(format!(
                "arena {xmin},{ymin},{xmax},{ymax} has a non-finite bound"
            )));
        }
        if xmax <= xmin || ymax <= ymin {
            return Err(GeometryError(format!(
                "arena {xmin},{ymin},{xmax},{ymax} is empty: need xmin < xmax and ymin < ymax"
            )));
        }
        if nx == 0 || ny == 0 || u64::from(nx) * u64::from(ny) > 1 << 24 {
            return Err(GeometryError(format!(
                "grid {nx}x{ny} must have 1 to 16777216 cells"
            )));
        }
        Ok(Grid {
            xmin,
            ymin,
            xmax,
            ymax,
            nx,
            ny,
        })
    }

    /// Columns.
    pub fn nx(&self) -> u32 {
        self.nx
    }

    /// Rows.
    pub fn ny(&self) -> u32 {
        self.ny
    }

    /// `(xmin, ymin, xmax, ymax)`.
    pub fn bounds(&self) -> (f64, f64, f64, f64) {
        (self.xmin, self.ymin, self.xmax, self.ymax)
    }

    /// Cell width and height in metres.
    pub fn cell_size(&self) -> (f64, f64) {
        (
            (self.xmax - self.xmin) / f64::from(self.nx),
            (self.ymax - self.ymin) / f64::from(self.ny),
        )
    }

    /// The cell containing `(x, y)`; `None` outside the arena. A point on the far edge
    /// (`x == xmax`) belongs to the last column.
    pub fn cell_of(&self, x: f64, y: f64) -> Option<Cell> {
        if !(self.xmin..=self.xmax).contains(&x) || !(self.ymin..=self.ymax).contains(&y) {
            return None;
        }
        let (w, h) = self.cell_size();
        let col = (((x - self.xmin) / w).floor() as u32).min(self.nx - 1);
        let row = (((y - self.ymin) / h).floor() as u32).min(self.ny - 1);
        Some(Cell { col, row })
    }

    /// Whether `cell` is inside the grid.
    pub fn contains(&self, cell: Cell) -> bool {
        cell.col < self.nx && cell.row < self.ny
    }

    /// The rectangle of `cell`: `(x0, y0, x1, y1)`.
    pub fn cell_rect(&self, cell: Cell) -> (f64, f64, f64, f64) {
        let (w, h) = self.cell_size();
        let x0 = self.xmin + w * f64::from(cell.col);
        let y0 = self.ymin + h * f64::from(cell.row);
        (x0, y0, x0 + w, y0 + h)
    }

    /// The centre of `cell`.
    pub fn cell_centre(&self, cell: Cell) -> (f64, f64) {
        let (x0, y0, x1, y1) = self.cell_rect(cell);
        ((x0 + x1) / 2.0, (y0 + y1) / 2.0)
    }

    /// Row-major index of `cell` (callers check [`Grid::contains`]).
    pub(crate) fn index(&self, cell: Cell) -> usize {
        cell.row as usize * self.nx as usize + cell.col as usize
    }

    /// Cells whose rectangles come within `r` of `(x, y)` (clipped to the grid).
    pub(crate) fn cells_near(&self, x: f64, y: f64, r: f64) -> impl Iterator<Item = Cell> {
        let (w, h) = self.cell_size();
        let clip = |v: f64, n: u32| -> u32 {
            if v <= 0.0 {
                0
            } else {
                (v.floor() as u64).min(u64::from(n - 1)) as u32
            }
        };
        let c0 = clip((x - r - self.xmin) / w, self.nx);
        let c1 = clip((x + r - self.xmin) / w, self.nx);
        let r0 = clip((y - r - self.ymin) / h, self.ny);
        let r1 = clip((y + r - self.ymin) / h, self.ny);
        (r0..=r1).flat_map(move |row| (c0..=c1).map(move |col| Cell { col, row }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_follow_the_contract() {
        let g = Grid::new(-1.0, 0.0, 3.0, 2.0, 4, 2).unwrap();
        assert_eq!(g.cell_size(), (1.0, 1.0));
        assert_eq!(g.cell_of(-1.0, 0.0), Some(Cell::new(0, 0)));
        assert_eq!(g.cell_of(0.5, 1.5), Some(Cell::new(1, 1)));
        assert_eq!(g.cell_of(3.0, 2.0), Some(Cell::new(3, 1)));
        assert_eq!(g.cell_of(3.01, 1.0), None);
        assert_eq!(g.cell_rect(Cell::new(2, 1)), (1.0, 1.0, 2.0, 2.0));
        assert_eq!(g.cell_centre(Cell::new(0, 0)), (-0.5, 0.5));
        let near: Vec<_> = g.cells_near(0.5, 0.5, 0.6).collect();
        assert_eq!(near.len(), 6, "{near:?}");
        assert!(Grid::new(0.0, 0.0, 0.0, 1.0, 1, 1).is_err());
        assert!(Grid::new(0.0, 0.0, 1.0, 1.0, 0, 1).is_err());
        assert!(Grid::new(0.0, f64::NAN, 1.0, 1.0, 1, 1).is_err());
    }

    #[test]
    fn wrap_and_rotate() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        let (x, y) = rotate(PI / 2.0, 1.0, 0.0);
        assert!(x.abs() < 1e-12 && (y - 1.0).abs() < 1e-12);
    }
}
