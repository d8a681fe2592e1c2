//! The arm of a dart thrower: its three throwing joints reduced to the vertical plane
//! ([`PlanarArm`], derived from the 3D model), the fixed set-up of each of the paper's robots
//! ([`DartRobot`], [`DartSetup`], [`Release`]), and the clamp of the task's meta-parameters to
//! what the arm can do ([`clamp_meta`]).
//!
//! Fails ([`DartsError::NotPlanar`]) only when a model's throwing joints do not turn in one
//! vertical plane.

use super::demonstration::HumanThrow;
use super::DartsError;
use metaprim_robots::{fk_chain, Robot, RobotModel, BARRETT_WAM, CBI_ARM, KUKA_KR6_R900_SIXX};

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
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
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

/// Range of the time-scale meta-parameter τ (1 = the demonstration's speed).
pub const TIME_SCALE_RANGE: (f64, f64) = (0.5, 2.0);

/// Largest |yaw| the task accepts as a meta-parameter, rad (±17°; the board subtends ±5°).
pub const YAW_LIMIT_RAD: f64 = 0.3;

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
