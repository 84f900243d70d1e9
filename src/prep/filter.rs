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
        Biquad { b: [k * k / a0, 2.0 * k * k / a0, k * k / a0], a: [(2.0 * k * k - 2.0) / a0, (1.0 - c * k + k * k) / a0] }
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
