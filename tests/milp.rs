//! The MILP upper layer: the MIP matches brute force on tiny routing
//! instances, the bound is below every method's verified energy (and a
//! deliberately wrong bound is caught), the bound model is below the route
//! model, and `milp` flies a verified golden schedule.
#![cfg(feature = "milp")]
#![allow(clippy::disallowed_methods)]

mod common;

use common::{DirLoader, manifest_dir};
use dlrc::ir::ScenarioIr;
use dlrc::methods::milp::{self, MipSettings, MipStatus, Routing};
use dlrc::model::Instance;

fn compile(path: &str, set: &[&str]) -> Vec<ScenarioIr> {
    let loader = DirLoader { root: manifest_dir().to_path_buf() };
    let set: Vec<dlrc::Override> = set.iter().map(|s| dlrc::Override::parse(s).unwrap()).collect();
    let out = dlrc::compile(path, &loader, &set);
    assert!(!out.has_errors(), "{:?}", out.diagnostics);
    out.instances
}

const EXACT: MipSettings = MipSettings { time_limit_s: 60.0, node_limit: 1_000_000, gap: 0.0, threads: 1 };

/// A tiny routing instance: `n` MDs with `k` candidates each at pseudo-random
/// points, every arc kept.
fn tiny(seed: u64, vehicles: usize, n: usize, k: usize, budget_s: f64) -> Routing {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut rnd = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 * 1000.0
    };
    let pts: Vec<[f64; 2]> = (0..n * k).map(|_| [rnd(), rnd()]).collect();
    let (st, go) = ([0.0, 1000.0], [1000.0, 0.0]);
    let d = |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    let mut arcs = Vec::new();
    for a in 0..n * k {
        for b in 0..n * k {
            if a / k != b / k {
                arcs.push((a, b, d(pts[a], pts[b])));
            }
        }
    }
    Routing {
        vehicles,
        groups: (0..n).map(|i| (i * k..(i + 1) * k).collect()).collect(),
        arcs,
        from_start: pts.iter().map(|p| d(st, *p)).collect(),
        to_goal: pts.iter().map(|p| d(*p, go)).collect(),
        direct: d(st, go),
        speed_m_s: 20.0,
        budget_s,
        warm_start: Vec::new(),
    }
}

/// Every assignment of MDs to vehicles, order and candidate: the optimum.
fn brute_force(r: &Routing) -> Option<f64> {
    let n = r.groups.len();
    let len = |a: usize, b: usize| r.arcs.iter().find(|x| x.0 == a && x.1 == b).map(|x| x.2).unwrap();
    let mut best: Option<f64> = None;
    let mut perm: Vec<usize> = (0..n).collect();
    // Heap's algorithm over the MD order.
    fn permutations(k: usize, p: &mut Vec<usize>, f: &mut dyn FnMut(&[usize])) {
        if k <= 1 {
            f(p);
            return;
        }
        for i in 0..k {
            permutations(k - 1, p, f);
            let j = if k.is_multiple_of(2) { i } else { 0 };
            p.swap(j, k - 1);
        }
    }
    let m = r.vehicles;
    permutations(n, &mut perm, &mut |order| {
        // Cut the order into m consecutive (possibly empty) routes.
        let mut cuts = vec![0usize; m - 1];
        loop {
            let mut bounds = vec![0];
            bounds.extend(cuts.iter().copied());
            bounds.push(n);
            if bounds.windows(2).all(|w| w[0] <= w[1]) {
                let k = r.groups[0].len();
                for choice in 0..k.pow(n as u32) {
                    let pick = |i: usize| r.groups[i][(choice / k.pow(i as u32)) % k];
                    let mut total = 0.0;
                    let mut ok = true;
                    for w in bounds.windows(2) {
                        let route = &order[w[0]..w[1]];
                        if route.is_empty() {
                            total += r.direct;
                            continue;
                        }
                        let mut l = r.from_start[pick(route[0])] + r.to_goal[pick(route[route.len() - 1])];
                        for s in route.windows(2) {
                            l += len(pick(s[0]), pick(s[1]));
                        }
                        ok &= l / r.speed_m_s <= r.budget_s + 1e-9;
                        total += l;
                    }
                    if ok && best.is_none_or(|b| total < b) {
                        best = Some(total);
                    }
                }
            }
            // next cut vector
            let mut i = 0;
            while i < cuts.len() {
                cuts[i] += 1;
                if cuts[i] <= n {
                    break;
                }
                cuts[i] = 0;
                i += 1;
            }
            if i == cuts.len() {
                break;
            }
        }
    });
    best
}

#[test]
fn the_mip_matches_brute_force_on_tiny_instances() {
    for (seed, m, n, k) in [(1, 1, 4, 1), (2, 1, 5, 2), (3, 2, 4, 2), (4, 2, 5, 1), (5, 2, 5, 2), (6, 1, 6, 1)] {
        for budget in [1e9, 110.0] {
            let r = tiny(seed, m, n, k, budget);
            let bf = brute_force(&r);
            let mip = milp::solve(&r, &EXACT);
            match bf {
                None => assert_eq!(mip.status, MipStatus::Infeasible, "seed {seed}: brute force finds no cover"),
                Some(b) => {
                    assert_eq!(mip.status, MipStatus::Optimal, "seed {seed} m {m} n {n} k {k} budget {budget}");
                    let o = mip.objective_m.unwrap();
                    assert!((o - b).abs() <= 1e-6 * b, "seed {seed} m {m} n {n} k {k}: MIP {o}, brute force {b}");
                    assert!(mip.bound_m <= b * (1.0 + 1e-6));
                    // The routes it returns cover every MD once.
                    let mut seen: Vec<usize> = mip.routes.iter().flatten().map(|&c| c / k).collect();
                    seen.sort();
                    assert_eq!(seen, (0..n).collect::<Vec<_>>());
                }
            }
        }
    }
}

/// The bound is at most every method's verified energy on small instances
/// of the paper corridor and the quickstart; the bound model is below the
/// route model; and centre distances, a deliberately wrong bound, exceed a
/// verified energy (so this test can fail).
#[test]
fn the_bound_is_below_every_verified_energy_and_a_wrong_one_is_caught() {
    let mut instances = compile("scenarios/quickstart.dlr", &[]);
    for seed in [3, 4] {
        instances.extend(compile(
            "scenarios/paper/table3.dlr",
            &["devices.count=8", &format!("devices.count.seed={seed}"), "fleet.uavs=sweep [1, 2]"],
        ));
    }
    let mut wrong_caught = false;
    for ir in &instances {
        let inst = Instance::from_ir(ir);
        let b = milp::bound(&inst, &EXACT, milp::ORDER_SOLVES_DEFAULT);
        assert_eq!(b.status, MipStatus::Optimal);
        let radius = dlrc::plan::Radii::of(&inst).into_vec();
        let (route, ..) = milp::route_model(&inst, &radius, 3, 1000, None);
        let r = milp::solve(&route, &EXACT);
        let k = milp::joules_per_metre(&inst);
        // The bound counts whole steps per UAV (each flies whole slots),
        // the route model plain metres: at most a step per UAV apart.
        let rounding = inst.uavs as f64 * inst.step_m();
        assert!(
            b.lower_bound_j <= k * (r.objective_m.unwrap() + rounding) * (1.0 + 1e-9),
            "bound model above the route model"
        );
        // Centre distances: a tour through the centres (not a bound).
        let mut centres = milp::bound_model(&inst, &vec![0.0; inst.devices.len()]);
        centres.budget_s = 1e9;
        let wrong = k * milp::solve(&centres, &EXACT).objective_m.unwrap();
        for m in ["greedy-offline", "greedy-online", "chain-offline", "milp"] {
            let o = dlrc::methods::solve(ir, m).unwrap();
            assert!(o.report.ok(), "{m}: {:#?}", o.report.violations);
            let e = o.schedule.summary.total_energy_j;
            assert!(
                b.lower_bound_j <= e,
                "{} {m}: bound {} above the verified energy {e}",
                ir.instance,
                b.lower_bound_j
            );
            wrong_caught |= wrong > e;
        }
    }
    assert!(wrong_caught, "the centre-distance tour should exceed some verified energy");
}

#[test]
fn milp_flies_a_verified_golden_quickstart_schedule() {
    let ir = &compile("scenarios/quickstart.dlr", &[])[0];
    for m in ["milp", "milp-connected"] {
        let o = dlrc::methods::solve(ir, m).unwrap();
        assert!(o.report.ok(), "{m}: {:#?}", o.report.violations);
        assert_eq!(o.schedule.connected, m == "milp-connected");
        assert!(o.method.notes.iter().any(|n| n.contains("optimal")), "{:?}", o.method.notes);
        if m == "milp" {
            insta::assert_snapshot!("quickstart.milp.schedule", o.schedule.to_json());
        }
    }
}

/// `rounds 3`: the later route models are centred on the last order's
/// SOCP points; each round is noted, the rounds stop when the order stops
/// changing, and the schedule flown verifies and is no dearer than with one
/// round (every round's plan is a candidate beside the first).
#[test]
fn later_rounds_recentre_the_route_model_and_never_cost_energy() {
    let one = &compile("scenarios/quickstart.dlr", &[])[0];
    let three = &compile("scenarios/quickstart.dlr", &["solver.milp.rounds=3"])[0];
    let a = dlrc::methods::solve(one, "milp").unwrap();
    let b = dlrc::methods::solve(three, "milp").unwrap();
    assert!(b.report.ok(), "{:#?}", b.report.violations);
    assert!(!a.method.notes.iter().any(|n| n.starts_with("round ")), "{:?}", a.method.notes);
    let rounds: Vec<&String> = b.method.notes.iter().filter(|n| n.starts_with("round ")).collect();
    assert!(!rounds.is_empty() && rounds.len() <= 2, "{:?}", b.method.notes);
    assert!(rounds.len() == 2 || rounds[0].contains("the order stopped changing"), "{rounds:?}");
    assert!(b.schedule.summary.total_energy_j <= a.schedule.summary.total_energy_j);
}

/// `dlrc check` refuses this budget (the straight flight alone is 70.7 s);
/// IR that bypasses the pre-checks (written by hand, or through the
/// front-end alone) still gets an infeasible bound, not a panic.
#[test]
fn a_budget_too_short_for_any_cover_is_infeasible_not_a_panic() {
    let loader = DirLoader { root: manifest_dir().to_path_buf() };
    let set = [dlrc::Override::parse("objective.within=40 s").unwrap()];
    let checked = dlrc::compile("scenarios/quickstart.dlr", &loader, &set);
    assert!(checked.diagnostics.iter().any(|d| d.code == dlrc::diag::Code::Infeasible), "{:?}", checked.diagnostics);
    let out = dlrc::sema::compile("scenarios/quickstart.dlr", &loader, &set);
    let ir = &out.instances[0];
    let inst = Instance::from_ir(ir);
    let b = milp::bound(&inst, &EXACT, milp::ORDER_SOLVES_DEFAULT);
    assert_eq!(b.status, MipStatus::Infeasible);
    assert!(b.lower_bound_j.is_infinite());
    let o = dlrc::methods::solve(ir, "milp").unwrap();
    assert!(
        matches!(o.method.status, dlrc::outcome::RunStatus::GaveUp(ref w) if w.contains("infeasible")),
        "{:?}",
        o.method.status
    );
}

/// Where the MDs' disks overlap (the paper's corridor), the full-set bound
/// collapses to the straight line; the separated subsets lift it well above
/// while staying below every verified energy.
#[test]
fn separated_subsets_lift_the_bound_where_disks_overlap() {
    let ir = &compile("scenarios/paper/table3.dlr", &["fleet.uavs=1"])[0];
    let inst = Instance::from_ir(ir);
    let radius = milp::radii(&inst);
    let mean_r = radius.iter().sum::<f64>() / radius.len() as f64;
    for g in milp::BOUND_SEPARATIONS {
        let sub = milp::separated_subset(&inst, &radius, g * mean_r);
        assert!(!sub.is_empty());
        for (a, &i) in sub.iter().enumerate() {
            for &j in &sub[a + 1..] {
                let (ci, cj) = (inst.devices[i].position_m, inst.devices[j].position_m);
                let c = milp::clearance([ci[0], ci[1]], radius[i], [cj[0], cj[1]], radius[j]);
                assert!(c >= g * mean_r && c > 0.0, "MDs {i} and {j}: clearance {c} < {}", g * mean_r);
            }
        }
    }
    let b = milp::mip_bound(&inst, &EXACT);
    let straight = inst.straight_line_bound().energy_total_j;
    assert!(b.lower_bound_j > 1.4 * straight, "bound {} vs straight line {straight}", b.lower_bound_j);
    assert!(b.devices < inst.devices.len() && b.tries.len() >= 4, "{:?}", b.tries);
    for m in ["greedy-offline", "chain-offline"] {
        let o = dlrc::methods::solve(ir, m).unwrap();
        assert!(o.report.ok());
        assert!(b.lower_bound_j <= o.schedule.summary.total_energy_j, "{m}");
    }
}

/// The bound of drl-sc's hardware (the separate radar's mass in the
/// payload) is above the ISAC hardware's, and `dlrc bound --method drl-sc`
/// prints it; an unknown method is refused (exit 2).
#[test]
fn the_separate_radar_has_its_own_higher_bound() {
    let ir = &compile("scenarios/quickstart.dlr", &[])[0];
    let isac = milp::bound(&Instance::from_ir(ir), &EXACT, milp::ORDER_SOLVES_DEFAULT).lower_bound_j;
    let radar = milp::bound(
        &Instance::from_ir(&dlrc::catalogue::method("drl-sc").unwrap().flown(ir)),
        &EXACT,
        milp::ORDER_SOLVES_DEFAULT,
    )
    .lower_bound_j;
    assert!(radar > isac && radar.is_finite(), "drl-sc hardware {radar} J against {isac} J");
    let number = |out: &str| -> f64 {
        let s = out.split("lower bound ").nth(1).and_then(|r| r.split(' ').next()).unwrap_or("nan");
        s.parse().unwrap_or(f64::NAN)
    };
    let (code, own, err) = common::run_dlrc(&["bound", "scenarios/quickstart.dlr"]);
    assert_eq!(code, 0, "{err}");
    let (code, sc, err) = common::run_dlrc(&["bound", "scenarios/quickstart.dlr", "--method", "drl-sc"]);
    assert_eq!(code, 0, "{err}");
    assert!((number(&own) - isac).abs() < 0.1 && (number(&sc) - radar).abs() < 0.1, "{own}\n{sc}");
    let (code, _, err) = common::run_dlrc(&["bound", "scenarios/quickstart.dlr", "--method", "nonesuch"]);
    assert_eq!(code, 2, "{err}");
}

/// A stop request (Ctrl-C in `dlrc solve`) ends the bound phase before the
/// next bound: none is computed once it is set.
#[test]
fn the_bound_phase_stops_when_asked() {
    let irs = compile("scenarios/quickstart.dlr", &["fleet.uavs=sweep [1, 2]"]);
    let sel = dlrc::runs::Selection::Several(vec!["greedy-offline".into(), "chain-offline".into()]);
    let g = dlrc::runs::grid(&irs, &sel, std::path::Path::new("unused")).unwrap();
    let (all, _) = dlrc::runs::bounds(&g.runs, &|| false);
    assert_eq!(all.len(), 2);
    let (none, _) = dlrc::runs::bounds(&g.runs, &|| true);
    assert!(none.is_empty());
}

/// The two holes an audit found in the bound's proof, each on a scenario
/// of its kind that `dlrc check` accepts (tests/bound/): a 1 kW device
/// heard 12 km away, past the planners' 10 km radius search (`far`), and
/// a device 70 m above the flight altitude with `nlos_attenuation 0`, not
/// heard overhead but from an annulus around it (`above`). The bound now
/// lies below every verified schedule of every method there, and the disks
/// the bound used before (the planners' radii) put it above one of them.
#[test]
fn the_bound_holds_where_the_disks_were_wrong() {
    for path in ["tests/bound/far.dlr", "tests/bound/above.dlr"] {
        let ir = &compile(path, &[])[0];
        let inst = Instance::from_ir(ir);
        let b = milp::bound(&inst, &EXACT, milp::ORDER_SOLVES_DEFAULT);
        let k = milp::joules_per_metre(&inst);
        let planners = dlrc::plan::Radii::of(&inst).into_vec();
        let floor = inst.uavs as f64 * dlrc::plan::dist(inst.start_m, inst.goal_m);
        let old = k * milp::solve(&milp::bound_model(&inst, &planners), &EXACT).bound_m.max(floor);
        let mut old_above_a_schedule = false;
        for m in ["greedy-offline", "greedy-online", "chain-offline", "milp", "ga"] {
            let o = dlrc::methods::solve(ir, m).unwrap();
            assert!(o.report.ok(), "{path} {m}: {:#?}", o.report.violations);
            let e = o.schedule.summary.total_energy_j;
            assert!(b.lower_bound_j <= e, "{path} {m}: bound {} above the verified {e}", b.lower_bound_j);
            old_above_a_schedule |= old > e;
        }
        assert!(old_above_a_schedule, "{path}: the planners' disks should have broken the bound ({old} J)");
    }
}

/// The MILP stops at a node limit, not a clock: the same scenario gives
/// byte-identical schedules with `--threads 1` and `--threads 2`, and while
/// other processes keep every core busy (the node limit binds here, so a
/// wall-clock stop would have cut the search at a load-dependent point).
/// The warm start solves smaller instances at the root, so this one is the
/// paper's: 30 MDs, one UAV.
#[test]
fn milp_schedules_do_not_depend_on_threads_or_load() {
    let base = std::env::temp_dir().join(format!("dlrc-milp-det-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    // One UAV, 30 MDs: 20 nodes end the search at a 32 % gap (18 s).
    let set = ["--set", "fleet.uavs=1", "--set", "solver.milp.nodes=20"];
    let run = |name: &str, threads: &str| -> Vec<u8> {
        let out = base.join(name);
        let o = out.to_string_lossy().to_string();
        let mut args = vec!["solve", "scenarios/paper/table3.dlr", "--methods", "milp", "--no-bound", "--out", &o];
        args.extend(set);
        args.extend(["--threads", threads]);
        let (code, stdout, err) = common::run_dlrc(&args);
        assert_eq!(code, 0, "{err}");
        assert!(stdout.contains("milp"), "{stdout}");
        let run = std::fs::read_to_string(out.join("table3/run.json")).expect("a run");
        assert!(run.contains("iteration_limit"), "the node limit should bind: {run}");
        std::fs::read(out.join("table3/schedule.json")).expect("a schedule")
    };
    let one = run("one", "1");
    let two = run("two", "2");
    assert_eq!(one, two, "--threads 1 and 2 differ");
    // Busy every core while solving again.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let hogs: Vec<_> = (0..std::thread::available_parallelism().map_or(2, |n| n.get()) + 1)
        .map(|_| {
            let stop = stop.clone();
            std::thread::spawn(move || {
                let mut x = 1u64;
                while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                    x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
                    std::hint::black_box(x);
                }
            })
        })
        .collect();
    let loaded = run("loaded", "2");
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    for h in hogs {
        let _ = h.join();
    }
    assert_eq!(one, loaded, "a loaded machine changed the schedule");
    let _ = std::fs::remove_dir_all(&base);
}

/// `milp` never ends above Greedy-offline and `milp-connected` never above
/// chain-offline, and `milp` never above GA or PSO (its incumbents by
/// default): each flies its MIP plan only when it beats the
/// heuristic's flight, and the heuristic's own flight otherwise.
#[test]
fn the_milps_never_end_above_their_heuristics() {
    for seed in [3, 4] {
        let instances = compile(
            "scenarios/paper/table3.dlr",
            &["devices.count=8", &format!("devices.count.seed={seed}"), "fleet.uavs=sweep [1, 2, 3]"],
        );
        for ir in &instances {
            let energy = |m: &str| {
                let o = dlrc::methods::solve(ir, m).unwrap();
                assert!(o.report.ok(), "{m}: {:#?}", o.report.violations);
                o.schedule.summary.total_energy_j
            };
            let m = dlrc::methods::solve(ir, "milp").unwrap();
            assert!(m.report.ok(), "milp: {:#?}", m.report.violations);
            let milp = m.schedule.summary.total_energy_j;
            // `incumbents searches` (the default): GA's and PSO's plans
            // are incumbents too, each flown exactly as its method flies it.
            for other in ["greedy-offline", "ga", "pso"] {
                let e = energy(other);
                assert!(milp <= e * (1.0 + 1e-12), "{}: milp {milp} above {other} {e}", ir.instance);
                let name = match other {
                    "greedy-offline" => "Greedy-offline's plan",
                    "ga" => "GA's plan",
                    _ => "PSO's plan",
                };
                if m.method.flew.as_deref() == Some(name) {
                    assert!(
                        (milp - e).abs() <= 1e-9 * e,
                        "{}: milp flew {name} at {milp} J, {other} {e} J",
                        ir.instance
                    );
                }
            }
            let (connected, chain) = (energy("milp-connected"), energy("chain-offline"));
            assert!(
                connected <= chain * (1.0 + 1e-12),
                "{}: milp-connected {connected} above chain-offline {chain}",
                ir.instance
            );
        }
    }
}

/// `milp` runs GA and PSO for its incumbents, so their options are part of
/// a milp run's fingerprint (a finished milp run is never kept after a
/// change to them), and of no other method's.
#[test]
fn a_milp_run_is_keyed_by_the_searches_it_runs() {
    let base = &compile("scenarios/paper/table3.dlr", &["fleet.uavs=2"])[0];
    let changed = &compile("scenarios/paper/table3.dlr", &["fleet.uavs=2", "solver.ga.generations=5"])[0];
    assert_ne!(base.run_fingerprint("milp"), changed.run_fingerprint("milp"));
    for other in ["milp-connected", "chain-offline", "greedy-offline", "pso"] {
        assert_eq!(base.run_fingerprint(other), changed.run_fingerprint(other), "{other}");
    }
    assert_ne!(base.run_fingerprint("ga"), changed.run_fingerprint("ga"));
}

/// A bound is keyed on the MILP options the bound model reads: a plan
/// option (candidates, incumbents) leaves it, a solver setting (nodes)
/// changes it.
#[test]
fn a_bound_is_keyed_by_the_options_it_reads() {
    let key = |sets: &[&str]| {
        let mut all = vec!["fleet.uavs=2"];
        all.extend_from_slice(sets);
        compile("scenarios/paper/table3.dlr", &all)[0].bound_fingerprint()
    };
    let base = key(&[]);
    assert_eq!(base, key(&["solver.milp.candidates=4", "solver.milp.incumbents=greedy", "solver.ga.generations=5"]));
    assert_ne!(base, key(&["solver.milp.nodes=100"]));
    assert_ne!(base, key(&["fleet.uavs=3"]));
}
