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
