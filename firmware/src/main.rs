//! The mps2-an386 image: a Cortex-M4F (`thumbv7em-none-eabihf`) program for QEMU's `mps2-an386`
//! that serves the metaprim protocol over UART0 (CMSDK APB UART, [`board`]).
//!
//! Board glue only: bring the UART up and hand it to the shared image ([`image::run`]: the
//! storage, the handler and `metaprim_firmware::serve`). The second image,
//! `metaprim-firmware-netduino` (`src/netduino/main.rs`), does the same for the netduinoplus2.
//!
//! On a host target this file is a stub `main`, so that the firmware stays an ordinary workspace
//! member (`cargo build --workspace`, `cargo test --workspace`).
#![cfg_attr(target_os = "none", no_std, no_main)]

#[cfg(target_os = "none")]
mod board;
#[cfg(target_os = "none")]
mod image;

#[cfg(target_os = "none")]
#[cortex_m_rt::entry]
fn main() -> ! {
    image::run(board::link())
}

#[cfg(not(target_os = "none"))]
fn main() {
    println!("metaprim-firmware: build for thumbv7em-none-eabihf to get the board image");
}
