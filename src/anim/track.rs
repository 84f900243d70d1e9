//! Tracks: factor values (σ units) over time, from keyframes (JSON) or from a scores CSV.
//!
//! Every factor is a curve of keys; a key's interpolation governs the segment that starts at it.
//! `smooth` is a monotone cubic (Fritsch–Butland slopes, as in PCHIP): it passes through the keys
//! and never overshoots between them. A CSV becomes keys with linear interpolation, so sampling it
//! at the output frame rate is linear resampling. Before the first key and after the last the
//! value is held.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::channels::{self, Channels};

/// The largest factor value a track, `--set` or a manipulation may hold: a thousand standard
/// deviations of the speaker's own motion is far past any face; beyond it meshes tear into
/// streaks and glTF's single-precision weights overflow.
pub const MAX_SIGMA: f64 = 1000.0;

/// How a segment goes from its key to the next.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Interpolation {
    /// Hold the key's value until the next key.
    Step,
    /// A straight line to the next key.
    Linear,
    /// Monotone cubic: smooth, no overshoot.
    #[default]
    Smooth,
}

/// One keyframe as the track file holds it: a time and the values of some factors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Keyframe {
    /// Seconds from the start.
    pub time: f64,
    /// Factor name → value in σ units. A factor a key leaves out has no key there.
    pub values: BTreeMap<String, f64>,
    /// How the values go from this key to the next.
    #[serde(default)]
    pub interpolation: Interpolation,
}

/// The track file (JSON): what `facefactor sequence` reads and the viewer saves.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackFile {
    /// The keys, in any order.
    pub keys: Vec<Keyframe>,
}

/// A track that cannot be read or does not fit the model, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum TrackError {
    /// The file cannot be read.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why it cannot be read.
        error: std::io::Error,
    },
    /// A line (CSV) or a place (JSON) that does not parse.
    #[error("{}:{line}: {message}", path.display())]
    Line {
        /// The file.
        path: PathBuf,
        /// The line, 1-based.
        line: usize,
        /// What is wrong there.
        message: String,
    },
    /// The track as a whole (no keys, two keys at one time, a value out of range).
    #[error("{}: {message}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// A factor the model does not have.
    #[error("{}: the model has no factor `{name}` (it has {available})", path.display())]
    UnknownFactor {
        /// The file.
        path: PathBuf,
        /// The factor's name in the track.
        name: String,
        /// The model's factors, comma-separated.
        available: String,
    },
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Key {
    time_s: f64,
    value: f64,
    interpolation: Interpolation,
}

/// One factor's keys, sorted by time, with the monotone cubic's slope at each key.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    /// The factor (or channel) it drives.
    pub factor: String,
    keys: Vec<Key>,
    slopes: Vec<f64>,
}

impl Curve {
    fn new(factor: String, keys: Vec<Key>) -> Curve {
        let slopes = monotone_slopes(&keys);
        Curve { factor, keys, slopes }
    }

    /// The keys' times, in order.
    pub fn key_times(&self) -> impl Iterator<Item = f64> + '_ {
        self.keys.iter().map(|k| k.time_s)
    }

    /// How each segment between two keys is interpolated (every key's but the last's).
    pub fn segment_interpolations(&self) -> impl Iterator<Item = Interpolation> + '_ {
        self.keys.iter().rev().skip(1).map(|k| k.interpolation)
    }

    /// The curve's slope (σ per second) just before and just after `t`: they differ at keys where
    /// a segment ends in a corner. Held values have slope 0.
    pub fn slopes_at(&self, t: f64) -> (f64, f64) {
        let keys = &self.keys;
        let last = keys.len() - 1;
        let slope = |i: usize, t: f64| {
            let (a, b) = (keys[i], keys[i + 1]);
            let h = b.time_s - a.time_s;
            let s = (t - a.time_s) / h;
            match a.interpolation {
                Interpolation::Step => 0.0,
                Interpolation::Linear => (b.value - a.value) / h,
                Interpolation::Smooth => {
                    let d00 = 6.0 * s * s - 6.0 * s;
                    let d10 = 3.0 * s * s - 4.0 * s + 1.0;
                    let d11 = 3.0 * s * s - 2.0 * s;
                    (d00 * (a.value - b.value)) / h + d10 * self.slopes[i] + d11 * self.slopes[i + 1]
                }
            }
        };
        // Segment i holds (t_i, t_i+1] from the left and [t_i, t_i+1) from the right.
        let before = if t <= keys[0].time_s || t > keys[last].time_s {
            0.0
        } else {
            slope(keys.partition_point(|k| k.time_s < t) - 1, t)
        };
        let after = if t < keys[0].time_s || t >= keys[last].time_s {
            0.0
        } else {
            slope(keys.partition_point(|k| k.time_s <= t) - 1, t)
        };
        (before, after)
    }

    /// The value at `t` (held before the first key and after the last).
    pub fn value_at(&self, t: f64) -> f64 {
        let keys = &self.keys;
        let last = keys.len() - 1;
        if t <= keys[0].time_s {
            return keys[0].value;
        }
        if t >= keys[last].time_s {
            return keys[last].value;
        }
        // The segment [i, i+1] holding t.
        let i = keys.partition_point(|k| k.time_s <= t) - 1;
        let (a, b) = (keys[i], keys[i + 1]);
        let h = b.time_s - a.time_s;
        let s = (t - a.time_s) / h;
        match a.interpolation {
            Interpolation::Step => a.value,
            Interpolation::Linear => a.value + s * (b.value - a.value),
            Interpolation::Smooth => {
                let (s2, s3) = (s * s, s * s * s);
                let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
                let h10 = s3 - 2.0 * s2 + s;
                let h01 = -2.0 * s3 + 3.0 * s2;
                let h11 = s3 - s2;
                h00 * a.value + h10 * h * self.slopes[i] + h01 * b.value + h11 * h * self.slopes[i + 1]
            }
        }
    }
}

/// Fritsch–Butland slopes: zero at local extrema, a weighted harmonic mean of the neighbouring
/// secants elsewhere (|m| ≤ 3·min secant, which keeps each cubic segment monotone); one-sided
/// secants at the ends.
fn monotone_slopes(keys: &[Key]) -> Vec<f64> {
    let n = keys.len();
    if n < 2 {
        return vec![0.0; n];
    }
    let h: Vec<f64> = keys.windows(2).map(|w| w[1].time_s - w[0].time_s).collect();
    let delta: Vec<f64> = keys.windows(2).zip(&h).map(|(w, h)| (w[1].value - w[0].value) / h).collect();
    let mut m = vec![0.0; n];
    m[0] = delta[0];
    m[n - 1] = delta[n - 2];
    for i in 1..n - 1 {
        let (d0, d1) = (delta[i - 1], delta[i]);
        if d0 * d1 > 0.0 {
            let (w1, w2) = (2.0 * h[i] + h[i - 1], h[i] + 2.0 * h[i - 1]);
            m[i] = (w1 + w2) / (w1 / d0 + w2 / d1);
        }
    }
    m
}

/// Factor values over time, by factor name.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    /// Where it was read from (for messages).
    pub path: PathBuf,
    /// One curve per factor or channel keyed, by name.
    pub curves: Vec<Curve>,
}

impl Track {
    /// Reads a track: `.json` keyframes, anything else a CSV of `time,f1,...` (a `frame` column,
    /// as `facefactor scores` writes, is ignored).
    pub fn read(path: &Path) -> Result<Track, TrackError> {
        let text = crate::text::read(path).map_err(|error| TrackError::Io { path: path.into(), error })?;
        let is_json = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"));
        if is_json { Track::from_json(path, &text) } else { Track::from_csv(path, &text) }
    }

    /// A track from a keyframe file's text (`path` for messages).
    pub fn from_json(path: &Path, text: &str) -> Result<Track, TrackError> {
        let file: TrackFile = crate::text::json_keys_unique(text)
            .and_then(|()| serde_json::from_str(text))
            .map_err(|e| TrackError::Line { path: path.into(), line: e.line(), message: e.to_string() })?;
        Track::from_keyframes(path, &file)
    }

    /// A track from keyframes, checked: times ≥ 0, values within ±[`MAX_SIGMA`], one key per
    /// factor and time.
    pub fn from_keyframes(path: &Path, file: &TrackFile) -> Result<Track, TrackError> {
        let fail = |message: String| TrackError::File { path: path.into(), message };
        let mut by_factor: BTreeMap<&str, Vec<Key>> = BTreeMap::new();
        for (i, k) in file.keys.iter().enumerate() {
            if !k.time.is_finite() || k.time < 0.0 {
                return Err(fail(format!("key {i}: time {} is not a time ≥ 0 in seconds", k.time)));
            }
            for (name, &value) in &k.values {
                if !(value.is_finite() && value.abs() <= MAX_SIGMA) {
                    return Err(fail(format!(
                        "key {i} (t = {} s): {name} = {} is not a factor value (a number of σ, at most {MAX_SIGMA} either way)",
                        k.time,
                        crate::numbers::readable(value)
                    )));
                }
                by_factor.entry(name).or_default().push(Key { time_s: k.time, value, interpolation: k.interpolation });
            }
        }
        let mut curves = Vec::new();
        for (name, mut keys) in by_factor {
            keys.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
            if let Some(w) = keys.windows(2).find(|w| w[0].time_s == w[1].time_s) {
                return Err(fail(format!("{name} has two keys at t = {} s", w[0].time_s)));
            }
            curves.push(Curve::new(name.to_string(), keys));
        }
        if curves.is_empty() {
            return Err(fail("the track has no keys".into()));
        }
        Ok(Track { path: path.into(), curves })
    }

    /// A track from a CSV's text: a `time` column and one per factor or channel.
    pub fn from_csv(path: &Path, text: &str) -> Result<Track, TrackError> {
        let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
        let (_, header) =
            lines.next().ok_or_else(|| TrackError::File { path: path.into(), message: "empty".into() })?;
        let names: Vec<&str> = header.split(',').map(|s| s.trim().trim_matches('"')).collect();
        let line_error = |line: usize, message: String| TrackError::Line { path: path.into(), line, message };
        let time_col = names.iter().position(|n| *n == "time" || *n == "time_s").ok_or_else(|| {
            line_error(1, format!("no `time` column (the header is `{}`; expected time,f1,...)", header.trim()))
        })?;
        let factor_cols: Vec<usize> = (0..names.len()).filter(|&c| c != time_col && names[c] != "frame").collect();
        if let Some(&c) = factor_cols.iter().find(|&&c| factor_cols.iter().any(|&d| d < c && names[d] == names[c])) {
            return Err(line_error(1, format!("column `{}` appears twice", names[c])));
        }
        if factor_cols.is_empty() {
            return Err(line_error(1, "no factor columns after time".into()));
        }
        let mut keys: Vec<Vec<Key>> = vec![Vec::new(); factor_cols.len()];
        let mut previous = f64::NEG_INFINITY;
        for (i, line) in lines {
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            if fields.len() != names.len() {
                return Err(line_error(i + 1, format!("{} fields, the header has {}", fields.len(), names.len())));
            }
            let number = |c: usize| -> Result<f64, TrackError> {
                let bound = if c == time_col { f64::MAX } else { MAX_SIGMA };
                fields[c].parse::<f64>().ok().filter(|v| v.is_finite() && v.abs() <= bound).ok_or_else(|| {
                    let what = if c == time_col { "a number" } else { "a factor value (at most 1000 σ either way)" };
                    line_error(i + 1, format!("{} = `{}` is not {what}", names[c], fields[c]))
                })
            };
            let t = number(time_col)?;
            if t < 0.0 {
                return Err(line_error(i + 1, format!("time {t} s is negative (times are seconds from the start)")));
            }
            if t <= previous {
                return Err(line_error(i + 1, format!("time {t} s does not come after {previous} s")));
            }
            previous = t;
            for (curve, &c) in keys.iter_mut().zip(&factor_cols) {
                curve.push(Key { time_s: t, value: number(c)?, interpolation: Interpolation::Linear });
            }
        }
        if previous == f64::NEG_INFINITY {
            return Err(TrackError::File { path: path.into(), message: "no rows after the header".into() });
        }
        let curves = factor_cols.iter().zip(keys).map(|(&c, k)| Curve::new(names[c].to_string(), k)).collect();
        Ok(Track { path: path.into(), curves })
    }

    /// The time of the last key of any factor.
    pub fn end_s(&self) -> f64 {
        self.curves.iter().filter_map(|c| c.keys.last()).map(|k| k.time_s).fold(0.0, f64::max)
    }

    /// The track as keyframes, one per distinct key time holding the factors keyed there (a scores
    /// CSV becomes one linear key per row). Keys of one time keep the first factor's interpolation.
    pub fn to_keyframes(&self) -> TrackFile {
        let mut keys: Vec<Keyframe> = Vec::new();
        let mut all: Vec<(&str, &Key)> =
            self.curves.iter().flat_map(|c| c.keys.iter().map(|k| (c.factor.as_str(), k))).collect();
        all.sort_by(|a, b| a.1.time_s.total_cmp(&b.1.time_s));
        for (factor, key) in all {
            match keys.last_mut() {
                Some(last) if last.time == key.time_s => {
                    last.values.insert(factor.to_string(), key.value);
                }
                _ => keys.push(Keyframe {
                    time: key.time_s,
                    values: BTreeMap::from([(factor.to_string(), key.value)]),
                    interpolation: key.interpolation,
                }),
            }
        }
        TrackFile { keys }
    }

    /// The track laid out in a model's factor order (factors it has no curve for stay at 0), its
    /// channels (blink, gaze, head; see [`super::channels`]) beside them, each checked against its
    /// range.
    pub fn for_factors(&self, factors: &[String]) -> Result<FactorTrack, TrackError> {
        let mut curves = vec![None; factors.len()];
        let mut channels = Vec::new();
        for c in &self.curves {
            if channels::is_channel(&c.factor) && !factors.contains(&c.factor) {
                if let Some(message) = c.keys.iter().find_map(|k| {
                    channels::check(&c.factor, k.value).err().map(|e| format!("at t = {} s: {e}", k.time_s))
                }) {
                    return Err(TrackError::File { path: self.path.clone(), message });
                }
                channels.push(c.clone());
                continue;
            }
            let k = factors.iter().position(|f| *f == c.factor).ok_or_else(|| TrackError::UnknownFactor {
                path: self.path.clone(),
                name: c.factor.clone(),
                available: format!("{}, or a channel: {}", factors.join(", "), channel_names()),
            })?;
            curves[k] = Some(c.clone());
        }
        Ok(FactorTrack { curves, channels })
    }
}

/// The channels' names, for messages.
fn channel_names() -> String {
    channels::CHANNELS.iter().map(|(n, ..)| *n).collect::<Vec<_>>().join(", ")
}

/// A track in a model's factor order, with its channels.
#[derive(Clone, Debug)]
pub struct FactorTrack {
    curves: Vec<Option<Curve>>,
    channels: Vec<Curve>,
}

impl FactorTrack {
    /// A track of no keys: every factor at 0, every channel at rest.
    pub fn still(factors: usize) -> FactorTrack {
        FactorTrack { curves: vec![None; factors], channels: Vec::new() }
    }

    /// Each factor's curve (none where the track leaves the factor at 0).
    pub fn curves(&self) -> &[Option<Curve>] {
        &self.curves
    }

    /// The channels' curves, each named by its channel.
    pub fn channel_curves(&self) -> &[Curve] {
        &self.channels
    }

    /// Whether the track keys channel `name`.
    pub fn has_channel(&self, name: &str) -> bool {
        self.channels.iter().any(|c| c.factor == name)
    }

    /// Adds (or replaces) channel `name` as linear keys `(time s, value)`, sorted by time.
    pub fn set_channel(&mut self, name: &str, keys: &[(f64, f64)]) {
        self.channels.retain(|c| c.factor != name);
        if keys.is_empty() {
            return;
        }
        let keys = keys.iter().map(|&(time_s, value)| Key { time_s, value, interpolation: Interpolation::Linear });
        self.channels.push(Curve::new(name.to_string(), keys.collect()));
    }

    /// Drops the channels `keep` refuses.
    pub fn retain_channels(&mut self, keep: impl Fn(&str) -> bool) {
        self.channels.retain(|c| keep(&c.factor));
    }

    /// Every factor's value at `t`.
    pub fn values_at(&self, t: f64) -> Vec<f64> {
        self.curves.iter().map(|c| c.as_ref().map_or(0.0, |c| c.value_at(t))).collect()
    }

    /// The channels at `t` (rest where the track has none).
    pub fn channels_at(&self, t: f64) -> Channels {
        Channels::from_named(self.channels.iter().map(|c| (c.factor.as_str(), c.value_at(t))))
    }
}
