//! The comparison bars of several methods per instance.

use super::style::*;
use crate::report::{Row, register_font};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// The grouped bar chart of a comparison: energy per method per instance,
/// the proven lower bound across each group, runs that violate a
/// constraint hatched and crossed, the legend beside the bars.
pub fn comparison(scenario: &str, rows: &[Row]) -> Figure {
    let lines = rows.iter().map(|r| r.sweep.len()).max().unwrap_or(1).max(1) as u32;
    let plot_h = PLOT_H + LINE_H * lines;
    render!((WIDTH, plot_h + legend_height(&bar_keys(rows), WIDTH)), draw_comparison(scenario, rows, plot_h))
}

/// The height of the bars' area, and of one line of an instance label.
const PLOT_H: u32 = 700;
const LINE_H: u32 = 42;

fn methods_of(rows: &[Row]) -> Vec<&str> {
    let mut methods: Vec<&str> = Vec::new();
    for r in rows {
        if !methods.contains(&r.method.as_str()) {
            methods.push(&r.method);
        }
    }
    methods
}

/// The legend: each method's colour and marker (the marker sits on its
/// bars, so the bars read in grey too), the bounds, the violations.
fn bar_keys(rows: &[Row]) -> Vec<(Key, String)> {
    let mut keys: Vec<(Key, String)> = methods_of(rows)
        .iter()
        .enumerate()
        .map(|(mi, m)| {
            let k = series_style(m, mi);
            (Key::BarMarker(k, series_color(k)), m.to_string())
        })
        .collect();
    if rows.iter().any(|r| r.lower_bound.as_ref().is_some_and(|b| b.value_j.is_finite())) {
        keys.push((Key::Line { color: BLACK, width: 3, dash: None }, "its proven lower bound".into()));
    }
    if rows.iter().any(|r| r.violations > 0) {
        keys.push((Key::Cross(BLACK), "violates a constraint".into()));
    }
    keys
}

pub(super) fn draw_comparison<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    scenario: &str,
    rows: &[Row],
    plot_h: u32,
) -> Res
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let mut instances: Vec<&str> = Vec::new();
    for r in rows {
        if !instances.contains(&r.instance.as_str()) {
            instances.push(&r.instance);
        }
    }
    let methods = methods_of(rows);
    let ymax = rows
        .iter()
        .flat_map(|r| [r.energy_j, r.lower_bound.as_ref().map_or(0.0, |b| b.value_j)])
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max)
        / 1e5
        * 1.12
        + 1e-9;
    let (plot, legend) = root.split_vertically(plot_h);
    let n = instances.len().max(1) as f64;
    // An instance's label: its swept values (`uavs=3`), one per line.
    let labels: Vec<Vec<String>> = instances
        .iter()
        .map(|name| {
            let sweep = rows.iter().find(|r| r.instance == *name).map(|r| r.sweep.as_slice()).unwrap_or_default();
            if sweep.is_empty() {
                vec![name.to_string()]
            } else {
                sweep.iter().map(|p| format!("{}={}", short(&p.parameter), p.display)).collect()
            }
        })
        .collect();
    let lines = labels.iter().map(Vec::len).max().unwrap_or(1) as u32;
    let mut chart = ChartBuilder::on(&plot)
        .caption(format!("{scenario}: total energy per method"), ("sans-serif", TITLE))
        .margin(16)
        .margin_right(44)
        .x_label_area_size(30 + LINE_H * lines)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(0.0..n, 0.0..ymax)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .y_labels(6)
        .y_label_formatter(&tick)
        .y_desc("energy (x1e5 J)")
        .label_style(("sans-serif", LABEL))
        .axis_desc_style(("sans-serif", AXIS))
        .draw()?;
    let k = methods.len().max(1) as f64;
    let bad = BLACK;
    for (mi, m) in methods.iter().enumerate() {
        let style = series_style(m, mi);
        let c = series_color(style);
        for r in rows.iter().filter(|r| r.method == *m) {
            let Some(i) = instances.iter().position(|x| *x == r.instance) else { continue };
            let x0 = i as f64 + 0.1 + 0.8 * mi as f64 / k;
            let x1 = x0 + 0.8 / k * 0.9;
            let y = r.energy_j / 1e5;
            if r.violations == 0 {
                chart.draw_series(std::iter::once(Rectangle::new([(x0, 0.0), (x1, y)], c.filled())))?;
                // The method's marker, white inside the bar's top (above a
                // short bar, in its colour): the bars read without colour.
                let mid = (x0 + x1) / 2.0;
                if y > 0.12 * ymax {
                    draw_marker(&mut chart, (mid, y - 0.045 * ymax), style, WHITE, 7)?;
                } else {
                    draw_marker(&mut chart, (mid, y + 0.04 * ymax), style, c, 7)?;
                }
            } else {
                // Hatched, outlined and crossed: never mistaken for a valid run.
                chart.draw_series(std::iter::once(Rectangle::new([(x0, 0.0), (x1, y)], faded(c, 0.25).filled())))?;
                chart.draw_series(std::iter::once(Rectangle::new([(x0, 0.0), (x1, y)], bad.stroke_width(2))))?;
                let steps = 8;
                chart.draw_series((1..steps).map(|j| {
                    let yy = y * j as f64 / steps as f64;
                    PathElement::new(vec![(x0, yy), (x1, (yy + y / steps as f64).min(y))], bad.stroke_width(1))
                }))?;
                chart.draw_series(std::iter::once(Cross::new(((x0 + x1) / 2.0, y), 8, bad.stroke_width(3))))?;
            }
            // This run's own proven bound (each method's hardware has its
            // own: drl-sc's radar weighs), across its bar, over it.
            if let Some(b) = r.lower_bound.as_ref().map(|b| b.value_j / 1e5).filter(|b| b.is_finite()) {
                let pad = (x1 - x0) * 0.12;
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(x0 - pad, b), (x1 + pad, b)],
                    BLACK.stroke_width(3),
                )))?;
            }
        }
    }

    // Instance names under their groups, one swept value per line (pixel
    // positions from the chart).
    let style = TextStyle::from(("sans-serif", LABEL).into_font()).pos(Pos::new(HPos::Center, VPos::Top));
    for (i, lines) in labels.iter().enumerate() {
        let (px, py) = chart.backend_coord(&(i as f64 + 0.5, 0.0));
        for (j, line) in lines.iter().enumerate() {
            plot.draw(&Text::new(line.clone(), (px, py + 12 + LINE_H as i32 * j as i32), style.clone()))?;
        }
    }
    draw_legend(&legend, 0, &bar_keys(rows))?;
    Ok(())
}
