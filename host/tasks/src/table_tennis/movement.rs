//! The stroke: three joint-space DMPs (paper sec. 3.3: swing back, hit, return), the 15 hitting
//! meta-parameters and their clamp, and the 1 kHz execution on the WAM with its limits.
//!
//! # Phases (times relative to the ball's net crossing, see [`super::serve`])
//! 1. **Swing back** from the rest posture [`Q_REST`] to the swing-back posture, starting when
//!    the ball is launched (paper: "starts to swing back when the ball is launched"), in
//!    [`SWING_DURATION_S`]; fixed goal (eq. 2). Afterwards it holds there.
//! 2. **Hit**, the goal-velocity variant ([`Formulation::MovingGoal`], Kober et al. 2010 in
//!    Mülling et al. 2013's form): from the reference's position and velocity at the
//!    transition to the meta-parameters' joint positions `g` with joint velocities `ġ`, reached
//!    at the hitting instant `t_hit`. The transition is at `t_hit − T_h` with the hitting
//!    duration [`HIT_DURATION_S`] `T_h` (no earlier than the launch), so the meta-parameter
//!    `t_hit` is both the hitting instant of the paper's cost and what "controls when the swing
//!    back phase is transitioning to the hitting phase" (paper sec. 3.3).
//! 3. **Return** to [`Q_REST`] in [`RETURN_DURATION_S`] from the state at `t_hit`; fixed goal.
//!
//! All three use the default DMP constants of `metaprim_core::dmp` with [`NB`] = 25 bases per
//! joint and the amplitude `a = 1` per joint ([`Amplitude::Explicit`]; a choice: the default
//! `a = g − x0` would rescale the demonstrated shape by the distance to a goal the learner
//! moves freely, and is degenerate for joints that hardly move). The shape weights come from
//! imitation with the core's [`Fitter`] ([`fit_primitive`]; the demonstrations are in
//! [`super::demo`]).
//!
//! # Execution with the robot's limits
//! The DMP chain is the *reference*; it is integrated by RK4 with steps of at most
//! [`STEP_S`] = 1 ms, split exactly at the phase boundaries. The joints follow the reference
//! as an ideal tracking controller would, except that each step moves a joint by at most its
//! velocity limit times the step and never past its position limits (both from
//! [`metaprim_robots::BARRETT_WAM`]). The meta-parameters are clamped before the stroke starts
//! ([`clamp_meta`]): `g` to the position limits, `ġ` to the velocity limits, `t_hit` to
//! [`T_HIT_RANGE_S`].

use super::robot::{position_limits, velocity_limits, DOF};
use super::TtError;
use metaprim_core::dmp::{
    Amplitude, Dmp, DmpConfig, DmpState, Fitter, Formulation, Integrator, MetaParams,
};

/// Bases per joint of each DMP.
pub const NB: usize = 25;
/// A joint-space DMP of the WAM.
pub type JointDmp = Dmp<f64, DOF, NB>;
/// Largest integration step of the stroke (and of the ball in an episode), s: 1 kHz.
pub const STEP_S: f64 = 1e-3;
/// Duration of the swing back, s (a choice: a quick wind-up that ends before the earliest
/// transition).
pub const SWING_DURATION_S: f64 = 0.30;
/// Duration `T_h` of the hitting DMP, s (a choice, about a human forehand's forward swing).
pub const HIT_DURATION_S: f64 = 0.30;
/// Duration of the return to rest, s (a choice).
pub const RETURN_DURATION_S: f64 = 0.60;
/// Range of the meta-parameter `t_hit`, s after the net crossing: a little wider than the
/// 0.2-0.8 s in which the served balls reach the hitting plane (serve.rs's test).
pub const T_HIT_RANGE_S: (f64, f64) = (0.15, 0.90);
/// Number of meta-parameters: `g` (7), `ġ` (7), `t_hit`.
pub const META_DIM: usize = 2 * DOF + 1;

/// The rest posture, rad (a choice: within 0.22 rad per joint of the nominal forehand
/// [`super::demo::Q_NOMINAL`], with the upper arm more upright (J2 −0.21 rad) and the elbow
/// more bent (J4 +0.21 rad)).
pub const Q_REST: [f64; DOF] = [-0.40, 0.55, -0.20, 2.20, -1.85, -0.20, -2.00];

/// The 15 hitting meta-parameters of paper sec. 3.3.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HitMeta {
    /// Joint positions `g` at the hitting instant, rad.
    pub goal: [f64; DOF],
    /// Joint velocities `ġ` at the hitting instant, rad/s.
    pub goal_velocity: [f64; DOF],
    /// The hitting instant, s after the ball's net crossing.
    pub t_hit_s: f64,
}

impl HitMeta {
    /// The layout of the learner's vector: `[g (7), ġ (7), t_hit]`.
    pub fn to_array(&self) -> [f64; META_DIM] {
        let mut a = [0.0; META_DIM];
        a[..DOF].copy_from_slice(&self.goal);
        a[DOF..2 * DOF].copy_from_slice(&self.goal_velocity);
        a[2 * DOF] = self.t_hit_s;
        a
    }

    /// From the learner's vector, unclamped. Errors: wrong length; NaN or infinite values.
    pub fn from_slice(meta: &[f64]) -> Result<Self, TtError> {
        if meta.len() != META_DIM {
            return Err(TtError::WrongLength {
                expected: META_DIM,
                got: meta.len(),
            });
        }
        if !meta.iter().all(|v| v.is_finite()) {
            return Err(TtError::NotFinite);
        }
        Ok(Self {
            goal: core::array::from_fn(|i| meta[i]),
            goal_velocity: core::array::from_fn(|i| meta[DOF + i]),
            t_hit_s: meta[2 * DOF],
        })
    }
}

/// Per meta-parameter `(low, high)`: the WAM's joint position limits for `g`, its velocity
/// limits for `ġ`, [`T_HIT_RANGE_S`] for `t_hit`.
pub fn meta_limits() -> [(f64, f64); META_DIM] {
    let (lo, hi) = position_limits();
    let v = velocity_limits();
    core::array::from_fn(|i| {
        if i < DOF {
            (lo[i], hi[i])
        } else if i < 2 * DOF {
            (-v[i - DOF], v[i - DOF])
        } else {
            T_HIT_RANGE_S
        }
    })
}

/// Clamps meta-parameters to [`meta_limits`]: the clamped vector and whether anything changed.
/// Errors: wrong length; NaN or infinite values (never silently replaced).
pub fn clamp_meta(meta: &[f64]) -> Result<([f64; META_DIM], bool), TtError> {
    let m = HitMeta::from_slice(meta)?.to_array();
    let lim = meta_limits();
    let mut out = m;
    let mut changed = false;
    for i in 0..META_DIM {
        out[i] = m[i].clamp(lim[i].0, lim[i].1);
        changed |= out[i] != m[i];
    }
    Ok((out, changed))
}

/// One demonstration sample: time (s), joint positions (rad), velocities (rad/s) and
/// accelerations (rad/s²).
pub type JointSample = (f64, [f64; DOF], [f64; DOF], [f64; DOF]);

/// The DMP constants of a phase.
pub fn config(formulation: Formulation) -> DmpConfig<f64> {
    DmpConfig::new(formulation)
}

/// Fits a DMP to a demonstrated phase by imitation (the core's [`Fitter`]): `samples` are
/// `(t, q, q̇, q̈)` evenly spaced over `duration_s`. Returns the DMP and the demonstration's
/// meta-parameters (amplitude 1 per joint, module docs).
pub fn fit_primitive(
    formulation: Formulation,
    duration_s: f64,
    samples: impl IntoIterator<Item = JointSample>,
) -> Result<(JointDmp, MetaParams<f64, DOF>), TtError> {
    let mut f = Fitter::<f64, DOF, NB>::new(config(formulation), duration_s)?;
    for (t, q, qd, qdd) in samples {
        f.feed(t, &q, &qd, &qdd)?;
    }
    Ok(f.finish_with(Amplitude::Explicit([1.0; DOF]))?)
}

/// The three learned primitives and the postures they connect.
#[derive(Clone, Debug, PartialEq)]
pub struct Primitives {
    /// Swing back (fixed goal).
    pub swing: JointDmp,
    /// Hit (moving goal, goal velocity).
    pub hit: JointDmp,
    /// Return (fixed goal).
    pub ret: JointDmp,
    /// The swing back's goal, rad.
    pub q_swing: [f64; DOF],
}

/// Which phase a stroke is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StrokePhase {
    /// Swinging back (or holding the swing-back posture).
    SwingBack,
    /// The hitting DMP.
    Hit,
    /// The return to rest.
    Return,
}

/// One stroke being executed: the reference DMP chain and the robot's joints.
#[derive(Clone, Debug)]
pub struct Stroke<'a> {
    prims: &'a Primitives,
    meta: HitMeta,
    t_s: f64,
    t_transition_s: f64,
    phase: StrokePhase,
    reference: DmpState<f64, DOF>,
    q: [f64; DOF],
    qd: [f64; DOF],
    lo: [f64; DOF],
    hi: [f64; DOF],
    vmax: [f64; DOF],
}

impl<'a> Stroke<'a> {
    /// Starts a stroke at the launch time `t_launch_s` (s, relative to the net crossing) from
    /// rest at [`Q_REST`], with already clamped meta-parameters `meta` (see [`clamp_meta`]).
    /// Errors: non-finite inputs; a DMP that refuses.
    pub fn new(prims: &'a Primitives, meta: HitMeta, t_launch_s: f64) -> Result<Self, TtError> {
        if !(t_launch_s.is_finite() && meta.t_hit_s.is_finite()) {
            return Err(TtError::NotFinite);
        }
        let start = MetaParams {
            amplitude: Amplitude::Explicit([1.0; DOF]),
            ..MetaParams::new(Q_REST, prims.q_swing, SWING_DURATION_S)
        };
        let reference = prims.swing.begin(&start)?;
        let (lo, hi) = position_limits();
        // The transition is no earlier than the launch and leaves the hit at least 50 ms.
        let t_transition_s = (meta.t_hit_s - HIT_DURATION_S).max(t_launch_s);
        if meta.t_hit_s - t_transition_s < 0.05 {
            return Err(TtError::Dmp(
                metaprim_core::dmp::DmpError::NonPositiveDuration,
            ));
        }
        Ok(Self {
            prims,
            meta,
            t_s: t_launch_s,
            t_transition_s,
            phase: StrokePhase::SwingBack,
            reference,
            q: Q_REST,
            qd: [0.0; DOF],
            lo,
            hi,
            vmax: velocity_limits(),
        })
    }

    /// Current time, s.
    pub fn t_s(&self) -> f64 {
        self.t_s
    }
    /// The robot's joint angles, rad.
    pub fn q(&self) -> &[f64; DOF] {
        &self.q
    }
    /// The robot's joint velocities over the last step, rad/s.
    pub fn qd(&self) -> &[f64; DOF] {
        &self.qd
    }
    /// The reference's joint angles, rad (what the DMPs command).
    pub fn reference(&self) -> &[f64; DOF] {
        self.reference.position()
    }
    /// The current phase.
    pub fn phase(&self) -> StrokePhase {
        self.phase
    }
    /// The hitting-phase transition time, s.
    pub fn t_transition_s(&self) -> f64 {
        self.t_transition_s
    }

    /// Advances to time `t_next_s` (≥ the current time), in steps of at most [`STEP_S`] split at
    /// the phase boundaries, switching phases exactly at the transition and at `t_hit`.
    pub fn advance_to(&mut self, t_next_s: f64) -> Result<(), TtError> {
        if !t_next_s.is_finite() {
            return Err(TtError::NotFinite);
        }
        while self.t_s < t_next_s {
            let boundary = match self.phase {
                StrokePhase::SwingBack => self.t_transition_s,
                StrokePhase::Hit => self.meta.t_hit_s,
                StrokePhase::Return => f64::INFINITY,
            };
            let t1 = t_next_s.min(boundary).min(self.t_s + STEP_S);
            let h = t1 - self.t_s;
            if h > 1e-12 {
                self.dmp().step(&mut self.reference, h, Integrator::Rk4)?;
                self.track(h);
            }
            self.t_s = t1;
            if self.t_s >= boundary {
                self.switch()?;
            }
        }
        Ok(())
    }

    fn dmp(&self) -> &'a JointDmp {
        match self.phase {
            StrokePhase::SwingBack => &self.prims.swing,
            StrokePhase::Hit => &self.prims.hit,
            StrokePhase::Return => &self.prims.ret,
        }
    }

    /// The joints follow the reference within the velocity and position limits.
    fn track(&mut self, h: f64) {
        let r = self.reference.position();
        for d in 0..DOF {
            let step = (r[d] - self.q[d]).clamp(-self.vmax[d] * h, self.vmax[d] * h);
            let q1 = (self.q[d] + step).clamp(self.lo[d], self.hi[d]);
            self.qd[d] = (q1 - self.q[d]) / h;
            self.q[d] = q1;
        }
    }

    fn switch(&mut self) -> Result<(), TtError> {
        let start = *self.reference.position();
        let start_velocity = *self.reference.velocity();
        match self.phase {
            StrokePhase::SwingBack => {
                let m = MetaParams {
                    start,
                    start_velocity,
                    goal: self.meta.goal,
                    goal_velocity: self.meta.goal_velocity,
                    amplitude: Amplitude::Explicit([1.0; DOF]),
                    duration_s: self.meta.t_hit_s - self.t_transition_s,
                };
                self.reference = self.prims.hit.begin(&m)?;
                self.phase = StrokePhase::Hit;
            }
            StrokePhase::Hit => {
                let m = MetaParams {
                    start,
                    start_velocity,
                    goal: Q_REST,
                    goal_velocity: [0.0; DOF],
                    amplitude: Amplitude::Explicit([1.0; DOF]),
                    duration_s: RETURN_DURATION_S,
                };
                self.reference = self.prims.ret.begin(&m)?;
                self.phase = StrokePhase::Return;
            }
            StrokePhase::Return => {}
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Quintic from (p0, v0, 0) to (p1, v1, 0) over T: position, velocity, acceleration at t.
    fn quintic(p0: f64, v0: f64, p1: f64, v1: f64, tt: f64, t: f64) -> (f64, f64, f64) {
        let s = t / tt;
        let (dp, a, b) = (p1 - p0, v0 * tt, v1 * tt);
        let c3 = 10.0 * dp - 6.0 * a - 4.0 * b;
        let c4 = -15.0 * dp + 8.0 * a + 7.0 * b;
        let c5 = 6.0 * dp - 3.0 * a - 3.0 * b;
        let p = p0 + a * s + c3 * s.powi(3) + c4 * s.powi(4) + c5 * s.powi(5);
        let v = (a + 3.0 * c3 * s * s + 4.0 * c4 * s.powi(3) + 5.0 * c5 * s.powi(4)) / tt;
        let ac = (6.0 * c3 * s + 12.0 * c4 * s * s + 20.0 * c5 * s.powi(3)) / (tt * tt);
        (p, v, ac)
    }

    fn demo(from: [f64; DOF], to: [f64; DOF], v1: [f64; DOF], tt: f64) -> Vec<JointSample> {
        let n = (tt / 1e-3).round() as usize;
        (0..=n)
            .map(|k| {
                let t = tt * k as f64 / n as f64;
                let mut q = [0.0; DOF];
                let mut qd = q;
                let mut qdd = q;
                for d in 0..DOF {
                    (q[d], qd[d], qdd[d]) = quintic(from[d], 0.0, to[d], v1[d], tt, t);
                }
                (t, q, qd, qdd)
            })
            .collect()
    }

    fn prims() -> Primitives {
        let q_swing = [-0.3, 0.4, -0.2, 1.6, -1.85, -0.2, -2.0];
        let g = [-0.55, 0.76, -0.23, 1.99, -1.85, -0.2, -2.0];
        let gd = [-1.0, 1.5, 0.0, 2.0, 0.0, 0.5, 0.0];
        let (swing, _) = fit_primitive(
            Formulation::FixedGoal,
            SWING_DURATION_S,
            demo(Q_REST, q_swing, [0.0; DOF], SWING_DURATION_S),
        )
        .unwrap();
        let (hit, _) = fit_primitive(
            Formulation::MovingGoal,
            HIT_DURATION_S,
            demo(q_swing, g, gd, HIT_DURATION_S),
        )
        .unwrap();
        let (ret, _) = fit_primitive(
            Formulation::FixedGoal,
            RETURN_DURATION_S,
            demo(g, Q_REST, [0.0; DOF], RETURN_DURATION_S),
        )
        .unwrap();
        Primitives {
            swing,
            hit,
            ret,
            q_swing,
        }
    }

    #[test]
    fn the_stroke_reaches_goal_and_goal_velocity_at_t_hit() {
        let p = prims();
        let meta = HitMeta {
            goal: [-0.5, 0.8, -0.1, 2.1, -1.7, -0.1, -1.9],
            goal_velocity: [-1.2, 1.0, 0.3, 2.5, 0.2, 0.4, -0.3],
            t_hit_s: 0.45,
        };
        let mut s = Stroke::new(&p, meta, -0.35).unwrap();
        s.advance_to(0.45).unwrap();
        assert_eq!(s.phase(), StrokePhase::Return);
        assert!((s.t_transition_s() - 0.15).abs() < 1e-12);
        for d in 0..DOF {
            // The reference reaches (g, ġ) up to the forcing term's residual at z(T) = 0.01.
            assert!((s.q()[d] - meta.goal[d]).abs() < 2e-3, "q {d}");
            assert!((s.qd()[d] - meta.goal_velocity[d]).abs() < 0.05, "qd {d}");
        }
        s.advance_to(0.45 + RETURN_DURATION_S + 0.3).unwrap();
        for d in 0..DOF {
            assert!((s.q()[d] - Q_REST[d]).abs() < 1e-2, "rest {d}");
        }
    }

    #[test]
    fn limits_bind_and_meta_are_clamped() {
        let p = prims();
        let mut m = [0.0; META_DIM];
        m[0] = 10.0; // beyond J1's 2.6 rad
        m[DOF + 1] = -50.0; // beyond J2's 4 rad/s
        m[2 * DOF] = 0.5;
        let (c, changed) = clamp_meta(&m).unwrap();
        assert!(changed);
        assert_eq!(c[0], 2.6);
        assert_eq!(c[DOF + 1], -4.0);
        let (c2, changed2) = clamp_meta(&c).unwrap();
        assert!(!changed2);
        assert_eq!(c2, c);
        assert_eq!(
            clamp_meta(&m[..3]),
            Err(TtError::WrongLength {
                expected: 15,
                got: 3
            })
        );
        m[3] = f64::NAN;
        assert_eq!(clamp_meta(&m), Err(TtError::NotFinite));
        // A stroke to J1 = 2.6 rad in 0.3 s needs ~10 rad/s: the joint is rate-limited.
        let mut meta = HitMeta::from_slice(&c).unwrap();
        meta.goal_velocity = [0.0; DOF];
        let mut s = Stroke::new(&p, meta, -0.35).unwrap();
        let vmax = velocity_limits();
        let (lo, hi) = position_limits();
        let mut t = -0.35;
        let mut lag: f64 = 0.0;
        while t < 1.0 {
            t += 1e-3;
            s.advance_to(t).unwrap();
            lag = lag.max((s.reference()[0] - s.q()[0]).abs());
            for d in 0..DOF {
                assert!(s.qd()[d].abs() <= vmax[d] * (1.0 + 1e-9));
                assert!(s.q()[d] >= lo[d] && s.q()[d] <= hi[d]);
            }
        }
        assert!(lag > 0.1, "J1 never lagged its reference: {lag}");
    }
}
