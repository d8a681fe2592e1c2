//! The moving goal of the goal-velocity variant ([`super::Formulation::MovingGoal`]; Kober et al.
//! 2010, in the form of Mülling et al. 2013): per DoF a fifth-order polynomial in time from the
//! current goal position, velocity and acceleration to `(g, ġ, 0)` at the end of the movement
//! (`s = t/T = 1`), then a straight line with velocity `ġ` ("the tail").
//!
//! At the start the segment runs from `(x0, ẋ0, 0)`. A mid-run change of `g`, `ġ` or `T` before
//! the end re-plans the quintic over the remaining progress from the goal's current position,
//! velocity and acceleration, so the moving goal stays twice continuously differentiable and the
//! change causes no jump in the DMP's acceleration. After the end (progress within 10⁻⁶ of 1 or
//! beyond) there is no time left to re-plan over: a new `g` or `ġ` re-anchors the tail, which
//! acts like eq. 2's goal step (the acceleration jumps by `τ²α_xβ_x Δg + τα_x Δġ`).
//!
//! The polynomial is stored in the normalized variable `σ = (s − s₀)/(1 − s₀)` of the segment
//! that starts at progress `s₀`; `dσ/dt = τ/(1 − s₀)`.

use crate::Real;

/// The moving goal of every DoF: one quintic segment plus the constant-velocity tail.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GoalPlan<T, const DOF: usize> {
    /// Progress at which the quintic segment starts; the segment is unused if `>= 1`.
    seg_start: T,
    /// `p(σ) = Σ_k coef[d][k] σ^k` per DoF.
    coef: [[T; 6]; DOF],
    /// The tail is `anchor + ġ (s − tail_start)/τ`, used once the segment is over.
    anchor: [T; DOF],
    tail_start: T,
    goal_velocity: [T; DOF],
}

/// Position, velocity and acceleration of the moving goal of every DoF at one instant.
pub type GoalKinematics<T, const DOF: usize> = ([T; DOF], [T; DOF], [T; DOF]);

impl<T: Real, const DOF: usize> GoalPlan<T, DOF> {
    /// Progress beyond which no quintic is planned (the remaining time is too short).
    fn plan_limit() -> T {
        T::ONE - T::from_f64(1e-6)
    }

    /// Plans from the goal kinematics `(pos, vel, acc)` at progress `s_now` (physical units:
    /// position, per second, per second²) under `τ = 1/T` to `goal` with `goal_velocity` at
    /// `s = 1`. At or after the end, the tail is anchored at `tail_anchor` from `s_now`.
    pub fn new(
        s_now: T,
        tau: T,
        from: &GoalKinematics<T, DOF>,
        goal: &[T; DOF],
        goal_velocity: &[T; DOF],
        tail_anchor: &[T; DOF],
    ) -> Self {
        let (pos, vel, acc) = from;
        let mut plan = Self {
            seg_start: s_now,
            coef: [[T::ZERO; 6]; DOF],
            anchor: *goal,
            tail_start: T::ONE,
            goal_velocity: *goal_velocity,
        };
        if s_now >= Self::plan_limit() {
            plan.seg_start = T::ONE;
            plan.anchor = *tail_anchor;
            plan.tail_start = s_now;
            return plan;
        }
        // Remaining physical time R = (1 − s₀)/τ; boundary values in σ-units.
        let r = (T::ONE - s_now) / tau;
        let h = T::from_f64(0.5);
        for d in 0..DOF {
            let p0 = pos[d];
            let v0 = vel[d] * r;
            let a0 = acc[d] * r * r;
            let dp = goal[d] - p0;
            let v1 = goal_velocity[d] * r;
            let c = &mut plan.coef[d];
            c[0] = p0;
            c[1] = v0;
            c[2] = h * a0;
            c[3] = T::from_f64(10.0) * dp
                - T::from_f64(6.0) * v0
                - T::from_f64(4.0) * v1
                - T::from_f64(1.5) * a0;
            c[4] = T::from_f64(-15.0) * dp
                + T::from_f64(8.0) * v0
                + T::from_f64(7.0) * v1
                + T::from_f64(1.5) * a0;
            c[5] = T::from_f64(6.0) * dp - T::from_f64(3.0) * v0 - T::from_f64(3.0) * v1 - h * a0;
        }
        plan
    }

    /// The goal's position, velocity and acceleration at progress `s` under `τ = 1/T`.
    #[inline]
    pub fn eval(&self, s: T, tau: T) -> GoalKinematics<T, DOF> {
        let mut p = [T::ZERO; DOF];
        let mut v = [T::ZERO; DOF];
        let mut a = [T::ZERO; DOF];
        if s < T::ONE && self.seg_start < T::ONE {
            let span = T::ONE - self.seg_start;
            let sig = (s - self.seg_start) / span;
            let k = tau / span;
            let two = T::from_f64(2.0);
            let three = T::from_f64(3.0);
            let four = T::from_f64(4.0);
            let five = T::from_f64(5.0);
            for d in 0..DOF {
                let c = &self.coef[d];
                p[d] =
                    c[0] + sig * (c[1] + sig * (c[2] + sig * (c[3] + sig * (c[4] + sig * c[5]))));
                let dp = c[1]
                    + sig
                        * (two * c[2]
                            + sig * (three * c[3] + sig * (four * c[4] + sig * five * c[5])));
                let ddp = two * c[2]
                    + sig
                        * (T::from_f64(6.0) * c[3]
                            + sig * (T::from_f64(12.0) * c[4] + sig * T::from_f64(20.0) * c[5]));
                v[d] = k * dp;
                a[d] = k * k * ddp;
            }
        } else {
            let dt = (s - self.tail_start).max(T::ZERO) / tau;
            for d in 0..DOF {
                p[d] = self.anchor[d] + self.goal_velocity[d] * dt;
                v[d] = self.goal_velocity[d];
            }
        }
        (p, v, a)
    }

    /// The Hermite basis of the initial segment (from `(x0, ẋ0, 0)` at σ = 0 to `(g, ġ, 0)` at
    /// σ = 1): values, first and second σ-derivatives of the functions multiplying
    /// `[x0, ẋ0 T, g, ġ T]`. Used by the fitter to separate the demonstration's boundary values
    /// from its streamed sums.
    pub fn hermite(sig: T) -> [[T; 3]; 4] {
        let s = sig;
        let s2 = s * s;
        let s3 = s2 * s;
        let s4 = s3 * s;
        let s5 = s4 * s;
        let f = T::from_f64;
        // p = x0 (1 − 10s³ + 15s⁴ − 6s⁵) + V0 (s − 6s³ + 8s⁴ − 3s⁵)
        //   + g (10s³ − 15s⁴ + 6s⁵) + V1 (−4s³ + 7s⁴ − 3s⁵)
        let hp1 = [
            f(10.0) * s3 - f(15.0) * s4 + f(6.0) * s5,
            f(30.0) * s2 - f(60.0) * s3 + f(30.0) * s4,
            f(60.0) * s - f(180.0) * s2 + f(120.0) * s3,
        ];
        let hp0 = [T::ONE - hp1[0], -hp1[1], -hp1[2]];
        let hv0 = [
            s - f(6.0) * s3 + f(8.0) * s4 - f(3.0) * s5,
            T::ONE - f(18.0) * s2 + f(32.0) * s3 - f(15.0) * s4,
            f(-36.0) * s + f(96.0) * s2 - f(60.0) * s3,
        ];
        let hv1 = [
            f(-4.0) * s3 + f(7.0) * s4 - f(3.0) * s5,
            f(-12.0) * s2 + f(28.0) * s3 - f(15.0) * s4,
            f(-24.0) * s + f(84.0) * s2 - f(60.0) * s3,
        ];
        [hp0, hv0, hp1, hv1]
    }
}
