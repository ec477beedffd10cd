//! The figures: PNG beside every SVG (decodable, deterministic), equal
//! aspect on the map, legends that name every mark, invalid runs marked,
//! the timeline's link panels with their feasibility edge, numeric sweeps
//! as line plots with a 95 % interval over seeds.
#![allow(clippy::disallowed_methods)]

mod common;

use common::{DirLoader, manifest_dir};
use dlrc::Override;
use dlrc::report::{Figure, Row};

fn compile(sets: &[&str]) -> Vec<dlrc::ir::ScenarioIr> {
    let loader = DirLoader { root: manifest_dir().to_path_buf() };
    let sets: Vec<Override> = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
    let out = dlrc::compile("scenarios/quickstart.dlr", &loader, &sets);
    assert!(!out.has_errors(), "{:?}", out.diagnostics);
    out.instances
}

fn png_size(f: &Figure) -> (u32, u32) {
    let dec = png::Decoder::new(std::io::Cursor::new(f.png.as_slice()));
    let reader = dec.read_info().expect("a PNG");
    let info = reader.info();
    (info.width, info.height)
}

fn svg_size(f: &Figure) -> (u32, u32) {
    let num = |attr: &str| -> u32 {
        let at = f.svg.find(&format!("{attr}=\"")).unwrap() + attr.len() + 2;
        f.svg[at..].split('"').next().unwrap().parse().unwrap()
    };
    (num("width"), num("height"))
}

#[test]
fn every_figure_has_a_png_of_its_size_and_both_are_deterministic() {
    let ir = &compile(&["fleet.uavs=3"])[0];
    let o = dlrc::methods::solve(ir, "greedy-online").unwrap();
    let figs = [dlrc::report::trajectory(&o.schedule), dlrc::report::timeline(&o.schedule)];
    for f in &figs {
        assert!(f.svg.starts_with("<svg"));
        assert_eq!(png_size(f), svg_size(f));
    }
    assert_eq!(dlrc::report::trajectory(&o.schedule), figs[0]);
    assert_eq!(dlrc::report::timeline(&o.schedule), figs[1]);
}

#[test]
fn the_map_keeps_equal_aspect_and_its_legend_names_every_mark() {
    // A 3 km x 2 km area is drawn 3:2, not squeezed into a square.
    let ir = &compile(&["corridor.area=3 km x 2 km", "fleet.uavs=3"])[0];
    let o = dlrc::methods::solve(ir, "greedy-online").unwrap();
    let f = dlrc::report::trajectory(&o.schedule);
    for key in ["tower", "line", "UAV 1", "UAV 3", "MD collected", "MD missed", "start", "goal", "uplink", "link tight"]
    {
        assert!(f.svg.contains(key), "the legend lacks `{key}`");
    }
    let (xs, ys) = dlrc::report::equal_aspect(900, 700, 3000.0, 2000.0);
    let (sx, sy) = (900.0 / (xs.end - xs.start), 700.0 / (ys.end - ys.start));
    assert!((sx - sy).abs() < 1e-12, "{sx} px/m vs {sy} px/m");
    assert!(xs.start <= 0.0 && xs.end >= 3000.0 && ys.start <= 0.0 && ys.end >= 2000.0);
    assert_eq!((xs.start, xs.end), (0.0, 3000.0), "the wider axis is not padded");
    // The map's height follows the area: 3:2 is shorter than 2:3.
    let tall = &compile(&["corridor.area=2 km x 3 km", "fleet.uavs=3"])[0];
    let o = dlrc::methods::solve(tall, "greedy-online").unwrap();
    let g = dlrc::report::trajectory(&o.schedule);
    assert!(svg_size(&f).1 < svg_size(&g).1, "{:?} vs {:?}", svg_size(&f), svg_size(&g));
}

#[test]
fn the_timeline_draws_links_against_their_feasibility_edge() {
    let ir = &compile(&["fleet.uavs=3"])[0];
    let o = dlrc::methods::solve(ir, "greedy-online").unwrap();
    let f = dlrc::report::timeline(&o.schedule);
    for key in [
        "link 1-2",
        "link 2-3",
        "feasibility edge",
        "distance (m)",
        "p_min (W)",
        "power margin",
        "time (s)",
        "hovering",
    ] {
        assert!(f.svg.contains(key), "the timeline lacks `{key}`");
    }
    // One UAV has no links: only the slot chart.
    let ir = &compile(&["fleet.uavs=1"])[0];
    let o = dlrc::methods::solve(ir, "greedy-offline").unwrap();
    let one = dlrc::report::timeline(&o.schedule);
    assert!(!one.svg.contains("feasibility edge") && one.svg.contains("UAV 1"));
    assert!(svg_size(&one).1 < svg_size(&f).1);
}

fn rows(sets: &[&str], methods: &[&str]) -> Vec<Row> {
    let mut out = Vec::new();
    for ir in compile(sets) {
        for m in methods {
            let o = dlrc::methods::solve(&ir, m).unwrap();
            out.push(Row::from_schedule(&o.schedule, &o.report));
        }
    }
    out
}

#[test]
fn a_run_that_violates_a_constraint_is_marked_in_the_comparison() {
    let mut rs = rows(&["fleet.uavs=sweep [1, 2]"], &["greedy-offline"]);
    let clean = dlrc::report::comparison("q", &rs);
    assert!(!clean.svg.contains("violates a constraint"));
    rs[1].run.violations = 2;
    let marked = dlrc::report::comparison("q", &rs);
    assert!(marked.svg.contains("violates a constraint"));
    assert!(marked.svg.contains("uavs=1") && marked.svg.contains("uavs=2"), "instances are labelled by their values");
    assert_eq!(png_size(&marked), svg_size(&marked));
}

#[test]
fn a_numeric_sweep_is_a_line_plot_with_a_95_percent_interval_over_seeds() {
    let rs = rows(
        &["fleet.uavs=sweep [1, 2, 3]", "devices.count.seed=sweep [5, 6, 7]"],
        &["greedy-offline", "greedy-online"],
    );
    let plots = dlrc::report::sweep_plots("q", &rs);
    let names: Vec<&str> = plots.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["comparison-energy", "comparison-time"]);
    let svg = &plots[0].1.svg;
    assert!(svg.contains("number of UAVs") && svg.contains("95 % interval over seeds"), "x axis and band");
    assert!(svg.contains("greedy-online") && !svg.contains("seed=5"), "seeds are averaged, not series");
    assert!(dlrc::report::comparison_markdown("q", &rs, &[]).contains("comparison-energy.svg"));
    // Seeds alone are not an axis.
    let seeds_only = rows(&["devices.count.seed=sweep [5, 6]"], &["greedy-offline"]);
    assert!(dlrc::report::sweep_plots("q", &seeds_only).is_empty());
    // The interval: t(0.975, 2 dof) = 4.3027, sd 1, n 3.
    let (m, h) = dlrc::report::mean_ci95(&[1.0, 2.0, 3.0]);
    assert_eq!(m, 2.0);
    assert!((h - 4.302_652_7 / 3f64.sqrt()).abs() < 1e-6, "{h}");
    assert_eq!(dlrc::report::mean_ci95(&[4.0]), (4.0, 0.0));
}

/// Every `font-size` of an SVG, in pixels.
fn font_sizes(svg: &str) -> Vec<f64> {
    let mut out = Vec::new();
    for part in svg.split("font-size=\"").skip(1) {
        if let Some(v) = part.split('"').next().and_then(|v| v.trim_end_matches("px").parse::<f64>().ok()) {
            out.push(v);
        }
    }
    out
}

/// Colour-blind-safe and greyscale-safe: the palette is Okabe and Ito's,
/// and the first ten series differ in marker and in dash both.
#[test]
fn series_differ_without_colour_and_the_palette_is_okabe_ito() {
    let okabe_ito = [
        (0, 0, 0),
        (230, 159, 0),
        (86, 180, 233),
        (0, 158, 115),
        (240, 228, 66),
        (0, 114, 178),
        (213, 94, 0),
        (204, 121, 167),
    ];
    for c in dlrc::report::PALETTE {
        assert!(okabe_ito.contains(&c), "{c:?} is not an Okabe-Ito colour");
    }
    let n = dlrc::report::DISTINCT_SERIES;
    assert!(n >= 10, "the compare list has 9 methods");
    for a in 0..n {
        for b in a + 1..n {
            assert_ne!(dlrc::report::marker(a), dlrc::report::marker(b), "series {a} and {b} share a marker");
            assert_ne!(dlrc::report::line_style(a), dlrc::report::line_style(b), "series {a} and {b} share a dash");
        }
    }
}

/// At the documented size (one IEEE column), no text is below 8 pt, in
/// any figure: the map, the timeline, the comparison, the sweep plots, the
/// convergence curves.
#[test]
fn every_text_is_8_pt_or_more_at_column_width() {
    let ir = &compile(&["fleet.uavs=3"])[0];
    let o = dlrc::methods::solve(ir, "ga").unwrap();
    let rs = rows(&["fleet.uavs=sweep [1, 2, 3]"], &["greedy-offline", "greedy-online"]);
    let mut figs = vec![
        ("trajectory", dlrc::report::trajectory(&o.schedule)),
        ("timeline", dlrc::report::timeline(&o.schedule)),
        ("comparison", dlrc::report::comparison("q", &rs)),
        ("convergence", dlrc::report::convergence("q: ga", &o.method).unwrap()),
    ];
    figs.extend(
        dlrc::report::sweep_plots("q", &rs)
            .into_iter()
            .map(|(n, f)| (if n.ends_with("energy") { "energy" } else { "time" }, f)),
    );
    for (name, f) in &figs {
        let (w, _) = svg_size(f);
        assert_eq!(w, dlrc::report::WIDTH, "{name} is not drawn at the column width");
        let sizes = font_sizes(&f.svg);
        assert!(!sizes.is_empty(), "{name}: no text found");
        let min = sizes.iter().copied().fold(f64::INFINITY, f64::min);
        let pt = min * 252.0 / f64::from(w);
        assert!(pt >= 8.0, "{name}: text of {min} px is {pt:.1} pt at 3.5 in");
    }
}

/// Ticks: whole numbers on an axis of counts, no `.0`, no `-0`.
#[test]
fn ticks_read_as_written() {
    use dlrc::report::{integer_tick, tick};
    assert_eq!(tick(&3.0), "3");
    assert_eq!(tick(&-0.0), "0");
    assert_eq!(tick(&-1e-15), "0");
    assert_eq!(tick(&0.25), "0.25");
    assert_eq!(tick(&2000.0), "2000");
    assert_eq!(integer_tick(&2.0), "2");
    assert_eq!(integer_tick(&2.5), "");
    // The fleet-size axis of a sweep plot: only whole numbers.
    let rs = rows(&["fleet.uavs=sweep [1, 2, 3]"], &["greedy-offline"]);
    let plots = dlrc::report::sweep_plots("q", &rs);
    for frac in [">0.5<", ">1.5<", ">2.5<", ">1.0<", ">2.0<"] {
        assert!(!plots[0].1.svg.contains(frac), "a fractional tick {frac} on the UAV axis");
    }
}

/// One style per method in every figure: each method's style is its own
/// (no two methods, nor the frozen-policy control, share one), and a
/// method keeps it whatever the other series of the figure: GA's orange
/// and its marker in a sweep plot and in the comparison bars whether it
/// is drawn alone or after another method, and in the reproduction's
/// plots by name.
#[test]
fn a_method_has_one_style_in_every_figure() {
    use dlrc::report::{CONTROL_STYLE, DISTINCT_SERIES, method_style, series_color, series_style};
    let styles: Vec<usize> = dlrc::catalogue::METHODS.iter().map(|m| method_style(m.name).unwrap()).collect();
    for (i, a) in styles.iter().enumerate() {
        assert!(*a < DISTINCT_SERIES && *a != CONTROL_STYLE);
        assert!(!styles[i + 1..].contains(a), "two methods share style {a}");
    }
    const { assert!(CONTROL_STYLE < DISTINCT_SERIES) };
    let hex = |k: usize| {
        let c = series_color(k);
        format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
    };
    // The learners' controls: a style each, no method's, and never yellow.
    let controls = [series_style("mappo (control)", 0), series_style("drl-sc (control)", 1)];
    assert_eq!(controls, [CONTROL_STYLE, CONTROL_STYLE + 1]);
    assert!(!styles.contains(&controls[1]) && controls[1] < DISTINCT_SERIES);
    for k in 0..DISTINCT_SERIES {
        assert_ne!(hex(k), "#F0E442", "style {k} is yellow");
    }
    let ga = hex(method_style("ga").unwrap());
    let first = hex(0);
    let sets = ["fleet.uavs=sweep [1, 2]"];
    let alone = rows(&sets, &["ga"]);
    let after = rows(&sets, &["greedy-online", "ga"]);
    for rs in [&alone, &after] {
        let sweep = dlrc::report::sweep_plots("q", rs);
        let bars = dlrc::report::comparison("q", rs);
        for svg in sweep.iter().map(|(_, f)| &f.svg).chain(std::iter::once(&bars.svg)) {
            assert!(svg.to_uppercase().contains(&ga), "GA's colour {ga} missing");
        }
    }
    // Drawn alone, GA does not take the first series' colour.
    let sweep = dlrc::report::sweep_plots("q", &alone);
    assert!(sweep.iter().all(|(_, f)| !f.svg.to_uppercase().contains(&first)), "GA drawn in series 0's {first}");
}
