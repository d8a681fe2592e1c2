//! What every board image shares (Cortex-M4F, `thumbv7em-none-eabihf`): the board
//! configuration, the learner's static storage, the handler, the panic handler, and the `diag`
//! measurement printouts. Each image's `main` brings its UART up and calls [`run`]; this module
//! is included by both binaries (`#[path]`), so it holds nothing board-specific.
//!
//! Boot: cortex-m-rt's reset handler paints the stack, copies `.data`, zeroes `.bss` and turns
//! the FPU on (CPACR, done for every `-eabihf` target) before `main`.

#[cfg(feature = "diag")]
pub mod cycles;
#[cfg(feature = "diag")]
mod diag;
#[cfg(feature = "diag")]
pub mod stack;

use cortex_m_semihosting::debug;
use embedded_io::{Read, Write};

use metaprim_firmware::Handler;

/// Board configuration (issue 5): capacity 128 samples, states up to 6 dims, meta-parameters
/// up to 15 (table tennis needs 15).
const CAPACITY: usize = 128;
const MAX_STATE_DIM: usize = 6;
const MAX_META_DIM: usize = 15;
/// The board's own random seed (the host usually passes its random source per request).
const SEED: u64 = 0x6d65_7461_7072_696d;

/// The learner's storage, 4·(cap(cap+1)/2 + cap·(ds + 2·dg + 6) + 2) bytes = 54 536 bytes here,
/// then the samples schedule's scratch for at most `SCHEDULE_CAPACITY` (112) samples,
/// 4·(m(m+1)/2 + 4m) bytes = 27 104 bytes: 81 640 bytes.
const WORDS: usize = Handler::storage_len(CAPACITY, MAX_STATE_DIM, MAX_META_DIM);
static mut STORAGE: [f32; WORDS] = [0.0; WORDS];

/// Builds the handler over the static storage and serves it over `link` with
/// [`metaprim_firmware::serve`]: announces the board (frames sent before the host listens are
/// lost, so the host waits for this one), then answers requests forever. Call once, from `main`.
pub fn run<L: Read + Write>(link: L) -> ! {
    let storage = storage();
    // The boot benchmarks borrow the storage before the handler owns it.
    #[cfg(feature = "diag")]
    let mut diag = diag::Diag::new(storage);
    let handler = handler_over(storage);
    #[cfg(feature = "diag")]
    let _ = metaprim_firmware::serve::serve_observed(link, handler, &mut diag);
    #[cfg(not(feature = "diag"))]
    let _ = metaprim_firmware::serve(link, handler);
    // A UART never ends; a link that did leaves nothing to serve.
    halt()
}

/// The board's handler over the static storage (the board configuration above), for an image
/// that serves it itself (the real-time image). An image calls [`run`] or this, once: a second
/// call halts.
#[allow(dead_code)] // the module is included by every image; only the real-time one calls it
pub fn handler() -> &'static mut Handler<'static> {
    handler_over(storage())
}

/// Whether [`storage`] has handed out the static storage.
static TAKEN: core::sync::atomic::AtomicBool = core::sync::atomic::AtomicBool::new(false);

/// The static storage, once: a second call halts before a second reference exists.
fn storage() -> &'static mut [f32] {
    if TAKEN.swap(true, core::sync::atomic::Ordering::AcqRel) {
        halt()
    }
    // SAFETY: `TAKEN` lets this line run once, and it is the only code that names STORAGE.
    unsafe { &mut *core::ptr::addr_of_mut!(STORAGE) }
}

/// The handler over `storage`, in a static (a few KB: frame buffers, reply cache).
fn handler_over(storage: &'static mut [f32]) -> &'static mut Handler<'static> {
    let Some(handler) = cortex_m::singleton!(: Option<Handler<'static>> =
        Handler::new(storage, CAPACITY, MAX_STATE_DIM, MAX_META_DIM, SEED).ok())
    else {
        halt()
    };
    let Some(handler) = handler.as_mut() else {
        halt()
    };
    handler
}

/// The configuration above is fixed and valid; should it ever not be, stop.
pub fn halt() -> ! {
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
    halt()
}
