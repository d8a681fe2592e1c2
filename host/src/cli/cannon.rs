//! `metaprim cannon`: the toy-cannon benchmark of paper sec. 3.1 (Fig. 4, 5, 6).
//!
//! `metaprim cannon --algo crkr|rwr|fd|gpr-prior|gpr-final --runs R --shots N --seed S
//! [--lambda L] [--capacity C] [--eviction POLICY] [--scalar f64|f32] [--out DIR]`
//!
//! Behaviour:
//! - R independent runs of N shots each (GPR: N demonstrations), in parallel over the cores
//!   (rayon; `--threads` to limit). Each run draws its learning states and its learner's noise
//!   from its own seed stream, the 25 test states from a stream no run learns from, so the same
//!   `--seed` gives byte-identical files whatever the thread count.
//! - Writes `DIR/curve.csv` (`algo,run,shots,test_cost`, the mean policy's mean cost on the test
//!   set at ~20 log-spaced shot counts per decade and at N) and `DIR/summary.json` (test states,
//!   per-state physical optimum, `optimum_mean`, per run `final_test_cost`, `shots_to_5pct`,
//!   `shots_to_1pct`, and their `median`; formats: [`crate::report`]). Prints one line with the
//!   medians and one with the wall time and shots per second; a progress bar (stderr) shows
//!   shots done and shots per second.
//! - `--lambda-sweep` runs CrKR for λ ∈ {0.25, 0.5, 1, 2} into `DIR/lambda-<λ>/` and writes the
//!   combined curve and a summary (all runs, `median` keyed by `crkr-lambda-<λ>`) into `DIR`
//!   (Fig. 6).
//! - Bad options: a message and exit code 2 (checked before anything runs).
//!
//! Defaults and why (measured on the cannon, BENCHMARKS.md "Toy cannon (issue 3)"):
//! - `--runs 10 --shots 20000`: the paper's study size and its CrKR horizon.
//! - CrKR: `--lambda 0.5` (the paper's); bandwidths cross-validated before the runs unless
//!   `--bandwidths` is given (the paper's way; it picks wider kernels, (0.5, 1.2), than a hand
//!   choice of 0.3, 0.3, which needed over 10 000 shots to 5 % where CV took 3548, 2 runs);
//!   `--capacity 100 --eviction cell:0.5 --exploration-scale 3,3`
//!   (a small buffer turns over fast, cells keep every region covered, a wide search finds
//!   better shots sooner; see [`crate::learn::crkr`]); `--prior initial` (the initial example is
//!   the prior mean, so all learners start from the same policy, as in the paper);
//!   `--accept in-range` (the paper's rule); `--variance text`.
//! - RWR: window of the last 400 shots, update every 20, σ₀ = 1 m/s decaying 0.1 % per update to
//!   0.3 m/s, β = 20 (tuned by hand on 2-run x 50 000-shot sweeps, BENCHMARKS.md: the earlier
//!   0.5 % decay to 0.05 m/s froze the policy at +126 %); `--rwr-set buffer` regresses on a
//!   CrKR-like buffer (`--capacity`, local k-nearest eviction at bandwidths 0.3) instead.
//! - FD: α = 20, ε = 0.1 m/s, step norm ≤ 5 (51 perturbations x 25 states per gradient; tuned
//!   on 2-run x 500 000-shot sweeps, see [`crate::learn::fd::FdConfig`]).
//! - GPR: noise 0.1; `gpr-final`'s teacher is a 10 000-shot CrKR run; N is capped at 4000
//!   (a dense refit at every evaluation point).
//!
//! With `--via loopback|serial:PATH[@BAUD]|tcp:HOST:PORT|qemu` the CrKR policy lives on a board
//! behind a link ([`crate::learn::remote`]): the board computes in f32, so the files equal those
//! of `--scalar f32` with the same seed, also with `--link-faults RATE`. A loopback board per run
//! keeps the runs parallel; a port, a socket or QEMU is one board that the runs take in turn.

use crate::learn::crkr::{Acceptance, Prior};
use crate::learn::experiment::{
    make_learner, run_study_with, Algo, LearnerFactory, Scalar, Spec, Study,
};
use crate::learn::remote::{self, Boards, MAX_FAULT_RATE};
use crate::learn::rwr::ShotSet;
use crate::link::{self, Via};
use crate::report;
use clap::{Args, ValueEnum};
use metaprim_core::crkr::{Eviction, VarianceMode};
use std::path::PathBuf;
use std::time::Instant;

/// Learner choices of `--algo`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum AlgoArg {
    /// Cost-regularized Kernel Regression.
    Crkr,
    /// Reward-weighted regression.
    Rwr,
    /// Finite-difference policy gradient.
    Fd,
    /// GP regression on demonstrations of the CrKR prior.
    GprPrior,
    /// GP regression on demonstrations of a final CrKR policy.
    GprFinal,
}

/// Options of `metaprim cannon`.
#[derive(Args, Debug, Clone)]
pub struct CannonArgs {
    /// Learner.
    #[arg(long, value_enum, default_value = "crkr")]
    pub algo: AlgoArg,
    /// Independent learning runs (in parallel).
    #[arg(long, default_value_t = 10)]
    pub runs: usize,
    /// Shots per run (GPR: demonstrations).
    #[arg(long, default_value_t = 20_000)]
    pub shots: u64,
    /// Seed of everything random.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// CrKR λ (> 0).
    #[arg(long, default_value_t = 0.5)]
    pub lambda: f64,
    /// CrKR buffer capacity (also RWR's buffer with --rwr-set buffer).
    #[arg(long, default_value_t = 100)]
    pub capacity: usize,
    /// Eviction when full: oldest | worst-cost | local[:K] | cell:WIDTH.
    #[arg(long, default_value = "cell:0.5")]
    pub eviction: String,
    /// CrKR scalar type (default f64; f32, the board's, with --via).
    #[arg(long, value_parser = ["f64", "f32"])]
    pub scalar: Option<String>,
    /// Run the CrKR policy on a board: loopback | serial:PATH[@BAUD] | tcp:HOST:PORT | qemu.
    #[arg(long)]
    pub via: Option<Via>,
    /// With --via: fraction of frames the link drops, duplicates, truncates or corrupts, in each
    /// direction, in [0, 0.5] (the results stay the same).
    #[arg(long, default_value_t = 0.0)]
    pub link_faults: f64,
    /// Output directory.
    #[arg(long, default_value = "cannon-out")]
    pub out: PathBuf,
    /// Run CrKR at λ ∈ {0.25, 0.5, 1, 2} (Fig. 6) instead of one study.
    #[arg(long)]
    pub lambda_sweep: bool,
    /// CrKR kernel bandwidths (distance m, wind m/s). Default: chosen by leave-one-out
    /// cross-validation on 40 separate states before the runs (the paper's way).
    #[arg(long, value_delimiter = ',')]
    pub bandwidths: Option<Vec<f64>>,
    /// CrKR prior mean: initial (γ⁰) or zero (the literal formula).
    #[arg(long, default_value = "initial", value_parser = ["initial", "zero"])]
    pub prior: String,
    /// Acceptance rule: in-range (shots landing in [1, 3] m only) or all.
    #[arg(long, default_value = "in-range", value_parser = ["in-range", "all"])]
    pub accept: String,
    /// CrKR variance: text (with + λ) or box (Algorithm 1's box).
    #[arg(long, default_value = "text", value_parser = ["text", "box"])]
    pub variance: String,
    /// Per meta-parameter multiplier of CrKR's exploration σ.
    #[arg(long, value_delimiter = ',', default_value = "3,3")]
    pub exploration_scale: Vec<f64>,
    /// RWR regression set: window (recent shots) or buffer (CrKR-like sample buffer).
    #[arg(long, default_value = "window", value_parser = ["window", "buffer"])]
    pub rwr_set: String,
    /// RWR window length in shots.
    #[arg(long, default_value_t = 400)]
    pub rwr_window: usize,
    /// RWR initial exploration σ₀ (m/s).
    #[arg(long, default_value_t = 1.0)]
    pub rwr_sigma: f64,
    /// RWR σ decay per update.
    #[arg(long, default_value_t = 0.999)]
    pub rwr_decay: f64,
    /// RWR σ floor (m/s).
    #[arg(long, default_value_t = 0.3)]
    pub rwr_sigma_min: f64,
    /// RWR reward temperature β.
    #[arg(long, default_value_t = 20.0)]
    pub rwr_beta: f64,
    /// RWR shots between updates.
    #[arg(long, default_value_t = 20)]
    pub rwr_update_every: usize,
    /// FD learning rate α.
    #[arg(long, default_value_t = 20.0)]
    pub fd_alpha: f64,
    /// FD perturbation half-width ε (m/s).
    #[arg(long, default_value_t = 0.1)]
    pub fd_epsilon: f64,
    /// FD largest step norm per gradient.
    #[arg(long, default_value_t = 5.0)]
    pub fd_max_step: f64,
    /// GPR noise variance σ_n².
    #[arg(long, default_value_t = 0.1)]
    pub gp_noise: f64,
    /// Shots of the CrKR teacher run of gpr-final.
    #[arg(long, default_value_t = 10_000)]
    pub teacher_shots: u64,
    /// Number of test states.
    #[arg(long, default_value_t = 25)]
    pub test_states: usize,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Runs `go` on a rayon pool of `threads` workers (`None`: the global pool, all cores).
pub(crate) fn with_threads<R: Send>(
    threads: Option<usize>,
    go: impl FnOnce() -> R + Send,
) -> Result<R, String> {
    match threads {
        Some(0) => Err("--threads must be at least 1".into()),
        Some(n) => Ok(rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| e.to_string())?
            .install(go)),
        None => Ok(go()),
    }
}

/// Largest CrKR buffer the CLI accepts: the packed factor grows as n²/2, so 4096 samples take
/// about 70 MB per run at f64 (the benchmarks stop at 1024).
pub const MAX_CAPACITY: usize = 4096;

/// `--capacity` in [2, [`MAX_CAPACITY`]].
pub(crate) fn check_capacity(c: usize) -> Result<(), String> {
    if (2..=MAX_CAPACITY).contains(&c) {
        Ok(())
    } else {
        Err(format!(
            "--capacity must be between 2 and {MAX_CAPACITY}, got {c}"
        ))
    }
}

pub(crate) fn parse_eviction(s: &str) -> Result<Eviction<f64>, String> {
    let bad = || format!("--eviction {s:?}: expected oldest, worst-cost, local[:K] or cell:WIDTH");
    Ok(match s.split_once(':') {
        None if s == "oldest" => Eviction::Oldest,
        None if s == "worst-cost" => Eviction::WorstCost,
        None if s == "local" => Eviction::LocalWorst { k: 8 },
        Some(("local", k)) => {
            let k: u16 = k.parse().map_err(|_| bad())?;
            if k == 0 {
                return Err(bad());
            }
            Eviction::LocalWorst { k }
        }
        Some(("cell", w)) => {
            let w: f64 = w.parse().map_err(|_| bad())?;
            if !(w > 0.0 && w.is_finite()) {
                return Err(bad());
            }
            Eviction::Cell { width: w }
        }
        _ => return Err(bad()),
    })
}

fn positive(name: &str, v: f64) -> Result<(), String> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(format!("{name} must be a positive finite number, got {v}"))
    }
}

/// Validates the options and turns them into a study [`Spec`].
pub fn spec_from_args(a: &CannonArgs) -> Result<Spec, String> {
    if a.runs == 0 {
        return Err("--runs must be at least 1".into());
    }
    if a.shots == 0 {
        return Err("--shots must be at least 1".into());
    }
    check_capacity(a.capacity)?;
    if a.test_states == 0 {
        return Err("--test-states must be at least 1".into());
    }
    positive("--lambda", a.lambda)?;
    let bandwidths = a.bandwidths.clone().unwrap_or_else(|| vec![0.3, 0.3]);
    if bandwidths.len() != 2 || a.exploration_scale.len() != 2 {
        return Err("--bandwidths and --exploration-scale take two comma-separated values".into());
    }
    for &h in bandwidths.iter().chain(&a.exploration_scale) {
        positive("--bandwidths/--exploration-scale values", h)?;
    }
    for (n, v) in [
        ("--rwr-sigma", a.rwr_sigma),
        ("--rwr-decay", a.rwr_decay),
        ("--rwr-sigma-min", a.rwr_sigma_min),
        ("--fd-alpha", a.fd_alpha),
        ("--fd-epsilon", a.fd_epsilon),
        ("--fd-max-step", a.fd_max_step),
        ("--gp-noise", a.gp_noise),
    ] {
        positive(n, v)?;
    }
    if a.rwr_decay > 1.0 {
        return Err("--rwr-decay must be in (0, 1]".into());
    }
    if !(a.rwr_beta >= 0.0 && a.rwr_beta.is_finite()) {
        return Err("--rwr-beta must be >= 0".into());
    }
    if a.rwr_window == 0 || a.rwr_update_every == 0 {
        return Err("--rwr-window and --rwr-update-every must be at least 1".into());
    }
    if a.algo == AlgoArg::GprFinal && a.teacher_shots == 0 {
        return Err("--teacher-shots must be at least 1".into());
    }
    if matches!(a.algo, AlgoArg::GprPrior | AlgoArg::GprFinal) && a.shots > 4000 {
        return Err("GPR refits a dense GP at every evaluation: use --shots <= 4000".into());
    }
    let algo = match a.algo {
        AlgoArg::Crkr => Algo::Crkr,
        AlgoArg::Rwr => Algo::Rwr,
        AlgoArg::Fd => Algo::Fd,
        AlgoArg::GprPrior => Algo::GprPrior,
        AlgoArg::GprFinal => Algo::GprFinal,
    };
    let mut spec = Spec::new(algo, a.runs, a.shots, a.seed);
    spec.test_states = a.test_states;
    spec.cv = a.bandwidths.is_none();
    spec.scalar = match (a.scalar.as_deref(), &a.via) {
        (Some("f32"), _) | (None, Some(_)) => Scalar::F32,
        (_, None) => Scalar::F64,
        (Some(_), Some(_)) => {
            return Err(
                "--via runs the policy on the board, whose scalar is f32: drop --scalar f64".into(),
            )
        }
    };
    if a.via.is_some() && a.algo != AlgoArg::Crkr {
        return Err("--via runs the CrKR policy on a board: use it with --algo crkr".into());
    }
    if !(0.0..=MAX_FAULT_RATE).contains(&a.link_faults) {
        return Err(format!(
            "--link-faults must be in [0, {MAX_FAULT_RATE}], got {}",
            a.link_faults
        ));
    }
    if a.link_faults > 0.0 && a.via.is_none() {
        return Err("--link-faults needs --via (it damages the board link's frames)".into());
    }
    if let Some(via) = &a.via {
        if *via != Via::Loopback && a.capacity > link::BOARD_CAPACITY {
            return Err(format!(
                "--capacity {} exceeds the board's {} samples (pass --capacity {} or less with --via {})",
                a.capacity,
                link::BOARD_CAPACITY,
                link::BOARD_CAPACITY,
                via_name(via)
            ));
        }
    }
    let c = &mut spec.crkr;
    c.lambda = a.lambda;
    c.capacity = a.capacity;
    c.eviction = parse_eviction(&a.eviction)?;
    c.bandwidths = bandwidths;
    c.exploration_scale = a.exploration_scale.clone();
    c.prior = if a.prior == "zero" {
        Prior::Zero
    } else {
        Prior::Initial
    };
    c.acceptance = if a.accept == "all" {
        Acceptance::All
    } else {
        Acceptance::InRange
    };
    c.variance = if a.variance == "box" {
        VarianceMode::Box
    } else {
        VarianceMode::Text
    };
    let r = &mut spec.rwr;
    r.sigma0 = a.rwr_sigma;
    r.sigma_decay = a.rwr_decay;
    r.sigma_min = a.rwr_sigma_min;
    r.beta = a.rwr_beta;
    r.update_every = a.rwr_update_every;
    r.shots = if a.rwr_set == "buffer" {
        ShotSet::Buffer {
            capacity: a.capacity,
            k: match spec.crkr.eviction {
                Eviction::LocalWorst { k } => k as usize,
                _ => 8,
            },
            bandwidths: spec.crkr.bandwidths.clone(),
            in_range_only: spec.crkr.acceptance == Acceptance::InRange,
        }
    } else {
        ShotSet::Window(a.rwr_window)
    };
    spec.fd.alpha = a.fd_alpha;
    spec.fd.epsilon = a.fd_epsilon;
    spec.fd.max_step = a.fd_max_step;
    spec.gp_noise = a.gp_noise;
    spec.teacher_shots = a.teacher_shots;
    Ok(spec)
}

fn via_name(v: &Via) -> &'static str {
    match v {
        Via::Loopback => "loopback",
        Via::Serial { .. } => "serial:..",
        Via::Tcp { .. } => "tcp:..",
        _ => "qemu",
    }
}

fn run_with_progress(spec: &Spec, make: &LearnerFactory) -> Result<(Study, f64), String> {
    let total = spec.runs as u64 * spec.shots;
    let pb = report::progress_bar(
        total,
        "shots",
        spec.label
            .clone()
            .unwrap_or_else(|| spec.algo.as_str().to_string()),
    )?;
    let t0 = Instant::now();
    let st = run_study_with(spec, make, &|n| pb.inc(n)).map_err(|e| e.to_string())?;
    let secs = t0.elapsed().as_secs_f64();
    pb.finish_and_clear();
    Ok((st, secs))
}

fn report_line(st: &Study, secs: f64) {
    let s = report::summary_json(st);
    let m = &s["median"];
    println!(
        "{}: optimum_mean {:.6}  median final {:.6} ({:+.2}% over optimum)  median shots to 5% {}  to 1% {}",
        st.label,
        st.optimum.mean,
        m["final_test_cost"].as_f64().unwrap_or(f64::NAN),
        100.0 * m["final_excess_over_optimum"].as_f64().unwrap_or(f64::NAN),
        m["shots_to_5pct"],
        m["shots_to_1pct"],
    );
    let shots = st.spec.runs as f64 * st.spec.shots as f64;
    eprintln!(
        "{}: {} runs x {} shots in {:.2} s wall ({:.0} shots/s)",
        st.label,
        st.spec.runs,
        st.spec.shots,
        secs,
        shots / secs
    );
}

/// Runs `metaprim cannon`.
pub fn run(a: &CannonArgs) -> Result<(), String> {
    let spec = spec_from_args(a)?;
    if a.lambda_sweep && a.algo != AlgoArg::Crkr {
        return Err("--lambda-sweep runs CrKR: use it with --algo crkr".into());
    }
    // The learners: in-process, or on boards behind a link.
    let boards = match &a.via {
        Some(via) => Some(Boards::new(
            via.clone(),
            a.link_faults,
            a.capacity,
            a.seed,
            // A reply takes ~1 ms over TCP or QEMU's UART; a serial frame up to ~30 ms at 115200.
            std::time::Duration::from_millis(match via {
                Via::Serial { .. } => 200,
                _ => 50,
            }),
        )?),
        None => None,
    };
    let shared_board = boards.as_ref().is_some_and(|b| b.shared());
    let make: Box<LearnerFactory> = match boards.clone() {
        Some(b) => Box::new(remote::factory(b)),
        None => Box::new(make_learner),
    };
    let make = make.as_ref();
    let go = || -> Result<(), String> {
        if a.lambda_sweep {
            let mut studies = Vec::new();
            for lambda in [0.25, 0.5, 1.0, 2.0] {
                let mut s = spec.clone();
                s.crkr.lambda = lambda;
                s.label = Some(format!("crkr-lambda-{lambda}"));
                let (st, secs) = run_with_progress(&s, make)?;
                report::write_study(&a.out.join(format!("lambda-{lambda}")), &st)
                    .map_err(|e| e.to_string())?;
                report_line(&st, secs);
                studies.push(st);
            }
            let refs: Vec<&Study> = studies.iter().collect();
            std::fs::create_dir_all(&a.out).map_err(|e| format!("{}: {e}", a.out.display()))?;
            report::write_curve_csv(&a.out.join("curve.csv"), &refs).map_err(|e| e.to_string())?;
            let all: Vec<_> = studies.iter().map(report::summary_json).collect();
            let first = &all[0];
            // The contract's fields at the top level too: `runs` of every λ (each row names its
            // `algo` and `lambda`) and `median` keyed by the `algo` label.
            let mut runs = Vec::new();
            let mut median = serde_json::Map::new();
            for (st, s) in studies.iter().zip(&all) {
                for r in s["runs"].as_array().into_iter().flatten() {
                    let mut r = r.clone();
                    r["algo"] = st.label.clone().into();
                    r["lambda"] = st.spec.crkr.lambda.into();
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
            let text = serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?;
            std::fs::write(a.out.join("summary.json"), text + "\n").map_err(|e| e.to_string())?;
        } else {
            let (st, secs) = run_with_progress(&spec, make)?;
            report::write_study(&a.out, &st).map_err(|e| format!("{}: {e}", a.out.display()))?;
            report_line(&st, secs);
        }
        Ok(())
    };
    // One board (port, socket, QEMU): the runs take it in turn.
    let threads = match a.threads {
        Some(0) => return Err("--threads must be at least 1".into()),
        _ if shared_board => Some(1),
        t => t,
    };
    let r = with_threads(threads, go)?;
    if let Some(b) = &boards {
        let t = b.totals();
        let shots = (t.runs * a.shots).max(1) as f64;
        eprintln!(
            "board link: {} runs, {} requests, {} resends, {} B to the board, {} B back ({:.1} B per shot, evaluation included), {} clamped",
            t.runs,
            t.requests,
            t.resends,
            t.bytes_tx,
            t.bytes_rx,
            (t.bytes_tx + t.bytes_rx) as f64 / shots,
            t.clamps
        );
    }
    r
}
