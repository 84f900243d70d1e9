//! Rig accuracy on artist-made shapes: interpolate a shape's true displacements at the bound
//! vertices to the whole face and compare with the shape itself.

use faer::Mat;
use faer::prelude::Solve;

use super::Rig;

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
    pub name: String,
    /// ‖interpolated − true‖ / ‖true‖ over the region.
    pub relative_rms: f64,
    /// The largest vertex error, mesh units.
    pub max_error: f64,
}

/// A mesh's own artist-made shapes (ICT's jaw and mouth shapes, a head's ARKit blendshapes), which
/// may explain the markers' motion first: a ridge-regularised least-squares mix of the shapes'
/// displacements at the bound vertices, the rest left to the interpolation.
pub struct ShapePrior {
    pub names: Vec<String>,
    /// Per shape, every vertex's displacement from the rest (mesh units).
    pub displacements: Vec<Vec<[f64; 3]>>,
    /// The ridge's weight, as a share of the mean diagonal of the mix's normal equations.
    pub ridge: f64,
}

impl ShapePrior {
    /// Shapes given as absolute positions of the rig's mesh (its seam copies included).
    pub fn new(rig: &Rig, shapes: Vec<(String, Vec<[f32; 3]>)>, ridge: f64) -> ShapePrior {
        let (names, displacements) = shapes.into_iter().map(|(name, shape)| (name, displacement(rig, &shape))).unzip();
        ShapePrior { names, displacements, ridge }
    }

    /// The shapes that may explain the shape `name` when it is scored: all but itself and its
    /// left/right twin (`_L` and `_R`, `Left` and `Right`), which would give it away.
    pub fn without(&self, name: &str) -> Vec<usize> {
        let twin = twin(name);
        (0..self.names.len()).filter(|&k| self.names[k] != name && Some(&self.names[k]) != twin.as_ref()).collect()
    }

    /// The displacement of every vertex that the mix of `using` closest to `at_markers` (the
    /// displacements of `markers`) gives: argmin ‖A w − d‖² + λ‖w‖², λ = ridge × mean diag AᵀA.
    pub fn explain(&self, markers: &[u32], at_markers: &[[f64; 3]], using: &[usize]) -> Vec<[f64; 3]> {
        let n = self.displacements.first().map_or(0, Vec::len);
        let mut out = vec![[0.0; 3]; n];
        let k = using.len();
        if k == 0 {
            return out;
        }
        let row = |i: usize, s: usize| self.displacements[using[s]][markers[i / 3] as usize][i % 3];
        let rows = 3 * markers.len();
        let mut normal = Mat::<f64>::from_fn(k, k, |a, b| (0..rows).map(|i| row(i, a) * row(i, b)).sum());
        let lambda = self.ridge * (0..k).map(|a| normal[(a, a)]).sum::<f64>() / k as f64;
        for a in 0..k {
            normal[(a, a)] += lambda.max(f64::MIN_POSITIVE);
        }
        let mut w = Mat::<f64>::from_fn(k, 1, |a, _| (0..rows).map(|i| row(i, a) * at_markers[i / 3][i % 3]).sum());
        normal.partial_piv_lu().solve_in_place(w.as_mut());
        for (s, &shape) in using.iter().enumerate() {
            for (o, d) in out.iter_mut().zip(&self.displacements[shape]) {
                for a in 0..3 {
                    o[a] += w[(s, 0)] * d[a];
                }
            }
        }
        out
    }
}

/// The shape's name with its side swapped, if it names one.
fn twin(name: &str) -> Option<String> {
    if let Some(stem) = name.strip_suffix("_L") {
        Some(format!("{stem}_R"))
    } else if let Some(stem) = name.strip_suffix("_R") {
        Some(format!("{stem}_L"))
    } else if name.contains("Left") {
        Some(name.replace("Left", "Right"))
    } else if name.contains("Right") {
        Some(name.replace("Right", "Left"))
    } else {
        None
    }
}

fn displacement(rig: &Rig, shape: &[[f32; 3]]) -> Vec<[f64; 3]> {
    shape.iter().zip(&rig.mesh.positions).map(|(s, p)| [0, 1, 2].map(|a| s[a] as f64 - p[a] as f64)).collect()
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
    let delta = displacement(rig, shape);
    let mut at_markers: Vec<[f64; 3]> = rig.binding.vertices.iter().map(|&v| delta[v as usize]).collect();
    let explained = prior.map(|p| p.explain(&rig.binding.vertices, &at_markers, &p.without(name)));
    if let Some(e) = &explained {
        for (d, &v) in at_markers.iter_mut().zip(&rig.binding.vertices) {
            for a in 0..3 {
                d[a] -= e[v as usize][a];
            }
        }
    }
    let region = rig.binding.face.clone();
    let mut interpolated = match method {
        Interpolation::Surface => rig.weights.interpolate(&at_markers),
        Interpolation::Euclidean => {
            let centers = rig.marker_positions();
            let points: Vec<[f64; 3]> = rest[region.clone()].iter().map(|p| p.map(|c| c as f64)).collect();
            let mut out = vec![[0.0; 3]; rest.len()];
            out[region.clone()].copy_from_slice(&polyharmonic(&centers, &at_markers, &points));
            out
        }
    };
    if let Some(e) = &explained {
        for (d, x) in interpolated.iter_mut().zip(e) {
            for a in 0..3 {
                d[a] += x[a];
            }
        }
    }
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
