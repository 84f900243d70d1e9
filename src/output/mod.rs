//! What leaves facefactor as stimuli: numbered PNG frame sequences with their manifest, and videos
//! muxed with the recording's audio.

mod owned;
mod sequence;
mod video;
mod wav;

pub use owned::{OwnedError, OwnedFolder};
pub use sequence::{
    AlignedFrom, FRAME_PATTERN, FrameSource, FrameStats, GazeMotion, HeadMotion, Manifest, PriorSource, Provenance,
    SequenceError, SpeechSource, frame_path, pending_frames, prepare_dir, write_frames,
};
pub use video::{VideoError, encode_video, ffmpeg_available, wav_duration};
pub use wav::{WavError, WavInfo, wav_info};

/// SHA-256 of `bytes`, as lowercase hex: the identity the manifest records.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}
