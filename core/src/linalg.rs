//! nalgebra at the API boundary (feature `nalgebra`): the CrKR learner and the DMP accept and
//! return nalgebra's fixed-size, `no_std` [`SVector`] / [`SMatrix`], so a firmware that already
//! keeps its states in nalgebra needs no copies into slices of its own.
//!
//! These are thin views over the slice API (same checks, same errors, same bits): a vector of
//! the wrong length is [`CrkrError::DimensionMismatch`], never a panic. The DMP's weights
//! `[[T; DOF]; NB]` are exactly the column-major storage of an `SMatrix<T, DOF, NB>` (one
//! column per basis function), so that conversion is a move, not a copy.
//!
//! ```
//! use metaprim_core::crkr::{storage_len, Config, Crkr, Dims};
//! use metaprim_core::Rng;
//! use nalgebra::{Vector1, Vector2};
//!
//! let config = Config::new(&[0.5, 0.5], 0.5)?;
//! const DIMS: Dims = Dims { capacity: 8, state_dim: 2, meta_dim: 1 };
//! let mut crkr = Crkr::new([0.0f32; storage_len(DIMS)], DIMS, config)
//!     .map_err(|(e, _)| e)?;
//! let s = Vector2::new(0.1f32, 0.2);
//! let gamma: Vector1<f32> = crkr.sample_vector(&s, &mut Rng::new(3))?;
//! crkr.observe_vector(Some((&s, &gamma, 0.5)))?;
//! assert_eq!(crkr.state_vector::<2>(0), Some(s));
//! let (mean, var) = crkr.predict_vector::<2, 1>(&s)?;
//! assert!(var > 0.0 && (mean[0] - gamma[0]).abs() < 1.0);
//! # Ok::<(), metaprim_core::crkr::CrkrError>(())
//! ```

use crate::crkr::{Crkr, CrkrError, Observed};
use crate::dmp::{Dmp, DmpConfig, DmpError};
use crate::{Real, Rng};
use nalgebra::{ArrayStorage, SMatrix, SVector, Scalar};

impl<T: Real + Scalar, S: AsRef<[T]> + AsMut<[T]>> Crkr<T, S> {
    /// [`Crkr::predict`] at an `SVector` state: (mean γ̄(s), σ²(s)). `DS`/`DG` must be the
    /// learner's dimensions (`DimensionMismatch` otherwise).
    pub fn predict_vector<const DS: usize, const DG: usize>(
        &mut self,
        state: &SVector<T, DS>,
    ) -> Result<(SVector<T, DG>, T), CrkrError> {
        let mut mean = SVector::<T, DG>::from_element(T::ZERO);
        let var = self.predict(state.as_slice(), mean.as_mut_slice())?;
        Ok((mean, var))
    }

    /// [`Crkr::sample`] at an `SVector` state: γ ~ N(γ̄(s), σ²(s) diag(scale²)).
    pub fn sample_vector<const DS: usize, const DG: usize>(
        &mut self,
        state: &SVector<T, DS>,
        rng: &mut Rng,
    ) -> Result<SVector<T, DG>, CrkrError> {
        let mut out = SVector::<T, DG>::from_element(T::ZERO);
        self.sample(state.as_slice(), rng, out.as_mut_slice())?;
        Ok(out)
    }

    /// [`Crkr::observe`] with an `SVector` state and meta-parameters.
    pub fn observe_vector<const DS: usize, const DG: usize>(
        &mut self,
        sample: Option<(&SVector<T, DS>, &SVector<T, DG>, T)>,
    ) -> Result<Observed, CrkrError> {
        self.observe(sample.map(|(s, g, c)| (s.as_slice(), g.as_slice(), c)))
    }

    /// State of sample `i` as an `SVector`; `None` if `i >= len()` or `DS` is not the state
    /// dimension.
    pub fn state_vector<const DS: usize>(&self, i: usize) -> Option<SVector<T, DS>> {
        self.state(i)
            .filter(|s| s.len() == DS)
            .map(SVector::from_column_slice)
    }

    /// Meta-parameters of sample `i` as an `SVector`; `None` if `i >= len()` or `DG` is not the
    /// meta-parameter dimension.
    pub fn meta_vector<const DG: usize>(&self, i: usize) -> Option<SVector<T, DG>> {
        self.meta(i)
            .filter(|g| g.len() == DG)
            .map(SVector::from_column_slice)
    }
}

impl<T: Real + Scalar, const DOF: usize, const NB: usize> Dmp<T, DOF, NB> {
    /// [`Dmp::from_weights`] from an `SMatrix` with one column of DoF weights θ per basis
    /// function (a move: it is the same memory layout).
    pub fn from_weight_matrix(
        config: DmpConfig<T>,
        weights: SMatrix<T, DOF, NB>,
    ) -> Result<Self, DmpError> {
        Self::from_weights(config, weights.data.0)
    }

    /// The weights θ as an `SMatrix` (one column per basis function).
    pub fn weight_matrix(&self) -> SMatrix<T, DOF, NB> {
        SMatrix::from_data(ArrayStorage(*self.weights()))
    }
}
