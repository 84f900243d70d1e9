//! The jaw bone's motion per factor as a rigid body: what the lower teeth, the tongue and the
//! floor of the mouth do, since they ride on the bone rather than on the skin around them.

use glam::{DMat3, DVec3};

/// An infinitesimal rigid motion, `d(p) = t + ω × (p − c)`: the displacement field of a rigid body
/// per unit of a factor. The model is linear in its factors, so the motion must be too: a finite
/// rotation by f·ω is approximated to first order (at 15° of jaw opening the error is 1 − cos 15° ≈
/// 3 % of the lever arm).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidMotion {
    /// The point the rotation is about.
    pub centre: DVec3,
    /// The motion of `centre` per σ.
    pub translation: DVec3,
    /// The rotation vector ω per σ (axis × radians).
    pub rotation: DVec3,
}

/// Keeps the rotation small where the markers leave it undetermined (two markers fix no rotation
/// about the line through them): a ridge weight relative to the markers' spread.
const RIDGE: f64 = 1e-3;

impl RigidMotion {
    /// The least-squares rigid motion taking each of the points `at` by `moved` (same length ≥ 1).
    pub fn fit(at: &[[f64; 3]], moved: &[[f64; 3]]) -> RigidMotion {
        let n = at.len().max(1) as f64;
        let centre = at.iter().map(|p| DVec3::from(*p)).sum::<DVec3>() / n;
        let mean = moved.iter().map(|d| DVec3::from(*d)).sum::<DVec3>() / n;
        // About the centroid the translation decouples (t = the mean displacement) and ω solves the
        // normal equations Σ (|r|² I − r rᵀ) ω = Σ r × (d − t), r = p − c.
        let (mut normal, mut rhs, mut spread) = (DMat3::ZERO, DVec3::ZERO, 0.0);
        for (p, d) in at.iter().zip(moved) {
            let r = DVec3::from(*p) - centre;
            let d = DVec3::from(*d) - mean;
            normal += DMat3::from_diagonal(DVec3::splat(r.length_squared())) - outer(r, r);
            rhs += r.cross(d);
            spread += r.length_squared();
        }
        normal += DMat3::from_diagonal(DVec3::splat(RIDGE * spread.max(f64::MIN_POSITIVE)));
        let rotation = if normal.determinant().abs() > 0.0 { normal.inverse() * rhs } else { DVec3::ZERO };
        RigidMotion { centre, translation: mean, rotation }
    }

    /// The displacement of point `p` per σ: t + ω × (p − c).
    pub fn displacement(&self, p: [f64; 3]) -> [f64; 3] {
        (self.translation + self.rotation.cross(DVec3::from(p) - self.centre)).to_array()
    }
}

fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}
