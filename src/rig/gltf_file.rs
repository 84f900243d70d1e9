//! glTF 2.0 / GLB files, read defensively. The `gltf` crate parses and validates the JSON, but a
//! malformed file can still make it panic (validation indexes before it checks, readers hit
//! `unreachable!` on types the spec forbids) or allocate what a header claims (a GLB length
//! below its header's size wraps to 4 GB). So the GLB header, every buffer, every accessor read
//! and every image are checked here against the bytes actually present, the scene graph is walked
//! with each node at most once (a cycle is an error, not a hang), and the crate runs under
//! [`crate::untrusted::catch`].

use std::path::Path;

use gltf::accessor::{DataType, Dimensions};

use super::RigError;
use super::material::{self, Material};
use super::mesh::{Mesh, Part, Units};

/// Texture images larger than this on a side are refused (a header can claim 2³² pixels).
const MAX_IMAGE_SIDE: u32 = 16384;

/// Every triangle primitive of every mesh node in the default scene, with the node's world
/// transform applied; metres, as the format declares.
pub fn read_gltf(path: &Path) -> Result<Mesh, RigError> {
    let gerr = |message: String| RigError::Mesh { path: path.into(), line: None, message };
    let bytes = std::fs::read(path).map_err(|e| RigError::Io { path: path.into(), error: e })?;
    if bytes.starts_with(b"glTF") {
        check_glb(&bytes).map_err(gerr)?;
    }
    let file = crate::untrusted::catch(|| gltf::Gltf::from_slice(&bytes))
        .ok_or_else(|| gerr("malformed glTF: an index or type is out of range".into()))?
        .map_err(|e| gerr(e.to_string()))?;
    let folder = path.parent().unwrap_or(Path::new("."));
    let buffers = load_buffers(&file, folder).map_err(gerr)?;
    let doc = &file.document;
    let images: Vec<Option<image::RgbaImage>> = (0..doc.images().len())
        .map(|i| load_image(doc, i, &buffers, folder))
        .collect::<Result<_, _>>()
        .map_err(gerr)?;
    crate::untrusted::catch(|| geometry(doc, &buffers, &images, path))
        .unwrap_or_else(|| Err(gerr("malformed glTF: an accessor is inconsistent with its data".into())))
}

fn geometry(
    doc: &gltf::Document,
    buffers: &[Vec<u8>],
    images: &[Option<image::RgbaImage>],
    path: &Path,
) -> Result<Mesh, RigError> {
    let gerr = |message: String| RigError::Mesh { path: path.into(), line: None, message };
    let mut mesh = Mesh::new(Vec::new(), Vec::new(), Vec::new(), Some(Units::M));
    mesh.materials = doc.materials().map(|m| material::gltf_material(&m, images)).collect();
    // Parts refer to materials by name: unnamed and repeated names get unique ones.
    let mut seen = std::collections::HashSet::new();
    for (i, m) in mesh.materials.iter_mut().enumerate() {
        if m.name.is_empty() || !seen.insert(m.name.clone()) {
            m.name = format!("material {i}");
            seen.insert(m.name.clone());
        }
    }
    // glTF's default material, for primitives that name none.
    let default_material = format!("material {}", mesh.materials.len());
    let mut uvs: Vec<[f32; 2]> = Vec::new();
    let mut textured = false;
    let scene =
        doc.default_scene().or_else(|| doc.scenes().next()).ok_or_else(|| gerr("the file has no scene".into()))?;
    let mut visited = vec![false; doc.nodes().len()];
    let mut stack: Vec<(gltf::Node, glam::Mat4)> = scene.nodes().map(|n| (n, glam::Mat4::IDENTITY)).collect();
    while let Some((node, parent)) = stack.pop() {
        if std::mem::replace(&mut visited[node.index()], true) {
            return Err(gerr(format!(
                "node {} is reached twice from the scene (the spec asks for trees)",
                node.index()
            )));
        }
        let world = parent * glam::Mat4::from_cols_array_2d(&node.transform().matrix());
        stack.extend(node.children().map(|c| (c, world)));
        let Some(gmesh) = node.mesh() else { continue };
        for (pi, prim) in gmesh.primitives().enumerate() {
            if prim.mode() != gltf::mesh::Mode::Triangles {
                continue;
            }
            let what =
                |attribute: &str| format!("{attribute} of primitive {pi} of mesh {:?}", gmesh.name().unwrap_or(""));
            let Some(positions) = prim.get(&gltf::Semantic::Positions) else { continue };
            check_accessor(&positions, buffers, &[DataType::F32], Dimensions::Vec3)
                .map_err(|m| gerr(format!("{}: {m}", what("POSITION"))))?;
            let texcoords = prim.get(&gltf::Semantic::TexCoords(0));
            if let Some(t) = &texcoords {
                check_accessor(t, buffers, &[DataType::F32, DataType::U8, DataType::U16], Dimensions::Vec2)
                    .map_err(|m| gerr(format!("{}: {m}", what("TEXCOORD_0"))))?;
            }
            if let Some(ix) = prim.indices() {
                check_accessor(&ix, buffers, &[DataType::U8, DataType::U16, DataType::U32], Dimensions::Scalar)
                    .map_err(|m| gerr(format!("{}: {m}", what("indices"))))?;
            }
            let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d[..]));
            let Some(positions) = reader.read_positions() else { continue };
            let base = mesh.positions.len() as u32;
            mesh.positions.extend(positions.map(|p| world.transform_point3(glam::Vec3::from(p)).to_array()));
            let count = mesh.positions.len() as u32 - base;
            match reader.read_tex_coords(0) {
                Some(t) => {
                    uvs.extend(t.into_f32());
                    textured = true;
                }
                None => uvs.extend(std::iter::repeat_n([0.0; 2], count as usize)),
            }
            if uvs.len() != mesh.positions.len() {
                return Err(gerr(format!("{} has fewer UVs than vertices", what("TEXCOORD_0"))));
            }
            let indices: Vec<u32> = match reader.read_indices() {
                Some(ix) => ix.into_u32().collect(),
                None => (0..count).collect(),
            };
            if let Some(&bad) = indices.iter().find(|&&i| i >= count) {
                return Err(gerr(format!("{} has index {bad} beyond its {count} vertices", what("indices"))));
            }
            let first = mesh.triangles.len();
            mesh.triangles.extend(indices.chunks_exact(3).map(|t| [base + t[0], base + t[1], base + t[2]]));
            let name = format!("{}/{}", gmesh.name().unwrap_or("mesh"), pi);
            let material = match prim.material().index() {
                Some(i) => mesh.materials[i].name.clone(),
                None => default_material.clone(),
            };
            mesh.parts.push(Part { name, material, first, count: mesh.triangles.len() - first });
        }
    }
    if mesh.parts.iter().any(|p| p.material == default_material) {
        mesh.materials.push(Material { double_sided: Some(false), ..Material::named(&default_material) });
    }
    if textured {
        mesh.uvs = uvs;
    }
    mesh.check(path)
}

/// The GLB container: version 2, a length equal to the file's, chunks inside it.
fn check_glb(bytes: &[u8]) -> Result<(), String> {
    let word = |at: usize| bytes.get(at..at + 4).map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]) as usize);
    let (Some(version), Some(length)) = (word(4), word(8)) else {
        return Err("GLB header is cut short".into());
    };
    if version != 2 {
        return Err(format!("GLB version {version} (only 2 is read)"));
    }
    if length != bytes.len() {
        return Err(format!("GLB header says {length} bytes, the file has {}", bytes.len()));
    }
    let mut at = 12;
    while at < bytes.len() {
        let chunk = word(at).filter(|_| at + 8 <= bytes.len()).ok_or("a GLB chunk header is cut short")?;
        if chunk > bytes.len() - at - 8 {
            return Err(format!("GLB chunk at byte {at} claims {chunk} bytes, beyond the file's end"));
        }
        at += 8 + chunk;
    }
    Ok(())
}

/// Each buffer's bytes: the GLB's binary chunk, a data URI, or a regular file beside the glTF; at
/// least `byteLength` of them (no more is read from a file).
fn load_buffers(file: &gltf::Gltf, folder: &Path) -> Result<Vec<Vec<u8>>, String> {
    file.document
        .buffers()
        .map(|buffer| {
            let data = match buffer.source() {
                gltf::buffer::Source::Bin => file.blob.clone().ok_or("buffer refers to a GLB chunk the file lacks")?,
                gltf::buffer::Source::Uri(uri) => read_uri(uri, folder, buffer.length())?,
            };
            if data.len() < buffer.length() {
                return Err(format!(
                    "buffer {} has {} bytes, its byteLength says {}",
                    buffer.index(),
                    data.len(),
                    buffer.length()
                ));
            }
            Ok(data)
        })
        .collect()
}

/// A data URI's bytes, or at most `limit` bytes of a regular file named relative to `folder`
/// (never a device or FIFO, which could be endless).
fn read_uri(uri: &str, folder: &Path, limit: usize) -> Result<Vec<u8>, String> {
    use base64::Engine;
    use std::io::Read;
    if let Some(rest) = uri.strip_prefix("data:") {
        let (_, payload) =
            rest.split_once(";base64,").ok_or_else(|| format!("data URI '{}…' is not base64", short(uri)))?;
        return base64::engine::general_purpose::STANDARD
            .decode(payload)
            .map_err(|e| format!("data URI '{}…': {e}", short(uri)));
    }
    let path = folder.join(percent_decoded(uri));
    let file = std::fs::File::open(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    if !file.metadata().is_ok_and(|m| m.is_file()) {
        return Err(format!("{} is not a regular file", path.display()));
    }
    let mut data = Vec::new();
    file.take(limit as u64).read_to_end(&mut data).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(data)
}

fn short(uri: &str) -> String {
    uri.chars().take(32).collect()
}

/// `%20` and the like in a relative URI, as exporters write spaces.
fn percent_decoded(uri: &str) -> String {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = |b: u8| (b as char).to_digit(16);
        match (bytes[i], bytes.get(i + 1).and_then(|&b| hex(b)), bytes.get(i + 2).and_then(|&b| hex(b))) {
            (b'%', Some(h), Some(l)) => {
                out.push((h * 16 + l) as u8);
                i += 3;
            }
            (b, ..) => {
                out.push(b);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// An accessor that the reader may iterate: of an expected type, dense, with its `count` elements
/// inside its buffer view and the view inside its buffer's data.
fn check_accessor(
    accessor: &gltf::Accessor,
    buffers: &[Vec<u8>],
    types: &[DataType],
    dimensions: Dimensions,
) -> Result<(), String> {
    if !types.contains(&accessor.data_type()) || accessor.dimensions() != dimensions {
        return Err(format!(
            "{:?} {:?} is not a type the spec allows here",
            accessor.dimensions(),
            accessor.data_type()
        ));
    }
    if accessor.sparse().is_some() {
        return Err("sparse accessors are not read".into());
    }
    let view = accessor.view().ok_or("an accessor without a buffer view")?;
    let data = buffers.get(view.buffer().index()).ok_or("a buffer view names a missing buffer")?;
    if view.offset().checked_add(view.length()).is_none_or(|end| end > data.len()) {
        return Err(format!("buffer view {} runs past its buffer's {} bytes", view.index(), data.len()));
    }
    let element = accessor.size();
    let stride = view.stride().unwrap_or(element);
    if stride < element {
        return Err(format!("byteStride {stride} is less than the element's {element} bytes"));
    }
    let needed = match accessor.count() {
        0 => Some(0),
        n => (n - 1)
            .checked_mul(stride)
            .and_then(|s| s.checked_add(element))
            .and_then(|s| s.checked_add(accessor.offset())),
    };
    if needed.is_none_or(|end| end > view.length()) {
        return Err(format!(
            "{} elements do not fit in buffer view {}'s {} bytes",
            accessor.count(),
            view.index(),
            view.length()
        ));
    }
    Ok(())
}

/// Image `index` decoded to RGBA (PNG or JPEG, by content), or `None` for a format not read;
/// refused when its data is missing or its size is beyond [`MAX_IMAGE_SIDE`].
fn load_image(
    doc: &gltf::Document,
    index: usize,
    buffers: &[Vec<u8>],
    folder: &Path,
) -> Result<Option<image::RgbaImage>, String> {
    let json = &doc.as_json().images[index];
    let bytes = match (&json.buffer_view, &json.uri) {
        (Some(view), _) => {
            let view =
                doc.views().nth(view.value()).ok_or_else(|| format!("image {index} names a missing buffer view"))?;
            let data =
                buffers.get(view.buffer().index()).ok_or_else(|| format!("image {index}'s buffer is missing"))?;
            view.offset()
                .checked_add(view.length())
                .and_then(|end| data.get(view.offset()..end))
                .ok_or_else(|| format!("image {index}'s buffer view runs past its buffer"))?
                .to_vec()
        }
        (None, Some(uri)) => read_uri(uri, folder, 256 << 20)?,
        (None, None) => return Err(format!("image {index} has neither a uri nor a buffer view")),
    };
    // Deflate expands at most 1032:1: a PNG's pixels are bounded by its size (JPEG's by less).
    let max_alloc = bytes.len() as u64 * 1100 + (1 << 20);
    let open = |bytes| image::ImageReader::new(std::io::Cursor::new(bytes)).with_guessed_format();
    let mut reader = open(&bytes).map_err(|e| format!("image {index}: {e}"))?;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_IMAGE_SIDE);
    limits.max_image_height = Some(MAX_IMAGE_SIDE);
    limits.max_alloc = Some(max_alloc);
    reader.limits(limits);
    if reader.format().is_none() {
        return Ok(None);
    }
    let decoded = reader.decode().map_err(|e| match e {
        image::ImageError::Limits(_) => {
            let size = open(&bytes).ok().and_then(|r| r.into_dimensions().ok());
            let size = size.map_or_else(String::new, |(w, h)| format!(" ({w}×{h})"));
            format!(
                "image {index}{size}: too large to decode here (at most {MAX_IMAGE_SIDE} pixels a side, and its pixels within {} of memory); scale it down, e.g. to 4096×4096",
                crate::numbers::bytes_text(max_alloc as f64)
            )
        }
        e => format!("image {index}: {e}"),
    })?;
    Ok(Some(decoded.to_rgba8()))
}
