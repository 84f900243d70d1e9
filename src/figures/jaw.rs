//! The jaw marker's positions in 3D with their projections on the three planes and the principal
//! axis of the midsagittal (y–z) projection: the method's figure 2.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{FONT, Figure};
use crate::model::FactorModel;
use crate::prep::Prepared;

pub struct JawScatter {
    pub marker: String,
    /// Positions (x, y, z) in mm, a subsample of the used frames.
    pub points: Vec<[f64; 3]>,
    pub sigma: [Option<f64>; 3],
    /// Mean and unit direction of the first principal axis in the y–z plane, and its σ.
    pub axis_yz: ([f64; 2], [f64; 2], f64),
}

/// The figure for the model's jaw marker, if it has one with all three axes.
pub fn jaw_scatter(model: &FactorModel, prepared: &Prepared, frames: &[usize]) -> Option<JawScatter> {
    let marker = model.report.jaw_marker.clone()?;
    let set = &prepared.markers;
    if set.dims() < 3 {
        return None;
    }
    let m = set.marker_index(&marker)?;
    let step = frames.len().div_ceil(1500).max(1);
    let points: Vec<[f64; 3]> = frames.iter().step_by(step).map(|&f| set.point(f, m)).collect();
    let n = points.len() as f64;
    let mean = [0, 1, 2].map(|a| points.iter().map(|p| p[a]).sum::<f64>() / n);
    let cov = |a: usize, b: usize| points.iter().map(|p| (p[a] - mean[a]) * (p[b] - mean[b])).sum::<f64>() / (n - 1.0);
    // Leading eigenvector of the 2 × 2 covariance of (y, z), in closed form.
    let (syy, szz, syz) = (cov(1, 1), cov(2, 2), cov(1, 2));
    let half_trace = 0.5 * (syy + szz);
    let lambda = half_trace + (0.25 * (syy - szz).powi(2) + syz * syz).sqrt();
    let (dy, dz) = if syz.abs() > 1e-15 {
        (lambda - szz, syz)
    } else if syy >= szz {
        (1.0, 0.0)
    } else {
        (0.0, 1.0)
    };
    let norm = (dy * dy + dz * dz).sqrt();
    let s = &model.report.jaw_sigma_mm;
    Some(JawScatter {
        marker,
        points,
        sigma: [s.x, s.y, s.z],
        axis_yz: ([mean[1], mean[2]], [dy / norm, dz / norm], lambda.sqrt()),
    })
}

fn range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let pad = 0.08 * (hi - lo).max(1.0);
    (lo - pad)..(hi + pad)
}

impl Figure for JawScatter {
    fn name(&self) -> String {
        "jaw_scatter".into()
    }

    fn size(&self) -> (u32, u32) {
        (900, 800)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        root.fill(&WHITE)?;
        let show = |v: Option<f64>| v.map_or("absent".to_string(), |v| format!("{v:.2} mm"));
        let caption = format!(
            "Jaw marker {}: σx = {}, σy = {}, σz = {}",
            self.marker,
            show(self.sigma[0]),
            show(self.sigma[1]),
            show(self.sigma[2])
        );
        let (body, footer) = root.split_vertically(740);
        // plotters' 3D axes are (X, Y up, Z depth): model x → X, model z → Y, model y → Z.
        let ([my, mz], [dy, dz], sd) = self.axis_yz;
        let ends = [-2.0, 2.0].map(|k| (my + k * sd * dy, mz + k * sd * dz));
        let xr = range(self.points.iter().map(|p| p[0]));
        let yr = range(self.points.iter().map(|p| p[2]).chain(ends.iter().map(|e| e.1)));
        let zr = range(self.points.iter().map(|p| p[1]).chain(ends.iter().map(|e| e.0)));
        let mut chart = ChartBuilder::on(&body).caption(&caption, (FONT, 22)).margin(20).build_cartesian_3d(
            xr.clone(),
            yr.clone(),
            zr.clone(),
        )?;
        chart.with_projection(|mut pb| {
            pb.yaw = 0.7;
            pb.pitch = 0.3;
            pb.scale = 0.8;
            pb.into_matrix()
        });
        chart.configure_axes().label_style((FONT, 14)).max_light_lines(3).draw()?;
        let to3 = |p: &[f64; 3]| (p[0], p[2], p[1]);
        let shadow = RGBColor(150, 150, 150).mix(0.5);
        // Projections on the floor (x–y), the back wall (x–z) and the side wall (y–z).
        chart
            .draw_series(self.points.iter().map(|p| Circle::new((p[0], yr.start, p[1]), 1, shadow.filled())))?
            .label("projection on the x–y plane")
            .legend(move |(x, y)| Circle::new((x + 10, y), 3, shadow.filled()));
        chart.draw_series(self.points.iter().map(|p| Circle::new((p[0], p[2], zr.start), 1, shadow.filled())))?;
        let side = RGBColor(60, 150, 60).mix(0.6);
        chart
            .draw_series(self.points.iter().map(|p| Circle::new((xr.start, p[2], p[1]), 1, side.filled())))?
            .label("projection on the y–z (midsagittal) plane")
            .legend(move |(x, y)| Circle::new((x + 10, y), 3, side.filled()));
        chart
            .draw_series(self.points.iter().map(|p| Circle::new(to3(p), 2, BLACK.filled())))?
            .label(format!("{} positions", self.marker))
            .legend(|(x, y)| Circle::new((x + 10, y), 3, BLACK.filled()));
        chart
            .draw_series(LineSeries::new(ends.map(|(y, z)| (xr.start, z, y)), POSITIVE_AXIS.stroke_width(3)))?
            .label("principal axis of the y–z projection (±2σ)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], POSITIVE_AXIS.stroke_width(3)));
        super::legend(&mut chart)?;
        // Axis titles with units beside the edges that carry each axis's tick labels (with this
        // projection: x along the front left, y along the front right, z up the left).
        let title = (FONT, 16).into_font().color(&BLACK);
        let below = yr.start - 0.22 * (yr.end - yr.start);
        chart.draw_series([
            Text::new(
                "x lateral (mm)",
                (0.5 * (xr.start + xr.end), below, zr.end + 0.25 * (zr.end - zr.start)),
                title.clone(),
            ),
            Text::new(
                "y frontal (mm)",
                (xr.end + 0.12 * (xr.end - xr.start), below, 0.5 * (zr.start + zr.end)),
                title.clone(),
            ),
            Text::new("z vertical (mm)", (xr.start, yr.end + 0.06 * (yr.end - yr.start), zr.end), title.clone()),
        ])?;
        footer.draw(&Text::new(
            "Each dot is one frame (a subsample of the frames used in the fit); grey and green dots are the projections.",
            (20, 20),
            (FONT, 14),
        ))?;
        Ok(())
    }
}

const POSITIVE_AXIS: RGBColor = RGBColor(200, 30, 30);
