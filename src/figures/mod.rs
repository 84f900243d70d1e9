//! Figures of the method, as a speech scientist would put them in a paper, each written as SVG
//! and PNG: the jaw marker's 3D scatter (the method's figure 2), each factor's ±kσ displacement
//! vectors on the marker wireframe (figures 3 and 4), the variance table and its bar chart beside
//! plain PCA's, and the reconstruction error per marker. Knows the model, not meshes or GPUs.

mod charts;
mod jaw;
mod vectors;

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::fsutil::write_atomically;
use crate::model::FactorModel;
use crate::prep::{FrameStatus, Prepared};

pub use charts::{PhonePoint, phone_plane, reconstruction_chart, variance_chart};
pub use jaw::jaw_scatter;
pub use vectors::{factor_vectors, wireframe_edges};

/// The font every figure uses; registered once from the system's DejaVu Sans.
pub const FONT: &str = "sans-serif";
const FONT_FILES: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
];

#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    #[error("no font for the PNG figures: install fonts-dejavu-core (looked for {})", FONT_FILES.join(", "))]
    NoFont,
    #[error("drawing {figure}: {message}")]
    Draw { figure: String, message: String },
    #[error("{}: {error}", path.display())]
    /// The error is shown in the message, not chained, so that it is printed once.
    Io { path: PathBuf, error: std::io::Error },
    #[error("the recording has no frame the model can use")]
    NoFrames,
}

/// Loads the font for text in PNG figures (SVG text needs none).
fn ensure_font() -> Result<(), FigureError> {
    static FONT_LOADED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *FONT_LOADED.get_or_init(|| {
        FONT_FILES.iter().find_map(|p| std::fs::read(p).ok()).is_some_and(|bytes| {
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            plotters::style::register_font(FONT, FontStyle::Normal, bytes).is_ok()
        })
    });
    if ok { Ok(()) } else { Err(FigureError::NoFont) }
}

/// A figure drawn the same way on any plotters backend.
pub trait Figure {
    /// File stem, e.g. `jaw_scatter`.
    fn name(&self) -> String;
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>;
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> FigureError {
    let path = path.to_path_buf();
    move |error| FigureError::Io { path, error }
}

/// Writes `DIR/NAME.svg` and `DIR/NAME.png`; returns both paths.
pub fn write_figure(figure: &impl Figure, dir: &Path) -> Result<[PathBuf; 2], FigureError> {
    ensure_font()?;
    let name = figure.name();
    let (w, h) = figure.size();
    let fail = |e: String| FigureError::Draw { figure: name.clone(), message: e };

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        figure.draw(&root).map_err(|e| fail(e.to_string()))?;
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        figure.draw(&root).map_err(|e| fail(e.to_string()))?;
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    let svg_path = dir.join(format!("{name}.svg"));
    let png_path = dir.join(format!("{name}.png"));
    let io = io_error;
    write_atomically(&svg_path, |out| out.write_all(svg.as_bytes())).map_err(io(&svg_path))?;
    write_atomically(&png_path, |out| {
        let image = image::RgbImage::from_raw(w, h, rgb).expect("the buffer is w × h × 3");
        let mut bytes = std::io::Cursor::new(Vec::new());
        image.write_to(&mut bytes, image::ImageFormat::Png).map_err(std::io::Error::other)?;
        out.write_all(bytes.get_ref())
    })
    .map_err(io(&png_path))?;
    Ok([svg_path, png_path])
}

/// The variance table (explained and cumulative % per factor) as Markdown and as CSV.
pub fn variance_table(model: &FactorModel) -> (String, String) {
    let mut md = String::from("| factor | kind | guide | explained % | cumulative % |\n|---|---|---|---:|---:|\n");
    let mut csv = String::from("factor,kind,guide,explained_pct,cumulative_pct\n");
    for f in &model.report.factors {
        let kind = match f.kind {
            crate::model::FactorKind::Jaw => "jaw",
            crate::model::FactorKind::Principal => "principal",
        };
        let guide = f.guide.as_deref().unwrap_or("");
        md.push_str(&format!(
            "| {} | {kind} | {} | {:.1} | {:.1} |\n",
            f.name,
            if guide.is_empty() { "–" } else { guide },
            f.explained_pct,
            f.cumulative_pct
        ));
        csv.push_str(&format!("{},{kind},{guide},{:.4},{:.4}\n", f.name, f.explained_pct, f.cumulative_pct));
    }
    (md, csv)
}

/// All figures of a model and a prepared recording, into `dir`; returns the files written.
pub fn write_all(model: &FactorModel, prepared: &Prepared, dir: &Path) -> Result<Vec<PathBuf>, FigureError> {
    let io = io_error;
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let mut written = Vec::new();
    let complete: Vec<usize> =
        (0..prepared.markers.frames()).filter(|&f| prepared.status[f] == FrameStatus::Complete).collect();
    if complete.is_empty() {
        return Err(FigureError::NoFrames);
    }
    if let Some(jaw) = jaw_scatter(model, prepared, &complete) {
        written.extend(write_figure(&jaw, dir)?);
    }
    for k in 0..model.factors.len() {
        written.extend(write_figure(&factor_vectors(model, k), dir)?);
    }
    written.extend(write_figure(&variance_chart(model), dir)?);
    written.extend(write_figure(&reconstruction_chart(model), dir)?);
    let (md, csv) = variance_table(model);
    for (name, text) in [("variance.md", md), ("variance.csv", csv)] {
        let path = dir.join(name);
        write_atomically(&path, |w| w.write_all(text.as_bytes())).map_err(io(&path))?;
        written.push(path);
    }
    Ok(written)
}

/// The legend every figure uses: upper right, on a translucent white box.
fn legend<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font((FONT, 15))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
}

/// Axis words of the model's convention, with units.
pub(crate) fn axis_title(axis: usize) -> &'static str {
    ["x lateral (mm)", "y frontal (mm)", "z vertical (mm)"][axis]
}

/// The colour and style of a factor's positive and negative displacement: two distinct styles.
pub const POSITIVE: RGBColor = RGBColor(200, 30, 30);
pub const NEGATIVE: RGBColor = RGBColor(30, 70, 200);
