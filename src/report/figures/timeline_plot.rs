//! The slot-by-slot timeline: collections, speeds, link distances,
//! powers and margins.

use super::style::*;
use super::trajectory_map::{link_color, title_of};
use crate::report::{register_font, uav_color};
use crate::schedule::Schedule;
use plotters::coord::Shift;
use plotters::prelude::*;

/// The timeline of a schedule: per UAV, what each slot did (collecting,
/// with the device id; flying; hovering); per link, the distance, the
/// minimum power with the feasibility edge `p_max`, and the power margin
/// with its edge at 0, infeasible slots marked.
pub fn timeline(s: &Schedule) -> Figure {
    let m = s.uavs.len();
    let gantt_h = TITLE + 60 + X_LABEL_AREA + 80 * m as u32 + legend_height(&gantt_keys(), WIDTH);
    let panels = if s.links.is_empty() { 0 } else { 3 };
    let links_h = if panels == 0 { 0 } else { 3 * PANEL_H + legend_height(&link_keys(s), WIDTH) };
    render!((WIDTH, gantt_h + links_h), draw_timeline(s, gantt_h))
}

/// The height of one link panel.
const PANEL_H: u32 = 430;

fn gantt_keys() -> Vec<(Key, String)> {
    let c0 = uav_color(0);
    vec![
        (Key::Bar(c0), "collecting (MD above)".into()),
        (Key::Bar(ORANGE), "SINR below threshold".into()),
        (Key::Bar(faded(c0, 0.25)), "flying".into()),
        (Key::Bar(RGBColor(200, 200, 200)), "hovering".into()),
        (Key::Note, "colour: the UAV".into()),
    ]
}

fn link_keys(s: &Schedule) -> Vec<(Key, String)> {
    let mut keys: Vec<(Key, String)> = s
        .links
        .iter()
        .enumerate()
        .map(|(k, l)| {
            (Key::Series { k, color: link_color(k), marker: false }, format!("link {}-{}", l.from + 1, l.to + 1))
        })
        .collect();
    keys.push((Key::Line { color: BLACK, width: 2, dash: Some((8, 5)) }, "feasibility edge".to_string()));
    if s.links.iter().any(|l| l.slots.iter().any(|r| !r.record.feasible)) {
        keys.push((Key::Cross(BLACK), "infeasible slot".to_string()));
    }
    keys
}

pub(super) fn draw_timeline<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, s: &Schedule, gantt_h: u32) -> Res
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let inst = &s.instance;
    let th = inst.md_sinr_threshold;
    let end_slot = s.uavs.iter().map(|u| u.flown().len()).max().unwrap_or(0).max(1);
    let t_end = end_slot as f64 * s.slot_s;
    let (top, rest) = root.split_vertically(gantt_h);
    let (plot, legend) = top.split_vertically(gantt_h - legend_height(&gantt_keys(), WIDTH));
    let area = plot.margin(12, 0, 0, 24).titled(&format!("{}: slot by slot", title_of(s)), ("sans-serif", TITLE))?;
    let m = s.uavs.len();
    let mut chart = ChartBuilder::on(&area)
        .margin(14)
        .margin_right(44)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(0.0..t_end, -0.6..(m as f64 - 0.4))?;
    chart
        .configure_mesh()
        .disable_y_mesh()
        .y_labels(m.max(1))
        .y_label_formatter(&|y| {
            let k = y.round();
            if (y - k).abs() < 1e-6 && k >= 0.0 { format!("UAV {}", k as usize + 1) } else { String::new() }
        })
        .x_desc("time (s)")
        .x_labels(6)
        .x_label_formatter(&tick)
        .label_style(("sans-serif", LABEL))
        .axis_desc_style(("sans-serif", AXIS))
        .light_line_style(LIGHT)
        .draw()?;
    for u in &s.uavs {
        let c = uav_color(u.id);
        let y = u.id as f64;
        let rows = u.flown();
        let bars: Vec<Rectangle<(f64, f64)>> = rows
            .iter()
            .map(|r| {
                let (t0, t1) = (r.t as f64 * s.slot_s, (r.t + 1) as f64 * s.slot_s);
                let style = match (r.device, r.sinr) {
                    (Some(_), Some(x)) if x >= th => c.filled(),
                    (Some(_), _) => ORANGE.filled(),
                    _ if r.speed_m_s > 0.0 => faded(c, 0.25).filled(),
                    _ => RGBColor(200, 200, 200).filled(),
                };
                Rectangle::new([(t0, y - 0.3), (t1, y + 0.3)], style)
            })
            .collect();
        chart.draw_series(bars)?;
        // The device number (from 1) at the start of each run of slots
        // serving it, unless it would run into the previous number.
        let mut prev: Option<u32> = None;
        let mut free_from = i32::MIN;
        for r in rows {
            if r.device.is_some() && r.device != prev {
                let text = format!("{}", r.device.unwrap_or(0) + 1);
                let at = (r.t as f64 * s.slot_s, y + 0.48);
                let px = chart.backend_coord(&at).0;
                let width = (text.chars().count() as f64 * 0.6 * f64::from(LABEL)).ceil() as i32 + 8;
                if px >= free_from {
                    chart.draw_series(std::iter::once(Text::new(text, at, ("sans-serif", LABEL))))?;
                    free_from = px + width;
                }
            }
            prev = r.device;
        }
    }
    draw_legend(&legend, 0, &gantt_keys())?;
    if s.links.is_empty() {
        return Ok(());
    }
    let (panels_area, links_legend) = rest.split_vertically(3 * PANEL_H);
    let panels = panels_area.split_evenly((3, 1));
    let p_max = inst.isac.max_power_w;
    let series = |f: &dyn Fn(&crate::schedule::LinkRow) -> Option<f64>| -> Vec<Vec<(f64, f64)>> {
        s.links
            .iter()
            .map(|l| {
                l.slots
                    .iter()
                    .filter(|r| r.t < end_slot)
                    .filter_map(|r| f(r).map(|v| ((r.t as f64 + 0.5) * s.slot_s, v)))
                    .collect()
            })
            .collect()
    };
    let infeasible: Vec<f64> = {
        let mut v: Vec<f64> = s
            .links
            .iter()
            .flat_map(|l| l.slots.iter().filter(|r| r.t < end_slot && !r.record.feasible))
            .map(|r| (r.t as f64 + 0.5) * s.slot_s)
            .collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    let dist = series(&|r| Some(r.distance_m));
    let pmin = series(&|r| r.record.p_min_w.filter(|p| p.is_finite()));
    let margin = series(&|r| r.record.margin.filter(|g| g.is_finite()));
    let edge = BLACK;
    type Panel<'a> = (&'a str, &'a Vec<Vec<(f64, f64)>>, Option<f64>);
    let specs: [Panel; 3] =
        [("distance (m)", &dist, None), ("p_min (W)", &pmin, Some(p_max)), ("power margin", &margin, Some(0.0))];
    for (plot, (label, data, edge_y)) in panels.iter().zip(specs) {
        let ys = || data.iter().flatten().map(|p| p.1).chain(edge_y);
        let (lo, hi) = (ys().fold(f64::INFINITY, f64::min), ys().fold(f64::NEG_INFINITY, f64::max));
        let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
        let pad = ((hi - lo) * 0.08).max(hi.abs() * 0.02).max(1e-9);
        let mut chart = ChartBuilder::on(plot)
            .margin(14)
            .margin_right(44)
            .x_label_area_size(X_LABEL_AREA)
            .y_label_area_size(Y_LABEL_AREA)
            .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))?;
        let axes = Axes { x: "time (s)", y: label, ticks: (6, 4), integer_x: false, light_grid: true };
        draw_axes(&mut chart, axes)?;
        for (k, line) in data.iter().enumerate() {
            draw_line(&mut chart, line.clone(), k, link_color(k))?;
        }
        if let Some(e) = edge_y {
            chart.draw_series(DashedLineSeries::new(vec![(0.0, e), (t_end, e)], 8, 5, edge.stroke_width(2)))?;
            chart.draw_series(infeasible.iter().map(|t| Cross::new((*t, e), 8, BLACK.stroke_width(2))))?;
        }
    }
    draw_legend(&links_legend, 0, &link_keys(s))?;
    Ok(())
}
