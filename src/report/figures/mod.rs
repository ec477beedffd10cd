//! The figures: each is drawn once by a function generic over the plotters
//! backend, then rendered as SVG (for papers) and as PNG (for slides).
//! Every figure is drawn for one IEEE column (`style::WIDTH` px for 3.5 in)
//! with text of 8 pt or more at that size, keeps its legend below the data,
//! and tells series apart by line style and marker as well as colour. One
//! file per figure; `style` holds what they share, `stats` the statistics.

mod comparison_bars;
mod convergence_plot;
mod lines;
mod stats;
#[macro_use]
mod style;
mod sweep;
mod timeline_plot;
mod trajectory_map;

pub use comparison_bars::comparison;
pub use convergence_plot::convergence;
pub use lines::{PlotSeries, line_plot};
pub use stats::mean_ci95;
pub use style::{
    CONTROL_STYLE, DISTINCT_SERIES, Figure, MIN_TEXT_PX, Marker, PT_PER_PX, TIGHT_MARGIN, WIDTH, equal_aspect,
    integer_tick, line_style, marker, method_style, series_color, series_style, tick,
};
pub use sweep::{sweep_axis, sweep_plots};
pub use timeline_plot::timeline;
pub use trajectory_map::trajectory;
