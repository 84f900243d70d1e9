//! Speech from labels: phone sets mapped onto one inventory, a coarticulation model of per-phone
//! targets in factor space, learned from labelled takes (each scored with its own face model), and
//! saying any labelled utterance as a track.

pub mod baseline;
pub mod coarticulation;
pub mod contact;
pub mod learn;
pub mod measure;
pub mod model;
pub mod orient;
pub mod phoneset;

use std::path::{Path, PathBuf};

use crate::anim::{self, LabelError};
use crate::mocap::MarkerSet;
use crate::model::FactorModel;

pub use crate::model::pearson;
pub use coarticulation::{Dominance, Segment, Shape};
pub use learn::{Learned, Origin, Take, learn};
pub use model::{FaceModelRef, SpeechModel, SpeechModelError, Voice};
pub use phoneset::{PhoneSet, TimedPhone, UnknownLabels, inventory};

#[derive(Debug, thiserror::Error)]
pub enum SpeechError {
    #[error(transparent)]
    Labels(#[from] LabelError),
    #[error("{}: {error}", path.display())]
    Phone { path: PathBuf, error: phoneset::PhoneError },
    #[error("{}: no phone labels (no labelled interval)", path.display())]
    Empty { path: PathBuf },
    #[error("preparing the recording as the model was: {0}")]
    Prep(#[from] crate::prep::PrepError),
    #[error("scoring the recording: {0}")]
    Score(#[from] crate::model::ScoreError),
    #[error(
        "the face model shares no marker coordinate with the first take's model in factor(s) {}: their signs cannot be matched, so the takes cannot be pooled (fit both on the same markers)",
        factors.iter().map(|k| format!("f{}", k + 1)).collect::<Vec<_>>().join(", ")
    )]
    Unmatched { factors: Vec<usize> },
}

/// Phone labels read from a file and mapped to the inventory (labels no set knows as `unknown`
/// says): the set used, `(start, end, phone)`
/// in time order, and what was assumed in reading them (see [`anim::LabelFile`]).
pub fn read_phones(
    path: &Path,
    tier: Option<&str>,
    set: PhoneSet,
    unknown: &UnknownLabels,
) -> Result<PhoneLabels, SpeechError> {
    let file = anim::read_label_file(path, tier)?;
    if file.intervals.is_empty() {
        return Err(SpeechError::Empty { path: path.into() });
    }
    let (used, phones, read_as) = phoneset::map_labels_with(&file.intervals, set, unknown)
        .map_err(|error| SpeechError::Phone { path: path.into(), error })?;
    let mut notes = file.notes;
    let warnings = if read_as.is_empty() {
        Vec::new()
    } else {
        vec![format!("{}: labels no phone set knows, read as: {}", path.display(), read_as.join(", "))]
    };
    if set == PhoneSet::Auto {
        let also = inventory().also_valid(file.intervals.iter().map(|i| i.label.as_str()), used);
        if !also.is_empty() {
            let names: Vec<String> = also.iter().map(|s| s.name().to_string()).collect();
            notes.push(format!(
                "{}: labels read as {} (every one is valid {} too; choose with --phoneset)",
                path.display(),
                used.name(),
                names.join(" and ")
            ));
        }
    }
    Ok(PhoneLabels { set: used, phones, notes, warnings })
}

/// Phone labels mapped to the inventory.
#[derive(Clone, Debug)]
pub struct PhoneLabels {
    pub set: PhoneSet,
    pub phones: Vec<TimedPhone>,
    pub notes: Vec<String>,
    /// The labels no set knew and what they were read as (see [`UnknownLabels`]).
    pub warnings: Vec<String>,
}

/// A take for the learner: the recording prepared and scored as `model` was fitted, its factors
/// turned to agree with `reference` (the first take's model), its labels as segments over the
/// recording.
pub fn score_take(
    model: &FactorModel,
    reference: &orient::Signature,
    set: &MarkerSet,
    labels: &[TimedPhone],
) -> Result<Take, SpeechError> {
    let prepared = crate::model::prepare_like(model, set)?;
    let (times, mut scores) = crate::model::scored_rows(model, &prepared)?;
    let signature = orient::signature(model);
    let unmatched = orient::unmatched(&signature, reference);
    if !unmatched.is_empty() {
        return Err(SpeechError::Unmatched { factors: unmatched });
    }
    let signs = orient::signs(&signature, reference);
    for row in &mut scores {
        row.iter_mut().zip(&signs).for_each(|(v, s)| *v *= s);
    }
    let end = labels.iter().map(|l| l.1).fold(0.0, f64::max);
    let segments = coarticulation::segments(labels, inventory().silence(), end);
    Ok(Take { segments, times, scores })
}
