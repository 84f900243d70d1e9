//! A mesh's own expression shapes as a prior on its deformation: a marker motion is first
//! explained by a mix of the shapes, and only what the mix leaves is interpolated over the surface.

use faer::Mat;
use faer::prelude::Solve;

use super::Mesh;

/// A mesh's own artist-made shapes (ICT's jaw and mouth shapes, a head's ARKit blendshapes), which
/// may explain the markers' motion first: a ridge-regularised least-squares mix of the shapes'
/// displacements at the bound vertices, the rest left to the interpolation.
#[derive(Clone, Debug)]
pub struct ShapePrior {
    /// The shapes' names.
    pub names: Vec<String>,
    /// Per shape, every vertex's displacement from the rest (mesh units).
    pub displacements: Vec<Vec<[f64; 3]>>,
    /// The ridge's weight, as a share of the mean diagonal of the mix's normal equations.
    pub ridge: f64,
}

impl ShapePrior {
    /// Shapes given as absolute positions of `mesh`'s vertices (its seam copies included).
    pub fn new(mesh: &Mesh, shapes: Vec<(String, Vec<[f32; 3]>)>, ridge: f64) -> ShapePrior {
        let (names, displacements) = shapes.into_iter().map(|(name, shape)| (name, displacement(mesh, &shape))).unzip();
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
        // A ridge of 0 is taken as 10⁻¹², which keeps shapes that depend on each other solvable.
        let lambda = self.ridge.max(1e-12) * (0..k).map(|a| normal[(a, a)]).sum::<f64>() / k as f64;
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

/// What `field` leaves of the markers' displacements at their vertices.
pub(super) fn left_at(markers: &[u32], at_markers: &[[f64; 3]], field: &[[f64; 3]]) -> Vec<[f64; 3]> {
    at_markers.iter().zip(markers).map(|(d, &v)| [0, 1, 2].map(|a| d[a] - field[v as usize][a])).collect()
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

/// Each vertex's displacement from `mesh`'s rest to `shape`.
pub(super) fn displacement(mesh: &Mesh, shape: &[[f32; 3]]) -> Vec<[f64; 3]> {
    shape.iter().zip(&mesh.positions).map(|(s, p)| [0, 1, 2].map(|a| s[a] as f64 - p[a] as f64)).collect()
}
