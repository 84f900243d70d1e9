//! Each factor's effect as displacement vectors at ±kσ on the marker wireframe at the mean
//! position, in the frontal (x–z) and profile (y–z) views: the method's figures 3 and 4.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{FONT, Figure, NEGATIVE, POSITIVE, axis_title};
use crate::model::FactorModel;

pub struct FactorVectors {
    pub factor: String,
    pub label: String,
    pub explained_pct: f64,
    pub markers: Vec<String>,
    /// Mean position per marker (absent axis: 0).
    pub mean: Vec<[f64; 3]>,
    /// Displacement per marker for +1σ of the factor (mm).
    pub per_sigma: Vec<[f64; 3]>,
    /// The multiple of σ drawn.
    pub k: f64,
    /// Views drawn, as (horizontal axis, vertical axis, title).
    pub views: Vec<(usize, usize, &'static str)>,
    pub edges: Vec<(usize, usize)>,
}

/// Lines between neighbouring markers, so that the markers read as a face: each marker joins its
/// three nearest neighbours that lie within twice the typical neighbour spacing.
pub fn wireframe_edges(points: &[[f64; 3]]) -> Vec<(usize, usize)> {
    let n = points.len();
    let dist = |a: usize, b: usize| (0..3).map(|k| (points[a][k] - points[b][k]).powi(2)).sum::<f64>().sqrt();
    let mut nearest: Vec<Vec<(f64, usize)>> = (0..n)
        .map(|i| {
            let mut d: Vec<(f64, usize)> = (0..n).filter(|&j| j != i).map(|j| (dist(i, j), j)).collect();
            d.sort_by(|a, b| a.0.total_cmp(&b.0));
            d.truncate(3);
            d
        })
        .collect();
    let mut firsts: Vec<f64> = nearest.iter().filter_map(|d| d.first().map(|x| x.0)).collect();
    firsts.sort_by(f64::total_cmp);
    let limit = 2.0 * firsts.get(firsts.len() / 2).copied().unwrap_or(f64::INFINITY);
    let mut edges: Vec<(usize, usize)> = Vec::new();
    for (i, near) in nearest.iter_mut().enumerate() {
        for &(d, j) in near.iter() {
            let e = (i.min(j), i.max(j));
            if d <= limit && !edges.contains(&e) {
                edges.push(e);
            }
        }
    }
    edges
}

/// The figure of factor `k`, with k chosen so that the largest vector is about a tenth of the face.
pub fn factor_vectors(model: &FactorModel, k: usize) -> FactorVectors {
    let f = &model.factors[k];
    let loading = model.loading_mm(k);
    let m = model.markers.len();
    let (mut mean, mut per_sigma) = (vec![[0.0; 3]; m], vec![[0.0; 3]; m]);
    for (j, v) in model.variables.iter().enumerate() {
        let i = model.markers.iter().position(|n| *n == v.marker).expect("variables name analysed markers");
        mean[i][v.axis] = model.mean[j];
        per_sigma[i][v.axis] = loading[j];
    }
    let extent = (0..3)
        .map(|a| {
            let (lo, hi) =
                mean.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p[a]), hi.max(p[a])));
            hi - lo
        })
        .fold(0.0, f64::max);
    let longest = per_sigma.iter().map(|d| d.iter().map(|v| v * v).sum::<f64>().sqrt()).fold(0.0, f64::max);
    let k_sigma = if longest > 0.0 { (0.1 * extent / longest).round().clamp(1.0, 10.0) } else { 1.0 };
    let present = model.axes_present;
    let views: Vec<(usize, usize, &'static str)> = [(0, 2, "frontal view"), (1, 2, "profile view")]
        .into_iter()
        .filter(|&(h, v, _)| present[h] && present[v])
        .collect();
    FactorVectors {
        factor: f.name.clone(),
        label: format!("{}, {}", f.name, f.label),
        explained_pct: f.explained_pct,
        markers: model.markers.clone(),
        edges: wireframe_edges(&mean),
        mean,
        per_sigma,
        k: k_sigma,
        views,
    }
}

impl Figure for FactorVectors {
    fn name(&self) -> String {
        format!("{}_vectors", self.factor)
    }

    fn size(&self) -> (u32, u32) {
        (560 * self.views.len().max(1) as u32, 640)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        root.fill(&WHITE)?;
        let caption =
            format!("{}, {:.1} % of the variance: displacements at ±{}σ", self.label, self.explained_pct, self.k);
        let root = root.titled(&caption, (FONT, 20))?;
        let panels = root.split_evenly((1, self.views.len().max(1)));
        for (panel, &(h, v, title)) in panels.iter().zip(&self.views) {
            // Equal millimetres per pixel on both axes: pad the shorter range.
            let span = |a: usize| {
                let (lo, hi) = self
                    .mean
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p[a]), hi.max(p[a])));
                (lo, hi)
            };
            let ((h0, h1), (v0, v1)) = (span(h), span(v));
            let half = 0.5 * ((h1 - h0).max(v1 - v0)) * 1.15 + 2.0;
            let (hc, vc) = (0.5 * (h0 + h1), 0.5 * (v0 + v1));
            let mut chart = ChartBuilder::on(panel)
                .caption(title, (FONT, 18))
                .margin(12)
                .x_label_area_size(45)
                .y_label_area_size(55)
                .build_cartesian_2d((hc - half)..(hc + half), (vc - half)..(vc + half))?;
            chart
                .configure_mesh()
                .x_desc(axis_title(h))
                .y_desc(axis_title(v))
                .label_style((FONT, 14))
                .axis_desc_style((FONT, 15))
                .light_line_style(WHITE)
                .draw()?;
            let at = |p: &[f64; 3]| (p[h], p[v]);
            chart.draw_series(self.edges.iter().map(|&(a, b)| {
                PathElement::new(vec![at(&self.mean[a]), at(&self.mean[b])], RGBColor(170, 170, 170).stroke_width(1))
            }))?;
            chart.draw_series(self.mean.iter().map(|p| Circle::new(at(p), 2, BLACK.filled())))?;
            let tip = |i: usize, sign: f64| {
                let p = self.mean[i];
                let d = self.per_sigma[i];
                (p[h] + sign * self.k * d[h], p[v] + sign * self.k * d[v])
            };
            for i in 0..self.mean.len() {
                chart.draw_series(LineSeries::new([at(&self.mean[i]), tip(i, 1.0)], POSITIVE.stroke_width(2)))?;
                chart.draw_series(DashedLineSeries::new(
                    [at(&self.mean[i]), tip(i, -1.0)],
                    3,
                    2,
                    NEGATIVE.stroke_width(2),
                ))?;
            }
            chart.draw_series((0..self.mean.len()).map(|i| Circle::new(tip(i, 1.0), 2, POSITIVE.filled())))?;
            // The legend, drawn once per panel as its own two series.
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
                .label(format!("+{}σ", self.k))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], POSITIVE.stroke_width(2)));
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
                .label(format!("−{}σ", self.k))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 6, y)], NEGATIVE.stroke_width(2)));
            super::legend(&mut chart)?;
        }
        Ok(())
    }
}
