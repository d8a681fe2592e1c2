//! Algorithm 1's loop and the evaluation protocol of paper sec. 3.1.
//!
//! For every shot j: determine the state s^j (drawn uniformly by the task from the run's own
//! generator, unless the learner proposes one), let the learner sample γ^j, run the episode, and
//! report the outcome to the learner. At the evaluation points (log-spaced shot counts and the
//! last shot, see [`eval_points`]) the *mean* policy is evaluated on a fixed test set of states
//! that is never used for learning: the test cost is the mean episode cost over that set. Every
//! shot counts, also those a learner does not use to update its policy.

use super::{LearnError, Learner};
use crate::sim::Task;
use metaprim_core::Rng;

/// Shot counts at which a run is evaluated: 0 (the initial policy), then about 20 per decade,
/// log-spaced and rounded, always including `shots`. Sorted, without duplicates.
pub fn eval_points(shots: u64) -> Vec<u64> {
    let mut v = vec![0u64];
    let per_decade = 20.0;
    let mut i = 0.0f64;
    loop {
        let n = 10f64.powf(i / per_decade).round() as u64;
        if n >= shots {
            break;
        }
        if v.last() != Some(&n) {
            v.push(n);
        }
        i += 1.0;
    }
    if v.last() != Some(&shots) {
        v.push(shots);
    }
    v
}

/// A fixed set of test states.
#[derive(Clone, Debug, PartialEq)]
pub struct TestSet {
    /// The states, each of the task's state dimension.
    pub states: Vec<Vec<f64>>,
}

impl TestSet {
    /// `n` states drawn uniformly by `task` from a generator seeded with `seed`.
    pub fn draw(task: &dyn Task, n: usize, seed: u64) -> Self {
        let mut rng = Rng::new(seed);
        let states = (0..n)
            .map(|_| {
                let mut s = vec![0.0; task.state_dim()];
                task.draw_state(&mut rng, &mut s);
                s
            })
            .collect();
        Self { states }
    }
}

/// Mean cost of the learner's mean policy over the test set.
pub fn evaluate(
    task: &mut dyn Task,
    learner: &mut dyn Learner,
    test: &TestSet,
) -> Result<f64, LearnError> {
    let mut meta = vec![0.0; task.meta_dim()];
    let mut sum = 0.0;
    for s in &test.states {
        learner.predict(s, &mut meta)?;
        task.reset(s)?;
        sum += task.run(&meta)?.cost;
    }
    Ok(sum / test.states.len().max(1) as f64)
}

/// One point of a learning curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CurvePoint {
    /// Number of shots taken so far.
    pub shots: u64,
    /// Mean test cost of the mean policy after that many shots.
    pub test_cost: f64,
}

/// Runs Algorithm 1 for `shots` episodes and returns the learning curve at [`eval_points`].
///
/// `state_rng` draws the learning states; `progress` is called with the number of shots done
/// since its last call (every 1024 shots and at the end), for a progress bar.
pub fn run(
    task: &mut dyn Task,
    learner: &mut dyn Learner,
    state_rng: &mut Rng,
    shots: u64,
    test: &TestSet,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Vec<CurvePoint>, LearnError> {
    let points = eval_points(shots);
    let mut curve = Vec::with_capacity(points.len());
    let mut next = 0usize;
    let mut state = vec![0.0; task.state_dim()];
    let mut meta = vec![0.0; task.meta_dim()];
    let mut pending = 0u64;
    for j in 0..=shots {
        if next < points.len() && points[next] == j {
            curve.push(CurvePoint {
                shots: j,
                test_cost: evaluate(task, learner, test)?,
            });
            next += 1;
        }
        if j == shots {
            break;
        }
        if !learner.propose_state(&mut state) {
            task.draw_state(state_rng, &mut state);
        }
        learner.sample(&state, &mut meta)?;
        task.reset(&state)?;
        let outcome = task.run(&meta)?;
        learner.observe(&state, &meta, &outcome)?;
        pending += 1;
        if pending == 1024 {
            progress(pending);
            pending = 0;
        }
    }
    progress(pending);
    Ok(curve)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eval_points_are_log_spaced_and_end_at_shots() {
        let p = eval_points(10_000);
        assert_eq!(p[0], 0);
        assert_eq!(*p.last().unwrap(), 10_000);
        assert!(p.windows(2).all(|w| w[0] < w[1]));
        assert!(p.len() > 70 && p.len() < 100, "{}", p.len());
        assert_eq!(eval_points(0), vec![0]);
        assert_eq!(eval_points(1), vec![0, 1]);
    }
}
