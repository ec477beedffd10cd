//! Golden tests: every shipped scenario compiles without errors, and its IR
//! (every instance) matches the snapshot in `tests/snapshots/`. Update with
//! `INSTA_UPDATE=always cargo test`.

#![allow(clippy::disallowed_methods)]

mod common;

use common::{DirLoader, dlr_files, manifest_dir};

#[test]
fn shipped_scenarios_compile_to_their_golden_ir() {
    let dir = manifest_dir();
    let files = dlr_files(&dir.join("scenarios"));
    assert!(files.len() >= 4, "{files:?}");
    let loader = DirLoader { root: dir.to_path_buf() };
    for f in files {
        let path = format!("scenarios/{f}");
        let out = dlrc::compile(&path, &loader, &[]);
        let rendered = dlrc::diag::render(&out.db, &out.diagnostics, false);
        // The paper scenarios list the paper's whole comparison; the
        // methods this build lacks are the only warning allowed (W0005).
        let others = out.diagnostics.iter().filter(|d| d.code != dlrc::diag::Code::MethodNotBuilt).count();
        assert_eq!(others, 0, "{path}:\n{rendered}");
        assert!(!out.instances.is_empty());
        let ron = ron::ser::to_string_pretty(&out.instances, ron::ser::PrettyConfig::new().indentor("  ".to_string()))
            .expect("serialise");
        let name = f.trim_end_matches(".dlr").replace('/', "__");
        insta::assert_snapshot!(name, ron);
    }
}

#[test]
fn paper_sweeps_expand_as_the_paper_varies_them() {
    let dir = manifest_dir();
    let loader = DirLoader { root: dir.to_path_buf() };
    let t3 = dlrc::compile("scenarios/paper/table3.dlr", &loader, &[]);
    let uavs: Vec<u32> = t3.instances.iter().map(|i| i.fleet.uavs).collect();
    assert_eq!(uavs, [1, 2, 3, 4, 5]);
    assert!(t3.instances.iter().all(|i| i.isac.sinr_threshold == libm::pow(10.0, 0.8)));
    let f3 = dlrc::compile("scenarios/paper/fig3-devices.dlr", &loader, &[]);
    let counts: Vec<u32> = f3
        .instances
        .iter()
        .map(|i| match i.devices.placement {
            dlrc::ir::Placement::NearLines { count, .. } => count,
            _ => 0,
        })
        .collect();
    assert_eq!(counts, [10, 20, 30, 40, 50]);
    let f4 = dlrc::compile("scenarios/paper/fig4-sinr.dlr", &loader, &[]);
    let db: Vec<f64> =
        f4.instances.iter().map(|i| (10.0 * libm::log10(i.isac.sinr_threshold) * 1e6).round() / 1e6).collect();
    assert_eq!(db, [0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 14.0]);
    assert_eq!(f4.instances[4].instance, "isac.sinr=8dB");
}

#[test]
fn overrides_are_checked_like_source() {
    let dir = manifest_dir();
    let loader = DirLoader { root: dir.to_path_buf() };
    let set = |s: &str| dlrc::Override::parse(s).unwrap();
    let out = dlrc::compile("scenarios/quickstart.dlr", &loader, &[set("fleet.uavs=4"), set("isac.sinr=>= 10 dB")]);
    assert!(out.diagnostics.is_empty(), "{:?}", out.diagnostics);
    assert_eq!(out.instances[0].fleet.uavs, 4);
    assert!((out.instances[0].isac.sinr_threshold - 10.0).abs() < 1e-12);
    let bad = dlrc::compile("scenarios/quickstart.dlr", &loader, &[set("fleet.speed=20 m")]);
    assert!(bad.has_errors());
    let text = dlrc::diag::render(&bad.db, &bad.diagnostics, false);
    assert!(text.contains("expected a speed, found a length"), "{text}");
    assert!(text.contains("--set fleet.speed"), "{text}");
    let sweep = dlrc::compile("scenarios/quickstart.dlr", &loader, &[set("fleet.uavs=sweep 1..3")]);
    assert_eq!(sweep.instances.len(), 3);
}

#[test]
fn seeds_are_explicit_or_derived_from_the_master_seed() {
    let dir = manifest_dir();
    let loader = DirLoader { root: dir.to_path_buf() };
    let set = |s: &str| dlrc::Override::parse(s).unwrap();
    let a = dlrc::compile("scenarios/quickstart.dlr", &loader, &[]);
    let b = dlrc::compile("scenarios/quickstart.dlr", &loader, &[set("seed=2")]);
    // Explicit placement seeds stay; derived (ISAC) seeds follow the master seed.
    assert_eq!(a.instances[0].devices, b.instances[0].devices);
    assert_ne!(a.instances[0].isac.seed, b.instances[0].isac.seed);
}

/// The README's examples compile, so the README stays true.
#[test]
fn readme_scenarios_compile() {
    let text = std::fs::read_to_string(manifest_dir().join("README.md")).unwrap();
    let blocks: Vec<&str> = text.split("```").skip(1).step_by(2).filter(|b| b.contains("scenario ")).collect();
    assert!(blocks.len() >= 2);
    let loader = DirLoader { root: manifest_dir().to_path_buf() };
    for b in blocks {
        let src = b.trim_start_matches(|c: char| c.is_alphanumeric());
        let out = dlrc::compile_source("scenarios/readme.dlr", src, &loader, &[]);
        let rendered = dlrc::diag::render(&out.db, &out.diagnostics, false);
        assert!(!out.has_errors(), "{rendered}");
    }
}

#[test]
fn relative_imports_bring_definitions_and_constants() {
    use dlrc::source::MemoryLoader;
    let lib = "uav heavy { weight 30 N, air_density 1.225 kg/m^3, rotor_radius 0.4 m, disc_area 0.503 m^2\n\
               blade_angular_velocity 300 rad/s, solidity 0.05, fuselage_area 0.0151 m^2, induced_correction 0.1, profile_drag 0.012 }\n\
               let cruise = 15 m/s\n";
    let main = "import \"std/paper/xie2026\"\nimport \"../lib/fleet\" as mine\n\
                scenario s extends xie2026.baseline { fleet { model mine.heavy, speed mine.cruise } }\n";
    let loader = MemoryLoader::default().with("lib/fleet.dlr", lib);
    let out = dlrc::compile_source("work/s.dlr", main, &loader, &[]);
    assert!(!out.has_errors(), "{}", dlrc::diag::render(&out.db, &out.diagnostics, false));
    assert_eq!(out.instances[0].fleet.model.weight_n, 30.0);
    assert_eq!(out.instances[0].fleet.speed_m_s, 15.0);
}

#[test]
fn pathological_depths_are_diagnostics_not_crashes() {
    use dlrc::source::MemoryLoader;
    let mut lets = String::from("import \"std/paper/xie2026\"\nlet c0 = 80 m\n");
    for i in 1..5000 {
        lets.push_str(&format!("let c{i} = c{} + 0 m\n", i - 1));
    }
    lets.push_str("scenario s extends xie2026.baseline { fleet { altitude c4999 } }\n");
    let out = dlrc::compile_source("deep.dlr", &lets, &MemoryLoader::default(), &[]);
    assert!(out.diagnostics.iter().any(|d| d.code == dlrc::diag::Code::TooDeep));
    let mut chain = String::from("import \"std/paper/xie2026\"\nscenario s0 extends xie2026.baseline { }\n");
    for i in 1..500 {
        chain.push_str(&format!("scenario s{i} extends s{} {{ }}\n", i - 1));
    }
    let out = dlrc::compile_source("chain.dlr", &chain, &MemoryLoader::default(), &[]);
    assert!(out.diagnostics.iter().any(|d| d.code == dlrc::diag::Code::TooDeep));
}

#[test]
fn a_bare_block_overrides_fields_of_an_inherited_definition() {
    let dir = manifest_dir();
    let loader = DirLoader { root: dir.to_path_buf() };
    let set = |s: &str| dlrc::Override::parse(s).unwrap();
    let out = dlrc::compile("scenarios/quickstart.dlr", &loader, &[set("fleet.model.weight=25 N")]);
    assert!(!out.has_errors(), "{}", dlrc::diag::render(&out.db, &out.diagnostics, false));
    assert_eq!(out.instances[0].fleet.model.weight_n, 25.0);
    assert_eq!(out.instances[0].fleet.model.rotor_radius_m, 0.4);
    let src =
        "import \"std/paper/xie2026\"\nscenario s extends xie2026.baseline { fleet { model { profile_drag 0.02 } } }\n";
    let out = dlrc::compile_source("s.dlr", src, &loader, &[]);
    assert!(!out.has_errors(), "{}", dlrc::diag::render(&out.db, &out.diagnostics, false));
    assert_eq!(out.instances[0].fleet.model.profile_drag, 0.02);
}
