//! The symmetric matrix R of the method as an operator, and the leading eigenpairs of R and of R
//! deflated by the arbitrary factors: a dense decomposition for small problems, a block Krylov method
//! for dense-mesh captures, where forming a P × P matrix would cost more than the whole fit.

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef, Par, Side};
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;

/// A symmetric P × P matrix that can be multiplied by a block of vectors.
pub trait SymOperator: Sync {
    fn dim(&self) -> usize;
    /// `self · v` for a P × b block.
    fn apply(&self, v: MatRef<'_, f64>) -> Mat<f64>;
    /// The columns `js`, as a P × |js| block.
    fn columns(&self, js: &[usize]) -> Mat<f64> {
        self.apply(selector(self.dim(), js).as_ref())
    }
    fn diagonal(&self) -> Vec<f64>;
    /// The whole matrix (for small P).
    fn dense(&self) -> Mat<f64>;
}

impl SymOperator for Mat<f64> {
    fn dim(&self) -> usize {
        self.nrows()
    }
    fn apply(&self, v: MatRef<'_, f64>) -> Mat<f64> {
        self * v
    }
    fn diagonal(&self) -> Vec<f64> {
        (0..self.nrows()).map(|i| self[(i, i)]).collect()
    }
    fn dense(&self) -> Mat<f64> {
        self.clone()
    }
}

/// R = Zᵀ Z / (n − 1) for standardised data Z (frames × variables), never formed unless asked.
pub struct Gram<'a> {
    z: MatRef<'a, f64>,
    diagonal: Vec<f64>,
}

impl<'a> Gram<'a> {
    pub fn new(z: MatRef<'a, f64>) -> Gram<'a> {
        let mut diagonal = vec![0.0; z.ncols()];
        for t in 0..z.nrows() {
            diagonal.iter_mut().zip(z.row(t).iter()).for_each(|(s, v)| *s += v * v);
        }
        let d = z.nrows() as f64 - 1.0;
        diagonal.iter_mut().for_each(|s| *s /= d);
        Gram { z, diagonal }
    }

    /// When the caller knows R's diagonal already (1 for standardised data), saving a pass.
    pub fn with_diagonal(z: MatRef<'a, f64>, diagonal: Vec<f64>) -> Gram<'a> {
        assert_eq!(diagonal.len(), z.ncols());
        Gram { z, diagonal }
    }
}

impl SymOperator for Gram<'_> {
    fn dim(&self) -> usize {
        self.z.ncols()
    }
    /// Zᵀ (Z V) in row blocks small enough to stay in cache, so that Z is read from memory once:
    /// for a dense capture this product is bound by memory traffic, not arithmetic.
    fn apply(&self, v: MatRef<'_, f64>) -> Mat<f64> {
        const ROWS: usize = 256;
        let (n, p, b) = (self.z.nrows(), self.z.ncols(), v.ncols());
        // Fixed groups of blocks summed in a fixed order: the result does not depend on how
        // the threads happened to share the work (a fit is reproducible to the bit).
        const GROUP: usize = 8;
        let blocks: Vec<usize> = (0..n).step_by(ROWS).collect();
        let partial: Vec<Mat<f64>> = blocks
            .par_chunks(GROUP)
            .map(|group| {
                let (mut acc, mut w) = (Mat::<f64>::zeros(p, b), Mat::<f64>::zeros(ROWS, b));
                for &start in group {
                    let rows = ROWS.min(n - start);
                    let block = self.z.subrows(start, rows);
                    matmul(w.as_mut().subrows_mut(0, rows), Accum::Replace, block, v, 1.0, Par::Seq);
                    matmul(acc.as_mut(), Accum::Add, block.transpose(), w.as_ref().subrows(0, rows), 1.0, Par::Seq);
                }
                acc
            })
            .collect();
        let mut out = partial.into_iter().fold(Mat::<f64>::zeros(p, b), |a, b| a + b);
        out *= faer::Scale(1.0 / (n as f64 - 1.0));
        out
    }
    fn diagonal(&self) -> Vec<f64> {
        self.diagonal.clone()
    }
    fn dense(&self) -> Mat<f64> {
        let mut r = self.z.transpose() * self.z;
        r *= faer::Scale(1.0 / (self.z.nrows() as f64 - 1.0));
        r
    }
}

/// The P × k matrix whose columns are the unit vectors e_j, j ∈ js.
fn selector(p: usize, js: &[usize]) -> Mat<f64> {
    Mat::from_fn(p, js.len(), |i, c| if js[c] == i { 1.0 } else { 0.0 })
}

/// How to find leading eigenpairs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EigenMethod {
    /// Dense up to 400 variables (where forming R is cheap), block Krylov beyond.
    Auto,
    Dense,
    Krylov,
}

/// Leading eigenpairs, largest first; vectors are the columns of `vectors` (P × k).
#[derive(Clone, Debug)]
pub struct Eigen {
    pub values: Vec<f64>,
    pub vectors: Mat<f64>,
}

#[derive(Debug, thiserror::Error)]
pub enum EigenError {
    #[error("the eigen-decomposition did not converge")]
    NoConvergence,
}

/// The `k` largest eigenpairs of a symmetric operator. Either way the vectors are Ritz vectors of
/// the operator itself, so factor scores built from them are uncorrelated to rounding error.
pub fn top_eigen(op: &dyn SymOperator, k: usize, method: EigenMethod) -> Result<Eigen, EigenError> {
    let none = Mat::<f64>::zeros(op.dim(), 0);
    Ok(leading_eigenpairs(op, none.as_ref(), 0, k, method)?.1)
}

/// The leading eigenpairs of both matrices the method needs: `k_deflated` of R − A Aᵀ (the
/// principal factors) and `k_plain` of R (plain PCA). The Krylov route builds one basis from the
/// starting block [Ω, A], whose span holds the Krylov spaces of both, so R is applied once per
/// step for the two problems together; the dense route forms R once.
pub fn leading_eigenpairs(
    r: &dyn SymOperator,
    a: MatRef<'_, f64>,
    k_deflated: usize,
    k_plain: usize,
    method: EigenMethod,
) -> Result<(Eigen, Eigen), EigenError> {
    let p = r.dim();
    let (kd, kp) = (k_deflated.min(p), k_plain.min(p));
    let k = kd.max(kp);
    let dense = match method {
        EigenMethod::Dense => true,
        EigenMethod::Krylov => false,
        EigenMethod::Auto => p <= 400 || 4 * (k + 8 + a.ncols()) >= p,
    };
    if dense {
        let plain = r.dense();
        let deflated = &plain - a * a.transpose();
        Ok((dense_eigen(&deflated, kd)?, dense_eigen(&plain, kp)?))
    } else {
        krylov_pair(r, a, kd, kp)
    }
}

fn dense_eigen(r: &Mat<f64>, k: usize) -> Result<Eigen, EigenError> {
    let p = r.nrows();
    let evd = r.self_adjoint_eigen(Side::Lower).map_err(|_| EigenError::NoConvergence)?;
    let (u, s) = (evd.U(), evd.S().column_vector());
    // faer sorts ascending; take from the top.
    let values = (0..k).map(|i| s[p - 1 - i]).collect();
    let vectors = Mat::from_fn(p, k, |r, c| u[(r, p - 1 - c)]);
    Ok(Eigen { values, vectors })
}

/// Orthonormal basis of the columns of `v` that are independent of `basis` (block Gram–Schmidt,
/// twice, then QR); columns whose norm collapses are dropped.
fn orthonormal_complement(v: Mat<f64>, basis: &[Mat<f64>]) -> Mat<f64> {
    let mut v = v;
    for _ in 0..2 {
        for q in basis {
            let c = q.transpose() * &v;
            v -= q * &c;
        }
    }
    let scale = (0..v.ncols()).map(|j| v.col(j).norm_l2()).fold(0.0, f64::max);
    let qr = v.qr();
    let q = qr.compute_thin_Q();
    let r = qr.thin_R();
    let keep: Vec<usize> =
        (0..r.ncols().min(r.nrows())).filter(|&j| r[(j, j)].abs() > 1e-10 * scale.max(f64::MIN_POSITIVE)).collect();
    Mat::from_fn(q.nrows(), keep.len(), |i, j| q[(i, keep[j])])
}

/// Randomised block Krylov (block Lanczos with full reorthogonalisation): Rayleigh–Ritz
/// projections of R and of R − A Aᵀ onto span{[Ω, A], R[Ω, A], R²[Ω, A], …}, grown one block at a
/// time until the wanted Ritz pairs of both have residuals below 1e-9 of the largest eigenvalue.
fn krylov_pair(r: &dyn SymOperator, a: MatRef<'_, f64>, kd: usize, kp: usize) -> Result<(Eigen, Eigen), EigenError> {
    let p = r.dim();
    let block = (kd.max(kp) + 8).min(p);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5eed_fac7);
    let mut start = Mat::from_fn(p, block + a.ncols(), |_, _| rng.random::<f64>() - 0.5);
    start.subcols_mut(block, a.ncols()).copy_from(a);
    let mut qs = vec![orthonormal_complement(start, &[])];
    let mut ws: Vec<Mat<f64>> = Vec::new();
    for _ in 0..200 {
        let last = qs.last().expect("at least one block");
        ws.push(r.apply(last.as_ref()));
        let q = concat(&qs);
        let w = concat(&ws);
        let t = symmetrized(q.transpose() * &w);
        let qa = q.transpose() * a;
        let td = &t - &qa * qa.transpose();
        let plain = ritz(&q, &w, None, &t, kp)?;
        let deflated = ritz(&q, &w, Some((a, &qa)), &td, kd)?;
        let next = orthonormal_complement(w.subcols(w.ncols() - last.ncols(), last.ncols()).to_owned(), &qs);
        let done = plain.1 && deflated.1;
        if done || next.ncols() == 0 || q.ncols() + next.ncols() > p {
            return Ok((deflated.0, plain.0));
        }
        qs.push(next);
    }
    Err(EigenError::NoConvergence)
}

fn symmetrized(mut t: Mat<f64>) -> Mat<f64> {
    for i in 0..t.nrows() {
        for j in 0..i {
            let s = 0.5 * (t[(i, j)] + t[(j, i)]);
            t[(i, j)] = s;
            t[(j, i)] = s;
        }
    }
    t
}

/// The top `k` Ritz pairs of the projected matrix `t` (of R, or of R − A Aᵀ when `deflate` gives
/// A and QᵀA), and whether their residuals ‖M x − θ x‖ are all converged.
fn ritz(
    q: &Mat<f64>,
    w: &Mat<f64>,
    deflate: Option<(MatRef<'_, f64>, &Mat<f64>)>,
    t: &Mat<f64>,
    k: usize,
) -> Result<(Eigen, bool), EigenError> {
    let small = dense_eigen(t, k.min(t.nrows()))?;
    let x = q * &small.vectors;
    let mut mx = w * &small.vectors;
    if let Some((a, qa)) = deflate {
        mx -= a * (qa.transpose() * &small.vectors);
    }
    let top = small.values.first().copied().unwrap_or(0.0).abs().max(f64::MIN_POSITIVE);
    let converged = small.values.len() == k
        && (0..k).all(|j| {
            let theta = small.values[j];
            let res: f64 = (0..x.nrows()).map(|i| (mx[(i, j)] - theta * x[(i, j)]).powi(2)).sum::<f64>().sqrt();
            res <= 1e-9 * top
        });
    Ok((Eigen { values: small.values, vectors: x }, converged))
}

fn concat(blocks: &[Mat<f64>]) -> Mat<f64> {
    let rows = blocks[0].nrows();
    let cols: usize = blocks.iter().map(|b| b.ncols()).sum();
    let mut out = Mat::zeros(rows, cols);
    let mut at = 0;
    for b in blocks {
        out.subcols_mut(at, b.ncols()).copy_from(b);
        at += b.ncols();
    }
    out
}
