//! `facefactor learn-speech` and `facefactor speak`: a speaker's speech model from labelled takes,
//! and any labelled utterance said with it as a track (and as marker positions).

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;

use facefactor::builtin;
use facefactor::fsutil::write_atomically;
use facefactor::model::FactorModel;
use facefactor::output::{self, SpeechSource, sha256_hex};
use facefactor::speech::{self, FaceModelRef, PhoneSet, SpeechModel, UnknownLabels, Voice, inventory, orient};

use super::inputs::{audio_duration, file_source, load_model, read_recording};
use super::paths::{OutFile, Take};

/// How phone labels are read: shared by `learn-speech`, `speak` and `sequence --labels`.
#[derive(Args, Debug, Clone, Default)]
pub struct PhoneLabelArgs {
    /// The TextGrid interval tier with the phones [default: "phones" or "phone", else the first].
    #[arg(long, value_name = "NAME")]
    pub tier: Option<String>,
    /// How the labels spell phones.
    #[arg(long, value_enum, default_value_t = PhoneSet::Auto)]
    pub phoneset: PhoneSet,
    /// A label no phone set knows: `refuse` (the error names it and its times), `nearest` (the
    /// same label in another set, else its letters alone, else its longest known beginning,
    /// else silence; each named in a warning), or `map:LABEL=PHONE,…` (ARPAbet, e.g. map:dx=D,q=T).
    #[arg(long, default_value = "refuse", value_name = "refuse|nearest|map:L=P,…", value_parser = UnknownLabels::parse)]
    pub unknown: UnknownLabels,
}

impl PhoneLabelArgs {
    fn read(&self, labels: &Path) -> Result<(PhoneSet, Vec<speech::TimedPhone>)> {
        let read = speech::read_phones(labels, self.tier.as_deref(), self.phoneset, &self.unknown)?;
        for note in &read.notes {
            eprintln!("note: {note}");
        }
        for warning in &read.warnings {
            eprintln!("warning: {warning}");
        }
        Ok((read.set, read.phones))
    }
}

#[derive(Args, Debug)]
pub struct LearnSpeechArgs {
    /// A take: its face model (from `fit`), its recording and its phone labels. Repeat for more
    /// takes, of one speaker or several (each scored with its own model, pooled in σ units).
    #[arg(long = "take", required = true, value_name = "MODEL,RECORDING,LABELS")]
    pub takes: Vec<Take>,
    #[command(flatten)]
    pub phones: PhoneLabelArgs,
    /// Frame rate in Hz, for recordings in CSV without a time column.
    #[arg(long, value_name = "HZ")]
    pub rate: Option<f64>,
    /// Fit every phone again drawn toward what its phonological features predict, with this
    /// weight (frames' worth of squared error): phones with few tokens stay near the prediction.
    /// 0 (the default) fits the takes alone; on HPRC with each speaker held out it did best
    /// (docs/guide/speech.md).
    #[arg(long, value_name = "FRAMES", default_value_t = speech::learn::SHRINK_FRAMES, value_parser = non_negative)]
    pub shrink: f64,
    /// The speech model (JSON).
    #[arg(short, long, value_name = "SPEECH.json")]
    pub output: OutFile,
}

/// How to say labels: shared by `speak` and `sequence --labels`.
#[derive(Args, Debug, Clone)]
pub struct VoiceArgs {
    #[command(flatten)]
    pub phones: PhoneLabelArgs,
    /// Exaggerate the motion around the rest pose: `1.3` (every factor), `f4=1.5` (one factor),
    /// `UW=1.5` (one phone's targets); comma-separated or repeated, gains multiply.
    #[arg(long, value_name = "GAIN|NAME=GAIN,...")]
    pub exaggerate: Vec<String>,
    /// The face lags the audio by this many milliseconds (negative: it leads). Frame times stay
    /// i / fps; the motion moves.
    #[arg(long, value_name = "MS", default_value_t = 0.0, allow_hyphen_values = true)]
    pub av_offset: f64,
    /// Speaking rate: 0.8 says the labels 25 % slower (times divided by it); not with --audio;
    /// with --voice, the voice's pace (1 = eSpeak's 175 words a minute).
    #[arg(long, default_value_t = 1.0)]
    pub rate: f64,
}

#[derive(Args, Debug)]
pub struct SpeakArgs {
    /// The speech model (from `learn-speech`); without one, the built-in synthetic speaker's.
    pub speech: Option<PathBuf>,
    /// The phone labels to say: .TextGrid, .lab or .csv (start,end,label); or give the words said
    /// in --audio with --text or --transcript.
    #[arg(long, required_unless_present_any = ["text", "transcript"])]
    pub labels: Option<PathBuf>,
    #[command(flatten)]
    pub words: super::align::WordsArgs,
    #[command(flatten)]
    pub voice: VoiceArgs,
    /// A WAV recording of the utterance: the track lasts as long as it (with --voice, the
    /// voice's sound does).
    #[arg(long)]
    pub audio: Option<PathBuf>,
    /// Frames per second of the track.
    #[arg(long, default_value_t = 100.0)]
    pub fps: f64,
    /// The face model the track drives [default: the first the speech model was learned with].
    #[arg(long, value_name = "MODEL.json")]
    pub model: Option<PathBuf>,
    /// Also write the model's markers as said: wide CSV (frame,time,NAME_x,…; model axes, mm).
    #[arg(long, value_name = "markers.csv")]
    pub markers: Option<OutFile>,
    /// The track: CSV of frame,time,f1,… (as `scores` writes; `sequence`, `view` and `export` read it).
    #[arg(short, long, value_name = "track.csv")]
    pub output: OutFile,
}

pub fn learn_speech(args: &LearnSpeechArgs) -> Result<()> {
    let takes: Vec<[&PathBuf; 3]> = args.takes.iter().map(|t| [&t.model, &t.recording, &t.labels]).collect();
    // Per face model: its file, the model, the file's SHA-256 and the takes scored with it.
    let mut models: Vec<(PathBuf, FactorModel, String, usize)> = Vec::new();
    let mut scored = Vec::new();
    let mut reference = None;
    for &[model_path, recording, labels] in &takes {
        let at = match models.iter().position(|m| &m.0 == model_path) {
            Some(i) => i,
            None => {
                let bytes = std::fs::read(model_path).with_context(|| format!("reading {}", model_path.display()))?;
                let text = facefactor::text::decode(&bytes)
                    .with_context(|| format!("{}: not a text file (a face model is JSON)", model_path.display()))?;
                let model = FactorModel::from_json(model_path, &text)?;
                if let Some((_, first, _, _)) = models.first()
                    && first.factors.len() != model.factors.len()
                {
                    bail!(
                        "{} has {} factors, {} has {}: a speech model pools takes of face models with the same number",
                        model_path.display(),
                        model.factors.len(),
                        models[0].0.display(),
                        first.factors.len()
                    );
                }
                models.push((model_path.clone(), model, sha256_hex(&bytes), 0));
                models.len() - 1
            }
        };
        let model = &models[at].1;
        let reference = reference.get_or_insert_with(|| orient::signature(model));
        let set = read_recording(recording, &facefactor::mocap::ReadOptions { rate_hz: args.rate })?;
        let (set_used, phones) = args.phones.read(labels)?;
        let take = speech::score_take(model, reference, &set, &phones)
            .with_context(|| format!("scoring {} with {}", recording.display(), model_path.display()))?;
        let end = take.times.last().copied().unwrap_or(0.0);
        let label_end = phones.iter().map(|p| p.1).fold(0.0, f64::max);
        if label_end > end + 0.05 {
            eprintln!(
                "warning: {} runs to {label_end:.3} s, {} to {end:.3} s: labels past the recording are not learned from",
                labels.display(),
                recording.display()
            );
        }
        eprintln!(
            "{}: {} phones ({set_used:?}), {} scored frames",
            recording.display(),
            phones.len(),
            take.times.len()
        );
        models[at].3 += 1;
        scored.push(take);
    }
    let options = speech::learn::LearnOptions { shrink_frames: args.shrink };
    let learned = speech::learn::learn_with(&scored, &options).context("learning the speech model")?;
    let face_models = models
        .iter()
        .map(|(path, _, sha256, takes)| FaceModelRef {
            path: Some(relative_to_folder_of(path, &args.output).display().to_string()),
            sha256: sha256.clone(),
            takes: *takes,
        })
        .collect();
    let first = &models[0].1;
    let names = first.factors.iter().map(|f| f.name.clone()).collect();
    let reference = reference.expect("at least one take");
    let model = SpeechModel::from_learned(&learned, names, face_models, reference, scored.len());
    model.save(&args.output)?;
    print_summary(&model);
    eprintln!("speech model written to {}", args.output.display());
    Ok(())
}

fn print_summary(model: &SpeechModel) {
    let learned = model.phones.iter().filter(|p| p.origin == speech::Origin::Learned).count();
    println!(
        "{} takes, {} frames; {learned} of {} phones learned, the others predicted from their features; coarticulation exponent c = {}",
        model.fit.takes,
        model.fit.frames,
        model.phones.len(),
        model.coarticulation.shape.exponent
    );
    println!("| factor | r on the takes | RMS (σ) |\n|---|---|---|");
    for (k, name) in model.factors.iter().enumerate() {
        println!("| {name} | {:.3} | {:.3} |", model.fit.r[k], model.fit.rms[k]);
    }
}

/// The speech model and the face model it says things for: the files given, or the built-ins.
/// `path` as seen from the folder of `file`, so that a speech model finds its face model however
/// the folder holding both is moved or entered (absolute where no relative path leads there).
fn relative_to_folder_of(path: &Path, file: &Path) -> PathBuf {
    let folder = file.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let (Ok(target), Ok(base)) = (std::fs::canonicalize(path), std::fs::canonicalize(folder)) else {
        return path.to_path_buf();
    };
    let (t, b): (Vec<_>, Vec<_>) = (target.components().collect(), base.components().collect());
    let common = t.iter().zip(&b).take_while(|(x, y)| x == y).count();
    if common == 0 {
        return target;
    }
    let mut relative = PathBuf::new();
    for _ in common..b.len() {
        relative.push("..");
    }
    relative.extend(&t[common..]);
    relative
}

/// The face model a speech model was learned with: its recorded path taken from the speech
/// model's own folder (or, for files written before that, from the working folder), its content
/// checked against the recorded SHA-256.
fn learned_face_model(speech_path: &Path, face: &FaceModelRef) -> Result<Option<PathBuf>> {
    let Some(recorded) = face.path.as_deref().map(PathBuf::from) else { return Ok(None) };
    let folder = speech_path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let beside = folder.join(&recorded);
    let path =
        if beside.is_file() || recorded.is_absolute() || !recorded.is_file() { beside } else { recorded.clone() };
    let bytes = std::fs::read(&path).with_context(|| {
        format!(
            "{} was learned with the face model {} (looked for at {}); give the face model with --model",
            speech_path.display(),
            recorded.display(),
            path.display()
        )
    })?;
    if sha256_hex(&bytes) != face.sha256 {
        bail!(
            "{}: this is not the face model {} was learned with (its SHA-256 differs: another or an edited model); give it with --model to say the speech with it anyway",
            path.display(),
            speech_path.display()
        );
    }
    Ok(Some(path))
}

pub fn load(
    speech_path: Option<&Path>,
    face_path: Option<&Path>,
) -> Result<(SpeechModel, FactorModel, Option<PathBuf>)> {
    match speech_path {
        Some(p) => {
            let speech = SpeechModel::load(p)?;
            let face_path = match (face_path, speech.face_models.first()) {
                (Some(f), _) => Some(f.to_path_buf()),
                (None, Some(learned)) => learned_face_model(p, learned)?,
                (None, None) => None,
            };
            let face = load_model(face_path.as_deref()).with_context(|| {
                format!("loading the face model {} learned with (give another with --model)", p.display())
            })?;
            Ok((speech, face, face_path))
        }
        None => {
            let builtin_face = load_model(None)?;
            let speech = builtin_speech(&builtin_face)?;
            let face = match face_path {
                Some(f) => FactorModel::load(f)?,
                None => builtin_face,
            };
            Ok((speech, face, face_path.map(Path::to_path_buf)))
        }
    }
}

/// The built-in speech model, learned once per process.
fn builtin_speech(builtin_face: &FactorModel) -> Result<SpeechModel> {
    static LEARNED: std::sync::OnceLock<SpeechModel> = std::sync::OnceLock::new();
    super::inputs::once_per_process(&LEARNED, || Ok(builtin::speech_model(builtin_face)?))
}

impl VoiceArgs {
    /// The voice, its gains checked against the speech model's factors and the inventory.
    pub fn voice(&self, speech: &SpeechModel) -> Result<Voice> {
        if !(self.rate.is_finite() && self.rate > 0.0) {
            bail!(
                "--rate {}: must be a positive number (1 = as labelled, 0.8 = slower)",
                facefactor::numbers::readable(self.rate)
            );
        }
        if !self.av_offset.is_finite() {
            bail!("--av-offset {}: must be a number of milliseconds", facefactor::numbers::readable(self.av_offset));
        }
        let mut voice = Voice { rate: self.rate, av_offset_s: self.av_offset / 1000.0, ..Voice::default() };
        for item in self.exaggerate.iter().flat_map(|e| e.split(',')).map(str::trim).filter(|e| !e.is_empty()) {
            let number = |v: &str| -> Result<f64> {
                v.trim().parse::<f64>().ok().filter(|g| g.is_finite() && g.abs() <= MAX_GAIN).with_context(|| {
                    format!("--exaggerate '{item}': '{v}' is not a gain from -{MAX_GAIN} to {MAX_GAIN} (e.g. 1.3)")
                })
            };
            match item.split_once('=') {
                None => voice.exaggerate *= number(item)?,
                Some((name, gain)) => {
                    let (name, gain) = (name.trim(), number(gain)?);
                    if speech.factors.iter().any(|f| f == name) {
                        voice.factor_gain.push((name.to_string(), gain));
                    } else if let Some(p) = inventory().phones.iter().find(|p| p.symbol.eq_ignore_ascii_case(name)) {
                        voice.phone_gain.push((p.symbol.clone(), gain));
                    } else {
                        bail!(
                            "--exaggerate '{item}': '{name}' is neither a factor ({}) nor a phone of the inventory (ARPAbet, e.g. UW)",
                            speech.factors.join(", ")
                        );
                    }
                }
            }
        }
        Ok(voice)
    }
}

impl VoiceArgs {
    /// These settings as the labels are said: a voice has spoken them at the rate asked already,
    /// so they are said at its own pace.
    pub fn as_said(&self, labels: &super::align::LabelsToSay) -> VoiceArgs {
        let rate = if labels.voiced.is_some() { 1.0 } else { self.rate };
        VoiceArgs { rate, ..self.clone() }
    }
}

/// The largest exaggeration: ten times the speaker's own excursions is already a caricature.
const MAX_GAIN: f64 = 10.0;

/// An utterance said: the phone set the labels were read in, its length, the voice, and the
/// factors at `times`.
pub struct Said {
    pub phoneset: PhoneSet,
    pub end_s: f64,
    pub voice: Voice,
    pub times: Vec<f64>,
    pub values: Vec<Vec<f64>>,
    /// The lower lip's contact with the upper teeth at each time (`labiodental`, 0 … 1).
    pub contact: Vec<f64>,
}

impl Said {
    /// The track as CSV (`frame,time,f1,…,labiodental`: the face's factor names, then the
    /// lip's contact with the teeth).
    pub fn csv(&self, face: &FactorModel) -> String {
        let names: Vec<&str> = face.factors.iter().map(|f| f.name.as_str()).collect();
        let mut out = format!("frame,time,{},labiodental\n", names.join(","));
        for (i, ((t, v), c)) in self.times.iter().zip(&self.values).zip(&self.contact).enumerate() {
            out.push_str(&format!("{i},{t:.6}"));
            for x in v {
                out.push_str(&format!(",{x:.6}"));
            }
            out.push_str(&format!(",{c:.4}\n"));
        }
        out
    }
}

/// Says `labels`: `times(end)` gives the instants for the utterance's length `end` (the labels'
/// at the voice's rate, or the audio's).
pub fn say(
    speech: &SpeechModel,
    face: &FactorModel,
    labels: &Path,
    voice_args: &VoiceArgs,
    audio: Option<&Path>,
    times: impl FnOnce(f64) -> Result<Vec<f64>>,
) -> Result<Said> {
    let voice = voice_args.voice(speech)?;
    if audio.is_some() && voice.rate != 1.0 {
        bail!(
            "--rate changes the labels' timing, so the audio would no longer match them: leave out --audio or --rate"
        );
    }
    if face.factors.len() != speech.factors.len() {
        bail!(
            "the face model has {} factors, the speech model {}: say with a face model like those it was learned with",
            face.factors.len(),
            speech.factors.len()
        );
    }
    let (phoneset, phones) = voice_args.phones.read(labels)?;
    let label_end = SpeechModel::duration(&phones, voice.rate);
    let end_s = match audio {
        Some(a) => {
            let d = audio_duration(a)?;
            if label_end > d + 0.05 {
                eprintln!(
                    "warning: the labels run to {label_end:.3} s, the audio {} to {d:.3} s: the track is cut at the audio's end",
                    a.display()
                );
            }
            if label_end < 0.5 * d {
                eprintln!(
                    "warning: the labels end at {label_end:.3} s, the audio {} lasts {d:.3} s: are the labels in another time unit?",
                    a.display()
                );
            }
            d
        }
        None => label_end,
    };
    if voice.av_offset_s.abs() >= end_s.max(1e-3) {
        bail!(
            "--av-offset {} ms: more than the utterance lasts ({end_s:.3} s): the face would not move with the sound",
            facefactor::numbers::readable(voice.av_offset_s * 1000.0)
        );
    }
    let unmatched = orient::unmatched(&orient::signature(face), &speech.reference);
    if !unmatched.is_empty() {
        bail!(
            "the face model shares no marker coordinate with the speech model's in {}: their signs cannot be matched; say with a face model fitted on the same markers",
            unmatched.iter().map(|k| format!("f{}", k + 1)).collect::<Vec<_>>().join(", ")
        );
    }
    let times = times(end_s)?;
    let values = speech.say(face, &phones, &voice, end_s, &times);
    if let Some((i, _)) = values.iter().enumerate().find(|(_, v)| v.iter().any(|x| !x.is_finite() || x.abs() > 1e6)) {
        bail!(
            "the track said is not a finite pose at {:.3} s (a factor beyond 10⁶ σ): check --exaggerate and the speech model's parameters",
            times[i]
        );
    }
    let contact = facefactor::speech::contact::labiodental(&phones, &voice, &times);
    Ok(Said { phoneset, end_s, voice, times, values, contact })
}

/// Instants i / fps from 0 to `end` inclusive.
pub fn frame_times(fps: f64, end: f64) -> Result<Vec<f64>> {
    if !(fps.is_finite() && fps > 0.0) {
        bail!("--fps {}: must be a positive number", facefactor::numbers::readable(fps));
    }
    let count = (end * fps + 1e-9).floor() + 1.0;
    if !(count.is_finite() && count <= 1e8) {
        bail!(
            "{} s at {} frames/s is too long a track",
            facefactor::numbers::readable(end),
            facefactor::numbers::readable(fps)
        );
    }
    Ok((0..count as usize).map(|i| i as f64 / fps).collect())
}

pub fn speak(args: &SpeakArgs) -> Result<()> {
    let (speech, face, face_path) = load(args.speech.as_deref(), args.model.as_deref())?;
    let labels =
        super::align::labels_to_say(args.labels.as_deref(), &args.words, args.audio.as_deref(), args.voice.rate)?;
    let voice_args = args.voice.as_said(&labels);
    let audio = labels.audio(args.audio.as_deref());
    let said = say(&speech, &face, &labels.path, &voice_args, audio, |end| frame_times(args.fps, end))?;
    let (voice, times) = (&said.voice, &said.times);
    let csv = said.csv(&face);
    write_atomically(&args.output, |w| w.write_all(csv.as_bytes()))
        .with_context(|| format!("writing {}", args.output.display()))?;
    if let Some(path) = &args.markers {
        write_atomically(path, |w| write_markers(w, &face, times, &said.values))
            .with_context(|| format!("writing {}", path.display()))?;
        eprintln!(
            "markers of {} written to {}",
            face_path.map_or("the built-in model".into(), |p| p.display().to_string()),
            path.display()
        );
    }
    let mut notes = Vec::new();
    if voice.av_offset_s != 0.0 {
        notes.push(format!(
            "the face {} the audio by {:.0} ms",
            if voice.av_offset_s > 0.0 { "lags" } else { "leads" },
            voice.av_offset_s.abs() * 1000.0
        ));
    }
    if voice.rate != 1.0 || (labels.voiced.is_some() && args.voice.rate != 1.0) {
        notes.push(format!("rate {}", args.voice.rate));
    }
    eprintln!(
        "{} frames ({:.2} s at {} frames/s, phones read as {:?}{}) written to {}",
        times.len(),
        said.end_s,
        args.fps,
        said.phoneset,
        notes.iter().map(|n| format!("; {n}")).collect::<String>(),
        args.output.display()
    );
    Ok(())
}

/// Wide CSV of the model's markers: `frame,time,NAME_x,NAME_y,NAME_z,…` (the axes the model has).
fn write_markers(w: &mut dyn Write, face: &FactorModel, times: &[f64], values: &[Vec<f64>]) -> std::io::Result<()> {
    let axis = ["x", "y", "z"];
    write!(w, "frame,time")?;
    for v in &face.variables {
        write!(w, ",{}_{}", v.marker, axis[v.axis])?;
    }
    writeln!(w)?;
    for (i, (t, v)) in times.iter().zip(values).enumerate() {
        write!(w, "{i},{t:.6}")?;
        for x in face.synthesize(v) {
            write!(w, ",{x:.4}")?;
        }
        writeln!(w)?;
    }
    Ok(())
}

/// What the manifest records of a said track.
pub fn speech_source(
    speech_path: Option<&Path>,
    speech: &SpeechModel,
    labels: &Path,
    phoneset: PhoneSet,
    voice: Voice,
) -> Result<SpeechSource> {
    let model = match speech_path {
        Some(p) => file_source(p)?,
        None => output::Provenance { path: None, sha256: sha256_hex(&serde_json::to_vec(speech)?) },
    };
    Ok(SpeechSource { model, labels: file_source(labels)?, phoneset, voice, aligned: None })
}

/// A finite number ≥ 0 (`--shrink`).
fn non_negative(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!("`{text}` is not a number ≥ 0")),
    }
}
