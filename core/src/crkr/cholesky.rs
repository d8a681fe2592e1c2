//! The packed lower-triangular Cholesky factor L of K + λC and the matrix B = L⁻¹(Γ − γ̄₀), with
//! the three O(n²) edits CrKR needs and the O(n³) full factorization used as a baseline.
//!
//! # Layout
//! L is stored *packed row-major*: row r (r + 1 entries, columns 0..=r) starts at r(r + 1)/2, so a
//! capacity of n costs n(n + 1)/2 words and nothing is wasted on the zero upper half. Every
//! routine here walks L row by row in increasing address order: one streaming pass.
//! B is n × dg row-major (row r = sample r).
//!
//! # Operations
//! - [`forward_solve`]: y = L⁻¹ y in place (one pass over L), optionally fused with m = yᵀB.
//! - [`append`]: new last row [lᵀ d] with L l = k_new, d = √(k(s,s) + λc − lᵀl), and the new B row
//!   (γ − γ̄₀ − lᵀB)/d. Fails with `NotPositiveDefinite` (nothing written to the used part) if
//!   d² ≤ 0 or NaN.
//! - [`remove`]: delete row/column i. With L = [L₁₁ 0 0; l₂₁ᵀ l₂₂ 0; L₃₁ x L₃₃] the new factor
//!   is [L₁₁ 0; L₃₁ L̃₃₃] with L̃₃₃L̃₃₃ᵀ = L₃₃L₃₃ᵀ + xxᵀ, a rank-one *update* (always stable, never
//!   loses definiteness), done by Givens rotations G_q acting on (column q, x):
//!   [L₃₃ x] G₀⋯G_{m−1} = [L̃₃₃ 0]. Since L̃₃₃B̃₃ = L₃₃B₃ + x b₂ᵀ, B̃₃ is the top part of
//!   G_{m−1}ᵀ⋯G₀ᵀ [B₃; b₂ᵀ]: the same rotations applied to the rows of B with a running row.
//!   It is done row-oriented: trailing row r applies rotations 0..r−1 (stored as c_q, s_q in
//!   scratch) to its entries and its carried x, then creates rotation r at its diagonal; the row
//!   is written one slot earlier in packed memory (it loses column i), so the shift and the update
//!   are one pass over the trailing memory. Rows are processed four at a time, interleaved over
//!   the columns whose rotations are known, so four independent recurrences keep the FPU busy.
//! - [`factorize`]: Cholesky–Banachiewicz (row by row) of K + λC built on the fly, and B by the
//!   same forward substitution. O(n³/6); only for `refactorize`, tests and the bench baseline.

use super::CrkrError;
use crate::Real;
use core::cell::Cell;

/// Start of row `r` in the packed factor: r(r + 1)/2.
#[inline(always)]
pub(crate) const fn row_start(r: usize) -> usize {
    r * (r + 1) / 2
}

/// Σ a_t b_t over the common length, with eight independent accumulators so the sum is not
/// one long dependency chain (and the compiler can vectorise it).
#[inline]
pub(crate) fn dot<T: Real>(a: &[T], b: &[T]) -> T {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [T::ZERO; 8];
    let ca = a.chunks_exact(8);
    let cb = b.chunks_exact(8);
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for t in 0..8 {
            acc[t] += x[t] * y[t];
        }
    }
    let mut tail = T::ZERO;
    for (x, y) in ra.iter().zip(rb) {
        tail += *x * *y;
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

/// Solves L y = rhs in place for the leading n × n block of the packed `l` (`y.len() == n`).
///
/// If `b` is given (n × dg, row-major) also accumulates `mean[g] += Σ_r y_r B_rg` in the same
/// pass, which is the posterior mean term yᵀB of `predict`.
///
/// Every access is checked (no panic path): `StorageTooSmall` if `l` holds fewer than
/// n(n + 1)/2 words or `b` fewer than n·dg (the learner's layout rules both out; `y` is then
/// partly solved).
pub(crate) fn forward_solve<T: Real>(
    l: &[T],
    y: &mut [T],
    mut b: Option<(&[T], usize, &mut [T])>,
) -> Result<(), CrkrError> {
    let n = y.len();
    for r in 0..n {
        let s = row_start(r);
        let row = l.get(s..s + r + 1).ok_or(CrkrError::StorageTooSmall)?;
        let (&diag, row) = row.split_last().ok_or(CrkrError::StorageTooSmall)?;
        let (done, rest) = y.split_at_mut(r);
        let yr = rest.first_mut().ok_or(CrkrError::StorageTooSmall)?;
        let v = (*yr - dot(row, done)) / diag;
        *yr = v;
        if let Some((b, dg, mean)) = b.as_mut() {
            let br = b
                .get(r * *dg..r * *dg + *dg)
                .ok_or(CrkrError::StorageTooSmall)?;
            for (m, &bg) in mean.iter_mut().zip(br) {
                *m += v * bg;
            }
        }
    }
    Ok(())
}

/// Appends sample n to a factor of size n. `y` (len n) holds l = L⁻¹k(S, s_new), already solved
/// (by [`forward_solve`], or carried through a [`remove`]); `diag_sq` is k(s,s) + λc; `gamma` is
/// γ − γ̄₀ (len dg). Writes row n of L and B.
///
/// Errors (nothing in rows 0..n changes): `NotPositiveDefinite` if d² = diag_sq − lᵀl is not
/// positive; `NotFinite` if the new B row overflows; `StorageTooSmall` if `l` or `b` is shorter
/// than rows 0..=n need (the learner's layout rules it out; every access is checked, no panic
/// path).
pub(crate) fn append<T: Real>(
    l: &mut [T],
    b: &mut [T],
    dg: usize,
    y: &[T],
    diag_sq: T,
    gamma: &[T],
) -> Result<(), CrkrError> {
    let n = y.len();
    let d2 = diag_sq - dot(y, y);
    if d2.partial_cmp(&T::ZERO) != Some(core::cmp::Ordering::Greater) || !d2.is_finite() {
        return Err(CrkrError::NotPositiveDefinite);
    }
    let d = d2.sqrt();
    let mut acc = [T::ZERO; super::MAX_META_DIM];
    for (r, &yr) in y.iter().enumerate() {
        let br = b
            .get(r * dg..r * dg + dg)
            .ok_or(CrkrError::StorageTooSmall)?;
        for (a, &bg) in acc.iter_mut().zip(br) {
            *a += yr * bg;
        }
    }
    let mut new_row = [T::ZERO; super::MAX_META_DIM];
    for ((o, &gm), &a) in new_row.iter_mut().zip(gamma).zip(&acc).take(dg) {
        let v = (gm - a) / d;
        if !v.is_finite() {
            return Err(CrkrError::NotFinite);
        }
        *o = v;
    }
    let s = row_start(n);
    let row = l.get_mut(s..=s + n).ok_or(CrkrError::StorageTooSmall)?;
    let b_row = b
        .get_mut(n * dg..n * dg + dg)
        .ok_or(CrkrError::StorageTooSmall)?;
    let (diag, row) = row.split_last_mut().ok_or(CrkrError::StorageTooSmall)?;
    row.iter_mut().zip(y).for_each(|(o, &v)| *o = v);
    *diag = d;
    b_row.iter_mut().zip(&new_row).for_each(|(o, &v)| *o = v);
    Ok(())
}

/// A mutable slice as cells, so that one iterator can read it while another writes it.
#[inline(always)]
fn cells<T>(seg: &mut [T]) -> &[Cell<T>] {
    Cell::from_mut(seg).as_slice_of_cells()
}

/// Applies rotation (c, s) to the pair (v, x): returns c v + s x and updates x ← c x − s v.
#[inline(always)]
fn rot<T: Real>(c: T, s: T, v: T, x: &mut T) -> T {
    let nv = c * v + s * *x;
    *x = c * *x - s * v;
    nv
}

/// Creates the rotation that zeroes x against the diagonal v > 0: returns (r, c, s).
#[inline(always)]
fn make_rot<T: Real>(v: T, x: T) -> (T, T, T) {
    let r = (v * v + x * x).sqrt();
    (r, v / r, x / r)
}

/// Removes row and column `i` from the factor of size n (and row i of B), keeping L Lᵀ equal to
/// K + λC of the remaining samples, by the fused shift + rank-one update described in the module
/// docs. `cs` and `sn` are scratch of length ≥ n − i − 1. Cannot fail numerically: a rank-one
/// update keeps the diagonal ≥ its old value. Every access is checked (no panic path), so it returns
/// `IndexOutOfRange` for i ≥ n and `StorageTooSmall` for slices shorter than the layout (the
/// learner rules both out; a failure part-way leaves the factor half-updated).
///
/// If `y` (len ≥ n) holds L⁻¹k for some right-hand side k, it is carried along like one more
/// column of B: on return `y[..n − 1]` is L̃⁻¹k̃ with k̃ = k without entry i (rounding differs from a
/// fresh forward solve with L̃ in the last bits). Cost: O(n − i), against n²/2 for the solve.
pub(crate) fn remove<T: Real>(
    l: &mut [T],
    b: &mut [T],
    dg: usize,
    n: usize,
    i: usize,
    cs: &mut [T],
    sn: &mut [T],
    mut y: Option<&mut [T]>,
) -> Result<(), CrkrError> {
    const E: CrkrError = CrkrError::StorageTooSmall;
    if i >= n {
        return Err(CrkrError::IndexOutOfRange);
    }
    let m = n - i - 1; // rows of the trailing block
                       // Running row b₂ of B that the rotations fold into B₃.
    let mut bi = [T::ZERO; super::MAX_META_DIM];
    let b_i = b.get(i * dg..i * dg + dg).ok_or(E)?;
    bi.iter_mut().zip(b_i).for_each(|(o, &v)| *o = v);
    // Running entry y_i of the carried solution.
    let mut yi = match y.as_deref() {
        Some(y) => *y.get(i).ok_or(E)?,
        None => T::ZERO,
    };

    const G: usize = 4;
    let mut q0 = 0; // first trailing row (0-based within the block) of the group
    while q0 < m {
        let g = G.min(m - q0);
        let r0 = i + q0; // new index of the group's first row
                         // Carried x of each row: old column i. Read all before any write of the group.
        let mut x = [T::ZERO; G];
        let mut src = [0usize; G];
        let mut dst = [0usize; G];
        for a in 0..g {
            src[a] = row_start(r0 + a + 1);
            dst[a] = row_start(r0 + a);
            x[a] = *l.get(src[a] + i).ok_or(E)?;
        }
        // Unchanged prefix (columns 0..i), ascending rows: each write lands after the row
        // above has read the same position.
        for a in 0..g {
            super::shift_down(l, src[a], src[a] + i, dst[a])?;
        }
        // Columns i..r0: rotations 0..q0 are known; interleave the group's rows.
        if g == G {
            // Disjoint segments: row a is written in [dst[a], dst[a + 1]) and read from the next
            // segment (dst[a + 1] = src[a]); row 3 reads from src[3] on. Within segment a + 1,
            // row a reads position k + 1 and row a + 1 then writes position k (read one step
            // earlier), so segments 1..3 are walked as cells: one iterator reads, one writes,
            // both advance by one per column. Same operations in the same order as indexing `l`
            // directly, but no per-element bounds checks and no index arithmetic in the loop.
            let (head, tail) = l.split_at_mut_checked(src[3]).ok_or(E)?;
            let (head, seg3) = head.split_at_mut_checked(dst[3]).ok_or(E)?;
            let (head, seg2) = head.split_at_mut_checked(dst[2]).ok_or(E)?;
            let (head, seg1) = head.split_at_mut_checked(dst[1]).ok_or(E)?;
            let seg0 = head.get_mut(dst[0]..).ok_or(E)?;
            let w = r0 - i;
            let (c1, c2, c3) = (
                cells(seg1.get_mut(i..r0 + 1).ok_or(E)?),
                cells(seg2.get_mut(i..r0 + 1).ok_or(E)?),
                cells(seg3.get_mut(i..r0 + 1).ok_or(E)?),
            );
            let (mut x0, mut x1, mut x2, mut x3) = (x[0], x[1], x[2], x[3]);
            let it = cs
                .get(..w)
                .ok_or(E)?
                .iter()
                .zip(sn.get(..w).ok_or(E)?)
                .zip(seg0.get_mut(i..r0).ok_or(E)?.iter_mut())
                .zip(c1.iter().zip(c1.get(1..).ok_or(E)?))
                .zip(c2.iter().zip(c2.get(1..).ok_or(E)?))
                .zip(c3.iter().zip(c3.get(1..).ok_or(E)?))
                .zip(tail.get(1 + i..1 + r0).ok_or(E)?);
            for ((((((&c, &s), o0), (o1, v0)), (o2, v1)), (o3, v2)), &v3) in it {
                *o0 = rot(c, s, v0.get(), &mut x0);
                o1.set(rot(c, s, v1.get(), &mut x1));
                o2.set(rot(c, s, v2.get(), &mut x2));
                o3.set(rot(c, s, v3, &mut x3));
            }
            x = [x0, x1, x2, x3];
        } else {
            for k in i..r0 {
                let q = k - i;
                let (c, s) = (*cs.get(q).ok_or(E)?, *sn.get(q).ok_or(E)?);
                for a in 0..g {
                    let v = *l.get(src[a] + 1 + k).ok_or(E)?;
                    *l.get_mut(dst[a] + k).ok_or(E)? = rot(c, s, v, &mut x[a]);
                }
            }
        }
        // The small triangle and the diagonals, row by row.
        for a in 0..g {
            let r = r0 + a;
            for k in r0..r {
                let q = k - i;
                let (c, s) = (*cs.get(q).ok_or(E)?, *sn.get(q).ok_or(E)?);
                let v = *l.get(src[a] + 1 + k).ok_or(E)?;
                *l.get_mut(dst[a] + k).ok_or(E)? = rot(c, s, v, &mut x[a]);
            }
            let (rr, c, s) = make_rot(*l.get(src[a] + 1 + r).ok_or(E)?, x[a]);
            *l.get_mut(dst[a] + r).ok_or(E)? = rr;
            *cs.get_mut(q0 + a).ok_or(E)? = c;
            *sn.get_mut(q0 + a).ok_or(E)? = s;
            // B: new row r = c B_old[r+1] + s b; b ← c b − s B_old[r+1].
            let (lo, hi) = b.split_at_mut_checked((r + 1) * dg).ok_or(E)?;
            let (lo, hi) = (lo.get_mut(r * dg..).ok_or(E)?, hi.get(..dg).ok_or(E)?);
            for ((o, &u), bt) in lo.iter_mut().zip(hi).zip(&mut bi) {
                *o = rot(c, s, u, bt);
            }
            if let Some(y) = y.as_deref_mut() {
                let u = *y.get(r + 1).ok_or(E)?;
                *y.get_mut(r).ok_or(E)? = rot(c, s, u, &mut yi);
            }
        }
        q0 += g;
    }
    Ok(())
}

/// Full factorization of the n × n matrix A (A_rt = kernel(r, t) for t < r, A_rr = `diag(r)`),
/// packed into `l`, and B = L⁻¹G with G row r = `rhs(r)` (written to `b`, n × dg).
///
/// Row-oriented (Cholesky–Banachiewicz): row r needs only rows < r, each entry one contiguous dot
/// product. Returns `NotPositiveDefinite` if a pivot is not > 0 (the factor is then garbage).
/// Every access is checked (no panic path): `StorageTooSmall` if `l` or `b` is shorter than n
/// rows need or dg exceeds [`MAX_META_DIM`](super::MAX_META_DIM), and the closures' own errors
/// are passed on (the callers' layouts rule them out).
pub(crate) fn factorize<T: Real>(
    l: &mut [T],
    b: &mut [T],
    dg: usize,
    n: usize,
    mut kernel: impl FnMut(usize, usize) -> Result<T, CrkrError>,
    mut diag: impl FnMut(usize) -> Result<T, CrkrError>,
    mut rhs: impl FnMut(usize, &mut [T]) -> Result<(), CrkrError>,
) -> Result<(), CrkrError> {
    const E: CrkrError = CrkrError::StorageTooSmall;
    for r in 0..n {
        let sr = row_start(r);
        let (head, tail) = l.split_at_mut_checked(sr).ok_or(E)?;
        // Row r: its r entries left of the diagonal, and the diagonal.
        let (l_rr, row_r) = tail.get_mut(..=r).ok_or(E)?.split_last_mut().ok_or(E)?;
        for t in 0..r {
            let st = row_start(t);
            let a = kernel(r, t)?;
            let (&l_tt, row_t) = head.get(st..=st + t).ok_or(E)?.split_last().ok_or(E)?;
            let (done, rest) = row_r.split_at_mut_checked(t).ok_or(E)?;
            let v = (a - dot(row_t, done)) / l_tt;
            *rest.first_mut().ok_or(E)? = v;
        }
        let d2 = diag(r)? - dot(row_r, row_r);
        if d2.partial_cmp(&T::ZERO) != Some(core::cmp::Ordering::Greater) || !d2.is_finite() {
            return Err(CrkrError::NotPositiveDefinite);
        }
        let d = d2.sqrt();
        *l_rr = d;
        // B row r = (G_r − Σ_t L_rt B_t) / L_rr.
        let mut g = [T::ZERO; super::MAX_META_DIM];
        let g = g.get_mut(..dg).ok_or(E)?;
        rhs(r, g)?;
        for (t, &lrt) in row_r.iter().enumerate() {
            let b_t = b.get(t * dg..t * dg + dg).ok_or(E)?;
            for (gc, &btc) in g.iter_mut().zip(b_t) {
                *gc -= lrt * btc;
            }
        }
        let b_r = b.get_mut(r * dg..r * dg + dg).ok_or(E)?;
        for (o, &gc) in b_r.iter_mut().zip(g.iter()) {
            let v = gc / d;
            if !v.is_finite() {
                return Err(CrkrError::NotFinite);
            }
            *o = v;
        }
    }
    Ok(())
}
