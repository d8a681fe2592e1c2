//! `metaprim bench link`: the protocol's cost over a link, printed as JSON.
//!
//! - Round trips per second of a `Stats` request (a 3-byte request, a ~30-byte reply) and of a
//!   cannon-sized `Sample` (2-D state, 2-D meta-parameters, the host's random stream both ways).
//! - Bytes on the wire per learning episode of the cannon: one `Sample` and one `Report`, request
//!   and reply frames (COBS, CRC and delimiter included), measured by the client's counters over
//!   `--episodes` episodes of real CrKR learning (the buffer fills and evicts, so `Reported`
//!   replies carry the evicted index). Evaluation traffic (`Predict`) is reported separately.
//! - A streamed DMP rollout: bytes and frames per trajectory point (7 DoF, 25 bases).

use std::time::{Duration, Instant};

use clap::Args;
use metaprim_core::protocol::{
    endpoints::{self, Endpoint},
    DmpShape, Eviction, LearnerConfig, RequestBody, Response, Variance, Vector, MAX_BASES,
    MAX_DOFS,
};
use metaprim_core::Rng;

use metaprim_link::{self as link, Client, Transport, Via};
use metaprim_tasks::cannon::{self as cannon, Cannon};
use metaprim_tasks::Task;

/// `metaprim bench link` arguments.
#[derive(Args, Debug)]
pub struct BenchLinkArgs {
    /// `loopback`, `serial:PATH[@BAUD]`, `tcp:HOST:PORT`, `qemu` or `qemu:mps2-an386` / `qemu:netduinoplus2`
    #[arg(long, default_value = "loopback")]
    pub via: Via,
    /// Round trips timed per request kind.
    #[arg(long, default_value_t = 20_000)]
    pub count: u32,
    /// Learning episodes whose bytes are counted (buffer capacity 128: it fills and evicts).
    #[arg(long, default_value_t = 1000)]
    pub episodes: u32,
    /// Seed of the states and the learner's random stream.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Soak instead (issue 16): this many seconds of faulted traffic from `--clients` clients
    /// at once against one board (`--via tcp:...` to a `metaprim link serve`), sessions of
    /// `--episodes` episodes; see `bench_soak`.
    #[arg(long)]
    pub seconds: Option<u64>,
    /// Soak clients at once.
    #[arg(long, default_value_t = 4)]
    pub clients: u32,
    /// Soak: rate of frames damaged in each direction (as a study's --link-faults).
    #[arg(long, default_value_t = 0.1)]
    pub link_faults: f64,
    /// Soak: the server's process id, to report its resident memory (Linux /proc).
    #[arg(long)]
    pub server_pid: Option<u32>,
    /// Soak: attacker threads beside the clients (issue 24), each repeating `--attack` against
    /// a `link serve` from `--attack-from`; at most 8.
    #[arg(long, default_value_t = 0)]
    pub attackers: u32,
    /// Soak: the attack the attackers repeat.
    #[arg(long, value_enum, default_value = "mix")]
    pub attack: super::bench_soak::Attack,
    /// Soak: the loopback address the attackers connect from (the server's token delay is per
    /// peer address: from another address it falls on them, not on the clients).
    #[arg(long, default_value = "127.0.0.2")]
    pub attack_from: std::net::IpAddr,
    /// Soak: seconds between two samples of the server's resident memory (with --server-pid),
    /// 1 to 3600.
    #[arg(long, default_value_t = 1)]
    pub rss_every_s: u64,
    /// Soak: write the server's memory samples (`t_s,rss_kib`) to this CSV file.
    #[arg(long, value_name = "FILE.csv")]
    pub rss_csv: Option<std::path::PathBuf>,
    /// Soak: plot the server's memory samples and their fitted slope into this PNG file.
    #[arg(long, value_name = "FILE.png")]
    pub rss_png: Option<std::path::PathBuf>,
}

type BoardClient = Client<Box<dyn Transport>>;

pub(crate) fn v(x: &[f32]) -> Vector {
    Vector::from_slice(x).unwrap_or_default()
}

fn call(c: &mut BoardClient, body: RequestBody) -> Result<Response, String> {
    c.call(body).map_err(|e| e.to_string())
}

fn request<E: Endpoint>(c: &mut BoardClient, req: E) -> Result<E::Reply, String> {
    c.request(req).map_err(|e| e.to_string())
}

/// Times `count` calls of `body()`; returns calls per second.
fn rate(c: &mut BoardClient, count: u32, body: &dyn Fn() -> RequestBody) -> Result<f64, String> {
    let t0 = Instant::now();
    for _ in 0..count {
        call(c, body())?;
    }
    Ok(f64::from(count) / t0.elapsed().as_secs_f64())
}

pub(crate) fn cannon_config() -> LearnerConfig {
    let (_, g0, _) = cannon::initial_example();
    LearnerConfig {
        capacity: link::BOARD_CAPACITY as u16,
        bandwidths: v(&[0.3, 0.3]),
        lambda: 0.5,
        variance: Variance::Text,
        prior_mean: Some(v(&[g0[0] as f32, g0[1] as f32])),
        exploration_scale: v(&[1.0, 1.0]),
        eviction: Eviction::LocalWorst { k: 8 },
        max_age: None,
        widths: None,
    }
}

/// Runs `metaprim bench link`.
pub fn run(a: &BenchLinkArgs) -> Result<(), String> {
    if let Some(seconds) = a.seconds {
        return super::bench_soak::run(a, seconds);
    }
    use super::bench_soak::MAX_SOAK_EPISODES;
    for (flag, v, max) in [
        ("--count", a.count, super::link::MAX_CHECK_COUNT),
        ("--episodes", a.episodes, MAX_SOAK_EPISODES),
    ] {
        if !(1..=max).contains(&v) {
            return Err(format!(
                "--{} must be between 1 and {max}, got {v}",
                &flag[2..]
            ));
        }
    }
    let t = link::open(&a.via, link::BOARD_CAPACITY, 0)?;
    let mut c = Client::new(t, link::client_config(&a.via, Duration::from_millis(500)));
    let caps = c.hello().map_err(|e| format!("handshake failed: {e}"))?;
    call(&mut c, RequestBody::Reset)?;
    call(&mut c, RequestBody::Configure(cannon_config()))?;
    call(
        &mut c,
        RequestBody::LoadLimits {
            lo: v(&[-30.0, -30.0]),
            hi: v(&[30.0, 30.0]),
        },
    )?;
    let (s0, g0, c0) = cannon::initial_example();
    let f = |x: [f64; 2]| v(&[x[0] as f32, x[1] as f32]);
    call(
        &mut c,
        RequestBody::Report {
            state: f(s0),
            meta: f(g0),
            cost: c0 as f32,
        },
    )?;

    // Bytes per episode of real learning.
    let mut task = Cannon::new();
    let mut states = Rng::new(a.seed);
    let mut rng = Rng::new(a.seed ^ 0x5eed);
    let (mut sample_b, mut report_b, mut refused) = (0u64, 0u64, 0u32);
    let mut late_cost = 0.0;
    let mut early_cost = 0.0;
    for e in 0..a.episodes {
        let mut s = [0.0; 2];
        task.draw_state(&mut states, &mut s);
        let before = c.stats();
        let sampled = request(
            &mut c,
            endpoints::Sample {
                state: f(s),
                rng: Some(rng.clone()),
            },
        )?;
        let meta = sampled.meta;
        rng = sampled
            .rng
            .ok_or("the board did not return the random source")?;
        let mid = c.stats();
        let g = [f64::from(meta[0]), f64::from(meta[1])];
        let cost = task.run(&s, &g).map_err(|e| e.to_string())?.cost;
        if e < a.episodes / 5 {
            early_cost += cost;
        } else if e >= a.episodes - a.episodes / 5 {
            late_cost += cost;
        }
        match c.call(RequestBody::Report {
            state: f(s),
            meta,
            cost: cost as f32,
        }) {
            Ok(_) => {}
            Err(link::ClientError::Board(metaprim_core::protocol::WireError::Refused)) => {
                refused += 1
            }
            Err(e) => return Err(e.to_string()),
        }
        let after = c.stats();
        sample_b += mid.bytes_tx + mid.bytes_rx - before.bytes_tx - before.bytes_rx;
        report_b += after.bytes_tx + after.bytes_rx - mid.bytes_tx - mid.bytes_rx;
    }
    let n = f64::from(a.episodes);
    let stats = request(&mut c, endpoints::Stats)?;
    let before = c.stats();
    call(&mut c, RequestBody::Predict { state: f(s0) })?;
    let after = c.stats();
    let predict_b = after.bytes_tx + after.bytes_rx - before.bytes_tx - before.bytes_rx;

    // Round trips per second.
    let stats_rate = rate(&mut c, a.count, &|| RequestBody::Stats)?;
    let state = f(s0);
    let sample_rate = rate(&mut c, a.count, &|| RequestBody::Sample {
        state: state.clone(),
        rng: Some(Rng::new(7)),
    })?;

    // A streamed DMP rollout: 7 DoF, duration 1 s at 2 ms (501 points, start included).
    let mut cfg = cannon_config();
    cfg.prior_mean = None;
    cfg.exploration_scale = v(&[1.0]);
    call(&mut c, RequestBody::Configure(cfg))?;
    call(
        &mut c,
        RequestBody::LoadLimits {
            lo: v(&[0.1]),
            hi: v(&[5.0]),
        },
    )?;
    for dof in 0..MAX_DOFS as u8 {
        call(
            &mut c,
            RequestBody::LoadDmp(DmpShape {
                dof,
                weights: (0..MAX_BASES).map(|k| k as f32 * 0.1 - 1.2).collect(),
                start: 0.0,
                goal: 1.0,
            }),
        )?;
    }
    let before = c.stats();
    let t0 = Instant::now();
    let (steps, _) = request(
        &mut c,
        endpoints::RunDmp {
            meta: v(&[1.0]),
            dt_s: 0.002,
        },
    )?;
    let mut got = 0u32;
    let mut frames = 1u64;
    while got < steps {
        let (points, _) = request(&mut c, endpoints::StepDmp { step: got })?;
        if points.is_empty() {
            return Err(format!("the board streamed no point at step {got}"));
        }
        got += points.len() as u32;
        frames += 1;
    }
    let dmp_s = t0.elapsed().as_secs_f64();
    let after = c.stats();
    let dmp_b = after.bytes_tx + after.bytes_rx - before.bytes_tx - before.bytes_rx;

    let out = serde_json::json!({
        "bench": "link",
        "via": format!("{:?}", a.via),
        "board": {"version": caps.version, "capacity": caps.capacity},
        "round_trips_per_s": {"stats": stats_rate, "sample_cannon": sample_rate, "count": a.count},
        "episode_bytes": {
            "episodes": a.episodes,
            "sample_request_and_reply": sample_b as f64 / n,
            "report_request_and_reply": report_b as f64 / n,
            "total": (sample_b + report_b) as f64 / n,
            "refused_reports": refused,
            "evictions": stats.evictions,
            "early_mean_cost": early_cost / (n / 5.0).floor().max(1.0),
            "late_mean_cost": late_cost / (n / 5.0).floor().max(1.0),
        },
        "predict_bytes": predict_b,
        "dmp_stream": {
            "points": steps,
            "frames": frames,
            "bytes": dmp_b,
            "bytes_per_point": dmp_b as f64 / f64::from(steps),
            "points_per_s": f64::from(steps) / dmp_s,
        },
        "resends": c.stats().resends,
    });
    println!(
        "{}",
        serde_json::to_string_pretty(&out).map_err(|e| e.to_string())?
    );
    Ok(())
}
