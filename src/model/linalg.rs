//! The symmetric matrices of the method (R, and R deflated by the arbitrary factors) as operators,
//! and their leading eigenpairs: a dense decomposition for small problems, a block Krylov method
//! for dense-mesh captures, where forming a P × P matrix would cost more than the whole fit.

use faer::{Mat, MatRef, Side};
use rand::{RngExt, SeedableRng};

/// A symmetric P × P matrix that can be multiplied by a block of vectors.
pub trait SymOperator: Sync {
    fn dim(&self) -> usize;
    /// `self · v` for a P × b block.
    fn apply(&self, v: MatRef<'_, f64>) -> Mat<f64>;
    /// Column `j`.
    fn column(&self, j: usize) -> Vec<f64>;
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
    fn column(&self, j: usize) -> Vec<f64> {
        self.col_as_slice(j).to_vec()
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
    pub z: MatRef<'a, f64>,
}

impl SymOperator for Gram<'_> {
    fn dim(&self) -> usize {
        self.z.ncols()
    }
    fn apply(&self, v: MatRef<'_, f64>) -> Mat<f64> {
        let zv = self.z * v;
        let mut out = self.z.transpose() * &zv;
        out *= faer::Scale(1.0 / (self.z.nrows() as f64 - 1.0));
        out
    }
    fn column(&self, j: usize) -> Vec<f64> {
        let zj = self.z.col(j);
        let c = self.z.transpose() * zj;
        let d = self.z.nrows() as f64 - 1.0;
        (0..c.nrows()).map(|i| c[i] / d).collect()
    }
    fn diagonal(&self) -> Vec<f64> {
        let d = self.z.nrows() as f64 - 1.0;
        (0..self.z.ncols()).map(|j| self.z.col(j).squared_norm_l2() / d).collect()
    }
    fn dense(&self) -> Mat<f64> {
        let mut r = self.z.transpose() * self.z;
        r *= faer::Scale(1.0 / (self.z.nrows() as f64 - 1.0));
        r
    }
}

/// `base − A Aᵀ`: R after the arbitrary factors (columns of A) are extracted.
pub struct Deflated<'a> {
    pub base: &'a dyn SymOperator,
    pub a: MatRef<'a, f64>,
}

impl SymOperator for Deflated<'_> {
    fn dim(&self) -> usize {
        self.base.dim()
    }
    fn apply(&self, v: MatRef<'_, f64>) -> Mat<f64> {
        let atv = self.a.transpose() * v;
        self.base.apply(v) - self.a * &atv
    }
    fn column(&self, j: usize) -> Vec<f64> {
        let mut c = self.base.column(j);
        for k in 0..self.a.ncols() {
            let ajk = self.a[(j, k)];
            for (i, ci) in c.iter_mut().enumerate() {
                *ci -= self.a[(i, k)] * ajk;
            }
        }
        c
    }
    fn diagonal(&self) -> Vec<f64> {
        let mut d = self.base.diagonal();
        for (i, di) in d.iter_mut().enumerate() {
            *di -= (0..self.a.ncols()).map(|k| self.a[(i, k)].powi(2)).sum::<f64>();
        }
        d
    }
    fn dense(&self) -> Mat<f64> {
        self.base.dense() - self.a * self.a.transpose()
    }
}

/// How to find leading eigenpairs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EigenMethod {
    /// Dense up to 1024 variables, block Krylov beyond.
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
    let p = op.dim();
    let k = k.min(p);
    let dense = match method {
        EigenMethod::Dense => true,
        EigenMethod::Krylov => false,
        EigenMethod::Auto => p <= 1024 || 4 * (k + 8) >= p,
    };
    if dense { dense_eigen(&op.dense(), k) } else { krylov_eigen(op, k) }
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
    let keep: Vec<usize> = (0..r.ncols().min(r.nrows())).filter(|&j| r[(j, j)].abs() > 1e-10 * scale.max(f64::MIN_POSITIVE)).collect();
    Mat::from_fn(q.nrows(), keep.len(), |i, j| q[(i, keep[j])])
}

/// Randomised block Krylov (block Lanczos with full reorthogonalisation): the Rayleigh–Ritz
/// projection onto span{Ω, RΩ, R²Ω, …}, grown one block at a time until the leading `k` Ritz pairs
/// have residuals below 1e-9 of the largest eigenvalue.
fn krylov_eigen(op: &dyn SymOperator, k: usize) -> Result<Eigen, EigenError> {
    let p = op.dim();
    let block = (k + 8).min(p);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5eed_fac7);
    let omega = Mat::from_fn(p, block, |_, _| rng.random::<f64>() - 0.5);
    let mut qs = vec![orthonormal_complement(omega, &[])];
    let mut ws: Vec<Mat<f64>> = Vec::new();
    for _ in 0..200 {
        let last = qs.last().expect("at least one block");
        ws.push(op.apply(last.as_ref()));
        let q = concat(&qs);
        let w = concat(&ws);
        let mut t = q.transpose() * &w;
        let m = t.nrows();
        for i in 0..m {
            for j in 0..i {
                let s = 0.5 * (t[(i, j)] + t[(j, i)]);
                t[(i, j)] = s;
                t[(j, i)] = s;
            }
        }
        let ritz = dense_eigen(&t, k.min(m))?;
        let x = &q * &ritz.vectors;
        let residual = &w * &ritz.vectors - &x * faer::Mat::from_fn(ritz.values.len(), ritz.values.len(), |i, j| if i == j { ritz.values[i] } else { 0.0 });
        let top = ritz.values.first().copied().unwrap_or(0.0).abs().max(f64::MIN_POSITIVE);
        let converged = (0..residual.ncols()).all(|j| residual.col(j).norm_l2() <= 1e-9 * top);
        let next = orthonormal_complement(w.subcols(w.ncols() - last.ncols(), last.ncols()).to_owned(), &qs);
        if (converged && ritz.values.len() == k) || next.ncols() == 0 || q.ncols() + next.ncols() > p {
            return Ok(Eigen { values: ritz.values, vectors: x });
        }
        qs.push(next);
    }
    Err(EigenError::NoConvergence)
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
