//! `facefactor export`: the driven face as glTF, one morph target per factor, a track as its
//! animation.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{ArgAction, Args, ValueEnum};
use serde_json::json;

use super::paths::{OutDir, OutFile};
use facefactor::anim::{FactorTrack, Manipulation, Manipulations, Track};
use facefactor::appearance;
use facefactor::export::{self, Face, Options, Sampling, Weights};
use facefactor::fsutil::write_atomically;
use facefactor::output;
use facefactor::scene::{carriage_of, occlusion_poses};

use super::inputs::{BehaviourArgs, FaceArgs, GazeMotion, HeadMotion};
use super::inputs::{audio_duration, file_source, model_source};
use super::sequence::ManipulationArgs;

#[derive(Args, Debug)]
pub struct ExportArgs {
    #[command(flatten)]
    pub face: FaceArgs,
    /// A track to carry as the glTF's animation: keyframes (`.json`; their times and step/linear/
    /// smooth kept exactly) or a scores CSV (keyed at its own rows' times).
    #[arg(long, visible_alias = "scores")]
    pub track: Option<PathBuf>,
    /// Frames per second of a sampled animation (with --resample, or for a track that mixes step
    /// keys with others, which one glTF sampler cannot hold exactly).
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Sample the track at --fps as linear keys instead of keeping its keys (for engines that play
    /// cubic splines poorly).
    #[arg(long)]
    pub resample: bool,
    #[command(flatten)]
    pub manipulations: ManipulationArgs,
    /// Morph the normals too: per factor (n(+1σ) − n(−1σ)) / 2, so lighting follows the motion.
    #[arg(long, default_value_t = true, action = ArgAction::Set, value_name = "BOOL")]
    pub morph_normals: bool,
    /// How the factors' weights are written: `sigma`, one morph target per factor weighted by
    /// its value in σ (negative too; three.js, Babylon.js, the web page); `unit`, two targets per
    /// factor (`f1+3sd`, `f1-3sd`: its + and − direction at --unit-range σ), each weighted 0 … 1,
    /// for tools that clamp weights to [0, 1] (Blender's importer as shipped, ARKit-style rigs,
    /// Unity and Unreal by default). Both are the same face.
    #[arg(long, value_enum, default_value_t = WeightsArg::Sigma)]
    pub weights: WeightsArg,
    /// With --weights unit: how many σ a weight of 1 is. Default: 3, or the track's largest
    /// |value| rounded up where it goes further.
    #[arg(long, value_name = "SIGMA", requires = "weights")]
    pub unit_range: Option<f64>,
    /// Blinks to add to the track: `off` (its own only), `natural` (about 26 a minute, drawn from
    /// --seed, as `sequence` draws them over the track's length), or a CSV of blinks (a `start`
    /// column in s; `closing`, `shut`, `opening` optional). A track that keys its blinks keeps
    /// them. Added blinks are sampled at --fps with the factors.
    #[arg(long, value_name = "off|natural|FILE.csv", default_value = "off", requires = "track")]
    pub blinks: String,
    /// Keep natural blinks out of START..END (s); repeatable.
    #[arg(long, value_name = "START..END", value_parser = super::inputs::parse_window, requires = "track")]
    pub blink_free: Vec<(f64, f64)>,
    /// The seed natural blinks are drawn from: the same seed, the same blinks as `sequence`'s.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Carry the lids (morph targets `blink_l`, `blink_r`, their `_arc`s, and `lids_up_*`,
    /// `lids_down_*` as they follow the eyes' pitch) and the head and the eyes (joints `head`,
    /// `eye_l`, `eye_r` skinning the mesh) besides the factors, and the track's blink, gaze and
    /// head channels as their animation. `false`: the factors alone, no skin.
    #[arg(long, default_value_t = true, action = ArgAction::Set, value_name = "BOOL")]
    pub channels: bool,
    /// Store a target that moves few of a part's vertices as a sparse accessor when that is smaller.
    #[arg(long, default_value_t = true, action = ArgAction::Set, value_name = "BOOL")]
    pub sparse: bool,
    /// Bake ambient occlusion into the vertex colours (as facefactor renders it: the mouth's inside,
    /// the nostrils and the eye sockets dark), for engines without an occlusion pass of their own.
    #[arg(long, default_value_t = true, action = ArgAction::Set, value_name = "BOOL")]
    pub occlusion: bool,
    /// Write only these parts, by part, material or tissue name (skin, lips, sclera, iris, hair,
    /// teeth, gums, mouth); repeatable. Default: every drawn part.
    #[arg(long, value_name = "NAME")]
    pub part: Vec<String>,
    /// Output: `face.glb`, or `face.gltf` (with `face.bin` beside it).
    #[arg(short, long, required_unless_present = "html")]
    pub output: Option<OutFile>,
    /// Also write a web page that plays the face with its audio: DIR/index.html, DIR/face.glb and
    /// DIR/audio.wav (serve the folder over HTTP; browsers do not load modules from file://).
    #[arg(long, value_name = "DIR")]
    pub html: Option<OutDir>,
    /// The recording's audio (WAV), for the web page (glTF has no audio).
    #[arg(long, requires = "html")]
    pub audio: Option<PathBuf>,
    /// Where the page loads three.js from: a URL or a path ending in `/`, holding
    /// `build/three.module.js` and `examples/jsm/` (npm's `three` package), e.g. `./three/` for an
    /// offline lab.
    #[arg(long, value_name = "URL", default_value = export::web::THREE_CDN, requires = "html")]
    pub three: String,
    /// Replace files in the --html folder that facefactor did not write there (or that changed
    /// since it did).
    #[arg(long, requires = "html")]
    pub force: bool,
}

/// `--weights`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum WeightsArg {
    Sigma,
    Unit,
}

pub fn run(args: &ExportArgs, manipulation_list: &[Manipulation]) -> Result<()> {
    if let Some(output) = &args.output {
        let ext = output.extension().map(|e| e.to_string_lossy().to_lowercase());
        if !matches!(ext.as_deref(), Some("glb" | "gltf")) {
            bail!("{}: the output must end in .glb or .gltf", output.display());
        }
    }
    if !args.channels && args.blinks != "off" {
        bail!("--blinks {} with --channels false: the blinks are channels; leave one of them out", args.blinks);
    }
    let audio_duration = args.audio.as_deref().map(audio_duration).transpose()?;
    if !(args.fps.is_finite() && args.fps > 0.0) {
        bail!("--fps {}: must be a positive number", facefactor::numbers::readable(args.fps));
    }
    if args.html.is_some() && !three_location_ok(&args.three) {
        bail!(
            "--three `{}`: not a URL or path ending in `/` (e.g. ./three/ or {}; no template placeholders)",
            args.three,
            export::web::THREE_CDN
        );
    }
    let mut page_folder = match &args.html {
        Some(dir) => {
            let mut names = vec!["face.glb", "index.html"];
            if args.audio.is_some() {
                names.push("audio.wav");
            }
            Some(output::OwnedFolder::open(dir, &names, args.force)?)
        }
        None => None,
    };
    let model = args.face.load_model()?;
    let names: Vec<String> = model.factors.iter().map(|f| f.name.clone()).collect();
    let manipulate = Manipulations::resolve(manipulation_list, &model)?;
    let track = args.track.as_deref().map(Track::read).transpose()?;
    let mut values_at = track.as_ref().map(|t| t.for_factors(&names)).transpose()?;
    let blinks = match (&mut values_at, &track) {
        (Some(values), Some(track)) if args.channels => {
            let behaviour = BehaviourArgs {
                blinks: args.blinks.clone(),
                blink_free: args.blink_free.clone(),
                gaze_motion: GazeMotion::Off,
                seed: args.seed,
                head_motion: HeadMotion::Recorded,
                still_eyes: false,
            };
            super::sequence::behave(&behaviour, values, track.end_s(), None)?.0
        }
        _ => Vec::new(),
    };
    if let Some(channels) = values_at.as_ref().map(FactorTrack::channel_curves).filter(|c| !c.is_empty()) {
        let left: Vec<&str> = channels
            .iter()
            .map(|c| c.factor.as_str())
            .filter(|name| !args.channels || *name == "labiodental")
            .collect();
        if !left.is_empty() {
            let why = if args.channels { "glTF cannot carry it as drawn" } else { "--channels false" };
            eprintln!("note: the track's {} not exported ({why})", left.join(", "));
        }
    }
    if let Some(track) = &track {
        // The animation is checked on the frame grid (and sampled there when it must be).
        super::sequence::frame_count((track.end_s() * args.fps).floor() + 2.0, "the animation")?;
    }

    let mut rig = args.face.rig()?;
    let (mesh_source, binding_source) = args.face.sources()?;
    let basis = args.face.driven(&mut rig, &model)?;
    let poses = if args.occlusion { occlusion_poses(&rig, &basis) } else { Vec::new() };
    let look = appearance::look(&rig.mesh, Some(&rig.binding), &poses);
    let contact = basis.lip_contact.as_ref();
    let carriage = args.channels.then(|| carriage_of(&rig, &look));
    let units = rig.binding.units;
    // The pose shown when nothing plays: the rest pose as manipulated (a frozen factor's value),
    // the lips held at their contact.
    let mut pose = vec![0.0; names.len()];
    manipulate.apply(&mut pose);
    let weights = match args.weights {
        WeightsArg::Sigma => Weights::Sigma,
        WeightsArg::Unit => Weights::Unit {
            range: unit_range(args.unit_range, values_at.as_ref(), &manipulate, &pose, names.len(), args.fps)?,
        },
    };
    let animation = values_at.as_ref().map(|t| {
        let blinks = carriage.as_ref().map_or(0, export::lidded_eyes);
        // One sampler holds every weight: keyed blinks, and pairs of a smooth curve, are sampled.
        let sampled = args.resample || (blinks > 0 && export::animation::keys_lids(t));
        let mut w = export::animation::weights(t, &manipulate, names.len(), args.fps, sampled, contact);
        if w.sampling == Sampling::CubicSpline && weights != Weights::Sigma {
            w = export::animation::weights(t, &manipulate, names.len(), args.fps, true, contact);
        }
        let w = w.written(weights, names.len());
        let present = weights.target_names(&names).len();
        let w = match carriage.as_ref() {
            Some(c) => w.with_more(present, 4 * blinks, |time| export::lid_weights(c, &t.channels_at(time), units)),
            None => w,
        };
        export::Animation {
            weights: Some(w),
            joints: carriage.as_ref().and_then(|c| export::animation::joints(t, c, units, args.fps)),
        }
    });

    let extras = json!({
        "facefactor_version": env!("CARGO_PKG_VERSION"),
        "model": model_source(args.face.model_path(), &model)?,
        "mesh": mesh_source,
        "binding": binding_source,
        "track": args.track.as_deref().map(file_source).transpose()?,
        "manipulations": manipulation_list,
        "blinks": blinks,
        "weights": match weights {
            Weights::Sigma => "each of the first morph targets is one factor; its weight is the factor's value in σ (standard deviations of the speaker's own motion)".to_string(),
            Weights::Unit { range } => format!("each factor is two morph targets, its + and − direction at {} σ (standard deviations of the speaker's own motion); each weight is 0 … 1", facefactor::numbers::readable(f64::from(range))),
        },
        "channels": if args.channels { "blink_l and blink_r are morph targets (0 open … 1 shut), blink_l_arc and blink_r_arc their lids' bulge at half closure (weight 4w(1 − w) for a blink of w), lids_up_l … lids_down_r the lids following the eyes' pitch (weight the pitch as a share of the eyes' largest turn); the head and the eyes are joints (head, eye_l, eye_r), the head turning about the neck" } else { "none" },
        "factors": model.report.factors.iter().map(|f| json!({
            "name": f.name,
            "label": f.label,
            "kind": f.kind,
            "explained_pct": f.explained_pct,
        })).collect::<Vec<_>>(),
    });
    let options = Options {
        morph_normals: args.morph_normals,
        sparse: args.sparse,
        parts: args.part.clone(),
        pose: basis.held(&pose.iter().map(|&v| v as f32).collect::<Vec<_>>()),
        weights,
        cameras: cameras(&rig),
    };
    let face =
        Face { mesh: &rig.mesh, look: &look, basis: &basis, units, factor_names: &names, carriage: carriage.as_ref() };
    let document = export::build(&face, animation.as_ref(), extras, &options)?;
    let mut written: Vec<PathBuf> = args.output.iter().map(|o| o.to_path_buf()).collect();
    if let Some(folder) = &mut page_folder {
        written.push(folder.path("face.glb"));
    }
    for path in &written {
        export::write(&document, path)?;
    }
    if let Some(folder) = &mut page_folder {
        folder.wrote("face.glb")?;
        let track_end =
            animation.as_ref().and_then(|a| a.weights.as_ref()).map(|a| a.times.last().copied().unwrap_or(0.0) as f64);
        web_page(args, folder, track_end, audio_duration)?;
    }

    let primitives = document.root.meshes.first().map_or(0, |m| m.primitives.len());
    let targets = weights.target_names(&names);
    let blinks = carriage.as_ref().map_or(0, export::lidded_eyes);
    let vertices: u64 = document
        .root
        .meshes
        .iter()
        .flat_map(|m| &m.primitives)
        .filter_map(|p| p.attributes.iter().next().map(|(_, &a)| document.root.accessors[a.value()].count.0))
        .sum();
    for path in &written {
        let more = match carriage.as_ref() {
            Some(c) => format!(
                "{}; joints head, {}",
                export::lid_targets(blinks).iter().map(|n| format!(", {n}")).collect::<String>(),
                export::EYE_JOINTS[..c.eyes.len().min(2)].join(", ")
            ),
            None => String::new(),
        };
        eprintln!(
            "{}: {} parts, {vertices} vertices, {} morph targets ({}{more}), {}",
            path.display(),
            primitives,
            targets.len() + 4 * blinks,
            targets.join(", "),
            size_text(path)
        );
    }
    if let Some(a) = animation.as_ref().and_then(|a| a.weights.as_ref()) {
        let kind = match a.sampling {
            Sampling::Step => "step",
            Sampling::Linear => "linear",
            Sampling::CubicSpline => "cubic spline",
        };
        let how = match (a.resampled, a.lips_held) {
            (_, true) => format!("sampled at {} fps, the lips held where the track presses them together", args.fps),
            (true, false) => format!("sampled at {} fps", args.fps),
            (false, false) => "the track's own keys".into(),
        };
        eprintln!("animation: {} keys, {kind} ({how}), {:.3} s", a.times.len(), a.times.last().copied().unwrap_or(0.0));
    }
    Ok(())
}

/// facefactor's front views of the head as cameras: `camera_portrait` (head and shoulders at 16:9, as
/// `render` frames it by default) first, then `camera_face` (the close-up, square).
fn cameras(rig: &facefactor::rig::Rig) -> Vec<(String, facefactor::gpu::Camera)> {
    use facefactor::gpu::{Camera, Shot, View};
    let (centre, radius) = facefactor::scene::face_sphere(rig);
    let floor = facefactor::scene::floor(&rig.mesh);
    [("camera_portrait", Shot::Portrait, 16.0 / 9.0), ("camera_face", Shot::Face, 1.0)]
        .into_iter()
        .map(|(name, shot, aspect)| {
            (name.to_string(), Camera::framing(View::Front, shot, centre, radius, floor, aspect))
        })
        .collect()
}

/// How many σ a unit weight is: `asked`, which must hold the track and the pose; else 3σ, or the
/// largest |value| of the track (at its keys and frames) and the pose rounded up.
fn unit_range(
    asked: Option<f64>,
    track: Option<&FactorTrack>,
    manipulate: &Manipulations,
    pose: &[f64],
    factors: usize,
    fps: f64,
) -> Result<f32> {
    let sampled = track.map(|t| export::animation::weights(t, manipulate, factors, fps, true, None));
    let largest = sampled
        .iter()
        .flat_map(|a| a.outputs.iter().map(|v| f64::from(v.abs())))
        .chain(pose.iter().map(|v| v.abs()))
        .fold(0.0, f64::max);
    match asked {
        Some(range) if !(range.is_finite() && range > 0.0) => {
            bail!("--unit-range {}: must be a positive number of σ", facefactor::numbers::readable(range))
        }
        Some(range) if largest > range + 1e-6 => bail!(
            "--unit-range {}: the track reaches {:.2} σ, which a weight of at most 1 cannot hold",
            facefactor::numbers::readable(range),
            largest
        ),
        Some(range) => Ok(range as f32),
        None => Ok(largest.ceil().max(3.0) as f32),
    }
}

/// A location the page can load three.js from: a path or URL ending in `/`, nothing that a
/// template left unfilled, nothing that would break out of the page's quotes.
fn three_location_ok(three: &str) -> bool {
    three.ends_with('/') && !three.contains(['"', '\'', '<', '>', '\n', '{', '}', '$', '`', '\\', ' '])
}

/// The page and its audio beside the GLB.
fn web_page(
    args: &ExportArgs,
    folder: &mut output::OwnedFolder,
    track_end: Option<f64>,
    audio: Option<f64>,
) -> Result<()> {
    if let (Some(end), Some(duration)) = (track_end, audio)
        && (end - duration).abs() > 1.0 / args.fps
    {
        eprintln!("warning: the track lasts {end:.3} s, the audio {duration:.3} s: the page plays the longer");
    }
    if let Some(wav) = &args.audio {
        let bytes = std::fs::read(wav).with_context(|| format!("reading {}", wav.display()))?;
        let target = folder.path("audio.wav");
        write_atomically(&target, |w| w.write_all(&bytes)).with_context(|| format!("writing {}", target.display()))?;
        folder.wrote("audio.wav")?;
    }
    let title = args
        .track
        .as_deref()
        .and_then(Path::file_stem)
        .map_or_else(|| "the face".to_string(), |s| s.to_string_lossy().into_owned());
    let page = export::web::page(&args.three, args.audio.is_some(), &title);
    let index = folder.path("index.html");
    write_atomically(&index, |w| w.write_all(page.as_bytes()))
        .with_context(|| format!("writing {}", index.display()))?;
    folder.wrote("index.html")?;
    eprintln!(
        "{}: plays face.glb{} with three.js from {} (serve the folder, e.g. `python3 -m http.server -d {}`)",
        index.display(),
        if args.audio.is_some() { " and audio.wav" } else { "" },
        args.three,
        folder.path("").display()
    );
    Ok(())
}

fn size_text(path: &Path) -> String {
    let bytes = |p: &Path| std::fs::metadata(p).map_or(0, |m| m.len());
    let mut total = bytes(path);
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("gltf")) {
        total += bytes(&export::bin_path(path));
    }
    format!("{:.2} MB", total as f64 / 1e6)
}
