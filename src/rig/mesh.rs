//! Triangle meshes as the rig holds them, whatever file they came from (`obj.rs`, `gltf_file.rs`).
//!
//! Vertex indices are the file's own (an OBJ's `v` list, a glTF's primitives in order), so a
//! binding's vertex numbers and a blendshape's vertices line up with the mesh as its author made it.

use std::path::Path;

use super::RigError;
use super::material::Material;

/// Length units of a mesh's coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Units {
    /// Millimetres.
    Mm,
    /// Centimetres.
    Cm,
    /// Metres.
    M,
}

impl Units {
    /// How many of these units make a millimetre.
    pub fn per_mm(self) -> f32 {
        match self {
            Units::Mm => 1.0,
            Units::Cm => 0.1,
            Units::M => 0.001,
        }
    }

    /// The unit's symbol (mm, cm, m).
    pub fn symbol(self) -> &'static str {
        match self {
            Units::Mm => "mm",
            Units::Cm => "cm",
            Units::M => "m",
        }
    }
}

/// A named run of triangles with one material (an OBJ `usemtl`/`g` group, a glTF primitive).
#[derive(Clone, Debug, PartialEq)]
pub struct Part {
    /// The group's or the primitive's name.
    pub name: String,
    /// The material's name.
    pub material: String,
    /// Triangles `first..first + count` of [`Mesh::triangles`].
    pub first: usize,
    /// How many triangles.
    pub count: usize,
}

/// An indexed triangle mesh. By convention +y is up and +z points out of the face (glTF's axes).
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    /// Vertex positions (the file's units).
    pub positions: Vec<[f32; 3]>,
    /// Vertex indices, three a triangle.
    pub triangles: Vec<[u32; 3]>,
    /// The triangles' runs by material.
    pub parts: Vec<Part>,
    /// Declared by the file (glTF: metres) or `None` (OBJ: the binding or the user says).
    pub units: Option<Units>,
    /// The file's materials (an OBJ's MTL, a glTF's), which parts name.
    pub materials: Vec<Material>,
    /// One texture coordinate per vertex (glTF `TEXCOORD_0`; an OBJ's `vt`, flipped to glTF's
    /// top-left origin, when a material has a texture), or none.
    pub uvs: Vec<[f32; 2]>,
    /// The vertices after the file's own that copy one at a texture seam (an OBJ vertex with two
    /// texture coordinates is two vertices here): entry k names the file's vertex that vertex
    /// `file_vertex_count() + k` copies. Bindings and shapes index the file's vertices.
    pub copied_from: Vec<u32>,
    /// What reading the file passed over that its author may expect (a missing MTL), for the
    /// command to say.
    pub notes: Vec<String>,
}

/// As [`vertex_normals`], a vertex and its seam copies (the last `copied_from.len()` vertices,
/// see [`Mesh::copied_from`]) sharing one normal.
pub fn welded_normals(positions: &[[f32; 3]], triangles: &[[u32; 3]], copied_from: &[u32]) -> Vec<glam::Vec3> {
    let mut normals = vertex_normals(positions, triangles);
    let first_copy = positions.len() - copied_from.len();
    for (k, &v) in copied_from.iter().enumerate() {
        let n = (normals[v as usize] + normals[first_copy + k]).normalize_or_zero();
        normals[v as usize] = n;
        normals[first_copy + k] = n;
    }
    normals
}

/// Area-weighted vertex normals (unit; zero where a vertex is in no triangle of non-zero area).
pub fn vertex_normals(positions: &[[f32; 3]], triangles: &[[u32; 3]]) -> Vec<glam::Vec3> {
    let mut normals = vec![glam::Vec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|v| glam::Vec3::from(positions[v as usize]));
        let area_normal = (b - a).cross(c - a);
        for &v in t {
            normals[v as usize] += area_normal;
        }
    }
    normals.into_iter().map(|n| n.normalize_or_zero()).collect()
}

impl Mesh {
    /// A mesh of positions and triangles alone.
    pub fn new(positions: Vec<[f32; 3]>, triangles: Vec<[u32; 3]>, parts: Vec<Part>, units: Option<Units>) -> Mesh {
        Mesh {
            positions,
            triangles,
            parts,
            units,
            materials: Vec::new(),
            uvs: Vec::new(),
            copied_from: Vec::new(),
            notes: Vec::new(),
        }
    }

    /// The vertices the file itself lists (the rest copy them at texture seams).
    pub fn file_vertex_count(&self) -> usize {
        self.positions.len() - self.copied_from.len()
    }

    /// Per-vertex data given for the file's vertices (a blendshape's positions), extended to the
    /// seam copies.
    pub fn extend_to_copies<T: Copy>(&self, mut per_file_vertex: Vec<T>) -> Vec<T> {
        for &v in &self.copied_from {
            per_file_vertex.push(per_file_vertex[v as usize]);
        }
        per_file_vertex
    }

    /// How many vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// The file's material of that name.
    pub fn material(&self, name: &str) -> Option<&Material> {
        self.materials.iter().find(|m| m.name == name)
    }

    pub(super) fn check(self, path: &Path) -> Result<Mesh, RigError> {
        if self.triangles.is_empty() {
            return Err(RigError::Mesh { path: path.into(), line: None, message: "the mesh has no triangles".into() });
        }
        if let Some(i) = self.positions.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
            return Err(RigError::Mesh { path: path.into(), line: None, message: format!("vertex {i} is not finite") });
        }
        Ok(self)
    }
}
