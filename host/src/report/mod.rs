//! Result files: learning curves as CSV ([`write_curve_csv`]), study summaries as JSON
//! ([`summary_json`]), and the paper's figures as PNG ([`plot`]).
//!
//! File formats (later tools rely on them):
//! - `curve.csv`: header `algo,run,shots,test_cost`, one row per evaluation point and run.
//! - `summary.json`: `algo`, `seed`, `test_seed`, `parameters`, `test_states` ([[distance, wind],
//!   ...]), `optimum_per_state`, `optimum_meta_per_state`, `optimum_mean`, `runs` (per run
//!   `run`, `initial_test_cost`, `final_test_cost`, `shots_to_5pct`, `shots_to_1pct`, the last two
//!   null if never reached) and `median` (of `final_test_cost`, `shots_to_5pct`, `shots_to_1pct`
//!   over runs; a shot count is null when the median run never reached it).
//!
//! Nothing time-dependent goes into the files: the same seed gives byte-identical files.

pub mod darts;
pub mod plot;
pub mod plot_darts;

use crate::learn::experiment::{shots_to_within, Study};
use serde_json::{json, Value};
use std::fmt::Write as _;

/// Renders the learning curves of studies as CSV text (`algo,run,shots,test_cost`).
pub fn curve_csv(studies: &[&Study]) -> String {
    let mut s = String::from("algo,run,shots,test_cost\n");
    for st in studies {
        for (r, c) in st.curves.iter().enumerate() {
            for p in c {
                let _ = writeln!(s, "{},{},{},{:e}", st.label, r, p.shots, p.test_cost);
            }
        }
    }
    s
}

/// Writes [`curve_csv`] to `path`.
pub fn write_curve_csv(path: &std::path::Path, studies: &[&Study]) -> std::io::Result<()> {
    std::fs::write(path, curve_csv(studies))
}

/// Median of values (mean of the two middle ones for an even count).
pub fn median(v: &[f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    Some(if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    })
}

/// Median of shot counts where `None` means "never" (ranked as infinite).
pub fn median_shots(v: &[Option<u64>]) -> Option<f64> {
    let x: Vec<f64> = v
        .iter()
        .map(|o| o.map_or(f64::INFINITY, |n| n as f64))
        .collect();
    median(&x).filter(|m| m.is_finite())
}

/// The summary of a study as JSON (see the module docs for the fields).
pub fn summary_json(st: &Study) -> Value {
    let opt = st.optimum.mean;
    let runs: Vec<Value> = st
        .curves
        .iter()
        .enumerate()
        .map(|(r, c)| {
            json!({
                "run": r,
                "initial_test_cost": c.first().map(|p| p.test_cost),
                "final_test_cost": c.last().map(|p| p.test_cost),
                "final_excess_over_optimum": c.last().map(|p| p.test_cost / opt - 1.0),
                "shots_to_5pct": shots_to_within(c, opt, 0.05),
                "shots_to_1pct": shots_to_within(c, opt, 0.01),
            })
        })
        .collect();
    let finals: Vec<f64> = st
        .curves
        .iter()
        .filter_map(|c| c.last().map(|p| p.test_cost))
        .collect();
    let s5: Vec<Option<u64>> = st
        .curves
        .iter()
        .map(|c| shots_to_within(c, opt, 0.05))
        .collect();
    let s1: Vec<Option<u64>> = st
        .curves
        .iter()
        .map(|c| shots_to_within(c, opt, 0.01))
        .collect();
    let sp = &st.spec;
    let c = &sp.crkr;
    json!({
        "algo": st.label,
        "task": "cannon",
        "seed": sp.seed,
        "test_seed": st.test_seed,
        "parameters": {
            "runs": sp.runs,
            "shots": sp.shots,
            "test_states": sp.test_states,
            "crkr": {
                "lambda": c.lambda,
                "bandwidths": c.bandwidths,
                "capacity": c.capacity,
                "eviction": format!("{:?}", c.eviction),
                "variance": format!("{:?}", c.variance),
                "prior": format!("{:?}", c.prior),
                "acceptance": format!("{:?}", c.acceptance),
                "exploration_scale": c.exploration_scale,
                "scalar": format!("{:?}", sp.scalar),
                "cross_validated": st.cv.as_ref().map(|(h, e)| json!({"bandwidths": h, "loo_error": e})),
            },
            "rwr": format!("{:?}", sp.rwr),
            "fd": format!("{:?}", sp.fd),
            "gpr": {"noise": sp.gp_noise, "teacher_shots": sp.teacher_shots},
        },
        "test_states": st.test.states,
        "optimum_per_state": st.optimum.cost,
        "optimum_meta_per_state": st.optimum.meta,
        "optimum_mean": opt,
        "runs": runs,
        "median": {
            "final_test_cost": median(&finals),
            "final_excess_over_optimum": median(&finals).map(|m| m / opt - 1.0),
            "shots_to_5pct": median_shots(&s5),
            "shots_to_1pct": median_shots(&s1),
        },
    })
}

/// Writes `curve.csv` and `summary.json` of one study into `dir` (created if missing).
pub fn write_study(dir: &std::path::Path, st: &Study) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    write_curve_csv(&dir.join("curve.csv"), &[st])?;
    let text = serde_json::to_string_pretty(&summary_json(st)).map_err(std::io::Error::other)?;
    std::fs::write(dir.join("summary.json"), text + "\n")
}

/// The progress bar of a long study on stderr: `total` steps of `unit` (shots, rollouts), with
/// their rate per second and an ETA; `msg` names the study.
pub fn progress_bar(total: u64, unit: &str, msg: String) -> Result<indicatif::ProgressBar, String> {
    use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
    let pb = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    pb.set_style(
        ProgressStyle::with_template(&format!(
            "{{msg}} {{elapsed_precise}} [{{bar:30}}] {{human_pos}}/{{human_len}} {unit} ({{per_sec}}, eta {{eta}})"
        ))
        .map_err(|e| e.to_string())?,
    );
    pb.set_message(msg);
    Ok(pb)
}
