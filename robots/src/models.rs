//! The paper's robots as typed constants: [`BARRETT_WAM`], [`KUKA_KR6_R900_SIXX`], [`CBI_ARM`],
//! [`BIOROB`], and the [`Robot`] trait that a URDF-loaded arm on the host implements as well.
//!
//! Every number states its source. Where a manufacturer publishes nothing (the CBi's arm, the
//! BioRob, the WAM's joint velocity limits) the value is an assumption, said so, with the reason.

use crate::kinematics::{fk_chain, JointSpec, KinematicsError, Origin, Pose};
use crate::Limits;
use metaprim_core::Real;

const PI: f64 = core::f64::consts::PI;
const FRAC_PI_2: f64 = core::f64::consts::FRAC_PI_2;
const DEG: f64 = PI / 180.0;

/// An arm: a named serial chain of revolute joints with limits, and a tool frame.
///
/// Object-safe except for the scalar-generic helpers (`where Self: Sized`), so a host can keep
/// `Box<dyn Robot>` of built-in and URDF-loaded arms alike.
pub trait Robot {
    /// The robot's name (as in its URDF `<robot name>`).
    fn name(&self) -> &str;
    /// The joints, base to tool.
    fn joints(&self) -> &[JointSpec];
    /// Name of joint `i`, if it exists.
    fn joint_name(&self, i: usize) -> Option<&str>;
    /// Fixed transform from the last joint to the tool (flange, launcher or hand).
    fn tool(&self) -> &Origin;

    /// Degrees of freedom.
    fn dof(&self) -> usize {
        self.joints().len()
    }

    /// Tool pose in the base frame at joint angles `q` (radians).
    fn fk<T: Real>(&self, q: &[T]) -> Result<Pose<T>, KinematicsError>
    where
        Self: Sized,
    {
        fk_chain(self.joints(), self.tool(), q, |_, _| {})
    }

    /// Clamps `q` to the position limits in place (NaN to the middle of the range, as
    /// [`Limits::clamp`]); returns whether anything changed.
    fn clamp_positions<T: Real>(&self, q: &mut [T]) -> Result<bool, KinematicsError>
    where
        Self: Sized,
    {
        clamp_slice(self.joints(), q, |j| (j.lower_rad, j.upper_rad))
    }

    /// Clamps joint velocities `qd` to `±velocity_rad_s` in place; returns whether anything
    /// changed.
    fn clamp_velocities<T: Real>(&self, qd: &mut [T]) -> Result<bool, KinematicsError>
    where
        Self: Sized,
    {
        clamp_slice(self.joints(), qd, |j| (-j.velocity_rad_s, j.velocity_rad_s))
    }
}

fn clamp_slice<T: Real>(
    joints: &[JointSpec],
    v: &mut [T],
    range: impl Fn(&JointSpec) -> (f64, f64),
) -> Result<bool, KinematicsError> {
    if v.len() != joints.len() {
        return Err(KinematicsError::WrongDof {
            expected: joints.len(),
            got: v.len(),
        });
    }
    let mut changed = false;
    for (j, x) in joints.iter().zip(v.iter_mut()) {
        let (lo, hi) = range(j);
        let l = Limits {
            lo: [T::from_f64(lo)],
            hi: [T::from_f64(hi)],
        };
        let mut one = [*x];
        changed |= l.clamp(&mut one);
        *x = one[0];
    }
    Ok(changed)
}

/// A built-in robot with `N` joints, as `const` data.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotModel<const N: usize> {
    /// Name, also the URDF `<robot name>`.
    pub name: &'static str,
    /// Joint names (URDF `<joint name>`).
    pub joint_names: [&'static str; N],
    /// The joints, base to tool.
    pub joints: [JointSpec; N],
    /// Last joint to tool.
    pub tool: Origin,
}

impl<const N: usize> RobotModel<N> {
    /// Position limits as a [`Limits`] table (what the firmware clamps with).
    pub fn position_limits<T: Real>(&self) -> Limits<T, N> {
        Limits {
            lo: core::array::from_fn(|i| T::from_f64(self.joints[i].lower_rad)),
            hi: core::array::from_fn(|i| T::from_f64(self.joints[i].upper_rad)),
        }
    }

    /// Velocity limits as a symmetric [`Limits`] table, rad/s.
    pub fn velocity_limits<T: Real>(&self) -> Limits<T, N> {
        Limits {
            lo: core::array::from_fn(|i| T::from_f64(-self.joints[i].velocity_rad_s)),
            hi: core::array::from_fn(|i| T::from_f64(self.joints[i].velocity_rad_s)),
        }
    }

    /// Forward kinematics on a fixed-size joint vector (cannot fail on length).
    pub fn fk_array<T: Real>(&self, q: &[T; N]) -> Result<Pose<T>, KinematicsError> {
        fk_chain(&self.joints, &self.tool, q, |_, _| {})
    }
}

impl<const N: usize> Robot for RobotModel<N> {
    fn name(&self) -> &str {
        self.name
    }
    fn joints(&self) -> &[JointSpec] {
        &self.joints
    }
    fn joint_name(&self, i: usize) -> Option<&str> {
        self.joint_names.get(i).copied()
    }
    fn tool(&self) -> &Origin {
        &self.tool
    }
}

const fn z_joint(origin: Origin, lower_rad: f64, upper_rad: f64, velocity_rad_s: f64) -> JointSpec {
    JointSpec {
        origin,
        axis: [0.0, 0.0, 1.0],
        lower_rad,
        upper_rad,
        velocity_rad_s,
    }
}

const fn joint(
    origin: Origin,
    axis: [f64; 3],
    lower_rad: f64,
    upper_rad: f64,
    velocity_rad_s: f64,
) -> JointSpec {
    JointSpec {
        origin,
        axis,
        lower_rad,
        upper_rad,
        velocity_rad_s,
    }
}

/// Height of the WAM's shoulder (J1/J2 axes' intersection) above its base plate, metres.
/// Source: Barrett's WAM kinematics as used in the SL simulator (`ZSFE = 0.346`), which matches
/// the 346 mm in Barrett's WAM outline drawing.
pub const WAM_SHOULDER_HEIGHT_M: f64 = 0.346;

/// Barrett WAM, 7 DoF (the paper's simulated and real dart thrower, section 3.2).
///
/// Kinematics: Barrett's standard Denavit-Hartenberg table (WAM User Manual, "D-H Parameters",
/// 7-DoF arm; the same table is in DQ Robotics' `WAM.h` and SL):
///
/// | i | a_i (m) | α_i     | d_i (m) |
/// |---|---------|---------|---------|
/// | 1 | 0       | -π/2    | 0       |
/// | 2 | 0       |  π/2    | 0       |
/// | 3 | 0.045   | -π/2    | 0.55    |
/// | 4 | -0.045  |  π/2    | 0       |
/// | 5 | 0       | -π/2    | 0.30    |
/// | 6 | 0       |  π/2    | 0       |
/// | 7 | 0       | 0       | 0.0609  |
///
/// converted with [`Origin::dh`]; the base is lifted by [`WAM_SHOULDER_HEIGHT_M`]. At q = 0 the
/// arm points straight up and the flange is 0.55 + 0.30 + 0.0609 = 0.9109 m above the shoulder.
///
/// Position limits: Barrett WAM datasheet / User Manual joint ranges, J1 ±2.6, J2 ±2.0,
/// J3 ±2.8, J4 -0.9..3.1, J5 -4.76..1.24, J6 ±1.6, J7 ±3.0 rad.
/// Velocity limits: **not published by Barrett** (the datasheet only gives a 3 m/s end-effector
/// speed). Assumed: 4 rad/s for the shoulder and elbow (J1-J4, driven through cable
/// reductions) and 8 rad/s for the lighter wrist (J5-J7); large enough for a dart throw, as the
/// paper's WAM does throw. Replace them through a URDF if your controller's limits differ.
pub const BARRETT_WAM: RobotModel<7> = RobotModel {
    name: "barrett_wam",
    joint_names: [
        "wam_j1", "wam_j2", "wam_j3", "wam_j4", "wam_j5", "wam_j6", "wam_j7",
    ],
    joints: [
        z_joint(Origin::xyz(0.0, 0.0, WAM_SHOULDER_HEIGHT_M), -2.6, 2.6, 4.0),
        z_joint(Origin::dh(0.0, -FRAC_PI_2, 0.0), -2.0, 2.0, 4.0),
        z_joint(Origin::dh(0.0, FRAC_PI_2, 0.0), -2.8, 2.8, 4.0),
        z_joint(Origin::dh(0.045, -FRAC_PI_2, 0.55), -0.9, 3.1, 4.0),
        z_joint(Origin::dh(-0.045, FRAC_PI_2, 0.0), -4.76, 1.24, 8.0),
        z_joint(Origin::dh(0.0, -FRAC_PI_2, 0.30), -1.6, 1.6, 8.0),
        z_joint(Origin::dh(0.0, FRAC_PI_2, 0.0), -3.0, 3.0, 8.0),
    ],
    tool: Origin::dh(0.0, 0.0, 0.0609),
};

/// Kuka KR 6 R900 sixx (KR AGILUS), 6 DoF. The paper says only "Kuka KR 6"; we take the
/// KR 6 R900 sixx because it is the KR 6 with a complete public kinematic description.
///
/// Kinematics and limits: KUKA's KR AGILUS sixx specification (reach 901.5 mm, axis ranges
/// A1 ±170°, A2 -190°..+45°, A3 -120°..+156°, A4 ±185°, A5 ±120°, A6 ±350°; speeds 360, 300,
/// 360, 381, 388, 615 °/s), as transcribed into ROS-Industrial's
/// `kuka_kr6_support/urdf/kr6r900sixx_macro.xacro`: A1 at 0.400 m height (axis -z), A2 0.025 m
/// ahead of A1, upper arm 0.455 m, A3-to-A4 offset 0.035 m up, forearm 0.420 m, A5-to-flange
/// 0.080 m; the tool frame is KUKA's `$FLANGE` (rotated 90° about y). At q = 0 the arm points
/// forward (+x) and the flange is at (0.980, 0, 0.435) m.
pub const KUKA_KR6_R900_SIXX: RobotModel<6> = RobotModel {
    name: "kuka_kr6_r900_sixx",
    joint_names: [
        "joint_a1", "joint_a2", "joint_a3", "joint_a4", "joint_a5", "joint_a6",
    ],
    joints: [
        joint(
            Origin::xyz(0.0, 0.0, 0.400),
            [0.0, 0.0, -1.0],
            -170.0 * DEG,
            170.0 * DEG,
            360.0 * DEG,
        ),
        joint(
            Origin::xyz(0.025, 0.0, 0.0),
            [0.0, 1.0, 0.0],
            -190.0 * DEG,
            45.0 * DEG,
            300.0 * DEG,
        ),
        joint(
            Origin::xyz(0.455, 0.0, 0.0),
            [0.0, 1.0, 0.0],
            -120.0 * DEG,
            156.0 * DEG,
            360.0 * DEG,
        ),
        joint(
            Origin::xyz(0.0, 0.0, 0.035),
            [-1.0, 0.0, 0.0],
            -185.0 * DEG,
            185.0 * DEG,
            381.0 * DEG,
        ),
        joint(
            Origin::xyz(0.420, 0.0, 0.0),
            [0.0, 1.0, 0.0],
            -120.0 * DEG,
            120.0 * DEG,
            388.0 * DEG,
        ),
        joint(
            Origin::xyz(0.080, 0.0, 0.0),
            [-1.0, 0.0, 0.0],
            -350.0 * DEG,
            350.0 * DEG,
            615.0 * DEG,
        ),
    ],
    tool: Origin::new([0.0; 3], [0.0, FRAC_PI_2, 0.0]),
};

/// Standing height of CB/CBi, metres (Cheng et al. 2007, "CB: a humanoid research platform for
/// exploring neuroscience", Advanced Robotics 21(10): 1.55 m, 92 kg, 50 DoF, 7-DoF arms).
pub const CBI_HEIGHT_M: f64 = 1.55;

/// Shoulder height of CBi above the floor, metres: **assumed** 0.818 × height (Winter's
/// anthropometric segment table, "Biomechanics and Motor Control of Human Movement"), because
/// CBi was built to human proportions and SARCOS publishes no drawing.
pub const CBI_SHOULDER_HEIGHT_M: f64 = 0.818 * CBI_HEIGHT_M;

/// The right arm of the JST-ICORP/SARCOS humanoid CBi, 7 DoF, base frame at the shoulder.
///
/// Published: 7 DoF per arm, hydraulic, human-sized (Cheng et al. 2007). **Unpublished, assumed**:
/// the link lengths, from Winter's anthropometric ratios at the robot's 1.55 m height (upper arm
/// 0.186 H = 0.288 m, forearm 0.146 H = 0.226 m, wrist to the grasp point of a dart half the hand,
/// 0.054 H = 0.084 m); a human joint order (shoulder flexion about y, abduction about x, humeral
/// rotation about z, elbow flexion about y, forearm rotation about z, wrist flexion about y, wrist
/// deviation about x); human ranges of motion rounded (shoulder flexion -60°..180°, elbow
/// 0..145°, ...) and joint speeds of 12 rad/s (an assumption: human elbows reach 15-20 rad/s in
/// throwing, and CBi's hydraulic drives were built for human-like speed; a dart thrown from CBi's
/// short forearm needs about this much).
/// At q = 0 the arm hangs straight down (-z): the hand is 0.598 m below the shoulder.
pub const CBI_ARM: RobotModel<7> = RobotModel {
    name: "sarcos_cbi_right_arm",
    joint_names: [
        "shoulder_flexion",
        "shoulder_abduction",
        "humeral_rotation",
        "elbow_flexion",
        "forearm_rotation",
        "wrist_flexion",
        "wrist_deviation",
    ],
    joints: [
        joint(
            Origin::IDENTITY,
            [0.0, -1.0, 0.0],
            -60.0 * DEG,
            180.0 * DEG,
            12.0,
        ),
        joint(
            Origin::IDENTITY,
            [-1.0, 0.0, 0.0],
            -10.0 * DEG,
            120.0 * DEG,
            12.0,
        ),
        joint(
            Origin::IDENTITY,
            [0.0, 0.0, 1.0],
            -90.0 * DEG,
            90.0 * DEG,
            12.0,
        ),
        joint(
            Origin::xyz(0.0, 0.0, -0.186 * CBI_HEIGHT_M),
            [0.0, -1.0, 0.0],
            0.0,
            145.0 * DEG,
            12.0,
        ),
        joint(
            Origin::IDENTITY,
            [0.0, 0.0, 1.0],
            -90.0 * DEG,
            90.0 * DEG,
            12.0,
        ),
        joint(
            Origin::xyz(0.0, 0.0, -0.146 * CBI_HEIGHT_M),
            [0.0, -1.0, 0.0],
            -70.0 * DEG,
            80.0 * DEG,
            12.0,
        ),
        joint(
            Origin::IDENTITY,
            [1.0, 0.0, 0.0],
            -20.0 * DEG,
            30.0 * DEG,
            12.0,
        ),
    ],
    tool: Origin::xyz(0.0, 0.0, -0.054 * CBI_HEIGHT_M),
};

/// BioRob X4, the compliant, cable-driven 4-DoF arm of section 3.4 (Lens et al. 2010,
/// "BioRob-Arm: A Quickly Deployable and Intrinsically Safe, Light-Weight Robot Arm for Service
/// Robotics Applications", ISR/ROBOTIK).
///
/// Published: 4 DoF (a base yaw and three parallel pitch joints: shoulder, elbow, wrist), a
/// reach of about 1 m, elastic cable drives. **Unpublished, assumed**: shoulder 0.15 m above the
/// base, upper arm 0.40 m, forearm 0.40 m, wrist to tool 0.15 m (together the ~1 m reach);
/// ranges ±180° for the yaw, ±120° for the pitches (the drawings show no hard stop closer); speeds
/// of 4 rad/s (the light links, ~0.5 kg moving mass, and the tendon motors allow fast throws; the
/// paper's ball throws need a few rad/s). At q = 0 the arm points straight up: the tool is
/// 1.10 m above the base.
pub const BIOROB: RobotModel<4> = RobotModel {
    name: "biorob_x4",
    joint_names: ["base_yaw", "shoulder_pitch", "elbow_pitch", "wrist_pitch"],
    joints: [
        joint(Origin::IDENTITY, [0.0, 0.0, 1.0], -PI, PI, 4.0),
        joint(
            Origin::xyz(0.0, 0.0, 0.15),
            [0.0, 1.0, 0.0],
            -120.0 * DEG,
            120.0 * DEG,
            4.0,
        ),
        joint(
            Origin::xyz(0.0, 0.0, 0.40),
            [0.0, 1.0, 0.0],
            -120.0 * DEG,
            120.0 * DEG,
            4.0,
        ),
        joint(
            Origin::xyz(0.0, 0.0, 0.40),
            [0.0, 1.0, 0.0],
            -120.0 * DEG,
            120.0 * DEG,
            4.0,
        ),
    ],
    tool: Origin::xyz(0.0, 0.0, 0.15),
};
