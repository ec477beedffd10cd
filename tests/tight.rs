//! The tight corpus (issue "Feasible whenever a schedule exists"): shipped
//! and varied scenarios flown with a loose horizon, then cut to the flown
//! schedule's own arrival in whole slots. The cut schedule is the oracle:
//! the verifier accepts it against the cut instance, so a complete schedule
//! exists, and every offline planner must then fly one too.
//!
//! Beside the cut horizons the corpus holds near-threshold uplinks (every
//! device's best SNR within 0.05 dB of the threshold, so its disk is a few
//! metres wide) and the two missions of the issue (`tests/tight/*.dlr`).
//! `check` must warn wherever `bound` proves that no schedule exists, and
//! E0407 and W0006 quote the same least horizon.
#![allow(clippy::disallowed_methods, clippy::disallowed_macros)]

mod common;

use common::{DirLoader, manifest_dir};
use dlrc::Override;
use dlrc::ir::ScenarioIr;
use dlrc::model::Instance;
use dlrc::schedule::{InstanceData, Schedule};

fn compile(path: &str, sets: &[String]) -> Vec<ScenarioIr> {
    let loader = DirLoader { root: manifest_dir().to_path_buf() };
    let o: Vec<Override> = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
    let out = dlrc::compile(path, &loader, &o);
    assert!(!out.has_errors(), "{path} {sets:?}: {:?}", out.diagnostics);
    out.instances
}

/// `ir` with its horizon and mission budget set to `slots` whole slots.
fn with_slots(ir: &ScenarioIr, slots: usize) -> ScenarioIr {
    let mut t = ir.clone();
    let o = &mut t.objective;
    o.slots = slots as u32;
    o.horizon_s = slots as f64 * o.slot_s;
    o.mission_budget_s = o.horizon_s;
    t
}

/// The schedule `s` cut to its first `slots` slots, stated on `tight`.
fn cut(s: &Schedule, tight: &ScenarioIr, method: &str) -> Schedule {
    let mut c = s.clone();
    for u in &mut c.uavs {
        u.slots.retain(|r| r.t < tight.objective.slots as usize);
    }
    for l in &mut c.links {
        l.slots.retain(|r| r.t < tight.objective.slots as usize);
    }
    let flown = dlrc::catalogue::method(method).unwrap().flown(tight);
    c.instance = InstanceData::from_instance(&Instance::from_ir(&flown));
    c
}

/// One case: a scenario, and the method whose loose flight is its oracle.
struct Case {
    name: String,
    ir: ScenarioIr,
    oracle: &'static str,
}

/// The corpus: shipped scenarios varied in fleet, device count and layout,
/// each with a loose horizon (the oracle flies it first).
fn corpus() -> Vec<Case> {
    let mut out = Vec::new();
    let mut add = |path: &str, sets: Vec<String>, oracle: &'static str| {
        for ir in compile(path, &sets) {
            let name = format!("{path} {} [{}] by {oracle}", sets.join(" "), ir.instance);
            out.push(Case { name, ir, oracle });
        }
    };
    for (k, seed) in [5u64, 11, 23, 42].into_iter().enumerate() {
        for uavs in 1..=3u32 {
            let count = [5, 8, 12, 6][k];
            let oracle = if (k + uavs as usize).is_multiple_of(2) { "greedy-offline" } else { "chain-offline" };
            add(
                "scenarios/quickstart.dlr",
                vec![format!("devices.count={count} near lines within 80 m seed {seed}"), format!("fleet.uavs={uavs}")],
                oracle,
            );
        }
    }
    for seed in [7u64, 8, 9] {
        for (uavs, count) in [(1u32, 12u32), (2, 12), (3, 12), (4, 20), (5, 30)] {
            let oracle = if (seed as u32 + uavs).is_multiple_of(2) { "greedy-offline" } else { "chain-offline" };
            add(
                "scenarios/paper/table3.dlr",
                vec![
                    format!("devices.count={count} near lines within 200 m seed {seed}"),
                    format!("fleet.uavs={uavs}"),
                ],
                oracle,
            );
        }
    }
    // Fig. 3's device counts.
    add("scenarios/paper/fig3-devices.dlr", vec![], "greedy-offline");
    // Near-threshold uplinks: the threshold 0.03 dB below the least best
    // SNR, so that one device is collectable only within metres.
    for (seed, uavs) in [(5u64, 1u32), (11, 2), (23, 2), (42, 3), (7, 1), (9, 2)] {
        let sets = vec![format!("devices.count=6 near lines within 80 m seed {seed}"), format!("fleet.uavs={uavs}")];
        for mut ir in compile("scenarios/quickstart.dlr", &sets) {
            let db = least_best_snr_db(&Instance::from_ir(&ir)) - 0.03;
            ir.devices.sinr_threshold = libm::pow(10.0, db / 10.0);
            let oracle = if uavs == 2 { "chain-offline" } else { "greedy-offline" };
            out.push(Case { name: format!("quickstart {} at {db:.3} dB by {oracle}", sets.join(" ")), ir, oracle });
        }
    }
    // The issue's two missions, with a loose horizon.
    for f in ["tests/tight/diag.dlr", "tests/tight/corner.dlr"] {
        for ir in compile(f, &[]) {
            out.push(Case { name: format!("{f} loose"), ir: with_slots(&ir, 200), oracle: "greedy-offline" });
        }
    }
    out
}

/// Every device's best SNR (right above it) in dB, the least of them.
fn least_best_snr_db(inst: &Instance) -> f64 {
    let best = |i: usize| {
        let d = &inst.devices[i];
        let p = d.position_m;
        d.tx_power_w * inst.uplink.gain([p[0], p[1], inst.altitude_m], p) / inst.md_noise_w
    };
    (0..inst.devices.len()).map(|i| 10.0 * libm::log10(best(i))).fold(f64::INFINITY, f64::min)
}

/// Flies `method` on `ir`; the schedule, whether it verified, and the
/// devices collected.
fn fly(ir: &ScenarioIr, method: &str) -> (Schedule, bool, usize, usize) {
    let o = dlrc::methods::solve(ir, method).unwrap();
    let s = o.schedule;
    let (got, all) = (s.summary.devices_collected, s.summary.devices_total);
    (s, o.report.ok(), got, all)
}

/// The cut horizon of `case`: the oracle's loose flight, its arrival in
/// whole slots, and the cut schedule verified against the cut instance.
fn tighten(case: &Case) -> Option<ScenarioIr> {
    let (s, ok, got, all) = fly(&case.ir, case.oracle);
    if !ok || got < all {
        // The loose flight is no oracle; nothing to cut.
        eprintln!("{}: the loose flight collects {got}/{all} (ok {ok}): not in the corpus", case.name);
        return None;
    }
    let arrival = s.uavs.iter().filter_map(|u| u.arrival_slot).max().unwrap();
    let tight = with_slots(&case.ir, arrival);
    let c = cut(&s, &tight, case.oracle);
    let r = dlrc::verify::verify_unstamped(&c, Some(&c.instance.clone()));
    assert!(r.ok(), "{}: the cut oracle does not verify: {:#?}", case.name, r.violations);
    assert_eq!(r.devices_collected, all, "{}", case.name);
    Some(tight)
}

/// Flies `methods(case)` on every tight case; the failures, one line each.
fn run_corpus(methods: impl Fn(&Case, usize) -> Vec<&'static str>) -> (usize, Vec<String>) {
    let cases = corpus();
    let mut tested = 0;
    let mut failures = Vec::new();
    for case in &cases {
        let Some(tight) = tighten(case) else { continue };
        tested += 1;
        let n = Instance::from_ir(&tight).devices.len();
        for m in methods(case, n) {
            let t0 = std::time::Instant::now();
            let (_, ok, got, all) = fly(&tight, m);
            eprintln!(
                "{} at {} s: {m} {got}/{all}, verified {ok}, {:.1} s",
                case.name,
                tight.objective.slots,
                t0.elapsed().as_secs_f64()
            );
            if !ok || got < all {
                failures.push(format!(
                    "{} at {} slots: {m} collects {got}/{all}, verified {ok}",
                    case.name, tight.objective.slots
                ));
            }
        }
    }
    assert!(tested >= 40, "only {tested} of {} cases have an oracle", cases.len());
    (tested, failures)
}

/// Greedy-offline and chain-offline on every case (a disconnected oracle
/// proves only that a disconnected schedule exists, yet chain-offline
/// completes those too), and milp on the small quickstart cases (about a
/// second each; the ignored test below flies it on every case).
#[test]
fn every_offline_planner_completes_every_tight_case() {
    let (_, failures) = run_corpus(|case, n| {
        let small = n <= 12 && case.name.contains("quickstart");
        if small { vec!["greedy-offline", "chain-offline", "milp"] } else { vec!["greedy-offline", "chain-offline"] }
    });
    assert!(failures.is_empty(), "{} failures:\n{}", failures.len(), failures.join("\n"));
}

/// milp on every case too (355 s on 2 cores beside a regeneration,
/// 2026-12-25: 2 to 3 s a quickstart case, up to 43 s at Fig. 3's 50 MDs):
/// `cargo test --release --test tight -- --ignored --nocapture`.
#[test]
#[ignore]
fn milp_completes_every_tight_case() {
    let (_, failures) = run_corpus(|_, _| vec!["milp"]);
    assert!(failures.is_empty(), "{} failures:\n{}", failures.len(), failures.join("\n"));
}

#[test]
fn the_issues_missions_complete_at_their_tight_horizons() {
    for f in ["tests/tight/diag.dlr", "tests/tight/corner.dlr"] {
        let ir = &compile(f, &[])[0];
        for m in ["greedy-offline", "chain-offline", "milp"] {
            let (_, ok, got, all) = fly(ir, m);
            assert!(ok && got == all, "{f}: {m} collects {got}/{all}, verified {ok}");
        }
    }
}

/// The least horizon a finding's help quotes (`allow at least N s`).
fn quoted_least(help: &str) -> Option<f64> {
    let rest = help.split("allow at least ").nth(1)?;
    rest.split(' ').next()?.parse().ok()
}

#[test]
fn check_warns_wherever_the_bound_proves_no_schedule_exists() {
    let mut irs: Vec<(String, ScenarioIr)> = Vec::new();
    for (f, range) in [("tests/tight/diag.dlr", 60..=75), ("tests/tight/corner.dlr", 60..=96)] {
        let ir = &compile(f, &[])[0];
        for slots in range {
            irs.push((format!("{f} at {slots} s"), with_slots(ir, slots)));
        }
    }
    for sets in [vec![], vec!["devices.sinr=>= 61 dB".to_string()], vec!["devices.height=100 m to 120 m".to_string()]] {
        for ir in compile("scenarios/quickstart.dlr", &sets) {
            irs.push((format!("quickstart {sets:?}"), ir));
        }
    }
    let (mut infeasible, mut exact) = (0, 0);
    for (name, ir) in &irs {
        let inst = Instance::from_ir(ir);
        let b = dlrc::runs::bound(ir).unwrap();
        let found = dlrc::precheck::check(&inst);
        if b.status.starts_with("infeasible") {
            infeasible += 1;
            assert!(!found.is_empty(), "{name}: the bound says {} and check says nothing", b.status);
        }
        if b.status == "exact" {
            exact += 1;
            // Exact only where every device is collectable in time.
            assert!(
                found.is_empty(),
                "{name}: an exact bound beside {:?}",
                found.iter().map(|f| &f.message).collect::<Vec<_>>()
            );
        }
        // Every finding that quotes the least horizon quotes the same one.
        let quoted: Vec<f64> = found.iter().filter_map(|f| quoted_least(&f.help)).collect();
        assert!(quoted.windows(2).all(|w| w[0] == w[1]), "{name}: {quoted:?}");
    }
    assert!(infeasible >= 10 && exact >= 5, "{infeasible} infeasible, {exact} exact");
}

/// `s` with UAV 1's rows moved `t * drift` metres along x in slot `t`, so
/// that each row starts `drift` from where the last move ended, and stated
/// on `ir`.
fn drifted(s: &Schedule, ir: &ScenarioIr, drift: f64) -> Schedule {
    let mut d = s.clone();
    d.instance = InstanceData::from_instance(&Instance::from_ir(ir));
    for r in &mut d.uavs[0].slots {
        r.position_m[0] += r.t as f64 * drift;
    }
    d
}

#[test]
fn a_schedule_drifting_by_the_tolerance_verifies_at_or_above_its_bound() {
    let ir = &compile("tests/tight/drift.dlr", &[])[0];
    let (s, ok, got, _) = fly(ir, "greedy-offline");
    let rows = s.uavs[0].slots.len();
    assert!(ok && got == 1 && rows == 50, "the straight flight: {rows} slots, {got} collected, verified {ok}");
    assert!(s.uavs[0].slots.iter().all(|r| r.speed_m_s == ir.fleet.speed_m_s && r.heading_rad == 0.0));
    let step = dlrc::verify::STEP_TOL_M;
    // Drifting forward by just under the tolerance each slot, the flight
    // reaches a goal that lies (rows - 1) drifts beyond 50 steps, in the
    // same 50 slots: the verifier accepts it against that goal.
    let drift = 0.99 * step;
    let mut far = ir.clone();
    far.fleet.goal_m[0] += (rows - 1) as f64 * drift;
    let d = drifted(&s, &far, drift);
    let r = dlrc::verify::verify_unstamped(&d, Some(&d.instance.clone()));
    assert!(r.ok(), "{:#?}", r.violations);
    // And the proven bound of that goal lies at or below its energy.
    let b = dlrc::runs::bound(&far).unwrap();
    assert!(
        b.value_j.is_finite() && b.value_j <= r.recomputed_energy_j,
        "{} J above {} J",
        b.value_j,
        r.recomputed_energy_j
    );
    // Twice the tolerance is a step the verifier rejects, as is the
    // 3e-5 m a slot an earlier verifier allowed.
    for drift in [2.0 * step, 3e-5] {
        let d = drifted(&s, ir, drift);
        let r = dlrc::verify::verify_unstamped(&d, Some(&d.instance.clone()));
        assert!(!r.ok(), "a drift of {drift} m a slot verifies");
    }
}

/// Where no complete schedule exists, every offline planner still
/// collects what can be collected and names the cause: at 12.5 dB four of
/// these five MDs are heard from nowhere and the fifth only within 8.6 m,
/// less than a step (a planner once gave that one up too, its stuck count
/// carried over from the four before it).
#[test]
fn without_a_complete_schedule_the_planners_collect_what_can_be() {
    let sets: Vec<String> =
        ["devices.count=5", "fleet.uavs=2", "devices.sinr=>= 12.5 dB"].iter().map(|s| s.to_string()).collect();
    let ir = &compile("scenarios/paper/table3.dlr", &sets)[0];
    for m in ["greedy-offline", "chain-offline", "milp"] {
        let o = dlrc::methods::solve(ir, m).unwrap();
        let s = &o.schedule.summary;
        assert_eq!((s.devices_collected, s.devices_total), (1, 5), "{m}");
        assert!(o.method.causes.iter().any(|c| c.contains("MDs 2, 3, 4, 5")), "{m}: {:?}", o.method.causes);
        // Every UAV lands: the only violations are the missed MDs.
        assert!(
            o.report.violations.iter().all(|v| v.message.contains("never collected")),
            "{m}: {:#?}",
            o.report.violations
        );
    }
}
