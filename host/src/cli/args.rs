//! Argument groups shared by every task command: the study (`--runs`, `--seed`, `--threads`),
//! the learner (`--algo` and each learner's options) and the board link (`--via`,
//! `--link-faults`).
//!
//! Learner options have no clap defaults: each task command resolves them over its own tuned
//! defaults ([`LearnerArgs::resolve`]), and an option given for a learner it does not apply to is
//! an error that names it (exit 2), never silently ignored.

use clap::{Args, ValueEnum};
use metaprim_core::crkr::{Eviction, VarianceMode};
use metaprim_learners::creps::{Features, MAX_WINDOW};
use metaprim_learners::crkr::{Acceptance, Prior, MAX_PILOT};
use metaprim_learners::remote::MAX_FAULT_RATE;
use metaprim_learners::rwr::ShotSet;
use metaprim_learners::{Algo, LearnerSpec, Scalar};
use metaprim_link::Via;

/// Largest CrKR buffer the CLI accepts: the packed factor grows as n²/2, so 4096 samples take
/// about 70 MB per run at f64 (the benchmarks stop at 1024).
pub const MAX_CAPACITY: usize = 4096;

/// Largest `--runs`: a study keeps every run's curve in memory.
pub const MAX_RUNS: usize = 10_000;

/// The study: runs, seed, threads.
#[derive(Args, Debug, Clone)]
pub struct StudyArgs {
    /// Independent learning runs (in parallel).
    #[arg(long, default_value_t = 10)]
    pub runs: usize,
    /// Seed of everything random.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Worker threads (default: all cores), at most 4 x the cores.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Replace the results (curve.csv, summary.json) already in --out; without it such an
    /// --out is refused before anything runs.
    #[arg(long)]
    pub force: bool,
}

/// Largest `--checkpoint-secs` (a day).
pub const MAX_CHECKPOINT_SECS: f64 = 86_400.0;

/// Smallest `--checkpoint-secs` but 0 (50 ms: the kill-and-resume test's interval): a
/// checkpoint rewrites every run's state, and one every nanosecond made 20 000 shots take 17 s
/// instead of 0.4 s.
pub const MIN_CHECKPOINT_SECS: f64 = 0.05;

/// Checkpoints of a long study ([`metaprim_study::checkpoint`]): `--checkpoint-secs`, `--resume`.
#[derive(Args, Debug, Clone)]
pub struct CheckpointArgs {
    /// Seconds between two checkpoints of every run's state (learner, generators, curve so
    /// far) in --out, 0 or 0.05 to 86400; one is also written when a run is done and on SIGINT or
    /// SIGTERM (then the command exits with 128 + the signal: 130, 143). 0: only then. The
    /// checkpoint is removed when the study is complete.
    #[arg(long, default_value_t = 60.0, value_name = "SECS")]
    pub checkpoint_secs: f64,
    /// Finish the interrupted study whose checkpoint is in DIR (its --out), with the same
    /// command and options as the interrupted run (anything else is refused); the results go
    /// to DIR and are byte-identical to an uninterrupted run's.
    #[arg(long, value_name = "DIR", conflicts_with = "out")]
    pub resume: Option<std::path::PathBuf>,
    /// Write no checkpoint at all (a signal then ends the study at once, and it cannot be
    /// resumed).
    #[arg(long, conflicts_with_all = ["resume", "checkpoint_secs"])]
    pub no_checkpoint: bool,
}

impl CheckpointArgs {
    /// Checks `--checkpoint-secs` and returns the interval (`None` for 0).
    pub fn interval(&self) -> Result<Option<std::time::Duration>, String> {
        let s = self.checkpoint_secs;
        if !(s == 0.0 || (MIN_CHECKPOINT_SECS..=MAX_CHECKPOINT_SECS).contains(&s)) {
            return Err(format!(
                "--checkpoint-secs must be 0 (only when a run is done and on a signal) or between {MIN_CHECKPOINT_SECS} and {MAX_CHECKPOINT_SECS}, got {s}"
            ));
        }
        Ok((s > 0.0).then(|| std::time::Duration::from_secs_f64(s)))
    }
}

/// The options a checkpoint must match on resume, as one string: the program version, the
/// command and its arguments (`args`, Debug-printed) without those that cannot change a
/// number (`--out`, `--threads`, `--force`, the checkpoint options: the caller blanks them).
pub fn checkpoint_key(command: &str, args: &impl std::fmt::Debug) -> String {
    format!("metaprim {} {command} {args:?}", env!("CARGO_PKG_VERSION"))
}

/// [`checkpoint_key`] of a study command's arguments `args`, with its `--out`, study options
/// ([`StudyArgs::for_key`]) and checkpoint options, reached through `fields`, blanked.
pub fn study_key<A: Clone + std::fmt::Debug>(
    command: &str,
    args: &A,
    fields: impl FnOnce(&mut A) -> (&mut std::path::PathBuf, &mut StudyArgs, &mut CheckpointArgs),
) -> String {
    let mut k = args.clone();
    let (out, study, checkpoint) = fields(&mut k);
    *out = std::path::PathBuf::new();
    *study = study.for_key();
    *checkpoint = CheckpointArgs {
        checkpoint_secs: 0.0,
        resume: None,
        no_checkpoint: false,
    };
    checkpoint_key(command, &k)
}

impl StudyArgs {
    /// These options with those that cannot change a number (`--threads`, `--force`) blanked,
    /// for [`checkpoint_key`].
    pub fn for_key(&self) -> Self {
        Self {
            threads: None,
            force: false,
            ..self.clone()
        }
    }
}

/// Largest `--threads`: 4 x the cores `std::thread::available_parallelism` reports (1 if it
/// cannot tell); more threads than that only add scheduling and stack memory.
pub fn max_threads() -> usize {
    4 * std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Checks a `--threads` value: 1 ..= [`max_threads`].
pub fn check_threads(threads: Option<usize>) -> Result<(), String> {
    match threads {
        Some(n) if !(1..=max_threads()).contains(&n) => Err(format!(
            "--threads must be between 1 and {} (4 x the {} cores), got {n}",
            max_threads(),
            max_threads() / 4
        )),
        _ => Ok(()),
    }
}

impl StudyArgs {
    /// Checks the bounds.
    pub fn check(&self) -> Result<(), String> {
        if !(1..=MAX_RUNS).contains(&self.runs) {
            return Err(format!(
                "--runs must be between 1 and {MAX_RUNS}, got {}",
                self.runs
            ));
        }
        check_threads(self.threads)
    }
}

/// `--variance` choices (the core's [`VarianceMode`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum VarianceArg {
    /// σ² with "+ λ" (the paper's text).
    Text,
    /// Algorithm 1's box, without "+ λ".
    Box,
}

/// `--rwr-set` choices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RwrSetArg {
    /// The most recent shots (`--rwr-window`).
    Window,
    /// A CrKR-like sample buffer (`--capacity`, local eviction, `--bandwidths`, `--accept`).
    Buffer,
}

/// `--bandwidths-from` choices: where CrKR's kernel widths come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum BandwidthsFrom {
    /// The learner's own data: cost-weighted leave-one-out on the samples its buffer holds,
    /// after `--bandwidth-pilot` episodes and again at twice, four times, ... that count.
    Samples,
    /// The oracle: leave-one-out before the runs against the task's per-state optimum (the
    /// cannon only; kept for comparison).
    Optimum,
}

/// `--buffer` choices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum BufferArg {
    /// The task's bounded buffer with its eviction policy (default).
    Bounded,
    /// The paper's: every accepted sample is kept (capacity = episodes + demonstrations, at
    /// most 4096; no eviction, no forgetting window).
    Paper,
}

/// Most shots of gpr-final's CrKR teacher run (`--teacher-shots`): the cannon's own
/// `--shots` bound.
pub const MAX_TEACHER_SHOTS: u64 = 100_000_000;

/// Most candidate states `--active` takes per episode.
pub const MAX_ACTIVE: u32 = 1024;

pub use metaprim_learners::crkr::DEFAULT_PILOT;

/// The learner and its options.
#[derive(Args, Debug, Clone)]
pub struct LearnerArgs {
    /// Learner.
    #[arg(long, value_enum, default_value = "crkr")]
    pub algo: Algo,
    /// CrKR scalar type (default f64; f32 is the board's, and the default with --via).
    #[arg(long, value_enum)]
    pub scalar: Option<Scalar>,
    /// CrKR λ (> 0) [default: 0.5, the paper's].
    #[arg(long)]
    pub lambda: Option<f64>,
    /// CrKR buffer capacity (also RWR's buffer with --rwr-set buffer), at most 4096 [default:
    /// the task's].
    #[arg(long)]
    pub capacity: Option<usize>,
    /// CrKR eviction when full: `oldest`, `worst-cost`, `local[:K]` or `cell:WIDTH` [default: the
    /// task's].
    #[arg(long)]
    pub eviction: Option<String>,
    /// CrKR kernel bandwidths, one per state dimension [default: the task's; for the cannon,
    /// chosen from the learner's own samples, see --bandwidths-from].
    #[arg(long, value_delimiter = ',')]
    pub bandwidths: Option<Vec<f64>>,
    /// Where CrKR's kernel widths come from: samples (cost-weighted leave-one-out on the
    /// learner's own buffer, re-chosen on a doubling schedule) or optimum (the oracle: the task's per-state optimum, cannon only) [default:
    /// samples for the cannon's crkr; the task's fixed widths elsewhere].
    #[arg(long, value_enum, conflicts_with = "bandwidths")]
    pub bandwidths_from: Option<BandwidthsFrom>,
    /// Episodes before the first choice of --bandwidths-from samples, 1 to 1000; later
    /// choices at 2x, 4x, ... that count (all within the run's budget) [default: 200].
    #[arg(long)]
    pub bandwidth_pilot: Option<u64>,
    /// Active learning, CrKR only (cannon and darts): each episode's state is the one of this
    /// many candidates from the task's state distribution with the largest CrKR variance, 2 to
    /// 1024 (paper sec. 2.4 / 3.4) [default: off, the drawn state].
    #[arg(long)]
    pub active: Option<u32>,
    /// CrKR buffer: bounded (the task's capacity and eviction) or paper (keep every accepted
    /// sample) [default: bounded].
    #[arg(long, value_enum)]
    pub buffer: Option<BufferArg>,
    /// CrKR prior mean: initial (γ⁰) or zero (the literal formula) [default: initial].
    #[arg(long, value_enum)]
    pub prior: Option<Prior>,
    /// Which shots are offered to the buffer: in-range (the task's accepted range) or all
    /// [default: the task's].
    #[arg(long, value_enum)]
    pub accept: Option<Acceptance>,
    /// CrKR variance: text (with + λ) or box (Algorithm 1's box) [default: text].
    #[arg(long, value_enum)]
    pub variance: Option<VarianceArg>,
    /// Per meta-parameter multiplier of the exploration σ: CrKR's σ(s), RWR's and C-REPS's σ₀
    /// [default: the task's].
    #[arg(long, value_delimiter = ',', alias = "exploration")]
    pub exploration_scale: Option<Vec<f64>>,
    /// CrKR forgetting window: samples stored more than this many episodes ago are dropped
    /// [default: the task's; none but for the Kuka].
    #[arg(long)]
    pub max_age: Option<u64>,
    /// Keep CrKR samples until evicted (no forgetting window), whatever the task's default.
    #[arg(long, conflicts_with = "max_age")]
    pub no_max_age: bool,
    /// RWR regression set.
    #[arg(long, value_enum)]
    pub rwr_set: Option<RwrSetArg>,
    /// RWR window length in shots.
    #[arg(long)]
    pub rwr_window: Option<usize>,
    /// RWR initial exploration σ₀ (times --exploration-scale).
    #[arg(long)]
    pub rwr_sigma: Option<f64>,
    /// RWR σ decay per update, in (0, 1].
    #[arg(long)]
    pub rwr_decay: Option<f64>,
    /// RWR σ floor.
    #[arg(long)]
    pub rwr_sigma_min: Option<f64>,
    /// RWR reward temperature β (>= 0).
    #[arg(long)]
    pub rwr_beta: Option<f64>,
    /// RWR shots between updates.
    #[arg(long)]
    pub rwr_update_every: Option<usize>,
    /// RWR ridge ρ toward the current weights.
    #[arg(long)]
    pub rwr_ridge: Option<f64>,
    /// FD learning rate α.
    #[arg(long)]
    pub fd_alpha: Option<f64>,
    /// FD perturbation half-width ε.
    #[arg(long)]
    pub fd_epsilon: Option<f64>,
    /// FD largest step norm per gradient.
    #[arg(long)]
    pub fd_max_step: Option<f64>,
    /// GPR noise variance σ_n².
    #[arg(long)]
    pub gp_noise: Option<f64>,
    /// Shots of the CrKR teacher run of gpr-final, 1 to 100 000 000.
    #[arg(long)]
    pub teacher_shots: Option<u64>,
    /// C-REPS KL bound ε (> 0) [default: 2].
    #[arg(long)]
    pub creps_epsilon: Option<f64>,
    /// C-REPS window: the most recent episodes an update uses, 2 to 100000 [default: 100].
    #[arg(long)]
    pub creps_window: Option<usize>,
    /// C-REPS episodes between updates [default: 25].
    #[arg(long)]
    pub creps_update_every: Option<usize>,
    /// C-REPS initial exploration σ₀ (times --exploration-scale) [default: 1].
    #[arg(long)]
    pub creps_sigma: Option<f64>,
    /// C-REPS state features of the policy mean and the baseline [default: quadratic].
    #[arg(long, value_enum)]
    pub creps_features: Option<Features>,
}

/// Parses `--eviction`.
pub fn parse_eviction(s: &str) -> Result<Eviction<f64>, String> {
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

fn positive(name: &str, v: f64) -> Result<f64, String> {
    if v > 0.0 && v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{name} must be a positive finite number, got {v}"))
    }
}

fn positive_list(name: &str, v: &[f64], len: usize, what: &str) -> Result<Vec<f64>, String> {
    if v.len() != len {
        return Err(format!(
            "{name} takes {len} comma-separated values ({what}), got {}",
            v.len()
        ));
    }
    for &x in v {
        positive(name, x)?;
    }
    Ok(v.to_vec())
}

impl LearnerArgs {
    /// The options given on the command line, by name, with whether each was given.
    fn given(&self) -> [(&'static str, bool); 33] {
        [
            ("--active", self.active.is_some()),
            ("--bandwidths-from", self.bandwidths_from.is_some()),
            ("--bandwidth-pilot", self.bandwidth_pilot.is_some()),
            ("--buffer", self.buffer.is_some()),
            ("--creps-epsilon", self.creps_epsilon.is_some()),
            ("--creps-window", self.creps_window.is_some()),
            ("--creps-update-every", self.creps_update_every.is_some()),
            ("--creps-sigma", self.creps_sigma.is_some()),
            ("--creps-features", self.creps_features.is_some()),
            ("--scalar", self.scalar.is_some()),
            ("--lambda", self.lambda.is_some()),
            ("--capacity", self.capacity.is_some()),
            ("--eviction", self.eviction.is_some()),
            ("--bandwidths", self.bandwidths.is_some()),
            ("--prior", self.prior.is_some()),
            ("--accept", self.accept.is_some()),
            ("--variance", self.variance.is_some()),
            ("--exploration-scale", self.exploration_scale.is_some()),
            ("--max-age", self.max_age.is_some()),
            ("--no-max-age", self.no_max_age),
            ("--rwr-set", self.rwr_set.is_some()),
            ("--rwr-window", self.rwr_window.is_some()),
            ("--rwr-sigma", self.rwr_sigma.is_some()),
            ("--rwr-decay", self.rwr_decay.is_some()),
            ("--rwr-sigma-min", self.rwr_sigma_min.is_some()),
            ("--rwr-beta", self.rwr_beta.is_some()),
            ("--rwr-update-every", self.rwr_update_every.is_some()),
            ("--rwr-ridge", self.rwr_ridge.is_some()),
            ("--fd-alpha", self.fd_alpha.is_some()),
            ("--fd-epsilon", self.fd_epsilon.is_some()),
            ("--fd-max-step", self.fd_max_step.is_some()),
            ("--gp-noise", self.gp_noise.is_some()),
            ("--teacher-shots", self.teacher_shots.is_some()),
        ]
    }

    /// Whether option `name` applies to the chosen learner.
    fn applies(&self, name: &str) -> bool {
        let a = self.algo;
        let rwr_buffer = a == Algo::Rwr && self.rwr_set == Some(RwrSetArg::Buffer);
        match name {
            "--capacity" | "--eviction" | "--bandwidths" | "--accept" => {
                a.uses_crkr() || rwr_buffer
            }
            "--exploration-scale" => a != Algo::Fd,
            "--bandwidth-pilot" | "--active" => a == Algo::Crkr,
            n if n.starts_with("--rwr-") => a == Algo::Rwr,
            n if n.starts_with("--creps-") => a == Algo::Creps,
            n if n.starts_with("--fd-") => a == Algo::Fd,
            "--gp-noise" => matches!(a, Algo::GprPrior | Algo::GprFinal),
            "--teacher-shots" => a == Algo::GprFinal,
            _ => a.uses_crkr(),
        }
    }

    /// The learner spec: `defaults` (the task's tuned options for this learner) with the given
    /// options applied, checked. `meta_dim`/`state_dim` size the per-dimension lists.
    pub fn resolve(
        &self,
        mut spec: LearnerSpec,
        state_dim: usize,
        meta_dim: usize,
    ) -> Result<LearnerSpec, String> {
        for (name, given) in self.given() {
            if given && !self.applies(name) {
                return Err(format!(
                    "{name} does not apply to --algo {}",
                    self.algo.as_str()
                ));
            }
        }
        spec.algo = self.algo;
        if let Some(s) = self.scalar {
            spec.scalar = s;
        }
        let c = &mut spec.crkr;
        if let Some(l) = self.lambda {
            c.lambda = positive("--lambda", l)?;
        }
        if let Some(n) = self.capacity {
            if !(2..=MAX_CAPACITY).contains(&n) {
                return Err(format!(
                    "--capacity must be between 2 and {MAX_CAPACITY}, got {n}"
                ));
            }
            c.capacity = n;
        }
        if let Some(e) = &self.eviction {
            c.eviction = parse_eviction(e)?;
        }
        if let Some(h) = &self.bandwidths {
            c.bandwidths = positive_list("--bandwidths", h, state_dim, "one per state dimension")?;
            spec.cv = false;
            c.bandwidth_pilot = None;
        }
        match self.bandwidths_from {
            Some(BandwidthsFrom::Samples) => {
                if self.algo != Algo::Crkr {
                    return Err(format!(
                        "--bandwidths-from samples: only --algo crkr chooses its widths from its own samples, not {} (use optimum or --bandwidths)",
                        self.algo.as_str()
                    ));
                }
                spec.cv = false;
                c.bandwidth_pilot = Some(c.bandwidth_pilot.unwrap_or(DEFAULT_PILOT));
            }
            Some(BandwidthsFrom::Optimum) => {
                spec.cv = true;
                c.bandwidth_pilot = None;
            }
            None => {}
        }
        if let Some(n) = self.bandwidth_pilot {
            if !(1..=MAX_PILOT).contains(&n) {
                return Err(format!(
                    "--bandwidth-pilot must be between 1 and {MAX_PILOT}, got {n}"
                ));
            }
            if c.bandwidth_pilot.is_none() {
                return Err(
                    "--bandwidth-pilot needs --bandwidths-from samples (the widths here are not chosen from samples)"
                        .into(),
                );
            }
            c.bandwidth_pilot = Some(n);
        }
        if let Some(m) = self.active {
            if !(2..=MAX_ACTIVE).contains(&m) {
                return Err(format!(
                    "--active must be between 2 and {MAX_ACTIVE} candidates, got {m}"
                ));
            }
            c.active = Some(m);
        }
        if let Some(p) = self.prior {
            c.prior = p;
        }
        if let Some(a) = self.accept {
            c.acceptance = a;
        }
        if let Some(v) = self.variance {
            c.variance = match v {
                VarianceArg::Text => VarianceMode::Text,
                VarianceArg::Box => VarianceMode::Box,
            };
        }
        if let Some(e) = &self.exploration_scale {
            let e = positive_list("--exploration-scale", e, meta_dim, "one per meta-parameter")?;
            c.exploration_scale = e.clone();
            spec.rwr.sigma_scale = e.clone();
            spec.creps.sigma_scale = e;
        }
        match self.max_age {
            Some(0) => return Err("--max-age must be at least 1".into()),
            Some(m) => c.max_age = Some(m),
            None if self.no_max_age => c.max_age = None,
            None => {}
        }
        let r = &mut spec.rwr;
        if let Some(v) = self.rwr_sigma {
            r.sigma0 = positive("--rwr-sigma", v)?;
        }
        if let Some(v) = self.rwr_decay {
            if !(v > 0.0 && v <= 1.0) {
                return Err(format!("--rwr-decay must be in (0, 1], got {v}"));
            }
            r.sigma_decay = v;
        }
        if let Some(v) = self.rwr_sigma_min {
            r.sigma_min = positive("--rwr-sigma-min", v)?;
        }
        if let Some(v) = self.rwr_beta {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(format!("--rwr-beta must be a finite number >= 0, got {v}"));
            }
            r.beta = v;
        }
        if let Some(v) = self.rwr_update_every {
            if v == 0 {
                return Err("--rwr-update-every must be at least 1".into());
            }
            r.update_every = v;
        }
        if let Some(v) = self.rwr_ridge {
            r.ridge = positive("--rwr-ridge", v)?;
        }
        if let Some(w) = self.rwr_window {
            if w == 0 {
                return Err("--rwr-window must be at least 1".into());
            }
            if self.rwr_set == Some(RwrSetArg::Buffer) {
                return Err("--rwr-window does not apply to --rwr-set buffer".into());
            }
            r.shots = ShotSet::Window(w);
        }
        if self.rwr_set == Some(RwrSetArg::Buffer) {
            let c = &spec.crkr;
            spec.rwr.shots = ShotSet::Buffer {
                capacity: c.capacity,
                k: match c.eviction {
                    Eviction::LocalWorst { k } => k as usize,
                    _ => 8,
                },
                bandwidths: c.bandwidths.clone(),
                in_range_only: c.acceptance == Acceptance::InRange,
            };
        }
        let f = &mut spec.fd;
        if let Some(v) = self.fd_alpha {
            f.alpha = positive("--fd-alpha", v)?;
        }
        if let Some(v) = self.fd_epsilon {
            f.epsilon = positive("--fd-epsilon", v)?;
        }
        if let Some(v) = self.fd_max_step {
            f.max_step = positive("--fd-max-step", v)?;
        }
        if let Some(v) = self.gp_noise {
            spec.gpr.noise = positive("--gp-noise", v)?;
        }
        if let Some(v) = self.teacher_shots {
            if !(1..=MAX_TEACHER_SHOTS).contains(&v) {
                return Err(format!(
                    "--teacher-shots must be between 1 and {MAX_TEACHER_SHOTS}, got {v}"
                ));
            }
            spec.gpr.teacher_shots = v;
        }
        let p = &mut spec.creps;
        if let Some(v) = self.creps_epsilon {
            p.epsilon = positive("--creps-epsilon", v)?;
        }
        if let Some(v) = self.creps_window {
            if !(2..=MAX_WINDOW).contains(&v) {
                return Err(format!(
                    "--creps-window must be between 2 and {MAX_WINDOW}, got {v}"
                ));
            }
            p.window = v;
        }
        if let Some(v) = self.creps_update_every {
            if v == 0 {
                return Err("--creps-update-every must be at least 1".into());
            }
            p.update_every = v;
        }
        if let Some(v) = self.creps_sigma {
            p.sigma0 = positive("--creps-sigma", v)?;
        }
        if let Some(f) = self.creps_features {
            p.features = f;
        }
        Ok(spec)
    }

    /// Settles where CrKR's widths come from once the task is known: `optimum` needs a task
    /// with a per-state optimum (`has_optimum`). `samples` runs in process and on a board alike
    /// (the core's schedule, [`metaprim_core::crkr::widths`]): `--via` changes nothing here
    /// (a board too small for it is refused by [`BoardArgs::check`]). Where the task's
    /// *default* is `samples` but the learner is not CrKR (the GPR learners, whose CrKR
    /// teacher keeps fixed widths), the default falls back to the oracle, as before
    /// `--bandwidths-from` existed, so those commands keep their results.
    pub fn settle_bandwidths(
        &self,
        spec: &mut LearnerSpec,
        has_optimum: bool,
    ) -> Result<(), String> {
        match self.bandwidths_from {
            Some(BandwidthsFrom::Optimum) if !has_optimum => {
                return Err("--bandwidths-from optimum needs the task's per-state optimum, which this task does not know: use --bandwidths-from samples or --bandwidths".into());
            }
            Some(_) => return Ok(()),
            None => {}
        }
        let c = &mut spec.crkr;
        if c.bandwidth_pilot.is_some() && spec.algo != Algo::Crkr {
            if self.bandwidth_pilot.is_some() {
                return Err("--bandwidth-pilot needs --algo crkr".into());
            }
            c.bandwidth_pilot = None;
            spec.cv = has_optimum;
        }
        Ok(())
    }

    /// Applies `--buffer paper` for a study of `episodes` episodes on a task with `demos`
    /// demonstrations: capacity = every sample the run could offer (episodes + demonstrations),
    /// at most [`MAX_CAPACITY`], oldest-first eviction (never reached) and no forgetting
    /// window. It conflicts with `--capacity`, `--eviction` and `--max-age`. Returns whether the
    /// paper's buffer is used.
    pub fn apply_buffer(
        &self,
        spec: &mut LearnerSpec,
        episodes: u64,
        demos: usize,
    ) -> Result<bool, String> {
        if self.buffer != Some(BufferArg::Paper) {
            return Ok(false);
        }
        for (name, given) in [
            ("--capacity", self.capacity.is_some()),
            ("--eviction", self.eviction.is_some()),
            ("--max-age", self.max_age.is_some()),
        ] {
            if given {
                return Err(format!(
                    "--buffer paper keeps every accepted sample: drop {name}"
                ));
            }
        }
        let need = episodes.saturating_add(demos as u64);
        if need > MAX_CAPACITY as u64 {
            return Err(format!(
                "--buffer paper needs a capacity of episodes + demonstrations = {need}, more than {MAX_CAPACITY}: run at most {} episodes",
                MAX_CAPACITY.saturating_sub(demos)
            ));
        }
        let c = &mut spec.crkr;
        c.capacity = (need as usize).max(2);
        c.eviction = Eviction::Oldest;
        c.max_age = None;
        Ok(true)
    }
}

/// The board link: where the CrKR policy lives.
#[derive(Args, Debug, Clone)]
pub struct BoardArgs {
    /// Run the CrKR policy on a board: `loopback`, `serial:PATH[@BAUD]`, `tcp:HOST:PORT` or
    /// `qemu[:MACHINE]` (MACHINE `mps2-an386`, the default, or `netduinoplus2`).
    #[arg(long)]
    pub via: Option<Via>,
    /// With --via: fraction of frames the link drops, duplicates, truncates or corrupts, in each
    /// direction, in [0, 0.5] (the results stay the same).
    #[arg(long, default_value_t = 0.0)]
    pub link_faults: f64,
}

impl BoardArgs {
    /// Checks the link options against the learner: only CrKR runs on a board, in f32.
    pub fn check(&self, learner: &mut LearnerSpec, scalar_given: bool) -> Result<(), String> {
        if !(0.0..=MAX_FAULT_RATE).contains(&self.link_faults) {
            return Err(format!(
                "--link-faults must be in [0, {MAX_FAULT_RATE}], got {}",
                self.link_faults
            ));
        }
        let Some(via) = &self.via else {
            if self.link_faults > 0.0 {
                return Err(
                    "--link-faults needs --via (it damages the board link's frames)".into(),
                );
            }
            return Ok(());
        };
        if learner.algo != Algo::Crkr {
            return Err(format!(
                "--via runs the CrKR policy on a board: use it with --algo crkr, not {}",
                learner.algo.as_str()
            ));
        }
        if scalar_given && learner.scalar == Scalar::F64 {
            return Err(
                "--via runs the policy on the board, whose scalar is f32: drop --scalar f64".into(),
            );
        }
        learner.scalar = Scalar::F32;
        if *via != Via::Loopback && learner.crkr.capacity > metaprim_link::BOARD_CAPACITY {
            return Err(format!(
                "--capacity {} exceeds the board's {} samples (pass --capacity {} or less with --via {})",
                learner.crkr.capacity,
                metaprim_link::BOARD_CAPACITY,
                metaprim_link::BOARD_CAPACITY,
                via_name(via)
            ));
        }
        let schedule_capacity =
            metaprim_firmware::Handler::schedule_capacity(metaprim_link::BOARD_CAPACITY);
        if learner.crkr.bandwidth_pilot.is_some() && learner.crkr.capacity > schedule_capacity {
            return Err(format!(
                "--capacity {}: a board chooses its kernel widths from its samples (--bandwidths-from samples) for at most {schedule_capacity} samples (its scratch for the leave-one-out must fit its RAM): pass --capacity {schedule_capacity} or less, or --bandwidths / --bandwidths-from optimum, with --via {}",
                learner.crkr.capacity,
                via_name(via)
            ));
        }
        Ok(())
    }
}

/// A `--via` value's kind, for messages.
pub fn via_name(v: &Via) -> &'static str {
    match v {
        Via::Loopback => "loopback",
        Via::Serial { .. } => "serial:..",
        Via::Tcp { .. } => "tcp:..",
        _ => "qemu",
    }
}

/// Runs `go` on a rayon pool of `threads` workers (`None`: the global pool, all cores).
pub fn with_threads<R: Send>(
    threads: Option<usize>,
    go: impl FnOnce() -> R + Send,
) -> Result<R, String> {
    check_threads(threads)?;
    match threads {
        Some(n) => Ok(rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| e.to_string())?
            .install(go)),
        None => Ok(go()),
    }
}
