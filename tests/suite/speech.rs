//! Speech from labels: phone sets, the learner against a model with known parameters, the built-in
//! speaker saying held-out utterances (against its recordings), what real speech requires
//! (bilabial closure, anticipatory rounding, smoothness, timing), HPRC across speakers, the CLI.

use std::sync::OnceLock;

use facefactor::anim::{Interval, Track, read_labels, to_textgrid};
use facefactor::model::FactorModel;
use facefactor::speech::coarticulation::{self, Dominance, Shape};
use facefactor::speech::measure::Measure;
use facefactor::speech::phoneset::{UnknownLabels, map_labels, map_labels_with};
use facefactor::speech::{self, PhoneSet, SpeechModel, Take, Voice, inventory, orient, pearson};
use facefactor::{builtin, synth};

use crate::util::{HPRC_FIT, facefactor, hprc_dir, ok, tempdir};

fn iv(s: f64, e: f64, l: &str) -> Interval {
    Interval { start_s: s, end_s: e, label: l.into() }
}

fn phone(symbol: &str) -> usize {
    inventory().index(symbol).unwrap()
}

/// The built-in face model and speech model, learned once for the whole suite.
fn built_in() -> &'static (FactorModel, SpeechModel) {
    static BUILT: OnceLock<(FactorModel, SpeechModel)> = OnceLock::new();
    BUILT.get_or_init(|| {
        let (model, _) = builtin::speaker_model(&synth::SpeakerConfig::default()).unwrap();
        let speech = builtin::speech_model(&model).unwrap();
        (model, speech)
    })
}

#[test]
fn every_phone_set_maps_onto_one_inventory() {
    // "shoe" and "bath" in each set, with silences and stress digits.
    let arpabet = ["sil", "SH", "UW1", "sp", "b", "ae0", "TH", ""];
    let ipa = ["<p:>", "ʃ", "uː", "spn", "b", "æ", "θ", ""];
    let mocha = ["breath", "sh", "uu", "sil", "b", "a", "th", "sp"];
    let want: Vec<usize> = ["sil", "SH", "UW", "sil", "B", "AE", "TH", "sil"].iter().map(|p| phone(p)).collect();
    for (labels, set) in [(arpabet, PhoneSet::Arpabet), (ipa, PhoneSet::Ipa), (mocha, PhoneSet::Mocha)] {
        let intervals: Vec<Interval> =
            labels.iter().enumerate().map(|(i, l)| iv(i as f64 * 0.1, (i + 1) as f64 * 0.1, l)).collect();
        let (detected, mapped) = map_labels(&intervals, PhoneSet::Auto).unwrap();
        assert_eq!(detected, set, "{labels:?}");
        assert_eq!(mapped.iter().map(|m| m.2).collect::<Vec<_>>(), want, "{set:?}");
    }
    // Aligners' allophones and diacritics: aspirated, palatalised, syllabic, dark l, diphthongs.
    let (_, mapped) =
        map_labels(&[iv(0.0, 0.1, "tʰ"), iv(0.1, 0.2, "ɫ̩"), iv(0.2, 0.3, "aj"), iv(0.3, 0.4, "dʒ")], PhoneSet::Ipa)
            .unwrap();
    assert_eq!(mapped.iter().map(|m| m.2).collect::<Vec<_>>(), ["T", "L", "AY", "JH"].map(phone));
    // MOCHA's uh is the vowel of "cup", not ARPAbet's UH of "book".
    let (_, mapped) = map_labels(&[iv(0.0, 0.1, "@"), iv(0.1, 0.2, "uh")], PhoneSet::Mocha).unwrap();
    assert_eq!(mapped[1].2, phone("AH"));
    let e = map_labels(&[iv(0.0, 0.1, "AA1"), iv(0.5, 0.75, "QQ")], PhoneSet::Auto).unwrap_err().to_string();
    assert!(e.contains("'QQ'") && e.contains("0.500") && e.contains("Arpabet"), "{e}");
    assert!(e.contains("--unknown"), "{e}");
}

/// A label no set knows: refused, read as mapped, or read as the nearest phone, each named.
#[test]
fn labels_no_set_knows_are_refused_mapped_or_read_as_the_nearest_phone() {
    let phone = |p: &str| inventory().index(p).unwrap();
    // MOCHA labels with TIMIT's flap `dx`, its closure-marked `tcl`, and `ax-h`.
    let labels = [iv(0.0, 0.1, "sh"), iv(0.1, 0.2, "dx"), iv(0.2, 0.3, "ax-h"), iv(0.3, 0.4, "tcl"), iv(0.4, 0.5, "§")];
    let read = |unknown: &str| map_labels_with(&labels, PhoneSet::Mocha, &UnknownLabels::parse(unknown).unwrap());
    assert!(read("refuse").unwrap_err().to_string().contains("'dx'"));
    let e = read("map:dx=D").unwrap_err().to_string();
    assert!(e.contains("'ax-h'"), "mapped only dx: {e}");
    let (_, mapped, notes) = read("map:dx=D,ax-h=AH,tcl=T,§=sil").unwrap();
    assert_eq!(mapped.iter().map(|m| m.2).collect::<Vec<_>>(), ["SH", "D", "AH", "T", "sil"].map(phone));
    assert_eq!(notes.len(), 4, "{notes:?}");
    let (_, nearest, notes) = read("nearest").unwrap();
    assert_eq!(nearest.iter().map(|m| m.2).collect::<Vec<_>>(), ["SH", "D", "AH", "T", "sil"].map(phone));
    let notes = notes.join("; ");
    assert!(notes.contains("dx → D (the same label in another set)") && notes.contains("§ → sil"), "{notes}");
    for bad in ["map:dx", "map:dx=QQ", "map:", "guess"] {
        assert!(UnknownLabels::parse(bad).is_err(), "{bad}");
    }

    // speak: refused by default with the way out named; warned and said with --unknown.
    let dir = tempdir();
    let path = dir.path().join("timit.lab");
    std::fs::write(&path, "0.0 0.2 sil\n0.2 0.3 b\n0.3 0.45 dx\n0.45 0.6 aa\n0.6 0.8 sil\n").unwrap();
    let (labels_s, out) = (path.display().to_string(), dir.path().join("t.csv").display().to_string());
    let run = facefactor(&["speak", "--labels", &labels_s, "--phoneset", "mocha", "-o", &out]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success() && err.contains("'dx'") && err.contains("--unknown"), "{err}");
    let run = ok(&["speak", "--labels", &labels_s, "--phoneset", "mocha", "--unknown", "nearest", "-o", &out]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains("warning") && err.contains("dx → D"), "{err}");
}

#[test]
fn a_textgrid_written_reads_back() {
    let dir = tempdir();
    let labels = vec![iv(0.0, 0.3, "sil"), iv(0.3, 0.42, "P"), iv(0.5, 0.7, "AA1")];
    let path = dir.path().join("t.TextGrid");
    std::fs::write(&path, to_textgrid(&labels, "phones", 1.0)).unwrap();
    // The gap and the tail are empty intervals, which the reader drops.
    assert_eq!(read_labels(&path, None).unwrap(), labels);
}

/// Takes whose scores the dominance model itself produced with known parameters: the learner must
/// find them again (the optimiser and its Jacobian, not the model's adequacy).
#[test]
fn the_learner_recovers_known_dominance_parameters() {
    let inv = inventory();
    let used = ["sil", "AA", "IY", "UW", "P", "S", "T", "M"].map(phone);
    let truth = |p: usize| -> Dominance {
        let i = used.iter().position(|&u| u == p).unwrap_or(0) as f64;
        Dominance {
            target: (i * 1.7).sin() * 1.5,
            log_magnitude: (i * 0.9).cos() * 1.2,
            log_rate: [2.6 + 0.3 * (i * 1.3).sin(), 2.9 - 0.3 * (i * 0.7).cos()],
        }
    };
    let params: Vec<Vec<Dominance>> = (0..inv.phones.len()).map(|p| vec![truth(p)]).collect();
    let shape = Shape::default();
    let mut rng = crate::util::Lcg(7);
    let takes: Vec<Take> = (0..30)
        .map(|_| {
            let mut labels = Vec::new();
            let mut t = 0.3;
            for _ in 0..12 {
                let p = used[1 + (rng.uniform() * 7.0) as usize % 7];
                let d = 0.06 + 0.12 * rng.uniform();
                labels.push((t, t + d, p));
                t += d;
            }
            let segments = coarticulation::segments(&labels, inv.silence(), t + 0.3);
            let times: Vec<f64> = (0..((t + 0.3) * 100.0) as usize).map(|f| f as f64 / 100.0).collect();
            let scores = coarticulation::evaluate(&segments, &shape, &params, &times);
            Take { segments, times, scores }
        })
        .collect();
    let learned = speech::learn(&takes).unwrap();
    assert_eq!(learned.shape.exponent, 1.0, "the generating form is chosen");
    assert!(learned.rms[0] < 0.02, "the fit reproduces the takes: RMS {}", learned.rms[0]);
    for &p in &used[1..] {
        let (got, want) = (learned.params[p][0], truth(p));
        // The targets' weak prior toward the phone's midpoint mean costs a little.
        assert!(
            (got.target - want.target).abs() < 0.1,
            "{}: target {} vs {}",
            inv.phones[p].symbol,
            got.target,
            want.target
        );
        // Only ratios of magnitudes matter: compare with the mean of the others.
        assert!(
            (got.log_rate[0] - want.log_rate[0]).abs() < 0.3,
            "{}: ln θ⁻ {} vs {}",
            inv.phones[p].symbol,
            got.log_rate[0],
            want.log_rate[0]
        );
        assert!(
            (got.log_rate[1] - want.log_rate[1]).abs() < 0.3,
            "{}: ln θ⁺ {} vs {}",
            inv.phones[p].symbol,
            got.log_rate[1],
            want.log_rate[1]
        );
    }
    let magnitude = |d: &dyn Fn(usize) -> f64| -> Vec<f64> {
        let m: Vec<f64> = used[1..].iter().map(|&p| d(p)).collect();
        let mean = m.iter().sum::<f64>() / m.len() as f64;
        m.iter().map(|v| v - mean).collect()
    };
    let (got, want) = (magnitude(&|p| learned.params[p][0].log_magnitude), magnitude(&|p| truth(p).log_magnitude));
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).abs() < 0.3, "relative ln α {got:?} vs {want:?}");
    }
    // Phones never shown are predicted, not left empty.
    assert_eq!(learned.origin[phone("OW")], speech::Origin::Features);
    assert!(learned.params[phone("OW")][0].target.is_finite());
}

/// The held-out utterances of the built-in speaker: labels, and the recording prepared as the
/// model was (what the said markers are compared with).
struct HeldOut {
    labels: Vec<speech::TimedPhone>,
    recorded: facefactor::mocap::MarkerSet,
}

fn held_out(seeds: std::ops::Range<u64>) -> Vec<HeldOut> {
    let (model, _) = built_in();
    seeds
        .map(|seed| {
            let take = synth::speech_take(&synth::SpeakerConfig { seed, ..Default::default() }, None);
            let (_, labels) = map_labels(&take.labels, PhoneSet::Arpabet).unwrap();
            let recorded = facefactor::model::prepare_like(model, &take.recording.observed).unwrap().markers;
            HeldOut { labels, recorded }
        })
        .collect()
}

fn say_at_frames(h: &HeldOut) -> (Vec<usize>, Vec<Vec<f64>>) {
    let (model, speech) = built_in();
    let end = SpeechModel::duration(&h.labels, 1.0);
    let frames: Vec<usize> = (0..h.recorded.frames()).filter(|&f| h.recorded.time_s(f) <= end).collect();
    let times: Vec<f64> = frames.iter().map(|&f| h.recorded.time_s(f)).collect();
    (frames, speech.say(model, &h.labels, &Voice::default(), end, &times))
}

#[test]
fn the_built_in_speaker_says_utterances_it_never_heard() {
    let (model, _) = built_in();
    let measures = [
        Measure::jaw_height(synth::JAW_MARKER),
        Measure::lip_aperture("L4", "L10"),
        Measure::lip_protrusion("L4", "L10"),
    ];
    let (mut said, mut recorded) = (vec![Vec::new(); 3], vec![Vec::new(); 3]);
    for h in held_out(2001..2007) {
        let (frames, values) = say_at_frames(&h);
        for (v, &f) in values.iter().zip(&frames) {
            for (m, measure) in measures.iter().enumerate() {
                if let (Some(a), Some(b)) = (measure.on_model(model, v), measure.on_recording(&h.recorded, f)) {
                    said[m].push(a);
                    recorded[m].push(b);
                }
            }
        }
    }
    for (m, measure) in measures.iter().enumerate() {
        let r = pearson(&said[m], &recorded[m]);
        assert!(r >= 0.9, "{}: r = {r:.3} over {} frames", measure.name, said[m].len());
    }
}

#[test]
fn bilabials_close_the_lips_at_their_midpoints() {
    let (model, _) = built_in();
    let aperture = Measure::lip_aperture("L4", "L10");
    let (mut closure_recorded, mut closure_said, mut all) = (Vec::new(), Vec::new(), Vec::new());
    for h in held_out(2101..2113) {
        let (frames, values) = say_at_frames(&h);
        let times: Vec<f64> = frames.iter().map(|&f| h.recorded.time_s(f)).collect();
        all.extend(frames.iter().filter_map(|&f| aperture.on_recording(&h.recorded, f)));
        for &(s, e, p) in &h.labels {
            if !["P", "B", "M"].contains(&inventory().phones[p].symbol.as_str()) {
                continue;
            }
            let i = times.partition_point(|&t| t < 0.5 * (s + e)).min(times.len() - 1);
            // Frames the capture lost (an occlusion longer than gap filling bridges) are skipped.
            if let Some(recorded) = aperture.on_recording(&h.recorded, frames[i]) {
                closure_recorded.push(recorded);
                closure_said.push(aperture.on_model(model, &values[i]).unwrap());
            }
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    all.sort_by(f64::total_cmp);
    let range = all[all.len() * 95 / 100] - all[all.len() * 5 / 100];
    let (rec, said) = (mean(&closure_recorded), mean(&closure_said));
    assert!(closure_said.len() >= 5, "bilabials in the held-out takes: {}", closure_said.len());
    // The speaker's closure level: the recorded aperture at the bilabials' midpoints.
    assert!((said - rec).abs() < 0.15 * range, "said {said:.2} mm, recorded {rec:.2} mm, aperture range {range:.2} mm");
    for s in &closure_said {
        assert!(
            *s < all[all.len() / 2],
            "every said bilabial closes more than the median aperture: {s:.2} vs {:.2}",
            all[all.len() / 2]
        );
    }
}

/// Said frames of a phone string at 100 Hz with fixed durations.
fn say_string(phones: &[(&str, f64)]) -> (Vec<speech::TimedPhone>, Vec<f64>, Vec<Vec<f64>>) {
    let (model, speech) = built_in();
    let mut labels = Vec::new();
    let mut t = 0.0;
    for (p, d) in phones {
        labels.push((t, t + d, phone(p)));
        t += d;
    }
    let times: Vec<f64> = (0..=(t * 100.0).round() as usize).map(|f| f as f64 / 100.0).collect();
    let values = speech.say(model, &labels, &Voice::default(), t, &times);
    (labels, times, values)
}

#[test]
fn rounding_anticipates_the_rounded_vowel_over_the_consonants() {
    let (model, _) = built_in();
    let protrusion = Measure::lip_protrusion("L4", "L10");
    let (labels, times, values) =
        say_string(&[("sil", 0.3), ("IY", 0.2), ("S", 0.1), ("T", 0.08), ("UW", 0.2), ("sil", 0.3)]);
    let at = |t: f64| protrusion.on_model(model, &values[times.partition_point(|&x| x < t - 1e-9)]).unwrap();
    let (i_mid, u_mid) = (at(0.4), at(0.78));
    let moved = |t: f64| (at(t) - i_mid) / (u_mid - i_mid);
    assert!(u_mid - i_mid > 1.0, "/u/ protrudes the lips beyond /i/: {i_mid:.2} → {u_mid:.2} mm");
    // Benguerel & Cowan: the lips start toward /u/ during the consonants, not at its onset.
    let (s_end, u_onset) = (labels[2].1, labels[4].0);
    assert!(moved(s_end) > 0.15, "by the end of /s/ the lips have moved {:.0} % of the way", 100.0 * moved(s_end));
    assert!(moved(u_onset) > 0.4, "by /u/'s onset the lips have moved {:.0} % of the way", 100.0 * moved(u_onset));
}

#[test]
fn said_tracks_are_smooth_and_timed() {
    let (model, speech) = built_in();
    // The fastest gesture the takes it learned from show, per factor (σ per second).
    let mut fastest = vec![0.0f64; model.factors.len()];
    let reference = orient::signature(model);
    for take in builtin::speech_takes() {
        let (_, labels) = map_labels(&take.labels, PhoneSet::Arpabet).unwrap();
        let scored = speech::score_take(model, &reference, &take.recording.observed, &labels).unwrap();
        for w in scored.scores.windows(2).zip(scored.times.windows(2)) {
            for (k, f) in fastest.iter_mut().enumerate() {
                *f = f.max((w.0[1][k] - w.0[0][k]).abs() / (w.1[1] - w.1[0]));
            }
        }
    }
    for h in held_out(2301..2304) {
        let end = SpeechModel::duration(&h.labels, 1.0);
        let times: Vec<f64> = (0..=(end * 100.0) as usize).map(|f| f as f64 / 100.0).collect();
        let values = speech.say(model, &h.labels, &Voice::default(), end, &times);
        for k in 0..fastest.len() {
            let steepest = values.windows(2).map(|w| (w[1][k] - w[0][k]).abs() * 100.0).fold(0.0, f64::max);
            assert!(steepest <= fastest[k], "f{}: {steepest:.1} σ/s, the takes' fastest {:.1}", k + 1, fastest[k]);
        }
        // No held plateaus: every 50 ms inside the speech moves some factor.
        let (first, last) = (h.labels[1].0, h.labels[h.labels.len() - 2].1);
        for f in (first * 100.0) as usize..((last * 100.0) as usize).saturating_sub(5) {
            let change: f64 = (0..fastest.len()).map(|k| (values[f + 5][k] - values[f][k]).abs()).sum();
            assert!(change > 1e-3, "the face holds still at {:.2} s inside the speech", f as f64 / 100.0);
        }
        // Each long phone is approached within its interval: its midpoint is nearer its target
        // than its start is, on the factor it moves most.
        let params =
            |p: usize| speech.phones.iter().find(|m| m.phone == inventory().phones[p].symbol).unwrap().factors.clone();
        for &(s, e, p) in &h.labels {
            if e - s < 0.1 || p == inventory().silence() {
                continue;
            }
            let idx = |t: f64| ((t * 100.0).round() as usize).min(values.len() - 1);
            let (a, m) = (&values[idx(s)], &values[idx(0.5 * (s + e))]);
            let d = params(p);
            let k = (0..d.len())
                .max_by(|&i, &j| (d[i].target - a[i]).abs().total_cmp(&(d[j].target - a[j]).abs()))
                .unwrap();
            assert!(
                (m[k] - d[k].target).abs() < (a[k] - d[k].target).abs(),
                "{} at {s:.2} s does not approach its f{} target",
                inventory().phones[p].symbol,
                k + 1
            );
        }
    }
}

#[test]
fn exaggeration_offset_and_rate_do_what_they_say() {
    let (model, speech) = built_in();
    let labels = vec![(0.2, 0.3, phone("B")), (0.3, 0.5, phone("AA")), (0.5, 0.6, phone("M")), (0.6, 0.8, phone("UW"))];
    let times: Vec<f64> = (0..100).map(|f| f as f64 / 100.0).collect();
    let plain = speech.say(model, &labels, &Voice::default(), 1.0, &times);
    let rest = speech.rest();
    let bigger = speech.say(
        model,
        &labels,
        &Voice { exaggerate: 1.5, factor_gain: vec![("f4".into(), 2.0)], ..Voice::default() },
        1.0,
        &times,
    );
    for (a, b) in plain.iter().zip(&bigger) {
        for k in 0..a.len() {
            let gain = if k == 3 { 3.0 } else { 1.5 };
            assert!((b[k] - rest[k] - gain * (a[k] - rest[k])).abs() < 1e-9);
        }
    }
    // The face 40 ms late: the value at t is the plain one at t − 40 ms, frame times unchanged.
    let late = speech.say(model, &labels, &Voice { av_offset_s: 0.04, ..Voice::default() }, 1.0, &times);
    for f in 4..times.len() {
        for k in 0..late[f].len() {
            assert!((late[f][k] - plain[f - 4][k]).abs() < 1e-9, "frame {f}");
        }
    }
    // Half the rate: the labels take twice as long.
    assert_eq!(SpeechModel::duration(&labels, 0.5), 1.6);
    let slow_times: Vec<f64> = times.iter().map(|t| 2.0 * t).collect();
    let slow = speech.say(model, &labels, &Voice { rate: 0.5, ..Voice::default() }, 2.0, &slow_times);
    // A longer /a/ comes nearer its target at its midpoint (0.8 s slow, 0.4 s plain): its
    // neighbours are farther away.
    let aa = speech.phones.iter().find(|m| m.phone == "AA").unwrap().factors[0].target;
    assert!(
        (slow[40][0] - aa).abs() < (plain[40][0] - aa).abs(),
        "slow {} plain {} target {aa}",
        slow[40][0],
        plain[40][0]
    );
    let phone_gain =
        speech.say(model, &labels, &Voice { phone_gain: vec![("AA".into(), 1.0)], ..Voice::default() }, 1.0, &times);
    for (a, b) in phone_gain.iter().zip(&plain) {
        assert!(a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12), "a gain of 1 changes nothing");
    }
}

#[test]
fn hprc_a_speaker_held_out_is_said_from_the_other_two() {
    let Some(dir) = hprc_dir() else { return };
    let tmp = tempdir();
    let fit = |id: &str, markers: &str| {
        let out = tmp.path().join(format!("{}.json", &id[..3]));
        let input = dir.join(format!("{id}.ema.csv"));
        ok(&[&["fit", input.to_str().unwrap()][..], &HPRC_FIT, &["--markers", markers, "-o", out.to_str().unwrap()]]
            .concat());
        out
    };
    let (f01, m01, m04) = (
        fit("F01_B01_S01_R01_N", "UL,LL,ML,JAW,JAWL"),
        fit("M01_B01_S01_R01_N", "UL,LL,ML,JAW,JAWL"),
        fit("M04_B02_S44_R01_N", "UL,LL,JAW"),
    );
    let take = |m: &std::path::Path, id: &str| {
        format!(
            "{},{},{}",
            m.display(),
            dir.join(format!("{id}.ema.csv")).display(),
            dir.join(format!("{id}.phones.csv")).display()
        )
    };
    let speech_path = tmp.path().join("speech.json");
    ok(&[
        "learn-speech",
        "--take",
        &take(&m01, "M01_B01_S01_R01_N"),
        "--take",
        &take(&m04, "M04_B02_S44_R01_N"),
        "-o",
        speech_path.to_str().unwrap(),
    ]);
    let markers = tmp.path().join("markers.csv");
    let track = tmp.path().join("track.csv");
    let f01_id = "F01_B01_S01_R01_N";
    let wav = dir.join(format!("{f01_id}.wav"));
    ok(&[
        "speak",
        speech_path.to_str().unwrap(),
        "--labels",
        dir.join(format!("{f01_id}.phones.csv")).to_str().unwrap(),
        "--model",
        f01.to_str().unwrap(),
        "--audio",
        wav.to_str().unwrap(),
        "--markers",
        markers.to_str().unwrap(),
        "-o",
        track.to_str().unwrap(),
    ]);
    // The track lasts as long as the audio and is a track the other commands read.
    let t = Track::read(&track).unwrap();
    let duration = facefactor::output::wav_duration(&wav).unwrap();
    assert!((t.end_s() - duration).abs() <= 0.01, "track {} s, audio {duration} s", t.end_s());
    // Against F01's own recording: jaw height and lip aperture at every 10 ms.
    let recorded =
        facefactor::mocap::read(&dir.join(format!("{f01_id}.ema.csv")), &Default::default()).unwrap().markers;
    let said = facefactor::mocap::read(&markers, &Default::default()).unwrap().markers;
    let f01_model = FactorModel::load(&f01).unwrap();
    let prepared = facefactor::model::prepare_like(&f01_model, &recorded).unwrap().markers;
    for (measure, goal) in [(Measure::jaw_height("JAW"), 0.75), (Measure::lip_aperture("UL", "LL"), 0.75)] {
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for f in 0..prepared.frames().min(said.frames()) {
            if let (Some(x), Some(y)) = (measure.on_recording(&said, f), measure.on_recording(&prepared, f)) {
                a.push(x);
                b.push(y);
            }
        }
        let r = pearson(&a, &b);
        assert!(r >= goal, "F01 said from M01 and M04: {} r = {r:.3}", measure.name);
    }
}

#[test]
fn the_cli_refuses_what_it_cannot_say() {
    let dir = tempdir();
    let labels = dir.path().join("l.csv");
    std::fs::write(&labels, "start,end,label\n0,0.2,sil\n0.2,0.3,B\n0.3,0.5,XYZ\n").unwrap();
    let out =
        facefactor(&["speak", "--labels", labels.to_str().unwrap(), "-o", dir.path().join("t.csv").to_str().unwrap()]);
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && e.contains("l.csv") && e.contains("'XYZ'"), "{e}");
    assert!(!dir.path().join("t.csv").exists(), "nothing written on failure");
    std::fs::write(&labels, "start,end,label\n0,0.2,sil\n0.2,0.3,B\n").unwrap();
    let wav = dir.path().join("a.wav");
    let spec =
        hound::WavSpec { channels: 1, sample_rate: 8000, bits_per_sample: 16, sample_format: hound::SampleFormat::Int };
    let mut w = hound::WavWriter::create(&wav, spec).unwrap();
    for _ in 0..8000 {
        w.write_sample(0i16).unwrap();
    }
    w.finalize().unwrap();
    let out = facefactor(&[
        "speak",
        "--labels",
        labels.to_str().unwrap(),
        "--audio",
        wav.to_str().unwrap(),
        "--rate",
        "0.8",
        "-o",
        "t.csv",
    ]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("--rate"), "{}", String::from_utf8_lossy(&out.stderr));
    let out = facefactor(&["speak", "--labels", labels.to_str().unwrap(), "--exaggerate", "f9=2", "-o", "t.csv"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("'f9'"), "{}", String::from_utf8_lossy(&out.stderr));
    let out = facefactor(&["learn-speech", "--take", "a.json,b.c3d", "-o", "s.json"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("MODEL,RECORDING,LABELS"));
    // A face model where a speech model belongs.
    let (model, _) = built_in();
    let face = dir.path().join("face.json");
    model.save(&face).unwrap();
    let out = facefactor(&["speak", face.to_str().unwrap(), "--labels", labels.to_str().unwrap(), "-o", "t.csv"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("face model"), "{}", String::from_utf8_lossy(&out.stderr));
    // With the audio, the built-in speaker says the labels for the audio's whole second.
    let track = dir.path().join("t.csv");
    ok(&[
        "speak",
        "--labels",
        labels.to_str().unwrap(),
        "--audio",
        wav.to_str().unwrap(),
        "--fps",
        "50",
        "-o",
        track.to_str().unwrap(),
    ]);
    let t = Track::read(&track).unwrap();
    assert_eq!(t.end_s(), 1.0);
}

#[test]
fn synth_writes_labelled_takes_that_learn_speech_learns_from() {
    let dir = tempdir();
    let takes = dir.path().join("takes");
    ok(&["synth", "--speech", "3", "-o", takes.to_str().unwrap()]);
    let (model, _) = built_in();
    let face = dir.path().join("face.json");
    model.save(&face).unwrap();
    let mut args: Vec<String> = vec!["learn-speech".into()];
    for i in 1..=3 {
        let stem = takes.join(format!("take{i:02}"));
        let labels = read_labels(&stem.with_extension("TextGrid"), None).unwrap();
        assert!(labels.len() > 5 && labels[0].label == "sil", "{labels:?}");
        args.push("--take".into());
        args.push(format!(
            "{},{},{}",
            face.display(),
            stem.with_extension("c3d").display(),
            stem.with_extension("TextGrid").display()
        ));
    }
    let speech_path = dir.path().join("speech.json");
    args.extend(["-o".into(), speech_path.display().to_string()]);
    ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let speech = SpeechModel::load(&speech_path).unwrap();
    // The face model is recorded as seen from the speech model's folder.
    assert_eq!(speech.face_models[0].path.as_deref(), Some("face.json"));
    assert_eq!(speech.fit.takes, 3);
    assert_eq!(speech.phones.len(), inventory().phones.len());
    // --shrink draws every phone toward what its features predict: /s/ and /z/ share theirs (the
    // features do not tell voicing), so held hard to the prediction they say the same, and
    // learned from the takes alone they do not.
    let targets = |speech: &SpeechModel, phone: &str| -> Vec<f64> {
        let p = speech.phones.iter().find(|p| p.phone == phone).unwrap();
        assert!(p.tokens > 0, "{phone} is in the takes");
        p.factors.iter().map(|d| d.target).collect()
    };
    let apart = |speech: &SpeechModel| -> f64 {
        targets(speech, "S").iter().zip(targets(speech, "Z")).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
    };
    let shrunk_path = dir.path().join("shrunk.json");
    let mut shrunk_args = args.clone();
    shrunk_args.truncate(shrunk_args.len() - 2);
    shrunk_args.extend(["--shrink".into(), "1e6".into(), "-o".into(), shrunk_path.display().to_string()]);
    ok(&shrunk_args.iter().map(String::as_str).collect::<Vec<_>>());
    let shrunk = SpeechModel::load(&shrunk_path).unwrap();
    assert!(
        apart(&speech) > 0.05 && apart(&shrunk) < 0.01,
        "/s/ and /z/ {} apart, {} shrunk",
        apart(&speech),
        apart(&shrunk)
    );
    // Truncated, or a phone taken out by hand: refused with the file and what is wrong.
    let text = std::fs::read_to_string(&speech_path).unwrap();
    std::fs::write(&speech_path, &text[..text.len() / 2]).unwrap();
    let e = SpeechModel::load(&speech_path).unwrap_err().to_string();
    assert!(e.contains("speech.json:") && e.contains("EOF"), "{e}");
    let mut edited: serde_json::Value = serde_json::from_str(&text).unwrap();
    edited["phones"].as_array_mut().unwrap().retain(|p| p["phone"] != "UW");
    std::fs::write(&speech_path, edited.to_string()).unwrap();
    let e = SpeechModel::load(&speech_path).unwrap_err().to_string();
    assert!(e.contains("speech.json") && e.contains("phone UW is missing"), "{e}");
    // Another version is refused by name.
    let text = text.replacen("\"format_version\": 1", "\"format_version\": 9", 1);
    std::fs::write(&speech_path, text).unwrap();
    let e = SpeechModel::load(&speech_path).unwrap_err().to_string();
    assert!(e.contains("version 9"), "{e}");
}

#[test]
fn sequence_says_labels_and_its_manifest_records_how() {
    let dir = tempdir();
    let labels = dir.path().join("l.csv");
    std::fs::write(&labels, "start,end,label\n0,0.1,sil\n0.1,0.2,M\n0.2,0.45,AA1\n0.45,0.5,sp\n").unwrap();
    let frames = dir.path().join("frames");
    ok(&[
        "sequence",
        "--labels",
        labels.to_str().unwrap(),
        "--av-offset",
        "-40",
        "--exaggerate",
        "1.2",
        "--fps",
        "10",
        "--size",
        "64x48",
        "-o",
        frames.to_str().unwrap(),
    ]);
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(frames.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["frame_count"], 6, "0.5 s of labels at 10 frames/s");
    let speech = &manifest["speech"];
    assert_eq!(speech["voice"]["av_offset_s"], -0.04);
    assert_eq!(speech["voice"]["exaggerate"], 1.2);
    assert_eq!(speech["phoneset"], "arpabet");
    assert_eq!(speech["labels"]["path"], labels.to_str().unwrap());
    assert!(manifest["track"]["path"].is_null(), "the said track is no file");
    for i in 0..6 {
        assert!(frames.join(format!("frame_{i:06}.png")).exists());
    }
    // The same folder with another offset is another sequence.
    let out = facefactor(&[
        "sequence",
        "--labels",
        labels.to_str().unwrap(),
        "--fps",
        "10",
        "--size",
        "64x48",
        "-o",
        frames.to_str().unwrap(),
    ]);
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("speech"));
}
