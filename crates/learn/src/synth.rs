//! Synthetic demonstrations: routes and recorded tracks with the noise of real ones.
//!
//! Used by the tests (property tests of cleaning and learning), the benchmarks (the paper's
//! timing figure) and the simulator. A track follows the route's cell centres at walking speed
//! with a slow sideways wander, pivots at turns, and is recorded as an off-centre indoor GPS
//! would record it: ~1 cm Gaussian jitter, single-sample outliers a metre or more away, the
//! sensor's arc round the robot's centre while it pivots plus a small loop, and gaps of up to
//! a second without a position.

use crate::grid::{Cell, Grid, Move};
use crate::rng::SplitMix64;

/// How a synthetic track is recorded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackNoise {
    /// Samples per second.
    pub rate_hz: f64,
    /// Driving speed (m/s).
    pub speed: f64,
    /// Standard deviation of the position jitter (m), clipped at 3σ.
    pub jitter: f64,
    /// Largest sideways offset from the cell centres (m), varying slowly.
    pub wander: f64,
    /// Probability that a sample is an outlier.
    pub outlier_rate: f64,
    /// Outliers lie this far (or up to twice as far) from the true position (m).
    pub outlier_distance: f64,
    /// Distance of the sensor ahead of the robot's centre (m): it sweeps an arc at turns.
    pub sensor_offset: f64,
    /// Radius of the small loop drawn at each turn (m; 0: none).
    pub loop_radius: f64,
    /// Gaps without positions per second of recording.
    pub gap_rate: f64,
    /// Longest gap (s).
    pub max_gap: f64,
    /// Time spent pivoting at a turn (s).
    pub pivot: f64,
}

impl TrackNoise {
    /// No noise at all: centres, straight lines.
    pub fn clean() -> TrackNoise {
        TrackNoise {
            rate_hz: 10.0,
            speed: 0.3,
            jitter: 0.0,
            wander: 0.0,
            outlier_rate: 0.0,
            outlier_distance: 1.0,
            sensor_offset: 0.0,
            loop_radius: 0.0,
            gap_rate: 0.0,
            max_gap: 0.0,
            pivot: 0.5,
        }
    }

    /// The noise of the paper's recordings, within the limits cleaning guarantees to undo on
    /// cells of at least 0.4 m (see `clean`).
    pub fn realistic() -> TrackNoise {
        TrackNoise {
            rate_hz: 10.0,
            speed: 0.3,
            jitter: 0.01,
            wander: 0.06,
            outlier_rate: 0.02,
            outlier_distance: 1.0,
            sensor_offset: 0.1,
            loop_radius: 0.1,
            gap_rate: 0.15,
            max_gap: 1.0,
            pivot: 0.6,
        }
    }
}

/// A recorded track `(t, x, y)` along `route` on `grid`.
pub fn track(
    grid: &Grid,
    route: &[Cell],
    noise: &TrackNoise,
    rng: &mut SplitMix64,
) -> Vec<(f64, f64, f64)> {
    let dt = 1.0 / noise.rate_hz.max(1.0);
    // The robot's centre as a function of time: straight legs between centres, pivots at turns.
    let mut truth: Vec<(f64, f64, f64, f64)> = Vec::new(); // (x, y, heading, turning 0..1 or -1)
    let centres: Vec<(f64, f64)> = route.iter().map(|c| grid.centre(*c)).collect();
    let step = noise.speed * dt;
    let mut wander_phase = rng.unit() * std::f64::consts::TAU;
    for k in 0..centres.len().saturating_sub(1) {
        let (a, b) = (centres[k], centres[k + 1]);
        let heading = (b.1 - a.1).atan2(b.0 - a.0);
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        let n = (len / step).ceil().max(1.0) as usize;
        for i in 0..n {
            let f = i as f64 / n as f64;
            wander_phase += 0.15;
            let side = noise.wander * wander_phase.sin();
            let (nx, ny) = (-heading.sin(), heading.cos());
            truth.push((
                a.0 + f * (b.0 - a.0) + side * nx,
                a.1 + f * (b.1 - a.1) + side * ny,
                heading,
                -1.0,
            ));
        }
        // A pivot at the next cell if the route turns there.
        if let Some(c) = centres.get(k + 2) {
            let next = (c.1 - b.1).atan2(c.0 - b.0);
            let mut turn = next - heading;
            while turn > std::f64::consts::PI {
                turn -= std::f64::consts::TAU;
            }
            while turn < -std::f64::consts::PI {
                turn += std::f64::consts::TAU;
            }
            if turn.abs() > 1e-6 {
                let m = (noise.pivot / dt).ceil().max(1.0) as usize;
                for i in 0..m {
                    let f = i as f64 / m as f64;
                    truth.push((b.0, b.1, heading + f * turn, f));
                }
            }
        }
    }
    // The operator stops at the destination for a second before ending the recording.
    if let Some(&last) = centres.last() {
        let heading = truth.last().map_or(0.0, |t| t.2);
        for _ in 0..(1.0 / dt).ceil() as usize {
            truth.push((last.0, last.1, heading, -1.0));
        }
    }
    // Record: sensor ahead of the centre, the loop during pivots, jitter, outliers, gaps.
    let mut out = Vec::with_capacity(truth.len());
    let mut gap_until = -1.0;
    let mut last_outlier = -10i64;
    let mut since_gap = 0usize;
    let n = truth.len();
    for (i, &(x, y, h, turning)) in truth.iter().enumerate() {
        let t = i as f64 * dt;
        let mut sx = x + noise.sensor_offset * h.cos();
        let mut sy = y + noise.sensor_offset * h.sin();
        if turning >= 0.0 && noise.loop_radius > 0.0 {
            // One turn round a circle ahead of the sensor's position: the loop bulges outwards,
            // past the corner, as in the paper's recordings.
            let a = turning * std::f64::consts::TAU;
            let (u, w) = ((h.cos(), h.sin()), (-h.sin(), h.cos()));
            let r = noise.loop_radius;
            sx += r * (1.0 - a.cos()) * u.0 + r * a.sin() * w.0;
            sy += r * (1.0 - a.cos()) * u.1 + r * a.sin() * w.1;
        }
        let j = |rng: &mut SplitMix64| {
            (noise.jitter * rng.normal()).clamp(-3.0 * noise.jitter, 3.0 * noise.jitter)
        };
        sx += j(rng);
        sy += j(rng);
        // Gaps start on a leg (not at the first or last samples), at most one per second.
        if t < gap_until {
            since_gap = 0;
            continue;
        }
        since_gap += 1;
        let on_leg = turning < 0.0 && i > 5 && i + 6 < n;
        if on_leg && since_gap > 10 && rng.unit() < noise.gap_rate * dt {
            // A gap ends while the robot still drives: the recording's end stays visible.
            let end = (n as f64 - 12.0) * dt;
            gap_until = (t + rng.unit() * noise.max_gap).min(end);
            continue;
        }
        // Outliers: isolated single samples, never next to a gap or at the ends.
        if on_leg && since_gap > 2 && i as i64 - last_outlier > 4 && rng.unit() < noise.outlier_rate
        {
            last_outlier = i as i64;
            let d = noise.outlier_distance * (1.0 + rng.unit());
            let a = rng.unit() * std::f64::consts::TAU;
            out.push((t, sx + d * a.cos(), sy + d * a.sin()));
            continue;
        }
        out.push((t, sx, sy));
    }
    out
}

/// A random route without shortcuts (no cell beside an earlier one other than its
/// predecessor) of up to `max_len` cells, from a random start; at least two cells. Such a
/// route is the unique optimum of some position-only reward.
pub fn random_route(grid: &Grid, max_len: usize, rng: &mut SplitMix64) -> Vec<Cell> {
    loop {
        let start = Cell::new(
            rng.below(grid.nx() as u64) as u32,
            rng.below(grid.ny() as u64) as u32,
        );
        let mut route = vec![start];
        let mut on = vec![false; grid.len()];
        if let Some(i) = grid.index(start) {
            on[i] = true;
        }
        let mut dir = Move::ALL[rng.below(4) as usize];
        while route.len() < max_len {
            let here = route[route.len() - 1];
            // Keep going straight with some preference, else turn.
            let mut options: Vec<Move> = Move::ALL
                .into_iter()
                .filter(|m| {
                    let Some(n) = grid.neighbour(here, *m) else {
                        return false;
                    };
                    let Some(i) = grid.index(n) else {
                        return false;
                    };
                    !on[i]
                        && Move::ALL.into_iter().all(|m2| {
                            grid.neighbour(n, m2)
                                .and_then(|c| grid.index(c))
                                .is_none_or(|j| !on[j] || grid.cell(j) == Some(here))
                        })
                })
                .collect();
            if options.is_empty() {
                break;
            }
            if options.contains(&dir) && rng.unit() < 0.6 {
                options = vec![dir];
            }
            dir = options[rng.below(options.len() as u64) as usize];
            let Some(next) = grid.neighbour(here, dir) else {
                break;
            };
            if let Some(i) = grid.index(next) {
                on[i] = true;
            }
            route.push(next);
        }
        if route.len() >= 2 {
            return route;
        }
    }
}

/// An L: along row 1 from the west edge to the east edge, then up the east column.
pub fn l_route(grid: &Grid) -> Vec<Cell> {
    let (nx, ny) = (grid.nx(), grid.ny());
    let row = 1.min(ny - 1);
    let mut v: Vec<Cell> = (0..nx).map(|c| Cell::new(c, row)).collect();
    v.extend((row + 1..ny).map(|r| Cell::new(nx - 1, r)));
    v
}

/// A staircase from the south-west corner towards the north-east with steps of `step` cells:
/// the route with many turns of the paper's timing figure.
pub fn staircase(grid: &Grid, step: u32) -> Vec<Cell> {
    let step = step.max(2);
    let mut v = vec![Cell::new(0, 0)];
    let (mut c, mut r) = (0u32, 0u32);
    loop {
        for _ in 0..step {
            if c + 1 >= grid.nx() {
                return v;
            }
            c += 1;
            v.push(Cell::new(c, r));
        }
        for _ in 0..step {
            if r + 1 >= grid.ny() {
                return v;
            }
            r += 1;
            v.push(Cell::new(c, r));
        }
    }
}

/// A staircase from the south-west corner to the north-east corner with `turns` turns
/// (clamped to what the grid allows: every leg at least one cell), the legs as even as the
/// grid allows — East first, then North, alternating. The same shape on every grid size: a
/// fixed-order basis needs the same order for it at every size, where [`staircase`] with a
/// fixed step gets more turns as the grid grows.
pub fn staircase_turns(grid: &Grid, turns: u32) -> Vec<Cell> {
    let (east, north) = (grid.nx() - 1, grid.ny() - 1);
    // Legs: ⌈(t+1)/2⌉ east and ⌊(t+1)/2⌋ north, each of at least one move.
    let mut legs = turns.saturating_add(1);
    while legs > 1 && (legs.div_ceil(2) > east || legs / 2 > north) {
        legs -= 1;
    }
    let (e_legs, n_legs) = (legs.div_ceil(2), legs / 2);
    // Leg k of `count` legs sharing `total` moves: the k-th share of an even split.
    let share = |k: u32, count: u32, total: u32| (k + 1) * total / count - k * total / count;
    let mut v = vec![Cell::new(0, 0)];
    let (mut c, mut r) = (0u32, 0u32);
    for leg in 0..legs {
        let (k, is_east) = (leg / 2, leg % 2 == 0);
        let moves = if is_east {
            share(k, e_legs, east)
        } else if n_legs > 0 {
            share(k, n_legs, north)
        } else {
            0
        };
        for _ in 0..moves {
            if is_east {
                c += 1;
            } else {
                r += 1;
            }
            v.push(Cell::new(c, r));
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::shortcut::find_shortcut;
    use crate::route::Route;

    #[test]
    fn random_routes_have_no_shortcut() {
        let g = Grid::unit(7, 6).unwrap();
        let mut rng = SplitMix64::new(3);
        for _ in 0..200 {
            let r = Route::new(&g, random_route(&g, 30, &mut rng)).unwrap();
            assert_eq!(find_shortcut(&g, &r), None);
        }
    }

    #[test]
    fn a_scaled_staircase_has_its_turns_and_ends_in_the_far_corner() {
        for (n, turns, expect) in [(5, 3, 3), (10, 3, 3), (20, 3, 3), (10, 9, 9), (5, 9, 7)] {
            let g = Grid::unit(n, n).unwrap();
            let cells = staircase_turns(&g, turns);
            let r = Route::new(&g, cells.clone()).unwrap();
            assert_eq!(find_shortcut(&g, &r), None);
            assert_eq!(cells[0], Cell::new(0, 0));
            assert_eq!(
                *cells.last().unwrap(),
                Cell::new(n - 1, n - 1),
                "{n} {turns}"
            );
            let moves: Vec<_> = cells.windows(2).map(|w| w[0].move_to(w[1])).collect();
            let got = moves.windows(2).filter(|m| m[0] != m[1]).count();
            assert_eq!(got, expect, "{n}x{n}, {turns} turns asked");
        }
        // Even legs: 3 turns on 10×10 are legs of 4/5 cells, 9 east and 9 north moves.
        let g = Grid::unit(10, 10).unwrap();
        assert_eq!(staircase_turns(&g, 3)[5], Cell::new(4, 1));
    }

    #[test]
    fn fixed_routes_are_routes() {
        for n in [5, 10, 31] {
            let g = Grid::unit(n, n).unwrap();
            for cells in [l_route(&g), staircase(&g, 2)] {
                let r = Route::new(&g, cells).unwrap();
                assert_eq!(find_shortcut(&g, &r), None);
            }
        }
    }
}
