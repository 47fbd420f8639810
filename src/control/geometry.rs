//! Cells and the arena grid: the one place that turns world coordinates into cells and back.
//!
//! Cells are `(col, row)`, `(0,0)` at the arena's `(xmin, ymin)` corner,
//! `col = floor((x − xmin)/cell_w)`, `row = floor((y − ymin)/cell_h)`; moves are the 4 neighbours.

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
    xmin: f64,
    ymin: f64,
    xmax: f64,
    ymax: f64,
    nx: u16,
    ny: u16,
    cell_w: f64,
    cell_h: f64,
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
        Ok(Self {
            xmin,
            ymin,
            xmax,
            ymax,
            nx,
            ny,
            cell_w: (xmax - xmin) / f64::from(nx),
            cell_h: (ymax - ymin) / f64::from(ny),
        })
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
        self.cell_w
    }

    pub fn cell_height(&self) -> f64 {
        self.cell_h
    }

    /// `(xmin, ymin, xmax, ymax)` in metres.
    pub fn bounds(&self) -> (f64, f64, f64, f64) {
        (self.xmin, self.ymin, self.xmax, self.ymax)
    }

    pub fn contains(&self, cell: Cell) -> bool {
        cell.col < self.nx && cell.row < self.ny
    }

    /// The cell holding the world point, or `None` outside the arena (or for NaN).
    /// The upper bounds belong to no cell, exactly as the contract's `floor` says.
    pub fn cell_of(&self, x: f64, y: f64) -> Option<Cell> {
        let c = ((x - self.xmin) / self.cell_w).floor();
        let r = ((y - self.ymin) / self.cell_h).floor();
        // Written as positive tests so that NaN falls through to `None`.
        if c >= 0.0 && c < f64::from(self.nx) && r >= 0.0 && r < f64::from(self.ny) {
            // In range of u16 by the test above.
            Some(Cell::new(c as u16, r as u16))
        } else {
            None
        }
    }

    /// World coordinates of the centre of `cell` (also defined for cells outside the grid).
    pub fn centre(&self, cell: Cell) -> (f64, f64) {
        (
            self.xmin + (f64::from(cell.col) + 0.5) * self.cell_w,
            self.ymin + (f64::from(cell.row) + 0.5) * self.cell_h,
        )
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
        assert_eq!(g.cell_of(3.0, 3.0), None, "xmax belongs to no cell");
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
