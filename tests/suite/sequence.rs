//! `facefactor sequence` as a researcher runs it: frames and manifest, resuming, ranges from several
//! processes into one folder, manipulations visible in the frames, the video checked with ffprobe,
//! and a real HPRC utterance resynthesised with its audio.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::util::{HPRC_FIT, facefactor, hprc_dir, ok, tempdir, write_wav};

/// f1 (jaw) moves, f4 (lips) moves, over 0.5 s.
const TRACK: &str = r#"{"keys": [
  {"time": 0.0, "values": {"f1": 0.0, "f4": 0.0}},
  {"time": 0.25, "values": {"f1": -3.0, "f4": 2.0}, "interpolation": "linear"},
  {"time": 0.5, "values": {"f1": 1.0, "f4": -2.0}}
]}"#;

fn write_track(dir: &Path) -> String {
    let path = dir.join("track.json");
    std::fs::write(&path, TRACK).unwrap();
    path.display().to_string()
}

fn sequence(track: &str, out: &Path, extra: &[&str]) -> std::process::Output {
    let out = out.display().to_string();
    let mut args = vec!["sequence", "--track", track, "--fps", "10", "--size", "96x64", "-o", &out];
    args.extend(extra);
    ok(&args)
}

fn frames(dir: &Path) -> Vec<Vec<u8>> {
    let mut names: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .collect();
    names.sort();
    names.iter().map(|p| std::fs::read(p).unwrap()).collect()
}

fn manifest(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap()
}

fn sha256(path: &str) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(std::fs::read(path).unwrap()).iter().map(|b| format!("{b:02x}")).collect()
}

#[test]
fn a_sequence_writes_its_frames_and_manifest_and_a_rerun_resumes() {
    let dir = tempdir();
    let track = write_track(dir.path());
    let out = dir.path().join("frames");
    sequence(&track, &out, &["--scale", "f1=2", "--freeze", "f5", "--offset", "f1=1,f4=-0.5"]);
    let names: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    let mut expected: Vec<String> = (0..6).map(|i| format!("frame_{i:06}.png")).collect();
    expected.push("manifest.json".into());
    let mut sorted = names.clone();
    sorted.sort();
    assert_eq!(sorted, expected, "six frames (0 to 0.5 s at 10 fps), the manifest, and no temporary files");
    let image = image::open(out.join("frame_000003.png")).unwrap();
    assert_eq!((image.width(), image.height()), (96, 64));

    let m = manifest(&out);
    assert_eq!(m["fps"], 10.0);
    assert_eq!(m["frame_count"], 6);
    assert_eq!(m["size"], serde_json::json!([96, 64]));
    assert_eq!(m["view"], "front");
    let times: Vec<f64> = m["times_s"].as_array().unwrap().iter().map(|t| t.as_f64().unwrap()).collect();
    assert_eq!(times, (0..6).map(|i| i as f64 / 10.0).collect::<Vec<_>>());
    let ops: Vec<String> = m["manipulations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|op| format!("{}:{}", op["op"].as_str().unwrap(), op["factor"].as_str().unwrap_or("-")))
        .collect();
    assert_eq!(ops, ["scale:f1", "freeze:-", "offset:f1", "offset:f4"], "in command-line order");
    assert_eq!(m["track"]["sha256"], sha256(&track));
    assert!(m["model"]["path"].is_null() && m["model"]["sha256"].as_str().unwrap().len() == 64);
    assert_eq!(m["lip_contact"], true, "the built-in model's lips are held at their contact");

    // A rerun skips every frame; with one frame deleted it renders only that one.
    let before = std::fs::metadata(out.join("frame_000002.png")).unwrap().modified().unwrap();
    let again = sequence(&track, &out, &["--scale", "f1=2", "--freeze", "f5", "--offset", "f1=1,f4=-0.5"]);
    let stderr = String::from_utf8_lossy(&again.stderr);
    assert!(stderr.contains("6 of frames 0..6 already there"), "{stderr}");
    assert_eq!(std::fs::metadata(out.join("frame_000002.png")).unwrap().modified().unwrap(), before);
    std::fs::remove_file(out.join("frame_000004.png")).unwrap();
    let again = sequence(&track, &out, &["--scale", "f1=2", "--freeze", "f5", "--offset", "f1=1,f4=-0.5"]);
    let stderr = String::from_utf8_lossy(&again.stderr);
    assert!(stderr.contains("5 of frames 0..6 already there") && stderr.contains("1 frames"), "{stderr}");
    assert!(out.join("frame_000004.png").exists());
    // The scores drawn exactly make another sequence: refused, naming what differs.
    let (out, manipulations) =
        (out.display().to_string(), ["--scale", "f1=2", "--freeze", "f5", "--offset", "f1=1,f4=-0.5"]);
    let mut exact =
        vec!["sequence", "--track", &track, "--fps", "10", "--size", "96x64", "-o", &out, "--no-lip-contact"];
    exact.extend(manipulations);
    let refused = crate::util::facefactor(&exact);
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(!refused.status.success() && stderr.contains("lip_contact"), "{stderr}");
}

#[test]
fn ranges_rendered_apart_land_in_one_folder_identical_to_one_run() {
    let dir = tempdir();
    let track = write_track(dir.path());
    let whole = dir.path().join("whole");
    let split = dir.path().join("split");
    sequence(&track, &whole, &[]);
    sequence(&track, &split, &["--frames", "3.."]);
    assert_eq!(frames(&split).len(), 3);
    sequence(&track, &split, &["--frames", "0..3"]);
    assert_eq!(frames(&split), frames(&whole));
    assert_eq!(manifest(&split), manifest(&whole));
    let beyond = facefactor(&[
        "sequence",
        "--track",
        &track,
        "--fps",
        "10",
        "-o",
        &split.display().to_string(),
        "--frames",
        "6..",
    ]);
    assert!(!beyond.status.success());
    assert!(String::from_utf8_lossy(&beyond.stderr).contains("the sequence has 6 frames"));
}

#[test]
fn a_shape_prior_is_part_of_what_a_folder_holds() {
    let Some(ict) = crate::util::ict_dir() else { return };
    let dir = tempdir();
    let track = write_track(dir.path());
    let out = dir.path().join("frames");
    let mesh = ict.join("generic_neutral_mesh.obj").display().to_string();
    let binding = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/bindings/ict-facekit.json");
    let binding = binding.display().to_string();
    let pucker = ict.join("blendshapes/mouthPucker.obj.gz").display().to_string();
    let rig = ["--mesh", mesh.as_str(), "--binding", binding.as_str(), "--frames", "0..1"];
    sequence(&track, &out, &rig);
    let mut with_prior = rig.to_vec();
    with_prior.extend(["--prior", pucker.as_str()]);
    let out_s = out.display().to_string();
    let mut args = vec!["sequence", "--track", &track, "--fps", "10", "--size", "96x64", "-o", &out_s];
    args.extend(&with_prior);
    let refused = facefactor(&args);
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(
        !refused.status.success() && stderr.contains("holds another sequence") && stderr.contains("prior"),
        "{stderr}"
    );
    args.push("--force");
    ok(&args);
    let prior = &manifest(&out)["prior"];
    assert_eq!(prior["shapes"], serde_json::json!(["mouthPucker"]));
    assert_eq!(prior["ridge"], 1e-3);
}

#[test]
fn a_folder_holding_another_sequence_is_refused_unless_forced() {
    let dir = tempdir();
    let track = write_track(dir.path());
    let out = dir.path().join("frames");
    sequence(&track, &out, &[]);
    let out_s = out.display().to_string();
    let other = facefactor(&["sequence", "--track", &track, "--fps", "20", "--size", "96x64", "-o", &out_s]);
    assert!(!other.status.success());
    let stderr = String::from_utf8_lossy(&other.stderr);
    assert!(
        stderr.contains("holds another sequence") && stderr.contains("fps") && stderr.contains("--force"),
        "{stderr}"
    );
    assert_eq!(frames(&out).len(), 6, "the refused run left the folder alone");
    ok(&["sequence", "--track", &track, "--fps", "20", "--size", "96x64", "-o", &out_s, "--force"]);
    assert_eq!(frames(&out).len(), 11);
    assert_eq!(manifest(&out)["fps"], 20.0);
    // The overlay is part of what a folder holds: frames with and without it never mix.
    let overlaid = facefactor(&[
        "sequence",
        "--track",
        &track,
        "--fps",
        "20",
        "--size",
        "96x64",
        "--overlay",
        "markers",
        "-o",
        &out_s,
    ]);
    let stderr = String::from_utf8_lossy(&overlaid.stderr);
    assert!(!overlaid.status.success() && stderr.contains("overlay"), "{stderr}");
}

#[test]
fn manipulations_show_in_the_frames() {
    let dir = tempdir();
    let track = write_track(dir.path());
    // The eyes held still: natural blinks would tell frames apart that the factors do not.
    let sequence = |out: &Path, extra: &[&str]| sequence(&track, out, &[extra, &["--still-eyes"]].concat());
    let distinct = |frames: &[Vec<u8>]| {
        let mut f = frames.to_vec();
        f.sort();
        f.dedup();
        f.len()
    };
    let normal = dir.path().join("normal");
    sequence(&normal, &[]);
    assert_eq!(distinct(&frames(&normal)), 6, "the track moves the face every frame");

    // Every factor frozen: one image, the rest pose, six times.
    let frozen = dir.path().join("frozen");
    sequence(&frozen, &["--freeze", "f1,f2,f3,f4,f5"]);
    let still = frames(&frozen);
    assert_eq!(distinct(&still), 1);
    let rest = dir.path().join("rest");
    sequence(&rest, &["--scale", "f1=0,f4=0"]);
    assert_eq!(frames(&rest), still, "scaling the only moving factors by 0 gives the same rest pose");

    // Jaw only is the lip factors frozen at 0; the jaw still moves the face every frame.
    let jaw = dir.path().join("jaw");
    sequence(&jaw, &["--only", "jaw"]);
    let no_lips = dir.path().join("no-lips");
    sequence(&no_lips, &["--freeze", "f4,f5"]);
    assert_eq!(frames(&jaw), frames(&no_lips));
    assert_eq!(distinct(&frames(&jaw)), 6);
    assert_ne!(frames(&jaw), frames(&normal));
    let lips = dir.path().join("lips");
    sequence(&lips, &["--only", "lips", "--freeze", "f4"]);
    assert_eq!(frames(&lips), still, "lips only with the one lip factor frozen is the rest pose");
}

fn ffprobe(path: &Path) -> serde_json::Value {
    let out = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-count_frames",
            "-show_entries",
            "stream=codec_type,codec_name,pix_fmt,r_frame_rate,nb_read_frames:format=duration",
            "-of",
            "json",
        ])
        .arg(path)
        .output()
        .expect("ffprobe is on PATH (.ci/run installs ffmpeg)");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn stream<'a>(probe: &'a serde_json::Value, kind: &str) -> &'a serde_json::Value {
    probe["streams"].as_array().unwrap().iter().find(|s| s["codec_type"] == kind).unwrap()
}

#[test]
fn the_video_lasts_as_long_as_the_audio_with_every_frame_at_the_fps() {
    let dir = tempdir();
    let track = write_track(dir.path());
    for (seconds, says) in [(1.2, "held for 0.700 s"), (0.3, "last 0.200 s are cut")] {
        let wav = dir.path().join(format!("a{seconds}.wav"));
        write_wav(&wav, seconds);
        let video = dir.path().join(format!("v{seconds}.mp4"));
        let out = dir.path().join(format!("f{seconds}"));
        let (wav_s, video_s) = (wav.display().to_string(), video.display().to_string());
        let run = sequence(&track, &out, &["--audio", &wav_s, "--video", &video_s]);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(stderr.contains(says), "{stderr}");
        let count = (seconds * 10.0_f64).round() as usize;
        assert_eq!(manifest(&out)["frame_count"], count);
        let probe = ffprobe(&video);
        let v = stream(&probe, "video");
        assert_eq!(v["codec_name"], "h264");
        assert_eq!(v["pix_fmt"], "yuv420p");
        assert_eq!(v["r_frame_rate"], "10/1");
        assert_eq!(v["nb_read_frames"].as_str().unwrap().parse::<usize>().unwrap(), count);
        assert_eq!(stream(&probe, "audio")["codec_name"], "aac");
        let duration: f64 = probe["format"]["duration"].as_str().unwrap().parse().unwrap();
        assert!((duration - seconds).abs() < 0.1, "video {duration} s, audio {seconds} s");
    }
}

#[test]
fn without_ffmpeg_the_error_says_so_and_the_frames_stand() {
    let dir = tempdir();
    let track = write_track(dir.path());
    let out = dir.path().join("frames");
    let video = dir.path().join("v.mp4");
    let empty = tempdir();
    let run = Command::new(env!("CARGO_BIN_EXE_facefactor"))
        .args(["sequence", "--track", &track, "--fps", "10", "--size", "96x64", "-o"])
        .arg(&out)
        .arg("--video")
        .arg(&video)
        .env("PATH", empty.path())
        .output()
        .unwrap();
    assert!(!run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("ffmpeg was not found on PATH") && stderr.contains("PNG frames stand"), "{stderr}");
    assert_eq!(frames(&out).len(), 6);
    assert!(!video.exists());
}

/// Five sensors on the lips and jaw say nothing of the upper face: the HPRC binding holds the nose
/// and cheekbones still, where interpolated from the lips alone they moved with the upper lip.
#[test]
fn the_hprc_binding_holds_the_upper_face_still() {
    let (mesh, layout) = facefactor::synth::default_face_with_binding();
    let nose = layout.markers.iter().find(|m| m.name == "B5").and_then(|m| m.vertex).unwrap() as usize;
    let binding = facefactor::synth::default_face_hprc_binding();
    let under_eyes: Vec<usize> = (0..mesh.positions.len())
        .filter(|&v| {
            let [x, y, z] = mesh.positions[v];
            (20.0..45.0).contains(&x.abs()) && (25.0..36.0).contains(&y) && z > 50.0
        })
        .collect();
    assert!(under_eyes.len() > 100, "{} vertices under the eyes", under_eyes.len());
    let rig = facefactor::rig::Rig::new(mesh, &binding, Path::new("hprc.json")).unwrap();
    // All five sensors moving down by 1 mm together, as the whole mouth does when the jaw drops,
    // and with them the chin's markers on the bone.
    let field = rig.weights.interpolate(&vec![[0.0, -1.0, 0.0]; rig.binding.names.len()]);
    assert_eq!(field[nose], [0.0; 3]);
    let worst = under_eyes.iter().map(|&v| field[v][1].abs()).fold(0.0, f64::max);
    // Held by the layout's still markers alone it followed by 0.34 (and the nose by 0.52); the
    // eyes' rims have no marker, so some of the mouth's motion still reaches them.
    assert!(worst < 0.15, "the skin under the eyes follows the mouth by {worst:.3}");
}

/// The guide's worked example (docs/guide/sequences.md): a real utterance's kinematics, scored by a model of the speaker,
/// rendered on the default face with the utterance's own audio.
#[test]
fn an_hprc_utterance_is_resynthesised_on_the_default_face_with_its_audio() {
    let Some(hprc) = hprc_dir() else { return };
    let dir = tempdir();
    let id = "F01_B01_S01_R01_N";
    let ema = hprc.join(format!("{id}.ema.csv")).display().to_string();
    let wav = hprc.join(format!("{id}.wav"));
    let model = dir.path().join("model.json").display().to_string();
    let scores = dir.path().join("scores.csv").display().to_string();
    ok(&[&["fit", ema.as_str()][..], &HPRC_FIT, &["--markers", "UL,LL,ML,JAW,JAWL", "-o", &model]].concat());
    ok(&["scores", &model, &ema, "-o", &scores]);
    let binding = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/bindings/default-face-hprc.json");
    let out = dir.path().join("frames");
    let video = dir.path().join("utterance.mp4");
    let (binding, wav_s, video_s, out_s) = (
        binding.display().to_string(),
        wav.display().to_string(),
        video.display().to_string(),
        out.display().to_string(),
    );
    let run = ok(&[
        "sequence",
        &model,
        "--track",
        &scores,
        "--size",
        "128x96",
        "--binding",
        &binding,
        "--audio",
        &wav_s,
        "--video",
        &video_s,
        "-o",
        &out_s,
    ]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    let residual: f64 = stderr
        .split("marker RMS residual ")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{stderr}"));
    assert!(residual < 10.0, "the five sensors register onto the face within 1 cm: {residual} mm");

    // The sequence lasts as long as the audio (2.6 s at 30 fps: 78 frames), and so does the video.
    let reader = hound::WavReader::open(&wav).unwrap();
    let audio_s = reader.duration() as f64 / reader.spec().sample_rate as f64;
    let count = (audio_s * 30.0).round() as usize;
    let m = manifest(&out);
    assert_eq!(m["frame_count"], count);
    assert!(m["audio"]["sha256"].as_str().unwrap().len() == 64);
    let probe = ffprobe(&video);
    assert_eq!(stream(&probe, "video")["nb_read_frames"], count.to_string());
    let duration: f64 = probe["format"]["duration"].as_str().unwrap().parse().unwrap();
    assert!((duration - audio_s).abs() < 1.0 / 30.0, "video {duration} s, audio {audio_s} s");
    // The recording moves the face: frames differ.
    let all = frames(&out);
    let mut distinct = all.clone();
    distinct.sort();
    distinct.dedup();
    assert!(distinct.len() > 60, "{} distinct frames of {}", distinct.len(), all.len());
}

#[test]
fn ctrl_c_leaves_no_temporary_files() {
    let dir = tempdir();
    let track = write_track(dir.path());
    let mut frames_seen = 0;
    // Interrupted in setup (after 0.6 s), then once the first frame and once ten frames are
    // written: waiting for them, not for a fixed time, keeps a busy machine's slow setup from
    // moving every signal into it.
    for (trial, frames_first) in [0usize, 1, 10].into_iter().enumerate() {
        let out = dir.path().join(format!("frames{trial}"));
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_facefactor"))
            .args(["sequence", "--track", &track, "--duration", "60", "--fps", "60", "--size", "320x240", "-o"])
            .arg(&out)
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(600));
        let written = || {
            std::fs::read_dir(&out).map_or(0, |d| {
                d.filter(|e| e.as_ref().is_ok_and(|e| e.file_name().to_string_lossy().ends_with(".png"))).count()
            })
        };
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(180);
        while written() < frames_first && std::time::Instant::now() < deadline {
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let killed = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
        assert!(killed.success());
        let status = child.wait().unwrap();
        // 3,600 frames cannot be done yet: it was interrupted, in setup or amid frames.
        assert_eq!(status.code(), Some(130), "trial {trial}: {status:?}");
        let Ok(entries) = std::fs::read_dir(&out) else { continue };
        for e in entries {
            let name = e.unwrap().file_name().to_string_lossy().into_owned();
            assert!(!name.starts_with('.'), "trial {trial}: {name} left behind");
            if name.ends_with(".png") {
                image::open(out.join(&name)).unwrap_or_else(|e| panic!("{name} is whole: {e}"));
                frames_seen += 1;
            }
        }
    }
    assert!(frames_seen > 0, "the later signals came amid the frames");
}
