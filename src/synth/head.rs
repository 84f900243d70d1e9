//! The default head's skin as one closed surface: a loop of vertices around a vertical axis at each
//! height, from the crown to the neck's end. Each point lies where a horizontal ray from the axis
//! leaves the head, the head being the face's height field (the features, the mouth slit) blended
//! smoothly into a skull ellipsoid and a neck, so the face keeps its shape while the cranium, the
//! back of the head and the neck close it. Rows keep fewer columns where less detail is needed
//! and neighbouring rows are stitched by a merge walk, so no triangle edge ends mid-edge.

use std::f64::consts::PI;

/// The vertical axis the rows loop around (x = 0, z = AXIS_Z).
pub const AXIS_Z: f64 = -5.0;
/// The skull: an ellipsoid (centre y and z; semi-axes x, y and z behind the centre): 148 mm wide,
/// its back 190 mm behind the brow, its top 112 mm above the eyes' level. In front it recedes
/// behind the face (eye sockets, cheeks) and comes forward only above the brow, where it forms
/// the top of the forehead.
const SKULL_CENTRE: [f64; 2] = [40.0, -14.0];
const SKULL_AXES: [f64; 3] = [74.0, 112.0, 90.0];
/// The skull's front semi-axis: behind the face below `SKULL_FRONT_Y[0]`, the crown's above
/// `SKULL_FRONT_Y[1]`.
const SKULL_FRONT: [f64; 2] = [50.0, 84.0];
const SKULL_FRONT_Y: [f64; 2] = [70.0, 112.0];
/// How far round the face reaches (radians from the front) on the face and on the crown.
const FACE_REACH: [f64; 2] = [1.66, 1.2];
/// The neck: an elliptic cylinder (centre z, semi-axes x and z), below the occiput.
const NECK: [f64; 3] = [-30.0, 55.0, 50.0];
/// How far the neck leans forward below the jaw, as a neck does toward the chest (mm of z per mm
/// down).
const NECK_LEAN: f64 = 0.2;
/// How much narrower the skull is below the ears, where it gives way to the jaw.
const SKULL_NARROWING: f64 = 0.15;
/// The shoulders and upper chest, a bust cut below the frame. Each height's section is an ellipse
/// between the chest's front and the back: its half-width follows the shoulders' line, which
/// leaves the neck's axis at `SHOULDER_Y` and falls outward at `TRAPEZIUS_SLOPE` until it rounds
/// (over `DELTOID_ROUND`) into the arms' side at the bideltoid half-width, the arms hanging a
/// little inward below; front and back grow from the neck's to the chest's and the upper back's
/// by the armpits. From adult anthropometry (ANSUR II, means of men and women): bideltoid
/// breadth ~ 430 mm, the acromion ~ 310 mm below the vertex, chest depth ~ 240 mm, the
/// trapezius' upper border some 20° below the horizontal.
const SHOULDER_Y: f64 = -102.0;
const TRAPEZIUS_SLOPE: f64 = 0.36;
const DELTOID_ROUND: f64 = 90.0;
const BIDELTOID_HALF: f64 = 215.0;
/// How far the arms' outline comes inward per mm down below the shoulders.
const ARM_INWARD: f64 = 0.08;
/// The chest's front and the upper back (z) at the neck's base and by the armpits.
const CHEST_FRONT: [f64; 2] = [15.0, 82.0];
const UPPER_BACK: [f64; 2] = [-80.0, -150.0];
const ARMPIT_Y: f64 = -250.0;
/// Blend widths (mm) of the face into the skull, of the head into the neck, of the neck into the
/// shoulders (the trapezius' sweep).
const FACE_BLEND: f64 = 14.0;
const NECK_BLEND: f64 = 18.0;
const TORSO_BLEND: f64 = 45.0;

/// Cubic smooth maximum: exactly the larger where they differ by more than `k`, and continuous in
/// curvature where the blend begins (the quadratic one's curvature jumps there, which shading
/// shows as a line along the seam).
pub(super) fn smax(a: f64, b: f64, k: f64) -> f64 {
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.max(b) + h * h * h * k / 6.0
}

/// Polynomial smooth minimum, the mirror of [`smax`].
fn smin(a: f64, b: f64, k: f64) -> f64 {
    -smax(-a, -b, k)
}

/// 0 below `a`, 1 above `b`, smooth in between.
pub(super) fn smoothstep(a: f64, b: f64, t: f64) -> f64 {
    let s = ((t - a) / (b - a)).clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

/// A step continuous in curvature at both ends (6s⁵ − 15s⁴ + 10s³): the face fades into the skull
/// through it, since a plain smoothstep's curvature jump drew a line down the jaw's side.
pub(super) fn smootherstep(a: f64, b: f64, t: f64) -> f64 {
    let s = ((t - a) / (b - a)).clamp(0.0, 1.0);
    s * s * s * (s * (6.0 * s - 15.0) + 10.0)
}

/// Distance from the axis along azimuth `u` (0 = forward, +x at π/2) to an axis-aligned ellipse
/// (half-widths `ax`, `az`, centred at z = `cz`) in the row's plane; 0 if the ray misses it.
fn ellipse_radius(u: f64, ax: f64, az: f64, cz: f64) -> f64 {
    if ax <= 0.0 || az <= 0.0 {
        return 0.0;
    }
    let (s, c) = u.sin_cos();
    let dz = AXIS_Z - cz;
    // (R s / ax)² + ((dz + R c) / az)² = 1, the larger root.
    let a = (s / ax).powi(2) + (c / az).powi(2);
    let b = 2.0 * dz * c / (az * az);
    let cc = (dz / az).powi(2) - 1.0;
    let disc = b * b - 4.0 * a * cc;
    if disc < 0.0 { 0.0 } else { ((-b + disc.sqrt()) / (2.0 * a)).max(0.0) }
}

fn skull_radius(u: f64, y: f64) -> f64 {
    // A fuller vault than an ellipse's above the centre (a superellipse of power 2.5).
    let t = ((y - SKULL_CENTRE[0]) / SKULL_AXES[1]).clamp(-1.0, 1.0);
    let s = if t > 0.0 { (1.0 - t.powf(2.5)).powf(0.4) } else { (1.0 - t * t).sqrt() };
    let front = SKULL_FRONT[0] + (SKULL_FRONT[1] - SKULL_FRONT[0]) * smoothstep(SKULL_FRONT_Y[0], SKULL_FRONT_Y[1], y);
    // Two half-ellipses sharing the widest section: the front one where the ray meets z ≥ centre.
    let ax = SKULL_AXES[0] * s * (1.0 - SKULL_NARROWING * smoothstep(0.0, -45.0, y));
    let r = ellipse_radius(u, ax, front * s, SKULL_CENTRE[1]);
    if AXIS_Z + r * u.cos() >= SKULL_CENTRE[1] { r } else { ellipse_radius(u, ax, SKULL_AXES[2] * s, SKULL_CENTRE[1]) }
}

/// The neck, present below the eyes only (so it cannot poke out of the crown). It grows in well
/// inside the skull, so where it meets the skull's surface at the nape it is already whole
/// (growing in there drew a ring round the nape).
fn neck_radius(u: f64, y: f64) -> f64 {
    ellipse_radius(u, NECK[1], NECK[2], neck_centre(y)) * smootherstep(50.0, 5.0, y)
}

/// The shoulders and chest below the neck (see [`SHOULDER_Y`]); 0 above the shoulders.
fn torso_radius(u: f64, y: f64) -> f64 {
    if y >= SHOULDER_Y {
        return 0.0;
    }
    let side = BIDELTOID_HALF - ARM_INWARD * (-150.0 - y).max(0.0);
    let half_width = smin((SHOULDER_Y - y) / TRAPEZIUS_SLOPE, side, DELTOID_ROUND);
    let t = smootherstep(SHOULDER_Y - 20.0, ARMPIT_Y, y);
    let front = CHEST_FRONT[0] + (CHEST_FRONT[1] - CHEST_FRONT[0]) * t;
    let back = UPPER_BACK[0] + (UPPER_BACK[1] - UPPER_BACK[0]) * t.sqrt();
    ellipse_radius(u, half_width, (front - back) / 2.0, (front + back) / 2.0)
}

/// The neck's centre (z) at height `y`.
pub fn neck_centre(y: f64) -> f64 {
    // The lean eases in over 40 mm (a kink drew a line round the neck).
    let d = (-70.0 - y).max(0.0);
    NECK[0] + NECK_LEAN * if d < 40.0 { d * d / 80.0 } else { d - 20.0 }
}

/// Where the ray leaves the face's height field `depth` (first exit from the axis), or far away
/// if it never does (rays toward the back).
fn face_radius(u: f64, y: f64, depth: &impl Fn(f64, f64) -> f64) -> f64 {
    const FAR: f64 = 400.0;
    let (s, c) = u.sin_cos();
    let outside = |r: f64| AXIS_Z + r * c > depth(r * s, y);
    let step = 3.0;
    let mut r = 0.0;
    while !outside(r + step) {
        r += step;
        if r > FAR {
            return FAR;
        }
    }
    let (mut lo, mut hi) = (r, r + step);
    for _ in 0..28 {
        let mid = (lo + hi) / 2.0;
        if outside(mid) { hi = mid } else { lo = mid }
    }
    (lo + hi) / 2.0
}

/// The head's radius at azimuth `u` and height `y`: the face where it stands out, held to the
/// skull toward the sides and the back, blended into the neck below.
pub fn radius(u: f64, y: f64, depth: &impl Fn(f64, f64) -> f64) -> f64 {
    let skull = skull_radius(u, y);
    // The face fades into the skull round the sides (less far round on the crown), so neither its
    // edge nor the skull's shows as a crease.
    let reach = FACE_REACH[0] + (FACE_REACH[1] - FACE_REACH[0]) * smoothstep(50.0, 120.0, y);
    // Below the chin the neck takes over from the face, above the brow the vault.
    let weight = (1.0 - smootherstep(reach - 0.7, reach + 0.2, u.abs()))
        * (1.0 - smootherstep(-76.0, -102.0, y))
        * (1.0 - smoothstep(95.0, 125.0, y));
    // Rays that never leave the height field (toward the back) are held near the skull; the hold
    // is a smooth minimum set far enough out that the chin, which stands well beyond the skull's
    // lowest sections, never meets it (a hard clamp there showed as a crease round the chin).
    let face = skull + weight * (smin(face_radius(u, y, depth), skull + 110.0, 20.0) - skull);
    let head = smax(skull, face, FACE_BLEND);
    smax(smax(head, neck_radius(u, y), NECK_BLEND), torso_radius(u, y), TORSO_BLEND)
}

pub fn point(u: f64, y: f64, r: f64) -> [f64; 3] {
    [r * u.sin(), y, AXIS_Z + r * u.cos()]
}

/// One of the finest columns: its azimuth, the spacing of its region (rad) and its index there.
#[derive(Clone, Copy, Debug)]
pub struct Column {
    pub u: f64,
    step: f64,
    local: usize,
}

/// The finest columns, one loop from -π: `steps[0]` apart within `|u| < front`, `steps[1]` apart
/// to `|u| < side`, `steps[2]` apart behind (radians).
pub fn columns(front: f64, side: f64, steps: [f64; 3]) -> Vec<Column> {
    let cuts = [-PI, -side, -front, front, side, PI];
    let step_of = [steps[2], steps[1], steps[0], steps[1], steps[2]];
    let mut out = Vec::new();
    for (w, step) in cuts.windows(2).zip(step_of) {
        let n = ((w[1] - w[0]) / step).ceil().max(1.0) as usize;
        let step = (w[1] - w[0]) / n as f64;
        out.extend((0..n).map(|k| Column { u: w[0] + step * k as f64, step, local: k }));
    }
    out
}

/// Whether a row keeps `column`: every `stride`-th column of each region, the stride the largest
/// power of two that keeps the spacing on a loop of radius `r` within `spacing` mm. Column 0
/// (straight back) is in every row, where the loops start.
pub fn keeps(column: &Column, r: f64, spacing: f64) -> bool {
    let mut stride = 1usize;
    while column.step * r * (stride * 2) as f64 <= spacing * 1.01 {
        stride *= 2;
    }
    column.local.is_multiple_of(stride)
}

/// Triangles between two rows, each a closed loop of (column, vertex) in column order over the
/// same `n` finest columns, both starting at column 0: a merge walk that advances the row whose
/// next column comes first, so rows of different density meet without cracks. The winding is the
/// grid's: (upper i, upper i+1, lower i+1), (upper i, lower i+1, lower i).
pub fn stitch(upper: &[(usize, u32)], lower: &[(usize, u32)], n: usize, out: &mut Vec<[u32; 3]>) {
    // Column of the k-th vertex, the loop's start counted again at its end (column n).
    let col = |row: &[(usize, u32)], k: usize| if k < row.len() { row[k].0 } else { n };
    let vtx = |row: &[(usize, u32)], k: usize| row[k % row.len()].1;
    let (mut a, mut b) = (0usize, 0usize);
    while a < upper.len() || b < lower.len() {
        let next_a = if a < upper.len() { col(upper, a + 1) } else { usize::MAX };
        let next_b = if b < lower.len() { col(lower, b + 1) } else { usize::MAX };
        if next_a < next_b {
            out.push([vtx(upper, a), vtx(upper, a + 1), vtx(lower, b)]);
            a += 1;
        } else if next_b < next_a {
            out.push([vtx(upper, a), vtx(lower, b + 1), vtx(lower, b)]);
            b += 1;
        } else {
            out.push([vtx(upper, a), vtx(upper, a + 1), vtx(lower, b + 1)]);
            out.push([vtx(upper, a), vtx(lower, b + 1), vtx(lower, b)]);
            a += 1;
            b += 1;
        }
    }
}

/// The triangles closing a row onto one vertex (the crown's top, the neck's end).
pub fn fan(row: &[(usize, u32)], centre: u32, top: bool, out: &mut Vec<[u32; 3]>) {
    for k in 0..row.len() {
        let (p, q) = (row[k].1, row[(k + 1) % row.len()].1);
        out.push(if top { [centre, q, p] } else { [p, q, centre] });
    }
}

/// Heights of the crown's rows above `from`, evenly spaced along the skull's meridian (about
/// `step` mm apart), highest first, short of the apex (which a fan closes).
pub fn crown_rows(from: f64, step: f64) -> Vec<f64> {
    let theta0 = ((from - SKULL_CENTRE[0]) / SKULL_AXES[1]).clamp(0.0, 1.0).powf(1.25).acos();
    let arc = theta0 * (SKULL_AXES[0] + SKULL_AXES[2]) / 2.0;
    let n = (arc / step).ceil().max(2.0) as usize;
    // Evenly spaced in angle on the vault's superellipse (t = cos^(0.8) of the angle).
    (1..n).map(|k| SKULL_CENTRE[0] + SKULL_AXES[1] * (theta0 * k as f64 / n as f64).cos().powf(0.8)).collect()
}

/// The skull's centre.
pub fn skull_centre() -> [f64; 3] {
    [0.0, SKULL_CENTRE[0], SKULL_CENTRE[1]]
}

/// The crown's top: the skull's apex.
pub fn apex() -> [f64; 3] {
    [0.0, SKULL_CENTRE[0] + SKULL_AXES[1], SKULL_CENTRE[1]]
}
