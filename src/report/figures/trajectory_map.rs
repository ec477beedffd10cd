//! The trajectory map: towers and lines, devices, each UAV's track, and
//! the link state along it.

use super::style::*;
use crate::report::{collectors, register_font, uav_color};
use crate::schedule::Schedule;
use plotters::coord::Shift;
use plotters::prelude::*;

pub(super) fn title_of(s: &Schedule) -> String {
    if s.instance_name.is_empty() {
        format!("{} - {}", s.scenario, s.method)
    } else {
        format!("{} [{}] - {}", s.scenario, s.instance_name, s.method)
    }
}

/// The state of UAV `m`'s links in slot `t`: 0 fine, 1 tight, 2 infeasible.
pub(super) fn link_state(s: &Schedule, m: usize, t: usize) -> u8 {
    let mut worst = 0;
    for l in s.links.iter().filter(|l| l.from == m || l.to == m) {
        if let Some(r) = l.slots.iter().find(|r| r.t == t) {
            let st = if !r.record.feasible {
                2
            } else if r.record.margin.is_some_and(|g| g < TIGHT_MARGIN) {
                1
            } else {
                0
            };
            worst = worst.max(st);
        }
    }
    worst
}

/// The trajectory figure: the corridor at equal aspect, each UAV with its
/// own colour, line style and markers, the uplinks of its collection
/// slots, the link state along the tracks, devices collected (in the
/// collecting UAV's colour) and missed, and the legend beside the map.
pub fn trajectory(s: &Schedule) -> Figure {
    let [w, h] = s.instance.area_m;
    let aspect = if w > 0.0 && h > 0.0 { w / h } else { 1.0 };
    // The map takes the column's width (its height follows the area, within
    // bounds); the legend is below it.
    let plot_w = f64::from(WIDTH - Y_LABEL_AREA - 40);
    let plot_h = (plot_w / aspect).clamp(320.0, 1.2 * plot_w);
    let map_h = plot_h as u32 + X_LABEL_AREA + 40 + TITLE + 30;
    let keys = trajectory_keys(s);
    render!((WIDTH, map_h + legend_height(&keys, WIDTH)), draw_trajectory(s, map_h, &keys))
}

pub(super) fn trajectory_keys(s: &Schedule) -> Vec<(Key, String)> {
    let mut keys = vec![(Key::Triangle(BLACK), "tower".to_string())];
    keys.push((Key::Line { color: RGBColor(150, 150, 150), width: 3, dash: None }, "line".into()));
    for u in &s.uavs {
        keys.push((
            Key::Series { k: u.id, color: uav_color(u.id), marker: true },
            format!("UAV {} ({:.1} kJ)", u.id + 1, u.energy_j / 1e3),
        ));
    }
    keys.push((Key::Line { color: faded(GREY, 0.6), width: 1, dash: None }, "uplink".into()));
    keys.push((Key::Note, "MD collected: its UAV's marker".into()));
    keys.push((Key::Dot { color: GREY, filled: false }, "MD missed".into()));
    keys.push((Key::Dot { color: BLACK, filled: true }, "start".into()));
    keys.push((Key::Diamond(BLACK), "goal".into()));
    if !s.links.is_empty() {
        keys.push((Key::Dot { color: ORANGE, filled: true }, format!("link tight (< {:.0} %)", 100.0 * TIGHT_MARGIN)));
    }
    // One overlay per link that failed, named, with its count of slots.
    for (k, l) in s.links.iter().enumerate() {
        let n = l.slots.iter().filter(|r| !r.record.feasible).count();
        if n > 0 {
            keys.push((
                Key::Line { color: OVERLAY, width: 3, dash: line_style(k + 1) },
                format!("link {}-{} infeasible ({n})", l.from + 1, l.to + 1),
            ));
        }
    }
    keys
}

/// The overlay of infeasible links on the map: dark grey (the UAVs own the
/// colours there), one dash pattern per link.
const OVERLAY: RGBColor = RGBColor(60, 60, 60);
/// At most this many segments of one link are drawn (evenly spread over
/// its infeasible slots), so the overlay never hides the tracks.
const OVERLAY_SEGMENTS: usize = 12;

/// Link `k`'s colour: the palette from its far end (vermillion first, so
/// the first link's overlay stands apart from UAV 1's blue track).
pub(super) fn link_color(k: usize) -> RGBColor {
    let (r, g, b) = crate::report::palette(k + 1);
    RGBColor(r, g, b)
}

pub(super) fn draw_trajectory<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    s: &Schedule,
    map_h: u32,
    keys: &[(Key, String)],
) -> Res
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (map, legend) = root.split_vertically(map_h);
    let inst = &s.instance;
    let [w, h] = inst.area_m;
    let area = map.margin(12, 0, 0, 24).titled(&title_of(s), ("sans-serif", TITLE))?;
    let build = |x: std::ops::Range<f64>, y: std::ops::Range<f64>| {
        ChartBuilder::on(&area)
            .margin(20)
            .margin_right(44)
            .x_label_area_size(X_LABEL_AREA)
            .y_label_area_size(Y_LABEL_AREA)
            .build_cartesian_2d(x, y)
    };
    // Equal aspect: widen the range of one axis to the pixel ratio.
    let probe = build(0.0..w, 0.0..h)?;
    let (pw, ph) = probe.plotting_area().dim_in_pixel();
    drop(probe);
    let (xs, ys) = equal_aspect(pw, ph, w, h);
    let mut chart = build(xs, ys)?;
    let axes = Axes { x: "east (m)", y: "north (m)", ticks: (5, 5), integer_x: false, light_grid: true };
    draw_axes(&mut chart, axes)?;
    // The area's border.
    chart.draw_series(std::iter::once(PathElement::new(
        vec![(0.0, 0.0), (w, 0.0), (w, h), (0.0, h), (0.0, 0.0)],
        BLACK.mix(0.5).stroke_width(1),
    )))?;
    for l in &inst.lines {
        let (Some(a), Some(b)) = (inst.towers_m.get(l[0]), inst.towers_m.get(l[1])) else { continue };
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(a[0], a[1]), (b[0], b[1])],
            RGBColor(150, 150, 150).stroke_width(3),
        )))?;
    }
    chart.draw_series(inst.towers_m.iter().map(|t| TriangleMarker::new((t[0], t[1]), 7, BLACK.filled())))?;
    // Uplinks: a thin ray from the UAV to the device in each collection slot.
    let th = inst.md_sinr_threshold;
    for u in &s.uavs {
        let c = uav_color(u.id);
        let rays: Vec<PathElement<(f64, f64)>> = s.uavs[u.id]
            .flown()
            .iter()
            .filter_map(|r| {
                let d = inst.devices.get(r.device? as usize)?;
                (r.sinr? >= th).then(|| {
                    PathElement::new(
                        vec![(r.position_m[0], r.position_m[1]), (d.position_m[0], d.position_m[1])],
                        faded(c, 0.45).stroke_width(1),
                    )
                })
            })
            .collect();
        chart.draw_series(rays)?;
    }
    for u in &s.uavs {
        let c = uav_color(u.id);
        let mut pts: Vec<(f64, f64)> = u.flown().iter().map(|r| (r.position_m[0], r.position_m[1])).collect();
        pts.push((u.final_position_m[0], u.final_position_m[1]));
        draw_line(&mut chart, pts, u.id, c)?;
        // Markers at ten evenly spaced points tell the tracks apart without
        // a colour (and without hiding them).
        let rows = u.flown();
        let every = (rows.len() / 10).max(1);
        for r in rows.iter().step_by(every) {
            draw_marker(&mut chart, (r.position_m[0], r.position_m[1]), u.id, c, 5)?;
        }
    }
    // Tight links: a dot on the track where a link of the UAV is tight.
    for u in &s.uavs {
        for r in u.flown() {
            if link_state(s, u.id, r.t) == 1 {
                chart.plotting_area().draw(&Circle::new((r.position_m[0], r.position_m[1]), 3, ORANGE.filled()))?;
            }
        }
    }
    // Infeasible links: the segment between the two ends, per link in its
    // own colour and dash, in every slot the link failed.
    let at = |m: usize, t: usize| -> Option<(f64, f64)> {
        let rows = s.uavs.get(m)?.flown();
        let r = rows.get(t).filter(|r| r.t == t).or_else(|| rows.iter().find(|r| r.t == t))?;
        Some((r.position_m[0], r.position_m[1]))
    };
    for (k, l) in s.links.iter().enumerate() {
        let bad: Vec<usize> = l.slots.iter().filter(|r| !r.record.feasible).map(|r| r.t).collect();
        let every = bad.len().div_ceil(OVERLAY_SEGMENTS).max(1);
        for &t in bad.iter().step_by(every) {
            if let (Some(a), Some(b)) = (at(l.from, t), at(l.to, t)) {
                let style = OVERLAY.mix(0.8).stroke_width(3);
                match line_style(k + 1) {
                    Some((d, g)) => chart.draw_series(DashedLineSeries::new(vec![a, b], d, g, style))?,
                    None => chart.draw_series(LineSeries::new(vec![a, b], style))?,
                };
            }
        }
    }
    // Devices: a collected one wears its UAV's marker and colour, a missed
    // one is a hollow grey ring.
    let who = collectors(s);
    for (d, w) in inst.devices.iter().zip(&who) {
        let p = (d.position_m[0], d.position_m[1]);
        match w {
            Some(m) => draw_marker(&mut chart, p, *m, uav_color(*m), 6)?,
            None => chart.plotting_area().draw(&Circle::new(p, 6, GREY.stroke_width(2)))?,
        }
    }
    chart.draw_series(std::iter::once(Circle::new((inst.start_m[0], inst.start_m[1]), 9, BLACK.filled())))?;
    let (gx, gy) = (inst.goal_m[0], inst.goal_m[1]);
    chart.plotting_area().draw(
        &(EmptyElement::at((gx, gy))
            + PathElement::new(vec![(0, -12), (12, 0), (0, 12), (-12, 0), (0, -12)], BLACK.stroke_width(3))),
    )?;
    draw_legend(&legend, 0, keys)?;
    Ok(())
}
