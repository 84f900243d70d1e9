//! Cohen & Massaro's coarticulation model (1993): every phone segment pulls each factor toward its
//! target with a dominance that peaks at the segment and falls off exponentially before it
//! (anticipation) and after it (carry-over); the factor is the dominance-weighted mean of the
//! targets of all segments near the instant:
//!
//! ```text
//! D_s(t) = α_p exp(−θ_p^± τ_s(t)^c) · taper(τ_s),   F(t) = Σ_s D_s(t) T_p / Σ_s D_s(t)
//! ```
//!
//! with p the phone of segment s, τ_s the time from the segment's centre (less a plateau for long
//! segments, so that a long pause rests throughout) and θ⁻/θ⁺ before and after the centre. A phone
//! with a high α holds its target against its neighbours (bilabial closure); a low α lets them
//! through (rounding spreading over /s t/ toward /u/). The taper brings every dominance to zero at
//! `reach_s`, so that the sum is over a few neighbours and stays smooth where a segment enters it.

use serde::{Deserialize, Serialize};

/// One phone's parameters for one factor.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dominance {
    /// The target, σ units.
    pub target: f64,
    /// ln α: how strongly the phone holds its target against its neighbours.
    pub log_magnitude: f64,
    /// ln θ⁻ and ln θ⁺ (θ in 1/s^c): how fast the dominance falls off before and after the segment.
    pub log_rate: [f64; 2],
}

/// The functional form shared by all phones.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Shape {
    /// c, the exponent of the time distance (1: Cohen & Massaro's exponential; 2: Gaussian).
    pub exponent: f64,
    /// A segment longer than twice this holds a plateau of its length less `2 · plateau_after_s`.
    pub plateau_after_s: f64,
    /// No dominance reaches farther than this from its segment's plateau.
    pub reach_s: f64,
}

impl Default for Shape {
    fn default() -> Shape {
        Shape { exponent: 1.0, plateau_after_s: 0.1, reach_s: 0.5 }
    }
}

/// One labelled phone in time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    pub start_s: f64,
    pub end_s: f64,
    pub phone: usize,
}

/// Segments covering `[0, end_s]`: the labels in order, with silence in every gap, before the first
/// and after the last (so that a pause rests the face), overlaps cut at the later label's start.
pub fn segments(labels: &[super::TimedPhone], silence: usize, end_s: f64) -> Vec<Segment> {
    let mut out: Vec<Segment> = Vec::with_capacity(labels.len() + 2);
    let mut at = 0.0f64;
    for &(start, end, phone) in labels {
        let start = start.max(at);
        if start > at + 1e-6 {
            out.push(Segment { start_s: at, end_s: start, phone: silence });
        }
        if end > start {
            out.push(Segment { start_s: start, end_s: end, phone });
            at = end;
        }
    }
    if end_s > at + 1e-6 || out.is_empty() {
        out.push(Segment { start_s: at, end_s: end_s.max(at + 1e-3), phone: silence });
    }
    // Neighbouring silences are one pause.
    out.dedup_by(|b, a| {
        let merge = a.phone == silence && b.phone == silence;
        if merge {
            a.end_s = b.end_s;
        }
        merge
    });
    out
}

/// A segment's pull at one instant: its index, its dominance D, the side (0 before the centre,
/// 1 after) and θ τ^c (for the derivative by ln θ).
#[derive(Clone, Copy, Debug)]
pub struct Pull {
    pub segment: usize,
    pub dominance: f64,
    pub side: usize,
    pub decay: f64,
}

/// Walks instants in ascending order over sorted segments, keeping the window of those in reach.
pub struct Window<'a> {
    segments: &'a [Segment],
    shape: Shape,
    first: usize,
}

impl<'a> Window<'a> {
    pub fn new(segments: &'a [Segment], shape: Shape) -> Window<'a> {
        Window { segments, shape, first: 0 }
    }

    /// The segments in reach at `t` (not before the previous call's `t`), as (index, τ, side).
    /// The first and the last segment rest on: the utterance's edges hold their pose.
    pub fn at(&mut self, t: f64, out: &mut Vec<(usize, f64, usize)>) {
        out.clear();
        let reach = self.shape.reach_s;
        let last = self.segments.len().saturating_sub(1);
        while self.first < last && self.segments[self.first].end_s + reach <= t {
            self.first += 1;
        }
        for (i, s) in self.segments.iter().enumerate().skip(self.first) {
            if i > 0 && s.start_s - reach >= t {
                break;
            }
            let (from, to) = plateau(s, &self.shape);
            let (from, to) =
                (if i == 0 { f64::NEG_INFINITY } else { from }, if i == last { f64::INFINITY } else { to });
            let tau = (from - t).max(t - to).max(0.0);
            if tau < reach {
                out.push((i, tau, usize::from(t > to)));
            }
        }
    }
}

/// Where a segment's dominance is at its peak: its centre, or for a segment longer than
/// `2 · plateau_after_s` the stretch that leaves that much at each end.
fn plateau(s: &Segment, shape: &Shape) -> (f64, f64) {
    let half = 0.5 * (s.end_s - s.start_s);
    let inset = half.min(shape.plateau_after_s);
    (s.start_s + inset, s.end_s - inset)
}

/// The pulls of the segments in reach for one factor; `params[phone]` is that phone's dominance.
pub fn pulls(
    segments: &[Segment],
    shape: &Shape,
    near: &[(usize, f64, usize)],
    params: impl Fn(usize) -> Dominance,
    out: &mut Vec<Pull>,
) {
    out.clear();
    for &(s, tau, side) in near {
        let p = params(segments[s].phone);
        let taper = {
            let u = tau / shape.reach_s;
            (1.0 - u * u).powi(2)
        };
        let decay = p.log_rate[side].exp() * tau.powf(shape.exponent);
        let dominance = (p.log_magnitude - decay).exp() * taper;
        out.push(Pull { segment: s, dominance, side, decay });
    }
}

/// The dominance-weighted mean of the targets (0 where nothing is in reach, which segments that
/// cover the time never allow).
pub fn blend(segments: &[Segment], pulls: &[Pull], params: impl Fn(usize) -> Dominance) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for p in pulls {
        num += p.dominance * params(segments[p.segment].phone).target;
        den += p.dominance;
    }
    if den > 0.0 { num / den } else { 0.0 }
}

/// Every factor at the instants `times` (ascending): `params[phone][factor]`.
pub fn evaluate(segments: &[Segment], shape: &Shape, params: &[Vec<Dominance>], times: &[f64]) -> Vec<Vec<f64>> {
    let factors = params.first().map_or(0, Vec::len);
    let mut window = Window::new(segments, *shape);
    let (mut near, mut pull) = (Vec::new(), Vec::new());
    times
        .iter()
        .map(|&t| {
            window.at(t, &mut near);
            (0..factors)
                .map(|k| {
                    pulls(segments, shape, &near, |p| params[p][k], &mut pull);
                    blend(segments, &pull, |p| params[p][k])
                })
                .collect()
        })
        .collect()
}
