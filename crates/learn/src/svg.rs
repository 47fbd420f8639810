//! SVG figures like the paper's: the reward surface, the policy as arrows, taught and planned
//! routes — and a line chart for the timing figure. Plain SVG 1.1 text, no dependencies.
//!
//! The grid is drawn in the world's orientation: row 0 at the bottom (y up), column 0 at the
//! left; cells are labelled `(col,row)` on the axes.

use crate::basis::{axis_coordinate, BasisKind};
use crate::grid::{Cell, Grid, Move};
use crate::model::{Model, ModelError};
use std::fmt::Write;

/// A route to draw: label, cells, colour, dashed.
#[derive(Clone, Copy, Debug)]
pub struct Trace<'a> {
    pub label: &'a str,
    pub cells: &'a [Cell],
    pub colour: &'a str,
    pub dashed: bool,
}

/// Colours used for traces: taught, planned, detour, other.
pub const TAUGHT: &str = "#1f5fbf";
pub const PLANNED: &str = "#d62728";
pub const DETOUR: &str = "#ff7f0e";
pub const OTHER: &str = "#2ca02c";

const CELL_PX: f64 = 44.0;
const MARGIN: f64 = 48.0;

/// Pixel geometry of a grid figure.
struct Frame {
    nx: u32,
    ny: u32,
    cell: f64,
    left: f64,
    top: f64,
    width: f64,
    height: f64,
}

impl Frame {
    fn new(grid: &Grid, extra_right: f64) -> Frame {
        // Large grids get smaller cells so the figure stays a sensible size.
        let cell = (CELL_PX * 12.0 / grid.nx().max(grid.ny()) as f64).clamp(6.0, CELL_PX);
        let w = cell * grid.nx() as f64;
        let h = cell * grid.ny() as f64;
        Frame {
            nx: grid.nx(),
            ny: grid.ny(),
            cell,
            left: MARGIN,
            top: MARGIN,
            width: w + 2.0 * MARGIN + extra_right,
            height: h + 2.0 * MARGIN,
        }
    }

    /// Top-left pixel of a cell.
    fn corner(&self, c: Cell) -> (f64, f64) {
        (
            self.left + c.col as f64 * self.cell,
            self.top + (self.ny - 1 - c.row) as f64 * self.cell,
        )
    }

    fn centre(&self, c: Cell) -> (f64, f64) {
        let (x, y) = self.corner(c);
        (x + self.cell / 2.0, y + self.cell / 2.0)
    }

    /// Pixel of a point given in cell units (0..nx, 0..ny, y up).
    fn at(&self, cx: f64, cy: f64) -> (f64, f64) {
        (
            self.left + cx * self.cell,
            self.top + (self.ny as f64 - cy) * self.cell,
        )
    }
}

fn open(out: &mut String, width: f64, height: f64, title: &str) {
    let _ = write!(
        out,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.0}\" height=\"{height:.0}\" \
         viewBox=\"0 0 {width:.0} {height:.0}\" font-family=\"sans-serif\" font-size=\"11\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"{:.1}\" y=\"20\" font-size=\"14\" text-anchor=\"middle\">{}</text>\n",
        width / 2.0,
        escape(title)
    );
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// Grid lines and axis labels.
fn grid_lines(out: &mut String, f: &Frame) {
    let step = (f.nx.max(f.ny) / 10).max(1);
    for c in 0..=f.nx {
        let (x, y0) = f.at(c as f64, 0.0);
        let (_, y1) = f.at(c as f64, f.ny as f64);
        let _ = writeln!(
            out,
            "<line x1=\"{x:.1}\" y1=\"{y0:.1}\" x2=\"{x:.1}\" y2=\"{y1:.1}\" stroke=\"#999\" stroke-width=\"0.5\"/>"
        );
        if c < f.nx && c % step == 0 {
            let _ = writeln!(
                out,
                "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{c}</text>",
                x + f.cell / 2.0,
                y0 + 14.0
            );
        }
    }
    for r in 0..=f.ny {
        let (x0, y) = f.at(0.0, r as f64);
        let (x1, _) = f.at(f.nx as f64, r as f64);
        let _ = writeln!(
            out,
            "<line x1=\"{x0:.1}\" y1=\"{y:.1}\" x2=\"{x1:.1}\" y2=\"{y:.1}\" stroke=\"#999\" stroke-width=\"0.5\"/>"
        );
        if r < f.ny && r % step == 0 {
            let _ = writeln!(
                out,
                "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">{r}</text>",
                x0 - 5.0,
                y - f.cell / 2.0 + 4.0
            );
        }
    }
    let (x, y) = f.at(f.nx as f64 / 2.0, 0.0);
    let _ = writeln!(out, "<text x=\"{x:.1}\" y=\"{:.1}\" text-anchor=\"middle\">col</text>", y + 30.0);
    let (x, y) = f.at(0.0, f.ny as f64 / 2.0);
    let _ = writeln!(
        out,
        "<text x=\"{:.1}\" y=\"{y:.1}\" text-anchor=\"middle\" transform=\"rotate(-90 {:.1} {y:.1})\">row</text>",
        x - 30.0,
        x - 30.0
    );
}

/// Viridis-like colour for `t` in `[0, 1]`.
fn colour(t: f64) -> String {
    const STOPS: [(f64, f64, f64); 6] = [
        (68.0, 1.0, 84.0),
        (65.0, 68.0, 135.0),
        (42.0, 120.0, 142.0),
        (34.0, 168.0, 132.0),
        (122.0, 209.0, 81.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let x = t * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    format!(
        "rgb({:.0},{:.0},{:.0})",
        a.0 + f * (b.0 - a.0),
        a.1 + f * (b.1 - a.1),
        a.2 + f * (b.2 - a.2)
    )
}

fn polyline(out: &mut String, f: &Frame, t: &Trace, width: f64, offset: f64) {
    if t.cells.is_empty() {
        return;
    }
    let pts: Vec<String> = t
        .cells
        .iter()
        .map(|c| {
            let (x, y) = f.centre(*c);
            format!("{:.1},{:.1}", x + offset, y + offset)
        })
        .collect();
    let dash = if t.dashed { " stroke-dasharray=\"6 4\"" } else { "" };
    let _ = writeln!(
        out,
        "<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"{width:.1}\" \
         stroke-linejoin=\"round\" stroke-linecap=\"round\"{dash}/>",
        pts.join(" "),
        t.colour
    );
    let (x, y) = f.centre(t.cells[0]);
    let _ = writeln!(
        out,
        "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"{:.1}\" fill=\"{}\"/>",
        x + offset,
        y + offset,
        width * 1.6,
        t.colour
    );
}

fn blocked_cells(out: &mut String, f: &Frame, blocked: &[Cell]) {
    for &b in blocked {
        let (x, y) = f.corner(b);
        let _ = writeln!(
            out,
            "<rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"{c:.1}\" height=\"{c:.1}\" fill=\"#333\"/>\
             <line x1=\"{x:.1}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"white\" stroke-width=\"1.5\"/>\
             <line x1=\"{:.1}\" y1=\"{y:.1}\" x2=\"{x:.1}\" y2=\"{:.1}\" stroke=\"white\" stroke-width=\"1.5\"/>",
            x + f.cell,
            y + f.cell,
            x + f.cell,
            y + f.cell,
            c = f.cell
        );
    }
}

fn goal_marker(out: &mut String, f: &Frame, goal: Cell) {
    let (x, y) = f.centre(goal);
    let r = f.cell * 0.3;
    let _ = writeln!(
        out,
        "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"{r:.1}\" fill=\"none\" stroke=\"black\" stroke-width=\"2\"/>\
         <circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"{:.1}\" fill=\"black\"/>",
        r * 0.35
    );
}

/// The reward surface: a heat map of the reward per cell with contour lines (traced on the
/// continuous Legendre surface, or between cell centres for the indicator basis), a colour
/// bar, and the taught route. For rewards that depend on the direction of travel, the
/// position part is drawn.
pub fn reward_surface(model: &Model) -> Result<String, ModelError> {
    let grid = model.grid()?;
    let space = model.space()?;
    let basis = space.basis();
    let d0 = basis.dim();
    let pos = &model.coefficients[..d0];
    let values: Vec<f64> = (0..grid.len()).map(|s| basis.eval(pos, s)).collect();
    // Colour by rank (the value's quantile): a learned surface is often nearly flat along the
    // route and dives steeply far from it, and a linear scale would show only the dive. The
    // colour bar gives the values at the quantiles; contours are drawn at quantile levels.
    let mut sorted = values.clone();
    sorted.sort_by(f64::total_cmp);
    let quantile = |q: f64| sorted[((sorted.len() - 1) as f64 * q.clamp(0.0, 1.0)).round() as usize];
    let rank = |v: f64| {
        let below = sorted.partition_point(|x| *x < v);
        let upto = sorted.partition_point(|x| *x <= v);
        let mid = (below + upto) as f64 / 2.0;
        if sorted.len() > 1 { mid / (sorted.len() - 1) as f64 } else { 0.5 }
    };
    let f = Frame::new(&grid, 90.0);
    let mut out = String::new();
    let title = match model.order {
        Some(n) => format!("Reward surface — Legendre order {n}, {} rewards", model.reward.name()),
        None => format!("Reward surface — indicator basis, {} rewards", model.reward.name()),
    };
    open(&mut out, f.width, f.height, &title);
    for c in grid.cells() {
        let (x, y) = f.corner(c);
        let v = grid.index(c).map_or(0.0, |i| values[i]);
        let _ = writeln!(
            out,
            "<rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"{w:.1}\" height=\"{w:.1}\" fill=\"{}\"><title>{c}: {v:.4}</title></rect>",
            colour(rank(v)),
            w = f.cell
        );
    }
    // Contours: sample the surface on a finer lattice (Legendre), or at the cell centres.
    let (sx, sy, field): (usize, usize, Vec<f64>) = if basis.kind() == BasisKind::Legendre {
        let k = (60 / grid.nx().max(grid.ny()) as usize).clamp(2, 8);
        let (sx, sy) = (grid.nx() as usize * k, grid.ny() as usize * k);
        let mut field = Vec::with_capacity(sx * sy);
        for j in 0..sy {
            for i in 0..sx {
                let xt = axis_coordinate(i as u32, sx as u32);
                let yt = axis_coordinate(j as u32, sy as u32);
                field.push(basis.eval_continuous(pos, xt, yt).unwrap_or(0.0));
            }
        }
        (sx, sy, field)
    } else {
        (grid.nx() as usize, grid.ny() as usize, values.clone())
    };
    let scale_x = grid.nx() as f64 / sx as f64;
    let scale_y = grid.ny() as f64 / sy as f64;
    for level in 1..8 {
        let v = quantile(level as f64 / 8.0);
        let mut d = String::new();
        for (a, b) in contour_segments(&field, sx, sy, v) {
            // Sample (i, j) sits at the centre of its sub-cell.
            let (x0, y0) = f.at((a.0 + 0.5) * scale_x, (a.1 + 0.5) * scale_y);
            let (x1, y1) = f.at((b.0 + 0.5) * scale_x, (b.1 + 0.5) * scale_y);
            let _ = write!(d, "M{x0:.1} {y0:.1}L{x1:.1} {y1:.1}");
        }
        if !d.is_empty() {
            let _ = writeln!(
                out,
                "<path d=\"{d}\" fill=\"none\" stroke=\"white\" stroke-width=\"0.8\" stroke-opacity=\"0.8\"/>"
            );
        }
    }
    grid_lines(&mut out, &f);
    let taught = Trace {
        label: "taught",
        cells: &model.demo_cells,
        colour: "white",
        dashed: true,
    };
    polyline(&mut out, &f, &taught, 1.5, 0.0);
    goal_marker(&mut out, &f, model.destination);
    // Colour bar.
    let bx = f.left + f.nx as f64 * f.cell + 30.0;
    let bh = f.ny as f64 * f.cell;
    for i in 0..50 {
        let t = i as f64 / 50.0;
        let _ = writeln!(
            out,
            "<rect x=\"{bx:.1}\" y=\"{:.1}\" width=\"14\" height=\"{:.2}\" fill=\"{}\"/>",
            f.top + bh * (1.0 - t - 0.02),
            bh / 50.0 + 0.5,
            colour(t + 0.01)
        );
    }
    for q in [0.0, 0.25, 0.5, 0.75, 1.0] {
        let _ = writeln!(
            out,
            "<text x=\"{:.1}\" y=\"{:.1}\">{:.3}</text>",
            bx + 18.0,
            f.top + bh * (1.0 - q) + 4.0,
            quantile(q)
        );
    }
    let _ = writeln!(
        out,
        "<text x=\"{bx:.1}\" y=\"{:.1}\">reward (by rank)</text>",
        f.top - 8.0
    );
    out.push_str("</svg>\n");
    Ok(out)
}

/// Segments of the iso-line `f = level` of a sampled field (marching squares), in sample
/// coordinates.
fn contour_segments(field: &[f64], nx: usize, ny: usize, level: f64) -> Vec<((f64, f64), (f64, f64))> {
    let at = |i: usize, j: usize| field[j * nx + i];
    let mut segs = Vec::new();
    if nx < 2 || ny < 2 {
        return segs;
    }
    for j in 0..ny - 1 {
        for i in 0..nx - 1 {
            // Corners counter-clockwise from bottom-left.
            let c = [at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)];
            let p = [
                (i as f64, j as f64),
                (i as f64 + 1.0, j as f64),
                (i as f64 + 1.0, j as f64 + 1.0),
                (i as f64, j as f64 + 1.0),
            ];
            // Crossing points on the four edges.
            let mut cross = Vec::with_capacity(4);
            for e in 0..4 {
                let (a, b) = (e, (e + 1) % 4);
                if (c[a] >= level) != (c[b] >= level) {
                    let t = (level - c[a]) / (c[b] - c[a]);
                    cross.push((p[a].0 + t * (p[b].0 - p[a].0), p[a].1 + t * (p[b].1 - p[a].1)));
                }
            }
            match cross.len() {
                2 => segs.push((cross[0], cross[1])),
                // A saddle: pair the crossings by the centre's side.
                4 => {
                    let centre = c.iter().sum::<f64>() / 4.0;
                    if (centre >= level) == (c[0] >= level) {
                        segs.push((cross[0], cross[3]));
                        segs.push((cross[1], cross[2]));
                    } else {
                        segs.push((cross[0], cross[1]));
                        segs.push((cross[2], cross[3]));
                    }
                }
                _ => {}
            }
        }
    }
    segs
}

/// The optimal policy as an arrow per cell (with `blocked` cells voided), the taught cells
/// shaded, the destination marked.
pub fn policy_arrows(model: &Model, blocked: &[Cell]) -> Result<String, ModelError> {
    let grid = model.grid()?;
    let mut planner = model.planner()?;
    let start = model.demo_cells[0];
    let _ = planner.replan(start, blocked);
    let f = Frame::new(&grid, 0.0);
    let mut out = String::new();
    let title = if blocked.is_empty() {
        "Policy of the learned reward".to_string()
    } else {
        format!("Policy with {} blocked cell(s)", blocked.len())
    };
    open(&mut out, f.width, f.height, &title);
    for c in &model.demo_cells {
        let (x, y) = f.corner(*c);
        let _ = writeln!(
            out,
            "<rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"{w:.1}\" height=\"{w:.1}\" fill=\"#cfe0f7\"/>",
            w = f.cell
        );
    }
    blocked_cells(&mut out, &f, blocked);
    grid_lines(&mut out, &f);
    let len = f.cell * 0.36;
    for c in grid.cells() {
        let Some(m) = planner.next_move(c) else {
            continue;
        };
        if blocked.contains(&c) {
            continue;
        }
        let (cx, cy) = f.centre(c);
        let (dx, dy) = match m {
            Move::East => (1.0, 0.0),
            Move::West => (-1.0, 0.0),
            Move::North => (0.0, -1.0),
            Move::South => (0.0, 1.0),
        };
        let (x0, y0) = (cx - dx * len, cy - dy * len);
        let (x1, y1) = (cx + dx * len, cy + dy * len);
        // Arrow head.
        let h = len * 0.45;
        let (px, py) = (-dy, dx);
        let _ = writeln!(
            out,
            "<line x1=\"{x0:.1}\" y1=\"{y0:.1}\" x2=\"{x1:.1}\" y2=\"{y1:.1}\" stroke=\"black\" stroke-width=\"1.4\"/>\
             <polygon points=\"{x1:.1},{y1:.1} {:.1},{:.1} {:.1},{:.1}\" fill=\"black\"/>",
            x1 - dx * h + px * h * 0.6,
            y1 - dy * h + py * h * 0.6,
            x1 - dx * h - px * h * 0.6,
            y1 - dy * h - py * h * 0.6
        );
    }
    goal_marker(&mut out, &f, model.destination);
    out.push_str("</svg>\n");
    Ok(out)
}

/// Routes on the grid: typically the taught route and the planned one (and a detour), with
/// the blocked cells, a legend, the destination marked.
pub fn routes(grid: &Grid, title: &str, traces: &[Trace], blocked: &[Cell], goal: Cell) -> String {
    let f = Frame::new(grid, 130.0);
    let mut out = String::new();
    open(&mut out, f.width, f.height, title);
    blocked_cells(&mut out, &f, blocked);
    grid_lines(&mut out, &f);
    for (i, t) in traces.iter().enumerate() {
        // Offset each trace a little so overlapping legs stay visible.
        let off = (i as f64 - (traces.len() as f64 - 1.0) / 2.0) * 3.0;
        polyline(&mut out, &f, t, 3.0, off);
    }
    goal_marker(&mut out, &f, goal);
    let lx = f.left + f.nx as f64 * f.cell + 20.0;
    for (i, t) in traces.iter().enumerate() {
        let y = f.top + 14.0 + i as f64 * 20.0;
        let dash = if t.dashed { " stroke-dasharray=\"6 4\"" } else { "" };
        let _ = writeln!(
            out,
            "<line x1=\"{lx:.1}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{y:.1}\" stroke=\"{}\" stroke-width=\"3\"{dash}/>\
             <text x=\"{:.1}\" y=\"{:.1}\">{}</text>",
            lx + 24.0,
            t.colour,
            lx + 30.0,
            y + 4.0,
            escape(t.label)
        );
    }
    out.push_str("</svg>\n");
    out
}

/// One line of a chart.
#[derive(Clone, Debug)]
pub struct Series {
    pub label: String,
    pub colour: String,
    pub dashed: bool,
    /// `(x, y)`; points with non-finite or (on a log axis) non-positive `y` are skipped.
    pub points: Vec<(f64, f64)>,
}

/// A line chart with markers (log scale on y if `log_y`).
pub fn line_chart(title: &str, x_label: &str, y_label: &str, series: &[Series], log_y: bool) -> String {
    let (w, h) = (520.0, 360.0);
    let (l, r, t, b) = (70.0, 160.0, 40.0, 50.0);
    let pts = series.iter().flat_map(|s| s.points.iter()).filter(|p| {
        p.0.is_finite() && p.1.is_finite() && (!log_y || p.1 > 0.0)
    });
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for p in pts {
        let y = if log_y { p.1.log10() } else { p.1 };
        x0 = x0.min(p.0);
        x1 = x1.max(p.0);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    if log_y {
        y0 = y0.floor();
        y1 = y1.ceil().max(y0 + 1.0);
    } else {
        y0 = y0.min(0.0);
        y1 = if y1 > y0 { y1 * 1.05 } else { y0 + 1.0 };
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    let px = |x: f64| l + (x - x0) / (x1 - x0) * (w - l - r);
    let py = |y: f64| {
        let y = if log_y { y.log10() } else { y };
        t + (1.0 - (y - y0) / (y1 - y0)) * (h - t - b)
    };
    let mut out = String::new();
    open(&mut out, w, h, title);
    let _ = writeln!(
        out,
        "<rect x=\"{l}\" y=\"{t}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"black\"/>",
        w - l - r,
        h - t - b
    );
    // Y ticks.
    let ticks: Vec<f64> = if log_y {
        (y0 as i32..=y1 as i32).map(|e| 10f64.powi(e)).collect()
    } else {
        (0..=5).map(|i| y0 + (y1 - y0) * i as f64 / 5.0).collect()
    };
    for v in ticks {
        let y = py(v);
        let _ = writeln!(
            out,
            "<line x1=\"{l}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{y:.1}\" stroke=\"#ddd\"/>\
             <text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>",
            w - r,
            l - 5.0,
            y + 4.0,
            tick_label(v)
        );
    }
    for i in 0..=5 {
        let v = x0 + (x1 - x0) * i as f64 / 5.0;
        let x = px(v);
        let _ = writeln!(
            out,
            "<text x=\"{x:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>",
            h - b + 16.0,
            tick_label(v)
        );
    }
    let _ = writeln!(
        out,
        "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>\
         <text x=\"16\" y=\"{:.1}\" text-anchor=\"middle\" transform=\"rotate(-90 16 {:.1})\">{}</text>",
        (l + w - r) / 2.0,
        h - 12.0,
        escape(x_label),
        (t + h - b) / 2.0,
        (t + h - b) / 2.0,
        escape(y_label)
    );
    for (i, s) in series.iter().enumerate() {
        let ok: Vec<&(f64, f64)> = s
            .points
            .iter()
            .filter(|p| p.0.is_finite() && p.1.is_finite() && (!log_y || p.1 > 0.0))
            .collect();
        let line: Vec<String> = ok.iter().map(|p| format!("{:.1},{:.1}", px(p.0), py(p.1))).collect();
        let dash = if s.dashed { " stroke-dasharray=\"5 3\"" } else { "" };
        let _ = writeln!(
            out,
            "<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"2\"{dash}/>",
            line.join(" "),
            s.colour
        );
        for p in &ok {
            let _ = writeln!(
                out,
                "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"3\" fill=\"{}\"/>",
                px(p.0),
                py(p.1),
                s.colour
            );
        }
        let ly = t + 12.0 + i as f64 * 18.0;
        let lx = w - r + 10.0;
        let _ = writeln!(
            out,
            "<line x1=\"{lx:.1}\" y1=\"{ly:.1}\" x2=\"{:.1}\" y2=\"{ly:.1}\" stroke=\"{}\" stroke-width=\"2\"{dash}/>\
             <text x=\"{:.1}\" y=\"{:.1}\">{}</text>",
            lx + 20.0,
            s.colour,
            lx + 25.0,
            ly + 4.0,
            escape(&s.label)
        );
    }
    out.push_str("</svg>\n");
    out
}

fn tick_label(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(0.01..10000.0).contains(&a) {
        format!("{v:.0e}")
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn marching_squares_finds_a_circle() {
        // f = distance from the centre of a 21×21 lattice; the level 5 iso-line is a closed
        // ring of segments all about 5 from the centre.
        let n = 21;
        let field: Vec<f64> = (0..n * n)
            .map(|k| {
                let (i, j) = ((k % n) as f64 - 10.0, (k / n) as f64 - 10.0);
                i.hypot(j)
            })
            .collect();
        let segs = contour_segments(&field, n, n, 5.0);
        assert!(segs.len() > 20);
        for (a, b) in segs {
            for p in [a, b] {
                let r = (p.0 - 10.0).hypot(p.1 - 10.0);
                assert!((r - 5.0).abs() < 0.2, "{p:?} at {r}");
            }
        }
    }

    #[test]
    fn colours_run_from_purple_to_yellow() {
        assert_eq!(colour(0.0), "rgb(68,1,84)");
        assert_eq!(colour(1.0), "rgb(253,231,37)");
        assert_eq!(colour(f64::NAN), "rgb(68,1,84)");
    }

    #[test]
    fn a_chart_has_every_series() {
        let s = [
            Series {
                label: "a & b".into(),
                colour: "red".into(),
                dashed: false,
                points: vec![(25.0, 0.5), (100.0, 2.0)],
            },
            Series {
                label: "c".into(),
                colour: "blue".into(),
                dashed: true,
                points: vec![(25.0, 0.0), (100.0, f64::NAN)],
            },
        ];
        let svg = line_chart("t", "states", "ms", &s, true);
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>\n"));
        assert!(svg.contains("a &amp; b") && svg.contains(">c<"));
        assert_eq!(svg.matches("<circle").count(), 2);
    }
}
