//! The built-in synthetic speaker: the embedded default recording and the ground truth for tests.
//! A rigid jaw rotates about a condylar axis, protrudes and shifts sideways, carrying the chin and
//! lower-lip markers with per-marker attachment weights; two lip gestures (round/spread,
//! open/close) move the lips independently; the head moves rigidly; the capture adds noise, spikes
//! and dropouts. It shares no code with the analysis, which must recover what is put in here.

mod face;
mod hair;
mod head;
mod layout;
mod motion;
mod speech;

use rand::SeedableRng;
use serde::{Deserialize, Serialize};

use crate::mocap::MarkerSet;

pub use face::{
    EYE, EYE_RADIUS, HPRC_ON_LAYOUT, default_face, default_face_hprc_binding, default_face_with_binding, hprc_binding,
};
pub use layout::{CHIN, JAW_MARKER, LIPS, MOUTH_HALF_WIDTH, MOUTH_Z, MarkerSpec, NECK, REFERENCE, layout};
pub use motion::{Gestures, HeadPose, normal};
pub use speech::SENTENCES;

/// Rotation axis of the jaw: lateral, through the condyles (mm, head frame).
pub const CONDYLE: [f64; 3] = [0.0, -5.0, 8.0];

#[derive(Clone, Debug)]
pub struct SpeakerConfig {
    pub frames: usize,
    pub seed: u64,
    pub rate_hz: f64,
    /// Standard deviation of the measurement noise per coordinate.
    pub noise_mm: f64,
    /// Head motion, spikes and dropouts on (off gives the clean head-fixed capture).
    pub capture_artifacts: bool,
}

impl Default for SpeakerConfig {
    fn default() -> Self {
        SpeakerConfig { frames: 9000, seed: 1, rate_hz: 120.0, noise_mm: 0.15, capture_artifacts: true }
    }
}

/// What the generator put in, for checking the analysis.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Truth {
    pub names: Vec<String>,
    pub rate_hz: f64,
    pub rest_mm: Vec<[f64; 3]>,
    /// Linearised displacement per unit of each jaw parameter at rest, per marker (mm per degree
    /// of opening, mm per mm of protrusion, mm per mm of lateral shift).
    pub jaw_fields: [Vec<[f64; 3]>; 3],
    /// Displacement per unit of the rounding and the lip-opening gestures, per marker.
    pub lip_fields: [Vec<[f64; 3]>; 2],
    pub gestures: Vec<Gestures>,
    pub head: Vec<HeadPose>,
}

/// A generated recording: what a capture system would deliver, the clean head-fixed marker
/// positions behind it, and the truth.
#[derive(Clone, Debug)]
pub struct Recording {
    pub observed: MarkerSet,
    pub head_fixed: MarkerSet,
    pub truth: Truth,
}

/// Marker positions in the head frame for the given gestures.
pub fn pose(specs: &[MarkerSpec], g: &Gestures) -> Vec<[f64; 3]> {
    specs.iter().map(|s| motion::displaced(s, g)).collect()
}

pub fn generate(config: &SpeakerConfig) -> Recording {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(config.seed);
    let gestures = motion::gesture_tracks(&mut rng, config.frames, config.rate_hz);
    record(&mut rng, config, gestures)
}

/// One phone-labelled take of the speaker: its labels and its recording.
#[derive(Clone, Debug)]
pub struct SpeechTake {
    pub labels: Vec<crate::anim::Interval>,
    pub recording: Recording,
}

/// The speaker saying `phones` (ARPAbet, `sp` for a pause; None: a random phone string), with
/// 0.3 s of silence before and after, recorded as `config` says (its `frames` are ignored: the
/// take lasts as long as the labels).
pub fn speech_take(config: &SpeakerConfig, phones: Option<&[String]>) -> SpeechTake {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(config.seed ^ 0x5eec_4000_0000_0000);
    let phones = phones.map_or_else(|| speech::random_utterance(&mut rng), <[String]>::to_vec);
    let labels = speech::timed(&mut rng, &phones, 0.3);
    let end = labels.last().map_or(0.0, |l| l.end_s);
    let frames = (end * config.rate_hz).floor() as usize + 1;
    let gestures = speech::gestures(&mut rng, &labels, config.rate_hz, frames);
    let config = SpeakerConfig { frames, ..config.clone() };
    SpeechTake { labels, recording: record(&mut rng, &config, gestures) }
}

/// The recording of `gestures`: the head's motion, the capture's noise and faults (as `config`
/// says), and the truth.
fn record(rng: &mut rand_chacha::ChaCha8Rng, config: &SpeakerConfig, gestures: Vec<Gestures>) -> Recording {
    let specs = layout();
    let names: Vec<String> = specs.iter().map(|s| s.name.clone()).collect();
    let head = if config.capture_artifacts {
        motion::head_track(rng, config.frames, config.rate_hz)
    } else {
        vec![HeadPose::identity(); config.frames]
    };

    let mut head_fixed = MarkerSet::new_missing(names.clone(), config.rate_hz, [true; 3], config.frames);
    let mut observed = head_fixed.clone();
    for f in 0..config.frames {
        for (m, p) in pose(&specs, &gestures[f]).into_iter().enumerate() {
            head_fixed.set_point(f, m, p);
            let q = head[f].apply(p);
            let noisy = q.map(|v| v + config.noise_mm * motion::normal(rng));
            observed.set_point(f, m, noisy);
        }
    }
    if config.capture_artifacts {
        motion::add_spikes_and_dropouts(rng, &mut observed);
    }
    let rest = Gestures::rest();
    let rest_mm = pose(&specs, &rest);
    let field = |d: Gestures, h: f64| -> Vec<[f64; 3]> {
        pose(&specs, &d).iter().zip(&rest_mm).map(|(a, b)| [0, 1, 2].map(|i| (a[i] - b[i]) / h)).collect()
    };
    let h = 1e-4;
    let truth = Truth {
        names,
        rate_hz: config.rate_hz,
        jaw_fields: [
            field(Gestures { jaw_open_deg: h, ..rest }, h),
            field(Gestures { jaw_protrusion_mm: h, ..rest }, h),
            field(Gestures { jaw_lateral_mm: h, ..rest }, h),
        ],
        lip_fields: [field(Gestures { lip_round: h, ..rest }, h), field(Gestures { lip_open: h, ..rest }, h)],
        rest_mm,
        gestures,
        head,
    };
    Recording { observed, head_fixed, truth }
}
