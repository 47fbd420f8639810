//! The built-in lesson: the route the scripted person teaches, where the robot is put for each
//! run, and the teleop pilot that steers it cell by cell.

use hw_mocks::{Cell, Grid, Scenario, Step};
use std::time::Duration;

/// The default route: an S across the 10 × 10 room with three turns — east along row 1,
/// north along column 5, east along row 4, north along column 8 to the destination (8,8).
pub fn default_route() -> Vec<Cell> {
    let mut cells = Vec::new();
    let mut push_leg = |from: (u32, u32), to: (u32, u32)| {
        let (mut c, mut r) = from;
        loop {
            let cell = Cell::new(c, r);
            if cells.last() != Some(&cell) {
                cells.push(cell);
            }
            if (c, r) == to {
                break;
            }
            c = step_toward(c, to.0);
            r = step_toward(r, to.1);
        }
    };
    push_leg((1, 1), (5, 1));
    push_leg((5, 1), (5, 4));
    push_leg((5, 4), (8, 4));
    push_leg((8, 4), (8, 8));
    cells
}

fn step_toward(a: u32, b: u32) -> u32 {
    match a.cmp(&b) {
        std::cmp::Ordering::Less => a + 1,
        std::cmp::Ordering::Greater => a - 1,
        std::cmp::Ordering::Equal => a,
    }
}

/// The cells where a route turns (the corners a run may block).
pub fn corners(route: &[Cell]) -> Vec<Cell> {
    route
        .windows(3)
        .filter(|w| {
            let straight_c = w[0].col == w[1].col && w[1].col == w[2].col;
            let straight_r = w[0].row == w[1].row && w[1].row == w[2].row;
            !(straight_c || straight_r)
        })
        .map(|w| w[1])
        .collect()
}

/// The heading (rad) from one cell to the next.
pub fn heading(from: Cell, to: Cell) -> f64 {
    let dc = f64::from(to.col) - f64::from(from.col);
    let dr = f64::from(to.row) - f64::from(from.row);
    dr.atan2(dc)
}

/// Cruise speed of the teaching pilot, m/s.
const PILOT_SPEED: f64 = 0.25;
/// How close the pilot comes to the centre of a cell it drives through, metres.
const PASS_TOLERANCE: f64 = 0.1;
/// How close it comes to a corner's centre (where it turns on the spot) and to the last cell.
const TURN_TOLERANCE: f64 = 0.04;
/// Give up on one cell after this long.
const CELL_TIMEOUT: Duration = Duration::from_secs(30);

/// The person driving the route by teleop: from cell to neighbouring cell, toward each cell's
/// centre (using the true pose, as a person watching the robot would), stopping briefly at
/// the corners to turn on the spot.
pub fn pilot(grid: &Grid, route: &[Cell], scenario: Scenario) -> Scenario {
    let turns = corners(route);
    let mut sc = scenario;
    for (i, cell) in route.iter().enumerate().skip(1) {
        let (x, y) = grid.cell_centre(*cell);
        let last = i + 1 == route.len();
        let tolerance = if last || turns.contains(cell) {
            TURN_TOLERANCE
        } else {
            PASS_TOLERANCE
        };
        sc = sc.step(Step::DriveTo {
            x,
            y,
            speed: PILOT_SPEED,
            tolerance,
            timeout: CELL_TIMEOUT,
        });
    }
    sc
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_route_is_a_connected_s_with_three_turns() {
        let r = default_route();
        assert_eq!(r.first(), Some(&Cell::new(1, 1)));
        assert_eq!(r.last(), Some(&Cell::new(8, 8)));
        for w in r.windows(2) {
            let d = w[0].col.abs_diff(w[1].col) + w[0].row.abs_diff(w[1].row);
            assert_eq!(d, 1, "{:?} → {:?}", w[0], w[1]);
        }
        assert_eq!(
            corners(&r),
            vec![Cell::new(5, 1), Cell::new(5, 4), Cell::new(8, 4)]
        );
        // 5 cells along row 1, then 3 + 3 + 4 more.
        assert_eq!(r.len(), 5 + 3 + 3 + 4);
    }
}
