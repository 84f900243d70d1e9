//! The viewer: its edited state against closed forms, and the window itself under Xvfb (a real
//! X server, lavapipe for Vulkan), driven by scripts: the screenshot shows the face and the
//! panels, a slider changes the face, keys saved there render with `facefactor sequence`.

use std::path::Path;
use std::process::{Command, Output};
use std::sync::Mutex;

use facefactor::anim::Interpolation;
use facefactor::gpu::{Camera, View};
use facefactor::viewer::{Script, Step, ViewerError, ViewerState};

use crate::util::{ok, speaker_model, tempdir};

fn state() -> ViewerState {
    let (model, _) = speaker_model(400, 3);
    let camera =
        Camera::framing(View::Front, facefactor::gpu::Shot::Face, glam::Vec3::ZERO, 1.0, f32::NEG_INFINITY, 1.0);
    ViewerState::new(&model, 10.0, camera)
}

#[test]
fn keys_are_added_updated_deleted_and_interpolated() {
    let mut s = state();
    s.interpolation = Interpolation::Linear;
    s.values[0] = 1.0;
    s.add_or_update_key();
    s.set_time(2.0);
    s.values[0] = 3.0;
    s.values[3] = -2.0;
    s.add_or_update_key();
    assert_eq!(s.keys().len(), 2);
    // A linear segment from (0, 1) to (2, 3): f1(t) = 1 + t; f4 from 0 to −2: −t.
    s.set_time(0.5);
    assert!((s.values[0] - 1.5).abs() < 1e-6 && (s.values[3] + 0.5).abs() < 1e-6, "{:?}", s.values);
    // Within half a frame (0.05 s at 10 fps) of a key, adding updates it.
    s.set_time(2.04);
    assert_eq!(s.key_here(), Some(1));
    s.values[0] = 5.0;
    s.add_or_update_key();
    assert_eq!(s.keys().len(), 2);
    assert_eq!(s.keys()[1].values["f1"], 5.0);
    assert_eq!(s.keys()[1].time, 2.0);
    s.jump_to_key(false);
    assert_eq!(s.timeline.time_s, 0.0);
    assert_eq!(s.values[0], 1.0);
    s.jump_to_key(false);
    assert_eq!(s.timeline.time_s, 0.0, "no key before the first");
    s.jump_to_key(true);
    assert_eq!(s.timeline.time_s, 2.0);
    s.delete_key();
    assert_eq!(s.keys().len(), 1);
    s.set_time(1.0);
    assert_eq!(s.values[0], 1.0, "one key left: its value holds everywhere");
}

#[test]
fn playback_wraps_when_looping_and_stops_at_the_end_otherwise() {
    let mut s = state();
    s.timeline.length_s = 2.0;
    s.set_time(1.5);
    s.timeline.speed = 2.0;
    s.play();
    s.advance(0.5);
    assert!((s.timeline.time_s - 0.5).abs() < 1e-12, "1.5 + 2 × 0.5 = 2.5 wraps to 0.5");
    s.timeline.looping = false;
    s.advance(1.0);
    assert_eq!(s.timeline.time_s, 2.0);
    assert!(!s.timeline.playing);
    s.play();
    assert_eq!(s.timeline.time_s, 0.0, "play from the end starts over");
    assert_eq!(s.timeline.frame_count(), 21);
}

#[test]
fn script_steps_act_on_the_state_and_name_what_is_wrong() {
    let dir = tempdir();
    let path = dir.path().join("s.json");
    std::fs::write(&path, r#"{"steps": [{"set": {"f2": 1.5}}, "add_key", {"time": 0.3}, {"overlay": "vectors:f5"}]}"#)
        .unwrap();
    let script = Script::read(&path).unwrap();
    let mut s = state();
    for step in &script.steps {
        step.apply(&mut s).unwrap();
    }
    assert_eq!(s.values[1], 1.5);
    assert_eq!(s.keys().len(), 1);
    assert_eq!(s.timeline.time_s, 0.3);
    assert_eq!(s.overlay, Some(facefactor::scene::OverlayKind::Vectors(4)));

    let err = Step::Set([("f9".to_string(), 1.0)].into()).apply(&mut s).unwrap_err();
    assert!(matches!(err, ViewerError::UnknownFactor { .. }), "{err}");
    assert!(err.to_string().contains("f1, f2, f3, f4, f5"), "{err}");
    std::fs::write(&path, "{\"steps\": [\n  \"add_key\",\n  \"jump\"\n]}").unwrap();
    let err = Script::read(&path).unwrap_err().to_string();
    assert!(err.starts_with(&format!("{}:3:", path.display())) && err.contains("jump"), "{err}");
    assert!(matches!(s.save_track(&dir.path().join("nothing.json")), Ok(())));
    let mut empty = state();
    assert!(matches!(empty.save_track(&dir.path().join("empty.json")), Err(ViewerError::NoKeys)));
    assert!(!dir.path().join("empty.json").exists());
}

/// The channels: set by name (checked against their ranges), keyed only once set, played back
/// from the keys; natural blinks and gaze only while playing, never over keyed ones.
#[test]
fn channels_are_set_keyed_and_played_like_factors() {
    let mut s = state();
    s.interpolation = Interpolation::Linear;
    s.timeline.length_s = 2.0;
    s.set_time(1.0);
    s.add_or_update_key();
    assert!(s.keys()[0].values.keys().all(|k| k.starts_with('f')), "no channel keyed before it is set");
    assert_eq!(s.channels_now(), facefactor::anim::Channels::default());
    s.set_value("blink", 1.0).unwrap();
    s.set_value("head_yaw", 20.0).unwrap();
    s.add_or_update_key();
    assert_eq!((s.keys()[0].values["blink"], s.keys()[0].values["head_yaw"]), (1.0, 20.0));
    // Keyed once, a channel at rest is keyed too: open and straight at 0 s.
    s.set_time(0.0);
    s.set_value("blink", 0.0).unwrap();
    s.set_value("head_yaw", 0.0).unwrap();
    s.add_or_update_key();
    assert_eq!((s.keys()[0].values["blink"], s.keys()[0].values["head_yaw"]), (0.0, 0.0));
    s.set_time(0.5);
    let now = s.channels_now();
    assert_eq!((now.blink, now.head_rotation[0], now.gaze), ([0.5; 2], 10.0, None), "{now:?}");
    let err = s.set_value("gaze_yaw", 75.0).unwrap_err().to_string();
    assert!(err.contains("gaze_yaw = 75") && err.contains("-60…60"), "{err}");
    // Playing, the keyed blink is played, and natural gaze moves the eyes off the aim.
    s.play();
    s.advance(0.25);
    let now = s.channels_now();
    assert_eq!(now.blink, [0.75; 2]);
    assert_ne!(now.gaze_offset, [0.0; 2], "natural gaze while playing");
    s.natural = false;
    assert_eq!(s.channels_now().gaze_offset, [0.0; 2]);
}

/// One X server at a time: `xvfb-run -a` picks a free display, but two starting together race.
static DISPLAY: Mutex<()> = Mutex::new(());

/// `facefactor view ARGS` in a window of 800×500 on a fresh Xvfb, run in `dir`.
fn view(dir: &Path, args: &[&str]) -> Output {
    let _one = DISPLAY.lock().unwrap_or_else(|e| e.into_inner());
    let out = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1024x768x24", env!("CARGO_BIN_EXE_facefactor"), "view", "--window", "800x500"])
        .args(args)
        .current_dir(dir)
        .output()
        .expect("xvfb-run runs (install the xvfb package: .ci/run does)");
    assert!(out.status.success(), "facefactor view {args:?} failed:\n{}", String::from_utf8_lossy(&out.stderr));
    out
}

fn png(path: &Path) -> image::RgbaImage {
    image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).to_rgba8()
}

/// Lit skin of the default face: bright, red over green over blue (the panel's coloured factor
/// names have far less blue).
fn is_skin(p: &image::Rgba<u8>) -> bool {
    let [r, g, b, _] = p.0.map(i32::from);
    r > 120 && r > g + 15 && g > b && b > 90
}

/// The render background, #2b3038.
fn is_background(p: &image::Rgba<u8>) -> bool {
    let [r, g, b, _] = p.0.map(i32::from);
    (r - 0x2b).abs() <= 2 && (g - 0x30).abs() <= 2 && (b - 0x38).abs() <= 2
}

fn count(
    image: &image::RgbaImage,
    x: std::ops::Range<u32>,
    y: std::ops::Range<u32>,
    f: impl Fn(&image::Rgba<u8>) -> bool,
) -> usize {
    x.flat_map(|x| y.clone().map(move |y| (x, y))).filter(|&(x, y)| f(image.get_pixel(x, y))).count()
}

#[test]
fn the_screenshot_shows_the_face_beside_the_panels() {
    let dir = tempdir();
    view(dir.path(), &["--view", "front", "--msaa", "1", "--screenshot", "window.png"]);
    let shot = png(&dir.path().join("window.png"));
    assert_eq!(shot.dimensions(), (800, 500));
    let (w, h) = shot.dimensions();
    let skin = count(&shot, 0..w, 0..h, is_skin);
    let background = count(&shot, 0..w, 0..h, is_background);
    assert!(skin > (w * h) as usize / 20, "{skin} skin pixels");
    assert!(background > (w * h) as usize / 10, "{background} background pixels");
    // The factor panel on the left (default 290 points wide) and the timeline at the bottom: no
    // face there, a uniform dark fill with light text on it.
    for (name, xs, ys) in [("factor panel", 0..250, 0..h), ("timeline", 320..w, h - 150..h)] {
        let area = xs.len() * ys.len();
        assert_eq!(count(&shot, xs.clone(), ys.clone(), is_skin), 0, "{name}: skin");
        assert_eq!(count(&shot, xs.clone(), ys.clone(), is_background), 0, "{name}: background");
        let dark = count(&shot, xs.clone(), ys.clone(), |p| p.0[..3].iter().all(|&c| c < 40));
        let text = count(&shot, xs, ys, |p| p.0[..3].iter().all(|&c| c > 150));
        assert!(dark > area / 2, "{name}: {dark} dark of {area}");
        assert!(text > 100, "{name}: {text} light (text) pixels");
    }
}

/// egui lays its panels out over the first frames: a script that asks for the window at once
/// gets it once they hold still, every pixel opaque and the timeline whole (taken at once, a band
/// beside the side panel was transparent and the timeline's curves were missing).
#[test]
fn a_window_screenshot_asked_for_at_once_waits_for_the_panels() {
    let dir = tempdir();
    std::fs::write(dir.path().join("s.json"), r#"{"steps": [{"set": {"f1": -1.5}}, {"screenshot": "w.png"}, "quit"]}"#)
        .unwrap();
    view(dir.path(), &["--view", "front", "--msaa", "1", "--script", "s.json"]);
    let shot = png(&dir.path().join("w.png"));
    let (w, h) = shot.dimensions();
    assert_eq!(count(&shot, 0..w, 0..h, |p| p.0[3] < 255), 0, "transparent pixels");
    let timeline = count(&shot, 320..w, h - 150..h, is_background);
    assert_eq!(timeline, 0, "the face shows where the timeline belongs");
}

#[test]
fn a_scripted_slider_change_changes_the_face_within_the_frame() {
    let dir = tempdir();
    let script = r#"{"steps": [
        {"frames": 2}, {"screenshot": "before.png"},
        {"set": {"f1": 3.0}}, {"screenshot": "after.png"},
        {"screenshot": {"path": "face.png", "size": [200, 150]}},
        "quit"
    ]}"#;
    std::fs::write(dir.path().join("s.json"), script).unwrap();
    view(dir.path(), &["--view", "front", "--msaa", "1", "--script", "s.json"]);
    let (before, after) = (png(&dir.path().join("before.png")), png(&dir.path().join("after.png")));
    let (w, h) = before.dimensions();
    let differ = |x: std::ops::Range<u32>, y: std::ops::Range<u32>| {
        x.flat_map(|x| y.clone().map(move |y| (x, y)))
            .filter(|&(x, y)| {
                let (a, b) = (before.get_pixel(x, y).0, after.get_pixel(x, y).0);
                (0..3).any(|c| a[c].abs_diff(b[c]) > 10)
            })
            .count()
    };
    // The face region (right of the panel, above the timeline) changes in the same frame.
    let face_changed = differ(320..w, 0..h - 180);
    assert!(face_changed > 1500, "{face_changed} face pixels changed");
    // The headless renderer at a chosen size draws the same face: the slider reached the GPU.
    ok(&["render", "--set", "f1=3", "--view", "front", "--shot", "face", "--size", "200x150", "--msaa", "1", "-o"]
        .iter()
        .copied()
        .chain([dir.path().join("render.png").to_str().unwrap()])
        .collect::<Vec<_>>());
    assert_eq!(png(&dir.path().join("face.png")), png(&dir.path().join("render.png")));
}

#[test]
fn keys_saved_in_the_viewer_render_as_a_sequence() {
    let dir = tempdir();
    let script = r#"{"steps": [
        {"set": {"f1": 2.0}}, "add_key",
        {"time": 1.0}, {"set": {"f1": -1.5, "f4": 2.0}}, "add_key",
        {"set": {"f5": 1.0}}, "add_key",
        {"time": 0.5}, "add_key", "delete_key",
        {"save_track": "keys.json"},
        "quit"
    ]}"#;
    std::fs::write(dir.path().join("s.json"), script).unwrap();
    view(dir.path(), &["--script", "s.json"]);
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("keys.json")).unwrap()).unwrap();
    let keys = saved["keys"].as_array().unwrap();
    assert_eq!(keys.len(), 2, "{saved}");
    assert_eq!((keys[0]["time"].as_f64(), keys[1]["time"].as_f64()), (Some(0.0), Some(1.0)));
    assert_eq!(keys[0]["values"]["f1"], 2.0);
    assert_eq!(keys[1]["values"]["f1"], -1.5);
    assert_eq!(keys[1]["values"]["f4"], 2.0);
    assert_eq!(keys[1]["values"]["f5"], 1.0, "the second add at t = 1 updated the key there");

    let d = dir.path();
    let path = |name: &str| d.join(name).to_str().unwrap().to_string();
    let common = ["--view", "front", "--shot", "face", "--size", "96x72", "--msaa", "1"];
    // The eyes held still, as a still's are.
    let mut args = vec![
        "sequence".to_string(),
        "--track".into(),
        path("keys.json"),
        "--fps".into(),
        "10".into(),
        "--still-eyes".into(),
    ];
    args.extend(common.iter().map(|s| s.to_string()));
    args.extend(["-o".into(), path("seq")]);
    ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let frames: Vec<_> = (0..=10).map(|i| png(&d.join(format!("seq/frame_{i:06}.png")))).collect();
    assert!(!d.join("seq/frame_000011.png").exists(), "1 s at 10 fps is 11 frames");
    for (set, frame) in [("f1=2", &frames[0]), ("f1=-1.5,f4=2,f5=1", &frames[10])] {
        let mut args = vec!["render", "--set", set];
        args.extend(common);
        let out = path("still.png");
        args.extend(["-o", &out]);
        ok(&args);
        assert!(png(&d.join("still.png")) == *frame, "the sequence's frame for {set} is not the still");
    }
    assert!(frames[5] != frames[0] && frames[5] != frames[10], "mid-way the face is between the keys");

    // Opened again with --track, the viewer at t = 0.5 shows the sequence's frame 5.
    let script = r#"{"steps": [{"time": 0.5}, {"screenshot": {"path": "half.png", "size": [96, 72]}}, "quit"]}"#;
    std::fs::write(d.join("half.json"), script).unwrap();
    view(d, &["--track", "keys.json", "--view", "front", "--msaa", "1", "--script", "half.json"]);
    assert!(png(&d.join("half.png")) == frames[5], "the viewer's pose at 0.5 s is not the sequence's frame 5");

    // The channels' sliders pose eyes and head as `render --set` does.
    let set = "f1=1,blink=0.8,head_yaw=15";
    let script = r#"{"steps": [{"set": {"f1": 1, "blink": 0.8, "head_yaw": 15}}, {"screenshot": {"path": "posed.png", "size": [96, 72]}}, "quit"]}"#;
    std::fs::write(d.join("posed.json"), script).unwrap();
    view(d, &["--view", "front", "--msaa", "1", "--script", "posed.json"]);
    let mut args = vec!["render", "--set", set];
    args.extend(common);
    let out = path("posed-still.png");
    args.extend(["-o", &out]);
    ok(&args);
    assert!(png(&d.join("posed.png")) == png(&d.join("posed-still.png")), "the viewer's {set} is not the still's");
}

#[test]
fn view_without_a_display_says_what_is_missing_in_one_line() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_facefactor"))
        .arg("view")
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    assert!(err.contains("DISPLAY") && err.contains("xvfb-run"), "{err}");
}
