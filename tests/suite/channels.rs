//! The channels beside the factors, as the GPU draws them and `sequence` plans them: shut lids
//! cover the eyeballs on both heads, the eyes turn to a gaze's target, the head turns rigidly on
//! its neck with the jaw, the shoulders stay; natural blinks are listed, seeded and kept out of a
//! window.

use std::path::{Path, PathBuf};

use facefactor::anim::Channels;
use facefactor::appearance::eyes::{self, Eye};
use facefactor::gpu::{Background, Canvas, Gpu, View};
use facefactor::rig::{self, Binding, Rig};
use facefactor::scene::Scene;

use crate::gpu::{default_scene, gpu, speaker};
use crate::util::{facefactor, ict_dir, ok, tempdir};

const SIZE: (u32, u32) = (400, 400);

fn ict_scene(gpu: &Gpu, ict: &Path) -> Scene {
    let binding_path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/bindings/ict-facekit.json");
    let mesh = rig::read_mesh(&ict.join("generic_neutral_mesh.obj")).unwrap();
    let rig = Rig::new(mesh, &Binding::read(&binding_path).unwrap(), &binding_path).unwrap();
    let basis = rig.drive(&speaker()).unwrap();
    Scene::new(gpu, rig, basis, 4)
}

fn channels(named: &[(&str, f64)]) -> Channels {
    Channels::from_named(named.iter().copied())
}

/// Renders the front view at rest factors with `channels`; the deformed positions after it.
fn draw(gpu: &Gpu, scene: &mut Scene, with: Channels) -> (image::RgbaImage, Vec<[f32; 3]>) {
    scene.channels = with;
    let zero = vec![0.0; scene.basis.factors];
    let image = scene
        .render(gpu, &zero, View::Front, Canvas { size: SIZE, background: Background::Color([0.0; 3]) }, None)
        .unwrap();
    (image, scene.renderer.read_deformed(gpu).unwrap().positions)
}

/// Where a mesh point lands in the front view.
fn pixel(scene: &Scene, p: glam::Vec3) -> (u32, u32) {
    crate::look::project(&scene.camera(View::Front, SIZE), SIZE, p)
}

/// Pixels of an eyeball as seen: the sclera's near-grey white (lashes and the lid's line are dark
/// too, so the iris's dark does not tell).
fn sclera_coloured(p: &image::Rgba<u8>) -> bool {
    let [r, g, b, _] = p.0.map(f32::from);
    let luminance = 0.2126 * r + 0.7152 * g + 0.0722 * b;
    luminance > 140.0 && r.max(g).max(b) - r.min(g).min(b) < 40.0
}

/// The sclera-coloured pixels within the box that the eye's front (its vertices facing the camera) spans.
fn eyeball_pixels(scene: &Scene, eye: &Eye, image: &image::RgbaImage) -> usize {
    let mesh = &scene.rig.mesh;
    let (lo, hi) = eye
        .vertices
        .iter()
        .map(|&v| glam::Vec3::from(mesh.positions[v as usize]))
        .filter(|p| (*p - eye.centre).normalize().z > 0.5)
        .map(|p| pixel(scene, p))
        .fold(((u32::MAX, u32::MAX), (0, 0)), |(lo, hi), (x, y)| {
            ((lo.0.min(x), lo.1.min(y)), (hi.0.max(x), hi.1.max(y)))
        });
    (lo.1..=hi.1)
        .flat_map(|y| (lo.0..=hi.0).map(move |x| (x, y)))
        .filter(|&(x, y)| sclera_coloured(image.get_pixel(x, y)))
        .count()
}

/// The eyes, the head's left (+x) first as the channels' slots are.
fn eyes_left_first(scene: &Scene) -> Vec<Eye> {
    let mut found = eyes::eyes(&scene.rig.mesh, &scene.look);
    found.sort_by(|a, b| b.centre.x.total_cmp(&a.centre.x));
    found
}

/// Shut lids leave at most a few of the sclera's pixels that an open eye shows, and
/// each eye shuts alone with its own channel.
fn lids_cover_the_eyes(gpu: &Gpu, scene: &mut Scene, head: &str) {
    let found = eyes_left_first(scene);
    assert_eq!(found.len(), 2, "{head}: two eyeballs");
    let count = |scene: &Scene, image: &image::RgbaImage| -> Vec<usize> {
        found.iter().map(|eye| eyeball_pixels(scene, eye, image)).collect()
    };
    let (open, _) = draw(gpu, scene, Channels::default());
    let (shut, _) = draw(gpu, scene, channels(&[("blink", 1.0)]));
    let (left, _) = draw(gpu, scene, channels(&[("blink_l", 1.0)]));
    let (open, shut, left) = (count(scene, &open), count(scene, &shut), count(scene, &left));
    for (slot, (&o, &s)) in open.iter().zip(&shut).enumerate() {
        assert!(o > 25, "{head}: the open eye {slot} shows {o} eyeball pixels");
        assert!(s * 12 < o, "{head}: shut, eye {slot} still shows {s} of its {o} eyeball pixels");
    }
    // Slot 0 is the head's left eye (+x).
    assert!(
        left[0] * 12 < open[0] && left[1] * 10 > open[1] * 9,
        "{head}: blink_l shuts only the left eye: {left:?} of {open:?}"
    );
}

/// Looking 12° to the head's left and 10° up, each eye's front turns toward the point 1 m away
/// in that direction; looking 55° aside, each turns as far as the eyes go ([`eyes::MAX_TURN`]).
fn eyes_turn_to_the_gaze(gpu: &Gpu, scene: &mut Scene, head: &str) {
    let found = eyes_left_first(scene);
    let (_, rest) = draw(gpu, scene, Channels::default());
    let (_, turned) = draw(gpu, scene, channels(&[("gaze_yaw", 12.0), ("gaze_pitch", 10.0)]));
    let (_, far) = draw(gpu, scene, channels(&[("gaze_yaw", 55.0)]));
    let per_mm = scene.rig.binding.units.per_mm();
    let middle = (found[0].centre + found[1].centre) / 2.0;
    let (yaw, pitch) = (12f32.to_radians(), 10f32.to_radians());
    let direction = glam::Vec3::new(yaw.sin() * pitch.cos(), pitch.sin(), yaw.cos() * pitch.cos());
    let target = middle + 1000.0 * per_mm * direction;
    for eye in &found {
        // The eyeball's front: its vertices within 25° of the way it looks at rest.
        let cap: Vec<u32> = eye
            .vertices
            .iter()
            .copied()
            .filter(|&v| (glam::Vec3::from(rest[v as usize]) - eye.centre).normalize().dot(eye.forward) > 0.9)
            .collect();
        let front = |positions: &[[f32; 3]]| {
            cap.iter().map(|&v| glam::Vec3::from(positions[v as usize])).sum::<glam::Vec3>() / cap.len() as f32
                - eye.centre
        };
        let (before, after) = (front(&rest), front(&turned));
        let wanted = (target - eye.centre).normalize();
        assert!(eye.forward.angle_between(wanted) < eyes::MAX_TURN, "{head}: the gaze lies within the eyes' reach");
        // The front turns with the eyeball, from where the eye looked at rest to the target.
        let turn = glam::Quat::from_rotation_arc(eye.forward, wanted);
        let error = after.angle_between(turn * before).to_degrees();
        assert!(error < 0.3, "{head}: the eye at {} looks {error:.2}° off its target", eye.centre);
        let reach = before.angle_between(front(&far));
        assert!((reach - eyes::MAX_TURN).abs() < 0.3f32.to_radians(), "{head}: turned {reach} rad at 55° aside");
    }
}

/// Turned 25° to the left and 10° down, every marker above the neck (the chin's included) moves as
/// one rigid body by exactly that rotation; the lowest vertices (the shoulders or the neck's cut)
/// stay.
fn the_head_turns_rigidly(gpu: &Gpu, scene: &mut Scene, head: &str, neck_prefix: &str) {
    let (_, rest) = draw(gpu, scene, Channels::default());
    let (_, turned) = draw(gpu, scene, channels(&[("head_yaw", 25.0), ("head_pitch", -10.0)]));
    let binding = &scene.rig.binding;
    let points: Vec<usize> = (0..binding.names.len())
        .filter(|&m| !binding.names[m].starts_with(neck_prefix))
        .map(|m| binding.vertices[m] as usize)
        .collect();
    assert!(points.len() > 10, "{head}: {} markers", points.len());
    let centroid = |positions: &[[f32; 3]]| {
        points.iter().map(|&v| glam::Vec3::from(positions[v])).sum::<glam::Vec3>() / points.len() as f32
    };
    let (c0, c1) = (centroid(&rest), centroid(&turned));
    // Yaw about +y toward +x, then pitch tipping the front down (10° down is a negative pitch).
    let rotation = glam::Quat::from_rotation_y(25f32.to_radians()) * glam::Quat::from_rotation_x(10f32.to_radians());
    let size = scene.radius;
    for &v in &points {
        let expected = rotation * (glam::Vec3::from(rest[v]) - c0);
        let error = (glam::Vec3::from(turned[v]) - c1 - expected).length();
        assert!(error < 1e-4 * size, "{head}: marker vertex {v} is {error} off the rigid turn");
    }
    let lowest = scene.rig.mesh.positions.iter().map(|p| p[1]).fold(f32::MAX, f32::min);
    let base: Vec<usize> =
        (0..rest.len()).filter(|&v| scene.rig.mesh.positions[v][1] <= lowest + 1e-4 * size).collect();
    assert!(!base.is_empty());
    assert!(base.iter().all(|&v| rest[v] == turned[v]), "{head}: the neck's base stays");
}

#[test]
fn the_default_head_blinks_looks_and_turns() {
    let gpu = gpu();
    let model = speaker();
    let mut scene = default_scene(&gpu, &model);
    lids_cover_the_eyes(&gpu, &mut scene, "default");
    eyes_turn_to_the_gaze(&gpu, &mut scene, "default");
    the_head_turns_rigidly(&gpu, &mut scene, "default", "F");
}

#[test]
fn the_ict_head_blinks_looks_and_turns() {
    let Some(ict) = ict_dir() else { return };
    let gpu = gpu();
    let mut scene = ict_scene(&gpu, &ict);
    lids_cover_the_eyes(&gpu, &mut scene, "ICT");
    eyes_turn_to_the_gaze(&gpu, &mut scene, "ICT");
    the_head_turns_rigidly(&gpu, &mut scene, "ICT", "F");
}

/// The blinks a manifest lists, as (start, end) in s.
fn listed_blinks(dir: &Path) -> Vec<(f64, f64)> {
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    let Some(blinks) = manifest["blinks"].as_array() else { return Vec::new() };
    blinks
        .iter()
        .map(|b| {
            let f = |k: &str| b[k].as_f64().unwrap();
            (f("start_s"), f("start_s") + f("closing_s") + f("shut_s") + f("opening_s"))
        })
        .collect()
}

/// A track that holds the built-in speaker at rest.
fn rest_track(dir: &Path) -> String {
    let path = dir.join("rest.json");
    std::fs::write(&path, r#"{"keys": [{"time": 0.0, "values": {"f1": 0.0}}]}"#).unwrap();
    path.display().to_string()
}

/// 20 s of the built-in speaker at rest, only its first frame drawn; the manifest plans them all.
fn plan(dir: &Path, name: &str, extra: &[&str]) -> Vec<(f64, f64)> {
    let (out, track) = (dir.join(name), rest_track(dir));
    let out_s = out.display().to_string();
    let mut args = vec![
        "sequence",
        "--track",
        &track,
        "--duration",
        "20",
        "--fps",
        "10",
        "--size",
        "48x32",
        "--frames",
        "0..1",
        "-o",
        &out_s,
    ];
    args.extend(extra);
    ok(&args);
    listed_blinks(&out)
}

#[test]
fn sequences_blink_naturally_reproducibly_and_out_of_the_window() {
    let dir = tempdir();
    let natural = plan(dir.path(), "natural", &[]);
    // 26 a minute: about 9 in 20 s.
    assert!((3..=16).contains(&natural.len()), "{} blinks in 20 s: {natural:?}", natural.len());
    assert!(
        natural.iter().all(|&(a, b)| 0.0 <= a && a < b && b <= 20.0 && (0.2..0.45).contains(&(b - a))),
        "{natural:?}"
    );
    assert_eq!(plan(dir.path(), "again", &[]), natural, "the same seed, the same blinks");
    assert_ne!(plan(dir.path(), "seed2", &["--seed", "2"]), natural);
    let free = plan(dir.path(), "free", &["--blink-free", "4..12"]);
    assert!(free.iter().all(|&(a, b)| b <= 4.0 || a >= 12.0), "{free:?}");
    assert!(free.iter().any(|&(a, _)| a >= 12.0), "blinks resume after the window: {free:?}");
    assert!(plan(dir.path(), "still", &["--still-eyes"]).is_empty());
    assert!(plan(dir.path(), "off", &["--blinks", "off"]).is_empty());
    let track = rest_track(dir.path());
    let unused = dir.path().join("unused").display().to_string();
    let bad = facefactor(&["sequence", "--track", &track, "--blink-free", "3..1", "-o", &unused]);
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert!(!bad.status.success() && stderr.contains("3..1"), "{stderr}");
}

/// A track that keys `blink` blinks in a sequence as it says (natural blinks or not).
#[test]
fn a_blink_keyed_in_the_track_is_drawn() {
    let dir = tempdir();
    let shut = dir.path().join("shut.json");
    std::fs::write(&shut, r#"{"keys": [{"time": 0.0, "values": {"f1": 0.0, "blink": 1.0}}]}"#).unwrap();
    let frame = |name: &str, track: &str, blinks: &str| {
        let out = dir.path().join(name);
        let out_s = out.display().to_string();
        let args =
            ["sequence", "--track", track, "--duration", "0", "--size", "96x96", "--blinks", blinks, "-o", &out_s];
        ok(&args);
        image::open(out.join("frame_000000.png")).unwrap().to_rgba8()
    };
    let (shut_s, open_s) = (shut.display().to_string(), rest_track(dir.path()));
    let open = frame("open", &open_s, "off");
    for blinks in ["natural", "off"] {
        let shut = frame(&format!("shut-{blinks}"), &shut_s, blinks);
        let changed = shut.pixels().zip(open.pixels()).filter(|(a, b)| a != b).count();
        assert!(changed > 10, "--blinks {blinks}: the keyed blink shuts the eyes ({changed} pixels changed)");
    }
}

/// A blink from a file shuts the eyes in the frames it spans and nowhere else.
#[test]
fn a_blink_from_a_file_is_drawn_where_it_says() {
    let dir = tempdir();
    let times = dir.path().join("blinks.csv");
    std::fs::write(&times, "start,closing,shut,opening\n0.3,0.1,0.2,0.1\n").unwrap();
    let (times_s, track) = (times.display().to_string(), rest_track(dir.path()));
    let render = |name: &str, blinks: &str| {
        let out = dir.path().join(name);
        let out_s = out.display().to_string();
        let size = ["--size", "160x160"];
        ok(&[
            "sequence",
            "--track",
            &track,
            "--duration",
            "1",
            "--fps",
            "10",
            size[0],
            size[1],
            "--blinks",
            blinks,
            "-o",
            &out_s,
        ]);
        (0..10).map(|i| image::open(out.join(format!("frame_{i:06}.png"))).unwrap().to_rgba8()).collect::<Vec<_>>()
    };
    let (with, without) = (render("with", &times_s), render("without", "off"));
    let listed = listed_blinks(&dir.path().join("with"));
    assert!(listed.len() == 1 && (listed[0].0 - 0.3).abs() < 1e-9 && (listed[0].1 - 0.7).abs() < 1e-9, "{listed:?}");
    // Frames 0–3 come before the blink; 4 and 5 are shut; 7–9 after it.
    for i in [0, 1, 2, 3, 7, 8, 9] {
        assert!(with[i] == without[i], "frame {i} is outside the blink");
    }
    for i in [4, 5] {
        let changed = with[i].pixels().zip(without[i].pixels()).filter(|(a, b)| a != b).count();
        assert!(changed > 10, "frame {i} is shut: {changed} pixels changed");
    }
    let unused = dir.path().join("unused");
    let bad =
        facefactor(&["sequence", "--track", &track, "--blinks", "nowhere.csv", "-o", &unused.display().to_string()]);
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert!(!bad.status.success() && stderr.contains("nowhere.csv"), "{stderr}");
    assert!(!unused.exists(), "a refused plan writes nothing");
}

/// Natural gaze: seeded shifts listed in the manifest, none where it is off or the track keys the
/// gaze; drawn, it moves only the eyes.
#[test]
fn natural_gaze_is_listed_reproducible_and_moves_only_the_eyes() {
    let dir = tempdir();
    let shifts = |name: &str, extra: &[&str]| -> Vec<serde_json::Value> {
        plan(dir.path(), name, extra);
        let manifest: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.path().join(name).join("manifest.json")).unwrap())
                .unwrap();
        manifest["saccades"].as_array().cloned().unwrap_or_default()
    };
    let natural = shifts("natural", &[]);
    // About 50 a minute: some 17 in 20 s.
    assert!((6..=30).contains(&natural.len()), "{} shifts in 20 s", natural.len());
    for s in &natural {
        let to = [s["to"][0].as_f64().unwrap(), s["to"][1].as_f64().unwrap()];
        assert!(to[0].hypot(to[1]) < 13.0 && s["duration_s"].as_f64().unwrap() < 0.06, "{s}");
    }
    assert_eq!(shifts("again", &[]), natural);
    assert!(shifts("off", &["--gaze-motion", "off"]).is_empty());
    let keyed = dir.path().join("look.json");
    std::fs::write(&keyed, r#"{"keys": [{"time": 0.0, "values": {"f1": 0.0, "gaze_yaw": 10.0}}]}"#).unwrap();
    let out = dir.path().join("keyed");
    ok(&[
        "sequence",
        "--track",
        keyed.to_str().unwrap(),
        "--duration",
        "20",
        "--size",
        "48x32",
        "--frames",
        "0..1",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(!std::fs::read_to_string(out.join("manifest.json")).unwrap().contains("saccades"));

    // Drawn: frames differ from still eyes, only in the rows of the eyes (where a blink changes pixels).
    let track = rest_track(dir.path());
    let frames = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let mut args = vec![
            "sequence",
            "--track",
            &track,
            "--duration",
            "12",
            "--fps",
            "1",
            "--size",
            "200x200",
            "-o",
            out.to_str().unwrap(),
        ];
        args.extend(extra);
        ok(&args);
        (0..12).map(|i| image::open(out.join(format!("frame_{i:06}.png"))).unwrap().to_rgba8()).collect::<Vec<_>>()
    };
    let (moving, still) = (frames("moving", &["--blinks", "off"]), frames("still", &["--still-eyes"]));
    let shut = dir.path().join("shut.png");
    ok(&["render", "--set", "blink=1", "--size", "200x200", "-o", shut.to_str().unwrap()]);
    let shut = image::open(&shut).unwrap().to_rgba8();
    let rows = |a: &image::RgbaImage, b: &image::RgbaImage| -> Vec<u32> {
        let mut rows: Vec<u32> =
            a.enumerate_pixels().filter(|(x, y, p)| b.get_pixel(*x, *y) != *p).map(|(_, y, _)| y).collect();
        rows.dedup();
        rows
    };
    let eyes = rows(&shut, &still[0]);
    let (top, bottom) = (eyes[0], *eyes.last().unwrap());
    let mut changed = 0;
    for (m, s) in moving.iter().zip(&still) {
        let r = rows(m, s);
        changed += usize::from(!r.is_empty());
        assert!(r.iter().all(|&y| y + 2 >= top && y <= bottom + 2), "rows {r:?} outside the eyes' {top}..{bottom}");
    }
    assert!(changed >= 6, "natural gaze moved the eyes in {changed} of 12 frames");
}

/// Natural head motion: drawn from the seed (the same twice), it moves the head in the frames,
/// and the manifest says so.
#[test]
fn natural_head_motion_moves_the_head_reproducibly() {
    let dir = tempdir();
    let voice = dir.path().join("voice.wav");
    crate::util::write_wav_of(&voice, 2.0, |t| {
        let syllable = (std::f64::consts::PI * (t * 4.0).fract()).sin().powi(2);
        8000.0 * syllable * (std::f64::consts::TAU * 140.0 * t).sin()
    });
    let track = rest_track(dir.path());
    let frames = |name: &str, motion: &str| {
        let out = dir.path().join(name);
        let (voice, out_s) = (voice.display().to_string(), out.display().to_string());
        let args = [
            "sequence",
            "--track",
            &track,
            "--audio",
            &voice,
            "--fps",
            "5",
            "--size",
            "96x96",
            "--blinks",
            "off",
            "--gaze-motion",
            "off",
            "--head-motion",
            motion,
            "-o",
            &out_s,
        ];
        ok(&args);
        let frames: Vec<Vec<u8>> =
            (0..10).map(|i| std::fs::read(out.join(format!("frame_{i:06}.png"))).unwrap()).collect();
        (frames, std::fs::read_to_string(out.join("manifest.json")).unwrap())
    };
    let (natural, manifest) = frames("natural", "natural");
    assert!(manifest.contains(r#""head_motion": "natural""#), "{manifest}");
    assert_eq!(frames("again", "natural").0, natural);
    let (still, _) = frames("still", "off");
    let moved = natural.iter().zip(&still).filter(|(a, b)| a != b).count();
    assert!(moved >= 8, "the head moved in {moved} of 10 frames");
}
