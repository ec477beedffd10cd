//! Helpers shared by the integration tests.
#![allow(clippy::disallowed_methods, dead_code)]

use dlrc::source::{LoadError, Loader, decode_source};
use std::path::{Path, PathBuf};

/// Loads files relative to a directory; a few names are generated.
pub struct DirLoader {
    pub root: PathBuf,
}

impl Loader for DirLoader {
    fn load(&self, path: &str) -> Result<String, LoadError> {
        if path.ends_with("huge-file.dlr") {
            // 10 MB of plausible source.
            let line = "let x = 1 m // padding padding padding padding padding\n";
            return decode_source(line.repeat(10_000_000 / line.len() + 1).into_bytes());
        }
        let p = self.root.join(path);
        match std::fs::read(&p) {
            Ok(b) => decode_source(b),
            Err(_) => Err(LoadError::NotFound),
        }
    }
}

pub fn manifest_dir() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Every `.dlr` file under `dir`, sorted, relative to `dir`.
pub fn dlr_files(dir: &Path) -> Vec<String> {
    fn walk(base: &Path, dir: &Path, out: &mut Vec<String>) {
        let mut entries: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
        entries.sort();
        for p in entries {
            if p.is_dir() {
                walk(base, &p, out);
            } else if p.extension().is_some_and(|e| e == "dlr") {
                out.push(p.strip_prefix(base).unwrap().to_string_lossy().replace('\\', "/"));
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out
}

/// Runs the `dlrc` binary in the crate root with `NO_COLOR`; returns the
/// exit code, standard output and standard error.
pub fn run_dlrc(args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_dlrc"))
        .args(args)
        .current_dir(manifest_dir())
        .env("NO_COLOR", "1")
        .output()
        .expect("run dlrc");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

/// Random masks and actions for a PPO minibatch of `b` samples with head
/// sizes `heads`: each entry allowed with probability 0.7, the action of
/// each head drawn among its entries and always allowed. `r` draws
/// uniformly from [0, 1).
pub fn masks_and_actions(b: usize, heads: &[usize], r: &mut dyn FnMut() -> f64) -> (Vec<bool>, Vec<u32>) {
    let total: usize = heads.iter().sum();
    let mut masks = vec![false; b * total];
    let mut actions = vec![0u32; b * heads.len()];
    for j in 0..b {
        let mut off = 0;
        for (h, &n) in heads.iter().enumerate() {
            for k in 0..n {
                masks[j * total + off + k] = r() < 0.7;
            }
            let a = (r() * n as f64) as usize % n;
            masks[j * total + off + a] = true;
            actions[j * heads.len() + h] = a as u32;
            off += n;
        }
    }
    (masks, actions)
}

/// The owned data of one PPO minibatch (the learner and parity tests).
pub struct Data<T: dlrc::methods::mappo::nn::Real> {
    pub obs: faer::Mat<T>,
    pub state: faer::Mat<T>,
    pub actions: Vec<u32>,
    pub masks: Vec<bool>,
    pub old_logp: Vec<T>,
    pub adv: Vec<T>,
    pub ret: Vec<T>,
    pub old_v: Vec<T>,
}

impl<T: dlrc::methods::mappo::nn::Real> Data<T> {
    pub fn mb(&self) -> dlrc::methods::mappo::ppo::Minibatch<'_, T> {
        dlrc::methods::mappo::ppo::Minibatch {
            obs: self.obs.as_ref(),
            state: self.state.as_ref(),
            actions: &self.actions,
            masks: &self.masks,
            old_logp: &self.old_logp,
            advantages: &self.adv,
            returns: &self.ret,
            old_values: &self.old_v,
        }
    }
}

/// The paper corridor (`xie2026.baseline`) with `uavs` UAVs.
pub fn paper(uavs: usize) -> dlrc::ir::ScenarioIr {
    let src = format!(
        "import \"std/paper/xie2026\"\nscenario paper extends xie2026.baseline {{ fleet {{ uavs {uavs} }} }}\n"
    );
    let out = dlrc::compile_source("paper.dlr", &src, &dlrc::source::MemoryLoader::default(), &[]);
    assert!(!out.has_errors(), "{:?}", out.diagnostics);
    out.instances[0].clone()
}

/// The simulator actions of every slot of `method`'s schedule, its energy
/// and the slot UAV 0 landed at.
pub fn flown(
    ir: &dlrc::ir::ScenarioIr,
    inst: &dlrc::model::Instance,
    method: &str,
) -> (Vec<Vec<dlrc::sim::Action>>, f64, usize) {
    let mut m = dlrc::methods::method(ir, method).unwrap();
    let mut sim = dlrc::sim::Sim::new(inst);
    sim.record = true;
    let mut lower = dlrc::methods::lower_layer(ir);
    m.run(&mut sim, lower.as_mut());
    let slots = sim.history.iter().map(Vec::len).max().unwrap_or(0);
    let actions = (0..slots)
        .map(|t| {
            sim.history
                .iter()
                .map(|h| {
                    h.get(t).map_or(dlrc::sim::Action::HOVER, |s| dlrc::sim::Action {
                        device: s.device,
                        heading_rad: s.heading_rad,
                        speed_m_s: s.speed_m_s,
                    })
                })
                .collect()
        })
        .collect();
    (actions, sim.energy_j.iter().sum(), sim.arrival[0].unwrap_or(inst.budget_slots()))
}
