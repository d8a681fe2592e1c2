//! One throw in rapier2d: the arm's links and PD motors tracking a joint reference, the dart
//! carried by the hand until its release, its free flight under gravity and air drag, and where
//! it meets the wall (see the module docs of [`crate::darts`] for the model).
//!
//! [`simulate_throw`] runs it as three named steps: [`ThrowWorld::new`] sets up the rapier world,
//! [`ThrowWorld::fly`] steps it (driving the motors, detecting the release, applying drag and
//! finding the wall crossing), and [`Flight::score`] places the end point on the board. The
//! operations and their order are those of one long loop; splitting it changed no number.
//!
//! Fails ([`DartsError`]) on a yaw, noise or duration that is not finite or out of range; a throw
//! that never reaches the wall is an outcome, not an error.

use super::arm::{DartSetup, PlanarArm, Release};
use super::board::{field_at, Field};
use super::demonstration::JointReference;
use super::DartsError;
use rapier2d::prelude::*;

/// Gravity, m/s².
pub const GRAVITY_M_S2: f64 = 9.81;

/// Air density for the dart's drag, kg/m³.
const AIR_DENSITY_KG_M3: f64 = 1.2;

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
    let duration = check_inputs(reference, yaw_rad, noise)?;
    // Start posture.
    let (mut q_ref, mut qd_ref) = reference.sample(0.0);
    setup.arm.clamp(&mut q_ref, &mut qd_ref);
    let wall_x = setup.board_distance_m / yaw_rad.cos();
    let mut world = ThrowWorld::new(setup, &q_ref, wall_x);
    let flight = world.fly(reference, duration, noise, trace_every, wall_x);
    Ok(flight.score(setup, yaw_rad, wall_x, noise))
}

/// The checks of [`simulate_throw`]'s inputs; returns the movement's duration.
fn check_inputs(
    reference: &dyn JointReference,
    yaw_rad: f64,
    noise: ThrowNoise,
) -> Result<f64, DartsError> {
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
    Ok(duration)
}

/// A plane point or vector in rapier's scalar.
fn v2(p: [f64; 2]) -> Vector {
    Vector::new(p[0] as Real, p[1] as Real)
}

/// The rapier world of one throw: a fixed base at the shoulder, the three links (capsules with
/// the set-up's masses, no collisions among them) on revolute joints with limits and PD motors,
/// the wall, and after the release the dart.
struct ThrowWorld<'a> {
    setup: &'a DartSetup,
    world: PhysicsWorld,
    links: [RigidBodyHandle; 3],
    joints: [ImpulseJointHandle; 3],
    dart: Option<RigidBodyHandle>,
}

/// What the stepping loop of one throw recorded.
struct Flight {
    /// Where the flight ended: the wall crossing (`true`) or the point on the floor (`false`);
    /// `None` if the time ran out first.
    end: Option<([f64; 2], bool)>,
    /// The dart's (or, before the release, the hand's) last position.
    last_dart: [f64; 2],
    release_t: Option<f64>,
    release_v: [f64; 2],
    steps: usize,
    max_err: f64,
    trace: Vec<TraceFrame>,
}

impl<'a> ThrowWorld<'a> {
    /// Sets up the world with the arm at the start posture `q_ref` (motors holding it) and the
    /// wall at in-plane distance `wall_x`.
    fn new(setup: &'a DartSetup, q_ref: &[f64; 3], wall_x: f64) -> Self {
        let arm = &setup.arm;
        let dt = setup.dt_s;
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, -GRAVITY_M_S2 as Real);
        world.integration_parameters.dt = dt as Real;
        world.integration_parameters.num_solver_iterations = 8;

        let none = InteractionGroups::none();
        let pts = arm.points(q_ref);
        let angles = arm.link_angles(q_ref);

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
            // The link in its own frame: the reference link vector rotated back by nothing (the
            // body angle is the accumulated joint angle, the link vector is given at angle 0).
            let col = ColliderBuilder::capsule_from_endpoints(
                Vector::new(0.0, 0.0),
                v2(arm.links[k]),
                0.04,
            )
            .mass(setup.link_mass_kg[k] as Real)
            .collision_groups(none)
            .build();
            world
                .colliders
                .insert_with_parent(col, h, &mut world.bodies);
            links[k] = h;
        }
        let joints = [0, 1, 2].map(|k| {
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
            // Joint frames are aligned with the bodies, so rapier's joint angle is the difference
            // of the link angles, `sign[k]·q[k]`.
            let rel0 = arm.sign[k] * q_ref[k];
            let j = RevoluteJointBuilder::new()
                .local_anchor1(anchor1)
                .local_anchor2(Vector::new(0.0, 0.0))
                .limits([lo as Real, hi as Real])
                .motor(rel0 as Real, 0.0, setup.kp as Real, setup.kd as Real)
                .build();
            world.impulse_joints.insert(parent, links[k], j, true)
        });

        // The wall, a fixed collider the dart can hit, its face 2 cm behind the board plane so
        // the crossing is detected before any contact.
        let wall = world
            .bodies
            .insert(RigidBodyBuilder::fixed().translation(Vector::new(wall_x as Real + 0.07, 1.5)));
        world.colliders.insert_with_parent(
            ColliderBuilder::cuboid(0.05, 1.5).build(),
            wall,
            &mut world.bodies,
        );
        ThrowWorld {
            setup,
            world,
            links,
            joints,
            dart: None,
        }
    }

    fn arm(&self) -> &'a PlanarArm {
        &self.setup.arm
    }

    /// The stepping loop: at each step the motors get the clamped reference, the tracking error
    /// is measured (during the movement), the release is detected and the dart launched, drag acts
    /// on a flying dart, a frame is recorded, the world steps, and the flight ends when the dart
    /// crosses the wall or reaches the floor (or after `duration + 3` s).
    fn fly(
        &mut self,
        reference: &mut dyn JointReference,
        duration: f64,
        noise: ThrowNoise,
        trace_every: usize,
        wall_x: f64,
    ) -> Flight {
        let setup = self.setup;
        let arm = self.arm();
        let dt = setup.dt_s;
        let release_time = match setup.release {
            Release::Timed { fraction } => Some(fraction * duration + noise.release_delay_s),
            Release::Launcher { .. } => None,
        };
        let drag_k = 0.5 * AIR_DENSITY_KG_M3 * setup.dart_cda_m2;
        let mut release_t = None;
        let mut release_v = [0.0; 2];
        let mut prev_hand_v: Option<[f64; 2]> = None;
        let mut prev_dart = self.hand_point().0;
        let mut trace = Vec::new();
        let mut max_err: f64 = 0.0;
        let t_max = duration + 3.0;
        let max_steps = (t_max / dt).ceil() as usize;
        let mut steps = 0;
        let mut end: Option<([f64; 2], bool)> = None;

        while steps < max_steps {
            let t = steps as f64 * dt;
            let (mut q, mut qd) = reference.sample(t);
            arm.clamp(&mut q, &mut qd);
            self.drive(&q, &qd);
            if t <= duration {
                max_err = max_err.max(self.tracking_error(&q));
            }

            // Release?
            if self.dart.is_none() {
                let (p, v) = self.hand_point();
                let go = match setup.release {
                    Release::Timed { .. } => release_time.is_some_and(|rt| t >= rt),
                    Release::Launcher { mu } => match prev_hand_v {
                        Some(pv) if t > 0.05 => self.slides_off_launcher(mu, v, pv),
                        _ => false,
                    },
                };
                prev_hand_v = Some(v);
                if go {
                    self.launch_dart(p, v);
                    release_t = Some(t);
                    release_v = v;
                }
                prev_dart = p;
            }
            self.apply_drag(drag_k);

            if trace_every > 0 && steps % trace_every == 0 {
                trace.push(TraceFrame {
                    t_s: t,
                    arm: self.arm_points(),
                    dart: prev_dart,
                    released: self.dart.is_some(),
                });
            }

            self.world.step();
            steps += 1;

            if let Some(p) = self.dart_position() {
                let ended = wall_or_floor(prev_dart, p, wall_x);
                prev_dart = p;
                if ended.is_some() {
                    end = ended;
                    break;
                }
            }
        }
        if trace_every > 0 {
            trace.push(TraceFrame {
                t_s: steps as f64 * dt,
                arm: trace.last().map(|f| f.arm).unwrap_or([arm.shoulder; 4]),
                dart: prev_dart,
                released: self.dart.is_some(),
            });
        }
        Flight {
            end,
            last_dart: prev_dart,
            release_t,
            release_v,
            steps,
            max_err,
            trace,
        }
    }

    /// Sets the motors' targets to the (clamped) reference `q`, `qd`.
    fn drive(&mut self, q: &[f64; 3], qd: &[f64; 3]) {
        let setup = self.setup;
        let arm = &setup.arm;
        for k in 0..3 {
            if let Some(j) = self.world.impulse_joints.get_mut(self.joints[k], true) {
                j.data.set_motor(
                    JointAxis::AngX,
                    (arm.sign[k] * q[k]) as Real,
                    (arm.sign[k] * qd[k]) as Real,
                    setup.kp as Real,
                    setup.kd as Real,
                );
            }
        }
    }

    /// Each link's angle relative to its parent (rapier's joint angle, `sign[k]·q[k]`), from the
    /// bodies' rotations, rad.
    fn relative_angles(&self) -> [f64; 3] {
        let mut rel = [0.0; 3];
        let mut prev_angle = 0.0;
        for k in 0..3 {
            let a = self.world.bodies[self.links[k]].rotation().angle() as f64;
            rel[k] = a - prev_angle;
            prev_angle = a;
        }
        rel
    }

    /// Largest error, over the three joints, of the bodies' joint angles against the reference
    /// `q` (wrapped to ±π), rad.
    fn tracking_error(&self, q: &[f64; 3]) -> f64 {
        let arm = self.arm();
        let rel = self.relative_angles();
        let mut worst: f64 = 0.0;
        for k in 0..3 {
            let want = arm.sign[k] * q[k];
            let e = (rel[k] - want + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            worst = worst.max(e.abs());
        }
        worst
    }

    /// The tool point (hand, launcher) and its velocity in the plane.
    fn hand_point(&self) -> ([f64; 2], [f64; 2]) {
        let b = &self.world.bodies[self.links[2]];
        let p = b.position().transform_point(v2(self.arm().links[2]));
        let v = b.velocity_at_point(p);
        ([p.x as f64, p.y as f64], [v.x as f64, v.y as f64])
    }

    /// The joint points and the tool point of the simulated bodies.
    fn arm_points(&self) -> [[f64; 2]; 4] {
        let arm = self.arm();
        let mut a = [[0.0; 2]; 4];
        a[0] = arm.shoulder;
        for k in 0..3 {
            let b = &self.world.bodies[self.links[k]];
            let p = b.position().transform_point(v2(arm.links[k]));
            a[k + 1] = [p.x as f64, p.y as f64];
        }
        a
    }

    /// The WAM's launcher release rule: with the hand's velocity `v` now and `pv` one step ago,
    /// the force per unit mass the sled must apply to the dart is `a − g`; the dart slides off
    /// forward when its component along the sled's axis is backward and larger than `mu` times
    /// the normal component (taken on either wall of the groove).
    fn slides_off_launcher(&self, mu: f64, v: [f64; 2], pv: [f64; 2]) -> bool {
        let arm = self.arm();
        let dt = self.setup.dt_s;
        let a = [(v[0] - pv[0]) / dt, (v[1] - pv[1]) / dt];
        // Force per unit mass the launcher must apply: a - g.
        let f = [a[0], a[1] + GRAVITY_M_S2];
        let rel = self.relative_angles();
        let q_now = [0, 1, 2].map(|k| rel[k] * arm.sign[k]);
        let u = arm.launcher_direction(&q_now);
        let f_t = f[0] * u[0] + f[1] * u[1];
        let f_n = (-f[0] * u[1] + f[1] * u[0]).abs();
        f_t < -mu * f_n
    }

    /// Releases the dart at the hand's point `p` with its velocity `v`: from now on a free body.
    fn launch_dart(&mut self, p: [f64; 2], v: [f64; 2]) {
        let body = RigidBodyBuilder::dynamic()
            .translation(v2(p))
            .linvel(v2(v))
            .ccd_enabled(true)
            .build();
        let h = self.world.bodies.insert(body);
        self.world.colliders.insert_with_parent(
            ColliderBuilder::ball(0.003)
                .mass(self.setup.dart_mass_kg as Real)
                .build(),
            h,
            &mut self.world.bodies,
        );
        self.dart = Some(h);
    }

    /// Free flight: sets the quadratic air drag `F = −drag_k |v| v` (`drag_k = ½ ρ c_d A`) on a
    /// released dart for the next step.
    fn apply_drag(&mut self, drag_k: f64) {
        if let Some(h) = self.dart {
            let b = &mut self.world.bodies[h];
            let v = b.linvel();
            let speed = (v.x as f64).hypot(v.y as f64);
            b.reset_forces(true);
            let f = [-drag_k * speed * v.x as f64, -drag_k * speed * v.y as f64];
            b.add_force(v2(f), true);
        }
    }

    /// The released dart's position, if released.
    fn dart_position(&self) -> Option<[f64; 2]> {
        self.dart.map(|h| {
            let p = self.world.bodies[h].translation();
            [p.x as f64, p.y as f64]
        })
    }
}

/// Whether the step of the dart from `prev` to `p` ends its flight: crossing the board plane at
/// `wall_x` (the crossing point, interpolated linearly in the step, and `true`), or reaching the
/// floor (the point, and `false`).
fn wall_or_floor(prev: [f64; 2], p: [f64; 2], wall_x: f64) -> Option<([f64; 2], bool)> {
    if p[0] >= wall_x {
        let s = (wall_x - prev[0]) / (p[0] - prev[0]);
        let z = prev[1] + s * (p[1] - prev[1]);
        Some(([wall_x, z], true))
    } else if p[1] <= 0.0 {
        Some((p, false))
    } else {
        None
    }
}

impl Flight {
    /// The throw's outcome on the board: the horizontal position `D tan ψ`, the height of the
    /// wall crossing from the bull plus the drift; a dart that fell short gets the board point
    /// below its landing point minus the remaining horizontal distance.
    fn score(
        self,
        setup: &DartSetup,
        yaw_rad: f64,
        wall_x: f64,
        noise: ThrowNoise,
    ) -> ThrowOutcome {
        let h = setup.board_distance_m * yaw_rad.tan();
        let (impact, reached) = match self.end {
            Some((p, true)) => ([h, p[1] - setup.board_height_m + noise.drift_up_m], true),
            Some((p, false)) => (
                [
                    h,
                    p[1] - setup.board_height_m - (wall_x - p[0]).max(0.0) + noise.drift_up_m,
                ],
                false,
            ),
            None => {
                let p = self.last_dart;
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
        ThrowOutcome {
            impact,
            reached_wall: reached,
            field,
            release_time_s: self.release_t,
            release_velocity: self.release_v,
            steps: self.steps,
            max_tracking_error_rad: self.max_err,
            trace: self.trace,
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::darts::{DartRobot, DartTask, Field, PlanarArm, ThrowNoise};

    const ROBOTS: [DartRobot; 4] = [
        DartRobot::Wam,
        DartRobot::Cbi,
        DartRobot::Kuka,
        DartRobot::KukaSpeed,
    ];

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
    fn the_demonstration_hits_the_board() {
        for robot in ROBOTS {
            let mut task = DartTask::new(robot, 1).unwrap();
            let g0 = task.demo_meta();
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
            let g0 = task.demo_meta();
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
            let limits = task.setup().meta_limits();
            let mid = [0, 1, 2].map(|k| 0.5 * (limits[k].0 + limits[k].1));
            for meta in [
                [100.0, 5.0, 2.0],
                [-100.0, -5.0, -2.0],
                [f64::NAN, mid[1], 0.0],
            ] {
                let m = task.setup().clamp_meta(meta);
                for k in 0..3 {
                    assert!(
                        m[k] >= limits[k].0 && m[k] <= limits[k].1,
                        "{robot:?} {m:?}"
                    );
                }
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
}
