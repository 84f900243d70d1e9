//! JADE (Cardoso & Souloumiac 1993): independent components of whitened data by joint
//! approximate diagonalisation of its fourth-order cumulant matrices with Jacobi rotations.

use faer::Mat;

/// The orthogonal rotation W (k × k) such that the columns of `white · W` are as independent as
/// JADE makes them. `white` is frames × k with unit-variance, uncorrelated, zero-mean columns.
pub fn jade_rotation(white: &Mat<f64>) -> Mat<f64> {
    let (n, k) = (white.nrows(), white.ncols());
    let nf = n as f64;
    let x = |t: usize, i: usize| white[(t, i)];
    // Cumulant matrices Q(i,j)[p,q] = cum(x_i, x_j, x_p, x_q), one for each pair i ≤ j
    // (off-diagonal pairs weighted by √2, so that the set spans the symmetric matrices evenly).
    let mut mats: Vec<Mat<f64>> = Vec::new();
    for i in 0..k {
        for j in i..k {
            let mut q = Mat::<f64>::zeros(k, k);
            for t in 0..n {
                let w = x(t, i) * x(t, j) / nf;
                for p in 0..k {
                    let wp = w * x(t, p);
                    for r in p..k {
                        q[(p, r)] += wp * x(t, r);
                    }
                }
            }
            for p in 0..k {
                for r in p..k {
                    let delta = |a: usize, b: usize| if a == b { 1.0 } else { 0.0 };
                    let c =
                        q[(p, r)] - delta(i, j) * delta(p, r) - delta(i, p) * delta(j, r) - delta(i, r) * delta(j, p);
                    let c = if i == j { c } else { c * std::f64::consts::SQRT_2 };
                    q[(p, r)] = c;
                    q[(r, p)] = c;
                }
            }
            mats.push(q);
        }
    }
    let mut v = Mat::<f64>::identity(k, k);
    let threshold = 1e-8 / nf.sqrt();
    for _sweep in 0..100 {
        let mut rotated = false;
        for p in 0..k {
            for q in p + 1..k {
                // Givens angle that best diagonalises all matrices in the (p, q) plane.
                let (mut g11, mut g12, mut g22) = (0.0, 0.0, 0.0);
                for m in &mats {
                    let a = m[(p, p)] - m[(q, q)];
                    let b = m[(p, q)] + m[(q, p)];
                    g11 += a * a;
                    g12 += a * b;
                    g22 += b * b;
                }
                let (ton, toff) = (g11 - g22, 2.0 * g12);
                let theta = 0.5 * toff.atan2(ton + (ton * ton + toff * toff).sqrt());
                if theta.abs() <= threshold {
                    continue;
                }
                rotated = true;
                let (s, c) = theta.sin_cos();
                let rotate_cols = |m: &mut Mat<f64>| {
                    for r in 0..m.nrows() {
                        let (a, b) = (m[(r, p)], m[(r, q)]);
                        m[(r, p)] = c * a + s * b;
                        m[(r, q)] = -s * a + c * b;
                    }
                };
                rotate_cols(&mut v);
                for m in mats.iter_mut() {
                    rotate_cols(m);
                    for col in 0..k {
                        let (a, b) = (m[(p, col)], m[(q, col)]);
                        m[(p, col)] = c * a + s * b;
                        m[(q, col)] = -s * a + c * b;
                    }
                }
            }
        }
        if !rotated {
            break;
        }
    }
    v
}
