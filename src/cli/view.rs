//! `facefactor view`: the animator's window, when built with the `viewer` feature.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use super::paths::OutFile;

use super::inputs::parse_size;

#[derive(Args, Debug)]
pub struct ViewArgs {
    #[command(flatten)]
    pub face: super::inputs::FaceArgs,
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
    /// How much of the person the presets frame: `face` (the head filling the face's pane) or
    /// `portrait` (head and shoulders, as `render` and `sequence` frame them by default).
    #[arg(long, value_enum, default_value_t = facefactor::gpu::Shot::Face)]
    pub shot: facefactor::gpu::Shot,
    #[command(flatten)]
    pub look: super::inputs::LookArgs,
    /// Run the steps of a script (JSON: set sliders, move the time, add keys, save the track,
    /// take screenshots, quit) instead of waiting for the user; see docs/guide/viewer.md.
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

    #[cfg(all(unix, not(target_os = "macos")))]
    if ["WAYLAND_DISPLAY", "WAYLAND_SOCKET", "DISPLAY"].iter().all(|v| std::env::var_os(v).is_none()) {
        anyhow::bail!(
            "view needs a display, and neither DISPLAY nor WAYLAND_DISPLAY is set: on a headless machine run it under xvfb-run, or use render and sequence"
        );
    }
    if !(args.fps.is_finite() && args.fps > 0.0) {
        anyhow::bail!("--fps {}: must be a positive number", facefactor::numbers::readable(args.fps));
    }
    let model = args.face.load_model()?;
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
    let mut rig = args.face.rig()?;
    let basis = args.face.driven(&mut rig, &model)?;
    let options = viewer::Options {
        window: args.window,
        msaa: args.look.msaa,
        background: args.look.background.color,
        view: args.view,
        shot: args.shot,
        gaze: args.look.gaze,
        shadows: args.look.shadows,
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
