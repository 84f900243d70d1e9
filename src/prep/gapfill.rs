//! Gap filling: interior gaps of at most `max_gap` samples are bridged by a straight line between
//! the samples either side (slopes estimated from noisy neighbours overshoot badly over a 0.1 s
//! gap; the low-pass that follows rounds the corners). Longer gaps and the ends stay missing.

/// Fills short gaps in place; returns the number of samples filled.
pub fn fill_gaps(series: &mut [f64], max_gap: usize) -> usize {
    let n = series.len();
    let mut filled = 0;
    let mut i = 0;
    while i < n {
        if series[i].is_finite() {
            i += 1;
            continue;
        }
        let start = i;
        while i < n && !series[i].is_finite() {
            i += 1;
        }
        let len = i - start;
        if start == 0 || i == n || len > max_gap {
            continue;
        }
        let (ya, yb) = (series[start - 1], series[i]);
        let h = (len + 1) as f64;
        for (k, v) in series[start..i].iter_mut().enumerate() {
            *v = ya + (yb - ya) * (k + 1) as f64 / h;
        }
        filled += len;
    }
    filled
}
