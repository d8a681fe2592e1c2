//! The ball gun and the served ball (paper sec. 3.3: "a ball gun that serves to the forehand of
//! the robot").
//!
//! The gun stands behind the opponent's end line and shoots the ball straight over the net (no
//! bounce on the opponent's half) so that it bounces once on the robot's half and rises into
//! the robot's forehand. The launch is drawn uniformly and independently per component, and a
//! launch that is not a playable serve (into the net, long, a second bounce before the hitting
//! plane: about 7 % of them) is drawn again, so the distribution is the box below conditioned
//! on playability (a choice; the paper gives no distribution):
//!
//! | component | range | unit |
//! |---|---|---|
//! | x (across, + = robot's forehand) | [-0.10, 0.30] | m |
//! | y (along the table) | 1.60 (fixed: the muzzle's plane, 23 cm behind the end line) | m |
//! | z (height above the floor) | [1.05, 1.25] | m |
//! | vx | [0.10, 0.90] | m/s |
//! | vy (towards the robot) | [-7.2, -4.8] | m/s |
//! | vz | [1.25, 2.25] | m/s |
//!
//! **Why this wide.** The paper's five demonstrations alone miss about 95 % of the serves, by
//! about 50 cm on average (sec. 3.3, Fig. 15): its serves vary far more than five strokes
//! cover. The first gun here (x [0, 0.2] m, z [1.1, 1.2] m, vx [0.3, 0.7], vy [-6.4, -5.6],
//! vz [1.5, 2.0] m/s; [`Gun::narrow`]) left only 24-48 % misses by 8-10 cm. This one is that
//! box twice as wide in x, z, vx and vz and three times in vy: a ball gun whose muzzle
//! wanders over 40 cm across and 20 cm in height, aiming 0.1-0.9 m/s sideways, with serve
//! speeds of 4.8-7.2 m/s (slow to medium serves) and 1.25-2.25 m/s of lift. The ball then
//! crosses the hitting plane over about 0.9 m across and 0.4-1.2 m high, so the five strokes'
//! timing and reach no longer cover it: they miss 96 % of the 25 test serves (seed 5), by
//! 23 cm on average. Wider still (the first box three times wider in every range) the five
//! strokes miss all of them by 24 cm, 17 % of the launches are unplayable and CrKR reaches only
//! 36-52 % hits in 3 000 episodes; with vy four times wider instead of three they miss all by
//! 35 cm, and CrKR reaches 48 % / 24 % in 4 000 (BENCHMARKS.md, issue 11): the paper's 50 cm is not reached
//! with a gun CrKR can still learn in a few thousand episodes.
//!
//! A test checks on 2000 serves that every one clears the net, bounces exactly once on the
//! robot's half before it reaches the hitting plane [`HIT_PLANE_Y_M`], and crosses that plane
//! inside the forehand region ([`HIT_REGION_X_M`], [`HIT_REGION_Z_M`]).
//!
//! Time origin: `t = 0` is the instant the ball is directly above the net (the state of paper
//! sec. 3.3); the launch happens at `t_launch < 0`.

use super::ball::{BallModel, BallState, Flight, FlightEvent};
use super::table::{Half, ROBOT_END_Y_M};
use super::TtError;
use metaprim_core::Rng;

/// `y` of the gun's muzzle, m.
pub const GUN_Y_M: f64 = 1.60;
/// Range of the launch `x`, m.
pub const GUN_X_M: (f64, f64) = (-0.10, 0.30);
/// Range of the launch height, m.
pub const GUN_Z_M: (f64, f64) = (1.05, 1.25);
/// Range of the launch `vx`, m/s.
pub const GUN_VX_M_S: (f64, f64) = (0.10, 0.90);
/// Range of the launch `vy`, m/s.
pub const GUN_VY_M_S: (f64, f64) = (-7.2, -4.8);
/// Range of the launch `vz`, m/s.
pub const GUN_VZ_M_S: (f64, f64) = (1.25, 2.25);

/// The hitting plane `y`, m: where the demonstrations meet the ball (after Mülling et al.'s
/// "virtual hitting plane"; a choice: 33 cm behind the robot's end line, where the served balls
/// are near the top of their bounce).
pub const HIT_PLANE_Y_M: f64 = ROBOT_END_Y_M - 0.33;
/// The forehand region's `x` range at the hitting plane, m (what every serve must pass).
pub const HIT_REGION_X_M: (f64, f64) = (-0.10, 0.95);
/// The forehand region's height range at the hitting plane, m.
pub const HIT_REGION_Z_M: (f64, f64) = (0.35, 1.30);

/// Launches [`Serve::draw_from`] draws at most for one playable serve.
pub const MAX_SERVE_DRAWS: usize = 100;

/// Integration step of the serve's analysis, s (the episode uses the same).
pub const SERVE_STEP_S: f64 = 1e-3;

/// One served ball: its launch and where it goes (all times relative to the net crossing).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Serve {
    launch: BallState,
    t_launch_s: f64,
    at_net: BallState,
    bounce: BallState,
    t_bounce_s: f64,
    at_hit_plane: BallState,
    t_hit_plane_s: f64,
}

/// The gun's launch distribution: independent uniform ranges per launch component (the muzzle's
/// `y` is [`GUN_Y_M`]). [`Gun::default`] is the table of the module docs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gun {
    /// Range of the launch `x`, m.
    pub x_m: (f64, f64),
    /// Range of the launch height, m.
    pub z_m: (f64, f64),
    /// Range of the launch `vx`, m/s.
    pub vx_m_s: (f64, f64),
    /// Range of the launch `vy`, m/s.
    pub vy_m_s: (f64, f64),
    /// Range of the launch `vz`, m/s.
    pub vz_m_s: (f64, f64),
}

impl Default for Gun {
    fn default() -> Self {
        Self {
            x_m: GUN_X_M,
            z_m: GUN_Z_M,
            vx_m_s: GUN_VX_M_S,
            vy_m_s: GUN_VY_M_S,
            vz_m_s: GUN_VZ_M_S,
        }
    }
}

impl Gun {
    /// One raw launch `[x, y, z, vx, vy, vz]` from the gun's ranges (y at [`GUN_Y_M`]), playable
    /// or not; [`Serve::draw_from`] draws these until one is playable.
    pub fn raw_launch(&self, rng: &mut Rng) -> [f64; 6] {
        [
            rng.uniform(self.x_m.0, self.x_m.1),
            GUN_Y_M,
            rng.uniform(self.z_m.0, self.z_m.1),
            rng.uniform(self.vx_m_s.0, self.vx_m_s.1),
            rng.uniform(self.vy_m_s.0, self.vy_m_s.1),
            rng.uniform(self.vz_m_s.0, self.vz_m_s.1),
        ]
    }

    /// The ranges scaled by `k` about their midpoints (for probes of the distribution's width).
    pub fn scaled(&self, k: f64) -> Self {
        let s = |(lo, hi): (f64, f64)| {
            let (m, h) = (0.5 * (lo + hi), 0.5 * (hi - lo) * k);
            (m - h, m + h)
        };
        Self {
            x_m: s(self.x_m),
            z_m: s(self.z_m),
            vx_m_s: s(self.vx_m_s),
            vy_m_s: s(self.vy_m_s),
            vz_m_s: s(self.vz_m_s),
        }
    }

    /// The first, narrower gun (x [0, 0.2] m, z [1.1, 1.2] m, vx [0.3, 0.7] m/s, vy [-6.4,
    /// -5.6] m/s, vz [1.5, 2.0] m/s; module docs): the five demonstrations alone miss only
    /// 24-48 % of its serves.
    pub fn narrow() -> Self {
        Self {
            x_m: (0.0, 0.20),
            z_m: (1.10, 1.20),
            vx_m_s: (0.30, 0.70),
            vy_m_s: (-6.4, -5.6),
            vz_m_s: (1.5, 2.0),
        }
    }

    /// Whether every range is finite with `lo <= hi`.
    pub fn is_valid(&self) -> bool {
        [self.x_m, self.z_m, self.vx_m_s, self.vy_m_s, self.vz_m_s]
            .iter()
            .all(|&(lo, hi)| lo.is_finite() && hi.is_finite() && lo <= hi)
    }
}

impl Serve {
    /// Draws a launch from the default gun's distribution (module docs) and analyses it.
    pub fn draw(model: &BallModel, rng: &mut Rng) -> Result<Self, TtError> {
        Self::draw_from(model, &Gun::default(), rng)
    }

    /// Draws a launch from `gun`'s distribution and analyses it ([`Serve::from_launch`]); a
    /// launch that is not a playable serve is drawn again (the distribution conditioned on
    /// playability), at most [`MAX_SERVE_DRAWS`] times. Errors: the last launch's, if none of
    /// them is playable.
    pub fn draw_from(model: &BallModel, gun: &Gun, rng: &mut Rng) -> Result<Self, TtError> {
        let mut last = TtError::BadServe;
        for _ in 0..MAX_SERVE_DRAWS {
            let launch = gun.raw_launch(rng);
            match Self::from_launch(model, &launch) {
                Ok(s) => return Ok(s),
                Err(e) => last = e,
            }
        }
        Err(last)
    }

    /// A serve from any launch state: flies it and checks that it is a serve the robot can
    /// play: it crosses the net's plane above the net moving towards the robot, its first
    /// bounce is on the robot's half, and it reaches the hitting plane after that bounce without
    /// a second one. Errors: non-finite launch ([`TtError::NotFinite`]); anything else
    /// ([`TtError::BadServe`]).
    pub fn from_launch(model: &BallModel, launch: &BallState) -> Result<Self, TtError> {
        if !launch.iter().all(|v| v.is_finite()) {
            return Err(TtError::NotFinite);
        }
        if !(launch[1] > 0.0 && launch[4] < 0.0) {
            return Err(TtError::BadServe);
        }
        let mut f = Flight::new(*model, 0.0, *launch);
        let mut net: Option<(f64, BallState)> = None;
        let mut bounce: Option<(f64, BallState)> = None;
        let mut bad = false;
        let mut hit_plane: Option<(f64, BallState)> = None;
        // 3 s is far longer than any playable serve's flight to the hitting plane.
        for _ in 0..3000 {
            let y_before = f.state;
            f.advance(SERVE_STEP_S, |e| match e {
                FlightEvent::NetPlane { t_s, state } if net.is_none() && state[4] < 0.0 => {
                    net = Some((t_s, state))
                }
                FlightEvent::Bounce { t_s, state, half } => {
                    if bounce.is_some() || net.is_none() || half != Half::Robot {
                        bad = true;
                    } else {
                        bounce = Some((t_s, state));
                    }
                }
                FlightEvent::Net { .. } | FlightEvent::Floor { .. } => bad = true,
                FlightEvent::NetPlane { .. } => bad = true,
            });
            if bad {
                return Err(TtError::BadServe);
            }
            if bounce.is_some() && y_before[1] > HIT_PLANE_Y_M && f.state[1] <= HIT_PLANE_Y_M {
                let tau = super::ball::crossing_time(model, &y_before, SERVE_STEP_S, |y| {
                    y[1] - HIT_PLANE_Y_M
                });
                let t = f.t_s - SERVE_STEP_S + tau;
                hit_plane = Some((t, model.rk4(&y_before, tau)));
                break;
            }
        }
        let (Some((t_net, at_net)), Some((t_b, b)), Some((t_h, h))) = (net, bounce, hit_plane)
        else {
            return Err(TtError::BadServe);
        };
        Ok(Self {
            launch: *launch,
            t_launch_s: -t_net,
            at_net,
            bounce: b,
            t_bounce_s: t_b - t_net,
            at_hit_plane: h,
            t_hit_plane_s: t_h - t_net,
        })
    }

    /// The launch state (at [`Serve::t_launch_s`]).
    pub fn launch(&self) -> &BallState {
        &self.launch
    }
    /// Launch time relative to the net crossing, s (negative).
    pub fn t_launch_s(&self) -> f64 {
        self.t_launch_s
    }
    /// The true ball state directly above the net (`t = 0`, `y = 0`): the paper's state.
    pub fn at_net(&self) -> &BallState {
        &self.at_net
    }
    /// The ball at its bounce on the robot's half (incoming velocity).
    pub fn bounce(&self) -> &BallState {
        &self.bounce
    }
    /// Time of the bounce, s after the net crossing.
    pub fn t_bounce_s(&self) -> f64 {
        self.t_bounce_s
    }
    /// The ball where it crosses the hitting plane [`HIT_PLANE_Y_M`] after the bounce.
    pub fn at_hit_plane(&self) -> &BallState {
        &self.at_hit_plane
    }
    /// Time of that crossing, s after the net crossing.
    pub fn t_hit_plane_s(&self) -> f64 {
        self.t_hit_plane_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_served_ball_is_playable() {
        let m = BallModel::default();
        let mut rng = Rng::new(11);
        let (mut tl, mut th) = ((f64::MAX, f64::MIN), (f64::MAX, f64::MIN));
        for i in 0..2000 {
            let s = Serve::draw(&m, &mut rng).unwrap_or_else(|e| panic!("serve {i}: {e}"));
            let h = s.at_hit_plane();
            assert!(
                (HIT_REGION_X_M.0..=HIT_REGION_X_M.1).contains(&h[0])
                    && (HIT_REGION_Z_M.0..=HIT_REGION_Z_M.1).contains(&h[2]),
                "serve {i} passes the hitting plane at {h:?}"
            );
            assert!(s.bounce()[1] < 0.0 && s.at_net()[1] == 0.0);
            assert!(s.t_launch_s() < 0.0 && s.t_bounce_s() > 0.0);
            tl = (tl.0.min(s.t_launch_s()), tl.1.max(s.t_launch_s()));
            th = (th.0.min(s.t_hit_plane_s()), th.1.max(s.t_hit_plane_s()));
        }
        // The launch precedes the net by at least 0.2 s (the swing back starts at the launch;
        // see movement.rs).
        assert!(tl.1 < -0.2, "launch times {tl:?}");
        assert!(th.0 > 0.2 && th.1 < 0.8, "hitting-plane times {th:?}");
    }

    /// The share of the default gun's raw launches that are not playable (and so drawn again):
    /// the module docs' "about 7 %", measured on 2000 launches.
    #[test]
    fn few_launches_are_redrawn() {
        let (m, g) = (BallModel::default(), Gun::default());
        let mut rng = Rng::new(12);
        let bad = (0..2000)
            .filter(|_| {
                let l = g.raw_launch(&mut rng);
                Serve::from_launch(&m, &l).is_err()
            })
            .count();
        assert!((60..=200).contains(&bad), "{bad} of 2000 unplayable");
        // The narrow gun's launches are all playable.
        let mut rng = Rng::new(12);
        let n = Gun::narrow();
        assert!((0..500).all(|_| {
            let l = n.raw_launch(&mut rng);
            Serve::from_launch(&m, &l).is_ok()
        }));
    }

    #[test]
    fn unplayable_launches_are_refused() {
        let m = BallModel::default();
        // Into the net.
        let low = [0.0, GUN_Y_M, 0.80, 0.0, -5.0, 0.0];
        assert_eq!(Serve::from_launch(&m, &low), Err(TtError::BadServe));
        // Bounces on the opponent's half first.
        let short = [0.0, GUN_Y_M, 1.0, 0.0, -2.0, 0.0];
        assert_eq!(Serve::from_launch(&m, &short), Err(TtError::BadServe));
        // Away from the robot, NaN.
        let away = [0.0, GUN_Y_M, 1.0, 0.0, 5.0, 0.0];
        assert_eq!(Serve::from_launch(&m, &away), Err(TtError::BadServe));
        let nan = [f64::NAN, GUN_Y_M, 1.0, 0.0, -5.0, 0.0];
        assert_eq!(Serve::from_launch(&m, &nan), Err(TtError::NotFinite));
    }
}
