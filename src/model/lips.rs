//! Where a speaker's lips meet. A face mesh is modelled with its lips closed, but a speaker's mean
//! posture (the model's zero) has them apart: the mean of F01's UL–LL distance is 8 mm above its
//! closures. Drawn at the mean, the mesh would press the lips together whenever the speaker's lips
//! come nearer than their average, and every closure, half the motion, would be lost. So the fit
//! finds the scores of the posture in which the lips just meet, and the rig gives that posture to
//! the mesh's own shape.

use serde::{Deserialize, Serialize};

use super::{DataMatrix, FactorModel};
use crate::prep::Prepared;

/// The lips' contact posture, in the model's factor scores.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LipClosure {
    /// The upper and lower lip markers.
    pub upper: String,
    pub lower: String,
    /// The markers' distance at contact: its 5th percentile over the fitted frames, mm.
    pub contact_mm: f64,
    /// Their distance in the mean posture, mm.
    pub mean_mm: f64,
    /// The scores (σ) of the contact posture: the smallest change from the mean that brings the
    /// lips to `contact_mm` (to first order), so it moves along the aperture's own direction only.
    pub scores: Vec<f64>,
}

/// Below this percentile of the lip distance the lips are taken to be pressed together: closures
/// hold the distance at its floor for a while (F01's, M01's and M04's 5th percentiles lie within
/// 0.8 mm of their minima).
const CONTACT_PERCENTILE: f64 = 5.0;

/// Finds the contact posture of the `upper` and `lower` lip markers over the frames `prepared`
/// (prepared as for `model`). None when either marker is not analysed in all three axes, or when
/// the model's factors do not move the lips apart.
pub fn closure(model: &FactorModel, prepared: &Prepared, upper: &str, lower: &str) -> Option<LipClosure> {
    let columns = |name: &str| -> Option<[usize; 3]> {
        let find = |axis| model.variables.iter().position(|v| v.marker == name && v.axis == axis);
        Some([find(0)?, find(1)?, find(2)?])
    };
    let (up, low) = (columns(upper)?, columns(lower)?);
    let data = DataMatrix::from_prepared(prepared);
    let mut distances: Vec<f64> = (0..data.xt.ncols())
        .map(|f| (0..3).map(|a| (data.xt[(up[a], f)] - data.xt[(low[a], f)]).powi(2)).sum::<f64>().sqrt())
        .filter(|d| d.is_finite())
        .collect();
    if distances.is_empty() {
        return None;
    }
    distances.sort_by(f64::total_cmp);
    let contact_mm = percentile(&distances, CONTACT_PERCENTILE);
    let gap: [f64; 3] = std::array::from_fn(|a| model.mean[up[a]] - model.mean[low[a]]);
    let mean_mm = gap.iter().map(|g| g * g).sum::<f64>().sqrt();
    if !(mean_mm > 0.0) {
        return None;
    }
    // d(distance)/d(score k) at the mean: the change of the gap along its own direction.
    let gradient: Vec<f64> = (0..model.factors.len())
        .map(|k| {
            let l = model.loading_mm(k);
            (0..3).map(|a| (l[up[a]] - l[low[a]]) * gap[a] / mean_mm).sum()
        })
        .collect();
    let norm2: f64 = gradient.iter().map(|g| g * g).sum();
    if !(norm2 > 0.0) {
        return None;
    }
    let step = (contact_mm - mean_mm) / norm2;
    Some(LipClosure {
        upper: upper.into(),
        lower: lower.into(),
        contact_mm,
        mean_mm,
        scores: gradient.iter().map(|g| step * g).collect(),
    })
}

/// Linear interpolation between order statistics of `sorted` (the "R-7" definition).
fn percentile(sorted: &[f64], pct: f64) -> f64 {
    let at = pct / 100.0 * (sorted.len() - 1) as f64;
    let (i, frac) = (at.floor() as usize, at.fract());
    let next = sorted[(i + 1).min(sorted.len() - 1)];
    sorted[i] + frac * (next - sorted[i])
}
