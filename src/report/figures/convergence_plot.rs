//! Convergence: the curves a method records, one panel per quantity.

use super::style::*;
use crate::outcome::{MethodReport, Series};
use crate::report::{register_font, uav_color};
use plotters::coord::Shift;
use plotters::prelude::*;

/// The method's recorded curves (e.g. PSO's and GA's best fitness per
/// iteration), one panel per quantity (y label), stacked; `None` when it
/// recorded none.
pub fn convergence(title: &str, m: &MethodReport) -> Option<Figure> {
    let series: Vec<&Series> = m.history.iter().filter(|h| h.points.len() > 1).collect();
    if series.is_empty() {
        return None;
    }
    let ys = || series.iter().flat_map(|h| h.points.iter().map(|p| p[1])).filter(|y| y.is_finite());
    ys().next()?;
    let mut panels: Vec<Vec<&Series>> = Vec::new();
    for h in series {
        match panels.iter_mut().find(|p| p[0].y_label == h.y_label) {
            Some(p) => p.push(h),
            None => panels.push(vec![h]),
        }
    }
    panels.retain(|p| p.iter().any(|h| h.points.iter().any(|q| q[1].is_finite())));
    let h: u32 = panels.iter().map(|p| PANEL_H + legend_height(&keys_of(p), WIDTH)).sum();
    Some(render!((WIDTH, h), draw_panels(title, &panels)))
}

/// The height of one panel's data area (title, plot, axes).
const PANEL_H: u32 = 700;

fn keys_of(series: &[&Series]) -> Vec<(Key, String)> {
    series
        .iter()
        .enumerate()
        .map(|(k, h)| (Key::Series { k, color: uav_color(k), marker: false }, h.name.clone()))
        .collect()
}

pub(super) fn draw_panels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    panels: &[Vec<&Series>],
) -> Res
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let mut rest = root.clone();
    for (k, series) in panels.iter().enumerate() {
        let h = PANEL_H + legend_height(&keys_of(series), WIDTH);
        let (area, below) = rest.split_vertically(h);
        draw_convergence(&area, if k == 0 { title } else { "" }, series)?;
        rest = below;
    }
    Ok(())
}

pub(super) fn draw_convergence<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    series: &[&Series],
) -> Res
where
    DB::ErrorType: 'static,
{
    let xmax = series.iter().flat_map(|h| h.points.iter().map(|p| p[0])).fold(1.0, f64::max);
    let ys = || series.iter().flat_map(|h| h.points.iter().map(|p| p[1])).filter(|y| y.is_finite());
    let (ymin, ymax) = (ys().fold(f64::INFINITY, f64::min), ys().fold(f64::NEG_INFINITY, f64::max));
    // A flat curve (a search that found its best at once) spans 1 % of
    // its value, so the ticks stay few and short.
    let pad = ((ymax - ymin) * 0.08).max(ymax.abs() * 0.01).max(1e-9);
    let (plot, legend) = root.split_vertically(PANEL_H);
    let mut chart = ChartBuilder::on(&plot)
        .caption(title, ("sans-serif", TITLE))
        .margin(16)
        .margin_right(44)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(0.0..xmax, (ymin - pad)..(ymax + pad))?;
    // Episodes, iterations, generations: whole numbers.
    let integers = all_integers(series.iter().flat_map(|h| h.points.iter().map(|p| p[0])));
    let axes =
        Axes { x: &series[0].x_label, y: &series[0].y_label, ticks: (6, 6), integer_x: integers, light_grid: false };
    draw_axes(&mut chart, axes)?;
    for (k, h) in series.iter().enumerate() {
        draw_line(&mut chart, h.points.iter().map(|p| (p[0], p[1])).collect(), k, uav_color(k))?;
    }
    draw_legend(&legend, 0, &keys_of(series))?;
    Ok(())
}
