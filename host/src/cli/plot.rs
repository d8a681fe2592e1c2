//! `metaprim plot DIR... --out FILE.png`: the paper's learning-curve figures: Fig. 4, 5, 6 from
//! directories written by `metaprim cannon` (see [`crate::report::plot`]), Fig. 9 from
//! directories written by `metaprim darts` (see [`crate::report::plot_darts`]), Fig. 15 from
//! directories written by `metaprim table-tennis` (see [`crate::report::plot_tt`]).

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
    /// runs)", for `metaprim table-tennis` directories "Table tennis: hit rate and mean cost
    /// (mean ± std over runs)"].
    #[arg(long)]
    pub title: Option<String>,
    /// Which figure of `metaprim table-tennis` directories: 15 (hit rate and mean cost over
    /// episodes, from curve.csv) or 14 (the learned t_hit against the ball's velocity towards
    /// the robot, from fig14.csv) or 12 (the learned forehands of the first directory's run 0,
    /// from fig12.csv). Only for table-tennis directories.
    #[arg(long, value_parser = ["12", "14", "15"])]
    pub figure: Option<String>,
}

/// Runs `metaprim plot`.
pub fn run(a: &PlotArgs) -> Result<(), String> {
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
    if a.dirs.iter().all(|d| crate::report::plot_tt::is_tt_dir(d)) {
        if a.figure.as_deref() == Some("12") {
            let title = a
                .title
                .as_deref()
                .unwrap_or("Table tennis: learned forehands (top and side views)");
            crate::report::plot_tt::plot_fig12(&a.dirs[0], &a.out, title)?;
        } else if a.figure.as_deref() == Some("14") {
            let title = a.title.as_deref().unwrap_or(
                "Table tennis: learned t_hit against the ball's velocity (mean of 100 sweeps)",
            );
            crate::report::plot_tt::plot_fig14(&a.dirs, &a.out, title)?;
        } else {
            let title = a
                .title
                .as_deref()
                .unwrap_or("Table tennis: hit rate and mean cost (mean ± std over runs)");
            crate::report::plot_tt::plot(&a.dirs, &a.out, title)?;
        }
        println!("wrote {}", a.out.display());
        return Ok(());
    }
    if a.figure.is_some() {
        return Err("--figure applies only to metaprim table-tennis directories".into());
    }
    let title = a
        .title
        .as_deref()
        .unwrap_or("Toy cannon: test cost against shots (median, ± std)");
    crate::report::plot::plot(&a.dirs, &a.out, title)?;
    println!("wrote {}", a.out.display());
    Ok(())
}
