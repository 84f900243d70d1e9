//! The rig: a face mesh, where the markers sit on it, and the per-vertex factor basis `B[v][k]` that
//! turns factor values into vertex displacements. Knows models and meshes, nothing of the GPU.

#![warn(missing_docs)]

mod binding;
mod contact;
pub mod eval;
mod gltf_file;
mod jaw;
mod material;
mod mesh;
mod obj;
mod prior;
mod register;
mod skin;

use std::path::{Path, PathBuf};

pub use binding::{Binding, BoundMarker, JawBinding, LIP_CONTOUR, ResolvedBinding, ResolvedJaw, Still};
pub use contact::LipContact;
pub use gltf_file::read_gltf;
pub use jaw::RigidMotion;
pub use material::{AlphaMode, Material, read_mtl};
pub use mesh::{Mesh, Part, Units, vertex_normals, welded_normals};
pub use obj::{read_obj, read_obj_positions};
pub use prior::ShapePrior;
pub use register::{Similarity, umeyama};
pub use skin::{SkinWeights, skin_weights};

/// Reads a mesh by extension: `.obj`, `.obj.gz`, `.gltf`, `.glb`.
pub fn read_mesh(path: &Path) -> Result<Mesh, RigError> {
    let name = path.file_name().map(|n| n.to_string_lossy().to_lowercase()).unwrap_or_default();
    if name.ends_with(".obj") || name.ends_with(".obj.gz") {
        obj::read_obj(path)
    } else if name.ends_with(".gltf") || name.ends_with(".glb") {
        gltf_file::read_gltf(path)
    } else {
        Err(RigError::Mesh {
            path: path.into(),
            line: None,
            message: "unknown mesh format (expected .obj, .obj.gz, .gltf or .glb)".into(),
        })
    }
}

use crate::model::FactorModel;

/// What can go wrong reading a mesh or a binding, and rigging one with the other.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    /// A file that cannot be read.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why it cannot be read.
        error: std::io::Error,
    },
    /// A mesh file that is not what its format says.
    #[error("{path}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Mesh {
        /// The file.
        path: PathBuf,
        /// The line at fault (text formats).
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// A binding that does not parse or does not fit its mesh.
    #[error("{path}: {message}")]
    Binding {
        /// The binding's file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The skinning weights cannot be solved (a singular system, two markers on one vertex).
    #[error("skinning: {0}")]
    Skin(String),
    /// Markers the model has and the binding does not place.
    #[error("the binding lacks the model's markers {}", .0.join(", "))]
    MissingMarkers(Vec<String>),
    /// The model's markers cannot be mapped onto the mesh's (degenerate or too few).
    #[error("cannot register the model to the mesh: {0}")]
    Registration(String),
}

/// A mesh with its binding and skinning weights: everything that does not depend on the model.
#[derive(Clone, Debug)]
pub struct Rig {
    /// The face mesh.
    pub mesh: Mesh,
    /// Its binding, checked against it.
    pub binding: ResolvedBinding,
    /// Each marker's weight at each vertex.
    pub weights: SkinWeights,
    /// The mesh's own expression shapes, when given: each factor's marker motion is first a mix of
    /// them, and the weights interpolate only what the mix leaves.
    pub prior: Option<ShapePrior>,
}

impl Rig {
    /// Resolves `binding` on `mesh` (errors name `binding_path`) and computes the weights.
    pub fn new(mesh: Mesh, binding: &Binding, binding_path: &Path) -> Result<Rig, RigError> {
        let binding = binding.resolve(&mesh, binding_path)?;
        let weights = skin_weights(&mesh.positions, &mesh.triangles, &binding)?;
        Ok(Rig { mesh, binding, weights, prior: None })
    }

    /// Every vertex's displacement for the bound markers' displacements: the prior's mix of all
    /// its shapes (if any) plus the surface interpolation of what it leaves at the markers.
    pub fn interpolate(&self, at_markers: &[[f64; 3]]) -> Vec<[f64; 3]> {
        match &self.prior {
            None => self.weights.interpolate(at_markers),
            Some(prior) => self.interpolate_with(prior, &(0..prior.names.len()).collect::<Vec<_>>(), at_markers),
        }
    }

    /// [`Rig::interpolate`] with the mix of `using` (of `prior`'s shapes). The mix fades toward the
    /// parts the binding holds still as the markers' weights do (their sum: 1 at the markers, 0 on
    /// the still parts), so what is held still stays still and nothing tears at its edge.
    pub fn interpolate_with(&self, prior: &ShapePrior, using: &[usize], at_markers: &[[f64; 3]]) -> Vec<[f64; 3]> {
        let mut field = prior.explain(&self.binding.vertices, at_markers, using);
        for (v, f) in field.iter_mut().enumerate() {
            let reach: f32 = self.weights.vertex(v).iter().sum();
            *f = f.map(|c| c * reach.clamp(0.0, 1.0) as f64);
        }
        let left = prior::left_at(&self.binding.vertices, at_markers, &field);
        for (f, r) in field.iter_mut().zip(self.weights.interpolate(&left)) {
            for a in 0..3 {
                f[a] += r[a];
            }
        }
        field
    }

    /// Bound marker positions on the mesh.
    pub fn marker_positions(&self) -> Vec<[f64; 3]> {
        self.binding.vertices.iter().map(|&v| self.mesh.positions[v as usize].map(|c| c as f64)).collect()
    }

    /// Drives the rig by `model` ([`Rig::drive`]) and, where the model records the posture in which
    /// its speaker's lips meet, makes that the mesh's own shape: the mesh is modelled with its lips
    /// closed, so its rest positions move to the speaker's mean posture, `−closure` away from it.
    pub fn drive_from_closed_lips(&mut self, model: &FactorModel) -> Result<FaceBasis, RigError> {
        let mut basis = self.drive(model)?;
        if let Some(closure) = &model.lip_closure {
            let mean: Vec<f32> = closure.scores.iter().map(|s| -*s as f32).collect();
            self.mesh.positions = basis.deform(&self.mesh.positions, &mean);
            basis.marker_rest = basis.markers_at(&mean);
            basis.lip_contact = LipContact::of(model);
        }
        Ok(basis)
    }

    /// Registers `model` to the mesh and interpolates each factor's marker displacements to every
    /// vertex. Bound markers the model does not analyse (skull references, neck) stay still; jaw
    /// markers it does not analyse move with the bone.
    pub fn drive(&self, model: &FactorModel) -> Result<FaceBasis, RigError> {
        let missing: Vec<String> =
            model.markers.iter().filter(|m| self.binding.index_of(m).is_none()).cloned().collect();
        if !missing.is_empty() {
            return Err(RigError::MissingMarkers(missing));
        }
        if model.axes_present != [true; 3] {
            return Err(RigError::Registration("the model is 2D; a mesh needs a 3D model".into()));
        }
        let k = model.factors.len();
        let on_mesh = self.marker_positions();
        // Per bound marker: its mean (mm) where known, and its loadings (mm per σ).
        let mut mean: Vec<[f64; 3]> = vec![[f64::NAN; 3]; on_mesh.len()];
        let mut measured = vec![false; on_mesh.len()];
        let mut load = vec![[0.0f64; 3]; on_mesh.len() * k];
        let loadings: Vec<Vec<f64>> = (0..k).map(|f| model.loading_mm(f)).collect();
        for (i, var) in model.variables.iter().enumerate() {
            let m = self.binding.index_of(&var.marker).expect("checked above");
            measured[m] = true;
            mean[m][var.axis] = model.mean[i];
            for f in 0..k {
                load[m * k + f][var.axis] = loadings[f][i];
            }
        }
        for (name, p) in model.prep.reference.iter().zip(&model.prep.reference_positions) {
            if let (Some(m), [Some(x), Some(y), Some(z)]) = (self.binding.index_of(name), p)
                && mean[m][0].is_nan()
            {
                mean[m] = [*x, *y, *z];
            }
        }
        let pairs: Vec<usize> = (0..on_mesh.len()).filter(|&m| mean[m].iter().all(|c| c.is_finite())).collect();
        let src: Vec<[f64; 3]> = pairs.iter().map(|&m| mean[m]).collect();
        let dst: Vec<[f64; 3]> = pairs.iter().map(|&m| on_mesh[m]).collect();
        let registration = umeyama(&src, &dst).ok_or_else(|| {
            RigError::Registration(format!(
                "{} bound markers with a known mean, not 3 in general position",
                pairs.len()
            ))
        })?;
        let mut motion: Vec<[f64; 3]> = load.iter().map(|d| registration.apply_vector(*d)).collect();
        // The jaw bone's rigid motion per factor, fitted to the jaw markers the model measures.
        // The jaw markers it does not measure ride on the bone and then guide the skin like any
        // marker: the chin, under sensors only on the incisors (HPRC's), sagged to two thirds of
        // their motion where it followed the skin toward the still neck.
        let bone: Vec<RigidMotion> = match &self.binding.jaw {
            Some(jaw) => {
                let fitted: Vec<usize> = jaw.markers.iter().copied().filter(|&m| measured[m]).collect();
                let at: Vec<[f64; 3]> = fitted.iter().map(|&m| on_mesh[m]).collect();
                let bone: Vec<RigidMotion> = (0..k)
                    .map(|f| RigidMotion::fit(&at, &fitted.iter().map(|&m| motion[m * k + f]).collect::<Vec<_>>()))
                    .collect();
                for &m in jaw.markers.iter().filter(|&&m| !measured[m] && !fitted.is_empty()) {
                    for (f, rigid) in bone.iter().enumerate() {
                        motion[m * k + f] = rigid.displacement(on_mesh[m]);
                    }
                }
                bone
            }
            None => Vec::new(),
        };
        let mut fields: Vec<Vec<[f64; 3]>> = (0..k)
            .map(|f| {
                let at_markers: Vec<[f64; 3]> = (0..on_mesh.len()).map(|m| motion[m * k + f]).collect();
                self.interpolate(&at_markers)
            })
            .collect();
        // What the jaw carries moves with the bone.
        if let Some(jaw) = &self.binding.jaw {
            for (field, rigid) in fields.iter_mut().zip(&bone) {
                for &v in &jaw.carried {
                    field[v as usize] = rigid.displacement(self.mesh.positions[v as usize].map(|c| c as f64));
                }
            }
        }
        let basis = (0..self.mesh.vertex_count())
            .flat_map(|v| fields.iter().map(move |field| field[v].map(|c| c as f32)))
            .collect();
        Ok(FaceBasis {
            factors: k,
            basis,
            marker_rest: on_mesh.iter().map(|p| p.map(|c| c as f32)).collect(),
            marker_motion: motion.iter().map(|d| d.map(|c| c as f32)).collect(),
            registration,
            lip_contact: None,
        })
    }
}

/// What a model does to a rigged mesh: per-vertex and per-marker displacement per σ of each factor.
#[derive(Clone, Debug)]
pub struct FaceBasis {
    /// How many factors.
    pub factors: usize,
    /// `basis[v * factors + k]`: displacement of vertex v per σ of factor k (mesh units).
    pub basis: Vec<[f32; 3]>,
    /// Bound marker positions on the rest mesh.
    pub marker_rest: Vec<[f32; 3]>,
    /// `marker_motion[m * factors + k]`: the model's displacement of marker m per σ of factor k.
    pub marker_motion: Vec<[f32; 3]>,
    /// How the model's coordinates map onto the mesh's.
    pub registration: Similarity,
    /// Where the lips meet, when the rig knows (`drive_from_closed_lips`): postures past it are
    /// drawn with the lips just meeting ([`FaceBasis::held`]).
    pub lip_contact: Option<LipContact>,
}

impl FaceBasis {
    /// p' = p + Σ f_k B\[v\]\[k\], on the CPU (the reference for the compute shader).
    pub fn deform(&self, rest: &[[f32; 3]], values: &[f32]) -> Vec<[f32; 3]> {
        displaced(rest, &self.basis, self.factors, values)
    }

    /// `values` as drawn: moved back onto the lips' contact where they press the lips through
    /// each other (unchanged without a contact).
    pub fn held(&self, values: &[f32]) -> Vec<f32> {
        let mut held = values.to_vec();
        if let Some(contact) = &self.lip_contact {
            contact.hold(&mut held);
        }
        held
    }

    /// The markers moved by the model itself.
    pub fn markers_at(&self, values: &[f32]) -> Vec<[f32; 3]> {
        displaced(&self.marker_rest, &self.marker_motion, self.factors, values)
    }
}

fn displaced(rest: &[[f32; 3]], basis: &[[f32; 3]], k: usize, values: &[f32]) -> Vec<[f32; 3]> {
    rest.iter()
        .enumerate()
        .map(|(v, p)| {
            let mut q = *p;
            for (f, &x) in values.iter().enumerate().take(k) {
                let b = basis[v * k + f];
                for a in 0..3 {
                    q[a] += x * b[a];
                }
            }
            q
        })
        .collect()
}
