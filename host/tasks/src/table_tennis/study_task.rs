//! The table-tennis task of one study run: [`TtTask`], the [`Task`] a study runner drives
//! (its evaluation protocol is the study crate's).
//!
//! **Episodes.** [`Task::draw_state`] draws a serve from the gun ([`super::serve`]), keeps it,
//! and returns its noisy observed state ([`super::task::observe`]); [`Task::run`] at exactly
//! (bit for bit) that state plays the kept, *true* serve: the learner sees only the noisy
//! state, the ball flies as served. At any other state (a caller's arbitrary state) `run`
//! plays a serve *reconstructed from the state without noise*: the state is taken as the true
//! ball above the net, flown backwards (RK4, 1 ms steps) to the gun's plane
//! [`super::serve::GUN_Y_M`] and served from there ([`reconstruct_serve`]); a state that gives
//! no playable serve is refused ([`TaskError::NoOutcome`]).
//!
//! **Feedback.** The cost is the paper's c = ‖b(t_hit) − p(t_hit)‖ (at least [`MIN_COST_M`], as
//! CrKR needs c > 0); `accepted` is the hit, so CrKR with `Acceptance::InRange` updates only on
//! hits, as in the paper: misses are counted (they are episodes), not stored.
//!
//! **Test serves.** [`TEST_SERVES`] serves drawn once per study, with their observed (noisy)
//! states, from the `(seed, TEST, 0)` stream that no run learns from ([`TtTask::test_serves`]).
//!
//! **Steps.** [`Task::steps`] counts the simulation's steps of every episode and evaluation
//! ([`TtOutcome::steps`]: the stroke's ≤ 1 ms steps from the launch to the end of the contact
//! window).

use super::movement::{HitMeta, META_DIM};
use super::serve::{Serve, GUN_Y_M};
use super::task::{OBS_SIGMA_POS_M, OBS_SIGMA_VEL_M_S};
use super::{TableTennis, TtError, TtOutcome, STATE_DIM};
use crate::{Outcome, Sample, Task, TaskError};
use metaprim_core::Rng;
use metaprim_episode::{derive_seed, stream};

/// Serves of the evaluation set (the 25).
pub const TEST_SERVES: usize = 25;
/// Smallest cost an episode or a demonstration reports, m (CrKR needs c > 0).
///
/// **It is the cost of all five demonstrations.** Their replays through the DMPs put the
/// paddle's centre on the ball's path at t_hit to better than 1 µm (the hitting DMP's goal
/// trajectory *is* the demonstrated quintic, and the inverse kinematics is exact to 1e-5 m at
/// the pose and better along the path), so each replay's cost is below this floor and
/// `summary.json` lists 1e-6 for every demonstration. In CrKR's cost regularization (λC on the
/// diagonal, paper eq. 6) the five strokes are then nearly exact data: a later hit with a cost
/// of 1-5 cm weighs about 10⁴ times less at the same state, and the policy's variance at a
/// demonstration's state is about k(s,s) + λ − kᵀ(K + λC)⁻¹k ≈ λ, the text formula's floor.
/// That matches the paper's "five successful strokes", which it treats as good examples; a
/// floor at a hit's typical cost (a few cm) would let the first hits pull the policy away
/// from the demonstrations faster. Learning episodes never reach the floor (their costs are
/// mm to dm).
pub const MIN_COST_M: f64 = 1e-6;

/// The spread of the learning states: per state dimension `[x, y, z, vx, vy, vz]` the standard
/// deviation of the true ball above the net over the gun's distribution, measured on 2000 serves
/// (`serve_spread_report` in this file's tests), with the observation noise added in
/// quadrature (σ 1 cm, 5 cm/s). `y` is 0 for every serve (the net's plane): its spread is the
/// noise alone.
pub const STATE_SPREAD: [f64; STATE_DIM] = [0.1319, 0.0100, 0.0972, 0.1878, 0.5416, 0.3515];

/// Flies the ball backwards from `state` (its position and velocity above the net) to the
/// gun's plane and returns the serve launched from there (module docs). Errors: a state whose
/// ball does not move towards the robot or is not above the net ([`TtError::BadServe`]),
/// non-finite values ([`TtError::NotFinite`]), and whatever [`Serve::from_launch`] refuses.
pub fn reconstruct_serve(tt: &TableTennis, state: &[f64; STATE_DIM]) -> Result<Serve, TtError> {
    if !state.iter().all(|v| v.is_finite()) {
        return Err(TtError::NotFinite);
    }
    if state[4] >= 0.0 {
        return Err(TtError::BadServe);
    }
    let model = tt.config().ball;
    let mut b = *state;
    // At 1 m/s or faster towards the robot the gun's plane is at most 1.6 s back.
    for _ in 0..1600 {
        if b[1] >= GUN_Y_M {
            return Serve::from_launch(&model, &b);
        }
        b = model.rk4(&b, -1e-3);
        if !b.iter().all(|v| v.is_finite()) {
            return Err(TtError::NotFinite);
        }
    }
    Err(TtError::BadServe)
}

/// Per state dimension the standard deviation of the true ball above the net over `n` serves
/// of `tt`'s gun (seed 99), with the observation noise added in quadrature: how
/// [`STATE_SPREAD`] was measured.
pub fn measured_spread(tt: &TableTennis, n: usize) -> [f64; STATE_DIM] {
    let mut rng = Rng::new(99);
    let v: Vec<[f64; STATE_DIM]> = (0..n)
        .filter_map(|_| tt.draw_serve(&mut rng).ok().map(|s| *s.at_net()))
        .collect();
    let k = v.len().max(1) as f64;
    core::array::from_fn(|i| {
        let m = v.iter().map(|s| s[i]).sum::<f64>() / k;
        let sd = (v.iter().map(|s| (s[i] - m).powi(2)).sum::<f64>() / k).sqrt();
        let noise = if i < 3 {
            OBS_SIGMA_POS_M
        } else {
            OBS_SIGMA_VEL_M_S
        };
        sd.hypot(noise)
    })
}

/// Sweeps of Fig. 14 (the paper's 100).
pub const FIG14_SWEEPS: usize = 100;
/// The table-tennis task of one study run (module docs).
#[derive(Clone, Debug)]
pub struct TtTask {
    tt: TableTennis,
    demos: Vec<Sample>,
    limits: Vec<(f64, f64)>,
    bounds: Vec<(f64, f64)>,
    last: Option<([f64; STATE_DIM], Serve)>,
    test: Vec<(Serve, [f64; STATE_DIM])>,
    eval_every: u64,
    steps: u64,
    /// The run's episodes (from [`Task::begin_episode`]): the last evaluation's.
    episodes: u64,
    /// The base states of the Fig. 14 sweeps.
    sweeps: Vec<[f64; STATE_DIM]>,
}

/// The widest interval of f32 values inside `(lo, hi)`: the robot's limits as a board (f32)
/// holds them, so that a board's clamp and the task's give the same numbers and a run through
/// a link writes the files of `--scalar f32` (the WAM's limits are not f32 numbers; the
/// difference is below 1e-7 rad).
fn f32_inside((lo, hi): (f64, f64)) -> (f64, f64) {
    // `f32::next_up` is newer than the workspace's rust-version (1.85); finite values only.
    fn next_up(f: f32) -> f32 {
        if f == 0.0 {
            f32::from_bits(1)
        } else if f > 0.0 {
            f32::from_bits(f.to_bits() + 1)
        } else {
            f32::from_bits(f.to_bits() - 1)
        }
    }
    let up = |x: f64| {
        let f = x as f32;
        if f64::from(f) < x {
            f64::from(next_up(f))
        } else {
            f64::from(f)
        }
    };
    let down = |x: f64| {
        let f = x as f32;
        if f64::from(f) > x {
            f64::from(-next_up(-f))
        } else {
            f64::from(f)
        }
    };
    (up(lo), down(hi))
}

/// The task error of a simulation error (a study's evaluation runs the simulation too).
pub fn tt_err(e: TtError) -> TaskError {
    match e {
        TtError::NotFinite => TaskError::NotFinite,
        TtError::WrongLength { .. } => TaskError::DimensionMismatch,
        _ => TaskError::NoOutcome,
    }
}

impl TtTask {
    /// The task of a study with seed `seed` on `tt` (built once, cloned per run): its test
    /// serves and their observed states come from `(seed, TEST, 0)`; evaluations every
    /// `eval_every` episodes (≥ 1). Errors: a serve the gun cannot make ([`TtError::BadServe`]).
    pub fn new(tt: TableTennis, seed: u64, eval_every: u64) -> Result<Self, TtError> {
        let mut rng = Rng::new(derive_seed(seed, stream::TEST, 0));
        let mut test = Vec::with_capacity(TEST_SERVES);
        for _ in 0..TEST_SERVES {
            let s = tt.draw_serve(&mut rng)?;
            let st = tt.state_of(&s, &mut rng);
            test.push((s, st));
        }
        let mut rng = Rng::new(derive_seed(seed, stream::TEST, 1));
        let sweeps = (0..FIG14_SWEEPS)
            .map(|_| tt.draw_serve(&mut rng).map(|s| *s.at_net()))
            .collect::<Result<Vec<_>, _>>()?;
        let demos = tt
            .demonstrations()
            .iter()
            .map(|(s, m, c)| Sample {
                state: s.to_vec(),
                meta: m.to_vec(),
                cost: c.max(MIN_COST_M),
            })
            .collect();
        // The learning states' range: ±3 spreads around the demonstrations' mean.
        let n = tt.demonstrations().len() as f64;
        let bounds = (0..STATE_DIM)
            .map(|i| {
                let m = tt.demonstrations().iter().map(|d| d.0[i]).sum::<f64>() / n;
                (m - 3.0 * STATE_SPREAD[i], m + 3.0 * STATE_SPREAD[i])
            })
            .collect();
        Ok(Self {
            limits: tt.meta_limits().iter().map(|&l| f32_inside(l)).collect(),
            tt,
            demos,
            bounds,
            last: None,
            test,
            eval_every: eval_every.max(1),
            steps: 0,
            episodes: u64::MAX,
            sweeps,
        })
    }

    /// The simulation.
    pub fn table_tennis(&self) -> &TableTennis {
        &self.tt
    }

    /// The evaluation serves and their observed states.
    pub fn test_serves(&self) -> &[(Serve, [f64; STATE_DIM])] {
        &self.test
    }

    /// Episodes between two evaluations.
    pub fn eval_every(&self) -> u64 {
        self.eval_every
    }

    /// The run's episodes, as the last [`Task::begin_episode`] gave them (`u64::MAX` before).
    pub fn episodes(&self) -> u64 {
        self.episodes
    }

    /// The base states of the Fig. 14 sweeps (true states above the net).
    pub fn sweeps(&self) -> &[[f64; STATE_DIM]] {
        &self.sweeps
    }

    /// Counts `steps` simulation steps an evaluation took outside [`Task::run`].
    pub fn add_steps(&mut self, steps: u64) {
        self.steps += steps;
    }

    /// Runs `meta` on `serve` as an episode's outcome, clamped first to [`Task::meta_limits`].
    pub fn outcome(&self, serve: &Serve, meta: &[f64]) -> Result<Outcome<TtOutcome>, TaskError> {
        if meta.len() != META_DIM {
            return Err(TaskError::DimensionMismatch);
        }
        let mut m = [0.0; META_DIM];
        let mut clamped = false;
        for ((o, &v), &(lo, hi)) in m.iter_mut().zip(meta).zip(&self.limits) {
            if !v.is_finite() {
                return Err(TaskError::NotFinite);
            }
            *o = v.clamp(lo, hi);
            clamped |= *o != v;
        }
        let mut o = self.tt.run(serve, &m).map_err(tt_err)?;
        o.clamped |= clamped;
        if !o.cost_m.is_finite() {
            return Err(TaskError::NoOutcome);
        }
        Ok(Outcome {
            cost: o.cost_m.max(MIN_COST_M),
            accepted: o.hit,
            info: o,
        })
    }
}

impl Task for TtTask {
    type Info = TtOutcome;

    fn name(&self) -> &'static str {
        "table-tennis"
    }
    fn state_dim(&self) -> usize {
        STATE_DIM
    }
    fn meta_dim(&self) -> usize {
        META_DIM
    }
    fn state_bounds(&self) -> &[(f64, f64)] {
        &self.bounds
    }
    /// Draws a serve, keeps it, and writes its observed state (module docs). The gun redraws
    /// unplayable launches itself ([`Serve::draw_from`]); should 100 launches in a row be
    /// unplayable (about 7 % are, so never in practice), the first demonstration's serve is
    /// kept.
    fn draw_state(&mut self, rng: &mut Rng, out: &mut [f64]) {
        let s = self
            .tt
            .draw_serve(rng)
            .unwrap_or(self.tt.demonstration_details().demos[0].serve);
        let st = self.tt.state_of(&s, rng);
        for (o, v) in out.iter_mut().zip(st) {
            *o = v;
        }
        self.last = Some((st, s));
    }
    fn demonstrations(&self) -> &[Sample] {
        &self.demos
    }
    fn meta_limits(&self) -> &[(f64, f64)] {
        &self.limits
    }
    fn run(&mut self, state: &[f64], meta: &[f64]) -> Result<Outcome<TtOutcome>, TaskError> {
        let st: [f64; STATE_DIM] = state.try_into().map_err(|_| TaskError::DimensionMismatch)?;
        if !st.iter().all(|v| v.is_finite()) {
            return Err(TaskError::NotFinite);
        }
        HitMeta::from_slice(meta).map_err(tt_err)?;
        let serve = match &self.last {
            Some((s, serve)) if s.iter().zip(&st).all(|(a, b)| a.to_bits() == b.to_bits()) => {
                *serve
            }
            _ => reconstruct_serve(&self.tt, &st).map_err(tt_err)?,
        };
        let o = self.outcome(&serve, meta)?;
        self.steps += o.info.steps;
        Ok(o)
    }
    /// The simulation steps of every episode and evaluation so far ([`TtOutcome::steps`]).
    fn steps(&self) -> u64 {
        self.steps
    }
    fn begin_episode(&mut self, _episode: u64, episodes: u64) {
        self.episodes = episodes;
    }
    /// Nothing to keep between episodes: the simulation draws its noise from the run's state
    /// generator, and the kept serve (`draw_state`'s) is only read by the `run` of the same
    /// episode, since the study's CrKR never proposes a state (a resumed task has none kept,
    /// and `run` would rebuild a proposed state's serve). A field that changes over a run must
    /// be added here.
    fn save_state(&self) -> Option<Vec<u8>> {
        Some(Vec::new())
    }
    fn restore_state(&mut self, state: &[u8]) -> Result<(), TaskError> {
        if !state.is_empty() {
            return Err(TaskError::Setup);
        }
        self.last = None;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::table_tennis::TtConfig;

    /// The spread behind [`STATE_SPREAD`]: per dimension the standard deviation of the true
    /// state over 2000 serves (`cargo test -p metaprim-tasks --lib
    /// table_tennis::study_task::tests::serve_spread_report -- --ignored --nocapture`).
    #[test]
    #[ignore]
    fn serve_spread_report() {
        let tt = TableTennis::new(TtConfig::default()).unwrap();
        println!("{:?}", measured_spread(&tt, 2000));
    }

    #[test]
    fn kept_serve_reconstruction_and_errors() {
        let mut task = TtTask::new(TableTennis::new(TtConfig::default()).unwrap(), 1, 50).unwrap();
        assert_eq!(task.demonstrations().len(), 5);
        assert_eq!((task.state_dim(), task.meta_dim()), (6, 15));
        let mut rng = Rng::new(4);
        let mut st = [0.0; 6];
        task.draw_state(&mut rng, &mut st);
        let kept = task.last.unwrap().1;
        let m = task.demonstrations()[0].meta.clone();
        let a = task.run(&st, &m).unwrap();
        assert_eq!(a.info, task.tt.run(&kept, &m).unwrap());
        // The true state reconstructs (nearly) the kept serve.
        let r = reconstruct_serve(&task.tt, kept.at_net()).unwrap();
        for i in 0..6 {
            assert!(
                (r.at_net()[i] - kept.at_net()[i]).abs() < 1e-6,
                "{r:?} vs {kept:?}"
            );
        }
        let o = task.run(kept.at_net(), &m).unwrap();
        assert!((o.cost - task.tt.run(&kept, &m).unwrap().cost_m).abs() < 1e-4);
        assert_eq!(task.run(&st[..5], &m), Err(TaskError::DimensionMismatch));
        assert_eq!(task.run(&st, &m[..14]), Err(TaskError::DimensionMismatch));
        let mut bad = st;
        bad[0] = f64::NAN;
        assert_eq!(task.run(&bad, &m), Err(TaskError::NotFinite));
        let mut away = st;
        away[4] = 3.0;
        assert_eq!(task.run(&away, &m), Err(TaskError::NoOutcome));
        let mut nan_meta = m.clone();
        nan_meta[3] = f64::INFINITY;
        assert_eq!(task.run(&st, &nan_meta), Err(TaskError::NotFinite));
    }
}
