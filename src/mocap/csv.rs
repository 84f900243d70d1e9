//! The wide CSV: `frame,time,<NAME>_x,<NAME>_y,<NAME>_z,...` (also `_X`, `.x`, `_px` suffixes).

use std::io::{self, Write};
use std::path::Path;

use super::{AXIS_NAMES, Loaded, MarkerSet, MocapError, ReadOptions, parse_sample};

/// Column-name suffixes for the three file axes, tried in this order.
const SUFFIXES: [[&str; 3]; 4] = [["_px", "_py", "_pz"], ["_x", "_y", "_z"], ["_X", "_Y", "_Z"], [".x", ".y", ".z"]];

enum Column {
    Time,
    Frame,
    Coord { marker: usize, axis: usize },
    Ignored,
}

fn split_marker_column(name: &str) -> Option<(&str, usize)> {
    for family in SUFFIXES {
        for (axis, suffix) in family.iter().enumerate() {
            if let Some(stem) = name.strip_suffix(suffix).filter(|s| !s.is_empty()) {
                return Some((stem, axis));
            }
        }
    }
    None
}

pub(super) fn read(path: &Path, options: &ReadOptions) -> Result<Loaded, MocapError> {
    let text = crate::text::read(path).map_err(|error| MocapError::Io { path: path.into(), error })?;
    parse(path, &text, options)
}

pub(super) fn parse(path: &Path, text: &str, options: &ReadOptions) -> Result<Loaded, MocapError> {
    let line_err = |line: usize, message: String| MocapError::Line { path: path.into(), line, message };
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines.next().ok_or_else(|| line_err(1, "empty file: expected a header row".into()))?;
    let delim = if !header.contains(',') && header.contains('\t') { '\t' } else { ',' };
    let header: Vec<&str> = header.split(delim).map(|h| h.trim().trim_matches('"')).collect();

    let mut names: Vec<String> = Vec::new();
    // Marker name → index: a header of 80,000 markers is read in linear time.
    let mut index: std::collections::HashMap<&str, usize> = std::collections::HashMap::new();
    let mut has_axis: Vec<[bool; 3]> = Vec::new();
    let mut ignored = Vec::new();
    let mut columns = Vec::with_capacity(header.len());
    for h in &header {
        let lower = h.to_ascii_lowercase();
        let column = if lower == "time" || lower == "time_s" {
            Column::Time
        } else if lower == "frame" || lower == "frame#" {
            Column::Frame
        } else if let Some((stem, axis)) = split_marker_column(h) {
            let marker = *index.entry(stem).or_insert_with(|| {
                names.push(stem.to_string());
                has_axis.push([false; 3]);
                names.len() - 1
            });
            if has_axis[marker][axis] {
                return Err(line_err(1, format!("column '{h}' repeats marker {stem}'s {} axis", AXIS_NAMES[axis])));
            }
            has_axis[marker][axis] = true;
            Column::Coord { marker, axis }
        } else {
            ignored.push(h.to_string());
            Column::Ignored
        };
        columns.push(column);
    }
    if names.is_empty() {
        return Err(line_err(1, "no marker columns (NAME_x, NAME_y, NAME_z) in the header".into()));
    }
    let axes_present = has_axis[0];
    if let Some(m) = (0..names.len()).find(|&m| has_axis[m] != axes_present) {
        return Err(line_err(1, format!("marker {} has other axes than marker {}", names[m], names[0])));
    }
    if axes_present.iter().filter(|&&p| p).count() < 2 {
        return Err(line_err(1, "each marker needs at least two axis columns".into()));
    }
    let time_col = columns.iter().position(|c| matches!(c, Column::Time));

    let m = names.len();
    let mut positions = Vec::new();
    let mut times = Vec::new();
    let mut row = vec![f64::NAN; m * 3];
    for (index, line) in lines {
        let line_no = index + 1;
        let mut count = 0;
        row.fill(f64::NAN);
        for (field, column) in line.split(delim).zip(columns.iter().chain(std::iter::repeat(&Column::Ignored))) {
            count += 1;
            if count > header.len() {
                break;
            }
            let field_err = |message: String| MocapError::Field {
                path: path.into(),
                line: line_no,
                field: header[count - 1].to_string(),
                message,
            };
            match column {
                Column::Coord { marker, axis } => row[marker * 3 + axis] = parse_sample(field).map_err(field_err)?,
                Column::Time => {
                    let t = field
                        .trim()
                        .parse::<f64>()
                        .map_err(|_| field_err(format!("'{}' is not a time in seconds", field.trim())))?;
                    times.push(t);
                }
                Column::Frame | Column::Ignored => {}
            }
        }
        if count != header.len() {
            return Err(line_err(line_no, format!("expected {} fields, found {count}", header.len())));
        }
        positions.extend_from_slice(&row);
    }
    if times.is_empty() && positions.is_empty() {
        return Err(MocapError::File { path: path.into(), message: "no data rows after the header".into() });
    }
    let rate_hz = match (options.rate_hz, time_col) {
        (Some(rate), _) => rate,
        (None, Some(_)) => rate_from_times(&times).ok_or_else(|| MocapError::File {
            path: path.into(),
            message: "the time column does not increase steadily; give --rate".into(),
        })?,
        (None, None) => {
            return Err(MocapError::File {
                path: path.into(),
                message: "no time or time_s column: give the rate with --rate".into(),
            });
        }
    };
    let mut warnings = Vec::new();
    let mut start_s = 0.0;
    // With the rate from the time column, rows sit at their times: the first row's time is the
    // start, and rows missing in the middle are missing frames.
    if options.rate_hz.is_none() && !times.is_empty() {
        let t0 = times[0];
        let mut frame_of = Vec::with_capacity(times.len());
        for (row, &t) in times.iter().enumerate() {
            let exact = (t - t0) * rate_hz;
            let frame = exact.round();
            if (exact - frame).abs() > 0.4 || frame_of.last().is_some_and(|&f: &usize| frame as usize <= f) {
                return Err(MocapError::File {
                    path: path.into(),
                    message: format!(
                        "row {}: time {t} s is not on the {rate_hz} Hz frame grid after the rows before it; give --rate",
                        row + 1
                    ),
                });
            }
            frame_of.push(frame as usize);
        }
        let frames = frame_of.last().map_or(0, |f| f + 1);
        if frames > 100 * times.len() + 1000 {
            return Err(MocapError::File {
                path: path.into(),
                message: format!("the time column spans {frames} frames for {} rows; give --rate", times.len()),
            });
        }
        if frames > times.len() {
            warnings.push(format!(
                "{}: the time column skips {} frames (at {rate_hz} Hz); they are missing samples",
                path.display(),
                frames - times.len()
            ));
            let width = m * 3;
            let mut gridded = vec![f64::NAN; frames * width];
            for (row, &f) in frame_of.iter().enumerate() {
                gridded[f * width..(f + 1) * width].copy_from_slice(&positions[row * width..(row + 1) * width]);
            }
            positions = gridded;
        }
        start_s = t0;
    }
    if !ignored.is_empty() {
        warnings.push(format!(
            "{}: ignored {} column(s) that are not marker coordinates: {}",
            path.display(),
            ignored.len(),
            ignored.join(", ")
        ));
    }
    Ok(Loaded { markers: MarkerSet { names, rate_hz, axes_present, positions, start_s }, warnings })
}

/// The rate from a time column: the inverse of the median step, which must be positive.
pub(super) fn rate_from_times(times: &[f64]) -> Option<f64> {
    let mut steps: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    if steps.is_empty() {
        return None;
    }
    steps.sort_by(f64::total_cmp);
    let median = steps[steps.len() / 2];
    (median > 0.0 && steps[0] > 0.0).then(|| 1.0 / median)
}

pub(super) fn write(w: &mut dyn Write, set: &MarkerSet) -> io::Result<()> {
    let axes = set.present_axes();
    write!(w, "frame,time")?;
    for name in &set.names {
        for &a in &axes {
            write!(w, ",{name}_{}", AXIS_NAMES[a])?;
        }
    }
    writeln!(w)?;
    for f in 0..set.frames() {
        write!(w, "{f},{}", set.time_s(f))?;
        for m in 0..set.markers() {
            let p = set.point(f, m);
            for &a in &axes {
                if p[a].is_finite() { write!(w, ",{}", p[a])? } else { write!(w, ",")? }
            }
        }
        writeln!(w)?;
    }
    Ok(())
}
