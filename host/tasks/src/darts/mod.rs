//! Robot dart throwing (paper section 3.2, Fig. 7-10): a rapier2d simulation of the vertical
//! throwing plane.
//!
//! What is simulated, in order:
//! 1. **The arm.** Three joints of the robot that turn about axes perpendicular to the throwing
//!    plane (the WAM's J2, J4, J6; the KR 6's A2, A3, A5; the CBi's shoulder, elbow and wrist
//!    flexion) with every other joint held. Their planar geometry is *derived from the 3D model*
//!    of `metaprim-robots`, or of any [`Robot`](metaprim_robots::Robot) such as an arm loaded
//!    from URDF ([`PlanarArm::from_robot`], [`DartSetup::from_urdf_file`]; a test checks it
//!    against the 3D forward kinematics). Each link is a rapier2d rigid body (a capsule with an assumed mass) joined by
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
//!    ([`Fitter`](metaprim_core::dmp::Fitter), 25 bases per joint, fixed goal); executed by RK4 at the simulation step.
//! 6. **The task** ([`DartTask`], a [`Task`](crate::Task)): state = target `(h, v)` on the board, drawn
//!    uniformly on the scoring disc; meta-parameters `[g, τ, ψ]` (the wrist's DMP goal, the speed
//!    factor `T_demo / T`, the yaw), clamped to the wrist's limits, [`TIME_SCALE_RANGE`] and
//!    ±[`YAW_LIMIT_RAD`]; cost `c = 10 ||d − s|| + τ` (paper sec. 3.2, metres). The Kuka adds a
//!    Gaussian release-timing error ([`KUKA_RELEASE_NOISE_S`]) and an upward drift set by the
//!    study ([`KUKA_DRIFT_M`] over a run). The Kuka as the paper ran it (`kuka`) learns
//!    `[g, Δt_release, ψ]` instead: A5's goal, the release time from its nominal moment (in
//!    [`RELEASE_OFFSET_RANGE_S`]) and A1, at the demonstration's speed (τ = 1 in the cost);
//!    `kuka-speed` is the same robot learning `[g, τ, ψ]` ([`SecondMeta`]).
//!
//! Coordinates: in the plane, `x` horizontal away from the robot's yaw axis, `z` up from the
//! floor. On the board, `h` to the thrower's left (world +y) and `v` up, both from the bull, in
//! metres.
//!
//! Files, one layer each: `board` (fields and their geometry), `arm` (the planar arm
//! from a 3D model and each robot's set-up), `demonstration` (the human-like throw, the DMP
//! imitating it, the joint reference), `physics` ([`simulate_throw`]: the rapier2d world, the
//! release, the flight), `task` ([`DartTask`], the cost, the Kuka's noise). Everything is
//! re-exported here, so `metaprim_tasks::darts::X` names every item; the study crate's `darts`
//! module is the study side: the evaluation game, the result files and the learners' tuned
//! defaults.

mod arm;
mod board;
mod demonstration;
mod physics;
mod task;

pub use arm::{
    clamp_meta, ArmError, DartRobot, DartSetup, DartUrdfError, PlanarArm, Release, SecondMeta,
    ThrowingJoints, RELEASE_OFFSET_RANGE_S, TIME_SCALE_RANGE, YAW_LIMIT_RAD,
};
pub use board::{
    around_the_clock, field_at, field_centre, Field, BOARD_NUMBERS, BOARD_RADIUS_M, BULL_RADIUS_M,
    FIELD_CENTRE_RADIUS_M,
};
pub use demonstration::{
    DmpReference, HumanThrow, JointReference, ThrowPrimitive, DART_BASES, DEMO_SAMPLE_S,
};
pub use physics::{simulate_throw, ThrowNoise, ThrowOutcome, TraceFrame, GRAVITY_M_S2};
pub use task::{dart_cost, DartTask, DartThrow, KUKA_DRIFT_M, KUKA_RELEASE_NOISE_S};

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
    /// The robot cannot be reduced to the planar thrower (joints missing, out of order, or not
    /// all normal to one vertical plane).
    Arm(ArmError),
    /// The imitation fit or the DMP refused (the message says why).
    Fit(String),
}

impl std::fmt::Display for DartsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DartsError::NotFinite(w) => write!(f, "{w} is NaN or infinite"),
            DartsError::YawOutOfRange(y) => write!(f, "yaw {y} rad turns away from the wall"),
            DartsError::BadTimeScale(t) => write!(f, "time scale {t} must be positive"),
            DartsError::Arm(e) => write!(f, "the throwing arm: {e}"),
            DartsError::Fit(w) => write!(f, "throwing primitive: {w}"),
        }
    }
}

impl std::error::Error for DartsError {}
