//! What a factor means across face models: its loadings in millimetres on named coordinates.
//! Principal factors have an arbitrary sign, so two speakers' f4 may point opposite ways; takes
//! are pooled, and utterances said, only after each model's factors are turned to agree with the
//! speech model's reference on the coordinates both have.

use std::collections::BTreeMap;

use crate::model::FactorModel;

/// Per factor: coordinate (`NAME.axis`) → loading in mm per σ.
pub type Signature = Vec<BTreeMap<String, f64>>;

pub fn signature(model: &FactorModel) -> Signature {
    (0..model.factors.len())
        .map(|k| model.variables.iter().map(|v| v.label()).zip(model.loading_mm(k)).collect())
        .collect()
}

/// +1 or −1 per factor of `model`: the sign that makes its loadings agree with `reference` on
/// the coordinates both have (+1 where they share none).
pub fn signs(model: &Signature, reference: &Signature) -> Vec<f64> {
    model
        .iter()
        .enumerate()
        .map(|(k, own)| {
            let Some(theirs) = reference.get(k) else { return 1.0 };
            let dot: f64 = own.iter().filter_map(|(name, a)| theirs.get(name).map(|b| a * b)).sum();
            if dot < 0.0 { -1.0 } else { 1.0 }
        })
        .collect()
}

/// The factors of `model` (by index) that share no coordinate with the same factor of
/// `reference`: their signs cannot be matched, so speech learned with one model cannot drive the
/// other, nor be pooled with it.
pub fn unmatched(model: &Signature, reference: &Signature) -> Vec<usize> {
    model
        .iter()
        .zip(reference)
        .enumerate()
        .filter(|(_, (own, theirs))| !own.keys().any(|name| theirs.contains_key(name)))
        .map(|(k, _)| k)
        .collect()
}
