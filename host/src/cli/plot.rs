//! `metaprim plot DIR... --out FILE.png`: the paper's learning-curve figures: Fig. 4, 5, 6 from
//! directories written by `metaprim cannon` (see [`crate::report::plot`]), Fig. 9 from
//! directories written by `metaprim darts` (see [`crate::report::plot_darts`]).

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
    /// Figure title [default: "Toy cannon: test cost against shots (median, ± std)", or for
    /// `metaprim darts` directories "Darts: cost of a game of Around the Clock (mean ± std over
    /// runs)"].
    #[arg(long)]
    pub title: Option<String>,
    /// Fig. 4's squared-error panel instead: the median squared impact error of the mean policy
    /// on the test set against shots, from each cannon directory's `impact.csv`; prints each
    /// line's last value.
    #[arg(long)]
    pub sq_impact_error: bool,
}

/// Runs `metaprim plot`.
pub fn run(a: &PlotArgs) -> Result<(), String> {
    if a.sq_impact_error {
        let title = a
            .title
            .as_deref()
            .unwrap_or("Toy cannon: squared impact error against shots (median, ± std)");
        let lines = crate::report::plot::plot_impact(&a.dirs, &a.out, title)?;
        for l in &lines {
            if let Some(&(x, m, sd)) = l.points.last() {
                println!(
                    "{}: median squared impact error {m:.6e} m² (± {sd:.2e}) at {x} shots",
                    l.label
                );
            }
        }
        println!("wrote {}", a.out.display());
        return Ok(());
    }
    if a.dirs
        .iter()
        .all(|d| crate::report::plot_darts::is_darts_dir(d))
    {
        let title = a
            .title
            .as_deref()
            .unwrap_or("Darts: cost of a game of Around the Clock (mean ± std over runs)");
        crate::report::plot_darts::plot(&a.dirs, &a.out, title)?;
        println!("wrote {}", a.out.display());
        return Ok(());
    }
    let title = a
        .title
        .as_deref()
        .unwrap_or("Toy cannon: test cost against shots (median, ± std)");
    crate::report::plot::plot(&a.dirs, &a.out, title)?;
    println!("wrote {}", a.out.display());
    Ok(())
}
