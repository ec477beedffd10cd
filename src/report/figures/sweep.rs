//! The sweep plots: energy and mission time against a swept value.

use super::lines::{PlotSeries, line_plot};
use super::stats::mean_ci95;
use super::style::*;
use crate::report::{Row, written_number};

pub(super) fn swept_parameters(rows: &[Row]) -> Vec<&str> {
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

pub(super) fn distinct_values(rows: &[Row], name: &str) -> usize {
    let mut v: Vec<f64> =
        rows.iter().filter_map(|r| r.sweep.iter().find(|p| p.parameter == name)).map(|p| written_number(p).0).collect();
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
pub(super) fn is_seed(parameter: &str) -> bool {
    parameter == "seed" || parameter.ends_with(".seed")
}

/// For a numeric sweep: energy and mission time against the swept value,
/// one curve per method (and per value of any other swept parameter), the
/// mean over seeds with its 95 % interval when the scenario sweeps seeds.
/// Empty when no parameter other than a seed takes two or more values.
pub fn sweep_plots(scenario: &str, rows: &[Row]) -> Vec<(String, Figure)> {
    let params = swept_parameters(rows);
    let value = |r: &Row, name: &str| r.sweep.iter().find(|p| p.parameter == name).map(written_number);
    let distinct = |name: &str| distinct_values(rows, name);
    let Some(x_param) = sweep_axis(rows) else { return Vec::new() };
    let x_param = x_param.as_str();
    let others: Vec<&str> = params.iter().copied().filter(|p| *p != x_param && !is_seed(p)).collect();
    let seeds = params.iter().any(|p| is_seed(p) && distinct(p) >= 2);
    let unit = rows.iter().find_map(|r| value(r, x_param)).map(|v| v.1).unwrap_or_default();
    let name = axis_name(x_param);
    let x_label = if unit.is_empty() { name } else { format!("{name} ({unit})") };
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
    // Each series in its method's style; a method's second series (other
    // extra values) in a style of its own.
    let mut styles: Vec<usize> = Vec::new();
    for (k, name) in names.iter().enumerate() {
        let method = rows.iter().find(|r| label(r) == *name).map_or("", |r| r.method.as_str());
        let st = series_style(method, k);
        styles.push(if styles.contains(&st) { series_style("", k) } else { st });
    }
    let metric = |time: bool| -> Vec<PlotSeries> {
        names
            .iter()
            .zip(&styles)
            .map(|(name, &style)| {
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
                PlotSeries { name: name.clone(), style, points, invalid }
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

/// What a swept parameter is called on an axis: words for the fields the
/// paper sweeps, the field's path otherwise.
pub(super) fn axis_name(parameter: &str) -> String {
    match parameter {
        "fleet.uavs" => "number of UAVs".into(),
        "devices.count" => "number of MDs".into(),
        "isac.sinr" => "inter-UAV SINR threshold".into(),
        "devices.sinr" => "MD SINR threshold".into(),
        "isac.power" => "maximum transmit power".into(),
        "fleet.speed" => "speed".into(),
        "fleet.altitude" => "altitude".into(),
        "horizon" => "horizon".into(),
        p => p.to_string(),
    }
}
