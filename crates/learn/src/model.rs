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

/// The strict reader: every field of its type, no unknown field, no key twice, and on a
/// problem the path to it (kept in [`read::Ctx`]; the error carries the line and column).
mod read {
    use super::{GridSize, LearnInfo, Model, VERSION};
    use crate::basis::BasisKind;
    use crate::demo::excerpt;
    use crate::grid::{Arena, Cell};
    use crate::reward::RewardKind;
    use serde::de::{self, DeserializeSeed, Deserializer, IgnoredAny, MapAccess, SeqAccess};
    use std::cell::RefCell;
    use std::fmt;
    use std::marker::PhantomData;

    /// Where the reader is: the path from the top to the value being read. A value that
    /// fails leaves its segment in place, so after an error this is the path to it.
    #[derive(Default)]
    pub(super) struct Ctx {
        path: RefCell<Vec<Seg>>,
    }

    enum Seg {
        Key(String),
        Index(usize),
    }

    impl Ctx {
        fn push(&self, s: Seg) {
            self.path.borrow_mut().push(s);
        }

        fn pop(&self) {
            self.path.borrow_mut().pop();
        }

        /// `coefficients[3]`, `grid.nx`, `demo_cells[0][1]` (empty at the top).
        pub(super) fn path(&self) -> String {
            let mut s = String::new();
            for seg in self.path.borrow().iter() {
                match seg {
                    Seg::Key(k) => {
                        if !s.is_empty() {
                            s.push('.');
                        }
                        s.push_str(k);
                    }
                    Seg::Index(i) => s.push_str(&format!("[{i}]")),
                }
            }
            s
        }
    }

    /// Reads the whole file: the model and its stored checksum.
    pub(super) fn file(
        ctx: &Ctx,
        de: &mut serde_json::Deserializer<serde_json::de::StrRead<'_>>,
    ) -> Result<(Model, String), serde_json::Error> {
        let out = de.deserialize_any(Visit(Obj::<FileFields>::new(ctx)))?;
        de.end()?;
        Ok(out)
    }

    /// A JSON value that is not what was expected, as a message names it.
    #[derive(Clone, Copy)]
    enum Found<'a> {
        Null,
        Bool(bool),
        U(u64),
        I(i64),
        F(f64),
        Str(&'a str),
        Array,
        Object,
    }

    impl fmt::Display for Found<'_> {
        fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            match self {
                Found::Null => f.write_str("null"),
                Found::Bool(b) => write!(f, "{b}"),
                Found::U(v) => write!(f, "{v}"),
                Found::I(v) => write!(f, "{v}"),
                Found::F(v) => f.write_str(&super::number(*v)),
                Found::Str(s) => write!(f, "the string \"{}\"", excerpt(s)),
                Found::Array => f.write_str("an array"),
                Found::Object => f.write_str("an object"),
            }
        }
    }

    fn mismatch(expected: &str, found: Found<'_>) -> String {
        format!("expected {expected}, found {found}")
    }

    /// What one value must be, and how it is read.
    trait Kind<'de>: Sized {
        type Out;
        /// For messages: "a number".
        fn expected(&self) -> String;
        fn scalar(self, found: Found<'_>) -> Result<Self::Out, String> {
            Err(mismatch(&self.expected(), found))
        }
        fn seq<A: SeqAccess<'de>>(self, _seq: A) -> Result<Self::Out, A::Error> {
            Err(de::Error::custom(mismatch(&self.expected(), Found::Array)))
        }
        fn map<A: MapAccess<'de>>(self, _map: A) -> Result<Self::Out, A::Error> {
            Err(de::Error::custom(mismatch(&self.expected(), Found::Object)))
        }
    }

    /// Any JSON value, handed to a [`Kind`].
    struct Visit<K>(K);

    impl<'de, K: Kind<'de>> de::Visitor<'de> for Visit<K> {
        type Value = K::Out;

        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str(&self.0.expected())
        }

        fn visit_bool<E: de::Error>(self, v: bool) -> Result<K::Out, E> {
            self.0.scalar(Found::Bool(v)).map_err(E::custom)
        }

        fn visit_i64<E: de::Error>(self, v: i64) -> Result<K::Out, E> {
            self.0.scalar(Found::I(v)).map_err(E::custom)
        }

        fn visit_u64<E: de::Error>(self, v: u64) -> Result<K::Out, E> {
            self.0.scalar(Found::U(v)).map_err(E::custom)
        }

        fn visit_f64<E: de::Error>(self, v: f64) -> Result<K::Out, E> {
            self.0.scalar(Found::F(v)).map_err(E::custom)
        }

        fn visit_str<E: de::Error>(self, v: &str) -> Result<K::Out, E> {
            self.0.scalar(Found::Str(v)).map_err(E::custom)
        }

        fn visit_unit<E: de::Error>(self) -> Result<K::Out, E> {
            self.0.scalar(Found::Null).map_err(E::custom)
        }

        fn visit_none<E: de::Error>(self) -> Result<K::Out, E> {
            self.0.scalar(Found::Null).map_err(E::custom)
        }

        fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<K::Out, A::Error> {
            self.0.seq(seq)
        }

        fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<K::Out, A::Error> {
            self.0.map(map)
        }
    }

    /// Reads one value of kind `K`, one path segment down.
    struct At<'c, K> {
        ctx: &'c Ctx,
        seg: Seg,
        kind: K,
    }

    impl<'de, K: Kind<'de>> DeserializeSeed<'de> for At<'_, K> {
        type Value = K::Out;

        fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<K::Out, D::Error> {
            self.ctx.push(self.seg);
            let v = d.deserialize_any(Visit(self.kind))?;
            self.ctx.pop();
            Ok(v)
        }
    }

    /// A number (integers are taken as they are by any JSON reader).
    #[derive(Clone, Copy)]
    struct Num;

    impl<'de> Kind<'de> for Num {
        type Out = f64;
        fn expected(&self) -> String {
            "a number".into()
        }
        fn scalar(self, found: Found<'_>) -> Result<f64, String> {
            match found {
                Found::U(v) => Ok(v as f64),
                Found::I(v) => Ok(v as f64),
                Found::F(v) => Ok(v),
                other => Err(mismatch(&self.expected(), other)),
            }
        }
    }

    /// A whole number that fits 32 bits.
    #[derive(Clone, Copy)]
    struct Whole;

    impl<'de> Kind<'de> for Whole {
        type Out = u32;
        fn expected(&self) -> String {
            format!("a whole number from 0 to {}", u32::MAX)
        }
        fn scalar(self, found: Found<'_>) -> Result<u32, String> {
            match found {
                Found::U(v) if v <= u64::from(u32::MAX) => Ok(v as u32),
                other => Err(mismatch(&self.expected(), other)),
            }
        }
    }

    #[derive(Clone, Copy)]
    struct Flag;

    impl<'de> Kind<'de> for Flag {
        type Out = bool;
        fn expected(&self) -> String {
            "true or false".into()
        }
        fn scalar(self, found: Found<'_>) -> Result<bool, String> {
            match found {
                Found::Bool(b) => Ok(b),
                other => Err(mismatch(&self.expected(), other)),
            }
        }
    }

    #[derive(Clone, Copy)]
    struct Text;

    impl<'de> Kind<'de> for Text {
        type Out = String;
        fn expected(&self) -> String {
            "a string".into()
        }
        fn scalar(self, found: Found<'_>) -> Result<String, String> {
            match found {
                Found::Str(s) => Ok(s.to_string()),
                other => Err(mismatch(&self.expected(), other)),
            }
        }
    }

    /// One of a few names.
    #[derive(Clone, Copy)]
    struct Choice<T: 'static>(&'static [(&'static str, T)]);

    impl<'de, T: Copy> Kind<'de> for Choice<T> {
        type Out = T;
        fn expected(&self) -> String {
            let names: Vec<String> = self.0.iter().map(|(n, _)| format!("\"{n}\"")).collect();
            format!("one of {}", names.join(", "))
        }
        fn scalar(self, found: Found<'_>) -> Result<T, String> {
            match found {
                Found::Str(s) => match self.0.iter().find(|(n, _)| *n == s) {
                    Some(&(_, v)) => Ok(v),
                    None => Err(mismatch(&self.expected(), found)),
                },
                other => Err(mismatch(&self.expected(), other)),
            }
        }
    }

    /// `K` or `null`.
    #[derive(Clone, Copy)]
    struct Nullable<K>(K);

    impl<'de, K: Kind<'de>> Kind<'de> for Nullable<K> {
        type Out = Option<K::Out>;
        fn expected(&self) -> String {
            format!("{} or null", self.0.expected())
        }
        fn scalar(self, found: Found<'_>) -> Result<Self::Out, String> {
            let expected = self.expected();
            match found {
                Found::Null => Ok(None),
                other => self
                    .0
                    .scalar(other)
                    .map(Some)
                    .map_err(|_| mismatch(&expected, other)),
            }
        }
        fn seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Self::Out, A::Error> {
            self.0.seq(seq).map(Some)
        }
        fn map<A: MapAccess<'de>>(self, map: A) -> Result<Self::Out, A::Error> {
            self.0.map(map).map(Some)
        }
    }

    /// An array, each element a `K`.
    #[derive(Clone, Copy)]
    struct List<'c, K> {
        ctx: &'c Ctx,
        item: K,
    }

    impl<'de, K: Kind<'de> + Copy> Kind<'de> for List<'_, K> {
        type Out = Vec<K::Out>;
        fn expected(&self) -> String {
            format!("an array (of {})", self.item.expected())
        }
        fn seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Out, A::Error> {
            let mut out = Vec::new();
            while let Some(v) = seq.next_element_seed(At {
                ctx: self.ctx,
                seg: Seg::Index(out.len()),
                kind: self.item,
            })? {
                out.push(v);
            }
            Ok(out)
        }
    }

    /// A cell, `[col, row]`.
    #[derive(Clone, Copy)]
    struct CellK<'c>(&'c Ctx);

    impl<'de> Kind<'de> for CellK<'_> {
        type Out = Cell;
        fn expected(&self) -> String {
            "a cell [col, row] (two whole numbers)".into()
        }
        fn seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Cell, A::Error> {
            let mut v = [0u32; 2];
            for (i, x) in v.iter_mut().enumerate() {
                let at = At {
                    ctx: self.0,
                    seg: Seg::Index(i),
                    kind: Whole,
                };
                *x = seq.next_element_seed(at)?.ok_or_else(|| {
                    de::Error::custom(format!("expected {}, found {i} of them", self.expected()))
                })?;
            }
            if seq.next_element::<IgnoredAny>()?.is_some() {
                return Err(de::Error::custom(format!(
                    "expected {}, found more",
                    self.expected()
                )));
            }
            Ok(Cell::new(v[0], v[1]))
        }
    }

    /// The fields of one JSON object.
    trait Fields: Default {
        type Out;
        /// The keys a model of this version has in this object (some may be optional).
        const KEYS: &'static [&'static str];
        /// Reads the value of `key` (one of `KEYS`, the first time it is seen).
        fn read<'de, A: MapAccess<'de>>(
            &mut self,
            ctx: &Ctx,
            key: &'static str,
            map: &mut A,
        ) -> Result<(), A::Error>;
        /// The object, or the first key missing.
        fn finish(self) -> Result<Self::Out, &'static str>;
    }

    /// An object with the fields `F`: no other key, none twice.
    struct Obj<'c, F> {
        ctx: &'c Ctx,
        fields: PhantomData<F>,
    }

    impl<'c, F> Obj<'c, F> {
        fn new(ctx: &'c Ctx) -> Obj<'c, F> {
            Obj {
                ctx,
                fields: PhantomData,
            }
        }
    }

    impl<'de, F: Fields> Kind<'de> for Obj<'_, F> {
        type Out = F::Out;
        fn expected(&self) -> String {
            format!("an object (with {})", keys(F::KEYS))
        }
        fn map<A: MapAccess<'de>>(self, mut map: A) -> Result<F::Out, A::Error> {
            let mut seen = vec![false; F::KEYS.len()];
            let mut fields = F::default();
            while let Some(key) = map.next_key::<String>()? {
                let Some(i) = F::KEYS.iter().position(|k| *k == key) else {
                    self.ctx.push(Seg::Key(excerpt(&key)));
                    return Err(de::Error::custom(format!(
                        "unknown field: a version {VERSION} model has only {} here — the file \
                         was written by another program, or by a newer apprentice",
                        keys(F::KEYS)
                    )));
                };
                if seen[i] {
                    self.ctx.push(Seg::Key(F::KEYS[i].to_string()));
                    return Err(de::Error::custom(
                        "the key appears twice (readers disagree on which one counts)",
                    ));
                }
                seen[i] = true;
                fields.read(self.ctx, F::KEYS[i], &mut map)?;
            }
            fields
                .finish()
                .map_err(|k| de::Error::custom(format!("missing field `{k}`")))
        }
    }

    fn keys(k: &[&str]) -> String {
        k.iter()
            .map(|k| format!("`{k}`"))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The next value, as `kind`, under `key`.
    fn value<'de, A: MapAccess<'de>, K: Kind<'de>>(
        map: &mut A,
        ctx: &Ctx,
        key: &str,
        kind: K,
    ) -> Result<K::Out, A::Error> {
        map.next_value_seed(At {
            ctx,
            seg: Seg::Key(key.to_string()),
            kind,
        })
    }

    #[derive(Default)]
    struct FileFields {
        format: Option<String>,
        version: Option<u32>,
        grid: Option<GridSize>,
        arena: Option<Arena>,
        basis: Option<BasisKind>,
        order: Option<Option<u32>>,
        reward: Option<RewardKind>,
        gamma: Option<f64>,
        coefficients: Option<Vec<f64>>,
        demo_cells: Option<Vec<Cell>>,
        destination: Option<Cell>,
        learned: Option<LearnInfo>,
        crc32: Option<String>,
    }

    const BASES: Choice<BasisKind> = Choice(&[
        ("legendre", BasisKind::Legendre),
        ("indicator", BasisKind::Indicator),
    ]);
    const REWARDS: Choice<RewardKind> = Choice(&[
        ("position", RewardKind::Position),
        ("directional", RewardKind::Directional),
    ]);

    impl Fields for FileFields {
        type Out = (Model, String);
        const KEYS: &'static [&'static str] = &[
            "format",
            "version",
            "grid",
            "arena",
            "basis",
            "order",
            "reward",
            "gamma",
            "coefficients",
            "demo_cells",
            "destination",
            "learned",
            "crc32",
        ];
        fn read<'de, A: MapAccess<'de>>(
            &mut self,
            ctx: &Ctx,
            key: &'static str,
            map: &mut A,
        ) -> Result<(), A::Error> {
            match key {
                "format" => self.format = Some(value(map, ctx, key, Text)?),
                "version" => self.version = Some(value(map, ctx, key, Whole)?),
                "grid" => self.grid = Some(value(map, ctx, key, Obj::<GridFields>::new(ctx))?),
                "arena" => self.arena = Some(value(map, ctx, key, Obj::<ArenaFields>::new(ctx))?),
                "basis" => self.basis = Some(value(map, ctx, key, BASES)?),
                "order" => self.order = Some(value(map, ctx, key, Nullable(Whole))?),
                "reward" => self.reward = Some(value(map, ctx, key, REWARDS)?),
                "gamma" => self.gamma = Some(value(map, ctx, key, Num)?),
                "coefficients" => {
                    self.coefficients = Some(value(map, ctx, key, List { ctx, item: Num })?);
                }
                "demo_cells" => {
                    let cells = List {
                        ctx,
                        item: CellK(ctx),
                    };
                    self.demo_cells = Some(value(map, ctx, key, cells)?);
                }
                "destination" => self.destination = Some(value(map, ctx, key, CellK(ctx))?),
                "learned" => {
                    self.learned = Some(value(map, ctx, key, Obj::<LearnFields>::new(ctx))?);
                }
                _ => self.crc32 = Some(value(map, ctx, key, Text)?),
            }
            Ok(())
        }
        fn finish(self) -> Result<(Model, String), &'static str> {
            // Checked before this reader runs; read here so that they are typed and once.
            self.format.ok_or("format")?;
            self.version.ok_or("version")?;
            let model = Model {
                grid: self.grid.ok_or("grid")?,
                arena: self.arena.ok_or("arena")?,
                basis: self.basis.ok_or("basis")?,
                // `null` may be left out (as any JSON reader of the format allows).
                order: self.order.flatten(),
                reward: self.reward.ok_or("reward")?,
                gamma: self.gamma.ok_or("gamma")?,
                coefficients: self.coefficients.ok_or("coefficients")?,
                demo_cells: self.demo_cells.ok_or("demo_cells")?,
                destination: self.destination.ok_or("destination")?,
                learned: self.learned.ok_or("learned")?,
            };
            Ok((model, self.crc32.ok_or("crc32")?))
        }
    }

    #[derive(Default)]
    struct GridFields {
        nx: Option<u32>,
        ny: Option<u32>,
    }

    impl Fields for GridFields {
        type Out = GridSize;
        const KEYS: &'static [&'static str] = &["nx", "ny"];
        fn read<'de, A: MapAccess<'de>>(
            &mut self,
            ctx: &Ctx,
            key: &'static str,
            map: &mut A,
        ) -> Result<(), A::Error> {
            let v = Some(value(map, ctx, key, Whole)?);
            match key {
                "nx" => self.nx = v,
                _ => self.ny = v,
            }
            Ok(())
        }
        fn finish(self) -> Result<GridSize, &'static str> {
            Ok(GridSize {
                nx: self.nx.ok_or("nx")?,
                ny: self.ny.ok_or("ny")?,
            })
        }
    }

    #[derive(Default)]
    struct ArenaFields([Option<f64>; 4]);

    impl Fields for ArenaFields {
        type Out = Arena;
        const KEYS: &'static [&'static str] = &["xmin", "ymin", "xmax", "ymax"];
        fn read<'de, A: MapAccess<'de>>(
            &mut self,
            ctx: &Ctx,
            key: &'static str,
            map: &mut A,
        ) -> Result<(), A::Error> {
            let v = value(map, ctx, key, Num)?;
            if let Some(i) = Self::KEYS.iter().position(|k| *k == key) {
                self.0[i] = Some(v);
            }
            Ok(())
        }
        fn finish(self) -> Result<Arena, &'static str> {
            let [xmin, ymin, xmax, ymax] = self.0;
            Ok(Arena {
                xmin: xmin.ok_or("xmin")?,
                ymin: ymin.ok_or("ymin")?,
                xmax: xmax.ok_or("xmax")?,
                ymax: ymax.ok_or("ymax")?,
            })
        }
    }

    #[derive(Default)]
    struct LearnFields {
        method: Option<String>,
        reproduced: Option<bool>,
        margin: Option<Option<f64>>,
        iterations: Option<u32>,
        orders_tried: Option<Vec<u32>>,
        shaped: Option<bool>,
        position_only_reason: Option<Option<String>>,
        total_ms: Option<f64>,
        lp_ms: Option<f64>,
    }

    impl Fields for LearnFields {
        type Out = LearnInfo;
        const KEYS: &'static [&'static str] = &[
            "method",
            "reproduced",
            "margin",
            "iterations",
            "orders_tried",
            "shaped",
            "position_only_reason",
            "total_ms",
            "lp_ms",
        ];
        fn read<'de, A: MapAccess<'de>>(
            &mut self,
            ctx: &Ctx,
            key: &'static str,
            map: &mut A,
        ) -> Result<(), A::Error> {
            match key {
                "method" => self.method = Some(value(map, ctx, key, Text)?),
                "reproduced" => self.reproduced = Some(value(map, ctx, key, Flag)?),
                "margin" => self.margin = Some(value(map, ctx, key, Nullable(Num))?),
                "iterations" => self.iterations = Some(value(map, ctx, key, Whole)?),
                "orders_tried" => {
                    self.orders_tried = Some(value(map, ctx, key, List { ctx, item: Whole })?);
                }
                "shaped" => self.shaped = Some(value(map, ctx, key, Flag)?),
                "position_only_reason" => {
                    self.position_only_reason = Some(value(map, ctx, key, Nullable(Text))?);
                }
                "total_ms" => self.total_ms = Some(value(map, ctx, key, Num)?),
                _ => self.lp_ms = Some(value(map, ctx, key, Num)?),
            }
            Ok(())
        }
        fn finish(self) -> Result<LearnInfo, &'static str> {
            Ok(LearnInfo {
                method: self.method.ok_or("method")?,
                reproduced: self.reproduced.ok_or("reproduced")?,
                margin: self.margin.flatten(),
                iterations: self.iterations.ok_or("iterations")?,
                orders_tried: self.orders_tried.ok_or("orders_tried")?,
                shaped: self.shaped.ok_or("shaped")?,
                // Written only when there is one.
                position_only_reason: self.position_only_reason.flatten(),
                total_ms: self.total_ms.ok_or("total_ms")?,
                lp_ms: self.lp_ms.ok_or("lp_ms")?,
            })
        }
    }
}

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
