//! Every input format read from arbitrary bytes, the way the commands read files: the one entry
//! point the coverage-guided fuzzer (`fuzz/`, `scripts/fuzz`) and the corpus regression test share.
//! A target may return an error for any input; it must never panic, hang or allocate beyond what
//! the input's size can justify.

use std::io::Write;
use std::path::Path;

/// One fuzz target per input format. Where a format has two forms (OBJ text or gzip, glTF JSON or
/// GLB, track JSON or CSV, TextGrid or `.lab`), the input's first bytes choose, as a user's file
/// extension would.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    C3d,
    Trc,
    Csv,
    Obj,
    Gltf,
    Binding,
    Model,
    Speech,
    Track,
    Labels,
    Wav,
}

impl Target {
    pub const ALL: [Target; 11] = [
        Target::C3d,
        Target::Trc,
        Target::Csv,
        Target::Obj,
        Target::Gltf,
        Target::Binding,
        Target::Model,
        Target::Speech,
        Target::Track,
        Target::Labels,
        Target::Wav,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Target::C3d => "c3d",
            Target::Trc => "trc",
            Target::Csv => "csv",
            Target::Obj => "obj",
            Target::Gltf => "gltf",
            Target::Binding => "binding",
            Target::Model => "model",
            Target::Speech => "speech",
            Target::Track => "track",
            Target::Labels => "labels",
            Target::Wav => "wav",
        }
    }

    pub fn parse(name: &str) -> Option<Target> {
        Target::ALL.into_iter().find(|t| t.name() == name)
    }

    /// The file name the input is read under, which picks the reader as a command's would.
    fn file_name(self, data: &[u8]) -> &'static str {
        match self {
            Target::C3d => "input.c3d",
            Target::Trc => "input.trc",
            Target::Csv => "input.csv",
            Target::Obj if data.starts_with(&[0x1f, 0x8b]) => "input.obj.gz",
            Target::Obj => "input.obj",
            Target::Gltf if data.starts_with(b"glTF") => "input.glb",
            Target::Gltf => "input.gltf",
            Target::Binding => "binding.json",
            Target::Model => "model.json",
            Target::Speech => "speech.json",
            Target::Track if data.trim_ascii_start().starts_with(b"{") => "track.json",
            Target::Track => "track.csv",
            // Praat's header, after a BOM or blank lines.
            Target::Labels if data.windows(9).take(64).any(|w| w == b"File type") => "labels.TextGrid",
            Target::Labels => "labels.lab",
            Target::Wav => "audio.wav",
        }
    }
}

/// Writes `data` into a fresh file in `dir` under the target's name and reads it as the commands
/// do, going one step past parsing where that step trusts what the parser accepted (a model's
/// loadings are used, a binding is resolved, labels are mapped to phones). Returns whether the
/// input was accepted.
pub fn run(target: Target, data: &[u8], dir: &Path) -> std::io::Result<bool> {
    let path = dir.join(target.file_name(data));
    std::fs::File::create(&path)?.write_all(data)?;
    let accepted = read(target, &path);
    std::fs::remove_file(&path)?;
    Ok(accepted)
}

fn read(target: Target, path: &Path) -> bool {
    match target {
        Target::C3d | Target::Trc | Target::Csv => {
            let options = crate::mocap::ReadOptions { rate_hz: None };
            match crate::mocap::read(path, &options) {
                Ok(loaded) => loaded.markers.frames() < usize::MAX,
                Err(_) => crate::mocap::read(path, &crate::mocap::ReadOptions { rate_hz: Some(100.0) }).is_ok(),
            }
        }
        Target::Obj | Target::Gltf => crate::rig::read_mesh(path).is_ok(),
        Target::Binding => {
            // Resolving checks every index against the mesh; the bindings of real heads name
            // vertices this small mesh lacks, so acceptance is the parse alone.
            let Ok(binding) = crate::rig::Binding::read(path) else { return false };
            let _ = binding.resolve(&small_mesh(), path);
            true
        }
        Target::Model => {
            let Ok(model) = crate::model::FactorModel::load(path) else { return false };
            let values = vec![1.0; model.factors.len()];
            let pose = model.synthesize(&values);
            let z = faer::Mat::<f64>::zeros(1, model.variables.len());
            let scores = crate::model::score_standardized(&model, z.as_ref());
            pose.len() == model.variables.len() && scores.ncols() == model.factors.len()
        }
        Target::Speech => crate::speech::SpeechModel::load(path).is_ok(),
        Target::Track => {
            let Ok(track) = crate::anim::Track::read(path) else { return false };
            // An accepted track must evaluate to finite values everywhere, before, inside and after it.
            let end = track.end_s();
            for t in [-1.0, 0.0, end * 0.5, end, end + 1.0] {
                for curve in &track.curves {
                    let v = curve.value_at(t);
                    assert!(v.is_finite(), "{} is {v} at {t} s in an accepted track", curve.factor);
                }
            }
            true
        }
        Target::Labels => {
            let Ok(intervals) = crate::anim::read_labels(path, None) else { return false };
            crate::speech::phoneset::map_labels(&intervals, crate::speech::PhoneSet::Auto).is_ok()
        }
        Target::Wav => crate::output::wav_duration(path).is_ok(),
    }
}

/// A 3×3-vertex grid, enough for a binding's vertex indices, parts and lip contour to be checked
/// against a mesh.
fn small_mesh() -> crate::rig::Mesh {
    let positions = (0..9).map(|i| [(i % 3) as f32, (i / 3) as f32, 0.0]).collect();
    let triangles = (0..2)
        .flat_map(|r| {
            (0..2).flat_map(move |c| {
                let v = r * 3 + c;
                [[v, v + 1, v + 4], [v, v + 4, v + 3]]
            })
        })
        .collect();
    crate::rig::Mesh::new(positions, triangles, vec![], None)
}
