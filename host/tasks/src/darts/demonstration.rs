//! The throwing movement: the human-like demonstration ([`HumanThrow`], minimum-jerk wind-up and
//! proximal-to-distal strike), the joint-space DMP imitating it ([`ThrowPrimitive`], fitted by the
//! core's imitation learning, paper sec. 2.1), and the [`JointReference`] the simulation tracks
//! ([`DmpReference`]: the DMP run with the task's meta-parameters).
//!
//! Fails ([`DartsError::Fit`]) only if the core's fit or DMP refuses its input.

use super::arm::{clamp_meta, PlanarArm};
use super::DartsError;
use metaprim_core::dmp::{
    Amplitude, Dmp, DmpConfig, DmpState, Fitter, Formulation, Integrator, MetaParams,
};

/// A human-like throwing motion of the three planar joints, the demonstration the DMP imitates.
///
/// How it is made: two minimum-jerk segments (Flash and Hogan 1985: human point-to-point arm
/// movements follow minimum jerk), a slow *wind-up* from the start posture back to a cocked
/// posture (`t_back_s`), then the fast *throw* forward to the follow-through posture. The throw
/// is sequenced *proximal to distal* as in human overarm throwing: the shoulder starts first, the
/// elbow `delay_s` later and the wrist `2·delay_s` later, all ending together, so the distal
/// joints move faster (the whip-like summation of speed seen in throwing studies).
#[derive(Clone, Debug, PartialEq)]
pub struct HumanThrow {
    /// Start posture (active joints), rad.
    pub q_start: [f64; 3],
    /// Cocked posture at the end of the wind-up, rad.
    pub q_back: [f64; 3],
    /// Follow-through posture, rad.
    pub q_end: [f64; 3],
    /// Duration of the wind-up, s.
    pub t_back_s: f64,
    /// Duration of the throw (shoulder), s.
    pub t_throw_s: f64,
    /// Proximal-to-distal delay between joints, s.
    pub delay_s: f64,
}

/// Minimum-jerk blend 0→1 and its first and second derivatives at normalised time `u`.
fn min_jerk(u: f64) -> (f64, f64, f64) {
    let u = u.clamp(0.0, 1.0);
    let s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
    let ds = 30.0 * u * u * (1.0 - u) * (1.0 - u);
    let dds = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u);
    (s, ds, dds)
}

impl HumanThrow {
    pub(super) fn wam() -> Self {
        HumanThrow {
            q_start: [0.2, 0.8, -1.0],
            q_back: [-1.0, 0.0, -1.2],
            q_end: [-0.2, 0.8, 0.2],
            t_back_s: 1.0,
            t_throw_s: 0.5,
            delay_s: 0.02,
        }
    }
    pub(super) fn kuka() -> Self {
        HumanThrow {
            q_start: [-1.5, 1.4, 0.0],
            q_back: [-1.7, -0.9, -0.6],
            q_end: [-1.3, 0.3, 0.6],
            t_back_s: 1.0,
            t_throw_s: 0.4,
            delay_s: 0.02,
        }
    }
    pub(super) fn cbi() -> Self {
        HumanThrow {
            q_start: [1.7, 1.4, 0.0],
            q_back: [1.9, 2.3, 0.6],
            q_end: [1.5, 0.6, -0.6],
            t_back_s: 1.0,
            t_throw_s: 0.3,
            delay_s: 0.02,
        }
    }

    /// Total duration, s.
    pub fn duration_s(&self) -> f64 {
        self.t_back_s + self.t_throw_s
    }

    /// Joint positions and velocities at time `t_s`.
    pub fn sample(&self, t_s: f64) -> ([f64; 3], [f64; 3]) {
        let (q, qd, _) = self.sample_with_acceleration(t_s);
        (q, qd)
    }

    /// Joint positions, velocities and accelerations at time `t_s` (exact derivatives of the
    /// minimum-jerk segments; the imitation fit needs all three).
    pub fn sample_with_acceleration(&self, t_s: f64) -> ([f64; 3], [f64; 3], [f64; 3]) {
        let mut q = [0.0; 3];
        let mut qd = [0.0; 3];
        let mut qdd = [0.0; 3];
        for k in 0..3 {
            let (from, to, start, len) = if t_s < self.t_back_s {
                (self.q_start[k], self.q_back[k], 0.0, self.t_back_s)
            } else {
                let start = self.t_back_s + k as f64 * self.delay_s;
                (
                    self.q_back[k],
                    self.q_end[k],
                    start,
                    self.t_throw_s - k as f64 * self.delay_s,
                )
            };
            let (s, ds, dds) = min_jerk((t_s - start) / len);
            q[k] = from + (to - from) * s;
            qd[k] = (to - from) * ds / len;
            qdd[k] = (to - from) * dds / (len * len);
        }
        (q, qd, qdd)
    }
}

/// A joint reference the simulation tracks: the DMP's output in the learning runs.
pub trait JointReference {
    /// Desired positions and velocities of the three active joints at time `t_s` (hold the last
    /// value after the end).
    fn sample(&mut self, t_s: f64) -> ([f64; 3], [f64; 3]);
    /// Duration of the movement, s (the release time of the CBi and Kuka is a fraction of it).
    fn duration_s(&self) -> f64;
}

impl JointReference for HumanThrow {
    fn sample(&mut self, t_s: f64) -> ([f64; 3], [f64; 3]) {
        HumanThrow::sample(self, t_s)
    }
    fn duration_s(&self) -> f64 {
        HumanThrow::duration_s(self)
    }
}

/// Bases per joint of the throwing DMP.
pub const DART_BASES: usize = 25;

/// Sampling period of the demonstration fed to the imitation fit, s (1 kHz, a typical
/// kinesthetic-teach-in recording rate).
pub const DEMO_SAMPLE_S: f64 = 0.001;

/// The throwing movement as a joint-space DMP of the three planar joints, fitted by the core's
/// imitation learning ([`Fitter`](metaprim_core::dmp::Fitter)) from a [`HumanThrow`], plus the
/// demonstration's own meta-parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct ThrowPrimitive {
    /// The fitted DMP (fixed-goal formulation: the demonstration ends at rest).
    pub dmp: Dmp<f64, 3, DART_BASES>,
    /// Meta-parameters that reproduce the demonstration (amplitude fixed to each joint's
    /// excursion in the demonstration, so that changing the goal shifts the movement's end instead of rescaling its
    /// shape).
    pub demo: MetaParams<f64, 3>,
}

impl ThrowPrimitive {
    /// Fits the DMP to `demo` sampled every [`DEMO_SAMPLE_S`] with exact derivatives.
    pub fn imitate(demo: &HumanThrow) -> Result<Self, DartsError> {
        let t = demo.duration_s();
        let mut fit = Fitter::<f64, 3, DART_BASES>::new(DmpConfig::new(Formulation::FixedGoal), t)
            .map_err(|e| DartsError::Fit(format!("{e:?}")))?;
        let n = (t / DEMO_SAMPLE_S).round() as usize;
        for i in 0..=n {
            let ts = t * i as f64 / n as f64;
            let (q, qd, qdd) = demo.sample_with_acceleration(ts);
            fit.feed(ts, &q, &qd, &qdd)
                .map_err(|e| DartsError::Fit(format!("{e:?}")))?;
        }
        // Amplitude: the joint's excursion in the demonstration (a throw may end where it started,
        // so `g − x0` can be zero).
        let a = [0, 1, 2].map(|k| {
            let (s, b, e) = (demo.q_start[k], demo.q_back[k], demo.q_end[k]);
            (b - s).abs().max((e - b).abs()).max((e - s).abs())
        });
        let (dmp, meta) = fit
            .finish_with(Amplitude::Explicit(a))
            .map_err(|e| DartsError::Fit(format!("{e:?}")))?;
        Ok(Self { dmp, demo: meta })
    }

    /// The demonstration's meta-parameters in the task's terms: `[g, τ, ψ]` with `g` the goal of
    /// the last throwing joint (the wrist), τ = 1 and ψ = 0.
    pub fn demo_meta(&self) -> [f64; 3] {
        [self.demo.goal[2], 1.0, 0.0]
    }

    /// The DMP execution for task meta-parameters `[g, τ, ψ]` (clamped first, see
    /// [`clamp_meta`]): the wrist's goal replaced by `g`, the duration divided by τ.
    pub fn reference(
        &self,
        arm: &PlanarArm,
        meta: [f64; 3],
        dt_s: f64,
    ) -> Result<DmpReference, DartsError> {
        let m = clamp_meta(arm, meta);
        let mut p = self.demo;
        p.goal[2] = m[0];
        p.duration_s = self.demo.duration_s / m[1];
        let state = self
            .dmp
            .begin(&p)
            .map_err(|e| DartsError::Fit(format!("{e:?}")))?;
        Ok(DmpReference {
            dmp: self.dmp,
            state,
            dt_s,
            t_s: 0.0,
            duration_s: p.duration_s,
        })
    }
}

/// A running DMP as a [`JointReference`]: integrated with RK4 at the simulation step, queried at
/// increasing times.
#[derive(Clone, Debug)]
pub struct DmpReference {
    dmp: Dmp<f64, 3, DART_BASES>,
    state: DmpState<f64, 3>,
    dt_s: f64,
    t_s: f64,
    duration_s: f64,
}

impl JointReference for DmpReference {
    fn sample(&mut self, t_s: f64) -> ([f64; 3], [f64; 3]) {
        while self.t_s + 0.5 * self.dt_s <= t_s {
            if self
                .dmp
                .step(&mut self.state, self.dt_s, Integrator::Rk4)
                .is_err()
            {
                break; // keeps the last finite state (the reference holds still)
            }
            self.t_s += self.dt_s;
        }
        (*self.state.position(), *self.state.velocity())
    }
    fn duration_s(&self) -> f64 {
        self.duration_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::darts::{DartRobot, DartSetup};

    const ROBOTS: [DartRobot; 3] = [DartRobot::Wam, DartRobot::Cbi, DartRobot::Kuka];

    #[test]
    fn the_imitated_dmp_reproduces_the_demonstration() {
        for robot in ROBOTS {
            let setup = DartSetup::new(robot).unwrap();
            let p = ThrowPrimitive::imitate(&setup.demo).unwrap();
            let mut r = p.reference(&setup.arm, p.demo_meta(), 0.001).unwrap();
            let mut worst: f64 = 0.0;
            for i in 0..=(setup.demo.duration_s() / 0.001) as usize {
                let t = i as f64 * 0.001;
                let (q, _) = r.sample(t);
                let (qd, _) = setup.demo.sample(t);
                for k in 0..3 {
                    worst = worst.max((q[k] - qd[k]).abs());
                }
            }
            // 25 bases over the whole throw: the CBi's 0.3 s strike is the hardest part (0.054 rad).
            assert!(
                worst < 0.08,
                "{robot:?}: DMP off the demonstration by {worst} rad"
            );
        }
    }
}
