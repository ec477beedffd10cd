//! Re-flying a tour (`plan::refly`, `solver mappo { refly flown }`): the
//! learned tour (each UAV's devices in the order it collected them) flown
//! as the planners fly a plan.
#![allow(clippy::disallowed_methods)]

mod common;

use common::{flown, paper};
use dlrc::model::Instance;
use dlrc::sim::Sim;

/// Chain-offline's own schedule re-flown: its tour is its plan's order, and
/// the re-flight tries the same passings and hold rules under the same
/// leash, so it flies no more than chain-offline did, with every device
/// and every landing.
#[test]
fn chain_offlines_tour_reflies_to_its_own_energy() {
    for uavs in [1, 2, 3] {
        let ir = paper(uavs);
        let inst = Instance::from_ir(&ir);
        let (actions, energy, _) = flown(&ir, &inst, "chain-offline");
        let routes = dlrc::plan::refly::routes_of(actions.iter().map(Vec::as_slice), inst.uavs, inst.devices.len());
        assert_eq!(routes.iter().map(Vec::len).sum::<usize>(), inst.devices.len(), "M = {uavs}: every device once");
        let mut lower = dlrc::methods::lower_layer(&ir);
        let reach = dlrc::plan::links::los_reach(&Sim::new(&inst), lower.as_mut()).unwrap();
        let leash = (uavs > 1).then_some(0.9 * reach);
        let radius = dlrc::plan::Radii::of(&inst);
        let (_, c, _) = dlrc::plan::refly::refly(&inst, lower.as_mut(), &radius, leash, &actions, false);
        assert_eq!((c.score.missed, c.score.broken), (0, 0), "M = {uavs}");
        assert!(
            c.score.energy_j <= energy + 1e-6,
            "M = {uavs}: re-flown {} J, chain-offline {energy} J",
            c.score.energy_j
        );
    }
}

/// `polish`: a tour flown in a poor order (chain-offline's routes with
/// each route's halves swapped) re-flies, with each UAV's order improved
/// by 2-opt, to less energy than the poor order and to no worse a score,
/// every UAV keeping its devices.
#[test]
fn a_polished_tour_keeps_its_devices_and_flies_better() {
    for uavs in [1, 2] {
        let ir = paper(uavs);
        let inst = Instance::from_ir(&ir);
        let (actions, _, _) = flown(&ir, &inst, "chain-offline");
        let routes = dlrc::plan::refly::routes_of(actions.iter().map(Vec::as_slice), inst.uavs, inst.devices.len());
        // The same devices per UAV, each route's second half flown first.
        let poor: Vec<Vec<usize>> = routes
            .iter()
            .map(|r| {
                let mut r = r.clone();
                let half = r.len() / 2;
                r.rotate_left(half);
                r
            })
            .collect();
        let plan: Vec<Vec<dlrc::sim::Action>> = poor
            .iter()
            .enumerate()
            .flat_map(|(u, r)| {
                r.iter().map(move |&d| {
                    let mut slot = vec![dlrc::sim::Action::HOVER; uavs];
                    slot[u].device = Some(d as u32);
                    slot
                })
            })
            .collect();
        let mut lower = dlrc::methods::lower_layer(&ir);
        let reach = dlrc::plan::links::los_reach(&Sim::new(&inst), lower.as_mut()).unwrap();
        let leash = (uavs > 1).then_some(0.9 * reach);
        let radius = dlrc::plan::Radii::of(&inst);
        let (r0, c0, p0) = dlrc::plan::refly::refly(&inst, lower.as_mut(), &radius, leash, &plan, false);
        assert_eq!((r0, p0), (poor.clone(), false), "M = {uavs}: without polish the learned order is flown");
        let (r1, c1, p1) = dlrc::plan::refly::refly(&inst, lower.as_mut(), &radius, leash, &plan, true);
        assert!(p1, "M = {uavs}: 2-opt's order flies better than the poor one");
        for (a, b) in r1.iter().zip(&poor) {
            let (mut a, mut b) = (a.clone(), b.clone());
            a.sort_unstable();
            b.sort_unstable();
            assert_eq!(a, b, "M = {uavs}: a UAV kept its devices");
        }
        assert!(!c0.score.beats(&c1.score), "M = {uavs}");
        assert!(
            c1.score.energy_j < 0.97 * c0.score.energy_j,
            "M = {uavs}: polished {} J, poor order {} J",
            c1.score.energy_j,
            c0.score.energy_j
        );
    }
}

/// `polish scored` (every episode scored by its polished tour) and
/// `polish off` (the learned order flown as learned) verify as the
/// default (`polish flown`) does.
#[test]
fn every_polish_verifies() {
    learned_and_reflown(&["solver.mappo.polish=scored"]);
    learned_and_reflown(&["solver.mappo.polish=off"]);
}

/// With `refly flown` (the episodes scored by their MDP flight) the
/// learner records both flights of the run flown and flies the better; the
/// schedule verifies, and the comparison's baseline is the initial policy
/// flown by the same rule.
#[test]
fn a_learned_tour_reflown_verifies() {
    learned_and_reflown(&["solver.mappo.refly=flown"]);
}

/// Trained on the re-flown tours (`refly scored`, with `advantage rank`)
/// the same holds: the flight flown is the best of the recorded ones.
#[test]
fn a_tour_trained_on_its_reflight_verifies() {
    learned_and_reflown(&["solver.mappo.refly=scored", "solver.mappo.advantage=rank"]);
}

fn learned_and_reflown(options: &[&str]) {
    let src = "import \"std/paper/xie2026\"\nscenario paper extends xie2026.baseline { fleet { uavs 2 } }\n";
    let mut all = vec!["solver.mappo.episodes=64", "solver.mappo.hidden=64"];
    all.extend_from_slice(options);
    let sets: Vec<dlrc::Override> = all.iter().map(|s| dlrc::Override::parse(s).unwrap()).collect();
    let out = dlrc::compile_source("paper.dlr", src, &dlrc::source::MemoryLoader::default(), &sets);
    assert!(!out.has_errors(), "{:?}", out.diagnostics);
    let o = dlrc::methods::solve(&out.instances[0], "mappo").unwrap();
    assert!(o.report.ok(), "{:#?}", o.report.violations);
    let l = o.method.learning.expect("a learning record");
    let r = l.refly.expect("the re-flight's record");
    let flown = o.schedule.summary.total_energy_j;
    let expect = match (r.from_initial, r.flown) {
        (true, _) => r.initial_energy_j.unwrap(),
        (false, true) => r.reflown_energy_j,
        (false, false) => r.mdp_energy_j,
    };
    assert!((flown - expect).abs() < 1e-6, "flew {flown} J, recorded {expect} J");
    assert!(flown <= r.mdp_energy_j + 1e-6 && flown <= r.reflown_energy_j + 1e-6);
    let base = r.initial_energy_j.expect("the initial policy re-flown");
    assert!(base <= l.initial_energy_j + 1e-6 && l.initial_flown_j() == base);
}
