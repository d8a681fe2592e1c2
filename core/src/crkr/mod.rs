//! Cost-regularized Kernel Regression (paper sec. 2.3, Algorithm 1) with a bounded sample buffer
//! and an incrementally maintained Cholesky factor. No allocation: the caller provides storage.
//!
//! # Algorithm 1 in a few lines
//! A learner for a 1-D state and a 1-D meta-parameter: draw γ from the policy at the state,
//! run the episode, turn its reward into a cost, and let the learner observe it.
//!
//! ```
//! use metaprim_core::crkr::{storage_len, Config, Crkr, Dims};
//! use metaprim_core::Rng;
//!
//! let dims = Dims { capacity: 32, state_dim: 1, meta_dim: 1 };
//! let config = Config::new(&[0.3], 0.5)?.with_prior(&[0.0])?;
//! let mut crkr = Crkr::new(vec![0.0f64; storage_len(dims)], dims, config)
//!     .map_err(|(e, _storage)| e)?;
//! let mut rng = Rng::new(1);
//! let mut gamma = [0.0];
//! for _ in 0..200 {
//!     let s = [rng.uniform(-1.0, 1.0)];
//!     crkr.sample(&s, &mut rng, &mut gamma)?; // γ ~ N(γ̄(s), σ²(s))
//!     let reward = (-(gamma[0] - 2.0 * s[0]).powi(2)).exp(); // the task: γ* = 2s
//!     crkr.observe(Some((&s, &gamma, 1.0 / reward)))?; // cost c = 1/R
//! }
//! let mut mean = [0.0];
//! crkr.predict(&[0.5], &mut mean)?;
//! assert!((mean[0] - 1.0).abs() < 0.3, "learned γ̄(0.5) = {}", mean[0]);
//! # Ok::<(), metaprim_core::crkr::CrkrError>(())
//! ```
//!
//! # The model
//! With samples (sᵢ, γᵢ, cᵢ), kernel matrix K (Gaussian, one bandwidth per state dimension), C = diag(c) and ridge λ,
//! the policy at state s is N(γ̄(s), σ²(s) I) with (paper sec. 2.3)
//! - mean γ̄(s) = γ̄₀ + k(s)ᵀ(K + λC)⁻¹(Γ − γ̄₀) (γ̄₀ = optional prior mean, else 0),
//! - variance σ²(s) = k(s,s) + λ − k(s)ᵀ(K + λC)⁻¹k(s) ([`VarianceMode::Text`], the default) or
//!   without "+ λ" ([`VarianceMode::Box`], Algorithm 1's box).
//!
//! # Numerics
//! The learner keeps L, the lower Cholesky factor of K + λC, packed, and B = L⁻¹(Γ − γ̄₀)
//! (see [`cholesky`](self) internals). With y = L⁻¹k(s) (one forward solve, one pass over L):
//! mean = γ̄₀ + yᵀB and σ² = k(s,s) [+ λ] − yᵀy, clamped at 0. Appending is one forward solve
//! (O(n²)); removing any sample is a rank-one update of the trailing block by Givens rotations
//! (O((n − i)²)); neither refactorizes. [`Crkr::refactorize`] recomputes from the samples.
//!
//! # Memory
//! [`storage_len`]`(`[`Dims`]` { capacity: cap, state_dim: ds, meta_dim: dg })` words of `T`:
//! cap(cap + 1)/2 (packed L), plus cap·dg (B), cap·ds (states), cap·dg (meta-parameters),
//! cap (costs), 2·cap (birth stamps of the forgetting window, see below), 3·cap (scratch:
//! rotation cosines, rotation sines / neighbour distances, and the solution y = L⁻¹k(s) of the
//! last `predict`, kept so that an `insert` at the same state reuses it) and 2 (the window's
//! observation clock), i.e. **cap(cap + 1)/2 + cap·(ds + 2·dg + 6) + 2**.
//!
//! The struct itself is a
//! few hundred bytes (the [`Config`] arrays). Example: cap = 1024, ds = dg = 2 at f64 is
//! 537 090 words = 4.30 MB; on the board cap = 64, ds = dg = 2 at f32 is 2 850 words = 11.4 kB.
//! Put big storage in a `Vec` (host) or a `static` (board), never on the stack.
//!
//! # Board cost
//! Every op is O(n²) flops on the packed factor (append: n²/2 multiply-adds; remove of sample i:
//! ~3(n − i)²/2 multiplies plus one square root and two divisions per trailing row; predict:
//! n²/2 + n·dg multiply-adds) plus O(n·ds) kernel evaluations (one `exp` each).
//!
//! # Forgetting window
//! Not in the paper: an addition for tasks that drift (the Kuka darts robot, BENCHMARKS.md
//! "Darts"). [`Crkr::observe`] is the one entry point for an episode's outcome. It advances an
//! observation clock by one for *every* observation, also one not offered to the buffer; then,
//! with [`Config::max_age`] = `Some(a)`, while more than one sample is held and the oldest was
//! stored more than `a` observations ago it removes it (index 0, oldest first); then it inserts
//! the sample, if one was offered, with the eviction policy. The host's `CrkrLearner` and the
//! board's request handler both call it, so they forget the same samples.
//!
//! The clock and one birth stamp per sample are `u32`s kept *in the storage*, each as two `T`
//! words holding 16 bits (integers below 2¹⁶ are exact in f32 and f64), so a
//! [`Crkr::raw_storage`] snapshot carries the window and no allocation is needed. Ages are
//! wrapping differences, exact while an age is below 2³²: samples are kept in insertion order,
//! so after the removals only a lone survivor can be older than the window, and its stamp is
//! then moved up to exactly `a + 1` observations ago (it stays expired, and every age held stays
//! ≤ a + 1). Without a window the clock and stamps are kept but never consulted.

mod cholesky;
mod eviction;
mod kernel;
mod predict;
pub mod widths;

pub use eviction::EvictionChoice;

use crate::Real;
use core::fmt;

/// Largest supported state dimension (Config arrays are this long).
pub const MAX_STATE_DIM: usize = 16;
/// Largest supported meta-parameter dimension.
pub const MAX_META_DIM: usize = 16;

/// Which predictive variance (paper sec. 2.3): `Text` = k(s,s) + λ − kᵀ(K+λC)⁻¹k (default),
/// `Box` = Algorithm 1's box, without "+ λ".
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum VarianceMode {
    /// σ²(s) = k(s,s) + λ − k(s)ᵀ(K + λC)⁻¹k(s), the equation in the text of sec. 2.3.
    #[default]
    Text,
    /// σ²(s) = k(s,s) − k(s)ᵀ(K + λC)⁻¹k(s), as printed in Algorithm 1.
    Box,
}

/// What to do when the buffer is full. Never drops a sample silently: `insert` reports it.
/// See the [`eviction`](self) module docs for why the default is local.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Eviction<T> {
    /// Drop the oldest sample (always accepts the new one).
    Oldest,
    /// Drop the sample with the highest cost if the new one is strictly cheaper, else reject
    /// (global; beware: drifts toward states that are cheap by nature).
    WorstCost,
    /// Default. Among the `k` nearest samples of the new state (distance scaled by the
    /// bandwidths), replace the worst-cost one if the new sample's cost is lower; else reject.
    /// `k = 0` is a configuration error.
    LocalWorst {
        /// Neighbourhood size.
        k: u16,
    },
    /// State-space cells of the given width per dimension, in bandwidth units (cell index
    /// ⌊s_d / (width·h_d)⌋): replace the worst sample of the new sample's cell if the new one is
    /// better; a cell with no sample falls back to LocalWorst(k = 8) over the whole buffer.
    Cell {
        /// Cell width in bandwidth units, > 0.
        width: T,
    },
}

impl<T> Default for Eviction<T> {
    fn default() -> Self {
        Eviction::LocalWorst { k: 8 }
    }
}

/// Hyper-parameters of the learner.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config<T> {
    /// Kernel bandwidths h_d, one per state dimension; the first `state_dim` are used, > 0.
    pub bandwidths: [T; MAX_STATE_DIM],
    /// Ridge factor λ > 0 (exploration–exploitation trade-off, paper Fig. 6).
    pub lambda: T,
    /// Which predictive variance.
    pub variance: VarianceMode,
    /// Optional prior mean γ̄₀: regress Γ − γ̄₀ and add γ̄₀ back, so far from the data the policy
    /// falls back to the prior instead of to zero. First `meta_dim` entries used.
    pub prior_mean: Option<[T; MAX_META_DIM]>,
    /// Per-meta-dimension multiplier of σ when sampling (meta-parameters have different units);
    /// default 1, must be finite and ≥ 0.
    pub exploration_scale: [T; MAX_META_DIM],
    /// Policy when the buffer is full.
    pub eviction: Eviction<T>,
    /// Forgetting window in observations (see the module docs, "Forgetting window"): before
    /// each [`Crkr::observe`], samples stored more than this many observations ago are removed,
    /// oldest first, keeping at least one. `None` (default, the paper's CrKR): a sample stays
    /// until the eviction policy drops it.
    pub max_age: Option<u32>,
    /// How many bandwidths [`Config::new`] was given: the learner's state dimension must match.
    state_len: usize,
    /// The meta-parameter dimension [`Config::with_prior`] / [`Config::with_exploration_scale`]
    /// were given, if any: the learner's must match.
    meta_len: Option<usize>,
}

impl<T: Real> Config<T> {
    /// A configuration with the given bandwidths (1 to [`MAX_STATE_DIM`] of them, each finite
    /// and positive; their number is the learner's state dimension) and λ (finite, > 0); text
    /// variance, no prior, unit exploration scale, LocalWorst(8), no forgetting window.
    pub fn new(bandwidths: &[T], lambda: T) -> Result<Self, CrkrError> {
        if bandwidths.is_empty() || bandwidths.len() > MAX_STATE_DIM {
            return Err(CrkrError::BadConfig);
        }
        let mut h = [T::ONE; MAX_STATE_DIM];
        h[..bandwidths.len()].copy_from_slice(bandwidths);
        let c = Config {
            bandwidths: h,
            lambda,
            variance: VarianceMode::Text,
            prior_mean: None,
            exploration_scale: [T::ONE; MAX_META_DIM],
            eviction: Eviction::default(),
            max_age: None,
            state_len: bandwidths.len(),
            meta_len: None,
        };
        c.validate(bandwidths.len(), 1)?;
        Ok(c)
    }

    /// Checks a per-meta-dimension slice (1 to [`MAX_META_DIM`] finite values, of the length a
    /// previous builder gave) and pads it with `fill`.
    fn meta_slice(&mut self, v: &[T], fill: T) -> Result<[T; MAX_META_DIM], CrkrError> {
        if v.is_empty() || v.len() > MAX_META_DIM {
            return Err(CrkrError::BadConfig);
        }
        if self.meta_len.is_some_and(|n| n != v.len()) {
            return Err(CrkrError::DimensionMismatch);
        }
        if !v.iter().all(|x| x.is_finite()) {
            return Err(CrkrError::NotFinite);
        }
        self.meta_len = Some(v.len());
        let mut out = [fill; MAX_META_DIM];
        out[..v.len()].copy_from_slice(v);
        Ok(out)
    }

    /// With the prior mean γ̄₀ (one finite value per meta-parameter): far from the data the
    /// policy falls back to it instead of to zero (see [`Config::prior_mean`]). Errors:
    /// `BadConfig` for 0 or more than [`MAX_META_DIM`] values, `NotFinite`,
    /// `DimensionMismatch` if [`Config::with_exploration_scale`] was given another length. The
    /// learner checks the length against its meta dimension.
    pub fn with_prior(mut self, prior: &[T]) -> Result<Self, CrkrError> {
        self.prior_mean = Some(self.meta_slice(prior, T::ZERO)?);
        Ok(self)
    }

    /// With the per-meta-parameter multiplier of σ when sampling (finite, ≥ 0; see
    /// [`Config::exploration_scale`]). Errors as [`Config::with_prior`], and `BadConfig` for a
    /// negative value.
    pub fn with_exploration_scale(mut self, scale: &[T]) -> Result<Self, CrkrError> {
        if scale.iter().any(|&x| x < T::ZERO) {
            return Err(CrkrError::BadConfig);
        }
        self.exploration_scale = self.meta_slice(scale, T::ONE)?;
        Ok(self)
    }

    /// With the given predictive variance.
    pub fn with_variance(mut self, variance: VarianceMode) -> Self {
        self.variance = variance;
        self
    }

    /// With the given eviction policy (checked by the learner).
    pub fn with_eviction(mut self, eviction: Eviction<T>) -> Self {
        self.eviction = eviction;
        self
    }

    /// With the forgetting window (see [`Config::max_age`]).
    pub fn with_max_age(mut self, max_age: Option<u32>) -> Self {
        self.max_age = max_age;
        self
    }

    /// The state dimension this configuration is for (the number of bandwidths).
    pub fn state_dim(&self) -> usize {
        self.state_len
    }

    /// Checks the parts used at dimensions (ds, dg).
    fn validate(&self, ds: usize, dg: usize) -> Result<(), CrkrError> {
        if ds != self.state_len || self.meta_len.is_some_and(|n| n != dg) {
            return Err(CrkrError::DimensionMismatch);
        }
        let pos = |v: T| v.is_finite() && v > T::ZERO;
        if !self.bandwidths.iter().take(ds).all(|&h| pos(h)) || !pos(self.lambda) {
            return Err(CrkrError::BadConfig);
        }
        if let Some(p) = &self.prior_mean {
            if !p.iter().take(dg).all(|v| v.is_finite()) {
                return Err(CrkrError::BadConfig);
            }
        }
        if !self
            .exploration_scale
            .iter()
            .take(dg)
            .all(|&v| v.is_finite() && v >= T::ZERO)
        {
            return Err(CrkrError::BadConfig);
        }
        match self.eviction {
            Eviction::LocalWorst { k: 0 } => Err(CrkrError::BadConfig),
            Eviction::Cell { width } if !pos(width) => Err(CrkrError::BadConfig),
            _ => Ok(()),
        }
    }
}

/// Errors of the CrKR learner. Every failing call leaves the learner as it was, except where a
/// variant says otherwise.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum CrkrError {
    /// A cost is ≤ 0 (CrKR needs c = 1/R with R > 0).
    NonPositiveCost,
    /// A state, meta-parameter or cost is NaN or infinite, or a result overflowed.
    NotFinite,
    /// A slice has the wrong length for the learner's dimensions (also: a [`Config`] built for
    /// other dimensions than the learner's [`Dims`]).
    DimensionMismatch,
    /// `push` on a full buffer.
    Full,
    /// A sample index ≥ `len`.
    IndexOutOfRange,
    /// K + λC lost positive definiteness numerically (new pivot ≤ 0 or NaN). After a failed
    /// `refactorize`/`set_config` the factor is invalid and every op returns this until a
    /// successful `refactorize`, `set_config` or `clear`.
    NotPositiveDefinite,
    /// Bad configuration or dimensions (bandwidth/λ not finite > 0, dims 0 or > 16, k = 0, ...).
    BadConfig,
    /// The storage is shorter than [`storage_len`].
    StorageTooSmall,
}

impl fmt::Display for CrkrError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            CrkrError::NonPositiveCost => "cost must be > 0",
            CrkrError::NotFinite => "value is NaN or infinite",
            CrkrError::DimensionMismatch => "slice length does not match the learner's dimensions",
            CrkrError::Full => "sample buffer is full",
            CrkrError::IndexOutOfRange => "sample index out of range",
            CrkrError::NotPositiveDefinite => "K + lambda C is not numerically positive definite",
            CrkrError::BadConfig => "invalid CrKR configuration or dimensions",
            CrkrError::StorageTooSmall => "storage shorter than crkr::storage_len",
        })
    }
}

impl core::error::Error for CrkrError {}

/// Outcome of `insert` (Algorithm 1's "update S, Γ, C").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Insertion {
    /// The buffer had room; the sample is now the last one.
    Appended,
    /// The buffer was full; sample `evicted` (index before removal) was dropped, later samples
    /// shifted down, and the new sample is the last one.
    Replaced {
        /// Index of the dropped sample.
        evicted: usize,
    },
    /// The buffer was full and the policy kept the old samples; the new sample was not stored.
    Rejected,
}

/// What one [`Crkr::observe`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Observed {
    /// Samples the forgetting window removed before the insertion (0 without a window).
    pub forgotten: usize,
    /// How the offered sample entered the buffer; `None` when no sample was offered.
    pub insertion: Option<Insertion>,
}

/// The sizes of a learner: sample capacity, state dimension ds and meta-parameter dimension dg.
/// Named fields, so the three numbers cannot be swapped silently.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Dims {
    /// Maximum number of samples (> 0).
    pub capacity: usize,
    /// State dimension ds, 1 to [`MAX_STATE_DIM`].
    pub state_dim: usize,
    /// Meta-parameter dimension dg, 1 to [`MAX_META_DIM`].
    pub meta_dim: usize,
}

/// Words of `T` a learner of `dims` needs (see the module docs, "Memory"):
/// cap(cap + 1)/2 + cap·(ds + 2·dg + 6) + 2, saturating. A `const fn`, so a board can size a
/// `static` array with it:
///
/// ```
/// use metaprim_core::crkr::{storage_len, Dims};
/// const DIMS: Dims = Dims { capacity: 64, state_dim: 2, meta_dim: 2 };
/// static mut STORAGE: [f32; storage_len(DIMS)] = [0.0; storage_len(DIMS)];
/// assert_eq!(storage_len(DIMS), 2850);
/// ```
pub const fn storage_len(dims: Dims) -> usize {
    let Dims {
        capacity,
        state_dim,
        meta_dim,
    } = dims;
    let tri = capacity.saturating_mul(capacity.saturating_add(1)) / 2;
    let per = state_dim
        .saturating_add(meta_dim.saturating_mul(2))
        .saturating_add(4 + U32_WORDS);
    tri.saturating_add(capacity.saturating_mul(per))
        .saturating_add(U32_WORDS)
}

/// Words of `T` per `u32` kept in the storage (16 bits each, exact in f32 and f64).
const U32_WORDS: usize = 2;

/// Writes `v` as two `T` words of 16 bits (low first) at word `at` of `w`. `StorageTooSmall`
/// if `w` is shorter (checked, as every access of the storage: no panic path).
fn put_u32<T: Real>(w: &mut [T], at: usize, v: u32) -> Result<(), CrkrError> {
    let [lo, hi] = w
        .get_mut(at..at + U32_WORDS)
        .ok_or(CrkrError::StorageTooSmall)?
    else {
        return Err(CrkrError::StorageTooSmall);
    };
    *lo = T::from_f64(f64::from(v & 0xffff));
    *hi = T::from_f64(f64::from(v >> 16));
    Ok(())
}

/// Reads a `u32` written by [`put_u32`] at word `at` of `w`; `None` if `w` is shorter.
fn get_u32<T: Real>(w: &[T], at: usize) -> Option<u32> {
    let [lo, hi] = w.get(at..at + U32_WORDS)? else {
        return None;
    };
    Some((lo.to_f64() as u32 & 0xffff) | ((hi.to_f64() as u32 & 0xffff) << 16))
}

/// Moves `s[from..end]` down to start at `to` (`to ≤ from`, overlapping allowed), as
/// `copy_within` does, but returns `StorageTooSmall` instead of panicking when the range is
/// outside `s` (the learner's layout rules that out).
pub(crate) fn shift_down<T: Copy>(
    s: &mut [T],
    from: usize,
    end: usize,
    to: usize,
) -> Result<(), CrkrError> {
    let sub = s.get_mut(to..end).ok_or(CrkrError::StorageTooSmall)?;
    let k = from.checked_sub(to).ok_or(CrkrError::StorageTooSmall)?;
    if k > sub.len() {
        return Err(CrkrError::StorageTooSmall);
    }
    sub.copy_within(k.., 0);
    Ok(())
}

/// Whether `v` is a word [`put_u32`] can write: an integer in [0, 2¹⁶).
fn is_u16_word<T: Real>(v: T) -> bool {
    let x = v.to_f64();
    x.is_finite() && (0.0..65536.0).contains(&x) && libm::floor(x) == x
}

/// Offsets of the parts of the storage (see the module docs for the formula).
#[derive(Clone, Copy, Debug)]
struct Layout {
    b: usize,
    states: usize,
    metas: usize,
    costs: usize,
    stamps: usize,
    s1: usize,
    s2: usize,
    s3: usize,
    clock: usize,
    end: usize,
}

impl Layout {
    fn new(cap: usize, ds: usize, dg: usize) -> Option<Self> {
        let tri = cap.checked_mul(cap.checked_add(1)?)? / 2;
        let b = tri;
        let states = b.checked_add(cap.checked_mul(dg)?)?;
        let metas = states.checked_add(cap.checked_mul(ds)?)?;
        let costs = metas.checked_add(cap.checked_mul(dg)?)?;
        let stamps = costs.checked_add(cap)?;
        let s1 = stamps.checked_add(cap.checked_mul(U32_WORDS)?)?;
        let s2 = s1.checked_add(cap)?;
        let s3 = s2.checked_add(cap)?;
        let clock = s3.checked_add(cap)?;
        let end = clock.checked_add(U32_WORDS)?;
        Some(Layout {
            b,
            states,
            metas,
            costs,
            stamps,
            s1,
            s2,
            s3,
            clock,
            end,
        })
    }
}

/// Mutable views of all parts of the storage at once.
struct Parts<'a, T> {
    l: &'a mut [T],
    b: &'a mut [T],
    states: &'a mut [T],
    metas: &'a mut [T],
    costs: &'a mut [T],
    stamps: &'a mut [T],
    s1: &'a mut [T],
    s2: &'a mut [T],
    s3: &'a mut [T],
    clock: &'a mut [T],
}

/// The parts of `st` at `lay`'s offsets; `StorageTooSmall` if `st` is shorter than `lay.end`
/// (checked by [`Crkr::new`] and [`Crkr::from_raw`]; checked here again so that no panic path
/// exists).
fn split<'a, T>(st: &'a mut [T], lay: &Layout) -> Result<Parts<'a, T>, CrkrError> {
    let cut = |rest: &'a mut [T], at: usize| {
        rest.split_at_mut_checked(at)
            .ok_or(CrkrError::StorageTooSmall)
    };
    let st = st.get_mut(..lay.end).ok_or(CrkrError::StorageTooSmall)?;
    let (l, rest) = cut(st, lay.b)?;
    let (b, rest) = cut(rest, lay.states - lay.b)?;
    let (states, rest) = cut(rest, lay.metas - lay.states)?;
    let (metas, rest) = cut(rest, lay.costs - lay.metas)?;
    let (costs, rest) = cut(rest, lay.stamps - lay.costs)?;
    let (stamps, rest) = cut(rest, lay.s1 - lay.stamps)?;
    let (s1, rest) = cut(rest, lay.s2 - lay.s1)?;
    let (s2, rest) = cut(rest, lay.s3 - lay.s2)?;
    let (s3, clock) = cut(rest, lay.clock - lay.s3)?;
    Ok(Parts {
        l,
        b,
        states,
        metas,
        costs,
        stamps,
        s1,
        s2,
        s3,
        clock,
    })
}

/// y = k(S, `state`) into scratch `s3[..n]` for the first n samples of `states` (kernel::vector
/// over checked slices); returns y. `StorageTooSmall` if a part is shorter than n samples.
fn kernel_into<'p, T: Real>(
    states: &[T],
    s3: &'p mut [T],
    h: &[T],
    n: usize,
    state: &[T],
) -> Result<&'p mut [T], CrkrError> {
    let e = CrkrError::StorageTooSmall;
    let y = s3.get_mut(..n).ok_or(e)?;
    kernel::vector(states.get(..n * state.len()).ok_or(e)?, state, h, y);
    Ok(y)
}

/// `state` padded to a memo key (see [`Crkr`]'s `memo`).
fn memo_of<T: Real>(state: &[T]) -> [T; MAX_STATE_DIM] {
    let mut m = [T::ZERO; MAX_STATE_DIM];
    m.iter_mut().zip(state).for_each(|(o, &v)| *o = v);
    m
}

/// The CrKR learner (paper sec. 2.3, Algorithm 1).
///
/// `S` is the storage: `Vec<T>` on the host, `&'static mut [T]` or `[T; N]` on the board
/// (anything `AsRef<[T]> + AsMut<[T]>`). Length needed: [`storage_len`]. Samples keep
/// insertion order; removing one shifts the later ones down.
pub struct Crkr<T: Real, S: AsRef<[T]> + AsMut<[T]>> {
    storage: S,
    lay: Layout,
    cap: usize,
    ds: usize,
    dg: usize,
    len: usize,
    config: Config<T>,
    factor_ok: bool,
    /// `Some(s)`: scratch `s3[..len]` holds y = L⁻¹k(s) for the current factor, exactly as
    /// [`Crkr::predict`] computed it (a memo: using it gives the same bits as recomputing).
    memo: Option<[T; MAX_STATE_DIM]>,
    evictions: u64,
    rejections: u64,
}

impl<T: Real, S: AsRef<[T]> + AsMut<[T]>> Crkr<T, S> {
    /// An empty learner of `dims` over `storage` (at least [`storage_len`]`(dims)` words; its
    /// contents are ignored; the clock starts at 0). Errors, with the storage handed back:
    /// `BadConfig` for capacity 0, dims 0 or > 16, or an invalid config; `DimensionMismatch`
    /// for a config built for other dimensions; `StorageTooSmall`.
    pub fn new(storage: S, dims: Dims, config: Config<T>) -> Result<Self, (CrkrError, S)> {
        let mut me = Self::over(storage, dims, config)?;
        match me.set_clock(0) {
            Ok(()) => Ok(me),
            Err(e) => Err((e, me.storage)),
        }
    }

    /// [`Crkr::new`] without touching the storage (the clock words keep what they hold).
    fn over(storage: S, dims: Dims, config: Config<T>) -> Result<Self, (CrkrError, S)> {
        match Self::check_dims(storage.as_ref().len(), dims, &config) {
            Ok(lay) => Ok(Crkr {
                storage,
                lay,
                cap: dims.capacity,
                ds: dims.state_dim,
                dg: dims.meta_dim,
                len: 0,
                config,
                factor_ok: true,
                memo: None,
                evictions: 0,
                rejections: 0,
            }),
            Err(e) => Err((e, storage)),
        }
    }

    /// The layout of `dims` if a storage of `words` and `config` fit them.
    fn check_dims(words: usize, dims: Dims, config: &Config<T>) -> Result<Layout, CrkrError> {
        let Dims {
            capacity,
            state_dim,
            meta_dim,
        } = dims;
        if capacity == 0
            || state_dim == 0
            || state_dim > MAX_STATE_DIM
            || meta_dim == 0
            || meta_dim > MAX_META_DIM
        {
            return Err(CrkrError::BadConfig);
        }
        config.validate(state_dim, meta_dim)?;
        let lay = Layout::new(capacity, state_dim, meta_dim).ok_or(CrkrError::StorageTooSmall)?;
        if words < lay.end {
            return Err(CrkrError::StorageTooSmall);
        }
        Ok(lay)
    }

    /// Observations so far: the forgetting window's clock (wrapping at 2³²), advanced by
    /// [`Crkr::observe`] only.
    pub fn clock(&self) -> u32 {
        // `new`/`from_raw` checked that the storage holds the clock: never the fallback.
        get_u32(self.storage.as_ref(), self.lay.clock).unwrap_or(0)
    }

    fn set_clock(&mut self, v: u32) -> Result<(), CrkrError> {
        put_u32(self.storage.as_mut(), self.lay.clock, v)
    }

    /// The clock value when sample `i` was stored ([`Crkr::clock`]; for a lone survivor older
    /// than the window, moved up as the module docs say); `None` if `i >= len()`.
    pub fn birth(&self, i: usize) -> Option<u32> {
        if i >= self.len {
            return None;
        }
        get_u32(self.storage.as_ref(), self.lay.stamps + i * U32_WORDS)
    }

    /// Number of stored samples.
    pub fn len(&self) -> usize {
        self.len
    }
    /// No samples stored.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// `len() == capacity()`.
    pub fn is_full(&self) -> bool {
        self.len == self.cap
    }
    /// Maximum number of samples.
    pub fn capacity(&self) -> usize {
        self.cap
    }
    /// State dimension ds.
    pub fn state_dim(&self) -> usize {
        self.ds
    }
    /// Meta-parameter dimension dg.
    pub fn meta_dim(&self) -> usize {
        self.dg
    }
    /// Capacity and dimensions, as given to [`Crkr::new`].
    pub fn dims(&self) -> Dims {
        Dims {
            capacity: self.cap,
            state_dim: self.ds,
            meta_dim: self.dg,
        }
    }
    /// The configuration in use.
    pub fn config(&self) -> &Config<T> {
        &self.config
    }

    /// Changes bandwidths/λ/prior etc.; refactorizes (not the normal path). On a bad config the
    /// learner is unchanged (`BadConfig`). If the new factorization fails, the old config is
    /// restored and refactorized, and the error returned.
    pub fn set_config(&mut self, config: Config<T>) -> Result<(), CrkrError> {
        config.validate(self.ds, self.dg)?;
        let old = self.config;
        self.config = config;
        match self.refactorize() {
            Ok(()) => Ok(()),
            Err(e) => {
                self.config = old;
                let _ = self.refactorize();
                Err(e)
            }
        }
    }

    /// State of sample `i` (len ds); `None` if `i >= len()`.
    pub fn state(&self, i: usize) -> Option<&[T]> {
        let o = self.lay.states + i * self.ds;
        (i < self.len)
            .then(|| self.storage.as_ref().get(o..o + self.ds))
            .flatten()
    }
    /// Meta-parameters of sample `i` (len dg); `None` if `i >= len()`.
    pub fn meta(&self, i: usize) -> Option<&[T]> {
        let o = self.lay.metas + i * self.dg;
        (i < self.len)
            .then(|| self.storage.as_ref().get(o..o + self.dg))
            .flatten()
    }
    /// The samples held, as a choice of widths reads them ([`widths::Schedule::observed`]).
    /// `StorageTooSmall` if the storage is shorter than the layout (`new`/`from_raw` checked
    /// it; checked again so that no panic path exists).
    pub(crate) fn samples(&self) -> Result<widths::Samples<'_, T>, CrkrError> {
        let (n, st) = (self.len, self.storage.as_ref());
        let part = |at: usize, len: usize| st.get(at..at + len).ok_or(CrkrError::StorageTooSmall);
        Ok(widths::Samples::of_valid(
            part(self.lay.states, n * self.ds)?,
            part(self.lay.metas, n * self.dg)?,
            part(self.lay.costs, n)?,
            self.ds,
            self.dg,
        ))
    }

    /// Cost of sample `i`; `None` if `i >= len()`.
    pub fn cost(&self, i: usize) -> Option<T> {
        (i < self.len)
            .then(|| self.storage.as_ref().get(self.lay.costs + i).copied())
            .flatten()
    }

    fn check_state(&self, state: &[T]) -> Result<(), CrkrError> {
        if state.len() != self.ds {
            return Err(CrkrError::DimensionMismatch);
        }
        if !state.iter().all(|v| v.is_finite()) {
            return Err(CrkrError::NotFinite);
        }
        Ok(())
    }

    fn check_sample(&self, state: &[T], meta: &[T], cost: T) -> Result<(), CrkrError> {
        self.check_state(state)?;
        if meta.len() != self.dg {
            return Err(CrkrError::DimensionMismatch);
        }
        if !meta.iter().all(|v| v.is_finite()) || !cost.is_finite() {
            return Err(CrkrError::NotFinite);
        }
        if cost <= T::ZERO {
            return Err(CrkrError::NonPositiveCost);
        }
        if !self.factor_ok {
            return Err(CrkrError::NotPositiveDefinite);
        }
        Ok(())
    }

    /// Append without eviction (`Err(Full)` when full). O(n²): one forward solve. On any error
    /// the learner is unchanged.
    pub fn push(&mut self, state: &[T], meta: &[T], cost: T) -> Result<(), CrkrError> {
        self.check_sample(state, meta, cost)?;
        if self.len == self.cap {
            return Err(CrkrError::Full);
        }
        self.solve_at(state)?;
        self.push_unchecked(state, meta, cost)
    }

    /// Makes scratch `s3[..len]` hold y = L⁻¹k(state) for the current factor: the memo of the last
    /// `predict` if it was at this state (same bits), else kernel vector + forward solve.
    fn solve_at(&mut self, state: &[T]) -> Result<(), CrkrError> {
        let n = self.len;
        if self
            .memo
            .is_some_and(|m| m.iter().zip(state).all(|(a, b)| a == b))
        {
            return Ok(());
        }
        self.memo = None;
        let h = self.config.bandwidths.get(..self.ds);
        let p = split(self.storage.as_mut(), &self.lay)?;
        let h = h.ok_or(CrkrError::StorageTooSmall)?;
        let y = kernel_into(p.states, p.s3, h, n, state)?;
        cholesky::forward_solve(p.l, y, None)?;
        self.memo = Some(memo_of(state));
        Ok(())
    }

    /// `push` after validation and with room, with `s3[..len]` = L⁻¹k(state) (see
    /// [`Crkr::solve_at`]; after an internal removal, the carried solution).
    fn push_unchecked(&mut self, state: &[T], meta: &[T], cost: T) -> Result<(), CrkrError> {
        let (n, ds, dg) = (self.len, self.ds, self.dg);
        let lambda = self.config.lambda;
        let prior = self.config.prior_mean;
        self.memo = None;
        let p = split(self.storage.as_mut(), &self.lay)?;
        let y = p.s3.get(..n).ok_or(CrkrError::StorageTooSmall)?;
        let mut g = [T::ZERO; MAX_META_DIM];
        let prior = prior.unwrap_or([T::ZERO; MAX_META_DIM]);
        for ((o, &v), &pm) in g.iter_mut().zip(meta).zip(&prior) {
            *o = v - pm;
        }
        // Every slot of the new sample is looked up before anything is written.
        let e = CrkrError::StorageTooSmall;
        let now = get_u32(p.clock, 0).ok_or(e)?;
        let slots = (
            p.states.get_mut(n * ds..(n + 1) * ds).ok_or(e)?,
            p.metas.get_mut(n * dg..(n + 1) * dg).ok_or(e)?,
            p.costs.get_mut(n).ok_or(e)?,
        );
        let diag = kernel::self_similarity::<T>() + lambda * cost;
        cholesky::append(p.l, p.b, dg, y, diag, g.get(..dg).ok_or(e)?)?;
        slots.0.iter_mut().zip(state).for_each(|(o, &v)| *o = v);
        slots.1.iter_mut().zip(meta).for_each(|(o, &v)| *o = v);
        *slots.2 = cost;
        put_u32(p.stamps, n * U32_WORDS, now)?;
        self.len = n + 1;
        Ok(())
    }

    /// Remove sample `i` (insertion order kept; later samples shift down). O((n − i)²): a
    /// rank-one update of the trailing block; cannot lose definiteness.
    pub fn remove(&mut self, i: usize) -> Result<(), CrkrError> {
        if i >= self.len {
            return Err(CrkrError::IndexOutOfRange);
        }
        if !self.factor_ok {
            return Err(CrkrError::NotPositiveDefinite);
        }
        self.memo = None;
        self.remove_at(i, false)
    }

    /// Removes sample `i < len` from the factor and the sample arrays; with `carry`, scratch
    /// `s3[..len]` (y = L⁻¹k of a pending sample) is carried through the rotations.
    fn remove_at(&mut self, i: usize, carry: bool) -> Result<(), CrkrError> {
        let (n, ds, dg) = (self.len, self.ds, self.dg);
        let p = split(self.storage.as_mut(), &self.lay)?;
        let y = if carry {
            Some(p.s3.get_mut(..n).ok_or(CrkrError::StorageTooSmall)?)
        } else {
            None
        };
        // The factor is updated first: a failure there (only a layout bug can fail) leaves
        // `len` as it was, and the learner refuses further work through `factor_ok`.
        self.factor_ok = false;
        cholesky::remove(p.l, p.b, dg, n, i, p.s1, p.s2, y)?;
        shift_down(p.states, (i + 1) * ds, n * ds, i * ds)?;
        shift_down(p.metas, (i + 1) * dg, n * dg, i * dg)?;
        shift_down(p.costs, i + 1, n, i)?;
        shift_down(p.stamps, (i + 1) * U32_WORDS, n * U32_WORDS, i * U32_WORDS)?;
        self.factor_ok = true;
        self.len = n - 1;
        Ok(())
    }

    /// Which sample the eviction policy would drop for a new sample (`state`, `cost`) if the
    /// buffer were full, and whether it would accept the new one. Does not change the samples
    /// (uses scratch, hence `&mut`). Errors: as `insert`'s validation; `IndexOutOfRange` when
    /// the buffer is empty.
    pub fn eviction_choice(&mut self, state: &[T], cost: T) -> Result<EvictionChoice, CrkrError> {
        self.check_state(state)?;
        if !cost.is_finite() {
            return Err(CrkrError::NotFinite);
        }
        if cost <= T::ZERO {
            return Err(CrkrError::NonPositiveCost);
        }
        if self.len == 0 {
            return Err(CrkrError::IndexOutOfRange);
        }
        let (n, ds) = (self.len, self.ds);
        let policy = self.config.eviction;
        let e = CrkrError::StorageTooSmall;
        let h = self.config.bandwidths.get(..ds).ok_or(e)?;
        let p = split(self.storage.as_mut(), &self.lay)?;
        let view = eviction::View {
            states: p.states.get(..n * ds).ok_or(e)?,
            costs: p.costs.get(..n).ok_or(e)?,
            ds,
            h,
        };
        eviction::choose(policy, &view, state, cost, p.s2).ok_or(e)
    }

    /// Append, or when full apply the eviction policy. This is what Algorithm 1 calls. Counts
    /// evictions and rejections. On error the learner is unchanged, except that a replacement
    /// whose append then fails numerically (`NotPositiveDefinite`/`NotFinite`) has already
    /// removed the evicted sample; that removal is counted as an eviction.
    pub fn insert(&mut self, state: &[T], meta: &[T], cost: T) -> Result<Insertion, CrkrError> {
        self.check_sample(state, meta, cost)?;
        if self.len < self.cap {
            self.solve_at(state)?;
            self.push_unchecked(state, meta, cost)?;
            return Ok(Insertion::Appended);
        }
        let choice = self.eviction_choice(state, cost)?;
        if !choice.accept {
            self.rejections += 1;
            return Ok(Insertion::Rejected);
        }
        // y = L⁻¹k(s) before the removal (the memo of a `predict` at s, or solved now), carried
        // through the rotations of the removal: the append then needs no forward solve.
        self.solve_at(state)?;
        self.memo = None;
        self.remove_at(choice.index, true)?;
        self.evictions += 1;
        self.push_unchecked(state, meta, cost)?;
        Ok(Insertion::Replaced {
            evicted: choice.index,
        })
    }

    /// One observation of Algorithm 1's loop, with the forgetting window (see the module docs,
    /// "Forgetting window"): advances [`Crkr::clock`] by one, removes the samples older than
    /// [`Config::max_age`] (oldest first, keeping at least one), then, if `sample` =
    /// `Some((state, meta, cost))`, [`Crkr::insert`]s it stamped with the new clock. `None` is an
    /// observation the caller's acceptance rule does not offer to the buffer: it still counts.
    ///
    /// Errors: an offered sample is validated first (as `insert`), and a factor made invalid by
    /// a failed refactorization gives `NotPositiveDefinite`; then nothing changed. After the
    /// clock advanced, only the insertion can fail (numerically, as `insert` says); the clock and
    /// the removals stay.
    pub fn observe(&mut self, sample: Option<(&[T], &[T], T)>) -> Result<Observed, CrkrError> {
        if let Some((s, g, c)) = sample {
            self.check_sample(s, g, c)?;
        } else if !self.factor_ok {
            return Err(CrkrError::NotPositiveDefinite);
        }
        let now = self.clock().wrapping_add(1);
        self.set_clock(now)?;
        let mut forgotten = 0;
        if let Some(age) = self.config.max_age {
            let old = |me: &Self| me.birth(0).is_some_and(|b| now.wrapping_sub(b) > age);
            while self.len > 1 && old(self) {
                self.remove(0)?;
                forgotten += 1;
            }
            if old(self) {
                // The lone survivor: keep it exactly expired so that no age held exceeds age + 1.
                let o = self.lay.stamps;
                let born = now.wrapping_sub(age).wrapping_sub(1);
                put_u32(self.storage.as_mut(), o, born)?;
            }
        }
        let insertion = match sample {
            Some((s, g, c)) => Some(self.insert(s, g, c)?),
            None => None,
        };
        Ok(Observed {
            forgotten,
            insertion,
        })
    }

    /// Drops all samples (counters kept) and makes the factor valid again.
    pub fn clear(&mut self) {
        self.len = 0;
        self.memo = None;
        self.factor_ok = true;
    }

    /// Full recompute of the factor from the samples (tests, bench baseline, recovery). O(n³/6).
    /// On failure the factor is marked invalid (see [`CrkrError::NotPositiveDefinite`]).
    pub fn refactorize(&mut self) -> Result<(), CrkrError> {
        self.memo = None;
        let (n, ds, dg) = (self.len, self.ds, self.dg);
        const E: CrkrError = CrkrError::StorageTooSmall;
        let h = self.config.bandwidths.get(..ds).ok_or(E)?;
        let lambda = self.config.lambda;
        let prior = self.config.prior_mean;
        let p = split(self.storage.as_mut(), &self.lay)?;
        let (states, metas, costs) = (&*p.states, &*p.metas, &*p.costs);
        let state = |r: usize| states.get(r * ds..(r + 1) * ds).ok_or(E);
        let r = cholesky::factorize(
            p.l,
            p.b,
            dg,
            n,
            |r, t| Ok(kernel::gaussian(state(r)?, state(t)?, h)),
            |r| Ok(kernel::self_similarity::<T>() + lambda * *costs.get(r).ok_or(E)?),
            |r, g| {
                let m = metas.get(r * dg..r * dg + dg).ok_or(E)?;
                for (t, (o, &v)) in g.iter_mut().zip(m).enumerate() {
                    let pm = match &prior {
                        Some(pm) => *pm.get(t).ok_or(E)?,
                        None => T::ZERO,
                    };
                    *o = v - pm;
                }
                Ok(())
            },
        );
        self.factor_ok = r.is_ok();
        r
    }

    /// Number of samples dropped by `insert`'s eviction policy so far.
    pub fn evictions(&self) -> u64 {
        self.evictions
    }
    /// Number of new samples `insert` rejected so far.
    pub fn rejections(&self) -> u64 {
        self.rejections
    }

    /// Whole learner state for snapshots: the first [`storage_len`]`(dims)` words (samples,
    /// factor, B, the window's birth stamps and clock; scratch included, it does not matter).
    /// With the same config, capacity, dims and `len`, [`Crkr::from_raw`] restores
    /// bit-identical predictions and the same forgetting. The eviction/rejection counters are
    /// not part of it.
    pub fn raw_storage(&self) -> &[T] {
        let st = self.storage.as_ref();
        // `new`/`from_raw` checked that the storage holds `lay.end` words: never the fallback.
        st.get(..self.lay.end).unwrap_or(st)
    }

    /// Rebuilds a learner of `dims` from storage holding a `raw_storage` image with `len`
    /// samples; on error the storage is handed back. Validates dimensions, config, finiteness of the used parts, costs > 0, a positive
    /// factor diagonal, and that the clock and the used stamps are words [`Crkr::observe`]
    /// writes (`BadConfig` otherwise); it does not re-check that L matches the samples
    /// (`refactorize` does).
    pub fn from_raw(
        storage: S,
        dims: Dims,
        len: usize,
        config: Config<T>,
    ) -> Result<Self, (CrkrError, S)> {
        let mut me = Self::over(storage, dims, config)?;
        match me.check_raw(len) {
            Ok(()) => {
                me.len = len;
                Ok(me)
            }
            Err(e) => Err((e, me.storage)),
        }
    }

    /// The checks of [`Crkr::from_raw`] on an image of `len` samples.
    fn check_raw(&mut self, len: usize) -> Result<(), CrkrError> {
        if len > self.cap {
            return Err(CrkrError::IndexOutOfRange);
        }
        let (ds, dg) = (self.ds, self.dg);
        let p = split(self.storage.as_mut(), &self.lay)?;
        let e = CrkrError::StorageTooSmall;
        let fin = |s: Option<&[T]>| s.map(|s| s.iter().all(|v| v.is_finite())).ok_or(e);
        let costs = p.costs.get(..len);
        if !fin(p.l.get(..cholesky::row_start(len)))?
            || !fin(p.b.get(..len * dg))?
            || !fin(p.states.get(..len * ds))?
            || !fin(p.metas.get(..len * dg))?
            || !fin(costs)?
        {
            return Err(CrkrError::NotFinite);
        }
        if !costs.ok_or(e)?.iter().all(|&c| c > T::ZERO) {
            return Err(CrkrError::NonPositiveCost);
        }
        if !(0..len).all(|r| {
            p.l.get(cholesky::row_start(r) + r)
                .is_some_and(|&d| d > T::ZERO)
        }) {
            return Err(CrkrError::NotPositiveDefinite);
        }
        if !p
            .stamps
            .get(..len * U32_WORDS)
            .ok_or(e)?
            .iter()
            .chain(p.clock.iter())
            .all(|&v| is_u16_word(v))
        {
            return Err(CrkrError::BadConfig);
        }
        Ok(())
    }

    /// Gives the storage back.
    pub fn into_storage(self) -> S {
        self.storage
    }
}
