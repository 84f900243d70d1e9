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

use crate::anim::{FactorTrack, Interpolation, Manipulations};
use crate::rig::LipContact;

/// glTF's sampler interpolations.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sampling {
    Step,
    Linear,
    /// Each key's outputs are its in-tangents, values, out-tangents (per second).
    CubicSpline,
}

/// A weights sampler's data: times (s) and, per time, the outputs of every factor.
#[derive(Clone, Debug, PartialEq)]
pub struct WeightsAnimation {
    pub sampling: Sampling,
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
    let value = |k: usize, t: f64| {
        let v = curves[k].as_ref().map_or(0.0, |c| c.value_at(t));
        affine[k].0 * v + affine[k].1
    };
    // The frame grid, and the track's end where it falls between frames: a last key is never lost.
    let mut frames: Vec<f64> = (0..(end * fps + 1e-9).floor() as usize + 1).map(|i| i as f64 / fps).collect();
    if frames.last().is_some_and(|&last| end - last > 1e-6 / fps) {
        frames.push(end);
    }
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
