//! A whole study: R independent learning runs of one learner on one task, in parallel.
//!
//! Seeds: run r draws its learning states from `derive_seed(seed, STATES, r)` and its learner
//! uses `derive_seed(seed, LEARNER, r)`; the test set comes from `derive_seed(seed, TEST, 0)`,
//! a stream no run ever uses for learning. Runs are independent, so executing them in parallel
//! (rayon) cannot change any number: the same seed gives the same files.

use super::crkr::{cross_validate_bandwidths, CrkrLearner, CrkrOptions, InitialExample};
use super::fd::{Fd, FdConfig};
use super::gpr::Gpr;
use super::runner::{self, CurvePoint, TestSet};
use super::rwr::{Rwr, RwrConfig};
use super::{derive_seed, stream, LearnError, Learner};
use crate::sim::cannon::{self, Cannon};
use crate::sim::Task;
use metaprim_core::Rng;
use rayon::prelude::*;

/// Which learner a study runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Algo {
    /// CrKR (paper sec. 2.3).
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

impl Algo {
    /// The name used on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Crkr => "crkr",
            Self::Rwr => "rwr",
            Self::Fd => "fd",
            Self::GprPrior => "gpr-prior",
            Self::GprFinal => "gpr-final",
        }
    }
}

/// The scalar type the CrKR learner computes in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Scalar {
    /// f64 (host default).
    #[default]
    F64,
    /// f32 (the board's scalar).
    F32,
}

/// Everything that defines a study; recorded in `summary.json`.
#[derive(Clone, Debug, PartialEq)]
pub struct Spec {
    /// The learner.
    pub algo: Algo,
    /// Independent runs.
    pub runs: usize,
    /// Shots per run (for GPR: demonstrations).
    pub shots: u64,
    /// User seed.
    pub seed: u64,
    /// Test states.
    pub test_states: usize,
    /// CrKR options (also the teacher of `gpr-final`).
    pub crkr: CrkrOptions,
    /// CrKR scalar.
    pub scalar: Scalar,
    /// Choose CrKR bandwidths by cross-validation before the runs (default `true`, the paper's
    /// way; `false` uses `crkr.bandwidths` as given).
    pub cv: bool,
    /// RWR options.
    pub rwr: RwrConfig,
    /// FD options.
    pub fd: FdConfig,
    /// GPR noise variance σ_n².
    pub gp_noise: f64,
    /// Shots of the CrKR teacher run of `gpr-final`.
    pub teacher_shots: u64,
    /// Optional label for the `algo` column (defaults to the learner's name).
    pub label: Option<String>,
}

impl Spec {
    /// Defaults for `algo`.
    pub fn new(algo: Algo, runs: usize, shots: u64, seed: u64) -> Self {
        Self {
            algo,
            runs,
            shots,
            seed,
            test_states: 25,
            crkr: CrkrOptions::default(),
            scalar: Scalar::F64,
            cv: true,
            rwr: RwrConfig::default(),
            fd: FdConfig::default(),
            gp_noise: 0.1,
            teacher_shots: 10_000,
            label: None,
        }
    }
}

/// The per-state physical optimum over γ of a test set.
#[derive(Clone, Debug, PartialEq)]
pub struct Optimum {
    /// Best meta-parameters per test state.
    pub meta: Vec<[f64; 2]>,
    /// Best cost per test state.
    pub cost: Vec<f64>,
    /// Mean of `cost`: the test cost no learner can beat.
    pub mean: f64,
}

/// Computes the per-state optimum of the cannon for each test state (see [`cannon::optimum`]).
pub fn optimum_for(test: &TestSet) -> Optimum {
    let r: Vec<([f64; 2], f64)> = test
        .states
        .iter()
        .map(|s| cannon::optimum([s[0], s[1]]))
        .collect();
    let cost: Vec<f64> = r.iter().map(|x| x.1).collect();
    Optimum {
        meta: r.iter().map(|x| x.0).collect(),
        mean: cost.iter().sum::<f64>() / cost.len() as f64,
        cost,
    }
}

/// The result of a study.
#[derive(Clone, Debug, PartialEq)]
pub struct Study {
    /// What was run (after cross-validation: with the chosen bandwidths).
    pub spec: Spec,
    /// The `algo` column.
    pub label: String,
    /// Seed of the test set.
    pub test_seed: u64,
    /// The test set.
    pub test: TestSet,
    /// Its optimum.
    pub optimum: Optimum,
    /// Cross-validation result: (chosen bandwidths, LOO error), if run.
    pub cv: Option<(Vec<f64>, f64)>,
    /// One learning curve per run.
    pub curves: Vec<Vec<CurvePoint>>,
}

/// The initial example of the cannon as learner input.
pub fn cannon_initial() -> InitialExample {
    let (s, g, c) = cannon::initial_example();
    InitialExample {
        state: s.to_vec(),
        meta: g.to_vec(),
        cost: c,
    }
}

fn make_crkr(
    opts: &CrkrOptions,
    scalar: Scalar,
    seed: u64,
) -> Result<Box<dyn Learner>, LearnError> {
    let init = cannon_initial();
    Ok(match scalar {
        Scalar::F64 => Box::new(CrkrLearner::<f64>::new(opts, &init, seed)?),
        Scalar::F32 => Box::new(CrkrLearner::<f32>::new(opts, &init, seed)?),
    })
}

/// Builds the learner of run `run` (for `gpr-final` this runs the CrKR teacher first).
pub fn make_learner(spec: &Spec, run: u64) -> Result<Box<dyn Learner>, LearnError> {
    let task = Cannon::new();
    let seed = derive_seed(spec.seed, stream::LEARNER, run);
    let init = cannon_initial();
    Ok(match spec.algo {
        Algo::Crkr => make_crkr(&spec.crkr, spec.scalar, seed)?,
        Algo::Rwr => Box::new(Rwr::new(
            spec.rwr.clone(),
            task.state_bounds(),
            &init.meta,
            seed,
        )?),
        Algo::Fd => Box::new(Fd::new(
            spec.fd.clone(),
            task.state_bounds(),
            &init.meta,
            seed,
        )?),
        Algo::GprPrior | Algo::GprFinal => {
            let teacher_seed = derive_seed(spec.seed, stream::TEACHER, run);
            let mut teacher = make_crkr(&spec.crkr, spec.scalar, teacher_seed)?;
            let name = spec.algo.as_str();
            if spec.algo == Algo::GprFinal {
                let mut task = Cannon::new();
                let mut rng = Rng::new(derive_seed(teacher_seed, stream::STATES, 0));
                let empty = TestSet { states: Vec::new() };
                runner::run(
                    &mut task,
                    teacher.as_mut(),
                    &mut rng,
                    spec.teacher_shots,
                    &empty,
                    &|_| {},
                )?;
            }
            Box::new(Gpr::new(
                name,
                teacher,
                spec.crkr.bandwidths.clone(),
                spec.gp_noise,
                init.meta,
            )?)
        }
    })
}

/// Candidate bandwidths for cross-validation: every pair from {0.1, 0.15, 0.2, 0.3, 0.5, 0.8, 1.2}.
pub fn cv_candidates() -> Vec<Vec<f64>> {
    let h = [0.1, 0.15, 0.2, 0.3, 0.5, 0.8, 1.2];
    h.iter()
        .flat_map(|a| h.iter().map(move |b| vec![*a, *b]))
        .collect()
}

/// Runs the CrKR bandwidth cross-validation on 40 states from the CV stream of `seed`.
pub fn cross_validate(seed: u64, lambda: f64) -> Result<(Vec<f64>, f64), LearnError> {
    let task = Cannon::new();
    let set = TestSet::draw(&task, 40, derive_seed(seed, stream::CV, 0));
    let opt: Vec<([f64; 2], f64)> = set
        .states
        .iter()
        .map(|s| cannon::optimum([s[0], s[1]]))
        .collect();
    let targets: Vec<Vec<f64>> = opt.iter().map(|o| o.0.to_vec()).collect();
    let costs: Vec<f64> = opt.iter().map(|o| o.1).collect();
    cross_validate_bandwidths(&set.states, &targets, &costs, lambda, &cv_candidates())
}

/// The default `algo` column of a study: the learner's name (`crkr`, `crkr-f32`, `rwr`,
/// `rwr-buffer`, `fd`, `gpr-prior`, `gpr-final`).
pub fn default_label(spec: &Spec) -> String {
    match (spec.algo, spec.scalar, &spec.rwr.shots) {
        (Algo::Crkr, Scalar::F32, _) => "crkr-f32".into(),
        (Algo::Rwr, _, super::rwr::ShotSet::Buffer { .. }) => "rwr-buffer".into(),
        (a, _, _) => a.as_str().into(),
    }
}

/// Runs a study: R runs in parallel; `progress` receives shot counts as they are done.
pub fn run_study(spec: &Spec, progress: &(dyn Fn(u64) + Sync)) -> Result<Study, LearnError> {
    let mut spec = spec.clone();
    if spec.runs == 0 || spec.test_states == 0 {
        return Err(LearnError::BadConfig(
            "runs and test states must be > 0".into(),
        ));
    }
    let cv = if spec.cv {
        let r = cross_validate(spec.seed, spec.crkr.lambda)?;
        spec.crkr.bandwidths = r.0.clone();
        Some(r)
    } else {
        None
    };
    let task = Cannon::new();
    let test_seed = derive_seed(spec.seed, stream::TEST, 0);
    let test = TestSet::draw(&task, spec.test_states, test_seed);
    let optimum = optimum_for(&test);
    let label = spec.label.clone().unwrap_or_else(|| default_label(&spec));
    let curves: Result<Vec<_>, LearnError> = (0..spec.runs as u64)
        .into_par_iter()
        .map(|r| {
            let mut learner = make_learner(&spec, r)?;
            let mut task = Cannon::new();
            let mut rng = Rng::new(derive_seed(spec.seed, stream::STATES, r));
            runner::run(
                &mut task,
                learner.as_mut(),
                &mut rng,
                spec.shots,
                &test,
                progress,
            )
        })
        .collect();
    Ok(Study {
        spec,
        label,
        test_seed,
        test,
        optimum,
        cv,
        curves: curves?,
    })
}

/// The first evaluated shot count from which the curve stays within `(1 + frac) · optimum`
/// (`None` if its last point is not within).
pub fn shots_to_within(curve: &[CurvePoint], optimum_mean: f64, frac: f64) -> Option<u64> {
    let lim = optimum_mean * (1.0 + frac);
    let mut first = None;
    for p in curve {
        if p.test_cost <= lim {
            first.get_or_insert(p.shots);
        } else {
            first = None;
        }
    }
    first
}
