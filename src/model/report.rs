//! The fit report: the method's Table 1 (explained and cumulative variance per factor), plain
//! PCA and JADE ICA for comparison, and the diagnostics; as JSON and as a printed table.

use std::fmt;

use faer::{Mat, MatRef};
use serde::{Deserialize, Serialize};

use super::diagnostics::{self, ProxyTest, Reconstruction, WithinMarker};
use super::linalg::Eigen;
use super::{FactorKind, FactorModel, FitConfig, FitError, Metric};
use crate::mocap::AXIS_NAMES;
use crate::prep::PrepReport;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FactorRow {
    pub name: String,
    pub label: String,
    pub kind: FactorKind,
    pub guide: Option<String>,
    pub explained_pct: f64,
    pub cumulative_pct: f64,
}

/// Standard deviation of the jaw marker per model axis after preparation (absent axis: null).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AxisSigma {
    pub x: Option<f64>,
    pub y: Option<f64>,
    pub z: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IcaReport {
    pub components: usize,
    /// Variance share of each independent component, largest first.
    pub explained_pct: Vec<f64>,
    /// For each component: the factor whose scores it correlates with most, and |r|.
    pub best_factor: Vec<(String, f64)>,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FramesDropped {
    pub unaligned: usize,
    pub too_many_missing: usize,
    pub incomplete: usize,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    pub frames_total: usize,
    pub frames_used: usize,
    pub frames_dropped: FramesDropped,
    pub samples_gap_filled: usize,
    pub markers: usize,
    pub variables: usize,
    pub metric: Option<Metric>,
    pub factors: Vec<FactorRow>,
    pub pca_explained_pct: Vec<f64>,
    pub pca_cumulative_pct: Vec<f64>,
    pub ica: Option<IcaReport>,
    pub jaw_marker: Option<String>,
    pub jaw_sigma_mm: AxisSigma,
    pub within_marker_residual: Vec<WithinMarker>,
    pub proxy_test: Option<ProxyTest>,
    pub reconstruction: Reconstruction,
}

/// JADE on the first `k` plain-PCA component scores.
pub(super) fn ica_report(
    model: &FactorModel,
    z: MatRef<'_, f64>,
    factor_scores: &Mat<f64>,
    pca: &Eigen,
    k: usize,
) -> Option<IcaReport> {
    let k = k.min(pca.values.len());
    if k < 2 || pca.values[..k].iter().any(|&l| l <= 0.0) {
        return None;
    }
    let u = pca.vectors.subcols(0, k);
    let mut white = z * u;
    for j in 0..k {
        let s = 1.0 / pca.values[j].sqrt();
        white.col_as_slice_mut(j).iter_mut().for_each(|v| *v *= s);
    }
    let w = super::jade_rotation(&white);
    // Mixing: z ≈ s · Mᵀ with M = U diag(√λ) W; each component explains |M_j|² of the variance.
    let mixing =
        Mat::from_fn(u.nrows(), k, |r, c| (0..k).map(|i| u[(r, i)] * pca.values[i].sqrt() * w[(i, c)]).sum::<f64>());
    let sources = &white * &w;
    let mut rows: Vec<(f64, (String, f64))> = (0..k)
        .map(|c| {
            let explained = 100.0 * mixing.col(c).squared_norm_l2() / model.total_variance;
            let best = (0..model.factors.len())
                .map(|f| {
                    (
                        model.factors[f].name.clone(),
                        pearson(sources.col_as_slice(c), factor_scores.col_as_slice(f)).abs(),
                    )
                })
                .fold((String::new(), -1.0), |a, b| if b.1 > a.1 { b } else { a });
            (explained, best)
        })
        .collect();
    rows.sort_by(|a, b| b.0.total_cmp(&a.0));
    Some(IcaReport {
        components: k,
        explained_pct: rows.iter().map(|r| r.0).collect(),
        best_factor: rows.into_iter().map(|r| r.1).collect(),
    })
}

/// Pearson's correlation (0 when either side is constant).
pub fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len()) as f64;
    if n < 2.0 {
        return 0.0;
    }
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma).powi(2);
        sbb += (y - mb).powi(2);
    }
    if saa <= 0.0 || sbb <= 0.0 { 0.0 } else { sab / (saa * sbb).sqrt() }
}

#[allow(clippy::too_many_arguments)]
pub(super) fn build(
    model: &FactorModel,
    prep: &PrepReport,
    pca: &Eigen,
    ica: Option<IcaReport>,
    z: MatRef<'_, f64>,
    scores: &Mat<f64>,
    sd: &[f64],
    config: &FitConfig,
) -> Result<FitReport, FitError> {
    // R's diagonal: 1 for correlations, the variances for covariances.
    let r_diag: Vec<f64> = sd.iter().zip(&model.scale).map(|(s, k)| (s / k).powi(2)).collect();
    let pca_explained: Vec<f64> = pca.values.iter().map(|l| 100.0 * l / model.total_variance).collect();
    let pca_cumulative = pca_explained
        .iter()
        .scan(0.0, |c, v| {
            *c += v;
            Some(*c)
        })
        .collect();
    let jaw_marker = model
        .factors
        .iter()
        .find(|f| f.kind == FactorKind::Jaw)
        .and_then(|f| f.guide_index)
        .map(|g| model.variables[g].marker.clone());
    let mut jaw_sigma = AxisSigma::default();
    if let Some(jaw) = &jaw_marker {
        for (j, v) in model.variables.iter().enumerate().filter(|(_, v)| v.marker == *jaw) {
            let slot = match AXIS_NAMES[v.axis] {
                'x' => &mut jaw_sigma.x,
                'y' => &mut jaw_sigma.y,
                _ => &mut jaw_sigma.z,
            };
            *slot = Some(sd[j]);
        }
    }
    for name in &config.proxy_test {
        if !model.markers.contains(name) {
            return Err(FitError::UnknownProxy(name.clone()));
        }
        // A marker that never moves has no variance for the jaw to explain: the share is 0 / 0.
        let variance: f64 =
            (0..model.variables.len()).filter(|&j| model.variables[j].marker == *name).map(|j| r_diag[j]).sum();
        if !(variance > 0.0 && variance.is_finite()) {
            return Err(FitError::ConstantProxy(name.clone()));
        }
    }
    let proxy = (!config.proxy_test.is_empty()).then(|| diagnostics::proxy_test(model, &r_diag, &config.proxy_test));
    Ok(FitReport {
        frames_total: prep.frames_total,
        frames_used: prep.frames_used,
        frames_dropped: FramesDropped {
            unaligned: prep.dropped_unaligned,
            too_many_missing: prep.dropped_too_many_missing,
            incomplete: prep.dropped_incomplete,
        },
        samples_gap_filled: prep.samples_gap_filled,
        markers: model.markers.len(),
        variables: model.variables.len(),
        metric: Some(model.metric),
        factors: model
            .factors
            .iter()
            .map(|f| FactorRow {
                name: f.name.clone(),
                label: f.label.clone(),
                kind: f.kind,
                guide: f.guide.clone(),
                explained_pct: f.explained_pct,
                cumulative_pct: f.cumulative_pct,
            })
            .collect(),
        pca_explained_pct: pca_explained,
        pca_cumulative_pct: pca_cumulative,
        ica,
        jaw_marker,
        jaw_sigma_mm: jaw_sigma,
        within_marker_residual: diagnostics::within_marker(model, &r_diag),
        proxy_test: proxy,
        reconstruction: diagnostics::reconstruction(model, z, scores),
    })
}

impl FitReport {
    /// The report as the one JSON object `--json` prints.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("the report serialises")
    }
}

impl fmt::Display for FitReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let d = &self.frames_dropped;
        writeln!(
            f,
            "Frames: {} in the recording, {} used (dropped: {} unaligned, {} with too many markers missing, {} incomplete after gap filling; {} samples gap-filled)",
            self.frames_total, self.frames_used, d.unaligned, d.too_many_missing, d.incomplete, self.samples_gap_filled
        )?;
        let metric = match self.metric {
            Some(Metric::Covariance) => "covariance",
            _ => "correlation",
        };
        writeln!(f, "Data: {} markers, {} variables, metric {metric}", self.markers, self.variables)?;
        writeln!(f)?;
        writeln!(
            f,
            "{:<6} {:<10} {:<8} {:>12} {:>13}  label",
            "factor", "kind", "guide", "explained %", "cumulative %"
        )?;
        for r in &self.factors {
            let kind = match r.kind {
                FactorKind::Jaw => "jaw",
                FactorKind::Principal => "principal",
            };
            writeln!(
                f,
                "{:<6} {:<10} {:<8} {:>12.1} {:>13.1}  {}",
                r.name,
                kind,
                r.guide.as_deref().unwrap_or("-"),
                r.explained_pct,
                r.cumulative_pct,
                r.label
            )?;
        }
        writeln!(f)?;
        let list = |v: &[f64]| v.iter().map(|x| format!("{x:.1}")).collect::<Vec<_>>().join(" ");
        writeln!(f, "Plain PCA, explained % per component:  {}", list(&self.pca_explained_pct))?;
        writeln!(f, "Plain PCA, cumulative %:               {}", list(&self.pca_cumulative_pct))?;
        if let Some(ica) = &self.ica {
            let best: Vec<String> = ica.best_factor.iter().map(|(n, r)| format!("{n} ({r:.2})")).collect();
            writeln!(f, "JADE ICA on {} PCs, explained %:        {}", ica.components, list(&ica.explained_pct))?;
            writeln!(f, "  closest factor (|r|):                {}", best.join(" "))?;
        }
        if let Some(jaw) = &self.jaw_marker {
            let s = &self.jaw_sigma_mm;
            let show = |v: Option<f64>| v.map_or("absent".to_string(), |v| format!("{v:.2} mm"));
            writeln!(f, "Jaw marker {jaw}: sigma x {}, y {}, z {}", show(s.x), show(s.y), show(s.z))?;
        }
        for w in &self.within_marker_residual {
            writeln!(
                f,
                "Within-marker residual: {:.1} % of {}'s variance is left after {}",
                w.residual_pct,
                w.guide,
                w.after.join(", ")
            )?;
        }
        if let Some(p) = &self.proxy_test {
            let per: Vec<String> = p.per_marker.iter().map(|(n, v)| format!("{n} {v:.1} %")).collect();
            writeln!(
                f,
                "Jaw-proxy test: the jaw factors leave {:.1} % of the variance of {} unexplained ({})",
                p.unexplained_pct,
                p.markers.join(", "),
                per.join(", ")
            )?;
        }
        let rec = &self.reconstruction;
        if !rec.markers.is_empty() {
            writeln!(
                f,
                "Reconstruction error from the first k factors (mm; mean over markers of the RMS, and the largest error):"
            )?;
            for (k, (rms, max)) in rec.rms_mm.iter().zip(&rec.max_mm).enumerate() {
                let mean = rms.iter().sum::<f64>() / rms.len() as f64;
                let (worst, value) =
                    max.iter().enumerate().fold((0, 0.0), |a, (i, &v)| if v > a.1 { (i, v) } else { a });
                writeln!(f, "  k = {}: RMS {mean:.2}, max {value:.2} ({})", k + 1, rec.markers[worst])?;
            }
        }
        Ok(())
    }
}
