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
    let gantt_h = 140 + 46 * m as u32;
    let panels = if s.links.is_empty() { 0 } else { 3 };
    render!((1350, gantt_h + 280 * panels), draw_timeline(s, gantt_h))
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
    let (plot, legend) = top.split_horizontally(1050);
    let area = plot.titled(&format!("{}: slot by slot", title_of(s)), ("sans-serif", TITLE))?;
    let m = s.uavs.len();
    let mut chart = ChartBuilder::on(&area)
        .margin(14)
        .x_label_area_size(50)
        .y_label_area_size(90)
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
        // The device id at the start of each run of slots serving it.
        let mut prev: Option<u32> = None;
        for r in rows {
            if r.device.is_some() && r.device != prev {
                // Numbered from 1, as in every text for people.
                let id = r.device.unwrap_or(0) + 1;
                chart.draw_series(std::iter::once(Text::new(
                    format!("{id}"),
                    (r.t as f64 * s.slot_s, y + 0.48),
                    ("sans-serif", 13),
                )))?;
            }
            prev = r.device;
        }
    }
    let c0 = uav_color(0);
    draw_legend(
        &legend,
        60,
        &[
            (Key::Bar(c0), "collecting, SINR met (id above)".into()),
            (Key::Bar(ORANGE), "scheduled, SINR below threshold".into()),
            (Key::Bar(faded(c0, 0.25)), "flying".into()),
            (Key::Bar(RGBColor(200, 200, 200)), "hovering".into()),
            (Key::Note, "colour: the UAV".into()),
        ],
    )?;
    if s.links.is_empty() {
        return Ok(());
    }
    let panels = rest.split_evenly((3, 1));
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
    let link_keys = |extra: Vec<(Key, String)>| {
        let mut keys: Vec<(Key, String)> = s
            .links
            .iter()
            .enumerate()
            .map(|(k, l)| {
                (Key::Series { k, color: link_color(k), marker: false }, format!("link {}-{}", l.from + 1, l.to + 1))
            })
            .collect();
        keys.extend(extra);
        keys
    };
    let edge = BLACK;
    type Panel<'a> = (&'a str, &'a Vec<Vec<(f64, f64)>>, Option<f64>);
    let specs: [Panel; 3] = [
        ("inter-UAV distance (m)", &dist, None),
        ("minimum total power p_min (W)", &pmin, Some(p_max)),
        ("power margin (p_max - p_min) / p_max", &margin, Some(0.0)),
    ];
    for (panel, (label, data, edge_y)) in panels.iter().zip(specs) {
        let (plot, legend) = panel.split_horizontally(1050);
        let ys = || data.iter().flatten().map(|p| p.1).chain(edge_y);
        let (lo, hi) = (ys().fold(f64::INFINITY, f64::min), ys().fold(f64::NEG_INFINITY, f64::max));
        let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
        let pad = ((hi - lo) * 0.08).max(hi.abs() * 0.02).max(1e-9);
        let mut chart = ChartBuilder::on(&plot)
            .margin(14)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc(label)
            .label_style(("sans-serif", LABEL))
            .axis_desc_style(("sans-serif", 16))
            .light_line_style(LIGHT)
            .draw()?;
        for (k, line) in data.iter().enumerate() {
            draw_line(&mut chart, line.clone(), k, link_color(k))?;
        }
        let mut extra = Vec::new();
        if let Some(e) = edge_y {
            chart.draw_series(DashedLineSeries::new(vec![(0.0, e), (t_end, e)], 8, 5, edge.stroke_width(2)))?;
            extra.push((Key::Line { color: edge, width: 2, dash: Some((8, 5)) }, "feasibility edge".to_string()));
            chart.draw_series(infeasible.iter().map(|t| Cross::new((*t, e), 6, RED.stroke_width(2))))?;
            if !infeasible.is_empty() {
                extra.push((Key::Cross(RED), "infeasible slot".to_string()));
            }
        }
        draw_legend(&legend, 40, &link_keys(extra))?;
    }
    Ok(())
}
