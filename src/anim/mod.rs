//! Time-aligned material for animation and analysis: phone labels, tracks (factor values over
//! time) and the manipulations applied on top of them.

#![warn(missing_docs)]

pub mod behaviour;
pub mod channels;
mod labels;
mod manipulate;
mod track;

pub use channels::Channels;
pub use labels::{Interval, LabelError, LabelFile, read_label_file, read_labels, to_textgrid, to_textgrid_tiers};
pub use manipulate::{FactorGroup, Manipulation, ManipulationError, Manipulations};
pub use track::{Curve, FactorTrack, Interpolation, Keyframe, MAX_SIGMA, Track, TrackError, TrackFile};
