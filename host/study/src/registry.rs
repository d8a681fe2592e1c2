//! The task registry (issue 22.2): one line per task, read by the command line (which learners
//! fit a task, which commands resume), by the Python package (its task names) and by the plot
//! dispatch (which task wrote a result directory, by its `curve.csv` header).
//!
//! It lives here, in the study crate, because every fact in a line is a study's: the curve's
//! header is the protocol's ([`crate::Evaluation::CURVE_HEADER`]), which learners a task's
//! protocol can drive is the protocol's, and the binary and the Python package both depend on
//! this crate (neither on the other).

use crate::Evaluation as _;
use metaprim_learners::Algo;
use std::path::Path;

/// One task of the registry.
#[derive(Clone, Copy, Debug)]
pub struct TaskEntry {
    /// Its name: the subcommand and the Python package's task name.
    pub name: &'static str,
    /// The header line of the `curve.csv` its study writes.
    pub curve_header: &'static str,
    /// Whether its studies checkpoint and `--resume`.
    pub resumable: bool,
    /// Whether learner `algo` fits the task, and if not why (the message names the reason).
    pub fits: fn(Algo) -> Result<(), &'static str>,
}

impl TaskEntry {
    /// [`TaskEntry::fits`] as a message for exit 2: `darts does not run --algo fd: ...`.
    pub fn check(&self, algo: Algo) -> Result<(), String> {
        (self.fits)(algo)
            .map_err(|why| format!("{} does not run --algo {}: {why}", self.name, algo.as_str()))
    }
}

/// The header of the throwing game's `curve.csv` (one row per throw of a game).
pub const THROW_GAME_CURVE_HEADER: &str = crate::throw_game::GameLog::CURVE_HEADER;

fn any(_: Algo) -> Result<(), &'static str> {
    Ok(())
}

fn darts(a: Algo) -> Result<(), &'static str> {
    match a {
        Algo::Crkr | Algo::Rwr | Algo::Creps | Algo::Ccmaes => Ok(()),
        Algo::Fd => Err("not enabled here (not a hard limit): one finite-difference gradient costs 51 perturbations x 25 states = 1 275 rollouts, more than the default study (--rollouts 1000), and FD has no darts defaults"),
        Algo::GprPrior | Algo::GprFinal => Err("not enabled here (not a hard limit): the GPR baselines reproduce the cannon's Fig. 5 (imitating a CrKR teacher) and have no darts defaults"),
    }
}

fn table_tennis(a: Algo) -> Result<(), &'static str> {
    match a {
        Algo::Crkr | Algo::Creps | Algo::Ccmaes => Ok(()),
        Algo::Rwr | Algo::Fd => Err("their RBF policy is a grid over a 2-D state, and the ball's state is 6-D"),
        Algo::GprPrior | Algo::GprFinal => Err("not enabled here (not a hard limit): the GPR baselines reproduce the cannon's Fig. 5 (imitating a CrKR teacher) and have no table-tennis defaults"),
    }
}

fn throw_game(a: Algo) -> Result<(), &'static str> {
    match a {
        Algo::Crkr => Ok(()),
        _ => Err("the game's strategy level weighs each behaviour by CrKR's predictive variance (the transition integral over N(mean, variance), paper sec. 3.4), which this learner does not give"),
    }
}

/// Every task, in the order the docs list them.
pub const TASKS: [TaskEntry; 4] = [
    TaskEntry {
        name: "cannon",
        curve_header: crate::cannon::CannonEval::CURVE_HEADER,
        resumable: true,
        fits: any,
    },
    TaskEntry {
        name: "darts",
        curve_header: crate::darts::DartGame::CURVE_HEADER,
        resumable: true,
        fits: darts,
    },
    TaskEntry {
        name: "table-tennis",
        curve_header: crate::table_tennis::TtEval::CURVE_HEADER,
        resumable: true,
        fits: table_tennis,
    },
    TaskEntry {
        name: "throw-game",
        curve_header: THROW_GAME_CURVE_HEADER,
        resumable: true,
        fits: throw_game,
    },
];

/// Whether learner `algo` fits the task `name` ([`TaskEntry::check`]; a name no task has fits
/// nothing).
pub fn check(name: &str, algo: Algo) -> Result<(), String> {
    task(name).map_or_else(|| Err(format!("no task {name:?}")), |t| t.check(algo))
}

/// The task named `name`.
pub fn task(name: &str) -> Option<&'static TaskEntry> {
    TASKS.iter().find(|t| t.name == name)
}

/// The task names, for messages: `cannon, darts, table-tennis or throw-game`.
pub fn names() -> String {
    let n: Vec<&str> = TASKS.iter().map(|t| t.name).collect();
    match n.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        _ => n.join(""),
    }
}

/// Largest first line of a `curve.csv` read to recognise it.
const MAX_HEADER_BYTES: u64 = 4096;

/// The task whose study wrote the result directory `dir`, by the header of its `curve.csv`
/// (`None`: no such file, or a header no task writes).
pub fn of_dir(dir: &Path) -> Option<&'static TaskEntry> {
    use std::io::{BufRead as _, Read as _};
    let f = std::fs::File::open(dir.join("curve.csv")).ok()?;
    let mut line = String::new();
    std::io::BufReader::new(f.take(MAX_HEADER_BYTES))
        .read_line(&mut line)
        .ok()?;
    let h = line.trim();
    TASKS.iter().find(|t| t.curve_header == h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_headers_are_unique_and_every_task_fits_crkr() {
        for (i, a) in TASKS.iter().enumerate() {
            for b in &TASKS[i + 1..] {
                assert_ne!(a.name, b.name);
                assert_ne!(a.curve_header, b.curve_header);
            }
            assert!(a.check(Algo::Crkr).is_ok(), "{}", a.name);
        }
        assert_eq!(names(), "cannon, darts, table-tennis or throw-game");
        let m = task("table-tennis").unwrap().check(Algo::Rwr).unwrap_err();
        assert!(
            m.starts_with("table-tennis does not run --algo rwr: "),
            "{m}"
        );
    }
}
