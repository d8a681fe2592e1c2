//! The `metaprim` command line: one subcommand per job, each in its own module.

pub mod args;
pub mod cannon;
pub mod darts;
pub mod demo;
pub mod plot;
pub mod table_tennis;

use clap::{Parser, Subcommand};

pub mod bench;
pub mod bench_dmp;
pub mod bench_link;
pub mod bench_soak;
pub mod crkr;
pub mod link;
pub mod qemu;
pub mod resume;
pub mod study;
pub mod throw_game;
pub mod tune;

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
    /// Cost-regularized Kernel Regression tools (`crkr eval FILE.json`).
    Crkr(crkr::CrkrArgs),
    /// Speed benchmarks, printed as JSON (`bench crkr`, `bench dmp`, `bench link`).
    Bench(bench::BenchArgs),
    /// Boot the firmware image under QEMU (mps2-an386) and print the board's capabilities.
    Qemu(qemu::QemuArgs),
    /// Talk to a board over a link: handshake, capabilities, latency; or serve a simulated one.
    Link(link::LinkArgs),

    /// The toy-cannon benchmark (paper sec. 3.1, Fig. 4-6).
    Cannon(Box<cannon::CannonArgs>),
    /// Robot dart throwing, Around the Clock (paper sec. 3.2, Fig. 9).
    Darts(Box<darts::DartsArgs>),
    /// The ball-throwing game: strategy by policy iteration over CrKR (paper sec. 3.4, Fig. 17-20).
    ThrowGame(Box<throw_game::ThrowGameArgs>),
    /// Robot table tennis: 15 hitting meta-parameters over the 6-D ball state (paper sec. 3.3,
    /// Fig. 15).
    TableTennis(Box<table_tennis::TableTennisArgs>),
    /// Tune a learner on a task: seeded random search (or a grid) over its search space, every
    /// trial the task's study on the tuning seeds; writes trials.csv and tuned.json (issue 27).
    Tune(Box<tune::TuneArgs>),
    /// Plot learning curves of `cannon` or `darts` result directories.
    Plot(plot::PlotArgs),
    /// A short CrKR learning demo (README's main job).
    Demo(demo::DemoArgs),
}

/// Parses `argv` (program name first) the way the binary does: a resumable study's `--resume
/// DIR` alone becomes the command recorded in DIR ([`resume::resolve`]), then clap parses it
/// (its errors, `--help` and `--version` are clap's, as [`clap::Error::exit`] prints them).
pub fn parse(argv: Vec<std::ffi::OsString>) -> Result<Result<Cli, clap::Error>, String> {
    let argv = resume::resolve(argv).map_err(|e| e.to_string())?;
    Ok(Cli::try_parse_from(argv))
}

/// Runs a parsed command line; the error is printed by `main`, which exits with code 2.
pub fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Info => {
            println!("metaprim {}", env!("CARGO_PKG_VERSION"));
            Ok(())
        }
        Command::Crkr(a) => crkr::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Qemu(args) => qemu::run(args),
        Command::Link(args) => link::run(args),

        Command::Cannon(a) => cannon::run(&a),
        Command::Darts(a) => darts::run(&a),
        Command::ThrowGame(a) => throw_game::run(&a),
        Command::TableTennis(a) => table_tennis::run(&a),
        Command::Tune(a) => tune::run(&a),
        Command::Plot(a) => plot::run(&a),
        Command::Demo(a) => demo::run(&a),
    }
}
