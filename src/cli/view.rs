//! `facefactor view`: the animator's window, when built with the `viewer` feature.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use super::paths::OutFile;

use super::{DEFAULT_BACKGROUND, parse_background, parse_msaa, parse_size};

#[derive(Args, Debug)]
pub struct ViewArgs {
    /// The model file written by `fit`; without one, the built-in synthetic speaker's model.
    pub model: Option<PathBuf>,
    /// A face mesh (OBJ, OBJ.gz, glTF, GLB); without one, the built-in default face.
    #[arg(long, requires = "binding")]
    pub mesh: Option<PathBuf>,
    /// The mesh's binding (JSON). Without --mesh, a binding for the default face.
    #[arg(long)]
    pub binding: Option<PathBuf>,
    #[command(flatten)]
    pub prior: super::PriorArgs,
    #[command(flatten)]
    pub contact: super::ContactArgs,
    /// A track to open: keyframe JSON (as saved here) or a scores CSV (one key per row).
    #[arg(long, value_name = "TRACK")]
    pub track: Option<PathBuf>,
    /// The timeline's frame rate: the frame numbers shown are those `sequence --fps` renders.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Window size, WIDTHxHEIGHT (physical pixels).
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    pub window: (u32, u32),
    /// The camera the window opens with: a preset (front, profile, three-quarter, back) or yaw=DEG,pitch=DEG.
    #[arg(long, default_value = "three-quarter")]
    pub view: facefactor::gpu::View,
    /// Where the eyes look: at the camera (turning up to 29° in their sockets) or straight ahead.
    #[arg(long, value_enum, default_value_t = facefactor::appearance::eyes::Gaze::Camera)]
    pub gaze: facefactor::appearance::eyes::Gaze,
    /// Samples per pixel for the face: 4 (4× MSAA) or 1. Default: 4 on a GPU, 1 on a CPU renderer.
    #[arg(long, value_parser = parse_msaa)]
    pub msaa: Option<u32>,
    /// Shadows from the key light (the lips and teeth shade the open mouth, the nose and jaw cast
    /// shadows); off, the lighting is even.
    #[arg(long)]
    pub shadows: bool,
    /// Background: `#rrggbb`, or `transparent`.
    #[arg(long, default_value = DEFAULT_BACKGROUND, value_parser = parse_background)]
    pub background: facefactor::gpu::Background,
    /// Run the steps of a script (JSON: set sliders, move the time, add keys, save the track,
    /// take screenshots, quit) instead of waiting for the user; see the README.
    #[arg(long, value_name = "SCRIPT")]
    pub script: Option<PathBuf>,
    /// Write the window (face and panels) to this PNG and quit: after the script if there is
    /// one, else after the first frames.
    #[arg(long, value_name = "PNG")]
    pub screenshot: Option<OutFile>,
    /// Print frame-time statistics (interval between frames, work per frame) on exit.
    #[arg(long)]
    pub frame_times: bool,
}

#[cfg(feature = "viewer")]
pub fn run(args: &ViewArgs) -> Result<()> {
    use facefactor::viewer::{self, Script, Shot, Step};

    use super::face::{load_model, load_or_default_rig};

    #[cfg(all(unix, not(target_os = "macos")))]
    if ["WAYLAND_DISPLAY", "WAYLAND_SOCKET", "DISPLAY"].iter().all(|v| std::env::var_os(v).is_none()) {
        anyhow::bail!(
            "view needs a display, and neither DISPLAY nor WAYLAND_DISPLAY is set: on a headless machine run it under xvfb-run, or use render and sequence"
        );
    }
    if !(args.fps.is_finite() && args.fps > 0.0) {
        anyhow::bail!("--fps {}: must be a positive number", facefactor::numbers::readable(args.fps));
    }
    let model = load_model(args.model.as_deref())?;
    let script = match (&args.script, &args.screenshot) {
        (Some(path), shot) => {
            let mut script = Script::read(path)?;
            if let Some(shot) = shot {
                script.steps.extend([Step::Screenshot(Shot::Window(shot.to_path_buf())), Step::Quit]);
            }
            Some((path.display().to_string(), script))
        }
        (None, Some(shot)) => Some(("--screenshot".to_string(), Script::screenshot_only(shot.to_path_buf()))),
        (None, None) => None,
    };
    let mut rig = load_or_default_rig(args.mesh.as_deref(), args.binding.as_deref(), &args.prior)?;
    let basis = super::face::driven(&mut rig, &model, args.contact)?;
    let options = viewer::Options {
        window: args.window,
        msaa: args.msaa,
        background: args.background,
        view: args.view,
        gaze: args.gaze,
        shadows: args.shadows,
        fps: args.fps,
        track: args.track.clone(),
        script,
        frame_times: args.frame_times,
    };
    viewer::run(&model, rig, basis, options)?;
    Ok(())
}

#[cfg(not(feature = "viewer"))]
pub fn run(_args: &ViewArgs) -> Result<()> {
    anyhow::bail!(
        "this facefactor was built without its window (--no-default-features); build it with the default features: cargo run --release -- view"
    )
}
