//! Typed exports: `schedule.csv` and `comparison.csv` parse back with a CSV
//! reader, and a product sweep gives one numeric column per parameter.
#![allow(clippy::disallowed_methods)]

mod common;

use common::{DirLoader, manifest_dir};
use dlrc::Override;

#[test]
fn comparison_csv_of_a_product_sweep_has_numeric_sweep_columns() {
    let loader = DirLoader { root: manifest_dir().to_path_buf() };
    let sets = [
        Override::parse("fleet.uavs=sweep [1, 2]").unwrap(),
        Override::parse("isac.sinr=>= sweep [4 dB, 8 dB]").unwrap(),
    ];
    let out = dlrc::compile("scenarios/quickstart.dlr", &loader, &sets);
    assert!(!out.has_errors(), "{:?}", out.diagnostics);
    assert_eq!(out.instances.len(), 4);
    let rows: Vec<dlrc::report::Row> = out
        .instances
        .iter()
        .map(|ir| {
            let o = dlrc::methods::solve(ir, "greedy-offline").unwrap();
            dlrc::report::Row::from_schedule(&o.schedule, &o.report)
        })
        .collect();
    let text = dlrc::report::comparison_csv(&rows);
    let mut rd = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = rd.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(&header[..3], ["instance", "fleet.uavs", "isac.sinr [dB]"], "{header:?}");
    let mut seen = Vec::new();
    for rec in rd.records() {
        let rec = rec.unwrap();
        let uavs: f64 = rec[1].parse().unwrap();
        let sinr: f64 = rec[2].parse().unwrap();
        let energy: f64 = rec[header.iter().position(|h| h == "energy_j").unwrap()].parse().unwrap();
        assert!(energy > 0.0);
        seen.push((uavs, sinr));
    }
    seen.sort_by(|a, b| a.partial_cmp(b).unwrap());
    assert_eq!(seen, vec![(1.0, 4.0), (1.0, 8.0), (2.0, 4.0), (2.0, 8.0)]);
}

#[test]
fn schedule_csv_parses_back_with_empty_cells_for_no_device() {
    let loader = DirLoader { root: manifest_dir().to_path_buf() };
    let out = dlrc::compile("scenarios/quickstart.dlr", &loader, &[]);
    let o = dlrc::methods::solve(&out.instances[0], "greedy-offline").unwrap();
    let text = o.schedule.to_csv();
    let mut rd = csv::Reader::from_reader(text.as_bytes());
    let n_rows: usize = o.schedule.uavs.iter().map(|u| u.slots.len()).sum();
    let mut count = 0;
    let mut with_device = 0;
    for rec in rd.records() {
        let rec = rec.unwrap();
        assert_eq!(rec.len(), 11);
        if !rec[7].is_empty() {
            with_device += 1;
            let _: u32 = rec[7].parse().unwrap();
            let _: f64 = rec[8].parse().unwrap();
        } else {
            assert!(rec[8].is_empty() && rec[9].is_empty());
        }
        count += 1;
    }
    assert_eq!(count, n_rows);
    assert!(with_device > 0);
}
