//! The non-learning baselines: golden quickstart schedules per method,
//! verifier acceptance on every shipped scenario, PSO and GA improving on
//! their initial population, and thread-count independence.

mod common;

use common::{DirLoader, manifest_dir};
use dlrc::ir::{OptionValue, ScenarioIr};
use dlrc::methods::offline::{Problem, Search};
use dlrc::model::Instance;

fn compile(path: &str) -> Vec<ScenarioIr> {
    let loader = DirLoader { root: manifest_dir().to_path_buf() };
    let out = dlrc::compile(path, &loader, &[]);
    assert!(!out.has_errors(), "{:?}", out.diagnostics);
    out.instances
}

/// Smaller swarms for the tests (the defaults are in docs/defaults.md).
fn small(mut ir: ScenarioIr) -> ScenarioIr {
    let o = &mut ir.solver.options;
    let pso = o.entry("pso".into()).or_default();
    pso.insert("particles".into(), OptionValue::Int(10));
    pso.insert("iterations".into(), OptionValue::Int(12));
    let ga = o.entry("ga".into()).or_default();
    ga.insert("population".into(), OptionValue::Int(12));
    ga.insert("generations".into(), OptionValue::Int(12));
    ir
}

#[test]
fn golden_quickstart_schedules_per_method() {
    let ir = &compile("scenarios/quickstart.dlr")[0];
    for m in ["greedy-online", "chain-offline", "pso", "ga"] {
        let o = dlrc::methods::solve(ir, m).unwrap();
        assert!(o.report.ok(), "{m}: {:#?}", o.report.violations);
        assert_eq!(o.schedule.connected, m == "greedy-online" || m == "chain-offline");
        insta::assert_snapshot!(format!("quickstart.{m}.schedule"), o.schedule.to_json());
    }
}

#[test]
fn every_method_verifies_on_every_shipped_scenario() {
    for f in [
        "scenarios/quickstart.dlr",
        "scenarios/paper/table3.dlr",
        "scenarios/paper/fig3-devices.dlr",
        "scenarios/paper/fig4-sinr.dlr",
    ] {
        for ir in compile(f) {
            let ir = small(ir);
            for m in ["greedy-offline", "greedy-online", "chain-offline", "pso", "ga"] {
                let o = dlrc::methods::solve(&ir, m).unwrap();
                // The verifier's verdict is what the schedule says.
                assert_eq!(o.schedule.summary.constraints_ok, o.report.ok());
                // The horizon is the only time constraint (P1): every
                // method lands every UAV with every device collected.
                assert!(o.report.ok(), "{f} [{}] {m}: {:#?}", ir.instance, o.report.violations);
                assert_eq!(o.schedule.summary.devices_collected, o.schedule.summary.devices_total, "{f} {m}");
            }
        }
    }
}

#[test]
fn pso_and_ga_improve_on_their_initial_population() {
    let ir = compile("scenarios/paper/table3.dlr").into_iter().find(|i| i.fleet.uavs == 2).unwrap();
    let inst = Instance::from_ir(&ir);
    // The classic populations (Greedy-offline's plan and random ones): the
    // SOCP seeds are already near what 25 iterations of 12 particles find.
    let mut prob = Problem::new(&inst, 1e5);
    prob.socp_seeds = false;
    let seen = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let s2 = seen.clone();
    let pso = dlrc::methods::pso::Pso {
        particles: 12,
        iterations: 25,
        inertia: 0.72,
        cognitive: 1.49,
        social: 1.49,
        miss_penalty: 1e5,
    };
    let progress: dlrc::outcome::Progress = std::sync::Arc::new(move |f| s2.lock().unwrap().push(f));
    let (_, h) = pso.optimize(&prob, Some(&progress));
    let seen = seen.lock().unwrap().clone();
    assert_eq!(seen.len(), 25, "one progress report per iteration");
    assert!(seen.windows(2).all(|w| w[1] > w[0]) && *seen.last().unwrap() <= 1.0);
    assert!(h.windows(2).all(|w| w[1] <= w[0]), "best-so-far must not rise");
    assert!(h.last().unwrap() < &h[0], "PSO did not improve: {h:?}");
    let ga = dlrc::methods::ga::Ga {
        population: 14,
        generations: 25,
        crossover: 0.9,
        mutation: 0.2,
        tournament: 3,
        elite: 2,
        miss_penalty: 1e5,
    };
    let (_, h) = ga.optimize(&prob, None);
    assert!(h.windows(2).all(|w| w[1] <= w[0]));
    assert!(h.last().unwrap() < &h[0], "GA did not improve: {h:?}");
}

#[test]
fn results_do_not_depend_on_the_number_of_threads() {
    let ir = small(compile("scenarios/quickstart.dlr").remove(0));
    let run = |threads: usize, m: &str| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| dlrc::methods::solve(&ir, m).unwrap().schedule.to_json())
    };
    for m in ["pso", "ga"] {
        assert_eq!(run(1, m), run(2, m), "{m}");
    }
}

#[test]
fn searches_return_their_history_and_the_report_plots_it() {
    let ir = small(compile("scenarios/quickstart.dlr")[0].clone());
    for (m, steps) in [("pso", 12), ("ga", 12)] {
        let o = dlrc::methods::solve(&ir, m).unwrap();
        assert_eq!(o.method.status, dlrc::outcome::RunStatus::IterationLimit);
        let h = &o.method.history[0];
        assert_eq!(h.points.len(), steps + 1, "{m}: initial population plus one point per step");
        assert!(h.points.windows(2).all(|w| w[1][1] <= w[0][1]), "{m}: best-so-far never rises");
        let svg = dlrc::report::convergence("t", &o.method).expect("a plot").svg;
        assert!(svg.contains("<svg") && svg.contains(&h.name), "{m}");
        let md = dlrc::report::markdown(&o.schedule, &o.report, &o.method);
        assert!(md.contains("convergence.svg") && md.contains("iteration budget"), "{m}");
    }
    let o = dlrc::methods::solve(&ir, "greedy-offline").unwrap();
    assert!(dlrc::report::convergence("t", &o.method).is_none());
}

#[test]
fn the_catalogue_builds_what_it_lists_and_explains_the_rest() {
    use dlrc::catalogue::{METHODS, method};
    let ir = &compile("scenarios/quickstart.dlr")[0];
    for spec in METHODS {
        match dlrc::methods::method(ir, spec.name) {
            Ok(_) => assert!(spec.available()),
            Err(e) => {
                assert!(!spec.available());
                assert!(e.to_string().contains(spec.name), "{e}");
            }
        }
    }
    assert_eq!(method("drl-sdr").map(|s| s.name), Some("mappo"));
}

/// On the faithful corridor at 14 dB the disconnected plan stretches the
/// chain beyond the ISAC reach; chain-offline flies the same plan with
/// every link kept, and pays for it in energy.
#[test]
fn chain_offline_keeps_the_links_that_the_disconnected_plan_breaks() {
    let ir = compile("scenarios/paper/fig4-sinr.dlr")
        .into_iter()
        .find(|i| (10.0 * libm::log10(i.isac.sinr_threshold) - 14.0).abs() < 1e-9)
        .unwrap();
    let free = dlrc::methods::solve(&ir, "greedy-offline").unwrap();
    let chain = dlrc::methods::solve(&ir, "chain-offline").unwrap();
    assert!(free.report.infeasible_link_slots > 0, "the 14 dB plan should break links");
    assert!(chain.report.ok() && chain.report.links_required, "{:#?}", chain.report.violations);
    assert_eq!(chain.report.infeasible_link_slots, 0);
    assert!(chain.schedule.summary.total_energy_j > free.schedule.summary.total_energy_j);
    assert!(chain.method.notes.iter().any(|n| n.contains("line-of-sight link reach")), "{:?}", chain.method.notes);
}

/// Without elitism the last generation can lose the best plan; GA flies
/// the best it has seen, the one its curve ends at.
#[test]
fn ga_without_elitism_flies_the_best_plan_its_curve_reports() {
    let ir = compile("scenarios/paper/table3.dlr").into_iter().find(|i| i.fleet.uavs == 2).unwrap();
    let inst = Instance::from_ir(&ir);
    let prob = Problem::new(&inst, 1e5);
    let ga = dlrc::methods::ga::Ga {
        population: 8,
        generations: 12,
        crossover: 0.9,
        mutation: 0.9,
        tournament: 2,
        elite: 0,
        miss_penalty: 1e5,
    };
    let (plan, h) = ga.optimize(&prob, None);
    assert_eq!(prob.fitness(&plan), *h.last().unwrap(), "the plan flown is the curve's best: {h:?}");
}

/// PSO and GA start from Greedy-offline's plan as Greedy-offline flies it
/// and keep it as the incumbent: with any budget, however small, neither
/// ends above Greedy-offline (the `--quick` Table III once had both above
/// it at M = 1, 0.769 and 0.767 against 0.729).
#[test]
fn searches_never_end_above_greedy_offline() {
    for ir in compile("scenarios/paper/table3.dlr") {
        let mut ir = small(ir);
        let o = &mut ir.solver.options;
        o.entry("pso".into()).or_default().insert("iterations".into(), OptionValue::Int(2));
        o.entry("ga".into()).or_default().insert("generations".into(), OptionValue::Int(2));
        let greedy = dlrc::methods::solve(&ir, "greedy-offline").unwrap().schedule.summary.total_energy_j;
        for m in ["pso", "ga"] {
            let o = dlrc::methods::solve(&ir, m).unwrap();
            let e = o.schedule.summary.total_energy_j;
            assert!(e <= greedy * (1.0 + 1e-12), "{} {m}: {e} J above greedy-offline's {greedy} J", ir.instance);
            let curve = &o.method.history[0].points;
            assert!(curve[0][1] <= greedy + 1e-6, "{} {m}: the curve starts above greedy-offline", ir.instance);
            assert!(curve.windows(2).all(|w| w[1][1] <= w[0][1]), "{} {m}: the curve rises", ir.instance);
        }
    }
}

/// Every planner finishes at any slot length: below `separation / V`
/// (0.5 s here) the UAVs take off in turn, where together they once stopped
/// on the take-off zone's edge and hovered to the end (0/8 devices).
#[test]
fn every_planner_finishes_at_any_slot_length() {
    let loader = DirLoader { root: manifest_dir().to_path_buf() };
    for slot in ["1 s", "500 ms", "250 ms", "100 ms", "20 ms"] {
        let set = [dlrc::Override::parse(&format!("horizon=200 s slot {slot}")).unwrap()];
        let out = dlrc::compile("scenarios/quickstart.dlr", &loader, &set);
        assert!(!out.has_errors(), "{:?}", out.diagnostics);
        let mut ir = small(out.instances[0].clone());
        let o = &mut ir.solver.options;
        o.entry("pso".into()).or_default().insert("iterations".into(), OptionValue::Int(2));
        o.entry("ga".into()).or_default().insert("generations".into(), OptionValue::Int(2));
        for m in ["greedy-offline", "greedy-online", "chain-offline", "pso", "ga"] {
            let o = dlrc::methods::solve(&ir, m).unwrap();
            let s = &o.schedule.summary;
            assert!(o.report.ok(), "{slot} {m}: {:#?}", o.report.violations);
            assert_eq!((s.devices_collected, s.devices_total), (8, 8), "{slot} {m}");
            assert!(s.mission_time_s.is_some(), "{slot} {m}: unfinished");
        }
    }
}

/// The SOCP stage (`plan::pass`, option `passes`): on the paper corridor
/// (two layout seeds, M = 1..5) Greedy-offline, chain-offline and the
/// searches never fly more with `passes best` than with `own` (their own
/// rule) or `socp`, every schedule verifies, and the SOCP's points save
/// energy over Greedy-offline's aim on most instances (it is the stage's
/// point, not a tie).
#[test]
fn the_socp_pass_points_never_fly_worse_than_a_methods_own() {
    let mut saved = 0;
    let mut instances = 0;
    for seed in [7, 8] {
        let loader = DirLoader { root: manifest_dir().to_path_buf() };
        let ov = dlrc::Override::parse(&format!("devices.count.seed={seed}")).unwrap();
        let out = dlrc::compile("scenarios/paper/table3.dlr", &loader, &[ov]);
        assert!(!out.has_errors(), "{:?}", out.diagnostics);
        for ir in out.instances {
            let ir = small(ir);
            let m = ir.fleet.uavs;
            for method in ["greedy-offline", "chain-offline", "ga"] {
                let energy = |passes: &str| {
                    let mut ir = ir.clone();
                    ir.solver
                        .options
                        .entry(method.into())
                        .or_default()
                        .insert("passes".into(), OptionValue::Text(passes.into()));
                    let o = dlrc::methods::solve(&ir, method).unwrap();
                    assert!(o.report.ok(), "{method} M={m} seed {seed} passes {passes}: {:#?}", o.report.violations);
                    assert_eq!(
                        o.schedule.summary.devices_collected,
                        Instance::from_ir(&ir).devices.len(),
                        "{method} M={m} {passes}"
                    );
                    o.schedule.summary.total_energy_j
                };
                let (best, own, socp) = (energy("best"), energy("own"), energy("socp"));
                assert!(best <= own && best <= socp, "{method} M={m} seed {seed}: best {best}, own {own}, socp {socp}");
                if method == "greedy-offline" {
                    instances += 1;
                    saved += usize::from(best < own);
                }
            }
        }
    }
    assert!(saved * 2 > instances, "the SOCP saved energy on {saved} of {instances} instances only");
}
