//! Kernel widths chosen from the learner's own samples: the *samples schedule* (the host's
//! `--bandwidths-from samples`, and the same code on a board).
//!
//! The paper leaves CrKR's kernel hyper-parameters open: "the open parameters were optimized by
//! cross-validation on a small test set prior to the experiment" (sec. 3.1), and "output noise
//! and other possible hyper-parameters of the kernel can also be obtained by approximating the
//! unweighted meta-parameter function" (sec. 2.4). A learner has no test set and no optimum, so
//! here the data are the samples its buffer holds, and the approximation is CrKR's own mean
//! judged by closed-form leave-one-out (LOO):
//!
//! - For a candidate h, A = K_h + λC over the n samples (the matrix of the CrKR mean, paper
//!   sec. 2.3; C = diag(c)). With the targets centred on their mean, Γ̃ = Γ − mean(Γ), the LOO
//!   residual of sample i is r_i = (A⁻¹Γ̃)_i / (A⁻¹)_ii (the prediction of γ_i from the other
//!   samples with CrKR's noise λ·c_i, in closed form).
//! - The error is Σ_d Σ_i w_i r_id² with w_i = 1/c_i ([`Weights::InverseCost`]): samples near the
//!   optimum (low cost) say what the meta-parameter function is, exploration noise on costly
//!   ones says little. [`Weights::Uniform`] is the oracle's (a test set of per-state optima).
//! - The candidates are a grid: every combination of [`FACTORS`] times each state dimension's
//!   range for up to 3 dimensions ([`candidate_count`]: 6, 36 or 216), one factor for all
//!   dimensions beyond. The smallest finite error wins (ties: the first candidate). A candidate
//!   whose A is not numerically positive definite at the scalar `T` is skipped.
//! - With more than [`MAX_SAMPLES`] samples only the [`MAX_SAMPLES`] cheapest take part (in
//!   order of cost, ties by index); with fewer than [`MIN_SAMPLES`] the widths stay.
//!
//! [`Schedule`] says when: after `first` episodes, and again after 2·`first`, 4·`first`, ...
//! (a doubling schedule: the choice follows the buffer as it fills with better samples, at a
//! cost logarithmic in the run).
//!
//! # When a choice is taken
//! A choice never undoes what the learner has: the best candidate replaces the widths in use
//! only when, on the same samples, its weighted LOO error is below (1 − [`MARGIN`]) times
//! theirs ([`Step::Chose`], which refactorizes the learner, [`Crkr::set_config`]); otherwise
//! the learner is not touched ([`Step::Declined`]). The widths in use are scored by the same
//! [`loo_error`], so on the samples of a choice the error of the widths in use never grows.
//! The margin is 10 %: a new width changes the mean everywhere at once and, with cell
//! eviction, the cells the buffer is kept in, so a switch has a cost the LOO does not see;
//! on the cannon (seed 4) the choices the schedule made without a margin at 51 200 and
//! 102 400 shots improved the LOO by 0.3 % to 4 % (flipping between near-tied candidates),
//! and the excess over the optimum then grew from +4.6 % / +16.5 % to +35 % / +273 %
//! (BENCHMARKS.md, "Widths that never undo learning"). Gains of about 10 % came up to 6 400
//! shots, while the buffer still fills with better samples (the margin declines some of them:
//! it reaches 5 % later); no margin, 0.2 and 0.3 were measured against it.
//!
//! With [`Eviction::Cell`] eviction a candidate is admitted only when its cells (`width`
//! times the candidate's widths per dimension) over the state ranges number at most the
//! learner's capacity, Π_d (⌈r_d / (width·h_d)⌉ + 1) ≤ capacity ([`cells_fit`]): with more
//! cells than samples a new sample often falls in an empty cell and evicts the worst of its
//! neighbours instead, which moves the buffer towards states that are cheap by nature (on the
//! cannon: short distances) and leaves the rest of the box to be extrapolated (a run at
//! widths (0.15 m, 0.4 m/s), 135 cells for 100 samples, drifted from +1 % to +380 %).
//!
//! # Numerics and memory
//! Per candidate: the Cholesky factor L of A (n³/6 multiply-adds), diag(A⁻¹)_i = ‖L⁻¹e_i‖²
//! (one forward solve from row i each, n³/6 in all) and, per meta-parameter, A⁻¹Γ̃ by a forward
//! and a backward solve (n² each). No allocation: the caller provides [`scratch_len`]`(capacity)`
//! words of `T` (the factor, three vectors and the selected samples' indices, each an integer
//! below 2¹⁶ held in one word, exact in f32 and f64), so a board sizes a `static` with a
//! `const fn`, as for the learner itself.
//!
//! ```
//! use metaprim_core::crkr::widths::{self, scratch_len, Schedule, Step};
//! use metaprim_core::crkr::{storage_len, Config, Crkr, Dims};
//!
//! let dims = Dims { capacity: 40, state_dim: 1, meta_dim: 1 };
//! // Starting at a width of 2 (the whole range: far too smooth for sin 3s).
//! let mut crkr = Crkr::new(vec![0.0f64; storage_len(dims)], dims, Config::new(&[2.0], 0.5)?)
//!     .map_err(|(e, _)| e)?;
//! let mut scratch = vec![0.0f64; scratch_len(dims.capacity)];
//! // Choose after 20 episodes (then 40, 80, ...) over a state range of width 2.
//! let mut schedule = Schedule::new(20, &[2.0])?;
//! let mut last = Step::Counted;
//! for i in 0..20 {
//!     let s = -1.0 + 0.1 * i as f64;
//!     crkr.observe(Some((&[s], &[(3.0 * s).sin()], 1.0)))?;
//!     last = schedule.observed(&mut crkr, &mut scratch)?;
//! }
//! // Taken: the chosen width predicts the samples better than 2 by more than the margin.
//! let Step::Chose { widths, error, replaced } = last else { panic!("a choice at episode 20") };
//! assert!(error < (1.0 - widths::MARGIN) * replaced.unwrap());
//! assert_eq!(crkr.config().bandwidths[0], widths[0]);
//! # Ok::<(), metaprim_core::crkr::CrkrError>(())
//! ```

use super::{cholesky, kernel, Crkr, CrkrError, Eviction, MAX_STATE_DIM};
use crate::Real;

/// Width factors of the candidates, in units of each state dimension's range: for the
/// cannon's distances (range 2 m) 0.1 m to 0.8 m, for its wind (range 1 m/s) 0.05 to
/// 0.4 m/s, which spans the hand choice 0.3 and the oracle's distance width 0.5.
///
/// At most 0.4 of the range (until issue 27 the grid went on to 0.6 and 1.0): widths of the
/// order of the whole state box make CrKR's mean a global, nearly low-order fit, whose LOO
/// error on a converged buffer is within a few per cent of its neighbours' (a flat top the
/// choices flipped across, 0.3 % to 4 % apart) while the mean policy plateaus at +3 % to +4 %
/// over the cannon's optimum against +0.4 % to +1.3 % with the largest factor 0.4
/// (BENCHMARKS.md, "Widths that never undo learning").
pub const FACTORS: [f64; 6] = [0.05, 0.075, 0.1, 0.15, 0.25, 0.4];

/// Fewest samples a choice looks at; with fewer held, the widths stay.
pub const MIN_SAMPLES: usize = 10;

/// Most samples a choice looks at (the cheapest ones of a larger buffer): the cost per
/// candidate is O(n³).
pub const MAX_SAMPLES: usize = 300;

/// Largest first phase of a [`Schedule`] (episodes before the first choice).
pub const MAX_FIRST: u32 = 1000;

/// The margin of a re-choice ([`Schedule`]): the best candidate replaces the widths in use
/// only when its weighted LOO error is below (1 − `MARGIN`) times theirs, on the same samples.
/// See the module docs ("When a choice is taken") for why 0.1.
pub const MARGIN: f64 = 0.1;

/// Number of candidates for `state_dim` dimensions: 6^ds for ds ≤ 3, else 6 (one factor for
/// every dimension); 0 for no dimension.
pub const fn candidate_count(state_dim: usize) -> usize {
    match state_dim {
        0 => 0,
        1..=3 => FACTORS.len().pow(state_dim as u32),
        _ => FACTORS.len(),
    }
}

/// Candidate `k` (`< candidate_count(ranges.len())`) over the state ranges `ranges` (each
/// finite and > 0), written to `out[..ranges.len()]`: for ds ≤ 3 the digits of `k` in base 6,
/// the first dimension the most significant, pick each dimension's factor; beyond, factor `k`
/// for all. Each width is `T::from_f64(factor) · range`. Errors: `BadConfig` for `k` out of
/// range or a bad range, `DimensionMismatch` for a short `out`.
pub fn candidate<T: Real>(ranges: &[T], k: usize, out: &mut [T]) -> Result<(), CrkrError> {
    let ds = ranges.len();
    if k >= candidate_count(ds) || ds > MAX_STATE_DIM || !ranges.iter().all(|&r| positive(r)) {
        return Err(CrkrError::BadConfig);
    }
    let out = out.get_mut(..ds).ok_or(CrkrError::DimensionMismatch)?;
    let base = FACTORS.len();
    for (d, (o, &r)) in out.iter_mut().zip(ranges).enumerate() {
        let digit = if ds <= 3 {
            k.checked_div(base.pow((ds - 1 - d) as u32))
                .ok_or(CrkrError::BadConfig)?
                % base
        } else {
            k
        };
        *o = T::from_f64(*FACTORS.get(digit).ok_or(CrkrError::BadConfig)?) * r;
    }
    Ok(())
}

/// Words of `T` of scratch a choice over a learner of `capacity` samples needs: with
/// m = min(capacity, [`MAX_SAMPLES`]), m(m + 1)/2 (the packed factor) + 4m (three vectors
/// and the indices of the samples taking part). A `const fn` for a board's `static`.
pub const fn scratch_len(capacity: usize) -> usize {
    let m = if capacity < MAX_SAMPLES {
        capacity
    } else {
        MAX_SAMPLES
    };
    m * (m + 1) / 2 + 4 * m
}

/// How the LOO residuals are weighted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Weights {
    /// w_i = 1/c_i: the samples schedule (a sample's cost says how much it is to be trusted).
    InverseCost,
    /// w_i = 1: a test set of optima (the host's oracle `--bandwidths-from optimum`).
    Uniform,
}

/// The samples a choice is made on: n states (row-major n × ds), their meta-parameters
/// (n × dg) and costs (n, each finite and > 0).
#[derive(Clone, Copy, Debug)]
pub struct Samples<'a, T> {
    states: &'a [T],
    metas: &'a [T],
    costs: &'a [T],
    ds: usize,
    dg: usize,
}

impl<'a, T: Real> Samples<'a, T> {
    /// Checks the shapes (`DimensionMismatch`; `BadConfig` for ds or dg of 0 or above the
    /// core's limits, or more than 2²⁴ samples), finiteness (`NotFinite`) and the costs
    /// (`NonPositiveCost`).
    pub fn new(
        states: &'a [T],
        metas: &'a [T],
        costs: &'a [T],
        state_dim: usize,
        meta_dim: usize,
    ) -> Result<Self, CrkrError> {
        let n = costs.len();
        if state_dim == 0
            || state_dim > MAX_STATE_DIM
            || meta_dim == 0
            || meta_dim > super::MAX_META_DIM
            || n > 1 << 24
        {
            return Err(CrkrError::BadConfig);
        }
        if Some(states.len()) != n.checked_mul(state_dim)
            || Some(metas.len()) != n.checked_mul(meta_dim)
        {
            return Err(CrkrError::DimensionMismatch);
        }
        let fin = |v: &[T]| v.iter().all(|x| x.is_finite());
        if !(fin(states) && fin(metas) && fin(costs)) {
            return Err(CrkrError::NotFinite);
        }
        if !costs.iter().all(|&c| c > T::ZERO) {
            return Err(CrkrError::NonPositiveCost);
        }
        Ok(Self::of_valid(states, metas, costs, state_dim, meta_dim))
    }

    /// Without the checks (the samples of a [`Crkr`], validated when they were stored).
    pub(crate) fn of_valid(
        states: &'a [T],
        metas: &'a [T],
        costs: &'a [T],
        ds: usize,
        dg: usize,
    ) -> Self {
        Self {
            states,
            metas,
            costs,
            ds,
            dg,
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.costs.len()
    }

    /// No samples.
    pub fn is_empty(&self) -> bool {
        self.costs.is_empty()
    }

    /// State of sample `i`; `StorageTooSmall` for `i ≥ len()` (the selection rules it out; no
    /// panic path).
    fn state(&self, i: usize) -> Result<&[T], CrkrError> {
        self.states
            .get(i * self.ds..(i + 1) * self.ds)
            .ok_or(CrkrError::StorageTooSmall)
    }

    /// Meta-parameter `g` of sample `i`; `StorageTooSmall` as [`Samples::state`].
    fn meta(&self, i: usize, g: usize) -> Result<T, CrkrError> {
        self.metas
            .get(i * self.dg + g)
            .copied()
            .ok_or(CrkrError::StorageTooSmall)
    }

    /// Cost of sample `i`; `StorageTooSmall` as [`Samples::state`].
    fn cost(&self, i: usize) -> Result<T, CrkrError> {
        self.costs.get(i).copied().ok_or(CrkrError::StorageTooSmall)
    }
}

/// The winner of a choice.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Choice<T> {
    /// The chosen widths (the first `state_dim` are used).
    pub widths: [T; MAX_STATE_DIM],
    /// Its weighted LOO error.
    pub error: T,
    /// Its candidate number ([`candidate`]).
    pub candidate: usize,
}

fn positive<T: Real>(v: T) -> bool {
    v.is_finite() && v > T::ZERO
}

/// Fills the index part of the scratch with the samples taking part (all of them in order, or
/// the [`MAX_SAMPLES`] cheapest in order of cost, ties by index) and returns their number.
fn select<T: Real>(data: &Samples<'_, T>, index: &mut [T]) -> usize {
    let n = data.len();
    if n <= MAX_SAMPLES {
        for (i, w) in index.iter_mut().take(n).enumerate() {
            *w = T::from_usize(i);
        }
        return n;
    }
    // Repeated minimum over (cost, index) above the last pick: O(n · MAX_SAMPLES), no sort
    // buffer needed; the order a stable sort by cost would give.
    let mut last: Option<(T, usize)> = None;
    for w in index.iter_mut().take(MAX_SAMPLES) {
        let mut best: Option<(T, usize)> = None;
        for (j, &c) in data.costs.iter().enumerate() {
            let after = last.is_none_or(|(lc, li)| c > lc || (c == lc && j > li));
            if after && best.is_none_or(|(bc, _)| c < bc) {
                best = Some((c, j));
            }
        }
        let Some(b) = best else { break };
        *w = T::from_usize(b.1);
        last = Some(b);
    }
    MAX_SAMPLES
}

/// The weighted LOO error of widths `h` on the `m` selected samples (`index[..m]`, from
/// [`select`]; `words` holds the factor and three vectors of m), or `Ok(None)` when A is not
/// numerically positive definite or the error is not finite. Every access is checked (no panic
/// path): `StorageTooSmall` for `words` or `index` shorter than m needs or an index beyond the
/// samples ([`split`] and [`select`] rule both out).
fn loo_at<T: Real>(
    data: &Samples<'_, T>,
    m: usize,
    h: &[T],
    lambda: T,
    weights: Weights,
    words: &mut [T],
    index: &[T],
) -> Result<Option<T>, CrkrError> {
    const E: CrkrError = CrkrError::StorageTooSmall;
    let tri = cholesky::row_start(m);
    let (l, rest) = words.split_at_mut_checked(tri).ok_or(E)?;
    let (x, rest) = rest.split_at_mut_checked(m).ok_or(E)?;
    let (y, rest) = rest.split_at_mut_checked(m).ok_or(E)?;
    let dinv = rest.get_mut(..m).ok_or(E)?;
    let at = |r: usize| index.get(r).map(|v| v.to_f64() as usize).ok_or(E);
    let factor = cholesky::factorize(
        l,
        &mut [],
        0,
        m,
        |r, t| {
            Ok(kernel::gaussian(
                data.state(at(r)?)?,
                data.state(at(t)?)?,
                h,
            ))
        },
        |r| Ok(kernel::self_similarity::<T>() + lambda * data.cost(at(r)?)?),
        |_, _| Ok(()),
    );
    match factor {
        Ok(()) => {}
        Err(CrkrError::StorageTooSmall) => return Err(E),
        Err(_) => return Ok(None),
    }
    // diag(A⁻¹)_i = ‖L⁻¹e_i‖²: x = L⁻¹e_i is zero above row i.
    for (i, di) in dinv.iter_mut().enumerate() {
        let v = T::ONE / *l.get(tri_at(i, i)).ok_or(E)?;
        *x.get_mut(i).ok_or(E)? = v;
        let mut acc = v * v;
        for r in i + 1..m {
            let s = cholesky::row_start(r);
            let (&l_rr, row) = l.get(s..=s + r).ok_or(E)?.split_last().ok_or(E)?;
            let (done, rest) = x.split_at_mut_checked(r).ok_or(E)?;
            let v = -cholesky::dot(row.get(i..).ok_or(E)?, done.get(i..).ok_or(E)?) / l_rr;
            *rest.first_mut().ok_or(E)? = v;
            acc += v * v;
        }
        *di = acc;
    }
    let dg = data.dg;
    let mut err = T::ZERO;
    for g in 0..dg {
        let mut sum = T::ZERO;
        for j in 0..m {
            sum += data.meta(at(j)?, g)?;
        }
        let mean = sum / T::from_usize(m);
        for (j, yj) in y.iter_mut().enumerate() {
            *yj = data.meta(at(j)?, g)? - mean;
        }
        // A⁻¹Γ̃ = L⁻ᵀ(L⁻¹Γ̃).
        cholesky::forward_solve(l, y, None)?;
        for r in (0..m).rev() {
            let s = cholesky::row_start(r);
            let (&l_rr, row) = l.get(s..=s + r).ok_or(E)?.split_last().ok_or(E)?;
            let (above, rest) = y.split_at_mut_checked(r).ok_or(E)?;
            let yr = rest.first_mut().ok_or(E)?;
            let v = *yr / l_rr;
            *yr = v;
            for (yk, &lk) in above.iter_mut().zip(row) {
                *yk -= lk * v;
            }
        }
        for (i, (&yi, &di)) in y.iter().zip(dinv.iter()).enumerate() {
            let r = yi / di;
            let w = match weights {
                Weights::InverseCost => T::ONE / data.cost(at(i)?)?,
                Weights::Uniform => T::ONE,
            };
            err += w * r * r;
        }
    }
    Ok(err.is_finite().then_some(err))
}

/// Index of entry (r, c), c ≤ r, of the packed factor.
fn tri_at(r: usize, c: usize) -> usize {
    cholesky::row_start(r) + c
}

/// Checks what [`loo_error`] and [`choose`] share: λ finite and > 0 (`BadConfig`) and the
/// scratch's length for `data` (`StorageTooSmall`).
fn check<T: Real>(data: &Samples<'_, T>, lambda: T, scratch: usize) -> Result<(), CrkrError> {
    if !positive(lambda) {
        return Err(CrkrError::BadConfig);
    }
    if scratch < scratch_len(data.len()) {
        return Err(CrkrError::StorageTooSmall);
    }
    Ok(())
}

/// The weighted LOO error of CrKR's mean with widths `widths` (one per state dimension, each
/// finite and > 0) and ridge λ on `data` (see the module docs), using `scratch`
/// (at least [`scratch_len`]`(data.len())` words). `Ok(None)`: A = K + λC is not numerically
/// positive definite at `T`, or the error is not finite. Errors: `DimensionMismatch`,
/// `BadConfig` (a width or λ not finite and > 0), `StorageTooSmall`.
pub fn loo_error<T: Real>(
    data: &Samples<'_, T>,
    widths: &[T],
    lambda: T,
    weights: Weights,
    scratch: &mut [T],
) -> Result<Option<T>, CrkrError> {
    if widths.len() != data.ds {
        return Err(CrkrError::DimensionMismatch);
    }
    if !widths.iter().all(|&h| positive(h)) {
        return Err(CrkrError::BadConfig);
    }
    check(data, lambda, scratch.len())?;
    let (words, index) = split(data.len(), scratch)?;
    let m = select(data, index);
    loo_at(data, m, widths, lambda, weights, words, index)
}

/// The candidate over the state ranges `ranges` (one per state dimension, each finite and > 0)
/// with the smallest weighted LOO error on `data` ([`loo_error`]; ties: the first), or
/// `Ok(None)` when no candidate gives a finite error (or `data` is empty). Errors: as
/// [`loo_error`], `DimensionMismatch` for ranges of another length than the states.
pub fn choose<T: Real>(
    data: &Samples<'_, T>,
    ranges: &[T],
    lambda: T,
    weights: Weights,
    scratch: &mut [T],
) -> Result<Option<Choice<T>>, CrkrError> {
    choose_among(data, ranges, lambda, weights, scratch, |_| true)
}

/// Whether cells `width` times the widths `h` wide (cell eviction, [`Eviction::Cell`]) over
/// the state ranges `ranges` number at most `capacity`: Π_d (⌈r_d / (width·h_d)⌉ + 1) ≤
/// `capacity`, the most cells a box of those ranges can touch (its edges need not fall on
/// cell edges). Computed in f64; `false` for a width or widths that are not finite and > 0.
pub fn cells_fit<T: Real>(ranges: &[T], h: &[T], width: T, capacity: usize) -> bool {
    let mut cells = 1.0f64;
    for (&r, &x) in ranges.iter().zip(h) {
        let w = width.to_f64() * x.to_f64();
        if !(w.is_finite() && w > 0.0) {
            return false;
        }
        cells *= libm::ceil(r.to_f64() / w) + 1.0;
    }
    cells <= capacity as f64
}

/// [`choose`] over the candidates `admit` accepts (given the candidate's `ds` widths).
fn choose_among<T: Real>(
    data: &Samples<'_, T>,
    ranges: &[T],
    lambda: T,
    weights: Weights,
    scratch: &mut [T],
    admit: impl Fn(&[T]) -> bool,
) -> Result<Option<Choice<T>>, CrkrError> {
    let ds = data.ds;
    if ranges.len() != ds {
        return Err(CrkrError::DimensionMismatch);
    }
    if !ranges.iter().all(|&r| positive(r)) {
        return Err(CrkrError::BadConfig);
    }
    check(data, lambda, scratch.len())?;
    let m = data.len().min(MAX_SAMPLES);
    if m == 0 {
        return Ok(None);
    }
    let (words, index) = split(data.len(), scratch)?;
    let m = select(data, index);
    let mut h = [T::ONE; MAX_STATE_DIM];
    let mut best: Option<Choice<T>> = None;
    for k in 0..candidate_count(ds) {
        candidate(ranges, k, &mut h)?;
        // `candidate` checked ds ≤ MAX_STATE_DIM.
        let hk = h.get(..ds).ok_or(CrkrError::DimensionMismatch)?;
        if !admit(hk) {
            continue;
        }
        let Some(err) = loo_at(data, m, hk, lambda, weights, words, index)? else {
            continue;
        };
        if best.is_none_or(|b| err < b.error) {
            best = Some(Choice {
                widths: h,
                error: err,
                candidate: k,
            });
        }
    }
    Ok(best)
}

/// The scratch of a choice on `n` samples as (factor and vectors, indices): with
/// m = min(n, [`MAX_SAMPLES`]), the first m(m + 1)/2 + 3m words and the m after them;
/// `StorageTooSmall` for a shorter scratch (the callers checked it; no panic path).
fn split<T>(n: usize, scratch: &mut [T]) -> Result<(&mut [T], &mut [T]), CrkrError> {
    let m = n.min(MAX_SAMPLES);
    let (words, rest) = scratch
        .split_at_mut_checked(scratch_len(m) - m)
        .ok_or(CrkrError::StorageTooSmall)?;
    Ok((words, rest.get_mut(..m).ok_or(CrkrError::StorageTooSmall)?))
}

/// When the widths are re-chosen, and what was chosen last (see the module docs): after
/// `first` episodes, then at 2·`first`, 4·`first`, ... episodes. Episodes are counted by
/// [`Schedule::observed`], which the caller calls after every observation of the learner
/// ([`Crkr::observe`], also one not offered to the buffer); the first [`Schedule::skipping`]
/// observations (a board's demonstrations, which arrive as reports) are not episodes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Schedule<T> {
    first: u32,
    ranges: [T; MAX_STATE_DIM],
    ds: usize,
    skip: u32,
    seen: u64,
    next: u64,
    chosen: Option<[T; MAX_STATE_DIM]>,
    margin: Option<T>,
}

/// Where a [`Schedule`] is (for snapshots): observations still to skip, episodes seen, the
/// episode count of the next choice, and the widths chosen last (`None` before the first
/// choice, or while every choice kept the widths).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Position<T> {
    /// Observations still to skip.
    pub skip: u32,
    /// Episodes seen.
    pub seen: u64,
    /// Episode count at which the next choice is made.
    pub next: u64,
    /// The widths chosen last (the first `state_dim`).
    pub chosen: Option<[T; MAX_STATE_DIM]>,
}

/// What one [`Schedule::observed`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Step<T> {
    /// The observation was one to skip (not an episode).
    Skipped,
    /// An episode; no choice due.
    Counted,
    /// A choice was due, but fewer than [`MIN_SAMPLES`] samples are held or no candidate gave a
    /// finite error: the widths stay.
    Kept,
    /// A choice was made; the learner now uses these widths.
    Chose {
        /// The widths (the first `state_dim`).
        widths: [T; MAX_STATE_DIM],
        /// Their weighted LOO error.
        error: T,
        /// The weighted LOO error, on the same samples, of the widths they replaced (`None`:
        /// not finite, or their A not numerically positive definite).
        replaced: Option<T>,
    },
    /// A choice was due and the best candidate did not predict better than the widths in use
    /// by the schedule's margin ([`MARGIN`]): the widths stay and the learner is not touched.
    Declined {
        /// The best candidate (the first `state_dim`).
        widths: [T; MAX_STATE_DIM],
        /// Its weighted LOO error.
        error: T,
        /// The weighted LOO error of the widths in use, on the same samples.
        current: T,
    },
}

impl<T: Real> Schedule<T> {
    /// A schedule whose first choice comes after `first` episodes (1 to [`MAX_FIRST`]) over the
    /// state ranges `ranges` (1 to [`MAX_STATE_DIM`], each finite and > 0: the candidates'
    /// units). Errors: `BadConfig`.
    pub fn new(first: u32, ranges: &[T]) -> Result<Self, CrkrError> {
        if !(1..=MAX_FIRST).contains(&first)
            || ranges.is_empty()
            || ranges.len() > MAX_STATE_DIM
            || !ranges.iter().all(|&r| positive(r))
        {
            return Err(CrkrError::BadConfig);
        }
        let mut r = [T::ONE; MAX_STATE_DIM];
        r.iter_mut().zip(ranges).for_each(|(o, &v)| *o = v);
        Ok(Self {
            first,
            ranges: r,
            ds: ranges.len(),
            skip: 0,
            seen: 0,
            next: u64::from(first),
            chosen: None,
            margin: Some(T::from_f64(MARGIN)),
        })
    }

    /// The same schedule with another margin (the default is [`MARGIN`]): with `Some(m)`,
    /// 0 ≤ m < 1, a candidate replaces the widths in use only when its LOO error is below
    /// (1 − m) times theirs; with `None` every choice is taken, whatever the widths in use
    /// score (the schedule before the margin, kept to measure what the margin does). A board
    /// always runs [`MARGIN`] (the wire's configuration has no margin), so a host learner that
    /// is to write a board's files keeps the default. Errors: `BadConfig` for m outside [0, 1).
    pub fn with_margin(mut self, margin: Option<T>) -> Result<Self, CrkrError> {
        if margin.is_some_and(|m| !(m.is_finite() && m >= T::ZERO && m < T::ONE)) {
            return Err(CrkrError::BadConfig);
        }
        self.margin = margin;
        Ok(self)
    }

    /// The margin of a re-choice (see [`Schedule::with_margin`]).
    pub fn margin(&self) -> Option<T> {
        self.margin
    }

    /// The same schedule, not counting its next `n` observations as episodes.
    pub fn skipping(mut self, n: u32) -> Self {
        self.skip = n;
        self
    }

    /// Episodes before the first choice.
    pub fn first(&self) -> u32 {
        self.first
    }

    /// The state ranges the candidates are made of (`state_dim` long).
    pub fn ranges(&self) -> &[T] {
        // `new` checked ds ≤ MAX_STATE_DIM: never the fallback.
        self.ranges.get(..self.ds).unwrap_or(&self.ranges)
    }

    /// Where the schedule is.
    pub fn position(&self) -> Position<T> {
        Position {
            skip: self.skip,
            seen: self.seen,
            next: self.next,
            chosen: self.chosen,
        }
    }

    /// The widths chosen last (`state_dim` long), if any.
    pub fn chosen(&self) -> Option<&[T]> {
        // `new` checked ds ≤ MAX_STATE_DIM: never the fallback.
        self.chosen.as_ref().map(|c| c.get(..self.ds).unwrap_or(c))
    }

    /// The schedule at position `p` (from [`Schedule::position`]). Errors (`BadConfig`, the
    /// schedule unchanged): `seen ≥ next`, a `next` that is not `first`·2^k (or saturated at
    /// `u64::MAX`), chosen widths not finite and > 0.
    pub fn resume(&mut self, p: Position<T>) -> Result<(), CrkrError> {
        let first = u64::from(self.first);
        // `new` checked first ≥ 1: the checked division and remainder never fail.
        let on_schedule = p.next == u64::MAX
            || (p.next >= first
                && p.next.checked_rem(first) == Some(0)
                && p.next.checked_div(first).is_some_and(u64::is_power_of_two));
        let chosen_ok = p
            .chosen
            .is_none_or(|c| c.iter().take(self.ds).all(|&h| positive(h)));
        if p.seen >= p.next || !on_schedule || !chosen_ok {
            return Err(CrkrError::BadConfig);
        }
        self.skip = p.skip;
        self.seen = p.seen;
        self.next = p.next;
        self.chosen = p.chosen;
        Ok(())
    }

    /// Counts one observation of `crkr` (call it after each [`Crkr::observe`] that succeeded)
    /// and, when a choice is due, chooses the widths on the samples `crkr` holds
    /// ([`choose`] with [`Weights::InverseCost`] and the learner's λ, over the candidates
    /// whose cells fit the capacity when `crkr` evicts by cells, [`cells_fit`]), scores the
    /// widths in use on the same samples ([`loo_error`]), and, only when the candidate's error
    /// is below (1 − margin) times theirs (or theirs is not finite), refactorizes `crkr` with
    /// it ([`Crkr::set_config`]; [`Step::Chose`]); else the learner is left as it is
    /// ([`Step::Declined`]). See the module docs, "When a choice is taken". `scratch` holds
    /// at least [`scratch_len`]`(crkr.capacity())` words.
    ///
    /// Errors, before anything changed: `StorageTooSmall`, `DimensionMismatch` (a learner of
    /// another state dimension). After the choice: the errors of [`Crkr::set_config`] (the
    /// learner then keeps its widths; the schedule has moved on to its next choice).
    pub fn observed<S: AsRef<[T]> + AsMut<[T]>>(
        &mut self,
        crkr: &mut Crkr<T, S>,
        scratch: &mut [T],
    ) -> Result<Step<T>, CrkrError> {
        if scratch.len() < scratch_len(crkr.capacity()) {
            return Err(CrkrError::StorageTooSmall);
        }
        if crkr.state_dim() != self.ds {
            return Err(CrkrError::DimensionMismatch);
        }
        if self.skip > 0 {
            self.skip -= 1;
            return Ok(Step::Skipped);
        }
        self.seen += 1;
        if self.seen < self.next {
            return Ok(Step::Counted);
        }
        self.next = self.next.saturating_mul(2);
        if crkr.len() < MIN_SAMPLES {
            return Ok(Step::Kept);
        }
        let mut cfg = *crkr.config();
        let (data, capacity) = (crkr.samples()?, crkr.capacity());
        let (ranges, w) = (self.ranges(), Weights::InverseCost);
        let admit = |h: &[T]| match cfg.eviction {
            Eviction::Cell { width } => cells_fit(ranges, h, width, capacity),
            _ => true,
        };
        let Some(c) = choose_among(&data, ranges, cfg.lambda, w, scratch, admit)? else {
            return Ok(Step::Kept);
        };
        let in_use = cfg
            .bandwidths
            .get(..self.ds)
            .ok_or(CrkrError::DimensionMismatch)?;
        let replaced = loo_error(&data, in_use, cfg.lambda, w, scratch)?;
        if let (Some(current), Some(m)) = (replaced, self.margin) {
            // Both errors are finite (`loo_at` returns no other), so this is "not below".
            if c.error >= (T::ONE - m) * current {
                return Ok(Step::Declined {
                    widths: c.widths,
                    error: c.error,
                    current,
                });
            }
        }
        for (o, &h) in cfg.bandwidths.iter_mut().zip(&c.widths).take(self.ds) {
            *o = h;
        }
        crkr.set_config(cfg)?;
        self.chosen = Some(c.widths);
        Ok(Step::Chose {
            widths: c.widths,
            error: c.error,
            replaced,
        })
    }
}
