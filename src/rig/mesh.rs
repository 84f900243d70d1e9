//! Triangle meshes from OBJ (optionally gzip-compressed) and glTF 2.0 / GLB files.
//!
//! Vertex indices are the file's own (an OBJ's `v` list, a glTF's primitives in order), so a
//! binding's vertex numbers and a blendshape's vertices line up with the mesh as its author made it.

use std::io::{BufRead, BufReader};
use std::path::Path;

use super::RigError;
use super::material::{self, Material};

/// Length units of a mesh's coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Units {
    Mm,
    Cm,
    M,
}

impl Units {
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
    pub name: String,
    pub material: String,
    /// Triangles `first..first + count` of [`Mesh::triangles`].
    pub first: usize,
    pub count: usize,
}

/// An indexed triangle mesh. By convention +y is up and +z points out of the face (glTF's axes).
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    pub positions: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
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

/// Reads a mesh by extension: `.obj`, `.obj.gz`, `.gltf`, `.glb`.
pub fn read_mesh(path: &Path) -> Result<Mesh, RigError> {
    let name = path.file_name().map(|n| n.to_string_lossy().to_lowercase()).unwrap_or_default();
    if name.ends_with(".obj") || name.ends_with(".obj.gz") {
        read_obj(path)
    } else if name.ends_with(".gltf") || name.ends_with(".glb") {
        super::gltf_file::read_gltf(path)
    } else {
        Err(RigError::Mesh {
            path: path.into(),
            line: None,
            message: "unknown mesh format (expected .obj, .obj.gz, .gltf or .glb)".into(),
        })
    }
}

fn open_text(path: &Path) -> Result<Box<dyn BufRead>, RigError> {
    let file = std::fs::File::open(path).map_err(|e| RigError::Io { path: path.into(), error: e })?;
    let gz = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("gz"));
    Ok(if gz { Box::new(BufReader::new(flate2::read::GzDecoder::new(file))) } else { Box::new(BufReader::new(file)) })
}

/// OBJ: `v` positions, `f` faces (any of the `v`, `v/vt`, `v//vn`, `v/vt/vn` forms, negative
/// indices, quads and n-gons fanned into triangles), `g`/`o`/`usemtl` starting parts, and the
/// materials of its `mtllib` files beside it (a missing MTL leaves the parts to their names, and
/// a note says so).
pub fn read_obj(path: &Path) -> Result<Mesh, RigError> {
    let obj = read_obj_from(open_text(path)?, path)?;
    let mut mesh = obj.mesh;
    let dir = path.parent().unwrap_or(Path::new("."));
    for library in obj.libraries {
        let mtl = dir.join(&library);
        if mtl.is_file() {
            mesh.materials.extend(material::read_mtl(&mtl)?);
        } else {
            mesh.notes.push(format!(
                "{}: its material library {} is missing: parts are coloured by their names",
                path.display(),
                mtl.display()
            ));
        }
    }
    if mesh.materials.iter().any(|m| m.texture.is_some()) {
        apply_texcoords(&mut mesh, &obj.texcoords, &obj.corner_texcoords);
    }
    Ok(mesh)
}

/// An OBJ as read, before its materials: the mesh, its `mtllib` names, its `vt` coordinates and,
/// per triangle corner, which of them it uses (empty when no face names one).
struct ObjFile {
    mesh: Mesh,
    libraries: Vec<String>,
    texcoords: Vec<[f32; 2]>,
    corner_texcoords: Vec<[Option<u32>; 3]>,
}

/// Gives each vertex the texture coordinate its corners use. A vertex whose corners disagree (it
/// lies on a seam between texture islands) is copied, once per further coordinate, after the
/// file's vertices, so the file's vertex indices stay what bindings and shapes name.
fn apply_texcoords(mesh: &mut Mesh, texcoords: &[[f32; 2]], corners: &[[Option<u32>; 3]]) {
    if corners.is_empty() {
        return;
    }
    let key = |t: u32| texcoords[t as usize].map(f32::to_bits);
    let mut uv_of: Vec<Option<[u32; 2]>> = vec![None; mesh.positions.len()];
    let mut copies: std::collections::HashMap<(u32, [u32; 2]), u32> = std::collections::HashMap::new();
    for (triangle, corner) in mesh.triangles.iter_mut().zip(corners) {
        for (v, t) in triangle.iter_mut().zip(corner) {
            let Some(t) = t else { continue };
            let uv = key(*t);
            match uv_of[*v as usize] {
                None => uv_of[*v as usize] = Some(uv),
                Some(own) if own == uv => {}
                Some(_) => {
                    *v = *copies.entry((*v, uv)).or_insert_with(|| {
                        mesh.positions.push(mesh.positions[*v as usize]);
                        mesh.copied_from.push(*v);
                        uv_of.push(Some(uv));
                        (mesh.positions.len() - 1) as u32
                    });
                }
            }
        }
    }
    mesh.uvs = uv_of
        .into_iter()
        .map(|uv| uv.map_or([0.0; 2], |[u, v]| [f32::from_bits(u), 1.0 - f32::from_bits(v)]))
        .collect();
}

fn read_obj_from(reader: Box<dyn BufRead>, path: &Path) -> Result<ObjFile, RigError> {
    let err = |line: usize, message: String| RigError::Mesh { path: path.into(), line: Some(line), message };
    let mut positions = Vec::new();
    let mut texcoords: Vec<[f32; 2]> = Vec::new();
    let mut corner_texcoords: Vec<[Option<u32>; 3]> = Vec::new();
    let mut corner_t: Vec<Option<u32>> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let mut parts: Vec<Part> = Vec::new();
    let (mut group, mut material) = (String::from("default"), String::new());
    let mut corners: Vec<u32> = Vec::new();
    let mut libraries = Vec::new();
    for (n, line) in reader.lines().enumerate() {
        let line_no = n + 1;
        let line = line.map_err(|e| RigError::Io { path: path.into(), error: e })?;
        let line = crate::text::strip_bom(&line).split('#').next().unwrap_or("");
        let mut words = line.split_whitespace();
        let Some(tag) = words.next() else { continue };
        match tag {
            "v" => {
                let mut p = [0f32; 3];
                for (a, c) in p.iter_mut().enumerate() {
                    let w = words.next().ok_or_else(|| err(line_no, format!("`v` needs 3 coordinates, has {a}")))?;
                    *c = w.parse().map_err(|_| err(line_no, format!("coordinate {} `{w}` is not a number", a + 1)))?;
                }
                positions.push(p);
            }
            "vt" => {
                let mut t = [0f32; 2];
                for (a, c) in t.iter_mut().enumerate() {
                    let w = words.next().ok_or_else(|| err(line_no, format!("`vt` needs 2 coordinates, has {a}")))?;
                    *c =
                        w.parse::<f32>().ok().filter(|c| c.is_finite()).ok_or_else(|| {
                            err(line_no, format!("texture coordinate {} `{w}` is not a number", a + 1))
                        })?;
                }
                texcoords.push(t);
            }
            "f" => {
                corners.clear();
                corner_t.clear();
                for (c, w) in words.enumerate() {
                    let mut fields = w.split('/');
                    let v = fields.next().unwrap_or("");
                    let i: i64 =
                        v.parse().map_err(|_| err(line_no, format!("corner {} `{w}` has no vertex index", c + 1)))?;
                    let index = if i > 0 { i - 1 } else { positions.len() as i64 + i };
                    if i == 0 || index < 0 || index >= positions.len() as i64 {
                        return Err(err(
                            line_no,
                            format!("corner {} refers to vertex {i}, which is not defined", c + 1),
                        ));
                    }
                    corners.push(index as u32);
                    let t = match fields.next().filter(|t| !t.is_empty()) {
                        None => None,
                        Some(t) => {
                            let j: i64 = t.parse().map_err(|_| {
                                err(line_no, format!("corner {} `{w}` has a texture index that is not a number", c + 1))
                            })?;
                            let index = if j > 0 { j - 1 } else { texcoords.len() as i64 + j };
                            if j == 0 || index < 0 || index >= texcoords.len() as i64 {
                                return Err(err(
                                    line_no,
                                    format!("corner {} refers to texture coordinate {j}, which is not defined", c + 1),
                                ));
                            }
                            Some(index as u32)
                        }
                    };
                    corner_t.push(t);
                }
                if corners.len() < 3 {
                    return Err(err(line_no, format!("a face needs 3 corners, has {}", corners.len())));
                }
                let starts_part = parts.last().is_none_or(|p| p.name != group || p.material != material);
                if starts_part {
                    parts.push(Part {
                        name: group.clone(),
                        material: material.clone(),
                        first: triangles.len(),
                        count: 0,
                    });
                }
                for k in 1..corners.len() - 1 {
                    triangles.push([corners[0], corners[k], corners[k + 1]]);
                    corner_texcoords.push([corner_t[0], corner_t[k], corner_t[k + 1]]);
                }
                let part = parts.last_mut().expect("pushed above");
                part.count = triangles.len() - part.first;
            }
            "g" | "o" => group = words.collect::<Vec<_>>().join(" "),
            "usemtl" => material = words.collect::<Vec<_>>().join(" "),
            "mtllib" => libraries.push(words.collect::<Vec<_>>().join(" ")),
            _ => {}
        }
    }
    if corner_texcoords.iter().flatten().all(Option::is_none) {
        corner_texcoords.clear();
    }
    let mesh = Mesh::new(positions, triangles, parts, None).check(path)?;
    Ok(ObjFile { mesh, libraries, texcoords, corner_texcoords })
}

/// Only the vertex positions of an OBJ (a blendshape of a known topology).
pub fn read_obj_positions(path: &Path) -> Result<Vec<[f32; 3]>, RigError> {
    let mut out = Vec::new();
    for (n, line) in open_text(path)?.lines().enumerate() {
        let line = line.map_err(|e| RigError::Io { path: path.into(), error: e })?;
        let mut words = crate::text::strip_bom(&line).split_whitespace();
        if words.next() != Some("v") {
            continue;
        }
        let mut p = [0f32; 3];
        for c in &mut p {
            *c = words.next().and_then(|w| w.parse::<f32>().ok()).filter(|c| c.is_finite()).ok_or_else(|| {
                RigError::Mesh {
                    path: path.into(),
                    line: Some(n + 1),
                    message: "`v` needs 3 finite coordinates".into(),
                }
            })?;
        }
        out.push(p);
    }
    Ok(out)
}
