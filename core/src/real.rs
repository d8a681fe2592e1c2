//! The scalar type of every numeric routine: [`Real`], implemented for `f32` (the board's
//! scalar: Cortex-M4F has a single-precision FPU only) and `f64` (the host's default).
//!
//! Transcendental functions come from `libm`, a pure-software implementation, so a given
//! sequence of operations gives bit-identical results on the host and on the board. That is what
//! lets an f32 learning run through the firmware equal the host's in-process f32 run.

//!
//! Write a routine once over `T: Real` and run it at either precision:
//!
//! ```
//! use metaprim_core::Real;
//!
//! /// The Gaussian kernel exp(−(a − b)²/(2h²)) at any precision.
//! fn kernel<T: Real>(a: T, b: T, h: T) -> T {
//!     let d = (a - b) / h;
//!     (-(d * d) / T::from_f64(2.0)).exp()
//! }
//! assert_eq!(kernel(1.0f64, 1.0, 0.5), 1.0);
//! assert!((kernel(0.0f32, 1.0, 1.0) - 0.606_530_6).abs() < 1e-6);
//! assert_eq!(<f32 as Real>::NAME, "f32");
//! ```

use core::fmt::{Debug, Display};
use core::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// A real scalar: `f32` or `f64`.
pub trait Real:
    Copy
    + Default
    + Debug
    + Display
    + PartialEq
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
    + Send
    + Sync
    + 'static
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// Machine epsilon.
    const EPSILON: Self;
    /// Largest finite value.
    const MAX: Self;
    /// Name of the type, as the protocol and the CLI print it (`"f32"`, `"f64"`).
    const NAME: &'static str;
    /// Converts from `f64` (rounding to nearest for `f32`).
    fn from_f64(v: f64) -> Self;
    /// Converts to `f64` (exact).
    fn to_f64(self) -> f64;
    /// Converts a count.
    fn from_usize(v: usize) -> Self {
        Self::from_f64(v as f64)
    }
    /// Square root (correctly rounded).
    fn sqrt(self) -> Self;
    /// e^x.
    fn exp(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// |x|.
    fn abs(self) -> Self;
    /// sin x.
    fn sin(self) -> Self;
    /// cos x.
    fn cos(self) -> Self;
    /// atan2(self, x).
    fn atan2(self, x: Self) -> Self;
    /// x^y.
    fn powf(self, y: Self) -> Self;
    /// sqrt(x² + y²) without undue overflow.
    fn hypot(self, y: Self) -> Self;
    /// e^x as the CrKR kernel evaluates it: [`Real::exp`], except for `f32` with the core's
    /// `fast-math` feature, where it is `micromath`'s approximation (a few ulp to ~1e-4 relative
    /// error; see BENCHMARKS.md, issue 14). Off by default: host/board bit-identity needs libm.
    #[inline(always)]
    fn kernel_exp(self) -> Self {
        self.exp()
    }
    /// Neither NaN nor infinite.
    fn is_finite(self) -> bool;
    /// Not a number.
    fn is_nan(self) -> bool;
    /// The larger of two values (NaN-ignoring, as `f64::max`).
    fn max(self, other: Self) -> Self;
    /// The smaller of two values (NaN-ignoring, as `f64::min`).
    fn min(self, other: Self) -> Self;
    /// `self` clamped to `[lo, hi]`; NaN stays NaN.
    fn clamp_to(self, lo: Self, hi: Self) -> Self {
        if self < lo {
            lo
        } else if self > hi {
            hi
        } else {
            self
        }
    }
}

macro_rules! impl_real {
    ($t:ty, $name:literal, $sqrt:path, $exp:path, $kexp:path, $ln:path, $sin:path, $cos:path, $atan2:path,
     $pow:path, $hypot:path, $fabs:path) => {
        impl Real for $t {
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            const EPSILON: Self = <$t>::EPSILON;
            const MAX: Self = <$t>::MAX;
            const NAME: &'static str = $name;
            #[inline(always)]
            fn from_f64(v: f64) -> Self {
                v as $t
            }
            #[inline(always)]
            fn to_f64(self) -> f64 {
                self as f64
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                $sqrt(self)
            }
            #[inline(always)]
            fn exp(self) -> Self {
                $exp(self)
            }
            #[inline(always)]
            fn kernel_exp(self) -> Self {
                $kexp(self)
            }
            #[inline(always)]
            fn ln(self) -> Self {
                $ln(self)
            }
            #[inline(always)]
            fn abs(self) -> Self {
                $fabs(self)
            }
            #[inline(always)]
            fn sin(self) -> Self {
                $sin(self)
            }
            #[inline(always)]
            fn cos(self) -> Self {
                $cos(self)
            }
            #[inline(always)]
            fn atan2(self, x: Self) -> Self {
                $atan2(self, x)
            }
            #[inline(always)]
            fn powf(self, y: Self) -> Self {
                $pow(self, y)
            }
            #[inline(always)]
            fn hypot(self, y: Self) -> Self {
                $hypot(self, y)
            }
            #[inline(always)]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
            #[inline(always)]
            fn is_nan(self) -> bool {
                <$t>::is_nan(self)
            }
            #[inline(always)]
            fn max(self, other: Self) -> Self {
                <$t>::max(self, other)
            }
            #[inline(always)]
            fn min(self, other: Self) -> Self {
                <$t>::min(self, other)
            }
        }
    };
}

/// `sqrtf` for `f32`: on an ARM hard-float target (Cortex-M4F: `thumbv7em-none-eabihf`) the FPU's
/// `vsqrt.f32` (14 cycles on a Cortex-M4F, against hundreds for libm's software `sqrtf`);
/// elsewhere libm. Both are correctly rounded (IEEE 754), so results are bit-identical for every
/// input except the payload of a NaN result.
#[inline(always)]
fn sqrt_f32(x: f32) -> f32 {
    #[cfg(all(target_arch = "arm", target_abi = "eabihf"))]
    {
        let mut bits = x.to_bits();
        // SAFETY: FPU instructions on s0, which is saved and restored on the stack (the `sreg`
        // operand class needs the `vfp2` feature, which a single-precision-only FPU lacks); the
        // eabihf ABI guarantees the FPU.
        unsafe {
            core::arch::asm!(
                "vpush {{s0}}",
                "vmov s0, {b}",
                "vsqrt.f32 s0, s0",
                "vmov {b}, s0",
                "vpop {{s0}}",
                b = inout(reg) bits,
                options(preserves_flags),
            );
        }
        f32::from_bits(bits)
    }
    #[cfg(not(all(target_arch = "arm", target_abi = "eabihf")))]
    {
        libm::sqrtf(x)
    }
}

/// The f32 kernel's e^x: libm's, or with the `fast-math` feature `micromath`'s approximation,
/// 0 below −87 (where e^x leaves the normal f32 range), so an overflowing distance still gives 0.
#[inline(always)]
fn kernel_expf(x: f32) -> f32 {
    #[cfg(feature = "fast-math")]
    {
        if x < -87.0 {
            0.0
        } else {
            micromath::F32Ext::exp(x)
        }
    }
    #[cfg(not(feature = "fast-math"))]
    {
        libm::expf(x)
    }
}

impl_real!(
    f32,
    "f32",
    sqrt_f32,
    libm::expf,
    kernel_expf,
    libm::logf,
    libm::sinf,
    libm::cosf,
    libm::atan2f,
    libm::powf,
    libm::hypotf,
    libm::fabsf
);
impl_real!(
    f64,
    "f64",
    libm::sqrt,
    libm::exp,
    libm::exp,
    libm::log,
    libm::sin,
    libm::cos,
    libm::atan2,
    libm::pow,
    libm::hypot,
    libm::fabs
);
