//! facefactor: a functional face model from speech motion capture.
//!
//! The pipeline runs one way: [`mocap`] reads marker recordings, [`prep`] aligns, fills and
//! filters them, [`model`] fits three jaw factors guided by a chin marker and principal lip factors
//! of what remains, and [`synth`] provides a synthetic speaker with known ground truth.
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
