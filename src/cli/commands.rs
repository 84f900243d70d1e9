//! The subcommands: read, prepare, fit, write; all messages for people go to stderr, so that
//! `--json` leaves exactly one JSON object on stdout.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use facefactor::fsutil::write_atomically;
use facefactor::mocap::{self, ReadOptions};
use facefactor::model::{self, FactorModel};
use facefactor::prep;
use facefactor::synth;
use facefactor::{anim, figures, phones as phonetics};

use super::inputs::read_recording;
use super::{FitArgs, PhonesArgs, SynthArgs};

pub fn fit(args: &FitArgs) -> Result<()> {
    let raw = read_recording(&args.input, &args.read_options())?;
    let axis_map = args.axis_map()?;
    let set = match &axis_map {
        Some(map) => map.apply(&raw).context("applying --axes")?,
        None => raw,
    };
    let config = args.fit_config(set.axes_present)?;
    let context = || format!("preparing {}", args.input.display());
    let resolved = args.prep_config().resolve(&set).with_context(context)?;
    if let Some(spread) = resolved.reference_spread()
        && spread < 0.05
    {
        eprintln!(
            "warning: the reference markers {} lie nearly on a line (spread {spread:.3}): the head's rotation about it is poorly determined; add a marker off the line",
            resolved.reference.join(", ")
        );
    }
    let prepared = prep::prepare(set, &resolved).with_context(context)?;
    let mut model = model::fit(&prepared, &resolved, axis_map, &config)
        .with_context(|| format!("fitting {}", args.input.display()))?;
    if let Some((upper, lower)) = args.lip_markers(&model.markers)? {
        model.lip_closure = model::lips::closure(&model, &prepared, &upper, &lower);
        match &model.lip_closure {
            Some(c) => eprintln!(
                "lips {upper}–{lower}: {:.1} mm apart in the mean posture, meeting at {:.1} mm (the mesh takes that posture)",
                c.mean_mm, c.contact_mm
            ),
            None if args.lips.is_some() => {
                bail!("--lips {upper},{lower}: the two markers need all three axes and factors that move them apart")
            }
            None => {}
        }
    }
    if args.reference.is_empty() && !args.no_align {
        eprintln!("note: no --reference markers given: head motion is not removed (use --no-align to say so)");
    }
    // A model no command could open again (a constant coordinate under --metric covariance gives
    // a guide of variance 0) is not written.
    if let Err((field, message)) = model.check() {
        bail!("{}: the fitted model is unusable ({field}: {message}); exclude constant markers", args.input.display());
    }
    for f in &model.factors {
        if let Some(lambda) = f.eigenvalue
            && lambda < 1e-9 * model.total_variance
        {
            eprintln!(
                "warning: {} explains nothing (eigenvalue {lambda:.1e}): the {} used frames span fewer directions; use fewer --pca",
                f.name, model.report.frames_used
            );
        }
    }
    if let Some(out) = &args.output {
        model.save(out)?;
        eprintln!("model written to {}", out.display());
    }
    print_report(&model.report, args.json)
}

fn print_report(report: &model::FitReport, json: bool) -> Result<()> {
    if json {
        println!("{}", serde_json::to_string(&report.to_json())?);
    } else {
        print!("{report}");
    }
    Ok(())
}

pub fn report(path: &Path, json: bool) -> Result<()> {
    let model = FactorModel::load(path)?;
    print_report(&model.report, json)
}

pub fn scores(model_path: &Path, input: &Path, output: &Path, rate: Option<f64>) -> Result<()> {
    let scored = scores_csv(model_path, input, rate)?;
    write_atomically(output, |w| w.write_all(scored.csv.as_bytes()))
        .with_context(|| format!("writing {}", output.display()))?;
    eprintln!(
        "{} frames scored, {} skipped (unaligned or too many markers missing); written to {}",
        scored.frames,
        scored.skipped,
        output.display()
    );
    Ok(())
}

/// A recording's factor scores as a track CSV (frame,time,f1,...).
pub struct Scored {
    pub csv: String,
    pub frames: usize,
    pub skipped: usize,
}

/// Scores the recording at `input` with the model at `model_path` (prepared as the model was).
pub fn scores_csv(model_path: &Path, input: &Path, rate: Option<f64>) -> Result<Scored> {
    use std::fmt::Write as _;
    let model = FactorModel::load(model_path)?;
    let set = read_recording(input, &ReadOptions { rate_hz: rate })?;
    let prepared =
        model::prepare_like(&model, &set).with_context(|| format!("preparing {} as the model was", input.display()))?;
    let (frames, values) =
        model::score_prepared(&model, &prepared).with_context(|| format!("scoring {}", input.display()))?;
    // The head motion the alignment removed, as the head channels beside the factors.
    let with_head = !prepared.head.is_empty();
    let mut csv = String::from("frame,time");
    for f in &model.factors {
        write!(csv, ",{}", f.name).expect("a string takes it");
    }
    if with_head {
        for name in anim::channels::HEAD_CHANNELS {
            write!(csv, ",{name}").expect("a string takes it");
        }
    }
    csv.push('\n');
    for (i, &frame) in frames.iter().enumerate() {
        write!(csv, "{frame},{:.6}", prepared.markers.time_s(frame)).expect("a string takes it");
        for k in 0..values.ncols() {
            write!(csv, ",{:.6}", values[(i, k)]).expect("a string takes it");
        }
        // A scored frame was aligned, so its pose is known (rest would stand in were it not).
        if let Some(pose) = prepared.head.get(frame).copied().flatten() {
            for value in anim::channels::head_channels(pose.rotation, pose.shift_mm) {
                write!(csv, ",{value:.4}").expect("a string takes it");
            }
        } else if with_head {
            csv.push_str(",0,0,0,0,0,0");
        }
        csv.push('\n');
    }
    Ok(Scored { csv, frames: frames.len(), skipped: prepared.markers.frames() - frames.len() })
}

pub fn figures(model_path: &Path, input: &Path, dir: &Path, rate: Option<f64>) -> Result<()> {
    let model = FactorModel::load(model_path)?;
    let set = read_recording(input, &ReadOptions { rate_hz: rate })?;
    let prepared =
        model::prepare_like(&model, &set).with_context(|| format!("preparing {} as the model was", input.display()))?;
    let written = figures::write_all(&model, &prepared, dir)
        .with_context(|| format!("drawing figures into {}", dir.display()))?;
    eprintln!("{} files written to {}", written.len(), dir.display());
    for w in written {
        eprintln!("  {}", w.display());
    }
    Ok(())
}

pub fn phones(args: &PhonesArgs) -> Result<()> {
    if args.inputs.len() != args.labels.len() {
        bail!(
            "{} recordings but {} label files: give one label file per recording, in the same order",
            args.inputs.len(),
            args.labels.len()
        );
    }
    let model = FactorModel::load(&args.model)?;
    let mut tokens = Vec::new();
    for (input, labels) in args.inputs.iter().zip(&args.labels) {
        let set = read_recording(input, &ReadOptions { rate_hz: args.rate })?;
        let prepared = model::prepare_like(&model, &set)
            .with_context(|| format!("preparing {} as the model was", input.display()))?;
        let (times, rows) =
            model::scored_rows(&model, &prepared).with_context(|| format!("scoring {}", input.display()))?;
        let file = anim::read_label_file(labels, args.tier.as_deref())?;
        for note in &file.notes {
            eprintln!("note: {note}");
        }
        let intervals = file.intervals;
        let (first, last) = (times.first().copied().unwrap_or(0.0), times.last().copied().unwrap_or(0.0));
        let outside = intervals.iter().filter(|i| i.end_s < first || i.start_s > last).count();
        if outside > 0 {
            eprintln!(
                "warning: {outside} of {} labels in {} lie outside the scored frames of {} ({first:.3}–{last:.3} s): they get no statistics",
                intervals.len(),
                labels.display(),
                input.display()
            );
        }
        tokens.extend(phonetics::tokens(&intervals, &times, &rows, prepared.markers.rate_hz));
    }
    let names: Vec<String> = model.factors.iter().map(|f| f.name.clone()).collect();
    let stats = phonetics::summarize(&tokens, names.len());
    std::fs::create_dir_all(&args.output).with_context(|| format!("creating {}", args.output.display()))?;
    let csv = args.output.join("phones.csv");
    write_atomically(&csv, |w| w.write_all(phonetics::to_csv(&stats, &names).as_bytes()))
        .with_context(|| format!("writing {}", csv.display()))?;
    let mut written = vec![csv];
    let jaw = model.factors.iter().position(|f| f.kind == model::FactorKind::Jaw);
    let lips: Vec<usize> =
        (0..model.factors.len()).filter(|&k| model.factors[k].kind == model::FactorKind::Principal).collect();
    let mut planes = Vec::new();
    if lips.len() >= 2 {
        planes.push(("phones_lips", "Phones in the lip plane", lips[0], lips[1]));
    }
    if let (Some(j), Some(&l)) = (jaw, lips.first()) {
        planes.push(("phones_jaw_lips", "Phones in the jaw–lip plane", j, l));
    }
    for (file, title, a, b) in planes {
        let points = stats
            .iter()
            .filter(|s| s.count > 0)
            .map(|s| figures::PhonePoint {
                label: s.label.clone(),
                mean: [s.midpoint_mean[a], s.midpoint_mean[b]],
                sd: [s.midpoint_sd[a], s.midpoint_sd[b]],
            })
            .collect();
        let title = format!("{title}: {} vs {} at phone midpoints", names[a], names[b]);
        let chart = figures::phone_plane(file, &title, [names[a].clone(), names[b].clone()], points);
        written.extend(figures::write_figure(&chart, &args.output).with_context(|| format!("drawing {file}"))?);
    }
    eprintln!(
        "{} phones from {} tokens; {} files written to {}",
        stats.len(),
        tokens.len(),
        written.len(),
        args.output.display()
    );
    Ok(())
}

/// `synth --speech N`: labelled takes, random strings first, then the sentences.
/// The most takes `synth --speech` writes (each a few seconds of C3D and its labels).
const MAX_TAKES: usize = 1000;
/// The longest synthetic recording: an hour at 120 Hz.
const MAX_FRAMES: usize = 432_000;
/// More noise than the face moves is no recording.
const MAX_NOISE_MM: f64 = 20.0;

fn check_noise(noise_mm: f64) -> Result<()> {
    if !(noise_mm.is_finite() && (0.0..=MAX_NOISE_MM).contains(&noise_mm)) {
        bail!(
            "--noise-mm {}: must be 0 to {MAX_NOISE_MM} mm (the lips move about 10 mm)",
            facefactor::numbers::readable(noise_mm)
        );
    }
    Ok(())
}

fn synth_speech(args: &SynthArgs, takes: usize) -> Result<()> {
    check_noise(args.noise_mm)?;
    if takes == 0 || takes > MAX_TAKES {
        bail!(
            "--speech {takes}: give 1 to {MAX_TAKES} takes (each about {} kB; {takes} would write about {})",
            TAKE_BYTES / 1000,
            facefactor::numbers::bytes_text(takes as f64 * TAKE_BYTES as f64)
        );
    }
    let stems: Vec<String> = (0..takes).map(|i| format!("take{:02}", i + 1)).collect();
    let names: Vec<String> = stems.iter().flat_map(|s| [format!("{s}.c3d"), format!("{s}.TextGrid")]).collect();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let mut folder = facefactor::output::OwnedFolder::open(&args.output, &names, args.force)?;
    // The first sentence is kept back: the demo says it unheard.
    let sentences = &synth::SENTENCES[1..];
    let random = takes.saturating_sub(sentences.len()).max(takes.min(1));
    for (i, stem) in stems.iter().enumerate() {
        let config = synth::SpeakerConfig {
            seed: args.seed + i as u64,
            noise_mm: args.noise_mm,
            capture_artifacts: !args.clean,
            ..Default::default()
        };
        let sentence = (i >= random).then(|| sentences[(i - random) % sentences.len()]);
        let phones: Option<Vec<String>> = sentence.map(|s| s.1.split_whitespace().map(str::to_string).collect());
        let take = synth::speech_take(&config, phones.as_deref());
        let (c3d, grid_name) = (format!("{stem}.c3d"), format!("{stem}.TextGrid"));
        let (recording, labels) = (folder.path(&c3d), folder.path(&grid_name));
        mocap::write(&recording, &take.recording.observed)?;
        folder.wrote(&c3d)?;
        let end = take.labels.last().map_or(0.0, |l| l.end_s);
        let grid = anim::to_textgrid(&take.labels, "phones", end);
        write_atomically(&labels, |w| w.write_all(grid.as_bytes()))
            .with_context(|| format!("writing {}", labels.display()))?;
        folder.wrote(&grid_name)?;
        let said = sentence.map_or_else(|| "random phones".to_string(), |s| format!("\"{}\"", s.0));
        eprintln!("{}: {} phones, {end:.2} s ({said})", recording.display(), take.labels.len());
    }
    Ok(())
}

/// About what one take of `synth --speech` writes (C3D and TextGrid; measured on the defaults).
const TAKE_BYTES: usize = 200_000;

pub fn synth(args: &SynthArgs) -> Result<()> {
    if let Some(takes) = args.speech {
        return synth_speech(args, takes);
    }
    if args.frames > MAX_FRAMES {
        bail!(
            "--frames {}: at most {MAX_FRAMES} (an hour at 120 Hz); {} frames would take about {} of memory",
            args.frames,
            args.frames,
            facefactor::numbers::bytes_text(args.frames as f64 * FRAME_BYTES)
        );
    }
    if args.frames < 10 {
        bail!("--frames must be at least 10");
    }
    check_noise(args.noise_mm)?;
    let config = synth::SpeakerConfig {
        frames: args.frames,
        seed: args.seed,
        noise_mm: args.noise_mm,
        capture_artifacts: !args.clean,
        ..Default::default()
    };
    let recording = synth::generate(&config);
    mocap::write(&args.output, &recording.observed)?;
    eprintln!(
        "synthetic speaker: {} markers, {} frames at {} Hz, written to {}",
        recording.observed.markers(),
        args.frames,
        config.rate_hz,
        args.output.display()
    );
    if let Some(truth) = &args.truth {
        write_atomically(truth, |w| serde_json::to_writer(&mut *w, &recording.truth).map_err(std::io::Error::other))
            .with_context(|| format!("writing {}", truth.display()))?;
        eprintln!("ground truth written to {}", truth.display());
    }
    Ok(())
}

/// About what one frame of the synthetic speaker holds in memory (its markers, observed and
/// true, and the truth's gestures).
const FRAME_BYTES: f64 = 4_000.0;

/// The fit flags the built-in speaker needs, as a user would type them.
fn demo_fit_args(input: PathBuf, output: PathBuf) -> Vec<String> {
    let mut a = vec!["fit".to_string(), input.display().to_string(), "-o".into(), output.display().to_string()];
    a.extend(["--reference".into(), synth::REFERENCE.join(",")]);
    a.extend(["--exclude".into(), synth::NECK.join(",")]);
    a.extend(["--jaw".into(), synth::JAW_MARKER.into()]);
    a.extend(["--proxy-test".into(), synth::CHIN.join(",")]);
    a.extend(["--lips".into(), synth::LIPS.join(",")]);
    a
}

pub fn demo(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let recording = dir.join("speaker.c3d");
    let truth = dir.join("truth.json");
    let model_path = dir.join("model.json");
    synth(&SynthArgs {
        output: recording.clone().into(),
        speech: None,
        frames: 9000,
        seed: 1,
        truth: Some(truth.into()),
        noise_mm: 0.15,
        clean: false,
        force: false,
    })?;
    let argv = demo_fit_args(recording.clone(), model_path.clone());
    eprintln!("facefactor {}", argv.join(" "));
    let cli = <super::Cli as clap::Parser>::try_parse_from(std::iter::once("facefactor".to_string()).chain(argv))?;
    match cli.command {
        super::Command::Fit(args) => fit(&args)?,
        _ => unreachable!("the demo builds a fit command"),
    }
    let figures_dir = dir.join("figures");
    eprintln!("facefactor figures {} {} -o {}", model_path.display(), recording.display(), figures_dir.display());
    match figures(&model_path, &recording, &figures_dir, None) {
        // The model and its table stand without the pictures: say what is missing, do not fail.
        Err(e)
            if matches!(e.root_cause().downcast_ref::<figures::FigureError>(), Some(figures::FigureError::NoFont)) =>
        {
            eprintln!("warning: figures skipped: {e:#}");
        }
        other => other?,
    }
    let stills = dir.join("stills");
    skip_without_gpu("stills", super::face::factor_stills(&model_path, &stills))?;
    let scores_path = dir.join("scores.csv");
    scores(&model_path, &recording, &scores_path, None)?;
    skip_without_gpu("resynthesis", resynthesis(dir, &model_path, &scores_path))?;
    speech_demo(dir, &model_path)
}

/// The demo's speech: labelled takes of the speaker, a speech model learned from them, and a
/// sentence none of them holds said by the default head.
fn speech_demo(dir: &Path, model: &Path) -> Result<()> {
    let takes_dir = dir.join("takes");
    let count = 24;
    eprintln!("facefactor synth --speech {count} -o {}", takes_dir.display());
    synth(&SynthArgs {
        output: takes_dir.clone().into(),
        speech: Some(count),
        frames: 9000,
        seed: 1,
        truth: None,
        noise_mm: 0.15,
        clean: false,
        force: false,
    })?;
    let speech_path = dir.join("speech.json");
    let takes: Vec<super::paths::Take> = (1..=count)
        .map(|i| {
            let stem = takes_dir.join(format!("take{i:02}"));
            super::paths::Take {
                model: model.to_path_buf(),
                recording: stem.with_extension("c3d"),
                labels: stem.with_extension("TextGrid"),
            }
        })
        .collect();
    eprintln!(
        "facefactor learn-speech --take {},{},{} … ({count} takes) -o {}",
        takes[0].model.display(),
        takes[0].recording.display(),
        takes[0].labels.display(),
        speech_path.display()
    );
    super::speech::learn_speech(&super::speech::LearnSpeechArgs {
        takes,
        phones: Default::default(),
        rate: None,
        shrink: facefactor::speech::learn::SHRINK_FRAMES,
        output: speech_path.clone().into(),
    })?;
    // "The birch canoe slid on the smooth planks", timed as the speaker would say it.
    let (sentence, phones) = synth::SENTENCES[0];
    let phones: Vec<String> = phones.split_whitespace().map(str::to_string).collect();
    let unheard = synth::speech_take(&synth::SpeakerConfig { seed: 100, ..Default::default() }, Some(&phones));
    let labels = dir.join("unheard.TextGrid");
    let end = unheard.labels.last().map_or(0.0, |l| l.end_s);
    write_atomically(&labels, |w| w.write_all(anim::to_textgrid(&unheard.labels, "phones", end).as_bytes()))
        .with_context(|| format!("writing {}", labels.display()))?;
    let track = dir.join("unheard-track.csv");
    eprintln!(
        "facefactor speak {} --labels {} -o {}   # \"{sentence}\"",
        speech_path.display(),
        labels.display(),
        track.display()
    );
    super::speech::speak(&super::speech::SpeakArgs {
        speech: Some(speech_path),
        labels: Some(labels),
        words: Default::default(),
        voice: super::speech::VoiceArgs {
            phones: Default::default(),
            exaggerate: Vec::new(),
            av_offset: 0.0,
            rate: 1.0,
        },
        audio: None,
        fps: 100.0,
        model: None,
        markers: None,
        output: track.clone().into(),
    })?;
    let video = facefactor::output::ffmpeg_available().then(|| dir.join("unheard.mp4"));
    let args = demo_sequence(model, &track, &dir.join("unheard"), None, video.as_deref())?;
    skip_without_gpu("the said sentence", super::sequence::run(&args, &[]))
}

/// The demo's `sequence`: `track` on the built-in face at 640×360, the rest at its defaults.
fn demo_sequence(
    model: &Path,
    track: &Path,
    frames: &Path,
    duration_s: Option<f64>,
    video: Option<&Path>,
) -> Result<super::sequence::SequenceArgs> {
    let mut args = super::sequence::SequenceArgs::playing(track, frames)?;
    args.face.model = Some(model.to_path_buf());
    args.size = (640, 360);
    // A close-up: at 640 × 360 the head-and-shoulders shot leaves the mouth, which the demo
    // shows moving, some 30 pixels wide.
    args.frame.shot = facefactor::gpu::Shot::Face;
    args.duration = duration_s;
    args.video = video.map(|v| v.to_path_buf().into());
    let mut line = format!("facefactor sequence {} --track {}", model.display(), track.display());
    if let Some(d) = duration_s {
        line.push_str(&format!(" --duration {d}"));
    }
    line.push_str(&format!(" --shot face --size 640x360 -o {}", frames.display()));
    if let Some(v) = video {
        line.push_str(&format!(" --video {}", v.display()));
    }
    eprintln!("{line}");
    Ok(args)
}

/// The demo's stimuli: three seconds of the speaker resynthesised from its scores, as recorded and
/// with the jaw frozen (frames, and videos when ffmpeg is there).
fn resynthesis(dir: &Path, model: &Path, track: &Path) -> Result<()> {
    let video = facefactor::output::ffmpeg_available();
    let jaw = ["f1", "f2", "f3"].map(String::from).to_vec();
    let frozen = facefactor::anim::Manipulation::Freeze { factors: jaw, value: 0.0 };
    for (name, manipulations) in [("resynthesis", vec![]), ("resynthesis-jaw-frozen", vec![frozen])] {
        let movie = video.then(|| dir.join(format!("{name}.mp4")));
        let args = demo_sequence(model, track, &dir.join(name), Some(3.0), movie.as_deref())?;
        if !manipulations.is_empty() {
            eprintln!("  --freeze f1,f2,f3");
        }
        super::sequence::run(&args, &manipulations)?;
    }
    if !video {
        eprintln!("ffmpeg is not on PATH: frames only (install ffmpeg for the videos)");
    }
    Ok(())
}

/// Without any Vulkan the analysis still stands: say what was skipped and how to get it.
fn skip_without_gpu(what: &str, result: Result<()>) -> Result<()> {
    match result {
        Err(e)
            if matches!(
                e.root_cause().downcast_ref::<facefactor::gpu::GpuError>(),
                Some(facefactor::gpu::GpuError::NoAdapter)
            ) =>
        {
            eprintln!("warning: {what} skipped: {e:#}");
            Ok(())
        }
        other => other,
    }
}

/// Writes `shell`'s completion script for every command and flag to standard output.
pub fn completions(shell: clap_complete::Shell) -> Result<()> {
    let mut command = super::command();
    clap_complete::generate(shell, &mut command, "facefactor", &mut std::io::stdout());
    Ok(())
}

/// Writes the manual page of facefactor, or of its command `name`, to standard output.
pub fn man(name: Option<&str>) -> Result<()> {
    let command = super::command();
    let page = match name {
        None => clap_mangen::Man::new(command),
        Some(name) => {
            let names: Vec<&str> = command.get_subcommands().map(|s| s.get_name()).collect();
            let Some(sub) = command.find_subcommand(name) else {
                bail!("facefactor has no command `{name}` (it has {})", names.join(", "));
            };
            clap_mangen::Man::new(sub.clone()).title(format!("facefactor-{name}"))
        }
    };
    let mut out = Vec::new();
    page.render(&mut out).context("rendering the manual page")?;
    std::io::Write::write_all(&mut std::io::stdout(), &out).context("writing the manual page")?;
    Ok(())
}
