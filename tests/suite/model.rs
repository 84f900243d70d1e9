//! The factor model: the arbitrary-factor step against a case worked by hand, the identities of a
//! complete model, Krylov against dense eigenpairs, JADE on a known mixture, recovery of the
//! synthetic speaker's jaw and lip fields, scores with missing markers, and the model file.

use facefactor::model::{
    self, EigenMethod, FactorKind, FactorModel, FitConfig, Metric, Variable, arbitrary_factors, jade_rotation,
    top_eigen,
};
use facefactor::prep::{self, PrepConfig, Selection};
use facefactor::synth::{self, SpeakerConfig};
use faer::Mat;

use crate::util::{Lcg, random_recording};

#[test]
fn arbitrary_factors_match_a_case_worked_by_hand() {
    // R = [[1, .5, .3], [.5, 1, .2], [.3, .2, 1]], guides 0 then 1.
    // Factor 1: a1 = R[:,0] / √1 = (1, .5, .3); explained (1 + .25 + .09) / 3 = 44.67 %.
    // Deflated: R − a1 a1ᵀ = [[0, 0, 0], [0, .75, .05], [0, .05, .91]].
    // Factor 2: a2 = (0, .75, .05) / √.75 = (0, .866025, .057735); explained (.5625 + .0025) / .75 / 3.
    let r = Mat::from_fn(3, 3, |i, j| [[1.0, 0.5, 0.3], [0.5, 1.0, 0.2], [0.3, 0.2, 1.0]][i][j]);
    let f = arbitrary_factors(&r, &[0, 1]).unwrap();
    let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
    assert!(close(&f[0].loading, &[1.0, 0.5, 0.3]));
    assert!((f[1].guide_variance - 0.75).abs() < 1e-12);
    assert!(close(&f[1].loading, &[0.0, 0.75 / 0.75f64.sqrt(), 0.05 / 0.75f64.sqrt()]));
    let explained = |a: &[f64]| a.iter().map(|v| v * v).sum::<f64>() / 3.0;
    assert!((explained(&f[0].loading) - 1.34 / 3.0).abs() < 1e-12);
    assert!((explained(&f[1].loading) - 0.565 / 0.75 / 3.0).abs() < 1e-12);
    // A guide that earlier guides explain entirely is an error, not a division by zero.
    let singular = Mat::from_fn(2, 2, |_, _| 1.0);
    assert!(arbitrary_factors(&singular, &[0, 1]).is_err());
}

fn prepared_random(frames: usize, markers: usize, seed: u64) -> (prep::Prepared, prep::ResolvedPrep) {
    let set = random_recording(frames, markers, seed);
    let config = PrepConfig { lowpass_hz: None, selection: Selection::Exclude(vec![]), ..Default::default() };
    let resolved = config.resolve(&set).unwrap();
    (prep::prepare(set, &resolved).unwrap(), resolved)
}

fn fit_config(guides: &[&str], principal: usize, metric: Metric) -> FitConfig {
    FitConfig {
        metric,
        guides: guides.iter().map(|g| Variable::parse(g).unwrap()).collect(),
        principal,
        ica: 4,
        proxy_test: vec![],
        eigen: EigenMethod::Auto,
    }
}

fn covariance(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum::<f64>() / (n - 1.0)
}

#[test]
fn a_complete_model_explains_everything_with_white_scores_and_exact_synthesis() {
    for metric in [Metric::Correlation, Metric::Covariance] {
        let (prepared, resolved) = prepared_random(300, 5, 21);
        // 15 variables: 3 guided factors and all 12 principal ones.
        let model = model::fit(&prepared, &resolved, None, &fit_config(&["M2.z", "M2.y", "M2.x"], 12, metric)).unwrap();
        let total: f64 = model.factors.iter().map(|f| f.explained_pct).sum();
        assert!((total - 100.0).abs() < 1e-9, "{metric:?}: explained sums to {total}");
        assert!((model.factors.last().unwrap().cumulative_pct - 100.0).abs() < 1e-9);

        let (frames, scores) = model::score_prepared(&model, &prepared).unwrap();
        assert_eq!(frames.len(), 300);
        let k = scores.ncols();
        for i in 0..k {
            for j in 0..=i {
                let c = covariance(scores.col_as_slice(i), scores.col_as_slice(j));
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((c - want).abs() < 1e-9, "{metric:?}: cov(f{}, f{}) = {c}", i + 1, j + 1);
            }
        }
        // Synthesis from a frame's full scores gives the frame back.
        let set = &prepared.markers;
        for t in [0, 137, 299] {
            let values: Vec<f64> = (0..k).map(|c| scores[(t, c)]).collect();
            let x = model.synthesize(&values);
            for (j, v) in model.variables.iter().enumerate() {
                let m = set.marker_index(&v.marker).unwrap();
                let want = set.point(t, m)[v.axis];
                assert!((x[j] - want).abs() < 1e-8, "{metric:?}: frame {t} {} = {} vs {want}", v.label(), x[j]);
            }
        }
    }
}

#[test]
fn scores_of_frames_with_missing_markers_are_least_squares_on_the_rest() {
    // Noiseless data of rank 4 and a 4-factor model that explains all of it: least squares on the
    // observed coordinates must recover exactly the sequential scores of the complete frame.
    let set = crate::util::mixed_recording(200, 5, 8, 0.0);
    let config = PrepConfig { lowpass_hz: None, selection: Selection::Exclude(vec![]), ..Default::default() };
    let resolved = config.resolve(&set).unwrap();
    let prepared = prep::prepare(set, &resolved).unwrap();
    let model = model::fit(&prepared, &resolved, None, &fit_config(&["M1.z"], 3, Metric::Correlation)).unwrap();
    assert!((model.factors[3].cumulative_pct - 100.0).abs() < 1e-6);
    let (_, full) = model::score_prepared(&model, &prepared).unwrap();
    let mut holey = prepared.clone();
    holey.markers.set_point(50, 2, [f64::NAN; 3]);
    holey.markers.set_point(50, 4, [f64::NAN; 3]);
    holey.status[50] = prep::FrameStatus::Incomplete;
    let (frames, partial) = model::score_prepared(&model, &holey).unwrap();
    let row = frames.iter().position(|&f| f == 50).expect("frame 50 is scored");
    for c in 0..full.ncols() {
        assert!(
            (partial[(row, c)] - full[(50, c)]).abs() < 1e-6,
            "f{}: {} vs {}",
            c + 1,
            partial[(row, c)],
            full[(50, c)]
        );
    }
}

/// Parallel sums are combined in a fixed order, so the same recording fits to the same bits
/// (a sequence's manifest identifies its model by hash).
#[test]
fn a_fit_is_reproducible_to_the_bit() {
    let (a, _) = crate::util::speaker_model(3000, 8);
    let (b, _) = crate::util::speaker_model(3000, 8);
    assert_eq!(serde_json::to_string(&a).unwrap(), serde_json::to_string(&b).unwrap());
}

#[test]
fn krylov_eigenpairs_agree_with_the_dense_decomposition() {
    // A 400-variable Gram matrix of low rank plus noise, as a dense face capture gives.
    let mut rng = Lcg(99);
    let (n, p, rank) = (600, 400, 12);
    let basis: Vec<f64> = (0..rank * p).map(|_| rng.normal()).collect();
    let z = Mat::from_fn(n, p, |_, _| 0.0);
    let mut z = z;
    for t in 0..n {
        let s: Vec<f64> = (0..rank).map(|k| rng.normal() * (rank - k) as f64).collect();
        for j in 0..p {
            z[(t, j)] = (0..rank).map(|k| s[k] * basis[k * p + j]).sum::<f64>() + 0.3 * rng.normal();
        }
    }
    let op = model::Gram::new(z.as_ref());
    let dense = top_eigen(&op, 6, EigenMethod::Dense).unwrap();
    let krylov = top_eigen(&op, 6, EigenMethod::Krylov).unwrap();
    for i in 0..6 {
        let (a, b) = (dense.values[i], krylov.values[i]);
        assert!((a - b).abs() < 1e-8 * a, "eigenvalue {i}: {a} vs {b}");
        let dot: f64 = (0..p).map(|r| dense.vectors[(r, i)] * krylov.vectors[(r, i)]).sum();
        assert!((dot.abs() - 1.0).abs() < 1e-8, "eigenvector {i}: |cos| = {}", dot.abs());
    }
}

#[test]
fn jade_separates_a_known_mixture_of_independent_sources() {
    let mut rng = Lcg(5);
    let n = 4000;
    // Uniform, Laplace and a sine-like bimodal source, mixed by a fixed matrix.
    let sources: Vec<[f64; 3]> = (0..n)
        .map(|t| {
            let u = rng.uniform() * 2.0 - 1.0;
            let l = -(rng.uniform().max(1e-12)).ln() * if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
            let b = (t as f64 * 0.37).sin().signum() + 0.1 * rng.normal();
            [u, l, b]
        })
        .collect();
    let mix = [[1.0, 0.6, 0.2], [0.4, 1.0, 0.5], [0.3, 0.2, 1.0]];
    let x = Mat::from_fn(n, 3, |t, i| (0..3).map(|k| mix[i][k] * sources[t][k]).sum::<f64>());
    // Whiten by PCA (an independent route: dense eigen of the covariance).
    let mut centred = x.clone();
    for j in 0..3 {
        let m = centred.col_as_slice(j).iter().sum::<f64>() / n as f64;
        centred.col_as_slice_mut(j).iter_mut().for_each(|v| *v -= m);
    }
    let op = model::Gram::new(centred.as_ref());
    let eig = top_eigen(&op, 3, EigenMethod::Dense).unwrap();
    let mut white = &centred * &eig.vectors;
    for j in 0..3 {
        let s = 1.0 / eig.values[j].sqrt();
        white.col_as_slice_mut(j).iter_mut().for_each(|v| *v *= s);
    }
    let w = jade_rotation(&white);
    let recovered = &white * &w;
    for k in 0..3 {
        let truth: Vec<f64> = sources.iter().map(|s| s[k]).collect();
        let best = (0..3)
            .map(|c| {
                let r = recovered.col_as_slice(c);
                covariance(r, &truth).abs() / (covariance(r, r) * covariance(&truth, &truth)).sqrt()
            })
            .fold(0.0, f64::max);
        assert!(best > 0.98, "source {k} recovered with |r| = {best}");
    }
}

/// Cosines of the principal angles between the column spans of `a` and `b` (both P × k).
fn principal_cosines(a: &Mat<f64>, b: &Mat<f64>) -> Vec<f64> {
    let qa = a.qr().compute_thin_Q();
    let qb = b.qr().compute_thin_Q();
    let m = qa.transpose() * &qb;
    let svd = m.svd().unwrap();
    let s = svd.S().column_vector();
    (0..s.nrows()).map(|i| s[i]).collect()
}

fn speaker_model(frames: usize) -> (synth::Recording, prep::Prepared, FactorModel) {
    let rec = synth::generate(&SpeakerConfig { frames, seed: 3, ..Default::default() });
    let config = PrepConfig {
        reference: synth::REFERENCE.iter().map(|s| s.to_string()).collect(),
        selection: Selection::Exclude(synth::NECK.iter().map(|s| s.to_string()).collect()),
        ..Default::default()
    };
    let resolved = config.resolve(&rec.observed).unwrap();
    let prepared = prep::prepare(rec.observed.clone(), &resolved).unwrap();
    let mut fit = fit_config(&["E7.z", "E7.y", "E7.x"], 2, Metric::Correlation);
    fit.proxy_test = synth::CHIN.iter().map(|s| s.to_string()).collect();
    let model = model::fit(&prepared, &resolved, None, &fit).unwrap();
    (rec, prepared, model)
}

#[test]
fn the_synthetic_speakers_jaw_and_lip_fields_are_recovered() {
    let (rec, _, model) = speaker_model(6000);
    // The generator's fields on the model's variables, in mm, rotated by frame 0's head pose
    // (alignment puts the data in that frame).
    let rot = rec.truth.head[0].rotation;
    let field_on_vars = |field: &Vec<[f64; 3]>| -> Vec<f64> {
        model
            .variables
            .iter()
            .map(|v| {
                let m = rec.truth.names.iter().position(|n| *n == v.marker).unwrap();
                let d = field[m];
                (0..3).map(|k| rot[v.axis][k] * d[k]).sum::<f64>()
            })
            .collect()
    };
    let p = model.variables.len();
    let cols = |fields: Vec<Vec<f64>>| Mat::from_fn(p, fields.len(), |r, c| fields[c][r]);
    let jaw_truth = cols(rec.truth.jaw_fields.iter().map(field_on_vars).collect());
    let jaw_model = cols((0..3).map(|k| model.loading_mm(k)).collect());
    let cos = principal_cosines(&jaw_model, &jaw_truth);
    let angles: Vec<f64> = cos.iter().map(|c| c.clamp(-1.0, 1.0).acos().to_degrees()).collect();
    eprintln!("principal angles, jaw factors vs generator's jaw fields: {angles:.2?} degrees");
    assert!(angles.iter().all(|&a| a < 5.0), "jaw angles {angles:?}");

    let all_truth = cols(rec.truth.jaw_fields.iter().chain(&rec.truth.lip_fields).map(field_on_vars).collect());
    let all_model = cols((0..5).map(|k| model.loading_mm(k)).collect());
    let angles: Vec<f64> =
        principal_cosines(&all_model, &all_truth).iter().map(|c| c.clamp(-1.0, 1.0).acos().to_degrees()).collect();
    eprintln!("principal angles, f1–f5 vs all five generator fields: {angles:.2?} degrees");
    assert!(angles.iter().all(|&a| a < 6.0), "all angles {angles:?}");

    assert_eq!(model.factors.iter().filter(|f| f.kind == FactorKind::Jaw).count(), 3);
    let proxy = model.report.proxy_test.as_ref().unwrap();
    assert!(proxy.unexplained_pct < 3.0, "the chin markers follow the jaw: {} % left", proxy.unexplained_pct);
}

#[test]
fn the_model_file_round_trips_and_rejects_newer_or_malformed_files() {
    let (_, _, model) = speaker_model(1500);
    let dir = crate::util::tempdir();
    let path = dir.path().join("m.json");
    model.save(&path).unwrap();
    let back = FactorModel::load(&path).unwrap();
    assert_eq!(back, model);

    let text = std::fs::read_to_string(&path).unwrap().replacen("\"format_version\": 1", "\"format_version\": 7", 1);
    let e = FactorModel::from_json(&path, &text).unwrap_err().to_string();
    assert!(e.contains("version 7") && e.contains("newer"), "{e}");
    let e = FactorModel::from_json(&path, "{\"format_version\": 1, \"metric\": 3}").unwrap_err().to_string();
    assert!(e.contains("not a facefactor model") && e.contains("line 1"), "{e}");
    let e = FactorModel::from_json(&path, "[1, 2").unwrap_err().to_string();
    assert!(e.contains("m.json"), "{e}");
}

fn pearson(a: &[f64], b: &[f64]) -> f64 {
    covariance(a, b) / (covariance(a, a) * covariance(b, b)).sqrt()
}

#[test]
fn the_factor_scores_follow_the_generators_gestures() {
    // f1 tracks jaw opening, f4 lip rounding, f5 lip opening (signs are the method's to choose).
    let (rec, prepared, model) = speaker_model(6000);
    let (frames, scores) = model::score_prepared(&model, &prepared).unwrap();
    let truth = |pick: fn(&synth::Gestures) -> f64| -> Vec<f64> {
        frames.iter().map(|&f| pick(&rec.truth.gestures[f])).collect()
    };
    let r = |k: usize, t: &[f64]| pearson(scores.col_as_slice(k), t).abs();
    let (open, round, lips) = (truth(|g| g.jaw_open_deg), truth(|g| g.lip_round), truth(|g| g.lip_open));
    eprintln!(
        "|r|: f1–jaw opening {:.3}, f4–rounding {:.3}, f5–lip opening {:.3}",
        r(0, &open),
        r(3, &round),
        r(4, &lips)
    );
    assert!(r(0, &open) > 0.95);
    assert!(r(3, &round) > 0.9);
    assert!(r(4, &lips) > 0.8);
}

#[test]
fn hand_edited_models_are_refused_with_the_field_named() {
    let (model, _) = crate::util::speaker_model(600, 3);
    let good = serde_json::to_value(&model).unwrap();
    let dir = crate::util::tempdir();
    let recording = dir.path().join("take.csv");
    let take = synth::generate(&SpeakerConfig { frames: 50, ..Default::default() });
    facefactor::mocap::write(&recording, &take.observed).unwrap();
    type Edit = fn(&mut serde_json::Value);
    let edits: [(&str, Edit); 6] = [
        ("factor f2: loading", |m| {
            m["factors"][1]["loading"].as_array_mut().unwrap().pop();
        }),
        ("factor f4: eigenvalue", |m| m["factors"][3]["eigenvalue"] = serde_json::Value::Null),
        ("factor f1: guide_index", |m| m["factors"][0]["guide_index"] = serde_json::json!(100_000)),
        ("factor f1: guide_variance", |m| m["factors"][0]["guide_variance"] = serde_json::json!(0.0)),
        ("scale[3]", |m| m["scale"][3] = serde_json::json!(0.0)),
        ("mean", |m| {
            m["mean"].as_array_mut().unwrap().truncate(4);
        }),
    ];
    for (field, edit) in edits {
        let mut edited = good.clone();
        edit(&mut edited);
        let path = dir.path().join("edited.json");
        std::fs::write(&path, serde_json::to_string(&edited).unwrap()).unwrap();
        let error = model::FactorModel::load(&path).unwrap_err().to_string();
        assert!(error.contains(field) && error.contains("edited.json"), "{field}: {error}");
        // The command line says so too, and does not panic.
        let out = crate::util::facefactor(&[
            "scores",
            path.to_str().unwrap(),
            recording.to_str().unwrap(),
            "-o",
            dir.path().join("s.csv").to_str().unwrap(),
        ]);
        assert_eq!(out.status.code(), Some(1), "{field}: {}", String::from_utf8_lossy(&out.stderr));
        assert!(String::from_utf8_lossy(&out.stderr).contains(field));
    }
}
