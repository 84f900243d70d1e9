//! Articulatory measures in millimetres, the way speech scientists read a recording: jaw height,
//! lip aperture (upper-lip minus lower-lip height), lip protrusion. Used to judge a said utterance
//! against a recorded one, on the model's markers or the recording's.

use crate::mocap::MarkerSet;
use crate::model::FactorModel;

/// A linear measure: Σ coefficient · coordinate (axis 0 x lateral, 1 y frontal, 2 z vertical).
#[derive(Clone, Debug)]
pub struct Measure {
    pub name: String,
    pub terms: Vec<(String, usize, f64)>,
}

impl Measure {
    pub fn new(name: &str, terms: &[(&str, usize, f64)]) -> Measure {
        Measure { name: name.into(), terms: terms.iter().map(|&(m, a, c)| (m.to_string(), a, c)).collect() }
    }

    /// Jaw height: the jaw marker's vertical position.
    pub fn jaw_height(jaw: &str) -> Measure {
        Measure::new("jaw height", &[(jaw, 2, 1.0)])
    }

    /// Lip aperture: upper-lip minus lower-lip height.
    pub fn lip_aperture(upper: &str, lower: &str) -> Measure {
        Measure::new("lip aperture", &[(upper, 2, 1.0), (lower, 2, -1.0)])
    }

    /// Lip protrusion: the mean frontal position of the two lips.
    pub fn lip_protrusion(upper: &str, lower: &str) -> Measure {
        Measure::new("lip protrusion", &[(upper, 1, 0.5), (lower, 1, 0.5)])
    }

    /// The measure on the markers `model` synthesises for factor values (None if the model lacks
    /// a coordinate it needs).
    pub fn on_model(&self, model: &FactorModel, values: &[f64]) -> Option<f64> {
        let x = model.synthesize(values);
        self.terms
            .iter()
            .map(|(m, a, c)| model.variables.iter().position(|v| &v.marker == m && v.axis == *a).map(|i| c * x[i]))
            .sum()
    }

    /// The measure on frame `f` of a recording (None where a marker is missing or absent).
    pub fn on_recording(&self, set: &MarkerSet, f: usize) -> Option<f64> {
        self.terms
            .iter()
            .map(|(m, a, c)| {
                let p = set.point(f, set.marker_index(m)?);
                p[*a].is_finite().then(|| c * p[*a])
            })
            .sum()
    }
}
