//! Reading a demonstration file: CSV with a header row, columns by name.
//!
//! `t` (seconds, optional), `x`, `y` (metres, world frame), `theta` (radians, optional); other
//! columns are ignored, names are matched case-insensitively. Empty lines and lines starting
//! with `#` are skipped; fields may be double-quoted. Every error names the file, the line and,
//! where it applies, the column.

use std::fmt;
use std::path::Path;

/// One recorded pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    pub t: Option<f64>,
    pub x: f64,
    pub y: f64,
    pub theta: Option<f64>,
    /// 1-based line of the file it came from.
    pub line: usize,
}

/// A demonstration file that could not be read.
#[derive(Clone, Debug, PartialEq)]
pub struct CsvError {
    pub file: String,
    /// 1-based line (0 when the file could not be read at all).
    pub line: usize,
    /// The column, by name, when the problem is in one field.
    pub column: Option<String>,
    pub message: String,
}

impl fmt::Display for CsvError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.line, &self.column) {
            (0, _) => write!(f, "{}: {}", self.file, self.message),
            (l, Some(c)) => write!(f, "{}:{l}: column `{c}`: {}", self.file, self.message),
            (l, None) => write!(f, "{}:{l}: {}", self.file, self.message),
        }
    }
}

impl std::error::Error for CsvError {}

/// Longest piece of input quoted in a message (characters).
pub const EXCERPT_CHARS: usize = 40;

/// Input text as a message quotes it: at most [`EXCERPT_CHARS`] characters (then `…`), with
/// control characters and invisible formatting characters (bidirectional overrides, zero-width
/// spaces, a byte-order mark) written as `\u{..}` — so a message stays one short line of plain
/// text whatever the file holds (a 2 MB number, NUL, terminal escape sequences).
pub fn excerpt(s: &str) -> String {
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i == EXCERPT_CHARS {
            out.push('…');
            break;
        }
        let invisible = matches!(
            c,
            '\u{200b}'..='\u{200f}' | '\u{2028}'..='\u{202e}' | '\u{2060}'..='\u{2069}' | '\u{feff}'
        );
        if c.is_control() || invisible {
            out.push_str(&format!("\\u{{{:x}}}", c as u32));
        } else {
            out.push(c);
        }
    }
    out
}

/// Largest demonstration file accepted.
pub const MAX_BYTES: u64 = 512 * 1024 * 1024;

/// Reads a demonstration file.
pub fn read_csv(path: &Path) -> Result<Vec<Sample>, CsvError> {
    let name = path.display().to_string();
    let fail = |message: String| CsvError {
        file: name.clone(),
        line: 0,
        column: None,
        message,
    };
    let meta = std::fs::metadata(path).map_err(|e| fail(e.to_string()))?;
    if meta.len() > MAX_BYTES {
        return Err(fail(format!(
            "{} bytes is more than the {MAX_BYTES} accepted",
            meta.len()
        )));
    }
    let bytes = std::fs::read(path).map_err(|e| fail(e.to_string()))?;
    let text = match String::from_utf8(bytes) {
        Ok(t) => t,
        Err(e) => {
            let at = e.utf8_error().valid_up_to();
            let line = e.as_bytes()[..at].iter().filter(|b| **b == b'\n').count() + 1;
            return Err(CsvError {
                file: name,
                line,
                column: None,
                message: format!("byte {at} is not valid UTF-8"),
            });
        }
    };
    parse_csv(&text, &name)
}

/// Parses demonstration CSV text; `file` names it in errors.
pub fn parse_csv(text: &str, file: &str) -> Result<Vec<Sample>, CsvError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let err = |line: usize, column: Option<&str>, message: String| CsvError {
        file: file.to_string(),
        line,
        column: column.map(str::to_string),
        message,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let Some((hline, header)) = lines.next() else {
        return Err(err(0, None, "empty file: no header row".into()));
    };
    let names = split(header).map_err(|m| err(hline, None, m))?;
    let col = |want: &str| -> Result<Option<usize>, CsvError> {
        let mut found = None;
        for (i, n) in names.iter().enumerate() {
            if n.trim().eq_ignore_ascii_case(want) {
                if found.is_some() {
                    return Err(err(hline, Some(want), "appears twice in the header".into()));
                }
                found = Some(i);
            }
        }
        Ok(found)
    };
    let (ct, cx, cy, cth) = (col("t")?, col("x")?, col("y")?, col("theta")?);
    let (Some(cx), Some(cy)) = (cx, cy) else {
        return Err(err(
            hline,
            None,
            format!(
                "the header needs columns `x` and `y` (found: {})",
                header_names(&names)
            ),
        ));
    };
    let mut out = Vec::new();
    for (line, l) in lines {
        let fields = split(l).map_err(|m| err(line, None, m))?;
        if fields.len() != names.len() {
            return Err(err(
                line,
                None,
                format!(
                    "{} fields, but the header has {}",
                    fields.len(),
                    names.len()
                ),
            ));
        }
        let num = |i: usize, name: &str| -> Result<f64, CsvError> {
            let raw = fields[i].trim();
            match raw.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                Ok(_) => Err(err(
                    line,
                    Some(name),
                    format!("`{}` is not a finite number", excerpt(raw)),
                )),
                Err(_) => Err(err(
                    line,
                    Some(name),
                    format!("`{}` is not a number", excerpt(raw)),
                )),
            }
        };
        out.push(Sample {
            t: ct.map(|i| num(i, "t")).transpose()?,
            x: num(cx, "x")?,
            y: num(cy, "y")?,
            theta: cth.map(|i| num(i, "theta")).transpose()?,
            line,
        });
    }
    Ok(out)
}

/// The header's column names for a message: each an [`excerpt`], at most ten of them.
fn header_names(names: &[String]) -> String {
    const SHOWN: usize = 10;
    let mut s = names
        .iter()
        .take(SHOWN)
        .map(|n| excerpt(n.trim()))
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > SHOWN {
        s.push_str(&format!(" and {} more", names.len() - SHOWN));
    }
    s
}

/// Splits one CSV line into fields (double quotes, `""` inside them for a quote).
fn split(line: &str) -> Result<Vec<String>, String> {
    let mut fields = Vec::new();
    let mut cur = String::new();
    let mut chars = line.chars().peekable();
    let mut quoted = false;
    let mut was_quoted = false;
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            (true, '"') => quoted = false,
            (true, c) => cur.push(c),
            (false, '"') if cur.trim().is_empty() && !was_quoted => {
                cur.clear();
                quoted = true;
                was_quoted = true;
            }
            (false, ',') => {
                fields.push(std::mem::take(&mut cur));
                was_quoted = false;
            }
            (false, c) => cur.push(c),
        }
    }
    if quoted {
        return Err("a quoted field is not closed".into());
    }
    fields.push(cur);
    Ok(fields)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_by_name_and_extras_ignored() {
        let text = "# recorded by teach\nflag,Y,t,x\nok,2.5,0.1,1.0\n\n\"a,b\",3.0,0.2,1.5\r\n";
        let s = parse_csv(text, "d.csv").unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!(
            (s[0].t, s[0].x, s[0].y, s[0].line),
            (Some(0.1), 1.0, 2.5, 3)
        );
        assert_eq!((s[1].x, s[1].y, s[1].theta, s[1].line), (1.5, 3.0, None, 5));
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let e = parse_csv("t,x,y\n0,1,2\n0.1,abc,2\n", "demo.csv").unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (3, Some("x")));
        assert_eq!(
            e.to_string(),
            "demo.csv:3: column `x`: `abc` is not a number"
        );
        let e = parse_csv("t,x,y\n0,1\n", "d").unwrap_err();
        assert_eq!(e.line, 2);
        assert!(e.message.contains("2 fields"));
        let e = parse_csv("t,x\n0,1\n", "d").unwrap_err();
        assert!(e.message.contains("`x` and `y`"), "{e}");
        let e = parse_csv("x,y,x\n", "d").unwrap_err();
        assert_eq!(e.column.as_deref(), Some("x"));
        let e = parse_csv("x,y\n1,inf\n", "d").unwrap_err();
        assert!(e.message.contains("finite"));
        assert!(parse_csv("", "d").unwrap_err().message.contains("empty"));
        assert!(
            parse_csv("x,y\n\"1,2\n", "d")
                .unwrap_err()
                .message
                .contains("quoted")
        );
    }

    #[test]
    fn quoted_input_is_cut_short_and_escaped() {
        // A 2,000,000-digit x on line 50: the message stays short.
        let mut text = String::from("t,x,y\n");
        for i in 0..48 {
            text.push_str(&format!("{},1,1\n", f64::from(i) * 0.1));
        }
        text.push_str(&format!("4.8,{}x,1\n", "9".repeat(2_000_000)));
        let e = parse_csv(&text, "d.csv").unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (50, Some("x")));
        let m = e.to_string();
        assert!(m.len() < 200, "{} bytes", m.len());
        assert!(
            m.contains(&format!("`{}…` is not a number", "9".repeat(40))),
            "{m}"
        );
        // NUL and an ESC sequence are written as escapes, not sent to the terminal.
        let e = parse_csv("x,y\n1,\u{0}\u{1b}[2J\n", "d.csv").unwrap_err();
        let m = e.to_string();
        assert!(!m.chars().any(char::is_control), "{m:?}");
        assert!(m.contains("`\\u{0}\\u{1b}[2J` is not a number"), "{m}");
        // The header's names too.
        let e = parse_csv("a\u{1b}]0;owned\u{7},b\n1,2\n", "d.csv").unwrap_err();
        assert!(!e.to_string().chars().any(char::is_control), "{e}");
        let wide = (0..1000)
            .map(|i| format!("c{i}"))
            .collect::<Vec<_>>()
            .join(",");
        let e = parse_csv(&format!("{wide}\n"), "d.csv").unwrap_err();
        assert!(e.to_string().contains("and 990 more"), "{e}");
        assert!(e.to_string().len() < 200);
        assert_eq!(excerpt("short"), "short");
        assert_eq!(excerpt(&"é".repeat(41)), format!("{}…", "é".repeat(40)));
    }
}
