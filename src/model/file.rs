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
        let text = std::fs::read_to_string(path).map_err(|error| ModelFileError::Io { path: path.into(), error })?;
        FactorModel::from_json(path, &text)
    }

    pub fn from_json(path: &Path, text: &str) -> Result<FactorModel, ModelFileError> {
        let malformed = |error| ModelFileError::Malformed { path: path.into(), error };
        let value: serde_json::Value = serde_json::from_str(text).map_err(malformed)?;
        let version = value
            .get("format_version")
            .and_then(|v| v.as_u64())
            .ok_or_else(|| ModelFileError::NotAModel { path: path.into() })?;
        if version > FORMAT_VERSION as u64 {
            return Err(ModelFileError::Newer { path: path.into(), found: version });
        }
        // Parse the text again (not the Value) so that errors carry line and column.
        serde_json::from_str(text).map_err(malformed)
    }
}
