//! `metaprim plot DIR... --out FILE.png`: the paper's learning-curve figures (Fig. 4, 5, 6) from
//! directories written by `metaprim cannon` (see [`crate::report::plot`]).

use clap::Args;
use std::path::PathBuf;

/// Options of `metaprim plot`.
#[derive(Args, Debug, Clone)]
pub struct PlotArgs {
    /// Result directories (each with curve.csv); one line per algorithm and directory.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Output PNG file.
    #[arg(long)]
    pub out: PathBuf,
    /// Figure title.
    #[arg(
        long,
        default_value = "Toy cannon: test cost against shots (median, ± std)"
    )]
    pub title: String,
}

/// Runs `metaprim plot`.
pub fn run(a: &PlotArgs) -> Result<(), String> {
    if a.dirs
        .iter()
        .all(|d| crate::report::plot_darts::is_darts_dir(d))
    {
        let title = "Darts: cost of a game of Around the Clock (mean ± std over runs)";
        crate::report::plot_darts::plot(&a.dirs, &a.out, title)?;
        println!("wrote {}", a.out.display());
        return Ok(());
    }
    crate::report::plot::plot(&a.dirs, &a.out, &a.title)?;
    println!("wrote {}", a.out.display());
    Ok(())
}
