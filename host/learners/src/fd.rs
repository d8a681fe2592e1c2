//! Finite-difference policy gradient (Peters and Schaal 2008b) on the RBF policy of
//! [`super::rbf`] (25 bases per meta-parameter, 50 parameters for the cannon).
//!
//! One gradient: 51 parameter sets w + Δ_i with Δ_i uniform in [−ε, ε]^50, each evaluated on
//! the same batch of 25 states (drawn by the runner for the first set, then re-proposed), so one
//! gradient costs 51 × 25 = 1275 shots (paper sec. 3.1). The gradient comes from the regression
//! [Δ_i, 1] [g; J_ref] = J_i (51 equations, 51 unknowns: exactly determined, solved by LU), and
//! w ← w − α g, with the step's Euclidean norm clipped to `max_step` (the paper notes FD "is
//! highly unstable" at the start when tuned for speed; the clip keeps it finite).
//! Shots run the perturbed policy's mean without extra noise; `predict` is the unperturbed mean.

use super::options::{json, positive, OptionError};
use super::rbf::{RbfFeatures, RbfPolicy};
use super::{ConfigError, LearnError, Learner};
use metaprim_core::Rng;
use metaprim_episode::Outcome;
use nalgebra::{DMatrix, DVector};

/// Options of the FD learner. Defaults tuned on 2-run x 500 000-shot sweeps of the cannon
/// (BENCHMARKS.md): α ∈ {0.1 .. 50}, ε ∈ {0.03, 0.1, 0.3}, step clip ∈ {1 .. 50}; α = 20, ε = 0.1,
/// clip 5 was best (+14 % over the optimum at 500 000 shots, against +166 % for α = 0.5, clip 1).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FdConfig {
    /// Learning rate α.
    pub alpha: f64,
    /// Perturbation half-width ε in m/s.
    pub epsilon: f64,
    /// Perturbed parameter sets per gradient.
    pub perturbations: usize,
    /// States per batch.
    pub batch: usize,
    /// Largest parameter step per gradient (Euclidean norm).
    pub max_step: f64,
}

impl Default for FdConfig {
    fn default() -> Self {
        Self {
            alpha: 20.0,
            epsilon: 0.1,
            perturbations: 51,
            batch: 25,
            max_step: 5.0,
        }
    }
}

/// The FD learner.
#[derive(Clone, Debug)]
pub struct Fd {
    cfg: FdConfig,
    policy: RbfPolicy,
    rng: Rng,
    deltas: Vec<Vec<f64>>,
    batch_states: Vec<Vec<f64>>,
    costs: Vec<f64>,
    shot: usize,
}

impl Fd {
    /// FD starting from the constant policy `initial` over the state box `bounds`.
    pub fn new(
        cfg: FdConfig,
        bounds: &[(f64, f64)],
        initial: &[f64],
        seed: u64,
    ) -> Result<Self, LearnError> {
        let policy = RbfPolicy::constant(RbfFeatures::new(bounds, 1.0), initial);
        let np = policy.weights.len();
        if !(cfg.alpha > 0.0 && cfg.epsilon > 0.0 && cfg.batch > 0 && cfg.max_step > 0.0)
            || cfg.perturbations < np + 1
        {
            return Err(ConfigError::OutOfRange {
                learner: "fd",
                option: "alpha, epsilon, batch, max_step > 0 and more perturbations than weights",
            }
            .into());
        }
        let mut s = Self {
            cfg,
            policy,
            rng: Rng::new(seed),
            deltas: Vec::new(),
            batch_states: Vec::new(),
            costs: Vec::new(),
            shot: 0,
        };
        s.new_perturbations();
        Ok(s)
    }

    fn new_perturbations(&mut self) {
        let np = self.policy.weights.len();
        let eps = self.cfg.epsilon;
        self.deltas = (0..self.cfg.perturbations)
            .map(|_| (0..np).map(|_| self.rng.uniform(-eps, eps)).collect())
            .collect();
        self.costs = vec![0.0; self.cfg.perturbations];
        self.batch_states.clear();
        self.shot = 0;
    }

    fn gradient_step(&mut self) -> Result<(), LearnError> {
        let np = self.policy.weights.len();
        let m = self.cfg.perturbations;
        let x = DMatrix::from_fn(
            m,
            np + 1,
            |i, j| if j < np { self.deltas[i][j] } else { 1.0 },
        );
        let y = DVector::from_iterator(m, self.costs.iter().map(|c| c / self.cfg.batch as f64));
        let sol = if m == np + 1 {
            x.lu().solve(&y)
        } else {
            let xt = x.transpose();
            (&xt * &x).lu().solve(&(&xt * y))
        }
        .ok_or(LearnError::Numeric("FD regression singular"))?;
        let g = sol.rows(0, np);
        let mut step: Vec<f64> = g.iter().map(|v| -self.cfg.alpha * v).collect();
        let norm = step.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !norm.is_finite() {
            return Err(LearnError::Numeric("FD gradient not finite"));
        }
        if norm > self.cfg.max_step {
            step.iter_mut().for_each(|v| *v *= self.cfg.max_step / norm);
        }
        for (w, s) in self.policy.weights.iter_mut().zip(step) {
            *w += s;
        }
        Ok(())
    }
}

impl Learner for Fd {
    fn name(&self) -> String {
        "fd".into()
    }
    fn propose_state(&mut self, out: &mut [f64]) -> bool {
        let j = self.shot % self.cfg.batch;
        if self.shot >= self.cfg.batch {
            out.copy_from_slice(&self.batch_states[j]);
            true
        } else {
            false
        }
    }
    fn sample(&mut self, state: &[f64], meta_out: &mut [f64]) -> Result<(), LearnError> {
        let p = self.shot / self.cfg.batch;
        let w: Vec<f64> = self
            .policy
            .weights
            .iter()
            .zip(&self.deltas[p])
            .map(|(a, b)| a + b)
            .collect();
        self.policy.mean_with(&w, state, meta_out);
        Ok(())
    }
    fn observe(
        &mut self,
        state: &[f64],
        _meta: &[f64],
        outcome: &Outcome,
    ) -> Result<(), LearnError> {
        if self.shot < self.cfg.batch {
            self.batch_states.push(state.to_vec());
        }
        self.costs[self.shot / self.cfg.batch] += outcome.cost;
        self.shot += 1;
        if self.shot == self.cfg.batch * self.cfg.perturbations {
            self.gradient_step()?;
            self.new_perturbations();
        }
        Ok(())
    }
    fn predict(&mut self, state: &[f64], meta_out: &mut [f64]) -> Result<(), LearnError> {
        self.policy.mean(state, meta_out);
        Ok(())
    }
}

/// FD's flags, applied over the task's tuned [`FdConfig`] ([`crate::options`]). FD explores by
/// its perturbations, so `--exploration-scale` does not apply to it.
#[derive(clap::Args, Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub struct FdArgs {
    /// FD learning rate α.
    #[arg(long)]
    pub fd_alpha: Option<f64>,
    /// FD perturbation half-width ε.
    #[arg(long)]
    pub fd_epsilon: Option<f64>,
    /// FD largest step norm per gradient.
    #[arg(long)]
    pub fd_max_step: Option<f64>,
}

impl FdArgs {
    /// The flags of this group, as typed, with whether each was given (FD only).
    pub fn given(&self) -> [(&'static str, bool); 3] {
        [
            ("--fd-alpha", self.fd_alpha.is_some()),
            ("--fd-epsilon", self.fd_epsilon.is_some()),
            ("--fd-max-step", self.fd_max_step.is_some()),
        ]
    }

    /// These flags over a settings file's: a flag wins.
    pub fn over(&self, file: &Self) -> Self {
        Self {
            fd_alpha: self.fd_alpha.or(file.fd_alpha),
            fd_epsilon: self.fd_epsilon.or(file.fd_epsilon),
            fd_max_step: self.fd_max_step.or(file.fd_max_step),
        }
    }

    /// Applies the given options to `cfg`, checked (each positive and finite).
    pub fn apply(&self, cfg: &mut FdConfig) -> Result<(), OptionError> {
        if let Some(v) = self.fd_alpha {
            cfg.alpha = positive("--fd-alpha", v)?;
        }
        if let Some(v) = self.fd_epsilon {
            cfg.epsilon = positive("--fd-epsilon", v)?;
        }
        if let Some(v) = self.fd_max_step {
            cfg.max_step = positive("--fd-max-step", v)?;
        }
        Ok(())
    }

    /// FD's settings of `cfg` as the flags take them.
    pub fn describe(cfg: &FdConfig, out: &mut Vec<(&'static str, serde_json::Value)>) {
        out.extend([
            ("fd-alpha", json(&cfg.alpha)),
            ("fd-epsilon", json(&cfg.epsilon)),
            ("fd-max-step", json(&cfg.max_step)),
        ]);
    }
}

/// FD's tunable options for `metaprim tune` ([`crate::space`]), around the task's `cfg`:
/// `fd-alpha` (the learning rate α of the gradient step θ ← θ + α ∇J, Peters and Schaal
/// 2008b; log over 1/10 to 10 times the default), `fd-epsilon` (the perturbation half-width ε
/// of the finite differences, log over 1/10 to 10 times) and `fd-max-step` (the largest step
/// norm, log over 1/5 to 5 times).
pub fn space(cfg: &FdConfig) -> Vec<crate::space::Dim> {
    use crate::space::{Dim, Kind, Scale};
    let around =
        |name: &str, x: f64, f: f64| Dim::scalar(name, x / f, x * f, Scale::Log, Kind::Positive);
    vec![
        around("fd-alpha", cfg.alpha, 10.0),
        around("fd-epsilon", cfg.epsilon, 10.0),
        around("fd-max-step", cfg.max_step, 5.0),
    ]
}
