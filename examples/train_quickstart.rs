//! Trains MAPPO on the quickstart scenario and prints, per iteration, the
//! mean episode reward, devices, landings and energy.
//!
//!     cargo run --release --example train_quickstart -- 200
#![allow(clippy::disallowed_methods, clippy::disallowed_macros)]

use dlrc::env::VecEnv;
use dlrc::methods::mappo::train::{TrainConfig, Trainer};

struct Fs;
impl dlrc::source::Loader for Fs {
    fn load(&self, p: &str) -> Result<String, dlrc::source::LoadError> {
        std::fs::read_to_string(p).map_err(|_| dlrc::source::LoadError::NotFound)
    }
}

fn main() {
    let iters: usize = std::env::args().nth(1).and_then(|x| x.parse().ok()).unwrap_or(20);
    let out = dlrc::compile("scenarios/quickstart.dlr", &Fs, &[]);
    let ir = &out.instances[0];
    let inst = dlrc::model::Instance::from_ir(ir);
    let cfg = TrainConfig { envs: 8, hidden: 128, ..TrainConfig::default() };
    let mut envs = VecEnv::new(&inst, cfg.envs, || dlrc::methods::lower_layer(ir), cfg.env);
    let mut t = match Trainer::new(&envs[0], cfg) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let start = std::time::Instant::now();
    for it in 0..iters {
        let r = t.iterate(&mut envs);
        let n = r.episodes.len() as f64;
        let rew: f64 = r.episodes.iter().map(|e| e.reward.total()).sum::<f64>() / n;
        let dev: f64 = r.episodes.iter().map(|e| e.devices as f64).sum::<f64>() / n;
        let landed: f64 = r.episodes.iter().map(|e| e.landed as f64).sum::<f64>() / n;
        let e: f64 = r.episodes.iter().map(|e| e.energy_j).sum::<f64>() / n;
        println!(
            "iter {it}: reward {rew:.1} devices {dev:.2} landed {landed:.2} energy {e:.0} J  vloss {:.3} ent {:.2} ({:.1} s)",
            r.update.value_loss,
            r.update.entropy,
            start.elapsed().as_secs_f64()
        );
    }
}
