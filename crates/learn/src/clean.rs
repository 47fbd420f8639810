//! From a recorded pose track to the demonstrated route: a self-avoiding 4-connected cell path.
//!
//! Recorded tracks are noisy like the paper's, and none of that noise may change the route:
//!
//! 1. **Outliers.** The indoor GPS sometimes reports a point a metre or more away for one
//!    sample (or a few). A sample is kept when it is consistent with the last kept one — no
//!    farther than `max_speed · Δt + slack` (or `untimed_step` per sample without times); an
//!    inconsistent run of at most `max_burst` samples followed by a consistent one is dropped.
//!    A jump that persists is refused: the localisation, not the robot, moved.
//! 2. **Arena.** Kept samples may lie up to `edge_tolerance` outside the arena (jitter along a
//!    wall) and are then clamped onto it; beyond that the track is refused.
//! 3. **Flicker.** ~2 cm jitter makes cells flicker at boundaries: the current cell changes
//!    only when a sample lies inside another cell by at least the hysteresis margin — past the
//!    side it shares with a cell beside the current one, past every side of any other cell.
//! 4. **Gaps.** When the sensor sees no landmark the track skips: consecutive cells that are
//!    not neighbours are bridged along the row or column between them, or — if they differ in
//!    both — by the one L whose legs agree with the direction of travel before and after. A
//!    gap longer than `max_gap`, or one the directions do not settle, is refused.
//! 5. **Loops.** The off-centre sensor draws small loops at turns. First, an excursion from a
//!    cell into neighbours and back into it, or onto a cell beside it, that never goes deeper
//!    than `loop_radius` past those two cells is cut out — even when it touches a cell the
//!    route passed long before (a spiral that comes back beside itself) — unless a gap in the
//!    samples hides part of it. Then a revisited cell erases the loop since its first visit:
//!    the robot really drove back into it.

use crate::grid::{Cell, Grid};
use crate::route::Route;
use std::fmt;

/// Limits of the cleaning; the defaults suit a Kobuki with a StarGazer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CleanOptions {
    /// Fastest plausible motion (m/s).
    pub max_speed: f64,
    /// Allowance on top of `max_speed · Δt` for jitter (m).
    pub slack: f64,
    /// Largest plausible step between samples of a track without times (m).
    pub untimed_step: f64,
    /// Longest run of inconsistent samples treated as outliers.
    pub max_burst: usize,
    /// How far outside the arena a sample may be and still count as on its edge (m).
    pub edge_tolerance: f64,
    /// How far into a new cell a sample must be for the cell to change (m; capped at a
    /// quarter cell).
    pub hysteresis: f64,
    /// Longest time without samples that is bridged (s).
    pub max_gap: f64,
    /// How far past the two cells around it a loop may reach and still be noise (m; capped
    /// at 0.45 cell, so a real detour through a cell centre is always kept).
    pub loop_radius: f64,
    /// Fewest samples accepted.
    pub min_samples: usize,
}

impl Default for CleanOptions {
    fn default() -> CleanOptions {
        CleanOptions {
            max_speed: 1.0,
            slack: 0.2,
            untimed_step: 0.5,
            max_burst: 3,
            edge_tolerance: 0.1,
            hysteresis: 0.05,
            max_gap: 2.0,
            loop_radius: 0.2,
            min_samples: 3,
        }
    }
}

/// Why a track was refused. Sample numbers are 0-based indices into the track.
#[derive(Clone, Debug, PartialEq)]
pub enum CleanError {
    TooShort {
        samples: usize,
        needed: usize,
    },
    NotFinite {
        sample: usize,
    },
    TimeBackwards {
        sample: usize,
        t: f64,
        previous: f64,
    },
    /// The track jumps and stays away: not an outlier.
    Jump {
        sample: usize,
        distance: f64,
    },
    LeavesArena {
        sample: usize,
        x: f64,
        y: f64,
    },
    /// The track starts outside the arena: samples `first` to `last` (the first kept ones)
    /// lie beyond it. Often the localisation was wrong until it jumped to the right place.
    StartsOutside {
        first: usize,
        last: usize,
        x: f64,
        y: f64,
    },
    /// Every sample has the same time: speeds and gaps cannot be judged.
    TimesDoNotAdvance {
        last: usize,
        t: f64,
    },
    /// No landmark for too long.
    GapTooLong {
        from_sample: usize,
        to_sample: usize,
        seconds: f64,
    },
    /// The cells before and after a gap can be joined in more than one way.
    AmbiguousGap {
        from_sample: usize,
        to_sample: usize,
        from: Cell,
        to: Cell,
    },
    TooFewCells {
        cell: Cell,
    },
}

impl CleanError {
    /// The message, with sample numbers rendered by `name` (e.g. as file lines).
    pub fn describe(&self, name: &dyn Fn(usize) -> String) -> String {
        match self {
            CleanError::TooShort { samples, needed } => {
                format!("the track is too short: {samples} samples, at least {needed} are needed")
            }
            CleanError::NotFinite { sample } => {
                format!("{}: a coordinate is not a finite number", name(*sample))
            }
            CleanError::TimeBackwards {
                sample,
                t,
                previous,
            } => format!(
                "{}: time {t} s is earlier than the previous sample's {previous} s",
                name(*sample)
            ),
            CleanError::Jump { sample, distance } => format!(
                "{}: the track jumps {distance:.2} m and stays there — more than single outliers; \
                 the localisation probably switched landmarks",
                name(*sample)
            ),
            CleanError::LeavesArena { sample, x, y } => format!(
                "{}: the track leaves the arena at ({x:.3}, {y:.3})",
                name(*sample)
            ),
            CleanError::StartsOutside { first, last, x, y } if first == last => format!(
                "{}: the track leaves the arena: it starts outside it, at ({x:.3}, {y:.3})",
                name(*first)
            ),
            CleanError::StartsOutside { first, last, x, y } => format!(
                "{} to {}: the track leaves the arena: it starts outside it, at ({x:.3}, \
                 {y:.3}), and stays outside up to {}",
                name(*first),
                name(*last),
                name(*last)
            ),
            CleanError::TimesDoNotAdvance { last, t } => format!(
                "{} to {}: every sample has the time {t} s — the timestamps do not advance, so \
                 speeds and gaps cannot be judged (a track without times has no `t` column)",
                name(0),
                name(*last)
            ),
            CleanError::GapTooLong {
                from_sample,
                to_sample,
                seconds,
            } => format!(
                "{} to {}: no position for {seconds:.2} s — too long to know where the robot went",
                name(*from_sample),
                name(*to_sample)
            ),
            CleanError::AmbiguousGap {
                from_sample,
                to_sample,
                from,
                to,
            } => format!(
                "{} to {}: the track skips from cell {from} to {to}, which can be joined more \
                 than one way (the directions of travel before and after do not say which)",
                name(*from_sample),
                name(*to_sample)
            ),
            CleanError::TooFewCells { cell } => {
                format!("the track stays in cell {cell}: a route needs at least two distinct cells")
            }
        }
    }
}

impl fmt::Display for CleanError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.describe(&|i| format!("sample {i}")))
    }
}

impl std::error::Error for CleanError {}

/// A cleaned track and what cleaning did.
#[derive(Clone, Debug, PartialEq)]
pub struct Cleaned {
    pub route: Route,
    /// Samples dropped as outliers.
    pub outliers: Vec<usize>,
    /// Gaps bridged.
    pub gaps_bridged: usize,
    /// Loops and excursions cut out.
    pub loops_removed: usize,
    /// Samples whose time equals the previous sample's. Harmless (two readings within one
    /// tick of the recorder's clock: no gap, and the jitter slack still bounds their step),
    /// so they are kept — and counted, so that a clock that stalls shows. A track whose
    /// times never advance at all is refused ([`CleanError::TimesDoNotAdvance`]).
    pub repeated_times: usize,
}

/// Cleans a timed track `(t, x, y)` (seconds, metres).
pub fn clean_track(
    grid: &Grid,
    track: &[(f64, f64, f64)],
    opts: &CleanOptions,
) -> Result<Cleaned, CleanError> {
    let pts: Vec<Pt> = track
        .iter()
        .map(|&(t, x, y)| Pt { t: Some(t), x, y })
        .collect();
    clean(grid, &pts, opts)
}

/// Cleans a track without times `(x, y)`.
pub fn clean_untimed(
    grid: &Grid,
    track: &[(f64, f64)],
    opts: &CleanOptions,
) -> Result<Cleaned, CleanError> {
    let pts: Vec<Pt> = track.iter().map(|&(x, y)| Pt { t: None, x, y }).collect();
    clean(grid, &pts, opts)
}

#[derive(Clone, Copy, Debug)]
struct Pt {
    t: Option<f64>,
    x: f64,
    y: f64,
}

/// A visit: a cell and the samples (indices into the kept samples) spent in it.
#[derive(Clone, Debug)]
struct Visit {
    cell: Cell,
    first: usize,
    last: usize,
}

fn clean(grid: &Grid, pts: &[Pt], opts: &CleanOptions) -> Result<Cleaned, CleanError> {
    if pts.len() < opts.min_samples.max(2) {
        return Err(CleanError::TooShort {
            samples: pts.len(),
            needed: opts.min_samples.max(2),
        });
    }
    let mut repeated_times = 0;
    for (i, p) in pts.iter().enumerate() {
        if !(p.x.is_finite() && p.y.is_finite() && p.t.is_none_or(f64::is_finite)) {
            return Err(CleanError::NotFinite { sample: i });
        }
        if i > 0
            && let (Some(t), Some(prev)) = (p.t, pts[i - 1].t)
        {
            if t < prev {
                return Err(CleanError::TimeBackwards {
                    sample: i,
                    t,
                    previous: prev,
                });
            }
            repeated_times += usize::from(t == prev);
        }
    }
    if let Some(t) = pts[0].t
        && repeated_times == pts.len() - 1
    {
        return Err(CleanError::TimesDoNotAdvance {
            last: pts.len() - 1,
            t,
        });
    }
    let (kept, outliers) = match drop_outliers(pts, opts) {
        Ok(k) => k,
        Err((jump, kept)) => {
            // Samples before the jump outside the arena say more than the jump: a track that
            // starts outside, its localisation corrected later, jumps *into* the arena.
            arena_positions(grid, pts, &kept, opts)?;
            return Err(jump);
        }
    };
    let pos = arena_positions(grid, pts, &kept, opts)?;
    let mut visits = hysteresis_cells(grid, &pos, opts);
    let gaps_bridged = bridge(grid, pts, &kept, &pos, &mut visits, opts)?;
    // Excursions first: a shallow sweep into a cell visited long before is not a revisit,
    // and loop erasure would otherwise wipe out the real route since that first visit.
    let times: Vec<Option<f64>> = kept.iter().map(|&i| pts[i].t).collect();
    let (visits, cut) = cut_excursions(grid, &pos, &times, visits, opts);
    let (visits, erased) = erase_loops(visits);
    let loops_removed = erased + cut;
    let cells: Vec<Cell> = visits.iter().map(|v| v.cell).collect();
    if cells.len() < 2 {
        return Err(CleanError::TooFewCells { cell: cells[0] });
    }
    // Bridging makes every step a move to a neighbour and loop erasure makes the path
    // self-avoiding, so this cannot fail; the check stays as a guard.
    let route = Route::new(grid, cells).map_err(|_| CleanError::TooFewCells {
        cell: visits[0].cell,
    })?;
    Ok(Cleaned {
        route,
        outliers: outliers.into_iter().collect(),
        gaps_bridged,
        loops_removed,
        repeated_times,
    })
}

/// Positions of the kept samples, clamped onto the arena within the tolerance; a sample
/// farther out refuses the track (as starting outside when the first kept one is).
fn arena_positions(
    grid: &Grid,
    pts: &[Pt],
    kept: &[usize],
    opts: &CleanOptions,
) -> Result<Vec<(f64, f64)>, CleanError> {
    let arena = grid.arena();
    let outside = |i: usize| arena.distance(pts[i].x, pts[i].y) > opts.edge_tolerance;
    let mut pos = Vec::with_capacity(kept.len());
    for (k, &i) in kept.iter().enumerate() {
        let p = pts[i];
        if outside(i) {
            if k == 0 {
                let run = kept.iter().take_while(|&&j| outside(j)).count();
                return Err(CleanError::StartsOutside {
                    first: i,
                    last: kept[run - 1],
                    x: p.x,
                    y: p.y,
                });
            }
            return Err(CleanError::LeavesArena {
                sample: i,
                x: p.x,
                y: p.y,
            });
        }
        pos.push((
            p.x.clamp(arena.xmin, arena.xmax),
            p.y.clamp(arena.ymin, arena.ymax),
        ));
    }
    Ok(pos)
}

/// Indices of the samples kept, and of those dropped as outliers; on a jump that stays, the
/// samples kept before it.
#[allow(clippy::type_complexity)]
fn drop_outliers(
    pts: &[Pt],
    opts: &CleanOptions,
) -> Result<(Vec<usize>, Vec<usize>), (CleanError, Vec<usize>)> {
    let consistent = |a: usize, b: usize| -> bool {
        let (p, q) = (pts[a], pts[b]);
        let d = (p.x - q.x).hypot(p.y - q.y);
        let bound = match (p.t, q.t) {
            (Some(s), Some(t)) => opts.max_speed * (t - s).abs() + opts.slack,
            _ => opts.untimed_step * (b as f64 - a as f64).abs(),
        };
        d <= bound
    };
    let n = pts.len();
    // The first kept sample must agree with the samples after it.
    let anchor = (0..=opts.max_burst.min(n - 1))
        .find(|&i| (i + 1..(i + 3).min(n)).all(|j| consistent(i, j)))
        .ok_or_else(|| {
            let jump = CleanError::Jump {
                sample: 0,
                distance: (pts[1].x - pts[0].x).hypot(pts[1].y - pts[0].y),
            };
            (jump, Vec::new())
        })?;
    let mut kept = vec![anchor];
    let mut dropped: Vec<usize> = (0..anchor).collect();
    let mut i = anchor + 1;
    while i < n {
        let last = kept[kept.len() - 1];
        if consistent(last, i) {
            kept.push(i);
            i += 1;
            continue;
        }
        let rejoin = (i + 1..(i + 1 + opts.max_burst).min(n)).find(|&j| consistent(last, j));
        match rejoin {
            Some(j) => {
                dropped.extend(i..j);
                i = j;
            }
            None if n - i <= opts.max_burst => {
                // The track ends in a burst of outliers.
                dropped.extend(i..n);
                i = n;
            }
            None => {
                let (p, q) = (pts[last], pts[i]);
                let jump = CleanError::Jump {
                    sample: i,
                    distance: (p.x - q.x).hypot(p.y - q.y),
                };
                return Err((jump, kept));
            }
        }
    }
    Ok((kept, dropped))
}

/// Cells with hysteresis: the cell changes only when a sample is well inside another one.
///
/// Into a cell beside the current one, "well inside" is the margin past their shared side:
/// jitter flickers across that side, not across the new cell's sides with third cells, and
/// holding the old cell for a sample far from it (the sensor sweeping round a pivot near a
/// corner of the new cell) would later record a diagonal jump the robot never made. Into
/// any other cell (past a corner, or after a gap) it is the margin inside every side.
fn hysteresis_cells(grid: &Grid, pos: &[(f64, f64)], opts: &CleanOptions) -> Vec<Visit> {
    let margin = opts
        .hysteresis
        .min(0.25 * grid.cell_w().min(grid.cell_h()))
        .max(0.0);
    let mut visits: Vec<Visit> = Vec::new();
    for (k, &(x, y)) in pos.iter().enumerate() {
        // Clamped into the arena, so a cell exists.
        let Some(raw) = grid.cell_of(x, y) else {
            continue;
        };
        match visits.last_mut() {
            None => visits.push(Visit {
                cell: raw,
                first: k,
                last: k,
            }),
            Some(v) if v.cell == raw => v.last = k,
            Some(v) => {
                let past = if v.cell.is_adjacent(raw) {
                    rect_distance(grid.bounds(v.cell), x, y)
                } else {
                    // On the arena's edge the outer side does not count: nothing lies beyond.
                    depth_inside(grid.bounds(raw), x, y, &grid.arena())
                };
                if past >= margin {
                    visits.push(Visit {
                        cell: raw,
                        first: k,
                        last: k,
                    });
                } else {
                    v.last = k;
                }
            }
        }
    }
    visits
}

/// Depth of the point into the cell, ignoring sides that lie on the arena's border.
fn depth_inside(
    (x0, y0, x1, y1): (f64, f64, f64, f64),
    x: f64,
    y: f64,
    a: &crate::grid::Arena,
) -> f64 {
    let mut d = f64::INFINITY;
    if x0 > a.xmin {
        d = d.min(x - x0);
    }
    if x1 < a.xmax {
        d = d.min(x1 - x);
    }
    if y0 > a.ymin {
        d = d.min(y - y0);
    }
    if y1 < a.ymax {
        d = d.min(y1 - y);
    }
    d
}

/// Fills the cells between consecutive visits that are not neighbours; returns how many gaps.
fn bridge(
    grid: &Grid,
    pts: &[Pt],
    kept: &[usize],
    pos: &[(f64, f64)],
    visits: &mut Vec<Visit>,
    opts: &CleanOptions,
) -> Result<usize, CleanError> {
    let mut out: Vec<Visit> = Vec::with_capacity(visits.len());
    let mut bridged = 0;
    for k in 0..visits.len() {
        let v = visits[k].clone();
        if let Some(prev) = out.last().cloned() {
            let (from_s, to_s) = (kept[prev.last], kept[v.first]);
            if let (Some(t0), Some(t1)) = (pts[from_s].t, pts[to_s].t)
                && t1 - t0 > opts.max_gap
            {
                return Err(CleanError::GapTooLong {
                    from_sample: from_s,
                    to_sample: to_s,
                    seconds: t1 - t0,
                });
            }
            if !prev.cell.is_adjacent(v.cell) {
                let before = out.len().checked_sub(2).map(|i| out[i].cell);
                let after = visits.get(k + 1).map(|w| w.cell);
                // Between samples close in time the straight segment between them says which
                // cells the robot crossed; over a real gap the robot may have turned, so the
                // directions of travel before and after decide.
                let dt = match (pts[from_s].t, pts[to_s].t) {
                    (Some(t0), Some(t1)) => t1 - t0,
                    _ => 0.0,
                };
                let geometric = (dt <= SHORT_GAP)
                    .then(|| {
                        // From the last sample really inside `a` (hysteresis may have held
                        // later ones there) along the samples to the first in `b`.
                        let k = (prev.first..=prev.last)
                            .rev()
                            .find(|&k| grid.cell_of(pos[k].0, pos[k].1) == Some(prev.cell))
                            .unwrap_or(prev.last);
                        crossed_polyline(grid, &pos[k..=v.first], prev.cell, v.cell)
                    })
                    .flatten();
                let fill = geometric
                    .or_else(|| {
                        // Cells seen just before and after the gap (loops at a turn may hide
                        // the direction, not the corner cell itself).
                        let seen: Vec<Cell> = out
                            .iter()
                            .rev()
                            .take(NEAR_VISITS)
                            .chain(visits[k..].iter().take(NEAR_VISITS))
                            .map(|w| w.cell)
                            .collect();
                        fill_between(prev.cell, v.cell, before, after, &seen)
                    })
                    .ok_or(CleanError::AmbiguousGap {
                        from_sample: from_s,
                        to_sample: to_s,
                        from: prev.cell,
                        to: v.cell,
                    })?;
                for c in fill {
                    if grid.contains(c) {
                        out.push(Visit {
                            cell: c,
                            first: prev.last,
                            last: prev.last,
                        });
                    }
                }
                bridged += 1;
            }
        }
        out.push(v);
    }
    *visits = out;
    Ok(bridged)
}

/// Samples closer in time than this are consecutive readings, not a gap (s).
const SHORT_GAP: f64 = 0.35;

/// [`crossed`] along consecutive samples, `pts[0]` in `a`, the last in `b`.
fn crossed_polyline(grid: &Grid, pts: &[(f64, f64)], a: Cell, b: Cell) -> Option<Vec<Cell>> {
    let mut path = vec![a];
    for w in pts.windows(2) {
        let (Some(from), Some(to)) = (grid.cell_of(w[0].0, w[0].1), grid.cell_of(w[1].0, w[1].1))
        else {
            return None;
        };
        let here = path[path.len() - 1];
        if from != here && !from.is_adjacent(here) {
            return None;
        }
        if from != here {
            path.push(from);
        }
        if to != from {
            path.extend(crossed(grid, w[0], w[1], from, to)?);
            path.push(to);
        }
    }
    if path.last() != Some(&b) {
        return None;
    }
    path.pop();
    path.remove(0);
    Some(path)
}

/// The cells strictly between `a` and `b` along the segment `p → q` between two consecutive
/// samples: the grid cells the segment crosses (Amanatides–Woo), joined to `a` and `b`. Where
/// it passes a cell corner closer than `margin` either side is within the noise; it is taken
/// as it comes. `None` if the crossed cells do not join `a` to `b` by moves to neighbours.
fn crossed(grid: &Grid, p: (f64, f64), q: (f64, f64), a: Cell, b: Cell) -> Option<Vec<Cell>> {
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let start = grid.cell_of(p.0, p.1)?;
    let end = grid.cell_of(q.0, q.1)?;
    let (w, h) = (grid.cell_w(), grid.cell_h());
    let (x0, y0) = (grid.arena().xmin, grid.arena().ymin);
    let (mut c, mut r) = (start.col as i64, start.row as i64);
    let (sc, sr) = ((end.col as i64 - c).signum(), (end.row as i64 - r).signum());
    let mut cells = vec![start];
    while (c, r) != (end.col as i64, end.row as i64) {
        let tx = if sc == 0 || dx == 0.0 {
            f64::INFINITY
        } else {
            (x0 + (c + i64::from(sc > 0)) as f64 * w - p.0) / dx
        };
        let ty = if sr == 0 || dy == 0.0 {
            f64::INFINITY
        } else {
            (y0 + (r + i64::from(sr > 0)) as f64 * h - p.1) / dy
        };
        if tx <= ty && sc != 0 && c != end.col as i64 {
            c += sc;
        } else if sr != 0 && r != end.row as i64 {
            r += sr;
        } else {
            c += sc;
        }
        if c < 0 || r < 0 || cells.len() > (grid.nx() + grid.ny()) as usize {
            return None;
        }
        cells.push(Cell::new(c as u32, r as u32));
    }
    // Join `a → cells → b`.
    if cells[0] != a {
        if !cells[0].is_adjacent(a) {
            return None;
        }
    } else {
        cells.remove(0);
    }
    match cells.last() {
        Some(&l) if l == b => {
            cells.pop();
        }
        Some(&l) if !l.is_adjacent(b) => return None,
        None if !a.is_adjacent(b) => return None,
        _ => {}
    }
    Some(cells)
}

/// Visits either side of a gap whose cells count as seen near it.
const NEAR_VISITS: usize = 4;

/// The cells strictly between `a` and `b`: along the row or column, or the L whose legs agree
/// with the moves `before → a` and `b → after` — or, if the directions do not decide, the L
/// whose corner cell was `seen` near the gap. `None` when neither decides.
fn fill_between(
    a: Cell,
    b: Cell,
    before: Option<Cell>,
    after: Option<Cell>,
    seen: &[Cell],
) -> Option<Vec<Cell>> {
    let line = |from: Cell, to: Cell| -> Vec<Cell> {
        // Cells after `from` up to and including `to`, along one axis.
        let mut v = Vec::new();
        let (mut c, mut r) = (from.col as i64, from.row as i64);
        let (dc, dr) = ((to.col as i64 - c).signum(), (to.row as i64 - r).signum());
        while (c, r) != (to.col as i64, to.row as i64) {
            c += dc;
            r += dr;
            v.push(Cell::new(c as u32, r as u32));
        }
        v
    };
    if a == b {
        return Some(Vec::new());
    }
    if a.col == b.col || a.row == b.row {
        let mut v = line(a, b);
        v.pop();
        return Some(v);
    }
    // Two candidate corners: horizontal first, corner (b.col, a.row), or vertical first. A
    // candidate agrees with the travel when the move into `a` continues in the direction of
    // its first leg and the move out of `b` in the direction of its second.
    let into_a = before.and_then(|p| p.move_to(a));
    let out_of_b = after.and_then(|q| b.move_to(q));
    let agrees = |corner: Cell| {
        let first = step_towards(a, corner);
        let second = step_towards(corner, b);
        into_a.is_none_or(|m| Some(m) == first) && out_of_b.is_none_or(|m| Some(m) == second)
    };
    let (h, v) = (Cell::new(b.col, a.row), Cell::new(a.col, b.row));
    let corner = match (agrees(h), agrees(v), into_a.is_some() || out_of_b.is_some()) {
        (true, false, true) => h,
        (false, true, true) => v,
        _ => match (seen.contains(&h), seen.contains(&v)) {
            (true, false) => h,
            (false, true) => v,
            _ => return None,
        },
    };
    let mut v = line(a, corner);
    v.extend(line(corner, b));
    v.pop();
    Some(v)
}

/// The move from `a` one step towards `b` along a row or column.
fn step_towards(a: Cell, b: Cell) -> Option<crate::grid::Move> {
    use crate::grid::Move;
    match (b.col.cmp(&a.col), b.row.cmp(&a.row)) {
        (std::cmp::Ordering::Greater, std::cmp::Ordering::Equal) => Some(Move::East),
        (std::cmp::Ordering::Less, std::cmp::Ordering::Equal) => Some(Move::West),
        (std::cmp::Ordering::Equal, std::cmp::Ordering::Greater) => Some(Move::North),
        (std::cmp::Ordering::Equal, std::cmp::Ordering::Less) => Some(Move::South),
        _ => None,
    }
}

/// Loop erasure: when a cell is visited again, everything since its first visit goes.
/// Returns the path and how many loops were erased.
fn erase_loops(visits: Vec<Visit>) -> (Vec<Visit>, usize) {
    let mut out: Vec<Visit> = Vec::with_capacity(visits.len());
    let mut erased = 0;
    for v in visits {
        if let Some(i) = out.iter().position(|w| w.cell == v.cell) {
            erased += 1;
            let first = out[i].first;
            out.truncate(i);
            out.push(Visit {
                cell: v.cell,
                first,
                last: v.last,
            });
        } else {
            out.push(v);
        }
    }
    (out, erased)
}

/// Cuts excursions `c_i → … → c_j` — back into the same cell (`j ≥ i + 2`) or onto one beside
/// it (`j ≥ i + 3`) — whose samples never go deeper than the loop radius past the two cells
/// `c_i`, `c_j`. Such a run never comes near a cell centre other than theirs (the radius is
/// capped below half a cell), so it is the sensor's sweep at a pivot, not travel — provided
/// the samples show all of it: across a gap in the samples the robot may have reached a cell
/// centre unseen (a U-turn whose pivot falls in the gap), so such a run is kept. It runs
/// before loop erasure: a sweep may touch a cell the route passed long before, and as a
/// revisit it would erase the genuine loop since then. Returns the path and how many
/// excursions were cut.
fn cut_excursions(
    grid: &Grid,
    pos: &[(f64, f64)],
    times: &[Option<f64>],
    visits: Vec<Visit>,
    opts: &CleanOptions,
) -> (Vec<Visit>, usize) {
    let radius = opts
        .loop_radius
        .min(0.45 * grid.cell_w().min(grid.cell_h()))
        .max(0.0);
    let mut v = visits;
    let mut i = 0;
    let mut count = 0;
    while i < v.len() {
        let mut cut = None;
        // The farthest end: everything shallow in between goes at once.
        for j in (i + 2..v.len()).rev() {
            let returns = v[j].cell == v[i].cell;
            if !(returns || (j >= i + 3 && v[i].cell.is_adjacent(v[j].cell))) {
                continue;
            }
            let (a, b) = (grid.bounds(v[i].cell), grid.bounds(v[j].cell));
            let seen = (v[i].last..v[j].first).all(|k| match (times[k], times[k + 1]) {
                (Some(t0), Some(t1)) => t1 - t0 <= SHORT_GAP,
                _ => true,
            });
            let shallow = seen
                && v[i + 1..j].iter().all(|w| {
                    (w.first..=w.last).all(|k| {
                        let (x, y) = pos[k];
                        rect_distance(a, x, y).min(rect_distance(b, x, y)) <= radius
                    })
                });
            if shallow {
                cut = Some(j);
                break;
            }
        }
        if let Some(j) = cut {
            if v[j].cell == v[i].cell {
                // Back in the same cell: one visit from the first sample to the last.
                v[i].last = v[j].last;
                v.drain(i + 1..=j);
            } else {
                v.drain(i + 1..j);
            }
            count += 1;
        }
        i += 1;
    }
    (v, count)
}

fn rect_distance((x0, y0, x1, y1): (f64, f64, f64, f64), x: f64, y: f64) -> f64 {
    let dx = (x0 - x).max(0.0).max(x - x1);
    let dy = (y0 - y).max(0.0).max(y - y1);
    dx.hypot(dy)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Arena;
    use crate::rng::SplitMix64;
    use crate::synth::{self, TrackNoise};

    fn grid() -> Grid {
        // 0.5 m cells.
        Grid::new(
            8,
            6,
            Arena {
                xmin: 0.0,
                ymin: 0.0,
                xmax: 4.0,
                ymax: 3.0,
            },
        )
        .unwrap()
    }

    fn cells(v: &[(u32, u32)]) -> Vec<Cell> {
        v.iter().map(|&(c, r)| Cell::new(c, r)).collect()
    }

    fn centre_track(g: &Grid, route: &[Cell]) -> Vec<(f64, f64, f64)> {
        synth::track(g, route, &TrackNoise::clean(), &mut SplitMix64::new(1))
    }

    const L: &[(u32, u32)] = &[(0, 0), (1, 0), (2, 0), (3, 0), (3, 1), (3, 2), (4, 2)];

    #[test]
    fn a_clean_track_gives_its_route() {
        let g = grid();
        let route = cells(L);
        let c = clean_track(&g, &centre_track(&g, &route), &CleanOptions::default()).unwrap();
        assert_eq!(c.route.cells(), &route[..]);
        assert!(c.outliers.is_empty());
    }

    #[test]
    fn flicker_at_a_boundary_is_ignored() {
        // Standing on the boundary between (1,0) and (2,0), jittering across it.
        let g = grid();
        let mut t = vec![];
        for i in 0..20 {
            t.push((i as f64 * 0.1, 0.25 + i as f64 * 0.04, 0.25));
        }
        for i in 0..30 {
            let x = 1.0 + if i % 2 == 0 { 0.015 } else { -0.015 };
            t.push((2.0 + i as f64 * 0.1, x, 0.25));
        }
        let c = clean_track(&g, &t, &CleanOptions::default()).unwrap();
        assert_eq!(c.route.cells(), &cells(&[(0, 0), (1, 0)])[..]);
    }

    #[test]
    fn a_single_outlier_is_dropped() {
        let g = grid();
        let route = cells(L);
        let mut t = centre_track(&g, &route);
        t[15].1 += 1.5;
        t[15].2 += 1.2;
        let c = clean_track(&g, &t, &CleanOptions::default()).unwrap();
        assert_eq!(c.route.cells(), &route[..]);
        assert_eq!(c.outliers, vec![15]);
        // Even when it lands outside the arena, and at the very start.
        let mut t = centre_track(&g, &route);
        t[0].1 = -3.0;
        t[20].2 = 9.0;
        let c = clean_track(&g, &t, &CleanOptions::default()).unwrap();
        assert_eq!(c.route.cells(), &route[..]);
        assert_eq!(c.outliers, vec![0, 20]);
    }

    #[test]
    fn a_gap_on_a_straight_leg_is_bridged() {
        let g = grid();
        let route = cells(&[(0, 1), (1, 1), (2, 1), (3, 1), (4, 1), (5, 1)]);
        let fast = TrackNoise {
            speed: 0.6,
            ..TrackNoise::clean()
        };
        let t: Vec<_> = synth::track(&g, &route, &fast, &mut SplitMix64::new(1))
            .into_iter()
            .filter(|&(t, _, _)| !(2.0..3.8).contains(&t))
            .collect();
        let c = clean_track(&g, &t, &CleanOptions::default()).unwrap();
        assert_eq!(c.route.cells(), &route[..]);
        assert!(c.gaps_bridged >= 1);
    }

    #[test]
    fn a_gap_over_a_corner_is_bridged_by_the_directions() {
        // Skip from (2,0) to (3,1): the corner is (3,0), since the robot came east and
        // leaves north.
        assert_eq!(
            fill_between(
                Cell::new(2, 0),
                Cell::new(3, 1),
                Some(Cell::new(1, 0)),
                Some(Cell::new(3, 2)),
                &[]
            ),
            Some(vec![Cell::new(3, 0)])
        );
        // Came south into (2,0): neither L continues that way.
        assert_eq!(
            fill_between(
                Cell::new(2, 0),
                Cell::new(3, 1),
                Some(Cell::new(2, 1)),
                Some(Cell::new(4, 1)),
                &[]
            ),
            None
        );
        // Came north, leaves east: the other corner.
        assert_eq!(
            fill_between(
                Cell::new(2, 1),
                Cell::new(3, 2),
                Some(Cell::new(2, 0)),
                Some(Cell::new(4, 2)),
                &[]
            ),
            Some(vec![Cell::new(2, 2)])
        );
    }

    #[test]
    fn an_ambiguous_gap_is_refused() {
        // A diagonal jump with no direction before or after it.
        let g = grid();
        let t = vec![
            (0.0, 0.25, 0.25),
            (0.1, 0.26, 0.25),
            (0.2, 0.25, 0.26),
            (1.0, 0.75, 0.75),
            (1.1, 0.75, 0.76),
            (1.2, 0.76, 0.75),
        ];
        let e = clean_track(&g, &t, &CleanOptions::default()).unwrap_err();
        assert!(
            matches!(
                e,
                CleanError::AmbiguousGap {
                    from_sample: 2,
                    to_sample: 3,
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("more than one way"));
    }

    #[test]
    fn a_gap_too_long_is_refused() {
        let g = grid();
        let route = cells(&[(0, 1), (1, 1), (2, 1), (3, 1)]);
        let t: Vec<_> = centre_track(&g, &route)
            .into_iter()
            .filter(|&(t, _, _)| !(1.0..4.0).contains(&t))
            .collect();
        let e = clean_track(&g, &t, &CleanOptions::default()).unwrap_err();
        assert!(matches!(e, CleanError::GapTooLong { .. }), "{e}");
        assert!(e.to_string().contains("no position for"));
    }

    #[test]
    fn too_short_and_one_cell_are_refused() {
        let g = grid();
        let e = clean_track(
            &g,
            &[(0.0, 0.2, 0.2), (0.1, 0.2, 0.2)],
            &CleanOptions::default(),
        );
        assert!(matches!(e, Err(CleanError::TooShort { samples: 2, .. })));
        let still: Vec<_> = (0..30).map(|i| (i as f64 * 0.1, 1.2, 1.3)).collect();
        let e = clean_track(&g, &still, &CleanOptions::default()).unwrap_err();
        assert_eq!(
            e,
            CleanError::TooFewCells {
                cell: Cell::new(2, 2)
            }
        );
        assert!(e.to_string().contains("two distinct cells"));
    }

    #[test]
    fn leaving_the_arena_is_refused() {
        let g = grid();
        let t: Vec<_> = (0..60)
            .map(|i| (i as f64 * 0.1, 3.0 + i as f64 * 0.03, 0.25))
            .collect();
        let e = clean_track(&g, &t, &CleanOptions::default()).unwrap_err();
        let CleanError::LeavesArena { sample, x, .. } = e else {
            panic!("{e:?}");
        };
        // x = 3 + 0.03 i passes 4.1 (the edge plus its tolerance) at i = 37.
        assert_eq!(sample, 37);
        assert!(x > 4.1, "x {x}");
        // Jitter just past the edge is not leaving.
        let edge: Vec<_> = (0..30)
            .map(|i| (i as f64 * 0.1, 0.3 + i as f64 * 0.03, -0.02))
            .collect();
        assert!(clean_track(&g, &edge, &CleanOptions::default()).is_ok());
    }

    #[test]
    fn a_persistent_jump_and_bad_numbers_are_refused() {
        let g = grid();
        let mut t: Vec<_> = (0..30)
            .map(|i| (i as f64 * 0.1, 0.3 + i as f64 * 0.01, 0.25))
            .collect();
        for p in t.iter_mut().skip(15) {
            p.2 += 2.0;
        }
        assert!(matches!(
            clean_track(&g, &t, &CleanOptions::default()),
            Err(CleanError::Jump { sample: 15, .. })
        ));
        let mut t: Vec<_> = (0..10).map(|i| (i as f64 * 0.1, 0.3, 0.25)).collect();
        t[4].1 = f64::NAN;
        assert_eq!(
            clean_track(&g, &t, &CleanOptions::default()),
            Err(CleanError::NotFinite { sample: 4 })
        );
        let mut t: Vec<_> = (0..10).map(|i| (i as f64 * 0.1, 0.3, 0.25)).collect();
        t[5].0 = 0.1;
        assert!(matches!(
            clean_track(&g, &t, &CleanOptions::default()),
            Err(CleanError::TimeBackwards { sample: 5, .. })
        ));
    }

    #[test]
    fn a_loop_at_a_turn_is_removed() {
        // At the corner (3,0) the sensor swings out into (4,0) and (4,1) before going north.
        let g = grid();
        let mut t = vec![];
        let mut time = 0.0;
        let mut push = |x: f64, y: f64| {
            t.push((time, x, y));
            time += 0.1;
        };
        for i in 0..30 {
            push(0.25 + i as f64 * 0.05, 0.25);
        }
        // Around (1.75, 0.25): out to x 2.1 (cell 4), up to y 0.6 (row 1), back.
        for &(x, y) in &[
            (1.95, 0.25),
            (2.08, 0.3),
            (2.1, 0.45),
            (2.05, 0.58),
            (1.9, 0.6),
            (1.75, 0.55),
        ] {
            push(x, y);
        }
        for i in 0..18 {
            push(1.75, 0.6 + i as f64 * 0.05);
        }
        let c = clean_track(&g, &t, &CleanOptions::default()).unwrap();
        assert_eq!(
            c.route.cells(),
            &cells(&[(0, 0), (1, 0), (2, 0), (3, 0), (3, 1), (3, 2)])[..]
        );
        assert!(c.loops_removed >= 1);
    }

    #[test]
    fn a_real_detour_is_kept() {
        // Going round through the centre of (4,0) and (4,1) is a route, not a loop.
        let g = grid();
        let route = cells(&[(2, 0), (3, 0), (4, 0), (4, 1), (3, 1), (3, 2)]);
        // (3,1) is beside (3,0): that is a shortcut route; the cleaner must keep it anyway.
        let c = clean_track(&g, &centre_track(&g, &route), &CleanOptions::default()).unwrap();
        assert_eq!(c.route.cells(), &route[..]);
    }

    #[test]
    fn a_sweep_into_a_much_earlier_cell_is_cut_not_erased() {
        // A spiral that comes back beside itself: (1,1) lies beside (2,1), seven cells earlier.
        // Pivoting in (1,1) from east to south, the sensor — 10 cm ahead of the centre plus a
        // 10 cm loop, the documented limits — sweeps 6.4 cm into (2,1) (deeper than the 5 cm
        // hysteresis, shallower than the loop radius; the 0.8 s pivot puts a sample at the
        // sweep's deepest point). As a revisit of (2,1) it would erase the genuine loop
        // (2,2) … (1,1).
        let g = Grid::new(
            4,
            4,
            Arena {
                xmin: 0.0,
                ymin: 0.0,
                xmax: 1.6,
                ymax: 1.6,
            },
        )
        .unwrap();
        let route = cells(&[
            (2, 0),
            (2, 1),
            (2, 2),
            (1, 2),
            (0, 2),
            (0, 1),
            (1, 1),
            (1, 0),
            (0, 0),
        ]);
        let noise = TrackNoise {
            sensor_offset: 0.1,
            loop_radius: 0.1,
            pivot: 0.8,
            ..TrackNoise::clean()
        };
        let t = synth::track(&g, &route, &noise, &mut SplitMix64::new(1));
        // The cause is really there: the cell sequence goes back into (2,1) after (1,1).
        let pos: Vec<(f64, f64)> = t.iter().map(|p| (p.1, p.2)).collect();
        let raw: Vec<Cell> = hysteresis_cells(&g, &pos, &CleanOptions::default())
            .iter()
            .map(|v| v.cell)
            .collect();
        let pivot = raw.iter().position(|&c| c == Cell::new(1, 1)).unwrap();
        assert_eq!(raw[pivot + 1], Cell::new(2, 1), "{raw:?}");
        let c = clean_track(&g, &t, &CleanOptions::default()).unwrap();
        assert_eq!(c.route.cells(), &route[..]);
        assert!(c.loops_removed >= 1);
    }

    #[test]
    fn a_real_return_into_an_earlier_cell_is_erased() {
        // Driving on from (2,1) through the centre of (3,1) and back: a real loop, erased.
        let g = grid();
        let driven = cells(&[
            (0, 1),
            (1, 1),
            (2, 1),
            (3, 1),
            (3, 2),
            (2, 2),
            (2, 1),
            (2, 0),
        ]);
        let mut t = vec![];
        let mut time = 0.0;
        for w in driven.windows(2) {
            let (a, b) = (g.centre(w[0]), g.centre(w[1]));
            for i in 0..10 {
                let f = i as f64 / 10.0;
                t.push((time, a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1)));
                time += 0.1;
            }
        }
        let end = g.centre(driven[driven.len() - 1]);
        t.push((time, end.0, end.1));
        let c = clean_track(&g, &t, &CleanOptions::default()).unwrap();
        assert_eq!(
            c.route.cells(),
            &cells(&[(0, 1), (1, 1), (2, 1), (2, 0)])[..]
        );
        assert_eq!(c.loops_removed, 1);
    }

    /// A track from `(x, y)` points 0.1 s apart, `gap` seconds without samples before `after`.
    fn timed(before: &[(f64, f64)], gap: f64, after: &[(f64, f64)]) -> Vec<(f64, f64, f64)> {
        let mut t: Vec<(f64, f64, f64)> = before
            .iter()
            .enumerate()
            .map(|(i, &(x, y))| (i as f64 * 0.1, x, y))
            .collect();
        let t0 = t.last().map_or(0.0, |p| p.0) + gap;
        t.extend(
            after
                .iter()
                .enumerate()
                .map(|(i, &(x, y))| (t0 + i as f64 * 0.1, x, y)),
        );
        t
    }

    #[test]
    fn a_sample_far_from_the_current_cell_ends_its_hold() {
        // West along row 1, pivoting in (1,1) to go north. The sensor sweeps 6 cm into (0,1),
        // then comes back through (1,1) and up near its boundary with (1,2) — 28 cm from
        // (0,1) but only 3 cm from (1,2). A gap follows, then the robot is in (1,2) and goes
        // on west into (0,2). Holding (0,1) until the gap would record a diagonal jump
        // (0,1) → (1,2) whose corners (1,1) and (0,2) were both seen: refused as ambiguous.
        let g = grid();
        let mut before: Vec<(f64, f64)> =
            (0..=10).map(|i| (1.25 - 0.05 * i as f64, 0.75)).collect();
        before.extend([
            (0.55, 0.8),
            (0.44, 0.85),
            (0.52, 0.95),
            (0.7, 1.03),
            (0.78, 0.97),
        ]);
        let mut after: Vec<(f64, f64)> = (0..=4).map(|i| (0.75, 1.07 + 0.045 * i as f64)).collect();
        after.extend((1..=10).map(|i| (0.75 - 0.05 * i as f64, 1.25)));
        after.extend([(0.25, 1.25); 8]);
        let t = timed(&before, 0.7, &after);
        let pos: Vec<(f64, f64)> = t.iter().map(|p| (p.1, p.2)).collect();
        let raw: Vec<Cell> = hysteresis_cells(&g, &pos, &CleanOptions::default())
            .iter()
            .map(|v| v.cell)
            .collect();
        assert_eq!(
            raw,
            cells(&[(2, 1), (1, 1), (0, 1), (1, 1), (1, 2), (0, 2)]),
            "back in (1,1) before the gap"
        );
        let c = clean_track(&g, &t, &CleanOptions::default()).unwrap();
        assert_eq!(
            c.route.cells(),
            &cells(&[(2, 1), (1, 1), (1, 2), (0, 2)])[..]
        );
    }

    #[test]
    fn a_detour_whose_pivot_falls_in_a_gap_is_kept() {
        // A U-turn (1,0) → (1,1) → (0,1) → (0,0). The pivot at the centre of (1,1) falls in a
        // 1 s gap, and the leg through (0,1) runs 7 cm south of the centres (wander and
        // jitter): every sample that is left lies within the loop radius (0.2 m) of (1,0) or
        // (0,0). Only the gap hides that the robot reached a cell centre; it is not cut.
        let g = grid();
        let before: Vec<(f64, f64)> = (0..=6).map(|i| (0.75, 0.25 + 0.052 * i as f64)).collect();
        let mut after: Vec<(f64, f64)> = (0..=9).map(|i| (0.7 - 0.05 * i as f64, 0.68)).collect();
        after.extend([(0.15, 0.68), (0.17, 0.62), (0.2, 0.6), (0.25, 0.58)]);
        after.extend((1..=6).map(|i| (0.25, 0.55 - 0.05 * i as f64)));
        after.extend([(0.25, 0.25); 8]);
        let t = timed(&before, 1.0, &after);
        let c = clean_track(&g, &t, &CleanOptions::default()).unwrap();
        assert_eq!(
            c.route.cells(),
            &cells(&[(1, 0), (1, 1), (0, 1), (0, 0)])[..]
        );
        // Seen without the gap, the same samples would be a shallow excursion: the gap decides.
        let seen: Vec<(f64, f64, f64)> = t
            .iter()
            .enumerate()
            .map(|(i, p)| (i as f64 * 0.1, p.1, p.2))
            .collect();
        let c = clean_track(&g, &seen, &CleanOptions::default()).unwrap();
        assert_eq!(c.route.cells(), &cells(&[(1, 0), (0, 0)])[..]);
    }

    #[test]
    fn untimed_tracks_work() {
        let g = grid();
        let route = cells(L);
        let t: Vec<(f64, f64)> = centre_track(&g, &route)
            .iter()
            .map(|p| (p.1, p.2))
            .collect();
        let c = clean_untimed(&g, &t, &CleanOptions::default()).unwrap();
        assert_eq!(c.route.cells(), &route[..]);
    }

    /// Line numbers as the CLI names them (a header on line 1, then one sample a line).
    fn line(i: usize) -> String {
        format!("line {}", i + 2)
    }

    #[test]
    fn a_track_that_starts_outside_the_arena_is_refused_as_leaving_it() {
        // Lines 2–30 (samples 0–28) shifted 20 m east: the localisation was wrong, then
        // jumped to the right place. Not a jump at line 31: the start is outside.
        let g = grid();
        let mut t: Vec<_> = (0..60)
            .map(|i| (i as f64 * 0.1, 0.3 + i as f64 * 0.04, 0.25))
            .collect();
        for p in t.iter_mut().take(29) {
            p.1 += 20.0;
        }
        let e = clean_track(&g, &t, &CleanOptions::default()).unwrap_err();
        assert!(
            matches!(
                e,
                CleanError::StartsOutside {
                    first: 0,
                    last: 28,
                    ..
                }
            ),
            "{e:?}"
        );
        let m = e.describe(&line);
        assert!(
            m.starts_with("line 2 to line 30: the track leaves the arena"),
            "{m}"
        );
        assert!(m.contains("starts outside"), "{m}");
        // Coming in without a jump: still the start outside, named.
        let t: Vec<_> = (0..60)
            .map(|i| (i as f64 * 0.1, -0.5 + i as f64 * 0.04, 0.25))
            .collect();
        let e = clean_track(&g, &t, &CleanOptions::default()).unwrap_err();
        assert!(
            matches!(
                e,
                CleanError::StartsOutside {
                    first: 0,
                    last: 9,
                    ..
                }
            ),
            "{e:?}"
        );
        // Out of the arena by walking, back by a jump: it left the arena first.
        let mut t: Vec<_> = (0..60)
            .map(|i| (i as f64 * 0.1, 3.0 + i as f64 * 0.03, 0.25))
            .collect();
        for p in t.iter_mut().skip(45) {
            p.1 = 3.5;
        }
        let e = clean_track(&g, &t, &CleanOptions::default()).unwrap_err();
        assert!(
            matches!(e, CleanError::LeavesArena { sample: 37, .. }),
            "{e:?}"
        );
        // A jump inside the arena is still a jump.
        let mut t: Vec<_> = (0..30)
            .map(|i| (i as f64 * 0.1, 0.3 + i as f64 * 0.01, 0.25))
            .collect();
        for p in t.iter_mut().take(15) {
            p.2 += 2.0;
        }
        assert!(matches!(
            clean_track(&g, &t, &CleanOptions::default()),
            Err(CleanError::Jump { sample: 15, .. })
        ));
    }

    #[test]
    fn repeated_times_are_counted_and_times_that_never_advance_are_refused() {
        let g = grid();
        let route = cells(L);
        let mut t = centre_track(&g, &route);
        let clean = clean_track(&g, &t, &CleanOptions::default()).unwrap();
        assert_eq!(clean.repeated_times, 0);
        // Sample 59 (line 61) with the time of sample 58: harmless, counted.
        t[59].0 = t[58].0;
        t[30].0 = t[29].0;
        let c = clean_track(&g, &t, &CleanOptions::default()).unwrap();
        assert_eq!(c.route, clean.route);
        assert_eq!(c.repeated_times, 2);
        // Every t = 0: speeds and gaps mean nothing.
        let still: Vec<_> = t.iter().map(|p| (0.0, p.1, p.2)).collect();
        let e = clean_track(&g, &still, &CleanOptions::default()).unwrap_err();
        assert_eq!(
            e,
            CleanError::TimesDoNotAdvance {
                last: t.len() - 1,
                t: 0.0
            }
        );
        let m = e.describe(&line);
        assert!(m.starts_with("line 2 to line "), "{m}");
        assert!(m.contains("timestamps do not advance"), "{m}");
        // Without times the same samples are a track.
        let untimed: Vec<_> = t.iter().map(|p| (p.1, p.2)).collect();
        let c = clean_untimed(&g, &untimed, &CleanOptions::default()).unwrap();
        assert_eq!(c.route.cells(), &route[..]);
        assert_eq!(c.repeated_times, 0);
    }
}
