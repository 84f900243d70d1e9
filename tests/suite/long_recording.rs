//! A long recording with its human labels: HPRC's three read sentences (F01, M01, M04) each after
//! the other, for the chunked alignment's test and benchmark.

use std::path::{Path, PathBuf};

use facefactor::anim::read_labels;

const IDS: [&str; 3] = ["F01_B01_S01_R01_N", "M01_B01_S01_R01_N", "M04_B02_S44_R01_N"];

/// The sentences in turn until `seconds`, as one WAV in `dir`; its words and every
/// word's human onset (s).
pub fn long_recording(hprc: &Path, seconds: f64, dir: &Path) -> (PathBuf, Vec<String>, Vec<f64>) {
    let mut rate = 0;
    // Each sentence's samples, and its words with their onsets.
    type Sentence = (Vec<i16>, Vec<(f64, String)>);
    let sentences: Vec<Sentence> = IDS
        .iter()
        .map(|id| {
            let mut reader = hound::WavReader::open(hprc.join(format!("{id}.wav"))).expect("HPRC's WAV");
            let spec = reader.spec();
            assert!(spec.channels == 1 && (rate == 0 || rate == spec.sample_rate), "HPRC's WAVs are mono at one rate");
            rate = spec.sample_rate;
            let samples = reader.samples::<i16>().map(|s| s.expect("a sample")).collect();
            let words = read_labels(&hprc.join(format!("{id}.words.csv")), None)
                .expect("HPRC's words")
                .into_iter()
                .filter(|w| !matches!(w.label.to_lowercase().as_str(), "sp" | "sil" | ""))
                .map(|w| (w.start_s, w.label.to_lowercase()))
                .collect();
            (samples, words)
        })
        .collect();
    let (mut samples, mut words, mut onsets) = (Vec::new(), Vec::new(), Vec::new());
    for (audio, said) in sentences.iter().cycle() {
        let at = samples.len() as f64 / rate as f64;
        if at >= seconds {
            break;
        }
        samples.extend_from_slice(audio);
        for (start, word) in said {
            onsets.push(at + start);
            words.push(word.clone());
        }
    }
    let path = dir.join("long.wav");
    let spec =
        hound::WavSpec { channels: 1, sample_rate: rate, bits_per_sample: 16, sample_format: hound::SampleFormat::Int };
    let mut writer = hound::WavWriter::create(&path, spec).expect("a WAV in the scratch folder");
    for s in samples {
        writer.write_sample(s).expect("the sample written");
    }
    writer.finalize().expect("the WAV finished");
    (path, words, onsets)
}
