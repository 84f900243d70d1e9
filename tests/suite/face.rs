//! The rig without the GPU: mesh readers, bindings, Umeyama, the skinning's closed-form
//! properties, and rig accuracy on the ICT FaceKit's artist-made shapes.

use std::path::Path;

use facefactor::rig::{self, Binding, BoundMarker, Mesh, Part, Rig, Still, Units, eval};
use facefactor::synth;

use crate::util::{HPRC_FIT, ict_dir, tempdir};

#[test]
fn obj_faces_of_every_form_are_triangulated_into_groups() {
    let dir = tempdir();
    let path = dir.path().join("m.obj");
    let text = "# a square, a pentagon and a triangle by negative index\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n\
                vt 0 0\nvn 0 0 1\ng front\nusemtl skin\nf 1/1/1 2/1/1 3/1/1 4/1/1\nv 2 0 0\nv 2 1 0\n\
                usemtl lips\nf 2//1 5//1 6//1 3//1 3\nf -1 -2 -3\n";
    std::fs::write(&path, text).unwrap();
    let mesh = rig::read_mesh(&path).unwrap();
    assert_eq!(mesh.positions.len(), 6);
    // 4-gon → 2, 5-gon → 3, triangle → 1.
    assert_eq!(mesh.triangles.len(), 6);
    assert_eq!(mesh.triangles[0], [0, 1, 2]);
    assert_eq!(mesh.triangles[5], [5, 4, 3]);
    let parts: Vec<(&str, &str, usize)> =
        mesh.parts.iter().map(|p| (p.name.as_str(), p.material.as_str(), p.count)).collect();
    assert_eq!(parts, [("front", "skin", 2), ("front", "lips", 4)]);
    assert_eq!(mesh.units, None);

    std::fs::write(&path, "v 0 0 0\nv 1 0 0\nf 1 2 7\n").unwrap();
    let err = rig::read_mesh(&path).unwrap_err().to_string();
    assert!(err.contains("m.obj:3") && err.contains("vertex 7"), "{err}");
}

#[test]
fn gltf_primitives_are_joined_with_their_node_transforms() {
    use base64_free::encode;
    // Two triangles: one node translated by (10, 0, 0) and scaled by 2.
    let positions: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let mut bytes: Vec<u8> = positions.iter().flatten().flat_map(|c| c.to_le_bytes()).collect();
    bytes.extend([0u16, 1, 2].iter().flat_map(|i| i.to_le_bytes()));
    bytes.extend([0u8; 2]);
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0,1]}}],
        "nodes":[{{"mesh":0}},{{"mesh":0,"translation":[10,0,0],"scale":[2,2,2]}}],
        "meshes":[{{"name":"face","primitives":[{{"attributes":{{"POSITION":0}},"indices":1,"material":0}}]}}],
        "materials":[{{"name":"skin"}}],
        "buffers":[{{"byteLength":{len},"uri":"data:application/octet-stream;base64,{data}"}}],
        "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":36}},{{"buffer":0,"byteOffset":36,"byteLength":6}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
                     {{"bufferView":1,"componentType":5123,"count":3,"type":"SCALAR"}}]}}"#,
        len = bytes.len(),
        data = encode(&bytes)
    );
    let dir = tempdir();
    let path = dir.path().join("two.gltf");
    std::fs::write(&path, json).unwrap();
    let mesh = rig::read_mesh(&path).unwrap();
    assert_eq!(mesh.units, Some(Units::M));
    assert_eq!(mesh.positions.len(), 6);
    assert_eq!(mesh.triangles.len(), 2);
    assert_eq!(mesh.parts.len(), 2);
    assert!(mesh.parts.iter().all(|p| p.material == "skin"));
    let moved: Vec<[f32; 3]> = mesh.positions.iter().filter(|p| p[0] >= 10.0).copied().collect();
    assert_eq!(moved, [[10.0, 0.0, 0.0], [12.0, 0.0, 0.0], [10.0, 2.0, 0.0]]);
}

/// A tiny base64 encoder for the test's data URI (RFC 4648, with padding).
mod base64_free {
    pub fn encode(bytes: &[u8]) -> String {
        const ABC: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let mut out = String::new();
        for chunk in bytes.chunks(3) {
            let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
            let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
            for i in 0..4 {
                if i <= chunk.len() {
                    out.push(ABC[(n >> (18 - 6 * i) & 63) as usize] as char);
                } else {
                    out.push('=');
                }
            }
        }
        out
    }
}

#[test]
fn umeyama_recovers_a_known_similarity() {
    let src: Vec<[f64; 3]> =
        (0..12).map(|i| [(i as f64).sin() * 30.0, (i as f64 * 0.7).cos() * 20.0, i as f64]).collect();
    let (s, angle, t) = (0.1, 0.4f64, [1.0, -2.0, 3.0]);
    let (c, sn) = (angle.cos(), angle.sin());
    let dst: Vec<[f64; 3]> = src
        .iter()
        .map(|p| [s * (c * p[0] - sn * p[1]) + t[0], s * (sn * p[0] + c * p[1]) + t[1], s * p[2] + t[2]])
        .collect();
    let sim = rig::umeyama(&src, &dst).unwrap();
    assert!((sim.scale - s).abs() < 1e-12, "{}", sim.scale);
    assert!(sim.rms_residual < 1e-12);
    for (p, q) in src.iter().zip(&dst) {
        let m = sim.apply(*p);
        assert!((0..3).all(|a| (m[a] - q[a]).abs() < 1e-10));
    }
}

/// A `n × n` grid in the plane z = 0 with spacing 1.
fn grid(n: usize) -> rig::Mesh {
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    for j in 0..n {
        for i in 0..n {
            positions.push([i as f32, j as f32, 0.0]);
        }
    }
    for j in 0..n as u32 - 1 {
        for i in 0..n as u32 - 1 {
            let a = j * n as u32 + i;
            triangles.push([a, a + 1, a + n as u32 + 1]);
            triangles.push([a, a + n as u32 + 1, a + n as u32]);
        }
    }
    let count = triangles.len();
    let parts = vec![rig::Part { name: "grid".into(), material: "skin".into(), first: 0, count }];
    rig::Mesh::new(positions, triangles, parts, Some(Units::Mm))
}

fn bound(vertices: &[u32], still: Vec<Still>) -> Binding {
    Binding {
        description: String::new(),
        mesh_units: Units::Mm,
        markers: vertices
            .iter()
            .enumerate()
            .map(|(i, &v)| BoundMarker { name: format!("M{i}"), vertex: Some(v), point: None, follow: Vec::new() })
            .collect(),
        still,
        face: None,
        jaw: None,
        lip_contour: None,
    }
}

#[test]
fn weights_interpolate_exactly_sum_to_one_and_hold_the_still_parts() {
    let mesh = grid(21);
    let markers = [0u32, 20, 210, 430, 440, 115, 325];
    let rig = Rig::new(mesh.clone(), &bound(&markers, vec![]), Path::new("b.json")).unwrap();
    for v in 0..mesh.positions.len() {
        let w = rig.weights.vertex(v);
        // Constants solve the biharmonic equation: a common motion moves everything the same.
        let sum: f32 = w.iter().sum();
        assert!((sum - 1.0).abs() < 1e-4, "vertex {v}: Σw = {sum}");
        if let Some(m) = markers.iter().position(|&mv| mv as usize == v) {
            assert!(w.iter().enumerate().all(|(i, &x)| x == if i == m { 1.0 } else { 0.0 }));
        }
    }
    // Followers move exactly with their marker.
    let mut follow = bound(&markers, vec![]);
    follow.markers[3].follow = vec![100, 101];
    let rig = Rig::new(grid(21), &follow, Path::new("b.json")).unwrap();
    for v in [100, 101] {
        assert!(rig.weights.vertex(v).iter().enumerate().all(|(i, &x)| x == if i == 3 { 1.0 } else { 0.0 }));
    }
    // Still rows at the top (row 20): exactly zero there, small next to them.
    let still = bound(&[0, 20, 115], vec![Still::Range([420, 440])]);
    let rig = Rig::new(mesh, &still, Path::new("b.json")).unwrap();
    let field = rig.weights.interpolate(&[[1.0, 0.0, 0.0]; 3]);
    assert!(field[420..=440].iter().all(|d| d[0] == 0.0));
    assert!(field[0][0] == 1.0 && field[220][0] > 0.0 && field[220][0] < 1.0);
    let column: Vec<f64> = (0..21).map(|j| field[j * 21 + 10][0]).collect();
    assert!(column.windows(2).skip(6).all(|w| w[1] <= w[0] + 1e-9), "falls off toward the still row: {column:?}");
}

#[test]
fn bindings_name_what_is_wrong() {
    let mesh = grid(5);
    let err = bound(&[3, 99], vec![]).resolve(&mesh, Path::new("b.json")).unwrap_err().to_string();
    assert!(err.contains("b.json") && err.contains("M1") && err.contains("vertex 99"), "{err}");
    let mut twice = bound(&[1, 2], vec![]);
    twice.markers[1].name = "M0".into();
    let err = twice.resolve(&mesh, Path::new("b.json")).unwrap_err().to_string();
    assert!(err.contains("M0 is bound twice"), "{err}");
    let err = bound(&[1], vec![Still::Range([3, 40])]).resolve(&mesh, Path::new("b.json")).unwrap_err().to_string();
    assert!(err.contains("[3, 40]"), "{err}");
    let mut follows = bound(&[1, 2], vec![]);
    follows.markers[1].follow = vec![3, 77];
    let err = follows.resolve(&mesh, Path::new("b.json")).unwrap_err().to_string();
    assert!(err.contains("M1") && err.contains("follower vertex 77"), "{err}");

    // A model marker the binding lacks is named.
    let (model, _) = crate::util::speaker_model(600, 2);
    let (face, mut binding) = synth::default_face_with_binding();
    binding.markers.retain(|m| m.name != "L4" && m.name != "E3");
    let rig = Rig::new(face.clone(), &binding, Path::new("b.json")).unwrap();
    let err = rig.drive(&model).unwrap_err().to_string();
    assert!(err.contains("L4") && err.contains("E3"), "{err}");
    // So is a jaw marker the binding does not bind.
    binding.markers.retain(|m| m.name != "E7");
    let err = binding.resolve(&face, Path::new("b.json")).unwrap_err().to_string();
    assert!(err.contains("jaw marker E7 is not bound"), "{err}");
}

#[test]
fn a_rigid_motion_is_recovered_from_its_markers() {
    // d(p) = t + ω × (p − c) at four points off a line: the fit gives t and ω back.
    let (t, omega) = (glam::DVec3::new(0.5, -2.0, 1.0), glam::DVec3::new(0.01, -0.03, 0.02));
    let at = [[10.0, 0.0, 0.0], [0.0, 12.0, 1.0], [-9.0, -3.0, 2.0], [1.0, 2.0, 15.0]];
    let c = at.iter().map(|p| glam::DVec3::from(*p)).sum::<glam::DVec3>() / 4.0;
    let moved: Vec<[f64; 3]> = at.iter().map(|p| (t + omega.cross(glam::DVec3::from(*p) - c)).to_array()).collect();
    let fit = rig::RigidMotion::fit(&at, &moved);
    // The ridge that keeps two-marker jaws determined shrinks ω by about a thousandth.
    assert!((fit.translation - t).length() < 1e-9, "{fit:?}");
    assert!((fit.rotation - omega).length() < 2e-3 * omega.length(), "{fit:?}");
}

#[test]
fn the_lower_teeth_ride_rigidly_on_the_jaw() {
    let (model, _) = crate::util::speaker_model(1200, 4);
    let (mesh, binding) = synth::default_face_with_binding();
    let rig = Rig::new(mesh, &binding, Path::new("default")).unwrap();
    let basis = rig.drive(&model).unwrap();
    let jaw = rig.binding.jaw.as_ref().unwrap();
    let (k, p) = (basis.factors, |v: u32| glam::Vec3::from(rig.mesh.positions[v as usize]));
    let b = |v: u32, f: usize| glam::Vec3::from(basis.basis[v as usize * k + f]);
    // An infinitesimal rigid motion keeps every distance: (d(p) − d(q)) · (p − q) = 0.
    let teeth = &jaw.carried;
    for f in 0..k {
        let scale = teeth.iter().map(|&v| b(v, f).length()).fold(0.0, f32::max);
        for (i, &v) in teeth.iter().enumerate().step_by(7) {
            let w = teeth[(i * 31 + 5) % teeth.len()];
            let stretch = (b(v, f) - b(w, f)).dot(p(v) - p(w)) / (p(v) - p(w)).length().max(1e-3);
            assert!(stretch.abs() < 1e-4 * scale.max(1e-3), "factor {f}: teeth {v}, {w} stretch by {stretch}");
        }
    }
    // The jaw factor carries them down with the chin (f1 = −1σ opens the jaw).
    let chin = rig.binding.vertices[rig.binding.index_of("E7").unwrap()];
    assert!(b(chin, 0).y > 0.0 && teeth.iter().all(|&v| b(v, 0).y > 0.2 * b(chin, 0).y));
}

#[test]
fn the_default_face_is_a_face_sized_mesh_bound_to_the_layout() {
    let (mesh, binding) = synth::default_face_with_binding();
    assert!((10_000..=70_000).contains(&mesh.vertex_count()), "{} vertices", mesh.vertex_count());
    assert_eq!(binding.markers.len(), synth::layout().len());
    let (model, _) = crate::util::speaker_model(1200, 4);
    let rig = Rig::new(mesh, &binding, Path::new("default")).unwrap();
    let basis = rig.drive(&model).unwrap();
    // The face is built on the layout's own surface: registration is near the identity.
    assert!((basis.registration.scale - 1.0).abs() < 0.05, "scale {}", basis.registration.scale);
    assert!(basis.registration.rms_residual < 4.0, "residual {} mm", basis.registration.rms_residual);
    // The lips are split: at the slit's midpoint the lower lip's marker moves the lower copy of
    // the vertex (made right after the upper one), not the upper one (distances go over the
    // surface, around the mouth corners).
    let slit: Vec<usize> = (0..rig.binding.face.end)
        .filter(|&v| {
            let p = rig.mesh.positions[v];
            p[0].abs() < 0.01 && p[2] > 0.0 && (p[1] - synth::MOUTH_Z as f32).abs() < 0.5
        })
        .collect();
    assert_eq!(slit.len(), 2, "{slit:?}");
    let (up, down) = (slit[0].min(slit[1]), slit[0].max(slit[1]));
    let l10 = rig.binding.index_of("L10").unwrap();
    let (w_up, w_down) = (rig.weights.vertex(up)[l10], rig.weights.vertex(down)[l10]);
    assert!(w_down > 0.5 && w_up < 0.25 * w_down, "L10's weight: upper lip {w_up}, lower lip {w_down}");
}

/// The default head narrows from the cranium to its jaw's angles as an adult's does (Farkas:
/// head width about 151 mm, bigonial width about 97 mm of bone), its chin stands out in front of
/// the groove under the lower lip, and its neck runs on below the face the cameras frame.
#[test]
fn the_default_head_narrows_to_a_chin_over_a_neck() {
    let (mesh, binding) = synth::default_face_with_binding();
    let resolved = binding.resolve(&mesh, Path::new("default")).unwrap();
    let framed = &mesh.positions[resolved.face.clone()];
    // Mesh axes: x lateral, y up, z forward (mm).
    let widest =
        |y: f32| framed.iter().filter(|p| (p[1] - y).abs() < 2.0).map(|p| 2.0 * p[0].abs()).fold(0.0, f32::max);
    let (head, jaw) = (widest(40.0), widest(-40.0));
    eprintln!("default head: {head:.0} mm wide at the eyes, {jaw:.0} mm at the jaw's angles");
    assert!((140.0..=160.0).contains(&head), "head width {head:.0} mm");
    assert!(jaw < 0.8 * head, "the jaw ({jaw:.0} mm) is nearly as wide as the head ({head:.0} mm)");
    let front = |y: std::ops::Range<f32>| {
        framed.iter().filter(|p| p[0].abs() < 1.0 && y.contains(&p[1])).map(|p| p[2]).fold(f32::MIN, f32::max)
    };
    let (chin, groove) = (front(-60.0..-50.0), front(-40.0..-35.0));
    eprintln!("chin {:.1} mm in front of the groove under the lower lip", chin - groove);
    assert!(chin - groove > 6.0, "chin {chin:.1} mm, groove {groove:.1} mm");
    // The neck goes on below the framed face, and that part of it is held still.
    let lowest_framed = framed.iter().map(|p| p[1]).fold(f32::MAX, f32::min);
    let below: Vec<usize> =
        (resolved.face.end..mesh.vertex_count()).filter(|&v| mesh.positions[v][1] < lowest_framed - 30.0).collect();
    assert!(!below.is_empty(), "no neck 30 mm below the framed face (its lowest point {lowest_framed:.0} mm)");
    assert!(below.iter().all(|&v| resolved.still[v]), "the neck below the frame moves");
}

#[test]
fn rig_eval_on_the_ict_shapes_beats_euclidean_interpolation() {
    let Some(ict) = ict_dir() else { return };
    let binding_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/bindings/ict-facekit.json");
    let mesh = rig::read_mesh(&ict.join("generic_neutral_mesh.obj")).unwrap();
    let rig = Rig::new(mesh, &Binding::read(&binding_path).unwrap(), &binding_path).unwrap();
    let shape = rig::read_obj_positions(&ict.join("jawOpen.obj")).unwrap();
    let surface = eval::evaluate(&rig, "jawOpen", &shape, eval::Interpolation::Surface, None);
    let euclid = eval::evaluate(&rig, "jawOpen", &shape, eval::Interpolation::Euclidean, None);
    eprintln!("jawOpen: surface {:.3}, euclidean {:.3}", surface.relative_rms, euclid.relative_rms);
    assert!(surface.relative_rms < 0.2, "{surface:?}");
    assert!(euclid.relative_rms > 2.0 * surface.relative_rms, "{euclid:?}");
    // Independent check of the metric: the rest shape itself is reproduced with no error.
    let rest = eval::evaluate(&rig, "rest", &rig.mesh.positions.clone(), eval::Interpolation::Surface, None);
    assert!(rest.max_error == 0.0 && rest.relative_rms.is_nan());
}

#[test]
fn a_shape_prior_reproduces_a_shape_in_its_span_and_never_uses_the_shape_itself() {
    // A 21 × 21 grid bound at seven vertices. Two smooth shapes (a bump out of the plane, a shear
    // in it) and a third that mixes them: with the first two in the prior the third is reproduced
    // exactly, which the surface's interpolation of seven markers alone cannot do.
    let mesh = grid(21);
    let markers = [0u32, 20, 210, 430, 440, 115, 325];
    let rig = Rig::new(mesh.clone(), &bound(&markers, vec![]), Path::new("b.json")).unwrap();
    let moved = |f: &dyn Fn([f32; 3]) -> [f32; 3]| -> Vec<[f32; 3]> {
        mesh.positions
            .iter()
            .map(|&p| f(p).iter().zip(p).map(|(d, c)| c + d).collect::<Vec<_>>().try_into().unwrap())
            .collect()
    };
    let bump = |p: [f32; 3]| [0.0, 0.0, 3.0 * (-((p[0] - 6.0).powi(2) + (p[1] - 13.0).powi(2)) / 20.0).exp()];
    let shear = |p: [f32; 3]| [0.01 * p[1] * p[1], 0.0, 0.0];
    let mix = |p: [f32; 3]| {
        let (b, s) = (bump(p), shear(p));
        [0, 1, 2].map(|a| 0.7 * b[a] - 1.3 * s[a])
    };
    let target = moved(&mix);
    let shapes = vec![
        ("bump".to_string(), moved(&bump)),
        ("shear".to_string(), moved(&shear)),
        ("lift_L".to_string(), target.clone()),
        ("lift_R".to_string(), moved(&|p| bump(p).map(|c| -c))),
    ];
    let mut prior = rig::ShapePrior::new(&rig.mesh, shapes, 0.0);
    // Scoring lift_L leaves out itself and its twin.
    assert_eq!(prior.without("lift_L"), vec![0, 1]);
    assert_eq!(prior.without("bump"), vec![1, 2, 3]);
    let plain = eval::evaluate(&rig, "lift_L", &target, eval::Interpolation::Surface, None);
    let with = eval::evaluate(&rig, "lift_L", &target, eval::Interpolation::Surface, Some(&prior));
    assert!(plain.relative_rms > 0.05, "{plain:?}");
    assert!(with.relative_rms < 1e-6, "{with:?}");
    // A ridge shrinks the mix toward nothing: the error grows with it, toward the plain one.
    prior.ridge = 10.0;
    let ridged = eval::evaluate(&rig, "lift_L", &target, eval::Interpolation::Surface, Some(&prior));
    eprintln!(
        "plain {:.3}, with the prior {:.1e}, ridged {:.3}",
        plain.relative_rms, with.relative_rms, ridged.relative_rms
    );
    assert!(ridged.relative_rms > 1e-3 && ridged.relative_rms < plain.relative_rms, "{ridged:?} vs {plain:?}");
    // Driving: a rig with the prior moves every vertex as the shape whose marker motion it is given.
    let mut driven = rig.clone();
    prior.ridge = 0.0;
    driven.prior = Some(prior);
    let truth: Vec<[f64; 3]> = mesh.positions.iter().map(|&p| mix(p).map(f64::from)).collect();
    let at_markers: Vec<[f64; 3]> = markers.iter().map(|&v| truth[v as usize]).collect();
    let field = driven.interpolate(&at_markers);
    assert!(field.iter().flatten().all(|c| c.is_finite()), "shapes that depend on each other still mix");
    let worst = field
        .iter()
        .zip(&truth)
        .map(|(f, t)| (0..3).map(|a| (f[a] - t[a]).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    assert!(worst < 1e-4, "the driven field is off the shape by {worst}");
    assert_eq!(rig.interpolate(&at_markers), rig.weights.interpolate(&at_markers), "no prior, the weights alone");
    // What the binding holds still stays still under the prior's mix too (row 1 of the grid).
    let mut held = Rig::new(mesh.clone(), &bound(&markers, vec![Still::Range([21, 41])]), Path::new("b.json")).unwrap();
    held.prior = driven.prior.clone();
    let field = held.interpolate(&at_markers);
    assert!(field.iter().flatten().all(|c| c.is_finite()));
    let moved = (21..=41).map(|v| field[v].iter().fold(0.0f64, |m, c| m.max(c.abs()))).fold(0.0, f64::max);
    let reach = (21..=41).map(|v| held.weights.vertex(v).iter().sum::<f32>()).fold(0.0, f32::max);
    assert!(moved == 0.0, "a held vertex moved by {moved} (weights sum to {reach})");
    assert!(field[326].iter().any(|c| c.abs() > 1e-3), "the free grid still moves");
}

#[test]
fn a_zero_area_triangle_does_not_break_the_skinning() {
    // A strip of squares with one collinear triangle hanging off it (its third vertex on an edge's line).
    let mut positions = Vec::new();
    for j in 0..4 {
        for i in 0..8 {
            positions.push([i as f32 * 10.0, j as f32 * 10.0, 0.0]);
        }
    }
    let mut triangles = Vec::new();
    for j in 0..3u32 {
        for i in 0..7u32 {
            let a = j * 8 + i;
            triangles.push([a, a + 1, a + 9]);
            triangles.push([a, a + 9, a + 8]);
        }
    }
    positions.push([80.0, 0.0, 0.0]);
    triangles.push([6, 7, 32]);
    let parts = vec![Part { name: "skin".into(), material: "skin".into(), first: 0, count: triangles.len() }];
    let mesh = Mesh::new(positions, triangles, parts, Some(Units::Mm));
    let rig = Rig::new(mesh, &bound(&[0, 7, 24, 31], Vec::new()), Path::new("strip")).expect("skinned");
    let moved = rig.weights.interpolate(&[[1.0, 0.0, 0.0], [0.0; 3], [0.0; 3], [0.0; 3]]);
    assert!(moved.iter().all(|d| d.iter().all(|c| c.is_finite())));
}

#[test]
fn a_mesh_with_closed_lips_takes_the_speakers_closure_posture() {
    let Some(dir) = crate::util::hprc_dir() else { return };
    let out = tempdir();
    let model_path = out.path().join("f01.json");
    let take = dir.join("F01_B01_S01_R01_N.ema.csv");
    let take = take.to_str().unwrap();
    let fit = |extra: &[&str]| {
        let mut args = vec!["fit", take];
        args.extend_from_slice(&HPRC_FIT);
        args.extend_from_slice(&["--markers", "UL,LL,ML,JAW,JAWL", "-o", model_path.to_str().unwrap()]);
        args.extend_from_slice(extra);
        crate::util::facefactor(&args)
    };
    // `--lips none` records nothing; a marker that is not analysed is named.
    assert!(fit(&["--lips", "none"]).status.success());
    assert!(facefactor::model::FactorModel::load(&model_path).unwrap().lip_closure.is_none());
    let refused = fit(&["--lips", "UL,TT"]);
    assert!(!refused.status.success() && String::from_utf8_lossy(&refused.stderr).contains("TT is not analysed"));
    // UL and LL are found by default.
    assert!(fit(&[]).status.success());
    let model = facefactor::model::FactorModel::load(&model_path).unwrap();
    let closure = model.lip_closure.clone().expect("UL and LL give a closure");

    let (mesh, binding) = (synth::default_face(), synth::default_face_hprc_binding());
    let modelled = mesh.positions.clone();
    let mut rig = Rig::new(mesh, &binding, Path::new("hprc")).unwrap();
    let basis = rig.drive_from_closed_lips(&model).unwrap();
    // At the closure's scores the mesh is as modelled, lips closed.
    let closed: Vec<f32> = closure.scores.iter().map(|&s| s as f32).collect();
    let back = basis.deform(&rig.mesh.positions, &closed);
    let worst = back.iter().zip(&modelled).map(|(a, b)| (0..3).map(|i| (a[i] - b[i]).abs()).fold(0.0, f32::max));
    assert!(worst.fold(0.0, f32::max) < 1e-3, "the closure posture is not the modelled mesh");
    // At the mean (all scores 0) the lips are apart by the speaker's mean minus contact distance.
    let lip = |positions: &[[f32; 3]], name: &str| {
        glam::Vec3::from(positions[rig.binding.vertices[rig.binding.index_of(name).unwrap()] as usize])
    };
    let opened = lip(&rig.mesh.positions, "UL").distance(lip(&rig.mesh.positions, "LL"))
        - lip(&modelled, "UL").distance(lip(&modelled, "LL"));
    let expected = (closure.mean_mm - closure.contact_mm) * basis.registration.scale;
    assert!((opened as f64 - expected).abs() < 0.2 * expected, "opened {opened} mm, expected {expected} mm");
}

#[test]
fn jaw_markers_the_model_does_not_measure_ride_on_the_bone() {
    // HPRC's F01 with the left canine sensor JAWL made a fixed offset from JAW: the two jaw sensors
    // then move by one translation, which is the only rigid motion that takes both where they go.
    // The HPRC binding's chin markers (E5–E9, on the bone, not measured) must move by exactly it.
    let Some(dir) = crate::util::hprc_dir() else { return };
    let text = std::fs::read_to_string(dir.join("F01_B01_S01_R01_N.ema.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let pairs: Vec<(usize, usize)> =
        ["px", "py", "pz"].iter().map(|a| (column(&format!("JAW_{a}")), column(&format!("JAWL_{a}")))).collect();
    let mut csv = header.join(",") + "\n";
    for line in lines {
        let mut cells: Vec<String> = line.split(',').map(str::to_string).collect();
        for (axis, &(jaw, jawl)) in pairs.iter().enumerate() {
            cells[jawl] = match cells[jaw].parse::<f64>() {
                Ok(v) if v.is_finite() => format!("{:.4}", v + [-25.0, 3.0, 2.0][axis]),
                _ => String::new(),
            };
        }
        csv += &(cells.join(",") + "\n");
    }
    let out = tempdir();
    let (take, model_path) = (out.path().join("f01.ema.csv"), out.path().join("f01.json"));
    std::fs::write(&take, csv).unwrap();
    let markers = ["--markers", "UL,LL,ML,JAW,JAWL", "-o", model_path.to_str().unwrap()];
    crate::util::ok(&[&["fit", take.to_str().unwrap()][..], &HPRC_FIT, &markers].concat());
    let model = facefactor::model::FactorModel::load(&model_path).unwrap();
    let rig = Rig::new(synth::default_face(), &synth::default_face_hprc_binding(), Path::new("hprc")).unwrap();
    let basis = rig.drive(&model).unwrap();
    let k = basis.factors;
    let at = |name: &str| rig.binding.index_of(name).unwrap();
    let jaw_motion = |f: usize| glam::Vec3::from(basis.marker_motion[at("JAW") * k + f]);
    for f in 0..k {
        assert!(
            (jaw_motion(f) - glam::Vec3::from(basis.marker_motion[at("JAWL") * k + f])).length()
                < 1e-3 * jaw_motion(f).length().max(1e-3)
        );
        for chin in ["E5", "E7", "E9"] {
            let v = rig.binding.vertices[at(chin)] as usize;
            let moved = glam::Vec3::from(basis.basis[v * k + f]);
            assert!(
                (moved - jaw_motion(f)).length() <= 1e-3 * jaw_motion(f).length().max(1e-3),
                "f{}: {chin} moves {moved}, the bone {}",
                f + 1,
                jaw_motion(f)
            );
        }
    }
    // The still neck's end does not (the chin is not glued to a rigid lower face).
    let f1 = jaw_motion(0).length();
    let neck_end = rig
        .mesh
        .positions
        .iter()
        .enumerate()
        .filter(|(v, _)| *v < rig.binding.face.end)
        .min_by(|a, b| a.1[1].total_cmp(&b.1[1]))
        .unwrap()
        .0;
    assert!(glam::Vec3::from(basis.basis[neck_end * k]).length() < 0.2 * f1);
}

#[test]
fn lips_pressed_past_their_contact_are_drawn_just_meeting() {
    // The built-in speaker on the default head: its mesh has the lips meeting at the closure's
    // scores c, and the first-order lip distance along the mean gap reaches contact there.
    let (model, _) = crate::util::speaker_model(1200, 4);
    let closure = model.lip_closure.clone().expect("the speaker's lips meet");
    let (mesh, binding) = synth::default_face_with_binding();
    let mut rig = Rig::new(mesh, &binding, Path::new("default")).unwrap();
    let basis = rig.drive_from_closed_lips(&model).unwrap();
    let [up, low] = synth::LIPS.map(|m| rig.binding.index_of(m).unwrap());
    let rest = basis.markers_at(&vec![0.0; basis.factors]);
    let normal = (glam::Vec3::from(rest[up]) - glam::Vec3::from(rest[low])).normalize();
    let gap = |values: &[f32]| {
        let at = basis.markers_at(values);
        (glam::Vec3::from(at[up]) - glam::Vec3::from(at[low])).dot(normal)
    };
    let c: Vec<f32> = closure.scores.iter().map(|&s| s as f32).collect();
    let contact = gap(&c);
    // An /m/ pressed 4σ on the second lip factor, the jaw at its closure: the lips overlap by mm.
    let mut pressed = c.clone();
    pressed[4] = -4.0;
    assert!(gap(&pressed) < contact - 2.0, "{} against contact {contact}", gap(&pressed));
    let held = basis.held(&pressed);
    assert!((gap(&held) - contact).abs() < 0.02, "held at {} mm, contact {contact} mm", gap(&held));
    assert_eq!(held[..3], pressed[..3], "the jaw stays as scored");
    // The lip factors move the least that reaches contact: brute force along the contact line in
    // (f4, f5), where the gap is linear in each.
    let line = |f4: f32| {
        let with = |f5: f32| {
            let mut v = pressed.clone();
            (v[3], v[4]) = (f4, f5);
            v
        };
        let (g0, g1) = (gap(&with(0.0)), gap(&with(1.0)));
        with((contact - g0) / (g1 - g0))
    };
    let nearest = (-4000..4000)
        .map(|i| line(i as f32 * 1e-3))
        .min_by(|a, b| {
            let d = |v: &Vec<f32>| (v[3] - pressed[3]).hypot(v[4] - pressed[4]);
            d(a).total_cmp(&d(b))
        })
        .unwrap();
    assert!((nearest[3] - held[3]).abs() < 5e-3 && (nearest[4] - held[4]).abs() < 5e-3, "{nearest:?} vs {held:?}");
    // Lips apart are drawn as scored; without a contact everything is.
    let apart = [0.0, 0.5, -0.5, 1.0, 1.0];
    assert_eq!(basis.held(&apart), apart);
    let exact = facefactor::rig::FaceBasis { lip_contact: None, ..basis.clone() };
    assert_eq!(exact.held(&pressed), pressed);
}
