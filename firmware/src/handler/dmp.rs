//! The DMP requests of the handler: load a DoF's shape, start a rollout with meta-parameters
//! (clamped to the limits, paper Appendix A's layouts), stream its points.

use metaprim_core::dmp::{Dmp, DmpConfig, DmpError, DmpState, Formulation, Integrator, MetaParams};
use metaprim_core::protocol::{Response, TrajPoint, WireError, TRAJ_POINTS};

use super::{finite, padded, Handler};

/// Degrees of freedom of the board's DMP.
pub const DMP_DOFS: usize = metaprim_core::protocol::MAX_DOFS;
/// Basis functions per DoF of the board's DMP.
pub const DMP_BASES: usize = metaprim_core::protocol::MAX_BASES;
/// Longest DMP rollout in points.
pub const DMP_MAX_STEPS: u32 = 1_000_000;

/// The loaded DMP shape (paper eq. 2-3): weights θ per basis and DoF, start and goal per DoF.
pub(super) struct DmpShapes {
    pub(super) weights: [[f32; DMP_DOFS]; DMP_BASES],
    pub(super) start: [f32; DMP_DOFS],
    pub(super) goal: [f32; DMP_DOFS],
    pub(super) loaded: u8,
}

/// A DMP rollout being streamed.
pub(super) struct Rollout {
    dmp: Dmp<f32, DMP_DOFS, DMP_BASES>,
    state: DmpState<f32, DMP_DOFS>,
    dt_s: f32,
    next: u32,
    total: u32,
}

impl DmpShapes {
    /// Nothing loaded.
    pub(super) const fn new() -> Self {
        DmpShapes {
            weights: [[0.0; DMP_DOFS]; DMP_BASES],
            start: [0.0; DMP_DOFS],
            goal: [0.0; DMP_DOFS],
            loaded: 0,
        }
    }
}

fn map_dmp(e: DmpError) -> WireError {
    match e {
        DmpError::NonFinite => WireError::NotFinite,
        DmpError::Diverged => WireError::NumericFailure,
        DmpError::NonPositiveStep | DmpError::NonPositiveDuration => WireError::BadRequest,
        DmpError::InvalidConfig | DmpError::GoalVelocityNeedsMovingGoal => WireError::BadConfig,
        _ => WireError::Internal,
    }
}

/// The DMP's meta-parameters (paper Appendix A) from a learner's meta-parameter vector, in the
/// three layouts of [`RequestBody::RunDmp`](metaprim_core::protocol::RequestBody::RunDmp):
/// `[T]` (duration only: the loaded goals, fixed-goal DMP), `[g₁..g₇, T]` (goals and duration,
/// fixed goal) and `[g₁..g₇, ġ₁..ġ₇, T]` (moving goal, paper eq. 7-8). `start` and `goal` are
/// the loaded shape's; `meta` is assumed clamped to the robot's limits already. Errors:
/// `WrongDims` for another length. Shared by `RunDmp` and the real-time loop
/// ([`crate::realtime`]).
pub fn meta_params(
    meta: &[f32],
    start: [f32; DMP_DOFS],
    goal: [f32; DMP_DOFS],
) -> Result<(MetaParams<f32, DMP_DOFS>, Formulation), WireError> {
    let (&duration, head) = meta.split_last().ok_or(WireError::WrongDims)?;
    let mut params = MetaParams::new(start, goal, duration);
    let copy = |to: &mut [f32; DMP_DOFS], from: &[f32]| {
        to.iter_mut().zip(from).for_each(|(o, &v)| *o = v);
    };
    let formulation = match head.len() {
        0 => Formulation::FixedGoal,
        DMP_DOFS => {
            copy(&mut params.goal, head);
            Formulation::FixedGoal
        }
        n if n == 2 * DMP_DOFS => {
            let (g, v) = head.split_at(DMP_DOFS);
            copy(&mut params.goal, g);
            copy(&mut params.goal_velocity, v);
            Formulation::MovingGoal
        }
        _ => return Err(WireError::WrongDims),
    };
    Ok((params, formulation))
}

impl<'a> Handler<'a> {
    pub(super) fn load_dmp(
        &mut self,
        shape: &metaprim_core::protocol::DmpShape,
    ) -> Result<Response, WireError> {
        let d = shape.dof as usize;
        if d >= DMP_DOFS || shape.weights.len() != DMP_BASES {
            return Err(WireError::WrongDims);
        }
        finite(&shape.weights)?;
        finite(&[shape.start, shape.goal])?;
        for (n, w) in shape.weights.iter().enumerate() {
            self.shapes.weights[n][d] = *w;
        }
        self.shapes.start[d] = shape.start;
        self.shapes.goal[d] = shape.goal;
        self.shapes.loaded |= 1 << d;
        self.rollout = None;
        Ok(Response::Ok)
    }

    /// Starts a rollout: clamps the meta-parameters, maps them to the DMP's (see
    /// [`RequestBody::RunDmp`]) and integrates lazily as points are pulled.
    pub(super) fn run_dmp(&mut self, meta: &[f32], dt_s: f32) -> Result<Response, WireError> {
        self.rollout = None;
        if self.shapes.loaded != (1u8 << DMP_DOFS) - 1 {
            return Err(WireError::NotConfigured);
        }
        let dg = self.meta_dim().ok_or(WireError::NotConfigured)?;
        if meta.len() != dg {
            return Err(WireError::WrongDims);
        }
        if dg != 1 && dg != DMP_DOFS + 1 && dg != 2 * DMP_DOFS + 1 {
            return Err(WireError::WrongDims);
        }
        finite(meta)?;
        finite(&[dt_s])?;
        if dt_s <= 0.0 {
            return Err(WireError::BadRequest);
        }
        let mut m = padded(meta, 0.0);
        let clamped = self.clamp(&mut m, dg)?;
        let used = m.get(..dg).ok_or(WireError::WrongDims)?;
        let (params, formulation) = meta_params(used, self.shapes.start, self.shapes.goal)?;
        let dmp =
            Dmp::from_weights(DmpConfig::new(formulation), self.shapes.weights).map_err(map_dmp)?;
        let state = dmp.begin(&params).map_err(map_dmp)?;
        let steps = libm::ceilf(params.duration_s / dt_s);
        // Also refuses a NaN step count (cannot happen: both operands are finite and dt > 0).
        if steps.is_nan() || steps >= DMP_MAX_STEPS as f32 {
            return Err(WireError::BadRequest);
        }
        let total = steps as u32 + 1;
        self.rollout = Some(Rollout {
            dmp,
            state,
            dt_s,
            next: 0,
            total,
        });
        Ok(Response::DmpStarted {
            steps: total,
            clamped,
        })
    }

    pub(super) fn step_dmp(&mut self, step: u32) -> Result<Response, WireError> {
        let r = self.rollout.as_mut().ok_or(WireError::NotConfigured)?;
        if step != r.next || step >= r.total {
            return Err(WireError::BadRequest);
        }
        let mut points = heapless::Vec::<TrajPoint, TRAJ_POINTS>::new();
        while r.next < r.total && !points.is_full() {
            if r.next > 0 {
                if let Err(e) = r.dmp.step(&mut r.state, r.dt_s, Integrator::Euler) {
                    self.rollout = None;
                    return Err(map_dmp(e));
                }
            }
            let p = TrajPoint {
                pos: *r.state.position(),
                vel: *r.state.velocity(),
            };
            let _ = points.push(p);
            r.next += 1;
        }
        Ok(Response::Trajectory {
            step,
            points,
            done: r.next >= r.total,
        })
    }
}
