//! serde's type errors ("invalid type: map, expected u32") in plain words ("expected a whole
//! number, found a date").

use toml::Spanned;
use toml::de::DeValue;

use super::error::ProblemKind;

/// The plain message (and kind) for a type error or an invalid value (`kind`) of the key at
/// `path`, given serde's `message` and the value the file has; `None` keeps serde's message (an unknown name, which
/// already lists the accepted ones).
pub(super) fn explain(
    kind: ProblemKind,
    path: &str,
    message: &str,
    value: &Spanned<DeValue<'_>>,
) -> Option<(ProblemKind, String)> {
    let found = value.get_ref();
    if message.starts_with("unknown variant") {
        return None;
    }
    if message.starts_with("wanted string or table") {
        // One of a set of names (`basis`, `method`, `target`, …), given something else.
        return Some((
            ProblemKind::WrongType,
            format!("expected a name in quotes, found {}", describe(found)),
        ));
    }
    let expected = message.rsplit_once(", expected ")?.1.trim();
    if path == "stargazer.angle_sign" {
        let kind = if matches!(found, DeValue::Integer(_)) {
            ProblemKind::InvalidValue
        } else {
            ProblemKind::WrongType
        };
        return Some((kind, format!("expected -1 or 1, found {}", describe(found))));
    }
    if let (Some((lo, hi)), DeValue::Integer(i)) = (integer_bounds(expected), found) {
        // The right type, out of the field's range.
        let n = i128::from_str_radix(i.as_str(), i.radix()).ok();
        let problem = match n {
            Some(n) if n < lo && lo == 0 => {
                "is negative: expected a whole number, 0 or more".into()
            }
            Some(n) if n < lo => format!("is too small (at least {lo})"),
            _ => format!("is too large (at most {hi})"),
        };
        return Some((
            ProblemKind::InvalidValue,
            format!("{} {problem}", describe(found)),
        ));
    }
    let kind = if kind == ProblemKind::Syntax {
        ProblemKind::WrongType
    } else {
        kind
    };
    Some((
        kind,
        format!(
            "expected {}, found {}",
            plain_expected(expected),
            describe(found)
        ),
    ))
}

/// The bounds of an integer type serde names.
fn integer_bounds(expected: &str) -> Option<(i128, i128)> {
    Some(match expected {
        "u8" => (0, u8::MAX.into()),
        "u16" => (0, u16::MAX.into()),
        "u32" => (0, u32::MAX.into()),
        "u64" | "usize" => (0, u64::MAX.into()),
        "i8" => (i8::MIN.into(), i8::MAX.into()),
        "i16" => (i16::MIN.into(), i16::MAX.into()),
        "i32" => (i32::MIN.into(), i32::MAX.into()),
        "i64" | "isize" => (i64::MIN.into(), i64::MAX.into()),
        _ => return None,
    })
}

fn plain_expected(expected: &str) -> String {
    if integer_bounds(expected).is_some() {
        return "a whole number".into();
    }
    match expected {
        "f32" | "f64" => "a number".into(),
        "a boolean" => "true or false".into(),
        "a string" | "path string" | "a borrowed string" => "a string in quotes".into(),
        "a sequence" => "an array".into(),
        e if e.starts_with("struct ") || e == "a map" || e == "map" => "a table".into(),
        e => e.to_owned(),
    }
}

/// The value as the file writes it, or its kind.
fn describe(v: &DeValue<'_>) -> String {
    match v {
        DeValue::String(s) => format!("the string {s:?}"),
        DeValue::Integer(i) => i.to_string(),
        DeValue::Float(f) => f.as_str().to_owned(),
        DeValue::Boolean(b) => b.to_string(),
        DeValue::Datetime(d) => match (d.date.is_some(), d.time.is_some()) {
            (true, true) => "a date and time".into(),
            (true, false) => "a date".into(),
            _ => "a time".into(),
        },
        DeValue::Array(_) => "an array".into(),
        DeValue::Table(_) => "a table".into(),
    }
}
