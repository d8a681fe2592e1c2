//! The arm of a dart thrower: its three throwing joints reduced to the vertical plane
//! ([`PlanarArm`], derived from any 3D [`Robot`]: a built-in model or one loaded from URDF), the
//! fixed set-up of each of the paper's robots ([`DartRobot`], [`DartSetup`], [`Release`]), and
//! the clamp of the task's meta-parameters to what the arm can do ([`clamp_meta`]).
//!
//! Fails ([`ArmError`], inside [`DartsError::Arm`]) when a model's throwing joints are missing,
//! out of order, or do not turn in one vertical plane; reading a URDF fails with
//! [`DartUrdfError`].

use super::demonstration::HumanThrow;
use super::DartsError;
use crate::robot_urdf::{UrdfError, UrdfRobot};
use metaprim_robots::{fk_chain, KinematicsError, Robot, BARRETT_WAM, CBI_ARM, KUKA_KR6_R900_SIXX};
use std::path::Path;

/// Why a robot cannot be reduced to the planar three-joint thrower.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum ArmError {
    /// The chain has `dof` moving joints; the throwing joints need at least `needed`.
    TooFewJoints {
        /// Moving joints of the chain.
        dof: usize,
        /// Joints the throwing joints need (3, or the largest index given + 1).
        needed: usize,
    },
    /// No moving joint of the chain has this name.
    NoSuchJoint(String),
    /// The throwing joints (indices in the chain) are not distinct and ordered base to tip.
    NotInChainOrder([usize; 3]),
    /// The held posture has `got` values for a chain of `expected` joints.
    WrongHold {
        /// The chain's moving joints.
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// A throwing joint's axis is not normal to the vertical `x`-`z` throwing plane (along the
    /// world `y` axis) at the reference posture, so the joint would not turn the arm in it.
    AxisNotNormalToPlane {
        /// Index of the joint in the chain.
        joint: usize,
        /// Its name.
        name: String,
        /// Its unit axis in the world frame at the reference posture.
        axis_world: [f64; 3],
    },
    /// The tool's z axis (the launcher's groove) is not in the throwing plane, needed for a
    /// launcher release.
    ToolNotInPlane {
        /// Length of the tool's unit z axis projected on the plane (1 if it lies in it).
        in_plane_length: f64,
    },
    /// Forward kinematics refused the chain (a zero axis, a NaN in the held posture).
    Kinematics(KinematicsError),
}

impl std::fmt::Display for ArmError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ArmError::TooFewJoints { dof, needed } => write!(
                f,
                "the chain has {dof} moving joints, the throwing joints need {needed}"
            ),
            ArmError::NoSuchJoint(n) => write!(f, "the chain has no moving joint named {n:?}"),
            ArmError::NotInChainOrder(a) => write!(
                f,
                "throwing joints {a:?} must be distinct and ordered from the base to the tip"
            ),
            ArmError::WrongHold { expected, got } => {
                write!(f, "held posture has {got} values for {expected} joints")
            }
            ArmError::AxisNotNormalToPlane {
                joint,
                name,
                axis_world,
            } => write!(
                f,
                "joint {joint} ({name}) turns about {axis_world:?} in the world, not about the \
                 normal (0, ±1, 0) of the vertical throwing plane"
            ),
            ArmError::ToolNotInPlane { in_plane_length } => write!(
                f,
                "the tool's z axis is not in the throwing plane (projected length \
                 {in_plane_length}); the launcher needs it there"
            ),
            ArmError::Kinematics(e) => write!(f, "forward kinematics: {e}"),
        }
    }
}

impl std::error::Error for ArmError {}

impl From<ArmError> for DartsError {
    fn from(e: ArmError) -> Self {
        DartsError::Arm(e)
    }
}

/// Which three moving joints of a robot throw: the planar shoulder, elbow and wrist, base to
/// tip. Indices count moving joints only (as [`Robot::joints`]; a URDF's fixed joints are folded
/// away).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ThrowingJoints<'a> {
    /// The joints named like the throwing joints of the built-in model the set-up is based on
    /// ([`DartRobot::throwing_joint_names`]): right for a URDF exported from that model, or one
    /// that keeps its joint names (ROS-Industrial's KR 6 URDF names its axes `joint_a1`…).
    #[default]
    SameNamesAsBuiltIn,
    /// The joints with these names.
    Named([&'a str; 3]),
    /// The joints at these indices.
    Indices([usize; 3]),
}

impl ThrowingJoints<'_> {
    /// The indices of the three joints in `robot`, the names looked up for `based_on`.
    pub fn resolve<R: Robot + ?Sized>(
        &self,
        robot: &R,
        based_on: DartRobot,
    ) -> Result<[usize; 3], ArmError> {
        let dof = robot.dof();
        if dof < 3 {
            return Err(ArmError::TooFewJoints { dof, needed: 3 });
        }
        let by_name = |names: [&str; 3]| -> Result<[usize; 3], ArmError> {
            let mut out = [0; 3];
            for (o, name) in out.iter_mut().zip(names) {
                *o = (0..dof)
                    .find(|&i| robot.joint_name(i) == Some(name))
                    .ok_or_else(|| ArmError::NoSuchJoint(name.to_string()))?;
            }
            Ok(out)
        };
        match *self {
            ThrowingJoints::SameNamesAsBuiltIn => by_name(based_on.throwing_joint_names()),
            ThrowingJoints::Named(names) => by_name(names),
            ThrowingJoints::Indices(a) => Ok(a),
        }
    }
}

/// Why a dart set-up could not be built from a URDF file.
#[derive(Debug)]
#[non_exhaustive]
pub enum DartUrdfError {
    /// The file is not a usable URDF chain.
    Urdf(UrdfError),
    /// The chain is not a planar thrower (or the set-up refused it).
    Setup(DartsError),
}

impl std::fmt::Display for DartUrdfError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DartUrdfError::Urdf(e) => e.fmt(f),
            DartUrdfError::Setup(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for DartUrdfError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            DartUrdfError::Urdf(e) => Some(e),
            DartUrdfError::Setup(e) => Some(e),
        }
    }
}

/// The three throwing joints of a robot reduced to the vertical plane: joint points and link
/// vectors at the reference configuration (active joints at zero), and the sign that maps each
/// joint angle to a counter-clockwise rotation in the `(x, z)` plane.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanarArm {
    /// Indices of the active joints in the robot's joint vector.
    pub active: [usize; 3],
    /// Position of the first active joint (the shoulder) in the plane, `(x, z)` m.
    pub shoulder: [f64; 2],
    /// Link vectors joint 0 → joint 1 → joint 2 → tool at the reference configuration, m.
    pub links: [[f64; 2]; 3],
    /// `+1` if a positive joint angle turns counter-clockwise in `(x, z)`, else `-1`.
    pub sign: [f64; 3],
    /// Direction of the tool's z axis (launcher axis, fingers) at the reference configuration.
    pub tool_dir: [f64; 2],
    /// Position limits of the active joints, rad.
    pub lower: [f64; 3],
    /// Position limits of the active joints, rad.
    pub upper: [f64; 3],
    /// Velocity limits of the active joints, rad/s.
    pub velocity: [f64; 3],
}

fn rot2(v: [f64; 2], a: f64) -> [f64; 2] {
    let (s, c) = a.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

impl PlanarArm {
    /// Derives the planar arm from any [`Robot`] (a built-in model, a [`UrdfRobot`]) with all
    /// joints at `hold` except `active` (set to 0), the robot's base at height `base_height_m`.
    /// The kinematics and the position and velocity limits are the robot's.
    ///
    /// Fails if `hold` does not fit the chain, `active` is out of range or not ordered base to
    /// tip, or an active axis is not along the world y axis at that posture (then the joint does
    /// not move in the x-z plane).
    pub fn from_robot<R: Robot + ?Sized>(
        robot: &R,
        hold: &[f64],
        active: [usize; 3],
        base_height_m: f64,
    ) -> Result<Self, DartsError> {
        let n_dof = robot.dof();
        if hold.len() != n_dof {
            return Err(ArmError::WrongHold {
                expected: n_dof,
                got: hold.len(),
            }
            .into());
        }
        if !base_height_m.is_finite() {
            return Err(DartsError::NotFinite("base height"));
        }
        if active[2] >= n_dof {
            return Err(ArmError::TooFewJoints {
                dof: n_dof,
                needed: active[2].max(active[1]).max(active[0]) + 1,
            }
            .into());
        }
        if !(active[0] < active[1] && active[1] < active[2]) {
            return Err(ArmError::NotInChainOrder(active).into());
        }
        let mut q = hold.to_vec();
        for &a in &active {
            q[a] = 0.0;
        }
        let joints = robot.joints();
        let mut frames = Vec::with_capacity(n_dof + 1);
        fk_chain(joints, robot.tool(), &q, |_, p| frames.push(*p)).map_err(ArmError::Kinematics)?;
        let mut pts = [[0.0; 2]; 4];
        let mut sign = [0.0; 3];
        for (k, &a) in active.iter().enumerate() {
            let f = &frames[a];
            let ax = joints[a].axis;
            let n = (ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2]).sqrt();
            let world: [f64; 3] =
                [0, 1, 2].map(|r| (0..3).map(|c| f.rot[r][c] * ax[c]).sum::<f64>() / n);
            let off_axis = (world[1].abs() - 1.0).abs();
            if off_axis.is_nan() || off_axis > 1e-9 {
                return Err(ArmError::AxisNotNormalToPlane {
                    joint: a,
                    name: robot.joint_name(a).unwrap_or("?").to_string(),
                    axis_world: world,
                }
                .into());
            }
            // Rotation about +y turns x towards -z: clockwise in (x, z).
            sign[k] = -world[1].signum();
            pts[k] = [f.pos[0], f.pos[2] + base_height_m];
        }
        let tool = frames[n_dof];
        pts[3] = [tool.pos[0], tool.pos[2] + base_height_m];
        let links = [0, 1, 2].map(|k| [pts[k + 1][0] - pts[k][0], pts[k + 1][1] - pts[k][1]]);
        let tool_dir = [tool.rot[0][2], tool.rot[2][2]];
        let j = |k: usize| joints[active[k]];
        Ok(PlanarArm {
            active,
            shoulder: pts[0],
            links,
            sign,
            tool_dir,
            lower: [0, 1, 2].map(|k| j(k).lower_rad),
            upper: [0, 1, 2].map(|k| j(k).upper_rad),
            velocity: [0, 1, 2].map(|k| j(k).velocity_rad_s),
        })
    }

    /// World angle of each link (accumulated signed joint angles), rad.
    pub fn link_angles(&self, q: &[f64; 3]) -> [f64; 3] {
        let mut acc = 0.0;
        [0, 1, 2].map(|k| {
            acc += self.sign[k] * q[k];
            acc
        })
    }

    /// Joint points and tool point in the plane for active joint angles `q`.
    pub fn points(&self, q: &[f64; 3]) -> [[f64; 2]; 4] {
        let ang = self.link_angles(q);
        let mut p = [self.shoulder; 4];
        for k in 0..3 {
            let l = rot2(self.links[k], ang[k]);
            p[k + 1] = [p[k][0] + l[0], p[k][1] + l[1]];
        }
        p
    }

    /// Launcher / finger direction in the plane for active joint angles `q`.
    pub fn tool_direction(&self, q: &[f64; 3]) -> [f64; 2] {
        rot2(self.tool_dir, self.link_angles(q)[2])
    }

    /// Axis of the WAM's launcher sled: perpendicular to the tool's z axis, pointing forward
    /// (clockwise in `(x, z)`) so that it lies along the hand's velocity in a forward swing.
    pub fn launcher_direction(&self, q: &[f64; 3]) -> [f64; 2] {
        rot2(self.tool_direction(q), -std::f64::consts::FRAC_PI_2)
    }

    /// Clamps a reference to the position and velocity limits.
    pub fn clamp(&self, q: &mut [f64; 3], qd: &mut [f64; 3]) {
        for k in 0..3 {
            q[k] = if q[k].is_finite() {
                q[k].clamp(self.lower[k], self.upper[k])
            } else {
                0.0
            };
            let v = self.velocity[k];
            qd[k] = if qd[k].is_finite() {
                qd[k].clamp(-v, v)
            } else {
                0.0
            };
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Setups of the three robots.

/// Which of the paper's dart throwers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum DartRobot {
    /// Barrett WAM with a launcher (dart held by friction), the paper's simulated setup.
    Wam,
    /// JST-ICORP/SARCOS CBi, dart released from the hand.
    Cbi,
    /// Kuka KR 6 R900 sixx with a pneumatic gripper, noisy release timing and drift, as the
    /// paper ran it (sec. 3.2): the meta-parameters are A5's goal, the release timing and A1
    /// (the yaw); the movement keeps the demonstration's speed ([`SecondMeta::ReleaseOffset`]).
    Kuka,
    /// The same Kuka set-up, noise and drift, but learning A5's goal, the speed factor τ and A1
    /// with the release fixed at 85 % of the movement, as the WAM and the CBi do (our earlier
    /// Kuka variant, kept for comparison; not the paper's).
    KukaSpeed,
}

/// What the dart task's second meta-parameter sets.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SecondMeta {
    /// τ, the speed factor `T_demo / T`, in [`TIME_SCALE_RANGE`]; it is also the τ of the cost
    /// `10 ||d − s|| + τ` (WAM, CBi, `kuka-speed`).
    TimeScale,
    /// The release time relative to the set-up's nominal release (85 % of the movement), s, in
    /// [`RELEASE_OFFSET_RANGE_S`]; the movement runs at the demonstration's speed, so the cost's
    /// τ is 1 (the paper's Kuka).
    ReleaseOffset,
}

impl DartRobot {
    /// The robot's name for titles and messages.
    pub fn label(self) -> &'static str {
        match self {
            DartRobot::Wam => "Barrett WAM",
            DartRobot::Cbi => "CBi",
            DartRobot::Kuka => "Kuka KR 6",
            DartRobot::KukaSpeed => "Kuka KR 6 (speed, fixed release)",
        }
    }

    /// The robot's name on the command line and in `summary.json`.
    pub fn name(self) -> &'static str {
        match self {
            DartRobot::Wam => "wam",
            DartRobot::Cbi => "cbi",
            DartRobot::Kuka => "kuka",
            DartRobot::KukaSpeed => "kuka-speed",
        }
    }

    /// What the second meta-parameter sets: the release timing for the paper's Kuka, the speed
    /// factor for the others.
    pub fn second_meta(self) -> SecondMeta {
        match self {
            DartRobot::Kuka => SecondMeta::ReleaseOffset,
            _ => SecondMeta::TimeScale,
        }
    }

    /// Whether throws carry the Kuka's release-timing noise and upward drift.
    pub fn is_kuka(self) -> bool {
        matches!(self, DartRobot::Kuka | DartRobot::KukaSpeed)
    }

    /// The built-in 3D model whose arm [`DartSetup::new`] derives.
    pub fn model(self) -> &'static dyn Robot {
        match self {
            DartRobot::Wam => &BARRETT_WAM,
            DartRobot::Cbi => &CBI_ARM,
            DartRobot::Kuka | DartRobot::KukaSpeed => &KUKA_KR6_R900_SIXX,
        }
    }

    /// Indices of the three throwing joints in [`DartRobot::model`]: the WAM's J2, J4, J6, the
    /// KR 6's A2, A3, A5, the CBi's shoulder, elbow and wrist flexion.
    pub fn throwing_joints(self) -> [usize; 3] {
        match self {
            DartRobot::Wam => [1, 3, 5],
            DartRobot::Cbi => [0, 3, 5],
            DartRobot::Kuka | DartRobot::KukaSpeed => [1, 2, 4],
        }
    }

    /// Names of [`DartRobot::throwing_joints`] in [`DartRobot::model`] (its URDF joint names).
    pub fn throwing_joint_names(self) -> [&'static str; 3] {
        match self {
            DartRobot::Wam => ["wam_j2", "wam_j4", "wam_j6"],
            DartRobot::Cbi => ["shoulder_flexion", "elbow_flexion", "wrist_flexion"],
            DartRobot::Kuka | DartRobot::KukaSpeed => ["joint_a2", "joint_a3", "joint_a5"],
        }
    }

    /// Height of the robot's base frame above the floor, m (see [`DartSetup::new`]).
    pub fn base_height_m(self) -> f64 {
        match self {
            DartRobot::Wam | DartRobot::Kuka | DartRobot::KukaSpeed => 0.60,
            DartRobot::Cbi => metaprim_robots::models::CBI_SHOULDER_HEIGHT_M,
        }
    }
}

impl std::str::FromStr for DartRobot {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "wam" => Ok(DartRobot::Wam),
            "cbi" => Ok(DartRobot::Cbi),
            "kuka" => Ok(DartRobot::Kuka),
            "kuka-speed" => Ok(DartRobot::KukaSpeed),
            _ => Err(format!("unknown robot {s:?} (wam, cbi, kuka, kuka-speed)")),
        }
    }
}

/// How the dart leaves the hand.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Release {
    /// On a launcher, held by static friction coefficient `mu`.
    Launcher {
        /// Static friction coefficient dart/launcher.
        mu: f64,
    },
    /// The gripper opens at `fraction` of the movement's duration.
    Timed {
        /// Fraction of the (time-scaled) duration at which the hand opens.
        fraction: f64,
    },
}

/// Everything fixed about one robot's dart setup.
#[derive(Clone, Debug, PartialEq)]
pub struct DartSetup {
    /// Which robot.
    pub robot: DartRobot,
    /// The arm in the throwing plane.
    pub arm: PlanarArm,
    /// Masses of the three moving links, kg (assumed, see [`DartSetup::new`]).
    pub link_mass_kg: [f64; 3],
    /// PD stiffness of the joint motors, 1/s² (acceleration-based).
    pub kp: f64,
    /// PD damping of the joint motors, 1/s.
    pub kd: f64,
    /// How the dart is released.
    pub release: Release,
    /// Horizontal distance from the yaw axis to the wall, m.
    pub board_distance_m: f64,
    /// Height of the bull above the floor, m.
    pub board_height_m: f64,
    /// Dart mass, kg.
    pub dart_mass_kg: f64,
    /// Drag coefficient times reference area `c_d·A`, m².
    pub dart_cda_m2: f64,
    /// Simulation step, s.
    pub dt_s: f64,
    /// The human-like demonstration of the throw.
    pub demo: HumanThrow,
}

impl DartSetup {
    /// The setup of one robot. Assumptions, all stated here:
    /// - link masses: WAM 3.9/2.1/0.6 kg (Barrett's inertial specification rounded: upper arm,
    ///   forearm, wrist); KR 6 9/6/1 kg (an assumption for a 52 kg arm); CBi 2/1.2/0.4 kg
    ///   (human-like segment masses, an assumption);
    /// - mounting: WAM base 0.60 m and KR 6 base 0.60 m above the floor (a pedestal), CBi's
    ///   shoulder at [`metaprim_robots::models::CBI_SHOULDER_HEIGHT_M`];
    /// - PD: kp = 10000 /s², kd = 200 /s (critically damped at 100 rad/s), the same for all;
    /// - launcher friction mu = 0.8 (a rubber-lined groove; an assumption);
    /// - release of CBi and Kuka at 89 % and 85 % of the movement's duration: the moments at
    ///   which the demonstration's hand moves fast, forward and slightly upward (found by a scan
    ///   of the release fraction in steps of 0.01 with the demonstration);
    /// - dart: 20 g, c_d·A = 1.0e-4 m² (a steel dart with flights, an assumption), air 1.2 kg/m³;
    /// - the board: WAM and CBi 2.0 m from the yaw axis, Kuka 2.37 m (the official throw line);
    ///   the bull at 1.73 m for the Kuka (the official height), lower for the WAM (0.92 m: the
    ///   paper too lowered the board because the launcher's darts fly low) and the CBi (1.25 m),
    ///   near where the DMP reproductions of their demonstrations land. The WAM's demonstration
    ///   lands 7 cm above its bull: the launcher's outcome varies smoothly with τ only up to
    ///   τ ≈ 1.03 (faster, the sled releases the dart late and it falls to the floor), so the
    ///   board sits where slower throws reach its lower half.
    pub fn new(robot: DartRobot) -> Result<Self, DartsError> {
        let model = robot.model();
        let arm = PlanarArm::from_robot(
            model,
            &vec![0.0; model.dof()],
            robot.throwing_joints(),
            robot.base_height_m(),
        )?;
        let setup = Self::with_arm(robot, arm);
        setup.check_launcher()?;
        Ok(setup)
    }

    /// The set-up of `based_on` with its arm taken from another model of the robot, `robot` (a
    /// [`UrdfRobot`], say): the throwing joints chosen by `joints`, every other joint held at
    /// zero, the base at [`DartRobot::base_height_m`]. The kinematics and the position and
    /// velocity limits are `robot`'s; everything else is `based_on`'s (link masses, motors, the
    /// launcher or the timed release, the dart, the board, and the demonstration).
    ///
    /// The demonstration is in joint space, so it throws as intended only if the throwing joints
    /// keep the built-in model's zero posture and sense of rotation; the simulation clamps it to
    /// `robot`'s limits. Fails with [`DartsError::Arm`] if the joints are missing, out of order
    /// or not normal to the throwing plane, or (launcher release) if the tool's z axis is not in
    /// the plane.
    pub fn from_robot<R: Robot + ?Sized>(
        robot: &R,
        based_on: DartRobot,
        joints: ThrowingJoints<'_>,
    ) -> Result<Self, DartsError> {
        let active = joints.resolve(robot, based_on)?;
        let arm = PlanarArm::from_robot(
            robot,
            &vec![0.0; robot.dof()],
            active,
            based_on.base_height_m(),
        )?;
        let setup = Self::with_arm(based_on, arm);
        setup.check_launcher()?;
        Ok(setup)
    }

    /// [`DartSetup::from_robot`] with the arm read from a URDF file: the chain from its root link
    /// to `tip` (or to its only leaf link if `None`), see [`UrdfRobot::from_urdf_file`].
    pub fn from_urdf_file(
        path: &Path,
        tip: Option<&str>,
        based_on: DartRobot,
        joints: ThrowingJoints<'_>,
    ) -> Result<Self, DartUrdfError> {
        let robot = UrdfRobot::from_urdf_file(path, tip).map_err(DartUrdfError::Urdf)?;
        Self::from_robot(&robot, based_on, joints).map_err(DartUrdfError::Setup)
    }

    /// A launcher needs the tool's z axis (its groove's normal side) in the throwing plane.
    fn check_launcher(&self) -> Result<(), ArmError> {
        if let Release::Launcher { .. } = self.release {
            let in_plane_length = self.arm.tool_dir[0].hypot(self.arm.tool_dir[1]);
            if in_plane_length.is_nan() || (in_plane_length - 1.0).abs() > 1e-9 {
                return Err(ArmError::ToolNotInPlane { in_plane_length });
            }
        }
        Ok(())
    }

    /// `robot`'s set-up around a given planar arm (the numbers of [`DartSetup::new`]).
    fn with_arm(robot: DartRobot, arm: PlanarArm) -> Self {
        let (link_mass_kg, release, board_distance_m, board_height_m, demo) = match robot {
            DartRobot::Wam => (
                [3.9, 2.1, 0.6],
                Release::Launcher { mu: 0.8 },
                2.0,
                0.92,
                HumanThrow::wam(),
            ),
            DartRobot::Kuka | DartRobot::KukaSpeed => (
                [9.0, 6.0, 1.0],
                Release::Timed { fraction: 0.85 },
                2.37,
                1.73,
                HumanThrow::kuka(),
            ),
            DartRobot::Cbi => (
                [2.0, 1.2, 0.4],
                Release::Timed { fraction: 0.89 },
                2.0,
                1.25,
                HumanThrow::cbi(),
            ),
        };
        DartSetup {
            robot,
            arm,
            link_mass_kg,
            kp: 10000.0,
            kd: 200.0,
            release,
            board_distance_m,
            board_height_m,
            dart_mass_kg: 0.020,
            dart_cda_m2: 1.0e-4,
            dt_s: 0.001,
            demo,
        }
    }
}

/// Range of the time-scale meta-parameter τ (1 = the demonstration's speed).
pub const TIME_SCALE_RANGE: (f64, f64) = (0.5, 2.0);

/// Largest |yaw| the task accepts as a meta-parameter, rad (±17°; the board subtends ±5°).
pub const YAW_LIMIT_RAD: f64 = 0.3;

/// Range of the paper Kuka's release-timing meta-parameter, s from the nominal release. The
/// release noise is 1.5 ms ([`crate::darts::KUKA_RELEASE_NOISE_S`]) and a millisecond moves
/// the impact about 1.7 cm, so ±50 ms spans far more than the board.
pub const RELEASE_OFFSET_RANGE_S: (f64, f64) = (-0.05, 0.05);

/// Clamps the primitive's meta-parameters `[g, τ, ψ]`: `g` to the wrist's position limits, τ to
/// [`TIME_SCALE_RANGE`], ψ to ±[`YAW_LIMIT_RAD`]; a NaN becomes the range's lower end. The task's
/// meta-parameters are clamped by [`DartSetup::clamp_meta`].
pub fn clamp_meta(arm: &PlanarArm, meta: [f64; 3]) -> [f64; 3] {
    clamp_to(&primitive_limits(arm), meta)
}

fn primitive_limits(arm: &PlanarArm) -> [(f64, f64); 3] {
    [
        (arm.lower[2], arm.upper[2]),
        TIME_SCALE_RANGE,
        (-YAW_LIMIT_RAD, YAW_LIMIT_RAD),
    ]
}

fn clamp_to(limits: &[(f64, f64); 3], meta: [f64; 3]) -> [f64; 3] {
    let c = |v: f64, (lo, hi): (f64, f64)| if v.is_nan() { lo } else { v.clamp(lo, hi) };
    [0, 1, 2].map(|k| c(meta[k], limits[k]))
}

impl DartSetup {
    /// Limits of the task's meta-parameters `[g, x, ψ]`, where `x` is τ or the release offset
    /// ([`DartRobot::second_meta`]): the wrist's position limits, [`TIME_SCALE_RANGE`] or
    /// [`RELEASE_OFFSET_RANGE_S`], ±[`YAW_LIMIT_RAD`].
    pub fn meta_limits(&self) -> [(f64, f64); 3] {
        let mut l = primitive_limits(&self.arm);
        if self.robot.second_meta() == SecondMeta::ReleaseOffset {
            l[1] = RELEASE_OFFSET_RANGE_S;
        }
        l
    }

    /// Clamps task meta-parameters to [`DartSetup::meta_limits`]; a NaN becomes the range's
    /// lower end.
    pub fn clamp_meta(&self, meta: [f64; 3]) -> [f64; 3] {
        clamp_to(&self.meta_limits(), meta)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::darts::{DartTask, ThrowNoise};
    use crate::robot_urdf::{to_urdf_string, write_urdf_file};
    use metaprim_core::Rng;
    use metaprim_robots::{Origin, RobotModel, BIOROB};

    const ROBOTS: [DartRobot; 3] = [DartRobot::Wam, DartRobot::Cbi, DartRobot::Kuka];

    /// The built-in model of `robot` written as URDF and read back.
    fn exported(robot: DartRobot) -> UrdfRobot {
        let xml = match robot {
            DartRobot::Wam => to_urdf_string(&BARRETT_WAM),
            DartRobot::Cbi => to_urdf_string(&CBI_ARM),
            DartRobot::Kuka | DartRobot::KukaSpeed => to_urdf_string(&KUKA_KR6_R900_SIXX),
        };
        UrdfRobot::from_urdf_str(&xml.unwrap(), None).unwrap()
    }

    fn reload<const N: usize>(m: &RobotModel<N>) -> UrdfRobot {
        UrdfRobot::from_urdf_str(&to_urdf_string(m).unwrap(), None).unwrap()
    }

    fn largest_difference(a: &PlanarArm, b: &PlanarArm) -> f64 {
        let mut d: f64 = 0.0;
        let mut m = |x: &[f64], y: &[f64]| {
            for (p, q) in x.iter().zip(y) {
                d = d.max((p - q).abs());
            }
        };
        m(&a.shoulder, &b.shoulder);
        for k in 0..3 {
            m(&a.links[k], &b.links[k]);
        }
        m(&a.sign, &b.sign);
        m(&a.tool_dir, &b.tool_dir);
        m(&a.lower, &b.lower);
        m(&a.upper, &b.upper);
        m(&a.velocity, &b.velocity);
        d
    }

    /// The planar points and tool direction of `arm` against the 3D forward kinematics of
    /// `robot` at random throwing-joint angles (other joints at zero).
    fn check_against_fk<R: Robot + ?Sized>(robot: &R, arm: &PlanarArm, base_height_m: f64) {
        let mut rng = Rng::new(5);
        for _ in 0..100 {
            let qa = [0, 1, 2].map(|k| rng.uniform(arm.lower[k], arm.upper[k]));
            let mut q = vec![0.0; robot.dof()];
            for k in 0..3 {
                q[arm.active[k]] = qa[k];
            }
            let mut frames = Vec::new();
            fk_chain(robot.joints(), robot.tool(), &q, |_, p| frames.push(*p)).unwrap();
            let pts = arm.points(&qa);
            let at = |p: &metaprim_robots::Pose<f64>| [p.pos[0], p.pos[2] + base_height_m];
            let want = [
                at(&frames[arm.active[0]]),
                at(&frames[arm.active[1]]),
                at(&frames[arm.active[2]]),
                at(&frames[robot.dof()]),
            ];
            for k in 0..4 {
                for c in 0..2 {
                    assert!(
                        (pts[k][c] - want[k][c]).abs() < 1e-12,
                        "{}: point {k} {pts:?} vs {want:?}",
                        robot.name()
                    );
                }
            }
            let tool = &frames[robot.dof()];
            let dir = arm.tool_direction(&qa);
            assert!((dir[0] - tool.rot[0][2]).abs() < 1e-12);
            assert!((dir[1] - tool.rot[2][2]).abs() < 1e-12);
        }
    }

    #[test]
    fn the_planar_arm_follows_the_3d_kinematics() {
        for robot in ROBOTS {
            let arm = DartSetup::new(robot).unwrap().arm;
            assert_eq!(arm.active, robot.throwing_joints());
            let names = arm.active.map(|i| robot.model().joint_name(i).unwrap());
            assert_eq!(names, robot.throwing_joint_names());
            check_against_fk(robot.model(), &arm, robot.base_height_m());
        }
    }

    #[test]
    fn a_urdf_export_of_a_builtin_robot_gives_the_same_arm_and_throw() {
        for robot in ROBOTS {
            let builtin = DartSetup::new(robot).unwrap();
            let urdf = exported(robot);
            let setup = DartSetup::from_robot(&urdf, robot, ThrowingJoints::default()).unwrap();
            assert_eq!(setup.arm.active, builtin.arm.active);
            let d = largest_difference(&setup.arm, &builtin.arm);
            assert!(d < 1e-12, "{robot:?}: arms differ by {d}");
            // Everything but the arm is the built-in robot's.
            let same_arm = DartSetup {
                arm: builtin.arm.clone(),
                ..setup.clone()
            };
            assert_eq!(same_arm, builtin);

            let mut a = DartTask::new(robot, 1).unwrap();
            let mut b = DartTask::with_setup(setup, 1, 0, 10).unwrap();
            let g0 = a.primitive().demo_meta();
            assert_eq!(b.primitive().demo_meta(), g0);
            for meta in [g0, [g0[0] - 0.1, 0.95, 0.05]] {
                let (ta, _) = a.throw_with(meta, ThrowNoise::default(), 0).unwrap();
                let (tb, _) = b.throw_with(meta, ThrowNoise::default(), 0).unwrap();
                assert_eq!(ta.reached_wall, tb.reached_wall, "{robot:?} {meta:?}");
                assert_eq!(ta.field, tb.field, "{robot:?} {meta:?}");
                for c in 0..2 {
                    assert!(
                        (ta.impact[c] - tb.impact[c]).abs() < 1e-9,
                        "{robot:?} {meta:?}: {:?} vs {:?}",
                        ta.impact,
                        tb.impact
                    );
                }
            }
        }
    }

    #[test]
    fn a_setup_reads_a_urdf_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("wam.urdf");
        write_urdf_file(&BARRETT_WAM, &path).unwrap();
        let setup =
            DartSetup::from_urdf_file(&path, None, DartRobot::Wam, ThrowingJoints::default())
                .unwrap();
        let urdf = exported(DartRobot::Wam);
        let direct = DartSetup::from_robot(&urdf, DartRobot::Wam, ThrowingJoints::default());
        assert_eq!(setup, direct.unwrap());
        let missing = dir.path().join("none.urdf");
        let e = DartSetup::from_urdf_file(&missing, None, DartRobot::Wam, Default::default());
        assert!(
            matches!(e, Err(DartUrdfError::Urdf(UrdfError::Io(_)))),
            "{e:?}"
        );
    }

    #[test]
    fn another_arm_throws_with_named_joints() {
        // The BioRob's three pitch joints as a CBi-like thrower: a different chain, other names.
        let urdf = reload(&BIOROB);
        let joints = ThrowingJoints::Named(["shoulder_pitch", "elbow_pitch", "wrist_pitch"]);
        let setup = DartSetup::from_robot(&urdf, DartRobot::Cbi, joints).unwrap();
        assert_eq!(setup.arm.active, [1, 2, 3]);
        check_against_fk(&urdf, &setup.arm, DartRobot::Cbi.base_height_m());
        let by_index =
            DartSetup::from_robot(&urdf, DartRobot::Cbi, ThrowingJoints::Indices([1, 2, 3]));
        assert_eq!(by_index.unwrap(), setup);
    }

    #[test]
    fn an_axis_out_of_the_throwing_plane_is_an_error() {
        // The WAM's elbow (J4) turned about its frame's y axis instead of z: in the world at the
        // reference posture that axis is vertical, not normal to the plane.
        let mut tilted = BARRETT_WAM;
        tilted.joints[3].axis = [0.0, 1.0, 0.0];
        let urdf = reload(&tilted);
        let e = DartSetup::from_robot(&urdf, DartRobot::Wam, ThrowingJoints::default());
        match e {
            Err(DartsError::Arm(ArmError::AxisNotNormalToPlane {
                joint,
                name,
                axis_world,
            })) => {
                assert_eq!((joint, name.as_str()), (3, "wam_j4"));
                assert!(axis_world[1].abs() < 1e-9, "{axis_world:?}");
            }
            other => panic!("expected AxisNotNormalToPlane, got {other:?}"),
        }
        // A launcher whose groove is turned out of the plane.
        let mut twisted = BARRETT_WAM;
        twisted.tool = Origin::new([0.0, 0.0, 0.0609], [std::f64::consts::FRAC_PI_2, 0.0, 0.0]);
        let e = DartSetup::from_robot(&reload(&twisted), DartRobot::Wam, Default::default());
        assert!(
            matches!(e, Err(DartsError::Arm(ArmError::ToolNotInPlane { in_plane_length })) if in_plane_length < 1e-9),
            "{e:?}"
        );
    }

    #[test]
    fn missing_or_misordered_joints_are_errors() {
        let biorob = reload(&BIOROB);
        // Default names of the WAM are not in the BioRob.
        let e = DartSetup::from_robot(&biorob, DartRobot::Wam, ThrowingJoints::default());
        assert_eq!(
            e,
            Err(DartsError::Arm(ArmError::NoSuchJoint("wam_j2".into())))
        );
        let wam = exported(DartRobot::Wam);
        let e = DartSetup::from_robot(
            &wam,
            DartRobot::Wam,
            ThrowingJoints::Named(["wam_j2", "elbow", "wam_j6"]),
        );
        assert_eq!(
            e,
            Err(DartsError::Arm(ArmError::NoSuchJoint("elbow".into())))
        );
        let e = DartSetup::from_robot(&biorob, DartRobot::Wam, ThrowingJoints::Indices([1, 3, 5]));
        assert_eq!(
            e,
            Err(DartsError::Arm(ArmError::TooFewJoints {
                dof: 4,
                needed: 6
            }))
        );
        let two: RobotModel<2> = RobotModel {
            name: "two_links",
            joint_names: ["a", "b"],
            joints: [BIOROB.joints[1], BIOROB.joints[2]],
            tool: BIOROB.tool,
        };
        let e = DartSetup::from_robot(
            &reload(&two),
            DartRobot::Cbi,
            ThrowingJoints::Indices([0, 1, 2]),
        );
        assert_eq!(
            e,
            Err(DartsError::Arm(ArmError::TooFewJoints {
                dof: 2,
                needed: 3
            }))
        );
        let e = DartSetup::from_robot(&wam, DartRobot::Wam, ThrowingJoints::Indices([3, 1, 5]));
        assert_eq!(
            e,
            Err(DartsError::Arm(ArmError::NotInChainOrder([3, 1, 5])))
        );
        let e = PlanarArm::from_robot(&BARRETT_WAM, &[0.0; 6], [1, 3, 5], 0.6);
        assert_eq!(
            e,
            Err(DartsError::Arm(ArmError::WrongHold {
                expected: 7,
                got: 6
            }))
        );
        let e = PlanarArm::from_robot(&BARRETT_WAM, &[f64::NAN; 7], [1, 3, 5], 0.6);
        assert_eq!(
            e,
            Err(DartsError::Arm(ArmError::Kinematics(
                KinematicsError::NotFinite
            )))
        );
        let e = PlanarArm::from_robot(&BARRETT_WAM, &[0.0; 7], [1, 3, 5], f64::INFINITY);
        assert_eq!(e, Err(DartsError::NotFinite("base height")));
    }
}
