//! The `metaprim` binary.
fn main() {
    let cli = match metaprim_host::cli::parse(std::env::args_os().collect()) {
        Ok(Ok(cli)) => cli,
        Ok(Err(e)) => e.exit(),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    if let Err(e) = metaprim_host::cli::run(cli) {
        use metaprim_study::checkpoint;
        if let Some(sig) = checkpoint::interrupted() {
            // A study stopped by SIGINT or SIGTERM, its checkpoint written: 128 + the signal.
            eprintln!("{e}");
            std::process::exit(checkpoint::exit_code(sig));
        }
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}
