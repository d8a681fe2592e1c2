//! `metaprim link`: talk to a board over a link.
//! - `check --via ...`: handshake, capabilities, round-trip latency.
//! - `serve --listen HOST:PORT`: a simulated board (the firmware handler) on a TCP port, for
//!   trying `--via tcp:...` without hardware: one session at a time (others get "busy"), idle
//!   and write timeouts, and a shared token (`--token` or `METAPRIM_TOKEN`) without which only
//!   loopback addresses are served ([`metaprim_link::serve`](mod@metaprim_link::serve)).

use std::io::Write as _;
use std::net::TcpListener;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use clap::{Args, Subcommand};
use metaprim_core::protocol::{endpoints, Token};
use metaprim_firmware::Handler;

use metaprim_link::{self as link, Client, ServeConfig, Via};

/// Longest `--idle-ms` / `--io-timeout-ms` (an hour: longer is a board held forever).
pub const MAX_SERVE_TIMEOUT_MS: u64 = 3_600_000;

/// The token of `--token`, else of `METAPRIM_TOKEN`; empty is none.
pub fn token_arg(token: Option<&str>) -> Result<Option<Token>, String> {
    let t = match token {
        Some(t) => link::parse_token(t),
        None => link::env_token(),
    };
    t.map_err(|e| format!("--token / {}: {e}", link::TOKEN_ENV))
}

/// Arguments of `metaprim link`.
#[derive(Args, Debug)]
pub struct LinkArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: LinkCommand,
}

/// The `link` subcommands.
#[derive(Subcommand, Debug)]
pub enum LinkCommand {
    /// Handshake with a board, print its capabilities and the round-trip latency.
    Check {
        /// `loopback`, `serial:PATH[@BAUD]`, `tcp:HOST:PORT`, `qemu` or `qemu:mps2-an386` / `qemu:netduinoplus2`
        #[arg(long)]
        via: Via,
        /// Round trips to time (Stats requests), 1 to 1 000 000.
        #[arg(long, default_value_t = 1000)]
        count: u32,
        /// Reply timeout in milliseconds (serial and TCP), 1 to 60 000: the first wait, before
        /// round trips are measured and the timeout adapts. The handshake gives up after 5 of
        /// them, at most 3 s.
        #[arg(long, default_value_t = 500)]
        timeout_ms: u64,
        /// The board's session token (default: the METAPRIM_TOKEN environment variable, which
        /// other users cannot read in the process list).
        #[arg(long)]
        token: Option<String>,
    },
    /// Serve a simulated board (capacity 128, state dims <= 6, meta dims <= 15) on TCP.
    Serve {
        /// Address to listen on, e.g. 127.0.0.1:7878 (port 0 picks one and prints it).
        #[arg(long)]
        listen: String,
        /// Seed of the board's random source.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Shared token every session's Hello must carry (default: METAPRIM_TOKEN). Required
        /// for a non-loopback --listen.
        #[arg(long)]
        token: Option<String>,
        /// Drop a session that sends no valid request for this many milliseconds.
        #[arg(long, default_value_t = 5000)]
        idle_ms: u64,
        /// Drop a session whose replies cannot be written for this many milliseconds (a client
        /// that does not read).
        #[arg(long, default_value_t = 2000)]
        io_timeout_ms: u64,
    },
}

/// Runs `metaprim link`.
pub fn run(args: LinkArgs) -> Result<(), String> {
    match args.command {
        LinkCommand::Check {
            via,
            count,
            timeout_ms,
            token,
        } => check(&via, count, timeout_ms, token.as_deref()),
        LinkCommand::Serve {
            listen,
            seed,
            token,
            idle_ms,
            io_timeout_ms,
        } => {
            for (name, v) in [("--idle-ms", idle_ms), ("--io-timeout-ms", io_timeout_ms)] {
                if v == 0 || v > MAX_SERVE_TIMEOUT_MS {
                    return Err(format!(
                        "link serve: {name} must be in 1..={MAX_SERVE_TIMEOUT_MS}, got {v}"
                    ));
                }
            }
            let config = ServeConfig {
                idle: Duration::from_millis(idle_ms),
                io_timeout: Duration::from_millis(io_timeout_ms),
                token: token_arg(token.as_deref())?,
                ..ServeConfig::default()
            };
            serve(&listen, seed, config)
        }
    }
}

/// Most round trips `link check --count` times.
pub const MAX_CHECK_COUNT: u32 = 1_000_000;

/// Longest `link check --timeout-ms` (a minute).
pub const MAX_CHECK_TIMEOUT_MS: u64 = 60_000;

fn check(via: &Via, count: u32, timeout_ms: u64, token: Option<&str>) -> Result<(), String> {
    if !(1..=MAX_CHECK_COUNT).contains(&count) {
        return Err(format!(
            "link check: --count must be in 1..={MAX_CHECK_COUNT}, got {count}"
        ));
    }
    if !(1..=MAX_CHECK_TIMEOUT_MS).contains(&timeout_ms) {
        return Err(format!(
            "link check: --timeout-ms must be in 1..={MAX_CHECK_TIMEOUT_MS}, got {timeout_ms}"
        ));
    }
    let transport = link::open(via, link::BOARD_CAPACITY, 0)?;
    let timeout = Duration::from_millis(timeout_ms);
    let mut config = link::client_config(via, timeout);
    // The handshake gives up after 5 reply timeouts, at most the default 3 s.
    config.handshake = timeout
        .saturating_mul(5)
        .min(link::client::DEFAULT_HANDSHAKE);
    let mut client = Client::new(transport, config);
    client.set_token(token_arg(token)?);
    let caps = client
        .hello()
        .map_err(|e| format!("handshake failed: {e}"))?;
    println!(
        "board: protocol v{}, scalar {:?}",
        caps.version, caps.scalar
    );
    println!(
        "capabilities: capacity {} samples, state dims <= {}, meta dims <= {}, DMP {} DoF x {} bases, max frame {} B",
        caps.capacity, caps.max_state_dim, caps.max_meta_dim, caps.dmp_dofs, caps.dmp_bases, caps.max_frame
    );
    let mut worst = Duration::ZERO;
    let t0 = Instant::now();
    for _ in 0..count {
        let t = Instant::now();
        client
            .request(endpoints::Stats)
            .map_err(|e| format!("stats request failed: {e}"))?;
        worst = worst.max(t.elapsed());
    }
    let total = t0.elapsed();
    let s = client.stats();
    println!(
        "round trip: mean {:.1} us, max {:.1} us over {count} requests ({:.0} round trips/s); {} resends",
        total.as_secs_f64() * 1e6 / f64::from(count),
        worst.as_secs_f64() * 1e6,
        f64::from(count) / total.as_secs_f64(),
        s.resends
    );
    Ok(())
}

fn serve(listen: &str, seed: u64, config: ServeConfig) -> Result<(), String> {
    let addrs = link::check_listen(listen, config.token.is_some()).map_err(|e| e.to_string())?;
    let listener =
        TcpListener::bind(&addrs[..]).map_err(|e| format!("cannot listen on {listen}: {e}"))?;
    let addr = listener.local_addr().map_err(|e| e.to_string())?;
    println!(
        "simulated board listening on {addr} (one session at a time, idle timeout {} ms, {}; \
         Ctrl-C stops)",
        config.idle.as_millis(),
        if config.token.is_some() {
            "token required"
        } else {
            "no token: loopback only"
        }
    );
    let _ = std::io::stdout().flush();
    let n = Handler::storage_len(
        link::BOARD_CAPACITY,
        link::BOARD_STATE_DIM,
        link::BOARD_META_DIM,
    );
    let mut storage = vec![0.0f32; n];
    let mut handler = Handler::new(
        &mut storage,
        link::BOARD_CAPACITY,
        link::BOARD_STATE_DIM,
        link::BOARD_META_DIM,
        seed,
    )
    .map_err(|e| e.to_string())?;
    let stop = AtomicBool::new(false);
    // A closed stdout (the caller stopped reading) must not stop the board.
    let log = |e: link::serve::Event| {
        let _ = writeln!(std::io::stdout(), "{e}");
    };
    link::serve_tcp(&listener, &mut handler, &config, &stop, &log);
    Ok(())
}
