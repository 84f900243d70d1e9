//! GPU face benchmark: per-frame times of the compute deformation alone, and of deform + render +
//! readback at 1280×720 and 1920×1080, for the default face and (when ../shared has it) the ICT
//! FaceKit head. `cargo bench --bench render`; prints one table, on whatever adapter wgpu picks.

use std::path::Path;
use std::time::Instant;

use facefactor::gpu::{Background, Canvas, Gpu, View};
use facefactor::rig::{self, Binding, Rig};
use facefactor::scene::Scene;
use facefactor::{builtin, model, synth};

/// Milliseconds per call of `f`, the median of 5 rounds of `n` calls after 3 warm-up calls.
fn per_frame(n: usize, mut f: impl FnMut(usize)) -> f64 {
    for i in 0..3 {
        f(i);
    }
    let mut rounds: Vec<f64> = (0..5)
        .map(|_| {
            let start = Instant::now();
            for i in 0..n {
                f(i);
            }
            start.elapsed().as_secs_f64() * 1e3 / n as f64
        })
        .collect();
    rounds.sort_by(f64::total_cmp);
    rounds[2]
}

fn bench(gpu: &Gpu, name: &str, rig: Rig, model: &model::FactorModel) {
    let vertices = rig.mesh.vertex_count();
    let basis = rig.drive(model).unwrap();
    let mut scene = Scene::new(gpu, rig, basis, 4);
    let values = |i: usize| {
        let t = i as f32 * 0.1;
        [2.0 * t.sin(), t.cos(), 0.5 * (2.0 * t).sin(), 1.5 * (0.7 * t).cos(), (1.3 * t).sin()]
    };
    let deform = per_frame(50, |i| {
        scene.renderer.set_factors(gpu, &values(i));
        scene.renderer.deform(gpu).unwrap();
    });
    let bg = Background::Color([0.02, 0.025, 0.03]);
    let mut row = vec![format!("{name} ({vertices} vertices)"), format!("{deform:.2}")];
    for size in [(1280, 720), (1920, 1080)] {
        let ms = per_frame(10, |i| {
            scene.render(gpu, &values(i), View::ThreeQuarter, Canvas { size, background: bg }, None).unwrap();
        });
        row.push(format!("{ms:.1}"));
    }
    println!("| {} |", row.join(" | "));
}

fn main() {
    let gpu = Gpu::new().expect("a Vulkan adapter");
    println!("adapter: {}", gpu.describe());
    let model = builtin::speaker_model(&synth::SpeakerConfig::default()).unwrap().0;
    println!("| mesh | deform (ms) | deform + render + readback 1280×720 (ms) | 1920×1080 (ms) |");
    println!("|---|---|---|---|");
    let (mesh, binding) = synth::default_face_with_binding();
    bench(&gpu, "default face", Rig::new(mesh, &binding, Path::new("default")).unwrap(), &model);
    let ict = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/ict-facekit/generic_neutral_mesh.obj");
    if ict.is_file() {
        let binding_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/bindings/ict-facekit.json");
        let binding = Binding::read(&binding_path).unwrap();
        let rig = Rig::new(rig::read_mesh(&ict).unwrap(), &binding, &binding_path).unwrap();
        bench(&gpu, "ICT FaceKit", rig, &model);
    } else {
        println!("(ICT FaceKit skipped: ../shared/data/ict-facekit is absent)");
    }
}
