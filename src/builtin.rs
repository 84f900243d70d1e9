//! The built-in default model: the synthetic speaker prepared and fitted as `facefactor demo` fits
//! it (aligned on the skull markers, neck excluded, jaw factors guided by E7, two lip factors), so a
//! command without a model, the tests and the benchmarks share one recipe.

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
    let model = model::fit(&prepared, &resolved, None, &speaker_fit_config())?;
    Ok((model, prepared))
}
