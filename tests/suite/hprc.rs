//! The real HPRC articulography: fits with JAW as the jaw marker (axes mapped, no alignment: the
//! data are head-corrected), checked against invariants and a direct computation from the file.

use facefactor::mocap::{self, AxisMap, ReadOptions};
use facefactor::model::{self, EigenMethod, FitConfig, Metric, Variable};
use facefactor::prep::{self, PrepConfig, Selection};

use crate::util::hprc_dir;

fn fit(file: &str, markers: &[&str], filter: bool) -> Option<(mocap::MarkerSet, model::FactorModel)> {
    let dir = hprc_dir()?;
    let raw = mocap::read(&dir.join(file), &ReadOptions::default()).unwrap().markers;
    let map = AxisMap::parse("x=y,y=x,z=z").unwrap();
    let set = map.apply(&raw).unwrap();
    let config = PrepConfig {
        lowpass_hz: filter.then_some(10.0),
        selection: Selection::Only(markers.iter().map(|s| s.to_string()).collect()),
        ..Default::default()
    };
    let resolved = config.resolve(&set).unwrap();
    let prepared = prep::prepare(set.clone(), &resolved).unwrap();
    let guides = ["JAW.z", "JAW.y", "JAW.x"].iter().map(|g| Variable::parse(g).unwrap()).collect();
    let fit = FitConfig {
        metric: Metric::Correlation,
        guides,
        principal: 2,
        ica: 4,
        proxy_test: markers.iter().filter(|m| **m == "JAWL").map(|m| m.to_string()).collect(),
        eigen: EigenMethod::Auto,
    };
    Some((set, model::fit(&prepared, &resolved, Some(map), &fit).unwrap()))
}

fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut ab, mut aa, mut bb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        ab += (x - ma) * (y - mb);
        aa += (x - ma).powi(2);
        bb += (y - mb).powi(2);
    }
    ab / (aa * bb).sqrt()
}

#[test]
fn hprc_tables_satisfy_the_methods_invariants() {
    for (file, markers) in [
        ("F01_B01_S01_R01_N.ema.csv", &["UL", "LL", "ML", "JAW", "JAWL"][..]),
        ("M01_B01_S01_R01_N.ema.csv", &["UL", "LL", "ML", "JAW", "JAWL"][..]),
        ("M04_B02_S44_R01_N.ema.csv", &["UL", "LL", "JAW"][..]),
    ] {
        let Some((_, model)) = fit(file, markers, true) else { return };
        let r = &model.report;
        assert_eq!(r.frames_used, r.frames_total, "{file}: no frame is dropped in clean EMA");
        assert_eq!(r.variables, 3 * markers.len());
        let mut cumulative = 0.0;
        for f in &r.factors {
            assert!(f.explained_pct > 0.0);
            cumulative += f.explained_pct;
            assert!((f.cumulative_pct - cumulative).abs() < 1e-9);
        }
        assert!(cumulative < 100.0 + 1e-9);
        // PCA maximises the variance of k components: no other k factors explain more.
        for (k, f) in r.factors.iter().enumerate() {
            assert!(r.pca_cumulative_pct[k] >= f.cumulative_pct - 1e-9, "{file}: k = {}", k + 1);
        }
        assert!(r.pca_explained_pct.len() >= 6);
        let s = &r.jaw_sigma_mm;
        assert!(s.x.unwrap() > 0.0 && s.y.unwrap() > 0.0 && s.z.unwrap() > 0.0);
        // The reconstruction error never grows as factors are added.
        for m in 0..r.reconstruction.markers.len() {
            for k in 1..r.reconstruction.rms_mm.len() {
                assert!(r.reconstruction.rms_mm[k][m] <= r.reconstruction.rms_mm[k - 1][m] + 1e-9);
            }
        }
    }
}

#[test]
fn hprc_first_jaw_factor_equals_the_mean_squared_correlation_with_jaw_height() {
    // Unfiltered, every frame used: f1 explains Σ_j r(JAW.z, x_j)² / P, computed here from the data.
    let Some((set, model)) = fit("F01_B01_S01_R01_N.ema.csv", &["UL", "LL", "ML", "JAW", "JAWL"], false) else {
        return;
    };
    let series = |marker: &str, axis: usize| -> Vec<f64> {
        let m = set.marker_index(marker).unwrap();
        (0..set.frames()).map(|f| set.point(f, m)[axis]).collect()
    };
    let jaw_z = series("JAW", 2);
    let mut sum = 0.0;
    for v in &model.variables {
        sum += pearson(&jaw_z, &series(&v.marker, v.axis)).powi(2);
    }
    let expected = 100.0 * sum / model.variables.len() as f64;
    let got = model.report.factors[0].explained_pct;
    assert!((got - expected).abs() < 1e-9, "f1 explains {got} %, direct computation {expected} %");
    // σ of JAW.z, directly.
    let sd = {
        let n = jaw_z.len() as f64;
        let m = jaw_z.iter().sum::<f64>() / n;
        (jaw_z.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    };
    assert!((model.report.jaw_sigma_mm.z.unwrap() - sd).abs() < 1e-9);
}

#[test]
fn hprc_lip_closure_is_where_the_lips_meet_reached_along_their_own_direction() {
    // Unfiltered, every frame used, so the file's own UL–LL distances are the fitted ones.
    let Some((set, mut model)) = fit("F01_B01_S01_R01_N.ema.csv", &["UL", "LL", "ML", "JAW", "JAWL"], false) else {
        return;
    };
    let prepared = prep::prepare(set.clone(), &model.prep).unwrap();
    let closure = model::lips::closure(&model, &prepared, "UL", "LL").unwrap();
    let (ul, ll) = (set.marker_index("UL").unwrap(), set.marker_index("LL").unwrap());
    let distance = |a: [f64; 3], b: [f64; 3]| (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt();
    let distances: Vec<f64> = (0..set.frames()).map(|f| distance(set.point(f, ul), set.point(f, ll))).collect();
    // The contact distance is the 5th percentile: 5 % of the frames lie at or below it.
    let below = distances.iter().filter(|&&d| d <= closure.contact_mm + 1e-9).count() as f64;
    let n = distances.len() as f64;
    assert!((below / n - 0.05).abs() <= 1.0 / n, "{below} of {n} frames at or below {}", closure.contact_mm);
    // The mean posture's distance, from the file's means.
    let mean = |m: usize| -> [f64; 3] {
        std::array::from_fn(|a| (0..set.frames()).map(|f| set.point(f, m)[a]).sum::<f64>() / n)
    };
    assert!((closure.mean_mm - distance(mean(ul), mean(ll))).abs() < 1e-9);
    assert!(closure.mean_mm - closure.contact_mm > 5.0, "F01's lips meet well below their mean distance");
    // In the posture of those scores the model's lips are the contact distance apart (to first order).
    let at = |marker: &str| -> [f64; 3] {
        std::array::from_fn(|axis| {
            let i = model.variables.iter().position(|v| v.marker == marker && v.axis == axis).unwrap();
            model.mean[i] + (0..model.factors.len()).map(|k| closure.scores[k] * model.loading_mm(k)[i]).sum::<f64>()
        })
    };
    let reached = distance(at("UL"), at("LL"));
    assert!((reached - closure.contact_mm).abs() < 0.3, "{reached} mm, contact {} mm", closure.contact_mm);
    // A marker that is not analysed in 3D has no closure.
    assert!(model::lips::closure(&model, &prepared, "UL", "TT").is_none());
    // Stored, the model is still valid; a closure of the wrong length is refused.
    model.lip_closure = Some(closure);
    assert!(model.check().is_ok());
    model.lip_closure.as_mut().unwrap().scores.pop();
    assert_eq!(model.check().unwrap_err().0, "lip_closure.scores");
}
