//! Forced alignment against human labels: on HPRC's three read sentences, every human phone
//! boundary's distance to the nearest aligned one, and every aligned boundary's distance to the
//! nearest human one (so that extra boundaries cost). For scale: spreading the known phones
//! evenly between the known speech onset and offset puts 68–72 % of the boundaries within 25 ms.

use std::path::Path;

use facefactor::align::{self, AlignError};
use facefactor::anim::{Interval, read_labels};

use crate::util::{facefactor, hprc_dir, ok, tempdir};

const IDS: [&str; 3] = ["F01_B01_S01_R01_N", "M01_B01_S01_R01_N", "M04_B02_S44_R01_N"];

/// The boundaries of the phones that are not silences.
fn boundaries(labels: &[Interval]) -> Vec<f64> {
    let silent = |l: &str| matches!(l.to_ascii_lowercase().as_str(), "sil" | "sp" | "spn" | "");
    let mut b: Vec<f64> = labels.iter().filter(|i| !silent(&i.label)).flat_map(|i| [i.start_s, i.end_s]).collect();
    b.sort_by(f64::total_cmp);
    b.dedup_by(|a, b| (*a - *b).abs() < 1e-6);
    b
}

/// Distances (s) from each of `from` to the nearest of `to`.
fn nearest(from: &[f64], to: &[f64]) -> Vec<f64> {
    from.iter().map(|a| to.iter().map(|b| (a - b).abs()).fold(f64::INFINITY, f64::min)).collect()
}

fn share_within(d: &[f64], ms: f64) -> f64 {
    d.iter().filter(|&&x| x <= ms / 1000.0 + 1e-9).count() as f64 / d.len() as f64
}

fn median(d: &[f64]) -> f64 {
    let mut v = d.to_vec();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn hprc_phone_boundaries_fall_within_25_ms_of_the_human_ones() {
    let Some(dir) = hprc_dir() else { return };
    let (mut human_to_aligned, mut aligned_to_human) = (Vec::new(), Vec::new());
    for id in IDS {
        let text = std::fs::read_to_string(dir.join(format!("{id}.txt"))).unwrap();
        let words = align::transcript_words(&text).unwrap();
        let alignment = align::align(&dir.join(format!("{id}.wav")), &words)
            .unwrap_or_else(|e| panic!("{id}: {e} (scripts/setup installs the aligner)"));
        assert_eq!(alignment.word_intervals().len(), words.len(), "{id}: every word aligned");
        let human = boundaries(&read_labels(&dir.join(format!("{id}.phones.csv")), None).unwrap());
        let aligned = boundaries(&alignment.phone_intervals());
        human_to_aligned.extend(nearest(&human, &aligned));
        aligned_to_human.extend(nearest(&aligned, &human));
    }
    for (name, d) in [("human → aligned", &human_to_aligned), ("aligned → human", &aligned_to_human)] {
        eprintln!(
            "{name}: {} boundaries, median {:.1} ms, within 20/25/50 ms: {:.1} / {:.1} / {:.1} %",
            d.len(),
            1000.0 * median(d),
            100.0 * share_within(d, 20.0),
            100.0 * share_within(d, 25.0),
            100.0 * share_within(d, 50.0)
        );
        assert!(share_within(d, 25.0) >= 0.75, "{name}: {:.3} within 25 ms", share_within(d, 25.0));
    }
}

#[test]
fn align_writes_labels_that_speak_says() {
    let Some(dir) = hprc_dir() else { return };
    let out = tempdir();
    let grid = out.path().join("f01.TextGrid");
    let wav = dir.join("F01_B01_S01_R01_N.wav");
    let run = facefactor(&[
        "align",
        wav.to_str().unwrap(),
        "--text",
        "The birch canoe slid on the smooth planks.",
        "-o",
        grid.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let words = read_labels(&grid, Some("words")).unwrap();
    let said: Vec<&str> = words.iter().map(|w| w.label.as_str()).collect();
    assert_eq!(said, ["the", "birch", "canoe", "slid", "on", "the", "smooth", "planks"]);
    let track = out.path().join("t.csv");
    let speak = facefactor(&[
        "speak",
        "--labels",
        grid.to_str().unwrap(),
        "--audio",
        wav.to_str().unwrap(),
        "-o",
        track.to_str().unwrap(),
    ]);
    assert!(speak.status.success(), "{}", String::from_utf8_lossy(&speak.stderr));
    for ext in ["csv", "lab"] {
        let labels = out.path().join(format!("f01.{ext}"));
        let run = facefactor(&[
            "align",
            wav.to_str().unwrap(),
            "--text",
            "the birch canoe slid on the smooth planks",
            "-o",
            labels.to_str().unwrap(),
        ]);
        assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
        let phones = read_labels(&labels, None).unwrap();
        assert_eq!(phones.iter().find(|p| p.label != "sil").map(|p| p.label.as_str()), Some("DH"), "{ext}");
    }
}

#[test]
fn words_the_aligner_cannot_say_are_refused_by_name() {
    let Some(dir) = hprc_dir() else { return };
    let wav = dir.join("F01_B01_S01_R01_N.wav");
    assert!(matches!(align::transcript_words("--- ..."), Err(AlignError::NoWords)));
    let out = tempdir();
    let grid = out.path().join("x.TextGrid");
    let run = facefactor(&["align", wav.to_str().unwrap(), "--text", "call 911", "-o", grid.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success() && err.contains("911") && err.contains("spell"), "{err}");
    let empty = out.path().join("empty.wav");
    crate::util::write_wav(&empty, 0.0);
    let e = align::align(&empty, &["the".into()]).unwrap_err().to_string();
    assert!(e.contains("empty.wav") && !e.contains("panicked"), "{e}");
    assert!(!Path::new(&grid).exists());
}

#[test]
fn speak_aligns_a_recording_and_its_words_in_one_command() {
    let Some(dir) = hprc_dir() else { return };
    let out = tempdir();
    let wav = dir.join("M01_B01_S01_R01_N.wav");
    let (labels, track) = (out.path().join("m01.TextGrid"), out.path().join("t.csv"));
    let text = dir.join("M01_B01_S01_R01_N.txt");
    let (wav_s, labels_s) = (wav.to_str().unwrap(), labels.to_str().unwrap());
    let text_s = text.to_str().unwrap();
    ok(&["speak", "--audio", wav_s, "--transcript", text_s, "--labels-out", labels_s, "-o", track.to_str().unwrap()]);
    // The same as saying the labels it wrote.
    let again = out.path().join("again.csv");
    ok(&["speak", "--labels", labels_s, "--audio", wav_s, "-o", again.to_str().unwrap()]);
    assert_eq!(std::fs::read(&track).unwrap(), std::fs::read(&again).unwrap());
    // Words need the recording they were said in.
    let run = facefactor(&["speak", "--text", "the birch", "-o", again.to_str().unwrap()]);
    assert!(!run.status.success() && String::from_utf8_lossy(&run.stderr).contains("--audio"));
}

#[test]
fn sequence_says_a_recording_from_its_words_and_its_manifest_records_how() {
    let Some(dir) = hprc_dir() else { return };
    let out = tempdir();
    let wav = dir.join("F01_B01_S01_R01_N.wav");
    let frames = out.path().join("frames");
    let run = facefactor(&[
        "sequence",
        "--audio",
        wav.to_str().unwrap(),
        "--text",
        "The birch canoe slid on the smooth planks.",
        "--size",
        "64x36",
        "--fps",
        "10",
        "-o",
        frames.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(frames.join("manifest.json")).unwrap()).unwrap();
    let speech = &manifest["speech"];
    assert_eq!(speech["aligned"]["words"], "the birch canoe slid on the smooth planks");
    assert!(speech["aligned"]["aligner"].as_str().unwrap().starts_with("PocketSphinx 5.1.1"), "{speech}");
    assert!(speech["labels"]["path"].is_null() && speech["labels"]["sha256"].is_string(), "{speech}");
    assert_eq!(manifest["frame_count"], 26, "2.59 s of audio at 10 fps");
}

/// A transcript that is not what was said: a swapped word is named, a missing one is found as
/// speech where the words have none, another sentence is refused, an extra word cannot be said;
/// the true transcripts of all three recordings align with no word flagged.
#[test]
fn words_that_were_not_said_are_named_or_refused() {
    let Some(dir) = hprc_dir() else { return };
    let f01 = dir.join("F01_B01_S01_R01_N.wav");
    let aligned = |audio: &Path, text: &str| align::align(audio, &align::transcript_words(text).unwrap());
    for id in IDS {
        let text = std::fs::read_to_string(dir.join(format!("{id}.txt"))).unwrap();
        let alignment = aligned(&dir.join(format!("{id}.wav")), &text).unwrap();
        let poor: Vec<String> = alignment.poorly_aligned().iter().map(|w| format!("{} {:.1}", w.word, w.fit)).collect();
        assert!(poor.is_empty(), "{id}: the true words flagged: {poor:?}");
    }
    let swapped = aligned(&f01, "The birch boat slid on the smooth planks.").unwrap();
    let poor: Vec<&str> = swapped.poorly_aligned().iter().map(|w| w.word.as_str()).collect();
    assert_eq!(poor, ["boat"]);
    let missing = aligned(&f01, "The birch canoe slid on the planks.").unwrap();
    let poor = missing.poorly_aligned();
    assert!(
        poor.len() == 1 && poor[0].is_silence() && poor[0].start_s > 1.5 && poor[0].end_s < 2.0,
        "the missing `smooth` (1.57–1.87 s) is speech where the words have none: {poor:?}"
    );
    assert!(matches!(aligned(&f01, "The birch canoe slid on the big smooth planks."), Err(AlignError::NoFit)));

    let out_dir = tempdir();
    let out = out_dir.path().join("x.TextGrid");
    let run = |text: &str| facefactor(&["align", f01.to_str().unwrap(), "--text", text, "-o", out.to_str().unwrap()]);
    let other = run("Open the crate but don't break the glass.");
    let text = String::from_utf8_lossy(&other.stderr);
    assert!(!other.status.success() && text.contains("do not seem to be what the recording says"), "{text}");
    assert!(!out.exists(), "nothing written for a refused alignment");
    let swapped = run("The birch boat slid on the smooth planks.");
    let text = String::from_utf8_lossy(&swapped.stderr);
    assert!(swapped.status.success() && text.contains("aligned badly") && text.contains("`boat` at 0.6"), "{text}");
    let grid = std::fs::read_to_string(&out).unwrap();
    assert!(grid.contains("name = \"fit\""), "the TextGrid holds each word's fit");
}

/// A recording longer than the aligner takes in one piece (45 s) is aligned in chunks: every word
/// found, in order, and where the human labels put it as often as in one piece.
#[test]
fn a_long_recording_aligns_in_chunks_where_the_human_labels_put_its_words() {
    let Some(dir) = hprc_dir() else { return };
    let out = tempdir();
    let (wav, words, truth) = crate::long_recording::long_recording(&dir, 100.0, out.path());
    let alignment = align::align(&wav, &words).unwrap();
    let found = alignment.word_intervals();
    let spelled: Vec<&str> = found.iter().map(|w| w.label.as_str()).collect();
    assert_eq!(spelled, words.iter().map(String::as_str).collect::<Vec<_>>());
    let off: Vec<f64> = found.iter().zip(&truth).map(|(a, b)| a.start_s - b).collect();
    assert!(share_within(&off.iter().map(|d| d.abs()).collect::<Vec<_>>(), 25.0) >= 0.75, "{off:.3?}");
}
