//! `metaprim plot DIR... --out FILE.png`: the paper's learning-curve figures: Fig. 4, 5, 6 from
//! directories written by `metaprim cannon` (see [`crate::report::plot`]), Fig. 9 from
//! directories written by `metaprim darts` (see [`crate::report::plot_darts`]), Fig. 19/22 and
//! Fig. 20 from one directory written by `metaprim throw-game` (see
//! [`crate::report::plot_game`]; `--figure intended|games`).

use clap::{Args, ValueEnum};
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
    /// For a `metaprim throw-game` directory: `intended` (Fig. 19/22, the probability of the
    /// intended outcome per behaviour) or `games` (Fig. 20, score and throws per game).
    #[arg(long, value_enum)]
    pub figure: Option<GameFigure>,
}

/// `--figure` of a throw-game directory.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum GameFigure {
    /// Fig. 19 / 22.
    Intended,
    /// Fig. 20.
    Games,
}

fn run_game(a: &PlotArgs) -> Result<(), String> {
    use crate::report::plot_game;
    let [dir] = a.dirs.as_slice() else {
        return Err("plot: a throw-game figure takes one result directory".into());
    };
    match a.figure.unwrap_or(GameFigure::Intended) {
        GameFigure::Intended => plot_game::plot_intended(
            dir,
            &a.out,
            a.title
                .as_deref()
                .unwrap_or("Throwing game: probability of the intended outcome per behaviour"),
        )?,
        GameFigure::Games => plot_game::plot_games(
            dir,
            &a.out,
            a.title
                .as_deref()
                .unwrap_or("Throwing game: final score and throws per game"),
        )?,
    }
    println!("wrote {}", a.out.display());
    Ok(())
}

/// Runs `metaprim plot`.
pub fn run(a: &PlotArgs) -> Result<(), String> {
    if a.dirs
        .iter()
        .any(|d| crate::report::plot_game::is_game_dir(d))
    {
        return run_game(a);
    }
    if a.figure.is_some() {
        return Err("--figure applies only to a throw-game result directory".into());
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
