//! facefactor: a functional face model from speech motion capture, and a face it animates.
//!
//! The pipeline runs one way; each module knows only those before it:
//!
//! | stage | modules |
//! |---|---|
//! | recordings in | [`mocap`] reads C3D, TRC and CSV markers (missing samples are `NaN`); [`synth`] makes a synthetic speaker with known ground truth and the default head; [`builtin`] fits and teaches that speaker |
//! | preparation | [`prep`] removes head motion (Kabsch on skull markers), fills short gaps and low-passes |
//! | the model | [`model`] fits three jaw factors guided by a chin marker and principal lip factors of what remains, with PCA, JADE ICA and the report; [`figures`] draws the method's figures; [`phones`] computes per-phone statistics |
//! | time | [`anim`] reads phone labels and tracks (keyframes, scores) and applies manipulations; [`align`] aligns a recording and its words offline; [`espeak`] says words alone with a synthetic voice and its phone times; [`speech`] learns a speaker's coarticulation and says labels as tracks |
//! | the face | [`rig`] reads meshes and bindings and skins the markers' motion over the surface; [`appearance`] decides how each part looks; [`scene`] joins a driven rig to the renderer |
//! | the GPU | [`gpu`] deforms the mesh in a WGSL compute pass and rasterises it with wgpu (lavapipe without a GPU); `viewer` (feature `viewer`) is the animator's window |
//! | out | [`output`] writes frame folders with their manifest, videos and WAV headers; [`stimuli`] makes whole stimulus sets from a design file; [`export`] writes glTF with a morph target per factor |
//! | shared | [`fsutil`] writes files whole or not at all and never over a user's; [`text`] decodes text files; [`numbers`] prints numbers for messages; [`fuzzing`] is what the fuzz targets call |
//!
//! ```no_run
//! use facefactor::{mocap, model, prep};
//! let loaded = mocap::read("speaker.c3d".as_ref(), &mocap::ReadOptions::default())?;
//! let config = prep::PrepConfig { reference: vec!["A1".into(), "A2".into(), "A3".into()], ..Default::default() };
//! let resolved = config.resolve(&loaded.markers)?;
//! let prepared = prep::prepare(loaded.markers, &resolved)?;
//! let fit = model::FitConfig {
//!     metric: model::Metric::Correlation,
//!     guides: ["z", "y", "x"].iter().map(|a| model::Variable::parse(&format!("E7.{a}")).unwrap()).collect(),
//!     principal: 2,
//!     ica: 5,
//!     proxy_test: vec![],
//!     eigen: model::EigenMethod::Auto,
//! };
//! let model = model::fit(&prepared, &resolved, None, &fit)?;
//! println!("{}", model.report);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod align;
pub mod anim;
pub mod appearance;
pub mod builtin;
pub mod espeak;
pub mod export;
pub mod figures;
pub mod fsutil;
pub mod fuzzing;
pub mod gpu;
pub mod mocap;
pub mod model;
pub mod numbers;
pub mod output;
pub mod phones;
pub mod prep;
pub mod rig;
pub mod scene;
pub mod speech;
pub mod stimuli;
pub mod synth;
pub mod text;
mod untrusted;
#[cfg(feature = "viewer")]
pub mod viewer;
