//! The firmware image entry. On a host target this is a stub so that `cargo build --workspace`
//! works; the Cortex-M4F entry point comes with the board support.
fn main() {
    println!("metaprim-firmware: build for thumbv7em-none-eabihf to get the board image");
}
