//! The demonstrations: the paper's "five successful strokes observed from another player"
//! (sec. 3.3), computed here for five serves, and the three primitives fitted from them.
//!
//! # How a demonstrated stroke is made
//! For a serve (drawn with the fixed seed [`DEMO_SEED`] from the gun's distribution):
//! 1. **Where and when**: the ball where it crosses the hitting plane
//!    [`super::serve::HIT_PLANE_Y_M`] after its bounce, `b` with velocity `v_b`, at `t_hit`.
//! 2. **Where to send it**: the outgoing velocity `v_out` that lands the ball at
//!    [`RETURN_TARGET_M`] on the opponent's half, from a drag-free aim over
//!    [`RETURN_FLIGHT_S`] corrected by simulated flights with drag (aim-point iteration).
//! 3. **The paddle at the hit** (a mirror law for a paddle moving along its normal, after
//!    Mülling et al. 2010's virtual hitting plane): with the reflection of [`super::task`],
//!    `v_out − v_b` is along the normal, so `n = (v_out − v_b)/‖v_out − v_b‖`, and the paddle
//!    speed along `n` is `s = (n·v_out + e n·v_b)/(1 + e)`.
//! 4. **Joints** by inverse kinematics ([`super::ik`]): damped least squares near the nominal
//!    forehand [`Q_NOMINAL`] with the paddle's centre on the ball's path at `t_hit` (at `b`)
//!    and its normal along `n`; the joint velocities `ġ` as the minimum-norm solution for the
//!    paddle velocity `s n`. A serve whose stroke needs more than the WAM's velocity limits, or
//!    whose IK fails, is skipped for the next one (the count is in [`Demonstrations::skipped`]).
//! 5. **The trajectory**, sampled at 1 kHz with exact derivatives: from rest [`Q_REST`] a
//!    minimum-jerk swing back to the swing-back posture `q_s` from the launch, a hold, then a
//!    quintic from `(q_s, 0, 0)` to `(g, ġ, 0)` over the last [`HIT_DURATION_S`] before
//!    `t_hit`, then a quintic from `(g, ġ, 0)` back to `(Q_REST, 0, 0)` over
//!    [`RETURN_DURATION_S`]. `q_s = g − ġ T_h/2` of the *first* demonstration (clamped to the
//!    limits), so that its hitting quintic accelerates monotonically from rest to `ġ`; every
//!    demonstration shares it (one swing-back primitive).
//!
//! The three primitives are fitted to the first demonstration's three phases. Its hitting
//! quintic is exactly the moving goal of the goal-velocity DMP, so the hitting DMP's shape
//! weights come out near zero: the demonstrated hit *is* the variant's goal trajectory.
//! Each demonstration is then **replayed through the DMP pipeline** with its own
//! meta-parameters `(g, ġ, t_hit)` and must be a hit: a serve whose replay misses is skipped
//! like an infeasible one (the first stroke, the primitives' own, must hit, or
//! [`Demonstrations::new`] fails); its training sample is (the true state at the net, the
//! meta-parameters, the replay's cost). Launches the gun cannot serve are skipped too.

use super::ball::{BallModel, Flight, FlightEvent};
use super::ik;
use super::movement::{
    clamp_meta, fit_primitive, HitMeta, JointSample, Primitives, HIT_DURATION_S, META_DIM, Q_REST,
    RETURN_DURATION_S, SWING_DURATION_S,
};
use super::robot::{position_limits, velocity_limits, DOF};
use super::serve::{Gun, Serve};
use super::table::CONTACT_HEIGHT_M;
use super::task::{run_episode, TtOutcome, PADDLE_RESTITUTION};
use super::TtError;
use metaprim_core::dmp::Formulation;
use metaprim_core::Rng;

/// The nominal forehand posture, rad: the IK solution (from `[0, 0.5, 0, 1.5, 0, 0, 0]`) for
/// the paddle at (0.4, −1.70, 1.0) m with its normal along (−0.1, 0.96, 0.26), a typical
/// hitting point and face of the serve distribution, rounded to 1 mrad.
pub const Q_NOMINAL: [f64; DOF] = [-0.545, 0.763, -0.234, 1.991, -1.855, -0.195, -2.011];
/// Seed of the demonstrations' serves (fixed: the demonstrations are part of the task).
pub const DEMO_SEED: u64 = 2012;
/// Number of demonstrations (paper sec. 3.3: five).
pub const N_DEMOS: usize = 5;
/// Where a demonstrated stroke sends the ball: `(x, y)` on the opponent's half, m (a choice:
/// the middle of that half).
pub const RETURN_TARGET_M: [f64; 2] = [0.0, 0.70];
/// Flight time of the demonstrated return, s (a choice).
pub const RETURN_FLIGHT_S: f64 = 0.55;
/// Largest share of a joint's velocity limit a demonstration may use.
pub const DEMO_VELOCITY_SHARE: f64 = 0.9;

/// Position, velocity and acceleration at `t` of the quintic from `(p0, v0, 0)` at 0 to
/// `(p1, v1, 0)` at `duration` (minimum jerk for these boundary values; rest to rest it is
/// Flash and Hogan's minimum-jerk profile).
pub fn quintic(p0: f64, v0: f64, p1: f64, v1: f64, duration: f64, t: f64) -> (f64, f64, f64) {
    let s = (t / duration).clamp(0.0, 1.0);
    let (dp, a, b) = (p1 - p0, v0 * duration, v1 * duration);
    let c3 = 10.0 * dp - 6.0 * a - 4.0 * b;
    let c4 = -15.0 * dp + 8.0 * a + 7.0 * b;
    let c5 = 6.0 * dp - 3.0 * a - 3.0 * b;
    let p = p0 + s * (a + s * s * (c3 + s * (c4 + s * c5)));
    let v = (a + s * s * (3.0 * c3 + s * (4.0 * c4 + s * 5.0 * c5))) / duration;
    let ac = (s * (6.0 * c3 + s * (12.0 * c4 + s * 20.0 * c5))) / (duration * duration);
    (p, v, ac)
}

/// 1 kHz samples `(t, q, q̇, q̈)` of a joint-space quintic over `duration` (t from 0).
pub fn quintic_samples(
    from: &[f64; DOF],
    v0: &[f64; DOF],
    to: &[f64; DOF],
    v1: &[f64; DOF],
    duration: f64,
) -> Vec<JointSample> {
    let n = (duration / 1e-3).round().max(2.0) as usize;
    (0..=n)
        .map(|k| {
            let t = duration * k as f64 / n as f64;
            let mut q = [0.0; DOF];
            let (mut qd, mut qdd) = (q, q);
            for d in 0..DOF {
                (q[d], qd[d], qdd[d]) = quintic(from[d], v0[d], to[d], v1[d], duration, t);
            }
            (t, q, qd, qdd)
        })
        .collect()
}

/// The velocity that takes the ball from `b` to land at [`RETURN_TARGET_M`] with drag: a
/// drag-free aim over [`RETURN_FLIGHT_S`] at a moving aim point, corrected by the simulated
/// landing error (8 iterations).
pub fn aim_return(model: &BallModel, b: &[f64; 3]) -> [f64; 3] {
    let g = model.gravity_m_s2;
    let tf = RETURN_FLIGHT_S;
    let mut aim = RETURN_TARGET_M;
    let mut v = [0.0; 3];
    for _ in 0..8 {
        v = [
            (aim[0] - b[0]) / tf,
            (aim[1] - b[1]) / tf,
            (CONTACT_HEIGHT_M - b[2] + 0.5 * g * tf * tf) / tf,
        ];
        let mut f = Flight::new(*model, 0.0, [b[0], b[1], b[2], v[0], v[1], v[2]]);
        let mut land = None;
        for _ in 0..3000 {
            f.advance(1e-3, |e| {
                if let FlightEvent::Bounce { state, .. } = e {
                    land.get_or_insert([state[0], state[1]]);
                }
            });
            if land.is_some() || f.ended {
                break;
            }
        }
        let Some(l) = land else { break };
        aim[0] += RETURN_TARGET_M[0] - l[0];
        aim[1] += RETURN_TARGET_M[1] - l[1];
    }
    v
}

/// The hitting meta-parameters a demonstrated stroke uses for `serve` (module docs, steps
/// 1-4). Errors: IK failure or joint velocities beyond [`DEMO_VELOCITY_SHARE`] of the limits
/// ([`TtError::IkFailed`]).
pub fn demonstrated_meta(model: &BallModel, serve: &Serve) -> Result<HitMeta, TtError> {
    let hp = serve.at_hit_plane();
    let b = [hp[0], hp[1], hp[2]];
    let vb = [hp[3], hp[4], hp[5]];
    let vout = aim_return(model, &b);
    let dv: [f64; 3] = core::array::from_fn(|i| vout[i] - vb[i]);
    let l = (dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2]).sqrt();
    if !(l.is_finite() && l > 0.0) {
        return Err(TtError::IkFailed);
    }
    let n = dv.map(|v| v / l);
    let dot = |a: &[f64; 3]| a[0] * n[0] + a[1] * n[1] + a[2] * n[2];
    let e = PADDLE_RESTITUTION;
    let s = (dot(&vout) + e * dot(&vb)) / (1.0 + e);
    let q = ik::solve(&b, &n, &Q_NOMINAL)?;
    let qd = ik::joint_velocity(&q, &n.map(|v| s * v))?;
    let vmax = velocity_limits();
    if (0..DOF).any(|d| qd[d].abs() > DEMO_VELOCITY_SHARE * vmax[d]) {
        return Err(TtError::IkFailed);
    }
    Ok(HitMeta {
        goal: q,
        goal_velocity: qd,
        t_hit_s: serve.t_hit_plane_s(),
    })
}

/// One demonstration: the serve, the true state at the net, the meta-parameters and the
/// replay's outcome.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Demonstration {
    /// The serve it answered.
    pub serve: Serve,
    /// The ball's true state at the net.
    pub state: [f64; 6],
    /// The meta-parameters `[g, ġ, t_hit]`.
    pub meta: [f64; META_DIM],
    /// The replay through the DMP pipeline.
    pub outcome: TtOutcome,
}

/// The five demonstrations and the primitives fitted from the first.
#[derive(Clone, Debug)]
pub struct Demonstrations {
    /// The fitted primitives.
    pub primitives: Primitives,
    /// The demonstrations, each replayed and a hit.
    pub demos: Vec<Demonstration>,
    /// Serves skipped: unplayable launches, strokes that are not feasible (module docs, step
    /// 4) and replays that miss (step 5).
    pub skipped: usize,
}

impl Demonstrations {
    /// Makes the demonstrations, fits the primitives and replays each (module docs).
    /// Errors: fitting or DMP failures; a replay that is not a hit ([`TtError::IkFailed`] if
    /// 200 serves give fewer than five feasible strokes).
    pub fn new(model: &BallModel) -> Result<Self, TtError> {
        Self::new_from(model, &Gun::default())
    }

    /// [`Demonstrations::new`] for the serves of `gun`.
    pub fn new_from(model: &BallModel, gun: &Gun) -> Result<Self, TtError> {
        let mut rng = Rng::new(DEMO_SEED);
        let mut primitives: Option<Primitives> = None;
        let mut demos = Vec::with_capacity(N_DEMOS);
        let mut skipped = 0;
        for _ in 0..200 {
            if demos.len() == N_DEMOS {
                break;
            }
            let serve = match Serve::draw_from(model, gun, &mut rng) {
                Ok(s) => s,
                Err(TtError::BadServe) => {
                    skipped += 1;
                    continue;
                }
                Err(e) => return Err(e),
            };
            let m = match demonstrated_meta(model, &serve) {
                Ok(m) => m,
                Err(TtError::IkFailed) => {
                    skipped += 1;
                    continue;
                }
                Err(e) => return Err(e),
            };
            let prims = match &primitives {
                Some(p) => p,
                None => primitives.insert(fit_from(&m)?),
            };
            let (meta, clamped) = clamp_meta(&m.to_array())?;
            let hm = HitMeta::from_slice(&meta)?;
            let outcome = run_episode(prims, model, &serve, &hm, clamped, None)?;
            if !outcome.hit {
                if demos.is_empty() {
                    // The primitives' own stroke must hit: nothing else can.
                    return Err(TtError::DemonstrationMissed);
                }
                skipped += 1;
                continue;
            }
            demos.push(Demonstration {
                serve,
                state: *serve.at_net(),
                meta,
                outcome,
            });
        }
        let Some(primitives) = primitives else {
            return Err(TtError::IkFailed);
        };
        if demos.len() < N_DEMOS {
            return Err(TtError::IkFailed);
        }
        Ok(Self {
            primitives,
            demos,
            skipped,
        })
    }
}

/// Fits the three primitives to the phases of the demonstration with meta-parameters `m`
/// (module docs, step 5).
pub fn fit_from(m: &HitMeta) -> Result<Primitives, TtError> {
    let (lo, hi) = position_limits();
    let q_swing: [f64; DOF] = core::array::from_fn(|d| {
        (m.goal[d] - 0.5 * m.goal_velocity[d] * HIT_DURATION_S).clamp(lo[d], hi[d])
    });
    let zero = [0.0; DOF];
    let (swing, _) = fit_primitive(
        Formulation::FixedGoal,
        SWING_DURATION_S,
        quintic_samples(&Q_REST, &zero, &q_swing, &zero, SWING_DURATION_S),
    )?;
    let (hit, _) = fit_primitive(
        Formulation::MovingGoal,
        HIT_DURATION_S,
        quintic_samples(&q_swing, &zero, &m.goal, &m.goal_velocity, HIT_DURATION_S),
    )?;
    let (ret, _) = fit_primitive(
        Formulation::FixedGoal,
        RETURN_DURATION_S,
        quintic_samples(&m.goal, &m.goal_velocity, &Q_REST, &zero, RETURN_DURATION_S),
    )?;
    Ok(Primitives {
        swing,
        hit,
        ret,
        q_swing,
    })
}

#[cfg(test)]
mod tests {
    use super::super::robot::paddle;
    use super::*;

    #[test]
    fn quintic_meets_its_boundary_values() {
        let (p, v, a) = quintic(1.0, 0.5, 2.0, -1.0, 0.3, 0.0);
        assert_eq!((p, v, a), (1.0, 0.5, 0.0));
        let (p, v, a) = quintic(1.0, 0.5, 2.0, -1.0, 0.3, 0.3);
        assert!((p - 2.0).abs() < 1e-12 && (v + 1.0).abs() < 1e-12 && a.abs() < 1e-9);
    }

    #[test]
    fn the_aimed_return_lands_on_target() {
        let m = BallModel::default();
        let b = [0.4, -1.7, 1.0];
        let v = aim_return(&m, &b);
        let mut f = Flight::new(m, 0.0, [b[0], b[1], b[2], v[0], v[1], v[2]]);
        let mut land = None;
        for _ in 0..2000 {
            f.advance(1e-3, |e| {
                if let FlightEvent::Bounce { state, .. } = e {
                    land.get_or_insert(state);
                }
            });
        }
        let l = land.expect("lands");
        assert!(
            (l[0] - RETURN_TARGET_M[0]).abs() < 1e-3 && (l[1] - RETURN_TARGET_M[1]).abs() < 1e-3
        );
    }

    #[test]
    fn each_demonstration_replayed_through_the_dmps_is_a_hit() {
        let m = BallModel::default();
        let d = Demonstrations::new(&m).unwrap();
        assert_eq!(d.demos.len(), N_DEMOS);
        for (i, demo) in d.demos.iter().enumerate() {
            let o = &demo.outcome;
            assert!(o.hit, "demo {i}: {o:?}");
            assert!(!o.clamped, "demo {i} needed clamping");
            // The paddle's centre on the ball's path at t_hit (DMP residual only).
            assert!(o.cost_m < 0.01, "demo {i}: cost {}", o.cost_m);
            // The IK pose itself puts the paddle on the ball.
            let hm = HitMeta::from_slice(&demo.meta).unwrap();
            let p = paddle(&hm.goal).unwrap();
            let b = demo.serve.at_hit_plane();
            for r in 0..3 {
                assert!((p.centre[r] - b[r]).abs() < 1e-5);
            }
            println!("demo {i}: {o:?}");
        }
    }
}
