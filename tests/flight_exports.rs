//! Flight-plan exports round-trip: the QGroundControl plans, the GeoJSON
//! and the KML of a solved schedule parse back (with serde_json, the
//! `geojson` crate and the `kml` crate), and their positions return to the
//! schedule's local frame within 0.1 m.
#![allow(clippy::disallowed_methods)]

mod common;

use common::{DirLoader, manifest_dir};
use dlrc::export::{self, Georef};
use dlrc::schedule::Schedule;

fn solved(method: &str) -> Schedule {
    let loader = DirLoader { root: manifest_dir().to_path_buf() };
    let out = dlrc::compile("scenarios/quickstart.dlr", &loader, &[]);
    assert!(!out.has_errors(), "{:?}", out.diagnostics);
    let o = dlrc::methods::solve(&out.instances[0], method).unwrap();
    assert!(o.report.ok());
    o.schedule
}

fn georef(s: &Schedule) -> Georef {
    Georef::new(s.instance.origin.expect("the quickstart has an origin"))
}

fn pads(s: &Schedule) -> export::Pads {
    export::Pads::for_schedule(s)
}

fn close(a: [f64; 2], b: [f64; 2], what: &str) {
    let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    assert!(d < 0.1, "{what}: {a:?} vs {b:?} ({d} m apart)");
}

/// The slot-start positions up to the arrival, then the final position.
fn track(s: &Schedule, uav: usize) -> Vec<[f64; 3]> {
    let u = &s.uavs[uav];
    let end = u.arrival_slot.unwrap_or(u.slots.len());
    let mut p: Vec<[f64; 3]> = u.slots[..end].iter().map(|r| r.position_m).collect();
    p.push(u.final_position_m);
    p
}

#[test]
fn qgc_plans_hold_the_waypoints_and_fly_the_track() {
    for method in ["greedy-offline", "greedy-online"] {
        let s = solved(method);
        let g = georef(&s);
        let pads = pads(&s);
        let plans = export::qgc_plans(&s, &g, &pads).unwrap();
        assert_eq!(plans.len(), s.uavs.len());
        for (id, text) in &plans {
            let plan: serde_json::Value = serde_json::from_str(text).unwrap();
            // The format's documented top-level fields.
            assert_eq!(plan["fileType"], "Plan");
            assert_eq!(plan["version"], 1);
            assert_eq!(plan["mission"]["version"], 2);
            assert_eq!(plan["geoFence"]["version"], 2);
            assert_eq!(plan["rallyPoints"]["version"], 2);
            assert_eq!(plan["mission"]["plannedHomePosition"].as_array().unwrap().len(), 3);
            let items = plan["mission"]["items"].as_array().unwrap();
            for (k, it) in items.iter().enumerate() {
                assert_eq!(it["type"], "SimpleItem");
                assert_eq!(it["doJumpId"], k + 1);
                assert_eq!(it["params"].as_array().unwrap().len(), 7);
                assert!(it["command"].is_u64() && it["frame"].is_u64() && it["autoContinue"].is_boolean());
            }
            let cmd = |it: &serde_json::Value| it["command"].as_u64().unwrap();
            assert_eq!(cmd(&items[0]), 22, "takeoff first");
            assert_eq!(cmd(items.last().unwrap()), 21, "land last");
            let wps: Vec<&serde_json::Value> = items.iter().filter(|it| cmd(it) == 16).collect();
            let expect = export::plan_waypoints(&s, &s.uavs[*id], &pads);
            // Take-off and landing at the UAV's own pads.
            let at = |it: &serde_json::Value| {
                let p = it["params"].as_array().unwrap();
                let back = g.to_local(p[4].as_f64().unwrap(), p[5].as_f64().unwrap(), g.origin.alt_m + g.geoid_m);
                [back[0], back[1]]
            };
            close(at(&items[0]), pads.takeoff(&s.instance, *id), "take-off pad");
            close(at(items.last().unwrap()), pads.landing(&s.instance, *id), "landing pad");
            // The home is the pad, at the ground's height above sea level.
            let home = plan["mission"]["plannedHomePosition"].as_array().unwrap();
            assert!((home[2].as_f64().unwrap() - g.origin.alt_m).abs() < 0.5, "home AMSL: {home:?}");
            assert_eq!(wps.len(), expect.len(), "{method} UAV {id}: waypoint count");
            let mut local = Vec::new();
            for (it, w) in wps.iter().zip(&expect) {
                let p = it["params"].as_array().unwrap();
                let (lat, lon) = (p[4].as_f64().unwrap(), p[5].as_f64().unwrap());
                let back = g.to_local(lat, lon, g.origin.alt_m + g.geoid_m);
                close([back[0], back[1]], [w.position_m[0], w.position_m[1]], "waypoint");
                assert!((p[6].as_f64().unwrap() - w.position_m[2]).abs() < 0.1, "relative altitude");
                assert_eq!(p[0].as_f64().unwrap(), w.hold_s, "hold time");
                local.push([back[0], back[1]]);
            }
            // Flying the plan straight from waypoint to waypoint passes
            // through every slot position of the track, but for its first
            // and last legs, which start and end at the pads: with the
            // schedule's start and goal in their place, it passes through all.
            let t = track(&s, *id);
            assert!(t.len() >= 2);
            let last = local.len() - 1;
            local[0] = [t[0][0], t[0][1]];
            local[last] = [t.last().unwrap()[0], t.last().unwrap()[1]];
            for p in &t {
                let on = local.windows(2).any(|w| segment_distance(w[0], w[1], [p[0], p[1]]) < 0.1) || local.len() == 1;
                assert!(on, "{method} UAV {id}: {p:?} is off the plan");
            }
            // Hover slots are holds.
            let hover_s: f64 =
                s.uavs[*id].slots.iter().take(t.len() - 1).filter(|r| r.speed_m_s == 0.0).count() as f64 * s.slot_s;
            let held: f64 = expect.iter().map(|w| w.hold_s).sum();
            assert_eq!(held, hover_s, "{method} UAV {id}: hold times");
        }
    }
}

fn segment_distance(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 == 0.0 { 0.0 } else { (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0) };
    ((a[0] + t * dx - p[0]).powi(2) + (a[1] + t * dy - p[1]).powi(2)).sqrt()
}

#[test]
fn a_hover_slot_becomes_a_hold_at_its_waypoint() {
    let mut s = solved("greedy-offline");
    let u = &mut s.uavs[0];
    // Make slot 3 a hover in place: the rows after it are unchanged, so the
    // waypoint at slot 3 holds one slot and a new one starts at slot 4.
    u.slots[3].speed_m_s = 0.0;
    u.slots[4].position_m = u.slots[3].position_m;
    let w = export::waypoints(u, s.slot_s);
    let at3 = w.iter().find(|w| w.time_s == 3.0).expect("a waypoint where the hover starts");
    assert_eq!(at3.hold_s, 1.0);
}

#[test]
fn geojson_round_trips() {
    let s = solved("greedy-online");
    let g = georef(&s);
    let pads = pads(&s);
    let text = export::geojson(&s, &g, &pads).unwrap();
    let gj: geojson::GeoJson = text.parse().unwrap();
    let geojson::GeoJson::FeatureCollection(fc) = gj else { panic!("not a FeatureCollection") };
    let kind = |f: &geojson::Feature| f.properties.as_ref().unwrap()["kind"].as_str().unwrap().to_string();
    let count = |k: &str| fc.features.iter().filter(|f| kind(f) == k).count();
    assert_eq!(count("uav-track"), s.uavs.len());
    assert_eq!(count("device"), s.instance.devices.len());
    assert_eq!(count("tower"), s.instance.towers_m.len());
    assert_eq!(count("line"), s.instance.lines.len());
    for (k, f) in fc.features.iter().filter(|f| kind(f) == "uav-track").enumerate() {
        let geojson::GeometryValue::LineString { coordinates } = &f.geometry.as_ref().unwrap().value else {
            panic!("a track is a LineString")
        };
        // The flight: on the ground at the pad, the climb, the schedule's
        // track (its first and last points over the pads), the descent.
        let mut t = track(&s, k);
        let (a, b) = (pads.takeoff(&s.instance, k), pads.landing(&s.instance, k));
        let n = t.len();
        t[0] = [a[0], a[1], t[0][2]];
        t[n - 1] = [b[0], b[1], t[n - 1][2]];
        let h = s.instance.altitude_m;
        t.insert(0, [a[0], a[1], 0.0]);
        t.push([b[0], b[1], 0.0]);
        let times = f.properties.as_ref().unwrap()["times_s"].as_array().unwrap();
        assert_eq!(coordinates.len(), t.len());
        assert_eq!(times.len(), t.len());
        for (i, (c, p)) in coordinates.iter().zip(&t).enumerate() {
            let c = c.as_slice();
            let back = g.to_local(c[1], c[0], c[2]);
            close([back[0], back[1]], [p[0], p[1]], "track point");
            assert!((back[2] - p[2]).abs() < 0.1, "height");
            let want = match i {
                0 => -h / export::Pads::CLIMB_M_S,
                i if i == t.len() - 1 => (n - 1) as f64 * s.slot_s + h / export::Pads::DESCENT_M_S,
                i => (i - 1) as f64 * s.slot_s,
            };
            assert!((times[i].as_f64().unwrap() - want).abs() <= 5e-4, "time {i}: to the millisecond");
        }
        // Heights are ellipsoidal: the ground's AMSL height plus the geoid.
        let ground = coordinates[0].as_slice()[2];
        assert!((ground - (g.origin.alt_m + g.geoid_m)).abs() < 0.5, "{ground}");
    }
    let collected = fc
        .features
        .iter()
        .filter(|f| kind(f) == "device" && !f.properties.as_ref().unwrap()["collected_by_uav"].is_null())
        .count();
    assert_eq!(collected, s.summary.devices_collected);
}

#[test]
fn kml_tracks_round_trip() {
    let s = solved("greedy-online");
    let g = georef(&s);
    let start = export::parse_start("2026-06-01T09:00:00Z").unwrap();
    let text = export::kml(&s, &g, &pads(&s), start).unwrap();
    let doc: kml::Kml = text.parse().unwrap();
    let mut placemarks = Vec::new();
    collect_placemarks(&doc, &mut placemarks);
    let tracks: Vec<&kml::types::Placemark> =
        placemarks.iter().filter(|p| p.name.as_deref().is_some_and(|n| n.starts_with("UAV "))).copied().collect();
    assert_eq!(tracks.len(), s.uavs.len());
    assert_eq!(
        placemarks.len(),
        s.uavs.len() + s.instance.devices.len() + s.instance.towers_m.len() + s.instance.lines.len()
    );
    for (k, pm) in tracks.iter().enumerate() {
        let tr = pm.children.iter().find(|c| c.name.rsplit(':').next() == Some("Track")).expect("a gx:Track");
        let whens: Vec<&str> =
            tr.children.iter().filter(|c| c.name == "when").map(|c| c.content.as_deref().unwrap()).collect();
        let coords: Vec<&str> = tr
            .children
            .iter()
            .filter(|c| c.name.rsplit(':').next() == Some("coord"))
            .map(|c| c.content.as_deref().unwrap())
            .collect();
        let t = track(&s, k);
        assert_eq!(whens.len(), t.len() + 2);
        assert_eq!(coords.len(), t.len() + 2);
        // The climb at 3 m/s to 80 m ends at the start time.
        assert_eq!(whens[0], "2026-06-01T08:59:33.333Z");
        assert_eq!(whens[1], "2026-06-01T09:00:00.000Z");
        assert_eq!(whens[2], "2026-06-01T09:00:01.000Z");
        for (c, p) in coords[2..coords.len() - 2].iter().zip(&t[1..t.len() - 1]) {
            let v: Vec<f64> = c.split_whitespace().map(|x| x.parse().unwrap()).collect();
            let back = g.to_local(v[1], v[0], g.origin.alt_m + g.geoid_m);
            close([back[0], back[1]], [p[0], p[1]], "track point");
            assert!((v[2] - p[2]).abs() < 1e-9, "relative altitude");
        }
        let height = |c: &str| c.split_whitespace().nth(2).unwrap().parse::<f64>().unwrap();
        assert_eq!((height(coords[0]), height(coords.last().unwrap())), (0.0, 0.0), "on the ground");
    }
}

fn collect_placemarks<'a>(k: &'a kml::Kml, out: &mut Vec<&'a kml::types::Placemark>) {
    match k {
        kml::Kml::KmlDocument(d) => d.elements.iter().for_each(|e| collect_placemarks(e, out)),
        kml::Kml::Document { elements, .. } => elements.iter().for_each(|e| collect_placemarks(e, out)),
        kml::Kml::Folder(f) => f.elements.iter().for_each(|e| collect_placemarks(e, out)),
        kml::Kml::Placemark(p) => out.push(p),
        _ => {}
    }
}

#[test]
fn the_georeference_round_trips_and_points_east_and_north() {
    let g =
        Georef::new(dlrc::ir::GeoOrigin { lat_rad: 47.0f64.to_radians(), lon_rad: 8.0f64.to_radians(), alt_m: 400.0 });
    // EGM96 puts the geoid about 48 m above the ellipsoid there.
    assert!((g.geoid_m - 48.0).abs() < 3.0, "{}", g.geoid_m);
    let (_, _, h) = g.to_geodetic([0.0, 0.0, 0.0]);
    assert!((h - 400.0 - g.geoid_m).abs() < 1e-6, "the origin's ellipsoidal height");
    let (lat, lon, _) = g.to_geodetic([1000.0, 0.0, 0.0]);
    assert!(lon > 8.0 && (lat - 47.0).abs() < 1e-4, "east raises the longitude");
    let (lat, lon, _) = g.to_geodetic([0.0, 1000.0, 0.0]);
    assert!(lat > 47.0 && (lon - 8.0).abs() < 1e-9, "north raises the latitude");
    // 1 km north is about 1/111 of a degree.
    assert!((lat - 47.0 - 1000.0 / 111_200.0).abs() < 1e-4);
    for p in [[0.0, 0.0, 0.0], [2500.0, -1800.0, 80.0], [-3000.0, 3000.0, 120.0]] {
        let (lat, lon, h) = g.to_geodetic(p);
        let q = g.to_local(lat, lon, h);
        for i in 0..3 {
            assert!((p[i] - q[i]).abs() < 1e-6, "{p:?} -> {q:?}");
        }
    }
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("dlrc-flight-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// `examples/quickstart-qgc/` holds the QGroundControl plans of the
/// quickstart schedule (`dlrc solve scenarios/quickstart.dlr` then
/// `dlrc export .../schedule.json --to qgc`); they are kept current.
#[test]
fn the_cli_exports_the_quickstart_plans_in_examples() {
    let dir = temp_dir("cli");
    let out = dir.to_string_lossy().to_string();
    let (code, _, err) = common::run_dlrc(&["solve", "scenarios/quickstart.dlr", "--out", &out]);
    assert_eq!(code, 0, "{err}");
    let sched = dir.join("quickstart/schedule.json").to_string_lossy().to_string();
    let plans = dir.join("plans").to_string_lossy().to_string();
    let (code, stdout, err) = common::run_dlrc(&["export", &sched, "--to", "qgc", "--out", &plans]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("uav-2.plan"), "{stdout}");
    for k in [1, 2] {
        let got = std::fs::read_to_string(dir.join(format!("plans/uav-{k}.plan"))).unwrap();
        let want =
            std::fs::read_to_string(manifest_dir().join(format!("examples/quickstart-qgc/uav-{k}.plan"))).unwrap();
        assert_eq!(got, want, "examples/quickstart-qgc/uav-{k}.plan is out of date");
    }
    for to in ["geojson", "kml"] {
        let (code, _, err) = common::run_dlrc(&["export", &sched, "--to", to]);
        assert_eq!(code, 0, "{err}");
    }
    assert!(dir.join("quickstart/mission.geojson").is_file() && dir.join("quickstart/mission.kml").is_file());
    // `--out` is a directory for every format, and a file name is refused.
    let into = dir.join("into").to_string_lossy().to_string();
    for (to, file) in [("geojson", "mission.geojson"), ("kml", "mission.kml")] {
        let (code, _, err) = common::run_dlrc(&["export", &sched, "--to", to, "--out", &into]);
        assert_eq!(code, 0, "{err}");
        assert!(dir.join("into").join(file).is_file(), "{to}: no {file} in --out");
        let named = dir.join(format!("named.{to}")).to_string_lossy().to_string();
        let (code, _, err) = common::run_dlrc(&["export", &sched, "--to", to, "--out", &named]);
        assert_eq!(code, 2, "{to}: {err}");
        assert!(err.contains("names a file") && !dir.join(format!("named.{to}")).exists(), "{err}");
    }
    // Rates outside a physical range are refused; a wide pad spacing that
    // puts pads outside the area is a warning.
    for (opt, v) in [("--descent-rate", "1e-300"), ("--climb-rate", "1e-9"), ("--climb-rate", "30")] {
        let (code, _, err) = common::run_dlrc(&["export", &sched, "--to", "kml", "--out", &into, opt, v]);
        assert_eq!(code, 2, "{opt} {v}: {err}");
        assert!(err.contains("rate lies in [0.1, 20] m/s"), "{err}");
    }
    // The quickstart starts and ends in corners of its area: pads side by
    // side across the diagonal lie outside at any spacing but 0.
    let (code, _, err) = common::run_dlrc(&["export", &sched, "--to", "kml", "--out", &into, "--pad-spacing", "1000"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("warning: 4 of the 4 pads lie outside the scenario's 1000 m x 1000 m area"), "{err}");
    assert!(err.contains("by 353.6 m") && err.contains("only `--pad-spacing 0`"), "{err}");
    let (code, _, err) = common::run_dlrc(&["export", &sched, "--to", "kml", "--out", &into, "--pad-spacing", "0"]);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("outside the scenario's"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_export_without_origin_says_how_to_add_one() {
    let dir = temp_dir("no-origin");
    let out = dir.to_string_lossy().to_string();
    let (code, _, err) = common::run_dlrc(&["solve", "scenarios/quickstart.dlr", "--out", &out]);
    assert_eq!(code, 0, "{err}");
    // The same schedule from a scenario without `origin`.
    let path = dir.join("quickstart/schedule.json");
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert!(v["instance"].as_object_mut().unwrap().remove("origin").is_some());
    std::fs::write(&path, serde_json::to_string(&v).unwrap()).unwrap();
    let sched = path.to_string_lossy().to_string();
    let (code, _, err) = common::run_dlrc(&["export", &sched, "--to", "kml"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("origin (") && err.contains("corridor") && err.contains("--origin"), "{err}");
    // `--origin` supplies one; a bad one is a clear error.
    let (code, _, err) = common::run_dlrc(&["export", &sched, "--to", "geojson", "--origin", "47.4,8.5"]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = common::run_dlrc(&["export", &sched, "--to", "geojson", "--origin", "97,8.5"]);
    assert_eq!(code, 2);
    assert!(err.contains("latitude"), "{err}");
    let (code, _, err) = common::run_dlrc(&["export", &sched, "--to", "gpx"]);
    assert_eq!(code, 2);
    assert!(err.contains("qgc, geojson, kml"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A QGC export into a directory that holds the plans of an earlier,
/// larger mission removes the plans of the UAVs this one lacks, and
/// touches nothing else.
#[test]
fn a_smaller_mission_leaves_no_stale_plan() {
    let dir = temp_dir("stale");
    let out = dir.to_string_lossy().to_string();
    let plans = dir.join("plans");
    let p = plans.to_string_lossy().to_string();
    std::fs::create_dir_all(&plans).unwrap();
    for f in ["uav-3.plan", "uav-12.plan", "notes.txt", "uav-x.plan"] {
        std::fs::write(plans.join(f), "earlier").unwrap();
    }
    let (code, _, err) = common::run_dlrc(&["solve", "scenarios/quickstart.dlr", "--out", &out]);
    assert_eq!(code, 0, "{err}");
    let sched = dir.join("quickstart/schedule.json").to_string_lossy().to_string();
    let (code, stdout, err) = common::run_dlrc(&["export", &sched, "--to", "qgc", "--out", &p]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("removed") && stdout.contains("uav-3.plan"), "{stdout}");
    let mut left: Vec<String> =
        std::fs::read_dir(&plans).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    left.sort();
    assert_eq!(left, ["notes.txt", "uav-1.plan", "uav-2.plan", "uav-x.plan"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// GeoJSON coordinates carry 7 decimals of a degree (1 cm), a track across
/// the antimeridian is split there (RFC 7946, 3.1.9), and KML styles every
/// placemark.
#[test]
fn geojson_precision_antimeridian_and_kml_styles() {
    let s = solved("greedy-online");
    let g = georef(&s);
    let text = export::geojson(&s, &g, &pads(&s)).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut worst = 0;
    fn walk(v: &serde_json::Value, worst: &mut usize) {
        match v {
            serde_json::Value::Array(a) if a.iter().all(|x| x.is_number()) && a.len() >= 2 => {
                for x in &a[..2] {
                    let t = x.to_string();
                    *worst = (*worst).max(t.split_once('.').map_or(0, |(_, d)| d.len()));
                }
            }
            serde_json::Value::Array(a) => a.iter().for_each(|x| walk(x, worst)),
            serde_json::Value::Object(o) if o.contains_key("coordinates") => walk(&o["coordinates"], worst),
            serde_json::Value::Object(o) => o.values().for_each(|x| walk(x, worst)),
            _ => {}
        }
    }
    walk(&v, &mut worst);
    assert!(worst <= 7, "a coordinate with {worst} decimals");
    let parts =
        export::split_antimeridian(vec![vec![179.9, 10.0, 80.0], vec![-179.9, 10.2, 80.0], vec![-179.8, 10.3, 80.0]]);
    assert_eq!(parts.len(), 2, "{parts:?}");
    assert_eq!((parts[0].last().unwrap()[0], parts[1][0][0]), (180.0, -180.0));
    assert!((parts[0].last().unwrap()[1] - 10.1).abs() < 1e-9, "{parts:?}");
    assert_eq!(export::split_antimeridian(vec![vec![8.5, 47.3], vec![8.6, 47.4]]).len(), 1);
    let start = export::parse_start("2026-06-01T09:00:00Z").unwrap();
    let kml = export::kml(&s, &g, &pads(&s), start).unwrap();
    assert!(kml.contains("<Style id=\"uav-1\">") && kml.contains("<styleUrl>#uav-1</styleUrl>"), "no KML styles");
    assert!(kml.contains("#md-collected") && kml.contains("MD 1<"), "devices styled and numbered from 1");
}

/// What verifies but no map can hold is refused with the reason, not
/// written (non-finite coordinates) or panicked on (a date overflow): an
/// origin altitude of 1e300 m, a tower at -1e308 m, times scaled by 1e12.
#[test]
fn exports_refuse_what_no_file_can_hold() {
    let dir = temp_dir("hostile-export");
    let out = dir.to_string_lossy().to_string();
    let (code, _, err) = common::run_dlrc(&["solve", "scenarios/quickstart.dlr", "--out", &out]);
    assert_eq!(code, 0, "{err}");
    let path = dir.join("quickstart/schedule.json");
    let p = path.to_string_lossy().to_string();
    for to in ["qgc", "geojson", "kml"] {
        let (code, _, err) = common::run_dlrc(&["export", &p, "--to", to, "--origin", "0,0,1e300"]);
        assert_ne!(code, 0, "{to}: {err}");
        assert!(!err.contains("panicked"), "{to}: {err}");
    }
    let good: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let edit = |f: &dyn Fn(&mut serde_json::Value)| {
        let mut v = good.clone();
        f(&mut v);
        std::fs::write(&path, serde_json::to_string(&v).unwrap()).unwrap();
    };
    edit(&|v| v["instance"]["towers_m"][0][0] = (-1e308).into());
    let (code, _, err) = common::run_dlrc(&["export", &p, "--to", "kml"]);
    assert_eq!(code, 1, "{err}");
    edit(&|v| v["slot_s"] = (v["slot_s"].as_f64().unwrap() * 1e12).into());
    let (code, _, err) = common::run_dlrc(&["export", &p, "--to", "kml"]);
    assert_eq!(code, 1, "{err}");
    assert!(!err.contains("panicked") && err.contains("times are at most"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Plans are simplified within 5 cm: far fewer waypoints than heading
/// changes on a wiggly online track, holds kept, and every slot position
/// still within the tolerance of the plan.
#[test]
fn plans_are_simplified_within_their_tolerance() {
    let s = solved("greedy-online");
    for u in &s.uavs {
        let wps = export::waypoints(u, s.slot_s);
        let rows = u.flown();
        let turns = rows.windows(2).filter(|w| (w[0].heading_rad - w[1].heading_rad).abs() > 1e-9).count();
        assert!(wps.len() <= turns + 2, "UAV {}: {} waypoints for {turns} turns", u.id + 1, wps.len());
        let hover = rows.iter().filter(|r| r.speed_m_s == 0.0).count() as f64 * s.slot_s;
        assert_eq!(wps.iter().map(|w| w.hold_s).sum::<f64>(), hover, "holds kept");
        for r in rows {
            let p = [r.position_m[0], r.position_m[1]];
            let near = wps.windows(2).any(|w| {
                segment_distance([w[0].position_m[0], w[0].position_m[1]], [w[1].position_m[0], w[1].position_m[1]], p)
                    <= export::WAYPOINT_TOLERANCE_M + 1e-9
            });
            assert!(near || wps.len() == 1, "UAV {}: {p:?} is beyond the tolerance", u.id + 1);
        }
    }
}

/// Every UAV takes off from and lands on its own pad, side by side square
/// to the start-goal line, `--pad-spacing` apart (the scenario's separation
/// by default); the spacing and the rates are checked.
#[test]
fn each_uav_has_its_own_pads() {
    let s = solved("greedy-offline");
    let pads = pads(&s);
    assert_eq!(pads.spacing_m, s.instance.safe_distance_m.max(export::Pads::MIN_DEFAULT_SPACING_M));
    let inst = &s.instance;
    let d = |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    for (a, b) in [(pads.takeoff(inst, 0), pads.takeoff(inst, 1)), (pads.landing(inst, 0), pads.landing(inst, 1))] {
        assert!((d(a, b) - pads.spacing_m).abs() < 1e-9, "{a:?} {b:?}");
    }
    // Centred on the start, square to the flight's direction.
    let (a, b) = (pads.takeoff(inst, 0), pads.takeoff(inst, 1));
    close([(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0], inst.start_m, "centre");
    let dir = [inst.goal_m[0] - inst.start_m[0], inst.goal_m[1] - inst.start_m[1]];
    assert!(((b[0] - a[0]) * dir[0] + (b[1] - a[1]) * dir[1]).abs() < 1e-6, "square to the line");
    for bad in
        [(Some(-1.0), None, None), (Some(f64::NAN), None, None), (None, Some(0.0), None), (None, None, Some(99.0))]
    {
        assert!(pads.with(bad.0, bad.1, bad.2).is_err(), "{bad:?}");
    }
    let wide = pads.with(Some(40.0), Some(2.0), Some(1.0)).unwrap();
    assert!((d(wide.takeoff(inst, 0), wide.takeoff(inst, 1)) - 40.0).abs() < 1e-9);
    let dir = temp_dir("pads");
    let out = dir.to_string_lossy().to_string();
    let (code, _, err) = common::run_dlrc(&["solve", "scenarios/quickstart.dlr", "--out", &out]);
    assert_eq!(code, 0, "{err}");
    let sched = dir.join("quickstart/schedule.json").to_string_lossy().to_string();
    let (code, _, err) = common::run_dlrc(&["export", &sched, "--to", "kml", "--pad-spacing", "-3"]);
    assert_eq!(code, 2);
    assert!(err.contains("pad spacing"), "{err}");
    let (code, _, err) =
        common::run_dlrc(&["export", &sched, "--to", "qgc", "--pad-spacing", "25", "--climb-rate", "2"]);
    assert_eq!(code, 0, "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
