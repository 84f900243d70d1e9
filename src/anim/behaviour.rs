//! Behaviour made for a face that a track does not key: natural blinks and gaze, seeded so that
//! a stimulus renders the same every time.
//!
//! A talking face blinks about 26 times a minute (Bentivoglio et al. 1997, Mov. Disord. 12:1028,
//! 26 ± 16 blinks/min while talking), at intervals close to log-normal. Each blink closes in about
//! 100 ms, stays shut up to about 100 ms and opens in about 150 ms (the lid's upstroke is slower).
//!
//! A speaker's eyes do not hold still on a listener: they shift between the listener's eyes and
//! mouth a few degrees apart, now and then look away and back, and drift slowly in between. Each
//! shift is a saccade whose duration follows the main sequence, about 2.2 ms per degree plus 21 ms
//! (Carpenter 1988, *Movements of the Eyes*), with a minimum-jerk profile.
//!
//! A talking head sways slowly by a degree or two and nods on the stressed syllables, the motion
//! peaking with the voice's (Hadar et al. 1983, *Human Movement Science* 2:35; Yehia et al. 2002,
//! *J. Phonetics* 30:555, head motion following F0 and loudness). The syllables' nuclei are the
//! peaks of the sound's intensity (as in de Jong & Wempe 2009, *Behav. Res. Methods* 41:385).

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
    /// When the lids start to close.
    pub start_s: f64,
    /// How long they take to shut.
    pub closing_s: f64,
    /// How long they stay shut.
    pub shut_s: f64,
    /// How long they take to open again.
    pub opening_s: f64,
}

impl Blink {
    /// A blink at `start_s` with the typical phases: 100 ms closing, 50 ms shut, 150 ms opening.
    pub fn typical(start_s: f64) -> Blink {
        Blink { start_s, closing_s: 0.1, shut_s: 0.05, opening_s: 0.15 }
    }

    /// When the lids are open again.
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
    let interval = move |rng: &mut rand_chacha::ChaCha8Rng| (mu + INTERVAL_LOG_SD * normal(rng)).exp();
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

/// Mean time between gaze shifts while talking (s), and the spread of its logarithm.
const FIXATION_S: f64 = 1.2;
const FIXATION_LOG_SD: f64 = 0.5;
/// The shortest fixation (s).
const MIN_FIXATION_S: f64 = 0.25;
/// Fixations on the listener scatter about the aim by this much (yaw, pitch; degrees, σ), within
/// [`NEAR_LIMIT`].
const NEAR_SD: [f64; 2] = [1.5, 1.0];
const NEAR_LIMIT: f64 = 4.0;
/// The share of shifts that look away, and how far (degrees, uniform between the two).
const AVERSION_SHARE: f64 = 0.15;
const AVERSION: (f64, f64) = (6.0, 12.0);
/// Fixational drift: a slow wander of about this much (degrees).
const DRIFT: f64 = 0.1;

/// One gaze shift: when it starts, how long it takes, and where the eyes then rest (yaw, pitch in
/// degrees from where `--gaze` aims them).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Saccade {
    /// When the eyes start to move.
    pub start_s: f64,
    /// How long the move takes (the main sequence's, for its amplitude).
    pub duration_s: f64,
    /// Where the eyes then rest: yaw and pitch, degrees.
    pub to: [f64; 2],
}

/// The main sequence: a saccade of `degrees` takes this long (s).
pub fn saccade_duration(degrees: f64) -> f64 {
    0.0022 * degrees + 0.021
}

/// Natural gaze over `0..duration_s`, drawn from `seed`: shifts about the aim at log-normal
/// intervals, a few of them looking away (the next one comes back).
pub fn natural_gaze(duration_s: f64, seed: u64) -> Vec<Saccade> {
    // Its own stream: the blinks of a seed stay as they were.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x6761_7a65);
    let mu = FIXATION_S.ln() - FIXATION_LOG_SD * FIXATION_LOG_SD / 2.0;
    let mut saccades: Vec<Saccade> = Vec::new();
    let mut at = [0.0f64; 2];
    let mut t = rng.random::<f64>() * FIXATION_S;
    while t < duration_s {
        let away = saccades.last().is_none_or(|s| s.to[0].hypot(s.to[1]) <= NEAR_LIMIT)
            && rng.random::<f64>() < AVERSION_SHARE;
        let to = if away {
            let size = AVERSION.0 + (AVERSION.1 - AVERSION.0) * rng.random::<f64>();
            // Aside or down, as speakers look away; not up past a few degrees.
            let angle = std::f64::consts::PI * (1.0 + rng.random::<f64>());
            [size * angle.cos(), size * angle.sin().min(0.3)]
        } else {
            let near = |rng: &mut rand_chacha::ChaCha8Rng, sd: f64| (sd * normal(rng)).clamp(-NEAR_LIMIT, NEAR_LIMIT);
            [near(&mut rng, NEAR_SD[0]), near(&mut rng, NEAR_SD[1])]
        };
        let took = saccade_duration((to[0] - at[0]).hypot(to[1] - at[1]));
        saccades.push(Saccade { start_s: t, duration_s: took, to });
        at = to;
        // A look away is held briefly.
        let fixation = (mu + FIXATION_LOG_SD * normal(&mut rng)).exp().max(MIN_FIXATION_S);
        t += took + if away { 0.5 * fixation } else { fixation };
    }
    saccades
}

/// Where natural gaze looks at `t` (yaw, pitch in degrees from the aim): the saccades' fixations
/// joined by their minimum-jerk shifts, with a slow drift.
pub fn gaze_offset(saccades: &[Saccade], seed: u64, t: f64) -> [f64; 2] {
    let mut from = [0.0f64; 2];
    let mut at = from;
    for s in saccades {
        if t < s.start_s {
            break;
        }
        let u = ((t - s.start_s) / s.duration_s).clamp(0.0, 1.0);
        let ease = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
        at = [0, 1].map(|a| from[a] + ease * (s.to[a] - from[a]));
        from = s.to;
    }
    // Drift: three slow sines per axis, their phases drawn from the seed.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x0064_7269_6674);
    let phases: [f64; 6] = std::array::from_fn(|_| rng.random::<f64>() * std::f64::consts::TAU);
    let drift = |axis: usize| {
        [0.31, 0.67, 1.13]
            .iter()
            .zip(&phases[axis * 3..axis * 3 + 3])
            .map(|(hz, phase)| (std::f64::consts::TAU * hz * t + phase).sin())
            .sum::<f64>()
            * DRIFT
            / 3f64.sqrt()
    };
    [at[0] + drift(0), at[1] + drift(1)]
}

/// The slow sway's size per axis (yaw, pitch, roll; degrees, σ) and how far apart its turns are
/// (s, uniform between the two).
const SWAY_SD: [f64; 3] = [1.5, 1.0, 0.7];
const SWAY_EVERY: (f64, f64) = (1.0, 3.0);
/// A nod at full strength (degrees down), how long it lasts (s) and how long before its syllable's
/// peak it starts (s).
const NOD: f64 = 2.0;
const NOD_S: f64 = 0.4;
const NOD_LEAD_S: f64 = 0.15;
/// The rate the head channels are keyed at (Hz).
const HEAD_KEYS_HZ: f64 = 25.0;

/// The stressed-syllable candidates of a sound: the peaks of its intensity (s) with their
/// strength (0 … 1: how far above 15 dB under the loudest peak), at least 0.2 s apart.
pub fn voice_peaks(mono: &[f64], rate_hz: f64) -> Vec<(f64, f64)> {
    let hop = (rate_hz * 0.01).round().max(1.0) as usize;
    let window = 2 * hop;
    let level: Vec<f64> = (0..mono.len() / hop)
        .map(|i| {
            let frame = &mono[i * hop..(i * hop + window).min(mono.len())];
            let power = frame.iter().map(|&v| v * v).sum::<f64>() / frame.len().max(1) as f64;
            10.0 * power.max(1e-12).log10()
        })
        .collect();
    // 50 ms running mean: syllables, not pitch periods.
    let smooth: Vec<f64> = (0..level.len())
        .map(|i| {
            let part = &level[i.saturating_sub(2)..(i + 3).min(level.len())];
            part.iter().sum::<f64>() / part.len() as f64
        })
        .collect();
    let loudest = smooth.iter().copied().fold(f64::MIN, f64::max);
    let floor = loudest - 15.0;
    let mut peaks: Vec<(f64, f64)> = Vec::new();
    for i in 0..smooth.len() {
        let near = &smooth[i.saturating_sub(12)..(i + 13).min(smooth.len())];
        if smooth[i] > floor && near.iter().all(|&v| v <= smooth[i]) {
            let t = i as f64 * 0.01 + 0.01;
            if peaks.last().is_none_or(|p| t - p.0 >= 0.2) {
                peaks.push((t, ((smooth[i] - floor) / 15.0).clamp(0.0, 1.0)));
            }
        }
    }
    peaks
}

/// Natural head motion over `0..duration_s` from `seed`: a slow sway about rest and a nod before
/// each of `peaks` (s, strength), as keys of the head channels (`head_yaw`, `head_pitch`,
/// `head_roll`; degrees).
pub fn natural_head(duration_s: f64, seed: u64, peaks: &[(f64, f64)]) -> Vec<(&'static str, Vec<(f64, f64)>)> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x0068_6561_6473);
    let sway: Vec<Vec<(f64, f64)>> = SWAY_SD
        .iter()
        .map(|&sd| {
            let mut knots = vec![(0.0, 0.0)];
            let mut t = 0.0;
            while t < duration_s {
                t += SWAY_EVERY.0 + (SWAY_EVERY.1 - SWAY_EVERY.0) * rng.random::<f64>();
                knots.push((t, sd * normal(&mut rng)));
            }
            knots
        })
        .collect();
    // Smoothstep between knots: a turn eases in and out.
    let at = |knots: &[(f64, f64)], t: f64| {
        let i = knots.partition_point(|k| k.0 <= t).clamp(1, knots.len() - 1);
        let (a, b) = (knots[i - 1], knots[i]);
        let u = ((t - a.0) / (b.0 - a.0)).clamp(0.0, 1.0);
        a.1 + (b.1 - a.1) * u * u * (3.0 - 2.0 * u)
    };
    let nod = |t: f64| {
        peaks
            .iter()
            .map(|&(peak, strength)| {
                let u = (t - (peak - NOD_LEAD_S)) / NOD_S;
                if (0.0..1.0).contains(&u) { strength * 0.5 * (1.0 - (std::f64::consts::TAU * u).cos()) } else { 0.0 }
            })
            .fold(0.0, f64::max)
    };
    let times: Vec<f64> = (0..=(duration_s * HEAD_KEYS_HZ).ceil() as usize).map(|i| i as f64 / HEAD_KEYS_HZ).collect();
    let axis = |k: usize, extra: &dyn Fn(f64) -> f64| times.iter().map(|&t| (t, at(&sway[k], t) + extra(t))).collect();
    vec![
        ("head_yaw", axis(0, &|_| 0.0)),
        // A nod tips the front down: a negative pitch.
        ("head_pitch", axis(1, &|t| -NOD * nod(t))),
        ("head_roll", axis(2, &|_| 0.0)),
    ]
}

/// One standard normal (Box–Muller).
fn normal(rng: &mut rand_chacha::ChaCha8Rng) -> f64 {
    let (u1, u2): (f64, f64) = (rng.random::<f64>().max(f64::MIN_POSITIVE), rng.random());
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// How shut `blinks` have the eyes at `t` (0 open … 1 shut).
pub fn blink_at(blinks: &[Blink], t: f64) -> f64 {
    let Some(b) = blinks.iter().find(|b| b.end_s() > t) else { return 0.0 };
    let keys = b.keys();
    match keys.windows(2).find(|w| w[0].0 <= t && t < w[1].0) {
        Some(w) if w[1].0 > w[0].0 => w[0].1 + (w[1].1 - w[0].1) * (t - w[0].0) / (w[1].0 - w[0].0),
        _ => 0.0,
    }
}

/// The `blink` channel's keys for `blinks` (in time order, not overlapping).
pub fn blink_keys(blinks: &[Blink]) -> Vec<(f64, f64)> {
    blinks.iter().flat_map(|b| b.keys()).collect()
}

/// A blink-times file that cannot be read, with the line at fault.
#[derive(Debug, thiserror::Error)]
#[error("{}:{line}: {message}", path.display())]
pub struct BlinkFileError {
    /// The file.
    pub path: PathBuf,
    /// The line (1-based; 0 for the file as a whole).
    pub line: usize,
    /// What is wrong there.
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
    fn natural_gaze_shifts_on_the_main_sequence_and_mostly_stays_near_the_aim() {
        let minutes = 20.0;
        let saccades = natural_gaze(minutes * 60.0, 3);
        let rate = saccades.len() as f64 / minutes;
        // One shift per fixation (1.2 s, a look away held half as long): about 50 a minute.
        assert!((35.0..65.0).contains(&rate), "{rate} shifts/min");
        let mut from = [0.0f64; 2];
        let mut away = 0;
        for (i, s) in saccades.iter().enumerate() {
            let size = (s.to[0] - from[0]).hypot(s.to[1] - from[1]);
            assert!((s.duration_s - (0.0022 * size + 0.021)).abs() < 1e-12, "{s:?}");
            if s.to[0].hypot(s.to[1]) > NEAR_LIMIT * std::f64::consts::SQRT_2 {
                away += 1;
                let next = saccades.get(i + 1).map_or([0.0; 2], |n| n.to);
                assert!(next[0].hypot(next[1]) <= NEAR_LIMIT * std::f64::consts::SQRT_2, "a look away comes back");
                assert!(s.to[1] <= 0.3 * AVERSION.1, "looks away aside or down: {s:?}");
            }
            from = s.to;
        }
        let share = away as f64 / saccades.len() as f64;
        assert!((0.07..0.2).contains(&share), "{share} of the shifts look away");
        assert!(saccades.windows(2).all(|w| w[1].start_s >= w[0].start_s + w[0].duration_s + 0.5 * MIN_FIXATION_S));
        assert_eq!(natural_gaze(30.0, 3), natural_gaze(30.0, 3));
        assert_ne!(natural_gaze(30.0, 3), natural_gaze(30.0, 4));
        // The path: at each fixation the eyes are where it says, give or take the drift; half-way
        // through a shift, half-way there.
        let s = saccades[5];
        let before = saccades[4].to;
        let at = |t| gaze_offset(&saccades, 3, t);
        let settled = at(s.start_s + s.duration_s + 1e-9);
        assert!((0..2).all(|a| (settled[a] - s.to[a]).abs() <= DRIFT * 3.0), "{settled:?} {s:?}");
        let mid = at(s.start_s + s.duration_s / 2.0);
        assert!((0..2).all(|a| (mid[a] - (before[a] + s.to[a]) / 2.0).abs() <= DRIFT * 3.0), "{mid:?}");
    }

    /// Syllables at 4 Hz, every other one louder: the peaks found are the syllables', the loud
    /// ones stronger; the head sways by about its σ and nods down before each of them.
    #[test]
    fn the_head_sways_and_nods_on_the_voices_peaks() {
        let rate = 16_000.0;
        let mono: Vec<f64> = (0..(rate * 4.0) as usize)
            .map(|i| {
                let t = i as f64 / rate;
                let syllable = (t * 4.0).floor() as usize;
                let envelope = (std::f64::consts::PI * (t * 4.0).fract()).sin().powi(2);
                let gain = if syllable.is_multiple_of(2) { 1.0 } else { 0.4 };
                gain * envelope * (std::f64::consts::TAU * 150.0 * t).sin()
            })
            .collect();
        let peaks = voice_peaks(&mono, rate);
        assert_eq!(peaks.len(), 16, "{peaks:?}");
        for (k, &(t, strength)) in peaks.iter().enumerate() {
            assert!((t - (k as f64 + 0.5) / 4.0).abs() < 0.02, "peak {k} at {t}");
            assert!(if k % 2 == 0 { strength > 0.9 } else { strength < 0.6 }, "peak {k}: {strength}");
        }
        let keys = natural_head(60.0, 2, &[(10.0, 1.0)]);
        let still = natural_head(60.0, 2, &[]);
        assert_eq!(keys.iter().map(|k| k.0).collect::<Vec<_>>(), ["head_yaw", "head_pitch", "head_roll"]);
        assert_eq!(natural_head(60.0, 2, &[]), still);
        // The nod: a raised cosine 2° deep over 0.4 s from 0.15 s before the peak, nothing outside it.
        for ((t, with), (_, without)) in keys[1].1.iter().zip(&still[1].1) {
            let u = (t - (10.0 - NOD_LEAD_S)) / NOD_S;
            let nod = if (0.0..1.0).contains(&u) { 0.5 * (1.0 - (std::f64::consts::TAU * u).cos()) } else { 0.0 };
            assert!((with - without + NOD * nod).abs() < 1e-9, "at {t} s: {with} against {without}");
        }
        assert_eq!(keys[0], still[0]);
        for (k, sd) in SWAY_SD.iter().enumerate() {
            let v: Vec<f64> = still[k].1.iter().map(|k| k.1).collect();
            let rms = (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
            assert!((0.3 * sd..2.0 * sd).contains(&rms), "axis {k}: sway {rms}° against σ {sd}°");
        }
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
