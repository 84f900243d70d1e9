//! Behaviour made for a face that a track does not key: natural blinks, seeded so that a
//! stimulus renders the same every time.
//!
//! A talking face blinks about 26 times a minute (Bentivoglio et al. 1997, Mov. Disord. 12:1028,
//! 26 ± 16 blinks/min while talking), at intervals close to log-normal. Each blink closes in about
//! 100 ms, stays shut up to about 100 ms and opens in about 150 ms (the lid's upstroke is slower).

use std::path::{Path, PathBuf};

use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

/// Blinks per minute while talking.
pub const BLINKS_PER_MINUTE: f64 = 26.0;
/// The spread of the log-normal intervals (σ of their logarithm).
const INTERVAL_LOG_SD: f64 = 0.6;
/// At least this long between one blink's end and the next one's start (s).
const REFRACTORY_S: f64 = 0.25;

/// One blink: when it starts and how long each phase takes (s).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Blink {
    pub start_s: f64,
    pub closing_s: f64,
    pub shut_s: f64,
    pub opening_s: f64,
}

impl Blink {
    /// A blink at `start_s` with the typical phases: 100 ms closing, 50 ms shut, 150 ms opening.
    pub fn typical(start_s: f64) -> Blink {
        Blink { start_s, closing_s: 0.1, shut_s: 0.05, opening_s: 0.15 }
    }

    pub fn end_s(&self) -> f64 {
        self.start_s + self.closing_s + self.shut_s + self.opening_s
    }

    /// Its keys for the `blink` channel (linear between them).
    fn keys(&self) -> [(f64, f64); 4] {
        let shut = self.start_s + self.closing_s;
        [(self.start_s, 0.0), (shut, 1.0), (shut + self.shut_s, 1.0), (self.end_s(), 0.0)]
    }
}

/// Natural blinks over `0..duration_s`, none overlapping any of `free` (start, end in s), drawn
/// from `seed`: the same seed gives the same blinks.
pub fn natural_blinks(duration_s: f64, seed: u64, free: &[(f64, f64)]) -> Vec<Blink> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mean = 60.0 / BLINKS_PER_MINUTE;
    let mu = mean.ln() - INTERVAL_LOG_SD * INTERVAL_LOG_SD / 2.0;
    let interval = move |rng: &mut rand_chacha::ChaCha8Rng| {
        // Box–Muller: one standard normal from two uniforms.
        let (u1, u2): (f64, f64) = (rng.random::<f64>().max(f64::MIN_POSITIVE), rng.random());
        let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
        (mu + INTERVAL_LOG_SD * z).exp()
    };
    let mut blinks: Vec<Blink> = Vec::new();
    // The first falls anywhere in an interval, as in a face already talking.
    let mut t = rng.random::<f64>() * interval(&mut rng);
    while t < duration_s {
        let mut blink = Blink::typical(t);
        blink.closing_s *= 0.85 + 0.3 * rng.random::<f64>();
        blink.shut_s = 0.1 * rng.random::<f64>();
        blink.opening_s *= 0.85 + 0.3 * rng.random::<f64>();
        let clash = free.iter().find(|(a, b)| blink.start_s < *b && blink.end_s() > *a);
        match clash {
            // Held off until the window ends.
            Some(&(_, end)) => t = end + REFRACTORY_S,
            None => {
                if blink.end_s() <= duration_s {
                    blinks.push(blink);
                }
                // Intervals run onset to onset, as they are measured.
                t = blink.start_s + interval(&mut rng).max(blink.end_s() - blink.start_s + REFRACTORY_S);
            }
        }
    }
    blinks
}

/// The `blink` channel's keys for `blinks` (in time order, not overlapping).
pub fn blink_keys(blinks: &[Blink]) -> Vec<(f64, f64)> {
    blinks.iter().flat_map(|b| b.keys()).collect()
}

#[derive(Debug, thiserror::Error)]
#[error("{}:{line}: {message}", path.display())]
pub struct BlinkFileError {
    pub path: PathBuf,
    pub line: usize,
    pub message: String,
}

/// Blinks from a CSV with a `start` column (s) and optionally `closing`, `shut` and `opening`
/// (s; the typical phases where absent), one blink per row, in time order and not overlapping.
pub fn read_blinks(path: &Path, text: &str) -> Result<Vec<Blink>, BlinkFileError> {
    let fail = |line: usize, message: String| BlinkFileError { path: path.into(), line, message };
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines.next().ok_or_else(|| fail(1, "empty: expected a header with a `start` column".into()))?;
    let names: Vec<&str> = header.split(',').map(|s| s.trim().trim_matches('"')).collect();
    let column = |name: &str| names.iter().position(|n| *n == name || *n == format!("{name}_s"));
    let start =
        column("start").ok_or_else(|| fail(1, format!("no `start` column (the header is `{}`)", header.trim())))?;
    let phases = [column("closing"), column("shut"), column("opening")];
    let mut blinks: Vec<Blink> = Vec::new();
    for (i, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != names.len() {
            return Err(fail(i + 1, format!("{} fields, the header has {}", fields.len(), names.len())));
        }
        let number = |c: usize| {
            fields[c]
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && *v >= 0.0)
                .ok_or_else(|| fail(i + 1, format!("{} = `{}` is not a time ≥ 0 in seconds", names[c], fields[c])))
        };
        let mut blink = Blink::typical(number(start)?);
        let [closing, shut, opening] = phases.map(|c| c.map(number).transpose());
        blink.closing_s = closing?.unwrap_or(blink.closing_s);
        blink.shut_s = shut?.unwrap_or(blink.shut_s);
        blink.opening_s = opening?.unwrap_or(blink.opening_s);
        if blink.closing_s + blink.opening_s <= 0.0 {
            return Err(fail(i + 1, "a blink must take some time to close or open".into()));
        }
        if let Some(last) = blinks.last()
            && blink.start_s < last.end_s()
        {
            return Err(fail(
                i + 1,
                format!("the blink at {} s starts before the one at {} s has ended", blink.start_s, last.start_s),
            ));
        }
        blinks.push(blink);
    }
    Ok(blinks)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn natural_blinks_come_at_the_talking_rate_and_keep_out_of_the_window() {
        let minutes = 30.0;
        let blinks = natural_blinks(minutes * 60.0, 7, &[]);
        let rate = blinks.len() as f64 / minutes;
        assert!((rate - BLINKS_PER_MINUTE).abs() < 1.5, "{rate} blinks/min");
        let intervals: Vec<f64> = blinks.windows(2).map(|w| w[1].start_s - w[0].start_s).collect();
        let logs: Vec<f64> = intervals.iter().map(|i| i.ln()).collect();
        let mean = logs.iter().sum::<f64>() / logs.len() as f64;
        let sd = (logs.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / logs.len() as f64).sqrt();
        assert!((sd - INTERVAL_LOG_SD).abs() < 0.12, "log-interval sd {sd}");
        for b in &blinks {
            assert!((0.085..=0.115).contains(&b.closing_s) && b.shut_s <= 0.1, "{b:?}");
        }
        assert!(blinks.windows(2).all(|w| w[1].start_s >= w[0].end_s() + REFRACTORY_S));
        assert_eq!(natural_blinks(60.0, 7, &[]), natural_blinks(60.0, 7, &[]));
        assert_ne!(natural_blinks(60.0, 7, &[]), natural_blinks(60.0, 8, &[]));
        let window = (10.0, 25.0);
        let kept = natural_blinks(60.0, 7, &[window]);
        assert!(kept.iter().all(|b| b.end_s() <= window.0 || b.start_s >= window.1), "{kept:?}");
        assert!(kept.iter().any(|b| b.start_s > window.1), "blinks resume after the window");
    }

    #[test]
    fn blink_files_are_read_and_refused_by_line() {
        let path = Path::new("b.csv");
        let blinks = read_blinks(path, "start,shut\n0.5,0.02\n2.0,0\n").unwrap();
        assert_eq!(blinks.len(), 2);
        assert_eq!((blinks[0].start_s, blinks[0].shut_s, blinks[0].closing_s), (0.5, 0.02, 0.1));
        let e = read_blinks(path, "start\n1.0\n1.1\n").unwrap_err();
        assert_eq!(e.line, 3);
        assert!(read_blinks(path, "time\n1\n").unwrap_err().message.contains("no `start`"));
        assert!(read_blinks(path, "start\n-1\n").unwrap_err().message.contains("≥ 0"));
    }
}
