//! `--axes`: which file axis, with which sign, becomes each model axis.

use super::{AXIS_NAMES, MarkerSet, MocapError};

/// For each model axis (x lateral, y frontal, z vertical): the file axis it comes from and a sign.
/// A model axis with no source is absent (2D data).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct AxisMap {
    pub sources: [Option<(usize, i8)>; 3],
}

impl Default for AxisMap {
    fn default() -> Self {
        AxisMap { sources: [Some((0, 1)), Some((1, 1)), Some((2, 1))] }
    }
}

impl AxisMap {
    /// Parses `x=y,y=-x,z=z`; a file axis may be written `x` or `px` (as in `TT_px` columns).
    pub fn parse(spec: &str) -> Result<AxisMap, MocapError> {
        let err = |message: String| MocapError::Axes { spec: spec.to_string(), message };
        let axis = |s: &str| -> Option<usize> {
            let s = s.trim().to_ascii_lowercase();
            let s = s.strip_prefix('p').filter(|r| r.len() == 1).unwrap_or(&s);
            AXIS_NAMES.iter().position(|c| s.len() == 1 && s.starts_with(*c))
        };
        let mut sources = [None; 3];
        for part in spec.split(',').filter(|p| !p.trim().is_empty()) {
            let (lhs, rhs) =
                part.split_once('=').ok_or_else(|| err(format!("'{part}' is not MODEL=FILE, e.g. x=-y")))?;
            let model = axis(lhs).ok_or_else(|| err(format!("'{}' is not a model axis (x, y or z)", lhs.trim())))?;
            let rhs = rhs.trim();
            let (sign, name) = match rhs.strip_prefix('-') {
                Some(rest) => (-1, rest),
                None => (1, rhs.strip_prefix('+').unwrap_or(rhs)),
            };
            let file = axis(name).ok_or_else(|| err(format!("'{rhs}' is not a file axis (x, y, z, px, py, pz)")))?;
            if sources[model].is_some() {
                return Err(err(format!("model axis {} is given twice", AXIS_NAMES[model])));
            }
            if sources.iter().flatten().any(|&(f, _)| f == file) {
                return Err(err(format!("file axis {} is used twice", AXIS_NAMES[file])));
            }
            sources[model] = Some((file, sign));
        }
        if sources.iter().flatten().count() < 2 {
            return Err(err("map at least two axes".into()));
        }
        Ok(AxisMap { sources })
    }

    /// The mapped recording; a source axis the file lacks is an error.
    pub fn apply(&self, set: &MarkerSet) -> Result<MarkerSet, MocapError> {
        for &(file, _) in self.sources.iter().flatten() {
            if !set.axes_present[file] {
                return Err(MocapError::Axes {
                    spec: self.to_string(),
                    message: format!("the recording has no {} axis", AXIS_NAMES[file]),
                });
            }
        }
        let mut out = set.clone();
        out.axes_present = self.sources.map(|s| s.is_some());
        for (dst, src) in out.positions.chunks_exact_mut(3).zip(set.positions.chunks_exact(3)) {
            for a in 0..3 {
                dst[a] = match self.sources[a] {
                    Some((f, sign)) => sign as f64 * src[f],
                    None => f64::NAN,
                };
            }
        }
        Ok(out)
    }
}

impl std::fmt::Display for AxisMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let parts: Vec<String> = (0..3)
            .filter_map(|a| {
                self.sources[a].map(|(src, sign)| {
                    format!("{}={}{}", AXIS_NAMES[a], if sign < 0 { "-" } else { "" }, AXIS_NAMES[src])
                })
            })
            .collect();
        f.write_str(&parts.join(","))
    }
}
