//! The `metaprim` binary.
use clap::Parser;

fn main() {
    let cli = metaprim_host::cli::Cli::parse();
    if let Err(e) = metaprim_host::cli::run(cli) {
        use metaprim_host::study::checkpoint;
        if let Some(sig) = checkpoint::interrupted() {
            // A study stopped by SIGINT or SIGTERM, its checkpoint written: 128 + the signal.
            eprintln!("{e}");
            std::process::exit(checkpoint::exit_code(sig));
        }
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}
