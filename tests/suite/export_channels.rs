//! glTF export of the channels: a track's blinks (morph targets) and head and gaze (joints), read
//! back and evaluated here as the glTF specification defines morphing and skinning, reproduce the
//! compute shader's deformation of the same frames on both heads; the ± pair export plays in
//! Blender's own importer, as shipped, as facefactor draws it.

use std::collections::HashMap;
use std::path::Path;

use facefactor::anim::{Manipulations, Track};
use facefactor::export::{self, Face, Options, Weights};
use facefactor::rig::{Rig, Units};
use facefactor::scene::Scene;
use facefactor::synth;
use glam::{Mat4, Quat, Vec3};

use crate::gpu::{gpu, speaker};
use crate::util::tempdir;

const FPS: f64 = 30.0;

fn metres(units: Units) -> f32 {
    match units {
        Units::Mm => 0.001,
        Units::Cm => 0.01,
        Units::M => 1.0,
    }
}

/// Keys on the frame grid: the left eye shut with the head turned at 0.5 s, half blinks at 0.8 s,
/// the right eye shut with the jaw and lips moved at 1.0 s; the eyes as modelled.
const KEYS: &str = r#"{"keys":[
    {"time":0,"values":{"f1":0,"f4":0,"blink_l":0,"blink_r":0,"head_yaw":0,"head_pitch":0,"head_roll":0,"head_x":0,"head_z":0},"interpolation":"linear"},
    {"time":0.5,"values":{"f1":0,"f4":0,"blink_l":1,"blink_r":0,"head_yaw":25,"head_pitch":-10,"head_roll":6,"head_x":4,"head_z":-3},"interpolation":"linear"},
    {"time":0.8,"values":{"f1":-1,"f4":0.5,"blink_l":0.5,"blink_r":0.5,"head_yaw":10,"head_pitch":0,"head_roll":0,"head_x":0,"head_z":0},"interpolation":"linear"},
    {"time":1.0,"values":{"f1":0.8,"f4":-1,"blink_l":0,"blink_r":1,"head_yaw":-15,"head_pitch":12,"head_roll":0,"head_x":0,"head_z":0},"interpolation":"linear"}]}"#;

/// The eyes looking aside and up, the head turned, the right eye shut at 1.0 s.
const GAZE_KEYS: &str = r#"{"keys":[
    {"time":0,"values":{"f1":0,"blink_r":0,"head_yaw":0,"gaze_yaw":0,"gaze_pitch":0},"interpolation":"linear"},
    {"time":1.0,"values":{"f1":0.8,"blink_r":1,"head_yaw":-15,"gaze_yaw":-10,"gaze_pitch":12},"interpolation":"linear"}]}"#;

/// A glTF file read back: per primitive its rest positions, targets, joints and weights; the
/// animation's samplers; the skin's joints and inverse bind matrices; the nodes' rest TRS.
struct Read {
    gltf: gltf::Document,
    buffers: Vec<gltf::buffer::Data>,
}

impl Read {
    fn new(path: &Path) -> Read {
        let (gltf, buffers, _) = gltf::import(path).unwrap();
        Read { gltf, buffers }
    }

    /// Each node's world matrix at `t`, its TRS animated by the clip's linear samplers.
    fn node_matrices(&self, t: f32) -> Vec<Mat4> {
        let mut trs: Vec<(Vec3, Quat, Vec3)> = self
            .gltf
            .nodes()
            .map(|n| {
                let (t, r, s) = n.transform().decomposed();
                (Vec3::from(t), Quat::from_array(r), Vec3::from(s))
            })
            .collect();
        for channel in self.gltf.animations().flat_map(|a| a.channels().collect::<Vec<_>>()) {
            let reader = channel.reader(|b| Some(&self.buffers[b.index()]));
            let times: Vec<f32> = reader.read_inputs().unwrap().collect();
            assert_eq!(channel.sampler().interpolation(), gltf::animation::Interpolation::Linear);
            let i = times.partition_point(|&x| x <= t).saturating_sub(1).min(times.len() - 2);
            let s = ((t - times[i]) / (times[i + 1] - times[i])).clamp(0.0, 1.0);
            let node = channel.target().node().index();
            use gltf::animation::util::ReadOutputs::*;
            match reader.read_outputs().unwrap() {
                Translations(v) => {
                    let v: Vec<Vec3> = v.map(Vec3::from).collect();
                    trs[node].0 = v[i].lerp(v[i + 1], s);
                }
                Rotations(r) => {
                    let r: Vec<Quat> = r.into_f32().map(Quat::from_array).collect();
                    trs[node].1 = r[i].slerp(r[i + 1], s);
                }
                _ => {}
            }
        }
        let local: Vec<Mat4> = trs.iter().map(|(t, r, s)| Mat4::from_scale_rotation_translation(*s, *r, *t)).collect();
        let mut world = local.clone();
        // Parents first: walk down from the scene's roots.
        fn down(node: gltf::Node, parent: Mat4, local: &[Mat4], world: &mut [Mat4]) {
            world[node.index()] = parent * local[node.index()];
            for child in node.children() {
                down(child, world[node.index()], local, world);
            }
        }
        for root in self.gltf.scenes().next().unwrap().nodes() {
            down(root, Mat4::IDENTITY, &local, &mut world);
        }
        world
    }

    /// The morph weights at `t` (their linear sampler; the mesh's weights without one).
    fn weights(&self, t: f32) -> Vec<f32> {
        let rest = self.gltf.meshes().next().unwrap().weights().unwrap().to_vec();
        for channel in self.gltf.animations().flat_map(|a| a.channels().collect::<Vec<_>>()) {
            if channel.target().property() != gltf::animation::Property::MorphTargetWeights {
                continue;
            }
            let reader = channel.reader(|b| Some(&self.buffers[b.index()]));
            let times: Vec<f32> = reader.read_inputs().unwrap().collect();
            let gltf::animation::util::ReadOutputs::MorphTargetWeights(w) = reader.read_outputs().unwrap() else {
                panic!("weights")
            };
            let w: Vec<f32> = w.into_f32().collect();
            let k = rest.len();
            let i = times.partition_point(|&x| x <= t).saturating_sub(1).min(times.len() - 2);
            let s = ((t - times[i]) / (times[i + 1] - times[i])).clamp(0.0, 1.0);
            return (0..k).map(|f| w[i * k + f] + s * (w[(i + 1) * k + f] - w[i * k + f])).collect();
        }
        rest
    }

    /// Every written vertex at `t`, as glTF defines it: morphed, then skinned; with the mesh's
    /// vertex each one is (by its exact rest position).
    fn evaluate(&self, t: f32, vertex_of: &HashMap<[u32; 3], Vec<usize>>) -> Vec<(Vec3, Vec<usize>)> {
        let world = self.node_matrices(t);
        let weights = self.weights(t);
        let skin = self.gltf.skins().next().expect("a skin");
        let inverse: Vec<Mat4> = skin
            .reader(|b| Some(&self.buffers[b.index()]))
            .read_inverse_bind_matrices()
            .unwrap()
            .map(|m| Mat4::from_cols_array_2d(&m))
            .collect();
        let joints: Vec<Mat4> = skin.joints().zip(&inverse).map(|(j, ibm)| world[j.index()] * *ibm).collect();
        let mut out = Vec::new();
        for p in self.gltf.meshes().next().unwrap().primitives() {
            let reader = p.reader(|b| Some(&self.buffers[b.index()]));
            let rest: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
            let targets: Vec<Vec<[f32; 3]>> =
                reader.read_morph_targets().map(|(positions, _, _)| positions.unwrap().collect()).collect();
            let vj: Vec<[u16; 4]> = reader.read_joints(0).unwrap().into_u16().collect();
            let vw: Vec<[f32; 4]> = reader.read_weights(0).unwrap().into_f32().collect();
            for (i, r) in rest.iter().enumerate() {
                let mut q = Vec3::from(*r);
                for (target, w) in targets.iter().zip(&weights) {
                    q += *w * Vec3::from(target[i]);
                }
                let skinned: Vec3 = (0..4).map(|j| vw[i][j] * joints[vj[i][j] as usize].transform_point3(q)).sum();
                out.push((skinned, vertex_of[&r.map(f32::to_bits)].clone()));
            }
        }
        out
    }
}

/// Exports KEYS and GAZE_KEYS for `rig` with its carriage, and compares the GLB's frames with
/// the compute shader's: a blink shut with the head turned (0.5 s), half blinks (0.8 s), the eyes
/// turned (1.0 s of GAZE_KEYS).
fn channels_match_the_gpu(rig: Rig, head: &str) {
    let gpu = gpu();
    let model = speaker();
    let names: Vec<String> = model.factors.iter().map(|f| f.name.clone()).collect();
    let basis = rig.drive(&model).unwrap();
    let mut scene = Scene::new(&gpu, rig, basis, 1);
    let units = scene.rig.binding.units;
    let scale = metres(units);
    let carriage = scene.carriage().clone();
    // The GLB's rest is facefactor's: lids modelled into the eyeball pushed out to clear it.
    let rest_pose = carriage.pose(&facefactor::anim::Channels::default(), units.per_mm(), None);
    let mut vertex_of: HashMap<[u32; 3], Vec<usize>> = HashMap::new();
    for (v, p) in scene.rig.mesh.positions.iter().enumerate() {
        let drawn = carriage.carry(v, Vec3::from(*p), &rest_pose);
        vertex_of.entry(drawn.to_array().map(|c| (c * scale).to_bits())).or_default().push(v);
    }
    let lid = |v: usize| carriage.vertices[v].eye & facefactor::appearance::carriage::LID != 0;
    let camera = scene.camera(facefactor::gpu::View::Front, (64, 64));
    let dir = tempdir();
    for (keys, times) in [(KEYS, &[0.5, 0.8, 1.0][..]), (GAZE_KEYS, &[1.0][..])] {
        let path = dir.path().join("keys.json");
        std::fs::write(&path, keys).unwrap();
        let track = Track::read(&path).unwrap().for_factors(&names).unwrap();
        let weights = export::animation::weights(&track, &Manipulations::default(), names.len(), FPS, true, None);
        let weights =
            weights.with_more(names.len(), 8, |t| export::lid_weights(&carriage, &track.channels_at(t), units));
        let animation = export::Animation {
            weights: Some(weights),
            joints: export::animation::joints(&track, &carriage, units, FPS),
        };
        let face = Face {
            mesh: &scene.rig.mesh,
            look: &scene.look,
            basis: &scene.basis,
            units,
            factor_names: &names,
            carriage: Some(&carriage),
        };
        let options = Options { morph_normals: false, ..Options::default() };
        let document = export::build(&face, Some(&animation), serde_json::json!({}), &options).unwrap();
        let glb = dir.path().join("face.glb");
        export::write(&document, &glb).unwrap();
        let read = Read::new(&glb);
        let extras = read.gltf.meshes().next().unwrap().extras().as_ref().unwrap().get().to_string();
        let extras: serde_json::Value = serde_json::from_str(&extras).unwrap();
        assert_eq!(
            extras["targetNames"].as_array().unwrap()[names.len()..],
            crate::util::LID_TARGETS,
            "{head}: the blinks after the factors"
        );

        for &t in times {
            scene.channels = track.channels_at(t);
            scene.renderer.set_pose(&gpu, &scene.pose(&camera));
            let values: Vec<f32> = track.values_at(t).iter().map(|&v| v as f32).collect();
            scene.renderer.set_factors(&gpu, &scene.basis.held(&values));
            let drawn = scene.renderer.read_deformed(&gpu).unwrap().positions;
            let (mut worst, mut worst_lid) = (0.0f32, 0.0f32);
            let mut lid_errors = Vec::new();
            for (q, candidates) in read.evaluate(t as f32, &vertex_of) {
                // Coincident vertices (seams) may move differently: the closest is the one.
                let (error, v) = candidates
                    .iter()
                    .map(|&v| ((Vec3::from(drawn[v]) * scale - q).abs().max_element(), v))
                    .fold((f32::MAX, 0), |a, b| if b.0 < a.0 { b } else { a });
                if lid(v) {
                    lid_errors.push(error);
                    worst_lid = worst_lid.max(error);
                } else {
                    worst = worst.max(error);
                }
            }
            lid_errors.sort_by(f32::total_cmp);
            let share = |p: f64| lid_errors[((lid_errors.len() - 1) as f64 * p) as usize];
            eprintln!(
                "{head} at {t} s: GLB vs the compute shader {worst:.2e} m, lids {worst_lid:.2e} m (median {:.1e}, 90 % {:.1e}, 99 % {:.1e}; {} lid vertices)",
                share(0.5),
                share(0.9),
                share(0.99),
                lid_errors.len()
            );
            assert!(worst < 2e-6, "{head} at {t} s: the head and eyes are {worst} m from the compute shader's");
            if keys == GAZE_KEYS {
                // In facefactor the lids follow the eyes' pitch and ride over the cornea where it
                // has turned; the GLB's stay as they are with the eyes as modelled.
                assert!(worst_lid < 2e-3, "{head}: the lids with the eyes turned are {worst_lid} m off");
            } else if t == 0.5 {
                assert!(worst_lid < 2e-6, "{head}: a shut lid is {worst_lid} m off");
            } else if t == 1.0 {
                // Where the factors reach the lids (the default head's cheeks raise the lower
                // lids), facefactor turns the moved skin and the GLB adds the factors' motion
                // unturned.
                assert!(worst_lid < 5e-4, "{head}: a shut lid, the factors moved, is {worst_lid} m off");
            } else {
                // Half shut: the arc's bulge keeps the lids on their path (up to the factors'
                // motion at the lids, as at 1.0 s).
                assert!(worst_lid < 2e-4, "{head}: a half-shut lid is {worst_lid} m off");
            }
        }
    }
}

#[test]
fn the_default_heads_blinks_head_and_eyes_equal_the_compute_shader() {
    let (mesh, binding) = synth::default_face_with_binding();
    channels_match_the_gpu(Rig::new(mesh, &binding, Path::new("default")).unwrap(), "default head");
}

#[test]
fn the_ict_heads_blinks_head_and_eyes_equal_the_compute_shader() {
    let Some(rig) = crate::util::ict_rig() else { return };
    channels_match_the_gpu(rig, "ICT");
}

/// The ± pairs: each pair's weights lie in 0 … 1 at every key, and their sum is the factor's value
/// at every key and between keys (a linear track gains a key where a factor crosses 0).
#[test]
fn unit_pairs_stay_in_0_1_and_sum_to_the_factor() {
    let model = speaker();
    let names: Vec<String> = model.factors.iter().map(|f| f.name.clone()).collect();
    let dir = tempdir();
    let keys = dir.path().join("keys.json");
    std::fs::write(
        &keys,
        r#"{"keys":[{"time":0,"values":{"f1":1,"f4":-0.5},"interpolation":"linear"},
            {"time":0.4,"values":{"f1":-2.5,"f4":1.8},"interpolation":"linear"},
            {"time":1.1,"values":{"f1":0.5,"f4":-1.5,"f5":-2},"interpolation":"linear"}]}"#,
    )
    .unwrap();
    let track = Track::read(&keys).unwrap().for_factors(&names).unwrap();
    let k = names.len();
    let sigma = export::animation::weights(&track, &Manipulations::default(), k, FPS, false, None);
    assert_eq!(sigma.sampling, export::Sampling::Linear);
    let range = 3.0;
    let unit = sigma.clone().written(Weights::Unit { range }, k);
    assert!(unit.times.len() > sigma.times.len(), "keys where f1 and f4 cross 0");
    assert!(unit.outputs.iter().all(|w| (0.0..=1.0).contains(w)), "every weight in 0 … 1");
    let at = |a: &export::WeightsAnimation, width: usize, t: f32| -> Vec<f32> {
        let i = a.times.partition_point(|&x| x <= t).saturating_sub(1).min(a.times.len() - 2);
        let s = ((t - a.times[i]) / (a.times[i + 1] - a.times[i])).clamp(0.0, 1.0);
        (0..width)
            .map(|f| a.outputs[i * width + f] + s * (a.outputs[(i + 1) * width + f] - a.outputs[i * width + f]))
            .collect()
    };
    let mut worst = 0.0f32;
    for step in 0..=220 {
        let t = step as f32 * 0.005;
        let expected = track.values_at(f64::from(t));
        let pairs = at(&unit, 2 * k, t);
        for f in 0..k {
            let sum = range * (pairs[2 * f] - pairs[2 * f + 1]);
            worst = worst.max((sum - expected[f] as f32).abs());
        }
    }
    assert!(worst < 1e-5, "the pairs' sum is {worst} σ from the track");
}

/// Blender's own importer as shipped (no script of ours after it) plays a `--weights unit` export
/// with its head and eyes as facefactor draws them: the factors' negative values included, which
/// it clamps away in a `sigma` export.
#[test]
fn blenders_own_importer_plays_unit_pairs_and_the_head() {
    assert!(
        Path::new("/usr/bin/blender").exists(),
        "Blender is missing: install Debian's blender and python3-numpy (.ci/run does)"
    );
    let model = speaker();
    let names: Vec<String> = model.factors.iter().map(|f| f.name.clone()).collect();
    let dir = tempdir();
    let keys = dir.path().join("keys.json");
    std::fs::write(
        &keys,
        r#"{"keys":[{"time":0,"values":{"f1":0,"f4":0,"head_yaw":0,"head_roll":0,"gaze_yaw":0},"interpolation":"linear"},
            {"time":0.5,"values":{"f1":-2.5,"f4":1.8,"head_yaw":20,"head_roll":-6,"gaze_yaw":12},"interpolation":"linear"},
            {"time":1,"values":{"f1":0.5,"f4":-1.5,"f5":-2,"head_yaw":-10,"head_roll":0,"gaze_yaw":-8},"interpolation":"linear"}]}"#,
    )
    .unwrap();
    let (mesh, binding) = synth::default_face_with_binding();
    let mut rig = Rig::new(mesh, &binding, Path::new("default")).unwrap();
    let basis = rig.drive_from_closed_lips(&model).unwrap();
    let look = facefactor::appearance::look(&rig.mesh, Some(&rig.binding), &[]);
    let carriage = facefactor::scene::carriage_of(&rig, &look);
    let track = Track::read(&keys).unwrap().for_factors(&names).unwrap();
    let units = rig.binding.units;
    let scale = metres(units);
    let unit = Weights::Unit { range: 3.0 };
    let k = names.len();
    let contact = basis.lip_contact.as_ref();
    let weights = export::animation::weights(&track, &Manipulations::default(), k, FPS, false, contact);
    assert_eq!(weights.sampling, export::Sampling::Linear);
    let weights =
        weights.written(unit, k).with_more(2 * k, 8, |t| export::lid_weights(&carriage, &track.channels_at(t), units));
    let animation =
        export::Animation { weights: Some(weights), joints: export::animation::joints(&track, &carriage, units, FPS) };
    let face =
        Face { mesh: &rig.mesh, look: &look, basis: &basis, units, factor_names: &names, carriage: Some(&carriage) };
    let options = Options { weights: unit, ..Options::default() };
    let document = export::build(&face, Some(&animation), serde_json::json!({}), &options).unwrap();
    let glb = dir.path().join("face.glb");
    export::write(&document, &glb).unwrap();

    let out = dir.path().join("blender.json");
    let times = [0.5, 0.8, 1.0];
    let run = crate::util::blender(
        "check.py",
        &[
            "--plain".as_ref(),
            glb.as_os_str(),
            out.as_os_str(),
            "30".as_ref(),
            "0.5".as_ref(),
            "0.8".as_ref(),
            "1.0".as_ref(),
        ],
    );
    assert!(out.exists(), "Blender wrote no report:\n{}", String::from_utf8_lossy(&run.stdout));
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let object = &report["objects"][0];
    let ranges = object["slider_ranges"].as_array().unwrap();
    assert!(ranges.iter().all(|r| r == &serde_json::json!([0.0, 1.0])), "every shape key as shipped: 0 … 1");

    let rest_pose = carriage.pose(&facefactor::anim::Channels::default(), units.per_mm(), None);
    // Blender's armature import rounds the rest a little: vertices are found on a 10 µm grid.
    let cell = |p: Vec3| (p * 1e5).round().to_array().map(|c| c as i64);
    let mut by_position: HashMap<[i64; 3], usize> = HashMap::new();
    for (v, p) in rig.mesh.positions.iter().enumerate() {
        let drawn = carriage.carry(v, Vec3::from(*p), &rest_pose) * scale;
        by_position.insert(cell(drawn), v);
    }
    // Blender is +z up: a glTF point (x, y, z) is (x, -z, y) there.
    let to_gltf = |b: &serde_json::Value| {
        let c: Vec<f32> = b.as_array().unwrap().iter().map(|x| x.as_f64().unwrap() as f32).collect();
        Vec3::new(c[0], c[2], -c[1])
    };
    let rest: Vec<Vec3> = object["rest"].as_array().unwrap().iter().map(to_gltf).collect();
    let vertex: Vec<Option<usize>> = rest.iter().map(|p| by_position.get(&cell(*p)).copied()).collect();
    let found = vertex.iter().filter(|v| v.is_some()).count();
    assert!(found as f64 > 0.95 * rest.len() as f64, "{found} of {} vertices found by position", rest.len());
    let worst_rest = rest
        .iter()
        .zip(&vertex)
        .filter_map(|(p, v)| {
            v.map(|v| {
                (*p - carriage.carry(v, Vec3::from(rig.mesh.positions[v]), &rest_pose) * scale).abs().max_element()
            })
        })
        .fold(0.0f32, f32::max);
    eprintln!("Blender's rest: {worst_rest:e} m from facefactor's");
    for (i, &t) in times.iter().enumerate() {
        let values: Vec<f32> = track.values_at(t).iter().map(|&v| v as f32).collect();
        let moved = basis.deform(&rig.mesh.positions, &basis.held(&values));
        let pose = carriage.pose(&track.channels_at(t), units.per_mm(), None);
        let evaluated = object["evaluated"][i].as_array().unwrap();
        let (mut worst, mut worst_lid) = (0.0f32, 0.0f32);
        for (b, v) in evaluated.iter().zip(&vertex) {
            let Some(v) = *v else { continue };
            let expected = carriage.carry(v, Vec3::from(moved[v]), &pose) * scale;
            let error = (to_gltf(b) - expected).abs().max_element();
            // The lids, with the eyes turned, do not ride the turned cornea in a GLB (see above).
            if carriage.vertices[v].eye & facefactor::appearance::carriage::LID != 0 {
                worst_lid = worst_lid.max(error);
            } else {
                worst = worst.max(error);
            }
        }
        eprintln!("Blender's own importer at {t} s: {worst:e} m, lids {worst_lid:e} m");
        assert!(worst < 1e-5, "Blender's evaluated mesh at {t} s is {worst} m from facefactor's");
        assert!(worst_lid < 4e-3, "Blender's lids at {t} s are {worst_lid} m from facefactor's");
    }
}

/// `export --blinks natural` adds the blinks `sequence` draws from the same seed, listed in the
/// asset's extras and shut in the clip where they are listed.
#[test]
fn exported_natural_blinks_are_the_sequences() {
    let dir = tempdir();
    let track = dir.path().join("rest.json");
    std::fs::write(
        &track,
        r#"{"keys": [{"time": 0.0, "values": {"f1": 0.0}}, {"time": 10.0, "values": {"f1": 0.0}}]}"#,
    )
    .unwrap();
    let text = |p: &Path| p.to_str().unwrap().to_string();
    let (glb, frames) = (dir.path().join("face.glb"), dir.path().join("frames"));
    let t = text(&track);
    crate::util::ok(&["export", "--track", &t, "--blinks", "natural", "--seed", "3", "-o", &text(&glb)]);
    let seq = ["sequence", "--track", &t, "--fps", "10", "--size", "48x32", "--frames", "0..1", "--seed", "3"];
    crate::util::ok(&[&seq[..], &["-o", &text(&frames)]].concat());
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(frames.join("manifest.json")).unwrap()).unwrap();
    let read = Read::new(&glb);
    let extras: serde_json::Value =
        serde_json::from_str(read.gltf.as_json().asset.extras.as_ref().unwrap().get()).unwrap();
    assert_eq!(extras["blinks"], manifest["blinks"], "the same seed, the same blinks as the sequence's");
    let blinks = extras["blinks"].as_array().unwrap();
    assert!(blinks.len() >= 2, "about 26 a minute: {blinks:?}");
    let k = speaker().factors.len();
    for b in blinks {
        let shut =
            b["start_s"].as_f64().unwrap() + b["closing_s"].as_f64().unwrap() + 0.5 * b["shut_s"].as_f64().unwrap();
        let w = read.weights(shut as f32);
        assert!(w[k] > 0.8 && w[k + 1] > 0.8, "both eyes shut at {shut} s: {:?}", &w[k..]);
    }
    let open = read.weights(0.0);
    assert!(open[k] < 1e-6, "open at the start unless a blink starts there: {open:?}");
    let refused = dir.path().join("refused.glb");
    let out = crate::util::facefactor(&[
        "export",
        "--track",
        &t,
        "--blinks",
        "natural",
        "--channels",
        "false",
        "-o",
        &text(&refused),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && stderr.contains("--channels false"), "{stderr}");
    assert!(!refused.exists(), "a refused export writes nothing");
}
