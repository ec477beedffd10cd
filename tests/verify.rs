//! The verifier as a trust anchor: hand-edited and hostile schedules give
//! format violations (never a panic or an abort), every recorded number is
//! compared with its recomputation, and the constraints required come from
//! the method catalogue. The property test fuzzes schedule files the way
//! `fuzz_compile.rs` fuzzes scenarios.
#![allow(clippy::disallowed_methods)]

mod common;

use common::{DirLoader, manifest_dir};
use dlrc::schedule::Schedule;
use dlrc::verify::{Kind, verify};
use proptest::prelude::*;
use serde_json::Value;
use std::sync::OnceLock;

fn solved(path: &str, method: &str, k: usize) -> Schedule {
    let loader = DirLoader { root: manifest_dir().to_path_buf() };
    let out = dlrc::compile(path, &loader, &[]);
    assert!(!out.has_errors(), "{:?}", out.diagnostics);
    dlrc::methods::solve(&out.instances[k], method).expect("solve").schedule
}

fn quickstart() -> &'static Schedule {
    static S: OnceLock<Schedule> = OnceLock::new();
    S.get_or_init(|| solved("scenarios/quickstart.dlr", "greedy-offline", 0))
}

fn kinds_of(s: &Schedule) -> Vec<Kind> {
    let mut k: Vec<Kind> = verify(s, None).violations.iter().map(|v| v.kind).collect();
    k.sort();
    k.dedup();
    k
}

fn mutated(f: impl FnOnce(&mut Schedule)) -> Vec<Kind> {
    let mut s = quickstart().clone();
    f(&mut s);
    kinds_of(&s)
}

#[test]
fn the_quickstart_schedule_passes() {
    assert_eq!(kinds_of(quickstart()), vec![]);
}

#[test]
fn out_of_range_sizes_and_indices_are_format_violations() {
    // Each of these panicked or aborted before the input was validated.
    for (what, k) in [
        ("edge to UAV 99", mutated(|s| s.instance.isac.edges = vec![[0, 99]])),
        ("1e17 slots", mutated(|s| s.instance.slots = 100_000_000_000_000_000)),
        ("1e12 antennas", mutated(|s| s.instance.isac.antennas = 1_000_000_000_000)),
        ("17 sensing directions", mutated(|s| s.instance.isac.sense_angles_rad = vec![0.1; 17])),
        ("a self-link", mutated(|s| s.instance.isac.edges = vec![[1, 1]])),
        ("a line to a missing tower", mutated(|s| s.instance.lines.push([0, 10_000]))),
        ("zero speed", mutated(|s| s.instance.speed_m_s = 0.0)),
        ("NaN noise", mutated(|s| s.instance.md_noise_w = f64::NAN)),
        ("infinite position", mutated(|s| s.uavs[0].slots[3].position_m[0] = f64::INFINITY)),
        ("a duplicate UAV id", mutated(|s| s.uavs[1].id = 0)),
        ("UAV id 77 of 3", mutated(|s| s.uavs[1].id = 77)),
        ("a missing track", mutated(|s| drop(s.uavs.pop()))),
        ("a link track for no link", mutated(|s| s.links[0].to = 0)),
    ] {
        assert_eq!(k, vec![Kind::Format], "{what}");
    }
}

#[test]
fn the_area_is_checked() {
    let k = mutated(|s| s.instance.area_m = [s.instance.area_m[0], s.instance.area_m[1] * 0.5]);
    assert!(k.contains(&Kind::Area), "{k:?}");
}

#[test]
fn separation_exempts_only_pairs_both_in_a_zone() {
    // A safe distance larger than the spacing the plan keeps: flagged even
    // though one UAV of each pair is near the start or the goal.
    let k = mutated(|s| s.instance.safe_distance_m = 150.0);
    assert!(k.contains(&Kind::SafeDistance), "{k:?}");
}

#[test]
fn every_recorded_number_is_compared() {
    type Edit = Box<dyn Fn(&mut Schedule)>;
    let cases: Vec<(&str, Edit, Kind)> = vec![
        ("link distance +100 m", Box::new(|s| s.links[0].slots[5].distance_m += 100.0), Kind::LinkRecord),
        (
            "halved p_min",
            Box::new(|s| s.links[0].slots[5].record.p_min_w = s.links[0].slots[5].record.p_min_w.map(|x| x * 0.5)),
            Kind::LinkRecord,
        ),
        ("a missing p_min", Box::new(|s| s.links[0].slots[5].record.p_min_w = None), Kind::LinkRecord),
        (
            "margin",
            Box::new(|s| s.links[0].slots[5].record.margin = s.links[0].slots[5].record.margin.map(|x| x + 0.01)),
            Kind::LinkRecord,
        ),
        ("sensing p_min", Box::new(|s| s.sensing.p_min_w = s.sensing.p_min_w.map(|x| x * 1.1)), Kind::LinkRecord),
        ("an old format", Box::new(|s| s.format = "dlrc-schedule/1".into()), Kind::Format),
        ("infeasible link-slots", Box::new(|s| s.summary.infeasible_link_slots += 1), Kind::Summary),
        ("straight-line energy", Box::new(|s| s.summary.straight_line_energy_j += 1.0), Kind::Summary),
        ("straight-line time", Box::new(|s| s.summary.straight_line_time_s += 1.0), Kind::Summary),
        ("constraints_ok", Box::new(|s| s.summary.constraints_ok = false), Kind::Summary),
        ("violations", Box::new(|s| s.summary.violations = 3), Kind::Summary),
        ("final position", Box::new(|s| s.uavs[0].final_position_m[0] += 1.0), Kind::Summary),
        ("arrival slot", Box::new(|s| s.uavs[0].arrival_slot = Some(3)), Kind::Summary),
        (
            "a SINR without a device",
            Box::new(|s| {
                let r = s.uavs[0].slots.iter_mut().find(|r| r.device.is_none()).unwrap();
                r.sinr = Some(2.0);
            }),
            Kind::SinrRecord,
        ),
    ];
    for (what, f, kind) in cases {
        let k = mutated(f);
        assert!(k.contains(&kind), "{what}: {k:?}");
    }
}

#[test]
fn required_constraints_come_from_the_catalogue() {
    let s = quickstart();
    let r = verify(s, None);
    assert!(r.ok());
    assert!(!r.links_required);
    assert!(r.not_required.iter().any(|n| n.contains("inter-UAV link")), "{:?}", r.not_required);
    // Claiming to be connected does not change what greedy-offline must meet...
    let k = mutated(|s| s.connected = true);
    assert_eq!(k, vec![Kind::Summary]);
    // ...and an unknown method is held to everything.
    let k = mutated(|s| s.method = "my-planner".into());
    assert!(k.contains(&Kind::Format), "{k:?}");
}

/// A mutation of one node of the schedule's JSON tree.
#[derive(Clone, Debug)]
enum Edit {
    Number(usize, Value),
    Remove(usize),
    Duplicate(usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    let values = prop::sample::select(vec![
        Value::from(0),
        Value::from(-1),
        Value::from(1),
        Value::from(99),
        Value::from(u64::MAX),
        Value::from(100_000_000_000_000_000u64),
        Value::from(1e300),
        Value::from(-1e300),
        Value::from(1e-300),
        Value::from(0.5),
        Value::Null,
        Value::from(true),
        Value::from("x"),
    ]);
    prop_oneof![
        (any::<usize>(), values).prop_map(|(i, v)| Edit::Number(i, v)),
        any::<usize>().prop_map(Edit::Remove),
        any::<usize>().prop_map(Edit::Duplicate),
    ]
}

/// Visits the nodes in a fixed order and applies `e` to the `n`-th one.
fn apply(v: &mut Value, e: &Edit, count: &mut usize, target: usize) -> bool {
    let here = *count;
    *count += 1;
    match v {
        Value::Array(a) => {
            if here == target {
                match e {
                    Edit::Remove(_) if !a.is_empty() => {
                        a.pop();
                        return true;
                    }
                    Edit::Duplicate(_) if !a.is_empty() => {
                        let x = a[0].clone();
                        a.push(x);
                        return true;
                    }
                    _ => {}
                }
            }
            a.iter_mut().any(|x| apply(x, e, count, target))
        }
        Value::Object(o) => o.values_mut().any(|x| apply(x, e, count, target)),
        leaf => {
            if here == target
                && let Edit::Number(_, val) = e
            {
                *leaf = val.clone();
                return true;
            }
            false
        }
    }
}

fn nodes(v: &Value) -> usize {
    1 + match v {
        Value::Array(a) => a.iter().map(nodes).sum(),
        Value::Object(o) => o.values().map(nodes).sum(),
        _ => 0,
    }
}

fn base_json() -> &'static (Value, usize) {
    static J: OnceLock<(Value, usize)> = OnceLock::new();
    J.get_or_init(|| {
        // A short, connected schedule keeps the fuzz fast.
        let v: Value = serde_json::from_str(&quickstart().to_json()).unwrap();
        let n = nodes(&v);
        (v, n)
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 192, ..ProptestConfig::default() })]

    #[test]
    fn mutated_schedules_never_panic(edits in prop::collection::vec(edit(), 1..4)) {
        let (base, n) = base_json();
        let mut v = base.clone();
        for e in &edits {
            let i = match e {
                Edit::Number(i, _) | Edit::Remove(i) | Edit::Duplicate(i) => i % n,
            };
            apply(&mut v, e, &mut 0, i);
        }
        if let Ok(s) = serde_json::from_value::<Schedule>(v) {
            let r = verify(&s, None);
            // Whatever it says, it says it with a finite count of violations.
            prop_assert!(r.violations.len() < 10_000_000);
        }
    }
}
