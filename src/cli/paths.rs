//! The paths a command reads and writes, typed so that every command is checked the same way
//! before any work: no output is one of the inputs or another output (however the path is
//! spelled), every output file's folder exists, and no output's extension names another format
//! than the one written there.
//!
//! An argument typed [`OutFile`] or [`OutDir`] is an output, one typed `PathBuf` (or [`Take`]) an
//! input; [`check`] finds them all through clap, so a new command is covered by its types alone.

use std::ffi::OsString;
use std::ops::Deref;
use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use clap::ArgMatches;

use facefactor::fsutil::FileIdentity;

/// A file the command writes (`-` for standard output where the command streams).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OutFile(PathBuf);

/// A folder the command writes its files into (made if missing).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OutDir(PathBuf);

macro_rules! path_newtype {
    ($t:ident) => {
        impl From<OsString> for $t {
            fn from(text: OsString) -> Self {
                $t(PathBuf::from(text))
            }
        }
        impl From<PathBuf> for $t {
            fn from(path: PathBuf) -> Self {
                $t(path)
            }
        }
        impl From<&str> for $t {
            fn from(text: &str) -> Self {
                $t(PathBuf::from(text))
            }
        }
        impl Deref for $t {
            type Target = Path;
            fn deref(&self) -> &Path {
                &self.0
            }
        }
        impl AsRef<Path> for $t {
            fn as_ref(&self) -> &Path {
                &self.0
            }
        }
    };
}
path_newtype!(OutFile);
path_newtype!(OutDir);

/// `learn-speech --take MODEL,RECORDING,LABELS`: three input files.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Take {
    pub model: PathBuf,
    pub recording: PathBuf,
    pub labels: PathBuf,
}

impl std::str::FromStr for Take {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let parts: Vec<&str> = text.split(',').map(str::trim).collect();
        match parts.as_slice() {
            [m, r, l] if !m.is_empty() && !r.is_empty() && !l.is_empty() => {
                Ok(Take { model: m.into(), recording: r.into(), labels: l.into() })
            }
            _ => Err(format!(
                "`{text}`: expected MODEL,RECORDING,LABELS (three paths, comma-separated; a path \
                 holding a comma cannot be given here: rename or link it)"
            )),
        }
    }
}

/// One path as the user gave it, with the flag that gave it.
struct Named {
    flag: String,
    /// The argument's id, for the formats table.
    id: String,
    path: PathBuf,
}

impl Named {
    fn text(&self) -> String {
        format!("{} {}", self.flag, self.path.display())
    }
}

/// Checks the paths of the subcommand `name` matched as `matches` (see the module's header).
pub fn check(command: &clap::Command, name: &str, matches: &ArgMatches) -> Result<()> {
    let Some(sub) = command.find_subcommand(name) else { return Ok(()) };
    let mut inputs = Vec::new();
    let mut files = Vec::new();
    let mut dirs = Vec::new();
    for arg in sub.get_arguments() {
        let id = arg.get_id().as_str();
        let flag = match arg.get_long() {
            Some(long) => format!("--{long}"),
            None => arg.get_value_names().and_then(|v| v.first()).map_or_else(|| id.to_uppercase(), |v| v.to_string()),
        };
        let named = |path: &Path| Named { flag: flag.clone(), id: String::new(), path: path.to_path_buf() };
        if let Ok(Some(values)) = matches.try_get_many::<PathBuf>(id) {
            inputs.extend(values.map(|p| named(p)));
        } else if let Ok(Some(values)) = matches.try_get_many::<Take>(id) {
            for take in values {
                inputs.extend([&take.model, &take.recording, &take.labels].map(|p| named(p)));
            }
        } else if let Ok(Some(values)) = matches.try_get_many::<OutFile>(id) {
            files.extend(values.map(|p| Named { id: id.to_string(), ..named(p) }));
        } else if let Ok(Some(values)) = matches.try_get_many::<OutDir>(id) {
            dirs.extend(values.map(|p| named(p)));
        }
    }
    files.extend(derived_outputs(name, &files, &dirs));

    let mut outputs = Vec::new();
    for out in &files {
        match FileIdentity::of(&out.path) {
            Ok(id) => outputs.push((out, id)),
            // A file in an output folder that the command makes: it cannot be anything yet.
            Err(_) if dirs.iter().any(|d| out.path.parent() == Some(d.path.as_path())) => {}
            Err(e) => bail!("{}: {e}", out.text()),
        }
    }
    // A folder that does not exist yet (nor its parent) is made by the command: nothing to meet.
    outputs.extend(dirs.iter().filter_map(|d| FileIdentity::of(&d.path).ok().map(|id| (d, id))));
    for (i, (out, id)) in outputs.iter().enumerate() {
        let Some(id) = id else { continue };
        for input in &inputs {
            if input.path.as_os_str() != "-" && FileIdentity::of(&input.path).ok().flatten().as_ref() == Some(id) {
                bail!(
                    "{} is the input {}: writing it would destroy the input; choose another output path",
                    out.text(),
                    input.text()
                );
            }
        }
        if let Some((other, _)) = outputs[..i].iter().find(|(_, o)| o.as_ref() == Some(id)) {
            bail!("{} and {} are one file: each output needs its own path", other.text(), out.text());
        }
    }
    for out in &files {
        check_extension(name, &out.id, &out.flag, &out.path)?;
    }
    Ok(())
}

/// Files a command writes beside those it is given.
fn derived_outputs(command: &str, files: &[Named], dirs: &[Named]) -> Vec<Named> {
    let mut derived = Vec::new();
    if command == "export" {
        for f in files.iter().filter(|f| f.path.extension().is_some_and(|e| e.eq_ignore_ascii_case("gltf"))) {
            derived.push(Named {
                flag: format!("{} (its buffer)", f.flag),
                id: String::new(),
                path: facefactor::export::bin_path(&f.path),
            });
        }
        for d in dirs.iter().filter(|d| d.flag == "--html") {
            for file in ["index.html", "face.glb", "audio.wav"] {
                derived.push(Named { flag: "--html".into(), id: String::new(), path: d.path.join(file) });
            }
        }
    }
    derived
}

/// The formats facefactor reads or writes, by extension: an output named for one of them that
/// the command does not write there would mislead every tool that opens it later.
const KNOWN: &[(&str, &str)] = &[
    ("csv", "CSV"),
    ("json", "JSON"),
    ("png", "PNG"),
    ("wav", "WAV"),
    ("mp4", "MP4"),
    ("c3d", "C3D"),
    ("trc", "TRC"),
    ("glb", "GLB"),
    ("gltf", "glTF"),
    ("textgrid", "TextGrid"),
    ("lab", "label"),
    ("obj", "OBJ"),
    ("html", "HTML"),
    ("svg", "SVG"),
];

/// What each command writes at each output file (by extension; the first names the format).
fn expected_extensions(command: &str, id: &str) -> &'static [&'static str] {
    match (command, id) {
        ("scores", "output") | ("speak", "output") | ("speak", "markers") => &["csv"],
        ("render", "output") | ("view", "screenshot") => &["png"],
        ("fit", "output") | ("learn-speech", "output") | ("synth", "truth") => &["json"],
        ("sequence", "video") => &["mp4"],
        ("speak", "audio_out") | ("sequence", "audio_out") => &["wav"],
        ("export", "output") => &["glb", "gltf"],
        ("synth", "output") => &["c3d", "trc", "csv"],
        ("view", "save") => &["json"],
        ("align", "output") | ("speak", "labels_out") | ("sequence", "labels_out") => &["textgrid", "csv", "lab"],
        _ => &[],
    }
}

fn check_extension(command: &str, id: &str, flag: &str, path: &Path) -> Result<()> {
    let expected = expected_extensions(command, id);
    let Some(ext) = path.extension().map(|e| e.to_string_lossy().to_lowercase()) else { return Ok(()) };
    if expected.is_empty() || expected.contains(&ext.as_str()) {
        return Ok(());
    }
    if let Some((_, named)) = KNOWN.iter().find(|(e, _)| *e == ext) {
        let writes = KNOWN.iter().find(|(e, _)| *e == expected[0]).map_or(expected[0], |(_, n)| n);
        bail!(
            "{flag} {}: the extension says {named}, but `{command}` writes {writes} there (name it .{})",
            path.display(),
            expected.join(" or .")
        );
    }
    Ok(())
}
