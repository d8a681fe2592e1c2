//! The toy cannon of paper sec. 3.1: a planar point mass with Stokes (linear) drag.
//!
//! Per unit mass, with the drag relative to the air moving at the horizontal wind speed `w`:
//! ẍ = −k (ẋ − w), z̈ = −k ż − g, from the cannon at (x0, z0) = (0, 0.1) m with initial velocity
//! γ = (ẋ0, ż0). The ODE is linear and has the closed form used here:
//!
//! - x(t) = x0 + w t + (ẋ0 − w)(1 − e^{−kt})/k, ẋ(t) = w + (ẋ0 − w) e^{−kt}
//! - z(t) = z0 + (ż0 + g/k)(1 − e^{−kt})/k − g t/k, ż(t) = (ż0 + g/k) e^{−kt} − g/k
//!
//! The flight ends at the first t > 0 with z(t) = 0. For z0 > 0 that root is unique (z is either
//! concave, or monotonically decreasing), and it lies in (0, t_hi] with
//! t_hi = (k z0 + max(ż0 + g/k, 0))/g, because (1 − e^{−kt})/k ≤ 1/k. [`flight`] brackets it there
//! and refines it by Newton steps safeguarded by bisection.
//!
//! State s = (desired distance s_x in [1, 3] m, wind w in [0, 1] m/s); cost (paper sec. 3.1)
//! c = (b_x − s_x)² + 0.01 (ḃ_x² + ḃ_z²) at impact. [`optimum`] finds the best cost physically
//! possible for a state, the floor every learner approaches.

use crate::{draw_states, Optimum, Outcome, Sample, Task, TaskError};
use metaprim_episode::{derive_seed, stream};

/// Drag coefficient k in 1/s.
pub const K_DRAG: f64 = 1.0;
/// Gravity g in m/s².
pub const G: f64 = 9.81;
/// Cannon position x0 in m.
pub const X0_M: f64 = 0.0;
/// Cannon height z0 in m.
pub const Z0_M: f64 = 0.1;
/// Weight of the impact-velocity term of the cost.
pub const VEL_WEIGHT: f64 = 0.01;
/// Range of desired distances in m (state dimension 0); also the acceptance range of impacts.
pub const DIST_RANGE_M: (f64, f64) = (1.0, 3.0);
/// Range of wind speeds in m/s (state dimension 1).
pub const WIND_RANGE_MPS: (f64, f64) = (0.0, 1.0);
/// The paper's initial example: meta-parameters γ⁰ = (1, 10) m/s ...
pub const INITIAL_META: [f64; 2] = [1.0, 10.0];
/// ... shot at wind 1 m/s (paper sec. 3.1, "a very high parabola, far from optimal").
pub const INITIAL_WIND_MPS: f64 = 1.0;

/// Where and how the ball hits the ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Impact {
    /// Impact position b_x in m.
    pub bx_m: f64,
    /// Horizontal impact velocity ḃ_x in m/s.
    pub vx_mps: f64,
    /// Vertical impact velocity ḃ_z in m/s (negative: downward).
    pub vz_mps: f64,
    /// Flight time T in s.
    pub t_s: f64,
}

/// (1 − e^{−kt})/k, accurate for small kt.
fn decay_integral(t: f64) -> f64 {
    -(-K_DRAG * t).exp_m1() / K_DRAG
}

/// Position (x, z) in m at time `t_s` for initial velocity `v0` and wind `wind_mps` (closed form).
pub fn position(t_s: f64, v0: [f64; 2], wind_mps: f64) -> [f64; 2] {
    let e = decay_integral(t_s);
    [
        X0_M + wind_mps * t_s + (v0[0] - wind_mps) * e,
        Z0_M + (v0[1] + G / K_DRAG) * e - G * t_s / K_DRAG,
    ]
}

/// Velocity (ẋ, ż) in m/s at time `t_s` (closed form).
pub fn velocity(t_s: f64, v0: [f64; 2], wind_mps: f64) -> [f64; 2] {
    let d = (-K_DRAG * t_s).exp();
    [
        wind_mps + (v0[0] - wind_mps) * d,
        (v0[1] + G / K_DRAG) * d - G / K_DRAG,
    ]
}

/// Simulates one shot in closed form and returns its impact.
///
/// Errors: `NotFinite` for NaN/infinite inputs, `NoOutcome` if the result overflows.
pub fn flight(v0: [f64; 2], wind_mps: f64) -> Result<Impact, TaskError> {
    if !(v0[0].is_finite() && v0[1].is_finite() && wind_mps.is_finite()) {
        return Err(TaskError::NotFinite);
    }
    let a = v0[1] + G / K_DRAG;
    let z = |t: f64| Z0_M + a * decay_integral(t) - G * t / K_DRAG;
    let dz = |t: f64| a * (-K_DRAG * t).exp() - G / K_DRAG;
    let (mut lo, mut hi) = (0.0f64, (K_DRAG * Z0_M + a.max(0.0)) / G);
    if !(hi.is_finite() && hi > 0.0) {
        return Err(TaskError::NoOutcome);
    }
    // Invariant: z(lo) > 0 >= z(hi). Newton from hi; bisect when a step leaves the bracket or
    // does not shrink it fast enough.
    let mut t = hi;
    let mut zt = z(t);
    if zt > 0.0 {
        // Cannot happen mathematically; guard rounding at extreme inputs.
        return Err(TaskError::NoOutcome);
    }
    for _ in 0..200 {
        if zt == 0.0 {
            break;
        }
        let d = dz(t);
        let newton = t - zt / d;
        let width = hi - lo;
        let next = if d.is_finite() && d != 0.0 && newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        let step = (next - t).abs();
        t = next;
        zt = z(t);
        if zt > 0.0 {
            lo = t;
        } else {
            hi = t;
        }
        if step <= 4.0 * f64::EPSILON * t.abs() || hi - lo <= 4.0 * f64::EPSILON * hi {
            break;
        }
        if hi - lo > 0.5 * width && step < 1e-3 * width {
            // Slow progress: force a bisection next round by moving t to the midpoint.
            t = 0.5 * (lo + hi);
            zt = z(t);
            if zt > 0.0 {
                lo = t;
            } else {
                hi = t;
            }
        }
    }
    let p = position(t, v0, wind_mps);
    let v = velocity(t, v0, wind_mps);
    let imp = Impact {
        bx_m: p[0],
        vx_mps: v[0],
        vz_mps: v[1],
        t_s: t,
    };
    if imp.bx_m.is_finite() && imp.vx_mps.is_finite() && imp.vz_mps.is_finite() {
        Ok(imp)
    } else {
        Err(TaskError::NoOutcome)
    }
}

/// The cost c = (b_x − s_x)² + 0.01 (ḃ_x² + ḃ_z²) of an impact for desired distance `desired_m`.
pub fn cost(impact: &Impact, desired_m: f64) -> f64 {
    let e = impact.bx_m - desired_m;
    e * e + VEL_WEIGHT * (impact.vx_mps * impact.vx_mps + impact.vz_mps * impact.vz_mps)
}

/// Cost of shooting with `v0` in state `state = [desired_m, wind_mps]`; `f64::INFINITY` when the
/// simulation fails (used by optimisers, which treat it as "worse than anything").
pub fn shot_cost(state: [f64; 2], v0: [f64; 2]) -> f64 {
    match flight(v0, state[1]) {
        Ok(imp) => {
            let c = cost(&imp, state[0]);
            if c.is_finite() {
                c
            } else {
                f64::INFINITY
            }
        }
        Err(_) => f64::INFINITY,
    }
}

/// The initial example of paper sec. 3.1 as (state, meta-parameters, cost): γ⁰ = (1, 10) m/s at
/// wind 1 m/s. The paper gives no desired distance for it; we take the distance where that shot
/// lands (≈ 2.0 m), so the example is a demonstration that hit its own target and its cost is
/// the velocity term alone.
pub fn initial_example() -> ([f64; 2], [f64; 2], f64) {
    let imp = flight(INITIAL_META, INITIAL_WIND_MPS).expect("finite constants");
    let s = [imp.bx_m, INITIAL_WIND_MPS];
    (s, INITIAL_META, cost(&imp, s[0]))
}

/// Minimises `f` from `start` by Nelder–Mead (standard coefficients 1, 2, ½, ½) with initial
/// simplex edge `step`; stops when the simplex's cost spread falls below `ftol` (absolute) and
/// its size below `xtol`, or after `max_iter` iterations. Returns the best point and its value.
pub fn nelder_mead<const N: usize>(
    f: &mut impl FnMut([f64; N]) -> f64,
    start: [f64; N],
    step: f64,
    ftol: f64,
    xtol: f64,
    max_iter: usize,
) -> ([f64; N], f64) {
    let mut pts: Vec<([f64; N], f64)> = Vec::with_capacity(N + 1);
    pts.push((start, f(start)));
    for i in 0..N {
        let mut p = start;
        p[i] += step;
        pts.push((p, f(p)));
    }
    let comb = |a: &[f64; N], b: &[f64; N], t: f64| -> [f64; N] {
        let mut r = [0.0; N];
        for i in 0..N {
            r[i] = a[i] + t * (b[i] - a[i]);
        }
        r
    };
    for _ in 0..max_iter {
        pts.sort_by(|a, b| a.1.total_cmp(&b.1));
        let spread = pts[N].1 - pts[0].1;
        let size = pts[1..]
            .iter()
            .map(|p| {
                p.0.iter()
                    .zip(&pts[0].0)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max);
        if spread.abs() <= ftol && size <= xtol {
            break;
        }
        let mut c = [0.0; N];
        for p in &pts[..N] {
            for i in 0..N {
                c[i] += p.0[i] / N as f64;
            }
        }
        let worst = pts[N].0;
        let xr = comb(&c, &worst, -1.0);
        let fr = f(xr);
        if fr < pts[0].1 {
            let xe = comb(&c, &worst, -2.0);
            let fe = f(xe);
            pts[N] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < pts[N - 1].1 {
            pts[N] = (xr, fr);
        } else {
            let (xc, fc) = if fr < pts[N].1 {
                let x = comb(&c, &xr, 0.5);
                (x, f(x))
            } else {
                let x = comb(&c, &worst, 0.5);
                (x, f(x))
            };
            if fc < pts[N].1.min(fr) {
                pts[N] = (xc, fc);
            } else {
                let best = pts[0].0;
                for p in pts.iter_mut().skip(1) {
                    p.0 = comb(&best, &p.0, 0.5);
                    p.1 = f(p.0);
                }
            }
        }
    }
    pts.sort_by(|a, b| a.1.total_cmp(&b.1));
    pts[0]
}

/// The best cost physically possible in `state` and the meta-parameters achieving it.
///
/// Global search: a grid over γ ∈ [−2, 10] × [−2, 14] m/s at 0.25 m/s (every plausible shot:
/// outside it the impact speed alone costs more than a good shot), then Nelder–Mead from the 8
/// best grid points, restarted once from its own result; the best of all is returned. A test
/// checks that the minimum found does not change with a finer grid.
pub fn optimum(state: [f64; 2]) -> ([f64; 2], f64) {
    optimum_with_grid(state, 0.25)
}

/// [`optimum`] with a given grid spacing in m/s (tests use a finer one as a cross-check).
pub fn optimum_with_grid(state: [f64; 2], spacing: f64) -> ([f64; 2], f64) {
    let mut f = |g: [f64; 2]| shot_cost(state, g);
    let nx = (12.0 / spacing).round() as usize;
    let nz = (16.0 / spacing).round() as usize;
    let mut grid = Vec::with_capacity((nx + 1) * (nz + 1));
    for i in 0..=nx {
        for j in 0..=nz {
            let g = [-2.0 + i as f64 * spacing, -2.0 + j as f64 * spacing];
            grid.push((g, f(g)));
        }
    }
    grid.sort_by(|a, b| a.1.total_cmp(&b.1));
    let mut best = grid[0];
    for &(g, _) in grid.iter().take(8) {
        let (p, _) = nelder_mead(&mut f, g, spacing, 1e-15, 1e-10, 2000);
        let (p, v) = nelder_mead(&mut f, p, 0.05, 1e-16, 1e-11, 2000);
        if v < best.1 {
            best = (p, v);
        }
    }
    best
}

/// The toy cannon as a [`Task`]: state `[desired_m, wind_mps]`, meta-parameters
/// `[vx0_mps, vz0_mps]`, the initial example as its one demonstration, and the evaluation of
/// paper sec. 3.1: the mean policy's mean cost over a fixed test set at log-spaced shot counts.
///
/// The meta-parameter limits are a muzzle speed the toy cannon could have, ±30 m/s per
/// component: CrKR's samples stay within a few m/s of γ⁰ = (1, 10) m/s, so they never bind.
#[derive(Clone, Debug)]
pub struct Cannon {
    demos: [Sample; 1],
    test_seed: u64,
    test_states: Vec<Vec<f64>>,
}

impl Default for Cannon {
    fn default() -> Self {
        Self::new()
    }
}

/// Limits of the cannon's meta-parameters (initial velocity `[vx0, vz0]`, m/s) that a board
/// clamps to (see [`Cannon`]).
pub const META_LIMITS_MPS: [(f64, f64); 2] = [(-30.0, 30.0), (-30.0, 30.0)];

/// Default number of test states (paper sec. 3.1 does not say; 25 keeps the noise of the test
/// cost below the differences the figures show).
pub const TEST_STATES: usize = 25;

impl Cannon {
    /// A cannon without a test set (for single episodes).
    pub fn new() -> Self {
        let (s, g, c) = initial_example();
        Self {
            demos: [Sample {
                state: s.to_vec(),
                meta: g.to_vec(),
                cost: c,
            }],
            test_seed: 0,
            test_states: Vec::new(),
        }
    }

    /// The cannon of a study with seed `seed`: `test_states` test states drawn from the
    /// `(seed, TEST, 0)` stream, which no run learns from.
    pub fn for_study(seed: u64, test_states: usize) -> Self {
        let mut c = Self::new();
        c.test_seed = derive_seed(seed, stream::TEST, 0);
        let seed = c.test_seed;
        c.test_states = draw_states(&mut c, test_states, seed);
        c
    }

    /// The test states.
    pub fn test_states(&self) -> &[Vec<f64>] {
        &self.test_states
    }

    /// The seed the test states were drawn with.
    pub fn test_seed(&self) -> u64 {
        self.test_seed
    }

    /// The per-state physical optimum of every test state ([`optimum`]).
    pub fn test_optimum(&self) -> Vec<([f64; 2], f64)> {
        self.test_states
            .iter()
            .map(|s| optimum([s[0], s[1]]))
            .collect()
    }
}

const BOUNDS: [(f64, f64); 2] = [DIST_RANGE_M, WIND_RANGE_MPS];

impl Task for Cannon {
    type Info = Impact;

    fn name(&self) -> &'static str {
        "cannon"
    }
    fn state_dim(&self) -> usize {
        2
    }
    fn meta_dim(&self) -> usize {
        2
    }
    fn state_bounds(&self) -> &[(f64, f64)] {
        &BOUNDS
    }
    fn demonstrations(&self) -> &[Sample] {
        &self.demos
    }
    fn meta_limits(&self) -> &[(f64, f64)] {
        &META_LIMITS_MPS
    }
    fn run(&mut self, state: &[f64], meta: &[f64]) -> Result<Outcome<Impact>, TaskError> {
        let s: [f64; 2] = state.try_into().map_err(|_| TaskError::DimensionMismatch)?;
        if !(s[0].is_finite() && s[1].is_finite()) {
            return Err(TaskError::NotFinite);
        }
        let v0: [f64; 2] = meta.try_into().map_err(|_| TaskError::DimensionMismatch)?;
        let imp = flight(v0, s[1])?;
        let c = cost(&imp, s[0]);
        if !(c.is_finite() && c > 0.0) {
            return Err(TaskError::NoOutcome);
        }
        Ok(Outcome {
            cost: c,
            accepted: imp.bx_m >= DIST_RANGE_M.0 && imp.bx_m <= DIST_RANGE_M.1,
            info: imp,
        })
    }
    fn optimum(&self, state: &[f64]) -> Option<Optimum> {
        let s: [f64; 2] = state.try_into().ok()?;
        let (g, c) = optimum(s);
        Some(Optimum {
            meta: g.to_vec(),
            cost: c,
        })
    }
    /// The cannon is a closed form without noise: nothing changes over a run.
    fn save_state(&self) -> Option<Vec<u8>> {
        Some(Vec::new())
    }
    fn restore_state(&mut self, state: &[u8]) -> Result<(), TaskError> {
        if state.is_empty() {
            Ok(())
        } else {
            Err(TaskError::Setup)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rk4_flight(v0: [f64; 2], w: f64, dt: f64) -> Impact {
        let f = |y: [f64; 4]| [y[2], y[3], -K_DRAG * (y[2] - w), -K_DRAG * y[3] - G];
        let step = |y: [f64; 4], h: f64| {
            let add = |a: [f64; 4], b: [f64; 4], s: f64| {
                [
                    a[0] + s * b[0],
                    a[1] + s * b[1],
                    a[2] + s * b[2],
                    a[3] + s * b[3],
                ]
            };
            let k1 = f(y);
            let k2 = f(add(y, k1, h / 2.0));
            let k3 = f(add(y, k2, h / 2.0));
            let k4 = f(add(y, k3, h));
            let mut r = y;
            for i in 0..4 {
                r[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            r
        };
        let mut y = [X0_M, Z0_M, v0[0], v0[1]];
        let mut t = 0.0;
        loop {
            let n = step(y, dt);
            if n[1] <= 0.0 {
                // Bisect the length of the last RK4 step so that it ends on z = 0.
                let (mut lo, mut hi) = (0.0, dt);
                for _ in 0..100 {
                    let m = 0.5 * (lo + hi);
                    if step(y, m)[1] > 0.0 {
                        lo = m;
                    } else {
                        hi = m;
                    }
                }
                let e = step(y, hi);
                return Impact {
                    bx_m: e[0],
                    vx_mps: e[2],
                    vz_mps: e[3],
                    t_s: t + hi,
                };
            }
            y = n;
            t += dt;
        }
    }

    #[test]
    fn closed_form_matches_rk4() {
        let mut rng = metaprim_core::Rng::new(3);
        for _ in 0..40 {
            let v0 = [rng.uniform(-2.0, 10.0), rng.uniform(-3.0, 14.0)];
            let w = rng.uniform(0.0, 1.0);
            let a = flight(v0, w).unwrap();
            let b = rk4_flight(v0, w, 1e-3);
            for (x, y) in [
                (a.bx_m, b.bx_m),
                (a.vx_mps, b.vx_mps),
                (a.vz_mps, b.vz_mps),
                (a.t_s, b.t_s),
            ] {
                assert!((x - y).abs() <= 1e-9 * (1.0 + y.abs()), "{a:?} vs {b:?}");
            }
        }
    }

    #[test]
    fn reference_vectors() {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../tests/data/cannon_vectors.json"
        ))
        .unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let c = &v["constants"];
        assert_eq!(c["G"].as_f64(), Some(G));
        assert_eq!(c["K_DRAG"].as_f64(), Some(K_DRAG));
        assert_eq!(c["Z0"].as_f64(), Some(Z0_M));
        assert_eq!(c["VEL_WEIGHT"].as_f64(), Some(VEL_WEIGHT));
        let shots = v["shots"].as_array().unwrap();
        assert_eq!(shots.len(), 30);
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-300);
        for s in shots {
            let g = |k: &str| s[k].as_f64().unwrap();
            let v0 = [s["v0"][0].as_f64().unwrap(), s["v0"][1].as_f64().unwrap()];
            let imp = flight(v0, g("wind")).unwrap();
            for (x, k) in [
                (imp.bx_m, "bx"),
                (imp.vx_mps, "vx_T"),
                (imp.vz_mps, "vz_T"),
                (imp.t_s, "T"),
            ] {
                assert!(rel(x, g(k)) <= 1e-9, "{k}: {x} vs {}", g(k));
            }
            assert!(rel(cost(&imp, g("desired")), g("cost")) <= 1e-9);
        }
    }

    #[test]
    fn rejects_bad_input_and_handles_extremes() {
        assert_eq!(flight([f64::NAN, 1.0], 0.0), Err(TaskError::NotFinite));
        assert_eq!(flight([1.0, 1.0], f64::INFINITY), Err(TaskError::NotFinite));
        // Straight down, very fast; straight up, very fast: still one finite root.
        let d = flight([0.0, -1e3], 0.0).unwrap();
        assert!(d.t_s > 0.0 && d.t_s < 1e-3);
        let u = flight([0.0, 1e4], 0.0).unwrap();
        assert!(u.t_s > 100.0 && position(u.t_s, [0.0, 1e4], 0.0)[1].abs() < 1e-6);
        let mut c = Cannon::new();
        assert_eq!(
            c.run(&[1.0], &[1.0, 2.0]).map(|o| o.cost),
            Err(TaskError::DimensionMismatch)
        );
        assert_eq!(
            c.run(&[2.0, 0.5], &[1.0, 2.0, 3.0]).map(|o| o.cost),
            Err(TaskError::DimensionMismatch)
        );
        assert_eq!(
            c.run(&[f64::NAN, 0.5], &[1.0, 2.0]).map(|o| o.cost),
            Err(TaskError::NotFinite)
        );
    }

    #[test]
    fn optimum_is_global_and_stable() {
        let mut rng = metaprim_core::Rng::new(11);
        for _ in 0..4 {
            let s = [rng.uniform(1.0, 3.0), rng.uniform(0.0, 1.0)];
            let (g, c) = optimum(s);
            let (_, c_fine) = optimum_with_grid(s, 0.1);
            assert!((c - c_fine).abs() <= 1e-9 * c, "{c} vs {c_fine}");
            // No random shot does better.
            for _ in 0..2000 {
                let q = [rng.uniform(-2.0, 12.0), rng.uniform(-3.0, 16.0)];
                assert!(shot_cost(s, q) >= c - 1e-12);
            }
            assert!(shot_cost(s, g) == c);
        }
    }
}
