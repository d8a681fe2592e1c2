//! The paper's two illustrations, computed from the library itself (no result directory):
//! `metaprim plot --figure 3` and `metaprim plot --figure 24`.
//!
//! - **Fig. 3** (sec. 2.4): what a policy update of Cost-regularized Kernel Regression means, on a
//!   1-D state and a 1-D meta-parameter. Three panels with 2, 5 and 12 samples of a known
//!   optimum γ*(s) = 2 + 1.5 sin(2πs) (samples γ*(s) + N(0, 0.6²)); each sample's cost (its
//!   squared distance to the optimum plus 0.05) is drawn as an error bar of that half-height.
//!   Red: CrKR's mean (eq. 5's mean with the prior γ⁰ = 2, λ = 0.5, Gaussian kernel of width
//!   0.15), dashed green: ± its standard deviation, Algorithm 1's variance k − kᵀ(K + λC)⁻¹k
//!   (not the text's, whose + λ would put a floor of √λ under every band and hide what the
//!   costs do; the figure is about the costs). Grey: standard GP regression on
//!   the same samples, which is the same core learner with every cost 1 (noise variance λ), so
//!   the two differ only by the costs. The samples come from a fixed generator (seed 3), so the
//!   figure is the same on every machine.
//! - **Fig. 24** (appendix): what the DMP meta-parameters do to one fitted movement: the hitting
//!   DMP of the table-tennis task (the goal-velocity variant, fitted to the first
//!   demonstration), one joint (the one that moves most), varying only the goal g, only the
//!   duration T, or only the goal velocity ġ, the others as demonstrated.

use super::plot::register_bundled_font;
use metaprim_core::crkr::{self, Crkr};
use metaprim_core::dmp::{Amplitude, Integrator, MetaParams};
use metaprim_core::Rng;
use metaprim_tasks::table_tennis::movement::{HIT_DURATION_S, STEP_S};
use metaprim_tasks::table_tennis::{BallModel, Demonstrations, HitMeta};
use plotters::prelude::*;
use std::path::Path;

/// Fig. 3's optimum γ*(s).
fn optimum(s: f64) -> f64 {
    2.0 + 1.5 * (2.0 * std::f64::consts::PI * s).sin()
}

/// Fig. 3's samples (s, γ, cost), in the order they are added.
pub fn fig3_samples() -> Vec<(f64, f64, f64)> {
    let mut rng = Rng::new(3);
    (0..12)
        .map(|_| {
            let s = rng.uniform(0.0, 1.0);
            let g = optimum(s) + 0.6 * rng.gaussian::<f64>();
            (s, g, (g - optimum(s)).powi(2) + 0.05)
        })
        .collect()
}

/// One learner's curve on the grid: (s, mean, standard deviation).
pub type Band = Vec<(f64, f64, f64)>;

/// CrKR (costs as given) and GPR (every cost 1) on `samples`, on 201 states of [0, 1].
pub fn fig3_bands(samples: &[(f64, f64, f64)]) -> Result<(Band, Band), String> {
    let band = |uniform: bool| -> Result<Band, String> {
        let e = |e: crkr::CrkrError| format!("Fig. 3: {e}");
        let dims = crkr::Dims {
            capacity: 16,
            state_dim: 1,
            meta_dim: 1,
        };
        let cfg = crkr::Config::new(&[0.15f64], 0.5)
            .and_then(|c| c.with_prior(&[2.0]))
            .map_err(e)?
            .with_variance(crkr::VarianceMode::Box);
        let mut c =
            Crkr::new(vec![0.0; crkr::storage_len(dims)], dims, cfg).map_err(|(err, _)| e(err))?;
        for &(s, g, cost) in samples {
            c.insert(&[s], &[g], if uniform { 1.0 } else { cost })
                .map_err(e)?;
        }
        (0..=200)
            .map(|i| {
                let s = f64::from(i) / 200.0;
                let mut m = [0.0];
                let var = c.predict(&[s], &mut m).map_err(e)?;
                Ok((s, m[0], var.max(0.0).sqrt()))
            })
            .collect()
    };
    Ok((band(false)?, band(true)?))
}

/// Draws Fig. 3 into `out` (PNG).
pub fn plot_fig3(out: &Path, title: &str) -> Result<(), String> {
    let samples = fig3_samples();
    let mut panels = Vec::new();
    for n in [2, 5, 12] {
        let (crkr, gpr) = fig3_bands(&samples[..n])?;
        panels.push((n, crkr, gpr));
    }
    draw_fig3(&samples, &panels, out, title).map_err(|e| format!("plot {}: {e}", out.display()))
}

type Panel3 = (usize, Band, Band);

fn draw_fig3(
    samples: &[(f64, f64, f64)],
    panels: &[Panel3],
    out: &Path,
    title: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    register_bundled_font();
    let root = BitMapBackend::new(out, (1500, 560)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, body) = root.split_vertically(40);
    top.titled(title, ("sans-serif", 22))?;
    let areas = body.split_evenly((1, panels.len()));
    let green = RGBColor(0, 150, 0);
    for (area, (n, crkr, gpr)) in areas.iter().zip(panels) {
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!(
                    "({}) {n} samples",
                    (b'a' + (*n > 2) as u8 + (*n > 5) as u8) as char
                ),
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..1.0, -1.0..5.0)?;
        chart
            .configure_mesh()
            .x_desc("state s")
            .y_desc("meta-parameter γ")
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 15))
            .draw()?;
        let grey = RGBColor(150, 150, 150);
        for (band, color, dashed) in [(gpr, grey, false), (crkr, RED, true)] {
            let c = color.to_rgba();
            chart
                .draw_series(LineSeries::new(
                    band.iter().map(|p| (p.0, p.1)),
                    c.stroke_width(3),
                ))?
                .label(if dashed {
                    "CrKR mean"
                } else {
                    "GPR mean ± std"
                })
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 25, y)], c.stroke_width(3))
                });
            for sign in [-1.0, 1.0] {
                let pts = band.iter().map(move |p| (p.0, p.1 + sign * p.2));
                if dashed {
                    chart.draw_series(DashedLineSeries::new(pts, 8, 6, green.stroke_width(2)))?;
                } else {
                    chart.draw_series(LineSeries::new(pts, grey.mix(0.6).stroke_width(1)))?;
                }
            }
        }
        chart
            .draw_series(std::iter::once(PathElement::new(
                Vec::<(f64, f64)>::new(),
                green.stroke_width(2),
            )))?
            .label("CrKR ± std")
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 25, y)], green.stroke_width(2))
            });
        chart
            .draw_series(LineSeries::new(
                (0..=100).map(|i| {
                    let s = f64::from(i) / 100.0;
                    (s, optimum(s))
                }),
                BLACK.mix(0.35).stroke_width(1),
            ))?
            .label("optimum γ*(s)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 25, y)], BLACK.mix(0.35)));
        let blue = BLUE.to_rgba();
        chart
            .draw_series(samples[..*n].iter().map(|&(s, g, c)| {
                ErrorBar::new_vertical(s, g - c, g, g + c, blue.stroke_width(2), 8)
            }))?
            .label("samples, cost as error bar")
            .legend(move |(x, y)| Circle::new((x + 12, y), 4, blue.filled()));
        super::plot::legend(&mut chart, 12, SeriesLabelPosition::UpperRight)?;
    }
    root.present()?;
    Ok(())
}

/// One Fig. 24 curve: its label and (t, q) points.
pub type Curve = (String, Vec<(f64, f64)>);

/// Fig. 24's three panels (goal, duration, goal velocity), each a few curves of the chosen joint,
/// and the joint's index. Errors: the table-tennis demonstrations or the DMP fail.
pub fn fig24_curves() -> Result<(usize, [Vec<Curve>; 3]), String> {
    let e = |e: &dyn std::fmt::Display| format!("Fig. 24: {e}");
    let model = BallModel::default();
    let demos = Demonstrations::new(&model).map_err(|x| e(&x))?;
    let p = &demos.primitives;
    let d0 = demos.demos.first().ok_or_else(|| e(&"no demonstration"))?;
    let m = HitMeta::from_slice(&d0.meta).map_err(|x| e(&x))?;
    let j = (0..m.goal.len())
        .max_by(|&a, &b| {
            let da = (m.goal[a] - p.q_swing[a]).abs();
            let db = (m.goal[b] - p.q_swing[b]).abs();
            da.total_cmp(&db)
        })
        .unwrap_or(0);
    let roll = |goal: f64, gd: f64, dur: f64| -> Result<Vec<(f64, f64)>, String> {
        let mut meta = MetaParams::new(p.q_swing, m.goal, dur);
        meta.goal[j] = goal;
        meta.goal_velocity = m.goal_velocity;
        meta.goal_velocity[j] = gd;
        meta.amplitude = Amplitude::Explicit([1.0; 7]);
        let mut st = p.hit.begin(&meta).map_err(|x| e(&x))?;
        let mut pts = vec![(0.0, st.position()[j])];
        while !st.is_finished() {
            p.hit
                .step(&mut st, STEP_S, Integrator::Rk4)
                .map_err(|x| e(&x))?;
            pts.push((st.elapsed_s(), st.position()[j]));
        }
        Ok(pts)
    };
    let (g, gd) = (m.goal[j], m.goal_velocity[j]);
    let mut goal = Vec::new();
    for dg in [-0.3, -0.15, 0.0, 0.15, 0.3] {
        goal.push((
            format!("g = {:.2} rad", g + dg),
            roll(g + dg, gd, HIT_DURATION_S)?,
        ));
    }
    let mut dur = Vec::new();
    for t in [0.2, 0.25, 0.3, 0.35, 0.4] {
        dur.push((format!("T = {t:.2} s"), roll(g, gd, t)?));
    }
    let mut vel = Vec::new();
    for dv in [-2.0, -1.0, 0.0, 1.0, 2.0] {
        vel.push((
            format!("ġ = {:.1} rad/s", gd + dv),
            roll(g, gd + dv, HIT_DURATION_S)?,
        ));
    }
    Ok((j, [goal, dur, vel]))
}

/// Draws Fig. 24 into `out` (PNG).
pub fn plot_fig24(out: &Path, title: &str) -> Result<(), String> {
    let (j, panels) = fig24_curves()?;
    draw_fig24(j, &panels, out, title).map_err(|e| format!("plot {}: {e}", out.display()))
}

fn draw_fig24(
    joint: usize,
    panels: &[Vec<Curve>; 3],
    out: &Path,
    title: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    register_bundled_font();
    let root = BitMapBackend::new(out, (1500, 520)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, body) = root.split_vertically(40);
    top.titled(title, ("sans-serif", 22))?;
    let areas = body.split_evenly((1, 3));
    let names = ["(a) goal g", "(b) duration T", "(c) goal velocity ġ"];
    for ((area, curves), name) in areas.iter().zip(panels).zip(names) {
        let pts = curves.iter().flat_map(|c| &c.1);
        let (mut t1, mut y0, mut y1) = (0.0f64, f64::MAX, f64::MIN);
        for p in pts {
            t1 = t1.max(p.0);
            (y0, y1) = (y0.min(p.1), y1.max(p.1));
        }
        let pad = ((y1 - y0) * 0.08).max(0.01);
        let mut chart = ChartBuilder::on(area)
            .caption(name, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(0.0..t1.max(0.01), (y0 - pad)..(y1 + pad))?;
        chart
            .configure_mesh()
            .x_desc("time since the hit began, s")
            .y_desc(format!("joint {} position, rad", joint + 1))
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 15))
            .draw()?;
        for (i, (label, p)) in curves.iter().enumerate() {
            let c = Palette99::pick(i).to_rgba();
            chart
                .draw_series(LineSeries::new(p.iter().copied(), c.stroke_width(2)))?
                .label(label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 25, y)], c.stroke_width(3))
                });
        }
        super::plot::legend(&mut chart, 12, SeriesLabelPosition::UpperLeft)?;
    }
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The figure shows what the paper says: where a sample is cheap, CrKR follows it and is
    /// sure of it; GPR (the same samples, equal costs) does not tell cheap from costly samples.
    #[test]
    fn fig3_crkr_trusts_cheap_samples_more_than_gpr() {
        let samples = fig3_samples();
        let (crkr, gpr) = fig3_bands(&samples).unwrap();
        let at = |b: &Band, s: f64| b[(s * 200.0).round() as usize];
        let (cheap, costly) = samples
            .iter()
            .fold((samples[0], samples[0]), |(lo, hi), &x| {
                (
                    if x.2 < lo.2 { x } else { lo },
                    if x.2 > hi.2 { x } else { hi },
                )
            });
        assert!(cheap.2 < costly.2);
        // Variance: lower at the cheapest sample, relative to GPR, than at the costliest.
        let rel = |s: f64| at(&crkr, s).2 / at(&gpr, s).2;
        assert!(rel(cheap.0) < rel(costly.0), "{cheap:?} {costly:?}");
        // Mean: CrKR is nearer the optimum than GPR on average over the grid.
        let err = |b: &Band| b.iter().map(|p| (p.1 - optimum(p.0)).abs()).sum::<f64>();
        assert!(err(&crkr) < err(&gpr), "{} vs {}", err(&crkr), err(&gpr));
    }

    /// Each panel of Fig. 24 varies what it says: the goal panel ends at its goals, the
    /// duration panel at its durations, the goal-velocity panel with its goal velocities.
    #[test]
    fn fig24_curves_end_where_their_meta_parameters_say() {
        let (_, [goal, dur, vel]) = fig24_curves().unwrap();
        let ends: Vec<f64> = goal.iter().map(|c| c.1.last().unwrap().1).collect();
        assert!(ends.windows(2).all(|w| w[1] > w[0] + 0.1), "{ends:?}");
        let times: Vec<f64> = dur.iter().map(|c| c.1.last().unwrap().0).collect();
        for (t, want) in times.iter().zip([0.2, 0.25, 0.3, 0.35, 0.4]) {
            assert!((t - want).abs() < 2e-3, "{times:?}");
        }
        let slope = |c: &Curve| {
            let n = c.1.len();
            (c.1[n - 1].1 - c.1[n - 6].1) / (c.1[n - 1].0 - c.1[n - 6].0)
        };
        let s: Vec<f64> = vel.iter().map(slope).collect();
        assert!(s.windows(2).all(|w| w[1] > w[0] + 0.5), "{s:?}");
    }
}
