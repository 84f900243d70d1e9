//! Time-aligned material for animation and analysis: phone labels (and, with the stimuli issue,
//! tracks and their manipulations).

mod labels;

pub use labels::{Interval, LabelError, read_labels};
