//! Contextual Relative Entropy Policy Search (C-REPS): the modern baseline of issue 13, in the
//! episodic, contextual form of Deisenroth, Neumann and Peters (2013), "A Survey on Policy Search
//! for Robotics", sec. 2.4.3 (after Peters et al. 2010 and Kupcsik et al. 2013).
//!
//! Policy: a Gaussian linear in features of the state, γ ~ N(Wᵀφ(s), Σ), with φ the affine or
//! quadratic monomials of the state scaled to [−1, 1] per dimension ([`Features`]). It starts at
//! the constant mean γ⁰ (the task's first demonstration, as every learner here) with
//! Σ = diag((σ₀·scale_d)²).
//!
//! Update, every `update_every` episodes over the last `window` (s, γ, R = −cost) samples:
//! 1. The dual of the KL-bounded problem (survey eq. 2.46; η the temperature, ν the weights of
//!    the context-dependent baseline V(s) = νᵀφ(s), φ̄ the mean feature vector of the window)
//!
//!    g(η, ν) = η ε + νᵀφ̄ + η log( (1/N) Σᵢ exp((Rᵢ − νᵀφ(sᵢ)) / η) )
//!
//!    is minimised by argmin's L-BFGS with a Moré–Thuente line search over (log η, ν): the log
//!    keeps η > 0 without a bounded solver (η is floored at `MIN_ETA` against underflow).
//! 2. Sample weights dᵢ ∝ exp((Rᵢ − νᵀφ(sᵢ)) / η); at the optimum their KL divergence from the
//!    uniform weights of the window, Σ dᵢ log(N dᵢ), equals ε (the bound is active) unless η hit
//!    its floor.
//! 3. Weighted maximum likelihood: W = (ΦᵀDΦ + ρI)⁻¹(ΦᵀDΓ + ρW_old) (a small ridge toward the
//!    current mean, as for RWR), Σ the weighted covariance of the residuals with the unbiased
//!    normalisation 1/(1 − Σ dᵢ²).
//!
//! Defaults: ε = 2, a window of 100 samples and an update every 25 episodes are those of
//! BOLeRo's `CREPSOptimizer` (DFKI's Behavior Optimization and Learning for Robots,
//! `bolero/optimizer/creps.py`: `epsilon=2.0`, `n_samples_per_update=100`, `train_freq=25`). Every
//! episode is a sample (C-REPS has no acceptance rule).

use super::options::{at_least_one, json, positive, within, OptionError};
use super::{ConfigError, LearnError, Learner};
use argmin::core::{CostFunction, Executor, Gradient, State};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use metaprim_core::Rng;
use metaprim_episode::Outcome;
use nalgebra::{DMatrix, DVector};
use std::collections::VecDeque;

/// Floor of the temperature η (0 would divide by zero).
pub const MIN_ETA: f64 = 1e-8;

/// Largest C-REPS window the CLI accepts (the dual and the fit are O(window · features²)).
pub const MAX_WINDOW: usize = 100_000;

/// The state features of the policy mean and of the baseline.
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    Default,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum Features {
    /// 1 and the scaled state: a policy mean linear in the state.
    Affine,
    /// 1, the scaled state and its pairwise products and squares (default: the cannon's optimal
    /// velocities curve in both distance and wind, which an affine mean cannot follow).
    #[default]
    Quadratic,
}

/// Options of the C-REPS learner.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CrepsConfig {
    /// KL bound ε between successive policies (> 0).
    pub epsilon: f64,
    /// Samples the update uses: the most recent episodes.
    pub window: usize,
    /// Episodes between two updates.
    pub update_every: usize,
    /// Initial exploration standard deviation σ₀ (times `sigma_scale` per meta-parameter).
    pub sigma0: f64,
    /// Per meta-parameter multiplier of σ₀.
    pub sigma_scale: Vec<f64>,
    /// Ridge ρ of the weighted regression, toward the current mean weights.
    pub ridge: f64,
    /// State features.
    pub features: Features,
}

impl Default for CrepsConfig {
    fn default() -> Self {
        Self {
            epsilon: 2.0,
            window: 100,
            update_every: 25,
            sigma0: 1.0,
            sigma_scale: vec![1.0, 1.0],
            ridge: 1e-6,
            features: Features::Quadratic,
        }
    }
}

/// The feature map φ(s) over a state box (also C-CMA-ES's, [`crate::ccmaes`]).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct FeatureMap {
    pub(crate) bounds: Vec<(f64, f64)>,
    pub(crate) kind: Features,
}

impl FeatureMap {
    pub(crate) fn len(&self) -> usize {
        let d = self.bounds.len();
        match self.kind {
            Features::Affine => 1 + d,
            Features::Quadratic => 1 + d + d * (d + 1) / 2,
        }
    }

    pub(crate) fn features(&self, s: &[f64]) -> Vec<f64> {
        let z: Vec<f64> = s
            .iter()
            .zip(&self.bounds)
            .map(|(&v, &(lo, hi))| 2.0 * (v - lo) / (hi - lo) - 1.0)
            .collect();
        let mut f = Vec::with_capacity(self.len());
        f.push(1.0);
        f.extend_from_slice(&z);
        if self.kind == Features::Quadratic {
            for i in 0..z.len() {
                for j in i..z.len() {
                    f.push(z[i] * z[j]);
                }
            }
        }
        f
    }
}

/// γ = Wᵀφ into `out`: the mean of a Gaussian policy linear in features (C-REPS's and
/// C-CMA-ES's); `w` is features × meta-parameters.
pub(crate) fn linear_mean(w: &DMatrix<f64>, phi: &[f64], out: &mut [f64]) {
    for (d, o) in out.iter_mut().enumerate() {
        *o = phi.iter().enumerate().map(|(k, p)| p * w[(k, d)]).sum();
    }
}

/// Adds `scale · L ξ` to `out`, ξ ~ N(0, I) drawn from `rng` and `chol` = L lower triangular:
/// a draw of N(0, scale² L Lᵀ).
pub(crate) fn add_gaussian(chol: &DMatrix<f64>, scale: f64, rng: &mut Rng, out: &mut [f64]) {
    let xi: Vec<f64> = (0..out.len()).map(|_| rng.gaussian_f64()).collect();
    for (i, o) in out.iter_mut().enumerate() {
        *o += scale * (0..=i).map(|j| chol[(i, j)] * xi[j]).sum::<f64>();
    }
}

/// The C-REPS dual over one window: `phi` the features of the samples (rows), `r` their
/// returns. Parameters `x = [log η, ν...]`.
#[derive(Clone, Debug)]
pub struct Dual<'a> {
    phi: &'a [Vec<f64>],
    r: &'a [f64],
    epsilon: f64,
    mean_phi: Vec<f64>,
}

impl<'a> Dual<'a> {
    /// The dual of samples with features `phi` (one row per sample, equal lengths) and returns
    /// `r`, at KL bound `epsilon`.
    pub fn new(phi: &'a [Vec<f64>], r: &'a [f64], epsilon: f64) -> Self {
        let nf = phi.first().map_or(0, |p| p.len());
        let mut mean_phi = vec![0.0; nf];
        for p in phi {
            for (m, v) in mean_phi.iter_mut().zip(p) {
                *m += v / phi.len() as f64;
            }
        }
        Self {
            phi,
            r,
            epsilon,
            mean_phi,
        }
    }

    /// η, the normalised sample weights dᵢ, the scaled advantages zᵢ = (Rᵢ − νᵀφᵢ)/η and
    /// log((1/N) Σ exp zᵢ), at `x`.
    fn parts(&self, x: &[f64]) -> (f64, Vec<f64>, Vec<f64>, f64) {
        let eta = x[0].exp().max(MIN_ETA);
        let nu = &x[1..];
        let z: Vec<f64> = self
            .phi
            .iter()
            .zip(self.r)
            .map(|(p, r)| (r - p.iter().zip(nu).map(|(a, b)| a * b).sum::<f64>()) / eta)
            .collect();
        let m = z.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b));
        let e: Vec<f64> = z.iter().map(|v| (v - m).exp()).collect();
        let s: f64 = e.iter().sum();
        let lse = m + s.ln() - (z.len() as f64).ln();
        let w = e.iter().map(|v| v / s).collect();
        (eta, w, z, lse)
    }

    /// g(x) and its gradient with respect to `x = [log η, ν...]`.
    pub fn value_and_gradient(&self, x: &[f64]) -> (f64, Vec<f64>) {
        let (eta, w, z, lse) = self.parts(x);
        let nu = &x[1..];
        let nu_phi: f64 = nu.iter().zip(&self.mean_phi).map(|(a, b)| a * b).sum();
        let g = eta * (self.epsilon + lse) + nu_phi;
        let wz: f64 = w.iter().zip(&z).map(|(a, b)| a * b).sum();
        let mut grad = Vec::with_capacity(x.len());
        // ∂g/∂log η = η ∂g/∂η = η (ε + lse − Σ wᵢ zᵢ).
        grad.push(eta * (self.epsilon + lse - wz));
        for (k, m) in self.mean_phi.iter().enumerate() {
            let wp: f64 = w.iter().zip(self.phi).map(|(a, p)| a * p[k]).sum();
            grad.push(m - wp);
        }
        (g, grad)
    }

    /// The normalised sample weights at `x`.
    pub fn weights(&self, x: &[f64]) -> Vec<f64> {
        self.parts(x).1
    }

    /// Minimises the dual with L-BFGS (argmin); returns the best `x` found.
    pub fn solve(&self) -> Result<Vec<f64>, LearnError> {
        let n = self.r.len() as f64;
        let mean = self.r.iter().sum::<f64>() / n;
        let sd = (self.r.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
        let mut x0 = vec![0.0; 1 + self.mean_phi.len()];
        x0[0] = sd.max(1e-6).ln();
        let solver = LBFGS::new(MoreThuenteLineSearch::new(), 10)
            .with_tolerance_grad(1e-9)
            .and_then(|s| s.with_tolerance_cost(1e-14))
            .map_err(|_| LearnError::Numeric("C-REPS: L-BFGS tolerances"))?;
        let res = Executor::new(self.clone(), solver)
            .configure(|st| st.param(x0).max_iters(200))
            .run()
            .map_err(|_| LearnError::Numeric("C-REPS: the dual's optimisation failed"))?;
        let best = res
            .state()
            .get_best_param()
            .cloned()
            .ok_or(LearnError::Numeric("C-REPS: the dual has no solution"))?;
        if best.iter().all(|v| v.is_finite()) {
            Ok(best)
        } else {
            Err(LearnError::Numeric(
                "C-REPS: the dual's solution is not finite",
            ))
        }
    }
}

impl CostFunction for Dual<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, x: &Self::Param) -> Result<f64, argmin::core::Error> {
        Ok(self.value_and_gradient(x).0)
    }
}

impl Gradient for Dual<'_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, x: &Self::Param) -> Result<Vec<f64>, argmin::core::Error> {
        Ok(self.value_and_gradient(x).1)
    }
}

/// Σ dᵢ log(N dᵢ): the KL divergence of normalised weights `w` from uniform weights.
pub fn weights_kl(w: &[f64]) -> f64 {
    let n = w.len() as f64;
    w.iter()
        .filter(|&&v| v > 0.0)
        .map(|v| v * (n * v).ln())
        .sum()
}

/// The C-REPS learner.
#[derive(Clone, Debug)]
pub struct Creps {
    cfg: CrepsConfig,
    map: FeatureMap,
    /// Mean weights W (features × meta_dim).
    w: DMatrix<f64>,
    /// Cholesky factor of Σ (lower).
    chol: DMatrix<f64>,
    rng: Rng,
    /// (φ(s), γ, R) of the window.
    window: VecDeque<(Vec<f64>, Vec<f64>, f64)>,
    since_update: usize,
    /// The KL divergence of the last update's weights from uniform (for tests and reports).
    last_kl: Option<f64>,
}

impl Creps {
    /// C-REPS starting from the constant mean `initial` over the state box `bounds`.
    pub fn new(
        cfg: CrepsConfig,
        bounds: &[(f64, f64)],
        initial: &[f64],
        seed: u64,
    ) -> Result<Self, LearnError> {
        let ok = cfg.epsilon > 0.0
            && cfg.epsilon.is_finite()
            && (2..=MAX_WINDOW).contains(&cfg.window)
            && cfg.update_every > 0
            && cfg.sigma0 > 0.0
            && cfg.sigma0.is_finite()
            && cfg.ridge > 0.0
            && cfg.ridge.is_finite()
            && cfg.sigma_scale.len() == initial.len()
            && cfg.sigma_scale.iter().all(|v| *v > 0.0 && v.is_finite())
            && !bounds.is_empty()
            && bounds.iter().all(|(lo, hi)| hi > lo);
        if !ok {
            return Err(ConfigError::OutOfRange {
                learner: "creps",
                option: "epsilon, sigma0, ridge, sigma scales > 0; 2 <= window <= 100000; \
                         update_every >= 1; one sigma scale per meta-parameter; a state box",
            }
            .into());
        }
        let map = FeatureMap {
            bounds: bounds.to_vec(),
            kind: cfg.features,
        };
        let dg = initial.len();
        let mut w = DMatrix::zeros(map.len(), dg);
        for (d, &g) in initial.iter().enumerate() {
            w[(0, d)] = g;
        }
        let chol = DMatrix::from_fn(dg, dg, |i, j| {
            if i == j {
                cfg.sigma0 * cfg.sigma_scale[i]
            } else {
                0.0
            }
        });
        Ok(Self {
            cfg,
            map,
            w,
            chol,
            rng: Rng::new(seed),
            window: VecDeque::new(),
            since_update: 0,
            last_kl: None,
        })
    }

    /// The KL divergence of the last update's weights from uniform (`None` before the first).
    pub fn last_kl(&self) -> Option<f64> {
        self.last_kl
    }

    /// The policy's covariance Σ.
    pub fn covariance(&self) -> DMatrix<f64> {
        &self.chol * self.chol.transpose()
    }

    fn mean(&self, phi: &[f64], out: &mut [f64]) {
        linear_mean(&self.w, phi, out);
    }

    fn update(&mut self) -> Result<(), LearnError> {
        let phi: Vec<Vec<f64>> = self.window.iter().map(|s| s.0.clone()).collect();
        let r: Vec<f64> = self.window.iter().map(|s| s.2).collect();
        let dual = Dual::new(&phi, &r, self.cfg.epsilon);
        let x = dual.solve()?;
        let d = dual.weights(&x);
        self.last_kl = Some(weights_kl(&d));
        let nf = self.map.len();
        let dg = self.w.ncols();
        let rho = self.cfg.ridge;
        let mut a = DMatrix::<f64>::identity(nf, nf) * rho;
        let mut b = &self.w * rho;
        for ((p, g, _), &di) in self.window.iter().zip(&d) {
            for i in 0..nf {
                for j in 0..nf {
                    a[(i, j)] += di * p[i] * p[j];
                }
                for k in 0..dg {
                    b[(i, k)] += di * p[i] * g[k];
                }
            }
        }
        let w = a
            .cholesky()
            .ok_or(LearnError::Numeric("C-REPS: weighted regression"))?
            .solve(&b);
        let mut cov = DMatrix::<f64>::zeros(dg, dg);
        for ((p, g, _), &di) in self.window.iter().zip(&d) {
            let mu = w.transpose() * DVector::from_column_slice(p);
            let res = DVector::from_column_slice(g) - mu;
            cov += &res * res.transpose() * di;
        }
        let z = 1.0 - d.iter().map(|v| v * v).sum::<f64>();
        if z > 1e-12 {
            cov /= z;
        }
        // A jitter relative to the covariance's scale keeps the factor defined when the weights
        // collapse onto one sample.
        let scale = (0..dg).map(|i| cov[(i, i)]).fold(0.0f64, f64::max);
        for i in 0..dg {
            cov[(i, i)] += 1e-12 * scale.max(1e-300);
        }
        let chol = cov
            .cholesky()
            .ok_or(LearnError::Numeric(
                "C-REPS: covariance not positive definite",
            ))?
            .l();
        if w.iter().chain(chol.iter()).any(|v| !v.is_finite()) {
            return Err(LearnError::Numeric("C-REPS: policy not finite"));
        }
        self.w = w;
        self.chol = chol;
        Ok(())
    }
}

impl Learner for Creps {
    fn name(&self) -> String {
        "creps".into()
    }
    fn sample(&mut self, state: &[f64], meta_out: &mut [f64]) -> Result<(), LearnError> {
        let phi = self.map.features(state);
        self.mean(&phi, meta_out);
        add_gaussian(&self.chol, 1.0, &mut self.rng, meta_out);
        Ok(())
    }
    fn observe(
        &mut self,
        state: &[f64],
        meta: &[f64],
        outcome: &Outcome,
    ) -> Result<(), LearnError> {
        if self.window.len() == self.cfg.window {
            self.window.pop_front();
        }
        self.window
            .push_back((self.map.features(state), meta.to_vec(), -outcome.cost));
        self.since_update += 1;
        if self.since_update >= self.cfg.update_every {
            self.since_update = 0;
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

/// C-REPS's flags, applied over the task's tuned [`CrepsConfig`] ([`crate::options`]);
/// `--exploration-scale` (σ₀'s scale) is shared ([`crate::SharedArgs`]).
#[derive(clap::Args, Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub struct CrepsArgs {
    /// C-REPS KL bound ε (> 0) [default: 2].
    #[arg(long)]
    pub creps_epsilon: Option<f64>,
    /// C-REPS window: the most recent episodes an update uses, 2 to 100000 [default: 100].
    #[arg(long)]
    pub creps_window: Option<usize>,
    /// C-REPS episodes between updates [default: 25].
    #[arg(long)]
    pub creps_update_every: Option<usize>,
    /// C-REPS initial exploration σ₀ (times --exploration-scale) [default: 1].
    #[arg(long)]
    pub creps_sigma: Option<f64>,
    /// C-REPS state features of the policy mean and the baseline [default: quadratic].
    #[arg(long, value_enum)]
    pub creps_features: Option<Features>,
}

impl CrepsArgs {
    /// The flags of this group, as typed, with whether each was given (C-REPS only).
    pub fn given(&self) -> [(&'static str, bool); 5] {
        [
            ("--creps-epsilon", self.creps_epsilon.is_some()),
            ("--creps-window", self.creps_window.is_some()),
            ("--creps-update-every", self.creps_update_every.is_some()),
            ("--creps-sigma", self.creps_sigma.is_some()),
            ("--creps-features", self.creps_features.is_some()),
        ]
    }

    /// These flags over a settings file's: a flag wins.
    pub fn over(&self, file: &Self) -> Self {
        Self {
            creps_epsilon: self.creps_epsilon.or(file.creps_epsilon),
            creps_window: self.creps_window.or(file.creps_window),
            creps_update_every: self.creps_update_every.or(file.creps_update_every),
            creps_sigma: self.creps_sigma.or(file.creps_sigma),
            creps_features: self.creps_features.or(file.creps_features),
        }
    }

    /// Applies the given options to `cfg`, checked: ε and σ₀ positive, the window 2 to
    /// [`MAX_WINDOW`], at least one episode between updates.
    pub fn apply(&self, cfg: &mut CrepsConfig) -> Result<(), OptionError> {
        if let Some(v) = self.creps_epsilon {
            cfg.epsilon = positive("--creps-epsilon", v)?;
        }
        if let Some(v) = self.creps_window {
            cfg.window = within("--creps-window", v, 2, MAX_WINDOW)?;
        }
        if let Some(v) = self.creps_update_every {
            cfg.update_every = at_least_one("--creps-update-every", v)?;
        }
        if let Some(v) = self.creps_sigma {
            cfg.sigma0 = positive("--creps-sigma", v)?;
        }
        if let Some(f) = self.creps_features {
            cfg.features = f;
        }
        Ok(())
    }

    /// C-REPS's settings of `cfg` as the flags take them.
    pub fn describe(cfg: &CrepsConfig, out: &mut Vec<(&'static str, serde_json::Value)>) {
        out.extend([
            ("creps-epsilon", json(&cfg.epsilon)),
            ("creps-window", json(&cfg.window)),
            ("creps-update-every", json(&cfg.update_every)),
            ("creps-sigma", json(&cfg.sigma0)),
            ("creps-features", json(&cfg.features)),
        ]);
    }
}

/// C-REPS' tunable options for `metaprim tune` ([`crate::space`]), around the task's `cfg`:
/// `creps-epsilon` (the KL bound ε of the update, survey eq. 2.46; log over 0.05 to 5, BOLeRo's
/// 2 inside), `creps-window` (the samples an update uses, int-log over 25 to 1000),
/// `creps-update-every` (int-log, 5 to 100 episodes) and `creps-sigma` (σ₀, log over 1/5 to 5
/// times the default); structural: `creps-features` (affine or quadratic state features).
pub fn space(cfg: &CrepsConfig) -> Vec<crate::space::Dim> {
    use crate::space::{Dim, Kind, Scale};
    let int = |name: &str, lo: f64, hi: f64, max: u64| {
        Dim::scalar(name, lo, hi, Scale::IntLog, Kind::Integer { min: 2, max })
    };
    vec![
        Dim::scalar("creps-epsilon", 0.05, 5.0, Scale::Log, Kind::Positive),
        int("creps-window", 25.0, 1000.0, MAX_WINDOW as u64),
        Dim::count("creps-update-every", 5.0, 100.0),
        Dim::scalar(
            "creps-sigma",
            cfg.sigma0 / 5.0,
            cfg.sigma0 * 5.0,
            Scale::Log,
            Kind::Positive,
        ),
        Dim::choices("creps-features", &["affine", "quadratic"]).structural(),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn window(n: usize, seed: u64) -> (Vec<Vec<f64>>, Vec<f64>) {
        let map = FeatureMap {
            bounds: vec![(1.0, 3.0), (0.0, 1.0)],
            kind: Features::Quadratic,
        };
        let mut rng = Rng::new(seed);
        let mut phi = Vec::new();
        let mut r = Vec::new();
        for _ in 0..n {
            let s = [rng.uniform(1.0, 3.0), rng.uniform(0.0, 1.0)];
            phi.push(map.features(&s));
            r.push(-(s[0] - 2.0).powi(2) - rng.uniform(0.0, 1.0));
        }
        (phi, r)
    }

    /// The analytic gradient of the dual agrees with central finite differences.
    #[test]
    fn dual_gradient_matches_finite_differences() {
        let (phi, r) = window(60, 3);
        let dual = Dual::new(&phi, &r, 1.5);
        let mut rng = Rng::new(9);
        for _ in 0..5 {
            let x: Vec<f64> = (0..7)
                .map(|i| {
                    if i == 0 {
                        rng.uniform(-2.0, 1.0)
                    } else {
                        rng.uniform(-1.0, 1.0)
                    }
                })
                .collect();
            let (_, g) = dual.value_and_gradient(&x);
            for k in 0..x.len() {
                let h = 1e-6;
                let (mut a, mut b) = (x.clone(), x.clone());
                a[k] += h;
                b[k] -= h;
                let fd =
                    (dual.value_and_gradient(&a).0 - dual.value_and_gradient(&b).0) / (2.0 * h);
                assert!(
                    (fd - g[k]).abs() <= 1e-5 * (1.0 + fd.abs()),
                    "component {k}: {fd} vs {}",
                    g[k]
                );
            }
        }
    }

    /// At the dual's optimum the weights' KL divergence from uniform is within the bound (and
    /// the bound is active: close to ε), for several ε.
    #[test]
    fn weights_satisfy_the_kl_bound() {
        let (phi, r) = window(100, 5);
        for eps in [0.1, 0.5, 1.0, 2.0] {
            let dual = Dual::new(&phi, &r, eps);
            let x = dual.solve().unwrap();
            let kl = weights_kl(&dual.weights(&x));
            assert!(kl <= eps + 1e-3, "eps {eps}: KL {kl}");
            assert!(kl >= eps - 1e-2, "eps {eps}: KL {kl} (bound not active)");
        }
    }

    #[test]
    fn bad_options_are_refused() {
        let b = [(0.0, 1.0)];
        for cfg in [
            CrepsConfig {
                epsilon: 0.0,
                ..CrepsConfig::default()
            },
            CrepsConfig {
                window: 1,
                ..CrepsConfig::default()
            },
            CrepsConfig {
                sigma_scale: vec![1.0],
                ..CrepsConfig::default()
            },
        ] {
            assert!(Creps::new(cfg, &b, &[1.0, 2.0], 1).is_err());
        }
    }
}
