//! Zero-phase low-pass: a 4th-order Butterworth as two biquads (bilinear transform with
//! pre-warping), run forward and backward over each contiguous run of samples.

/// One second-order section, normalised so that a0 = 1.
#[derive(Clone, Copy, Debug)]
pub struct Biquad {
    pub b: [f64; 3],
    pub a: [f64; 2],
}

/// The two sections of a 4th-order Butterworth low-pass with cut-off `cutoff_hz` at `rate_hz`.
pub fn butterworth4(cutoff_hz: f64, rate_hz: f64) -> [Biquad; 2] {
    let k = (std::f64::consts::PI * cutoff_hz / rate_hz).tan();
    // Analog prototype sections s² + c s + 1, with c = 2 sin((2i − 1)π / 8).
    [1.0f64, 3.0].map(|i| {
        let c = 2.0 * (i * std::f64::consts::PI / 8.0).sin();
        let a0 = 1.0 + c * k + k * k;
        Biquad {
            b: [k * k / a0, 2.0 * k * k / a0, k * k / a0],
            a: [(2.0 * k * k - 2.0) / a0, (1.0 - c * k + k * k) / a0],
        }
    })
}

/// Samples of odd extension at each end (as scipy's filtfilt for this filter: 3 × (2·2 + 1)).
const PAD: usize = 15;

fn run_sections(sections: &[Biquad; 2], x: &mut [f64]) {
    for s in sections {
        // Transposed direct form II, started in the steady state of the first sample (DC gain 1).
        let x0 = x[0];
        let (mut z1, mut z2) = ((1.0 - s.b[0]) * x0, (s.b[2] - s.a[1]) * x0);
        for v in x.iter_mut() {
            let input = *v;
            let y = s.b[0] * input + z1;
            z1 = s.b[1] * input - s.a[0] * y + z2;
            z2 = s.b[2] * input - s.a[1] * y;
            *v = y;
        }
    }
}

/// Filters `x` forward and backward in place, with odd extension at both ends.
/// Runs of fewer than 4 samples are left as they are.
pub fn filtfilt(sections: &[Biquad; 2], x: &mut [f64], scratch: &mut Vec<f64>) {
    let n = x.len();
    if n < 4 {
        return;
    }
    let pad = PAD.min(n - 1);
    scratch.clear();
    let (first, last) = (x[0], x[n - 1]);
    scratch.extend((1..=pad).rev().map(|i| 2.0 * first - x[i]));
    scratch.extend_from_slice(x);
    scratch.extend((1..=pad).map(|i| 2.0 * last - x[n - 1 - i]));
    run_sections(sections, scratch);
    scratch.reverse();
    run_sections(sections, scratch);
    scratch.reverse();
    x.copy_from_slice(&scratch[pad..pad + n]);
}

/// Filters each contiguous run of finite samples of a series; `NaN`s stay where they are.
pub fn filter_runs(sections: &[Biquad; 2], series: &mut [f64], scratch: &mut Vec<f64>) {
    let mut start = 0;
    while start < series.len() {
        if !series[start].is_finite() {
            start += 1;
            continue;
        }
        let end = series[start..].iter().position(|v| !v.is_finite()).map_or(series.len(), |p| start + p);
        filtfilt(sections, &mut series[start..end], scratch);
        start = end;
    }
}

/// Runs both sections over one frame of every column, updating the per-column states.
#[inline]
fn step_row(sections: &[Biquad; 2], row: &mut [f64], state: &mut [Vec<f64>; 4]) {
    let [s0, s1] = sections;
    let [z1, z2, z3, z4] = state;
    for ((((v, a), b), c), d) in
        row.iter_mut().zip(z1.iter_mut()).zip(z2.iter_mut()).zip(z3.iter_mut()).zip(z4.iter_mut())
    {
        let x = *v;
        let y = s0.b[0] * x + *a;
        *a = s0.b[1] * x - s0.a[0] * y + *b;
        *b = s0.b[2] * x - s0.a[1] * y;
        let w = s1.b[0] * y + *c;
        *c = s1.b[1] * y - s1.a[0] * w + *d;
        *d = s1.b[2] * y - s1.a[1] * w;
        *v = w;
    }
}

fn steady_state(sections: &[Biquad; 2], x0: &[f64]) -> [Vec<f64>; 4] {
    let [s0, s1] = sections;
    [
        x0.iter().map(|x| (1.0 - s0.b[0]) * x).collect(),
        x0.iter().map(|x| (s0.b[2] - s0.a[1]) * x).collect(),
        x0.iter().map(|x| (1.0 - s1.b[0]) * x).collect(),
        x0.iter().map(|x| (s1.b[2] - s1.a[1]) * x).collect(),
    ]
}

/// [`filtfilt`] of every column of a frame-major matrix at once (`width` columns), the same
/// arithmetic vectorised across columns and read row by row. A column holding a `NaN` comes out
/// all `NaN`: filter those per series instead.
pub fn filtfilt_columns(sections: &[Biquad; 2], data: &mut [f64], width: usize) {
    let n = data.len() / width;
    if n < 4 || width == 0 {
        return;
    }
    let pad = PAD.min(n - 1);
    let row = |data: &[f64], i: usize| data[i * width..(i + 1) * width].to_vec();
    let (first, last) = (row(data, 0), row(data, n - 1));
    let head: Vec<Vec<f64>> = (0..=pad).map(|i| row(data, i)).collect();
    let tail: Vec<Vec<f64>> = (0..=pad).map(|i| row(data, n - 1 - i)).collect();
    let reflect =
        |edge: &[f64], other: &[f64]| -> Vec<f64> { edge.iter().zip(other).map(|(e, o)| 2.0 * e - o).collect() };

    let mut buf = reflect(&first, &head[pad]);
    let mut state = steady_state(sections, &buf);
    for i in (1..=pad).rev() {
        buf = reflect(&first, &head[i]);
        step_row(sections, &mut buf, &mut state);
    }
    for r in data.chunks_exact_mut(width) {
        step_row(sections, r, &mut state);
    }
    let mut post: Vec<Vec<f64>> = Vec::with_capacity(pad);
    for t in tail.iter().skip(1) {
        let mut b = reflect(&last, t);
        step_row(sections, &mut b, &mut state);
        post.push(b);
    }
    let mut state = steady_state(sections, post.last().map_or(&last, |p| p));
    for b in post.iter_mut().rev() {
        step_row(sections, b, &mut state);
    }
    for r in data.chunks_exact_mut(width).rev() {
        step_row(sections, r, &mut state);
    }
}
