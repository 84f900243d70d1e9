//! `facefactor export`: the driven face as glTF, one morph target per factor, a track as its
//! animation.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use clap::{ArgAction, Args};
use serde_json::json;

use facefactor::anim::{Manipulation, Manipulations, Track};
use facefactor::appearance;
use facefactor::export::{self, Face, Options, Sampling};

use super::face;
use super::sequence::{ManipulationArgs, file_source, model_source, rig_sources};

#[derive(Args, Debug)]
pub struct ExportArgs {
    /// The model file written by `fit`; without one, the built-in synthetic speaker's model.
    pub model: Option<PathBuf>,
    /// A face mesh (OBJ, OBJ.gz, glTF, GLB); without one, the built-in default face.
    #[arg(long, requires = "binding")]
    pub mesh: Option<PathBuf>,
    /// The mesh's binding (JSON). Without --mesh, a binding for the default face.
    #[arg(long)]
    pub binding: Option<PathBuf>,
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
    /// Store a target that moves few of a part's vertices as a sparse accessor when that is smaller.
    #[arg(long, default_value_t = true, action = ArgAction::Set, value_name = "BOOL")]
    pub sparse: bool,
    /// Write only these parts, by part, material or tissue name (skin, lips, sclera, iris, hair,
    /// teeth, gums, mouth); repeatable. Default: every drawn part.
    #[arg(long, value_name = "NAME")]
    pub part: Vec<String>,
    /// Output: `face.glb`, or `face.gltf` (with `face.bin` beside it).
    #[arg(short, long)]
    pub output: PathBuf,
}

pub fn run(args: &ExportArgs, manipulation_list: &[Manipulation]) -> Result<()> {
    let ext = args.output.extension().map(|e| e.to_string_lossy().to_lowercase());
    if !matches!(ext.as_deref(), Some("glb" | "gltf")) {
        bail!("{}: the output must end in .glb or .gltf", args.output.display());
    }
    if !(args.fps.is_finite() && args.fps > 0.0) {
        bail!("--fps {}: must be a positive number", args.fps);
    }
    let model = face::load_model(args.model.as_deref())?;
    let names: Vec<String> = model.factors.iter().map(|f| f.name.clone()).collect();
    let manipulate = Manipulations::resolve(manipulation_list, &model)?;
    let track = args.track.as_deref().map(Track::read).transpose()?;
    let values_at = track.as_ref().map(|t| t.for_factors(&names)).transpose()?;

    let rig = face::load_or_default_rig(args.mesh.as_deref(), args.binding.as_deref())?;
    let basis = rig.drive(&model)?;
    let look = appearance::look(&rig.mesh, Some(&rig.binding), &[]);
    let animation =
        values_at.as_ref().map(|t| export::animation::weights(t, &manipulate, names.len(), args.fps, args.resample));
    // The pose shown when nothing plays: the rest pose as manipulated (a frozen factor's value).
    let mut pose = vec![0.0; names.len()];
    manipulate.apply(&mut pose);

    let (mesh_source, binding_source) = rig_sources(args.mesh.as_deref(), args.binding.as_deref(), &rig)?;
    let extras = json!({
        "facefactor_version": env!("CARGO_PKG_VERSION"),
        "model": model_source(args.model.as_deref(), &model)?,
        "mesh": mesh_source,
        "binding": binding_source,
        "track": args.track.as_deref().map(file_source).transpose()?,
        "manipulations": manipulation_list,
        "weights": "each morph target is one factor; its weight is the factor's value in σ (standard deviations of the speaker's own motion)",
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
        pose: pose.iter().map(|&v| v as f32).collect(),
    };
    let face = Face { mesh: &rig.mesh, look: &look, basis: &basis, units: rig.binding.units, factor_names: &names };
    let document = export::build(&face, animation.as_ref(), extras, &options)?;
    export::write(&document, &args.output)?;

    let primitives = document.root.meshes.first().map_or(0, |m| m.primitives.len());
    let vertices: u64 = document
        .root
        .meshes
        .iter()
        .flat_map(|m| &m.primitives)
        .filter_map(|p| p.attributes.iter().next().map(|(_, &a)| document.root.accessors[a.value()].count.0))
        .sum();
    eprintln!(
        "{}: {} parts, {vertices} vertices, {} morph targets ({}), {}",
        args.output.display(),
        primitives,
        names.len(),
        names.join(", "),
        size_text(&args.output)
    );
    if let Some(a) = &animation {
        let kind = match a.sampling {
            Sampling::Step => "step",
            Sampling::Linear => "linear",
            Sampling::CubicSpline => "cubic spline",
        };
        let how = if a.resampled { format!("sampled at {} fps", args.fps) } else { "the track's own keys".into() };
        eprintln!("animation: {} keys, {kind} ({how}), {:.3} s", a.times.len(), a.times.last().copied().unwrap_or(0.0));
    }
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
