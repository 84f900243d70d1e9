//! The built-in default model: the synthetic speaker prepared and fitted as `facefactor demo` fits
//! it (aligned on the skull markers, neck excluded, jaw factors guided by E7, two lip factors, the
//! lips' closure from L4 and L10), so a command without a model, the tests and the benchmarks share
//! one recipe.

use crate::model::{self, EigenMethod, FactorModel, FitConfig, FitError, Metric, Variable};
use crate::prep::{self, PrepConfig, PrepError, Prepared, Selection};
use crate::synth::{self, SpeakerConfig};

#[derive(Debug, thiserror::Error)]
pub enum BuiltinError {
    #[error("preparing the synthetic speaker: {0}")]
    Prep(#[from] PrepError),
    #[error("fitting the synthetic speaker: {0}")]
    Fit(#[from] FitError),
}

pub fn speaker_prep_config() -> PrepConfig {
    PrepConfig {
        reference: synth::REFERENCE.iter().map(|s| s.to_string()).collect(),
        selection: Selection::Exclude(synth::NECK.iter().map(|s| s.to_string()).collect()),
        ..Default::default()
    }
}

pub fn speaker_fit_config() -> FitConfig {
    FitConfig {
        metric: Metric::Correlation,
        guides: ["z", "y", "x"]
            .iter()
            .map(|a| Variable::parse(&format!("{}.{a}", synth::JAW_MARKER)).expect("a valid variable"))
            .collect(),
        principal: 2,
        ica: 5,
        proxy_test: synth::CHIN.iter().map(|s| s.to_string()).collect(),
        eigen: EigenMethod::Auto,
    }
}

/// Generates the speaker with `config` and fits it.
pub fn speaker_model(config: &SpeakerConfig) -> Result<(FactorModel, Prepared), BuiltinError> {
    let set = synth::generate(config).observed;
    let resolved = speaker_prep_config().resolve(&set)?;
    let prepared = prep::prepare(set, &resolved)?;
    let mut model = model::fit(&prepared, &resolved, None, &speaker_fit_config())?;
    // The default head is built with its lips meeting, as the speaker's rest has them; its mean
    // posture has them 5.6 mm further apart, and drawn as the mesh's own shape every closing
    // movement pushed the lower lip through the upper one.
    model.lip_closure = model::lips::closure(&model, &prepared, synth::LIPS[0], synth::LIPS[1]);
    Ok((model, prepared))
}

/// Random phone strings the built-in speech model learns from (besides all sentences but the
/// first, which the demo says unheard).
pub const SPEECH_TAKES: u64 = 40;

/// The synthetic speaker's labelled takes the built-in speech model is learned from: random
/// strings (seeds 1…) and every sentence of [`synth::SENTENCES`] but the first.
pub fn speech_takes() -> Vec<synth::SpeechTake> {
    let config = |seed| SpeakerConfig { seed, ..SpeakerConfig::default() };
    let mut takes: Vec<synth::SpeechTake> = (1..=SPEECH_TAKES).map(|s| synth::speech_take(&config(s), None)).collect();
    for (i, (_, phones)) in synth::SENTENCES.iter().enumerate().skip(1) {
        let phones: Vec<String> = phones.split_whitespace().map(str::to_string).collect();
        takes.push(synth::speech_take(&config(100 + i as u64), Some(&phones)));
    }
    takes
}

#[derive(Debug, thiserror::Error)]
pub enum BuiltinSpeechError {
    #[error("the synthetic speaker's takes: {0}")]
    Take(#[from] crate::speech::SpeechError),
    #[error("learning the synthetic speaker's speech: {0}")]
    Learn(#[from] crate::speech::learn::LearnError),
}

/// The built-in speech model: `model` (the built-in face model) scoring [`speech_takes`], learned.
pub fn speech_model(model: &FactorModel) -> Result<crate::speech::SpeechModel, BuiltinSpeechError> {
    let takes = speech_takes();
    let reference = crate::speech::orient::signature(model);
    let scored = takes
        .iter()
        .map(|t| {
            let (_, labels) = crate::speech::phoneset::map_labels(&t.labels, crate::speech::PhoneSet::Arpabet)
                .map_err(|error| crate::speech::SpeechError::Phone { path: "synthetic take".into(), error })?;
            crate::speech::score_take(model, &reference, &t.recording.observed, &labels)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let learned = crate::speech::learn(&scored)?;
    let face = crate::speech::FaceModelRef {
        path: None,
        sha256: crate::output::sha256_hex(&serde_json::to_vec(model).expect("a model serialises")),
        takes: scored.len(),
    };
    let names = model.factors.iter().map(|f| f.name.clone()).collect();
    Ok(crate::speech::SpeechModel::from_learned(&learned, names, vec![face], reference, scored.len()))
}
