//! Learning the dominance model from labelled takes: per factor, Levenberg–Marquardt on the squared
//! error between the blended targets and the recorded scores, with the analytic Jacobian and weak
//! priors (targets toward the phone's midpoint mean, magnitudes toward 1, rates toward a 60 ms
//! fall-off); phones no take showed get parameters predicted from their phonological features.

use faer::Mat;
use faer::prelude::Solve;
use rayon::prelude::*;

use super::coarticulation::{self, Dominance, Pull, Segment, Shape};
use super::phoneset::inventory;
use crate::model::pearson;

/// One take as the learner sees it: its segments and its scored frames.
#[derive(Clone, Debug)]
pub struct Take {
    pub segments: Vec<Segment>,
    /// Frame times, ascending, seconds.
    pub times: Vec<f64>,
    /// Scores per frame, σ units.
    pub scores: Vec<Vec<f64>>,
}

/// Where a phone's parameters come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Origin {
    /// Fitted on the takes.
    Learned,
    /// Predicted from phonological features (the takes never showed the phone).
    Features,
}

#[derive(Clone, Debug)]
pub struct Learned {
    pub shape: Shape,
    /// Per inventory phone, per factor.
    pub params: Vec<Vec<Dominance>>,
    pub origin: Vec<Origin>,
    /// Segments of each phone in the takes.
    pub tokens: Vec<usize>,
    /// σ of each factor at the phone's midpoints (None with fewer than two tokens).
    pub spread: Vec<Vec<Option<f64>>>,
    /// Frames fitted, and per factor the fit's RMS (σ) and Pearson r over them.
    pub frames: usize,
    pub rms: Vec<f64>,
    pub r: Vec<f64>,
}

#[derive(Debug, thiserror::Error)]
pub enum LearnError {
    #[error("no take has scored frames inside its labels")]
    NoFrames,
    #[error(
        "only silence has scored frames ({silence} of its tokens): no speech phone's midpoint falls on a scored frame (are the labels on another time base than the recordings?)"
    )]
    OnlySilence { silence: usize },
    #[error("the takes have {0} and {1} factors: pool takes whose models have the same number of factors")]
    FactorCount(usize, usize),
}

/// The rate the learner samples the takes at: speech motion is low-passed at 10 Hz, so 50 Hz
/// loses nothing and halves the work of 100 Hz recordings.
const LEARN_RATE_HZ: f64 = 50.0;
/// Prior weights, in frames' worth of squared error.
const PRIOR_TARGET: f64 = 1.0;
const PRIOR_MAGNITUDE: f64 = 0.5;
const PRIOR_RATE: f64 = 1.0;
/// The fall-off time the rates are drawn toward.
const FALL_OFF_S: f64 = 0.06;
const ITERATIONS: usize = 50;

/// The functional forms tried; the one with the smaller error on the takes is kept.
pub fn candidate_shapes() -> Vec<Shape> {
    [1.0, 2.0].map(|exponent| Shape { exponent, ..Shape::default() }).to_vec()
}

/// A frame's segments in reach, which do not depend on the parameters.
struct Frame {
    near: Vec<(usize, f64, usize)>,
    y: Vec<f64>,
}

struct Prepared<'a> {
    take: &'a Take,
    frames: Vec<Frame>,
}

fn prepare<'a>(takes: &'a [Take], shape: &Shape) -> Vec<Prepared<'a>> {
    takes
        .iter()
        .map(|take| {
            let mut window = coarticulation::Window::new(&take.segments, *shape);
            let (first, last) = match (take.segments.first(), take.segments.last()) {
                (Some(a), Some(b)) => (a.start_s, b.end_s),
                _ => (0.0, -1.0),
            };
            let mut next = f64::NEG_INFINITY;
            let mut frames = Vec::new();
            for (t, y) in take.times.iter().zip(&take.scores) {
                if *t < first || *t > last || *t < next - 1e-9 {
                    continue;
                }
                next = t + 1.0 / LEARN_RATE_HZ;
                let mut near = Vec::new();
                window.at(*t, &mut near);
                frames.push(Frame { near, y: y.clone() });
            }
            Prepared { take, frames }
        })
        .collect()
}

/// The prior mean of ln θ for an exponent.
fn rate_prior(shape: &Shape) -> f64 {
    -shape.exponent * FALL_OFF_S.ln()
}

/// A Gaussian prior on every fitted phone's parameters: their means, and the weights (in frames'
/// worth of squared error) of the target, the log magnitude and each log rate.
struct Prior {
    means: Vec<Dominance>,
    weights: [f64; 3],
}

impl Prior {
    fn of(&self, p: &[Dominance]) -> f64 {
        let [wt, wm, wr] = self.weights;
        p.iter()
            .zip(&self.means)
            .map(|(d, m)| {
                wt * (d.target - m.target).powi(2)
                    + wm * (d.log_magnitude - m.log_magnitude).powi(2)
                    + wr * d.log_rate.iter().zip(&m.log_rate).map(|(b, c)| (b - c).powi(2)).sum::<f64>()
            })
            .sum()
    }
}

/// Fits one factor: `slot[phone]` is the phone's place among the fitted ones, `start` their
/// starting parameters. Returns the parameters and the data's squared error.
fn fit_factor(
    data: &[Prepared],
    shape: &Shape,
    k: usize,
    slot: &[Option<usize>],
    start: Vec<Dominance>,
    prior: &Prior,
) -> (Vec<Dominance>, f64) {
    let n = start.len() * 4;
    let b0 = rate_prior(shape);
    // Fall-offs stay between 30 ms and 1.2 s (for c = 1): faster would be a jump.
    let (a_lim, b_lim) = ((-6.0, 6.0), (b0 - 3.0, b0 + 0.7));
    let sse = |p: &[Dominance], jac: Option<(&mut Mat<f64>, &mut Vec<f64>)>| -> f64 {
        let get = |phone: usize| slot[phone].map_or(ZERO, |j| p[j]);
        let mut pull: Vec<Pull> = Vec::new();
        let mut total = 0.0;
        let (mut grad, mut touched, mut marked) = (vec![0.0; n], Vec::<usize>::new(), vec![false; n]);
        let mut jac = jac;
        for d in data {
            for f in &d.frames {
                coarticulation::pulls(&d.take.segments, shape, &f.near, get, &mut pull);
                let value = coarticulation::blend(&d.take.segments, &pull, get);
                let r = value - f.y[k];
                total += r * r;
                let Some((jtj, jtr)) = jac.as_mut() else { continue };
                let den: f64 = pull.iter().map(|q| q.dominance).sum();
                if den <= 0.0 {
                    continue;
                }
                for q in &pull {
                    let Some(j) = slot[d.take.segments[q.segment].phone] else { continue };
                    let w = q.dominance / den;
                    let pulls_by = w * (p[j].target - value);
                    for (c, v) in [(4 * j, w), (4 * j + 1, pulls_by), (4 * j + 2 + q.side, -pulls_by * q.decay)] {
                        if !marked[c] {
                            marked[c] = true;
                            touched.push(c);
                        }
                        grad[c] += v;
                    }
                }
                for &a in &touched {
                    jtr[a] += grad[a] * r;
                    for &b in &touched {
                        jtj[(a, b)] += grad[a] * grad[b];
                    }
                }
                for &a in &touched {
                    grad[a] = 0.0;
                    marked[a] = false;
                }
                touched.clear();
            }
        }
        total
    };
    let mut p = start;
    let mut loss = sse(&p, None) + prior.of(&p);
    let mut mu = 1e-3;
    for _ in 0..ITERATIONS {
        let (mut jtj, mut jtr) = (Mat::<f64>::zeros(n, n), vec![0.0; n]);
        sse(&p, Some((&mut jtj, &mut jtr)));
        let [wt, wm, wr] = prior.weights;
        for (j, (d, m)) in p.iter().zip(&prior.means).enumerate() {
            let terms = [
                (4 * j, wt, d.target - m.target),
                (4 * j + 1, wm, d.log_magnitude - m.log_magnitude),
                (4 * j + 2, wr, d.log_rate[0] - m.log_rate[0]),
                (4 * j + 3, wr, d.log_rate[1] - m.log_rate[1]),
            ];
            for (c, w, dev) in terms {
                jtj[(c, c)] += w;
                jtr[c] += w * dev;
            }
        }
        let mut improved = false;
        for _ in 0..8 {
            let mut a = jtj.clone();
            for c in 0..n {
                a[(c, c)] += mu * jtj[(c, c)].max(1e-9);
            }
            let mut step = Mat::<f64>::from_fn(n, 1, |i, _| -jtr[i]);
            a.partial_piv_lu().solve_in_place(step.as_mut());
            let trial: Vec<Dominance> = p
                .iter()
                .enumerate()
                .map(|(j, d)| Dominance {
                    target: d.target + step[(4 * j, 0)],
                    log_magnitude: (d.log_magnitude + step[(4 * j + 1, 0)]).clamp(a_lim.0, a_lim.1),
                    log_rate: [0, 1].map(|s| (d.log_rate[s] + step[(4 * j + 2 + s, 0)]).clamp(b_lim.0, b_lim.1)),
                })
                .collect();
            let trial_loss = sse(&trial, None) + prior.of(&trial);
            if trial_loss.is_finite() && trial_loss < loss {
                let relative = (loss - trial_loss) / loss.max(1e-300);
                p = trial;
                loss = trial_loss;
                mu = (mu / 3.0).max(1e-9);
                improved = relative > 1e-6;
                break;
            }
            mu *= 4.0;
        }
        if !improved {
            break;
        }
    }
    let data_loss = sse(&p, None);
    (p, data_loss)
}

const ZERO: Dominance = Dominance { target: 0.0, log_magnitude: -30.0, log_rate: [0.0, 0.0] };

/// Per inventory phone: its segments in `takes`, and the scores at those midpoints that fall on a
/// scored frame (the nearest within half the segment and 20 ms).
pub fn midpoint_scores(takes: &[Take]) -> (Vec<usize>, Vec<Vec<Vec<f64>>>) {
    let phones = inventory().phones.len();
    let mut tokens = vec![0usize; phones];
    let mut midpoints: Vec<Vec<Vec<f64>>> = vec![Vec::new(); phones];
    for take in takes {
        for s in &take.segments {
            tokens[s.phone] += 1;
            let mid = 0.5 * (s.start_s + s.end_s);
            let at = take.times.partition_point(|&t| t < mid);
            let nearest = [at.saturating_sub(1), at]
                .into_iter()
                .filter(|&i| i < take.times.len())
                .min_by(|&a, &b| (take.times[a] - mid).abs().total_cmp(&(take.times[b] - mid).abs()));
            if let Some(i) = nearest.filter(|&i| (take.times[i] - mid).abs() <= 0.5 * (s.end_s - s.start_s) + 0.02) {
                midpoints[s.phone].push(take.scores[i].clone());
            }
        }
    }
    (tokens, midpoints)
}

/// How the learner is held back from fitting its takes too closely.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LearnOptions {
    /// After the first fit, every phone is fitted again with its parameters drawn toward those its
    /// features predict, with this weight (frames' worth of squared error): a phone with a few
    /// tokens (a few frames each) stays near its features' prediction, one with many follows its
    /// data. 0: the first fit, drawn only toward its midpoints' mean.
    pub shrink_frames: f64,
}

impl Default for LearnOptions {
    fn default() -> LearnOptions {
        LearnOptions { shrink_frames: SHRINK_FRAMES }
    }
}

/// [`LearnOptions::shrink_frames`] by default.
pub const SHRINK_FRAMES: f64 = 0.0;

/// Learns the dominance model from `takes` (each scored with its own face model, all with the same
/// number of factors).
pub fn learn(takes: &[Take]) -> Result<Learned, LearnError> {
    learn_with(takes, &LearnOptions::default())
}

/// [`learn`] with `options`.
pub fn learn_with(takes: &[Take], options: &LearnOptions) -> Result<Learned, LearnError> {
    let inv = inventory();
    let factors = takes.iter().find_map(|t| t.scores.first().map(Vec::len)).ok_or(LearnError::NoFrames)?;
    if let Some(t) = takes.iter().flat_map(|t| &t.scores).find(|s| s.len() != factors) {
        return Err(LearnError::FactorCount(factors, t.len()));
    }
    // Per phone: the tokens and the scores at their midpoints (the targets' starting points).
    let phones = inv.phones.len();
    let (tokens, midpoints) = midpoint_scores(takes);
    let seen: Vec<usize> = (0..phones).filter(|&p| !midpoints[p].is_empty()).collect();
    if seen.is_empty() {
        return Err(LearnError::NoFrames);
    }
    if seen == [inv.silence()] {
        return Err(LearnError::OnlySilence { silence: midpoints[inv.silence()].len() });
    }
    let mut slot = vec![None; phones];
    for (j, &p) in seen.iter().enumerate() {
        slot[p] = Some(j);
    }
    let mean = |p: usize, k: usize| midpoints[p].iter().map(|v| v[k]).sum::<f64>() / midpoints[p].len() as f64;
    let spread: Vec<Vec<Option<f64>>> = (0..phones)
        .map(|p| {
            (0..factors)
                .map(|k| {
                    let m = &midpoints[p];
                    (m.len() > 1).then(|| {
                        let mu = mean(p, k);
                        (m.iter().map(|v| (v[k] - mu).powi(2)).sum::<f64>() / (m.len() - 1) as f64).sqrt()
                    })
                })
                .collect()
        })
        .collect();

    // Every candidate form, every factor (independent problems, in parallel).
    let mut best: Option<(f64, Shape, Vec<Vec<Dominance>>)> = None;
    for shape in candidate_shapes() {
        let data = prepare(takes, &shape);
        let b0 = rate_prior(&shape);
        let fitted: Vec<(Vec<Dominance>, f64)> = (0..factors)
            .into_par_iter()
            .map(|k| {
                let means: Vec<Dominance> = seen
                    .iter()
                    .map(|&p| Dominance { target: mean(p, k), log_magnitude: 0.0, log_rate: [b0, b0] })
                    .collect();
                let prior = Prior { means: means.clone(), weights: [PRIOR_TARGET, PRIOR_MAGNITUDE, PRIOR_RATE] };
                fit_factor(&data, &shape, k, &slot, means, &prior)
            })
            .collect();
        let total: f64 = fitted.iter().map(|f| f.1).sum();
        if best.as_ref().is_none_or(|b| total < b.0) {
            best = Some((total, shape, fitted.into_iter().map(|f| f.0).collect()));
        }
    }
    let (_, shape, mut by_factor) = best.expect("at least one candidate shape");

    // Seen phones keep their fit, drawn toward what their features predict where asked; the others
    // are predicted from their features.
    let mut predicted = predict_unseen(&seen, &tokens, &by_factor, factors);
    if options.shrink_frames > 0.0 {
        let data = prepare(takes, &shape);
        let w = options.shrink_frames;
        by_factor = (0..factors)
            .into_par_iter()
            .map(|k| {
                let means: Vec<Dominance> = seen.iter().map(|&p| predicted[p][k]).collect();
                let prior = Prior { means, weights: [w, w, w] };
                fit_factor(&data, &shape, k, &slot, by_factor[k].clone(), &prior).0
            })
            .collect();
        predicted = predict_unseen(&seen, &tokens, &by_factor, factors);
    }
    let params: Vec<Vec<Dominance>> = (0..phones)
        .map(|p| match slot[p] {
            Some(j) => (0..factors).map(|k| by_factor[k][j]).collect(),
            None => predicted[p].clone(),
        })
        .collect();
    let origin = (0..phones).map(|p| if slot[p].is_some() { Origin::Learned } else { Origin::Features }).collect();

    let (frames, rms, r) = goodness(takes, &shape, &params, factors);
    Ok(Learned { shape, params, origin, tokens, spread, frames, rms, r })
}

/// Ridge regression of every parameter on the phonological features over the seen phones
/// (weighted by their tokens), evaluated for every phone of the inventory.
fn predict_unseen(
    seen: &[usize],
    tokens: &[usize],
    by_factor: &[Vec<Dominance>],
    factors: usize,
) -> Vec<Vec<Dominance>> {
    let inv = inventory();
    let x: Vec<Vec<f64>> = (0..inv.phones.len()).map(|p| inv.features(p)).collect();
    let width = x[0].len();
    let outputs = 4 * factors;
    let mut xtx = Mat::<f64>::zeros(width, width);
    let mut xty = Mat::<f64>::zeros(width, outputs);
    for (j, &p) in seen.iter().enumerate() {
        let w = (tokens[p] as f64).sqrt();
        let y: Vec<f64> = (0..factors)
            .flat_map(|k| {
                let d = by_factor[k][j];
                [d.target, d.log_magnitude, d.log_rate[0], d.log_rate[1]]
            })
            .collect();
        for a in 0..width {
            for b in 0..width {
                xtx[(a, b)] += w * x[p][a] * x[p][b];
            }
            for (o, &yo) in y.iter().enumerate() {
                xty[(a, o)] += w * x[p][a] * yo;
            }
        }
    }
    // Ridge on everything but the constant, so a feature no seen phone has predicts nothing.
    for a in 0..width {
        xtx[(a, a)] += if a == 0 { 1e-6 } else { 0.5 };
    }
    xtx.partial_piv_lu().solve_in_place(xty.as_mut());
    (0..inv.phones.len())
        .map(|p| {
            (0..factors)
                .map(|k| {
                    let at = |o: usize| (0..width).map(|a| x[p][a] * xty[(a, 4 * k + o)]).sum::<f64>();
                    Dominance { target: at(0), log_magnitude: at(1), log_rate: [at(2), at(3)] }
                })
                .collect()
        })
        .collect()
}

/// Frames, RMS and Pearson r per factor of the model on the takes (at their own frames).
pub fn goodness(
    takes: &[Take],
    shape: &Shape,
    params: &[Vec<Dominance>],
    factors: usize,
) -> (usize, Vec<f64>, Vec<f64>) {
    let (mut predicted, mut measured): (Vec<Vec<f64>>, Vec<Vec<f64>>) = (vec![vec![]; factors], vec![vec![]; factors]);
    for take in takes {
        let (first, last) = match (take.segments.first(), take.segments.last()) {
            (Some(a), Some(b)) => (a.start_s, b.end_s),
            _ => continue,
        };
        let keep: Vec<usize> =
            (0..take.times.len()).filter(|&i| take.times[i] >= first && take.times[i] <= last).collect();
        let times: Vec<f64> = keep.iter().map(|&i| take.times[i]).collect();
        let values = coarticulation::evaluate(&take.segments, shape, params, &times);
        for (v, &i) in values.iter().zip(&keep) {
            for k in 0..factors {
                predicted[k].push(v[k]);
                measured[k].push(take.scores[i][k]);
            }
        }
    }
    let frames = predicted.first().map_or(0, Vec::len);
    let rms = (0..factors)
        .map(|k| {
            let e: f64 = predicted[k].iter().zip(&measured[k]).map(|(a, b)| (a - b).powi(2)).sum();
            (e / frames.max(1) as f64).sqrt()
        })
        .collect();
    let r = (0..factors).map(|k| pearson(&predicted[k], &measured[k])).collect();
    (frames, rms, r)
}
