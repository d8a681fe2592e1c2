//! Robot dart throwing (paper section 3.2, Fig. 7-10): a rapier2d simulation of the vertical
//! throwing plane.
//!
//! What is simulated, in order:
//! 1. **The arm.** Three joints of the robot that turn about axes perpendicular to the throwing
//!    plane (the WAM's J2, J4, J6; the KR 6's A2, A3, A5; the CBi's shoulder, elbow and wrist
//!    flexion) with every other joint held. Their planar geometry is *derived from the 3D model*
//!    of `metaprim-robots` ([`PlanarArm::from_robot`]; a test checks it against the 3D forward
//!    kinematics). Each link is a rapier2d rigid body (a capsule with an assumed mass) joined by
//!    revolute joints whose motors track the joint reference with a PD law (rapier's
//!    acceleration-based motor: stiffness `kp`, damping `kd`). The reference is clamped to the
//!    robot's position and velocity limits before it reaches the motors, and the rapier joints
//!    carry the position limits as well.
//! 2. **The dart** is carried by the hand until release. *WAM*: it lies in a launcher, a grooved sled
//!    across the last link pointing forward with a stop behind the dart, held by static
//!    friction; it slides off forward when the sled's deceleration along its axis needs more
//!    than `mu` times the normal load (from gravity and the centripetal acceleration, taken on
//!    either wall of the groove). It is pushed by the stop while the sled accelerates forward. *CBi, Kuka*: the hand (gripper) opens
//!    at a commanded time, a fixed fraction of the movement's duration. The dart's 20 g do not
//!    act back on the arm (they are < 1 % of the last link's mass).
//! 3. **Free flight.** After release the dart is a rapier2d body under gravity with quadratic air
//!    drag `F = -½ ρ c_d A |v| v` applied each step.
//! 4. **The board.** A wall at horizontal distance `D` from the robot's vertical (yaw) axis. The
//!    yaw angle ψ turns the whole throwing plane about that axis, so in the plane the wall is at
//!    `D / cos ψ` and the dart's horizontal position on the board is `D tan ψ`; its height is the
//!    in-plane height where the path crosses the wall (interpolated between steps).
//!
//! 5. **The movement** ([`ThrowPrimitive`]): one demonstration per robot, a generated human-like
//!    throw ([`HumanThrow`]: minimum-jerk wind-up, then a proximal-to-distal minimum-jerk strike),
//!    sampled at 1 kHz with exact derivatives and fitted by the core's imitation learning
//!    ([`Fitter`], 25 bases per joint, fixed goal); executed by RK4 at the simulation step.
//! 6. **The task** ([`DartTask`], a [`Task`]): state = target `(h, v)` on the board, drawn
//!    uniformly on the scoring disc; meta-parameters `[g, τ, ψ]` (the wrist's DMP goal, the speed
//!    factor `T_demo / T`, the yaw), clamped to the wrist's limits, [`TIME_SCALE_RANGE`] and
//!    ±[`YAW_LIMIT_RAD`]; cost `c = 10 ||d − s|| + τ` (paper sec. 3.2, metres). The Kuka adds a
//!    Gaussian release-timing error ([`KUKA_RELEASE_NOISE_S`]) and an upward drift set by the
//!    study ([`KUKA_DRIFT_M`] over a run).
//!
//! Coordinates: in the plane, `x` horizontal away from the robot's yaw axis, `z` up from the
//! floor. On the board, `h` to the thrower's left (world +y) and `v` up, both from the bull, in
//! metres.

use super::{Outcome, Sample, Task, TaskError};
use metaprim_core::dmp::{
    Amplitude, Dmp, DmpConfig, DmpState, Fitter, Formulation, Integrator, MetaParams,
};
use metaprim_core::Rng;
use metaprim_robots::{fk_chain, Robot, RobotModel, BARRETT_WAM, CBI_ARM, KUKA_KR6_R900_SIXX};
use rapier2d::prelude::*;

/// Gravity, m/s².
pub const GRAVITY_M_S2: f64 = 9.81;

/// Errors of the dart simulation.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum DartsError {
    /// A meta-parameter, time or setup value is NaN or infinite.
    NotFinite(&'static str),
    /// The yaw angle turns the plane away from the wall (|ψ| ≥ 80°).
    YawOutOfRange(f64),
    /// The time scale is not positive.
    BadTimeScale(f64),
    /// The robot's active joints are not all perpendicular to one vertical plane.
    NotPlanar(String),
    /// The imitation fit or the DMP refused (the message says why).
    Fit(String),
}

impl std::fmt::Display for DartsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DartsError::NotFinite(w) => write!(f, "{w} is NaN or infinite"),
            DartsError::YawOutOfRange(y) => write!(f, "yaw {y} rad turns away from the wall"),
            DartsError::BadTimeScale(t) => write!(f, "time scale {t} must be positive"),
            DartsError::NotPlanar(w) => write!(f, "the throwing joints are not planar: {w}"),
            DartsError::Fit(w) => write!(f, "throwing primitive: {w}"),
        }
    }
}

impl std::error::Error for DartsError {}

// ---------------------------------------------------------------------------------------------
// The dartboard.

/// The numbers around a standard board, clockwise from the top as the thrower sees it.
pub const BOARD_NUMBERS: [u8; 20] = [
    20, 1, 18, 4, 13, 6, 10, 15, 2, 17, 3, 19, 7, 16, 8, 11, 14, 9, 12, 5,
];

/// Outer radius of the bull (the 25 ring, which we count as the bull's eye), m. Standard board
/// (World Darts Federation rules): inner bull 12.7 mm, outer bull 31.8 mm diameter.
pub const BULL_RADIUS_M: f64 = 0.0159;
/// Outer radius of the double ring: the scoring area, m (340 mm diameter).
pub const BOARD_RADIUS_M: f64 = 0.170;
/// Radius at which [`field_centre`] puts a number's field: the middle of its wedge between the
/// bull and the double ring.
pub const FIELD_CENTRE_RADIUS_M: f64 = 0.5 * (BULL_RADIUS_M + BOARD_RADIUS_M);

/// Where a dart landed on the board.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    /// Off the scoring area (or short of the wall).
    Miss,
    /// A numbered field 1..=20 (single, double or triple alike).
    Number(u8),
    /// The bull's eye (inner or outer bull).
    Bull,
}

impl Field {
    /// The code written to `curve.csv`: 0 miss, 1..20, 25 bull.
    pub fn code(self) -> u8 {
        match self {
            Field::Miss => 0,
            Field::Number(n) => n,
            Field::Bull => 25,
        }
    }
}

impl std::fmt::Display for Field {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Field::Miss => write!(f, "a miss"),
            Field::Number(n) => write!(f, "field {n}"),
            Field::Bull => write!(f, "the bull"),
        }
    }
}

/// The field at board position `(h, v)` (metres from the bull; `h` to the thrower's left).
pub fn field_at(h: f64, v: f64) -> Field {
    if !(h.is_finite() && v.is_finite()) {
        return Field::Miss;
    }
    let r = h.hypot(v);
    if r <= BULL_RADIUS_M {
        return Field::Bull;
    }
    if r > BOARD_RADIUS_M {
        return Field::Miss;
    }
    // Clockwise from the top as seen by the thrower: the thrower's right is -h.
    let theta = (-h).atan2(v).rem_euclid(std::f64::consts::TAU);
    let sector = std::f64::consts::PI / 10.0;
    let idx = ((theta + sector / 2.0) / sector).floor() as usize % 20;
    Field::Number(BOARD_NUMBERS[idx])
}

/// Centre of a field on the board, `(h, v)` in metres: for 1..=20 the middle of its wedge, for
/// [`Field::Bull`] (or anything else) the bull.
pub fn field_centre(field: Field) -> [f64; 2] {
    match field {
        Field::Number(n) => match BOARD_NUMBERS.iter().position(|&b| b == n) {
            Some(i) => {
                let theta = i as f64 * std::f64::consts::PI / 10.0;
                [
                    -FIELD_CENTRE_RADIUS_M * theta.sin(),
                    FIELD_CENTRE_RADIUS_M * theta.cos(),
                ]
            }
            None => [0.0, 0.0],
        },
        _ => [0.0, 0.0],
    }
}

/// The order of Around the Clock: 1 to 20, then the bull.
pub fn around_the_clock() -> [Field; 21] {
    std::array::from_fn(|i| {
        if i < 20 {
            Field::Number(i as u8 + 1)
        } else {
            Field::Bull
        }
    })
}

// ---------------------------------------------------------------------------------------------
// Planar arm from a 3D model.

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
    /// Derives the planar arm from `robot` with all joints at `hold` except `active` (set to 0),
    /// the robot's base at height `base_height_m`. Fails if an active axis is not parallel to
    /// the world y axis (then the joint does not move in the x-z plane).
    pub fn from_robot<const N: usize>(
        robot: &RobotModel<N>,
        hold: &[f64; N],
        active: [usize; 3],
        base_height_m: f64,
    ) -> Result<Self, DartsError> {
        let mut q = *hold;
        for &a in &active {
            if a >= N {
                return Err(DartsError::NotPlanar(format!("joint index {a} >= {N}")));
            }
            q[a] = 0.0;
        }
        let mut frames = Vec::with_capacity(N + 1);
        fk_chain(&robot.joints, &robot.tool, &q, |_, p| frames.push(*p))
            .map_err(|e| DartsError::NotPlanar(e.to_string()))?;
        let mut pts = [[0.0; 2]; 4];
        let mut sign = [0.0; 3];
        for (k, &a) in active.iter().enumerate() {
            let f = &frames[a];
            let ax = robot.joints[a].axis;
            let n = (ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2]).sqrt();
            let world: Vec<f64> = (0..3)
                .map(|r| (0..3).map(|c| f.rot[r][c] * ax[c]).sum::<f64>() / n)
                .collect();
            if (world[1].abs() - 1.0).abs() > 1e-9 {
                return Err(DartsError::NotPlanar(format!(
                    "joint {} axis {:?} is not along y",
                    robot.joint_name(a).unwrap_or("?"),
                    world
                )));
            }
            // Rotation about +y turns x towards -z: clockwise in (x, z).
            sign[k] = -world[1].signum();
            pts[k] = [f.pos[0], f.pos[2] + base_height_m];
        }
        let tool = frames[N];
        pts[3] = [tool.pos[0], tool.pos[2] + base_height_m];
        let links = [0, 1, 2].map(|k| [pts[k + 1][0] - pts[k][0], pts[k + 1][1] - pts[k][1]]);
        let tool_dir = [tool.rot[0][2], tool.rot[2][2]];
        let j = |k: usize| robot.joints[active[k]];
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
    /// Kuka KR 6 R900 sixx with a pneumatic gripper, noisy release timing and drift.
    Kuka,
}

impl DartRobot {
    /// The robot's name for titles and messages.
    pub fn label(self) -> &'static str {
        match self {
            DartRobot::Wam => "Barrett WAM",
            DartRobot::Cbi => "CBi",
            DartRobot::Kuka => "Kuka KR 6",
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
            _ => Err(format!("unknown robot {s:?} (wam, cbi, kuka)")),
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
        let (arm, link_mass_kg, release, board_distance_m, board_height_m, demo) = match robot {
            DartRobot::Wam => {
                let arm = PlanarArm::from_robot(&BARRETT_WAM, &[0.0; 7], [1, 3, 5], 0.60)?;
                (
                    arm,
                    [3.9, 2.1, 0.6],
                    Release::Launcher { mu: 0.8 },
                    2.0,
                    0.92,
                    HumanThrow::wam(),
                )
            }
            DartRobot::Kuka => {
                let arm = PlanarArm::from_robot(&KUKA_KR6_R900_SIXX, &[0.0; 6], [1, 2, 4], 0.60)?;
                (
                    arm,
                    [9.0, 6.0, 1.0],
                    Release::Timed { fraction: 0.85 },
                    2.37,
                    1.73,
                    HumanThrow::kuka(),
                )
            }
            DartRobot::Cbi => {
                let arm = PlanarArm::from_robot(
                    &CBI_ARM,
                    &[0.0; 7],
                    [0, 3, 5],
                    metaprim_robots::models::CBI_SHOULDER_HEIGHT_M,
                )?;
                (
                    arm,
                    [2.0, 1.2, 0.4],
                    Release::Timed { fraction: 0.89 },
                    2.0,
                    1.25,
                    HumanThrow::cbi(),
                )
            }
        };
        Ok(DartSetup {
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
        })
    }
}

// ---------------------------------------------------------------------------------------------
// The demonstration: a human-like throw.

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
    fn wam() -> Self {
        HumanThrow {
            q_start: [0.2, 0.8, -1.0],
            q_back: [-1.0, 0.0, -1.2],
            q_end: [-0.2, 0.8, 0.2],
            t_back_s: 1.0,
            t_throw_s: 0.5,
            delay_s: 0.02,
        }
    }
    fn kuka() -> Self {
        HumanThrow {
            q_start: [-1.5, 1.4, 0.0],
            q_back: [-1.7, -0.9, -0.6],
            q_end: [-1.3, 0.3, 0.6],
            t_back_s: 1.0,
            t_throw_s: 0.4,
            delay_s: 0.02,
        }
    }
    fn cbi() -> Self {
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

// ---------------------------------------------------------------------------------------------
// One throw.

/// Per-throw disturbances (the Kuka variant's release noise and drift).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ThrowNoise {
    /// Added to the commanded release time, s (ignored by the launcher).
    pub release_delay_s: f64,
    /// Added to the impact height on the board, m (the Kuka's slow upward drift).
    pub drift_up_m: f64,
}

/// One recorded frame of a throw, for pictures.
#[derive(Clone, Debug, PartialEq)]
pub struct TraceFrame {
    /// Time, s.
    pub t_s: f64,
    /// Joint points and tool point (simulated bodies), `(x, z)` m.
    pub arm: [[f64; 2]; 4],
    /// Dart position, `(x, z)` m.
    pub dart: [f64; 2],
    /// Whether the dart has left the hand.
    pub released: bool,
}

/// The outcome of one throw.
#[derive(Clone, Debug, PartialEq)]
pub struct ThrowOutcome {
    /// Impact on the board plane `(h, v)` from the bull, m. A dart that falls short gets the
    /// board point below where it landed: `v` minus the remaining horizontal distance, so the
    /// miss still says how far off it was.
    pub impact: [f64; 2],
    /// Whether the dart reached the wall (and not the floor first).
    pub reached_wall: bool,
    /// The field hit.
    pub field: Field,
    /// Release time, s (None if the dart never left the hand).
    pub release_time_s: Option<f64>,
    /// Release velocity `(x, z)`, m/s.
    pub release_velocity: [f64; 2],
    /// Simulation steps taken.
    pub steps: usize,
    /// Largest tracking error of any joint during the movement, rad.
    pub max_tracking_error_rad: f64,
    /// Frames every `trace_every` steps, if asked for.
    pub trace: Vec<TraceFrame>,
}

/// Simulates one throw of `setup` tracking `reference`, with the throwing plane turned by
/// `yaw_rad`. `trace_every` > 0 records a frame every that many steps.
pub fn simulate_throw(
    setup: &DartSetup,
    reference: &mut dyn JointReference,
    yaw_rad: f64,
    noise: ThrowNoise,
    trace_every: usize,
) -> Result<ThrowOutcome, DartsError> {
    if !yaw_rad.is_finite() {
        return Err(DartsError::NotFinite("yaw"));
    }
    if yaw_rad.abs() >= 80f64.to_radians() {
        return Err(DartsError::YawOutOfRange(yaw_rad));
    }
    let duration = reference.duration_s();
    if !(duration.is_finite() && duration > 0.0) {
        return Err(DartsError::BadTimeScale(duration));
    }
    if !(noise.release_delay_s.is_finite() && noise.drift_up_m.is_finite()) {
        return Err(DartsError::NotFinite("noise"));
    }
    let arm = &setup.arm;
    let dt = setup.dt_s;
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, -GRAVITY_M_S2 as Real);
    world.integration_parameters.dt = dt as Real;
    world.integration_parameters.num_solver_iterations = 8;

    let v2 = |p: [f64; 2]| Vector::new(p[0] as Real, p[1] as Real);
    let none = InteractionGroups::none();

    // Start posture.
    let (mut q_ref, mut qd_ref) = reference.sample(0.0);
    arm.clamp(&mut q_ref, &mut qd_ref);
    let pts = arm.points(&q_ref);
    let angles = arm.link_angles(&q_ref);

    let base = world
        .bodies
        .insert(RigidBodyBuilder::fixed().translation(v2(arm.shoulder)));
    let mut links = [base; 3];
    for k in 0..3 {
        let body = RigidBodyBuilder::dynamic()
            .translation(v2(pts[k]))
            .rotation(angles[k] as Real)
            .build();
        let h = world.bodies.insert(body);
        // The link in its own frame: the reference link vector rotated back by nothing (the body
        // angle is the accumulated joint angle, the link vector is given at angle 0).
        let col =
            ColliderBuilder::capsule_from_endpoints(Vector::new(0.0, 0.0), v2(arm.links[k]), 0.04)
                .mass(setup.link_mass_kg[k] as Real)
                .collision_groups(none)
                .build();
        world
            .colliders
            .insert_with_parent(col, h, &mut world.bodies);
        links[k] = h;
    }
    let mut joints = Vec::with_capacity(3);
    for k in 0..3 {
        let (parent, anchor1) = if k == 0 {
            (base, Vector::new(0.0, 0.0))
        } else {
            (links[k - 1], v2(arm.links[k - 1]))
        };
        let (lo, hi) = {
            let a = arm.sign[k] * arm.lower[k];
            let b = arm.sign[k] * arm.upper[k];
            (a.min(b), a.max(b))
        };
        // Joint frames are aligned with the bodies, so rapier's joint angle is the difference of
        // the link angles, `sign[k]·q[k]`.
        let rel0 = arm.sign[k] * q_ref[k];
        let j = RevoluteJointBuilder::new()
            .local_anchor1(anchor1)
            .local_anchor2(Vector::new(0.0, 0.0))
            .limits([lo as Real, hi as Real])
            .motor(rel0 as Real, 0.0, setup.kp as Real, setup.kd as Real)
            .build();
        joints.push(world.impulse_joints.insert(parent, links[k], j, true));
    }

    let wall_x = setup.board_distance_m / yaw_rad.cos();
    // The wall, a fixed collider the dart can hit, its face 2 cm behind the board plane so the
    // crossing is detected before any contact.
    let wall = world
        .bodies
        .insert(RigidBodyBuilder::fixed().translation(Vector::new(wall_x as Real + 0.07, 1.5)));
    world.colliders.insert_with_parent(
        ColliderBuilder::cuboid(0.05, 1.5).build(),
        wall,
        &mut world.bodies,
    );

    let hand_point = |world: &PhysicsWorld| -> ([f64; 2], [f64; 2]) {
        let b = &world.bodies[links[2]];
        let p = b.position().transform_point(v2(arm.links[2]));
        let v = b.velocity_at_point(p);
        ([p.x as f64, p.y as f64], [v.x as f64, v.y as f64])
    };

    let release_time = match setup.release {
        Release::Timed { fraction } => Some(fraction * duration + noise.release_delay_s),
        Release::Launcher { .. } => None,
    };
    let air_density = 1.2;
    let drag_k = 0.5 * air_density * setup.dart_cda_m2;
    let mut dart: Option<RigidBodyHandle> = None;
    let mut release_t = None;
    let mut release_v = [0.0; 2];
    let mut prev_hand_v: Option<[f64; 2]> = None;
    let mut prev_dart = hand_point(&world).0;
    let mut trace = Vec::new();
    let mut max_err: f64 = 0.0;
    let t_max = duration + 3.0;
    let max_steps = (t_max / dt).ceil() as usize;
    let mut steps = 0;
    let mut outcome: Option<([f64; 2], bool)> = None;

    while steps < max_steps {
        let t = steps as f64 * dt;
        let (mut q, mut qd) = reference.sample(t);
        arm.clamp(&mut q, &mut qd);
        for k in 0..3 {
            if let Some(j) = world.impulse_joints.get_mut(joints[k], true) {
                j.data.set_motor(
                    JointAxis::AngX,
                    (arm.sign[k] * q[k]) as Real,
                    (arm.sign[k] * qd[k]) as Real,
                    setup.kp as Real,
                    setup.kd as Real,
                );
            }
        }
        // Tracking error from the bodies' angles.
        if t <= duration {
            let mut prev_angle = 0.0;
            for k in 0..3 {
                let a = world.bodies[links[k]].rotation().angle() as f64;
                let rel = a - prev_angle;
                prev_angle = a;
                let want = arm.sign[k] * q[k];
                let e = (rel - want + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                    - std::f64::consts::PI;
                max_err = max_err.max(e.abs());
            }
        }

        // Release?
        if dart.is_none() {
            let (p, v) = hand_point(&world);
            let go = match setup.release {
                Release::Timed { .. } => release_time.is_some_and(|rt| t >= rt),
                Release::Launcher { mu } => match prev_hand_v {
                    Some(pv) if t > 0.05 => {
                        let a = [(v[0] - pv[0]) / dt, (v[1] - pv[1]) / dt];
                        // Force per unit mass the launcher must apply: a - g.
                        let f = [a[0], a[1] + GRAVITY_M_S2];
                        let mut q_now = [0.0; 3];
                        let mut prev_angle = 0.0;
                        for k in 0..3 {
                            let ang = world.bodies[links[k]].rotation().angle() as f64;
                            q_now[k] = (ang - prev_angle) * arm.sign[k];
                            prev_angle = ang;
                        }
                        let u = arm.launcher_direction(&q_now);
                        let f_t = f[0] * u[0] + f[1] * u[1];
                        let f_n = (-f[0] * u[1] + f[1] * u[0]).abs();
                        f_t < -mu * f_n
                    }
                    _ => false,
                },
            };
            prev_hand_v = Some(v);
            if go {
                let body = RigidBodyBuilder::dynamic()
                    .translation(v2(p))
                    .linvel(v2(v))
                    .ccd_enabled(true)
                    .build();
                let h = world.bodies.insert(body);
                world.colliders.insert_with_parent(
                    ColliderBuilder::ball(0.003)
                        .mass(setup.dart_mass_kg as Real)
                        .build(),
                    h,
                    &mut world.bodies,
                );
                dart = Some(h);
                release_t = Some(t);
                release_v = v;
                prev_dart = p;
            } else {
                prev_dart = p;
            }
        }
        // Drag.
        if let Some(h) = dart {
            let b = &mut world.bodies[h];
            let v = b.linvel();
            let speed = (v.x as f64).hypot(v.y as f64);
            b.reset_forces(true);
            let f = [-drag_k * speed * v.x as f64, -drag_k * speed * v.y as f64];
            b.add_force(v2(f), true);
        }

        if trace_every > 0 && steps % trace_every == 0 {
            let mut a = [[0.0; 2]; 4];
            a[0] = arm.shoulder;
            for k in 0..3 {
                let b = &world.bodies[links[k]];
                let p = b.position().transform_point(v2(arm.links[k]));
                a[k + 1] = [p.x as f64, p.y as f64];
            }
            trace.push(TraceFrame {
                t_s: t,
                arm: a,
                dart: prev_dart,
                released: dart.is_some(),
            });
        }

        world.step();
        steps += 1;

        if let Some(h) = dart {
            let p = world.bodies[h].translation();
            let p = [p.x as f64, p.y as f64];
            if p[0] >= wall_x {
                let s = (wall_x - prev_dart[0]) / (p[0] - prev_dart[0]);
                let z = prev_dart[1] + s * (p[1] - prev_dart[1]);
                outcome = Some(([wall_x, z], true));
                prev_dart = p;
                break;
            }
            if p[1] <= 0.0 {
                outcome = Some((p, false));
                prev_dart = p;
                break;
            }
            prev_dart = p;
        }
    }
    if trace_every > 0 {
        trace.push(TraceFrame {
            t_s: steps as f64 * dt,
            arm: trace.last().map(|f| f.arm).unwrap_or([arm.shoulder; 4]),
            dart: prev_dart,
            released: dart.is_some(),
        });
    }

    let h = setup.board_distance_m * yaw_rad.tan();
    let (impact, reached) = match outcome {
        Some((p, true)) => ([h, p[1] - setup.board_height_m + noise.drift_up_m], true),
        Some((p, false)) => (
            [
                h,
                p[1] - setup.board_height_m - (wall_x - p[0]).max(0.0) + noise.drift_up_m,
            ],
            false,
        ),
        None => {
            let p = prev_dart;
            (
                [h, p[1] - setup.board_height_m - (wall_x - p[0]).abs()],
                false,
            )
        }
    };
    let field = if reached {
        field_at(impact[0], impact[1])
    } else {
        Field::Miss
    };
    Ok(ThrowOutcome {
        impact,
        reached_wall: reached,
        field,
        release_time_s: release_t,
        release_velocity: release_v,
        steps,
        max_tracking_error_rad: max_err,
        trace,
    })
}

// ---------------------------------------------------------------------------------------------
// The motor primitive: a joint-space DMP imitating the demonstration.

/// Bases per joint of the throwing DMP.
pub const DART_BASES: usize = 25;

/// Sampling period of the demonstration fed to the imitation fit, s (1 kHz, a typical
/// kinesthetic-teach-in recording rate).
pub const DEMO_SAMPLE_S: f64 = 0.001;

/// Range of the time-scale meta-parameter τ (1 = the demonstration's speed).
pub const TIME_SCALE_RANGE: (f64, f64) = (0.5, 2.0);

/// Largest |yaw| the task accepts as a meta-parameter, rad (±17°; the board subtends ±5°).
pub const YAW_LIMIT_RAD: f64 = 0.3;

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

/// Clamps task meta-parameters `[g, τ, ψ]`: `g` to the wrist's position limits, τ to
/// [`TIME_SCALE_RANGE`], ψ to ±[`YAW_LIMIT_RAD`]; a NaN becomes the range's lower end.
pub fn clamp_meta(arm: &PlanarArm, meta: [f64; 3]) -> [f64; 3] {
    let c = |v: f64, lo: f64, hi: f64| if v.is_nan() { lo } else { v.clamp(lo, hi) };
    [
        c(meta[0], arm.lower[2], arm.upper[2]),
        c(meta[1], TIME_SCALE_RANGE.0, TIME_SCALE_RANGE.1),
        c(meta[2], -YAW_LIMIT_RAD, YAW_LIMIT_RAD),
    ]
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

// ---------------------------------------------------------------------------------------------
// The task: state = target on the board, meta-parameters = (g, τ, ψ).

/// Standard deviation of the Kuka's release-timing noise, s. Calibrated so that the vertical
/// impact spreads over about 10 cm (±2σ; see the test `kuka_release_noise_spreads_about_10cm`).
pub const KUKA_RELEASE_NOISE_S: f64 = 0.0015;

/// The Kuka's upward drift of the outcome over a whole run: a third of the board's diameter.
pub const KUKA_DRIFT_M: f64 = 2.0 * BOARD_RADIUS_M / 3.0;

/// The cost of paper sec. 3.2: `c = 10 ||d − s|| + τ`.
pub fn dart_cost(impact: [f64; 2], target: [f64; 2], tau: f64) -> f64 {
    10.0 * (impact[0] - target[0]).hypot(impact[1] - target[1]) + tau
}

/// One throw of the task, as the study records it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DartThrow {
    /// The meta-parameters actually used (after clamping).
    pub meta: [f64; 3],
    /// Impact `(h, v)` on the board plane, m.
    pub impact: [f64; 2],
    /// The field hit.
    pub field: Field,
    /// Cost `10 ||d − s|| + τ`.
    pub cost: f64,
    /// Whether the dart reached the wall.
    pub reached_wall: bool,
    /// Simulation steps.
    pub steps: usize,
}

/// The dart task of one robot as a [`Task`]: the state is the target `(h, v)` on the board (m,
/// from the bull), drawn uniformly on the scoring disc; the meta-parameters are `[g, τ, ψ]`,
/// limited as [`clamp_meta`] says; the one demonstration is the DMP's reproduction of the
/// human-like throw with the board point it hits as its state (so C⁰ = τ = 1). For the Kuka,
/// every throw draws a release-timing error from the task's own generator (learning throws and
/// game throws from separate ones), and [`DartTask::set_drift`] (or, in a study,
/// [`Task::begin_episode`]) sets the current upward drift. The evaluation is a game of Around
/// the Clock ([`crate::sim::darts_study`]).
pub struct DartTask {
    setup: DartSetup,
    primitive: ThrowPrimitive,
    target: [f64; 2],
    rng: Rng,
    game_rng: Rng,
    drift_up_m: f64,
    last: Option<DartThrow>,
    demos: [Sample; 1],
    limits: [(f64, f64); 3],
    eval_every: u64,
    steps: u64,
}

static BOARD_BOUNDS: [(f64, f64); 2] = [(-BOARD_RADIUS_M, BOARD_RADIUS_M); 2];

impl DartTask {
    /// The task of `robot`, its noise drawn from a generator seeded with `noise_seed`.
    pub fn new(robot: DartRobot, noise_seed: u64) -> Result<Self, DartsError> {
        Self::with_setup(DartSetup::new(robot)?, noise_seed, 0, 10)
    }

    /// The task of `setup` in a study: learning-throw noise from `noise_seed`, game-throw noise
    /// from `game_seed`, a game every `eval_every` rollouts.
    pub fn with_setup(
        setup: DartSetup,
        noise_seed: u64,
        game_seed: u64,
        eval_every: u64,
    ) -> Result<Self, DartsError> {
        let primitive = ThrowPrimitive::imitate(&setup.demo)?;
        let arm = &setup.arm;
        let limits = [
            (arm.lower[2], arm.upper[2]),
            TIME_SCALE_RANGE,
            (-YAW_LIMIT_RAD, YAW_LIMIT_RAD),
        ];
        let mut task = Self {
            setup,
            primitive,
            target: [0.0; 2],
            rng: Rng::new(noise_seed),
            game_rng: Rng::new(game_seed),
            drift_up_m: 0.0,
            last: None,
            demos: [Sample {
                state: Vec::new(),
                meta: Vec::new(),
                cost: 1.0,
            }],
            limits,
            eval_every: eval_every.max(1),
            steps: 0,
        };
        // The initial example: the demonstration's own throw, noise-free, at the point it hits.
        let g0 = task.primitive.demo_meta();
        let (t, _) = task.throw_with(g0, ThrowNoise::default(), 0)?;
        task.demos[0] = Sample {
            state: t.impact.to_vec(),
            meta: g0.to_vec(),
            cost: dart_cost(t.impact, t.impact, t.meta[1]),
        };
        task.last = None;
        Ok(task)
    }

    /// The fixed setup.
    pub fn setup(&self) -> &DartSetup {
        &self.setup
    }

    /// The fitted primitive.
    pub fn primitive(&self) -> &ThrowPrimitive {
        &self.primitive
    }

    /// Sets the upward drift added to the outcome of the following throws, m.
    pub fn set_drift(&mut self, drift_up_m: f64) {
        self.drift_up_m = if drift_up_m.is_finite() {
            drift_up_m
        } else {
            0.0
        };
    }

    /// The last throw, if any.
    pub fn last_throw(&self) -> Option<&DartThrow> {
        self.last.as_ref()
    }

    /// Draws the per-throw noise from `rng` (Kuka: release timing; others: none) with the current
    /// drift.
    pub fn draw_noise(&self, rng: &mut Rng) -> ThrowNoise {
        match self.setup.robot {
            DartRobot::Kuka => ThrowNoise {
                release_delay_s: KUKA_RELEASE_NOISE_S * rng.gaussian_f64(),
                drift_up_m: self.drift_up_m,
            },
            _ => ThrowNoise::default(),
        }
    }

    /// Throws at the current target with meta-parameters `meta` and the given noise;
    /// `trace_every` > 0 also returns the frames (see [`simulate_throw`]).
    pub fn throw_with(
        &mut self,
        meta: [f64; 3],
        noise: ThrowNoise,
        trace_every: usize,
    ) -> Result<(DartThrow, ThrowOutcome), DartsError> {
        let m = clamp_meta(&self.setup.arm, meta);
        let mut r = self
            .primitive
            .reference(&self.setup.arm, m, self.setup.dt_s)?;
        let out = simulate_throw(&self.setup, &mut r, m[2], noise, trace_every)?;
        let t = DartThrow {
            meta: m,
            impact: out.impact,
            field: out.field,
            cost: dart_cost(out.impact, self.target, m[1]),
            reached_wall: out.reached_wall,
            steps: out.steps,
        };
        self.last = Some(t);
        Ok((t, out))
    }

    /// One throw at `target` with `meta` and noise from the learning (`game == false`) or the
    /// game generator; counts its simulation steps.
    pub fn throw_at(
        &mut self,
        target: &[f64],
        meta: &[f64],
        game: bool,
    ) -> Result<DartThrow, TaskError> {
        let target: [f64; 2] = target
            .try_into()
            .map_err(|_| TaskError::DimensionMismatch)?;
        let meta: [f64; 3] = meta.try_into().map_err(|_| TaskError::DimensionMismatch)?;
        if !target.iter().chain(&meta).all(|v| v.is_finite()) {
            return Err(TaskError::NotFinite);
        }
        self.target = target;
        let mut rng = if game {
            self.game_rng.clone()
        } else {
            self.rng.clone()
        };
        let noise = self.draw_noise(&mut rng);
        if game {
            self.game_rng = rng;
        } else {
            self.rng = rng;
        }
        let (t, _) = self
            .throw_with(meta, noise, 0)
            .map_err(|_| TaskError::NoOutcome)?;
        if !t.cost.is_finite() {
            return Err(TaskError::NoOutcome);
        }
        self.steps += t.steps as u64;
        Ok(t)
    }

    /// Rollouts between two games.
    pub fn eval_every(&self) -> u64 {
        self.eval_every
    }
}

impl Task for DartTask {
    type Info = DartThrow;
    type Eval = super::darts_study::DartGame;

    fn name(&self) -> &'static str {
        "darts"
    }
    fn state_dim(&self) -> usize {
        2
    }
    fn meta_dim(&self) -> usize {
        3
    }
    fn state_bounds(&self) -> &[(f64, f64)] {
        &BOARD_BOUNDS
    }
    /// Uniform on the scoring disc (rejection sampling from its bounding square).
    fn draw_state(&mut self, rng: &mut Rng, out: &mut [f64]) {
        loop {
            let h = rng.uniform(-BOARD_RADIUS_M, BOARD_RADIUS_M);
            let v = rng.uniform(-BOARD_RADIUS_M, BOARD_RADIUS_M);
            if h.hypot(v) <= BOARD_RADIUS_M {
                out[0] = h;
                out[1] = v;
                return;
            }
        }
    }
    fn demonstrations(&self) -> &[Sample] {
        &self.demos
    }
    fn meta_limits(&self) -> &[(f64, f64)] {
        &self.limits
    }
    fn run(&mut self, state: &[f64], meta: &[f64]) -> Result<Outcome<DartThrow>, TaskError> {
        let t = self.throw_at(state, meta, false)?;
        Ok(Outcome {
            cost: t.cost,
            accepted: t.reached_wall,
            info: t,
        })
    }
    fn begin_episode(&mut self, episode: u64, episodes: u64) {
        if self.setup.robot == DartRobot::Kuka {
            self.set_drift(KUKA_DRIFT_M * episode as f64 / episodes.max(1) as f64);
        }
    }
    fn steps(&self) -> u64 {
        self.steps
    }
    fn eval_points(&self, episodes: u64) -> Vec<u64> {
        crate::study::every_points(episodes, self.eval_every)
    }
    fn evaluate(
        &mut self,
        policy: &mut dyn crate::learn::Learner,
        episode: u64,
    ) -> Result<Self::Eval, crate::learn::LearnError> {
        super::darts_study::play_game(self, policy, episode)
    }
    fn summary(&self, st: &crate::study::StudyRecord<Self::Eval>) -> serde_json::Value {
        super::darts_study::summary_json(self, st)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ROBOTS: [DartRobot; 3] = [DartRobot::Wam, DartRobot::Cbi, DartRobot::Kuka];

    /// Joint angles recovered from the simulated bodies' points of a trace frame.
    fn joint_angles(arm: &PlanarArm, pts: &[[f64; 2]; 4]) -> [f64; 3] {
        let mut prev = 0.0;
        [0, 1, 2].map(|k| {
            let d = [pts[k + 1][0] - pts[k][0], pts[k + 1][1] - pts[k][1]];
            let a = d[1].atan2(d[0]) - arm.links[k][1].atan2(arm.links[k][0]);
            let rel = (a - prev + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            prev = a;
            arm.sign[k] * rel
        })
    }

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

    #[test]
    fn the_demonstration_hits_the_board() {
        for robot in ROBOTS {
            let mut task = DartTask::new(robot, 1).unwrap();
            let g0 = task.primitive().demo_meta();
            let (t, o) = task.throw_with(g0, ThrowNoise::default(), 0).unwrap();
            assert!(t.reached_wall, "{robot:?}: {t:?}");
            assert_ne!(t.field, Field::Miss, "{robot:?}: {t:?}");
            assert!(o.release_time_s.is_some());
            // Forward and a plausible dart speed (humans throw at 5-7 m/s).
            let v = o.release_velocity;
            assert!(v[0] > 2.0 && v[0].hypot(v[1]) < 10.0, "{robot:?}: {v:?}");
        }
    }

    #[test]
    fn yaw_moves_the_impact_horizontally_only() {
        for robot in ROBOTS {
            let mut task = DartTask::new(robot, 1).unwrap();
            let g0 = task.primitive().demo_meta();
            let (a, _) = task.throw_with(g0, ThrowNoise::default(), 0).unwrap();
            let (b, _) = task
                .throw_with([g0[0], g0[1], 0.04], ThrowNoise::default(), 0)
                .unwrap();
            let d = task.setup().board_distance_m;
            assert_eq!(a.impact[0], 0.0);
            assert!((b.impact[0] - d * 0.04f64.tan()).abs() < 1e-12);
            // The plane turned by ψ puts the wall D (1/cos ψ − 1) ≈ 1.6 mm further away.
            assert!(
                (b.impact[1] - a.impact[1]).abs() < 0.01,
                "{robot:?}: {a:?} {b:?}"
            );
        }
    }

    #[test]
    fn joint_limits_hold_in_simulation_and_meta_parameters_are_clamped() {
        for robot in ROBOTS {
            let mut task = DartTask::new(robot, 1).unwrap();
            let arm = task.setup().arm.clone();
            for meta in [[100.0, 5.0, 2.0], [-100.0, 0.0, -2.0], [f64::NAN, 1.0, 0.0]] {
                let m = clamp_meta(&arm, meta);
                assert!(m[0] >= arm.lower[2] && m[0] <= arm.upper[2]);
                assert!(m[1] >= TIME_SCALE_RANGE.0 && m[1] <= TIME_SCALE_RANGE.1);
                assert!(m[2].abs() <= YAW_LIMIT_RAD);
                let (t, o) = task.throw_with(meta, ThrowNoise::default(), 1).unwrap();
                assert_eq!(t.meta, m);
                for f in &o.trace {
                    let q = joint_angles(&arm, &f.arm);
                    for k in 0..3 {
                        assert!(
                            q[k] >= arm.lower[k] - 0.03 && q[k] <= arm.upper[k] + 0.03,
                            "{robot:?} {meta:?} t={} joint {k}: {} not in [{}, {}]",
                            f.t_s,
                            q[k],
                            arm.lower[k],
                            arm.upper[k]
                        );
                    }
                }
            }
            // The reference itself is clamped in position and velocity.
            let (mut q, mut qd) = ([9.0, -9.0, f64::NAN], [99.0, -99.0, f64::INFINITY]);
            arm.clamp(&mut q, &mut qd);
            for k in 0..3 {
                assert!(q[k] >= arm.lower[k] && q[k] <= arm.upper[k]);
                assert!(qd[k].abs() <= arm.velocity[k]);
            }
        }
    }

    #[test]
    fn kuka_release_noise_spreads_about_10cm() {
        let mut task = DartTask::new(DartRobot::Kuka, 7).unwrap();
        let g0 = task.primitive().demo_meta();
        let mut rng = Rng::new(3);
        let v: Vec<f64> = (0..40)
            .map(|_| {
                let n = task.draw_noise(&mut rng);
                task.throw_with(g0, n, 0).unwrap().0.impact[1]
            })
            .collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64).sqrt();
        // ±2σ = 10 cm: σ ≈ 2.5 cm.
        assert!(sd > 0.015 && sd < 0.04, "vertical sd {sd}");
        task.set_drift(KUKA_DRIFT_M);
        let (t, _) = task
            .throw_with(
                g0,
                ThrowNoise {
                    release_delay_s: 0.0,
                    drift_up_m: KUKA_DRIFT_M,
                },
                0,
            )
            .unwrap();
        let (u, _) = task.throw_with(g0, ThrowNoise::default(), 0).unwrap();
        assert!((t.impact[1] - u.impact[1] - KUKA_DRIFT_M).abs() < 1e-9);
    }

    #[test]
    fn fields_and_cost() {
        for f in around_the_clock() {
            let c = field_centre(f);
            assert_eq!(field_at(c[0], c[1]), f);
        }
        assert_eq!(field_at(0.0, 0.1), Field::Number(20));
        assert_eq!(field_at(0.0, -0.1), Field::Number(3));
        // The thrower's right is -h: 6 is at 3 o'clock.
        assert_eq!(field_at(-0.1, 0.0), Field::Number(6));
        assert_eq!(field_at(0.0, 0.2), Field::Miss);
        assert_eq!(dart_cost([0.03, 0.04], [0.0, 0.0], 1.2), 10.0 * 0.05 + 1.2);
    }

    #[test]
    fn the_task_rejects_bad_input() {
        let mut task = DartTask::new(DartRobot::Wam, 1).unwrap();
        let g = [0.0, 1.0, 0.0];
        let cost = |r: Result<Outcome<DartThrow>, TaskError>| r.map(|o| o.cost);
        assert_eq!(
            cost(task.run(&[0.0], &g)),
            Err(TaskError::DimensionMismatch)
        );
        assert_eq!(
            cost(task.run(&[f64::NAN, 0.0], &g)),
            Err(TaskError::NotFinite)
        );
        assert_eq!(
            cost(task.run(&[0.0, 0.0], &[0.0, 1.0])),
            Err(TaskError::DimensionMismatch)
        );
        assert_eq!(
            cost(task.run(&[0.0, 0.0], &[0.0, f64::INFINITY, 0.0])),
            Err(TaskError::NotFinite)
        );
    }
}
