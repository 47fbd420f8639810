//! What `apprentice sim` leaves in its output directory: the demonstration and the model the
//! daemon wrote (copied out of its state directory), the learner's SVG figures, and the
//! summary JSON. (The serial captures are written there by hw-mocks itself.)

use std::path::{Path, PathBuf};

use crate::daemon::StateDir;
use crate::learn::grid::Cell as LCell;
use crate::learn::model::Model;
use crate::learn::svg;

use super::summary::{CellPair, Summary};

/// File names in the output directory.
pub const DEMONSTRATION: &str = "demonstration.csv";
pub const MODEL: &str = "model.json";

/// Every file name a run writes (the captures are replaced by hw-mocks itself).
pub const WRITTEN: [&str; 9] = [
    DEMONSTRATION,
    MODEL,
    "reward.svg",
    "policy.svg",
    "policy-blocked.svg",
    "route-taught.svg",
    "route-detour.svg",
    "route-other-start.svg",
    "summary.json",
];

/// Removes what an earlier run left in `out` under the names this one writes (nothing else).
pub fn remove_previous(out: &Path) -> Result<(), String> {
    for name in WRITTEN {
        let p = out.join(name);
        match std::fs::remove_file(&p) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(format!("cannot remove the old {}: {e}", p.display())),
        }
    }
    Ok(())
}

pub fn load_model(path: &Path) -> Result<Model, String> {
    Model::load(path).map_err(|e| format!("the daemon's model: {e}"))
}

/// The daemon's report of its newest learn (`models/*.learn.json`: what `apprentice learn`
/// prints — the learner's summary, what cleaning did, where the model went).
pub fn learn_report(state: &StateDir) -> Result<serde_json::Value, String> {
    let dir = state.models();
    let mut reports: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| format!("cannot read {}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.to_str().is_some_and(|s| s.ends_with(".learn.json")))
        .collect();
    // Names are UTC stamps: the last in order is the newest.
    reports.sort();
    let path = reports
        .pop()
        .ok_or_else(|| format!("no learn report in {}", dir.display()))?;
    let text = std::fs::read_to_string(&path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// The cells of a report's `demo_cells` (`[[col,row],…]`); empty where it has none.
pub fn report_cells(report: &serde_json::Value) -> Vec<CellPair> {
    report["demo_cells"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|c| {
            let col = u32::try_from(c[0].as_u64()?).ok()?;
            let row = u32::try_from(c[1].as_u64()?).ok()?;
            Some([col, row])
        })
        .collect()
}

/// The newest finished demonstration in the state directory.
fn newest_demo(dir: &Path) -> Option<PathBuf> {
    let mut csvs: Vec<PathBuf> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .collect();
    // Names are UTC stamps: the last in order is the newest.
    csvs.sort();
    csvs.pop()
}

/// Copies the demonstration and the model into `out`; returns their names (None: not there).
pub fn copy_outputs(
    state: &StateDir,
    out: &Path,
) -> Result<(Option<String>, Option<String>), String> {
    let copy = |from: &Path, name: &str| -> Result<Option<String>, String> {
        std::fs::copy(from, out.join(name)).map_err(|e| {
            format!(
                "cannot copy {} to {}: {e}",
                from.display(),
                out.join(name).display()
            )
        })?;
        Ok(Some(name.to_string()))
    };
    let demo = match newest_demo(&state.demos()) {
        Some(p) => copy(&p, DEMONSTRATION)?,
        None => None,
    };
    let model = if state.model().exists() {
        copy(&state.model(), MODEL)?
    } else {
        None
    };
    Ok((demo, model))
}

fn cells(pairs: &[CellPair]) -> Vec<LCell> {
    pairs.iter().map(|p| LCell::new(p[0], p[1])).collect()
}

/// The figures: reward surface, policy (free and with the blocked corner), and the routes —
/// taught vs driven, the detour around the blocked corner, the drive from the other start.
/// Returns the names written. Without a model nothing can be drawn (an empty list).
pub fn plots(out: &Path, s: &Summary, corner: hw_mocks::Cell) -> Result<Vec<String>, String> {
    let path = out.join(MODEL);
    if s.learned.is_none() || !path.exists() {
        return Ok(Vec::new());
    }
    let model = load_model(&path)?;
    let grid = model.grid().map_err(|e| e.to_string())?;
    let goal = model.destination;
    let corner = LCell::new(corner.col, corner.row);
    let mut written = Vec::new();
    let mut write = |name: &str, text: String| -> Result<(), String> {
        std::fs::write(out.join(name), text)
            .map_err(|e| format!("cannot write {}: {e}", out.join(name).display()))?;
        written.push(name.to_string());
        Ok(())
    };
    write(
        "reward.svg",
        svg::reward_surface(&model).map_err(|e| e.to_string())?,
    )?;
    write(
        "policy.svg",
        svg::policy_arrows(&model, &[]).map_err(|e| e.to_string())?,
    )?;
    write(
        "policy-blocked.svg",
        svg::policy_arrows(&model, &[corner]).map_err(|e| e.to_string())?,
    )?;
    let taught = model.demo_cells.clone();
    let run_cells = |name: &str| {
        s.runs
            .iter()
            .find(|r| r.name == name)
            .map(|r| cells(&r.cells))
    };
    let taught_trace = svg::Trace {
        label: "taught",
        cells: &taught,
        colour: svg::TAUGHT,
        dashed: true,
    };
    if let Some(c) = run_cells("taught") {
        let traces = [
            taught_trace,
            svg::Trace {
                label: "driven",
                cells: &c,
                colour: svg::PLANNED,
                dashed: false,
            },
        ];
        write(
            "route-taught.svg",
            svg::routes(
                &grid,
                "Taught route and the robot's drive",
                &traces,
                &[],
                goal,
            ),
        )?;
    }
    if let Some(c) = run_cells("blocked corner") {
        let traces = [
            taught_trace,
            svg::Trace {
                label: "detour",
                cells: &c,
                colour: svg::DETOUR,
                dashed: false,
            },
        ];
        write(
            "route-detour.svg",
            svg::routes(
                &grid,
                "A taught corner blocked: bump, re-plan, detour",
                &traces,
                &[corner],
                goal,
            ),
        )?;
    }
    if let Some(c) = run_cells("other start") {
        let traces = [
            taught_trace,
            svg::Trace {
                label: "other start",
                cells: &c,
                colour: svg::OTHER,
                dashed: false,
            },
        ];
        write(
            "route-other-start.svg",
            svg::routes(
                &grid,
                "From another start: joining the taught route",
                &traces,
                &[],
                goal,
            ),
        )?;
    }
    Ok(written)
}

/// Writes the summary JSON (pretty, with a final newline).
pub fn write_summary(path: &Path, s: &Summary) -> Result<(), String> {
    let mut text = serde_json::to_string_pretty(s).map_err(|e| format!("summary: {e}"))?;
    text.push('\n');
    std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))
}
