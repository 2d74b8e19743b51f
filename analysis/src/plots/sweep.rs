//! The study's sweep figure: for each swept key a panel of effects (a difference of mean MAEs,
//! with its 95% confidence interval as an error bar) over the key's values, one row per key and
//! one column per effect, with zero marked: a bar clear of zero is a difference the study shows.

use super::curves::PALETTE;
use super::{FONT, PlotError, init_fonts, legend};
use plotters::prelude::*;
use std::path::Path;

/// One measured effect at one value of the key.
#[derive(Debug, Clone, PartialEq)]
pub struct Effect {
    /// The value, as written.
    pub value: String,
    /// The series within the panel (for a grid, the other keys' values; else empty).
    pub series: String,
    pub diff: f64,
    pub ci95: [f64; 2],
}

/// One panel: a key and one effect over its values.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPanel {
    pub key: String,
    pub effect: String,
    pub points: Vec<Effect>,
}

/// Draws `panels` into `path`, `cols` to a row.
pub fn sweep_effects(path: &Path, title: &str, panels: &[SweepPanel], cols: usize) -> Result<(), PlotError> {
    init_fonts();
    let err = PlotError::at(path);
    let cols = cols.max(1);
    let rows = panels.len().div_ceil(cols).max(1);
    let root = BitMapBackend::new(path, (520 * cols as u32 + 40, 300 * rows as u32 + 60)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, (FONT, 24)).map_err(err)?;
    for (panel, area) in panels.iter().zip(root.split_evenly((rows, cols))) {
        let values: Vec<&str> = panel.points.iter().fold(Vec::new(), |mut v, p| {
            if !v.contains(&p.value.as_str()) {
                v.push(p.value.as_str());
            }
            v
        });
        let series: Vec<&str> = panel.points.iter().fold(Vec::new(), |mut v, p| {
            if !v.contains(&p.series.as_str()) {
                v.push(p.series.as_str());
            }
            v
        });
        let (lo, hi) = panel.points.iter().fold((0.0f64, 0.0f64), |(lo, hi), p| {
            (lo.min(p.ci95[0]).min(p.diff), hi.max(p.ci95[1]).max(p.diff))
        });
        let pad = ((hi - lo) * 0.1).max(1e-4);
        let n = values.len().max(1) as f64;
        let mut chart = ChartBuilder::on(&area)
            .caption(&panel.key, (FONT, 15))
            .margin(12)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(-0.5..n - 0.5, lo - pad..hi + pad)
            .map_err(err)?;
        let labels = values.clone();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(values.len() * 2 + 1)
            .x_label_formatter(&|x: &f64| {
                let i = x.round();
                if (x - i).abs() < 1e-6 && i >= 0.0 {
                    labels.get(i as usize).map_or(String::new(), |s| s.to_string())
                } else {
                    String::new()
                }
            })
            .y_desc(&panel.effect)
            .label_style((FONT, 12))
            .draw()
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(-0.5, 0.0), (n - 0.5, 0.0)], BLACK.mix(0.5))))
            .map_err(err)?;
        let width = 0.5 / series.len().max(1) as f64;
        for (s, name) in series.iter().enumerate() {
            let color = PALETTE[(s + 1) % PALETTE.len()];
            let offset = (s as f64 - (series.len() as f64 - 1.0) / 2.0) * width;
            let points: Vec<&Effect> = panel.points.iter().filter(|p| p.series == *name).collect();
            let at = |p: &Effect| values.iter().position(|v| *v == p.value).unwrap_or(0) as f64 + offset;
            let drawn = chart
                .draw_series(points.iter().map(|p| {
                    ErrorBar::new_vertical(
                        at(p),
                        p.ci95[0],
                        p.diff,
                        p.ci95[1],
                        color.filled().stroke_width(2),
                        10,
                    )
                }))
                .map_err(err)?;
            if !name.is_empty() {
                drawn.label(*name).legend(move |(x, y)| Circle::new((x + 6, y), 4, color.filled()));
            }
        }
        if series.iter().any(|s| !s.is_empty()) {
            legend(&mut chart, 11).map_err(err)?;
        }
    }
    root.present().map_err(err)?;
    Ok(())
}
