//! Figures: their content, not only that files exist — the number of vectors and labels in the
//! SVG, a PNG that is not blank, the variance table against the report.

use facefactor::figures;
use facefactor::{model, prep};

use crate::util::tempdir;

fn speaker() -> (model::FactorModel, prep::Prepared) {
    crate::util::speaker_model(2400, 9)
}

fn count(haystack: &str, needle: &str) -> usize {
    haystack.matches(needle).count()
}

/// The share of pixels that are not white.
fn inked(png: &std::path::Path) -> f64 {
    let image = image::open(png).expect("a PNG").to_rgb8();
    let ink = image.pixels().filter(|p| p.0 != [255, 255, 255]).count();
    ink as f64 / (image.width() * image.height()) as f64
}

#[test]
fn factor_vectors_draw_one_vector_per_marker_and_view_in_two_styles() {
    let (model, prepared) = speaker();
    let dir = tempdir();
    let written = figures::write_all(&model, &prepared, dir.path()).unwrap();
    assert_eq!(written.len(), 2 * (1 + 5 + 2) + 2, "{written:?}");
    let svg = std::fs::read_to_string(dir.path().join("f4_vectors.svg")).unwrap();
    let markers = model.markers.len();
    // +kσ: one solid polyline per marker and view, plus one legend sample per view.
    let positive =
        format!("stroke=\"#{:02X}{:02X}{:02X}\"", figures::POSITIVE.0, figures::POSITIVE.1, figures::POSITIVE.2);
    let solid = svg.lines().filter(|l| l.contains("<polyline") && l.contains(&positive)).count();
    assert_eq!(solid, 2 * markers + 2);
    // −kσ: dashed, so at least one segment per marker and view, in the other colour.
    let negative =
        format!("stroke=\"#{:02X}{:02X}{:02X}\"", figures::NEGATIVE.0, figures::NEGATIVE.1, figures::NEGATIVE.2);
    assert!(count(&svg, &negative) >= 2 * markers);
    for label in ["frontal view", "profile view", "x lateral (mm)", "y frontal (mm)", "z vertical (mm)", "lips PC 1"] {
        assert!(svg.contains(label), "f4_vectors.svg lacks '{label}'");
    }
    let k = figures::factor_vectors(&model, 3).k;
    assert!(svg.contains(&format!("+{k}σ")) && svg.contains(&format!("−{k}σ")), "legend of ±{k}σ");
    for name in ["f1_vectors", "jaw_scatter", "variance", "reconstruction"] {
        let share = inked(&dir.path().join(format!("{name}.png")));
        assert!(share > 0.02 && share < 0.9, "{name}.png inked {share}");
    }
}

#[test]
fn the_jaw_scatter_shows_every_sampled_frame_three_times_and_the_sigmas() {
    let (model, prepared) = speaker();
    let used: Vec<usize> =
        (0..prepared.markers.frames()).filter(|&f| prepared.status[f] == prep::FrameStatus::Complete).collect();
    let jaw = figures::jaw_scatter(&model, &prepared, &used).unwrap();
    let dir = tempdir();
    figures::write_figure(&jaw, dir.path()).unwrap();
    let svg = std::fs::read_to_string(dir.path().join("jaw_scatter.svg")).unwrap();
    // One circle per point, plus two projections of it, plus the legend's four samples.
    assert_eq!(count(&svg, "<circle"), 4 * jaw.points.len() + 3);
    let s = &model.report.jaw_sigma_mm;
    let caption = format!("σx = {:.2} mm, σy = {:.2} mm, σz = {:.2} mm", s.x.unwrap(), s.y.unwrap(), s.z.unwrap());
    assert!(svg.contains(&caption), "caption {caption}");
}

#[test]
fn the_variance_table_repeats_the_report() {
    let (model, _) = speaker();
    let (md, csv) = figures::variance_table(&model);
    assert_eq!(md.lines().count(), 2 + model.factors.len());
    for (line, f) in csv.lines().skip(1).zip(&model.report.factors) {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(cells[0], f.name);
        assert!((cells[3].parse::<f64>().unwrap() - f.explained_pct).abs() < 1e-4);
        assert!((cells[4].parse::<f64>().unwrap() - f.cumulative_pct).abs() < 1e-4);
    }
}
