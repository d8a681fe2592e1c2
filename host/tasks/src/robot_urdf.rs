//! Robots from URDF files (the ROS standard), so a user adds an arm without recompiling, and the
//! built-in models of `metaprim-robots` exported to URDF.
//!
//! A URDF is a tree; metaprim needs one serial chain. [`UrdfRobot::from_urdf_str`] takes the
//! chain from the root link (the one that is nobody's child) to a tip link (given, or the only
//! leaf), keeps its revolute and continuous joints, and folds fixed joints into the origin of the
//! next moving joint (or into the tool frame after the last one). Prismatic, floating and planar
//! joints are rejected. Continuous joints get the range ±2π (they need a finite clamp).
//! Inertias, meshes and materials are ignored: the kinematics and the limits are what the
//! learners and the clamps use.

use metaprim_robots::{JointSpec, Origin, Pose, Robot};
use std::path::Path;

/// Why a URDF could not become a metaprim robot, or could not be written.
#[derive(Debug)]
#[non_exhaustive]
pub enum UrdfError {
    /// The XML is not a URDF the parser understands.
    Parse(String),
    /// The file could not be read or written.
    Io(std::io::Error),
    /// The link tree has no root, several roots, or the tip is not reachable.
    NotAChain(String),
    /// A joint type metaprim does not model (prismatic, floating, planar, spherical).
    UnsupportedJoint {
        /// The joint's name.
        joint: String,
        /// Its type as the URDF spells it.
        kind: String,
    },
    /// A number is NaN or infinite, a limit is inverted, a velocity limit is not positive, or an
    /// axis is zero.
    BadValue {
        /// The joint's name.
        joint: String,
        /// What is wrong.
        what: &'static str,
    },
    /// The chain has no moving joint.
    NoJoints,
}

impl std::fmt::Display for UrdfError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            UrdfError::Parse(e) => write!(f, "URDF parse error: {e}"),
            UrdfError::Io(e) => write!(f, "URDF file: {e}"),
            UrdfError::NotAChain(e) => write!(f, "URDF is not a usable serial chain: {e}"),
            UrdfError::UnsupportedJoint { joint, kind } => {
                write!(f, "joint {joint:?} has unsupported type {kind}")
            }
            UrdfError::BadValue { joint, what } => write!(f, "joint {joint:?}: {what}"),
            UrdfError::NoJoints => f.write_str("the chain has no revolute joint"),
        }
    }
}

impl std::error::Error for UrdfError {}

/// A serial arm loaded from a URDF; implements [`Robot`] like the built-in models.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfRobot {
    /// `<robot name>`.
    pub name: String,
    /// Names of the moving joints, base to tip.
    pub joint_names: Vec<String>,
    /// The moving joints, base to tip, with fixed joints folded in.
    pub joints: Vec<JointSpec>,
    /// Last moving joint to the tip link.
    pub tool: Origin,
    /// Name of the tip link.
    pub tip_link: String,
}

impl Robot for UrdfRobot {
    fn name(&self) -> &str {
        &self.name
    }
    fn joints(&self) -> &[JointSpec] {
        &self.joints
    }
    fn joint_name(&self, i: usize) -> Option<&str> {
        self.joint_names.get(i).map(String::as_str)
    }
    fn tool(&self) -> &Origin {
        &self.tool
    }
}

/// The rotation matrix of a pose back to URDF roll-pitch-yaw (`Rz(y)·Ry(p)·Rx(r)`).
fn rpy_from_rot(r: &[[f64; 3]; 3]) -> [f64; 3] {
    let sp = (-r[2][0]).clamp(-1.0, 1.0);
    let pitch = sp.asin();
    if sp.abs() > 1.0 - 1e-12 {
        // Gimbal lock: roll and yaw share one axis; put it all in yaw.
        let yaw = (-r[0][1]).atan2(r[1][1]);
        [0.0, pitch, yaw]
    } else {
        [r[2][1].atan2(r[2][2]), pitch, r[1][0].atan2(r[0][0])]
    }
}

fn origin_of(p: &Pose<f64>) -> Origin {
    Origin::new(p.pos, rpy_from_rot(&p.rot))
}

fn check_finite(joint: &str, v: &[f64]) -> Result<(), UrdfError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(UrdfError::BadValue {
            joint: joint.to_string(),
            what: "origin or axis is not finite",
        })
    }
}

impl UrdfRobot {
    /// Parses a URDF document and extracts the chain from the root link to `tip` (or, if `None`,
    /// to the only leaf link; several leaves are an error asking for a tip).
    pub fn from_urdf_str(xml: &str, tip: Option<&str>) -> Result<Self, UrdfError> {
        let robot = urdf_rs::read_from_string(xml).map_err(|e| UrdfError::Parse(e.to_string()))?;
        let children: std::collections::HashSet<&str> =
            robot.joints.iter().map(|j| j.child.link.as_str()).collect();
        let parents: std::collections::HashSet<&str> = robot
            .joints
            .iter()
            .map(|j| j.parent.link.as_str())
            .collect();
        let mut names: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
        for j in &robot.joints {
            for l in [j.parent.link.as_str(), j.child.link.as_str()] {
                if !names.contains(&l) {
                    names.push(l);
                }
            }
        }
        let roots: Vec<&str> = names
            .iter()
            .copied()
            .filter(|l| !children.contains(l))
            .collect();
        if roots.len() != 1 {
            return Err(UrdfError::NotAChain(format!(
                "expected one root link, found {roots:?}"
            )));
        }
        let tip = match tip {
            Some(t) => {
                if !names.contains(&t) {
                    return Err(UrdfError::NotAChain(format!("no link named {t:?}")));
                }
                t.to_string()
            }
            None => {
                let leaves: Vec<&str> = names
                    .iter()
                    .copied()
                    .filter(|l| !parents.contains(l))
                    .collect();
                if leaves.len() != 1 {
                    return Err(UrdfError::NotAChain(format!(
                        "several leaf links {leaves:?}: name the tip link"
                    )));
                }
                leaves[0].to_string()
            }
        };
        // Walk up from the tip to the root.
        let mut path = Vec::new();
        let mut link = tip.as_str();
        while link != roots[0] {
            let j = robot
                .joints
                .iter()
                .find(|j| j.child.link == link)
                .ok_or_else(|| UrdfError::NotAChain(format!("link {link:?} has no parent")))?;
            if path.len() > robot.joints.len() {
                return Err(UrdfError::NotAChain("cycle in the joint graph".into()));
            }
            path.push(j);
            link = j.parent.link.as_str();
        }
        path.reverse();

        let mut pending = Pose::<f64>::identity();
        let mut joint_names = Vec::new();
        let mut joints = Vec::new();
        for j in path {
            check_finite(&j.name, &j.origin.xyz[..])?;
            check_finite(&j.name, &j.origin.rpy[..])?;
            let here = Origin::new(*j.origin.xyz, *j.origin.rpy);
            let fixed = pending.compose(&Pose::from_origin(&here));
            use urdf_rs::JointType as J;
            let (lower, upper) = match j.joint_type {
                J::Fixed => {
                    pending = fixed;
                    continue;
                }
                J::Revolute => (j.limit.lower, j.limit.upper),
                J::Continuous => (-2.0 * std::f64::consts::PI, 2.0 * std::f64::consts::PI),
                ref other => {
                    return Err(UrdfError::UnsupportedJoint {
                        joint: j.name.clone(),
                        kind: format!("{other:?}").to_lowercase(),
                    })
                }
            };
            let bad = |what| UrdfError::BadValue {
                joint: j.name.clone(),
                what,
            };
            check_finite(&j.name, &j.axis.xyz[..])?;
            if j.axis.xyz.iter().all(|a| *a == 0.0) {
                return Err(bad("axis is zero"));
            }
            if !lower.is_finite() || !upper.is_finite() || lower > upper {
                return Err(bad("position limits missing, infinite or inverted"));
            }
            if !(j.limit.velocity.is_finite() && j.limit.velocity > 0.0) {
                return Err(bad("velocity limit is not a positive number"));
            }
            joints.push(JointSpec {
                origin: origin_of(&fixed),
                axis: *j.axis.xyz,
                lower_rad: lower,
                upper_rad: upper,
                velocity_rad_s: j.limit.velocity,
            });
            joint_names.push(j.name.clone());
            pending = Pose::identity();
        }
        if joints.is_empty() {
            return Err(UrdfError::NoJoints);
        }
        Ok(UrdfRobot {
            name: robot.name,
            joint_names,
            joints,
            tool: origin_of(&pending),
            tip_link: tip,
        })
    }

    /// Reads a URDF file; see [`UrdfRobot::from_urdf_str`].
    pub fn from_urdf_file(path: &Path, tip: Option<&str>) -> Result<Self, UrdfError> {
        let xml = std::fs::read_to_string(path).map_err(UrdfError::Io)?;
        Self::from_urdf_str(&xml, tip)
    }
}

/// Writes any [`Robot`] as a URDF document: links `base_link`, `link_1` … `link_N`, `tool0`; one
/// revolute joint per degree of freedom with its origin, axis and limits (effort 0: metaprim does
/// not model torques), and a fixed joint to `tool0`. Reading it back with
/// [`UrdfRobot::from_urdf_str`] gives the same kinematics and limits.
pub fn to_urdf_string<R: Robot>(robot: &R) -> Result<String, UrdfError> {
    let link = |name: String| urdf_rs::Link {
        name,
        inertial: Default::default(),
        visual: Vec::new(),
        collision: Vec::new(),
    };
    let n = robot.dof();
    let link_name = |i: usize| {
        if i == 0 {
            "base_link".to_string()
        } else {
            format!("link_{i}")
        }
    };
    let mut links: Vec<urdf_rs::Link> = (0..=n).map(|i| link(link_name(i))).collect();
    links.push(link("tool0".into()));
    let pose = |o: &Origin| urdf_rs::Pose {
        xyz: urdf_rs::Vec3(o.xyz_m),
        rpy: urdf_rs::Vec3(o.rpy_rad),
    };
    let mut joints = Vec::new();
    for (i, j) in robot.joints().iter().enumerate() {
        let name = robot
            .joint_name(i)
            .map(str::to_string)
            .unwrap_or_else(|| format!("joint_{}", i + 1));
        joints.push(urdf_rs::Joint {
            name,
            joint_type: urdf_rs::JointType::Revolute,
            origin: pose(&j.origin),
            parent: urdf_rs::LinkName { link: link_name(i) },
            child: urdf_rs::LinkName {
                link: link_name(i + 1),
            },
            axis: urdf_rs::Axis {
                xyz: urdf_rs::Vec3(j.axis),
            },
            limit: urdf_rs::JointLimit {
                lower: j.lower_rad,
                upper: j.upper_rad,
                effort: 0.0,
                velocity: j.velocity_rad_s,
                ..Default::default()
            },
            calibration: None,
            dynamics: None,
            mimic: None,
            safety_controller: None,
        });
    }
    joints.push(urdf_rs::Joint {
        name: "tool0_fixed".into(),
        joint_type: urdf_rs::JointType::Fixed,
        origin: pose(robot.tool()),
        parent: urdf_rs::LinkName { link: link_name(n) },
        child: urdf_rs::LinkName {
            link: "tool0".into(),
        },
        axis: Default::default(),
        limit: Default::default(),
        calibration: None,
        dynamics: None,
        mimic: None,
        safety_controller: None,
    });
    let doc = urdf_rs::Robot {
        name: robot.name().to_string(),
        version: None,
        links,
        joints,
        materials: Vec::new(),
    };
    urdf_rs::write_to_string(&doc).map_err(|e| UrdfError::Parse(e.to_string()))
}

/// Writes [`to_urdf_string`] to a file.
pub fn write_urdf_file<R: Robot>(robot: &R, path: &Path) -> Result<(), UrdfError> {
    std::fs::write(path, to_urdf_string(robot)?).map_err(UrdfError::Io)
}
