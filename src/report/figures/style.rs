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

pub(super) const TITLE: u32 = 26;
pub(super) const LABEL: u32 = 17;
pub(super) const AXIS: u32 = 19;
pub(super) const KEY: u32 = 17;
pub(super) const GREY: RGBColor = RGBColor(120, 120, 120);
pub(super) const LIGHT: RGBColor = RGBColor(235, 235, 235);
pub(super) const ORANGE: RGBColor = RGBColor(230, 145, 0);
/// A link is drawn as tight when its power margin is below this.
pub const TIGHT_MARGIN: f64 = 0.05;

/// Series `k`'s line: solid, dashed, dotted, dash-dot, in turn.
pub(super) fn line_style(k: usize) -> Option<(u32, u32)> {
    match k % 4 {
        0 => None,
        1 => Some((12, 6)),
        2 => Some((3, 5)),
        _ => Some((16, 4)),
    }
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
    Cross(RGBColor),
    Bar(RGBColor),
    /// A note without a symbol.
    Note,
}

pub(super) fn draw_legend<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, top: i32, keys: &[(Key, String)]) -> Res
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
