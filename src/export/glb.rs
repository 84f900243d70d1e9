//! Writing a document as a binary `.glb` (JSON and buffer in one file) or as a `.gltf` with its
//! `.bin` beside it, each file atomically.

use std::io::Write;
use std::path::Path;

use gltf::json::validation::USize64;

use super::{Document, ExportError, bin_path};

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> ExportError + '_ {
    move |source| ExportError::Io { path: path.into(), error: source }
}
use crate::fsutil::write_atomically;

const GLB_MAGIC: &[u8; 4] = b"glTF";
const CHUNK_JSON: &[u8; 4] = b"JSON";
const CHUNK_BIN: &[u8; 4] = b"BIN\0";

/// Writes `document` to `path`: `.glb`, or `.gltf` plus `STEM.bin`.
pub fn write(document: &Document, path: &Path) -> Result<(), ExportError> {
    let ext = path.extension().map(|e| e.to_string_lossy().to_lowercase());
    match ext.as_deref() {
        Some("glb") => {
            let json = gltf::json::serialize::to_vec(&document.root).expect("a glTF root serialises");
            write_atomically(path, |w| write_glb(w, &json, &document.bin)).map_err(io(path))
        }
        Some("gltf") => {
            let bin = bin_path(path);
            let mut root = document.root.clone();
            let name = bin.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            root.buffers[0].uri = Some(name);
            root.buffers[0].byte_length = USize64::from(document.bin.len());
            write_atomically(&bin, |w| w.write_all(&document.bin)).map_err(io(&bin))?;
            let json = gltf::json::serialize::to_vec_pretty(&root).expect("a glTF root serialises");
            write_atomically(path, |w| w.write_all(&json)).map_err(io(path))
        }
        _ => Err(ExportError::Extension(path.into())),
    }
}

/// The GLB container: a 12-byte header, then the JSON chunk (padded with spaces) and the binary
/// chunk (padded with zeros), each 4-byte aligned.
fn write_glb(w: &mut dyn Write, json: &[u8], bin: &[u8]) -> std::io::Result<()> {
    let pad = |n: usize| (4 - n % 4) % 4;
    let json_len = json.len() + pad(json.len());
    let bin_len = bin.len() + pad(bin.len());
    let total = 12 + 8 + json_len + if bin.is_empty() { 0 } else { 8 + bin_len };
    let length = |n: usize| {
        u32::try_from(n).map_err(|_| std::io::Error::other("a GLB holds at most 4 GiB")).map(u32::to_le_bytes)
    };
    w.write_all(GLB_MAGIC)?;
    w.write_all(&2u32.to_le_bytes())?;
    w.write_all(&length(total)?)?;
    w.write_all(&length(json_len)?)?;
    w.write_all(CHUNK_JSON)?;
    w.write_all(json)?;
    w.write_all(&b"   "[..pad(json.len())])?;
    if !bin.is_empty() {
        w.write_all(&length(bin_len)?)?;
        w.write_all(CHUNK_BIN)?;
        w.write_all(bin)?;
        w.write_all(&[0u8; 3][..pad(bin.len())])?;
    }
    Ok(())
}
