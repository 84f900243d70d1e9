//! The inputs several commands share, each written once as a flattened argument struct with its
//! loaders: the face a command drives (a model on a mesh, with the mesh's own shapes as a prior
//! and the lips' contact) and how it is shown (gaze, background, samples per pixel, shadows).
//! Each command's own arguments live beside it.

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;

use facefactor::gpu::Background;
use facefactor::model::FactorModel;
use facefactor::output::Provenance;
use facefactor::rig::{FaceBasis, Rig};

use super::face;

/// The face a command drives: a factor model on a mesh.
#[derive(Args, Clone, Debug, Default)]
pub struct FaceArgs {
    /// The model file written by `fit`; without one, the built-in synthetic speaker's model.
    pub model: Option<PathBuf>,
    /// A face mesh (OBJ, OBJ.gz, glTF, GLB); without one, the built-in default face.
    #[arg(long, requires = "binding")]
    pub mesh: Option<PathBuf>,
    /// The mesh's binding (JSON): where the model's markers sit on it. Without --mesh, a binding
    /// for the default face (e.g. assets/bindings/default-face-hprc.json for the HPRC sensors).
    #[arg(long)]
    pub binding: Option<PathBuf>,
    #[command(flatten)]
    pub prior: PriorArgs,
    #[command(flatten)]
    pub contact: ContactArgs,
}

impl FaceArgs {
    /// The model from its file, or the built-in speaker's.
    pub fn load_model(&self) -> Result<FactorModel> {
        face::load_model(self.model.as_deref())
    }

    /// The mesh with its binding (and prior), or the default face.
    pub fn rig(&self) -> Result<Rig> {
        face::load_or_default_rig(self.mesh.as_deref(), self.binding.as_deref(), &self.prior)
    }

    /// The identities of the mesh and the binding, for a manifest or an export's extras.
    pub fn sources(&self, rig: &Rig) -> Result<(Provenance, Provenance)> {
        super::sequence::rig_sources(self.mesh.as_deref(), self.binding.as_deref(), rig)
    }

    /// The rig driven by `model`, holding the lips' contact unless told not to.
    pub fn driven(&self, rig: &mut Rig, model: &FactorModel) -> Result<FaceBasis> {
        face::driven(rig, model, self.contact)
    }

    pub fn model_path(&self) -> Option<&Path> {
        self.model.as_deref()
    }
}

/// A mesh's own expression shapes as a prior on how the model deforms it.
#[derive(Args, Clone, Debug, Default)]
pub struct PriorArgs {
    /// The mesh's own expression shapes (OBJ or OBJ.gz files of its topology, or folders of them,
    /// e.g. ICT's blendshapes) as a shape prior: each factor's marker motion is first a
    /// ridge-regularised mix of them, and only what the mix leaves is interpolated over the surface.
    #[arg(long, num_args = 1.., value_name = "SHAPES", requires = "mesh")]
    pub prior: Vec<PathBuf>,
    /// The prior's ridge, as a share of the mean diagonal of its normal equations.
    #[arg(long, default_value_t = 1e-3)]
    pub prior_ridge: f64,
}

/// Whether the lips may pass through each other.
#[derive(Args, Clone, Copy, Debug, Default)]
pub struct ContactArgs {
    /// Use the scores exactly, even where they press the lips through each other (pressed
    /// bilabials, a jaw closed past the lips' closure). By default such a posture is drawn (and
    /// exported) with the lips just meeting: the lip factors move as little as that takes, the jaw
    /// stays as scored. A model without a recorded lip closure is always used exactly.
    #[arg(long)]
    pub no_lip_contact: bool,
}

/// How the face is shown: where its eyes look, what is behind it, how smooth its edges are and
/// whether the key light casts shadows.
#[derive(Args, Clone, Debug)]
pub struct LookArgs {
    /// Where the eyes look: at the camera (turning up to 29° in their sockets) or straight ahead.
    #[arg(long, value_enum, default_value_t = facefactor::appearance::eyes::Gaze::Camera)]
    pub gaze: facefactor::appearance::eyes::Gaze,
    /// Background: `#rrggbb`, or `transparent`.
    #[arg(long, default_value = DEFAULT_BACKGROUND, value_parser = parse_background)]
    pub background: BackgroundArg,
    /// Samples per pixel: 4 (4× MSAA, smooth edges) or 1 [default: 4 on a GPU; on a CPU renderer
    /// such as lavapipe 1, with FXAA where the command draws frames]. Manifests record what was used.
    #[arg(long, value_parser = parse_msaa)]
    pub msaa: Option<u32>,
    /// Shadows from the key light (the lips and teeth shade the open mouth, the nose and jaw cast
    /// shadows): a photographic look, about a sixth slower on lavapipe. Off, the lighting is even,
    /// as face stimuli usually are, and the mouth shows more of its teeth.
    #[arg(long)]
    pub shadows: bool,
}

/// A background as typed (which manifests record) and as drawn.
#[derive(Clone, Debug)]
pub struct BackgroundArg {
    pub text: String,
    pub color: Background,
}

/// A dark slate that skin reads well against.
pub const DEFAULT_BACKGROUND: &str = "#2b3038";

/// `1280x720`.
pub fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let bad = || format!("`{text}` is not WIDTHxHEIGHT (e.g. 1280x720)");
    let (w, h) = text.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (u32, u32) = (w.trim().parse().map_err(|_| bad())?, h.trim().parse().map_err(|_| bad())?);
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        return Err(format!("{w}x{h}: each side must be 1 to 16384 pixels"));
    }
    Ok((w, h))
}

/// `4` or `1`.
pub fn parse_msaa(text: &str) -> Result<u32, String> {
    let samples = facefactor::gpu::SAMPLE_COUNTS;
    text.trim()
        .parse()
        .ok()
        .filter(|n| samples.contains(n))
        .ok_or_else(|| format!("`{text}`: 1 or 4 samples per pixel"))
}

/// `#rrggbb` (sRGB) or `transparent`.
pub fn parse_background(text: &str) -> Result<BackgroundArg, String> {
    let color = if text.eq_ignore_ascii_case("transparent") {
        Background::Transparent
    } else {
        let hex = text.strip_prefix('#').filter(|h| h.len() == 6 && h.chars().all(|c| c.is_ascii_hexdigit()));
        let hex = hex.ok_or_else(|| format!("`{text}` is neither #rrggbb nor transparent"))?;
        let channel = |i: usize| {
            let byte = u8::from_str_radix(&hex[i..i + 2], 16).expect("checked hex");
            facefactor::gpu::srgb_to_linear(f32::from(byte) / 255.0)
        };
        Background::Color([channel(0), channel(2), channel(4)])
    };
    Ok(BackgroundArg { text: text.to_string(), color })
}

/// The anti-aliasing as asked, or where `--msaa` is not given the adapter's default: one sample
/// and FXAA on a CPU renderer (smooth edges at about twice the speed of 4× MSAA there), 4× MSAA on
/// a GPU (where it costs next to nothing). `cpu` says which the adapter is; it is asked only then.
pub fn antialiasing(
    msaa: Option<u32>,
    fxaa: bool,
    cpu: impl FnOnce() -> Result<bool, facefactor::gpu::GpuError>,
) -> Result<(u32, bool)> {
    Ok(match msaa {
        Some(samples) => (samples, fxaa),
        None if cpu()? => (1, true),
        None => (4, fxaa),
    })
}
