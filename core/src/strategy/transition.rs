//! The strategy level's transition probabilities from the behaviour level's policies (paper
//! sec. 3.4.2):
//!
//! P^b_so = ∫ p^b(γ) p^o(γ) / Σ_{k ∈ O} p^k(γ) dγ,
//!
//! where p^k = N(γ̄_k, σ²_k I) is the behaviour level's (CrKR's) policy for behaviour k, "aim at
//! target k", at its state, and o ranges over the hit outcomes "target o was hit". The outcome
//! of a hit does not depend on the score s, so the matrix is the same in every state.
//!
//! # How a miss enters
//! At every γ the fractions p^o(γ)/Σ_k p^k(γ) over the hit outcomes sum to 1, so the formula
//! alone distributes each throw over the targets and never misses. A p^miss density would need a
//! model of where in meta-parameter space throws hit nothing; the learner has none (its
//! densities describe meta-parameters *aimed at* each target; the ground between and beyond the
//! targets is aimed at by no behaviour), and a made-up one would be a free parameter of the
//! result. So a miss enters as an **empirical miss rate** m_b per behaviour, measured from that
//! behaviour's throws so far, which scales the hit outcomes:
//!
//! P(target k | b) = (1 − m_b) · P^b_k,  P(miss | b) = m_b.
//!
//! That keeps the paper's formula for *which* target a throw hits, given that it hits one, and
//! uses the data for *whether* it hits one. [`laplace_miss_rate`] is the suggested estimator
//! (Laplace's rule of succession, (misses + 1)/(throws + 2)): an untried behaviour gets ½, and no
//! finite record gives exactly 0 or 1, so a few unlucky throws never make a hit impossible for
//! the MDP. Which throws count (all so far, or the last W of the behaviour so that the rate
//! follows an improving learner) is the caller's choice.
//!
//! # Numerics
//! With γ = γ̄_b + σ_b z, z ~ N(0, I_d), the integral is E_z\[f(z)\], and
//! |γ − γ̄_k|² = |δ_k + σ_b z|², δ_k = γ̄_b − γ̄_k. Write z = Σⱼ uⱼ qⱼ + z⊥ with q₁..q_r an
//! orthonormal basis of span{δ_k} (Gram–Schmidt; r ≤ min(d, K − 1)); then
//! |γ − γ̄_k|² = |c_k + σ_b u|² + σ²_b t with c_k the coordinates of δ_k and t = |z⊥|² ~ χ²_{d−r}.
//! The integrand depends on z only through (u, t), exactly, so
//! - u (r-dimensional, standard normal) is integrated by a tensor Gauss–Hermite rule of order n
//!   per axis ([`GaussRule::hermite`]): n^r points (the game: K = 3, d = 2, so r = 2);
//! - t enters only if the variances differ and d > r (otherwise σ²_b t/(2σ²_k) is the same for
//!   every k and cancels in the ratio); then by an n-point generalized Gauss–Laguerre rule for
//!   t/2 ~ Gamma((d − r)/2, 1) ([`GaussRule::gamma`]).
//!
//! The ratio is evaluated as a softmax of the log-densities (shifted by their maximum), so it
//! neither overflows nor underflows for far-apart or very narrow policies. Each row is divided by
//! the quadrature's total weight, so the hit shares sum to 1 to rounding.
//!
//! # Accuracy
//! The rule is exact for integrands polynomial of degree ≤ 2n − 1 in each variable; the ratio is
//! smooth (analytic), so the error falls geometrically with n, slowly when σ_b is large against
//! another policy's σ_k (the ratio then has features of width σ_k/σ_b in z) or against the
//! spacing of the means (steep logistic fronts). [`transition_matrix_with_estimate`] returns the
//! largest difference between orders n and 2n as an error estimate of the order-n result (the
//! order-2n result is returned). The convergence is sub-geometric (the ratio is a logistic-like
//! front whose complex poles lie at a distance ~π σ_b/|δ| from the real axis). Measured in the
//! tests (`core/tests/strategy_transition.rs`, run with `--nocapture`):
//! - 1-D, equal variances, against a 24 001-point trapezoid reference of the logistic identity,
//!   separation a = |δ|/σ: at n = 8 / 16 / 32 the error is 3.0e-6 / 9.9e-10 / 1.1e-13 at a = 1,
//!   5.4e-4 / 6.0e-6 / 4.2e-8 at a = 2, 1.6e-3 / 4.2e-4 / 2.5e-5 at a = 4;
//! - 2-D, three policies with variances 0.5 to 1.2, against an 801² trapezoid grid: 2.1e-3 /
//!   1.1e-4 / 1.4e-5;
//! - 3-D, two policies with unequal variances (the Gauss–Laguerre path): 9.1e-4 / 1.9e-5 / 9.9e-8.
//!
//! In every tested case the n-vs-2n estimate was at least 1/1.5 of the order-n error (usually
//! above it). For planning, n = 16 (error ~1e-4) is ample.
//!
//! # Cost
//! Per behaviour n^r (×n if t is integrated) points, each K exponentials and K·r multiply-adds;
//! for the game at n = 16: 3 × 256 × 3 = 2 304 `exp`. Measured on the board (QEMU 7.2
//! `mps2-an386`, Cortex-M4F, `-icount shift=0`, 1 SysTick tick = 40 instructions; the `diag`
//! image's `diag strategy` line: `cargo build --release -p metaprim-firmware --target
//! thumbv7em-none-eabihf --features diag`, then boot it under QEMU with `-icount shift=0`): one
//! f32 transition matrix (3 behaviours × 4 outcomes, dim 2, n = 16) 6 121 ticks ≈ **245 k
//! instructions**; one policy iteration on the score MDP 126 ticks ≈ 5.0 k; building the order-16
//! rule (f64 in software, once) 43 893 ticks ≈ 1.76 M.

use super::quadrature::GaussRule;
use super::StrategyError;
use crate::crkr::MAX_META_DIM;
use crate::Real;

/// Largest number of behaviours aiming at targets (= hit outcomes). The miss is one more
/// outcome.
pub const MAX_TARGETS: usize = 4;
/// Largest number of outcomes of a throw: the hit outcomes plus the miss.
pub const MAX_OUTCOMES: usize = MAX_TARGETS + 1;

/// The transition probabilities of the aiming behaviours: row b = behaviour "aim at target b",
/// columns 0..K = "target o was hit", column K = miss. Every row sums to 1 (to rounding).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TransitionMatrix<T> {
    k: usize,
    p: [[T; MAX_OUTCOMES]; MAX_TARGETS],
}

impl<T: Real> TransitionMatrix<T> {
    /// A matrix from rows given as `[hit 0, .., hit K−1, miss]` (K = `rows.len()`, 1 to
    /// [`MAX_TARGETS`]); each entry finite in [0, 1] and each row summing to 1 within `tol`.
    /// For callers that have probabilities from elsewhere (e.g. perfect accuracy in a test).
    pub fn from_rows(rows: &[[T; MAX_OUTCOMES]], tol: T) -> Result<Self, StrategyError> {
        let k = rows.len();
        if k == 0 || k > MAX_TARGETS {
            return Err(StrategyError::DimensionMismatch);
        }
        let mut p = [[T::ZERO; MAX_OUTCOMES]; MAX_TARGETS];
        for (b, row) in rows.iter().enumerate() {
            let mut sum = T::ZERO;
            for (o, &v) in row[..=k].iter().enumerate() {
                if !v.is_finite() {
                    return Err(StrategyError::NotFinite);
                }
                if v < T::ZERO || v > T::ONE {
                    return Err(StrategyError::BadProbability);
                }
                p[b][o] = v;
                sum += v;
            }
            if (sum - T::ONE).abs() > tol || row[k + 1..].iter().any(|&v| v != T::ZERO) {
                return Err(StrategyError::BadProbability);
            }
        }
        Ok(Self { k, p })
    }

    /// Number K of aiming behaviours (= hit outcomes).
    pub fn targets(&self) -> usize {
        self.k
    }

    /// P(target `o` hit | behaviour `b`); 0 for indices out of range.
    pub fn hit(&self, b: usize, o: usize) -> T {
        if b < self.k && o < self.k {
            self.p[b][o]
        } else {
            T::ZERO
        }
    }

    /// P(miss | behaviour `b`); 0 for `b` out of range.
    pub fn miss(&self, b: usize) -> T {
        if b < self.k {
            self.p[b][self.k]
        } else {
            T::ZERO
        }
    }

    /// P(intended outcome | b) = P(target b hit | aim at b), the quantity of paper Fig. 19/22.
    pub fn intended(&self, b: usize) -> T {
        self.hit(b, b)
    }

    /// Row `b` as `[hit 0, .., hit K−1, miss]` (length K + 1); empty for `b` out of range.
    pub fn row(&self, b: usize) -> &[T] {
        if b < self.k {
            &self.p[b][..=self.k]
        } else {
            &[]
        }
    }
}

/// Laplace's rule of succession for a miss rate: (misses + 1)/(throws + 2). Suggested estimator
/// of m_b (see the module docs); `misses` above `throws` is clamped to `throws`.
pub fn laplace_miss_rate<T: Real>(misses: u32, throws: u32) -> T {
    let m = misses.min(throws);
    T::from_f64((f64::from(m) + 1.0) / (f64::from(throws) + 2.0))
}

/// The transition matrix of K behaviours with policies N(`means[b]`, `variances[b]` I) in
/// dimension `dim` and miss rates `miss_rates[b]` (module docs), by the tensor Gauss–Hermite
/// `rule` (usually [`GaussRule::hermite`]; order n per axis).
///
/// `means` is row-major K × `dim`; K = `variances.len()` = `miss_rates.len()`, 1 to
/// [`MAX_TARGETS`]; `dim` 1 to [`MAX_META_DIM`]. Errors: wrong lengths or dimensions
/// ([`StrategyError::DimensionMismatch`]), NaN or infinite input ([`StrategyError::NotFinite`]),
/// a variance ≤ 0 ([`StrategyError::NonPositiveVariance`]), a miss rate outside [0, 1]
/// ([`StrategyError::BadProbability`]).
pub fn transition_matrix<T: Real>(
    means: &[T],
    variances: &[T],
    miss_rates: &[T],
    dim: usize,
    rule: &GaussRule<T>,
) -> Result<TransitionMatrix<T>, StrategyError> {
    let k = check(means, variances, miss_rates, dim)?;
    let mut out = TransitionMatrix {
        k,
        p: [[T::ZERO; MAX_OUTCOMES]; MAX_TARGETS],
    };
    // The Laguerre rule depends only on d − r; build it once per distinct value.
    let mut gamma: Option<(usize, GaussRule<T>)> = None;
    let equal_var = variances.iter().all(|&v| v == variances[0]);
    for b in 0..k {
        let mut shares = [T::ZERO; MAX_TARGETS];
        overlap_row(
            means,
            variances,
            dim,
            b,
            rule,
            equal_var,
            &mut gamma,
            &mut shares,
        )?;
        let m = miss_rates[b];
        for o in 0..k {
            out.p[b][o] = (T::ONE - m) * shares[o];
        }
        out.p[b][k] = m;
    }
    Ok(out)
}

/// [`transition_matrix`] at orders n (`coarse`) and 2n or higher (`fine`); returns the fine
/// result and max_{b,o} |P_coarse − P_fine|, an estimate of the coarse result's error (and a
/// generous bound on the fine one's, whose error is far smaller for a smooth integrand).
pub fn transition_matrix_with_estimate<T: Real>(
    means: &[T],
    variances: &[T],
    miss_rates: &[T],
    dim: usize,
    coarse: &GaussRule<T>,
    fine: &GaussRule<T>,
) -> Result<(TransitionMatrix<T>, T), StrategyError> {
    let a = transition_matrix(means, variances, miss_rates, dim, coarse)?;
    let b = transition_matrix(means, variances, miss_rates, dim, fine)?;
    let mut err = T::ZERO;
    for r in 0..a.k {
        for o in 0..=a.k {
            err = err.max((a.p[r][o] - b.p[r][o]).abs());
        }
    }
    Ok((b, err))
}

fn check<T: Real>(
    means: &[T],
    variances: &[T],
    miss_rates: &[T],
    dim: usize,
) -> Result<usize, StrategyError> {
    let k = variances.len();
    if k == 0
        || k > MAX_TARGETS
        || dim == 0
        || dim > MAX_META_DIM
        || miss_rates.len() != k
        || means.len() != k * dim
    {
        return Err(StrategyError::DimensionMismatch);
    }
    if !means
        .iter()
        .chain(variances)
        .chain(miss_rates)
        .all(|v| v.is_finite())
    {
        return Err(StrategyError::NotFinite);
    }
    if variances.iter().any(|&v| v <= T::ZERO) {
        return Err(StrategyError::NonPositiveVariance);
    }
    if miss_rates.iter().any(|&m| m < T::ZERO || m > T::ONE) {
        return Err(StrategyError::BadProbability);
    }
    Ok(k)
}

/// The hit shares ∫ p^b p^o / Σ_k p^k for one behaviour b into `shares[..K]` (module docs).
#[allow(clippy::too_many_arguments)]
fn overlap_row<T: Real>(
    means: &[T],
    variances: &[T],
    dim: usize,
    b: usize,
    rule: &GaussRule<T>,
    equal_var: bool,
    gamma: &mut Option<(usize, GaussRule<T>)>,
    shares: &mut [T; MAX_TARGETS],
) -> Result<(), StrategyError> {
    let k = variances.len();
    let mu_b = &means[b * dim..(b + 1) * dim];
    // Orthonormal basis of span{δ_j} by modified Gram–Schmidt, twice (re-orthogonalization).
    let mut basis = [[T::ZERO; MAX_META_DIM]; MAX_TARGETS];
    let mut r = 0usize;
    for j in 0..k {
        if j == b {
            continue;
        }
        let mut v = [T::ZERO; MAX_META_DIM];
        let mut norm0 = T::ZERO;
        for i in 0..dim {
            v[i] = mu_b[i] - means[j * dim + i];
            norm0 += v[i] * v[i];
        }
        for _ in 0..2 {
            for q in &basis[..r] {
                let dot = (0..dim).fold(T::ZERO, |a, i| a + v[i] * q[i]);
                for i in 0..dim {
                    v[i] -= dot * q[i];
                }
            }
        }
        let norm = (0..dim).fold(T::ZERO, |a, i| a + v[i] * v[i]);
        // A residual at rounding level means δ_j is (numerically) in the span already.
        let tiny = T::from_f64(1e6) * T::EPSILON * T::EPSILON * norm0;
        if norm > tiny && norm > T::ZERO && r < dim {
            let inv = T::ONE / norm.sqrt();
            for i in 0..dim {
                basis[r][i] = v[i] * inv;
            }
            r += 1;
        }
    }
    // Coordinates c_j of δ_j in the basis, and per-component constants.
    let mut c = [[T::ZERO; MAX_TARGETS]; MAX_TARGETS];
    let mut log_norm = [T::ZERO; MAX_TARGETS];
    let half_dim = T::from_usize(dim) * T::from_f64(0.5);
    for j in 0..k {
        for (q, cj) in basis[..r].iter().zip(c[j].iter_mut()) {
            *cj = (0..dim).fold(T::ZERO, |a, i| a + (mu_b[i] - means[j * dim + i]) * q[i]);
        }
        log_norm[j] = -half_dim * variances[j].ln();
    }
    let var_b = variances[b];
    let sigma_b = var_b.sqrt();
    // The t = |z⊥|² variable: only if it does not cancel.
    let perp = dim - r;
    let use_t = perp > 0 && !equal_var;
    if use_t && gamma.map(|(m, _)| m) != Some(perp) {
        *gamma = Some((perp, GaussRule::gamma(rule.order(), perp as f64 * 0.5)?));
    }
    let two = T::from_f64(2.0);
    let (t_nodes, t_weights): (&[T], &[T]) = match (use_t, gamma.as_ref()) {
        (true, Some((_, g))) => (g.nodes(), g.weights()),
        _ => (&[T::ZERO], &[T::ONE]),
    };
    let (x, w) = (rule.nodes(), rule.weights());
    let n = x.len();
    let mut acc = [T::ZERO; MAX_TARGETS];
    let mut total = T::ZERO;
    let mut idx = [0usize; MAX_TARGETS];
    loop {
        // Point u = (x[idx_0], .., x[idx_{r−1}]) with weight Π w.
        let mut wu = T::ONE;
        let mut base = [T::ZERO; MAX_TARGETS]; // |c_j + σ_b u|²
        for a in 0..r {
            wu *= w[idx[a]];
            let su = sigma_b * x[idx[a]];
            for j in 0..k {
                let e = c[j][a] + su;
                base[j] += e * e;
            }
        }
        for (&tn, &tw) in t_nodes.iter().zip(t_weights) {
            let t = two * tn; // χ²_{d−r} = 2 · Gamma((d−r)/2, 1)
            let mut lg = [T::ZERO; MAX_TARGETS];
            let mut mx = -T::MAX;
            for j in 0..k {
                lg[j] = log_norm[j] - (base[j] + var_b * t) / (two * variances[j]);
                mx = mx.max(lg[j]);
            }
            let mut sum = T::ZERO;
            for l in lg[..k].iter_mut() {
                *l = (*l - mx).exp();
                sum += *l;
            }
            let wt = wu * tw;
            for j in 0..k {
                acc[j] += wt * lg[j] / sum;
            }
            total += wt;
        }
        // Odometer over r digits in 0..n.
        let mut a = 0;
        while a < r {
            idx[a] += 1;
            if idx[a] < n {
                break;
            }
            idx[a] = 0;
            a += 1;
        }
        if a == r {
            break;
        }
    }
    for j in 0..k {
        let v = acc[j] / total;
        if !v.is_finite() {
            return Err(StrategyError::NotFinite);
        }
        shares[j] = v.clamp_to(T::ZERO, T::ONE);
    }
    Ok(())
}
