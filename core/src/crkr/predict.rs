//! The policy of Algorithm 1: predictive mean and variance at a state (paper sec. 2.3), and
//! drawing meta-parameters from N(γ̄(s), σ²(s) diag(scale²)).

use super::{cholesky, kernel, split, Crkr, CrkrError, VarianceMode, MAX_META_DIM, MAX_STATE_DIM};
use crate::{Real, Rng};

impl<T: Real, S: AsRef<[T]> + AsMut<[T]>> Crkr<T, S> {
    /// Mean γ̄(s) = γ̄₀ + k(s)ᵀ(K + λC)⁻¹(Γ − γ̄₀) into `mean_out` (len meta_dim); returns σ²(s)
    /// (text or box formula per [`VarianceMode`], clamped at ≥ 0). One forward solve with the
    /// packed factor, fused with the mean: n²/2 + n·dg multiply-adds. `&mut self` only for
    /// scratch space. With no samples: the prior (or 0) and k(s,s) [+ λ].
    pub fn predict(&mut self, state: &[T], mean_out: &mut [T]) -> Result<T, CrkrError> {
        self.check_state(state)?;
        if mean_out.len() != self.dg {
            return Err(CrkrError::DimensionMismatch);
        }
        if !self.factor_ok {
            return Err(CrkrError::NotPositiveDefinite);
        }
        let (n, ds, dg) = (self.len, self.ds, self.dg);
        let h = &self.config.bandwidths[..ds];
        let p = split(self.storage.as_mut(), &self.lay);
        // y lives in s3 and stays there as the memo for an `insert` at the same state.
        let y = &mut p.s3[..n];
        kernel::vector(&p.states[..n * ds], state, h, y);
        let mut acc = [T::ZERO; MAX_META_DIM];
        cholesky::forward_solve(p.l, y, Some((&*p.b, dg, &mut acc[..dg])));
        let mut m = [T::ZERO; MAX_STATE_DIM];
        m[..ds].copy_from_slice(state);
        self.memo = Some(m);
        let mut var = kernel::self_similarity::<T>() - cholesky::dot(y, y);
        if self.config.variance == VarianceMode::Text {
            var += self.config.lambda;
        }
        let var = var.max(T::ZERO);
        for t in 0..dg {
            let prior = self.config.prior_mean.map_or(T::ZERO, |pm| pm[t]);
            let m = prior + acc[t];
            if !m.is_finite() {
                return Err(CrkrError::NotFinite);
            }
            mean_out[t] = m;
        }
        Ok(var)
    }

    /// Draws γ ~ N(γ̄(s), σ²(s) diag(exploration_scale²)) into `out` (Algorithm 1's "draw the
    /// meta-parameters"); returns σ²(s). Consumes exactly `meta_dim` Gaussian draws of `rng`.
    pub fn sample(&mut self, state: &[T], rng: &mut Rng, out: &mut [T]) -> Result<T, CrkrError> {
        let var = self.predict(state, out)?;
        let sigma = var.sqrt();
        for (t, o) in out.iter_mut().enumerate() {
            let z: T = rng.gaussian();
            *o += sigma * self.config.exploration_scale[t] * z;
        }
        Ok(var)
    }
}
