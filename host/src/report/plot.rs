//! The paper's learning-curve figures (Fig. 4, 5, 6) as PNG, drawn with plotters' bitmap backend.
//!
//! Input: directories written by `metaprim cannon` (each with `curve.csv`, optionally
//! `summary.json`). One line per (directory, algo) pair: the median test cost over runs against
//! shots on log-log axes, with ± one standard deviation error bars; a dashed line marks the
//! physical optimum (`optimum_mean` of the first summary found). Shot count 0 (the initial
//! policy) cannot be shown on a log axis and is skipped, as the paper skips its first rollouts.
//! Text uses the DejaVu Sans font shipped in `host/assets/` (plotters' `ab_glyph` backend needs
//! a font registered at run time; nothing is read from the system).

use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Registers the bundled font as plotters' "sans-serif" (idempotent; every figure calls it).
pub(crate) fn register_bundled_font() {
    let _ = register_font("sans-serif", FontStyle::Normal, FONT);
}

/// One line of a figure: per x value (shots, or rollouts for the darts), the (centre, standard
/// deviation) over runs: the median for the cannon figures, the mean for Fig. 9.
#[derive(Clone, Debug, PartialEq)]
pub struct Line {
    /// Legend text.
    pub label: String,
    /// (x, centre, std) sorted by x.
    pub points: Vec<(u64, f64, f64)>,
}

/// Mean and (population) standard deviation of `v`; NaN for an empty slice.
pub(crate) fn mean_std(v: &[f64]) -> (f64, f64) {
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64;
    (mean, var.sqrt())
}

/// The lines of every directory in `dirs`, read by `read`; a label that an earlier directory
/// already used gets the directory's name appended for the legend.
pub(crate) fn lines_of(
    dirs: &[PathBuf],
    read: impl Fn(&Path) -> Result<Vec<Line>, String>,
) -> Result<Vec<Line>, String> {
    let mut lines: Vec<Line> = Vec::new();
    for d in dirs {
        let name = d
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        for mut l in read(d)? {
            if !l.label.contains(&name) && lines.iter().any(|x| x.label == l.label) {
                l.label = format!("{} ({name})", l.label);
            }
            lines.push(l);
        }
    }
    Ok(lines)
}

/// Reads `dir/curve.csv` (header `header`, rows of `cols` comma-separated fields, field 0 the
/// algo; `[run, x, cost]` the columns of the run, the x value and the cost) into one [`Line`]
/// per algo: per x, `centre` of the runs' mean costs there, and their standard deviation.
/// Errors name the file and line.
pub(crate) fn read_curve(
    dir: &Path,
    header: &str,
    cols: usize,
    [run_col, x_col, cost_col]: [usize; 3],
    centre: fn(&[f64]) -> f64,
) -> Result<Vec<Line>, String> {
    let path = dir.join("curve.csv");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut it = text.lines();
    if it.next().map(str::trim) != Some(header) {
        return Err(format!("{}: expected header {header}", path.display()));
    }
    // algo -> x -> run -> costs
    type PerRun = BTreeMap<u64, Vec<f64>>;
    let mut by: BTreeMap<String, BTreeMap<u64, PerRun>> = BTreeMap::new();
    for (i, line) in it.enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        let bad = || format!("{}:{}: malformed row {line:?}", path.display(), i + 2);
        if f.len() != cols {
            return Err(bad());
        }
        let run: u64 = f[run_col].parse().map_err(|_| bad())?;
        let x: u64 = f[x_col].parse().map_err(|_| bad())?;
        let cost: f64 = f[cost_col].parse().map_err(|_| bad())?;
        if !cost.is_finite() {
            return Err(bad());
        }
        by.entry(f[0].to_string())
            .or_default()
            .entry(x)
            .or_default()
            .entry(run)
            .or_default()
            .push(cost);
    }
    if by.is_empty() {
        return Err(format!("{}: no data rows", path.display()));
    }
    Ok(by
        .into_iter()
        .map(|(label, m)| Line {
            label,
            points: m
                .into_iter()
                .map(|(x, runs)| {
                    let v: Vec<f64> = runs.values().map(|c| mean_std(c).0).collect();
                    (x, centre(&v), mean_std(&v).1)
                })
                .collect(),
        })
        .collect())
}

/// Reads the curve of a `metaprim cannon` directory into one [`Line`] per algo: per number of
/// shots, the median test cost over runs and its standard deviation.
pub fn read_lines(dir: &Path) -> Result<Vec<Line>, String> {
    read_curve(dir, "algo,run,shots,test_cost", 4, [1, 2, 3], |v| {
        super::median(v).unwrap_or(f64::NAN)
    })
}

fn optimum_of(dir: &Path) -> Option<f64> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v["optimum_mean"].as_f64()
}

/// Draws the figure of `dirs` into `out` (PNG). Lines of different directories with the same
/// algo name get the directory name appended to the legend.
pub fn plot(dirs: &[PathBuf], out: &Path, title: &str) -> Result<(), String> {
    if dirs.is_empty() {
        return Err("plot needs at least one result directory".into());
    }
    let lines = lines_of(dirs, read_lines)?;
    let optimum = dirs.iter().find_map(|d| optimum_of(d));
    draw(&lines, optimum, out, title).map_err(|e| format!("plot {}: {e}", out.display()))
}

fn draw(
    lines: &[Line],
    optimum: Option<f64>,
    out: &Path,
    title: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    // Registering twice is harmless; an invalid font would be a build defect.
    register_bundled_font();
    let pts = lines
        .iter()
        .flat_map(|l| l.points.iter().filter(|p| p.0 > 0));
    let (mut xmax, mut ymin, mut ymax) = (1.0f64, f64::INFINITY, 0.0f64);
    for p in pts {
        xmax = xmax.max(p.0 as f64);
        ymin = ymin.min(p.1);
        ymax = ymax.max(p.1 + p.2);
    }
    if let Some(o) = optimum {
        ymin = ymin.min(o);
    }
    if !(ymin.is_finite() && ymin > 0.0 && ymax > 0.0) {
        return Err("no positive costs at shot counts > 0 to draw".into());
    }
    let (ymin, ymax) = (ymin * 0.8, ymax * 1.25);
    let root = BitMapBackend::new(out, (1100, 750)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 26))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d((1.0f64..xmax * 1.1).log_scale(), (ymin..ymax).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("shots (log)")
        .y_desc("mean test cost of the mean policy (log)")
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .draw()?;
    for (i, l) in lines.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        let p: Vec<&(u64, f64, f64)> = l.points.iter().filter(|p| p.0 > 0).collect();
        chart
            .draw_series(LineSeries::new(
                p.iter().map(|q| (q.0 as f64, q.1)),
                color.stroke_width(2),
            ))?
            .label(l.label.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 25, y)], color.stroke_width(3))
            });
        let step = (p.len() / 20).max(1);
        chart.draw_series(
            p.iter()
                .enumerate()
                .filter(|(j, _)| j % step == (i % step))
                .map(|(_, q)| {
                    let lo = (q.1 - q.2).max(ymin);
                    ErrorBar::new_vertical(q.0 as f64, lo, q.1, q.1 + q.2, color.stroke_width(1), 6)
                }),
        )?;
    }
    if let Some(o) = optimum {
        chart
            .draw_series(DashedLineSeries::new(
                vec![(1.0, o), (xmax * 1.1, o)],
                8,
                6,
                BLACK.stroke_width(1),
            ))?
            .label("physical optimum")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 25, y)], BLACK));
    }
    chart
        .configure_series_labels()
        .label_font(("sans-serif", 16))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;
    root.present()?;
    Ok(())
}
