//! `facefactor sequence`: a track, manipulated, rendered frame by frame into a folder (and a video).

use std::io::IsTerminal;
use std::ops::Range;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{ArgMatches, Args, FromArgMatches};

use super::paths::{OutDir, OutFile};
use facefactor::anim::behaviour::{self, Blink, Saccade};
use facefactor::anim::{FactorGroup, FactorTrack, Manipulation, Manipulations, Track};
use facefactor::gpu::{Canvas, Gpu, GpuError, PendingFrame};
use facefactor::model::FactorModel;
use facefactor::output::{self, FrameSource, Manifest, Provenance, sha256_hex};
use facefactor::rig::LipContact;
use facefactor::scene::{OverlayKind, Scene};

use super::FrameArgs;
use super::face;
use super::inputs::{
    BehaviourArgs, FaceArgs, GazeMotion, HeadMotion, LookArgs, antialiasing, audio_duration, file_source, model_source,
    parse_size, prior_source,
};

#[derive(Args, Debug)]
pub struct SequenceArgs {
    #[command(flatten)]
    pub face: FaceArgs,
    /// The track: keyframes (`.json`: times in s, values in σ, step/linear/smooth per key), or a CSV
    /// of `time,f1,...` such as `facefactor scores` or `speak` writes.
    #[arg(long, required_unless_present_any = ["labels", "text", "transcript"], conflicts_with_all = ["labels", "text", "transcript"])]
    pub track: Option<PathBuf>,
    /// Say these phone labels instead of playing a track (.TextGrid, .lab, .csv): `speak` and
    /// `sequence` in one.
    #[arg(long, help_heading = "Speech")]
    pub labels: Option<PathBuf>,
    /// The speech model that says --labels (or --text) [default: the built-in speaker's]. Without
    /// MODEL, the face is the first face model it was learned with.
    #[arg(long, value_name = "SPEECH.json", conflicts_with = "track", help_heading = "Speech")]
    pub speech: Option<PathBuf>,
    #[command(flatten)]
    pub words: super::align::WordsArgs,
    #[command(flatten)]
    pub voice: super::speech::VoiceArgs,
    /// Frames per second; frame i shows the track at i / fps.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Frame size, WIDTHxHEIGHT.
    #[arg(long, default_value = "1920x1080", value_parser = parse_size)]
    pub size: (u32, u32),
    #[command(flatten)]
    pub frame: FrameArgs,
    #[command(flatten)]
    pub look: LookArgs,
    #[command(flatten)]
    pub manipulations: ManipulationArgs,
    #[command(flatten)]
    pub behaviour: BehaviourArgs,
    /// Output folder: frame_000000.png, … and manifest.json.
    #[arg(short, long)]
    pub output: OutDir,
    /// Render only frames A..B (B excluded; `A..` to the end), e.g. one share of a job array; every
    /// share writes into the same folder and manifest.
    #[arg(long, value_name = "A..B", value_parser = parse_frame_range)]
    pub frames: Option<(usize, Option<usize>)>,
    /// Render frames that exist too; replace a folder that holds another sequence.
    #[arg(long)]
    pub force: bool,
    /// A WAV recording: the sequence lasts as long as it (the track is held or cut to fit). Give it
    /// to every share of a job array, so that all agree on the length.
    #[arg(long)]
    pub audio: Option<PathBuf>,
    /// Length in seconds (default: the track's last key; with --audio, the audio's).
    #[arg(long, conflicts_with_all = ["audio", "voice"])]
    pub duration: Option<f64>,
    /// Also write a video (H.264, yuv420p, with the audio as AAC) through ffmpeg.
    #[arg(long, value_name = "OUT.mp4")]
    pub video: Option<OutFile>,
    /// Threads encoding PNGs while the GPU renders (default: one per core).
    #[arg(long)]
    pub jobs: Option<usize>,
}

/// The manipulations of a track (read back in command-line order by [`manipulations`]).
#[derive(Args, Debug)]
pub struct ManipulationArgs {
    /// Hold factors still: `f4,f5` at 0 σ (the speaker's mean), or `f4,f5=1.5`. Manipulations apply
    /// in the order given on the command line and are recorded in the manifest.
    #[arg(long, value_name = "F,...[=VALUE]")]
    pub freeze: Vec<String>,
    /// Multiply factors: `f1=0.5` halves the jaw's opening, `f4=2` doubles the rounding.
    #[arg(long, value_name = "F=FACTOR,...")]
    pub scale: Vec<String>,
    /// Add to factors (σ): `f4=-1`.
    #[arg(long, value_name = "F=VALUE,...")]
    pub offset: Vec<String>,
    /// Keep only the jaw factors (lips frozen at 0) or only the lip factors (jaw frozen at 0) moving.
    #[arg(long, value_enum)]
    pub only: Vec<FactorGroup>,
}

/// `A..B`, `A..`.
fn parse_frame_range(text: &str) -> Result<(usize, Option<usize>), String> {
    let bad = || format!("`{text}` is not a frame range A..B (B excluded) or A..");
    let (a, b) = text.split_once("..").ok_or_else(bad)?;
    let a: usize = if a.trim().is_empty() { 0 } else { a.trim().parse().map_err(|_| bad())? };
    let b: Option<usize> = if b.trim().is_empty() { None } else { Some(b.trim().parse().map_err(|_| bad())?) };
    if b.is_some_and(|b| b <= a) {
        return Err(format!("`{text}`: the range is empty"));
    }
    Ok((a, b))
}

/// The manipulations in command-line order (clap keeps each flag's values in order, and their
/// positions on the line).
pub fn manipulations(matches: &ArgMatches) -> Result<Vec<Manipulation>> {
    let mut placed: Vec<(usize, Manipulation)> = Vec::new();
    let strings = |id: &str| -> Vec<(usize, String)> {
        match (matches.indices_of(id), matches.get_many::<String>(id)) {
            (Some(i), Some(v)) => i.zip(v.cloned()).collect(),
            _ => Vec::new(),
        }
    };
    for (i, text) in strings("freeze") {
        placed.push((i, Manipulation::parse_freeze(&text)?));
    }
    for flag in ["scale", "offset"] {
        for (i, text) in strings(flag) {
            placed.extend(Manipulation::parse_each(flag, &text)?.into_iter().map(|m| (i, m)));
        }
    }
    if let (Some(i), Some(v)) = (matches.indices_of("only"), matches.get_many::<FactorGroup>("only")) {
        placed.extend(i.zip(v).map(|(i, &group)| (i, Manipulation::Only { group })));
    }
    placed.sort_by_key(|(i, _)| *i);
    Ok(placed.into_iter().map(|(_, m)| m).collect())
}

impl SequenceArgs {
    /// Every option at its default, as the command line defines them, playing `track` into the
    /// folder `output`: where a caller in code (the demo) starts before setting its own values.
    pub fn playing(track: &Path, output: &Path) -> Result<SequenceArgs> {
        let argv = [
            "facefactor".as_ref(),
            "sequence".as_ref(),
            "--track".as_ref(),
            track.as_os_str(),
            "-o".as_ref(),
            output.as_os_str(),
        ];
        let matches = super::command().try_get_matches_from(argv)?;
        let sub = matches.subcommand_matches("sequence").expect("the sequence subcommand");
        Ok(SequenceArgs::from_arg_matches(sub)?)
    }
}

/// The voice's options say speech from labels; a track played as it is would ignore them.
fn refuse_voice_with_track(voice: &super::speech::VoiceArgs) -> Result<()> {
    let mut given = Vec::new();
    if !voice.exaggerate.is_empty() {
        given.push("--exaggerate");
    }
    if voice.av_offset != 0.0 {
        given.push("--av-offset");
    }
    if voice.rate != 1.0 {
        given.push("--rate");
    }
    if voice.phones.tier.is_some() {
        given.push("--tier");
    }
    if voice.phones.phoneset != facefactor::speech::PhoneSet::Auto {
        given.push("--phoneset");
    }
    if !given.is_empty() {
        bail!(
            "{} apply only to speech said from --labels; a --track plays as it is (change its factors with --scale, --offset or --freeze)",
            given.join(", ")
        );
    }
    Ok(())
}

fn fps_checked(fps: f64) -> Result<f64> {
    if !(fps.is_finite() && fps > 0.0) {
        bail!("--fps {}: must be a positive number", facefactor::numbers::readable(fps));
    }
    Ok(fps)
}

pub fn run(args: &SequenceArgs, manipulation_list: &[Manipulation]) -> Result<()> {
    let plan = plan(args, manipulation_list)?;
    plan.prepare_dir(args.force)?;
    let bar = progress_bar(plan.pending(args.force).len());
    if let Some(stats) = plan.render(&mut Renderers::default(), args.force, &|| bar.inc(1))? {
        bar.finish_and_clear();
        let seconds = stats.elapsed.as_secs_f64();
        eprintln!(
            "{} frames ({}×{}) in {seconds:.1} s ({:.1} frames/s; {:.1} s of it waiting on the GPU) written to {}",
            stats.frames,
            args.size.0,
            args.size.1,
            stats.frames as f64 / seconds,
            stats.render.as_secs_f64(),
            args.output.display()
        );
    }
    if let Some(video) = &args.video {
        let audio = plan.audio.as_ref().map(|(p, d)| (p.as_path(), *d));
        plan.encode_video(audio, video)?;
        let (count, fps) = (plan.manifest.frame_count, plan.manifest.fps);
        let duration = audio.map_or(count as f64 / fps, |a| a.1);
        eprintln!("video ({count} frames at {fps} fps, {duration:.2} s) written to {}", video.display());
    }
    Ok(())
}

/// A sequence resolved from its arguments, everything read and checked, before the GPU: what
/// `stimuli` makes of every cell before it renders any.
pub struct Plan<'a> {
    args: &'a SequenceArgs,
    pub manifest: Manifest,
    model: FactorModel,
    track: FactorTrack,
    manipulate: Manipulations,
    overlay: Option<OverlayKind>,
    range: Range<usize>,
    /// The audio that sets the length, and its duration.
    pub audio: Option<(PathBuf, f64)>,
    /// The labels said (and a voice's sound), kept while their temporary files are needed.
    _labels: Option<super::align::LabelsToSay>,
}

/// Reads and checks everything `args` names and works out the manifest.
pub fn plan<'a>(args: &'a SequenceArgs, manipulation_list: &[Manipulation]) -> Result<Plan<'a>> {
    fps_checked(args.fps)?;
    let (model, model_path, track, track_source, speech_source, labels) = match (&args.track, &args.labels) {
        (Some(path), _) => {
            refuse_voice_with_track(&args.voice)?;
            let model = args.face.load_model()?;
            (model, args.face.model.clone(), Track::read(path)?, file_source(path)?, None, None)
        }
        (None, labels) => {
            let labels =
                super::align::labels_to_say(labels.as_deref(), &args.words, args.audio.as_deref(), args.voice.rate)?;
            let (speech, model, model_path) = super::speech::load(args.speech.as_deref(), args.face.model_path())?;
            let voice_args = args.voice.as_said(&labels);
            let said = super::speech::say(
                &speech,
                &model,
                &labels.path,
                &voice_args,
                labels.audio(args.audio.as_deref()),
                |end| super::speech::frame_times(fps_checked(args.fps)?, args.duration.unwrap_or(end)),
            )?;
            let csv = said.csv(&model);
            let track = Track::from_csv(&labels.path, &csv)?;
            let source = Provenance { path: None, sha256: sha256_hex(csv.as_bytes()) };
            let mut spoken =
                super::speech::speech_source(args.speech.as_deref(), &speech, &labels.path, said.phoneset, said.voice)?;
            if !labels.named {
                spoken.labels.path = None;
            }
            spoken.aligned = labels.aligned.clone();
            (model, model_path, track, source, Some(spoken), Some(labels))
        }
    };
    // The sound the sequence lasts as long as and its video carries: the voice's, or --audio.
    let voiced = labels.as_ref().and_then(|l| l.voiced.clone());
    let audio_path = voiced.as_ref().map(|v| v.0.clone()).or_else(|| args.audio.clone());
    let model_source = model_source(model_path.as_deref(), &model)?;
    args.face.check_binds(&model)?;
    let names: Vec<String> = model.factors.iter().map(|f| f.name.clone()).collect();
    let mut values_at = track.for_factors(&names)?;
    let manipulate = Manipulations::resolve(manipulation_list, &model)?;
    let overlay = args.frame.overlay.as_deref().map(|o| face::parse_overlay(o, &model)).transpose()?;

    let fps = args.fps;
    let track_end = track.end_s();
    let (count, audio) = match &audio_path {
        Some(path) => {
            let duration = audio_duration(path)?;
            let count = frame_count(duration * fps, "the audio")?.max(1);
            let gap = duration - track_end;
            if gap > 1.0 / fps {
                eprintln!(
                    "warning: the track ends at {track_end:.3} s, the audio at {duration:.3} s: the last pose is held for {gap:.3} s"
                );
            } else if gap < -1.0 / fps {
                eprintln!(
                    "warning: the track runs to {track_end:.3} s, the audio to {duration:.3} s: the track's last {:.3} s are cut",
                    -gap
                );
            }
            let mut source = file_source(path)?;
            if voiced.as_ref().is_some_and(|(_, named)| !named) {
                source.path = None;
            }
            (count, Some((path.clone(), duration, source)))
        }
        None => {
            let end = match args.duration {
                Some(d) if d.is_finite() && d >= 0.0 => d,
                Some(d) => bail!("--duration {}: must be a number of seconds ≥ 0", facefactor::numbers::readable(d)),
                None => track_end,
            };
            (frame_count((end * fps + 1e-9).floor() + 1.0, "the sequence")?, None)
        }
    };
    let range = frame_range(args.frames, count)?;
    let voice = audio.as_ref().map(|a| a.0.as_path());
    let (blinks, head_motion) = behave(&args.behaviour, &mut values_at, count as f64 / fps, voice)?;
    let saccades = natural_gaze(&args.behaviour, &values_at, count as f64 / fps);

    let (mesh_source, binding_source) = args.face.sources()?;
    // The manifest comes before the device, which a folder with every frame never opens.
    let (msaa, fxaa) = antialiasing(args.look.msaa, args.frame.fxaa, Gpu::preferred_is_cpu)?;
    let manifest = Manifest {
        facefactor_version: env!("CARGO_PKG_VERSION").into(),
        fps,
        frame_count: count,
        frame_pattern: output::FRAME_PATTERN.into(),
        size: [args.size.0, args.size.1],
        view: args.frame.view,
        shot: args.frame.shot,
        gaze: args.look.gaze,
        background: args.look.background.text.clone(),
        msaa,
        overlay: args.frame.overlay.clone(),
        fxaa,
        shadows: args.look.shadows,
        lip_contact: !args.face.contact.no_lip_contact && LipContact::of(&model).is_some(),
        manipulations: manipulation_list.to_vec(),
        model: model_source,
        mesh: mesh_source,
        binding: binding_source,
        prior: prior_source(&args.face.prior)?,
        track: track_source,
        speech: speech_source,
        audio: audio.as_ref().map(|a| a.2.clone()),
        blinks,
        saccades,
        head_motion,
        times_s: (0..count).map(|i| i as f64 / fps).collect(),
    };
    let audio = audio.map(|(path, duration, _)| (path, duration));
    Ok(Plan { args, manifest, model, track: values_at, manipulate, overlay, range, audio, _labels: labels })
}

/// Adds what the face does besides the track's factors to `track` (lasting `duration_s`): the
/// blinks drawn (none where the track keys its own), and the head's channels kept only where the
/// head moves.
pub(super) fn behave(
    args: &BehaviourArgs,
    track: &mut FactorTrack,
    duration_s: f64,
    audio: Option<&Path>,
) -> Result<(Vec<Blink>, HeadMotion)> {
    let head_motion = if args.still_eyes { HeadMotion::Off } else { args.head_motion };
    let head_keyed = track.channel_curves().iter().any(|c| c.factor.starts_with("head_"));
    match head_motion {
        HeadMotion::Off if head_keyed => {
            eprintln!("note: the track holds head motion; the head stays still (--head-motion recorded plays it)");
            track.retain_channels(|name| !name.starts_with("head_"));
        }
        HeadMotion::Natural if head_keyed => {
            eprintln!("note: the track holds head motion: it is played instead of natural motion");
        }
        HeadMotion::Natural => {
            // Nods on the voice's peaks where there is a voice.
            let peaks = match audio {
                Some(path) => {
                    let sound = facefactor::stimuli::sound::read(path)
                        .with_context(|| format!("reading {} for the head's nods", path.display()))?;
                    behaviour::voice_peaks(&sound.mono(), sound.rate_hz as f64)
                }
                None => Vec::new(),
            };
            for (name, keys) in behaviour::natural_head(duration_s, args.seed, &peaks) {
                track.set_channel(name, &keys);
            }
        }
        _ => {}
    }
    let keyed = ["blink", "blink_l", "blink_r"].iter().any(|c| track.has_channel(c));
    let blinks = match args.blinks.as_str() {
        _ if args.still_eyes => Vec::new(),
        "off" => Vec::new(),
        _ if keyed => {
            eprintln!("note: the track keys its blinks; --blinks {} is not drawn over them", args.blinks);
            Vec::new()
        }
        "natural" => behaviour::natural_blinks(duration_s, args.seed, &args.blink_free),
        file => {
            let path = Path::new(file);
            let text = facefactor::text::read(path)
                .with_context(|| format!("--blinks {file}: not natural, off or a readable CSV of blinks"))?;
            behaviour::read_blinks(path, &text)?
        }
    };
    // A track's own blinks stay (setting the channel to no blinks would drop a keyed `blink`).
    if !keyed {
        track.set_channel("blink", &behaviour::blink_keys(&blinks));
    }
    Ok((blinks, head_motion))
}

/// The natural gaze shifts over `duration_s`: none where they are off or the track keys the gaze.
fn natural_gaze(args: &BehaviourArgs, track: &FactorTrack, duration_s: f64) -> Vec<Saccade> {
    let keyed = track.has_channel("gaze_yaw") || track.has_channel("gaze_pitch");
    match args.gaze_motion {
        _ if args.still_eyes || keyed => Vec::new(),
        GazeMotion::Off => Vec::new(),
        GazeMotion::Natural => behaviour::natural_gaze(duration_s, args.seed),
    }
}

/// One GPU device and the scenes made on it, kept from one sequence to the next: a stimulus set
/// opens the device once and binds each face (model, mesh, binding, samples) once.
#[derive(Default)]
pub struct Renderers {
    gpu: Option<Gpu>,
    scenes: Vec<(String, Scene)>,
}

impl Plan<'_> {
    /// Makes the output folder ready: creates it with the manifest, or checks the manifest there
    /// (`replace`: a folder holding another sequence has its frames removed instead).
    pub fn prepare_dir(&self, replace: bool) -> Result<()> {
        Ok(output::prepare_dir(&self.args.output, &self.manifest, replace)?)
    }

    /// The frames of the range asked still to render (all of them with `rerender`).
    pub fn pending(&self, rerender: bool) -> Vec<usize> {
        output::pending_frames(&self.args.output, self.range.clone(), rerender)
    }

    /// Renders the pending frames into the prepared folder (`None` when none were pending),
    /// calling `done` after each frame written.
    pub fn render(
        &self,
        renderers: &mut Renderers,
        rerender: bool,
        done: &(dyn Fn() + Sync),
    ) -> Result<Option<output::FrameStats>> {
        let args = self.args;
        let pending = self.pending(rerender);
        let skipped = self.range.len() - pending.len();
        if skipped > 0 {
            eprintln!("{skipped} of frames {}..{} already there: skipped", self.range.start, self.range.end);
        }
        if pending.is_empty() {
            return Ok(None);
        }
        if renderers.gpu.is_none() {
            let gpu = Gpu::new()?;
            eprintln!("GPU: {}", gpu.describe());
            renderers.gpu = Some(gpu);
        }
        let gpu = renderers.gpu.as_ref().expect("opened above");
        let m = &self.manifest;
        let key = format!(
            "{} {} {} {:?} {} {}",
            m.model.sha256, m.mesh.sha256, m.binding.sha256, m.prior, m.msaa, m.lip_contact
        );
        let at = match renderers.scenes.iter().position(|(k, _)| *k == key) {
            Some(at) => at,
            None => {
                let scene = face::scene(gpu, &self.model, args.face.rig()?, m.msaa, args.face.contact)?;
                renderers.scenes.push((key, scene));
                renderers.scenes.len() - 1
            }
        };
        let scene = &mut renderers.scenes[at].1;
        scene.renderer.set_fxaa(gpu, m.fxaa);
        scene.renderer.set_key_shadow(gpu, m.shadows);
        scene.gaze = m.gaze;
        scene.shot = m.shot;
        let workers = args.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(2, |n| n.get()));
        let mut source = Frames {
            gpu,
            scene,
            track: &self.track,
            manipulate: &self.manipulate,
            fps: m.fps,
            args,
            canvas: Canvas { size: args.size, background: args.look.background.color },
            overlay: self.overlay.as_ref(),
            saccades: &m.saccades,
            seed: args.behaviour.seed,
        };
        Ok(Some(output::write_frames(&args.output, &pending, workers, &mut source, done)?))
    }

    /// Encodes every frame of the folder into `video`, with `audio` (a WAV and its duration).
    pub fn encode_video(&self, audio: Option<(&Path, f64)>, video: &Path) -> Result<()> {
        let m = &self.manifest;
        output::encode_video(&self.args.output, m.fps, m.frame_count, audio, video)
            .with_context(|| format!("writing {}", video.display()))
    }
}

/// The sequence's frames: the track at frame i / fps, manipulated, on the scene.
struct Frames<'a> {
    gpu: &'a Gpu,
    scene: &'a mut Scene,
    track: &'a FactorTrack,
    manipulate: &'a Manipulations,
    fps: f64,
    args: &'a SequenceArgs,
    canvas: Canvas,
    overlay: Option<&'a OverlayKind>,
    saccades: &'a [Saccade],
    seed: u64,
}

impl FrameSource for Frames<'_> {
    type Pending = PendingFrame;

    fn submit(&mut self, frame: usize) -> Result<PendingFrame, GpuError> {
        let mut values = self.track.values_at(frame as f64 / self.fps);
        self.manipulate.apply(&mut values);
        let values: Vec<f32> = values.iter().map(|&v| v as f32).collect();
        let t = frame as f64 / self.fps;
        self.scene.channels = self.track.channels_at(t);
        if !self.saccades.is_empty() {
            self.scene.channels.gaze_offset = behaviour::gaze_offset(self.saccades, self.seed, t);
        }
        self.scene.submit(self.gpu, &values, self.args.frame.view, self.canvas, self.overlay)
    }

    fn finish(&mut self, pending: PendingFrame) -> Result<image::RgbaImage, GpuError> {
        self.scene.renderer.finish(self.gpu, pending)
    }
}

/// The most frames one sequence holds (a day at 100 frames/s): its manifest lists every frame time.
const MAX_FRAMES: f64 = 8_640_000.0;

/// `frames` rounded, refused beyond [`MAX_FRAMES`] (a key at 1e9 s would ask for billions).
pub(super) fn frame_count(frames: f64, what: &str) -> Result<usize> {
    if !(frames.is_finite() && frames <= MAX_FRAMES) {
        bail!(
            "{what} would last {} frames; a sequence holds at most {MAX_FRAMES} (check the track's last key, --duration and --fps)",
            facefactor::numbers::readable(frames.round())
        );
    }
    Ok(frames.round() as usize)
}

fn frame_range(frames: Option<(usize, Option<usize>)>, count: usize) -> Result<Range<usize>> {
    let (start, end) = frames.unwrap_or((0, None));
    if start >= count {
        let asked = end.map_or(String::new(), |e| e.to_string());
        bail!("--frames {start}..{asked}: the sequence has {count} frames (0..{count})");
    }
    Ok(start..end.unwrap_or(count).min(count))
}

/// Rate and time left on a terminal; nothing when the output goes to a file or a pipe.
fn progress_bar(len: usize) -> indicatif::ProgressBar {
    if !(std::io::stdout().is_terminal() && std::io::stderr().is_terminal()) {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len as u64);
    let style = indicatif::ProgressStyle::with_template(
        "{bar:40} {pos}/{len} frames  {per_sec}  {elapsed} elapsed, {eta} left",
    )
    .expect("a valid template");
    bar.set_style(style);
    bar
}
