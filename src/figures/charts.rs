//! Plain charts: the variance per factor beside plain PCA's, the reconstruction error per marker
//! for k = 1..K factors, and phones in a plane of two factors.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{FONT, Figure};
use crate::model::FactorModel;

pub struct VarianceChart {
    pub factors: Vec<(String, f64)>,
    pub pca: Vec<f64>,
}

pub fn variance_chart(model: &FactorModel) -> VarianceChart {
    VarianceChart {
        factors: model.report.factors.iter().map(|f| (f.name.clone(), f.explained_pct)).collect(),
        pca: model.report.pca_explained_pct.clone(),
    }
}

impl Figure for VarianceChart {
    fn name(&self) -> String {
        "variance".into()
    }

    fn size(&self) -> (u32, u32) {
        (800, 500)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        root.fill(&WHITE)?;
        let n = self.factors.len().max(self.pca.len());
        let top = self.factors.iter().map(|f| f.1).chain(self.pca.iter().copied()).fold(0.0, f64::max) * 1.15 + 1.0;
        let mut chart = ChartBuilder::on(root)
            .caption("Variance explained per factor, and by plain PCA", (FONT, 20))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..n as f64, 0.0..top)?;
        let names: Vec<String> = (0..n)
            .map(|i| self.factors.get(i).map_or(format!("PC{}", i + 1), |f| format!("{} / PC{}", f.0, i + 1)))
            .collect();
        let formatter = |x: &f64| {
            let i = x.floor() as usize;
            if (x - i as f64 - 0.5).abs() < 1e-6 { names.get(i).cloned().unwrap_or_default() } else { String::new() }
        };
        chart
            .configure_mesh()
            .x_desc("component (model factor / plain PCA component)")
            .y_desc("explained variance (%)")
            .label_style((FONT, 14))
            .x_labels(2 * n + 1)
            .x_label_formatter(&formatter)
            .axis_desc_style((FONT, 15))
            .disable_x_mesh()
            .draw()?;
        let model_color = RGBColor(200, 90, 30);
        let pca_color = RGBColor(90, 90, 90);
        chart
            .draw_series(
                self.factors
                    .iter()
                    .enumerate()
                    .map(|(i, f)| Rectangle::new([(i as f64 + 0.1, 0.0), (i as f64 + 0.5, f.1)], model_color.filled())),
            )?
            .label("functional model (jaw factors, then lip PCs)")
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], model_color.filled()));
        chart
            .draw_series(
                self.pca
                    .iter()
                    .enumerate()
                    .map(|(i, v)| Rectangle::new([(i as f64 + 0.5, 0.0), (i as f64 + 0.9, *v)], pca_color.filled())),
            )?
            .label("plain PCA")
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], pca_color.filled()));
        super::legend(&mut chart)?;
        Ok(())
    }
}

pub struct ReconstructionChart {
    pub markers: Vec<String>,
    /// `rms_mm[k - 1][marker]`.
    pub rms_mm: Vec<Vec<f64>>,
}

pub fn reconstruction_chart(model: &FactorModel) -> ReconstructionChart {
    ReconstructionChart {
        markers: model.report.reconstruction.markers.clone(),
        rms_mm: model.report.reconstruction.rms_mm.clone(),
    }
}

impl Figure for ReconstructionChart {
    fn name(&self) -> String {
        "reconstruction".into()
    }

    fn size(&self) -> (u32, u32) {
        ((320 + 16 * self.markers.len()).clamp(700, 1800) as u32, 520)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        root.fill(&WHITE)?;
        let m = self.markers.len();
        let top = self.rms_mm.iter().flatten().copied().fold(0.0, f64::max) * 1.1 + 0.05;
        let mut chart = ChartBuilder::on(root)
            .caption("Reconstruction error per marker from the first k factors", (FONT, 20))
            .margin(15)
            .x_label_area_size(70)
            .y_label_area_size(60)
            .build_cartesian_2d(-0.5..(m as f64 - 0.5), 0.0..top)?;
        let markers = &self.markers;
        let formatter = |x: &f64| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 {
                markers.get(i as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .x_desc("marker")
            .y_desc("RMS error over frames (mm)")
            .label_style((FONT, 14))
            .x_labels(m)
            .x_label_formatter(&formatter)
            .x_label_style((FONT, 12).into_font().transform(FontTransform::Rotate90))
            .axis_desc_style((FONT, 15))
            .light_line_style(WHITE)
            .draw()?;
        for (k, row) in self.rms_mm.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            chart
                .draw_series(LineSeries::new(
                    row.iter().enumerate().map(|(i, v)| (i as f64, *v)),
                    color.stroke_width(2),
                ))?
                .label(format!("k = {}", k + 1))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        }
        super::legend(&mut chart)?;
        Ok(())
    }
}

/// A phone's mean scores in a plane of two factors, and their standard deviations.
#[derive(Clone, Debug)]
pub struct PhonePoint {
    pub label: String,
    pub mean: [f64; 2],
    pub sd: [f64; 2],
}

/// Phones placed at their mean factor scores in a plane of two factors, with ±1σ bars.
pub struct PhonePlane {
    pub file: String,
    pub title: String,
    pub axes: [String; 2],
    pub phones: Vec<PhonePoint>,
}

pub fn phone_plane(file: &str, title: &str, axes: [String; 2], phones: Vec<PhonePoint>) -> PhonePlane {
    PhonePlane { file: file.into(), title: title.into(), axes, phones }
}

impl Figure for PhonePlane {
    fn name(&self) -> String {
        self.file.clone()
    }

    fn size(&self) -> (u32, u32) {
        (800, 760)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        root.fill(&WHITE)?;
        let span = |lo: f64, hi: f64| {
            let pad = 0.1 * (hi - lo).max(0.5);
            (lo - pad)..(hi + pad)
        };
        let extent = |a: usize| {
            self.phones
                .iter()
                .fold((0.0f64, 0.0f64), |(lo, hi), p| (lo.min(p.mean[a] - p.sd[a]), hi.max(p.mean[a] + p.sd[a])))
        };
        let ((x0, x1), (y0, y1)) = (extent(0), extent(1));
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, (FONT, 20))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(span(x0, x1), span(y0, y1))?;
        chart
            .configure_mesh()
            .x_desc(format!("{} score (σ units)", self.axes[0]))
            .y_desc(format!("{} score (σ units)", self.axes[1]))
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 15))
            .light_line_style(WHITE)
            .draw()?;
        let spread = RGBColor(120, 140, 200);
        chart
            .draw_series(self.phones.iter().flat_map(|p| {
                let ([x, y], [sx, sy]) = (p.mean, p.sd);
                [
                    PathElement::new(vec![(x - sx, y), (x + sx, y)], spread.stroke_width(1)),
                    PathElement::new(vec![(x, y - sy), (x, y + sy)], spread.stroke_width(1)),
                ]
            }))?
            .label("±1σ over the phone's tokens")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], spread.stroke_width(1)));
        chart
            .draw_series(self.phones.iter().map(|p| Circle::new((p.mean[0], p.mean[1]), 3, BLACK.filled())))?
            .label("mean at the phone's midpoint")
            .legend(|(x, y)| Circle::new((x + 10, y), 3, BLACK.filled()));
        // Labels sit up and to the right of their point, clear of the σ bars.
        chart.draw_series(
            self.phones
                .iter()
                .map(|p| EmptyElement::at((p.mean[0], p.mean[1])) + Text::new(p.label.clone(), (5, -19), (FONT, 15))),
        )?;
        super::legend(&mut chart)?;
        Ok(())
    }
}
