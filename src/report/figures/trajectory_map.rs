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
    // The map's pixel size follows the area; the legend panel is beside it.
    let (mut dw, mut dh) = if aspect >= 1.0 { (900.0, 900.0 / aspect) } else { (760.0 * aspect, 760.0) };
    if dh < 320.0 {
        dh = 320.0;
        dw = (320.0 * aspect).min(1600.0);
    }
    if dw < 320.0 {
        dw = 320.0;
    }
    let map_w = dw as u32 + 70 + 40;
    let keys = trajectory_keys(s);
    let map_h = (dh as u32 + 55 + 50 + 40).max(90 + 28 * keys.len() as u32);
    render!((map_w + 330, map_h), draw_trajectory(s, map_w, &keys))
}

pub(super) fn trajectory_keys(s: &Schedule) -> Vec<(Key, String)> {
    let mut keys = vec![(Key::Triangle(BLACK), "tower".to_string())];
    keys.push((Key::Line { color: RGBColor(150, 150, 150), width: 3, dash: None }, "power line".into()));
    for u in &s.uavs {
        keys.push((
            Key::Series { k: u.id, color: uav_color(u.id), marker: true },
            format!("UAV {} ({:.1} kJ)", u.id + 1, u.energy_j / 1e3),
        ));
    }
    keys.push((Key::Line { color: faded(GREY, 0.6), width: 1, dash: None }, "uplink (collection slot)".into()));
    keys.push((Key::Dot { color: GREY, filled: true }, "device, collected (UAV colour)".into()));
    keys.push((Key::Dot { color: GREY, filled: false }, "device, missed".into()));
    keys.push((Key::Dot { color: GREEN, filled: true }, "start".into()));
    keys.push((Key::Cross(RED), "goal".into()));
    if !s.links.is_empty() {
        keys.push((
            Key::Dot { color: ORANGE, filled: true },
            format!("link tight (margin < {:.0} %)", 100.0 * TIGHT_MARGIN),
        ));
        keys.push((Key::Cross(RGBColor(200, 0, 0)), "link infeasible".into()));
    }
    keys
}

/// Link `k`'s colour (a palette apart from the UAVs').
pub(super) fn link_color(k: usize) -> RGBColor {
    const LINKS: [RGBColor; 6] = [
        RGBColor(0, 114, 178),
        RGBColor(213, 94, 0),
        RGBColor(0, 158, 115),
        RGBColor(204, 121, 167),
        RGBColor(86, 180, 233),
        RGBColor(120, 120, 40),
    ];
    LINKS[k % LINKS.len()]
}

pub(super) fn draw_trajectory<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    s: &Schedule,
    map_w: u32,
    keys: &[(Key, String)],
) -> Res
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let (map, legend) = root.split_horizontally(map_w);
    let inst = &s.instance;
    let [w, h] = inst.area_m;
    let area = map.titled(&title_of(s), ("sans-serif", TITLE))?;
    let build = |x: std::ops::Range<f64>, y: std::ops::Range<f64>| {
        ChartBuilder::on(&area).margin(20).x_label_area_size(55).y_label_area_size(70).build_cartesian_2d(x, y)
    };
    // Equal aspect: widen the range of one axis to the pixel ratio.
    let probe = build(0.0..w, 0.0..h)?;
    let (pw, ph) = probe.plotting_area().dim_in_pixel();
    drop(probe);
    let (xs, ys) = equal_aspect(pw, ph, w, h);
    let mut chart = build(xs, ys)?;
    chart
        .configure_mesh()
        .x_desc("x, east (m)")
        .y_desc("y, north (m)")
        .label_style(("sans-serif", LABEL))
        .axis_desc_style(("sans-serif", AXIS))
        .light_line_style(LIGHT)
        .draw()?;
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
    // The link state along the tracks.
    for u in &s.uavs {
        for r in u.flown() {
            let p = (r.position_m[0], r.position_m[1]);
            match link_state(s, u.id, r.t) {
                1 => chart.plotting_area().draw(&Circle::new(p, 3, ORANGE.filled()))?,
                2 => chart.plotting_area().draw(&Cross::new(p, 5, RGBColor(200, 0, 0).stroke_width(2)))?,
                _ => {}
            }
        }
    }
    let who = collectors(s);
    chart.draw_series(inst.devices.iter().zip(&who).map(|(d, w)| {
        let style = match w {
            Some(m) => uav_color(*m).filled(),
            None => GREY.stroke_width(2),
        };
        Circle::new((d.position_m[0], d.position_m[1]), 6, style)
    }))?;
    chart.draw_series(std::iter::once(Circle::new((inst.start_m[0], inst.start_m[1]), 9, GREEN.filled())))?;
    chart.draw_series(std::iter::once(Cross::new((inst.goal_m[0], inst.goal_m[1]), 10, RED.stroke_width(3))))?;
    draw_legend(&legend, 70, keys)?;
    Ok(())
}
