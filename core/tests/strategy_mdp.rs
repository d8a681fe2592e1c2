//! The score MDP of the ball-throwing game (paper sec. 3.4.1/3.4.2): policy iteration against
//! the rules, the Bellman equation and brute force over every deterministic policy.

use metaprim_core::strategy::mdp::{
    bellman_residual, policy_iteration, q_value, score_after_hit, Behaviour, MAX_SCORE, SCORES,
};
use metaprim_core::strategy::transition::{TransitionMatrix, MAX_OUTCOMES};
use metaprim_core::strategy::StrategyError;
use metaprim_core::{Real, Rng};

/// Rows: aim at target b hits it with `acc`, each other target with `spill`, misses with the rest.
fn accuracy<T: Real>(acc: f64, spill: f64) -> TransitionMatrix<T> {
    let mut rows = [[T::ZERO; MAX_OUTCOMES]; 3];
    for (b, row) in rows.iter_mut().enumerate() {
        for o in 0..3 {
            row[o] = T::from_f64(if o == b { acc } else { spill });
        }
        row[3] = T::from_f64(1.0 - acc - 2.0 * spill);
    }
    TransitionMatrix::from_rows(&rows, T::from_f64(1e-6)).unwrap()
}

/// Plays the policy with perfect accuracy from 0: the scores visited.
fn perfect_path(pol: &metaprim_core::strategy::mdp::Policy<f64>) -> (Vec<u8>, bool) {
    let mut s = 0u8;
    let mut path = vec![0];
    loop {
        match pol.behaviour(s).unwrap() {
            Behaviour::Stand => return (path, false),
            b => match score_after_hit(s, b.target().unwrap()).unwrap() {
                Some(n) => {
                    s = n;
                    path.push(s);
                }
                None => return (path, true),
            },
        }
        assert!(path.len() < 20);
    }
}

#[test]
fn perfect_accuracy_reaches_ten_in_four_throws() {
    let pol = policy_iteration(&accuracy::<f64>(1.0, 0.0), 1.0).unwrap();
    let (path, busted) = perfect_path(&pol);
    assert!(!busted);
    assert_eq!(path, vec![0, 3, 6, 9, 10], "ties go to the higher target");
    assert_eq!(pol.value(0), Some(10.0));
    for s in 0..MAX_SCORE {
        assert_ne!(pol.behaviour(s), Some(Behaviour::Stand), "score {s}");
        assert_eq!(pol.value(s), Some(10.0));
    }
    assert_eq!(pol.behaviour(10), Some(Behaviour::Stand));
    assert_eq!(
        pol.behaviour(9),
        Some(Behaviour::Aim1),
        "only aim-1 avoids the bust"
    );
    assert_eq!(pol.behaviour(8), Some(Behaviour::Aim2));
    // Same at f32 and with a discount (which now prefers fewer throws by value, not by ties).
    let p32 = policy_iteration(&accuracy::<f32>(1.0, 0.0), 1.0).unwrap();
    let pd = policy_iteration(&accuracy::<f64>(1.0, 0.0), 0.95).unwrap();
    for s in 0..=MAX_SCORE {
        assert_eq!(p32.behaviour(s), pol.behaviour(s));
        assert_eq!(pd.behaviour(s), pol.behaviour(s), "score {s}");
    }
}

/// The lowest score at which the policy stands.
fn stand_from(pol: &metaprim_core::strategy::mdp::Policy<f64>) -> u8 {
    (0..=MAX_SCORE)
        .find(|&s| pol.behaviour(s) == Some(Behaviour::Stand))
        .unwrap()
}

#[test]
fn poor_accuracy_stands_earlier() {
    let mut last = stand_from(&policy_iteration(&accuracy::<f64>(1.0, 0.0), 1.0).unwrap());
    assert_eq!(last, 10);
    let mut seen_early = false;
    for &(acc, spill) in &[(0.9, 0.03), (0.7, 0.1), (0.5, 0.2), (0.34, 0.32)] {
        let pol = policy_iteration(&accuracy::<f64>(acc, spill), 1.0).unwrap();
        let s = stand_from(&pol);
        println!(
            "accuracy {acc}, spill {spill}: stands from score {s}, V(0) = {:.3}",
            pol.value(0).unwrap()
        );
        assert!(s <= last, "accuracy {acc}: stands at {s}, above {last}");
        seen_early |= s < 10;
        last = s;
    }
    assert!(seen_early);
    // At 1/3 per target (pure chance), any throw from 8 busts with probability ≥ 1/3: stand.
    assert!(last <= 8);
}

fn random_matrix(rng: &mut Rng) -> TransitionMatrix<f64> {
    let mut rows = [[0.0; MAX_OUTCOMES]; 3];
    for row in rows.iter_mut() {
        let mut s = 0.0;
        for v in row[..4].iter_mut() {
            *v = rng.uniform(0.0, 1.0);
            s += *v;
        }
        for v in row[..4].iter_mut() {
            *v /= s;
        }
        let t: f64 = row[..3].iter().sum();
        row[3] = 1.0 - t;
    }
    TransitionMatrix::from_rows(&rows, 1e-12).unwrap()
}

#[test]
fn values_satisfy_bellman_and_beat_every_policy() {
    let mut rng = Rng::new(3);
    for case in 0..6 {
        let p = random_matrix(&mut rng);
        let g = if case % 2 == 0 { 1.0 } else { 0.9 };
        let pol = policy_iteration(&p, g).unwrap();
        let res = bellman_residual(&p, &pol, g).unwrap();
        assert!(res < 1e-9, "case {case}: residual {res}");
        // The triangular structure: the policy at score s is final once the scores above are,
        // so at most one improvement per score plus the one that changes nothing.
        assert!(pol.improvements() <= SCORES + 1, "{}", pol.improvements());
        // f32 finds the same policy (no near-ties in these random matrices) and values within
        // f32 rounding.
        let mut rows32 = [[0.0f32; MAX_OUTCOMES]; 3];
        for b in 0..3 {
            for (o, v) in p.row(b).iter().enumerate() {
                rows32[b][o] = *v as f32;
            }
        }
        let p32 = TransitionMatrix::from_rows(&rows32, 1e-5).unwrap();
        let pol32 = policy_iteration(&p32, g as f32).unwrap();
        for s in 0..=MAX_SCORE {
            assert_eq!(
                pol32.behaviour(s),
                pol.behaviour(s),
                "case {case} score {s}"
            );
            assert!((f64::from(pol32.value(s).unwrap()) - pol.value(s).unwrap()).abs() < 1e-4);
        }
        // Greedy: the chosen behaviour attains the Bellman maximum.
        for s in 0..=MAX_SCORE {
            let chosen = q_value(&p, pol.values(), s, pol.behaviour(s).unwrap(), g).unwrap();
            assert!((chosen - pol.value(s).unwrap()).abs() < 1e-9);
        }
        if case < 2 {
            // Brute force: every deterministic stationary policy (4^11), evaluated exactly from
            // the top score down, is no better at any score.
            for code in 0u32..4u32.pow(11) {
                let mut v = [0.0f64; SCORES];
                let mut c = code;
                let mut acts = [Behaviour::Stand; SCORES];
                for a in acts.iter_mut() {
                    *a = Behaviour::from_index((c % 4) as usize).unwrap();
                    c /= 4;
                }
                for s in (0..SCORES).rev() {
                    // V(s) = Q with the self-loop resolved: (Q − γ m V(s)) / (1 − γ m).
                    let q_wo = q_value(&p, &v, s as u8, acts[s], g).unwrap();
                    let m = match acts[s].target() {
                        Some(b) => p.miss(b),
                        None => 0.0,
                    };
                    v[s] = q_wo / (1.0 - g * m);
                }
                assert!(
                    v[0] <= pol.value(0).unwrap() + 1e-12,
                    "policy {code} beats PI"
                );
            }
        }
    }
}

#[test]
fn bad_input_is_an_error() {
    let p = accuracy::<f64>(0.8, 0.05);
    assert_eq!(
        policy_iteration(&p, 0.0).unwrap_err(),
        StrategyError::BadProbability
    );
    assert_eq!(
        policy_iteration(&p, 1.5).unwrap_err(),
        StrategyError::BadProbability
    );
    assert_eq!(
        policy_iteration(&p, f64::NAN).unwrap_err(),
        StrategyError::NotFinite
    );
    let two = TransitionMatrix::from_rows(&[[0.5, 0.5, 0.0, 0.0, 0.0]; 2], 1e-9).unwrap();
    assert_eq!(
        policy_iteration(&two, 1.0).unwrap_err(),
        StrategyError::DimensionMismatch
    );
    assert_eq!(
        score_after_hit(11, 0).unwrap_err(),
        StrategyError::DimensionMismatch
    );
    assert_eq!(
        score_after_hit(3, 3).unwrap_err(),
        StrategyError::DimensionMismatch
    );
    assert_eq!(score_after_hit(8, 2).unwrap(), None);
    assert_eq!(score_after_hit(8, 1).unwrap(), Some(10));
    let pol = policy_iteration(&p, 1.0).unwrap();
    assert_eq!(pol.behaviour(11), None);
    assert!(q_value(&p, pol.values(), 11, Behaviour::Aim1, 1.0).is_err());
}

#[test]
fn hopeless_throws_stand_at_once() {
    // Every throw misses: standing (0) ties with looping (0) at score 0; the tie goes to stand.
    let p = TransitionMatrix::from_rows(&[[0.0, 0.0, 0.0, 1.0, 0.0]; 3], 1e-12).unwrap();
    let pol = policy_iteration(&p, 1.0).unwrap();
    for s in 0..=MAX_SCORE {
        assert_eq!(pol.behaviour(s), Some(Behaviour::Stand));
    }
}
