//! The functional face model (after Maeda, Toda, Carlen & Maftah 2002): arbitrary orthogonal
//! factors guided by the jaw marker's coordinates, then principal factors of what remains; with
//! plain PCA and JADE ICA for comparison, factor scores, synthesis and the method's diagnostics.
//! Knows nothing of meshes or GPUs.

mod arbitrary;
mod diagnostics;
mod file;
mod jade;
mod linalg;
pub mod lips;
mod report;
mod scores;

use faer::Mat;
use serde::{Deserialize, Serialize};

use crate::mocap::{AXIS_NAMES, AxisMap, MarkerSet};
use crate::prep::{FrameStatus, Prepared, ResolvedPrep};

pub use arbitrary::{ArbitraryError, ArbitraryFactor, arbitrary_factors};
pub use diagnostics::{ProxyTest, Reconstruction, WithinMarker};
pub use file::{FORMAT_VERSION, ModelFileError};
pub use jade::jade_rotation;
pub use linalg::{Eigen, EigenError, EigenMethod, Gram, SymOperator, leading_eigenpairs, top_eigen};
pub use lips::LipClosure;
pub use report::{FactorRow, FitReport, IcaReport, pearson};
pub use scores::{ScoreError, score_prepared, score_standardized, scored_rows};

/// What R is: correlations (the method's choice: every coordinate weighs the same) or covariances.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Metric {
    Correlation,
    Covariance,
}

/// One analysed coordinate: a marker and a model axis.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Variable {
    pub marker: String,
    pub axis: usize,
}

impl Variable {
    /// `E7.z`
    pub fn label(&self) -> String {
        format!("{}.{}", self.marker, AXIS_NAMES[self.axis])
    }

    pub fn parse(text: &str) -> Option<Variable> {
        let (marker, axis) = text.rsplit_once('.')?;
        let axis = AXIS_NAMES.iter().position(|c| axis.len() == 1 && axis.starts_with(*c))?;
        (!marker.is_empty()).then(|| Variable { marker: marker.to_string(), axis })
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FactorKind {
    /// An arbitrary factor guided by one coordinate (the jaw marker's, in the method).
    Jaw,
    Principal,
}

/// How to fit.
#[derive(Clone, Debug)]
pub struct FitConfig {
    pub metric: Metric,
    /// Guide coordinates of the arbitrary factors, in extraction order.
    pub guides: Vec<Variable>,
    /// Principal factors after the arbitrary ones.
    pub principal: usize,
    /// Plain-PCA components given to JADE.
    pub ica: usize,
    /// Markers whose variance left after the arbitrary factors is reported (the jaw-proxy test).
    pub proxy_test: Vec<String>,
    pub eigen: EigenMethod,
}

/// One factor of the model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Factor {
    /// `f1`, `f2`, …
    pub name: String,
    /// What it is, for people: "jaw vertical (E7.z)", "lips PC 1".
    pub label: String,
    pub kind: FactorKind,
    /// The guide coordinate of an arbitrary factor.
    pub guide: Option<String>,
    /// Index of the guide among the variables.
    pub guide_index: Option<usize>,
    /// The guide's variance left when this factor was extracted (arbitrary factors).
    pub guide_variance: Option<f64>,
    /// Eigenvalue (principal factors).
    pub eigenvalue: Option<f64>,
    /// Loadings in the metric's units (one per variable).
    pub loading: Vec<f64>,
    pub explained_pct: f64,
    pub cumulative_pct: f64,
}

/// The fitted model: everything needed to synthesise and to score new recordings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FactorModel {
    pub format_version: u32,
    pub metric: Metric,
    /// Analysed markers, in variable order.
    pub markers: Vec<String>,
    pub axes_present: [bool; 3],
    /// The mapping from the fitted file's axes, applied to new recordings too.
    pub axis_map: Option<AxisMap>,
    pub rate_hz: f64,
    pub variables: Vec<Variable>,
    /// Mean of each variable, mm.
    pub mean: Vec<f64>,
    /// Standard deviation (correlation) or 1 (covariance): data = mean + scale · standardised.
    pub scale: Vec<f64>,
    pub total_variance: f64,
    pub factors: Vec<Factor>,
    pub prep: ResolvedPrep,
    pub report: FitReport,
    /// The posture in which the speaker's lips meet, where the fit found one (see [`lips`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lip_closure: Option<LipClosure>,
}

#[derive(Debug, thiserror::Error)]
pub enum FitError {
    #[error("only {0} frames are usable; the model needs at least 3 (see the dropped-frame counts)")]
    TooFewFrames(usize),
    #[error("guide {0} is not an analysed coordinate (is the marker excluded, or the axis absent?)")]
    UnknownGuide(String),
    #[error("variable {0} does not vary in the used frames; exclude the marker or use --metric covariance")]
    Constant(String),
    #[error("proxy-test marker {0} is not analysed")]
    UnknownProxy(String),
    #[error(
        "proxy-test marker {0} does not move in the used frames: there is no variance for the jaw to explain; leave it out of --proxy-test"
    )]
    ConstantProxy(String),
    #[error("the fitted model is invalid in {field} ({message}); it is not saved")]
    Invalid { field: String, message: String },
    #[error(transparent)]
    Arbitrary(#[from] ArbitraryError),
    #[error(transparent)]
    Eigen(#[from] EigenError),
}

impl FactorModel {
    /// Loadings in data units (mm per unit score) of factor `k`: scale ∘ a.
    pub fn loading_mm(&self, k: usize) -> Vec<f64> {
        self.factors[k].loading.iter().zip(&self.scale).map(|(a, s)| a * s).collect()
    }

    /// Marker positions (analysed markers, variable order) for factor values in σ units:
    /// μ + Σ f_k (S a_k).
    pub fn synthesize(&self, values: &[f64]) -> Vec<f64> {
        let mut x = self.mean.clone();
        for (k, &f) in values.iter().enumerate().take(self.factors.len()) {
            for ((xi, a), s) in x.iter_mut().zip(&self.factors[k].loading).zip(&self.scale) {
                *xi += f * a * s;
            }
        }
        x
    }
}

/// The analysed data of the complete frames, in mm, stored variables × frames (one column per
/// frame): frames copy in contiguously from the frame-major recording, and `xt.transpose()` is the
/// frames × variables matrix D of the method, laid out row by row.
pub struct DataMatrix {
    pub variables: Vec<Variable>,
    pub xt: Mat<f64>,
    /// Mean of each variable over the frames, mm.
    pub mean: Vec<f64>,
    /// Standard deviation of each variable (divisor n − 1), mm.
    pub sd: Vec<f64>,
}

impl DataMatrix {
    /// Collects the analysed coordinates of the frames that preparation marked complete.
    pub fn from_prepared(prepared: &Prepared) -> DataMatrix {
        let set = &prepared.markers;
        let axes = set.present_axes();
        let variables: Vec<Variable> = prepared
            .analysed
            .iter()
            .flat_map(|&m| axes.iter().map(move |&a| Variable { marker: set.names[m].clone(), axis: a }))
            .collect();
        let columns: Vec<usize> =
            prepared.analysed.iter().flat_map(|&m| axes.iter().map(move |&a| m * 3 + a)).collect();
        let frames: Vec<usize> = (0..set.frames()).filter(|&f| prepared.status[f] == FrameStatus::Complete).collect();
        let mut xt = Mat::<f64>::zeros(columns.len(), frames.len());
        // Mean and variance in the same pass, on values shifted by the first frame's (so that a
        // large offset does not cancel the digits of a small spread).
        let shift: Vec<f64> =
            frames.first().map_or(vec![0.0; columns.len()], |&f| columns.iter().map(|&c| set.frame(f)[c]).collect());
        let (mut sum, mut sum_sq) = (vec![0.0; columns.len()], vec![0.0; columns.len()]);
        for (i, &f) in frames.iter().enumerate() {
            let row = set.frame(f);
            for ((((dst, &c), k), s), q) in
                xt.col_as_slice_mut(i).iter_mut().zip(&columns).zip(&shift).zip(&mut sum).zip(&mut sum_sq)
            {
                let v = row[c];
                *dst = v;
                let d = v - k;
                *s += d;
                *q += d * d;
            }
        }
        let n = frames.len() as f64;
        let mean = sum.iter().zip(&shift).map(|(s, k)| k + s / n).collect();
        let sd = sum.iter().zip(&sum_sq).map(|(s, q)| ((q - s * s / n) / (n - 1.0)).max(0.0).sqrt()).collect();
        DataMatrix { variables, xt, mean, sd }
    }
}

/// Fits the model to prepared data. `axis_map` and `prep` are recorded in the model.
pub fn fit(
    prepared: &Prepared,
    prep: &ResolvedPrep,
    axis_map: Option<AxisMap>,
    config: &FitConfig,
) -> Result<FactorModel, FitError> {
    let DataMatrix { variables, xt, mean, sd } = DataMatrix::from_prepared(prepared);
    let (p, n) = (xt.nrows(), xt.ncols());
    if n < 3 {
        return Err(FitError::TooFewFrames(n));
    }
    let labels: Vec<String> = variables.iter().map(Variable::label).collect();
    let guides: Vec<usize> = config
        .guides
        .iter()
        .map(|g| labels.iter().position(|l| *l == g.label()).ok_or_else(|| FitError::UnknownGuide(g.label())))
        .collect::<Result<_, _>>()?;

    // A coordinate that does not move cannot be standardised (NaN-safe comparison).
    let constant = (0..p).find(|&j| !(sd[j] > 1e-9 * (1.0 + mean[j].abs())));
    if let (Metric::Correlation, Some(j)) = (config.metric, constant) {
        return Err(FitError::Constant(labels[j].clone()));
    }
    let scale: Vec<f64> = if config.metric == Metric::Correlation { sd.clone() } else { vec![1.0; p] };
    let mut zt = xt;
    // Standardise in place, frame by frame: z = (x − μ) / s.
    let inv: Vec<f64> = scale.iter().map(|s| 1.0 / s).collect();
    for f in 0..n {
        for ((v, m), k) in zt.col_as_slice_mut(f).iter_mut().zip(&mean).zip(&inv) {
            *v = (*v - m) * k;
        }
    }
    let z = zt.transpose();
    let r_diagonal: Vec<f64> = sd.iter().zip(&scale).map(|(s, k)| (s / k).powi(2)).collect();
    let total_variance: f64 = r_diagonal.iter().sum();
    let r = Gram::with_diagonal(z, r_diagonal);

    let arbitrary = arbitrary_factors(&r, &guides)?;
    let a = Mat::from_fn(p, arbitrary.len(), |i, j| arbitrary[j].loading[i]);
    let (principal, pca) =
        leading_eigenpairs(&r, a.as_ref(), config.principal.min(p - arbitrary.len()), 6.max(config.ica), config.eigen)?;

    let mut factors = Vec::new();
    let mut cumulative = 0.0;
    for (j, f) in arbitrary.iter().enumerate() {
        let explained = 100.0 * f.loading.iter().map(|v| v * v).sum::<f64>() / total_variance;
        cumulative += explained;
        let axis_word = ["lateral", "frontal", "vertical"][variables[f.guide].axis];
        factors.push(Factor {
            name: format!("f{}", j + 1),
            label: format!("jaw {axis_word} ({})", labels[f.guide]),
            kind: FactorKind::Jaw,
            guide: Some(labels[f.guide].clone()),
            guide_index: Some(f.guide),
            guide_variance: Some(f.guide_variance),
            eigenvalue: None,
            loading: f.loading.clone(),
            explained_pct: explained,
            cumulative_pct: cumulative,
        });
    }
    for (i, &lambda) in principal.values.iter().enumerate() {
        let explained = 100.0 * lambda / total_variance;
        cumulative += explained;
        let mut loading: Vec<f64> = (0..p).map(|r| principal.vectors[(r, i)] * lambda.max(0.0).sqrt()).collect();
        orient(&mut loading);
        factors.push(Factor {
            name: format!("f{}", factors.len() + 1),
            label: format!("lips PC {}", i + 1),
            kind: FactorKind::Principal,
            guide: None,
            guide_index: None,
            guide_variance: None,
            eigenvalue: Some(lambda),
            loading,
            explained_pct: explained,
            cumulative_pct: cumulative,
        });
    }

    let markers: Vec<String> = prepared.analysed.iter().map(|&m| prepared.markers.names[m].clone()).collect();
    let mut model = FactorModel {
        format_version: FORMAT_VERSION,
        metric: config.metric,
        markers,
        axes_present: prepared.markers.axes_present,
        axis_map,
        rate_hz: prepared.markers.rate_hz,
        variables,
        mean,
        scale,
        total_variance,
        factors,
        prep: prep.clone(),
        report: FitReport::default(),
        lip_closure: None,
    };
    let scores = scores::score_standardized(&model, z);
    let ica = report::ica_report(&model, z, &scores, &pca, config.ica);
    model.report = report::build(&model, &prepared.report, &pca, ica, z, &scores, &sd, config)?;
    // What loading would refuse is refused here, before anything is saved.
    model.check().map_err(|(field, message)| FitError::Invalid { field, message })?;
    Ok(model)
}

/// Principal loadings have an arbitrary sign: make the largest one positive, so fits are stable.
fn orient(loading: &mut [f64]) {
    let big = loading.iter().copied().fold(0.0f64, |m, v| if v.abs() > m.abs() { v } else { m });
    if big < 0.0 {
        loading.iter_mut().for_each(|v| *v = -*v);
    }
}

/// The model's preparation applied to a new recording, axes mapped as at fitting.
pub fn prepare_like(model: &FactorModel, set: &MarkerSet) -> Result<Prepared, crate::prep::PrepError> {
    let set = match &model.axis_map {
        Some(map) => map.apply(set)?,
        None => set.clone(),
    };
    crate::prep::prepare(set, &model.prep)
}
