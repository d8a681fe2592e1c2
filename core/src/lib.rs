//! # metaprim-core
//!
//! The `#![no_std]`, allocation-free heart of metaprim: what a robot controller board links to
//! adapt a learned movement to a new situation by learning its *meta-parameters* with
//! Cost-regularized Kernel Regression (CrKR), after Kober, Wilhelm, Oztop and Peters (2012),
//! *Reinforcement Learning to Adjust Parametrized Motor Primitives to New Situations*.
//!
//! Layers, bottom up:
//! - [`real`]: the scalar trait ([`Real`]) every numeric routine is generic over; `f32` on the
//!   board (Cortex-M4F), `f64` on a PC.
//! - [`rng`]: a seeded, portable random source and Gaussian sampler (same seed, same numbers on
//!   every target).
//! - [`dmp`]: discrete dynamical movement primitives (paper eq. 1-4 and Appendix A): phase,
//!   forcing term, transformation system, imitation fitting, meta-parameters, integration.
//! - [`protocol`]: the wire protocol between host and board (messages, COBS+CRC framing).
//! - [`crkr`]: Cost-regularized Kernel Regression (paper section 2.3, Algorithm 1): a bounded
//!   sample buffer with explicit eviction and an incrementally updated Cholesky factor.
//! - [`strategy`]: the strategy level of the ball-throwing game (paper sec. 3.4.2): transition
//!   probabilities from the behaviour level's CrKR policies (a Gauss–Hermite integral) and exact
//!   policy iteration on the game's score MDP.
//!
//! - `linalg` (feature `nalgebra`): nalgebra's `SVector`/`SMatrix` at the API boundary.
//!
//! Features (all off by default): `nalgebra` (above); `fast-math`, micromath's approximations
//! of exp, ln and sqrt in the CrKR kernel and the f32 Gaussian sampler (measured in BENCHMARKS.md,
//! issue 14; it gives up host/board bit-identity with libm).
//!
//! Nothing here allocates; memory is fixed by const generics or by storage the caller provides.
#![no_std]
#![deny(missing_docs)]

pub mod crkr;
pub mod dmp;
#[cfg(feature = "nalgebra")]
pub mod linalg;
pub mod protocol;
pub mod real;
pub mod rng;
pub mod strategy;

pub use real::Real;
pub use rng::Rng;

/// Exercised by the no-std guard binary (`guard/main.rs`) so the linker must resolve every
/// dependency the core's main paths use. Not part of the API.
#[doc(hidden)]
pub fn guard_entry(seed: u32) -> u32 {
    let mut rng = Rng::new(u64::from(seed));
    let g: f32 = rng.gaussian();
    let mut frame = [0u8; protocol::MAX_FRAME];
    let hello = protocol::Request {
        seq: seed,
        body: protocol::RequestBody::Hello {
            version: protocol::VERSION,
            token: None,
        },
    };
    let n = protocol::encode(&hello, &mut frame).unwrap_or(0) as u32;
    g.to_bits() ^ (rng.next_u64() as u32) ^ n ^ guard_crkr(&mut rng) ^ guard_dmp(g)
}

/// The CrKR path for the guard: a small `Crkr<f32, [f32; N]>` on the stack, insert (with
/// eviction), remove, sample, refactorize.
fn guard_crkr(rng: &mut Rng) -> u32 {
    use crkr::{storage_len, Config, Crkr, Dims};
    const CAP: usize = 8;
    const DIMS: Dims = Dims {
        capacity: CAP,
        state_dim: 2,
        meta_dim: 2,
    };
    let Ok(cfg) = Config::new(&[0.5f32, 0.5], 0.5) else {
        return 1;
    };
    let Ok(mut c) = Crkr::new([0.0f32; storage_len(DIMS)], DIMS, cfg) else {
        return 2;
    };
    let mut acc = 0u32;
    let mut out = [0.0f32; 2];
    for _ in 0..2 * CAP {
        let s = [rng.uniform(-1.0f32, 1.0), rng.uniform(-1.0f32, 1.0)];
        if c.sample(&s, rng, &mut out).is_err() {
            return 3;
        }
        let cost = 0.1 + out[0] * out[0];
        if c.insert(&s, &out, cost).is_err() {
            return 4;
        }
    }
    if c.remove(0).is_err() || c.refactorize().is_err() {
        return 5;
    }
    if let Ok(v) = c.predict(&[0.0, 0.0], &mut out) {
        acc ^= v.to_bits() ^ out[1].to_bits();
    }
    acc
}

/// Fits, starts and steps a small DMP (both integrators, a mid-run goal and duration change) so
/// the guard links the DMP paths.
fn guard_dmp(x: f32) -> u32 {
    use dmp::{DmpConfig, Fitter, Formulation, Integrator};
    let Ok(mut fit) = Fitter::<f32, 2, 5>::new(DmpConfig::new(Formulation::MovingGoal), 0.1) else {
        return 0;
    };
    for i in 0..=100u8 {
        let s = f32::from(i) / 100.0;
        let q = [x * s, s * s];
        let _ = fit.feed(s * 0.1, &q, &[x * 10.0, 20.0 * s], &[0.0, 200.0]);
    }
    let Ok((dmp, meta)) = fit.finish() else {
        return 1;
    };
    let Ok(mut st) = dmp.begin(&meta) else {
        return 2;
    };
    let _ = dmp.step(&mut st, 1e-3, Integrator::Euler);
    let _ = dmp.set_goal(&mut st, &[x, 2.0]);
    let _ = dmp.set_duration(&mut st, 0.2);
    let _ = dmp.step(&mut st, 1e-3, Integrator::Rk4);
    st.position()[0].to_bits() ^ st.acceleration()[1].to_bits()
}
