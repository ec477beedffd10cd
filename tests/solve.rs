//! `dlrc solve` end to end: the golden quickstart schedule, determinism,
//! and the verifier catching every kind of injected violation.
#![allow(clippy::disallowed_methods)]

mod common;

use common::{DirLoader, manifest_dir};
use dlrc::schedule::Schedule;
use dlrc::verify::{Kind, verify};

fn compile(path: &str) -> Vec<dlrc::ir::ScenarioIr> {
    let loader = DirLoader { root: manifest_dir().to_path_buf() };
    let out = dlrc::compile(path, &loader, &[]);
    assert!(!out.has_errors(), "{:?}", out.diagnostics);
    out.instances
}

fn quickstart() -> Schedule {
    let ir = &compile("scenarios/quickstart.dlr")[0];
    let o = dlrc::methods::solve(ir, "greedy-offline").expect("solve");
    assert!(o.report.ok(), "{:#?}", o.report.violations);
    o.schedule
}

#[test]
fn quickstart_greedy_offline_golden_schedule() {
    let s = quickstart();
    assert!(s.summary.constraints_ok);
    assert_eq!(s.summary.devices_collected, s.summary.devices_total);
    assert!(s.summary.total_energy_j >= s.summary.straight_line_energy_j);
    insta::assert_snapshot!("quickstart.greedy-offline.schedule", s.to_json());
}

#[test]
fn same_seed_gives_byte_identical_schedules() {
    let a = quickstart().to_json();
    let b = quickstart().to_json();
    assert_eq!(a, b);
    let csv = quickstart().to_csv();
    assert!(csv.lines().count() > 10);
}

#[test]
fn every_paper_instance_verifies_with_greedy_offline() {
    for f in ["scenarios/paper/table3.dlr", "scenarios/paper/fig3-devices.dlr", "scenarios/paper/fig4-sinr.dlr"] {
        for ir in compile(f) {
            let o = dlrc::methods::solve(&ir, "greedy-offline").unwrap();
            assert!(o.report.ok(), "{f} [{}]: {:#?}", ir.instance, o.report.violations);
            // The verifier and the simulator agree on the energy.
            assert!((o.report.recomputed_energy_j - o.schedule.summary.total_energy_j).abs() < 1e-6);
        }
    }
}

fn kinds(s: &Schedule) -> Vec<Kind> {
    let mut k: Vec<Kind> = verify(s, None).violations.iter().map(|v| v.kind).collect();
    k.sort();
    k.dedup();
    k
}

fn mutated(f: impl FnOnce(&mut Schedule)) -> Vec<Kind> {
    let mut s = quickstart();
    f(&mut s);
    kinds(&s)
}

#[test]
fn the_unmodified_schedule_passes() {
    assert!(kinds(&quickstart()).is_empty());
}

#[test]
fn verifier_names_each_injected_violation() {
    // eq. 1: start
    assert!(mutated(|s| s.uavs[0].slots[0].position_m[0] += 5.0).contains(&Kind::Start));
    // eq. 1: goal (the last moves removed)
    assert!(
        mutated(|s| {
            let n = s.uavs[1].slots.len();
            s.uavs[1].slots.truncate(n - 3);
        })
        .contains(&Kind::Goal)
    );
    // speed in {0, V}
    assert!(mutated(|s| s.uavs[0].slots[5].speed_m_s = 15.0).contains(&Kind::Speed));
    // eq. 12: a jump
    assert!(mutated(|s| s.uavs[0].slots[7].position_m[1] += 3.0).contains(&Kind::Step));
    // (b): one device, two UAVs, one slot
    let k = mutated(|s| {
        let row = s.uavs[0].slots.iter().find(|r| r.device.is_some()).cloned().unwrap();
        let other = &mut s.uavs[1].slots[row.t];
        other.device = row.device;
    });
    assert!(k.contains(&Kind::DeviceTwice), "{k:?}");
    // (c): a device never collected
    let k = mutated(|s| {
        for u in &mut s.uavs {
            for r in &mut u.slots {
                if r.device == Some(0) {
                    r.device = None;
                    r.sinr = None;
                }
            }
        }
    });
    assert!(k.contains(&Kind::DeviceMissed), "{k:?}");
    // (h): a device scheduled where its uplink fails (the last slot is
    // next to the goal, far from every device)
    let k = mutated(|s| {
        let r = s.uavs[0].slots.last_mut().unwrap();
        r.device = Some(0);
        r.sinr = Some(10.0);
    });
    assert!(k.contains(&Kind::UplinkSinr), "{k:?}");
    // (g): two UAVs closer than the safe distance
    let k = mutated(|s| {
        let t = 30;
        let p = s.uavs[0].slots[t].position_m;
        s.uavs[1].slots[t].position_m = [p[0] + 2.0, p[1], p[2]];
    });
    assert!(k.contains(&Kind::SafeDistance), "{k:?}");
    // mission-time budget
    assert!(mutated(|s| s.instance.mission_budget_s = 60.0).contains(&Kind::Budget));
    // eq. 10: a slot's energy
    assert!(mutated(|s| s.uavs[0].slots[3].energy_j += 1.0).contains(&Kind::Energy));
    // the summary's energy
    assert!(mutated(|s| s.summary.total_energy_j *= 0.9).contains(&Kind::Energy));
    // summary counts
    assert!(mutated(|s| s.summary.devices_collected += 1).contains(&Kind::Summary));
    // (d, e, f): sensing cannot fit in the power budget
    assert!(mutated(|s| s.instance.isac.max_power_w = 0.05).contains(&Kind::Sensing));
    // (d, e, f, i): a connected method's schedule whose links fail (SINR 60 dB)
    let k = mutated(|s| {
        s.method = "greedy-online".into();
        s.connected = true;
        s.instance.isac.sinr_threshold = 1e6;
    });
    assert!(k.contains(&Kind::Link), "{k:?}");
    // The links required come from the catalogue, not the schedule's flag.
    let k = mutated(|s| {
        s.connected = true;
        s.instance.isac.sinr_threshold = 1e6;
    });
    assert!(!k.contains(&Kind::Link) && k.contains(&Kind::Summary), "{k:?}");
    // horizon
    assert!(mutated(|s| s.instance.slots = 50).contains(&Kind::Horizon));
    // a recorded SINR that the model does not give
    let k = mutated(|s| {
        let r = s.uavs[0].slots.iter_mut().find(|r| r.sinr.is_some()).unwrap();
        r.sinr = Some(r.sinr.unwrap() * 2.0);
    });
    assert!(k.contains(&Kind::SinrRecord), "{k:?}");
    // unknown format
    assert!(mutated(|s| s.format = "dlrc-schedule/0".into()).contains(&Kind::Format));
}

#[test]
fn verifier_checks_the_instance_against_the_scenario() {
    let s = quickstart();
    let ir = &compile("scenarios/quickstart.dlr")[0];
    let expected = dlrc::schedule::InstanceData::from_instance(&dlrc::model::Instance::from_ir(ir));
    assert!(verify(&s, Some(&expected)).ok());
    let mut t = s.clone();
    t.instance.devices[2].position_m[0] += 50.0;
    let r = verify(&t, Some(&expected));
    assert!(r.violations.iter().any(|v| v.kind == Kind::InstanceMismatch), "{:?}", r.violations);
}

#[test]
fn cli_solve_writes_every_file_and_verify_accepts_it() {
    use std::process::Command;
    let out = std::env::temp_dir().join(format!("dlrc-solve-{}", std::process::id()));
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_dlrc")).args(args).current_dir(manifest_dir()).output().expect("run dlrc")
    };
    let o = run(&["solve", "scenarios/quickstart.dlr", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let dir = out.join("quickstart");
    for f in ["schedule.json", "schedule.csv", "report.md", "trajectory.svg"] {
        assert!(dir.join(f).exists(), "{f} missing");
    }
    let svg = std::fs::read_to_string(dir.join("trajectory.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("UAV 1"));
    let o = run(&["verify", dir.join("schedule.json").to_str().unwrap(), "--scenario", "scenarios/quickstart.dlr"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
    // Tampered: the verifier exits non-zero and names the violation.
    let mut s: Schedule = serde_json::from_str(&std::fs::read_to_string(dir.join("schedule.json")).unwrap()).unwrap();
    s.uavs[0].slots[4].speed_m_s = 7.0;
    let bad = out.join("bad.json");
    std::fs::write(&bad, s.to_json()).unwrap();
    let o = run(&["verify", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("speed in {0, V} [UAV 1, slot 4]"), "{text}");
    // Sweeps: one directory per instance, byte-identical on 1 and 2 threads.
    let a = out.join("t1");
    let b = out.join("t2");
    for (d, n) in [(&a, "1"), (&b, "2")] {
        let o = run(&["solve", "scenarios/paper/table3.dlr", "--out", d.to_str().unwrap(), "--threads", n]);
        assert!(o.status.code() == Some(0) || o.status.code() == Some(3), "{}", String::from_utf8_lossy(&o.stderr));
    }
    for k in 1..=5 {
        let p = format!("table3/uavs-{k}/schedule.json");
        let x = std::fs::read(a.join(&p)).unwrap();
        let y = std::fs::read(b.join(&p)).unwrap();
        assert!(x == y, "{p} differs between thread counts");
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn planners_keep_the_area_and_the_safe_distance_along_every_slot() {
    // Every shipped scenario, the heuristics that keep no link as well as the
    // connected one, and a link threshold no link can meet (35 dB), where
    // Greedy-online's link repair used to undo its separation turns.
    use dlrc::verify::Kind;
    let mut runs = Vec::new();
    for f in ["scenarios/paper/table3.dlr", "scenarios/paper/fig3-devices.dlr", "scenarios/paper/fig4-sinr.dlr"] {
        for ir in compile(f) {
            runs.push((f.to_string(), ir));
        }
    }
    let loader = DirLoader { root: manifest_dir().to_path_buf() };
    let hard =
        dlrc::compile("scenarios/paper/table3.dlr", &loader, &[dlrc::Override::parse("isac.sinr=>= 35 dB").unwrap()]);
    for ir in hard.instances {
        runs.push(("table3 at 35 dB".into(), ir));
    }
    for (f, ir) in runs {
        for m in ["greedy-offline", "greedy-online"] {
            let o = dlrc::methods::solve(&ir, m).unwrap();
            let bad: Vec<_> =
                o.report.violations.iter().filter(|v| matches!(v.kind, Kind::Area | Kind::SafeDistance)).collect();
            assert!(bad.is_empty(), "{f} [{}] {m}: {bad:#?}", ir.instance);
        }
    }
}

/// P1's only time constraint is the horizon; the paper's 5-minute DLR
/// timescale is a target each schedule reports as met or missed, and a
/// mission beyond it still verifies.
#[test]
fn the_dlr_target_is_reported_not_enforced() {
    let irs = compile("scenarios/paper/table3.dlr");
    let one = irs.iter().find(|i| i.fleet.uavs == 1).unwrap();
    assert_eq!(one.objective.mission_budget_s, one.objective.horizon_s);
    assert_eq!(one.objective.target_s, Some(300.0));
    let o = dlrc::methods::solve(one, "greedy-offline").unwrap();
    let t = o.schedule.summary.mission_time_s.unwrap();
    assert!(t > 300.0 && t <= 500.0, "one UAV on the faithful corridor needs about 400 s, got {t}");
    assert!(o.report.ok(), "{:#?}", o.report.violations);
    assert_eq!(o.schedule.instance.target_s, Some(300.0));
    let md = dlrc::report::markdown(&o.schedule, &o.report, &o.method);
    assert!(md.contains(&format!("Mission-time target: missed by {} s", t - 300.0)), "{md}");
    let three = irs.iter().find(|i| i.fleet.uavs == 3).unwrap();
    let o = dlrc::methods::solve(three, "greedy-offline").unwrap();
    let md = dlrc::report::markdown(&o.schedule, &o.report, &o.method);
    assert!(md.contains("Mission-time target: met"), "{md}");
    // A hard budget is still available, and binds.
    let loader = DirLoader { root: manifest_dir().to_path_buf() };
    let set = [dlrc::Override::parse("objective.within=5 min").unwrap()];
    let out = dlrc::compile("scenarios/paper/table3.dlr", &loader, &set);
    let hard = out.instances.iter().find(|i| i.fleet.uavs == 1).unwrap();
    assert_eq!(hard.objective.mission_budget_s, 300.0);
    let o = dlrc::methods::solve(hard, "greedy-offline").unwrap();
    assert!(o.schedule.summary.mission_time_s.unwrap() <= 300.0);
}

/// With one UAV there is no link: the report says so instead of printing a
/// worst minimum power of NaN mW.
#[test]
fn a_one_uav_report_has_no_nan() {
    let loader = DirLoader { root: manifest_dir().to_path_buf() };
    let out = dlrc::compile("scenarios/quickstart.dlr", &loader, &[dlrc::Override::parse("fleet.uavs=1").unwrap()]);
    let o = dlrc::methods::solve(&out.instances[0], "greedy-offline").unwrap();
    let md = dlrc::report::markdown(&o.schedule, &o.report, &o.method);
    assert!(!md.contains("NaN"), "{md}");
    assert!(md.contains("No inter-UAV link to keep"), "{md}");
}
