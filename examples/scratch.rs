use facefactor::prep::{self, PrepConfig};
use facefactor::synth::{self, SpeakerConfig};
fn main() {
    for noise in [0.0, 0.15] {
    for art in [false, true] {
    let rec = synth::generate(&SpeakerConfig { frames: 1200, seed: 11, noise_mm: noise, capture_artifacts: art, ..Default::default() });
    let config = PrepConfig { reference: synth::REFERENCE.iter().map(|s| s.to_string()).collect(), ..Default::default() };
    let resolved = config.resolve(&rec.observed).unwrap();
    let prepared = prep::prepare(rec.observed.clone(), &resolved).unwrap();
    let pose0 = rec.truth.head[0];
    let mut per_marker = vec![(0.0, 0usize); 65];
    let mut mean = vec![[0.0;3]; 65];
    for pass in 0..2 {
    for f in 0..1200 { for m in 0..65 {
        let got = prepared.markers.point(f, m); if !got[0].is_finite() { continue; }
        let want = pose0.apply(rec.head_fixed.point(f, m));
        if pass == 0 { for i in 0..3 { mean[m][i] += (got[i]-want[i]); } per_marker[m].1 += 1; }
        else { per_marker[m].0 += (0..3).map(|i| (got[i]-want[i]-mean[m][i]).powi(2)).sum::<f64>(); }
    }}
    if pass == 0 { for m in 0..65 { for i in 0..3 { mean[m][i] /= per_marker[m].1 as f64; } } }
    }
    let rms: Vec<String> = per_marker.iter().enumerate().map(|(m,(s,c))| format!("{}:{:.2}", rec.observed.names[m], (s/ *c as f64).sqrt())).collect();
    println!("noise {noise} artifacts {art}: {}", rms.join(" "));
    }}
}
