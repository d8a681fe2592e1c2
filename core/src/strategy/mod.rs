//! The strategy level of the ball-throwing game (paper sec. 3.4.2): the game's score MDP solved
//! by policy iteration, with transition probabilities computed from the behaviour level's
//! CrKR policies N(γ̄_b, σ²_b I).
//!
//! - [`quadrature`]: Gauss–Hermite and generalized Gauss–Laguerre rules (Golub–Welsch), the
//!   numerical integration behind the transition probabilities.
//! - [`transition`]: P^b_so = ∫ p^b(γ) p^o(γ) / Σ_k p^k(γ) dγ (sec. 3.4.2) for every behaviour b
//!   and outcome o, plus the miss outcome.
//! - [`mdp`]: the score MDP of sec. 3.4.1/3.4.2 (scores 0..10, bust, stand; aim-1, aim-2, aim-3,
//!   stand) and exact policy iteration on it.
//!
//! With a perfectly accurate thrower (every throw hits the target aimed at), the best play
//! reaches exactly 10 from any score:
//!
//! ```
//! use metaprim_core::strategy::mdp::{policy_iteration, Behaviour};
//! use metaprim_core::strategy::transition::TransitionMatrix;
//!
//! // Rows [hit 1, hit 2, hit 3, miss] for aiming at targets 1, 2, 3, padded with zeros to
//! // MAX_OUTCOMES entries.
//! let rows = [
//!     [1.0, 0.0, 0.0, 0.0, 0.0],
//!     [0.0, 1.0, 0.0, 0.0, 0.0],
//!     [0.0, 0.0, 1.0, 0.0, 0.0],
//! ];
//! let p = TransitionMatrix::from_rows(&rows, 1e-12)?;
//! let policy = policy_iteration(&p, 1.0)?;
//! assert_eq!(policy.behaviour(9), Some(Behaviour::Aim1));
//! assert_eq!(policy.behaviour(10), Some(Behaviour::Stand));
//! assert_eq!(policy.value(4), Some(10.0));
//! # Ok::<(), metaprim_core::strategy::StrategyError>(())
//! ```
//!
//! Everything is fixed-size and allocation-free, generic over [`Real`](crate::Real), so a board
//! can plan as well as learn. Bad input (NaN, non-positive variances, wrong lengths, a miss rate
//! outside [0, 1]) is a [`StrategyError`], never a panic.

pub mod mdp;
pub mod quadrature;
pub mod transition;

use core::fmt;

/// Why a strategy-level computation refused its input.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum StrategyError {
    /// A mean, variance, miss rate, probability or discount is NaN or infinite, or a result
    /// overflowed.
    NotFinite,
    /// A variance σ²_b is ≤ 0 (a degenerate policy has no density to integrate).
    NonPositiveVariance,
    /// A slice has the wrong length, the meta-parameter dimension is 0 or above
    /// [`MAX_META_DIM`](crate::crkr::MAX_META_DIM), or the number of behaviours is 0 or above
    /// [`transition::MAX_TARGETS`].
    DimensionMismatch,
    /// A quadrature order is 0 or above [`quadrature::MAX_ORDER`].
    BadOrder,
    /// A miss rate or transition probability lies outside [0, 1], a row of a transition matrix
    /// does not sum to 1 (within the tolerance the consumer states), or a discount lies outside
    /// (0, 1].
    BadProbability,
    /// An iterative step (the eigenvalue iteration of a quadrature rule, policy iteration) did not
    /// converge within its bound. Not expected for valid input; reported rather than looping.
    NoConvergence,
}

impl fmt::Display for StrategyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NotFinite => "value is NaN or infinite",
            Self::NonPositiveVariance => "variance must be > 0",
            Self::DimensionMismatch => "slice length or dimension out of range",
            Self::BadOrder => "quadrature order out of range",
            Self::BadProbability => "probability or discount outside its range",
            Self::NoConvergence => "iteration did not converge",
        })
    }
}

impl core::error::Error for StrategyError {}
