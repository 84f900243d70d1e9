//! Arbitrary orthogonal factors (Overall 1962): each guide variable g in turn defines the factor
//! whose loadings are g's column of the current (deflated) matrix, scaled by 1/√R[g,g]; the factor
//! is then removed, R ← R − a aᵀ, before the next guide.

use super::linalg::SymOperator;

/// One extracted arbitrary factor.
#[derive(Clone, Debug, PartialEq)]
pub struct ArbitraryFactor {
    pub guide: usize,
    /// R[g, g] just before this factor was extracted: the guide's variance left by earlier factors.
    pub guide_variance: f64,
    /// a = R[:, g] / √R[g, g], in the metric's units.
    pub loading: Vec<f64>,
}

#[derive(Debug, thiserror::Error)]
pub enum ArbitraryError {
    #[error("guide variable {index} has no variance left after the earlier guides (it is a linear function of them)")]
    Exhausted { index: usize },
}

/// Extracts one arbitrary factor per guide, in order, from a symmetric matrix R.
pub fn arbitrary_factors(r: &dyn SymOperator, guides: &[usize]) -> Result<Vec<ArbitraryFactor>, ArbitraryError> {
    let diag = r.diagonal();
    // All guide columns of R in one product: for a dense capture each pass over the data counts.
    let columns = r.columns(guides);
    let mut factors: Vec<ArbitraryFactor> = Vec::with_capacity(guides.len());
    for (k, &g) in guides.iter().enumerate() {
        let mut column: Vec<f64> = columns.col_as_slice(k).to_vec();
        for f in &factors {
            let fg = f.loading[g];
            for (c, a) in column.iter_mut().zip(&f.loading) {
                *c -= a * fg;
            }
        }
        let d = column[g];
        if !(d > 1e-12 * diag[g].abs().max(f64::MIN_POSITIVE)) {
            return Err(ArbitraryError::Exhausted { index: g });
        }
        let inv = 1.0 / d.sqrt();
        factors.push(ArbitraryFactor {
            guide: g,
            guide_variance: d,
            loading: column.iter().map(|c| c * inv).collect(),
        });
    }
    Ok(factors)
}
