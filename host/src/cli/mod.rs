//! The `metaprim` command line: one subcommand per job, each in its own module.

pub mod bench_dmp;

use clap::{Parser, Subcommand};

/// metaprim: learn the meta-parameters of movement primitives with Cost-regularized Kernel
/// Regression (Kober et al. 2012).
#[derive(Parser, Debug)]
#[command(name = "metaprim", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Print the version and the core's scalar types.
    Info,
    /// Time DMP stepping (temporary wiring of `bench dmp`; see `bench_dmp`).
    BenchDmp(bench_dmp::BenchDmpArgs),
}

/// Runs a parsed command line; the error is printed by `main`, which exits with code 2.
pub fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Info => {
            println!("metaprim {}", env!("CARGO_PKG_VERSION"));
            Ok(())
        }
        Command::BenchDmp(a) => bench_dmp::run(&a),
    }
}
