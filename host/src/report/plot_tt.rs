//! Table-tennis figures as PNG: the paper's Fig. 15 and Fig. 14 and a Fig. 12-like picture from
//! `metaprim table-tennis` directories.
//!
//! Fig. 15: two panels over learning episodes, per (directory, algo) one line: above, the hit
//! rate on the 25 evaluation serves; below, their mean cost c = ‖b(t_hit) − p(t_hit)‖ in m. At
//! each evaluation (every 50 episodes, episode 0 the five demonstrations alone) the mean over
//! runs, with ± one standard deviation over runs as error bars; linear axes as in the paper.
//!
//! Fig. 14 (`--figure 14`, from `fig14.csv`): the learned t_hit against the ball's velocity
//! towards the robot at the net, each run's line the mean of 100 sweeps from the serve
//! distribution (see [`metaprim_study::table_tennis::Fig14`]); per directory the mean over
//! runs with ± one standard deviation over runs.
//!
//! Fig. 12 (`--figure 12`, from `fig12.csv`): run 0's learned forehands for four test serves
//! ([`plot_fig12`]).

use super::plot::{lines_of, mean_std, read_curve, register_bundled_font, Line};
use metaprim_study::table_tennis::TtEval;
use metaprim_study::Evaluation;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

const CURVE_HEADER: &str = TtEval::CURVE_HEADER;

/// Reads a table-tennis `curve.csv` into (hit-rate lines, mean-cost lines), one per algo: per
/// evaluation the mean over runs and its standard deviation. Errors name the file and line.
pub fn read_tt_lines(dir: &Path) -> Result<(Vec<Line>, Vec<Line>), String> {
    let mean = |v: &[f64]| mean_std(v).0;
    Ok((
        read_curve(dir, CURVE_HEADER, 6, [1, 2, 3], mean)?,
        read_curve(dir, CURVE_HEADER, 6, [1, 2, 5], mean)?,
    ))
}

/// Draws Fig. 15 of `dirs` into `out`.
pub fn plot(dirs: &[PathBuf], out: &Path, title: &str) -> Result<(), String> {
    let hits = lines_of(dirs, |d| read_tt_lines(d).map(|l| l.0))?;
    let costs = lines_of(dirs, |d| read_tt_lines(d).map(|l| l.1))?;
    if hits.is_empty() {
        return Err("plot needs at least one table-tennis result directory".into());
    }
    draw_fig15(&hits, &costs, out, title).map_err(|e| format!("plot {}: {e}", out.display()))
}

fn draw_fig15(
    hits: &[Line],
    costs: &[Line],
    out: &Path,
    title: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    register_bundled_font();
    let xmax = hits
        .iter()
        .flat_map(|l| &l.points)
        .fold(1.0f64, |m, p| m.max(p.0 as f64));
    let cmax = costs
        .iter()
        .flat_map(|l| &l.points)
        .fold(0.0f64, |m, p| m.max(p.1 + p.2));
    if !(cmax.is_finite() && cmax > 0.0) {
        return Err("no finite positive costs to draw".into());
    }
    let root = BitMapBackend::new(out, (1000, 900)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 24))?;
    let (top, bottom) = root.split_vertically(430);
    for (area, lines, ymax, desc) in [
        (&top, hits, 1.05, "hit rate on the 25 evaluation serves"),
        (&bottom, costs, cmax * 1.05, "mean cost ‖b − p‖ at t_hit, m"),
    ] {
        let mut chart = ChartBuilder::on(area)
            .margin(15)
            .margin_right(35)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0f64..xmax, 0.0f64..ymax)?;
        chart
            .configure_mesh()
            .x_desc("learning episodes")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_desc(desc)
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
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
            chart.draw_series(l.points.iter().map(|q| {
                let x = q.0 as f64;
                ErrorBar::new_vertical(x, (q.1 - q.2).max(0.0), q.1, q.1 + q.2, color, 6)
            }))?;
        }
        super::plot::legend(&mut chart, 15, SeriesLabelPosition::MiddleRight)?;
    }
    root.present()?;
    Ok(())
}

/// Reads `dir/fig14.csv` into one line: per velocity (m/s) the mean over runs of t_hit (s) and
/// its standard deviation over runs. Errors name the file and line.
pub fn read_fig14(dir: &Path) -> Result<Vec<(f64, f64, f64)>, String> {
    let path = dir.join("fig14.csv");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut it = text.lines();
    if it.next().map(str::trim) != Some("run,v_towards_robot_m_s,t_hit_s") {
        return Err(format!(
            "{}: expected header run,v_towards_robot_m_s,t_hit_s",
            path.display()
        ));
    }
    // The velocity's bits (positive finite values order as their bits) -> t_hit per run.
    let mut by: std::collections::BTreeMap<u64, Vec<f64>> = Default::default();
    for (i, line) in it.enumerate() {
        let bad = || format!("{}:{}: malformed row {line:?}", path.display(), i + 2);
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 3 || f[0].parse::<u64>().is_err() {
            return Err(bad());
        }
        let v: f64 = f[1].parse().map_err(|_| bad())?;
        let t: f64 = f[2].parse().map_err(|_| bad())?;
        if !(v.is_finite() && v > 0.0 && t.is_finite()) {
            return Err(bad());
        }
        by.entry(v.to_bits()).or_default().push(t);
    }
    if by.is_empty() {
        return Err(format!("{}: no data rows", path.display()));
    }
    Ok(by
        .into_iter()
        .map(|(v, t)| {
            let (m, sd) = mean_std(&t);
            (f64::from_bits(v), m, sd)
        })
        .collect())
}

/// Draws Fig. 14 of `dirs` into `out`.
pub fn plot_fig14(dirs: &[PathBuf], out: &Path, title: &str) -> Result<(), String> {
    let mut lines = Vec::new();
    for d in dirs {
        let name = d
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        lines.push((name, read_fig14(d)?));
    }
    if lines.is_empty() {
        return Err("plot needs at least one table-tennis result directory".into());
    }
    draw_fig14(&lines, out, title).map_err(|e| format!("plot {}: {e}", out.display()))
}

/// One Fig. 14 line: its label and (velocity, mean t_hit, std) points.
type Fig14Line = (String, Vec<(f64, f64, f64)>);

fn draw_fig14(
    lines: &[Fig14Line],
    out: &Path,
    title: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    register_bundled_font();
    let pts = lines.iter().flat_map(|l| &l.1);
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in pts {
        (x0, x1) = (x0.min(p.0), x1.max(p.0));
        (y0, y1) = (y0.min(p.1 - p.2), y1.max(p.1 + p.2));
    }
    let pad = ((y1 - y0) * 0.1).max(0.005);
    let (y0, y1) = (y0 - pad, y1 + pad);
    let x1 = if x1 > x0 { x1 } else { x0 + 1.0 };
    let root = BitMapBackend::new(out, (900, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(20)
        .margin_right(35)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("velocity of the ball towards the robot at the net, m/s")
        .y_desc("learned t_hit, s after the net")
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .draw()?;
    for (i, (label, p)) in lines.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        chart
            .draw_series(LineSeries::new(
                p.iter().map(|q| (q.0, q.1)),
                color.stroke_width(2),
            ))?
            .label(label.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 25, y)], color.stroke_width(3))
            });
        chart.draw_series(
            p.iter()
                .map(|q| ErrorBar::new_vertical(q.0, q.1 - q.2, q.1, q.1 + q.2, color, 6)),
        )?;
    }
    super::plot::legend(&mut chart, 15, SeriesLabelPosition::UpperRight)?;
    root.present()?;
    Ok(())
}

/// One stroke of `fig12.csv`: (hit, arm points, ball path).
type Stroke12 = (bool, Vec<[f64; 3]>, Vec<[f64; 3]>);

/// Reads run 0's strokes of `dir/fig12.csv`. Errors name the file and line.
pub fn read_fig12(dir: &Path) -> Result<Vec<Stroke12>, String> {
    let path = dir.join("fig12.csv");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut it = text.lines();
    let header = "run,stroke,hit,kind,k,x_m,y_m,z_m";
    if it.next().map(str::trim) != Some(header) {
        return Err(format!("{}: expected header {header}", path.display()));
    }
    let mut strokes: Vec<Stroke12> = Vec::new();
    for (i, line) in it.enumerate() {
        let bad = || format!("{}:{}: malformed row {line:?}", path.display(), i + 2);
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 8 {
            return Err(bad());
        }
        let run: u64 = f[0].parse().map_err(|_| bad())?;
        let stroke: usize = f[1].parse().map_err(|_| bad())?;
        let mut p = [0.0f64; 3];
        for (d, v) in p.iter_mut().enumerate() {
            *v = f[5 + d].parse().map_err(|_| bad())?;
            if !v.is_finite() {
                return Err(bad());
            }
        }
        if run != 0 {
            continue;
        }
        // At most 16 strokes (the study writes 4), in order.
        if stroke > strokes.len() || stroke >= 16 {
            return Err(bad());
        }
        if stroke == strokes.len() {
            strokes.push((f[2] == "1", Vec::new(), Vec::new()));
        }
        match f[3] {
            "arm" => strokes[stroke].1.push(p),
            "ball" => strokes[stroke].2.push(p),
            "normal" => {}
            _ => return Err(bad()),
        }
    }
    if strokes.is_empty() {
        return Err(format!("{}: no strokes of run 0", path.display()));
    }
    Ok(strokes)
}

/// Draws the Fig. 12-like picture of `dir` (run 0's learned forehands) into `out`: a top view
/// (x across, y along the table) and a side view (y, height), each stroke's arm at t_hit as a
/// thick polyline ending at the paddle's centre (a dot of the paddle's radius), its ball's path
/// as a thin line of the same colour; the table's outline and the net in grey.
pub fn plot_fig12(dir: &Path, out: &Path, title: &str) -> Result<(), String> {
    let strokes = read_fig12(dir)?;
    draw_fig12(&strokes, out, title).map_err(|e| format!("plot {}: {e}", out.display()))
}

fn draw_fig12(
    strokes: &[Stroke12],
    out: &Path,
    title: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    use metaprim_tasks::table_tennis::table::{
        NET_HEIGHT_M, ROBOT_END_Y_M, TABLE_HEIGHT_M, TABLE_WIDTH_M,
    };
    register_bundled_font();
    let root = BitMapBackend::new(out, (1300, 650)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 22))?;
    let (left, right) = root.split_horizontally(650);
    let grey = RGBColor(150, 150, 150);
    let hw = 0.5 * TABLE_WIDTH_M;
    // (area, horizontal axis index, vertical axis index, ranges, labels)
    for (area, (hx, vx), (xr, yr), (xd, yd)) in [
        (
            &left,
            (0usize, 1usize),
            ((-0.9, 1.1), (-2.5, 0.3)),
            ("x across, m", "y along the table, m"),
        ),
        (
            &right,
            (1, 2),
            ((-2.5, 0.3), (0.0, 2.0)),
            ("y along the table, m", "height, m"),
        ),
    ] {
        let mut chart = ChartBuilder::on(area)
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(xd)
            .y_desc(yd)
            .label_style(("sans-serif", 13))
            .draw()?;
        if hx == 0 {
            let e = ROBOT_END_Y_M;
            chart.draw_series(LineSeries::new(
                vec![(-hw, e), (hw, e), (hw, -e), (-hw, -e), (-hw, e)],
                grey.stroke_width(2),
            ))?;
            chart.draw_series(LineSeries::new(vec![(-hw, 0.0), (hw, 0.0)], grey))?;
        } else {
            let (e, z) = (ROBOT_END_Y_M, TABLE_HEIGHT_M);
            chart.draw_series(LineSeries::new(vec![(e, z), (-e, z)], grey.stroke_width(3)))?;
            chart.draw_series(LineSeries::new(
                vec![(0.0, z), (0.0, z + NET_HEIGHT_M)],
                grey.stroke_width(2),
            ))?;
        }
        for (i, (hit, arm, ball)) in strokes.iter().enumerate() {
            let c = Palette99::pick(i).to_rgba();
            let pr = |p: &[f64; 3]| (p[hx], p[vx]);
            chart
                .draw_series(LineSeries::new(ball.iter().map(pr), c.stroke_width(1)))?
                .label(format!(
                    "stroke {i} ({})",
                    if *hit { "hit" } else { "miss" }
                ))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 25, y)], c.stroke_width(3))
                });
            chart.draw_series(LineSeries::new(arm.iter().map(pr), c.stroke_width(4)))?;
            if let Some(p) = arm.last() {
                chart.draw_series(std::iter::once(Circle::new(pr(p), 6, c.filled())))?;
            }
        }
        super::plot::legend(&mut chart, 13, SeriesLabelPosition::UpperRight)?;
    }
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fig15_is_drawn_and_bad_curves_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path().join("tt");
        std::fs::create_dir(&d).unwrap();
        let rows = "crkr,0,0,0.2,0.1,4e-1\ncrkr,1,0,0.3,0.1,3e-1\ncrkr,0,50,0.9,0.5,2e-2\n\
                    crkr,1,50,1,0.6,1e-2\n";
        std::fs::write(d.join("curve.csv"), format!("{CURVE_HEADER}\n{rows}")).unwrap();
        assert!(metaprim_study::registry::of_dir(&d).map(|t| t.name) == Some("table-tennis"));
        let (h, c) = read_tt_lines(&d).unwrap();
        assert_eq!(h[0].points[1].0, 50);
        assert!((h[0].points[1].1 - 0.95).abs() < 1e-12);
        assert!((c[0].points[0].1 - 0.35).abs() < 1e-12);
        let png = dir.path().join("fig15.png");
        plot(core::slice::from_ref(&d), &png, "Fig. 15").unwrap();
        assert!(std::fs::metadata(&png).unwrap().len() > 0);
        std::fs::write(
            d.join("fig14.csv"),
            "run,v_towards_robot_m_s,t_hit_s\n0,5e0,4.2e-1\n1,5e0,4.4e-1\n0,6e0,3.6e-1\n\
             1,6e0,3.6e-1\n",
        )
        .unwrap();
        let f = read_fig14(&d).unwrap();
        assert_eq!(f.len(), 2);
        assert!((f[0].1 - 0.43).abs() < 1e-12 && (f[0].2 - 0.01).abs() < 1e-12);
        plot_fig14(core::slice::from_ref(&d), &png, "Fig. 14").unwrap();
        std::fs::write(
            d.join("fig12.csv"),
            "run,stroke,hit,kind,k,x_m,y_m,z_m\n0,0,1,arm,0,0,-2.2,0.75\n0,0,1,arm,1,0.3,-1.8,1\n\
             0,0,1,normal,0,0,1,0\n0,0,1,ball,0,0.1,1.6,1.1\n0,0,1,ball,1,0.3,-1.8,1\n\
             1,0,0,arm,0,0,-2.2,0.75\n",
        )
        .unwrap();
        let s = read_fig12(&d).unwrap();
        assert_eq!(s.len(), 1);
        assert!(s[0].0 && s[0].1.len() == 2 && s[0].2.len() == 2);
        plot_fig12(&d, &png, "Fig. 12").unwrap();
        std::fs::write(
            d.join("fig12.csv"),
            "run,stroke,hit,kind,k,x_m,y_m,z_m\n0,5,1,arm,0,0,0,0\n",
        )
        .unwrap();
        assert!(read_fig12(&d).unwrap_err().contains("malformed"));
        std::fs::write(
            d.join("fig14.csv"),
            "run,v_towards_robot_m_s,t_hit_s\n0,-1,2\n",
        )
        .unwrap();
        assert!(read_fig14(&d).unwrap_err().contains("malformed"));
        std::fs::write(
            d.join("curve.csv"),
            format!("{CURVE_HEADER}\ncrkr,0,0,x,1,1\n"),
        )
        .unwrap();
        assert!(plot(&[d], &png, "bad").unwrap_err().contains("malformed"));
    }
}
