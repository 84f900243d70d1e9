//! Labiodentals where viewers look: at /f v/ the lower lip rises to the upper incisors. Measured
//! on both heads at the phones' midpoints of a said track ("Five fine vans fly over the valley",
//! eSpeak's voice and its phone times, the built-in speaker's speech model): the gap between the
//! lower lip's inner edge and the upper central incisors' edges, found here from the mesh's own
//! teeth material, as the GPU deformed them.

use std::path::{Path, PathBuf};

use facefactor::anim::{Channels, Track, read_labels};
use facefactor::gpu::{Background, Canvas, Gpu, View};
use facefactor::model::FactorModel;
use facefactor::rig::{self, Binding, Mesh, Rig};
use facefactor::scene::Scene;
use facefactor::{builtin, synth};
use glam::Vec3;

use crate::gpu::gpu;
use crate::util::{ict_dir, ok, tempdir};

const WORDS: &str = "Five fine vans fly over the valley";

/// The head driven as the commands drive it (the closed lips at the model's closure).
fn scene(gpu: &Gpu, mesh: Mesh, binding: &Binding, model: &FactorModel) -> Scene {
    let mut rig = Rig::new(mesh, binding, Path::new("binding")).unwrap();
    let basis = rig.drive_from_closed_lips(model).unwrap();
    Scene::new(gpu, rig, basis, 1)
}

/// Per upper central incisor (the head's left, then its right), its edge: the lowest vertex of
/// the teeth the jaw does not carry, within 1–7 mm of the midline on each side and 6 mm of the
/// foremost tooth.
fn incisor_edges(scene: &Scene) -> [Vec3; 2] {
    let mesh = &scene.rig.mesh;
    let mm = scene.rig.binding.units.per_mm();
    let carried: Vec<u32> = scene.rig.binding.jaw.as_ref().unwrap().carried.clone();
    let mut teeth: Vec<Vec3> = Vec::new();
    for part in mesh.parts.iter().filter(|p| p.material.to_lowercase().contains("teeth")) {
        for t in &mesh.triangles[part.first..part.first + part.count] {
            teeth.extend(t.iter().filter(|v| !carried.contains(v)).map(|&v| Vec3::from(mesh.positions[v as usize])));
        }
    }
    let foremost = teeth.iter().map(|p| p.z).fold(f32::MIN, f32::max);
    [1.0f32, -1.0].map(|side| {
        teeth
            .iter()
            .copied()
            .filter(|p| p.z > foremost - 6.0 * mm && (1.0 * mm..7.0 * mm).contains(&(side * p.x)))
            .min_by(|a, b| a.y.total_cmp(&b.y))
            .unwrap()
    })
}

/// Deforms the head at `values` and `channels`; the deformed positions.
fn deformed(gpu: &Gpu, scene: &mut Scene, values: &[f32], channels: Channels) -> Vec<[f32; 3]> {
    scene.channels = channels;
    scene
        .render(gpu, values, View::Front, Canvas { size: (64, 64), background: Background::Color([0.0; 3]) }, None)
        .unwrap();
    scene.renderer.read_deformed(gpu).unwrap().positions
}

/// The largest over both incisors of the distance (mm) from its edge to the lower lip's inner
/// edge as deformed.
fn gap_mm(scene: &Scene, positions: &[[f32; 3]], edges: &[Vec3; 2]) -> f32 {
    let lip = &scene.labiodental.as_ref().unwrap().lip_edge;
    let mm = scene.rig.binding.units.per_mm();
    edges
        .iter()
        .map(|e| lip.iter().map(|&v| Vec3::from(positions[v as usize]).distance(*e)).fold(f32::MAX, f32::min) / mm)
        .fold(0.0, f32::max)
}

/// The lip's edge the contact moves is the lower lip's: near the midline it falls as the jaw opens
/// (f1 at −2σ).
fn the_edge_is_the_lower_lip(gpu: &Gpu, scene: &mut Scene, head: &str) {
    let mm = scene.rig.binding.units.per_mm();
    let found = scene.labiodental.as_ref().unwrap_or_else(|| panic!("{head}: no labiodental contact found"));
    let lip = found.lip_edge.clone();
    let rest = &scene.rig.mesh.positions;
    let central: Vec<u32> = lip.iter().copied().filter(|&v| rest[v as usize][0].abs() < 5.0 * mm).collect();
    assert!(central.len() >= 3, "{head}: {} of the lip's edge near the midline", central.len());
    let rest = rest.clone();
    let open = deformed(gpu, scene, &[-2.0], Channels::default());
    for &v in &central {
        let fall = (rest[v as usize][1] - open[v as usize][1]) / mm;
        assert!(fall > 2.0, "{head}: vertex {v} of the lip's edge falls {fall:.2} mm as the jaw opens");
    }
}

#[test]
fn at_f_and_v_the_lower_lip_meets_the_upper_incisors_on_both_heads() {
    let dir = tempdir();
    let p = |name: &str| dir.path().join(name).display().to_string();
    let (labels, track) = (p("said.TextGrid"), p("track.csv"));
    ok(&["speak", "--text", WORDS, "--voice", "espeak", "--labels-out", &labels, "--fps", "100", "-o", &track]);
    let phones = read_labels(Path::new(&labels), Some("phones")).unwrap();
    let middles: Vec<(String, f64)> = phones
        .iter()
        .filter(|p| p.label == "F" || p.label == "V")
        .map(|p| (p.label.clone(), (p.start_s + p.end_s) / 2.0))
        .collect();
    assert!(middles.len() >= 6, "{middles:?}");
    let track = Track::read(Path::new(&track)).unwrap();
    let model = builtin::speaker_model(&synth::SpeakerConfig::default()).unwrap().0;
    let names: Vec<String> = model.factors.iter().map(|f| f.name.clone()).collect();
    let values_at = track.for_factors(&names).unwrap();

    let gpu = gpu();
    let (mesh, binding) = synth::default_face_with_binding();
    let mut heads = vec![("default head", scene(&gpu, mesh, &binding, &model))];
    if let Some(ict) = ict_dir() {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/bindings/ict-facekit.json");
        let mesh = rig::read_mesh(&ict.join("generic_neutral_mesh.obj")).unwrap();
        heads.push(("ICT", scene(&gpu, mesh, &Binding::read(&path).unwrap(), &model)));
    }
    for (head, scene) in &mut heads {
        the_edge_is_the_lower_lip(&gpu, scene, head);
        let edges = incisor_edges(scene);
        let mut without = Vec::new();
        for (phone, t) in &middles {
            let values: Vec<f32> = values_at.values_at(*t).iter().map(|v| *v as f32).collect();
            let channels = values_at.channels_at(*t);
            assert!(channels.labiodental > 0.95, "{head}: the said track's contact at /{phone}/ {t:.3} s");
            let touching = deformed(&gpu, scene, &values, channels);
            let gap = gap_mm(scene, &touching, &edges);
            let away = deformed(&gpu, scene, &values, Channels::default());
            let apart = gap_mm(scene, &away, &edges);
            eprintln!(
                "{head}: /{phone}/ at {t:.3} s: {gap:.2} mm from the incisors (without the contact {apart:.2} mm)"
            );
            assert!(gap < 1.0, "{head}: /{phone}/ at {t:.3} s: the lower lip is {gap:.2} mm from the upper incisors");
            without.push(apart);
        }
        // The contact is what closes the gap: without it the lip stays clear of the teeth.
        let mean = without.iter().sum::<f32>() / without.len() as f32;
        assert!(mean > 2.0, "{head}: without the contact the lip is {mean:.2} mm from the incisors on average");
    }
}
