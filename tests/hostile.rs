//! The input boundary, as a hostile user meets it: special files, full
//! outputs, symbolic links, kills mid-write, pathological sources, and one
//! exit-code table for every command (README, `--help`).
#![allow(clippy::disallowed_methods)]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn dlrc(args: &[&str]) -> (i32, String, String) {
    common::run_dlrc(args)
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dlrc-hostile-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A quickstart schedule to verify, solved once per test that needs it.
fn schedule(dir: &Path) -> PathBuf {
    let (code, _, err) = dlrc(&["solve", "scenarios/quickstart.dlr", "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    dir.join("quickstart/schedule.json")
}

#[test]
fn a_missing_scenario_says_cannot_read() {
    for cmd in ["check", "compile", "solve"] {
        let (code, _, err) = dlrc(&[cmd, "no/such.dlr"]);
        assert_eq!(code, 2, "{cmd}: {err}");
        assert!(err.contains("cannot read no/such.dlr: no such file"), "{cmd}: {err}");
    }
    for cmd in ["verify", "isac"] {
        let (code, _, err) = dlrc(&[cmd, "no/such.json"]);
        assert_eq!(code, 2, "{cmd}: {err}");
        assert!(err.contains("cannot read no/such.json"), "{cmd}: {err}");
    }
}

#[test]
fn special_files_are_refused_not_read() {
    // /dev/zero never ends, a FIFO blocks forever: both refused at once.
    let (code, _, err) = dlrc(&["check", "/dev/zero"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("not a regular file"), "{err}");
    let d = scratch("fifo");
    let fifo = d.join("pipe.dlr");
    let ok = Command::new("mkfifo").arg(&fifo).status().map(|s| s.success()).unwrap_or(false);
    if ok {
        let (code, _, err) = dlrc(&["check", fifo.to_str().unwrap()]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("a FIFO"), "{err}");
        // ... also as an import.
        std::fs::write(d.join("main.dlr"), "import \"pipe.dlr\" as p\n").unwrap();
        let (code, _, err) = dlrc(&["check", d.join("main.dlr").to_str().unwrap()]);
        assert_eq!(code, 1, "{err}");
        assert!(err.contains("a FIFO"), "{err}");
    }
    let (code, _, err) = dlrc(&["verify", "/dev/zero"]);
    assert_eq!(code, 2, "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn out_never_replaces_a_device_or_a_link() {
    let d = scratch("out");
    let link = d.join("link.json");
    std::os::unix::fs::symlink(d.join("elsewhere.json"), &link).unwrap();
    for target in [link.to_str().unwrap(), "/dev/null"] {
        let (code, _, err) = dlrc(&["compile", "scenarios/quickstart.dlr", "--out", target]);
        assert_eq!(code, 2, "{target}: {err}");
        assert!(err.contains("refusing to replace it"), "{err}");
    }
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
    assert!(!d.join("elsewhere.json").exists());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_full_stdout_is_exit_2_not_a_panic() {
    let d = scratch("full");
    let sched = schedule(&d);
    let links = d.join("links.json");
    std::fs::write(
        &links,
        r#"[{"L": 4, "angles_deg": [0], "p_max_w": 0.1, "sigma2_w": 1e-12, "gamma_th_lin": 6.3, "Gamma_w": 0.01,
            "H": {"re": [[1e-4,1e-4,1e-4,1e-4],[1e-4,1e-4,1e-4,1e-4],[1e-4,1e-4,1e-4,1e-4],[1e-4,1e-4,1e-4,1e-4]],
                  "im": [[0,0,0,0],[0,0,0,0],[0,0,0,0],[0,0,0,0]]},
            "f": {"re": [0.5,0.5,0.5,0.5], "im": [0,0,0,0]}}]"#,
    )
    .unwrap();
    let out = d.join("o");
    let cases: Vec<Vec<&str>> = vec![
        vec!["check", "scenarios/quickstart.dlr"],
        vec!["compile", "scenarios/quickstart.dlr"],
        vec!["isac", links.to_str().unwrap()],
        vec!["verify", sched.to_str().unwrap()],
        vec!["solve", "scenarios/quickstart.dlr", "--out", out.to_str().unwrap()],
    ];
    for args in cases {
        let full = || std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_dlrc"))
            .args(&args)
            .current_dir(common::manifest_dir())
            .stdout(full())
            .stderr(full())
            .status()
            .unwrap();
        assert_eq!(o.code(), Some(2), "{args:?}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn instance_directories_are_written_whole_and_stale_temporaries_removed() {
    let d = scratch("atomic");
    let inst = d.join("quickstart");
    // Leftovers of a run killed mid-write.
    std::fs::create_dir_all(d.join(".quickstart.4242.tmp")).unwrap();
    std::fs::write(d.join(".quickstart.4242.tmp/schedule.json"), "{").unwrap();
    schedule(&d);
    // The output directory's lock (`.dlrc.lock`) stays: it is the lock.
    let names: Vec<String> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n != ".dlrc.lock")
        .collect();
    assert_eq!(names, vec!["quickstart".to_string()], "leftovers: {names:?}");
    let mut files: Vec<String> =
        std::fs::read_dir(&inst).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    files.sort();
    assert_eq!(
        files,
        [
            "report.md",
            "run.json",
            "schedule.csv",
            "schedule.json",
            "timeline.png",
            "timeline.svg",
            "trajectory.png",
            "trajectory.svg"
        ]
    );
    // A second run replaces the set.
    schedule(&d);
    assert_eq!(std::fs::read_dir(&d).unwrap().count(), 2, "the instance and the lock");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn sigint_finishes_the_runs_in_progress_and_says_what_was_done() {
    let d = scratch("sigint");
    let child = Command::new(env!("CARGO_BIN_EXE_dlrc"))
        .args(["solve", "scenarios/paper/table3.dlr", "--methods", "pso,ga", "--threads", "1"])
        .args(["--out", d.to_str().unwrap()])
        .current_dir(common::manifest_dir())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let sent = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(sent.success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("runs completed"), "{err}");
    // Whatever was completed is whole; nothing half-written is left.
    for e in walk(&d) {
        let name = e.file_name().unwrap().to_string_lossy().into_owned();
        assert!(!name.starts_with('.') || name == ".dlrc.lock", "temporary left: {}", e.display());
    }
    let _ = std::fs::remove_dir_all(&d);
}

fn walk(d: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Ok(rd) = std::fs::read_dir(d) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                out.extend(walk(&p));
            }
            out.push(p);
        }
    }
    out
}

#[test]
fn command_line_limits_and_conflicts() {
    let (code, _, err) = dlrc(&["solve", "scenarios/quickstart.dlr", "--threads", "20000"]);
    assert_eq!(code, 2, "{err}");
    let (code, _, err) = dlrc(&["solve", "scenarios/quickstart.dlr", "--method", "pso", "--methods", "ga"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("cannot be used with"), "{err}");
    let (code, _, err) = dlrc(&["solve", "scenarios/quickstart.dlr", "--methods", "ga,ga"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("listed twice"), "{err}");
    let (code, _, err) = dlrc(&["solve", "scenarios/quickstart.dlr", "--methods", "mappo,drl-sdr"]);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn one_exit_code_table_for_every_command() {
    let d = scratch("codes");
    let sched = schedule(&d);
    let bad_json = d.join("bad.json");
    std::fs::write(&bad_json, "{ not json").unwrap();
    let tampered = d.join("tampered.json");
    let mut s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&sched).unwrap()).unwrap();
    s["instance"]["isac"]["edges"] = serde_json::json!([[0, 99]]);
    std::fs::write(&tampered, s.to_string()).unwrap();
    let (b, t) = (bad_json.to_str().unwrap(), tampered.to_str().unwrap());
    let table: Vec<(Vec<&str>, i32)> = vec![
        (vec!["check", "scenarios/quickstart.dlr"], 0),
        (vec!["check", "tests/diagnostics/wrong-dimension.dlr"], 1),
        (vec!["check", "no/such.dlr"], 2),
        (vec!["compile", "tests/diagnostics/wrong-dimension.dlr"], 1),
        (vec!["verify", sched.to_str().unwrap()], 0),
        (vec!["verify", b], 1),
        (vec!["verify", t], 1),
        (vec!["verify", "no/such.json"], 2),
        (vec!["isac", b], 1),
        (vec!["isac", "no/such.json"], 2),
        (vec!["solve", "scenarios/quickstart.dlr", "--method", "nonsense"], 2),
        (vec!["frobnicate"], 2),
    ];
    // An option this build cannot run (libtorch without the `tch` feature).
    let mut table = table;
    if !cfg!(feature = "tch") {
        table.push((
            vec!["solve", "scenarios/quickstart.dlr", "--method", "mappo", "--set", "solver.mappo.backend=tch"],
            2,
        ));
    }
    for (args, want) in table {
        let (code, out, err) = dlrc(&args);
        assert_eq!(code, want, "{args:?}: {out}{err}");
    }
    // The tampered schedule is a format violation, never a panic.
    let (_, out, _) = dlrc(&["verify", t]);
    assert!(out.contains("format") && out.contains("does not exist"), "{out}");
    // The table is in --help and in the README, identically worded.
    let (_, help, _) = dlrc(&["--help"]);
    assert!(help.contains("Exit codes (every command):"), "{help}");
    let readme = std::fs::read_to_string(common::manifest_dir().join("README.md")).unwrap();
    for code in ["| 0 |", "| 1 |", "| 2 |", "| 3 |", "| 130 |"] {
        assert!(readme.contains(code), "README lacks the row {code}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn verify_names_what_a_disconnected_method_was_not_required_to_meet() {
    let d = scratch("overclaim");
    let sched = schedule(&d);
    let (code, out, _) = dlrc(&["verify", sched.to_str().unwrap()]);
    assert_eq!(code, 0);
    assert!(out.contains("a disconnected method"), "{out}");
    assert!(out.contains("not required of greedy-offline: inter-UAV link"), "{out}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn pathological_sources_finish_and_diagnostics_are_capped() {
    let d = scratch("sources");
    // 60 nested parentheses (within the nesting limit) used to take forever.
    let deep = format!("let x = {}1 m{}\nscenario s {{}}\n", "(".repeat(60), ")".repeat(60));
    std::fs::write(d.join("deep.dlr"), deep).unwrap();
    let (code, _, err) = dlrc(&["check", d.join("deep.dlr").to_str().unwrap()]);
    assert!(code == 0 || code == 1, "{err}");
    // 4000 broken statements on one line: 100 shown, the rest counted.
    let many = format!("scenario s {{\n{}\n}}\n", "foo 1; ".repeat(4000));
    std::fs::write(d.join("many.dlr"), many).unwrap();
    let (code, _, err) = dlrc(&["check", d.join("many.dlr").to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(err.contains("more not shown"), "{}", &err[err.len().saturating_sub(300)..]);
    assert!(err.matches("error[").count() <= dlrc::limits::MAX_SHOWN_DIAGNOSTICS + 1);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_full_form_refuses_sizes_it_cannot_take_before_allocating() {
    if !cfg!(feature = "sdp") {
        return;
    }
    let d = scratch("bigl");
    let l = 128;
    let row = format!("[{}]", vec!["1e-6"; l].join(","));
    let zero = format!("[{}]", vec!["0"; l].join(","));
    let h_re = format!("[{}]", vec![row.as_str(); l].join(","));
    let h_im = format!("[{}]", vec![zero.as_str(); l].join(","));
    let f = format!("[{}]", vec!["0.0884"; l].join(","));
    let json = format!(
        r#"[{{"L": {l}, "angles_deg": [0], "p_max_w": 0.1, "sigma2_w": 1e-12, "gamma_th_lin": 6.3, "Gamma_w": 0.4,
             "H": {{"re": {h_re}, "im": {h_im}}}, "f": {{"re": {f}, "im": {zero}}}}}]"#
    );
    let file = d.join("big.json");
    std::fs::write(&file, json).unwrap();
    let (code, _, err) = dlrc(&["isac", file.to_str().unwrap(), "--method", "full"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("at most 32 antennas") && err.contains("--method span"), "{err}");
    let (code, out, err) = dlrc(&["isac", file.to_str().unwrap(), "--method", "span"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("\"beam_ok\": true"), "{out}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn help_describes_every_argument() {
    for cmd in ["solve", "check", "compile", "verify", "isac"] {
        let (code, out, _) = dlrc(&[cmd, "--help"]);
        assert_eq!(code, 0);
        assert!(out.contains("Exit codes (every command):"), "{cmd}: {out}");
        let described = ["The scenario (`.dlr`)", "The schedule (", "The link instances"];
        assert!(described.iter().any(|d| out.contains(d)), "{cmd}: the input argument is undescribed\n{out}");
        if cmd != "isac" {
            assert!(
                out.contains("Override a scenario value") || cmd == "verify" && out.contains("--scenario"),
                "{cmd}"
            );
        }
    }
}

/// Two solves into one output directory: the second is refused at once
/// (the first holds the directory's lock) instead of racing it for files.
#[test]
fn a_second_solve_into_the_same_directory_is_refused() {
    let d = scratch("lock");
    let first = Command::new(env!("CARGO_BIN_EXE_dlrc"))
        .args(["solve", "scenarios/paper/table3.dlr", "--methods", "pso,ga", "--threads", "1", "--no-bound"])
        .args(["--out", d.to_str().unwrap()])
        .current_dir(common::manifest_dir())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(700));
    let (code, _, err) = common::run_dlrc(&["solve", "scenarios/quickstart.dlr", "--out", d.to_str().unwrap()]);
    let mut first = first;
    let _ = first.kill();
    let _ = first.wait();
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("another dlrc is writing to"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}
