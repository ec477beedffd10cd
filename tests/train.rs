//! `dlrc train`: a run killed with SIGKILL and resumed gives the same
//! weights, optimiser state and train.csv episodes as an uninterrupted run.
#![allow(clippy::disallowed_methods)]

mod common;

use common::{manifest_dir, run_dlrc};
use std::path::{Path, PathBuf};

const OPTS: [&str; 6] =
    ["--set", "solver.mappo.hidden=16", "--set", "solver.mappo.envs=4", "--set", "solver.mappo.minibatch=64"];

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dlrc-train-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn train(out: &Path, episodes: &str, extra: &[&str]) -> (i32, String, String) {
    let o = out.to_string_lossy().to_string();
    let mut args = vec!["train", "scenarios/quickstart.dlr", "--episodes", episodes, "--every", "4", "--out", &o];
    args.extend(OPTS);
    args.extend(extra);
    run_dlrc(&args)
}

/// The rows of a train.csv without the wall time and the greedy
/// evaluation's columns (read by name): a resumed session evaluates the
/// policy it starts from, so those record its own evaluations.
fn episodes_in(csv: &Path) -> Vec<dlrc::methods::mappo::log::TrainRow> {
    let rows = dlrc::methods::mappo::log::decode(&std::fs::read_to_string(csv).unwrap()).unwrap();
    rows.into_iter()
        .map(|r| dlrc::methods::mappo::log::TrainRow {
            wall_s: 0.0,
            greedy_episode: None,
            greedy_energy_j: None,
            greedy_devices: None,
            greedy_landed: None,
            greedy_reflown_energy_j: None,
            ..r
        })
        .collect()
}

/// A checkpoint's state without the digest of its train.csv rows (their
/// wall times differ from run to run).
fn state_but_rows(dir: &Path) -> serde_json::Value {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("state.json")).unwrap()).unwrap();
    assert!(v["train"]["sha256"].is_string(), "no train.csv digest: {v}");
    v["train"]["sha256"] = serde_json::Value::Null;
    v
}

#[test]
fn a_killed_run_resumes_to_the_same_weights() {
    killed_and_resumed("plain", &[]);
}

/// With `elite on` the checkpoint carries the best episode seen, which the
/// next iterations replay and train on.
#[test]
fn a_killed_run_with_an_elite_resumes_to_the_same_weights() {
    let opts = [
        "--set",
        "solver.mappo.advantage=rank",
        "--set",
        "solver.mappo.refly=scored",
        "--set",
        "solver.mappo.elite=on",
    ];
    killed_and_resumed("elite", &opts);
}

fn killed_and_resumed(name: &str, extra: &[&str]) {
    let (clean, killed) = (scratch(&format!("{name}-clean")), scratch(&format!("{name}-killed")));
    let (code, _, err) = train(&clean, "24", extra);
    assert_eq!(code, 0, "{err}");
    // A real SIGKILL once the first checkpoint is on disk.
    let o = killed.to_string_lossy().to_string();
    let mut args = vec!["train", "scenarios/quickstart.dlr", "--episodes", "24", "--every", "4", "--out", &o];
    args.extend(OPTS);
    args.extend(extra);
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_dlrc"))
        .args(&args)
        .current_dir(manifest_dir())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let state = killed.join("quickstart/state.json");
    let t0 = std::time::Instant::now();
    while !state.is_file() && t0.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let _ = child.kill();
    let _ = child.wait();
    assert!(state.is_file(), "no checkpoint before the kill");
    let (code, _, err) = train(&killed, "24", &[extra, &["--resume"]].concat());
    assert_eq!(code, 0, "{err}");
    if !extra.is_empty() {
        let state = std::fs::read_to_string(clean.join("quickstart/state.json")).unwrap();
        assert!(state.contains("\"elite\""), "no elite in the checkpoint: {state}");
    }
    let a = std::fs::read(clean.join("quickstart/policy.safetensors")).unwrap();
    let b = std::fs::read(killed.join("quickstart/policy.safetensors")).unwrap();
    assert!(a == b, "the policy differs between the resumed and the uninterrupted run");
    assert_eq!(state_but_rows(&clean.join("quickstart")), state_but_rows(&killed.join("quickstart")));
    // train.csv: the same episodes (wall time aside).
    assert_eq!(episodes_in(&clean.join("quickstart/train.csv")), episodes_in(&killed.join("quickstart/train.csv")));
    assert!(clean.join("quickstart/convergence.svg").is_file());
    // A checkpoint of other options is refused, not loaded.
    let o = killed.to_string_lossy().to_string();
    let (code, _, err) = run_dlrc(&[
        "train",
        "scenarios/quickstart.dlr",
        "--episodes",
        "28",
        "--resume",
        "--out",
        &o,
        "--set",
        "solver.mappo.hidden=8",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("cannot resume"), "{err}");
    let _ = std::fs::remove_dir_all(&clean);
    let _ = std::fs::remove_dir_all(&killed);
}

#[test]
fn several_seeds_train_apart_and_share_a_band_plot() {
    let out = scratch("seeds");
    let (code, stdout, err) = train(&out, "8", &["--seeds", "2"]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("band over 2 seeds"), "{stdout}");
    let q = out.join("quickstart");
    for f in ["convergence.svg", "convergence.png", "seed-1/state.json", "seed-2/train.csv"] {
        assert!(q.join(f).is_file(), "{f} missing");
    }
    // Rank advantages (the default) train no critic and return no reward:
    // no value loss or reward to plot, no such column.
    assert!(!q.join("convergence-value-loss.svg").exists() && !q.join("convergence-reward.svg").exists());
    let csv = std::fs::read_to_string(q.join("seed-1/train.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    assert!(!header.contains(&"value_loss") && !header.contains(&"reward"), "{header:?}");
    assert!(dlrc::methods::mappo::log::decode(&csv).unwrap().iter().all(|r| r.value_loss.is_none()));
    let a = std::fs::read(q.join("seed-1/policy.safetensors")).unwrap();
    let b = std::fs::read(q.join("seed-2/policy.safetensors")).unwrap();
    assert!(a != b, "two seeds trained the same weights");
    let energy = std::fs::read_to_string(q.join("convergence.svg")).unwrap();
    assert!(energy.contains("range over seeds") && energy.contains("greedy run energy"), "{energy:.400}");
    let _ = std::fs::remove_dir_all(&out);
}

/// `solver mappo { checkpoint "DIR" }`: `dlrc solve` flies the policy that
/// `dlrc train --out DIR` wrote (training no further when it has had its
/// episodes), and refuses a checkpoint of other options.
#[test]
fn solve_flies_a_trained_checkpoint() {
    let (dir, out) = (scratch("ckpt"), scratch("ckpt-solve"));
    let (code, _, err) = train(&dir, "240", &[]);
    assert_eq!(code, 0, "{err}");
    let ck = format!("solver.mappo.checkpoint=\"{}\"", dir.display());
    let o = out.to_string_lossy().to_string();
    let mut args = vec!["solve", "scenarios/quickstart.dlr", "--method", "mappo", "--out", &o, "--set", &ck];
    args.extend(["--set", "solver.mappo.episodes=240"]);
    args.extend(OPTS);
    let (code, stdout, err) = run_dlrc(&args);
    assert_eq!(code, 0, "{stdout}{err}");
    let report = std::fs::read_to_string(out.join("quickstart/report.md")).unwrap();
    assert!(report.contains("started from the checkpoint (trained 240 episodes); 0 more trained here"), "{report}");
    // Other network sizes: refused, with the reason.
    let mut bad = args.clone();
    bad.extend(["--set", "solver.mappo.hidden=24"]);
    let (code, stdout, err) = run_dlrc(&bad);
    assert_eq!(code, 2, "{stdout}{err}");
    assert!(format!("{stdout}{err}").contains("cannot use the checkpoint"), "{stdout}{err}");
    let _ = (std::fs::remove_dir_all(&dir), std::fs::remove_dir_all(&out));
}

/// `--backend tch` in a build without the `tch` feature is refused with
/// the rebuild to make (exit 2), before any training.
#[cfg(not(feature = "tch"))]
#[test]
fn the_libtorch_backend_needs_its_feature() {
    let out = scratch("no-tch");
    let (code, _, err) = train(&out, "4", &["--backend", "tch"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--features tch"), "{err}");
    assert!(!out.exists(), "nothing is written");
}

/// A corrupt checkpoint is refused with its reason (exit 2), never a panic
/// or a run on NaN weights: a non-ASCII stream seed, an impossible episode
/// count, an edited value normaliser, NaN weights.
#[test]
fn a_corrupt_checkpoint_is_refused_with_its_reason() {
    let dir = scratch("corrupt");
    let (code, _, err) = train(&dir, "8", &[]);
    assert_eq!(code, 0, "{err}");
    let state_path = dir.join("quickstart/state.json");
    let good_state = std::fs::read_to_string(&state_path).unwrap();
    let good: serde_json::Value = serde_json::from_str(&good_state).unwrap();
    let edit = |f: &dyn Fn(&mut serde_json::Value)| {
        let mut v = good.clone();
        f(&mut v);
        std::fs::write(&state_path, serde_json::to_string(&v).unwrap()).unwrap();
    };
    type Edit = Box<dyn Fn(&mut serde_json::Value)>;
    let cases: Vec<(&str, Edit)> = vec![
        ("malformed stream seed", Box::new(|v| v["rng_seed"] = "é".repeat(32).into())),
        ("beyond what training can reach", Box::new(|v| v["episodes"] = u64::MAX.into())),
        ("value normaliser", Box::new(|v| v["value_norm"][0] = 2.0.into())),
    ];
    for (why, f) in &cases {
        edit(f.as_ref());
        let (code, stdout, err) = train(&dir, "12", &["--resume"]);
        assert_eq!(code, 2, "{why}: {stdout}{err}");
        assert!(err.contains(why), "{why}: {err}");
    }
    std::fs::write(&state_path, &good_state).unwrap();
    // NaN in the actor's first weight matrix.
    let st_path = dir.join("quickstart/policy.safetensors");
    let bytes = std::fs::read(&st_path).unwrap();
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let mut tensors: Vec<(String, Vec<usize>, Vec<u8>)> =
        st.tensors().into_iter().map(|(n, t)| (n, t.shape().to_vec(), t.data().to_vec())).collect();
    let w = tensors.iter_mut().find(|t| t.0 == "actor.0.weight").unwrap();
    w.2[..4].copy_from_slice(&f32::NAN.to_le_bytes());
    let views: Vec<(String, safetensors::tensor::TensorView<'_>)> = tensors
        .iter()
        .map(|(n, s, d)| {
            (n.clone(), safetensors::tensor::TensorView::new(safetensors::Dtype::F32, s.clone(), d).unwrap())
        })
        .collect();
    let edited = safetensors::serialize(views, None).unwrap();
    std::fs::write(&st_path, &edited).unwrap();
    // The state names the edited file (else it is refused as another
    // checkpoint's policy before its weights are read).
    let mut v = good.clone();
    v["policy_sha256"] = dlrc::methods::mappo::checkpoint::sha256(&edited).into();
    std::fs::write(&state_path, serde_json::to_string(&v).unwrap()).unwrap();
    let (code, stdout, err) = train(&dir, "12", &["--resume"]);
    assert_eq!(code, 2, "{stdout}{err}");
    assert!(err.contains("not a finite number"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The pieces of a checkpoint that do not belong together, each refused
/// with its reason (exit 2), never trained on or replaced: no state, a
/// policy of another episode beside the state (for `train --resume` and for
/// `solve`), a train.csv truncated, of another seed or junk; and training
/// afresh into a directory that holds a training needs `--force`.
#[test]
fn mixed_checkpoint_pieces_are_refused() {
    let (a, b) = (scratch("mix-a"), scratch("mix-b"));
    let (qa, qb) = (a.join("quickstart"), b.join("quickstart"));
    let (code, _, err) = train(&a, "8", &[]);
    assert_eq!(code, 0, "{err}");
    let state8 = std::fs::read(qa.join("state.json")).unwrap();
    let policy8 = std::fs::read(qa.join("policy.safetensors")).unwrap();
    let (code, _, err) = train(&a, "16", &["--resume"]);
    assert_eq!(code, 0, "{err}");
    let (state16, policy16) =
        (std::fs::read(qa.join("state.json")).unwrap(), std::fs::read(qa.join("policy.safetensors")).unwrap());
    let csv16 = std::fs::read(qa.join("train.csv")).unwrap();
    let (code, _, err) = train(&b, "16", &["--seed", "2"]);
    assert_eq!(code, 0, "{err}");
    let refused = |why: &str, args: &[&str]| {
        let (code, stdout, err) = train(&a, "20", args);
        assert_eq!(code, 2, "{why}: {stdout}{err}");
        assert!(err.contains(why), "{why}: {err}");
        assert_eq!(
            std::fs::read(qa.join("policy.safetensors")).ok().as_deref(),
            Some(&policy16[..]),
            "{why}: the policy was replaced"
        );
    };
    let restore = || {
        std::fs::write(qa.join("state.json"), &state16).unwrap();
        std::fs::write(qa.join("policy.safetensors"), &policy16).unwrap();
        std::fs::write(qa.join("train.csv"), &csv16).unwrap();
    };
    // 1. No state.json: not a fresh start.
    std::fs::remove_file(qa.join("state.json")).unwrap();
    refused("but no state.json", &["--resume"]);
    restore();
    // 2. The 16-episode policy beside the 8-episode state.
    std::fs::write(qa.join("state.json"), &state8).unwrap();
    refused(
        "policy.safetensors (of episode 16) is not the policy state.json (of episode 8) was written with",
        &["--resume"],
    );
    let ck = format!("solver.mappo.checkpoint=\"{}\"", a.display());
    let o = scratch("mix-solve").to_string_lossy().to_string();
    let mut args = vec!["solve", "scenarios/quickstart.dlr", "--method", "mappo", "--out", &o, "--set", &ck];
    args.extend(OPTS);
    let (code, stdout, err) = run_dlrc(&args);
    assert_eq!(code, 2, "{stdout}{err}");
    assert!(format!("{stdout}{err}").contains("the pieces of two checkpoints are mixed"), "{stdout}{err}");
    restore();
    // 3. train.csv truncated, another seed's, junk.
    let text = String::from_utf8(csv16.clone()).unwrap();
    let short: String = text.lines().take(10).map(|l| format!("{l}\n")).collect();
    std::fs::write(qa.join("train.csv"), short).unwrap();
    refused("train.csv has 9 rows, fewer than the 16", &["--resume"]);
    std::fs::copy(qb.join("train.csv"), qa.join("train.csv")).unwrap();
    refused("train.csv's first 16 rows are not those state.json was written with", &["--resume"]);
    std::fs::write(qa.join("train.csv"), "junk\n".repeat(40)).unwrap();
    refused("train.csv's first 16 rows are not those state.json was written with", &["--resume"]);
    restore();
    // 4. Afresh into the directory: refused, then replaced with --force.
    refused(
        "already holds a training (a checkpoint of 16 episodes): `--resume` goes on from it, `--force` replaces it",
        &[],
    );
    let (code, _, err) = train(&a, "8", &["--force"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read(qa.join("policy.safetensors")).unwrap(), policy8, "--force trains afresh, bit for bit");
    // A training cut off between its policy and its state: the state's own
    // policy, kept beside the new one, is the one resumed from.
    std::fs::write(qa.join("policy.kept.safetensors"), &policy8).unwrap();
    std::fs::write(qa.join("policy.safetensors"), &policy16).unwrap();
    let (code, _, err) = train(&a, "16", &["--resume"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("resuming") && err.contains("at episode 8"), "{err}");
    assert_eq!(
        std::fs::read(qa.join("policy.safetensors")).unwrap(),
        policy16,
        "resumed from the kept policy, bit for bit"
    );
    assert!(!qa.join("policy.kept.safetensors").exists());
    let _ = (std::fs::remove_dir_all(&a), std::fs::remove_dir_all(&b), std::fs::remove_dir_all(&o));
}

/// `solver mappo { control on }`: a single solve records its frozen-policy
/// control, and the control recorded is the run with `actor_lr 0` itself
/// (the same energy, bit for bit), with learning's gain in words.
#[test]
fn a_solve_records_its_control_when_asked() {
    let (a, b) = (scratch("control-on"), scratch("control-direct"));
    let solve = |out: &Path, extra: &[&str]| {
        let o = out.to_string_lossy().to_string();
        let mut args = vec!["solve", "scenarios/quickstart.dlr", "--method", "mappo", "--out", &o, "--no-bound"];
        args.extend(["--set", "solver.mappo.episodes=96"]);
        args.extend(OPTS);
        args.extend(extra);
        let (code, stdout, err) = run_dlrc(&args);
        assert_eq!(code, 0, "{stdout}{err}");
        let run: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("quickstart/run.json")).unwrap()).unwrap();
        let sched: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("quickstart/schedule.json")).unwrap()).unwrap();
        (run, sched["summary"]["total_energy_j"].as_f64().unwrap())
    };
    let (run, _) = solve(&a, &["--set", "solver.mappo.control=on"]);
    let (direct, direct_j) = solve(&b, &["--set", "solver.mappo.actor_lr=0"]);
    let control = &run["learning"]["control"];
    assert_eq!(control["energy_j"].as_f64(), Some(direct_j), "{run}");
    assert_eq!(control["complete"].as_bool(), Some(true), "{run}");
    assert!(direct["learning"].get("control").is_none(), "{direct}");
    let report = std::fs::read_to_string(a.join("quickstart/report.md")).unwrap();
    assert!(report.contains("the frozen-policy control (the same search, `actor_lr 0`) flew"), "{report}");
    assert!(report.contains("learning's gain over its frozen-policy control"), "{report}");
    let _ = (std::fs::remove_dir_all(&a), std::fs::remove_dir_all(&b));
}
