//! Head alignment: per frame, the rigid transform (rotation + translation; no reflection, no
//! scale) that best maps the visible reference markers onto their reference positions (Kabsch).

use faer::Mat;
use rayon::prelude::*;

use crate::mocap::MarkerSet;

/// Aligns every frame in place; returns, per frame, the transform that aligned it (recorded
/// position to the reference frame's), or `None` where it could not be aligned (too few visible
/// reference markers) and was set entirely missing.
/// `target[k]` is reference marker `refs[k]`'s position in the reference frame (`NaN` if unknown).
pub fn align_frames(set: &mut MarkerSet, refs: &[usize], target: &[[f64; 3]]) -> Vec<Option<Rigid>> {
    let axes = set.present_axes();
    let present = set.axes_present;
    // An absent axis (2D data) takes part as 0 so that it cannot poison the sums.
    let zeroed = move |p: &[f64]| [0, 1, 2].map(|a| if present[a] { p[a] } else { 0.0 });
    let m = set.markers();
    set.positions
        .par_chunks_mut(m * 3)
        .map(|frame| {
            let mut src = Vec::with_capacity(refs.len());
            let mut dst = Vec::with_capacity(refs.len());
            for (k, &r) in refs.iter().enumerate() {
                let p = &frame[r * 3..r * 3 + 3];
                let t = target[k];
                if axes.iter().all(|&a| p[a].is_finite() && t[a].is_finite()) {
                    src.push(zeroed(p));
                    dst.push(zeroed(&t));
                }
            }
            let transform =
                if axes.len() == 3 { kabsch_3d(&src, &dst) } else { kabsch_2d(&src, &dst, axes[0], axes[1]) };
            match transform {
                Some(t) => {
                    for p in frame.chunks_exact_mut(3) {
                        let q = t.apply(zeroed(p));
                        for &a in &axes {
                            p[a] = q[a];
                        }
                    }
                }
                None => frame.fill(f64::NAN),
            }
            transform
        })
        .collect()
}

/// x ↦ R (x − from) + to.
#[derive(Clone, Copy, Debug)]
pub struct Rigid {
    pub rotation: [[f64; 3]; 3],
    pub from: [f64; 3],
    pub to: [f64; 3],
}

impl Rigid {
    pub fn apply(&self, x: [f64; 3]) -> [f64; 3] {
        let d = [x[0] - self.from[0], x[1] - self.from[1], x[2] - self.from[2]];
        let r = &self.rotation;
        [0, 1, 2].map(|i| r[i][0] * d[0] + r[i][1] * d[1] + r[i][2] * d[2] + self.to[i])
    }
}

fn centroid(points: &[[f64; 3]]) -> [f64; 3] {
    let n = points.len() as f64;
    [0, 1, 2].map(|a| points.iter().map(|p| p[a]).sum::<f64>() / n)
}

/// Kabsch in 3D; needs at least 3 point pairs.
pub fn kabsch_3d(src: &[[f64; 3]], dst: &[[f64; 3]]) -> Option<Rigid> {
    if src.len() < 3 {
        return None;
    }
    let (cs, cd) = (centroid(src), centroid(dst));
    // H = Σ (s − cs)(d − cd)ᵀ
    let h = Mat::<f64>::from_fn(3, 3, |i, j| src.iter().zip(dst).map(|(s, d)| (s[i] - cs[i]) * (d[j] - cd[j])).sum());
    let svd = h.svd().ok()?;
    let (u, v) = (svd.U(), svd.V());
    // R = V diag(1, 1, sign det(V Uᵀ)) Uᵀ
    let vut = v * u.transpose();
    let det = vut[(0, 0)] * (vut[(1, 1)] * vut[(2, 2)] - vut[(1, 2)] * vut[(2, 1)])
        - vut[(0, 1)] * (vut[(1, 0)] * vut[(2, 2)] - vut[(1, 2)] * vut[(2, 0)])
        + vut[(0, 2)] * (vut[(1, 0)] * vut[(2, 1)] - vut[(1, 1)] * vut[(2, 0)]);
    let d = if det < 0.0 { -1.0 } else { 1.0 };
    let rotation =
        [0, 1, 2].map(|i| [0, 1, 2].map(|j| v[(i, 0)] * u[(j, 0)] + v[(i, 1)] * u[(j, 1)] + d * v[(i, 2)] * u[(j, 2)]));
    Some(Rigid { rotation, from: cs, to: cd })
}

/// Kabsch in the plane of axes `a` and `b` (the third axis is left as it is); needs 2 pairs.
pub fn kabsch_2d(src: &[[f64; 3]], dst: &[[f64; 3]], a: usize, b: usize) -> Option<Rigid> {
    if src.len() < 2 {
        return None;
    }
    let (cs, cd) = (centroid(src), centroid(dst));
    let (mut cross, mut dot) = (0.0, 0.0);
    for (s, d) in src.iter().zip(dst) {
        let (sa, sb, da, db) = (s[a] - cs[a], s[b] - cs[b], d[a] - cd[a], d[b] - cd[b]);
        cross += sa * db - sb * da;
        dot += sa * da + sb * db;
    }
    let theta = cross.atan2(dot);
    let (sin, cos) = theta.sin_cos();
    let mut rotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    rotation[a][a] = cos;
    rotation[a][b] = -sin;
    rotation[b][a] = sin;
    rotation[b][b] = cos;
    Some(Rigid { rotation, from: cs, to: cd })
}
