//! `metaprim plot DIR... --out FILE.png`: the paper's learning-curve figures: Fig. 4, 5, 6 from
//! directories written by `metaprim cannon` (see [`crate::report::plot`]), Fig. 9 from
//! directories written by `metaprim darts` (see [`crate::report::plot_darts`]), Fig. 15, 14 and
//! 12 from directories written by `metaprim table-tennis` (see [`crate::report::plot_tt`];
//! `--figure 15|14|12`), Fig. 19/22 and Fig. 20 from one directory written by
//! `metaprim throw-game` (see [`crate::report::plot_game`]; `--figure intended|games`).

use clap::{Args, ValueEnum};
use std::path::{Path, PathBuf};

/// Options of `metaprim plot`.
#[derive(Args, Debug, Clone)]
pub struct PlotArgs {
    /// Result directories (each with curve.csv); one line per algorithm and directory. None
    /// for the illustrations `--figure 3` and `--figure 24`.
    #[arg(required_unless_present = "figure")]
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
    /// Fig. 4's squared-error panel instead: the median squared impact error of the mean policy
    /// on the test set against shots, from each cannon directory's `impact.csv`; prints each
    /// line's last value.
    #[arg(long)]
    pub sq_impact_error: bool,
    /// Which figure of a directory that has several. `metaprim table-tennis` directories: 15
    /// (hit rate and mean cost over episodes, from curve.csv; the default), 14 (the learned
    /// t_hit against the ball's velocity towards the robot, from fig14.csv) or 12 (the learned
    /// forehands of the first directory's run 0, from fig12.csv). A `metaprim throw-game`
    /// directory: `intended` (Fig. 19/22, the probability of the intended outcome per
    /// behaviour; the default) or `games` (Fig. 20, score and throws per game). Without a
    /// directory: 3 (CrKR against GP regression on 1-D samples with costs) or 24 (the DMP
    /// meta-parameters' effect on the table tennis's hitting movement).
    #[arg(long, value_enum)]
    pub figure: Option<Figure>,
}

/// `--figure`: which figure of a result directory that has several.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Figure {
    /// Fig. 3: CrKR against GPR on 1-D samples with costs (no directory).
    #[value(name = "3")]
    F3,
    /// Fig. 24: goal, duration and goal velocity of the hitting DMP (no directory).
    #[value(name = "24")]
    F24,
    /// Table tennis: a Fig. 12-like picture of learned forehands.
    #[value(name = "12")]
    F12,
    /// Table tennis: Fig. 14, t_hit against the ball's velocity.
    #[value(name = "14")]
    F14,
    /// Table tennis: Fig. 15, hit rate and mean cost.
    #[value(name = "15")]
    F15,
    /// Throwing game: Fig. 19 / 22.
    Intended,
    /// Throwing game: Fig. 20.
    Games,
}

fn run_game(a: &PlotArgs, out: &Path) -> Result<(), String> {
    use crate::report::plot_game;
    let [dir] = a.dirs.as_slice() else {
        return Err("plot: a throw-game figure takes one result directory".into());
    };
    match a.figure.unwrap_or(Figure::Intended) {
        Figure::Intended => plot_game::plot_intended(
            dir,
            out,
            a.title
                .as_deref()
                .unwrap_or("Throwing game: probability of the intended outcome per behaviour"),
        )?,
        Figure::Games => plot_game::plot_games(
            dir,
            out,
            a.title
                .as_deref()
                .unwrap_or("Throwing game: final score and throws per game"),
        )?,
        f => {
            return Err(format!(
                "--figure {f:?} does not apply to a throw-game directory (intended or games)"
            ))
        }
    }
    Ok(())
}

/// Runs `metaprim plot`: draws into a temporary file beside `--out`, renamed over it when done
/// ([`metaprim_study::files::write_png_atomic`]).
pub fn run(a: &PlotArgs) -> Result<(), String> {
    metaprim_study::files::write_png_atomic(&a.out, |out| draw(a, out))?;
    println!("wrote {}", a.out.display());
    Ok(())
}

fn draw(a: &PlotArgs, out: &Path) -> Result<(), String> {
    if let Some(f @ (Figure::F3 | Figure::F24)) = a.figure {
        use crate::report::plot_illustrate;
        if !a.dirs.is_empty() {
            return Err(format!(
                "--figure {f:?} is drawn from the library itself and takes no result directory"
            ));
        }
        if f == Figure::F3 {
            plot_illustrate::plot_fig3(
                out,
                a.title
                    .as_deref()
                    .unwrap_or("Fig. 3: CrKR (red, green ± std) against GP regression (grey)"),
            )?;
        } else {
            plot_illustrate::plot_fig24(
                out,
                a.title
                    .as_deref()
                    .unwrap_or("Fig. 24: the hitting DMP's goal, duration and goal velocity"),
            )?;
        }
        return Ok(());
    }
    if a.sq_impact_error {
        let title = a
            .title
            .as_deref()
            .unwrap_or("Toy cannon: squared impact error against shots (median, ± std)");
        let lines = crate::report::plot::plot_impact(&a.dirs, out, title)?;
        for l in &lines {
            if let Some(&(x, m, sd)) = l.points.last() {
                println!(
                    "{}: median squared impact error {m:.6e} m² (± {sd:.2e}) at {x} shots",
                    l.label
                );
            }
        }
        return Ok(());
    }
    // Which task wrote each directory: the task registry, by the header of its curve.csv.
    let kind = |d: &PathBuf| metaprim_study::registry::of_dir(d).map(|t| t.name);
    if a.dirs.iter().any(|d| kind(d) == Some("throw-game")) {
        return run_game(a, out);
    }
    if matches!(a.figure, Some(Figure::Intended | Figure::Games)) {
        return Err("--figure intended|games applies only to a throw-game result directory".into());
    }
    if a.dirs.iter().all(|d| kind(d) == Some("darts")) {
        let title = a
            .title
            .as_deref()
            .unwrap_or("Darts: cost of a game of Around the Clock (mean ± std over runs)");
        crate::report::plot_darts::plot(&a.dirs, out, title)?;
        return Ok(());
    }
    if a.dirs.iter().all(|d| kind(d) == Some("table-tennis")) {
        if a.figure == Some(Figure::F12) {
            let title = a
                .title
                .as_deref()
                .unwrap_or("Table tennis: learned forehands (top and side views)");
            crate::report::plot_tt::plot_fig12(&a.dirs[0], out, title)?;
        } else if a.figure == Some(Figure::F14) {
            let title = a.title.as_deref().unwrap_or(
                "Table tennis: learned t_hit against the ball's velocity (mean of 100 sweeps)",
            );
            crate::report::plot_tt::plot_fig14(&a.dirs, out, title)?;
        } else {
            let title = a
                .title
                .as_deref()
                .unwrap_or("Table tennis: hit rate and mean cost (mean ± std over runs)");
            crate::report::plot_tt::plot(&a.dirs, out, title)?;
        }
        return Ok(());
    }
    if a.figure.is_some() {
        return Err(
            "--figure applies only to table-tennis and throw-game result directories".into(),
        );
    }
    let title = a
        .title
        .as_deref()
        .unwrap_or("Toy cannon: test cost against shots (median, ± std)");
    crate::report::plot::plot(&a.dirs, out, title)?;
    Ok(())
}
