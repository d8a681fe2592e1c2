//! Gauss quadrature rules for expectations: Gauss–Hermite for E\[f(z)\], z ~ N(0, 1), and
//! generalized Gauss–Laguerre for E\[f(y)\], y ~ Gamma(a, 1).
//!
//! Both come from the Golub–Welsch method: the n nodes are the eigenvalues of the symmetric
//! tridiagonal Jacobi matrix of the measure's orthogonal polynomials, and the weight of a node is
//! the squared first component of its unit eigenvector (the measures here have total mass 1, so
//! the weights sum to 1). The eigenvalues are found by the implicit QL iteration with Wilkinson
//! shifts, carrying only the eigenvectors' first row. The rule is computed in `f64` and rounded
//! to `T` once, so an `f32` rule is as accurate as `f32` allows.
//!
//! An n-point rule integrates polynomials of degree ≤ 2n − 1 exactly. For a smooth integrand the
//! error falls geometrically with n; [`transition`](super::transition) estimates it by comparing
//! orders n and 2n.
//!
//! Cost: O(n²) flops for the QL iteration (in `f64`; on the board that is software floating
//! point, so build a rule once and reuse it).

use super::StrategyError;
use crate::Real;

/// Largest supported order (number of nodes) of a rule.
pub const MAX_ORDER: usize = 32;

/// An n-point quadrature rule for an expectation, E\[f\] ≈ Σᵢ wᵢ f(xᵢ), nodes ascending.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaussRule<T> {
    nodes: [T; MAX_ORDER],
    weights: [T; MAX_ORDER],
    len: usize,
}

impl<T: Real> GaussRule<T> {
    /// The n-point Gauss–Hermite rule for z ~ N(0, 1) (probabilists' Hermite polynomials:
    /// Jacobi matrix with zero diagonal and off-diagonal √i, i = 1..n−1). Exact for polynomials
    /// of degree ≤ 2n − 1. `n` in 1..=[`MAX_ORDER`].
    pub fn hermite(n: usize) -> Result<Self, StrategyError> {
        check_order(n)?;
        let mut d = [0.0f64; MAX_ORDER];
        let mut e = [0.0f64; MAX_ORDER];
        for i in 1..n {
            e[i - 1] = <f64 as Real>::sqrt(i as f64);
        }
        Self::from_jacobi(&mut d[..n], &mut e[..n])
    }

    /// The n-point generalized Gauss–Laguerre rule for y ~ Gamma(shape, 1), shape > 0 (Laguerre
    /// polynomials L^(α) with α = shape − 1: diagonal 2i + α + 1, off-diagonal √(i(i + α))).
    /// A χ² variable with m degrees of freedom is 2y with shape m/2. Exact for polynomials of
    /// degree ≤ 2n − 1. `n` in 1..=[`MAX_ORDER`].
    pub fn gamma(n: usize, shape: f64) -> Result<Self, StrategyError> {
        check_order(n)?;
        if !shape.is_finite() {
            return Err(StrategyError::NotFinite);
        }
        if shape <= 0.0 {
            return Err(StrategyError::BadProbability);
        }
        let alpha = shape - 1.0;
        let mut d = [0.0f64; MAX_ORDER];
        let mut e = [0.0f64; MAX_ORDER];
        for i in 0..n {
            d[i] = 2.0 * i as f64 + alpha + 1.0;
            if i + 1 < n {
                let k = (i + 1) as f64;
                e[i] = <f64 as Real>::sqrt(k * (k + alpha));
            }
        }
        Self::from_jacobi(&mut d[..n], &mut e[..n])
    }

    /// Eigen-decomposes the Jacobi matrix (diagonal `d`, off-diagonal `e[i]` between i and i + 1,
    /// last entry unused) of a unit-mass measure into a rule.
    fn from_jacobi(d: &mut [f64], e: &mut [f64]) -> Result<Self, StrategyError> {
        let n = d.len();
        let mut z = [0.0f64; MAX_ORDER];
        z[0] = 1.0;
        tql1(d, e, &mut z[..n])?;
        // Sort ascending (insertion sort: n ≤ 32).
        for i in 1..n {
            let mut j = i;
            while j > 0 && d[j - 1] > d[j] {
                d.swap(j - 1, j);
                z.swap(j - 1, j);
                j -= 1;
            }
        }
        let mut rule = GaussRule {
            nodes: [T::ZERO; MAX_ORDER],
            weights: [T::ZERO; MAX_ORDER],
            len: n,
        };
        for i in 0..n {
            rule.nodes[i] = T::from_f64(d[i]);
            rule.weights[i] = T::from_f64(z[i] * z[i]);
        }
        Ok(rule)
    }

    /// Number of nodes n.
    pub fn order(&self) -> usize {
        self.len
    }

    /// The nodes xᵢ, ascending.
    pub fn nodes(&self) -> &[T] {
        &self.nodes[..self.len]
    }

    /// The weights wᵢ (positive, summing to 1).
    pub fn weights(&self) -> &[T] {
        &self.weights[..self.len]
    }
}

fn check_order(n: usize) -> Result<(), StrategyError> {
    if n == 0 || n > MAX_ORDER {
        Err(StrategyError::BadOrder)
    } else {
        Ok(())
    }
}

/// Implicit QL with shifts on a symmetric tridiagonal matrix (diagonal `d`, off-diagonal `e`,
/// `e[i]` couples i and i + 1), after Numerical Recipes' `tqli`, updating only the first row `z`
/// of the eigenvector matrix. On return `d` holds the eigenvalues and `z[i]` the first component
/// of the i-th unit eigenvector.
fn tql1(d: &mut [f64], e: &mut [f64], z: &mut [f64]) -> Result<(), StrategyError> {
    let n = d.len();
    if n > 0 {
        e[n - 1] = 0.0;
    }
    for l in 0..n {
        let mut iter = 0;
        loop {
            let mut m = l;
            while m + 1 < n {
                let dd = Real::abs(d[m]) + Real::abs(d[m + 1]);
                if Real::abs(e[m]) <= f64::EPSILON * dd {
                    break;
                }
                m += 1;
            }
            if m == l {
                break;
            }
            iter += 1;
            if iter > 60 {
                return Err(StrategyError::NoConvergence);
            }
            let mut g = (d[l + 1] - d[l]) / (2.0 * e[l]);
            let mut r = <f64 as Real>::hypot(g, 1.0);
            g = d[m] - d[l] + e[l] / (g + if g >= 0.0 { r } else { -r });
            let (mut s, mut c, mut p) = (1.0f64, 1.0f64, 0.0f64);
            let mut i = m;
            let mut deflated = false;
            while i > l {
                i -= 1;
                let f = s * e[i];
                let b = c * e[i];
                r = <f64 as Real>::hypot(f, g);
                e[i + 1] = r;
                if r == 0.0 {
                    d[i + 1] -= p;
                    e[m] = 0.0;
                    deflated = true;
                    break;
                }
                s = f / r;
                c = g / r;
                g = d[i + 1] - p;
                r = (d[i] - g) * s + 2.0 * c * b;
                p = s * r;
                d[i + 1] = g + p;
                g = c * r - b;
                let zf = z[i + 1];
                z[i + 1] = s * z[i] + c * zf;
                z[i] = c * z[i] - s * zf;
            }
            if deflated {
                continue;
            }
            d[l] -= p;
            e[l] = g;
            e[m] = 0.0;
        }
    }
    if d.iter().chain(z.iter()).all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(StrategyError::NotFinite)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pow(x: f64, k: usize) -> f64 {
        (0..k).fold(1.0, |a, _| a * x)
    }

    #[test]
    fn hermite_small_orders_match_known_nodes() {
        let r = GaussRule::<f64>::hermite(2).unwrap();
        assert!(Real::abs(r.nodes()[0] + 1.0) < 1e-14 && Real::abs(r.nodes()[1] - 1.0) < 1e-14);
        assert!(Real::abs(r.weights()[0] - 0.5) < 1e-14);
        let r = GaussRule::<f64>::hermite(3).unwrap();
        let s3 = 3.0f64.sqrt();
        for (x, want) in r.nodes().iter().zip([-s3, 0.0, s3]) {
            assert!(Real::abs(x - want) < 1e-13, "{x} vs {want}");
        }
        for (w, want) in r.weights().iter().zip([1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0]) {
            assert!(Real::abs(w - want) < 1e-14, "{w} vs {want}");
        }
    }

    /// E[z^k] for z ~ N(0,1) is (k−1)!! for even k, 0 for odd: exact up to degree 2n − 1.
    #[test]
    fn hermite_is_exact_to_degree_2n_minus_1() {
        for n in [1usize, 4, 10, 20, 32] {
            let r = GaussRule::<f64>::hermite(n).unwrap();
            let mut dfact = 1.0f64; // (k-1)!!
            for k in 0..2 * n {
                let q: f64 = r
                    .nodes()
                    .iter()
                    .zip(r.weights())
                    .map(|(x, w)| w * pow(*x, k))
                    .sum();
                let want = if k % 2 == 1 {
                    0.0
                } else {
                    if k >= 2 {
                        dfact *= (k - 1) as f64;
                    }
                    dfact
                };
                // Rounding scale: Σ wᵢ |xᵢ|^k.
                let scale: f64 = r
                    .nodes()
                    .iter()
                    .zip(r.weights())
                    .map(|(x, w)| w * pow(Real::abs(*x), k))
                    .sum();
                assert!(
                    Real::abs(q - want) <= 1e-13 * Real::max(scale, 1.0),
                    "n {n} k {k}: {q} vs {want}"
                );
            }
        }
    }

    /// E[y^k] for y ~ Gamma(a, 1) is a(a+1)···(a+k−1).
    #[test]
    fn gamma_is_exact_to_degree_2n_minus_1() {
        for &a in &[0.5f64, 1.0, 1.5, 7.0] {
            for n in [1usize, 3, 8, 16] {
                let r = GaussRule::<f64>::gamma(n, a).unwrap();
                let mut want = 1.0f64;
                for k in 0..2 * n {
                    if k > 0 {
                        want *= a + (k - 1) as f64;
                    }
                    let q: f64 = r
                        .nodes()
                        .iter()
                        .zip(r.weights())
                        .map(|(x, w)| w * pow(*x, k))
                        .sum();
                    assert!(
                        Real::abs(q - want) <= 1e-10 * want,
                        "a {a} n {n} k {k}: {q} vs {want}"
                    );
                }
            }
        }
    }

    #[test]
    fn f32_rule_is_the_rounded_f64_rule() {
        let a = GaussRule::<f64>::hermite(12).unwrap();
        let b = GaussRule::<f32>::hermite(12).unwrap();
        for i in 0..12 {
            assert_eq!(b.nodes()[i], a.nodes()[i] as f32);
            assert_eq!(b.weights()[i], a.weights()[i] as f32);
        }
        let s: f32 = b.weights().iter().sum();
        assert!(Real::abs(s - 1.0) < 1e-6);
    }

    #[test]
    fn bad_orders_and_shapes_are_errors() {
        assert_eq!(GaussRule::<f64>::hermite(0), Err(StrategyError::BadOrder));
        assert_eq!(
            GaussRule::<f32>::hermite(MAX_ORDER + 1),
            Err(StrategyError::BadOrder)
        );
        assert_eq!(
            GaussRule::<f64>::gamma(4, f64::NAN),
            Err(StrategyError::NotFinite)
        );
        assert_eq!(
            GaussRule::<f64>::gamma(4, 0.0),
            Err(StrategyError::BadProbability)
        );
    }
}
