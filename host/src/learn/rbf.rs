//! The parametric policy of the RWR and FD baselines (paper sec. 3.1): per meta-parameter, 25
//! Gaussian radial basis functions on a regular 5x5 grid over the state box, γ̄(s) = φ(s)ᵀ W.
//!
//! The bases are normalised (φ_j = ψ_j / Σ ψ), with centres at the grid nodes (corners included)
//! and a width equal to the grid spacing in each state dimension. Normalisation makes a constant
//! W reproduce a constant policy exactly, so all learners start from the same initial policy γ⁰.

/// Grid nodes per state dimension.
pub const NODES: usize = 5;
/// Number of basis functions (5x5 grid over a 2-D state).
pub const BASES: usize = NODES * NODES;

/// 25 normalised Gaussian RBFs over a 2-D state box.
#[derive(Clone, Debug, PartialEq)]
pub struct RbfFeatures {
    centres: [[f64; 2]; BASES],
    inv_width: [f64; 2],
}

impl RbfFeatures {
    /// Bases on the grid over `bounds` (two `(low, high)` pairs), width = spacing × `width_factor`.
    pub fn new(bounds: &[(f64, f64)], width_factor: f64) -> Self {
        let mut centres = [[0.0; 2]; BASES];
        let sp = [
            (bounds[0].1 - bounds[0].0) / (NODES - 1) as f64,
            (bounds[1].1 - bounds[1].0) / (NODES - 1) as f64,
        ];
        for i in 0..NODES {
            for j in 0..NODES {
                centres[i * NODES + j] = [
                    bounds[0].0 + i as f64 * sp[0],
                    bounds[1].0 + j as f64 * sp[1],
                ];
            }
        }
        Self {
            centres,
            inv_width: [1.0 / (sp[0] * width_factor), 1.0 / (sp[1] * width_factor)],
        }
    }

    /// φ(s) into `out`.
    pub fn features(&self, s: &[f64], out: &mut [f64; BASES]) {
        let mut sum = 0.0;
        for (o, c) in out.iter_mut().zip(&self.centres) {
            let a = (s[0] - c[0]) * self.inv_width[0];
            let b = (s[1] - c[1]) * self.inv_width[1];
            *o = (-0.5 * (a * a + b * b)).exp();
            sum += *o;
        }
        for o in out.iter_mut() {
            *o /= sum;
        }
    }
}

/// Parameters W of the RBF policy: `BASES` rows of `meta_dim` columns, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct RbfPolicy {
    /// The basis functions.
    pub features: RbfFeatures,
    /// W, row-major (`BASES` × `meta_dim`).
    pub weights: Vec<f64>,
    /// Meta-parameter dimension.
    pub meta_dim: usize,
}

impl RbfPolicy {
    /// The constant policy γ̄(s) = `initial` everywhere.
    pub fn constant(features: RbfFeatures, initial: &[f64]) -> Self {
        let meta_dim = initial.len();
        let mut weights = Vec::with_capacity(BASES * meta_dim);
        for _ in 0..BASES {
            weights.extend_from_slice(initial);
        }
        Self {
            features,
            weights,
            meta_dim,
        }
    }

    /// γ̄(s) = φ(s)ᵀ W into `out`, with weights `w` (this policy's or a perturbed copy).
    pub fn mean_with(&self, w: &[f64], s: &[f64], out: &mut [f64]) {
        let mut phi = [0.0; BASES];
        self.features.features(s, &mut phi);
        out.iter_mut().for_each(|o| *o = 0.0);
        for (j, p) in phi.iter().enumerate() {
            for (i, o) in out.iter_mut().enumerate() {
                *o += p * w[j * self.meta_dim + i];
            }
        }
    }

    /// γ̄(s) with this policy's weights.
    pub fn mean(&self, s: &[f64], out: &mut [f64]) {
        self.mean_with(&self.weights, s, out);
    }
}
