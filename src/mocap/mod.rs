//! Marker recordings: names, frame rate and `T × M × 3` positions in millimetres, with missing
//! samples as `NaN`. Readers and writers for C3D, TRC and the wide CSV, and the mapping of a
//! file's axes onto the model's (x lateral, y frontal, z vertical). Knows nothing of models.

mod axes;
mod c3d;
mod csv;
mod trc;

use std::path::{Path, PathBuf};

pub use axes::AxisMap;
pub use c3d::{C3dFormat, C3dOptions, write_c3d};

/// Axis letters of the model's convention, indexed 0, 1, 2.
pub const AXIS_NAMES: [char; 3] = ['x', 'y', 'z'];

/// A marker recording. Positions are stored frame-major: `positions[(frame * M + marker) * 3 + axis]`.
#[derive(Clone, Debug, PartialEq)]
pub struct MarkerSet {
    pub names: Vec<String>,
    pub rate_hz: f64,
    /// Which axes the recording has: 2D midsagittal data (EMA, x-ray) has only two.
    pub axes_present: [bool; 3],
    /// Millimetres; `NaN` = missing (never 0: a zero is a real coordinate); an absent axis is `NaN`.
    pub positions: Vec<f64>,
    /// The time of frame 0 in seconds (a recording need not start at 0).
    pub start_s: f64,
}

impl MarkerSet {
    /// A recording of `frames` frames with every sample missing.
    pub fn new_missing(names: Vec<String>, rate_hz: f64, axes_present: [bool; 3], frames: usize) -> Self {
        let positions = vec![f64::NAN; frames * names.len() * 3];
        MarkerSet { names, rate_hz, axes_present, positions, start_s: 0.0 }
    }

    pub fn frames(&self) -> usize {
        if self.names.is_empty() { 0 } else { self.positions.len() / (3 * self.names.len()) }
    }

    pub fn markers(&self) -> usize {
        self.names.len()
    }

    /// Indices of the axes present, in x, y, z order.
    pub fn present_axes(&self) -> Vec<usize> {
        (0..3).filter(|&a| self.axes_present[a]).collect()
    }

    pub fn dims(&self) -> usize {
        self.axes_present.iter().filter(|&&p| p).count()
    }

    #[inline]
    pub fn point(&self, frame: usize, marker: usize) -> [f64; 3] {
        let i = (frame * self.names.len() + marker) * 3;
        [self.positions[i], self.positions[i + 1], self.positions[i + 2]]
    }

    #[inline]
    pub fn set_point(&mut self, frame: usize, marker: usize, p: [f64; 3]) {
        let i = (frame * self.names.len() + marker) * 3;
        self.positions[i..i + 3].copy_from_slice(&p);
    }

    /// The frame's positions, `M × 3`.
    pub fn frame(&self, frame: usize) -> &[f64] {
        let m = self.names.len() * 3;
        &self.positions[frame * m..(frame + 1) * m]
    }

    pub fn frame_mut(&mut self, frame: usize) -> &mut [f64] {
        let m = self.names.len() * 3;
        &mut self.positions[frame * m..(frame + 1) * m]
    }

    /// A marker is visible in a frame when every present axis holds a number.
    #[inline]
    pub fn is_visible(&self, frame: usize, marker: usize) -> bool {
        let p = self.point(frame, marker);
        (0..3).all(|a| !self.axes_present[a] || p[a].is_finite())
    }

    pub fn time_s(&self, frame: usize) -> f64 {
        self.start_s + frame as f64 / self.rate_hz
    }

    pub fn marker_index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// Indices of the named markers, or an error naming the first unknown one and where it came from.
    pub fn indices_of(&self, names: &[String], context: &str) -> Result<Vec<usize>, MocapError> {
        names
            .iter()
            .map(|n| {
                self.marker_index(n).ok_or_else(|| MocapError::UnknownMarker {
                    name: n.clone(),
                    context: context.to_string(),
                    available: self.names.join(", "),
                })
            })
            .collect()
    }

    /// A recording of the given markers only, in the given order.
    pub fn with_markers(&self, indices: &[usize]) -> MarkerSet {
        let mut out = MarkerSet::new_missing(
            indices.iter().map(|&i| self.names[i].clone()).collect(),
            self.rate_hz,
            self.axes_present,
            self.frames(),
        );
        for f in 0..self.frames() {
            for (j, &i) in indices.iter().enumerate() {
                out.set_point(f, j, self.point(f, i));
            }
        }
        out.start_s = self.start_s;
        out
    }

    /// Checks the invariants a reader must establish: unique names, a positive rate, consistent sizes.
    pub(crate) fn validate(&self, path: &Path) -> Result<(), MocapError> {
        let fail = |message: String| Err(MocapError::File { path: path.to_path_buf(), message });
        if self.names.is_empty() {
            return fail("no markers found".into());
        }
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0) {
            return fail(format!("frame rate {} Hz is not a positive number", self.rate_hz));
        }
        let mut sorted: Vec<&String> = self.names.iter().collect();
        sorted.sort();
        if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
            return fail(format!("marker name '{}' appears twice", w[0]));
        }
        if self.frames() == 0 {
            return fail("no frames found".into());
        }
        Ok(())
    }
}

/// Errors of reading, writing and mapping recordings. Each names the file and, where it can, the
/// line or byte offset and the field.
#[derive(Debug, thiserror::Error)]
pub enum MocapError {
    #[error("{}: {error}", path.display())]
    /// The error is shown in the message, not chained, so that it is printed once.
    Io { path: PathBuf, error: std::io::Error },
    #[error("{}:{line}: field '{field}': {message}", path.display())]
    Field { path: PathBuf, line: usize, field: String, message: String },
    #[error("{}:{line}: {message}", path.display())]
    Line { path: PathBuf, line: usize, message: String },
    #[error("{}: byte {offset}: {message}", path.display())]
    Binary { path: PathBuf, offset: u64, message: String },
    #[error("{}: {message}", path.display())]
    File { path: PathBuf, message: String },
    #[error("unknown marker '{name}' in {context}; the recording has: {available}")]
    UnknownMarker { name: String, context: String, available: String },
    #[error("--axes '{spec}': {message}")]
    Axes { spec: String, message: String },
    #[error("{}: unknown file type; use .c3d, .trc or .csv", path.display())]
    UnknownFormat { path: PathBuf },
}

/// The file formats facefactor reads and writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    C3d,
    Trc,
    Csv,
}

impl Format {
    pub fn from_path(path: &Path) -> Result<Format, MocapError> {
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        match ext.as_str() {
            "c3d" => Ok(Format::C3d),
            "trc" => Ok(Format::Trc),
            "csv" | "tsv" | "txt" => Ok(Format::Csv),
            _ => Err(MocapError::UnknownFormat { path: path.to_path_buf() }),
        }
    }
}

/// What a reader needs beyond the file.
#[derive(Clone, Debug, Default)]
pub struct ReadOptions {
    /// Overrides the file's rate; required for a CSV without a time column.
    pub rate_hz: Option<f64>,
}

/// A recording as read, with the reader's warnings (ignored columns and the like).
#[derive(Debug)]
pub struct Loaded {
    pub markers: MarkerSet,
    pub warnings: Vec<String>,
}

/// Reads a recording, choosing the reader by the file's extension.
pub fn read(path: &Path, options: &ReadOptions) -> Result<Loaded, MocapError> {
    let loaded = match Format::from_path(path)? {
        Format::C3d => c3d::read(path, options)?,
        Format::Trc => trc::read(path, options)?,
        Format::Csv => csv::read(path, options)?,
    };
    loaded.markers.validate(path)?;
    Ok(loaded)
}

/// Writes a recording, choosing the writer by the file's extension. The file appears whole or not
/// at all.
pub fn write(path: &Path, markers: &MarkerSet) -> Result<(), MocapError> {
    match Format::from_path(path)? {
        Format::C3d => write_c3d(path, markers, &C3dOptions::default()),
        Format::Trc => crate::fsutil::write_atomically(path, |w| trc::write(w, markers)),
        Format::Csv => crate::fsutil::write_atomically(path, |w| csv::write(w, markers)),
    }
    .map_err(|error| MocapError::Io { path: path.to_path_buf(), error })
}

/// Millimetres per unit for a unit name of a file header.
pub(crate) fn mm_per_unit(unit: &str) -> Option<f64> {
    match unit.trim().to_ascii_lowercase().as_str() {
        "mm" | "" => Some(1.0),
        "cm" => Some(10.0),
        "m" => Some(1000.0),
        _ => None,
    }
}

/// Parses a sample: empty or `NaN` is missing.
pub(crate) fn parse_sample(text: &str) -> Result<f64, String> {
    let t = text.trim();
    if t.is_empty() || t.eq_ignore_ascii_case("nan") {
        return Ok(f64::NAN);
    }
    match t.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Ok(f64::NAN),
        Err(_) => Err(format!("'{t}' is not a number")),
    }
}
