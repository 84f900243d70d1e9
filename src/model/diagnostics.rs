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

/// Errors of x̂_k = μ + Σ_{j≤k} f_j (S a_j) against the data, from standardised data and scores.
pub fn reconstruction(model: &FactorModel, z: MatRef<'_, f64>, scores: &Mat<f64>) -> Reconstruction {
    let n = z.nrows();
    let k = model.factors.len();
    let var_marker = model.variable_markers();
    let per_marker: Vec<(Vec<f64>, Vec<f64>)> = (0..model.markers.len())
        .into_par_iter()
        .map(|m| {
            let vars: Vec<usize> = (0..var_marker.len()).filter(|&j| var_marker[j] == m).collect();
            let mut residual: Vec<Vec<f64>> = vars.iter().map(|&j| z.col(j).iter().copied().collect()).collect();
            let (mut rms, mut max) = (Vec::with_capacity(k), Vec::with_capacity(k));
            for c in 0..k {
                let mut dist2 = vec![0.0; n];
                let score = scores.col_as_slice(c);
                for (res, &j) in residual.iter_mut().zip(&vars) {
                    let (a, s) = (model.factors[c].loading[j], model.scale[j]);
                    for ((r, d), f) in res.iter_mut().zip(dist2.iter_mut()).zip(score) {
                        *r -= f * a;
                        *d += (*r * s).powi(2);
                    }
                }
                rms.push((dist2.iter().sum::<f64>() / n as f64).sqrt());
                max.push(dist2.iter().copied().fold(0.0, f64::max).sqrt());
            }
            (rms, max)
        })
        .collect();
    let transpose = |pick: fn(&(Vec<f64>, Vec<f64>)) -> &Vec<f64>| -> Vec<Vec<f64>> {
        (0..k).map(|c| per_marker.iter().map(|pm| pick(pm)[c]).collect()).collect()
    };
    Reconstruction { markers: model.markers.clone(), rms_mm: transpose(|pm| &pm.0), max_mm: transpose(|pm| &pm.1) }
}
