//! Options that all do something: an option the catalogue calls inactive
//! under a learner's other options (`catalogue::OptSpec::active_when`) is
//! an error at `check` (E0409) naming what would make it read, is no part
//! of the run key, and changes nothing: two trainings with every inactive
//! option changed give the same run key, checkpoint key and policy, bit
//! for bit, where changing one active option changes the policy.

mod common;

use common::{DirLoader, manifest_dir, run_dlrc};
use dlrc::catalogue::{MethodSpec, OptDefault, OptKind, Options, method};
use dlrc::ir::{OptionValue, ScenarioIr};
use dlrc::methods::mappo::session::Session;
use std::collections::BTreeMap;
use std::ops::ControlFlow;

fn quickstart(sets: &[String]) -> ScenarioIr {
    let loader = DirLoader { root: manifest_dir().to_path_buf() };
    let sets: Vec<dlrc::Override> = sets.iter().map(|s| dlrc::Override::parse(s).unwrap()).collect();
    let out = dlrc::compile("scenarios/quickstart.dlr", &loader, &sets);
    assert!(!out.has_errors(), "{:?}", out.diagnostics);
    out.instances[0].clone()
}

/// A value of option `name` other than `now`, within its range.
fn another(spec: &MethodSpec, name: &str, now: &OptionValue) -> Option<OptionValue> {
    let o = spec.options.iter().find(|o| o.name == name)?;
    Some(match o.kind {
        OptKind::Int { min, max } => {
            let x = now.as_f64() as i64;
            OptionValue::Int(if x < max { x + 1 } else { min })
        }
        OptKind::Float { min, max } | OptKind::Quantity { min, max, .. } => {
            let x = now.as_f64();
            OptionValue::Float(if x + (max - min) / 7.0 <= max { x + (max - min) / 7.0 } else { min })
        }
        OptKind::Symbol(allowed) => {
            let other = allowed.iter().find(|a| **a != now.as_str())?;
            OptionValue::Text(other.to_string())
        }
        OptKind::Text => return None,
    })
    .filter(|_| !matches!(o.default, OptDefault::Symbol("")))
}

/// The learner's policy bytes after `episodes` of training on `ir` with
/// the options `values`.
fn policy(ir: &ScenarioIr, m: &str, values: &BTreeMap<String, OptionValue>, episodes: u64) -> Vec<u8> {
    let spec = method(m).unwrap();
    let flown = spec.flown(ir);
    let inst = dlrc::model::Instance::from_ir(&flown);
    let o = Options { spec, values: Some(values) };
    let mut s = Session::new(&inst, &o, &ir.solver.lower, "k".into(), 0).unwrap();
    s.train_to(episodes, |_, _| ControlFlow::Continue(()));
    s.save("").unwrap().0
}

/// Under each of several configurations, every option the catalogue calls
/// inactive is changed at once: the run key, the checkpoint key and the
/// trained policy stay the same. Changing `entropy` (always read) does
/// change the policy: the comparison can fail.
#[test]
fn inactive_options_change_neither_the_keys_nor_the_policy() {
    let bases: &[&[&str]] = &[
        &[],
        &["advantage=gae"],
        &["advantage=gae", "refly=off", "headings=compass", "budget_mask=off"],
        &["refly=flown", "headings=targets", "backend=faer"],
    ];
    for m in ["mappo", "drl-sc"] {
        let spec = method(m).unwrap();
        for base in bases {
            let mut sets: Vec<String> = ["episodes=16", "envs=4", "hidden=16", "minibatch=64"]
                .iter()
                .chain(base.iter())
                .map(|x| format!("solver.{m}.{x}"))
                .collect();
            sets.push("fleet.uavs=2".into());
            let ir = quickstart(&sets);
            let values = ir.solver.options[m].clone();
            let inactive: Vec<&str> =
                spec.options.iter().map(|o| o.name).filter(|n| !spec.reads(n, Some(&values))).collect();
            assert!(!inactive.is_empty(), "{m} {base:?}: no option is inactive here");
            let mut changed = ir.clone();
            let opts = changed.solver.options.get_mut(m).unwrap();
            for n in &inactive {
                if let Some(v) = another(spec, n, &values[*n]) {
                    opts.insert(n.to_string(), v);
                }
            }
            assert_ne!(changed, ir, "{m} {base:?}");
            assert_eq!(ir.run_fingerprint(m), changed.run_fingerprint(m), "{m} {base:?}: {inactive:?}");
            let key = dlrc::methods::mappo::checkpoint::learn_key;
            assert_eq!(key(&ir, m), key(&changed, m), "{m} {base:?}");
            let a = policy(&ir, m, &values, 16);
            let b = policy(&changed, m, &changed.solver.options[m], 16);
            assert!(a == b, "{m} {base:?}: changing {inactive:?} changed the policy");
        }
        // The control: an active option moves the policy.
        let ir = quickstart(&[format!("solver.{m}.hidden=16"), "fleet.uavs=2".into()]);
        let mut values = ir.solver.options[m].clone();
        let a = policy(&ir, m, &values, 16);
        values.insert("entropy".into(), OptionValue::Float(0.5));
        assert!(a != policy(&ir, m, &values, 16), "{m}: `entropy` changed nothing: the comparison cannot fail");
    }
}

/// Setting an inactive option is an error at `check` that names what
/// would make it read; setting that too is accepted.
#[test]
fn an_inactive_option_is_an_error_that_names_what_activates_it() {
    let check = |sets: &[&str]| {
        let mut args = vec!["check", "scenarios/quickstart.dlr"];
        for s in sets {
            args.extend(["--set", s]);
        }
        run_dlrc(&args)
    };
    let (code, _, err) = check(&["solver.mappo.discount=0.5"]);
    assert_eq!(code, 1, "an invalid scenario: {err}");
    assert!(err.contains("E0409") && err.contains("`advantage gae`") && err.contains("`advantage rank`"), "{err}");
    assert!(err.contains("--set solver.mappo.discount"), "the diagnostic points at the override: {err}");
    let (code, _, err) = check(&["solver.mappo.discount=0.5", "solver.mappo.advantage=gae"]);
    assert_eq!(code, 0, "{err}");
    for (sets, needs) in [
        (&["solver.mappo.elite=on", "solver.mappo.advantage=gae"][..], "`advantage rank`"),
        (&["solver.mappo.polish=scored", "solver.mappo.refly=flown"][..], "`refly scored`"),
        (&["solver.mappo.polish=off", "solver.mappo.refly=off"][..], "`refly flown` or `scored`"),
        (&["solver.drl-sc.tour_candidates=3", "solver.drl-sc.headings=targets"][..], "`headings tour`"),
        (&["solver.mappo.device=cpu"][..], "`backend tch`"),
        (&["solver.lane-greedy.budget_reserve=3", "solver.lane-greedy.budget_mask=off"][..], "`budget_mask on`"),
    ] {
        let (code, _, err) = check(sets);
        assert_eq!(code, 1, "{sets:?}: {err}");
        assert!(err.contains("E0409") && err.contains(needs), "{sets:?}: {err}");
    }
}
