//! `metaprim cannon`: the toy-cannon benchmark of paper sec. 3.1 (Fig. 4, 5, 6).
//!
//! `metaprim cannon --algo crkr|rwr|fd|gpr-prior|gpr-final|creps --runs R --shots N --seed S
//! [--lambda L] [--capacity C] [--eviction POLICY] [--scalar f64|f32]
//! [--bandwidths-from samples|optimum] [--buffer bounded|paper] [--out DIR]`
//!
//! Behaviour:
//! - R independent runs of N shots each (GPR: N demonstrations), in parallel over the cores
//!   (rayon; `--threads` to limit). Each run draws its learning states and its learner's noise
//!   from its own seed stream, the 25 test states from a stream no run learns from, so the same
//!   `--seed` gives byte-identical files whatever the thread count.
//! - Writes `DIR/curve.csv` (`algo,run,shots,test_cost`, the mean policy's mean cost on the test
//!   set at ~20 log-spaced shot counts per decade and at N) and `DIR/summary.json` (test states,
//!   per-state physical optimum, `optimum_mean`, per run `final_test_cost`, `shots_to_5pct`,
//!   `shots_to_1pct`, and their `median`; formats: [`crate::report`]) and `DIR/impact.csv`
//!   (`algo,run,shots,sq_impact_error`: the mean policy's mean squared impact error on the test
//!   set at the same points, for Fig. 4's squared-error panel). Prints one line with the
//!   medians and one with the wall time and shots per second; a progress bar (stderr) shows
//!   shots done and shots per second.
//! - `--lambda-sweep` runs CrKR for λ ∈ {0.25, 0.5, 1, 2} into `DIR/lambda-<λ>/` and writes the
//!   combined curve and a summary (all runs, `median` keyed by `crkr-lambda-<λ>`) into `DIR`
//!   (Fig. 6).
//! - Bad options: a message and exit code 2 (checked before anything runs); so is an option that
//!   does not apply to the chosen learner (`--rwr-beta` with `--algo crkr`, say).
//!
//! Defaults and why (measured on the cannon, BENCHMARKS.md "Toy cannon (issue 3)"):
//! - `--runs 10 --shots 20000`: the paper's study size and its CrKR horizon.
//! - CrKR: `--lambda 0.5` (the paper's); bandwidths from the learner's own samples
//!   (`--bandwidths-from samples`, issue 13): each run starts at 0.3, 0.3 and after a pilot of
//!   200 shots (counted in its budget), and again at 400, 800, ..., picks its widths by
//!   leave-one-out on the samples its buffer holds
//!   ([`metaprim_learners::crkr::CrkrLearner::with_pilot`]). `--bandwidths-from optimum` is
//!   the earlier default, kept for comparison: cross-validation before the runs against the
//!   per-state physical optimum, an oracle (it picks (0.5, 1.2), where a hand choice of 0.3,
//!   0.3 needed over 10 000 shots to 5 % and CV took 3548, 2 runs). With `--via` the board
//!   runs the same schedule (the core's `crkr::widths`, protocol 4), at most at its schedule
//!   capacity (112); for the GPR learners the default stays the oracle; `--bandwidths` fixes
//!   them;
//!   `--capacity 100 --eviction cell:0.5 --exploration-scale 3,3`
//!   (a small buffer turns over fast, cells keep every region covered, a wide search finds
//!   better shots sooner; see [`metaprim_learners::crkr`]); `--prior initial` (the initial example is
//!   the prior mean, so all learners start from the same policy, as in the paper);
//!   `--accept in-range` (the paper's rule); `--variance text`.
//! - RWR: window of the last 400 shots, update every 20, σ₀ = 1 m/s decaying 0.1 % per update to
//!   0.3 m/s, β = 20 (tuned by hand on 2-run x 50 000-shot sweeps, BENCHMARKS.md: the earlier
//!   0.5 % decay to 0.05 m/s froze the policy at +126 %); `--rwr-set buffer` regresses on a
//!   CrKR-like buffer (`--capacity`, local k-nearest eviction at bandwidths 0.3) instead.
//! - FD: α = 20, ε = 0.1 m/s, step norm ≤ 5 (51 perturbations x 25 states per gradient; tuned
//!   on 2-run x 500 000-shot sweeps, see [`metaprim_learners::fd::FdConfig`]).
//! - GPR: noise 0.1; `gpr-final`'s teacher is a 10 000-shot CrKR run; N is capped at 4000
//!   (a dense refit at every evaluation point).
//! - C-REPS: ε 2, window 100, an update every 25 shots (BOLeRo's defaults), quadratic state
//!   features, σ₀ = 1 m/s like RWR's (see [`metaprim_learners::creps`]).
//! - `--buffer paper`: CrKR keeps every accepted sample (capacity = N + 1, at most 4096, so
//!   N ≤ 4095), as the paper does; the curve is labelled `crkr-paper-buffer`.
//!
//! With `--via loopback|serial:PATH[@BAUD]|tcp:HOST:PORT|qemu` the CrKR policy lives on a board
//! behind a link ([`metaprim_learners::remote`]): the board computes in f32, so the files equal those
//! of `--scalar f32` with the same seed, also with `--link-faults RATE`. A loopback board per run
//! keeps the runs parallel; a port, a socket or QEMU is one board that the runs take in turn.

use super::args::{
    key_with_settings, resolve_learner, study_key, BoardArgs, CheckpointArgs, LearnerArgs,
    SettingsArgs, StudyArgs,
};
use super::study::{run_and_write, Checkpointing, Learners};
use clap::Args;
use metaprim_learners::{Algo, LearnError};
use metaprim_study::cannon::{impact_csv, CannonEval};
use metaprim_study::checkpoint;
use metaprim_study::files as report;
use metaprim_study::{StudyRecord, StudySpec};
use metaprim_tasks::cannon::{Cannon, TEST_STATES};
use std::path::PathBuf;

/// Largest `--test-states`: each is evaluated at every evaluation point of every run.
pub const MAX_TEST_STATES: usize = 10_000;

/// Largest `--shots`.
pub const MAX_SHOTS: u64 = 100_000_000;

/// Options of `metaprim cannon`.
#[derive(Args, Debug, Clone)]
pub struct CannonArgs {
    /// Runs, seed, threads.
    #[command(flatten)]
    pub study: StudyArgs,
    /// Shots per run (GPR: demonstrations).
    #[arg(long, default_value_t = 20_000)]
    pub shots: u64,
    /// The learner and its options.
    #[command(flatten)]
    pub learner: LearnerArgs,
    /// A settings file for the learner (`--settings`, `--allow-seed-overlap`).
    #[command(flatten)]
    pub settings: SettingsArgs,
    /// The board link.
    #[command(flatten)]
    pub board: BoardArgs,
    /// Output directory.
    #[arg(long, default_value = "cannon-out")]
    pub out: PathBuf,
    /// Run CrKR at λ ∈ {0.25, 0.5, 1, 2} (Fig. 6) instead of one study.
    #[arg(long)]
    pub lambda_sweep: bool,
    /// Number of test states.
    #[arg(long, default_value_t = TEST_STATES)]
    pub test_states: usize,
    /// Checkpoints (`--checkpoint-secs`, `--resume`).
    #[command(flatten)]
    pub checkpoint: CheckpointArgs,
}

/// The options a checkpoint of this command must match ([`study_key`]).
fn key(a: &CannonArgs) -> String {
    study_key("cannon", a, |k| {
        (&mut k.out, &mut k.study, &mut k.checkpoint)
    })
}

pub use metaprim_study::cannon::learner_defaults;

/// Validates the options and turns them into a study spec.
pub fn spec_from_args(a: &CannonArgs) -> Result<StudySpec, String> {
    a.study.check()?;
    if !(1..=MAX_SHOTS).contains(&a.shots) {
        return Err(format!(
            "--shots must be between 1 and {MAX_SHOTS}, got {}",
            a.shots
        ));
    }
    if !(1..=MAX_TEST_STATES).contains(&a.test_states) {
        return Err(format!(
            "--test-states must be between 1 and {MAX_TEST_STATES}, got {}",
            a.test_states
        ));
    }
    let mut r = resolve_learner(
        &a.learner,
        &a.settings,
        a.study.seed,
        learner_defaults(),
        2,
        2,
    )?;
    r.settle_bandwidths(true)?;
    let paper_buffer = r.apply_buffer(a.shots, 1)?;
    a.board.check(&mut r.spec, r.merged.crkr.scalar.is_some())?;
    if a.board.via.is_some() {
        r.set_by_flag("scalar");
    }
    let learner = r.spec.clone();
    if matches!(learner.algo, Algo::GprPrior | Algo::GprFinal) && a.shots > 4000 {
        return Err("GPR refits a dense GP at every evaluation: use --shots <= 4000".into());
    }
    if a.lambda_sweep && learner.algo != Algo::Crkr {
        return Err("--lambda-sweep runs CrKR: use it with --algo crkr".into());
    }
    if a.lambda_sweep && r.flag_given("--lambda") {
        return Err("--lambda-sweep sets λ itself: drop --lambda".into());
    }
    Ok(StudySpec {
        runs: a.study.runs,
        episodes: a.shots,
        seed: a.study.seed,
        label: paper_buffer.then(|| format!("{}-paper-buffer", learner.label())),
        settings: r.settings(),
        learner,
    })
}

fn report_line(st: &StudyRecord<CannonEval>, s: &serde_json::Value, secs: f64) {
    let m = &s["median"];
    println!(
        "{}: optimum_mean {:.6}  median final {:.6} ({:+.2}% over optimum)  median shots to 5% {}  to 1% {}",
        st.label,
        s["optimum_mean"].as_f64().unwrap_or(f64::NAN),
        m["final_test_cost"].as_f64().unwrap_or(f64::NAN),
        100.0 * m["final_excess_over_optimum"].as_f64().unwrap_or(f64::NAN),
        m["shots_to_5pct"],
        m["shots_to_1pct"],
    );
    let shots = st.spec.runs as f64 * st.spec.episodes as f64;
    eprintln!(
        "{}: {} runs x {} shots in {:.2} s wall ({:.0} shots/s)",
        st.label,
        st.spec.runs,
        st.spec.episodes,
        secs,
        shots / secs
    );
}

/// Runs `metaprim cannon`.
pub fn run(a: &CannonArgs) -> Result<(), String> {
    let spec = spec_from_args(a)?;
    let ck = Checkpointing::new(&a.checkpoint, key_with_settings(key(a), &spec))?;
    a.settings.check_outside(ck.out(&a.out))?;
    let (seed, n) = (spec.seed, a.test_states);
    let make_task = move |_: u64| -> Result<Cannon, LearnError> { Ok(Cannon::for_study(seed, n)) };
    if !a.lambda_sweep {
        // Where the files go: `--resume DIR` finishes DIR, else `--out`.
        let dir = ck.out(&a.out).to_path_buf();
        let (st, s, secs) =
            run_and_write(&spec, &a.board, (&a.study, ck), &make_task, "shots", &a.out)?;
        let p = dir.join("impact.csv");
        report::write_atomic(&p, &impact_csv(&st)).map_err(|e| format!("{}: {e}", p.display()))?;
        report_line(&st, &s, secs);
        return Ok(());
    }
    lambda_sweep(a, &spec, &make_task, &ck)
}

/// Fig. 6: CrKR at λ ∈ {0.25, 0.5, 1, 2} into `DIR/lambda-<λ>/`, and the combined curve and
/// summary (all runs, `median` keyed by `crkr-lambda-<λ>`) into `DIR`.
///
/// `DIR` is locked for the whole sweep ([`report::prepare_out`]); the sweep is built in
/// `DIR/.staging` and moved into `DIR` file by file at the end ([`report::StagedDir`]), so its
/// checkpoint (the four studies' runs) and partial `summary.json` live beside `DIR`, in
/// `.NAME.checkpoint/` ([`sweep_checkpoint_dir`]), removed when the sweep is complete.
fn lambda_sweep(
    a: &CannonArgs,
    spec: &StudySpec,
    make_task: &(dyn Fn(u64) -> Result<Cannon, LearnError> + Sync),
    ck: &Checkpointing,
) -> Result<(), String> {
    if ck.disabled {
        return Err("--no-checkpoint does not apply to --lambda-sweep (the sweep is always checkpointed beside --out)".into());
    }
    let out = ck.out(&a.out);
    let ck_dir = sweep_checkpoint_dir(out)?;
    // Checked and locked before anything runs; built in a staging directory and moved into
    // place at the end, so an interrupted sweep never leaves a mix of λ directories from two
    // runs at --out.
    let _lock = report::prepare_out(out, a.study.force, ck.resume.is_some())?;
    if ck.resume.is_none() {
        if !a.study.force && ck_dir.join(checkpoint::FILE).exists() {
            return Err(format!(
                "--out {}: an interrupted sweep's checkpoint is in {}: pass --resume {} to finish it, or --force to start over",
                out.display(),
                ck_dir.display(),
                out.display()
            ));
        }
        std::fs::create_dir_all(&ck_dir).map_err(|e| format!("{}: {e}", ck_dir.display()))?;
    }
    let lambdas = [0.25, 0.5, 1.0, 2.0];
    let learners = Learners::new(spec, &a.board, make_task)?;
    let ckp = ck.open::<CannonEval>(&ck_dir, out, &[spec.runs; 4])?;
    let staged = report::StagedDir::new(out)?;
    let dir = staged.path().to_path_buf();
    let task = make_task(0).map_err(|e| e.to_string())?;
    let studies = super::args::with_threads(learners.threads(a.study.threads), || {
        let mut studies = Vec::new();
        for (i, lambda) in lambdas.into_iter().enumerate() {
            let mut s = spec.clone();
            s.learner.crkr.lambda = lambda;
            s.label = Some(format!("crkr-lambda-{lambda}"));
            // Set by --lambda-sweep.
            s.settings.0.insert(
                "lambda".into(),
                metaprim_learners::options::Setting {
                    value: lambda.into(),
                    source: metaprim_learners::options::Source::Flag,
                },
            );
            let (st, secs) = learners.run_checkpointed(&s, make_task, "shots", &ckp, i)?;
            report::write_study(&dir.join(format!("lambda-{lambda}")), &task, &st)?;
            report_line(&st, &report::study_summary(&task, &st), secs);
            studies.push(st);
        }
        Ok::<_, String>(studies)
    })??;
    let refs: Vec<_> = studies.iter().collect();
    report::write_curves(&dir.join("curve.csv"), &refs)?;
    let all: Vec<_> = studies
        .iter()
        .map(|st| report::study_summary(&task, st))
        .collect();
    let first = &all[0];
    // The contract's fields at the top level too: `runs` of every λ (each row names its `algo`
    // and `lambda`) and `median` keyed by the `algo` label.
    let mut runs = Vec::new();
    let mut median = serde_json::Map::new();
    for (st, s) in studies.iter().zip(&all) {
        for r in s["runs"].as_array().into_iter().flatten() {
            let mut r = r.clone();
            r["algo"] = st.label.clone().into();
            r["lambda"] = st.spec.learner.crkr.lambda.into();
            runs.push(r);
        }
        median.insert(st.label.clone(), s["median"].clone());
    }
    let v = serde_json::json!({
        "algo": "crkr-lambda-sweep",
        "seed": spec.seed,
        "test_seed": first["test_seed"],
        "test_states": first["test_states"],
        "optimum_per_state": first["optimum_per_state"],
        "optimum_mean": first["optimum_mean"],
        "runs": runs,
        "median": median,
        "lambda_sweep": all,
    });
    let p = dir.join("summary.json");
    report::write_json(&p, &report::complete(v)).map_err(|e| format!("{}: {e}", p.display()))?;
    staged.commit()?;
    ckp.finish()?;
    let s = ck_dir.join("summary.json");
    std::fs::remove_file(&s).map_err(|e| format!("{}: {e}", s.display()))?;
    std::fs::remove_dir(&ck_dir).map_err(|e| format!("{}: {e}", ck_dir.display()))?;
    learners.report_link(spec.episodes);
    Ok(())
}

/// Where a λ sweep into `out` keeps its checkpoint: `.NAME.checkpoint/` beside `out`.
pub fn sweep_checkpoint_dir(out: &std::path::Path) -> Result<PathBuf, String> {
    let name = out
        .file_name()
        .ok_or_else(|| format!("--out {}: not a directory name", out.display()))?;
    let mut n = std::ffi::OsString::from(".");
    n.push(name);
    n.push(".checkpoint");
    Ok(out
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."))
        .join(n))
}
