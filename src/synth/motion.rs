//! The synthetic speaker's motion: jaw kinematics and lip gestures on the layout, speech-like
//! time courses at syllable rate, rigid head motion, and the capture's noise, spikes and dropouts.

use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use super::layout::{MOUTH_HALF_WIDTH, MOUTH_Z, MarkerSpec};
use crate::mocap::MarkerSet;

/// The articulatory parameters at one instant.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gestures {
    /// Jaw rotation about the condylar axis; positive opens.
    pub jaw_open_deg: f64,
    pub jaw_protrusion_mm: f64,
    /// Sideways shift of the jaw toward +x.
    pub jaw_lateral_mm: f64,
    /// +1 rounded and protruded, −1 spread.
    pub lip_round: f64,
    /// +1 lips apart (independent of the jaw), −1 pressed.
    pub lip_open: f64,
}

impl Gestures {
    pub fn rest() -> Gestures {
        Gestures { jaw_open_deg: 0.0, jaw_protrusion_mm: 0.0, jaw_lateral_mm: 0.0, lip_round: 0.0, lip_open: 0.0 }
    }
}

/// A marker's head-frame position for the given gestures.
pub fn displaced(s: &MarkerSpec, g: &Gestures) -> [f64; 3] {
    let [x, y, z] = s.rest;
    // Jaw: P' = K + Rx(θ)(P − K) + (lateral, protrusion, 0), followed by the skin in proportion.
    let k = super::CONDYLE;
    let (sin, cos) = g.jaw_open_deg.to_radians().sin_cos();
    let (dy, dz) = (y - k[1], z - k[2]);
    let jaw = [g.jaw_lateral_mm, k[1] + dy * cos + dz * sin - y + g.jaw_protrusion_mm, k[2] + dz * cos - dy * sin - z];
    // Lips: rounding draws the contour toward the midline and forward; opening parts the lips.
    let u = (x / MOUTH_HALF_WIDTH).clamp(-1.6, 1.6);
    let near_mouth = s.lip_weight * (-(z - MOUTH_Z).powi(2) / 400.0).exp();
    let round = [-0.2 * x * near_mouth, 3.5 * near_mouth * (1.0 - 0.3 * u * u), -0.08 * (z - MOUTH_Z) * near_mouth];
    let side = if z >= MOUTH_Z { 1.0 } else { -1.0 };
    let corner = (1.0 - u * u).max(0.0);
    let open = [0.0, 0.0, side * 2.2 * corner * near_mouth];
    let w = s.jaw_weight;
    [0, 1, 2].map(|i| s.rest[i] + w * jaw[i] + g.lip_round * round[i] + g.lip_open * open[i])
}

/// A standard normal sample (Box–Muller).
pub fn normal(rng: &mut impl Rng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Piecewise-cosine interpolation through (time, value) knots, sampled at each frame.
fn smooth_path(knots: &[(f64, f64)], frames: usize, rate_hz: f64) -> Vec<f64> {
    let mut out = Vec::with_capacity(frames);
    let mut k = 0;
    for f in 0..frames {
        let t = f as f64 / rate_hz;
        while k + 2 < knots.len() && knots[k + 1].0 <= t {
            k += 1;
        }
        let ((t0, v0), (t1, v1)) = (knots[k], knots[k + 1]);
        let s = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
        let w = 0.5 - 0.5 * (std::f64::consts::PI * s).cos();
        out.push(v0 + (v1 - v0) * w);
    }
    out
}

/// Speech-like time courses: syllables of 0.15–0.3 s (jaw opening on the vowel, closing on the
/// consonant), occasional pauses, protrusion partly coupled to opening, independent lip gestures.
pub fn gesture_tracks(rng: &mut impl Rng, frames: usize, rate_hz: f64) -> Vec<Gestures> {
    let duration = frames as f64 / rate_hz + 1.0;
    let (mut open, mut round, mut lips, mut lateral, mut protrude) = (vec![], vec![], vec![], vec![], vec![]);
    let mut t = 0.0;
    while t < duration {
        if rng.random::<f64>() < 0.06 {
            // A pause: the jaw rests nearly closed, the lips neutral.
            let len = 0.4 + 0.6 * rng.random::<f64>();
            open.push((t, 1.5));
            round.push((t, 0.0));
            lips.push((t, 0.0));
            t += len;
            continue;
        }
        let len = 0.15 + 0.15 * rng.random::<f64>();
        open.push((t, 0.5 + 1.5 * rng.random::<f64>()));
        open.push((t + 0.5 * len, 3.0 + 9.0 * rng.random::<f64>()));
        round.push((t + 0.5 * len, normal(rng).clamp(-2.5, 2.5)));
        lips.push((t + 0.4 * len, (0.8 * normal(rng)).clamp(-2.0, 2.0)));
        t += len;
    }
    let mut s = 0.0;
    while s < duration + 1.0 {
        lateral.push((s, 0.7 * normal(rng)));
        protrude.push((s, 0.9 * normal(rng)));
        s += 0.3 + 0.5 * rng.random::<f64>();
    }
    for v in [&mut open, &mut round, &mut lips, &mut lateral, &mut protrude] {
        v.push((duration + 1.0, v.last().map_or(0.0, |k| k.1)));
    }
    let (open, round, lips, lateral, protrude) = (
        smooth_path(&open, frames, rate_hz),
        smooth_path(&round, frames, rate_hz),
        smooth_path(&lips, frames, rate_hz),
        smooth_path(&lateral, frames, rate_hz),
        smooth_path(&protrude, frames, rate_hz),
    );
    let protrude: Vec<f64> = (0..frames).map(|f| 0.12 * open[f] + protrude[f]).collect();
    // The method assumes the lips move independently of the jaw; make that hold in this sample
    // too (finite, slow processes are otherwise correlated by chance).
    let jaw = [&open, &protrude, &lateral];
    let (round, lips) = (decorrelate(round, &jaw), decorrelate(lips, &jaw));
    (0..frames)
        .map(|f| Gestures {
            jaw_open_deg: open[f],
            jaw_protrusion_mm: protrude[f],
            jaw_lateral_mm: lateral[f],
            lip_round: round[f],
            lip_open: lips[f],
        })
        .collect()
}

/// `y` minus its least-squares fit on the regressors (and a constant), plus its own mean.
fn decorrelate(y: Vec<f64>, regressors: &[&Vec<f64>; 3]) -> Vec<f64> {
    let n = y.len() as f64;
    let centre = |v: &[f64]| -> Vec<f64> {
        let m = v.iter().sum::<f64>() / n;
        v.iter().map(|x| x - m).collect()
    };
    let x: Vec<Vec<f64>> = regressors.iter().map(|r| centre(r)).collect();
    let yc = centre(&y);
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>();
    // Normal equations, 3 × 3, by Gauss–Jordan elimination.
    let mut m = [[0.0; 4]; 3];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = dot(&x[i], &x[j]);
        }
        m[i][3] = dot(&x[i], &yc);
    }
    for c in 0..3 {
        let pivot = (c..3).max_by(|&a, &b| m[a][c].abs().total_cmp(&m[b][c].abs())).unwrap_or(c);
        m.swap(c, pivot);
        if m[c][c].abs() < 1e-300 {
            return y;
        }
        for r in 0..3 {
            if r != c {
                let k = m[r][c] / m[c][c];
                for j in 0..4 {
                    m[r][j] -= k * m[c][j];
                }
            }
        }
    }
    let beta = [0, 1, 2].map(|i| m[i][3] / m[i][i]);
    y.iter().enumerate().map(|(t, v)| v - (0..3).map(|i| beta[i] * x[i][t]).sum::<f64>()).collect()
}

/// A rigid head pose: x ↦ R (x − pivot) + pivot + t.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeadPose {
    pub rotation: [[f64; 3]; 3],
    pub translation_mm: [f64; 3],
}

/// The head turns about a point in the neck.
const PIVOT: [f64; 3] = [0.0, -20.0, -110.0];

impl HeadPose {
    pub fn identity() -> HeadPose {
        HeadPose { rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], translation_mm: [0.0; 3] }
    }

    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let d = [0, 1, 2].map(|i| p[i] - PIVOT[i]);
        let r = &self.rotation;
        [0, 1, 2].map(|i| r[i][0] * d[0] + r[i][1] * d[1] + r[i][2] * d[2] + PIVOT[i] + self.translation_mm[i])
    }
}

fn rotation_xyz(rx: f64, ry: f64, rz: f64) -> [[f64; 3]; 3] {
    let (sx, cx) = rx.sin_cos();
    let (sy, cy) = ry.sin_cos();
    let (sz, cz) = rz.sin_cos();
    // Rz · Ry · Rx
    [
        [cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx],
        [sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx],
        [-sy, cy * sx, cy * cx],
    ]
}

/// Slow head motion: a few degrees of nodding, turning and tilting, and a few millimetres of drift.
pub fn head_track(rng: &mut impl Rng, frames: usize, rate_hz: f64) -> Vec<HeadPose> {
    let duration = frames as f64 / rate_hz + 2.0;
    let mut channel = |amplitude: f64| {
        let mut knots = Vec::new();
        let mut t = 0.0;
        while t < duration {
            knots.push((t, amplitude * normal(rng)));
            t += 1.0 + 2.0 * rng.random::<f64>();
        }
        knots.push((duration + 1.0, 0.0));
        smooth_path(&knots, frames, rate_hz)
    };
    let angles: Vec<Vec<f64>> = (0..3).map(|_| channel(2.5f64.to_radians())).collect();
    let shifts: Vec<Vec<f64>> = (0..3).map(|_| channel(4.0)).collect();
    (0..frames)
        .map(|f| HeadPose {
            rotation: rotation_xyz(angles[0][f], angles[1][f], angles[2][f]),
            translation_mm: [shifts[0][f], shifts[1][f], shifts[2][f]],
        })
        .collect()
}

/// The capture's faults: spikes (single-sample jumps), per-marker dropouts of varied length
/// (some longer than gap filling bridges), occlusions of the mouth, and lost reference markers.
pub fn add_spikes_and_dropouts(rng: &mut impl Rng, set: &mut MarkerSet) {
    let (frames, m) = (set.frames(), set.markers());
    let seconds = frames as f64 / set.rate_hz;
    for f in 0..frames {
        for j in 0..m {
            if rng.random::<f64>() < 0.0003 {
                let mut p = set.point(f, j);
                let a = (rng.random::<f64>() * 3.0) as usize;
                p[a.min(2)] += if rng.random::<bool>() { 4.0 } else { -4.0 };
                set.set_point(f, j, p);
            }
        }
    }
    let drop = |set: &mut MarkerSet, marker: usize, start: usize, len: usize| {
        for f in start..(start + len).min(frames) {
            set.set_point(f, marker, [f64::NAN; 3]);
        }
    };
    for j in 0..m {
        let gaps = (seconds / 12.0 * rng.random::<f64>() * 2.0).round() as usize;
        for _ in 0..gaps {
            let start = (rng.random::<f64>() * frames as f64) as usize;
            let len = 1 + (-(rng.random::<f64>().max(1e-12)).ln() * 3.0) as usize;
            drop(set, j, start, len);
        }
    }
    let lips: Vec<usize> = (0..m).filter(|&j| set.names[j].starts_with('L')).collect();
    let refs: Vec<usize> =
        (0..m).filter(|&j| matches!(set.names[j].as_str(), "A1" | "A2" | "A3" | "A4" | "B5")).collect();
    for _ in 0..(seconds / 15.0).ceil() as usize {
        let start = (rng.random::<f64>() * frames as f64) as usize;
        let len = 5 + (rng.random::<f64>() * 15.0) as usize;
        for &j in lips.iter().take(8) {
            drop(set, j, start, len);
        }
        let start = (rng.random::<f64>() * frames as f64) as usize;
        let len = 3 + (rng.random::<f64>() * 6.0) as usize;
        for &j in &refs {
            drop(set, j, start, len);
        }
    }
}
