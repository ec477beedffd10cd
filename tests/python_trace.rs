//! The trace the Python binding is held to (`python/tests/test_env.py`):
//! one episode of the quickstart's `mappo` MDP under seeded random actions
//! drawn from the parallel masks (each UAV's masks against the others
//! where they are, what `dlrc.parallel_env` offers), with every step's
//! actions, reward terms, masks, positions and some observations. This
//! test recomputes it and requires the committed file to match, so the
//! file cannot go stale; `DLRC_BLESS=1` rewrites it.
#![allow(clippy::disallowed_methods)]

mod common;

use common::{DirLoader, manifest_dir};
use dlrc::env::{AgentAction, Env};
use serde_json::{Value, json};

const FIXTURE: &str = "python/tests/data/trace-quickstart.json";

/// A small seeded generator (SplitMix64), so the trace depends on no crate's stream.
struct Mix(u64);

impl Mix {
    fn below(&mut self, n: usize) -> usize {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) % n as u64) as usize
    }
}

fn bits(m: &[bool]) -> String {
    m.iter().map(|b| if *b { '1' } else { '0' }).collect()
}

fn trace() -> Value {
    let loader = DirLoader { root: manifest_dir().to_path_buf() };
    let out = dlrc::compile("scenarios/quickstart.dlr", &loader, &[]);
    assert!(!out.has_errors(), "{:?}", out.diagnostics);
    let mdp = dlrc::methods::mdp(&out.instances[0], "mappo").unwrap();
    let inst = dlrc::model::Instance::from_ir(&mdp.ir);
    let mut env = Env::new(&inst, dlrc::methods::lower_layer(&mdp.ir), mdp.env);
    env.reset();
    let m = env.agents();
    let [nd, nh, ns] = env.heads();
    let (mut d, mut h, mut s) = (vec![false; nd], vec![false; nh], vec![false; ns]);
    let mut obs = vec![0.0; env.obs_dim()];
    let mut rng = Mix(2026);
    let mut steps = Vec::new();
    for t in 0.. {
        let mut joint = Vec::with_capacity(m);
        let mut masks = Vec::new();
        let mut observed = Vec::new();
        for u in 0..m {
            env.masks(u, &[], &mut d, &mut h, &mut s);
            masks.push(format!("{}|{}|{}", bits(&d), bits(&h), bits(&s)));
            let pick = |m: &[bool], rng: &mut Mix| {
                let allowed: Vec<usize> = (0..m.len()).filter(|&i| m[i]).collect();
                allowed[rng.below(allowed.len())] as u32
            };
            joint.push(AgentAction {
                device: pick(&d, &mut rng),
                heading: pick(&h, &mut rng),
                speed: pick(&s, &mut rng),
            });
            if t % 10 == 0 {
                env.observe(u, &mut obs);
                observed.push(json!(obs));
            }
        }
        let o = env.step(&joint);
        let r = o.reward;
        let positions: Vec<[f64; 3]> = env.sim().pos.clone();
        steps.push(json!({
            "masks": masks,
            "obs": if observed.is_empty() { Value::Null } else { json!(observed) },
            "actions": joint.iter().map(|a| [a.device, a.heading, a.speed]).collect::<Vec<_>>(),
            "reward": r.total(),
            "terms": [r.collect, r.qos, r.energy, r.distance, r.terminal],
            "done": o.done,
            "truncated": o.truncated,
            "positions": positions,
        }));
        if o.done || o.truncated {
            break;
        }
    }
    let energy: f64 = env.sim().energy_j.iter().sum();
    json!({
        "scenario": "scenarios/quickstart.dlr",
        "method": "mappo",
        "agents": m,
        "heads": [nd, nh, ns],
        "energy_j": energy,
        "steps": steps,
    })
}

#[test]
fn the_python_bindings_trace_is_the_rust_envs() {
    let text = serde_json::to_string(&trace()).unwrap() + "\n";
    let path = manifest_dir().join(FIXTURE);
    if std::env::var_os("DLRC_BLESS").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, &text).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == text,
        "{FIXTURE} differs from the Rust environment's trace: rerun with DLRC_BLESS=1 if the MDP changed on purpose"
    );
}

/// `dlrc isac`'s results on the link instances the Python tests solve
/// with `dlrc.isac.solve` (`python/tests/test_isac.py`), without the
/// timing: the committed file must be what the CLI writes today.
#[test]
fn the_python_isac_fixture_is_what_dlrc_isac_writes() {
    let dir = manifest_dir().join("python/tests/data");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_dlrc"))
        .arg("isac")
        .arg(dir.join("isac-links.json"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let mut v: Value = serde_json::from_slice(&out.stdout).unwrap();
    for r in v.as_array_mut().unwrap() {
        r.as_object_mut().unwrap().remove("solve_us");
    }
    let text = serde_json::to_string_pretty(&v).unwrap() + "\n";
    let path = dir.join("isac-expected.json");
    if std::env::var_os("DLRC_BLESS").is_some() {
        std::fs::write(&path, &text).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(committed == text, "{} differs from `dlrc isac`'s output: rerun with DLRC_BLESS=1", path.display());
}
