//! A folder that facefactor writes named files into (the export's web page), beside a record of
//! what it wrote there, so that a rerun replaces its own files and never a user's.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::fsutil::write_atomically;

/// The record's name in the folder.
pub const RECORD: &str = "facefactor-files.json";

#[derive(Debug, thiserror::Error)]
pub enum OwnedError {
    #[error("{}: {error}", path.display())]
    Io { path: PathBuf, error: std::io::Error },
    #[error(
        "{} holds {} that facefactor did not write (or that changed since); pass --force to replace it, or choose another folder",
        dir.display(), names.join(", ")
    )]
    Foreign { dir: PathBuf, names: Vec<String> },
}

/// The files written so far, by name, with the SHA-256 of each.
#[derive(Debug)]
pub struct OwnedFolder {
    dir: PathBuf,
    written: BTreeMap<String, String>,
}

impl OwnedFolder {
    /// Makes `dir` if needed and checks that each of `names` is absent or as facefactor last wrote
    /// it there; with `force` any file of those names may be replaced.
    pub fn open(dir: &Path, names: &[&str], force: bool) -> Result<OwnedFolder, OwnedError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |error| OwnedError::Io { path, error }
        };
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let record_path = dir.join(RECORD);
        let written: BTreeMap<String, String> = match std::fs::read_to_string(&record_path) {
            Ok(text) => match serde_json::from_str(&text) {
                Ok(record) => record,
                Err(_) if force => BTreeMap::new(),
                Err(_) => return Err(OwnedError::Foreign { dir: dir.into(), names: vec![RECORD.into()] }),
            },
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => BTreeMap::new(),
            Err(e) => return Err(io(&record_path)(e)),
        };
        let mut foreign = Vec::new();
        for name in names {
            let path = dir.join(name);
            match std::fs::read(&path) {
                Ok(bytes) if written.get(*name) == Some(&super::sha256_hex(&bytes)) => {}
                Ok(_) => foreign.push(name.to_string()),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(io(&path)(e)),
            }
        }
        if !foreign.is_empty() && !force {
            return Err(OwnedError::Foreign { dir: dir.into(), names: foreign });
        }
        Ok(OwnedFolder { dir: dir.into(), written })
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// Notes `name` as written (by the caller, at [`Self::path`]) and saves the record.
    pub fn wrote(&mut self, name: &str) -> Result<(), OwnedError> {
        let path = self.path(name);
        let bytes = std::fs::read(&path).map_err(|error| OwnedError::Io { path: path.clone(), error })?;
        self.written.insert(name.into(), super::sha256_hex(&bytes));
        let record = self.dir.join(RECORD);
        let text = serde_json::to_string_pretty(&self.written).expect("a map of strings serialises");
        write_atomically(&record, |w| w.write_all(text.as_bytes()))
            .map_err(|error| OwnedError::Io { path: record, error })
    }
}
