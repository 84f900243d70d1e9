use facefactor::model::{self, EigenMethod, FitConfig, Metric, Variable};
use facefactor::prep::{self, PrepConfig, Selection};
use facefactor::synth::{self, SpeakerConfig};
use faer::Mat;
fn cosines(a: &Mat<f64>, b: &Mat<f64>) -> Vec<f64> {
    let qa = a.qr().compute_thin_Q(); let qb = b.qr().compute_thin_Q();
    let m = qa.transpose() * &qb; let svd = m.svd().unwrap(); let s = svd.S().column_vector();
    (0..s.nrows()).map(|i| s[i].clamp(-1.0,1.0).acos().to_degrees()).collect()
}
fn main() {
    for (noise, art, metric) in [(0.0, false, Metric::Correlation), (0.15, false, Metric::Correlation), (0.0, true, Metric::Correlation), (0.15, true, Metric::Correlation), (0.15, true, Metric::Covariance)] {
        let rec = synth::generate(&SpeakerConfig { frames: 6000, seed: 3, noise_mm: noise, capture_artifacts: art, ..Default::default() });
        let config = PrepConfig { reference: synth::REFERENCE.iter().map(|s| s.to_string()).collect(), selection: Selection::Exclude(synth::NECK.iter().map(|s| s.to_string()).collect()), ..Default::default() };
        let resolved = config.resolve(&rec.observed).unwrap();
        let prepared = prep::prepare(rec.observed.clone(), &resolved).unwrap();
        let fit = FitConfig { metric, guides: ["E7.z","E7.y","E7.x"].iter().map(|g| Variable::parse(g).unwrap()).collect(), principal: 2, ica: 5, proxy_test: vec![], eigen: EigenMethod::Auto };
        let model = model::fit(&prepared, &resolved, None, &fit).unwrap();
        let rot = rec.truth.head[0].rotation;
        let on_vars = |field: &Vec<[f64;3]>| -> Vec<f64> { model.variables.iter().map(|v| { let m = rec.truth.names.iter().position(|n| *n == v.marker).unwrap(); (0..3).map(|k| rot[v.axis][k]*field[m][k]).sum::<f64>() }).collect() };
        let p = model.variables.len();
        let cols = |f: Vec<Vec<f64>>| Mat::from_fn(p, f.len(), |r, c| f[c][r]);
        let jt = cols(rec.truth.jaw_fields.iter().map(on_vars).collect());
        let jm = cols((0..3).map(|k| model.loading_mm(k)).collect());
        let at = cols(rec.truth.jaw_fields.iter().chain(&rec.truth.lip_fields).map(on_vars).collect());
        let am = cols((0..5).map(|k| model.loading_mm(k)).collect());
        let single: Vec<f64> = (0..3).map(|k| cosines(&cols(vec![model.loading_mm(2)]), &cols(vec![on_vars(&rec.truth.jaw_fields[k])]))[0]).collect();
        println!("noise {noise} art {art} {metric:?}: jaw {:.1?} all {:.1?}  f3 vs each jaw field {:.1?}", cosines(&jm, &jt), cosines(&am, &at), single);
    }
}
