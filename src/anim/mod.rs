//! Time-aligned material for animation and analysis: phone labels, tracks (factor values over
//! time) and the manipulations applied on top of them.

mod labels;
mod manipulate;
mod track;

pub use labels::{Interval, LabelError, read_labels, to_textgrid};
pub use manipulate::{FactorGroup, Manipulation, ManipulationError, Manipulations};
pub use track::{Curve, FactorTrack, Interpolation, Keyframe, Track, TrackError, TrackFile};
