//! Reduced versions of the toy-cannon study (paper sec. 3.1) that assert learning happens.
//! A few thousand shots each; the full studies are `metaprim cannon` runs (BENCHMARKS.md).

use metaprim_learners::{Algo, LearnError, Scalar};
use metaprim_study::cannon::learner_defaults;
use metaprim_study::cannon::CannonEval;
use metaprim_study::files::median;
use metaprim_study::{in_process, run_study, StudyRecord, StudySpec};
use metaprim_tasks::cannon::{Cannon, TEST_STATES};

const SEED: u64 = 2024;

fn study(algo: Algo, shots: u64, f: impl FnOnce(&mut StudySpec)) -> StudyRecord<CannonEval> {
    let mut spec = StudySpec {
        runs: 3,
        episodes: shots,
        seed: SEED,
        learner: learner_defaults(),
        label: None,
        settings: Default::default(),
    };
    spec.learner.algo = algo;
    f(&mut spec);
    let make_task =
        |_: u64| -> Result<Cannon, LearnError> { Ok(Cannon::for_study(SEED, TEST_STATES)) };
    let learners = in_process(SEED, &make_task);
    run_study(&spec, &make_task, &learners, &|_| {}).expect("study runs")
}

fn curve(st: &StudyRecord<CannonEval>, run: usize) -> Vec<f64> {
    st.runs[run]
        .evals
        .iter()
        .map(|(_, e)| e.test_cost)
        .collect()
}

fn finals(st: &StudyRecord<CannonEval>) -> Vec<f64> {
    (0..st.runs.len())
        .map(|r| *curve(st, r).last().unwrap())
        .collect()
}

fn optimum_mean() -> f64 {
    let o = Cannon::for_study(SEED, TEST_STATES).test_optimum();
    o.iter().map(|x| x.1).sum::<f64>() / o.len() as f64
}

/// The stated factor: after 3000 shots CrKR's test cost is at most a fifth of the initial
/// policy's, in every run (measured with these seeds: 1/6.7 to 1/7.9, at f64 and f32; the
/// full study is in BENCHMARKS.md "Toy cannon (issue 3)").
const CRKR_FACTOR: f64 = 5.0;

#[test]
fn crkr_test_cost_falls_by_the_stated_factor_at_f64_and_f32() {
    for scalar in [Scalar::F64, Scalar::F32] {
        let st = study(Algo::Crkr, 3000, |s| s.learner.scalar = scalar);
        let opt = optimum_mean();
        for r in 0..st.runs.len() {
            let c = curve(&st, r);
            let (first, last) = (c[0], *c.last().unwrap());
            assert!(last * CRKR_FACTOR <= first, "{scalar:?}: {first} -> {last}");
            assert!(last >= opt, "below the physical optimum?");
        }
    }
}

#[test]
fn crkr_beats_rwr_at_equal_shots() {
    let crkr = study(Algo::Crkr, 3000, |_| {});
    let rwr = study(Algo::Rwr, 3000, |_| {});
    let (c, r) = (
        median(&finals(&crkr)).unwrap(),
        median(&finals(&rwr)).unwrap(),
    );
    // Measured: 0.162 against 0.346 (median of 3 runs at 3000 shots), a factor 2.1.
    assert!(1.5 * c < r, "CrKR {c} vs RWR {r}");
    // RWR learns too (it is a real competitor, not a strawman).
    assert!(r < curve(&rwr, 0)[0], "RWR did not improve: {r}");
}

#[test]
fn gpr_on_prior_demonstrations_cannot_beat_the_prior_by_much() {
    let st = study(Algo::GprPrior, 300, |_| {});
    let init = curve(&st, 0)[0];
    for f in finals(&st) {
        assert!(
            f > 0.8 * init,
            "GPR on prior samples improved on the prior: {init} -> {f}"
        );
    }
}
