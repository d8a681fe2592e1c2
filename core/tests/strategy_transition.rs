//! The strategy level's transition probabilities (paper sec. 3.4.2) against closed forms and
//! fine-grid references, at f64 and f32.

use metaprim_core::strategy::quadrature::GaussRule;
use metaprim_core::strategy::transition::{
    laplace_miss_rate, transition_matrix, transition_matrix_with_estimate, TransitionMatrix,
    MAX_OUTCOMES,
};
use metaprim_core::strategy::StrategyError;
use metaprim_core::{Real, Rng};

fn logistic(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

/// P_11 for two equal-variance 1-D Gaussians at separation a = |μ1 − μ2|/σ, by the logistic
/// identity p1/(p1 + p2) = logistic(a z + a²/2) with x = μ1 + σ z, and a 24 001-point trapezoid
/// rule on z ∈ [−12, 12] (the integrand is analytic in a strip, so the trapezoid rule converges
/// geometrically: the reference is accurate to rounding).
fn p11_reference(a: f64) -> f64 {
    let h = 1e-3;
    let n = 24_000;
    let mut s = 0.0;
    for i in 0..=n {
        let z = -12.0 + h * i as f64;
        let f = (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt()
            * logistic(a * z + 0.5 * a * a);
        s += if i == 0 || i == n { 0.5 * f } else { f };
    }
    s * h
}

fn one_d<T: Real>(mu2: f64, sigma: f64, n: usize) -> TransitionMatrix<T> {
    let means = [T::from_f64(0.0), T::from_f64(mu2)];
    let var = T::from_f64(sigma * sigma);
    let rule = GaussRule::<T>::hermite(n).unwrap();
    transition_matrix(&means, &[var, var], &[T::ZERO, T::ZERO], 1, &rule).unwrap()
}

#[test]
fn one_d_equal_variance_limits_and_identities() {
    // μ1 = μ2: the ratio is ½ everywhere, so P_11 = P_12 = ½ exactly at any order.
    for n in [1usize, 5, 16] {
        let m = one_d::<f64>(0.0, 0.7, n);
        assert!((m.hit(0, 0) - 0.5).abs() < 1e-15 && (m.hit(0, 1) - 0.5).abs() < 1e-15);
    }
    // Far apart (20σ): P_11 → 1 (the reference says 1 − O(e^{−50})).
    let m = one_d::<f64>(20.0, 1.0, 16);
    assert!((m.hit(0, 0) - 1.0).abs() < 1e-12, "{}", m.hit(0, 0));
    // P_11 + P_12 = 1 exactly (the fractions sum to 1 pointwise); P_12 = P_21 by symmetry of
    // ∫ p1 p2/(p1 + p2); P_11 = P_22 for equal variances.
    for &d in &[0.3, 1.0, 2.5, 4.0] {
        let m = one_d::<f64>(d, 1.0, 16);
        assert!((m.hit(0, 0) + m.hit(0, 1) - 1.0).abs() < 1e-14);
        assert!((m.hit(0, 1) - m.hit(1, 0)).abs() < 1e-14);
        assert!((m.hit(0, 0) - m.hit(1, 1)).abs() < 1e-14);
        assert_eq!(m.miss(0), 0.0);
    }
}

#[test]
fn one_d_equal_variance_matches_the_logistic_reference() {
    for &a in &[0.1, 0.5, 1.0, 2.0, 3.0, 4.0, 6.0] {
        let want = p11_reference(a);
        let errs: Vec<f64> = [4usize, 8, 16, 32]
            .iter()
            .map(|&n| (one_d::<f64>(a * 1.3, 1.3, n).hit(0, 0) - want).abs())
            .collect();
        println!(
            "1-D a = {a}: P_11 = {want:.15}, |error| at n = 4, 8, 16, 32: {:?}",
            errs.iter().map(|e| format!("{e:.1e}")).collect::<Vec<_>>()
        );
        // Measured (see the println): n = 16 / 32 give ≤ 6.0e-6 / 4.2e-8 up to a = 2 and
        // ≤ 4.3e-4 / 2.5e-5 up to a = 6. The convergence is sub-geometric (the logistic has poles
        // at distance π/a from the real axis), slow for steep fronts (large a).
        let (b16, b32) = match a {
            a if a <= 2.0 => (1e-5, 1e-7),
            a if a <= 4.0 => (1e-3, 5e-5),
            _ => (2e-4, 5e-5),
        };
        assert!(errs[2] < b16 && errs[3] < b32, "a {a}: {errs:?}");
        // The n-vs-2n estimate bounds the order-n error.
        for (i, &n) in [4usize, 8, 16].iter().enumerate() {
            let means = [0.0, a * 1.3];
            let v = 1.3 * 1.3;
            let (_, est) = transition_matrix_with_estimate(
                &means,
                &[v, v],
                &[0.0, 0.0],
                1,
                &GaussRule::hermite(n).unwrap(),
                &GaussRule::hermite(2 * n).unwrap(),
            )
            .unwrap();
            assert!(
                errs[i] <= 1.5 * est + 1e-14,
                "a {a} n {n}: err {} est {est}",
                errs[i]
            );
        }
    }
}

#[test]
fn f32_matches_the_f64_reference() {
    // The f32 path differs from the f64 path at the same order by rounding only, and from the
    // reference by the quadrature error of that order plus rounding.
    for &a in &[0.5f64, 1.0, 2.0, 3.0] {
        let want = p11_reference(a);
        let got = f64::from(one_d::<f32>(a * 0.8, 0.8, 32).hit(0, 0));
        let same = one_d::<f64>(a * 0.8, 0.8, 32).hit(0, 0);
        assert!((got - same).abs() < 1e-6, "a {a}: {got} vs f64 {same}");
        assert!((got - want).abs() < 1e-5, "a {a}: {got} vs {want}");
    }
    // Three behaviours in 2-D at f32: rows sum to 1, agree with f64.
    let m64 = [0.0, 0.0, 1.5, 0.5, 2.5, 2.0];
    let v64 = [0.8, 0.5, 1.2];
    let m32 = m64.map(|v| v as f32);
    let v32 = v64.map(|v| v as f32);
    let a = transition_matrix(&m64, &v64, &[0.1; 3], 2, &GaussRule::hermite(16).unwrap()).unwrap();
    let b = transition_matrix(&m32, &v32, &[0.1; 3], 2, &GaussRule::hermite(16).unwrap()).unwrap();
    for r in 0..3 {
        let s: f32 = b.row(r).iter().sum();
        assert!((s - 1.0).abs() < 1e-6);
        for o in 0..4 {
            assert!((f64::from(b.row(r)[o]) - a.row(r)[o]).abs() < 2e-6);
        }
    }
}

/// The Gaussian density N(μ, v I) in `d` dimensions at x.
fn density(x: &[f64], mu: &[f64], v: f64) -> f64 {
    let d2: f64 = x.iter().zip(mu).map(|(a, b)| (a - b) * (a - b)).sum();
    (-0.5 * d2 / v).exp() / (2.0 * std::f64::consts::PI * v).powf(x.len() as f64 / 2.0)
}

/// Trapezoid reference of P^b_o on a cubic grid in the z of behaviour b (γ = μ_b + σ_b z),
/// z ∈ [−half, half]^d with step h.
fn grid_reference(means: &[f64], vars: &[f64], d: usize, half: f64, h: f64) -> Vec<Vec<f64>> {
    let k = vars.len();
    let n = (2.0 * half / h).round() as usize;
    let mut out = vec![vec![0.0; k]; k];
    for b in 0..k {
        let sb = vars[b].sqrt();
        let mut idx = vec![0usize; d];
        let mut acc = vec![0.0; k];
        let mut total = 0.0;
        let mut g = vec![0.0; d];
        loop {
            let mut wz = 1.0;
            for a in 0..d {
                let z = -half + h * idx[a] as f64;
                wz *= (-0.5 * z * z).exp();
                g[a] = means[b * d + a] + sb * z;
            }
            let p: Vec<f64> = (0..k)
                .map(|j| density(&g, &means[j * d..(j + 1) * d], vars[j]))
                .collect();
            let s: f64 = p.iter().sum();
            if s > 0.0 {
                for j in 0..k {
                    acc[j] += wz * p[j] / s;
                }
            }
            total += wz;
            let mut a = 0;
            while a < d {
                idx[a] += 1;
                if idx[a] <= n {
                    break;
                }
                idx[a] = 0;
                a += 1;
            }
            if a == d {
                break;
            }
        }
        for j in 0..k {
            out[b][j] = acc[j] / total;
        }
    }
    out
}

fn max_err(m: &TransitionMatrix<f64>, reference: &[Vec<f64>]) -> f64 {
    let mut e: f64 = 0.0;
    for (b, row) in reference.iter().enumerate() {
        for (o, &want) in row.iter().enumerate() {
            e = e.max((m.hit(b, o) - want).abs());
        }
    }
    e
}

#[test]
fn two_d_three_unequal_policies_match_a_fine_grid() {
    let means = [0.0, 0.0, 1.5, 0.5, 2.5, 2.0];
    let vars = [0.8, 0.5, 1.2];
    let reference = grid_reference(&means, &vars, 2, 10.0, 0.025);
    for n in [4usize, 8, 16] {
        let (m, est) = transition_matrix_with_estimate(
            &means,
            &vars,
            &[0.0; 3],
            2,
            &GaussRule::hermite(n).unwrap(),
            &GaussRule::hermite(2 * n).unwrap(),
        )
        .unwrap();
        let coarse =
            transition_matrix(&means, &vars, &[0.0; 3], 2, &GaussRule::hermite(n).unwrap())
                .unwrap();
        let (e_fine, e_coarse) = (max_err(&m, &reference), max_err(&coarse, &reference));
        println!(
            "2-D K = 3: n = {n}: |error| {e_coarse:.1e}, at 2n {e_fine:.1e}, estimate {est:.1e}"
        );
        assert!(e_coarse <= 1.5 * est + 1e-12 && e_fine <= est + 1e-12);
        // Measured: n = 4, 8, 16 -> 1.4e-2, 2.1e-3, 1.1e-4; at 2n 2.1e-3, 1.1e-4, 1.4e-5.
        if n == 16 {
            assert!(e_fine < 3e-5);
        }
        for b in 0..3 {
            let s: f64 = m.row(b).iter().sum();
            assert!((s - 1.0).abs() < 1e-13, "row {b} sums to {s}");
        }
    }
}

/// d = 3 > K − 1 = 1 with unequal variances: the χ² variable of the perpendicular space is
/// integrated by the Gauss–Laguerre rule.
#[test]
fn three_d_unequal_variances_use_the_perpendicular_rule() {
    let means = [0.0, 0.0, 0.0, 1.0, 1.0, 0.5];
    let vars = [1.0, 0.6];
    let reference = grid_reference(&means, &vars, 3, 9.0, 0.1);
    let mut errs = Vec::new();
    for n in [8usize, 16, 32] {
        let (m, est) = transition_matrix_with_estimate(
            &means,
            &vars,
            &[0.0; 2],
            3,
            &GaussRule::hermite(n / 2).unwrap(),
            &GaussRule::hermite(n).unwrap(),
        )
        .unwrap();
        let e = max_err(&m, &reference);
        println!(
            "3-D K = 2 unequal variances: n = {n} |error| {e:.1e}, estimate (n/2 vs n) {est:.1e}"
        );
        assert!(e <= est + 1e-12);
        errs.push(e);
    }
    assert!(errs[2] < 1e-5 && errs[2] < errs[0], "{errs:?}");
    let m = transition_matrix(
        &means,
        &vars,
        &[0.0; 2],
        3,
        &GaussRule::hermite(16).unwrap(),
    )
    .unwrap();
    // Without the perpendicular variable the answer would be different: the equal-variance
    // answer at the same means is far from it.
    let eq = transition_matrix(
        &means,
        &[0.8, 0.8],
        &[0.0; 2],
        3,
        &GaussRule::hermite(16).unwrap(),
    )
    .unwrap();
    assert!((eq.hit(0, 0) - m.hit(0, 0)).abs() > 1e-2);
}

/// A rotation of the meta-parameter space changes nothing; the 5-D case (r = 2, d − r = 3)
/// against Monte Carlo.
#[test]
fn rotation_invariance_and_five_d_monte_carlo() {
    let rule = GaussRule::hermite(12).unwrap();
    let means = [0.0, 0.0, 1.2, 0.3, 0.4, 2.0];
    let vars = [0.6, 0.9, 0.4];
    let a = transition_matrix(&means, &vars, &[0.1, 0.2, 0.3], 2, &rule).unwrap();
    let (c, s) = (0.6f64, 0.8f64);
    let mut rot = [0.0; 6];
    for j in 0..3 {
        rot[2 * j] = c * means[2 * j] - s * means[2 * j + 1] + 5.0;
        rot[2 * j + 1] = s * means[2 * j] + c * means[2 * j + 1] - 3.0;
    }
    let b = transition_matrix(&rot, &vars, &[0.1, 0.2, 0.3], 2, &rule).unwrap();
    for r in 0..3 {
        for o in 0..4 {
            assert!((a.row(r)[o] - b.row(r)[o]).abs() < 1e-12);
        }
        // The miss rate scales the hits: P(k|b) = (1 − m_b) P^b_k, P(miss|b) = m_b.
        assert!((a.row(r).iter().sum::<f64>() - 1.0).abs() < 1e-13);
        assert_eq!(a.miss(r), [0.1, 0.2, 0.3][r]);
    }
    // 5-D: three policies, unequal variances.
    let d = 5;
    let means5 = [
        0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.5, 0.0, -0.5, 0.2, 0.0, 1.5, 0.5, 0.3, 0.0,
    ];
    let vars5 = [0.7, 1.0, 0.5];
    let m = transition_matrix(
        &means5,
        &vars5,
        &[0.0; 3],
        d,
        &GaussRule::hermite(16).unwrap(),
    )
    .unwrap();
    let mut rng = Rng::new(7);
    let draws = 400_000;
    for bb in 0..3 {
        let mut acc = [0.0f64; 3];
        let mut g = [0.0f64; 5];
        for _ in 0..draws {
            for a in 0..d {
                let z: f64 = rng.gaussian();
                g[a] = means5[bb * d + a] + vars5[bb].sqrt() * z;
            }
            let p: Vec<f64> = (0..3)
                .map(|j| density(&g, &means5[j * d..(j + 1) * d], vars5[j]))
                .collect();
            let s: f64 = p.iter().sum();
            for j in 0..3 {
                acc[j] += p[j] / s;
            }
        }
        for j in 0..3 {
            let mc = acc[j] / draws as f64;
            // Standard error ≤ 0.5/√400 000 ≈ 8e-4; 4 standard errors.
            assert!(
                (m.hit(bb, j) - mc).abs() < 3.2e-3,
                "b {bb} o {j}: {} vs MC {mc}",
                m.hit(bb, j)
            );
        }
    }
}

#[test]
fn bad_input_is_an_error() {
    let rule = GaussRule::<f64>::hermite(4).unwrap();
    let ok_means = [0.0, 0.0, 1.0, 1.0];
    let e = |means: &[f64], vars: &[f64], miss: &[f64], d: usize| {
        transition_matrix(means, vars, miss, d, &rule).unwrap_err()
    };
    assert_eq!(
        e(&[0.0, f64::NAN, 1.0, 1.0], &[1.0, 1.0], &[0.0; 2], 2),
        StrategyError::NotFinite
    );
    assert_eq!(
        e(&ok_means, &[1.0, f64::INFINITY], &[0.0; 2], 2),
        StrategyError::NotFinite
    );
    assert_eq!(
        e(&ok_means, &[1.0, 1.0], &[f64::NAN, 0.0], 2),
        StrategyError::NotFinite
    );
    assert_eq!(
        e(&ok_means, &[1.0, 0.0], &[0.0; 2], 2),
        StrategyError::NonPositiveVariance
    );
    assert_eq!(
        e(&ok_means, &[-1.0, 1.0], &[0.0; 2], 2),
        StrategyError::NonPositiveVariance
    );
    assert_eq!(
        e(&ok_means, &[1.0, 1.0], &[1.5, 0.0], 2),
        StrategyError::BadProbability
    );
    assert_eq!(
        e(&ok_means, &[1.0, 1.0], &[0.0, -0.1], 2),
        StrategyError::BadProbability
    );
    assert_eq!(
        e(&ok_means, &[1.0, 1.0], &[0.0; 2], 3),
        StrategyError::DimensionMismatch
    );
    assert_eq!(
        e(&ok_means, &[1.0, 1.0], &[0.0; 3], 2),
        StrategyError::DimensionMismatch
    );
    assert_eq!(e(&[], &[], &[], 2), StrategyError::DimensionMismatch);
    assert_eq!(
        e(&[0.0; 17], &[1.0], &[0.0], 17),
        StrategyError::DimensionMismatch
    );
    assert_eq!(
        e(&[0.0; 5], &[1.0; 5], &[0.0; 5], 1),
        StrategyError::DimensionMismatch
    );
    assert_eq!(
        e(&ok_means, &[1.0, 1.0], &[0.0; 2], 0),
        StrategyError::DimensionMismatch
    );
    // from_rows checks its rows.
    let mut row = [0.0; MAX_OUTCOMES];
    row[0] = 0.7;
    row[3] = 0.2;
    assert_eq!(
        TransitionMatrix::from_rows(&[row; 3], 1e-9),
        Err(StrategyError::BadProbability)
    );
    row[3] = 0.3;
    assert!(TransitionMatrix::from_rows(&[row; 3], 1e-9).is_ok());
    row[1] = f64::NAN;
    assert_eq!(
        TransitionMatrix::from_rows(&[row; 3], 1e-9),
        Err(StrategyError::NotFinite)
    );
    // Laplace: untried ½, never exactly 0 or 1.
    assert_eq!(laplace_miss_rate::<f64>(0, 0), 0.5);
    assert_eq!(laplace_miss_rate::<f64>(10, 10), 11.0 / 12.0);
    assert_eq!(laplace_miss_rate::<f32>(0, 8), 0.1);
    assert_eq!(laplace_miss_rate::<f64>(9, 3), 0.8);
}
