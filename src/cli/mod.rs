//! The command line: argument types (raw, as typed) and their resolution into the library's
//! configuration structs; `commands` runs them.

pub mod align;
pub mod commands;
pub mod export;
pub mod face;
pub mod inputs;
pub mod paths;
pub mod sequence;
pub mod speech;
pub mod stimuli;
pub mod view;

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand, ValueEnum};

use inputs::{FaceArgs, LookArgs, parse_size};
use paths::{OutDir, OutFile};

use facefactor::mocap::{AXIS_NAMES, AxisMap, ReadOptions};
use facefactor::model::{EigenMethod, FitConfig, Metric, Variable};
use facefactor::prep::{PrepConfig, Selection};

#[derive(Parser, Debug)]
#[command(
    name = "facefactor",
    version,
    about = "A functional face model from speech motion capture: jaw factors guided by a chin marker, lip factors by PCA of the rest."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// The command line, every subcommand taking negative numbers as values: `--rate -1` reaches the
/// command, which says what is wrong with it, instead of clap's advice to write `-- -1`.
pub fn command() -> clap::Command {
    use clap::CommandFactory;
    let mut command = Cli::command();
    let names: Vec<String> = command.get_subcommands().map(|s| s.get_name().to_string()).collect();
    for name in names {
        command = command.mut_subcommand(name, |s| s.allow_negative_numbers(true));
    }
    command
}

#[derive(Subcommand, Debug)]
// Parsed once per run: the size of its largest variant costs nothing.
#[allow(clippy::large_enum_variant)]
pub enum Command {
    /// Fit the model to a recording (C3D, TRC or CSV) and print its variance table.
    Fit(FitArgs),
    /// Print the report of a saved model.
    Report {
        /// The model file written by `fit`.
        model: PathBuf,
        /// Print the report as one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Score a recording with a saved model (the model's own preparation is applied).
    Scores {
        /// The model file written by `fit`.
        model: PathBuf,
        /// The recording to score.
        input: PathBuf,
        /// Output CSV: frame,time,f1,...
        #[arg(short, long)]
        output: OutFile,
        /// Frame rate in Hz, for a CSV without a time column (overrides the file's rate).
        #[arg(long)]
        rate: Option<f64>,
    },
    /// Draw the method's figures (each as SVG and PNG): jaw scatter, factor vectors, variance, reconstruction.
    Figures {
        /// The model file written by `fit`.
        model: PathBuf,
        /// A recording of the speaker (prepared as the model was), for the jaw scatter.
        input: PathBuf,
        /// Folder for the figures.
        #[arg(short, long)]
        output: OutDir,
        /// Frame rate in Hz, for a CSV without a time column.
        #[arg(long, value_name = "HZ")]
        rate: Option<f64>,
    },
    /// Per-phone factor statistics (CSV and charts) from recordings and their phone labels.
    Phones(PhonesArgs),
    /// Align a recording and its words offline (PocketSphinx 5, US English): the words and their
    /// phones with times, as labels that speak, sequence --labels and learn-speech read.
    Align(align::AlignArgs),
    /// Learn a speech model from phone-labelled takes: per phone and factor a target and how
    /// strongly the phone holds it (Cohen & Massaro's dominance functions), for `speak`.
    LearnSpeech(speech::LearnSpeechArgs),
    /// Say an utterance from its phone labels: the factor track (for `sequence`, `view`, `export`),
    /// and optionally the model's markers as said.
    Speak(speech::SpeakArgs),
    /// Write the built-in synthetic speaker's recording (and its ground truth), or with --speech
    /// a folder of phone-labelled takes.
    Synth(SynthArgs),
    /// Measure the rig's skinning on artist-made shapes: interpolate each shape's displacement at the
    /// bound vertices to the face and compare with the shape.
    RigEval(RigEvalArgs),
    /// Render a still of the face driven by a model (headless, on the GPU; lavapipe without one).
    Render(RenderArgs),
    /// Render a track (keyframes or scores) as numbered PNG frames with a manifest, optionally a
    /// video with the recording's audio: audiovisual stimuli.
    Sequence(sequence::SequenceArgs),
    /// Make an experiment's stimulus set from one design file (items × conditions): a folder per
    /// stimulus (video, silent video or sound), the trial list (trials.csv, trials.json), resumable
    /// and in shares for a job array.
    Stimuli(stimuli::StimuliArgs),
    /// Write the driven face as glTF 2.0 (GLB or glTF + bin): its parts and materials, one morph
    /// target per factor (weight = the factor in σ), and a track as its animation, for Blender,
    /// Unity, Unreal, three.js and every other engine.
    Export(export::ExportArgs),
    /// Open the animator's window: a slider per factor, a timeline with keys saved as the track
    /// JSON that `sequence` renders, screenshots (needs the `viewer` feature).
    View(view::ViewArgs),
    /// Synthesise the built-in speaker, fit it, print the table and draw the figures: the whole method on default data.
    Demo {
        /// Folder for the demo's files (recording, truth, model).
        #[arg(short, long, default_value = "facefactor-demo")]
        output: OutDir,
    },
    /// Print a shell's completion script for facefactor, e.g.
    /// `facefactor completions bash > ~/.local/share/bash-completion/completions/facefactor`.
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
    /// Print a manual page (roff), of facefactor or of one command, e.g.
    /// `facefactor man sequence | man -l -`.
    Man {
        /// The command (e.g. `sequence`); without one, facefactor's own page.
        command: Option<String>,
    },
}

#[derive(Args, Debug)]
pub struct RenderArgs {
    #[command(flatten)]
    pub face: FaceArgs,
    /// Factor values in σ units, e.g. `f1=2,f4=-1` (unset factors are 0), and channels:
    /// `blink`, `blink_l`, `blink_r` (0 open … 1 shut), `gaze_yaw`, `gaze_pitch` (degrees; over
    /// --gaze), `head_yaw`, `head_pitch`, `head_roll` (degrees), `head_x/y/z` (mm) and
    /// `labiodental` (0 … 1: the lower lip on the upper teeth, as at /f v/), e.g.
    /// `blink=1,gaze_yaw=15`.
    #[arg(long, value_name = "NAME=VALUE,...", default_value = "")]
    pub set: String,
    #[command(flatten)]
    pub frame: FrameArgs,
    #[command(flatten)]
    pub look: LookArgs,
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    pub size: (u32, u32),
    /// Output PNG.
    #[arg(short, long)]
    pub output: OutFile,
}

/// What a still or a sequence frame shows beyond the face's look: the camera, overlays, the
/// post-process edge smoothing.
#[derive(Args, Clone, Debug)]
pub struct FrameArgs {
    /// Camera: front, profile, three-quarter, back, or yaw=DEG,pitch=DEG (yaw 90 = from the face's left).
    #[arg(long, default_value = "front")]
    pub view: facefactor::gpu::View,
    /// How much of the person the camera frames: `portrait` (head and shoulders, the head about
    /// a third of the frame's height, as interview-style stimuli are shot) or `face` (the head
    /// filling the frame).
    #[arg(long, value_enum, default_value_t = facefactor::gpu::Shot::Portrait)]
    pub shot: facefactor::gpu::Shot,
    /// Draw over the face: `markers`, or `vectors:f4` (one factor's ±kσ displacement vectors).
    #[arg(long)]
    pub overlay: Option<String>,
    /// Smooth the edges with a post-process pass (FXAA); with --msaa 1 the fast smooth choice on
    /// a CPU renderer (the default there).
    #[arg(long)]
    pub fxaa: bool,
}

#[derive(Args, Debug)]
pub struct RigEvalArgs {
    /// The rest mesh (OBJ, OBJ.gz, glTF, GLB).
    #[arg(long)]
    pub mesh: PathBuf,
    /// The binding (JSON): markers on the mesh, still parts, the face region that is scored.
    #[arg(long)]
    pub binding: PathBuf,
    /// Shapes of the same topology as absolute positions (OBJ or OBJ.gz); repeat or list several.
    #[arg(long, required = true, num_args = 1..)]
    pub shape: Vec<PathBuf>,
    /// Interpolation: the rig's surface weights, or straight-line (Euclidean) for comparison.
    #[arg(long, value_enum, default_value_t = facefactor::rig::eval::Interpolation::Surface)]
    pub method: facefactor::rig::eval::Interpolation,
    /// Also score each shape with a shape prior: the mesh's own shapes (OBJ or OBJ.gz files, or
    /// folders of them) explain the marker displacements first by a ridge-regularised mix, and
    /// only the residual is interpolated. The scored shape and its left/right twin (`_L`/`_R`,
    /// `Left`/`Right`) are left out of the mix, so no shape explains itself.
    #[arg(long, num_args = 1.., value_name = "SHAPES")]
    pub prior: Vec<PathBuf>,
    /// The prior's ridge, as a share of the mean diagonal of its normal equations.
    #[arg(long, default_value_t = 1e-3)]
    pub prior_ridge: f64,
    /// Print one JSON object {"shapes": [{"name", "relative_rms", "max_error"}]} on stdout (with
    /// --prior each shape also has "with_prior": {"relative_rms", "max_error"}, and the object
    /// "prior": {"shapes", "ridge"}).
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct PhonesArgs {
    /// The model file written by `fit`.
    pub model: PathBuf,
    /// Recordings to score (each prepared as the model was).
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Phone labels, one file per recording in the same order: .csv (start,end,label), .TextGrid or .lab.
    #[arg(long, required = true, num_args = 1.., value_name = "FILES")]
    pub labels: Vec<PathBuf>,
    /// The TextGrid interval tier to use [default: "phones" or "phone", else the first].
    #[arg(long, value_name = "NAME")]
    pub tier: Option<String>,
    /// Folder for phones.csv and the charts.
    #[arg(short, long)]
    pub output: OutDir,
    /// Frame rate in Hz, for a CSV without a time column.
    #[arg(long, value_name = "HZ")]
    pub rate: Option<f64>,
}

#[derive(Args, Debug)]
pub struct SynthArgs {
    /// Output recording; the extension picks the format (.c3d, .trc, .csv). With --speech, a folder.
    #[arg(short, long)]
    pub output: OutFile,
    /// Write this many phone-labelled takes into the folder OUTPUT instead (take01.c3d with
    /// take01.TextGrid, …): random phone strings with seeds SEED, SEED+1, …, then the built-in
    /// sentences (all but "The birch canoe slid on the smooth planks", which the demo says unheard); `--frames` does not apply (a take lasts as long as its phones).
    #[arg(long, value_name = "TAKES", conflicts_with = "frames")]
    pub speech: Option<usize>,
    /// Number of frames at 120 Hz.
    #[arg(long, default_value_t = 9000)]
    pub frames: usize,
    /// Seed of the random time courses and capture faults.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Write the ground truth (gestures, head poses, displacement fields) as JSON here.
    #[arg(long)]
    pub truth: Option<OutFile>,
    /// Measurement noise, standard deviation per coordinate in mm.
    #[arg(long, default_value_t = 0.15)]
    pub noise_mm: f64,
    /// No head motion, spikes or dropouts.
    #[arg(long)]
    pub clean: bool,
    /// With --speech, replace takes in the folder that facefactor did not write there.
    #[arg(long, requires = "speech")]
    pub force: bool,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum MetricArg {
    /// Correlations: every coordinate weighs the same (the method's choice).
    Correlation,
    /// Covariances: coordinates weigh by their variance in mm².
    Covariance,
}

#[derive(Args, Debug)]
pub struct FitArgs {
    /// The recording: .c3d, .trc or .csv (wide: frame,time,NAME_x,NAME_y,NAME_z,...).
    pub input: PathBuf,
    /// Write the model here (JSON).
    #[arg(short, long, value_name = "MODEL.json")]
    pub output: Option<OutFile>,
    /// Print the report as one JSON object on stdout instead of the table.
    #[arg(long)]
    pub json: bool,

    /// Frame rate in Hz (required for a CSV without a time column; overrides the file's rate).
    #[arg(long, value_name = "HZ", help_heading = "Input")]
    pub rate: Option<f64>,
    /// Map file axes to the model's (x lateral, y frontal, z vertical), with signs: e.g.
    /// `x=y,y=x,z=z`, or `y=-x,z=y` for a 2D file. Unmapped model axes are absent.
    #[arg(long, value_name = "MAP", help_heading = "Input")]
    pub axes: Option<String>,

    /// Skull-fixed markers to align each frame on (rigid, no scale), e.g. A1,A2,A3,A4,A5,B5.
    #[arg(long, value_delimiter = ',', value_name = "NAMES", help_heading = "Preparation")]
    pub reference: Vec<String>,
    /// The frame the head is aligned to.
    #[arg(long, default_value_t = 0, value_name = "N", help_heading = "Preparation")]
    pub reference_frame: usize,
    /// Skip head alignment (for data already head-corrected).
    #[arg(long, help_heading = "Preparation")]
    pub no_align: bool,
    /// Longest gap to interpolate, in frames [default: 0.1 s of frames].
    #[arg(long, value_name = "FRAMES", help_heading = "Preparation")]
    pub max_gap: Option<usize>,
    /// Cut-off of the zero-phase 4th-order Butterworth low-pass, Hz.
    #[arg(long, default_value_t = 10.0, value_name = "HZ", help_heading = "Preparation")]
    pub lowpass: f64,
    /// Do not low-pass filter.
    #[arg(long, help_heading = "Preparation")]
    pub no_filter: bool,
    /// Markers not to analyse (reference markers never are).
    #[arg(long, value_delimiter = ',', conflicts_with = "markers", value_name = "NAMES", help_heading = "Preparation")]
    pub exclude: Vec<String>,
    /// Analyse only these markers.
    #[arg(long, value_delimiter = ',', value_name = "NAMES", help_heading = "Preparation")]
    pub markers: Vec<String>,
    /// Drop a frame with more than this many analysed markers missing before gap filling.
    #[arg(long, default_value_t = 5, value_name = "N", help_heading = "Preparation")]
    pub max_missing: usize,

    /// Correlation (default, as the method's authors used) or covariance.
    #[arg(long, value_enum, default_value_t = MetricArg::Correlation, help_heading = "Model")]
    pub metric: MetricArg,
    /// The jaw (chin) marker whose coordinates guide the arbitrary jaw factors.
    #[arg(long, value_name = "NAME", help_heading = "Model")]
    pub jaw: Option<String>,
    /// Order of the jaw marker's axes as guides [default: z,y,x, those the data has].
    #[arg(long, value_delimiter = ',', value_name = "AXES", help_heading = "Model")]
    pub jaw_order: Vec<String>,
    /// Guide coordinates instead of --jaw, in order: e.g. E7.z,E7.y,LL.z.
    #[arg(long, value_delimiter = ',', conflicts_with = "jaw", value_name = "NAME.AXIS", help_heading = "Model")]
    pub guide: Vec<String>,
    /// Principal factors extracted after the arbitrary ones (the lips).
    #[arg(long, default_value_t = 2, value_name = "K", help_heading = "Model")]
    pub pca: usize,
    /// Plain-PCA components given to JADE ICA for comparison.
    #[arg(long, default_value_t = 5, value_name = "K", help_heading = "Model")]
    pub ica: usize,
    /// Markers for the jaw-proxy test: the share of their variance the jaw factors leave.
    #[arg(long, value_delimiter = ',', value_name = "NAMES", help_heading = "Model")]
    pub proxy_test: Vec<String>,
    /// The upper and lower lip markers whose meeting posture the model records, so that a mesh
    /// (modelled with its lips closed) takes that posture and shows every closure; `none` records
    /// none [default: UL,LL where both are analysed in 3D].
    #[arg(long, value_name = "UPPER,LOWER|none", help_heading = "Model")]
    pub lips: Option<String>,
}

impl FitArgs {
    /// The lip markers asked for: None for none; errors for a malformed value.
    pub fn lip_markers(&self, analysed: &[String]) -> Result<Option<(String, String)>> {
        match self.lips.as_deref().map(str::trim) {
            Some("none") => Ok(None),
            Some(pair) => match pair.split(',').map(str::trim).collect::<Vec<_>>()[..] {
                [u, l] if u != l && !u.is_empty() && !l.is_empty() => {
                    for m in [u, l] {
                        if !analysed.iter().any(|a| a == m) {
                            bail!("--lips: marker {m} is not analysed");
                        }
                    }
                    Ok(Some((u.into(), l.into())))
                }
                _ => bail!("--lips '{pair}': give two different markers, UPPER,LOWER (e.g. UL,LL), or none"),
            },
            None => {
                Ok(["UL", "LL"].iter().all(|m| analysed.iter().any(|a| a == m)).then(|| ("UL".into(), "LL".into())))
            }
        }
    }

    pub fn read_options(&self) -> ReadOptions {
        ReadOptions { rate_hz: self.rate }
    }

    pub fn axis_map(&self) -> Result<Option<AxisMap>> {
        self.axes.as_deref().map(AxisMap::parse).transpose().context("reading --axes")
    }

    pub fn prep_config(&self) -> PrepConfig {
        PrepConfig {
            reference: if self.no_align { Vec::new() } else { self.reference.clone() },
            reference_frame: self.reference_frame,
            max_gap_frames: self.max_gap,
            lowpass_hz: (!self.no_filter).then_some(self.lowpass),
            selection: if self.markers.is_empty() {
                Selection::Exclude(self.exclude.clone())
            } else {
                Selection::Only(self.markers.clone())
            },
            max_missing: self.max_missing,
        }
    }

    /// The fit settings; `axes_present` decides the default jaw order.
    pub fn fit_config(&self, axes_present: [bool; 3]) -> Result<FitConfig> {
        let guides = if let Some(jaw) = &self.jaw {
            let order: Vec<usize> = if self.jaw_order.is_empty() {
                [2, 1, 0].into_iter().filter(|&a| axes_present[a]).collect()
            } else {
                self.jaw_order
                    .iter()
                    .map(|a| match AXIS_NAMES.iter().position(|c| a.trim() == c.to_string()) {
                        Some(i) if axes_present[i] => Ok(i),
                        Some(_) => bail!("--jaw-order: the data has no {a} axis"),
                        None => bail!("--jaw-order: '{a}' is not an axis (x, y or z)"),
                    })
                    .collect::<Result<_>>()?
            };
            order.into_iter().map(|axis| Variable { marker: jaw.clone(), axis }).collect()
        } else {
            self.guide
                .iter()
                .map(|g| Variable::parse(g).with_context(|| format!("--guide '{g}' is not NAME.axis, e.g. E7.z")))
                .collect::<Result<Vec<_>>>()?
        };
        if let Some((i, g)) = guides.iter().enumerate().find(|(i, g)| guides[..*i].contains(g)) {
            bail!("guide {} ({}) is given twice: each guide is one coordinate, used once", i + 1, g.label());
        }
        if let Some(jaw) = &self.jaw_order.iter().enumerate().find(|(i, a)| self.jaw_order[..*i].contains(a)) {
            bail!("--jaw-order: axis {} is given twice", jaw.1);
        }
        Ok(FitConfig {
            metric: match self.metric {
                MetricArg::Correlation => Metric::Correlation,
                MetricArg::Covariance => Metric::Covariance,
            },
            guides,
            principal: self.pca,
            ica: self.ica,
            proxy_test: self.proxy_test.clone(),
            eigen: EigenMethod::Auto,
        })
    }
}

#[cfg(test)]
mod tests {
    /// Every `facefactor …` command the README and the guide show parses with today's flags: the
    /// documentation cannot drift from the command line unnoticed. Lines with placeholders
    /// (`[…]`, `...`) are skipped; `cargo run --release --` counts as `facefactor`.
    #[test]
    fn documented_commands_parse() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut pages = vec![root.join("README.md")];
        let mut guide: Vec<_> = std::fs::read_dir(root.join("docs/guide"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "md"))
            .collect();
        guide.sort();
        pages.extend(guide);
        let mut checked = 0;
        let mut failures = Vec::new();
        for page in &pages {
            let text = std::fs::read_to_string(page).unwrap();
            let mut in_code = false;
            let mut pending = String::new();
            for line in text.lines() {
                if line.starts_with("```") {
                    in_code = !in_code;
                    continue;
                }
                if !in_code {
                    continue;
                }
                let line = line.split(" # ").next().unwrap_or_default().trim_end();
                if !pending.is_empty() || line.starts_with("facefactor ") || line.starts_with("cargo run --release -- ")
                {
                    pending.push_str(line.trim_end_matches('\\'));
                    pending.push(' ');
                    if line.ends_with('\\') {
                        continue;
                    }
                }
                let command = std::mem::take(&mut pending);
                if command.is_empty() || command.contains('[') || command.contains("...") || command.contains('…') {
                    continue;
                }
                // A job array's task index is a number when the shell runs the line.
                let command =
                    command.replace("cargo run --release -- ", "facefactor ").replace("$SLURM_ARRAY_TASK_ID", "0");
                let words = shell_words(&command);
                checked += 1;
                if let Err(e) = super::command().try_get_matches_from(&words) {
                    let first = e.render().to_string().lines().next().unwrap_or_default().to_string();
                    failures.push(format!("{}: `{}`: {first}", page.display(), command.trim()));
                }
            }
        }
        assert!(checked > 40, "only {checked} documented commands found");
        eprintln!("{checked} documented commands parse");
        assert!(failures.is_empty(), "documented commands that do not parse:\n{}", failures.join("\n"));
    }

    /// Splits a command line as a POSIX shell would for these examples: spaces, and single or double
    /// quotes around words.
    fn shell_words(line: &str) -> Vec<String> {
        let mut words = Vec::new();
        let mut word = String::new();
        let mut quote: Option<char> = None;
        let mut any = false;
        for c in line.chars() {
            match (quote, c) {
                (Some(q), c) if c == q => quote = None,
                (Some(_), c) => word.push(c),
                (None, '"' | '\'') => {
                    quote = Some(c);
                    any = true;
                }
                (None, c) if c.is_whitespace() => {
                    if any || !word.is_empty() {
                        words.push(std::mem::take(&mut word));
                        any = false;
                    }
                }
                (None, c) => word.push(c),
            }
        }
        if any || !word.is_empty() {
            words.push(word);
        }
        words
    }
}
