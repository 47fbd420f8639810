//! Configuration errors that name the file, the key path, the line and the problem — and the
//! index from key paths to their place in the file that makes that possible.

use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};

use toml::de::{DeTable, DeValue};

/// What kind of problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProblemKind {
    /// The file cannot be read.
    Io,
    /// Not valid TOML.
    Syntax,
    /// A key (or section) the configuration does not have.
    UnknownKey,
    /// A value of the wrong TOML type (a string where a number belongs, …).
    WrongType,
    /// A value of the right type that is not one of the accepted ones (an unknown name, a
    /// number too large for its field).
    InvalidValue,
    /// A required key is missing.
    MissingKey,
    /// A number outside its valid range.
    OutOfRange,
    /// Values that contradict each other.
    Inconsistent,
}

/// One problem in a configuration file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Problem {
    pub kind: ProblemKind,
    /// Dotted key path, e.g. `motion.max_speed_mps` or `stargazer.landmarks[2].id`.
    pub key: Option<String>,
    /// 1-based line and column of the key (or value) in the file.
    pub line: Option<usize>,
    pub column: Option<usize>,
    pub message: String,
}

/// A refused configuration: the file and one or more problems (never zero).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConfigError {
    file: Option<PathBuf>,
    problems: Vec<Problem>,
}

impl ConfigError {
    pub(crate) fn new(problems: Vec<Problem>) -> Self {
        debug_assert!(!problems.is_empty());
        Self {
            file: None,
            problems,
        }
    }

    pub(crate) fn io(path: &Path, err: &std::io::Error) -> Self {
        Self {
            file: Some(path.to_owned()),
            problems: vec![Problem {
                kind: ProblemKind::Io,
                key: None,
                line: None,
                column: None,
                message: format!("cannot read the file: {err}"),
            }],
        }
    }

    pub(crate) fn with_file(mut self, path: &Path) -> Self {
        self.file = Some(path.to_owned());
        self
    }

    /// The file, when loaded from one.
    pub fn file(&self) -> Option<&Path> {
        self.file.as_deref()
    }

    pub fn problems(&self) -> &[Problem] {
        &self.problems
    }

    /// The first problem.
    pub fn first(&self) -> &Problem {
        // `new` and `io` never build an empty list.
        &self.problems[0]
    }
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(key) = &self.key {
            write!(f, "{key}: ")?;
        }
        f.write_str(&self.message)
    }
}

/// One line per problem: `FILE:LINE:COLUMN: KEY: PROBLEM`.
impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let file = self
            .file
            .as_ref()
            .map_or_else(|| "configuration".to_owned(), |p| p.display().to_string());
        for (i, p) in self.problems.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{file}")?;
            if let Some(line) = p.line {
                write!(f, ":{line}")?;
                if let Some(col) = p.column {
                    write!(f, ":{col}")?;
                }
            }
            write!(f, ": {p}")?;
        }
        Ok(())
    }
}

impl std::error::Error for ConfigError {}

/// Every key path of a parsed document with the spans of its key and value.
pub(crate) struct KeyIndex<'a> {
    text: &'a str,
    entries: Vec<Entry>,
}

struct Entry {
    path: String,
    key: Range<usize>,
    value: Range<usize>,
}

impl<'a> KeyIndex<'a> {
    pub(crate) fn new(text: &'a str, doc: &DeTable<'_>) -> Self {
        let mut entries = Vec::new();
        walk_table(doc, "", &mut entries);
        Self { text, entries }
    }

    /// An index with no keys (for text that did not parse).
    pub(crate) fn empty(text: &'a str) -> Self {
        Self {
            text,
            entries: Vec::new(),
        }
    }

    /// How many keys (and array elements) the document has.
    pub(crate) fn len(&self) -> usize {
        self.entries.len()
    }

    /// The innermost key whose key or value span holds `span`.
    pub(crate) fn path_at(&self, span: &Range<usize>) -> Option<&str> {
        let holds = |r: &Range<usize>| !r.is_empty() && r.start <= span.start && span.end <= r.end;
        self.entries
            .iter()
            .filter_map(|e| {
                if holds(&e.key) {
                    Some((e.key.len(), e))
                } else if holds(&e.value) {
                    Some((e.value.len(), e))
                } else {
                    None
                }
            })
            // Ties (an array of tables and its element share the header's span): the deeper key.
            .min_by_key(|(len, e)| (*len, std::cmp::Reverse(e.path.len())))
            .map(|(_, e)| e.path.as_str())
    }

    /// Where `path` is written (its key), as 1-based line and column.
    pub(crate) fn position_of(&self, path: &str) -> Option<(usize, usize)> {
        let e = self.entries.iter().find(|e| e.path == path)?;
        let start = if e.key.is_empty() {
            e.value.start
        } else {
            e.key.start
        };
        Some(self.line_col(start))
    }

    /// The text of a 1-based line.
    pub(crate) fn line_text(&self, line: usize) -> Option<&'a str> {
        self.text.lines().nth(line.checked_sub(1)?)
    }

    pub(crate) fn line_col(&self, offset: usize) -> (usize, usize) {
        let offset = offset.min(self.text.len());
        let before = self.text.get(..offset).unwrap_or("");
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let column = self
            .text
            .get(line_start..offset)
            .map_or(1, |s| s.chars().count() + 1);
        (line, column)
    }
}

/// `prefix.key`, or `key` at the top level.
pub(super) fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_owned()
    } else {
        format!("{prefix}.{key}")
    }
}

fn walk_table(table: &DeTable<'_>, prefix: &str, out: &mut Vec<Entry>) {
    for (k, v) in table.iter() {
        let path = join(prefix, k.get_ref());
        out.push(Entry {
            path: path.clone(),
            key: k.span(),
            value: v.span(),
        });
        walk_value(v.get_ref(), &path, out);
    }
}

fn walk_value(v: &DeValue<'_>, path: &str, out: &mut Vec<Entry>) {
    match v {
        DeValue::Table(t) => walk_table(t, path, out),
        DeValue::Array(a) => {
            for (i, item) in a.iter().enumerate() {
                let p = format!("{path}[{i}]");
                out.push(Entry {
                    path: p.clone(),
                    key: 0..0,
                    value: item.span(),
                });
                walk_value(item.get_ref(), &p, out);
            }
        }
        _ => {}
    }
}
