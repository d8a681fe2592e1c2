//! Every conversion between the core's CrKR types ([`crate::crkr`]) and their wire mirrors
//! ([`LearnerConfig`], [`Eviction`], [`Variance`]), in one place: the board's handler, the
//! host's remote learner and the host's in-process learner all go through these, so the two
//! sides cannot map a policy differently.

use super::{Eviction, LearnerConfig, Variance, Vector, WidthPosition, WireError};
use crate::crkr::widths::{Position, Schedule};
use crate::crkr::{self, CrkrError, MAX_STATE_DIM};
use crate::Real;

/// The wire form of a variance mode.
pub fn variance_to_wire(v: crkr::VarianceMode) -> Variance {
    match v {
        crkr::VarianceMode::Text => Variance::Text,
        crkr::VarianceMode::Box => Variance::Box,
    }
}

/// The core's variance mode of a wire one.
pub fn variance_from_wire(v: Variance) -> crkr::VarianceMode {
    match v {
        Variance::Text => crkr::VarianceMode::Text,
        Variance::Box => crkr::VarianceMode::Box,
    }
}

/// The core's eviction policy at another scalar (the cell width converted with
/// [`Real::from_f64`], exact from f32 to f64, rounded to nearest from f64 to f32).
pub fn eviction_to<A: Real, B: Real>(e: crkr::Eviction<A>) -> crkr::Eviction<B> {
    match e {
        crkr::Eviction::Oldest => crkr::Eviction::Oldest,
        crkr::Eviction::WorstCost => crkr::Eviction::WorstCost,
        crkr::Eviction::LocalWorst { k } => crkr::Eviction::LocalWorst { k },
        crkr::Eviction::Cell { width } => crkr::Eviction::Cell {
            width: B::from_f64(width.to_f64()),
        },
    }
}

/// The wire form of an eviction policy (cell width as f32, the wire's scalar).
pub fn eviction_to_wire<T: Real>(e: crkr::Eviction<T>) -> Eviction {
    match eviction_to::<T, f32>(e) {
        crkr::Eviction::Oldest => Eviction::Oldest,
        crkr::Eviction::WorstCost => Eviction::WorstCost,
        crkr::Eviction::LocalWorst { k } => Eviction::LocalWorst { k },
        crkr::Eviction::Cell { width } => Eviction::Cell { width },
    }
}

/// The core's eviction policy of a wire one, at the board's scalar.
pub fn eviction_from_wire(e: Eviction) -> crkr::Eviction<f32> {
    match e {
        Eviction::Oldest => crkr::Eviction::Oldest,
        Eviction::WorstCost => crkr::Eviction::WorstCost,
        Eviction::LocalWorst { k } => crkr::Eviction::LocalWorst { k },
        Eviction::Cell { width } => crkr::Eviction::Cell { width },
    }
}

/// The wire error a core CrKR error is reported as.
pub fn crkr_error_to_wire(e: CrkrError) -> WireError {
    match e {
        CrkrError::NonPositiveCost => WireError::NonPositiveCost,
        CrkrError::NotFinite => WireError::NotFinite,
        CrkrError::DimensionMismatch => WireError::WrongDims,
        CrkrError::Full => WireError::Refused,
        CrkrError::IndexOutOfRange => WireError::BadRequest,
        CrkrError::NotPositiveDefinite => WireError::NumericFailure,
        CrkrError::BadConfig | CrkrError::StorageTooSmall => WireError::BadConfig,
    }
}

fn finite(v: &[f32]) -> Result<(), WireError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(WireError::NotFinite)
    }
}

/// The core's CrKR configuration (f32, the board's scalar) of a wire configuration. Checks
/// what the wire can get wrong: a prior mean of another length than the exploration scale
/// (`WrongDims`), NaN or infinite values (`NotFinite`), and everything `crkr::Config`
/// validates (`BadConfig`, `WrongDims` for no bandwidth). The capacity is the handler's to
/// check against its storage.
pub fn to_core_config(c: &LearnerConfig) -> Result<crkr::Config<f32>, WireError> {
    if c.bandwidths.is_empty()
        || c.prior_mean
            .as_ref()
            .is_some_and(|p| p.len() != c.meta_dim())
    {
        return Err(WireError::WrongDims);
    }
    finite(&c.bandwidths)?;
    finite(&c.exploration_scale)?;
    if let Some(p) = &c.prior_mean {
        finite(p)?;
    }
    if !c.lambda.is_finite() {
        return Err(WireError::NotFinite);
    }
    let mut cfg = crkr::Config::new(&c.bandwidths, c.lambda)
        .and_then(|cfg| cfg.with_exploration_scale(&c.exploration_scale))
        .map_err(crkr_error_to_wire)?;
    if let Some(p) = &c.prior_mean {
        cfg = cfg.with_prior(p).map_err(crkr_error_to_wire)?;
    }
    Ok(cfg
        .with_variance(variance_from_wire(c.variance))
        .with_eviction(eviction_from_wire(c.eviction))
        .with_max_age(c.max_age))
}

/// The core's samples schedule of a wire configuration (`None` without one), its ranges checked
/// against the state dimension (`WrongDims`) and by [`Schedule::new`] (`BadConfig`).
pub fn schedule_of(c: &LearnerConfig) -> Result<Option<Schedule<f32>>, WireError> {
    let Some(w) = &c.widths else {
        return Ok(None);
    };
    if w.ranges.len() != c.state_dim() {
        return Err(WireError::WrongDims);
    }
    finite(&w.ranges)?;
    let s = Schedule::new(w.first, &w.ranges).map_err(crkr_error_to_wire)?;
    Ok(Some(s.skipping(u32::from(w.skip))))
}

/// The wire form of a schedule's position.
pub fn position_to_wire(s: &Schedule<f32>) -> WidthPosition {
    let p = s.position();
    WidthPosition {
        skip: p.skip,
        seen: p.seen,
        next: p.next,
        chosen: s.chosen().and_then(|c| Vector::from_slice(c).ok()),
    }
}

/// Puts `s` at the wire position `p` (checked by [`Schedule::resume`]: `BadConfig`; chosen
/// widths of another length than the ranges: `WrongDims`, non-finite: `NotFinite`).
pub fn resume_from_wire(s: &mut Schedule<f32>, p: &WidthPosition) -> Result<(), WireError> {
    let chosen = match &p.chosen {
        Some(c) => {
            if c.len() != s.ranges().len() {
                return Err(WireError::WrongDims);
            }
            finite(c)?;
            let mut h = [1.0f32; MAX_STATE_DIM];
            h.iter_mut().zip(c.iter()).for_each(|(o, &v)| *o = v);
            Some(h)
        }
        None => None,
    };
    s.resume(Position {
        skip: p.skip,
        seen: p.seen,
        next: p.next,
        chosen,
    })
    .map_err(crkr_error_to_wire)
}

/// The learner's capacity and dimensions a wire configuration asks for (the dimensions are the
/// lengths of `bandwidths` and `exploration_scale`).
pub fn dims_of(c: &LearnerConfig) -> crkr::Dims {
    crkr::Dims {
        capacity: usize::from(c.capacity),
        state_dim: c.state_dim(),
        meta_dim: c.meta_dim(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn policies_and_variances_round_trip() {
        for e in [
            crkr::Eviction::Oldest,
            crkr::Eviction::WorstCost,
            crkr::Eviction::LocalWorst { k: 7 },
            crkr::Eviction::Cell { width: 0.5f32 },
        ] {
            assert_eq!(eviction_from_wire(eviction_to_wire(e)), e);
            assert_eq!(eviction_to::<f64, f32>(eviction_to::<f32, f64>(e)), e);
        }
        for v in [crkr::VarianceMode::Text, crkr::VarianceMode::Box] {
            assert_eq!(variance_from_wire(variance_to_wire(v)), v);
        }
    }
}
