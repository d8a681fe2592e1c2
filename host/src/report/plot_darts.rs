//! Dart figures as PNG: the paper's Fig. 9 (game cost against rollouts) from `metaprim darts`
//! directories, and a picture of one simulated throw (arm poses and the dart's path, to check
//! against the paper's Fig. 7).
//!
//! Fig. 9: per (directory, algo) one line, at each game (every `eval_every` rollouts) the mean
//! over runs of the game's mean cost (21 throws, one per field), with ± one standard deviation
//! over runs as error bars; linear axes as in the paper.

use metaprim_study::darts::DartGame;
use metaprim_study::Evaluation;

const CURVE_HEADER: &str = DartGame::CURVE_HEADER;
use super::plot::{lines_of, mean_std, read_curve, register_bundled_font, Line as GameLine};
use metaprim_tasks::darts::{ThrowOutcome, BOARD_RADIUS_M};
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Reads a darts `curve.csv` into one line per algo: per game, the mean over runs of the game's
/// mean cost and its standard deviation. Errors name the file and line.
pub fn read_game_lines(dir: &Path) -> Result<Vec<GameLine>, String> {
    read_curve(dir, CURVE_HEADER, 6, [1, 2, 4], |v| mean_std(v).0)
}

/// Draws Fig. 9 of `dirs` into `out`.
pub fn plot(dirs: &[PathBuf], out: &Path, title: &str) -> Result<(), String> {
    let lines = lines_of(dirs, read_game_lines)?;
    if lines.is_empty() {
        return Err("plot needs at least one darts result directory".into());
    }
    draw_fig9(&lines, out, title).map_err(|e| format!("plot {}: {e}", out.display()))
}

fn draw_fig9(
    lines: &[GameLine],
    out: &Path,
    title: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    register_bundled_font();
    let (mut xmax, mut ymax) = (1.0f64, 0.0f64);
    for p in lines.iter().flat_map(|l| &l.points) {
        xmax = xmax.max(p.0 as f64);
        ymax = ymax.max(p.1 + p.2);
    }
    if !(ymax.is_finite() && ymax > 0.0) {
        return Err("no finite costs to draw".into());
    }
    let root = BitMapBackend::new(out, (1000, 650)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 24))
        .margin(20)
        .margin_right(35)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0f64..xmax, 0.0f64..(ymax * 1.05).min(f64::MAX))?;
    chart
        .configure_mesh()
        .x_desc("number of rollouts")
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_desc("average cost of a game of Around the Clock")
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .draw()?;
    for (i, l) in lines.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        chart
            .draw_series(LineSeries::new(
                l.points.iter().map(|q| (q.0 as f64, q.1)),
                color.stroke_width(2),
            ))?
            .label(l.label.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 25, y)], color.stroke_width(3))
            });
        let step = (l.points.len() / 25).max(1);
        chart.draw_series(
            l.points
                .iter()
                .enumerate()
                .filter(|(j, _)| j % step == (i % step))
                .map(|(_, q)| {
                    let x = q.0 as f64;
                    ErrorBar::new_vertical(x, (q.1 - q.2).max(0.0), q.1, q.1 + q.2, color, 6)
                }),
        )?;
    }
    super::plot::legend(&mut chart, 16, SeriesLabelPosition::UpperRight)?;
    root.present()?;
    Ok(())
}

/// Draws one simulated throw: the arm's links every few frames (darker later), the hand's and
/// the dart's paths, the release point, the wall and the board, in the throwing plane (`x`
/// horizontal from the yaw axis, `z` up; equal scales).
pub fn draw_throw(
    outcome: &ThrowOutcome,
    wall_x_m: f64,
    board_height_m: f64,
    out: &Path,
    title: &str,
) -> Result<(), String> {
    draw_throw_inner(outcome, wall_x_m, board_height_m, out, title)
        .map_err(|e| format!("picture {}: {e}", out.display()))
}

fn draw_throw_inner(
    o: &ThrowOutcome,
    wall_x: f64,
    board_z: f64,
    out: &Path,
    title: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    register_bundled_font();
    if o.trace.is_empty() {
        return Err("the throw has no recorded frames".into());
    }
    let (x0, x1) = (-1.0f64, wall_x + 0.2);
    let (z0, z1) = (0.0f64, 2.2f64);
    let w = 900u32;
    let h = ((w as f64 - 60.0) * (z1 - z0) / (x1 - x0) + 80.0) as u32;
    let root = BitMapBackend::new(out, (w, h)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(45)
        .build_cartesian_2d(x0..x1, z0..z1)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x from the yaw axis, m")
        .y_desc("height above the floor, m")
        .label_style(("sans-serif", 12))
        .draw()?;
    // Floor, wall, board.
    chart.draw_series(LineSeries::new(vec![(x0, 0.0), (x1, 0.0)], BLACK))?;
    chart.draw_series(LineSeries::new(
        vec![(wall_x, 0.0), (wall_x, z1)],
        RGBColor(120, 120, 120).stroke_width(2),
    ))?;
    chart.draw_series(LineSeries::new(
        vec![
            (wall_x, board_z - BOARD_RADIUS_M),
            (wall_x, board_z + BOARD_RADIUS_M),
        ],
        RGBColor(200, 30, 30).stroke_width(6),
    ))?;
    // Arm poses until release and a little after.
    let rel = o
        .trace
        .iter()
        .position(|f| f.released)
        .unwrap_or(o.trace.len());
    let n = o.trace.len();
    let poses: Vec<usize> = (0..n).filter(|&i| i % 8 == 0 && i <= rel + 16).collect();
    let np = poses.len().max(1);
    for (k, &i) in poses.iter().enumerate() {
        let shade = 210 - (170 * k / np) as u8;
        let c = RGBColor(shade, shade, 255);
        let pts: Vec<(f64, f64)> = o.trace[i].arm.iter().map(|p| (p[0], p[1])).collect();
        chart.draw_series(LineSeries::new(pts, c.stroke_width(3)))?;
    }
    // Hand path and dart path.
    chart.draw_series(LineSeries::new(
        o.trace[..rel.min(n)]
            .iter()
            .map(|f| (f.arm[3][0], f.arm[3][1])),
        RGBColor(0, 0, 120).stroke_width(1),
    ))?;
    chart.draw_series(LineSeries::new(
        o.trace[rel.min(n - 1)..]
            .iter()
            .map(|f| (f.dart[0], f.dart[1])),
        RGBColor(0, 140, 0).stroke_width(2),
    ))?;
    if rel < n {
        let p = o.trace[rel].dart;
        chart.draw_series(std::iter::once(Circle::new(
            (p[0], p[1]),
            5,
            RGBColor(230, 120, 0).filled(),
        )))?;
    }
    root.present()?;
    Ok(())
}
