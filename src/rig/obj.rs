//! OBJ meshes (optionally gzip-compressed), their MTL materials and texture coordinates, and
//! blendshapes as bare vertex lists of a known topology.

use std::io::{BufRead, BufReader};
use std::path::Path;

use super::RigError;
use super::material;
use super::mesh::{Mesh, Part};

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
