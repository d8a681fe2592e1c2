//! A seeded, portable random source: xoshiro256++ and a Gaussian sampler.
//!
//! The generator is xoshiro256++ (Blackman and Vigna), seeded by SplitMix64 exactly as
//! `rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64` does; a test checks the stream bit for bit
//! against `rand_xoshiro`. It is written out here (ten lines) rather than used from that crate
//! because a learner's snapshot must contain the generator's state, which `rand_xoshiro` keeps
//! private, and its `serde` feature pulls `std` into the core.
//!
//! Gaussian deviates come from the Box–Muller transform, at the precision asked for:
//! - `f64` ([`Rng::gaussian_f64`], `gaussian::<f64>`): in f64 with `libm` (53-bit uniforms);
//! - `f32` ([`Rng::gaussian_f32`], `gaussian::<f32>`): in f32 throughout, because the board's
//!   FPU is single precision and f64 is software there (the f64 path cost ~6.3 k instructions
//!   per draw on the Cortex-M4F, the f32 path a few hundred). 24-bit uniforms, `libm::logf`
//!   (pure f32), the correctly rounded square root, and `cos(2πu)` by exact quadrant/octant
//!   reduction of the integer `u` and a short polynomial. Only IEEE f32 `+ − × ÷` and `sqrt`
//!   in a fixed order (Rust never contracts to FMA), so the f32 stream is bit-identical on the
//!   host and on the board.
//!
//! ```
//! use metaprim_core::Rng;
//!
//! let (mut a, mut b) = (Rng::new(42), Rng::new(42));
//! let x: f32 = a.gaussian(); // N(0, 1)
//! assert_eq!(x.to_bits(), b.gaussian::<f32>().to_bits()); // same seed, same bits
//! let u = a.uniform(-1.0f64, 1.0);
//! assert!((-1.0..1.0).contains(&u));
//! let saved = a.clone(); // the whole state: a snapshot continues the stream
//! assert_eq!(a.next_u64(), saved.clone().next_u64());
//! ```
//!
//! Each call consumes exactly two 64-bit words (no cached second deviate), at either precision,
//! which keeps the stream position a simple function of the number of draws.

use crate::Real;

/// Seeded random number generator used by the learners and the simulations.
///
/// It is `serde`-serialisable (its whole 256-bit state), so a learner's snapshot includes the
/// stream position and a restored learner continues with the same numbers.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Rng {
    s: [u64; 4],
}

impl Rng {
    /// A generator seeded from one `u64` (SplitMix64 expansion, as `SeedableRng::seed_from_u64`).
    pub fn new(seed: u64) -> Self {
        let mut z = seed;
        let mut s = [0u64; 4];
        for w in &mut s {
            z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut x = z;
            x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            *w = x ^ (x >> 31);
        }
        Self { s }
    }

    /// A uniformly distributed `u64`.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let out = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        out
    }

    /// A uniform deviate in `[0, 1)` with 53 random bits.
    pub fn uniform_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A uniform deviate in `[lo, hi)`.
    pub fn uniform<T: Real>(&mut self, lo: T, hi: T) -> T {
        let u = self.uniform_f64();
        T::from_f64(lo.to_f64() + (hi.to_f64() - lo.to_f64()) * u)
    }

    /// A uniform index in `0..n` (`n > 0`; returns 0 for `n == 0`).
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            return 0;
        }
        ((self.uniform_f64() * n as f64) as usize).min(n - 1)
    }

    /// A standard normal deviate N(0, 1) (Box–Muller), computed in `T`'s own precision:
    /// [`Rng::gaussian_f32`] for `f32`, [`Rng::gaussian_f64`] for `f64`.
    pub fn gaussian<T: Real>(&mut self) -> T {
        // `Real` is implemented for f32 and f64 only; the branch is resolved at compile time and
        // the f32 -> f64 -> f32 round trip is exact.
        if core::mem::size_of::<T>() == core::mem::size_of::<f32>() {
            T::from_f64(f64::from(self.gaussian_f32()))
        } else {
            T::from_f64(self.gaussian_f64())
        }
    }

    /// A standard normal deviate N(0, 1) computed in `f32` (see the module docs):
    /// `sqrt(−2 ln u1) cos(2π u2)` with u1 in (0, 1] and u2 in [0, 1), 24 bits each. Its
    /// magnitude is at most `sqrt(48 ln 2) ≈ 5.77` (the smallest u1 is 2⁻²⁴).
    pub fn gaussian_f32(&mut self) -> f32 {
        const SCALE: f32 = 1.0 / (1u32 << 24) as f32;
        let a = (self.next_u64() >> 40) as u32; // 24 bits
        let b = (self.next_u64() >> 40) as u32;
        // Exact, in (0, 1]; like the f64 path's `1 − u`, so both precisions draw nearly the same
        // deviate from the same words.
        let u1 = ((1u32 << 24) - a) as f32 * SCALE;
        #[cfg(not(feature = "fast-math"))]
        let r = Real::sqrt(-2.0 * libm::logf(u1));
        // micromath's ln and sqrt approximations (feature `fast-math`, off by default).
        #[cfg(feature = "fast-math")]
        let r = micromath::F32Ext::sqrt(-2.0 * micromath::F32Ext::ln(u1));
        r * cos_turns_24(b)
    }

    /// A standard normal deviate N(0, 1) as `f64`.
    pub fn gaussian_f64(&mut self) -> f64 {
        // u1 in (0, 1] so that ln(u1) is finite.
        let u1 = 1.0 - self.uniform_f64();
        let u2 = self.uniform_f64();
        libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(core::f64::consts::TAU * u2)
    }
}

/// `cos(2π b / 2²⁴)` for `b < 2²⁴`, in f32. The quadrant and octant come from the integer, so
/// the reduced angle `x = m · 2π/2²⁴` (`m ≤ 2²¹`, `x ≤ π/4`) has one rounding; then a degree-10
/// Taylor polynomial for cos or degree-9 for sin (truncation below 2·10⁻⁹ on [0, π/4]).
fn cos_turns_24(b: u32) -> f32 {
    const QUARTER: u32 = 1 << 22;
    const EIGHTH: u32 = 1 << 21;
    const STEP: f32 = (core::f64::consts::TAU / (1u64 << 24) as f64) as f32;
    let q = (b >> 22) & 3;
    let m = b & (QUARTER - 1);
    // θ = 2π m / 2²⁴ in [0, π/2); cos(2π b/2²⁴) = (cos θ, −sin θ, −cos θ, sin θ)[q].
    let want_cos = q & 1 == 0;
    let (k, use_cos) = if m <= EIGHTH {
        (m, want_cos)
    } else {
        // θ = π/2 − x': cos θ = sin x', sin θ = cos x'.
        (QUARTER - m, !want_cos)
    };
    let x = k as f32 * STEP;
    let x2 = x * x;
    let v = if use_cos {
        1.0 - x2
            * (0.5
                - x2 * (1.0 / 24.0
                    - x2 * (1.0 / 720.0 - x2 * (1.0 / 40_320.0 - x2 * (1.0 / 3_628_800.0)))))
    } else {
        x * (1.0
            - x2 * (1.0 / 6.0 - x2 * (1.0 / 120.0 - x2 * (1.0 / 5_040.0 - x2 * (1.0 / 362_880.0)))))
    };
    if q == 1 || q == 2 {
        -v
    } else {
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_stream_and_state_round_trip() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        for _ in 0..10 {
            assert_eq!(a.next_u64(), b.next_u64());
        }
        let mut c = a.clone();
        for _ in 0..10 {
            assert_eq!(a.gaussian_f64().to_bits(), c.gaussian_f64().to_bits());
        }
    }

    #[test]
    fn matches_rand_xoshiro() {
        use rand_core::{Rng as _, SeedableRng};
        for seed in [0u64, 1, 42, u64::MAX] {
            let mut ours = Rng::new(seed);
            let mut theirs = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
            for _ in 0..1000 {
                assert_eq!(ours.next_u64(), theirs.next_u64());
            }
        }
    }

    #[test]
    fn f64_stream_is_pinned_and_generic_dispatch_picks_the_precision() {
        // Values of the f64 Box–Muller before the f32 path existed: it must not change.
        let mut r = Rng::new(42);
        let pinned = [
            0xbfe8_9b97_5220_657e_u64,
            0xbfeb_ca4f_7dbd_8ae6,
            0xbff8_2cf4_1a90_fe1a,
            0xbfda_2848_0e07_fe7b,
        ];
        for p in pinned {
            assert_eq!(r.gaussian_f64().to_bits(), p);
        }
        let (mut a, mut b) = (Rng::new(9), Rng::new(9));
        for _ in 0..100 {
            assert_eq!(a.gaussian::<f64>().to_bits(), b.gaussian_f64().to_bits());
            assert_eq!(a.gaussian::<f32>().to_bits(), b.gaussian_f32().to_bits());
            assert_eq!(a, b, "both paths consume two words per draw");
        }
    }

    #[test]
    fn f32_stream_is_pinned() {
        // The board (Cortex-M4F) must draw exactly these: a change here breaks the host/board
        // equality of f32 learning runs.
        let mut r = Rng::new(42);
        let got: [u32; 4] = core::array::from_fn(|_| r.gaussian_f32().to_bits());
        assert_eq!(got, F32_PINNED, "{got:#010x?}");
    }

    const F32_PINNED: [u32; 4] = [0xbf44_dcb6, 0xbf5e_527c, 0xbfc1_67a0, 0xbed1_423e];

    #[test]
    fn f32_and_f64_deviates_nearly_agree() {
        let (mut a, mut b) = (Rng::new(5), Rng::new(5));
        let mut loose = 0;
        for _ in 0..20_000 {
            let (x, y) = (f64::from(a.gaussian_f32()), b.gaussian_f64());
            // 24 against 53 uniform bits: close, except where u1 is tiny (radius > ~4).
            assert!((x - y).abs() <= 1e-3 * (1.0 + y.abs()), "{x} vs {y}");
            if (x - y).abs() > 1e-5 * (1.0 + y.abs()) {
                loose += 1;
            }
        }
        assert!(loose <= 20, "{loose} of 20000 differ by more than 1e-5");
    }

    #[test]
    fn cos_turns_is_accurate() {
        let mut worst = 0.0f64;
        for b in (0..1u32 << 24)
            .step_by(251)
            .chain([0, 1 << 21, 1 << 22, 3 << 22, (1 << 24) - 1])
        {
            let exact = libm::cos(core::f64::consts::TAU * f64::from(b) / (1u64 << 24) as f64);
            worst = worst.max((f64::from(cos_turns_24(b)) - exact).abs());
        }
        assert!(worst < 2e-7, "worst error {worst}");
    }

    #[test]
    fn gaussian_f32_moments_and_range() {
        let mut r = Rng::new(3);
        let n = 200_000;
        let (mut s, mut s2, mut s4) = (0.0f64, 0.0, 0.0);
        for _ in 0..n {
            let g = f64::from(r.gaussian_f32());
            assert!(g.is_finite() && g.abs() <= 5.8);
            s += g;
            s2 += g * g;
            s4 += g * g * g * g;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.01, "var {var}");
        assert!((s4 / n as f64 - 3.0).abs() < 0.06, "fourth moment");
    }

    #[test]
    fn gaussian_moments() {
        let mut r = Rng::new(1);
        let n = 200_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let g = r.gaussian_f64();
            s += g;
            s2 += g * g;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.01, "var {var}");
    }
}
