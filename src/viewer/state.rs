//! What the viewer edits, apart from any window: the factor values, the timeline with its keys,
//! the camera and the overlay. The window draws it and feeds it input; a script drives it the same
//! way, so what a test scripts is what an animator does.

use std::path::{Path, PathBuf};

use crate::anim::behaviour::{self, Blink, Saccade};
use crate::anim::{Channels, FactorTrack, Interpolation, Keyframe, Track, TrackFile, channels};
use crate::fsutil::write_atomically;
use crate::gpu::{Camera, View};
use crate::model::{FactorKind, FactorModel};
use crate::scene::OverlayKind;

use super::ViewerError;

/// A slider's range when the viewer opens: ±4σ.
pub const DEFAULT_RANGE: f32 = 4.0;
/// The timeline's length without a track, seconds.
const DEFAULT_LENGTH_S: f64 = 5.0;
/// How long the natural blinks and gaze drawn while playing last before they repeat (s).
const BEHAVIOUR_S: f64 = 600.0;

/// One factor as the panel shows it.
#[derive(Clone, Debug)]
pub struct FactorInfo {
    pub name: String,
    /// "jaw vertical (E7.z)", "lips PC 1".
    pub label: String,
    pub jaw: bool,
    pub explained_pct: f64,
}

/// Time, playback and the frame grid that `facefactor sequence` renders at.
#[derive(Clone, Debug)]
pub struct Timeline {
    pub time_s: f64,
    pub length_s: f64,
    pub playing: bool,
    pub looping: bool,
    /// Playback rate: 1 is real time.
    pub speed: f64,
    pub fps: f64,
}

impl Timeline {
    pub fn frame(&self) -> u64 {
        (self.time_s * self.fps).round() as u64
    }

    pub fn frame_count(&self) -> u64 {
        (self.length_s * self.fps).round() as u64 + 1
    }

    /// The nearest frame's time.
    pub fn snap(&self, t: f64) -> f64 {
        (t * self.fps).round() / self.fps
    }
}

pub struct ViewerState {
    pub factors: Vec<FactorInfo>,
    /// Current value of each factor, σ.
    pub values: Vec<f32>,
    /// Each slider's half-range, σ.
    pub ranges: Vec<f32>,
    pub timeline: Timeline,
    /// Interpolation given to keys added here.
    pub interpolation: Interpolation,
    pub camera: Camera,
    /// The preset the camera follows until the user orbits, zooms or pans.
    pub preset: Option<View>,
    pub overlay: Option<OverlayKind>,
    /// The track file's path for save and load.
    pub track_path: PathBuf,
    /// The last thing done or gone wrong, for the status line.
    pub status: String,
    /// The values as drawn where they differ from `values`: the lips held at their contact
    /// (`FaceBasis::held`), so the sliders can say so.
    pub drawn: Option<Vec<f32>>,
    /// The channels beside the factors (blink, gaze, head pose), in `channels::CHANNELS`' order,
    /// and each one's value.
    pub channel_names: Vec<&'static str>,
    pub channel_values: Vec<f32>,
    /// Natural blinks and gaze drawn while the track plays, unless it keys its own.
    pub natural: bool,
    blinks: Vec<Blink>,
    saccades: Vec<Saccade>,
    keys: TrackFile,
    /// The keys evaluated per factor; `None` without keys.
    track: Option<FactorTrack>,
}

impl ViewerState {
    pub fn new(model: &FactorModel, fps: f64, camera: Camera) -> ViewerState {
        let factors: Vec<FactorInfo> = model
            .factors
            .iter()
            .map(|f| FactorInfo {
                name: f.name.clone(),
                label: f.label.clone(),
                jaw: f.kind == FactorKind::Jaw,
                explained_pct: f.explained_pct,
            })
            .collect();
        let n = factors.len();
        ViewerState {
            factors,
            values: vec![0.0; n],
            ranges: vec![DEFAULT_RANGE; n],
            timeline: Timeline {
                time_s: 0.0,
                length_s: DEFAULT_LENGTH_S,
                playing: false,
                looping: true,
                speed: 1.0,
                fps,
            },
            interpolation: Interpolation::default(),
            camera,
            preset: Some(View::ThreeQuarter),
            overlay: None,
            track_path: PathBuf::from("track.json"),
            status: String::new(),
            drawn: None,
            channel_names: channels::CHANNELS.iter().map(|c| c.0).collect(),
            channel_values: vec![0.0; channels::CHANNELS.len()],
            natural: true,
            blinks: behaviour::natural_blinks(BEHAVIOUR_S, 1, &[]),
            saccades: behaviour::natural_gaze(BEHAVIOUR_S, 1),
            keys: TrackFile::default(),
            track: None,
        }
    }

    /// Sets a factor's or a channel's value by name (a channel checked against its range).
    pub fn set_value(&mut self, name: &str, value: f64) -> Result<(), ViewerError> {
        if let Some(c) = self.channel_names.iter().position(|n| *n == name) {
            channels::check(name, value).map_err(ViewerError::Channel)?;
            self.channel_values[c] = value as f32;
            return Ok(());
        }
        let k = self.factor_index(name)?;
        self.values[k] = value as f32;
        Ok(())
    }

    /// Whether channel `c` takes part: set away from rest, or keyed. A gaze channel at 0 that
    /// nobody set leaves the eyes to `--gaze`.
    fn channel_active(&self, c: usize) -> bool {
        let name = self.channel_names[c];
        self.channel_values[c] != 0.0 || self.track.as_ref().is_some_and(|t| t.has_channel(name))
    }

    /// The channels as drawn now: the sliders' (and the keys'), with natural blinks and gaze
    /// while playing where the keys do not say.
    pub fn channels_now(&self) -> Channels {
        let active = (0..self.channel_names.len()).filter(|&c| self.channel_active(c));
        let mut now = Channels::from_named(active.map(|c| (self.channel_names[c], self.channel_values[c] as f64)));
        if self.natural && self.timeline.playing {
            let t = self.timeline.time_s % BEHAVIOUR_S;
            let keyed = |names: &[&str]| names.iter().any(|n| self.track.as_ref().is_some_and(|k| k.has_channel(n)));
            if !keyed(&["blink", "blink_l", "blink_r"]) {
                let b = behaviour::blink_at(&self.blinks, t);
                now.blink = now.blink.map(|v| v.max(b));
            }
            if now.gaze.is_none() {
                now.gaze_offset = behaviour::gaze_offset(&self.saccades, 1, t);
            }
        }
        now
    }

    pub fn names(&self) -> Vec<String> {
        self.factors.iter().map(|f| f.name.clone()).collect()
    }

    pub fn factor_index(&self, name: &str) -> Result<usize, ViewerError> {
        self.factors
            .iter()
            .position(|f| f.name == name)
            .ok_or_else(|| ViewerError::UnknownFactor { name: name.into(), available: self.names().join(", ") })
    }

    pub fn keys(&self) -> &[Keyframe] {
        &self.keys.keys
    }

    /// Moves the playhead (clamped to the timeline); with keys the factors follow the track.
    pub fn set_time(&mut self, t: f64) {
        self.timeline.time_s = t.clamp(0.0, self.timeline.length_s);
        if let Some(track) = &self.track {
            self.values = track.values_at(self.timeline.time_s).into_iter().map(|v| v as f32).collect();
            for curve in track.channel_curves() {
                if let Some(c) = self.channel_names.iter().position(|n| *n == curve.factor) {
                    self.channel_values[c] = curve.value_at(self.timeline.time_s) as f32;
                }
            }
        }
    }

    /// Advances playback by `dt` seconds of wall time; at the end it wraps or stops.
    pub fn advance(&mut self, dt: f64) {
        if !self.timeline.playing {
            return;
        }
        let length = self.timeline.length_s;
        let mut t = self.timeline.time_s + dt * self.timeline.speed;
        if t > length {
            if self.timeline.looping && length > 0.0 {
                t %= length;
            } else {
                t = length;
                self.timeline.playing = false;
            }
        }
        self.set_time(t);
    }

    /// Starts playback; from the end, it starts again from the beginning.
    pub fn play(&mut self) {
        if self.timeline.time_s >= self.timeline.length_s {
            self.set_time(0.0);
        }
        self.timeline.playing = true;
    }

    pub fn reset_all(&mut self) {
        self.values.iter_mut().for_each(|v| *v = 0.0);
        self.channel_values.iter_mut().for_each(|v| *v = 0.0);
    }

    /// The key at the playhead: within half a frame of it.
    pub fn key_here(&self) -> Option<usize> {
        let half = 0.5 / self.timeline.fps;
        self.keys.keys.iter().position(|k| (k.time - self.timeline.time_s).abs() < half)
    }

    /// Keys every factor's current value at the playhead, replacing the key there if any.
    pub fn add_or_update_key(&mut self) {
        let mut values: std::collections::BTreeMap<String, f64> =
            self.factors.iter().zip(&self.values).map(|(f, &v)| (f.name.clone(), v as f64)).collect();
        for c in (0..self.channel_names.len()).filter(|&c| self.channel_active(c)) {
            values.insert(self.channel_names[c].to_string(), self.channel_values[c] as f64);
        }
        let added = match self.key_here() {
            Some(i) => {
                let key = &mut self.keys.keys[i];
                key.values = values;
                key.interpolation = self.interpolation;
                false
            }
            None => {
                let time = self.timeline.time_s;
                let key = Keyframe { time, values, interpolation: self.interpolation };
                let at = self.keys.keys.partition_point(|k| k.time < time);
                self.keys.keys.insert(at, key);
                true
            }
        };
        self.rebuild_track();
        let what = if added { "added" } else { "updated" };
        self.status = format!("key {what} at {:.3} s ({} keys)", self.timeline.time_s, self.keys.keys.len());
    }

    pub fn delete_key(&mut self) {
        match self.key_here() {
            Some(i) => {
                self.keys.keys.remove(i);
                self.rebuild_track();
                self.status = format!("key deleted ({} left)", self.keys.keys.len());
            }
            None => self.status = "no key at the playhead".into(),
        }
    }

    /// Jumps to the previous (`forward` false) or next key.
    pub fn jump_to_key(&mut self, forward: bool) {
        let now = self.timeline.time_s;
        let half = 0.5 / self.timeline.fps;
        let target = if forward {
            self.keys.keys.iter().map(|k| k.time).find(|&t| t > now + half)
        } else {
            self.keys.keys.iter().rev().map(|k| k.time).find(|&t| t < now - half)
        };
        if let Some(t) = target {
            self.set_time(t);
        }
    }

    fn rebuild_track(&mut self) {
        self.track = if self.keys.keys.is_empty() {
            None
        } else {
            let track = Track::from_keyframes(Path::new("<viewer keys>"), &self.keys)
                .and_then(|t| t.for_factors(&self.names()));
            // Keys made here carry the model's factors at distinct times, and loaded keys were
            // checked on load, so this holds.
            Some(track.expect("the viewer's keys form a valid track"))
        };
        if let Some(end) = self.keys.keys.last().map(|k| k.time) {
            self.timeline.length_s = self.timeline.length_s.max(end);
        }
    }

    /// Every factor's value at `t` as the keys interpolate it (for drawing the curves); `None`
    /// without keys.
    pub fn track_values_at(&self, t: f64) -> Option<Vec<f64>> {
        self.track.as_ref().map(|track| track.values_at(t))
    }

    /// Reads a track (keyframe JSON or a scores CSV) as the keys to edit; the timeline spans it.
    pub fn load_track(&mut self, path: &Path) -> Result<(), ViewerError> {
        let track = Track::read(path)?;
        track.for_factors(&self.names())?;
        self.keys = track.to_keyframes();
        self.timeline.length_s = track.end_s().max(1.0 / self.timeline.fps);
        self.rebuild_track();
        self.track_path = path.to_path_buf();
        self.set_time(self.timeline.time_s);
        self.status = format!("{} keys read from {}", self.keys.keys.len(), path.display());
        Ok(())
    }

    /// Writes the keys as the track JSON that `facefactor sequence --track` reads.
    pub fn save_track(&mut self, path: &Path) -> Result<(), ViewerError> {
        if self.keys.keys.is_empty() {
            return Err(ViewerError::NoKeys);
        }
        let json = serde_json::to_string_pretty(&self.keys).expect("keys serialise");
        write_atomically(path, |w| std::io::Write::write_all(w, format!("{json}\n").as_bytes()))
            .map_err(|error| ViewerError::Io { path: path.into(), error })?;
        self.track_path = path.to_path_buf();
        self.status = format!("{} keys saved to {}", self.keys.keys.len(), path.display());
        Ok(())
    }
}
