//! The phonetic analysis the factors exist for: each phone's factor scores at its temporal
//! midpoint and over its whole interval, gathered over one or more recordings.

use crate::anim::Interval;

/// One phone token's scores.
#[derive(Clone, Debug)]
pub struct Token {
    pub label: String,
    /// Scores of the scored frame nearest the midpoint (within half a frame), if any.
    pub midpoint: Option<Vec<f64>>,
    /// Scores of every scored frame inside the interval.
    pub frames: Vec<Vec<f64>>,
}

/// Per-phone statistics of every factor's score (σ units).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PhoneStats {
    pub label: String,
    /// Tokens with a midpoint score.
    pub count: usize,
    pub midpoint_mean: Vec<f64>,
    pub midpoint_sd: Vec<f64>,
    /// Frames inside the phone's intervals.
    pub frames: usize,
    pub interval_mean: Vec<f64>,
    pub interval_sd: Vec<f64>,
}

/// The tokens of one recording: `times` are the scored frames' times (ascending), `scores` their
/// factor values, `rate_hz` the frame rate.
pub fn tokens(intervals: &[Interval], times: &[f64], scores: &[Vec<f64>], rate_hz: f64) -> Vec<Token> {
    intervals
        .iter()
        .map(|iv| {
            let mid = 0.5 * (iv.start_s + iv.end_s);
            let at = times.partition_point(|&t| t < mid);
            let nearest = [at.checked_sub(1), Some(at)]
                .into_iter()
                .flatten()
                .filter(|&i| i < times.len())
                .min_by(|&a, &b| (times[a] - mid).abs().total_cmp(&(times[b] - mid).abs()));
            let midpoint =
                nearest.filter(|&i| (times[i] - mid).abs() <= 0.5 / rate_hz + 1e-9).map(|i| scores[i].clone());
            let (from, to) = (times.partition_point(|&t| t < iv.start_s), times.partition_point(|&t| t < iv.end_s));
            Token { label: iv.label.clone(), midpoint, frames: scores[from..to].to_vec() }
        })
        .collect()
}

fn mean_sd(rows: &[&Vec<f64>], k: usize) -> (Vec<f64>, Vec<f64>) {
    let n = rows.len() as f64;
    let mean: Vec<f64> = (0..k).map(|c| rows.iter().map(|r| r[c]).sum::<f64>() / n).collect();
    let sd = (0..k)
        .map(|c| {
            if rows.len() > 1 {
                (rows.iter().map(|r| (r[c] - mean[c]).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
            } else {
                0.0
            }
        })
        .collect();
    (mean, sd)
}

/// Statistics per phone label, in order of first appearance; `factors` is the number of scores.
/// A phone with no scored frame at any token's midpoint (or inside any interval) gets `NaN`s.
pub fn summarize(tokens: &[Token], factors: usize) -> Vec<PhoneStats> {
    let mut labels: Vec<&str> = Vec::new();
    for t in tokens {
        if !labels.contains(&t.label.as_str()) {
            labels.push(&t.label);
        }
    }
    labels
        .into_iter()
        .map(|label| {
            let of: Vec<&Token> = tokens.iter().filter(|t| t.label == label).collect();
            let mids: Vec<&Vec<f64>> = of.iter().filter_map(|t| t.midpoint.as_ref()).collect();
            let frames: Vec<&Vec<f64>> = of.iter().flat_map(|t| t.frames.iter()).collect();
            let stats = |rows: &[&Vec<f64>]| {
                if rows.is_empty() {
                    (vec![f64::NAN; factors], vec![f64::NAN; factors])
                } else {
                    mean_sd(rows, factors)
                }
            };
            let (midpoint_mean, midpoint_sd) = stats(&mids);
            let (interval_mean, interval_sd) = stats(&frames);
            PhoneStats {
                label: label.to_string(),
                count: mids.len(),
                midpoint_mean,
                midpoint_sd,
                frames: frames.len(),
                interval_mean,
                interval_sd,
            }
        })
        .collect()
}

/// The statistics as CSV: `phone,count,frames,f1_mid_mean,f1_mid_sd,...,f1_int_mean,f1_int_sd,...`.
pub fn to_csv(stats: &[PhoneStats], names: &[String]) -> String {
    let mut out = String::from("phone,count,frames");
    for n in names {
        out.push_str(&format!(",{n}_mid_mean,{n}_mid_sd"));
    }
    for n in names {
        out.push_str(&format!(",{n}_int_mean,{n}_int_sd"));
    }
    out.push('\n');
    for s in stats {
        let label = if s.label.contains(',') || s.label.contains('"') {
            format!("\"{}\"", s.label.replace('"', "\"\""))
        } else {
            s.label.clone()
        };
        out.push_str(&format!("{label},{},{}", s.count, s.frames));
        for c in 0..names.len() {
            out.push_str(&format!(",{:.6},{:.6}", s.midpoint_mean[c], s.midpoint_sd[c]));
        }
        for c in 0..names.len() {
            out.push_str(&format!(",{:.6},{:.6}", s.interval_mean[c], s.interval_sd[c]));
        }
        out.push('\n');
    }
    out
}
