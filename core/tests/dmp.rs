//! DMP tests (paper eq. 1-4, Appendix A): imitation accuracy, convergence to g (and ġ),
//! spatial and temporal invariance, mid-run changes, f32/f64 agreement and bad inputs.
//! Each property is checked at f32 and f64.

use metaprim_core::dmp::{
    Amplitude, Dmp, DmpConfig, DmpError, FitError, Fitter, Formulation, Integrator, MetaParams,
};
use metaprim_core::Real;

const DOF: usize = 7;
const NB: usize = 25;
const DT: f64 = 1e-3;

/// A polynomial in σ = t/T (coefficients, lowest first).
#[derive(Clone)]
struct Poly(Vec<f64>);

impl Poly {
    fn eval(&self, x: f64) -> f64 {
        self.0.iter().rev().fold(0.0, |acc, c| acc * x + c)
    }
    fn deriv(&self) -> Poly {
        Poly(
            self.0
                .iter()
                .enumerate()
                .skip(1)
                .map(|(k, c)| c * k as f64)
                .collect(),
        )
    }
    fn add_scaled(&mut self, other: &[f64], k: f64) {
        if self.0.len() < other.len() {
            self.0.resize(other.len(), 0.0);
        }
        for (i, c) in other.iter().enumerate() {
            self.0[i] += k * c;
        }
    }
}

/// `(x0, Δ, bump, skew, v1)` per DoF: minimum jerk from x0 by Δ, plus a symmetric bump
/// `64 σ³(1−σ)³` and a skewed one `σ³(1−σ)³(σ − ½)·256`, plus (for the goal-velocity tests) a
/// final-velocity term `v1 (σ⁴ − σ³)·...` that leaves q(1) unchanged and sets dq/dσ(1) = v1.
const SHAPES: [(f64, f64, f64, f64); DOF] = [
    (0.0, 1.0, 0.3, 0.0),
    (0.5, -0.8, 0.0, 0.4),
    (-1.0, 0.6, -0.5, 0.2),
    (0.2, 1.5, 0.2, -0.3),
    (1.0, -0.4, 0.4, 0.1),
    (-0.3, 0.9, -0.2, -0.2),
    (0.7, 0.3, 0.1, 0.3),
];

/// The demonstration trajectories per DoF as polynomials in σ (duration-independent);
/// `final_vel[d]` is dq/dσ at σ = 1.
fn demo_polys(final_vel: &[f64; DOF]) -> Vec<Poly> {
    // 64 σ³ (1−σ)³ = 64 (σ³ − 3σ⁴ + 3σ⁵ − σ⁶)
    let bump = [0.0, 0.0, 0.0, 64.0, -192.0, 192.0, -64.0];
    // σ³(1−σ)³(σ − ½)·256
    let b = [0.0, 0.0, 0.0, 1.0, -3.0, 3.0, -1.0];
    let mut skew = vec![0.0; 8];
    for (i, c) in b.iter().enumerate() {
        skew[i + 1] += 256.0 * c;
        skew[i] -= 128.0 * c;
    }
    let mj = [0.0, 0.0, 0.0, 10.0, -15.0, 6.0];
    // σ³(σ−1)²·... has value 0 at 1, slope 0 at 1; we need slope v1 at 1 with zero value and
    // zero second derivative at 1 and zero value/slope/curvature at 0:
    // w(σ) = σ³(σ−1)(c0 + c1 σ): value 0 at 0,1; chosen so w'(1) = 1, w''(1) = 0.
    // w = c0(σ⁴ − σ³) + c1(σ⁵ − σ⁴); w'(1) = c0 + c1 = 1; w''(1) = c0(12−6) + c1(20−12) = 0
    // → c0 = 4, c1 = −3.
    let vel = [0.0, 0.0, 0.0, -4.0, 4.0 + 3.0, -3.0];
    (0..DOF)
        .map(|d| {
            let (x0, delta, bb, sk) = SHAPES[d];
            let mut p = Poly(vec![x0]);
            p.add_scaled(&mj, delta);
            p.add_scaled(&bump, bb);
            p.add_scaled(&skew, sk);
            p.add_scaled(&vel, final_vel[d]);
            p
        })
        .collect()
}

/// Samples `(t, q, q̇, q̈)` of the demonstration of duration `t_total` at 1 kHz.
/// `(t, q, q̇, q̈)`.
type Sample = (f64, [f64; DOF], [f64; DOF], [f64; DOF]);

fn demo_samples(polys: &[Poly], t_total: f64) -> Vec<Sample> {
    let d1: Vec<Poly> = polys.iter().map(Poly::deriv).collect();
    let d2: Vec<Poly> = d1.iter().map(Poly::deriv).collect();
    let n = (t_total / DT).round() as usize;
    (0..=n)
        .map(|i| {
            let t = i as f64 * DT;
            let s = t / t_total;
            let mut q = [0.0; DOF];
            let mut qd = [0.0; DOF];
            let mut qdd = [0.0; DOF];
            for d in 0..DOF {
                q[d] = polys[d].eval(s);
                qd[d] = d1[d].eval(s) / t_total;
                qdd[d] = d2[d].eval(s) / (t_total * t_total);
            }
            (t, q, qd, qdd)
        })
        .collect()
}

fn conv<T: Real>(v: &[f64; DOF]) -> [T; DOF] {
    v.map(T::from_f64)
}

fn fit<T: Real>(
    formulation: Formulation,
    final_vel: &[f64; DOF],
    t_total: f64,
) -> (Dmp<T, DOF, NB>, MetaParams<T, DOF>, Vec<[f64; DOF]>) {
    let polys = demo_polys(final_vel);
    let samples = demo_samples(&polys, t_total);
    let mut f = Fitter::<T, DOF, NB>::new(DmpConfig::new(formulation), T::from_f64(t_total))
        .expect("fitter");
    for (t, q, qd, qdd) in &samples {
        f.feed(T::from_f64(*t), &conv(q), &conv(qd), &conv(qdd))
            .expect("sample");
    }
    let (dmp, meta) = f.finish().expect("finish");
    (dmp, meta, samples.iter().map(|s| s.1).collect())
}

/// Rolls out `steps` steps at 1 kHz; returns q (as f64) at every step including the start, and
/// the final state's (q, q̇).
fn rollout<T: Real>(
    dmp: &Dmp<T, DOF, NB>,
    meta: &MetaParams<T, DOF>,
    steps: usize,
    integ: Integrator,
) -> (Vec<[f64; DOF]>, [f64; DOF], [f64; DOF]) {
    let mut st = dmp.begin(meta).expect("begin");
    let mut out = vec![st.position().map(|x| x.to_f64())];
    for _ in 0..steps {
        dmp.step(&mut st, T::from_f64(DT), integ).expect("step");
        out.push(st.position().map(|x| x.to_f64()));
    }
    (
        out,
        st.position().map(|x| x.to_f64()),
        st.velocity().map(|x| x.to_f64()),
    )
}

fn rms(a: &[[f64; DOF]], b: &[[f64; DOF]]) -> f64 {
    let mut s = 0.0;
    let mut n = 0usize;
    for (x, y) in a.iter().zip(b) {
        for d in 0..DOF {
            s += (x[d] - y[d]).powi(2);
            n += 1;
        }
    }
    (s / n as f64).sqrt()
}

fn reproduces<T: Real>(formulation: Formulation, final_vel: &[f64; DOF], tol: f64) -> f64 {
    let (dmp, meta, demo) = fit::<T>(formulation, final_vel, 1.0);
    let (q, _, _) = rollout(&dmp, &meta, demo.len() - 1, Integrator::Rk4);
    let e = rms(&q, &demo);
    eprintln!(
        "{} {formulation:?}: RMS reproduction error {e:.3e}",
        T::NAME
    );
    assert!(e < tol, "RMS {e} >= {tol}");
    e
}

#[test]
fn fitted_dmp_reproduces_demonstration_f64() {
    reproduces::<f64>(Formulation::FixedGoal, &[0.0; DOF], 5e-3);
    reproduces::<f64>(Formulation::MovingGoal, &[0.0; DOF], 5e-3);
    reproduces::<f64>(Formulation::MovingGoal, &FINAL_VEL, 5e-3);
}

#[test]
fn fitted_dmp_reproduces_demonstration_f32() {
    reproduces::<f32>(Formulation::FixedGoal, &[0.0; DOF], 5e-3);
    reproduces::<f32>(Formulation::MovingGoal, &FINAL_VEL, 5e-3);
}

/// dq/dσ at the end of the goal-velocity demonstrations.
const FINAL_VEL: [f64; DOF] = [0.5, -1.0, 0.8, 0.0, 1.2, -0.3, 0.6];

fn converges<T: Real>() {
    // Fixed goal, new goal: q(T) ≈ g, and closer still at 1.5 T.
    let (dmp, meta, _) = fit::<T>(Formulation::FixedGoal, &[0.0; DOF], 1.0);
    let mut m = meta;
    m.goal = conv(&[0.7, -0.1, 0.2, 1.1, 0.9, 0.4, 1.3]);
    let (q, qt, _) = rollout(&dmp, &m, 1000, Integrator::Rk4);
    let g = m.goal.map(|x| x.to_f64());
    let err_t = (0..DOF).map(|d| (qt[d] - g[d]).abs()).fold(0.0, f64::max);
    let (_, q15, _) = rollout(&dmp, &m, 2500, Integrator::Rk4);
    let err_15 = (0..DOF).map(|d| (q15[d] - g[d]).abs()).fold(0.0, f64::max);
    eprintln!(
        "{}: |q(T) - g| = {err_t:.2e}, |q(2.5T) - g| = {err_15:.2e}",
        T::NAME
    );
    assert!(err_t < 5e-3, "{err_t}");
    assert!(err_15 < 2e-4, "{err_15}");
    assert!(q.len() == 1001);

    // Moving goal with a goal velocity: q(T) ≈ g and q̇(T) ≈ ġ, also for a new ġ.
    let (dmp, meta, _) = fit::<T>(Formulation::MovingGoal, &FINAL_VEL, 1.0);
    let mut m = meta;
    m.goal_velocity = conv(&[0.3, 0.5, -0.6, 0.9, 0.0, -0.8, 0.2]);
    m.goal = conv(&[0.9, 0.0, -0.2, 1.5, 0.5, 0.8, 1.1]);
    let (_, qt, vt) = rollout(&dmp, &m, 1000, Integrator::Rk4);
    let g = m.goal.map(|x| x.to_f64());
    let gd = m.goal_velocity.map(|x| x.to_f64());
    let ep = (0..DOF).map(|d| (qt[d] - g[d]).abs()).fold(0.0, f64::max);
    let ev = (0..DOF).map(|d| (vt[d] - gd[d]).abs()).fold(0.0, f64::max);
    eprintln!(
        "{}: moving goal |q(T) - g| = {ep:.2e}, |q̇(T) - ġ| = {ev:.2e}",
        T::NAME
    );
    assert!(ep < 5e-3, "{ep}");
    assert!(ev < 5e-2, "{ev}");
}

#[test]
fn converges_to_goal_and_goal_velocity_f64() {
    converges::<f64>();
}

#[test]
fn converges_to_goal_and_goal_velocity_f32() {
    converges::<f32>();
}

/// (q − x0)/(g − x0) per DoF.
fn normalized(q: &[[f64; DOF]], x0: &[f64; DOF], g: &[f64; DOF]) -> Vec<[f64; DOF]> {
    q.iter()
        .map(|v| core::array::from_fn(|d| (v[d] - x0[d]) / (g[d] - x0[d])))
        .collect()
}

fn spatial_invariance<T: Real>(formulation: Formulation, tol: f64) {
    let fv = if formulation == Formulation::MovingGoal {
        FINAL_VEL
    } else {
        [0.0; DOF]
    };
    let (dmp, meta, _) = fit::<T>(formulation, &fv, 1.0);
    let x0 = meta.start.map(|x| x.to_f64());
    let g0 = meta.goal.map(|x| x.to_f64());
    let (q0, _, _) = rollout(&dmp, &meta, 1200, Integrator::Rk4);
    // New goal: g' − x0 = k_d (g − x0), k_d from 0.5 to 2 (and ġ' = k ġ for the variant).
    let k = [0.5, 2.0, 1.3, -0.7, 1.7, 0.8, 1.1];
    let mut m = meta;
    let mut g1 = [0.0; DOF];
    for d in 0..DOF {
        g1[d] = x0[d] + k[d] * (g0[d] - x0[d]);
        m.goal_velocity[d] = T::from_f64(k[d]) * meta.goal_velocity[d];
    }
    m.goal = conv(&g1);
    let (q1, _, _) = rollout(&dmp, &m, 1200, Integrator::Rk4);
    let e = rms(&normalized(&q0, &x0, &g0), &normalized(&q1, &x0, &g1));
    eprintln!(
        "{} {formulation:?}: spatial invariance RMS {e:.2e}",
        T::NAME
    );
    assert!(e < tol, "{e}");
}

#[test]
fn spatial_rescaling_keeps_shape_f64() {
    spatial_invariance::<f64>(Formulation::FixedGoal, 1e-12);
    spatial_invariance::<f64>(Formulation::MovingGoal, 1e-12);
}

#[test]
fn spatial_rescaling_keeps_shape_f32() {
    spatial_invariance::<f32>(Formulation::FixedGoal, 1e-5);
    spatial_invariance::<f32>(Formulation::MovingGoal, 1e-5);
}

fn temporal_invariance<T: Real>(formulation: Formulation, tol: f64) {
    let fv = if formulation == Formulation::MovingGoal {
        FINAL_VEL
    } else {
        [0.0; DOF]
    };
    let (dmp, meta, _) = fit::<T>(formulation, &fv, 1.0);
    let (q1, _, _) = rollout(&dmp, &meta, 1000, Integrator::Rk4);
    // Twice the duration (goal velocity halved, so the same path in space): q2(2t) = q1(t).
    let mut m = meta;
    m.duration_s = T::from_f64(2.0);
    for d in 0..DOF {
        m.goal_velocity[d] = meta.goal_velocity[d] * T::from_f64(0.5);
    }
    let (q2, _, _) = rollout(&dmp, &m, 2000, Integrator::Rk4);
    let q2_at: Vec<[f64; DOF]> = q2.iter().step_by(2).copied().collect();
    let e = rms(&q1, &q2_at);
    eprintln!(
        "{} {formulation:?}: temporal invariance RMS {e:.2e}",
        T::NAME
    );
    assert!(e < tol, "{e}");
}

#[test]
fn temporal_rescaling_keeps_shape_f64() {
    temporal_invariance::<f64>(Formulation::FixedGoal, 1e-9);
    temporal_invariance::<f64>(Formulation::MovingGoal, 1e-9);
}

#[test]
fn temporal_rescaling_keeps_shape_f32() {
    temporal_invariance::<f32>(Formulation::FixedGoal, 1e-5);
    temporal_invariance::<f32>(Formulation::MovingGoal, 1e-5);
}

#[test]
fn f32_and_f64_agree() {
    for formulation in [Formulation::FixedGoal, Formulation::MovingGoal] {
        let fv = if formulation == Formulation::MovingGoal {
            FINAL_VEL
        } else {
            [0.0; DOF]
        };
        let (d64, m64, _) = fit::<f64>(formulation, &fv, 1.0);
        let (d32, m32, _) = fit::<f32>(formulation, &fv, 1.0);
        for integ in [Integrator::Euler, Integrator::Rk4] {
            let (a, _, _) = rollout(&d64, &m64, 1000, integ);
            let (b, _, _) = rollout(&d32, &m32, 1000, integ);
            let e = rms(&a, &b);
            let worst = a
                .iter()
                .zip(&b)
                .flat_map(|(x, y)| (0..DOF).map(move |d| (x[d] - y[d]).abs()))
                .fold(0.0, f64::max);
            eprintln!("{formulation:?} {integ:?}: f32 vs f64 RMS {e:.2e}, max {worst:.2e}");
            assert!(worst < 1e-4, "{worst}");
        }
    }
}

#[test]
fn euler_converges_to_rk4_as_step_shrinks() {
    let (dmp, meta, demo) = fit::<f64>(Formulation::FixedGoal, &[0.0; DOF], 1.0);
    let (rk, _, _) = rollout(&dmp, &meta, 1000, Integrator::Rk4);
    let (eu, _, _) = rollout(&dmp, &meta, 1000, Integrator::Euler);
    let e_eu = rms(&eu, &rk);
    // Euler at 0.25 ms, sampled every 4 steps.
    let mut st = dmp.begin(&meta).unwrap();
    let mut fine = vec![*st.position()];
    for i in 1..=4000 {
        dmp.step(&mut st, 0.25e-3, Integrator::Euler).unwrap();
        if i % 4 == 0 {
            fine.push(*st.position());
        }
    }
    let e_fine = rms(&fine, &rk);
    eprintln!("Euler vs RK4 RMS: 1 ms {e_eu:.2e}, 0.25 ms {e_fine:.2e}");
    assert!(e_fine < 0.4 * e_eu, "{e_fine} vs {e_eu}");
    assert!(rms(&eu, &demo) < 2e-2);
}

/// Largest |q̈(k+1) − q̈(k)| over a rollout with an action applied at step `at`, and the same
/// quantity over the 50 steps before it.
fn accel_jumps<T: Real>(
    dmp: &Dmp<T, DOF, NB>,
    meta: &MetaParams<T, DOF>,
    at: usize,
    steps: usize,
    act: impl Fn(&Dmp<T, DOF, NB>, &mut metaprim_core::dmp::DmpState<T, DOF>),
) -> (f64, f64, metaprim_core::dmp::DmpState<T, DOF>) {
    let mut st = dmp.begin(meta).unwrap();
    let mut prev = st.acceleration().map(|x| x.to_f64());
    let mut before = 0.0f64;
    let mut around = 0.0f64;
    for i in 0..steps {
        if i == at {
            act(dmp, &mut st);
        }
        dmp.step(&mut st, T::from_f64(DT), Integrator::Rk4).unwrap();
        let a = st.acceleration().map(|x| x.to_f64());
        let j = (0..DOF).map(|d| (a[d] - prev[d]).abs()).fold(0.0, f64::max);
        if i + 50 >= at && i < at {
            before = before.max(j);
        }
        if i >= at && i < at + 3 {
            around = around.max(j);
        }
        prev = a;
    }
    (before, around, st)
}

fn goal_change_is_smooth<T: Real>(formulation: Formulation) {
    let fv = if formulation == Formulation::MovingGoal {
        FINAL_VEL
    } else {
        [0.0; DOF]
    };
    let (dmp, meta, _) = fit::<T>(formulation, &fv, 1.0);
    let dg = 0.3;
    let mut g2 = meta.goal;
    for v in g2.iter_mut() {
        *v += T::from_f64(dg);
    }
    let (before, around, st) = accel_jumps(&dmp, &meta, 400, 1000, |d, s| {
        d.set_goal(s, &g2).unwrap();
    });
    // Eq. 2 unfiltered would jump by τ² α_x β_x Δg = 25 · 6.25 · 0.3 ≈ 47 (per second²).
    let eq2_jump = 25.0 * 6.25 * dg;
    eprintln!(
        "{} {formulation:?}: goal change: max Δq̈/step before {before:.3}, at change {around:.3} (eq. 2 step: {eq2_jump:.1})",
        T::NAME
    );
    assert!(around < 0.1 * eq2_jump, "{around}");
    assert!(around < 10.0 * before.max(0.05), "{around} vs {before}");
    // Still reaches the new goal at T (the fixed goal's filter lags by ~e^{-α_g·0.6} of Δg).
    let err = (0..DOF)
        .map(|d| (st.position()[d].to_f64() - g2[d].to_f64()).abs())
        .fold(0.0, f64::max);
    eprintln!("{} {formulation:?}: |q(T) - g_new| = {err:.2e}", T::NAME);
    assert!(err < 1e-2, "{err}");
}

#[test]
fn goal_change_mid_run_has_no_acceleration_jump_f64() {
    goal_change_is_smooth::<f64>(Formulation::FixedGoal);
    goal_change_is_smooth::<f64>(Formulation::MovingGoal);
}

#[test]
fn goal_change_mid_run_has_no_acceleration_jump_f32() {
    goal_change_is_smooth::<f32>(Formulation::FixedGoal);
    goal_change_is_smooth::<f32>(Formulation::MovingGoal);
}

fn duration_change<T: Real>(formulation: Formulation) {
    let fv = if formulation == Formulation::MovingGoal {
        FINAL_VEL
    } else {
        [0.0; DOF]
    };
    let (dmp, meta, _) = fit::<T>(formulation, &fv, 1.0);
    let mut st = dmp.begin(&meta).unwrap();
    let mut prev_q = *st.position();
    let mut prev_v = *st.velocity();
    let mut max_dq = 0.0f64;
    let mut max_dv = 0.0f64;
    let mut steps = 0usize;
    // Run 0.4 s at T = 1, then stretch to T = 1.5: the remaining 60 % of progress takes 0.9 s.
    while !st.is_finished() {
        if steps == 400 {
            let s_before = st.progress();
            dmp.set_duration(&mut st, T::from_f64(1.5)).unwrap();
            assert_eq!(st.progress(), s_before, "phase continues");
            assert_eq!(st.position(), &prev_q);
        }
        dmp.step(&mut st, T::from_f64(DT), Integrator::Rk4).unwrap();
        for d in 0..DOF {
            max_dq = max_dq.max((st.position()[d] - prev_q[d]).abs().to_f64());
            max_dv = max_dv.max((st.velocity()[d] - prev_v[d]).abs().to_f64());
        }
        prev_q = *st.position();
        prev_v = *st.velocity();
        steps += 1;
        assert!(steps < 2000);
    }
    // 400 steps at T = 1 (s = 0.4) + 900 at T = 1.5.
    assert!((1299..=1301).contains(&steps), "{steps}");
    let g = meta.goal;
    let gd = meta.goal_velocity;
    let ep = (0..DOF)
        .map(|d| (st.position()[d] - g[d]).abs().to_f64())
        .fold(0.0, f64::max);
    let ev = (0..DOF)
        .map(|d| (st.velocity()[d] - gd[d]).abs().to_f64())
        .fold(0.0, f64::max);
    eprintln!(
        "{} {formulation:?}: T change: max |Δq|/step {max_dq:.2e}, |Δq̇|/step {max_dv:.2e}, |q(T') - g| {ep:.2e}, |q̇(T') - ġ| {ev:.2e}",
        T::NAME
    );
    assert!(max_dv < 0.05, "velocity continuous: {max_dv}");
    assert!(ep < 1e-2, "{ep}");
    if formulation == Formulation::MovingGoal {
        assert!(ev < 5e-2, "{ev}");
    }
}

#[test]
fn duration_change_mid_run_continues_phase_f64() {
    duration_change::<f64>(Formulation::FixedGoal);
    duration_change::<f64>(Formulation::MovingGoal);
}

#[test]
fn duration_change_mid_run_continues_phase_f32() {
    duration_change::<f32>(Formulation::FixedGoal);
    duration_change::<f32>(Formulation::MovingGoal);
}

#[test]
fn goal_velocity_change_mid_run_is_reached() {
    let (dmp, meta, _) = fit::<f64>(Formulation::MovingGoal, &FINAL_VEL, 1.0);
    let new_gd = [1.0, -0.5, 0.0, 0.7, -1.0, 0.4, 0.3];
    let (_, around, st) = accel_jumps(&dmp, &meta, 300, 1000, |d, s| {
        d.set_goal_velocity(s, &new_gd).unwrap();
    });
    let ev = (0..DOF)
        .map(|d| (st.velocity()[d] - new_gd[d]).abs())
        .fold(0.0, f64::max);
    let ep = (0..DOF)
        .map(|d| (st.position()[d] - meta.goal[d]).abs())
        .fold(0.0, f64::max);
    eprintln!("ġ change: Δq̈/step {around:.3}, |q(T)-g| {ep:.2e}, |q̇(T)-ġ| {ev:.2e}");
    assert!(ev < 5e-2 && ep < 5e-3, "{ev} {ep}");
    assert!(around < 2.0, "{around}");
}

#[test]
fn explicit_amplitude_for_a_returning_dof() {
    // DoF 0 returns to its start (Δ = 0, bump only): the default amplitude is degenerate.
    let polys: Vec<Poly> = (0..DOF)
        .map(|d| {
            let mut p = Poly(vec![0.1 * d as f64]);
            p.add_scaled(&[0.0, 0.0, 0.0, 64.0, -192.0, 192.0, -64.0], 0.5);
            if d > 0 {
                p.add_scaled(&[0.0, 0.0, 0.0, 10.0, -15.0, 6.0], 1.0);
            }
            p
        })
        .collect();
    let samples = demo_samples(&polys, 1.0);
    let mut f = Fitter::<f64, DOF, NB>::new(DmpConfig::default(), 1.0).unwrap();
    for (t, q, qd, qdd) in &samples {
        f.feed(*t, q, qd, qdd).unwrap();
    }
    assert_eq!(
        f.finish().err(),
        Some(FitError::DegenerateAmplitude { dof: 0 })
    );
    let (dmp, meta) = f.finish_with(Amplitude::Explicit([1.0; DOF])).unwrap();
    let demo: Vec<[f64; DOF]> = samples.iter().map(|s| s.1).collect();
    let (q, _, _) = rollout(&dmp, &meta, 1000, Integrator::Rk4);
    let e = rms(&q, &demo);
    eprintln!("explicit amplitude: RMS {e:.2e}");
    assert!(e < 5e-3, "{e}");
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let cfg = DmpConfig::<f64>::default();
    assert_eq!(
        Fitter::<f64, 2, 5>::new(cfg, 0.0).err(),
        Some(FitError::NonPositiveDuration)
    );
    assert_eq!(
        Fitter::<f64, 2, 5>::new(cfg, -1.0).err(),
        Some(FitError::NonPositiveDuration)
    );
    assert_eq!(
        Fitter::<f64, 2, 5>::new(cfg, f64::NAN).err(),
        Some(FitError::NonFinite)
    );
    assert_eq!(
        Fitter::<f64, 2, 1>::new(cfg, 1.0).err(),
        Some(FitError::InvalidConfig)
    );
    let mut bad = cfg;
    bad.basis_overlap = 1.5;
    assert_eq!(
        Fitter::<f64, 2, 5>::new(bad, 1.0).err(),
        Some(FitError::InvalidConfig)
    );
    bad = cfg;
    bad.alpha_x = f64::NAN;
    assert_eq!(
        Dmp::<f64, 2, 5>::from_weights(bad, [[0.0; 2]; 5]).err(),
        Some(DmpError::InvalidConfig)
    );

    let mut f = Fitter::<f64, 2, 5>::new(cfg, 1.0).unwrap();
    assert_eq!(f.finish().err(), Some(FitError::TooFewSamples));
    f.feed(0.0, &[0.0, 0.0], &[0.0; 2], &[0.0; 2]).unwrap();
    assert_eq!(f.finish().err(), Some(FitError::TooFewSamples));
    assert_eq!(
        f.feed(0.1, &[f64::NAN, 0.0], &[0.0; 2], &[0.0; 2]),
        Err(FitError::NonFinite)
    );
    assert_eq!(
        f.feed(0.1, &[0.0, 0.0], &[f64::INFINITY, 0.0], &[0.0; 2]),
        Err(FitError::NonFinite)
    );
    assert_eq!(
        f.feed(0.0, &[0.0, 0.0], &[0.0; 2], &[0.0; 2]),
        Err(FitError::TimeNotIncreasing)
    );
    assert_eq!(
        f.feed(1.5, &[0.0, 0.0], &[0.0; 2], &[0.0; 2]),
        Err(FitError::OutsideDuration)
    );
    f.feed(0.5, &[0.5, 0.5], &[0.0; 2], &[0.0; 2]).unwrap();
    assert_eq!(f.finish().err(), Some(FitError::DurationMismatch));
    assert_eq!(f.samples(), 2);
    // Two samples at 0 and T leave the middle bases uncovered.
    let mut f = Fitter::<f64, 2, 25>::new(cfg, 1.0).unwrap();
    f.feed(0.0, &[0.0, 0.0], &[0.0; 2], &[0.0; 2]).unwrap();
    f.feed(1.0, &[1.0, 1.0], &[0.0; 2], &[0.0; 2]).unwrap();
    assert!(matches!(
        f.finish().err(),
        Some(FitError::UncoveredBasis { .. })
    ));
    // A DoF that does not move at all is fine (θ = 0), with any amplitude.
    let mut f = Fitter::<f64, 2, 5>::new(cfg, 1.0).unwrap();
    for i in 0..=100 {
        let s = i as f64 / 100.0;
        f.feed(s, &[s, 0.3], &[1.0, 0.0], &[0.0; 2]).unwrap();
    }
    let (dmp, meta) = f.finish().unwrap();
    assert!(dmp.weights().iter().all(|w| w[1] == 0.0));

    // Meta-parameters and stepping.
    let mut m = meta;
    m.duration_s = 0.0;
    assert_eq!(dmp.begin(&m).err(), Some(DmpError::NonPositiveDuration));
    m.duration_s = -2.0;
    assert_eq!(dmp.begin(&m).err(), Some(DmpError::NonPositiveDuration));
    m.duration_s = f64::INFINITY;
    assert_eq!(dmp.begin(&m).err(), Some(DmpError::NonFinite));
    m = meta;
    m.goal[0] = f64::NAN;
    assert_eq!(dmp.begin(&m).err(), Some(DmpError::NonFinite));
    m = meta;
    m.amplitude = Amplitude::Explicit([1.0, f64::NAN]);
    assert_eq!(dmp.begin(&m).err(), Some(DmpError::NonFinite));
    m = meta;
    m.goal_velocity[0] = 1.0;
    assert_eq!(
        dmp.begin(&m).err(),
        Some(DmpError::GoalVelocityNeedsMovingGoal)
    );
    let mut st = dmp.begin(&meta).unwrap();
    let snapshot = st;
    for dt in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        assert_eq!(
            dmp.step(&mut st, dt, Integrator::Rk4),
            Err(DmpError::NonPositiveStep)
        );
    }
    assert_eq!(
        dmp.set_goal(&mut st, &[f64::NAN, 0.0]),
        Err(DmpError::NonFinite)
    );
    assert_eq!(
        dmp.set_duration(&mut st, 0.0),
        Err(DmpError::NonPositiveDuration)
    );
    assert_eq!(
        dmp.set_goal_velocity(&mut st, &[1.0, 0.0]),
        Err(DmpError::GoalVelocityNeedsMovingGoal)
    );
    assert_eq!(
        dmp.set_amplitude(&mut st, Amplitude::Explicit([f64::NAN, 1.0])),
        Err(DmpError::NonFinite)
    );
    assert_eq!(st, snapshot, "rejected inputs leave the state unchanged");
    // A huge step diverges and is rejected without touching the state.
    let mut st = dmp.begin(&meta).unwrap();
    let snapshot = st;
    assert_eq!(
        dmp.step(&mut st, 1e300, Integrator::Rk4),
        Err(DmpError::Diverged)
    );
    assert_eq!(st, snapshot);
    assert_eq!(
        dmp.begin(&MetaParams::new([0.0; 2], [1.0; 2], 1e-300))
            .err(),
        Some(DmpError::NonPositiveDuration)
    );
}

#[test]
fn bases_follow_the_documented_rule() {
    let dmp = Dmp::<f64, 1, 5>::from_weights(DmpConfig::default(), [[0.0]; 5]).unwrap();
    let b = dmp.bases();
    let az = dmp.config().alpha_z;
    assert!((az - 100f64.ln()).abs() < 1e-12);
    for n in 0..5 {
        assert!((b.centres()[n] - (-az * n as f64 / 4.0).exp()).abs() < 1e-15);
        // Value 0.05 at the neighbour's centre.
        let m = if n < 4 { n + 1 } else { n - 1 };
        let d = b.centres()[n] - b.centres()[m];
        assert!(((-b.widths()[n] * d * d).exp() - 0.05).abs() < 1e-12);
    }
    let psi = b.psi(0.3);
    assert!((psi.iter().sum::<f64>() - 1.0).abs() < 1e-15);
    // The cut-off evaluation equals a direct evaluation of eq. 3/4.
    let w = [[0.3], [-1.0], [2.0], [0.5], [-0.7]];
    let dmp = Dmp::<f64, 1, 5>::from_weights(DmpConfig::default(), w).unwrap();
    for i in 0..=100 {
        let z = i as f64 / 100.0;
        let g = dmp.bases().gaussians(z);
        let direct = z * (0..5).map(|n| g[n] * w[n][0]).sum::<f64>() / g.iter().sum::<f64>();
        assert!((dmp.forcing(z)[0] - direct).abs() < 1e-13, "{z}");
    }
}

#[test]
fn documented_sizes() {
    use core::mem::size_of;
    use metaprim_core::dmp::DmpState;
    // The module docs state these sizes; keep them in sync.
    assert_eq!(size_of::<Dmp<f64, 7, 25>>(), 1856);
    assert_eq!(size_of::<DmpState<f64, 7>>(), 1120);
    assert_eq!(size_of::<Fitter<f64, 7, 25>>(), 3232);
}
