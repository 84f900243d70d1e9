//! `cargo bench --bench fit`: how long fitting takes, as a table over sizes.
//!
//! 1. The whole `facefactor fit` command (release binary, file reading included) on the built-in
//!    speaker, 9,000 frames × 65 markers, from C3D, TRC and CSV; and its stages in process.
//! 2. A dense-mesh capture: 20,000 frames × 1,000 markers (3,000 variables) with head motion,
//!    prepared and fitted in a child process that reports its wall time and peak memory.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use facefactor::mocap::{self, MarkerSet, ReadOptions};
use facefactor::model::{self, EigenMethod, FitConfig, Metric, Variable};
use facefactor::prep::{self, PrepConfig, Selection};
use facefactor::synth;

const SPEAKER_FLAGS: [&str; 6] = ["--reference", "A1,A2,A3,A4,A5,B5", "--exclude", "F1,F2,F3,F4", "--jaw", "E7"];

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn peak_rss_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn time_command(bin: &str, input: &Path) -> f64 {
    let runs: Vec<f64> = (0..7)
        .map(|_| {
            let start = Instant::now();
            let out = Command::new(bin)
                .arg("fit")
                .arg(input)
                .args(SPEAKER_FLAGS)
                .arg("--json")
                .output()
                .expect("runs facefactor");
            assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
            start.elapsed().as_secs_f64()
        })
        .collect();
    median(runs)
}

fn speaker_fit_config(guides: &[&str]) -> FitConfig {
    FitConfig {
        metric: Metric::Correlation,
        guides: guides.iter().map(|g| Variable::parse(g).unwrap()).collect(),
        principal: 2,
        ica: 5,
        proxy_test: vec![],
        eigen: EigenMethod::Auto,
    }
}

fn speaker_case() {
    let dir = tempfile::tempdir().unwrap();
    let rec = synth::generate(&synth::SpeakerConfig { frames: 9000, ..Default::default() });
    println!("## 9,000 frames × 65 markers (the built-in speaker at 120 Hz)\n");
    println!("| what | median of 7 |");
    println!("|---|---|");
    let bin = env!("CARGO_BIN_EXE_facefactor");
    for name in ["speaker.c3d", "speaker.trc", "speaker.csv"] {
        let path = dir.path().join(name);
        mocap::write(&path, &rec.observed).unwrap();
        println!("| `facefactor fit {name}` (whole command) | {:.3} s |", time_command(bin, &path));
    }
    let path = dir.path().join("speaker.c3d");
    let (mut read, mut prepare, mut fit) = (vec![], vec![], vec![]);
    for _ in 0..7 {
        let t = Instant::now();
        let set = mocap::read(&path, &ReadOptions::default()).unwrap().markers;
        read.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let config = PrepConfig {
            reference: synth::REFERENCE.iter().map(|s| s.to_string()).collect(),
            selection: Selection::Exclude(synth::NECK.iter().map(|s| s.to_string()).collect()),
            ..Default::default()
        };
        let resolved = config.resolve(&set).unwrap();
        let prepared = prep::prepare(set, &resolved).unwrap();
        prepare.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let _ = model::fit(&prepared, &resolved, None, &speaker_fit_config(&["E7.z", "E7.y", "E7.x"])).unwrap();
        fit.push(t.elapsed().as_secs_f64());
    }
    println!("| in process: read C3D | {:.3} s |", median(read));
    println!("| in process: prepare (align, fill, filter, select) | {:.3} s |", median(prepare));
    println!("| in process: fit (factors, PCA, JADE, scores, diagnostics) | {:.3} s |", median(fit));
}

/// A dense capture: `markers` markers on a head that moves, driven by 12 smooth sources, plus noise.
fn dense_recording(frames: usize, markers: usize) -> MarkerSet {
    let names: Vec<String> = (0..markers).map(|m| if m < 4 { format!("R{m}") } else { format!("V{m}") }).collect();
    let mut set = MarkerSet::new_missing(names, 120.0, [true; 3], frames);
    let mut state = 0x1234_5678_9abc_def0u64;
    let mut uniform = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let sources = 12;
    let mix: Vec<f64> = (0..markers * 3 * sources).map(|_| uniform()).collect();
    let rest: Vec<[f64; 3]> = (0..markers).map(|_| [80.0 * uniform(), 80.0 * uniform(), 80.0 * uniform()]).collect();
    let freqs: Vec<f64> = (0..sources).map(|k| 0.5 + 0.4 * k as f64).collect();
    for f in 0..frames {
        let t = f as f64 / 120.0;
        let s: Vec<f64> =
            freqs.iter().enumerate().map(|(k, w)| (t * w + k as f64).sin() * (sources - k) as f64 / 4.0).collect();
        let yaw = 0.03 * (0.3 * t).sin();
        let (sy, cy) = yaw.sin_cos();
        let frame = set.frame_mut(f);
        for m in 0..markers {
            let mut p = rest[m];
            if m >= 4 {
                for a in 0..3 {
                    p[a] += (0..sources).map(|k| mix[(m * 3 + a) * sources + k] * s[k]).sum::<f64>() + 0.1 * uniform();
                }
            }
            let q = [cy * p[0] - sy * p[1] + 2.0 * (0.2 * t).sin(), sy * p[0] + cy * p[1], p[2]];
            frame[m * 3..m * 3 + 3].copy_from_slice(&q);
        }
    }
    set
}

fn dense_case_child(frames: usize, markers: usize) {
    let set = dense_recording(frames, markers);
    let before = peak_rss_mib();
    let start = Instant::now();
    let config = PrepConfig { reference: (0..4).map(|m| format!("R{m}")).collect(), ..Default::default() };
    let resolved = config.resolve(&set).unwrap();
    let prepared = prep::prepare(set, &resolved).unwrap();
    let prepared_at = start.elapsed().as_secs_f64();
    let model = model::fit(&prepared, &resolved, None, &speaker_fit_config(&["V10.z", "V10.y", "V10.x"])).unwrap();
    let total = start.elapsed().as_secs_f64();
    println!("{prepared_at} {total} {before} {} {}", peak_rss_mib(), model.variables.len());
}

fn dense_case() {
    println!("\n## Dense capture: prepare + fit (3 guided + 2 principal factors, PCA of 6, JADE of 5)\n");
    println!("| frames × markers | variables | prepare | prepare + fit | peak memory (recording alone) |");
    println!("|---|---|---|---|---|");
    for (frames, markers) in [(20_000, 250), (20_000, 500), (20_000, 1000)] {
        let out = Command::new(std::env::current_exe().unwrap())
            .env("FACEFACTOR_BENCH_DENSE", format!("{frames}x{markers}"))
            .output()
            .expect("runs the bench child");
        let text = String::from_utf8_lossy(&out.stdout);
        let v: Vec<f64> = text.split_whitespace().filter_map(|w| w.parse().ok()).collect();
        if v.len() < 5 {
            println!("| {frames} × {markers} | failed: {} |", String::from_utf8_lossy(&out.stderr));
            continue;
        }
        println!(
            "| {frames} × {markers} | {} | {:.2} s | {:.2} s | {:.0} MiB ({:.0} MiB) |",
            v[4], v[0], v[1], v[3], v[2]
        );
    }
}

fn main() {
    if let Ok(size) = std::env::var("FACEFACTOR_BENCH_DENSE") {
        let (f, m) = size.split_once('x').unwrap();
        dense_case_child(f.parse().unwrap(), m.parse().unwrap());
        return;
    }
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    speaker_case();
    dense_case();
}
