//! `facefactor align`: a recording and its words → words and phones with times, as labels that
//! `speak`, `sequence --labels` and `learn-speech` read.

use std::path::PathBuf;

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

pub fn run(args: &AlignArgs) -> Result<()> {
    let ext = args.output.extension().map(|e| e.to_string_lossy().to_lowercase()).unwrap_or_default();
    if !matches!(ext.as_str(), "textgrid" | "csv" | "lab") {
        bail!("{}: the labels end in .TextGrid, .csv or .lab", args.output.display());
    }
    let text = match (&args.text, &args.transcript) {
        (Some(text), _) => text.clone(),
        (None, Some(path)) => facefactor::text::read(path).with_context(|| format!("reading {}", path.display()))?,
        (None, None) => bail!("give the words with --text or --transcript"),
    };
    let words = align::transcript_words(&text)?;
    let alignment = align::align(&args.audio, &words)?;
    if alignment.word_intervals().is_empty() {
        bail!("{}: the aligner found none of the words in the recording", args.audio.display());
    }
    let phones = alignment.phone_intervals();
    let body = match ext.as_str() {
        "textgrid" => {
            let words = alignment.word_intervals();
            let phones: Vec<Interval> = phones.into_iter().filter(|p| p.label != "sil").collect();
            to_textgrid_tiers(&[("words", &words), ("phones", &phones)], alignment.end_s())
        }
        "csv" => {
            let rows: String =
                phones.iter().map(|p| format!("{:.6},{:.6},{}\n", p.start_s, p.end_s, p.label)).collect();
            format!("start,end,label\n{rows}")
        }
        _ => phones.iter().map(|p| format!("{:.6} {:.6} {}\n", p.start_s, p.end_s, p.label)).collect(),
    };
    write_atomically(&args.output, |w| w.write_all(body.as_bytes()))
        .with_context(|| format!("writing {}", args.output.display()))?;
    eprintln!("{:<16} {:>8} {:>8} {:>14}", "word", "start s", "end s", "score / frame");
    for w in alignment.words.iter().filter(|w| w.word != "<sil>") {
        eprintln!("{:<16} {:>8.2} {:>8.2} {:>14.1}", w.word, w.start_s, w.end_s, w.score_per_frame);
    }
    eprintln!(
        "{} words, {} phones aligned by PocketSphinx 5 (US English) in {}, written to {}",
        alignment.word_intervals().len(),
        alignment.phone_intervals().iter().filter(|p| p.label != "sil").count(),
        args.audio.display(),
        args.output.display()
    );
    Ok(())
}
