use std::time::Instant;
use facefactor::mocap::MarkerSet;
use facefactor::model::{self, *};
use facefactor::prep::{self, *};
fn main() {
    let (frames, markers) = (20000, 1000);
    let names: Vec<String> = (0..markers).map(|m| format!("V{m}")).collect();
    let mut set = MarkerSet::new_missing(names, 120.0, [true; 3], frames);
    let mut st = 88172645463325252u64;
    for v in set.positions.iter_mut() { st ^= st << 13; st ^= st >> 7; st ^= st << 17; *v = (st >> 11) as f64 / (1u64<<53) as f64; }
    let t = Instant::now();
    let refs: Vec<usize> = (0..4).collect();
    let target: Vec<[f64;3]> = (0..4).map(|k| set.point(0,k)).collect();
    align_frames(&mut set, &refs, &target);
    println!("align {:.3}", t.elapsed().as_secs_f64());
    let config = PrepConfig { ..Default::default() };
    let resolved = config.resolve(&set).unwrap();
    let t = Instant::now();
    let prepared = prep::prepare(set, &resolved).unwrap();
    println!("prepare (no align) {:.3}", t.elapsed().as_secs_f64());
    let t = Instant::now();
    let data = DataMatrix::from_prepared(&prepared);
    println!("data matrix {:.3}", t.elapsed().as_secs_f64());
    let z = data.x;
    let op = Gram { z: z.as_ref() };
    let t = Instant::now();
    let e = top_eigen(&op, 6, EigenMethod::Krylov).unwrap();
    println!("krylov 6 {:.3} {:?}", t.elapsed().as_secs_f64(), &e.values[..2]);
    let t = Instant::now();
    let v = faer::Mat::<f64>::zeros(3000, 14);
    let _ = op.apply(v.as_ref());
    println!("one apply b=14 {:.3}", t.elapsed().as_secs_f64());
}
