//! One episode: the state the learner sees, the stroke against the served ball, the paper's
//! cost, the hit, and (beyond the paper) the return.
//!
//! - **State** (paper sec. 3.3: "the ball positions and velocities when it is directly over
//!   the net"): `[x, y, z, vx, vy, vz]` of the ball at `t = 0`, plus independent Gaussian
//!   observation noise of σ = [`OBS_SIGMA_POS_M`] (1 cm) on the positions and
//!   [`OBS_SIGMA_VEL_M_S`] (5 cm/s) on the velocities (a choice; the paper says only "some
//!   added Gaussian noise"; 1 cm is about the accuracy of the stereo systems used for robot
//!   table tennis, and the velocity's σ is what differentiating such positions over a few
//!   frames gives). `y` is 0 up to the noise: the paper's 6-D state keeps it.
//! - **The episode runs on the true serve**: the stroke starts at the launch, the ball flies
//!   its true path, and the cost is measured on it. Only the learner's input is noisy.
//! - **Cost** (paper sec. 3.3): `c = ‖b(t_hit) − p(t_hit)‖`, the distance between the served
//!   ball (on its path as if not hit) and the paddle's centre at the meta-parameter `t_hit`.
//! - **Hit**: the ball's centre crosses the paddle's plane within [`PADDLE_RADIUS_M`] of the
//!   paddle's centre, at any time from the launch to [`CONTACT_WINDOW_S`] after `t_hit`. The
//!   crossing is found between two 1 ms samples by linear interpolation of the signed distance
//!   `n · (b − p)` (the ball and the paddle move less than 1 cm per sample).
//! - **Return** (beyond the paper; it does not change the cost): at the contact the ball's
//!   velocity relative to the paddle has its normal component reversed and scaled by
//!   [`PADDLE_RESTITUTION`], its tangential component kept (no spin, no friction):
//!   `v' = v − (1 + e) ((v − v_p) · n) n`. The ball then flies on; it is *returned* when its
//!   first contact after the hit is a bounce on the opponent's half.

use super::ball::{BallModel, BallState, Flight, FlightEvent};
use super::movement::{HitMeta, Primitives, Stroke, RETURN_DURATION_S, STEP_S};
use super::robot::{paddle, PaddlePose, BASE_XYZ_M, DOF, PADDLE_RADIUS_M};
use super::serve::Serve;
use super::table::Half;
use super::TtError;
use metaprim_core::Rng;

/// Observation noise σ of the state's positions, m.
pub const OBS_SIGMA_POS_M: f64 = 0.01;
/// Observation noise σ of the state's velocities, m/s.
pub const OBS_SIGMA_VEL_M_S: f64 = 0.05;
/// Normal restitution of the paddle (a choice in the range measured for rubber-covered
/// rackets, about 0.75-0.9: Nakashima et al. 2010; Nonomura et al. 2010, SICE).
pub const PADDLE_RESTITUTION: f64 = 0.8;
/// How long after `t_hit` a contact still counts as a hit, s.
pub const CONTACT_WINDOW_S: f64 = 0.25;
/// The WAM's shoulder in the world, m (base plus the shoulder height).
const SHOULDER_M: [f64; 3] = [
    BASE_XYZ_M[0],
    BASE_XYZ_M[1],
    BASE_XYZ_M[2] + metaprim_robots::models::WAM_SHOULDER_HEIGHT_M,
];
/// Beyond this distance from the shoulder the ball cannot touch the paddle, m: the arm's
/// 0.9109 m (with the 4.5 cm elbow offsets below 0.92 m) plus the paddle's 0.16 + 0.075 m,
/// with margin.
const CONTACT_REACH_M: f64 = 1.4;
/// Longest flight of a returned ball before it must have landed, s.
pub const RETURN_FLIGHT_MAX_S: f64 = 3.0;

/// The noisy state the learner sees for a serve (module docs).
pub fn observe(serve: &Serve, rng: &mut Rng) -> [f64; 6] {
    let b = serve.at_net();
    core::array::from_fn(|i| {
        let s = if i < 3 {
            OBS_SIGMA_POS_M
        } else {
            OBS_SIGMA_VEL_M_S
        };
        b[i] + s * rng.gaussian_f64()
    })
}

/// Where the ball met the paddle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// Time of the contact, s after the net crossing.
    pub t_s: f64,
    /// The ball's centre at the contact, m.
    pub ball: [f64; 3],
    /// Distance from the paddle's centre in the paddle's plane, m (≤ the radius).
    pub offset_m: f64,
    /// The ball's velocity just after the contact, m/s.
    pub velocity_out: [f64; 3],
}

/// The result of one episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TtOutcome {
    /// The paper's cost `‖b(t_hit) − p(t_hit)‖`, m.
    pub cost_m: f64,
    /// Whether the paddle hit the ball (module docs).
    pub hit: bool,
    /// Whether the hit ball landed on the opponent's half (beyond the paper).
    pub returned: bool,
    /// The hitting time actually used (after the clamp), s after the net crossing.
    pub t_hit_s: f64,
    /// Whether the meta-parameters had to be clamped to the robot's limits.
    pub clamped: bool,
    /// The contact, if any.
    pub contact: Option<Contact>,
    /// Where the hit ball first touched the table (`x, y`), if it did.
    pub landing: Option<[f64; 2]>,
    /// Simulation steps of the episode: the (at most 1 ms) steps of the stroke and the ball
    /// from the launch to the end of the contact window ([`CONTACT_WINDOW_S`] after t_hit);
    /// a returned ball's further flight (a report only) and a trace's extra steps are not
    /// counted, so a traced run reports the same number.
    pub steps: u64,
}

/// One sample of an episode's trace (for the figures).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TraceSample {
    /// Time, s after the net crossing.
    pub t_s: f64,
    /// The robot's joint angles, rad.
    pub q: [f64; DOF],
    /// The paddle.
    pub paddle: PaddlePose,
    /// The ball in play (the served ball, after a contact the returned one), m.
    pub ball: [f64; 3],
}

fn sub(a: &[f64], b: &[f64]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn lerp3(a: &[f64], b: &[f64], l: f64) -> [f64; 3] {
    core::array::from_fn(|i| a[i] + l * (b[i] - a[i]))
}
fn norm(a: &[f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// Looks for the ball crossing the paddle's plane between two samples (module docs).
fn crossing(
    p0: &PaddlePose,
    b0: &BallState,
    p1: &PaddlePose,
    b1: &BallState,
    t0: f64,
    h: f64,
) -> Option<Contact> {
    let d0 = dot(&p0.normal, &sub(b0, &p0.centre));
    let d1 = dot(&p1.normal, &sub(b1, &p1.centre));
    if !((d0 > 0.0 && d1 <= 0.0) || (d0 < 0.0 && d1 >= 0.0)) {
        return None;
    }
    let l = d0 / (d0 - d1);
    let b = lerp3(b0, b1, l);
    let c = lerp3(&p0.centre, &p1.centre, l);
    let mut n = lerp3(&p0.normal, &p1.normal, l);
    let nn = norm(&n);
    if nn <= 0.0 {
        return None;
    }
    n = n.map(|v| v / nn);
    let r = sub(&b, &c);
    let rn = dot(&r, &n);
    let radial = norm(&[r[0] - rn * n[0], r[1] - rn * n[1], r[2] - rn * n[2]]);
    if radial > PADDLE_RADIUS_M {
        return None;
    }
    let vb = lerp3(&b0[3..], &b1[3..], l);
    let vp = sub(&p1.centre, &p0.centre).map(|v| v / h);
    let vn = dot(&sub(&vb, &vp), &n);
    // Approaching the face the ball is on: reflect; otherwise (a grazing touch while the face
    // turns) the ball keeps its velocity.
    let velocity_out = if vn * d0 < 0.0 {
        core::array::from_fn(|i| vb[i] - (1.0 + PADDLE_RESTITUTION) * vn * n[i])
    } else {
        vb
    };
    Some(Contact {
        t_s: t0 + l * h,
        ball: b,
        offset_m: radial,
        velocity_out,
    })
}

/// Runs one episode of `serve` with meta-parameters `meta` (already clamped; `clamped` says
/// whether they had to be) on the primitives `prims`; with `trace`, records every sample and
/// runs the return to its end.
pub fn run_episode(
    prims: &Primitives,
    model: &BallModel,
    serve: &Serve,
    meta: &HitMeta,
    clamped: bool,
    mut trace: Option<&mut Vec<TraceSample>>,
) -> Result<TtOutcome, TtError> {
    let t_l = serve.t_launch_s();
    let t_hit = meta.t_hit_s;
    let mut stroke = Stroke::new(prims, *meta, t_l)?;
    let mut served = Flight::new(*model, t_l, *serve.launch());
    let mut returned_ball: Option<Flight> = None;
    let mut landing: Option<Option<Half>> = None;
    let mut landing_xy = None;
    let mut contact: Option<Contact> = None;
    let mut cost_m = f64::NAN;
    let mut pad = paddle(stroke.q())?;
    // The time `pad` belongs to (NaN when it is stale) and the joints of the last sample.
    let mut pad_t = t_l;
    let mut q_prev = *stroke.q();
    let t_contact_end = t_hit + CONTACT_WINDOW_S;
    let t_stop = if trace.is_some() {
        t_hit + RETURN_DURATION_S
    } else {
        t_contact_end
    };
    let mut t = t_l;
    let mut steps = 0u64;
    let record = |trace: &mut Option<&mut Vec<TraceSample>>, t, q: &[f64; DOF], pad, b: &[f64]| {
        if let Some(tr) = trace.as_deref_mut() {
            tr.push(TraceSample {
                t_s: t,
                q: *q,
                paddle: pad,
                ball: [b[0], b[1], b[2]],
            });
        }
    };
    record(&mut trace, t, stroke.q(), pad, serve.launch());
    while t < t_stop {
        let mut t1 = (t + STEP_S).min(t_stop);
        if t < t_hit && t1 > t_hit {
            t1 = t_hit;
        }
        let h = t1 - t;
        steps += u64::from(t < t_contact_end);
        let b0 = served.state;
        let live0 = !served.ended;
        served.advance(h, |_| {});
        stroke.advance_to(t1)?;
        // The paddle is needed at t_hit, while the ball could touch it, and for the trace;
        // elsewhere its kinematics are skipped (the episode's main cost).
        let near = |b: &[f64]| norm(&sub(b, &SHOULDER_M)) < CONTACT_REACH_M;
        let need = t1 == t_hit
            || trace.is_some()
            || (contact.is_none() && (near(&b0) || near(&served.state)))
            || returned_ball.is_some() && t1 <= t_contact_end;
        if need && pad_t != t {
            pad = paddle(&q_prev)?;
        }
        let pad1 = if need { paddle(stroke.q())? } else { pad };
        pad_t = if need { t1 } else { f64::NAN };
        q_prev = *stroke.q();
        if t1 == t_hit {
            let d = sub(&served.state, &pad1.centre);
            cost_m = norm(&d);
        }
        if contact.is_none() && live0 && t1 <= t_contact_end {
            if let Some(c) = crossing(&pad, &b0, &pad1, &served.state, t, h) {
                let mut y = [0.0; 6];
                y[..3].copy_from_slice(&c.ball);
                y[3..].copy_from_slice(&c.velocity_out);
                let mut f = Flight::new(*model, c.t_s, y);
                if t1 > c.t_s {
                    fly_until_landing(&mut f, t1 - c.t_s, &mut landing, &mut landing_xy);
                }
                returned_ball = Some(f);
                contact = Some(c);
            }
        } else if let Some(f) = returned_ball.as_mut() {
            fly_until_landing(f, h, &mut landing, &mut landing_xy);
        }
        pad = pad1;
        t = t1;
        let shown = returned_ball.as_ref().map_or(&served.state, |f| &f.state);
        record(&mut trace, t, stroke.q(), pad, shown);
    }
    if let Some(f) = returned_ball.as_mut() {
        let mut left = RETURN_FLIGHT_MAX_S;
        while landing.is_none() && !f.ended && left > 0.0 {
            fly_until_landing(f, STEP_S, &mut landing, &mut landing_xy);
            left -= STEP_S;
        }
    }
    if !cost_m.is_finite() {
        return Err(TtError::NotFinite);
    }
    Ok(TtOutcome {
        cost_m,
        hit: contact.is_some(),
        returned: landing == Some(Some(Half::Opponent)),
        t_hit_s: t_hit,
        clamped,
        contact,
        landing: landing_xy,
        steps,
    })
}

/// Advances a returned ball by `h`, recording its first landing (a bounce's half, or `None`
/// for the net or the floor).
fn fly_until_landing(
    f: &mut Flight,
    h: f64,
    landing: &mut Option<Option<Half>>,
    xy: &mut Option<[f64; 2]>,
) {
    f.advance(h, |e| {
        if landing.is_some() {
            return;
        }
        match e {
            FlightEvent::Bounce { state, half, .. } => {
                *landing = Some(Some(half));
                *xy = Some([state[0], state[1]]);
            }
            FlightEvent::Net { .. } | FlightEvent::Floor { .. } => *landing = Some(None),
            FlightEvent::NetPlane { .. } => {}
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ball_through_a_still_paddle_is_a_hit_and_bounces_back() {
        let p = PaddlePose {
            centre: [0.0, 0.0, 1.0],
            normal: [0.0, 1.0, 0.0],
        };
        // Ball moving -y through the plane 3 cm from the centre.
        let b0 = [0.03, 0.002, 1.0, 0.0, -4.0, 0.0];
        let b1 = [0.03, -0.002, 1.0, 0.0, -4.0, 0.0];
        let c = crossing(&p, &b0, &p, &b1, 0.0, 1e-3).expect("hit");
        assert!((c.offset_m - 0.03).abs() < 1e-12);
        assert!((c.velocity_out[1] - 4.0 * PADDLE_RESTITUTION).abs() < 1e-12);
        // 8 cm from the centre: beside the disc.
        let b0 = [0.08, 0.002, 1.0, 0.0, -4.0, 0.0];
        let b1 = [0.08, -0.002, 1.0, 0.0, -4.0, 0.0];
        assert!(crossing(&p, &b0, &p, &b1, 0.0, 1e-3).is_none());
        // A moving paddle adds its velocity: v' = v − (1 + e)(v − v_p)·n n.
        let p1 = PaddlePose {
            centre: [0.0, 0.002, 1.0],
            ..p
        };
        let b1 = [0.0, -0.002, 1.0, 0.0, -4.0, 0.0];
        let b0 = [0.0, 0.002, 1.0, 0.0, -4.0, 0.0];
        let c = crossing(&p, &b0, &p1, &b1, 0.0, 1e-3).expect("hit");
        let want = -4.0 - (1.0 + PADDLE_RESTITUTION) * (-4.0 - 2.0);
        assert!(
            (c.velocity_out[1] - want).abs() < 1e-9,
            "{:?}",
            c.velocity_out
        );
    }

    #[test]
    fn observation_noise_has_the_stated_sigma() {
        let m = BallModel::default();
        let mut rng = Rng::new(3);
        let s = Serve::draw(&m, &mut rng).unwrap();
        let n = 4000;
        let mut sq = [0.0; 6];
        for _ in 0..n {
            let o = observe(&s, &mut rng);
            for i in 0..6 {
                sq[i] += (o[i] - s.at_net()[i]).powi(2);
            }
        }
        for i in 0..6 {
            let sd = (sq[i] / n as f64).sqrt();
            let want = if i < 3 {
                OBS_SIGMA_POS_M
            } else {
                OBS_SIGMA_VEL_M_S
            };
            assert!((sd / want - 1.0).abs() < 0.05, "{i}: {sd}");
        }
    }
}
