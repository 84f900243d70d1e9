//! `facefactor align`: a recording and its words → words and phones with times, as labels that
//! `speak`, `sequence --labels` and `learn-speech` read.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;

use facefactor::align;
use facefactor::anim::{Interval, to_textgrid_tiers};
use facefactor::fsutil::write_atomically;

use super::paths::OutFile;

#[derive(Args, Debug)]
pub struct AlignArgs {
    /// The recording: WAV of any rate, mono or stereo, 8 to 32-bit PCM or float (anything ffmpeg
    /// reads).
    pub audio: PathBuf,
    /// The words said, e.g. "The birch canoe slid on the smooth planks" (numbers spelled out).
    #[arg(long, required_unless_present = "transcript", conflicts_with = "transcript")]
    pub text: Option<String>,
    /// A text file holding the words said.
    #[arg(long, value_name = "FILE")]
    pub transcript: Option<PathBuf>,
    /// The labels: `.TextGrid` (a `words` and a `phones` tier, as the Montreal Forced Aligner
    /// writes them), `.csv` (the phones: start,end,label in seconds) or `.lab` (the phones,
    /// `start end label` in seconds).
    #[arg(short, long, value_name = "LABELS")]
    pub output: OutFile,
}

/// The words said in an `--audio` recording, aligned offline instead of reading `--labels`.
#[derive(Args, Debug, Clone, Default)]
pub struct WordsArgs {
    /// The words said in the --audio recording, e.g. "The birch canoe slid on the smooth planks":
    /// aligned offline, as `align` does, instead of reading --labels; or the words --voice says.
    #[arg(long, conflicts_with_all = ["transcript", "labels"], help_heading = "Speech from the sound")]
    pub text: Option<String>,
    /// A text file holding the words said in the --audio recording (or that --voice says).
    #[arg(long, value_name = "FILE", conflicts_with = "labels", help_heading = "Speech from the sound")]
    pub transcript: Option<PathBuf>,
    /// Also write the aligned labels here (.TextGrid, .csv or .lab), to check or reuse them.
    #[arg(long, value_name = "LABELS", help_heading = "Speech from the sound")]
    pub labels_out: Option<OutFile>,
    /// Say the words with a synthetic voice instead of a recording: `espeak` (eSpeak NG, US
    /// English) or `espeak:VOICE` (e.g. `espeak:en-gb`, `espeak:en-us+f3`). The phone times are
    /// the voice's own, so sound and face agree to the sample; --rate sets its pace.
    #[arg(long, value_name = "espeak[:VOICE]", conflicts_with_all = ["audio", "labels"], help_heading = "Words alone: a voice")]
    pub voice: Option<String>,
    /// The voice's pitch, 0 to 99 (eSpeak's; 50 is its own).
    #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u32).range(0..=99), requires = "voice", help_heading = "Words alone: a voice")]
    pub pitch: u32,
    /// Write the voice's sound here (16-bit WAV).
    #[arg(long, value_name = "WAV", requires = "voice", help_heading = "Words alone: a voice")]
    pub audio_out: Option<OutFile>,
}

/// Labels to say, as given, as aligned, or as a voice said them.
pub struct LabelsToSay {
    pub path: PathBuf,
    /// The words and the aligner (or voice), where the labels were aligned or voiced.
    pub aligned: Option<facefactor::output::AlignedFrom>,
    /// Whether `path` is a file the user named (not a temporary one).
    pub named: bool,
    /// The voice's sound, where a voice said the words (at the rate asked: say it at rate 1),
    /// and whether the user named the file.
    pub voiced: Option<(PathBuf, bool)>,
    _scratch: Option<tempfile::TempDir>,
}

impl LabelsToSay {
    /// The audio the utterance lasts as long as: the voice's, else the recording given.
    pub fn audio<'a>(&'a self, recording: Option<&'a Path>) -> Option<&'a Path> {
        self.voiced.as_ref().map(|(p, _)| p.as_path()).or(recording)
    }
}

/// The labels to say: the file given, the recording aligned with its words, or the words said by
/// `--voice` at `rate`; written to `--labels-out` (and `--audio-out`) or to temporary files (kept
/// as long as the returned value).
pub fn labels_to_say(labels: Option<&Path>, words: &WordsArgs, audio: Option<&Path>, rate: f64) -> Result<LabelsToSay> {
    if let Some(labels) = labels {
        if words.labels_out.is_some() {
            bail!("--labels-out writes aligned labels: it goes with --text or --transcript, not --labels");
        }
        return Ok(LabelsToSay {
            path: labels.to_path_buf(),
            aligned: None,
            named: true,
            voiced: None,
            _scratch: None,
        });
    }
    if let Some(voice) = &words.voice {
        return voiced(voice, words, rate);
    }
    let audio = audio.context(
        "--text and --transcript align the --audio recording: give it, or say the words with --voice espeak",
    )?;
    if let Some(out) = &words.labels_out {
        check_labels_path(out)?;
    }
    let text = transcript(words.text.as_deref(), words.transcript.as_deref())?;
    let said = align::transcript_words(&text)?;
    let alignment = aligned(audio, &said)?;
    note_guessed(&alignment);
    check_fit(&alignment, audio)?;
    let (path, scratch) = labels_path(words)?;
    write_alignment(&alignment, &path)?;
    eprintln!(
        "aligned {} words of {} (PocketSphinx 5, US English){}",
        alignment.word_intervals().len(),
        audio.display(),
        words.labels_out.as_ref().map_or(String::new(), |o| format!(", labels written to {}", o.display()))
    );
    let aligned = facefactor::output::AlignedFrom { words: said.join(" "), aligner: alignment.aligner.clone() };
    Ok(LabelsToSay { path, aligned: Some(aligned), named: scratch.is_none(), voiced: None, _scratch: scratch })
}

/// `--labels-out`, or a file in a new temporary folder.
fn labels_path(words: &WordsArgs) -> Result<(PathBuf, Option<tempfile::TempDir>)> {
    Ok(match &words.labels_out {
        Some(out) => (out.to_path_buf(), None),
        None => {
            let scratch = tempfile::tempdir()?;
            (scratch.path().join("aligned.TextGrid"), Some(scratch))
        }
    })
}

/// The words said by the voice `spec` (`espeak[:VOICE]`) at `rate` times its own pace: its sound
/// and its phones, written out as labels and WAV.
fn voiced(spec: &str, words: &WordsArgs, rate: f64) -> Result<LabelsToSay> {
    let voice = match spec.split_once(':') {
        None if spec == "espeak" => facefactor::espeak::VoiceSettings::default().voice,
        Some(("espeak", name)) if !name.trim().is_empty() => name.trim().to_string(),
        _ => bail!("--voice {spec}: the voice is `espeak` or `espeak:VOICE` (e.g. espeak:en-gb)"),
    };
    if !(rate.is_finite() && (0.2..=5.0).contains(&rate)) {
        bail!("--rate {}: the voice speaks from 0.2 to 5 times its own pace", facefactor::numbers::readable(rate));
    }
    if let Some(out) = &words.labels_out {
        check_labels_path(out)?;
    }
    let text = transcript(words.text.as_deref(), words.transcript.as_deref())
        .context("--voice says words: give them with --text or --transcript")?;
    let settings = facefactor::espeak::VoiceSettings {
        voice,
        words_per_minute: (facefactor::espeak::DEFAULT_WPM as f64 * rate).round() as u32,
        pitch: words.pitch,
    };
    let spoken = facefactor::espeak::say(&text, &settings)?;
    let (path, scratch) = labels_path(words)?;
    write_labels(&path, &spoken.words, &spoken.phones, &[], spoken.duration_s())?;
    let (wav, named, scratch) = match &words.audio_out {
        Some(out) => (out.to_path_buf(), true, scratch),
        None => {
            let dir = match scratch {
                Some(dir) => dir,
                None => tempfile::tempdir()?,
            };
            (dir.path().join("voice.wav"), false, Some(dir))
        }
    };
    let bytes = spoken.wav();
    write_atomically(&wav, |w| w.write_all(&bytes)).with_context(|| format!("writing {}", wav.display()))?;
    let labels_named = words.labels_out.is_some();
    eprintln!(
        "said {} words in {:.2} s ({}, voice {}, {} words/min, pitch {}){}{}",
        spoken.words.len(),
        spoken.duration_s(),
        spoken.engine,
        settings.voice,
        settings.words_per_minute,
        settings.pitch,
        if named { format!(", sound written to {}", wav.display()) } else { String::new() },
        words.labels_out.as_ref().map_or(String::new(), |o| format!(", labels written to {}", o.display()))
    );
    let aligned = facefactor::output::AlignedFrom {
        words: spoken.words.iter().map(|w| w.label.as_str()).collect::<Vec<_>>().join(" "),
        aligner: format!(
            "{}, voice {}, {} words/min, pitch {}",
            spoken.engine, settings.voice, settings.words_per_minute, settings.pitch
        ),
    };
    Ok(LabelsToSay { path, aligned: Some(aligned), named: labels_named, voiced: Some((wav, named)), _scratch: scratch })
}

/// `audio` aligned with `words`, with a progress bar on a terminal while a long recording is.
fn aligned(audio: &Path, words: &[String]) -> Result<align::Alignment> {
    let terminal = std::io::stderr().is_terminal();
    let bar = indicatif::ProgressBar::hidden();
    let alignment = align::align_with_progress(audio, words, &mut |done, total| {
        if terminal && bar.is_hidden() {
            bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "aligning {bar:40} {pos}/{len} s of audio  {elapsed} elapsed, {eta} left",
                )
                .expect("a valid template"),
            );
        }
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    });
    bar.finish_and_clear();
    Ok(alignment?)
}

/// Names the words the aligner's dictionary lacked, with the pronunciation they were given.
fn note_guessed(alignment: &align::Alignment) {
    if !alignment.guessed.is_empty() {
        let words: Vec<String> = alignment.guessed.iter().map(|(w, p)| format!("{w} ({})", p.join(" "))).collect();
        eprintln!("note: not in the dictionary, pronounced by eSpeak NG's letter-to-sound rules: {}", words.join(", "));
    }
}

/// Warns of the words that aligned badly, naming them with their times and fits; refuses an
/// alignment where most did (the words are not what the recording says).
fn check_fit(alignment: &align::Alignment, audio: &Path) -> Result<()> {
    let poor = alignment.poorly_aligned();
    if poor.is_empty() {
        return Ok(());
    }
    let named: Vec<String> = poor
        .iter()
        .map(|w| {
            let what =
                if w.is_silence() { "speech where the words have none".to_string() } else { format!("`{}`", w.word) };
            format!("{what} at {:.2}–{:.2} s (fit {:.1})", w.start_s, w.end_s, w.fit)
        })
        .collect();
    let words = alignment.words.iter().filter(|w| !w.is_silence()).count();
    let poor_words = poor.iter().filter(|w| !w.is_silence()).count();
    if 2 * poor_words > words {
        bail!(
            "{}: {poor_words} of the {words} words aligned badly ({}): the words do not seem to be what the recording says",
            audio.display(),
            named.join(", ")
        );
    }
    eprintln!(
        "warning: {}: aligned badly (a word not said, or one missing from the words?): {}",
        audio.display(),
        named.join("; ")
    );
    Ok(())
}

/// Refuses a labels path of a format `write_labels` cannot write, before any work.
fn check_labels_path(path: &Path) -> Result<()> {
    let ext = path.extension().map(|e| e.to_string_lossy().to_lowercase()).unwrap_or_default();
    if !matches!(ext.as_str(), "textgrid" | "csv" | "lab") {
        bail!("{}: the labels end in .TextGrid, .csv or .lab", path.display());
    }
    Ok(())
}

/// The words said: `--text` as given, or the `--transcript` file's.
fn transcript(text: Option<&str>, file: Option<&Path>) -> Result<String> {
    match (text, file) {
        (Some(text), _) => Ok(text.to_string()),
        (None, Some(path)) => facefactor::text::read(path).with_context(|| format!("reading {}", path.display())),
        (None, None) => bail!("give the words with --text or --transcript"),
    }
}

/// The alignment as labels (see [`write_labels`]), each word's fit beside it in the TextGrid
/// (see `align::AlignedWord::fit`).
fn write_alignment(alignment: &align::Alignment, path: &Path) -> Result<()> {
    let fits: Vec<Interval> = alignment
        .words
        .iter()
        .filter(|w| !w.is_silence())
        .map(|w| Interval { start_s: w.start_s, end_s: w.end_s, label: format!("{:.2}", w.fit) })
        .collect();
    write_labels(path, &alignment.word_intervals(), &alignment.phone_intervals(), &[("fit", &fits)], alignment.end_s())
}

/// Words and phones as labels, by the extension of `path`: a TextGrid with `words` and `phones`
/// tiers (and `more`), or the phones as CSV or `.lab` (seconds); [`check_labels_path`] has refused
/// any other.
fn write_labels(
    path: &Path,
    words: &[Interval],
    phones: &[Interval],
    more: &[(&str, &[Interval])],
    end_s: f64,
) -> Result<()> {
    let ext = path.extension().map(|e| e.to_string_lossy().to_lowercase()).unwrap_or_default();
    let body = match ext.as_str() {
        "textgrid" => {
            let spoken: Vec<Interval> = phones.iter().filter(|p| p.label != "sil").cloned().collect();
            let mut tiers = vec![("words", words), ("phones", spoken.as_slice())];
            tiers.extend_from_slice(more);
            to_textgrid_tiers(&tiers, end_s)
        }
        "csv" => {
            let rows: String =
                phones.iter().map(|p| format!("{:.6},{:.6},{}\n", p.start_s, p.end_s, p.label)).collect();
            format!("start,end,label\n{rows}")
        }
        _ => phones.iter().map(|p| format!("{:.6} {:.6} {}\n", p.start_s, p.end_s, p.label)).collect(),
    };
    write_atomically(path, |w| w.write_all(body.as_bytes())).with_context(|| format!("writing {}", path.display()))
}

pub fn run(args: &AlignArgs) -> Result<()> {
    check_labels_path(&args.output)?;
    let text = transcript(args.text.as_deref(), args.transcript.as_deref())?;
    let words = align::transcript_words(&text)?;
    let alignment = aligned(&args.audio, &words)?;
    note_guessed(&alignment);
    if alignment.word_intervals().is_empty() {
        bail!("{}: the aligner found none of the words in the recording", args.audio.display());
    }
    eprintln!("{:<16} {:>8} {:>8} {:>6}", "word", "start s", "end s", "fit");
    for w in &alignment.words {
        let poor = if w.fit < align::POOR_FIT { "  ← poor" } else { "" };
        if !w.is_silence() || !poor.is_empty() {
            eprintln!("{:<16} {:>8.2} {:>8.2} {:>6.1}{poor}", w.word, w.start_s, w.end_s, w.fit);
        }
    }
    check_fit(&alignment, &args.audio)?;
    write_alignment(&alignment, &args.output)?;
    eprintln!(
        "{} words, {} phones aligned by PocketSphinx 5 (US English) in {}, written to {}",
        alignment.word_intervals().len(),
        alignment.phone_intervals().iter().filter(|p| p.label != "sil").count(),
        args.audio.display(),
        args.output.display()
    );
    Ok(())
}
