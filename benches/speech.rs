//! `cargo bench --bench speech`: how well and how fast the face says utterances from labels.
//!
//! 1. The synthetic speaker, held-out utterances: Pearson r and RMS (mm) between the said and the
//!    recorded jaw height, lip aperture and lip protrusion (the model's markers against the
//!    recording prepared as the model was), for the dominance model and the naive baseline.
//! 2. HPRC across speakers: learn from two speakers (each take scored with its own model), say the
//!    third's labels, compare with its recording (jaw height, lip aperture) and its scores; for
//!    the learner held back by several weights toward its features' predictions
//!    (`LearnOptions::shrink_frames`), beside the naive baseline.
//! 3. Speed: `say` on a 10-minute utterance at 100 frames/s; learning from 100 takes.

use std::path::Path;
use std::time::Instant;

use facefactor::mocap::{self, AxisMap, MarkerSet, ReadOptions};
use facefactor::model::{self, EigenMethod, FactorModel, FitConfig, Metric, Variable};
use facefactor::prep::{self, PrepConfig, Selection};
use facefactor::speech::baseline::Baseline;
use facefactor::speech::learn::{LearnOptions, SHRINK_FRAMES, learn_with};
use facefactor::speech::measure::Measure;
use facefactor::speech::orient::{self, Signature};
use facefactor::speech::{self, PhoneSet, SpeechModel, Take, Voice, inventory, pearson};
use facefactor::{builtin, synth};

/// Said and recorded values of each measure, pooled over utterances.
#[derive(Default)]
struct Pooled {
    said: Vec<Vec<f64>>,
    recorded: Vec<Vec<f64>>,
}

impl Pooled {
    fn add(&mut self, m: usize, said: f64, recorded: f64) {
        if self.said.len() <= m {
            self.said.resize(m + 1, Vec::new());
            self.recorded.resize(m + 1, Vec::new());
        }
        self.said[m].push(said);
        self.recorded[m].push(recorded);
    }

    fn r_rms(&self, m: usize) -> (f64, f64) {
        let (a, b) = (&self.said[m], &self.recorded[m]);
        let rms = (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt();
        (pearson(a, b), rms)
    }
}

/// One utterance to say: its face model, its recording prepared as the model was, its labels.
struct Utterance {
    model: FactorModel,
    prepared: MarkerSet,
    labels: Vec<(f64, f64, usize)>,
    take: Take,
}

fn utterance(model: &FactorModel, reference: &Signature, set: &MarkerSet, labels: Vec<(f64, f64, usize)>) -> Utterance {
    let prepared = model::prepare_like(model, set).expect("prepares").markers;
    let take = speech::score_take(model, reference, set, &labels).expect("scores");
    Utterance { model: model.clone(), prepared, labels, take }
}

/// Pools each measure (said by the speech model and by the baseline) against the recording.
fn judge(speech_model: &SpeechModel, base: &Baseline, u: &Utterance, measures: &[Measure], out: [&mut Pooled; 2]) {
    let end = SpeechModel::duration(&u.labels, 1.0);
    let frames: Vec<usize> = (0..u.prepared.frames()).filter(|&f| u.prepared.time_s(f) <= end).collect();
    let times: Vec<f64> = frames.iter().map(|&f| u.prepared.time_s(f)).collect();
    let said = speech_model.say(&u.model, &u.labels, &Voice::default(), end, &times);
    let signs = orient::signs(&orient::signature(&u.model), &speech_model.reference);
    let naive: Vec<Vec<f64>> = base
        .say(&u.take.segments, &times)
        .into_iter()
        .map(|v| v.iter().zip(&signs).map(|(x, s)| x * s).collect())
        .collect();
    let [ours, theirs] = out;
    for (i, &f) in frames.iter().enumerate() {
        for (m, measure) in measures.iter().enumerate() {
            let (Some(a), Some(b), Some(rec)) = (
                measure.on_model(&u.model, &said[i]),
                measure.on_model(&u.model, &naive[i]),
                measure.on_recording(&u.prepared, f),
            ) else {
                continue;
            };
            ours.add(m, a, rec);
            theirs.add(m, b, rec);
        }
    }
}

fn synthetic() {
    println!("## Synthetic speaker, held-out utterances");
    let (model, _) = builtin::speaker_model(&synth::SpeakerConfig::default()).expect("the built-in model");
    let start = Instant::now();
    let speech_model = builtin::speech_model(&model).expect("the built-in speech model");
    println!(
        "learned from {} takes ({} frames) in {:.2} s; coarticulation exponent c = {}",
        speech_model.fit.takes,
        speech_model.fit.frames,
        start.elapsed().as_secs_f64(),
        speech_model.coarticulation.shape.exponent
    );
    let reference = orient::signature(&model);
    let training: Vec<Take> = builtin::speech_takes()
        .iter()
        .map(|t| {
            let (_, l) = speech::phoneset::map_labels(&t.labels, PhoneSet::Arpabet).expect("labels");
            speech::score_take(&model, &reference, &t.recording.observed, &l).expect("scores")
        })
        .collect();
    let base = Baseline::from_takes(&training);
    let measures = [
        Measure::jaw_height(synth::JAW_MARKER),
        Measure::lip_aperture("L4", "L10"),
        Measure::lip_protrusion("L4", "L10"),
    ];
    let (mut ours, mut naive) = (Pooled::default(), Pooled::default());
    let mut held_out: Vec<synth::SpeechTake> = (1001..1011)
        .map(|seed| synth::speech_take(&synth::SpeakerConfig { seed, ..Default::default() }, None))
        .collect();
    let birch: Vec<String> = synth::SENTENCES[0].1.split_whitespace().map(str::to_string).collect();
    held_out.push(synth::speech_take(&synth::SpeakerConfig { seed: 100, ..Default::default() }, Some(&birch)));
    for t in &held_out {
        let (_, labels) = speech::phoneset::map_labels(&t.labels, PhoneSet::Arpabet).expect("labels");
        let u = utterance(&model, &reference, &t.recording.observed, labels);
        judge(&speech_model, &base, &u, &measures, [&mut ours, &mut naive]);
    }
    println!("| measure | r | RMS (mm) | baseline r | baseline RMS (mm) |\n|---|---|---|---|---|");
    for (m, measure) in measures.iter().enumerate() {
        let ((r, rms), (br, brms)) = (ours.r_rms(m), naive.r_rms(m));
        println!("| {} | {r:.3} | {rms:.2} | {br:.3} | {brms:.2} |", measure.name);
    }
}

fn hprc_model(path: &Path) -> (FactorModel, MarkerSet) {
    let raw = mocap::read(path, &ReadOptions::default()).expect("reads").markers;
    let set = AxisMap::parse("x=-y,y=x,z=z").expect("a map").apply(&raw).expect("maps");
    let markers: Vec<String> = ["UL", "LL", "ML", "JAW", "JAWL"]
        .iter()
        .filter(|m| set.marker_index(m).is_some())
        .map(|m| m.to_string())
        .collect();
    let config = PrepConfig { reference: Vec::new(), selection: Selection::Only(markers), ..Default::default() };
    let resolved = config.resolve(&set).expect("resolves");
    let prepared = prep::prepare(set.clone(), &resolved).expect("prepares");
    let fit = FitConfig {
        metric: Metric::Correlation,
        guides: ["z", "y", "x"].iter().map(|a| Variable::parse(&format!("JAW.{a}")).expect("a variable")).collect(),
        principal: 2,
        ica: 0,
        proxy_test: Vec::new(),
        eigen: EigenMethod::Auto,
    };
    (model::fit(&prepared, &resolved, None, &fit).expect("fits"), set)
}

fn hprc() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/hprc-ema");
    if !dir.exists() {
        println!("## HPRC: skipped ({} is absent)", dir.display());
        return;
    }
    println!("\n## HPRC across speakers (learn from two, say the third's labels)");
    let speakers = ["F01_B01_S01_R01_N", "M01_B01_S01_R01_N", "M04_B02_S44_R01_N"];
    let fitted: Vec<(FactorModel, MarkerSet)> =
        speakers.iter().map(|id| hprc_model(&dir.join(format!("{id}.ema.csv")))).collect();
    let labels = |id: &str| {
        speech::read_phones(&dir.join(format!("{id}.phones.csv")), None, PhoneSet::Auto, &Default::default())
            .expect("labels")
            .phones
    };
    let measures = [Measure::jaw_height("JAW"), Measure::lip_aperture("UL", "LL")];
    println!(
        "| held out | shrink (frames) | jaw r | jaw RMS (mm) | aperture r | aperture RMS (mm) | baseline jaw r | baseline aperture r | f1…f5 r |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    let mut shrinks = vec![0.0, 2.0, 5.0, 10.0, 20.0, 50.0];
    if !shrinks.contains(&SHRINK_FRAMES) {
        shrinks.push(SHRINK_FRAMES);
    }
    for (h, id) in speakers.iter().enumerate() {
        for &shrink in &shrinks {
            let training: Vec<usize> = (0..3).filter(|&i| i != h).collect();
            // The first training speaker's model says what each factor means.
            let reference = orient::signature(&fitted[training[0]].0);
            let takes: Vec<Take> = training
                .iter()
                .map(|&i| utterance(&fitted[i].0, &reference, &fitted[i].1, labels(speakers[i])).take)
                .collect();
            let learned = learn_with(&takes, &LearnOptions { shrink_frames: shrink }).expect("learns");
            let names = fitted[h].0.factors.iter().map(|f| f.name.clone()).collect();
            let speech_model = SpeechModel::from_learned(&learned, names, Vec::new(), reference.clone(), takes.len());
            let base = Baseline::from_takes(&takes);
            let (mut ours, mut naive) = (Pooled::default(), Pooled::default());
            // The held-out speaker's own orientation: its scores are compared as its model gives them.
            let own = orient::signature(&fitted[h].0);
            let u = utterance(&fitted[h].0, &own, &fitted[h].1, labels(id));
            judge(&speech_model, &base, &u, &measures, [&mut ours, &mut naive]);
            let u = &u;
            let said = speech_model.say(
                &u.model,
                &u.labels,
                &Voice::default(),
                SpeechModel::duration(&u.labels, 1.0),
                &u.take.times,
            );
            let factor_r: Vec<String> = (0..u.model.factors.len())
                .map(|k| {
                    let a: Vec<f64> = said.iter().map(|v| v[k]).collect();
                    let b: Vec<f64> = u.take.scores.iter().map(|v| v[k]).collect();
                    format!("{:.2}", pearson(&a, &b))
                })
                .collect();
            let ((jr, jrms), (ar, arms)) = (ours.r_rms(0), ours.r_rms(1));
            println!(
                "| {} | {shrink}{} | {jr:.3} | {jrms:.2} | {ar:.3} | {arms:.2} | {:.3} | {:.3} | {} |",
                &id[..3],
                if shrink == SHRINK_FRAMES { " (default)" } else { "" },
                naive.r_rms(0).0,
                naive.r_rms(1).0,
                factor_r.join(" ")
            );
        }
    }
}

fn speed() {
    println!("\n## Speed");
    let (model, _) = builtin::speaker_model(&synth::SpeakerConfig::default()).expect("the built-in model");
    let speech_model = builtin::speech_model(&model).expect("the built-in speech model");
    let reference = orient::signature(&model);
    // Ten minutes of random phones.
    let mut labels = Vec::new();
    let mut t = 0.0;
    let phones = inventory().phones.len();
    let mut i = 0usize;
    while t < 600.0 {
        let d = 0.05 + 0.1 * ((i * 7919) % 97) as f64 / 97.0;
        labels.push((t, t + d, (i * 31) % phones));
        t += d;
        i += 1;
    }
    let times: Vec<f64> = (0..=60_000).map(|f| f as f64 / 100.0).collect();
    let runs: Vec<f64> = (0..5)
        .map(|_| {
            let start = Instant::now();
            std::hint::black_box(speech_model.say(&model, &labels, &Voice::default(), 600.0, &times));
            start.elapsed().as_secs_f64()
        })
        .collect();
    println!(
        "say: 10 min ({} phones) at 100 frames/s: {:.3} s (best of 5)",
        labels.len(),
        runs.iter().cloned().fold(f64::MAX, f64::min)
    );
    let takes: Vec<Take> = (1..=100)
        .map(|seed| {
            let t = synth::speech_take(&synth::SpeakerConfig { seed, ..Default::default() }, None);
            let (_, l) = speech::phoneset::map_labels(&t.labels, PhoneSet::Arpabet).expect("labels");
            speech::score_take(&model, &reference, &t.recording.observed, &l).expect("scores")
        })
        .collect();
    let seconds: f64 = takes.iter().map(|t| t.times.last().copied().unwrap_or(0.0)).sum();
    let start = Instant::now();
    let learned = speech::learn(&takes).expect("learns");
    println!(
        "learn: 100 takes ({seconds:.0} s of speech, {} frames) in {:.2} s",
        learned.frames,
        start.elapsed().as_secs_f64()
    );
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    synthetic();
    hprc();
    speed();
}
