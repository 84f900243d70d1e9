//! The fuzzer's saved corpus (`fuzz/corpus/TARGET`, written by `scripts/fuzz`) and every crash it
//! found (`fuzz/crashes/TARGET`) replayed through the same entry point as the AFL++ harness: CI's
//! short regression run of each target.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use facefactor::fuzzing::{Target, run};

use crate::util::tempdir;

/// A debug build is slower than the harness's release build, whose limit is 1 s.
const HANG: Duration = Duration::from_secs(10);

fn inputs(folder: &str, target: Target) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz").join(folder).join(target.name());
    let mut files: Vec<PathBuf> = match std::fs::read_dir(&dir) {
        Ok(entries) => entries.map(|e| e.expect("a corpus entry").path()).filter(|p| p.is_file()).collect(),
        Err(_) => vec![],
    };
    files.sort();
    files
}

/// Runs one input; returns whether it was accepted, or a message naming the file.
fn replay(target: Target, path: &Path, scratch: &Path) -> Result<bool, String> {
    let data = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let start = Instant::now();
    let outcome = catch_unwind(AssertUnwindSafe(|| run(target, &data, scratch)));
    let took = start.elapsed();
    match outcome {
        Ok(Ok(accepted)) if took < HANG => Ok(accepted),
        Ok(Ok(_)) => Err(format!("{}: took {took:?}", path.display())),
        Ok(Err(e)) => Err(format!("{}: scratch file: {e}", path.display())),
        Err(_) => Err(format!("{}: panicked", path.display())),
    }
}

#[test]
fn every_target_replays_its_corpus_without_a_panic_or_hang_and_accepts_some_of_it() {
    let scratch = tempdir();
    let mut failures = vec![];
    for target in Target::ALL {
        let corpus = inputs("corpus", target);
        assert!(corpus.len() >= 5, "fuzz/corpus/{} holds {} inputs: run scripts/fuzz", target.name(), corpus.len());
        let mut accepted = 0;
        for path in &corpus {
            match replay(target, path, scratch.path()) {
                Ok(true) => accepted += 1,
                Ok(false) => {}
                Err(message) => failures.push(message),
            }
        }
        // A harness that refuses everything would fuzz only the first check of each reader.
        assert!(accepted > 0, "no input of fuzz/corpus/{} is accepted", target.name());
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn every_crash_the_fuzzer_found_is_now_a_clean_error() {
    let scratch = tempdir();
    let failures: Vec<String> = Target::ALL
        .into_iter()
        .flat_map(|t| inputs("crashes", t).into_iter().map(move |p| (t, p)))
        .filter_map(|(t, p)| replay(t, &p, scratch.path()).err())
        .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

// What the fuzzer found, each as a case of its own.

/// A one-triangle glTF with its buffer as a data URI; `edit` changes the JSON first.
fn gltf_with(edit: impl FnOnce(&mut serde_json::Value)) -> String {
    use base64::Engine;
    let mut blob: Vec<u8> =
        [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0].iter().flat_map(|v| v.to_le_bytes()).collect();
    blob.extend([0u16, 1, 2, 0].iter().flat_map(|v| v.to_le_bytes()));
    let mut doc = serde_json::json!({
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "buffers": [{"byteLength": blob.len(), "uri": format!("data:application/octet-stream;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(&blob))}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}]
    });
    edit(&mut doc);
    doc.to_string()
}

fn read_gltf_text(text: &str, name: &str) -> Result<facefactor::rig::Mesh, String> {
    let dir = tempdir();
    let path = dir.path().join(name);
    std::fs::write(&path, text).unwrap();
    facefactor::rig::read_mesh(&path).map_err(|e| e.to_string())
}

#[test]
fn gltf_inputs_that_made_the_gltf_crate_panic_or_allocate_are_refused_with_the_reason() {
    assert_eq!(read_gltf_text(&gltf_with(|_| {}), "ok.gltf").unwrap().triangles.len(), 1, "the valid file reads");
    type Edit = Box<dyn FnOnce(&mut serde_json::Value)>;
    let cases: Vec<(&str, Edit, &str)> = vec![
        (
            "a node that is its own child",
            Box::new(|d| d["nodes"][0]["children"] = serde_json::json!([0])),
            "reached twice",
        ),
        (
            "POSITION names a missing accessor",
            Box::new(|d| d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 7.into()),
            "out of range",
        ),
        (
            "more elements than the view holds",
            Box::new(|d| d["accessors"][0]["count"] = 300_000_000.into()),
            "do not fit",
        ),
        (
            "indices of a type the spec forbids",
            Box::new(|d| d["accessors"][1]["componentType"] = 5126.into()),
            "not a type the spec allows",
        ),
        ("a view beyond its buffer", Box::new(|d| d["bufferViews"][1]["byteLength"] = 4000.into()), "runs past"),
        (
            "a byteLength beyond the data",
            Box::new(|d| d["buffers"][0]["byteLength"] = 1_000_000_000u64.into()),
            "byteLength says",
        ),
    ];
    // The crate's `source()` unwraps the MIME type; read by content, this image is no format.
    let unknown = gltf_with(|d| d["images"] = serde_json::json!([{"bufferView": 0}]));
    assert!(read_gltf_text(&unknown, "image.gltf").is_ok(), "an image in a view without a MIME type");
    for (what, edit, reason) in cases {
        let err = read_gltf_text(&gltf_with(edit), "case.gltf").expect_err(what);
        assert!(err.contains(reason) && err.contains("case.gltf"), "{what}: {err}");
    }
}

#[test]
fn a_glb_whose_length_is_below_its_header_is_refused_not_allocated() {
    let mut glb = b"glTF".to_vec();
    glb.extend(2u32.to_le_bytes());
    glb.extend(4u32.to_le_bytes()); // 4 − 12 wrapped to 4 GB inside the gltf crate
    glb.extend([0u8; 8]);
    let dir = tempdir();
    let path = dir.path().join("short.glb");
    std::fs::write(&path, &glb).unwrap();
    let err = facefactor::rig::read_mesh(&path).unwrap_err().to_string();
    assert!(err.contains("GLB header says 4 bytes, the file has 20"), "{err}");
}

#[test]
fn a_c3d_parameter_group_numbered_minus_128_is_read_not_a_panic() {
    let dir = tempdir();
    let path = dir.path().join("rec.c3d");
    crate::util::ok(&["synth", "--frames", "10", "-o", path.to_str().unwrap()]);
    let mut bytes = std::fs::read(&path).unwrap();
    // The parameter section starts at the block the header's first byte names; its first
    // record (after 4 bytes) is a group: name length, then the negative group id.
    let start = (bytes[0] as usize - 1) * 512 + 4;
    assert!((bytes[start + 1] as i8) < 0, "the first record is a group");
    bytes[start + 1] = 0x80;
    std::fs::write(&path, &bytes).unwrap();
    // Its parameters now belong to group 128, which no parameter names: the file is refused cleanly.
    let result = facefactor::mocap::read(&path, &facefactor::mocap::ReadOptions::default());
    if let Err(e) = result {
        assert!(e.to_string().contains("rec.c3d"), "{e}");
    }
}

#[test]
fn a_texture_too_large_to_decode_says_its_size_and_what_to_do() {
    use base64::Engine;
    // 16385 × 1: one pixel wider than a side may be; tiny as a file.
    let mut png = Vec::new();
    image::RgbImage::new(16385, 1).write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png).unwrap();
    let uri = format!("data:image/png;base64,{}", base64::engine::general_purpose::STANDARD.encode(&png));
    let text = gltf_with(|d| d["images"] = serde_json::json!([{ "uri": uri }]));
    let e = read_gltf_text(&text, "big.gltf").unwrap_err();
    assert!(e.contains("16385×1") && e.contains("scale it down") && !e.contains("Memory limit exceeded"), "{e}");
}
