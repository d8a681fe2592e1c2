//! Discrete dynamical movement primitives (DMPs), as the paper writes them in section 2.1
//! (eq. 1-4) and Appendix A, after Schaal et al. 2007, with the goal-velocity variant of
//! Kober et al. 2010 in the fifth-order-polynomial form of Mülling et al. 2013.
//!
//! Layers, bottom up (one file each):
//! - [`canonical`]: the phase `z' = -τ α_z z` (eq. 1), `τ = 1/T`.
//! - [`forcing`]: the normalized Gaussian bases ψ_n (eq. 4) and the forcing term
//!   `f(z) = Σ ψ_n(z) θ_n z` (eq. 3).
//! - [`goal`]: the moving goal of the goal-velocity variant (a quintic in time).
//! - [`meta`]: the six meta-parameters of Appendix A ([`MetaParams`]).
//! - [`transform`]: the transformation system (eq. 2), the learned primitive [`Dmp`], its running
//!   state [`DmpState`], fixed-step Euler/RK4 integration and mid-run goal/duration changes.
//! - [`fit`]: imitation by streaming per-basis locally weighted regression ([`Fitter`]).
//!
//! All degrees of freedom (DoF) share one phase. `DOF` and the number of bases per DoF `NB` are
//! const generics; the scalar is any [`Real`] (`f32` on the board, `f64` on a PC). Nothing
//! allocates: a `Dmp<f64, 7, 25>` is 1856 bytes, a `DmpState<f64, 7>` 1120 bytes and a
//! `Fitter<f64, 7, 25>` 3232 bytes (x86_64; about half at f32), all plain values.
//!
//! # Imitate, then replay
//! Fit a one-DoF primitive to a demonstration ([`Fitter`]), then run it to a new goal ([`Dmp`]):
//!
//! ```
//! use metaprim_core::dmp::{DmpConfig, Fitter, Formulation, Integrator};
//!
//! // A minimum-jerk-like demonstration from 0 to 1 in 1 s, sampled at 1 kHz.
//! let mut fit = Fitter::<f64, 1, 10>::new(DmpConfig::new(Formulation::FixedGoal), 1.0)?;
//! for i in 0..=1000 {
//!     let s = f64::from(i) / 1000.0;
//!     let q = 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
//!     let qd = 30.0 * s * s - 60.0 * s.powi(3) + 30.0 * s.powi(4);
//!     let qdd = 60.0 * s - 180.0 * s * s + 120.0 * s.powi(3);
//!     fit.feed(s, &[q], &[qd], &[qdd])?;
//! }
//! let (dmp, mut meta) = fit.finish()?;
//! meta.goal = [2.0]; // a meta-parameter: the new goal
//! let mut st = dmp.begin(&meta).map_err(metaprim_core::dmp::FitError::from)?;
//! while !st.is_finished() {
//!     dmp.step(&mut st, 1e-3, Integrator::Rk4).map_err(metaprim_core::dmp::FitError::from)?;
//! }
//! assert!((st.position()[0] - 2.0).abs() < 0.05);
//! # Ok::<(), metaprim_core::dmp::FitError>(())
//! ```
//!
//! # The equations as implemented
//!
//! With progress `s = t/T` (so the phase is `z = exp(-α_z s)`, the exact solution of eq. 1) and
//! `τ = 1/T`, each DoF obeys
//!
//! ```text
//! q̈ = τ² α_x β_x (G − q) + τ α_x (Ġ − q̇) + G̈ + τ² a f(z),   β_x = α_x / 4 (critical damping)
//! ```
//!
//! which is eq. 2 multiplied out (`x₁ = q`, `x₂ = q̇/τ`) for the fixed-goal formulation
//! ([`Formulation::FixedGoal`]: `G = g`, `Ġ = G̈ = 0`), and is eq. 6 of Mülling et al. 2013 for the
//! moving goal ([`Formulation::MovingGoal`]: `G(t)` is a quintic from `(x0, ẋ0, 0)` at `t = 0`
//! to `(g, ġ, 0)` at `t = T`, then `g + ġ (t − T)`). The integrated state is the physical
//! `(q, q̇)`, not the paper's `(x₁, x₂)`: for constant τ this is the same system, and when the
//! duration changes mid-run the velocity stays continuous (with `x₂` as state, `q̇ = τ x₂` would
//! jump by `Δτ x₂`).
//!
//! # Defaults ([`DmpConfig::new`])
//! - `α_x = 25`, `β_x = α_x/4 = 6.25`: critically damped, settles to 5·10⁻⁵ of a step in `T`.
//! - `α_z = ln 100 ≈ 4.605`: the phase is `z(T) = 0.01` at the end (paper: "z ≈ 0 at T").
//! - Bases: centres evenly spaced in *time*, `c_n = exp(-α_z n/(NB−1))`, `n = 0..NB−1`; widths
//!   from neighbour overlap: `h_n = −ln(overlap) / (c_n − c_{n+1})²`, so basis n has the value
//!   `overlap` (default 0.05; the midpoint value is `overlap^¼ ≈ 0.47`) at its later neighbour's centre; the last basis uses the distance to
//!   its earlier neighbour.
//! - Goal and amplitude changes are filtered with `α_g = α_x/2 = 12.5` (see [`transform`]).
//!
//! # Errors
//! Every fallible operation returns [`DmpError`] (configuration, meta-parameters, stepping) or
//! [`FitError`] (imitation); nothing panics on NaN, infinite or out-of-range input.

pub mod canonical;
pub mod fit;
pub mod forcing;
pub mod goal;
pub mod meta;
pub mod transform;

pub use canonical::Phase;
pub use fit::Fitter;
pub use forcing::Bases;
pub use meta::{Amplitude, MetaParams};
pub use transform::{Dmp, DmpState, Integrator};

use crate::Real;
use core::fmt;

/// Which transformation system runs: the paper's eq. 2 with a fixed goal, or the
/// goal-velocity variant (Kober et al. 2010) with the quintic moving goal of Mülling et al. 2013.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Formulation {
    /// Eq. 2: `G = g` constant. The goal velocity meta-parameter must be zero.
    #[default]
    FixedGoal,
    /// Mülling et al. 2013, eq. 6: the goal moves along a fifth-order polynomial in time from
    /// `(x0, ẋ0, 0)` at `t = 0` to `(g, ġ, 0)` at `t = T` (position, velocity, acceleration), and
    /// continues with constant velocity `ġ` after `T`; the system reaches `g` with velocity `ġ`
    /// at `T` (up to the forcing term's residual at `z(T)`).
    MovingGoal,
}

/// The constants of a DMP that are not meta-parameters (see the module docs for defaults).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DmpConfig<T> {
    /// Spring gain `α_x` of eq. 2 (dimensionless, per unit of normalized time `t/T`); `β_x` is
    /// always `α_x / 4` (critical damping).
    pub alpha_x: T,
    /// Phase decay `α_z` of eq. 1; `z(T) = exp(-α_z)`.
    pub alpha_z: T,
    /// Value, in (0, 1), of a basis function at its neighbour's centre; sets the widths `h_n`.
    pub basis_overlap: T,
    /// Rate `α_g` of the first-order filters through which mid-run goal and amplitude changes
    /// pass (`ġ_eff = τ α_g (g − g_eff)`); see [`transform`].
    pub alpha_g: T,
    /// Fixed goal (eq. 2) or moving goal (goal-velocity variant).
    pub formulation: Formulation,
}

impl<T: Real> DmpConfig<T> {
    /// The defaults listed in the module docs, with the given formulation.
    pub fn new(formulation: Formulation) -> Self {
        Self {
            alpha_x: T::from_f64(25.0),
            alpha_z: T::from_f64(core::f64::consts::LN_10 * 2.0),
            basis_overlap: T::from_f64(0.05),
            alpha_g: T::from_f64(12.5),
            formulation,
        }
    }

    /// `β_x = α_x / 4`.
    pub fn beta_x(&self) -> T {
        self.alpha_x / T::from_f64(4.0)
    }

    /// Checks that every constant is finite and in range (`α_x, α_z, α_g > 0`,
    /// `0 < overlap < 1`).
    pub fn validate(&self) -> Result<(), DmpError> {
        let pos = |v: T| v.is_finite() && v > T::ZERO;
        if !pos(self.alpha_x) || !pos(self.alpha_z) || !pos(self.alpha_g) {
            return Err(DmpError::InvalidConfig);
        }
        if !(self.basis_overlap.is_finite()
            && self.basis_overlap > T::ZERO
            && self.basis_overlap < T::ONE)
        {
            return Err(DmpError::InvalidConfig);
        }
        Ok(())
    }
}

impl<T: Real> Default for DmpConfig<T> {
    fn default() -> Self {
        Self::new(Formulation::FixedGoal)
    }
}

/// Errors of building, starting, changing and stepping a DMP.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum DmpError {
    /// A constant of [`DmpConfig`] is out of range, or `DOF == 0`, or `NB < 2`.
    InvalidConfig,
    /// An input (meta-parameter, weight, goal) is NaN or infinite.
    NonFinite,
    /// The duration `T` is not strictly positive, or so short that `1/T²` overflows.
    NonPositiveDuration,
    /// The integration step is not strictly positive and finite.
    NonPositiveStep,
    /// A non-zero goal velocity was given to the fixed-goal formulation (eq. 2 cannot reach a
    /// goal velocity; use [`Formulation::MovingGoal`]).
    GoalVelocityNeedsMovingGoal,
    /// The step produced a NaN or infinite state (step too large for the dynamics); the state
    /// was left as it was before the step.
    Diverged,
}

impl fmt::Display for DmpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = match self {
            Self::InvalidConfig => "invalid DMP configuration (gains, overlap, DOF or bases)",
            Self::NonFinite => "a DMP input is NaN or infinite",
            Self::NonPositiveDuration => "the DMP duration must be strictly positive",
            Self::NonPositiveStep => "the integration step must be strictly positive and finite",
            Self::GoalVelocityNeedsMovingGoal => {
                "a non-zero goal velocity needs the moving-goal formulation"
            }
            Self::Diverged => "the DMP state diverged (NaN or infinite); step rejected",
        };
        f.write_str(s)
    }
}

impl core::error::Error for DmpError {}

/// Errors of imitation fitting ([`Fitter`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum FitError {
    /// The configuration is invalid (see [`DmpError::InvalidConfig`]).
    InvalidConfig,
    /// The demonstration duration is not strictly positive and finite.
    NonPositiveDuration,
    /// A sample holds a NaN or infinite value; it was not used.
    NonFinite,
    /// A sample's time is not strictly after the previous one; it was not used.
    TimeNotIncreasing,
    /// A sample lies after the start plus the declared duration (by more than 0.1 %); it was not
    /// used.
    OutsideDuration,
    /// Fewer than two samples were fed.
    TooFewSamples,
    /// The samples do not span the declared duration (last minus first time differs from `T`
    /// by more than 1 %).
    DurationMismatch,
    /// The demonstration amplitude of this DoF (`g − x0` by default) is zero or tiny compared
    /// with the DoF's range of motion, so eq. 2's forcing term cannot be scaled by it: give an
    /// explicit amplitude ([`Amplitude::Explicit`]) for the demonstration and its executions.
    DegenerateAmplitude {
        /// The DoF index.
        dof: usize,
    },
    /// No sample weighted this basis enough to determine its weight (samples too sparse).
    UncoveredBasis {
        /// The basis index.
        basis: usize,
    },
}

impl fmt::Display for FitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidConfig => f.write_str("invalid DMP configuration"),
            Self::NonPositiveDuration => {
                f.write_str("the demonstration duration must be strictly positive")
            }
            Self::NonFinite => f.write_str("a demonstration sample is NaN or infinite"),
            Self::TimeNotIncreasing => f.write_str("demonstration times must strictly increase"),
            Self::OutsideDuration => {
                f.write_str("a demonstration sample lies beyond the declared duration")
            }
            Self::TooFewSamples => f.write_str("a demonstration needs at least two samples"),
            Self::DurationMismatch => {
                f.write_str("the demonstration does not span its declared duration")
            }
            Self::DegenerateAmplitude { dof } => write!(
                f,
                "DoF {dof}: demonstration amplitude g - x0 is (nearly) zero; give an explicit amplitude"
            ),
            Self::UncoveredBasis { basis } => {
                write!(f, "basis {basis} is not covered by the demonstration samples")
            }
        }
    }
}

impl core::error::Error for FitError {}

impl From<DmpError> for FitError {
    fn from(e: DmpError) -> Self {
        match e {
            DmpError::NonPositiveDuration => Self::NonPositiveDuration,
            DmpError::NonFinite => Self::NonFinite,
            _ => Self::InvalidConfig,
        }
    }
}

/// True when every element is finite.
#[inline]
pub(crate) fn all_finite<T: Real, const N: usize>(v: &[T; N]) -> bool {
    v.iter().all(|x| x.is_finite())
}
