//! The six meta-parameters of a DMP (paper Appendix A): initial position `x0`, initial velocity
//! `ẋ0`, goal `g`, goal velocity `ġ`, amplitude `a` (the diagonal of `A` in eq. 2) and duration
//! `T`. These are what Cost-regularized Kernel Regression adapts to a new situation.

use super::{all_finite, DmpError, Formulation};
use crate::Real;

/// The amplitude `a` of eq. 2 (`A = diag(a)`), which scales the forcing term per DoF.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Amplitude<T, const DOF: usize> {
    /// Schaal et al. 2007's choice `a = g − x0` (linear scaling of the shape with the movement's
    /// extent), used for both formulations (in the moving-goal variant `g − x0` is the total
    /// displacement of the moving goal). Follows mid-run goal changes.
    GoalMinusStart,
    /// A fixed amplitude per DoF (for DoFs whose demonstration ends where it started, and for
    /// task-specific choices such as Park et al. 2008's).
    Explicit([T; DOF]),
}

/// The six meta-parameters of Appendix A, per DoF where they are vectors (units: those of the
/// joint positions, per second for velocities, seconds for the duration).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetaParams<T, const DOF: usize> {
    /// Initial position `x0` (`x₁⁰`).
    pub start: [T; DOF],
    /// Initial velocity `ẋ0` (physical, `q̇(0)`; the paper's `x₂⁰` is `ẋ0 / τ`).
    pub start_velocity: [T; DOF],
    /// Goal `g`.
    pub goal: [T; DOF],
    /// Goal velocity `ġ` (physical, reached at `T`); must be zero for
    /// [`Formulation::FixedGoal`].
    pub goal_velocity: [T; DOF],
    /// Amplitude `a`.
    pub amplitude: Amplitude<T, DOF>,
    /// Duration `T` in seconds (`τ = 1/T`).
    pub duration_s: T,
}

impl<T: Real, const DOF: usize> MetaParams<T, DOF> {
    /// A rest-to-rest movement from `start` to `goal` in `duration_s` with the default amplitude
    /// `g − x0`.
    pub fn new(start: [T; DOF], goal: [T; DOF], duration_s: T) -> Self {
        Self {
            start,
            start_velocity: [T::ZERO; DOF],
            goal,
            goal_velocity: [T::ZERO; DOF],
            amplitude: Amplitude::GoalMinusStart,
            duration_s,
        }
    }

    /// The amplitude vector `a` these meta-parameters imply.
    pub fn amplitude_vector(&self) -> [T; DOF] {
        amplitude_of(&self.amplitude, &self.goal, &self.start)
    }

    /// Checks the meta-parameters for `formulation`: everything finite, `T > 0` with finite
    /// `1/T`, and `ġ = 0` for the fixed-goal formulation.
    pub fn validate(&self, formulation: Formulation) -> Result<(), DmpError> {
        if !(all_finite(&self.start)
            && all_finite(&self.start_velocity)
            && all_finite(&self.goal)
            && all_finite(&self.goal_velocity)
            && all_finite(&self.amplitude_vector())
            && !self.duration_s.is_nan())
        {
            return Err(DmpError::NonFinite);
        }
        validate_duration(self.duration_s)?;
        if formulation == Formulation::FixedGoal && self.goal_velocity.iter().any(|v| *v != T::ZERO)
        {
            return Err(DmpError::GoalVelocityNeedsMovingGoal);
        }
        Ok(())
    }
}

/// `a` for an amplitude rule, goal and start.
pub(crate) fn amplitude_of<T: Real, const DOF: usize>(
    rule: &Amplitude<T, DOF>,
    goal: &[T; DOF],
    start: &[T; DOF],
) -> [T; DOF] {
    match rule {
        Amplitude::GoalMinusStart => {
            let mut a = [T::ZERO; DOF];
            for d in 0..DOF {
                a[d] = goal[d] - start[d];
            }
            a
        }
        Amplitude::Explicit(a) => *a,
    }
}

/// `T` must be finite ([`DmpError::NonFinite`]), strictly positive and not so short that `τ² = 1/T²`
/// overflows ([`DmpError::NonPositiveDuration`]).
pub(crate) fn validate_duration<T: Real>(duration_s: T) -> Result<(), DmpError> {
    if !duration_s.is_finite() {
        return Err(DmpError::NonFinite);
    }
    let tau = T::ONE / duration_s;
    if !(duration_s > T::ZERO && (tau * tau).is_finite()) {
        return Err(DmpError::NonPositiveDuration);
    }
    Ok(())
}
