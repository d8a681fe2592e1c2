//! `metaprim qemu`: boot the firmware image under QEMU (mps2-an386), connect to its UART and
//! print what the board says about itself.

use std::path::PathBuf;
use std::time::Duration;

use clap::Args;

use crate::link::qemu::{self, BuildOptions, QemuBoard, QemuOptions};

/// Options of `metaprim qemu`.
#[derive(Args, Debug)]
pub struct QemuArgs {
    /// The firmware ELF image; default: build it (`cargo build --release -p metaprim-firmware
    /// --target thumbv7em-none-eabihf`) and use the result.
    #[arg(long)]
    pub image: Option<PathBuf>,
    /// Longest wait for the board to boot and announce itself, in seconds.
    #[arg(long, default_value_t = 20.0)]
    pub boot_timeout_s: f64,
}

/// The image to boot: `--image`, or a freshly built one.
pub fn image_or_build(image: Option<PathBuf>) -> Result<PathBuf, String> {
    match image {
        Some(p) if p.is_file() => Ok(p),
        Some(p) => Err(format!("no firmware image at {}", p.display())),
        None => {
            eprintln!("building the firmware image (thumbv7em-none-eabihf) ...");
            qemu::build_image(&BuildOptions::default()).map_err(|e| e.to_string())
        }
    }
}

/// Boot options from a timeout in seconds (checked: finite, positive).
pub fn boot_options(image: PathBuf, boot_timeout_s: f64) -> Result<QemuOptions, String> {
    if !(boot_timeout_s.is_finite() && boot_timeout_s > 0.0 && boot_timeout_s < 1e6) {
        return Err(format!(
            "--boot-timeout-s must be a positive number of seconds, got {boot_timeout_s}"
        ));
    }
    let mut opts = QemuOptions::new(image);
    opts.boot_timeout = Duration::from_secs_f64(boot_timeout_s);
    Ok(opts)
}

/// Runs `metaprim qemu`.
pub fn run(args: QemuArgs) -> Result<(), String> {
    let image = image_or_build(args.image)?;
    let opts = boot_options(image.clone(), args.boot_timeout_s)?;
    let board = QemuBoard::boot(&opts).map_err(|e| e.to_string())?;
    println!("image: {}", image.display());
    println!(
        "board: QEMU mps2-an386 (Cortex-M4F), UART0 on 127.0.0.1:{}",
        board.port()
    );
    let frame = board.announce();
    let body = &frame[..frame.len().saturating_sub(1)];
    match std::str::from_utf8(body) {
        Ok(s) if s.chars().all(|c| !c.is_control()) => println!("announce: {s:?}"),
        _ => println!("announce: {} bytes {:02x?}", frame.len(), frame),
    }
    Ok(())
}
