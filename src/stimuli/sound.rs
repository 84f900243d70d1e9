//! A stimulus's sound: the item's audio at the set's loudness, with noise mixed in at a
//! speech-to-noise ratio. Noise is speech-shaped (white noise filtered to the item's own long-term
//! average spectrum) or a segment of a given recording; either way seeded, so a set is made again
//! sample for sample.

use std::path::{Path, PathBuf};
use std::process::Command;

use rand::SeedableRng;
use rustfft::FftPlanner;
use rustfft::num_complex::Complex;

#[derive(Debug, thiserror::Error)]
pub enum SoundError {
    #[error("ffmpeg was not found on PATH (install it, e.g. `apt-get install ffmpeg`): it decodes the items' audio")]
    NoFfmpeg,
    #[error("{}: {message}", path.display())]
    Decode { path: PathBuf, message: String },
    #[error(
        "{}: at {rms_dbfs} dB RMS the sound peaks at {peak_dbfs:+.1} dBFS and would clip; lower [audio] rms_dbfs to {highest:.1} or below",
        what
    )]
    Clips { what: String, rms_dbfs: f64, peak_dbfs: f64, highest: f64 },
    #[error("{}: {error}", path.display())]
    Io { path: PathBuf, error: std::io::Error },
}

/// Interleaved samples in ±1 full scale.
#[derive(Clone, Debug, PartialEq)]
pub struct Sound {
    pub rate_hz: u32,
    pub channels: u16,
    pub samples: Vec<f32>,
}

impl Sound {
    pub fn frames(&self) -> usize {
        self.samples.len() / self.channels.max(1) as usize
    }

    pub fn duration_s(&self) -> f64 {
        self.frames() as f64 / self.rate_hz as f64
    }

    /// The channels averaged.
    pub fn mono(&self) -> Vec<f64> {
        let c = self.channels.max(1) as usize;
        self.samples.chunks_exact(c).map(|f| f.iter().map(|&s| s as f64).sum::<f64>() / c as f64).collect()
    }
}

/// Root mean square over every sample of every channel.
pub fn rms<T: Copy + Into<f64>>(samples: &[T]) -> f64 {
    if samples.is_empty() {
        return 0.0;
    }
    (samples.iter().map(|&s| s.into().powi(2)).sum::<f64>() / samples.len() as f64).sqrt()
}

pub fn db(ratio: f64) -> f64 {
    20.0 * ratio.log10()
}

/// Decodes any audio ffmpeg reads (every WAV encoding, and more) at its own rate and channels.
pub fn read(path: &Path) -> Result<Sound, SoundError> {
    let fail = |message: String| SoundError::Decode { path: path.into(), message };
    let info = crate::output::wav_info(path).map_err(|e| fail(e.message))?;
    if !crate::output::ffmpeg_available() {
        return Err(SoundError::NoFfmpeg);
    }
    let out = Command::new("ffmpeg")
        .args(["-hide_banner", "-loglevel", "error", "-i"])
        .arg(path)
        .args(["-f", "f32le", "-c:a", "pcm_f32le", "-"])
        .output()
        .map_err(|e| fail(format!("running ffmpeg: {e}")))?;
    if !out.status.success() {
        return Err(fail(format!("ffmpeg could not decode it: {}", String::from_utf8_lossy(&out.stderr).trim())));
    }
    let samples: Vec<f32> = out.stdout.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
    if samples.iter().all(|&s| s == 0.0) {
        return Err(fail("holds only silence: a level cannot be set on it".into()));
    }
    Ok(Sound { rate_hz: info.sample_rate_hz, channels: info.channels, samples })
}

/// Frame length of the spectrum estimate and of the noise's filter: 46 ms at 44.1 kHz.
const FRAME: usize = 2048;

/// The long-term average power spectrum (Welch: Hann frames overlapping by half), bins 0..=FRAME/2.
pub fn long_term_spectrum(mono: &[f64]) -> Vec<f64> {
    let mut planner = FftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(FRAME);
    let window: Vec<f64> =
        (0..FRAME).map(|i| 0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / FRAME as f64).cos()).collect();
    let mut power = vec![0.0; FRAME / 2 + 1];
    let mut frames = 0usize;
    let mut start = 0;
    loop {
        let mut buf: Vec<Complex<f64>> =
            (0..FRAME).map(|i| Complex::new(mono.get(start + i).copied().unwrap_or(0.0) * window[i], 0.0)).collect();
        fft.process(&mut buf);
        for (p, c) in power.iter_mut().zip(&buf) {
            *p += c.norm_sqr();
        }
        frames += 1;
        start += FRAME / 2;
        if start + FRAME > mono.len() {
            break;
        }
    }
    power.iter().map(|p| p / frames as f64).collect()
}

/// `frames` samples of Gaussian noise with the power spectrum `spectrum` (as from
/// [`long_term_spectrum`]): white noise through the zero-phase filter whose magnitude is the
/// spectrum's square root, by overlap-add.
pub fn shaped_noise(spectrum: &[f64], frames: usize, seed: u64) -> Vec<f64> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut planner = FftPlanner::<f64>::new();
    // The filter: the magnitude's inverse transform, centred and tapered to FRAME taps.
    let inverse = planner.plan_fft_inverse(FRAME);
    let mut h: Vec<Complex<f64>> = (0..FRAME).map(|k| Complex::new(spectrum[k.min(FRAME - k)].sqrt(), 0.0)).collect();
    inverse.process(&mut h);
    let taps: Vec<f64> = (0..FRAME)
        .map(|i| {
            let lag = (i + FRAME / 2) % FRAME;
            let taper = 0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / FRAME as f64).cos();
            h[lag].re * taper
        })
        .collect();
    // Overlap-add: blocks of BLOCK input samples through an FFT of BLOCK + FRAME.
    const BLOCK: usize = 8 * FRAME;
    let size = BLOCK + FRAME;
    let forward = planner.plan_fft_forward(size);
    let back = planner.plan_fft_inverse(size);
    let mut taps_f: Vec<Complex<f64>> =
        (0..size).map(|i| Complex::new(taps.get(i).copied().unwrap_or(0.0), 0.0)).collect();
    forward.process(&mut taps_f);
    let total = frames + FRAME;
    let mut out = vec![0.0; total + size];
    let mut start = 0;
    while start < total {
        let mut buf: Vec<Complex<f64>> = (0..size)
            .map(|i| Complex::new(if i < BLOCK { crate::synth::normal(&mut rng) } else { 0.0 }, 0.0))
            .collect();
        forward.process(&mut buf);
        for (b, t) in buf.iter_mut().zip(&taps_f) {
            *b *= t;
        }
        back.process(&mut buf);
        for (o, b) in out[start..start + size].iter_mut().zip(&buf) {
            *o += b.re / size as f64;
        }
        start += BLOCK;
    }
    // Skip the filter's delay (half its length): the first samples are as steady as the rest.
    out[FRAME / 2..FRAME / 2 + frames].to_vec()
}

/// `frames` samples of a noise recording (mono), from a seeded start, looping where it is short.
pub fn noise_segment(noise: &Sound, frames: usize, seed: u64) -> Vec<f64> {
    use rand::RngExt;
    let mono = noise.mono();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let start = if mono.len() > frames { rng.random_range(0..mono.len() - frames) } else { 0 };
    (0..frames).map(|i| mono[(start + i) % mono.len()]).collect()
}

/// `speech` with `noise` (one channel, added to each) at `snr_db` when given, the whole scaled to
/// `rms_dbfs`. Refused where that would clip.
pub fn mix(speech: &Sound, noise: Option<(&[f64], f64)>, rms_dbfs: f64, what: &str) -> Result<Sound, SoundError> {
    let target = 10f64.powf(rms_dbfs / 20.0);
    let c = speech.channels.max(1) as usize;
    let speech_rms = rms(&speech.samples);
    let mut mixed: Vec<f64> = speech.samples.iter().map(|&s| s as f64 * target / speech_rms).collect();
    if let Some((noise, snr_db)) = noise {
        let gain = target * 10f64.powf(-snr_db / 20.0) / rms(noise);
        for (i, s) in mixed.iter_mut().enumerate() {
            *s += gain * noise[i / c];
        }
        let total = rms(&mixed);
        mixed.iter_mut().for_each(|s| *s *= target / total);
    }
    let peak = mixed.iter().fold(0.0f64, |m, s| m.max(s.abs()));
    // Rounding to 16 bits must not reach full scale.
    let limit = 32767.0 / 32768.0;
    if peak > limit {
        return Err(SoundError::Clips {
            what: what.into(),
            rms_dbfs,
            peak_dbfs: db(peak),
            highest: (rms_dbfs - db(peak / limit) - 0.05).floor(),
        });
    }
    Ok(Sound { rate_hz: speech.rate_hz, channels: speech.channels, samples: mixed.iter().map(|&s| s as f32).collect() })
}

/// The sound as a 16-bit PCM WAV, written whole or not at all.
pub fn write_wav(path: &Path, sound: &Sound) -> Result<(), SoundError> {
    let spec = hound::WavSpec {
        channels: sound.channels,
        sample_rate: sound.rate_hz,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut bytes = std::io::Cursor::new(Vec::new());
    {
        let mut writer = hound::WavWriter::new(&mut bytes, spec)
            .map_err(|e| SoundError::Io { path: path.into(), error: std::io::Error::other(e) })?;
        for &s in &sound.samples {
            let q = (s as f64 * 32768.0).round().clamp(-32768.0, 32767.0) as i16;
            writer
                .write_sample(q)
                .map_err(|e| SoundError::Io { path: path.into(), error: std::io::Error::other(e) })?;
        }
        writer.finalize().map_err(|e| SoundError::Io { path: path.into(), error: std::io::Error::other(e) })?;
    }
    let bytes = bytes.into_inner();
    crate::fsutil::write_atomically(path, |w| w.write_all(&bytes))
        .map_err(|error| SoundError::Io { path: path.into(), error })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shaped noise's spectrum follows the one asked: a low-pass shape (flat below 1 kHz,
    /// 30 dB down above 4 kHz at 16 kHz) comes back within 2 dB in each band.
    #[test]
    fn shaped_noise_has_the_asked_spectrum() {
        let rate = 16000.0;
        let spectrum: Vec<f64> = (0..=FRAME / 2)
            .map(|k| {
                let f = k as f64 * rate / FRAME as f64;
                if f < 1000.0 {
                    1.0
                } else if f > 4000.0 {
                    1e-3
                } else {
                    1.0 - (f - 1000.0) / 3000.0 * (1.0 - 1e-3)
                }
            })
            .collect();
        let noise = shaped_noise(&spectrum, 160_000, 7);
        let measured = long_term_spectrum(&noise);
        let band = |lo: f64, hi: f64, s: &[f64]| {
            let bins: Vec<f64> =
                (0..s.len()).filter(|&k| (lo..hi).contains(&(k as f64 * rate / FRAME as f64))).map(|k| s[k]).collect();
            bins.iter().sum::<f64>() / bins.len() as f64
        };
        let reference = band(100.0, 900.0, &measured) / band(100.0, 900.0, &spectrum);
        for (lo, hi) in [(100.0, 900.0), (1500.0, 2000.0), (2500.0, 3000.0), (5000.0, 7000.0)] {
            let asked = 10.0 * band(lo, hi, &spectrum).log10();
            let got = 10.0 * (band(lo, hi, &measured) / reference).log10();
            assert!((asked - got).abs() < 2.0, "{lo}-{hi} Hz: asked {asked:.1} dB, got {got:.1} dB");
        }
    }

    /// The mix's level and its speech-to-noise ratio are what was asked, computed from its parts.
    #[test]
    fn mix_sets_level_and_ratio() {
        let speech = Sound {
            rate_hz: 8000,
            channels: 2,
            samples: (0..16000).map(|i| (0.3 * (i as f32 * 0.05).sin()) * if i % 2 == 0 { 1.0 } else { 0.5 }).collect(),
        };
        let noise = shaped_noise(&vec![1.0; FRAME / 2 + 1], 8000, 3);
        let mixed = mix(&speech, Some((&noise, 6.0)), -20.0, "test").unwrap();
        assert!((db(rms(&mixed.samples)) + 20.0).abs() < 0.01);
        // The speech part: the projection of the mix on the speech; the rest is the noise.
        let dot: f64 = mixed.samples.iter().zip(&speech.samples).map(|(&m, &s)| m as f64 * s as f64).sum();
        let ss: f64 = speech.samples.iter().map(|&s| (s as f64).powi(2)).sum();
        let speech_part: Vec<f64> = speech.samples.iter().map(|&s| s as f64 * dot / ss).collect();
        let rest: Vec<f64> = mixed.samples.iter().zip(&speech_part).map(|(&m, s)| m as f64 - s).collect();
        let power = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>();
        let snr = 10.0 * (power(&speech_part) / power(&rest)).log10();
        assert!((snr - 6.0).abs() < 0.3, "snr {snr}");
        assert!(mix(&speech, None, -2.0, "loud").is_err_and(|e| matches!(e, SoundError::Clips { .. })));
    }
}
