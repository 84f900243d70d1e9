//! Manipulations of a track, the classic stimulus sets: a factor frozen, scaled or offset, or only
//! the jaw (or only the lips) moving. They apply frame by frame, in the order given.

use serde::{Deserialize, Serialize};

use crate::model::{FactorKind, FactorModel};

/// Which factors `--only` keeps moving.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum FactorGroup {
    /// The arbitrary (jaw) factors.
    Jaw,
    /// The principal (lip) factors.
    Lips,
}

/// One manipulation, as the manifest records it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "op", rename_all = "lowercase")]
pub enum Manipulation {
    /// Hold the factors at `value` (σ; 0 is the speaker's mean posture).
    Freeze {
        /// The factors held.
        factors: Vec<String>,
        /// Where they are held.
        value: f64,
    },
    /// Multiply a factor's values.
    Scale {
        /// The factor.
        factor: String,
        /// The multiplier.
        by: f64,
    },
    /// Add to a factor's values (σ).
    Offset {
        /// The factor.
        factor: String,
        /// What is added.
        by: f64,
    },
    /// Freeze every factor outside the group at 0.
    Only {
        /// The group kept moving.
        group: FactorGroup,
    },
}

/// A manipulation that cannot be parsed or applied to the model.
#[derive(Debug, thiserror::Error)]
pub enum ManipulationError {
    /// A flag's value that does not parse.
    #[error("--{flag} `{text}`: {message}")]
    Syntax {
        /// The flag, without its dashes.
        flag: &'static str,
        /// Its value as given.
        text: String,
        /// What is wrong with it.
        message: String,
    },
    /// A factor the model does not have.
    #[error("the model has no factor `{name}` (it has {available})")]
    UnknownFactor {
        /// The name given.
        name: String,
        /// The model's factors, comma-separated.
        available: String,
    },
}

impl Manipulation {
    /// `--freeze f4,f5[=VALUE]`: one manipulation.
    pub fn parse_freeze(text: &str) -> Result<Manipulation, ManipulationError> {
        let (names, value) = match text.split_once('=') {
            Some((names, value)) => (names, number("freeze", text, value)?),
            None => (text, 0.0),
        };
        let factors: Vec<String> =
            names.split(',').map(str::trim).filter(|s| !s.is_empty()).map(String::from).collect();
        if factors.is_empty() {
            return Err(syntax("freeze", text, "expected factor names, e.g. f4,f5 or f4,f5=1.5"));
        }
        Ok(Manipulation::Freeze { factors, value })
    }

    /// `--scale f1=0.5,f4=2` or `--offset f4=-1`: one manipulation per factor.
    pub fn parse_each(flag: &'static str, text: &str) -> Result<Vec<Manipulation>, ManipulationError> {
        let mut out = Vec::new();
        for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let (name, value) = item.split_once('=').ok_or_else(|| syntax(flag, text, "expected NAME=VALUE"))?;
            let (factor, by) = (name.trim().to_string(), number(flag, text, value)?);
            out.push(if flag == "scale" {
                Manipulation::Scale { factor, by }
            } else {
                Manipulation::Offset { factor, by }
            });
        }
        if out.is_empty() {
            return Err(syntax(flag, text, "expected NAME=VALUE"));
        }
        Ok(out)
    }
}

fn syntax(flag: &'static str, text: &str, message: &str) -> ManipulationError {
    ManipulationError::Syntax { flag, text: text.into(), message: message.into() }
}

fn number(flag: &'static str, text: &str, value: &str) -> Result<f64, ManipulationError> {
    value.trim().parse::<f64>().ok().filter(|v| v.is_finite() && v.abs() <= super::track::MAX_SIGMA).ok_or_else(|| {
        let bound = super::track::MAX_SIGMA;
        syntax(flag, text, &format!("`{}` is not a number from -{bound} to {bound}", value.trim()))
    })
}

/// Manipulations resolved to a model's factor indices.
#[derive(Clone, Debug, Default)]
pub struct Manipulations {
    steps: Vec<Step>,
}

#[derive(Clone, Debug)]
enum Step {
    Set(Vec<usize>, f64),
    Scale(usize, f64),
    Offset(usize, f64),
}

impl Manipulations {
    /// The manipulations of `list`, in order, on `model`'s factors by index.
    pub fn resolve(list: &[Manipulation], model: &FactorModel) -> Result<Manipulations, ManipulationError> {
        let index = |name: &str| {
            model.factors.iter().position(|f| f.name == name).ok_or_else(|| ManipulationError::UnknownFactor {
                name: name.into(),
                available: model.factors.iter().map(|f| f.name.as_str()).collect::<Vec<_>>().join(", "),
            })
        };
        let steps = list
            .iter()
            .map(|m| {
                Ok(match m {
                    Manipulation::Freeze { factors, value } => {
                        Step::Set(factors.iter().map(|f| index(f)).collect::<Result<_, _>>()?, *value)
                    }
                    Manipulation::Scale { factor, by } => Step::Scale(index(factor)?, *by),
                    Manipulation::Offset { factor, by } => Step::Offset(index(factor)?, *by),
                    Manipulation::Only { group } => {
                        let keep = match group {
                            FactorGroup::Jaw => FactorKind::Jaw,
                            FactorGroup::Lips => FactorKind::Principal,
                        };
                        let others = (0..model.factors.len()).filter(|&k| model.factors[k].kind != keep).collect();
                        Step::Set(others, 0.0)
                    }
                })
            })
            .collect::<Result<_, ManipulationError>>()?;
        Ok(Manipulations { steps })
    }

    /// Applies every step, in order, to one frame's values.
    /// What the manipulations do to each of `factors` factors, as `value ↦ a · value + b`: each
    /// step maps one factor affinely, so their composition does too (and slopes scale by `a`).
    pub fn affine(&self, factors: usize) -> Vec<(f64, f64)> {
        let mut map = vec![(1.0, 0.0); factors];
        for step in &self.steps {
            match step {
                Step::Set(ks, v) => ks.iter().for_each(|&k| map[k] = (0.0, *v)),
                Step::Scale(k, by) => map[*k] = (map[*k].0 * by, map[*k].1 * by),
                Step::Offset(k, by) => map[*k].1 += by,
            }
        }
        map
    }

    /// Applies them, in order, to one frame's factor values.
    pub fn apply(&self, values: &mut [f64]) {
        for step in &self.steps {
            match step {
                Step::Set(ks, v) => ks.iter().for_each(|&k| values[k] = *v),
                Step::Scale(k, by) => values[*k] *= by,
                Step::Offset(k, by) => values[*k] += by,
            }
        }
    }
}
