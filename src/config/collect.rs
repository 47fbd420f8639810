//! Deserialising a parsed file while collecting every unknown key and every type error, not
//! only the first: serde stops at the first problem, so each problem's key is set aside (an
//! unknown or ill-typed key removed, a missing required key given a placeholder) and the
//! document deserialised again, until it goes through. The keys set aside keep their defaults;
//! the caller leaves them out of the range checks.

use std::collections::HashSet;
use std::ops::Range;

use toml::Spanned;
use toml::de::{DeTable, DeValue};

use super::error::{KeyIndex, Problem, ProblemKind};
use super::schema::Config;

/// What deserialising found.
pub(super) struct Collected {
    /// The configuration with every problem key at its default; `None` when a problem could
    /// not be set aside (then `problems` says why).
    pub config: Option<Config>,
    /// Unknown keys, type errors, missing keys, in the order found (the caller sorts).
    pub problems: Vec<Problem>,
    /// Key paths set aside (`motion.max_speed_mps`, `stargazer.landmarks[1].id`).
    pub set_aside: HashSet<String>,
}

impl Collected {
    /// Whether a problem the range checks found is about a key set aside (at its default or a
    /// placeholder now, so not what the file says) or inside one.
    pub fn is_set_aside(&self, key: &str) -> bool {
        self.set_aside.iter().any(|a| {
            key == a
                || key
                    .strip_prefix(a.as_str())
                    .is_some_and(|rest| rest.starts_with('.') || rest.starts_with('['))
        })
    }
}

/// Deserialises `doc`, setting aside each problem key in turn.
pub(super) fn deserialize(mut doc: Spanned<DeTable<'_>>, index: &KeyIndex<'_>) -> Collected {
    let mut out = Collected {
        config: None,
        problems: Vec::new(),
        set_aside: HashSet::new(),
    };
    for (path, problem) in super::shape::tables_given_as_arrays(doc.get_mut(), index) {
        out.set_aside.insert(path);
        out.problems.push(problem);
    }
    // Each pass sets one key aside, so there are never more passes than keys (plus the
    // placeholders of missing keys); the bound only guards against a key that cannot be.
    let max_passes = 2 * index.len() + 8;
    for _ in 0..max_passes {
        let e = match serde::Deserialize::deserialize(toml::de::Deserializer::from(doc.clone())) {
            Ok(config) => {
                out.config = Some(config);
                return out;
            }
            Err(e) => e,
        };
        let mut problem = super::problem_from_toml(&e, index);
        let Some(span) = e.span() else {
            out.problems.push(problem);
            return out;
        };
        if problem.kind == ProblemKind::MissingKey {
            let field = e.message().split('`').nth(1).unwrap_or("").to_owned();
            if field.is_empty() || !insert_placeholder(doc.get_mut(), &span, &field) {
                out.problems.push(problem);
                return out;
            }
            let key = problem.key.clone().unwrap_or_default();
            // A required key that was there with the wrong type is reported as that.
            if out.set_aside.insert(key) {
                out.problems.push(problem);
            }
            continue;
        }
        let Some((path, value)) = remove_at(doc.get_mut(), &span) else {
            out.problems.push(problem);
            return out;
        };
        if matches!(
            problem.kind,
            ProblemKind::WrongType | ProblemKind::InvalidValue | ProblemKind::Syntax
        ) && let Some((kind, message)) =
            super::plain::explain(problem.kind, &path, e.message(), &value)
        {
            problem.kind = kind;
            problem.message = message;
        }
        out.set_aside.insert(path);
        out.problems.push(problem);
    }
    out
}

/// One step of a path into the document.
#[derive(Clone, Debug)]
enum Step {
    Key(String),
    Index(usize),
}

/// Removes the table entry (key and value) whose key or value holds `span` — the innermost
/// one. Array elements are never removed themselves (the later ones would change their index,
/// and the file's index names them): an element that holds the span as a whole takes the
/// array's entry with it. Returns the entry's key path and its value.
fn remove_at<'i>(
    doc: &mut DeTable<'i>,
    span: &Range<usize>,
) -> Option<(String, Spanned<DeValue<'i>>)> {
    let mut best: Option<(usize, usize, Vec<Step>)> = None;
    find_entry(doc, span, &mut Vec::new(), &mut best);
    let (_, _, steps) = best?;
    let (last, parent) = steps.split_last()?;
    let Step::Key(key) = last else {
        return None;
    };
    let table = table_at(doc, parent)?;
    let value = table.remove(key.as_str())?;
    Some((path_name(&steps), value))
}

fn holds(r: &Range<usize>, span: &Range<usize>) -> bool {
    !r.is_empty() && r.start <= span.start && span.end <= r.end
}

/// Keeps `path` as the best so far if its range `r` holds `span` and is shorter (the deeper
/// path on a tie) than the best's.
fn consider(
    r: &Range<usize>,
    span: &Range<usize>,
    path: &[Step],
    best: &mut Option<(usize, usize, Vec<Step>)>,
) {
    if !holds(r, span) {
        return;
    }
    let candidate = (r.len(), usize::MAX - path.len());
    if best
        .as_ref()
        .is_none_or(|(len, depth, _)| candidate < (*len, *depth))
    {
        *best = Some((candidate.0, candidate.1, path.to_vec()));
    }
}

/// The innermost table entry holding `span`: (its span's length, −depth as a tiebreak, path).
fn find_entry(
    table: &DeTable<'_>,
    span: &Range<usize>,
    path: &mut Vec<Step>,
    best: &mut Option<(usize, usize, Vec<Step>)>,
) {
    for (k, v) in table.iter() {
        path.push(Step::Key(k.get_ref().to_string()));
        for r in [k.span(), v.span()] {
            consider(&r, span, path, best);
        }
        find_in_value(v.get_ref(), span, path, best);
        path.pop();
    }
}

fn find_in_value(
    v: &DeValue<'_>,
    span: &Range<usize>,
    path: &mut Vec<Step>,
    best: &mut Option<(usize, usize, Vec<Step>)>,
) {
    match v {
        DeValue::Table(t) => find_entry(t, span, path, best),
        DeValue::Array(a) => {
            for (i, item) in a.iter().enumerate() {
                path.push(Step::Index(i));
                find_in_value(item.get_ref(), span, path, best);
                path.pop();
            }
        }
        _ => {}
    }
}

/// The table at `steps` (entries and array elements).
fn table_at<'a, 'i>(mut table: &'a mut DeTable<'i>, steps: &[Step]) -> Option<&'a mut DeTable<'i>> {
    let mut i = 0;
    while i < steps.len() {
        let Step::Key(k) = &steps[i] else {
            return None;
        };
        let mut value = table.get_mut(k.as_str())?.get_mut();
        i += 1;
        while let Some(Step::Index(n)) = steps.get(i) {
            let DeValue::Array(a) = value else {
                return None;
            };
            value = a.get_mut(*n)?.get_mut();
            i += 1;
        }
        let DeValue::Table(t) = value else {
            return None;
        };
        table = t;
    }
    Some(table)
}

fn path_name(steps: &[Step]) -> String {
    let mut s = String::new();
    for step in steps {
        match step {
            Step::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Step::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

/// Gives the innermost table whose value holds `span` (the table a required key is missing
/// from) a placeholder `field = 0`: the only required keys are a landmark's numbers.
fn insert_placeholder(doc: &mut DeTable<'_>, span: &Range<usize>, field: &str) -> bool {
    let mut best: Option<(usize, usize, Vec<Step>)> = None;
    find_table(doc, span, &mut Vec::new(), &mut best);
    let steps = best.map(|(_, _, s)| s).unwrap_or_default();
    let Some(table) = table_at(doc, &steps) else {
        return false;
    };
    if table.contains_key(field) {
        return false;
    }
    let Ok(zero) = DeValue::parse("0") else {
        return false;
    };
    table.insert(
        Spanned::new(0..0, std::borrow::Cow::Owned(field.to_owned())),
        Spanned::new(0..0, zero.into_inner()),
    );
    true
}

/// The innermost table value (an entry's or an array element's) holding `span`.
fn find_table(
    table: &DeTable<'_>,
    span: &Range<usize>,
    path: &mut Vec<Step>,
    best: &mut Option<(usize, usize, Vec<Step>)>,
) {
    for (k, v) in table.iter() {
        path.push(Step::Key(k.get_ref().to_string()));
        find_table_in(v, span, path, best);
        path.pop();
    }
}

fn find_table_in(
    v: &Spanned<DeValue<'_>>,
    span: &Range<usize>,
    path: &mut Vec<Step>,
    best: &mut Option<(usize, usize, Vec<Step>)>,
) {
    match v.get_ref() {
        DeValue::Table(t) => {
            consider(&v.span(), span, path, best);
            find_table(t, span, path, best);
        }
        DeValue::Array(a) => {
            for (i, item) in a.iter().enumerate() {
                path.push(Step::Index(i));
                find_table_in(item, span, path, best);
                path.pop();
            }
        }
        _ => {}
    }
}
