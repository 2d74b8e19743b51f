//! The study's learning curves: per condition the MAE of each window of steps, its mean over
//! the trials as a line and its 95% confidence interval as a shaded band; floors dashed.

use super::{FONT, PlotError, init_fonts, legend};
use plotters::prelude::*;
use std::path::Path;

/// The line colours, in the order of the bands.
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(90, 90, 90),
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
];

/// One condition's curve.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    pub label: String,
    /// The step at the middle of each window.
    pub x: Vec<f64>,
    pub mean: Vec<f64>,
    pub low: Vec<f64>,
    pub high: Vec<f64>,
    /// Drawn dashed, without a band (a floor).
    pub dashed: bool,
}

/// Draws the curves of `bands` into `path` under `title`.
pub fn learning_curves(path: &Path, title: &str, bands: &[Band]) -> Result<(), PlotError> {
    init_fonts();
    let err = PlotError::at(path);
    let root = BitMapBackend::new(path, (1100, 650)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let x_max = bands.iter().flat_map(|b| b.x.last().copied()).fold(1.0, f64::max);
    let y_max =
        bands.iter().flat_map(|b| b.high.iter().copied()).filter(|v| v.is_finite()).fold(1e-3, f64::max);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 24))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..x_max * 1.02, 0.0..y_max * 1.08)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("step")
        .x_label_formatter(&|x: &f64| format!("{x:.0}"))
        .y_desc("MAE per 1,000 steps (rad)")
        .label_style((FONT, 16))
        .draw()
        .map_err(err)?;
    for (i, b) in bands.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let line: Vec<(f64, f64)> = b.x.iter().copied().zip(b.mean.iter().copied()).collect();
        if b.dashed {
            chart
                .draw_series(DashedLineSeries::new(line, 8, 6, color.stroke_width(2)))
                .map_err(err)?
                .label(&b.label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
            continue;
        }
        let mut outline: Vec<(f64, f64)> = b.x.iter().copied().zip(b.high.iter().copied()).collect();
        outline.extend(b.x.iter().copied().zip(b.low.iter().copied()).rev());
        chart.draw_series(std::iter::once(Polygon::new(outline, color.mix(0.2).filled()))).map_err(err)?;
        chart
            .draw_series(LineSeries::new(line, color.stroke_width(2)))
            .map_err(err)?
            .label(&b.label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
    }
    legend(&mut chart, 16).map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}
