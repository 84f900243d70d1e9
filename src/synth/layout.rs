//! The synthetic speaker's 65 markers on a face-like surface (mm; x lateral, y frontal, z
//! vertical; origin near the upper incisors), each with its attachment to the jaw.

/// A marker of the layout.
#[derive(Clone, Debug)]
pub struct MarkerSpec {
    pub name: String,
    pub rest: [f64; 3],
    /// How much of the jaw's motion the skin here follows (0 = skull-fixed, 1 = rigidly on the jaw).
    pub jaw_weight: f64,
    /// How much the lip gestures move it (0..1).
    pub lip_weight: f64,
}

/// Depth of the face surface at (x, z): a rounded front that recedes toward the sides and chin.
pub fn surface_depth(x: f64, z: f64) -> f64 {
    let base = 82.0 - 0.011 * x * x;
    let chin = if z < -30.0 { -0.004 * (z + 30.0).powi(2) } else { 0.0 };
    let brow = if z > 40.0 { -0.006 * (z - 40.0).powi(2) } else { 0.0 };
    base + chin + brow
}

fn spec(name: String, x: f64, z: f64, jaw_weight: f64, lip_weight: f64, bump: f64) -> MarkerSpec {
    MarkerSpec { name, rest: [x, surface_depth(x, z) + bump, z], jaw_weight, lip_weight }
}

/// The jaw line E1–E13: a half-ellipse under the chin (half-width, and rise from the chin to its
/// ends at the jaw's angles), 112 mm across at the angles like an adult's bigonial width.
pub const JAW_HALF_WIDTH: f64 = 56.0;
pub const JAW_RISE: f64 = 38.0;

/// Mouth centre height and half-width.
pub const MOUTH_Z: f64 = -20.0;
pub const MOUTH_HALF_WIDTH: f64 = 25.0;

/// The 65-marker layout: forehead A1–A5, nose and cheekbones B1–B9 (B5 on the nose), upper-lip
/// row C1–C9, lip contour L1–L12 (L1, L7 corners; L2–L6 upper, L8–L12 lower), lower-lip row
/// D1–D9, cheeks G1–G4, jaw line E1–E13 (E7 on the chin), neck F1–F4.
pub fn layout() -> Vec<MarkerSpec> {
    let mut out = Vec::with_capacity(65);
    for (i, x) in [-40.0, -20.0, 0.0, 20.0, 40.0].into_iter().enumerate() {
        out.push(spec(format!("A{}", i + 1), x, 72.0, 0.0, 0.0, 0.0));
    }
    for (i, x) in [-62.0, -47.0, -32.0, -16.0, 0.0, 16.0, 32.0, 47.0, 62.0].into_iter().enumerate() {
        let bump = if i == 4 { 22.0 } else { 0.0 };
        let lip = if i == 4 { 0.0 } else { 0.03 };
        out.push(spec(format!("B{}", i + 1), x, 18.0, if i == 4 { 0.0 } else { 0.03 }, lip, bump));
    }
    for (i, x) in [-55.0f64, -42.0, -28.0, -14.0, 0.0, 14.0, 28.0, 42.0, 55.0].into_iter().enumerate() {
        let side = x.abs() / 55.0;
        out.push(spec(format!("C{}", i + 1), x, -4.0, 0.08 + 0.12 * side, 0.45 * (1.0 - side) + 0.1, 2.0));
    }
    // Lip contour: corners, then the upper lip left to right, then the lower lip right to left.
    let upper = [-17.0f64, -8.0, 0.0, 8.0, 17.0];
    out.push(spec("L1".into(), -MOUTH_HALF_WIDTH, MOUTH_Z, 0.45, 1.0, 3.0));
    for (i, x) in upper.into_iter().enumerate() {
        let z = MOUTH_Z + 6.0 * (1.0 - (x / MOUTH_HALF_WIDTH).powi(2));
        out.push(spec(format!("L{}", i + 2), x, z, 0.08, 1.0, 5.0));
    }
    out.push(spec("L7".into(), MOUTH_HALF_WIDTH, MOUTH_Z, 0.45, 1.0, 3.0));
    for (i, x) in upper.into_iter().rev().enumerate() {
        let z = MOUTH_Z - 6.5 * (1.0 - (x / MOUTH_HALF_WIDTH).powi(2));
        out.push(spec(format!("L{}", i + 8), x, z, 0.78 - 0.004 * x.abs(), 1.0, 4.0));
    }
    for (i, x) in [-55.0f64, -42.0, -28.0, -14.0, 0.0, 14.0, 28.0, 42.0, 55.0].into_iter().enumerate() {
        let side = x.abs() / 55.0;
        out.push(spec(format!("D{}", i + 1), x, -38.0, 0.85 - 0.35 * side, 0.4 * (1.0 - side), 1.0));
    }
    for (i, (x, z)) in [(-56.0, -22.0), (-50.0, 2.0), (50.0, 2.0), (56.0, -22.0)].into_iter().enumerate() {
        let jaw = if z < -10.0 { 0.5 } else { 0.25 };
        out.push(spec(format!("G{}", i + 1), x, z, jaw, 0.15, 0.0));
    }
    for i in 0..13 {
        let theta = (-80.0 + 160.0 * i as f64 / 12.0_f64).to_radians();
        let (x, z) = (JAW_HALF_WIDTH * theta.sin(), -62.0 + JAW_RISE * (1.0 - theta.cos()));
        // The chin (E5–E9) is on the bone; toward the ears the skin follows the jaw less.
        let side = ((theta.abs() - 27f64.to_radians()).max(0.0) / 53f64.to_radians()).min(1.0);
        let jaw = 1.0 - 0.45 * side * side;
        out.push(spec(format!("E{}", i + 1), x, z, jaw, 0.0, 0.0));
    }
    for (i, x) in [-30.0, -10.0, 10.0, 30.0].into_iter().enumerate() {
        let mut m = spec(format!("F{}", i + 1), x, -95.0, 0.3, 0.0, 0.0);
        m.rest[1] = 35.0 - 0.01 * x * x;
        out.push(m);
    }
    out
}

/// Skull-fixed markers to align on.
pub const REFERENCE: [&str; 6] = ["A1", "A2", "A3", "A4", "A5", "B5"];
/// Markers not analysed (they do not move with speech on the face).
pub const NECK: [&str; 4] = ["F1", "F2", "F3", "F4"];
/// The upper and lower lip's midline markers, whose distance says where the lips meet: the mesh
/// is built with them meeting, the speaker's mean posture has them apart.
pub const LIPS: [&str; 2] = ["L4", "L10"];
/// The chin marker that guides the jaw factors.
pub const JAW_MARKER: &str = "E7";
/// Chin markers for the jaw-proxy test.
pub const CHIN: [&str; 3] = ["E6", "E7", "E8"];
