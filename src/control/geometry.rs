//! Cells and the arena grid of the control cores: compact `u16` cells for the 20 ms loop.
//!
//! Cells are `(col, row)`, `(0,0)` at the arena's `(xmin, ymin)` corner,
//! `col = floor((x − xmin)/cell_w)`, `row = floor((y − ymin)/cell_h)`; moves are the 4 neighbours.
//! World points become cells (and cells centres) through the learner's grid
//! ([`crate::learn::grid::Grid`]), the one implementation of that convention: a pose the robot
//! records while teaching falls into the same cell the learner cleans it into, including a
//! point on the far edge of the arena (the last cell: the closed rectangle is covered).

use crate::learn::grid::{Arena, Cell as LearnCell, Grid as LearnGrid};
use std::fmt;

/// A grid cell, `(col, row)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Cell {
    pub col: u16,
    pub row: u16,
}

impl Cell {
    pub const fn new(col: u16, row: u16) -> Self {
        Self { col, row }
    }

    /// True when `other` is one of the 4 neighbours of `self`.
    pub fn is_neighbour(self, other: Cell) -> bool {
        let dc = self.col.abs_diff(other.col);
        let dr = self.row.abs_diff(other.row);
        dc + dr == 1
    }
}

impl fmt::Display for Cell {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{},{}", self.col, self.row)
    }
}

/// The arena rectangle divided into `nx × ny` cells.
///
/// Construct it through [`Grid::new`], which refuses degenerate geometry, so every method can
/// assume positive, finite cell sizes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    nx: u16,
    ny: u16,
    /// The same arena and cell counts: every world ↔ cell mapping goes through it.
    cells: LearnGrid,
}

/// Why a grid cannot be built.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GridError {
    /// A bound is NaN or infinite.
    NonFinite,
    /// `xmax ≤ xmin` or `ymax ≤ ymin`.
    EmptyArena,
    /// Fewer than 2 cells along an axis.
    TooFewCells,
    /// More cells along an axis than a `u16` holds.
    TooManyCells,
}

impl fmt::Display for GridError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            GridError::NonFinite => "arena bounds must be finite numbers",
            GridError::EmptyArena => "the arena is empty (need xmin < xmax and ymin < ymax)",
            GridError::TooFewCells => "the grid needs at least 2 cells along each axis",
            GridError::TooManyCells => "the grid has too many cells along an axis",
        })
    }
}

impl std::error::Error for GridError {}

impl Grid {
    pub fn new(
        xmin: f64,
        ymin: f64,
        xmax: f64,
        ymax: f64,
        nx: u16,
        ny: u16,
    ) -> Result<Self, GridError> {
        if ![xmin, ymin, xmax, ymax].iter().all(|v| v.is_finite()) {
            return Err(GridError::NonFinite);
        }
        if xmax <= xmin || ymax <= ymin {
            return Err(GridError::EmptyArena);
        }
        if nx < 2 || ny < 2 {
            return Err(GridError::TooFewCells);
        }
        let arena = Arena {
            xmin,
            ymin,
            xmax,
            ymax,
        };
        let cells = LearnGrid::new(u32::from(nx), u32::from(ny), arena).map_err(|e| match e {
            // Finite and ordered bounds were checked above: only cells too narrow for
            // floating point, or more cells than the learner takes, are left.
            crate::learn::grid::GridError::Size { .. } => GridError::TooManyCells,
            crate::learn::grid::GridError::Arena(_) => GridError::EmptyArena,
        })?;
        Ok(Self { nx, ny, cells })
    }

    /// The learner's grid of the same arena and cells.
    pub fn learn_grid(&self) -> LearnGrid {
        self.cells
    }

    pub fn nx(&self) -> u16 {
        self.nx
    }

    pub fn ny(&self) -> u16 {
        self.ny
    }

    /// Number of cells, `nx · ny`.
    pub fn len(&self) -> usize {
        usize::from(self.nx) * usize::from(self.ny)
    }

    /// Never true: a grid has at least 2×2 cells.
    pub fn is_empty(&self) -> bool {
        false
    }

    pub fn cell_width(&self) -> f64 {
        self.cells.cell_w()
    }

    pub fn cell_height(&self) -> f64 {
        self.cells.cell_h()
    }

    /// `(xmin, ymin, xmax, ymax)` in metres.
    pub fn bounds(&self) -> (f64, f64, f64, f64) {
        let a = self.cells.arena();
        (a.xmin, a.ymin, a.xmax, a.ymax)
    }

    pub fn contains(&self, cell: Cell) -> bool {
        cell.col < self.nx && cell.row < self.ny
    }

    /// The cell holding the world point, or `None` outside the closed arena (or for NaN). A
    /// point on the far edge (`x == xmax`, `y == ymax`) is in the last cell.
    pub fn cell_of(&self, x: f64, y: f64) -> Option<Cell> {
        let c = self.cells.cell_of(x, y)?;
        // In range of u16: the learner's cell is inside this grid of u16 counts.
        Some(Cell::new(
            u16::try_from(c.col).ok()?,
            u16::try_from(c.row).ok()?,
        ))
    }

    /// World coordinates of the centre of `cell` (also defined for cells outside the grid).
    pub fn centre(&self, cell: Cell) -> (f64, f64) {
        self.cells
            .centre(LearnCell::new(u32::from(cell.col), u32::from(cell.row)))
    }

    /// Dense index of an in-grid cell, `row · nx + col`.
    pub fn index(&self, cell: Cell) -> Option<usize> {
        self.contains(cell)
            .then(|| usize::from(cell.row) * usize::from(self.nx) + usize::from(cell.col))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_of_follows_the_contract() {
        let g = Grid::new(-1.0, 2.0, 3.0, 4.0, 4, 2).unwrap();
        assert_eq!(g.cell_width(), 1.0);
        assert_eq!(g.cell_of(-1.0, 2.0), Some(Cell::new(0, 0)));
        assert_eq!(g.cell_of(-0.01, 2.99), Some(Cell::new(0, 0)));
        assert_eq!(g.cell_of(0.0, 3.0), Some(Cell::new(1, 1)));
        assert_eq!(g.cell_of(2.999, 3.999), Some(Cell::new(3, 1)));
        assert_eq!(
            g.cell_of(3.0, 3.0),
            Some(Cell::new(3, 1)),
            "xmax: the last cell"
        );
        assert_eq!(
            g.cell_of(3.0, 4.0),
            Some(Cell::new(3, 1)),
            "the far corner too"
        );
        assert_eq!(g.cell_of(3.001, 3.0), None);
        assert_eq!(g.cell_of(0.0, 4.001), None);
        // Just inside the far edge, where `(x − xmin)/cell_w` rounds up to `nx`: still the
        // last cell, as the learner cleaning a recorded track says (not "outside").
        let edge = Grid::new(0.0, 0.0, 3.3, 1.0, 3, 2).unwrap();
        let x = 3.2999999999999994;
        assert!(x < 3.3 && (x / edge.cell_width()).floor() == 3.0);
        assert_eq!(edge.cell_of(x, 0.25), Some(Cell::new(2, 0)));
        assert_eq!(g.cell_of(-1.001, 3.0), None);
        assert_eq!(g.cell_of(f64::NAN, 3.0), None);
        assert_eq!(g.centre(Cell::new(3, 1)), (2.5, 3.5));
        assert_eq!(g.cell_of(2.5, 3.5), Some(Cell::new(3, 1)));
        assert_eq!(g.index(Cell::new(3, 1)), Some(7));
        assert_eq!(g.index(Cell::new(4, 0)), None);
    }

    #[test]
    fn degenerate_grids_are_refused() {
        assert_eq!(
            Grid::new(0.0, 0.0, 0.0, 1.0, 2, 2),
            Err(GridError::EmptyArena)
        );
        assert_eq!(
            Grid::new(0.0, 0.0, 1.0, 1.0, 1, 2),
            Err(GridError::TooFewCells)
        );
        assert_eq!(
            Grid::new(0.0, f64::INFINITY, 1.0, 1.0, 2, 2),
            Err(GridError::NonFinite)
        );
    }

    #[test]
    fn neighbours_are_the_four_moves() {
        let c = Cell::new(3, 3);
        assert!(c.is_neighbour(Cell::new(4, 3)));
        assert!(c.is_neighbour(Cell::new(3, 2)));
        assert!(!c.is_neighbour(Cell::new(4, 4)));
        assert!(!c.is_neighbour(c));
    }
}
