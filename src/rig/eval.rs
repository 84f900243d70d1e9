//! Rig accuracy on artist-made shapes: interpolate a shape's true displacements at the bound
//! vertices to the whole face and compare with the shape itself.

use faer::Mat;
use faer::prelude::Solve;

use super::{Rig, ShapePrior};

/// How the marker displacements reach the other vertices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Interpolation {
    /// The rig's biharmonic surface weights (still parts held).
    Surface,
    /// For comparison: a 3D polyharmonic spline (φ = r, plus an affine part) in straight-line distance.
    Euclidean,
}

/// One shape's errors over the face region.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ShapeError {
    /// The shape's name.
    pub name: String,
    /// ‖interpolated − true‖ / ‖true‖ over the region.
    pub relative_rms: f64,
    /// The largest vertex error, mesh units.
    pub max_error: f64,
}

/// Scores `rig` on a shape given as absolute vertex positions of the same topology; with a
/// `prior`, its shapes (less the scored one and its twin) explain the markers first.
pub fn evaluate(
    rig: &Rig,
    name: &str,
    shape: &[[f32; 3]],
    method: Interpolation,
    prior: Option<&ShapePrior>,
) -> ShapeError {
    let rest = &rig.mesh.positions;
    let delta = super::prior::displacement(&rig.mesh, shape);
    let at_markers: Vec<[f64; 3]> = rig.binding.vertices.iter().map(|&v| delta[v as usize]).collect();
    let region = rig.binding.face.clone();
    let interpolated = match (method, prior) {
        (Interpolation::Surface, None) => rig.weights.interpolate(&at_markers),
        (Interpolation::Surface, Some(p)) => rig.interpolate_with(p, &p.without(name), &at_markers),
        (Interpolation::Euclidean, prior) => {
            // The prior's mix as it is, the spline through what it leaves at the markers.
            let mix = prior.map(|p| p.explain(&rig.binding.vertices, &at_markers, &p.without(name)));
            let left = match &mix {
                None => at_markers.clone(),
                Some(e) => super::prior::left_at(&rig.binding.vertices, &at_markers, e),
            };
            let centers = rig.marker_positions();
            let points: Vec<[f64; 3]> = rest[region.clone()].iter().map(|p| p.map(|c| c as f64)).collect();
            let mut out = mix.unwrap_or_else(|| vec![[0.0; 3]; rest.len()]);
            for (o, s) in out[region.clone()].iter_mut().zip(polyharmonic(&centers, &left, &points)) {
                for a in 0..3 {
                    o[a] += s[a];
                }
            }
            out
        }
    };
    let (mut err2, mut true2, mut max_error) = (0.0f64, 0.0f64, 0.0f64);
    for v in region {
        let e: f64 = (0..3).map(|a| (interpolated[v][a] - delta[v][a]).powi(2)).sum();
        err2 += e;
        true2 += (0..3).map(|a| delta[v][a].powi(2)).sum::<f64>();
        max_error = max_error.max(e.sqrt());
    }
    ShapeError { name: name.to_string(), relative_rms: (err2 / true2).sqrt(), max_error }
}

/// s(x) = Σ w_i |x − c_i| + a·x + b, interpolating `values` at `centers` (per coordinate).
fn polyharmonic(centers: &[[f64; 3]], values: &[[f64; 3]], points: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let m = centers.len();
    let dist = |a: &[f64; 3], b: &[f64; 3]| (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt();
    let a = Mat::<f64>::from_fn(m + 4, m + 4, |i, j| match (i < m, j < m) {
        (true, true) => dist(&centers[i], &centers[j]),
        (true, false) => {
            if j == m {
                1.0
            } else {
                centers[i][j - m - 1]
            }
        }
        (false, true) => {
            if i == m {
                1.0
            } else {
                centers[j][i - m - 1]
            }
        }
        (false, false) => 0.0,
    });
    let mut rhs = Mat::<f64>::from_fn(m + 4, 3, |i, c| if i < m { values[i][c] } else { 0.0 });
    a.partial_piv_lu().solve_in_place(rhs.as_mut());
    points
        .iter()
        .map(|p| {
            [0, 1, 2].map(|c| {
                let radial: f64 = (0..m).map(|i| rhs[(i, c)] * dist(p, &centers[i])).sum();
                radial + rhs[(m, c)] + (0..3).map(|d| rhs[(m + 1 + d, c)] * p[d]).sum::<f64>()
            })
        })
        .collect()
}
