//! The arena, its cells and the four moves between them.
//!
//! Cells are `(col, row)`, `(0,0)` at the arena's `(xmin, ymin)` corner,
//! `col = floor((x − xmin)/cell_w)`, `row = floor((y − ymin)/cell_h)`. A point exactly on the
//! far edge (`x == xmax` or `y == ymax`) belongs to the last cell, so the closed rectangle is
//! covered. Cell indices are row-major: `index = row · nx + col`.

use serde::{Deserialize, Serialize};
use std::fmt;

/// The largest grid accepted (cells). Keeps every per-cell buffer well inside memory limits.
pub const MAX_CELLS: usize = 1_000_000;

/// A rectangle of the floor, in metres, in the world frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Arena {
    pub xmin: f64,
    pub ymin: f64,
    pub xmax: f64,
    pub ymax: f64,
}

impl Arena {
    /// Whether the point lies in the closed rectangle.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.xmin && x <= self.xmax && y >= self.ymin && y <= self.ymax
    }

    /// Distance from the point to the rectangle (0 inside).
    pub fn distance(&self, x: f64, y: f64) -> f64 {
        let dx = (self.xmin - x).max(0.0).max(x - self.xmax);
        let dy = (self.ymin - y).max(0.0).max(y - self.ymax);
        dx.hypot(dy)
    }
}

/// One cell of the grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Cell {
    pub col: u32,
    pub row: u32,
}

impl Cell {
    pub const fn new(col: u32, row: u32) -> Cell {
        Cell { col, row }
    }

    /// Whether the two cells share an edge.
    pub fn is_adjacent(self, other: Cell) -> bool {
        self.col.abs_diff(other.col) + self.row.abs_diff(other.row) == 1
    }

    /// The move that leads from `self` to the adjacent cell `other`.
    pub fn move_to(self, other: Cell) -> Option<Move> {
        Move::ALL
            .into_iter()
            .find(|m| self.step(*m) == Some(other))
    }

    /// The neighbour in direction `m`, without regard to any grid bound except 0.
    fn step(self, m: Move) -> Option<Cell> {
        let (dc, dr) = m.delta();
        let col = self.col.checked_add_signed(dc)?;
        let row = self.row.checked_add_signed(dr)?;
        Some(Cell { col, row })
    }
}

impl fmt::Display for Cell {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "({},{})", self.col, self.row)
    }
}

// A cell is written `[col, row]` in every JSON file.
impl Serialize for Cell {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        [self.col, self.row].serialize(s)
    }
}

impl<'de> Deserialize<'de> for Cell {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Cell, D::Error> {
        let [col, row] = <[u32; 2]>::deserialize(d)?;
        Ok(Cell { col, row })
    }
}

/// A move to one of the four neighbours. The declaration order (East, North, West, South) is
/// the planner's tie-break order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Move {
    East = 0,
    North = 1,
    West = 2,
    South = 3,
}

impl Move {
    pub const ALL: [Move; 4] = [Move::East, Move::North, Move::West, Move::South];

    /// `(dcol, drow)`; north is +row (+y).
    pub const fn delta(self) -> (i32, i32) {
        match self {
            Move::East => (1, 0),
            Move::North => (0, 1),
            Move::West => (-1, 0),
            Move::South => (0, -1),
        }
    }

    pub const fn index(self) -> usize {
        self as usize
    }

    pub const fn from_index(i: usize) -> Option<Move> {
        match i {
            0 => Some(Move::East),
            1 => Some(Move::North),
            2 => Some(Move::West),
            3 => Some(Move::South),
            _ => None,
        }
    }

    pub const fn opposite(self) -> Move {
        match self {
            Move::East => Move::West,
            Move::North => Move::South,
            Move::West => Move::East,
            Move::South => Move::North,
        }
    }

    pub const fn name(self) -> &'static str {
        match self {
            Move::East => "east",
            Move::North => "north",
            Move::West => "west",
            Move::South => "south",
        }
    }
}

/// Why a grid cannot be built.
#[derive(Clone, Debug, PartialEq)]
pub enum GridError {
    /// `nx` or `ny` is zero, or `nx·ny` exceeds [`MAX_CELLS`].
    Size { nx: u32, ny: u32 },
    /// The arena is not a finite rectangle with positive extent.
    Arena(Arena),
}

impl fmt::Display for GridError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GridError::Size { nx, ny } => write!(
                f,
                "grid {nx}x{ny} is not usable: both sizes must be at least 1 and the grid at most {MAX_CELLS} cells"
            ),
            GridError::Arena(a) => write!(
                f,
                "arena {},{},{},{} is not usable: need finite numbers with xmin < xmax and ymin < ymax",
                a.xmin, a.ymin, a.xmax, a.ymax
            ),
        }
    }
}

impl std::error::Error for GridError {}

/// The arena split into `nx × ny` equal cells.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    nx: u32,
    ny: u32,
    arena: Arena,
}

impl Grid {
    pub fn new(nx: u32, ny: u32, arena: Arena) -> Result<Grid, GridError> {
        let cells = nx as u64 * ny as u64;
        if nx == 0 || ny == 0 || cells > MAX_CELLS as u64 {
            return Err(GridError::Size { nx, ny });
        }
        let finite = [arena.xmin, arena.ymin, arena.xmax, arena.ymax]
            .iter()
            .all(|v| v.is_finite());
        if !finite || arena.xmin >= arena.xmax || arena.ymin >= arena.ymax {
            return Err(GridError::Arena(arena));
        }
        let grid = Grid { nx, ny, arena };
        // A cell narrower than the floating-point spacing would map points ambiguously.
        if !(grid.cell_w() > 0.0 && grid.cell_h() > 0.0) {
            return Err(GridError::Arena(arena));
        }
        Ok(grid)
    }

    /// A grid of unit cells with the arena `[0, nx] × [0, ny]`: convenient for tests and benches.
    pub fn unit(nx: u32, ny: u32) -> Result<Grid, GridError> {
        Grid::new(
            nx,
            ny,
            Arena {
                xmin: 0.0,
                ymin: 0.0,
                xmax: nx as f64,
                ymax: ny as f64,
            },
        )
    }

    pub fn nx(&self) -> u32 {
        self.nx
    }

    pub fn ny(&self) -> u32 {
        self.ny
    }

    pub fn arena(&self) -> Arena {
        self.arena
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.nx as usize * self.ny as usize
    }

    /// Never true: a grid has at least one cell. Present for the `len` convention.
    pub fn is_empty(&self) -> bool {
        false
    }

    pub fn cell_w(&self) -> f64 {
        (self.arena.xmax - self.arena.xmin) / self.nx as f64
    }

    pub fn cell_h(&self) -> f64 {
        (self.arena.ymax - self.arena.ymin) / self.ny as f64
    }

    /// The cell holding the world point, or `None` outside the arena (or for NaN).
    pub fn cell_of(&self, x: f64, y: f64) -> Option<Cell> {
        if !self.arena.contains(x, y) {
            return None;
        }
        let col = (((x - self.arena.xmin) / self.cell_w()).floor() as u64).min(self.nx as u64 - 1);
        let row = (((y - self.arena.ymin) / self.cell_h()).floor() as u64).min(self.ny as u64 - 1);
        Some(Cell::new(col as u32, row as u32))
    }

    /// The world point at the cell's centre.
    pub fn centre(&self, c: Cell) -> (f64, f64) {
        (
            self.arena.xmin + (c.col as f64 + 0.5) * self.cell_w(),
            self.arena.ymin + (c.row as f64 + 0.5) * self.cell_h(),
        )
    }

    /// The cell's rectangle `(x0, y0, x1, y1)` in world coordinates.
    pub fn bounds(&self, c: Cell) -> (f64, f64, f64, f64) {
        let (w, h) = (self.cell_w(), self.cell_h());
        let x0 = self.arena.xmin + c.col as f64 * w;
        let y0 = self.arena.ymin + c.row as f64 * h;
        (x0, y0, x0 + w, y0 + h)
    }

    pub fn contains(&self, c: Cell) -> bool {
        c.col < self.nx && c.row < self.ny
    }

    /// Row-major index of a cell of this grid.
    pub fn index(&self, c: Cell) -> Option<usize> {
        self.contains(c)
            .then(|| c.row as usize * self.nx as usize + c.col as usize)
    }

    /// The cell with the row-major index `i`.
    pub fn cell(&self, i: usize) -> Option<Cell> {
        (i < self.len()).then(|| {
            Cell::new(
                (i % self.nx as usize) as u32,
                (i / self.nx as usize) as u32,
            )
        })
    }

    /// The neighbour of `c` in direction `m`, if it is on the grid.
    pub fn neighbour(&self, c: Cell, m: Move) -> Option<Cell> {
        c.step(m).filter(|n| self.contains(*n))
    }

    /// Iterates over all cells in index order.
    pub fn cells(&self) -> impl Iterator<Item = Cell> + '_ {
        (0..self.len()).map(|i| Cell::new((i % self.nx as usize) as u32, (i / self.nx as usize) as u32))
    }

    /// For every cell index, the index of the neighbour per move (`NONE` off the grid).
    pub fn neighbour_table(&self) -> Vec<[u32; 4]> {
        let nx = self.nx as usize;
        let ny = self.ny as usize;
        (0..self.len())
            .map(|i| {
                let (c, r) = (i % nx, i / nx);
                [
                    if c + 1 < nx { (i + 1) as u32 } else { NONE },
                    if r + 1 < ny { (i + nx) as u32 } else { NONE },
                    if c > 0 { (i - 1) as u32 } else { NONE },
                    if r > 0 { (i - nx) as u32 } else { NONE },
                ]
            })
            .collect()
    }
}

/// "No neighbour" in a [`Grid::neighbour_table`].
pub const NONE: u32 = u32::MAX;

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Grid {
        Grid::new(
            4,
            2,
            Arena {
                xmin: -1.0,
                ymin: 2.0,
                xmax: 3.0,
                ymax: 3.0,
            },
        )
        .unwrap()
    }

    #[test]
    fn cell_convention_matches_the_design() {
        let g = grid();
        assert_eq!(g.cell_of(-1.0, 2.0), Some(Cell::new(0, 0)));
        assert_eq!(g.cell_of(-0.01, 2.49), Some(Cell::new(0, 0)));
        assert_eq!(g.cell_of(0.0, 2.5), Some(Cell::new(1, 1)));
        // The far edges belong to the last cells.
        assert_eq!(g.cell_of(3.0, 3.0), Some(Cell::new(3, 1)));
        assert_eq!(g.cell_of(3.0001, 2.5), None);
        assert_eq!(g.cell_of(0.0, 1.99), None);
        assert_eq!(g.cell_of(f64::NAN, 2.5), None);
    }

    #[test]
    fn centre_and_index_round_trip() {
        let g = grid();
        for c in g.cells() {
            let (x, y) = g.centre(c);
            assert_eq!(g.cell_of(x, y), Some(c));
            let i = g.index(c).unwrap();
            assert_eq!(g.cell(i), Some(c));
        }
        assert_eq!(g.index(Cell::new(4, 0)), None);
        assert_eq!(g.cell(8), None);
        assert_eq!(g.centre(Cell::new(0, 0)), (-0.5, 2.25));
    }

    #[test]
    fn neighbours_respect_the_edges() {
        let g = grid();
        let t = g.neighbour_table();
        assert_eq!(t[0], [1, 4, NONE, NONE]);
        assert_eq!(t[7], [NONE, NONE, 6, 3]);
        assert_eq!(g.neighbour(Cell::new(0, 0), Move::West), None);
        assert_eq!(g.neighbour(Cell::new(0, 0), Move::North), Some(Cell::new(0, 1)));
        assert_eq!(Cell::new(1, 1).move_to(Cell::new(1, 0)), Some(Move::South));
        assert_eq!(Cell::new(1, 1).move_to(Cell::new(2, 2)), None);
    }

    #[test]
    fn bad_grids_are_refused() {
        let a = grid().arena();
        assert!(matches!(Grid::new(0, 3, a), Err(GridError::Size { .. })));
        assert!(matches!(Grid::new(2000, 2000, a), Err(GridError::Size { .. })));
        let flat = Arena { ymax: a.ymin, ..a };
        assert!(matches!(Grid::new(3, 3, flat), Err(GridError::Arena(_))));
        let nan = Arena { xmin: f64::NAN, ..a };
        assert!(Grid::new(3, 3, nan).is_err());
    }
}
