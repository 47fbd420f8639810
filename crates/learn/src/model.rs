//! The model file: a learned reward with everything needed to plan on it.
//!
//! JSON, one object:
//!
//! ```json
//! { "format": "apprentice-model", "version": 1,
//!   "grid": {"nx": 10, "ny": 10}, "arena": {"xmin": 0, "ymin": 0, "xmax": 5, "ymax": 5},
//!   "basis": "legendre", "order": 3, "reward": "position", "gamma": 0.9,
//!   "coefficients": [...], "demo_cells": [[0,0],[1,0],...], "destination": [9,9],
//!   "learned": {"method": "exact", "reproduced": true, ...},
//!   "crc32": "1a2b3c4d" }
//! ```
//!
//! `crc32` is the CRC-32 (IEEE) of the compact JSON of everything else, so a file changed by
//! anything but this code — a flipped digit, a cut-off end — is refused rather than half
//! trusted. Writing is atomic: a temporary file in the same directory, fsync, rename over the
//! target, fsync of the directory. Reading refuses, with a message naming the problem, files
//! that are not JSON, not a model, of another format version, fail the checksum, or are
//! inconsistent (coefficient count, cells outside the grid, a broken route, γ out of range).
//!
//! Reading is strict: a field of the wrong type, a field this version does not know (a newer
//! writer must raise `version`), or a key given twice is refused with its path
//! (`coefficients[3]`, `grid.nx`) and its line and column. A leading UTF-8 byte-order mark is
//! skipped (the checksum is over the fields, not the bytes). A Legendre `order` is at most the
//! grid's larger side (a higher one gives the same basis), and `null` for the indicator basis;
//! a coefficient's magnitude is at most [`MAX_COEFFICIENT`] (learned ones are at most 1), so
//! the rewards and values planned on stay finite.

use crate::basis::{Basis, BasisKind};
use crate::grid::{Arena, Cell, Grid};
use crate::planner::{Plan, PlanError, Planner};
use crate::reward::{RewardKind, RewardSpace};
use crate::route::Route;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};

pub const FORMAT: &str = "apprentice-model";
/// The format version this code writes and the newest it reads.
pub const VERSION: u32 = 1;
/// Larger files are refused without reading them whole.
pub const MAX_FILE_BYTES: u64 = 256 * 1024 * 1024;
/// Largest coefficient magnitude a model may hold. The learners store `|α| ≤ 1`; with up to
/// `5·64²` Legendre functions (each at most 1 in magnitude) or one indicator per cell, and
/// values `R/(1 − γ)`, this keeps every reward and value the planner computes finite.
pub const MAX_COEFFICIENT: f64 = 1e12;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridSize {
    pub nx: u32,
    pub ny: u32,
}

/// How the model was learned (informative; planning does not read it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearnInfo {
    pub method: String,
    /// The learned policy drives the demonstrated route.
    pub reproduced: bool,
    /// Smallest gap between the route's move and any other (`null` if not finite).
    pub margin: Option<f64>,
    pub iterations: u32,
    pub orders_tried: Vec<u32>,
    pub shaped: bool,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_only_reason: Option<String>,
    pub total_ms: f64,
    pub lp_ms: f64,
}

/// A learned model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Model {
    pub grid: GridSize,
    pub arena: Arena,
    pub basis: BasisKind,
    /// Legendre order (`null` for the indicator basis).
    pub order: Option<u32>,
    pub reward: RewardKind,
    pub gamma: f64,
    pub coefficients: Vec<f64>,
    pub demo_cells: Vec<Cell>,
    pub destination: Cell,
    pub learned: LearnInfo,
}

#[derive(Serialize)]
struct FileOut<'a> {
    format: &'static str,
    version: u32,
    #[serde(flatten)]
    model: &'a Model,
    crc32: String,
}

/// Why a model could not be written, read or used.
#[derive(Debug)]
pub enum ModelError {
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// Not valid JSON (often: truncated).
    Json {
        path: Option<PathBuf>,
        message: String,
    },
    /// Valid JSON but not a model, or a field is missing or of the wrong type.
    Format {
        path: Option<PathBuf>,
        message: String,
    },
    /// Written in another format version (newer, or one no apprentice writes).
    Version { path: Option<PathBuf>, found: u64 },
    /// The content does not match its checksum.
    Checksum {
        path: Option<PathBuf>,
        stored: String,
        computed: String,
    },
    /// The fields contradict each other.
    Invalid {
        path: Option<PathBuf>,
        message: String,
    },
}

fn at(path: &Option<PathBuf>) -> String {
    match path {
        Some(p) => format!("model file {}", p.display()),
        None => "model".to_string(),
    }
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelError::Io { path, source } => write!(f, "model file {}: {source}", path.display()),
            ModelError::Json { path, message } => write!(
                f,
                "{}: not valid JSON ({message}); the file is truncated or corrupt",
                at(path)
            ),
            ModelError::Format { path, message } => write!(f, "{}: {message}", at(path)),
            ModelError::Version { path, found } => {
                let why = if *found > u64::from(VERSION) {
                    "it was written by a newer apprentice"
                } else if *found == 0 {
                    "no apprentice writes version 0 (versions start at 1): the file was written \
                     by another program or is corrupt"
                } else {
                    "it was written by an older apprentice: learn the route again"
                };
                write!(
                    f,
                    "{}: format version {found} is not supported (this apprentice reads version \
                     {VERSION}); {why}",
                    at(path)
                )
            }
            ModelError::Checksum {
                path,
                stored,
                computed,
            } => write!(
                f,
                "{}: checksum mismatch (stored crc32 {}, content gives {computed}): the \
                 file was changed or corrupted after it was written",
                at(path),
                crate::demo::excerpt(stored)
            ),
            ModelError::Invalid { path, message } => write!(f, "{}: {message}", at(path)),
        }
    }
}

impl std::error::Error for ModelError {}

impl Model {
    /// A model for `grid` and `route` with the given reward.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        grid: &Grid,
        basis: BasisKind,
        order: Option<u32>,
        reward: RewardKind,
        gamma: f64,
        coefficients: Vec<f64>,
        route: &Route,
        learned: LearnInfo,
    ) -> Model {
        Model {
            grid: GridSize {
                nx: grid.nx(),
                ny: grid.ny(),
            },
            arena: grid.arena(),
            basis,
            order: if basis == BasisKind::Legendre {
                order
            } else {
                None
            },
            reward,
            gamma,
            coefficients,
            demo_cells: route.cells().to_vec(),
            destination: route.goal(),
            learned: LearnInfo {
                margin: learned.margin.filter(|m| m.is_finite()),
                ..learned
            },
        }
    }

    pub fn grid(&self) -> Result<Grid, ModelError> {
        Grid::new(self.grid.nx, self.grid.ny, self.arena).map_err(|e| invalid(e.to_string()))
    }

    pub fn route(&self) -> Result<Route, ModelError> {
        let grid = self.grid()?;
        Route::new(&grid, self.demo_cells.clone()).map_err(|e| invalid(format!("demo_cells: {e}")))
    }

    /// The basis and reward dependence the coefficients belong to.
    pub fn space(&self) -> Result<RewardSpace, ModelError> {
        let grid = self.grid()?;
        // Above the larger side the degrees per axis are capped (`basis.rs`): the same basis
        // as the larger side, so a file saying more does not say what was learned.
        let side = self.grid.nx.max(self.grid.ny);
        let top = side.min(crate::learn::MAX_ORDER);
        let usable = || {
            format!(
                "a whole number from 1 to {top} (at most the {}x{} grid's larger side)",
                self.grid.nx, self.grid.ny
            )
        };
        let basis = match (self.basis, self.order) {
            (BasisKind::Legendre, Some(n)) if (1..=top).contains(&n) => Basis::legendre(&grid, n),
            (BasisKind::Legendre, Some(n)) => {
                return Err(invalid(format!(
                    "order {n} is not usable with the Legendre basis: it must be {}",
                    usable()
                )));
            }
            (BasisKind::Legendre, None) => {
                return Err(invalid(format!(
                    "order null is not usable with the Legendre basis: it must be {}",
                    usable()
                )));
            }
            (BasisKind::Indicator, Some(n)) => {
                return Err(invalid(format!(
                    "order {n} is given, but an indicator basis has no order: `order` must be null"
                )));
            }
            (BasisKind::Indicator, None) => Basis::indicator(&grid),
        };
        let space = RewardSpace::new(basis, self.reward);
        if space.dim() != self.coefficients.len() {
            let name = self.basis.name();
            return Err(invalid(format!(
                "{} coefficients, but {} {name} basis{} with {} rewards on a {}x{} grid has {}",
                self.coefficients.len(),
                article(name),
                self.order
                    .map(|n| format!(" of order {n}"))
                    .unwrap_or_default(),
                self.reward.name(),
                self.grid.nx,
                self.grid.ny,
                space.dim()
            )));
        }
        Ok(space)
    }

    /// Checks that the fields agree with each other.
    pub fn validate(&self) -> Result<(), ModelError> {
        let route = self.route()?;
        if route.goal() != self.destination {
            return Err(invalid(format!(
                "destination {} is not the last demo cell {}",
                self.destination,
                route.goal()
            )));
        }
        if !(self.gamma.is_finite() && (0.0..1.0).contains(&self.gamma)) {
            return Err(invalid(format!(
                "gamma {} is not in [0, 1)",
                number(self.gamma)
            )));
        }
        if let Some((i, &c)) = self
            .coefficients
            .iter()
            .enumerate()
            .find(|(_, c)| !c.is_finite() || c.abs() > MAX_COEFFICIENT)
        {
            return Err(invalid(if c.is_finite() {
                format!(
                    "coefficients[{i}] is {}: a coefficient's magnitude may be at most {} \
                     (learned ones are at most 1; larger ones make the rewards overflow)",
                    number(c),
                    number(MAX_COEFFICIENT)
                )
            } else {
                format!("coefficients[{i}] is {c}: not a finite number")
            }));
        }
        self.space()?;
        Ok(())
    }

    /// A planner on the learned reward (solves the unblocked grid once).
    pub fn planner(&self) -> Result<Planner, ModelError> {
        self.validate()?;
        let space = self.space()?;
        Ok(Planner::new(
            self.grid()?,
            space.table(&self.coefficients),
            self.gamma,
            self.destination,
        ))
    }

    /// Convenience: one owned plan from `start` (default: the demonstration's start).
    pub fn plan(&self, start: Option<Cell>, blocked: &[Cell]) -> Result<Plan, PlanOrModelError> {
        let mut p = self.planner().map_err(PlanOrModelError::Model)?;
        let start = start.unwrap_or(self.demo_cells[0]);
        let r = p.replan(start, blocked).map_err(PlanOrModelError::Plan)?;
        Ok(Plan {
            path: r.path.to_vec(),
            reached_goal: r.reached_goal,
        })
    }

    /// The file's text.
    pub fn to_json(&self) -> String {
        let crc = format!("{:08x}", crc32(self.canonical().as_bytes()));
        let out = FileOut {
            format: FORMAT,
            version: VERSION,
            model: self,
            crc32: crc,
        };
        // Serialising plain data (finite floats, strings, integers) cannot fail.
        let mut s = serde_json::to_string_pretty(&out).unwrap_or_default();
        s.push('\n');
        s
    }

    fn canonical(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }

    /// Parses and checks a model file's text.
    pub fn from_json(text: &str) -> Result<Model, ModelError> {
        parse(text, None)
    }

    /// Writes the model atomically to `path` (refusing a model that does not validate).
    pub fn save(&self, path: &Path) -> Result<(), ModelError> {
        self.validate()
            .map_err(|e| with_path(e, &Some(path.to_path_buf())))?;
        write_atomic(path, self.to_json().as_bytes()).map_err(|source| ModelError::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Reads and checks a model file.
    pub fn load(path: &Path) -> Result<Model, ModelError> {
        let io = |source| ModelError::Io {
            path: path.to_path_buf(),
            source,
        };
        let len = std::fs::metadata(path).map_err(io)?.len();
        if len > MAX_FILE_BYTES {
            return Err(ModelError::Format {
                path: Some(path.to_path_buf()),
                message: format!("{len} bytes is larger than any model ({MAX_FILE_BYTES})"),
            });
        }
        let bytes = std::fs::read(path).map_err(io)?;
        let text = String::from_utf8(bytes).map_err(|e| ModelError::Json {
            path: Some(path.to_path_buf()),
            message: format!("byte {} is not UTF-8", e.utf8_error().valid_up_to()),
        })?;
        parse(&text, Some(path.to_path_buf()))
    }
}

/// A plan request failed: the model is unusable, or the request is.
#[derive(Debug)]
pub enum PlanOrModelError {
    Model(ModelError),
    Plan(PlanError),
}

impl fmt::Display for PlanOrModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlanOrModelError::Model(e) => e.fmt(f),
            PlanOrModelError::Plan(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for PlanOrModelError {}

fn invalid(message: String) -> ModelError {
    ModelError::Invalid {
        path: None,
        message,
    }
}

fn with_path(e: ModelError, path: &Option<PathBuf>) -> ModelError {
    match e {
        ModelError::Invalid { message, .. } => ModelError::Invalid {
            path: path.clone(),
            message,
        },
        other => other,
    }
}

/// `a` or `an` before a word.
fn article(word: &str) -> &'static str {
    if word.starts_with(['a', 'e', 'i', 'o', 'u']) {
        "an"
    } else {
        "a"
    }
}

/// A number for a message: plain, or with an exponent when it is very large or small.
fn number(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e6).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// A serde_json error's message without its " at line L column C".
fn bare(e: &serde_json::Error) -> String {
    let s = e.to_string();
    let tail = format!(" at line {} column {}", e.line(), e.column());
    s.strip_suffix(&tail).map(str::to_string).unwrap_or(s)
}

fn parse(text: &str, path: Option<PathBuf>) -> Result<Model, ModelError> {
    // Editors on some systems start UTF-8 files with a byte-order mark; it is no part of the
    // JSON (and the checksum is over the fields, so it does not change it).
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    // First the format and version, so that a file of another version is refused as such
    // whatever else it holds.
    let value: serde_json::Value = serde_json::from_str(text).map_err(|e| ModelError::Json {
        path: path.clone(),
        message: format!("line {} column {}: {}", e.line(), e.column(), bare(&e)),
    })?;
    let format = value.get("format").and_then(|f| f.as_str());
    if format != Some(FORMAT) {
        return Err(ModelError::Format {
            path,
            message: format!("not an apprentice model (\"format\" is not \"{FORMAT}\")"),
        });
    }
    match value.get("version").and_then(|v| v.as_u64()) {
        Some(v) if v == VERSION as u64 => {}
        Some(found) => return Err(ModelError::Version { path, found }),
        None => {
            return Err(ModelError::Format {
                path,
                message: "\"version\" is missing or not a whole number".into(),
            });
        }
    }
    drop(value);
    // Then every field, strictly, from the text (so that a problem has a line and column).
    let ctx = read::Ctx::default();
    let mut de = serde_json::Deserializer::from_str(text);
    let (model, crc) = read::file(&ctx, &mut de).map_err(|e| {
        let at = ctx.path();
        let at = if at.is_empty() {
            String::new()
        } else {
            format!("{at} at ")
        };
        ModelError::Format {
            path: path.clone(),
            message: format!("{at}line {} column {}: {}", e.line(), e.column(), bare(&e)),
        }
    })?;
    let computed = format!("{:08x}", crc32(model.canonical().as_bytes()));
    if !computed.eq_ignore_ascii_case(&crc) {
        return Err(ModelError::Checksum {
            path,
            stored: crc,
            computed,
        });
    }
    model.validate().map_err(|e| with_path(e, &path))?;
    Ok(model)
}

// The strict reader (`model/read.rs`).
mod read;

/// Writes `bytes` to `path` so that a reader sees the old file or the new one, never a part.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| std::io::Error::new(std::io::ErrorKind::InvalidInput, "no file name"))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".tmp{}", std::process::id()));
    let tmp = dir.join(tmp_name);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)?;
        // The rename is durable once the directory entry is.
        std::fs::File::open(&dir)?.sync_all()
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// CRC-32 (IEEE 802.3, reflected, as in zlib).
pub fn crc32(bytes: &[u8]) -> u32 {
    static TABLE: std::sync::OnceLock<[u32; 256]> = std::sync::OnceLock::new();
    let table = TABLE.get_or_init(|| {
        let mut t = [0u32; 256];
        for (i, e) in t.iter_mut().enumerate() {
            let mut c = i as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
            *e = c;
        }
        t
    });
    let mut c = !0u32;
    for &b in bytes {
        c = table[((c ^ b as u32) & 0xff) as usize] ^ (c >> 8);
    }
    !c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc_of_the_check_string() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
    }
}
