//! Stimulus sets: an experiment's items crossed with its conditions ([`Design`]), each cell a
//! stimulus in its own folder, listed in a trial list for the experiment software.
//!
//! A set folder holds `set.json` (the design's hash and the tool's version), one folder per
//! stimulus (`ID/stimulus.mp4` or `.wav` and `ID/stimulus.json`, its [`Record`]), the frames that
//! stimuli differing only in their sound share (`frames/VISUAL/`, a sequence folder with its
//! manifest), and `trials.csv` / `trials.json`. Every file is written whole or not at all and a
//! stimulus's record last, so a set stopped at any moment resumes where it was; a record whose
//! recipe (everything the stimulus is made from, by hash) still matches is skipped.

pub mod design;
pub mod sound;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use design::{AudioSettings, Design, DesignError, Item, Level, Modality, Stimulus};

use crate::fsutil::write_atomically;

pub const SET_FILE: &str = "set.json";
pub const RECORD_FILE: &str = "stimulus.json";
pub const FRAMES_DIR: &str = "frames";

/// `set.json`: which design the set was made from, by which version.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SetFile {
    pub facefactor_version: String,
    pub design: crate::output::Provenance,
    pub stimuli: usize,
}

/// A finished stimulus, as its row of the trial list.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Record {
    pub id: String,
    pub item: String,
    /// Each condition and its level, in the design's order.
    pub levels: Vec<(String, String)>,
    /// The stimulus's file, relative to the set folder.
    pub file: String,
    /// The folder of its PNG frames, relative to the set folder; empty for sound alone.
    pub frames: String,
    pub frame_count: usize,
    pub duration_s: f64,
    pub sha256: String,
    /// SHA-256 of everything it was made from (the frames' manifest, the sound's source and
    /// settings): a record whose recipe differs is made again.
    pub recipe: String,
}

#[derive(Debug, thiserror::Error)]
pub enum SetError {
    #[error("{}: {error}", path.display())]
    Io { path: PathBuf, error: std::io::Error },
    #[error(
        "{} holds files that facefactor did not write ({}) and no {SET_FILE}; choose another folder, or pass --force to make the set there",
        dir.display(), names.join(", ")
    )]
    Foreign { dir: PathBuf, names: Vec<String> },
    #[error("{}: not a stimulus set's file ({message})", path.display())]
    Corrupt { path: PathBuf, message: String },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> SetError + '_ {
    move |error| SetError::Io { path: path.into(), error }
}

/// Makes `dir` a set folder for `design`: refuses a folder of someone else's files (without
/// `force`), then writes `set.json`.
pub fn prepare(dir: &Path, design: &Design, force: bool) -> Result<(), SetError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let set_path = dir.join(SET_FILE);
    if !set_path.exists() && !force {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .map_err(io(dir))?
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| !n.starts_with('.') && n != SET_FILE)
            .collect();
        // Shares of one set start together (a job array): another may have made the folder a set
        // between the first look and the listing, which then shows its files.
        if !names.is_empty() && !set_path.exists() {
            names.sort();
            names.truncate(3);
            return Err(SetError::Foreign { dir: dir.into(), names });
        }
    }
    let set = SetFile {
        facefactor_version: env!("CARGO_PKG_VERSION").into(),
        design: crate::output::Provenance {
            path: design.path.file_name().map(|n| n.to_string_lossy().into_owned()),
            sha256: design.sha256.clone(),
        },
        stimuli: design.stimuli.len(),
    };
    let text = serde_json::to_string_pretty(&set).expect("serialises") + "\n";
    if std::fs::read_to_string(&set_path).ok().as_deref() != Some(&text) {
        write_atomically(&set_path, |w| w.write_all(text.as_bytes())).map_err(io(&set_path))?;
    }
    Ok(())
}

/// The record of stimulus `id` if it is there, was made from `recipe`, and its file is whole.
pub fn finished(dir: &Path, id: &str, recipe: &str) -> Option<Record> {
    let text = std::fs::read_to_string(dir.join(id).join(RECORD_FILE)).ok()?;
    let record: Record = serde_json::from_str(&text).ok()?;
    if record.recipe != recipe {
        return None;
    }
    let bytes = std::fs::read(dir.join(&record.file)).ok()?;
    (crate::output::sha256_hex(&bytes) == record.sha256).then_some(record)
}

/// Writes a stimulus's record (after its file).
pub fn write_record(dir: &Path, record: &Record) -> Result<(), SetError> {
    let path = dir.join(&record.id).join(RECORD_FILE);
    let text = serde_json::to_string_pretty(record).expect("serialises") + "\n";
    write_atomically(&path, |w| w.write_all(text.as_bytes())).map_err(io(&path))
}

/// Which stimuli share `shard` (0-based) of `shards` takes: whole groups of stimuli that share
/// their frames, dealt round-robin in the design's order.
pub fn shard_of(design: &Design, shard: usize, shards: usize) -> Vec<usize> {
    let mut groups: Vec<&str> = Vec::new();
    let mut taken = Vec::new();
    for (i, s) in design.stimuli.iter().enumerate() {
        let group = match groups.iter().position(|g| *g == s.visual) {
            Some(g) => g,
            None => {
                groups.push(&s.visual);
                groups.len() - 1
            }
        };
        if group % shards == shard {
            taken.push(i);
        }
    }
    taken
}

/// A CSV field, quoted where it must be (RFC 4180).
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) { format!("\"{}\"", text.replace('"', "\"\"")) } else { text.to_string() }
}

/// `trials.csv` and `trials.json`: one row per stimulus in the design's order, with its item,
/// every level, its file and frames, its length and its SHA-256.
pub fn write_trials(dir: &Path, design: &Design, records: &[Record]) -> Result<(), SetError> {
    let mut header = vec!["id".to_string(), "item".into()];
    header.extend(design.conditions.iter().cloned());
    header.extend(["file", "frames", "frame_count", "duration_s", "sha256"].map(String::from));
    let mut csv = header.iter().map(|h| csv_field(h)).collect::<Vec<_>>().join(",") + "\n";
    let mut rows = Vec::new();
    for r in records {
        let mut fields = vec![r.id.clone(), r.item.clone()];
        fields.extend(r.levels.iter().map(|(_, l)| l.clone()));
        fields.extend([
            r.file.clone(),
            r.frames.clone(),
            r.frame_count.to_string(),
            format!("{:.6}", r.duration_s),
            r.sha256.clone(),
        ]);
        csv.push_str(&(fields.iter().map(|f| csv_field(f)).collect::<Vec<_>>().join(",") + "\n"));
        let mut row = serde_json::Map::new();
        for (name, value) in header.iter().zip(&fields) {
            let value = match name.as_str() {
                "frame_count" => serde_json::json!(r.frame_count),
                "duration_s" => serde_json::json!(r.duration_s),
                _ => serde_json::json!(value),
            };
            row.insert(name.clone(), value);
        }
        rows.push(serde_json::Value::Object(row));
    }
    let csv_path = dir.join("trials.csv");
    write_atomically(&csv_path, |w| w.write_all(csv.as_bytes())).map_err(io(&csv_path))?;
    let json = serde_json::to_string_pretty(&rows).expect("serialises") + "\n";
    let json_path = dir.join("trials.json");
    write_atomically(&json_path, |w| w.write_all(json.as_bytes())).map_err(io(&json_path))
}

/// Removes what an earlier design of this set made and this one does not: stimulus folders
/// (holding a record) and frame folders (holding a manifest) under other names, where they hold
/// only what the set writes there; any other file keeps its folder, with a warning.
pub fn remove_stale(dir: &Path, design: &Design) -> Result<Vec<String>, SetError> {
    let ids: Vec<&str> = design.stimuli.iter().map(|s| s.id.as_str()).collect();
    let visuals: Vec<&str> = design.stimuli.iter().map(|s| s.visual.as_str()).collect();
    let ours_in_stimulus = |name: &str| [RECORD_FILE, "stimulus.mp4", "stimulus.wav"].contains(&name);
    let ours_in_frames = |name: &str| name == "manifest.json" || (name.starts_with("frame_") && name.ends_with(".png"));
    let mut removed = Vec::new();
    let mut sweep = |folder: &Path, marker: &str, keep: &[&str], ours: &dyn Fn(&str) -> bool| -> Result<(), SetError> {
        let Ok(entries) = std::fs::read_dir(folder) else { return Ok(()) };
        for entry in entries.filter_map(|e| e.ok()) {
            let name = entry.file_name().to_string_lossy().into_owned();
            let path = entry.path();
            if !path.is_dir() || !path.join(marker).is_file() || keep.contains(&name.as_str()) {
                continue;
            }
            let names: Vec<String> = std::fs::read_dir(&path)
                .map_err(io(&path))?
                .filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect();
            if names.iter().all(|n| ours(n)) {
                std::fs::remove_dir_all(&path).map_err(io(&path))?;
                removed.push(path.strip_prefix(dir).unwrap_or(&path).display().to_string());
            } else {
                eprintln!("warning: {} is no longer in the design but holds other files: kept", path.display());
            }
        }
        Ok(())
    };
    sweep(dir, RECORD_FILE, &ids, &ours_in_stimulus)?;
    sweep(&dir.join(FRAMES_DIR), "manifest.json", &visuals, &ours_in_frames)?;
    removed.sort();
    Ok(removed)
}
