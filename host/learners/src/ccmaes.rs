//! Contextual CMA-ES (C-CMA-ES): the second modern baseline (issue 27), after Abdolmaleki,
//! Price, Lau, Reis and Neumann (2017), "Contextual Covariance Matrix Adaptation Evolutionary
//! Strategies", IJCAI, and BOLeRo's `CCMAESOptimizer` (`bolero/optimizer/ccmaes.py`).
//!
//! Policy: a Gaussian linear in features of the state, γ ~ N(Aφ(s), σ²C), φ the affine or
//! quadratic monomials of the state scaled to [−1, 1] ([`Features`], as C-REPS). It starts at
//! the constant mean γ⁰ (the task's first demonstration) with σ = `sigma0` and
//! C = diag(scale_d²).
//!
//! One *generation* is `population` (λ) episodes drawn with the same policy. After each:
//! 1. A baseline V(s) = βᵀψ(s), ψ the quadratic features, is fitted to the returns R = −cost by
//!    ridge regression (γ_ridge = `ridge`); advantages Aᵢ = Rᵢ − V(sᵢ) remove what the context
//!    alone explains.
//! 2. The samples are ranked by advantage and weighted wᵢ ∝ ln(λ + ½) − ln i, i = 1..λ (CMA-ES's
//!    log weights, Hansen 2016, "The CMA Evolution Strategy: A Tutorial", eq. 49, over all λ
//!    ranks as BOLeRo does, not the tutorial's best ⌊λ/2⌋); μ_eff = 1 / Σ wᵢ². With ⌊λ/2⌋ the
//!    quadratic mean's regression (6 features per meta-parameter on the cannon) rested on 7
//!    samples at λ = 15 and diverged (a tune's trial, σ₀ 2.02: no finite outcome), and the
//!    default quadratic C-CMA-ES ended 3 000 cannon shots at +327 % over the optimum against
//!    +86 % with all λ (`--runs 10 --seed 1`; affine: +1.02 % against +0.94 %).
//! 3. The mean: weighted least squares A' = argmin Σ wᵢ ‖γᵢ − Aφ(sᵢ)‖² (+ a ridge toward A).
//! 4. Evolution paths from the mean's shift at the generation's mean feature vector φ̄,
//!    δ = (A' − A)φ̄ / σ: p_σ ← (1 − c_σ) p_σ + √(c_σ(2 − c_σ)μ_eff) C^{−½} δ and
//!    p_c ← (1 − c_c) p_c + h_σ √(c_c(2 − c_c)μ_eff) δ.
//! 5. Covariance: C ← (1 − c₁ − c_μ) C + c₁ p_c p_cᵀ + c_μ Σ wᵢ yᵢ yᵢᵀ with
//!    yᵢ = (γᵢ − Aφ(sᵢ)) / σ, each sample's deviation from the *old* mean at its own state (the
//!    paper's; BOLeRo takes every deviation at φ̄).
//! 6. Step size: σ ← σ exp(min(0.6, (c_σ / d_σ)(‖p_σ‖ / E‖N(0, I)‖ − 1))) (the cap at 0.6 is
//!    BOLeRo's guard against a blow-up).
//!
//! The learning rates are the tutorial's defaults (its Table 1) for a search space of dimension
//! n = meta-parameters + state dimensions, as BOLeRo sets n (a contextual mean has more
//! parameters than γ alone); the default population is BOLeRo's
//! `4 + ⌊3 ln n⌋ (1 + 2 · state dimensions)` (24 for the cannon). Every episode is a sample (no
//! acceptance rule).

use super::creps::{add_gaussian, linear_mean, FeatureMap, Features};
use super::options::{json, positive, within, OptionError};
use super::{ConfigError, LearnError, Learner};
use metaprim_core::Rng;
use metaprim_episode::Outcome;
use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// Largest population the learner accepts (each generation's fit is O(λ · features²)).
pub const MAX_POPULATION: usize = 100_000;

/// Largest log step of σ in one generation (BOLeRo's cap: a factor e^0.6 ≈ 1.8).
const MAX_LOG_STEP: f64 = 0.6;

/// Options of the C-CMA-ES learner.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CcmaesConfig {
    /// Episodes per generation λ (`None`: BOLeRo's default for the task's dimensions).
    pub population: Option<usize>,
    /// Initial step size σ₀ (the exploration standard deviation is σ₀ · scale_d).
    pub sigma0: f64,
    /// Per meta-parameter multiplier of σ₀ (the initial C is diag(scale²)).
    pub sigma_scale: Vec<f64>,
    /// Ridge of the baseline's and the mean's regressions.
    pub ridge: f64,
    /// State features of the policy mean (the baseline is always quadratic).
    pub features: Features,
}

impl Default for CcmaesConfig {
    fn default() -> Self {
        Self {
            population: None,
            sigma0: 1.0,
            sigma_scale: vec![1.0, 1.0],
            ridge: 1e-4,
            features: Features::Quadratic,
        }
    }
}

/// BOLeRo's default population for `meta_dim` meta-parameters over `state_dim` state
/// dimensions: 4 + ⌊3 ln(meta_dim + state_dim)⌋ (1 + 2 state_dim).
pub fn default_population(meta_dim: usize, state_dim: usize) -> usize {
    let n = (meta_dim + state_dim).max(1) as f64;
    4 + (3.0 * n.ln()).floor() as usize * (1 + 2 * state_dim)
}

/// The generation's learning rates (Hansen's tutorial, Table 1) for dimension `n` and weights
/// with effective number `mu_eff`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Rates {
    c_sigma: f64,
    d_sigma: f64,
    c_c: f64,
    c_1: f64,
    c_mu: f64,
    /// E‖N(0, I)‖ for dimension n (the tutorial's approximation).
    chi_n: f64,
    /// The search space's dimension n.
    n: f64,
    /// The weights' effective number μ_eff.
    mu_eff: f64,
}

impl Rates {
    fn new(n: usize, mu_eff: f64) -> Self {
        let n = n as f64;
        let c_sigma = (mu_eff + 2.0) / (n + mu_eff + 5.0);
        let d_sigma = 1.0 + 2.0 * (((mu_eff - 1.0) / (n + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
        let c_c = (4.0 + mu_eff / n) / (n + 4.0 + 2.0 * mu_eff / n);
        let c_1 = 2.0 / ((n + 1.3).powi(2) + mu_eff);
        let c_mu = (2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / ((n + 2.0).powi(2) + mu_eff))
            .min(1.0 - c_1)
            .max(0.0);
        let chi_n = n.sqrt() * (1.0 - 1.0 / (4.0 * n) + 1.0 / (21.0 * n * n));
        Self {
            c_sigma,
            d_sigma,
            c_c,
            c_1,
            c_mu,
            chi_n,
            n,
            mu_eff,
        }
    }
}

/// CMA-ES's positive log weights over all `lambda` ranks (BOLeRo's): rank i gets
/// ln(λ + ½) − ln i, normalised to sum 1.
fn rank_weights(lambda: usize) -> Vec<f64> {
    let mu = lambda.max(1);
    let raw: Vec<f64> = (1..=mu)
        .map(|i| (mu as f64 + 0.5).ln() - (i as f64).ln())
        .collect();
    let s: f64 = raw.iter().sum();
    raw.iter().map(|w| w / s).collect()
}

/// One sample of the current generation: φ(s), ψ(s), γ, R.
#[derive(Clone, Debug)]
struct Shot {
    phi: Vec<f64>,
    psi: Vec<f64>,
    meta: Vec<f64>,
    ret: f64,
}

/// The C-CMA-ES learner.
#[derive(Clone, Debug)]
pub struct Ccmaes {
    cfg: CcmaesConfig,
    map: FeatureMap,
    baseline: FeatureMap,
    /// Mean weights A (features × meta_dim).
    a: DMatrix<f64>,
    /// C (meta_dim × meta_dim) and its Cholesky factor (lower).
    cov: DMatrix<f64>,
    chol: DMatrix<f64>,
    sigma: f64,
    p_sigma: DVector<f64>,
    p_c: DVector<f64>,
    lambda: usize,
    weights: Vec<f64>,
    rates: Rates,
    /// Generations done.
    generation: u64,
    shots: Vec<Shot>,
    rng: Rng,
}

impl Ccmaes {
    /// C-CMA-ES starting from the constant mean `initial` over the state box `bounds`.
    pub fn new(
        cfg: CcmaesConfig,
        bounds: &[(f64, f64)],
        initial: &[f64],
        seed: u64,
    ) -> Result<Self, LearnError> {
        let dg = initial.len();
        let lambda = cfg
            .population
            .unwrap_or_else(|| default_population(dg, bounds.len()));
        let ok = (4..=MAX_POPULATION).contains(&lambda)
            && cfg.sigma0 > 0.0
            && cfg.sigma0.is_finite()
            && cfg.ridge > 0.0
            && cfg.ridge.is_finite()
            && dg > 0
            && cfg.sigma_scale.len() == dg
            && cfg.sigma_scale.iter().all(|v| *v > 0.0 && v.is_finite())
            && !bounds.is_empty()
            && bounds
                .iter()
                .all(|(lo, hi)| hi > lo && lo.is_finite() && hi.is_finite());
        if !ok {
            return Err(ConfigError::OutOfRange {
                learner: "ccmaes",
                option: "sigma0, ridge, sigma scales > 0 and finite; 4 <= population <= 100000; \
                         one sigma scale per meta-parameter; a finite state box",
            }
            .into());
        }
        let map = FeatureMap {
            bounds: bounds.to_vec(),
            kind: cfg.features,
        };
        let baseline = FeatureMap {
            bounds: bounds.to_vec(),
            kind: Features::Quadratic,
        };
        let mut a = DMatrix::zeros(map.len(), dg);
        for (d, &g) in initial.iter().enumerate() {
            a[(0, d)] = g;
        }
        let cov = DMatrix::from_fn(dg, dg, |i, j| {
            if i == j {
                cfg.sigma_scale[i].powi(2)
            } else {
                0.0
            }
        });
        let chol = DMatrix::from_fn(dg, dg, |i, j| if i == j { cfg.sigma_scale[i] } else { 0.0 });
        let weights = rank_weights(lambda);
        let mu_eff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let rates = Rates::new(dg + bounds.len(), mu_eff);
        Ok(Self {
            sigma: cfg.sigma0,
            cfg,
            map,
            baseline,
            a,
            cov,
            chol,
            p_sigma: DVector::zeros(dg),
            p_c: DVector::zeros(dg),
            lambda,
            weights,
            rates,
            generation: 0,
            shots: Vec::with_capacity(lambda),
            rng: Rng::new(seed),
        })
    }

    /// Episodes per generation λ.
    pub fn population(&self) -> usize {
        self.lambda
    }

    /// The current step size σ.
    pub fn step_size(&self) -> f64 {
        self.sigma
    }

    /// The exploration covariance σ²C.
    pub fn covariance(&self) -> DMatrix<f64> {
        &self.cov * (self.sigma * self.sigma)
    }

    fn mean(&self, phi: &[f64], out: &mut [f64]) {
        linear_mean(&self.a, phi, out);
    }

    /// Ridge least squares: the `x` minimising Σ wᵢ ‖yᵢ − xᵀfᵢ‖² + ρ ‖x − x₀‖² (rows of
    /// `f`, targets `y` as rows, `x0` the prior).
    fn weighted_ridge(
        f: &[&[f64]],
        y: &[&[f64]],
        w: &[f64],
        rho: f64,
        x0: &DMatrix<f64>,
        what: &'static str,
    ) -> Result<DMatrix<f64>, LearnError> {
        let nf = x0.nrows();
        let dy = x0.ncols();
        let mut lhs = DMatrix::<f64>::identity(nf, nf) * rho;
        let mut rhs = x0 * rho;
        for ((fi, yi), &wi) in f.iter().zip(y).zip(w) {
            if wi == 0.0 {
                continue;
            }
            for i in 0..nf {
                for j in 0..nf {
                    lhs[(i, j)] += wi * fi[i] * fi[j];
                }
                for k in 0..dy {
                    rhs[(i, k)] += wi * fi[i] * yi[k];
                }
            }
        }
        Ok(lhs.cholesky().ok_or(LearnError::Numeric(what))?.solve(&rhs))
    }

    /// One generation's update (steps 1-6 of the module docs).
    fn update(&mut self) -> Result<(), LearnError> {
        let n = self.shots.len();
        let dg = self.a.ncols();
        // 1. Baseline and advantages.
        let psi: Vec<&[f64]> = self.shots.iter().map(|s| s.psi.as_slice()).collect();
        let rets: Vec<[f64; 1]> = self.shots.iter().map(|s| [s.ret]).collect();
        let rets_ref: Vec<&[f64]> = rets.iter().map(|r| r.as_slice()).collect();
        let beta = Self::weighted_ridge(
            &psi,
            &rets_ref,
            &vec![1.0; n],
            self.cfg.ridge,
            &DMatrix::zeros(self.baseline.len(), 1),
            "C-CMA-ES: baseline regression",
        )?;
        let adv: Vec<f64> = self
            .shots
            .iter()
            .map(|s| {
                s.ret
                    - s.psi
                        .iter()
                        .enumerate()
                        .map(|(k, p)| p * beta[(k, 0)])
                        .sum::<f64>()
            })
            .collect();
        // 2. Ranks (best advantage first; ties by order, so the update is deterministic).
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&i, &j| adv[j].total_cmp(&adv[i]).then(i.cmp(&j)));
        let mut w = vec![0.0; n];
        for (rank, &i) in order.iter().enumerate() {
            w[i] = self.weights[rank];
        }
        let r = self.rates;
        let mu_eff = r.mu_eff;
        // 3. The mean.
        let phi: Vec<&[f64]> = self.shots.iter().map(|s| s.phi.as_slice()).collect();
        let metas: Vec<&[f64]> = self.shots.iter().map(|s| s.meta.as_slice()).collect();
        let a_new = Self::weighted_ridge(
            &phi,
            &metas,
            &w,
            self.cfg.ridge,
            &self.a,
            "C-CMA-ES: mean regression",
        )?;
        // 4. Evolution paths.
        let nf = self.map.len();
        let mut mean_phi = DVector::<f64>::zeros(nf);
        for p in &phi {
            for (m, v) in mean_phi.iter_mut().zip(p.iter()) {
                *m += v / n as f64;
            }
        }
        let delta = (a_new.transpose() - self.a.transpose()) * &mean_phi / self.sigma;
        let eig = SymmetricEigen::new(self.cov.clone());
        let inv_sqrt =
            DMatrix::from_diagonal(&eig.eigenvalues.map(|v| 1.0 / v.max(f64::EPSILON).sqrt()));
        let c_inv_sqrt = &eig.eigenvectors * inv_sqrt * eig.eigenvectors.transpose();
        self.p_sigma = &self.p_sigma * (1.0 - r.c_sigma)
            + &c_inv_sqrt * &delta * (r.c_sigma * (2.0 - r.c_sigma) * mu_eff).sqrt();
        self.generation += 1;
        let ps_norm = self.p_sigma.norm();
        let n_dim = r.n;
        let decay = (1.0 - (1.0 - r.c_sigma).powf(2.0 * self.generation as f64)).sqrt();
        let h_sigma = ps_norm / decay.max(1e-300) < (1.4 + 2.0 / (n_dim + 1.0)) * r.chi_n;
        let h = if h_sigma { 1.0 } else { 0.0 };
        self.p_c =
            &self.p_c * (1.0 - r.c_c) + &delta * (h * (r.c_c * (2.0 - r.c_c) * mu_eff).sqrt());
        // 5. Covariance, from each sample's deviation from the old mean at its own state.
        let mut rank_mu = DMatrix::<f64>::zeros(dg, dg);
        let mut old = vec![0.0; dg];
        for (s, &wi) in self.shots.iter().zip(&w) {
            if wi == 0.0 {
                continue;
            }
            self.mean(&s.phi, &mut old);
            let y = DVector::from_iterator(
                dg,
                s.meta.iter().zip(&old).map(|(g, m)| (g - m) / self.sigma),
            );
            rank_mu += &y * y.transpose() * wi;
        }
        let c1a = r.c_1 * (1.0 - (1.0 - h) * r.c_c * (2.0 - r.c_c));
        let mut cov = &self.cov * (1.0 - c1a - r.c_mu)
            + &self.p_c * self.p_c.transpose() * r.c_1
            + rank_mu * r.c_mu;
        // Symmetrise against rounding.
        cov = (&cov + cov.transpose()) * 0.5;
        // 6. Step size.
        let log_step = ((r.c_sigma / r.d_sigma) * (ps_norm / r.chi_n - 1.0)).min(MAX_LOG_STEP);
        let sigma = self.sigma * log_step.exp();
        let chol = cov
            .clone()
            .cholesky()
            .ok_or(LearnError::Numeric(
                "C-CMA-ES: covariance not positive definite",
            ))?
            .l();
        if a_new
            .iter()
            .chain(chol.iter())
            .chain(self.p_sigma.iter())
            .chain(self.p_c.iter())
            .any(|v| !v.is_finite())
            || !(sigma > 0.0 && sigma.is_finite())
        {
            return Err(LearnError::Numeric("C-CMA-ES: policy not finite"));
        }
        self.a = a_new;
        self.cov = cov;
        self.chol = chol;
        self.sigma = sigma;
        self.shots.clear();
        Ok(())
    }
}

impl Learner for Ccmaes {
    fn name(&self) -> String {
        "ccmaes".into()
    }
    fn sample(&mut self, state: &[f64], meta_out: &mut [f64]) -> Result<(), LearnError> {
        let phi = self.map.features(state);
        self.mean(&phi, meta_out);
        add_gaussian(&self.chol, self.sigma, &mut self.rng, meta_out);
        Ok(())
    }
    fn observe(
        &mut self,
        state: &[f64],
        meta: &[f64],
        outcome: &Outcome,
    ) -> Result<(), LearnError> {
        if !outcome.cost.is_finite() || meta.iter().any(|v| !v.is_finite()) {
            return Err(LearnError::Numeric(
                "C-CMA-ES: a non-finite cost or meta-parameter was observed",
            ));
        }
        self.shots.push(Shot {
            phi: self.map.features(state),
            psi: self.baseline.features(state),
            meta: meta.to_vec(),
            ret: -outcome.cost,
        });
        if self.shots.len() >= self.lambda {
            self.update()?;
        }
        Ok(())
    }
    fn predict(&mut self, state: &[f64], meta_out: &mut [f64]) -> Result<(), LearnError> {
        let phi = self.map.features(state);
        self.mean(&phi, meta_out);
        Ok(())
    }
}

/// C-CMA-ES's flags, applied over the task's tuned [`CcmaesConfig`] ([`crate::options`]);
/// `--exploration-scale` (σ₀'s per-meta-parameter scale) is shared ([`crate::SharedArgs`]).
#[derive(clap::Args, Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub struct CcmaesArgs {
    /// C-CMA-ES episodes per generation λ, 4 to 100000 [default: BOLeRo's
    /// 4 + ⌊3 ln(meta + state dimensions)⌋ (1 + 2 state dimensions), 24 for the cannon].
    #[arg(long)]
    pub ccmaes_population: Option<usize>,
    /// C-CMA-ES initial step size σ₀ (times --exploration-scale) [default: 1].
    #[arg(long)]
    pub ccmaes_sigma: Option<f64>,
    /// C-CMA-ES state features of the policy mean [default: quadratic; the baseline is always
    /// quadratic].
    #[arg(long, value_enum)]
    pub ccmaes_features: Option<Features>,
}

impl CcmaesArgs {
    /// The flags of this group, as typed, with whether each was given (C-CMA-ES only).
    pub fn given(&self) -> [(&'static str, bool); 3] {
        [
            ("--ccmaes-population", self.ccmaes_population.is_some()),
            ("--ccmaes-sigma", self.ccmaes_sigma.is_some()),
            ("--ccmaes-features", self.ccmaes_features.is_some()),
        ]
    }

    /// These flags over a settings file's: a flag wins.
    pub fn over(&self, file: &Self) -> Self {
        Self {
            ccmaes_population: self.ccmaes_population.or(file.ccmaes_population),
            ccmaes_sigma: self.ccmaes_sigma.or(file.ccmaes_sigma),
            ccmaes_features: self.ccmaes_features.or(file.ccmaes_features),
        }
    }

    /// Applies the given options to `cfg`, checked: the population 4 to [`MAX_POPULATION`],
    /// σ₀ positive.
    pub fn apply(&self, cfg: &mut CcmaesConfig) -> Result<(), OptionError> {
        if let Some(v) = self.ccmaes_population {
            cfg.population = Some(within("--ccmaes-population", v, 4, MAX_POPULATION)?);
        }
        if let Some(v) = self.ccmaes_sigma {
            cfg.sigma0 = positive("--ccmaes-sigma", v)?;
        }
        if let Some(f) = self.ccmaes_features {
            cfg.features = f;
        }
        Ok(())
    }

    /// C-CMA-ES's settings of `cfg` as the flags take them (the population `null`: the
    /// default for the task's dimensions).
    pub fn describe(cfg: &CcmaesConfig, out: &mut Vec<(&'static str, serde_json::Value)>) {
        out.extend([
            ("ccmaes-population", json(&cfg.population)),
            ("ccmaes-sigma", json(&cfg.sigma0)),
            ("ccmaes-features", json(&cfg.features)),
        ]);
    }
}

/// C-CMA-ES's tunable options for `metaprim tune` ([`crate::space`]), around the task's `cfg`:
/// `ccmaes-sigma` (the initial step size σ₀, log over 1/5 to 5 times the default) and
/// `ccmaes-population` (λ, the episodes of a generation, int-log over 8 to 200); structural:
/// `ccmaes-features` (affine or quadratic state features of the mean).
pub fn space(cfg: &CcmaesConfig) -> Vec<crate::space::Dim> {
    use crate::space::{Dim, Kind, Scale};
    vec![
        Dim::scalar(
            "ccmaes-sigma",
            cfg.sigma0 / 5.0,
            cfg.sigma0 * 5.0,
            Scale::Log,
            Kind::Positive,
        ),
        Dim::scalar(
            "ccmaes-population",
            8.0,
            200.0,
            Scale::IntLog,
            Kind::Integer {
                min: 4,
                max: MAX_POPULATION as u64,
            },
        ),
        Dim::choices("ccmaes-features", &["affine", "quadratic"]).structural(),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(cost: f64) -> Outcome {
        Outcome {
            cost,
            accepted: true,
            info: (),
        }
    }

    /// BOLeRo's test problem: a linear contextual sphere, cost ‖γ − G s‖², with the optimum
    /// γ*(s) = G s linear in the state.
    fn sphere_cost(g: &[[f64; 2]; 3], s: &[f64], meta: &[f64]) -> f64 {
        (0..3)
            .map(|i| (meta[i] - (g[i][0] * s[0] + g[i][1] * s[1])).powi(2))
            .sum()
    }

    fn mean_cost(l: &mut Ccmaes, g: &[[f64; 2]; 3], states: &[[f64; 2]]) -> f64 {
        let mut m = [0.0; 3];
        states
            .iter()
            .map(|s| {
                l.predict(s, &mut m).unwrap();
                sphere_cost(g, s, &m)
            })
            .sum::<f64>()
            / states.len() as f64
    }

    #[test]
    fn the_default_population_is_boleros() {
        // The cannon: 2 meta-parameters over 2 state dimensions: 4 + ⌊3 ln 4⌋ · 5 = 24.
        assert_eq!(default_population(2, 2), 24);
        // Darts: 3 over 2: 4 + ⌊3 ln 5⌋ · 5 = 24.
        assert_eq!(default_population(3, 2), 24);
        let w = rank_weights(24);
        assert_eq!(w.len(), 24);
        assert!(w.iter().all(|v| *v > 0.0));
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(w.windows(2).all(|p| p[0] > p[1]));
    }

    /// On the linear contextual sphere the mean policy's cost over 50 test states falls by
    /// more than 10⁶-fold within 3000 episodes, from the constant initial mean.
    #[test]
    fn learns_a_linear_contextual_sphere() {
        let g = [[1.0, -0.5], [0.3, 0.8], [-1.2, 0.4]];
        let bounds = [(-1.0, 1.0), (-1.0, 1.0)];
        let cfg = CcmaesConfig {
            sigma_scale: vec![1.0; 3],
            features: Features::Affine,
            ..CcmaesConfig::default()
        };
        let mut l = Ccmaes::new(cfg, &bounds, &[0.0; 3], 7).unwrap();
        let mut rng = Rng::new(11);
        let test: Vec<[f64; 2]> = (0..50)
            .map(|_| [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)])
            .collect();
        let start = mean_cost(&mut l, &g, &test);
        let mut meta = [0.0; 3];
        for _ in 0..3000 {
            let s = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
            l.sample(&s, &mut meta).unwrap();
            let c = sphere_cost(&g, &s, &meta);
            l.observe(&s, &meta, &outcome(c)).unwrap();
        }
        let end = mean_cost(&mut l, &g, &test);
        // Measured (seeds 7 / 11): 1.17 -> 2.3e-18, σ 9.4e-8.
        assert!(end < start * 1e-6, "mean cost {start} -> {end}");
        // The step size shrank with the distance to the optimum.
        assert!(l.step_size() < 1e-3, "sigma {}", l.step_size());
    }

    #[test]
    fn bad_options_and_outcomes_are_refused() {
        let b = [(0.0, 1.0)];
        for cfg in [
            CcmaesConfig {
                sigma0: 0.0,
                ..CcmaesConfig::default()
            },
            CcmaesConfig {
                population: Some(3),
                ..CcmaesConfig::default()
            },
            CcmaesConfig {
                sigma_scale: vec![1.0],
                ..CcmaesConfig::default()
            },
            CcmaesConfig {
                ridge: f64::NAN,
                ..CcmaesConfig::default()
            },
        ] {
            assert!(Ccmaes::new(cfg, &b, &[1.0, 2.0], 1).is_err());
        }
        let mut l = Ccmaes::new(CcmaesConfig::default(), &b, &[1.0, 2.0], 1).unwrap();
        let out = outcome(f64::NAN);
        assert!(l.observe(&[0.5], &[1.0, 2.0], &out).is_err());
    }

    /// Same seed, same numbers.
    #[test]
    fn is_deterministic() {
        let b = [(0.0, 1.0), (0.0, 2.0)];
        let run = || {
            let mut l = Ccmaes::new(CcmaesConfig::default(), &b, &[1.0, 2.0], 5).unwrap();
            let mut m = [0.0; 2];
            let mut rng = Rng::new(3);
            for _ in 0..200 {
                let s = [rng.uniform(0.0, 1.0), rng.uniform(0.0, 2.0)];
                l.sample(&s, &mut m).unwrap();
                let c = (m[0] - s[0]).powi(2) + (m[1] - s[1]).powi(2);
                l.observe(&s, &m, &outcome(c)).unwrap();
            }
            l.predict(&[0.5, 1.0], &mut m).unwrap();
            (m, l.step_size())
        };
        assert_eq!(run(), run());
    }
}
