//! The diagnostics the method relies on: the jaw-proxy test, the within-marker residual of the
//! jaw marker, and the reconstruction error of the data from the first k factors.

use faer::{Mat, MatRef};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{FactorKind, FactorModel};

/// The share of the chosen markers' variance that the arbitrary (jaw) factors leave unexplained.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProxyTest {
    pub markers: Vec<String>,
    pub unexplained_pct: f64,
    /// Per marker: (name, unexplained %).
    pub per_marker: Vec<(String, f64)>,
}

/// For the jaw marker: the share of a coordinate's variance left when its factor is extracted,
/// after the earlier coordinates' factors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WithinMarker {
    pub guide: String,
    pub after: Vec<String>,
    pub residual_pct: f64,
}

/// Reconstruction error per marker of the data from factors 1..k, for k = 1..K (mm).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Reconstruction {
    pub markers: Vec<String>,
    /// `rms_mm[k - 1][marker]`: RMS over frames of the Euclidean error.
    pub rms_mm: Vec<Vec<f64>>,
    /// `max_mm[k - 1][marker]`.
    pub max_mm: Vec<Vec<f64>>,
}

pub fn proxy_test(model: &FactorModel, r_diag: &[f64], markers: &[String]) -> ProxyTest {
    let jaw: Vec<&super::Factor> = model.factors.iter().filter(|f| f.kind == FactorKind::Jaw).collect();
    let left = |j: usize| r_diag[j] - jaw.iter().map(|f| f.loading[j].powi(2)).sum::<f64>();
    let mut per_marker = Vec::new();
    let (mut total_left, mut total) = (0.0, 0.0);
    for name in markers {
        let vars: Vec<usize> = (0..model.variables.len()).filter(|&j| model.variables[j].marker == *name).collect();
        let l: f64 = vars.iter().map(|&j| left(j)).sum();
        let t: f64 = vars.iter().map(|&j| r_diag[j]).sum();
        per_marker.push((name.clone(), 100.0 * l / t));
        total_left += l;
        total += t;
    }
    ProxyTest { markers: markers.to_vec(), unexplained_pct: 100.0 * total_left / total, per_marker }
}

pub fn within_marker(model: &FactorModel, r_diag: &[f64]) -> Vec<WithinMarker> {
    let jaw: Vec<&super::Factor> = model.factors.iter().filter(|f| f.kind == FactorKind::Jaw).collect();
    let Some(first) = jaw.first() else { return Vec::new() };
    let marker = &model.variables[first.guide_index.expect("jaw factors have guides")].marker;
    let mut out = Vec::new();
    let mut earlier: Vec<String> = vec![first.guide.clone().unwrap_or_default()];
    for f in jaw.iter().skip(1) {
        let g = f.guide_index.expect("jaw factors have guides");
        if model.variables[g].marker != *marker {
            break;
        }
        out.push(WithinMarker {
            guide: f.guide.clone().unwrap_or_default(),
            after: earlier.clone(),
            residual_pct: 100.0 * f.guide_variance.unwrap_or(0.0) / r_diag[g],
        });
        earlier.push(f.guide.clone().unwrap_or_default());
    }
    out
}

/// Errors of x̂_k = μ + Σ_{j≤k} f_j (S a_j) against the data, from standardised data and scores,
/// frame by frame (each frame's row of Z is contiguous).
pub fn reconstruction(model: &FactorModel, z: MatRef<'_, f64>, scores: &Mat<f64>) -> Reconstruction {
    let (n, p, k, m) = (z.nrows(), z.ncols(), model.factors.len(), model.markers.len());
    // Variables come marker by marker, `dims` coordinates each.
    let dims = p / m;
    let zero = || (vec![vec![0.0; m]; k], vec![vec![0.0f64; m]; k]);
    // Fixed chunks of frames, combined in order: the report is the same run to run.
    let frames: Vec<usize> = (0..n).collect();
    let (sum, max) = frames
        .par_chunks(512)
        .map(|chunk| {
            chunk.iter().fold((zero(), vec![0.0; p]), |((mut sum, mut max), mut residual), &t| {
                residual.iter_mut().zip(z.row(t).iter()).for_each(|(r, v)| *r = *v);
                for c in 0..k {
                    let f = scores[(t, c)];
                    residual.iter_mut().zip(&model.factors[c].loading).for_each(|(r, a)| *r -= f * a);
                    let (s, x) = (&mut sum[c], &mut max[c]);
                    for (i, (res, scale)) in residual.chunks_exact(dims).zip(model.scale.chunks_exact(dims)).enumerate()
                    {
                        let d: f64 = res.iter().zip(scale).map(|(r, s)| (r * s).powi(2)).sum();
                        s[i] += d;
                        x[i] = x[i].max(d);
                    }
                }
                ((sum, max), residual)
            })
        })
        .map(|(acc, _)| acc)
        .collect::<Vec<_>>()
        .into_iter()
        .fold(zero(), |(mut s1, mut m1), (s2, m2)| {
            for c in 0..k {
                for i in 0..m {
                    s1[c][i] += s2[c][i];
                    m1[c][i] = m1[c][i].max(m2[c][i]);
                }
            }
            (s1, m1)
        });
    Reconstruction {
        markers: model.markers.clone(),
        rms_mm: sum.iter().map(|row| row.iter().map(|s| (s / n as f64).sqrt()).collect()).collect(),
        max_mm: max.iter().map(|row| row.iter().map(|d| d.sqrt()).collect()).collect(),
    }
}
