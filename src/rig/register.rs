//! Similarity registration (Umeyama 1991): the model's millimetres onto the mesh's units.

use crate::prep::kabsch_3d;

/// x ↦ s R (x − from) + to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Similarity {
    /// s.
    pub scale: f64,
    /// R, row-major.
    pub rotation: [[f64; 3]; 3],
    /// The source centroid.
    pub from: [f64; 3],
    /// The target centroid.
    pub to: [f64; 3],
    /// RMS distance between the mapped source points and their targets (target units).
    pub rms_residual: f64,
}

impl Similarity {
    /// Maps a source point to the target.
    pub fn apply(&self, x: [f64; 3]) -> [f64; 3] {
        let d = [x[0] - self.from[0], x[1] - self.from[1], x[2] - self.from[2]];
        let v = self.apply_vector(d);
        [v[0] + self.to[0], v[1] + self.to[1], v[2] + self.to[2]]
    }

    /// A displacement: s R d.
    pub fn apply_vector(&self, d: [f64; 3]) -> [f64; 3] {
        let r = &self.rotation;
        [0, 1, 2].map(|i| self.scale * (r[i][0] * d[0] + r[i][1] * d[1] + r[i][2] * d[2]))
    }
}

/// The least-squares similarity taking `src` onto `dst`; `None` with fewer than 3 pairs or
/// collinear points. The rotation is Kabsch's (never a reflection); the scale is then
/// Σ (d − d̄)·R(s − s̄) / Σ |s − s̄|², which is Umeyama's tr(DS)/σ².
pub fn umeyama(src: &[[f64; 3]], dst: &[[f64; 3]]) -> Option<Similarity> {
    let rigid = kabsch_3d(src, dst)?;
    let (cs, cd) = (rigid.from, rigid.to);
    let (mut num, mut den) = (0.0, 0.0);
    for (s, d) in src.iter().zip(dst) {
        let rs = rigid.apply(*s);
        for a in 0..3 {
            num += (d[a] - cd[a]) * (rs[a] - cd[a]);
            den += (s[a] - cs[a]).powi(2);
        }
    }
    if den <= 0.0 || num <= 0.0 {
        return None;
    }
    let mut sim = Similarity { scale: num / den, rotation: rigid.rotation, from: cs, to: cd, rms_residual: 0.0 };
    let sq: f64 =
        src.iter().zip(dst).map(|(s, d)| (0..3).map(|a| (sim.apply(*s)[a] - d[a]).powi(2)).sum::<f64>()).sum();
    sim.rms_residual = (sq / src.len() as f64).sqrt();
    Some(sim)
}
