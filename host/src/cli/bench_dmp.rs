//! `metaprim bench dmp`: times DMP stepping at 1 kHz (dt = 1 ms, one phase for all DoF) and
//! prints `{"dof":D,"bases":B,"integrator":"rk4","ns_per_step":x}`.
//!
//! The DMP is `metaprim_core::dmp::Dmp<f64, DOF, NB>`, fitted to a synthetic 1 s
//! minimum-jerk-plus-bump demonstration; DOF (1..=7) and NB (10, 25 or 50) are dispatched to the
//! const generics, nothing is runtime-sized. The timed loop repeats 1 s movements (a new
//! [`Dmp::begin`] every 1000 steps, included in the time) after a 1000-step warm-up; it runs
//! 5 times with `--steps` steps each and reports the fastest run's mean time per step.

use clap::{Args, ValueEnum};
use metaprim_core::dmp::{Dmp, DmpConfig, Fitter, Formulation, Integrator};
use std::hint::black_box;
use std::time::Instant;

/// Which integrator to time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum BenchIntegrator {
    /// Explicit Euler.
    Euler,
    /// Classical RK4.
    Rk4,
}

/// Arguments of `bench dmp`.
#[derive(Args, Debug, Clone)]
pub struct BenchDmpArgs {
    /// Degrees of freedom (1..=7).
    #[arg(long, default_value_t = 7)]
    pub dof: usize,
    /// Basis functions per DoF (10, 25 or 50).
    #[arg(long, default_value_t = 25)]
    pub bases: usize,
    /// Integrator.
    #[arg(long, value_enum, default_value_t = BenchIntegrator::Rk4)]
    pub integrator: BenchIntegrator,
    /// Number of timed steps per run, 1 to 10 000 000 (5 runs; the fastest is reported).
    #[arg(long, default_value_t = 100_000)]
    pub steps: usize,
}

/// Most `--steps` (5 runs of them: about a minute at 7 DoF x 25 bases).
pub const MAX_STEPS: usize = 10_000_000;

const DT_S: f64 = 1e-3;
const STEPS_PER_MOVEMENT: usize = 1000;
/// The timed loop runs this many times; the fastest run is reported (the machine is shared, so
/// the minimum is the estimate least disturbed by other processes).
const REPEATS: usize = 5;

/// Runs the benchmark and prints one JSON line. Errors: unsupported dof/bases, zero steps.
pub fn run(args: &BenchDmpArgs) -> Result<(), String> {
    if !(1..=MAX_STEPS).contains(&args.steps) {
        return Err(format!(
            "--steps must be between 1 and {MAX_STEPS}, got {}",
            args.steps
        ));
    }
    let integ = match args.integrator {
        BenchIntegrator::Euler => Integrator::Euler,
        BenchIntegrator::Rk4 => Integrator::Rk4,
    };
    macro_rules! by_bases {
        ($dof:literal) => {
            match args.bases {
                10 => time::<$dof, 10>(integ, args.steps),
                25 => time::<$dof, 25>(integ, args.steps),
                50 => time::<$dof, 50>(integ, args.steps),
                b => Err(format!("--bases {b} is not supported (use 10, 25 or 50)")),
            }
        };
    }
    let ns = match args.dof {
        1 => by_bases!(1),
        2 => by_bases!(2),
        3 => by_bases!(3),
        4 => by_bases!(4),
        5 => by_bases!(5),
        6 => by_bases!(6),
        7 => by_bases!(7),
        d => Err(format!("--dof {d} is not supported (use 1..=7)")),
    }?;
    let name = match args.integrator {
        BenchIntegrator::Euler => "euler",
        BenchIntegrator::Rk4 => "rk4",
    };
    let out = serde_json::json!({
        "dof": args.dof,
        "bases": args.bases,
        "integrator": name,
        "ns_per_step": ns,
    });
    println!("{out}");
    Ok(())
}

/// Fits a DMP to a synthetic demonstration and returns the mean wall time per step in ns.
fn time<const DOF: usize, const NB: usize>(integ: Integrator, steps: usize) -> Result<f64, String> {
    let (dmp, meta) = fitted::<DOF, NB>()?;
    let err = |e: metaprim_core::dmp::DmpError| e.to_string();
    let mut st = dmp.begin(&meta).map_err(err)?;
    for _ in 0..STEPS_PER_MOVEMENT {
        dmp.step(&mut st, DT_S, integ).map_err(err)?;
    }
    let mut best = f64::INFINITY;
    for _ in 0..REPEATS {
        let mut st = dmp.begin(&meta).map_err(err)?;
        let mut k = 0usize;
        let t0 = Instant::now();
        for _ in 0..steps {
            if k == STEPS_PER_MOVEMENT {
                st = dmp.begin(black_box(&meta)).map_err(err)?;
                k = 0;
            }
            dmp.step(&mut st, black_box(DT_S), integ).map_err(err)?;
            black_box(st.acceleration());
            k += 1;
        }
        let elapsed = t0.elapsed();
        black_box(st.position());
        best = best.min(elapsed.as_nanos() as f64 / steps as f64);
    }
    Ok(best)
}

/// A DMP fitted to a 1 s minimum-jerk-plus-bump demonstration sampled at 1 kHz.
fn fitted<const DOF: usize, const NB: usize>(
) -> Result<(Dmp<f64, DOF, NB>, metaprim_core::dmp::MetaParams<f64, DOF>), String> {
    let mut f = Fitter::<f64, DOF, NB>::new(DmpConfig::new(Formulation::FixedGoal), 1.0)
        .map_err(|e| e.to_string())?;
    for i in 0..=STEPS_PER_MOVEMENT {
        let t = i as f64 * DT_S;
        let mut q = [0.0; DOF];
        let mut qd = [0.0; DOF];
        let mut qdd = [0.0; DOF];
        for d in 0..DOF {
            let delta = 0.5 + 0.1 * d as f64;
            let bump = 0.2 - 0.05 * d as f64;
            // min jerk 10t³ − 15t⁴ + 6t⁵ and bump 64 t³(1−t)³ (T = 1 s).
            q[d] = delta * (10.0 * t.powi(3) - 15.0 * t.powi(4) + 6.0 * t.powi(5))
                + bump * 64.0 * (t.powi(3) - 3.0 * t.powi(4) + 3.0 * t.powi(5) - t.powi(6));
            qd[d] = delta * (30.0 * t.powi(2) - 60.0 * t.powi(3) + 30.0 * t.powi(4))
                + bump
                    * 64.0
                    * (3.0 * t.powi(2) - 12.0 * t.powi(3) + 15.0 * t.powi(4) - 6.0 * t.powi(5));
            qdd[d] = delta * (60.0 * t - 180.0 * t.powi(2) + 120.0 * t.powi(3))
                + bump * 64.0 * (6.0 * t - 36.0 * t.powi(2) + 60.0 * t.powi(3) - 30.0 * t.powi(4));
        }
        f.feed(t, &q, &qd, &qdd).map_err(|e| e.to_string())?;
    }
    f.finish().map_err(|e| e.to_string())
}
