//! The latency figures: the HdrHistogram percentile-distribution plot (latency against
//! 1/(1-percentile) on a log axis, labelled 90 %, 99 %, 99.9 %, ...) with the deadline drawn in,
//! and the per-tick latency time series. Both axes of the distribution are logarithmic: the
//! values of one run span from microseconds to tens of milliseconds.

use super::error::ReportError;
use crate::plots::{DrawError, FONT, PlotError, init_fonts, legend};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// One curve of the distribution plot.
#[derive(Debug, Clone)]
pub struct Curve {
    /// The legend's label.
    pub label: String,
    /// (1/(1-percentile), latency us) points, x ascending (see [`super::hgrm::Hgrm::curve`]).
    pub points: Vec<(f64, f64)>,
}

/// A horizontal line across a plot: a deadline or a period.
#[derive(Debug, Clone)]
pub struct Level {
    /// The legend's label.
    pub label: String,
    /// Where, us.
    pub value_us: f64,
}

/// `x` = 1/(1-p) as the percentile it stands for, at the powers of ten only (the axis's
/// other key points get no label): 1 -> 0 %, 10 -> 90 %, 100 -> 99 %, 1000 -> 99.9 %, ...
pub fn percentile_label(x: f64) -> String {
    let k = x.log10().round();
    if x <= 0.0 || (x / 10f64.powf(k) - 1.0).abs() > 1e-6 {
        return String::new();
    }
    let decimals = (k as i32 - 2).max(0) as usize;
    format!("{:.decimals$}%", 100.0 * (1.0 - 1.0 / x))
}

/// A latency in us with a fitting unit, for axis labels.
pub fn us_label(us: f64) -> String {
    if us >= 1e6 {
        format!("{} s", trim(us / 1e6))
    } else if us >= 1e3 {
        format!("{} ms", trim(us / 1e3))
    } else if us >= 1.0 {
        format!("{} us", trim(us))
    } else {
        format!("{} ns", trim(us * 1e3))
    }
}

/// Three significant digits, trailing zeros dropped: 1.5, 30, 197.
fn trim(v: f64) -> String {
    let decimals = if v >= 100.0 {
        0
    } else if v >= 10.0 {
        1
    } else {
        2
    };
    let s = format!("{v:.decimals$}");
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
}

/// The y range of a log axis holding every value and level, padded a little.
fn log_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !lo.is_finite() {
        return (1.0, 1e3);
    }
    let lo = 10f64.powf((lo / 1.5).log10().floor());
    let hi = (hi * 2.0).max(lo * 10.0);
    (lo, hi)
}

/// Draws the percentile distribution of `curves` into `path` (PNG), the first in black and
/// thicker (the one the figure is about), with `levels` (the deadline) as dashed red lines.
pub fn latency_distribution(
    path: &Path,
    title: &str,
    curves: &[Curve],
    levels: &[Level],
) -> Result<(), ReportError> {
    init_fonts();
    let err = PlotError::at(path);
    let root = BitMapBackend::new(path, (1200, 800)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let x_max = curves.iter().flat_map(|c| c.points.iter().map(|p| p.0)).fold(10.0f64, f64::max);
    let x_max = 10f64.powf(x_max.log10().ceil());
    let (y_lo, y_hi) = log_range(
        curves.iter().flat_map(|c| c.points.iter().map(|p| p.1)).chain(levels.iter().map(|l| l.value_us)),
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 24))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(90)
        .build_cartesian_2d((1.0..x_max).log_scale(), (y_lo..y_hi).log_scale())
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("percentile (axis: 1/(1-percentile), log)")
        .y_desc("latency (log)")
        .x_label_formatter(&|x| percentile_label(*x))
        .y_label_formatter(&|y| us_label(*y))
        .label_style((FONT, 15))
        .draw()
        .map_err(err)?;
    for (i, c) in curves.iter().enumerate() {
        // Palette99 starts with red, the deadline's colour.
        let (color, width) = if i == 0 { (BLACK.to_rgba(), 3) } else { (Palette99::pick(i).to_rgba(), 2) };
        chart
            .draw_series(LineSeries::new(c.points.iter().copied(), color.stroke_width(width)))
            .map_err(err)?
            .label(c.label.clone())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(width)));
    }
    for level in levels {
        let line = [(1.0, level.value_us), (x_max, level.value_us)];
        chart
            .draw_series(DashedLineSeries::new(line, 10, 6, RED.stroke_width(2)))
            .map_err(err)?
            .label(level.label.clone())
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RED.stroke_width(2)));
    }
    if !curves.is_empty() || !levels.is_empty() {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .label_font((FONT, 14))
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// One panel of a time series: a value per tick.
#[derive(Debug, Clone)]
pub struct Panel {
    /// The panel's title.
    pub title: String,
    /// (tick, value us) points.
    pub points: Vec<(u64, f64)>,
    /// Horizontal lines (the deadline).
    pub levels: Vec<Level>,
}

/// Draws one panel per entry of `panels` into `path` (PNG), latency on a log axis against
/// the tick; points above the panel's first level (the deadline) are marked in red.
pub fn timeseries(path: &Path, title: &str, panels: &[Panel]) -> Result<(), ReportError> {
    init_fonts();
    let err = PlotError::at(path);
    let n = panels.len().max(1);
    let root = BitMapBackend::new(path, (1400, 420 * n as u32 + 60)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, (FONT, 24)).map_err(err)?;
    for (panel, area) in panels.iter().zip(root.split_evenly((n, 1))) {
        draw_panel(&area, panel).map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

fn draw_panel(area: &DrawingArea<BitMapBackend<'_>, Shift>, panel: &Panel) -> Result<(), DrawError> {
    let ticks = panel.points.iter().map(|p| p.0).max().unwrap_or(0) + 1;
    let (y_lo, y_hi) =
        log_range(panel.points.iter().map(|p| p.1).chain(panel.levels.iter().map(|l| l.value_us)));
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FONT, 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(90)
        .build_cartesian_2d(0..ticks, (y_lo..y_hi).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("tick")
        .y_desc("latency (log)")
        .y_label_formatter(&|y| us_label(*y))
        .label_style((FONT, 14))
        .draw()?;
    let clamp = |v: f64| v.max(y_lo);
    chart.draw_series(LineSeries::new(panel.points.iter().map(|&(k, v)| (k, clamp(v))), BLUE.mix(0.7)))?;
    if let Some(deadline) = panel.levels.first() {
        let late = panel.points.iter().filter(|p| p.1 > deadline.value_us);
        chart.draw_series(late.map(|&(k, v)| Circle::new((k, v), 3, RED.filled())))?;
    }
    for level in &panel.levels {
        let line = [(0, level.value_us), (ticks, level.value_us)];
        chart
            .draw_series(DashedLineSeries::new(line, 10, 6, RED.stroke_width(2)))?
            .label(level.label.clone())
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RED.stroke_width(2)));
    }
    if !panel.levels.is_empty() {
        legend(&mut chart, 14)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_labels() {
        assert_eq!(percentile_label(1.0), "0%");
        assert_eq!(percentile_label(10.0), "90%");
        assert_eq!(percentile_label(100.0), "99%");
        assert_eq!(percentile_label(1000.0), "99.9%");
        assert_eq!(percentile_label(1e5), "99.999%");
        assert_eq!(percentile_label(20.0), "");
        assert_eq!(us_label(1500.0), "1.5 ms");
        assert_eq!(us_label(30_000.0), "30 ms");
        assert_eq!(us_label(12.0), "12 us");
        assert_eq!(us_label(196.61), "197 us");
        assert_eq!(us_label(1140.0), "1.14 ms");
        assert_eq!(us_label(0.5), "500 ns");
    }
}
