//! The BioRob in the planar, two-joint throwing configuration of paper sec. 3.4.4 (Fig. 21, 23):
//! link lengths, the start posture, joint limits and the limits of the throw's two
//! meta-parameters (acceleration magnitude and duration). The host's rapier2d simulation
//! (`metaprim throw-game --robot biorob`) reads everything from [`BIOROB_THROWER`].
//!
//! # Sources
//! - **Paper, sec. 3.4.4**: the arm is "approximately 0.75 m long" and "can reach 1.55 m above
//!   the ground"; two joints in the throwing plane; the ball sits in a funnel-shaped receptacle;
//!   the meta-parameters are the magnitude and the duration of the joints' acceleration; the
//!   targets stand 2.5 m away at heights 0.9, 1.2 and 1.5 m, and target 3 "can only be hit with a
//!   very restricted set of parameters", at the limit where stronger throws go downwards.
//! - **Lens et al. 2010** (BioRob-Arm, ISR/ROBOTIK): light links (about 0.5 kg moving mass in
//!   all), elastic cable drives; no link lengths of the throwing set-up are published.
//! - **Assumed** (chosen, not published): the split of the 0.75 m into 0.40 m (shoulder to
//!   elbow) and 0.35 m (elbow to receptacle), so the shoulder stands 0.80 m above the ground;
//!   link masses 0.3 and 0.2 kg; the start posture (−10°, −80°), the arm cocked back with the
//!   receptacle behind the shoulder, chosen so the highest reachable point on the target wall is
//!   only a few cm above target 3 (a grid over the meta-parameter box, ideal tracking: 1.54 m);
//!   joint limits ±120° and 12 rad/s (the pitch joints' ranges of [`crate::BIOROB`] and
//!   the speed a throw of ~5 m/s from a 0.75 m arm needs); meta-parameter limits
//!   [`BiorobThrower::accel_limits_rad_s2`] and [`BiorobThrower::duration_limits_s`], so that
//!   the fastest throw, a·t = 10 rad/s, stays under the speed limit and the swing a·t² ≤ 2 rad
//!   stays inside the joint limits from the start posture.

/// The throwing BioRob (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BiorobThrower {
    /// Height of the shoulder joint above the ground, m.
    pub shoulder_height_m: f64,
    /// Shoulder-to-elbow and elbow-to-receptacle lengths, m.
    pub link_lengths_m: [f64; 2],
    /// Link masses, kg.
    pub link_masses_kg: [f64; 2],
    /// Start posture (shoulder, elbow), rad. Angles from the vertical, positive towards the
    /// targets; the elbow's relative to the upper arm.
    pub start_posture_rad: [f64; 2],
    /// Joint position limits (low, high) per joint, rad.
    pub joint_limits_rad: [(f64, f64); 2],
    /// Joint speed limit, rad/s.
    pub velocity_limit_rad_s: f64,
    /// Limits of the acceleration magnitude meta-parameter, rad/s².
    pub accel_limits_rad_s2: (f64, f64),
    /// Limits of the acceleration duration meta-parameter, s.
    pub duration_limits_s: (f64, f64),
    /// Horizontal distance from the shoulder to the target wall, m (paper: 2.5 m).
    pub target_distance_m: f64,
    /// Centre heights of the three targets above the ground, m (paper: 0.9, 1.2, 1.5 m).
    pub target_heights_m: [f64; 3],
}

const DEG: f64 = core::f64::consts::PI / 180.0;

/// The set-up of the module docs.
pub const BIOROB_THROWER: BiorobThrower = BiorobThrower {
    shoulder_height_m: 0.80,
    link_lengths_m: [0.40, 0.35],
    link_masses_kg: [0.3, 0.2],
    start_posture_rad: [-10.0 * DEG, -80.0 * DEG],
    joint_limits_rad: [(-120.0 * DEG, 120.0 * DEG), (-120.0 * DEG, 120.0 * DEG)],
    velocity_limit_rad_s: 12.0,
    accel_limits_rad_s2: (5.0, 50.0),
    duration_limits_s: (0.05, 0.20),
    target_distance_m: 2.5,
    target_heights_m: [0.9, 1.2, 1.5],
};

impl BiorobThrower {
    /// Highest point the receptacle can reach above the ground, m (arm straight up).
    pub fn reach_height_m(&self) -> f64 {
        self.shoulder_height_m + self.link_lengths_m[0] + self.link_lengths_m[1]
    }

    /// `meta` = (acceleration magnitude, duration) clamped into the limits; a NaN becomes the
    /// middle of its range (a NaN must never reach an actuator).
    pub fn clamp_meta(&self, meta: [f64; 2]) -> [f64; 2] {
        let c = |v: f64, (lo, hi): (f64, f64)| {
            if v.is_nan() {
                0.5 * (lo + hi)
            } else {
                v.clamp(lo, hi)
            }
        };
        [
            c(meta[0], self.accel_limits_rad_s2),
            c(meta[1], self.duration_limits_s),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_s_dimensions_and_safe_limits() {
        let b = BIOROB_THROWER;
        let len = b.link_lengths_m[0] + b.link_lengths_m[1];
        assert!((len - 0.75).abs() < 1e-12);
        assert!((b.reach_height_m() - 1.55).abs() < 1e-12);
        // The fastest throw stays under the speed limit, the largest swing inside the limits.
        let (a, t) = (b.accel_limits_rad_s2.1, b.duration_limits_s.1);
        assert!(a * t <= b.velocity_limit_rad_s);
        for k in 0..2 {
            let end = b.start_posture_rad[k] + a * t * t;
            assert!(
                end <= b.joint_limits_rad[k].1 && b.start_posture_rad[k] >= b.joint_limits_rad[k].0
            );
        }
        assert_eq!(b.clamp_meta([1e9, -1.0]), [50.0, 0.05]);
        assert_eq!(b.clamp_meta([f64::NAN, f64::NAN]), [27.5, 0.125]);
    }
}
