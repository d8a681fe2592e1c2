//! Dense kernel regression on the host (nalgebra's dynamic Cholesky): the standard GP regression
//! of the Fig. 5 baseline, γ̄(s) = m + k(s)ᵀ(K + D)⁻¹(Γ − m) with a diagonal noise D, and a
//! full-recompute cross-check for CrKR (D = λC, paper sec. 2.3).

use super::LearnError;
use nalgebra::{DMatrix, DVector};

/// Gaussian kernel k(a,b) = exp(−½ Σ_d ((a_d − b_d)/h_d)²) (the core's CrKR kernel).
pub fn kernel(a: &[f64], b: &[f64], bandwidths: &[f64]) -> f64 {
    let mut s = 0.0;
    for ((x, y), h) in a.iter().zip(b).zip(bandwidths) {
        let d = (x - y) / h;
        s += d * d;
    }
    (-0.5 * s).exp()
}

/// A fitted dense kernel regression.
#[derive(Clone, Debug)]
pub struct DenseFit {
    states: Vec<Vec<f64>>,
    bandwidths: Vec<f64>,
    alpha: DMatrix<f64>,
    mean: Vec<f64>,
}

impl DenseFit {
    /// Fits targets `meta` (rows) at `states` with diagonal noise `noise` and constant prior
    /// mean `mean` (subtracted from the targets and added back to predictions).
    pub fn fit(
        states: &[Vec<f64>],
        meta: &[Vec<f64>],
        noise: &[f64],
        bandwidths: &[f64],
        mean: &[f64],
    ) -> Result<Self, LearnError> {
        let n = states.len();
        let dg = mean.len();
        let k = DMatrix::from_fn(n, n, |i, j| {
            kernel(&states[i], &states[j], bandwidths) + if i == j { noise[i] } else { 0.0 }
        });
        let chol = k
            .cholesky()
            .ok_or(LearnError::Numeric("kernel matrix not positive definite"))?;
        let y = DMatrix::from_fn(n, dg, |i, d| meta[i][d] - mean[d]);
        let alpha = chol.solve(&y);
        if alpha.iter().any(|v| !v.is_finite()) {
            return Err(LearnError::Numeric("non-finite kernel regression weights"));
        }
        Ok(Self {
            states: states.to_vec(),
            bandwidths: bandwidths.to_vec(),
            alpha,
            mean: mean.to_vec(),
        })
    }

    /// Predictive mean at `state` into `out`.
    pub fn predict(&self, state: &[f64], out: &mut [f64]) {
        let kv = DVector::from_iterator(
            self.states.len(),
            self.states
                .iter()
                .map(|s| kernel(s, state, &self.bandwidths)),
        );
        for (d, o) in out.iter_mut().enumerate() {
            *o = self.mean[d] + kv.dot(&self.alpha.column(d));
        }
    }
}
