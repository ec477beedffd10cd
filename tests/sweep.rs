//! Sharded runs and the merge (`dlrc solve --shard i/k`, `--merge`) and
//! the Slurm scripts of `dlrc sweep`: the merged tree is byte-identical to
//! a local run, a resubmitted shard skips what it finished, a missing run
//! is named. (`.ci/slurm-sweep` runs the same on a real Slurm.)
#![allow(clippy::disallowed_methods)]

mod common;

use common::run_dlrc;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

const GRID: [&str; 5] =
    ["scenarios/quickstart.dlr", "--methods", "greedy-offline,greedy-online", "--set", "fleet.uavs=sweep [1, 2]"];

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dlrc-sweep-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn solve(out: &Path, extra: &[&str]) -> (i32, String, String) {
    let out = out.to_string_lossy().to_string();
    let mut args = vec!["solve"];
    args.extend(GRID);
    args.extend(["--out", &out]);
    args.extend(extra);
    run_dlrc(&args)
}

/// Every file under `dir` (relative path -> bytes).
fn tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(base: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(base, &p, out);
            } else {
                out.insert(p.strip_prefix(base).unwrap().to_string_lossy().into(), std::fs::read(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

#[test]
fn shards_and_a_merge_give_the_local_tree_byte_for_byte() {
    let (local, cluster) = (temp_dir("local"), temp_dir("cluster"));
    let (code, _, err) = solve(&local, &["--threads", "2"]);
    assert_eq!(code, 0, "{err}");
    for i in 0..3 {
        let (code, _, err) = solve(&cluster, &["--shard", &format!("{i}/3"), "--threads", "1"]);
        assert_eq!(code, 0, "{err}");
        assert!(!cluster.join("quickstart/comparison.md").exists(), "a shard writes no comparison");
    }
    // A resubmitted shard repeats nothing.
    let (code, _, err) = solve(&cluster, &["--shard", "1/3"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("0 run(s) written, 1 already finished"), "{err}");
    let (code, _, err) = solve(&cluster, &["--merge"]);
    assert_eq!(code, 0, "{err}");
    let (a, b) = (tree(&local), tree(&cluster));
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    assert!(a.contains_key("quickstart/comparison.csv") && a.contains_key("quickstart/uavs-2/greedy-online/run.json"));
    for (k, v) in &a {
        assert!(v == &b[k], "{k} differs between the local run and the merged shards");
    }
    // A lost run is named by the merge, and only it is redone.
    std::fs::remove_dir_all(cluster.join("quickstart/uavs-1/greedy-online")).unwrap();
    let (code, _, err) = solve(&cluster, &["--merge"]);
    assert_eq!(code, 2);
    assert!(err.contains("1 of 4 runs are not finished") && err.contains("greedy-online"), "{err}");
    for i in 0..3 {
        let (code, _, err) = solve(&cluster, &["--shard", &format!("{i}/3")]);
        assert_eq!(code, 0, "{err}");
    }
    let (code, _, err) = solve(&cluster, &["--merge"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(tree(&local), tree(&cluster));
    // A changed scenario is not taken for the finished runs.
    let (code, _, err) = solve(&cluster, &["--shard", "0/1", "--seed", "9"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("4 run(s) written, 0 already finished"), "{err}");
    let _ = std::fs::remove_dir_all(&local);
    let _ = std::fs::remove_dir_all(&cluster);
}

#[test]
fn a_shard_must_be_i_of_k() {
    for bad in ["3/3", "1", "a/2", "0/0"] {
        let (code, _, err) = run_dlrc(&["solve", "scenarios/quickstart.dlr", "--shard", bad]);
        assert_eq!(code, 2, "{bad}: {err}");
        assert!(err.contains("i/k"), "{bad}: {err}");
    }
}

#[test]
fn sweep_writes_a_job_array_and_a_dependent_merge() {
    let out = temp_dir("scripts");
    let o = out.to_string_lossy().to_string();
    let mut args = vec!["sweep"];
    args.extend(GRID);
    args.extend(["--emit", "slurm", "--array-size", "3", "--out", &o]);
    let (code, stdout, err) = run_dlrc(&args);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("4 runs in 3 array tasks"), "{stdout}");
    let array = std::fs::read_to_string(out.join("slurm/array.sbatch")).unwrap();
    assert!(array.contains("#SBATCH --array=0-2"), "{array}");
    assert!(array.contains("--shard \"${SLURM_ARRAY_TASK_ID}/3\""), "{array}");
    assert!(array.contains("'fleet.uavs=sweep [1, 2]'"), "{array}");
    let merge = std::fs::read_to_string(out.join("slurm/merge.sbatch")).unwrap();
    assert!(merge.contains("--merge"), "{merge}");
    let submit = std::fs::read_to_string(out.join("slurm/submit.sh")).unwrap();
    assert!(submit.contains("--dependency=afterok:"), "{submit}");
    assert!(out.join("slurm/logs").is_dir(), "Slurm does not create the log directory itself");
    // More tasks than runs are not asked for; other schedulers are refused.
    let mut args = vec!["sweep"];
    args.extend(GRID);
    args.extend(["--array-size", "50", "--out", &o]);
    let (code, stdout, _) = run_dlrc(&args);
    assert_eq!(code, 0);
    assert!(stdout.contains("4 runs in 4 array tasks"), "{stdout}");
    let (code, _, err) = run_dlrc(&["sweep", "scenarios/quickstart.dlr", "--emit", "pbs", "--out", &o]);
    assert_eq!(code, 2);
    assert!(err.contains("slurm"), "{err}");
    let _ = std::fs::remove_dir_all(&out);
}

/// Hostile paths and arguments: a newline is refused, a space is quoted
/// (and works with a fake `sbatch` that records its arguments), `--array`
/// reaches the array job only, and `--time`/`--mem` are checked.
#[test]
fn sweep_scripts_quote_what_they_carry() {
    let base = temp_dir("hostile");
    let bad = base.join("a\nb");
    let b = bad.to_string_lossy().to_string();
    let mut args = vec!["sweep"];
    args.extend(GRID);
    args.extend(["--out", &b]);
    let (code, _, err) = run_dlrc(&args);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("control character"), "{err}");
    // A refused command creates nothing.
    assert!(!bad.exists(), "the refused --out was created");
    for (opt, v) in [
        ("--time", "2 hours"),
        ("--time", "1-2-3"),
        ("--time", "99:99:99"),
        ("--time", "1:60"),
        ("--time", "2-24:00:00"),
        ("--mem", "4GB;rm"),
        ("--mem", ""),
    ] {
        let mut args = vec!["sweep"];
        args.extend(GRID);
        args.extend([opt, v, "--out", "/tmp/unused"]);
        assert_eq!(run_dlrc(&args).0, 2, "{opt} {v:?} accepted");
    }
    let spaced = base.join("with space");
    let o = spaced.to_string_lossy().to_string();
    let mut args = vec!["sweep"];
    args.extend(GRID);
    args.extend(["--out", &o, "--time", "02:00:00", "--mem", "4G"]);
    let (code, stdout, err) = run_dlrc(&args);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains(&format!("bash '{o}/slurm/submit.sh'")), "{stdout}");
    let array = std::fs::read_to_string(spaced.join("slurm/array.sbatch")).unwrap();
    assert!(array.contains("#SBATCH --time=02:00:00\n#SBATCH --mem=4G\n"), "{array}");
    assert!(!array.contains("--output"), "a path in a directive:\n{array}");
    // A fake sbatch on the PATH records each call's arguments.
    let bin = base.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let log = base.join("calls");
    let fake = format!(
        "#!/bin/bash\nfor a in \"$@\"; do printf '[%s]' \"$a\" >> '{}'; done\necho >> '{}'\necho 42\n",
        log.display(),
        log.display()
    );
    std::fs::write(bin.join("sbatch"), fake).unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(bin.join("sbatch"), std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap_or_default());
    let st = std::process::Command::new("bash")
        .arg(spaced.join("slurm/submit.sh"))
        .args(["--array=0-1%1", "--partition=short"])
        .env("PATH", path)
        .status()
        .unwrap();
    assert!(st.success());
    let calls = std::fs::read_to_string(&log).unwrap();
    let calls: Vec<&str> = calls.lines().collect();
    assert_eq!(calls.len(), 2, "{calls:?}");
    assert!(
        calls[0].contains("[--array=0-1%1]") && calls[0].contains(&format!("[--output={o}/slurm/logs/%A_%a.out]")),
        "{}",
        calls[0]
    );
    assert!(!calls[1].contains("--array") && calls[1].contains("[--partition=short]"), "{}", calls[1]);
    assert!(calls[1].contains("[--dependency=afterok:42]"), "{}", calls[1]);
    let _ = std::fs::remove_dir_all(&base);
}

/// A schedule copied from another run's directory is not taken for this
/// run's (the merge names it), and a torn one is solved again by its shard.
#[test]
fn a_foreign_or_torn_schedule_is_not_a_finished_run() {
    let dir = temp_dir("foreign");
    for i in 0..2 {
        let (code, _, err) = solve(&dir, &["--shard", &format!("{i}/2")]);
        assert_eq!(code, 0, "{err}");
    }
    let run = |m: &str| dir.join(format!("quickstart/uavs-2/{m}"));
    std::fs::copy(run("greedy-online").join("schedule.json"), run("greedy-offline").join("schedule.json")).unwrap();
    let (code, _, err) = solve(&dir, &["--merge"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("holds a schedule of `greedy-online`, not of `greedy-offline`"), "{err}");
    // Its shard solves it again; then a torn schedule the same way.
    let (code, _, err) = solve(&dir, &["--shard", "0/1"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("1 run(s) written, 3 already finished"), "{err}");
    let s = std::fs::read(run("greedy-online").join("schedule.json")).unwrap();
    std::fs::write(run("greedy-online").join("schedule.json"), &s[..s.len() / 2]).unwrap();
    let (code, _, err) = solve(&dir, &["--shard", "0/1"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("1 run(s) written, 3 already finished"), "{err}");
    let (code, _, err) = solve(&dir, &["--merge"]);
    assert_eq!(code, 0, "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
