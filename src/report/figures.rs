//! The figures: each is drawn once by a function generic over the plotters
//! backend, then rendered as SVG (for papers) and as PNG (for slides).
//! Every figure keeps its legend outside the data, uses 16-26 px fonts,
//! and tells series apart by line style and marker as well as colour.

use super::{Row, collectors, register_font, uav_color};
use crate::schedule::Schedule;
use crate::solve::{MethodReport, Series};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// A figure as SVG text and PNG bytes (the same drawing).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Figure {
    pub svg: String,
    pub png: Vec<u8>,
}

type Res = Result<(), Box<dyn std::error::Error>>;
type Chart<'a, 'b, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Renders one drawing on both backends. `draw` is called twice, with the
/// same arguments, once per backend (it is pure).
macro_rules! render {
    ($size:expr, $draw:ident ( $($arg:expr),* )) => {{
        register_font();
        let size: (u32, u32) = $size;
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
            let _ = $draw(&root, $($arg),*);
            let _ = root.present();
        }
        let mut buf = vec![255u8; size.0 as usize * size.1 as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
            let _ = $draw(&root, $($arg),*);
            let _ = root.present();
        }
        Figure { svg, png: encode_png(&buf, size.0, size.1) }
    }};
}

fn encode_png(rgb: &[u8], w: u32, h: u32) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Best);
        if let Ok(mut wr) = enc.write_header() {
            let _ = wr.write_image_data(rgb);
        }
    }
    out
}

const TITLE: u32 = 26;
const LABEL: u32 = 17;
const AXIS: u32 = 19;
const KEY: u32 = 17;
const GREY: RGBColor = RGBColor(120, 120, 120);
const LIGHT: RGBColor = RGBColor(235, 235, 235);
const ORANGE: RGBColor = RGBColor(230, 145, 0);
/// A link is drawn as tight when its power margin is below this.
pub const TIGHT_MARGIN: f64 = 0.05;

/// Series `k`'s line: solid, dashed, dotted, dash-dot, in turn.
fn line_style(k: usize) -> Option<(u32, u32)> {
    match k % 4 {
        0 => None,
        1 => Some((12, 6)),
        2 => Some((3, 5)),
        _ => Some((16, 4)),
    }
}

fn draw_line<DB: DrawingBackend>(chart: &mut Chart<'_, '_, DB>, pts: Vec<(f64, f64)>, k: usize, c: RGBColor) -> Res
where
    DB::ErrorType: 'static,
{
    let style = c.stroke_width(2);
    match line_style(k) {
        None => chart.draw_series(LineSeries::new(pts, style))?,
        Some((a, b)) => chart.draw_series(DashedLineSeries::new(pts, a, b, style))?,
    };
    Ok(())
}

/// Series `k`'s marker: circle, triangle, square, diamond, in turn.
fn draw_marker<DB: DrawingBackend>(chart: &mut Chart<'_, '_, DB>, p: (f64, f64), k: usize, c: RGBColor, r: i32) -> Res
where
    DB::ErrorType: 'static,
{
    let area = chart.plotting_area();
    match k % 4 {
        0 => area.draw(&Circle::new(p, r, c.filled()))?,
        1 => area.draw(&TriangleMarker::new(p, r + 1, c.filled()))?,
        2 => area.draw(&(EmptyElement::at(p) + Rectangle::new([(-r, -r), (r, r)], c.filled())))?,
        _ => area.draw(
            &(EmptyElement::at(p) + Polygon::new(vec![(0, -r - 2), (r + 2, 0), (0, r + 2), (-r - 2, 0)], c.filled())),
        )?,
    }
    Ok(())
}

/// One entry of a legend drawn beside the data.
#[derive(Clone, Debug)]
pub(crate) enum Key {
    /// Series `k`'s line (and marker) in a colour.
    Series {
        k: usize,
        color: RGBColor,
        marker: bool,
    },
    Line {
        color: RGBColor,
        width: u32,
        dash: Option<(u32, u32)>,
    },
    Dot {
        color: RGBColor,
        filled: bool,
    },
    Triangle(RGBColor),
    Cross(RGBColor),
    Bar(RGBColor),
    /// A note without a symbol.
    Note,
}

fn draw_legend<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, top: i32, keys: &[(Key, String)]) -> Res
where
    DB::ErrorType: 'static,
{
    let font = ("sans-serif", KEY).into_font();
    for (i, (key, text)) in keys.iter().enumerate() {
        let y = top + 28 * i as i32;
        let seg = vec![(10, y), (50, y)];
        match key {
            Key::Series { k, color, marker } => {
                match line_style(*k) {
                    None => area.draw(&PathElement::new(seg, color.stroke_width(2)))?,
                    Some((a, b)) => area.draw(&DashedPathElement::new(seg, a, b, color.stroke_width(2)))?,
                }
                if *marker {
                    let c = *color;
                    match k % 4 {
                        0 => area.draw(&Circle::new((30, y), 5, c.filled()))?,
                        1 => area.draw(&TriangleMarker::new((30, y), 6, c.filled()))?,
                        2 => area.draw(&Rectangle::new([(25, y - 5), (35, y + 5)], c.filled()))?,
                        _ => area.draw(&Polygon::new(vec![(30, y - 7), (37, y), (30, y + 7), (23, y)], c.filled()))?,
                    }
                }
            }
            Key::Line { color, width, dash } => match dash {
                None => area.draw(&PathElement::new(seg, color.stroke_width(*width)))?,
                Some((a, b)) => area.draw(&DashedPathElement::new(seg, *a, *b, color.stroke_width(*width)))?,
            },
            Key::Dot { color, filled } => {
                let style = if *filled { color.filled() } else { color.stroke_width(2) };
                area.draw(&Circle::new((30, y), 6, style))?
            }
            Key::Triangle(c) => area.draw(&TriangleMarker::new((30, y), 7, c.filled()))?,
            Key::Cross(c) => area.draw(&Cross::new((30, y), 7, c.stroke_width(3)))?,
            Key::Bar(c) => area.draw(&Rectangle::new([(18, y - 7), (42, y + 7)], c.filled()))?,
            Key::Note => {}
        }
        let x = if matches!(key, Key::Note) { 10 } else { 60 };
        area.draw(&Text::new(text.clone(), (x, y - 9), font.clone()))?;
    }
    Ok(())
}

fn title_of(s: &Schedule) -> String {
    if s.instance_name.is_empty() {
        format!("{} - {}", s.scenario, s.method)
    } else {
        format!("{} [{}] - {}", s.scenario, s.instance_name, s.method)
    }
}

/// The state of UAV `m`'s links in slot `t`: 0 fine, 1 tight, 2 infeasible.
fn link_state(s: &Schedule, m: usize, t: usize) -> u8 {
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

fn trajectory_keys(s: &Schedule) -> Vec<(Key, String)> {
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
fn link_color(k: usize) -> RGBColor {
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

/// The axis ranges that show `[0, w] x [0, h]` centred in a `pw x ph`
/// pixel area with one metre the same number of pixels on both axes.
pub fn equal_aspect(pw: u32, ph: u32, w: f64, h: f64) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let scale = (f64::from(pw) / w).min(f64::from(ph) / h);
    let (xr, yr) = (f64::from(pw) / scale, f64::from(ph) / scale);
    let (x0, y0) = (-(xr - w) / 2.0, -(yr - h) / 2.0);
    (x0..x0 + xr, y0..y0 + yr)
}

/// `c` blended with white: `a` = 1 is `c`, 0 is white (the same on every backend).
fn faded(c: RGBColor, a: f64) -> RGBColor {
    let f = |x: u8| (255.0 - (255.0 - f64::from(x)) * a).round() as u8;
    RGBColor(f(c.0), f(c.1), f(c.2))
}

fn draw_trajectory<DB: DrawingBackend>(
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

fn draw_timeline<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, s: &Schedule, gantt_h: u32) -> Res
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
                let id = r.device.unwrap_or(0);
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
    let n = panels.len() as u32;
    Some(render!((1150, 520 * n), draw_panels(title, &panels)))
}

fn draw_panels<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, title: &str, panels: &[Vec<&Series>]) -> Res
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let areas = root.split_evenly((panels.len().max(1), 1));
    for (k, (area, series)) in areas.iter().zip(panels).enumerate() {
        draw_convergence(area, if k == 0 { title } else { "" }, series)?;
    }
    Ok(())
}

fn draw_convergence<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, title: &str, series: &[&Series]) -> Res
where
    DB::ErrorType: 'static,
{
    let xmax = series.iter().flat_map(|h| h.points.iter().map(|p| p[0])).fold(1.0, f64::max);
    let ys = || series.iter().flat_map(|h| h.points.iter().map(|p| p[1])).filter(|y| y.is_finite());
    let (ymin, ymax) = (ys().fold(f64::INFINITY, f64::min), ys().fold(f64::NEG_INFINITY, f64::max));
    let pad = ((ymax - ymin) * 0.08).max(ymax.abs() * 1e-6).max(1e-9);
    let (plot, legend) = root.split_horizontally(880);
    let mut chart = ChartBuilder::on(&plot)
        .caption(title, ("sans-serif", TITLE))
        .margin(16)
        .x_label_area_size(55)
        .y_label_area_size(100)
        .build_cartesian_2d(0.0..xmax, (ymin - pad)..(ymax + pad))?;
    chart
        .configure_mesh()
        .x_desc(series[0].x_label.as_str())
        .y_desc(series[0].y_label.as_str())
        .label_style(("sans-serif", LABEL))
        .axis_desc_style(("sans-serif", AXIS))
        .draw()?;
    for (k, h) in series.iter().enumerate() {
        draw_line(&mut chart, h.points.iter().map(|p| (p[0], p[1])).collect(), k, uav_color(k))?;
    }
    let keys: Vec<(Key, String)> = series
        .iter()
        .enumerate()
        .map(|(k, h)| (Key::Series { k, color: uav_color(k), marker: false }, h.name.clone()))
        .collect();
    draw_legend(&legend, 70, &keys)?;
    Ok(())
}

/// The grouped bar chart of a comparison: energy per method per instance,
/// the proven lower bound across each group, runs that violate a
/// constraint hatched and crossed, the legend beside the bars.
pub fn comparison(scenario: &str, rows: &[Row]) -> Figure {
    let lines = rows.iter().map(|r| r.sweep.len()).max().unwrap_or(1).max(1) as u32;
    render!((1300, 580 + 21 * lines), draw_comparison(scenario, rows))
}

fn draw_comparison<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, scenario: &str, rows: &[Row]) -> Res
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

/// One curve of [`line_plot`]: per point `[x, mean, low, high]` (the error
/// bar spans low..high), and the x values whose runs failed the verifier
/// (drawn as red crosses).
#[derive(Clone, Debug, PartialEq)]
pub struct PlotSeries {
    pub name: String,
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
    Some(render!((1150, 560), draw_line_plot(title, x_label, y_label, band, series)))
}

fn draw_line_plot<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    band: &str,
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
    let (plot, legend) = root.split_horizontally(850);
    let mut chart = ChartBuilder::on(&plot)
        .caption(title, ("sans-serif", 24))
        .margin(18)
        .x_label_area_size(56)
        .y_label_area_size(86)
        .build_cartesian_2d(
            (x0 - xpad)..(x1 + xpad),
            if y0 >= 0.0 { (y0 - ypad).max(0.0) } else { y0 - ypad }..(y1 + ypad),
        )?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", LABEL))
        .axis_desc_style(("sans-serif", AXIS))
        .draw()?;
    for (k, s) in series.iter().enumerate() {
        let c = uav_color(k);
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
        chart.draw_series(bad.into_iter().map(|p| Cross::new(p, 11, RED.stroke_width(3))))?;
    }
    let mut keys: Vec<(Key, String)> = series
        .iter()
        .enumerate()
        .map(|(k, s)| (Key::Series { k, color: uav_color(k), marker: true }, s.name.clone()))
        .collect();
    if series.iter().any(|s| !s.invalid.is_empty()) {
        keys.push((Key::Cross(RED), "a run fails verification".into()));
    }
    keys.push((Key::Note, format!("bars: {band}")));
    draw_legend(&legend, 70, &keys)?;
    Ok(())
}

/// The mean and the half-width of its 95 % Student-t interval (0 for a
/// single value).
pub fn mean_ci95(v: &[f64]) -> (f64, f64) {
    use statrs::distribution::{ContinuousCDF, StudentsT};
    let n = v.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mean = v.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (mean, 0.0);
    }
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let t = StudentsT::new(0.0, 1.0, (n - 1) as f64).map(|d| d.inverse_cdf(0.975)).unwrap_or(f64::NAN);
    (mean, t * (var / n as f64).sqrt())
}

fn swept_parameters(rows: &[Row]) -> Vec<&str> {
    let mut params: Vec<&str> = Vec::new();
    for r in rows {
        for p in &r.sweep {
            if !params.contains(&p.parameter.as_str()) {
                params.push(&p.parameter);
            }
        }
    }
    params
}

fn distinct_values(rows: &[Row], name: &str) -> usize {
    let mut v: Vec<f64> = rows
        .iter()
        .filter_map(|r| r.sweep.iter().find(|p| p.parameter == name))
        .map(|p| super::written_number(p).0)
        .collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v.len()
}

/// The swept parameter the sweep plots put on their x axis: the first one,
/// other than a seed, that takes two or more values.
pub fn sweep_axis(rows: &[Row]) -> Option<String> {
    swept_parameters(rows).into_iter().find(|p| !is_seed(p) && distinct_values(rows, p) >= 2).map(String::from)
}

/// Whether a swept parameter is a layout or master seed (averaged over).
fn is_seed(parameter: &str) -> bool {
    parameter == "seed" || parameter.ends_with(".seed")
}

/// For a numeric sweep: energy and mission time against the swept value,
/// one curve per method (and per value of any other swept parameter), the
/// mean over seeds with its 95 % interval when the scenario sweeps seeds.
/// Empty when no parameter other than a seed takes two or more values.
pub fn sweep_plots(scenario: &str, rows: &[Row]) -> Vec<(String, Figure)> {
    let params = swept_parameters(rows);
    let value = |r: &Row, name: &str| r.sweep.iter().find(|p| p.parameter == name).map(super::written_number);
    let distinct = |name: &str| distinct_values(rows, name);
    let Some(x_param) = sweep_axis(rows) else { return Vec::new() };
    let x_param = x_param.as_str();
    let others: Vec<&str> = params.iter().copied().filter(|p| *p != x_param && !is_seed(p)).collect();
    let seeds = params.iter().any(|p| is_seed(p) && distinct(p) >= 2);
    let unit = rows.iter().find_map(|r| value(r, x_param)).map(|v| v.1).unwrap_or_default();
    let x_label = if unit.is_empty() { x_param.to_string() } else { format!("{x_param} ({unit})") };
    let label = |r: &Row| {
        let mut l = r.method.clone();
        let extra: Vec<String> = others
            .iter()
            .filter_map(|p| r.sweep.iter().find(|q| q.parameter == *p).map(|q| format!("{}={}", short(p), q.display)))
            .collect();
        if !extra.is_empty() {
            l = format!("{l} ({})", extra.join(", "));
        }
        l
    };
    let mut names: Vec<String> = Vec::new();
    for r in rows {
        let l = label(r);
        if !names.contains(&l) {
            names.push(l);
        }
    }
    let band = if seeds { "95 % interval over seeds" } else { "one run per point" };
    let metric = |time: bool| -> Vec<PlotSeries> {
        names
            .iter()
            .map(|name| {
                let mine: Vec<&Row> = rows.iter().filter(|r| label(r) == *name).collect();
                let mut xs: Vec<f64> = mine.iter().filter_map(|r| value(r, x_param)).map(|v| v.0).collect();
                xs.sort_by(f64::total_cmp);
                xs.dedup();
                let points = xs
                    .iter()
                    .map(|&x| {
                        let at: Vec<&&Row> =
                            mine.iter().filter(|r| value(r, x_param).map(|v| v.0) == Some(x)).collect();
                        let v: Vec<f64> = at
                            .iter()
                            .filter_map(|r| if time { r.mission_time_s } else { Some(r.energy_j / 1e5) })
                            .collect();
                        let (m, h) = mean_ci95(&v);
                        [x, m, m - h, m + h]
                    })
                    .collect();
                let invalid = xs
                    .iter()
                    .copied()
                    .filter(|&x| mine.iter().any(|r| r.violations > 0 && value(r, x_param).map(|v| v.0) == Some(x)))
                    .collect();
                PlotSeries { name: name.clone(), points, invalid }
            })
            .collect()
    };
    let mut out = Vec::new();
    if let Some(f) =
        line_plot(&format!("{scenario}: total energy"), &x_label, "total energy (x1e5 J)", band, &metric(false))
    {
        out.push(("comparison-energy".to_string(), f));
    }
    if let Some(f) = line_plot(&format!("{scenario}: mission time"), &x_label, "mission time (s)", band, &metric(true))
    {
        out.push(("comparison-time".to_string(), f));
    }
    out
}

fn short(p: &str) -> &str {
    p.rsplit('.').next().unwrap_or(p)
}
