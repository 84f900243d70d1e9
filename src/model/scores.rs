//! Factor scores (one value per factor per frame, in σ units) by the sequential scheme of the
//! method, or by least squares on the observed coordinates where markers are missing.

use faer::prelude::*;
use faer::{Mat, MatRef};

use super::{FactorKind, FactorModel};
use crate::prep::{FrameStatus, Prepared};

#[derive(Debug, thiserror::Error)]
pub enum ScoreError {
    #[error("the recording lacks the model's marker {0}")]
    MissingMarker(String),
}

/// Scores of complete standardised frames (frames × variables) → frames × factors.
/// Arbitrary factor j: f = z\[g\] / √R_before\[g,g\], then z ← z − a f; principal: f = bᵀz / λ.
pub fn score_standardized(model: &FactorModel, z: MatRef<'_, f64>) -> Mat<f64> {
    let n = z.nrows();
    let k = model.factors.len();
    let mut scores = Mat::<f64>::zeros(n, k);
    let arbitrary: Vec<usize> = (0..k).filter(|&j| model.factors[j].kind == FactorKind::Jaw).collect();
    for (pos, &j) in arbitrary.iter().enumerate() {
        let f = &model.factors[j];
        let g = f.guide_index.expect("arbitrary factors have a guide");
        let inv = 1.0 / f.guide_variance.expect("arbitrary factors record their guide variance").sqrt();
        for t in 0..n {
            let mut v = z[(t, g)];
            for &i in &arbitrary[..pos] {
                v -= scores[(t, i)] * model.factors[i].loading[g];
            }
            scores[(t, j)] = v * inv;
        }
    }
    // All principal factors in one product (one pass over the data): f = (Z b − Σ f_i (a_iᵀ b)) / λ.
    let principal: Vec<usize> = (0..k).filter(|&j| model.factors[j].kind == FactorKind::Principal).collect();
    let b = Mat::from_fn(z.ncols(), principal.len(), |r, c| model.factors[principal[c]].loading[r]);
    let zb = z * &b;
    for (c, &j) in principal.iter().enumerate() {
        let f = &model.factors[j];
        let lambda = f.eigenvalue.expect("principal factors have an eigenvalue");
        let aib: Vec<f64> = arbitrary
            .iter()
            .map(|&i| model.factors[i].loading.iter().zip(&f.loading).map(|(x, y)| x * y).sum())
            .collect();
        for t in 0..n {
            let mut v = zb[(t, c)];
            for (&i, a) in arbitrary.iter().zip(&aib) {
                v -= scores[(t, i)] * a;
            }
            scores[(t, j)] = v / lambda;
        }
    }
    scores
}

/// The scored frames' times and their scores, one row per frame (σ units): what the per-phone
/// statistics and the speech learner read.
pub fn scored_rows(model: &FactorModel, prepared: &Prepared) -> Result<(Vec<f64>, Vec<Vec<f64>>), ScoreError> {
    let (frames, values) = score_prepared(model, prepared)?;
    let times = frames.iter().map(|&f| prepared.markers.time_s(f)).collect();
    let rows = (0..values.nrows()).map(|i| (0..values.ncols()).map(|c| values[(i, c)]).collect()).collect();
    Ok((times, rows))
}

/// Scores of a prepared recording: frames × factors for each scoreable frame (complete frames by
/// the sequential scheme, frames with a few markers missing by least squares), with their indices.
pub fn score_prepared(model: &FactorModel, prepared: &Prepared) -> Result<(Vec<usize>, Mat<f64>), ScoreError> {
    let set = &prepared.markers;
    let columns: Vec<usize> = model
        .variables
        .iter()
        .map(|v| {
            set.marker_index(&v.marker)
                .map(|m| m * 3 + v.axis)
                .ok_or_else(|| ScoreError::MissingMarker(v.marker.clone()))
        })
        .collect::<Result<_, _>>()?;
    let p = columns.len();
    let k = model.factors.len();
    let width = set.markers() * 3;
    let standardise = |f: usize, j: usize| (set.positions[f * width + columns[j]] - model.mean[j]) / model.scale[j];

    let complete: Vec<usize> = (0..set.frames()).filter(|&f| prepared.status[f] == FrameStatus::Complete).collect();
    let z = Mat::from_fn(complete.len(), p, |i, j| standardise(complete[i], j));
    let sequential = score_standardized(model, z.as_ref());

    let loadings = Mat::from_fn(p, k, |r, c| model.factors[c].loading[r]);
    let mut frames = Vec::new();
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut next_complete = 0;
    for f in 0..set.frames() {
        match prepared.status[f] {
            FrameStatus::Complete => {
                rows.push((0..k).map(|c| sequential[(next_complete, c)]).collect());
                next_complete += 1;
                frames.push(f);
            }
            FrameStatus::Incomplete => {
                let observed: Vec<usize> = (0..p).filter(|&j| standardise(f, j).is_finite()).collect();
                if observed.len() < k {
                    continue;
                }
                let lo = Mat::from_fn(observed.len(), k, |r, c| loadings[(observed[r], c)]);
                let zo = Mat::from_fn(observed.len(), 1, |r, _| standardise(f, observed[r]));
                let solution = lo.qr().solve_lstsq(&zo);
                rows.push((0..k).map(|c| solution[(c, 0)]).collect());
                frames.push(f);
            }
            FrameStatus::TooManyMissing | FrameStatus::Unaligned => {}
        }
    }
    let out = Mat::from_fn(rows.len(), k, |i, j| rows[i][j]);
    Ok((frames, out))
}
