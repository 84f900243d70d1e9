//! facefactor's integration tests, one binary. Each module guards one stage of the pipeline;
//! numbers are checked against independent computations (closed forms, the synthetic speaker's
//! ground truth, brute-force references), never against the code's own earlier output.

mod align;
mod anim;
mod channels;
mod cli;
mod docs;
mod export;
mod export_channels;
mod face;
mod figures;
mod fuzz;
mod generated;
mod gpu;
mod hostile;
mod hprc;
mod io;
mod kill;
mod labiodental;
mod long_recording;
mod look;
mod model;
mod ownership;
mod phones;
mod prep;
mod sequence;
mod space;
mod speech;
mod stimuli;
mod synth;
mod util;
#[cfg(feature = "viewer")]
mod viewer;
mod voice;
