//! # metaprim-study
//!
//! The one study runner for every task and every learner: R independent runs of Algorithm 1
//! (paper sec. 2.3), each evaluating the mean policy at the task's evaluation points; each
//! task's evaluation protocol ([`Protocol`]: its evaluation points, evaluator, summary and tuned
//! learner defaults, in [`cannon`], [`darts`], [`table_tennis`], [`throw_game`]), checkpoints
//! ([`checkpoint`]) and the result files ([`files`]). It writes no plots and knows no command
//! line; it is the only crate that sees both tasks (`metaprim-tasks`) and learners
//! (`metaprim-learners`).
//!
//! One run `r`, for learning episodes j = 0..N:
//! - [`Task::begin_episode`]`(j, N)` (the Kuka's drift);
//! - at the task's evaluation points ([`Protocol::eval_points`]) the protocol evaluates the mean
//!   policy ([`Protocol::evaluate`]: the cannon's test set, a darts game);
//! - then (j < N) one learning episode: a state ([`choose_state`], the first of these ways
//!   that applies: the protocol's own chooser, [`Protocol::choose_state`], e.g. the throwing
//!   game's strategy level; the learner's proposal, e.g. finite differences re-using a batch of
//!   states; active learning, the candidate of largest variance; or drawn by the task from the
//!   run's state stream), meta-parameters sampled by the learner (as the robot executes them,
//!   [`Protocol::execute_meta`]), the episode, the learner observes the outcome, and the
//!   protocol sees it ([`Protocol::observed`]). Every episode counts, also those a learner does
//!   not store.
//! - A protocol may end a run before N episodes ([`StateChoice::EndRun`]: the game after its
//!   last game); the run then ends with one more evaluation.
//!
//! Seeds ([`derive_seed`]): run r draws its learning states from `(seed, STATES, r)` and its
//! learner uses `(seed, LEARNER, r)`; the task of run r is built by the caller's factory from the
//! study seed and r (the cannon's test set comes from `(seed, TEST, 0)`, which no run learns
//! from; darts noise from `(seed, NOISE, r)` and `(seed, GAME_NOISE, r)`). The teacher of
//! `gpr-final` runs on its own task with states from `(derive_seed(seed, TEACHER, r), STATES, 0)`.
//! Runs are independent, so executing them in parallel (rayon) cannot change a number.

#![deny(missing_docs)]

pub mod cannon;
pub mod checkpoint;
pub mod darts;
pub mod files;
pub mod registry;

pub mod objective;
pub mod table_tennis;
pub mod throw_game;

use checkpoint::{Checkpointer, PartialRun, RunSlot};
use metaprim_core::Rng;
use metaprim_episode::{derive_seed, stream};
use metaprim_learners::crkr::cross_validate_bandwidths;
use metaprim_learners::{self as learn, ConfigError, LearnError, Learner, LearnerSpec, TaskInfo};
pub use metaprim_tasks::{draw_states, Outcome, Task};
use rayon::prelude::*;
use serde::de::DeserializeOwned;
use serde::Serialize;

/// One evaluation of the mean policy: its rows in `curve.csv`.
pub trait Evaluation: Clone + Send + Sync {
    /// The header line of `curve.csv` (without the newline).
    const CURVE_HEADER: &'static str;
    /// Appends this evaluation's rows (each ending in a newline) for learner `algo`, run `run`.
    fn curve_rows(&self, algo: &str, run: usize, out: &mut String);
}

/// A task's evaluation protocol: when and how a study evaluates the mean policy on it, and what
/// its `summary.json` says. The task (`metaprim-tasks`) is the environment; this is the
/// experiment run on it, implemented here for each task so that tasks never see a learner.
pub trait Protocol: Task {
    /// One evaluation's record.
    type Eval: Evaluation;
    /// The learning episodes after which the mean policy is evaluated, for a run of `episodes`:
    /// sorted, without duplicates, ending at `episodes` (and starting at 0, but for a protocol
    /// that evaluates only where its run ends: the throwing game).
    fn eval_points(&self, episodes: u64) -> Vec<u64>;
    /// Evaluates the learner's mean policy ([`Learner::predict`]) after `episode` learning
    /// episodes.
    fn evaluate(
        &mut self,
        policy: &mut dyn Learner,
        episode: u64,
    ) -> Result<Self::Eval, LearnError>;
    /// The task's `summary.json` of a finished study (the fields its module documents).
    fn summary(&self, study: &StudyRecord<Self::Eval>) -> serde_json::Value;
    /// The experiment's own choice of the next learning state, asked first before every
    /// learning episode ([`choose_state`]): the throwing game's strategy level picks the target
    /// to aim at from the score and the learner's policies ([`throw_game::ThrowGame`]). The
    /// default, [`StateChoice::Runner`], leaves the choice to the runner's other ways.
    fn choose_state(
        &mut self,
        _learner: &mut dyn Learner,
        _state: &mut [f64],
    ) -> Result<StateChoice, LearnError> {
        Ok(StateChoice::Runner)
    }
    /// The learner's sampled meta-parameters as the robot will execute them (e.g. clamped into
    /// its limits): the episode runs them and the learner observes them. Called between
    /// [`Learner::sample`] and [`Task::run`]; the default keeps them as sampled.
    fn execute_meta(&mut self, _meta: &mut [f64]) -> Result<(), LearnError> {
        Ok(())
    }
    /// Called after the learner observed a learning episode (`state`, the executed `meta`, the
    /// task's `outcome`), for a protocol that keeps its own record of the episodes (the game's
    /// score and throws). The default does nothing.
    fn observed(
        &mut self,
        _learner: &mut dyn Learner,
        _state: &[f64],
        _meta: &[f64],
        _outcome: &Outcome<Self::Info>,
    ) -> Result<(), LearnError> {
        Ok(())
    }
}

/// What [`Protocol::choose_state`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StateChoice {
    /// Nothing: the runner chooses (the learner's proposal, active learning or a drawn state).
    Runner,
    /// The state is written.
    Chosen,
    /// The run is over before its episode budget (the game played its last game): no further
    /// episode; the runner evaluates once more and ends the run.
    EndRun,
}

/// Everything that defines a study besides the task; recorded in `summary.json`.
#[derive(Clone, Debug, PartialEq)]
pub struct StudySpec {
    /// Independent runs.
    pub runs: usize,
    /// Learning episodes per run (shots, rollouts; for GPR: demonstrations).
    pub episodes: u64,
    /// User seed.
    pub seed: u64,
    /// The learner and its options.
    pub learner: LearnerSpec,
    /// Label of the `algo` column (default: [`LearnerSpec::label`]).
    pub label: Option<String>,
    /// Where each of the learner's options came from, as `summary.json`'s `"settings"`
    /// ([`metaprim_learners::options`]); empty for a spec built in code (then not written).
    pub settings: metaprim_learners::options::Settings,
}

/// One run's record.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunRecord<E> {
    /// The evaluations: (learning episodes done, record), in order.
    pub evals: Vec<(u64, E)>,
    /// The learning episodes' costs: how many ran, the first and the most recent
    /// [`KEPT_COSTS`] (bounded, however long the run).
    pub episode_costs: EpisodeCosts,
    /// Simulation steps the run's task took ([`Task::steps`]).
    pub steps: u64,
}

/// How many of a run's first and of its most recent learning-episode costs it keeps: what the
/// protocols report (darts' rollout cost over the first and the last 100 rollouts).
pub const KEPT_COSTS: usize = 100;

/// A run's learning-episode costs as its record and its checkpoint keep them: their count, the
/// first [`KEPT_COSTS`] and the most recent [`KEPT_COSTS`]. Bounded (at most 1.6 kB of costs),
/// so a checkpoint no longer grows by 8 bytes per episode (issue 24); the costs in between
/// live only in the episodes that made them.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeCosts {
    count: u64,
    first: Vec<f64>,
    last: std::collections::VecDeque<f64>,
}

impl EpisodeCosts {
    /// Records the next episode's cost.
    pub fn push(&mut self, cost: f64) {
        self.count += 1;
        if self.first.len() < KEPT_COSTS {
            self.first.push(cost);
        }
        if self.last.len() == KEPT_COSTS {
            self.last.pop_front();
        }
        self.last.push_back(cost);
    }

    /// The learning episodes recorded.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The costs of the first `min(count, KEPT_COSTS)` episodes, in order.
    pub fn first(&self) -> &[f64] {
        &self.first
    }

    /// The costs of the last `min(count, KEPT_COSTS)` episodes, in order.
    pub fn last(&self) -> impl Iterator<Item = f64> + '_ {
        self.last.iter().copied()
    }
}

/// The result of a study.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyRecord<E> {
    /// What was run (after cross-validation: with the chosen bandwidths).
    pub spec: StudySpec,
    /// The `algo` column.
    pub label: String,
    /// Cross-validation result: (chosen bandwidths, LOO error), if run.
    pub cv: Option<(Vec<f64>, f64)>,
    /// One record per run.
    pub runs: Vec<RunRecord<E>>,
}

impl<E: Evaluation> StudyRecord<E> {
    /// The study's `curve.csv` text (header, then every run's evaluation rows).
    pub fn curve_csv(&self) -> String {
        curve_csv(&[self])
    }
}

/// The `curve.csv` text of several studies of one task (one header, their rows in order).
pub fn curve_csv<E: Evaluation>(studies: &[&StudyRecord<E>]) -> String {
    let mut s = String::from(E::CURVE_HEADER);
    s.push('\n');
    for st in studies {
        for (r, run) in st.runs.iter().enumerate() {
            for (_, e) in &run.evals {
                e.curve_rows(&st.label, r, &mut s);
            }
        }
    }
    s
}

/// Builds the task of run `r` of a study (seeded from the study's seed and `r`).
pub type TaskFactory<'a, T> = dyn Fn(u64) -> Result<T, LearnError> + Sync + 'a;

/// Builds the learner of run `r`: `(spec, task, run) -> learner`. [`learn::make_learner`] by
/// default; a board link passes its own ([`metaprim_learners::remote::factory`]).
pub type LearnerFactory<'a> =
    dyn Fn(&LearnerSpec, &TaskInfo, u64) -> Result<Box<dyn Learner>, LearnError> + Sync + 'a;

/// Runs `episodes` learning episodes of `learner` on `task` without evaluating (a teacher's run).
pub fn teach<T: Protocol>(
    task: &mut T,
    learner: &mut dyn Learner,
    state_rng: &mut Rng,
    episodes: u64,
) -> Result<(), LearnError> {
    let mut state = vec![0.0; task.state_dim()];
    let mut meta = vec![0.0; task.meta_dim()];
    for _ in 0..episodes {
        if episode(task, learner, state_rng, &mut state, &mut meta)?.is_none() {
            break;
        }
    }
    Ok(())
}

/// One learning episode; its cost, or `None` when the protocol ended the run instead
/// ([`StateChoice::EndRun`]).
fn episode<T: Protocol>(
    task: &mut T,
    learner: &mut dyn Learner,
    state_rng: &mut Rng,
    state: &mut [f64],
    meta: &mut [f64],
) -> Result<Option<f64>, LearnError> {
    if choose_state(task, learner, state_rng, state, meta)? == StateChoice::EndRun {
        return Ok(None);
    }
    learner.sample(state, meta)?;
    task.execute_meta(meta)?;
    let o = task.run(state, meta)?;
    learner.observe(state, meta, &o.feedback())?;
    task.observed(learner, state, meta, &o)?;
    Ok(Some(o.cost))
}

/// Chooses the next learning state into `state`, the first of these ways that applies: the
/// protocol's own chooser ([`Protocol::choose_state`]: the throwing game's strategy level,
/// which may also end the run), the learner's proposal ([`Learner::propose_state`]: finite
/// differences), active learning ([`Learner::active_candidates`]: the candidate of largest
/// variance), or a state drawn by the task from the run's state stream ([`Task::draw_state`]).
/// `meta` is scratch space. Returns [`StateChoice::Chosen`] or [`StateChoice::EndRun`].
pub fn choose_state<T: Protocol>(
    task: &mut T,
    learner: &mut dyn Learner,
    state_rng: &mut Rng,
    state: &mut [f64],
    meta: &mut [f64],
) -> Result<StateChoice, LearnError> {
    match task.choose_state(learner, state)? {
        StateChoice::Runner => {}
        c => return Ok(c),
    }
    if !learner.propose_state(state) {
        match learner.active_candidates() {
            Some(m) => choose_active(task, learner, state_rng, m, state, meta)?,
            None => task.draw_state(state_rng, state),
        }
    }
    Ok(StateChoice::Chosen)
}

/// Active learning (`--active M`; paper sec. 2.4 and 3.4: "we could choose the next target ...
/// by picking states with large variances"): draws `m` candidate states from the task's
/// distribution (`m` draws of the run's state stream) and leaves in `state` the one whose
/// predictive variance σ²(s) is largest; ties go to the earliest. The largest, not a draw in
/// proportion to σ²: the candidates already come from the task's distribution, so the arg-max
/// keeps its support and the choice needs no extra random number (a board run and an
/// in-process run then draw the same states). Costs `m` predictions per episode (on a board,
/// `m` Predict requests; `summary.json` records `m` as the learner option `active`).
fn choose_active<T: Protocol>(
    task: &mut T,
    learner: &mut dyn Learner,
    state_rng: &mut Rng,
    m: u32,
    state: &mut [f64],
    meta: &mut [f64],
) -> Result<(), LearnError> {
    let mut cand = vec![0.0; state.len()];
    let mut best = f64::NEG_INFINITY;
    for _ in 0..m.max(1) {
        task.draw_state(state_rng, &mut cand);
        let var = learner
            .predict_with_variance(&cand, meta)?
            .ok_or(ConfigError::NoVariance)?;
        if var > best {
            best = var;
            state.copy_from_slice(&cand);
        }
    }
    if best == f64::NEG_INFINITY {
        // Every variance was NaN: keep the last candidate rather than a stale state.
        state.copy_from_slice(&cand);
    }
    Ok(())
}

/// Runs Algorithm 1 for `episodes` episodes on one task and returns the run's record;
/// `progress` gets the number of episodes done since its last call (every 1024 and at the end).
pub fn run_one<T: Protocol>(
    task: &mut T,
    learner: &mut dyn Learner,
    state_rng: &mut Rng,
    episodes: u64,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<RunRecord<T::Eval>, LearnError> {
    let points = task.eval_points(episodes);
    let out = RunRecord {
        evals: Vec::with_capacity(points.len()),
        episode_costs: EpisodeCosts::default(),
        steps: 0,
    };
    run_from(
        task,
        learner,
        state_rng,
        episodes,
        out,
        progress,
        &mut |_| Ok(()),
    )
}

/// A run between two learning episodes, as [`run_from`]'s hook sees it: `record` holds the
/// evaluations and episode costs so far (`record.episode_costs.count()` episodes done).
pub struct Boundary<'a, T: Protocol> {
    /// The task (its state is that after the episodes done).
    pub task: &'a T,
    /// The learner.
    pub learner: &'a dyn Learner,
    /// The run's state generator.
    pub state_rng: &'a Rng,
    /// The curve so far.
    pub record: &'a RunRecord<T::Eval>,
}

/// [`run_one`] continued from `record` (a run with `record.episode_costs.count()` episodes done
/// and its evaluations up to then; `task`, `learner` and `state_rng` in their state at that
/// point). Before each further episode (not before the first one of this call) `hook` sees the
/// run ([`Boundary`]); an error from it stops the run with that error.
pub fn run_from<T: Protocol>(
    task: &mut T,
    learner: &mut dyn Learner,
    state_rng: &mut Rng,
    episodes: u64,
    mut out: RunRecord<T::Eval>,
    progress: &(dyn Fn(u64) + Sync),
    hook: &mut dyn FnMut(Boundary<'_, T>) -> Result<(), LearnError>,
) -> Result<RunRecord<T::Eval>, LearnError> {
    let points = task.eval_points(episodes);
    let start = out.episode_costs.count();
    let mut next = out.evals.len();
    let mut state = vec![0.0; task.state_dim()];
    let mut meta = vec![0.0; task.meta_dim()];
    let mut pending = 0u64;
    for j in start..=episodes {
        if j > start {
            hook(Boundary {
                task: &*task,
                learner: &*learner,
                state_rng: &*state_rng,
                record: &out,
            })?;
        }
        task.begin_episode(j, episodes);
        if points.get(next) == Some(&j) {
            out.evals.push((j, task.evaluate(learner, j)?));
            next += 1;
        }
        if j == episodes {
            break;
        }
        let Some(c) = episode(task, learner, state_rng, &mut state, &mut meta)? else {
            // The protocol ended the run before its budget: evaluate once more, and count the
            // budget left as done (a progress bar over the budget then completes).
            if out.evals.last().map(|e| e.0) != Some(j) {
                out.evals.push((j, task.evaluate(learner, j)?));
            }
            pending += episodes - j;
            break;
        };
        out.episode_costs.push(c);
        pending += 1;
        if pending == 1024 {
            progress(pending);
            pending = 0;
        }
    }
    progress(pending);
    out.steps = task.steps();
    Ok(out)
}

/// What a learner may know of a task: dimensions, state range, demonstrations, limits.
pub fn task_info<T: Protocol>(task: &T) -> TaskInfo {
    TaskInfo {
        name: task.name(),
        state_bounds: task.state_bounds().to_vec(),
        meta_dim: task.meta_dim(),
        demonstrations: task.demonstrations().to_vec(),
        meta_limits: task.meta_limits().to_vec(),
    }
}

/// Runs a study: `spec.runs` runs in parallel, the tasks from `make_task`, the learners from
/// `make_learner`; `progress` receives episode counts as they are done.
///
/// When `spec.learner.cv` is set, the CrKR bandwidths are first chosen by cross-validation on
/// 40 states of the `(seed, CV, 0)` stream against the task's per-state optimum (a task without
/// one refuses; see [`cross_validate`]).
pub fn run_study<T: Protocol>(
    spec: &StudySpec,
    make_task: &TaskFactory<'_, T>,
    make_learner: &LearnerFactory<'_>,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<StudyRecord<T::Eval>, LearnError> {
    run_study_with(spec, make_task, make_learner, progress, &|_, run| {
        run(Start {
            from: None,
            hook: &|_, _| Ok(()),
        })
    })
}

/// [`run_study`] with the runs checkpointed as study `index` of `ck` ([`checkpoint`]): runs
/// done there are taken as they are, partial ones continue from their snapshot, the others
/// start. While a run goes on, its state is put into `ck` whenever a periodic checkpoint is
/// due, and when it is done. On SIGINT or SIGTERM every run puts its state and stops: the
/// result is [`LearnError::Interrupted`], with the checkpoint written.
pub fn run_study_checkpointed<T: Protocol>(
    spec: &StudySpec,
    make_task: &TaskFactory<'_, T>,
    make_learner: &LearnerFactory<'_>,
    progress: &(dyn Fn(u64) + Sync),
    ck: &Checkpointer<T::Eval>,
    index: usize,
) -> Result<StudyRecord<T::Eval>, LearnError>
where
    T::Eval: Serialize + DeserializeOwned,
{
    let episodes = spec.episodes;
    let r = run_study_with(spec, make_task, make_learner, progress, &|r, run| {
        let slot = ck.slot(index, r as usize);
        if let RunSlot::Done(rec) = slot {
            progress(episodes);
            return Ok(rec);
        }
        if let Some(sig) = ck.signal() {
            return Err(LearnError::Interrupted(sig));
        }
        let rec = run(Start {
            from: match slot {
                RunSlot::Partial(p) => Some(p),
                _ => None,
            },
            hook: &|b: Boundary<'_, T>, seen: &mut u64| {
                let sig = ck.signal();
                if sig.is_some() || ck.due(seen) {
                    if let (Some(learner), Some(task)) = (b.learner.snapshot(), b.task.save_state())
                    {
                        let p = PartialRun {
                            episode: b.record.episode_costs.count(),
                            evals: b.record.evals.clone(),
                            episode_costs: b.record.episode_costs.clone(),
                            state_rng: b.state_rng.clone(),
                            learner,
                            task,
                        };
                        ck.put(index, r as usize, RunSlot::Partial(p))?;
                    }
                }
                sig.map_or(Ok(()), |s| Err(LearnError::Interrupted(s)))
            },
        })?;
        ck.put(index, r as usize, RunSlot::Done(rec.clone()))?;
        Ok(rec)
    });
    if let Err(LearnError::Interrupted(sig)) = r {
        ck.write()?;
        return Err(LearnError::Interrupted(sig));
    }
    r
}

/// Where one run of `run_study_with` starts, and what it calls between episodes.
pub struct Start<'a, T: Protocol> {
    /// The checkpointed state to continue from (`None`: from the first episode).
    pub from: Option<PartialRun<T::Eval>>,
    /// Called between episodes with the run and the periodic checkpoint tick it last saw.
    #[allow(clippy::type_complexity)]
    pub hook: &'a (dyn Fn(Boundary<'_, T>, &mut u64) -> Result<(), LearnError> + Sync),
}

/// Runs one run `r` from a [`Start`].
pub type RunFn<'a, T> =
    dyn FnOnce(Start<'_, T>) -> Result<RunRecord<<T as Protocol>::Eval>, LearnError> + 'a;

/// A checkpoint's say in each run: `wrap(r, run)` decides how run `r` goes (taken from a
/// checkpoint, or `run` from a [`Start`]).
pub type RunWrap<'a, T> = dyn Fn(u64, Box<RunFn<'_, T>>) -> Result<RunRecord<<T as Protocol>::Eval>, LearnError>
    + Sync
    + 'a;

fn run_study_with<T: Protocol>(
    spec: &StudySpec,
    make_task: &TaskFactory<'_, T>,
    make_learner: &LearnerFactory<'_>,
    progress: &(dyn Fn(u64) + Sync),
    wrap: &RunWrap<'_, T>,
) -> Result<StudyRecord<T::Eval>, LearnError> {
    let mut spec = spec.clone();
    if spec.runs == 0 || spec.episodes == 0 {
        return Err(ConfigError::EmptyStudy.into());
    }
    let cv = if spec.learner.cv {
        let mut task = make_task(0)?;
        let r = cross_validate(&mut task, spec.seed, spec.learner.crkr.lambda)?;
        spec.learner.crkr.bandwidths = r.0.clone();
        Some(r)
    } else {
        None
    };
    let label = spec.label.clone().unwrap_or_else(|| spec.learner.label());
    let spec_ref = &spec;
    let runs: Result<Vec<_>, LearnError> = (0..spec.runs as u64)
        .into_par_iter()
        .map(|r| {
            wrap(
                r,
                Box::new(move |start: Start<'_, T>| {
                    let mut task = make_task(r)?;
                    let info = task_info(&task);
                    let mut learner = make_learner(&spec_ref.learner, &info, r)?;
                    let mut rng = Rng::new(derive_seed(spec_ref.seed, stream::STATES, r));
                    let points = task.eval_points(spec_ref.episodes);
                    let mut record = RunRecord {
                        evals: Vec::with_capacity(points.len()),
                        episode_costs: EpisodeCosts::default(),
                        steps: 0,
                    };
                    if let Some(p) = start.from {
                        learner.restore(&p.learner)?;
                        task.restore_state(&p.task)?;
                        rng = p.state_rng;
                        record.evals = p.evals;
                        record.episode_costs = p.episode_costs;
                        progress(p.episode);
                    }
                    let mut seen = 0u64;
                    run_from(
                        &mut task,
                        learner.as_mut(),
                        &mut rng,
                        spec_ref.episodes,
                        record,
                        progress,
                        &mut |b| (start.hook)(b, &mut seen),
                    )
                }),
            )
        })
        .collect();
    Ok(StudyRecord {
        spec,
        label,
        cv,
        runs: runs?,
    })
}

/// The in-process learner factory of a study with seed `seed` over tasks from `make_task`:
/// [`learn::make_learner`] seeded with `(seed, LEARNER, r)`; `gpr-final`'s CrKR teacher learns
/// first on its own task (see the module docs).
pub fn in_process<'a, T: Protocol>(
    seed: u64,
    make_task: &'a TaskFactory<'a, T>,
) -> impl Fn(&LearnerSpec, &TaskInfo, u64) -> Result<Box<dyn Learner>, LearnError> + Sync + 'a {
    move |spec: &LearnerSpec, info: &TaskInfo, r: u64| {
        let learner_seed = derive_seed(seed, stream::LEARNER, r);
        let teacher_seed = derive_seed(seed, stream::TEACHER, r);
        let mut teach_on_task = |l: &mut dyn Learner, n: u64| -> Result<(), LearnError> {
            let mut task = make_task(r)?;
            let mut rng = Rng::new(derive_seed(teacher_seed, stream::STATES, 0));
            teach(&mut task, l, &mut rng, n)
        };
        learn::make_learner(spec, info, learner_seed, teacher_seed, &mut teach_on_task)
    }
}

/// Shot counts at which a run is evaluated on a log scale: 0 (the initial policy), then about
/// 20 per decade, log-spaced and rounded, always including `episodes`. Sorted, no duplicates.
pub fn log_points(episodes: u64) -> Vec<u64> {
    let mut v = vec![0u64];
    let per_decade = 20.0;
    let mut i = 0.0f64;
    loop {
        let n = 10f64.powf(i / per_decade).round() as u64;
        if n >= episodes {
            break;
        }
        if v.last() != Some(&n) {
            v.push(n);
        }
        i += 1.0;
    }
    if v.last() != Some(&episodes) {
        v.push(episodes);
    }
    v
}

/// Every `every` episodes, and at `episodes`.
pub fn every_points(episodes: u64, every: u64) -> Vec<u64> {
    let every = every.max(1);
    (0..=episodes)
        .filter(|j| j % every == 0 || *j == episodes)
        .collect()
}

/// Mean cost of the learner's mean policy over `states`.
pub fn mean_policy_cost<T: Protocol>(
    task: &mut T,
    learner: &mut dyn Learner,
    states: &[Vec<f64>],
) -> Result<f64, LearnError> {
    let mut meta = vec![0.0; task.meta_dim()];
    let mut sum = 0.0;
    for s in states {
        learner.predict(s, &mut meta)?;
        sum += task.run(s, &meta)?.cost;
    }
    Ok(sum / states.len().max(1) as f64)
}

/// Candidate bandwidths for cross-validation: every pair from {0.1, 0.15, 0.2, 0.3, 0.5, 0.8, 1.2}
/// (for a state of dimension d: every d-tuple).
pub fn cv_candidates(state_dim: usize) -> Vec<Vec<f64>> {
    let h = [0.1, 0.15, 0.2, 0.3, 0.5, 0.8, 1.2];
    let mut out: Vec<Vec<f64>> = vec![Vec::new()];
    for _ in 0..state_dim {
        out = out
            .into_iter()
            .flat_map(|p| {
                h.iter().map(move |x| {
                    let mut q = p.clone();
                    q.push(*x);
                    q
                })
            })
            .collect();
    }
    out
}

/// Chooses CrKR bandwidths by leave-one-out cross-validation on 40 states of the `(seed, CV, 0)`
/// stream against the task's per-state optimum ([`cross_validate_bandwidths`]). A task without
/// an optimum is refused.
pub fn cross_validate<T: Protocol>(
    task: &mut T,
    seed: u64,
    lambda: f64,
) -> Result<(Vec<f64>, f64), LearnError> {
    let states = draw_states(task, 40, derive_seed(seed, stream::CV, 0));
    let mut targets = Vec::with_capacity(states.len());
    let mut costs = Vec::with_capacity(states.len());
    for s in &states {
        let o = task
            .optimum(s)
            .ok_or(ConfigError::NoOptimum { task: task.name() })?;
        targets.push(o.meta);
        costs.push(o.cost);
    }
    let candidates = cv_candidates(task.state_dim());
    cross_validate_bandwidths(
        &states,
        &targets,
        &costs,
        &vec![1.0; costs.len()],
        lambda,
        &candidates,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_points_are_log_spaced_and_end_at_episodes() {
        let p = log_points(10_000);
        assert_eq!(p[0], 0);
        assert_eq!(*p.last().unwrap(), 10_000);
        assert!(p.windows(2).all(|w| w[0] < w[1]));
        assert!(p.len() > 70 && p.len() < 100, "{}", p.len());
        assert_eq!(log_points(0), vec![0]);
        assert_eq!(log_points(1), vec![0, 1]);
    }

    /// A run keeps its first and its most recent [`KEPT_COSTS`] costs and the count, whatever
    /// its length: the darts' windows read the same numbers as from every cost.
    #[test]
    fn episode_costs_keep_the_first_and_the_last_only() {
        let mut c = EpisodeCosts::default();
        for i in 0..250 {
            c.push(f64::from(i));
        }
        assert_eq!(c.count(), 250);
        let all: Vec<f64> = (0..250).map(f64::from).collect();
        assert_eq!(c.first(), &all[..KEPT_COSTS]);
        assert_eq!(c.last().collect::<Vec<_>>(), all[250 - KEPT_COSTS..]);
        let mut short = EpisodeCosts::default();
        short.push(1.0);
        short.push(2.0);
        assert_eq!(short.first(), &[1.0, 2.0]);
        assert_eq!(short.last().collect::<Vec<_>>(), vec![1.0, 2.0]);
    }

    #[test]
    fn every_points_include_the_end() {
        assert_eq!(every_points(25, 10), vec![0, 10, 20, 25]);
        assert_eq!(every_points(20, 10), vec![0, 10, 20]);
    }

    #[test]
    fn cv_candidates_cover_every_tuple() {
        let c = cv_candidates(2);
        assert_eq!(c.len(), 49);
        assert_eq!(c[0], vec![0.1, 0.1]);
        assert_eq!(c[1], vec![0.1, 0.15]);
    }
}
