//! A track as a glTF weights animation: one sampler whose outputs are all factors' weights.
//!
//! glTF keys every target at the same times with one interpolation, while a track keys each factor
//! on its own. Keys are merged exactly: at the union of all key times, step curves stay STEP and
//! linear ones LINEAR (a line cut at an extra key is the same line), and smooth curves (cubic
//! Hermite segments) become CUBICSPLINE with each key's one-sided slopes as its tangents (a cubic
//! cut at an extra key is reproduced by its value and slopes there; corners of linear curves keep
//! their two slopes). Only steps mixed with other kinds cannot share one sampler: those tracks,
//! and any on request, are sampled at the frame rate instead. So is a track that presses the lips
//! through each other somewhere, each sample held at their contact as facefactor draws it (see
//! `rig::LipContact`): held, the curve between keys is no longer the keys' curve.
//!
//! The channels follow the factors: blinks as two more weights (a track that keys them is sampled
//! at the frame rate), the head's and eyes' channels as their joints' translations and rotations
//! at each frame.

use glam::{Quat, Vec3};

use super::Weights;
use crate::anim::{FactorTrack, Interpolation, Manipulations};
use crate::appearance::carriage::Carriage;
use crate::rig::{LipContact, Units};

/// A track as glTF animation: the face's weights, and its joints' motion where the track moves
/// the head or the eyes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Animation {
    /// The morph targets' weights, where anything is keyed.
    pub weights: Option<WeightsAnimation>,
    /// The head's and the eyes' joints, where the channels move them.
    pub joints: Option<JointsAnimation>,
}

/// The head's and the eyes' joints at each frame (linear between frames, rotations slerped).
#[derive(Clone, Debug, PartialEq)]
pub struct JointsAnimation {
    /// The frames' times (s).
    pub times: Vec<f32>,
    /// The head joint's translation (metres, from the body's origin: the pivot, moved).
    pub head_translation: Vec<[f32; 3]>,
    /// The head joint's rotation (x, y, z, w).
    pub head_rotation: Vec<[f32; 4]>,
    /// Each eye's rotation in the head's frame, slot 0 first.
    pub eye_rotations: Vec<Vec<[f32; 4]>>,
}

/// The frame grid of a track that ends at `end` s, and the end itself where it falls between
/// frames: a last key is never lost.
fn frame_times(end: f64, fps: f64) -> Vec<f64> {
    let mut frames: Vec<f64> = (0..(end * fps + 1e-9).floor() as usize + 1).map(|i| i as f64 / fps).collect();
    if frames.last().is_some_and(|&last| end - last > 1e-6 / fps) {
        frames.push(end);
    }
    frames
}

/// Whether `track` keys what moves the lids: a blink, or the gaze (which they follow).
pub fn keys_lids(track: &FactorTrack) -> bool {
    track.channel_curves().iter().any(|c| c.factor.starts_with("blink") || c.factor.starts_with("gaze_"))
}

/// The joints' motion for `track`'s head and gaze channels at `fps` (with the track's end), or
/// None where it keys neither.
pub fn joints(track: &FactorTrack, carriage: &Carriage, units: Units, fps: f64) -> Option<JointsAnimation> {
    let moves = |c: &&crate::anim::Curve| c.factor.starts_with("head_") || c.factor.starts_with("gaze_");
    if !track.channel_curves().iter().any(|c| moves(&c)) {
        return None;
    }
    let end = track.channel_curves().iter().flat_map(|c| c.key_times()).fold(0.0, f64::max);
    let end = track.curves().iter().flatten().flat_map(|c| c.key_times()).fold(end, f64::max);
    let times = frame_times(end, fps);
    let per_mm = units.per_mm();
    let metres = super::metres(units);
    let mut a = JointsAnimation {
        times: times.iter().map(|&t| t as f32).collect(),
        head_translation: Vec::new(),
        head_rotation: Vec::new(),
        eye_rotations: vec![Vec::new(); carriage.eyes.len()],
    };
    for &t in &times {
        let channels = track.channels_at(t);
        let pose = carriage.pose(&channels, per_mm, None);
        let rotation = Quat::from_mat3(&channels.head_matrix().as_mat3());
        let shift = Vec3::from(channels.head_translation.map(|v| v as f32)) * per_mm;
        a.head_translation.push(((carriage.pivot + shift) * metres).to_array());
        a.head_rotation.push(rotation.to_array());
        for (slot, rotations) in a.eye_rotations.iter_mut().enumerate() {
            let (_, turn, _) = pose.eyes[slot].to_scale_rotation_translation();
            rotations.push(turn.to_array());
        }
    }
    Some(a)
}

/// glTF's sampler interpolations.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sampling {
    /// Each key's value held until the next.
    Step,
    /// Straight lines between keys.
    Linear,
    /// Each key's outputs are its in-tangents, values, out-tangents (per second).
    CubicSpline,
}

/// A weights sampler's data: times (s) and, per time, the outputs of every factor.
#[derive(Clone, Debug, PartialEq)]
pub struct WeightsAnimation {
    /// How the sampler interpolates.
    pub sampling: Sampling,
    /// The samples' times (s).
    pub times: Vec<f32>,
    /// `times.len() × factors` values (× 3 for cubic splines: in-tangents, values, out-tangents).
    pub outputs: Vec<f32>,
    /// Whether the track was sampled at a frame rate rather than keyed exactly.
    pub resampled: bool,
    /// Whether some samples were held at the lips' contact.
    pub lips_held: bool,
}

/// The track after `manipulate`, as one sampler of `factors` weights, with the lips held at
/// `contact` where given. `resample`: sample it at `fps` even where the keys could be kept (the
/// rate is also used where they cannot).
pub fn weights(
    track: &FactorTrack,
    manipulate: &Manipulations,
    factors: usize,
    fps: f64,
    resample: bool,
    contact: Option<&LipContact>,
) -> WeightsAnimation {
    let affine = manipulate.affine(factors);
    let curves = track.curves();
    let mut kinds: Vec<Interpolation> = curves.iter().flatten().flat_map(|c| c.segment_interpolations()).collect();
    kinds.sort_by_key(|k| *k as u8);
    kinds.dedup();
    let has = |k: Interpolation| kinds.contains(&k);
    let mixed_steps = has(Interpolation::Step) && kinds.len() > 1;

    let end = curves.iter().flatten().flat_map(|c| c.key_times()).fold(0.0, f64::max);
    let end = track.channel_curves().iter().flat_map(|c| c.key_times()).fold(end, f64::max);
    let value = |k: usize, t: f64| {
        let v = curves[k].as_ref().map_or(0.0, |c| c.value_at(t));
        affine[k].0 * v + affine[k].1
    };
    let frames = frame_times(end, fps);
    let pose = |t: f64| -> Vec<f32> { (0..factors).map(|k| value(k, t) as f32).collect() };
    let keys = curves.iter().flatten().flat_map(|c| c.key_times());
    let pressed = contact.is_some_and(|c| frames.iter().copied().chain(keys).any(|t| c.past(&pose(t)) > 0.0));
    if resample || mixed_steps || pressed {
        let outputs = frames
            .iter()
            .flat_map(|&t| {
                let mut values = pose(t);
                if let Some(c) = contact {
                    c.hold(&mut values);
                }
                values
            })
            .collect();
        return WeightsAnimation {
            sampling: Sampling::Linear,
            times: frames.iter().map(|&t| t as f32).collect(),
            outputs,
            resampled: true,
            lips_held: pressed,
        };
    }

    let mut times: Vec<f64> = curves.iter().flatten().flat_map(|c| c.key_times()).collect();
    times.sort_by(f64::total_cmp);
    // Times must rise strictly as stored (f32).
    times.dedup_by(|b, a| *a as f32 == *b as f32);
    let sampling = if has(Interpolation::Smooth) {
        Sampling::CubicSpline
    } else if has(Interpolation::Step) {
        Sampling::Step
    } else {
        Sampling::Linear
    };
    let mut outputs = Vec::with_capacity(times.len() * factors * 3);
    for &t in &times {
        match sampling {
            Sampling::Step | Sampling::Linear => outputs.extend((0..factors).map(|k| value(k, t) as f32)),
            Sampling::CubicSpline => {
                let slopes: Vec<(f64, f64)> =
                    (0..factors).map(|k| curves[k].as_ref().map_or((0.0, 0.0), |c| c.slopes_at(t))).collect();
                outputs.extend((0..factors).map(|k| (affine[k].0 * slopes[k].0) as f32));
                outputs.extend((0..factors).map(|k| value(k, t) as f32));
                outputs.extend((0..factors).map(|k| (affine[k].0 * slopes[k].1) as f32));
            }
        }
    }
    WeightsAnimation {
        sampling,
        times: times.iter().map(|&t| t as f32).collect(),
        outputs,
        resampled: false,
        lips_held: false,
    }
}

impl WeightsAnimation {
    /// The factors' weights written as `weights` says: as they are in σ, or each as its pair of
    /// 0 … 1 weights (+ and − direction). A linear sampler gains a key wherever a factor crosses
    /// 0, so that each half stays a line and their sum the factor's; cubic splines cannot be
    /// split so and must be sampled first.
    pub fn written(self, weights: Weights, factors: usize) -> WeightsAnimation {
        let Weights::Unit { .. } = weights else { return self };
        assert_ne!(self.sampling, Sampling::CubicSpline, "a cubic spline is sampled before it is split in pairs");
        let (mut times, mut outputs) = (Vec::new(), Vec::new());
        let key = |i: usize| &self.outputs[i * factors..(i + 1) * factors];
        for i in 0..self.times.len() {
            if i > 0 && self.sampling == Sampling::Linear {
                let (a, b) = (key(i - 1), key(i));
                let mut crossings: Vec<f32> =
                    (0..factors).filter(|&f| a[f] * b[f] < 0.0).map(|f| a[f] / (a[f] - b[f])).collect();
                crossings.sort_by(f32::total_cmp);
                for s in crossings {
                    let t = self.times[i - 1] + s * (self.times[i] - self.times[i - 1]);
                    if t <= *times.last().unwrap_or(&f32::MIN) || t >= self.times[i] {
                        continue;
                    }
                    let values: Vec<f32> = (0..factors).map(|f| a[f] + s * (b[f] - a[f])).collect();
                    times.push(t);
                    outputs.extend(weights.of(&values));
                }
            }
            times.push(self.times[i]);
            outputs.extend(weights.of(key(i)));
        }
        WeightsAnimation { times, outputs, ..self }
    }

    /// `extra` more weights after the `present` ones at every key, their values at each key's
    /// time from `value_at` (their tangents, in a cubic spline, 0).
    pub fn with_more(self, present: usize, extra: usize, value_at: impl Fn(f64) -> Vec<f32>) -> WeightsAnimation {
        if extra == 0 {
            return self;
        }
        let blocks = if self.sampling == Sampling::CubicSpline { 3 } else { 1 };
        let mut outputs = Vec::with_capacity(self.outputs.len() / present.max(1) * (present + extra));
        for (i, &t) in self.times.iter().enumerate() {
            let values = value_at(f64::from(t));
            for block in 0..blocks {
                let at = (i * blocks + block) * present;
                outputs.extend_from_slice(&self.outputs[at..at + present]);
                if blocks == 3 && block != 1 {
                    outputs.extend(std::iter::repeat_n(0.0, extra));
                } else {
                    outputs.extend((0..extra).map(|e| values.get(e).copied().unwrap_or(0.0)));
                }
            }
        }
        WeightsAnimation { outputs, ..self }
    }
}
