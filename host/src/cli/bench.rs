//! `metaprim bench ...`: speed measurements printed as JSON (never timed assertions in tests).
//!
//! `bench crkr` times Algorithm 1's episode at a full buffer (paper sec. 2.3): predict and sample
//! at a new random state, evict by the default policy, append the result. Every episode does a
//! removal + an append: the policy's choice is evicted, and when it would reject the sample its
//! named worst neighbour is evicted anyway, so the buffer stays full and the work per episode is
//! fixed. The incremental variant uses the core's O(n²) update; the refactor variant makes the
//! same buffer edit and then refactorizes K + λC from scratch (O(n³/6)), as a learner without an
//! incremental factor would (the edit's own O(n²) cost is included there too, ~1% of it).

use crate::cli::args::MAX_CAPACITY;
use clap::{Args, Subcommand, ValueEnum};
use metaprim_core::crkr::{storage_len, Config, Crkr, Dims};
use metaprim_core::{Real, Rng};
use std::hint::black_box;
use std::time::Instant;

/// `metaprim bench ...`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Which bench.
    #[command(subcommand)]
    pub command: BenchCommand,
}

/// The benches.
#[derive(Subcommand, Debug)]
pub enum BenchCommand {
    /// CrKR episode at a full buffer: incremental update vs full refactorization.
    Crkr(BenchCrkrArgs),
    /// DMP stepping at 1 kHz.
    Dmp(crate::cli::bench_dmp::BenchDmpArgs),
    /// The protocol over a link: round trips per second, bytes per episode, DMP streaming.
    Link(crate::cli::bench_link::BenchLinkArgs),
}

/// Scalar type of the CrKR bench.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Precision {
    /// Single precision (the board's).
    F32,
    /// Double precision (the host's default).
    F64,
}

/// Most episodes `bench crkr` times per mode (`--episodes`, `--refactor-episodes`): about a
/// minute at capacity 1024.
pub const MAX_BENCH_EPISODES: usize = 1_000_000;

/// `metaprim bench crkr` arguments.
#[derive(Args, Debug)]
pub struct BenchCrkrArgs {
    /// Buffer capacity N (the buffer is filled to N first), 2 ..= 4096 (the CLI's
    /// `MAX_CAPACITY`).
    #[arg(long, default_value_t = 1024)]
    pub capacity: usize,
    /// State dimension (1..=16).
    #[arg(long, default_value_t = 2)]
    pub state_dim: usize,
    /// Meta-parameter dimension (1..=16).
    #[arg(long, default_value_t = 2)]
    pub meta_dim: usize,
    /// Episodes timed with the incremental update, 1 to 1 000 000.
    #[arg(long, default_value_t = 200)]
    pub episodes: usize,
    /// Episodes timed with full refactorization, 1 to 1 000 000 (default: same as --episodes).
    #[arg(long)]
    pub refactor_episodes: Option<usize>,
    /// Seed of the states, samples and costs.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Scalar type.
    #[arg(long, value_enum, default_value_t = Precision::F64)]
    pub precision: Precision,
    /// Also measure memory bandwidth and report how many factor passes an episode costs.
    #[arg(long)]
    pub memory: bool,
}

/// Runs `metaprim bench ...`.
pub fn run(args: BenchArgs) -> Result<(), String> {
    match args.command {
        BenchCommand::Crkr(a) => match a.precision {
            Precision::F64 => bench_crkr::<f64>(&a),
            Precision::F32 => bench_crkr::<f32>(&a),
        },
        BenchCommand::Dmp(a) => crate::cli::bench_dmp::run(&a),
        BenchCommand::Link(a) => crate::cli::bench_link::run(&a),
    }
}

type Learner<T> = Crkr<T, Vec<T>>;

/// A synthetic task: the best meta-parameters are sin(3 s_0 + t), the cost grows with the miss.
fn cost_of<T: Real>(s: &[T], g: &[T]) -> T {
    let mut e = 0.0;
    for (t, &gt) in g.iter().enumerate() {
        let target = (3.0 * s[0].to_f64() + t as f64).sin();
        e += (gt.to_f64() - target).powi(2);
    }
    T::from_f64(0.05 + e.min(10.0))
}

fn random_state<T: Real>(rng: &mut Rng, ds: usize) -> [T; 16] {
    let mut s = [T::ZERO; 16];
    for v in s.iter_mut().take(ds) {
        *v = rng.uniform(T::ZERO, T::ONE);
    }
    s
}

/// One episode at a full buffer; `refactor` adds the full refactorization.
fn episode<T: Real>(c: &mut Learner<T>, rng: &mut Rng, refactor: bool) -> Result<T, String> {
    let (ds, dg) = (c.state_dim(), c.meta_dim());
    let s = random_state::<T>(rng, ds);
    let mut g = [T::ZERO; 16];
    let var = c
        .sample(&s[..ds], rng, &mut g[..dg])
        .map_err(|e| e.to_string())?;
    let cost = cost_of(&s[..ds], &g[..dg]);
    let choice = c
        .eviction_choice(&s[..ds], cost)
        .map_err(|e| e.to_string())?;
    c.remove(choice.index).map_err(|e| e.to_string())?;
    c.push(&s[..ds], &g[..dg], cost)
        .map_err(|e| e.to_string())?;
    if refactor {
        c.refactorize().map_err(|e| e.to_string())?;
    }
    Ok(var)
}

fn time_episodes<T: Real>(
    c: &mut Learner<T>,
    seed: u64,
    n: usize,
    refactor: bool,
) -> Result<f64, String> {
    let mut rng = Rng::new(seed);
    // Warm-up (page faults, caches), not timed.
    for _ in 0..n.min(3) {
        black_box(episode(c, &mut rng, refactor)?);
    }
    let t0 = Instant::now();
    for _ in 0..n {
        black_box(episode(c, &mut rng, refactor)?);
    }
    Ok(t0.elapsed().as_nanos() as f64 / n.max(1) as f64)
}

/// Best-of-5 streaming read bandwidth (bytes/s) over a buffer of `bytes` (summed as f64).
fn read_bandwidth(bytes: usize) -> f64 {
    let n = (bytes / 8).max(1024);
    let v: Vec<f64> = (0..n).map(|i| i as f64 * 1e-9).collect();
    let reps = (256 * 1024 * 1024 / (8 * n)).max(1);
    let mut best = f64::MAX;
    for _ in 0..5 {
        let t0 = Instant::now();
        for _ in 0..reps {
            let mut acc = [0.0f64; 8];
            for ch in black_box(&v).chunks_exact(8) {
                for t in 0..8 {
                    acc[t] += ch[t];
                }
            }
            black_box(acc);
        }
        best = best.min(t0.elapsed().as_secs_f64() / reps as f64);
    }
    (8 * n) as f64 / best
}

/// Best-of-5 memcpy bandwidth (bytes copied per second) of a 64 MiB buffer (DRAM, not cache).
fn copy_bandwidth() -> f64 {
    let n = 64 << 20;
    let src = vec![1u8; n];
    let mut dst = vec![0u8; n];
    let mut best = f64::MAX;
    for _ in 0..5 {
        let t0 = Instant::now();
        dst.copy_from_slice(black_box(&src));
        black_box(&mut dst);
        best = best.min(t0.elapsed().as_secs_f64());
    }
    n as f64 / best
}

fn bench_crkr<T: Real>(a: &BenchCrkrArgs) -> Result<(), String> {
    let (n, ds, dg) = (a.capacity, a.state_dim, a.meta_dim);
    // Checked before the buffer is allocated: the packed factor grows as n²/2.
    if !(2..=MAX_CAPACITY).contains(&n) {
        return Err(format!(
            "bench crkr: --capacity must be between 2 and {MAX_CAPACITY}, got {n}"
        ));
    }
    for (flag, v) in [
        ("--episodes", a.episodes),
        ("--refactor-episodes", a.refactor_episodes.unwrap_or(1)),
    ] {
        if !(1..=MAX_BENCH_EPISODES).contains(&v) {
            return Err(format!(
                "bench crkr: {flag} must be between 1 and {MAX_BENCH_EPISODES}, got {v}"
            ));
        }
    }
    if ds == 0 || ds > 16 || dg == 0 || dg > 16 {
        return Err("bench crkr: --state-dim and --meta-dim must be 1..=16".into());
    }
    let h = vec![T::from_f64(0.2); ds];
    let cfg = Config::new(&h, T::from_f64(0.5)).map_err(|e| e.to_string())?;
    let dims = Dims {
        capacity: n,
        state_dim: ds,
        meta_dim: dg,
    };
    let mut inc =
        Crkr::new(vec![T::ZERO; storage_len(dims)], dims, cfg).map_err(|(e, _)| e.to_string())?;
    let mut rng = Rng::new(a.seed ^ 0x5eed);
    while !inc.is_full() {
        let s = random_state::<T>(&mut rng, ds);
        let mut g = [T::ZERO; 16];
        inc.sample(&s[..ds], &mut rng, &mut g[..dg])
            .map_err(|e| e.to_string())?;
        let cost = cost_of(&s[..ds], &g[..dg]);
        inc.push(&s[..ds], &g[..dg], cost)
            .map_err(|e| e.to_string())?;
    }
    let mut refa =
        Crkr::from_raw(inc.raw_storage().to_vec(), dims, n, cfg).map_err(|(e, _)| e.to_string())?;
    let x = time_episodes(&mut inc, a.seed, a.episodes, false)?;
    let y = time_episodes(
        &mut refa,
        a.seed,
        a.refactor_episodes.unwrap_or(a.episodes),
        true,
    )?;
    let mut out = serde_json::json!({
        "capacity": n,
        "incremental_ns_per_episode": x,
        "refactor_ns_per_episode": y,
        "ratio": y / x,
    });
    if a.memory {
        let factor_bytes = n * (n + 1) / 2 * core::mem::size_of::<T>();
        let read_cache = read_bandwidth(factor_bytes);
        let read_dram = read_bandwidth(256 << 20);
        let copy = copy_bandwidth();
        let pass_ns = factor_bytes as f64 / read_cache * 1e9;
        let o = out.as_object_mut().ok_or("json")?;
        o.insert("precision".into(), T::NAME.into());
        o.insert("factor_bytes".into(), factor_bytes.into());
        o.insert(
            "read_gb_per_s_factor_sized".into(),
            (read_cache / 1e9).into(),
        );
        o.insert("read_gb_per_s_256mib".into(), (read_dram / 1e9).into());
        o.insert("memcpy_gb_per_s_64mib".into(), (copy / 1e9).into());
        o.insert("one_factor_read_ns".into(), pass_ns.into());
        o.insert("episode_in_factor_reads".into(), (x / pass_ns).into());
    }
    println!("{out}");
    Ok(())
}
