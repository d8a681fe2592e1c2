//! `metaprim link`: talk to a board over a link.
//! - `check --via ...`: handshake, capabilities, round-trip latency.
//! - `serve --listen HOST:PORT`: a simulated board (the firmware handler) on a TCP port, for
//!   trying `--via tcp:...` without hardware.

use std::io::Write as _;
use std::net::TcpListener;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use clap::{Args, Subcommand};
use metaprim_core::protocol::endpoints;
use metaprim_firmware::Handler;

use crate::link::{self, Client, Via};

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
        /// loopback | serial:PATH[@BAUD] | tcp:HOST:PORT | qemu[:mps2-an386|:netduinoplus2]
        #[arg(long)]
        via: Via,
        /// Round trips to time (Stats requests), at least 1.
        #[arg(long, default_value_t = 1000)]
        count: u32,
        /// Reply timeout in milliseconds (serial and TCP).
        #[arg(long, default_value_t = 500)]
        timeout_ms: u64,
    },
    /// Serve a simulated board (capacity 128, state dims <= 6, meta dims <= 15) on TCP.
    Serve {
        /// Address to listen on, e.g. 127.0.0.1:7878 (port 0 picks one and prints it).
        #[arg(long)]
        listen: String,
        /// Seed of the board's random source.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
}

/// Runs `metaprim link`.
pub fn run(args: LinkArgs) -> Result<(), String> {
    match args.command {
        LinkCommand::Check {
            via,
            count,
            timeout_ms,
        } => check(&via, count, timeout_ms),
        LinkCommand::Serve { listen, seed } => serve(&listen, seed),
    }
}

fn check(via: &Via, count: u32, timeout_ms: u64) -> Result<(), String> {
    if count == 0 {
        return Err("link check: --count must be at least 1".into());
    }
    if timeout_ms == 0 {
        return Err("link check: --timeout-ms must be at least 1".into());
    }
    let transport = link::open(via, link::BOARD_CAPACITY, 0)?;
    let timeout = Duration::from_millis(timeout_ms);
    let mut client = Client::new(transport, link::client_config(via, timeout));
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

fn serve(listen: &str, seed: u64) -> Result<(), String> {
    let listener =
        TcpListener::bind(listen).map_err(|e| format!("cannot listen on {listen}: {e}"))?;
    let addr = listener.local_addr().map_err(|e| e.to_string())?;
    println!("simulated board listening on {addr} (one connection at a time; Ctrl-C stops)");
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
    for conn in listener.incoming() {
        let stream = conn.map_err(|e| e.to_string())?;
        stream.set_nodelay(true).map_err(|e| e.to_string())?;
        let peer = stream.peer_addr().map_err(|e| e.to_string())?;
        let rx = stream.try_clone().map_err(|e| e.to_string())?;
        let line = match link::serve(&mut handler, rx, stream, &stop) {
            Ok(bytes) => format!("{peer}: closed after {bytes} bytes"),
            Err(e) => format!("{peer}: {e}"),
        };
        // A closed stdout (the caller stopped reading) must not stop the board.
        let _ = writeln!(std::io::stdout(), "{line}");
    }
    Ok(())
}
