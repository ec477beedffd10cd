//! The comparison bars of several methods per instance.

use super::style::*;
use crate::report::{Row, register_font, uav_color};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// The grouped bar chart of a comparison: energy per method per instance,
/// the proven lower bound across each group, runs that violate a
/// constraint hatched and crossed, the legend beside the bars.
pub fn comparison(scenario: &str, rows: &[Row]) -> Figure {
    let lines = rows.iter().map(|r| r.sweep.len()).max().unwrap_or(1).max(1) as u32;
    render!((1300, 580 + 21 * lines), draw_comparison(scenario, rows))
}

pub(super) fn draw_comparison<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, scenario: &str, rows: &[Row]) -> Res
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let mut instances: Vec<&str> = Vec::new();
    let mut methods: Vec<&str> = Vec::new();
    for r in rows {
        if !instances.contains(&r.instance.as_str()) {
            instances.push(&r.instance);
        }
        if !methods.contains(&r.method.as_str()) {
            methods.push(&r.method);
        }
    }
    let ymax = rows
        .iter()
        .flat_map(|r| [r.energy_j, r.lower_bound.as_ref().map_or(0.0, |b| b.value_j)])
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max)
        / 1e5
        * 1.12
        + 1e-9;
    let (plot, legend) = root.split_horizontally(1000);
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
        .x_label_area_size(24 + 21 * lines)
        .y_label_area_size(90)
        .build_cartesian_2d(0.0..n, 0.0..ymax)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .y_desc("energy (x1e5 J)")
        .label_style(("sans-serif", LABEL))
        .axis_desc_style(("sans-serif", AXIS))
        .draw()?;
    let k = methods.len().max(1) as f64;
    let bad = RGBColor(200, 0, 0);
    for (mi, m) in methods.iter().enumerate() {
        let c = uav_color(mi);
        for r in rows.iter().filter(|r| r.method == *m) {
            let Some(i) = instances.iter().position(|x| *x == r.instance) else { continue };
            let x0 = i as f64 + 0.1 + 0.8 * mi as f64 / k;
            let x1 = x0 + 0.8 / k * 0.9;
            let y = r.energy_j / 1e5;
            if r.violations == 0 {
                chart.draw_series(std::iter::once(Rectangle::new([(x0, 0.0), (x1, y)], c.filled())))?;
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
        }
    }
    // The proven lower bound of each instance, across its bars.
    let mut any_bound = false;
    for (i, name) in instances.iter().enumerate() {
        let Some(b) = rows.iter().find(|r| r.instance == *name).and_then(|r| r.lower_bound.as_ref()) else { continue };
        let y = b.value_j / 1e5;
        if y.is_finite() {
            any_bound = true;
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(i as f64 + 0.05, y), (i as f64 + 0.95, y)],
                BLACK.stroke_width(3),
            )))?;
        }
    }
    // Instance names under their groups, one swept value per line (pixel
    // positions from the chart).
    let style = TextStyle::from(("sans-serif", LABEL).into_font()).pos(Pos::new(HPos::Center, VPos::Top));
    for (i, lines) in labels.iter().enumerate() {
        let (px, py) = chart.backend_coord(&(i as f64 + 0.5, 0.0));
        for (j, line) in lines.iter().enumerate() {
            plot.draw(&Text::new(line.clone(), (px, py + 10 + 21 * j as i32), style.clone()))?;
        }
    }
    let mut keys: Vec<(Key, String)> =
        methods.iter().enumerate().map(|(mi, m)| (Key::Bar(uav_color(mi)), m.to_string())).collect();
    if any_bound {
        keys.push((Key::Line { color: BLACK, width: 3, dash: None }, "proven lower bound".into()));
    }
    if rows.iter().any(|r| r.violations > 0) {
        keys.push((Key::Cross(bad), "violates a constraint".into()));
    }
    draw_legend(&legend, 70, &keys)?;
    Ok(())
}
