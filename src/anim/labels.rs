//! Phone labels: `start,end,label` CSV, Praat TextGrid (interval tiers, long and short text
//! formats, UTF-8 or UTF-16) and HTK/MOCHA `.lab`.

use std::path::{Path, PathBuf};

/// One labelled interval, in seconds.
#[derive(Clone, Debug, PartialEq)]
pub struct Interval {
    /// Where it starts.
    pub start_s: f64,
    /// Where it ends.
    pub end_s: f64,
    /// Its label as written (a phone, a word, a pause).
    pub label: String,
}

/// A label file that cannot be read, naming the file (and the line where one is at fault).
#[derive(Debug, thiserror::Error)]
pub enum LabelError {
    /// The file cannot be read. The error is shown in the message, not chained, so that it is
    /// printed once.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why it cannot be read.
        error: std::io::Error,
    },
    /// A line that is not what its format says.
    #[error("{}:{line}: {message}", path.display())]
    Line {
        /// The file.
        path: PathBuf,
        /// The line, 1-based.
        line: usize,
        /// What is wrong there.
        message: String,
    },
    /// The file as a whole (no tier, no labels, intervals out of order).
    #[error("{}: {message}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
}

/// Labels as read, with what the reader assumed where the file left it open (the tier, the time
/// unit, the format's variant), for the command to tell the user.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LabelFile {
    /// The intervals in time order.
    pub intervals: Vec<Interval>,
    /// What the reader assumed, one sentence each.
    pub notes: Vec<String>,
}

/// Reads labels, choosing the format by extension (`.csv`, `.TextGrid`, `.lab`). For a TextGrid,
/// `tier` names the interval tier (default: one named "phones" or "phone", else the first).
pub fn read_labels(path: &Path, tier: Option<&str>) -> Result<Vec<Interval>, LabelError> {
    Ok(read_label_file(path, tier)?.intervals)
}

/// An interval and the line it was read from.
struct Row {
    interval: Interval,
    line: usize,
}

/// [`read_labels`] with its notes. Every format obeys one set of rules: times are finite seconds
/// ≥ 0, each interval lasts more than 0 s, and intervals come in time order without overlapping
/// (a TextGrid's empty intervals, its pauses, are then dropped). What breaks them is refused with
/// its line, never dropped or reordered.
pub fn read_label_file(path: &Path, tier: Option<&str>) -> Result<LabelFile, LabelError> {
    let bytes = std::fs::read(path).map_err(|error| LabelError::Io { path: path.into(), error })?;
    let text = crate::text::decode(&bytes)
        .ok_or_else(|| LabelError::File { path: path.into(), message: "not UTF-8 or UTF-16 text".into() })?;
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if let (Some(tier), false) = (tier, ext == "textgrid") {
        return Err(LabelError::File {
            path: path.into(),
            message: format!(
                "a tier ('{tier}') is named, but only a TextGrid has tiers; this file has one list of labels"
            ),
        });
    }
    let mut notes = Vec::new();
    let rows = match ext.as_str() {
        "textgrid" => textgrid(path, &text, tier, &mut notes)?,
        "lab" => lab(path, &text, &mut notes)?,
        _ => csv(path, &text, &mut notes)?,
    };
    check_rows(path, &rows)?;
    let intervals: Vec<Interval> = rows
        .into_iter()
        .map(|r| r.interval)
        // Empty intervals are pauses between labels, not phones.
        .filter(|i| !i.label.trim().is_empty())
        .collect();
    Ok(LabelFile { intervals, notes })
}

fn check_rows(path: &Path, rows: &[Row]) -> Result<(), LabelError> {
    let mut previous: Option<&Row> = None;
    for row in rows {
        let fail = |message: String| LabelError::Line { path: path.into(), line: row.line, message };
        let Interval { start_s, end_s, label } = &row.interval;
        let (start, end) = (crate::numbers::readable(*start_s), crate::numbers::readable(*end_s));
        if !(start_s.is_finite() && end_s.is_finite() && *start_s >= 0.0) {
            return Err(fail(format!("'{label}' from {start} to {end} s: times must be seconds ≥ 0")));
        }
        if end_s <= start_s {
            let lasts = if end_s == start_s {
                "lasts 0 s".to_string()
            } else {
                format!("ends ({end} s) before it starts ({start} s)")
            };
            return Err(fail(format!("'{label}' {lasts}: every interval must last longer than 0 s")));
        }
        if let Some(p) = previous
            && *start_s < p.interval.end_s - 1e-9
        {
            return Err(fail(format!(
                "'{label}' starts at {start} s, before '{}' (line {}) ends at {} s: intervals must come in time order without overlapping",
                p.interval.label,
                p.line,
                crate::numbers::readable(p.interval.end_s)
            )));
        }
        previous = Some(row);
    }
    Ok(())
}

/// A CSV column's time unit by its name's suffix.
fn time_column(name: &str, bases: &[&str]) -> Option<f64> {
    let name = name.trim().trim_matches('"').to_ascii_lowercase();
    bases.iter().find_map(|base| {
        let rest = name.strip_prefix(base)?;
        match rest {
            "" | "_s" | "_sec" | "_secs" | "_seconds" | "_time" | "time" | " (s)" => Some(1.0),
            "_ms" | " (ms)" => Some(1e-3),
            _ => None,
        }
    })
}

const START_NAMES: [&str; 6] = ["start", "begin", "onset", "xmin", "tmin", "from"];
const END_NAMES: [&str; 6] = ["end", "stop", "offset", "xmax", "tmax", "to"];
const LABEL_NAMES: [&str; 7] = ["label", "phone", "phoneme", "text", "segment", "word", "name"];

/// `start,end,label` rows, in seconds; a header row names the columns (`start_ms` is read in
/// milliseconds), without one the first three columns are taken in that order.
fn csv(path: &Path, text: &str, notes: &mut Vec<String>) -> Result<Vec<Row>, LabelError> {
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()).peekable();
    let split = |line: &str| -> Vec<String> { line.split(',').map(|f| f.trim().to_string()).collect() };
    // Columns: start, end, label, and the start's and end's units (seconds per unit).
    let mut columns = (0, 1, 2, 1.0, 1.0);
    if let Some(&(i, first)) = lines.peek() {
        let fields = split(first);
        if fields.first().is_some_and(|f| f.parse::<f64>().is_err()) {
            let find =
                |bases: &[&str]| fields.iter().enumerate().find_map(|(c, f)| time_column(f, bases).map(|u| (c, u)));
            let header_error = |what: &str| LabelError::Line {
                path: path.into(),
                line: i + 1,
                message: format!(
                    "the header `{}` has no {what} column (expected e.g. start,end,label; times in seconds, or start_ms,end_ms in milliseconds)",
                    first.trim()
                ),
            };
            let (start, start_unit) = find(&START_NAMES).ok_or_else(|| header_error("start time"))?;
            let (end, end_unit) = find(&END_NAMES).ok_or_else(|| header_error("end time"))?;
            let label = fields
                .iter()
                .position(|f| LABEL_NAMES.contains(&f.trim_matches('"').to_ascii_lowercase().as_str()))
                .or_else(|| (0..fields.len()).find(|c| *c != start && *c != end))
                .ok_or_else(|| header_error("label"))?;
            if start_unit != 1.0 || end_unit != 1.0 {
                notes.push(format!("{}: times read in milliseconds, as the header names them", path.display()));
            }
            columns = (start, end, label, start_unit, end_unit);
            lines.next();
        }
    }
    let (start_col, end_col, label_col, start_unit, end_unit) = columns;
    let width = start_col.max(end_col).max(label_col) + 1;
    let mut out = Vec::new();
    for (i, line) in lines {
        let fields = split(line);
        let err = |message: String| LabelError::Line { path: path.into(), line: i + 1, message };
        if fields.len() < width {
            return Err(err(format!("expected start,end,label; found {} field(s)", fields.len())));
        }
        let time = |c: usize| {
            fields[c].parse::<f64>().map_err(|_| err(format!("'{}' is not a time (column {})", fields[c], c + 1)))
        };
        let (start_s, end_s) = (time(start_col)? * start_unit, time(end_col)? * end_unit);
        // A label in the last column may hold commas.
        let label = if label_col + 1 == width { fields[label_col..].join(",") } else { fields[label_col].clone() };
        out.push(Row {
            interval: Interval { start_s, end_s, label: label.trim_matches('"').to_string() },
            line: i + 1,
        });
    }
    Ok(out)
}

/// HTK (times in 100 ns units, integers) or MOCHA (seconds) `start end label` lines, or an xwaves
/// file (a header, a `#` line, then `end colour label` lines).
fn lab(path: &Path, text: &str, notes: &mut Vec<String>) -> Result<Vec<Row>, LabelError> {
    if let Some(hash) = text.lines().position(|l| l.trim() == "#") {
        notes.push(format!(
            "{}: read as an xwaves label file (end time, colour, label after its `#` line)",
            path.display()
        ));
        return xwaves(path, text, hash + 1);
    }
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.is_empty() || fields[0] == "." {
            continue;
        }
        let err = |message: String| LabelError::Line { path: path.into(), line: i + 1, message };
        if fields.len() < 3 {
            return Err(err(format!(
                "expected `start end label`, found {} field(s) (an xwaves file needs its `#` header line)",
                fields.len()
            )));
        }
        let number = |f: &str| f.parse::<f64>().map_err(|_| err(format!("'{f}' is not a time")));
        let (start, end) = (number(fields[0])?, number(fields[1])?);
        let integers = !fields[0].contains(['.', 'e', 'E']) && !fields[1].contains(['.', 'e', 'E']);
        rows.push((
            Row { interval: Interval { start_s: start, end_s: end, label: fields[2].to_string() }, line: i + 1 },
            integers,
        ));
    }
    // HTK writes integers in 100 ns units; a file of integer seconds past 1000 s is rare enough
    // to be read as HTK, and the note says so either way.
    let integers = !rows.is_empty() && rows.iter().all(|r| r.1);
    let end = rows.iter().map(|r| r.0.interval.end_s).fold(0.0, f64::max);
    let htk = integers && end > 1000.0;
    let ticks_per_s = if htk { 1e7 } else { 1.0 };
    if htk {
        notes.push(format!(
            "{}: times read as HTK's 100 ns units (every time is an integer): the labels last {:.3} s",
            path.display(),
            end / ticks_per_s
        ));
    } else if integers {
        notes.push(format!(
            "{}: integer times read as seconds: the labels last {end} s (in HTK's 100 ns units they would last {:.6} s)",
            path.display(),
            end / 1e7
        ));
    }
    Ok(rows
        .into_iter()
        .map(|(mut r, _)| {
            r.interval.start_s /= ticks_per_s;
            r.interval.end_s /= ticks_per_s;
            r
        })
        .collect())
}

/// xwaves entries from line `first` (0-based): each ends an interval begun where the last ended.
fn xwaves(path: &Path, text: &str, first: usize) -> Result<Vec<Row>, LabelError> {
    let mut rows = Vec::new();
    let mut start_s = 0.0;
    for (i, line) in text.lines().enumerate().skip(first) {
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.is_empty() {
            continue;
        }
        let err = |message: String| LabelError::Line { path: path.into(), line: i + 1, message };
        let end_s: f64 = fields[0].parse().map_err(|_| err(format!("'{}' is not an end time", fields[0])))?;
        let label = fields.get(2..).map(|l| l.join(" ")).unwrap_or_default();
        rows.push(Row { interval: Interval { start_s, end_s, label }, line: i + 1 });
        start_s = end_s;
    }
    Ok(rows)
}

#[derive(Debug, PartialEq)]
enum Token {
    Text(String),
    Number(f64),
    Flag,
}

/// The values of a TextGrid in order with their lines: quoted strings, numbers and `<exists>`
/// flags. Keys (`xmin =`), item indices (`[1]`) and comments are skipped, so that the long and the
/// short text formats give the same sequence.
fn tokens(text: &str) -> Vec<(Token, usize)> {
    let mut out = Vec::new();
    let mut line = 1;
    let mut chars = text.chars().peekable();
    let count = |c: char, line: &mut usize| {
        if c == '\n' {
            *line += 1;
        }
    };
    while let Some(&c) = chars.peek() {
        let at = line;
        match c {
            '"' => {
                chars.next();
                let mut s = String::new();
                while let Some(c) = chars.next() {
                    count(c, &mut line);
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
                out.push((Token::Text(s), at));
            }
            '[' | '<' | '!' => {
                let close = match c {
                    '[' => ']',
                    '<' => '>',
                    _ => '\n',
                };
                for c in chars.by_ref() {
                    count(c, &mut line);
                    if c == close {
                        break;
                    }
                }
                if c == '<' {
                    out.push((Token::Flag, at));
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
                    out.push((Token::Number(v), at));
                }
            }
            c => {
                count(c, &mut line);
                chars.next();
            }
        }
    }
    out
}

/// A token as a person reads it in a message.
fn describe(token: Option<&(Token, usize)>) -> String {
    match token {
        Some((Token::Text(s), _)) => format!("the text \"{s}\""),
        Some((Token::Number(v), _)) => format!("the number {}", crate::numbers::readable(*v)),
        Some((Token::Flag, _)) => "<exists>".into(),
        None => "the end of the file".into(),
    }
}

fn textgrid(path: &Path, text: &str, tier: Option<&str>, notes: &mut Vec<String>) -> Result<Vec<Row>, LabelError> {
    let toks = tokens(text);
    let last_line = text.lines().count().max(1);
    let mut at = 0;
    let mut next = || {
        let t = toks.get(at);
        at += 1;
        t
    };
    let line_of = |t: Option<&(Token, usize)>| t.map_or(last_line, |t| t.1);
    let expected = |what: &str, t: Option<&(Token, usize)>| LabelError::Line {
        path: path.into(),
        line: line_of(t),
        message: format!("expected {what}, found {}", describe(t)),
    };
    let text_of = |t: Option<&(Token, usize)>, what: &str| match t {
        Some((Token::Text(s), _)) => Ok(s.clone()),
        other => Err(expected(what, other)),
    };
    let number_of = |t: Option<&(Token, usize)>, what: &str| match t {
        Some((Token::Number(v), _)) => Ok(*v),
        other => Err(expected(what, other)),
    };
    let count_of = |t: Option<&(Token, usize)>, what: &str| match t {
        Some((Token::Number(v), _)) if *v >= 0.0 && v.fract() == 0.0 && *v <= 1e8 => Ok(*v as usize),
        other => Err(expected(what, other)),
    };
    let header = (next(), next());
    if !matches!(header, (Some((Token::Text(a), _)), Some((Token::Text(b), _))) if a == "ooTextFile" && b == "TextGrid")
    {
        return Err(LabelError::File {
            path: path.into(),
            message:
                "not a Praat TextGrid in text format (expected File type = \"ooTextFile\", Object class = \"TextGrid\")"
                    .into(),
        });
    }
    number_of(next(), "the TextGrid's start time (xmin)")?;
    number_of(next(), "the TextGrid's end time (xmax)")?;
    let flag = next();
    if !matches!(flag, Some((Token::Flag, _))) {
        return Err(expected("<exists> (tiers? <exists>)", flag));
    }
    let tiers = count_of(next(), "the number of tiers (size)")?;
    let mut found: Vec<(String, Vec<Row>)> = Vec::new();
    for _ in 0..tiers {
        let class_token = next();
        let class = text_of(class_token, "a tier's class (\"IntervalTier\" or \"TextTier\")")?;
        if class != "IntervalTier" && class != "TextTier" {
            return Err(expected("a tier's class (\"IntervalTier\" or \"TextTier\")", class_token));
        }
        let name = text_of(next(), "the tier's name")?;
        number_of(next(), "the tier's start time (xmin)")?;
        number_of(next(), "the tier's end time (xmax)")?;
        let count = count_of(next(), "the tier's number of intervals or points (size)")?;
        let mut rows = Vec::new();
        for _ in 0..count {
            if class == "IntervalTier" {
                let start = next();
                let start_s = number_of(start, "an interval's start time (xmin)")?;
                let end_s = number_of(next(), "an interval's end time (xmax)")?;
                let label = text_of(next(), "an interval's text")?;
                rows.push(Row { interval: Interval { start_s, end_s, label }, line: line_of(start) });
            } else {
                number_of(next(), "a point's time")?;
                text_of(next(), "a point's mark")?;
            }
        }
        if class == "IntervalTier" {
            found.push((name, rows));
        }
    }
    if let Some(extra) = next() {
        return Err(LabelError::Line {
            path: path.into(),
            line: extra.1,
            message: format!(
                "{} after the last of the tiers and intervals the TextGrid's sizes declare: is a size too small?",
                describe(Some(extra))
            ),
        });
    }
    let names = || found.iter().map(|t| format!("'{}'", t.0)).collect::<Vec<_>>().join(", ");
    let pick = match tier {
        Some(want) => found.iter().position(|(n, _)| n == want).ok_or_else(|| LabelError::File {
            path: path.into(),
            message: format!("no interval tier named '{want}'; the tiers are: {}", names()),
        })?,
        None => {
            match found.iter().position(|(n, _)| n.eq_ignore_ascii_case("phones") || n.eq_ignore_ascii_case("phone")) {
                Some(i) => i,
                None => {
                    if found.len() > 1 {
                        notes.push(format!(
                        "{}: no tier is named \"phones\": read the first, '{}' (the tiers: {}; choose one with --tier)",
                        path.display(),
                        found[0].0,
                        names()
                    ));
                    }
                    0
                }
            }
        }
    };
    let (name, rows) = found.into_iter().nth(pick).ok_or_else(|| LabelError::File {
        path: path.into(),
        message: "a valid TextGrid, but it has no interval tier".into(),
    })?;
    if rows.iter().all(|r| r.interval.label.trim().is_empty()) {
        notes.push(format!("{}: the tier '{name}' has no labelled interval", path.display()));
    }
    Ok(rows)
}

/// A Praat TextGrid (long text format) with one interval tier `tier` holding `intervals` (in
/// time order, gaps written as empty intervals) from 0 to `end_s`.
pub fn to_textgrid(intervals: &[Interval], tier: &str, end_s: f64) -> String {
    to_textgrid_tiers(&[(tier, intervals)], end_s)
}

/// A Praat TextGrid (long text format) with an interval tier per `(name, intervals)`, each in time
/// order, gaps written as empty intervals, from 0 to `end_s` (or the last interval's end), as the
/// Montreal Forced Aligner writes its `words` and `phones` tiers.
pub fn to_textgrid_tiers(tiers: &[(&str, &[Interval])], end_s: f64) -> String {
    let end = tiers.iter().flat_map(|(_, t)| t.last()).map(|i| i.end_s).fold(end_s, f64::max);
    let quote = |s: &str| s.replace('"', "\"\"");
    let mut out = format!(
        "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\nxmin = 0\nxmax = {end}\ntiers? <exists>\nsize = {}\nitem []:\n",
        tiers.len()
    );
    for (t, (name, intervals)) in tiers.iter().enumerate() {
        let mut cells: Vec<(f64, f64, &str)> = Vec::new();
        let mut at = 0.0;
        for iv in *intervals {
            if iv.start_s > at + 1e-9 {
                cells.push((at, iv.start_s, ""));
            }
            cells.push((iv.start_s.max(at), iv.end_s, &iv.label));
            at = iv.end_s;
        }
        if end > at + 1e-9 {
            cells.push((at, end, ""));
        }
        out.push_str(&format!(
            "    item [{}]:\n        class = \"IntervalTier\"\n        name = \"{}\"\n        xmin = 0\n        xmax = {end}\n        intervals: size = {}\n",
            t + 1,
            quote(name),
            cells.len()
        ));
        for (i, (a, b, label)) in cells.iter().enumerate() {
            out.push_str(&format!(
                "        intervals [{}]:\n            xmin = {a}\n            xmax = {b}\n            text = \"{}\"\n",
                i + 1,
                quote(label)
            ));
        }
    }
    out
}
