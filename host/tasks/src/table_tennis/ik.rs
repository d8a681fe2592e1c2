//! Inverse kinematics of the paddle, for the demonstrations (paper sec. 3.3: "five successful
//! strokes observed from another player"; here computed, see [`super::demo`]).
//!
//! Damped least squares with a posture task in the null space (Nakamura's redundancy
//! resolution; Wampler 1986 / Nakamura and Hanafusa 1986 for the damping): the primary task is
//! the paddle's centre at `p_d` and its normal along `n_d` (6 rows, of which the normal's 3 have
//! rank 2), the secondary task pulls the joints towards a nominal posture `q_nom`:
//!
//! `Δq = J⁺ e + (I − J⁺ J) k (q_nom − q)`, `J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹`,
//!
//! with `e = [p_d − p; w (n_d − n)]`, the numerical Jacobian of [`super::robot::paddle_jacobian`],
//! `λ = 0.02`, `k = 0.3`, `w = 0.3 m` (the normal's error weighted like 30 cm of position) and
//! each iterate clamped to the joint limits; after 150 iterations the posture task stops and
//! plain damped least squares polishes the pose to 10⁻⁶ m and 10⁻⁵ in the normal. The joint velocities for a paddle velocity `v` are
//! the damped minimum-norm solution `q̇ = J_pᵀ (J_p J_pᵀ + λ_v² I)⁻¹ v` of the position rows
//! (`λ_v = 10⁻³`).

use super::robot::{paddle, paddle_jacobian, position_limits, DOF};
use super::TtError;
use nalgebra::{SMatrix, SVector};

/// Damping λ of the pseudo-inverse.
pub const IK_DAMPING: f64 = 0.02;
/// Gain `k` of the posture task.
pub const IK_POSTURE_GAIN: f64 = 0.3;
/// Weight `w` of the normal's error, m.
pub const IK_NORMAL_WEIGHT_M: f64 = 0.3;
/// Damping of the joint-velocity solution (small: away from singularities it is exact to
/// about `(λ/σ)²`).
pub const VELOCITY_DAMPING: f64 = 1e-3;
/// Accepted position error of a solution, m.
pub const IK_TOL_POSITION_M: f64 = 1e-6;
/// Accepted normal error of a solution (norm of `n_d − n`, about the angle in rad).
pub const IK_TOL_NORMAL: f64 = 1e-5;

/// Joint angles putting the paddle's centre at `target` with its normal along `normal` (unit
/// vector), starting from and pulled towards `q_nom`. Errors: non-finite input; no convergence
/// within 500 iterations ([`TtError::IkFailed`]).
pub fn solve(
    target: &[f64; 3],
    normal: &[f64; 3],
    q_nom: &[f64; DOF],
) -> Result<[f64; DOF], TtError> {
    if !(target
        .iter()
        .chain(normal)
        .chain(q_nom)
        .all(|v| v.is_finite()))
    {
        return Err(TtError::NotFinite);
    }
    let (lo, hi) = position_limits();
    let mut q = *q_nom;
    for it in 0..500 {
        let p = paddle(&q)?;
        let (jp, jn) = paddle_jacobian(&q)?;
        let mut e = SVector::<f64, 6>::zeros();
        let mut j = SMatrix::<f64, 6, DOF>::zeros();
        for r in 0..3 {
            e[r] = target[r] - p.centre[r];
            e[r + 3] = IK_NORMAL_WEIGHT_M * (normal[r] - p.normal[r]);
            for c in 0..DOF {
                j[(r, c)] = jp[r][c];
                j[(r + 3, c)] = IK_NORMAL_WEIGHT_M * jn[r][c];
            }
        }
        let ep = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
        let en = (e[3] * e[3] + e[4] * e[4] + e[5] * e[5]).sqrt() / IK_NORMAL_WEIGHT_M;
        if ep < IK_TOL_POSITION_M && en < IK_TOL_NORMAL {
            return Ok(q);
        }
        let jjt = j * j.transpose() + SMatrix::<f64, 6, 6>::identity() * IK_DAMPING.powi(2);
        let chol = jjt.cholesky().ok_or(TtError::IkFailed)?;
        let pinv = j.transpose() * chol.inverse();
        // The posture task leaks into the primary one through the damping (J⁺J is not quite a
        // projector); it acts for the first 150 iterations, then pure DLS polishes the pose.
        let gain = if it < 150 { IK_POSTURE_GAIN } else { 0.0 };
        let mut post = SVector::<f64, DOF>::zeros();
        for c in 0..DOF {
            post[c] = gain * (q_nom[c] - q[c]);
        }
        let dq = pinv * e + (SMatrix::<f64, DOF, DOF>::identity() - pinv * j) * post;
        for c in 0..DOF {
            q[c] = (q[c] + dq[c]).clamp(lo[c], hi[c]);
        }
        if !q.iter().all(|v| v.is_finite()) {
            return Err(TtError::IkFailed);
        }
    }
    Err(TtError::IkFailed)
}

/// The damped minimum-norm joint velocities (rad/s) that move the paddle's centre with
/// `velocity` (m/s) at `q`.
pub fn joint_velocity(q: &[f64; DOF], velocity: &[f64; 3]) -> Result<[f64; DOF], TtError> {
    if !velocity.iter().all(|v| v.is_finite()) {
        return Err(TtError::NotFinite);
    }
    let (jp, _) = paddle_jacobian(q)?;
    let j = SMatrix::<f64, 3, DOF>::from_fn(|r, c| jp[r][c]);
    let jjt = j * j.transpose() + SMatrix::<f64, 3, 3>::identity() * VELOCITY_DAMPING.powi(2);
    let chol = jjt.cholesky().ok_or(TtError::IkFailed)?;
    let v = SVector::<f64, 3>::from_column_slice(velocity);
    let qd = j.transpose() * chol.solve(&v);
    Ok(core::array::from_fn(|c| qd[c]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reaches_a_reachable_pose_and_its_velocity() {
        // A pose produced by forward kinematics is reachable by construction.
        let q_true = [0.2, 0.7, 0.1, 1.5, -0.2, 0.3, 0.4];
        let want = paddle(&q_true).unwrap();
        let q_nom = [0.0, 0.5, 0.0, 1.2, 0.0, 0.0, 0.0];
        let q = solve(&want.centre, &want.normal, &q_nom).unwrap();
        let got = paddle(&q).unwrap();
        for r in 0..3 {
            assert!((got.centre[r] - want.centre[r]).abs() < 1e-5);
            assert!((got.normal[r] - want.normal[r]).abs() < 1e-4);
        }
        let v = [0.3, 1.0, 0.2];
        let qd = joint_velocity(&q, &v).unwrap();
        let (jp, _) = paddle_jacobian(&q).unwrap();
        for r in 0..3 {
            let vr: f64 = (0..DOF).map(|c| jp[r][c] * qd[c]).sum();
            assert!((vr - v[r]).abs() < 1e-4, "{vr} {}", v[r]);
        }
    }

    #[test]
    fn unreachable_or_bad_targets_fail() {
        let q_nom = [0.0, 0.5, 0.0, 1.2, 0.0, 0.0, 0.0];
        assert_eq!(
            solve(&[5.0, 0.0, 1.0], &[0.0, 1.0, 0.0], &q_nom),
            Err(TtError::IkFailed)
        );
        assert_eq!(
            solve(&[f64::NAN, 0.0, 1.0], &[0.0, 1.0, 0.0], &q_nom),
            Err(TtError::NotFinite)
        );
    }
}
