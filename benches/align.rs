//! `cargo bench --bench align`: how fast and how well a long recording aligns.
//!
//! HPRC's three read sentences (F01, M01, M04), each after the other until the recording lasts
//! ten minutes, with the words said: aligned as `facefactor align` does, the time it takes, and
//! every word's aligned onset against the human labels' onset there (the sentences' own
//! `.words.csv`, shifted to where each sentence starts).

use std::path::PathBuf;
use std::time::Instant;

use facefactor::align;

#[path = "../tests/suite/long_recording.rs"]
mod long_recording;
use long_recording::long_recording;

fn main() {
    let hprc = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/hprc-ema");
    if !hprc.is_dir() {
        eprintln!("SKIPPED: ../shared/data/hprc-ema is absent");
        return;
    }
    let minutes: f64 = std::env::var("ALIGN_MINUTES").ok().and_then(|m| m.parse().ok()).unwrap_or(10.0);
    let dir = tempfile::tempdir().expect("a scratch folder");
    let (wav, words, truth) = long_recording(&hprc, minutes * 60.0, dir.path());
    eprintln!("{:.1} min of HPRC's sentences in turn, {} words", minutes, words.len());

    let started = Instant::now();
    let alignment = align::align(&wav, &words).expect("the recording aligns");
    let seconds = started.elapsed().as_secs_f64();
    let found: Vec<f64> = alignment.word_intervals().iter().map(|w| w.start_s).collect();
    assert_eq!(found.len(), truth.len(), "every word aligned");
    let mut off: Vec<f64> = found.iter().zip(&truth).map(|(a, b)| (a - b).abs()).collect();
    off.sort_by(f64::total_cmp);
    let share = |ms: f64| 100.0 * off.iter().filter(|&&d| d <= ms / 1000.0).count() as f64 / off.len() as f64;
    println!("aligned {:.1} min in {seconds:.1} s ({:.1}× real time)", minutes, minutes * 60.0 / seconds);
    println!(
        "word onsets against the human labels: median {:.1} ms; within 20 ms {:.0} %, 25 ms {:.0} %, 50 ms {:.0} %; largest {:.0} ms",
        1000.0 * off[off.len() / 2],
        share(20.0),
        share(25.0),
        share(50.0),
        1000.0 * off[off.len() - 1]
    );
}
