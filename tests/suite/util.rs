//! Shared helpers: a temporary folder, the shared data folder, small random recordings.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use facefactor::mocap::MarkerSet;
use facefactor::synth::SpeakerConfig;
use facefactor::{builtin, model, prep};

/// How `fit` is told the synthetic speaker's layout: skull markers, neck markers left out, chin,
/// lips.
pub const SPEAKER_FIT: [&str; 8] =
    ["--reference", "A1,A2,A3,A4,A5,B5", "--exclude", "F1,F2,F3,F4", "--jaw", "E7", "--lips", "L4,L10"];

/// How `fit` is told an HPRC take's frame and jaw, as the guide's worked example fits F01 (docs/guide/sequences.md): lateral x
/// to the speaker's right, no skull markers to align on, the jaw factors guided by JAW.
pub const HPRC_FIT: [&str; 5] = ["--axes", "x=-y,y=x,z=z", "--no-align", "--jaw", "JAW"];

/// Owned copies of command-line words, for argument lists built and reused.
pub fn strings(args: &[&str]) -> Vec<String> {
    args.iter().map(|s| s.to_string()).collect()
}

/// The synthetic speaker fitted as the demo fits it (jaw factors on E7, two lip factors).
pub fn speaker_model(frames: usize, seed: u64) -> (model::FactorModel, prep::Prepared) {
    builtin::speaker_model(&SpeakerConfig { frames, seed, ..Default::default() }).unwrap()
}

/// `../shared/data/ict-facekit` beside the checkout, or `None` (the caller says it skips).
pub fn ict_dir() -> Option<PathBuf> {
    shared_data("ict-facekit")
}

/// `../shared/data/hprc-ema` beside the checkout, or `None` (the caller says it skips).
pub fn hprc_dir() -> Option<PathBuf> {
    shared_data("hprc-ema")
}

fn shared_data(name: &str) -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data").join(name);
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!("SKIPPED: ../shared/data/{name} is absent on this machine");
        None
    }
}

/// Runs the `facefactor` binary.
pub fn facefactor(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_facefactor")).args(args).output().expect("runs")
}

/// Runs it and insists that it succeeds.
pub fn ok(args: &[&str]) -> Output {
    let out = facefactor(args);
    assert!(out.status.success(), "facefactor {args:?} failed:\n{}", String::from_utf8_lossy(&out.stderr));
    out
}

pub fn tempdir() -> tempfile::TempDir {
    tempfile::tempdir().expect("a temporary folder")
}

/// A small deterministic pseudo-random generator for test data (xorshift64*).
pub struct Lcg(pub u64);

impl Lcg {
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// A recording of `markers` markers whose coordinates mix a few random smooth sources.
pub fn random_recording(frames: usize, markers: usize, seed: u64) -> MarkerSet {
    mixed_recording(frames, markers, seed, 0.05)
}

/// Four sources mixed into every coordinate, plus independent noise of `noise_mm`; without noise
/// the centred data have rank 4.
pub fn mixed_recording(frames: usize, markers: usize, seed: u64, noise_mm: f64) -> MarkerSet {
    let mut rng = Lcg(seed.max(1));
    let sources = 4;
    let mix: Vec<f64> = (0..markers * 3 * sources).map(|_| rng.normal()).collect();
    let phases: Vec<f64> = (0..sources).map(|_| rng.uniform() * std::f64::consts::TAU).collect();
    let names = (0..markers).map(|m| format!("M{m}")).collect();
    let mut set = MarkerSet::new_missing(names, 100.0, [true; 3], frames);
    for f in 0..frames {
        let t = f as f64 / 100.0;
        let s: Vec<f64> =
            (0..sources).map(|k| (t * (1.0 + k as f64 * 0.7) + phases[k]).sin() + 0.3 * rng.normal()).collect();
        for m in 0..markers {
            let p = [0, 1, 2].map(|a| {
                10.0 * m as f64
                    + (0..sources).map(|k| mix[(m * 3 + a) * sources + k] * s[k]).sum::<f64>()
                    + noise_mm * rng.normal()
            });
            set.set_point(f, m, p);
        }
    }
    set
}

/// A WAV of a 220 Hz tone, `seconds` long (16 kHz, 16-bit mono).
pub fn write_wav(path: &Path, seconds: f64) {
    write_wav_of(path, seconds, |t| (2.0 * std::f64::consts::PI * 220.0 * t).sin() * 8000.0);
}

/// A WAV of `signal(t)` (in 16-bit sample units), `seconds` long (16 kHz, 16-bit mono).
pub fn write_wav_of(path: &Path, seconds: f64, signal: impl Fn(f64) -> f64) {
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: 16000,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut w = hound::WavWriter::create(path, spec).unwrap();
    for i in 0..(seconds * 16000.0) as usize {
        w.write_sample(signal(i as f64 / 16000.0) as i16).unwrap();
    }
    w.finalize().unwrap();
}

/// Starts the binary on `args` in the background, its stderr kept for the caller.
pub fn start<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_facefactor"))
        .args(args)
        .env("XDG_RUNTIME_DIR", std::env::temp_dir())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

/// Runs Debian's Blender headless on a script of `tests/blender` with `args` after `--`, in a clean
/// environment so that its Python finds Debian's numpy and no pip one.
pub fn blender<S: AsRef<std::ffi::OsStr>>(script: &str, args: &[S]) -> Output {
    assert!(
        Path::new("/usr/bin/blender").exists(),
        "Blender is missing: install Debian's blender and python3-numpy (.ci/run does)"
    );
    Command::new("/usr/bin/blender")
        .env_clear()
        .env("HOME", std::env::var_os("HOME").unwrap_or_default())
        .env("PATH", "/usr/bin:/bin")
        .args(["-b", "--factory-startup", "--python"])
        .arg(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/blender").join(script))
        .arg("--")
        .args(args)
        .output()
        .expect("blender runs")
}

/// ICT's neutral head rigged with the committed binding, where `../shared/data` has it.
pub fn ict_rig() -> Option<facefactor::rig::Rig> {
    let ict = ict_dir()?;
    let binding = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/bindings/ict-facekit.json");
    let mesh = facefactor::rig::read_mesh(&ict.join("generic_neutral_mesh.obj")).unwrap();
    Some(facefactor::rig::Rig::new(mesh, &facefactor::rig::Binding::read(&binding).unwrap(), &binding).unwrap())
}

/// The lid targets an export with the channels writes after the factors, both eyes.
pub const LID_TARGETS: [&str; 8] =
    ["blink_l", "blink_r", "blink_l_arc", "blink_r_arc", "lids_up_l", "lids_up_r", "lids_down_l", "lids_down_r"];
