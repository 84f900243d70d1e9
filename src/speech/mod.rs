//! Speech from labels: phone sets mapped onto one inventory, a coarticulation model of per-phone
//! targets in factor space, learned from labelled takes (each scored with its own face model), and
//! saying any labelled utterance as a track.

pub mod coarticulation;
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
pub use phoneset::{PhoneSet, TimedPhone, inventory};

#[derive(Debug, thiserror::Error)]
pub enum SpeechError {
    #[error(transparent)]
    Labels(#[from] LabelError),
    #[error("{}: {error}", path.display())]
    Phone { path: PathBuf, error: phoneset::PhoneError },
    #[error("{}: no phone labels", path.display())]
    Empty { path: PathBuf },
    #[error("preparing the recording as the model was: {0}")]
    Prep(#[from] crate::prep::PrepError),
    #[error("scoring the recording: {0}")]
    Score(#[from] crate::model::ScoreError),
}

/// Phone labels read from a file and mapped to the inventory: the set used and
/// `(start, end, phone)` in time order.
pub fn read_phones(path: &Path, tier: Option<&str>, set: PhoneSet) -> Result<(PhoneSet, Vec<TimedPhone>), SpeechError> {
    let intervals = anim::read_labels(path, tier)?;
    if intervals.is_empty() {
        return Err(SpeechError::Empty { path: path.into() });
    }
    phoneset::map_labels(&intervals, set).map_err(|error| SpeechError::Phone { path: path.into(), error })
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
    let signs = orient::signs(&orient::signature(model), reference);
    for row in &mut scores {
        row.iter_mut().zip(&signs).for_each(|(v, s)| *v *= s);
    }
    let end = labels.iter().map(|l| l.1).fold(0.0, f64::max);
    let segments = coarticulation::segments(labels, inventory().silence(), end);
    Ok(Take { segments, times, scores })
}
