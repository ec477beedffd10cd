//! The `dlrc` binary end to end: exit codes, output formats, `--set`.
#![allow(clippy::disallowed_methods)]

mod common;

fn dlrc(args: &[&str]) -> (i32, String, String) {
    common::run_dlrc(args)
}

#[test]
fn check_accepts_every_shipped_scenario() {
    for f in common::dlr_files(&common::manifest_dir().join("scenarios")) {
        let (code, _, err) = dlrc(&["check", &format!("scenarios/{f}")]);
        assert_eq!(code, 0, "{f}: {err}");
    }
}

#[test]
fn check_rejects_bad_input_with_located_diagnostics() {
    let (code, _, err) = dlrc(&["check", "tests/diagnostics/wrong-dimension.dlr"]);
    assert_eq!(code, 1);
    assert!(err.contains("tests/diagnostics/wrong-dimension.dlr:3:17"), "{err}");
    assert!(err.contains("did you mean `20 m/s`?"), "{err}");
    let (code, _, err) = dlrc(&["check", "no/such/file.dlr"]);
    assert_eq!(code, 2);
    assert!(err.contains("error: cannot read no/such/file.dlr: no such file"), "{err}");
}

#[test]
fn warnings_do_not_fail_check() {
    let (code, _, err) = dlrc(&["check", "tests/diagnostics/unused-sweep.dlr"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("W0003"), "{err}");
}

#[test]
fn compile_emits_ron_and_json_for_every_instance() {
    let (code, out, err) = dlrc(&["compile", "scenarios/paper/table3.dlr", "--emit", "json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v.as_array().unwrap().len(), 5);
    assert_eq!(v[2]["fleet"]["uavs"], 3);
    let (code, out, _) = dlrc(&["compile", "scenarios/quickstart.dlr", "--emit", "ron"]);
    assert_eq!(code, 0);
    let back: Vec<dlrc::ir::ScenarioIr> = ron::from_str(&out).unwrap();
    assert_eq!(back[0].fleet.uavs, 2);
}

#[test]
fn compile_writes_atomically_to_out_and_applies_set() {
    let dir = std::env::temp_dir().join(format!("dlrc-cli-{}", std::process::id()));
    let path = dir.join("ir.json");
    let p = path.to_string_lossy().into_owned();
    let (code, _, err) =
        dlrc(&["compile", "scenarios/quickstart.dlr", "--emit", "json", "--out", &p, "--set", "fleet.uavs=3"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(v[0]["fleet"]["uavs"], 3);
    let leftovers: Vec<_> =
        std::fs::read_dir(&dir).unwrap().filter(|e| e.as_ref().unwrap().file_name() != "ir.json").collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    let (code, _, err) = dlrc(&["compile", "scenarios/quickstart.dlr", "--set", "fleet.uavs=3 m"]);
    assert_eq!(code, 1);
    assert!(err.contains("--set fleet.uavs"), "{err}");
    let (code, _, err) = dlrc(&["compile", "scenarios/quickstart.dlr", "--set", "nonsense"]);
    assert_eq!(code, 2, "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A run that cannot finish says why on its solve line, from the
/// compiler's pre-checks.
#[test]
fn a_failed_run_names_its_cause() {
    let dir = std::env::temp_dir().join(format!("dlrc-cli-cause-{}", std::process::id()));
    let d = dir.to_string_lossy().into_owned();
    let args = ["solve", "scenarios/quickstart.dlr", "--method", "chain-offline", "--out", &d];
    let (code, out, err) = dlrc(&[&args[..], &["--set", "isac.sinr=>= 60 dB"]].concat());
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("W0007"), "{err}");
    assert!(
        // No connected schedule exists: chain-offline still collects every
        // MD and lands, and its links break.
        out.contains("8/8 devices") && out.contains("cause: the link reaches 3.7 m, below the 10 m separation"),
        "{out}"
    );
    let (code, out, _) = dlrc(&args);
    assert_eq!(code, 0);
    assert!(!out.contains("cause:"), "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--help` starts a newcomer off, and `solve --help` lists the methods.
#[test]
fn help_starts_here_and_names_the_methods() {
    let (code, out, _) = dlrc(&["--help"]);
    assert_eq!(code, 0);
    assert!(out.contains("Start here:") && out.contains("dlrc solve scenarios/quickstart.dlr"), "{out}");
    let (_, out, _) = dlrc(&["solve", "--help"]);
    for m in dlrc::catalogue::METHODS {
        assert!(out.contains(m.name), "`{}` missing from solve --help:\n{out}", m.name);
    }
}

/// A method this build lacks is one line per command, not a box.
#[test]
fn an_unbuilt_method_is_one_line() {
    let (code, _, err) = dlrc(&["check", "scenarios/paper/table3.dlr"]);
    assert_eq!(code, 0, "{err}");
    for l in err.lines().filter(|l| l.contains("W0005")) {
        assert!(l.starts_with("std/") || l.contains(".dlr:"), "{l}");
    }
    assert!(!err.contains("╭─"), "a box in:\n{err}");
}

/// `--no-bound` writes the comparison without the proven bounds.
#[test]
fn no_bound_skips_the_bounds() {
    let dir = std::env::temp_dir().join(format!("dlrc-cli-nobound-{}", std::process::id()));
    let d = dir.to_string_lossy().into_owned();
    let args = ["solve", "scenarios/quickstart.dlr", "--methods", "greedy-offline,chain-offline", "--out", &d];
    let (code, _, err) = dlrc(&[&args[..], &["--no-bound"]].concat());
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("lower bounds of"), "{err}");
    let md = std::fs::read_to_string(dir.join("quickstart/comparison.md")).unwrap();
    assert!(!md.contains("lower bound"), "{md}");
    assert!(md.contains("| method | metric |"), "{md}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `verify --scenario` against a scenario the schedule was not solved
/// from names what the schedule was solved for and what the file has (no
/// empty names).
#[test]
fn verify_against_the_wrong_scenario_names_both() {
    let dir = std::env::temp_dir().join(format!("dlrc-cli-wrong-{}", std::process::id()));
    let d = dir.to_string_lossy().into_owned();
    let (code, _, err) = dlrc(&["solve", "scenarios/quickstart.dlr", "--out", &d]);
    assert_eq!(code, 0, "{err}");
    let sched = dir.join("quickstart/schedule.json").to_string_lossy().into_owned();
    let (code, _, err) = dlrc(&["verify", &sched, "--scenario", "scenarios/paper/table3.dlr"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("was solved for scenario `quickstart`"), "{err}");
    assert!(err.contains("`table3` [fleet.uavs=1]") && !err.contains("``"), "{err}");
    let (code, out, err) = dlrc(&["verify", &sched, "--scenario", "scenarios/quickstart.dlr"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("ok: "), "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A disconnected method whose links break says so on its solve line,
/// and energies read in kJ.
#[test]
fn a_disconnected_run_says_its_links_were_not_kept() {
    let dir = std::env::temp_dir().join(format!("dlrc-cli-links-{}", std::process::id()));
    let d = dir.to_string_lossy().into_owned();
    let args = ["solve", "scenarios/quickstart.dlr", "--method", "greedy-offline", "--out", &d];
    let (code, out, err) = dlrc(&[&args[..], &["--set", "isac.sinr=>= 60 dB"]].concat());
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("constraints hold, links not kept (") && out.contains(" infeasible)"), "{out}");
    assert!(out.contains(" kJ, ") && !out.contains("e5 J"), "{out}");
    let (code, out, _) = dlrc(&args);
    assert_eq!(code, 0);
    assert!(out.contains("all constraints hold"), "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}
