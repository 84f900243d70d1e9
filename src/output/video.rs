//! Video through the system's ffmpeg: the frames as H.264 (yuv420p, what every player takes) at
//! the sequence's fps, muxed with the audio (AAC) and cut to the audio's duration.

use std::path::{Path, PathBuf};
use std::process::Command;

use super::sequence::{FRAME_PATTERN, frame_path};

#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    #[error("ffmpeg was not found on PATH (install it, e.g. `apt-get install ffmpeg`); the PNG frames stand")]
    NoFfmpeg,
    #[error("{} lacks {missing} of the {count} frames (first missing: {})", dir.display(), frame_path(dir, *first).display())]
    MissingFrames { dir: PathBuf, count: usize, missing: usize, first: usize },
    #[error("{}: {error}", path.display())]
    Io { path: PathBuf, error: std::io::Error },
    #[error("ffmpeg failed ({status}): {stderr}")]
    Ffmpeg { status: String, stderr: String },
}

pub fn ffmpeg_available() -> bool {
    Command::new("ffmpeg").arg("-version").output().is_ok_and(|o| o.status.success())
}

/// The duration of a WAV file in seconds, from the bytes it holds.
pub fn wav_duration(path: &Path) -> Result<f64, super::WavError> {
    Ok(super::wav_info(path)?.duration_s)
}

/// Encodes frames `0..count` of `dir` into `output` (written whole or not at all). With audio, the
/// video is cut to `duration_s`, the audio's length.
pub fn encode_video(
    dir: &Path,
    fps: f64,
    count: usize,
    audio: Option<(&Path, f64)>,
    output: &Path,
) -> Result<(), VideoError> {
    let missing: Vec<usize> = (0..count).filter(|&i| !frame_path(dir, i).exists()).collect();
    if let Some(&first) = missing.first() {
        return Err(VideoError::MissingFrames { dir: dir.into(), count, missing: missing.len(), first });
    }
    if !ffmpeg_available() {
        return Err(VideoError::NoFfmpeg);
    }
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |error| VideoError::Io { path, error }
    };
    let tmp = crate::fsutil::temporary_for(output, ".facefactor-", ".mp4").map_err(io(output))?;
    let mut cmd = Command::new("ffmpeg");
    cmd.args(["-hide_banner", "-loglevel", "error", "-y", "-framerate", &fps.to_string(), "-start_number", "0"]);
    cmd.arg("-i").arg(dir.join(FRAME_PATTERN));
    if let Some((path, _)) = audio {
        cmd.arg("-i").arg(path);
    }
    // H.264 in yuv420p needs even sides.
    cmd.args(["-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264", "-pix_fmt", "yuv420p"]);
    cmd.args(["-r", &fps.to_string()]);
    if let Some((_, duration)) = audio {
        cmd.args(["-c:a", "aac", "-b:a", "192k", "-t", &format!("{duration:.6}")]);
    }
    cmd.args(["-movflags", "+faststart", "-f", "mp4"]).arg(tmp.path());
    let out = cmd.output().map_err(io(Path::new("ffmpeg")))?;
    if !out.status.success() {
        return Err(VideoError::Ffmpeg {
            status: out.status.to_string(),
            stderr: String::from_utf8_lossy(&out.stderr).trim().to_string(),
        });
    }
    crate::fsutil::persist(tmp, output).map_err(io(output))?;
    Ok(())
}
