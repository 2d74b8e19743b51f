//! Figure 2: one trial of learning: the accumulated reward, the target and actual angle with
//! the threshold band, and the agent's `mu` and `sigma`, over every step; with several joints,
//! the last three panels once per joint.

use super::TickRecord;
use super::{DrawError, FONT, PlotError, init_fonts, legend};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

const TARGET: RGBColor = RGBColor(170, 170, 170);
const ACTUAL: RGBColor = RGBColor(40, 40, 40);

/// Draws Figure 2 into `path` from one trial's ticks, the joints named `joints`.
pub fn figure2(
    path: &Path,
    ticks: &[TickRecord],
    threshold: f64,
    joints: &[String],
) -> Result<(), PlotError> {
    init_fonts();
    let err = PlotError::at(path);
    let unnamed = [String::new()];
    let names = if joints.is_empty() { &unnamed[..] } else { joints };
    let n = names.len();
    let rows = 1 + 3 * n;
    let root = BitMapBackend::new(path, (1200, 350 * rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let panels = root.split_evenly((rows, 1));
    let mut acc = 0.0;
    let accumulated: Vec<f64> = ticks
        .iter()
        .map(|t| {
            acc += t.reward;
            acc
        })
        .collect();
    line_panel(&panels[0], "Total accumulated reward", "reward", &[(&accumulated, BLUE, "")]).map_err(err)?;
    for (j, name) in names.iter().enumerate() {
        // One joint's panels are titled as the paper's; several say whose they are.
        let title = |what: &str| if n == 1 { what.to_string() } else { format!("{name}: {what}") };
        let at = 1 + 3 * j;
        angle_panel(&panels[at], &title("Actual and follow angle"), ticks, j, threshold).map_err(err)?;
        let mu: Vec<f64> = ticks.iter().map(|t| t.mu[j]).collect();
        let sigma: Vec<f64> = ticks.iter().map(|t| t.sigma[j]).collect();
        line_panel(&panels[at + 1], &title("Agent mean (mu)"), "mu (rad)", &[(&mu, RED, "")]).map_err(err)?;
        let sd = title("Agent standard deviation (sigma)");
        line_panel(&panels[at + 2], &sd, "sigma (rad)", &[(&sigma, GREEN, "")]).map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

fn range(series: &[&[f64]]) -> (f64, f64) {
    let (lo, hi) = series
        .iter()
        .flat_map(|s| s.iter())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    if !lo.is_finite() || !hi.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-6);
    (lo - pad, hi + pad)
}

fn line_panel(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    title: &str,
    y_desc: &str,
    series: &[(&[f64], RGBColor, &str)],
) -> Result<(), DrawError> {
    let n = series.iter().map(|s| s.0.len()).max().unwrap_or(0).max(1);
    let (lo, hi) = range(&series.iter().map(|s| s.0).collect::<Vec<_>>());
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 20))
        .margin(12)
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d(0..n, lo..hi)?;
    chart.configure_mesh().x_desc("time step").y_desc(y_desc).label_style((FONT, 14)).draw()?;
    for (s, color, _) in series {
        chart.draw_series(LineSeries::new(s.iter().enumerate().map(|(i, &v)| (i, v)), *color))?;
    }
    Ok(())
}

fn angle_panel(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    title: &str,
    ticks: &[TickRecord],
    joint: usize,
    threshold: f64,
) -> Result<(), DrawError> {
    let target: Vec<f64> = ticks.iter().map(|t| t.target[joint]).collect();
    let theta: Vec<f64> = ticks.iter().map(|t| t.theta[joint]).collect();
    let upper: Vec<f64> = target.iter().map(|t| t + threshold).collect();
    let lower: Vec<f64> = target.iter().map(|t| t - threshold).collect();
    let (lo, hi) = range(&[&theta, &upper, &lower]);
    let n = ticks.len().max(1);
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 20))
        .margin(12)
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d(0..n, lo..hi)?;
    chart.configure_mesh().x_desc("time step").y_desc("angle (rad)").label_style((FONT, 14)).draw()?;
    let line = |v: &[f64]| v.iter().enumerate().map(|(i, &y)| (i, y)).collect::<Vec<_>>();
    chart
        .draw_series(LineSeries::new(line(&target), TARGET.stroke_width(2)))?
        .label("target angle")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], TARGET.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(line(&theta), ACTUAL))?
        .label("learning agent angle")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], ACTUAL));
    for (i, band) in [&upper, &lower].into_iter().enumerate() {
        // Dotted: every other stretch of 25 steps.
        let dots = band
            .iter()
            .enumerate()
            .filter(|(k, _)| (k / 25) % 2 == 0)
            .map(|(k, &y)| Circle::new((k, y), 1, TARGET.filled()));
        let s = chart.draw_series(dots)?;
        if i == 0 {
            s.label(format!("threshold ±{threshold} rad"))
                .legend(|(x, y)| Circle::new((x + 10, y), 2, TARGET.filled()));
        }
    }
    legend(&mut chart, 14)
}
