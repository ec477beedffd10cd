//! Reports: `report.md`, `trajectory.svg` and `timeline.svg` (each with a
//! PNG) for a solved instance, and the comparison of several runs, built
//! as strings (the CLI writes them). The plot uses plotters' SVG backend
//! with an embedded font, so no system font library is needed.

use crate::outcome::{MethodReport, RunStatus};
use crate::schedule::Schedule;
use crate::verify::Report;
use plotters::prelude::*;

mod comparison;
mod figures;
pub use comparison::{NotRun, comparison_markdown};
pub use figures::{
    CONTROL_STYLE, DISTINCT_SERIES, Figure, MIN_TEXT_PX, Marker, PT_PER_PX, PlotSeries, TIGHT_MARGIN, WIDTH,
    comparison, convergence, equal_aspect, integer_tick, line_plot, line_style, marker, mean_ci95, method_style,
    series_color, series_style, sweep_axis, sweep_plots, tick, timeline, trajectory,
};
use std::fmt::Write as _;

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// Okabe and Ito's colour-blind-safe palette (2008), ordered so that the
/// first series stay apart under deuteranopia, protanopia and in grey:
/// blue, vermillion, bluish green, reddish purple, orange, sky blue, black,
/// yellow. Every figure's series and the KML tracks take their colour here;
/// marker and dash (`figures::style`) tell series apart without colour.
pub const PALETTE: [(u8, u8, u8); 8] = [
    (0, 114, 178),
    (213, 94, 0),
    (0, 158, 115),
    (204, 121, 167),
    (230, 159, 0),
    (86, 180, 233),
    (0, 0, 0),
    (240, 228, 66),
];

/// Series `k`'s colour (as RGB).
pub fn palette(k: usize) -> (u8, u8, u8) {
    PALETTE[k % PALETTE.len()]
}

pub fn uav_color(m: usize) -> RGBColor {
    let (r, g, b) = palette(m);
    RGBColor(r, g, b)
}

/// Which UAV collected each device (first successful slot), if any.
pub fn collectors(s: &Schedule) -> Vec<Option<usize>> {
    s.collections().into_iter().map(|c| c.map(|(u, _)| u)).collect()
}

/// An energy in kJ, to 10 J (the solve line, reports).
pub fn kj(x: f64) -> String {
    format!("{:.2} kJ", x / 1e3)
}

/// The markdown report of one solved instance; `m` is the method's own
/// report (status, histories, bounds).
pub fn markdown(s: &Schedule, r: &Report, m: &MethodReport) -> String {
    let inst = &s.instance;
    let sm = &s.summary;
    let mut o = String::new();
    let name =
        if s.instance_name.is_empty() { s.scenario.clone() } else { format!("{} [{}]", s.scenario, s.instance_name) };
    let _ = writeln!(o, "# {name}: {}\n", s.method);
    let _ = writeln!(
        o,
        "Method `{}` ({}), seed {}.\n",
        s.method,
        if s.connected { "connected: inter-UAV links required" } else { "disconnected: sensing only" },
        s.seed
    );
    let _ = writeln!(o, "## Scenario\n");
    let _ = writeln!(o, "| | |\n|---|---|");
    let _ = writeln!(o, "| area | {} m x {} m |", inst.area_m[0], inst.area_m[1]);
    let _ = writeln!(o, "| towers, lines | {}, {} |", inst.towers_m.len(), inst.lines.len());
    let _ = writeln!(o, "| devices | {} |", inst.devices.len());
    let _ = writeln!(o, "| UAVs | {} at {} m, {} m/s |", inst.uavs, inst.altitude_m, inst.speed_m_s);
    let _ = writeln!(
        o,
        "| start, goal | ({}, {}), ({}, {}) |",
        inst.start_m[0], inst.start_m[1], inst.goal_m[0], inst.goal_m[1]
    );
    let _ = writeln!(o, "| flight, hover power | {:.2} W, {:.2} W |", inst.flight_power_w, inst.hover_power_w);
    let _ = writeln!(o, "| MD SINR threshold | {:.2} dB |", 10.0 * libm::log10(inst.md_sinr_threshold));
    let _ = writeln!(o, "| inter-UAV SINR threshold | {:.2} dB |", 10.0 * libm::log10(inst.isac.sinr_threshold));
    let _ = writeln!(o, "| p_max, Gamma | {} W, {:.4} W |", inst.isac.max_power_w, inst.isac.beampattern_threshold_w);
    let _ =
        writeln!(o, "| slot, horizon, budget | {} s, {} slots, {} s |", s.slot_s, inst.slots, inst.mission_budget_s);
    if let Some(t) = inst.target_s {
        let _ = writeln!(o, "| mission-time target (reported, not enforced) | {t} s |");
    }
    let _ = writeln!(o);
    let _ = writeln!(o, "## Result\n");
    let _ = writeln!(o, "| UAV | energy | arrival | devices collected |\n|---|---|---|---|");
    let who = collectors(s);
    for u in &s.uavs {
        let n = who.iter().filter(|w| **w == Some(u.id)).count();
        let arr = u.arrival_slot.map(|a| format!("{} s", a as f64 * s.slot_s)).unwrap_or_else(|| "never".into());
        let _ = writeln!(o, "| {} | {} | {arr} | {n} |", u.id + 1, kj(u.energy_j));
    }
    let mt = sm.mission_time_s.map(|t| format!("{t} s")).unwrap_or_else(|| "not finished".into());
    let _ = writeln!(
        o,
        "| **total** | **{}** ({:.3} x 1e5 J) | **{mt}** | **{} / {}** |\n",
        kj(sm.total_energy_j),
        sm.total_energy_j / 1e5,
        sm.devices_collected,
        sm.devices_total
    );
    if let Some(v) = target_verdict(inst.target_s, sm.mission_time_s) {
        let _ = writeln!(o, "Mission-time target: {v}.\n");
    }
    let _ = writeln!(
        o,
        "Straight-line reference (every UAV flies start -> goal at V, no detour): {} in {:.1} s; this schedule uses {:.1}% more energy.\n",
        kj(sm.straight_line_energy_j),
        sm.straight_line_time_s,
        100.0 * (sm.total_energy_j / sm.straight_line_energy_j - 1.0)
    );
    let _ = writeln!(o, "## Constraints\n");
    let link_slots: usize = s.links.iter().map(|l| l.slots.len()).sum();
    let worst = s
        .links
        .iter()
        .flat_map(|l| &l.slots)
        .filter_map(|x| x.record.p_min_w)
        .fold(None, |w: Option<f64>, p| Some(w.map_or(p, |w| w.max(p))));
    let sensing = match s.sensing.p_min_w {
        Some(p) => format!("Sensing alone needs {:.2} mW of {} mW.", p * 1e3, inst.isac.max_power_w * 1e3),
        None => format!("Sensing alone cannot be met within {} mW.", inst.isac.max_power_w * 1e3),
    };
    let links = match (link_slots, worst) {
        (0, _) => "No inter-UAV link to keep (one UAV, or none in flight together).".to_string(),
        (n, w) => format!(
            "Links: {n} slot-links evaluated, {} infeasible, worst minimum power {}{}.",
            sm.infeasible_link_slots,
            w.map_or("none feasible".into(), |w| format!("{:.2} mW", w * 1e3)),
            if s.connected { "" } else { " (not required for a disconnected method)" }
        ),
    };
    let _ = writeln!(o, "{sensing} {links}\n");
    if r.ok() {
        let _ = writeln!(
            o,
            "The verifier re-checked every constraint of P1 the method claims: **all hold** ({} UAV-slots, {} link-slots).\n",
            r.checked_slots, r.checked_links
        );
    } else {
        let _ = writeln!(o, "The verifier found **{} violation(s)**:\n", r.violations.len());
        for v in r.violations.iter().take(50) {
            let _ = writeln!(o, "- {v}");
        }
        if r.violations.len() > 50 {
            let _ = writeln!(o, "- ... and {} more", r.violations.len() - 50);
        }
        let _ = writeln!(o);
    }
    let _ = writeln!(o, "## Method\n");
    let status = match &m.status {
        RunStatus::Finished => "ran to its end".to_string(),
        RunStatus::IterationLimit => "ended by its iteration budget".to_string(),
        RunStatus::TimeLimit => "ended by its time limit".to_string(),
        RunStatus::GaveUp(why) => format!("gave up: {why}"),
    };
    let _ = writeln!(o, "The method {status}.");
    if !m.causes.is_empty() {
        let _ = writeln!(o, "\n**Incomplete.** Why:\n");
        for c in &m.causes {
            let _ = writeln!(o, "- {c}");
        }
        let _ = writeln!(o);
    }
    if let Some(l) = &m.learning {
        let _ = writeln!(o, "- {}", l.line());
    }
    if let Some(f) = &m.flew {
        let _ = writeln!(o, "- flew {f}, not its own plan (the notes say why)");
    }
    for b in &m.bounds {
        let value = if b.unit == "J" { kj(b.value) } else { format!("{:.6} {}", b.value, b.unit) };
        let _ = writeln!(o, "- {}: {value}", b.name);
    }
    for n in &m.notes {
        let _ = writeln!(o, "- {n}");
    }
    for line in m.history.iter().filter_map(curve_line) {
        let _ = writeln!(o, "- {line}");
    }
    let _ = writeln!(o);
    if !m.history.is_empty() {
        let _ = writeln!(o, "![convergence](convergence.svg)\n");
    }
    let _ = writeln!(
        o,
        "![trajectories](trajectory.svg)\n\n![slot by slot: collections, speeds, link distances, powers and margins](timeline.svg)"
    );
    o
}

/// Whether the mission met its time target (the DLR timescale), and by how
/// much: `met (199 s of 300 s)`, `missed by 52 s (352 s of 300 s)`;
/// `None` without a target.
pub fn target_verdict(target_s: Option<f64>, mission_s: Option<f64>) -> Option<String> {
    let t = target_s?;
    Some(match mission_s {
        None => format!("missed (the mission does not finish; target {t} s)"),
        Some(m) if m <= t => format!("met ({m} s of {t} s)"),
        Some(m) => format!("missed by {} s ({m} s of {t} s)", m - t),
    })
}

pub use crate::outcome::LowerBound;
use crate::outcome::RunSummary;

/// One line of a comparison: a method on an instance (its summary, which
/// it derefs to), with the instance's sweep values and its bound.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub run: RunSummary,
    /// The swept values of the instance.
    pub sweep: Vec<crate::ir::SweepPoint>,
    /// The instance's proven lower bound, when computed.
    pub lower_bound: Option<LowerBound>,
}

impl std::ops::Deref for Row {
    type Target = RunSummary;
    fn deref(&self) -> &RunSummary {
        &self.run
    }
}

impl Row {
    /// `energy / lower bound - 1`, when the bound is known and positive.
    pub fn gap_to_bound(&self) -> Option<f64> {
        self.lower_bound
            .as_ref()
            .filter(|b| b.value_j > 0.0 && b.value_j.is_finite())
            .map(|b| self.energy_j / b.value_j - 1.0)
    }

    /// A schedule that holds every constraint, below its proven lower bound
    /// (beyond rounding): a defect in the bound or the verifier.
    pub fn below_bound(&self) -> bool {
        self.violations == 0 && self.gap_to_bound().is_some_and(|g| g < -1e-9)
    }

    /// The row of a verified schedule; `status` from the method's report
    /// when there is one.
    pub fn of(s: &Schedule, r: &Report, method: Option<&MethodReport>) -> Row {
        Row { run: RunSummary::of(s, r, method), sweep: s.sweep.clone(), lower_bound: None }
    }

    pub fn from_schedule(s: &Schedule, r: &Report) -> Row {
        Row::of(s, r, None)
    }
}

/// The comparison table as CSV.
pub fn comparison_csv(rows: &[Row]) -> String {
    // One numeric column per swept parameter, in the unit it was written in
    // (`isac.sinr [dB]`), so a product sweep is a plain table to plot from.
    let mut params: Vec<(String, String)> = Vec::new();
    for r in rows {
        for p in &r.sweep {
            if !params.iter().any(|(n, _)| *n == p.parameter) {
                params.push((p.parameter.clone(), written_number(p).1));
            }
        }
    }
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header: Vec<String> = vec!["instance".into()];
    header.extend(params.iter().map(|(n, u)| if u.is_empty() { n.clone() } else { format!("{n} [{u}]") }));
    header.extend(RunSummary::CSV_COLUMNS.map(String::from));
    header.extend(["energy_1e5_j", "lower_bound_j", "gap_to_bound"].map(String::from));
    let _ = w.write_record(&header);
    for r in rows {
        let mut rec: Vec<String> = vec![r.instance.clone()];
        for (n, _) in &params {
            let v = r.sweep.iter().find(|p| p.parameter == *n).map(|p| written_number(p).0.to_string());
            rec.push(v.unwrap_or_default());
        }
        rec.extend(r.csv_values());
        rec.extend([
            (r.energy_j / 1e5).to_string(),
            r.lower_bound.as_ref().map(|b| b.value_j.to_string()).unwrap_or_default(),
            r.gap_to_bound().map(|g| g.to_string()).unwrap_or_default(),
        ]);
        let _ = w.write_record(&rec);
    }
    String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
}

/// A swept value as written: the number and its unit (`8 dB` -> (8, dB)),
/// or the SI value without a unit when the written form is not a number.
pub fn written_number(p: &crate::ir::SweepPoint) -> (f64, String) {
    let mut it = p.display.split_whitespace();
    match it.next().and_then(|x| x.parse::<f64>().ok()) {
        Some(x) => (x, it.collect::<Vec<_>>().join(" ")),
        None => (p.value, String::new()),
    }
}

/// A recorded curve in words: its first and last values at their x (the
/// episode, the iteration), not a count of points that reads as one.
fn curve_line(h: &crate::outcome::Series) -> Option<String> {
    let (first, last) = (h.points.first()?, h.points.last()?);
    Some(format!(
        "{}: {:.1} at {x} {} to {:.1} at {x} {} ({} points)",
        h.name,
        first[1],
        first[0],
        last[1],
        last[0],
        h.points.len(),
        x = h.x_label
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::SweepPoint;
    use crate::outcome::Series;

    /// 250 logged points over 2000 episodes read as 2000 episodes, not 249.
    #[test]
    fn a_curve_says_its_x_range() {
        let pts: Vec<[f64; 2]> = (0..250).map(|k| [8.0 * (k + 1) as f64, k as f64]).collect();
        let line = curve_line(&Series::new("episode reward", "episode", "reward", pts)).unwrap();
        assert_eq!(line, "episode reward: 0.0 at episode 8 to 249.0 at episode 2000 (250 points)");
    }

    #[test]
    fn swept_values_keep_their_written_unit() {
        let p = |d: &str, v: f64| SweepPoint { parameter: "x".into(), value: v, display: d.into() };
        assert_eq!(written_number(&p("8 dB", 6.3)), (8.0, "dB".to_string()));
        assert_eq!(written_number(&p("3", 3.0)), (3.0, String::new()));
        assert_eq!(written_number(&p("urban", 0.0)), (0.0, String::new()));
    }

    #[test]
    fn a_method_without_curves_has_no_convergence_plot() {
        assert!(convergence("t", &MethodReport::finished()).is_none());
        let one = MethodReport {
            history: vec![Series {
                name: "best".into(),
                x_label: "iteration".into(),
                y_label: "J".into(),
                points: vec![[0.0, 3.0], [1.0, 2.0], [2.0, 2.0]],
            }],
            ..MethodReport::finished()
        };
        let svg = convergence("t", &one).unwrap().svg;
        assert!(svg.contains("iteration") && svg.contains("best"));
    }
}
