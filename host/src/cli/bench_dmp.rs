//! `metaprim bench dmp`: placeholder until the DMP bench lands (owned by the dmp work).

use clap::{Args, ValueEnum};

/// Fixed-step integrator to time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Integrator {
    /// Explicit Euler.
    Euler,
    /// Classic fourth-order Runge–Kutta.
    Rk4,
}

/// `metaprim bench dmp` arguments.
#[derive(Args, Debug)]
pub struct BenchDmpArgs {
    /// Degrees of freedom.
    #[arg(long, default_value_t = 7)]
    pub dof: usize,
    /// Basis functions per degree of freedom.
    #[arg(long, default_value_t = 25)]
    pub bases: usize,
    /// Integrator.
    #[arg(long, value_enum, default_value_t = Integrator::Rk4)]
    pub integrator: Integrator,
    /// Steps to time (1 kHz).
    #[arg(long, default_value_t = 100_000)]
    pub steps: usize,
}

/// Runs the DMP bench (not built yet).
pub fn run(args: BenchDmpArgs) -> Result<(), String> {
    let _ = args;
    Err("bench dmp: not built yet".into())
}
