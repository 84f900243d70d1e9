//! What a WAV file holds, read from its RIFF header: the sample rate, channels, encoding and how
//! long it lasts. Only the header is read (the audio goes to ffmpeg and the web page as it is), so
//! every encoding a WAV can carry has a duration here: PCM of 8 to 32 bits, 32- and 64-bit float,
//! A-law and µ-law. The length comes from the bytes present: a streamed file's header claims a
//! size it never had.

use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct WavError {
    pub path: PathBuf,
    pub message: String,
}

/// A WAV file's format and length.
#[derive(Clone, Debug, PartialEq)]
pub struct WavInfo {
    pub sample_rate_hz: u32,
    pub channels: u16,
    /// e.g. "16-bit PCM", "64-bit float", "A-law".
    pub encoding: String,
    /// Sample frames present (one sample per channel each).
    pub frames: u64,
    pub duration_s: f64,
    /// The frames the header claims, where that differs from those present (a streamed or cut
    /// file).
    pub claimed_frames: Option<u64>,
}

/// Reads the header of the WAV file at `path`.
pub fn wav_info(path: &Path) -> Result<WavInfo, WavError> {
    let fail = |message: String| WavError { path: path.into(), message };
    let mut file = std::fs::File::open(path).map_err(|e| fail(e.to_string()))?;
    let file_len = file.metadata().map_err(|e| fail(e.to_string()))?.len();
    let mut riff = [0u8; 12];
    if file.read_exact(&mut riff).is_err() {
        return Err(fail(format!("{file_len} bytes: too short for a WAV file's header")));
    }
    match (&riff[0..4], &riff[8..12]) {
        (b"RIFF", b"WAVE") => {}
        (b"RF64", b"WAVE") => {
            return Err(fail("an RF64 file (a WAV over 4 GB): not supported; split it or convert it to WAV".into()));
        }
        (b"RIFX", _) => {
            return Err(fail("a big-endian WAV (RIFX): not supported; convert it to an ordinary WAV".into()));
        }
        _ => {
            return Err(fail(format!(
                "not a WAV file (it starts with {:?}, a WAV with \"RIFF\"…\"WAVE\")",
                String::from_utf8_lossy(&riff[0..4])
            )));
        }
    }
    let mut format: Option<Format> = None;
    let mut at = 12u64;
    loop {
        let mut header = [0u8; 8];
        if file.seek(SeekFrom::Start(at)).is_err() || file.read_exact(&mut header).is_err() {
            return Err(fail(if format.is_some() {
                "no data chunk: the file holds no audio".into()
            } else {
                "no fmt chunk: not a complete WAV file".into()
            }));
        }
        let size = u32::from_le_bytes(header[4..8].try_into().expect("four bytes"));
        let body = at + 8;
        match &header[0..4] {
            b"fmt " => {
                let mut bytes = vec![0u8; (size as usize).min(40)];
                file.read_exact(&mut bytes).map_err(|_| fail("the fmt chunk is cut short".into()))?;
                format = Some(Format::parse(&bytes).map_err(fail)?);
            }
            b"data" => {
                let format = format.ok_or_else(|| fail("the data chunk comes before the fmt chunk".into()))?;
                let present = file_len.saturating_sub(body);
                // 0 and 0xFFFFFFFF: the size of a stream whose writer never came back to it.
                let streamed = size == 0 || size == u32::MAX;
                let bytes = if streamed { present } else { u64::from(size).min(present) };
                let block = u64::from(format.block_align);
                let frames = bytes / block;
                if frames == 0 {
                    return Err(fail(format!("{}: the data chunk holds no samples", format.describe())));
                }
                let claimed = u64::from(size) / block;
                return Ok(WavInfo {
                    sample_rate_hz: format.sample_rate_hz,
                    channels: format.channels,
                    encoding: format.encoding(),
                    frames,
                    duration_s: frames as f64 / f64::from(format.sample_rate_hz),
                    claimed_frames: (!streamed && claimed != frames).then_some(claimed),
                });
            }
            _ => {}
        }
        // Chunks are padded to an even size.
        at = body + u64::from(size) + u64::from(size % 2);
    }
}

#[derive(Clone, Copy, Debug)]
struct Format {
    tag: u16,
    channels: u16,
    sample_rate_hz: u32,
    block_align: u16,
    bits: u16,
}

impl Format {
    fn parse(bytes: &[u8]) -> Result<Format, String> {
        if bytes.len() < 16 {
            return Err("the fmt chunk is shorter than 16 bytes".into());
        }
        let u16_at = |i: usize| u16::from_le_bytes([bytes[i], bytes[i + 1]]);
        let mut tag = u16_at(0);
        // WAVE_FORMAT_EXTENSIBLE: the sub-format GUID's first two bytes are the format's tag.
        if tag == 0xFFFE && bytes.len() >= 26 {
            tag = u16_at(24);
        }
        let format = Format {
            tag,
            channels: u16_at(2),
            sample_rate_hz: u32::from_le_bytes(bytes[4..8].try_into().expect("four bytes")),
            block_align: u16_at(12),
            bits: u16_at(14),
        };
        if !matches!(tag, 1 | 3 | 6 | 7) {
            return Err(format!(
                "WAV format tag {tag:#06x} (compressed audio): supported are PCM, float, A-law and µ-law; convert it, e.g. `ffmpeg -i IN -c:a pcm_s16le OUT.wav`"
            ));
        }
        if format.channels == 0 {
            return Err(format!("{}: 0 channels", format.describe()));
        }
        if format.sample_rate_hz == 0 {
            return Err(format!("{}: a sample rate of 0 Hz", format.describe()));
        }
        if format.block_align == 0 {
            return Err(format!("{}: a block size of 0 bytes", format.describe()));
        }
        Ok(format)
    }

    fn encoding(&self) -> String {
        match self.tag {
            1 => format!("{}-bit PCM", self.bits),
            3 => format!("{}-bit float", self.bits),
            6 => "A-law".into(),
            _ => "µ-law".into(),
        }
    }

    fn describe(&self) -> String {
        format!("{} WAV, {} channel(s) at {} Hz", self.encoding(), self.channels, self.sample_rate_hz)
    }
}
