//! The face on the GPU, through real Vulkan (lavapipe in CI): shaders validate, the compute pass
//! equals the CPU formula, renders match golden images and move where the factors say.
//!
//! Golden images live in `tests/golden/`; after a deliberate change of the renderer or the default
//! face, regenerate them with `FACEFACTOR_UPDATE_GOLDEN=1 cargo test golden` and look at them.

use std::path::{Path, PathBuf};

use facefactor::gpu::{Background, Canvas, Gpu, View};
use facefactor::rig::{self, Binding, Rig};
use facefactor::scene::{OverlayKind, Scene};
use facefactor::{model, synth};

use crate::util::ict_dir;

/// Per-channel tolerance of a golden comparison, and the share of pixels allowed beyond it
/// (rasterisers differ in edge coverage; lavapipe is deterministic).
const GOLDEN_TOLERANCE: u8 = 6;
const GOLDEN_OUTLIERS: f64 = 0.002;
const BACKGROUND: Background = Background::Color([0.02, 0.025, 0.03]);

pub fn gpu() -> Gpu {
    // Silence the harmless XDG_RUNTIME_DIR warning of the Vulkan loader.
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        let dir = std::env::temp_dir().join(format!("facefactor-xdg-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&dir);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
        }
        // SAFETY: set once, before any thread of this test reads the environment for Vulkan.
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", dir) };
    }
    Gpu::new().expect("a Vulkan device (install mesa-vulkan-drivers for lavapipe)")
}

pub fn speaker() -> model::FactorModel {
    crate::util::speaker_model(2400, 9).0
}

/// The default head driven by `model` as the commands drive it (the mesh's closed lips at the
/// model's lip closure, so f = 0 is the speaker's mean posture).
pub fn default_scene(gpu: &Gpu, model: &model::FactorModel) -> Scene {
    let (mesh, binding) = synth::default_face_with_binding();
    let mut rig = Rig::new(mesh, &binding, Path::new("default")).unwrap();
    let basis = rig.drive_from_closed_lips(model).unwrap();
    Scene::new(gpu, rig, basis, 4)
}

#[test]
fn every_shader_validates_with_naga() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut names: Vec<PathBuf> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    names.retain(|p| p.extension().is_some_and(|e| e == "wgsl") && !p.ends_with("common.wgsl"));
    assert_eq!(names.len(), facefactor::gpu::SHADERS.len(), "every shader is embedded");
    assert_eq!(std::fs::read_to_string(dir.join("common.wgsl")).unwrap(), facefactor::gpu::COMMON);
    for path in names {
        let source = std::fs::read_to_string(&path).unwrap();
        let embedded = facefactor::gpu::SHADERS.iter().find(|s| path.ends_with(s.0)).expect("embedded");
        assert_eq!(embedded.1, source);
        // As compiled: the common prelude, then the file.
        let composed = facefactor::gpu::shader(embedded.0);
        let module = naga::front::wgsl::parse_str(composed).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
            .validate(&module)
            .unwrap_or_else(|e| panic!("{}: {e:?}", path.display()));
    }
}

/// Area-weighted vertex normals, computed here independently of the shader.
/// Area-weighted vertex normals, a seam copy (the last `copied_from.len()` vertices) summing its
/// triangles with its original's.
fn cpu_normals(positions: &[[f32; 3]], triangles: &[[u32; 3]], copied_from: &[u32]) -> Vec<[f32; 3]> {
    let first_copy = positions.len() - copied_from.len();
    let original =
        |v: u32| if (v as usize) < first_copy { v as usize } else { copied_from[v as usize - first_copy] as usize };
    let mut n = vec![glam::Vec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|v| glam::Vec3::from(positions[v as usize]));
        let face = (b - a).cross(c - a);
        for &v in t {
            n[original(v)] += face;
        }
    }
    (0..positions.len() as u32).map(|v| n[original(v)].normalize_or(glam::Vec3::Z).to_array()).collect()
}

#[test]
fn the_compute_pass_equals_the_cpu_formula() {
    let gpu = gpu();
    let model = speaker();
    let scene = default_scene(&gpu, &model);
    let values = [-2.0, 1.5, -0.7, 2.5, -1.8];
    scene.renderer.set_factors(&gpu, &values);
    let facefactor::gpu::Deformed { positions, normals, .. } = scene.renderer.read_deformed(&gpu).unwrap();
    let expected = scene.basis.deform(&scene.rig.mesh.positions, &values);
    let moved = expected.iter().zip(&scene.rig.mesh.positions).filter(|(a, b)| a != b).count();
    assert!(moved > 5_000, "the factors move the face ({moved} vertices)");
    let worst = positions
        .iter()
        .zip(&expected)
        .map(|(g, c)| (0..3).map(|a| (g[a] - c[a]).abs()).fold(0.0, f32::max))
        .fold(0.0, f32::max);
    assert!(worst < 1e-4, "GPU vs CPU deformation: {worst} mm");
    let cpu = cpu_normals(&expected, &scene.rig.mesh.triangles, &scene.rig.mesh.copied_from);
    let worst_normal =
        normals.iter().zip(&cpu).map(|(g, c)| glam::Vec3::from(*g).dot(glam::Vec3::from(*c))).fold(1.0, f32::min);
    assert!(worst_normal > 0.9999, "normals agree to cos = {worst_normal}");
}

/// The occlusion is deformed with the positions: at the lips' contact it is what the bake found
/// with the lips closed, with the jaw open what it found open, so the teeth behind nearly closed
/// lips are dark and lit when the mouth opens.
#[test]
fn the_occlusion_follows_how_far_the_lips_are_apart() {
    let gpu = gpu();
    let model = speaker();
    let scene = default_scene(&gpu, &model);
    let contact = scene.basis.lip_contact.as_ref().expect("the speaker's lips meet");
    let [closed, open] = scene.look.pose_occlusion.as_slice() else { panic!("baked with the lips closed and open") };
    let mut wide = vec![0.0; scene.basis.factors];
    wide[0] = facefactor::scene::OPEN_JAW_SD;
    let drawn = |values: &[f32]| {
        scene.renderer.set_factors(&gpu, values);
        scene.renderer.read_deformed(&gpu).unwrap().occlusion
    };
    let (at_contact, at_open) = (drawn(contact.closure()), drawn(&wide));
    for (drawn, baked, pose) in [(&at_contact, closed, "closed"), (&at_open, open, "open")] {
        let worst = drawn.iter().zip(baked).map(|(d, b)| (d - b).abs()).fold(0.0, f32::max);
        assert!(worst < 1e-3, "the {pose} lips: drawn occlusion differs from the bake by {worst}");
    }
    let mesh = &scene.rig.mesh;
    let teeth: std::collections::BTreeSet<usize> = mesh
        .parts
        .iter()
        .filter(|p| p.name == "teeth")
        .flat_map(|p| mesh.triangles[p.first..p.first + p.count].iter().flatten().map(|&v| v as usize))
        .collect();
    assert!(teeth.len() > 100, "the default head has teeth ({} vertices)", teeth.len());
    let mean = |ao: &[f32]| teeth.iter().map(|&v| ao[v]).sum::<f32>() / teeth.len() as f32;
    let (dark, lit) = (mean(&at_contact), mean(&at_open));
    assert!(dark < 0.5 * lit, "the teeth: {dark:.3} behind closed lips, {lit:.3} with the jaw open");
}

fn golden(name: &str, image: &image::RgbaImage) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
    let path = dir.join(format!("{name}.png"));
    if std::env::var_os("FACEFACTOR_UPDATE_GOLDEN").is_some() {
        std::fs::create_dir_all(&dir).unwrap();
        image.save(&path).unwrap();
        eprintln!("updated {}", path.display());
        return;
    }
    let expected = image::open(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (create it with FACEFACTOR_UPDATE_GOLDEN=1)", path.display()))
        .to_rgba8();
    assert_eq!(expected.dimensions(), image.dimensions());
    let mut difference = image::RgbaImage::new(image.width(), image.height());
    let mut outliers = 0;
    for ((a, b), d) in image.pixels().zip(expected.pixels()).zip(difference.pixels_mut()) {
        let worst = (0..4).map(|c| a.0[c].abs_diff(b.0[c])).max().unwrap();
        if worst > GOLDEN_TOLERANCE {
            outliers += 1;
        }
        *d = image::Rgba([worst.saturating_mul(8), 0, 0, 255]);
    }
    let share = outliers as f64 / (image.width() * image.height()) as f64;
    if share > GOLDEN_OUTLIERS {
        image.save(dir.join(format!("{name}.actual.png"))).unwrap();
        difference.save(dir.join(format!("{name}.difference.png"))).unwrap();
        panic!(
            "{name}: {:.2} % of pixels differ by more than {GOLDEN_TOLERANCE} (see tests/golden/{name}.actual.png)",
            share * 100.0
        );
    }
}

#[test]
fn golden_renders_of_the_default_face() {
    let gpu = gpu();
    let model = speaker();
    let mut scene = default_scene(&gpu, &model);
    let rest = scene
        .render(&gpu, &[0.0; 5], View::ThreeQuarter, Canvas { size: (160, 120), background: BACKGROUND }, None)
        .unwrap();
    golden("default_rest_three_quarter", &rest);
    let open = scene.render(
        &gpu,
        &[-2.0, 0.0, 0.0, 0.0, 0.0],
        View::Front,
        Canvas { size: (160, 120), background: BACKGROUND },
        Some(&OverlayKind::Markers),
    );
    golden("default_f1_minus2_markers", &open.unwrap());
}

/// The image row where the front camera sees height `y_mm` of the face's front.
fn image_row(scene: &Scene, size: (u32, u32), y_mm: f32) -> u32 {
    let camera = scene.camera(View::Front, size);
    let clip = camera.view_proj(size.0 as f32 / size.1 as f32, 400.0) * glam::Vec4::new(0.0, y_mm, 80.0, 1.0);
    ((1.0 - clip.y / clip.w) * 0.5 * size.1 as f32) as u32
}

/// The image column of the point x mm across the front of the face, at the mouth's height.
fn image_column(scene: &Scene, size: (u32, u32), x_mm: f32) -> u32 {
    let camera = scene.camera(View::Front, size);
    let clip = camera.view_proj(size.0 as f32 / size.1 as f32, 400.0) * glam::Vec4::new(x_mm, -20.0, 80.0, 1.0);
    ((clip.x / clip.w + 1.0) * 0.5 * size.0 as f32) as u32
}

fn differs(a: &image::RgbaImage, b: &image::RgbaImage, rows: std::ops::Range<u32>) -> usize {
    differs_by(a, b, rows, 0)
}

/// Pixels in `rows` where a channel of `a` and `b` differ by more than `step`.
fn differs_by(a: &image::RgbaImage, b: &image::RgbaImage, rows: std::ops::Range<u32>, step: u8) -> usize {
    rows.flat_map(|y| (0..a.width()).map(move |x| (x, y)))
        .filter(|&(x, y)| a.get_pixel(x, y).0.iter().zip(b.get_pixel(x, y).0).any(|(p, q)| p.abs_diff(q) > step))
        .count()
}

#[test]
fn the_jaw_factor_moves_the_lower_face_only_and_renders_are_deterministic() {
    let gpu = gpu();
    let model = speaker();
    let mut scene = default_scene(&gpu, &model);
    let size = (256, 256);
    let mut at = |f1: f32| {
        scene
            .render(&gpu, &[f1, 0.0, 0.0, 0.0, 0.0], View::Front, Canvas { size, background: BACKGROUND }, None)
            .unwrap()
    };
    let (rest, up, down) = (at(0.0), at(2.0), at(-2.0));
    assert_eq!(rest, at(0.0), "the same values render the same image");
    // Image rows of the forehead (above the brows) and of the mouth and chin, from the camera.
    let row = |y_mm: f32| image_row(&scene, size, y_mm);
    let (forehead, brow, mouth, chin) = (row(95.0), row(60.0), row(-10.0), row(-75.0));
    for image in [&up, &down] {
        // Not a pixel of the forehead moves: none changes by more than a rounding step (the
        // jaw's motion can shift the shading of a pixel or two between the brows by 1 of 255).
        assert_eq!(differs_by(&rest, image, forehead..brow, 1), 0, "f1 leaves the forehead as it is");
        let lower = differs(&rest, image, mouth..chin);
        assert!(lower > 500, "f1 = ±2 changes the lower face ({lower} pixels)");
    }
}

/// Columns of the image with lip-coloured pixels in rows `rows` and columns `columns` (the lips
/// are redder than skin; the head's edges, where the light grazes, are left out).
fn lip_width(image: &image::RgbaImage, rows: std::ops::Range<u32>, columns: std::ops::Range<u32>) -> u32 {
    let lip = |p: &image::Rgba<u8>| p.0[0] as f32 > 1.38 * p.0[1] as f32 && p.0[0] > 120;
    let cols: Vec<u32> = columns.filter(|&x| rows.clone().any(|y| lip(image.get_pixel(x, y)))).collect();
    match (cols.first(), cols.last()) {
        (Some(a), Some(b)) => b - a + 1,
        _ => 0,
    }
}

#[test]
fn the_rounding_factor_changes_the_mouth_width() {
    let gpu = gpu();
    let model = speaker();
    let mut scene = default_scene(&gpu, &model);
    let size = (400, 400);
    let rows = image_row(&scene, size, -8.0)..image_row(&scene, size, -32.0);
    let columns = image_column(&scene, size, -50.0)..image_column(&scene, size, 50.0);
    let mut at = |f4: f32| {
        scene
            .render(&gpu, &[0.0, 0.0, 0.0, f4, 0.0], View::Front, Canvas { size, background: BACKGROUND }, None)
            .unwrap()
    };
    let width = |image: image::RgbaImage| lip_width(&image, rows.clone(), columns.clone());
    let (rest, plus, minus) = (width(at(0.0)), width(at(2.0)), width(at(-2.0)));
    assert!(rest > 40, "the lips are found ({rest} px)");
    // f4 is round/spread: one sign narrows the mouth, the other widens it.
    let (narrow, wide) = (plus.min(minus), plus.max(minus));
    assert!(narrow < rest && rest < wide && wide - narrow >= 6, "mouth width −2σ/0/+2σ: {minus} {rest} {plus} px");
    // The model's own marker motion says the same about the corners' distance.
    let corners = |v: f32| {
        let at = scene.basis.markers_at(&[0.0, 0.0, 0.0, v, 0.0]);
        let (l1, l7) = (scene.rig.binding.index_of("L1").unwrap(), scene.rig.binding.index_of("L7").unwrap());
        glam::Vec3::from(at[l1]).distance(glam::Vec3::from(at[l7]))
    };
    assert_eq!(corners(2.0) > corners(-2.0), plus > minus);
}

#[test]
fn the_ict_head_renders_with_its_binding() {
    let Some(ict) = ict_dir() else { return };
    let gpu = gpu();
    let binding_path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/bindings/ict-facekit.json");
    let mesh = rig::read_mesh(&ict.join("generic_neutral_mesh.obj")).unwrap();
    assert_eq!(mesh.vertex_count(), 26_719);
    let rig = Rig::new(mesh, &Binding::read(&binding_path).unwrap(), &binding_path).unwrap();
    let model = speaker();
    let basis = rig.drive(&model).unwrap();
    // mm of the speaker onto the head's cm: about a tenth.
    assert!((0.07..0.14).contains(&basis.registration.scale), "scale {}", basis.registration.scale);
    let mut scene = Scene::new(&gpu, rig, basis, 4);
    let rest =
        scene.render(&gpu, &[0.0; 5], View::Front, Canvas { size: (200, 200), background: BACKGROUND }, None).unwrap();
    let open = scene
        .render(
            &gpu,
            &[-2.5, 0.0, 0.0, 0.0, 0.0],
            View::Front,
            Canvas { size: (200, 200), background: BACKGROUND },
            None,
        )
        .unwrap();
    let bg = rest.get_pixel(0, 0).0;
    let face = rest.pixels().filter(|p| p.0 != bg).count() as f64 / 40_000.0;
    assert!((0.2..0.9).contains(&face), "the head covers {:.0} % of the image", face * 100.0);
    let changed = differs(&rest, &open, 0..200);
    assert!(changed > 300, "opening the jaw changes {changed} pixels");
}
