//! Line plots of a quantity against a numeric value, with bands.

use super::style::*;
use crate::report::register_font;
use plotters::coord::Shift;
use plotters::prelude::*;

/// One curve of [`line_plot`]: per point `[x, mean, low, high]` (the error
/// bar spans low..high), and the x values whose runs failed the verifier
/// (drawn as red crosses).
#[derive(Clone, Debug, PartialEq)]
pub struct PlotSeries {
    pub name: String,
    /// Its style (colour, marker, dash): a method's [`method_style`], the
    /// control's [`CONTROL_STYLE`], or [`series_style`].
    pub style: usize,
    pub points: Vec<[f64; 4]>,
    pub invalid: Vec<f64>,
}

/// A line plot of numeric sweeps: one curve per series with its own
/// colour, dash pattern and marker, error bars (`band` names what they
/// span), invalid points marked, and the legend beside the plot. `None`
/// without a finite point.
pub fn line_plot(title: &str, x_label: &str, y_label: &str, band: &str, series: &[PlotSeries]) -> Option<Figure> {
    let pts = || series.iter().flat_map(|s| s.points.iter());
    if !pts().any(|p| p[0].is_finite() && p[1].is_finite()) {
        return None;
    }
    let keys = line_keys(series, band);
    Some(render!((WIDTH, PLOT_H + legend_height(&keys, WIDTH)), draw_line_plot(title, x_label, y_label, &keys, series)))
}

/// The height of a line plot's data area (title, plot, axes).
const PLOT_H: u32 = 760;

fn line_keys(series: &[PlotSeries], band: &str) -> Vec<(Key, String)> {
    let mut keys: Vec<(Key, String)> = series
        .iter()
        .map(|s| (Key::Series { k: s.style, color: series_color(s.style), marker: true }, s.name.clone()))
        .collect();
    if series.iter().any(|s| !s.invalid.is_empty()) {
        keys.push((Key::Cross(BLACK), "fails verification".into()));
    }
    keys.push((Key::Note, format!("bars: {band}")));
    keys
}

pub(super) fn draw_line_plot<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    keys: &[(Key, String)],
    series: &[PlotSeries],
) -> Res
where
    DB::ErrorType: 'static,
{
    let pts = || series.iter().flat_map(|s| s.points.iter());
    let xs = || pts().map(|p| p[0]).filter(|v| v.is_finite());
    let ys = || pts().flat_map(|p| [p[1], p[2], p[3]]).filter(|v| v.is_finite());
    let (x0, x1) = (xs().fold(f64::INFINITY, f64::min), xs().fold(f64::NEG_INFINITY, f64::max));
    let (y0, y1) = (ys().fold(f64::INFINITY, f64::min), ys().fold(f64::NEG_INFINITY, f64::max));
    let xpad = ((x1 - x0) * 0.05).max(0.5);
    let ypad = ((y1 - y0) * 0.1).max(y1.abs() * 0.02).max(1e-9);
    root.fill(&WHITE)?;
    let (plot, legend) = root.split_vertically(PLOT_H);
    // An axis of counts (UAVs, MDs) gets integer ticks only.
    let integers = all_integers(xs());
    let distinct = {
        let mut v: Vec<f64> = xs().collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v.len()
    };
    let mut chart = ChartBuilder::on(&plot)
        .caption(title, ("sans-serif", TITLE))
        .margin(18)
        .margin_right(44)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(
            (x0 - xpad)..(x1 + xpad),
            if y0 >= 0.0 { (y0 - ypad).max(0.0) } else { y0 - ypad }..(y1 + ypad),
        )?;
    let x_ticks = if integers { distinct.clamp(2, 8) } else { 6 };
    let axes = Axes { x: x_label, y: y_label, ticks: (x_ticks, 6), integer_x: integers, light_grid: false };
    draw_axes(&mut chart, axes)?;
    for s in series {
        let (k, c) = (s.style, series_color(s.style));
        let line: Vec<(f64, f64)> = s.points.iter().map(|p| (p[0], p[1])).filter(|p| p.1.is_finite()).collect();
        draw_line(&mut chart, line.clone(), k, c)?;
        chart.draw_series(
            s.points
                .iter()
                .filter(|p| p[2].is_finite() && p[3].is_finite())
                .map(|p| PathElement::new(vec![(p[0], p[2]), (p[0], p[3])], c.stroke_width(1))),
        )?;
        for &p in &line {
            draw_marker(&mut chart, p, k, c, 5)?;
        }
        let bad: Vec<(f64, f64)> = line.iter().copied().filter(|(x, _)| s.invalid.contains(x)).collect();
        chart.draw_series(bad.into_iter().map(|p| Cross::new(p, 13, BLACK.stroke_width(3))))?;
    }
    draw_legend(&legend, 0, keys)?;
    Ok(())
}
