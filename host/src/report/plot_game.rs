//! Figures of the ball-throwing game (paper sec. 3.4) from `metaprim throw-game` directories:
//!
//! - Fig. 19 (simulation) and Fig. 22 (BioRob): the probability of the intended outcome,
//!   P(target b hit | aim at b), per behaviour over the throws, mean ± std over runs, from
//!   `probs.csv` (the matrix each decision used). A run's throws end with its last game, so at
//!   throw k the mean is over the runs that made k + 1 throws; the figure stops where fewer than
//!   half the runs are left (and says so in its x label).
//! - Fig. 20: the final score and the throws per game over the games, mean ± std over runs, from
//!   `games.csv`, in two panels.

use super::plot::{mean_std, register_bundled_font};
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;

/// Header of a throw-game `curve.csv`.
pub const CURVE_HEADER: &str = metaprim_study::registry::THROW_GAME_CURVE_HEADER;
const PROBS_HEADER: &str = "run,throw,behaviour,outcome,p";
const GAMES_HEADER: &str = "run,game,final_score,throws,busted";

/// One curve: (x, mean, std) sorted by x.
type Curve = Vec<(f64, f64, f64)>;

/// The rows of `dir/name` after checking its header: each row's fields parsed as numbers.
/// Errors name the file and line.
fn rows(dir: &Path, name: &str, header: &str, cols: usize) -> Result<Vec<Vec<f64>>, String> {
    let path = dir.join(name);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut it = text.lines();
    if it.next().map(str::trim) != Some(header) {
        return Err(format!("{}: expected header {header}", path.display()));
    }
    let mut out = Vec::new();
    for (i, line) in it.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let v: Result<Vec<f64>, _> = line.split(',').map(|f| f.trim().parse::<f64>()).collect();
        match v {
            Ok(v) if v.len() == cols && v.iter().all(|x| x.is_finite()) => out.push(v),
            _ => {
                return Err(format!(
                    "{}:{}: expected {cols} numbers, got {line:?}",
                    path.display(),
                    i + 2
                ))
            }
        }
    }
    Ok(out)
}

/// Per behaviour 1..3: P(intended) over the throws, mean ± std over the runs that reached each
/// throw, up to the last throw at least half the runs reached. Also returns the number of runs.
pub fn intended_curves(dir: &Path) -> Result<([Curve; 3], usize), String> {
    let rows = rows(dir, "probs.csv", PROBS_HEADER, 5)?;
    // (behaviour, throw) -> per run p
    let mut by: BTreeMap<(u8, u64), Vec<f64>> = BTreeMap::new();
    let mut runs = std::collections::BTreeSet::new();
    for r in &rows {
        let (run, throw, b, o, p) = (r[0] as u64, r[1] as u64, r[2] as u8, r[3] as u8, r[4]);
        runs.insert(run);
        if b == o && (1..=3).contains(&b) {
            by.entry((b, throw)).or_default().push(p);
        }
    }
    let n = runs.len();
    if n == 0 {
        return Err(format!("{}: no rows", dir.join("probs.csv").display()));
    }
    let mut curves: [Curve; 3] = Default::default();
    for ((b, throw), ps) in &by {
        if 2 * ps.len() >= n {
            let (m, s) = mean_std(ps);
            curves[usize::from(*b) - 1].push((*throw as f64, m, s));
        }
    }
    Ok((curves, n))
}

/// Final score and throws per game over the games (games from 1), mean ± std over runs.
pub fn game_curves(dir: &Path) -> Result<(Curve, Curve, usize), String> {
    let rows = rows(dir, "games.csv", GAMES_HEADER, 5)?;
    let mut by: BTreeMap<u64, (Vec<f64>, Vec<f64>)> = BTreeMap::new();
    let mut runs = std::collections::BTreeSet::new();
    for r in &rows {
        runs.insert(r[0] as u64);
        let e = by.entry(r[1] as u64).or_default();
        e.0.push(r[2]);
        e.1.push(r[3]);
    }
    if by.is_empty() {
        return Err(format!("{}: no rows", dir.join("games.csv").display()));
    }
    let mut score = Vec::new();
    let mut throws = Vec::new();
    for (g, (s, t)) in &by {
        let (ms, ss) = mean_std(s);
        let (mt, st) = mean_std(t);
        score.push((*g as f64 + 1.0, ms, ss));
        throws.push((*g as f64 + 1.0, mt, st));
    }
    Ok((score, throws, runs.len()))
}

/// Draws Fig. 19/22 of `dir` into `out`.
pub fn plot_intended(dir: &Path, out: &Path, title: &str) -> Result<(), String> {
    let (curves, n) = intended_curves(dir)?;
    draw_intended(&curves, n, out, title).map_err(|e| format!("plot {}: {e}", out.display()))
}

/// Draws Fig. 20 of `dir` into `out`.
pub fn plot_games(dir: &Path, out: &Path, title: &str) -> Result<(), String> {
    let (score, throws, n) = game_curves(dir)?;
    draw_games(&score, &throws, n, out, title).map_err(|e| format!("plot {}: {e}", out.display()))
}

const COLORS: [RGBColor; 3] = [
    RGBColor(220, 30, 30),
    RGBColor(30, 140, 30),
    RGBColor(30, 60, 220),
];

fn draw_intended(
    curves: &[Curve; 3],
    runs: usize,
    out: &Path,
    title: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    register_bundled_font();
    let xmax = curves
        .iter()
        .flat_map(|c| c.iter().map(|p| p.0))
        .fold(1.0f64, f64::max);
    let root = BitMapBackend::new(out, (1000, 650)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(20)
        .margin_right(35)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0f64..xmax, 0.0f64..1.05f64)?;
    chart
        .configure_mesh()
        .x_desc(format!(
            "number of throws (mean ± std over the runs still playing, {runs} runs, drawn while at least half are)"
        ))
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_desc("probability of the intended outcome")
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 16))
        .draw()?;
    for (b, c) in curves.iter().enumerate() {
        let color = COLORS[b];
        chart
            .draw_series(LineSeries::new(
                c.iter().map(|p| (p.0, p.1)),
                color.stroke_width(2),
            ))?
            .label(format!("aim at target {}", b + 1))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 25, y)], color.stroke_width(3))
            });
        let step = (c.len() / 20).max(1);
        chart.draw_series(
            c.iter()
                .enumerate()
                .filter(|(j, _)| j % step == b % step)
                .map(|(_, p)| {
                    ErrorBar::new_vertical(
                        p.0,
                        (p.1 - p.2).max(0.0),
                        p.1,
                        (p.1 + p.2).min(1.0),
                        color,
                        6,
                    )
                }),
        )?;
    }
    super::plot::legend(&mut chart, 16, SeriesLabelPosition::LowerRight)?;
    root.present()?;
    Ok(())
}

fn draw_games(
    score: &Curve,
    throws: &Curve,
    runs: usize,
    out: &Path,
    title: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    register_bundled_font();
    let gmax = score.iter().map(|p| p.0).fold(1.0f64, f64::max) + 0.5;
    let tmax = throws
        .iter()
        .map(|p| p.1 + p.2)
        .fold(5.0f64, f64::max)
        .min(1e6);
    let root = BitMapBackend::new(out, (1000, 800)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 22))?;
    let panels = root.split_evenly((2, 1));
    for (i, (panel, curve)) in panels.iter().zip([score, throws]).enumerate() {
        let (ylo, yhi, desc) = if i == 0 {
            (-10.5f64, 10.5f64, "final score of the game (−10 = bust)")
        } else {
            (0.0, tmax * 1.05, "throws in the game")
        };
        let mut chart = ChartBuilder::on(panel)
            .margin(15)
            .margin_right(35)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(0.5f64..gmax, ylo..yhi)?;
        chart
            .configure_mesh()
            .x_desc(format!("game (mean ± std over {runs} runs)"))
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_desc(desc)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 16))
            .draw()?;
        let color = COLORS[2 * i];
        chart.draw_series(LineSeries::new(
            curve.iter().map(|p| (p.0, p.1)),
            color.stroke_width(2),
        ))?;
        chart.draw_series(curve.iter().map(|p| {
            ErrorBar::new_vertical(
                p.0,
                (p.1 - p.2).max(ylo),
                p.1,
                (p.1 + p.2).min(yhi),
                color,
                8,
            )
        }))?;
    }
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curves_from_small_files_and_errors_name_the_file() {
        let d = std::env::temp_dir().join(format!("metaprim-plot-game-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("curve.csv"), format!("{CURVE_HEADER}\n")).unwrap();
        assert!(metaprim_study::registry::of_dir(&d).map(|t| t.name) == Some("throw-game"));
        let mut probs = format!("{PROBS_HEADER}\n");
        // Two runs; run 1 stops after throw 0. Behaviour 1's intended p: run 0 0.2, 0.4; run 1 0.6.
        for (run, throw, p) in [(0, 0, 0.2), (0, 1, 0.4), (1, 0, 0.6)] {
            for b in 1..=3 {
                for o in 0..4 {
                    let v = if b == 1 && o == 1 { p } else { 0.1 };
                    probs.push_str(&format!("{run},{throw},{b},{o},{v}\n"));
                }
            }
        }
        std::fs::write(d.join("probs.csv"), &probs).unwrap();
        let (c, n) = intended_curves(&d).unwrap();
        assert_eq!(n, 2);
        assert_eq!(c[0].len(), 2);
        assert!((c[0][0].1 - 0.4).abs() < 1e-12 && (c[0][0].2 - 0.2).abs() < 1e-12);
        assert!((c[0][1].1 - 0.4).abs() < 1e-12 && c[0][1].2 == 0.0);
        std::fs::write(
            d.join("games.csv"),
            format!("{GAMES_HEADER}\n0,0,8,20,0\n1,0,-10,5,1\n0,1,10,4,0\n1,1,10,6,0\n"),
        )
        .unwrap();
        let (s, t, n) = game_curves(&d).unwrap();
        assert_eq!(n, 2);
        let close = |a: (f64, f64, f64), b: (f64, f64, f64)| {
            (a.0 - b.0).abs() + (a.1 - b.1).abs() + (a.2 - b.2).abs() < 1e-9
        };
        assert!(close(s[0], (1.0, -1.0, 9.0)), "{:?}", s[0]);
        assert!(close(t[1], (2.0, 5.0, 1.0)), "{:?}", t[1]);
        let out = d.join("fig19.png");
        plot_intended(&d, &out, "test").unwrap();
        plot_games(&d, &d.join("fig20.png"), "test").unwrap();
        assert!(std::fs::metadata(&out).unwrap().len() > 1000);
        std::fs::write(d.join("games.csv"), format!("{GAMES_HEADER}\n0,0,x,1,0\n")).unwrap();
        let e = game_curves(&d).unwrap_err();
        assert!(e.contains("games.csv:2"), "{e}");
        std::fs::write(d.join("probs.csv"), "wrong\n").unwrap();
        assert!(intended_curves(&d).unwrap_err().contains("expected header"));
        let _ = std::fs::remove_dir_all(&d);
    }
}
