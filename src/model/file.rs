//! The model file: JSON with a format version, written atomically; a malformed or newer file is
//! an error that says which.

use std::path::{Path, PathBuf};

use super::FactorModel;

/// The version this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;

#[derive(Debug, thiserror::Error)]
pub enum ModelFileError {
    #[error("{}: {error}", path.display())]
    /// The error is shown in the message, not chained, so that it is printed once.
    Io { path: PathBuf, error: std::io::Error },
    #[error("{}: not a facefactor model: {error}", path.display())]
    Malformed { path: PathBuf, error: serde_json::Error },
    #[error("{}: not a facefactor model (no format_version field)", path.display())]
    NotAModel { path: PathBuf },
    #[error("{}: model format version {found} is newer than this facefactor reads ({}); update facefactor", path.display(), FORMAT_VERSION)]
    Newer { path: PathBuf, found: u64 },
    #[error("{}: {field}: {message}", path.display())]
    Invalid { path: PathBuf, field: String, message: String },
}

impl FactorModel {
    pub fn save(&self, path: &Path) -> Result<(), ModelFileError> {
        crate::fsutil::write_atomically(path, |w| {
            serde_json::to_writer_pretty(&mut *w, self).map_err(std::io::Error::other)?;
            writeln!(w)
        })
        .map_err(|error| ModelFileError::Io { path: path.into(), error })
    }

    pub fn load(path: &Path) -> Result<FactorModel, ModelFileError> {
        let text = crate::text::read(path).map_err(|error| ModelFileError::Io { path: path.into(), error })?;
        FactorModel::from_json(path, &text)
    }

    pub fn from_json(path: &Path, text: &str) -> Result<FactorModel, ModelFileError> {
        let malformed = |error| ModelFileError::Malformed { path: path.into(), error };
        crate::text::json_keys_unique(text).map_err(malformed)?;
        let value: serde_json::Value = serde_json::from_str(text).map_err(malformed)?;
        let version = value
            .get("format_version")
            .and_then(|v| v.as_u64())
            .ok_or_else(|| ModelFileError::NotAModel { path: path.into() })?;
        if version > FORMAT_VERSION as u64 {
            return Err(ModelFileError::Newer { path: path.into(), found: version });
        }
        // Parse the text again (not the Value) so that errors carry line and column.
        let model: FactorModel = serde_json::from_str(text).map_err(malformed)?;
        model.check().map_err(|(field, message)| ModelFileError::Invalid { path: path.into(), field, message })?;
        Ok(model)
    }

    /// The invariants scoring and synthesis rely on, which a hand-edited or truncated file may
    /// break: one mean, scale and loading per variable, finite positive scales, each jaw factor's
    /// guide and its variance, each principal factor's eigenvalue. Errors name the field.
    pub fn check(&self) -> Result<(), (String, String)> {
        let p = self.variables.len();
        let fail = |field: &str, message: String| Err((field.to_string(), message));
        if p == 0 {
            return fail("variables", "the model has no variables".into());
        }
        for (field, len) in [("mean", self.mean.len()), ("scale", self.scale.len())] {
            if len != p {
                return fail(field, format!("{len} values, the model has {p} variables"));
            }
        }
        if let Some(j) = self.mean.iter().position(|m| !m.is_finite()) {
            return fail(&format!("mean[{j}]"), "not a finite number".into());
        }
        if let Some(j) = self.scale.iter().position(|s| !(s.is_finite() && *s > 0.0)) {
            return fail(&format!("scale[{j}]"), format!("{} is not a positive number", self.scale[j]));
        }
        if let Some(v) = self.variables.iter().find(|v| v.axis > 2) {
            return fail("variables", format!("{}: axis {} is not 0, 1 or 2", v.marker, v.axis));
        }
        if self.factors.is_empty() {
            return fail("factors", "the model has no factors".into());
        }
        if let Some(closure) = &self.lip_closure {
            if closure.scores.len() != self.factors.len() {
                let (n, k) = (closure.scores.len(), self.factors.len());
                return fail("lip_closure.scores", format!("{n} values, the model has {k} factors"));
            }
            if closure.scores.iter().chain([&closure.contact_mm, &closure.mean_mm]).any(|v| !v.is_finite()) {
                return fail("lip_closure", "holds a value that is not a finite number".into());
            }
        }
        for f in &self.factors {
            let field = |name: &str| format!("factor {}: {name}", f.name);
            if f.loading.len() != p {
                return fail(&field("loading"), format!("{} values, the model has {p} variables", f.loading.len()));
            }
            if f.loading.iter().any(|l| !l.is_finite()) {
                return fail(&field("loading"), "holds a value that is not a finite number".into());
            }
            match f.kind {
                super::FactorKind::Jaw => {
                    match f.guide_index {
                        Some(g) if g < p => {}
                        Some(g) => return fail(&field("guide_index"), format!("{g} is beyond the {p} variables")),
                        None => return fail(&field("guide_index"), "a jaw factor needs its guide".into()),
                    }
                    match f.guide_variance {
                        Some(v) if v.is_finite() && v > 0.0 => {}
                        Some(v) => return fail(&field("guide_variance"), format!("{v} is not a positive number")),
                        None => {
                            return fail(&field("guide_variance"), "a jaw factor needs its guide's variance".into());
                        }
                    }
                }
                super::FactorKind::Principal => match f.eigenvalue {
                    Some(l) if l.is_finite() && l > 0.0 => {}
                    Some(l) => return fail(&field("eigenvalue"), format!("{l} is not a positive number")),
                    None => return fail(&field("eigenvalue"), "a principal factor needs its eigenvalue".into()),
                },
            }
        }
        Ok(())
    }
}
