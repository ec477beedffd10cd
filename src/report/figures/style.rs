//! What every figure shares: the SVG and PNG rendering, the sizes of
//! text, the line styles and markers per series, and the legend panel.

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

/// A figure as SVG text and PNG bytes (the same drawing).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Figure {
    pub svg: String,
    pub png: Vec<u8>,
}

pub(super) type Res = Result<(), Box<dyn std::error::Error>>;
pub(super) type Chart<'a, 'b, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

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

pub(super) fn encode_png(rgb: &[u8], w: u32, h: u32) -> Vec<u8> {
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

/// Every figure is drawn this many pixels wide, for one IEEE column
/// (3.5 in, 252 pt): a pixel is [`PT_PER_PX`] points when it is placed
/// at that width, as docs/figures.md documents.
pub const WIDTH: u32 = 840;
/// Points per pixel at the column width.
pub const PT_PER_PX: f64 = 252.0 / WIDTH as f64;
/// The smallest text of any figure, in plotters' font units: its SVG
/// writes `font-size` as 1/1.24 of it (27.4 px), 8.2 pt at the column width.
pub const MIN_TEXT_PX: u32 = 34;
pub(super) const TITLE: u32 = 38;
pub(super) const LABEL: u32 = MIN_TEXT_PX;
pub(super) const AXIS: u32 = 36;
pub(super) const KEY: u32 = MIN_TEXT_PX;
/// The label areas beside the axes, for ticks of [`LABEL`] and a
/// description of [`AXIS`].
pub(super) const X_LABEL_AREA: u32 = 95;
pub(super) const Y_LABEL_AREA: u32 = 150;

/// A tick label: no spurious `.0`, no `-0`, at most four significant
/// decimals; large and tiny magnitudes in scientific notation.
pub fn tick(v: &f64) -> String {
    let v = if v.abs() < 1e-12 { 0.0 } else { *v };
    if v != 0.0 && (v.abs() >= 1e6 || v.abs() < 1e-3) {
        return format!("{v:.1e}");
    }
    // Fewer decimals as the magnitude grows: ticks stay short beside the
    // axis (a tick step is a round number at the axis' scale).
    let digits = match v.abs() {
        a if a >= 1000.0 => 0,
        a if a >= 100.0 => 1,
        a if a >= 1.0 => 3,
        _ => 4,
    };
    let s = format!("{v:.digits$}");
    let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.') } else { &s };
    if s == "-0" { "0".to_string() } else { s.to_string() }
}

/// The numeric axes of a chart: their names, how many ticks each, whether
/// the x axis counts whole numbers, and whether the fine grid is the light
/// grey of the maps and timelines (else plotters' own).
pub(super) struct Axes<'a> {
    pub x: &'a str,
    pub y: &'a str,
    pub ticks: (usize, usize),
    pub integer_x: bool,
    pub light_grid: bool,
}

/// Draws `axes` on `chart` with the shared fonts and tick formats.
pub(super) fn draw_axes<DB: DrawingBackend>(chart: &mut Chart<'_, '_, DB>, axes: Axes<'_>) -> Res
where
    DB::ErrorType: 'static,
{
    let x_ticks: &dyn Fn(&f64) -> String = if axes.integer_x { &integer_tick } else { &tick };
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(axes.x)
        .y_desc(axes.y)
        .x_labels(axes.ticks.0)
        .y_labels(axes.ticks.1)
        .x_label_formatter(x_ticks)
        .y_label_formatter(&tick)
        .label_style(("sans-serif", LABEL))
        .axis_desc_style(("sans-serif", AXIS));
    if axes.light_grid {
        mesh.light_line_style(LIGHT);
    }
    mesh.draw()?;
    Ok(())
}

/// A tick label on an axis of whole numbers: the integers, nothing between.
pub fn integer_tick(v: &f64) -> String {
    if (v - v.round()).abs() < 1e-9 { tick(&v.round()) } else { String::new() }
}

/// Whether every value is a whole number (an axis of counts).
pub fn all_integers(xs: impl IntoIterator<Item = f64>) -> bool {
    xs.into_iter().all(|x| (x - x.round()).abs() < 1e-9)
}
pub(super) const GREY: RGBColor = RGBColor(120, 120, 120);
pub(super) const LIGHT: RGBColor = RGBColor(235, 235, 235);
pub(super) const ORANGE: RGBColor = RGBColor(230, 145, 0);
/// A link is drawn as tight when its power margin is below this.
pub const TIGHT_MARGIN: f64 = 0.05;

/// How many series differ in both marker and dash before either repeats
/// (colours repeat after 8: the marker and the dash still differ): the
/// ten methods, the frozen-policy control, and one more.
pub const DISTINCT_SERIES: usize = 12;

/// Each method's style in every figure (its colour `palette(k)`, marker
/// and dash): its place in the catalogue (`catalogue::METHODS`), aliases
/// resolved, so that a method looks the same in Table III, Fig. 2 to 4,
/// the sensitivity plots and every comparison.
pub fn method_style(name: &str) -> Option<usize> {
    crate::catalogue::METHODS.iter().position(|m| m.name == name || m.aliases.contains(&name))
}

/// The frozen-policy control's style (Fig. 2's control curve, DRL-SDR's
/// control on the pages; DRL-S&C's is the next): no method's.
pub const CONTROL_STYLE: usize = 10;

/// The style of the `k`-th series named `name`: its method's; a learner's
/// frozen-policy control (`"mappo (control)"`) the control's of that
/// learner; else one after every method's and the controls'.
pub fn series_style(name: &str, k: usize) -> usize {
    if let Some(m) = name.strip_suffix(" (control)")
        && let Some(i) = crate::ir::LEARNERS.iter().position(|l| method_style(l) == method_style(m))
    {
        return CONTROL_STYLE + i;
    }
    method_style(name).unwrap_or(CONTROL_STYLE + crate::ir::LEARNERS.len() + k)
}

/// A series' colour: the palette less its yellow, which is barely visible
/// on white (lines, markers and bars; styles 7 on repeat the colours with
/// other markers and dashes).
pub fn series_color(k: usize) -> RGBColor {
    let (r, g, b) = crate::report::PALETTE[k % 7];
    RGBColor(r, g, b)
}

/// Series `k`'s line: solid, then nine dash patterns (dash, gap), each a
/// different rhythm, so no two of the first [`DISTINCT_SERIES`] look alike
/// in grey.
pub fn line_style(k: usize) -> Option<(u32, u32)> {
    match k % DISTINCT_SERIES {
        0 => None,
        1 => Some((12, 6)),
        2 => Some((3, 5)),
        3 => Some((20, 5)),
        4 => Some((7, 3)),
        5 => Some((2, 10)),
        6 => Some((28, 10)),
        7 => Some((5, 8)),
        8 => Some((16, 3)),
        9 => Some((9, 12)),
        10 => Some((10, 4)),
        _ => Some((1, 4)),
    }
}

/// Series `k`'s marker shape (see [`marker_points`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    Circle,
    Triangle,
    Square,
    Diamond,
    TriangleDown,
    Cross,
    Plus,
    RingHollow,
    SquareHollow,
    Star,
    TriangleHollow,
    DiamondHollow,
}

/// The marker of series `k`: twelve shapes, filled and hollow.
pub fn marker(k: usize) -> Marker {
    use Marker::*;
    [
        Circle,
        Triangle,
        Square,
        Diamond,
        TriangleDown,
        Cross,
        Plus,
        RingHollow,
        SquareHollow,
        Star,
        TriangleHollow,
        DiamondHollow,
    ][k % DISTINCT_SERIES]
}

pub(super) fn draw_line<DB: DrawingBackend>(
    chart: &mut Chart<'_, '_, DB>,
    pts: Vec<(f64, f64)>,
    k: usize,
    c: RGBColor,
) -> Res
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
pub(super) fn draw_marker<DB: DrawingBackend>(
    chart: &mut Chart<'_, '_, DB>,
    p: (f64, f64),
    k: usize,
    c: RGBColor,
    r: i32,
) -> Res
where
    DB::ErrorType: 'static,
{
    draw_marker_at(chart.plotting_area(), p, k, c, r)
}

/// Series `k`'s marker at `p` (in `area`'s coordinates), `r` pixels wide.
pub(super) fn draw_marker_at<DB, CT>(area: &DrawingArea<DB, CT>, p: CT::From, k: usize, c: RGBColor, r: i32) -> Res
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
    CT: plotters::coord::CoordTranslate,
    CT::From: Clone,
{
    let at = || EmptyElement::at(p.clone());
    let (f, w) = (c.filled(), c.stroke_width(3));
    match marker(k) {
        Marker::Circle => area.draw(&(at() + Circle::new((0, 0), r, f)))?,
        Marker::Triangle => area.draw(&(at() + Polygon::new(vec![(0, -r - 2), (r + 2, r + 1), (-r - 2, r + 1)], f)))?,
        Marker::Square => area.draw(&(at() + Rectangle::new([(-r, -r), (r, r)], f)))?,
        Marker::Diamond => {
            area.draw(&(at() + Polygon::new(vec![(0, -r - 2), (r + 2, 0), (0, r + 2), (-r - 2, 0)], f)))?
        }
        Marker::TriangleDown => {
            area.draw(&(at() + Polygon::new(vec![(0, r + 2), (r + 2, -r - 1), (-r - 2, -r - 1)], f)))?
        }
        Marker::Cross => area.draw(
            &(at() + PathElement::new(vec![(-r, -r), (r, r)], w) + PathElement::new(vec![(-r, r), (r, -r)], w)),
        )?,
        Marker::Plus => area.draw(
            &(at()
                + PathElement::new(vec![(-r - 1, 0), (r + 1, 0)], w)
                + PathElement::new(vec![(0, -r - 1), (0, r + 1)], w)),
        )?,
        Marker::RingHollow => area.draw(&(at() + Circle::new((0, 0), r, c.stroke_width(2))))?,
        Marker::SquareHollow => area.draw(&(at() + Rectangle::new([(-r, -r), (r, r)], c.stroke_width(2))))?,
        Marker::TriangleHollow => area.draw(
            &(at()
                + PathElement::new(vec![(0, -r - 2), (r + 2, r + 1), (-r - 2, r + 1), (0, -r - 2)], c.stroke_width(2))),
        )?,
        Marker::DiamondHollow => area.draw(
            &(at()
                + PathElement::new(
                    vec![(0, -r - 2), (r + 2, 0), (0, r + 2), (-r - 2, 0), (0, -r - 2)],
                    c.stroke_width(2),
                )),
        )?,
        Marker::Star => {
            let pts: Vec<(i32, i32)> = (0..10)
                .map(|i| {
                    let a = std::f64::consts::PI * (i as f64 / 5.0 - 0.5);
                    let rr = if i % 2 == 0 { f64::from(r + 3) } else { f64::from(r) * 0.55 };
                    ((rr * libm::cos(a)).round() as i32, (rr * libm::sin(a)).round() as i32)
                })
                .collect();
            area.draw(&(at() + Polygon::new(pts, f)))?
        }
    }
    Ok(())
}

/// One entry of a legend drawn beside the data.
#[derive(Clone, Debug)]
pub enum Key {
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
    /// A hollow diamond (the goal).
    Diamond(RGBColor),
    Cross(RGBColor),
    Bar(RGBColor),
    /// A bar with series `k`'s marker on it.
    BarMarker(usize, RGBColor),
    /// A note without a symbol.
    Note,
}

/// The height of one legend row.
const ROW: u32 = 48;

/// The width of one legend column: the symbol and the longest entry (an
/// estimate of the text's width, 0.56 em per character).
fn column_width(keys: &[(Key, String)]) -> u32 {
    let chars = keys.iter().map(|(_, t)| t.chars().count()).max().unwrap_or(0) as f64;
    (80.0 + chars * 0.56 * f64::from(KEY)).ceil() as u32
}

/// The columns a legend takes in `width` pixels (below the data).
fn columns(keys: &[(Key, String)], width: u32) -> usize {
    ((width.saturating_sub(20) / column_width(keys).max(1)) as usize).clamp(1, keys.len().max(1))
}

/// The height of the legend of `keys` laid out below the data in `width`.
pub(super) fn legend_height(keys: &[(Key, String)], width: u32) -> u32 {
    if keys.is_empty() {
        return 0;
    }
    let rows = keys.len().div_ceil(columns(keys, width)) as u32;
    rows * ROW + 24
}

/// The legend, below the data: its entries in as many columns as fit.
pub(super) fn draw_legend<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, top: i32, keys: &[(Key, String)]) -> Res
where
    DB::ErrorType: 'static,
{
    let font = ("sans-serif", KEY).into_font();
    let (w, _) = area.dim_in_pixel();
    let cols = columns(keys, w);
    let col_w = column_width(keys) as i32;
    let rows = keys.len().div_ceil(cols);
    for (i, (key, text)) in keys.iter().enumerate() {
        let (col, row) = (i / rows, i % rows);
        let x0 = 10 + col as i32 * col_w;
        let y = top + ROW as i32 / 2 + ROW as i32 * row as i32;
        let area = &area.clone().margin(0, 0, x0 as u32, 0);
        let seg = vec![(10, y), (50, y)];
        match key {
            Key::Series { k, color, marker } => {
                match line_style(*k) {
                    None => area.draw(&PathElement::new(seg, color.stroke_width(2)))?,
                    Some((a, b)) => area.draw(&DashedPathElement::new(seg, a, b, color.stroke_width(2)))?,
                }
                if *marker {
                    draw_marker_at(area, (30, y), *k, *color, 5)?;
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
            Key::Diamond(c) => area.draw(&PathElement::new(
                vec![(30, y - 9), (39, y), (30, y + 9), (21, y), (30, y - 9)],
                c.stroke_width(3),
            ))?,
            Key::Cross(c) => area.draw(&Cross::new((30, y), 7, c.stroke_width(3)))?,
            Key::Bar(c) => area.draw(&Rectangle::new([(18, y - 7), (42, y + 7)], c.filled()))?,
            Key::BarMarker(k, c) => {
                area.draw(&Rectangle::new([(16, y - 13), (44, y + 13)], c.filled()))?;
                draw_marker_at(area, (30, y), *k, WHITE, 6)?;
            }
            Key::Note => {}
        }
        let x = if matches!(key, Key::Note) { 10 } else { 62 };
        area.draw(&Text::new(text.clone(), (x, y - KEY as i32 / 2 - 2), font.clone()))?;
    }
    Ok(())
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
pub(super) fn faded(c: RGBColor, a: f64) -> RGBColor {
    let f = |x: u8| (255.0 - (255.0 - f64::from(x)) * a).round() as u8;
    RGBColor(f(c.0), f(c.1), f(c.2))
}

pub(super) fn short(p: &str) -> &str {
    p.rsplit('.').next().unwrap_or(p)
}

pub(crate) use render;
