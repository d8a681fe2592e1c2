//! Links to a board: byte transports (`embedded-io` 0.7 `Read`/`Write`) and what starts them.
//!
//! - [`qemu`]: the firmware image booted under `qemu-system-arm` (mps2-an386), its UART0 on a
//!   local TCP socket; process management, port, waiting for the board's announce frame.

pub mod qemu;
