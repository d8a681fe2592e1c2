//! Serial-chain forward kinematics in the URDF convention, generic over [`Real`].
//!
//! A chain is a list of revolute joints. Joint `i` has a fixed *origin* (a translation `xyz` and
//! a fixed rotation `rpy`, both relative to the frame of joint `i-1`, exactly URDF's
//! `<origin xyz rpy>`), followed by a rotation by `q_i` about its unit `axis` (URDF's `<axis>`).
//! The tool frame is one more fixed origin after the last joint. Standard Denavit-Hartenberg
//! parameters convert exactly into this form ([`Origin::dh`]), so models published as DH tables
//! and models published as URDF share one code path, and a URDF export is lossless.
//!
//! Parameters are `f64` constants; the kinematics run in any [`Real`] (`f32` on a board, `f64`
//! on a PC) by converting each parameter once per call.

use metaprim_core::Real;

/// A fixed rigid transform in URDF form: translation `xyz_m` (metres) then the fixed rotation
/// `rpy_rad` (roll about x, pitch about y, yaw about z, composed as `Rz(yaw)·Ry(pitch)·Rx(roll)`,
/// URDF's convention).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Origin {
    /// Translation in the parent frame, metres.
    pub xyz_m: [f64; 3],
    /// Fixed rotation (roll, pitch, yaw), radians.
    pub rpy_rad: [f64; 3],
}

impl Origin {
    /// The identity transform.
    pub const IDENTITY: Origin = Origin {
        xyz_m: [0.0; 3],
        rpy_rad: [0.0; 3],
    };

    /// A translation only.
    pub const fn xyz(x: f64, y: f64, z: f64) -> Origin {
        Origin {
            xyz_m: [x, y, z],
            rpy_rad: [0.0; 3],
        }
    }

    /// A translation followed by a fixed rotation.
    pub const fn new(xyz_m: [f64; 3], rpy_rad: [f64; 3]) -> Origin {
        Origin { xyz_m, rpy_rad }
    }

    /// The fixed part of one link of a *standard* Denavit-Hartenberg table,
    /// `Tz(d)·Tx(a)·Rx(alpha)`. With `A_i = Rz(θ_i)·Tz(d_i)·Tx(a_i)·Rx(α_i)` the chain
    /// `A_1·A_2·…` regroups as `Rz(θ_1)·[Tz(d_1)Tx(a_1)Rx(α_1)]·Rz(θ_2)·…`, so the origin of
    /// joint `i+1` (axis z) is `dh(a_i, alpha_i, d_i)` and the tool origin is the last link's.
    pub const fn dh(a_m: f64, alpha_rad: f64, d_m: f64) -> Origin {
        Origin {
            xyz_m: [a_m, 0.0, d_m],
            rpy_rad: [alpha_rad, 0.0, 0.0],
        }
    }
}

/// One revolute joint: where it sits on its parent link, what it turns about, and how far and how
/// fast it may move.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointSpec {
    /// Fixed transform from the previous joint's frame (or the robot base) to this joint.
    pub origin: Origin,
    /// Rotation axis in this joint's frame (need not be normalised; must be non-zero).
    pub axis: [f64; 3],
    /// Lower position limit, radians.
    pub lower_rad: f64,
    /// Upper position limit, radians.
    pub upper_rad: f64,
    /// Velocity limit (symmetric), rad/s.
    pub velocity_rad_s: f64,
}

/// Why a forward-kinematics call could not produce a pose.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum KinematicsError {
    /// The joint vector's length differs from the chain's degrees of freedom.
    WrongDof {
        /// The chain's degrees of freedom.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A joint angle is NaN or infinite.
    NotFinite,
    /// A joint axis is zero or not finite.
    BadAxis,
}

impl core::fmt::Display for KinematicsError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            KinematicsError::WrongDof { expected, got } => {
                write!(f, "expected {expected} joint values, got {got}")
            }
            KinematicsError::NotFinite => f.write_str("joint value is NaN or infinite"),
            KinematicsError::BadAxis => f.write_str("joint axis is zero or not finite"),
        }
    }
}

impl core::error::Error for KinematicsError {}

/// A rigid transform: rotation matrix (row-major) and translation (metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose<T> {
    /// Rotation matrix, `rot[row][col]`.
    pub rot: [[T; 3]; 3],
    /// Translation, metres.
    pub pos: [T; 3],
}

impl<T: Real> Pose<T> {
    /// The identity pose.
    pub fn identity() -> Self {
        let (o, z) = (T::ONE, T::ZERO);
        Pose {
            rot: [[o, z, z], [z, o, z], [z, z, o]],
            pos: [z; 3],
        }
    }

    /// The pose of a fixed [`Origin`].
    pub fn from_origin(o: &Origin) -> Self {
        let [r, p, y] = o.rpy_rad.map(T::from_f64);
        let (sr, cr, sp, cp, sy, cy) = (r.sin(), r.cos(), p.sin(), p.cos(), y.sin(), y.cos());
        // Rz(y)·Ry(p)·Rx(r)
        let rot = [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ];
        Pose {
            rot,
            pos: o.xyz_m.map(T::from_f64),
        }
    }

    /// A rotation by `angle` about the unit vector `u` (Rodrigues' formula).
    pub fn rotation_about(u: [T; 3], angle: T) -> Self {
        let (s, c) = (angle.sin(), angle.cos());
        let v = T::ONE - c;
        let [x, y, z] = u;
        let rot = [
            [c + x * x * v, x * y * v - z * s, x * z * v + y * s],
            [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
            [z * x * v - y * s, z * y * v + x * s, c + z * z * v],
        ];
        Pose {
            rot,
            pos: [T::ZERO; 3],
        }
    }

    /// `self · other`: `other` expressed in `self`'s parent frame.
    pub fn compose(&self, other: &Pose<T>) -> Pose<T> {
        let mut rot = [[T::ZERO; 3]; 3];
        let mut pos = self.pos;
        for i in 0..3 {
            for j in 0..3 {
                let mut acc = T::ZERO;
                for k in 0..3 {
                    acc += self.rot[i][k] * other.rot[k][j];
                }
                rot[i][j] = acc;
                pos[i] += self.rot[i][j] * other.pos[j];
            }
        }
        Pose { rot, pos }
    }

    /// Applies the pose to a point.
    pub fn transform_point(&self, p: [T; 3]) -> [T; 3] {
        let mut out = self.pos;
        for i in 0..3 {
            for j in 0..3 {
                out[i] += self.rot[i][j] * p[j];
            }
        }
        out
    }
}

/// The unit axis of a joint in `T`, or [`KinematicsError::BadAxis`].
fn unit_axis<T: Real>(axis: &[f64; 3]) -> Result<[T; 3], KinematicsError> {
    let n2 = axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2];
    if !n2.is_finite() || n2 <= 0.0 {
        return Err(KinematicsError::BadAxis);
    }
    let n = <f64 as Real>::sqrt(n2);
    Ok(axis.map(|a| T::from_f64(a / n)))
}

/// Forward kinematics of a chain: the tool pose in the base frame for joint angles `q` (radians).
/// `on_frame(i, pose)` is called with the pose of each joint frame `i` (after its rotation) and
/// finally with `i = joints.len()` for the tool; pass `|_, _| {}` if not needed (drawing the arm
/// uses it).
pub fn fk_chain<T: Real>(
    joints: &[JointSpec],
    tool: &Origin,
    q: &[T],
    mut on_frame: impl FnMut(usize, &Pose<T>),
) -> Result<Pose<T>, KinematicsError> {
    if q.len() != joints.len() {
        return Err(KinematicsError::WrongDof {
            expected: joints.len(),
            got: q.len(),
        });
    }
    if q.iter().any(|v| !v.is_finite()) {
        return Err(KinematicsError::NotFinite);
    }
    let mut pose = Pose::identity();
    for (i, (j, &qi)) in joints.iter().zip(q).enumerate() {
        let u = unit_axis::<T>(&j.axis)?;
        pose = pose
            .compose(&Pose::from_origin(&j.origin))
            .compose(&Pose::rotation_about(u, qi));
        on_frame(i, &pose);
    }
    pose = pose.compose(&Pose::from_origin(tool));
    on_frame(joints.len(), &pose);
    Ok(pose)
}
