//! glTF export: read back with the `gltf` crate, the morph targets reproduce the compute shader's
//! deformation, and the animation reproduces the manipulated track (its sampler evaluated here as
//! the glTF specification defines it); Khronos glTF-Validator finds nothing to report.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use facefactor::anim::{Manipulation, Manipulations, Track};
use facefactor::appearance;
use facefactor::export::{self, Face, Options};
use facefactor::gpu::FaceRenderer;
use facefactor::rig::{self, Rig, Units};
use facefactor::scene;
use facefactor::synth;

use crate::gpu::{gpu, speaker};
use crate::util::{HPRC_FIT, Lcg, blender, hprc_dir, ict_dir, ict_rig, ok, tempdir, write_wav};

fn metres(units: Units) -> f32 {
    match units {
        Units::Mm => 0.001,
        Units::Cm => 0.01,
        Units::M => 1.0,
    }
}

/// Exports `rig` driven by the speaker's model, reads the GLB back and compares base + Σ w_k ·
/// target_k with the compute shader's deformation at 20 random factor vectors.
fn positions_match_the_gpu(rig: Rig, sparse: bool) {
    let gpu = gpu();
    let model = speaker();
    let basis = rig.drive(&model).unwrap();
    let mesh = &rig.mesh;
    let look = appearance::look(mesh, Some(&rig.binding), &[]);
    let renderer =
        FaceRenderer::new(&gpu, &scene::face_buffers(mesh, &look, &basis.basis, &[], basis.factors, &[], &[]), 1);
    let names: Vec<String> = model.factors.iter().map(|f| f.name.clone()).collect();
    let face =
        Face { mesh, look: &look, basis: &basis, units: rig.binding.units, factor_names: &names, carriage: None };
    let options = Options { sparse, ..Options::default() };
    let document = export::build(&face, None, serde_json::json!({}), &options).unwrap();
    let dir = tempdir();
    let path = dir.path().join("face.glb");
    export::write(&document, &path).unwrap();
    let (gltf, buffers, _) = gltf::import(&path).unwrap();

    // Every written vertex is found among the mesh's by its rest position (exact bits in metres).
    let scale = metres(rig.binding.units);
    let mut by_position: HashMap<[u32; 3], Vec<usize>> = HashMap::new();
    for (v, p) in mesh.positions.iter().enumerate() {
        by_position.entry(p.map(|c| (c * scale).to_bits())).or_default().push(v);
    }
    struct Primitive {
        rest: Vec<[f32; 3]>,
        targets: Vec<Vec<[f32; 3]>>,
        vertices: Vec<Vec<usize>>,
    }
    let mesh_json = gltf.meshes().next().expect("one mesh");
    let extras: serde_json::Value = serde_json::from_str(mesh_json.extras().as_ref().unwrap().get()).unwrap();
    assert_eq!(extras["targetNames"], serde_json::json!(names));
    assert_eq!(mesh_json.weights(), Some(&[0.0f32; 5][..]));
    let mut primitives = Vec::new();
    let mut empty_targets = 0;
    for p in mesh_json.primitives() {
        let reader = p.reader(|b| Some(&buffers[b.index()]));
        let rest: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
        let targets: Vec<Vec<[f32; 3]>> = reader
            .read_morph_targets()
            .map(|(positions, _, _)| positions.expect("a POSITION target").collect::<Vec<_>>())
            .collect();
        empty_targets += targets.iter().filter(|t| t.iter().all(|d| *d == [0.0; 3])).count();
        assert_eq!(targets.len(), names.len(), "every primitive has one target per factor");
        let vertices = rest
            .iter()
            .map(|q| by_position.get(&q.map(f32::to_bits)).cloned().expect("a vertex of the mesh"))
            .collect();
        primitives.push(Primitive { rest, targets, vertices });
    }
    assert!(primitives.len() >= 3, "skin, eyes and teeth are separate primitives");
    assert!(empty_targets > 0, "a part no factor moves (the eyes) carries no target data");

    let mut rng = Lcg(7);
    let mut worst = 0.0f32;
    for _ in 0..20 {
        let values: Vec<f32> = (0..names.len()).map(|_| (rng.uniform() * 6.0 - 3.0) as f32).collect();
        renderer.set_factors(&gpu, &values);
        let deformed = renderer.read_deformed(&gpu).unwrap().positions;
        for p in &primitives {
            for (i, candidates) in p.vertices.iter().enumerate() {
                let mut q = p.rest[i];
                for (k, w) in values.iter().enumerate() {
                    for a in 0..3 {
                        q[a] += w * p.targets[k][i][a];
                    }
                }
                // Coincident vertices (seams) may move differently: the closest is the one.
                let error = candidates
                    .iter()
                    .map(|&v| (0..3).map(|a| (deformed[v][a] * scale - q[a]).abs()).fold(0.0, f32::max))
                    .fold(f32::MAX, f32::min);
                worst = worst.max(error);
            }
        }
    }
    assert!(worst < 1e-6, "GLB morph targets vs the compute shader: {worst} m");
}

#[test]
fn the_default_heads_morph_targets_equal_the_compute_shader() {
    let (mesh, binding) = synth::default_face_with_binding();
    positions_match_the_gpu(Rig::new(mesh, &binding, Path::new("default")).unwrap(), true);
}

#[test]
fn the_ict_heads_morph_targets_equal_the_compute_shader() {
    let Some(rig) = ict_rig() else { return };
    positions_match_the_gpu(rig, false);
}

/// A glTF weights sampler evaluated as the specification defines it.
fn sample(interpolation: gltf::animation::Interpolation, times: &[f32], outputs: &[f32], k: usize, t: f32) -> Vec<f32> {
    use gltf::animation::Interpolation::*;
    let cubic = interpolation == CubicSpline;
    let value = |i: usize| -> &[f32] {
        let at = if cubic { (3 * i + 1) * k } else { i * k };
        &outputs[at..at + k]
    };
    let n = times.len();
    if t <= times[0] {
        return value(0).to_vec();
    }
    if t >= times[n - 1] {
        return value(n - 1).to_vec();
    }
    let i = times.partition_point(|&x| x <= t) - 1;
    let td = times[i + 1] - times[i];
    let s = (t - times[i]) / td;
    match interpolation {
        Step => value(i).to_vec(),
        Linear => (0..k).map(|f| value(i)[f] + s * (value(i + 1)[f] - value(i)[f])).collect(),
        CubicSpline => {
            let out_tangent = &outputs[(3 * i + 2) * k..(3 * i + 3) * k];
            let in_tangent = &outputs[(3 * (i + 1)) * k..(3 * (i + 1) + 1) * k];
            let (s2, s3) = (s * s, s * s * s);
            (0..k)
                .map(|f| {
                    (2.0 * s3 - 3.0 * s2 + 1.0) * value(i)[f]
                        + td * (s3 - 2.0 * s2 + s) * out_tangent[f]
                        + (-2.0 * s3 + 3.0 * s2) * value(i + 1)[f]
                        + td * (s3 - s2) * in_tangent[f]
                })
                .collect()
        }
    }
}

/// Exports `track` with `manipulations` and checks the animation at every frame time (and
/// between) against the track as `sequence` plays it. Returns the sampler's interpolation.
fn animation_matches_the_track(
    track_path: &Path,
    manipulations: &[Manipulation],
    resample: bool,
) -> (gltf::animation::Interpolation, usize) {
    let model = speaker();
    let names: Vec<String> = model.factors.iter().map(|f| f.name.clone()).collect();
    let track = Track::read(track_path).unwrap().for_factors(&names).unwrap();
    let manipulate = Manipulations::resolve(manipulations, &model).unwrap();
    let fps = 30.0;
    let animation = export::animation::weights(&track, &manipulate, names.len(), fps, resample, None);
    let (mesh, binding) = synth::default_face_with_binding();
    let rig = Rig::new(mesh, &binding, Path::new("default")).unwrap();
    let basis = rig.drive(&model).unwrap();
    let look = appearance::look(&rig.mesh, Some(&rig.binding), &[]);
    let face = Face {
        mesh: &rig.mesh,
        look: &look,
        basis: &basis,
        units: rig.binding.units,
        factor_names: &names,
        carriage: None,
    };
    let options = Options { morph_normals: false, parts: vec!["skin".into()], ..Options::default() };
    let document = export::build(
        &face,
        Some(&export::Animation { weights: Some(animation.clone()), joints: None }),
        serde_json::json!({}),
        &options,
    )
    .unwrap();
    let dir = tempdir();
    let path = dir.path().join("face.gltf");
    export::write(&document, &path).unwrap();
    let (gltf, buffers, _) = gltf::import(&path).unwrap();

    let clip = gltf.animations().next().expect("one animation");
    let channel = clip.channels().next().expect("one channel");
    assert_eq!(channel.target().property(), gltf::animation::Property::MorphTargetWeights);
    assert!(channel.target().node().mesh().is_some(), "it drives the face's node");
    let reader = channel.reader(|b| Some(&buffers[b.index()]));
    let times: Vec<f32> = reader.read_inputs().unwrap().collect();
    let outputs: Vec<f32> = match reader.read_outputs().unwrap() {
        gltf::animation::util::ReadOutputs::MorphTargetWeights(w) => w.into_f32().collect(),
        _ => panic!("weights"),
    };
    let interpolation = channel.sampler().interpolation();
    let end = times[times.len() - 1] as f64;
    let frames = (end * fps + 1e-9).floor() as usize + 1;
    let mut worst = 0.0f64;
    for i in 0..frames {
        // Frame times, and (for tracks kept exactly) times between them.
        for t in [i as f64 / fps, (i as f64 + 0.37) / fps] {
            if animation.resampled && t != i as f64 / fps || t > end {
                continue;
            }
            let mut expected = track.values_at(t);
            manipulate.apply(&mut expected);
            let got = sample(interpolation, &times, &outputs, names.len(), t as f32);
            for (e, g) in expected.iter().zip(&got) {
                worst = worst.max((e - *g as f64).abs());
            }
        }
    }
    assert!(worst < 1e-4, "{}: animation vs track: {worst} σ", track_path.display());
    (interpolation, times.len())
}

fn write_keys(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn the_animation_equals_the_manipulated_track() {
    use gltf::animation::Interpolation::*;
    let dir = tempdir();
    // Smooth and linear keys on different factors at different times: one exact cubic spline.
    let mixed = write_keys(
        dir.path(),
        "mixed.json",
        r#"{"keys":[
            {"time":0,"values":{"f1":0,"f4":0.5},"interpolation":"smooth"},
            {"time":0.4,"values":{"f1":-2.5},"interpolation":"smooth"},
            {"time":0.75,"values":{"f4":-1.5,"f2":1},"interpolation":"linear"},
            {"time":1.1,"values":{"f1":0.8,"f4":2},"interpolation":"smooth"},
            {"time":1.6,"values":{"f1":-1,"f2":0,"f4":0}}]}"#,
    );
    let manipulations = [
        Manipulation::Scale { factor: "f1".into(), by: 1.5 },
        Manipulation::Offset { factor: "f4".into(), by: -0.5 },
        Manipulation::Freeze { factors: vec!["f5".into()], value: 1.0 },
    ];
    assert_eq!(animation_matches_the_track(&mixed, &manipulations, false), (CubicSpline, 5));
    // Linear and step tracks stay linear and step, at their own keys.
    let linear = write_keys(
        dir.path(),
        "linear.json",
        r#"{"keys":[{"time":0,"values":{"f1":0},"interpolation":"linear"},
            {"time":0.3,"values":{"f1":-2},"interpolation":"linear"},{"time":0.9,"values":{"f1":1}}]}"#,
    );
    assert_eq!(animation_matches_the_track(&linear, &[], false), (Linear, 3));
    let step = write_keys(
        dir.path(),
        "step.json",
        r#"{"keys":[{"time":0,"values":{"f4":1},"interpolation":"step"},
            {"time":0.5,"values":{"f4":-1},"interpolation":"step"},{"time":1,"values":{"f4":0}}]}"#,
    );
    assert_eq!(animation_matches_the_track(&step, &manipulations, false), (Step, 3));
    // Steps mixed with smooth keys cannot share one sampler: sampled at the frame rate.
    let stepped = write_keys(
        dir.path(),
        "stepped.json",
        r#"{"keys":[{"time":0,"values":{"f4":1,"f1":0},"interpolation":"step"},
            {"time":0.5,"values":{"f1":-2},"interpolation":"smooth"},{"time":1,"values":{"f4":0,"f1":0}}]}"#,
    );
    assert_eq!(animation_matches_the_track(&stepped, &[], false), (Linear, 31));
    assert_eq!(animation_matches_the_track(&mixed, &[], true), (Linear, 49));
    // A scores CSV is keyed at its own rows.
    let csv = write_keys(dir.path(), "scores.csv", "frame,time,f1,f4\n0,0.01,0.5,0\n1,0.02,-1,0.25\n2,0.035,1.5,-2\n");
    assert_eq!(animation_matches_the_track(&csv, &manipulations, false), (Linear, 3));
}

/// Runs Khronos glTF-Validator on files: nothing to report.
fn validate(files: &[PathBuf]) {
    let web = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/web");
    assert!(
        web.join("node_modules/gltf-validator").is_dir(),
        "glTF-Validator is missing: run `npm ci --prefix tests/web` (.ci/run does)"
    );
    let out = std::process::Command::new("node")
        .arg(web.join("validate.mjs"))
        .args(files)
        .output()
        .expect("node runs (Debian's nodejs)");
    let report = String::from_utf8_lossy(&out.stdout);
    for line in report.lines() {
        let r: serde_json::Value = serde_json::from_str(line).unwrap();
        assert_eq!((r["errors"].as_u64(), r["warnings"].as_u64()), (Some(0), Some(0)), "{line}");
        assert_eq!(r["infos"].as_u64(), Some(0), "{line}");
    }
    assert_eq!(report.lines().count(), files.len(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success());
}

#[test]
fn the_khronos_validator_passes_every_export() {
    let dir = tempdir();
    let d = |name: &str| dir.path().join(name);
    let text = |p: &Path| p.to_str().unwrap().to_string();
    let keys = write_keys(
        dir.path(),
        "keys.json",
        r#"{"keys":[{"time":0,"values":{"f1":0,"f4":0}},{"time":0.5,"values":{"f1":-2.5,"f4":1.5}},
            {"time":1,"values":{"f1":0,"f4":0}}]}"#,
    );
    let channels = write_keys(
        dir.path(),
        "channels.json",
        r#"{"keys":[{"time":0,"values":{"f1":0,"blink":0,"head_yaw":0,"gaze_yaw":0}},
            {"time":0.5,"values":{"f1":-2.5,"blink":1,"head_yaw":20,"gaze_yaw":10}},
            {"time":1,"values":{"f1":0.5,"blink":0,"head_yaw":0,"gaze_yaw":0}}]}"#,
    );
    let mut files = vec![d("default.glb"), d("default.gltf"), d("unit.glb"), d("still.glb")];
    ok(&["export", "--track", &text(&keys), "-o", &text(&files[0])]);
    ok(&["export", "--track", &text(&channels), "--weights", "unit", "-o", &text(&files[2])]);
    ok(&["export", "--track", &text(&channels), "--channels", "false", "-o", &text(&files[3])]);
    ok(&["export", "--track", &text(&keys), "--sparse", "false", "--part", "skin", "-o", &text(&files[1])]);
    if let Some(ict) = ict_dir() {
        let binding = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/bindings/ict-facekit.json");
        let mesh = text(&ict.join("generic_neutral_mesh.obj"));
        files.push(d("ict.glb"));
        ok(&[
            "export",
            "--mesh",
            &mesh,
            "--binding",
            &text(&binding),
            "--track",
            &text(&keys),
            "-o",
            &text(&d("ict.glb")),
        ]);
    }
    if let Some(hprc) = hprc_dir() {
        let take = text(&hprc.join("F01_B01_S01_R01_N.ema.csv"));
        let (model, scores) = (text(&d("f01.json")), text(&d("f01-scores.csv")));
        ok(&[&["fit", take.as_str()][..], &HPRC_FIT, &["--markers", "UL,LL,ML,JAW,JAWL", "-o", &model]].concat());
        ok(&["scores", &model, &take, "-o", &scores]);
        let binding = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/bindings/default-face-hprc.json");
        files.push(d("f01.glb"));
        ok(&["export", &model, "--scores", &scores, "--binding", &text(&binding), "-o", &text(&d("f01.glb"))]);
    }
    validate(&files);
}

/// Runs a script of `tests/web` in node; the npm packages must be installed (`.ci/run` does).
fn node(script: &str, args: &[&str]) -> serde_json::Value {
    let web = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/web");
    assert!(
        web.join("node_modules/three").is_dir() && web.join("node_modules/gltf-validator").is_dir(),
        "the export checks' npm packages are missing: run `npm ci --prefix tests/web` (.ci/run does)"
    );
    let out = std::process::Command::new("node").arg(web.join(script)).args(args).output().expect("node runs");
    assert!(out.status.success(), "node {script}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{script}: {e}: {}", String::from_utf8_lossy(&out.stdout)))
}

#[test]
fn three_js_plays_the_exported_clip() {
    assert!(
        Path::new("/usr/lib/chromium/chromium").exists(),
        "headless Chromium is missing: install Debian's chromium (.ci/run does)"
    );
    let dir = tempdir();
    let keys = write_keys(
        dir.path(),
        "keys.json",
        r#"{"keys":[{"time":0,"values":{"f1":0,"f4":0,"blink":0,"head_yaw":0,"gaze_pitch":0}},
            {"time":0.5,"values":{"f1":-2.5,"f4":1.5,"blink":1,"head_yaw":20,"gaze_pitch":10}},
            {"time":1,"values":{"f1":0.5,"f4":-1,"blink":0.3,"head_yaw":-10,"gaze_pitch":0}, "interpolation":"linear"},
            {"time":1.4,"values":{"f1":0,"f4":0,"blink":0,"head_yaw":0,"gaze_pitch":0}}]}"#,
    );
    let glb = dir.path().join("face.glb");
    let text = |p: &Path| p.to_str().unwrap().to_string();
    ok(&["export", "--track", &text(&keys), "--scale", "f4=1.5", "--offset", "f5=0.5", "-o", &text(&glb)]);
    let times = [0.3, 0.8, 1.2];
    let report = node("three.mjs", &[&text(&glb), "0.3", "0.8", "1.2"]);
    assert_eq!(
        report["targetNames"],
        serde_json::json!(["f1", "f2", "f3", "f4", "f5"].iter().chain(&crate::util::LID_TARGETS).collect::<Vec<_>>())
    );
    assert_eq!(
        report["errors"].as_array().map(|e| e.iter().filter(|m| !m.to_string().contains("404")).count()),
        Some(0)
    );

    let model = speaker();
    let names: Vec<String> = model.factors.iter().map(|f| f.name.clone()).collect();
    let track = Track::read(&keys).unwrap().for_factors(&names).unwrap();
    let manipulate = Manipulations::resolve(
        &[Manipulation::Scale { factor: "f4".into(), by: 1.5 }, Manipulation::Offset { factor: "f5".into(), by: 0.5 }],
        &model,
    )
    .unwrap();
    let frames = report["frames"].as_array().unwrap();
    assert_eq!(frames.len(), times.len());
    let (mesh, binding) = synth::default_face_with_binding();
    let rig = Rig::new(mesh, &binding, Path::new("default")).unwrap();
    let carriage = scene::carriage_of(&rig, &appearance::look(&rig.mesh, Some(&rig.binding), &[]));
    let units = rig.binding.units;
    for (frame, &t) in frames.iter().zip(&times) {
        let mut expected = track.values_at(t);
        manipulate.apply(&mut expected);
        let channels = track.channels_at(t);
        expected.extend(export::lid_weights(&carriage, &channels, units).iter().map(|&w| f64::from(w)));
        // The head joint turns as the channels say; the eyes (under it) turn further, up.
        let quat = |q: &serde_json::Value| {
            let q: Vec<f32> = q.as_array().unwrap().iter().map(|c| c.as_f64().unwrap() as f32).collect();
            glam::Quat::from_xyzw(q[0], q[1], q[2], q[3])
        };
        let head = quat(&frame["joints"][0]);
        let want = glam::Quat::from_mat3(&channels.head_matrix().as_mat3());
        assert!(head.angle_between(want) < 1e-4, "three.js's head at {t} s: {head:?}, the channels {want:?}");
        let eye = quat(&frame["joints"][1]);
        let up = (head.inverse() * eye) * glam::Vec3::Z;
        let pitch = channels.gaze.unwrap()[1];
        assert!(
            (up.y.asin().to_degrees() as f64 - pitch).abs() < 1.5,
            "three.js's left eye at {t} s looks {up:?}, the channels {pitch}° up"
        );
        let meshes = frame["influences"].as_array().unwrap();
        assert!(meshes.len() >= 3, "every part is a morphed mesh in three.js");
        for influences in meshes {
            let got: Vec<f64> = influences.as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
            assert_eq!(got.len(), expected.len());
            for (g, e) in got.iter().zip(&expected) {
                assert!((g - e).abs() < 1e-4, "three.js at {t} s: {got:?}, the track {expected:?}");
            }
        }
    }
    let differ = report["differ"].as_f64().unwrap();
    assert!(differ > 0.01, "the renders at 0.3 s and 0.8 s differ ({:.1} % of pixels)", differ * 100.0);
}

#[test]
fn blenders_importer_plays_the_factors_as_facefactor_does() {
    assert!(
        Path::new("/usr/bin/blender").exists(),
        "Blender is missing: install Debian's blender and python3-numpy (.ci/run does)"
    );
    let model = speaker();
    let names: Vec<String> = model.factors.iter().map(|f| f.name.clone()).collect();
    let dir = tempdir();
    let keys = write_keys(
        dir.path(),
        "keys.json",
        r#"{"keys":[{"time":0,"values":{"f1":0,"f4":0}},{"time":0.5,"values":{"f1":-2.5,"f4":1.8}},
            {"time":1,"values":{"f1":0.5,"f4":-1.5,"f5":-2}, "interpolation":"linear"},{"time":1.4,"values":{"f1":0,"f4":0,"f5":0}}]}"#,
    );
    let track = Track::read(&keys).unwrap().for_factors(&names).unwrap();
    let manipulate = Manipulations::default();
    let animation = export::animation::weights(&track, &manipulate, names.len(), 30.0, false, None);
    let (mesh, binding) = synth::default_face_with_binding();
    let rig = Rig::new(mesh, &binding, Path::new("default")).unwrap();
    let basis = rig.drive(&model).unwrap();
    let look = appearance::look(&rig.mesh, Some(&rig.binding), &[]);
    let face = Face {
        mesh: &rig.mesh,
        look: &look,
        basis: &basis,
        units: rig.binding.units,
        factor_names: &names,
        carriage: None,
    };
    let document = export::build(
        &face,
        Some(&export::Animation { weights: Some(animation.clone()), joints: None }),
        serde_json::json!({}),
        &Options::default(),
    )
    .unwrap();
    let glb = dir.path().join("face.glb");
    export::write(&document, &glb).unwrap();

    let out = dir.path().join("blender.json");
    let times = [0.5, 0.8, 1.0];
    let run = blender(
        "check.py",
        &[glb.as_os_str(), out.as_os_str(), "30".as_ref(), "0.5".as_ref(), "0.8".as_ref(), "1.0".as_ref()],
    );
    assert!(out.exists(), "Blender wrote no report:\n{}", String::from_utf8_lossy(&run.stdout));
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let objects = report["objects"].as_array().unwrap();
    assert_eq!(objects.len(), 1, "one object with the factors' shape keys");
    let object = &objects[0];
    assert_eq!(object["shape_keys"], serde_json::json!(names), "one shape key per factor, named as the factors");

    let scale = metres(rig.binding.units);
    let mut by_position: HashMap<[u32; 3], usize> = HashMap::new();
    for (v, p) in rig.mesh.positions.iter().enumerate() {
        by_position.insert(p.map(|c| (c * scale).to_bits()), v);
    }
    // Blender is +z up: a glTF point (x, y, z) is (x, -z, y) there.
    let to_gltf = |b: &serde_json::Value| {
        let c: Vec<f32> = b.as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32).collect();
        [c[0], c[2], -c[1]]
    };
    let rest: Vec<[f32; 3]> = object["rest"].as_array().unwrap().iter().map(to_gltf).collect();
    let vertex: Vec<Option<usize>> = rest.iter().map(|p| by_position.get(&p.map(f32::to_bits)).copied()).collect();
    let found = vertex.iter().filter(|v| v.is_some()).count();
    assert!(found as f64 > 0.99 * rest.len() as f64, "{found} of {} vertices found by position", rest.len());
    for (i, &t) in times.iter().enumerate() {
        let values = track.values_at(t);
        for (k, name) in names.iter().enumerate() {
            let curve = &object["curves"][format!("key_blocks[\"{name}\"].value")];
            if let Some(v) = curve[i].as_f64() {
                assert!((v - values[k]).abs() < 1e-3, "{name} at {t} s: Blender {v}, the track {}", values[k]);
            } else {
                assert_eq!(values[k], 0.0, "{name} has no curve in Blender");
            }
        }
        let values: Vec<f32> = values.iter().map(|&v| v as f32).collect();
        let expected = basis.deform(&rig.mesh.positions, &values);
        let evaluated = object["evaluated"][i].as_array().unwrap();
        let mut worst = 0.0f32;
        for (b, v) in evaluated.iter().zip(&vertex) {
            let Some(v) = v else { continue };
            let q = to_gltf(b);
            worst = worst.max((0..3).map(|a| (q[a] - expected[*v][a] * scale).abs()).fold(0.0, f32::max));
        }
        eprintln!("Blender at {t} s: {worst:e} m");
        assert!(worst < 1e-5, "Blender's evaluated mesh at {t} s is {worst} m from facefactor's");
    }
}

#[test]
fn the_web_page_plays_face_and_audio_from_one_clock() {
    assert!(Path::new("/usr/lib/chromium/chromium").exists(), "headless Chromium is missing (.ci/run installs it)");
    let dir = tempdir();
    let text = |p: &Path| p.to_str().unwrap().to_string();
    let keys = write_keys(
        dir.path(),
        "keys.json",
        r#"{"keys":[{"time":0,"values":{"f1":0}},{"time":1.2,"values":{"f1":-2.5}},{"time":2.4,"values":{"f1":0}}]}"#,
    );
    // 2.4 s, so that even a loaded 2-core machine's software-rendered Chromium draws enough
    // frames to check (1.2 s once gave only 4).
    let wav = dir.path().join("tone.wav");
    write_wav(&wav, 2.4);
    let site = dir.path().join("site");
    ok(&["export", "--track", &text(&keys), "--html", &text(&site), "--audio", &text(&wav), "--three", "/three/"]);
    for name in ["index.html", "face.glb", "audio.wav"] {
        assert!(site.join(name).is_file(), "{name} written");
    }
    let report = node("page.mjs", &[&text(&site)]);
    assert_eq!(report["errors"], serde_json::json!([]), "the page loads three.js, the face and the audio");
    let duration = report["duration"].as_f64().unwrap();
    assert!((duration - 2.4).abs() < 1e-3, "the page plays the audio's 2.4 s ({duration})");
    let frames: Vec<(f64, f64)> = report["run"]["frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| (f["audio"].as_f64().unwrap(), f["animation"].as_f64().unwrap()))
        .collect();
    assert!(frames.len() >= 5, "{} frames", frames.len());
    // Each frame shows the audio clock's time when it began: when it is on screen the sound is at
    // most one frame ahead (the page's own frame interval, or 1/30 s if it runs faster).
    let mut intervals: Vec<f64> = frames.windows(2).map(|w| w[1].0 - w[0].0).collect();
    intervals.sort_by(f64::total_cmp);
    let frame = intervals[intervals.len() / 2].max(1.0 / 30.0);
    for w in frames.windows(2) {
        let (audio, animation) = w[0];
        if (0.0..=duration).contains(&audio) {
            assert!((audio - animation).abs() <= frame, "face {animation} s, audio {audio} s (frame {frame} s)");
        }
        assert!(w[1].1 >= w[0].1, "the animation never runs backwards");
    }
    assert!((frames.last().unwrap().1 - duration).abs() < 1e-3, "it plays to the end");
}

#[test]
fn a_texture_travels_with_its_uvs() {
    let dir = tempdir();
    let source = dir.path().join("checker.glb");
    std::fs::write(&source, crate::look::checker_glb(4)).unwrap();
    let mesh = rig::read_mesh(&source).unwrap();
    let look = appearance::look(&mesh, None, &[]);
    let still = facefactor::rig::FaceBasis {
        factors: 0,
        basis: Vec::new(),
        marker_rest: Vec::new(),
        marker_motion: Vec::new(),
        registration: facefactor::rig::Similarity {
            scale: 1.0,
            rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            from: [0.0; 3],
            to: [0.0; 3],
            rms_residual: 0.0,
        },
        lip_contact: None,
    };
    let face = Face { mesh: &mesh, look: &look, basis: &still, units: Units::M, factor_names: &[], carriage: None };
    let document = export::build(&face, None, serde_json::json!({}), &Options::default()).unwrap();
    let out = dir.path().join("out.glb");
    export::write(&document, &out).unwrap();
    let (gltf, buffers, images) = gltf::import(&out).unwrap();
    let material = gltf.materials().next().unwrap();
    let info = material.pbr_metallic_roughness().base_color_texture().expect("the base-colour texture");
    assert_eq!(info.tex_coord(), 0);
    let image = &images[info.texture().source().index()];
    assert_eq!((image.width, image.height), (4, 4));
    for (i, px) in image.pixels.chunks(4).enumerate() {
        let white = (i % 4 + i / 4) % 2 == 0;
        assert_eq!(px[0], if white { 255 } else { 0 }, "texel {i}");
    }
    let primitive = gltf.meshes().next().unwrap().primitives().next().unwrap();
    let reader = primitive.reader(|b| Some(&buffers[b.index()]));
    let uvs: Vec<[f32; 2]> = reader.read_tex_coords(0).expect("TEXCOORD_0").into_f32().collect();
    let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
    for (p, uv) in positions.iter().zip(&uvs) {
        assert_eq!(*uv, [(p[0] + 1.0) / 2.0, (1.0 - p[1]) / 2.0], "each corner keeps its UV");
    }
    validate(&[out]);
}

#[test]
fn a_track_that_presses_the_lips_together_is_exported_held_at_their_contact() {
    let model = speaker();
    let names: Vec<String> = model.factors.iter().map(|f| f.name.clone()).collect();
    let contact = rig::LipContact::of(&model).expect("the built-in speaker's lips meet");
    let c: Vec<f32> = model.lip_closure.as_ref().unwrap().scores.iter().map(|&s| s as f32).collect();
    let dir = tempdir();
    // An /m/ pressed past contact at 0.5 s between two open vowels; and the same with the lips apart.
    let keys = |f5: f32| {
        format!(
            r#"{{"keys":[{{"time":0,"values":{{"f1":-1.5,"f5":0}}}},{{"time":0.5,"values":{{"f1":{},"f5":{f5}}}}},{{"time":1,"values":{{"f1":-1.5,"f5":0}}}}]}}"#,
            c[0]
        )
    };
    let read = |name: &str, f5: f32| {
        Track::read(&write_keys(dir.path(), name, &keys(f5))).unwrap().for_factors(&names).unwrap()
    };
    let (pressed, apart) = (read("pressed.json", -4.0), read("apart.json", 0.5));
    let manipulate = Manipulations::default();
    let held = export::animation::weights(&pressed, &manipulate, names.len(), 30.0, false, Some(&contact));
    assert!(held.resampled && held.lips_held, "sampled at the frame rate, held");
    assert_eq!(held.times.len(), 31);
    let k = names.len();
    let mut touched = 0;
    for (i, sample) in held.outputs.chunks(k).enumerate() {
        let t = i as f64 / 30.0;
        let scored: Vec<f32> =
            (0..k).map(|f| pressed.curves()[f].as_ref().map_or(0.0, |c| c.value_at(t)) as f32).collect();
        assert!(contact.past(sample) < 1e-4, "{t} s: past the contact by {}", contact.past(sample));
        assert_eq!(sample[..3], scored[..3], "{t} s: the jaw as scored");
        if contact.past(&scored) > 0.0 {
            touched += 1;
        } else {
            assert_eq!(sample, &scored[..], "{t} s: lips apart, as scored");
        }
    }
    assert!(touched >= 3, "{touched} samples pressed the lips");
    // Lips apart throughout: the track's own keys; without a contact too.
    let kept = export::animation::weights(&apart, &manipulate, k, 30.0, false, Some(&contact));
    assert!(!kept.resampled && !kept.lips_held && kept.times.len() == 3);
    let exact = export::animation::weights(&pressed, &manipulate, k, 30.0, false, None);
    assert!(!exact.resampled && exact.times.len() == 3);
}

/// What facefactor draws per fragment travels as glTF can carry it: ICT's lash cards fade from
/// root to tip in COLOR_0's alpha (as solid cards they ringed the eyes in black), and its irises
/// are a texture of the shader's ramp by radius, their vertex colours the occlusion alone.
#[test]
fn lashes_fade_and_irises_are_textures_in_the_glb() {
    let Some(rig) = ict_rig() else { return };
    let model = speaker();
    let names: Vec<String> = model.factors.iter().map(|f| f.name.clone()).collect();
    let basis = rig.drive(&model).unwrap();
    let look = appearance::look(&rig.mesh, Some(&rig.binding), &scene::occlusion_poses(&rig, &basis));
    let face = Face {
        mesh: &rig.mesh,
        look: &look,
        basis: &basis,
        units: rig.binding.units,
        factor_names: &names,
        carriage: None,
    };
    let document = export::build(&face, None, serde_json::json!({}), &Options::default()).unwrap();
    let dir = tempdir();
    let path = dir.path().join("ict.glb");
    export::write(&document, &path).unwrap();
    let (gltf, buffers, _) = gltf::import(&path).unwrap();
    let (mut lashes, mut irises) = (0, 0);
    for p in gltf.meshes().next().unwrap().primitives() {
        let name = p.material().name().unwrap_or_default().to_lowercase();
        let reader = p.reader(|b| Some(&buffers[b.index()]));
        let colors: Vec<[f32; 4]> = reader.read_colors(0).unwrap().into_rgba_f32().collect();
        if name.contains("lash") {
            lashes += 1;
            let (lo, hi) = colors.iter().fold((1.0f32, 0.0f32), |(lo, hi), c| (lo.min(c[3]), hi.max(c[3])));
            assert!(lo < 0.05 && hi > 0.95, "{name}: alpha from the root (1) to the tip (0): {lo} … {hi}");
        } else if name.contains("iris") {
            irises += 1;
            assert!(p.material().pbr_metallic_roughness().base_color_texture().is_some(), "{name}: a texture");
            assert!(reader.read_tex_coords(0).is_some(), "{name}: its uvs");
            assert!(colors.iter().all(|c| c[0] == c[1] && c[1] == c[2] && c[3] == 1.0), "{name}: occlusion only");
        } else {
            assert!(colors.iter().all(|c| c[3] == 1.0), "{name}: opaque vertex colours");
        }
    }
    assert_eq!((lashes, irises), (1, 2), "ICT's lashes and two irises");
}

/// A frame of the GLB in three.js and in Blender (Cycles), lit as facefactor lights the face,
/// shows the skin's colour within ΔE 10 (CIE76) of facefactor's own frame of the same pose, on
/// both heads (measured by `scripts/skin-delta-e` on the forehead and cheeks).
#[test]
fn three_js_and_blender_show_facefactors_skin_colour() {
    assert!(Path::new("/usr/bin/blender").exists(), "Blender is missing (.ci/run installs it)");
    let dir = tempdir();
    let text = |p: &Path| p.to_str().unwrap().to_string();
    let hold = write_keys(
        dir.path(),
        "hold.json",
        r#"{"keys":[{"time":0,"values":{"f1":-2.5,"f4":1.5}},{"time":1,"values":{"f1":-2.5,"f4":1.5}}]}"#,
    );
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut heads = vec![("default", Vec::new())];
    if let Some(ict) = ict_dir() {
        let binding = text(&root.join("assets/bindings/ict-facekit.json"));
        heads.push((
            "ict",
            vec!["--mesh".to_string(), text(&ict.join("generic_neutral_mesh.obj")), "--binding".into(), binding],
        ));
    }
    for (head, mesh) in heads {
        let mesh: Vec<&str> = mesh.iter().map(String::as_str).collect();
        let d = |name: &str| text(&dir.path().join(format!("{head}-{name}")));
        ok(&[
            &["render"][..],
            &mesh,
            &["--set", "f1=-2.5,f4=1.5", "--gaze", "ahead", "--shot", "face", "--size", "400x400", "-o", &d("ff.png")],
        ]
        .concat());
        ok(&[&["export"][..], &mesh, &["--track", &text(&hold), "-o", &d("face.glb")]].concat());
        let three = dir.path().join(format!("{head}-three"));
        std::fs::create_dir_all(&three).unwrap();
        let out = std::process::Command::new("node")
            .env("OUT_DIR", &three)
            .arg(root.join("tests/web/three.mjs"))
            .args([&d("face.glb"), "0.5"])
            .output()
            .expect("node runs");
        assert!(out.status.success(), "three.js: {}", String::from_utf8_lossy(&out.stderr));
        let blender = blender("render.py", &[d("face.glb"), d("blender.png"), "30".into(), "0.5".into(), "400".into()]);
        assert!(
            Path::new(&d("blender.png")).exists(),
            "Blender rendered nothing:\n{}",
            String::from_utf8_lossy(&blender.stdout)
        );
        let report = std::process::Command::new(root.join("scripts/skin-delta-e"))
            .args([&d("ff.png"), &text(&three.join("three-0.500.png")), &d("blender.png")])
            .output()
            .expect("python3 runs");
        let report = String::from_utf8_lossy(&report.stdout).to_string();
        let deltas: Vec<f64> =
            report.lines().filter_map(|l| l.rsplit_once("ΔE76 ").and_then(|(_, v)| v.trim().parse().ok())).collect();
        eprintln!("{head}:\n{report}");
        assert_eq!(deltas.len(), 3, "{report}");
        assert!(deltas[1] < 10.0 && deltas[2] < 10.0, "{head}: three.js ΔE {} and Blender ΔE {}", deltas[1], deltas[2]);
    }
}
