//! `dlrc reproduce`: the quick grid runs every available method on the
//! faithful scenarios with every schedule verified, writes every output,
//! and a reproduction killed with SIGKILL resumes without losing or
//! repeating a run, writing the same bytes as an uninterrupted one.
#![allow(clippy::disallowed_methods)]

mod common;

use common::{manifest_dir, run_dlrc};
use dlrc::reproduce::{self, RunRecord, Target};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dlrc-reproduce-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn records(path: &Path) -> Vec<RunRecord> {
    let text = std::fs::read_to_string(path).unwrap();
    let (recs, bad) = reproduce::parse_results(&text);
    assert_eq!(bad, 0, "{text}");
    recs
}

fn grid_size(t: Target) -> usize {
    reproduce::experiments(t, true, false).iter().map(|e| reproduce::jobs(e).unwrap().0.len()).sum()
}

#[test]
fn the_quick_reproduction_verifies_every_schedule_and_writes_every_output() {
    let out = scratch("all");
    let (code, _, err) = run_dlrc(&["reproduce", "all", "--quick", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    for t in [Target::Table3, Target::Fig3, Target::Fig4, Target::Sensitivity] {
        let dir = out.join(t.name());
        let recs = records(&dir.join("runs.jsonl"));
        assert_eq!(recs.len(), grid_size(t), "{}", t.name());
        assert!(recs.iter().all(|r| r.verified()), "{}: {:?}", t.name(), recs.iter().find(|r| !r.verified()));
        // Every available method of the scenario ran, chain-offline included.
        if t != Target::Sensitivity {
            for m in ["greedy-offline", "greedy-online", "chain-offline", "pso", "ga"] {
                assert!(recs.iter().any(|r| r.method == m), "{}: no {m}", t.name());
            }
        }
        let md = std::fs::read_to_string(dir.join(format!("{}.md", t.name()))).unwrap();
        assert!(md.contains("schedules verify"), "{md}");
        let csv = std::fs::read_to_string(dir.join("runs.csv")).unwrap();
        assert_eq!(csv.lines().count(), recs.len() + 1);
        for f in std::fs::read_dir(&dir).unwrap().flatten() {
            let p = f.path();
            if p.extension().is_some_and(|e| e == "svg") {
                let svg = std::fs::read_to_string(&p).unwrap();
                assert!(svg.starts_with("<svg") && svg.contains("</svg>") && svg.len() > 2000, "{}", p.display());
            }
        }
    }
    let page = std::fs::read_to_string(out.join("results.md")).unwrap();
    for needle in ["Table III", "Fig. 3", "Fig. 4", "Sensitivity", "energy, paper", "below the hover power", "cannot"] {
        assert!(page.contains(needle), "results.md lacks {needle:?}");
    }
    // Images are linked relative to the page.
    assert!(page.contains("](fig4/fig4.svg)"), "{page}");
    // The disagreements with Table III are explained beside it; outside a
    // checkout, the links into the docs become plain text naming the page.
    assert!(page.contains("Where ours differ from the paper's Table III"), "{page}");
    assert!(page.contains("in dlrc's docs/methods.md") && !page.contains("](docs:"), "{page}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn fig2_alone_cannot_run_without_drl_sdr() {
    let out = scratch("fig2");
    let (code, _, err) = run_dlrc(&["reproduce", "fig2", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("mappo"), "{err}");
}

/// `dlrc reproduce fig2 --learners --quick` trains 5 learner seeds, each
/// beside its frozen-policy control (`actor_lr 0`), and writes the page,
/// the bands (learning and control in each) and each run's checkpoint;
/// run again (with
/// or without `--learners`) it trains nothing and writes the same page;
/// `--retrain` trains every seed again, to the same weights.
#[test]
fn fig2_trains_five_seeds_once_and_regenerates_from_their_checkpoints() {
    let out = scratch("fig2-learners");
    let o = out.to_str().unwrap();
    // A reward plot of an earlier run (a GAE learner) is removed.
    std::fs::create_dir_all(out.join("fig2")).unwrap();
    std::fs::write(out.join("fig2/fig2-reward.svg"), "<svg/>").unwrap();
    let (code, _, err) = run_dlrc(&["reproduce", "fig2", "--learners", "--quick", "--out", o]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("fig2: 160 episodes trained"), "{err}");
    let dir = out.join("fig2");
    for f in [
        "fig2.md",
        "fig2-sampled.svg",
        "fig2-energy.svg",
        "seed-1/state.json",
        "seed-5/train.csv",
        "control-5/state.json",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    // The default `advantage rank` returns no reward: no reward curve,
    // and none left from before.
    assert!(!dir.join("fig2-reward.svg").exists());
    let energy = std::fs::read_to_string(dir.join("fig2-energy.svg")).unwrap();
    assert!(energy.contains("learning") && energy.contains("frozen-policy control"), "{energy:.600}");
    let page = std::fs::read_to_string(dir.join("fig2.md")).unwrap();
    for needle in
        ["| 5 |", "initial policy", "`chain-offline`", "fig2-energy.svg", "frozen-policy control", "learning's share"]
    {
        assert!(page.contains(needle), "fig2.md lacks {needle:?}:\n{page}");
    }
    // The control's policy never moved: its last greedy run is its first.
    let rows =
        dlrc::methods::mappo::log::decode(&std::fs::read_to_string(dir.join("control-2/train.csv")).unwrap()).unwrap();
    let greedy: Vec<f64> = rows.iter().filter_map(|r| r.greedy_energy()).collect();
    assert!(greedy.windows(2).all(|w| w[0] == w[1]), "{greedy:?}");
    let weights = std::fs::read(dir.join("seed-3/policy.safetensors")).unwrap();
    for args in
        [&["reproduce", "fig2", "--learners", "--quick", "--out", o][..], &["reproduce", "fig2", "--quick", "--out", o]]
    {
        let (code, _, err) = run_dlrc(args);
        assert_eq!(code, 0, "{err}");
        assert!(err.contains("fig2: 0 episodes trained"), "{args:?}: {err}");
        assert_eq!(std::fs::read_to_string(dir.join("fig2.md")).unwrap(), page, "{args:?}");
    }
    let (code, _, err) = run_dlrc(&["reproduce", "fig2", "--learners", "--retrain", "--quick", "--out", o]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("fig2: 160 episodes trained"), "{err}");
    assert_eq!(std::fs::read(dir.join("seed-3/policy.safetensors")).unwrap(), weights, "a retrained seed differs");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_reproduction_killed_with_sigkill_resumes_and_loses_nothing() {
    let killed = scratch("killed");
    let results = killed.join("fig4").join("runs.jsonl");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_dlrc"))
        .args(["reproduce", "fig4", "--quick", "--threads", "1", "--out", killed.to_str().unwrap()])
        .current_dir(manifest_dir())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Wait for the first finished run, then kill at once.
    let t0 = Instant::now();
    loop {
        let lines = std::fs::read_to_string(&results).map(|t| t.matches('\n').count()).unwrap_or(0);
        if lines >= 1 {
            break;
        }
        assert!(child.try_wait().unwrap().is_none(), "dlrc ended before writing a run");
        assert!(t0.elapsed() < Duration::from_secs(300), "no run finished in 5 minutes");
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap(); // SIGKILL
    let status = child.wait().unwrap();
    assert!(status.code().is_none(), "dlrc finished before it could be killed: {status}");
    let before = records(&results);
    let total = grid_size(Target::Fig4);
    assert!(!before.is_empty() && before.len() < total, "{} of {total} runs before the kill", before.len());
    // A write torn by the kill: half a record without its newline.
    let line = reproduce::record_line(&before[0]);
    let mut text = std::fs::read_to_string(&results).unwrap();
    text.push_str(&line[..line.len() / 2]);
    std::fs::write(&results, text).unwrap();

    let (code, _, err) = run_dlrc(&["reproduce", "fig4", "--quick", "--out", killed.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains(&format!("{} already in", before.len())), "{err}");
    assert!(err.contains("dropping 1 line(s) that are unreadable"), "{err}");
    let after = records(&results);
    assert_eq!(after.len(), total, "every run once");
    let mut keys: Vec<&str> = after.iter().map(|r| r.key.as_str()).collect();
    keys.sort();
    keys.dedup();
    assert_eq!(keys.len(), total, "no run repeated");
    assert_eq!(&after[..before.len()], &before[..], "finished runs are kept as they were");

    // The same bytes as an uninterrupted reproduction.
    let clean = scratch("clean");
    let (code, _, err) =
        run_dlrc(&["reproduce", "fig4", "--quick", "--threads", "2", "--out", clean.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    for f in ["fig4.md", "fig4.svg", "runs.csv"] {
        let a = std::fs::read(killed.join("fig4").join(f)).unwrap();
        let b = std::fs::read(clean.join("fig4").join(f)).unwrap();
        assert!(a == b, "{f} differs between the resumed and the clean reproduction");
    }
    let _ = std::fs::remove_dir_all(&killed);
    let _ = std::fs::remove_dir_all(&clean);
}

/// docs/results comes from `dlrc reproduce all` on the current scenarios:
/// every run of today's full grid is in its results files (a changed
/// scenario changes the runs' fingerprints), and on the faithful
/// scenarios every schedule verifies.
#[test]
fn docs_results_come_from_the_current_full_grid() {
    let docs = manifest_dir().join("docs/results");
    for t in [Target::Table3, Target::Fig3, Target::Fig4, Target::Sensitivity] {
        let recs = records(&docs.join(t.name()).join("runs.jsonl"));
        let keys: std::collections::HashSet<&str> = recs.iter().map(|r| r.key.as_str()).collect();
        for exp in reproduce::experiments(t, false, false) {
            for j in reproduce::jobs(&exp).unwrap().0 {
                assert!(
                    keys.contains(j.key.as_str()),
                    "docs/results/{} lacks {}: regenerate with `dlrc reproduce all --out docs/results --page docs/results.md`",
                    t.name(),
                    j.key
                );
            }
        }
        if t != Target::Sensitivity {
            assert!(recs.iter().all(|r| r.verified()), "{}", t.name());
        }
    }
    // Table III's and Fig. 3's DRL rows, each learner run beside its
    // frozen-policy control, trained by the current learner (their keys
    // carry its revision), and each page's section on them.
    for t in [Target::Table3, Target::Fig3] {
        let recs = records(&docs.join(t.name()).join("runs.jsonl"));
        let keys: std::collections::HashSet<&str> = recs.iter().map(|r| r.key.as_str()).collect();
        let full = reproduce::jobs(&reproduce::experiments(t, false, true)[0]).unwrap().0;
        assert!(full.iter().any(|j| j.control));
        for j in full.iter().filter(|j| dlrc::catalogue::method(j.method).is_some_and(|s| s.learns())) {
            assert!(keys.contains(j.key.as_str()), "docs/results/{} lacks {}: `--learners`", t.name(), j.key);
        }
        let page = std::fs::read_to_string(docs.join(t.name()).join(format!("{}.md", t.name()))).unwrap();
        assert!(page.contains("### The DRL rows beside their controls") && page.contains("| frozen-policy control |"));
    }
    let page = std::fs::read_to_string(manifest_dir().join("docs/results.md")).unwrap();
    assert!(page.contains("Generated by `dlrc reproduce all --out docs/results --page docs/results.md`"));
    // Fig. 2 from its kept checkpoints: every seed trained to the default
    // episodes, and the page regenerated from them.
    assert!(
        page.contains("## Fig. 2: DRL-SDR training convergence") && page.contains("](results/fig2/fig2-energy.svg)")
    );
    // Each learner seed beside its frozen-policy control, both kept.
    for k in 1..=5 {
        for arm in ["seed", "control"] {
            let csv = std::fs::read_to_string(docs.join(format!("fig2/{arm}-{k}/train.csv"))).unwrap();
            let last = dlrc::methods::mappo::log::decode(&csv).unwrap().last().map(|r| r.episode).unwrap();
            assert_eq!(last, 2000, "fig2 {arm} {k}");
            assert!(docs.join(format!("fig2/{arm}-{k}/policy.safetensors")).is_file());
        }
    }
    // The certified gaps: a bound for every instance of every grid, every
    // verified run at or above its instance's bound (the sensitivity
    // readings' models included), and each page's gap table with no
    // defect line.
    for t in [Target::Table3, Target::Fig3, Target::Fig4, Target::Sensitivity] {
        let text = std::fs::read_to_string(docs.join(t.name()).join("bounds.jsonl")).unwrap();
        let bounds = reproduce::parse_bounds(&text);
        let recs = records(&docs.join(t.name()).join("runs.jsonl"));
        for exp in reproduce::experiments(t, false, false) {
            let jobs = reproduce::jobs(&exp).unwrap().0;
            for (key, job) in reproduce::bound_jobs(&jobs) {
                let b = bounds
                    .iter()
                    .find(|b| b.key == key)
                    .unwrap_or_else(|| panic!("docs/results/{} lacks the bound {key}", t.name()));
                assert!(b.lower_bound_j.is_finite() && b.lower_bound_j > 0.0, "{key}: {}", b.lower_bound_j);
                let mine = recs.iter().filter(|r| r.instance == job.ir.instance && r.reading == job.reading);
                for r in mine.filter(|r| r.verified()) {
                    assert!(
                        r.energy_j >= b.lower_bound_j,
                        "{} {} {}: {} J below the bound {} J",
                        t.name(),
                        r.instance,
                        r.method,
                        r.energy_j,
                        b.lower_bound_j
                    );
                }
            }
        }
        let page = std::fs::read_to_string(docs.join(t.name()).join(format!("{}.md", t.name()))).unwrap();
        assert!(page.contains("### Certified gaps") && page.contains("| lower bound (x1e5 J, mean) |"), "{}", t.name());
        assert!(!page.contains("Defect"), "a schedule below its bound on the {} page", t.name());
    }
}

/// Table III's certified gaps meet the targets of docs/milp.md ("Closing
/// the gap"): on every instance the best verified complete run (no
/// frozen-policy control) lies within 1.5 % of the proven bound, and on
/// the mean over the layout seeds within 1.0 % at every M.
#[test]
fn table3s_certified_gaps_meet_their_targets() {
    let docs = manifest_dir().join("docs/results/table3");
    let bounds = reproduce::parse_bounds(&std::fs::read_to_string(docs.join("bounds.jsonl")).unwrap());
    let recs = records(&docs.join("runs.jsonl"));
    let mut per_m: std::collections::BTreeMap<u64, Vec<f64>> = std::collections::BTreeMap::new();
    for b in &bounds {
        let best = recs
            .iter()
            .filter(|r| r.run.instance == b.instance && !r.control && r.run.verified())
            .filter(|r| r.run.devices_collected == r.run.devices_total)
            .map(|r| r.run.energy_j)
            .fold(f64::INFINITY, f64::min);
        let gap = best / b.lower_bound_j - 1.0;
        assert!(
            gap <= 0.015,
            "{}: best verified {best} J, {:.2} % above the bound {} J",
            b.instance,
            100.0 * gap,
            b.lower_bound_j
        );
        per_m.entry(b.x as u64).or_default().push(gap);
    }
    assert_eq!(per_m.len(), 5, "M = 1..5");
    for (m, gaps) in per_m {
        assert_eq!(gaps.len(), 3, "M = {m}: three layout seeds");
        let mean = gaps.iter().sum::<f64>() / gaps.len() as f64;
        assert!(mean <= 0.010, "M = {m}: mean gap {:.2} %", 100.0 * mean);
    }
}

/// Without `--learners`, a learning method's finished runs are shown, in
/// the grid's order, once every one of its runs of the grid has finished;
/// a method with a run missing stays skipped, and nothing is trained.
#[test]
fn finished_learner_runs_are_shown_without_retraining() {
    let exp = reproduce::experiments(Target::Table3, true, false).remove(0);
    let with = reproduce::experiments(Target::Table3, true, true).remove(0);
    let (jobs, skipped) = reproduce::jobs(&exp).unwrap();
    let (full, _) = reproduce::jobs(&with).unwrap();
    assert!(skipped.iter().any(|(m, _)| m == "mappo") && skipped.iter().any(|(m, _)| m == "drl-sc"));
    let missing = full.iter().rposition(|j| j.method == "drl-sc").unwrap();
    let have: std::collections::HashSet<String> =
        full.iter().enumerate().filter(|(i, _)| *i != missing).map(|(_, j)| j.key.clone()).collect();
    let (got, still) = reproduce::reuse_learners(jobs.clone(), skipped.clone(), full.clone(), &have);
    let keys: Vec<&str> = got.iter().map(|j| j.key.as_str()).collect();
    let want: Vec<&str> = full.iter().filter(|j| j.method != "drl-sc").map(|j| j.key.as_str()).collect();
    assert_eq!(keys, want);
    assert!(still.iter().any(|(m, _)| m == "drl-sc") && !still.iter().any(|(m, _)| m == "mappo"));
    let (got, still) = reproduce::reuse_learners(jobs.clone(), skipped.clone(), full, &Default::default());
    assert_eq!(got.len(), jobs.len());
    assert_eq!(still, skipped);
}
