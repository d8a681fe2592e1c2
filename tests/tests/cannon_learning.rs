//! Reduced versions of the toy-cannon study (paper sec. 3.1) that assert learning happens.
//! A few thousand shots each; the full studies are `metaprim cannon` runs (BENCHMARKS.md).

use metaprim_host::learn::experiment::{run_study, Algo, Scalar, Spec, Study};
use metaprim_host::report::median;

fn study(algo: Algo, shots: u64, f: impl FnOnce(&mut Spec)) -> Study {
    let mut spec = Spec::new(algo, 3, shots, 2024);
    f(&mut spec);
    run_study(&spec, &|_| {}).expect("study runs")
}

fn finals(st: &Study) -> Vec<f64> {
    st.curves
        .iter()
        .map(|c| c.last().unwrap().test_cost)
        .collect()
}

/// The stated factor: after 3000 shots CrKR's test cost is at most a fifth of the initial
/// policy's, in every run (measured with these seeds: 1/6.7 to 1/7.9, at f64 and f32; the
/// full study is in BENCHMARKS.md "Toy cannon (issue 3)").
const CRKR_FACTOR: f64 = 5.0;

#[test]
fn crkr_test_cost_falls_by_the_stated_factor_at_f64_and_f32() {
    for scalar in [Scalar::F64, Scalar::F32] {
        let st = study(Algo::Crkr, 3000, |s| s.scalar = scalar);
        for c in &st.curves {
            let (first, last) = (c[0].test_cost, c.last().unwrap().test_cost);
            assert!(last * CRKR_FACTOR <= first, "{scalar:?}: {first} -> {last}");
            assert!(last >= st.optimum.mean, "below the physical optimum?");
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
    assert!(r < rwr.curves[0][0].test_cost, "RWR did not improve: {r}");
}

#[test]
fn gpr_on_prior_demonstrations_cannot_beat_the_prior_by_much() {
    let st = study(Algo::GprPrior, 300, |_| {});
    let init = st.curves[0][0].test_cost;
    for f in finals(&st) {
        assert!(
            f > 0.8 * init,
            "GPR on prior samples improved on the prior: {init} -> {f}"
        );
    }
}
