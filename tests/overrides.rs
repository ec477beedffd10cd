//! `--set` changes exactly what it names: the other modifiers of the
//! statement (and so the derived seeds) stay, and compound statements
//! (`along`, `gain`, `within`) can be overridden whole or by modifier.
#![allow(clippy::disallowed_methods)]

mod common;

use common::{DirLoader, manifest_dir};
use dlrc::Override;
use dlrc::ir::{Placement, ScenarioIr, Towers};

fn compile(sets: &[&str]) -> Result<ScenarioIr, String> {
    let loader = DirLoader { root: manifest_dir().to_path_buf() };
    let o: Vec<Override> = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
    let out = dlrc::compile("scenarios/paper/table3.dlr", &loader, &o);
    if out.has_errors() {
        return Err(format!("{:?}", out.diagnostics));
    }
    Ok(out.instances[0].clone())
}

fn near_lines(ir: &ScenarioIr) -> (u32, f64, u64) {
    match &ir.devices.placement {
        Placement::NearLines { count, within_m, seed, .. } => (*count, *within_m, *seed),
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_count_override_keeps_within_and_the_seed() {
    let base = near_lines(&compile(&[]).unwrap());
    let (count, within, seed) = near_lines(&compile(&["devices.count=40"]).unwrap());
    assert_eq!((count, within, seed), (40, base.1, base.2));
}

#[test]
fn modifiers_can_be_overridden_alone_or_by_path() {
    let base = near_lines(&compile(&[]).unwrap());
    for set in ["devices.count=within 200 m", "devices.count.within=200 m"] {
        let got = near_lines(&compile(&[set]).unwrap());
        assert_eq!(got, (base.0, 200.0, base.2), "{set}");
    }
    let got = near_lines(&compile(&["devices.count=35 seed 9"]).unwrap());
    assert_eq!(got, (35, base.1, 9));
}

#[test]
fn compound_statements_can_be_overridden() {
    let ir = compile(&["isac.sense=[0 deg] gain >= -3 dBW"]).unwrap();
    assert_eq!(ir.isac.sense_angles_rad, vec![0.0]);
    assert!((ir.isac.beampattern_threshold_w - libm::pow(10.0, -0.3)).abs() < 1e-12);
    let ir = compile(&["objective.within=400 s"]).unwrap();
    assert_eq!(ir.objective.mission_budget_s, 400.0);
    let ir = compile(&["corridor.towers=12 along [(250 m, 2250 m), (2250 m, 250 m)] jitter 5 m"]).unwrap();
    match ir.corridor.towers {
        Towers::Along { count, jitter_m, .. } => assert_eq!((count, jitter_m), (12, 5.0)),
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_bad_override_says_why() {
    let e = compile(&["devices.count.within=200 m seed 3"]).unwrap_err();
    assert!(e.contains("give just its value"), "{e}");
}

#[test]
fn seeds_are_exact_integers() {
    let a = compile(&["seed=9007199254740993"]).unwrap();
    let b = compile(&["seed=9007199254740992"]).unwrap();
    assert_eq!(a.seed, 9_007_199_254_740_993);
    assert_ne!(a.seed, b.seed);
    let max = compile(&["seed=18446744073709551615"]).unwrap();
    assert_eq!(max.seed, u64::MAX);
    assert!(compile(&["seed=18446744073709551616"]).is_err());
}

/// Signs bind first, then `*` and `/`, then `+` and `-`, each level from
/// the left; a parenthesis groups. The grammar reads operands and operators
/// flat, so the precedence lives in the syntax tree.
#[test]
fn arithmetic_follows_the_usual_precedence() {
    let loader = common::DirLoader { root: common::manifest_dir().to_path_buf() };
    for (expr, want) in [
        ("(10 - 2 * 3 + 8 / 2 * 2) * 20 s", 240.0),
        ("300 s - 80 s - 20 s", 200.0),
        ("-2 * -3 * 10 s + 100 s", 160.0),
        ("(250 - --50) * 1 s", 200.0),
        ("1800 s / 2 / 3", 300.0),
        ("900 s / (2 * 3) * 2 + 1 s", 301.0),
    ] {
        let base = std::fs::read_to_string(common::manifest_dir().join("scenarios/quickstart.dlr")).unwrap();
        let text = base.replace("horizon   200 s", &format!("horizon   {expr}"));
        let name = common::manifest_dir().join("scenarios/precedence.dlr");
        let out = dlrc::compile_source(name.to_str().unwrap(), &text, &loader, &[]);
        assert!(out.diagnostics.iter().all(|d| !d.is_error()), "{expr}: {:?}", out.diagnostics);
        assert_eq!(out.instances[0].objective.horizon_s, want, "{expr}");
    }
}

/// A child scenario may replace its parent's form of a section: explicit
/// `positions` where the parent generated `count` devices (its `height`
/// dropped with it), and `count` where the parent listed positions; the
/// child solves, and `--set` does the same.
#[test]
fn a_child_replaces_an_inherited_count_with_positions_and_back() {
    use dlrc::source::MemoryLoader;
    let src = "import \"std/paper/xie2026\"\n\
               scenario child extends xie2026.baseline {\n  \
                 fleet { uavs 2 }\n  \
                 devices { positions [(500 m, 600 m, 0 m), (1500 m, 1800 m, 10 m)] }\n\
               }\n\
               scenario grandchild extends child {\n  \
                 devices { count 4 near lines within 50 m seed 3 }\n\
               }\n";
    let out = dlrc::compile_source("child.dlr", src, &MemoryLoader::default(), &[]);
    assert!(!out.has_errors(), "{:?}", out.diagnostics);
    let child = out.instances.iter().find(|i| i.scenario == "child").unwrap();
    match &child.devices.placement {
        Placement::Explicit { positions_m } => assert_eq!(positions_m.len(), 2),
        other => panic!("{other:?}"),
    }
    let o = dlrc::methods::solve(child, "greedy-offline").unwrap();
    assert!(o.report.ok() && o.schedule.summary.devices_collected == 2, "{:?}", o.schedule.summary);
    let grandchild = out.instances.iter().find(|i| i.scenario == "grandchild").unwrap();
    assert_eq!(near_lines(grandchild).0, 4);
    // The same by `--set`, both ways.
    let ir = compile(&["devices.positions=[(100 m, 200 m, 0 m)]"]).unwrap();
    assert!(matches!(&ir.devices.placement, Placement::Explicit { positions_m } if positions_m.len() == 1));
    // Both forms in one block stay an error, located in the user's file.
    let both = "import \"std/paper/xie2026\"\n\
                scenario both extends xie2026.baseline {\n  \
                  devices {\n    count 3\n    positions [(1 m, 1 m, 0 m)]\n  }\n\
                }\n";
    let out = dlrc::compile_source("both.dlr", both, &MemoryLoader::default(), &[]);
    assert!(out.has_errors());
    let text = dlrc::diag::render(&out.db, &out.diagnostics, false);
    assert!(text.contains("not both") && !text.contains("std/paper"), "{text}");
}
