//! Choosing which sample to drop when the buffer is full (Algorithm 1's "update S, Γ, C" at a
//! fixed capacity).
//!
//! # Why the default is local
//! CrKR's cost is a property of a (state, meta-parameter) pair, and some states are cheap by
//! nature (a ball thrown at a near target misses by less than one thrown far away, whatever the
//! meta-parameters). A *global* rule such as [`Eviction::WorstCost`] compares costs across
//! states, so it keeps evicting the samples of the hard states and fills the buffer with the easy
//! ones: the policy then forgets what it learned where it matters most and its variance there
//! grows back to the prior's. A *local* rule compares the new sample only with samples of similar
//! states (same neighbourhood or cell), which is the comparison the paper's cost weighting makes.
//!
//! Rules that compare costs replace only when the new cost is *strictly* lower than the
//! candidate's; otherwise the new sample is rejected. Ties between candidates go to the oldest
//! (lowest index). Neighbour search is one pass over the samples keeping the k nearest in a
//! small sorted array on the stack (for k ≤ 16; larger k falls back to k passes over a distance
//! array in scratch); both give the same neighbours, and both are far below the O(n²) factor
//! update that follows. The single pass is what keeps a board episode (Cortex-M4F, n = 128,
//! k = 8) under its instruction budget: 8 passes cost ~38 k instructions, one pass ~10 k.

use super::kernel::scaled_sq_dist;
use super::Eviction;
use crate::Real;

/// Which sample a policy would drop for a new sample, and whether it would.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EvictionChoice {
    /// Index of the sample the policy names (the oldest, the worst overall, or the worst of the
    /// neighbourhood / cell).
    pub index: usize,
    /// `true` if the policy replaces it by the new sample; `false` if it rejects the new sample.
    pub accept: bool,
}

/// Samples as the policies see them.
pub(crate) struct View<'a, T> {
    pub states: &'a [T],
    pub costs: &'a [T],
    pub ds: usize,
    pub h: &'a [T],
}

/// Index of the worst (highest) cost among the (index, cost) pairs of `idx` (increasing
/// indices), ties to the lowest index.
fn worst_of<T: Real>(idx: impl Iterator<Item = (usize, T)>) -> Option<usize> {
    let mut best: Option<(usize, T)> = None;
    for (j, c) in idx {
        match best {
            Some((_, b)) if c <= b => {}
            _ => best = Some((j, c)),
        }
    }
    best.map(|(j, _)| j)
}

/// All samples as (index, cost) pairs for [`worst_of`].
fn all<T: Real>(costs: &[T]) -> impl Iterator<Item = (usize, T)> + '_ {
    costs.iter().copied().enumerate()
}

/// The worse of the neighbours `w` and `j` (higher cost, ties to the lower index); `None` if
/// either index is outside `costs`.
fn worse<T: Real>(costs: &[T], w: Option<usize>, j: usize) -> Option<usize> {
    let cj = *costs.get(j)?;
    Some(match w {
        Some(w) => {
            let cw = *costs.get(w)?;
            if cj < cw || (cj == cw && j > w) {
                w
            } else {
                j
            }
        }
        None => j,
    })
}

/// The samples' states, one slice of ds per sample (none if ds = 0, which the learner refuses).
fn rows<'a, T>(v: &View<'a, T>) -> core::slice::ChunksExact<'a, T> {
    v.states.chunks_exact(v.ds.max(1))
}

/// Largest k of the single-pass neighbour search.
const FAST_K: usize = 16;

/// The worst-cost sample among the `k` nearest (scaled distance, ties to lower index) to `state`.
/// `dist` is scratch of length ≥ n. Requires n ≥ 1, k ≥ 1; `None` only for slices shorter than
/// the view says (every access is checked: no panic path).
fn local_worst<T: Real>(v: &View<'_, T>, state: &[T], k: usize, dist: &mut [T]) -> Option<usize> {
    let n = v.costs.len();
    if k >= n {
        return Some(worst_of(all(v.costs)).unwrap_or(0));
    }
    if k > FAST_K {
        return local_worst_passes(v, state, k, dist);
    }
    // The k nearest so far, ascending by (distance, index). Samples come in increasing index, so
    // a new one goes before an entry exactly when its distance is strictly smaller. NaN
    // distances are never neighbours (as in the k-pass search).
    let k = k.min(FAST_K);
    let mut near_d = [T::ZERO; FAST_K];
    let mut near_j = [0usize; FAST_K];
    let mut m = 0;
    for (j, row) in rows(v).take(n).enumerate() {
        let d = scaled_sq_dist(row, state, v.h);
        if d.is_nan() || (m == k && near_d.get(m - 1).is_none_or(|&last| d >= last)) {
            continue;
        }
        let mut p = if m == k { m - 1 } else { m };
        while p > 0 && p < FAST_K && d < near_d[p - 1] {
            near_d[p] = near_d[p - 1];
            near_j[p] = near_j[p - 1];
            p -= 1;
        }
        *near_d.get_mut(p)? = d;
        *near_j.get_mut(p)? = j;
        if m < k {
            m += 1;
        }
    }
    // Worst cost among them, ties to the lowest index.
    let mut worst: Option<usize> = None;
    for &j in near_j.get(..m)? {
        worst = Some(worse(v.costs, worst, j)?);
    }
    Some(worst.unwrap_or(0))
}

/// [`local_worst`] by k selection passes over a distance array (any k).
fn local_worst_passes<T: Real>(
    v: &View<'_, T>,
    state: &[T],
    k: usize,
    dist: &mut [T],
) -> Option<usize> {
    let n = v.costs.len();
    let dist = dist.get_mut(..n)?;
    for (dj, row) in dist.iter_mut().zip(rows(v)) {
        *dj = scaled_sq_dist(row, state, v.h);
    }
    // k selection passes: the next nearest after (prev_d, prev_j) in lexicographic order.
    let mut prev: Option<(T, usize)> = None;
    let mut worst: Option<usize> = None;
    for _ in 0..k {
        let mut next: Option<(T, usize)> = None;
        for (j, &d) in dist.iter().enumerate() {
            let after = match prev {
                None => true,
                Some((pd, pj)) => d > pd || (d == pd && j > pj),
            };
            if !after {
                continue;
            }
            match next {
                Some((nd, _)) if d >= nd => {}
                _ => next = Some((d, j)),
            }
        }
        let Some((d, j)) = next else { break };
        prev = Some((d, j));
        worst = Some(worse(v.costs, worst, j)?);
    }
    Some(worst.unwrap_or(0))
}

/// Cell index of coordinate `x` for cell width `w` (already scaled by the bandwidth).
#[inline]
fn cell<T: Real>(x: T, w: T) -> i64 {
    let q = (x / w).to_f64();
    let f = libm::floor(q);
    if f >= i64::MAX as f64 {
        i64::MAX
    } else if f <= i64::MIN as f64 {
        i64::MIN
    } else {
        f as i64
    }
}

/// Applies `policy` for a new sample (`state`, `cost`) to a full buffer of n ≥ 1 samples.
/// `None` only when the view's slices are shorter than it says (the learner's layout rules that
/// out; every access is checked, so there is no panic path).
pub(crate) fn choose<T: Real>(
    policy: Eviction<T>,
    v: &View<'_, T>,
    state: &[T],
    cost: T,
    dist: &mut [T],
) -> Option<EvictionChoice> {
    let choice = |j: usize| {
        v.costs.get(j).map(|&c| EvictionChoice {
            index: j,
            accept: cost < c,
        })
    };
    match policy {
        Eviction::Oldest => Some(EvictionChoice {
            index: 0,
            accept: true,
        }),
        Eviction::WorstCost => choice(worst_of(all(v.costs)).unwrap_or(0)),
        Eviction::LocalWorst { k } => choice(local_worst(v, state, usize::from(k.max(1)), dist)?),
        Eviction::Cell { width } => {
            let ds = v.ds;
            // Per dimension: the cell width, the new state's cell index and, where it is small
            // enough that lo + 1 is exact in T, its lower edge lo = ⌊q⌋ (a T value: the floor of
            // a T value is one). Then ⌊q_j⌋ = lo ⇔ lo ≤ q_j < lo + 1, two comparisons in T instead
            // of an f64 floor per sample (software on the board); large indices take the exact
            // path. Same cells either way.
            let mut dims = [(T::ZERO, 0i64, None::<T>); super::MAX_STATE_DIM];
            for ((e, &h), &s) in dims.iter_mut().zip(v.h).zip(state).take(ds) {
                let w = width * h;
                let c = cell(s, w);
                let fast = c.unsigned_abs() < 1 << 22;
                *e = (w, c, fast.then(|| T::from_f64(c as f64)));
            }
            let same = |row: &[T]| {
                row.iter().zip(&dims).all(|(&x, &(w, c, lo))| match lo {
                    Some(lo) => {
                        let q = x / w;
                        lo <= q && q < lo + T::ONE
                    }
                    None => cell(x, w) == c,
                })
            };
            let in_cell = rows(v)
                .zip(v.costs)
                .enumerate()
                .filter(|(_, (row, _))| same(row))
                .map(|(j, (_, &c))| (j, c));
            let j = match worst_of(in_cell) {
                Some(j) => j,
                None => local_worst(v, state, 8, dist)?,
            };
            choice(j)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Rng;

    /// The cell test of `choose` (two comparisons in T) names the same cells as ⌊q⌋ in f64.
    #[test]
    fn cell_comparisons_equal_the_f64_floor() {
        let mut rng = Rng::new(23);
        let (ds, h) = (3, [0.5f32, 0.3, 0.7]);
        let mut dist = [0.0f32; 64];
        for trial in 0..600 {
            let n = 1 + rng.below(64);
            let width = [1.0f32, 0.37, 3.0, 1e-30][trial % 4];
            // Values on and next to cell edges, negative zero, and huge ones (finite, as stored
            // states are; with width 1e-30 many quotients overflow to ±∞).
            let q = |r: &mut Rng| -> f32 {
                let e = (r.below(13) as f32 - 6.0) * width * 0.5 * h[r.below(3)];
                let v = match r.below(6) {
                    0 => e,
                    1 => f32::from_bits(e.to_bits().wrapping_add(1)),
                    2 => f32::from_bits(e.to_bits().wrapping_sub(1)),
                    3 => -0.0,
                    4 => r.uniform(-1.5e38f32, 1.5e38),
                    _ => r.uniform(-2.0f32, 2.0),
                };
                if v.is_finite() {
                    v
                } else {
                    0.5
                }
            };
            let states: [f32; 192] = core::array::from_fn(|_| q(&mut rng));
            let costs: [f32; 64] = core::array::from_fn(|_| rng.uniform(0.1f32, 1.0));
            let state: [f32; 3] = core::array::from_fn(|_| q(&mut rng));
            let v = View {
                states: &states[..n * ds],
                costs: &costs[..n],
                ds,
                h: &h,
            };
            let got = choose(Eviction::Cell { width }, &v, &state, 0.5, &mut dist);
            let same = |j: usize| {
                (0..ds).all(|d| {
                    let w = width * h[d];
                    cell(states[j * ds + d], w) == cell(state[d], w)
                })
            };
            let got = got.expect("a full view always gives a choice");
            let j = worst_of((0..n).filter(|&j| same(j)).map(|j| (j, costs[j])))
                .unwrap_or_else(|| local_worst(&v, &state, 8, &mut dist).unwrap());
            let info = |jj: usize| -> [(f32, f32, f32, f32, i64, i64); 3] {
                core::array::from_fn(|d| {
                    let w = width * h[d];
                    let (x, y) = (states[jj * ds + d], state[d]);
                    (x, y, w, x / w, cell(x, w), cell(y, w))
                })
            };
            assert_eq!(
                got.index,
                j,
                "trial {trial}: {:?} {:?}",
                info(got.index),
                info(j)
            );
        }
    }

    #[test]
    fn single_pass_neighbours_equal_the_k_pass_search() {
        let mut rng = Rng::new(17);
        let (ds, h) = (3, [0.5f64, 0.3, 0.7]);
        let mut dist = [0.0f64; 64];
        for trial in 0..400 {
            let n = 1 + rng.below(64);
            // Coarse grids make distance and cost ties common.
            let grid = if trial % 2 == 0 { 4.0 } else { 1e6 };
            let q = |r: &mut Rng| libm::floor(r.uniform(0.0, grid)) / grid;
            let states: [f64; 192] = core::array::from_fn(|_| q(&mut rng));
            let costs: [f64; 64] = core::array::from_fn(|_| 0.1 + q(&mut rng));
            let state: [f64; 3] = core::array::from_fn(|_| q(&mut rng));
            let v = View {
                states: &states[..n * ds],
                costs: &costs[..n],
                ds,
                h: &h,
            };
            for k in [1usize, 2, 3, 8, 16] {
                if k >= n {
                    continue;
                }
                let fast = local_worst(&v, &state, k, &mut dist);
                let slow = local_worst_passes(&v, &state, k, &mut dist);
                assert!(fast.is_some(), "trial {trial} n {n} k {k}");
                assert_eq!(fast, slow, "trial {trial} n {n} k {k}");
            }
        }
    }
}
