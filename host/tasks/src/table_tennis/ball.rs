//! The ball's flight: a point mass under gravity and quadratic air drag, integrated by classical
//! RK4 at a fixed step, with event detection for the table bounce, the net and the floor.
//!
//! # Dynamics
//! `ẍ = −g e_z − k_d |ẋ| ẋ` (the paper's "simple ballistic point mass" plus the drag used by
//! robot table-tennis ball models, e.g. Mülling, Kober and Peters 2011, "A biomimetic approach
//! to robot table tennis", Adaptive Behavior 19(5); Nakashima et al. 2010). The drag constant
//! `k_d = ρ C_D A / (2 m)`; with air at ρ = 1.2 kg/m³, `C_D` = 0.5, the ITTF ball's
//! cross-section `A = π (0.02 m)²` and mass 2.7 g this is 0.140 m⁻¹ ([`DRAG_PER_M`]).
//! [`BallModel::ballistic`] turns drag off.
//!
//! # Events, independent of the step size
//! Each step of size `h` is checked for sign changes of three guard functions at its ends: the
//! height above the table's contact plane (downward, inside the table's outline), the net's
//! plane `y = 0`, and the floor. A crossing's time `τ ∈ (0, h]` is the root of
//! `φ(τ) = guard(RK4(y₀, τ))`, the guard after *one RK4 step of length τ from the step's start*
//! (re-integration), found by the Illinois variant of regula falsi to 10⁻¹⁴ s. The event is
//! applied (the bounce's [`rebound`], or the flight ends) and the rest of the step, `h − τ`, is
//! integrated from there. The event point therefore carries only the integrator's truncation
//! error (RK4, local error O(τ⁵)), not an error of the order of the step; a test checks that
//! 1 ms and 0.1 ms steps agree on the bounce point within 10⁻⁶ m.
//! Two crossings of one guard inside one step would be missed; at 1 ms and ball speeds below
//! 30 m/s the ball moves less than 3 cm per step, and the guards are planes it crosses once.

use super::table::{
    half_at, rebound, touches_net, Half, BALL_RADIUS_M, CONTACT_HEIGHT_M, TABLE_HEIGHT_M,
};

/// Gravity, m/s² (standard gravity rounded, as the other tasks of this crate).
pub const GRAVITY_M_S2: f64 = 9.81;
/// Quadratic drag constant `k_d`, 1/m (module docs: `ρ C_D A / (2 m)` = 0.1396, rounded).
pub const DRAG_PER_M: f64 = 0.14;

/// Position (m) and velocity (m/s) of the ball's centre: `[x, y, z, vx, vy, vz]`.
pub type BallState = [f64; 6];

/// The ball's equations of motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BallModel {
    /// Gravity, m/s².
    pub gravity_m_s2: f64,
    /// Quadratic drag constant `k_d`, 1/m (0 for a drag-free ballistic flight).
    pub drag_per_m: f64,
}

impl Default for BallModel {
    fn default() -> Self {
        Self {
            gravity_m_s2: GRAVITY_M_S2,
            drag_per_m: DRAG_PER_M,
        }
    }
}

impl BallModel {
    /// A drag-free ballistic point mass.
    pub fn ballistic() -> Self {
        Self {
            gravity_m_s2: GRAVITY_M_S2,
            drag_per_m: 0.0,
        }
    }

    /// `d/dt [x, v] = [v, −g e_z − k_d |v| v]`.
    #[inline]
    pub fn derivative(&self, y: &BallState) -> BallState {
        let (vx, vy, vz) = (y[3], y[4], y[5]);
        let k = self.drag_per_m * (vx * vx + vy * vy + vz * vz).sqrt();
        [vx, vy, vz, -k * vx, -k * vy, -self.gravity_m_s2 - k * vz]
    }

    /// One classical RK4 step of length `h_s` (may be negative: backwards in time).
    #[inline]
    pub fn rk4(&self, y: &BallState, h_s: f64) -> BallState {
        let k1 = self.derivative(y);
        let k2 = self.derivative(&axpy(y, 0.5 * h_s, &k1));
        let k3 = self.derivative(&axpy(y, 0.5 * h_s, &k2));
        let k4 = self.derivative(&axpy(y, h_s, &k3));
        let mut out = *y;
        for i in 0..6 {
            out[i] += h_s / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        out
    }
}

#[inline]
fn axpy(y: &BallState, h: f64, d: &BallState) -> BallState {
    let mut o = *y;
    for i in 0..6 {
        o[i] += h * d[i];
    }
    o
}

/// The root `τ ∈ [0, h]` of `φ(τ) = guard(RK4(y₀, τ))`, given `φ(0)` and `φ(h)` of opposite
/// signs (or `φ(h) = 0`): Illinois regula falsi, to 10⁻¹⁴ s or 60 iterations.
pub fn crossing_time(
    model: &BallModel,
    y0: &BallState,
    h_s: f64,
    guard: impl Fn(&BallState) -> f64,
) -> f64 {
    let (mut a, mut b) = (0.0, h_s);
    let (mut fa, mut fb) = (guard(y0), guard(&model.rk4(y0, h_s)));
    if fb == 0.0 {
        return b;
    }
    let mut side = 0i8;
    for _ in 0..60 {
        if (b - a).abs() <= 1e-14 {
            break;
        }
        let mut c = (a * fb - b * fa) / (fb - fa);
        if !c.is_finite() || c <= a.min(b) || c >= a.max(b) {
            c = 0.5 * (a + b);
        }
        let fc = guard(&model.rk4(y0, c));
        if fc == 0.0 {
            return c;
        }
        if (fc > 0.0) == (fb > 0.0) {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
    }
    // The end of the bracket on the far side of the root, so the event is applied at or just
    // after the crossing (the guard has changed sign there).
    b
}

/// Something that happened to the ball during a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FlightEvent {
    /// The ball bounced on the table (state just before the bounce: position on the contact
    /// plane, incoming velocity).
    Bounce {
        /// Time of the contact, s.
        t_s: f64,
        /// The ball just before the rebound.
        state: BallState,
        /// The half it bounced on.
        half: Half,
    },
    /// The ball's centre crossed the net's plane `y = 0` above the net (or beside it).
    NetPlane {
        /// Time of the crossing, s.
        t_s: f64,
        /// The ball at the crossing (`y = 0`).
        state: BallState,
    },
    /// The ball touched the net; the flight ends.
    Net {
        /// Time of the touch, s.
        t_s: f64,
    },
    /// The ball reached the floor; the flight ends.
    Floor {
        /// Time of the touch, s.
        t_s: f64,
    },
}

/// A ball in flight: time, state, and whether the flight has ended (net or floor).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Flight {
    /// The equations of motion.
    pub model: BallModel,
    /// Current time, s.
    pub t_s: f64,
    /// Current state.
    pub state: BallState,
    /// True once the ball touched the net or the floor (further steps do nothing).
    pub ended: bool,
}

/// Which guard fired first in a step.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Guard {
    Table,
    NetPlane,
    Floor,
}

impl Flight {
    /// A ball at `state` at time `t_s`.
    pub fn new(model: BallModel, t_s: f64, state: BallState) -> Self {
        Self {
            model,
            t_s,
            state,
            ended: false,
        }
    }

    /// Advances by `h_s > 0` seconds, handling every event inside the step (module docs) and
    /// reporting each to `on_event` in time order. After the flight ends the time still
    /// advances but the state stays where the flight ended.
    pub fn advance(&mut self, h_s: f64, mut on_event: impl FnMut(FlightEvent)) {
        let t_end = self.t_s + h_s;
        let mut left = h_s;
        // Each event consumes part of the step; a bounded number of events per step (a ball
        // cannot bounce, cross the net and land within one step more than a few times).
        for _ in 0..8 {
            if self.ended || left <= 0.0 {
                break;
            }
            let y0 = self.state;
            let y1 = self.model.rk4(&y0, left);
            let table = |y: &BallState| y[2] - CONTACT_HEIGHT_M;
            let net = |y: &BallState| y[1];
            let floor = |y: &BallState| y[2] - BALL_RADIUS_M;
            let mut first: Option<(f64, Guard)> = None;
            let mut consider = |tau: f64, g: Guard| {
                if first.is_none_or(|(t, _)| tau < t) {
                    first = Some((tau, g));
                }
            };
            if table(&y0) > 0.0 && table(&y1) <= 0.0 {
                let tau = crossing_time(&self.model, &y0, left, table);
                let yc = self.model.rk4(&y0, tau);
                if half_at(yc[0], yc[1]).is_some() {
                    consider(tau, Guard::Table);
                }
            }
            if (net(&y0) > 0.0 && net(&y1) <= 0.0) || (net(&y0) < 0.0 && net(&y1) >= 0.0) {
                consider(crossing_time(&self.model, &y0, left, net), Guard::NetPlane);
            }
            if floor(&y0) > 0.0 && floor(&y1) <= 0.0 {
                consider(crossing_time(&self.model, &y0, left, floor), Guard::Floor);
            }
            let Some((tau, g)) = first else {
                self.state = y1;
                break;
            };
            let mut yc = self.model.rk4(&y0, tau);
            let tc = t_end - left + tau;
            left -= tau;
            match g {
                Guard::Table => {
                    yc[2] = CONTACT_HEIGHT_M;
                    let half = half_at(yc[0], yc[1]).unwrap_or(Half::Robot);
                    on_event(FlightEvent::Bounce {
                        t_s: tc,
                        state: yc,
                        half,
                    });
                    let v = rebound([yc[3], yc[4], yc[5]]);
                    yc[3..6].copy_from_slice(&v);
                }
                Guard::NetPlane => {
                    yc[1] = 0.0;
                    if touches_net(yc[0], yc[2]) && yc[2] > TABLE_HEIGHT_M - BALL_RADIUS_M {
                        on_event(FlightEvent::Net { t_s: tc });
                        self.ended = true;
                    } else {
                        on_event(FlightEvent::NetPlane { t_s: tc, state: yc });
                    }
                }
                Guard::Floor => {
                    yc[2] = BALL_RADIUS_M;
                    on_event(FlightEvent::Floor { t_s: tc });
                    self.ended = true;
                }
            }
            self.state = yc;
        }
        self.t_s = t_end;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Flies a ball from `y0` with step `h` until `t_end`, returning the first bounce state and
    /// the final state.
    fn fly(y0: BallState, h: f64, t_end: f64) -> (Option<(f64, BallState)>, BallState) {
        let mut f = Flight::new(BallModel::default(), 0.0, y0);
        let mut bounce = None;
        let n = (t_end / h).round() as usize;
        for _ in 0..n {
            f.advance(h, |e| {
                if let FlightEvent::Bounce { t_s, state, .. } = e {
                    bounce.get_or_insert((t_s, state));
                }
            });
        }
        (bounce, f.state)
    }

    const SERVE: BallState = [0.0, 1.5, 1.05, 0.3, -5.0, 1.5];

    #[test]
    fn bounce_and_later_state_do_not_depend_on_the_step() {
        let (b1, s1) = fly(SERVE, 1e-3, 0.7);
        let (b2, s2) = fly(SERVE, 1e-4, 0.7);
        let (t1, p1) = b1.expect("bounce at 1 ms");
        let (t2, p2) = b2.expect("bounce at 0.1 ms");
        assert!((t1 - t2).abs() < 1e-9, "{t1} {t2}");
        for i in 0..3 {
            assert!(
                (p1[i] - p2[i]).abs() < 1e-6,
                "bounce {i}: {} {}",
                p1[i],
                p2[i]
            );
        }
        assert!(p1[1] < 0.0, "bounces on the robot's half");
        for i in 0..6 {
            assert!(
                (s1[i] - s2[i]).abs() < 1e-5,
                "later state {i}: {} {}",
                s1[i],
                s2[i]
            );
        }
    }

    #[test]
    fn without_event_detection_the_bounce_would_move_with_the_step() {
        // The plain grid point after the crossing differs from the detected contact by about
        // |v| h: the detection is what makes the two step sizes agree.
        let m = BallModel::default();
        let mut y = SERVE;
        let h = 1e-3;
        while y[2] > CONTACT_HEIGHT_M || y[1] > 0.0 {
            y = m.rk4(&y, h);
        }
        let (b, _) = fly(SERVE, h, 0.5);
        let (_, p) = b.unwrap();
        assert!((y[1] - p[1]).abs() > 1e-4);
    }

    #[test]
    fn rk4_matches_the_drag_free_parabola() {
        let m = BallModel::ballistic();
        let y0 = [0.0, 0.0, 1.0, 1.0, -2.0, 3.0];
        let mut y = y0;
        for _ in 0..500 {
            y = m.rk4(&y, 1e-3);
        }
        let t = 0.5;
        assert!((y[0] - t).abs() < 1e-12);
        assert!((y[1] + 2.0 * t).abs() < 1e-12);
        assert!((y[2] - (1.0 + 3.0 * t - 0.5 * GRAVITY_M_S2 * t * t)).abs() < 1e-12);
    }

    #[test]
    fn drag_slows_the_ball() {
        let y0 = [0.0, 0.0, 1.0, 0.0, -5.0, 0.0];
        let d = BallModel::default().derivative(&y0);
        assert!((d[4] - DRAG_PER_M * 25.0).abs() < 1e-12);
        // k_d = ρ C_D π r² / (2 m) with the values of the module docs.
        let k = 1.2 * 0.5 * core::f64::consts::PI * 0.02f64.powi(2) / (2.0 * 0.0027);
        assert!((k - DRAG_PER_M).abs() < 0.001, "{k}");
    }

    #[test]
    fn net_and_floor_end_the_flight() {
        // Low ball into the net.
        let mut f = Flight::new(BallModel::default(), 0.0, [0.0, 0.5, 0.85, 0.0, -5.0, 0.0]);
        let mut net = false;
        for _ in 0..300 {
            f.advance(1e-3, |e| net |= matches!(e, FlightEvent::Net { .. }));
        }
        assert!(net && f.ended);
        assert!(f.state[1].abs() < 1e-9);
        // Beside the table: falls to the floor without bouncing.
        let mut f = Flight::new(BallModel::default(), 0.0, [1.5, 0.5, 1.0, 0.0, 0.0, 0.0]);
        let mut events = Vec::new();
        for _ in 0..1000 {
            f.advance(1e-3, |e| events.push(e));
        }
        assert!(f.ended);
        assert!(matches!(events.as_slice(), [FlightEvent::Floor { .. }]));
        // Free fall from 1 m to the ball's radius: t = sqrt(2 · 0.98 / g) without drag; drag
        // makes it a little later.
        if let [FlightEvent::Floor { t_s }] = events.as_slice() {
            let t0 = (2.0 * (1.0 - BALL_RADIUS_M) / GRAVITY_M_S2).sqrt();
            assert!(*t_s > t0 && *t_s < t0 + 0.02, "{t_s} {t0}");
        }
    }
}
