//! The inputs several commands share, each written once as a flattened argument struct with its
//! loaders: the face a command drives (a model on a mesh, with the mesh's own shapes as a prior
//! and the lips' contact) and how it is shown (gaze, background, samples per pixel, shadows).
//! Each command's own arguments live beside it; the files they name are read here (recordings,
//! models, meshes and bindings, shapes, audio), with the provenance a manifest records of each.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;

use facefactor::gpu::Background;
use facefactor::mocap::{self, MarkerSet, ReadOptions};
use facefactor::model::FactorModel;
use facefactor::output::{self, Provenance, sha256_hex};
use facefactor::rig::{self, Binding, FaceBasis, Rig};
use facefactor::{builtin, synth};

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
        load_model(self.model.as_deref())
    }

    /// The mesh with its binding (and prior), or the default face.
    pub fn rig(&self) -> Result<Rig> {
        load_or_default_rig(self.mesh.as_deref(), self.binding.as_deref(), &self.prior)
    }

    /// The identities of the mesh and the binding, for a manifest or an export's extras.
    pub fn sources(&self) -> Result<(Provenance, Provenance)> {
        rig_sources(self.mesh.as_deref(), self.binding.as_deref())
    }

    /// The rig driven by `model`, holding the lips' contact unless told not to.
    pub fn driven(&self, rig: &mut Rig, model: &FactorModel) -> Result<FaceBasis> {
        driven(rig, model, self.contact)
    }

    /// Refuses a model whose markers the binding does not place, before the mesh is read (the
    /// rig would refuse it only when a frame is rendered).
    pub fn check_binds(&self, model: &FactorModel) -> Result<()> {
        let binding = match &self.binding {
            Some(path) => Binding::read(path)?,
            None => synth::default_face_with_binding().1,
        };
        let missing: Vec<&str> = model
            .markers
            .iter()
            .filter(|m| !binding.markers.iter().any(|b| &b.name == *m))
            .map(String::as_str)
            .collect();
        if !missing.is_empty() {
            let which =
                self.binding.as_ref().map_or("the default face's binding".to_string(), |p| p.display().to_string());
            bail!(
                "{which} does not place the model's markers {} (give the binding made for this model's markers with --binding, e.g. assets/bindings/default-face-hprc.json for the HPRC sensors)",
                missing.join(", ")
            );
        }
        Ok(())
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

/// What the face does besides what the track keys: blinks and head motion, seeded.
#[derive(Args, Clone, Debug)]
pub struct BehaviourArgs {
    /// Blinks: `natural` (about 26 a minute, log-normal intervals, drawn from --seed), `off`, or a
    /// CSV of blinks (a `start` column in s; `closing`, `shut`, `opening` in s optional). A track
    /// that keys `blink`, `blink_l` or `blink_r` blinks as it says instead. The manifest lists
    /// every blink.
    #[arg(long, value_name = "natural|off|FILE.csv", default_value = "natural", help_heading = "Behaviour")]
    pub blinks: String,
    /// Keep natural blinks out of START..END (s), e.g. a critical word's interval; repeatable.
    #[arg(long, value_name = "START..END", value_parser = parse_window, help_heading = "Behaviour")]
    pub blink_free: Vec<(f64, f64)>,
    /// Natural gaze on top of --gaze: `natural` (small shifts about the aim at the main
    /// sequence's speed, now and then a look away and back, a slow drift; drawn from --seed) or
    /// `off`. Gaze keyed in the track (`gaze_yaw`, `gaze_pitch`) is played instead. The manifest
    /// lists every shift.
    #[arg(long, value_enum, default_value_t = GazeMotion::Natural, help_heading = "Behaviour")]
    pub gaze_motion: GazeMotion,
    /// The seed natural behaviour is drawn from: the same seed, the same blinks and gaze.
    #[arg(long, default_value_t = 1, help_heading = "Behaviour")]
    pub seed: u64,
    /// The head's motion: `off` (still); `recorded`: the head channels of the track (as
    /// `facefactor scores` writes a recording's head motion, or as keyed); `natural`: a slow
    /// sway of a degree or two with a nod on each loud syllable of --audio, drawn from --seed
    /// (the track's head channels instead where it has them).
    #[arg(long, value_enum, default_value_t = HeadMotion::Off, help_heading = "Behaviour")]
    pub head_motion: HeadMotion,
    /// No blinks, no natural gaze and no head motion: the face as it was before it blinked (same
    /// as `--blinks off --gaze-motion off --head-motion off`).
    #[arg(long, conflicts_with_all = ["blinks", "blink_free", "gaze_motion", "head_motion"], help_heading = "Behaviour")]
    pub still_eyes: bool,
}

pub use facefactor::output::{GazeMotion, HeadMotion};

/// `START..END` in seconds.
pub fn parse_window(text: &str) -> Result<(f64, f64), String> {
    let bad = || format!("`{text}` is not START..END in seconds (e.g. 1.2..1.8)");
    let (a, b) = text.split_once("..").ok_or_else(bad)?;
    let (a, b): (f64, f64) = (a.trim().parse().map_err(|_| bad())?, b.trim().parse().map_err(|_| bad())?);
    if !(a.is_finite() && b.is_finite() && 0.0 <= a && a < b) {
        return Err(format!("`{text}`: START must be ≥ 0 and before END"));
    }
    Ok((a, b))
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

/// Reads a mesh and a binding and computes the rig's weights.
pub(super) fn load_rig(mesh: &Path, binding: &Path) -> Result<Rig> {
    let mesh = rig::read_mesh(mesh)?;
    for note in &mesh.notes {
        eprintln!("note: {note}");
    }
    let bound = Binding::read(binding)?;
    let start = Instant::now();
    let rig = Rig::new(mesh, &bound, binding)?;
    eprintln!(
        "rig: {} vertices, {} markers, weights in {:.2} s",
        rig.mesh.vertex_count(),
        rig.binding.names.len(),
        start.elapsed().as_secs_f64()
    );
    Ok(rig)
}

pub fn shape_name(path: &Path) -> String {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    name.trim_end_matches(".gz").trim_end_matches(".obj").to_string()
}

/// A shape of the rig's mesh, as positions of its vertices (seam copies included).
pub(super) fn read_shape(rig: &Rig, path: &Path) -> Result<Vec<[f32; 3]>> {
    let name = path.file_name().map(|n| n.to_string_lossy().to_lowercase()).unwrap_or_default();
    if !(name.ends_with(".obj") || name.ends_with(".obj.gz")) {
        anyhow::bail!("{}: shapes are OBJ or OBJ.gz files of the mesh's topology (or folders of them)", path.display());
    }
    let positions = rig::read_obj_positions(path)?;
    if positions.len() != rig.mesh.file_vertex_count() {
        anyhow::bail!(
            "{}: {} vertices, the mesh has {} (a shape must have the mesh's topology)",
            path.display(),
            positions.len(),
            rig.mesh.file_vertex_count()
        );
    }
    Ok(rig.mesh.extend_to_copies(positions))
}

/// The named shapes of the files and folders given, each by its file's name.
pub(super) fn read_shapes(rig: &Rig, paths: &[PathBuf]) -> Result<Vec<(String, Vec<[f32; 3]>)>> {
    shape_files(paths)?.iter().map(|path| Ok((shape_name(path), read_shape(rig, path)?))).collect()
}

pub(super) fn checked_ridge(ridge: f64) -> Result<f64> {
    if !(ridge.is_finite() && ridge >= 0.0) {
        anyhow::bail!("--prior-ridge must be a number ≥ 0, not {ridge}");
    }
    Ok(ridge)
}

/// The shape files named, a folder standing for its `.obj` and `.obj.gz` files (sorted by name).
pub fn shape_files(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for path in paths {
        if path.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(path)
                .with_context(|| format!("reading the folder {}", path.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    let name = p.file_name().map(|n| n.to_string_lossy().to_lowercase()).unwrap_or_default();
                    name.ends_with(".obj") || name.ends_with(".obj.gz")
                })
                .collect();
            if found.is_empty() {
                anyhow::bail!("{}: no shapes (.obj or .obj.gz) in the folder", path.display());
            }
            found.sort();
            out.extend(found);
        } else {
            out.push(path.clone());
        }
    }
    Ok(out)
}

/// The model from its file, or the built-in speaker's.
pub fn load_model(path: Option<&Path>) -> Result<FactorModel> {
    match path {
        Some(p) => Ok(FactorModel::load(p)?),
        None => builtin_model(),
    }
}

/// The built-in speaker's model, fitted once per process (a stimulus set asks for it per cell).
pub fn builtin_model() -> Result<FactorModel> {
    static FITTED: std::sync::OnceLock<FactorModel> = std::sync::OnceLock::new();
    once_per_process(&FITTED, || Ok(builtin::speaker_model(&synth::SpeakerConfig::default())?.0))
}

/// `cell`'s value, made by `make` the first time it is asked for (a failure is not kept).
pub fn once_per_process<T: Clone>(cell: &std::sync::OnceLock<T>, make: impl FnOnce() -> Result<T>) -> Result<T> {
    if let Some(value) = cell.get() {
        return Ok(value.clone());
    }
    let value = make()?;
    Ok(cell.get_or_init(|| value).clone())
}

/// The rig from a mesh and binding (and the mesh's shapes as a prior); a binding alone binds the
/// default face; neither, the default face with its own binding.
pub fn load_or_default_rig(mesh: Option<&Path>, binding: Option<&Path>, prior: &PriorArgs) -> Result<Rig> {
    match (mesh, binding) {
        (Some(m), Some(b)) => {
            let mut rig = load_rig(m, b)?;
            if !prior.prior.is_empty() {
                let prior_shapes = read_shapes(&rig, &prior.prior)?;
                eprintln!("prior: {} shapes", prior_shapes.len());
                rig.prior = Some(rig::ShapePrior::new(&rig.mesh, prior_shapes, checked_ridge(prior.prior_ridge)?));
            }
            Ok(rig)
        }
        (None, Some(b)) => {
            let bound = Binding::read(b)?;
            Ok(Rig::new(synth::default_face(), &bound, b)?)
        }
        _ => {
            let (mesh, binding) = synth::default_face_with_binding();
            Ok(Rig::new(mesh, &binding, Path::new("<default face binding>"))?)
        }
    }
}

/// The rig driven by `model` from the lips' closure, holding their contact unless told not to.
pub fn driven(rig: &mut Rig, model: &FactorModel, contact: ContactArgs) -> Result<FaceBasis> {
    let mut basis = rig.drive_from_closed_lips(model)?;
    if contact.no_lip_contact {
        basis.lip_contact = None;
    }
    Ok(basis)
}

pub fn file_source(path: &Path) -> Result<Provenance> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(Provenance { path: Some(path.display().to_string()), sha256: sha256_hex(&bytes) })
}

pub(super) fn built_in(bytes: &[u8]) -> Provenance {
    Provenance { path: None, sha256: sha256_hex(bytes) }
}

/// The identities of a model (its file's or the built-in one's).
pub fn model_source(path: Option<&Path>, model: &FactorModel) -> Result<Provenance> {
    match path {
        Some(p) => file_source(p),
        None => Ok(built_in(&serde_json::to_vec(model)?)),
    }
}

/// The identity of the shapes given as a prior, if any.
pub fn prior_source(prior: &PriorArgs) -> Result<Option<output::PriorSource>> {
    if prior.prior.is_empty() {
        return Ok(None);
    }
    let files = shape_files(&prior.prior)?;
    let mut hashes = String::new();
    for file in &files {
        hashes.push_str(&file_source(file)?.sha256);
    }
    Ok(Some(output::PriorSource {
        shapes: files.iter().map(|f| shape_name(f)).collect(),
        ridge: prior.prior_ridge,
        sha256: sha256_hex(hashes.as_bytes()),
    }))
}

/// The identities of the mesh and the binding (files, or the default face's).
pub fn rig_sources(mesh: Option<&Path>, binding: Option<&Path>) -> Result<(Provenance, Provenance)> {
    let mesh = match mesh {
        Some(p) => file_source(p)?,
        None => {
            let mesh = synth::default_face();
            let mut bytes: Vec<u8> = bytemuck::cast_slice(&mesh.positions).to_vec();
            bytes.extend_from_slice(bytemuck::cast_slice(&mesh.triangles));
            built_in(&bytes)
        }
    };
    let binding = match binding {
        Some(p) => file_source(p)?,
        None => built_in(&serde_json::to_vec(&synth::default_face_with_binding().1)?),
    };
    Ok((mesh, binding))
}

/// A WAV file's duration, with a warning where its header claims another length than its bytes
/// hold (a streamed or cut file: the bytes are believed).
pub fn audio_duration(path: &Path) -> Result<f64> {
    let info = output::wav_info(path)?;
    if let Some(claimed) = info.claimed_frames {
        eprintln!(
            "warning: {}: the header claims {:.3} s, the file holds {:.3} s of {} audio: using what it holds",
            path.display(),
            claimed as f64 / f64::from(info.sample_rate_hz),
            info.duration_s,
            info.encoding
        );
    }
    Ok(info.duration_s)
}

pub fn read_recording(path: &Path, options: &ReadOptions) -> Result<MarkerSet> {
    let loaded = mocap::read(path, options)?;
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    Ok(loaded.markers)
}
