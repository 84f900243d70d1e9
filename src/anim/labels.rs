//! Phone labels: `start,end,label` CSV, Praat TextGrid (interval tiers, long and short text
//! formats, UTF-8 or UTF-16) and HTK/MOCHA `.lab`.

use std::path::{Path, PathBuf};

/// One labelled interval, in seconds.
#[derive(Clone, Debug, PartialEq)]
pub struct Interval {
    pub start_s: f64,
    pub end_s: f64,
    pub label: String,
}

#[derive(Debug, thiserror::Error)]
pub enum LabelError {
    #[error("{}: {error}", path.display())]
    /// The error is shown in the message, not chained, so that it is printed once.
    Io { path: PathBuf, error: std::io::Error },
    #[error("{}:{line}: {message}", path.display())]
    Line { path: PathBuf, line: usize, message: String },
    #[error("{}: {message}", path.display())]
    File { path: PathBuf, message: String },
}

/// Reads labels, choosing the format by extension (`.csv`, `.TextGrid`, `.lab`). For a TextGrid,
/// `tier` names the interval tier (default: one named "phones" or "phone", else the first).
pub fn read_labels(path: &Path, tier: Option<&str>) -> Result<Vec<Interval>, LabelError> {
    let bytes = std::fs::read(path).map_err(|error| LabelError::Io { path: path.into(), error })?;
    let text = decode(&bytes)
        .ok_or_else(|| LabelError::File { path: path.into(), message: "not UTF-8 or UTF-16 text".into() })?;
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    let intervals = match ext.as_str() {
        "textgrid" => textgrid(path, &text, tier)?,
        "lab" => lab(path, &text)?,
        _ => csv(path, &text)?,
    };
    let fail = |message: String| LabelError::File { path: path.into(), message };
    if let Some(bad) = intervals.iter().find(|i| !(i.end_s >= i.start_s)) {
        return Err(fail(format!("interval '{}' ends ({}) before it starts ({})", bad.label, bad.end_s, bad.start_s)));
    }
    Ok(intervals)
}

/// UTF-8 (with or without BOM) or UTF-16 with a BOM, as Praat writes non-ASCII TextGrids.
fn decode(bytes: &[u8]) -> Option<String> {
    let utf16 = |le: bool| {
        let units: Vec<u16> = bytes[2..]
            .chunks_exact(2)
            .map(|c| if le { u16::from_le_bytes([c[0], c[1]]) } else { u16::from_be_bytes([c[0], c[1]]) })
            .collect();
        String::from_utf16(&units).ok()
    };
    match bytes {
        [0xFF, 0xFE, ..] => utf16(true),
        [0xFE, 0xFF, ..] => utf16(false),
        [0xEF, 0xBB, 0xBF, rest @ ..] => String::from_utf8(rest.to_vec()).ok(),
        _ => String::from_utf8(bytes.to_vec()).ok(),
    }
}

fn csv(path: &Path, text: &str) -> Result<Vec<Interval>, LabelError> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if line.trim().is_empty() {
            continue;
        }
        let err = |message: String| LabelError::Line { path: path.into(), line: i + 1, message };
        if fields.len() < 3 {
            return Err(err(format!("expected start,end,label; found {} field(s)", fields.len())));
        }
        let (start, end) = (fields[0].parse::<f64>(), fields[1].parse::<f64>());
        match (start, end) {
            (Ok(start_s), Ok(end_s)) => {
                out.push(Interval { start_s, end_s, label: fields[2..].join(",").trim_matches('"').to_string() })
            }
            _ if i == 0 => continue, // a header row
            _ => return Err(err(format!("start '{}' or end '{}' is not a time in seconds", fields[0], fields[1]))),
        }
    }
    Ok(out)
}

/// HTK (times in 100 ns units, integers) or MOCHA (seconds) `start end label` lines.
fn lab(path: &Path, text: &str) -> Result<Vec<Interval>, LabelError> {
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.is_empty() || fields[0] == "." || fields[0] == "#" {
            continue;
        }
        let err = |message: String| LabelError::Line { path: path.into(), line: i + 1, message };
        if fields.len() < 3 {
            return Err(err("expected: start end label".into()));
        }
        let start: f64 = fields[0].parse().map_err(|_| err(format!("start '{}' is not a number", fields[0])))?;
        let end: f64 = fields[1].parse().map_err(|_| err(format!("end '{}' is not a number", fields[1])))?;
        rows.push((start, end, fields[2].to_string(), !fields[0].contains('.') && !fields[1].contains('.')));
    }
    // HTK writes integers in 100 ns units; seconds written as integers would exceed no sentence.
    let htk = rows.iter().all(|r| r.3) && rows.iter().any(|r| r.1 > 1000.0);
    let ticks_per_s = if htk { 1e7 } else { 1.0 };
    Ok(rows
        .into_iter()
        .map(|(s, e, label, _)| Interval { start_s: s / ticks_per_s, end_s: e / ticks_per_s, label })
        .collect())
}

#[derive(Debug, PartialEq)]
enum Token {
    Text(String),
    Number(f64),
    Flag,
}

/// The values of a TextGrid in order: quoted strings, numbers and `<exists>` flags. Keys
/// (`xmin =`), item indices (`[1]`) and comments are skipped, so that the long and the short text
/// formats give the same sequence.
fn tokens(text: &str) -> Vec<Token> {
    let mut out = Vec::new();
    let mut chars = text.chars().peekable();
    while let Some(&c) = chars.peek() {
        match c {
            '"' => {
                chars.next();
                let mut s = String::new();
                while let Some(c) = chars.next() {
                    if c == '"' {
                        if chars.peek() == Some(&'"') {
                            chars.next();
                            s.push('"');
                        } else {
                            break;
                        }
                    } else {
                        s.push(c);
                    }
                }
                out.push(Token::Text(s));
            }
            '[' => {
                for c in chars.by_ref() {
                    if c == ']' {
                        break;
                    }
                }
            }
            '<' => {
                for c in chars.by_ref() {
                    if c == '>' {
                        break;
                    }
                }
                out.push(Token::Flag);
            }
            '!' => {
                for c in chars.by_ref() {
                    if c == '\n' {
                        break;
                    }
                }
            }
            c if c.is_ascii_digit() || c == '-' || c == '+' || c == '.' => {
                let mut s = String::new();
                while let Some(&c) = chars.peek() {
                    if c.is_whitespace() {
                        break;
                    }
                    s.push(c);
                    chars.next();
                }
                if let Ok(v) = s.parse::<f64>() {
                    out.push(Token::Number(v));
                }
            }
            _ => {
                chars.next();
            }
        }
    }
    out
}

fn textgrid(path: &Path, text: &str, tier: Option<&str>) -> Result<Vec<Interval>, LabelError> {
    let fail = |message: String| LabelError::File { path: path.into(), message };
    let toks = tokens(text);
    let mut at = 0;
    let mut next = || {
        let t = toks.get(at);
        at += 1;
        t
    };
    let text_of = |t: Option<&Token>| match t {
        Some(Token::Text(s)) => Ok(s.clone()),
        other => Err(format!("expected a quoted string, found {other:?}")),
    };
    let number_of = |t: Option<&Token>| match t {
        Some(Token::Number(v)) => Ok(*v),
        other => Err(format!("expected a number, found {other:?}")),
    };
    if text_of(next()).map_err(&fail)? != "ooTextFile" || text_of(next()).map_err(&fail)? != "TextGrid" {
        return Err(fail(
            "not a Praat TextGrid (expected File type = \"ooTextFile\", Object class = \"TextGrid\")".into(),
        ));
    }
    number_of(next()).map_err(&fail)?;
    number_of(next()).map_err(&fail)?;
    if next() != Some(&Token::Flag) {
        return Err(fail("expected <exists> after the time range".into()));
    }
    let tiers = number_of(next()).map_err(&fail)? as usize;
    let mut found: Vec<(String, Vec<Interval>)> = Vec::new();
    for _ in 0..tiers {
        let class = text_of(next()).map_err(&fail)?;
        let name = text_of(next()).map_err(&fail)?;
        number_of(next()).map_err(&fail)?;
        number_of(next()).map_err(&fail)?;
        let count = number_of(next()).map_err(&fail)? as usize;
        let mut intervals = Vec::new();
        for _ in 0..count {
            if class == "IntervalTier" {
                let start_s = number_of(next()).map_err(&fail)?;
                let end_s = number_of(next()).map_err(&fail)?;
                intervals.push(Interval { start_s, end_s, label: text_of(next()).map_err(&fail)? });
            } else {
                number_of(next()).map_err(&fail)?;
                text_of(next()).map_err(&fail)?;
            }
        }
        if class == "IntervalTier" {
            found.push((name, intervals));
        }
    }
    let pick = match tier {
        Some(want) => found.iter().position(|(n, _)| n == want).ok_or_else(|| {
            fail(format!(
                "no interval tier named '{want}'; the tiers are: {}",
                found.iter().map(|t| t.0.as_str()).collect::<Vec<_>>().join(", ")
            ))
        })?,
        None => found
            .iter()
            .position(|(n, _)| n.eq_ignore_ascii_case("phones") || n.eq_ignore_ascii_case("phone"))
            .unwrap_or(0),
    };
    let (_, intervals) = found.into_iter().nth(pick).ok_or_else(|| fail("no interval tier".into()))?;
    // Empty intervals are pauses between labels, not phones.
    Ok(intervals.into_iter().filter(|i| !i.label.trim().is_empty()).collect())
}

/// A Praat TextGrid (long text format) with one interval tier `tier` holding `intervals` (in
/// time order, gaps written as empty intervals) from 0 to `end_s`.
pub fn to_textgrid(intervals: &[Interval], tier: &str, end_s: f64) -> String {
    let mut cells: Vec<(f64, f64, &str)> = Vec::new();
    let mut at = 0.0;
    for iv in intervals {
        if iv.start_s > at + 1e-9 {
            cells.push((at, iv.start_s, ""));
        }
        cells.push((iv.start_s.max(at), iv.end_s, &iv.label));
        at = iv.end_s;
    }
    let end = end_s.max(at);
    if end > at + 1e-9 {
        cells.push((at, end, ""));
    }
    let quote = |s: &str| s.replace('"', "\"\"");
    let mut out = format!(
        "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\nxmin = 0\nxmax = {end}\ntiers? <exists>\nsize = 1\nitem []:\n    item [1]:\n        class = \"IntervalTier\"\n        name = \"{}\"\n        xmin = 0\n        xmax = {end}\n        intervals: size = {}\n",
        quote(tier),
        cells.len()
    );
    for (i, (a, b, label)) in cells.iter().enumerate() {
        out.push_str(&format!(
            "        intervals [{}]:\n            xmin = {a}\n            xmax = {b}\n            text = \"{}\"\n",
            i + 1,
            quote(label)
        ));
    }
    out
}
