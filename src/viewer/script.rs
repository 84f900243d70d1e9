//! Scripts: what an animator does, written down, for tests, demos and benchmarks.
//!
//! ```json
//! {"steps": [
//!   {"set": {"f1": 2.0}}, "add_key",
//!   {"time": 1.0}, {"set": {"f1": -1.0, "f4": 1.5}}, "add_key",
//!   {"save_track": "track.json"},
//!   {"screenshot": "window.png"},
//!   {"screenshot": {"path": "face.png", "size": [640, 480]}},
//!   "quit"
//! ]}
//! ```
//! Steps run in order at the start of a frame; `frames`, `screenshot` and `quit` end the frame's
//! steps, so a screenshot shows every step before it. Paths are relative to the working directory.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::anim::Interpolation;
use crate::gpu::View;
use crate::scene::OverlayKind;

use super::ViewerError;
use super::state::ViewerState;

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Script {
    pub steps: Vec<Step>,
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Step {
    /// Slider values, σ, by factor name.
    Set(BTreeMap<String, f64>),
    /// Every factor back to 0.
    ResetAll,
    /// Move the playhead to this time, seconds (the timeline lengthens to reach it).
    Time(f64),
    Play,
    Pause,
    Loop(bool),
    Speed(f64),
    /// The interpolation of keys added from here on.
    Interpolation(Interpolation),
    AddKey,
    DeleteKey,
    PrevKey,
    NextKey,
    /// A preset camera.
    View(View),
    /// `none`, `markers` or `vectors:NAME`.
    Overlay(String),
    LoadTrack(PathBuf),
    SaveTrack(PathBuf),
    Screenshot(Shot),
    /// Let this many frames pass (playback runs meanwhile).
    Frames(u32),
    Quit,
}

/// A screenshot: the window as shown (face and panels), or the face alone at a chosen size.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum Shot {
    Window(PathBuf),
    Sized { path: PathBuf, size: [u32; 2] },
}

impl Shot {
    pub fn path(&self) -> &Path {
        match self {
            Shot::Window(p) | Shot::Sized { path: p, .. } => p,
        }
    }
}

impl Script {
    pub fn read(path: &Path) -> Result<Script, ViewerError> {
        let text = crate::text::read(path).map_err(|error| ViewerError::Io { path: path.into(), error })?;
        crate::text::json_keys_unique(&text)
            .and_then(|()| serde_json::from_str(&text))
            .map_err(|e| ViewerError::Script { path: path.into(), line: e.line(), message: e.to_string() })
    }

    /// What `--screenshot PATH` alone does: show the first frames, capture the window, quit.
    pub fn screenshot_only(path: PathBuf) -> Script {
        Script { steps: vec![Step::Frames(3), Step::Screenshot(Shot::Window(path)), Step::Quit] }
    }
}

impl Step {
    /// Carries out a step that only changes the edited state (every step but `screenshot`,
    /// `frames` and `quit`, which the window handles).
    pub fn apply(&self, state: &mut ViewerState) -> Result<(), ViewerError> {
        match self {
            Step::Set(values) => {
                for (name, &v) in values {
                    state.set_value(name, v)?;
                }
            }
            Step::ResetAll => state.reset_all(),
            Step::Time(t) => {
                // A script keys where it says: the timeline grows to reach it.
                state.timeline.length_s = state.timeline.length_s.max(*t);
                state.set_time(*t);
            }
            Step::Play => state.play(),
            Step::Pause => state.timeline.playing = false,
            Step::Loop(on) => state.timeline.looping = *on,
            Step::Speed(s) => state.timeline.speed = *s,
            Step::Interpolation(i) => state.interpolation = *i,
            Step::AddKey => state.add_or_update_key(),
            Step::DeleteKey => state.delete_key(),
            Step::PrevKey => state.jump_to_key(false),
            Step::NextKey => state.jump_to_key(true),
            Step::View(v) => state.preset = Some(*v),
            Step::Overlay(text) if text == "none" => state.overlay = None,
            Step::Overlay(text) => {
                state.overlay = Some(OverlayKind::parse(text, &state.names()).map_err(ViewerError::Overlay)?);
            }
            Step::LoadTrack(path) => state.load_track(path)?,
            Step::SaveTrack(path) => state.save_track(path)?,
            Step::Screenshot(_) | Step::Frames(_) | Step::Quit => {}
        }
        Ok(())
    }
}
