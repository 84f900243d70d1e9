//! The synthetic speaker's speech: phone strings (random syllables and a few sentences) said with
//! hidden per-phone articulatory targets and second-order dynamics. Each articulator is a
//! critically damped spring pulled toward the current phone's target; a phone that leaves an
//! articulator free (a consonant's rounding, a vowel's lip closure) lets it go on toward the next
//! phone that sets it (look-ahead). This is a different functional form from the learner's
//! dominance functions, so a test that recovers the motion is not the model fitting itself.

use rand::{Rng, RngExt};

use super::motion::{Gestures, normal};
use crate::anim::Interval;

/// A few sentences in ARPAbet (CMU dictionary pronunciations), besides the random strings.
pub const SENTENCES: [(&str, &str); 6] = [
    (
        "The birch canoe slid on the smooth planks",
        "DH AH0 B ER1 CH K AH0 N UW1 S L IH1 D AA1 N DH AH0 S M UW1 DH P L AE1 NG K S",
    ),
    (
        "Open the crate but don't break the glass",
        "OW1 P AH0 N DH AH0 K R EY1 T B AH1 T D OW1 N T B R EY1 K DH AH0 G L AE1 S",
    ),
    ("We were away a year ago", "W IY1 W ER1 AH0 W EY1 AH0 Y IH1 R AH0 G OW1"),
    ("She sees sixteen blue shoes", "SH IY1 S IY1 Z S IH0 K S T IY1 N B L UW1 SH UW1 Z"),
    ("Peter picked a peck of pickled peppers", "P IY1 T ER0 P IH1 K T AH0 P EH1 K AH1 V P IH1 K AH0 L D P EH1 P ER0 Z"),
    ("Many men moved my map", "M EH1 N IY0 M EH1 N M UW1 V D M AY1 M AE1 P"),
];

/// What a phone asks of each articulator (None: free): jaw opening in degrees, jaw protrusion in
/// mm, rounding and lip opening in the gestures' units.
#[derive(Clone, Copy, Debug)]
struct Target([Option<f64>; 4]);

/// The speaker's hidden targets: the jaw by vowel height, rounding for /u o w/ and the
/// postalveolars, spreading for /i e/, closure for /p b m/, the lower lip to the upper teeth for
/// /f v/, the jaw forward for sibilants.
fn target(phone: &str) -> Target {
    let t = |jaw: f64, round: Option<f64>, lips: Option<f64>| Target([Some(jaw), Some(0.0), round, lips]);
    let c = |jaw: Option<f64>, protrusion: Option<f64>, round: Option<f64>, lips: Option<f64>| {
        Target([jaw, protrusion, round, lips])
    };
    match phone {
        "sil" => c(Some(1.5), Some(0.0), Some(0.0), Some(-0.3)),
        "IY" => t(3.5, Some(-1.6), Some(0.2)),
        "IH" => t(5.0, Some(-0.9), Some(0.2)),
        "EY" => t(6.5, Some(-1.1), Some(0.3)),
        "EH" => t(8.0, Some(-0.6), Some(0.4)),
        "AE" => t(11.0, Some(-0.7), Some(0.6)),
        "AA" => t(12.5, Some(0.0), Some(0.7)),
        "AO" => t(10.0, Some(1.2), Some(0.4)),
        "OW" => t(7.0, Some(1.7), Some(0.2)),
        "UH" => t(5.0, Some(1.5), Some(0.1)),
        "UW" => t(3.5, Some(2.3), Some(0.0)),
        "AH" => t(8.0, Some(0.0), Some(0.4)),
        "ER" => t(6.0, Some(0.7), Some(0.2)),
        "AY" => t(10.0, Some(-0.3), Some(0.6)),
        "AW" => t(10.0, Some(0.9), Some(0.5)),
        "OY" => t(8.0, Some(1.0), Some(0.4)),
        "P" | "B" | "M" => c(Some(2.0), None, None, Some(-3.0)),
        "F" | "V" => c(Some(1.5), Some(-0.8), None, Some(-1.7)),
        "W" => c(Some(3.0), None, Some(2.3), Some(-0.9)),
        "SH" | "ZH" | "CH" | "JH" => c(Some(1.5), Some(0.8), Some(1.0), None),
        "R" => c(Some(3.0), None, Some(0.9), None),
        "S" | "Z" => c(Some(1.0), Some(0.8), None, None),
        "TH" | "DH" => c(Some(2.5), Some(0.0), None, None),
        "HH" => c(None, None, None, None),
        _ => c(Some(2.5), None, None, None),
    }
}

const VOWELS: [&str; 15] = ["IY", "IH", "EY", "EH", "AE", "AA", "AO", "OW", "UH", "UW", "AH", "ER", "AY", "AW", "OY"];
const ONSETS: [&str; 22] = [
    "P", "B", "M", "F", "V", "TH", "DH", "T", "D", "N", "S", "Z", "L", "R", "SH", "CH", "JH", "Y", "K", "G", "W", "HH",
];
const CODAS: [&str; 12] = ["P", "B", "M", "T", "D", "N", "S", "Z", "L", "K", "NG", "F"];

fn is_vowel(phone: &str) -> bool {
    VOWELS.contains(&phone)
}

/// A random phone string: 3–12 syllables of (C)(C)V(C), with a pause now and then.
pub fn random_utterance(rng: &mut impl Rng) -> Vec<String> {
    let mut out = Vec::new();
    let syllables = 3 + (rng.random::<f64>() * 10.0) as usize;
    for i in 0..syllables {
        if i > 0 && rng.random::<f64>() < 0.12 {
            out.push("sp".to_string());
        }
        if rng.random::<f64>() < 0.85 {
            out.push(ONSETS[rng.random_range(0..ONSETS.len())].to_string());
            if rng.random::<f64>() < 0.15 {
                out.push(["L", "R", "W"][rng.random_range(0..3)].to_string());
            }
        }
        let stress = if rng.random::<f64>() < 0.6 { "1" } else { "0" };
        out.push(format!("{}{stress}", VOWELS[rng.random_range(0..VOWELS.len())]));
        if rng.random::<f64>() < 0.4 {
            out.push(CODAS[rng.random_range(0..CODAS.len())].to_string());
        }
    }
    out
}

/// Phone durations (s): vowels longer (stressed ones most), stops and flaps short, a pause long.
fn duration(rng: &mut impl Rng, phone: &str) -> f64 {
    let base = phone.trim_end_matches(|c: char| c.is_ascii_digit());
    let (mean, spread) = if phone == "sp" {
        (0.25, 0.1)
    } else if is_vowel(base) {
        if phone.ends_with('1') { (0.14, 0.04) } else { (0.08, 0.02) }
    } else if ["P", "B", "T", "D", "K", "G"].contains(&base) {
        (0.07, 0.015)
    } else {
        (0.085, 0.02)
    };
    (mean + spread * normal(rng)).clamp(0.035, 0.6)
}

/// Labels of an utterance: `lead_s` of silence, the phones, `lead_s` of silence (as `sil`).
pub fn timed(rng: &mut impl Rng, phones: &[String], lead_s: f64) -> Vec<Interval> {
    let mut out = vec![Interval { start_s: 0.0, end_s: lead_s, label: "sil".into() }];
    let mut t = lead_s;
    for p in phones {
        let d = duration(rng, p);
        out.push(Interval { start_s: t, end_s: t + d, label: p.clone() });
        t += d;
    }
    out.push(Interval { start_s: t, end_s: t + lead_s, label: "sil".into() });
    out
}

/// Natural frequencies of the articulators' springs (rad/s): the jaw is heavier than the lips.
const OMEGA_JAW: f64 = 28.0;
const OMEGA_LIPS: f64 = 38.0;
/// Gestures start this long before their phone's acoustic onset.
const LEAD_S: f64 = 0.02;

/// The gestures of `labels` at `rate_hz` for `frames` frames: per articulator, the target of the
/// phone under way (or, where it leaves the articulator free, of the next phone that sets it), and
/// a critically damped response to it.
pub fn gestures(rng: &mut impl Rng, labels: &[Interval], rate_hz: f64, frames: usize) -> Vec<Gestures> {
    let phones: Vec<Target> = labels
        .iter()
        .map(|l| {
            let p = l.label.trim_end_matches(|c: char| c.is_ascii_digit());
            target(if p == "sp" { "sil" } else { p })
        })
        .collect();
    let pick = |i: usize, a: usize| -> f64 {
        (i..phones.len()).chain((0..i).rev()).find_map(|j| phones[j].0[a]).unwrap_or(0.0)
    };
    // Per articulator and phone, the value it is driven to, with a little token-to-token variation.
    let driven: Vec<[f64; 4]> = (0..phones.len())
        .map(|i| {
            let jitter = [0.6, 0.15, 0.15, 0.12];
            [0, 1, 2, 3].map(|a| pick(i, a) + jitter[a] * normal(rng))
        })
        .collect();
    let lateral_drift = 0.3 * normal(rng);
    let substeps = 10;
    let h = 1.0 / (rate_hz * substeps as f64);
    let mut state = [[driven[0][0], 0.0], [driven[0][1], 0.0], [driven[0][2], 0.0], [driven[0][3], 0.0]];
    let mut out = Vec::with_capacity(frames);
    let mut phone = 0;
    for f in 0..frames {
        for s in 0..substeps {
            let t = (f * substeps + s) as f64 * h;
            while phone + 1 < labels.len() && labels[phone + 1].start_s - LEAD_S <= t {
                phone += 1;
            }
            for (a, st) in state.iter_mut().enumerate() {
                let omega = if a < 2 { OMEGA_JAW } else { OMEGA_LIPS };
                let accel = omega * omega * (driven[phone][a] - st[0]) - 2.0 * omega * st[1];
                st[1] += h * accel;
                st[0] += h * st[1];
            }
        }
        out.push(Gestures {
            jaw_open_deg: state[0][0],
            jaw_protrusion_mm: state[1][0],
            jaw_lateral_mm: lateral_drift,
            lip_round: state[2][0],
            lip_open: state[3][0],
        });
    }
    out
}
