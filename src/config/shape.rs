//! Sections and landmark entries must be tables. serde also reads a struct from an array,
//! field by field in declaration order, so `mount = [0.1, 0.0, 0.0]` would silently be
//! `x, y, yaw_deg` and `landmarks = [[7, 1.0, 2.0]]` a landmark; no one reading the file could
//! tell what each number is, and a reordered field would move the numbers. This pass, run before
//! deserialising, refuses an array wherever the configuration has a table, naming the key.

use toml::de::{DeTable, DeValue};
use toml::{Table, Value};

use super::error::{KeyIndex, Problem, ProblemKind, join};
use super::schema::{Config, LandmarkConfig};

/// Removes every array given where a table belongs (an array element given as an array takes
/// its whole array along: the later elements keep their indices that way), returning one
/// problem per removed key and the paths removed.
pub(super) fn tables_given_as_arrays(
    doc: &mut DeTable<'_>,
    index: &KeyIndex<'_>,
) -> Vec<(String, Problem)> {
    let mut out = Vec::new();
    if let Some(shape) = shape() {
        walk(doc, &shape, "", index, &mut out);
    }
    out
}

/// The configuration's shape: its defaults as TOML, with one landmark so that the array of
/// landmark tables has an element to show the element's shape.
fn shape() -> Option<Table> {
    let mut c = Config::default();
    c.stargazer.landmarks.push(LandmarkConfig {
        id: 0,
        x: 0.0,
        y: 0.0,
        yaw_deg: 0.0,
    });
    Table::try_from(c).ok()
}

fn walk(
    doc: &mut DeTable<'_>,
    shape: &Table,
    prefix: &str,
    index: &KeyIndex<'_>,
    out: &mut Vec<(String, Problem)>,
) {
    let keys: Vec<String> = doc.keys().map(|k| k.get_ref().to_string()).collect();
    for key in keys {
        // Unknown keys are serde's to report.
        let Some(expected) = shape.get(&key) else {
            continue;
        };
        let path = join(prefix, &key);
        let Some(value) = doc.get_mut(key.as_str()) else {
            continue;
        };
        let span = value.span();
        let bad: Option<(String, std::ops::Range<usize>)> = match (expected, value.get_mut()) {
            (Value::Table(inner), DeValue::Table(t)) => {
                walk(t, inner, &path, index, out);
                None
            }
            (Value::Table(_), DeValue::Array(_)) => Some((path.clone(), span)),
            (Value::Array(elements), DeValue::Array(items)) => match elements.first() {
                Some(Value::Table(inner)) => {
                    let mut bad = None;
                    for (i, item) in items.iter_mut().enumerate() {
                        let item_path = format!("{path}[{i}]");
                        let item_span = item.span();
                        match item.get_mut() {
                            DeValue::Table(t) => walk(t, inner, &item_path, index, out),
                            DeValue::Array(_) => {
                                bad = Some((item_path, item_span));
                                break;
                            }
                            // Any other type is a type error serde names.
                            _ => {}
                        }
                    }
                    bad
                }
                _ => None,
            },
            _ => None,
        };
        if let Some((bad_path, bad_span)) = bad {
            let (line, column) = index.line_col(bad_span.start);
            out.push((
                path.clone(),
                Problem {
                    kind: ProblemKind::WrongType,
                    key: Some(bad_path.clone()),
                    line: Some(line),
                    column: Some(column),
                    message: if bad_path.ends_with(']') {
                        format!(
                            "expected a table that names its keys (a `[[{path}]]` entry or \
                             `{{ key = value, … }}`), found an array"
                        )
                    } else {
                        format!(
                            "expected a table that names its keys (a `[{path}]` section or \
                             `{{ key = value, … }}`), found an array"
                        )
                    },
                },
            ));
            doc.remove(key.as_str());
        }
    }
}
