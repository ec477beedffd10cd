//! `comparison.md`: the runs of one `dlrc solve` with several methods or
//! instances. First a pivot that reads like the paper's Table III (methods
//! as rows, the swept value as columns, energy and time, and the paper's
//! numbers beside ours on the paper's Table III scenario), then what was
//! asked for but not run, then every run in long form.

use super::{Row, sweep_axis, written_number};
use std::fmt::Write as _;

/// A method the comparison asked for that did not run, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct NotRun {
    pub method: String,
    pub why: String,
}

/// The columns of the pivot: one per value of the swept parameter (one per
/// instance when none, or several, vary), in the order first met.
fn columns(rows: &[Row]) -> (String, Vec<(String, f64)>) {
    let axis = sweep_axis(rows);
    let mut cols: Vec<(String, f64)> = Vec::new();
    for r in rows {
        let key = match &axis {
            Some(a) => match r.sweep.iter().find(|p| p.parameter == *a) {
                Some(p) => (p.display.clone(), written_number(p).0),
                None => (r.instance.clone(), f64::NAN),
            },
            None => (r.instance.clone(), f64::NAN),
        };
        if !cols.iter().any(|c| c.0 == key.0) {
            cols.push(key);
        }
    }
    (axis.unwrap_or_else(|| "instance".into()), cols)
}

/// The mean of `f` over the rows of `method` in column `col` (several rows
/// when another parameter, a seed say, is swept too); `None` without one.
fn mean(rows: &[Row], axis: &str, col: &str, method: &str, f: impl Fn(&Row) -> Option<f64>) -> Option<f64> {
    let v: Vec<f64> = rows
        .iter()
        .filter(|r| r.method == method)
        .filter(|r| match r.sweep.iter().find(|p| p.parameter == axis) {
            Some(p) => p.display == col,
            None => r.instance == col,
        })
        .map(&f)
        .collect::<Option<Vec<f64>>>()?;
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// Whether these rows are the paper's Table III: the shipped scenario's
/// name, swept over the fleet size.
fn is_table3(scenario: &str, axis: &str) -> bool {
    scenario == "table3" && axis == "fleet.uavs"
}

fn pivot(o: &mut String, scenario: &str, rows: &[Row], not_run: &[NotRun]) {
    let (axis, cols) = columns(rows);
    let mut methods: Vec<&str> = Vec::new();
    for r in rows {
        if !methods.contains(&r.method.as_str()) {
            methods.push(&r.method);
        }
    }
    let paper = is_table3(scenario, &axis);
    // On the paper's scenario, the paper's rows of methods not run too.
    if paper {
        methods.extend(not_run.iter().map(|n| n.method.as_str()).filter(|m| crate::paper::name(m).is_some()));
    }
    let short = axis.rsplit('.').next().unwrap_or(&axis).to_string();
    let _ = writeln!(
        o,
        "Energy in x1e5 J and mission time in s{}, by method and `{axis}`{}:\n",
        if rows.len() > methods.len() * cols.len() { " (means over the other swept values)" } else { "" },
        if paper { ", the paper's Table III beside ours" } else { "" }
    );
    let _ = writeln!(
        o,
        "| method | metric | {} |",
        cols.iter()
            .map(|c| if axis == "instance" { c.0.clone() } else { format!("{short} = {}", c.0) })
            .collect::<Vec<_>>()
            .join(" | ")
    );
    let _ = writeln!(o, "|---|---|{}", "---|".repeat(cols.len()));
    let line = |o: &mut String, name: &str, metric: &str, cells: Vec<String>| {
        let _ = writeln!(o, "| {name} | {metric} | {} |", cells.join(" | "));
    };
    for m in methods {
        let cell = |f: &dyn Fn(&Row) -> Option<f64>, digits: usize, scale: f64| -> Vec<String> {
            cols.iter()
                .map(|(c, _)| match mean(rows, &axis, c, m, f) {
                    Some(v) => format!("{:.*}", digits, v / scale),
                    None if rows.iter().any(|r| r.method == m) => "-".into(),
                    None => "not run".into(),
                })
                .collect()
        };
        let name = match crate::paper::name(m) {
            Some(p) if paper => format!("{m} ({p})"),
            _ => m.to_string(),
        };
        let unfinished = |r: &Row| r.mission_time_s;
        line(o, &name, "energy", cell(&|r| Some(r.energy_j), 3, 1e5));
        let from_paper = |pick: fn((f64, f64)) -> f64| -> Vec<String> {
            cols.iter()
                .map(|(_, x)| crate::paper::table3(m, *x).map_or("-".into(), |v| format!("{}", pick(v))))
                .collect()
        };
        if paper && crate::paper::name(m).is_some() {
            line(o, "", "energy, paper", from_paper(|v| v.0));
        }
        line(o, "", "time", cell(&unfinished, 0, 1.0));
        if paper && crate::paper::name(m).is_some() {
            line(o, "", "time, paper", from_paper(|v| v.1));
        }
        // A disconnected method's schedule is verified without its links:
        // how many of them the lower layer found infeasible is its price.
        let disconnected = rows.iter().any(|r| r.method == m && !r.connected);
        let some_links = rows.iter().any(|r| r.method == m && r.infeasible_link_slots > 0);
        if disconnected && some_links {
            line(o, "", "infeasible link-slots", cell(&|r| Some(r.infeasible_link_slots as f64), 0, 1.0));
        }
    }
    let _ = writeln!(o);
    if paper {
        let _ = writeln!(
            o,
            "The paper's numbers are for its own corridor, which it does not publish; docs/results.md explains where and why ours differ.\n"
        );
    }
}

/// The comparison table as markdown (energy in J and in 1e5 J like the paper).
pub fn comparison_markdown(scenario: &str, rows: &[Row], not_run: &[NotRun]) -> String {
    let mut o = String::new();
    let bounds = rows.iter().any(|r| r.lower_bound.is_some());
    let _ = writeln!(o, "# {scenario}: method comparison\n");
    pivot(&mut o, scenario, rows, not_run);
    if !not_run.is_empty() {
        let _ = writeln!(o, "Asked for but not run:\n");
        for n in not_run {
            let _ = writeln!(o, "- `{}`: {}", n.method, n.why);
        }
        let _ = writeln!(o);
    }
    let _ = writeln!(o, "## Every run\n");
    let _ = writeln!(
        o,
        "| instance | method | links | energy (J) | energy (x1e5 J) | mission time (s) | time target | devices | constraints | straight line (x1e5 J) |{}",
        if bounds { " lower bound (x1e5 J) | gap to the bound |" } else { "" }
    );
    let _ = writeln!(o, "|---|---|---|---|---|---|---|---|---|---|{}", if bounds { "---|---|" } else { "" });
    for r in rows {
        let t = r.mission_time_s.map(|t| format!("{t}")).unwrap_or_else(|| "unfinished".into());
        let c = if r.violations == 0 { "all hold".to_string() } else { format!("{} violations", r.violations) };
        let target = match (r.target_met(), r.target_s, r.mission_time_s) {
            (None, ..) => "-".to_string(),
            (Some(true), ..) => "met".to_string(),
            (Some(false), Some(tt), Some(m)) => format!("missed by {} s", m - tt),
            (Some(false), ..) => "missed".to_string(),
        };
        let bound = match (&r.lower_bound, r.gap_to_bound()) {
            (Some(b), Some(g)) if r.below_bound() => format!(
                " {:.3} ({}) | {:+.1} % **below the proven bound: a defect in dlrc, please report it** |",
                b.value_j / 1e5,
                b.status,
                100.0 * g
            ),
            (Some(b), Some(g)) => format!(" {:.3} ({}) | {:+.1} % |", b.value_j / 1e5, b.status, 100.0 * g),
            (Some(b), None) => format!(" - ({}) | - |", b.status),
            (None, _) if bounds => " - | - |".to_string(),
            (None, _) => String::new(),
        };
        let _ = writeln!(
            o,
            "| {} | {} | {} | {:.0} | {:.3} | {t} | {target} | {}/{} | {c} | {:.3} |{bound}",
            r.instance,
            r.method,
            match (r.connected, r.infeasible_link_slots) {
                (true, _) => "connected".to_string(),
                (false, 0) => "disconnected".to_string(),
                (false, n) => format!("disconnected, {n} link-slots infeasible"),
            },
            r.energy_j,
            r.energy_j / 1e5,
            r.devices_collected,
            r.devices_total,
            r.straight_line_j / 1e5
        );
    }
    if bounds {
        let _ = writeln!(
            o,
            "\nThe lower bound is proven for every feasible schedule of the instance (the order bound or the MILP bound model, docs/milp.md); the gap is `energy / bound - 1`."
        );
    }
    let borrowed: Vec<&Row> = rows.iter().filter(|r| r.flew.is_some()).collect();
    if !borrowed.is_empty() {
        let _ = writeln!(o, "\nRuns that flew another plan than their own (each run's `report.md` says why):\n");
        for r in borrowed {
            let _ = writeln!(o, "- {} `{}`: flew {}", r.instance, r.method, r.flew.as_deref().unwrap_or_default());
        }
    }
    let learned: Vec<&Row> = rows.iter().filter(|r| r.learning.is_some()).collect();
    if !learned.is_empty() {
        let _ = writeln!(o, "\nWhat the learning methods fly, beside their initial policy (the same simulator):\n");
        for r in learned {
            if let Some(l) = &r.learning {
                let change = 100.0 * (r.energy_j / l.initial_flown_j() - 1.0);
                let _ = writeln!(
                    o,
                    "- {} `{}`: {change:+.1} % against the initial policy; {}",
                    r.instance,
                    r.method,
                    l.line()
                );
            }
        }
    }
    let _ = writeln!(o, "\n![energy per method per instance](comparison.svg)");
    if let Some(x) = sweep_axis(rows) {
        let _ = writeln!(
            o,
            "\n![energy against {x}](comparison-energy.svg)\n\n![mission time against {x}](comparison-time.svg)"
        );
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::SweepPoint;
    use crate::outcome::RunSummary;

    fn row(uavs: usize, method: &str, connected: bool, energy_j: f64, time: f64, broken: usize) -> Row {
        Row {
            run: RunSummary {
                instance: format!("fleet.uavs={uavs}"),
                method: method.into(),
                connected,
                energy_j,
                mission_time_s: Some(time),
                devices_collected: 30,
                devices_total: 30,
                violations: 0,
                infeasible_link_slots: broken,
                straight_line_j: 31_526.0 * uavs as f64,
                target_s: None,
                status: "finished".into(),
                learning: None,
                flew: None,
            },
            sweep: vec![SweepPoint { parameter: "fleet.uavs".into(), value: uavs as f64, display: uavs.to_string() }],
            lower_bound: None,
        }
    }

    /// The Table III scenario: methods as rows, the fleet size as columns,
    /// the paper's numbers beside ours, the disconnected method's broken
    /// link-slots, and the methods asked for but not run.
    #[test]
    fn the_pivot_reads_like_table_iii() {
        let rows = vec![
            row(1, "greedy-offline", false, 72_900.0, 374.0, 0),
            row(1, "chain-offline", true, 69_600.0, 360.0, 0),
            row(2, "greedy-offline", false, 75_700.0, 218.0, 12),
            row(2, "chain-offline", true, 77_900.0, 223.0, 0),
        ];
        let not_run = [NotRun { method: "mappo".into(), why: "its `tch` backend needs the `tch` feature".into() }];
        let md = comparison_markdown("table3", &rows, &not_run);
        insta::assert_snapshot!("comparison_table3_pivot", md);
        // Outside the paper's scenario, no paper column.
        assert!(!comparison_markdown("mine", &rows, &[]).contains("paper"));
    }

    /// A run that flew another plan than its own says whose, in the
    /// comparison and in its CSV row.
    #[test]
    fn a_run_that_flew_another_plan_says_whose() {
        let mut milp = row(1, "milp", false, 63_845.0, 358.0, 0);
        milp.run.flew = Some("GA's plan".into());
        let rows = vec![row(1, "ga", false, 63_845.0, 358.0, 0), milp];
        let md = comparison_markdown("mine", &rows, &[]);
        assert!(md.contains("- fleet.uavs=1 `milp`: flew GA's plan"), "{md}");
        assert_eq!(md.matches(": flew ").count(), 1, "{md}");
        let csv = crate::report::comparison_csv(&rows);
        let mut lines = csv.lines();
        assert!(lines.next().is_some_and(|h| h.contains(",flew,")), "{csv}");
        assert!(lines.nth(1).is_some_and(|l| l.contains(",GA's plan,")), "{csv}");
        // Without such a run, no such section.
        assert!(!comparison_markdown("mine", &rows[..1], &[]).contains("another plan"));
    }

    /// A verified energy below its proven bound is flagged as a defect,
    /// never printed as a plain negative gap.
    #[test]
    fn a_schedule_below_its_bound_is_flagged() {
        let bound = |v: f64| crate::outcome::LowerBound {
            value_j: v,
            status: "optimal".into(),
            gap: 0.0,
            models: String::new(),
        };
        let mut below = row(1, "greedy-offline", false, 70_000.0, 360.0, 0);
        below.lower_bound = Some(bound(71_000.0));
        let mut above = row(1, "chain-offline", true, 72_000.0, 360.0, 0);
        above.lower_bound = Some(bound(71_000.0));
        assert!(below.below_bound() && !above.below_bound());
        let md = comparison_markdown("mine", &[below, above], &[]);
        assert_eq!(md.matches("below the proven bound").count(), 1, "{md}");
        assert!(md.contains("+1.4 % |"), "{md}");
    }
}
