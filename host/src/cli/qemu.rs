//! `metaprim qemu`: boot the firmware image under QEMU (`--machine mps2-an386`, the default, or
//! `netduinoplus2`), connect to its UART and print what the board says about itself.

use std::path::PathBuf;
use std::time::Duration;

use clap::Args;

use metaprim_link::qemu::{self, BuildOptions, Machine, QemuBoard, QemuOptions};

/// Options of `metaprim qemu`.
#[derive(Args, Debug)]
pub struct QemuArgs {
    /// The board QEMU emulates: `mps2-an386` (UART0) or `netduinoplus2` (STM32F405, USART1).
    #[arg(long, default_value_t = Machine::Mps2An386)]
    pub machine: Machine,
    /// The firmware ELF image (built for --machine); default: build both images (`cargo build
    /// --release -p metaprim-firmware --target thumbv7em-none-eabihf`) and use --machine's.
    #[arg(long)]
    pub image: Option<PathBuf>,
    /// Longest wait for the board to boot and announce itself, in seconds.
    #[arg(long, default_value_t = 20.0)]
    pub boot_timeout_s: f64,
    /// Measure: build the `diag` image (own target dir `target/fw-diag`), boot it with
    /// `-icount shift=0` and print its semihosting report (SysTick calibration, sqrt check,
    /// CrKR episode at a full buffer, per-request ticks and the stack peak).
    #[arg(long)]
    pub diag: bool,
    /// Round trips to time over the emulated UART (0: none), at most 1 000 000 (each time is
    /// kept for the percentiles); prints median and 99th percentile.
    #[arg(long, default_value_t = 0)]
    pub rtt: usize,
}

/// The image to boot: `--image`, or a freshly built one for `machine`.
pub fn image_or_build(image: Option<PathBuf>, machine: Machine) -> Result<PathBuf, String> {
    match image {
        Some(p) if p.is_file() => Ok(p),
        Some(p) => Err(format!("no firmware image at {}", p.display())),
        None => {
            eprintln!("building the firmware images (thumbv7em-none-eabihf) ...");
            let opts = BuildOptions {
                machine,
                ..BuildOptions::default()
            };
            qemu::build_image(&opts).map_err(|e| e.to_string())
        }
    }
}

/// Boot options from a timeout in seconds (checked: finite, positive).
pub fn boot_options(
    machine: Machine,
    image: PathBuf,
    boot_timeout_s: f64,
) -> Result<QemuOptions, String> {
    if !(boot_timeout_s.is_finite() && boot_timeout_s > 0.0 && boot_timeout_s < 1e6) {
        return Err(format!(
            "--boot-timeout-s must be a positive number of seconds, got {boot_timeout_s}"
        ));
    }
    let mut opts = QemuOptions::for_machine(machine, image);
    opts.boot_timeout = Duration::from_secs_f64(boot_timeout_s);
    Ok(opts)
}

/// Largest `--rtt`: one f64 per round trip is kept for the percentiles (8 MB), and at ~1 ms
/// per trip over the emulated UART it is already a quarter of an hour.
pub const MAX_RTT: usize = 1_000_000;

/// Runs `metaprim qemu`.
pub fn run(args: QemuArgs) -> Result<(), String> {
    if args.rtt > MAX_RTT {
        return Err(format!("--rtt must be at most {MAX_RTT}, got {}", args.rtt));
    }
    // Checked before a firmware build starts (a build takes minutes).
    boot_options(args.machine, PathBuf::new(), args.boot_timeout_s)?;
    let image = if args.diag && args.image.is_none() {
        eprintln!("building the diag firmware image (thumbv7em-none-eabihf, --features diag) ...");
        let opts = BuildOptions {
            features: vec!["diag".into()],
            target_dir: Some(qemu::workspace_root().join("target").join("fw-diag")),
            machine: args.machine,
        };
        qemu::build_image(&opts).map_err(|e| e.to_string())?
    } else {
        image_or_build(args.image, args.machine)?
    };
    let mut opts = boot_options(args.machine, image.clone(), args.boot_timeout_s)?;
    if args.diag {
        opts.extra_args = vec!["-icount".into(), "shift=0".into()];
    }
    let mut board = QemuBoard::boot(&opts).map_err(|e| e.to_string())?;
    println!("image: {}", image.display());
    println!(
        "board: {} on 127.0.0.1:{}",
        args.machine.describe(),
        board.port()
    );
    let frame = board.announce();
    let mut body = frame[..frame.len().saturating_sub(1)].to_vec();
    match metaprim_core::protocol::decode::<metaprim_core::protocol::Reply>(&mut body) {
        Ok(metaprim_core::protocol::Reply {
            result: Ok(metaprim_core::protocol::Response::Hello(c)),
            ..
        }) => {
            println!("capabilities: {c:?}")
        }
        other => println!("announce: {} bytes {:02x?} ({other:?})", frame.len(), frame),
    }
    if args.rtt > 0 {
        let mut times = round_trips(&mut board, args.rtt)?;
        times.sort_by(f64::total_cmp);
        let q = |p: f64| times[((times.len() - 1) as f64 * p).round() as usize];
        println!(
            "round trip (Stats request): median {:.3} ms, p99 {:.3} ms over {} trips",
            q(0.5) * 1e3,
            q(0.99) * 1e3,
            times.len()
        );
    }
    if args.diag {
        print!("{}", board.shutdown());
    }
    Ok(())
}

/// Times `n` round trips of a `Stats` request (a short request with a ~40-byte reply), in
/// seconds each.
fn round_trips(board: &mut QemuBoard, n: usize) -> Result<Vec<f64>, String> {
    use metaprim_core::protocol::{encode, Request, RequestBody, MAX_FRAME};
    use std::io::{Read, Write};
    let mut times = Vec::with_capacity(n);
    let mut frame = [0u8; MAX_FRAME];
    let mut byte = [0u8; 1];
    for i in 0..n {
        let req = Request {
            seq: i as u32 + 1,
            body: RequestBody::Stats,
        };
        let len = encode(&req, &mut frame).map_err(|e| e.to_string())?;
        let t0 = std::time::Instant::now();
        board.write_all(&frame[..len]).map_err(|e| e.to_string())?;
        loop {
            let k = board
                .read(&mut byte)
                .map_err(|e| format!("no reply from the board: {e}"))?;
            if k == 0 {
                return Err("the board closed the link".into());
            }
            if byte[0] == 0 {
                break;
            }
        }
        times.push(t0.elapsed().as_secs_f64());
    }
    Ok(times)
}
