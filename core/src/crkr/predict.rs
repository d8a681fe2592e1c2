//! The policy of Algorithm 1: predictive mean and variance at a state (paper sec. 2.3), and
//! drawing meta-parameters from N(γ̄(s), σ²(s) diag(scale²)).

use super::{
    cholesky, kernel, kernel_into, memo_of, split, Crkr, CrkrError, VarianceMode, MAX_META_DIM,
};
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
        let e = CrkrError::StorageTooSmall;
        let h = self.config.bandwidths.get(..ds).ok_or(e)?;
        self.memo = None;
        let p = split(self.storage.as_mut(), &self.lay)?;
        // y lives in s3 and stays there as the memo for an `insert` at the same state.
        let y = kernel_into(p.states, p.s3, h, n, state)?;
        let mut acc = [T::ZERO; MAX_META_DIM];
        let acc_dg = acc.get_mut(..dg).ok_or(e)?;
        cholesky::forward_solve(p.l, y, Some((&*p.b, dg, acc_dg)))?;
        self.memo = Some(memo_of(state));
        let mut var = kernel::self_similarity::<T>() - cholesky::dot(y, y);
        if self.config.variance == VarianceMode::Text {
            var += self.config.lambda;
        }
        let var = var.max(T::ZERO);
        let prior = self.config.prior_mean.unwrap_or([T::ZERO; MAX_META_DIM]);
        for ((o, &a), &prior) in mean_out.iter_mut().zip(&acc).zip(&prior) {
            let m = prior + a;
            if !m.is_finite() {
                return Err(CrkrError::NotFinite);
            }
            *o = m;
        }
        Ok(var)
    }

    /// Draws γ ~ N(γ̄(s), σ²(s) diag(exploration_scale²)) into `out` (Algorithm 1's "draw the
    /// meta-parameters"); returns σ²(s). Consumes exactly `meta_dim` Gaussian draws of `rng`.
    pub fn sample(&mut self, state: &[T], rng: &mut Rng, out: &mut [T]) -> Result<T, CrkrError> {
        let var = self.predict(state, out)?;
        let sigma = var.sqrt();
        for (o, &scale) in out.iter_mut().zip(&self.config.exploration_scale) {
            let z: T = rng.gaussian();
            *o += sigma * scale * z;
        }
        Ok(var)
    }
}
