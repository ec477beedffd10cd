//! Re-flying a tour (`plan::refly`, `solver mappo { refly tour }`): the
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
        let (_, c) = dlrc::plan::refly::refly(&inst, lower.as_mut(), &radius, leash, &actions);
        assert_eq!((c.score.missed, c.score.broken), (0, 0), "M = {uavs}");
        assert!(
            c.score.energy_j <= energy + 1e-6,
            "M = {uavs}: re-flown {} J, chain-offline {energy} J",
            c.score.energy_j
        );
    }
}

/// With `refly tour` the learner records both flights and flies the
/// better; the schedule verifies, and the comparison's baseline is the
/// initial policy flown by the same rule.
#[test]
fn a_learned_tour_reflown_verifies() {
    learned_and_reflown(&["solver.mappo.refly=tour"]);
}

/// Trained on the re-flown tours (`score reflown`, with `advantage rank`)
/// the same holds: the flight flown is the best of the recorded ones.
#[test]
fn a_tour_trained_on_its_reflight_verifies() {
    learned_and_reflown(&["solver.mappo.score=reflown", "solver.mappo.advantage=rank"]);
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
