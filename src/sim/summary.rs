//! The `apprentice sim` summary (DESIGN.md contract): `taught_cells`, `learned` (the `learn`
//! summary), `runs: [{name, start, blocked, replans, cells, reached_goal, time_s}]`, plus what
//! a reader of the output directory wants to know (seed, times, files).

use serde::Serialize;

/// A cell as the contracts print it: `[col, row]`.
pub type CellPair = [u32; 2];

pub fn pair(c: hw_mocks::Cell) -> CellPair {
    [c.col, c.row]
}

/// One autonomous drive.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Run {
    pub name: String,
    pub start: CellPair,
    /// Cells blocked in the room during this run.
    pub blocked: Vec<CellPair>,
    /// Re-plans the daemon made during the drive.
    pub replans: u32,
    /// Bumps the daemon reported.
    pub bumps: u32,
    /// The cells the robot really drove through (ground truth), in order.
    pub cells: Vec<CellPair>,
    pub reached_goal: bool,
    /// Simulated seconds from the drive button to the destination (or the failure).
    pub time_s: f64,
    /// The first taught cell the drive reached and from which it followed the taught route to
    /// the destination (`null` if it never did).
    pub joined_route_at: Option<CellPair>,
    /// Why the run failed, if it did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// Files written into the output directory (names relative to it).
#[derive(Debug, Clone, Serialize, PartialEq, Default)]
pub struct Files {
    pub demonstration: Option<String>,
    pub model: Option<String>,
    pub plots: Vec<String>,
    pub captures: Vec<String>,
    pub summary: String,
}

/// The whole run.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Summary {
    /// The cleaned demonstration: the cells the daemon recorded and learned from.
    pub taught_cells: Vec<CellPair>,
    /// The daemon's learn report (`apprentice learn`'s output: summary, cleaning, model).
    pub learned: Option<serde_json::Value>,
    pub runs: Vec<Run>,
    pub seed: u64,
    pub realtime: bool,
    /// Simulated seconds in total.
    pub sim_s: f64,
    /// Wall-clock seconds in total.
    pub wall_s: f64,
    pub files: Files,
    /// The first failure (a phase that did not complete), if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// The taught cell from which `cells` stays on the taught route (in the taught order) up to
/// its end at the destination.
pub fn joined_at(cells: &[CellPair], taught: &[CellPair]) -> Option<CellPair> {
    let last = *cells.last()?;
    if taught.last() != Some(&last) {
        return None;
    }
    // Walk back from the end while the driven cells follow the taught ones backwards.
    let mut ti = taught.len() - 1;
    let mut ci = cells.len() - 1;
    while ci > 0 && ti > 0 && cells[ci - 1] == taught[ti - 1] {
        ci -= 1;
        ti -= 1;
    }
    Some(cells[ci])
}

/// Consecutive duplicates removed.
pub fn dedup(cells: impl IntoIterator<Item = CellPair>) -> Vec<CellPair> {
    let mut out: Vec<CellPair> = Vec::new();
    for c in cells {
        if out.last() != Some(&c) {
            out.push(c);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joining_is_the_start_of_the_taught_suffix() {
        let taught = [[0, 0], [1, 0], [2, 0], [2, 1]];
        assert_eq!(
            joined_at(&[[0, 0], [1, 0], [2, 0], [2, 1]], &taught),
            Some([0, 0])
        );
        assert_eq!(
            joined_at(&[[1, 1], [1, 0], [2, 0], [2, 1]], &taught),
            Some([1, 0])
        );
        assert_eq!(joined_at(&[[3, 1], [2, 1]], &taught), Some([2, 1]));
        assert_eq!(joined_at(&[[3, 1], [3, 2]], &taught), None);
        assert_eq!(joined_at(&[], &taught), None);
        assert_eq!(
            dedup([[1, 1], [1, 1], [2, 1], [1, 1]]),
            vec![[1, 1], [2, 1], [1, 1]]
        );
    }
}
