//! Lips that meet but do not pass through each other.
//!
//! The model is linear and a recorded speaker's lips press together: in a bilabial, or with the jaw
//! closed past the closure, the lip markers come nearer than where they touch, because lip tissue
//! compresses. A face mesh has no tissue that compresses, so drawn as scored the lower lip goes
//! through the upper one. The lip markers' distance along their mean gap is linear in the scores
//! and reaches its contact value at the closure's scores `c`, which lie along its gradient (see
//! `model::lips`). So the contact is the plane `c·f = c·c` in score space, and `c·f > c·c` is past
//! it. Such a posture is moved back onto the plane by the lip factors alone: the jaw stays where
//! the recording or the track put it, and the lips close as far as they can.

use crate::model::{FactorKind, FactorModel};

/// The contact plane of a speaker's lips, in factor scores (σ).
#[derive(Clone, Debug, PartialEq)]
pub struct LipContact {
    /// The closure's scores: the plane's normal, and a point on it.
    closure: Vec<f32>,
    /// The factors that move to hold the contact (the lips' own).
    movable: Vec<bool>,
    /// `c·c`, and `c·c` over the movable factors alone.
    limit: f32,
    movable_norm2: f32,
}

impl LipContact {
    /// The contact of `model`'s speaker, held by its lip (principal) factors, where the fit
    /// recorded the lips' closure.
    pub fn of(model: &FactorModel) -> Option<LipContact> {
        let closure = model.lip_closure.as_ref()?;
        LipContact::new(&closure.scores, model.factors.iter().map(|f| f.kind == FactorKind::Principal).collect())
    }

    /// The contact at the closure's scores `closure`, held by the factors marked `movable`. None
    /// where those factors do not move the lips toward or apart from each other.
    pub fn new(closure: &[f64], movable: Vec<bool>) -> Option<LipContact> {
        let closure: Vec<f32> = closure.iter().map(|&c| c as f32).collect();
        let limit = closure.iter().map(|c| c * c).sum();
        let movable_norm2: f32 = closure.iter().zip(&movable).filter(|(_, m)| **m).map(|(c, _)| c * c).sum();
        (movable.len() == closure.len() && movable_norm2 > 1e-6 * limit).then_some(LipContact {
            closure,
            movable,
            limit,
            movable_norm2,
        })
    }

    /// The closure's scores: the posture in which the lips just meet.
    pub fn closure(&self) -> &[f32] {
        &self.closure
    }

    /// How far `values` lie past the contact (in units of `c·f`; 0 where the lips are apart).
    pub fn past(&self, values: &[f32]) -> f32 {
        (-self.apart(values)).max(0.0)
    }

    /// How far `values` hold the lips apart, `c·c − c·f` (negative past the contact; missing values
    /// are 0): linear in the scores, as the lips' distance is.
    pub fn apart(&self, values: &[f32]) -> f32 {
        let along: f32 = self.closure.iter().zip(values).map(|(c, f)| c * f).sum();
        self.limit - along
    }

    /// Moves `values` onto the contact plane where they lie past it, by the smallest change of the
    /// movable factors; postures with the lips apart are left as they are.
    pub fn hold(&self, values: &mut [f32]) {
        let past = self.past(values);
        if past > 0.0 {
            let step = past / self.movable_norm2;
            for ((f, c), m) in values.iter_mut().zip(&self.closure).zip(&self.movable) {
                if *m {
                    *f -= step * c;
                }
            }
        }
    }
}
