//! The grid, its keys and the results file.
use super::*;

#[test]
fn every_experiment_compiles_and_its_grid_is_what_it_says() {
    for t in Target::ALL {
        for quick in [true, false] {
            for exp in experiments(t, quick, false) {
                let (jobs, _) = jobs(&exp).unwrap_or_else(|e| panic!("{} {quick}: {e:?}", t.name()));
                assert!(!jobs.is_empty());
                let seeds = if quick { QUICK_SEEDS } else { SEEDS };
                for s in seeds {
                    assert!(jobs.iter().any(|j| j.seed == *s), "{} lacks seed {s}", t.name());
                }
                assert!(jobs.iter().all(|j| j.x.is_finite()), "{}: x not found", t.name());
                let mut keys: Vec<&str> = jobs.iter().map(|j| j.key.as_str()).collect();
                keys.sort();
                keys.dedup();
                assert_eq!(keys.len(), jobs.len(), "keys are unique");
            }
        }
    }
}

/// With the learners, every learner run of a grid has its frozen-policy
/// control beside it: the same instance, the actor frozen, its own key.
#[test]
fn every_learner_run_has_its_control() {
    let (jobs, _) = jobs(&experiments(Target::Table3, true, true)[0]).unwrap();
    let learned: Vec<&Job> = jobs.iter().filter(|j| j.method == "mappo" && !j.control).collect();
    assert!(!learned.is_empty());
    for l in learned {
        let c = jobs.iter().find(|j| j.control && j.method == l.method && j.x == l.x && j.seed == l.seed).unwrap();
        assert_ne!(c.key, l.key);
        assert_eq!(c.ir.solver.options["mappo"]["actor_lr"].as_f64(), 0.0);
        assert_eq!(c.ir.instance, l.ir.instance);
        assert_eq!(c.label(), "mappo (control)");
    }
    assert!(jobs.iter().filter(|j| j.control).all(|j| crate::catalogue::method(j.method).unwrap().learns()));
}

#[test]
fn a_changed_instance_changes_the_key() {
    let a = &jobs(&experiments(Target::Fig4, true, false)[0]).unwrap().0[0];
    let mut exp = experiments(Target::Fig4, true, false).remove(0);
    exp.overrides.push("fleet.speed=18 m/s".into());
    let b = &jobs(&exp).unwrap().0[0];
    assert_eq!((a.method, a.x, a.seed), (b.method, b.x, b.seed));
    assert_ne!(a.key, b.key);
}

#[test]
fn a_torn_last_line_is_dropped() {
    let r = RunRecord {
        key: "k".into(),
        target: Target::Fig4,
        reading: "baseline".into(),
        x: 8.0,
        seed: 7,
        control: false,
        run: RunSummary {
            instance: "i".into(),
            method: "greedy-offline".into(),
            connected: false,
            energy_j: 1e5,
            mission_time_s: Some(200.0),
            devices_collected: 30,
            devices_total: 30,
            violations: 0,
            infeasible_link_slots: 0,
            straight_line_j: 9e4,
            target_s: Some(300.0),
            status: "finished".into(),
            learning: None,
            flew: None,
        },
        seal: String::new(),
    };
    let r = RunRecord { seal: seal_of(&r), ..r };
    let line = record_line(&r);
    let text = format!("{line}{line}{}", &line[..line.len() / 2]);
    let (recs, bad) = parse_results(&text);
    assert_eq!((recs.len(), bad), (2, 1));
    assert_eq!(recs[0], r);
    // A value edited by hand breaks the seal: dropped, run again.
    let edited = line.replace("\"energy_j\":100000.0", "\"energy_j\":90000.0");
    assert_ne!(edited, line);
    let (recs, bad) = parse_results(&format!("{line}{edited}"));
    assert_eq!((recs.len(), bad), (1, 1));
    // An unsealed line (hand-written, or from before seals) too.
    let unsealed = record_line(&RunRecord { seal: String::new(), ..r.clone() });
    assert_eq!(parse_results(&unsealed).1, 1);
}

/// GA, PSO and milp of every instance form one unit (one search of each
/// for the three runs); every other run, and every run of an instance
/// whose three are not all to do, is a unit of its own.
#[cfg(feature = "milp")]
#[test]
fn searches_and_milp_of_an_instance_run_as_one_unit() {
    let (jobs, _) = jobs(&experiments(Target::Table3, true, false)[0]).unwrap();
    let todo: Vec<&Job> = jobs.iter().collect();
    let u = units(&todo);
    let mut seen: Vec<usize> = u.iter().flatten().copied().collect();
    seen.sort();
    assert_eq!(seen, (0..todo.len()).collect::<Vec<_>>(), "every run once");
    let three: Vec<&Vec<usize>> = u.iter().filter(|u| u.len() == 3).collect();
    let instances: std::collections::HashSet<&str> = jobs.iter().map(|j| j.ir.instance.as_str()).collect();
    assert_eq!(three.len(), instances.len());
    for unit in three {
        let [a, b, c] = [todo[unit[0]], todo[unit[1]], todo[unit[2]]];
        assert_eq!([a.method, b.method, c.method], crate::methods::shared::METHODS);
        assert!(a.ir.instance == b.ir.instance && b.ir.instance == c.ir.instance);
    }
    assert!(u.iter().all(|u| u.len() == 1 || u.len() == 3));
    // GA done already: PSO and milp of that instance run alone.
    let ga = todo.iter().position(|j| j.method == "ga").unwrap();
    let rest: Vec<&Job> = todo.iter().enumerate().filter(|(i, _)| *i != ga).map(|(_, j)| *j).collect();
    assert_eq!(units(&rest).iter().filter(|u| u.len() == 3).count(), instances.len() - 1);
}

/// The reproduction's plots draw each method in its own style, whatever
/// the grid's order of methods.
#[test]
fn the_plots_draw_each_method_in_its_style() {
    let stat = pages::Stat::of(&[1.0e5, 1.1e5]).unwrap();
    let cell = |m: &str| pages::Cell {
        x: 1.0,
        method: m.to_string(),
        energy: stat,
        time: Some(stat),
        runs: 2,
        verified: 2,
        target_met: 2,
        infeasible_link_slots: stat,
    };
    for order in [["mappo", "ga", "milp"], ["milp", "mappo", "ga"]] {
        let cs: Vec<pages::Cell> = order.iter().map(|m| cell(m)).collect();
        for s in pages::plot_series(&cs, false) {
            assert_eq!(Some(s.style), crate::report::method_style(&s.name), "{}", s.name);
        }
    }
}
