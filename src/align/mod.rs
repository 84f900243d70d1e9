//! Speech from the sound, its first step: a recording and its words in, the words and their
//! phones with times out, as phone labels that `speech` says unchanged (alignment is a stage
//! before speech, not inside it).
//!
//! PocketSphinx 5 does the acoustic work: its US-English acoustic model and CMUdict ship inside
//! the `pocketsphinx` wheel from PyPI (nothing is fetched at run time), and it aligns at word and
//! phone level; measured on HPRC's read sentences it puts about 80 % of the human phone boundaries
//! within 25 ms (`tests/suite/align.rs`). It runs as a helper process (`helper.py`, embedded
//! here) under a Python that has the wheel (`scripts/setup` makes one); ffmpeg turns any WAV
//! (any rate, stereo, 8 to 32-bit or float) into the 16 kHz mono 16-bit samples it takes. A word
//! CMUdict lacks is pronounced by eSpeak NG's letter-to-sound rules ([`crate::espeak`]) and named
//! in [`Alignment::guessed`]. Another language would bring its own acoustic model and dictionary to the same helper, and a
//! phone table to `speech::phoneset`.

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use serde::Deserialize;

use crate::anim::Interval;

/// The helper, written to a temporary folder and run there.
const HELPER: &str = include_str!("helper.py");
/// PocketSphinx's frame rate.
const FRAMES_PER_S: f64 = 100.0;
/// Where `scripts/setup` puts the aligner's Python (below the user's data folder).
const VENV: &str = "facefactor/align-venv";

#[derive(Debug, thiserror::Error)]
pub enum AlignError {
    #[error("the transcript holds no words")]
    NoWords,
    #[error(
        "the transcript's `{0}` is not a word to align: spell numbers and symbols out as words (e.g. \"forty two\")"
    )]
    NotAWord(String),
    #[error(
        "the aligner's dictionary lacks {}, and eSpeak NG (which would pronounce them) is not installed or could not: install libespeak-ng1 (scripts/setup), or spell them as they are said in known words",
        .0.join(", ")
    )]
    Unknown(Vec<String>),
    #[error(
        "no Python with PocketSphinx 5 found (looked for $FACEFACTOR_PYTHON, {venv}, and python3 on PATH): run scripts/setup, or `pip install pocketsphinx==5.1.1` and set FACEFACTOR_PYTHON"
    )]
    NoAligner { venv: String },
    #[error("ffmpeg could not read {}: {message}", path.display())]
    Audio { path: PathBuf, message: String },
    #[error("the aligner failed: {0}")]
    Helper(String),
    #[error(
        "the words cannot be said in this recording: the aligner found no way through it (is a word missing or extra, or is it another recording?)"
    )]
    NoFit,
    #[error("{0}")]
    Io(#[from] std::io::Error),
}

/// One word as aligned, with its phones.
#[derive(Clone, Debug, PartialEq)]
pub struct AlignedWord {
    pub word: String,
    pub start_s: f64,
    pub end_s: f64,
    /// How well the audio fits the word: the mean per-frame log-likelihood ratio of its phones
    /// against the best phones of a free phone loop over the same frames (PocketSphinx's scaled
    /// units, ×1000). 0 fits as well as free recognition; below [`POOR_FIT`] the word is
    /// probably not what was said there.
    pub fit: f64,
    pub phones: Vec<Interval>,
}

/// A recording's words and phones in time order, silences included (as `sil`).
#[derive(Clone, Debug, PartialEq)]
pub struct Alignment {
    pub words: Vec<AlignedWord>,
    /// The aligner and its version, e.g. "PocketSphinx 5.1.1, US English".
    pub aligner: String,
    /// The words its dictionary lacked, with the phones eSpeak NG's letter-to-sound rules gave
    /// them.
    pub guessed: Vec<(String, Vec<String>)>,
}

impl AlignedWord {
    /// Whether the aligner put a silence here rather than a word.
    pub fn is_silence(&self) -> bool {
        self.word == SILENCE
    }
}

impl Alignment {
    /// The words' intervals, silences left out (a TextGrid's empty intervals).
    pub fn word_intervals(&self) -> Vec<Interval> {
        self.words
            .iter()
            .filter(|w| !w.is_silence())
            .map(|w| Interval { start_s: w.start_s, end_s: w.end_s, label: w.word.clone() })
            .collect()
    }

    /// The phones' intervals, the silences as `sil` (ARPAbet, without stress digits).
    pub fn phone_intervals(&self) -> Vec<Interval> {
        self.words.iter().flat_map(|w| w.phones.iter().cloned()).collect()
    }

    /// The end of the last interval.
    pub fn end_s(&self) -> f64 {
        self.words.last().map_or(0.0, |w| w.end_s)
    }
}

/// The fit below which a word aligned badly. On HPRC's three sentences every word said fits at
/// −1.3 or above; words swapped for others fit at −2.6 and below (docs/guide/speech.md).
pub const POOR_FIT: f64 = -2.0;

impl Alignment {
    /// The words that aligned badly (fit below [`POOR_FIT`]), and the silences of 50 ms or more
    /// that fit badly: speech where the transcript has no word (one missing from it).
    pub fn poorly_aligned(&self) -> Vec<&AlignedWord> {
        self.words.iter().filter(|w| w.fit < POOR_FIT && (!w.is_silence() || w.end_s - w.start_s >= 0.05)).collect()
    }
}

/// How the helper names a silence.
const SILENCE: &str = "<sil>";

/// The words of `text` as the dictionary spells them: lower case, punctuation dropped, curly
/// apostrophes straightened, hyphens splitting words. A token holding digits or other symbols is
/// refused (the dictionary has no entry for "42" or "U.S.": it must be spelled as said).
pub fn transcript_words(text: &str) -> Result<Vec<String>, AlignError> {
    let mut words = Vec::new();
    for token in text.split(|c: char| c.is_whitespace() || c == '-' || c == '—' || c == '–') {
        let token = token.replace(['’', '‘'], "'");
        let token = token.trim_matches(|c: char| !c.is_alphanumeric() && c != '\'');
        let token = token.trim_matches('\'');
        if token.is_empty() {
            continue;
        }
        if !token.chars().all(|c| c.is_alphabetic() || c == '\'') {
            return Err(AlignError::NotAWord(token.to_string()));
        }
        words.push(token.to_lowercase());
    }
    if words.is_empty() {
        return Err(AlignError::NoWords);
    }
    Ok(words)
}

/// The Python that runs the helper: `$FACEFACTOR_PYTHON`, the virtual environment
/// `scripts/setup` makes, or `python3` on PATH, the first that imports `pocketsphinx`.
pub fn aligner_python() -> Result<PathBuf, AlignError> {
    let data = std::env::var_os("XDG_DATA_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/share")));
    let venv = data.map(|d| d.join(VENV).join("bin/python"));
    let candidates: Vec<PathBuf> = std::env::var_os("FACEFACTOR_PYTHON")
        .map(PathBuf::from)
        .into_iter()
        .chain(venv.clone())
        .chain([PathBuf::from("python3")])
        .collect();
    for python in candidates {
        let imports = Command::new(&python).args(["-c", "import pocketsphinx"]).output();
        if imports.is_ok_and(|o| o.status.success()) {
            return Ok(python);
        }
    }
    Err(AlignError::NoAligner {
        venv: venv.map_or_else(|| format!("~/.local/share/{VENV}"), |v| v.display().to_string()),
    })
}

#[derive(Deserialize)]
struct HelperOutput {
    #[serde(default)]
    words: Vec<HelperWord>,
    #[serde(default)]
    unknown: Vec<String>,
    #[serde(default)]
    aligner: String,
    #[serde(default)]
    failed: bool,
}

#[derive(Deserialize)]
struct HelperWord {
    word: String,
    start: i64,
    frames: i64,
    fit: f64,
    phones: Vec<HelperPhone>,
}

#[derive(Deserialize)]
struct HelperPhone {
    phone: String,
    start: i64,
    frames: i64,
}

/// Aligns `words` (see [`transcript_words`]) to the recording at `audio`.
pub fn align(audio: &Path, words: &[String]) -> Result<Alignment, AlignError> {
    align_with_progress(audio, words, &mut |_, _| {})
}

/// [`align`], telling `progress(done, total)` in seconds of audio as each chunk of a long
/// recording is aligned (a recording longer than 45 s is aligned in chunks of 15 to 30 s, two at
/// a time, since the aligner's search grows faster than the audio).
pub fn align_with_progress(
    audio: &Path,
    words: &[String],
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Alignment, AlignError> {
    if words.is_empty() {
        return Err(AlignError::NoWords);
    }
    let python = aligner_python()?;
    let scratch = tempfile::tempdir()?;
    let raw = scratch.path().join("audio.raw");
    let decoded = Command::new("ffmpeg")
        .args(["-hide_banner", "-loglevel", "error", "-nostdin", "-y", "-i"])
        .arg(audio)
        .args(["-ac", "1", "-ar", "16000", "-f", "s16le", "-acodec", "pcm_s16le"])
        .arg(&raw)
        .output()
        .map_err(|e| AlignError::Audio { path: audio.into(), message: format!("ffmpeg: {e} (install ffmpeg)") })?;
    if !decoded.status.success() {
        let message = String::from_utf8_lossy(&decoded.stderr).trim().to_string();
        return Err(AlignError::Audio { path: audio.into(), message });
    }
    if std::fs::metadata(&raw)?.len() < 2 {
        return Err(AlignError::Audio { path: audio.into(), message: "it holds no samples".into() });
    }
    let helper = scratch.path().join("facefactor_align.py");
    std::fs::write(&helper, HELPER)?;
    let words_file = scratch.path().join("words.txt");
    std::fs::write(&words_file, words.join(" "))?;
    let mut run = |pronunciations: Option<&Path>| -> Result<HelperOutput, AlignError> {
        let mut child = Command::new(&python)
            .arg(&helper)
            .arg(&raw)
            .arg(&words_file)
            .args(pronunciations)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()?;
        let mut stdout = child.stdout.take().expect("piped");
        let reader = std::thread::spawn(move || {
            let mut out = Vec::new();
            stdout.read_to_end(&mut out).map(|_| out)
        });
        // Progress lines ("progress DONE TOTAL", seconds) as they come; the rest is the error's text.
        let mut errors = String::new();
        for line in BufReader::new(child.stderr.take().expect("piped")).lines() {
            let line = line?;
            let counts: Vec<usize> = line
                .strip_prefix("progress ")
                .map_or(Vec::new(), |rest| rest.split_whitespace().filter_map(|n| n.parse().ok()).collect());
            match counts[..] {
                [done, total] => progress(done, total),
                _ => errors.push_str(&format!("{line}\n")),
            }
        }
        let out = reader.join().map_err(|_| AlignError::Helper("its output could not be read".into()))??;
        if !child.wait()?.success() {
            return Err(AlignError::Helper(errors.trim().to_string()));
        }
        serde_json::from_slice(&out).map_err(|e| AlignError::Helper(format!("its output: {e}")))
    };
    let mut parsed = run(None)?;
    // Words the dictionary lacks: pronounced by eSpeak NG's letter-to-sound rules, then aligned.
    let mut guessed = Vec::new();
    if !parsed.unknown.is_empty() {
        guessed = pronounce(&parsed.unknown)?;
        let file = scratch.path().join("pronunciations.txt");
        std::fs::write(&file, guessed.iter().map(|(w, p)| format!("{w} {}\n", p.join(" "))).collect::<String>())?;
        parsed = run(Some(&file))?;
        if !parsed.unknown.is_empty() {
            return Err(AlignError::Unknown(parsed.unknown));
        }
    }
    if parsed.failed {
        return Err(AlignError::NoFit);
    }
    let seconds = |frames: i64| frames as f64 / FRAMES_PER_S;
    let aligner = parsed.aligner;
    let words = parsed
        .words
        .into_iter()
        .map(|w| AlignedWord {
            start_s: seconds(w.start),
            end_s: seconds(w.start + w.frames),
            fit: w.fit,
            phones: w
                .phones
                .into_iter()
                .map(|p| Interval {
                    start_s: seconds(p.start),
                    end_s: seconds(p.start + p.frames),
                    label: phone_label(&p.phone),
                })
                .collect(),
            word: dictionary_word(&w.word).to_string(),
        })
        .collect();
    Ok(Alignment { words, aligner, guessed })
}

/// Each word's phones as eSpeak NG's letter-to-sound rules say it (US English); without eSpeak,
/// the words are refused as unknown.
fn pronounce(words: &[String]) -> Result<Vec<(String, Vec<String>)>, AlignError> {
    let voice = crate::espeak::VoiceSettings::default();
    words
        .iter()
        .map(|word| {
            let spoken = crate::espeak::say(word, &voice).map_err(|_| AlignError::Unknown(words.to_vec()))?;
            let phones: Vec<String> = spoken.phones.into_iter().map(|p| p.label).filter(|l| l != "sil").collect();
            if phones.is_empty() {
                return Err(AlignError::Unknown(words.to_vec()));
            }
            Ok((word.clone(), phones))
        })
        .collect()
}

/// A word without the dictionary's pronunciation variant (`the(2)` is `the`).
fn dictionary_word(name: &str) -> &str {
    match name.rsplit_once('(') {
        Some((word, variant))
            if variant.ends_with(')') && variant[..variant.len() - 1].chars().all(|c| c.is_ascii_digit()) =>
        {
            word
        }
        _ => name,
    }
}

/// PocketSphinx's phone names as facefactor's ARPAbet reads them: silence and noise as `sil`.
fn phone_label(name: &str) -> String {
    if name == "SIL" || name.starts_with('+') { "sil".into() } else { name.to_string() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transcripts_become_dictionary_words() {
        let words = transcript_words("The birch canoe — slid on the “smooth” planks. Don’t re-use it!").unwrap();
        assert_eq!(
            words,
            ["the", "birch", "canoe", "slid", "on", "the", "smooth", "planks", "don't", "re", "use", "it"]
        );
        assert!(matches!(transcript_words(" .,;! "), Err(AlignError::NoWords)));
        assert!(matches!(transcript_words("pay 42 now"), Err(AlignError::NotAWord(w)) if w == "42"));
        assert!(matches!(transcript_words("the U.S. flag"), Err(AlignError::NotAWord(w)) if w == "U.S"));
    }
}
