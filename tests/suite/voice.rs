//! Words alone: `speak` and `sequence` say words with eSpeak NG's voice, the phones timed by the
//! same synthesis, so that the sound, its labels and the face agree.

use std::path::Path;

use facefactor::anim::{Interval, read_labels};

use crate::util::{facefactor, ok, tempdir};

const WORDS: &str = "Five fine vans fly over the valley";

/// The sound's onset and offset (s): where its energy in 10 ms windows is above −40 dB of the
/// loudest window's.
fn sound_span(wav: &Path) -> (f64, f64, f64) {
    let mut reader = hound::WavReader::open(wav).unwrap();
    let rate = reader.spec().sample_rate as usize;
    let samples: Vec<f64> = reader.samples::<i16>().map(|s| s.unwrap() as f64).collect();
    let energy: Vec<f64> =
        samples.chunks(rate / 100).map(|c| c.iter().map(|s| s * s).sum::<f64>() / c.len() as f64).collect();
    let peak = energy.iter().cloned().fold(0.0, f64::max);
    let loud: Vec<usize> = (0..energy.len()).filter(|&i| energy[i] > peak * 1e-4).collect();
    (loud[0] as f64 * 0.01, (loud[loud.len() - 1] + 1) as f64 * 0.01, samples.len() as f64 / rate as f64)
}

fn phones(labels: &Path) -> Vec<Interval> {
    read_labels(labels, Some("phones")).unwrap().into_iter().filter(|p| p.label != "sil").collect()
}

#[test]
fn speak_says_words_alone_with_a_voice_in_sync() {
    let dir = tempdir();
    let p = |name: &str| dir.path().join(name).display().to_string();
    let (wav, labels, track) = (p("said.wav"), p("said.TextGrid"), p("track.csv"));
    let args = ["--voice", "espeak", "--audio-out", &wav, "--labels-out", &labels, "--fps", "100", "-o", &track];
    let run = ok(&[&["speak", "--text", WORDS][..], &args].concat());
    assert!(String::from_utf8_lossy(&run.stderr).contains("eSpeak NG"), "{}", String::from_utf8_lossy(&run.stderr));

    // The track lasts as long as the sound, to a frame.
    let (onset, offset, duration) = sound_span(Path::new(&wav));
    let rows: Vec<f64> = std::fs::read_to_string(&track)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    assert!((rows[rows.len() - 1] - duration).abs() <= 0.01, "track to {:?} s, sound {duration:.3} s", rows.last());

    // The phones said are the words' (labiodentals and all), the first starting where the sound
    // does and the last ending where it falls silent.
    let said = phones(Path::new(&labels));
    let spelled: Vec<&str> = said.iter().map(|p| p.label.as_str()).collect();
    assert_eq!(&spelled[..4], ["F", "AY", "V", "F"]);
    assert_eq!(spelled.iter().filter(|l| **l == "V").count(), 4, "{spelled:?}");
    assert!(
        (said[0].start_s - onset).abs() <= 0.02,
        "first phone at {:.3} s, sound from {onset:.3} s",
        said[0].start_s
    );
    let last = said[said.len() - 1].end_s;
    assert!((last - offset).abs() <= 0.02, "last phone to {last:.3} s, sound to {offset:.3} s");

    // --rate sets the voice's pace, --pitch its voice; the words stay.
    let slow = p("slow.wav");
    let slow_args = ["--voice", "espeak", "--rate", "0.7", "--audio-out", &slow, "-o", &p("slow.csv")];
    ok(&[&["speak", "--text", WORDS][..], &slow_args].concat());
    let slow_duration = sound_span(Path::new(&slow)).2;
    assert!(slow_duration > 1.2 * duration, "at rate 0.7 the voice took {slow_duration:.2} s, at 1 {duration:.2} s");
    let high = p("high.wav");
    ok(&["speak", "--text", WORDS, "--voice", "espeak", "--pitch", "90", "--audio-out", &high, "-o", &p("high.csv")]);
    assert_ne!(std::fs::read(&high).unwrap(), std::fs::read(&wav).unwrap());

    // A voice is not a recording, nor another engine.
    for bad in
        [&["--voice", "espeak", "--audio", &wav][..], &["--voice", "festival"][..], &["--voice", "espeak:xx-none"][..]]
    {
        let run = facefactor(&[&["speak", "--text", WORDS, "-o", &p("bad.csv")][..], bad].concat());
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success() && err.contains("voice") && !err.contains("panicked"), "{err}");
    }
    assert!(!Path::new(&p("bad.csv")).exists());
}

#[test]
fn sequence_says_words_alone_into_a_video_with_the_voice() {
    let dir = tempdir();
    let frames = dir.path().join("frames");
    let video = dir.path().join("said.mp4");
    let f = |p: &Path| p.display().to_string();
    ok(&[
        "sequence",
        "--text",
        WORDS,
        "--voice",
        "espeak:en-us+f3",
        "--size",
        "64x36",
        "--fps",
        "10",
        "--video",
        &f(&video),
        "-o",
        &f(&frames),
    ]);
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(frames.join("manifest.json")).unwrap()).unwrap();
    let aligned = &manifest["speech"]["aligned"];
    assert_eq!(aligned["words"], "five fine vans fly over the valley");
    assert!(aligned["aligner"].as_str().unwrap().starts_with("eSpeak NG"), "{aligned}");
    assert!(aligned["aligner"].as_str().unwrap().contains("en-us+f3"), "{aligned}");
    // The video carries the voice: its sound lasts as long as its frames.
    let probe = std::process::Command::new("ffprobe")
        .args(["-v", "error", "-show_entries", "stream=codec_type,duration", "-of", "csv=p=0", &f(&video)])
        .output()
        .unwrap();
    let streams = String::from_utf8_lossy(&probe.stdout).to_string();
    let duration = |kind: &str| -> f64 {
        streams.lines().find(|l| l.starts_with(kind)).and_then(|l| l.split(',').nth(1)?.parse().ok()).unwrap()
    };
    assert!((duration("audio") - duration("video")).abs() < 0.15, "{streams}");
    let count = manifest["frame_count"].as_u64().unwrap() as f64;
    assert!((count / 10.0 - duration("audio")).abs() < 0.15, "{count} frames, {streams}");
}

/// A word the aligner's dictionary lacks is pronounced by eSpeak's rules and named, and the
/// words align where HPRC's human labels put them: "canoe" spelled "kanoo", which CMUdict lacks.
#[test]
fn align_pronounces_words_its_dictionary_lacks_and_finds_them_where_they_were_said() {
    let Some(hprc) = crate::util::hprc_dir() else { return };
    let dir = tempdir();
    let aligned = dir.path().join("aligned.TextGrid");
    let wav = hprc.join("F01_B01_S01_R01_N.wav");
    let text = "The birch kanoo slid on the smooth planks";
    let run = ok(&["align", &wav.display().to_string(), "--text", text, "-o", &aligned.display().to_string()]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains("not in the dictionary") && err.contains("kanoo (K"), "{err}");
    let found = read_labels(&aligned, Some("words")).unwrap();
    let human: Vec<Interval> = read_labels(&hprc.join("F01_B01_S01_R01_N.words.csv"), None)
        .unwrap()
        .into_iter()
        .filter(|w| w.label != "sp" && w.label != "sil")
        .collect();
    let words: Vec<&str> = found.iter().map(|w| w.label.as_str()).collect();
    assert_eq!(words, ["the", "birch", "kanoo", "slid", "on", "the", "smooth", "planks"]);
    let mut off: Vec<f64> = human.iter().zip(&found).map(|(a, b)| (a.start_s - b.start_s).abs()).collect();
    off.sort_by(f64::total_cmp);
    eprintln!("word onsets against the human labels: {off:.3?} s");
    assert!(off[off.len() / 2] <= 0.03 && off[off.len() - 1] <= 0.08, "{off:.3?}");
}
