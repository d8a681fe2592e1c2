//! The netduinoplus2 image: the same firmware for QEMU's `netduinoplus2` (STM32F405, Cortex-M4F),
//! serving the metaprim protocol over USART1 (PA9 TX / PA10 RX), which QEMU connects to its first
//! `-serial`.
//!
//! Board glue only, through `stm32f4xx-hal`: the clock tree, the pins and USART1 come from the
//! HAL; `usart` adapts the HAL's USART halves to `embedded-io` 0.7 (the HAL implements 0.6) and
//! sleeps between bytes; the shared image (`src/image/`) does the rest with
//! `metaprim_firmware::serve`.
//!
//! Clocks: the HAL's default configuration (the 16 MHz HSI, no PLL). QEMU models no RCC for this
//! SoC (its registers read 0 and ignore writes; the CPU runs at a fixed 168 MHz), and the HAL's
//! clock set-up only waits on a ready flag for the HSE or a PLL, so the default set-up runs
//! unchanged under QEMU, while `Config::hse(..).sysclk(168.MHz())` would wait forever for
//! `HSERDY`/`PLLRDY`. A real Netduino Plus 2 would pass its 25 MHz HSE and 168 MHz here. The HAL
//! computes USART1's baud divider from the clocks it believes in; QEMU ignores the rate.
//!
//! Memory (`memory-netduino.x`): the F405's flash at 0x0800_0000 and SRAM at 0x2000_0000, cut to
//! the project's budget of 128 KiB flash and 96 KiB RAM (of 1 MiB and 128 KiB), so that an image
//! over the budget fails to link.
#![cfg_attr(target_os = "none", no_std, no_main)]

#[cfg(target_os = "none")]
#[path = "../image/mod.rs"]
mod image;
#[cfg(target_os = "none")]
mod usart;

#[cfg(target_os = "none")]
#[cortex_m_rt::entry]
fn main() -> ! {
    match usart::link() {
        Some(link) => image::run(link),
        None => image::halt(),
    }
}

#[cfg(not(target_os = "none"))]
fn main() {
    println!("metaprim-firmware-netduino: build for thumbv7em-none-eabihf to get the board image");
}
