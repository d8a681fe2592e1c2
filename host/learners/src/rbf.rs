//! The parametric policy of the RWR and FD baselines (paper sec. 3.1): per meta-parameter, 25
//! Gaussian radial basis functions on a regular 5x5 grid over the state box, γ̄(s) = φ(s)ᵀ W.
//! The dart task (paper sec. 3.2) uses the same policy on a 15x15 grid (225 bases,
//! [`RbfFeatures::grid`]).
//!
//! The bases are normalised (φ_j = ψ_j / Σ ψ), with centres at the grid nodes (corners included)
//! and a width equal to the grid spacing in each state dimension. Normalisation makes a constant
//! W reproduce a constant policy exactly, so all learners start from the same initial policy γ⁰.

/// Grid nodes per state dimension of the cannon's policy.
pub const NODES: usize = 5;
/// Number of basis functions of the cannon's policy (5x5 grid over a 2-D state).
pub const BASES: usize = NODES * NODES;
/// Most grid nodes per dimension [`RbfFeatures::grid`] accepts (16x16 = 256 bases).
pub const MAX_NODES: usize = 16;
/// Most basis functions of any grid.
pub const MAX_BASES: usize = MAX_NODES * MAX_NODES;

/// Normalised Gaussian RBFs on a regular grid over a 2-D state box.
#[derive(Clone, Debug, PartialEq)]
pub struct RbfFeatures {
    centres: Vec<[f64; 2]>,
    inv_width: [f64; 2],
}

impl RbfFeatures {
    /// The cannon's 5x5 bases over `bounds` (two `(low, high)` pairs), width = spacing ×
    /// `width_factor`.
    pub fn new(bounds: &[(f64, f64)], width_factor: f64) -> Self {
        Self::grid(bounds, width_factor, NODES)
    }

    /// `nodes` x `nodes` bases (clamped to 2..=[`MAX_NODES`]) over `bounds`, centres at the grid
    /// nodes (corners included), width = spacing × `width_factor`.
    pub fn grid(bounds: &[(f64, f64)], width_factor: f64, nodes: usize) -> Self {
        let nodes = nodes.clamp(2, MAX_NODES);
        let mut centres = vec![[0.0; 2]; nodes * nodes];
        let sp = [
            (bounds[0].1 - bounds[0].0) / (nodes - 1) as f64,
            (bounds[1].1 - bounds[1].0) / (nodes - 1) as f64,
        ];
        for i in 0..nodes {
            for j in 0..nodes {
                centres[i * nodes + j] = [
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

    /// Number of basis functions.
    pub fn len(&self) -> usize {
        self.centres.len()
    }

    /// Always false (a grid has at least 2x2 bases).
    pub fn is_empty(&self) -> bool {
        self.centres.is_empty()
    }

    /// φ(s) into `out` (length at least [`RbfFeatures::len`]; only that many are written).
    pub fn features(&self, s: &[f64], out: &mut [f64]) {
        let out = &mut out[..self.centres.len()];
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

/// Parameters W of the RBF policy: one row per basis of `meta_dim` columns, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct RbfPolicy {
    /// The basis functions.
    pub features: RbfFeatures,
    /// W, row-major (bases × `meta_dim`).
    pub weights: Vec<f64>,
    /// Meta-parameter dimension.
    pub meta_dim: usize,
}

impl RbfPolicy {
    /// The constant policy γ̄(s) = `initial` everywhere.
    pub fn constant(features: RbfFeatures, initial: &[f64]) -> Self {
        let meta_dim = initial.len();
        let mut weights = Vec::with_capacity(features.len() * meta_dim);
        for _ in 0..features.len() {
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
        let mut buf = [0.0; MAX_BASES];
        let phi = &mut buf[..self.features.len()];
        self.features.features(s, phi);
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
