//! The transformation system (paper eq. 2) and its fixed-step integration: the learned primitive
//! [`Dmp`] (constants, bases and shape weights θ) and the state of one running movement
//! [`DmpState`].
//!
//! Each DoF follows (module [`super`] derives it from eq. 2)
//! `q̈ = τ² α_x β_x (G − q) + τ α_x (Ġ − q̇) + G̈ + τ² a f(z)`, with one phase for all DoF.
//!
//! # Stepping
//! [`Dmp::step`] advances by a fixed `dt` with explicit Euler or classical RK4 and leaves
//! `q, q̇, q̈` at the new time in the state. The phase is exact (see [`super::canonical`]). The
//! forcing term, the only costly part (one `exp` per nearby basis), is evaluated once per Euler
//! step and twice per RK4 step (the RK4 midpoint stages share a phase; the step's start reuses
//! the previous step's end, cached in the state). No allocation; usable in a 1 kHz loop (see
//! BENCHMARKS.md for the measured cost).
//!
//! # Changing meta-parameters while a movement runs
//! - **Goal** ([`Dmp::set_goal`]). In eq. 2 a goal step `Δg` makes the acceleration jump by
//!   `τ² α_x β_x Δg` (plus `τ² Δa f` through the default amplitude `a = g − x0`). This
//!   implementation avoids that jump: with [`Formulation::FixedGoal`] the goal used in eq. 2
//!   follows the commanded goal through the first-order filter `ġ_eff = τ α_g (g − g_eff)`
//!   (Ijspeert et al. 2013's goal filter; `g_eff = g` at the start, so an unchanged movement is
//!   exactly eq. 2); with [`Formulation::MovingGoal`] the quintic goal is re-planned from its
//!   current position, velocity and acceleration ([`super::goal`]). In both, the amplitude
//!   passes through the same filter, `ȧ_eff = τ α_g (a − a_eff)`. The acceleration therefore
//!   stays continuous; only the jerk changes. The filters are solved exactly over each step
//!   (`g_eff(t+h) = g + (g_eff(t) − g) e^{−τα_g h}`), cost nothing while settled, and snap to
//!   their target once the remaining offset is below `ε (1 + |target|)`.
//! - **Goal velocity** ([`Dmp::set_goal_velocity`], moving goal only): re-plans the quintic.
//! - **Duration** ([`Dmp::set_duration`]): the phase continues from its current value and τ
//!   changes; position and velocity are continuous, the acceleration changes by what eq. 2
//!   implies for the new τ (its terms scale with τ and τ²). The moving goal is re-planned so
//!   that it still reaches `(g, ġ)` at the (new) end.
//! - **Amplitude** ([`Dmp::set_amplitude`]): filtered as above.
//!
//! A [`DmpState`] belongs to the [`Dmp`] that began it: it caches that primitive's forcing term.

use super::goal::{GoalKinematics, GoalPlan};
use super::meta::{amplitude_of, validate_duration};
use super::{all_finite, Amplitude, Bases, DmpConfig, DmpError, Formulation, MetaParams, Phase};
use crate::Real;

/// The fixed-step integrator of [`Dmp::step`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Integrator {
    /// Explicit (forward) Euler: one forcing evaluation per step, first order.
    Euler,
    /// Classical fourth-order Runge-Kutta: two forcing evaluations per step.
    #[default]
    Rk4,
}

/// A learned discrete DMP with `DOF` degrees of freedom sharing one phase and `NB` bases per DoF:
/// the constants, the bases of eq. 4 and the shape weights θ of eq. 3 (stored basis-major,
/// `weights[n][d]`). It holds no movement state; see [`DmpState`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dmp<T, const DOF: usize, const NB: usize> {
    config: DmpConfig<T>,
    phase: Phase<T>,
    bases: Bases<T, NB>,
    weights: [[T; DOF]; NB],
}

/// The state of one running movement of a [`Dmp`]: progress, `q, q̇, q̈` per DoF, the current
/// meta-parameters and the filters/plan that make their changes smooth. Create it with
/// [`Dmp::begin`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DmpState<T, const DOF: usize> {
    progress: T,
    tau: T,
    elapsed_s: T,
    q: [T; DOF],
    qd: [T; DOF],
    qdd: [T; DOF],
    start: [T; DOF],
    goal: [T; DOF],
    goal_velocity: [T; DOF],
    amplitude: Amplitude<T, DOF>,
    amp_target: [T; DOF],
    goal_eff: [T; DOF],
    amp_eff: [T; DOF],
    plan: GoalPlan<T, DOF>,
    cache_progress: T,
    cache_forcing: [T; DOF],
}

impl<T: Real, const DOF: usize> DmpState<T, DOF> {
    /// Positions `q` (one per DoF) at the current time.
    pub fn position(&self) -> &[T; DOF] {
        &self.q
    }
    /// Velocities `q̇` at the current time (per second).
    pub fn velocity(&self) -> &[T; DOF] {
        &self.qd
    }
    /// Accelerations `q̈` at the current time (per second²), from eq. 2 at the current state.
    pub fn acceleration(&self) -> &[T; DOF] {
        &self.qdd
    }
    /// Progress `s = ∫τ dt` (equal to `t/T` at constant `T`; 1 at the end of the movement).
    pub fn progress(&self) -> T {
        self.progress
    }
    /// Seconds since [`Dmp::begin`].
    pub fn elapsed_s(&self) -> T {
        self.elapsed_s
    }
    /// The current duration `T = 1/τ` in seconds.
    pub fn duration_s(&self) -> T {
        T::ONE / self.tau
    }
    /// The commanded goal `g`.
    pub fn goal(&self) -> &[T; DOF] {
        &self.goal
    }
    /// The commanded goal velocity `ġ`.
    pub fn goal_velocity(&self) -> &[T; DOF] {
        &self.goal_velocity
    }
    /// True once the progress has reached 1 (`t ≥ T` at constant `T`).
    pub fn is_finished(&self) -> bool {
        self.progress >= T::ONE
    }
}

/// Integrated variables per DoF: position and velocity.
#[derive(Clone, Copy)]
struct Y<T, const DOF: usize> {
    q: [T; DOF],
    v: [T; DOF],
}

impl<T: Real, const DOF: usize> Y<T, DOF> {
    #[inline(always)]
    fn axpy(&self, h: T, d: &Y<T, DOF>) -> Self {
        let mut o = *self;
        for i in 0..DOF {
            o.q[i] += h * d.q[i];
            o.v[i] += h * d.v[i];
        }
        o
    }
}

/// The filtered goal and amplitude at one instant (module docs: first-order filters, solved
/// exactly: `g_eff(t + h) = g + (g_eff(t) − g) e^{−τ α_g h}`).
#[derive(Clone, Copy)]
struct Targets<T, const DOF: usize> {
    g: [T; DOF],
    a: [T; DOF],
}

/// Gains of eq. 2 under the current τ.
#[derive(Clone, Copy)]
struct Gains<T> {
    tau: T,
    spring: T, // τ² α_x β_x
    damp: T,   // τ α_x
    tau2: T,   // τ²
    filt: T,   // τ α_g
}

impl<T: Real, const DOF: usize, const NB: usize> Dmp<T, DOF, NB> {
    /// A DMP from its constants and shape weights (`weights[n][d]`: basis n, DoF d). Errors:
    /// invalid constants, `DOF == 0` or `NB < 2` ([`DmpError::InvalidConfig`]); non-finite
    /// weights ([`DmpError::NonFinite`]).
    pub fn from_weights(config: DmpConfig<T>, weights: [[T; DOF]; NB]) -> Result<Self, DmpError> {
        config.validate()?;
        if DOF == 0 {
            return Err(DmpError::InvalidConfig);
        }
        if !weights.iter().all(all_finite) {
            return Err(DmpError::NonFinite);
        }
        let phase = Phase::new(config.alpha_z);
        let bases = Bases::new(phase, config.basis_overlap)?;
        Ok(Self {
            config,
            phase,
            bases,
            weights,
        })
    }

    /// The constants.
    pub fn config(&self) -> &DmpConfig<T> {
        &self.config
    }
    /// The canonical system (eq. 1).
    pub fn phase(&self) -> &Phase<T> {
        &self.phase
    }
    /// The weighting functions (eq. 4).
    pub fn bases(&self) -> &Bases<T, NB> {
        &self.bases
    }
    /// The shape weights θ (`weights[n][d]`).
    pub fn weights(&self) -> &[[T; DOF]; NB] {
        &self.weights
    }
    /// Replaces the shape weights θ (e.g. after a policy-search update). Errors: non-finite.
    pub fn set_weights(&mut self, weights: [[T; DOF]; NB]) -> Result<(), DmpError> {
        if !weights.iter().all(all_finite) {
            return Err(DmpError::NonFinite);
        }
        self.weights = weights;
        Ok(())
    }
    /// The forcing term of eq. 3 per DoF at phase `z` (before the amplitude `a`).
    pub fn forcing(&self, z: T) -> [T; DOF] {
        self.bases.forcing(z, &self.weights)
    }

    fn gains(&self, tau: T) -> Gains<T> {
        let ax = self.config.alpha_x;
        Gains {
            tau,
            spring: tau * tau * ax * self.config.beta_x(),
            damp: tau * ax,
            tau2: tau * tau,
            filt: tau * self.config.alpha_g,
        }
    }

    /// Starts a movement with the given meta-parameters: `q = x0`, `q̇ = ẋ0`, progress 0.
    /// Errors: see [`MetaParams::validate`]; [`DmpError::Diverged`] if the initial acceleration
    /// overflows.
    pub fn begin(&self, meta: &MetaParams<T, DOF>) -> Result<DmpState<T, DOF>, DmpError> {
        meta.validate(self.config.formulation)?;
        let tau = T::ONE / meta.duration_s;
        let amp = meta.amplitude_vector();
        let zero = [T::ZERO; DOF];
        let plan = GoalPlan::new(
            T::ZERO,
            tau,
            &(meta.start, meta.start_velocity, zero),
            &meta.goal,
            &meta.goal_velocity,
            &meta.goal,
        );
        let mut st = DmpState {
            progress: T::ZERO,
            tau,
            elapsed_s: T::ZERO,
            q: meta.start,
            qd: meta.start_velocity,
            qdd: zero,
            start: meta.start,
            goal: meta.goal,
            goal_velocity: meta.goal_velocity,
            amplitude: meta.amplitude,
            amp_target: amp,
            goal_eff: meta.goal,
            amp_eff: amp,
            plan,
            cache_progress: T::ZERO,
            cache_forcing: self.forcing(T::ONE),
        };
        self.refresh(&mut st);
        if !all_finite(&st.qdd) {
            return Err(DmpError::Diverged);
        }
        Ok(st)
    }

    /// The forcing term at progress `s`, from the state's cache when it holds that phase.
    #[inline(always)]
    fn forcing_at(&self, st: &DmpState<T, DOF>, s: T) -> [T; DOF] {
        if st.cache_progress == s {
            st.cache_forcing
        } else {
            self.forcing(self.phase.z(s))
        }
    }

    /// Time derivatives of `(q, q̇)` at progress `s` with forcing `f` and filtered goal and
    /// amplitude `tg`.
    #[inline(always)]
    fn deriv(
        &self,
        st: &DmpState<T, DOF>,
        k: &Gains<T>,
        s: T,
        f: &[T; DOF],
        tg: &Targets<T, DOF>,
        y: &Y<T, DOF>,
    ) -> Y<T, DOF> {
        let mut out = Y {
            q: y.v,
            v: [T::ZERO; DOF],
        };
        match self.config.formulation {
            Formulation::FixedGoal => {
                for d in 0..DOF {
                    out.v[d] =
                        k.spring * (tg.g[d] - y.q[d]) - k.damp * y.v[d] + k.tau2 * tg.a[d] * f[d];
                }
            }
            Formulation::MovingGoal => {
                let (gp, gv, ga) = st.plan.eval(s, k.tau);
                for d in 0..DOF {
                    out.v[d] = k.spring * (gp[d] - y.q[d])
                        + k.damp * (gv[d] - y.v[d])
                        + ga[d]
                        + k.tau2 * tg.a[d] * f[d];
                }
            }
        }
        out
    }

    /// The filtered goal and amplitude `h` seconds after the state's time.
    #[inline(always)]
    fn targets_after(&self, st: &DmpState<T, DOF>, rho: T) -> Targets<T, DOF> {
        let mut t = Targets {
            g: st.goal_eff,
            a: st.amp_eff,
        };
        for d in 0..DOF {
            t.g[d] = st.goal[d] + (st.goal_eff[d] - st.goal[d]) * rho;
            t.a[d] = st.amp_target[d] + (st.amp_eff[d] - st.amp_target[d]) * rho;
        }
        t
    }

    /// Recomputes `q̈` at the current state (after a meta-parameter change).
    fn refresh(&self, st: &mut DmpState<T, DOF>) {
        let k = self.gains(st.tau);
        let s = st.progress;
        let f = self.forcing_at(st, s);
        st.cache_progress = s;
        st.cache_forcing = f;
        let y = Y { q: st.q, v: st.qd };
        let tg = Targets {
            g: st.goal_eff,
            a: st.amp_eff,
        };
        st.qdd = self.deriv(st, &k, s, &f, &tg, &y).v;
    }

    /// Advances the movement by `dt_s` seconds with the given integrator; afterwards the state
    /// holds `q, q̇, q̈` at the new time. Errors: `dt_s` not positive and finite
    /// ([`DmpError::NonPositiveStep`]); a non-finite result ([`DmpError::Diverged`], the state is
    /// left unchanged).
    pub fn step(
        &self,
        st: &mut DmpState<T, DOF>,
        dt_s: T,
        integrator: Integrator,
    ) -> Result<(), DmpError> {
        if !(dt_s.is_finite() && dt_s > T::ZERO) {
            return Err(DmpError::NonPositiveStep);
        }
        let k = self.gains(st.tau);
        let s0 = st.progress;
        let f0 = self.forcing_at(st, s0);
        let y0 = Y { q: st.q, v: st.qd };
        let t0 = Targets {
            g: st.goal_eff,
            a: st.amp_eff,
        };
        // The goal/amplitude filters are idle (exactly settled) unless a change is in progress.
        let settled = st.amp_eff == st.amp_target
            && (self.config.formulation == Formulation::MovingGoal || st.goal_eff == st.goal);
        let h = dt_s;
        let s1 = s0 + st.tau * h;
        let (y1, f1, t1) = match integrator {
            Integrator::Euler => {
                let d = self.deriv(st, &k, s0, &f0, &t0, &y0);
                let t1 = if settled {
                    t0
                } else {
                    self.targets_after(st, (-k.filt * h).exp())
                };
                (y0.axpy(h, &d), self.forcing(self.phase.z(s1)), t1)
            }
            Integrator::Rk4 => {
                let half = T::from_f64(0.5) * h;
                let (tm, t1) = if settled {
                    (t0, t0)
                } else {
                    let rho = (-k.filt * half).exp();
                    (
                        self.targets_after(st, rho),
                        self.targets_after(st, rho * rho),
                    )
                };
                let sm = s0 + st.tau * half;
                let fm = self.forcing(self.phase.z(sm));
                let k1 = self.deriv(st, &k, s0, &f0, &t0, &y0);
                let k2 = self.deriv(st, &k, sm, &fm, &tm, &y0.axpy(half, &k1));
                let k3 = self.deriv(st, &k, sm, &fm, &tm, &y0.axpy(half, &k2));
                let f1 = self.forcing(self.phase.z(s1));
                let k4 = self.deriv(st, &k, s1, &f1, &t1, &y0.axpy(h, &k3));
                let sixth = h / T::from_f64(6.0);
                let two = T::from_f64(2.0);
                let mut y1 = y0;
                for d in 0..DOF {
                    y1.q[d] += sixth * (k1.q[d] + two * (k2.q[d] + k3.q[d]) + k4.q[d]);
                    y1.v[d] += sixth * (k1.v[d] + two * (k2.v[d] + k3.v[d]) + k4.v[d]);
                }
                (y1, f1, t1)
            }
        };
        let acc = self.deriv(st, &k, s1, &f1, &t1, &y1).v;
        let mut check = T::ZERO;
        for d in 0..DOF {
            check += y1.q[d] * T::ZERO + y1.v[d] * T::ZERO + acc[d] * T::ZERO;
        }
        if !check.is_finite() {
            return Err(DmpError::Diverged);
        }
        st.q = y1.q;
        st.qd = y1.v;
        st.qdd = acc;
        if !settled {
            // Snap a filter to its target once the remaining offset is below rounding.
            for d in 0..DOF {
                let snap = |x: T, target: T| {
                    if (x - target).abs() <= T::EPSILON * (T::ONE + target.abs()) {
                        target
                    } else {
                        x
                    }
                };
                st.goal_eff[d] = snap(t1.g[d], st.goal[d]);
                st.amp_eff[d] = snap(t1.a[d], st.amp_target[d]);
            }
        }
        st.progress = s1;
        st.elapsed_s += h;
        st.cache_progress = s1;
        st.cache_forcing = f1;
        Ok(())
    }

    /// The moving goal's kinematics at the state's current progress.
    fn goal_now(&self, st: &DmpState<T, DOF>) -> GoalKinematics<T, DOF> {
        st.plan.eval(st.progress, st.tau)
    }

    /// Changes the goal `g` while the movement runs (see the module docs for how the change is
    /// made smooth). Errors: non-finite goal.
    pub fn set_goal(&self, st: &mut DmpState<T, DOF>, goal: &[T; DOF]) -> Result<(), DmpError> {
        if !all_finite(goal) {
            return Err(DmpError::NonFinite);
        }
        if self.config.formulation == Formulation::MovingGoal {
            let now = self.goal_now(st);
            st.plan = GoalPlan::new(st.progress, st.tau, &now, goal, &st.goal_velocity, goal);
            st.goal_eff = *goal;
        }
        st.goal = *goal;
        self.update_amplitude(st)?;
        self.refresh(st);
        Ok(())
    }

    /// Changes the goal velocity `ġ` while the movement runs (moving goal only; a zero goal
    /// velocity is accepted by both formulations). Errors: non-finite
    /// ([`DmpError::NonFinite`]); non-zero with the fixed goal
    /// ([`DmpError::GoalVelocityNeedsMovingGoal`]).
    pub fn set_goal_velocity(
        &self,
        st: &mut DmpState<T, DOF>,
        goal_velocity: &[T; DOF],
    ) -> Result<(), DmpError> {
        if !all_finite(goal_velocity) {
            return Err(DmpError::NonFinite);
        }
        match self.config.formulation {
            Formulation::FixedGoal => {
                if goal_velocity.iter().any(|v| *v != T::ZERO) {
                    return Err(DmpError::GoalVelocityNeedsMovingGoal);
                }
            }
            Formulation::MovingGoal => {
                let now = self.goal_now(st);
                st.plan = GoalPlan::new(st.progress, st.tau, &now, &st.goal, goal_velocity, &now.0);
            }
        }
        st.goal_velocity = *goal_velocity;
        self.refresh(st);
        Ok(())
    }

    /// Changes the duration `T` while the movement runs: the phase continues, τ = 1/T changes.
    /// Errors: see [`MetaParams::validate`] for `T`.
    pub fn set_duration(&self, st: &mut DmpState<T, DOF>, duration_s: T) -> Result<(), DmpError> {
        validate_duration(duration_s)?;
        let tau = T::ONE / duration_s;
        if self.config.formulation == Formulation::MovingGoal {
            let now = self.goal_now(st);
            st.plan = GoalPlan::new(st.progress, tau, &now, &st.goal, &st.goal_velocity, &now.0);
        }
        st.tau = tau;
        self.refresh(st);
        Ok(())
    }

    /// Changes the amplitude rule or values while the movement runs (filtered, see the module
    /// docs). Errors: non-finite amplitude.
    pub fn set_amplitude(
        &self,
        st: &mut DmpState<T, DOF>,
        amplitude: Amplitude<T, DOF>,
    ) -> Result<(), DmpError> {
        let old = st.amplitude;
        st.amplitude = amplitude;
        if let Err(e) = self.update_amplitude(st) {
            st.amplitude = old;
            return Err(e);
        }
        self.refresh(st);
        Ok(())
    }

    fn update_amplitude(&self, st: &mut DmpState<T, DOF>) -> Result<(), DmpError> {
        let a = amplitude_of(&st.amplitude, &st.goal, &st.start);
        if !all_finite(&a) {
            return Err(DmpError::NonFinite);
        }
        st.amp_target = a;
        Ok(())
    }
}
