//! The simulated ball-throwing game of paper sec. 3.4.3: the behaviour level's task.
//!
//! # Physics
//! A planar ballistic point mass without drag, thrown from (x, z) = (0, [`LAUNCH_HEIGHT_M`]) with
//! the meta-parameters γ = (ḃ_x, ḃ_z), the initial horizontal and vertical velocities in m/s. It
//! lands at t* = (ḃ_z + √(ḃ_z² + 2 g h))/g (the positive root of h + ḃ_z t − g t²/2 = 0; h > 0, so
//! the root exists for every velocity) at b_x = ḃ_x t*.
//!
//! # Targets
//! Three ground segments ([`TARGETS`]), centred 2, 3 and 4 m from the thrower and 0.4 m wide,
//! worth 1, 2 and 3 points: target 3 is the farthest. Between and beyond them the ground scores
//! nothing (a miss). The initial meta-parameters [`INITIAL_META`] = (2, 1) m/s land the ball at
//! 1.13 m, in front of target 1 (paper: "the meta-parameters used to initialize the learning make
//! the ball drop in front of the first target").
//!
//! # State and cost
//! The state is the chosen target, given to CrKR as the target's centre s_x in m (a 1-D state).
//! A one-hot code would make every pair of targets equally far apart; with the centre, the
//! Gaussian kernel knows that target 2 lies between 1 and 3 and that the meta-parameters change
//! smoothly with the distance, so what is learned for one target informs its neighbours (at a
//! bandwidth of 0.5 m, neighbours have kernel value e⁻² ≈ 0.14).
//!
//! The cost is the paper's c = Σ_{i∈{x,z}} ḃ_i² + (b_x − s_x)² with ḃ_i the initial velocities,
//! b_x the landing position and s_x the desired landing position (the aimed target's centre),
//! with the velocity term weighted by [`VELOCITY_WEIGHT`] = 0.001 s². Unweighted in SI units the
//! velocity term (≈ 20–30 m²/s² for a throw of 3–4 m) would dominate any landing error: the
//! cost's minimum for target 3 would then land at 0.84 m, 3.2 m short of it (for targets 1, 2 at
//! 0.36 m and 0.57 m), and CrKR's cost-weighted regression would drift to short throws. At 0.01
//! (the cannon's weight, sec. 3.1) the minimum lands 4 to 5 cm short of each centre, at 0.001
//! under 1 cm short (grid search, `cost_minimum_lands_on_each_target`). At 0.001 a throw at
//! target 3's centre costs ≈ 0.03 against ≈ 0.12 for one 0.3 m off (at 0.01: 0.30 against 0.39),
//! so CrKR's cost weights tell hits from misses more sharply, and the game's sweep (the study crate's `CrkrBehaviourOptions`) learned faster with it
//! (P(intended) 0.65 against 0.51 after 10 games). [`ThrowGameSim::with_velocity_weight`] sets
//! another weight (1 = the literal formula).

pub mod biorob;
pub mod task;
pub mod thrower;

use core::fmt;

/// Gravity g in m/s².
pub const G: f64 = 9.81;
/// Height of the release point above the ground, in m.
pub const LAUNCH_HEIGHT_M: f64 = 1.0;
/// Weight of the velocity term of the cost, in s².
pub const VELOCITY_WEIGHT: f64 = 0.001;
/// The initial meta-parameters (ḃ_x, ḃ_z) in m/s: they land the ball at 1.13 m, in front of
/// target 1.
pub const INITIAL_META: [f64; 2] = [2.0, 1.0];
/// Limits of the meta-parameters, (low, high) per dimension in m/s: forward throws only, and no
/// faster than 10 m/s per axis (target 3 needs about 5 m/s).
pub const META_LIMITS: [(f64, f64); 2] = [(0.0, 10.0), (-5.0, 10.0)];

/// A target: a segment of the ground line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    /// Centre of the segment, in m from the thrower; also the behaviour level's state s_x.
    pub centre_x_m: f64,
    /// Width of the segment in m.
    pub width_m: f64,
    /// Points for a hit.
    pub points: u8,
}

impl Target {
    /// Whether a landing at `x_m` lies on the segment (edges included).
    pub fn contains(&self, x_m: f64) -> bool {
        (x_m - self.centre_x_m).abs() <= 0.5 * self.width_m
    }
}

/// The three targets, nearest (1 point) to farthest (3 points).
pub const TARGETS: [Target; 3] = [
    Target {
        centre_x_m: 2.0,
        width_m: 0.4,
        points: 1,
    },
    Target {
        centre_x_m: 3.0,
        width_m: 0.4,
        points: 2,
    },
    Target {
        centre_x_m: 4.0,
        width_m: 0.4,
        points: 3,
    },
];

/// Why a throw could not be simulated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ThrowError {
    /// The target index is not 0, 1 or 2.
    BadTarget,
    /// The meta-parameters are not two values.
    DimensionMismatch,
    /// A meta-parameter is NaN or infinite.
    NotFinite,
    /// A meta-parameter lies outside [`META_LIMITS`] (clamp before throwing).
    OutOfLimits,
}

impl fmt::Display for ThrowError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::BadTarget => "target index must be 0, 1 or 2",
            Self::DimensionMismatch => "meta-parameters must be (vx, vz)",
            Self::NotFinite => "meta-parameters are not finite",
            Self::OutOfLimits => "meta-parameters outside the limits",
        })
    }
}

impl std::error::Error for ThrowError {}

/// The result of one throw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThrowOutcome {
    /// The behaviour level's cost c (module docs), > 0.
    pub cost: f64,
    /// The target hit (index 0..3), whichever was aimed at; `None` = a miss.
    pub hit: Option<usize>,
    /// Landing position b_x in m.
    pub landing_x: f64,
}

/// The simulation of sec. 3.4.3. Deterministic: the same target and meta-parameters give the
/// same outcome, bit for bit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThrowGameSim {
    targets: [Target; 3],
    launch_height_m: f64,
    velocity_weight: f64,
}

impl Default for ThrowGameSim {
    fn default() -> Self {
        Self::new()
    }
}

impl ThrowGameSim {
    /// The set-up of the module docs.
    pub const fn new() -> Self {
        Self {
            targets: TARGETS,
            launch_height_m: LAUNCH_HEIGHT_M,
            velocity_weight: VELOCITY_WEIGHT,
        }
    }

    /// The same set-up with another velocity weight of the cost (finite, ≥ 0; 1 = the paper's
    /// formula read in SI units). Returns `None` for a bad weight.
    pub fn with_velocity_weight(mut self, weight: f64) -> Option<Self> {
        if weight.is_finite() && weight >= 0.0 {
            self.velocity_weight = weight;
            Some(self)
        } else {
            None
        }
    }

    /// The targets, nearest first.
    pub fn targets(&self) -> &[Target; 3] {
        &self.targets
    }

    /// The behaviour level's state of aiming at `target`: its centre s_x in m.
    pub fn state(&self, target: usize) -> Result<f64, ThrowError> {
        self.targets
            .get(target)
            .map(|t| t.centre_x_m)
            .ok_or(ThrowError::BadTarget)
    }

    /// The initial meta-parameters γ⁰ (m/s), landing in front of target 1.
    pub fn initial_meta(&self) -> [f64; 2] {
        INITIAL_META
    }

    /// Limits of the meta-parameters, (low, high) in m/s per dimension.
    pub fn meta_limits(&self) -> [(f64, f64); 2] {
        META_LIMITS
    }

    /// `meta` clamped into [`META_LIMITS`] (NaN stays NaN, and `run` then refuses it).
    pub fn clamp_meta(&self, meta: [f64; 2]) -> [f64; 2] {
        let l = META_LIMITS;
        [meta[0].clamp(l[0].0, l[0].1), meta[1].clamp(l[1].0, l[1].1)]
    }

    /// Landing position b_x in m of a throw with initial velocities `meta` = (ḃ_x, ḃ_z).
    pub fn landing_x(&self, meta: &[f64]) -> Result<f64, ThrowError> {
        let [vx, vz] = self.check(meta)?;
        let t = (vz + (vz * vz + 2.0 * G * self.launch_height_m).sqrt()) / G;
        Ok(vx * t)
    }

    fn check(&self, meta: &[f64]) -> Result<[f64; 2], ThrowError> {
        let &[vx, vz] = meta else {
            return Err(ThrowError::DimensionMismatch);
        };
        if !vx.is_finite() || !vz.is_finite() {
            return Err(ThrowError::NotFinite);
        }
        for (v, (lo, hi)) in [vx, vz].into_iter().zip(META_LIMITS) {
            if v < lo || v > hi {
                return Err(ThrowError::OutOfLimits);
            }
        }
        Ok([vx, vz])
    }

    /// The cost c = w Σ ḃ_i² + (b_x − s_x)² (module docs) of velocities `meta` (the first two
    /// entries; missing ones count as 0) landing at `b_x` against the desired landing `s_x`.
    pub fn cost(&self, meta: &[f64], b_x: f64, s_x: f64) -> f64 {
        let v2: f64 = meta.iter().take(2).map(|v| v * v).sum();
        self.velocity_weight * v2 + (b_x - s_x) * (b_x - s_x)
    }

    /// One throw aimed at `target` (0..3) with meta-parameters `meta` = (ḃ_x, ḃ_z) in m/s: the
    /// cost against the aimed target's centre, the target actually hit, the landing position.
    pub fn run(&self, target: usize, meta: &[f64]) -> Result<ThrowOutcome, ThrowError> {
        let s_x = self.state(target)?;
        let b_x = self.landing_x(meta)?;
        let cost = self.cost(meta, b_x, s_x);
        let hit = self.targets.iter().position(|t| t.contains(b_x));
        Ok(ThrowOutcome {
            cost,
            hit,
            landing_x: b_x,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn initial_meta_lands_in_front_of_target_1() {
        let sim = ThrowGameSim::new();
        let out = sim.run(0, &sim.initial_meta()).unwrap();
        let t1 = sim.targets()[0];
        // t* = (1 + √(1 + 19.62))/9.81 = 0.56484 s, b_x = 2 t* = 1.1297 m.
        assert!((out.landing_x - 1.12968).abs() < 1e-4, "{}", out.landing_x);
        assert!(out.landing_x < t1.centre_x_m - 0.5 * t1.width_m);
        assert_eq!(out.hit, None);
        let want = 0.001 * 5.0 + (out.landing_x - 2.0).powi(2);
        assert!((out.cost - want).abs() < 1e-12);
    }

    #[test]
    fn target_3_is_the_farthest() {
        let t = ThrowGameSim::new().targets().to_owned();
        assert!(t[0].centre_x_m < t[1].centre_x_m && t[1].centre_x_m < t[2].centre_x_m);
        assert_eq!(t.map(|t| t.points), [1, 2, 3]);
        // Segments do not overlap: a landing hits at most one target.
        for w in t.windows(2) {
            assert!(w[0].centre_x_m + 0.5 * w[0].width_m < w[1].centre_x_m - 0.5 * w[1].width_m);
        }
    }

    /// Hand computation: with ḃ_z = 0 the flight lasts t* = √(2h/g) = √(2/9.81) = 0.451524 s, so
    /// ḃ_x = s_x / t* lands on the centre: 4.4294, 6.6441, 8.8589 m/s for 2, 3, 4 m.
    #[test]
    fn hand_computed_velocities_hit_each_target() {
        let sim = ThrowGameSim::new();
        let t_star = (2.0f64 / 9.81).sqrt();
        assert!((t_star - 0.451524).abs() < 1e-6);
        for (k, vx) in [4.4294f64, 6.6441, 8.8589].into_iter().enumerate() {
            let out = sim.run(k, &[vx, 0.0]).unwrap();
            assert_eq!(out.hit, Some(k), "target {k}: landed at {}", out.landing_x);
            assert!((out.landing_x - sim.targets()[k].centre_x_m).abs() < 1e-3);
            // Aimed elsewhere, the same throw still hits target k, at a higher cost.
            let other = sim.run((k + 1) % 3, &[vx, 0.0]).unwrap();
            assert_eq!(other.hit, Some(k));
            assert!(other.cost > out.cost + 0.9);
        }
        // A lob: ḃ = (3, 3) m/s, t* = (3 + √(9 + 19.62))/9.81 = (3 + 5.34977)/9.81 = 0.851149 s,
        // b_x = 2.55345 m: between targets 1 and 2, a miss.
        let out = sim.run(1, &[3.0, 3.0]).unwrap();
        assert!((out.landing_x - 2.55345).abs() < 1e-4, "{}", out.landing_x);
        assert_eq!(out.hit, None);
    }

    /// The minimum of the cost over a 0.02 m/s grid lands on the aimed target at weights 0.001
    /// and 0.01 (just short of the centre), and far short of it at weight 1.
    #[test]
    fn cost_minimum_lands_on_each_target() {
        for (w, short_lo, short_hi) in [(0.001, -0.02, 0.02), (0.01, 0.03, 0.06), (1.0, 1.5, 4.0)] {
            let sim = ThrowGameSim::new().with_velocity_weight(w).unwrap();
            for k in 0..3 {
                let mut best = (f64::MAX, 0.0, None);
                for i in 0..=350 {
                    for j in 0..=350 {
                        let m = [0.02 * i as f64, -1.0 + 0.02 * j as f64];
                        let o = sim.run(k, &m).unwrap();
                        if o.cost < best.0 {
                            best = (o.cost, o.landing_x, o.hit);
                        }
                    }
                }
                let short = sim.targets()[k].centre_x_m - best.1;
                println!("weight {w}, target {k}: minimum lands {short:.4} m short");
                assert!(
                    short > short_lo && short < short_hi,
                    "w {w} target {k}: {short}"
                );
                if w < 1.0 {
                    assert_eq!(best.2, Some(k));
                }
            }
        }
    }

    #[test]
    fn bad_input_is_an_error() {
        let sim = ThrowGameSim::new();
        assert_eq!(sim.run(3, &[1.0, 1.0]), Err(ThrowError::BadTarget));
        assert_eq!(sim.run(0, &[1.0]), Err(ThrowError::DimensionMismatch));
        assert_eq!(
            sim.run(0, &[1.0, 2.0, 3.0]),
            Err(ThrowError::DimensionMismatch)
        );
        assert_eq!(sim.run(0, &[f64::NAN, 1.0]), Err(ThrowError::NotFinite));
        assert_eq!(
            sim.run(0, &[1.0, f64::INFINITY]),
            Err(ThrowError::NotFinite)
        );
        assert_eq!(sim.run(0, &[-0.1, 1.0]), Err(ThrowError::OutOfLimits));
        assert_eq!(sim.run(0, &[1.0, 10.5]), Err(ThrowError::OutOfLimits));
        assert_eq!(sim.clamp_meta([-3.0, 20.0]), [0.0, 10.0]);
        assert!(sim.with_velocity_weight(f64::NAN).is_none());
        assert!(sim.with_velocity_weight(-1.0).is_none());
        // The literal weight 1 makes the velocity term dominate a hit's cost.
        let lit = sim.with_velocity_weight(1.0).unwrap();
        let out = lit.run(2, &[8.8589, 0.0]).unwrap();
        assert!(out.cost > 78.0 && out.hit == Some(2));
    }
}
