//! TRC (Motion Analysis / OpenSim): a tab-separated header of rate, units and marker names, then
//! `Frame#, Time, X1, Y1, Z1, ...` rows; empty cells are missing.

use std::collections::HashMap;
use std::io::{self, Write};
use std::path::Path;

use super::{Loaded, MarkerSet, MocapError, ReadOptions, mm_per_unit, parse_sample};

pub(super) fn read(path: &Path, options: &ReadOptions) -> Result<Loaded, MocapError> {
    let text = crate::text::read(path).map_err(|error| MocapError::Io { path: path.into(), error })?;
    parse(path, &text, options)
}

pub(super) fn parse(path: &Path, text: &str, options: &ReadOptions) -> Result<Loaded, MocapError> {
    let line_err = |line: usize, message: String| MocapError::Line { path: path.into(), line, message };
    let lines: Vec<&str> = text.lines().collect();
    if lines.len() < 5 {
        return Err(line_err(lines.len().max(1), "truncated TRC header: expected 5 header lines".into()));
    }
    if !lines[0].starts_with("PathFileType") {
        return Err(line_err(1, "not a TRC file: the first line must start with PathFileType".into()));
    }
    let keys: Vec<&str> = lines[1].split('\t').map(str::trim).collect();
    let values: Vec<&str> = lines[2].split('\t').map(str::trim).collect();
    let header: HashMap<&str, &str> = keys.iter().copied().zip(values.iter().copied()).collect();
    let field = |key: &str| -> Result<&str, MocapError> {
        header.get(key).copied().ok_or_else(|| MocapError::Field {
            path: path.into(),
            line: 3,
            field: key.into(),
            message: "missing from the TRC header".into(),
        })
    };
    let number = |key: &str| -> Result<f64, MocapError> {
        let v = field(key)?;
        v.parse::<f64>().map_err(|_| MocapError::Field {
            path: path.into(),
            line: 3,
            field: key.into(),
            message: format!("'{v}' is not a number"),
        })
    };
    let scale = {
        let units = field("Units")?;
        mm_per_unit(units).ok_or_else(|| MocapError::Field {
            path: path.into(),
            line: 3,
            field: "Units".into(),
            message: format!("unknown unit '{units}' (mm, cm or m)"),
        })?
    };
    let rate_hz = match options.rate_hz {
        Some(r) => r,
        None => number("DataRate")?,
    };
    let declared_markers = number("NumMarkers")? as usize;

    let name_fields: Vec<&str> = lines[3].split('\t').collect();
    let names: Vec<String> =
        name_fields.iter().skip(2).map(|s| s.trim()).filter(|s| !s.is_empty()).map(String::from).collect();
    if names.len() != declared_markers {
        return Err(line_err(
            4,
            format!("NumMarkers says {declared_markers} but the name row has {} names", names.len()),
        ));
    }
    let m = names.len();
    let mut positions = Vec::new();
    let mut row = vec![f64::NAN; m * 3];
    for (index, line) in lines.iter().enumerate().skip(5) {
        if line.trim().is_empty() {
            continue;
        }
        let line_no = index + 1;
        let fields: Vec<&str> = line.split('\t').collect();
        if fields.len() > 2 + 3 * m && fields[2 + 3 * m..].iter().any(|f| !f.trim().is_empty()) {
            return Err(line_err(line_no, format!("expected at most {} fields, found {}", 2 + 3 * m, fields.len())));
        }
        if fields.len() < 2 {
            return Err(line_err(line_no, "expected Frame# and Time fields".into()));
        }
        row.fill(f64::NAN);
        for (k, text) in fields.iter().enumerate().skip(2).take(3 * m) {
            let v = parse_sample(text).map_err(|message| MocapError::Field {
                path: path.into(),
                line: line_no,
                field: format!("{}.{}", names[(k - 2) / 3], ["X", "Y", "Z"][(k - 2) % 3]),
                message,
            })?;
            row[k - 2] = v * scale;
        }
        positions.extend_from_slice(&row);
    }
    Ok(Loaded {
        markers: MarkerSet { names, rate_hz, axes_present: [true; 3], positions, start_s: 0.0 },
        warnings: Vec::new(),
    })
}

pub(super) fn write(w: &mut dyn Write, set: &MarkerSet) -> io::Result<()> {
    let frames = set.frames();
    let m = set.markers();
    writeln!(w, "PathFileType\t4\t(X/Y/Z)\tfacefactor.trc")?;
    writeln!(w, "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames")?;
    writeln!(w, "{r}\t{r}\t{frames}\t{m}\tmm\t{r}\t1\t{frames}", r = set.rate_hz)?;
    write!(w, "Frame#\tTime")?;
    for name in &set.names {
        write!(w, "\t{name}\t\t")?;
    }
    writeln!(w)?;
    write!(w, "\t")?;
    for i in 1..=m {
        write!(w, "\tX{i}\tY{i}\tZ{i}")?;
    }
    writeln!(w)?;
    writeln!(w)?;
    for f in 0..frames {
        write!(w, "{}\t{}", f + 1, set.time_s(f))?;
        // TRC is a 3D format: an axis the recording lacks is written as zeros.
        for (k, v) in set.frame(f).iter().enumerate() {
            if !set.axes_present[k % 3] {
                write!(w, "\t0")?
            } else if v.is_finite() {
                write!(w, "\t{v}")?
            } else {
                write!(w, "\t")?
            }
        }
        writeln!(w)?;
    }
    Ok(())
}
