//! Viewer benchmark: frame time of `facefactor view` in a 1280×720 window under Xvfb (lavapipe
//! without a GPU) while a track plays on loop, so every frame deforms and draws the face and
//! repaints the panels and the timeline's curves; with 1 and 4 samples per pixel.
//! `cargo bench --bench viewer`; needs `xvfb-run` (the xvfb package).

use std::process::Command;

/// A smooth 4 s track that keeps the jaw and lips moving.
fn track() -> String {
    let keys: Vec<serde_json::Value> = (0..=16)
        .map(|i| {
            let t = i as f64 / 4.0;
            serde_json::json!({"time": t, "values": {"f1": 2.0 * (3.0 * t).sin(), "f4": 1.5 * (2.0 * t).cos(), "f5": (5.0 * t).sin()}})
        })
        .collect();
    serde_json::json!({ "keys": keys }).to_string()
}

fn main() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("track.json"), track()).unwrap();
    let frames = 200;
    let script = serde_json::json!({"steps": ["play", {"loop": true}, {"frames": frames}, "quit"]});
    std::fs::write(dir.path().join("play.json"), script.to_string()).unwrap();
    println!("facefactor view, 1280×720 window, default face, track playing, {frames} frames");
    for msaa in ["1", "4"] {
        let out = Command::new("xvfb-run")
            .args(["-a", "-s", "-screen 0 1920x1080x24", env!("CARGO_BIN_EXE_facefactor"), "view"])
            .args(["--window", "1280x720", "--msaa", msaa, "--track", "track.json", "--script", "play.json"])
            .arg("--frame-times")
            .current_dir(dir.path())
            .output()
            .expect("xvfb-run runs (apt-get install xvfb)");
        assert!(out.status.success(), "the viewer failed: {}", String::from_utf8_lossy(&out.stderr));
        println!("--msaa {msaa}");
        for line in String::from_utf8_lossy(&out.stdout).lines() {
            println!("  {line}");
        }
    }
}
