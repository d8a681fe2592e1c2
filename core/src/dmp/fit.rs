//! Imitation learning (paper section 2.1: eq. 2 is linear in θ): fit the shape weights θ from one
//! demonstrated trajectory by per-basis locally weighted regression (Schaal et al. 2007), one
//! sample at a time, with no allocation, so a board can fit while the demonstration streams in.
//!
//! For each sample at progress `s = (t − t₀)/T` (phase `z = exp(-α_z s)`), eq. 2 solved for the
//! forcing term gives the target
//!
//! ```text
//! a f_target = q̈/τ² + α_x β_x q + α_x q̇/τ − (τ² α_x β_x G + τ α_x Ġ + G̈)/τ²
//! ```
//!
//! and each basis n gets `θ_n = Σ w_n z f_target / Σ w_n z²` with the *unnormalized* Gaussian
//! `w_n = exp(-h_n (z − c_n)²)` as the regression weight (eq. 3 without the normalization; the
//! usual LWR choice). The goal term is linear in the boundary values `(x0, ẋ0 T, g, ġ T)`
//! (fixed goal: `G = g`; moving goal: `G` is the quintic of [`super::goal`], a Hermite
//! combination of them), so the fitter keeps per basis `Σ w z u_d`, `Σ w z G_k(s)` for the four
//! boundary terms, and `Σ w z²`, and inserts `g` and `ġ` (the last sample's position and
//! velocity) only in [`Fitter::finish`]. Only the duration `T` must be known up front (it fixes
//! the phase of each sample).
//!
//! Assumptions: samples evenly spaced in time (each sample weighs the same), times strictly
//! increasing, spanning `[t₀, t₀ + T]`; with [`Formulation::FixedGoal`] the demonstration should
//! end at rest (a final velocity cannot be reproduced by eq. 2 — use the moving goal). Memory:
//! `NB (DOF + 5) + 6 DOF + 8` scalars plus the bases.

use super::goal::GoalPlan;
use super::meta::{amplitude_of, validate_duration};
use super::{
    all_finite, Amplitude, Bases, Dmp, DmpConfig, FitError, Formulation, MetaParams, Phase,
};
use crate::Real;

/// Streaming per-basis locally weighted regression of a DMP's shape weights θ from one
/// demonstration. Feed samples with [`Fitter::feed`], then call [`Fitter::finish`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fitter<T, const DOF: usize, const NB: usize> {
    config: DmpConfig<T>,
    phase: Phase<T>,
    bases: Bases<T, NB>,
    duration_s: T,
    tau: T,
    count: usize,
    t0: T,
    t_last: T,
    x0: [T; DOF],
    xd0: [T; DOF],
    q_last: [T; DOF],
    qd_last: [T; DOF],
    q_min: [T; DOF],
    q_max: [T; DOF],
    /// `Σ w_n z u_d`.
    su: [[T; DOF]; NB],
    /// `Σ w_n z G_k(s)` for the boundary terms `[x0, ẋ0 T, g, ġ T]`.
    sg: [[T; 4]; NB],
    /// `Σ w_n z²`.
    szz: [T; NB],
}

impl<T: Real, const DOF: usize, const NB: usize> Fitter<T, DOF, NB> {
    /// A fitter for a demonstration lasting `duration_s` seconds, for a DMP with `config`.
    /// Errors: invalid configuration, `DOF == 0` or `NB < 2`; non-positive duration.
    pub fn new(config: DmpConfig<T>, duration_s: T) -> Result<Self, FitError> {
        config.validate()?;
        validate_duration(duration_s)?;
        if DOF == 0 {
            return Err(FitError::InvalidConfig);
        }
        let phase = Phase::new(config.alpha_z);
        let bases = Bases::new(phase, config.basis_overlap)?;
        let z = [T::ZERO; DOF];
        Ok(Self {
            config,
            phase,
            bases,
            duration_s,
            tau: T::ONE / duration_s,
            count: 0,
            t0: T::ZERO,
            t_last: T::ZERO,
            x0: z,
            xd0: z,
            q_last: z,
            qd_last: z,
            q_min: z,
            q_max: z,
            su: [[T::ZERO; DOF]; NB],
            sg: [[T::ZERO; 4]; NB],
            szz: [T::ZERO; NB],
        })
    }

    /// Number of samples accepted so far.
    pub fn samples(&self) -> usize {
        self.count
    }

    /// Forgets all samples (keeps configuration and duration).
    pub fn reset(&mut self) {
        if let Ok(f) = Self::new(self.config, self.duration_s) {
            *self = f;
        }
    }

    /// Adds one demonstration sample: time `t_s` (seconds, any origin; the first sample's time
    /// is the start), positions `q`, velocities `qd` (per second) and accelerations `qdd` (per
    /// second²) of every DoF. A rejected sample leaves the fitter unchanged. Errors: non-finite
    /// values, time not after the previous sample's, time beyond start + T (+0.1 %).
    pub fn feed(
        &mut self,
        t_s: T,
        q: &[T; DOF],
        qd: &[T; DOF],
        qdd: &[T; DOF],
    ) -> Result<(), FitError> {
        if !(t_s.is_finite() && all_finite(q) && all_finite(qd) && all_finite(qdd)) {
            return Err(FitError::NonFinite);
        }
        let t0 = if self.count == 0 {
            t_s
        } else {
            if t_s <= self.t_last {
                return Err(FitError::TimeNotIncreasing);
            }
            self.t0
        };
        let s = (t_s - t0) / self.duration_s;
        if s > T::ONE + T::from_f64(1e-3) {
            return Err(FitError::OutsideDuration);
        }
        let ax = self.config.alpha_x;
        let ab = ax * self.config.beta_x();
        let tau = self.tau;
        let mut u = [T::ZERO; DOF];
        for d in 0..DOF {
            u[d] = qdd[d] / (tau * tau) + ab * q[d] + ax * qd[d] / tau;
        }
        if !all_finite(&u) {
            return Err(FitError::NonFinite);
        }
        let gk = self.goal_terms(s);
        let z = self.phase.z(s);
        let w = self.bases.gaussians(z);
        for n in 0..NB {
            let wz = w[n] * z;
            for d in 0..DOF {
                self.su[n][d] += wz * u[d];
            }
            for k in 0..4 {
                self.sg[n][k] += wz * gk[k];
            }
            self.szz[n] += wz * z;
        }
        if self.count == 0 {
            self.t0 = t_s;
            self.x0 = *q;
            self.xd0 = *qd;
            self.q_min = *q;
            self.q_max = *q;
        }
        for d in 0..DOF {
            self.q_min[d] = self.q_min[d].min(q[d]);
            self.q_max[d] = self.q_max[d].max(q[d]);
        }
        self.t_last = t_s;
        self.q_last = *q;
        self.qd_last = *qd;
        self.count += 1;
        Ok(())
    }

    /// `G_k(s)`: the goal term `(τ²α_xβ_x G + τα_x Ġ + G̈)/τ²` is `Σ_k B_k G_k(s)` with
    /// `B = [x0, ẋ0 T, g, ġ T]`.
    fn goal_terms(&self, s: T) -> [T; 4] {
        let ax = self.config.alpha_x;
        let ab = ax * self.config.beta_x();
        match self.config.formulation {
            Formulation::FixedGoal => [T::ZERO, T::ZERO, ab, T::ZERO],
            Formulation::MovingGoal => {
                if s <= T::ONE {
                    let h = GoalPlan::<T, 1>::hermite(s);
                    let mut g = [T::ZERO; 4];
                    for k in 0..4 {
                        g[k] = ab * h[k][0] + ax * h[k][1] + h[k][2];
                    }
                    g
                } else {
                    // The tail G = g + ġ T (s − 1).
                    [T::ZERO, T::ZERO, ab, ab * (s - T::ONE) + ax]
                }
            }
        }
    }

    /// Finishes the fit with the default amplitude `a = g − x0`; see [`Fitter::finish_with`].
    pub fn finish(&self) -> Result<(Dmp<T, DOF, NB>, MetaParams<T, DOF>), FitError> {
        self.finish_with(Amplitude::GoalMinusStart)
    }

    /// Solves the per-basis regressions and returns the DMP and the demonstration's
    /// meta-parameters (`x0`, `ẋ0` from the first sample; `g`, and for the moving goal `ġ`, from
    /// the last; the declared `T`; the given amplitude rule), with which the DMP reproduces the
    /// demonstration. The fitter is unchanged and may take more samples. Errors: fewer than two
    /// samples; samples not spanning `T` (±1 %); a DoF that moves but whose amplitude is
    /// (nearly) zero; a basis no sample covers; non-finite results.
    pub fn finish_with(
        &self,
        amplitude: Amplitude<T, DOF>,
    ) -> Result<(Dmp<T, DOF, NB>, MetaParams<T, DOF>), FitError> {
        if self.count < 2 {
            return Err(FitError::TooFewSamples);
        }
        let span = self.t_last - self.t0;
        if (span - self.duration_s).abs() > T::from_f64(0.01) * self.duration_s {
            return Err(FitError::DurationMismatch);
        }
        let moving = self.config.formulation == Formulation::MovingGoal;
        let goal = self.q_last;
        let goal_velocity = if moving { self.qd_last } else { [T::ZERO; DOF] };
        let a = amplitude_of(&amplitude, &goal, &self.x0);
        if !all_finite(&a) {
            return Err(FitError::NonFinite);
        }
        let mut active = [true; DOF];
        for d in 0..DOF {
            let range = self.q_max[d] - self.q_min[d];
            let scale = T::ONE + self.q_max[d].abs().max(self.q_min[d].abs());
            if range <= T::from_f64(16.0) * T::EPSILON * scale {
                active[d] = false; // the DoF does not move: θ = 0 reproduces it
            } else if a[d].abs() <= T::from_f64(1e-6) * range {
                return Err(FitError::DegenerateAmplitude { dof: d });
            }
        }
        let smax = self.szz.iter().fold(T::ZERO, |m, v| m.max(*v));
        let t = self.duration_s;
        let mut theta = [[T::ZERO; DOF]; NB];
        for n in 0..NB {
            let covered = self.szz[n] > T::from_f64(1e-10) * smax;
            if !covered {
                return Err(FitError::UncoveredBasis { basis: n });
            }
            for d in 0..DOF {
                if !active[d] {
                    continue;
                }
                let b = [self.x0[d], self.xd0[d] * t, goal[d], goal_velocity[d] * t];
                let mut num = self.su[n][d];
                for k in 0..4 {
                    num -= b[k] * self.sg[n][k];
                }
                theta[n][d] = num / (a[d] * self.szz[n]);
            }
        }
        let dmp = Dmp::from_weights(self.config, theta)?;
        let meta = MetaParams {
            start: self.x0,
            start_velocity: self.xd0,
            goal,
            goal_velocity,
            amplitude,
            duration_s: self.duration_s,
        };
        Ok((dmp, meta))
    }
}
