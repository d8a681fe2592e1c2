//! The tuning objective of each task's protocol (`metaprim tune`, issue 27.2): the area under
//! a study's learning curve, read back from its result files, lower is better.
//!
//! Each protocol has its own function beside its evaluation ([`crate::cannon::objective`],
//! [`crate::darts::objective`], [`crate::table_tennis::objective`]; the throwing game's,
//! [`throw_game_objective`], is here while that game moves onto the runner), each the mean
//! over the run (and the runs) of the figure the task is judged by: the cannon's test cost
//! over the optimum (the area under its curve against shots, over the shots: its evaluation
//! points are log-spaced), the darts' game cost, table tennis' miss rate (both the mean over
//! their evenly spaced evaluations), the throwing game's lost points per game. The area
//! rewards learning fast as well as ending well; it is taken from the files a study writes, so
//! a tuning trial is exactly the study a user could run and read.

use std::fmt;

/// Why an objective could not be read from a study's files.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum ObjectiveError {
    /// A file lacks a column or field the objective needs (`what` names it).
    Missing {
        /// The file and the column or field.
        what: String,
    },
    /// A value in the file is not a finite number.
    NotANumber {
        /// The file and the column or field.
        what: String,
        /// The text found.
        text: String,
    },
    /// The curve has no evaluation.
    Empty,
    /// No objective is defined for this task.
    UnknownTask(String),
}

impl fmt::Display for ObjectiveError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Missing { what } => write!(f, "the study's files lack {what}"),
            Self::NotANumber { what, text } => {
                write!(f, "{what}: {text:?} is not a finite number")
            }
            Self::Empty => f.write_str("the study's curve has no evaluation"),
            Self::UnknownTask(t) => write!(f, "no tuning objective is defined for the task {t}"),
        }
    }
}

impl std::error::Error for ObjectiveError {}

/// The values of `column` of a CSV text with a header line (`file` names it in errors); the
/// result files hold no quoted cells.
pub fn csv_column(text: &str, file: &str, column: &str) -> Result<Vec<f64>, ObjectiveError> {
    let mut lines = text.lines();
    let what = || format!("{file} column {column}");
    let i = lines
        .next()
        .and_then(|h| h.split(',').position(|c| c == column))
        .ok_or_else(|| ObjectiveError::Missing { what: what() })?;
    lines
        .filter(|l| !l.is_empty())
        .map(|l| {
            let cell = l.split(',').nth(i).unwrap_or("");
            cell.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| ObjectiveError::NotANumber {
                    what: what(),
                    text: cell.to_string(),
                })
        })
        .collect()
}

/// The mean of `v` (an error if empty).
pub fn mean(v: &[f64]) -> Result<f64, ObjectiveError> {
    if v.is_empty() {
        return Err(ObjectiveError::Empty);
    }
    Ok(v.iter().sum::<f64>() / v.len() as f64)
}

/// A number field of `summary.json`.
pub fn summary_number(summary: &serde_json::Value, field: &str) -> Result<f64, ObjectiveError> {
    summary
        .get(field)
        .and_then(serde_json::Value::as_f64)
        .filter(|x| x.is_finite())
        .ok_or_else(|| ObjectiveError::Missing {
            what: format!("summary.json field {field}"),
        })
}

/// What an objective reads: a study's result files by name (`curve.csv`, `summary.json`,
/// `games.csv`, ...), each as text.
pub type Files<'a> = &'a dyn Fn(&str) -> Option<String>;

/// The throwing game's objective: the mean over games (and runs) of the points lost, 10 −
/// `final_score` from `games.csv` (a won game loses 0, a bust, worth −10, loses 20; a game
/// stopped at the throw cap loses what it had left).
pub fn throw_game_objective(files: Files<'_>) -> Result<f64, ObjectiveError> {
    let games = files("games.csv").ok_or_else(|| ObjectiveError::Missing {
        what: "games.csv".into(),
    })?;
    let scores = csv_column(&games, "games.csv", "final_score")?;
    mean(&scores.iter().map(|s| 10.0 - s).collect::<Vec<_>>())
}

/// The objective of the task named `task` (its command's name), from a finished study's files.
pub fn objective(task: &str, files: Files<'_>) -> Result<f64, ObjectiveError> {
    let need = |name: &str| {
        files(name).ok_or_else(|| ObjectiveError::Missing {
            what: name.to_string(),
        })
    };
    let summary = || -> Result<serde_json::Value, ObjectiveError> {
        serde_json::from_str(&need("summary.json")?).map_err(|_| ObjectiveError::Missing {
            what: "summary.json (not JSON)".into(),
        })
    };
    match task {
        "cannon" => crate::cannon::objective(&need("curve.csv")?, &summary()?),
        "darts" => crate::darts::objective(&need("curve.csv")?),
        "table-tennis" => crate::table_tennis::objective(&need("curve.csv")?),
        "throw-game" => throw_game_objective(files),
        t => Err(ObjectiveError::UnknownTask(t.to_string())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_and_errors() {
        let t = "a,b\n1,2\n3,4e-1\n";
        assert_eq!(csv_column(t, "f", "b").unwrap(), vec![2.0, 0.4]);
        assert!(matches!(
            csv_column(t, "f", "c"),
            Err(ObjectiveError::Missing { .. })
        ));
        assert!(matches!(
            csv_column("a\nx\n", "f", "a"),
            Err(ObjectiveError::NotANumber { .. })
        ));
        assert_eq!(mean(&[]), Err(ObjectiveError::Empty));
        let games = |n: &str| {
            (n == "games.csv").then(|| "run,game,final_score\n0,0,10\n0,1,-10\n".to_string())
        };
        assert_eq!(throw_game_objective(&games).unwrap(), 10.0);
        assert!(objective("cannon", &games).is_err());
        assert!(matches!(
            objective("chess", &games),
            Err(ObjectiveError::UnknownTask(_))
        ));
    }
}
