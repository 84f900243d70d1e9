//! The animator's window (winit + egui): one slider per factor, a timeline with keys, the face
//! drawn by the same GPU passes as the stills (into a texture the window shows), screenshots, and
//! the track JSON that `facefactor sequence` renders. Scripts drive it for tests and demos.

mod app;
pub mod script;
pub mod state;
mod ui;

use std::path::PathBuf;

use crate::anim::TrackError;
use crate::gpu::{Background, GpuError, View};
use crate::model::FactorModel;
use crate::rig::{FaceBasis, Rig};

pub use script::{Script, Shot, Step};
pub use state::ViewerState;

#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    #[error("{}: {error}", path.display())]
    Io { path: PathBuf, error: std::io::Error },
    #[error("{}:{line}: {message}", path.display())]
    Script { path: PathBuf, line: usize, message: String },
    #[error("{script}, step {index} ({step}): {error}")]
    Step { script: String, index: usize, step: String, error: Box<ViewerError> },
    #[error("the model has no factor `{name}` (it has {available})")]
    UnknownFactor { name: String, available: String },
    #[error("{0}")]
    Overlay(String),
    #[error("{0}")]
    Channel(String),
    #[error("there are no keys to save: add a key first")]
    NoKeys,
    #[error(transparent)]
    Track(#[from] TrackError),
    #[error(transparent)]
    Gpu(#[from] GpuError),
    #[error("the window could not be opened: {0} (without a display, run under xvfb-run)")]
    Window(String),
}

/// How the viewer opens.
#[derive(Clone, Debug)]
pub struct Options {
    /// Inner size of the window, pixels.
    pub window: (u32, u32),
    /// Samples per pixel for the face; `None`: 4 on a GPU, 1 on a CPU renderer (lavapipe).
    pub msaa: Option<u32>,
    pub background: Background,
    /// The camera preset the window opens with.
    pub view: View,
    /// How much of the person the presets frame.
    pub shot: crate::gpu::Shot,
    /// Where the eyes look; at the camera, they follow the orbit.
    pub gaze: crate::appearance::eyes::Gaze,
    /// Shadows from the key light.
    pub shadows: bool,
    /// The frame grid of the timeline (that of `facefactor sequence`).
    pub fps: f64,
    /// A track to open (keyframe JSON or scores CSV).
    pub track: Option<PathBuf>,
    /// Steps to run, and the name to give in errors; without one the viewer is interactive.
    pub script: Option<(String, Script)>,
    /// Print frame-time statistics on exit.
    pub frame_times: bool,
}

/// Opens the window and runs until it is closed or the script quits.
pub fn run(model: &FactorModel, rig: Rig, basis: FaceBasis, options: Options) -> Result<(), ViewerError> {
    app::run(model, rig, basis, options)
}
