//! Stimulus benchmark: frames written per second by `facefactor sequence`, end to end (the release
//! binary: model, rig, GPU render, readback, PNG encode, atomic write), for the default face and
//! (when ../shared has it) the ICT head at 1920×1080 and 1280×720; and the process's peak memory
//! for a 300- and a 3,000-frame sequence, which must not grow with the length.
//! `cargo bench --bench sequence`; prints two tables.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// A smooth track over `seconds` that keeps the jaw and lips moving.
fn write_track(path: &Path, seconds: f64) {
    let keys: Vec<serde_json::Value> = (0..=(seconds * 4.0) as usize)
        .map(|i| {
            let t = i as f64 / 4.0;
            serde_json::json!({"time": t, "values": {"f1": 2.0 * (3.0 * t).sin(), "f4": 1.5 * (2.0 * t).cos(), "f5": (5.0 * t).sin()}})
        })
        .collect();
    std::fs::write(path, serde_json::json!({ "keys": keys }).to_string()).unwrap();
}

/// Runs the binary; returns the wall time and the peak resident memory (VmHWM, polled from /proc
/// while it runs: the high-water mark only rises, so the last reading is the peak).
fn run(args: &[String]) -> (Duration, u64) {
    let start = Instant::now();
    let mut child =
        Command::new(env!("CARGO_BIN_EXE_facefactor")).args(args).stderr(std::process::Stdio::piped()).spawn().unwrap();
    let status_path = format!("/proc/{}/status", child.id());
    let mut peak_kb = 0;
    loop {
        if let Some(kb) = std::fs::read_to_string(&status_path).ok().and_then(|s| {
            s.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        }) {
            peak_kb = kb;
        }
        if let Some(status) = child.try_wait().unwrap() {
            if !status.success() {
                let mut stderr = String::new();
                std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut stderr).unwrap();
                panic!("facefactor {args:?} failed: {stderr}");
            }
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    (start.elapsed(), peak_kb)
}

/// `frames` frames at 30 fps of `track`.
fn sequence_args(
    track: &Path,
    frames: usize,
    out: &Path,
    size: &str,
    antialiasing: &[&str],
    mesh: &Option<(PathBuf, PathBuf)>,
) -> Vec<String> {
    let mut args: Vec<String> = ["sequence", "--track"].map(String::from).to_vec();
    args.push(track.display().to_string());
    args.extend(["--duration".into(), format!("{}", (frames - 1) as f64 / 30.0)]);
    args.extend(["--size".into(), size.into(), "--force".into()]);
    args.extend(antialiasing.iter().map(|a| a.to_string()));
    args.extend(["-o".into(), out.display().to_string()]);
    if let Some((m, b)) = mesh {
        args.extend(["--mesh".into(), m.display().to_string(), "--binding".into(), b.display().to_string()]);
    }
    args
}

fn main() {
    let dir = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let ict = root.join("../shared/data/ict-facekit/generic_neutral_mesh.obj");
    let mut meshes: Vec<(&str, Option<(PathBuf, PathBuf)>)> = vec![("default face", None)];
    if ict.exists() {
        meshes.push(("ICT FaceKit", Some((ict, root.join("assets/bindings/ict-facekit.json")))));
    } else {
        eprintln!("ICT FaceKit skipped: ../shared/data/ict-facekit is absent");
    }

    // Throughput: 90 frames (3 s at 30 fps); a 2-frame run of the same setup is subtracted, so the
    // figure is the steady rate of the frame loop, and the setup (fit, rig, device) is shown apart.
    let track = dir.path().join("track.json");
    write_track(&track, 101.0);
    // The default (no flags) is 4× MSAA on a GPU and one sample with FXAA on a CPU renderer.
    let antialiasing: [(&str, &[&str]); 4] = [
        ("4× MSAA", &["--msaa", "4"]),
        ("1×", &["--msaa", "1"]),
        ("1× + FXAA", &["--msaa", "1", "--fxaa"]),
        ("default", &[]),
    ];
    println!("| mesh | size | anti-aliasing | frames/s (steady) | setup (s) |");
    println!("|---|---|---|---|---|");
    for (name, mesh) in &meshes {
        for size in ["1920x1080", "1280x720"] {
            for (label, aa) in antialiasing {
                let out = dir.path().join("frames");
                let (setup, _) = run(&sequence_args(&track, 2, &out, size, aa, mesh));
                let (all, _) = run(&sequence_args(&track, 90, &out, size, aa, mesh));
                let rate = 88.0 / (all - setup).as_secs_f64();
                println!("| {name} | {size} | {label} | {rate:.1} | {:.2} |", setup.as_secs_f64());
            }
        }
    }

    // Memory: 300 and 3,000 frames of the default face at 640×360.
    println!();
    println!("| frames (640×360, default face) | peak resident memory (MiB) | wall (s) |");
    println!("|---|---|---|");
    for frames in [300usize, 3000] {
        let out = dir.path().join(format!("m{frames}"));
        let (wall, peak_kb) = run(&sequence_args(&track, frames, &out, "640x360", &["--msaa", "4"], &None));
        let written = std::fs::read_dir(&out).unwrap().count() - 1;
        assert_eq!(written, frames);
        println!("| {frames} | {:.0} | {:.1} |", peak_kb as f64 / 1024.0, wall.as_secs_f64());
    }
}
