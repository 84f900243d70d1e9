//! glTF 2.0 export of the driven face. The model is linear (every vertex is `rest + Σ f_k B[v][k]`),
//! so the face is exactly a glTF mesh with one morph target per factor, its weight the factor's
//! value in σ, and a track is exactly a weights animation (see `animation`): every engine plays
//! the face as facefactor deforms it, without facefactor.
//!
//! Layout: one node, one mesh, one primitive per drawn part with its own vertices (metres, +y up,
//! +z forward), normals, the look's albedo times its baked occlusion as `COLOR_0` (linear: glTF has
//! no per-vertex occlusion, and without it an open mouth's inside is lit like the lips), UVs where
//! there is a texture, and one material per mesh material. Targets of a part that a factor leaves still hold no data (one
//! sparse zero); targets that move few of a part's vertices are sparse when that is smaller.
//!
//! Where the face's carriage is given, the rest of what facefactor draws travels too: each eye's
//! blink is one more morph target (`blink_l`, `blink_r`: the lids at a full blink), and the mesh is
//! skinned to four joints, so the head's and the eyes' channels are joints' TRS animations. A lid
//! turns on an arc about its eyeball where a target moves it on a straight line, which at half
//! closure would cut into the eyeball by a millimetre: each blink has a second target, `_arc`, the
//! arc's bulge at half closure, weighted 4w(1 − w) by the animation (exact at w = 0, ½ and 1). The
//! compute shader blends each vertex between staying and following the head by its weight h, and
//! turns an eyeball rigidly about its centre: that is exactly linear blend skinning with a still
//! `body` joint (weight 1 − h) and a `head` joint (weight h) turning about the neck's pivot, and
//! eye joints (`eye_l`, `eye_r`) under the head turning about the eyeballs' centres. glTF applies
//! morph targets before the skin, as the shader does its factors before the carriage.

#![warn(missing_docs)]

pub mod animation;
mod glb;
pub mod web;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use gltf::json::{self, validation::Checked::Valid, validation::USize64};
use serde_json::json;

use crate::anim::Channels;
use crate::appearance::Look;
use crate::appearance::carriage::Carriage;
use crate::appearance::eyes;
use crate::gpu::{Blending, Pattern};
use crate::rig::{FaceBasis, Mesh, Units, welded_normals};

pub use animation::{Animation, JointsAnimation, Sampling, WeightsAnimation};
pub use glb::write;

/// Displacements below this (metres per σ) are no displacement: far from the mouth the skinning's
/// weights fade to numerical noise. With |f| ≤ 5σ on five factors it moves a vertex < 0.3 µm.
const STILL_M: f32 = 1e-8;
/// Normal changes below this (per σ) are none.
const STILL_NORMAL: f32 = 1e-6;

/// What can go wrong writing an export.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// An output path that is neither `.glb` nor `.gltf`.
    #[error("{0}: the output must end in .glb or .gltf")]
    Extension(PathBuf),
    /// `--parts` names a part the mesh does not have.
    #[error("no part of the mesh is named {wanted} (it has {available})")]
    NoPart {
        /// The name asked for.
        wanted: String,
        /// The mesh's parts, comma-separated.
        available: String,
    },
    /// A file that cannot be written.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why it cannot be written.
        error: std::io::Error,
    },
    /// A texture that cannot be encoded as PNG.
    #[error("encoding a texture: {0}")]
    Texture(#[from] image::ImageError),
}

/// The driven face: the rig's mesh, its look and the model's basis on it.
pub struct Face<'a> {
    /// The rest mesh.
    pub mesh: &'a Mesh,
    /// Its parts' materials and surface.
    pub look: &'a Look,
    /// The factors' displacements on it.
    pub basis: &'a FaceBasis,
    /// The mesh's units (the export is in metres).
    pub units: Units,
    /// The factors' names, as the morph targets are named.
    pub factor_names: &'a [String],
    /// How the eyes, lids and head are carried (see `appearance::carriage`): with it, the blinks
    /// are morph targets and the head and eyes joints; without it, the factors alone.
    pub carriage: Option<&'a Carriage>,
}

/// How a factor's weights are written.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Weights {
    /// One target per factor, its weight the factor's value in σ (negative values too): exact in
    /// three.js, Babylon.js and other engines that take any weight.
    Sigma,
    /// Two targets per factor, its + and − direction at `range` σ (named `f1+3sd`, `f1-3sd`), each
    /// weighted 0 … 1: for tools that clamp weights to [0, 1] (Blender's importer, ARKit-style
    /// rigs, Unity and Unreal by default). The sum is the same face.
    Unit {
        /// How many σ each target spans.
        range: f32,
    },
}

impl Weights {
    /// The target names of `factors` written this way.
    pub fn target_names(self, factors: &[String]) -> Vec<String> {
        match self {
            Weights::Sigma => factors.to_vec(),
            Weights::Unit { range } => factors
                .iter()
                .flat_map(|f| [format!("{f}+{}sd", numbers_text(range)), format!("{f}-{}sd", numbers_text(range))])
                .collect(),
        }
    }

    /// The targets' weights for factor values `values` (σ).
    pub fn of(self, values: &[f32]) -> Vec<f32> {
        match self {
            Weights::Sigma => values.to_vec(),
            Weights::Unit { range } => {
                values.iter().flat_map(|&v| [v.max(0.0) / range, (-v).max(0.0) / range]).collect()
            }
        }
    }
}

fn numbers_text(range: f32) -> String {
    crate::numbers::readable(f64::from(range))
}

/// How many eyes of `carriage` have lids that blink (their slots come first).
pub fn lidded_eyes(carriage: &Carriage) -> usize {
    let lidded =
        |slot: usize| carriage.vertices.iter().any(|c| c.eye == crate::appearance::carriage::LID | (slot as u32 + 1));
    (0..carriage.eyes.len().min(2)).take_while(|&slot| lidded(slot)).count()
}

/// The lid targets' names for `eyes` lidded eyes, each kind for every eye (slot 0, the head's
/// left, first): the lids shut (`blink_l`); their arc's bulge at half closure (`blink_l_arc`, see
/// the module's notes); the lids following the eye looking up and down as far as it turns
/// (`lids_up_l`, `lids_down_l`).
pub fn lid_targets(eyes: usize) -> Vec<String> {
    let sides = &["l", "r"][..eyes];
    let kinds: [fn(&str) -> String; 4] = [
        |s| format!("blink_{s}"),
        |s| format!("blink_{s}_arc"),
        |s| format!("lids_up_{s}"),
        |s| format!("lids_down_{s}"),
    ];
    kinds.iter().flat_map(|name| sides.iter().map(|s| name(s))).collect()
}

/// The lid targets' weights for `channels` (in [`lid_targets`]' order): each eye's closure w and
/// its arc's 4w(1 − w), and how far up or down the eye looks as a share of the targets' pitch.
pub fn lid_weights(carriage: &Carriage, channels: &Channels, units: Units) -> Vec<f32> {
    let eyes = lidded_eyes(carriage);
    let pitch = carriage.pose(channels, units.per_mm(), None).pitch;
    let reference = reference_pitches(carriage, units);
    let shut = channels.blink.map(|b| b as f32);
    let mut weights: Vec<f32> = shut[..eyes].to_vec();
    weights.extend(shut[..eyes].iter().map(|w| 4.0 * w * (1.0 - w)));
    weights.extend((0..eyes).map(|e| (pitch[e] / reference[e][0]).clamp(0.0, 1.0)));
    weights.extend((0..eyes).map(|e| (pitch[e] / reference[e][1]).clamp(0.0, 1.0)));
    weights
}

/// The channels that look up (`sign` 1) or down (−1) as far as the eyes turn.
fn looking(sign: f64) -> Channels {
    Channels { gaze: Some([0.0, sign * f64::from(eyes::MAX_TURN).to_degrees()]), ..Channels::default() }
}

/// Per eye slot, its pitch (radians) when the eyes look up and when they look down as far as they
/// turn: the lid-follow targets' weight 1.
fn reference_pitches(carriage: &Carriage, units: Units) -> [[f32; 2]; 2] {
    let (up, down) =
        (carriage.pose(&looking(1.0), units.per_mm(), None), carriage.pose(&looking(-1.0), units.per_mm(), None));
    [0, 1].map(|e| [up.pitch[e], down.pitch[e]])
}

/// The eye joints' names, slot 0 first.
pub const EYE_JOINTS: [&str; 2] = ["eye_l", "eye_r"];

/// What to write.
#[derive(Clone, Debug)]
pub struct Options {
    /// Morph the normals too (central differences: `(n(+1σ) − n(−1σ)) / 2` per factor).
    pub morph_normals: bool,
    /// Sparse accessors for targets that move few of a part's vertices.
    pub sparse: bool,
    /// Only the parts whose part, material or tissue name is one of these (empty: every part).
    pub parts: Vec<String>,
    /// The pose shown when nothing plays (`mesh.weights`, σ per factor; empty: the rest pose).
    pub pose: Vec<f32>,
    /// How the factors become morph targets (one each, or a pair in [0, 1]).
    pub weights: Weights,
    /// Cameras to write, each a node named as given (mesh units): facefactor's framings, so a
    /// viewer can open on the shot facefactor renders.
    pub cameras: Vec<(String, crate::gpu::Camera)>,
}

impl Default for Options {
    fn default() -> Options {
        Options {
            morph_normals: true,
            sparse: true,
            parts: Vec::new(),
            pose: Vec::new(),
            weights: Weights::Sigma,
            cameras: Vec::new(),
        }
    }
}

/// What one morph target is.
#[derive(Clone, Copy)]
enum Target {
    /// Factor `f` times `gain` σ.
    Factor {
        f: usize,
        gain: f32,
    },
    /// Eye slot's full blink.
    Blink(usize),
    /// Eye slot's lids' bulge off the straight line at half closure.
    BlinkArc(usize),
    /// Eye slot's lids as they follow the eye looking up, and down.
    LidsUp(usize),
    LidsDown(usize),
}

/// A glTF document and its binary buffer.
pub struct Document {
    /// The glTF JSON.
    pub root: json::Root,
    /// Its one buffer's bytes.
    pub bin: Vec<u8>,
}

fn metres(units: Units) -> f32 {
    match units {
        Units::Mm => 0.001,
        Units::Cm => 0.01,
        Units::M => 1.0,
    }
}

/// The document for `face`, with `animation` (if any) driving its weights (and its joints, where
/// it carries them) and `extras` on the asset.
pub fn build(
    face: &Face,
    animation: Option<&Animation>,
    extras: serde_json::Value,
    options: &Options,
) -> Result<Document, ExportError> {
    let mesh = face.mesh;
    let k = face.basis.factors;
    let scale = metres(face.units);
    let chosen = chosen_parts(face, &options.parts)?;

    let mut targets: Vec<Target> = match options.weights {
        Weights::Sigma => (0..k).map(|f| Target::Factor { f, gain: 1.0 }).collect(),
        Weights::Unit { range } => {
            (0..k).flat_map(|f| [Target::Factor { f, gain: range }, Target::Factor { f, gain: -range }]).collect()
        }
    };
    let mut target_names = options.weights.target_names(face.factor_names);
    // Per lidded eye, the shut lids' displacement and their arc's bulge.
    let rest: Vec<[f32; 3]> = face.carriage.map_or_else(|| mesh.positions.clone(), |c| drawn_rest(mesh, c, face.units));
    let blinks: Vec<[Vec<[f32; 3]>; 4]> =
        face.carriage.map_or_else(Vec::new, |c| lid_shapes(mesh, c, face.units, &rest));
    targets.extend((0..blinks.len()).map(Target::Blink));
    targets.extend((0..blinks.len()).map(Target::BlinkArc));
    targets.extend((0..blinks.len()).map(Target::LidsUp));
    targets.extend((0..blinks.len()).map(Target::LidsDown));
    target_names.extend(lid_targets(blinks.len()));

    let rest_normals = welded_normals(&rest, &mesh.triangles, &mesh.copied_from);
    // Per factor, the normal's change per σ.
    let normal_deltas: Vec<Vec<glam::Vec3>> = if options.morph_normals {
        (0..k)
            .map(|f| {
                let mut unit = vec![0.0; k];
                unit[f] = 1.0;
                let plus =
                    welded_normals(&face.basis.deform(&mesh.positions, &unit), &mesh.triangles, &mesh.copied_from);
                unit[f] = -1.0;
                let minus =
                    welded_normals(&face.basis.deform(&mesh.positions, &unit), &mesh.triangles, &mesh.copied_from);
                plus.iter().zip(&minus).map(|(p, m)| (*p - *m) / 2.0).collect()
            })
            .collect()
    } else {
        Vec::new()
    };
    let blink_normals: Vec<Vec<glam::Vec3>> = if options.morph_normals {
        blinks
            .iter()
            .map(|[shut, ..]| {
                let shut: Vec<[f32; 3]> = shut.iter().zip(&rest).map(|(d, p)| [0, 1, 2].map(|a| p[a] + d[a])).collect();
                let n = welded_normals(&shut, &mesh.triangles, &mesh.copied_from);
                n.iter().zip(&rest_normals).map(|(n, r)| *n - *r).collect()
            })
            .collect()
    } else {
        Vec::new()
    };
    let skin = face.carriage.map(|c| Skin::of(c, scale));

    let mut w = Writer::default();
    let mut materials: BTreeMap<String, json::Index<json::Material>> = BTreeMap::new();
    let mut primitives = Vec::new();
    for &p in &chosen {
        let (part, draw) = (&mesh.parts[p], face.look.parts[p]);
        let triangles = &mesh.triangles[part.first..part.first + part.count];
        // The part's vertices, in order of first use.
        let mut local = vec![u32::MAX; mesh.vertex_count()];
        let mut vertices: Vec<u32> = Vec::new();
        let indices: Vec<u32> = triangles
            .iter()
            .flatten()
            .map(|&v| {
                if local[v as usize] == u32::MAX {
                    local[v as usize] = vertices.len() as u32;
                    vertices.push(v);
                }
                local[v as usize]
            })
            .collect();
        let at = |v: &u32| *v as usize;
        let positions: Vec<[f32; 3]> = vertices.iter().map(|v| rest[at(v)].map(|c| c * scale)).collect();
        let normals: Vec<[f32; 3]> = vertices
            .iter()
            .map(|v| {
                let n = rest_normals[at(v)];
                if n == glam::Vec3::ZERO { [0.0, 0.0, 1.0] } else { n.to_array() }
            })
            .collect();
        let material = &face.look.materials[draw.material];
        let colors: Vec<[f32; 3]> = vertices
            .iter()
            .map(|v| {
                let s = &face.look.surface[at(v)];
                match material.pattern {
                    // An iris's colour is its texture's (see `radial_texture`).
                    Pattern::Radial(_) => [s.occlusion; 3],
                    _ => s.albedo.map(|c| c * s.occlusion),
                }
            })
            .collect();

        let mut attributes = BTreeMap::new();
        let position = w.vec3(&positions, true, Some(json::buffer::Target::ArrayBuffer));
        attributes.insert(Valid(json::mesh::Semantic::Positions), position);
        attributes.insert(
            Valid(json::mesh::Semantic::Normals),
            w.vec3(&normals, false, Some(json::buffer::Target::ArrayBuffer)),
        );
        let color = match material.pattern {
            // Lash cards fade from the root (uv.y 0) to the tip (1) as the shader thins their
            // strands, (1 − tip)²: as solid cards they ring the eyes in black.
            Pattern::Strands => {
                let rgba: Vec<[f32; 4]> = vertices
                    .iter()
                    .zip(&colors)
                    .map(|(v, c)| {
                        let tip = face.look.surface[at(v)].uv[1].clamp(0.0, 1.0);
                        [c[0], c[1], c[2], (1.0 - tip) * (1.0 - tip)]
                    })
                    .collect();
                let view = w.view(bytemuck::cast_slice(&rgba), Some(json::buffer::Target::ArrayBuffer));
                w.accessor(view, rgba.len(), json::accessor::Type::Vec4, json::accessor::ComponentType::F32)
            }
            _ => w.vec3(&colors, false, Some(json::buffer::Target::ArrayBuffer)),
        };
        attributes.insert(Valid(json::mesh::Semantic::Colors(0)), color);
        let uvs: Option<Vec<[f32; 2]>> = match material.pattern {
            Pattern::Radial(_) => Some(vertices.iter().map(|v| radial_uv(face.look.surface[at(v)].uv)).collect()),
            _ if material.texture.is_some() && !mesh.uvs.is_empty() => {
                Some(vertices.iter().map(|v| mesh.uvs[at(v)]).collect())
            }
            _ => None,
        };
        if let Some(uvs) = uvs {
            let view = w.view(bytemuck::cast_slice(&uvs), Some(json::buffer::Target::ArrayBuffer));
            attributes.insert(
                Valid(json::mesh::Semantic::TexCoords(0)),
                w.accessor(view, uvs.len(), json::accessor::Type::Vec2, json::accessor::ComponentType::F32),
            );
        }
        let index_accessor = w.indices(&indices, vertices.len());

        if let Some(skin) = &skin {
            let joints: Vec<[u8; 4]> = vertices.iter().map(|v| skin.joints[at(v)]).collect();
            let view = w.view(bytemuck::cast_slice(&joints), Some(json::buffer::Target::ArrayBuffer));
            attributes.insert(
                Valid(json::mesh::Semantic::Joints(0)),
                w.accessor(view, joints.len(), json::accessor::Type::Vec4, json::accessor::ComponentType::U8),
            );
            let weights: Vec<[f32; 4]> = vertices.iter().map(|v| skin.weights[at(v)]).collect();
            let view = w.view(bytemuck::cast_slice(&weights), Some(json::buffer::Target::ArrayBuffer));
            attributes.insert(
                Valid(json::mesh::Semantic::Weights(0)),
                w.accessor(view, weights.len(), json::accessor::Type::Vec4, json::accessor::ComponentType::F32),
            );
        }

        let morphs = targets
            .iter()
            .map(|&target| {
                let dp: Vec<[f32; 3]> = vertices
                    .iter()
                    .map(|v| {
                        let d = match target {
                            Target::Factor { f, gain } => face.basis.basis[at(v) * k + f].map(|c| c * scale * gain),
                            Target::Blink(slot) => blinks[slot][0][at(v)].map(|c| c * scale),
                            Target::BlinkArc(slot) => blinks[slot][1][at(v)].map(|c| c * scale),
                            Target::LidsUp(slot) => blinks[slot][2][at(v)].map(|c| c * scale),
                            Target::LidsDown(slot) => blinks[slot][3][at(v)].map(|c| c * scale),
                        };
                        if d.iter().all(|c| c.abs() < STILL_M) { [0.0; 3] } else { d }
                    })
                    .collect();
                let normals = options.morph_normals.then(|| {
                    let dn: Vec<[f32; 3]> = vertices
                        .iter()
                        .map(|v| {
                            let d = match target {
                                Target::Factor { f, gain } => normal_deltas[f][at(v)] * gain,
                                Target::Blink(slot) => blink_normals[slot][at(v)],
                                // The bulge and the lids' follow turn the normals little.
                                Target::BlinkArc(_) | Target::LidsUp(_) | Target::LidsDown(_) => glam::Vec3::ZERO,
                            };
                            if d.abs().max_element() < STILL_NORMAL { [0.0; 3] } else { d.to_array() }
                        })
                        .collect();
                    w.delta(&dn, false, options.sparse)
                });
                json::mesh::MorphTarget { positions: Some(w.delta(&dp, true, options.sparse)), normals, tangents: None }
            })
            .collect::<Vec<_>>();

        let name = &part.material;
        let material_index = match materials.get(name) {
            Some(&i) => i,
            None => {
                let i = w.material(name, material, triangles, face.look)?;
                materials.insert(name.clone(), i);
                i
            }
        };
        primitives.push(json::mesh::Primitive {
            attributes,
            extensions: None,
            extras: None,
            indices: Some(index_accessor),
            material: Some(material_index),
            mode: Valid(json::mesh::Mode::Triangles),
            targets: (!targets.is_empty()).then_some(morphs),
        });
    }

    let pose: Vec<f32> = (0..k).map(|f| options.pose.get(f).copied().unwrap_or(0.0)).collect();
    let mut weights = options.weights.of(&pose);
    weights.resize(targets.len(), 0.0);
    let mesh_index = w.root.push(json::Mesh {
        extensions: None,
        extras: Some(raw(&json!({ "targetNames": target_names }))),
        name: Some("face".into()),
        primitives,
        weights: (!targets.is_empty()).then_some(weights),
    });
    let mut node = json::Node { mesh: Some(mesh_index), name: Some("face".into()), ..Default::default() };
    let joints = skin.as_ref().map(|s| w.skeleton(s));
    if let Some((skin, _)) = &joints {
        node.skin = Some(*skin);
    }
    let node = w.root.push(node);
    let mut nodes = vec![node];
    nodes.extend(joints.as_ref().map(|(_, j)| j.body));
    for (name, camera) in &options.cameras {
        nodes.push(w.camera(name, camera, scale));
    }
    let scene = w.root.push(json::Scene { extensions: None, extras: None, name: Some("facefactor".into()), nodes });
    w.root.scene = Some(scene);
    if let Some(a) = animation {
        let weights = a.weights.as_ref().filter(|_| !targets.is_empty()).map(|weights| (weights, node));
        let joints = a.joints.as_ref().zip(joints.as_ref().map(|(_, j)| j));
        w.animation(weights, joints);
    }
    w.root.asset = json::Asset {
        generator: Some(format!("facefactor {}", env!("CARGO_PKG_VERSION"))),
        extras: Some(raw(&extras)),
        ..Default::default()
    };
    w.root.buffers.push(json::Buffer {
        byte_length: USize64::from(w.bin.len()),
        name: None,
        uri: None,
        extensions: None,
        extras: None,
    });
    Ok(Document { root: w.root, bin: w.bin })
}

/// Where facefactor draws the mesh at rest (mesh units): carried by the rest pose, which pushes
/// lids modelled into their eyeball out to clear it.
fn drawn_rest(mesh: &Mesh, carriage: &Carriage, units: Units) -> Vec<[f32; 3]> {
    let pose = carriage.pose(&Channels::default(), units.per_mm(), None);
    let carried = |(v, p): (usize, &[f32; 3])| carriage.carry(v, glam::Vec3::from(*p), &pose).to_array();
    mesh.positions.iter().enumerate().map(carried).collect()
}

/// Per lidded eye slot, its lids' displacement from the drawn rest at a full blink, their path's
/// bulge at half closure off the line to it, and their displacement as they follow the eyes
/// looking up and down as far as they turn (mesh units; zero off the slot's lids).
fn lid_shapes(mesh: &Mesh, carriage: &Carriage, units: Units, rest: &[[f32; 3]]) -> Vec<[Vec<[f32; 3]>; 4]> {
    let moved = |slot: usize, channels: &Channels| -> Vec<glam::Vec3> {
        let pose = carriage.pose(channels, units.per_mm(), None);
        let own = crate::appearance::carriage::LID | (slot as u32 + 1);
        (0..mesh.vertex_count())
            .map(|v| match carriage.vertices[v].eye == own {
                true => carriage.carry(v, glam::Vec3::from(mesh.positions[v]), &pose) - glam::Vec3::from(rest[v]),
                false => glam::Vec3::ZERO,
            })
            .collect()
    };
    let closed = |slot: usize, blink: f64| {
        let mut channels = Channels::default();
        channels.blink[slot] = blink;
        channels
    };
    let arrays = |d: Vec<glam::Vec3>| d.iter().map(|d| d.to_array()).collect::<Vec<_>>();
    (0..lidded_eyes(carriage))
        .map(|slot| {
            let (shut, half) = (moved(slot, &closed(slot, 1.0)), moved(slot, &closed(slot, 0.5)));
            let bulge = half.iter().zip(&shut).map(|(h, s)| *h - 0.5 * *s).collect();
            let (up, down) = (moved(slot, &looking(1.0)), moved(slot, &looking(-1.0)));
            [arrays(shut), arrays(bulge), arrays(up), arrays(down)]
        })
        .collect()
}

/// The skin that carries the head and the eyes: joint 0 the still body, 1 the head, 2 and 3 the
/// eyes (slot 0, 1); per vertex its joints and their weights.
struct Skin {
    joints: Vec<[u8; 4]>,
    weights: Vec<[f32; 4]>,
    /// The head's pivot and the eyes' centres (metres).
    pivot: glam::Vec3,
    eyes: Vec<glam::Vec3>,
}

impl Skin {
    fn of(carriage: &Carriage, scale: f32) -> Skin {
        let (joints, weights) = carriage
            .vertices
            .iter()
            .map(|c| match c.eye {
                // An eyeball turns whole with its eye (and so with the head, whose weight is 1
                // at the eyes).
                1 | 2 => ([1 + c.eye as u8, 0, 0, 0], [1.0, 0.0, 0.0, 0.0]),
                // Joints of weight 0 are joint 0 (glTF-Validator asks so).
                _ if c.head == 0.0 => ([0; 4], [1.0, 0.0, 0.0, 0.0]),
                _ if c.head == 1.0 => ([1, 0, 0, 0], [1.0, 0.0, 0.0, 0.0]),
                _ => ([0, 1, 0, 0], [1.0 - c.head, c.head, 0.0, 0.0]),
            })
            .unzip();
        Skin {
            joints,
            weights,
            pivot: carriage.pivot * scale,
            eyes: carriage.eyes.iter().map(|e| e.centre * scale).collect(),
        }
    }
}

/// The joint nodes of a [`Skin`].
struct JointNodes {
    body: json::Index<json::Node>,
    head: json::Index<json::Node>,
    eyes: Vec<json::Index<json::Node>>,
}

/// Indices of the parts to write: drawn ones (not hidden), matching `wanted` if given.
fn chosen_parts(face: &Face, wanted: &[String]) -> Result<Vec<usize>, ExportError> {
    let drawn: Vec<usize> = (0..face.mesh.parts.len())
        .filter(|&p| face.look.materials[face.look.parts[p].material].blending != Blending::Hidden)
        .collect();
    if wanted.is_empty() {
        return Ok(drawn);
    }
    let names = |p: usize| {
        let part = &face.mesh.parts[p];
        let tissue = format!("{:?}", face.look.tissues[face.look.parts[p].material]).to_lowercase();
        [part.name.to_lowercase(), part.material.to_lowercase(), tissue]
    };
    let mut chosen = Vec::new();
    for want in wanted {
        let w = want.to_lowercase();
        let found: Vec<usize> = drawn.iter().copied().filter(|&p| names(p).contains(&w)).collect();
        if found.is_empty() {
            let mut available: Vec<String> = drawn.iter().flat_map(|&p| names(p)).collect();
            available.sort();
            available.dedup();
            return Err(ExportError::NoPart { wanted: want.clone(), available: available.join(", ") });
        }
        chosen.extend(found);
    }
    chosen.sort();
    chosen.dedup();
    Ok(chosen)
}

fn raw(value: &serde_json::Value) -> Box<serde_json::value::RawValue> {
    serde_json::value::to_raw_value(value).expect("a JSON value serialises")
}

/// Builds the JSON and the binary buffer together.
#[derive(Default)]
struct Writer {
    root: json::Root,
    bin: Vec<u8>,
}

impl Writer {
    /// A buffer view of `bytes` (4-byte aligned, as every accessor here needs).
    fn view(&mut self, bytes: &[u8], target: Option<json::buffer::Target>) -> json::Index<json::buffer::View> {
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.root.push(json::buffer::View {
            buffer: json::Index::new(0),
            byte_length: USize64::from(bytes.len()),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            name: None,
            target: target.map(Valid),
            extensions: None,
            extras: None,
        })
    }

    fn accessor(
        &mut self,
        view: json::Index<json::buffer::View>,
        count: usize,
        type_: json::accessor::Type,
        component: json::accessor::ComponentType,
    ) -> json::Index<json::Accessor> {
        let mut a = accessor(count, type_, component);
        a.buffer_view = Some(view);
        self.root.push(a)
    }

    /// A VEC3 float attribute; POSITION accessors must carry their bounds.
    fn vec3(
        &mut self,
        data: &[[f32; 3]],
        bounds: bool,
        target: Option<json::buffer::Target>,
    ) -> json::Index<json::Accessor> {
        let view = self.view(bytemuck::cast_slice(data), target);
        let mut a = accessor(data.len(), json::accessor::Type::Vec3, json::accessor::ComponentType::F32);
        a.buffer_view = Some(view);
        if bounds {
            (a.min, a.max) = bounds_of(data);
        }
        self.root.push(a)
    }

    /// A morph target's deltas: nothing stored when all are zero, sparse when that is smaller.
    fn delta(&mut self, data: &[[f32; 3]], bounds: bool, sparse: bool) -> json::Index<json::Accessor> {
        let moved: Vec<u32> = (0..data.len() as u32).filter(|&i| data[i as usize] != [0.0; 3]).collect();
        let wide = data.len() > usize::from(u16::MAX);
        let index_bytes = if wide { 4 } else { 2 };
        let mut a = accessor(data.len(), json::accessor::Type::Vec3, json::accessor::ComponentType::F32);
        if bounds {
            (a.min, a.max) = bounds_of(data);
        }
        // All zeros is stored as one sparse zero: the specification allows an accessor without
        // a buffer view, but some readers (the `gltf` crate, and so Bevy) refuse one unless sparse.
        let moved = if moved.is_empty() { vec![0] } else { moved };
        if moved.len() == 1 && data[moved[0] as usize] == [0.0; 3]
            || sparse && moved.len() * (index_bytes + 12) < data.len() * 12
        {
            let (indices, component) = if wide {
                (self.view(bytemuck::cast_slice(&moved), None), json::accessor::ComponentType::U32)
            } else {
                let short: Vec<u16> = moved.iter().map(|&i| i as u16).collect();
                (self.view(bytemuck::cast_slice(&short), None), json::accessor::ComponentType::U16)
            };
            let values: Vec<[f32; 3]> = moved.iter().map(|&i| data[i as usize]).collect();
            let values = self.view(bytemuck::cast_slice(&values), None);
            a.sparse = Some(json::accessor::sparse::Sparse {
                count: USize64::from(moved.len()),
                indices: json::accessor::sparse::Indices {
                    buffer_view: indices,
                    byte_offset: USize64(0),
                    component_type: Valid(json::accessor::IndexComponentType(component)),
                    extensions: None,
                    extras: None,
                },
                values: json::accessor::sparse::Values {
                    buffer_view: values,
                    byte_offset: USize64(0),
                    extensions: None,
                    extras: None,
                },
                extensions: None,
                extras: None,
            });
        } else {
            a.buffer_view = Some(self.view(bytemuck::cast_slice(data), Some(json::buffer::Target::ArrayBuffer)));
        }
        self.root.push(a)
    }

    /// Triangle indices, 16-bit where the part is small enough.
    fn indices(&mut self, indices: &[u32], vertices: usize) -> json::Index<json::Accessor> {
        let target = Some(json::buffer::Target::ElementArrayBuffer);
        let (view, component) = if vertices <= usize::from(u16::MAX) {
            let short: Vec<u16> = indices.iter().map(|&i| i as u16).collect();
            (self.view(bytemuck::cast_slice(&short), target), json::accessor::ComponentType::U16)
        } else {
            (self.view(bytemuck::cast_slice(indices), target), json::accessor::ComponentType::U32)
        };
        self.accessor(view, indices.len(), json::accessor::Type::Scalar, component)
    }

    /// The part's material: the vertex colours carry the albedo, the factor its opacity; the
    /// roughness is the part's mean.
    fn material(
        &mut self,
        name: &str,
        material: &crate::gpu::MaterialDesc,
        triangles: &[[u32; 3]],
        look: &Look,
    ) -> Result<json::Index<json::Material>, ExportError> {
        let vertices = triangles.len() * 3;
        let roughness =
            triangles.iter().flatten().map(|&v| look.surface[v as usize].roughness).sum::<f32>() / vertices as f32;
        let radial = match &material.pattern {
            Pattern::Radial(ramp) => Some(radial_texture(ramp)),
            _ => None,
        };
        let base_color_texture = match radial.as_ref().or(material.texture.as_ref()) {
            Some(image) => {
                let mut png = Vec::new();
                image.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)?;
                let view = self.view(&png, None);
                let source = self.root.push(json::Image {
                    buffer_view: Some(view),
                    mime_type: Some(json::image::MimeType("image/png".into())),
                    name: Some(name.into()),
                    uri: None,
                    extensions: None,
                    extras: None,
                });
                let sampler = self.root.push(json::texture::Sampler {
                    mag_filter: Some(Valid(json::texture::MagFilter::Linear)),
                    min_filter: Some(Valid(json::texture::MinFilter::LinearMipmapLinear)),
                    ..Default::default()
                });
                let texture = self.root.push(json::Texture {
                    name: None,
                    sampler: Some(sampler),
                    source,
                    extensions: None,
                    extras: None,
                });
                Some(json::texture::Info { index: texture, tex_coord: 0, extensions: None, extras: None })
            }
            None => None,
        };
        let (alpha_mode, alpha_cutoff) = match material.blending {
            Blending::Mask(cutoff) => (json::material::AlphaMode::Mask, Some(json::material::AlphaCutoff(cutoff))),
            Blending::Blend => (json::material::AlphaMode::Blend, None),
            Blending::Opaque | Blending::Hidden => (json::material::AlphaMode::Opaque, None),
        };
        Ok(self.root.push(json::Material {
            name: Some(name.into()),
            alpha_mode: Valid(alpha_mode),
            alpha_cutoff,
            double_sided: material.double_sided,
            pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                base_color_factor: json::material::PbrBaseColorFactor([1.0, 1.0, 1.0, material.opacity]),
                base_color_texture,
                metallic_factor: json::material::StrengthFactor(0.0),
                roughness_factor: json::material::StrengthFactor(roughness),
                ..Default::default()
            },
            ..Default::default()
        }))
    }

    /// A perspective camera's node: at the camera's eye, looking down its −z at the target with +y
    /// up, as glTF's cameras look.
    fn camera(&mut self, name: &str, camera: &crate::gpu::Camera, scale: f32) -> json::Index<json::Node> {
        let distance = camera.distance * scale;
        let index = self.root.push(json::Camera {
            name: Some(name.into()),
            type_: Valid(json::camera::Type::Perspective),
            perspective: Some(json::camera::Perspective {
                aspect_ratio: None,
                yfov: camera.fov_y,
                zfar: Some(4.0 * distance),
                znear: 0.05 * distance,
                extensions: None,
                extras: Default::default(),
            }),
            orthographic: None,
            extensions: None,
            extras: Default::default(),
        });
        let eye = camera.eye();
        let to_world = glam::camera::rh::view::look_at_mat4(eye, camera.target, glam::Vec3::Y).inverse();
        let rotation = glam::Quat::from_mat4(&to_world).normalize();
        self.root.push(json::Node {
            name: Some(name.into()),
            camera: Some(index),
            translation: Some((eye * scale).to_array()),
            rotation: Some(json::scene::UnitQuaternion(rotation.to_array())),
            ..Default::default()
        })
    }

    /// The joints' nodes (body → head → eyes, at rest where the mesh was modelled) and the skin.
    fn skeleton(&mut self, skin: &Skin) -> (json::Index<json::Skin>, JointNodes) {
        let eyes: Vec<json::Index<json::Node>> = skin
            .eyes
            .iter()
            .zip(EYE_JOINTS)
            .map(|(centre, name)| {
                self.root.push(json::Node {
                    name: Some(name.into()),
                    translation: Some((*centre - skin.pivot).to_array()),
                    ..Default::default()
                })
            })
            .collect();
        let head = self.root.push(json::Node {
            name: Some("head".into()),
            translation: Some(skin.pivot.to_array()),
            children: Some(eyes.clone()),
            ..Default::default()
        });
        let body =
            self.root.push(json::Node { name: Some("body".into()), children: Some(vec![head]), ..Default::default() });
        // Each joint's inverse bind matrix undoes its rest placement (column-major).
        let mut matrices = vec![glam::Mat4::IDENTITY, glam::Mat4::from_translation(-skin.pivot)];
        matrices.extend(skin.eyes.iter().map(|c| glam::Mat4::from_translation(-*c)));
        let floats: Vec<f32> = matrices.iter().flat_map(|m| m.to_cols_array()).collect();
        let view = self.view(bytemuck::cast_slice(&floats), None);
        let inverse_bind =
            self.accessor(view, matrices.len(), json::accessor::Type::Mat4, json::accessor::ComponentType::F32);
        let mut joints = vec![body, head];
        joints.extend(&eyes);
        let skin = self.root.push(json::Skin {
            extensions: None,
            extras: None,
            inverse_bind_matrices: Some(inverse_bind),
            joints,
            name: Some("head and eyes".into()),
            skeleton: Some(body),
        });
        (skin, JointNodes { body, head, eyes })
    }

    /// A sampler's input: the key times, with their bounds.
    fn times(&mut self, times: &[f32]) -> json::Index<json::Accessor> {
        let view = self.view(bytemuck::cast_slice(times), None);
        let mut input = accessor(times.len(), json::accessor::Type::Scalar, json::accessor::ComponentType::F32);
        input.buffer_view = Some(view);
        let (lo, hi) = times.iter().fold((f32::MAX, f32::MIN), |(lo, hi), &t| (lo.min(t), hi.max(t)));
        (input.min, input.max) = (Some(json!([lo])), Some(json!([hi])));
        self.root.push(input)
    }

    /// One animation, `track`: a sampler driving the face node's weights, and samplers driving the
    /// joints' translations and rotations (linear: frames of a sampled track).
    fn animation(
        &mut self,
        weights: Option<(&WeightsAnimation, json::Index<json::Node>)>,
        joints: Option<(&JointsAnimation, &JointNodes)>,
    ) {
        let mut samplers = Vec::new();
        let mut channels = Vec::new();
        let mut drive = |samplers: &mut Vec<json::animation::Sampler>,
                         input,
                         output,
                         interpolation,
                         node,
                         path: json::animation::Property| {
            channels.push(json::animation::Channel {
                sampler: json::Index::new(samplers.len() as u32),
                target: json::animation::Target { extensions: None, extras: None, node, path: Valid(path) },
                extensions: None,
                extras: None,
            });
            samplers.push(json::animation::Sampler {
                extensions: None,
                extras: None,
                input,
                interpolation: Valid(interpolation),
                output,
            });
        };
        if let Some((a, node)) = weights {
            let input = self.times(&a.times);
            let view = self.view(bytemuck::cast_slice(&a.outputs), None);
            let output =
                self.accessor(view, a.outputs.len(), json::accessor::Type::Scalar, json::accessor::ComponentType::F32);
            let interpolation = match a.sampling {
                Sampling::Step => json::animation::Interpolation::Step,
                Sampling::Linear => json::animation::Interpolation::Linear,
                Sampling::CubicSpline => json::animation::Interpolation::CubicSpline,
            };
            drive(&mut samplers, input, output, interpolation, node, json::animation::Property::MorphTargetWeights);
        }
        if let Some((a, nodes)) = joints {
            let input = self.times(&a.times);
            let linear = json::animation::Interpolation::Linear;
            let view = self.view(bytemuck::cast_slice(&a.head_translation), None);
            let output = self.accessor(
                view,
                a.head_translation.len(),
                json::accessor::Type::Vec3,
                json::accessor::ComponentType::F32,
            );
            drive(&mut samplers, input, output, linear, nodes.head, json::animation::Property::Translation);
            let rotations = std::iter::once((&a.head_rotation, nodes.head))
                .chain(a.eye_rotations.iter().zip(nodes.eyes.iter().copied()));
            for (rotation, node) in rotations {
                let view = self.view(bytemuck::cast_slice(rotation), None);
                let output =
                    self.accessor(view, rotation.len(), json::accessor::Type::Vec4, json::accessor::ComponentType::F32);
                drive(&mut samplers, input, output, linear, node, json::animation::Property::Rotation);
            }
        }
        if samplers.is_empty() {
            return;
        }
        self.root.push(json::Animation {
            extensions: None,
            extras: None,
            channels,
            name: Some("track".into()),
            samplers,
        });
    }
}

fn accessor(count: usize, type_: json::accessor::Type, component: json::accessor::ComponentType) -> json::Accessor {
    json::Accessor {
        buffer_view: None,
        byte_offset: None,
        count: USize64::from(count),
        component_type: Valid(json::accessor::GenericComponentType(component)),
        extensions: None,
        extras: None,
        type_: Valid(type_),
        min: None,
        max: None,
        name: None,
        normalized: false,
        sparse: None,
    }
}

fn bounds_of(data: &[[f32; 3]]) -> (Option<serde_json::Value>, Option<serde_json::Value>) {
    let (lo, hi) = data.iter().fold(([f32::MAX; 3], [f32::MIN; 3]), |(mut lo, mut hi), p| {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
        (lo, hi)
    });
    (Some(json!(lo)), Some(json!(hi)))
}

/// The side of an iris's baked texture (texels).
const RADIAL_TEXELS: u32 = 256;
/// The iris plane's half-width the texture spans (iris radii): the shader's ramp covers 0 … 2.
const RADIAL_REACH: f32 = 2.0;

/// An iris drawn per fragment from its ramp by radius (`Pattern::Radial`) as a plain texture:
/// each texel the ramp's colour at its distance from the centre (held past 1.9 radii, as the
/// shader does). Its uv is the iris plane's position mapped onto it by [`radial_uv`].
fn radial_texture(ramp: &image::RgbaImage) -> image::RgbaImage {
    let n = RADIAL_TEXELS;
    image::RgbaImage::from_fn(n, n, |x, y| {
        let at = |i: u32| (2.0 * (i as f32 + 0.5) / n as f32 - 1.0) * RADIAL_REACH;
        let r = at(x).hypot(at(y)).min(1.9);
        let column = ((0.5 * r * ramp.width() as f32) as u32).min(ramp.width() - 1);
        *ramp.get_pixel(column, 0)
    })
}

/// An iris vertex's place in its plane (iris radii) as a uv of [`radial_texture`].
fn radial_uv([u, v]: [f32; 2]) -> [f32; 2] {
    let f = |c: f32| (c / RADIAL_REACH * 0.5 + 0.5).clamp(0.0, 1.0);
    [f(u), f(v)]
}

/// Where `write` puts the buffer of a `.gltf`: beside it, with the same stem.
pub fn bin_path(gltf: &Path) -> PathBuf {
    gltf.with_extension("bin")
}
