//! The eyes as balls that turn in their sockets, so that a face can look at whoever sees it: a
//! head whose eyes stare straight ahead looks past every viewer but one in front. Each eyeball
//! (a sclera part's connected piece, with the irises nearest it) turns rigidly about the centre of
//! the sphere that best fits it; lids, lashes and skin stay where they are.

use glam::{Quat, Vec3};

use super::{Look, Tissue, tissue_pieces};
use crate::rig::Mesh;

/// How far the eyes turn from straight ahead (radians, about 29°): comfortable gaze stays within
/// about 30°, and the lids were modelled round eyes near straight ahead.
pub const MAX_TURN: f32 = 0.5;

/// Where the eyes look.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Gaze {
    /// Straight ahead, as the mesh was modelled.
    #[default]
    Ahead,
    /// At the camera (turning at most 29°), both eyes converging on it.
    Camera,
}

/// One eyeball: the centre it turns about and its radius, the direction it looks as modelled, its
/// vertices.
#[derive(Clone, Debug, PartialEq)]
pub struct Eye {
    /// The fitted sphere's centre (mesh coordinates).
    pub centre: Vec3,
    /// Its radius (mesh units).
    pub radius: f32,
    /// Where the eye looks as modelled (a unit vector).
    pub forward: Vec3,
    /// The eyeball's and its iris's vertices.
    pub vertices: Vec<u32>,
}

/// The mesh's eyeballs, from the parts `look` calls sclera and iris.
pub fn eyes(mesh: &Mesh, look: &Look) -> Vec<Eye> {
    let pieces = |tissue: Tissue| tissue_pieces(mesh, &look.parts, &look.tissues, tissue);
    let p = |v: u32| Vec3::from(mesh.positions[v as usize]);
    let mut eyes: Vec<Eye> = pieces(Tissue::Sclera)
        .into_iter()
        .filter_map(|vertices| {
            let (centre, radius) = sphere_fit(&vertices.iter().map(|&v| p(v)).collect::<Vec<_>>())?;
            Some(Eye { centre, radius, forward: Vec3::Z, vertices })
        })
        .collect();
    if eyes.is_empty() {
        return eyes;
    }
    for iris in pieces(Tissue::Iris) {
        let centroid = iris.iter().map(|&v| p(v)).sum::<Vec3>() / iris.len().max(1) as f32;
        let nearest = (0..eyes.len())
            .min_by(|&a, &b| eyes[a].centre.distance(centroid).total_cmp(&eyes[b].centre.distance(centroid)))
            .expect("eyes is not empty");
        let eye = &mut eyes[nearest];
        // The iris sits in front of the centre; an iris drawn as a whole shell (ICT's) says little,
        // and the head's own forward (+z, as every view assumes) stands in.
        let ahead = centroid - eye.centre;
        if ahead.length() > 0.2 * eye.radius && ahead.z > 0.0 {
            eye.forward = ahead.normalize();
        }
        eye.vertices.extend(iris);
    }
    eyes
}

/// The centre and radius of the sphere nearest `points` in the algebraic sense (|p|² = 2c·p + k,
/// least squares), or None for fewer than four points or a flat set.
pub(super) fn sphere_fit(points: &[Vec3]) -> Option<(Vec3, f32)> {
    if points.len() < 4 {
        return None;
    }
    // Centred on the mean for conditioning.
    let mean = points.iter().copied().sum::<Vec3>() / points.len() as f32;
    let (mut a, mut b) = (glam::DMat4::ZERO, glam::DVec4::ZERO);
    for q in points {
        let d = (*q - mean).as_dvec3();
        let row = glam::DVec4::new(2.0 * d.x, 2.0 * d.y, 2.0 * d.z, 1.0);
        a += glam::DMat4::from_cols(row * row.x, row * row.y, row * row.z, row * row.w);
        b += row * d.length_squared();
    }
    if a.determinant().abs() < 1e-12 {
        return None;
    }
    let x = a.inverse() * b;
    let centre = glam::DVec3::new(x.x, x.y, x.z);
    let radius = (x.w + centre.length_squared()).max(0.0).sqrt();
    Some(((centre.as_vec3()) + mean, radius as f32))
}

/// The rotation that turns an eye looking along `forward` toward `target`, at most [`MAX_TURN`].
pub fn turn(eye: &Eye, target: Vec3) -> Quat {
    let to = (target - eye.centre).normalize_or(eye.forward);
    let full = Quat::from_rotation_arc(eye.forward, to);
    let angle = eye.forward.angle_between(to);
    if angle <= MAX_TURN { full } else { Quat::IDENTITY.slerp(full, MAX_TURN / angle) }
}

/// `rest` with every eye turned toward `target`.
pub fn aimed(eyes: &[Eye], rest: &[[f32; 3]], target: Vec3) -> Vec<[f32; 3]> {
    let mut out = rest.to_vec();
    for eye in eyes {
        let q = turn(eye, target);
        for &v in &eye.vertices {
            let p = Vec3::from(rest[v as usize]);
            out[v as usize] = (eye.centre + q * (p - eye.centre)).to_array();
        }
    }
    out
}
