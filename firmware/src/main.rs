//! The firmware image: a Cortex-M4F (`thumbv7em-none-eabihf`) program for QEMU's `mps2-an386`
//! that serves the metaprim protocol over UART0.
//!
//! Boot: cortex-m-rt's reset handler paints the stack, copies `.data`, zeroes `.bss` and turns
//! the FPU on (CPACR, done for every `-eabihf` target) before [`main`]. Then the image brings up
//! the link ([`board::link`]), announces itself (frames sent before the host listens are lost, so
//! the host waits for this one), and serves requests forever, asleep (`wfi`) between bytes.
//!
//! On a host target this file is a stub `main`, so that the firmware stays an ordinary workspace
//! member (`cargo build --workspace`, `cargo test --workspace`).
#![cfg_attr(target_os = "none", no_std, no_main)]

#[cfg(target_os = "none")]
mod board;
#[cfg(all(target_os = "none", feature = "diag"))]
mod diag;

#[cfg(target_os = "none")]
mod image {
    use cortex_m_semihosting::debug;
    use embedded_io::{Read, Write};

    use crate::board;

    /// Sent once after boot until the protocol's announce frame replaces it: COBS-framed, so the
    /// host's frame reader sees one frame.
    const BOOT_ANNOUNCE: &[u8] = b"metaprim-fw\0";

    /// Read chunk: the UART holds one byte at a time, so a small chunk loses nothing.
    const CHUNK: usize = 64;

    #[cortex_m_rt::entry]
    fn main() -> ! {
        let mut link = board::link();
        #[cfg(feature = "diag")]
        let mut diag = crate::diag::Diag::new();
        let _ = link.write_all(BOOT_ANNOUNCE);
        let mut buf = [0u8; CHUNK];
        loop {
            let n = match link.read(&mut buf) {
                Ok(n) => n,
                Err(e) => match e {},
            };
            #[cfg(feature = "diag")]
            let t0 = board::cycles::now();
            let _ = link.write_all(&buf[..n]);
            #[cfg(feature = "diag")]
            diag.report(n, t0);
        }
    }

    /// A panic is a firmware bug (the request handler never panics on input): stop the emulator
    /// with a failure code so a test sees it. No message formatting, to keep the image small. On a
    /// board without a debugger the semihosting call faults and the core halts in `HardFault`.
    #[panic_handler]
    fn panic(_: &core::panic::PanicInfo) -> ! {
        debug::exit(debug::EXIT_FAILURE);
        loop {
            cortex_m::asm::wfi();
        }
    }
}

#[cfg(not(target_os = "none"))]
fn main() {
    println!("metaprim-firmware: build for thumbv7em-none-eabihf to get the board image");
}
