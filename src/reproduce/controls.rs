//! The DRL rows beside their controls: for every learner on a page, per
//! x, the run flown, its frozen-policy control's (the same search with the
//! actor frozen), the trained policy's own flight in the MDP, and
//! learning's gain over its control with its spread over the layout
//! seeds, stated in words where it is nil.

use super::RunRecord;
use std::fmt::Write as _;

/// The section, or `None` where no learner ran beside its control.
pub fn section(recs: &[Option<&RunRecord>], x_label: &str) -> Option<String> {
    let done: Vec<&RunRecord> = recs.iter().flatten().copied().collect();
    let mut learners: Vec<&str> = Vec::new();
    for r in done.iter().filter(|r| r.control) {
        if !learners.contains(&r.method.as_str()) {
            learners.push(&r.method);
        }
    }
    if learners.is_empty() {
        return None;
    }
    let mut xv: Vec<f64> = Vec::new();
    for r in &done {
        if !xv.contains(&r.x) {
            xv.push(r.x);
        }
    }
    let kj = |e: f64| format!("{:.2}", e / 1e3);
    let mut o = String::new();
    let _ = writeln!(o, "### The DRL rows beside their controls\n");
    let _ = writeln!(
        o,
        "Each learner run beside its frozen-policy control: the same run with the actor frozen (`actor_lr 0`: the same \
         sampling, selection, re-flight and polish, a policy that never moves), and the trained policy's own flight (its \
         last greedy run in the MDP, with no re-flight, no polish and no sampled episode). kJ, mean over the layout \
         seeds; the gain is the control's energy minus the learned run's, per seed, mean [least, largest].\n"
    );
    let mut nil: Vec<(&str, Vec<String>)> = Vec::new();
    for m in learners {
        let _ = writeln!(
            o,
            "| `{m}` | {} |",
            xv.iter().map(|x| format!("{x_label} = {x}")).collect::<Vec<_>>().join(" | ")
        );
        let _ = writeln!(o, "|---|{}", "---|".repeat(xv.len()));
        let pair = |x: f64| -> Vec<(&RunRecord, &RunRecord)> {
            let of = |c: bool| done.iter().filter(move |r| r.method == m && r.x == x && r.control == c);
            of(false).filter_map(|l| Some((*l, *of(true).find(|c| c.seed == l.seed)?))).collect()
        };
        let mean = |v: &[f64]| if v.is_empty() { None } else { Some(v.iter().sum::<f64>() / v.len() as f64) };
        let mut rows: [Vec<String>; 4] = Default::default();
        for &x in &xv {
            let p = pair(x);
            let learned: Vec<f64> = p.iter().map(|(l, _)| l.energy_j).collect();
            let control: Vec<f64> = p.iter().map(|(_, c)| c.energy_j).collect();
            let own: Vec<&crate::outcome::PolicyFlight> =
                p.iter().filter_map(|(l, _)| l.learning.as_ref()?.policy_flight.as_ref()).collect();
            let gains: Vec<f64> = p.iter().map(|(l, c)| c.energy_j - l.energy_j).collect();
            rows[0].push(mean(&learned).map_or("-".into(), kj));
            rows[1].push(mean(&control).map_or("-".into(), kj));
            let complete = own.iter().filter(|f| f.complete).count();
            rows[2].push(match mean(&own.iter().map(|f| f.energy_j).collect::<Vec<_>>()) {
                Some(e) => format!("{} ({complete}/{} complete)", kj(e), own.len()),
                None => "-".into(),
            });
            rows[3].push(match mean(&gains) {
                Some(g) => {
                    let (lo, hi) =
                        gains.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
                    if lo <= 0.0 && hi >= 0.0 || g.abs() < 0.5 {
                        match nil.iter_mut().find(|(n, _)| *n == m) {
                            Some((_, xs)) => xs.push(x.to_string()),
                            None => nil.push((m, vec![x.to_string()])),
                        }
                    }
                    format!("{} [{}, {}]", kj(g), kj(lo), kj(hi))
                }
                None => "-".into(),
            });
        }
        for (name, row) in [
            "flown (learned)",
            "frozen-policy control",
            "the policy's own flight (MDP)",
            "learning's gain over the control",
        ]
        .iter()
        .zip(&rows)
        {
            let _ = writeln!(o, "| {name} | {} |", row.join(" | "));
        }
        let _ = writeln!(o);
    }
    if !nil.is_empty() {
        let _ = writeln!(
            o,
            "Learning adds nothing beyond the spread over the layout seeds at {}: there the schedule flown is the search's \
             (sampling, selection, re-flight, polish), not learning's.\n",
            nil.iter().map(|(m, xs)| format!("`{m}` at {x_label} = {}", xs.join(", "))).collect::<Vec<_>>().join("; ")
        );
    }
    Some(o)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::outcome::RunSummary;
    use crate::reproduce::Target;

    fn rec(seed: u64, control: bool, energy_j: f64) -> RunRecord {
        RunRecord {
            key: format!("{seed}{control}"),
            target: Target::Table3,
            reading: "baseline".into(),
            x: 2.0,
            seed,
            control,
            run: RunSummary {
                instance: format!("s{seed}"),
                method: "mappo".into(),
                connected: true,
                energy_j,
                mission_time_s: Some(300.0),
                devices_collected: 30,
                devices_total: 30,
                violations: 0,
                infeasible_link_slots: 0,
                straight_line_j: 5e4,
                target_s: None,
                status: "finished".into(),
                learning: None,
                flew: None,
            },
            seal: String::new(),
        }
    }

    /// Learning's gain is the control's energy minus the learned run's,
    /// seed by seed; a gain whose range spans 0 is called nil.
    #[test]
    fn the_gain_is_per_seed_and_nil_is_said() {
        let rs = [rec(7, false, 74_000.0), rec(7, true, 75_000.0), rec(8, false, 80_000.0), rec(8, true, 79_500.0)];
        let recs: Vec<Option<&RunRecord>> = rs.iter().map(Some).collect();
        let s = section(&recs, "M").unwrap();
        assert!(s.contains("| flown (learned) | 77.00 |"), "{s}");
        assert!(s.contains("| frozen-policy control | 77.25 |"), "{s}");
        assert!(s.contains("| learning's gain over the control | 0.25 [-0.50, 1.00] |"), "{s}");
        assert!(s.contains("Learning adds nothing beyond the spread over the layout seeds at `mappo` at M = 2"), "{s}");
        // Learning ahead on every seed: no such sentence.
        let rs = [rec(7, false, 74_000.0), rec(7, true, 75_000.0)];
        let recs: Vec<Option<&RunRecord>> = rs.iter().map(Some).collect();
        assert!(!section(&recs, "M").unwrap().contains("adds nothing"));
        // No control: no section.
        assert!(section(&[Some(&rec(7, false, 1.0))], "M").is_none());
    }
}
