//! Algorithm 1 of Kober et al. (2012) on a toy task, with the core alone: a thrower must learn
//! the launch speed γ that lands a ball at a target distance s. Run it with
//! `cargo run -p metaprim-core --example algorithm1`.
//!
//! The task: a projectile at 45° lands at d = γ²/g, so the ideal speed is γ*(s) = √(g s). The
//! reward is R = exp(−(d − s)²) and CrKR's cost c = 1/R (paper sec. 2.3).

use metaprim_core::crkr::{storage_len, Config, Crkr, CrkrError, Dims};
use metaprim_core::Rng;

const G: f64 = 9.81;

fn landing(speed: f64) -> f64 {
    speed * speed / G
}

fn main() -> Result<(), CrkrError> {
    // One state (the target distance, 1..5 m) and one meta-parameter (the launch speed).
    let dims = Dims {
        capacity: 64,
        state_dim: 1,
        meta_dim: 1,
    };
    // Bandwidth 0.5 m, λ = 0.5; the demonstration's speed 5 m/s as the prior mean.
    let config = Config::new(&[0.5], 0.5)?.with_prior(&[5.0])?;
    let mut crkr =
        Crkr::new(vec![0.0f64; storage_len(dims)], dims, config).map_err(|(e, _storage)| e)?;
    let mut rng = Rng::new(7);
    let mut gamma = [0.0];
    for episode in 1..=300 {
        // Algorithm 1: observe the state, draw γ ~ N(γ̄(s), σ²(s)), execute, update.
        let s = [rng.uniform(1.0, 5.0)];
        crkr.sample(&s, &mut rng, &mut gamma)?;
        let miss = landing(gamma[0]) - s[0];
        let reward = (-miss * miss).exp().max(1e-9);
        crkr.observe(Some((&s, &gamma, 1.0 / reward)))?;
        if episode % 100 == 0 {
            let mut worst: f64 = 0.0;
            for k in 0..=8 {
                let t = 1.0 + 0.5 * f64::from(k);
                let mut mean = [0.0];
                crkr.predict(&[t], &mut mean)?;
                worst = worst.max((landing(mean[0]) - t).abs());
            }
            println!("episode {episode}: worst miss of the mean policy over 1..5 m = {worst:.3} m");
        }
    }
    Ok(())
}
