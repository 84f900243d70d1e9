//! The speech model file (versioned JSON, like the face model) and saying labels with it.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::coarticulation::{self, Dominance, Shape};
use super::learn::{Learned, Origin};
use super::orient::{self, Signature};
use super::phoneset::{TimedPhone, inventory};
use crate::model::FactorModel;

pub const FORMAT_VERSION: u32 = 1;

/// The silence's targets, from parameters in inventory order.
fn rest_of(params: &[Vec<Dominance>]) -> Vec<f64> {
    params[inventory().silence()].iter().map(|d| d.target).collect()
}
/// The `kind` every speech model file carries, so that a face model given in its place is named.
pub const KIND: &str = "facefactor speech model";

/// A face model the takes were scored with.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaceModelRef {
    /// The file as it was given (None: the built-in synthetic speaker's model).
    pub path: Option<String>,
    pub sha256: String,
    /// Takes scored with it.
    pub takes: usize,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Coarticulation {
    /// `cohen-massaro`: dominance-weighted targets.
    pub model: String,
    pub shape: Shape,
}

/// One phone of the inventory: per factor its dominance parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhoneModel {
    pub phone: String,
    pub origin: Origin,
    /// Segments of the phone in the takes.
    pub tokens: usize,
    pub factors: Vec<Dominance>,
    /// σ of each factor's score at the phone's midpoints (null with fewer than two tokens).
    pub spread: Vec<Option<f64>>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitSummary {
    pub takes: usize,
    pub frames: usize,
    /// Per factor on the takes: RMS error (σ) and Pearson r.
    pub rms: Vec<f64>,
    pub r: Vec<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeechModel {
    pub format_version: u32,
    pub kind: String,
    /// The factors' names, in the face models' order.
    pub factors: Vec<String>,
    pub face_models: Vec<FaceModelRef>,
    /// What each factor means: the first face model's loadings (mm per σ) on its coordinates. A
    /// take or a face whose factor points the other way on the shared coordinates is turned.
    pub reference: Signature,
    pub coarticulation: Coarticulation,
    /// Every phone of the inventory.
    pub phones: Vec<PhoneModel>,
    pub fit: FitSummary,
}

/// Bounds on a speech model's parameters, far beyond what any learned model holds but short of
/// what overflows when a track is said: a target of 100 σ, a dominance of e^100, a fall-off of
/// e^20 per second.
const MAX_TARGET_SIGMA: f64 = 100.0;
const MAX_LOG_MAGNITUDE: f64 = 100.0;
const MAX_LOG_RATE: f64 = 20.0;

#[derive(Debug, thiserror::Error)]
pub enum SpeechModelError {
    #[error("{}: {error}", path.display())]
    Io { path: PathBuf, error: std::io::Error },
    #[error("{}:{line}: {message}", path.display())]
    Json { path: PathBuf, line: usize, message: String },
    #[error("{}: {message}", path.display())]
    Invalid { path: PathBuf, message: String },
}

/// How to say an utterance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Voice {
    /// Every factor's excursion from rest is multiplied by this…
    pub exaggerate: f64,
    /// …and by its own gain (factor name → gain)…
    pub factor_gain: Vec<(String, f64)>,
    /// …and each phone's target's excursion by the phone's (inventory symbol → gain).
    pub phone_gain: Vec<(String, f64)>,
    /// Speaking rate: label times are divided by it (0.8 is slower).
    pub rate: f64,
    /// The face lags the audio by this (negative: leads), seconds.
    pub av_offset_s: f64,
}

impl Default for Voice {
    fn default() -> Voice {
        Voice { exaggerate: 1.0, factor_gain: Vec::new(), phone_gain: Vec::new(), rate: 1.0, av_offset_s: 0.0 }
    }
}

impl SpeechModel {
    pub fn from_learned(
        learned: &Learned,
        factors: Vec<String>,
        face_models: Vec<FaceModelRef>,
        reference: Signature,
        takes: usize,
    ) -> SpeechModel {
        let inv = inventory();
        SpeechModel {
            format_version: FORMAT_VERSION,
            kind: KIND.into(),
            factors,
            face_models,
            reference,
            coarticulation: Coarticulation { model: "cohen-massaro".into(), shape: learned.shape },
            phones: (0..inv.phones.len())
                .map(|p| PhoneModel {
                    phone: inv.phones[p].symbol.clone(),
                    origin: learned.origin[p],
                    tokens: learned.tokens[p],
                    factors: learned.params[p].clone(),
                    spread: learned.spread[p].clone(),
                })
                .collect(),
            fit: FitSummary { takes, frames: learned.frames, rms: learned.rms.clone(), r: learned.r.clone() },
        }
    }

    pub fn save(&self, path: &Path) -> Result<(), SpeechModelError> {
        let text = serde_json::to_string_pretty(self).expect("a speech model serialises");
        crate::fsutil::write_atomically(path, |w| w.write_all(text.as_bytes()))
            .map_err(|error| SpeechModelError::Io { path: path.into(), error })
    }

    pub fn load(path: &Path) -> Result<SpeechModel, SpeechModelError> {
        let text = crate::text::read(path).map_err(|error| SpeechModelError::Io { path: path.into(), error })?;
        SpeechModel::from_json(path, &text)
    }

    pub fn from_json(path: &Path, text: &str) -> Result<SpeechModel, SpeechModelError> {
        let invalid = |message: String| SpeechModelError::Invalid { path: path.into(), message };
        crate::text::json_keys_unique(text).map_err(|e| SpeechModelError::Json {
            path: path.into(),
            line: e.line(),
            message: e.to_string(),
        })?;
        let value: serde_json::Value = serde_json::from_str(text).map_err(|e| SpeechModelError::Json {
            path: path.into(),
            line: e.line(),
            message: e.to_string(),
        })?;
        match value.get("kind").and_then(|k| k.as_str()) {
            Some(KIND) => {}
            _ if value.get("factors").and_then(|f| f.get(0)).is_some_and(|f| f.get("loading").is_some()) => {
                return Err(invalid(
                    "this is a face model (from `fit`), not a speech model (from `learn-speech`)".into(),
                ));
            }
            _ => return Err(invalid(format!("not a speech model (no \"kind\": \"{KIND}\")"))),
        }
        if let Some(v) = value.get("format_version").and_then(|v| v.as_u64())
            && v != u64::from(FORMAT_VERSION)
        {
            return Err(invalid(format!("format version {v}; this facefactor reads version {FORMAT_VERSION}")));
        }
        // From the text again, so that an error has its line and the field's JSON path.
        let mut reader = serde_json::Deserializer::from_str(text);
        let model: SpeechModel = serde_path_to_error::deserialize(&mut reader).map_err(|e| {
            let field = e.path().to_string();
            let inner = e.into_inner();
            SpeechModelError::Json { path: path.into(), line: inner.line(), message: format!("{field}: {inner}") }
        })?;
        model.check().map_err(invalid)?;
        Ok(model)
    }

    /// What loading refuses: a phone of the inventory missing, factor counts that disagree,
    /// numbers that are not finite, a shape that cannot be evaluated.
    pub fn check(&self) -> Result<(), String> {
        let k = self.factors.len();
        if k == 0 {
            return Err("no factors".into());
        }
        if self.reference.len() != k {
            return Err(format!("the reference describes {} factors, the model has {k}", self.reference.len()));
        }
        let s = self.coarticulation.shape;
        if self.coarticulation.model != "cohen-massaro" {
            return Err(format!(
                "coarticulation model `{}` (this facefactor knows cohen-massaro)",
                self.coarticulation.model
            ));
        }
        if !(s.exponent > 0.0
            && s.exponent <= 4.0
            && s.reach_s > 0.0
            && s.reach_s.is_finite()
            && s.plateau_after_s >= 0.0)
        {
            return Err(format!("coarticulation shape {s:?} is out of range"));
        }
        for p in &inventory().phones {
            let Some(i) = self.phones.iter().position(|m| m.phone == p.symbol) else {
                return Err(format!("phones: phone {} is missing", p.symbol));
            };
            let m = &self.phones[i];
            if m.factors.len() != k {
                return Err(format!("phones[{i}] ({}): {} factors, the model has {k}", p.symbol, m.factors.len()));
            }
            for (f, d) in m.factors.iter().enumerate() {
                let field = |name: &str, value: f64, bound: f64| {
                    if value.is_finite() && value.abs() <= bound {
                        Ok(())
                    } else {
                        Err(format!(
                            "phones[{i}].factors[{f}].{name} ({}): {} is out of range (|value| ≤ {bound})",
                            p.symbol,
                            crate::numbers::readable(value)
                        ))
                    }
                };
                field("target", d.target, MAX_TARGET_SIGMA)?;
                field("log_magnitude", d.log_magnitude, MAX_LOG_MAGNITUDE)?;
                field("log_rate[0]", d.log_rate[0], MAX_LOG_RATE)?;
                field("log_rate[1]", d.log_rate[1], MAX_LOG_RATE)?;
            }
        }
        Ok(())
    }

    /// Dominance parameters in inventory order.
    fn params(&self) -> Vec<Vec<Dominance>> {
        inventory()
            .phones
            .iter()
            .map(|p| self.phones.iter().find(|m| m.phone == p.symbol).expect("checked on load").factors.clone())
            .collect()
    }

    /// The rest pose: the silence's targets.
    pub fn rest(&self) -> Vec<f64> {
        rest_of(&self.params())
    }

    /// How long `labels` last when said at `rate`.
    pub fn duration(labels: &[TimedPhone], rate: f64) -> f64 {
        labels.iter().map(|l| l.1).fold(0.0, f64::max) / rate
    }

    /// The factors of `face` at `times` (ascending, seconds) for `labels` (seconds, inventory
    /// phones), lasting `end_s` (after the rate is applied).
    pub fn say(
        &self,
        face: &FactorModel,
        labels: &[TimedPhone],
        voice: &Voice,
        end_s: f64,
        times: &[f64],
    ) -> Vec<Vec<f64>> {
        let inv = inventory();
        let mut params = self.params();
        let rest = rest_of(&params);
        for (phone, gain) in &voice.phone_gain {
            if let Some(p) = inv.index(phone) {
                for (d, r) in params[p].iter_mut().zip(&rest) {
                    d.target = r + gain * (d.target - r);
                }
            }
        }
        let gains: Vec<f64> = self
            .factors
            .iter()
            .map(|f| voice.exaggerate * voice.factor_gain.iter().filter(|g| &g.0 == f).map(|g| g.1).product::<f64>())
            .collect();
        let scaled: Vec<TimedPhone> = labels.iter().map(|&(a, b, p)| (a / voice.rate, b / voice.rate, p)).collect();
        let segments = coarticulation::segments(&scaled, inv.silence(), end_s.max(0.0));
        let shifted: Vec<f64> = times.iter().map(|t| t - voice.av_offset_s).collect();
        let mut values = coarticulation::evaluate(&segments, &self.coarticulation.shape, &params, &shifted);
        let signs = orient::signs(&orient::signature(face), &self.reference);
        for v in &mut values {
            for (((x, r), g), s) in v.iter_mut().zip(&rest).zip(&gains).zip(&signs) {
                *x = s * (r + g * (*x - r));
            }
        }
        values
    }
}
