//! Frame sequences: `frame_000000.png`, … and `manifest.json` in one folder.
//!
//! Each frame appears whole or not at all (written under a temporary name, then renamed), so a
//! rerun resumes by skipping the frames that exist, and processes rendering disjoint ranges of one
//! sequence share a folder. The manifest says what the frames are; a folder holding another
//! sequence is refused rather than mixed.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use crate::anim::Manipulation;
use crate::fsutil::write_atomically;
use crate::gpu::{GpuError, View};

/// Where an input came from (a path, or `None` for a built-in) and the SHA-256 of its content.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    pub path: Option<String>,
    pub sha256: String,
}

/// A track said from labels: the speech model, the labels, the phone set read, and the voice
/// (exaggeration, rate, and the face's lag behind the audio).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpeechSource {
    pub model: Provenance,
    pub labels: Provenance,
    pub phoneset: crate::speech::PhoneSet,
    pub voice: crate::speech::Voice,
    /// Set when the labels were aligned from the audio and its words (`--text`), or said by a
    /// voice (`--voice`: the aligner is the voice, its rate and pitch).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub aligned: Option<AlignedFrom>,
}

/// Labels aligned from a recording and its words, or said by a voice: the words and the aligner
/// or voice.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AlignedFrom {
    pub words: String,
    pub aligner: String,
}

/// The mesh's shapes that drove it as a prior (`--prior`): their names, the ridge, and one
/// SHA-256 over their files' contents in order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PriorSource {
    pub shapes: Vec<String>,
    pub ridge: f64,
    pub sha256: String,
}

/// What a sequence folder holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub facefactor_version: String,
    pub fps: f64,
    pub frame_count: usize,
    /// printf-style: what ffmpeg's `-i` takes.
    pub frame_pattern: String,
    /// Width, height in pixels.
    pub size: [u32; 2],
    pub view: View,
    /// How much of the person the camera framed (the face in manifests written before there was
    /// a choice).
    #[serde(default)]
    pub shot: crate::gpu::Shot,
    /// Where the eyes look (ahead in manifests written before there was a choice).
    #[serde(default)]
    pub gaze: crate::appearance::eyes::Gaze,
    pub background: String,
    /// Samples per pixel (4: 4× MSAA).
    pub msaa: u32,
    /// What is drawn over the face (`markers`, `vectors:f4`), if anything.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub overlay: Option<String>,
    /// Edges smoothed by the FXAA pass.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub fxaa: bool,
    /// Shadows from the key light.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub shadows: bool,
    /// Postures that press the lips through each other drawn with the lips just meeting
    /// (`rig::LipContact`; drawn exactly in manifests written before there was one).
    #[serde(default)]
    pub lip_contact: bool,
    pub manipulations: Vec<Manipulation>,
    pub model: Provenance,
    pub mesh: Provenance,
    pub binding: Provenance,
    /// Set when the mesh's own shapes were a prior on its deformation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prior: Option<PriorSource>,
    pub track: Provenance,
    /// Set when the track was said from phone labels (`--labels`): what said it, and how.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speech: Option<SpeechSource>,
    /// Set when the sequence's length was taken from an audio file.
    pub audio: Option<Provenance>,
    /// Every blink drawn (natural or from a file; none where the track keys its own or blinks
    /// are off).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub blinks: Vec<crate::anim::behaviour::Blink>,
    /// Every natural gaze shift drawn (none where the track keys its gaze or it is off).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub saccades: Vec<crate::anim::behaviour::Saccade>,
    /// Whether the head moved with the track's head channels.
    #[serde(default)]
    pub head_motion: HeadMotion,
    /// Frame i is shown at i / fps.
    pub times_s: Vec<f64>,
}

/// Whether the eyes move about their aim by themselves.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum GazeMotion {
    /// Held on the aim.
    #[default]
    Off,
    /// Shifts, looks away and drift (see `anim::behaviour`).
    Natural,
}

/// Whether the head moves.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum HeadMotion {
    /// Still.
    #[default]
    Off,
    /// As the track's head channels say.
    Recorded,
    /// A slow sway with nods on the voice's peaks, drawn from the seed (see `anim::behaviour`);
    /// the track's head channels where it has them.
    Natural,
}

pub const FRAME_PATTERN: &str = "frame_%06d.png";
const MANIFEST: &str = "manifest.json";

#[derive(Debug, thiserror::Error)]
pub enum SequenceError {
    #[error("{}: {error}", path.display())]
    Io { path: PathBuf, error: std::io::Error },
    #[error("{}: not a facefactor manifest ({message})", path.display())]
    Manifest { path: PathBuf, message: String },
    #[error(
        "{} holds another sequence (it differs in {}); pass --force to replace it, or choose another folder",
        dir.display(), fields.join(", ")
    )]
    Mismatch { dir: PathBuf, fields: Vec<String> },
    #[error(
        "{} holds files that facefactor did not write ({}) and no manifest; pass --force to render into it anyway (its frame_*.png are replaced), or choose another folder",
        dir.display(), names.join(", ")
    )]
    Foreign { dir: PathBuf, names: Vec<String> },
    #[error("rendering frame {frame}: {error}")]
    Render { frame: usize, error: GpuError },
}

pub fn frame_path(dir: &Path, frame: usize) -> PathBuf {
    dir.join(format!("frame_{frame:06}.png"))
}

/// Makes `dir` ready for `manifest`: creates it and writes the manifest, or checks that the one
/// there describes the same sequence (paths may differ; contents, by hash, may not). With `force`
/// a different sequence's frames are deleted first.
pub fn prepare_dir(dir: &Path, manifest: &Manifest, force: bool) -> Result<(), SequenceError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |error| SequenceError::Io { path, error }
    };
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let path = dir.join(MANIFEST);
    if !path.exists() {
        // Without a manifest nothing here is ours (temporary files of a share starting beside
        // this one are hidden): a stray frame_000000.png would become frame 0.
        let mut names = Vec::new();
        for entry in std::fs::read_dir(dir).map_err(io(dir))? {
            let name = entry.map_err(io(dir))?.file_name().to_string_lossy().into_owned();
            if !name.starts_with('.') {
                names.push(name);
            }
        }
        // A share starting beside this one may have written the manifest since it was looked
        // for: then the folder is that share's, and its manifest is compared below.
        if !names.is_empty() && !path.exists() {
            if !force {
                names.sort();
                if names.len() > 3 {
                    let more = format!("and {} more", names.len() - 3);
                    names.truncate(3);
                    names.push(more);
                }
                return Err(SequenceError::Foreign { dir: dir.into(), names });
            }
            remove_frames(dir)?;
        }
    }
    if path.exists() {
        let text = std::fs::read_to_string(&path).map_err(io(&path))?;
        let old: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| SequenceError::Manifest { path: path.clone(), message: e.to_string() })?;
        let new = serde_json::to_value(manifest).expect("a manifest serialises");
        let fields = differing_fields(&old, &new);
        if fields.is_empty() {
            return Ok(());
        }
        if !force {
            return Err(SequenceError::Mismatch { dir: dir.into(), fields });
        }
        remove_frames(dir)?;
    }
    let text = serde_json::to_string_pretty(manifest).expect("a manifest serialises");
    write_atomically(&path, |w| w.write_all(text.as_bytes())).map_err(io(&path))
}

fn remove_frames(dir: &Path) -> Result<(), SequenceError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |error| SequenceError::Io { path, error }
    };
    for entry in std::fs::read_dir(dir).map_err(io(dir))? {
        let entry = entry.map_err(io(dir))?;
        let name = entry.file_name();
        let name = name.to_string_lossy();
        if name.starts_with("frame_") && name.ends_with(".png") {
            std::fs::remove_file(entry.path()).map_err(io(&entry.path()))?;
        }
    }
    Ok(())
}

/// Top-level fields that differ, ignoring the paths of the sources.
fn differing_fields(old: &serde_json::Value, new: &serde_json::Value) -> Vec<String> {
    let strip = |v: &serde_json::Value| {
        let mut v = v.clone();
        if let Some(map) = v.as_object_mut() {
            for source in map.values_mut() {
                if let Some(s) = source.as_object_mut().filter(|s| s.contains_key("sha256")) {
                    s.remove("path");
                }
            }
        }
        v
    };
    let (old, new) = (strip(old), strip(new));
    let (Some(old), Some(new)) = (old.as_object(), new.as_object()) else {
        return vec!["everything".into()];
    };
    let mut keys: Vec<&String> = old.keys().chain(new.keys()).collect();
    keys.sort();
    keys.dedup();
    keys.into_iter().filter(|k| old.get(*k) != new.get(*k)).cloned().collect()
}

/// The frames of `range` still to render: those without a file (all of them with `force`).
pub fn pending_frames(dir: &Path, range: std::ops::Range<usize>, force: bool) -> Vec<usize> {
    range.filter(|&i| force || !frame_path(dir, i).exists()).collect()
}

/// How the time went, for the closing line and the benchmark.
#[derive(Clone, Copy, Debug, Default)]
pub struct FrameStats {
    pub frames: usize,
    pub elapsed: Duration,
    /// Time the render thread spent submitting frames and waiting for their pixels.
    pub render: Duration,
}

/// Where frames come from: submitted one ahead, so the GPU renders frame n+1 while frame n is read.
pub trait FrameSource {
    type Pending;
    fn submit(&mut self, frame: usize) -> Result<Self::Pending, GpuError>;
    fn finish(&mut self, pending: Self::Pending) -> Result<image::RgbaImage, GpuError>;
}

/// Renders `frames` on this thread, one submitted ahead of the one being read back, while
/// `workers` threads encode and write the PNGs (fast compression) of the frames before. At most
/// `workers` images wait between the two, so memory does not grow with the sequence. `done` is
/// called after each frame is written.
pub fn write_frames<S: FrameSource>(
    dir: &Path,
    frames: &[usize],
    workers: usize,
    source: &mut S,
    done: &(dyn Fn() + Sync),
) -> Result<FrameStats, SequenceError> {
    let start = Instant::now();
    let workers = workers.max(1);
    let (tx, rx) = mpsc::sync_channel::<(usize, image::RgbaImage)>(workers);
    let rx = Mutex::new(rx);
    let failed = AtomicBool::new(false);
    let first_error: Mutex<Option<SequenceError>> = Mutex::new(None);
    let fail = |e: SequenceError| {
        failed.store(true, Ordering::SeqCst);
        first_error.lock().expect("no panics while held").get_or_insert(e);
    };
    let mut render_time = Duration::ZERO;
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| {
                loop {
                    let next = rx.lock().expect("no panics while held").recv();
                    let Ok((frame, image)) = next else { break };
                    if failed.load(Ordering::SeqCst) {
                        continue;
                    }
                    let path = frame_path(dir, frame);
                    match write_png(&path, &image) {
                        Ok(()) => done(),
                        Err(error) => fail(SequenceError::Io { path, error }),
                    }
                }
            });
        }
        let mut in_flight: Option<(usize, S::Pending)> = None;
        let mut step = |next: Option<usize>| -> Result<(), SequenceError> {
            let t = Instant::now();
            let submitted = match next {
                Some(frame) => {
                    Some((frame, source.submit(frame).map_err(|error| SequenceError::Render { frame, error })?))
                }
                None => None,
            };
            let image = match std::mem::replace(&mut in_flight, submitted) {
                Some((frame, pending)) => {
                    Some((frame, source.finish(pending).map_err(|error| SequenceError::Render { frame, error })?))
                }
                None => None,
            };
            render_time += t.elapsed();
            if let Some(done) = image {
                // A closed channel means every worker stopped on an error, which is recorded.
                let _ = tx.send(done);
            }
            Ok(())
        };
        for next in frames.iter().map(|&f| Some(f)).chain([None]) {
            if failed.load(Ordering::SeqCst) {
                break;
            }
            if let Err(e) = step(next) {
                fail(e);
            }
        }
        drop(tx);
    });
    match first_error.into_inner().expect("no panics while held") {
        Some(e) => Err(e),
        None => Ok(FrameStats { frames: frames.len(), elapsed: start.elapsed(), render: render_time }),
    }
}

fn write_png(path: &Path, image: &image::RgbaImage) -> std::io::Result<()> {
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    write_atomically(path, |w| {
        // Paeth compresses rendered frames as well as adaptive filtering at half its time.
        let encoder = PngEncoder::new_with_quality(w, CompressionType::Fast, FilterType::Paeth);
        image.write_with_encoder(encoder).map_err(std::io::Error::other)
    })
}
