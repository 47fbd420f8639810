//! A demonstrated route: a self-avoiding 4-connected cell path from a start to the destination.

use crate::grid::{Cell, Grid};
use std::fmt;

/// Why a cell sequence is not a route.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RouteError {
    /// Fewer than two cells.
    TooShort(usize),
    /// Step `step` is not on the grid.
    Outside { step: usize, cell: Cell },
    /// Steps `step − 1` and `step` do not share an edge.
    NotAdjacent { step: usize, from: Cell, to: Cell },
    /// The cell of step `second` was already visited at step `first`.
    Revisits { first: usize, second: usize, cell: Cell },
}

impl fmt::Display for RouteError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RouteError::TooShort(n) => {
                write!(f, "a route needs at least two cells, this one has {n}")
            }
            RouteError::Outside { step, cell } => {
                write!(f, "route step {step}: cell {cell} is outside the grid")
            }
            RouteError::NotAdjacent { step, from, to } => write!(
                f,
                "route step {step}: {from} to {to} is not a move to a neighbouring cell"
            ),
            RouteError::Revisits { first, second, cell } => write!(
                f,
                "route step {second}: cell {cell} was already visited at step {first}"
            ),
        }
    }
}

impl std::error::Error for RouteError {}

/// A validated route on a grid.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Route {
    cells: Vec<Cell>,
    /// `pos[cell index] = step + 1`, 0 off the route.
    pos: Vec<u32>,
}

impl Route {
    pub fn new(grid: &Grid, cells: Vec<Cell>) -> Result<Route, RouteError> {
        if cells.len() < 2 {
            return Err(RouteError::TooShort(cells.len()));
        }
        let mut pos = vec![0u32; grid.len()];
        for (step, &c) in cells.iter().enumerate() {
            let i = grid.index(c).ok_or(RouteError::Outside { step, cell: c })?;
            if step > 0 && !cells[step - 1].is_adjacent(c) {
                return Err(RouteError::NotAdjacent {
                    step,
                    from: cells[step - 1],
                    to: c,
                });
            }
            if pos[i] != 0 {
                return Err(RouteError::Revisits {
                    first: pos[i] as usize - 1,
                    second: step,
                    cell: c,
                });
            }
            pos[i] = step as u32 + 1;
        }
        Ok(Route { cells, pos })
    }

    pub fn cells(&self) -> &[Cell] {
        &self.cells
    }

    pub fn start(&self) -> Cell {
        self.cells[0]
    }

    /// The destination: the last cell.
    pub fn goal(&self) -> Cell {
        self.cells[self.cells.len() - 1]
    }

    /// Number of cells (moves + 1).
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// Never true (a route has at least two cells).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The step at which the cell with grid index `i` is visited.
    pub fn step_of_index(&self, i: usize) -> Option<usize> {
        match self.pos.get(i) {
            Some(&p) if p > 0 => Some(p as usize - 1),
            _ => None,
        }
    }

    pub fn contains_index(&self, i: usize) -> bool {
        self.step_of_index(i).is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cells(v: &[(u32, u32)]) -> Vec<Cell> {
        v.iter().map(|&(c, r)| Cell::new(c, r)).collect()
    }

    #[test]
    fn validation_names_the_step() {
        let g = Grid::unit(4, 4).unwrap();
        assert_eq!(Route::new(&g, cells(&[(0, 0)])), Err(RouteError::TooShort(1)));
        assert!(matches!(
            Route::new(&g, cells(&[(0, 0), (1, 0), (1, 4)])),
            Err(RouteError::Outside { step: 2, .. })
        ));
        assert!(matches!(
            Route::new(&g, cells(&[(0, 0), (1, 1)])),
            Err(RouteError::NotAdjacent { step: 1, .. })
        ));
        assert!(matches!(
            Route::new(&g, cells(&[(0, 0), (1, 0), (1, 1), (0, 1), (0, 0)])),
            Err(RouteError::Revisits { first: 0, second: 4, .. })
        ));
        let r = Route::new(&g, cells(&[(0, 0), (1, 0), (1, 1)])).unwrap();
        assert_eq!(r.goal(), Cell::new(1, 1));
        assert_eq!(r.step_of_index(g.index(Cell::new(1, 0)).unwrap()), Some(1));
        assert_eq!(r.step_of_index(3), None);
    }
}
