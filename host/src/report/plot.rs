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

/// Mean and (population) standard deviation of `v`; NaN for an empty slice. Computed on `v`
/// scaled by its largest magnitude, so any finite values give finite results (two costs of
/// 1e308 have mean 1e308, not the infinity of their plain sum).
pub(crate) fn mean_std(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let s = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if s == 0.0 || !s.is_finite() {
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        return (mean, if s == 0.0 { 0.0 } else { f64::NAN });
    }
    let n = v.len() as f64;
    let mean = v.iter().map(|x| x / s).sum::<f64>() / n;
    let var = v.iter().map(|x| (x / s - mean).powi(2)).sum::<f64>() / n;
    (mean * s, var.sqrt() * s)
}

/// Smallest and largest value a log axis is given: a range reaching the ends of f64 leaves
/// plotters no finite tick spacing (it spun forever at 1.7e308 × 1.25 = ∞), so values beyond
/// are drawn at the edge of the figure.
pub const LOG_AXIS_LIMITS: (f64, f64) = (1e-300, 1e300);

/// The y range of a log axis over centres `ys` (with their upper error bar ends `tops`) and an
/// optional optimum line: the positive finite values with a margin (÷ 1.25, × 1.25), clamped
/// to [`LOG_AXIS_LIMITS`], at least 1 and at most 12 decades wide. `None` when no value is positive and
/// finite. Always finite and positive, with low < high, for any input.
pub fn log_axis_range(
    ys: impl IntoIterator<Item = (f64, f64)>,
    optimum: Option<f64>,
) -> Option<(f64, f64)> {
    let (lo_lim, hi_lim) = LOG_AXIS_LIMITS;
    let ok = |x: f64| x.is_finite() && x > 0.0;
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for (c, top) in ys {
        if ok(c) {
            lo = lo.min(c);
            hi = hi.max(c);
            if ok(top) {
                hi = hi.max(top);
            }
        }
    }
    if let Some(o) = optimum.filter(|&o| ok(o)) {
        lo = lo.min(o);
        hi = hi.max(o);
    }
    if !ok(lo) {
        return None;
    }
    let hi = (hi * 1.25).clamp(lo_lim * 100.0, hi_lim);
    // At most 12 decades: plotters' log-axis ticks took forever over ~600 (5e-324 to 1e300).
    let lo = (lo / 1.25).max(hi / 1e12).clamp(lo_lim, hi / 10.0);
    Some((lo, hi))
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
    columns: [usize; 3],
    centre: fn(&[f64]) -> f64,
) -> Result<Vec<Line>, String> {
    read_csv(&dir.join("curve.csv"), header, cols, columns, centre)
}

/// [`read_curve`] of any file `path` of that form.
pub(crate) fn read_csv(
    path: &Path,
    header: &str,
    cols: usize,
    [run_col, x_col, cost_col]: [usize; 3],
    centre: fn(&[f64]) -> f64,
) -> Result<Vec<Line>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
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

/// Reads the `impact.csv` of a `metaprim cannon` directory into one [`Line`] per algo: per
/// number of shots, the median over runs of the mean squared impact error on the test set.
pub fn read_impact_lines(dir: &Path) -> Result<Vec<Line>, String> {
    read_csv(
        &dir.join("impact.csv"),
        metaprim_study::cannon::IMPACT_HEADER,
        4,
        [1, 2, 3],
        |v| super::median(v).unwrap_or(f64::NAN),
    )
}

/// Draws the series legend every figure uses: `size`-point labels on a translucent white box
/// with a black border at `position`.
pub fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    size: u32,
    position: SeriesLabelPosition,
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .label_font(("sans-serif", size))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(position)
        .draw()?;
    Ok(())
}

/// Draws Fig. 4's squared-error panel of `dirs` (their `impact.csv`) into `out`: the median
/// squared impact error (b_x − s_x)² of the mean policy on the test set against shots, log-log.
/// Returns the lines (for the closing report of `metaprim plot`).
pub fn plot_impact(dirs: &[PathBuf], out: &Path, title: &str) -> Result<Vec<Line>, String> {
    if dirs.is_empty() {
        return Err("plot needs at least one result directory".into());
    }
    let lines = lines_of(dirs, read_impact_lines)?;
    draw(
        &lines,
        None,
        out,
        title,
        "squared impact error (b_x − s_x)², m² (log)",
    )
    .map_err(|e| format!("plot {}: {e}", out.display()))?;
    Ok(lines)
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
    draw(
        &lines,
        optimum,
        out,
        title,
        "mean test cost of the mean policy (log)",
    )
    .map_err(|e| format!("plot {}: {e}", out.display()))
}

fn draw(
    lines: &[Line],
    optimum: Option<f64>,
    out: &Path,
    title: &str,
    y_desc: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    // Registering twice is harmless; an invalid font would be a build defect.
    register_bundled_font();
    let pts = lines
        .iter()
        .flat_map(|l| l.points.iter().filter(|p| p.0 > 0));
    let xmax = pts.clone().fold(1.0f64, |m, p| m.max(p.0 as f64));
    let Some((ymin, ymax)) = log_axis_range(pts.map(|p| (p.1, p.1 + p.2)), optimum) else {
        return Err("no positive finite values at shot counts > 0 to draw".into());
    };
    // Values beyond the axis are drawn at its edge.
    let clamp = move |y: f64| y.clamp(ymin, ymax);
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
        .y_desc(y_desc)
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .draw()?;
    for (i, l) in lines.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        let p: Vec<&(u64, f64, f64)> = l.points.iter().filter(|p| p.0 > 0).collect();
        chart
            .draw_series(LineSeries::new(
                p.iter().map(|q| (q.0 as f64, clamp(q.1))),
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
                    ErrorBar::new_vertical(
                        q.0 as f64,
                        clamp(q.1 - q.2),
                        clamp(q.1),
                        clamp(q.1 + q.2),
                        color.stroke_width(1),
                        6,
                    )
                }),
        )?;
    }
    if let Some(o) = optimum.filter(|o| o.is_finite() && *o > 0.0) {
        let o = clamp(o);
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
    legend(&mut chart, 16, SeriesLabelPosition::UpperRight)?;
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn finite() -> impl Strategy<Value = f64> {
        prop_oneof![
            Just(f64::MAX),
            Just(1.7e308),
            Just(1e308),
            Just(f64::MIN_POSITIVE),
            Just(5e-324),
            Just(0.0),
            Just(-1e308),
            -f64::MAX..f64::MAX,
            1e-300..1e300f64,
        ]
    }

    proptest! {
        /// Any finite costs give a finite positive axis with low < high, or `None` only when
        /// no cost is positive.
        #[test]
        fn axis_range_is_finite_for_finite_costs(
            v in proptest::collection::vec((finite(), finite()), 1..20),
            opt in proptest::option::of(finite()),
        ) {
            let ys: Vec<(f64, f64)> = v.iter().map(|&(c, s)| (c, c + s.abs())).collect();
            let any_pos = v.iter().any(|p| p.0 > 0.0) || opt.is_some_and(|o| o > 0.0);
            match log_axis_range(ys, opt) {
                None => prop_assert!(!any_pos),
                Some((lo, hi)) => {
                    prop_assert!(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo < hi);
                    prop_assert!(lo >= LOG_AXIS_LIMITS.0 && hi <= LOG_AXIS_LIMITS.1);
                }
            }
        }

        /// mean_std of finite values is finite (no overflow in the sum or the squares).
        #[test]
        fn mean_std_is_finite_for_finite_values(v in proptest::collection::vec(finite(), 1..20)) {
            let (m, s) = mean_std(&v);
            prop_assert!(m.is_finite() && s.is_finite() && s >= 0.0, "{v:?}: {m} {s}");
        }
    }

    /// The two cases draw a figure (before: 1.7e308 spun forever; two runs at 1e308
    /// said "no positive costs").
    #[test]
    fn extreme_costs_are_drawn() {
        let dir = tempfile::tempdir().unwrap();
        for (i, rows) in [
            "crkr,0,1,1.7e308\ncrkr,0,2,1.7e308\n",
            "crkr,0,1,1e308\ncrkr,1,1,1e308\ncrkr,0,2,1e308\ncrkr,1,2,1e308\n",
        ]
        .iter()
        .enumerate()
        {
            let d = dir.path().join(format!("r{i}"));
            std::fs::create_dir(&d).unwrap();
            std::fs::write(
                d.join("curve.csv"),
                format!("algo,run,shots,test_cost\n{rows}"),
            )
            .unwrap();
            let png = dir.path().join(format!("r{i}.png"));
            plot(&[d], &png, "extreme").unwrap();
            assert!(std::fs::metadata(&png).unwrap().len() > 0);
        }
    }
}
