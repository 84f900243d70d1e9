//! The naive baseline a learned speech model is judged against: each phone's mean scores at its
//! segments' midpoints in the takes, blended at each instant by Gaussians centred on the segments
//! (σ half the segment's length, at least 20 ms). No dynamics, no dominance: what a learner must
//! beat on a take it has not seen to have learned more than the phones' averages.

use super::coarticulation::Segment;
use super::learn::{Take, midpoint_scores};

/// The narrowest Gaussian a segment blends with (s).
const MIN_SIGMA_S: f64 = 0.02;
/// Segments farther than this many σ from an instant do not count.
const REACH_SIGMAS: f64 = 4.0;

/// Each inventory phone's mean midpoint scores (None where the takes never showed it).
#[derive(Clone, Debug)]
pub struct Baseline {
    means: Vec<Option<Vec<f64>>>,
}

impl Baseline {
    pub fn from_takes(takes: &[Take]) -> Baseline {
        let (_, midpoints) = midpoint_scores(takes);
        let means = midpoints
            .iter()
            .map(|m| {
                let first = m.first()?;
                Some((0..first.len()).map(|k| m.iter().map(|v| v[k]).sum::<f64>() / m.len() as f64).collect())
            })
            .collect();
        Baseline { means }
    }

    /// The scores at `times` for `segments`: the Gaussian-weighted mean of the means of the phones
    /// near each instant (phones never seen left out; the nearest seen one where none is near).
    pub fn say(&self, segments: &[Segment], times: &[f64]) -> Vec<Vec<f64>> {
        let known: Vec<(f64, f64, &Vec<f64>)> = segments
            .iter()
            .filter_map(|s| {
                let mean = self.means.get(s.phone)?.as_ref()?;
                Some((0.5 * (s.start_s + s.end_s), (0.5 * (s.end_s - s.start_s)).max(MIN_SIGMA_S), mean))
            })
            .collect();
        let width = known.first().map_or(0, |k| k.2.len());
        times
            .iter()
            .map(|&t| {
                let mut sum = vec![0.0; width];
                let mut total = 0.0;
                for &(centre, sigma, mean) in &known {
                    let z = (t - centre) / sigma;
                    if z.abs() > REACH_SIGMAS {
                        continue;
                    }
                    let w = (-0.5 * z * z).exp();
                    total += w;
                    sum.iter_mut().zip(mean).for_each(|(s, m)| *s += w * m);
                }
                if total > 0.0 {
                    sum.iter().map(|s| s / total).collect()
                } else {
                    known
                        .iter()
                        .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
                        .map_or(vec![0.0; width], |k| k.2.clone())
                }
            })
            .collect()
    }
}
