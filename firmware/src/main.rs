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

    use metaprim_firmware::Handler;

    /// Board configuration (issue 5): capacity 128 samples, states up to 6 dims, meta-parameters
    /// up to 15 (table tennis needs 15).
    const CAPACITY: usize = 128;
    const MAX_STATE_DIM: usize = 6;
    const MAX_META_DIM: usize = 15;
    /// The board's own random seed (the host usually passes its random source per request).
    const SEED: u64 = 0x6d65_7461_7072_696d;

    /// The learner's storage: 4·(cap(cap+1)/2 + cap·(ds + 2·dg + 6) + 2) bytes = 54 536 bytes here.
    const WORDS: usize = Handler::storage_len(CAPACITY, MAX_STATE_DIM, MAX_META_DIM);
    static mut STORAGE: [f32; WORDS] = [0.0; WORDS];

    /// Read chunk: the UART holds one byte at a time, so a small chunk loses nothing.
    const CHUNK: usize = 64;

    #[cortex_m_rt::entry]
    fn main() -> ! {
        let mut link = board::link();
        #[cfg(feature = "diag")]
        let mut diag = crate::diag::Diag::new();
        // SAFETY: `main` runs once and is the only code that names STORAGE.
        let storage: &'static mut [f32] = unsafe { &mut *core::ptr::addr_of_mut!(STORAGE) };
        // The handler (a few KB: frame buffers, reply cache) lives in a static too.
        let Some(handler) = cortex_m::singleton!(: Option<Handler<'static>> =
            Handler::new(storage, CAPACITY, MAX_STATE_DIM, MAX_META_DIM, SEED).ok())
        else {
            halt()
        };
        let Some(handler) = handler.as_mut() else {
            halt()
        };
        handler.announce(&mut |b| {
            let _ = link.write_all(b);
        });
        let mut buf = [0u8; CHUNK];
        loop {
            let n = match link.read(&mut buf) {
                Ok(n) => n,
                Err(e) => match e {},
            };
            #[cfg(feature = "diag")]
            let t0 = board::cycles::now();
            #[cfg(feature = "diag")]
            let mut replied = false;
            handler.receive(&buf[..n], &mut |b| {
                #[cfg(feature = "diag")]
                {
                    replied = true;
                }
                let _ = link.write_all(b);
            });
            #[cfg(feature = "diag")]
            if replied {
                diag.report(n, t0);
            }
        }
    }

    /// The configuration above is fixed and valid; should it ever not be, stop.
    fn halt() -> ! {
        debug::exit(debug::EXIT_FAILURE);
        loop {
            cortex_m::asm::wfi();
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
