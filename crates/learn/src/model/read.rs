//! The strict reader: every field of its type, no unknown field, no key twice, and on a
//! problem the path to it (kept in `Ctx`; the error carries the line and column).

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
