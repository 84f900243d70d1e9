//! How each vertex is carried besides the factors: the eyeballs turn about their centres, the
//! lids close over them and follow their pitch, and the head turns on the neck. The lids turn
//! about the eyeball's lateral axis through its centre, so at every closure they keep their
//! distance from it and the eyeball never shows through; the head's turn fades out down the neck
//! so the shoulders stay.
//!
//! A mesh whose lids are parts of their own (named `eyelids`) closes those alone; otherwise the
//! skin round each eye closes. The lid geometry is found from the mesh: seen from each eyeball's
//! centre, the skin's lowest elevation above the gaze line and its highest below it, per azimuth,
//! are the upper and lower lid margins. Closing turns the upper margin down to a fifth of the fissure's height above the
//! lower one, and the lower margin up to it; skin further from the margins turns less, fading out
//! toward the brow and the cheek.

use glam::{Mat4, Quat, Vec3};

use super::eyes::{self, Eye};
use super::{Look, Tissue, smoothstep};
use crate::anim::{Channels, channels};
use crate::gpu::{Carry, Pose};
use crate::rig::{Mesh, Part};

/// Where the closed lids meet, as a share of the fissure's height above the lower margin: the
/// upper lid does most of a blink.
const MEETING: f32 = 0.2;
/// How far round the eyeball (radians either side of straight ahead) the margins are sought.
const MAX_AZIMUTH: f32 = 1.4;
const BINS: usize = 36;
/// How far past the meeting line each shut lid turns (radians, 6°).
const PRESS: f32 = 0.1;
/// How much of the eye's pitch the lids follow at their margins (upper, lower): the upper lid
/// rises as the eye looks up and falls as it looks down, the lower lid follows less.
const FOLLOW: [f32; 2] = [0.6, 0.35];
/// How steeply the jaw's underside rises from the chin back to the neck (the mandible's lower
/// border is some 40° off the horizontal in profile; its tangent, a little less to spare the
/// throat).
const JAW_RISE: f32 = 0.8;

/// The carriage of every vertex and the point the head turns about.
#[derive(Clone, Debug)]
pub struct Carriage {
    /// How each vertex is carried.
    pub vertices: Vec<Carry>,
    /// The head's pivot, in the neck about the height of the earlobes (mesh units).
    pub pivot: Vec3,
    /// The eyes the lids and gaze slots refer to: slot 0 the head's left (+x), slot 1 its right.
    pub eyes: Vec<Eye>,
    /// Per eye, how far its front (cornea, iris) stands out of its sphere (mesh units), and the
    /// cosine of the angle from its forward within which it does: closing lids pass over it.
    pub corneas: Vec<(f32, f32)>,
}

/// How far the lids keep off the eyeball (mm): a hair's breadth.
const LID_CLEARANCE_MM: f32 = 0.45;

impl Carriage {
    /// The head's rigid motion for `channels` (mesh coordinates, `per_mm` mesh units to the mm):
    /// turned about the neck's pivot, then moved.
    pub fn head_motion(&self, channels: &Channels, per_mm: f32) -> Mat4 {
        let rotation = Quat::from_mat3(&channels.head_matrix().as_mat3());
        let shift = Vec3::from(channels.head_translation.map(|v| v as f32)) * per_mm;
        Mat4::from_translation(self.pivot + shift) * Mat4::from_quat(rotation) * Mat4::from_translation(-self.pivot)
    }

    /// Where the eyes, lids and head are for `channels`. The eyes look where the channels say,
    /// else at `camera` (a point in the world, moved by natural gaze) where given, else ahead
    /// (moved by natural gaze).
    pub fn pose(&self, channels: &Channels, per_mm: f32, camera: Option<Vec3>) -> Pose {
        let head = self.head_motion(channels, per_mm);
        let eyes = &self.eyes;
        let middle = eyes.iter().map(|e| e.centre).sum::<Vec3>() / eyes.len().max(1) as f32;
        let distance = (channels::GAZE_DISTANCE_MM as f32) * per_mm;
        let offset = channels.gaze_offset;
        let target = match (channels.gaze, camera) {
            (Some(angles), _) => Some(middle + channels::gaze_direction(angles).as_vec3() * distance),
            // The camera as the head sees it, moved by natural gaze.
            (None, Some(camera)) => {
                let camera = head.inverse().transform_point3(camera);
                Some(if offset == [0.0; 2] {
                    camera
                } else {
                    let to = (camera - middle).as_dvec3();
                    let aim = [to.x.atan2(to.z).to_degrees(), (to.y / to.length()).asin().to_degrees()];
                    let angles = [aim[0] + offset[0], aim[1] + offset[1]];
                    middle + channels::gaze_direction(angles).as_vec3() * to.length() as f32
                })
            }
            (None, None) if offset != [0.0; 2] => Some(middle + channels::gaze_direction(offset).as_vec3() * distance),
            (None, None) => None,
        };
        let mut pose = Pose { head, labiodental: channels.labiodental as f32, ..Pose::default() };
        for (slot, eye) in eyes.iter().enumerate() {
            let turn = target.map_or(Quat::IDENTITY, |t| eyes::turn(eye, t));
            pose.eyes[slot] =
                Mat4::from_translation(eye.centre) * Mat4::from_quat(turn) * Mat4::from_translation(-eye.centre);
            pose.centres[slot] = eye.centre;
            pose.blink[slot] = channels.blink[slot] as f32;
            let looking = turn * eye.forward;
            pose.pitch[slot] = looking.y.asin() - eye.forward.y.asin();
            let (bulge, edge) = self.corneas[slot];
            pose.clear_radius[slot] = eye.radius + LID_CLEARANCE_MM * per_mm;
            pose.cornea[slot] = (bulge, edge, looking);
        }
        pose
    }

    /// Where vertex `v`, at `p` after the factors (and the labiodental contact), is carried by
    /// `pose`: the deformation pass's last step on the CPU, for exports that bake it.
    pub fn carry(&self, v: usize, p: Vec3, pose: &Pose) -> Vec3 {
        let c = self.vertices[v];
        let slot = (c.eye & 0xff) as usize;
        let mut q = p;
        if slot == 1 || slot == 2 {
            let i = slot - 1;
            if c.eye & LID != 0 {
                let a = pose.blink[i] * c.lid + pose.pitch[i] * c.follow;
                let d = q - pose.centres[i];
                let (s, co) = a.sin_cos();
                let mut turned = Vec3::new(d.x, d.y * co - d.z * s, d.y * s + d.z * co);
                // A lid passing over the cornea rides over it (the square root keeps the rise
                // above the cornea's profile, which is steepest at its edge).
                let r = turned.length();
                let (bulge, edge, looking) = pose.cornea[i];
                let facing = turned.dot(looking) / r.max(1e-6);
                let clear = pose.clear_radius[i] + bulge * smoothstep(edge, 1.0, facing).sqrt();
                if r < clear && r > 0.0 {
                    turned *= clear / r;
                }
                q = pose.centres[i] + turned;
            } else {
                q = pose.eyes[i].transform_point3(q);
            }
        }
        q.lerp(pose.head.transform_point3(q), c.head)
    }
}

/// The carriage of `mesh`'s vertices for its `eyes` (at most two are turned; the left first).
/// `face_centre` and `face_radius` place the pivot when there are not two eyes to scale by.
pub fn carriage(mesh: &Mesh, look: &Look, eyes: &[Eye], face_centre: Vec3, face_radius: f32) -> Carriage {
    let mut eyes: Vec<Eye> = eyes.to_vec();
    eyes.sort_by(|a, b| b.centre.x.total_cmp(&a.centre.x));
    eyes.truncate(2);
    let n = mesh.vertex_count();
    let mut vertices = vec![Carry::default(); n];
    let tissue_of = look.vertex_tissues(mesh);
    // Lashes turn with their lid, whatever their tissue.
    let lash = part_vertices(mesh, |p| super::is_lash(&p.material) || super::is_lash(&p.name));
    // A mesh that models its lids as parts of their own closes those alone; the skin round them
    // stays, so no crossing of the two moves over the eye.
    let lid_parts =
        Some(part_vertices(mesh, |p| p.name.to_lowercase().contains("eyelid"))).filter(|of| of.contains(&true));
    for (slot, eye) in eyes.iter().enumerate() {
        for &v in &eye.vertices {
            vertices[v as usize].eye = slot as u32 + 1;
        }
    }
    for (slot, eye) in eyes.iter().enumerate() {
        let Some(margins) = Margins::find(mesh, &tissue_of, &vertices, eye) else { continue };
        for (v, carry) in vertices.iter_mut().enumerate() {
            if carry.eye != 0 || matches!(tissue_of[v], Tissue::Teeth | Tissue::Gums | Tissue::Mouth) {
                continue;
            }
            if let Some(lids) = &lid_parts
                && !lids[v]
                && !lash[v]
            {
                continue;
            }
            let d = Vec3::from(mesh.positions[v]) - eye.centre;
            if let Some((lid, follow)) = margins.lid(d, eye.radius, lash[v]) {
                *carry = Carry { eye: LID | (slot as u32 + 1), lid, follow, ..*carry };
            }
        }
    }
    // The pivot: about 0.9 of the eyes' spacing below them and 1.3 behind (the occipital
    // condyles sit near the earlobes' height, some 75 mm behind the eyes of a 63 mm spacing).
    let (middle, spacing) = match eyes.as_slice() {
        [a, b] => ((a.centre + b.centre) / 2.0, a.centre.distance(b.centre)),
        _ => (face_centre, 0.7 * face_radius),
    };
    let pivot = middle + Vec3::new(0.0, -0.9 * spacing, -1.3 * spacing);
    // The turn fades out down the neck. In front of the pivot the fade's level rises forward
    // along the jaw's underside, so the chin and the jaw turn whole with the skull while the
    // throat below them follows less.
    // A mesh cut off at the neck keeps its cut where it is.
    let (bottom, top) = (pivot.y - 1.4 * spacing, pivot.y - 0.2 * spacing);
    let cut = mesh.positions.iter().map(|p| p[1]).fold(f32::MAX, f32::min);
    for (carry, p) in vertices.iter_mut().zip(&mesh.positions) {
        let level = p[1] + JAW_RISE * (p[2] - pivot.z).max(0.0);
        carry.head = smoothstep(bottom, top, level) * smoothstep(cut, cut + 0.3 * spacing, p[1]);
    }
    let corneas = eyes.iter().map(|eye| cornea(mesh, eye)).collect();
    Carriage { vertices, pivot, eyes, corneas }
}

/// How far `eye`'s vertices stand out of its sphere at most, and the cosine of the widest angle
/// from its forward at which they stand out by a tenth of that.
fn cornea(mesh: &Mesh, eye: &Eye) -> (f32, f32) {
    let out = |v: u32| {
        let d = Vec3::from(mesh.positions[v as usize]) - eye.centre;
        (d.length() - eye.radius, d.normalize_or_zero().dot(eye.forward))
    };
    let bulge = eye.vertices.iter().map(|&v| out(v).0).fold(0.0, f32::max);
    let edge = eye.vertices.iter().map(|&v| out(v)).filter(|o| o.0 > 0.1 * bulge).map(|o| o.1).fold(1.0, f32::min);
    (bulge, edge.min(0.999))
}

/// The vertices of the parts that `is` picks.
fn part_vertices(mesh: &Mesh, is: impl Fn(&Part) -> bool) -> Vec<bool> {
    let mut of = vec![false; mesh.vertex_count()];
    for part in mesh.parts.iter().filter(|p| is(p)) {
        for t in &mesh.triangles[part.first..part.first + part.count] {
            for &v in t {
                of[v as usize] = true;
            }
        }
    }
    of
}

/// Marks a lid vertex's `Carry::eye` (its eye's slot + 1 in the low bits).
pub const LID: u32 = 0x100;

/// An eye's lid margins: per azimuth bin, the elevation (radians, from the eye's centre) of the
/// upper and the lower margin.
struct Margins {
    upper: [f32; BINS],
    lower: [f32; BINS],
}

fn angles(d: Vec3) -> (f32, f32) {
    (d.x.atan2(d.z), d.y.atan2(d.x.hypot(d.z)))
}

impl Margins {
    fn find(mesh: &Mesh, tissue_of: &[Tissue], carried: &[Carry], eye: &Eye) -> Option<Margins> {
        let (mut upper, mut lower) = ([f32::NAN; BINS], [f32::NAN; BINS]);
        for (v, p) in mesh.positions.iter().enumerate() {
            if carried[v].eye != 0 || tissue_of[v] != Tissue::Skin {
                continue;
            }
            let d = Vec3::from(*p) - eye.centre;
            let r = d.length();
            if !(0.98 * eye.radius..1.4 * eye.radius).contains(&r) || d.z <= 0.0 {
                continue;
            }
            let (azimuth, elevation) = angles(d);
            let Some(b) = bin(azimuth) else { continue };
            if elevation >= 0.0 {
                upper[b] = if upper[b].is_nan() { elevation } else { upper[b].min(elevation) };
            } else {
                lower[b] = if lower[b].is_nan() { elevation } else { lower[b].max(elevation) };
            }
        }
        let found = upper.iter().zip(&lower).filter(|(u, l)| u.is_finite() && l.is_finite() && *u - *l > 0.05).count();
        if found < 3 {
            return None;
        }
        fill_gaps(&mut upper);
        fill_gaps(&mut lower);
        // A bin that caught no vertex on the rim itself sits above (or below) it: each margin
        // is its neighbours' extreme, then smoothed.
        Some(Margins { upper: smooth(extreme(&upper, f32::min)), lower: smooth(extreme(&lower, f32::max)) })
    }

    /// The margins at `azimuth`, interpolated between bins (held past the last ones).
    fn at(&self, azimuth: f32) -> (f32, f32) {
        let x = ((azimuth + MAX_AZIMUTH) / (2.0 * MAX_AZIMUTH) * BINS as f32 - 0.5).clamp(0.0, (BINS - 1) as f32);
        let (i, s) = (x.floor() as usize, x.fract());
        let j = (i + 1).min(BINS - 1);
        (self.upper[i] + s * (self.upper[j] - self.upper[i]), self.lower[i] + s * (self.lower[j] - self.lower[i]))
    }

    /// A vertex at `d` from the eye's centre: how far it turns down as the lids shut (radians;
    /// negative turns up) and per radian of the eye's pitch, or None where it stays.
    fn lid(&self, d: Vec3, radius: f32, lash: bool) -> Option<(f32, f32)> {
        let r = d.length();
        if r > 2.2 * radius || d.z < -0.2 * radius {
            return None;
        }
        let (azimuth, elevation) = angles(d);
        if azimuth.abs() > MAX_AZIMUTH {
            return None;
        }
        let (upper, lower) = self.at(azimuth);
        let gap = (upper - lower).max(0.0);
        let meet = lower + MEETING * gap;
        // Shut lids press a little past each other: meeting exactly, the rims left a line of the
        // eyeball showing between them.
        let (meet_up, meet_low) = (meet - PRESS, meet + PRESS);
        // Lashes turn with the margin they grow from, however far they reach.
        let reach = if lash { 1.0 } else { 1.0 - smoothstep(1.25 * radius, 1.6 * radius, r) };
        let deg = f32::to_radians;
        let (lid, follow) = if elevation >= upper {
            let w = 1.0 - smoothstep(deg(10.0), deg(35.0), elevation - upper);
            ((upper - meet_up) * w, -FOLLOW[0] * w)
        } else if elevation <= lower {
            let w = 1.0 - smoothstep(deg(8.0), deg(35.0), lower - elevation);
            ((lower - meet_low) * w, -FOLLOW[1] * w)
        } else {
            let s = (elevation - lower) / gap.max(1e-6);
            (elevation - meet, -(FOLLOW[1] + s * (FOLLOW[0] - FOLLOW[1])))
        };
        // A turn about the lateral axis moves a point at azimuth φ by cos φ of its angle in
        // elevation: toward the corners the lids turn further, so that they meet there too.
        let lid = lid / azimuth.cos().max(0.35);
        (lid * reach != 0.0 || follow * reach != 0.0).then_some((lid * reach, follow * reach))
    }
}

fn bin(azimuth: f32) -> Option<usize> {
    let b = ((azimuth + MAX_AZIMUTH) / (2.0 * MAX_AZIMUTH) * BINS as f32).floor();
    (0.0..BINS as f32).contains(&b).then_some(b as usize)
}

/// Each bin's and its two neighbours' extreme by `pick`.
fn extreme(values: &[f32; BINS], pick: fn(f32, f32) -> f32) -> [f32; BINS] {
    std::array::from_fn(|i| values[i.saturating_sub(1)..(i + 2).min(BINS)].iter().copied().fold(values[i], pick))
}

/// A 1-2-1 running mean (the ends held).
fn smooth(values: [f32; BINS]) -> [f32; BINS] {
    std::array::from_fn(|i| {
        let (a, b) = (values[i.saturating_sub(1)], values[(i + 1).min(BINS - 1)]);
        (a + 2.0 * values[i] + b) / 4.0
    })
}

/// Empty bins are interpolated between their nearest filled neighbours (held past the ends).
fn fill_gaps(values: &mut [f32; BINS]) {
    let filled: Vec<usize> = (0..BINS).filter(|&i| values[i].is_finite()).collect();
    for i in 0..BINS {
        if values[i].is_finite() {
            continue;
        }
        let before = filled.iter().rev().find(|&&j| j < i);
        let after = filled.iter().find(|&&j| j > i);
        values[i] = match (before, after) {
            (Some(&a), Some(&b)) => values[a] + (values[b] - values[a]) * (i - a) as f32 / (b - a) as f32,
            (Some(&a), None) => values[a],
            (None, Some(&b)) => values[b],
            (None, None) => 0.0,
        };
    }
}
