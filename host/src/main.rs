//! The `metaprim` binary.
use clap::Parser;

fn main() {
    let cli = metaprim_host::cli::Cli::parse();
    if let Err(e) = metaprim_host::cli::run(cli) {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}
