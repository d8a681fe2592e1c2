//! The robot: the 7-DoF Barrett WAM of `metaprim-robots` ([`BARRETT_WAM`]: forward kinematics,
//! joint position and velocity limits) on a pedestal behind the robot's end of the table, with
//! a paddle fixed to its flange.
//!
//! Placement (a choice; the paper's real WAM hangs from the ceiling, an upright arm is simpler
//! to picture and reaches the same region): the base plate is at [`BASE_XYZ_M`] = (0, −2.20,
//! 0.75) m, 0.83 m behind the end line, turned by [`BASE_YAW_RAD`] = +90° about `z` so that the
//! WAM's base `x` axis (the direction the arm leans at positive J2) points along world `+y`,
//! towards the opponent. The shoulder is then 0.346 m higher, at 1.096 m, about the height of
//! the balls at the hitting plane.
//!
//! Paddle (a choice): a disc of radius [`PADDLE_RADIUS_M`] = 7.5 cm (a blade of about 15 cm, as
//! ITTF rackets; the paper gives no size) whose centre sits [`PADDLE_OFFSET_M`] = 16 cm out
//! along the flange's `z` axis (a 8.5 cm handle plus the radius), and whose face normal is the
//! flange's `x` axis. The wrist roll J7 therefore turns the face about the handle.

use super::TtError;
use core::f64::consts::FRAC_PI_2;
use metaprim_robots::{fk_chain, Pose, BARRETT_WAM};
use std::sync::OnceLock;

/// The WAM's chain with its fixed transforms evaluated once: the base in the world composed
/// with J1's origin, each later joint's origin, the tool, and the joint axes. The forward
/// kinematics of [`flange`] then costs one `sin_cos` and two pose products per joint instead
/// of the eight trigonometric calls per joint of [`fk_chain`] (which re-evaluates every fixed
/// `rpy`); a test checks it against [`BARRETT_WAM`]'s `fk_array` to 10⁻¹².
struct Chain {
    origins: [Pose<f64>; DOF],
    axes: [[f64; 3]; DOF],
    tool: Pose<f64>,
}

fn chain() -> &'static Chain {
    static CHAIN: OnceLock<Chain> = OnceLock::new();
    CHAIN.get_or_init(|| {
        let mut origins: [Pose<f64>; DOF] =
            core::array::from_fn(|i| Pose::from_origin(&BARRETT_WAM.joints[i].origin));
        origins[0] = base().compose(&origins[0]);
        let axes = core::array::from_fn(|i| {
            let a = BARRETT_WAM.joints[i].axis;
            let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
            a.map(|v| v / n)
        });
        Chain {
            origins,
            axes,
            tool: Pose::from_origin(&BARRETT_WAM.tool),
        }
    })
}

/// Number of joints.
pub const DOF: usize = 7;
/// World position of the WAM's base plate, m (module docs).
pub const BASE_XYZ_M: [f64; 3] = [0.0, -2.20, 0.75];
/// Yaw of the WAM's base about world `z`, rad (module docs).
pub const BASE_YAW_RAD: f64 = FRAC_PI_2;
/// The paddle's centre in the flange frame, m (module docs).
pub const PADDLE_OFFSET_M: [f64; 3] = [0.0, 0.0, 0.16];
/// The paddle's radius, m (module docs).
pub const PADDLE_RADIUS_M: f64 = 0.075;

/// Where the paddle is: its centre (m, world) and its unit face normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaddlePose {
    /// Centre of the disc, m.
    pub centre: [f64; 3],
    /// Unit normal of the face (the flange's `x` axis).
    pub normal: [f64; 3],
}

/// The base pose in the world (translation then yaw).
fn base() -> Pose<f64> {
    let (s, c) = BASE_YAW_RAD.sin_cos();
    Pose {
        rot: [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]],
        pos: BASE_XYZ_M,
    }
}

/// The flange pose in the world for joint angles `q` (rad). Errors: non-finite `q`.
pub fn flange(q: &[f64; DOF]) -> Result<Pose<f64>, TtError> {
    if !q.iter().all(|v| v.is_finite()) {
        return Err(TtError::Kinematics);
    }
    let c = chain();
    let mut pose = turn(&c.origins[0], c.axes[0], q[0]);
    for i in 1..DOF {
        pose = turn(&pose.compose(&c.origins[i]), c.axes[i], q[i]);
    }
    Ok(pose.compose(&c.tool))
}

/// `pose · rotation(axis, angle)`; about `z` (every WAM joint) by mixing two columns.
#[inline]
fn turn(pose: &Pose<f64>, axis: [f64; 3], angle: f64) -> Pose<f64> {
    if axis != [0.0, 0.0, 1.0] {
        return pose.compose(&Pose::rotation_about(axis, angle));
    }
    let (s, c) = angle.sin_cos();
    let mut out = *pose;
    for r in 0..3 {
        let (x, y) = (pose.rot[r][0], pose.rot[r][1]);
        out.rot[r][0] = c * x + s * y;
        out.rot[r][1] = -s * x + c * y;
    }
    out
}

/// The paddle's centre and normal for joint angles `q` (rad). Errors: non-finite `q`.
pub fn paddle(q: &[f64; DOF]) -> Result<PaddlePose, TtError> {
    let f = flange(q)?;
    Ok(PaddlePose {
        centre: f.transform_point(PADDLE_OFFSET_M),
        normal: [f.rot[0][0], f.rot[1][0], f.rot[2][0]],
    })
}

/// Points to draw the arm (Fig. 12): the base plate, each joint frame's origin (J1..J7), the
/// flange and the paddle's centre, in the world, m.
pub fn arm_points(q: &[f64; DOF]) -> Result<[[f64; 3]; DOF + 3], TtError> {
    let b = base();
    let mut pts = [[0.0; 3]; DOF + 3];
    pts[0] = BASE_XYZ_M;
    let tool = fk_chain(&BARRETT_WAM.joints, &BARRETT_WAM.tool, q, |i, pose| {
        if i < DOF {
            pts[i + 1] = b.transform_point(pose.pos);
        }
    })
    .map_err(|_| TtError::Kinematics)?;
    let f = b.compose(&tool);
    pts[DOF + 1] = f.pos;
    pts[DOF + 2] = f.transform_point(PADDLE_OFFSET_M);
    Ok(pts)
}

/// The Jacobians `(d centre/dq, d normal/dq)`, each `[row][joint]`.
pub type PaddleJacobian = ([[f64; DOF]; 3], [[f64; DOF]; 3]);

/// Numerical Jacobians (central differences, step 10⁻⁶ rad) of the paddle's centre and normal
/// with respect to the joints: `(d centre/dq, d normal/dq)`, each `[row][joint]`.
pub fn paddle_jacobian(q: &[f64; DOF]) -> Result<PaddleJacobian, TtError> {
    const H: f64 = 1e-6;
    let mut jp = [[0.0; DOF]; 3];
    let mut jn = [[0.0; DOF]; 3];
    for j in 0..DOF {
        let mut qp = *q;
        let mut qm = *q;
        qp[j] += H;
        qm[j] -= H;
        let (a, b) = (paddle(&qp)?, paddle(&qm)?);
        for r in 0..3 {
            jp[r][j] = (a.centre[r] - b.centre[r]) / (2.0 * H);
            jn[r][j] = (a.normal[r] - b.normal[r]) / (2.0 * H);
        }
    }
    Ok((jp, jn))
}

/// The joint position limits `(lo, hi)`, rad (from [`BARRETT_WAM`]).
pub fn position_limits() -> ([f64; DOF], [f64; DOF]) {
    let l = BARRETT_WAM.position_limits::<f64>();
    (l.lo, l.hi)
}

/// The joint velocity limits (symmetric), rad/s (from [`BARRETT_WAM`]).
pub fn velocity_limits() -> [f64; DOF] {
    BARRETT_WAM.velocity_limits::<f64>().hi
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn upright_arm_and_paddle_frame() {
        let q = [0.0; DOF];
        let p = paddle(&q).unwrap();
        // Straight up: shoulder at base + 0.346, flange 0.9109 above it, paddle 0.16 more.
        let z = BASE_XYZ_M[2] + 0.346 + 0.9109 + 0.16;
        assert!((p.centre[2] - z).abs() < 1e-9, "{:?}", p.centre);
        assert!((p.centre[0] - BASE_XYZ_M[0]).abs() < 1e-9);
        let n = p.normal;
        assert!((n[0] * n[0] + n[1] * n[1] + n[2] * n[2] - 1.0).abs() < 1e-12);
        let pts = arm_points(&q).unwrap();
        for r in 0..3 {
            assert!((pts[DOF + 2][r] - p.centre[r]).abs() < 1e-12);
        }
        // J2 positive leans the arm towards the opponent (+y).
        let mut q2 = q;
        q2[1] = 0.5;
        assert!(paddle(&q2).unwrap().centre[1] > BASE_XYZ_M[1] + 0.3);
    }

    #[test]
    fn cached_chain_matches_the_robot_crate() {
        for k in 0..50 {
            let q: [f64; DOF] = core::array::from_fn(|i| ((k * 7 + i) as f64 * 0.37).sin() * 2.0);
            let want = base().compose(&BARRETT_WAM.fk_array(&q).unwrap());
            let got = flange(&q).unwrap();
            for r in 0..3 {
                assert!((want.pos[r] - got.pos[r]).abs() < 1e-12);
                for c in 0..3 {
                    assert!((want.rot[r][c] - got.rot[r][c]).abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn jacobian_matches_a_small_motion() {
        let q = [0.3, 0.6, -0.2, 1.4, 0.1, -0.3, 0.5];
        let (jp, jn) = paddle_jacobian(&q).unwrap();
        let dq = [1e-4, -2e-4, 3e-4, 1e-4, -1e-4, 2e-4, -3e-4];
        let mut q1 = q;
        for j in 0..DOF {
            q1[j] += dq[j];
        }
        let (a, b) = (paddle(&q).unwrap(), paddle(&q1).unwrap());
        for r in 0..3 {
            let lin_p: f64 = (0..DOF).map(|j| jp[r][j] * dq[j]).sum();
            let lin_n: f64 = (0..DOF).map(|j| jn[r][j] * dq[j]).sum();
            // Second-order terms: |dq|² ≈ 2·10⁻⁷.
            assert!((b.centre[r] - a.centre[r] - lin_p).abs() < 1e-6);
            assert!((b.normal[r] - a.normal[r] - lin_n).abs() < 1e-6);
        }
        assert_eq!(paddle(&[f64::NAN; DOF]), Err(TtError::Kinematics));
    }
}
