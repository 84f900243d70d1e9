//! Kills and races: SIGKILL at random moments leaves no partial file under a final name, and a
//! rerun completes to a result byte-identical to an uninterrupted run; processes sharing one
//! sequence folder at once end with what one run writes.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::util::{Lcg, SPEAKER_FIT, ok, start, strings, tempdir};

/// Runs `args` to completion and returns how long it took.
fn timed(args: &[String]) -> Duration {
    let start = Instant::now();
    ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    start.elapsed()
}

/// Starts `args` and SIGKILLs it after `delay` (or lets it finish first).
fn kill_after(args: &[String], delay: Duration) {
    let mut child = start(args);
    std::thread::sleep(delay);
    let _ = child.kill();
    child.wait().unwrap();
}

/// Delays spread over the command's own duration, shuffled a little, so that the kills land in
/// every phase (setup, work, writing).
fn delays(full: Duration, trials: usize, seed: u64) -> Vec<Duration> {
    let mut rng = Lcg(seed);
    (0..trials).map(|i| full.mul_f64((i as f64 + rng.uniform()) / trials as f64)).collect()
}

/// A command that writes one file: after every kill the file is absent or whole (equal to the
/// uninterrupted run's); after them all, a rerun writes it byte for byte.
fn one_file(args: Vec<String>, output: &Path, trials: usize, seed: u64) {
    let full = timed(&args);
    let reference = std::fs::read(output).unwrap();
    for (i, delay) in delays(full, trials, seed).into_iter().enumerate() {
        std::fs::remove_file(output).ok();
        kill_after(&args, delay);
        if let Ok(bytes) = std::fs::read(output) {
            assert!(bytes == reference, "trial {i} (killed after {delay:?}): {} is partial", output.display());
        }
    }
    std::fs::remove_file(output).ok();
    timed(&args);
    assert!(std::fs::read(output).unwrap() == reference, "the rerun differs from an uninterrupted run");
}

#[test]
fn killed_fit_learn_speech_and_export_leave_whole_files_or_none() {
    let dir = tempdir();
    let p = |name: &str| dir.path().join(name).display().to_string();
    ok(&["synth", "--frames", "3000", "-o", &p("rec.c3d")]);
    let mut fit = strings(&["fit", &p("rec.c3d"), "-o", &p("model.json")]);
    fit.extend(strings(&SPEAKER_FIT));
    one_file(fit, &dir.path().join("model.json"), 10, 1);

    ok(&["synth", "--speech", "3", "-o", &p("takes")]);
    let mut learn = strings(&["learn-speech"]);
    for i in 1..=3 {
        learn.push("--take".into());
        learn.push(format!(
            "{},{},{}",
            p("model.json"),
            p(&format!("takes/take0{i}.c3d")),
            p(&format!("takes/take0{i}.TextGrid"))
        ));
    }
    learn.extend(strings(&["-o", &p("speech.json")]));
    one_file(learn, &dir.path().join("speech.json"), 10, 2);

    let export = strings(&["export", &p("model.json"), "-o", &p("face.glb")]);
    one_file(export, &dir.path().join("face.glb"), 10, 3);
}

/// A small, fast sequence of `track` into `out`, with `extra` flags.
fn sequence(track: &Path, out: &Path, extra: &[&str]) -> Vec<String> {
    let mut args = strings(&[
        "sequence",
        "--track",
        track.to_str().unwrap(),
        "--fps",
        "24",
        "--size",
        "48x36",
        "-o",
        out.to_str().unwrap(),
    ]);
    args.extend(strings(extra));
    args
}

/// The frames and manifest of a sequence folder, by name.
fn folder(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .map(|p: PathBuf| (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap()))
        .collect();
    files.sort();
    files
}

#[test]
fn a_killed_sequence_resumes_to_the_uninterrupted_result() {
    let dir = tempdir();
    let track = dir.path().join("track.json");
    std::fs::write(
        &track,
        r#"{"keys": [{"time": 0, "values": {"f1": 0, "f4": 0}}, {"time": 1, "values": {"f1": -2, "f4": 1.5}}]}"#,
    )
    .unwrap();
    let audio = dir.path().join("audio.wav");
    crate::util::write_wav(&audio, 1.0);
    // Setup, frames, the manifest, then the video's encode and write: kills land in each.
    let run = |out: &Path| {
        let video = out.join("face.mp4");
        sequence(&track, out, &["--audio", audio.to_str().unwrap(), "--video", video.to_str().unwrap()])
    };
    let reference_dir = dir.path().join("reference");
    let full = timed(&run(&reference_dir));
    let reference = folder(&reference_dir);
    assert_eq!(reference.len(), 26, "24 frames (the audio's second), the manifest and the video");
    // Eight kills spread over the run, and two in its last twentieth, where the video is
    // encoded and written.
    let mut kills = delays(full, 8, 4);
    kills.extend([0.96, 0.99].map(|share| full.mul_f64(share)));
    for (i, delay) in kills.into_iter().enumerate() {
        let out = dir.path().join(format!("killed{i}"));
        kill_after(&run(&out), delay);
        if out.exists() {
            for (name, bytes) in folder(&out) {
                if name.starts_with('.') {
                    continue; // a temporary under its own name: a kill cannot remove it
                }
                let want = reference.iter().find(|r| r.0 == name).unwrap_or_else(|| panic!("trial {i}: stray {name}"));
                assert!(bytes == want.1, "trial {i} (killed after {delay:?}): {name} is partial");
            }
        }
        timed(&run(&out));
        let resumed: Vec<(String, Vec<u8>)> = folder(&out).into_iter().filter(|f| !f.0.starts_with('.')).collect();
        assert!(resumed == reference, "trial {i}: the resumed folder differs from an uninterrupted run");
    }
}

#[test]
fn concurrent_shares_of_one_folder_end_as_one_run() {
    let dir = tempdir();
    let track = dir.path().join("track.json");
    std::fs::write(
        &track,
        r#"{"keys": [{"time": 0, "values": {"f1": 0}}, {"time": 1, "values": {"f1": -2, "f5": 1}}]}"#,
    )
    .unwrap();
    let run = |out: &Path, frames: Option<&str>| match frames {
        Some(f) => sequence(&track, out, &["--frames", f]),
        None => sequence(&track, out, &[]),
    };
    let reference_dir = dir.path().join("reference");
    timed(&run(&reference_dir, None));
    let reference = folder(&reference_dir);
    // Four disjoint shares at once, and two processes on the same whole range at once.
    for (name, shares) in [("shares", vec!["0..6", "6..12", "12..18", "18.."]), ("twice", vec!["0..", "0.."])] {
        let out = dir.path().join(name);
        let children: Vec<std::process::Child> = shares.iter().map(|f| start(&run(&out, Some(f)))).collect();
        for child in children {
            let done = child.wait_with_output().unwrap();
            assert!(done.status.success(), "{name}: {}", String::from_utf8_lossy(&done.stderr));
        }
        let got: Vec<(String, Vec<u8>)> = folder(&out).into_iter().filter(|f| !f.0.starts_with('.')).collect();
        assert!(got == reference, "{name}: the folder differs from one run");
    }
}
