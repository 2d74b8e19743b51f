//! Figure 3: per reward condition, bars of the mean MAE over all steps, the last 10k and the
//! last 5k, with error bars (one standard deviation in the experiment, as the paper draws them;
//! the 95% confidence interval in the study).

use super::{FONT, PlotError, init_fonts, legend};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

const WINDOWS: [(&str, RGBColor); 3] = [
    ("all steps", RGBColor(90, 90, 90)),
    ("last 10k", RGBColor(70, 130, 180)),
    ("last 5k", RGBColor(220, 120, 40)),
];

/// One condition's group of bars: the three MAEs with the ends of their error bars.
#[derive(Debug, Clone, PartialEq)]
pub struct Bars {
    /// The label under the group, e.g. `fixed (n = 30)`.
    pub label: String,
    /// MAE over all steps, the last 10k, the last 5k.
    pub mean: [f64; 3],
    /// The error bars' lower ends.
    pub low: [f64; 3],
    /// The error bars' upper ends.
    pub high: [f64; 3],
}

/// Draws Figure 3 into `path`: one group of bars per entry of `groups`, under `title`, with
/// error bars described by `whiskers` in the legend.
pub fn figure3(path: &Path, title: &str, groups: &[Bars], whiskers: &str) -> Result<(), PlotError> {
    init_fonts();
    let err = PlotError::at(path);
    let n = groups.len().max(1);
    // Room for each group's label under it.
    let pixels = (200 * n as u32).max(1000);
    let root = BitMapBackend::new(path, (pixels, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let top = groups.iter().flat_map(|g| g.high).fold(0.0, f64::max).max(1e-3) * 1.15;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 24))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..n as f64, 0.0..top)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .y_desc("MAE (rad)")
        .label_style((FONT, 16))
        .draw()
        .map_err(err)?;
    let width = 0.25;
    for (i, g) in groups.iter().enumerate() {
        for (w, (_, color)) in WINDOWS.iter().enumerate() {
            let (m, lo, hi) = (&g.mean[w], g.low[w], g.high[w]);
            let x0 = i as f64 + 0.125 + w as f64 * width;
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(x0, 0.0), (x0 + width * 0.9, *m)],
                    color.filled(),
                )))
                .map_err(err)?;
            let xc = x0 + width * 0.45;
            chart
                .draw_series(std::iter::once(ErrorBar::new_vertical(
                    xc,
                    lo.max(0.0),
                    *m,
                    hi,
                    BLACK.stroke_width(2),
                    8,
                )))
                .map_err(err)?;
        }
        // The condition's name under its group of bars, in the label area below the axis.
        let label = g.label.clone();
        let (px, py) = chart.backend_coord(&(i as f64 + 0.5, 0.0));
        let style = TextStyle::from((FONT, 18).into_font()).pos(Pos::new(HPos::Center, VPos::Top));
        root.draw(&Text::new(label, (px, py + 10), style)).map_err(err)?;
    }
    for (w, (name, color)) in WINDOWS.iter().enumerate() {
        chart
            .draw_series(std::iter::once(Rectangle::new([(0.0, 0.0), (0.0, 0.0)], color.filled())))
            .map_err(err)?
            .label(format!("MAE {name}"))
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 14, y + 6)], WINDOWS[w].1.filled()));
    }
    chart
        .draw_series(std::iter::once(PathElement::new(vec![(0.0, 0.0), (0.0, 0.0)], BLACK)))
        .map_err(err)?
        .label(format!("error bars: {whiskers}"))
        .legend(|(x, y)| PathElement::new(vec![(x + 7, y - 7), (x + 7, y + 7)], BLACK.stroke_width(2)));
    legend(&mut chart, 16).map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}
