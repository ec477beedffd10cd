//! Compiles a scenario with the library API and walks its IR.
//!
//!     cargo run --example walk_ir -- scenarios/paper/table3.dlr
#![allow(clippy::disallowed_methods, clippy::disallowed_macros)]

use dlrc::source::{LoadError, Loader, decode_source};

/// The library never touches the file system; the caller supplies a loader.
struct Fs;

impl Loader for Fs {
    fn load(&self, path: &str) -> Result<String, LoadError> {
        std::fs::read(path).map_err(|_| LoadError::NotFound).and_then(decode_source)
    }
}

fn main() {
    let path = std::env::args().nth(1).unwrap_or_else(|| "scenarios/paper/table3.dlr".to_string());
    let out = dlrc::compile(&path, &Fs, &[]);
    if out.has_errors() {
        eprint!("{}", dlrc::diag::render(&out.db, &out.diagnostics, false));
        std::process::exit(1);
    }
    for ir in &out.instances {
        let name =
            if ir.instance.is_empty() { ir.scenario.clone() } else { format!("{} [{}]", ir.scenario, ir.instance) };
        println!("{name}");
        println!("  area        {} m x {} m", ir.corridor.area_m[0], ir.corridor.area_m[1]);
        println!(
            "  fleet       {} UAVs at {} m, {} m/s, L = {}",
            ir.fleet.uavs, ir.fleet.altitude_m, ir.fleet.speed_m_s, ir.fleet.antennas
        );
        println!("  links       {:?}", ir.isac.edges);
        println!(
            "  isac        SINR >= {:.2} dB, p_max = {} W, Gamma = {:.4} W",
            10.0 * libm::log10(ir.isac.sinr_threshold),
            ir.isac.max_power_w,
            ir.isac.beampattern_threshold_w
        );
        println!(
            "  horizon     {} slots of {} s, budget {} s",
            ir.objective.slots, ir.objective.slot_s, ir.objective.mission_budget_s
        );
        println!("  method      {} (compare: {})", ir.solver.method, ir.solver.compare.join(", "));
    }
}
