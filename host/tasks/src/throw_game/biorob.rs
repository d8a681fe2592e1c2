//! The BioRob set-up of paper sec. 3.4.4 (Fig. 21, 23) in rapier2d: the behaviour level of the
//! ball-throwing game on a two-joint planar throwing arm.
//!
//! # The arm and the throw
//! The arm of [`BIOROB_THROWER`] (`metaprim-robots`, with its sources): a fixed shoulder 0.80 m
//! above the ground, two links (0.40 m, 0.35 m; capsules of 0.3 and 0.2 kg) on revolute joints
//! with PD motors (kp = 10 000 /s², kd = 200 /s, as the dart arms) tracking a joint reference.
//! The meta-parameters γ = (a, t_acc) are the acceleration magnitude (rad/s²) and its duration
//! (s), the same for both joints. From the start posture q⁰ (cocked back) the reference is the
//! paper's motion: both joints accelerate by a for t_acc, brake by −a for another t_acc (to rest
//! at q⁰ + a t_acc²), then return to q⁰ (a cosine blend over [`RETURN_S`]). The reference is
//! clamped to the joint limits.
//!
//! # The receptacle and the release
//! The ball sits in a funnel at the end of the second link, opening along the direction the
//! receptacle moves (the link's forward normal u). A funnel holds the ball as long as it pushes
//! it: while the receptacle's acceleration minus gravity has a positive component along u. The
//! ball leaves when that component turns negative once braking has started (for weak throws
//! gravity keeps it in a while longer; before braking the reference drives the receptacle into
//! the ball, and the first steps' sag under gravity does not count), with the receptacle's position and velocity; from then on
//! it is a free rapier body (no drag: a ball at ≤ 6 m/s over 2.5 m). The funnel's walls are not
//! simulated as contacts (the ball cannot leave backwards or sideways from a funnel, so only the
//! release instant and velocity matter). A ball that is never released (the throw too weak to
//! overcome gravity) is carried back and counts as landing at the robot's foot.
//!
//! # The targets and the cost
//! The targets are holes in a wall [`BiorobThrower::target_distance_m`] = 2.5 m from the shoulder,
//! centred at 0.9, 1.2 and 1.5 m, [`HOLE_HALF_HEIGHT_M`] = 0.1 m either way (the paper gives no
//! size). The impact position b is the height at which the ball crosses the wall plane; a ball
//! reaching the floor first gets its landing height 0 minus the distance it fell short (so the
//! cost still says how far off it was). The cost is the paper's c = Σ_{i∈{1,2}} θ̈_i² + t_acc² +
//! (b − s)² with both joints' magnitude a, in units of the limits and weighted by
//! [`EFFORT_WEIGHT`] = 0.01: c = w (2 (a/a_max)² + (t_acc/t_max)²) + (b − s)². In SI units the
//! acceleration term (a² ≈ 900 (rad/s²)²) would swamp any distance; as in the simulation
//! ([`super::VELOCITY_WEIGHT`]) the effort must only break ties between throws that hit.
//!
//! # Target 3 is hard
//! Stronger throws (larger a or t_acc) fly higher only up to a point: the arm then releases the
//! ball having rotated past the forward direction, and it flies downwards fast. From the start
//! posture the highest crossing within the limits is only a few cm above target 3's centre
//! (`target_3_sits_at_the_limit_of_the_reachable_heights`), so only a narrow set of parameters
//! hits it, as in the paper.
//!
//! # Reproducibility
//! "Executing the throw with identical parameters will only land at the same target in
//! approximately 60 % of the throws" (sec. 3.4.4; small differences in putting the ball in the
//! holder). Modelled as a random perturbation of the release: the release speed scaled by
//! (1 + σ_v ε₁) and its direction turned by σ_θ ε₂, ε ~ N(0, 1) from the set-up's own seeded
//! generator, with [`REPRO_NOISE`] = (σ_v, σ_θ) = (4 %, 0.04 rad). The paper gives the rate,
//! not the deviations; they are calibrated to it: both scaled together (the ratio of the first
//! guess, 1 % of speed per 0.01 rad), by `calibrate_reproducibility` (ignored test; each
//! target's best noise-free throw on a 30 x 30 grid of the meta-parameter box, 400 noisy
//! throws each), the mean share of identical throws that hit their target is 0.91 at (2 %,
//! 0.02 rad), 0.74 at 3 %, 0.67 at 3.5 %, **0.61 at 4 %** (0.55 / 0.64 / 0.63 for targets
//! 1 / 2 / 3) and 0.52 at 5 %. `identical_throws_often_miss_their_target` (the same throws, 150
//! each, seed 5) measures 0.59 / 0.61 / 0.61, mean 0.60. (The first guess, 2 %, gave 81 % for
//! a less robust throw at target 2 and 91 % for the best ones.)

use super::thrower::Thrower;
use super::{ThrowError, ThrowOutcome};
use metaprim_core::Rng;
use metaprim_robots::{BiorobThrower, BIOROB_THROWER};
use rapier2d::prelude::*;

/// Half the height of a target hole, m (assumed; the paper gives no size).
pub const HOLE_HALF_HEIGHT_M: f64 = 0.1;
/// Weight of the effort terms of the cost (module docs).
pub const EFFORT_WEIGHT: f64 = 0.01;
/// Release noise (relative speed, direction in rad), standard deviations, calibrated to the
/// paper's ~60 % reproducibility (module docs).
pub const REPRO_NOISE: [f64; 2] = [0.04, 0.04];
/// Duration of the return to the start posture, s.
pub const RETURN_S: f64 = 0.6;
/// Simulation step, s.
pub const DT_S: f64 = 0.001;
/// The initial meta-parameters (a in rad/s², t_acc in s): a weak throw that falls short of the
/// wall (module docs of [`BiorobSim`]).
pub const INITIAL_META: [f64; 2] = [30.0, 0.10];
const KP: f64 = 10_000.0;
const KD: f64 = 200.0;
const G: f64 = 9.81;

/// The BioRob set-up (module docs): the arm, the targets, the noise and its generator.
#[derive(Clone, Debug)]
pub struct BiorobSim {
    arm: BiorobThrower,
    noise: [f64; 2],
    rng: Rng,
}

/// What one simulated throw did, beyond the game's [`ThrowOutcome`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BiorobThrow {
    /// The game's view: cost, target hit, impact height b (in `landing_x`).
    pub outcome: ThrowOutcome,
    /// Release time and velocity (m/s), `None` if the ball was never released.
    pub release: Option<(f64, [f64; 2])>,
    /// Largest tracking error of either joint until the release, rad.
    pub max_tracking_error_rad: f64,
}

/// The reference of the module docs at time `t`: positions and velocities of both joints.
fn reference(arm: &BiorobThrower, a: f64, t_acc: f64, t: f64) -> ([f64; 2], [f64; 2]) {
    let q0 = arm.start_posture_rad;
    let (dq, dqd) = if t <= t_acc {
        (0.5 * a * t * t, a * t)
    } else if t <= 2.0 * t_acc {
        let u = t - t_acc;
        (
            0.5 * a * t_acc * t_acc + a * t_acc * u - 0.5 * a * u * u,
            a * (t_acc - u),
        )
    } else if t <= 2.0 * t_acc + RETURN_S {
        let swing = a * t_acc * t_acc;
        let s = (t - 2.0 * t_acc) / RETURN_S * core::f64::consts::PI;
        (
            swing * 0.5 * (1.0 + s.cos()),
            -swing * 0.5 * s.sin() * core::f64::consts::PI / RETURN_S,
        )
    } else {
        (0.0, 0.0)
    };
    let mut q = [0.0; 2];
    let mut qd = [0.0; 2];
    for k in 0..2 {
        let (lo, hi) = arm.joint_limits_rad[k];
        q[k] = (q0[k] + dq).clamp(lo, hi);
        let v = arm.velocity_limit_rad_s;
        qd[k] = dqd.clamp(-v, v);
    }
    (q, qd)
}

fn v2(x: f64, z: f64) -> Vector {
    Vector::new(x as Real, z as Real)
}

impl Default for BiorobSim {
    fn default() -> Self {
        Self::new(0)
    }
}

impl BiorobSim {
    /// The set-up of the module docs with its noise drawn from a generator seeded by `seed`.
    pub fn new(seed: u64) -> Self {
        Self {
            arm: BIOROB_THROWER,
            noise: REPRO_NOISE,
            rng: Rng::new(seed),
        }
    }

    /// The same set-up with other release-noise deviations (finite, ≥ 0; `[0, 0]` =
    /// reproducible throws). `None` for a bad value.
    pub fn with_noise(mut self, noise: [f64; 2]) -> Option<Self> {
        noise.iter().all(|v| v.is_finite() && *v >= 0.0).then(|| {
            self.noise = noise;
            self
        })
    }

    /// The release-noise generator in its current state (what a study's checkpoint keeps:
    /// everything else of the set-up is fixed).
    pub fn noise_rng(&self) -> &Rng {
        &self.rng
    }

    /// Puts a [`BiorobSim::noise_rng`] back: the next throws draw the noise the saved set-up's
    /// would have drawn.
    pub fn set_noise_rng(&mut self, rng: Rng) {
        self.rng = rng;
    }

    /// The arm.
    pub fn arm(&self) -> &BiorobThrower {
        &self.arm
    }

    /// Limits of the meta-parameters (a, t_acc).
    pub fn meta_limits(&self) -> [(f64, f64); 2] {
        [self.arm.accel_limits_rad_s2, self.arm.duration_limits_s]
    }

    /// (a, t_acc) in units of their upper limits.
    pub fn to_unit(&self, meta: [f64; 2]) -> [f64; 2] {
        [
            meta[0] / self.arm.accel_limits_rad_s2.1,
            meta[1] / self.arm.duration_limits_s.1,
        ]
    }

    /// (a, t_acc) from units of their upper limits.
    pub fn from_unit(&self, unit: [f64; 2]) -> [f64; 2] {
        [
            unit[0] * self.arm.accel_limits_rad_s2.1,
            unit[1] * self.arm.duration_limits_s.1,
        ]
    }

    /// The target hit by a crossing at height `b`, if any.
    pub fn target_at(&self, b: f64) -> Option<usize> {
        self.arm
            .target_heights_m
            .iter()
            .position(|h| (b - h).abs() <= HOLE_HALF_HEIGHT_M)
    }

    /// The cost (module docs) of meta-parameters `meta` with impact height `b` against target
    /// height `s`.
    pub fn cost(&self, meta: [f64; 2], b: f64, s: f64) -> f64 {
        let a = meta[0] / self.arm.accel_limits_rad_s2.1;
        let t = meta[1] / self.arm.duration_limits_s.1;
        EFFORT_WEIGHT * (2.0 * a * a + t * t) + (b - s) * (b - s)
    }

    /// One throw aimed at `target` with `meta` (must lie inside the limits: clamp first) and the
    /// release perturbed by `eps` (standard normal numbers, scaled by the set-up's noise).
    pub fn simulate(
        &self,
        target: usize,
        meta: [f64; 2],
        eps: [f64; 2],
    ) -> Result<BiorobThrow, ThrowError> {
        let s = *self
            .arm
            .target_heights_m
            .get(target)
            .ok_or(ThrowError::BadTarget)?;
        if !meta.iter().chain(&eps).all(|v| v.is_finite()) {
            return Err(ThrowError::NotFinite);
        }
        let [(alo, ahi), (tlo, thi)] = self.meta_limits();
        if !(alo..=ahi).contains(&meta[0]) || !(tlo..=thi).contains(&meta[1]) {
            return Err(ThrowError::OutOfLimits);
        }
        let (release, b, max_err) = self.fly(meta, eps);
        let hit = self.target_at(b);
        Ok(BiorobThrow {
            outcome: ThrowOutcome {
                cost: self.cost(meta, b, s),
                hit,
                landing_x: b,
            },
            release,
            max_tracking_error_rad: max_err,
        })
    }

    /// The rapier world and its stepping loop: returns the release (time, velocity), the impact
    /// height b and the largest tracking error before the release.
    fn fly(&self, meta: [f64; 2], eps: [f64; 2]) -> (Option<(f64, [f64; 2])>, f64, f64) {
        let arm = &self.arm;
        let [a, t_acc] = meta;
        let mut world = PhysicsWorld::new();
        world.gravity = v2(0.0, -G);
        world.integration_parameters.dt = DT_S as Real;
        world.integration_parameters.num_solver_iterations = 8;
        let none = InteractionGroups::none();
        let h0 = arm.shoulder_height_m;
        let q0 = arm.start_posture_rad;
        let base = world
            .bodies
            .insert(RigidBodyBuilder::fixed().translation(v2(0.0, h0)));
        // Link k points along its body's +z; body rotation (counter-clockwise) = −φ_k, with φ_k
        // the absolute angle from the vertical, positive towards the targets.
        let phi = [q0[0], q0[0] + q0[1]];
        let elbow = [
            arm.link_lengths_m[0] * phi[0].sin(),
            h0 + arm.link_lengths_m[0] * phi[0].cos(),
        ];
        let starts = [[0.0, h0], elbow];
        let mut links = [base; 2];
        for k in 0..2 {
            let body = RigidBodyBuilder::dynamic()
                .translation(v2(starts[k][0], starts[k][1]))
                .rotation(-phi[k] as Real)
                .build();
            let h = world.bodies.insert(body);
            let col = ColliderBuilder::capsule_from_endpoints(
                v2(0.0, 0.0),
                v2(0.0, arm.link_lengths_m[k]),
                0.03,
            )
            .mass(arm.link_masses_kg[k] as Real)
            .collision_groups(none)
            .build();
            world
                .colliders
                .insert_with_parent(col, h, &mut world.bodies);
            links[k] = h;
        }
        let joints = [0, 1].map(|k| {
            let (parent, anchor) = if k == 0 {
                (base, v2(0.0, 0.0))
            } else {
                (links[0], v2(0.0, arm.link_lengths_m[0]))
            };
            let (lo, hi) = arm.joint_limits_rad[k];
            // rapier's joint angle is body2's rotation minus body1's: −q_k.
            let j = RevoluteJointBuilder::new()
                .local_anchor1(anchor)
                .local_anchor2(v2(0.0, 0.0))
                .limits([-hi as Real, -lo as Real])
                .motor(-q0[k] as Real, 0.0, KP as Real, KD as Real)
                .build();
            world.impulse_joints.insert(parent, links[k], j, true)
        });

        let tip_local = v2(0.0, arm.link_lengths_m[1]);
        let tip = |w: &PhysicsWorld| {
            let b = &w.bodies[links[1]];
            let p = b.position().transform_point(tip_local);
            let v = b.velocity_at_point(p);
            let ang = -(b.rotation().angle() as f64);
            (
                [p.x as f64, p.y as f64],
                [v.x as f64, v.y as f64],
                [ang.cos(), -ang.sin()],
            )
        };
        let wall = arm.target_distance_m;
        let t_end = 2.0 * t_acc + RETURN_S;
        let max_steps = ((t_end + 3.0) / DT_S).ceil() as usize;
        let mut prev_v: Option<[f64; 2]> = None;
        let mut ball: Option<RigidBodyHandle> = None;
        let mut release = None;
        let mut max_err: f64 = 0.0;
        let mut prev_p = [0.0, h0];
        for step in 0..max_steps {
            let t = step as f64 * DT_S;
            let (q, qd) = reference(arm, a, t_acc, t);
            for k in 0..2 {
                if let Some(j) = world.impulse_joints.get_mut(joints[k], true) {
                    j.data.set_motor(
                        JointAxis::AngX,
                        -q[k] as Real,
                        -qd[k] as Real,
                        KP as Real,
                        KD as Real,
                    );
                }
            }
            if ball.is_none() {
                let (p, v, u) = tip(&world);
                let r0 = -(world.bodies[links[0]].rotation().angle() as f64);
                let r1 = -(world.bodies[links[1]].rotation().angle() as f64);
                let err = (r0 - q[0]).abs().max((r1 - r0 - q[1]).abs());
                max_err = max_err.max(err);
                let pushes = match prev_v {
                    Some(pv) => {
                        let acc = [(v[0] - pv[0]) / DT_S, (v[1] - pv[1]) / DT_S + G];
                        acc[0] * u[0] + acc[1] * u[1] > 0.0
                    }
                    None => true,
                };
                prev_v = Some(v);
                // Only once braking has started: before it the reference accelerates the
                // receptacle into the ball (the first steps' sag under gravity is no release).
                if !pushes && t >= t_acc {
                    // Release, perturbed: speed × (1 + σ_v ε₁), direction turned by σ_θ ε₂.
                    let (c, s) = (
                        (self.noise[1] * eps[1]).cos(),
                        (self.noise[1] * eps[1]).sin(),
                    );
                    let k = 1.0 + self.noise[0] * eps[0];
                    let vr = [k * (c * v[0] - s * v[1]), k * (s * v[0] + c * v[1])];
                    let body = RigidBodyBuilder::dynamic()
                        .translation(v2(p[0], p[1]))
                        .linvel(v2(vr[0], vr[1]))
                        .build();
                    let h = world.bodies.insert(body);
                    world.colliders.insert_with_parent(
                        ColliderBuilder::ball(0.03)
                            .mass(0.05)
                            .collision_groups(none)
                            .build(),
                        h,
                        &mut world.bodies,
                    );
                    ball = Some(h);
                    release = Some((t, vr));
                    prev_p = p;
                } else if t > t_end {
                    // Never released: carried back, counted at the robot's foot.
                    return (None, -wall, max_err);
                }
            }
            world.step();
            if let Some(h) = ball {
                let p = world.bodies[h].translation();
                let p = [p.x as f64, p.y as f64];
                if p[0] >= wall {
                    let f = (wall - prev_p[0]) / (p[0] - prev_p[0]);
                    return (release, prev_p[1] + f * (p[1] - prev_p[1]), max_err);
                }
                if p[1] <= 0.0 {
                    return (release, -(wall - p[0]).max(0.0), max_err);
                }
                prev_p = p;
            }
        }
        (release, prev_p[1] - (wall - prev_p[0]).abs(), max_err)
    }
}

/// The game's view of the BioRob: meta-parameters in units of their upper limits,
/// γ̃ = (a/a_max, t_acc/t_max) ∈ [0.1, 1] × [0.25, 1], so both are of the same size and CrKR's
/// isotropic exploration N(γ̄, σ² I) (which the transition integral assumes) suits both; in these
/// units the cost's effort term is the paper's Σ θ̈_i² + t_acc², weighted by [`EFFORT_WEIGHT`].
impl Thrower for BiorobSim {
    fn state(&self, target: usize) -> Result<f64, ThrowError> {
        self.arm
            .target_heights_m
            .get(target)
            .copied()
            .ok_or(ThrowError::BadTarget)
    }
    fn demonstration(&self) -> Result<([f64; 2], f64), ThrowError> {
        let t = self.simulate(0, INITIAL_META, [0.0; 2])?;
        Ok((self.to_unit(INITIAL_META), t.outcome.cost))
    }
    fn learner_limits(&self) -> [(f64, f64); 2] {
        let [(alo, ahi), (tlo, thi)] = self.meta_limits();
        let (lo, hi) = (self.to_unit([alo, tlo]), self.to_unit([ahi, thi]));
        [(lo[0], hi[0]), (lo[1], hi[1])]
    }
    fn clamp_meta(&self, meta: [f64; 2]) -> [f64; 2] {
        self.to_unit(self.arm.clamp_meta(self.from_unit(meta)))
    }
    fn throw(&mut self, target: usize, meta: [f64; 2]) -> Result<ThrowOutcome, ThrowError> {
        let eps = [self.rng.gaussian(), self.rng.gaussian()];
        let m = self.arm.clamp_meta(self.from_unit(meta));
        Ok(self.simulate(target, m, eps)?.outcome)
    }
    fn cost_for(
        &self,
        target: usize,
        meta: [f64; 2],
        outcome: &ThrowOutcome,
    ) -> Result<f64, ThrowError> {
        Ok(self.cost(self.from_unit(meta), outcome.landing_x, self.state(target)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The highest crossing over a grid of the meta-parameter box (noise-free) and the grid
    /// points hitting each target.
    fn grid(sim: &BiorobSim, n: usize) -> (f64, [f64; 2], [usize; 3]) {
        let [(alo, ahi), (tlo, thi)] = sim.meta_limits();
        let mut best = (f64::MIN, [0.0; 2]);
        let mut hits = [0; 3];
        for i in 0..n {
            for j in 0..n {
                let m = sim.arm().clamp_meta([
                    alo + (ahi - alo) * i as f64 / (n - 1) as f64,
                    tlo + (thi - tlo) * j as f64 / (n - 1) as f64,
                ]);
                let t = sim.simulate(0, m, [0.0; 2]).unwrap();
                if t.outcome.landing_x > best.0 {
                    best = (t.outcome.landing_x, m);
                }
                if let Some(k) = t.outcome.hit {
                    hits[k] += 1;
                }
            }
        }
        (best.0, best.1, hits)
    }

    #[test]
    fn target_3_sits_at_the_limit_of_the_reachable_heights() {
        let sim = BiorobSim::new(1);
        let (top, at, hits) = grid(&sim, 12);
        println!("highest crossing {top:.3} m at {at:?}; grid hits per target {hits:?}");
        assert!(top > 1.5 && top < 1.75, "{top}");
        assert!(hits[0] > 0 && hits[1] > 0 && hits[2] > 0, "{hits:?}");
        assert!(hits[2] < hits[0] && hits[2] < hits[1], "{hits:?}");
    }

    #[test]
    fn the_demonstration_falls_short_and_the_arm_tracks_its_reference() {
        let sim = BiorobSim::new(1);
        let t = sim.simulate(0, INITIAL_META, [0.0; 2]).unwrap();
        println!("{t:?}");
        assert_eq!(t.outcome.hit, None);
        assert!(t.outcome.landing_x < 0.8, "{t:?}");
        let (_, v) = t.release.unwrap();
        assert!(v[0] > 0.0);
        assert!(t.max_tracking_error_rad < 0.1, "{t:?}");
        // Deterministic for the same noise.
        assert_eq!(sim.simulate(0, INITIAL_META, [0.0; 2]).unwrap(), t);
    }

    /// The best noise-free throw of the 30 x 30 grid of [`calibrate_reproducibility`] at each
    /// target (unit meta-parameters), thrown 150 times each with the noise: the share that hits
    /// the aimed target is the reproducibility [`REPRO_NOISE`] is calibrated to (paper ~60 %).
    #[test]
    fn identical_throws_often_miss_their_target() {
        let best = [
            [0.503448275862069, 0.9224137931034484],
            [0.7517241379310344, 0.8189655172413793],
            [0.9689655172413794, 0.6637931034482759],
        ];
        let mut sim = BiorobSim::new(5);
        let quiet = sim.clone().with_noise([0.0; 2]).unwrap();
        let n = 150;
        let mut rates = [0.0; 3];
        for (k, unit) in best.into_iter().enumerate() {
            let m = sim.from_unit(unit);
            let b = quiet.simulate(k, m, [0.0; 2]).unwrap().outcome.landing_x;
            // Without noise each throw lands within 1 cm of its target's centre.
            assert!((b - sim.arm().target_heights_m[k]).abs() < 0.01, "{k}: {b}");
            let hits = (0..n)
                .filter(|_| sim.throw(k, unit).unwrap().hit == Some(k))
                .count();
            rates[k] = hits as f64 / n as f64;
        }
        let mean = rates.iter().sum::<f64>() / 3.0;
        println!("identical throws hit their target in {rates:.3?}, mean {mean:.3}");
        // Measured 0.59 / 0.61 / 0.61, mean 0.60 (module docs); the paper's ~60 %.
        assert!((0.5..=0.7).contains(&mean), "{rates:?}");
        assert!(rates.iter().all(|r| (0.4..=0.8).contains(r)), "{rates:?}");
    }

    /// The noise-free throw (unit meta-parameters) whose crossing lies closest to target
    /// `k`'s centre, on an `n` x `n` grid of the meta-parameter box; and its distance, m.
    fn best_throw(sim: &BiorobSim, k: usize, n: usize) -> ([f64; 2], f64) {
        let quiet = sim.clone().with_noise([0.0; 2]).unwrap();
        let [(alo, ahi), (tlo, thi)] = sim.meta_limits();
        let c = sim.arm().target_heights_m[k];
        let mut best = ([0.0; 2], f64::MAX);
        for i in 0..n {
            for j in 0..n {
                let m = sim.arm().clamp_meta([
                    alo + (ahi - alo) * i as f64 / (n - 1) as f64,
                    tlo + (thi - tlo) * j as f64 / (n - 1) as f64,
                ]);
                let b = quiet.simulate(k, m, [0.0; 2]).unwrap().outcome.landing_x;
                if (b - c).abs() < best.1 {
                    best = (sim.to_unit(m), (b - c).abs());
                }
            }
        }
        best
    }

    /// The calibration of [`REPRO_NOISE`] (ignored: about 10 000 throws): per noise (both
    /// deviations scaled together from (1 %, 0.01 rad)), the share of identical throws that hit
    /// the aimed target, for each target's best noise-free throw. `cargo test -p metaprim-host
    /// --lib calibrate_reproducibility -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn calibrate_reproducibility() {
        let base = BiorobSim::new(7);
        let best: Vec<([f64; 2], f64)> = (0..3).map(|k| best_throw(&base, k, 30)).collect();
        println!("best noise-free throws (unit meta, distance to the centre): {best:?}");
        for f in [1.0, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0] {
            let mut rates = [0.0; 3];
            for (k, (unit, _)) in best.iter().enumerate() {
                let mut sim = BiorobSim::new(11 + k as u64)
                    .with_noise([0.01 * f, 0.01 * f])
                    .unwrap();
                let n = 400;
                let hits = (0..n)
                    .filter(|_| sim.throw(k, *unit).unwrap().hit == Some(k))
                    .count();
                rates[k] = hits as f64 / n as f64;
            }
            let mean = rates.iter().sum::<f64>() / 3.0;
            println!(
                "noise ({:.1} %, {:.3} rad): hit rates {rates:.3?}, mean {mean:.3}",
                f,
                0.01 * f
            );
        }
    }

    #[test]
    fn bad_input_is_an_error_and_meta_parameters_are_clamped() {
        let sim = BiorobSim::new(1);
        assert_eq!(
            sim.simulate(3, INITIAL_META, [0.0; 2]).err(),
            Some(ThrowError::BadTarget)
        );
        assert_eq!(
            sim.simulate(0, [f64::NAN, 0.1], [0.0; 2]).err(),
            Some(ThrowError::NotFinite)
        );
        assert_eq!(
            sim.simulate(0, INITIAL_META, [f64::INFINITY, 0.0]).err(),
            Some(ThrowError::NotFinite)
        );
        assert_eq!(
            sim.simulate(0, [500.0, 0.1], [0.0; 2]).err(),
            Some(ThrowError::OutOfLimits)
        );
        assert_eq!(Thrower::clamp_meta(&sim, [7.0, 9.0]), [1.0, 1.0]);
        assert_eq!(Thrower::clamp_meta(&sim, [-1.0, 0.0]), [0.1, 0.25]);
        assert!(sim.clone().with_noise([-0.1, 0.0]).is_none());
        assert!(sim.clone().with_noise([f64::NAN, 0.0]).is_none());
        assert!(Thrower::state(&sim, 3).is_err());
    }
}
