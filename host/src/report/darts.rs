//! Result files of `metaprim darts` (paper sec. 3.2, Fig. 9).
//!
//! - `curve.csv`: header `algo,run,rollout,target,cost,hit_field`, one row per game throw: the
//!   learning rollouts done before the game, the field aimed at and the field hit as codes (1..20,
//!   25 the bull, 0 a miss), the throw's cost `10 ||d − s|| + τ`.
//! - `summary.json`: `algo`, `robot`, `seed`, `parameters`, `initial_example`, and `runs`: per run
//!   `cost_first_100` / `cost_last_100` (mean game cost over the games in the first / last 100
//!   rollouts), `rollout_cost_first_100` / `rollout_cost_last_100` (mean cost of the learning
//!   rollouts themselves), `rollouts_until_all_fields` (the first game hitting every field, null if
//!   none) and `rollouts_until_all_within_10cm`, `error_m_first_100` / `error_m_last_100` (mean
//!   distance of a game throw from its field's centre, m: the cost without τ) and
//!   `games_all_within_10cm_last_100` (the share of the last 100 rollouts' games in which every
//!   throw landed within 10 cm: how *reliably* the robot hits, the Kuka's criterion); plus `mean`
//!   over runs of the costs, errors and share, the `median` of the two rollout counts, and
//!   `simulation_steps`.
//!
//! Nothing time-dependent goes into the files: the same seed gives byte-identical files.

use super::median_shots;
use crate::learn::darts::{DartRun, DartStudy};
use serde_json::{json, Value};
use std::fmt::Write as _;

/// The header of `curve.csv`.
pub const CURVE_HEADER: &str = "algo,run,rollout,target,cost,hit_field";

/// Renders the game throws as CSV text.
pub fn curve_csv(st: &DartStudy) -> String {
    let mut s = String::from(CURVE_HEADER);
    s.push('\n');
    let algo = st.spec.algo.as_str();
    for (r, run) in st.runs.iter().enumerate() {
        for t in &run.games {
            let _ = writeln!(
                s,
                "{algo},{r},{},{},{:e},{}",
                t.rollout,
                t.target.code(),
                t.cost,
                t.hit.code()
            );
        }
    }
    s
}

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

/// Per run: game cost first 100, last 100; rollout cost first 100, last 100; game throw error
/// first 100, last 100; share of the last 100's games with every throw within 10 cm.
fn windows(run: &DartRun, n: u64) -> [Option<f64>; 7] {
    let games = run.game_summaries();
    let lo = n.saturating_sub(100);
    let err = |keep: &dyn Fn(u64) -> bool| {
        mean(
            run.games
                .iter()
                .filter(|t| keep(t.rollout))
                .map(|t| t.error_m),
        )
    };
    [
        mean(games.iter().filter(|g| g.0 <= 100).map(|g| g.1)),
        mean(games.iter().filter(|g| g.0 >= lo).map(|g| g.1)),
        mean(run.rollout_costs.iter().take(100).copied()),
        mean(run.rollout_costs.iter().skip(lo as usize).copied()),
        err(&|r| r <= 100),
        err(&|r| r >= lo),
        mean(
            games
                .iter()
                .filter(|g| g.0 >= lo)
                .map(|g| if g.3 { 1.0 } else { 0.0 }),
        ),
    ]
}

/// The summary as JSON (fields: see the module docs).
pub fn summary_json(st: &DartStudy) -> Value {
    let sp = &st.spec;
    let w: Vec<[Option<f64>; 7]> = st.runs.iter().map(|r| windows(r, sp.rollouts)).collect();
    let all: Vec<Option<u64>> = st
        .runs
        .iter()
        .map(|r| r.rollouts_until_all_fields())
        .collect();
    let within: Vec<Option<u64>> = st
        .runs
        .iter()
        .map(|r| r.rollouts_until_all_within())
        .collect();
    let runs: Vec<Value> = st
        .runs
        .iter()
        .enumerate()
        .map(|(i, r)| {
            json!({
                "run": i,
                "cost_first_100": w[i][0],
                "cost_last_100": w[i][1],
                "rollout_cost_first_100": w[i][2],
                "rollout_cost_last_100": w[i][3],
                "rollouts_until_all_fields": all[i],
                "rollouts_until_all_within_10cm": within[i],
                "error_m_first_100": w[i][4],
                "error_m_last_100": w[i][5],
                "games_all_within_10cm_last_100": w[i][6],
                "simulation_steps": r.steps,
            })
        })
        .collect();
    let m = |k: usize| mean(w.iter().filter_map(|x| x[k]));
    json!({
        "algo": sp.algo.as_str(),
        "task": "darts",
        "robot": format!("{:?}", sp.robot).to_lowercase(),
        "seed": sp.seed,
        "parameters": {
            "runs": sp.runs,
            "rollouts": sp.rollouts,
            "eval_every": sp.eval_every,
            "crkr": format!("{:?}", sp.crkr),
            "rwr": format!("{:?}", sp.rwr),
        },
        "initial_example": {
            "state": st.initial.state,
            "meta": st.initial.meta,
            "cost": st.initial.cost,
        },
        "runs": runs,
        "mean": {
            "cost_first_100": m(0),
            "cost_last_100": m(1),
            "rollout_cost_first_100": m(2),
            "rollout_cost_last_100": m(3),
            "error_m_first_100": m(4),
            "error_m_last_100": m(5),
            "games_all_within_10cm_last_100": m(6),
        },
        "median": {
            "rollouts_until_all_fields": median_shots(&all),
            "rollouts_until_all_within_10cm": median_shots(&within),
        },
        "simulation_steps": st.runs.iter().map(|r| r.steps).sum::<u64>(),
    })
}

/// Writes `curve.csv` and `summary.json` into `dir` (created if missing).
pub fn write_study(dir: &std::path::Path, st: &DartStudy) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    std::fs::write(dir.join("curve.csv"), curve_csv(st))?;
    let text = serde_json::to_string_pretty(&summary_json(st)).map_err(std::io::Error::other)?;
    std::fs::write(dir.join("summary.json"), text + "\n")
}
