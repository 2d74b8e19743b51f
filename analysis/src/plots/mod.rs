//! PNG figures drawn with plotters: the paper's Figure 2 (one trial's learning) and Figure 3
//! (MAE bars per condition), and the study's learning curves and sweep effects. The font is DejaVu Sans, built in, so no system font is needed.

mod curves;
mod figure2;
mod figure3;
mod sweep;
mod tick;

pub use curves::{Band, learning_curves};
pub use figure2::figure2;
pub use figure3::{Bars, figure3};
pub use sweep::{Effect, SweepPanel, sweep_effects};
pub use tick::TickRecord;

use plotters::coord::CoordTranslate;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::{Path, PathBuf};
use std::sync::Once;

/// What the plotting library reports when it cannot draw on a figure or write its file.
pub type DrawError = DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>;

/// Why a figure could not be drawn; names the file.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The plotting library could not draw the figure or write its file.
    #[error("{path}: {source}")]
    Draw { path: PathBuf, source: DrawError },
}

impl PlotError {
    /// The error of drawing the figure `path`, for `map_err`.
    pub fn at(path: &Path) -> impl Fn(DrawError) -> Self + Copy + '_ {
        move |source| Self::Draw { path: path.to_path_buf(), source }
    }
}

/// The font family name the figures use.
pub const FONT: &str = "sans-serif";

/// Registers the built-in font once per process.
pub fn init_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular())
            .unwrap_or_else(|_| unreachable!("DejaVu Sans is a valid font"));
        plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold())
            .unwrap_or_else(|_| unreachable!("DejaVu Sans Bold is a valid font"));
    });
}

/// Draws the chart's legend in its upper right corner, in `font_size`.
pub fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    font_size: u32,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font((FONT, font_size))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .draw()
}
